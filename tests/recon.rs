//! Tactile reconstruction from logs: the golden Exp 1 log's cloud lies on the object in its
//! frame, `palpate recon` and `palpate object export` as a user runs them (JSON keys, files
//! that load back), a moving object that still gives one shape, and bad input (no contacts,
//! too few points, missing or corrupt truth) as one-line errors.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use palpate::log::{ContactRecord, LogReader, LogWriter, RunFooter, StepFrame, WriterOptions};
use palpate::model::builtin_object;
use palpate::recon::io::{read_cloud_file, read_mesh_file};
use palpate::recon::{cloud_from_log, points_to_mesh_distances, CloudFrame, LogCloudError};
use serde_json::Value;

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/golden/exp1.mcap")
}

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

/// A failure reported as one `error:` line containing every string of `names`.
fn assert_error(out: &Output, names: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        !out.status.success() && out.status.code().is_some(),
        "{err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for n in names {
        assert!(
            lines[0].to_lowercase().contains(&n.to_lowercase()),
            "`{n}` not in: {err}"
        );
    }
}

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_golden_cloud_lies_on_the_object_in_its_frame() {
    let log = cloud_from_log(&golden()).unwrap();
    assert_eq!(log.frame, CloudFrame::Object);
    assert_eq!(log.header.object, "spheres");
    assert!(log.damage.is_none());
    let n = log.cloud.len();
    assert!(n > 1000, "{n} points");
    assert_eq!(log.cloud.normals.as_ref().map(Vec::len), Some(n));
    let times = log.cloud.times.clone().unwrap();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let truth = builtin_object("spheres").unwrap().truth_mesh();
    let d = points_to_mesh_distances(&log.cloud.points, &truth).unwrap();
    let mut sorted = d.clone();
    sorted.sort_by(f64::total_cmp);
    // Contacts are on the skin, pressed a little into the object: within a few mm.
    let median = sorted[n / 2];
    let p95 = sorted[n * 95 / 100];
    assert!(median < 0.003, "median distance {median}");
    assert!(p95 < 0.006, "95th percentile {p95}");
    // In the world frame they would be far from the object-frame mesh.
    let mut reader = LogReader::open(golden()).unwrap();
    let first = reader.next_step().unwrap().unwrap();
    let offset = first.object_pos.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!(
        offset > 0.05,
        "the golden's object sits at the origin: {offset}"
    );
    // Normals point into the object: from the point towards the inside (the truth's
    // signed distance decreases along them).
    let spec = builtin_object("spheres").unwrap();
    let normals = log.cloud.normals.unwrap();
    let inward = log
        .cloud
        .points
        .iter()
        .zip(&normals)
        .filter(|(p, nrm)| {
            let q = [
                p[0] + 0.002 * nrm[0],
                p[1] + 0.002 * nrm[1],
                p[2] + 0.002 * nrm[2],
            ];
            spec.signed_distance(q) < spec.signed_distance(**p)
        })
        .count();
    assert!(inward as f64 > 0.9 * n as f64, "{inward} of {n} inward");
}

