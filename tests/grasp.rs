//! Exp 4, compliant grasping: the preshape and the three hand controllers on the simple
//! cylinder, the spring that holds the object, the perturbations of Exp 4b, the Tekscan
//! sensor mode, the measurements and table of the grid, Figure 18, bit-identical replay,
//! and bad input.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use palpate::experiment::grasp::{grasp_measurements, GraspMeasurement};
use palpate::experiment::{grasp_table, grid};
use palpate::log::{read_all, StepFrame};
use palpate::metrics::gws::GwsOptions;
use palpate::model::{robot_spec, HandKind, LinkPart, RobotSpec};
use palpate::replay::{self, ReplayOptions};
use palpate::scenario::{run, Method, RunConfig, RunRequest, Scenario};

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

fn grasp_run(
    dir: &Path,
    scenario: Scenario,
    method: Method,
    object: &str,
    config: RunConfig,
    duration: f64,
) -> PathBuf {
    let out = dir.join(format!(
        "{}_{}_{}_c{}.mcap",
        scenario.name(),
        object,
        method.name(),
        config.exp4.configuration
    ));
    run(&RunRequest {
        scenario,
        seed: 0,
        duration,
        hand: HandKind::Allegro,
        object: Some(object.into()),
        method,
        config,
        out: out.clone(),
        progress: false,
    })
    .unwrap();
    out
}

/// (finger, segment) of a link.
fn part(robot: &RobotSpec, link: usize) -> Option<(usize, usize, bool)> {
    match robot.links[link].part {
        LinkPart::Finger {
            finger,
            segment,
            thumb,
        } => Some((finger, segment, thumb)),
        _ => None,
    }
}

/// The last step of each phase.
fn phase_ends(steps: &[StepFrame]) -> Vec<&StepFrame> {
    let mut out: Vec<&StepFrame> = Vec::new();
    for s in steps {
        match out.last_mut() {
            Some(p) if p.phase == s.phase => *p = s,
            _ => out.push(s),
        }
    }
    out
}

fn end_of<'a>(steps: &'a [StepFrame], phase: &str) -> &'a StepFrame {
    phase_ends(steps)
        .into_iter()
        .find(|s| s.phase == phase)
        .unwrap_or_else(|| panic!("no phase {phase}"))
}

fn measure(path: &Path) -> Vec<GraspMeasurement> {
    let (ms, damage) = grasp_measurements(path, &GwsOptions::default()).unwrap();
    assert!(damage.is_none());
    ms
}

#[test]
fn preshape_and_the_three_controllers_grasp_the_cylinder_as_described() {
    let dir = tempfile::tempdir().unwrap();
    let robot = robot_spec(HandKind::Allegro);
    let cfg = RunConfig::preset("exp4a");
    let mut ends = Vec::new();
    for m in [Method::Active, Method::Enclose1, Method::Enclose2] {
        let path = grasp_run(
            dir.path(),
            Scenario::Exp4a,
            m,
            "cylinder",
            cfg.clone(),
            30.0,
        );
        let log = read_all(&path).unwrap();
        // The run ends with its schedule: settle 0.2 s, close 4 s, hold 1 s.
        assert_eq!(log.steps.len(), 5200, "{m}");
        // The preshape clears the object: nothing touches before the hand closes.
        let settle = end_of(&log.steps, "settle");
        assert!(settle.contacts.is_empty(), "{m}: {:?}", settle.contacts);
        let grasp = end_of(&log.steps, "grasp").clone();
        let links: Vec<usize> = grasp.contacts.iter().map(|c| c.link).collect();
        let parts: Vec<(usize, usize, bool)> =
            links.iter().filter_map(|&l| part(&robot, l)).collect();
        assert_eq!(parts.len(), links.len(), "{m}: only the fingers touch");
        let ms = measure(&path);
        assert_eq!(ms.len(), 1);
        assert_eq!(ms[0].contacts, links.len());
        ends.push((m, grasp, parts, ms[0].clone()));
    }
    let (_, active, a_parts, a_m) = &ends[0];
    let (_, _, e1_parts, e1_m) = &ends[1];
    let (_, _, e2_parts, e2_m) = &ends[2];
    // Active: many contacts on every finger and the thumb, each pressing the commanded
    // 0.5 N, a force-closure grasp.
    assert!(a_m.contacts >= 6, "active: {a_parts:?}");
    let fingers: std::collections::BTreeSet<usize> = a_parts.iter().map(|p| p.0).collect();
    assert_eq!(
        fingers.len(),
        4,
        "active touches with every finger: {a_parts:?}"
    );
    for c in &active.contacts {
        assert!(
            (c.force - 0.5).abs() < 0.25,
            "active contact force {}",
            c.force
        );
    }
    assert!(a_m.force_closure && a_m.gws_epsilon > 0.0);
    // Enclose1 closes from the base: proximal links touch on several fingers.
    let proximal = e1_parts.iter().filter(|p| p.1 == 1 && !p.2).count();
    assert!(proximal >= 2, "enclose1: {e1_parts:?}");
    // Enclose2 closes everything at once: the tips touch first and stop their fingers, so
    // every finger touches with its distal link and it makes the fewest contacts.
    let tips = e2_parts.iter().filter(|p| p.1 == 3).count();
    assert!(tips >= 3, "enclose2: {e2_parts:?}");
    assert!(
        e2_m.contacts < e1_m.contacts,
        "{e2_parts:?} vs {e1_parts:?}"
    );
    assert!(a_m.contacts >= e2_m.contacts + 2);
    // The larger grasp resists more: a larger GWS volume than Enclose2's.
    assert!(a_m.gws_volume > e2_m.gws_volume);
}

