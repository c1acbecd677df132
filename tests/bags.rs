//! Reading ROS bags, checked against an independent writer and reader: Python `rosbags`.
//!
//! `tests/fixtures/write_bags.py` (run with the project's `.venv`, made by
//! `scripts/setup-python.sh`, which `make test` runs first) writes ROS 1 bags (uncompressed,
//! bz2, lz4), ROS 2 bags (SQLite, MCAP, and SQLite without definitions) and `expected.json`,
//! every message as rosbags reads it back. Each message decoded here must equal it, floats
//! bit for bit. Damaged copies of the bags (truncated, lengths overwritten, bytes flipped)
//! must give errors, never panics nor huge allocations.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use palpate::bag::msgdef::{Definitions, Dialect};
use palpate::bag::{self, types, Bag, BagError, Decoder, Encoding, Format, Message, TopicSchema};
use serde_json::Value as Json;

/// Records the largest single allocation of each thread, to check that corrupt lengths are
/// not allocated.
struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|m| m.set(m.get().max(layout.size())));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|m| m.set(m.get().max(new_size)));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Tracking = Tracking;

/// The largest allocation `f` makes on this thread.
fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    LARGEST.with(|m| m.set(0));
    let out = f();
    (out, LARGEST.with(|m| m.get()))
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Bags written by the fixture script, with rosbags' reading of them (once per run).
fn fixtures() -> &'static (PathBuf, Json) {
    static FIXTURES: OnceLock<(PathBuf, Json)> = OnceLock::new();
    FIXTURES.get_or_init(|| {
        let python = Path::new(ROOT).join(".venv/bin/python");
        assert!(
            python.exists(),
            "{} is missing: run scripts/setup-python.sh first (`make test` does), which \
             creates .venv with the pinned Python rosbags the bag tests compare against",
            python.display()
        );
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bag-fixtures");
        let status = Command::new(&python)
            .arg(Path::new(ROOT).join("tests/fixtures/write_bags.py"))
            .arg(&out)
            .status()
            .expect("run the fixture writer");
        assert!(
            status.success(),
            "tests/fixtures/write_bags.py failed: {status}"
        );
        let text = std::fs::read_to_string(out.join("expected.json")).expect("expected.json");
        (
            out,
            serde_json::from_str(&text).expect("expected.json parses"),
        )
    })
}

fn expected(bag: &str) -> &'static [Json] {
    fixtures().1["bags"][bag]["messages"]
        .as_array()
        .unwrap_or_else(|| panic!("no {bag} in expected.json"))
}

const BAGS: [&str; 7] = [
    "ros1_none.bag",
    "ros1_bz2.bag",
    "ros1_lz4.bag",
    "ros2_sqlite",
    "ros2_mcap",
    "ros2_mcap_zstd",
    "ros2_mcap_lz4",
];

fn read_all(bag: &Bag) -> Vec<Message> {
    bag.messages(None)
        .unwrap()
        .collect::<Result<Vec<_>, _>>()
        .unwrap_or_else(|e| panic!("{}: {e}", bag.path().display()))
}

fn normalized(msgtype: &str) -> String {
    bag::msgdef::normalize_type_name(msgtype).unwrap()
}

/// Compares messages with rosbags' reading, decoding each with `decode`.
fn check_messages(
    name: &str,
    messages: &[Message],
    decode: impl Fn(&Message) -> Result<Json, BagError>,
) {
    let want = expected(name);
    assert_eq!(messages.len(), want.len(), "{name}: message count");
    for (i, (m, w)) in messages.iter().zip(want).enumerate() {
        assert_eq!(*m.topic, w["topic"], "{name} #{i}: topic");
        assert_eq!(
            m.time_ns,
            w["time_ns"].as_u64().unwrap(),
            "{name} #{i}: time"
        );
        assert_eq!(normalized(&m.msgtype), w["msgtype"], "{name} #{i}: type");
        let got = decode(m).unwrap_or_else(|e| panic!("{name} #{i}: {e}"));
        assert_eq!(got, w["data"], "{name} #{i} ({}): decoded value", m.topic);
    }
}

