//! [`LogWriter`]: writes a run as a chunked, zstd-compressed MCAP file.
//!
//! Layout: the first chunk holds the channel and schema records, the [`RunHeader`] on
//! [`topic::HEADER`] and the [`SceneUpdate`](super::foxglove::SceneUpdate) on [`topic::SCENE`],
//! followed by the `palpate.run` Metadata record; then chunks of about
//! [`WriterOptions::chunk_size`] bytes (uncompressed) of steps, dynamics, transforms, point
//! clouds and contact arrows; the last of them ends with the [`RunFooter`] on
//! [`topic::FOOTER`] when the caller wrote one ([`LogWriter::write_footer`]); then the MCAP
//! summary (schemas, channels, statistics, chunk and metadata indexes). Every time a chunk is closed the buffered bytes are handed to the
//! operating system, so a run killed mid-way leaves a file readable up to its last complete
//! chunk (see [`super::LogReader`]). All timestamps are simulation time in nanoseconds
//! (`log_time = publish_time`), never the wall clock, so logs are deterministic.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{McapError, WriteOptions};
use serde::Serialize;

use super::cloud::TactileCloud;
use super::error::{LogError, LogResult};
use super::foxglove::{self, ArrowStyle};
use super::frame::{
    BodyPose, DynamicsFrame, ReplayFrame, RunFooter, RunHeader, SceneBody, StepFrame,
};
use super::proto;
use super::schema;
use super::step_row::StepRow;
use super::tee::{Tee, TeeSink};
use super::topic;

/// Options of [`LogWriter`]. The defaults suit a 1 kHz simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// Target uncompressed chunk size (bytes). A chunk is closed, and flushed to the operating
    /// system, once it holds at least this much; smaller chunks lose less when a run is killed
    /// and compress a little worse.
    pub chunk_size: u64,
    /// zstd level (0: zstd's default, 3; 1, the default here, is about twice as fast and
    /// barely larger on float-heavy JSON; 19 is smallest).
    pub compression_level: u32,
    /// zstd's own worker threads (0: none). Each chunk is compressed as one zstd frame that
    /// is finished when the chunk closes, so these rarely help; [`Self::queue_len`] is what
    /// takes compression off the caller's thread.
    pub compression_threads: u32,
    /// Minimum simulated time between two messages on [`topic::TACTILE_CLOUD`] and
    /// [`topic::TACTILE_CONTACTS`] (s). The cloud is only rewritten when it has new points.
    pub cloud_period_s: f64,
    /// Edge of the voxels that deduplicate the tactile cloud (m).
    pub cloud_voxel_m: f64,
    /// Hard cap on the number of points in the tactile cloud.
    pub cloud_max_points: usize,
    /// Looks of the arrows on [`topic::TACTILE_CONTACTS`].
    pub arrows: ArrowStyle,
    /// Capacity of the file buffer (bytes).
    pub buffer_size: usize,
    /// Messages queued for the writer thread, which owns the MCAP writer and compresses the
    /// chunks, so that the caller's thread only encodes JSON. When the queue is full the
    /// caller waits. 0: no thread, everything happens in the caller's thread. A killed
    /// process loses the queued messages along with the open chunk.
    pub queue_len: usize,
    /// A live server to stream the log to while it is written (see [`crate::live`], whose
    /// [`LiveTap::tee`](crate::live::LiveTap::tee) makes one; any [`Tee`] will do): every
    /// channel is advertised there too, and every message written to the file is published
    /// with the same bytes, on the writer's thread. Default: none.
    pub live: Option<Tee>,
    /// Channels of the caller's own, JSON-encoded (the robot bridge's raw sensor messages),
    /// written with [`LogWriter::write_extra`] by their index here. Default: none.
    pub extra_channels: Vec<ExtraChannel>,
}

/// A JSON channel of the caller's own (see [`WriterOptions::extra_channels`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraChannel {
    /// Topic.
    pub topic: String,
    /// Schema name (`sensor_msgs/JointState`, ...).
    pub schema_name: String,
    /// JSON schema of the messages.
    pub schema: serde_json::Value,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            chunk_size: 1 << 20,
            compression_level: 1,
            compression_threads: 0,
            cloud_period_s: 0.1,
            cloud_voxel_m: 0.002,
            cloud_max_points: 100_000,
            arrows: ArrowStyle::default(),
            buffer_size: 1 << 16,
            queue_len: 256,
            live: None,
            extra_channels: Vec::new(),
        }
    }
}

