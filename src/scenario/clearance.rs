//! A mesh object's exploration starts clear of the object.
//!
//! Exp 1 and Exp 3 put the end-effector (the base of the middle finger) `start_height` above
//! the object's highest point. The curled fingers hang 6 cm below it, so over a wide, flat
//! object (a torus, a plate) the fingertips start *inside* it: 7 to 19 mm deep in palpate's
//! and a 9 cm torus. A link that deep inside thin convex pieces (a mesh object's hulls, a
//! cup's wall) touches two of them, and each pushes it out through its own nearest face —
//! for two neighbouring pieces, the faces where the decomposition cut them apart, which face
//! each other inside the solid. The two pushes cancel, the link stays wedged, and the skin
//! sums their magnitudes: the kilonewtons of issue 29 (the book's "Your own object" has the
//! measurements).
//!
//! [`clear_mesh_start`] raises the start of a mesh object's exploration until the robot at
//! its start posture overlaps nothing, then by [`MeshObjectOptions::start_clearance`] more.
//! A start that overlaps nothing is left as it is. The built-in objects keep their starts
//! (so their runs and the golden logs are unchanged).
//!
//! [`MeshObjectOptions::start_clearance`]: crate::model::MeshObjectOptions::start_clearance
use nalgebra::Vector3;

use super::{RunConfig, RunError, Setup};
use crate::sim::Sim;

/// Height step of the search for a clear start (m).
const LIFT_STEP: f64 = 0.002;
/// Highest lift tried before giving up (m).
const MAX_LIFT: f64 = 0.3;
/// IK iterations per height (warm-started from the height below).
const IK_ITERATIONS: usize = 300;

/// How far [`clear_mesh_start`] raised the start, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartLift {
    /// The lift (m), the margin included.
    pub lift: f64,
    /// The deepest overlap of the robot and the environment at the original start (m).
    pub overlap: f64,
    /// The link that overlapped most.
    pub link: usize,
}

/// Raises `setup`'s start when the robot overlaps the environment there and the object is
/// a mesh (`config.object_mesh`); `None` when nothing was changed.
pub fn clear_mesh_start(
    setup: &mut Setup,
    config: &RunConfig,
) -> Result<Option<StartLift>, RunError> {
    let Some(mesh) = &config.object_mesh else {
        return Ok(None);
    };
    let robot = setup.world.robot.clone();
    let mut sim = Sim::new(setup.world.load()?, robot.clone(), config.skin.clone())?;
    let mut q: Vec<f64> = robot.joints.iter().map(|j| j.initial).collect();
    let mut first = None;
    let steps = (MAX_LIFT / LIFT_STEP).round() as usize;
    for k in 0..=steps {
        let lift = k as f64 * LIFT_STEP;
        let pos = setup.start_pos + Vector3::z() * lift;
        let ik = sim.solve_ik(&q, &pos, &setup.start_rot, IK_ITERATIONS)?;
        q = ik.q;
        match sim.deepest_penetration() {
            Some((link, depth)) => {
                first.get_or_insert((link, depth));
            }
            None => {
                let Some((link, overlap)) = first else {
                    return Ok(None);
                };
                let lift = lift + mesh.start_clearance;
                setup.start_pos.z += lift;
                return Ok(Some(StartLift {
                    lift,
                    overlap,
                    link,
                }));
            }
        }
    }
    let (link, depth) = first.unwrap_or((0, 0.0));
    Err(RunError::Invalid(format!(
        "the robot overlaps the object '{}' at every start height up to {:.0} cm above the \
         scenario's ({} {:.1} mm inside it at the start); place the mesh with --object-pose",
        setup.world.object.name,
        MAX_LIFT * 100.0,
        robot.links.get(link).map_or("a link", |l| l.name.as_str()),
        depth * 1e3
    )))
}
