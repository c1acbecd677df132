//! Reader of ROS 1 bags, format version 2.0.
//!
//! A bag is `#ROSBAG V2.0\n` and a sequence of records, each a `uint32`-prefixed header of
//! `uint32`-prefixed `name=value` fields (`op` gives the record type) and a
//! `uint32`-prefixed data part. After the bag header (`op=03`, padded to 4096 bytes) come the
//! chunks (`op=05`: `compression` none, bz2 or lz4, and `size`, the uncompressed size), each
//! holding connection records (`op=07`, the topic, type and definition the first time a
//! connection is used) and message records (`op=02`: `conn` and `time`), and each followed by
//! its per-connection index records (`op=04`). At `index_pos` the index section repeats every
//! connection and gives one chunk-info record (`op=06`) per chunk, with its time range and
//! message count per connection.
//!
//! Opening reads the bag header and the index section: connections, per-topic counts and the
//! time range come from there without touching the chunks. A bag without index (a recorder
//! killed before closing it) or with a damaged one is scanned once instead, chunk by chunk.
//! Messages are then read by walking the chunks in file order, one decompressed chunk in
//! memory at a time (bz2 chunks, slow to decompress, are decompressed a few ahead on worker
//! threads: [`prefetch`]); chunks without a wanted connection are skipped undecompressed. Every
//! length read from the file is checked against the bytes left in the file (or chunk) before
//! anything is allocated, and a decompressed chunk may not exceed its declared size nor
//! [`MAX_CHUNK_BYTES`].
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::error::{BagError, BagResult};
use super::msgdef::Dialect;
use super::{Connection, Summary};

mod prefetch;
use prefetch::Prefetch;

/// The file magic.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// Largest chunk accepted, compressed or not (bytes).
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Largest record header accepted (bytes).
const MAX_HEADER_BYTES: u64 = 16 << 20;

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// The fields of a record header, in file order.
#[derive(Debug)]
struct Fields<'a>(Vec<(&'a [u8], &'a [u8])>);

impl<'a> Fields<'a> {
    fn parse(header: &'a [u8]) -> Result<Self, String> {
        let mut out = Vec::new();
        let mut rest = header;
        while !rest.is_empty() {
            let (len, tail) = split_u32(rest).ok_or("header field length cut short")?;
            let len = len as usize;
            if len > tail.len() {
                return Err(format!(
                    "header field of {len} bytes, {} left in the header",
                    tail.len()
                ));
            }
            let (field, tail) = tail.split_at(len);
            let eq = field
                .iter()
                .position(|&b| b == b'=')
                .ok_or("header field without `=`")?;
            out.push((&field[..eq], &field[eq + 1..]));
            rest = tail;
        }
        Ok(Fields(out))
    }

    fn get(&self, name: &str) -> Option<&'a [u8]> {
        self.0
            .iter()
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v)
    }

    fn bytes(&self, name: &str) -> Result<&'a [u8], String> {
        self.get(name).ok_or_else(|| format!("no `{name}` field"))
    }

    fn fixed<const N: usize>(&self, name: &str) -> Result<[u8; N], String> {
        let v = self.bytes(name)?;
        v.try_into()
            .map_err(|_| format!("field `{name}` has {} bytes, not {N}", v.len()))
    }

    fn op(&self) -> Result<u8, String> {
        Ok(self.fixed::<1>("op")?[0])
    }

    fn u32(&self, name: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.fixed(name)?))
    }

    fn u64(&self, name: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.fixed(name)?))
    }

    /// A `time` field (seconds, nanoseconds) in nanoseconds.
    fn time(&self, name: &str) -> Result<u64, String> {
        let b: [u8; 8] = self.fixed(name)?;
        Ok(time_ns(&b))
    }

    fn string(&self, name: &str) -> Result<String, String> {
        Ok(String::from_utf8_lossy(self.bytes(name)?).into_owned())
    }
}

fn time_ns(b: &[u8; 8]) -> u64 {
    let sec = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let nsec = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
    u64::from(sec) * 1_000_000_000 + u64::from(nsec)
}