fn angle_of(q: [f64; 4]) -> Vector3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])).scaled_axis()
}

#[test]
fn the_spring_holds_the_object_at_its_configuration_and_exp4b_perturbs_it() {
    let dir = tempfile::tempdir().unwrap();
    // Exp 4a, tilted 17° about the palm normal (world x for the default hand pose).
    let mut cfg = RunConfig::preset("exp4a");
    cfg.exp4.configuration = 3;
    cfg.exp4.jitter = 0.0;
    cfg.exp4.close = 2.0;
    cfg.exp4.hold = 0.3;
    let path = grasp_run(
        dir.path(),
        Scenario::Exp4a,
        Method::Active,
        "cylinder",
        cfg.clone(),
        10.0,
    );
    let log = read_all(&path).unwrap();
    let last = log.steps.last().unwrap();
    let want = Vector3::new(1.0, 0.0, 0.0) * 17f64.to_radians();
    let got = angle_of(last.object_quat);
    assert!((got - want).norm() < 0.01, "{got:?} vs {want:?}");
    let nominal = Vector3::from(cfg.exp4.hand_pos) + Vector3::from(cfg.exp4.object_offset);
    // The grasp's 0.5 N contacts move the stiff spring by a few millimetres at most.
    assert!((Vector3::from(last.object_pos) - nominal).norm() < 0.003);

    // Exp 4b, shortened: the object follows each shift while held; the position-controlled
    // Enclose1 presses much harder than the active hand, which keeps its contacts near 0.5 N.
    let mut cfg = RunConfig::preset("exp4b");
    cfg.exp4.jitter = 0.0;
    cfg.exp4.close = 3.5;
    cfg.exp4.hold = 0.2;
    cfg.exp4.ramp = 0.5;
    cfg.exp4.perturb_hold = 0.3;
    let mut max_force = Vec::new();
    let mut offsets = Vec::new();
    for m in [Method::Active, Method::Enclose1] {
        let path = grasp_run(
            dir.path(),
            Scenario::Exp4b,
            m,
            "cylinder",
            cfg.clone(),
            30.0,
        );
        let log = read_all(&path).unwrap();
        let p1 = end_of(&log.steps, "perturb1");
        // Shift 1: 2 cm along the fingers (world +y). The compliant hand lets the object
        // follow its spring; the stiff Enclose1 holds it back.
        let off = (Vector3::from(p1.object_pos) - nominal - Vector3::new(0.0, 0.02, 0.0)).norm();
        offsets.push(off);
        let ms = measure(&path);
        let phases: Vec<&str> = ms.iter().map(|m| m.phase.as_str()).collect();
        assert_eq!(phases, ["perturb1", "perturb2", "perturb3", "perturb4"]);
        let configurations: Vec<&str> = ms.iter().map(|m| m.configuration.as_str()).collect();
        assert_eq!(
            configurations,
            [
                "shift-fingers",
                "shift-palm-normal",
                "tilt-palm-normal",
                "tilt-fingers"
            ]
        );
        let worst = ms.iter().filter_map(|m| m.max_force).fold(0.0, f64::max);
        max_force.push(worst);
    }
    assert!(offsets[0] < 0.004, "{offsets:?}");
    assert!(max_force[0] < 1.5, "active: {max_force:?}");
    assert!(max_force[1] > 1.5 * max_force[0], "{max_force:?}");
}

