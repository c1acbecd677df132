//! The grasping baselines of section 5.2, position-controlled: from the preshape, every
//! finger closes its flexion joints (the parent joints of segments 1–3) at a fixed speed.
//!
//! - [`EncloseMode::Sequential`] (*Enclose1*): per finger, the joints close one by one from
//!   the base to the tip; a joint stops, and the next one starts, when a contact appears on
//!   a link it moves (its own segment or a more distal one) or it reaches its limit.
//! - [`EncloseMode::Simultaneous`] (*Enclose2*): all joints close together; each stops when
//!   there is a contact on a link it moves ("a contact above the joint on the same finger").
//!
//! A stopped joint keeps its position target for good, so the hand never adapts afterwards:
//! a perturbed object meets a stiff joint PD (the paper's Exp 4b).
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::model::{LinkPart, RobotSpec};

/// Which baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EncloseMode {
    /// Enclose1: joint by joint from base to tip.
    Sequential,
    /// Enclose2: all joints at once.
    Simultaneous,
}

/// Gains and speed of the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncloseOptions {
    /// Closing speed of a joint's position target (rad/s).
    pub speed: f64,
    /// Joint PD stiffness (N·m/rad): the position control of the hand.
    pub kp: f64,
    /// Joint PD damping (N·m·s/rad).
    pub kd: f64,
}

impl Default for EncloseOptions {
    fn default() -> Self {
        Self {
            speed: 0.6,
            kp: 1.0,
            kd: 0.03,
        }
    }
}

/// One closing joint.
#[derive(Debug, Clone, PartialEq)]
struct Closer {
    joint: usize,
    finger: usize,
    segment: usize,
    upper: f64,
    moving: bool,
}

/// The state of an Enclose controller: the position targets of every hand joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Enclose {
    mode: EncloseMode,
    opts: EncloseOptions,
    /// Position target of every joint of the robot (the arm's entries are unused).
    targets: Vec<f64>,
    closers: Vec<Closer>,
    /// (finger, segment) of every link, None for arm and palm.
    link_part: Vec<Option<(usize, usize)>>,
    t_prev: Option<f64>,
}

impl Enclose {
    /// Starts from the rest posture of `robot` (the preshape).
    pub fn new(robot: &RobotSpec, mode: EncloseMode, opts: EncloseOptions) -> Self {
        let link_part: Vec<Option<(usize, usize)>> = robot
            .links
            .iter()
            .map(|l| match l.part {
                LinkPart::Finger {
                    finger, segment, ..
                } => Some((finger, segment)),
                _ => None,
            })
            .collect();
        let mut closers: Vec<Closer> = robot
            .links
            .iter()
            .zip(&link_part)
            .filter_map(|(l, part)| {
                let (finger, segment) = (*part)?;
                let joint = l.parent_joint()?;
                (segment >= 1).then(|| Closer {
                    joint,
                    finger,
                    segment,
                    upper: robot.joints[joint].upper,
                    moving: true,
                })
            })
            .collect();
        closers.sort_by_key(|c| (c.finger, c.segment));
        Self {
            mode,
            opts,
            targets: robot.joints.iter().map(|j| j.rest).collect(),
            closers,
            link_part,
            t_prev: None,
        }
    }

    /// Whether every joint has stopped.
    pub fn finished(&self) -> bool {
        self.closers.iter().all(|c| !c.moving)
    }

    /// The position targets.
    pub fn targets(&self) -> &[f64] {
        &self.targets
    }

    /// Advances the targets to time `t` given the links in contact; returns the targets.
    pub fn step(&mut self, t: f64, contact_links: &[usize]) -> &[f64] {
        let dt = self.t_prev.map_or(0.0, |tp| (t - tp).max(0.0));
        self.t_prev = Some(t);
        // A contact on (finger, segment ≥ s) stops the joint of segment s of that finger.
        let touched = |finger: usize, segment: usize| {
            contact_links.iter().any(|&l| {
                self.link_part
                    .get(l)
                    .copied()
                    .flatten()
                    .is_some_and(|(f, s)| f == finger && s >= segment)
            })
        };
        for k in 0..self.closers.len() {
            let c = &self.closers[k];
            if !c.moving {
                continue;
            }
            if touched(c.finger, c.segment) || self.targets[c.joint] >= c.upper {
                self.closers[k].moving = false;
                continue;
            }
            // Enclose1: only the most proximal moving joint of each finger closes.
            let turn = match self.mode {
                EncloseMode::Simultaneous => true,
                EncloseMode::Sequential => !self.closers[..k]
                    .iter()
                    .any(|o| o.finger == c.finger && o.moving),
            };
            if turn {
                let j = c.joint;
                self.targets[j] = (self.targets[j] + self.opts.speed * dt).min(c.upper);
            }
        }
        &self.targets
    }

