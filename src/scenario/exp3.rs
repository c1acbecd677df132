//! Exp 3 (section 5.1.3): exploration as in Exp 1 of two new objects, `create` (a concave
//! dust-bin cavity) and `mailbox` (many sharp edges), with the hands `hand1` (released joint
//! limits) and `hand2` (five fingers).
use rand_chacha::ChaCha8Rng;

use super::exp1::explore_setup;
use super::Setup;
use crate::model::{builtin_object, HandKind, ModelError};
use crate::scenario::RunConfig;

/// The objects of Exp 3.
pub const OBJECTS: [&str; 2] = ["create", "mailbox"];

/// The hands of Exp 3.
pub const HANDS: [HandKind; 2] = [HandKind::Hand1, HandKind::Hand2];

/// Builds Exp 3 on `object` for a hand: the Exp 1 exploration with the object's own
/// placement, waypoints at a radius fitted to its size.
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
    let spec = builtin_object(object)?;
    let (lo, hi) = spec.world_aabb([0.0; 3], [1.0, 0.0, 0.0, 0.0]);
    let half = [
        (hi[0] - lo[0]) / 2.0,
        (hi[1] - lo[1]) / 2.0,
        (hi[2] - lo[2]) / 2.0,
    ];
    o.waypoint_radius = half[0].max(half[1]).max(half[2]) + 0.06;
    o.waypoints = o3.waypoints;
    o.jitter = o3.jitter;
    o.start_height = o3.start_height;
    explore_setup(hand, object, &o, None, rng)
}
