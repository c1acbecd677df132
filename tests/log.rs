//! Behaviour of the MCAP logs: bit-exact round trips, validity for independent MCAP readers,
//! survival of truncation and corruption, and bounded visualisation channels.
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;
use std::time::Instant;

use foxglove::messages::{FrameTransforms, Log, PointCloud, SceneUpdate};
use palpate::log::foxglove::{POINT_CLOUD_SCHEMA, SCENE_UPDATE_SCHEMA};
use palpate::log::{
    read_all, read_all_steps, topic, BodyPose, ContactRecord, DesiredPointRecord, DynamicsFrame,
    GuardRecord, LogError, LogReader, LogRecord, LogWriter, ReaderOptions, RunFooter, RunHeader,
    SceneBody, ScenePrimitive, StepFrame, WriterOptions,
};
use prost::Message;

/// splitmix64: a fixed-seed generator, enough for test data.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A finite f64 from an arbitrary bit pattern: all exponents, subnormals, signed zeros.
    fn any_f64(&mut self) -> f64 {
        loop {
            let v = f64::from_bits(self.next());
            if v.is_finite() {
                return v;
            }
        }
    }
    /// A typical physical value with a full 53-bit mantissa.
    fn phys(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    }
    fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                if i % 5 == 0 {
                    self.any_f64()
                } else {
                    self.phys()
                }
            })
            .collect()
    }
    fn arr<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.phys())
    }
}

const JOINTS: usize = 23;

fn header() -> RunHeader {
    RunHeader {
        program: "palpate".into(),
        version: palpate::VERSION.into(),
        scenario: "exp1".into(),
        controller: "active".into(),
        hand: "allegro".into(),
        object: "mug".into(),
        seed: 42,
        dt: 0.001,
        duration: 10.0,
        options_toml: "[control]\nkp = 3.5\n".into(),
        robot_json: "{\"links\":[]}".into(),
        model_xml: "<mujoco model=\"t\"/>".into(),
        task_json: "{}".into(),
        object_pos: [0.5, -0.1, 0.02],
        object_quat: [1.0, 0.0, 0.0, 0.0],
    }
}

fn scene() -> Vec<SceneBody> {
    let prim = |kind: &str, size: [f64; 3]| ScenePrimitive {
        kind: kind.into(),
        pos: [0.0, 0.0, 0.01],
        quat: [1.0, 0.0, 0.0, 0.0],
        size,
        rgba: [0.5, 0.5, 0.5, 1.0],
        triangles: if kind == "mesh" {
            vec![[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]]
        } else {
            vec![]
        },
    };
    vec![
        SceneBody {
            name: "palm".into(),
            primitives: vec![prim("box", [0.1, 0.08, 0.02]), prim("sphere", [0.02; 3])],
        },
        SceneBody {
            name: "index_link_1".into(),
            primitives: vec![prim("capsule", [0.02, 0.02, 0.04])],
        },
        SceneBody {
            name: "mug".into(),
            primitives: vec![prim("cylinder", [0.08, 0.08, 0.1]), prim("mesh", [1.0; 3])],
        },
    ]
}

fn contact(rng: &mut Rng, link: usize, pos: [f64; 3]) -> ContactRecord {
    ContactRecord {
        link,
        link_name: format!("link_{link}"),
        pos,
        normal: [0.0, 0.6, 0.8],
        force: rng.phys().abs(),
        desired: link.is_multiple_of(2),
    }
}

fn step(rng: &mut Rng, i: u64, contacts: usize) -> StepFrame {
    StepFrame {
        step: i,
        t: i as f64 * 0.001,
        q: rng.vec(JOINTS),
        qd: rng.vec(JOINTS),
        tau: rng.vec(JOINTS),
        tau_c: rng.vec(JOINTS),
        tau_d: rng.vec(JOINTS),
        tau_r: rng.vec(JOINTS),
        tau_e: rng.vec(JOINTS),
        tau_null: rng.vec(JOINTS),
        tau_limits: rng.vec(JOINTS),
        tau_bias: rng.vec(JOINTS),
        contacts: (0..contacts)
            .map(|k| {
                let pos = rng.arr();
                contact(rng, k, pos)
            })
            .collect(),
        c_and_d: vec![0, 2],
        c_minus_d: vec![1],
        d_minus_c: vec![4],
        blocking: vec![1],
        k: vec![3, 4, 5],
        desired_points: vec![DesiredPointRecord {
            link: 4,
            pos: rng.arr(),
            reference: rng.arr(),
            velocity: rng.arr(),
        }],
        ee_pos: rng.arr(),
        ee_quat: rng.arr(),
        ee_ref_pos: rng.arr(),
        ee_ref_quat: rng.arr(),
        median_normal: rng.arr(),
        waypoint: (i / 100) as usize,
        phase: "explore".into(),
        object_pos: rng.arr(),
        object_quat: rng.arr(),
        // Every seventh step records a guard intervention (round-trips like the rest).
        guard: i.is_multiple_of(7).then(|| GuardRecord {
            state: "holding".into(),
            interventions: vec!["stale_sensor".into()],
            sensor_age: rng.arr::<1>()[0],
            deadline_missed: i.is_multiple_of(2),
            tau_controller: rng.vec(JOINTS),
        }),
    }
}

fn dynamics(rng: &mut Rng, i: u64) -> DynamicsFrame {
    DynamicsFrame {
        step: i,
        t: i as f64 * 0.001,
        n: 4,
        mass: rng.vec(16),
        j_c_and_d: vec![rng.vec(4), rng.vec(4)],
        j_c_minus_d: vec![rng.vec(4)],
        tau0: rng.vec(4),
        n_tau0: rng.vec(4),
    }
}

fn poses(t: f64) -> Vec<BodyPose> {
    ["palm", "index_link_1", "mug"]
        .iter()
        .map(|n| BodyPose {
            name: n.to_string(),
            pos: [t, 0.0, 0.1],
            quat: [1.0, 0.0, 0.0, 0.0],
        })
        .collect()
}

/// Bit-exact comparison: `{:?}` of an f64 is its shortest round-trip form, so two values
/// print alike exactly when they have the same bits (NaN aside, and there are none here).
fn assert_same<T: std::fmt::Debug>(a: &T, b: &T, what: &str) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what} differs");
}

fn footer(steps: u64) -> RunFooter {
    RunFooter {
        steps,
        sim_time_s: steps as f64 * 0.001,
        wall_time_s: 0.123_456_789_012_345_6,
        warnings: 3,
        completed: true,
    }
}

