//! The bodies of the fuzz targets of palpate's log and bag readers: plain functions of the
//! input bytes, so that libFuzzer (`fuzz_targets/*.rs`, through this crate) and the replay
//! under `cargo test` (`tests/fuzz.rs`, through palpate itself) run the same code. Both
//! include this file by path; the modules it reads through `super::` (`bag`, `log`,
//! `mcap_scan`) are the fuzz crate's path-included copies in the one and palpate's in the
//! other. Errors are fine; panics, disagreements and huge allocations are what the targets
//! look for.
use std::sync::OnceLock;

use super::bag::{self, Decoder, Dialect, Encoding, Leaf, Visit};

/// `log_records`: run-log parsing, the bounded MCAP scanner (chunks, CRCs, damaged chunks
/// skipped, message indexes) and the decoding of palpate's records, protobuf and JSON.
pub fn log_records(data: &[u8]) {
    read_log_bytes(data);
}

/// `mcap_records`: ROS 2 MCAP parsing (summary, chunks with none, zstd or lz4, schema,
/// channel and message records) and CDR decoding of the messages with the definitions
/// found.
pub fn mcap_records(data: &[u8]) {
    read_bag_bytes(data, "mcap");
}

/// `ros1_records`: ROS 1 bag parsing (bag header, index, chunks with none, bz2 or lz4,
/// connection and message records) and ROS 1 decoding of the messages.
pub fn ros1_records(data: &[u8]) {
    read_bag_bytes(data, "bag");
}

/// `step_inputs`: a step message's replay view decoded into a reused record
/// (`StepView::decode_protobuf_into`) against the derived decoding: both must accept the
/// same messages and give the same record. The input holds its messages one after
/// another, each the `len` bytes after a two-byte length, so that the reused record carries
/// state from one message to the next.
pub fn step_inputs(data: &[u8]) {
    let mut reused = Default::default();
    let mut rest = data;
    while rest.len() >= 2 {
        let len = (usize::from(rest[0]) | usize::from(rest[1]) << 8).min(rest.len() - 2);
        compare_step_inputs(&rest[2..2 + len], &mut reused);
        rest = &rest[2 + len..];
    }
}

/// `cdr_decode`: message decoding, CDR and ROS 1, of the bytes after the first with a few
/// fixed definitions (the first byte picks one), and of fuzzed definition text; the walk
/// of the same bytes must visit the decoded value's leaves, or fail with the decoder's
/// error.
pub fn cdr_decode(data: &[u8]) {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let ds = decoders();
    if usize::from(pick) < ds.len() {
        decode_and_walk(&ds[usize::from(pick)], rest);
    } else if let Ok(text) = std::str::from_utf8(rest) {
        // Fuzzed definitions: parse, compile, decode their own text as data.
        let dialect = if pick % 2 == 0 {
            Dialect::Ros1
        } else {
            Dialect::Ros2
        };
        let encoding = if pick % 4 < 2 {
            Encoding::Ros1
        } else {
            Encoding::Cdr
        };
        if let Ok(d) = Decoder::from_text("f/Fuzz", Some(text), dialect, encoding) {
            decode_and_walk(&d, rest);
        }
    }
}

const CUSTOM: &str = "\
Header header
uint8 a
float64 b
string<=8 s
int16[2] fixed
Item[] items
float64[] floats
bool[] flags
uint8[] blob
===
MSG: t/Item
string name
geometry_msgs/Point[] points
uint8 tail
===
MSG: t/Empty
";

fn decoders() -> &'static Vec<Decoder> {
    static D: OnceLock<Vec<Decoder>> = OnceLock::new();
    D.get_or_init(|| {
        let mut out = Vec::new();
        for (dialect, encoding) in [
            (Dialect::Ros2, Encoding::Cdr),
            (Dialect::Ros1, Encoding::Ros1),
        ] {
            for ty in [
                "sensor_msgs/JointState",
                "tf2_msgs/TFMessage",
                "visualization_msgs/MarkerArray",
            ] {
                out.push(Decoder::from_text(ty, None, dialect, encoding).expect("built in"));
            }
            out.push(
                Decoder::from_text("t/Custom", Some(CUSTOM), dialect, encoding).expect("custom"),
            );
        }
        out
    })
}

/// What a walk visits: leaves as their `Debug` text (bit-exact floats, NaNs aside) and the
/// shape.
#[derive(Default)]
struct Collect {
    leaves: Vec<String>,
    shape: Vec<usize>,
}

impl Visit for Collect {
    fn leaf(&mut self, leaf: Leaf<'_>) {
        self.leaves.push(format!("{leaf:?}"));
    }
    fn array(&mut self, len: usize) {
        self.shape.push(len);
    }
}

/// Decodes `data` and walks it: the same leaves and shape, or the same error.
fn decode_and_walk(d: &Decoder, data: &[u8]) {
    let mut walked = Collect::default();
    let walk = d.walk(data, &mut walked);
    match d.decode(data) {
        Ok(v) => {
            let (mut leaves, mut shape) = (Vec::new(), Vec::new());
            super::bag::leaves(&v, &mut leaves, &mut shape);
            let leaves: Vec<String> = leaves.iter().map(|l| format!("{l:?}")).collect();
            assert_eq!(walk, Ok(()));
            assert_eq!(walked.leaves, leaves);
            assert_eq!(walked.shape, shape);
            let _ = super::bag::flatten(&v);
        }
        Err(e) => assert_eq!(walk, Err(e)),
    }
}

