//! [`BagError`]: everything that can go wrong opening, reading or decoding a bag.
//!
//! Each variant names what it is about (the file, the topic and type, the byte offset) so
//! that a message shown to a person says where the problem is without a backtrace.
use std::path::PathBuf;

/// Shorthand for results of this module.
pub type BagResult<T> = Result<T, BagError>;

/// An error of [`crate::bag`].
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file or directory could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// File or directory.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The path is not a bag of a format this module reads.
    #[error("{path}: not a ROS bag: {detail}")]
    NotABag {
        /// File or directory.
        path: PathBuf,
        /// What was found instead.
        detail: String,
    },
    /// The bag is of a known format, but uses a feature this module does not read
    /// (encryption, a compression, an older version).
    #[error("{path}: unsupported: {detail}")]
    Unsupported {
        /// File or directory.
        path: PathBuf,
        /// The feature.
        detail: String,
    },
    /// The file ends in the middle of a record (a recorder killed while writing, a copy
    /// cut short). Messages before `offset` were readable.
    #[error("{path}: truncated at byte {offset}: {detail}")]
    Truncated {
        /// File.
        path: PathBuf,
        /// Byte offset in the file where the missing data should have been.
        offset: u64,
        /// What was being read.
        detail: String,
    },
    /// The file's structure is damaged: a record, field or length that cannot be right.
    #[error("{path}: corrupt at byte {offset}: {detail}")]
    Corrupt {
        /// File.
        path: PathBuf,
        /// Byte offset in the file of the damaged record (for a record inside a chunk, the
        /// chunk's offset; `detail` gives the offset inside the chunk).
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// An SQLite error reading a ROS 2 `.db3` file.
    #[error("{path}: sqlite: {detail}")]
    Sqlite {
        /// File.
        path: PathBuf,
        /// The SQLite error.
        detail: String,
    },
    /// A ROS 2 `metadata.yaml` that cannot be parsed or lacks what a reader needs.
    #[error("{path}: metadata: {detail}")]
    Metadata {
        /// The `metadata.yaml` file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// A message definition that cannot be parsed or resolved.
    #[error("definition of {msgtype}: {detail}")]
    Definition {
        /// The type being defined (or the top-level type whose definition text is bad).
        msgtype: String,
        /// What is wrong, with the line where it applies.
        detail: String,
    },
    /// A topic's type has no definition in the bag and none is built in.
    #[error("topic {topic}: type {msgtype} has no definition in the bag and none is built in")]
    UnknownType {
        /// Topic.
        topic: String,
        /// Its type.
        msgtype: String,
    },
    /// A topic named in a filter is not in the bag.
    #[error("topic {topic} is not in the bag")]
    UnknownTopic {
        /// Topic.
        topic: String,
    },
    /// A message whose bytes do not match its definition.
    #[error("topic {topic} ({msgtype}), message at {time_ns} ns: {source}")]
    Decode {
        /// Topic.
        topic: String,
        /// Its type.
        msgtype: String,
        /// The message's time stamp in the bag (ns).
        time_ns: u64,
        /// What went wrong and where in the message.
        #[source]
        source: DecodeError,
    },
}

/// A message's bytes do not match its definition: where and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("at byte {offset} of {len}, field {field}: {detail}")]
pub struct DecodeError {
    /// Byte offset in the message data (for CDR, counted from the start of the data,
    /// including the 4-byte encapsulation header).
    pub offset: usize,
    /// Length of the message data.
    pub len: usize,
    /// Path of the field being read (`transforms.2.header.frame_id`), or `-` for the message.
    pub field: String,
    /// What went wrong.
    pub detail: String,
}