/// What [`LogWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct LogStats {
    /// The log file (or the label given to [`LogWriter::new`]).
    pub path: PathBuf,
    /// Messages on [`topic::STEP`].
    pub steps: u64,
    /// Messages on [`topic::DYNAMICS`].
    pub dynamics: u64,
    /// Messages on [`topic::TF`].
    pub pose_messages: u64,
    /// Messages on [`topic::TACTILE_CLOUD`].
    pub cloud_messages: u64,
    /// Messages on [`topic::TACTILE_CONTACTS`].
    pub contact_messages: u64,
    /// Points in the final tactile cloud.
    pub cloud_points: usize,
    /// Contact positions refused because the cloud had reached its cap.
    pub cloud_points_dropped: u64,
    /// Scene primitives skipped because of an unknown `kind`.
    pub skipped_primitives: usize,
    /// Messages on all channels.
    pub messages: u64,
    /// Chunks.
    pub chunks: u32,
    /// Size of the file (bytes).
    pub bytes: u64,
}

/// A channel id and its next sequence number.
#[derive(Debug, Clone, Copy)]
struct Chan {
    id: u16,
    seq: u32,
}

impl Chan {
    fn header(&mut self, t_ns: u64) -> MessageHeader {
        let header = MessageHeader {
            channel_id: self.id,
            sequence: self.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.seq = self.seq.wrapping_add(1);
        header
    }
}

#[derive(Debug, Clone, Copy)]
struct Channels {
    header: Chan,
    step: Chan,
    stats: Chan,
    log: Chan,
    dynamics: Chan,
    tf: Chan,
    scene: Chan,
    cloud: Chan,
    contacts: Chan,
    replay: Chan,
    footer: Chan,
}

/// The MCAP writer and the chunking policy, and the live server's side of the same messages.
struct Sink<W: Write + Seek> {
    path: PathBuf,
    mcap: mcap::Writer<W>,
    chunk_size: u64,
    chunk_bytes: u64,
    live: Option<Box<dyn TeeSink>>,
}

/// Bytes a message record adds to a chunk besides its payload: opcode, length, channel id,
/// sequence, log time, publish time.
const MESSAGE_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

impl<W: Write + Seek> Sink<W> {
    fn err(&self, e: McapError) -> LogError {
        mcap_error(&self.path, e)
    }

