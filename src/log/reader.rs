//! [`LogReader`]: streams the steps of a log back, one chunk in memory at a time.
//!
//! The file is read front to back by the bounded MCAP scanner ([`crate::mcap_scan`]) over a
//! [`BufReader`], never loaded whole nor memory-mapped, so replaying a long run costs the
//! memory of one chunk. The summary and footer are not needed: a log whose writer was killed
//! yields every step of its complete chunks and then reports [`LogError::Truncated`].
//! Lengths read from the file are capped by [`ReaderOptions::max_record_bytes`] before
//! anything is allocated for them.
//!
//! Each chunk's CRC is checked before any of its messages is yielded. A chunk that fails it
//! (or does not decompress) costs only its own messages: by default
//! ([`ReaderOptions::skip_damaged_chunks`]) the reader skips it, counts the steps it held
//! from its message indexes, goes on with the next chunk, and once every intact step has
//! been read reports the loss as [`LogError::DamagedChunks`] ([`LogReader::gaps`] lists the
//! chunks). Without skipping (replay, which cannot carry the controller's state across a
//! gap), the damaged chunk ends the reading with [`LogError::Corrupt`].
//!
//! The [`RunFooter`] comes after the last step; it is decoded on the way and available from
//! [`LogReader::footer`] once the stream has passed it, that is once
//! [`LogReader::next_step`] (or [`LogReader::next_record`]) has returned `None`.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::error::{LogError, LogResult};
use super::frame::{DynamicsFrame, RunFooter, RunHeader, StepFrame};
use super::proto::{self, StepView};
use super::topic;
use crate::mcap_scan::{Record, ScanError, ScanOptions, Scanner};

/// Options of [`LogReader`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderOptions {
    /// Largest record or (decompressed) chunk accepted (bytes). Anything claiming more is
    /// reported as corrupt instead of being allocated.
    pub max_record_bytes: usize,
    /// Size of the file buffer (bytes).
    pub buffer_size: usize,
    /// Skip a chunk whose CRC fails and go on (the loss is reported at the end as
    /// [`LogError::DamagedChunks`]); false: the damaged chunk ends the reading
    /// ([`LogError::Corrupt`]). Default true.
    pub skip_damaged_chunks: bool,
    /// Of a file ([`LogReader::open_with`]): read it and decompress its chunks on threads
    /// of their own, a few chunks ahead of the decoding ([`Scanner::read_ahead`]); a pipe is
    /// read inline all the same. Default true.
    pub read_ahead: bool,
}

impl Default for ReaderOptions {
    fn default() -> Self {
        ReaderOptions {
            max_record_bytes: 256 << 20,
            buffer_size: 1 << 16,
            skip_damaged_chunks: true,
            read_ahead: true,
        }
    }
}

/// A record of the log, in file order.
// Records are moved once each, out of the reader; boxing the step would cost an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum LogRecord {
    /// A message on [`topic::STEP`].
    Step(StepFrame),
    /// A message on [`topic::DYNAMICS`].
    Dynamics(DynamicsFrame),
}

/// A damaged chunk the reader skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkGap {
    /// Where the chunk record starts in the file (bytes).
    pub offset: u64,
    /// What is wrong with it (`chunk CRC failed ...`).
    pub detail: String,
    /// Steps read before it.
    pub after_step: u64,
    /// Steps it held: from its message indexes, or when those were lost with it (the
    /// scan resynchronised past them), from the step channel's sequence numbers on either
    /// side (0 when neither tells).
    pub lost_steps: u64,
}

/// What palpate reads of a channel.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Header,
    Step,
    Dynamics,
    Footer,
    Other,
}

#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    kind: Kind,
    protobuf: bool,
}

/// The message in hand: its channel and sequence (its bytes are in `LogReader::data`).
#[derive(Debug, Clone, Copy)]
struct Msg {
    channel: u16,
    kind: Kind,
    sequence: u32,
}

/// Streams a log: [`header`](Self::header) at once, then the steps (and dynamics) in order.
pub struct LogReader<R: Read = BufReader<File>> {
    path: PathBuf,
    scanner: Scanner<R>,
    channels: BTreeMap<u16, ChannelInfo>,
    /// The payload of the message in hand.
    data: Vec<u8>,
    header: RunHeader,
    log_format: u32,
    footer: Option<RunFooter>,
    steps: u64,
    done: bool,
    /// Whether the message indexes being read follow a damaged chunk.
    counting_gap: bool,
    gaps: Vec<ChunkGap>,
    gaps_reported: bool,
    /// Sequence number of the last step message.
    last_step_sequence: Option<u32>,
    /// Whether gaps were found since that step: the next step's sequence number settles
    /// their loss.
    gaps_unsettled: bool,
    topics: BTreeMap<String, u64>,
}