/// Reads `data` as a run log the way `LogReader` does: the bounded scanner with damaged
/// chunks skipped, a record limit of 32 MiB, every message of palpate's channels decoded
/// as its channel's encoding says (the header as JSON, steps as every view, dynamics and
/// replay frames). Errors are fine; panics and huge allocations are what the fuzzer looks
/// for.
pub fn read_log_bytes(data: &[u8]) {
    use super::log::frame::{RunFooter, StepContacts, StepFrame, StepInputs};
    use super::log::proto::{self, StepView};
    use super::log::topic;
    use super::mcap_scan::{self, Record, ScanOptions, Scanner};
    let opts = ScanOptions {
        max_record_bytes: 32 << 20,
        check_crc: true,
        skip_damaged_chunks: true,
    };
    let len = Some(data.len() as u64);
    // The read-ahead scan (a thread, buffers handed back and forth) must yield exactly the
    // inline scan's records, up to and including the error that ends it. Payloads are
    // compared by length and CRC: their `Debug` text took most of the target's time.
    fn described<R: std::io::Read>(s: Result<Scanner<R>, mcap_scan::ScanError>) -> Vec<String> {
        let Ok(mut s) = s else {
            return vec!["not mcap".into()];
        };
        let mut out = Vec::new();
        while let Some(r) = s.next_record() {
            out.push(match r {
                Ok(Record::Message {
                    channel,
                    sequence,
                    log_time,
                    data,
                }) => format!(
                    "message {channel} {sequence} {log_time} {} {:08x}",
                    data.len(),
                    crc32fast::hash(data)
                ),
                Ok(Record::Schema(s)) => format!(
                    "schema {} {:?} {:?} {} {:08x}",
                    s.id,
                    s.name,
                    s.encoding,
                    s.data.len(),
                    crc32fast::hash(&s.data)
                ),
                other => format!("{other:?}"),
            });
        }
        out
    }
    let inline = described(Scanner::new(data, len, opts.clone()));
    let ahead = described(Scanner::read_ahead(
        std::io::Cursor::new(data.to_vec()),
        len,
        opts.clone(),
    ));
    assert!(
        inline == ahead,
        "the read-ahead scan differs from the inline scan"
    );
    let Ok(mut scanner) = Scanner::new(data, len, opts) else {
        return;
    };
    let mut channels = std::collections::BTreeMap::new();
    // One record for every step, as a replay decodes them.
    let mut reused = StepInputs::default();
    while let Some(Ok(record)) = scanner.next_record() {
        match record {
            Record::Channel(c) => {
                channels.insert(c.id, (c.topic, c.message_encoding == topic::PROTOBUF));
            }
            Record::Message { channel, data, .. } => {
                let Some((t, protobuf)) = channels.get(&channel) else {
                    continue;
                };
                match (t.as_str(), protobuf) {
                    (topic::STEP, true) => {
                        let _ = StepFrame::decode_protobuf(data);
                        compare_step_inputs(data, &mut reused);
                        let _ = StepContacts::decode_protobuf(data);
                    }
                    (topic::STEP, false) => {
                        let _ = serde_json::from_slice::<StepFrame>(data);
                    }
                    (topic::DYNAMICS, true) => {
                        let _ = proto::decode_dynamics(data);
                    }
                    (topic::REPLAY, true) => {
                        let _ = proto::decode_replay(data);
                    }
                    (topic::HEADER, false) => {
                        let _ = serde_json::from_slice::<super::log::frame::RunHeader>(data);
                    }
                    (topic::FOOTER, false) => {
                        let _ = serde_json::from_slice::<RunFooter>(data);
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
}

/// Decodes `data` as a step's replay view both ways, fresh and into `reused`, which must
/// accept the same bytes and give the same record (compared as text: NaNs are equal there)
/// or the same length error.
pub fn compare_step_inputs(data: &[u8], reused: &mut super::log::frame::StepInputs) {
    use super::log::frame::StepInputs;
    use super::log::proto::{ProtoError, StepView};
    let fresh = StepInputs::decode_protobuf(data);
    let into = StepInputs::decode_protobuf_into(data, reused);
    match (&fresh, &into) {
        (Ok(a), Ok(())) => assert_eq!(format!("{a:?}"), format!("{reused:?}")),
        (Err(ProtoError::Length { .. }), Err(_)) | (Err(_), Err(ProtoError::Length { .. })) => {
            assert_eq!(format!("{fresh:?}"), format!("{into:?}"))
        }
        (Err(_), Err(_)) => {}
        _ => panic!("the decodings disagree: {fresh:?} against {into:?}"),
    }
}

/// Writes `data` to a scratch file of the calling thread (in /dev/shm when it exists) and
/// reads it as a bag completely: info, every message, every decode. The file is removed
/// afterwards. Errors are fine; panics and huge allocations are what the fuzzer looks for.
pub fn read_bag_bytes(data: &[u8], ext: &str) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    thread_local! {
        // One scratch name per thread: the replay under `cargo test` runs targets in
        // parallel.
        static ID: usize = NEXT.fetch_add(1, Ordering::Relaxed);
    }
    let dir = DIR.get_or_init(|| {
        if std::path::Path::new("/dev/shm").is_dir() {
            std::path::PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        }
    });
    let id = ID.with(|i| *i);
    let path = dir.join(format!("palpate-fuzz-{}-{id}.{ext}", std::process::id()));
    if std::fs::write(&path, data).is_ok() {
        read_bag_file(&path);
    }
    let _ = std::fs::remove_file(&path);
}

fn read_bag_file(path: &std::path::Path) {
    let Ok(b) = bag::open(path) else { return };
    let _ = b.info();
    let Ok(messages) = b.messages(None) else {
        return;
    };
    for m in messages {
        match m {
            Ok(m) => {
                if let Ok(v) = b.decode(&m) {
                    let _ = bag::flatten(&v);
                }
            }
            Err(_) => break,
        }
    }
}