struct Run {
    steps: Vec<StepFrame>,
    dynamics: Vec<DynamicsFrame>,
    stats: palpate::log::LogStats,
}

/// Writes step `s`, a dynamics frame (kept in `dyns`) every 10th step and the poses every
/// 20th.
fn write_with_extras(
    w: &mut LogWriter,
    rng: &mut Rng,
    s: &StepFrame,
    dyns: &mut Vec<DynamicsFrame>,
) {
    let i = s.step;
    w.write_step(s).unwrap();
    if i.is_multiple_of(10) {
        let d = dynamics(rng, i);
        w.write_dynamics(&d).unwrap();
        dyns.push(d);
    }
    if i.is_multiple_of(20) {
        w.write_poses(i as f64 * 0.001, &poses(i as f64)).unwrap();
    }
}

/// Writes `n` steps (dynamics every 10th, poses every 20th) and the footer to `path`.
fn write_run(path: &Path, n: u64, opts: WriterOptions) -> Run {
    let mut rng = Rng(7);
    let mut w = LogWriter::create(path, &header(), &scene(), opts).unwrap();
    let mut steps = Vec::new();
    let mut dyns = Vec::new();
    for i in 0..n {
        let s = step(&mut rng, i, 8);
        write_with_extras(&mut w, &mut rng, &s, &mut dyns);
        steps.push(s);
    }
    w.write_footer(&footer(n)).unwrap();
    let stats = w.finish().unwrap();
    Run {
        steps,
        dynamics: dyns,
        stats,
    }
}

fn small_chunks() -> WriterOptions {
    WriterOptions {
        chunk_size: 32 * 1024,
        ..WriterOptions::default()
    }
}

#[test]
fn header_steps_and_dynamics_round_trip_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 1500, small_chunks());
    assert_eq!(run.stats.steps, 1500);
    assert_eq!(run.stats.dynamics, 150);
    assert!(run.stats.chunks > 10, "{} chunks", run.stats.chunks);

    let contents = read_all(&path).unwrap();
    assert!(contents.damage.is_none(), "{:?}", contents.damage);
    assert_eq!(contents.header, header());
    assert_eq!(contents.footer, Some(footer(1500)));
    assert_eq!(contents.steps.len(), run.steps.len());
    for (a, b) in run.steps.iter().zip(&contents.steps) {
        assert_same(a, b, &format!("step {}", a.step));
    }
    assert_eq!(contents.dynamics.len(), run.dynamics.len());
    for (a, b) in run.dynamics.iter().zip(&contents.dynamics) {
        assert_same(a, b, &format!("dynamics {}", a.step));
    }

    let (h, steps, damage) = read_all_steps(&path).unwrap();
    assert_eq!(h, header());
    assert_eq!(steps, run.steps);
    assert!(damage.is_none());
}

#[test]
fn a_log_read_through_a_named_pipe_yields_every_step() {
    // A pipe's metadata says 0 bytes: its records must not be checked against that length,
    // and it is read inline (no read-ahead threads to wait for).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 400, small_chunks());
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let bytes = std::fs::read(&path).unwrap();
    let to = fifo.clone();
    let writer = std::thread::spawn(move || std::fs::write(to, bytes).unwrap());
    let (h, steps, damage) = read_all_steps(&fifo).unwrap();
    writer.join().unwrap();
    assert_eq!(h, header());
    assert_eq!(steps, run.steps);
    assert!(damage.is_none());
}

#[test]
fn extreme_and_non_finite_floats_round_trip() {
    let mut rng = Rng(1);
    let mut s = step(&mut rng, 0, 1);
    let extremes = [
        0.1 + 0.2,
        -0.0,
        f64::MIN_POSITIVE,
        f64::MIN_POSITIVE / 3.0, // subnormal
        f64::from_bits(1),
        f64::MAX,
        -f64::MAX,
        1e-300,
        123_456_789.123_456_79,
        2f64.powi(53) + 2.0,
    ];
    s.q[..extremes.len()].copy_from_slice(&extremes);
    s.tau[0] = f64::NAN;
    s.tau[1] = f64::INFINITY;
    s.ee_pos[2] = f64::NEG_INFINITY;

    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        "mem",
        &header(),
        &[],
        WriterOptions::default(),
    )
    .unwrap();
    w.write_step(&s).unwrap();
    let (_, cursor) = w.finish_into_inner().unwrap();
    let bytes = cursor.into_inner();

    let mut r =
        LogReader::from_reader(Cursor::new(&bytes), "mem", ReaderOptions::default()).unwrap();
    let back = r.next_step().unwrap().unwrap();
    for (a, b) in extremes.iter().zip(&back.q) {
        assert_eq!(a.to_bits(), b.to_bits(), "{a:e} came back as {b:e}");
    }
    // Protobuf doubles carry the non-finite values themselves (JSON logs wrote `null`,
    // read back as NaN).
    assert!(back.tau[0].is_nan());
    assert_eq!(back.tau[1], f64::INFINITY);
    assert_eq!(back.ee_pos[2], f64::NEG_INFINITY);
    assert!(r.next_step().is_none());
}

