//! [`FileSummary`]: what a ROS 2 storage file gives at opening, the one type the storage
//! readers ([`super::ros2_mcap`], [`super::ros2_sqlite`]) and the bag directory that
//! dispatches to them ([`super::ros2`]) share.
use std::collections::BTreeMap;

use super::Connection;

/// What one storage file gives at opening: its connections by local id, and (when asked
/// for or free) per-id counts and the time range.
#[derive(Debug, Default)]
pub(crate) struct FileSummary {
    pub connections: Vec<(i64, Connection)>,
    /// Local id → message count; `None` when not computed.
    pub counts: Option<BTreeMap<i64, u64>>,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub damage: Option<String>,
}
