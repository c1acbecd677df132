//! Exp 3 (section 5.1.3): exploration as in Exp 1 of two new objects, `create` (a concave
//! dust-bin cavity) and `mailbox` (many sharp edges), with the hands `hand1` (released joint
//! limits) and `hand2` (five fingers).
use rand_chacha::ChaCha8Rng;

use super::exp1::{explore_setup, max_half_extent, mesh_in_place_of};
use super::Setup;
use crate::model::{builtin_object, HandKind, ModelError};
use crate::scenario::RunConfig;

/// The objects of Exp 3.
pub const OBJECTS: [&str; 2] = ["create", "mailbox"];

/// The hands of Exp 3.
pub const HANDS: [HandKind; 2] = [HandKind::Hand1, HandKind::Hand2];

/// Builds Exp 3 on `object` for a hand: the Exp 1 exploration with the object's own
/// placement, waypoints at a radius fitted to its size. A user mesh object
/// (`cfg.object_mesh`) takes the place of `object`, its waypoints fitted to its size.
pub fn setup(
    hand: HandKind,
    object: &str,
    cfg: &RunConfig,
    rng: &mut ChaCha8Rng,
) -> Result<Setup, ModelError> {
    let o3 = &cfg.exp3;
    let mut o = cfg.exp1.clone();
    o.object_pos = match object {
        "mailbox" => o3.mailbox_pos,
        _ => o3.create_pos,
    };
    let mut spec = builtin_object(object)?;
    let mut pose = (o.object_pos, [1.0, 0.0, 0.0, 0.0]);
    if let Some(m) = &cfg.object_mesh {
        (spec, pose) = mesh_in_place_of(m, &spec, pose)?;
    }
    o.waypoint_radius = max_half_extent(&spec) + 0.06;
    o.waypoints = o3.waypoints;
    o.jitter = o3.jitter;
    o.start_height = o3.start_height;
    explore_setup(hand, spec, pose, &o, None, rng)
}
