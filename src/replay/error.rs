//! Errors of replay, re-simulation, log comparison and golden logs.
use std::path::PathBuf;

use crate::control::ControlError;
use crate::log::LogError;
use crate::model::ModelError;
use crate::scenario::{ConfigError, RunError};
use crate::sim::SimError;

/// Why a replay, a re-simulation, a diff or a golden check could not be done.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The log could not be opened or read.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The log's stored options, or the changes asked for, are not a valid configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The robot or world model stored in (or named by) the log cannot be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The kinematics model rejected a logged state.
    #[error("step {step}: {source}")]
    Sim {
        /// Step index of the logged frame.
        step: u64,
        /// What MuJoCo's side reported.
        source: SimError,
    },
    /// The kinematics model could not be built from the log.
    #[error("cannot build the kinematics model: {0}")]
    Kinematics(#[source] SimError),
    /// The controller failed on a logged input.
    #[error("controller failed at step {step} (t = {t:.3} s): {source}")]
    Control {
        /// Step index.
        step: u64,
        /// Time (s).
        t: f64,
        /// The controller's error.
        source: ControlError,
    },
    /// A re-simulation failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A header field does not hold what replay needs.
    #[error("log header: {0}")]
    Header(String),
    /// The log has no step at all.
    #[error("{} has no steps to replay", path.display())]
    NoSteps {
        /// The log.
        path: PathBuf,
    },
    /// A logged step does not fit the robot (vector sizes, link indices).
    #[error("step {step}: {message}")]
    Frame {
        /// Step index.
        step: u64,
        /// What is wrong.
        message: String,
    },
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A golden log is unknown.
    #[error("unknown golden log '{0}' (expected one of: {1})")]
    UnknownGolden(String, String),
}