fn split_u32(b: &[u8]) -> Option<(u32, &[u8])> {
    let (head, tail) = b.split_first_chunk::<4>()?;
    Some((u32::from_le_bytes(*head), tail))
}

/// A chunk-info record of the index.
#[derive(Debug, Clone)]
struct ChunkInfo {
    pos: u64,
    start_ns: u64,
    end_ns: u64,
    /// (connection id, message count).
    counts: Vec<(u32, u32)>,
}

/// A connection as the file gives it.
#[derive(Debug, Clone)]
struct RawConnection {
    id: u32,
    topic: String,
    msgtype: String,
    definition: String,
}

fn parse_connection(fields: &Fields<'_>, data: &[u8]) -> Result<RawConnection, String> {
    let id = fields.u32("conn")?;
    let topic = fields.string("topic")?;
    let inner = Fields::parse(data).map_err(|e| format!("connection {id}: {e}"))?;
    Ok(RawConnection {
        id,
        topic: inner.string("topic").unwrap_or(topic),
        msgtype: inner
            .string("type")
            .map_err(|e| format!("connection {id}: {e}"))?,
        definition: inner.string("message_definition").unwrap_or_default(),
    })
}

/// An open ROS 1 bag: where its records are and how connection ids map to connections.
#[derive(Debug)]
pub(crate) struct Ros1Bag {
    path: PathBuf,
    /// Offset of the first record after the bag header.
    data_start: u64,
    /// Where the chunks end: the index position, or the file's end without an index.
    data_end: u64,
    /// Connection id → index in the bag's connections.
    conn_index: BTreeMap<u32, usize>,
    /// Chunk position → ids of the connections it holds (from the index).
    chunk_conns: BTreeMap<u64, Vec<u32>>,
    /// The index position, when the file ends before it.
    missing_index: Option<u64>,
}

/// Reads records sequentially from the file, tracking the position.
struct FileCursor {
    path: PathBuf,
    r: BufReader<File>,
    pos: u64,
    len: u64,
}

impl FileCursor {
    fn open(path: &Path) -> BagResult<Self> {
        let io = |source| BagError::Io {
            path: path.to_path_buf(),
            source,
        };
        let f = File::open(path).map_err(io)?;
        let len = f.metadata().map_err(io)?.len();
        Ok(FileCursor {
            path: path.to_path_buf(),
            r: BufReader::with_capacity(1 << 16, f),
            pos: 0,
            len,
        })
    }

    fn io(&self, source: std::io::Error) -> BagError {
        BagError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn seek(&mut self, pos: u64) -> BagResult<()> {
        self.r.seek(SeekFrom::Start(pos)).map_err(|e| self.io(e))?;
        self.pos = pos;
        Ok(())
    }

    fn remaining(&self) -> u64 {
        self.len.saturating_sub(self.pos)
    }

    fn truncated(&self, detail: impl Into<String>) -> BagError {
        BagError::Truncated {
            path: self.path.clone(),
            offset: self.pos,
            detail: detail.into(),
        }
    }

    fn corrupt(&self, offset: u64, detail: impl Into<String>) -> BagError {
        BagError::Corrupt {
            path: self.path.clone(),
            offset,
            detail: detail.into(),
        }
    }

    /// Reads `n` bytes into `buf` (resized), after checking they are in the file.
    fn read_into(&mut self, n: u64, buf: &mut Vec<u8>, what: &str) -> BagResult<()> {
        if n > self.remaining() {
            return Err(self.truncated(format!(
                "{what} of {n} bytes, {} left in the file",
                self.remaining()
            )));
        }
        buf.clear();
        buf.resize(n as usize, 0);
        self.r.read_exact(buf).map_err(|e| self.io(e))?;
        self.pos += n;
        Ok(())
    }

    fn read_u32(&mut self, what: &str) -> BagResult<u32> {
        let mut b = [0u8; 4];
        if self.remaining() < 4 {
            return Err(self.truncated(format!("{what} cut short")));
        }
        self.r.read_exact(&mut b).map_err(|e| self.io(e))?;
        self.pos += 4;
        Ok(u32::from_le_bytes(b))
    }

    fn skip(&mut self, n: u64, what: &str) -> BagResult<()> {
        if n > self.remaining() {
            return Err(self.truncated(format!(
                "{what} of {n} bytes, {} left in the file",
                self.remaining()
            )));
        }
        let n = i64::try_from(n).map_err(|_| self.corrupt(self.pos, "record too large"))?;
        self.r.seek_relative(n).map_err(|e| self.io(e))?;
        self.pos += n as u64;
        Ok(())
    }

    /// Reads a record's header into `header`; returns the record's offset and its data
    /// length (the data is next in the file).
    fn record_header(&mut self, header: &mut Vec<u8>) -> BagResult<(u64, u64)> {
        let at = self.pos;
        let len = self.read_u32("record header length")?;
        if u64::from(len) > MAX_HEADER_BYTES {
            return Err(self.corrupt(at, format!("record header of {len} bytes")));
        }
        self.read_into(u64::from(len), header, "record header")?;
        let data_len = self.read_u32("record data length")?;
        Ok((at, u64::from(data_len)))
    }
}

/// What the scan of one record found.
enum Event<'a> {
    Connection(RawConnection),
    Message {
        conn: u32,
        time_ns: u64,
        data: &'a [u8],
    },
}