impl LogReader<BufReader<File>> {
    /// Opens the log at `path` and reads up to its header.
    pub fn open(path: impl AsRef<Path>) -> LogResult<Self> {
        Self::open_with(path, ReaderOptions::default())
    }

    /// [`Self::open`] with options.
    pub fn open_with(path: impl AsRef<Path>, opts: ReaderOptions) -> LogResult<Self> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|source| LogError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        // A pipe or a device has no length to check records against (its metadata says
        // 0), and is read inline: a read-ahead scanner waits for its reading thread when
        // dropped, and a silent pipe would keep it waiting.
        let regular = file.metadata().ok().filter(|m| m.is_file());
        let len = regular.as_ref().map(|m| m.len());
        let regular = regular.is_some();
        let source = BufReader::with_capacity(opts.buffer_size.max(4096), file);
        let scan = scan_options(&opts);
        let scanner = if opts.read_ahead && regular {
            Scanner::read_ahead(source, len, scan)
        } else {
            Scanner::new(source, len, scan)
        };
        Self::start(scanner, path)
    }
}

fn scan_options(opts: &ReaderOptions) -> ScanOptions {
    ScanOptions {
        max_record_bytes: opts.max_record_bytes as u64,
        check_crc: true,
        skip_damaged_chunks: opts.skip_damaged_chunks,
    }
}

impl<R: Read> LogReader<R> {
    /// Reads a log from any byte source; `label` names it in errors.
    pub fn from_reader(source: R, label: impl AsRef<Path>, opts: ReaderOptions) -> LogResult<Self> {
        Self::start(
            Scanner::new(source, None, scan_options(&opts)),
            label.as_ref(),
        )
    }

    fn start(scanner: Result<Scanner<R>, ScanError>, path: &Path) -> LogResult<Self> {
        let scanner = scanner.map_err(|e| match e {
            ScanError::NotMcap(detail) => LogError::NotMcap {
                path: path.to_path_buf(),
                detail,
            },
            ScanError::Io(source) => LogError::Io {
                path: path.to_path_buf(),
                source,
            },
            e => LogError::NotMcap {
                path: path.to_path_buf(),
                detail: e.to_string(),
            },
        })?;
        let mut reader = LogReader {
            path: path.to_path_buf(),
            scanner,
            channels: BTreeMap::new(),
            data: Vec::new(),
            header: placeholder_header(),
            log_format: 1,
            footer: None,
            steps: 0,
            done: false,
            counting_gap: false,
            gaps: Vec::new(),
            gaps_reported: false,
            last_step_sequence: None,
            gaps_unsettled: false,
            topics: BTreeMap::new(),
        };
        loop {
            let message = match reader.next_message() {
                Some(message) => message?,
                None => break,
            };
            match message.kind {
                Kind::Header => {
                    let record: HeaderRecord = reader.decode(message)?;
                    reader.header = record.header;
                    reader.log_format = record.log_format;
                    return Ok(reader);
                }
                Kind::Step | Kind::Dynamics => break,
                _ => {}
            }
        }
        Err(LogError::MissingChannel {
            path: reader.path,
            channel: topic::HEADER,
        })
    }

    /// The run's header.
    pub fn header(&self) -> &RunHeader {
        &self.header
    }

    /// The log's format version ([`topic::LOG_FORMAT`] for logs this build writes; 1 for
    /// logs of the JSON era, whose header has no `log_format`).
    pub fn log_format(&self) -> u32 {
        self.log_format
    }

    /// The run's footer, once the stream has passed it: after [`Self::next_step`] (or
    /// [`Self::next_record`]) has returned `None` without an error before, for a complete
    /// log. `None` before that, and for a log without footer (a killed run, whose reading
    /// ends with [`LogError::Truncated`], or a log from an older writer).
    pub fn footer(&self) -> Option<&RunFooter> {
        self.footer.as_ref()
    }

    /// The file (or label).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages seen so far per channel (topic), every channel included, sorted by topic.
    pub fn topic_counts(&self) -> &BTreeMap<String, u64> {
        &self.topics
    }

    /// Number of steps read so far.
    pub fn steps_read(&self) -> u64 {
        self.steps
    }