fn message_counts(bytes: &[u8]) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn the_file_is_a_valid_mcap_for_an_independent_reader() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 1000, small_chunks());
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(run.stats.bytes, bytes.len() as u64);

    // Channels, schemas, encodings, timestamps.
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let ch = &m.channel;
        *counts.entry(ch.topic.clone()).or_insert(0) += 1;
        let json = matches!(
            ch.topic.as_str(),
            "/palpate/header" | "/palpate/stats" | "/palpate/footer"
        );
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        if json {
            assert_eq!(ch.message_encoding, "json");
            assert_eq!(schema.encoding, "jsonschema");
        } else {
            assert_eq!(ch.message_encoding, "protobuf");
            assert_eq!(schema.encoding, "protobuf");
        }
        let expected_name = match ch.topic.as_str() {
            "/palpate/header" => "palpate.RunHeader",
            "/palpate/step" => "palpate.StepFrame",
            "/palpate/dynamics" => "palpate.DynamicsFrame",
            "/palpate/footer" => "palpate.RunFooter",
            "/palpate/stats" => "palpate.StepStats",
            "/log" => "foxglove.Log",
            "/tf" => "foxglove.FrameTransforms",
            "/scene" | "/tactile/contacts" => SCENE_UPDATE_SCHEMA,
            "/tactile/cloud" => POINT_CLOUD_SCHEMA,
            other => panic!("unexpected channel {other}"),
        };
        assert_eq!(schema.name, expected_name);
        if json {
            let schema_json: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(schema_json["title"], expected_name);
        } else {
            // A FileDescriptorSet that defines the message the schema names.
            let set = prost_types::FileDescriptorSet::decode(&schema.data[..]).unwrap();
            let defined = set.file.iter().any(|f| {
                f.message_type
                    .iter()
                    .any(|d| format!("{}.{}", f.package(), d.name()) == expected_name)
            });
            assert!(defined, "{expected_name} in the schema of {}", ch.topic);
        }
        assert_eq!(m.log_time, m.publish_time);
        let msg: serde_json::Value = if json {
            serde_json::from_slice(&m.data).unwrap()
        } else {
            serde_json::Value::Null
        };
        match ch.topic.as_str() {
            "/palpate/step" => {
                let t = palpate::log::proto::decode_step(&m.data).unwrap().t;
                assert_eq!(m.log_time, (t * 1e9).round() as u64);
            }
            "/palpate/dynamics" => {
                let t = palpate::log::proto::decode_dynamics(&m.data).unwrap().t;
                assert_eq!(m.log_time, (t * 1e9).round() as u64);
            }
            "/log" => {
                let log = Log::decode(&m.data[..]).unwrap();
                assert_eq!(log.timestamp.unwrap().total_nanos(), m.log_time);
            }
            "/palpate/stats" => {
                // The step's own contact count and forces, at the step's time.
                let t = msg["t"].as_f64().unwrap();
                assert_eq!(m.log_time, (t * 1e9).round() as u64);
                assert_eq!(msg["contacts"], 8);
                assert!(msg["max_force"].as_f64().unwrap() >= msg["avg_force"].as_f64().unwrap());
            }
            "/palpate/header" => assert_eq!(m.log_time, 0),
            "/palpate/footer" => {
                assert_eq!(m.log_time, 1_000_000_000, "at the footer's sim_time_s");
                assert_eq!(msg["steps"], 1000);
                assert_eq!(msg["completed"], true);
            }
            "/tf" => {
                let tf = FrameTransforms::decode(&m.data[..]).unwrap().transforms;
                assert_eq!(tf.len(), 3);
                assert_eq!(tf[0].parent_frame_id, "world");
                assert_eq!(tf[1].child_frame_id, "index_link_1");
                assert_eq!(tf[0].rotation.unwrap().w, 1.0);
                assert_eq!(tf[0].timestamp.unwrap().total_nanos(), m.log_time);
            }
            "/scene" => {
                let e = SceneUpdate::decode(&m.data[..]).unwrap().entities;
                assert_eq!(e.len(), 3);
                assert_eq!(e[1].frame_id, "index_link_1");
                assert!(e[1].frame_locked);
                assert_eq!(e[0].cubes.len(), 1);
                // capsule = cylinder + two spheres
                assert_eq!(e[1].cylinders.len(), 1);
                assert_eq!(e[1].spheres.len(), 2);
                assert_eq!(e[2].triangles[0].points.len(), 3);
            }
            "/tactile/contacts" => {
                let e = SceneUpdate::decode(&m.data[..]).unwrap().entities;
                assert_eq!(e[0].arrows.len(), 8);
                assert_eq!(e[0].frame_id, "world");
            }
            "/tactile/cloud" => {
                let cloud = PointCloud::decode(&m.data[..]).unwrap();
                assert_eq!(cloud.frame_id, "world");
                assert_eq!(cloud.data.len() % 12, 0);
            }
            _ => {}
        }
    }
    assert_eq!(counts["/palpate/header"], 1);
    assert_eq!(counts["/scene"], 1);
    assert_eq!(counts["/palpate/step"], 1000);
    assert_eq!(counts["/palpate/stats"], 1000);
    assert_eq!(counts["/palpate/dynamics"], 100);
    assert_eq!(counts["/palpate/footer"], 1);
    assert_eq!(counts["/tf"], 50);
    // 1 s of sim time at one message per 0.1 s
    assert_eq!(counts["/tactile/contacts"], 10);
    assert!((1..=10).contains(&counts["/tactile/cloud"]));
    assert_eq!(
        counts.values().sum::<usize>() as u64,
        run.stats.messages,
        "{counts:?}"
    );

    // Summary: statistics, chunk indexes, metadata index.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, run.stats.messages);
    assert_eq!(summary.chunk_indexes.len() as u32, run.stats.chunks);
    assert!(summary.chunk_indexes.len() > 5);
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd" && c.compressed_size < c.uncompressed_size));
    assert_eq!(summary.channels.len(), 11);
    let meta = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "palpate.run")
        .expect("palpate.run metadata");
    let start = meta.offset as usize;
    let record = &bytes[start..start + meta.length as usize];
    match mcap::parse_record(record[0], &record[9..]).unwrap() {
        mcap::records::Record::Metadata(m) => {
            assert_eq!(m.metadata["scenario"], "exp1");
            assert_eq!(m.metadata["seed"], "42");
            assert_eq!(m.metadata["dt"], "0.001");
            assert_eq!(m.metadata["object_pos"], "[0.5,-0.1,0.02]");
            assert_eq!(m.metadata["model_xml"], "<mujoco model=\"t\"/>");
            assert_eq!(m.metadata["log_format"], "2");
            assert_eq!(m.metadata.len(), 16);
        }
        other => panic!("not a metadata record: {other:?}"),
    }
}

/// Steps whose chunk ends at or before `cut` must survive a cut there. (Steps are written in
/// time order, one chunk closing right after a step; the first chunk holds no step.)
fn steps_in_complete_chunks(bytes: &[u8], cut: usize) -> usize {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let end_time = summary.chunk_indexes[1..]
        .iter()
        .filter(|c| (c.chunk_start_offset + c.chunk_length) as usize <= cut)
        .map(|c| c.message_end_time)
        .max();
    let Some(end_time) = end_time else { return 0 };
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic::STEP && m.log_time <= end_time)
        .count()
}