#[test]
fn grasp_runs_replay_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = RunConfig::preset("exp4a");
    for m in [Method::Active, Method::Enclose2] {
        let path = grasp_run(
            dir.path(),
            Scenario::Exp4a,
            m,
            "composite",
            cfg.clone(),
            1.5,
        );
        let log = read_all(&path).unwrap();
        assert!(log.steps.iter().any(|s| !s.contacts.is_empty()), "{m}");
        let report = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap();
        assert!(
            report.identical,
            "{m}: {:?}",
            report.torques.first_difference
        );
        assert_eq!(report.steps, 1500);
        // A changed opposition speed changes the active hand's torques.
        if m == Method::Active {
            let r = replay::replay_file(
                &path,
                None,
                &["exp4.speed=0.1".to_string()],
                &ReplayOptions::default(),
            )
            .unwrap();
            assert!(!r.identical);
        }
    }
}

#[test]
fn tekscan_patches_report_signals_on_the_palmar_links_only() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = RunConfig::preset("exp4a");
    cfg.skin.sensor = palpate::sim::SensorKind::Tekscan;
    let path = grasp_run(
        dir.path(),
        Scenario::Exp4a,
        Method::Active,
        "cylinder",
        cfg,
        30.0,
    );
    let robot = robot_spec(HandKind::Allegro);
    let log = read_all(&path).unwrap();
    let mut seen = 0;
    for s in &log.steps {
        for c in &s.contacts {
            seen += 1;
            let (_, segment, thumb) = part(&robot, c.link).expect("a finger link");
            assert!(segment >= 1 && !(thumb && segment == 1), "link {}", c.link);
            // A signal above the noise threshold (1 unit).
            assert!(c.force > 1.0);
        }
    }
    assert!(seen > 1000);
    let ms = measure(&path);
    assert!(ms[0].signal && ms[0].contacts >= 4, "{:?}", ms[0]);
    let md = palpate::experiment::grasp_markdown("exp4a", &grasp_table(&ms));
    assert!(md.contains("| Max signal |") && md.contains("| Average signal |"));
}