/// An event located in the scanner's buffers.
enum Step {
    Connection(RawConnection),
    Message {
        conn: u32,
        time_ns: u64,
        in_chunk: bool,
        start: usize,
        len: usize,
    },
}

/// Walks the records from the first chunk to the index, decompressing one chunk at a time.
struct Scanner {
    file: FileCursor,
    end: u64,
    header: Vec<u8>,
    /// The data of the current file record (a chunk's compressed data, a message).
    record: Vec<u8>,
    chunk: Vec<u8>,
    chunk_at: u64,
    chunk_pos: usize,
    in_chunk: bool,
    /// Chunks not to decompress (none of their connections is wanted).
    skip: BTreeSet<u64>,
    /// The positions of the chunks to read, in file order, when the index lists them
    /// (empty for a scan without index): what [`Prefetch`] may decompress ahead.
    chunks: Vec<u64>,
    /// bz2 chunks being decompressed ahead, from the first bz2 chunk on.
    prefetch: Option<Prefetch>,
    /// Whether a prefetch was started (it is started once, and not again after it ends).
    prefetched: bool,
    /// The index position of a bag whose file ends before it: reaching the end is then
    /// truncation.
    missing_index: Option<u64>,
    done: bool,
}

impl Scanner {
    fn new(
        path: &Path,
        start: u64,
        end: u64,
        skip: BTreeSet<u64>,
        chunks: Vec<u64>,
        missing_index: Option<u64>,
    ) -> BagResult<Self> {
        let mut file = FileCursor::open(path)?;
        file.seek(start)?;
        Ok(Scanner {
            end: end.min(file.len),
            file,
            header: Vec::new(),
            record: Vec::new(),
            chunk: Vec::new(),
            chunk_at: 0,
            chunk_pos: 0,
            in_chunk: false,
            skip,
            chunks,
            prefetch: None,
            prefetched: false,
            missing_index,
            done: false,
        })
    }

    fn chunk_error(&self, at: usize, detail: impl std::fmt::Display) -> BagError {
        self.file.corrupt(
            self.chunk_at,
            format!("record at byte {at} of the chunk: {detail}"),
        )
    }

