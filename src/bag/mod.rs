//! Reading ROS 1 and ROS 2 bags, the way Python `rosbags` reads them: topics, counts and
//! time range, every message's bytes, and their decoding into [`Value`] trees from the
//! definitions the bag carries.
//!
//! [`open`] (or [`Bag::open`]) detects the format from the path:
//!
//! - a ROS 1 bag (`#ROSBAG V2.0`, chunks uncompressed, bz2 or lz4): [`ros1`];
//! - a ROS 2 bag directory (`metadata.yaml` and its storage files), or one storage file:
//!   SQLite `.db3` ([`ros2_sqlite`]) or MCAP with `ros2msg` schemas and `cdr` messages
//!   ([`ros2_mcap`]; MCAP files converted from ROS 1, with `ros1msg` schemas, read too).
//!
//! [`Bag::info`] gives the topics (sorted by name), their types and message counts and the
//! time range, from the bag's index or metadata where it has one. [`Bag::messages`] streams
//! the messages of all or some topics with flat memory: one decompressed ROS 1 chunk or
//! MCAP chunk at a time, SQLite rows one by one; each [`Message`] owns its bytes.
//! [`Bag::decode`] turns one into a [`Value`] with the [`Decoder`] compiled once per
//! connection from its definition ([`msgdef`]), falling back to a built-in table of common
//! types ([`types`]) for bags without definitions. [`mod@flatten`] turns values into leaf
//! columns for tabular export; [`Bag::walk`] gives the same leaves straight from the bytes,
//! without the tree ([`mod@walk`]), for exports that need nothing else.
//!
//! Order: ROS 1 and MCAP messages come in file order (chunk by chunk), SQLite messages by
//! time stamp; Python `rosbags` merges every format by time stamp, which gives the same order
//! for bags written in time order (as recorders do).
//!
//! Nothing here panics on bad input: truncated files, damaged records, lengths beyond the
//! data and definitions that do not match the bytes are [`BagError`]s naming the file, topic
//! and offset, and no length read from a file is allocated before it is checked against the
//! bytes actually there.
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

pub mod cdr;
pub mod decoder;
pub mod error;
pub mod flatten;
// The import needs the rest of palpate (log writer, model, simulator); the fuzz crate,
// which includes this module by path, builds without it.
#[cfg(not(palpate_fuzz))]
pub mod import;
mod layout;
pub mod msgdef;
pub mod ros1;
pub mod ros1ser;
pub mod ros2;
pub mod ros2_mcap;
pub mod ros2_sqlite;
mod storage;
pub mod tactile;
pub mod types;
pub mod value;
pub mod walk;
mod wire;

pub use decoder::{Decoder, Encoding};
pub use error::{BagError, BagResult, DecodeError};
pub use flatten::{flatten, leaves, shape, Column, ColumnType, Leaf, TopicSchema};
pub use msgdef::Dialect;
pub use value::{Duration, Struct, StructType, Time, Value};
pub use walk::{Shape, Visit};

/// The storage format of a bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Format {
    /// ROS 1 bag, version 2.0.
    #[serde(rename = "ros1")]
    Ros1,
    /// ROS 2 bag in SQLite storage (`.db3`).
    #[serde(rename = "ros2-sqlite3")]
    Ros2Sqlite3,
    /// ROS 2 bag in MCAP storage.
    #[serde(rename = "ros2-mcap")]
    Ros2Mcap,
}

/// A connection: one topic as one writer declared it, with its type and definition. A ROS 1
/// topic can have several connections (one per publisher); a ROS 2 topic has one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// Topic name.
    pub topic: Arc<str>,
    /// Type name as the bag spells it (`sensor_msgs/JointState` in ROS 1,
    /// `sensor_msgs/msg/JointState` in ROS 2).
    pub msgtype: Arc<str>,
    /// The definition text the bag carries for the type, if any.
    pub definition: Option<String>,
    /// Serialization format: `ros1` for ROS 1 bags, normally `cdr` for ROS 2.
    pub serialization_format: String,
    /// Dialect of the definition.
    pub dialect: Dialect,
}

/// A topic of [`BagInfo`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// Type name as the bag spells it (that of its first connection).
    pub msgtype: String,
    /// Number of messages.
    pub count: u64,
}

/// What a bag holds, from its index or metadata (or a scan, for a bag without either).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BagInfo {
    /// Storage format.
    pub format: Format,
    /// Topics, sorted by name.
    pub topics: Vec<TopicInfo>,
    /// Time stamp of the earliest message (ns since the epoch); `None` without messages.
    pub start_ns: Option<u64>,
    /// Time stamp of the latest message (ns, inclusive); `None` without messages.
    pub end_ns: Option<u64>,
    /// Number of messages.
    pub message_count: u64,
    /// Damage met while scanning a bag without index, if any: the counts stop before it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damage: Option<String>,
}