    fn write(&mut self, header: &MessageHeader, data: &[u8]) -> LogResult<()> {
        if let Err(e) = self.mcap.write_to_known_channel(header, data) {
            return Err(self.err(e));
        }
        if let Some(live) = &mut self.live {
            live.publish(header.channel_id, header.log_time, data);
        }
        self.chunk_bytes += data.len() as u64 + MESSAGE_OVERHEAD;
        if self.chunk_bytes >= self.chunk_size {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes a Metadata record (closing the current chunk) and flushes.
    fn metadata(&mut self, metadata: &Metadata) -> LogResult<()> {
        if let Err(e) = self.mcap.write_metadata(metadata) {
            return Err(self.err(e));
        }
        self.close_chunk()
    }

    /// Closes the current chunk and hands everything written so far to the operating system.
    fn close_chunk(&mut self) -> LogResult<()> {
        self.chunk_bytes = 0;
        self.mcap.flush().map_err(|e| mcap_error(&self.path, e))
    }

    /// Writes the MCAP summary and footer records; returns (messages, chunks) and the stream.
    fn finish(mut self) -> LogResult<Finished<W>> {
        let summary = match self.mcap.finish() {
            Ok(s) => s,
            Err(e) => return Err(self.err(e)),
        };
        let (messages, chunks) = summary
            .stats
            .as_ref()
            .map_or((0, 0), |s| (s.message_count, s.chunk_count));
        let mut w = self.mcap.into_inner();
        let io = |source| LogError::Io {
            path: self.path.clone(),
            source,
        };
        w.flush().map_err(io)?;
        let bytes = w.seek(SeekFrom::End(0)).map_err(io)?;
        Ok(Finished {
            messages,
            chunks,
            bytes,
            w,
        })
    }
}

struct Finished<W> {
    messages: u64,
    chunks: u32,
    bytes: u64,
    w: W,
}

fn mcap_error(path: &Path, e: McapError) -> LogError {
    match e {
        McapError::Io(source) => LogError::Io {
            path: path.to_path_buf(),
            source,
        },
        source => LogError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    }
}

/// One message on its way to the sink: already encoded, or a step frame the writer thread
/// encodes itself (so encoding runs beside the simulation, not in its loop).
enum Item {
    Bytes(MessageHeader, Vec<u8>),
    /// A step, and the header of its `/palpate/stats` row, which the writer thread derives
    /// from the frame and writes right after it.
    Step(MessageHeader, MessageHeader, Box<StepFrame>),
}

/// What the caller's thread asks the writer thread to do.
enum Command {
    Message(Item),
    /// Messages travel in batches to the writer thread, to wake it less often.
    Batch(Vec<Item>),
    Metadata(Metadata),
    Flush,
}

/// What an item leaves for reuse once written.
enum Spare {
    Bytes(Vec<u8>),
    Step(Box<StepFrame>),
}

/// Encodes and writes one item; returns its buffer (bytes, or the step frame) for reuse.
fn write_item<W: Write + Seek>(
    sink: &mut Sink<W>,
    item: Item,
    scratch: &mut Scratch,
) -> LogResult<Spare> {
    match item {
        Item::Bytes(header, data) => {
            sink.write(&header, &data)?;
            Ok(Spare::Bytes(data))
        }
        Item::Step(header, stats, frame) => {
            proto::encode_step_with(&frame, &mut scratch.step, &mut scratch.bytes);
            sink.write(&header, &scratch.bytes)?;
            scratch.bytes.clear();
            serde_json::to_writer(&mut scratch.bytes, &StepRow::of(&frame)).map_err(|source| {
                LogError::Encode {
                    channel: topic::STATS,
                    source,
                }
            })?;
            sink.write(&stats, &scratch.bytes)?;
            Ok(Spare::Step(frame))
        }
    }
}

/// The buffers a step is encoded through, kept from step to step.
#[derive(Default)]
struct Scratch {
    step: proto::Step,
    bytes: Vec<u8>,
}

/// Step frames kept for reuse by the caller's thread, at most: about what is in flight.
const SPARE_FRAMES: usize = 4 * BATCH;

/// Messages per batch sent to the writer thread.
const BATCH: usize = 64;

/// Where messages go: straight into the MCAP writer, or through a queue to a thread that
/// owns it.
enum Backend<W: Write + Seek + Send + 'static> {
    /// The sink and the buffer of the last message, reused for the next one.
    Inline(Box<Sink<W>>, Vec<u8>),
    Thread {
        /// Messages not yet sent to the writer thread.
        pending: Vec<Item>,
        queue: SyncSender<Command>,
        /// Buffers and step frames coming back from the writer thread, reused for the
        /// next messages.
        spare: Receiver<Spare>,
        /// Step frames back from the writer thread, for [`LogWriter::spare_step`] (boxed,
        /// as they travel).
        #[allow(clippy::vec_box)]
        frames: Vec<Box<StepFrame>>,
        worker: JoinHandle<LogResult<Finished<W>>>,
    },
    /// The writer thread failed and its error has been reported.
    Failed,
}

fn writer_thread<W: Write + Seek>(
    mut sink: Sink<W>,
    queue: Receiver<Command>,
    spare: Sender<Spare>,
) -> LogResult<Finished<W>> {
    let mut scratch = Scratch::default();
    for command in queue {
        match command {
            // The caller may be gone already; then the buffers are simply freed.
            Command::Message(item) => {
                let _ = spare.send(write_item(&mut sink, item, &mut scratch)?);
            }
            Command::Batch(messages) => {
                for item in messages {
                    let _ = spare.send(write_item(&mut sink, item, &mut scratch)?);
                }
            }
            Command::Metadata(metadata) => sink.metadata(&metadata)?,
            Command::Flush => sink.close_chunk()?,
        }
    }
    sink.finish()
}

impl<W: Write + Seek + Send + 'static> Backend<W> {
    fn start(sink: Sink<W>, opts: &WriterOptions) -> LogResult<Self> {
        if opts.queue_len == 0 {
            return Ok(Backend::Inline(Box::new(sink), Vec::new()));
        }
        let path = sink.path.clone();
        let (queue, commands) = mpsc::sync_channel(opts.queue_len.div_ceil(BATCH));
        let (give_back, spare) = mpsc::channel();
        let worker = std::thread::Builder::new()
            .name("palpate-log".into())
            .spawn(move || writer_thread(sink, commands, give_back))
            .map_err(|source| LogError::Io { path, source })?;
        Ok(Backend::Thread {
            pending: Vec::with_capacity(BATCH),
            queue,
            spare,
            frames: Vec::new(),
            worker,
        })
    }

    /// A buffer for the next message.
    fn buffer(&mut self) -> Vec<u8> {
        match self {
            Backend::Inline(_, spare) => std::mem::take(spare),
            Backend::Thread { spare, frames, .. } => {
                while let Ok(back) = spare.try_recv() {
                    match back {
                        Spare::Bytes(data) => return data,
                        Spare::Step(f) if frames.len() < SPARE_FRAMES => frames.push(f),
                        Spare::Step(_) => {}
                    }
                }
                Vec::new()
            }
            Backend::Failed => Vec::new(),
        }
    }

    /// A step frame for the next step: one the writer thread is done with, or a new one.
    fn frame(&mut self) -> Box<StepFrame> {
        if let Backend::Thread { spare, frames, .. } = self {
            if let Some(f) = frames.pop() {
                return f;
            }
            while let Ok(back) = spare.try_recv() {
                match back {
                    Spare::Step(f) => return f,
                    // Bytes buffers are plentiful; drop those that come first.
                    Spare::Bytes(_) => {}
                }
            }
        }
        Box::default()
    }

