//! `palpate bag export`: one topic of a bag as a table, Parquet ([`super::bag_parquet`]) or
//! CSV ([`super::bag_csv`]), one row per message: its `time_ns`, then one column per leaf
//! field (array elements in their own columns, see [`palpate::bag::flatten`]).
//!
//! Two passes over the topic keep the memory flat in the bag's size. The first finds the
//! columns: it walks each message for its *shape* alone (its array lengths,
//! [`palpate::bag::walk`]) and decodes and flattens, with names, only a message of a shape
//! not seen before; the columns are the union of those ([`TopicSchema`]). The second walks
//! each message's bytes once more and hands every leaf straight to its column
//! ([`Rows`]), placed by the column list of its shape, again built once per shape (the
//! messages of a connection that has one shape alone are not walked for it again); no
//! [`palpate::bag::Value`] is built per message.
//!
//! The second pass runs on every core, in batches of messages: a thread reads the bag (from
//! the start of the first pass, a few megabytes ahead; a bag of at most [`KEEP_BYTES`] is
//! not read again, the first pass keeps its messages), this one finds each message's shape, workers turn batches into rows and encode them (CSV text,
//! Parquet row groups encoded by polars), and a writer writes them to the file in the bag's
//! order (compressing Parquet pages), whatever the number of workers, so the file is the
//! same on any machine. A bounded number of batches are in flight.
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::{mpsc, Arc};

use palpate::bag::{self, Bag, Decoder, Leaf, Message, Shape, TopicSchema, Visit};

use super::bag_csv::CsvTable;
use super::bag_parquet::ParquetTable;
use super::bag_table::{Rows, Table};
use super::CliError;

/// Where each leaf of a message of one shape goes.
struct Route {
    /// The column of each leaf, in the walk's order (`None`: not a column of the schema).
    at: Vec<Option<usize>>,
    /// Whether the columns increase along the leaves.
    ordered: bool,
}

/// Routes a walked message's leaves to the table's columns.
struct Place<'a, R> {
    at: &'a [Option<usize>],
    next: usize,
    rows: &'a mut R,
}

impl<R: Rows> Visit for Place<'_, R> {
    fn leaf(&mut self, leaf: Leaf<'_>) {
        if let Some(&Some(c)) = self.at.get(self.next) {
            self.rows.cell(c, leaf);
        }
        self.next += 1;
    }
}

/// The shapes met so far, per connection, with what each maps to: the last one met first,
/// since a topic's messages mostly share their shape.
struct Shapes<V> {
    last: Option<(usize, Vec<usize>, usize)>,
    seen: HashMap<(usize, Vec<usize>), usize>,
    values: Vec<V>,
}

impl<V> Shapes<V> {
    fn new() -> Self {
        Shapes {
            last: None,
            seen: HashMap::new(),
            values: Vec::new(),
        }
    }

    /// The value of a connection's shape, made by `make` the first time it is met.
    fn get(
        &mut self,
        connection: usize,
        shape: &[usize],
        make: impl FnOnce() -> Result<V, CliError>,
    ) -> Result<&V, CliError> {
        let i = match &self.last {
            Some((c, s, i)) if *c == connection && s == shape => *i,
            _ => {
                let key = (connection, shape.to_vec());
                let i = match self.seen.get(&key) {
                    Some(&i) => i,
                    None => {
                        self.values.push(make()?);
                        let i = self.values.len() - 1;
                        self.seen.insert(key.clone(), i);
                        i
                    }
                };
                self.last = Some((key.0, key.1, i));
                i
            }
        };
        Ok(&self.values[i])
    }
}

/// Most workers of the second pass.
const MAX_WORKERS: usize = 4;

/// Most messages per batch of CSV lines (a Parquet batch is one row group).
const CSV_BATCH: usize = 1024;

fn bag_err(e: &bag::BagError) -> CliError {
    CliError::from_err(e)
}

/// Calls `f` with every message and its shape, in order. `known`: per connection, the one
/// shape all its messages have, if the first pass found one (then no need to walk them for
/// it).
fn for_messages(
    b: &Bag,
    messages: impl Iterator<Item = Result<Message, CliError>>,
    known: &[Option<Vec<usize>>],
    mut f: impl FnMut(Message, &[usize]) -> Result<(), CliError>,
) -> Result<(), CliError> {
    let mut shape = Vec::new();
    for m in messages {
        let m = m?;
        if let Some(Some(known)) = known.get(m.connection) {
            f(m, known)?;
            continue;
        }
        shape.clear();
        b.walk(&m, &mut Shape(&mut shape))
            .map_err(|e| bag_err(&e))?;
        f(m, &shape)?;
    }
    Ok(())
}

