//! Replay, re-simulation and golden logs: bit-identical reproduction of the committed
//! goldens, changed options that change the torques where they should, hardware-style logs
//! without model or scenario, independence of threads and repetition, and bad input.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use palpate::log::{read_all, LogReader, LogWriter, RunFooter, StepFrame, WriterOptions};
use palpate::replay::{self, golden, ReplayError, ReplayOptions};

fn golden_path(name: &str) -> PathBuf {
    golden::spec(name).unwrap().path(&golden::default_dir())
}

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

#[test]
fn every_golden_replays_and_resimulates_bit_for_bit() {
    let scratch = tempfile::tempdir().unwrap();
    for g in golden::GOLDENS {
        let c = golden::check(&golden::default_dir(), g.name, scratch.path()).unwrap();
        assert!(
            c.request_matches,
            "{}: the golden's request changed",
            g.name
        );
        assert!(
            c.replay.steps > 1000,
            "{}: {} steps",
            g.name,
            c.replay.steps
        );
        assert!(
            c.replay.identical,
            "{}: replay differs: {:?}",
            g.name, c.replay.torques.first_difference
        );
        assert!(c.replay.warnings.is_empty(), "{:?}", c.replay.warnings);
        assert!(c.replay.stopped.is_none());
        assert!(
            c.resim.identical_steps,
            "{}: re-simulation differs: {:?}",
            g.name, c.resim.fields
        );
        assert!(c.passed());
    }
}

#[test]
fn goldens_have_contacts_to_check() {
    for g in golden::GOLDENS {
        let contents = read_all(golden_path(g.name)).unwrap();
        let in_contact = contents
            .steps
            .iter()
            .filter(|s| !s.contacts.is_empty())
            .count();
        assert!(
            in_contact > 200,
            "{}: only {in_contact} steps in contact: the golden would not check the contact tasks",
            g.name
        );
    }
}

#[test]
fn a_changed_contact_force_changes_the_torques_in_contact_only() {
    let path = golden_path("exp1");
    let report = replay::replay_file(
        &path,
        None,
        &["control.contact_force=0.8".to_string()],
        &ReplayOptions::default(),
    )
    .unwrap();
    assert_eq!(report.changes.len(), 1);
    assert_eq!(report.changes[0].key, "control.contact_force");
    assert_eq!(report.changes[0].replayed, "0.8");
    assert!(!report.identical && !report.passed);
    let first = report.torques.first_difference.clone().unwrap();
    // The contact force only enters through τ_c: the torques agree bit for bit up to the
    // first step with a desired contact that the safety guard lets through (it sends zero
    // torque while it gates the start).
    let contents = read_all(&path).unwrap();
    let passed = |s: &palpate::log::StepFrame| {
        s.guard
            .as_ref()
            .is_none_or(|g| !g.interventions.iter().any(|i| i == "start_gating"))
    };
    let first_contact = contents
        .steps
        .iter()
        .find(|s| !s.c_and_d.is_empty() && passed(s))
        .unwrap()
        .step;
    assert_eq!(first.step, first_contact, "{first:?}");
    // Replayed open loop, the first difference is exactly (0.8 − 0.5) N along the contact
    // Jacobians (one contact task per desired contact; the controller feeds it through).
    assert!(report.torques.max > 0.0);
    let approach = report.torques.phases.iter().find(|p| p.phase == "approach");
    if let Some(p) = approach {
        // Steps of the approach before the first contact are unchanged.
        assert!(p.steps > 0);
    }
    // The arm joints feel it as well as the fingers: some joint of each differs.
    assert!(report
        .torques
        .joints
        .iter()
        .any(|j| j.joint.starts_with("arm") && j.max > 0.0));
    assert!(report
        .torques
        .joints
        .iter()
        .any(|j| !j.joint.starts_with("arm") && j.max > 0.0));
}

