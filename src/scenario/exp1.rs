//! Exp 1 (section 5.1.1): the hand explores the non-convex `spheres` shape, guided by a few
//! seeded reference positions around it; the thumb is not used.
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Setup;
use crate::control::{ArmTask, ExploreTask};
use crate::model::{builtin_object, HandKind, LinkPart, ModelError, World};
use crate::scenario::RunConfig;

/// The orientation of the end-effector with the palm facing down and the fingers pointing
/// away from the robot (+x): palmar axis −z, proximo-distal axis +x.
pub fn palm_down() -> Matrix3<f64> {
    let x = Vector3::new(0.0, 0.0, -1.0);
    let y = Vector3::new(1.0, 0.0, 0.0);
    Matrix3::from_columns(&[x, y, x.cross(&y)])
}

/// Thumb posture of Exp 1 (j0..j3, rad): rotated under the palm and curled, so the unused
/// thumb stays behind the fingers' bases instead of sticking out sideways.
pub const THUMB_TUCKED: [f64; 4] = [1.3, -0.05, 1.5, 1.5];

/// Sets the thumb's rest and initial posture to [`THUMB_TUCKED`].
pub fn tuck_thumb(robot: &mut crate::model::RobotSpec) {
    let thumb: Vec<usize> = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.name.starts_with("thumb"))
        .map(|(i, _)| i)
        .collect();
    for (k, &i) in thumb.iter().enumerate().take(4) {
        let j = &mut robot.joints[i];
        let v = THUMB_TUCKED[k].clamp(j.lower, j.upper);
        j.rest = v;
        j.initial = v;
    }
}

/// Builds Exp 1 for a hand and seed.
pub fn setup(hand: HandKind, seed: u64, cfg: &RunConfig, rng: &mut ChaCha8Rng) -> Result<Setup, ModelError> {
    let o = &cfg.exp1;
    let object = builtin_object("spheres")?;
    let mut jit = |s: f64| if s > 0.0 { rng.gen_range(-s..=s) } else { 0.0 };
    let object_pos = [o.object_pos[0], o.object_pos[1], o.object_pos[2]];
    let world = World::new(hand, object, object_pos, [1.0, 0.0, 0.0, 0.0]);
    let c = Vector3::from(object_pos);
    let top = world.object_top_z();
    // Palm above the shape, set back so that the fingers span its top.
    let start = Vector3::new(
        c.x - 0.04 + jit(o.jitter),
        c.y + jit(o.jitter),
        top + o.start_height,
    );
    // Waypoints over the top and down both sides (the far and near sides are out of the
    // arm's reach with the palm facing them), jittered by the seed.
    use std::f64::consts::PI;
    let azimuths = [PI / 2.0, PI / 4.0, -PI / 4.0, -PI / 2.0, -3.0 * PI / 4.0, 3.0 * PI / 4.0];
    let n = o.waypoints.max(1);
    let waypoints = (0..n)
        .map(|k| {
            let az = azimuths[k % azimuths.len()] + jit(0.2);
            let el: f64 = if k % 2 == 0 { 0.35 } else { 0.9 };
            c + Vector3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin()) * o.waypoint_radius
                + Vector3::new(jit(o.jitter), jit(o.jitter), jit(o.jitter))
        })
        .collect();
    let mut world = world;
    tuck_thumb(&mut world.robot);
    let robot = world.robot.clone();
    // Exp 1 does not use the thumb: desired points on the non-thumb finger links only.
    let desired = (0..robot.links.len())
        .filter(|&i| {
            robot.links[i].desired
                && matches!(robot.links[i].part, LinkPart::Finger { thumb: false, .. })
        })
        .collect();
    let _ = seed;
    Ok(Setup {
        world,
        start_pos: start,
        start_rot: palm_down(),
        task: ArmTask::Explore(ExploreTask {
            approach_target: c,
            waypoints,
        }),
        desired,
    })
}
