//! [`LogReader`]: streams the steps of a log back, one chunk in memory at a time.
//!
//! The file is read front to back through `mcap::sans_io::MessageReader` over a
//! [`BufReader`], never loaded whole nor memory-mapped, so replaying a long run costs the
//! memory of one chunk. The summary and footer are not needed: a log whose writer was killed
//! yields every step of its complete chunks and then reports [`LogError::Truncated`]. Each
//! chunk's CRC is checked before any of its messages is yielded, so damage inside a chunk
//! loses that chunk and is reported as [`LogError::Corrupt`], never as wrong steps. Lengths
//! read from the file are capped by [`ReaderOptions::max_record_bytes`] before anything is
//! allocated for them.
//!
//! The [`RunFooter`] comes after the last step; it is decoded on the way and available from
//! [`LogReader::footer`] once the stream has passed it, that is once
//! [`LogReader::next_step`] (or [`LogReader::next_record`]) has returned `None`.
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::{Path, PathBuf};

use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
use mcap::{McapError, Message};
use serde::de::DeserializeOwned;

use super::error::{LogError, LogResult};
use super::frame::{DynamicsFrame, RunFooter, RunHeader, StepFrame, StepView};
use super::{proto, topic};

/// Options of [`LogReader`].
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderOptions {
    /// Largest record or (decompressed) chunk accepted (bytes). Anything claiming more is
    /// reported as corrupt instead of being allocated.
    pub max_record_bytes: usize,
    /// Size of the file buffer (bytes).
    pub buffer_size: usize,
}