/// The messages of `topic`, read by `b`.
fn messages<'b>(
    b: &'b Bag,
    topic: &str,
) -> Result<impl Iterator<Item = Result<Message, CliError>> + 'b, CliError> {
    let messages = b.messages(Some(&[topic])).map_err(|e| bag_err(&e))?;
    Ok(messages.map(|m| m.map_err(|e| bag_err(&e))))
}

/// Messages read ahead for the second pass.
type Chunk = Result<Vec<Message>, CliError>;

/// Bytes of messages in one chunk read ahead (and chunks waiting, below).
const CHUNK_BYTES: usize = 1 << 20;
const CHUNKS_AHEAD: usize = 8;

/// Reads the messages of `topic` for the second pass while the first runs, from a bag
/// opened again at `path`, into `tx` a chunk at a time, until the receiver goes away (at
/// most [`CHUNKS_AHEAD`] chunks wait in it). An error ends the chunks.
fn read_ahead(path: &Path, topic: &str, tx: &mpsc::SyncSender<Chunk>) {
    let b = match bag::open(path) {
        Ok(b) => b,
        Err(e) => {
            let _ = tx.send(Err(bag_err(&e)));
            return;
        }
    };
    let all = match messages(&b, topic) {
        Ok(all) => all,
        Err(e) => {
            let _ = tx.send(Err(e));
            return;
        }
    };
    let (mut chunk, mut bytes) = (Vec::new(), 0);
    for m in all {
        match m {
            Ok(m) => {
                bytes += m.data.len();
                chunk.push(m);
                if bytes >= CHUNK_BYTES || chunk.len() >= JOB {
                    if tx.send(Ok(std::mem::take(&mut chunk))).is_err() {
                        return;
                    }
                    bytes = 0;
                }
            }
            Err(e) => {
                let _ = tx.send(Ok(chunk));
                let _ = tx.send(Err(e));
                return;
            }
        }
    }
    let _ = tx.send(Ok(chunk));
}

/// Bags of at most this many bytes (the file, or a ROS 2 bag's folder entry): the first
/// pass keeps the topic's messages, up to this many bytes of their data, for the second,
/// which then reads nothing again (a bz2 bag's chunks, slow to decompress, are decompressed
/// once). Past it the kept messages are dropped and the second pass reads the bag again.
/// Larger bags are read twice from the start, the second read running ahead beside the
/// first pass, so the memory stays flat in the bag's size.
/// The environment variable `PALPATE_EXPORT_KEEP_BYTES` overrides the budget of kept data
/// (not the file size that decides whether to keep): 0 reads every bag twice side by side.
const KEEP_BYTES: u64 = 64 << 20;

/// The budget of kept message data: [`KEEP_BYTES`], or the value of
/// `PALPATE_EXPORT_KEEP_BYTES` when it is a number.
fn keep_bytes() -> u64 {
    std::env::var("PALPATE_EXPORT_KEEP_BYTES")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(KEEP_BYTES)
}

/// The messages of a channel of chunks, in order, an error last.
fn from_chunks(
    read: &mpsc::Receiver<Chunk>,
) -> impl Iterator<Item = Result<Message, CliError>> + '_ {
    read.iter().flat_map(|chunk| {
        let (messages, error) = match chunk {
            Ok(messages) => (messages, None),
            Err(e) => (Vec::new(), Some(e)),
        };
        messages.into_iter().map(Ok).chain(error.map(Err))
    })
}

/// What the first pass finds.
struct Scan {
    /// The columns.
    schema: TopicSchema,
    /// The number of messages.
    count: u64,
    /// Per connection, the one shape of all its messages, if they have one.
    shapes: Vec<Option<Vec<usize>>>,
    /// Every message, when asked for and their data is within the budget.
    kept: Option<Vec<Message>>,
}

