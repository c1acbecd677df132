//! [`LogError`]: everything that can go wrong while writing or reading a log, each variant
//! naming the file, the channel or the step where it happened.
use std::io;
use std::path::PathBuf;

use thiserror::Error;

/// An error of the logging subsystem.
///
/// Damage to a log that was readable up to some point ([`LogError::Truncated`],
/// [`LogError::Corrupt`], [`LogError::Decode`]) carries `at_step`, the number of complete
/// steps that were read before it; see [`LogError::is_damage`].
#[derive(Debug, Error)]
pub enum LogError {
    /// The log file could not be created (missing directory, permissions, ...).
    #[error("cannot create log file {}: {source}", path.display())]
    Create {
        /// The file we tried to create.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The log file could not be opened for reading.
    #[error("cannot open log file {}: {source}", path.display())]
    Open {
        /// The file we tried to open.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// An I/O error while writing or reading an open log.
    #[error("I/O error on log file {}: {source}", path.display())]
    Io {
        /// The log file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The MCAP writer refused a record or failed to write it.
    #[error("MCAP writer error on {}: {source}", path.display())]
    Mcap {
        /// The log file.
        path: PathBuf,
        /// The MCAP library's error.
        source: mcap::McapError,
    },
    /// A record was written after the [`RunFooter`](super::RunFooter), which must be the last
    /// one (and is written once).
    #[error("cannot write {what} to {}: the run footer was already written", path.display())]
    AfterFooter {
        /// The log file.
        path: PathBuf,
        /// What was being written (`a step`, `the footer`, ...).
        what: &'static str,
    },
    /// A channel could not be advertised on the second sink of the writer (the live server,
    /// see [`Tee`](super::Tee)); its own message.
    #[error(transparent)]
    Tee(super::tee::TeeError),
    /// A record could not be encoded as JSON.
    #[error("cannot encode a message for channel {channel}: {source}")]
    Encode {
        /// The channel the message was meant for.
        channel: &'static str,
        /// The JSON encoder's error.
        source: serde_json::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{} is not an MCAP file: {detail}", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        detail: String,
    },
    /// The log has no message on a channel it must have, before the first step.
    #[error("{}: no message on channel {channel} before the first step", path.display())]
    MissingChannel {
        /// The file.
        path: PathBuf,
        /// The missing channel (for example [`crate::log::topic::HEADER`]).
        channel: &'static str,
    },
    /// The log ends in the middle of a record or chunk (a run killed mid-way, a partial copy).
    /// Every step before the cut was read.
    #[error(
        "{}: log truncated after {at_step} complete steps (byte {offset}): {detail}",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Number of complete steps read before the cut.
        at_step: u64,
        /// Number of bytes of the file consumed when the cut was noticed.
        offset: u64,
        /// The MCAP reader's diagnosis.
        detail: String,
    },
    /// The log has a damaged record (bad CRC, impossible length, unparsable record). Every
    /// step before the damage was read.
    #[error(
        "{}: log corrupt after {at_step} complete steps (byte {offset}): {detail}",
        path.display()
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Number of complete steps read before the damage.
        at_step: u64,
        /// Number of bytes of the file consumed when the damage was noticed.
        offset: u64,
        /// The MCAP reader's diagnosis.
        detail: String,
    },
    /// Chunks of the log were damaged (a failed CRC) and skipped: every other step was read
    /// (reported once, after the last of them).
    #[error(
        "{}: {chunks} damaged chunk(s) skipped, {lost_steps} steps lost (the first at byte {first_offset}, {detail}); the other {at_step} steps were read",
        path.display()
    )]
    DamagedChunks {
        /// The file.
        path: PathBuf,
        /// Chunks skipped.
        chunks: u32,
        /// Steps they held (from their message indexes).
        lost_steps: u64,
        /// Steps read, all of them intact.
        at_step: u64,
        /// Where the first damaged chunk starts (bytes).
        first_offset: u64,
        /// The first one: the steps read before it and what is wrong with it.
        detail: String,
    },
    /// A message passed the MCAP checks but its payload is not the record its channel says
    /// (a log from an incompatible version, or a foreign writer).
    #[error(
        "{}: cannot decode message {sequence} on channel {channel} after {at_step} steps: {detail}",
        path.display()
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// The message's channel.
        channel: String,
        /// The message's sequence number.
        sequence: u32,
        /// Number of complete steps read before this message.
        at_step: u64,
        /// The decoder's error.
        detail: String,
    },
}

impl LogError {
    /// Whether this error reports damage to a log that was readable up to some step (the
    /// steps before it are valid), rather than a failure to open or write it.
    pub fn is_damage(&self) -> bool {
        matches!(
            self,
            LogError::Truncated { .. }
                | LogError::Corrupt { .. }
                | LogError::Decode { .. }
                | LogError::DamagedChunks { .. }
        )
    }

    /// For damage, the number of complete steps read before it.
    pub fn at_step(&self) -> Option<u64> {
        match self {
            LogError::Truncated { at_step, .. }
            | LogError::Corrupt { at_step, .. }
            | LogError::Decode { at_step, .. }
            | LogError::DamagedChunks { at_step, .. } => Some(*at_step),
            _ => None,
        }
    }
}

/// `Result` with a [`LogError`].
pub type LogResult<T> = Result<T, LogError>;
