//! A bounded MCAP record scanner, shared by the run-log reader ([`crate::log::LogReader`])
//! and the ROS 2 MCAP bag reader (`bag::ros2_mcap`).
//!
//! An MCAP file is a magic, then records (an opcode byte, a `uint64` length, the content):
//! schemas, channels and messages, possibly grouped in chunks (uncompressed, zstd or lz4),
//! each chunk followed by its message indexes, up to a data-end record; then the summary.
//! [`Scanner`] reads the data section front to back from any [`Read`], one decompressed
//! chunk in hand at a time; [`Scanner::read_ahead`] reads the source ahead on a thread of
//! its own and decompresses and checks the chunks on two more, with at most seven buffers
//! in memory.
//!
//! The records are parsed here rather than by the `mcap` crate, whose parser reserves the
//! length a string field declares before reading it (a damaged length makes it reserve up
//! to 4 GiB). Here every length is checked against the bytes of its enclosing record (or
//! chunk, or the file when its length is known) before anything is allocated, a record may
//! not exceed [`ScanOptions::max_record_bytes`], and a chunk may not decompress to more than
//! it declares.
//!
//! A chunk whose CRC fails (or that does not decompress) is damage confined to that chunk:
//! with [`ScanOptions::skip_damaged_chunks`] the scanner reports it as
//! [`Record::DamagedChunk`] and goes on with the next record (the chunk's message indexes,
//! which lie outside it, then say how many messages it held); without, it is
//! [`ScanError::Corrupt`]. Damage to the record framing itself (an opcode that cannot stand
//! in a data section, a length that overruns the file or disagrees with the chunk's own
//! fields, a record that does not parse) leaves no trustworthy place to go on from: the
//! scanner then resynchronises, searching forward from the damaged record for the next
//! chunk (its opcode, a length that fits, a compression it names and a records length that
//! adds up), message index (entries that fill its length) or the data-end record, with a
//! bounded window ([`RESYNC_WINDOW`]); the skipped bytes are one [`Record::DamagedChunk`].
//! Only when no such record follows is the damage the scan's end. This module only parses;
//! it never decides what a message means.
use std::io::{self, Read};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};

/// The file magic (also at the end of a complete file).
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Opcodes of the records the scanner reads.
pub mod op {
    /// Header.
    pub const HEADER: u8 = 0x01;
    /// Footer.
    pub const FOOTER: u8 = 0x02;
    /// Schema.
    pub const SCHEMA: u8 = 0x03;
    /// Channel.
    pub const CHANNEL: u8 = 0x04;
    /// Message.
    pub const MESSAGE: u8 = 0x05;
    /// Chunk.
    pub const CHUNK: u8 = 0x06;
    /// Message index.
    pub const MESSAGE_INDEX: u8 = 0x07;
    /// Attachment.
    pub const ATTACHMENT: u8 = 0x09;
    /// Statistics.
    pub const STATISTICS: u8 = 0x0b;
    /// Metadata.
    pub const METADATA: u8 = 0x0c;
    /// Data end.
    pub const DATA_END: u8 = 0x0f;
}

/// Opcode and length of a record.
pub const RECORD_HEAD: u64 = 9;

/// Bytes read at a time while searching for the next record after damage to the framing.
pub const RESYNC_WINDOW: usize = 64 << 10;

/// Fixed fields of a chunk record: start and end time, uncompressed size, CRC, the
/// compression string's length, the records' length.
const CHUNK_FIXED: u64 = 8 + 8 + 8 + 4 + 4 + 8;
/// Bytes from a chunk's opcode to the end of its records length (compression `zstd`).
const CHUNK_SIGNATURE: usize = RECORD_HEAD as usize + CHUNK_FIXED as usize + 4;

/// Options of [`Scanner`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOptions {
    /// Largest record or decompressed chunk accepted (bytes); anything claiming more is
    /// [`ScanError::Corrupt`] instead of being allocated.
    pub max_record_bytes: u64,
    /// Check each chunk's CRC (of its decompressed records) before yielding its messages.
    pub check_crc: bool,
    /// Report a damaged chunk as [`Record::DamagedChunk`] and go on, instead of failing.
    pub skip_damaged_chunks: bool,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            max_record_bytes: 256 << 20,
            check_crc: true,
            skip_damaged_chunks: true,
        }
    }
}

/// What stopped a scan.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    /// The source does not start with the MCAP magic.
    #[error("no MCAP magic: {0}")]
    NotMcap(String),
    /// The source ends inside a record, or without a data-end record.
    #[error("{detail} (byte {offset})")]
    Truncated {
        /// Bytes of the source consumed.
        offset: u64,
        /// What was cut short.
        detail: String,
    },
    /// A record that cannot be what it says.
    #[error("{detail} (record at byte {offset})")]
    Corrupt {
        /// Where the record starts.
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// A chunk compression this build does not read.
    #[error("chunk compression `{compression}` (chunk at byte {offset})")]
    Unsupported {
        /// Where the chunk starts.
        offset: u64,
        /// The compression.
        compression: String,
    },
    /// Reading the source failed.
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// Bounded reads of a record's fields.
pub struct Fields<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Fields<'a> {
    /// Fields of `b`, from its start.
    pub fn new(b: &'a [u8]) -> Self {
        Fields { b, pos: 0 }
    }

    /// Whether every byte was read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.b.len()
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.b.len() - self.pos;
        if n > left as u64 {
            return Err(format!("{what} of {n} bytes, {left} left in the record"));
        }
        let s = &self.b[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }

    /// The next `N` bytes as an array.
    pub fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let s = self.take(N as u64, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    /// A little-endian `u16`.
    pub fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `u64`.
    pub fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    /// A `u32`-prefixed string (bytes that are not UTF-8 replaced).
    pub fn string(&mut self, what: &str) -> Result<String, String> {
        let n = self.u32(what)?;
        let s = self.take(u64::from(n), what)?;
        Ok(String::from_utf8_lossy(s).into_owned())
    }

    /// The bytes left.
    pub fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.pos..];
        self.pos = self.b.len();
        s
    }
}

/// A schema record.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemaRecord {
    /// Schema id.
    pub id: u16,
    /// Schema name.
    pub name: String,
    /// Schema encoding.
    pub encoding: String,
    /// Schema data.
    pub data: Vec<u8>,
}

/// A channel record (its metadata map is skipped).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelRecord {
    /// Channel id.
    pub id: u16,
    /// Id of its schema (0: none).
    pub schema_id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
}

/// Parses a schema record's content.
pub fn parse_schema(b: &[u8]) -> Result<SchemaRecord, String> {
    let mut f = Fields::new(b);
    let id = f.u16("schema id")?;
    let name = f.string("schema name")?;
    let encoding = f.string("schema encoding")?;
    let n = f.u32("schema data")?;
    let data = f.take(u64::from(n), "schema data")?.to_vec();
    Ok(SchemaRecord {
        id,
        name,
        encoding,
        data,
    })
}

