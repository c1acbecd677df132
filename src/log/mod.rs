//! MCAP logs: writing a run as it happens and reading it back.
//!
//! A log is one MCAP file (chunked, zstd) with palpate's own channels — the [`RunHeader`]
//! on [`topic::HEADER`] (JSON), one [`StepFrame`] per control step on [`topic::STEP`]
//! (protobuf), optionally one [`DynamicsFrame`] per step on [`topic::DYNAMICS`] (protobuf),
//! and, unless the run was killed, one [`RunFooter`] after the last step on
//! [`topic::FOOTER`] (JSON) — each with its schema stored in the file, and Foxglove channels for looking at the run ([`topic::TF`],
//! [`topic::SCENE`], [`topic::TACTILE_CLOUD`], [`topic::TACTILE_CONTACTS`]). The header's
//! fields are also in a `palpate.run` Metadata record. Timestamps are simulation time.
//! The footer's wall-clock time, measured by the caller, is the only figure that differs
//! between two runs of the same configuration.
//!
//! This module only converts records to bytes and back. It must not decide what to log or
//! when (the scenario's run loop does), and it never reads the wall clock, so the same run
//! gives the same log (up to the wall time the caller puts in the footer).
//!
//! Files:
//! - [`frame`] holds the records;
//! - [`writer`] holds [`LogWriter`], [`WriterOptions`], [`LogStats`];
//! - [`reader`] holds [`LogReader`], [`read_all_steps`], [`read_all`], streaming and tolerant
//!   of truncated files;
//! - [`error`] holds [`LogError`];
//! - [`step_row`] holds [`StepRow`], the per-step statistics written on [`topic::STATS`];
//! - [`tee`] holds [`Tee`], the second sink a writer feeds (the live server implements it);
//! - [`topic`] names the channels and schemas;
//! - [`schema`] builds the JSON Schemas of the JSON records;
//! - [`proto`] holds the protobuf messages of the binary channels and their descriptor;
//! - `proto_inputs` decodes a replay's steps into a reused record, without allocating;
//! - [`foxglove`] builds the Foxglove SDK's messages from palpate's records;
//! - [`cloud`] holds the voxel-deduplicated tactile point cloud;
//! - `lenient` decodes JSON `null` floats as NaN.
pub mod cloud;
pub mod error;
pub mod foxglove;
pub mod frame;
mod lenient;
pub mod proto;
mod proto_inputs;
pub mod reader;
pub mod schema;
pub mod step_row;
pub mod tee;
pub mod topic;
pub mod writer;

pub use cloud::TactileCloud;
pub use error::{LogError, LogResult};
pub use frame::{
    BodyPose, ContactForce, ContactRecord, DesiredPointRecord, DynamicsFrame, GuardRecord,
    ReplayFrame, RunFooter, RunHeader, SceneBody, ScenePrimitive, StepContacts, StepForces,
    StepFrame, StepInputs,
};
pub use proto::StepView;
pub use reader::{
    read_all, read_all_steps, ChunkGap, LogContents, LogReader, LogRecord, ReaderOptions,
};
pub use step_row::StepRow;
pub use tee::{Tee, TeeError, TeeSink, TeeSource};
pub use writer::{Discard, ExtraChannel, LogSink, LogStats, LogWriter, WriterOptions};