#[test]
fn recon_cli_reports_and_writes_files_that_load_back() {
    let dir = tempfile::tempdir().unwrap();
    let g = golden();
    let out = palpate(
        dir.path(),
        &[
            "recon",
            g.to_str().unwrap(),
            "--out",
            "mesh.ply",
            "--points",
            "cloud.ply",
            "--json",
            "--depth",
            "6",
            "--mcap-out",
            "scene.mcap",
        ],
    );
    let j = json_of(&out);
    // The Foxglove scene: the cloud, the mesh as one triangle list, the object's frame.
    let bytes = std::fs::read(dir.path().join("scene.mcap")).unwrap();
    let mut topics = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "protobuf");
        topics.insert(m.channel.topic.clone(), m.data.to_vec());
    }
    let names: Vec<&str> = topics.keys().map(String::as_str).collect();
    assert_eq!(names, ["/recon/cloud", "/recon/mesh", "/tf"]);
    use foxglove::messages::{FrameTransforms, PointCloud, SceneUpdate};
    use prost::Message;
    let mesh = SceneUpdate::decode(topics["/recon/mesh"].as_slice()).unwrap();
    let tri = &mesh.entities[0].triangles[0];
    assert_eq!(tri.indices.len() as u64, 3 * j["faces"].as_u64().unwrap());
    assert_eq!(tri.points.len() as u64, j["vertices"].as_u64().unwrap());
    let cloud = PointCloud::decode(topics["/recon/cloud"].as_slice()).unwrap();
    assert_eq!(cloud.frame_id, "object");
    assert_eq!(cloud.data.len() as u64, 12 * j["points"].as_u64().unwrap());
    let tf = FrameTransforms::decode(topics["/tf"].as_slice()).unwrap();
    assert_eq!(tf.transforms[0].child_frame_id, "object");
    for key in [
        "points",
        "vertices",
        "faces",
        "coverage",
        "chamfer_mm",
        "hausdorff_mm",
    ] {
        assert!(j.get(key).is_some(), "no `{key}` in {j}");
    }
    let cov = j["coverage"].as_f64().unwrap();
    assert!(cov > 0.0 && cov <= 1.0, "{cov}");
    let chamfer = j["chamfer_mm"].as_f64().unwrap();
    let hausdorff = j["hausdorff_mm"].as_f64().unwrap();
    assert!(
        chamfer.is_finite() && chamfer > 0.0 && chamfer <= hausdorff,
        "{j}"
    );
    let mesh = read_mesh_file(&dir.path().join("mesh.ply")).unwrap();
    assert_eq!(mesh.vertices.len() as u64, j["vertices"].as_u64().unwrap());
    assert_eq!(mesh.faces.len() as u64, j["faces"].as_u64().unwrap());
    let cloud = read_cloud_file(&dir.path().join("cloud.ply")).unwrap();
    assert_eq!(cloud.len() as u64, j["points"].as_u64().unwrap());
    assert!(cloud.times.is_some() && cloud.normals.is_some());

    // Same figures with the truth given as a file (the exported object), and an OBJ mesh.
    let ex = palpate(
        dir.path(),
        &["object", "export", "spheres", "--out", "truth.stl"],
    );
    assert!(
        ex.status.success(),
        "{}",
        String::from_utf8_lossy(&ex.stderr)
    );
    let j2 = json_of(&palpate(
        dir.path(),
        &[
            "recon",
            g.to_str().unwrap(),
            "--out",
            "mesh.obj",
            "--json",
            "--depth",
            "6",
            "--truth",
            "truth.stl",
        ],
    ));
    assert_eq!(j2["vertices"], j["vertices"]);
    let c2 = j2["coverage"].as_f64().unwrap();
    assert!((c2 - cov).abs() < 1e-9, "{c2} vs {cov}");
    assert!(read_mesh_file(&dir.path().join("mesh.obj")).is_ok());
    // Text output names the figures.
    let text = palpate(
        dir.path(),
        &[
            "recon",
            g.to_str().unwrap(),
            "--out",
            "m.stl",
            "--depth",
            "5",
        ],
    );
    assert!(text.status.success());
    let t = String::from_utf8_lossy(&text.stdout);
    assert!(
        t.contains("coverage") && t.contains("Chamfer") && t.contains("Hausdorff"),
        "{t}"
    );
}

#[test]
fn object_export_round_trips_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let truth = builtin_object("sphere").unwrap().truth_mesh();
    for ext in ["stl", "obj", "ply"] {
        let name = format!("sphere.{ext}");
        let out = palpate(dir.path(), &["object", "export", "sphere", "--out", &name]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let m = read_mesh_file(&dir.path().join(&name)).unwrap();
        assert_eq!(m.faces.len(), truth.faces.len(), "{ext}");
        assert!(
            (m.area() - truth.area()).abs() < 1e-4 * truth.area(),
            "{ext}"
        );
    }
    // Placed as in the golden log: moved by the header's object position.
    let g = golden();
    let out = palpate(
        dir.path(),
        &[
            "object",
            "export",
            "spheres",
            "--out",
            "w.ply",
            "--world",
            g.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let w = read_mesh_file(&dir.path().join("w.ply")).unwrap();
    let o = builtin_object("spheres").unwrap().truth_mesh();
    let header = LogReader::open(&g).unwrap().header().clone();
    let q = header.object_quat;
    let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    assert_eq!(w.vertices.len(), o.vertices.len());
    for (wv, ov) in w.vertices.iter().zip(&o.vertices).step_by(97) {
        let e = rot * nalgebra::Vector3::new(ov[0], ov[1], ov[2])
            + nalgebra::Vector3::from(header.object_pos);
        for k in 0..3 {
            assert!((wv[k] - e[k]).abs() < 1e-9, "{wv:?} vs {e:?}");
        }
    }
    assert!(
        header.object_pos.iter().any(|c| c.abs() > 0.01),
        "{:?}",
        header.object_pos
    );
    assert_error(
        &palpate(
            dir.path(),
            &["object", "export", "teapot", "--out", "t.stl"],
        ),
        &["teapot", "spheres", "mailbox"],
    );
    assert_error(
        &palpate(
            dir.path(),
            &["object", "export", "sphere", "--out", "t.xyz"],
        ),
        &["t.xyz"],
    );
}

fn header(object: &str) -> palpate::log::RunHeader {
    let mut h = LogReader::open(golden()).unwrap().header().clone();
    h.object = object.to_string();
    h.scenario = "hardware".into();
    h
}

fn write_log(path: &Path, h: &palpate::log::RunHeader, steps: &[StepFrame]) {
    let mut w = LogWriter::create(path, h, &[], WriterOptions::default()).unwrap();
    for s in steps {
        w.write_step(s).unwrap();
    }
    w.write_footer(&RunFooter {
        steps: steps.len() as u64,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        warnings: 0,
        completed: true,
    })
    .unwrap();
    w.finish().unwrap();
}

fn contact(pos: [f64; 3], normal: [f64; 3]) -> ContactRecord {
    ContactRecord {
        link: 0,
        link_name: "link".into(),
        pos,
        normal,
        force: 0.5,
        desired: true,
    }
}

/// Points spread over a sphere of radius `r` (a Fibonacci lattice), deterministic.
fn sphere_points(n: usize, r: f64) -> Vec<[f64; 3]> {
    let golden_angle = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let a = golden_angle * i as f64;
            [r * rho * a.cos(), r * rho * a.sin(), r * z]
        })
        .collect()
}

