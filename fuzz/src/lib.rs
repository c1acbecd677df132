//! The bag reader and the log reader's parsing layers (the bounded MCAP scanner, the
//! protobuf and JSON records), included by path for the fuzz targets, and their shared
//! helpers.
#[path = "../../src/bag/mod.rs"]
pub mod bag;
#[path = "../../src/mcap_scan.rs"]
pub mod mcap_scan;

/// The records of palpate's run logs and their decoders (`src/log`, without the writer and
/// the reader's glue, which need the rest of palpate).
pub mod log;

/// Reads `data` as a run log the way `LogReader` does: the bounded scanner with damaged
/// chunks skipped, a record limit of 32 MiB, every message of palpate's channels decoded
/// as its channel's encoding says (the header as JSON, steps as every view, dynamics and
/// replay frames). Errors are fine; panics and huge allocations are what the fuzzer looks
/// for.
pub fn read_log_bytes(data: &[u8]) {
    use log::frame::{RunFooter, StepContacts, StepFrame, StepInputs};
    use log::proto::{self, StepView};
    use log::topic;
    use mcap_scan::{Record, ScanOptions, Scanner};
    let opts = ScanOptions {
        max_record_bytes: 32 << 20,
        check_crc: true,
        skip_damaged_chunks: true,
    };
    let len = Some(data.len() as u64);
    // The read-ahead scan (a thread, buffers handed back and forth) must yield exactly the
    // inline scan's records, up to and including the error that ends it.
    fn described<R: std::io::Read>(s: Result<Scanner<R>, mcap_scan::ScanError>) -> Vec<String> {
        let Ok(mut s) = s else {
            return vec!["not mcap".into()];
        };
        let mut out = Vec::new();
        while let Some(r) = s.next_record() {
            out.push(format!("{r:?}"));
        }
        out
    }
    let inline = described(Scanner::new(data, len, opts.clone()));
    let ahead = described(Scanner::read_ahead(
        std::io::Cursor::new(data.to_vec()),
        len,
        opts.clone(),
    ));
    assert!(inline == ahead, "the read-ahead scan differs from the inline scan");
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
                        let _ = serde_json::from_slice::<log::frame::RunHeader>(data);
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
pub fn compare_step_inputs(data: &[u8], reused: &mut log::frame::StepInputs) {
    use log::frame::StepInputs;
    use log::proto::{ProtoError, StepView};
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

/// Writes `data` to a per-process scratch file (in /dev/shm when it exists) and reads it as
/// a bag completely: info, every message, every decode. Errors are fine; panics and huge
/// allocations are what the fuzzer looks for.
pub fn read_bag_bytes(data: &[u8], ext: &str) {
    use std::sync::OnceLock;
    static PATH: OnceLock<std::path::PathBuf> = OnceLock::new();
    let path = PATH.get_or_init(|| {
        let dir = if std::path::Path::new("/dev/shm").is_dir() {
            std::path::PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        dir.join(format!("palpate-fuzz-{}.{ext}", std::process::id()))
    });
    if std::fs::write(path, data).is_err() {
        return;
    }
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