/// Parses a channel record's content.
pub fn parse_channel(b: &[u8]) -> Result<ChannelRecord, String> {
    let mut f = Fields::new(b);
    let id = f.u16("channel id")?;
    let schema_id = f.u16("channel schema id")?;
    let topic = f.string("channel topic")?;
    let message_encoding = f.string("channel message encoding")?;
    Ok(ChannelRecord {
        id,
        schema_id,
        topic,
        message_encoding,
    })
}

/// One record of the data section, as [`Scanner::next_record`] yields it.
#[derive(Debug)]
pub enum Record<'a> {
    /// A schema.
    Schema(SchemaRecord),
    /// A channel.
    Channel(ChannelRecord),
    /// A message; `data` lies in the scanner's buffer until the next call.
    Message {
        /// Channel id.
        channel: u16,
        /// Sequence number.
        sequence: u32,
        /// Log time (ns).
        log_time: u64,
        /// Payload.
        data: &'a [u8],
    },
    /// A message index after a chunk: how many messages of `channel` the chunk holds.
    MessageIndex {
        /// Channel id.
        channel: u16,
        /// Messages indexed.
        count: u64,
    },
    /// A chunk that failed its CRC or did not decompress, skipped
    /// ([`ScanOptions::skip_damaged_chunks`]); its message indexes follow.
    DamagedChunk {
        /// Where the chunk record starts.
        offset: u64,
        /// What is wrong with it.
        detail: String,
    },
}

/// Where a record's bytes are (so that the borrow of the buffers ends with the call).
enum Found {
    Schema(SchemaRecord),
    Channel(ChannelRecord),
    Message {
        channel: u16,
        sequence: u32,
        log_time: u64,
        in_chunk: bool,
        start: usize,
        len: usize,
    },
    MessageIndex(u16, u64),
    DamagedChunk(u64, String),
}

/// The source, with the bytes a resynchronisation read past handed back first.
struct Source<R> {
    r: R,
    back: Vec<u8>,
    back_pos: usize,
}

impl<R: Read> Read for Source<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.back_pos < self.back.len() {
            let n = (self.back.len() - self.back_pos).min(buf.len());
            buf[..n].copy_from_slice(&self.back[self.back_pos..self.back_pos + n]);
            self.back_pos += n;
            if self.back_pos == self.back.len() {
                self.back = Vec::new();
                self.back_pos = 0;
            }
            return Ok(n);
        }
        self.r.read(buf)
    }
}

/// The data section's top level, record by record: what a [`Scanner`] is fed. It reads the
/// source, decompresses and checks chunks, and resynchronises after damage; the records
/// inside a chunk are the scanner's.
struct Framer<R> {
    r: Source<R>,
    opts: ScanOptions,
    /// Bytes of the source consumed.
    pos: u64,
    /// The source's length, when known: lengths are checked against it before reading.
    len: Option<u64>,
    /// The content of the top-level record in hand.
    record: Vec<u8>,
    /// The records of the chunk in hand, decompressed.
    chunk: Vec<u8>,
    /// Chunks whose fields parsed, with a compression this build reads: after one, an
    /// unknown compression is damage, not a file this build cannot read.
    chunks_seen: u64,
    /// Decompresses the chunks of an inline scan.
    decompressor: Decompressor,
}

/// Buffers a read-ahead thread may allocate beyond the two it starts with and the two the
/// receiver hands back first: a read-ahead scan holds at most seven, each no larger than a
/// chunk record or a chunk's records. Seven let both decompressors work on a chunk each
/// (a chunk record and its records), the receiver read a third and the reader read a
/// fourth's record.
const READ_AHEAD_SPARE: usize = 3;

/// Threads of a read-ahead scan that decompress chunks (each its own, in turn): the
/// reading thread only reads. With three cores or more the decoding, not zstd, then sets a
/// scan's pace; on two, the scan is no faster than with one decompressor (the process
/// already kept both cores busy), only better spread.
const READ_AHEAD_DECOMPRESSORS: usize = 2;

/// Units a read-ahead thread may have sent ahead of the receiver. Only the buffers above
/// can be in them; the rest are small records (message indexes, schemas, channels).
const READ_AHEAD_UNITS: usize = 64;

/// Largest declared chunk size reserved at once for its decompression (bytes); a chunk
/// declaring more grows its buffer with what it actually holds.
const BULK_ZSTD_BYTES: u64 = 64 << 20;

/// What the framer found at the top level, before decompressing a chunk.
enum Framed {
    /// Anything but a chunk.
    Unit(Unit),
    /// A chunk whose fields parsed (its record in the framer's `record`).
    Chunk(ChunkJob),
}

/// What the framer found at the top level.
enum Unit {
    /// A record other than a chunk (a message's bytes are in the framer's `record`).
    Found(Found),
    /// A chunk, decompressed into the framer's `chunk`, found at this byte.
    Chunk(u64),
    /// The data-end record (or the footer).
    End,
}

/// A unit on its way from a read-ahead thread, with the buffers it refers to.
struct Shipped {
    unit: Result<Unit, ScanError>,
    /// The chunk's records ([`Unit::Chunk`]).
    chunk: Option<Vec<u8>>,
    /// The top-level message's record ([`Unit::Found`] of a message), or a decompressed
    /// chunk's record, for reuse.
    record: Option<Vec<u8>>,
    /// Bytes of the source the framer had consumed.
    offset: u64,
}

/// What a read-ahead thread sends: a unit, or word that a decompressor has the next one.
enum Sent {
    Ready(Shipped),
    /// A chunk, its unit coming from this decompressor (they take chunks in turn).
    Decompressing {
        decompressor: usize,
        offset: u64,
    },
}

/// A chunk for a decompressor, with the buffers it needs.
struct Job {
    chunk: ChunkJob,
    /// The chunk record's content.
    record: Vec<u8>,
    /// A buffer for its records.
    out: Vec<u8>,
}

/// Where the scanner's units come from.
enum Feed<R> {
    /// Its own framer, on the caller's thread.
    Inline(Framer<R>),
    /// A framer on a read-ahead thread ([`Scanner::read_ahead`]).
    Thread(ReadAhead),
}

/// The receiving end of a read-ahead scan's threads.
struct Channels {
    units: Receiver<Sent>,
    /// The decompressors' units, each in the order of its chunks.
    decompressed: Vec<Receiver<Shipped>>,
    /// Buffers handed back to the reading thread for reuse.
    spare: Sender<Vec<u8>>,
}

