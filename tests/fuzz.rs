//! The fuzz targets under plain `cargo test`, without libFuzzer: every target's body
//! (`fuzz/src/targets.rs` for the log and bag readers, `fuzz/src/inputs.rs` for palpate's
//! own input files, the same functions `cargo fuzz` runs) on its committed seed corpus
//! (`fuzz/seeds/TARGET`) and on a fixed number of seeded mutations of it: bit flips, bytes
//! and integers overwritten with edge values, truncations, insertions, deletions,
//! duplicated ranges, splices of two seeds and text tokens (numbers, brackets, quotes).
//! An input fails when the body panics or makes a single allocation above 64 MiB (the
//! `-malloc_limit_mb=64` of the fuzzing runs); failing inputs are written to
//! `CARGO_TARGET_TMPDIR/fuzz-failures/` and named in the test's message. One above 1 GiB is
//! refused, which aborts the test binary, the input written out first (`TARGET-oversized`).
//!
//! `cargo test --test fuzz -- --nocapture` prints each target's count and time;
//! `PALPATE_FUZZ_SCALE=100` runs a hundred times as many mutations. The seeds
//! of palpate's formats are written by `cargo test --test fuzz -- --ignored write_seeds`;
//! those of the bags and of `cdr_decode` by `fuzz/seeds/write_bag_seeds.py` (Python
//! `rosbags`, an independent writer).
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::Instant;

use palpate::{bag, log, mcap_scan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "../fuzz/src/targets.rs"]
mod targets;

#[path = "../fuzz/src/inputs.rs"]
mod inputs;

/// Records the largest single allocation of each thread, and refuses those above
/// `HARD_LIMIT` after writing out the input that asked (the process then aborts, as when
/// out of memory, instead of taking the machine's memory).
struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    /// The target and input being run on this thread.
    static CURRENT: Cell<(&'static str, *const u8, usize)> =
        const { Cell::new(("", std::ptr::null(), 0)) };
    static REPORTING: Cell<bool> = const { Cell::new(false) };
}

/// Allocations above this are refused.
const HARD_LIMIT: usize = 1 << 30;

