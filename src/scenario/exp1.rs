//! Exp 1 (section 5.1.1): the hand explores the non-convex `spheres` shape, guided by a few
//! seeded reference positions around it; the thumb is not used.
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Setup;
use crate::control::{ArmTask, ExploreTask};
use crate::model::{
    builtin_object, HandKind, LinkPart, MeshObjectOptions, ModelError, ObjectSpec, RobotSpec, World,
};
use crate::scenario::{Exp1Options, RunConfig};

/// The orientation of the end-effector with the palm facing down and the fingers pointing
/// away from the robot (+x): palmar axis −z, proximo-distal axis +x.
pub fn palm_down() -> Matrix3<f64> {
    let x = Vector3::new(0.0, 0.0, -1.0);
    let y = Vector3::new(1.0, 0.0, 0.0);
    Matrix3::from_columns(&[x, y, x.cross(&y)])
}

/// Sets the thumb's rest and initial posture (clamped to its limits).
pub fn set_thumb_posture(robot: &mut RobotSpec, posture: &[f64; 4]) {
    let thumb = robot
        .joints
        .iter_mut()
        .filter(|j| j.name.starts_with("thumb"))
        .take(4);
    for (j, &v) in thumb.zip(posture) {
        j.set_rest_and_initial(v);
    }
}

/// Sets the rest and initial posture of the fingers' flexion joints j1–j3 (not the thumb's)
/// to `flexion` (clamped to their limits).
pub fn set_finger_flexion(robot: &mut RobotSpec, flexion: f64) {
    for j in robot.joints.iter_mut().skip(robot.n_arm) {
        let seg = j.segment();
        if !j.name.starts_with("thumb") && matches!(seg, Some(1..=3)) {
            j.set_rest_and_initial(flexion);
        }
    }
}

/// The waypoints p_f of Exp 1 around the object centre `c`, jittered by `rng`.
pub fn waypoints(c: &Vector3<f64>, o: &Exp1Options, rng: &mut ChaCha8Rng) -> Vec<Vector3<f64>> {
    let mut jit = |s: f64| if s > 0.0 { rng.gen_range(-s..=s) } else { 0.0 };
    (0..o.waypoints)
        .map(|k| {
            let az =
                (o.azimuths_deg[k % o.azimuths_deg.len()] + jit(o.azimuth_jitter_deg)).to_radians();
            let el = o.elevations_deg[k % o.elevations_deg.len()].to_radians();
            let dir = Vector3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
            c + dir * o.waypoint_radius + Vector3::new(jit(o.jitter), jit(o.jitter), jit(o.jitter))
        })
        .collect()
}

/// Builds Exp 1 for a hand; `rng` is seeded with the run's seed. With a user mesh object
/// (`cfg.object_mesh`) it explores that instead of `spheres` ([`mesh_in_place_of`]).
pub fn setup(hand: HandKind, cfg: &RunConfig, rng: &mut ChaCha8Rng) -> Result<Setup, ModelError> {
    let spheres = builtin_object("spheres")?;
    let identity = [1.0, 0.0, 0.0, 0.0];
    match &cfg.object_mesh {
        None => {
            let c = Vector3::from(cfg.exp1.object_pos);
            let pose = (cfg.exp1.object_pos, identity);
            explore_setup(hand, spheres, pose, &cfg.exp1, Some(c), rng)
        }
        Some(m) => {
            let mut o = cfg.exp1.clone();
            let clearance = o.waypoint_radius - max_half_extent(&spheres);
            let (spec, pose) = mesh_in_place_of(m, &spheres, (o.object_pos, identity))?;
            o.waypoint_radius = max_half_extent(&spec) + clearance;
            explore_setup(hand, spec, pose, &o, None, rng)
        }
    }
}

/// An object's world pose: position (m) and orientation `(w, x, y, z)`.
pub type ObjectPose = ([f64; 3], [f64; 4]);

/// The largest half side of an object's bounding box in its own frame (m).
pub fn max_half_extent(spec: &ObjectSpec) -> f64 {
    let (lo, hi) = spec.world_aabb([0.0; 3], [1.0, 0.0, 0.0, 0.0]);
    (0..3).map(|k| (hi[k] - lo[k]) / 2.0).fold(0.0, f64::max)
}

/// A user mesh object in place of the scenario's `builtin` object at `pose`, and its world
/// pose: the one the options give, else unrotated with the centre of its bounding box at
/// the centre of `builtin`'s.
pub fn mesh_in_place_of(
    m: &MeshObjectOptions,
    builtin: &ObjectSpec,
    pose: ObjectPose,
) -> Result<(ObjectSpec, ObjectPose), ModelError> {
    let (lo, hi) = builtin.world_aabb(pose.0, pose.1);
    let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let spec = m.object()?;
    Ok((spec, m.placement(centre)?))
}

/// An exploration of `object` placed at `pose` in the manner of Exp 1 (also used by
/// Exp 3), around `centre` (default: the centre of the object's bounding box).
pub fn explore_setup(
    hand: HandKind,
    object: ObjectSpec,
    pose: ObjectPose,
    o: &Exp1Options,
    centre: Option<Vector3<f64>>,
    rng: &mut ChaCha8Rng,
) -> Result<Setup, ModelError> {
    let mut world = World::new(hand, object, pose.0, pose.1);
    set_finger_flexion(&mut world.robot, o.rest_flexion);
    set_thumb_posture(&mut world.robot, &o.thumb_posture);
    let (lo, hi) = world.object_aabb();
    // The object's centre: its bounding box's, so that a shape whose origin is at its base
    // is explored around its middle.
    let c = centre.unwrap_or_else(|| {
        Vector3::new(
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        )
    });
    let top = world.object_top_z();
    let (jx, jy) = if o.jitter > 0.0 {
        (
            rng.gen_range(-o.jitter..=o.jitter),
            rng.gen_range(-o.jitter..=o.jitter),
        )
    } else {
        (0.0, 0.0)
    };
    let start = Vector3::new(c.x - o.start_setback + jx, c.y + jy, top + o.start_height);
    let waypoints = waypoints(&c, o, rng);
    let robot = &world.robot;
    // Exp 1 does not use the thumb: desired points on the non-thumb finger links (and, as
    // an option, the palm).
    let desired = (0..robot.links.len())
        .filter(|&i| match robot.links[i].part {
            LinkPart::Finger { thumb: false, .. } => robot.links[i].desired,
            LinkPart::Palm => o.desired_palm,
            _ => false,
        })
        .collect();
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
