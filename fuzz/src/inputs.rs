//! The bodies of the fuzz targets of palpate's own input files: the mesh readers (PLY, STL,
//! OBJ, then the repair a user mesh object goes through), the robot file, the run
//! configuration (`--config FILE`, `--set`, a log header's options) and the recon pipeline
//! on a tactile cloud. Plain functions of the input bytes, on palpate itself: the fuzz crate
//! builds them with its `palpate` feature (`fuzz_targets/*.rs`), the replay under
//! `cargo test` (`tests/fuzz.rs`) includes this file by path. Errors are fine; panics,
//! broken round trips and huge allocations are what the targets look for.
use std::path::Path;

use palpate::log::{ContactRecord, RunHeader, StepFrame};
use palpate::model::mesh_repair::repair_mesh;
use palpate::model::{MeshLimits, TriMesh};
use palpate::recon::io::{decode_mesh, encode_mesh, ply, MeshFormat};
use palpate::recon::{
    evaluate, place_truth, reconstruct, truth_for, CoverageOptions, DistanceOptions,
    LogCloudBuilder, TruthSource,
};
use palpate::robot::RobotFile;
use palpate::scenario::RunConfig;

/// Decodes `data` as a mesh in `format`; an accepted mesh is repaired as a user object's
/// (at scale 1 and at 0.001, as `--object-scale` allows), and, when its indices and
/// coordinates are valid, written in the same format and read back: the same mesh (PLY
/// and OBJ print coordinates exactly), the same triangles (STL, single precision).
fn mesh_file(data: &[u8], format: MeshFormat) {
    let Ok(mesh) = decode_mesh(data, format) else {
        return;
    };
    for scale in [1.0, 0.001] {
        let mut scaled = mesh.clone();
        for p in &mut scaled.vertices {
            *p = p.map(|x| x * scale);
        }
        if let Ok((repaired, _)) = repair_mesh(&scaled, &MeshLimits::default()) {
            assert!(repaired.faces.len() <= scaled.faces.len());
            assert!(repaired
                .faces
                .iter()
                .all(|f| f.iter().all(|&k| (k as usize) < repaired.vertices.len())));
        }
    }
    let Ok(bytes) = encode_mesh(&mesh, format) else {
        return;
    };
    let back = decode_mesh(&bytes, format)
        .unwrap_or_else(|e| panic!("{format:?}: a written mesh does not read back: {e}"));
    match format {
        MeshFormat::Stl => {
            let single = |m: &TriMesh| -> Vec<[[u32; 3]; 3]> {
                (0..m.faces.len())
                    .map(|i| m.triangle(i).map(|p| p.map(|x| (x as f32).to_bits())))
                    .collect()
            };
            assert_eq!(single(&back), single(&mesh), "STL round trip");
        }
        _ => assert_eq!(back, mesh, "{format:?} round trip"),
    }
}

/// `ply_mesh`: a PLY file as a mesh (see `mesh_file`) and as a point cloud (`palpate recon
/// --points` writes clouds as PLY), whose validation must not panic.
pub fn ply_mesh(data: &[u8]) {
    mesh_file(data, MeshFormat::Ply);
    if let Ok(p) = ply::read(data) {
        let _ = p.into_cloud().validate();
    }
}

/// `stl_mesh`: an STL file, binary or ASCII, as a mesh (see `mesh_file`).
pub fn stl_mesh(data: &[u8]) {
    mesh_file(data, MeshFormat::Stl);
}

/// `obj_mesh`: an OBJ file as a mesh (see `mesh_file`).
pub fn obj_mesh(data: &[u8]) {
    mesh_file(data, MeshFormat::Obj);
}

/// `robot_file`: a robot file (`--robot FILE`) parsed and checked against the model; an
/// accepted one must write and read back to the same text and check again, and its tactile
/// patches must encode a contact into, and decode from, readings of their topic's length.
pub fn robot_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(file) = RobotFile::from_toml(text, "fuzz.toml") else {
        return;
    };
    let Ok(robot) = file.resolve("fuzz.toml") else {
        return;
    };
    let written = file.to_toml();
    let again = RobotFile::from_toml(&written, "again.toml")
        .unwrap_or_else(|e| panic!("a written robot file does not read back: {e}\n{written}"));
    assert_eq!(again.to_toml(), written, "robot file round trip");
    if let Err(e) = again.resolve("again.toml") {
        panic!("a written robot file no longer checks: {e}\n{written}");
    }
    let _ = robot.gravity_compensated();
    for map in &robot.file.tactile {
        // What the simulated robot publishes (`robot::tactile::taxels_from_contacts`).
        let mut data = vec![0.0; map.len()];
        for p in &map.links {
            p.encode(p.center, 1.0, &mut data);
        }
        for p in &map.links {
            let _ = p.decode(&data, map.threshold);
        }
    }
}