    /// The damaged chunks skipped so far, in file order.
    pub fn gaps(&self) -> &[ChunkGap] {
        &self.gaps
    }

    /// The next step, skipping (without decoding) every other message. After an error,
    /// `None`.
    pub fn next_step(&mut self) -> Option<LogResult<StepFrame>> {
        self.next_step_as::<StepFrame>()
    }

    /// The next step decoded as `T`: a view of the step record with only the fields it
    /// names (such as [`super::StepInputs`]), which skips the decoding of the others.
    /// After an error, `None`.
    pub fn next_step_as<T: StepView>(&mut self) -> Option<LogResult<T>> {
        let message = match self.next_step_message()? {
            Ok(m) => m,
            Err(e) => return Some(Err(e)),
        };
        let step = self.decode_binary(message, T::decode_protobuf);
        if step.is_ok() {
            self.steps += 1;
        }
        Some(step)
    }

    /// [`Self::next_step_as`] into `out`, which the view may reuse: for [`super::StepInputs`]
    /// a step of a binary log is then decoded without allocating once `out` has the run's
    /// sizes (the open-loop replay's loop). On error `out` holds a partial step. After an
    /// error, `None`.
    pub fn next_step_into<T: StepView>(&mut self, out: &mut T) -> Option<LogResult<()>> {
        let message = match self.next_step_message()? {
            Ok(m) => m,
            Err(e) => return Some(Err(e)),
        };
        let step = if self.channels[&message.channel].protobuf {
            T::decode_protobuf_into(&self.data, out)
                .map_err(|e| self.decode_error(message, e.to_string()))
        } else {
            self.decode(message).map(|v| *out = v)
        };
        if step.is_ok() {
            self.steps += 1;
        }
        Some(step)
    }