/// One message of a bag, with its undecoded bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Topic name.
    pub topic: Arc<str>,
    /// Type name as the bag spells it.
    pub msgtype: Arc<str>,
    /// Time stamp the recorder gave it (ns since the epoch).
    pub time_ns: u64,
    /// Serialized bytes (ROS 1 serialization or CDR, see [`Connection::serialization_format`]).
    pub data: Vec<u8>,
    /// Index of its connection in [`Bag::connections`].
    pub connection: usize,
}

/// What a storage reader found at opening.
#[derive(Debug, Default)]
pub(crate) struct Summary {
    pub connections: Vec<Connection>,
    /// Messages per connection.
    pub counts: Vec<u64>,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    /// Damage met while scanning (bags without an index or summary).
    pub damage: Option<String>,
}

/// A message from a storage reader: connection index, time, bytes.
#[derive(Debug)]
pub(crate) struct RawMessage {
    pub conn: usize,
    pub time_ns: u64,
    pub data: Vec<u8>,
}

#[derive(Debug)]
enum Backend {
    Ros1(ros1::Ros1Bag),
    Ros2(ros2::Ros2Bag),
}

/// Why a connection has no decoder (kept from opening, turned into a [`BagError`] on use).
#[derive(Debug, Clone)]
enum NoDecoder {
    UnknownType,
    Definition { msgtype: String, detail: String },
    Unsupported(String),
}

/// An open bag.
#[derive(Debug)]
pub struct Bag {
    path: PathBuf,
    format: Format,
    backend: Backend,
    summary: Summary,
    decoders: Vec<Result<Decoder, NoDecoder>>,
}

/// Opens the bag at `path`; see [`Bag::open`].
pub fn open(path: impl AsRef<Path>) -> BagResult<Bag> {
    Bag::open(path)
}

const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

