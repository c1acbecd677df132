//! [`RobotError`]: why a robot file, the bridge or the simulated robot failed.
use std::path::PathBuf;

/// An error of the robot bridge or the simulated robot.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A robot file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A robot file is malformed or does not fit the model; nothing was commanded.
    #[error("robot file {file}: {message}")]
    File {
        /// The file (or `builtin:NAME`).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The DDS layer failed.
    #[error("ROS 2 ({what}): {message}")]
    Dds {
        /// What was being done.
        what: String,
        /// The DDS error.
        message: String,
    },
    /// A message from the robot does not fit the robot file.
    #[error("{topic}: {message}")]
    Message {
        /// Topic.
        topic: String,
        /// What is wrong.
        message: String,
    },
    /// The robot did not send what was needed in time.
    #[error("timed out: {0}")]
    Timeout(String),
    /// A fault specification (`--fault KIND@T`) is malformed.
    #[error("fault `{spec}`: {message}")]
    Fault {
        /// The specification.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The run could not be set up or stopped on an error.
    #[error(transparent)]
    Run(#[from] crate::scenario::RunError),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// Writing the log failed.
    #[error(transparent)]
    Log(#[from] crate::log::LogError),
    /// A record file could not be written.
    #[error("record {}: {source}", path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

impl RobotError {
    pub(crate) fn dds(what: impl Into<String>, e: impl std::fmt::Display) -> Self {
        RobotError::Dds {
            what: what.into(),
            message: e.to_string(),
        }
    }
}