#[test]
fn a_moving_object_still_gives_one_shape() {
    use nalgebra::{UnitQuaternion, Vector3};
    let dir = tempfile::tempdir().unwrap();
    let r = 0.07; // the built-in `sphere`
    let pts = sphere_points(3000, r);
    let mut steps = Vec::new();
    for (i, chunk) in pts.chunks(3).enumerate() {
        let t = i as f64 * 0.01;
        // The object drifts and spins: 0.3 m and several turns over the log.
        let rot = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0)),
            0.02 * i as f64,
        );
        let trans = Vector3::new(0.3 + 0.0003 * i as f64, -0.1, 0.2 + 0.0001 * i as f64);
        let contacts = chunk
            .iter()
            .map(|p| {
                let po = Vector3::new(p[0], p[1], p[2]);
                let w = rot * po + trans;
                let n = rot * (-po / r);
                contact([w.x, w.y, w.z], [n.x, n.y, n.z])
            })
            .collect();
        let q = rot.quaternion();
        steps.push(StepFrame {
            step: i as u64,
            t,
            contacts,
            object_pos: [trans.x, trans.y, trans.z],
            object_quat: [q.w, q.i, q.j, q.k],
            ..StepFrame::default()
        });
    }
    let path = dir.path().join("moving.mcap");
    write_log(&path, &header("sphere"), &steps);
    let log = cloud_from_log(&path).unwrap();
    assert_eq!(log.frame, CloudFrame::Object);
    assert_eq!(log.cloud.len(), pts.len());
    for (a, b) in log.cloud.points.iter().zip(&pts) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-9, "{a:?} vs {b:?}");
        }
    }
    // And `palpate recon` closes a sphere on it: full coverage, sub-millimetre Chamfer.
    let j = json_of(&palpate(
        dir.path(),
        &[
            "recon",
            "moving.mcap",
            "--out",
            "m.ply",
            "--json",
            "--watertight",
            "--depth",
            "6",
        ],
    ));
    assert!(j["coverage"].as_f64().unwrap() > 0.99, "{j}");
    assert!(j["chamfer_mm"].as_f64().unwrap() < 1.0, "{j}");
}

