//! Exp 2 (section 5.1.2): the inside of a cup. The arm is position-controlled: the hand,
//! fingers pointing down, is lowered vertically into the cup's centre until every finger
//! touches (or the fingertips near the base), rotated slowly about the cup's axis, then
//! lifted out. The hand runs the active controller or one of the compliance baselines.
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Setup;
use crate::control::{ArmTask, Contact};
use crate::model::{builtin_object, HandKind, LinkPart, RobotSpec, World};
use crate::scenario::RunError;
use crate::scenario::{CupPlacement, Exp2Options, RunConfig};
use crate::sim::{Sim, SkinOptions};

/// The orientation with the fingers pointing down and the palm facing +x.
pub fn fingers_down() -> Matrix3<f64> {
    let x = Vector3::new(1.0, 0.0, 0.0);
    let y = Vector3::new(0.0, 0.0, -1.0);
    Matrix3::from_columns(&[x, y, x.cross(&y)])
}

/// Geometry of one cup run.
#[derive(Debug, Clone, PartialEq)]
pub struct CupPlan {
    /// The cup's axis (a vertical line through this point).
    pub axis: Vector3<f64>,
    /// Height of the cup's rim (m).
    pub rim_z: f64,
    /// Height of the inside of the cup's base (m).
    pub base_z: f64,
    /// Options.
    pub opts: Exp2Options,
}

/// Phase of the cup driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CupPhase {
    /// Going down until every finger touches.
    Lower,
    /// Turning about the cup's axis.
    Rotate,
    /// Going up out of the cup.
    Lift,
    /// Holding above the cup.
    Done,
}

impl CupPhase {
    /// Name used in logs.
    pub fn name(self) -> &'static str {
        match self {
            CupPhase::Lower => "lower",
            CupPhase::Rotate => "rotate",
            CupPhase::Lift => "lift",
            CupPhase::Done => "done",
        }
    }
}

/// The higher-level controller of Exp 2: the end-effector reference over time.
#[derive(Debug, Clone, PartialEq)]
pub struct CupDriver {
    plan: CupPlan,
    /// Fingers (LinkPart finger index) that must touch before the rotation starts (all but
    /// the thumb).
    fingers: Vec<usize>,
    /// Finger of each robot link (None for arm and palm).
    finger_of: Vec<Option<usize>>,
    phase: CupPhase,
    start_pos: Vector3<f64>,
    start_rot: Matrix3<f64>,
    ref_pos: Vector3<f64>,
    angle: f64,
    min_z: f64,
    t_prev: Option<f64>,
}

impl CupDriver {
    /// A driver starting at the end-effector pose `start_pos`/`start_rot`, whose fingertips
    /// hang `tip_drop` below the end-effector.
    pub fn new(
        plan: CupPlan,
        robot: &RobotSpec,
        start_pos: Vector3<f64>,
        start_rot: Matrix3<f64>,
        tip_drop: f64,
    ) -> Self {
        let finger_of: Vec<Option<usize>> = robot
            .links
            .iter()
            .map(|l| match l.part {
                LinkPart::Finger { finger, .. } => Some(finger),
                _ => None,
            })
            .collect();
        // The fingers that must touch before the rotation: every finger but the thumb, which
        // sits on the palmar side and may never reach the wall.
        let mut fingers: Vec<usize> = robot
            .links
            .iter()
            .filter_map(|l| match l.part {
                LinkPart::Finger {
                    finger,
                    thumb: false,
                    ..
                } => Some(finger),
                _ => None,
            })
            .collect();
        fingers.sort_unstable();
        fingers.dedup();
        let min_z = plan.base_z + plan.opts.bottom_clearance + tip_drop;
        Self {
            plan,
            fingers,
            finger_of,
            phase: CupPhase::Lower,
            start_pos,
            start_rot,
            ref_pos: start_pos,
            angle: 0.0,
            min_z,
            t_prev: None,
        }
    }

    /// The phase.
    pub fn phase(&self) -> CupPhase {
        self.phase
    }