    fn send(&mut self, path: &Path, command: Command) -> LogResult<()> {
        match self {
            Backend::Inline(sink, spare) => match command {
                Command::Message(item) => {
                    let mut scratch = Scratch::default();
                    if let Spare::Bytes(data) = write_item(sink, item, &mut scratch)? {
                        *spare = data;
                    }
                    Ok(())
                }
                Command::Batch(messages) => {
                    let mut scratch = Scratch::default();
                    for item in messages {
                        write_item(sink, item, &mut scratch)?;
                    }
                    Ok(())
                }
                Command::Metadata(metadata) => sink.metadata(&metadata),
                Command::Flush => sink.close_chunk(),
            },
            Backend::Thread { pending, queue, .. } => {
                let sent = match command {
                    Command::Message(item) => {
                        pending.push(item);
                        if pending.len() < BATCH {
                            return Ok(());
                        }
                        let batch = std::mem::replace(pending, Vec::with_capacity(BATCH));
                        queue.send(Command::Batch(batch))
                    }
                    command => {
                        let batch = std::mem::take(pending);
                        queue
                            .send(Command::Batch(batch))
                            .and_then(|()| queue.send(command))
                    }
                };
                if sent.is_ok() {
                    return Ok(());
                }
                // The writer thread stopped on an error: report it.
                match self.stop(path) {
                    Err(e) => Err(e),
                    Ok(_) => Err(failed(path)),
                }
            }
            Backend::Failed => Err(failed(path)),
        }
    }

    /// Writes the summary, waiting for the writer thread to drain its queue.
    fn stop(&mut self, path: &Path) -> LogResult<Finished<W>> {
        match std::mem::replace(self, Backend::Failed) {
            Backend::Inline(sink, _) => (*sink).finish(),
            Backend::Thread {
                pending,
                queue,
                worker,
                ..
            } => {
                // If the thread is gone its error is reported by join below.
                let _ = queue.send(Command::Batch(pending));
                drop(queue);
                worker.join().unwrap_or_else(|_| {
                    Err(LogError::Io {
                        path: path.to_path_buf(),
                        source: io::Error::other("the log writer thread panicked"),
                    })
                })
            }
            Backend::Failed => Err(failed(path)),
        }
    }
}

fn failed(path: &Path) -> LogError {
    mcap_error(path, McapError::AttemptedWriteAfterFailure)
}

/// A `Write + Seek` that keeps nothing: the file side of a log that is only streamed live
/// (`palpate replay --live` without `--out`). It tracks the position and length the MCAP
/// writer asks for.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Discard {
    pos: u64,
    len: u64,
}

impl Write for Discard {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.pos += buf.len() as u64;
        self.len = self.len.max(self.pos);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for Discard {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let target = match to {
            SeekFrom::Start(p) => Some(p),
            SeekFrom::End(d) => self.len.checked_add_signed(d),
            SeekFrom::Current(d) => self.pos.checked_add_signed(d),
        };
        self.pos = target.ok_or_else(|| io::Error::other("seek before the start"))?;
        Ok(self.pos)
    }
}

/// A boxed log destination: a file, or [`Discard`].
pub trait LogSink: Write + Seek + Send {}
impl<T: Write + Seek + Send> LogSink for T {}

/// Simulation time (s) to MCAP nanoseconds; negative and non-finite times map to 0.
pub fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// Writes a run to an MCAP file: see the [module documentation](self) for the layout and
/// [`topic`] for the channels.
///
/// By default the MCAP writer and its zstd compression run on a thread of their own (see
/// [`WriterOptions::queue_len`]); the caller's thread only encodes JSON. Dropping the writer
/// without [`finish`](Self::finish) (for example while unwinding from a panic) still writes
/// the summary.
pub struct LogWriter<W: Write + Seek + Send + 'static = BufWriter<File>> {
    path: PathBuf,
    backend: Backend<W>,
    ch: Channels,
    /// The channels of [`WriterOptions::extra_channels`].
    extra: Vec<Chan>,
    cloud: TactileCloud,
    next_cloud_t: f64,
    arrows_shown: bool,
    /// Whether the [`RunFooter`] was written (nothing may follow it).
    footer_written: bool,
    opts: WriterOptions,
    stats: LogStats,
    /// The contacts of the step in hand, kept for their cloud and arrows once the frame
    /// is on its way to the writer thread (a buffer reused from step to step).
    contacts: Vec<super::ContactRecord>,
}

