//! Exp 4 (section 5.2): compliant grasping. The arm holds the hand still
//! (position-controlled) with the palm facing +x and the fingers along +y; the object hangs
//! on a stiff virtual spring ([`crate::sim::spring_wrench`]) in front of the palm. From a
//! power-grasp preshape (thumb opposed to the fingers) the hand closes with the active
//! method (desired points moving along the opposition line, 5 cm/s) or a baseline
//! (*Enclose1*, *Enclose2*).
//!
//! - `exp4a`: one grasp per run, the object at one of five configurations: nominal, 2 cm
//!   along the fingers, 2 cm away from the palm, 17° about the palm normal, 17° about the
//!   fingers' axis (`exp4.configuration` 0–4; the grid runs all five). Each run starts from
//!   the open preshape, which is what "release and grasp again" amounts to in simulation.
//! - `exp4b`: one grasp at the nominal pose, then the four shifts applied one after the
//!   other to the spring's reference while the object is held, each ramped in, held and
//!   ramped back out.
//!
//! The [`GraspSchedule`] is a pure function of time: the driver moves the spring's reference
//! with it and the policy names the phases with it, so a replay names them the same way.
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::Setup;
use crate::control::{ArmPoseOptions, ArmTask, EncloseOptions};
use crate::model::{builtin_object, HandKind, LinkPart, ModelError, ObjectMount, RobotSpec, World};
use crate::sim::{SpringBody, SpringOptions};

/// Names of the five configurations of Exp 4a (the nominal pose and four shifts).
pub const CONFIGURATIONS: [&str; 5] = [
    "nominal",
    "shift-fingers",
    "shift-palm-normal",
    "tilt-palm-normal",
    "tilt-fingers",
];

/// The configuration a measured phase of an Exp 4 log grasps in: Exp 4a's
/// `exp4.configuration` for its `grasp`, the shift of Exp 4b's `perturb<k>`. `None` for a
/// phase that is not measured (Exp 4b's first `grasp` is the start of its perturbations,
/// the same grasp as Exp 4a's nominal one).
pub fn measured_configuration(
    scenario: &str,
    configuration: usize,
    phase: &str,
) -> Option<&'static str> {
    if phase == "grasp" {
        // Exp 4b's first grasp is only the start of its perturbations.
        return (scenario == "exp4a")
            .then(|| CONFIGURATIONS.get(configuration).copied())
            .flatten();
    }
    let k: usize = phase.strip_prefix("perturb")?.parse().ok()?;
    (k >= 1).then(|| CONFIGURATIONS.get(k).copied()).flatten()
}

/// The objects of Exp 4.
pub const OBJECTS: [&str; 3] = ["cylinder", "composite", "drill"];

/// Options of Exp 4 (`[exp4]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exp4Options {
    /// End-effector (base of the middle finger) position during the grasp (m).
    pub hand_pos: [f64; 3],
    /// Nominal position of the object's origin in the end-effector frame (x palmar, y
    /// along the fingers, z = x × y) (m). The default puts a 3 cm-radius cylinder 2 cm in
    /// front of the palm, between the fingers and the opposed thumb.
    pub object_offset: [f64; 3],
    /// Exp 4a's configuration: 0 nominal, 1 shifted along the fingers, 2 shifted away from
    /// the palm, 3 tilted about the palm normal, 4 tilted about the fingers' axis.
    pub configuration: usize,
    /// Size of the translational shifts (m). Paper: 2 cm.
    pub shift: f64,
    /// Size of the rotational shifts (degrees). Paper: 17°.
    pub tilt_deg: f64,
    /// Seeded perturbation of the nominal object position (m, uniform ± per axis).
    pub jitter: f64,
    /// Preshape flexion of the fingers' j1–j3 (rad).
    pub preshape_flexion: f64,
    /// Preshape of the fingers' j1, j2 and j3 one by one (rad); empty: all three at
    /// [`Self::preshape_flexion`].
    pub preshape_joints: Vec<f64>,
    /// Uniform scale of the object's shape about its origin (its mass kept): 0.5 makes the
    /// 6 cm cylinder the 3 cm one of the paper's grasp intention ("a power grasp for a
    /// cylinder of about 3 cm of diameter").
    pub object_scale: f64,
    /// Preshape of the thumb's j0–j3 (rad): rotated into opposition.
    pub thumb_preshape: [f64; 4],
    /// ‖v^j‖ of the active method along the opposition line (m/s). Paper footnote 8: 0.05.
    pub speed: f64,
    /// Time before the hand starts closing (s).
    pub settle: f64,
    /// Time given to close the hand (s).
    pub close: f64,
    /// Time the grasp is held before it is measured (s).
    pub hold: f64,
    /// Exp 4b: duration of the ramp of each perturbation, in and back out (s).
    pub ramp: f64,
    /// Exp 4b: how long each perturbation is held before it is measured (s).
    pub perturb_hold: f64,
    /// The object's spring.
    pub spring: SpringOptions,
    /// The baselines' joint position control.
    pub enclose: EncloseOptions,
    /// Arm pose control.
    pub arm: ArmPoseOptions,
}