#[test]
fn a_truncated_file_yields_the_steps_of_its_complete_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 800, small_chunks());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let first_data_chunk = summary.chunk_indexes[1].chunk_start_offset as usize;
    let data_end = summary
        .chunk_indexes
        .iter()
        .map(|c| (c.chunk_start_offset + c.chunk_length) as usize)
        .max()
        .unwrap();
    // The data section ends with the data-end record, where the summary starts: a cut in
    // the summary loses nothing the reader needs.
    let footer_at = bytes.len() - 8 - 29;
    let summary_start =
        u64::from_le_bytes(bytes[footer_at + 9..footer_at + 17].try_into().unwrap()) as usize;
    assert!(summary_start > data_end);

    let mut cuts: Vec<usize> = (1..20).map(|k| bytes.len() * k / 20).collect();
    cuts.extend([
        first_data_chunk,
        first_data_chunk + 100,
        bytes.len() - 1,
        bytes.len() - 9,
    ]);
    for c in &summary.chunk_indexes[1..4] {
        let end = (c.chunk_start_offset + c.chunk_length) as usize;
        cuts.extend([end - 1, end, end + 1]);
    }
    let cut_path = dir.path().join("cut.mcap");
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let (h, steps, damage) = read_all_steps(&cut_path).unwrap();
        assert_eq!(h, header());
        let must = steps_in_complete_chunks(&bytes, cut);
        assert!(
            steps.len() >= must,
            "cut at {cut}: {} steps, expected at least {must}",
            steps.len()
        );
        assert_eq!(
            steps[..],
            run.steps[..steps.len()],
            "cut at {cut}: not a prefix"
        );
        // The footer is the last message: it survives exactly the cuts after its chunk.
        let mut r = LogReader::open(&cut_path).unwrap();
        while r.next_step().is_some() {}
        assert_eq!(
            r.footer().is_some(),
            cut >= data_end,
            "cut at {cut}, data ends at {data_end}: {:?}",
            r.footer()
        );
        match damage {
            None if cut >= summary_start => assert_eq!(steps.len(), run.steps.len()),
            Some(LogError::Truncated { at_step, path, .. }) if cut < summary_start => {
                assert_eq!(at_step, steps.len() as u64);
                assert_eq!(path, cut_path);
            }
            other => panic!("cut at {cut}: expected Truncated, got {other:?}"),
        }
    }
}

#[test]
fn a_file_cut_inside_its_first_chunk_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    write_run(&path, 50, WriterOptions::default());
    let bytes = std::fs::read(&path).unwrap();
    let cut_path = dir.path().join("cut.mcap");
    for cut in [0, 4, 8, 20, 60, 200, 1000] {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let err = LogReader::open(&cut_path).err().expect("an error");
        match (&err, cut) {
            (LogError::NotMcap { .. }, 0..=8) | (LogError::Truncated { at_step: 0, .. }, 9..) => {}
            _ => panic!("cut at {cut}: unexpected {err:?}"),
        }
        assert!(err.to_string().contains("cut.mcap"), "{err}");
    }
}

#[test]
fn a_killed_writer_leaves_a_file_readable_up_to_its_last_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    // No writer thread, so that what has reached the file when we "kill" is deterministic.
    let opts = WriterOptions {
        queue_len: 0,
        ..small_chunks()
    };
    let mut rng = Rng(7);
    let mut w = LogWriter::create(&path, &header(), &scene(), opts).unwrap();
    let mut written = Vec::new();
    for i in 0..1000 {
        let s = step(&mut rng, i, 8);
        w.write_step(&s).unwrap();
        written.push(s);
    }
    // A kill: no finish, no drop, nothing flushed beyond what the writer already handed over.
    std::mem::forget(w);

    let (h, steps, damage) = read_all_steps(&path).unwrap();
    assert_eq!(h, header());
    assert_eq!(steps[..], written[..steps.len()]);
    // At most one chunk (32 KiB of ~5 KiB steps) is lost.
    assert!(
        steps.len() >= 1000 - 10,
        "only {} steps survived",
        steps.len()
    );
    assert!(
        matches!(damage, Some(LogError::Truncated { .. })),
        "{damage:?}"
    );
}

#[test]
fn the_footer_round_trips_and_is_available_once_the_steps_are_read() {
    let mut rng = Rng(11);
    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        "mem",
        &header(),
        &scene(),
        small_chunks(),
    )
    .unwrap();
    let steps: Vec<StepFrame> = (0..300).map(|i| step(&mut rng, i, 4)).collect();
    for s in &steps {
        w.write_step(s).unwrap();
        if s.step % 10 == 0 {
            w.write_dynamics(&dynamics(&mut rng, s.step)).unwrap();
        }
    }
    let f = RunFooter {
        steps: 300,
        sim_time_s: 0.3,
        wall_time_s: 0.1 + 0.2,
        warnings: u64::MAX,
        completed: false,
    };
    assert!(!w.footer_written());
    w.write_footer(&f).unwrap();
    assert!(w.footer_written());
    // Nothing may follow the footer, not even a second one.
    for err in [
        w.write_footer(&f).unwrap_err(),
        w.write_step(&steps[0]).unwrap_err(),
        w.write_dynamics(&DynamicsFrame::default()).unwrap_err(),
        w.write_poses(0.5, &poses(0.5)).unwrap_err(),
    ] {
        assert!(matches!(err, LogError::AfterFooter { .. }), "{err:?}");
        assert!(err.to_string().contains("mem") && err.to_string().contains("footer"));
    }
    let (stats, cursor) = w.finish_into_inner().unwrap();
    assert_eq!(stats.steps, 300);
    let bytes = cursor.into_inner();

    // Streaming: no footer while steps remain, the footer once next_step returned None.
    let mut r =
        LogReader::from_reader(Cursor::new(&bytes), "mem", ReaderOptions::default()).unwrap();
    assert!(r.footer().is_none());
    let mut n = 0;
    while let Some(s) = r.next_step() {
        let s = s.unwrap();
        assert_eq!(s, steps[n]);
        assert!(r.footer().is_none(), "footer seen before step {}", s.step);
        n += 1;
    }
    assert_eq!(n, 300);
    let back = r.footer().expect("the footer after the last step");
    assert_eq!(back, &f);
    assert_eq!(back.wall_time_s.to_bits(), (0.1f64 + 0.2).to_bits());
    assert!(r.next_step().is_none());
    assert_eq!(r.footer(), Some(&f), "the footer stays available");

    // The same through next_record, which also yields the dynamics.
    let mut r =
        LogReader::from_reader(Cursor::new(&bytes), "mem", ReaderOptions::default()).unwrap();
    let mut records = 0;
    while let Some(rec) = r.next_record() {
        assert!(matches!(
            rec.unwrap(),
            LogRecord::Step(_) | LogRecord::Dynamics(_)
        ));
        assert!(r.footer().is_none());
        records += 1;
    }
    assert_eq!(records, 330);
    assert_eq!(r.footer(), Some(&f));

    // A non-finite wall time is written as null and comes back as NaN.
    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        "mem",
        &header(),
        &[],
        WriterOptions::default(),
    )
    .unwrap();
    w.write_footer(&RunFooter {
        wall_time_s: f64::NAN,
        ..f.clone()
    })
    .unwrap();
    let bytes = w.finish_into_inner().unwrap().1.into_inner();
    let mut r =
        LogReader::from_reader(Cursor::new(&bytes), "mem", ReaderOptions::default()).unwrap();
    assert!(r.next_step().is_none());
    let back = r.footer().expect("a footer");
    assert!(back.wall_time_s.is_nan());
    assert_eq!(back.steps, 300);
}