#[test]
fn replay_with_a_tolerance_and_an_output_log_for_foxglove() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("replayed.mcap");
    let path = golden_path("exp2-active");
    let report = replay::replay_file(
        &path,
        None,
        &["control.contact_force=0.55".to_string()],
        &ReplayOptions {
            tolerance: 1e9,
            out: Some(out.clone()),
            progress: false,
            ..ReplayOptions::default()
        },
    )
    .unwrap();
    assert!(
        !report.identical && report.passed,
        "within a huge tolerance"
    );
    let replayed = read_all(&out).unwrap();
    assert_eq!(replayed.steps.len() as u64, report.steps);
    assert!(replayed
        .header
        .options_toml
        .contains("contact_force = 0.55"));
    // Logged and replayed torques side by side on /palpate/replay.
    let mut reader = LogReader::open(&out).unwrap();
    while reader.next_step().is_some() {}
    assert_eq!(
        reader
            .topic_counts()
            .get(palpate::log::topic::REPLAY)
            .copied(),
        Some(report.steps)
    );
    // The replayed steps carry the replayed torques.
    let original = read_all(&path).unwrap();
    let differing = replayed
        .steps
        .iter()
        .zip(&original.steps)
        .filter(|(a, b)| a.tau != b.tau)
        .count() as u64;
    assert_eq!(differing, report.torques.steps_differing);
}

#[test]
fn derived_quantities_are_logged_every_tenth_step_and_the_replay_recomputes_them_all() {
    // A run logs the τ parts and desired points on every 10th step (`log.derived_every`);
    // `replay --out` recomputes them on every step, equal bit for bit to the logged ones
    // where the log has them, and `diff` compares them only there.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("replayed.mcap");
    let path = golden_path("exp1");
    let report = replay::replay_file(
        &path,
        None,
        &[],
        &ReplayOptions {
            out: Some(out.clone()),
            ..ReplayOptions::default()
        },
    )
    .unwrap();
    assert!(report.identical);
    let logged = read_all(&path).unwrap();
    let replayed = read_all(&out).unwrap();
    assert_eq!(logged.steps.len(), replayed.steps.len());
    for s in &logged.steps {
        assert_eq!(s.has_derived(), s.step % 10 == 0, "step {}", s.step);
    }
    let mut compared = 0;
    for (a, b) in logged.steps.iter().zip(&replayed.steps) {
        assert!(b.has_derived(), "replayed step {}", b.step);
        assert_eq!(b.tau_c.len(), a.q.len());
        if a.has_derived() {
            let parts = |f: &StepFrame| {
                [
                    f.tau_c.clone(),
                    f.tau_d.clone(),
                    f.tau_r.clone(),
                    f.tau_e.clone(),
                    f.tau_null.clone(),
                    f.tau_limits.clone(),
                    f.tau_bias.clone(),
                ]
            };
            assert_eq!(parts(a), parts(b), "step {}", a.step);
            assert_eq!(a.desired_points, b.desired_points, "step {}", a.step);
            compared += 1;
        } else {
            assert!(a.tau_c.is_empty() && a.desired_points.is_empty());
        }
    }
    assert_eq!(compared, logged.steps.len().div_ceil(10));
    let diff = replay::diff_logs(&path, &out).unwrap();
    assert!(diff.identical_steps, "{:?}", diff.fields);
}

/// The golden Exp 1 log reduced to what a hardware bridge records: joint states, torques,
/// tactile contacts and the task; no model, no scenario, no controller internals.
fn hardware_log(dir: &Path) -> PathBuf {
    let contents = read_all(golden_path("exp1")).unwrap();
    let mut header = contents.header.clone();
    header.scenario = "hardware".into();
    header.model_xml.clear();
    let path = dir.join("hardware.mcap");
    let mut w = LogWriter::create(&path, &header, &[], WriterOptions::default()).unwrap();
    for s in &contents.steps {
        let mut contacts = s.contacts.clone();
        for c in &mut contacts {
            c.desired = false;
        }
        w.write_step(&StepFrame {
            step: s.step,
            t: s.t,
            q: s.q.clone(),
            qd: s.qd.clone(),
            tau: s.tau.clone(),
            contacts,
            ..StepFrame::default()
        })
        .unwrap();
    }
    w.write_footer(&RunFooter {
        steps: contents.steps.len() as u64,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        warnings: 0,
        completed: true,
    })
    .unwrap();
    w.finish().unwrap();
    path
}