impl Default for ReaderOptions {
    fn default() -> Self {
        ReaderOptions {
            max_record_bytes: 256 << 20,
            buffer_size: 1 << 16,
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

/// Largest read handed to the source at once; the MCAP reader's buffer only grows with bytes
/// actually read, whatever a (possibly corrupt) length field asks for.
const READ_STEP: usize = 1 << 16;

/// Streams a log: [`header`](Self::header) at once, then the steps (and dynamics) in order.
pub struct LogReader<R: Read = BufReader<File>> {
    path: PathBuf,
    source: R,
    reader: MessageReader,
    header: RunHeader,
    log_format: u32,
    footer: Option<RunFooter>,
    offset: u64,
    steps: u64,
    done: bool,
    topics: std::collections::BTreeMap<String, u64>,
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
        let source = BufReader::with_capacity(opts.buffer_size.max(4096), file);
        Self::from_reader(source, path, opts)
    }
}

impl<R: Read> LogReader<R> {
    /// Reads a log from any byte source; `label` names it in errors.
    pub fn from_reader(source: R, label: impl AsRef<Path>, opts: ReaderOptions) -> LogResult<Self> {
        let options = LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(opts.max_record_bytes);
        let mut reader = LogReader {
            path: label.as_ref().to_path_buf(),
            source,
            reader: MessageReader::new_with_options(options),
            header: placeholder_header(),
            log_format: 1,
            footer: None,
            offset: 0,
            steps: 0,
            done: false,
            topics: std::collections::BTreeMap::new(),
        };
        loop {
            let message = match reader.next_message() {
                Some(message) => message?,
                None => break,
            };
            match message.channel.topic.as_str() {
                topic::HEADER => {
                    let record: HeaderRecord = reader.decode(&message)?;
                    reader.header = record.header;
                    reader.log_format = record.log_format;
                    return Ok(reader);
                }
                topic::STEP | topic::DYNAMICS => break,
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
    pub fn topic_counts(&self) -> &std::collections::BTreeMap<String, u64> {
        &self.topics
    }

    /// Number of steps read so far.
    pub fn steps_read(&self) -> u64 {
        self.steps
    }

    /// The next step, skipping (without decoding) every other message. After an error,
    /// `None`.
    pub fn next_step(&mut self) -> Option<LogResult<StepFrame>> {
        loop {
            let message = match self.next_message()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            };
            match message.channel.topic.as_str() {
                topic::STEP => return Some(self.decode_step(&message)),
                topic::FOOTER => {
                    if let Err(e) = self.decode_footer(&message) {
                        return Some(Err(e));
                    }
                }
                _ => {}
            }
        }
    }

    /// The next step decoded as `T`: a view of the step record with only the fields it
    /// names (such as [`super::StepInputs`]), which skips the parsing of the others. After
    /// an error, `None`.
    pub fn next_step_as<T: StepView>(&mut self) -> Option<LogResult<T>> {
        loop {
            let message = match self.next_message()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            };
            match message.channel.topic.as_str() {
                topic::STEP => {
                    let step = if message.channel.message_encoding == topic::PROTOBUF {
                        self.decode_step_frame(&message).map(T::from)
                    } else {
                        self.decode(&message)
                    };
                    if step.is_ok() {
                        self.steps += 1;
                    }
                    return Some(step);
                }
                topic::FOOTER => {
                    if let Err(e) = self.decode_footer(&message) {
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
            match message.channel.topic.as_str() {
                topic::STEP => return Some(self.decode_step(&message).map(LogRecord::Step)),
                topic::DYNAMICS => {
                    return Some(
                        self.decode_binary(&message, proto::decode_dynamics)
                            .map(LogRecord::Dynamics),
                    )
                }
                topic::FOOTER => {
                    if let Err(e) = self.decode_footer(&message) {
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

    fn decode_step(&mut self, message: &Message<'static>) -> LogResult<StepFrame> {
        let step = self.decode_step_frame(message)?;
        self.steps += 1;
        Ok(step)
    }

    fn decode_step_frame(&mut self, message: &Message<'static>) -> LogResult<StepFrame> {
        self.decode_binary(message, proto::decode_step)
    }

    /// Decodes a message of a channel that is protobuf from log format 2 on and JSON before.
    fn decode_binary<T: DeserializeOwned>(
        &mut self,
        message: &Message<'static>,
        binary: fn(&[u8]) -> Result<T, proto::ProtoError>,
    ) -> LogResult<T> {
        if message.channel.message_encoding != topic::PROTOBUF {
            return self.decode(message);
        }
        binary(&message.data).map_err(|e| self.decode_error(message, e.to_string()))
    }

    fn decode_error(&mut self, message: &Message<'static>, detail: String) -> LogError {
        self.done = true;
        LogError::Decode {
            path: self.path.clone(),
            channel: message.channel.topic.clone(),
            sequence: message.sequence,
            at_step: self.steps,
            detail,
        }
    }

    fn decode_footer(&mut self, message: &Message<'static>) -> LogResult<()> {
        self.footer = Some(self.decode(message)?);
        Ok(())
    }

    /// Decodes a message of a JSON channel.
    fn decode<T: DeserializeOwned>(&mut self, message: &Message<'static>) -> LogResult<T> {
        let result = if message.channel.message_encoding != topic::JSON {
            Err(format!(
                "message encoding is `{}`, expected `{}`",
                message.channel.message_encoding,
                topic::JSON
            ))
        } else {
            serde_json::from_slice(&message.data).map_err(|e| e.to_string())
        };
        result.map_err(|detail| self.decode_error(message, detail))
    }

    /// The next message of any channel, pulling bytes from the source as needed.
    fn next_message(&mut self) -> Option<LogResult<Message<'static>>> {
        if self.done {
            return None;
        }
        loop {
            match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Ok(MessageReadEvent::ReadRequest(need))) => {
                    let buf = self.reader.insert(need.clamp(1, READ_STEP));
                    let read = loop {
                        match self.source.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                            Err(source) => {
                                self.done = true;
                                return Some(Err(LogError::Io {
                                    path: self.path.clone(),
                                    source,
                                }));
                            }
                        }
                    };
                    self.offset += read as u64;
                    self.reader.notify_read(read);
                }
                Some(Ok(MessageReadEvent::Message(message))) => {
                    match self.topics.get_mut(message.channel.topic.as_str()) {
                        Some(n) => *n += 1,
                        None => {
                            self.topics.insert(message.channel.topic.clone(), 1);
                        }
                    }
                    return Some(Ok(message));
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(self.damage(e)));
                }
            }
        }
    }

    fn damage(&self, e: McapError) -> LogError {
        let path = self.path.clone();
        let (at_step, offset) = (self.steps, self.offset);
        // The magic is the first 8 bytes: failing there means this is not an MCAP file.
        if offset <= mcap::MAGIC.len() as u64
            && matches!(e, McapError::BadMagic | McapError::UnexpectedEof)
        {
            return LogError::NotMcap {
                path,
                detail: if offset == 0 {
                    "the file is empty".to_string()
                } else {
                    format!("{e} in the first {offset} bytes")
                },
            };
        }
        // A chunk whose writer died still has its placeholder lengths (all ones).
        let unfinished = |len: u64| len > u64::MAX / 2;
        match e {
            McapError::Io(source) => LogError::Io { path, source },
            McapError::UnexpectedEof
            | McapError::UnexpectedEoc
            | McapError::BadChunkLength { .. } => LogError::Truncated {
                path,
                at_step,
                offset,
                detail: e.to_string(),
            },
            McapError::RecordTooLarge { len, .. } | McapError::ChunkTooLarge(len)
                if unfinished(len) =>
            {
                LogError::Truncated {
                    path,
                    at_step,
                    offset,
                    detail: format!("unfinished chunk: {e}"),
                }
            }
            e => LogError::Corrupt {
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

fn json_era() -> u32 {
    1
}

/// Stands in for the header until it is read; never visible to callers.
fn placeholder_header() -> RunHeader {
    RunHeader {
        program: String::new(),
        version: String::new(),
        scenario: String::new(),
        controller: String::new(),
        hand: String::new(),
        object: String::new(),
        seed: 0,
        dt: 0.0,
        duration: 0.0,
        options_toml: String::new(),
        robot_json: String::new(),
        model_xml: String::new(),
        task_json: String::new(),
        object_pos: [0.0; 3],
        object_quat: [1.0, 0.0, 0.0, 0.0],
    }
}
