//! Shards and sweeps of experiment grids (`palpate experiment --shard/--plan/--collect/
//! --sweep`): every run in exactly one shard, a shard's rerun is a no-op, `--collect`
//! names the missing runs, shards then collect equal one local run, the sweep's axes in
//! the tables, and bad input.
use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};

use palpate::experiment::{grid_with_sweep, SweepAxis};
use palpate::scenario::Scenario;
use palpate::shard::Shard;

fn palpate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .output()
        .expect("the palpate binary runs")
}

fn ok(args: &[&str]) -> Output {
    let out = palpate(args);
    assert!(
        out.status.success(),
        "palpate {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The plan's log names (of `--shard K/N` only, when given).
fn planned(base: &[&str], extra: &[&str]) -> Vec<(String, usize)> {
    let args: Vec<&str> = base
        .iter()
        .chain(&["--plan", "--json"])
        .chain(extra)
        .copied()
        .collect();
    json(&ok(&args))["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["log"].as_str().unwrap().to_string(),
                r["shard"].as_u64().unwrap() as usize,
            )
        })
        .collect()
}

#[test]
fn every_run_is_in_exactly_one_shard_for_one_to_eight_shards() {
    let sweep: Vec<SweepAxis> = vec!["control.contact_force=0.4,0.6,0.8".parse().unwrap()];
    for (scenario, seeds, axes) in [
        (Scenario::Exp1, 10, &[][..]),
        (Scenario::Exp2, 3, &sweep[..]),
        (Scenario::Exp3, 3, &[][..]),
        (Scenario::Exp4a, 2, &[][..]),
        (Scenario::Exp4b, 2, &sweep[..]),
    ] {
        let runs = grid_with_sweep(scenario, seeds, axes);
        let names: BTreeSet<String> = runs.iter().map(|r| r.log_name()).collect();
        assert_eq!(names.len(), runs.len(), "{scenario:?}: log names repeat");
        for n in 1..=8 {
            for r in &runs {
                let holders: Vec<usize> = (0..n)
                    .filter(|&k| r.in_shard(&Shard::new(k, n).unwrap()))
                    .collect();
                assert_eq!(holders, [r.shard(n)], "{} with {n} shards", r.log_name());
            }
        }
    }
    // The command line's plan, each shard listed by its own process: a partition of the
    // whole grid, the same assignment as the full plan's.
    let base = ["experiment", "exp4a", "--seeds", "1"];
    let all = planned(&base, &[]);
    assert_eq!(all.len(), 3 * 3 * 5);
    for n in 1..=8usize {
        let full = planned(&base, &["--shards", &n.to_string()]);
        let mut union = Vec::new();
        for k in 0..n {
            let part = planned(&base, &["--shard", &format!("{k}/{n}")]);
            assert!(part.iter().all(|(_, s)| *s == k));
            union.extend(part);
        }
        union.sort();
        let mut full_sorted = full.clone();
        full_sorted.sort();
        assert_eq!(union, full_sorted, "{n} shards");
        let names: BTreeSet<&String> = union.iter().map(|(l, _)| l).collect();
        assert_eq!(
            names.len(),
            all.len(),
            "{n} shards: a run in two shards or none"
        );
    }
}

