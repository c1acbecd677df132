//! The built-in concave objects (cups, `create`, `mailbox`): they load in MuJoCo, their
//! ground-truth meshes are closed with the right size, their convex collision pieces follow
//! the truth surface within 2 mm where a hand can touch it, the hollows are really empty,
//! and their surface sampling is deterministic.
use palpate::model::*;
use std::f64::consts::PI;

const IDENTITY: [f64; 4] = [1.0, 0.0, 0.0, 0.0];
const CUPS: [&str; 4] = ["cup1", "cup2", "cup3", "cup4"];
const NEW: [&str; 6] = ["cup1", "cup2", "cup3", "cup4", "create", "mailbox"];

fn obj(name: &str) -> ObjectSpec {
    builtin_object(name).unwrap()
}

fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn mesh_aabb(m: &TriMesh) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &m.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Whether some midpoint of two surface samples lies clearly outside the solid.
fn has_concavity(o: &ObjectSpec) -> bool {
    let s = o.sample_surface(400, 9);
    s.iter().enumerate().any(|(i, a)| {
        s[i + 1..].iter().any(|b| {
            let mid = add(a.pos, b.pos, 1.0).map(|x| x / 2.0);
            o.signed_distance(mid) > 0.005
        })
    })
}

#[test]
fn builtin_names_list_the_new_objects_and_each_resolves() {
    let names = builtin_object_names();
    for n in NEW {
        assert!(names.contains(&n), "{n} not listed");
        let o = obj(n);
        assert_eq!(o.name, n);
        assert!(o.surface.is_some() && !o.primitives.is_empty());
        assert!(o.mass > 0.0);
    }
    assert!(matches!(
        builtin_object("cup5"),
        Err(ModelError::UnknownObject { .. })
    ));
}

#[test]
fn every_new_object_loads_in_mujoco_with_one_geom_per_piece() {
    for n in NEW {
        let w = World::with_object(HandKind::Allegro, n, [0.7, 0.0, 0.0], IDENTITY).unwrap();
        let m = w.load().unwrap_or_else(|e| panic!("{n}: {e}"));
        let last = format!("object_geom{}", w.object.primitives.len() - 1);
        assert!(m
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, &last)
            .is_some());
    }
}

