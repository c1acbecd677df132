//! ROS 2 MCAP storage: channels with `ros2msg` schemas (the concatenated `.msg`
//! definitions) and `cdr` messages. MCAP files converted from ROS 1 (`ros1msg` schemas,
//! `ros1` messages) are read as well.
//!
//! An MCAP file is a magic, then records (an opcode byte, a `uint64` length, the content):
//! schemas, channels and messages, possibly grouped in chunks (uncompressed, zstd or lz4),
//! up to a data-end record; then a summary section (schemas, channels, statistics) located
//! by the footer at the end of the file.
//!
//! The records are parsed by the bounded scanner the run-log reader uses too
//! ([`crate::mcap_scan`]), not by the `mcap` crate, whose parser reserves the length a
//! string field declares before reading it (a damaged length makes it reserve up to
//! 4 GiB): every length is checked against the bytes of its enclosing record (or chunk, or
//! the file) before anything is allocated, a chunk's decompressed size may not exceed the
//! size it declares nor [`MAX_RECORD_BYTES`], and a chunk whose CRC fails is an error.
//!
//! Opening reads the summary for the channels, message counts and time range; a file
//! without one (a recorder killed before writing it) is scanned once instead. Messages
//! stream front to back, one decompressed chunk in memory at a time.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::error::{BagError, BagResult};
use super::msgdef::Dialect;
use super::storage::FileSummary;
use super::Connection;
use crate::mcap_scan::{
    op, parse_channel, parse_schema, Fields, Record, ScanError, ScanOptions, Scanner, SchemaRecord,
    RECORD_HEAD,
};

pub use crate::mcap_scan::MAGIC;

/// Largest record or decompressed chunk accepted (bytes).
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

/// A footer record: head and 20 bytes of content.
const FOOTER_RECORD: u64 = RECORD_HEAD + 20;

fn connection(schema: Option<&SchemaRecord>, topic: &str, encoding: &str) -> Connection {
    let (msgtype, definition, dialect) = match schema {
        Some(s) => {
            let dialect = if s.encoding == "ros1msg" {
                Dialect::Ros1
            } else {
                Dialect::Ros2
            };
            let def = matches!(s.encoding.as_str(), "ros2msg" | "ros1msg")
                .then(|| String::from_utf8_lossy(&s.data).into_owned());
            (s.name.clone(), def, dialect)
        }
        None => (String::new(), None, Dialect::Ros2),
    };
    Connection {
        topic: topic.into(),
        msgtype: msgtype.as_str().into(),
        definition,
        serialization_format: encoding.to_string(),
        dialect,
    }
}