/// A read-ahead scan's threads and their channels. Dropped, it closes the channels, which
/// ends every thread at its next send or receive, and joins them: none outlives the
/// scanner. (The reading thread may first finish a read in progress, which on a regular
/// file returns.)
struct ReadAhead {
    /// `Some` until dropped.
    channels: Option<Channels>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Drop for ReadAhead {
    fn drop(&mut self) {
        self.channels = None;
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Reads the records of an MCAP data section front to back (see the module doc).
pub struct Scanner<R: Read> {
    feed: Feed<R>,
    /// Bytes of the source consumed (by the framer, which may be ahead).
    offset: u64,
    record: Vec<u8>,
    chunk: Vec<u8>,
    chunk_at: u64,
    chunk_pos: usize,
    in_chunk: bool,
    done: bool,
}

/// Checks the MCAP magic at the start of `r`.
fn check_magic(r: &mut impl Read) -> Result<(), ScanError> {
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < 8 {
        match r.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
    }
    if got == 0 {
        return Err(ScanError::NotMcap("the file is empty".into()));
    }
    if got < 8 || &magic != MAGIC {
        return Err(ScanError::NotMcap(format!(
            "the first {got} bytes are not the MCAP magic"
        )));
    }
    Ok(())
}

impl<R: Read> Scanner<R> {
    /// Checks the magic and starts after it; `len` is the source's length if known.
    pub fn new(r: R, len: Option<u64>, opts: ScanOptions) -> Result<Self, ScanError> {
        let framer = Framer::new(r, len, opts)?;
        Ok(Self::fed(Feed::Inline(framer)))
    }

    fn fed(feed: Feed<R>) -> Self {
        Scanner {
            feed,
            offset: MAGIC.len() as u64,
            record: Vec::new(),
            chunk: Vec::new(),
            chunk_at: 0,
            chunk_pos: 0,
            in_chunk: false,
            done: false,
        }
    }

    /// Bytes of the source consumed so far (with [`Self::read_ahead`], up to a few chunks
    /// ahead of the records returned).
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// The next record; `None` at the data-end record (or the footer). After an error,
    /// `None`.
    pub fn next_record(&mut self) -> Option<Result<Record<'_>, ScanError>> {
        if self.done {
            return None;
        }
        let found = match self.step() {
            Ok(Some(f)) => f,
            Ok(None) => {
                self.done = true;
                return None;
            }
            Err(e) => {
                self.done = true;
                return Some(Err(e));
            }
        };
        Some(Ok(match found {
            Found::Schema(s) => Record::Schema(s),
            Found::Channel(c) => Record::Channel(c),
            Found::Message {
                channel,
                sequence,
                log_time,
                in_chunk,
                start,
                len,
            } => {
                let buf = if in_chunk { &self.chunk } else { &self.record };
                Record::Message {
                    channel,
                    sequence,
                    log_time,
                    data: &buf[start..start + len],
                }
            }
            Found::MessageIndex(channel, count) => Record::MessageIndex { channel, count },
            Found::DamagedChunk(offset, detail) => Record::DamagedChunk { offset, detail },
        }))
    }

    fn step(&mut self) -> Result<Option<Found>, ScanError> {
        loop {
            if self.in_chunk {
                if self.chunk_pos >= self.chunk.len() {
                    self.in_chunk = false;
                    continue;
                }
                let at = self.chunk_pos;
                let chunk_at = self.chunk_at;
                let err = |e: String| {
                    Framer::<R>::corrupt(chunk_at, format!("record at byte {at} of the chunk: {e}"))
                };
                let mut f = Fields::new(&self.chunk[at..]);
                let op = f.array::<1>("opcode").map_err(err)?[0];
                let n = f.u64("record length").map_err(err)?;
                let content = f.take(n, "record").map_err(err)?;
                let start = at + RECORD_HEAD as usize;
                self.chunk_pos = start + content.len();
                if let Some(found) = parse_record(op, content, true, start).map_err(err)? {
                    return Ok(Some(found));
                }
                continue;
            }
            match self.next_unit()? {
                Unit::End => return Ok(None),
                Unit::Found(found) => return Ok(Some(found)),
                Unit::Chunk(at) => {
                    self.chunk_at = at;
                    self.chunk_pos = 0;
                    self.in_chunk = true;
                }
            }
        }
    }

    /// The next top-level unit, its buffer swapped into the scanner's.
    fn next_unit(&mut self) -> Result<Unit, ScanError> {
        match &mut self.feed {
            Feed::Inline(framer) => {
                let unit = framer.next_unit();
                self.offset = framer.pos;
                let unit = unit?;
                match unit {
                    Unit::Chunk(_) => std::mem::swap(&mut self.chunk, &mut framer.chunk),
                    Unit::Found(Found::Message { .. }) => {
                        std::mem::swap(&mut self.record, &mut framer.record)
                    }
                    _ => {}
                }
                Ok(unit)
            }
            Feed::Thread(ahead) => {
                let stopped = || ScanError::Io(io::Error::other("the read-ahead thread stopped"));
                let Channels {
                    units,
                    decompressed,
                    spare,
                } = ahead.channels.as_mut().ok_or_else(stopped)?;
                let shipped = match units.recv().map_err(|_| stopped())? {
                    Sent::Ready(shipped) => shipped,
                    Sent::Decompressing {
                        decompressor,
                        offset,
                    } => {
                        let from = decompressed.get(decompressor).ok_or_else(stopped)?;
                        Shipped {
                            offset,
                            ..from.recv().map_err(|_| stopped())?
                        }
                    }
                };
                self.offset = shipped.offset;
                // Every buffer replaced or not kept goes back to the thread, which waits for
                // them when it has none left (see `Framer::ship_all`).
                let keep_chunk = matches!(shipped.unit, Ok(Unit::Chunk(_)));
                let keep_record = matches!(shipped.unit, Ok(Unit::Found(Found::Message { .. })));
                for (buf, keep, slot) in [
                    (shipped.chunk, keep_chunk, &mut self.chunk),
                    (shipped.record, keep_record, &mut self.record),
                ] {
                    if let Some(mut buf) = buf {
                        if keep {
                            std::mem::swap(slot, &mut buf);
                        }
                        let _ = spare.send(buf);
                    }
                }
                shipped.unit
            }
        }
    }
}

impl<R: Read + Send + 'static> Scanner<R> {
    /// [`Self::new`], with the source read on a thread of its own and chunks decompressed
    /// and checked on two more, taking chunks in turn, a few chunks ahead of the records
    /// returned (at most seven buffers of a chunk's or a record's size in memory). The
    /// threads end with the scan; dropping the scanner ends them and waits for them, so
    /// the source must be one whose reads return (a regular file, not a pipe that may stay
    /// silent).
    pub fn read_ahead(r: R, len: Option<u64>, opts: ScanOptions) -> Result<Self, ScanError> {
        let framer = Framer::new(r, len, opts)?;
        let (ship, units) = mpsc::sync_channel(READ_AHEAD_UNITS);
        let (spare, give_back) = mpsc::channel();
        let mut ahead = ReadAhead {
            channels: None,
            threads: Vec::with_capacity(READ_AHEAD_DECOMPRESSORS + 1),
        };
        let mut jobs = Vec::with_capacity(READ_AHEAD_DECOMPRESSORS);
        let mut decompressed = Vec::with_capacity(READ_AHEAD_DECOMPRESSORS);
        for k in 0..READ_AHEAD_DECOMPRESSORS {
            let (job_tx, job_rx) = mpsc::sync_channel::<Job>(1);
            let (done_tx, done_rx) = mpsc::sync_channel(1);
            let t = std::thread::Builder::new()
                .name(format!("palpate-zstd{k}"))
                .spawn(move || decompress_all(&job_rx, &done_tx))
                .map_err(ScanError::Io)?;
            ahead.threads.push(t);
            jobs.push(job_tx);
            decompressed.push(done_rx);
        }
        let t = std::thread::Builder::new()
            .name("palpate-scan".into())
            .spawn(move || framer.ship_all(&ship, &jobs, &give_back))
            .map_err(ScanError::Io)?;
        ahead.threads.push(t);
        ahead.channels = Some(Channels {
            units,
            decompressed,
            spare,
        });
        Ok(Self::fed(Feed::Thread(ahead)))
    }
}

/// A decompressor thread: every job's chunk, decompressed and checked, to `done` in the
/// jobs' order, with the job's buffers. Ends when the jobs or the receiver are gone. It
/// holds no way back to the reading thread: the receiver returns the buffers, so that a
/// dropped scanner ends every thread.
fn decompress_all(jobs: &Receiver<Job>, done: &SyncSender<Shipped>) {
    let mut d = Decompressor::default();
    while let Ok(Job {
        chunk,
        record,
        mut out,
    }) = jobs.recv()
    {
        let unit = chunk.outcome(d.decompress(&chunk, &record, &mut out));
        let shipped = Shipped {
            unit,
            chunk: Some(out),
            record: Some(record),
            offset: 0,
        };
        if done.send(shipped).is_err() {
            return;
        }
    }
}

impl<R: Read> Framer<R> {
    fn new(mut r: R, len: Option<u64>, opts: ScanOptions) -> Result<Self, ScanError> {
        check_magic(&mut r)?;
        Ok(Framer {
            r: Source {
                r,
                back: Vec::new(),
                back_pos: 0,
            },
            opts,
            pos: MAGIC.len() as u64,
            len,
            record: Vec::new(),
            chunk: Vec::new(),
            chunks_seen: 0,
            decompressor: Decompressor::default(),
        })
    }