fn mtimes(dir: &Path) -> Vec<(String, std::time::SystemTime)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                e.metadata().unwrap().modified().unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// `results.json` without what depends on how the grid was run.
fn comparable(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for k in ["wall_time_s", "jobs", "ran", "skipped"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn shards_rerun_as_no_ops_collect_names_missing_runs_and_merge_into_the_local_result() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sharded");
    let d = dir.to_str().unwrap();
    let grid = [
        "experiment",
        "exp1",
        "--seeds",
        "3",
        "--duration",
        "0.3",
        "--sweep",
        "control.contact_force=0.5,0.7",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        grid.iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let args = with(extra);
        palpate(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let plan = planned(&grid, &["--shards", "2"]);
    assert_eq!(plan.len(), 6);
    let shard0: BTreeSet<String> = plan
        .iter()
        .filter(|(_, s)| *s == 0)
        .map(|(l, _)| l.clone())
        .collect();
    let shard1: BTreeSet<String> = plan
        .iter()
        .filter(|(_, s)| *s == 1)
        .map(|(l, _)| l.clone())
        .collect();
    assert!(!shard0.is_empty() && !shard1.is_empty(), "{plan:?}");
    assert!(plan
        .iter()
        .all(|(l, _)| l.contains("_control.contact_force=0.")));

    // Shard 0 writes exactly its logs, and no tables (they are the collect step's).
    let out = run(&["--out-dir", d, "--shard", "0/2", "--jobs", "2", "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files: BTreeSet<String> = mtimes(&dir).into_iter().map(|(f, _)| f).collect();
    assert_eq!(files, shard0);
    let before = mtimes(&dir);
    // Its rerun is a no-op: nothing runs, no file changes.
    let out = run(&["--out-dir", d, "--shard", "0/2", "--jobs", "2", "--quiet"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(&format!("0 ran, {} up to date, 0 failed", shard0.len())),
        "{text}"
    );
    assert_eq!(mtimes(&dir), before);

    // Collecting with shard 1 missing names each of its runs, and writes nothing.
    let out = run(&["--out-dir", d, "--collect"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: ") && err.trim().lines().count() == 1,
        "{err}"
    );
    assert!(
        err.contains(&format!("{} of 6 runs", shard1.len())),
        "{err}"
    );
    for l in &shard1 {
        assert!(
            err.contains(&format!("{l} (missing)")),
            "{l} not named: {err}"
        );
    }
    for l in &shard0 {
        assert!(!err.contains(l.as_str()), "{l} named: {err}");
    }
    assert!(!dir.join("results.json").exists());

    // Shard 1, then the collect step: the tables of the whole grid.
    let out = run(&["--out-dir", d, "--shard", "1/2", "--jobs", "2", "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&["--out-dir", d, "--collect", "--jobs", "2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["ran"], 0);
    assert_eq!(results["skipped"], 6);
    assert_eq!(
        results["sweep"]["control.contact_force"],
        serde_json::json!(["0.5", "0.7"])
    );
    let groups = results["groups"].as_array().unwrap();
    let swept: Vec<&str> = groups
        .iter()
        .map(|g| g["sweep"]["control.contact_force"].as_str().unwrap())
        .collect();
    assert_eq!(swept, ["0.5", "0.7"]);
    assert!(groups.iter().all(|g| g["runs"] == 3 && g["failed"] == 0));
    let md = std::fs::read_to_string(dir.join("results.md")).unwrap();
    assert!(
        md.starts_with("| Object | Controller | Hand | control.contact_force | Runs |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",control.contact_force"));
    assert!(dir.join("fig5.svg").exists());

    // The same grid run locally in one go gives the same results.
    let local = tmp.path().join("local");
    let out = run(&[
        "--out-dir",
        local.to_str().unwrap(),
        "--jobs",
        "2",
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        comparable(&dir.join("results.json")),
        comparable(&local.join("results.json"))
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("results.md")).unwrap(),
        std::fs::read_to_string(local.join("results.md")).unwrap()
    );

    // A log that is not the run's (here: another run's) is named as unusable.
    let (victim, donor) = (plan[0].0.clone(), plan[1].0.clone());
    std::fs::copy(dir.join(&donor), dir.join(&victim)).unwrap();
    let out = run(&["--out-dir", d, "--collect"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("{victim} (the log is of another run")),
        "{err}"
    );
}

#[test]
fn bad_shards_and_sweeps_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    for (args, names) in [
        (vec!["--shard", "3/2"], "3/2"),
        (vec!["--shard", "0/0"], "0/0"),
        (vec!["--shard", "one/2"], "one/2"),
        (
            vec!["--sweep", "control.no_such_option=1,2"],
            "control.no_such_option",
        ),
        (vec!["--sweep", "control.contact_force=0.5,fast"], "fast"),
        (
            vec!["--sweep", "control.contact_force"],
            "control.contact_force",
        ),
        (
            vec!["--sweep", "control.contact_force=0.5,0.50"],
            "the same run",
        ),
        (
            vec![
                "--sweep",
                "control.contact_force=0.5",
                "--set",
                "control.contact_force=1",
            ],
            "--set",
        ),
        (vec!["--plan", "--shards", "0"], "--shards"),
    ] {
        let all: Vec<&str> = ["experiment", "exp2", "--out-dir", d]
            .into_iter()
            .chain(args.iter().copied())
            .collect();
        let out = palpate(&all);
        assert!(!out.status.success(), "{all:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.trim().lines().count() == 1,
            "{all:?}: {err}"
        );
        assert!(err.contains(names), "{all:?} does not name {names}: {err}");
        assert!(!err.contains("panicked"));
    }
    // Nothing ran.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