#[test]
fn a_killed_run_or_a_run_finished_without_footer_has_none() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        queue_len: 0,
        ..small_chunks()
    };
    let mut rng = Rng(7);

    // Killed: neither footer nor finish.
    let killed = dir.path().join("killed.mcap");
    let mut w = LogWriter::create(&killed, &header(), &scene(), opts.clone()).unwrap();
    for i in 0..500 {
        w.write_step(&step(&mut rng, i, 8)).unwrap();
    }
    std::mem::forget(w);
    let mut r = LogReader::open(&killed).unwrap();
    let mut last = None;
    while let Some(s) = r.next_step() {
        last = Some(s.map(|s| s.step));
    }
    assert!(
        matches!(last, Some(Err(LogError::Truncated { .. }))),
        "{last:?}"
    );
    assert!(r.footer().is_none());
    assert!(read_all(&killed).unwrap().footer.is_none());
    let (summary, damage) = palpate::metrics::summarize_log(&killed).unwrap();
    assert!(damage.is_some() && summary.truncated);
    assert_eq!(summary.wall_time_s, None);
    assert_eq!(summary.real_time_factor, None);

    // Finished (so the file is complete and undamaged) but no footer: also None.
    let plain = dir.path().join("plain.mcap");
    let mut w = LogWriter::create(&plain, &header(), &scene(), opts).unwrap();
    for i in 0..50 {
        w.write_step(&step(&mut rng, i, 2)).unwrap();
    }
    w.finish().unwrap();
    let contents = read_all(&plain).unwrap();
    assert!(contents.damage.is_none() && contents.footer.is_none());
    assert_eq!(contents.steps.len(), 50);
}

#[test]
fn the_summary_takes_the_wall_time_from_the_footer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    write_run(&path, 400, WriterOptions::default());
    let (summary, damage) = palpate::metrics::summarize_log(&path).unwrap();
    assert!(damage.is_none(), "{damage:?}");
    assert!(!summary.truncated);
    assert_eq!(summary.steps, 400);
    let wall = footer(400).wall_time_s;
    assert_eq!(summary.wall_time_s, Some(wall));
    let rtf = summary.real_time_factor.unwrap();
    assert!((rtf - 0.4 / wall).abs() < 1e-9, "{rtf}");
}

/// Steps of each chunk, in file order, and the chunks' byte ranges (data chunks only: the
/// first chunk holds the header).
fn data_chunks(bytes: &[u8]) -> Vec<(usize, usize, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut chunks = Vec::new();
    let mut counted = 0;
    for c in &summary.chunk_indexes {
        let end = (c.chunk_start_offset + c.chunk_length) as usize;
        let upto = steps_in_complete_chunks(bytes, end);
        chunks.push((c.chunk_start_offset as usize, end, upto - counted));
        counted = upto;
    }
    chunks.remove(0);
    chunks
}

#[test]
fn a_flipped_byte_in_any_chunk_costs_exactly_that_chunks_steps() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 600, small_chunks());
    let bytes = std::fs::read(&path).unwrap();
    let chunks = data_chunks(&bytes);
    assert!(chunks.len() >= 8, "{} chunks", chunks.len());
    let bad = dir.path().join("bad.mcap");
    let mut first = 0;
    for (k, &(start, end, held)) in chunks.iter().enumerate() {
        // Flip a byte in the middle of the chunk's compressed records.
        let mut damaged = bytes.clone();
        damaged[(start + end) / 2] ^= 0x5A;
        std::fs::write(&bad, &damaged).unwrap();
        let (_, steps, damage) = read_all_steps(&bad).unwrap();
        assert_eq!(steps.len(), run.steps.len() - held, "chunk {k}");
        // Every other chunk's steps, in order, bit for bit.
        let kept: Vec<&StepFrame> = run.steps[..first]
            .iter()
            .chain(&run.steps[first + held..])
            .collect();
        assert!(steps.iter().zip(&kept).all(|(a, b)| a == *b), "chunk {k}");
        match damage {
            Some(LogError::DamagedChunks {
                chunks: 1,
                lost_steps,
                ref detail,
                ..
            }) => {
                assert_eq!(lost_steps, held as u64, "chunk {k}");
                assert!(
                    detail.starts_with(&format!("after step {first}:")),
                    "{detail}"
                );
                assert!(
                    detail.contains("CRC") || detail.contains("zstd"),
                    "{detail}"
                );
            }
            other => panic!("chunk {k}: {other:?}"),
        }
        let e = damage.unwrap().to_string();
        assert!(e.contains(&format!("{held} steps lost")), "{e}");
        first += held;
    }
}

#[test]
fn without_skipping_a_damaged_chunk_stops_the_reading_with_the_steps_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 600, small_chunks());
    let mut bytes = std::fs::read(&path).unwrap();
    let (start, end, _) = data_chunks(&bytes)[4];
    let before = steps_in_complete_chunks(&bytes, start);
    bytes[(start + end) / 2] ^= 0x5A;
    let opts = ReaderOptions {
        skip_damaged_chunks: false,
        ..ReaderOptions::default()
    };
    let mut r = LogReader::from_reader(Cursor::new(&bytes), "bad.mcap", opts).unwrap();
    let mut steps = Vec::new();
    let damage = loop {
        match r.next_step() {
            Some(Ok(s)) => steps.push(s),
            Some(Err(e)) => break Some(e),
            None => break None,
        }
    };
    assert_eq!(
        steps.len(),
        before,
        "exactly the steps of the chunks before the damage"
    );
    assert_eq!(steps[..], run.steps[..before]);
    assert!(
        matches!(damage, Some(LogError::Corrupt { at_step, .. }) if at_step == before as u64),
        "{damage:?}"
    );
}

