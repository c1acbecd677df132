//! The coverage-seeking exploration strategy in the simulation: its targets are a function
//! of the logged tactile data alone (an open-loop replay, which gives the controller the
//! log's contacts and kinematics and nothing of the object, reproduces every torque), it
//! changes what the hand does, and a hand that feels nothing new escapes and touches again.
use std::path::Path;

use palpate::log::{read_all, StepFrame};
use palpate::replay::{replay_file, ReplayOptions};
use palpate::scenario::{run, Method, RunConfig, RunRequest, Scenario};

fn coverage_run(out: &Path, duration: f64, set: &[(&str, &str)]) -> Vec<StepFrame> {
    let mut config = RunConfig::preset("exp1");
    config.set("exploration.strategy", "coverage").unwrap();
    for (k, v) in set {
        config.set(k, v).unwrap();
    }
    run(&RunRequest {
        scenario: Scenario::Exp1,
        seed: 2,
        duration,
        hand: palpate::model::HandKind::Allegro,
        object: None,
        method: Method::Active,
        config,
        out: out.to_path_buf(),
        progress: false,
    })
    .unwrap();
    read_all(out).unwrap().steps
}

#[test]
fn coverage_targets_come_from_the_felt_contacts_alone() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("coverage.mcap");
    // A short stuck time, so that this short run also escapes.
    let steps = coverage_run(&log, 14.0, &[("exploration.coverage.stuck_after", "1.0")]);
    let phases: Vec<&str> = steps.iter().map(|s| s.phase.as_str()).collect();
    let targets: std::collections::BTreeSet<usize> = steps
        .iter()
        .filter(|s| s.phase == "explore")
        .map(|s| s.waypoint)
        .collect();
    assert!(targets.len() >= 2, "targets {targets:?}");
    // The stuck hand escaped, and touched the object again afterwards.
    let first_escape = phases.iter().position(|p| *p == "escape");
    let first_escape = first_escape.expect("no escape in 14 s with stuck_after = 1 s");
    assert!(
        phases[first_escape..]
            .iter()
            .skip_while(|p| **p == "escape")
            .any(|p| *p == "explore"),
        "never in contact again after the escape"
    );
    // The replay gives the controller the log's contacts and kinematics only (no object):
    // every torque, hence every target, is reproduced.
    let rep = replay_file(&log, None, &[], &ReplayOptions::default()).unwrap();
    assert_eq!(rep.steps, steps.len() as u64);
    assert!(rep.identical, "replay differs: {:?}", rep.torques);
    // And the strategy is what made them: the waypoint strategy would have sent others.
    let other = replay_file(
        &log,
        None,
        &["exploration.strategy=waypoints".to_string()],
        &ReplayOptions::default(),
    )
    .unwrap();
    assert!(!other.identical);
}

#[test]
fn the_waypoint_strategy_is_the_default_and_leaves_the_config_as_it_was() {
    let cfg = RunConfig::preset("exp1");
    assert_eq!(
        cfg.exploration.strategy,
        palpate::control::Strategy::Waypoints
    );
    // Logs written before the choice existed parse to the same configuration.
    let text = cfg.to_toml();
    assert!(!text.contains("strategy"), "{text}");
    let mut c = cfg.clone();
    c.set("exploration.strategy", "coverage").unwrap();
    let t = c.to_toml();
    assert!(t.contains("strategy = \"coverage\""), "{t}");
    assert_eq!(RunConfig::from_toml(&t).unwrap(), c);
    assert!(c.set("exploration.strategy", "random").is_err());
    let e = c
        .set("exploration.coverage.voxel", "-1")
        .unwrap_err()
        .to_string();
    assert!(e.contains("exploration.coverage.voxel"), "{e}");
    let e = c
        .set("exploration.coverage.directions", "0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("exploration.coverage.directions"), "{e}");
}
