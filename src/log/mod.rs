//! MCAP logs: writing a run as it happens and reading it back.
//!
//! A log is one MCAP file (chunked, zstd) with palpate's own JSON channels — the
//! [`RunHeader`] on [`topic::HEADER`], one [`StepFrame`] per control step on [`topic::STEP`],
//! optionally one [`DynamicsFrame`] per step on [`topic::DYNAMICS`] — each with a JSON Schema
//! stored in the file, and Foxglove channels for looking at the run ([`topic::TF`],
//! [`topic::SCENE`], [`topic::TACTILE_CLOUD`], [`topic::TACTILE_CONTACTS`]). The header's
//! fields are also in a `palpate.run` Metadata record. Timestamps are simulation time.
//!
//! This module only converts records to bytes and back. It must not decide what to log or
//! when (the scenario's run loop does), and it never reads the wall clock, so the same run
//! gives the same log.
//!
//! Files:
//! - [`frame`]: the records;
//! - [`writer`]: [`LogWriter`], [`WriterOptions`], [`LogStats`];
//! - [`reader`]: [`LogReader`], [`read_all_steps`], [`read_all`], streaming and tolerant of
//!   truncated files;
//! - [`error`]: [`LogError`];
//! - [`topic`]: channel and schema names;
//! - [`schema`]: JSON Schemas of the records;
//! - [`foxglove`]: Foxglove messages and their schemas;
//! - [`cloud`]: the voxel-deduplicated tactile point cloud;
//! - `lenient`: decoding JSON `null` floats as NaN.
pub mod cloud;
pub mod error;
pub mod foxglove;
pub mod frame;
mod lenient;
pub mod reader;
pub mod schema;
pub mod topic;
pub mod writer;

pub use cloud::TactileCloud;
pub use error::{LogError, LogResult};
pub use frame::{
    BodyPose, ContactRecord, DesiredPointRecord, DynamicsFrame, RunHeader, SceneBody,
    ScenePrimitive, StepFrame,
};
pub use reader::{read_all, read_all_steps, LogContents, LogReader, LogRecord, ReaderOptions};
pub use writer::{LogStats, LogWriter, WriterOptions};
