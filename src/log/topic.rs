//! Channel (topic) names and the schema names of palpate's own channels.

/// The [`RunHeader`](super::RunHeader), once, at t = 0.
pub const HEADER: &str = "/palpate/header";
/// One [`StepFrame`](super::StepFrame) per control step.
pub const STEP: &str = "/palpate/step";
/// One [`DynamicsFrame`](super::DynamicsFrame) per control step, when enabled.
pub const DYNAMICS: &str = "/palpate/dynamics";
/// The [`RunFooter`](super::RunFooter), once, after the last step (absent when the run was
/// killed).
pub const FOOTER: &str = "/palpate/footer";
/// One [`ReplayFrame`](super::ReplayFrame) per step of a replay log (`palpate replay --out`).
pub const REPLAY: &str = "/palpate/replay";
/// One [`StepRow`](super::StepRow) per control step: the contact count and forces
/// as plottable fields (Foxglove's Plot panel: `/palpate/stats.contacts`, `.max_force`).
pub const STATS: &str = "/palpate/stats";
/// `foxglove.Log`: phase changes, simulator warnings and errors of a run, as they happen.
pub const LOG: &str = "/log";
/// Label of the caller's own channels in errors ([`super::ExtraChannel`]); a robot run's raw
/// sensor messages are on `/robot` followed by their ROS topic (`/robot/lbr/joint_states`).
pub const EXTRA: &str = "/robot/*";
/// Prefix of the channels of a robot run's raw sensor messages.
pub const ROBOT_RAW_PREFIX: &str = "/robot";
/// `foxglove.FrameTransforms` from `world` to every body.
pub const TF: &str = "/tf";
/// `foxglove.SceneUpdate` with the shapes of every body, once, at t = 0.
pub const SCENE: &str = "/scene";
/// `foxglove.PointCloud` of every tactile contact position seen so far (voxel-deduplicated).
pub const TACTILE_CLOUD: &str = "/tactile/cloud";
/// `foxglove.SceneUpdate` with one arrow per current contact, along its normal.
pub const TACTILE_CONTACTS: &str = "/tactile/contacts";

/// Schema name of [`HEADER`].
pub const HEADER_SCHEMA: &str = "palpate.RunHeader";
/// Schema name of [`STEP`].
pub const STEP_SCHEMA: &str = "palpate.StepFrame";
/// Schema name of [`DYNAMICS`].
pub const DYNAMICS_SCHEMA: &str = "palpate.DynamicsFrame";
/// Schema name of [`REPLAY`].
pub const REPLAY_SCHEMA: &str = "palpate.ReplayFrame";
/// Schema name of [`STATS`].
pub const STATS_SCHEMA: &str = "palpate.StepStats";
/// Schema name of [`FOOTER`].
pub const FOOTER_SCHEMA: &str = "palpate.RunFooter";

/// Name of the MCAP Metadata record holding the header's fields as strings.
pub const RUN_METADATA: &str = "palpate.run";
/// Message encoding of the JSON channels ([`HEADER`], [`STATS`], [`FOOTER`]; in logs of
/// format 1, every channel).
pub const JSON: &str = "json";
/// Schema encoding of the JSON channels.
pub const JSON_SCHEMA: &str = "jsonschema";
/// Message and schema encoding of the binary channels ([`STEP`], [`DYNAMICS`], [`REPLAY`] and
/// the Foxglove channels, from log format 2 on).
pub const PROTOBUF: &str = "protobuf";

/// Version of the log format this build writes, recorded as `log_format` in the header:
/// 1 (no `log_format` field) had every channel in JSON; 2 has the step, dynamics and
/// replay channels in protobuf and the Foxglove channels as the Foxglove SDK's protobuf
/// messages. The reader reads both.
pub const LOG_FORMAT: u32 = 2;
/// The frame every pose, point and arrow is expressed in.
pub const WORLD_FRAME: &str = "world";