    /// Sends every unit to `ship` until the end, an error, or a receiver gone; each chunk
    /// goes to the next of `jobs` in turn, and `ship` gets word of which one has it.
    ///
    /// The units that carry a buffer (a chunk record and its records, a top-level
    /// message's record) do not allocate one each: the receiver hands back every buffer
    /// it replaces or is done with through `give_back`, and this thread takes its next
    /// buffers from there, allocating at most [`READ_AHEAD_SPARE`] more; when none has
    /// come back it waits. The small units in between (a chunk's message indexes follow
    /// it, one per channel) do not wait for the receiver, so the next chunks are read and
    /// decompressed while the receiver reads this one.
    fn ship_all(
        mut self,
        ship: &SyncSender<Sent>,
        jobs: &[SyncSender<Job>],
        give_back: &Receiver<Vec<u8>>,
    ) {
        let mut fresh = READ_AHEAD_SPARE;
        let mut turn = 0;
        loop {
            let framed = self.next_framed();
            let offset = self.pos;
            let (mut took_record, mut took_chunk, mut last) = (false, false, false);
            let sent = match framed {
                Ok(Framed::Chunk(chunk)) => {
                    let decompressor = turn % jobs.len().max(1);
                    let Some(to) = jobs.get(decompressor) else {
                        return;
                    };
                    let job = Job {
                        chunk,
                        record: std::mem::take(&mut self.record),
                        out: std::mem::take(&mut self.chunk),
                    };
                    if to.send(job).is_err() {
                        return;
                    }
                    (took_record, took_chunk) = (true, true);
                    turn += 1;
                    Sent::Decompressing {
                        decompressor,
                        offset,
                    }
                }
                Ok(Framed::Unit(unit)) => {
                    let record = matches!(unit, Unit::Found(Found::Message { .. }))
                        .then(|| std::mem::take(&mut self.record));
                    took_record = record.is_some();
                    last = matches!(unit, Unit::End);
                    Sent::Ready(Shipped {
                        unit: Ok(unit),
                        chunk: None,
                        record,
                        offset,
                    })
                }
                Err(e) => {
                    last = true;
                    Sent::Ready(Shipped {
                        unit: Err(e),
                        chunk: None,
                        record: None,
                        offset,
                    })
                }
            };
            if ship.send(sent).is_err() || last {
                return;
            }
            // The buffers are replaced after their unit is on its way: the receiver is then
            // never waiting for a unit while this thread waits for a buffer (it hands back
            // every one it receives).
            let emptied = [
                took_record.then_some(&mut self.record),
                took_chunk.then_some(&mut self.chunk),
            ];
            for buf in emptied.into_iter().flatten() {
                if let Ok(b) = give_back.try_recv() {
                    *buf = b;
                } else if fresh > 0 {
                    fresh -= 1;
                } else {
                    match give_back.recv() {
                        Ok(b) => *buf = b,
                        Err(_) => return,
                    }
                }
            }
        }
    }

    fn corrupt(offset: u64, detail: impl Into<String>) -> ScanError {
        ScanError::Corrupt {
            offset,
            detail: detail.into(),
        }
    }

    fn truncated(&self, detail: impl Into<String>) -> ScanError {
        ScanError::Truncated {
            offset: self.pos,
            detail: detail.into(),
        }
    }

    /// Reads exactly `buf.len()` bytes; the end of the source is truncation.
    fn fill(&mut self, what: &str, n: u64) -> Result<(), ScanError> {
        self.record.clear();
        // Grow with the bytes actually read, never by what a length field claims.
        let got = (&mut self.r)
            .take(n)
            .read_to_end(&mut self.record)
            .map_err(ScanError::Io)?;
        self.pos += got as u64;
        if (got as u64) < n {
            return Err(self.truncated(format!("{what} of {n} bytes cut short after {got}")));
        }
        Ok(())
    }

    /// The next top-level unit, decompressed.
    fn next_unit(&mut self) -> Result<Unit, ScanError> {
        match self.next_framed()? {
            Framed::Unit(unit) => Ok(unit),
            Framed::Chunk(job) => {
                let done = self
                    .decompressor
                    .decompress(&job, &self.record, &mut self.chunk);
                job.outcome(done)
            }
        }
    }