impl LogWriter<BufWriter<File>> {
    /// Creates (or truncates) the log file at `path` and writes the header, the scene and the
    /// `palpate.run` metadata.
    pub fn create(
        path: impl AsRef<Path>,
        header: &RunHeader,
        scene: &[SceneBody],
        opts: WriterOptions,
    ) -> LogResult<Self> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| LogError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        // MCAP's chunk and summary offsets are file positions: a device or a pipe (say
        // /dev/null) reports none, which would send the writer's offsets negative.
        let regular = file.metadata().map(|m| m.is_file()).unwrap_or(false);
        if !regular {
            return Err(LogError::Create {
                path: path.to_path_buf(),
                source: io::Error::other(
                    "not a regular file (an MCAP log records file offsets, so it must be \
                     written to a file)",
                ),
            });
        }
        let w = BufWriter::with_capacity(opts.buffer_size.max(4096), file);
        Self::new(w, path, header, scene, opts)
    }
}

impl<W: Write + Seek + Send + 'static> LogWriter<W> {
    /// Writes a log into `w` (a file, a `Cursor<Vec<u8>>`, ...); `label` names it in errors
    /// and in [`LogStats::path`].
    pub fn new(
        w: W,
        label: impl AsRef<Path>,
        header: &RunHeader,
        scene: &[SceneBody],
        opts: WriterOptions,
    ) -> LogResult<Self> {
        let path = label.as_ref().to_path_buf();
        let mcap_opts = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(opts.compression_level)
            .compression_threads(opts.compression_threads)
            .chunk_size(None) // we close chunks ourselves, see Sink::write
            .profile("")
            .library(format!(
                "palpate/{} {}",
                crate::VERSION,
                mcap::LIBRARY_IDENTIFIER
            ));
        let mcap = mcap_opts.create(w).map_err(|e| mcap_error(&path, e))?;
        let mut sink = Sink {
            path: path.clone(),
            mcap,
            chunk_size: opts.chunk_size.max(1),
            chunk_bytes: 0,
            live: opts.live.as_ref().map(Tee::sink),
        };
        let ch = register_channels(&mut sink)?;
        let extra = opts
            .extra_channels
            .iter()
            .map(|c| add_channel(&mut sink, topic::EXTRA, &c.topic, &c.schema_name, &c.schema))
            .collect::<LogResult<Vec<Chan>>>()?;
        let stats = LogStats {
            path: path.clone(),
            steps: 0,
            dynamics: 0,
            pose_messages: 0,
            cloud_messages: 0,
            contact_messages: 0,
            cloud_points: 0,
            cloud_points_dropped: 0,
            skipped_primitives: 0,
            messages: 0,
            chunks: 0,
            bytes: 0,
        };
        let mut writer = LogWriter {
            backend: Backend::start(sink, &opts)?,
            path,
            ch,
            extra,
            cloud: TactileCloud::new(opts.cloud_voxel_m, opts.cloud_max_points),
            next_cloud_t: f64::NEG_INFINITY,
            arrows_shown: false,
            footer_written: false,
            opts,
            stats,
            contacts: Vec::new(),
        };
        writer.write_start(header, scene)?;
        Ok(writer)
    }

    /// Encodes `value` as JSON and queues it on `chan` at `t_ns`.
    fn put<T: Serialize + ?Sized>(
        &mut self,
        channel: &'static str,
        chan: Chan,
        t_ns: u64,
        value: &T,
    ) -> LogResult<Chan> {
        let mut data = self.backend.buffer();
        data.clear();
        serde_json::to_writer(&mut data, value)
            .map_err(|source| LogError::Encode { channel, source })?;
        self.put_bytes(chan, t_ns, data)
    }

    /// Encodes a message with `encode` (which clears the buffer first) and queues it on
    /// `chan` at `t_ns`.
    fn put_with(
        &mut self,
        chan: Chan,
        t_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> LogResult<Chan> {
        let mut data = self.backend.buffer();
        encode(&mut data);
        self.put_bytes(chan, t_ns, data)
    }

    /// Queues an encoded message on `chan` at `t_ns`.
    fn put_bytes(&mut self, chan: Chan, t_ns: u64, data: Vec<u8>) -> LogResult<Chan> {
        let mut chan = chan;
        let header = chan.header(t_ns);
        self.backend
            .send(&self.path, Command::Message(Item::Bytes(header, data)))?;
        Ok(chan)
    }

    fn write_start(&mut self, header: &RunHeader, scene: &[SceneBody]) -> LogResult<()> {
        let record = HeaderRecord {
            header,
            log_format: topic::LOG_FORMAT,
        };
        self.ch.header = self.put(topic::HEADER, self.ch.header, 0, &record)?;
        let (update, skipped) = foxglove::scene_update(foxglove::stamp(0), scene);
        self.stats.skipped_primitives = skipped;
        self.ch.scene = self.put_with(self.ch.scene, 0, |b| foxglove::encode(&update, b))?;
        // The metadata record closes the first chunk, which is then flushed to the OS, so the
        // header survives even if the run dies before the first data chunk is full.
        let metadata = Metadata {
            name: topic::RUN_METADATA.to_string(),
            metadata: header_strings(&record)?,
        };
        self.backend.send(&self.path, Command::Metadata(metadata))
    }

    /// Writes one control step, and, every [`WriterOptions::cloud_period_s`] of simulated
    /// time, the tactile cloud (when it has new points) and the current contact arrows.
    pub fn write_step(&mut self, frame: &StepFrame) -> LogResult<()> {
        self.check_open("a step")?;
        let t_ns = nanos(frame.t);
        self.ch.step = self.put_with(self.ch.step, t_ns, |b| proto::encode_step(frame, b))?;
        self.ch.stats = self.put(topic::STATS, self.ch.stats, t_ns, &StepRow::of(frame))?;
        self.after_step(frame, t_ns)
    }

    /// [`Self::write_step`] taking the frame by value: with the writer thread, the frame is
    /// encoded there, off the caller's loop.
    pub fn write_step_owned(&mut self, frame: StepFrame) -> LogResult<()> {
        self.write_step_boxed(Box::new(frame))
    }

    /// A step frame to fill ([`crate::scenario::step_frame_into`]) and pass to
    /// [`Self::write_step_boxed`]: one the writer thread has encoded, whose buffers are
    /// reused, so that a run's loop does not allocate a frame per step. Its contents are
    /// those of an old step.
    pub fn spare_step(&mut self) -> Box<StepFrame> {
        self.backend.frame()
    }

    /// [`Self::write_step_owned`] of a boxed frame (from [`Self::spare_step`]).
    pub fn write_step_boxed(&mut self, frame: Box<StepFrame>) -> LogResult<()> {
        self.check_open("a step")?;
        let t_ns = nanos(frame.t);
        if matches!(self.backend, Backend::Thread { .. }) {
            let (mut step, mut stats) = (self.ch.step, self.ch.stats);
            let header = step.header(t_ns);
            let stats_header = stats.header(t_ns);
            (self.ch.step, self.ch.stats) = (step, stats);
            // The cloud and arrows only need the contacts and the time; the step and its
            // stats row (encoded on the writer thread) go first, as on the inline path.
            let t = frame.t;
            let mut contacts = std::mem::take(&mut self.contacts);
            contacts.clone_from(&frame.contacts);
            self.backend.send(
                &self.path,
                Command::Message(Item::Step(header, stats_header, frame)),
            )?;
            let done = self.after_contacts(t, &contacts, t_ns);
            self.contacts = contacts;
            done
        } else {
            self.write_step(&frame)
        }
    }

    /// Bookkeeping after a step: statistics, tactile cloud and arrows.
    fn after_step(&mut self, frame: &StepFrame, t_ns: u64) -> LogResult<()> {
        self.after_contacts(frame.t, &frame.contacts, t_ns)
    }

    fn after_contacts(
        &mut self,
        t: f64,
        contacts: &[super::ContactRecord],
        t_ns: u64,
    ) -> LogResult<()> {
        self.stats.steps += 1;

        for c in contacts {
            self.cloud.insert(c.pos);
        }
        if t >= self.next_cloud_t || !t.is_finite() {
            self.next_cloud_t = t + self.opts.cloud_period_s;
            let stamp = foxglove::stamp(t_ns);
            if self.cloud.take_changed() {
                let msg = foxglove::point_cloud(stamp, topic::WORLD_FRAME, self.cloud.points());
                self.ch.cloud =
                    self.put_with(self.ch.cloud, t_ns, |b| foxglove::encode(&msg, b))?;
                self.stats.cloud_messages += 1;
            }
            // An empty update is written once after the last contact, to clear the arrows.
            if !contacts.is_empty() || self.arrows_shown {
                let msg = foxglove::contact_arrows(
                    stamp,
                    topic::WORLD_FRAME,
                    contacts,
                    &self.opts.arrows,
                );
                self.ch.contacts =
                    self.put_with(self.ch.contacts, t_ns, |b| foxglove::encode(&msg, b))?;
                self.stats.contact_messages += 1;
                self.arrows_shown = !contacts.is_empty();
            }
        }
        Ok(())
    }

    /// Writes one `foxglove.Log` message on [`topic::LOG`] at simulation time `t` (s): `name`
    /// says who speaks (`palpate.run`, `palpate.sim`, ...).
    pub fn write_log(
        &mut self,
        t: f64,
        level: foxglove::LogLevel,
        name: &str,
        message: impl Into<String>,
    ) -> LogResult<()> {
        self.check_open("a log message")?;
        let t_ns = nanos(t);
        let msg = foxglove::log_message(foxglove::stamp(t_ns), level, name, message.into());
        self.ch.log = self.put_with(self.ch.log, t_ns, |b| foxglove::encode(&msg, b))?;
        Ok(())
    }

    /// Writes `value` as JSON at time `t` (s) on the `index`th of
    /// [`WriterOptions::extra_channels`].
    pub fn write_extra<T: Serialize + ?Sized>(
        &mut self,
        index: usize,
        t: f64,
        value: &T,
    ) -> LogResult<()> {
        self.check_open("a message")?;
        let Some(&chan) = self.extra.get(index) else {
            return Err(LogError::Io {
                path: self.path.clone(),
                source: io::Error::other(format!("no extra channel {index}")),
            });
        };
        self.extra[index] = self.put(topic::EXTRA, chan, nanos(t), value)?;
        Ok(())
    }

    /// Writes one [`DynamicsFrame`] on [`topic::DYNAMICS`].
    pub fn write_dynamics(&mut self, frame: &DynamicsFrame) -> LogResult<()> {
        self.check_open("a dynamics frame")?;
        let t_ns = nanos(frame.t);
        self.ch.dynamics =
            self.put_with(self.ch.dynamics, t_ns, |b| proto::encode_dynamics(frame, b))?;
        self.stats.dynamics += 1;
        Ok(())
    }

    /// Writes one [`ReplayFrame`] on [`topic::REPLAY`] (replay logs only).
    pub fn write_replay(&mut self, frame: &ReplayFrame) -> LogResult<()> {
        self.check_open("a replay frame")?;
        let t_ns = nanos(frame.t);
        self.ch.replay = self.put_with(self.ch.replay, t_ns, |b| proto::encode_replay(frame, b))?;
        Ok(())
    }

    /// Writes the poses of the bodies at time `t` (s) as one `foxglove.FrameTransforms` from
    /// `world` on [`topic::TF`]. How often is the caller's choice (a visualisation rate).
    pub fn write_poses(&mut self, t: f64, poses: &[BodyPose]) -> LogResult<()> {
        self.check_open("body poses")?;
        let t_ns = nanos(t);
        let msg = foxglove::frame_transforms(foxglove::stamp(t_ns), topic::WORLD_FRAME, poses);
        self.ch.tf = self.put_with(self.ch.tf, t_ns, |b| foxglove::encode(&msg, b))?;
        self.stats.pose_messages += 1;
        Ok(())
    }

    /// Writes the [`RunFooter`] on [`topic::FOOTER`], timestamped at `footer.sim_time_s`: once,
    /// after the last step and before [`finish`](Self::finish). Writing anything (a step,
    /// dynamics, poses, another footer) after it is [`LogError::AfterFooter`]. A log without
    /// a footer reads as a killed run ([`super::LogReader::footer`] is `None`).
    pub fn write_footer(&mut self, footer: &RunFooter) -> LogResult<()> {
        self.check_open("the footer")?;
        let t_ns = nanos(footer.sim_time_s);
        self.ch.footer = self.put(topic::FOOTER, self.ch.footer, t_ns, footer)?;
        self.footer_written = true;
        Ok(())
    }

    /// Whether [`write_footer`](Self::write_footer) was called.
    pub fn footer_written(&self) -> bool {
        self.footer_written
    }

    fn check_open(&self, what: &'static str) -> LogResult<()> {
        if self.footer_written {
            return Err(LogError::AfterFooter {
                path: self.path.clone(),
                what,
            });
        }
        Ok(())
    }

    /// Closes the current chunk and flushes it to the operating system (the writer does this
    /// by itself every [`WriterOptions::chunk_size`] bytes). With a writer thread, this
    /// happens once the thread has written what is queued before it.
    pub fn flush(&mut self) -> LogResult<()> {
        self.backend.send(&self.path, Command::Flush)
    }

    /// Number of steps written so far.
    pub fn steps_written(&self) -> u64 {
        self.stats.steps
    }

    /// Writes the MCAP summary (and MCAP footer record) and closes the file; returns what was
    /// written. Call [`write_footer`](Self::write_footer) first to mark the run as complete.
    pub fn finish(self) -> LogResult<LogStats> {
        self.finish_into_inner().map(|(stats, _)| stats)
    }

    /// Like [`Self::finish`], also returning the underlying writer.
    pub fn finish_into_inner(mut self) -> LogResult<(LogStats, W)> {
        let finished = self.backend.stop(&self.path)?;
        let mut stats = self.stats.clone();
        stats.messages = finished.messages;
        stats.chunks = finished.chunks;
        stats.bytes = finished.bytes;
        stats.cloud_points = self.cloud.len();
        stats.cloud_points_dropped = self.cloud.dropped();
        Ok((stats, finished.w))
    }
}