    /// Advances to time `t` given the contacts; returns the end-effector reference.
    pub fn step(&mut self, t: f64, contacts: &[Contact]) -> (Vector3<f64>, Matrix3<f64>) {
        let dt = self.t_prev.map_or(0.0, |tp| (t - tp).max(0.0));
        self.t_prev = Some(t);
        let o = &self.plan.opts;
        match self.phase {
            CupPhase::Lower => {
                let all_touch = self.fingers.iter().all(|f| {
                    contacts
                        .iter()
                        .any(|c| self.finger_of.get(c.link).copied().flatten() == Some(*f))
                });
                self.ref_pos.z -= o.lower_speed * dt;
                // Deep enough that the proximal links are inside the cup, not on its rim.
                let inside = self.ref_pos.z <= self.plan.rim_z + o.insertion;
                if (all_touch && inside) || self.ref_pos.z <= self.min_z {
                    self.ref_pos.z = self.ref_pos.z.max(self.min_z);
                    self.phase = CupPhase::Rotate;
                }
            }
            CupPhase::Rotate => {
                let target = o.rotate_deg.to_radians();
                let step = o.rotate_speed_deg.to_radians() * dt;
                self.angle =
                    (self.angle + step.copysign(target)).clamp(-target.abs(), target.abs());
                if (self.angle - target).abs() < 1e-12 {
                    self.phase = CupPhase::Lift;
                }
            }
            CupPhase::Lift => {
                self.ref_pos.z += o.lift_speed * dt;
                if self.ref_pos.z >= self.start_pos.z {
                    self.ref_pos.z = self.start_pos.z;
                    self.phase = CupPhase::Done;
                }
            }
            CupPhase::Done => {}
        }
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), self.angle);
        let axis = self.plan.axis;
        let rel = self.ref_pos - Vector3::new(axis.x, axis.y, self.ref_pos.z);
        let pos = Vector3::new(axis.x, axis.y, self.ref_pos.z) + rz * rel;
        (pos, rz.matrix() * self.start_rot)
    }
}

/// Sets the hand's rest and initial posture for the cup: j1 of every finger to `o.rest_flexion`,
/// j2 and j3 to `o.distal_flexion`, the first joint of the index to `o.adduction` and of the
/// ring (and little) finger to `−o.adduction` (the middle finger's to 0); the thumb to
/// `o.thumb_rest`, or when that is empty j0 to the middle of its range and j1–j3 to
/// `o.rest_flexion`.
pub fn set_hand_rest(robot: &mut RobotSpec, o: &Exp2Options) {
    for j in robot.joints.iter_mut().skip(robot.n_arm) {
        let k = j.segment();
        let thumb = j.name.starts_with("thumb");
        let v = match (thumb, k) {
            (true, Some(k)) if o.thumb_rest.len() == 4 && k < 4 => o.thumb_rest[k],
            (true, Some(0)) => 0.5 * (j.lower + j.upper),
            (true, _) => o.rest_flexion,
            (false, Some(0)) if j.name.starts_with("index") => o.adduction,
            (false, Some(0)) if j.name.starts_with("ring") || j.name.starts_with("little") => {
                -o.adduction
            }
            (false, Some(0)) => 0.0,
            (false, Some(1)) => o.rest_flexion,
            _ => o.distal_flexion,
        };
        j.set_rest_and_initial(v);
    }
}

/// The links whose extent [`Exp2Options::placement`] centres on the cup's axis (`None`:
/// the end-effector is put on it).
pub fn placement_links(robot: &RobotSpec, placement: CupPlacement) -> Option<Vec<usize>> {
    let keep = |part: LinkPart| match (placement, part) {
        (CupPlacement::EndEffector, _) => false,
        (CupPlacement::Hand, LinkPart::Palm | LinkPart::Finger { .. }) => true,
        (CupPlacement::Fingers, LinkPart::Palm | LinkPart::Finger { thumb: false, .. }) => true,
        _ => false,
    };
    (placement != CupPlacement::EndEffector).then(|| {
        (0..robot.links.len())
            .filter(|&l| keep(robot.links[l].part))
            .collect()
    })
}

/// How far the end-effector must sit from the middle of `links`' extent along the palm
/// normal (m, along the normal) for that middle to be on the cup's axis: evaluated with the
/// hand at its rest posture in a kinematic copy of the world (the offset depends on the
/// hand's posture only, not on the arm's).
pub fn centring_offset(world: &World, links: &[usize]) -> Result<f64, RunError> {
    let model = world.load()?;
    let mut sim = Sim::kinematic(model, world.robot.clone(), SkinOptions::default())?;
    let q0: Vec<f64> = world.robot.joints.iter().map(|j| j.initial).collect();
    sim.set_joint_positions(&q0)?;
    let kin = sim.control_input(&[], &[]);
    let normal = kin.ee.rot.column(0).into_owned();
    let Some((lo, hi)) = sim.links_extent(links, &normal) else {
        return Ok(0.0);
    };
    Ok(kin.ee.pos.dot(&normal) - 0.5 * (lo + hi))
}