    /// The next top-level unit, a chunk as the job of decompressing it (its record in
    /// `record`).
    fn next_framed(&mut self) -> Result<Framed, ScanError> {
        loop {
            let at = self.pos;
            let mut head = [0u8; RECORD_HEAD as usize];
            let mut got = 0;
            while got < head.len() {
                match self.r.read(&mut head[got..]) {
                    Ok(0) => break,
                    Ok(k) => got += k,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(e.into()),
                }
            }
            self.pos += got as u64;
            if got == 0 {
                return Err(self.truncated("the file ends without a data-end record"));
            }
            if got < head.len() {
                return Err(self.truncated("record head cut short"));
            }
            let op = head[0];
            let n = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
            let left = self.len.map(|len| len.saturating_sub(self.pos));
            // A killed writer's last chunk still has its placeholder length.
            let unfinished = (op == op::CHUNK && n > u64::MAX / 2)
                .then(|| self.truncated(format!("unfinished record at byte {at} (length {n})")));
            let overrun = left.filter(|&l| n > l).map(|l| {
                self.truncated(format!(
                    "record of {n} bytes at byte {at}, {l} left in the file"
                ))
            });
            if let Some(e) = unfinished.or(overrun) {
                return self.damaged(at, &head, e).map(Framed::Unit);
            }
            match op {
                op::DATA_END if n == 4 => return Ok(Framed::Unit(Unit::End)),
                op::FOOTER if n == 20 => return Ok(Framed::Unit(Unit::End)),
                op::CHUNK | op::SCHEMA | op::CHANNEL | op::MESSAGE | op::MESSAGE_INDEX => {
                    if n > self.opts.max_record_bytes {
                        let e = Self::corrupt(at, format!("record of {n} bytes, above the limit"));
                        return self.damaged(at, &head, e).map(Framed::Unit);
                    }
                    if let Err(e) = self.fill("record", n) {
                        return self.damaged(at, &head, e).map(Framed::Unit);
                    }
                    if op == op::CHUNK {
                        match self.chunk_job(at) {
                            Ok(job) => return Ok(Framed::Chunk(job)),
                            Err(ChunkDamage::Fatal(e)) => return Err(e),
                            Err(ChunkDamage::Skippable(detail)) => {
                                if self.opts.skip_damaged_chunks {
                                    return Ok(Framed::Unit(Unit::Found(Found::DamagedChunk(
                                        at, detail,
                                    ))));
                                }
                                return Err(Self::corrupt(at, detail));
                            }
                            Err(ChunkDamage::Framing(detail)) => {
                                return self
                                    .damaged(at, &head, Self::corrupt(at, detail))
                                    .map(Framed::Unit);
                            }
                        }
                    }
                    match parse_record(op, &self.record, false, 0) {
                        Ok(Some(found)) => return Ok(Framed::Unit(Unit::Found(found))),
                        Ok(None) => continue,
                        Err(e) => {
                            return self
                                .damaged(at, &head, Self::corrupt(at, e))
                                .map(Framed::Unit)
                        }
                    }
                }
                // Records a data section may hold that the scan does not read: the header
                // (first), attachments, metadata, and private records (0x80 and up) unless
                // they are a chunk whose opcode was damaged.
                op::HEADER | op::ATTACHMENT | op::METADATA | 0x80..=0xff
                    if op != op::HEADER || at == MAGIC.len() as u64 =>
                {
                    if op >= 0x80 && n <= self.opts.max_record_bytes {
                        if let Err(e) = self.fill("record", n) {
                            return self.damaged(at, &head, e).map(Framed::Unit);
                        }
                        if chunk_signature(&head, &self.record, self.opts.max_record_bytes) {
                            let e = Self::corrupt(at, format!("a chunk with opcode {op:#04x}"));
                            return self.damaged(at, &head, e).map(Framed::Unit);
                        }
                        continue;
                    }
                    let skipped = io::copy(&mut (&mut self.r).take(n), &mut io::sink())?;
                    self.pos += skipped;
                    if skipped < n {
                        return Err(self.truncated(format!("record at byte {at} cut short")));
                    }
                }
                _ => {
                    let e = Self::corrupt(
                        at,
                        format!("opcode {op:#04x} (length {n}) cannot stand in a data section"),
                    );
                    return self.damaged(at, &head, e).map(Framed::Unit);
                }
            }
        }
    }

    /// Damage to the framing of the record at `at` (whose head is `head`; its content, as
    /// far as it was read, is in `record` when it was read at all): without
    /// [`ScanOptions::skip_damaged_chunks`], or when no chunk or data end follows, `err`.
    /// Otherwise the bytes up to the next chunk or data end are skipped as one damaged
    /// chunk and the scan goes on from there.
    fn damaged(
        &mut self,
        at: u64,
        head: &[u8; RECORD_HEAD as usize],
        err: ScanError,
    ) -> Result<Unit, ScanError> {
        if !self.opts.skip_damaged_chunks {
            return Err(err);
        }
        // The bytes already consumed after the damaged record's opcode: its head, and what
        // was read of its content (only if this record's content is in `record`).
        let read_content = self.pos > at + RECORD_HEAD;
        let mut window = Vec::with_capacity(RESYNC_WINDOW);
        window.extend_from_slice(&head[1..]);
        if read_content {
            window.append(&mut self.record);
        }
        // `window[0]` lies at byte `base` of the file.
        let mut base = at + 1;
        let mut eof = false;
        loop {
            let found = (0..window.len()).find(|&i| {
                let fits = |n: u64| {
                    self.len
                        .is_none_or(|len| base + i as u64 + RECORD_HEAD + n <= len)
                };
                resync_point(&window[i..], self.opts.max_record_bytes, fits)
            });
            if let Some(i) = found {
                let next = base + i as u64;
                window.drain(..i);
                // Hand the window back: the scan reads on from `next`.
                let mut rest = std::mem::take(&mut self.r.back);
                rest.drain(..self.r.back_pos);
                window.extend_from_slice(&rest);
                self.r.back = window;
                self.r.back_pos = 0;
                self.pos = next;
                let detail = format!(
                    "{err}; the scan went on at byte {next}, {} bytes on",
                    next - at
                );
                return Ok(Unit::Found(Found::DamagedChunk(at, detail)));
            }
            if eof {
                return Err(err);
            }
            // Keep the tail that may hold the start of a record; read the next window.
            let keep = window.len().min(CHUNK_SIGNATURE);
            let drop = window.len() - keep;
            window.drain(..drop);
            base += drop as u64;
            let got = (&mut self.r)
                .take((RESYNC_WINDOW - keep) as u64)
                .read_to_end(&mut window)
                .map_err(ScanError::Io)?;
            self.pos += got as u64;
            eof = got == 0;
        }
    }