impl<W: Write + Seek + Send + 'static> Drop for LogWriter<W> {
    /// Finishes the file if [`LogWriter::finish`] was not called (errors are lost).
    fn drop(&mut self) {
        if !matches!(self.backend, Backend::Failed) {
            let _ = self.backend.stop(&self.path);
        }
    }
}

/// The header record as written: the [`RunHeader`]'s fields and the log format version.
#[derive(Serialize)]
struct HeaderRecord<'a> {
    #[serde(flatten)]
    header: &'a RunHeader,
    log_format: u32,
}

/// The header's fields as strings, for the `palpate.run` Metadata record: strings as they are,
/// numbers and arrays as JSON.
fn header_strings(header: &HeaderRecord) -> LogResult<BTreeMap<String, String>> {
    let value = serde_json::to_value(header).map_err(|source| LogError::Encode {
        channel: topic::HEADER,
        source,
    })?;
    let serde_json::Value::Object(fields) = value else {
        unreachable!("the header record serializes as an object")
    };
    Ok(fields
        .into_iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => (k, s),
            v => (k, v.to_string()),
        })
        .collect())
}

/// Registers a JSON channel (`label` names it in encoding errors).
fn add_channel<W: Write + Seek>(
    sink: &mut Sink<W>,
    label: &'static str,
    channel: &str,
    schema_name: &str,
    schema: &serde_json::Value,
) -> LogResult<Chan> {
    let data = serde_json::to_vec_pretty(schema).map_err(|source| LogError::Encode {
        channel: label,
        source,
    })?;
    let schema_id = sink
        .mcap
        .add_schema(schema_name, topic::JSON_SCHEMA, &data)
        .map_err(|e| mcap_error(&sink.path, e))?;
    let id = sink
        .mcap
        .add_channel(schema_id, channel, topic::JSON, &BTreeMap::new())
        .map_err(|e| mcap_error(&sink.path, e))?;
    if let Some(live) = &mut sink.live {
        live.add_channel(
            id,
            channel,
            topic::JSON,
            schema_name,
            topic::JSON_SCHEMA,
            &data,
        )
        .map_err(LogError::Tee)?;
    }
    Ok(Chan { id, seq: 0 })
}