/// `run_config`: a `--config` file over a scenario's preset, a log header's
/// `options_toml`, and, when the first line is `key=value`, that line as a `--set` over
/// the rest. An accepted configuration is what a run logs: its TOML must read back (as a
/// log's options) to the same text.
pub fn run_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let round_trip = |cfg: &RunConfig| {
        let written = cfg.to_toml();
        let back = RunConfig::from_log_toml(&written).unwrap_or_else(|e| {
            panic!("a logged configuration does not read back: {e}\n{written}")
        });
        assert_eq!(back.to_toml(), written, "configuration round trip");
    };
    for scenario in ["exp1", "exp2"] {
        let base = RunConfig::preset(scenario);
        if let Ok(cfg) = RunConfig::from_toml_over(&base, text) {
            round_trip(&cfg);
            let _ = cfg.differences(&base);
        }
    }
    if let Ok(cfg) = RunConfig::from_log_toml(text) {
        round_trip(&cfg);
    }
    if let Some((first, rest)) = text.split_once('\n') {
        if let Some((k, v)) = first.split_once('=') {
            if let Ok(mut cfg) = RunConfig::from_toml(rest) {
                if cfg.set(k.trim(), v.trim()).is_ok() {
                    round_trip(&cfg);
                }
            }
        }
    }
}

/// Bytes of one contact in a `recon_cloud` input: position and normal, six f64 (LE).
pub const CONTACT_BYTES: usize = 48;

/// `recon_cloud`: what `palpate recon` does after reading a log, on a cloud of fuzzed
/// contacts. The first byte holds options: bit 0 the depth (4 or 5; deeper grids take
/// longer than a fuzz iteration should), bit 1 `--watertight`, bit 2 an object pose in the
/// header (else the cloud is in the world frame), bit 3 a second pose in every other step
/// (a moving object), bit 4 no voxel down-sampling, bit 5 the built-in truth's lookup.
/// The rest is contacts of `CONTACT_BYTES`, a step each. The cloud goes through
/// `LogCloudBuilder`, `reconstruct` and `evaluate` against a truth placed as a built-in
/// one: typed errors, or a valid mesh whose vertices are finite and a coverage in [0, 1].
pub fn recon_cloud(data: &[u8]) {
    let Some((&flags, rest)) = data.split_first() else {
        return;
    };
    let header = RunHeader {
        program: "palpate".into(),
        version: String::new(),
        scenario: "fuzz".into(),
        controller: String::new(),
        hand: String::new(),
        object: "sphere".into(),
        seed: 0,
        dt: 0.001,
        duration: 60.0,
        options_toml: String::new(),
        robot_json: String::new(),
        model_xml: String::new(),
        task_json: String::new(),
        object_pos: [0.1, -0.05, 0.2],
        object_quat: if flags & 4 != 0 {
            [0.9, 0.1, -0.3, 0.2]
        } else {
            [0.0; 4]
        },
    };
    let f64_at = |b: &[u8], i: usize| {
        let mut x = [0u8; 8];
        x.copy_from_slice(&b[8 * i..8 * i + 8]);
        f64::from_le_bytes(x)
    };
    let path = Path::new("fuzz.mcap");
    let mut builder = LogCloudBuilder::new(path, &header);
    for (i, c) in rest.chunks_exact(CONTACT_BYTES).enumerate() {
        let moving = flags & 8 != 0 && i % 2 == 1;
        let step = StepFrame {
            step: i as u64,
            t: i as f64 * 0.01,
            object_pos: if moving { [0.0, 0.1, 0.0] } else { [0.0; 3] },
            object_quat: if moving {
                [0.5, 0.5, 0.5, 0.5]
            } else {
                [0.0; 4]
            },
            contacts: vec![ContactRecord {
                link: 0,
                link_name: "l".into(),
                pos: [f64_at(c, 0), f64_at(c, 1), f64_at(c, 2)],
                normal: [f64_at(c, 3), f64_at(c, 4), f64_at(c, 5)],
                force: 0.5,
                desired: true,
            }],
            ..StepFrame::default()
        };
        if builder.add_step(&step).is_err() {
            return;
        }
    }
    let Ok(log) = builder.finish(header, None) else {
        return;
    };
    let mut opts = palpate::recon::recon_options_for_contacts();
    opts.poisson.depth = 4 + u32::from(flags & 1);
    opts.poisson.watertight = flags & 2 != 0;
    opts.voxel.enabled = flags & 16 == 0;
    let Ok(rec) = reconstruct(&log.cloud, &opts) else {
        return;
    };
    assert!(rec
        .mesh
        .vertices
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite())));
    assert!(rec
        .mesh
        .faces
        .iter()
        .all(|f| f.iter().all(|&k| (k as usize) < rec.mesh.vertices.len())));
    // The truth placed as `palpate recon` places a built-in one; a coarse box instead of
    // the sphere's 21 000 faces (distances to it dominated the target's time), and the
    // built-in lookup itself when bit 5 is set.
    if flags & 32 != 0 {
        let _ = truth_for(&log.header, log.frame, None);
    }
    let truth = place_truth(
        TriMesh::box_grid([0.03, 0.02, 0.025], [2, 1, 1]),
        None,
        &log.header,
        log.frame,
        TruthSource::Builtin("sphere".into()),
    );
    let cov = CoverageOptions {
        samples: 300,
        ..CoverageOptions::default()
    };
    let dist = DistanceOptions {
        samples: 300,
        seed: 0,
    };
    if let Ok(r) = evaluate(
        &log.cloud,
        &rec.mesh,
        log.frame,
        Some(&truth),
        log.header.duration,
        &cov,
        &dist,
    ) {
        if let Some(c) = r.coverage {
            assert!((0.0..=1.0).contains(&c), "coverage {c}");
        }
    }
}
