//! The experiment runner and its table: pooled statistics, grouping, resuming and failure
//! isolation; the Exp 2 reference generator's phases.
use nalgebra::{DMatrix, Matrix3, Vector3};
use palpate::control::Contact;
use palpate::experiment::{grid, run_experiment, ExperimentOptions, PooledStats, RunOutcome};
use palpate::model::{robot_spec, HandKind, LinkPart};
use palpate::scenario::exp2::{CupDriver, CupPhase, CupPlan};
use palpate::scenario::{Exp2Options, Method, RunConfig, Scenario};

#[test]
fn pooled_statistics_equal_those_of_the_concatenated_samples() {
    let a = [1.0, 2.0, 4.0, 8.0];
    let b = [3.0, 3.0, 5.0];
    let c = [10.0];
    let stats = |x: &[f64]| {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
        (x.len() as u64, m, v.sqrt())
    };
    let all: Vec<f64> = a.iter().chain(&b).chain(&c).copied().collect();
    let pooled = PooledStats::pool(&[stats(&a), stats(&b), stats(&c)]);
    let (n, m, s) = stats(&all);
    assert_eq!(pooled.n, n);
    assert!((pooled.mean - m).abs() < 1e-12);
    assert!((pooled.std - s).abs() < 1e-12);
    assert_eq!(PooledStats::pool(&[]), PooledStats::default());
}

#[test]
fn grids_have_the_paper_layout() {
    let g = grid(Scenario::Exp2, 2);
    assert_eq!(g.len(), 4 * 3 * 2);
    assert!(g
        .iter()
        .any(|r| r.object == "cup4" && r.method == Method::HighCompliance));
    let g = grid(Scenario::Exp3, 1);
    assert_eq!(g.len(), 4);
    assert!(g
        .iter()
        .all(|r| matches!(r.hand, HandKind::Hand1 | HandKind::Hand2)));
    assert_eq!(grid(Scenario::Exp1, 10).len(), 10);
}