#[test]
fn every_message_of_every_bag_matches_rosbags() {
    let (dir, _) = fixtures();
    for name in BAGS {
        let bag = bag::open(dir.join(name)).unwrap();
        let messages = read_all(&bag);
        check_messages(name, &messages, |m| bag.decode(m).map(|v| v.to_json()));
        // Serialize gives the same JSON as to_json.
        let m = &messages[messages.len() - 1];
        let v = bag.decode(m).unwrap();
        assert_eq!(serde_json::to_value(&v).unwrap(), v.to_json());
    }
}

#[test]
fn info_matches_the_messages() {
    let (dir, _) = fixtures();
    for name in BAGS {
        let bag = bag::open(dir.join(name)).unwrap();
        let info = bag.info();
        let want = expected(name);
        let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
        for w in want {
            *counts.entry(w["topic"].as_str().unwrap()).or_default() += 1;
        }
        let got: BTreeMap<&str, u64> = info
            .topics
            .iter()
            .map(|t| (t.name.as_str(), t.count))
            .collect();
        assert_eq!(got, counts, "{name}");
        let names: Vec<&str> = info.topics.iter().map(|t| t.name.as_str()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted, "{name}: topics sorted");
        let times: Vec<u64> = want
            .iter()
            .map(|w| w["time_ns"].as_u64().unwrap())
            .collect();
        assert_eq!(info.start_ns, times.iter().min().copied(), "{name}: start");
        assert_eq!(info.end_ns, times.iter().max().copied(), "{name}: end");
        assert_eq!(info.message_count, want.len() as u64);
        let format = if name.starts_with("ros1") {
            Format::Ros1
        } else if name.contains("mcap") {
            Format::Ros2Mcap
        } else {
            Format::Ros2Sqlite3
        };
        assert_eq!(info.format, format);
        let js = info
            .topics
            .iter()
            .find(|t| t.name == "/joint_states")
            .unwrap();
        let spelled = if format == Format::Ros1 {
            "sensor_msgs/JointState"
        } else {
            "sensor_msgs/msg/JointState"
        };
        assert_eq!(js.msgtype, spelled);
        // Serializes for `palpate bag info --json`.
        let json = serde_json::to_value(&info).unwrap();
        assert!(json["topics"].is_array() && json["format"].is_string());
    }
}

#[test]
fn single_storage_files_and_metadata_path_open_too() {
    let (dir, _) = fixtures();
    for (path, name) in [
        (dir.join("ros2_sqlite/ros2_sqlite.db3"), "ros2_sqlite"),
        (dir.join("ros2_mcap/ros2_mcap.mcap"), "ros2_mcap"),
        (dir.join("ros2_mcap/metadata.yaml"), "ros2_mcap"),
    ] {
        let bag = bag::open(&path).unwrap();
        assert_eq!(
            bag.info().message_count,
            expected(name).len() as u64,
            "{}",
            path.display()
        );
        check_messages(name, &read_all(&bag), |m| {
            bag.decode(m).map(|v| v.to_json())
        });
    }
}