#[test]
fn garbage_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(99);
    let garbage: Vec<u8> = (0..100_000).map(|_| rng.next() as u8).collect();
    let path = dir.path().join("garbage.mcap");
    std::fs::write(&path, &garbage).unwrap();
    let err = LogReader::open(&path).err().expect("an error");
    assert!(matches!(err, LogError::NotMcap { .. }), "{err:?}");

    // Valid magic, then garbage, including absurd record lengths.
    for seed in 0..50 {
        let mut rng = Rng(seed);
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.extend((0..10_000).map(|_| rng.next() as u8));
        if seed % 2 == 0 {
            // a chunk opcode claiming 2^63 bytes
            bytes[8] = 0x06;
            bytes[9..17].copy_from_slice(&(1u64 << 63).to_le_bytes());
        }
        std::fs::write(&path, &bytes).unwrap();
        let err = LogReader::open(&path).err().expect("an error");
        assert!(
            err.is_damage() || matches!(err, LogError::MissingChannel { .. }),
            "{err:?}"
        );
    }
}

#[test]
fn a_log_without_header_reports_the_missing_channel() {
    let mut buf = Vec::new();
    {
        let mut w = mcap::Writer::new(Cursor::new(&mut buf)).unwrap();
        let ch = w
            .add_channel(0, topic::STEP, "json", &BTreeMap::new())
            .unwrap();
        let data = serde_json::to_vec(&StepFrame::default()).unwrap();
        let h = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        w.write_to_known_channel(&h, &data).unwrap();
        w.finish().unwrap();
    }
    let err = LogReader::from_reader(Cursor::new(&buf), "nohdr.mcap", ReaderOptions::default())
        .err()
        .expect("an error");
    assert!(
        matches!(
            err,
            LogError::MissingChannel {
                channel: "/palpate/header",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("nohdr.mcap") && err.to_string().contains("/palpate/header"));
}

#[test]
fn an_unwritable_path_gives_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/run.mcap");
    let err = LogWriter::create(&path, &header(), &scene(), WriterOptions::default())
        .err()
        .expect("an error");
    assert!(matches!(err, LogError::Create { .. }), "{err:?}");
    assert!(
        err.to_string().contains(&path.display().to_string()),
        "{err}"
    );

    let err = LogReader::open(&path).err().expect("an error");
    assert!(matches!(err, LogError::Open { .. }), "{err:?}");
    assert!(err.to_string().contains("run.mcap"), "{err}");
}

#[test]
fn the_point_cloud_stays_bounded_when_contacts_repeat() {
    let mut rng = Rng(3);
    let mut w = LogWriter::new(
        Cursor::new(Vec::new()),
        "mem",
        &header(),
        &scene(),
        WriterOptions::default(),
    )
    .unwrap();
    // 5 s at 1 kHz, 8 fingers jittering by < 0.5 mm around fixed spots well inside their
    // 2 mm voxels.
    let spots: Vec<[f64; 3]> = (0..8)
        .map(|k| [0.0031 + 0.01 * k as f64, 0.0051, 0.0071])
        .collect();
    for i in 0..5000 {
        let mut s = step(&mut rng, i, 0);
        s.contacts = spots
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let j = |r: &mut Rng| r.phys() * 0.25e-3;
                let pos = [p[0] + j(&mut rng), p[1] + j(&mut rng), p[2] + j(&mut rng)];
                contact(&mut rng, k, pos)
            })
            .collect();
        w.write_step(&s).unwrap();
    }
    let (stats, cursor) = w.finish_into_inner().unwrap();
    assert_eq!(stats.cloud_points, 8);
    assert_eq!(
        stats.cloud_messages, 1,
        "the cloud is rewritten only when it grows"
    );
    assert_eq!(stats.contact_messages, 50);

    let bytes = cursor.into_inner();
    let clouds: Vec<PointCloud> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic::TACTILE_CLOUD)
        .map(|m| PointCloud::decode(&m.data[..]).unwrap())
        .collect();
    assert_eq!(clouds.len(), 1);
    assert_eq!(clouds[0].data.len(), 8 * 12, "8 points of 12 bytes");
    assert_eq!(clouds[0].point_stride, 12);
    assert_eq!(clouds[0].frame_id, "world");
    assert_eq!(message_counts(&bytes)["/palpate/step"], 5000);
}

/// Cost of `write_step` for a 23-joint, 8-contact frame, as seen by the caller, with 30 us
/// of simulated work between steps (so the writer thread, when there is one, compresses in
/// parallel as it would in a run). Run in release for the real figure:
/// `cargo test --release --test log -- --nocapture --test-threads 1 write_step_cost`.
#[test]
fn write_step_cost() {
    let mut rng = Rng(5);
    let mut frames: Vec<StepFrame> = (0..2000).map(|i| step(&mut rng, i, 8)).collect();
    let size = serde_json::to_vec(&frames[0]).unwrap().len();
    let mut buf = Vec::new();
    let start = Instant::now();
    for f in &frames {
        buf.clear();
        serde_json::to_writer(&mut buf, f).unwrap();
    }
    let json_us = start.elapsed().as_secs_f64() * 1e6 / frames.len() as f64;
    println!("serde_json alone: {json_us:.2} us for {size} B");
    for queue_len in [0, 256] {
        let dir = tempfile::tempdir().unwrap();
        let opts = WriterOptions {
            queue_len,
            ..WriterOptions::default()
        };
        let mut w =
            LogWriter::create(dir.path().join("t.mcap"), &header(), &scene(), opts).unwrap();
        let n = 20_000u64;
        let mut inside = std::time::Duration::ZERO;
        let start = Instant::now();
        for i in 0..n {
            let f = &mut frames[(i % 2000) as usize];
            f.step = i;
            f.t = i as f64 * 0.001;
            let spin = Instant::now();
            while spin.elapsed().as_micros() < 30 {
                std::hint::spin_loop();
            }
            let t0 = Instant::now();
            w.write_step(f).unwrap();
            inside += t0.elapsed();
        }
        let stats = w.finish().unwrap();
        let total = start.elapsed().as_secs_f64() * 1e6 / n as f64;
        let us = inside.as_secs_f64() * 1e6 / n as f64;
        println!(
            "write_step (queue {queue_len}): {us:.2} us in the caller, {total:.1} us per step overall \
             (30 us simulated work), {:.0} B/step on disk",
            stats.bytes as f64 / n as f64
        );
        assert!(us < 500.0, "{us} us per step");
    }
}