#[test]
fn the_exp4_grids_and_figure_18() {
    let g = grid(Scenario::Exp4a, 2);
    assert_eq!(g.len(), 3 * 3 * 5 * 2);
    let names: std::collections::BTreeSet<PathBuf> =
        g.iter().map(|r| r.log_path(Path::new("d"))).collect();
    assert_eq!(names.len(), g.len(), "every run has its own log");
    assert!(g.iter().any(|r| r.object == "drill"
        && r.method == Method::Enclose2
        && r.configuration == Some(4)));
    assert_eq!(grid(Scenario::Exp4b, 1).len(), 9);

    // Figure 18 from a few short runs, both formats; a run of another experiment is refused.
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = RunConfig::preset("exp4a");
    cfg.exp4.close = 1.5;
    cfg.exp4.hold = 0.1;
    let mut logs = Vec::new();
    for (m, k) in [
        (Method::Active, 0),
        (Method::Enclose2, 0),
        (Method::Active, 1),
    ] {
        cfg.exp4.configuration = k;
        logs.push(grasp_run(
            dir.path(),
            Scenario::Exp4a,
            m,
            "cylinder",
            cfg.clone(),
            10.0,
        ));
    }
    let mut args = vec!["figure", "fig18"];
    let strs: Vec<String> = logs.iter().map(|p| p.display().to_string()).collect();
    args.extend(strs.iter().map(String::as_str));
    for out in ["f18.svg", "f18.png"] {
        let mut a = args.clone();
        a.extend(["--out", out]);
        let o = palpate(dir.path(), &a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(dir.path().join(out)).unwrap();
        if out.ends_with("png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        } else {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.contains("<svg") && text.contains("shift-fingers"));
        }
    }
    let golden = palpate::replay::golden::spec("exp1")
        .unwrap()
        .path(&palpate::replay::golden::default_dir());
    let g = golden.display().to_string();
    let o = palpate(
        dir.path(),
        &["figure", "fig18", &strs[0], &g, "--out", "x.svg"],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("exp4a"));

    // `metrics gws --phases`: the measured grasps of one log as JSON, the rows of the table.
    let o = palpate(dir.path(), &["metrics", "gws", &strs[2], "--phases"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["phase"], "grasp");
    assert_eq!(rows[0]["configuration"], "shift-fingers");
    assert_eq!(rows[0]["controller"], "active");
    assert_eq!(
        rows[0]["contacts"].as_u64().unwrap(),
        measure(&logs[2])[0].contacts as u64
    );
    let o = palpate(dir.path(), &["metrics", "gws", &g, "--phases"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no finished grasp phase"));
}

#[test]
fn bad_grasp_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &[
                "run",
                "exp4a",
                "--controller",
                "low-compliance",
                "--out",
                "a.mcap",
            ],
            "enclose1",
        ),
        (
            &["run", "exp2", "--controller", "enclose1", "--out", "a.mcap"],
            "exp2",
        ),
        (
            &["run", "exp4a", "--object", "teapot", "--out", "a.mcap"],
            "unknown object 'teapot'",
        ),
        (
            &[
                "run",
                "exp4a",
                "--set",
                "exp4.configuration=7",
                "--out",
                "a.mcap",
            ],
            "exp4.configuration",
        ),
        (
            &["experiment", "exp4c", "--out-dir", "x"],
            "unknown scenario 'exp4c'",
        ),
        // An object that the open hand already overlaps.
        (
            &["run", "exp4a", "--object", "spheres", "--out", "a.mcap"],
            "overlaps the hand's preshape",
        ),
    ];
    for (args, says) in cases {
        let o = palpate(dir.path(), args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let o = palpate(
        dir.path(),
        &["run", "exp4a", "--set", "exp4.speed=nan", "--out", "a.mcap"],
    );
    assert!(!o.status.success());
}

#[test]
fn every_object_and_configuration_starts_clear_of_the_open_hand() {
    // A run refuses to start when the object overlaps the preshape by more than 1 mm, so
    // a short run of every cell of the grid (and a few seeds of jitter) must start.
    let dir = tempfile::tempdir().unwrap();
    for object in palpate::scenario::exp4::OBJECTS {
        for k in 0..palpate::scenario::exp4::CONFIGURATIONS.len() {
            for seed in 0..2 {
                let mut cfg = RunConfig::preset("exp4a");
                cfg.exp4.configuration = k;
                let r = run(&RunRequest {
                    scenario: Scenario::Exp4a,
                    seed,
                    duration: 0.002,
                    hand: HandKind::Allegro,
                    object: Some(object.into()),
                    method: Method::Enclose1,
                    config: cfg,
                    out: dir.path().join("start.mcap"),
                    progress: false,
                });
                assert!(
                    r.is_ok(),
                    "{object} configuration {k} seed {seed}: {:?}",
                    r.err()
                );
            }
        }
    }
}

#[test]
fn set_takes_bare_words_for_strings_and_dotted_subtables() {
    use palpate::sim::SensorKind;
    let base = RunConfig::preset("exp4a");
    let set = |kv: &[&str]| {
        let kv: Vec<String> = kv.iter().map(|s| s.to_string()).collect();
        base.with_overrides(None, &kv)
    };
    assert_eq!(
        set(&["skin.sensor=tekscan"]).unwrap().skin.sensor,
        SensorKind::Tekscan
    );
    assert_eq!(
        set(&["skin.sensor=\"tekscan\""]).unwrap().skin.sensor,
        SensorKind::Tekscan
    );
    let c = set(&["exp4.spring.kp=500", "skin.tekscan.gain=3"]).unwrap();
    assert_eq!((c.exp4.spring.kp, c.skin.tekscan.gain), (500.0, 3.0));
    // A bare word is still checked against the option's type and variants.
    assert!(set(&["skin.sensor=capacitive"]).is_err());
    assert!(set(&["control.contact_force=abc"]).is_err());
    assert!(set(&["exp4.configuration=-1"]).is_err());
}

#[test]
fn the_summary_read_back_from_a_log_equals_the_runs_own() {
    // `summarize_log` decodes only the contacts (`StepContacts`); its figures, desired
    // contacts included, must be those the run loop computed from the full frames.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.mcap");
    let res = run(&RunRequest {
        scenario: Scenario::Exp4a,
        seed: 3,
        duration: 2.5,
        hand: HandKind::Allegro,
        object: Some("cylinder".into()),
        method: Method::Active,
        config: RunConfig::preset("exp4a"),
        out: out.clone(),
        progress: false,
    })
    .unwrap();
    let (read, damage) = palpate::metrics::summarize_log(&out).unwrap();
    assert!(damage.is_none());
    let live = res.summary;
    assert!(
        live.desired_contacts.mean > 0.5,
        "{:?}",
        live.desired_contacts
    );
    assert_eq!(read.contacts, live.contacts);
    assert_eq!(read.desired_contacts, live.desired_contacts);
    assert_eq!(read.max_force_n, live.max_force_n);
    assert_eq!(read.avg_force_n, live.avg_force_n);
    assert_eq!(read.steps_in_contact, live.steps_in_contact);
    assert_eq!(read.steps, live.steps);
}
