//! Logs of the JSON era (log format 1, every channel JSON) keep working: the committed
//! `data/legacy/exp1-json.mcap` (0.5 s of Exp 1, seed 0, with dynamics, written by palpate
//! before the binary channels; regenerate with a build of that era:
//! `palpate run exp1 --seed 0 --duration 0.5 --log-dynamics --out data/legacy/exp1-json.mcap`)
//! reads, summarises, replays, re-simulates, diffs, reconstructs, exports and indexes, and
//! its re-simulation in today's format carries the same steps up to the round-off of the
//! controller's later rewrites (the same sets and phases at every step).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use palpate::log::{read_all, topic, LogReader};
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn legacy() -> PathBuf {
    Path::new(ROOT).join("data/legacy/exp1-json.mcap")
}

fn palpate(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs");
    assert!(
        out.status.success(),
        "palpate {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn a_json_era_log_reads_with_its_dynamics_and_footer() {
    let reader = LogReader::open(legacy()).unwrap();
    assert_eq!(reader.log_format(), 1);
    let log = read_all(legacy()).unwrap();
    assert!(log.damage.is_none(), "{:?}", log.damage);
    assert_eq!(log.steps.len(), 500);
    assert_eq!(log.dynamics.len(), 500);
    assert_eq!(log.footer.unwrap().steps, 500);
    assert!(log.steps.iter().any(|s| !s.contacts.is_empty()));
    let mcap_bytes = std::fs::read(legacy()).unwrap();
    let step = mcap::MessageStream::new(&mcap_bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == topic::STEP)
        .unwrap();
    assert_eq!(step.channel.message_encoding, topic::JSON);
}

#[test]
fn a_json_era_log_replays_resimulates_diffs_and_summarises_like_its_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let old = legacy();
    let old = old.to_str().unwrap();

    // The log was written before the tree-ordered factor of M and the half-solved
    // Algorithm 1 changed the controller's rounding (it cannot be rewritten: no build writes
    // format 1 any more): its torques replay within round-off.
    let replay = json(&palpate(
        d,
        &[
            "replay",
            old,
            "--check",
            "--tolerance",
            "1e-12",
            "--json",
            "--quiet",
        ],
    ));
    assert_eq!(replay["steps"], 500, "{replay}");

    // Re-simulated into today's format: the same steps up to that round-off (the same sets
    // and phases at every step).
    let resim = json(&palpate(
        d,
        &["resim", old, "--out", "new.mcap", "--json", "--quiet"],
    ));
    assert_eq!(LogReader::open(d.join("new.mcap")).unwrap().log_format(), 2);
    let diff = json(&palpate(d, &["diff", old, "new.mcap", "--json"]));
    assert_eq!(diff["steps"], serde_json::json!([500, 500]));
    for report in [&resim["diff"], &diff] {
        for f in report["fields"].as_array().unwrap() {
            let max = f["max_abs"].as_f64().unwrap();
            let exact =
                ["t", "sets", "phase", "object_pos"].contains(&f["field"].as_str().unwrap());
            let bound = if exact { 0.0 } else { 1e-9 };
            assert!(max <= bound, "{f}");
        }
    }

    // The same per-run figures and per-step table from both formats, up to round-off.
    let summary = |log: &str| {
        let mut s = json(&palpate(d, &["summary", log, "--json"]));
        s.as_object_mut().unwrap().remove("wall_time_s");
        s.as_object_mut().unwrap().remove("real_time_factor");
        s
    };
    let old_summary = summary(old);
    assert_eq!(old_summary["steps"], 500);
    assert_close(&old_summary, &summary("new.mcap"));
    let export = |log: &str| String::from_utf8(palpate(d, &["export", log]).stdout).unwrap();
    let (table, new_table) = (export(old), export("new.mcap"));
    assert_eq!(table.lines().count(), 501);
    for (a, b) in table.lines().zip(new_table.lines()) {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}"),
                _ => assert_eq!(x, y),
            }
        }
    }
}

/// Equal JSON values, numbers within a relative 1e-9.
fn assert_close(a: &Value, b: &Value) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(x, y)| assert_close(x, y));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
            x.iter().for_each(|(k, v)| assert_close(v, &y[k]));
        }
        _ => assert_eq!(a, b),
    }
}

#[test]
fn a_json_era_log_reconstructs_and_indexes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let recon = json(&palpate(
        d,
        &[
            "recon",
            legacy().to_str().unwrap(),
            "--out",
            "mesh.ply",
            "--json",
            "--depth",
            "5",
        ],
    ));
    assert!(recon["points"].as_u64().unwrap() > 0, "{recon}");

    std::fs::create_dir(d.join("runs")).unwrap();
    std::fs::copy(legacy(), d.join("runs/old.mcap")).unwrap();
    let out = palpate(d, &["dataset", "index", "runs", "--out", "cat.parquet"]);
    let report = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        report.contains("1 runs (1 read, 0 unchanged, 0 removed, 0 invalid)"),
        "{report}"
    );
    let rows = palpate(d, &["dataset", "query", "cat.parquet", "--where", "valid"]);
    let rows = String::from_utf8_lossy(&rows.stdout).into_owned();
    assert!(
        rows.contains("old.mcap") && rows.contains("1 rows"),
        "{rows}"
    );
}