/// The official Python reader (`mcap` with `mcap-protobuf-support`, from the test venv that
/// scripts/setup-python.sh makes) decodes every message of a log from the schemas in the
/// file, and finds the values palpate wrote, bit for bit.
#[test]
fn the_official_python_reader_decodes_every_message() {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-python.sh first (`make test` does)",
        python.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut rng = Rng(11);
    let mut w = LogWriter::create(&path, &header(), &scene(), small_chunks()).unwrap();
    let mut steps = Vec::new();
    let mut dyns = Vec::new();
    w.write_log(0.0, palpate::log::foxglove::LogLevel::Info, "test", "start")
        .unwrap();
    for i in 0..300 {
        let mut s = step(&mut rng, i, 3);
        s.k = vec![1, 4];
        s.phase = "explore".into();
        write_with_extras(&mut w, &mut rng, &s, &mut dyns);
        w.write_replay(&palpate::log::ReplayFrame {
            step: i,
            t: s.t,
            tau_logged: s.tau.clone(),
            tau_replayed: s.tau.clone(),
            tau_diff: vec![0.0; s.tau.len()],
        })
        .unwrap();
        steps.push(s);
    }
    w.write_footer(&footer(300)).unwrap();
    let stats = w.finish().unwrap();

    let out = dir.path().join("python.json");
    let status = std::process::Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/read_log.py"))
        .arg(&path)
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "read_log.py failed: {status}");
    let py: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();

    let total: u64 = py["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(total, stats.messages, "every message decoded");
    assert_eq!(py["header"]["log_format"], topic::LOG_FORMAT);
    assert_eq!(py["footer"], 300);
    assert_eq!(
        py["encodings"]["/palpate/step"],
        serde_json::json!(["protobuf", "protobuf", "palpate.StepFrame"])
    );
    assert_eq!(
        py["encodings"]["/tf"],
        serde_json::json!(["protobuf", "protobuf", "foxglove.FrameTransforms"])
    );
    let hex = |x: f64| serde_json::Value::from(hexf(x));
    let hexes = |v: &[f64]| serde_json::Value::from(v.iter().map(|&x| hexf(x)).collect::<Vec<_>>());
    let py_steps = py["steps"].as_array().unwrap();
    assert_eq!(py_steps.len(), steps.len());
    for (p, s) in py_steps.iter().zip(&steps) {
        assert_eq!(p["step"], s.step);
        assert_eq!(p["t"], hex(s.t));
        assert_eq!(p["q"], hexes(&s.q));
        assert_eq!(p["tau"], hexes(&s.tau));
        assert_eq!(p["ee_quat"], hexes(&s.ee_quat));
        assert_eq!(p["k"], serde_json::json!(s.k));
        assert_eq!(p["phase"], "explore");
        let contacts = p["contacts"].as_array().unwrap();
        assert_eq!(contacts.len(), s.contacts.len());
        for (pc, c) in contacts.iter().zip(&s.contacts) {
            assert_eq!(
                pc,
                &serde_json::json!([c.link, c.link_name, hexes(&c.pos), hex(c.force), c.desired])
            );
        }
    }
    let py_dyn = py["dynamics"].as_array().unwrap();
    assert_eq!(py_dyn.len(), dyns.len());
    for (p, d) in py_dyn.iter().zip(&dyns) {
        assert_eq!(p["mass"], hexes(&d.mass));
        assert_eq!(p["rows"], d.j_c_and_d.len());
    }
    assert_eq!(py["replay"].as_array().unwrap().len(), 300);
    assert_eq!(
        py["tf_children"],
        serde_json::json!(["index_link_1", "mug", "palm"])
    );
    assert!(py["cloud_bytes"].as_u64().unwrap() > 0);
    assert_eq!(py["arrows"], 3 * stats.contact_messages);
    assert_eq!(py["logs"], serde_json::json!([[2, "start"]]));
}

/// Python's `float.hex()` of `x` (finite values; `inf`, `-inf`, `nan` as Python writes them).
fn hexf(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if x == 0.0 {
        return format!("{sign}0x0.0p+0");
    }
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let mant = bits & ((1u64 << 52) - 1);
    let (lead, e) = if exp == 0 {
        (0, -1022)
    } else {
        (1, exp - 1023)
    };
    format!("{sign}0x{lead}.{mant:013x}p{e:+}")
}

/// The file with its summary and footer cut off after the data-end record (as a tool that
/// salvaged the data section would leave it).
fn without_summary(bytes: &[u8]) -> Vec<u8> {
    let footer = &bytes[bytes.len() - 8 - 20..bytes.len() - 8];
    let summary_start = u64::from_le_bytes(footer[..8].try_into().unwrap()) as usize;
    assert_eq!(
        bytes[summary_start - 13],
        0x0f,
        "a data-end record before the summary"
    );
    bytes[..summary_start].to_vec()
}

#[test]
fn damage_to_a_chunks_framing_costs_only_that_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let run = write_run(&path, 600, small_chunks());
    let bytes = std::fs::read(&path).unwrap();
    let chunks = data_chunks(&bytes);
    let bad = dir.path().join("bad.mcap");
    // (byte of the chunk record, xor): the opcode (to an invalid and to a private one), the
    // record length (low byte, a middle byte, the high byte), the uncompressed size, the
    // compression string's length and a letter of it, the records length.
    let flips = [
        (0, 0x5a),
        (0, 0x80),
        (1, 0x5a),
        (3, 0x01),
        (8, 0x5a),
        (9 + 16, 0x5a),
        (9 + 28, 0x01),
        (9 + 33, 0x01),
        (9 + 36, 0x03),
    ];
    for summary in [true, false] {
        let mut first = 0;
        for (k, &(start, _, held)) in chunks.iter().enumerate() {
            for &(at, xor) in &flips {
                let mut damaged = bytes.clone();
                damaged[start + at] ^= xor;
                if !summary {
                    damaged = without_summary(&damaged);
                }
                std::fs::write(&bad, &damaged).unwrap();
                let case = format!("chunk {k}, byte {at} ^ {xor:#x}, summary {summary}");
                let (_, steps, damage) = read_all_steps(&bad).unwrap();
                let kept: Vec<&StepFrame> = run.steps[..first]
                    .iter()
                    .chain(&run.steps[first + held..])
                    .collect();
                assert_eq!(steps.len(), kept.len(), "{case}: {damage:?}");
                assert!(steps.iter().zip(&kept).all(|(a, b)| a == *b), "{case}");
                match damage {
                    Some(LogError::DamagedChunks { lost_steps, .. }) => {
                        assert_eq!(lost_steps, held as u64, "{case}: {damage:?}")
                    }
                    other => panic!("{case}: {other:?}"),
                }
            }
            first += held;
        }
    }
}

