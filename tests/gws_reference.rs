//! The GWS against an independent reference: scipy's `ConvexHull` (Qhull, triangulated)
//! through the project's Python venv (`scripts/setup-python.sh`), with ε recomputed from
//! every simplex's own hyperplane (`tests/fixtures/gws_reference.py`). 200 seeded random
//! grasps of 4–16 contacts, 8 and 16 edges, among them near-coplanar contact sets,
//! axis-aligned box grasps (exactly coplanar wrenches) and clustered contacts (nearly
//! repeated wrenches), which are where merged facets go wrong: ε and volume within 1e-6
//! relative, and every ε the exact support of the facet normal reported with it; the Simox ε
//! (from the centroid of the hull's vertices) within 1e-6 of the same from Qhull's vertices.
//!
//! The seed can be changed with `GWS_REFERENCE_SEED` (default 2016).
use std::path::Path;
use std::process::Command;

use nalgebra::Vector3;
use palpate::metrics::gws::random::random_unit as unit;
use palpate::metrics::gws::{
    grasp_epsilon, grasp_wrench_space, primitive_wrenches, GraspContact, GwsConvention, GwsOptions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The four kinds of test grasp, by `kind % 4`: random contacts on a 5 cm sphere with
/// tilted normals; the same squashed to within 1e-7 of the equator plane (normals nearly
/// in it); contacts on the faces of a 4 cm cube with axis-aligned normals; pairs of
/// contacts 5 nm apart with nearly equal normals.
fn grasp(rng: &mut ChaCha8Rng, kind: usize, contacts: usize) -> Vec<GraspContact> {
    let mut out: Vec<GraspContact> = Vec::with_capacity(contacts);
    for c in 0..contacts {
        let contact = match kind % 4 {
            0 | 1 => {
                let (mut d, mut t) = (unit(rng), unit(rng));
                if kind % 4 == 1 {
                    d.z *= 1e-7;
                    t.z *= 1e-7;
                    d = d.normalize();
                }
                GraspContact {
                    position: (d * 0.05).into(),
                    normal: (-d + t * 0.4).into(),
                }
            }
            2 => {
                let axis = rng.gen_range(0..3);
                let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let mut p = [0.0; 3];
                for x in &mut p {
                    *x = rng.gen_range(-0.015..0.015);
                }
                p[axis] = 0.02 * sign;
                let mut n = [0.0; 3];
                n[axis] = -sign;
                GraspContact {
                    position: p,
                    normal: n,
                }
            }
            _ => {
                if c % 2 == 1 {
                    let prev = out[c - 1];
                    let jitter = unit(rng) * 5e-9;
                    GraspContact {
                        position: (Vector3::from(prev.position) + jitter).into(),
                        normal: (Vector3::from(prev.normal) + unit(rng) * 1e-6).into(),
                    }
                } else {
                    let d = unit(rng);
                    GraspContact {
                        position: (d * 0.05).into(),
                        normal: (-d + unit(rng) * 0.4).into(),
                    }
                }
            }
        };
        out.push(contact);
    }
    out
}

fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

fn support(w: &[[f64; 6]], u: &[f64; 6]) -> f64 {
    w.iter()
        .map(|x| dot6(x, u))
        .fold(f64::NEG_INFINITY, f64::max)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn two_hundred_grasps_match_scipy_triangulated_hulls() {
    let python = Path::new(ROOT).join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-python.sh first (`make test` does), which \
         creates .venv with the pinned scipy this test compares against",
        python.display()
    );
    let seed = std::env::var("GWS_REFERENCE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2016u64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cases = Vec::new();
    for i in 0..200 {
        let edges = if i % 2 == 0 { 8 } else { 16 };
        let contacts = rng.gen_range(4..=16);
        let mu = [0.3, 0.5, 0.8][i % 3];
        let opts = GwsOptions {
            mu,
            edges,
            ..GwsOptions::default()
        };
        let g = grasp(&mut rng, i / 2, contacts);
        let w = primitive_wrenches(&g, [0.0; 3], &opts).expect("valid grasp");
        cases.push((g, opts, w));
    }

    // The reference runs in Python while the Rust side computes.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("gws-reference-{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("wrenches.json");
    let output = dir.join("reference.json");
    let sets: Vec<&Vec<[f64; 6]>> = cases.iter().map(|c| &c.2).collect();
    std::fs::write(&input, serde_json::to_string(&sets).unwrap()).unwrap();
    let mut child = Command::new(&python)
        .arg(Path::new(ROOT).join("tests/fixtures/gws_reference.py"))
        .arg(&input)
        .arg(&output)
        .spawn()
        .expect("run the reference script");
    let started = std::time::Instant::now();
    let mut failures = Vec::new();
    let ours: Vec<_> = cases
        .iter()
        .enumerate()
        .filter_map(|(i, (g, opts, w))| {
            let r = match grasp_wrench_space(g, [0.0; 3], opts) {
                Ok(r) => r,
                Err(e) => {
                    failures.push(format!("grasp {i} (kind {}): {e}", (i / 2) % 4));
                    return None;
                }
            };
            let e = grasp_epsilon(g, [0.0; 3], opts).expect("ε when the volume worked");
            // ε is the same with or without the volume, and it is the exact support of
            // the facet normal it comes with.
            assert_eq!(e.epsilon, r.epsilon);
            assert_eq!(e.force_closure, r.force_closure);
            if let Some(u) = r.epsilon_direction {
                assert!((dot6(&u, &u) - 1.0).abs() < 1e-12);
                assert_eq!(support(w, &u), r.epsilon);
            }
            let simox = grasp_wrench_space(
                g,
                [0.0; 3],
                &GwsOptions {
                    convention: GwsConvention::Simox,
                    ..opts.clone()
                },
            )
            .expect("the simox ε when the volume worked");
            assert_eq!(
                (simox.volume, simox.force_closure),
                (r.volume, r.force_closure)
            );
            Some((i, r, simox.epsilon))
        })
        .collect();
    let ours_time = started.elapsed().as_secs_f64();
    assert!(failures.is_empty(), "{failures:#?}");
    let status = child.wait().expect("reference script ran");
    assert!(status.success(), "gws_reference.py failed: {status}");
    let reference: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
    assert_eq!(reference.len(), cases.len());

    let (mut closures, mut compared, mut worst_eps, mut worst_volume) = (0, 0, 0.0f64, 0.0f64);
    let mut worst_centroid = 0.0f64;
    for (i, r, centroid_eps) in &ours {
        let (i, reference) = (*i, &reference[*i]);
        let what = format!(
            "grasp {i} (kind {}, {} wrenches): {r:?} vs {reference}",
            (i / 2) % 4,
            r.wrenches
        );
        if reference["degenerate"].as_bool().unwrap() {
            assert!(r.note.is_some() && r.volume == 0.0, "{what}");
            continue;
        }
        assert!(r.note.is_none(), "{what}");
        compared += 1;
        let volume = reference["volume"].as_f64().unwrap();
        assert!(relative(r.volume, volume) <= 1e-6, "{what}");
        worst_volume = worst_volume.max(relative(r.volume, volume));
        let centroid = reference["centroid_epsilon"].as_f64().unwrap();
        assert!(
            relative(*centroid_eps, centroid) <= 1e-6,
            "{what}: simox ε {centroid_eps} vs {centroid}"
        );
        worst_centroid = worst_centroid.max(relative(*centroid_eps, centroid));
        assert_eq!(
            r.force_closure,
            reference["closure"].as_bool().unwrap(),
            "{what}"
        );
        if r.force_closure {
            closures += 1;
            let epsilon = reference["epsilon"].as_f64().unwrap();
            assert!(relative(r.epsilon, epsilon) <= 1e-6, "{what}");
            worst_eps = worst_eps.max(relative(r.epsilon, epsilon));
        }
    }
    eprintln!(
        "{compared} full-rank grasps compared ({closures} in force closure): worst relative \
         difference epsilon {worst_eps:.1e}, volume {worst_volume:.1e}, simox epsilon \
         {worst_centroid:.1e}; palpate {ours_time:.1} s"
    );
    assert!(compared >= 150 && closures >= 50, "{compared} {closures}");
}