    /// The fields of the chunk record in `record` (found at `at`), checked against the
    /// record: what decompressing it takes.
    fn chunk_job(&mut self, at: u64) -> Result<ChunkJob, ChunkDamage> {
        let mut f = Fields::new(&self.record);
        let parsed = (|| -> Result<_, String> {
            f.u64("start time")?;
            f.u64("end time")?;
            let size = f.u64("uncompressed size")?;
            let crc = f.u32("crc")?;
            let compression = f.string("compression")?;
            let n = f.u64("records length")?;
            let data = f.take(n, "records")?;
            Ok((size, crc, compression, data.len()))
        })();
        let (size, crc, compression, data_len) =
            parsed.map_err(|e| ChunkDamage::Framing(format!("chunk: {e}")))?;
        if !f.is_empty() {
            return Err(ChunkDamage::Framing(format!(
                "chunk: its records end {} bytes before the record does",
                self.record.len() - f.pos
            )));
        }
        let data_end = f.pos;
        if size > self.opts.max_record_bytes {
            return Err(ChunkDamage::Skippable(format!(
                "chunk of {size} bytes uncompressed, above the limit"
            )));
        }
        let compression = match compression.as_str() {
            "" => Compression::None,
            "zstd" => Compression::Zstd,
            "lz4" => Compression::Lz4,
            // After a chunk this build reads, a compression it does not know is damage.
            other if self.chunks_seen > 0 => {
                return Err(ChunkDamage::Framing(format!(
                    "chunk compression `{}`",
                    other.escape_debug()
                )))
            }
            other => {
                return Err(ChunkDamage::Fatal(ScanError::Unsupported {
                    offset: at,
                    compression: other.to_string(),
                }))
            }
        };
        self.chunks_seen += 1;
        Ok(ChunkJob {
            at,
            size,
            crc,
            compression,
            records: data_end - data_len..data_end,
            check_crc: self.opts.check_crc,
            skip_damaged: self.opts.skip_damaged_chunks,
        })
    }
}

/// A chunk compression this build reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Compression {
    None,
    Zstd,
    Lz4,
}

impl Compression {
    fn name(self) -> &'static str {
        match self {
            Compression::None => "uncompressed",
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
        }
    }
}

/// A chunk whose fields parsed: where its compressed records lie in the chunk record,
/// and what they must decompress to.
#[derive(Debug, Clone)]
struct ChunkJob {
    /// Where the chunk record starts in the file.
    at: u64,
    /// Declared uncompressed size (within the scan's limit).
    size: u64,
    /// Declared CRC of the records (0: none).
    crc: u32,
    compression: Compression,
    /// The compressed records, in the chunk record's content.
    records: std::ops::Range<usize>,
    /// [`ScanOptions::check_crc`].
    check_crc: bool,
    /// [`ScanOptions::skip_damaged_chunks`].
    skip_damaged: bool,
}

impl ChunkJob {
    /// What the scan yields for this chunk, given how its decompression went.
    fn outcome(&self, decompressed: Result<(), String>) -> Result<Unit, ScanError> {
        match decompressed {
            Ok(()) => Ok(Unit::Chunk(self.at)),
            Err(detail) if self.skip_damaged => {
                Ok(Unit::Found(Found::DamagedChunk(self.at, detail)))
            }
            Err(detail) => Err(ScanError::Corrupt {
                offset: self.at,
                detail,
            }),
        }
    }
}

/// A buffer's spare capacity up to `limit` bytes, for zstd to decompress into.
struct Room<'a> {
    out: &'a mut Vec<u8>,
    limit: usize,
}

// SAFETY: every method delegates to the `Vec`, whose own implementation of the trait
// zstd-safe provides; `capacity` reports at most the `Vec`'s capacity, so zstd writes only
// inside its allocation, and `filled_until(n)` is called for n ≤ `capacity()` bytes zstd
// wrote, which makes them the `Vec`'s initialised length. Nothing here moves or grows the
// `Vec` while zstd holds the pointer.
unsafe impl zstd::zstd_safe::WriteBuf for Room<'_> {
    fn as_slice(&self) -> &[u8] {
        self.out.as_slice()
    }

    fn capacity(&self) -> usize {
        self.out.capacity().min(self.limit)
    }

    fn as_mut_ptr(&mut self) -> *mut u8 {
        self.out.as_mut_ptr()
    }

    unsafe fn filled_until(&mut self, n: usize) {
        // SAFETY: the caller guarantees the first `n` bytes were written, and n is within
        // the capacity reported above.
        unsafe { self.out.set_len(n) }
    }
}