    /// The hand's PD torques towards the targets for the joints in `joints` (without
    /// gravity compensation).
    pub fn torque(
        &self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        joints: std::ops::Range<usize>,
    ) -> DVector<f64> {
        let mut tau = DVector::zeros(q.len());
        for i in joints {
            tau[i] = self.opts.kp * (self.targets[i] - q[i]) - self.opts.kd * qd[i];
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{robot_spec, HandKind};

    fn link(robot: &RobotSpec, finger: usize, segment: usize) -> usize {
        robot
            .links
            .iter()
            .position(|l| {
                matches!(l.part, LinkPart::Finger { finger: f, segment: s, .. } if f == finger && s == segment)
            })
            .unwrap()
    }

    fn joint(robot: &RobotSpec, finger: usize, segment: usize) -> usize {
        robot.links[link(robot, finger, segment)]
            .parent_joint()
            .unwrap()
    }

    #[test]
    fn enclose1_closes_base_to_tip_and_stops_on_contact() {
        let robot = robot_spec(HandKind::Allegro);
        let mut e = Enclose::new(&robot, EncloseMode::Sequential, EncloseOptions::default());
        let (j1, j2, j3) = (
            joint(&robot, 0, 1),
            joint(&robot, 0, 2),
            joint(&robot, 0, 3),
        );
        let rest = e.targets().to_vec();
        for k in 0..=100 {
            e.step(k as f64 * 0.001, &[]);
        }
        // 0.1 s at 0.6 rad/s: only the proximal joint of the index moved.
        assert!((e.targets()[j1] - rest[j1] - 0.06).abs() < 1e-9);
        assert_eq!(e.targets()[j2], rest[j2]);
        assert_eq!(e.targets()[j3], rest[j3]);
        // A contact on the proximal link stops j1; j2 starts.
        let prox = link(&robot, 0, 1);
        let held = e.targets()[j1];
        for k in 101..=200 {
            e.step(k as f64 * 0.001, &[prox]);
        }
        assert_eq!(e.targets()[j1], held);
        assert!(e.targets()[j2] > rest[j2] + 0.05);
        // A contact on the tip stops j2 and j3 together.
        let tip = link(&robot, 0, 3);
        e.step(0.201, &[prox, tip]);
        let (h2, h3) = (e.targets()[j2], e.targets()[j3]);
        for k in 202..=300 {
            e.step(k as f64 * 0.001, &[]);
        }
        assert_eq!((e.targets()[j2], e.targets()[j3]), (h2, h3));
    }

    #[test]
    fn enclose2_closes_all_joints_and_a_tip_contact_stops_the_finger() {
        let robot = robot_spec(HandKind::Allegro);
        let mut e = Enclose::new(&robot, EncloseMode::Simultaneous, EncloseOptions::default());
        let rest = e.targets().to_vec();
        for k in 0..=100 {
            e.step(k as f64 * 0.001, &[]);
        }
        for s in 1..=3 {
            let j = joint(&robot, 1, s);
            assert!((e.targets()[j] - rest[j] - 0.06).abs() < 1e-9);
        }
        // The middle finger's tip touches: all three of its joints stop, the others go on.
        let tip = link(&robot, 1, 3);
        e.step(0.101, &[tip]);
        let held: Vec<f64> = (1..=3).map(|s| e.targets()[joint(&robot, 1, s)]).collect();
        for k in 102..=200 {
            e.step(k as f64 * 0.001, &[tip]);
        }
        let now: Vec<f64> = (1..=3).map(|s| e.targets()[joint(&robot, 1, s)]).collect();
        assert_eq!(held, now);
        assert!(e.targets()[joint(&robot, 0, 1)] > rest[joint(&robot, 0, 1)] + 0.1);
        // Abduction joints never move.
        let j0 = robot.links[link(&robot, 0, 0)].parent_joint().unwrap();
        assert_eq!(e.targets()[j0], rest[j0]);
    }
}