#[test]
fn runner_resumes_and_isolates_failures() {
    let dir = tempfile::tempdir().unwrap();
    let opts = ExperimentOptions {
        scenario: Scenario::Exp1,
        out_dir: dir.path().to_path_buf(),
        seeds: 2,
        jobs: 2,
        duration: 0.2,
        config: RunConfig::preset("exp1"),
        sweep: Vec::new(),
        shard: None,
        progress: false,
    };
    // Seed 1's log path is taken by a folder: that run fails, seed 0 still runs.
    let runs = grid(Scenario::Exp1, 2);
    std::fs::create_dir_all(runs[1].log_path(dir.path())).unwrap();
    let first = run_experiment(&opts).unwrap();
    assert!(matches!(first.runs[0].1, RunOutcome::Ran(_)));
    match &first.runs[1].1 {
        RunOutcome::Failed(msg) => assert!(msg.contains("s1.mcap"), "{msg}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    assert_eq!(first.table.len(), 1);
    assert_eq!(first.table[0].runs, 1);
    assert_eq!(first.table[0].failed, 1);
    // Exploration tables carry the coverage milestones; a 0.2 s run reaches none of them.
    let cov = first.table[0].coverage.expect("coverage milestones");
    assert!(cov.iter().all(|p| p.n == 0), "{cov:?}");
    let csv = palpate::experiment::to_csv(&first.table);
    let header = csv.lines().next().unwrap_or_default();
    assert!(
        header.ends_with("coverage_50s_mean,coverage_50s_std"),
        "{header}"
    );
    // Rerun: seed 0 is up to date, with the same figures.
    let second = run_experiment(&opts).unwrap();
    match (&first.runs[0].1, &second.runs[0].1) {
        (RunOutcome::Ran(a), RunOutcome::Skipped(b)) => {
            assert_eq!(a.contacts, b.contacts);
            assert_eq!(a.steps, 200);
        }
        other => panic!("expected ran then skipped, got {other:?}"),
    }
    // A changed configuration is not up to date.
    let mut changed = opts.clone();
    changed.config.control.contact_force = 0.6;
    let third = run_experiment(&changed).unwrap();
    assert!(matches!(third.runs[0].1, RunOutcome::Ran(_)));
}

fn contact_on(link: usize) -> Contact {
    Contact {
        link,
        pos: Vector3::zeros(),
        normal: Vector3::x(),
        force: 0.5,
        jac: DMatrix::zeros(3, 23),
    }
}

#[test]
fn cup_driver_lowers_until_every_finger_touches_then_rotates_and_lifts() {
    let robot = robot_spec(HandKind::Allegro);
    let opts = Exp2Options::default();
    let plan = CupPlan {
        axis: Vector3::new(0.6, 0.0, 0.0),
        rim_z: 0.22,
        base_z: 0.11,
        opts: opts.clone(),
    };
    let start = Vector3::new(0.6, 0.0, 0.4);
    let mut d = CupDriver::new(plan, &robot, start, Matrix3::identity(), 0.12);
    // Without contacts it goes down at the lowering speed.
    let (p, _) = d.step(0.0, &[]);
    assert_eq!(p, start);
    let (p, _) = d.step(1.0, &[]);
    assert!((p.z - (0.4 - opts.lower_speed)).abs() < 1e-12);
    assert_eq!(d.phase(), CupPhase::Lower);
    // One contact per finger: rotation starts.
    let tips: Vec<Contact> = (0..robot.links.len())
        .filter(|&l| matches!(robot.links[l].part, LinkPart::Finger { segment: 3, .. }))
        .map(contact_on)
        .collect();
    assert_eq!(tips.len(), 4);
    d.step(1.5, &tips[..2]);
    assert_eq!(d.phase(), CupPhase::Lower, "two fingers are not all");
    // Index, middle and ring touch (the thumb need not).
    d.step(2.0, &tips[..3]);
    assert_eq!(d.phase(), CupPhase::Rotate);
    let z_contact = d.step(2.0, &tips).0.z;
    // Rotation about the vertical axis at the given speed, position on the axis kept.
    let (p, r) = d.step(4.0, &tips);
    let expect = (2.0 * opts.rotate_speed_deg).to_radians();
    let angle = r[(1, 0)].atan2(r[(0, 0)]);
    assert!((angle - expect).abs() < 1e-9);
    assert!((p.z - z_contact).abs() < 1e-12 && (p.x - 0.6).abs() < 1e-12);
    // After the full angle it lifts back to the start height, then holds.
    let t_rot_end = 2.0 + opts.rotate_deg / opts.rotate_speed_deg;
    d.step(t_rot_end + 0.01, &tips);
    assert_eq!(d.phase(), CupPhase::Lift);
    let (p, _) = d.step(t_rot_end + 100.0, &[]);
    assert_eq!(d.phase(), CupPhase::Done);
    assert!((p.z - start.z).abs() < 1e-12);
}

#[test]
fn unknown_experiment_and_bad_options_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        vec!["experiment", "exp9", "--out-dir"],
        vec!["experiment", "exp1", "--seeds", "0", "--out-dir"],
        vec![
            "experiment",
            "exp2",
            "--set",
            "exp2.lower_speed=-1",
            "--out-dir",
        ],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_palpate"))
            .args(&args)
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.trim().lines().count() == 1,
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn an_exp2_run_ends_when_the_hand_is_back_above_the_cup() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cup.mcap");
    let res = palpate::scenario::run(&palpate::scenario::RunRequest {
        scenario: Scenario::Exp2,
        seed: 0,
        duration: 60.0,
        hand: HandKind::Allegro,
        object: Some("cup2".into()),
        method: Method::Active,
        config: RunConfig::preset("exp2"),
        out: out.clone(),
        progress: false,
    })
    .unwrap();
    // Lower to the floor (about 7 s), rotate 90° at 10°/s, lift: well under the 60 s
    // asked for, and no step of the idle `done` phase is logged.
    assert!(
        res.steps > 9_000 && res.steps < 40_000,
        "{} steps",
        res.steps
    );
    let log = palpate::log::read_all(&out).unwrap();
    let phases: Vec<&str> = log.steps.iter().map(|s| s.phase.as_str()).collect();
    assert_eq!(phases.first(), Some(&"lower"));
    assert_eq!(phases.last(), Some(&"lift"));
    assert!(!phases.contains(&"done"));
    assert_eq!(log.footer.unwrap().steps, res.steps);
}

/// Issue 29: a run whose guard latches, or whose contact force exceeds
/// `safety.max_contact_force`, fails: `run` returns `RunError::Failed` with the reason and the
/// summary so far, the log's footer says it did not complete, and an experiment lists the run
/// as failed (outside the table) without rerunning it, also from its log alone.
#[test]
fn a_run_that_latches_or_presses_too_hard_fails_and_the_experiment_lists_it() {
    use palpate::experiment::{collect_experiment, is_failed_run, log_status, SweepAxis};
    use palpate::scenario::verdict::RunFailure;
    use palpate::scenario::{run, RunError, RunRequest};
    let dir = tempfile::tempdir().unwrap();
    let request = |set: &str, name: &str| RunRequest {
        scenario: Scenario::Exp1,
        seed: 0,
        duration: 0.5,
        hand: HandKind::Allegro,
        object: Some("spheres".into()),
        method: Method::Active,
        config: RunConfig::preset("exp1")
            .with_overrides(None, &[set.to_string()])
            .unwrap(),
        out: dir.path().join(name),
        progress: false,
    };
    // A joint-speed limit below the approach's speeds latches the guard.
    let latch = request("safety.max_velocity=0.05", "latch.mcap");
    let Err(RunError::Failed(f)) = run(&latch) else {
        panic!("the latched run did not fail")
    };
    let RunFailure::GuardLatched { step, fault, .. } = &f.failure else {
        panic!("{:?}", f.failure)
    };
    assert_eq!(fault, "over_velocity");
    // The run stopped at the latch: its log ends with that step.
    assert_eq!(f.summary.steps, step + 1);
    assert!(f.summary.guard.interventions.contains_key("latched"));
    let why = log_status(&latch.out, &latch).unwrap_err();
    assert!(is_failed_run(&why) && why.contains("latched"), "{why}");
    // A bound below the first touch's force: implausible physics.
    let press = request("safety.max_contact_force=0.2", "press.mcap");
    let Err(RunError::Failed(f)) = run(&press) else {
        panic!("the pressing run did not fail")
    };
    let RunFailure::ContactForce { force, bound, .. } = f.failure else {
        panic!("{:?}", f.failure)
    };
    assert!(force > bound && bound == 0.2);
    // The default bound (100 N) and speed limit: the same run completes.
    let fine = request("safety.max_contact_force=100", "fine.mcap");
    assert!(run(&fine).is_ok());
    assert!(log_status(&fine.out, &fine).is_ok());

    // An experiment of the two speed limits: the latched seed is failed, out of the table,
    // and stays failed (not rerun) on a second call and when collected.
    let opts = ExperimentOptions {
        scenario: Scenario::Exp1,
        out_dir: dir.path().join("grid"),
        seeds: 1,
        jobs: 1,
        duration: 0.3,
        config: RunConfig::preset("exp1"),
        sweep: vec!["safety.max_velocity=12,0.05".parse::<SweepAxis>().unwrap()],
        shard: None,
        progress: false,
    };
    for report in [
        run_experiment(&opts).unwrap(),
        run_experiment(&opts).unwrap(),
        collect_experiment(&opts).unwrap(),
    ] {
        assert_eq!(report.runs.len(), 2);
        for (r, outcome) in &report.runs {
            let slow = r.sweep.iter().any(|(_, v)| v == "0.05");
            match outcome {
                RunOutcome::Failed(why) => assert!(slow && why.contains("latched"), "{why}"),
                _ => assert!(!slow, "the latched run did not fail"),
            }
        }
        assert_eq!(report.table.len(), 2);
        for row in &report.table {
            let slow = row.sweep.values().any(|v| v == "0.05");
            // The failed run is counted as failed, never averaged.
            assert_eq!((row.runs, row.failed), if slow { (0, 1) } else { (1, 0) });
        }
    }
}