/// Builds Exp 2 on `object` (a cup) for a hand.
pub fn setup(
    hand: HandKind,
    object: &str,
    cfg: &RunConfig,
    rng: &mut ChaCha8Rng,
) -> Result<(Setup, CupPlan), RunError> {
    let o = &cfg.exp2;
    let spec = builtin_object(object)?;
    let mut pos = o.object_pos;
    if o.jitter > 0.0 {
        pos[0] += rng.gen_range(-o.jitter..=o.jitter);
        pos[1] += rng.gen_range(-o.jitter..=o.jitter);
    }
    let mut world = World::new(hand, spec, pos, [1.0, 0.0, 0.0, 0.0]);
    set_hand_rest(&mut world.robot, o);
    let (lo, hi) = world.object_aabb();
    // Rim and inner floor from the cup's description (bounding box for other objects).
    let rim_z = world.object.rim_height().map_or(hi[2], |h| pos[2] + h);
    let base_z = world.object.floor_height().map_or(lo[2], |h| pos[2] + h);
    let axis = Vector3::new(pos[0], pos[1], 0.0);
    let robot = &world.robot;
    let desired = (0..robot.links.len())
        .filter(|&i| match robot.links[i].part {
            LinkPart::Finger { segment, thumb, .. } => segment >= 1 && (o.thumb_desired || !thumb),
            _ => false,
        })
        .collect();
    let plan = CupPlan {
        axis,
        rim_z,
        base_z,
        opts: o.clone(),
    };
    // The fingertips hang about 12 cm below the end-effector; the run loop measures the
    // exact drop after placing the arm and the driver starts from there.
    let mut start = Vector3::new(pos[0], pos[1], rim_z + o.start_clearance + 0.125);
    // The end-effector's palm normal is +x at the start orientation: shift it so that the
    // placed links straddle the axis.
    if let Some(links) = placement_links(robot, o.placement) {
        start.x += centring_offset(&world, &links)?;
    }
    Ok((
        Setup {
            world,
            start_pos: start,
            start_rot: fingers_down(),
            task: ArmTask::None,
            desired,
        },
        plan,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{start_sim, RunConfig};
    use rand::SeedableRng;

    /// The middle of the placed links' extent along the palm normal at the start posture,
    /// relative to the cup's axis (m), and the end-effector's.
    fn start_offsets(placement: CupPlacement) -> (f64, f64) {
        let mut cfg = RunConfig::preset("exp2");
        cfg.exp2.placement = placement;
        cfg.exp2.jitter = 0.0;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (setup, plan) = setup(HandKind::Allegro, "cup1", &cfg, &mut rng).expect("setup");
        let (mut sim, q) = start_sim(&setup, &cfg, 0).expect("start");
        sim.set_joint_positions(&q).expect("posture");
        let kin = sim.control_input(&[], &[]);
        let normal = kin.ee.rot.column(0).into_owned();
        let links = placement_links(&setup.world.robot, CupPlacement::Fingers).unwrap();
        let (lo, hi) = sim.links_extent(&links, &normal).expect("hand geoms");
        let axis = plan.axis.dot(&normal);
        (0.5 * (lo + hi) - axis, kin.ee.pos.dot(&normal) - axis)
    }

    /// `fingers` puts the middle of the palm's and fingers' extent on the cup's axis (to
    /// the start pose's inverse kinematics, 1 mm); `end_effector` the end-effector, with
    /// the curled fingers reaching far to the palm side.
    #[test]
    fn the_placement_centres_what_it_names_on_the_cups_axis() {
        let (mid, ee) = start_offsets(CupPlacement::Fingers);
        assert!(mid.abs() < 1e-3, "extent's middle {mid} m off the axis");
        assert!(
            ee < -0.02,
            "end-effector {ee} m: should be towards the back of the hand"
        );
        let (mid, ee) = start_offsets(CupPlacement::EndEffector);
        assert!(ee.abs() < 1e-3, "end-effector {ee} m off the axis");
        assert!(
            mid > 0.02,
            "extent's middle {mid} m: should be on the palm side"
        );
    }

    /// The thumb leaves the set D only when told.
    #[test]
    fn the_thumb_is_desired_only_when_told() {
        let mut cfg = RunConfig::preset("exp2");
        let thumb_in_d = |cfg: &RunConfig| {
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            let (s, _) = setup(HandKind::Allegro, "cup2", cfg, &mut rng).expect("setup");
            s.desired.iter().any(|&l| {
                matches!(
                    s.world.robot.links[l].part,
                    LinkPart::Finger { thumb: true, .. }
                )
            })
        };
        cfg.exp2.thumb_desired = true;
        assert!(thumb_in_d(&cfg));
        cfg.exp2.thumb_desired = false;
        assert!(!thumb_in_d(&cfg));
    }
}