#[test]
fn a_step_encoded_through_a_reused_message_has_the_bytes_of_a_fresh_one() {
    use palpate::log::proto::{encode_step, encode_step_with, Step};
    let mut rng = Rng(11);
    let mut message = Step::default();
    let (mut reused, mut fresh) = (Vec::new(), Vec::new());
    // Contacts and desired points growing and shrinking, names changing, the guard's
    // record coming and going: nothing of an earlier step may leak into a later one.
    for (i, contacts) in [0usize, 5, 2, 7, 7, 1, 0, 3].into_iter().enumerate() {
        let mut f = step(&mut rng, i as u64, contacts);
        f.desired_points.truncate(i % 2);
        f.phase = ["explore", "approach"][i % 2].into();
        for c in &mut f.contacts {
            c.link_name = format!("link{}", c.link * (i + 1));
        }
        encode_step(&f, &mut fresh);
        encode_step_with(&f, &mut message, &mut reused);
        assert_eq!(reused, fresh, "step {i}");
        assert_eq!(palpate::log::proto::decode_step(&reused).unwrap(), f);
    }
}

/// The two decodings of a step's replay view: the derived one (a new record) and the one
/// into a reused record (`StepView::decode_protobuf_into`).
fn inputs_both_ways(
    bytes: &[u8],
    reused: &mut palpate::log::StepInputs,
) -> (
    Result<palpate::log::StepInputs, String>,
    Result<palpate::log::StepInputs, String>,
) {
    use palpate::log::proto::{ProtoError, StepView};
    use palpate::log::StepInputs;
    // A wire error's text names the derived struct's field; only its kind must agree.
    let text = |e: ProtoError| match e {
        ProtoError::Wire { schema, .. } => format!("wire error in {schema}"),
        e => e.to_string(),
    };
    let fresh = StepInputs::decode_protobuf(bytes).map_err(text);
    let into = StepInputs::decode_protobuf_into(bytes, reused)
        .map(|()| reused.clone())
        .map_err(text);
    (fresh, into)
}

#[test]
fn a_step_decoded_into_a_reused_record_equals_a_fresh_decoding_damaged_bytes_included() {
    use palpate::log::proto::encode_step;
    let (_, frames, _) = read_all_steps(Path::new("data/golden/exp1.mcap")).unwrap();
    // Steps whose contact counts go up and down (the reused record grows and shrinks), one
    // with a guard record and one with no contact at all.
    let mut picked: Vec<StepFrame> = frames.iter().step_by(97).cloned().collect();
    picked.sort_by_key(|f| (f.contacts.len() * 7919 + f.step as usize) % 13);
    let most = picked.iter().map(|f| f.contacts.len()).max().unwrap();
    assert!(most >= 3, "at most {most} contacts");
    let mut guarded = picked[0].clone();
    guarded.guard = Some(GuardRecord {
        state: "holding".into(),
        interventions: vec!["torque_clamp".into(), "stale_sensor".into()],
        sensor_age: 0.004,
        deadline_missed: true,
        tau_controller: guarded.tau.iter().map(|t| t * 2.0).collect(),
    });
    picked.push(guarded);
    let mut bare = picked[1].clone();
    bare.contacts.clear();
    picked.push(bare);
    let counts: std::collections::BTreeSet<usize> =
        picked.iter().map(|f| f.contacts.len()).collect();
    assert!(counts.len() >= 3, "contact counts {counts:?}");

    let mut reused = palpate::log::StepInputs::default();
    let mut bytes = Vec::new();
    for f in &picked {
        encode_step(f, &mut bytes);
        let (fresh, into) = inputs_both_ways(&bytes, &mut reused);
        let fresh = fresh.unwrap();
        assert_eq!(Ok(&fresh), into.as_ref(), "step {}", f.step);
        assert_eq!(fresh.contacts.len(), f.contacts.len());
        assert_eq!(fresh.guard, f.guard);
    }

    // Damage: every truncation, and three kinds of flipped byte at every position, of a
    // step with contacts and of the guarded one. Both decodings accept the same inputs and
    // give the same record; a wrong length is the same error.
    let mut accepted = 0;
    let mut refused = 0;
    for f in [
        &picked[picked.len() - 2],
        picked.iter().max_by_key(|f| f.contacts.len()).unwrap(),
    ] {
        encode_step(f, &mut bytes);
        let mut variants: Vec<Vec<u8>> = (0..bytes.len()).map(|n| bytes[..n].to_vec()).collect();
        for i in 0..bytes.len() {
            for x in [0x01u8, 0x80, 0xff] {
                let mut b = bytes.clone();
                b[i] ^= x;
                variants.push(b);
            }
        }
        for v in &variants {
            let (fresh, into) = inputs_both_ways(v, &mut reused);
            assert_eq!(fresh, into, "{} bytes of step {}", v.len(), f.step);
            if fresh.is_ok() {
                accepted += 1;
            } else {
                refused += 1;
            }
        }
    }
    assert!(
        accepted > 100 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn next_step_into_reads_the_steps_of_binary_and_json_logs_as_next_step_as() {
    use palpate::log::StepInputs;
    for path in ["data/golden/exp2-active.mcap", "data/legacy/exp1-json.mcap"] {
        let mut a = LogReader::open(path).unwrap();
        let mut b = LogReader::open(path).unwrap();
        let mut reused = StepInputs::default();
        let mut n = 0;
        while let Some(step) = a.next_step_as::<StepInputs>() {
            let step = step.unwrap();
            b.next_step_into(&mut reused).unwrap().unwrap();
            assert_eq!(step, reused, "{path}, step {}", step.step);
            n += 1;
        }
        assert!(b.next_step_into(&mut reused).is_none(), "{path}");
        assert!(n > 100, "{path}: {n} steps");
        assert_eq!(a.footer(), b.footer());
    }
}