    /// The next connection or message, in file order; `None` at the end of the data. After
    /// an error, `None`.
    fn next_event(&mut self) -> Option<BagResult<Event<'_>>> {
        if self.done {
            return None;
        }
        match self.step() {
            Ok(Some(Step::Connection(c))) => Some(Ok(Event::Connection(c))),
            Ok(Some(Step::Message {
                conn,
                time_ns,
                in_chunk,
                start,
                len,
            })) => {
                let buf = if in_chunk { &self.chunk } else { &self.record };
                Some(Ok(Event::Message {
                    conn,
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
                } else if let Some(step) = self.chunk_record()? {
                    return Ok(Some(step));
                }
                continue;
            }
            if self.file.pos >= self.end {
                if let Some(index) = self.missing_index {
                    return Err(self.file.truncated(format!(
                        "the file ends before the index its header places at byte {index}"
                    )));
                }
                return Ok(None);
            }
            if let Some(step) = self.file_record()? {
                return Ok(Some(step));
            }
        }
    }

    /// Parses the record at `chunk_pos` in the current chunk.
    fn chunk_record(&mut self) -> BagResult<Option<Step>> {
        let at = self.chunk_pos;
        let rest = &self.chunk[at..];
        let (hlen, tail) = split_u32(rest).ok_or_else(|| self.chunk_error(at, "cut short"))?;
        let hlen = hlen as usize;
        if hlen > tail.len() {
            return Err(
                self.chunk_error(at, format!("header of {hlen} bytes, {} left", tail.len()))
            );
        }
        let (header, tail) = tail.split_at(hlen);
        let (dlen, tail) =
            split_u32(tail).ok_or_else(|| self.chunk_error(at, "data length cut short"))?;
        let dlen = dlen as usize;
        if dlen > tail.len() {
            return Err(self.chunk_error(at, format!("data of {dlen} bytes, {} left", tail.len())));
        }
        let data = &tail[..dlen];
        let start = at + 8 + hlen;
        let fields = Fields::parse(header).map_err(|e| self.chunk_error(at, e))?;
        let step = match fields.op().map_err(|e| self.chunk_error(at, e))? {
            OP_MSG_DATA => Some(Step::Message {
                conn: fields.u32("conn").map_err(|e| self.chunk_error(at, e))?,
                time_ns: fields.time("time").map_err(|e| self.chunk_error(at, e))?,
                in_chunk: true,
                start,
                len: dlen,
            }),
            OP_CONNECTION => Some(Step::Connection(
                parse_connection(&fields, data).map_err(|e| self.chunk_error(at, e))?,
            )),
            _ => None,
        };
        self.chunk_pos = start + dlen;
        Ok(step)
    }

    /// Reads the record at the file position: enters a chunk, or returns a top-level
    /// connection or message.
    fn file_record(&mut self) -> BagResult<Option<Step>> {
        let (at, dlen) = self.file.record_header(&mut self.header)?;
        let fields = Fields::parse(&self.header).map_err(|e| self.file.corrupt(at, e))?;
        let op = fields.op().map_err(|e| self.file.corrupt(at, e))?;
        match op {
            OP_CHUNK => {
                if self.skip.contains(&at) {
                    self.file.skip(dlen, "chunk data")?;
                    return Ok(None);
                }
                let (compression, size) =
                    chunk_header(&fields, dlen).map_err(|e| self.file.corrupt(at, e))?;
                if let Some(prefetch) = &mut self.prefetch {
                    match prefetch.take(at, size) {
                        Some(data) => {
                            self.file.skip(dlen, "chunk data")?;
                            self.chunk = data;
                            self.chunk_at = at;
                            self.chunk_pos = 0;
                            self.in_chunk = true;
                            return Ok(None);
                        }
                        None => self.prefetch = None,
                    }
                } else if compression == "bz2" && !self.prefetched {
                    // The chunks after this one, on the workers, while this one is read here.
                    self.prefetched = true;
                    let later: Vec<u64> = self.chunks.iter().copied().filter(|&p| p > at).collect();
                    if !later.is_empty() {
                        self.prefetch =
                            Some(Prefetch::start(&self.file.path, later, prefetch::workers()));
                    }
                }
                self.file.read_into(dlen, &mut self.record, "chunk data")?;
                if compression == "none" {
                    std::mem::swap(&mut self.record, &mut self.chunk);
                } else {
                    decompress(&compression, &self.record, size, &mut self.chunk).map_err(|e| {
                        match e {
                            Decompress::Unsupported(c) => BagError::Unsupported {
                                path: self.file.path.clone(),
                                detail: format!("chunk compression `{c}` (chunk at byte {at})"),
                            },
                            Decompress::Failed(d) => {
                                self.file.corrupt(at, format!("{compression} chunk: {d}"))
                            }
                        }
                    })?;
                }
                self.chunk_at = at;
                self.chunk_pos = 0;
                self.in_chunk = true;
                Ok(None)
            }
            OP_MSG_DATA => {
                let conn = fields.u32("conn").map_err(|e| self.file.corrupt(at, e))?;
                let time_ns = fields.time("time").map_err(|e| self.file.corrupt(at, e))?;
                if dlen > MAX_CHUNK_BYTES {
                    return Err(self.file.corrupt(at, format!("message of {dlen} bytes")));
                }
                self.file
                    .read_into(dlen, &mut self.record, "message data")?;
                Ok(Some(Step::Message {
                    conn,
                    time_ns,
                    in_chunk: false,
                    start: 0,
                    len: self.record.len(),
                }))
            }
            OP_CONNECTION => {
                if dlen > MAX_HEADER_BYTES {
                    return Err(self
                        .file
                        .corrupt(at, format!("connection data of {dlen} bytes")));
                }
                self.file
                    .read_into(dlen, &mut self.record, "connection data")?;
                let c = parse_connection(&fields, &self.record)
                    .map_err(|e| self.file.corrupt(at, e))?;
                Ok(Some(Step::Connection(c)))
            }
            _ => {
                self.file.skip(dlen, "record data")?;
                Ok(None)
            }
        }
    }
}

/// A chunk record's `compression` and declared uncompressed `size`, with both sizes (and
/// its data length `dlen`) checked against [`MAX_CHUNK_BYTES`].
fn chunk_header(fields: &Fields<'_>, dlen: u64) -> Result<(String, u64), String> {
    let compression = fields.string("compression")?;
    let size = u64::from(fields.u32("size")?);
    if dlen > MAX_CHUNK_BYTES || size > MAX_CHUNK_BYTES {
        return Err(format!(
            "chunk of {dlen} bytes ({size} uncompressed), above the limit of {MAX_CHUNK_BYTES}"
        ));
    }
    Ok((compression, size))
}

enum Decompress {
    Unsupported(String),
    Failed(String),
}

/// Decompresses a chunk into `out`, which may not grow beyond `size` (the chunk header's
/// declared uncompressed size) plus one byte, and must reach it exactly.
fn decompress(
    compression: &str,
    data: &[u8],
    size: u64,
    out: &mut Vec<u8>,
) -> Result<(), Decompress> {
    out.clear();
    out.reserve(size.min(64 << 20) as usize);
    let read = match compression {
        "bz2" => bzip2::read::BzDecoder::new(data)
            .take(size + 1)
            .read_to_end(out),
        "lz4" => lz4::Decoder::new(data).and_then(|d| d.take(size + 1).read_to_end(out)),
        other => return Err(Decompress::Unsupported(other.to_string())),
    };
    read.map_err(|e| Decompress::Failed(e.to_string()))?;
    if out.len() as u64 != size {
        return Err(Decompress::Failed(format!(
            "decompressed to {}{} bytes, the chunk declares {size}",
            out.len().min(size as usize + 1),
            if out.len() as u64 > size {
                " or more"
            } else {
                ""
            }
        )));
    }
    Ok(())
}

/// Reads the bag header; returns the index position and the first record's offset.
fn read_bag_header(f: &mut FileCursor) -> BagResult<(u64, u64)> {
    let path = f.path.clone();
    let not_a_bag = |detail: &str| BagError::NotABag {
        path: path.clone(),
        detail: detail.to_string(),
    };
    let mut magic = Vec::new();
    if f.len < MAGIC.len() as u64 {
        return Err(not_a_bag("shorter than the ROS 1 bag magic"));
    }
    f.read_into(MAGIC.len() as u64, &mut magic, "magic")?;
    if magic != MAGIC {
        if magic.starts_with(b"#ROSBAG V") {
            return Err(BagError::Unsupported {
                path: f.path.clone(),
                detail: format!(
                    "ROS 1 bag version {} (only 2.0)",
                    String::from_utf8_lossy(&magic[9..]).trim()
                ),
            });
        }
        return Err(not_a_bag("no `#ROSBAG V2.0` magic"));
    }
    let mut header = Vec::new();
    let (at, dlen) = f.record_header(&mut header)?;
    let fields = Fields::parse(&header).map_err(|e| f.corrupt(at, format!("bag header: {e}")))?;
    let bad = |e: String| f.corrupt(at, format!("bag header: {e}"));
    if fields.op().map_err(bad)? != OP_BAG_HEADER {
        return Err(f.corrupt(at, "the first record is not a bag header"));
    }
    let index_pos = fields.u64("index_pos").map_err(bad)?;
    if let Some(enc) = fields.get("encryptor").filter(|e| !e.is_empty()) {
        return Err(BagError::Unsupported {
            path: f.path.clone(),
            detail: format!("encrypted bag ({})", String::from_utf8_lossy(enc)),
        });
    }
    f.skip(dlen, "bag header padding")?;
    Ok((index_pos, f.pos))
}

/// Reads the index section: connections and chunk infos.
fn read_index(
    f: &mut FileCursor,
    index_pos: u64,
) -> BagResult<(Vec<RawConnection>, Vec<ChunkInfo>)> {
    f.seek(index_pos)?;
    let (mut header, mut data) = (Vec::new(), Vec::new());
    let (mut conns, mut chunks) = (Vec::new(), Vec::new());
    while f.remaining() > 0 {
        let (at, dlen) = f.record_header(&mut header)?;
        let fields = Fields::parse(&header).map_err(|e| f.corrupt(at, e))?;
        let bad = |e: String| f.corrupt(at, e);
        match fields.op().map_err(bad)? {
            OP_CONNECTION => {
                if dlen > MAX_HEADER_BYTES {
                    return Err(f.corrupt(at, format!("connection data of {dlen} bytes")));
                }
                f.read_into(dlen, &mut data, "connection data")?;
                conns.push(parse_connection(&fields, &data).map_err(|e| f.corrupt(at, e))?);
            }
            OP_CHUNK_INFO => {
                let pos = fields.u64("chunk_pos").map_err(bad)?;
                let start_ns = fields.time("start_time").map_err(bad)?;
                let end_ns = fields.time("end_time").map_err(bad)?;
                let count = fields.u32("count").map_err(bad)?;
                if u64::from(count) * 8 != dlen {
                    return Err(f.corrupt(
                        at,
                        format!("chunk info of {count} connections has {dlen} bytes"),
                    ));
                }
                f.read_into(dlen, &mut data, "chunk info")?;
                let counts = data
                    .chunks_exact(8)
                    .map(|c| {
                        (
                            u32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                            u32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                        )
                    })
                    .collect();
                chunks.push(ChunkInfo {
                    pos,
                    start_ns,
                    end_ns,
                    counts,
                });
            }
            _ => f.skip(dlen, "record data")?,
        }
    }
    Ok((conns, chunks))
}

fn to_connection(c: &RawConnection) -> Connection {
    Connection {
        topic: c.topic.as_str().into(),
        msgtype: c.msgtype.as_str().into(),
        definition: Some(c.definition.clone()),
        serialization_format: "ros1".to_string(),
        dialect: Dialect::Ros1,
    }
}

impl Ros1Bag {
    /// Opens a bag: header and index, or a scan of the whole file without a usable index.
    pub(crate) fn open(path: &Path) -> BagResult<(Self, Summary)> {
        let mut f = FileCursor::open(path)?;
        let (index_pos, data_start) = read_bag_header(&mut f)?;
        if index_pos >= data_start && index_pos < f.len {
            if let Ok((conns, chunks)) = read_index(&mut f, index_pos) {
                if !conns.is_empty() || !chunks.is_empty() {
                    return Ok(Self::from_index(path, data_start, index_pos, conns, chunks));
                }
            }
        }
        let missing = (index_pos > f.len).then_some(index_pos);
        Self::scan(path, data_start, f.len, missing)
    }