    /// The next message of the step channel, its bytes in `self.data`; the footer is
    /// decoded on the way.
    fn next_step_message(&mut self) -> Option<LogResult<Msg>> {
        loop {
            let message = match self.next_message()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            };
            match message.kind {
                Kind::Step => return Some(Ok(message)),
                Kind::Footer => {
                    if let Err(e) = self.decode_footer(message) {
                        return Some(Err(e));
                    }
                }
                _ => {}
            }
        }
    }

    /// The next step or dynamics frame. After an error, `None`.
    pub fn next_record(&mut self) -> Option<LogResult<LogRecord>> {
        loop {
            let message = match self.next_message()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            };
            match message.kind {
                Kind::Step => {
                    let step = self.decode_binary(message, proto::decode_step);
                    if step.is_ok() {
                        self.steps += 1;
                    }
                    return Some(step.map(LogRecord::Step));
                }
                Kind::Dynamics => {
                    return Some(
                        self.decode_binary(message, proto::decode_dynamics)
                            .map(LogRecord::Dynamics),
                    )
                }
                Kind::Footer => {
                    if let Err(e) = self.decode_footer(message) {
                        return Some(Err(e));
                    }
                }
                _ => {}
            }
        }
    }

    /// Iterator over the steps (see [`Self::next_step`]).
    pub fn steps(&mut self) -> Steps<'_, R> {
        Steps { reader: self }
    }

    /// Iterator over steps and dynamics frames (see [`Self::next_record`]).
    pub fn records(&mut self) -> Records<'_, R> {
        Records { reader: self }
    }

    fn decode_footer(&mut self, message: Msg) -> LogResult<()> {
        self.footer = Some(self.decode(message)?);
        Ok(())
    }

    /// Decodes a message of a channel that is protobuf from log format 2 on and JSON before.
    fn decode_binary<T: DeserializeOwned>(
        &mut self,
        message: Msg,
        binary: fn(&[u8]) -> Result<T, proto::ProtoError>,
    ) -> LogResult<T> {
        if !self.channels[&message.channel].protobuf {
            return self.decode(message);
        }
        binary(&self.data).map_err(|e| self.decode_error(message, e.to_string()))
    }

    fn decode_error(&mut self, message: Msg, detail: String) -> LogError {
        self.done = true;
        LogError::Decode {
            path: self.path.clone(),
            channel: self.channels[&message.channel].topic.clone(),
            sequence: message.sequence,
            at_step: self.steps,
            detail,
        }
    }

    /// Decodes a message of a JSON channel.
    fn decode<T: DeserializeOwned>(&mut self, message: Msg) -> LogResult<T> {
        let result = if self.channels[&message.channel].protobuf {
            Err(format!(
                "message encoding is `{}`, expected `{}`",
                topic::PROTOBUF,
                topic::JSON
            ))
        } else {
            serde_json::from_slice(&self.data).map_err(|e| e.to_string())
        };
        result.map_err(|detail| self.decode_error(message, detail))
    }

    /// The next message of a known channel (its payload into `data`), pulling bytes from
    /// the source as needed; skipped chunks are noted on the way.
    fn next_message(&mut self) -> Option<LogResult<Msg>> {
        if self.done {
            return None;
        }
        loop {
            let record = match self.scanner.next_record() {
                None => {
                    self.done = true;
                    return self.report_gaps();
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(self.damage(e)));
                }
                Some(Ok(record)) => record,
            };
            let counting = std::mem::replace(&mut self.counting_gap, false);
            match record {
                Record::Schema(_) => {}
                Record::Channel(c) => {
                    let kind = match c.topic.as_str() {
                        topic::HEADER => Kind::Header,
                        topic::STEP => Kind::Step,
                        topic::DYNAMICS => Kind::Dynamics,
                        topic::FOOTER => Kind::Footer,
                        _ => Kind::Other,
                    };
                    let protobuf = c.message_encoding == topic::PROTOBUF;
                    if kind != Kind::Other && !protobuf && c.message_encoding != topic::JSON {
                        self.done = true;
                        return Some(Err(LogError::Decode {
                            path: self.path.clone(),
                            channel: c.topic,
                            sequence: 0,
                            at_step: self.steps,
                            detail: format!(
                                "message encoding is `{}`, expected `{}` or `{}`",
                                c.message_encoding,
                                topic::PROTOBUF,
                                topic::JSON
                            ),
                        }));
                    }
                    self.channels.insert(
                        c.id,
                        ChannelInfo {
                            topic: c.topic,
                            kind,
                            protobuf,
                        },
                    );
                }
                Record::Message {
                    channel,
                    sequence,
                    data,
                    ..
                } => {
                    let Some(info) = self.channels.get(&channel) else {
                        // A message on a channel never declared: not a palpate record.
                        continue;
                    };
                    match self.topics.get_mut(info.topic.as_str()) {
                        Some(n) => *n += 1,
                        None => {
                            self.topics.insert(info.topic.clone(), 1);
                        }
                    }
                    if info.kind == Kind::Other {
                        continue;
                    }
                    let kind = info.kind;
                    if kind == Kind::Step {
                        let prev = self.last_step_sequence.replace(sequence);
                        if std::mem::replace(&mut self.gaps_unsettled, false) {
                            settle_gaps(&mut self.gaps, self.steps, prev, sequence);
                        }
                    }
                    self.data.clear();
                    self.data.extend_from_slice(data);
                    return Some(Ok(Msg {
                        channel,
                        kind,
                        sequence,
                    }));
                }
                Record::MessageIndex { channel, count } => {
                    if counting {
                        self.counting_gap = true;
                        let is_step = self
                            .channels
                            .get(&channel)
                            .is_some_and(|c| c.kind == Kind::Step);
                        if let (true, Some(gap)) = (is_step, self.gaps.last_mut()) {
                            gap.lost_steps += count;
                        }
                    }
                }
                Record::DamagedChunk { offset, detail } => {
                    self.gaps_unsettled = true;
                    self.gaps.push(ChunkGap {
                        offset,
                        detail,
                        after_step: self.steps,
                        lost_steps: 0,
                    });
                    self.counting_gap = true;
                }
            }
        }
    }

    /// At the end of a stream that skipped damaged chunks: the loss, once.
    fn report_gaps(&mut self) -> Option<LogResult<Msg>> {
        if self.gaps.is_empty() || self.gaps_reported {
            return None;
        }
        self.gaps_reported = true;
        let first = &self.gaps[0];
        Some(Err(LogError::DamagedChunks {
            path: self.path.clone(),
            chunks: self.gaps.len() as u32,
            lost_steps: self.gaps.iter().map(|g| g.lost_steps).sum(),
            at_step: self.steps,
            first_offset: first.offset,
            detail: format!("after step {}: {}", first.after_step, first.detail),
        }))
    }

    fn damage(&self, e: ScanError) -> LogError {
        let path = self.path.clone();
        let (at_step, offset) = (self.steps, self.scanner.offset());
        match e {
            ScanError::Io(source) => LogError::Io { path, source },
            // Nothing but the magic: not a log.
            ScanError::Truncated { .. } if offset <= crate::mcap_scan::MAGIC.len() as u64 => {
                LogError::NotMcap {
                    path,
                    detail: "the file holds only the MCAP magic".into(),
                }
            }
            ScanError::Truncated { detail, .. } => LogError::Truncated {
                path,
                at_step,
                offset,
                detail,
            },
            ScanError::NotMcap(detail) => LogError::NotMcap { path, detail },
            e @ (ScanError::Corrupt { .. } | ScanError::Unsupported { .. }) => LogError::Corrupt {
                path,
                at_step,
                offset,
                detail: e.to_string(),
            },
        }
    }
}