/// Rewrites the messages of the rosbags MCAP bag with the `mcap` crate's writer, in small
/// chunks: a second, independent MCAP writer, and many chunks to cut through.
fn rewrite_mcap(path: &Path, compression: Option<mcap::Compression>) {
    let (dir, _) = fixtures();
    let bag = bag::open(dir.join("ros2_mcap")).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .chunk_size(Some(2048))
        .create(file)
        .unwrap();
    let mut channels = BTreeMap::new();
    for m in read_all(&bag) {
        let c = &bag.connections()[m.connection];
        let id = *channels.entry(m.connection).or_insert_with(|| {
            let def = c.definition.as_deref().unwrap_or("");
            let schema = w.add_schema(&c.msgtype, "ros2msg", def.as_bytes()).unwrap();
            w.add_channel(schema, &c.topic, "cdr", &BTreeMap::new())
                .unwrap()
        });
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: 0,
            log_time: m.time_ns,
            publish_time: m.time_ns,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn mcap_from_the_mcap_crate_in_many_chunks() {
    for (name, compression) in [("none", None), ("zstd", Some(mcap::Compression::Zstd))] {
        let path = scratch(&format!("rewritten-{name}.mcap"));
        rewrite_mcap(&path, compression);
        let bag = bag::open(&path).unwrap();
        assert_eq!(bag.format(), Format::Ros2Mcap);
        assert_eq!(bag.info().message_count, 66);
        check_messages("ros2_mcap", &read_all(&bag), |m| {
            bag.decode(m).map(|v| v.to_json())
        });
        // Cut through the chunks: the messages of the complete chunks, then an error.
        let full = std::fs::read(&path).unwrap();
        let cut_path = scratch(&format!("rewritten-{name}-cut.mcap"));
        let mut partial = 0;
        for cut in (0..full.len()).step_by(101) {
            std::fs::write(&cut_path, &full[..cut]).unwrap();
            let ((n, err), largest) = largest_allocation(|| read_damaged(&cut_path));
            assert!(
                largest < 64 << 20,
                "{name} cut at {cut}: allocated {largest}"
            );
            if n < 66 {
                let err =
                    err.unwrap_or_else(|| panic!("{name} cut at {cut}: {n} messages, no error"));
                if n > 0 {
                    partial += 1;
                    assert!(err.contains("truncated at byte"), "{err}");
                }
            }
        }
        assert!(partial > 5, "{name}: {partial}");
    }
}

#[test]
fn topic_filter_selects_and_unknown_topics_are_errors() {
    let (dir, _) = fixtures();
    for name in BAGS {
        let bag = bag::open(dir.join(name)).unwrap();
        let topics = ["/tf", "/custom"];
        let got: Vec<Message> = bag
            .messages(Some(&topics))
            .unwrap()
            .map(Result::unwrap)
            .collect();
        let want: Vec<&Json> = expected(name)
            .iter()
            .filter(|w| topics.contains(&w["topic"].as_str().unwrap()))
            .collect();
        assert_eq!(got.len(), want.len(), "{name}");
        for (m, w) in got.iter().zip(want) {
            assert_eq!(*m.topic, w["topic"]);
            assert_eq!(bag.decode(m).unwrap().to_json(), w["data"]);
        }
        let err = bag.messages(Some(&["/nope"])).err().expect("unknown topic");
        assert!(matches!(err, BagError::UnknownTopic { .. }), "{err}");
        assert!(err.to_string().contains("/nope"));
    }
}

#[test]
fn bag_without_definitions_uses_the_builtin_table() {
    let (dir, _) = fixtures();
    let bag = bag::open(dir.join("ros2_sqlite_nodefs")).unwrap();
    assert!(bag.connections().iter().all(|c| c.definition.is_none()));
    let messages = read_all(&bag);
    let want = expected("ros2_sqlite");
    assert_eq!(messages.len(), want.len());
    let mut checked = 0;
    for (m, w) in messages.iter().zip(want) {
        if &*m.topic == "/custom" {
            let err = bag.decode(m).unwrap_err();
            assert!(matches!(err, BagError::UnknownType { .. }), "{err}");
            assert!(
                err.to_string().contains("palpate_test_msgs/msg/Sample"),
                "{err}"
            );
        } else {
            assert_eq!(bag.decode(m).unwrap().to_json(), w["data"], "{}", m.topic);
            checked += 1;
        }
    }
    assert!(checked >= 50, "{checked}");
}

#[test]
fn ros1_messages_decode_with_the_builtin_table_too() {
    let (dir, _) = fixtures();
    let bag = bag::open(dir.join("ros1_lz4.bag")).unwrap();
    let messages: Vec<Message> = read_all(&bag)
        .into_iter()
        .filter(|m| &*m.topic != "/custom")
        .collect();
    let want: Vec<&Json> = expected("ros1_lz4.bag")
        .iter()
        .filter(|w| w["topic"] != "/custom")
        .collect();
    for (m, w) in messages.iter().zip(want) {
        let d = Decoder::from_text(&m.msgtype, None, Dialect::Ros1, Encoding::Ros1).unwrap();
        assert_eq!(
            d.decode(&m.data).unwrap().to_json(),
            w["data"],
            "{}",
            m.topic
        );
    }
}

#[test]
fn builtin_table_matches_the_definitions_rosbags_ships() {
    let (_, exp) = fixtures();
    let defs = exp["builtin_definitions"].as_object().unwrap();
    for (store, dialect, constants) in [
        ("ros1", Dialect::Ros1, true),
        ("ros2_humble", Dialect::Ros2, false),
        ("ros2_jazzy", Dialect::Ros2, true),
    ] {
        let mut seen = 0;
        for (ty, text) in defs[store].as_object().unwrap() {
            let parsed = Definitions::parse(ty, text.as_str().unwrap(), dialect).unwrap();
            for def in parsed.iter() {
                let Some(ours) = types::builtin(&def.name, dialect) else {
                    panic!("{store}: {} (used by {ty}) is not built in", def.name)
                };
                assert_eq!(ours.fields, def.fields, "{store}: fields of {}", def.name);
                if constants {
                    assert_eq!(
                        ours.constants, def.constants,
                        "{store}: constants of {}",
                        def.name
                    );
                }
                seen += 1;
            }
        }
        assert!(seen > 40, "{store}: {seen}");
    }
}

#[test]
fn decoded_messages_flatten_to_stable_columns() {
    let (dir, _) = fixtures();
    let bag = bag::open(dir.join("ros2_mcap")).unwrap();
    let mut schema = TopicSchema::new();
    for m in bag.messages(Some(&["/joint_states"])).unwrap() {
        let v = bag.decode(&m.unwrap()).unwrap();
        schema.observe(&bag::flatten(&v));
    }
    let names: Vec<&str> = schema.columns().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        &names[..4],
        [
            "header.stamp.sec",
            "header.stamp.nanosec",
            "header.frame_id",
            "name.0"
        ]
    );
    assert!(
        names.contains(&"position.3") && names.contains(&"effort.2"),
        "{names:?}"
    );
    let p = |n: &str| names.iter().position(|x| *x == n).unwrap();
    assert!(p("position.0") < p("position.3") && p("position.3") < p("velocity.0"));
}

#[test]
fn mismatched_definitions_and_cut_data_are_errors() {
    let (dir, _) = fixtures();
    for name in BAGS {
        let bag = bag::open(dir.join(name)).unwrap();
        let (dialect, encoding) = if name.starts_with("ros1") {
            (Dialect::Ros1, Encoding::Ros1)
        } else {
            (Dialect::Ros2, Encoding::Cdr)
        };
        let wrong =
            Decoder::from_text("geometry_msgs/WrenchStamped", None, dialect, encoding).unwrap();
        for mut m in read_all(&bag) {
            if &*m.topic == "/joint_states" {
                assert!(
                    wrong.decode(&m.data).is_err(),
                    "{name}: JointState read as WrenchStamped"
                );
            }
            // Every message cut at a few places gives an error naming the topic.
            let len = m.data.len();
            for cut in [0, 1, len / 2, len.saturating_sub(5)] {
                let mut cut_msg = m.clone();
                cut_msg.data.truncate(cut);
                if cut_msg.data.len() == len {
                    continue;
                }
                match bag.decode(&cut_msg) {
                    Err(BagError::Decode { topic, source, .. }) => {
                        assert_eq!(topic, *m.topic);
                        assert!(source.offset <= cut, "{source}");
                    }
                    // CDR allows up to 3 bytes of final padding.
                    Ok(_) if encoding == Encoding::Cdr && len - cut <= 3 => {}
                    other => panic!("{name} {} cut at {cut}: {other:?}", m.topic),
                }
            }
            // Trailing bytes.
            m.data.extend([0; 8]);
            assert!(bag.decode(&m).is_err(), "{name}: trailing bytes");
        }
    }
}

/// Reads a bag completely, as the CLI would; returns messages read and the first error.
fn read_damaged(path: &Path) -> (usize, Option<String>) {
    let bag = match bag::open(path) {
        Ok(b) => b,
        Err(e) => return (0, Some(e.to_string())),
    };
    let _ = bag.info();
    let stream = match bag.messages(None) {
        Ok(s) => s,
        Err(e) => return (0, Some(e.to_string())),
    };
    let mut n = 0;
    for m in stream {
        match m {
            Ok(m) => {
                let _ = bag.decode(&m);
                n += 1;
            }
            Err(e) => return (n, Some(e.to_string())),
        }
    }
    (n, None)
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bag-damaged");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn truncated_bags_give_their_messages_then_an_error_with_the_offset() {
    let (dir, _) = fixtures();
    for name in [
        "ros1_none.bag",
        "ros1_bz2.bag",
        "ros1_lz4.bag",
        "ros2_mcap/ros2_mcap.mcap",
    ] {
        let full = std::fs::read(dir.join(name)).unwrap();
        let total = expected(name.split('/').next().unwrap()).len();
        let path = scratch(&format!("cut-{}", name.replace('/', "-")));
        let mut partial = 0;
        for cut in (0..full.len()).step_by(53).chain([full.len() - 1]) {
            std::fs::write(&path, &full[..cut]).unwrap();
            let ((n, err), largest) = largest_allocation(|| read_damaged(&path));
            assert!(
                largest < 64 << 20,
                "{name} cut at {cut}: allocated {largest} bytes"
            );
            if n < total {
                let err = err.unwrap_or_else(|| {
                    panic!("{name} cut at {cut}: {n} of {total} messages, no error")
                });
                assert!(
                    err.contains("byte") || err.contains("not a") || err.contains("empty"),
                    "{name} cut at {cut}: {err}"
                );
                if n > 0 {
                    partial += 1;
                    assert!(
                        err.contains("truncated") || err.contains("corrupt"),
                        "{err}"
                    );
                }
            }
        }
        // rosbags writes MCAP chunks of 1 MiB: the small MCAP bag is one chunk, all or nothing.
        if name.starts_with("ros1") {
            assert!(
                partial > 5,
                "{name}: only {partial} cuts gave a partial read"
            );
        }
    }
    // A cut SQLite file is an error too (SQLite's own), not a panic.
    let full = std::fs::read(dir.join("ros2_sqlite/ros2_sqlite.db3")).unwrap();
    let path = scratch("cut.db3");
    for cut in (0..full.len()).step_by(1999) {
        std::fs::write(&path, &full[..cut]).unwrap();
        let _ = read_damaged(&path);
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// Offsets in a ROS 1 bag: (first chunk record, its data, first record inside it).
fn ros1_layout(b: &[u8]) -> (usize, usize) {
    let hlen = u32_at(b, 13) as usize;
    let dlen = u32_at(b, 13 + 4 + hlen) as usize;
    let chunk = 13 + 4 + hlen + 4 + dlen;
    let chlen = u32_at(b, chunk) as usize;
    (chunk, chunk + 4 + chlen + 4)
}

#[test]
fn corrupt_lengths_are_errors_without_huge_allocations() {
    let (dir, _) = fixtures();
    let full = std::fs::read(dir.join("ros1_none.bag")).unwrap();
    let (chunk, data) = ros1_layout(&full);
    let inner_hlen = u32_at(&full, data) as usize;
    let chunk_hlen = u32_at(&full, chunk) as usize;
    let huge = 0xffff_fff0u32.to_le_bytes();
    let cases: Vec<(&str, usize)> = vec![
        ("chunk header length", chunk),
        ("chunk data length", chunk + 4 + chunk_hlen),
        ("inner header length", data),
        ("inner data length", data + 4 + inner_hlen),
    ];
    for (what, at) in cases {
        let mut b = full.clone();
        b[at..at + 4].copy_from_slice(&huge);
        let path = scratch(&format!("len-{}.bag", what.replace(' ', "-")));
        std::fs::write(&path, &b).unwrap();
        let ((n, err), largest) = largest_allocation(|| read_damaged(&path));
        assert!(largest < 64 << 20, "{what}: allocated {largest} bytes");
        let err = err.unwrap_or_else(|| panic!("{what}: no error after {n} messages"));
        assert!(err.contains("byte"), "{what}: {err}");
    }
    // A compressed chunk declaring a huge uncompressed size.
    let full = std::fs::read(dir.join("ros1_bz2.bag")).unwrap();
    let (chunk, _) = ros1_layout(&full);
    let hlen = u32_at(&full, chunk) as usize;
    let header = &full[chunk + 4..chunk + 4 + hlen];
    let at = chunk + 4 + header.windows(5).position(|w| w == b"size=").unwrap() + 5;
    let mut b = full.clone();
    b[at..at + 4].copy_from_slice(&0x3fff_ffffu32.to_le_bytes());
    let path = scratch("size.bag");
    std::fs::write(&path, &b).unwrap();
    let ((_, err), largest) = largest_allocation(|| read_damaged(&path));
    assert!(
        largest < 128 << 20,
        "declared size: allocated {largest} bytes"
    );
    assert!(err.unwrap().contains("declares"));
    // A CDR sequence length beyond the data.
    let bag = bag::open(dir.join("ros2_mcap")).unwrap();
    let mut m = bag
        .messages(Some(&["/joint_states"]))
        .unwrap()
        .nth(1)
        .unwrap()
        .unwrap();
    // After the header: stamp (8), frame_id length + bytes, aligned; patch the names length.
    let flen = u32_at(&m.data, 12) as usize;
    let at = (16 + flen).div_ceil(4) * 4;
    m.data[at..at + 4].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
    let (r, largest) = largest_allocation(|| bag.decode(&m));
    assert!(largest < 1 << 20, "{largest}");
    let err = r.unwrap_err().to_string();
    assert!(
        err.contains("/joint_states") && err.contains("name"),
        "{err}"
    );
}

#[test]
fn flipped_bytes_never_panic() {
    let (dir, _) = fixtures();
    for name in [
        "ros1_none.bag",
        "ros1_lz4.bag",
        "ros1_bz2.bag",
        "ros2_mcap/ros2_mcap.mcap",
        "ros2_mcap_zstd/ros2_mcap_zstd.mcap",
        "ros2_mcap_lz4/ros2_mcap_lz4.mcap",
    ] {
        let full = std::fs::read(dir.join(name)).unwrap();
        let path = scratch(&format!("flip-{}", name.replace('/', "-")));
        for at in (0..full.len()).step_by(41) {
            let mut b = full.clone();
            b[at] ^= 0xa5;
            std::fs::write(&path, &b).unwrap();
            let (_, largest) = largest_allocation(|| read_damaged(&path));
            assert!(
                largest < 64 << 20,
                "{name} flip at {at}: allocated {largest} bytes"
            );
        }
    }
}

#[test]
fn unindexed_ros1_bag_is_scanned() {
    let (dir, _) = fixtures();
    let mut b = std::fs::read(dir.join("ros1_bz2.bag")).unwrap();
    let at = b.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    b[at..at + 8].copy_from_slice(&0u64.to_le_bytes());
    let path = scratch("unindexed.bag");
    std::fs::write(&path, &b).unwrap();
    let bag = bag::open(&path).unwrap();
    assert_eq!(
        bag.info().message_count,
        expected("ros1_bz2.bag").len() as u64
    );
    assert_eq!(bag.info().damage, None);
    check_messages("ros1_bz2.bag", &read_all(&bag), |m| {
        bag.decode(m).map(|v| v.to_json())
    });
    // Unindexed and cut: the scan keeps what it read and names the damage.
    let cut = b.len() / 3;
    std::fs::write(&path, &b[..cut]).unwrap();
    let bag = bag::open(&path).unwrap();
    let info = bag.info();
    assert!(info.message_count > 0 && info.message_count < expected("ros1_bz2.bag").len() as u64);
    assert!(
        info.damage.as_deref().unwrap().contains("truncated"),
        "{info:?}"
    );
}

#[test]
fn not_bags_are_named() {
    let path = scratch("empty.bag");
    std::fs::write(&path, b"").unwrap();
    let e = bag::open(&path).unwrap_err();
    assert!(
        matches!(e, BagError::NotABag { .. }) && e.to_string().contains("empty"),
        "{e}"
    );
    std::fs::write(&path, b"hello, this is text\n").unwrap();
    assert!(matches!(
        bag::open(&path).unwrap_err(),
        BagError::NotABag { .. }
    ));
    std::fs::write(&path, b"#ROSBAG V1.2\n").unwrap();
    assert!(matches!(
        bag::open(&path).unwrap_err(),
        BagError::Unsupported { .. }
    ));
    let e = bag::open(scratch("missing.bag")).unwrap_err();
    assert!(matches!(e, BagError::Io { .. }), "{e}");
    let dir = scratch("empty-dir");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(matches!(
        bag::open(&dir).unwrap_err(),
        BagError::NotABag { .. }
    ));
}