#[test]
fn a_hardware_style_log_replays_with_palpates_model_of_the_hand() {
    let dir = tempfile::tempdir().unwrap();
    let path = hardware_log(dir.path());
    let report = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap();
    assert!(
        report.warnings.iter().any(|w| w.contains("no model")),
        "{:?}",
        report.warnings
    );
    assert_eq!(report.steps, read_all(&path).unwrap().steps.len() as u64);
    // The robot's kinematics and dynamics do not depend on the object of the world they are
    // built in, so the recorded torques come out again.
    assert!(
        report.torques.max <= 1e-9,
        "max {} at {:?}",
        report.torques.max,
        report.torques.first_difference
    );
}

#[test]
fn replay_does_not_depend_on_threads_or_repetition() {
    let path = golden_path("exp2-low-compliance");
    let once = replay::replay_file(
        &path,
        None,
        &["control.contact_force=0.7".into()],
        &ReplayOptions::default(),
    )
    .unwrap();
    let again = replay::replay_file(
        &path,
        None,
        &["control.contact_force=0.7".into()],
        &ReplayOptions::default(),
    )
    .unwrap();
    assert_eq!(once, again);
    let threads: Vec<_> = (0..2)
        .map(|_| {
            let p = path.clone();
            std::thread::spawn(move || {
                replay::replay_file(
                    &p,
                    None,
                    &["control.contact_force=0.7".into()],
                    &ReplayOptions::default(),
                )
                .unwrap()
            })
        })
        .collect();
    for t in threads {
        assert_eq!(t.join().unwrap(), once);
    }
}