fn register_channels<W: Write + Seek>(sink: &mut Sink<W>) -> LogResult<Channels> {
    let mut add = |channel: &'static str, schema: ChannelSchema| -> LogResult<Chan> {
        let (schema_name, encoding, data) = match schema {
            ChannelSchema::Json(name, schema) => {
                let data = serde_json::to_vec_pretty(&schema)
                    .map_err(|source| LogError::Encode { channel, source })?;
                (name.to_string(), topic::JSON, data)
            }
            ChannelSchema::Protobuf(name, data) => (name.to_string(), topic::PROTOBUF, data),
        };
        let schema_encoding = if encoding == topic::JSON {
            topic::JSON_SCHEMA
        } else {
            topic::PROTOBUF
        };
        let schema_id = sink
            .mcap
            .add_schema(&schema_name, schema_encoding, &data)
            .map_err(|e| mcap_error(&sink.path, e))?;
        let id = sink
            .mcap
            .add_channel(schema_id, channel, encoding, &BTreeMap::new())
            .map_err(|e| mcap_error(&sink.path, e))?;
        if let Some(live) = &mut sink.live {
            live.add_channel(id, channel, encoding, &schema_name, schema_encoding, &data)
                .map_err(LogError::Tee)?;
        }
        Ok(Chan { id, seq: 0 })
    };
    let palpate = proto::descriptor_set();
    let own = |name: &'static str| ChannelSchema::Protobuf(name.to_string(), palpate.clone());
    fn sdk<T: ::foxglove::Encode>() -> ChannelSchema {
        let (name, data) = foxglove::schema_of::<T>();
        ChannelSchema::Protobuf(name, data)
    }
    use ::foxglove::messages as fox;
    Ok(Channels {
        header: add(
            topic::HEADER,
            ChannelSchema::Json(topic::HEADER_SCHEMA, schema::run_header()),
        )?,
        step: add(topic::STEP, own(topic::STEP_SCHEMA))?,
        stats: add(
            topic::STATS,
            ChannelSchema::Json(topic::STATS_SCHEMA, schema::step_stats()),
        )?,
        log: add(topic::LOG, sdk::<fox::Log>())?,
        dynamics: add(topic::DYNAMICS, own(topic::DYNAMICS_SCHEMA))?,
        tf: add(topic::TF, sdk::<fox::FrameTransforms>())?,
        scene: add(topic::SCENE, sdk::<fox::SceneUpdate>())?,
        cloud: add(topic::TACTILE_CLOUD, sdk::<fox::PointCloud>())?,
        contacts: add(topic::TACTILE_CONTACTS, sdk::<fox::SceneUpdate>())?,
        replay: add(topic::REPLAY, own(topic::REPLAY_SCHEMA))?,
        footer: add(
            topic::FOOTER,
            ChannelSchema::Json(topic::FOOTER_SCHEMA, schema::run_footer()),
        )?,
    })
}

/// A channel's schema: a JSON Schema, or a protobuf message of a `FileDescriptorSet`.
enum ChannelSchema {
    /// Schema name and JSON Schema.
    Json(&'static str, serde_json::Value),
    /// Message name and the encoded `FileDescriptorSet` holding it.
    Protobuf(String, Vec<u8>),
}