/// Decompresses chunks, keeping its zstd context from chunk to chunk.
#[derive(Default)]
struct Decompressor {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl Decompressor {
    /// Decompresses `job`'s records out of `record` (the chunk record's content) into
    /// `out`, checking the size and the CRC. The error says what is wrong with the chunk.
    fn decompress(
        &mut self,
        job: &ChunkJob,
        record: &[u8],
        out: &mut Vec<u8>,
    ) -> Result<(), String> {
        let data = &record[job.records.clone()];
        let size = job.size;
        out.clear();
        let read = match job.compression {
            Compression::None => {
                out.extend_from_slice(data);
                Ok(0)
            }
            // One call into a context kept from chunk to chunk, straight into the buffer
            // (the streaming decoder zeroes and copies through its own), when the declared
            // size may be reserved at once.
            // The room is the declared size, however large the buffer has grown: a chunk
            // that decompresses to more fails the same way in every buffer (an inline scan
            // and a read-ahead one report the same damage).
            Compression::Zstd if size <= BULK_ZSTD_BYTES => {
                out.reserve_exact(size as usize);
                let zstd = match &mut self.zstd {
                    Some(z) => Ok(z),
                    None => zstd::bulk::Decompressor::new().map(|z| self.zstd.insert(z)),
                };
                let mut room = Room {
                    out,
                    limit: size as usize,
                };
                zstd.and_then(|z| z.decompress_to_buffer(data, &mut room))
            }
            Compression::Zstd => {
                out.reserve(size.min(BULK_ZSTD_BYTES) as usize);
                zstd::stream::read::Decoder::new(data)
                    .and_then(|d| d.take(size + 1).read_to_end(out))
            }
            Compression::Lz4 => {
                out.reserve(size.min(64 << 20) as usize);
                lz4::Decoder::new(data).and_then(|d| d.take(size + 1).read_to_end(out))
            }
        };
        read.map_err(|e| format!("{} chunk: {e}", job.compression.name()))?;
        if out.len() as u64 != size {
            return Err(format!(
                "chunk decompressed to {}{} bytes, it declares {size}",
                out.len().min(size as usize + 1),
                if out.len() as u64 > size {
                    " or more"
                } else {
                    ""
                }
            ));
        }
        if job.check_crc && job.crc != 0 {
            let computed = crc32fast::hash(out);
            if computed != job.crc {
                return Err(format!(
                    "chunk CRC failed (saved {:#010x}, computed {computed:#010x})",
                    job.crc
                ));
            }
        }
        Ok(())
    }
}

/// Why a chunk could not be entered.
enum ChunkDamage {
    /// Damage inside the chunk: skip it, or fail, as the options say.
    Skippable(String),
    /// The chunk's fields disagree with its length: the framing cannot be trusted, so the
    /// scan resynchronises (or fails, as the options say).
    Framing(String),
    /// Not damage: the scan cannot go on.
    Fatal(ScanError),
}

/// Whether `content`, the start of an `n`-byte record's content, holds a chunk's fields
/// that add up: a known compression, a records length that fills the record, an
/// uncompressed size within `max`. `None`: too few bytes to tell.
fn chunk_fields_agree(n: u64, content: &[u8], max: u64) -> Option<bool> {
    let mut f = Fields::new(content);
    let size = f.u64("").ok().and(f.u64("").ok()).and(f.u64("").ok())?;
    f.u32("").ok()?;
    let comp_len = f.u32("").ok()?;
    if !matches!(comp_len, 0 | 3 | 4) {
        return Some(false);
    }
    let comp = f.take(u64::from(comp_len), "").ok()?;
    let records = f.u64("").ok()?;
    Some(
        matches!(comp, b"" | b"lz4" | b"zstd")
            && size <= max
            && n >= CHUNK_FIXED + u64::from(comp_len)
            && records == n - CHUNK_FIXED - u64::from(comp_len),
    )
}

/// Whether the record of head `head` and content `content` is a chunk but for its opcode.
fn chunk_signature(head: &[u8; RECORD_HEAD as usize], content: &[u8], max: u64) -> bool {
    let n = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
    n == content.len() as u64 && chunk_fields_agree(n, content, max) == Some(true)
}

/// Whether a chunk, a message index or the data-end record starts at `b[0]` (`fits`: whether a record of
/// that length fits in the file there). Too few bytes to tell is no.
fn resync_point(b: &[u8], max: u64, fits: impl Fn(u64) -> bool) -> bool {
    if b.len() < RECORD_HEAD as usize {
        return false;
    }
    let n = u64::from_le_bytes(b[1..9].try_into().unwrap_or_default());
    match b[0] {
        op::DATA_END => n == 4 && fits(n),
        // A message index: a channel id and 16-byte entries that fill the record.
        op::MESSAGE_INDEX if n <= max && fits(n) => {
            b.len() >= RECORD_HEAD as usize + 6 && n >= 6 && (n - 6) % 16 == 0 && {
                let entries = u32::from_le_bytes(b[11..15].try_into().unwrap_or_default());
                u64::from(entries) == n - 6
            }
        }
        op::CHUNK if n <= max && fits(n) => {
            chunk_fields_agree(n, &b[RECORD_HEAD as usize..], max) == Some(true)
        }
        _ => false,
    }
}

/// A record's meaning; `start` is where `content` lies in its buffer.
fn parse_record(
    op: u8,
    content: &[u8],
    in_chunk: bool,
    start: usize,
) -> Result<Option<Found>, String> {
    match op {
        op::SCHEMA => Ok(Some(Found::Schema(parse_schema(content)?))),
        op::CHANNEL => Ok(Some(Found::Channel(parse_channel(content)?))),
        op::MESSAGE => {
            let mut f = Fields::new(content);
            let channel = f.u16("channel id")?;
            let sequence = f.u32("sequence")?;
            let log_time = f.u64("log time")?;
            f.u64("publish time")?;
            let data = f.rest();
            Ok(Some(Found::Message {
                channel,
                sequence,
                log_time,
                in_chunk,
                start: start + (content.len() - data.len()),
                len: data.len(),
            }))
        }
        op::MESSAGE_INDEX => {
            let mut f = Fields::new(content);
            let channel = f.u16("channel id")?;
            let n = f.u32("message index records")?;
            Ok(Some(Found::MessageIndex(channel, u64::from(n) / 16)))
        }
        _ => Ok(None),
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
        let s = parse_schema(&rec).unwrap();
        assert_eq!(
            (s.id, s.name.as_str(), s.encoding.as_str(), &s.data[..]),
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

    /// Every record of a scan, described (a message by its fields, length and CRC), up to
    /// the error that ends it.
    fn described<R: Read>(mut s: Scanner<R>) -> Vec<String> {
        let mut out = Vec::new();
        while let Some(r) = s.next_record() {
            out.push(match r {
                Ok(Record::Message {
                    channel,
                    sequence,
                    log_time,
                    data,
                }) => format!(
                    "Message {{ {channel} {sequence} {log_time} {} {:08x} }}",
                    data.len(),
                    crc32fast::hash(data)
                ),
                Ok(r) => format!("{r:?}"),
                Err(e) => format!("error: {e}"),
            });
        }
        out
    }

    /// An MCAP file of `n` messages on five channels, of sizes from 0 to 3 KiB, in chunks of
    /// about `chunk` bytes (`None`: no chunks, every message a top-level record).
    fn file(n: u32, chunk: Option<u64>) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .use_chunks(chunk.is_some())
            .chunk_size(chunk)
            .compression(Some(mcap::Compression::Zstd))
            .create(io::Cursor::new(Vec::new()))
            .unwrap();
        let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let channels: Vec<u16> = (0..5)
            .map(|k| {
                w.add_channel(schema, &format!("/t{k}"), "json", &Default::default())
                    .unwrap()
            })
            .collect();
        for i in 0..n {
            let header = mcap::records::MessageHeader {
                channel_id: channels[i as usize % 5],
                sequence: i,
                log_time: u64::from(i),
                publish_time: u64::from(i),
            };
            let len = (i as usize * 7919) % 3072;
            let data: Vec<u8> = (0..len).map(|b| (b as u32 ^ i) as u8).collect();
            w.write_to_known_channel(&header, &data).unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn a_read_ahead_scan_yields_the_records_of_an_inline_scan() {
        // Small chunks (each followed by five message indexes, which the read-ahead thread
        // must send on without waiting), one big chunk, and no chunks at all (every message
        // carries its own buffer through the thread's pool).
        for chunk in [Some(4096), Some(1 << 30), None] {
            let b = file(2000, chunk);
            let len = Some(b.len() as u64);
            let inline = described(Scanner::new(&b[..], len, ScanOptions::default()).unwrap());
            let ahead = described(
                Scanner::read_ahead(io::Cursor::new(b.clone()), len, ScanOptions::default())
                    .unwrap(),
            );
            let messages = inline.iter().filter(|r| r.starts_with("Message {")).count();
            assert_eq!(messages, 2000, "{chunk:?}");
            let indexes = inline
                .iter()
                .filter(|r| r.starts_with("MessageIndex"))
                .count();
            assert_eq!(indexes > 0, chunk.is_some(), "{chunk:?}");
            assert!(inline == ahead, "{chunk:?}: the scans differ");
        }
    }

    #[test]
    fn a_read_ahead_scan_reports_the_damage_of_an_inline_scan() {
        // One flipped byte at 60 places in turn, in a file of small chunks: the chunks are
        // decompressed on two threads in turn, and must come out in order with the same
        // damage, skipped or fatal, at the same place.
        let b = file(600, Some(4096));
        let len = Some(b.len() as u64);
        for skip in [true, false] {
            let opts = ScanOptions {
                skip_damaged_chunks: skip,
                ..ScanOptions::default()
            };
            let (mut damaged, mut failed) = (0, 0);
            for at in (MAGIC.len()..b.len()).step_by(b.len() / 60) {
                let mut d = b.clone();
                d[at] ^= 0x5a;
                let inline = described(Scanner::new(&d[..], len, opts.clone()).unwrap());
                let ahead =
                    described(Scanner::read_ahead(io::Cursor::new(d), len, opts.clone()).unwrap());
                assert!(inline == ahead, "byte {at}, skip {skip}: the scans differ");
                damaged += inline.iter().any(|r| r.starts_with("DamagedChunk")) as usize;
                failed += inline.iter().any(|r| r.starts_with("error")) as usize;
            }
            // Most flips land in a chunk's compressed records.
            if skip {
                assert!(damaged > 30, "{damaged} scans skipped a chunk");
            } else {
                assert!(failed > 30 && damaged == 0, "{failed} scans failed");
            }
        }
    }

    #[test]
    fn a_chunk_larger_than_it_declares_is_the_same_damage_in_every_buffer() {
        // The third chunk declares one byte less than it holds (and no CRC). Inline, it
        // lands in the buffer the first two grew; read ahead, in another. Both must fail it
        // alike, and go on.
        let mut b = file(300, Some(4096));
        let mut at = MAGIC.len();
        let mut chunks = 0;
        while b[at] != op::DATA_END {
            let n = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
            if b[at] == op::CHUNK {
                chunks += 1;
                if chunks == 3 {
                    let size = at + RECORD_HEAD as usize + 16;
                    let declared = u64::from_le_bytes(b[size..size + 8].try_into().unwrap());
                    b[size..size + 8].copy_from_slice(&(declared - 1).to_le_bytes());
                    b[size + 8..size + 12].copy_from_slice(&0u32.to_le_bytes());
                }
            }
            at += RECORD_HEAD as usize + n;
        }
        assert!(chunks > 3, "{chunks} chunks");
        let len = Some(b.len() as u64);
        let inline = described(Scanner::new(&b[..], len, ScanOptions::default()).unwrap());
        let ahead = described(
            Scanner::read_ahead(io::Cursor::new(b.clone()), len, ScanOptions::default()).unwrap(),
        );
        let damage: Vec<_> = inline
            .iter()
            .filter(|r| r.starts_with("DamagedChunk"))
            .collect();
        assert_eq!(damage.len(), 1, "{damage:?}");
        assert!(inline == ahead, "the scans differ: {damage:?}");
    }

    #[test]
    fn decompression_does_not_depend_on_the_buffers_capacity() {
        let content: Vec<u8> = (0..5000u32).map(|i| (i * 31 % 251) as u8).collect();
        let record = zstd::bulk::compress(&content, 1).unwrap();
        for size in [4999, 5000, 5001] {
            let job = ChunkJob {
                at: 8,
                size,
                crc: 0,
                compression: Compression::Zstd,
                records: 0..record.len(),
                check_crc: true,
                skip_damaged: true,
            };
            let outcomes: Vec<_> = [0, 5000, 1 << 20]
                .into_iter()
                .map(|capacity| {
                    let mut out = Vec::with_capacity(capacity);
                    let r = Decompressor::default().decompress(&job, &record, &mut out);
                    (r, out.len())
                })
                .collect();
            assert_eq!(outcomes[0].0.is_ok(), size == 5000, "{size}: {outcomes:?}");
            assert!(
                outcomes.iter().all(|o| *o == outcomes[0]),
                "{size}: {outcomes:?}"
            );
        }
    }

    #[test]
    fn a_dropped_read_ahead_scanner_leaves_no_thread_behind() {
        use std::sync::atomic::{AtomicBool, Ordering};
        use std::sync::Arc;
        /// A source that says when it is dropped: the reading thread drops it as it ends.
        struct Watched(io::Cursor<Vec<u8>>, Arc<AtomicBool>);
        impl Read for Watched {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                self.0.read(buf)
            }
        }
        impl Drop for Watched {
            fn drop(&mut self) {
                self.1.store(true, Ordering::SeqCst);
            }
        }
        let b = file(2000, Some(4096));
        let len = Some(b.len() as u64);
        // Dropped before reading, in the middle, and after the end.
        for records in [0, 25, usize::MAX] {
            let dropped = Arc::new(AtomicBool::new(false));
            let source = Watched(io::Cursor::new(b.clone()), dropped.clone());
            let mut s = Scanner::read_ahead(source, len, ScanOptions::default()).unwrap();
            for _ in 0..records {
                if s.next_record().is_none() {
                    break;
                }
            }
            drop(s);
            assert!(
                dropped.load(Ordering::SeqCst),
                "after {records} records, the reading thread outlived its scanner"
            );
        }
    }

    #[test]
    fn a_short_or_foreign_source_is_not_mcap() {
        let e = Scanner::new(&b""[..], None, ScanOptions::default()).err();
        assert!(matches!(e, Some(ScanError::NotMcap(d)) if d.contains("empty")));
        let e = Scanner::new(&b"PK\x03\x04 not mcap"[..], None, ScanOptions::default()).err();
        assert!(matches!(e, Some(ScanError::NotMcap(_))));
    }

    #[test]
    fn a_length_beyond_the_limit_is_refused_before_allocating() {
        let mut b = MAGIC.to_vec();
        b.push(op::CHUNK);
        b.extend_from_slice(&(1u64 << 40).to_le_bytes());
        let mut s = Scanner::new(&b[..], None, ScanOptions::default()).unwrap();
        let e = s.next_record().unwrap().unwrap_err();
        assert!(matches!(e, ScanError::Corrupt { .. }), "{e}");
        // Within the limit but beyond the bytes: truncation, after reading what is there.
        let mut b = MAGIC.to_vec();
        b.push(op::SCHEMA);
        b.extend_from_slice(&(1u64 << 20).to_le_bytes());
        b.extend_from_slice(&[0; 10]);
        let mut s = Scanner::new(&b[..], None, ScanOptions::default()).unwrap();
        let e = s.next_record().unwrap().unwrap_err();
        assert!(matches!(e, ScanError::Truncated { .. }), "{e}");
    }
}