/// Iterator over the steps of a [`LogReader`].
pub struct Steps<'a, R: Read> {
    reader: &'a mut LogReader<R>,
}

impl<R: Read> Iterator for Steps<'_, R> {
    type Item = LogResult<StepFrame>;

    fn next(&mut self) -> Option<Self::Item> {
        self.reader.next_step()
    }
}

/// Iterator over the steps and dynamics frames of a [`LogReader`].
pub struct Records<'a, R: Read> {
    reader: &'a mut LogReader<R>,
}

impl<R: Read> Iterator for Records<'_, R> {
    type Item = LogResult<LogRecord>;

    fn next(&mut self) -> Option<Self::Item> {
        self.reader.next_record()
    }
}

/// Everything [`read_all`] found in a log.
#[derive(Debug)]
pub struct LogContents {
    /// The header.
    pub header: RunHeader,
    /// Every complete step, in order.
    pub steps: Vec<StepFrame>,
    /// Every complete dynamics frame, in order.
    pub dynamics: Vec<DynamicsFrame>,
    /// The footer, `None` for a killed run.
    pub footer: Option<RunFooter>,
    /// Damage that ended the reading early ([`LogError::is_damage`]), if any.
    pub damage: Option<LogError>,
}

/// Reads the header and every step of a log; damage after the header (truncation,
/// corruption) is returned as the third element instead of failing, with the steps before it.
pub fn read_all_steps(
    path: impl AsRef<Path>,
) -> LogResult<(RunHeader, Vec<StepFrame>, Option<LogError>)> {
    let mut reader = LogReader::open(path)?;
    let mut steps = Vec::new();
    let mut damage = None;
    for step in reader.steps() {
        match step {
            Ok(s) => steps.push(s),
            Err(e) if e.is_damage() => damage = Some(e),
            Err(e) => return Err(e),
        }
    }
    Ok((reader.header, steps, damage))
}

/// Like [`read_all_steps`], also collecting the dynamics frames.
pub fn read_all(path: impl AsRef<Path>) -> LogResult<LogContents> {
    let mut reader = LogReader::open(path)?;
    let mut steps = Vec::new();
    let mut dynamics = Vec::new();
    let mut damage = None;
    for record in reader.records() {
        match record {
            Ok(LogRecord::Step(s)) => steps.push(s),
            Ok(LogRecord::Dynamics(d)) => dynamics.push(d),
            Err(e) if e.is_damage() => damage = Some(e),
            Err(e) => return Err(e),
        }
    }
    Ok(LogContents {
        header: reader.header,
        steps,
        dynamics,
        footer: reader.footer,
        damage,
    })
}

/// The header record: the [`RunHeader`] and the log format (absent, that is 1, in logs of the
/// JSON era).
#[derive(serde::Deserialize)]
struct HeaderRecord {
    #[serde(flatten)]
    header: RunHeader,
    #[serde(default = "json_era")]
    log_format: u32,
}

/// At a step message of sequence number `sequence` (the last one before it: `prev`) after
/// gaps found since step `since`: the steps missing in between that the gaps did not count
/// (their message indexes lost with them) go to the last gap. Steps are numbered from 0 on
/// their channel.
fn settle_gaps(gaps: &mut [ChunkGap], since: u64, prev: Option<u32>, sequence: u32) {
    let missing = match prev {
        Some(p) => u64::from(sequence.wrapping_sub(p).saturating_sub(1)),
        None => u64::from(sequence),
    };
    let counted: u64 = gaps
        .iter()
        .filter(|g| g.after_step == since)
        .map(|g| g.lost_steps)
        .sum();
    if let Some(last) = gaps.last_mut() {
        last.lost_steps += missing.saturating_sub(counted);
    }
}

fn json_era() -> u32 {
    1
}

/// Stands in for the header until it is read; never visible to callers.
fn placeholder_header() -> RunHeader {
    RunHeader::default()
}