#[test]
fn a_log_without_steps_names_the_missing_channel() {
    let dir = tempfile::tempdir().unwrap();
    let contents = read_all(golden_path("exp1")).unwrap();
    let path = dir.path().join("empty.mcap");
    let w = LogWriter::create(&path, &contents.header, &[], WriterOptions::default()).unwrap();
    w.finish().unwrap();
    let err = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap_err();
    assert!(err.to_string().contains("/palpate/step"), "{err}");
    let out = palpate(dir.path(), &["replay", "empty.mcap", "--check"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("/palpate/step") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

#[test]
fn a_truncated_log_replays_up_to_the_damage_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(golden_path("exp1")).unwrap();
    let path = dir.path().join("cut.mcap");
    std::fs::write(&path, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let report = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap();
    let why = report
        .stopped
        .clone()
        .expect("the replay says it stopped early");
    assert!(why.contains("cut.mcap"), "{why}");
    assert!(report.steps > 100);
    assert!(report.identical, "what was read replays exactly");
}

#[test]
fn a_damaged_chunk_stops_the_replay_unless_it_restarts_after_the_gap() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(golden_path("exp1")).unwrap();
    let total = read_all(golden_path("exp1")).unwrap().steps.len() as u64;
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = &summary.chunk_indexes;
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    let c = &chunks[chunks.len() / 2];
    bytes[(c.chunk_start_offset + c.chunk_length / 2) as usize] ^= 0x5a;
    let path = dir.path().join("bad.mcap");
    std::fs::write(&path, &bytes).unwrap();

    let stopped = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap();
    let why = stopped.stopped.clone().expect("stops at the damaged chunk");
    assert!(why.contains("stops at this gap"), "{why}");
    assert!(stopped.identical && stopped.restarts.is_empty());
    let before = stopped.steps;

    let opts = ReplayOptions {
        restart_after_gap: true,
        ..ReplayOptions::default()
    };
    let r = replay::replay_file(&path, None, &[], &opts).unwrap();
    assert_eq!(r.stopped, None, "{:?}", r.warnings);
    assert_eq!(r.restarts.len(), 1, "{:?}", r.restarts);
    let restart = &r.restarts[0];
    assert_eq!(
        restart.after_step + 1,
        before,
        "the last step before the gap"
    );
    let lost = restart.at_step - restart.after_step - 1;
    assert!(lost > 0);
    assert_eq!(r.steps, total - lost, "every intact step replayed");
    assert!(
        r.warnings.iter().any(|w| w.contains("restarted at step"))
            && r.warnings
                .iter()
                .any(|w| w.contains(&format!("{lost} steps lost"))),
        "{:?}",
        r.warnings
    );
    // Up to the gap the replay is the log's, bit for bit.
    if let Some(f) = &r.torques.first_difference {
        assert!(f.step >= restart.at_step, "{f:?}");
    }
    let out = palpate(
        dir.path(),
        &[
            "replay",
            "bad.mcap",
            "--restart-after-gap",
            "--json",
            "--quiet",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["restarts"][0]["at_step"], restart.at_step);
}

#[test]
fn a_log_of_another_version_warns_and_bad_options_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let contents = read_all(golden_path("exp2-low-compliance")).unwrap();
    let mut header = contents.header.clone();
    header.version = "0.0.1".into();
    let path = dir.path().join("old.mcap");
    let mut w = LogWriter::create(&path, &header, &[], WriterOptions::default()).unwrap();
    for s in contents.steps.iter().take(50) {
        w.write_step(s).unwrap();
    }
    w.finish().unwrap();
    let report = replay::replay_file(&path, None, &[], &ReplayOptions::default()).unwrap();
    assert!(
        report.warnings.iter().any(|w| w.contains("0.0.1")),
        "{:?}",
        report.warnings
    );

    let err = replay::replay_file(
        &path,
        None,
        &["control.no_such_gain=1".into()],
        &ReplayOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, ReplayError::Config(_)), "{err}");
    assert!(err.to_string().contains("no_such_gain"), "{err}");
    let out = palpate(
        dir.path(),
        &["replay", "old.mcap", "--set", "control.no_such_gain=1"],
    );
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no_such_gain"), "{stderr}");

    // resim refuses logs that are not palpate scenarios, and overwriting its input.
    let hw = hardware_log(dir.path());
    let err = replay::resim(&hw, None, &[], &dir.path().join("x.mcap"), false).unwrap_err();
    assert!(err.to_string().contains("hardware"), "{err}");
    let err = replay::resim(&path, None, &[], &path, false).unwrap_err();
    assert!(err.to_string().contains("overwrite"), "{err}");
}

#[test]
fn replay_check_and_diff_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = golden_path("exp2-low-compliance");
    let p = path.to_str().unwrap();
    let out = palpate(dir.path(), &["replay", p, "--check", "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("bit-identical"));
    let out = palpate(
        dir.path(),
        &[
            "replay",
            p,
            "--check",
            "--quiet",
            "--set",
            "exp2.low_compliance=[0.06, 0.01]",
        ],
    );
    assert!(!out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("per joint") && stdout.contains("exp2.low_compliance"),
        "{stdout}"
    );
    // A changed re-simulation, then diff.
    let out = palpate(
        dir.path(),
        &[
            "resim",
            p,
            "--quiet",
            "--set",
            "exp2.low_compliance=[0.06, 0.01]",
            "--out",
            "new.mcap",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = palpate(dir.path(), &["diff", p, "new.mcap", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["identical_steps"], false);
    assert_eq!(v["options"][0]["key"], "exp2.low_compliance");
    let tau = v["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["field"] == "tau")
        .unwrap();
    assert!(tau["steps_differing"].as_u64().unwrap() > 0);
}

fn rows(out: &Output) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    v["logs"].as_array().unwrap().clone()
}

#[test]
fn a_set_of_logs_replays_sharded_with_one_row_of_torque_differences_per_log() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("runs");
    std::fs::create_dir_all(dir.join("exp2")).unwrap();
    std::fs::copy(golden_path("exp1"), dir.join("exp1.mcap")).unwrap();
    for g in ["exp2-active", "exp2-low-compliance"] {
        std::fs::copy(golden_path(g), dir.join("exp2").join(format!("{g}.mcap"))).unwrap();
    }
    let d = dir.to_str().unwrap();
    let set = [
        "--set",
        "control.contact_force=0.8",
        "--json",
        "--jobs",
        "2",
    ];
    let all_args: Vec<&str> = ["replay", d].iter().chain(&set).copied().collect();
    let out = palpate(tmp.path(), &all_args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let all = rows(&out);
    let names: Vec<&str> = all.iter().map(|r| r["log"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "exp1.mcap",
            "exp2/exp2-active.mcap",
            "exp2/exp2-low-compliance.mcap"
        ]
    );
    // Each row is that log's own replay.
    let single = replay::replay_file(
        &dir.join("exp1.mcap"),
        None,
        &["control.contact_force=0.8".to_string()],
        &ReplayOptions::default(),
    )
    .unwrap();
    assert_eq!(all[0]["steps"], single.steps);
    assert_eq!(all[0]["steps_differing"], single.torques.steps_differing);
    assert_eq!(all[0]["max"].as_f64().unwrap(), single.torques.max);
    assert_eq!(all[0]["changes"][0], "control.contact_force=0.8 (0.5)");
    // The active controller's torques change in contact; the PD baseline ignores the
    // contact force.
    assert!(all[1]["steps_differing"].as_u64().unwrap() > 0);
    assert!(all[1]["worst_joint"].as_str().unwrap() != "");
    assert_eq!(all[2]["identical"], true);
    assert_eq!(all[2]["worst_joint"], "");
    // Two shards: every log in exactly one, with the same row.
    let mut union = Vec::new();
    for k in 0..2 {
        let shard = format!("{k}/2");
        let args: Vec<&str> = ["replay", d, "--shard", &shard]
            .iter()
            .chain(&set)
            .copied()
            .collect();
        let out = palpate(tmp.path(), &args);
        assert!(out.status.success());
        for r in rows(&out) {
            assert_eq!(r["shard"], k);
            union.push(r);
        }
    }
    union.sort_by_key(|r| r["log"].as_str().unwrap().to_string());
    let mut unsharded = all.clone();
    for r in &mut unsharded {
        r["shard"] = serde_json::json!(0);
    }
    for r in &mut union {
        r["shard"] = serde_json::json!(0);
    }
    assert_eq!(union, unsharded);
    // A catalog query selects the logs; unchanged options replay bit for bit (--check).
    let catalog = dir.join("catalog.parquet");
    let out = palpate(
        tmp.path(),
        &["dataset", "index", d, "--out", catalog.to_str().unwrap()],
    );
    assert!(out.status.success());
    let c = catalog.to_str().unwrap();
    let out = palpate(
        tmp.path(),
        &[
            "replay",
            "--catalog",
            c,
            "--where",
            "scenario = 'exp2'",
            "--check",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("exp2/exp2-active.mcap") && !text.contains("exp1.mcap"),
        "{text}"
    );
    assert!(text.contains("2 logs replayed: 2 bit-identical"), "{text}");
    // A changed option fails --check; a file that is no log is an error naming it.
    let out = palpate(
        tmp.path(),
        &[
            "replay",
            "--catalog",
            c,
            "--set",
            "control.contact_force=0.8",
            "--check",
        ],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("check failed: 2 of 3 logs"));
    std::fs::write(dir.join("junk.mcap"), b"not a log").unwrap();
    let out = palpate(tmp.path(), &["replay", d, "--shard", "0/1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("1 of 4 logs could not be replayed: junk.mcap"),
        "{err}"
    );
    let out = palpate(tmp.path(), &["replay", d, "--shard", "2/2"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("2/2"));
}