    fn from_index(
        path: &Path,
        data_start: u64,
        index_pos: u64,
        conns: Vec<RawConnection>,
        chunks: Vec<ChunkInfo>,
    ) -> (Self, Summary) {
        let mut conn_index = BTreeMap::new();
        let mut connections = Vec::new();
        for c in &conns {
            conn_index.entry(c.id).or_insert_with(|| {
                connections.push(to_connection(c));
                connections.len() - 1
            });
        }
        let mut counts = vec![0u64; connections.len()];
        let (mut start, mut end) = (None::<u64>, None::<u64>);
        let mut chunk_conns = BTreeMap::new();
        for ch in &chunks {
            let mut any = false;
            for &(id, n) in &ch.counts {
                if let Some(&i) = conn_index.get(&id) {
                    counts[i] += u64::from(n);
                    any |= n > 0;
                }
            }
            if any {
                start = Some(start.map_or(ch.start_ns, |s| s.min(ch.start_ns)));
                end = Some(end.map_or(ch.end_ns, |e| e.max(ch.end_ns)));
            }
            chunk_conns.insert(ch.pos, ch.counts.iter().map(|&(id, _)| id).collect());
        }
        let bag = Ros1Bag {
            path: path.to_path_buf(),
            data_start,
            data_end: index_pos,
            conn_index,
            chunk_conns,
            missing_index: None,
        };
        let summary = Summary {
            connections,
            counts,
            start_ns: start,
            end_ns: end,
            damage: None,
        };
        (bag, summary)
    }