/// Issue 29: `palpate recon` panicked ("index out of bounds: the len is 50 but the index is
/// 55" in the multigrid solve) on logs whose contacts lie close to one plane normal to z: a
/// patch 6 × 4 cm wide and 4 mm deep here, explored from above. Every depth now gives a
/// surface through the contacts.
#[test]
fn a_flat_patch_of_contacts_reconstructs_at_every_depth() {
    let dir = tempfile::tempdir().unwrap();
    let (nx, ny) = (60, 40);
    let steps: Vec<StepFrame> = (0..nx * ny)
        .map(|i| {
            let (x, y) = ((i % nx) as f64 * 1e-3 - 0.03, (i / nx) as f64 * 1e-3 - 0.02);
            let z = 0.07 - 0.002 * (1.0 - (x * x + y * y) / 0.0013);
            StepFrame {
                step: i as u64,
                t: i as f64 * 0.01,
                contacts: vec![contact([x, y, z], [0.0, 0.0, -1.0])],
                object_quat: [1.0, 0.0, 0.0, 0.0],
                ..StepFrame::default()
            }
        })
        .collect();
    write_log(&dir.path().join("flat.mcap"), &header("sphere"), &steps);
    let cloud = cloud_from_log(&dir.path().join("flat.mcap")).unwrap().cloud;
    for depth in ["5", "7", "9"] {
        let out = palpate(
            dir.path(),
            &[
                "recon",
                "flat.mcap",
                "--out",
                "m.ply",
                "--json",
                "--depth",
                depth,
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "depth {depth}: {err}");
        let j = json_of(&out);
        assert!(j["faces"].as_u64().unwrap() > 100, "{j}");
        let mesh = read_mesh_file(&dir.path().join("m.ply")).unwrap();
        let d = points_to_mesh_distances(&cloud.points, &mesh).unwrap();
        let far = d.iter().copied().fold(0.0, f64::max);
        assert!(far < 2e-3, "depth {depth}: a contact {far} m from the mesh");
    }
}

#[test]
fn bad_input_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    // No contacts.
    let empty: Vec<StepFrame> = (0..20)
        .map(|i| StepFrame {
            step: i,
            t: i as f64 * 0.001,
            ..StepFrame::default()
        })
        .collect();
    let path = dir.path().join("nocontact.mcap");
    write_log(&path, &header("spheres"), &empty);
    assert!(matches!(
        cloud_from_log(&path),
        Err(LogCloudError::NoContacts { steps: 20, .. })
    ));
    assert_error(
        &palpate(dir.path(), &["recon", "nocontact.mcap", "--out", "m.ply"]),
        &["nocontact.mcap", "no tactile contact"],
    );
    // Too few points.
    let few: Vec<StepFrame> = sphere_points(5, 0.07)
        .into_iter()
        .enumerate()
        .map(|(i, p)| StepFrame {
            step: i as u64,
            t: i as f64 * 0.001,
            contacts: vec![contact(p, [0.0, 0.0, -1.0])],
            object_quat: [1.0, 0.0, 0.0, 0.0],
            ..StepFrame::default()
        })
        .collect();
    write_log(&dir.path().join("few.mcap"), &header("sphere"), &few);
    assert_error(
        &palpate(dir.path(), &["recon", "few.mcap", "--out", "m.ply"]),
        &["few.mcap", "too few points"],
    );
    assert!(!dir.path().join("m.ply").exists());
    let g = golden();
    let g = g.to_str().unwrap();
    // Missing and corrupt truth files.
    assert_error(
        &palpate(
            dir.path(),
            &["recon", g, "--out", "m.ply", "--truth", "missing.stl"],
        ),
        &["ground-truth", "missing.stl"],
    );
    std::fs::write(
        dir.path().join("bad.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 99\n",
    )
    .unwrap();
    assert_error(
        &palpate(
            dir.path(),
            &["recon", g, "--out", "m.ply", "--truth", "bad.ply"],
        ),
        &["ground-truth", "bad.ply"],
    );
    // A missing log, an unknown output format, a bad coverage distance.
    assert_error(
        &palpate(dir.path(), &["recon", "missing.mcap", "--out", "m.ply"]),
        &["missing.mcap"],
    );
    assert_error(
        &palpate(dir.path(), &["recon", g, "--out", "m.xyz"]),
        &["m.xyz"],
    );
    assert_error(
        &palpate(
            dir.path(),
            &["recon", g, "--out", "m.ply", "--coverage-mm=0"],
        ),
        &["coverage-mm"],
    );
}

#[test]
fn cloud_figures_render_from_the_golden_log() {
    let dir = tempfile::tempdir().unwrap();
    let g = golden();
    let g = g.to_str().unwrap();
    for (fig, out) in [
        ("coverage", "c.svg"),
        ("fig11", "f11.png"),
        ("fig4", "f4.svg"),
    ] {
        let o = palpate(dir.path(), &["figure", fig, g, "--out", out]);
        assert!(
            o.status.success(),
            "{fig}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let bytes = std::fs::read(dir.path().join(out)).unwrap();
        assert!(bytes.len() > 5000, "{fig}: {} bytes", bytes.len());
    }
    let svg = std::fs::read_to_string(dir.path().join("c.svg")).unwrap();
    assert!(
        svg.contains("Coverage") && svg.contains("seed"),
        "coverage figure text"
    );
    // One run only for the cloud views.
    assert_error(
        &palpate(dir.path(), &["figure", "fig11", g, g, "--out", "x.png"]),
        &["fig11", "exactly 1"],
    );
}