/// Notes an allocation of `size` bytes; whether it may go ahead.
fn note(size: usize) -> bool {
    let _ = LARGEST.try_with(|m| m.set(m.get().max(size)));
    if size <= HARD_LIMIT || REPORTING.try_with(|r| r.replace(true)).unwrap_or(true) {
        return size <= HARD_LIMIT;
    }
    if let Ok((target, ptr, len)) = CURRENT.try_with(Cell::get) {
        if !ptr.is_null() {
            // SAFETY: `run_one` sets the input for the duration of the body's call, which
            // is where this allocation comes from.
            let input = unsafe { std::slice::from_raw_parts(ptr, len) };
            let path = failure_dir().join(format!("{target}-oversized"));
            let _ = std::fs::write(&path, input);
            eprintln!(
                "{target}: an input asked for {size} bytes at once: {}",
                path.display()
            );
        }
    }
    let _ = REPORTING.try_with(|r| r.set(false));
    false
}

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !note(layout.size()) {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !note(layout.size()) {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if !note(new_size) {
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Tracking = Tracking;

/// The largest single allocation an input may make (the fuzzing runs' `-malloc_limit_mb`).
const ALLOCATION_LIMIT: usize = 64 << 20;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn seed_dir(target: &str) -> PathBuf {
    Path::new(ROOT).join("fuzz/seeds").join(target)
}

/// The seed corpus of `target`, sorted by file name.
fn seeds(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = seed_dir(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let data = std::fs::read(e.path()).unwrap_or_else(|err| panic!("{name}: {err}"));
            (name, data)
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "no seeds in {}", dir.display());
    out
}

/// Integers worth writing over length and count fields (little-endian, as most of these
/// formats are, and big-endian).
const EDGE_INTEGERS: [u64; 12] = [
    0,
    1,
    0x7f,
    0x80,
    0xff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    0x1_0000_0000,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
    0x4000_0000,
];

/// Floats worth writing over coordinates (as f64 or f32 bits).
const EDGE_FLOATS: [f64; 10] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e12,
    1e-12,
    5e-324,
    0.0,
    -0.0,
];

/// Text tokens for the text formats (TOML, OBJ, ASCII PLY and STL).
const TOKENS: [&str; 24] = [
    "0",
    "-1",
    "1e309",
    "nan",
    "inf",
    "-inf",
    "99999999999999999999",
    "4294967296",
    "18446744073709551615",
    "0.5",
    "\n",
    " ",
    "[",
    "]",
    "[[",
    "]]",
    "=",
    "\"",
    ",",
    "{",
    "}",
    "#",
    "/",
    "1/1/1",
];

/// One random edit of `data` (in place), described in `how`.
fn edit(rng: &mut ChaCha8Rng, data: &mut Vec<u8>, seeds: &[(String, Vec<u8>)], how: &mut String) {
    let len = data.len();
    let at = |rng: &mut ChaCha8Rng| if len == 0 { 0 } else { rng.gen_range(0..len) };
    match rng.gen_range(0..11) {
        0 if len > 0 => {
            let (i, b) = (at(rng), rng.gen_range(0..8));
            data[i] ^= 1 << b;
            how.push_str(&format!(" flip({i},{b})"));
        }
        1 if len > 0 => {
            let i = at(rng);
            data[i] = rng.gen();
            how.push_str(&format!(" byte({i})"));
        }
        2 if len > 0 => {
            let i = at(rng);
            let v = EDGE_INTEGERS[rng.gen_range(0..EDGE_INTEGERS.len())];
            let width = [1usize, 2, 4, 8][rng.gen_range(0..4)];
            let bytes = if rng.gen() {
                v.to_le_bytes()
            } else {
                (v << (64 - 8 * width as u32).min(63)).to_be_bytes()
            };
            let n = width.min(len - i);
            data[i..i + n].copy_from_slice(&bytes[..n]);
            how.push_str(&format!(" int({i},{width},{v:#x})"));
        }
        3 if len > 0 => {
            let i = at(rng);
            let v = EDGE_FLOATS[rng.gen_range(0..EDGE_FLOATS.len())];
            let bytes: Vec<u8> = if rng.gen() {
                v.to_le_bytes().to_vec()
            } else {
                (v as f32).to_le_bytes().to_vec()
            };
            let n = bytes.len().min(len - i);
            data[i..i + n].copy_from_slice(&bytes[..n]);
            how.push_str(&format!(" float({i},{v})"));
        }
        4 => {
            let n = if len == 0 { 0 } else { rng.gen_range(0..len) };
            data.truncate(n);
            how.push_str(&format!(" truncate({n})"));
        }
        5 => {
            let i = if len == 0 { 0 } else { rng.gen_range(0..=len) };
            let n = rng.gen_range(1..=16);
            let bytes: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
            data.splice(i..i, bytes);
            how.push_str(&format!(" insert({i},{n})"));
        }
        6 if len > 0 => {
            let i = at(rng);
            let n = rng.gen_range(1..=64).min(len - i);
            data.drain(i..i + n);
            how.push_str(&format!(" delete({i},{n})"));
        }
        7 if len > 0 => {
            let i = at(rng);
            let n = rng.gen_range(1..=256).min(len - i);
            let chunk = data[i..i + n].to_vec();
            let j = rng.gen_range(0..=len);
            data.splice(j..j, chunk);
            how.push_str(&format!(" duplicate({i},{n},{j})"));
        }
        8 => {
            let (name, other) = &seeds[rng.gen_range(0..seeds.len())];
            let i = if len == 0 { 0 } else { rng.gen_range(0..=len) };
            let j = if other.is_empty() {
                0
            } else {
                rng.gen_range(0..other.len())
            };
            data.truncate(i);
            data.extend_from_slice(&other[j..]);
            how.push_str(&format!(" splice({i},{name}@{j})"));
        }
        9 => {
            let i = if len == 0 { 0 } else { rng.gen_range(0..=len) };
            let t = TOKENS[rng.gen_range(0..TOKENS.len())];
            data.splice(i..i, t.bytes());
            how.push_str(&format!(" token({i},{t:?})"));
        }
        _ => {
            // A run of ASCII digits (a number in a text format) replaced by a token.
            let start = at(rng);
            if let Some(i) = (start..len).find(|&i| data[i].is_ascii_digit()) {
                let j = (i..len).find(|&j| !data[j].is_ascii_digit()).unwrap_or(len);
                let t = TOKENS[rng.gen_range(0..10)];
                data.splice(i..j, t.bytes());
                how.push_str(&format!(" number({i},{t:?})"));
            }
        }
    }
}

/// A mutation of a random seed: 1 to 4 edits, at most `max_len` bytes.
fn mutation(
    rng: &mut ChaCha8Rng,
    seeds: &[(String, Vec<u8>)],
    max_len: usize,
) -> (Vec<u8>, String) {
    let (name, base) = &seeds[rng.gen_range(0..seeds.len())];
    let mut data = base.clone();
    let mut how = name.clone();
    for _ in 0..rng.gen_range(1..=4) {
        edit(rng, &mut data, seeds, &mut how);
    }
    data.truncate(max_len);
    (data, how)
}

/// Where failing inputs are written.
fn failure_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// Runs `body` on `input`; the failure, if any, with the input saved.
fn run_one(target: &'static str, body: fn(&[u8]), input: &[u8], label: &str) -> Option<String> {
    LARGEST.with(|m| m.set(0));
    CURRENT.with(|c| c.set((target, input.as_ptr(), input.len())));
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| body(input)));
    CURRENT.with(|c| c.set(("", std::ptr::null(), 0)));
    let largest = LARGEST.with(|m| m.get());
    let why = match outcome {
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            format!("panicked: {msg}")
        }
        Ok(()) if largest > ALLOCATION_LIMIT => {
            format!("allocated {largest} bytes at once (limit {ALLOCATION_LIMIT})")
        }
        Ok(()) => return None,
    };
    let file = failure_dir().join(format!(
        "{target}-{:016x}",
        label.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        })
    ));
    let _ = std::fs::write(&file, input);
    Some(format!("{label}: {why} (input: {})", file.display()))
}