    /// Reads every record to learn the connections, counts and times. Damage stops the scan:
    /// what was read before it is kept, and the error is kept in the summary (reading the
    /// messages meets it again at the same place).
    fn scan(
        path: &Path,
        data_start: u64,
        len: u64,
        missing_index: Option<u64>,
    ) -> BagResult<(Self, Summary)> {
        let mut scanner = Scanner::new(
            path,
            data_start,
            len,
            BTreeSet::new(),
            Vec::new(),
            missing_index,
        )?;
        let mut conn_index = BTreeMap::new();
        let mut connections = Vec::new();
        let mut counts: Vec<u64> = Vec::new();
        let (mut start, mut end) = (None::<u64>, None::<u64>);
        let mut damage = None;
        while let Some(event) = scanner.next_event() {
            match event {
                Ok(Event::Connection(c)) => {
                    conn_index.entry(c.id).or_insert_with(|| {
                        connections.push(to_connection(&c));
                        counts.push(0);
                        connections.len() - 1
                    });
                }
                Ok(Event::Message { conn, time_ns, .. }) => {
                    if let Some(&i) = conn_index.get(&conn) {
                        counts[i] += 1;
                        start = Some(start.map_or(time_ns, |s| s.min(time_ns)));
                        end = Some(end.map_or(time_ns, |e| e.max(time_ns)));
                    }
                }
                Err(e) => damage = Some(e.to_string()),
            }
        }
        let bag = Ros1Bag {
            path: path.to_path_buf(),
            data_start,
            data_end: len,
            conn_index,
            chunk_conns: BTreeMap::new(),
            missing_index,
        };
        let summary = Summary {
            connections,
            counts,
            start_ns: start,
            end_ns: end,
            damage,
        };
        Ok((bag, summary))
    }