/// First pass: the topic's columns, its number of messages and the shapes of each
/// connection's messages. Only a message of a shape not met before is decoded and
/// flattened, for its names.
/// `keep`: keep the messages, up to this many bytes of their data.
fn scan(b: &Bag, topic: &str, keep: Option<u64>) -> Result<Scan, CliError> {
    let mut kept = keep.map(|_| Vec::new());
    let keep = keep.unwrap_or(0);
    let mut kept_bytes = 0u64;
    let mut schema = TopicSchema::new();
    let mut shapes = Shapes::new();
    let mut count = 0;
    // Per connection: its first shape, and whether it has others.
    let connections = b.connections().len();
    let mut first: Vec<Option<Vec<usize>>> = vec![None; connections];
    let mut several = vec![false; connections];
    for_messages(b, messages(b, topic)?, &[], |m, shape| {
        shapes.get(m.connection, shape, || {
            let v = b.decode(&m).map_err(|e| bag_err(&e))?;
            schema.observe(&bag::flatten(&v));
            match first.get_mut(m.connection) {
                Some(f @ None) => *f = Some(shape.to_vec()),
                Some(Some(_)) => several[m.connection] = true,
                None => {}
            }
            Ok(())
        })?;
        count += 1;
        if let Some(k) = &mut kept {
            kept_bytes += m.data.len() as u64;
            if kept_bytes > keep {
                kept = None;
            } else {
                k.push(m);
            }
        }
        Ok(())
    })?;
    for (f, several) in first.iter_mut().zip(several) {
        if several {
            *f = None;
        }
    }
    Ok(Scan {
        schema,
        count,
        shapes: first,
        kept,
    })
}

/// Messages for a worker, each with the route of its shape: a part of one batch of rows.
struct Job {
    messages: Vec<(Message, Arc<Route>)>,
    /// Whether it ends the batch.
    last: bool,
}

/// Most messages a worker is handed at once (a batch can be larger: a Parquet row group).
const JOB: usize = 512;

/// A worker's part of the second pass: messages into rows.
fn add_rows<R: Rows>(
    rows: &mut R,
    decoders: &[Option<Decoder>],
    messages: &[(Message, Arc<Route>)],
) -> Result<(), CliError> {
    for (m, route) in messages {
        // The reading thread walked this message for its shape, with its decoder.
        let Some(d) = decoders.get(m.connection).and_then(Option::as_ref) else {
            return Err(CliError(format!("internal: no decoder for {}", m.topic)));
        };
        rows.begin_row(m.time_ns, route.ordered);
        let mut place = Place {
            at: &route.at,
            next: 0,
            rows: &mut *rows,
        };
        d.walk(&m.data, &mut place).map_err(|source| {
            bag_err(&bag::BagError::Decode {
                topic: m.topic.to_string(),
                msgtype: m.msgtype.to_string(),
                time_ns: m.time_ns,
                source,
            })
        })?;
        rows.end_row();
    }
    Ok(())
}

/// Second pass: every message of `topic` into `table`, its leaves placed in `schema`'s
/// columns, by `workers` workers.
fn fill<T: Table>(
    b: &Bag,
    messages: impl Iterator<Item = Result<Message, CliError>>,
    scan: &Scan,
    table: &T,
    workers: usize,
) -> Result<(), CliError> {
    let schema = &scan.schema;
    let decoders: Vec<Option<Decoder>> = (0..b.connections().len())
        .map(|c| b.decoder(c).ok().cloned())
        .collect();
    let size = table.batch().max(1);
    let job_size = size.min(JOB);
    let workers = workers.max(1);
    std::thread::scope(|s| {
        let (mut jobs, mut results) = (Vec::new(), Vec::new());
        for _ in 0..workers {
            let (job_tx, job_rx) = mpsc::sync_channel::<Job>(1);
            // A worker hands over its batch when the writer takes it.
            let (result_tx, result_rx) = mpsc::sync_channel(0);
            let decoders = &decoders;
            s.spawn(move || {
                let mut rows: Option<T::Rows> = None;
                for job in job_rx {
                    let r = rows.get_or_insert_with(|| T::Rows::new(schema, size));
                    if let Err(e) = add_rows(r, decoders, &job.messages) {
                        let _ = result_tx.send(Err(e));
                        break;
                    }
                    if job.last {
                        let done = rows.take().unwrap_or_else(|| T::Rows::new(schema, 0));
                        if result_tx.send(table.encode(done)).is_err() {
                            break;
                        }
                    }
                }
            });
            jobs.push(job_tx);
            results.push(result_rx);
        }
        // Batch k goes to worker k % workers, so taking the results round the workers
        // gives them in the bag's order; the first worker without one has no more.
        let writer = s.spawn(move || {
            for k in 0.. {
                match results[k % workers].recv() {
                    Ok(part) => table.write(part?)?,
                    Err(_) => break,
                }
            }
            table.finish()
        });
        let mut routes = Shapes::new();
        let mut job = Vec::with_capacity(job_size);
        // Messages in the current batch, and the batches begun before it.
        let (mut in_batch, mut batches) = (0usize, 0usize);
        let mut stopped = false;
        let read = for_messages(b, messages, &scan.shapes, |m, shape| {
            let route = routes.get(m.connection, shape, || {
                let v = b.decode(&m).map_err(|e| bag_err(&e))?;
                let at: Vec<Option<usize>> = bag::flatten(&v)
                    .iter()
                    .map(|(name, _)| schema.position(name))
                    .collect();
                let placed: Vec<usize> = at.iter().flatten().copied().collect();
                let ordered = placed.windows(2).all(|w| w[0] < w[1]);
                Ok(Arc::new(Route { at, ordered }))
            })?;
            let route = route.clone();
            job.push((m, route));
            in_batch += 1;
            let last = in_batch == size;
            if last || job.len() == job_size {
                let messages = std::mem::replace(&mut job, Vec::with_capacity(job_size));
                if jobs[batches % workers]
                    .send(Job { messages, last })
                    .is_err()
                {
                    // The writer stopped: its error says why.
                    stopped = true;
                    return Err(CliError("the writer stopped".into()));
                }
                if last {
                    batches += 1;
                    in_batch = 0;
                }
            }
            Ok(())
        });
        if read.is_ok() && in_batch > 0 {
            // A failed send leaves the writer's error to report.
            let job = Job {
                messages: job,
                last: true,
            };
            let _ = jobs[batches % workers].send(job);
        }
        drop(jobs);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err(CliError("internal: the writer panicked".into())));
        match read {
            Err(e) if !stopped => Err(e),
            _ => written,
        }
    })
}

