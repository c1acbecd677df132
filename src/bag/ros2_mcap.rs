//! ROS 2 MCAP storage: channels with `ros2msg` schemas (the concatenated `.msg`
//! definitions) and `cdr` messages. MCAP files converted from ROS 1 (`ros1msg` schemas,
//! `ros1` messages) are read as well.
//!
//! An MCAP file is a magic, then records (an opcode byte, a `uint64` length, the content):
//! schemas, channels and messages, possibly grouped in chunks (uncompressed, zstd or lz4),
//! up to a data-end record; then a summary section (schemas, channels, statistics) located
//! by the footer at the end of the file.
//!
//! The records are parsed here rather than by the `mcap` crate, whose parser reserves the
//! length a string field declares before reading it (a damaged length makes it reserve up
//! to 4 GiB). Here every length is checked against the bytes of its enclosing record (or
//! chunk, or the file) before anything is allocated, a chunk's decompressed size may not
//! exceed the size it declares nor [`MAX_RECORD_BYTES`], and chunk CRCs are not checked
//! (damage shows as decoding errors instead).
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
use super::ros2::FileSummary;
use super::Connection;

/// The file magic (also at the end of a complete file).
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Largest record or decompressed chunk accepted (bytes).
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_STATISTICS: u8 = 0x0b;
const OP_DATA_END: u8 = 0x0f;

/// Opcode and length of a record.
const RECORD_HEAD: u64 = 9;
/// A footer record: head and 20 bytes of content.
const FOOTER_RECORD: u64 = RECORD_HEAD + 20;

/// Bounded reads of a record's fields.
struct Fields<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    fn new(b: &'a [u8]) -> Self {
        Fields { b, pos: 0 }
    }

    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.b.len() - self.pos;
        if n > left as u64 {
            return Err(format!("{what} of {n} bytes, {left} left in the record"));
        }
        let s = &self.b[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let s = self.take(N as u64, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
        let n = self.u32(what)?;
        let s = self.take(u64::from(n), what)?;
        Ok(String::from_utf8_lossy(s).into_owned())
    }

    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.pos..];
        self.pos = self.b.len();
        s
    }
}