fn io_error(path: &Path, source: std::io::Error) -> BagError {
    BagError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The summary section's schemas, channels and statistics, if the file has a complete one.
struct Summary {
    connections: Vec<(i64, Connection)>,
    counts: BTreeMap<i64, u64>,
    message_count: u64,
    start_ns: u64,
    end_ns: u64,
}

fn read_summary(path: &Path) -> BagResult<Option<Summary>> {
    let mut f = File::open(path).map_err(|e| io_error(path, e))?;
    let len = f.metadata().map_err(|e| io_error(path, e))?.len();
    if len < 8 + FOOTER_RECORD + 8 {
        return Ok(None);
    }
    let footer_at = len - 8 - FOOTER_RECORD;
    let mut tail = [0u8; (FOOTER_RECORD + 8) as usize];
    f.seek(SeekFrom::Start(footer_at))
        .map_err(|e| io_error(path, e))?;
    f.read_exact(&mut tail).map_err(|e| io_error(path, e))?;
    if &tail[FOOTER_RECORD as usize..] != MAGIC || tail[0] != op::FOOTER {
        return Ok(None);
    }
    let summary_start = u64::from_le_bytes(tail[9..17].try_into().unwrap_or_default());
    if summary_start < 8
        || summary_start >= footer_at
        || footer_at - summary_start > MAX_RECORD_BYTES
    {
        return Ok(None);
    }
    let mut buf = vec![0u8; (footer_at - summary_start) as usize];
    f.seek(SeekFrom::Start(summary_start))
        .map_err(|e| io_error(path, e))?;
    f.read_exact(&mut buf).map_err(|e| io_error(path, e))?;
    let mut schemas = BTreeMap::new();
    let mut channels = Vec::new();
    let mut stats = None;
    let mut r = Fields::new(&buf);
    while !r.is_empty() {
        let Ok(op) = r.array::<1>("opcode") else {
            return Ok(None);
        };
        let Ok(n) = r.u64("record length") else {
            return Ok(None);
        };
        let Ok(content) = r.take(n, "record") else {
            return Ok(None);
        };
        match op[0] {
            op::SCHEMA => match parse_schema(content) {
                Ok(s) => {
                    schemas.insert(s.id, s);
                }
                Err(_) => return Ok(None),
            },
            op::CHANNEL => match parse_channel(content) {
                Ok(c) => channels.push(c),
                Err(_) => return Ok(None),
            },
            op::STATISTICS => {
                let mut s = Fields::new(content);
                let parsed = (|| -> Result<_, String> {
                    let count = s.u64("message count")?;
                    s.take(2 + 4 + 4 + 4 + 4, "counts")?;
                    let start = s.u64("start")?;
                    let end = s.u64("end")?;
                    let map_len = s.u32("channel counts")?;
                    let map = s.take(u64::from(map_len), "channel counts")?;
                    let mut counts = BTreeMap::new();
                    let mut m = Fields::new(map);
                    while !m.is_empty() {
                        let id = m.u16("channel id")?;
                        let n = m.u64("channel count")?;
                        counts.insert(i64::from(id), n);
                    }
                    Ok((count, start, end, counts))
                })();
                match parsed {
                    Ok(p) => stats = Some(p),
                    Err(_) => return Ok(None),
                }
            }
            _ => {}
        }
    }
    let Some((message_count, start_ns, end_ns, counts)) = stats else {
        return Ok(None);
    };
    channels.sort_by_key(|c| c.id);
    let connections = channels
        .iter()
        .map(|c| {
            let conn = connection(schemas.get(&c.schema_id), &c.topic, &c.message_encoding);
            (i64::from(c.id), conn)
        })
        .collect();
    Ok(Some(Summary {
        connections,
        counts,
        message_count,
        start_ns,
        end_ns,
    }))
}

/// An open `.mcap` file.
#[derive(Debug)]
pub(crate) struct McapFile {
    path: PathBuf,
}

impl McapFile {
    /// Opens an `.mcap` file: its summary, or a scan without one.
    pub(crate) fn open(path: &Path) -> BagResult<(Self, FileSummary)> {
        // Check the magic before anything else.
        let stream = Stream::open(path)?;
        let file = McapFile {
            path: path.to_path_buf(),
        };
        if let Some(s) = read_summary(path)? {
            let any = s.message_count > 0;
            let fs = FileSummary {
                connections: s.connections,
                counts: Some(s.counts),
                start_ns: any.then_some(s.start_ns),
                end_ns: any.then_some(s.end_ns),
                damage: None,
            };
            return Ok((file, fs));
        }
        Ok((file, scan(stream)))
    }

    /// Streams the messages of the given channel ids (`None`: all).
    pub(crate) fn messages(&self, ids: Option<Vec<i64>>) -> BagResult<McapMessages> {
        Ok(McapMessages {
            stream: Stream::open(&self.path)?,
            wanted: ids,
        })
    }
}

/// Reads every record to learn the channels, counts and times. Damage stops the scan and
/// is kept in the summary.
fn scan(mut stream: Stream) -> FileSummary {
    let mut fs = FileSummary::default();
    let mut counts = BTreeMap::new();
    while let Some(event) = stream.next_event() {
        match event {
            Ok(Event::Channel(id, c)) => {
                if !fs.connections.iter().any(|(k, _)| *k == id) {
                    fs.connections.push((id, c));
                    counts.insert(id, 0u64);
                }
            }
            Ok(Event::Message {
                channel, time_ns, ..
            }) => {
                *counts.entry(channel).or_insert(0) += 1;
                fs.start_ns = Some(fs.start_ns.map_or(time_ns, |s| s.min(time_ns)));
                fs.end_ns = Some(fs.end_ns.map_or(time_ns, |s| s.max(time_ns)));
            }
            Err(e) => fs.damage = Some(e.to_string()),
        }
    }
    fs.counts = Some(counts);
    fs
}

enum Event {
    Channel(i64, Connection),
    Message {
        channel: i64,
        time_ns: u64,
        data: Vec<u8>,
    },
}

/// Reads the data section's records front to back, one chunk decompressed at a time.
struct Stream {
    path: PathBuf,
    scanner: Scanner<BufReader<File>>,
    schemas: BTreeMap<u16, SchemaRecord>,
}

impl Stream {
    fn open(path: &Path) -> BagResult<Self> {
        let f = File::open(path).map_err(|e| io_error(path, e))?;
        let len = f.metadata().map_err(|e| io_error(path, e))?.len();
        let opts = ScanOptions {
            max_record_bytes: MAX_RECORD_BYTES,
            check_crc: true,
            skip_damaged_chunks: false,
        };
        let scanner = Scanner::new(BufReader::with_capacity(1 << 16, f), Some(len), opts).map_err(
            |e| match e {
                ScanError::Io(e) => io_error(path, e),
                _ => BagError::NotABag {
                    path: path.to_path_buf(),
                    detail: "no MCAP magic".to_string(),
                },
            },
        )?;
        Ok(Stream {
            path: path.to_path_buf(),
            scanner,
            schemas: BTreeMap::new(),
        })
    }

    fn error(&self, e: ScanError) -> BagError {
        let path = self.path.clone();
        match e {
            ScanError::Io(e) => io_error(&path, e),
            ScanError::NotMcap(detail) => BagError::NotABag { path, detail },
            ScanError::Truncated { offset, detail } => BagError::Truncated {
                path,
                offset,
                detail,
            },
            ScanError::Corrupt { offset, detail } => BagError::Corrupt {
                path,
                offset,
                detail,
            },
            ScanError::Unsupported {
                offset,
                compression,
            } => BagError::Unsupported {
                path,
                detail: format!("chunk compression `{compression}` (chunk at byte {offset})"),
            },
        }
    }

    fn next_event(&mut self) -> Option<BagResult<Event>> {
        loop {
            let event = match self.scanner.next_record()? {
                Err(e) => return Some(Err(self.error(e))),
                Ok(Record::Schema(s)) => {
                    self.schemas.insert(s.id, s);
                    continue;
                }
                Ok(Record::Channel(c)) => Event::Channel(
                    i64::from(c.id),
                    connection(
                        self.schemas.get(&c.schema_id),
                        &c.topic,
                        &c.message_encoding,
                    ),
                ),
                Ok(Record::Message {
                    channel,
                    log_time,
                    data,
                    ..
                }) => Event::Message {
                    channel: i64::from(channel),
                    time_ns: log_time,
                    data: data.to_vec(),
                },
                Ok(_) => continue,
            };
            return Some(Ok(event));
        }
    }
}

/// Streaming iterator over one `.mcap` file's messages: (channel id, log time, data).
pub(crate) struct McapMessages {
    stream: Stream,
    wanted: Option<Vec<i64>>,
}

impl Iterator for McapMessages {
    type Item = BagResult<(i64, u64, Vec<u8>)>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.stream.next_event()? {
                Err(e) => return Some(Err(e)),
                Ok(Event::Channel(..)) => {}
                Ok(Event::Message {
                    channel,
                    time_ns,
                    data,
                }) => {
                    if self.wanted.as_ref().is_some_and(|w| !w.contains(&channel)) {
                        continue;
                    }
                    return Some(Ok((channel, time_ns, data)));
                }
            }
        }
    }
}