#[test]
fn truth_meshes_are_closed_outward_and_the_com_is_their_centroid() {
    for n in NEW {
        let o = obj(n);
        let m = o.truth_mesh();
        assert!(m.is_closed(), "{n}: truth mesh has cracks or flipped faces");
        assert!(m.signed_volume() > 0.0, "{n}: inward");
        let c = m.solid_centroid();
        let d = (0..3)
            .map(|k| (c[k] - o.com[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d < 5e-4, "{n}: com {:?} vs centroid {c:?}", o.com);
        let longest = (0..m.faces.len())
            .flat_map(|i| {
                let t = m.triangle(i);
                (0..3).map(move |k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
                })
            })
            .fold(0.0, f64::max);
        // Fans and star fills give diagonals up to about √2 + a bit of the edge bound.
        assert!(longest < 0.003 * 2.0, "{n}: edge {longest}");
    }
}

#[test]
fn cup1_is_a_cylinder_cup_with_the_analytic_areas_and_volume() {
    let o = obj("cup1");
    let m = o.truth_mesh();
    let (r, big, h, t) = (0.07, 0.075, 0.12, 0.005);
    let area = 2.0 * PI * r * (h - t)
        + 2.0 * PI * big * h
        + PI * (big * big - r * r)
        + PI * big * big
        + PI * r * r;
    assert!(rel(m.area(), area) < 1e-3, "area {} vs {area}", m.area());
    let vol = PI * big * big * h - PI * r * r * (h - t);
    assert!(rel(m.signed_volume(), vol) < 1e-3);
    let (lo, hi) = mesh_aabb(&m);
    for k in 0..2 {
        assert!((hi[k] - big).abs() < 1e-4 && (lo[k] + big).abs() < 1e-4);
    }
    assert!(lo[2].abs() < 1e-12 && (hi[2] - h).abs() < 1e-12);
    assert_eq!(o.rim_height(), Some(h));
    assert_eq!(o.floor_height(), Some(t));
    assert_eq!(o.inner_radius_at(0.06), Some(r));
    assert_eq!(o.inner_radius_at(0.002), None);
    assert_eq!(o.inner_radius_at(0.13), None);
    // The com of a thin cup lies below mid-height (the base adds mass low).
    assert!(o.com[2] > 0.03 && o.com[2] < 0.06 && o.com[0].abs() < 1e-4);
}

#[test]
fn cups_have_the_requested_sizes_and_profiles() {
    for n in CUPS {
        let o = obj(n);
        let c = *o.cup().unwrap();
        let h = o.rim_height().unwrap();
        assert!((0.10..=0.14).contains(&h), "{n}: height {h}");
        let rim = o.inner_radius_at(h).unwrap();
        assert!((0.06..=0.08).contains(&rim), "{n}: rim radius {rim}");
        assert!((c.wall - 0.005).abs() < 1e-12 && (c.base - 0.005).abs() < 1e-12);
        let (lo, hi) = mesh_aabb(&o.truth_mesh());
        assert!(lo[2].abs() < 1e-12 && (hi[2] - h).abs() < 1e-12);
        assert!(
            hi[0] > rim + 0.004 && hi[0] < rim + 0.02,
            "{n}: outer {hi:?}"
        );
        // The floor is flat and sized by the profile.
        let floor = o.inner_radius_at(c.base).unwrap();
        assert!(floor > 0.03, "{n}: floor radius {floor}");
    }
    let r = |n: &str, z: f64| obj(n).inner_radius_at(z).unwrap();
    // cup1 straight, cup2 wider at the top, cup3 rounded (concave profile: above the
    // chord), cup4 narrower in the middle than at both ends.
    assert!((r("cup1", 0.01) - r("cup1", 0.11)).abs() < 1e-12);
    assert!(r("cup2", 0.11) > r("cup2", 0.01) + 0.02);
    let (a, m, b) = (r("cup3", 0.01), r("cup3", 0.055), r("cup3", 0.1));
    assert!(m > (a + b) / 2.0 + 0.005, "cup3 {a} {m} {b}");
    let (a, m, b) = (r("cup4", 0.005), r("cup4", 0.06), r("cup4", 0.13));
    assert!(m < a - 0.005 && m < b - 0.005, "cup4 {a} {m} {b}");
}

/// Points on a cup's inner surface (wall and floor) with the unit normal pointing into the
/// hollow, on a regular grid.
fn cup_inner_points(c: &CupShape) -> Vec<([f64; 3], [f64; 3])> {
    let mut out = Vec::new();
    let nz = 120;
    for i in 0..=nz {
        let z = (c.base + (c.height - c.base) * i as f64 / nz as f64).min(c.height);
        let r = c.inner_radius_at(z).unwrap();
        let dz = 1e-5;
        let (za, zb) = ((z - dz).max(c.base), (z + dz).min(c.height));
        let slope = (c.inner_radius_at(zb).unwrap() - c.inner_radius_at(za).unwrap()) / (zb - za);
        for j in 0..97 {
            let phi = 2.0 * PI * (j as f64 + 0.37) / 97.0;
            let (cs, sn) = (phi.cos(), phi.sin());
            let l = (1.0 + slope * slope).sqrt();
            out.push(([r * cs, r * sn, z], [-cs / l, -sn / l, slope / l]));
        }
    }
    let rf = c.inner_radius_at(c.base).unwrap();
    for i in 0..20 {
        let rho = (rf - 0.003) * i as f64 / 19.0;
        for j in 0..13 {
            let phi = 2.0 * PI * j as f64 / 13.0;
            out.push(([rho * phi.cos(), rho * phi.sin(), c.base], [0.0, 0.0, 1.0]));
        }
    }
    out
}

#[test]
fn cup_collision_pieces_follow_the_inner_surface_within_2_mm() {
    for n in CUPS {
        let o = obj(n);
        let c = *o.cup().unwrap();
        let mut worst: f64 = 0.0;
        for (p, nrm) in cup_inner_points(&c) {
            let d = o.signed_distance(p);
            worst = worst.max(d.abs());
            assert!(d.abs() < 0.002, "{n}: {p:?} is {d} from the pieces");
            // The collision surface crosses the normal within ±2 mm: hollow on the inside,
            // material on the outside (away from the rim, where the tilted boxes end).
            if p[2] > c.base + 0.002 && p[2] < c.height - 0.003 {
                assert!(!o.contains(add(p, nrm, 0.002)), "{n}: {p:?} blocked");
                assert!(o.contains(add(p, nrm, -0.002)), "{n}: {p:?} not solid");
            }
        }
        assert!(worst > 1e-5, "{n}: suspiciously exact");
        // Sampled truth points on the inside surface (wall and floor) as well.
        for s in o.sample_surface(5000, 4) {
            let [x, y, z] = s.pos;
            let inside = o
                .inner_radius_at(z)
                .is_some_and(|r| x.hypot(y) < r + 1e-4 && z < c.height - 1e-9);
            if inside {
                let d = o.signed_distance(s.pos);
                assert!(d.abs() < 0.002, "{n}: sample {s:?} is {d} off");
            }
        }
        // The whole surface, outside and rim included, within 2.5 mm.
        for s in o.sample_surface(5000, 5) {
            let d = o.signed_distance(s.pos);
            assert!(d.abs() < 0.0025, "{n}: sample {s:?} is {d} off");
        }
    }
}

#[test]
fn cups_are_hollow_and_not_convex() {
    for n in CUPS {
        let o = obj(n);
        let c = *o.cup().unwrap();
        let mid = (c.base + c.height) / 2.0;
        assert!(
            !o.contains([0.0, 0.0, mid]),
            "{n}: axis at mid-height filled"
        );
        for p in o.world_primitives([0.0; 3], IDENTITY) {
            assert!(p.signed_distance([0.0, 0.0, mid]) > 0.0);
        }
        // Everything more than 2 mm inside the inner wall and above the floor is empty.
        for i in 0..40 {
            let z = (c.base + 0.002 + (c.height - c.base - 0.002) * i as f64 / 39.0).min(c.height);
            let r = c.inner_radius_at(z).unwrap();
            for k in 0..10 {
                let rho = (r - 0.002) * k as f64 / 9.0;
                for j in 0..12 {
                    let phi = 2.0 * PI * j as f64 / 12.0 + 0.1 * k as f64;
                    let p = [rho * phi.cos(), rho * phi.sin(), z];
                    assert!(!o.contains(p), "{n}: {p:?} in the hollow is solid");
                }
            }
        }
        assert!(has_concavity(&o), "{n} looks convex");
    }
}

fn create() -> (ObjectSpec, PocketedDisk) {
    let o = obj("create");
    let Some(Surface::PocketedDisk(d)) = o.surface else {
        panic!("create is not a pocketed disk")
    };
    (o, d)
}

#[test]
fn create_has_the_requested_size_area_and_volume() {
    let (o, d) = create();
    let m = o.truth_mesh();
    let (lo, hi) = mesh_aabb(&m);
    assert!((hi[0] - 0.17).abs() < 1e-3 && (lo[1] + 0.17).abs() < 1e-3);
    assert!(lo[2].abs() < 1e-12 && (hi[2] - 0.07).abs() < 1e-12);
    // Pocket about 12 × 8 cm, 4 cm deep, near the rim on the −x side.
    let mut plo = [f64::INFINITY; 2];
    let mut phi_ = [f64::NEG_INFINITY; 2];
    for i in 0..400 {
        for j in 0..400 {
            let p = [
                -0.17 + 0.17 * i as f64 / 399.0,
                -0.17 + 0.34 * j as f64 / 399.0,
            ];
            if d.in_pocket(p) {
                for k in 0..2 {
                    plo[k] = plo[k].min(p[k]);
                    phi_[k] = phi_[k].max(p[k]);
                }
            }
        }
    }
    let (sx, sy) = (phi_[0] - plo[0], phi_[1] - plo[1]);
    assert!(
        (0.06..=0.09).contains(&sx) && (0.10..=0.14).contains(&sy),
        "{sx} × {sy}"
    );
    assert!(
        plo[0] < -0.14 && plo[0] > -0.16,
        "pocket not near the rim: {plo:?}"
    );
    assert!((d.depth - 0.04).abs() < 1e-12);
    // Area and volume against the analytic values.
    let (r, h) = (d.radius, d.height);
    let area = 2.0 * PI * r * r + 2.0 * PI * r * h + d.pocket_perimeter() * d.depth;
    assert!(rel(m.area(), area) < 2e-3, "area {} vs {area}", m.area());
    let vol = PI * r * r * h - d.pocket_area() * d.depth;
    assert!(
        rel(m.signed_volume(), vol) < 2e-3,
        "{} vs {vol}",
        m.signed_volume()
    );
    // The floor sits at height − depth: vertices at that height lie in the outline.
    let floor: Vec<_> = m
        .vertices
        .iter()
        .filter(|p| (p[2] - (h - d.depth)).abs() < 1e-12)
        .collect();
    assert!(!floor.is_empty());
    for p in floor {
        assert!(d.pocket_clearance([p[0], p[1]]) > -1e-9, "{p:?}");
    }
}

#[test]
fn create_pieces_match_the_surface_and_the_pocket_is_empty() {
    let (o, d) = create();
    for s in o.sample_surface(20_000, 6) {
        let dist = o.signed_distance(s.pos);
        assert!(dist.abs() < 0.001, "{s:?} is {dist} from the pieces");
    }
    let zf = d.height - d.depth;
    let mut checked = 0;
    for i in 0..200 {
        for j in 0..200 {
            let p = [
                -0.17 + 0.12 * i as f64 / 199.0,
                -0.08 + 0.16 * j as f64 / 199.0,
            ];
            if d.in_pocket(p) && d.pocket_clearance(p) > 0.001 {
                for k in 0..8 {
                    let z = zf + 0.001 + (d.depth + 0.01) * k as f64 / 7.0;
                    assert!(!o.contains([p[0], p[1], z]), "{p:?} z {z} is solid");
                    checked += 1;
                }
                // And solid just below the floor.
                assert!(o.contains([p[0], p[1], zf - 0.001]));
            } else if !d.in_pocket(p) && p[0].hypot(p[1]) < d.radius - 0.001 {
                let near = (0..64).any(|a| {
                    let t = 2.0 * PI * a as f64 / 64.0;
                    d.in_pocket([p[0] + 0.001 * t.cos(), p[1] + 0.001 * t.sin()])
                });
                if !near {
                    assert!(o.contains([p[0], p[1], d.height - 0.001]), "{p:?} empty");
                }
            }
        }
    }
    assert!(checked > 10_000);
    assert!(has_concavity(&o), "create looks convex");
}

#[test]
fn mailbox_is_the_exact_union_of_a_box_and_its_arch() {
    let o = obj("mailbox");
    let m = o.truth_mesh();
    let (lo, hi) = mesh_aabb(&m);
    let size: Vec<f64> = (0..3).map(|k| hi[k] - lo[k]).collect();
    assert!((size[0] - 0.48).abs() < 1e-9 && (size[1] - 0.16).abs() < 1e-9);
    assert!((size[2] - 0.23).abs() < 1e-9 && lo[2].abs() < 1e-12);
    assert!((lo[0] + 0.24).abs() < 1e-12 && (lo[1] + 0.08).abs() < 1e-12);
    let (l, a, hb) = (0.48, 0.08, 0.15);
    let section = 2.0 * a * hb + PI * a * a / 2.0;
    let perimeter = 2.0 * a + 2.0 * hb + PI * a;
    assert!(rel(m.area(), 2.0 * section + perimeter * l) < 1e-3);
    assert!(rel(m.signed_volume(), section * l) < 1e-3);
    for s in o.sample_surface(10_000, 8) {
        let dist = o.signed_distance(s.pos);
        assert!(dist.abs() < 1e-4, "{s:?} is {dist} off");
    }
    // The arch is round: the top is 23 cm high over the centre line only.
    assert!(o.contains([0.0, 0.0, 0.229]) && !o.contains([0.0, 0.07, 0.229]));
    // A box with a half-cylinder of the same width on top is convex: no midpoint of two
    // surface points leaves it (the only built-in new object without a concavity).
    assert!(!has_concavity(&o));
}

#[test]
fn surface_sampling_is_deterministic_and_on_the_truth_mesh() {
    for n in NEW {
        let o = obj(n);
        let a = o.sample_surface(2000, 11);
        assert_eq!(a.len(), 2000);
        assert_eq!(a, o.sample_surface(2000, 11));
        assert_ne!(a[..10], o.sample_surface(10, 12)[..]);
        for s in &a {
            let l = s.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((l - 1.0).abs() < 1e-9, "{n}: normal {s:?}");
        }
    }
    // Uniform by area: the share of cup1 samples on the inner wall matches its area share.
    let o = obj("cup1");
    let s = o.sample_surface(40_000, 3);
    let inner = s
        .iter()
        .filter(|p| (p.pos[0].hypot(p.pos[1]) - 0.07).abs() < 1e-4 && p.pos[2] > 0.0051)
        .count() as f64
        / s.len() as f64;
    let want = 2.0 * PI * 0.07 * 0.115 / o.truth_mesh().area();
    assert!((inner - want).abs() < 0.01, "{inner} vs {want}");
}

#[test]
fn objects_round_trip_through_json_with_their_surface() {
    for n in NEW {
        let o = obj(n);
        let back: ObjectSpec = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
        assert_eq!(back, o);
    }
    // An object without a surface still reads without the field.
    let o = obj("sphere");
    let json = serde_json::to_string(&o).unwrap();
    assert!(!json.contains("surface"));
    assert_eq!(serde_json::from_str::<ObjectSpec>(&json).unwrap(), o);
}

/// Issue 29: the start of Exp 1 over palpate's torus (seed 1) put middle_link3 14 mm inside
/// it, wedged between two convex hulls with 6 250 N. The start is raised until the robot
/// overlaps nothing: the setup says so, nothing overlaps at the start, and the first second
/// of the run stays below 10 N.
#[test]
fn a_mesh_exploration_that_would_start_inside_the_torus_starts_above_it() {
    use palpate::scenario::clearance::clear_mesh_start;
    use palpate::scenario::{run, setup, start_sim, Method, RunConfig, RunRequest, Scenario};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("torus.stl");
    palpate::recon::io::write_mesh_file(&file, &test_meshes::torus_mesh(0.06, 0.025, 48)).unwrap();
    let loaded = palpate::object_file::load_mesh_object(&MeshObjectOptions::new(
        file.display().to_string(),
        1.0,
    ))
    .unwrap();
    let mut config = RunConfig::preset("exp1");
    config.object_mesh = Some(loaded.options);
    // The fingers curled as the hand model's rest posture had them (0.3 rad): they hang
    // lowest below the end-effector, into the torus (at the default 5° they clear it).
    config.exp1.rest_flexion = 0.3;
    let req = RunRequest {
        scenario: Scenario::Exp1,
        seed: 1,
        duration: 1.0,
        hand: HandKind::Allegro,
        object: None,
        method: Method::Active,
        config: config.clone(),
        out: dir.path().join("torus.mcap"),
        progress: false,
    };
    // Without the lift (the setup of the scenario alone) the hand starts inside the torus.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let mut unlifted = palpate::scenario::exp1::setup(req.hand, &config, &mut rng).unwrap();
    let (sim, _) = start_sim(&unlifted, &config, 1).unwrap();
    let (_, depth) = sim
        .deepest_penetration()
        .expect("the unlifted start overlaps");
    assert!(depth > 0.005, "{depth}");
    let lift = clear_mesh_start(&mut unlifted, &config).unwrap().unwrap();
    assert!(lift.lift > 0.01 && lift.lift < 0.1, "{lift:?}");
    // The run's setup is the lifted one, and nothing overlaps there.
    let (s, _) = setup(&req).unwrap();
    assert_eq!(s.start_pos, unlifted.start_pos);
    let (sim, _) = start_sim(&s, &config, 1).unwrap();
    assert_eq!(sim.deepest_penetration(), None);
    let res = run(&req).unwrap();
    assert!(
        res.summary.max_force_n.max < 10.0,
        "{}",
        res.summary.max_force_n.max
    );
    // A built-in object keeps its start.
    let mut builtin = setup(&RunRequest {
        config: RunConfig::preset("exp1"),
        ..req.clone()
    })
    .unwrap()
    .0;
    let before = builtin.start_pos;
    assert_eq!(
        clear_mesh_start(&mut builtin, &RunConfig::preset("exp1")).unwrap(),
        None
    );
    assert_eq!(builtin.start_pos, before);
}

/// Issue 29: the stress sweep's short subset (a coarse torus, a thin plate, a dented blob, a
/// 2.4 cm cube; both strategies, 1 s each): every run completes, none latches or blows up,
/// none panics, and the decomposition gives the convex plate and cube one hull each.
#[test]
fn the_quick_stress_sweep_completes_without_blow_up_latch_or_panic() {
    use palpate::experiment::stress::{run_stress, StressOptions, StressOutcome};
    let dir = tempfile::tempdir().unwrap();
    let opts = StressOptions {
        out_dir: dir.path().to_path_buf(),
        seeds: 1,
        duration: 1.0,
        jobs: 2,
        mesh_seed: 0,
        quick: true,
        config: palpate::scenario::RunConfig::preset("exp1"),
        progress: false,
    };
    let report = run_stress(&opts).unwrap();
    assert!(report.unloadable.is_empty(), "{:?}", report.unloadable);
    assert_eq!(report.runs.len(), 8);
    for r in &report.runs {
        assert_eq!(r.outcome, StressOutcome::Completed, "{r:?}");
        assert!(!r.latched && r.steps == 1000, "{r:?}");
        assert!(
            r.largest_force < palpate::safety::DEFAULT_MAX_CONTACT_FORCE,
            "{r:?}"
        );
    }
    for convex in ["plate", "cube-tiny"] {
        let row = report.rows.iter().find(|r| r.mesh == convex).unwrap();
        assert_eq!(row.hulls, 1, "{convex}");
    }
    assert!(report
        .totals()
        .starts_with("8 runs on 4 meshes: 0 blow-ups, 0 latched"));
    let md = std::fs::read_to_string(dir.path().join("stress.md")).unwrap();
    assert!(
        md.contains("| torus-r6-coarse |") && md.contains("0 panics"),
        "{md}"
    );
}