/// Replays `target`'s seeds and `mutations` seeded mutations of them through `body`
/// (times `PALPATE_FUZZ_SCALE`, default 1, for a longer run without libFuzzer).
fn replay(target: &'static str, body: fn(&[u8]), mutations: usize) {
    let scale: usize = std::env::var("PALPATE_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mutations = mutations * scale;
    let seeds = seeds(target);
    let max_len = 2 * seeds.iter().map(|s| s.1.len()).max().unwrap_or(0) + 256;
    let start = Instant::now();
    let mut failures = Vec::new();
    for (name, data) in &seeds {
        failures.extend(run_one(target, body, data, name));
    }
    // The seed: the target's name, so that each target gets its own sequence.
    let seed = target
        .bytes()
        .fold(29u64, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..mutations {
        let (input, how) = mutation(&mut rng, &seeds, max_len);
        failures.extend(run_one(
            target,
            body,
            &input,
            &format!("mutation {i}: {how}"),
        ));
    }
    eprintln!(
        "{target}: {} seeds and {mutations} mutations in {:.2} s",
        seeds.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{target}: {} failing inputs:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn log_records() {
    replay("log_records", targets::log_records, 600);
}

#[test]
fn step_inputs() {
    replay("step_inputs", targets::step_inputs, 3000);
}

#[test]
fn mcap_records() {
    replay("mcap_records", targets::mcap_records, 600);
}

#[test]
fn ros1_records() {
    replay("ros1_records", targets::ros1_records, 600);
}

#[test]
fn cdr_decode() {
    replay("cdr_decode", targets::cdr_decode, 3000);
}

#[test]
fn ply_mesh() {
    replay("ply_mesh", inputs::ply_mesh, 3000);
}

#[test]
fn stl_mesh() {
    replay("stl_mesh", inputs::stl_mesh, 3000);
}

#[test]
fn obj_mesh() {
    replay("obj_mesh", inputs::obj_mesh, 3000);
}

#[test]
fn robot_file() {
    replay("robot_file", inputs::robot_file, 1500);
}

#[test]
fn run_config() {
    replay("run_config", inputs::run_config, 1000);
}

#[test]
fn recon_cloud() {
    replay("recon_cloud", inputs::recon_cloud, 300);
}

/// The harness fails an input that panics or allocates more than the limit at once, and
/// passes one that does neither.
#[test]
fn harness_catches_panics_and_large_allocations() {
    fn panics(data: &[u8]) {
        assert!(data.len() < 3, "long input");
    }
    fn allocates(data: &[u8]) {
        let v = vec![data.first().copied().unwrap_or(1); ALLOCATION_LIMIT + 1];
        assert!(v.len() > ALLOCATION_LIMIT);
    }
    fn fine(data: &[u8]) {
        let v = vec![0u8; ALLOCATION_LIMIT];
        assert!(v.len() >= data.len());
    }
    let why = run_one("harness", panics, b"abcd", "a").unwrap_or_default();
    assert!(why.contains("panicked: long input"), "{why}");
    let why = run_one("harness", allocates, b"x", "b").unwrap_or_default();
    assert!(
        why.contains(&format!("allocated {} bytes", ALLOCATION_LIMIT + 1)),
        "{why}"
    );
    assert_eq!(run_one("harness", fine, b"abcd", "c"), None);
    assert_eq!(run_one("harness", panics, b"ab", "d"), None);
}

/// The mutations are deterministic: the same target name gives the same inputs.
#[test]
fn mutations_are_seeded() {
    let seeds = vec![("a".to_string(), b"ply\nformat ascii 1.0\n".to_vec())];
    let run = || {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        (0..50)
            .map(|_| mutation(&mut rng, &seeds, 100))
            .collect::<Vec<_>>()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert!(a.iter().any(|(m, _)| m != &seeds[0].1));
    assert!(a.iter().all(|(m, _)| m.len() <= 100));
}

/// Writes the seeds of palpate's own formats into `fuzz/seeds` (run by hand with
/// `--ignored` after a format changes; the files are committed).
#[test]
#[ignore = "writes fuzz/seeds"]
fn write_seeds() {
    use palpate::log::{ContactRecord, LogWriter, ReplayFrame, RunFooter, RunHeader, StepFrame};
    use palpate::model::TriMesh;
    use palpate::recon::io::{ply, stl};
    use palpate::recon::PointCloud;
    use palpate::robot::RobotFile;
    use palpate::scenario::RunConfig;

    let put = |target: &str, name: &str, data: &[u8]| {
        let dir = seed_dir(target);
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        std::fs::write(dir.join(name), data).unwrap_or_else(|e| panic!("{e}"));
    };
    let ok = |r: Result<(), palpate::recon::ReconError>| r.unwrap_or_else(|e| panic!("{e}"));

    // Run logs and step messages: a few steps with contacts, written by palpate's writer
    // with small chunks (several chunks, message indexes, a summary and a footer).
    let header = RunHeader {
        program: "palpate".into(),
        version: palpate::VERSION.into(),
        scenario: "exp1".into(),
        controller: "multi-contact".into(),
        hand: "allegro".into(),
        object: "sphere".into(),
        seed: 3,
        dt: 0.001,
        duration: 0.02,
        options_toml: RunConfig::preset("exp1").to_toml(),
        robot_json: "{}".into(),
        model_xml: "<mujoco/>".into(),
        task_json: "{}".into(),
        object_pos: [0.5, 0.0, 0.1],
        object_quat: [1.0, 0.0, 0.0, 0.0],
    };
    let frame = |i: u64| StepFrame {
        step: i,
        t: i as f64 * 0.001,
        q: (0..7).map(|j| 0.1 * j as f64 + 1e-3 * i as f64).collect(),
        qd: vec![0.01; 7],
        tau: vec![-0.5; 7],
        tau_c: vec![0.25; 7],
        contacts: (0..(i % 3) as usize)
            .map(|k| ContactRecord {
                link: k + 3,
                link_name: format!("link_{k}"),
                pos: [0.5 + 0.01 * k as f64, 0.02, 0.1 + 1e-4 * i as f64],
                normal: [0.0, -1.0, 0.0],
                force: 0.4 + 0.1 * k as f64,
                desired: k == 0,
            })
            .collect(),
        c_and_d: vec![0],
        k: vec![1, 2],
        object_pos: [0.5, 0.0, 0.1],
        object_quat: [1.0, 0.0, 0.0, 0.0],
        ..StepFrame::default()
    };
    let opts = palpate::log::WriterOptions {
        chunk_size: 4096,
        ..palpate::log::WriterOptions::default()
    };
    let mut w = LogWriter::new(
        std::io::Cursor::new(Vec::new()),
        "seed.mcap",
        &header,
        &[],
        opts,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    for i in 0..12 {
        w.write_step(&frame(i)).unwrap_or_else(|e| panic!("{e}"));
        if i % 5 == 0 {
            w.write_replay(&ReplayFrame {
                step: i,
                t: i as f64 * 0.001,
                tau_logged: vec![0.5; 7],
                tau_replayed: vec![0.5; 7],
                tau_diff: vec![0.0; 7],
            })
            .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    w.write_footer(&RunFooter {
        steps: 12,
        sim_time_s: 0.012,
        wall_time_s: 0.5,
        warnings: 0,
        completed: true,
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let (_, cursor) = w.finish_into_inner().unwrap_or_else(|e| panic!("{e}"));
    let log_bytes = cursor.into_inner();
    put("log_records", "small.mcap", &log_bytes);
    put(
        "log_records",
        "truncated.mcap",
        &log_bytes[..log_bytes.len() * 2 / 3],
    );
    let mut steps = Vec::new();
    for i in [0, 4, 5, 11] {
        let mut m = Vec::new();
        palpate::log::proto::encode_step(&frame(i), &mut m);
        steps.extend_from_slice(&(m.len() as u16).to_le_bytes());
        steps.extend_from_slice(&m);
    }
    put("step_inputs", "four_steps.bin", &steps);
    let mut one = Vec::new();
    palpate::log::proto::encode_step(&frame(2), &mut one);
    let mut single = (one.len() as u16).to_le_bytes().to_vec();
    single.extend_from_slice(&one);
    put("step_inputs", "one_step.bin", &single);

    // Meshes: a tetrahedron and a cube in every writer's encoding, and hand-written files
    // with what palpate does not write (big-endian, other scalar types, polygons, extra
    // elements and properties, OBJ's texture and normal indices, ASCII STL).
    let tetra = TriMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [0.05, 0.0, 0.0],
            [0.0, 0.04, 0.0],
            [0.0, 0.0, 0.03],
        ],
        faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    };
    let cube = TriMesh::box_grid([0.02, 0.03, 0.01], [1, 1, 1]);
    for (name, m) in [("tetra", &tetra), ("cube", &cube)] {
        for (fmt, suffix) in [
            (ply::PlyFormat::Ascii, "ascii"),
            (ply::PlyFormat::BinaryLittleEndian, "binary"),
        ] {
            let mut b = Vec::new();
            ok(ply::write_mesh(&mut b, m, fmt));
            put("ply_mesh", &format!("{name}_{suffix}.ply"), &b);
        }
        let mut b = Vec::new();
        ok(stl::write_binary(&mut b, m));
        put("stl_mesh", &format!("{name}_binary.stl"), &b);
        let mut b = Vec::new();
        ok(palpate::recon::io::obj::write_mesh(&mut b, m));
        put("obj_mesh", &format!("{name}.obj"), &b);
    }
    let cloud = PointCloud {
        points: tetra.vertices.clone(),
        normals: Some(vec![[0.0, 0.0, -1.0]; 4]),
        times: Some(vec![0.0, 0.5, 1.0, 1.5]),
    };
    let mut b = Vec::new();
    ok(ply::write_cloud(
        &mut b,
        &cloud,
        ply::PlyFormat::BinaryLittleEndian,
    ));
    put("ply_mesh", "cloud_binary.ply", &b);
    let mut b = Vec::new();
    ok(ply::write_cloud(&mut b, &cloud, ply::PlyFormat::Ascii));
    put("ply_mesh", "cloud_ascii.ply", &b);
    let mut big = b"ply\r\nformat binary_big_endian 1.0\r\ncomment hand-written\r\nobj_info x\r\n\
element vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n\
property uchar red\r\nelement face 2\r\nproperty list uchar int vertex_index\r\n\
property short flags\r\nelement edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n\
end_header\r\n"
        .to_vec();
    for (p, red) in [
        ([0f32, 0., 0.], 1u8),
        ([1., 0., 0.], 2),
        ([1., 1., 0.], 3),
        ([0., 1., 0.5], 4),
    ] {
        for c in p {
            big.extend_from_slice(&c.to_be_bytes());
        }
        big.push(red);
    }
    big.push(4);
    for k in [0i32, 1, 2, 3] {
        big.extend_from_slice(&k.to_be_bytes());
    }
    big.extend_from_slice(&7i16.to_be_bytes());
    big.push(3);
    for k in [0i32, 2, 3] {
        big.extend_from_slice(&k.to_be_bytes());
    }
    big.extend_from_slice(&(-1i16).to_be_bytes());
    big.extend_from_slice(&0i32.to_be_bytes());
    big.extend_from_slice(&1i32.to_be_bytes());
    put("ply_mesh", "quads_big_endian.ply", &big);
    put(
        "ply_mesh",
        "typed_ascii.ply",
        b"ply\nformat ascii 1.0\nelement vertex 5\nproperty double x\nproperty double y\n\
property double z\nproperty int8 a\nproperty uint16 b\nproperty float32 nx\nproperty float32 ny\n\
property float32 nz\nproperty float64 time\nelement face 2\nproperty list uint8 uint32 vertex_indices\n\
end_header\n0 0 0 -1 7 0 0 1 0.5\n1 0 0 2 8 0 0 1 0.25\n1 1 0 3 9 0 0 1 1e-3\n0 1 0 4 10 0 0 1 2\n\
0.5 0.5 1 5 11 0 1 0 3\n5 0 1 2 3 4\n3 4 3 2\n",
    );
    put(
        "stl_mesh",
        "tetra_ascii.stl",
        b"solid tetra\n facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 0.04 0\n\
   vertex 0.05 0 0\n  endloop\n endfacet\n facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n\
   vertex 0.05 0 0\n   vertex 0 0 0.03\n  endloop\n endfacet\n facet normal -1 0 0\n  outer loop\n\
   vertex 0 0 0\n   vertex 0 0 0.03\n   vertex 0 0.04 0\n  endloop\n endfacet\n\
 facet normal 0.5 0.6 0.7\n  outer loop\n   vertex 0.05 0 0\n   vertex 0 0.04 0\n\
   vertex 0 0 3e-2\n  endloop\n endfacet\nendsolid tetra\n",
    );
    put(
        "obj_mesh",
        "variants.obj",
        b"# a square and a triangle\nmtllib x.mtl\no square\nv 0 0 0\nv 1 0 0 1.0\nv 1 1 0\n\
v 0 1 0\nvt 0 0\nvn 0 0 1\ng g1\nusemtl m\ns off\nf 1/1/1 2/1/1 3//1 4\nf -4 -2 -1\n\
v 0.5 0.5 1 # apex\nf 1 2 5\nl 1 2\n",
    );

    // Robot files: the built-in one, and one with torque limits, a second tactile topic and
    // a hand model given by name.
    let builtin = RobotFile::allegro_kuka();
    put(
        "robot_file",
        "allegro_kuka.toml",
        builtin.to_toml().as_bytes(),
    );
    let mut custom = builtin.clone();
    custom.name = "lab".into();
    custom.rate_hz = 500.0;
    custom.devices[0].torque_limits = vec![100.0; custom.devices[0].joints.len()];
    custom.devices[1].gravity_compensated = true;
    if let Some(t) = custom.tactile.first().cloned() {
        let mut second = t;
        second.topic = "/second_skin".into();
        second.threshold = 0.5;
        second.links.truncate(2);
        custom.tactile.push(second);
    }
    put(
        "robot_file",
        "limits_and_two_skins.toml",
        custom.to_toml().as_bytes(),
    );

    // Options: each scenario's preset as a run logs it, a small `--config` file, and a
    // `--set` line over one.
    for s in ["exp1", "exp2", "exp4"] {
        put(
            "run_config",
            &format!("{s}.toml"),
            RunConfig::preset(s).to_toml().as_bytes(),
        );
    }
    put(
        "run_config",
        "partial.toml",
        b"# a user's --config file\n[control]\ncontact_force = 0.8\n\n[exploration]\nkp = 50.0\n\n\
[skin]\nthreshold = 0.05\n\n[log]\ncompression_level = 3\n",
    );
    put(
        "run_config",
        "set_line.toml",
        b"control.contact_force=0.9\n[exp1]\n\n[safety]\n",
    );

    // Recon clouds (see `inputs::recon_cloud`): a sphere, a plane, a line and one point
    // repeated, with various option bytes.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cloud_bytes = |flags: u8, contacts: &[([f64; 3], [f64; 3])]| {
        let mut b = vec![flags];
        for (p, n) in contacts {
            for x in p.iter().chain(n) {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        assert_eq!(b.len(), 1 + inputs::CONTACT_BYTES * contacts.len());
        b
    };
    let sphere: Vec<([f64; 3], [f64; 3])> = (0..48)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 48.0;
            let r = (1.0 - z * z).sqrt();
            let phi = 2.399963 * i as f64;
            let u = [r * phi.cos(), r * phi.sin(), z];
            (
                [0.1 + 0.03 * u[0], -0.05 + 0.03 * u[1], 0.2 + 0.03 * u[2]],
                u.map(|c| -c),
            )
        })
        .collect();
    put("recon_cloud", "sphere_world.bin", &cloud_bytes(32, &sphere));
    put(
        "recon_cloud",
        "sphere_posed_depth5.bin",
        &cloud_bytes(1 | 4, &sphere),
    );
    put(
        "recon_cloud",
        "sphere_moving_watertight.bin",
        &cloud_bytes(2 | 4 | 8, &sphere),
    );
    let plane: Vec<([f64; 3], [f64; 3])> = (0..30)
        .map(|_| {
            (
                [rng.gen_range(0.0..0.04), rng.gen_range(0.0..0.03), 0.1],
                [0.0, 0.0, -1.0],
            )
        })
        .collect();
    put("recon_cloud", "plane.bin", &cloud_bytes(16, &plane));
    let line: Vec<([f64; 3], [f64; 3])> = (0..20)
        .map(|i| ([0.002 * i as f64, 0.0, 0.0], [0.0, 1.0, 0.0]))
        .collect();
    put("recon_cloud", "line.bin", &cloud_bytes(1, &line));
    put(
        "recon_cloud",
        "repeated.bin",
        &cloud_bytes(16, &[([0.01, 0.02, 0.03], [0.0, 0.0, 1.0]); 15]),
    );
}