#[derive(Debug, Clone)]
struct SchemaRec {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

fn parse_schema(b: &[u8]) -> Result<(u16, SchemaRec), String> {
    let mut f = Fields::new(b);
    let id = f.u16("schema id")?;
    let name = f.string("schema name")?;
    let encoding = f.string("schema encoding")?;
    let n = f.u32("schema data")?;
    let data = f.take(u64::from(n), "schema data")?.to_vec();
    Ok((
        id,
        SchemaRec {
            name,
            encoding,
            data,
        },
    ))
}

/// A channel record: id, schema id, topic, message encoding (the metadata map is skipped).
fn parse_channel(b: &[u8]) -> Result<(u16, u16, String, String), String> {
    let mut f = Fields::new(b);
    let id = f.u16("channel id")?;
    let schema = f.u16("channel schema id")?;
    let topic = f.string("channel topic")?;
    let encoding = f.string("channel message encoding")?;
    Ok((id, schema, topic, encoding))
}

fn connection(schema: Option<&SchemaRec>, topic: &str, encoding: &str) -> Connection {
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
    if &tail[FOOTER_RECORD as usize..] != MAGIC || tail[0] != OP_FOOTER {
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
    while r.pos < buf.len() {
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
            OP_SCHEMA => match parse_schema(content) {
                Ok((id, s)) => {
                    schemas.insert(id, s);
                }
                Err(_) => return Ok(None),
            },
            OP_CHANNEL => match parse_channel(content) {
                Ok(c) => channels.push(c),
                Err(_) => return Ok(None),
            },
            OP_STATISTICS => {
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
                    while m.pos < map.len() {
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
    channels.sort_by_key(|c| c.0);
    let connections = channels
        .iter()
        .map(|(id, schema, topic, enc)| {
            (i64::from(*id), connection(schemas.get(schema), topic, enc))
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

enum Event<'a> {
    Channel(i64, Connection),
    Message {
        channel: i64,
        time_ns: u64,
        data: &'a [u8],
    },
}

/// Where an event's bytes are.
enum Step {
    Channel(i64, Connection),
    Message {
        channel: i64,
        time_ns: u64,
        in_chunk: bool,
        start: usize,
        len: usize,
    },
}

/// Reads the data section's records front to back, one chunk decompressed at a time.
struct Stream {
    path: PathBuf,
    r: BufReader<File>,
    pos: u64,
    len: u64,
    record: Vec<u8>,
    chunk: Vec<u8>,
    chunk_at: u64,
    chunk_pos: usize,
    in_chunk: bool,
    schemas: BTreeMap<u16, SchemaRec>,
    done: bool,
}

impl Stream {
    fn open(path: &Path) -> BagResult<Self> {
        let f = File::open(path).map_err(|e| io_error(path, e))?;
        let len = f.metadata().map_err(|e| io_error(path, e))?.len();
        let mut r = BufReader::with_capacity(1 << 16, f);
        let mut magic = [0u8; 8];
        if len < 8 || r.read_exact(&mut magic).is_err() || &magic != MAGIC {
            return Err(BagError::NotABag {
                path: path.to_path_buf(),
                detail: "no MCAP magic".to_string(),
            });
        }
        Ok(Stream {
            path: path.to_path_buf(),
            r,
            pos: 8,
            len,
            record: Vec::new(),
            chunk: Vec::new(),
            chunk_at: 0,
            chunk_pos: 0,
            in_chunk: false,
            schemas: BTreeMap::new(),
            done: false,
        })
    }

    fn corrupt(&self, offset: u64, detail: impl Into<String>) -> BagError {
        BagError::Corrupt {
            path: self.path.clone(),
            offset,
            detail: detail.into(),
        }
    }

    fn truncated(&self, detail: impl Into<String>) -> BagError {
        BagError::Truncated {
            path: self.path.clone(),
            offset: self.pos,
            detail: detail.into(),
        }
    }

    fn chunk_error(&self, at: usize, detail: impl std::fmt::Display) -> BagError {
        self.corrupt(
            self.chunk_at,
            format!("record at byte {at} of the chunk: {detail}"),
        )
    }

    fn next_event(&mut self) -> Option<BagResult<Event<'_>>> {
        if self.done {
            return None;
        }
        match self.step() {
            Ok(Some(Step::Channel(id, c))) => Some(Ok(Event::Channel(id, c))),
            Ok(Some(Step::Message {
                channel,
                time_ns,
                in_chunk,
                start,
                len,
            })) => {
                let buf = if in_chunk { &self.chunk } else { &self.record };
                Some(Ok(Event::Message {
                    channel,
                    time_ns,
                    data: &buf[start..start + len],
                }))
            }
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }

    fn step(&mut self) -> BagResult<Option<Step>> {
        loop {
            if self.in_chunk {
                if self.chunk_pos >= self.chunk.len() {
                    self.in_chunk = false;
                    continue;
                }
                let at = self.chunk_pos;
                let mut f = Fields::new(&self.chunk[at..]);
                let head =
                    (|| Ok::<_, String>((f.array::<1>("opcode")?[0], f.u64("record length")?)))();
                let (op, n) = head.map_err(|e| self.chunk_error(at, e))?;
                let content = f.take(n, "record").map_err(|e| self.chunk_error(at, e))?;
                let start = at + RECORD_HEAD as usize;
                self.chunk_pos = start + content.len();
                let step = Self::record_step(&mut self.schemas, op, content, true, start);
                let step = step.map_err(|e| self.chunk_error(at, e))?;
                if step.is_some() {
                    return Ok(step);
                }
                continue;
            }
            if self.pos >= self.len {
                return Err(self.truncated("the file ends without a data-end record"));
            }
            let at = self.pos;
            if self.len - self.pos < RECORD_HEAD {
                return Err(self.truncated("record head cut short"));
            }
            let mut head = [0u8; RECORD_HEAD as usize];
            self.r
                .read_exact(&mut head)
                .map_err(|e| io_error(&self.path, e))?;
            self.pos += RECORD_HEAD;
            let op = head[0];
            let n = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
            if n > self.len - self.pos {
                return Err(self.truncated(format!(
                    "record of {n} bytes at byte {at}, {} left in the file",
                    self.len - self.pos
                )));
            }
            match op {
                OP_DATA_END | OP_FOOTER => return Ok(None),
                OP_CHUNK | OP_SCHEMA | OP_CHANNEL | OP_MESSAGE => {
                    if n > MAX_RECORD_BYTES {
                        return Err(
                            self.corrupt(at, format!("record of {n} bytes, above the limit"))
                        );
                    }
                    self.record.clear();
                    self.record.resize(n as usize, 0);
                    self.r
                        .read_exact(&mut self.record)
                        .map_err(|e| io_error(&self.path, e))?;
                    self.pos += n;
                    if op == OP_CHUNK {
                        self.enter_chunk(at)?;
                        continue;
                    }
                    match Self::record_step(&mut self.schemas, op, &self.record, false, 0) {
                        Ok(Some(s)) => return Ok(Some(s)),
                        Ok(None) => continue,
                        Err(e) => return Err(self.corrupt(at, e)),
                    }
                }
                _ => {
                    let skip =
                        i64::try_from(n).map_err(|_| self.corrupt(at, "record too large"))?;
                    self.r
                        .seek_relative(skip)
                        .map_err(|e| io_error(&self.path, e))?;
                    self.pos += n;
                }
            }
        }
    }

    /// Handles a schema, channel or message record; `start` is where `content` lies in its
    /// buffer (the chunk, or the record buffer).
    fn record_step(
        schemas: &mut BTreeMap<u16, SchemaRec>,
        op: u8,
        content: &[u8],
        in_chunk: bool,
        start: usize,
    ) -> Result<Option<Step>, String> {
        match op {
            OP_SCHEMA => {
                let (id, s) = parse_schema(content)?;
                schemas.insert(id, s);
                Ok(None)
            }
            OP_CHANNEL => {
                let (id, schema, topic, enc) = parse_channel(content)?;
                let c = connection(schemas.get(&schema), &topic, &enc);
                Ok(Some(Step::Channel(i64::from(id), c)))
            }
            OP_MESSAGE => {
                let mut f = Fields::new(content);
                let channel = f.u16("channel id")?;
                f.u32("sequence")?;
                let time_ns = f.u64("log time")?;
                f.u64("publish time")?;
                let data = f.rest();
                Ok(Some(Step::Message {
                    channel: i64::from(channel),
                    time_ns,
                    in_chunk,
                    start: start + (content.len() - data.len()),
                    len: data.len(),
                }))
            }
            _ => Ok(None),
        }
    }

    /// Decompresses the chunk record in `record` (found at `at`) into `chunk`.
    fn enter_chunk(&mut self, at: u64) -> BagResult<()> {
        let mut f = Fields::new(&self.record);
        let parsed = (|| -> Result<_, String> {
            f.u64("start time")?;
            f.u64("end time")?;
            let size = f.u64("uncompressed size")?;
            f.u32("crc")?;
            let compression = f.string("compression")?;
            let n = f.u64("records length")?;
            let data = f.take(n, "records")?;
            Ok((size, compression, data))
        })();
        let (size, compression, data) =
            parsed.map_err(|e| self.corrupt(at, format!("chunk: {e}")))?;
        if size > MAX_RECORD_BYTES {
            return Err(self.corrupt(
                at,
                format!("chunk of {size} bytes uncompressed, above the limit"),
            ));
        }
        self.chunk.clear();
        let read = match compression.as_str() {
            "" => {
                self.chunk.extend_from_slice(data);
                Ok(0)
            }
            "zstd" => {
                self.chunk.reserve(size.min(64 << 20) as usize);
                zstd::stream::read::Decoder::new(data)
                    .and_then(|d| d.take(size + 1).read_to_end(&mut self.chunk))
            }
            "lz4" => {
                self.chunk.reserve(size.min(64 << 20) as usize);
                lz4::Decoder::new(data).and_then(|d| d.take(size + 1).read_to_end(&mut self.chunk))
            }
            other => {
                return Err(BagError::Unsupported {
                    path: self.path.clone(),
                    detail: format!("chunk compression `{other}` (chunk at byte {at})"),
                })
            }
        };
        read.map_err(|e| self.corrupt(at, format!("{compression} chunk: {e}")))?;
        if self.chunk.len() as u64 != size {
            return Err(self.corrupt(
                at,
                format!(
                    "chunk decompressed to {}{} bytes, it declares {size}",
                    self.chunk.len().min(size as usize + 1),
                    if self.chunk.len() as u64 > size {
                        " or more"
                    } else {
                        ""
                    }
                ),
            ));
        }
        self.chunk_at = at;
        self.chunk_pos = 0;
        self.in_chunk = true;
        Ok(())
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
                    return Some(Ok((channel, time_ns, data.to_vec())));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_lengths_are_checked_against_the_record() {
        let mut rec = 3u16.to_le_bytes().to_vec();
        rec.extend(4u32.to_le_bytes());
        rec.extend(b"a/Tb");
        rec.extend(7u32.to_le_bytes());
        rec.extend(b"ros2msg");
        rec.extend(2u32.to_le_bytes());
        rec.extend(b"xy");
        let (id, s) = parse_schema(&rec).unwrap();
        assert_eq!(
            (id, s.name.as_str(), s.encoding.as_str(), &s.data[..]),
            (3, "a/Tb", "ros2msg", &b"xy"[..])
        );
        for n in 0..rec.len() {
            assert!(parse_schema(&rec[..n]).is_err());
        }
        let mut bad = rec.clone();
        bad[2..6].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse_schema(&bad).unwrap_err();
        assert!(e.contains("4294967295 bytes"), "{e}");
    }
}