impl Bag {
    /// Opens a bag: a ROS 1 `.bag` file, a ROS 2 bag directory (or its `metadata.yaml`), or
    /// a single ROS 2 `.db3` or `.mcap` file. The format is told from the file's first bytes,
    /// not its name. Reads the index or metadata and compiles a decoder per connection.
    pub fn open(path: impl AsRef<Path>) -> BagResult<Self> {
        let path = path.as_ref();
        let io = |source| BagError::Io {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        let (format, backend, summary) =
            if meta.is_dir() || path.file_name().is_some_and(|n| n == "metadata.yaml") {
                let dir = if meta.is_dir() {
                    path
                } else {
                    path.parent().unwrap_or(Path::new("."))
                };
                let (bag, format, summary) = ros2::Ros2Bag::open_dir(dir)?;
                (format, Backend::Ros2(bag), summary)
            } else {
                let mut head = [0u8; 16];
                let mut f = File::open(path).map_err(io)?;
                let mut n = 0;
                while n < head.len() {
                    match f.read(&mut head[n..]).map_err(io)? {
                        0 => break,
                        k => n += k,
                    }
                }
                let head = &head[..n];
                if head.starts_with(b"#ROSBAG V") {
                    let (bag, summary) = ros1::Ros1Bag::open(path)?;
                    (Format::Ros1, Backend::Ros1(bag), summary)
                } else if head.starts_with(ros2_mcap::MAGIC) || head.starts_with(SQLITE_MAGIC) {
                    let (bag, format, summary) = ros2::Ros2Bag::open_file(path)?;
                    (format, Backend::Ros2(bag), summary)
                } else {
                    return Err(BagError::NotABag {
                        path: path.to_path_buf(),
                        detail: if n == 0 {
                            "the file is empty".to_string()
                        } else {
                            "neither a ROS 1 bag, an MCAP file nor an SQLite database".to_string()
                        },
                    });
                }
            };
        let decoders = summary.connections.iter().map(compile).collect();
        Ok(Bag {
            path: path.to_path_buf(),
            format,
            backend,
            summary,
            decoders,
        })
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Storage format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The connections, in the bag's order; [`Message::connection`] indexes this.
    pub fn connections(&self) -> &[Connection] {
        &self.summary.connections
    }

    /// Topics (sorted by name) with type and count, and the time range.
    pub fn info(&self) -> BagInfo {
        let mut topics: Vec<TopicInfo> = Vec::new();
        for (c, &count) in self.summary.connections.iter().zip(&self.summary.counts) {
            match topics.iter_mut().find(|t| t.name == *c.topic) {
                Some(t) => t.count += count,
                None => topics.push(TopicInfo {
                    name: c.topic.to_string(),
                    msgtype: c.msgtype.to_string(),
                    count,
                }),
            }
        }
        topics.sort_by(|a, b| a.name.cmp(&b.name));
        BagInfo {
            format: self.format,
            message_count: topics.iter().map(|t| t.count).sum(),
            topics,
            start_ns: self.summary.start_ns,
            end_ns: self.summary.end_ns,
            damage: self.summary.damage.clone(),
        }
    }

    /// Streams the messages of the given topics (`None`: all). A topic that is not in the
    /// bag is an error. Damage met on the way is yielded as an error, after every message
    /// before it, and ends the stream.
    pub fn messages(&self, topics: Option<&[&str]>) -> BagResult<Messages<'_>> {
        let wanted = match topics {
            None => None,
            Some(names) => {
                for name in names {
                    if !self.summary.connections.iter().any(|c| &*c.topic == *name) {
                        return Err(BagError::UnknownTopic {
                            topic: name.to_string(),
                        });
                    }
                }
                Some(
                    self.summary
                        .connections
                        .iter()
                        .map(|c| names.contains(&&*c.topic))
                        .collect::<Vec<bool>>(),
                )
            }
        };
        let inner = match &self.backend {
            Backend::Ros1(b) => MessagesInner::Ros1(Box::new(b.messages(wanted)?)),
            Backend::Ros2(b) => MessagesInner::Ros2(b.messages(wanted)?),
        };
        Ok(Messages { bag: self, inner })
    }

    /// The decoder of a connection, compiled at opening.
    pub fn decoder(&self, connection: usize) -> BagResult<&Decoder> {
        let c = self
            .summary
            .connections
            .get(connection)
            .ok_or_else(|| BagError::UnknownTopic {
                topic: format!("(connection {connection})"),
            })?;
        match self.decoders.get(connection) {
            Some(Ok(d)) => Ok(d),
            Some(Err(NoDecoder::UnknownType)) | None => Err(BagError::UnknownType {
                topic: c.topic.to_string(),
                msgtype: c.msgtype.to_string(),
            }),
            Some(Err(NoDecoder::Definition { msgtype, detail })) => Err(BagError::Definition {
                msgtype: msgtype.clone(),
                detail: format!("{detail} (topic {})", c.topic),
            }),
            Some(Err(NoDecoder::Unsupported(detail))) => Err(BagError::Unsupported {
                path: self.path.clone(),
                detail: format!("topic {}: {detail}", c.topic),
            }),
        }
    }

    /// Decodes a message of this bag.
    pub fn decode(&self, message: &Message) -> BagResult<Value> {
        let d = self.decoder(message.connection)?;
        d.decode(&message.data).map_err(|source| BagError::Decode {
            topic: message.topic.to_string(),
            msgtype: message.msgtype.to_string(),
            time_ns: message.time_ns,
            source,
        })
    }

    /// Walks a message of this bag ([`mod@walk`]): its leaves and array lengths go to `v`
    /// as they are read, without a [`Value`]; the errors are [`Self::decode`]'s.
    pub fn walk(&self, message: &Message, v: &mut impl Visit) -> BagResult<()> {
        let d = self.decoder(message.connection)?;
        d.walk(&message.data, v).map_err(|source| BagError::Decode {
            topic: message.topic.to_string(),
            msgtype: message.msgtype.to_string(),
            time_ns: message.time_ns,
            source,
        })
    }
}

fn compile(c: &Connection) -> Result<Decoder, NoDecoder> {
    let encoding = match c.serialization_format.as_str() {
        "ros1" => Encoding::Ros1,
        "cdr" => Encoding::Cdr,
        other => {
            return Err(NoDecoder::Unsupported(format!(
                "serialization format `{other}`"
            )))
        }
    };
    let text = c.definition.as_deref();
    if text.is_none_or(|t| t.trim().is_empty()) {
        let known = msgdef::normalize_type_name(&c.msgtype)
            .ok()
            .and_then(|n| types::builtin(&n, c.dialect));
        if known.is_none() && text.is_none() {
            return Err(NoDecoder::UnknownType);
        }
    }
    Decoder::from_text(&c.msgtype, text, c.dialect, encoding).map_err(|e| match e {
        BagError::Definition { msgtype, detail } => NoDecoder::Definition { msgtype, detail },
        other => NoDecoder::Definition {
            msgtype: c.msgtype.to_string(),
            detail: other.to_string(),
        },
    })
}

enum MessagesInner<'b> {
    Ros1(Box<ros1::Ros1Messages<'b>>),
    Ros2(ros2::Ros2Messages<'b>),
}

/// Streaming iterator over a bag's messages ([`Bag::messages`]).
pub struct Messages<'b> {
    bag: &'b Bag,
    inner: MessagesInner<'b>,
}

impl Iterator for Messages<'_> {
    type Item = BagResult<Message>;

    fn next(&mut self) -> Option<Self::Item> {
        let raw = match &mut self.inner {
            MessagesInner::Ros1(m) => m.next()?,
            MessagesInner::Ros2(m) => m.next()?,
        };
        Some(raw.map(|r| {
            let c = &self.bag.summary.connections[r.conn];
            Message {
                topic: c.topic.clone(),
                msgtype: c.msgtype.clone(),
                time_ns: r.time_ns,
                data: r.data,
                connection: r.conn,
            }
        }))
    }
}