/// Runs `palpate bag export`.
pub(super) fn export(
    path: &Path,
    topic: &str,
    format: &str,
    out: &Path,
    row_group: usize,
) -> Result<(), CliError> {
    if row_group == 0 {
        return Err(CliError("--row-group must be at least 1".into()));
    }
    let parquet = match format {
        "parquet" => true,
        "csv" => false,
        other => {
            return Err(CliError(format!(
                "unknown format `{other}`: expected parquet or csv"
            )))
        }
    };
    let b = bag::open(path).map_err(|e| bag_err(&e))?;
    let keep = keep_bytes();
    let small = keep > 0 && std::fs::metadata(path).is_ok_and(|m| m.len() <= KEEP_BYTES);
    let scan = std::thread::scope(|s| {
        let (tx, rx) = mpsc::sync_channel(CHUNKS_AHEAD);
        let mut tx = Some(tx);
        if !small {
            // The second pass's reading starts with the first pass, on a core it leaves idle.
            let tx = tx.take().expect("not taken yet");
            s.spawn(move || read_ahead(path, topic, &tx));
        }
        let mut scan = scan(&b, topic, small.then_some(keep))?;
        let kept = scan.kept.take();
        if kept.is_none() {
            if let Some(tx) = tx.take() {
                // A small bag whose messages were too many to keep: read it again.
                s.spawn(move || read_ahead(path, topic, &tx));
            }
        }
        drop(tx);
        let file = std::fs::File::create(out)
            .map_err(|e| CliError(format!("cannot create {}: {e}", out.display())))?;
        // Batches of CSV lines are larger: they go to the file without a copy.
        let mut w = std::io::BufWriter::with_capacity(64 << 10, file);
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_WORKERS));
        let messages: Box<dyn Iterator<Item = Result<Message, CliError>>> = match kept {
            Some(kept) => Box::new(kept.into_iter().map(Ok)),
            None => Box::new(from_chunks(&rx)),
        };
        if parquet {
            let table = ParquetTable::new(&mut w, &scan.schema, topic, out, row_group)?;
            fill(&b, messages, &scan, &table, workers)?;
        } else {
            let table = CsvTable::new(&mut w, &scan.schema, out, row_group.min(CSV_BATCH))?;
            fill(&b, messages, &scan, &table, workers)?;
        }
        w.flush()
            .map_err(|e| CliError(format!("writing {}: {e}", out.display())))?;
        Ok::<_, CliError>(scan)
    })?;
    eprintln!(
        "{}: {} messages of {topic}, {} columns",
        out.display(),
        scan.count,
        scan.schema.columns().len() + 1
    );
    Ok(())
}