impl Default for Exp4Options {
    fn default() -> Self {
        Self {
            hand_pos: [0.45, 0.0, 0.40],
            object_offset: [0.06, 0.0, 0.0],
            configuration: 0,
            shift: 0.02,
            tilt_deg: 17.0,
            jitter: 0.003,
            preshape_flexion: 0.15,
            preshape_joints: Vec::new(),
            object_scale: 1.0,
            thumb_preshape: [1.3, 0.6, 0.2, 0.2],
            speed: 0.05,
            settle: 0.2,
            close: 4.0,
            hold: 1.0,
            ramp: 1.0,
            perturb_hold: 1.0,
            spring: SpringOptions::default(),
            enclose: EncloseOptions::default(),
            arm: ArmPoseOptions::default(),
        }
    }
}

impl Exp4Options {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let finite = self
            .hand_pos
            .iter()
            .chain(&self.object_offset)
            .chain(&self.thumb_preshape)
            .chain(&[self.shift, self.tilt_deg, self.preshape_flexion])
            .all(|x| x.is_finite());
        if !finite {
            return Err("exp4 options must be finite".into());
        }
        if !(self.preshape_joints.is_empty() || self.preshape_joints.len() == 3)
            || !self.preshape_joints.iter().all(|x| x.is_finite())
        {
            return Err(format!(
                "exp4.preshape_joints must be empty or 3 finite angles (j1, j2, j3), got {:?}",
                self.preshape_joints
            ));
        }
        if !(self.object_scale > 0.0 && self.object_scale.is_finite()) {
            return Err(format!(
                "exp4.object_scale must be finite and > 0, got {}",
                self.object_scale
            ));
        }
        if self.configuration >= CONFIGURATIONS.len() {
            return Err(format!(
                "exp4.configuration must be 0..={} ({}), got {}",
                CONFIGURATIONS.len() - 1,
                CONFIGURATIONS.join(", "),
                self.configuration
            ));
        }
        let positive = [
            ("exp4.speed", self.speed),
            ("exp4.close", self.close),
            ("exp4.hold", self.hold),
            ("exp4.ramp", self.ramp),
            ("exp4.perturb_hold", self.perturb_hold),
            ("exp4.spring.kp", self.spring.kp),
            ("exp4.spring.kr", self.spring.kr),
            ("exp4.enclose.speed", self.enclose.speed),
        ];
        for (k, v) in positive {
            if !(v > 0.0) || !v.is_finite() {
                return Err(format!("{k} must be finite and > 0, got {v}"));
            }
        }
        let nonneg = [
            ("exp4.settle", self.settle),
            ("exp4.jitter", self.jitter),
            ("exp4.spring.damping_ratio", self.spring.damping_ratio),
            ("exp4.enclose.kp", self.enclose.kp),
            ("exp4.enclose.kd", self.enclose.kd),
        ];
        for (k, v) in nonneg {
            if !(v >= 0.0) || !v.is_finite() {
                return Err(format!("{k} must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// A pose: position and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position (m).
    pub pos: Vector3<f64>,
    /// Orientation.
    pub rot: Matrix3<f64>,
}

impl Pose {
    /// Interpolates from `self` to `other` with `s ∈ [0, 1]` (linear in position, along
    /// the shortest rotation).
    pub fn lerp(&self, other: &Pose, s: f64) -> Pose {
        let d = Rotation3::from_matrix_unchecked(other.rot * self.rot.transpose()).scaled_axis();
        Pose {
            pos: self.pos + (other.pos - self.pos) * s,
            rot: Rotation3::new(d * s).into_inner() * self.rot,
        }
    }
}

/// One phase of a grasp run.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPhase {
    /// Name in the log (`settle`, `close`, `grasp`, `perturb<k>`, `release<k>`).
    pub name: String,
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
    /// Object reference at the start and at the end of the phase (smoothstep between).
    pub from: Pose,
    /// See `from`.
    pub to: Pose,
    /// Whether the grasp is measured at the phase's last step.
    pub measured: bool,
}

/// The timeline of a grasp run: phases and the object's reference pose.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSchedule {
    /// The phases, in order, back to back from t = 0.
    pub phases: Vec<GraspPhase>,
}

impl GraspSchedule {
    /// The schedule of Exp 4a (`perturb = false`) or Exp 4b.
    pub fn new(o: &Exp4Options, nominal: Pose, shifted: &[Pose], perturb: bool) -> Self {
        let mut phases = Vec::new();
        let mut t = 0.0;
        let mut push = |name: String, len: f64, from: Pose, to: Pose, measured: bool| {
            phases.push(GraspPhase {
                name,
                start: t,
                end: t + len,
                from,
                to,
                measured,
            });
            t += len;
        };
        push("settle".into(), o.settle, nominal, nominal, false);
        push("close".into(), o.close, nominal, nominal, false);
        push("grasp".into(), o.hold, nominal, nominal, true);
        if perturb {
            for (k, s) in shifted.iter().enumerate() {
                push(format!("shift{}", k + 1), o.ramp, nominal, *s, false);
                push(format!("perturb{}", k + 1), o.perturb_hold, *s, *s, true);
                push(format!("release{}", k + 1), o.ramp, *s, nominal, false);
            }
        }
        Self { phases }
    }

    /// End of the last phase (s).
    pub fn end(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.end)
    }

    /// Index of the phase at time `t` (the last one after the end).
    pub fn phase_index(&self, t: f64) -> usize {
        self.phases
            .iter()
            .position(|p| t < p.end)
            .unwrap_or(self.phases.len().saturating_sub(1))
    }

    /// The phase at time `t`.
    pub fn phase(&self, t: f64) -> &GraspPhase {
        &self.phases[self.phase_index(t)]
    }

    /// The object's reference pose at time `t`.
    pub fn reference(&self, t: f64) -> Pose {
        let p = self.phase(t);
        let len = p.end - p.start;
        let s = if len > 0.0 {
            ((t - p.start) / len).clamp(0.0, 1.0)
        } else {
            1.0
        };
        p.from.lerp(&p.to, s * s * (3.0 - 2.0 * s))
    }

    /// Names of the measured phases, in order.
    pub fn measured(&self) -> Vec<&str> {
        self.phases
            .iter()
            .filter(|p| p.measured)
            .map(|p| p.name.as_str())
            .collect()
    }
}

/// What a grasp run needs besides the [`Setup`].
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPlan {
    /// The timeline.
    pub schedule: GraspSchedule,
    /// The hand's fixed pose.
    pub hand: Pose,
    /// Mass properties for the spring.
    pub body: SpringBody,
    /// The dominant patches of the opposition: (fingers' side, thumb's side), full-robot
    /// link indices.
    pub dominant: (usize, usize),
    /// The thumb's desired links (the opposition's second side).
    pub thumb_links: Vec<usize>,
    /// Options.
    pub opts: Exp4Options,
}

/// The object pose of configuration `k` relative to `nominal`, the shifts expressed in the
/// hand frame `hand_rot`.
pub fn configuration_pose(
    o: &Exp4Options,
    hand_rot: &Matrix3<f64>,
    nominal: Pose,
    k: usize,
) -> Pose {
    let x = hand_rot.column(0).into_owned();
    let y = hand_rot.column(1).into_owned();
    let tilt = o.tilt_deg.to_radians();
    let rotated = |axis: Vector3<f64>| Pose {
        pos: nominal.pos,
        rot: Rotation3::new(axis * tilt).into_inner() * nominal.rot,
    };
    match k {
        1 => Pose {
            pos: nominal.pos + y * o.shift,
            rot: nominal.rot,
        },
        2 => Pose {
            pos: nominal.pos + x * o.shift,
            rot: nominal.rot,
        },
        3 => rotated(x),
        4 => rotated(y),
        _ => nominal,
    }
}

/// The link of `finger`'s `segment`.
fn finger_link(robot: &RobotSpec, finger: usize, segment: usize) -> Option<usize> {
    robot.links.iter().position(|l| {
        matches!(l.part, LinkPart::Finger { finger: f, segment: s, .. } if f == finger && s == segment)
    })
}

/// Sets the grasp preshape as rest and initial posture: fingers' j0 at 0, j1–j3 at
/// `flexion` (or at `joints`' three values), the thumb's four joints from `thumb`.
pub fn set_preshape(robot: &mut RobotSpec, flexion: f64, joints: &[f64], thumb: [f64; 4]) {
    for j in robot.joints.iter_mut().skip(robot.n_arm) {
        let k = j.segment();
        let v = match (j.name.starts_with("thumb"), k) {
            (true, Some(k)) if k < 4 => thumb[k],
            (false, Some(0)) => 0.0,
            (false, Some(k @ 1..=3)) if joints.len() == 3 => joints[k - 1],
            _ => flexion,
        };
        j.set_rest_and_initial(v);
    }
}

/// Builds Exp 4a (`perturb = false`) or 4b on `object` for a hand.
pub fn setup(
    hand: HandKind,
    object: &str,
    o: &Exp4Options,
    perturb: bool,
    rng: &mut ChaCha8Rng,
) -> Result<(Setup, GraspPlan), ModelError> {
    let spec = builtin_object(object)?;
    let spec = if o.object_scale == 1.0 {
        spec
    } else {
        spec.scaled(o.object_scale)
            .ok_or_else(|| ModelError::Load(format!("object '{object}' cannot be scaled")))?
    };
    let hand_pose = Pose {
        pos: Vector3::from(o.hand_pos),
        rot: Matrix3::identity(),
    };
    let mut offset = Vector3::from(o.object_offset);
    if o.jitter > 0.0 {
        for k in 0..3 {
            offset[k] += rng.gen_range(-o.jitter..=o.jitter);
        }
    }
    let nominal = Pose {
        pos: hand_pose.pos + hand_pose.rot * offset,
        rot: hand_pose.rot,
    };
    let shifts: Vec<Pose> = (1..CONFIGURATIONS.len())
        .map(|k| configuration_pose(o, &hand_pose.rot, nominal, k))
        .collect();
    // Exp 4a grasps at its configuration from the start; Exp 4b at the nominal pose.
    let start = if perturb {
        nominal
    } else {
        configuration_pose(o, &hand_pose.rot, nominal, o.configuration)
    };
    let schedule = GraspSchedule::new(o, start, &shifts, perturb);
    let quat = crate::sim::quat_of(&start.rot);
    let mut world = World::new(hand, spec, [start.pos.x, start.pos.y, start.pos.z], quat)
        .mounted(ObjectMount::Free);
    set_preshape(
        &mut world.robot,
        o.preshape_flexion,
        &o.preshape_joints,
        o.thumb_preshape,
    );
    let inertia = world.object.estimated_inertia(40);
    let min_inertia = nalgebra::Matrix3::from_fn(|r, c| inertia[r][c])
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .max(1e-9);
    let body = SpringBody {
        mass: world.object.mass,
        min_inertia,
        com: Vector3::from(world.object.com),
    };
    let robot = &world.robot;
    let desired: Vec<usize> = (0..robot.links.len())
        .filter(
            |&i| matches!(robot.links[i].part, LinkPart::Finger { segment, .. } if segment >= 1),
        )
        .collect();
    let thumb = robot
        .links
        .iter()
        .find_map(|l| match l.part {
            LinkPart::Finger {
                finger,
                thumb: true,
                ..
            } => Some(finger),
            _ => None,
        })
        .ok_or_else(|| ModelError::Missing {
            kind: "link",
            name: "thumb".into(),
        })?;
    let thumb_links: Vec<usize> = desired
        .iter()
        .copied()
        .filter(
            |&l| matches!(robot.links[l].part, LinkPart::Finger { finger, .. } if finger == thumb),
        )
        .collect();
    // The dominant patches of the power grasp: the middle finger's middle link and the
    // thumb's distal link.
    let missing = |what: &str| ModelError::Missing {
        kind: "link",
        name: what.into(),
    };
    let dominant = (
        finger_link(robot, 1, 2).ok_or_else(|| missing("middle finger"))?,
        finger_link(robot, thumb, 3).ok_or_else(|| missing("thumb distal link"))?,
    );
    let plan = GraspPlan {
        schedule,
        hand: hand_pose,
        body,
        dominant,
        thumb_links,
        opts: o.clone(),
    };
    Ok((
        Setup {
            world,
            start_pos: hand_pose.pos,
            start_rot: hand_pose.rot,
            task: ArmTask::None,
            desired,
        },
        plan,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> Pose {
        Pose {
            pos: Vector3::new(0.5, 0.0, 0.4),
            rot: Matrix3::identity(),
        }
    }

    #[test]
    fn exp4b_schedule_ramps_each_shift_in_and_out() {
        let o = Exp4Options::default();
        let shifts: Vec<Pose> = (1..5)
            .map(|k| configuration_pose(&o, &Matrix3::identity(), nominal(), k))
            .collect();
        let s = GraspSchedule::new(&o, nominal(), &shifts, true);
        assert_eq!(
            s.measured(),
            vec!["grasp", "perturb1", "perturb2", "perturb3", "perturb4"]
        );
        assert!((s.end() - (0.2 + 4.0 + 1.0 + 4.0 * 3.0)).abs() < 1e-12);
        // Before the first shift the reference is the nominal pose; in perturb1 it is the
        // first shift (2 cm along the fingers, +y); half-way through its ramp it is half-way.
        assert_eq!(s.reference(1.0), nominal());
        let p1 = s.phases.iter().find(|p| p.name == "perturb1").unwrap();
        let r = s.reference(0.5 * (p1.start + p1.end));
        assert!((r.pos - Vector3::new(0.5, 0.02, 0.4)).norm() < 1e-12);
        let ramp = s.phases.iter().find(|p| p.name == "shift1").unwrap();
        let mid = s.reference(0.5 * (ramp.start + ramp.end));
        assert!((mid.pos - Vector3::new(0.5, 0.01, 0.4)).norm() < 1e-12);
        // The tilts rotate by 17° about the palm normal (x) and the fingers' axis (y).
        let t3 = configuration_pose(&o, &Matrix3::identity(), nominal(), 3);
        let a = Rotation3::from_matrix_unchecked(t3.rot).scaled_axis();
        assert!((a - Vector3::x() * 17f64.to_radians()).norm() < 1e-12);
        // Exp 4a has only the grasp.
        let a = GraspSchedule::new(&o, nominal(), &shifts, false);
        assert_eq!(a.measured(), vec!["grasp"]);
        assert_eq!(a.phase(100.0).name, "grasp");
    }

    #[test]
    fn pose_interpolation_ends_on_both_poses() {
        let a = nominal();
        let b = Pose {
            pos: Vector3::new(0.6, 0.1, 0.3),
            rot: Rotation3::new(Vector3::new(0.1, -0.2, 0.3)).into_inner(),
        };
        assert_eq!(a.lerp(&b, 0.0).pos, a.pos);
        let e = a.lerp(&b, 1.0);
        assert!((e.pos - b.pos).norm() < 1e-12 && (e.rot - b.rot).norm() < 1e-12);
    }
}