    /// Streams the messages of the wanted connections (indices; `None`: all) in file order.
    pub(crate) fn messages(&self, wanted: Option<Vec<bool>>) -> BagResult<Ros1Messages<'_>> {
        let mut skip = BTreeSet::new();
        if let Some(w) = &wanted {
            for (&pos, ids) in &self.chunk_conns {
                let any = ids.iter().any(|id| {
                    self.conn_index
                        .get(id)
                        .is_some_and(|&i| w.get(i).copied().unwrap_or(false))
                });
                if !any {
                    skip.insert(pos);
                }
            }
        }
        let chunks: Vec<u64> = self
            .chunk_conns
            .keys()
            .copied()
            .filter(|p| !skip.contains(p))
            .collect();
        Ok(Ros1Messages {
            bag: self,
            scanner: Scanner::new(
                &self.path,
                self.data_start,
                self.data_end,
                skip,
                chunks,
                self.missing_index,
            )?,
            wanted,
        })
    }
}

/// Streaming iterator over a ROS 1 bag's messages.
pub(crate) struct Ros1Messages<'b> {
    bag: &'b Ros1Bag,
    scanner: Scanner,
    wanted: Option<Vec<bool>>,
}

impl Iterator for Ros1Messages<'_> {
    type Item = BagResult<super::RawMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.scanner.next_event()? {
                Err(e) => return Some(Err(e)),
                Ok(Event::Connection(_)) => {}
                Ok(Event::Message {
                    conn,
                    time_ns,
                    data,
                }) => {
                    let Some(&i) = self.bag.conn_index.get(&conn) else {
                        let e = self.scanner.file.corrupt(
                            self.scanner.chunk_at,
                            format!("message of connection {conn}, which the bag does not declare"),
                        );
                        self.scanner.done = true;
                        return Some(Err(e));
                    };
                    if self
                        .wanted
                        .as_ref()
                        .is_some_and(|w| !w.get(i).copied().unwrap_or(false))
                    {
                        continue;
                    }
                    return Some(Ok(super::RawMessage {
                        conn: i,
                        time_ns,
                        data: data.to_vec(),
                    }));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    /// One `name=value` header field, length-prefixed (also for [`super::prefetch`]'s tests).
    pub(super) fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + value.len()) as u32)
            .to_le_bytes()
            .to_vec();
        f.extend(name.as_bytes());
        f.push(b'=');
        f.extend(value);
        f
    }

    #[test]
    fn header_fields() {
        let mut h = field("op", &[OP_MSG_DATA]);
        h.extend(field("conn", &7u32.to_le_bytes()));
        let mut t = 5u32.to_le_bytes().to_vec();
        t.extend(6u32.to_le_bytes());
        h.extend(field("time", &t));
        let f = Fields::parse(&h).unwrap();
        assert_eq!(f.op().unwrap(), OP_MSG_DATA);
        assert_eq!(f.u32("conn").unwrap(), 7);
        assert_eq!(f.time("time").unwrap(), 5_000_000_006);
        assert!(f.u64("conn").unwrap_err().contains("4 bytes, not 8"));
        assert!(f.u32("missing").unwrap_err().contains("no `missing`"));
        // A field longer than the header, a field without `=`, a cut length.
        let mut bad = h.clone();
        bad[..4].copy_from_slice(&1000u32.to_le_bytes());
        assert!(Fields::parse(&bad).unwrap_err().contains("1000 bytes"));
        assert!(Fields::parse(&[3, 0, 0, 0, b'a', b'b', b'c'])
            .unwrap_err()
            .contains("`=`"));
        assert!(Fields::parse(&[3, 0]).is_err());
    }

    #[test]
    fn decompression_is_capped_by_the_declared_size() {
        let data = vec![7u8; 10_000];
        let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
        bz.write_all(&data).unwrap();
        let bz = bz.finish().unwrap();
        let mut lz = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
        lz.write_all(&data).unwrap();
        let (lz, r) = lz.finish();
        r.unwrap();
        for (name, packed) in [("bz2", &bz), ("lz4", &lz)] {
            let mut out = Vec::new();
            assert!(decompress(name, packed, 10_000, &mut out).is_ok());
            assert_eq!(out, data);
            // Declared smaller: stops one byte past it.
            let Err(Decompress::Failed(e)) = decompress(name, packed, 100, &mut out) else {
                panic!("{name}: accepted a wrong size")
            };
            assert!(
                e.contains("101 or more bytes, the chunk declares 100"),
                "{e}"
            );
            assert!(out.len() <= 101);
            // Declared larger, or damaged data.
            assert!(decompress(name, packed, 20_000, &mut out).is_err());
            assert!(decompress(name, &packed[..packed.len() / 2], 10_000, &mut out).is_err());
        }
        assert!(matches!(
            decompress("zip", &bz, 1, &mut Vec::new()),
            Err(Decompress::Unsupported(_))
        ));
    }
}
