//! Behaviour of the `palpate` binary as a user sees it: every bad input gives one clear
//! `error:` line on stderr and a non-zero exit code, never a panic; a truncated log is still
//! summarised, with a warning; `run --json` and `summary --json` agree on the figures.
use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

/// Runs the built binary with `args` in the directory `dir`.
fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a failure reported as exactly one `error:` line naming the problem: every string of
/// `names` must appear in it (case-insensitively).
fn assert_one_line_error(out: &Output, names: &[&str]) -> String {
    let err = stderr(out);
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        !out.status.success() && out.status.code().is_some(),
        "expected a non-zero exit code, got {:?}; stderr: {err}",
        out.status
    );
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr, got: {err:?}");
    let line = lines[0];
    assert!(line.starts_with("error: "), "{line}");
    for name in names {
        assert!(
            line.to_lowercase().contains(&name.to_lowercase()),
            "the error does not name `{name}`: {line}"
        );
    }
    line.to_string()
}

#[test]
fn an_unknown_scenario_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(dir.path(), &["run", "nope", "--out", "x.mcap"]);
    assert_one_line_error(&out, &["unknown scenario", "nope", "exp1"]);
    assert!(
        !dir.path().join("x.mcap").exists(),
        "no log for a failed run"
    );
}

#[test]
fn an_unknown_hand_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(
        dir.path(),
        &["run", "exp1", "--hand", "hand9", "--out", "x.mcap"],
    );
    assert_one_line_error(&out, &["unknown hand", "hand9", "allegro"]);
    assert!(!dir.path().join("x.mcap").exists());
}

#[test]
fn a_missing_config_file_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(
        dir.path(),
        &["run", "exp1", "--config", "absent.toml", "--out", "x.mcap"],
    );
    assert_one_line_error(&out, &["config", "absent.toml"]);
    assert!(!dir.path().join("x.mcap").exists());
}

#[test]
fn malformed_config_files_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &[&str]); 4] = [
        ("syntax.toml", "this is [ not toml\n", &["syntax.toml"]),
        (
            "unknown.toml",
            "[control]\nbogus = 1\n",
            &["unknown.toml", "bogus"],
        ),
        (
            "table.toml",
            "[nonsense]\nx = 1\n",
            &["table.toml", "nonsense"],
        ),
        (
            "type.toml",
            "[control]\ncontact_force = \"big\"\n",
            &["type.toml", "invalid type"],
        ),
    ];
    for (file, text, names) in cases {
        std::fs::write(dir.path().join(file), text).unwrap();
        let out = palpate(
            dir.path(),
            &["run", "exp1", "--config", file, "--out", "x.mcap"],
        );
        let line = assert_one_line_error(&out, names);
        assert!(line.contains("config"), "{file}: {line}");
        assert!(!dir.path().join("x.mcap").exists(), "{file}");
    }
}

#[test]
fn an_out_of_range_config_value_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("neg.toml"),
        "[control]\ncontact_force = -1.0\n",
    )
    .unwrap();
    let out = palpate(
        dir.path(),
        &["run", "exp1", "--config", "neg.toml", "--out", "x.mcap"],
    );
    assert_one_line_error(&out, &["contact_force"]);
}

#[test]
fn an_unwritable_output_path_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(
        dir.path(),
        &[
            "run",
            "exp1",
            "--duration",
            "0.3",
            "--out",
            "/nonexistent-dir/x.mcap",
        ],
    );
    assert_one_line_error(&out, &["/nonexistent-dir/x.mcap"]);
}

#[test]
fn summary_of_a_missing_file_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(dir.path(), &["summary", "absent.mcap"]);
    assert_one_line_error(&out, &["absent.mcap"]);
    let out = palpate(dir.path(), &["summary", "absent.mcap", "--json"]);
    assert_one_line_error(&out, &["absent.mcap"]);
    assert!(stdout(&out).is_empty(), "no JSON for a failure");
}

#[test]
fn summary_of_a_file_that_is_not_mcap_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    // splitmix64 bytes: no chance of an MCAP magic.
    let mut x = 0x1234_5678_u64;
    let bytes: Vec<u8> = (0..20_000)
        .map(|_| {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)) as u8
        })
        .collect();
    std::fs::write(dir.path().join("random.mcap"), &bytes).unwrap();
    let out = palpate(dir.path(), &["summary", "random.mcap"]);
    assert_one_line_error(&out, &["random.mcap", "not an MCAP file"]);

    std::fs::write(dir.path().join("empty.mcap"), b"").unwrap();
    let out = palpate(dir.path(), &["summary", "empty.mcap"]);
    assert_one_line_error(&out, &["empty.mcap", "empty"]);
}

/// Runs `palpate run exp1 --duration <d> --json --out <file>` and returns its JSON.
fn run_json(dir: &Path, duration: &str, file: &str) -> Value {
    let out = palpate(
        dir,
        &[
            "run",
            "exp1",
            "--duration",
            duration,
            "--json",
            "--quiet",
            "--out",
            file,
        ],
    );
    let err = stderr(&out);
    assert!(out.status.success(), "run failed: {err}");
    assert!(!err.contains("panicked"), "{err}");
    serde_json::from_str(&stdout(&out)).unwrap_or_else(|e| panic!("run --json: {e}"))
}

fn summary_json(dir: &Path, file: &str) -> (Value, String) {
    let out = palpate(dir, &["summary", file, "--json"]);
    let err = stderr(&out);
    assert!(out.status.success(), "summary failed: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let v = serde_json::from_str(&stdout(&out)).unwrap_or_else(|e| panic!("summary --json: {e}"));
    (v, err)
}

fn number(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number in {v}", path.join(".")))
}

#[test]
fn run_json_has_the_documented_keys_and_summary_agrees_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_json(dir.path(), "0.3", "run.mcap");
    for key in [
        "scenario",
        "controller",
        "hand",
        "object",
        "seed",
        "steps",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
    ] {
        assert!(run.get(key).is_some(), "no `{key}` in {run}");
    }
    for (key, fields) in [
        ("contacts", &["mean", "std", "min", "max"][..]),
        ("max_force_n", &["mean", "std", "max"][..]),
        ("avg_force_n", &["mean", "std"][..]),
    ] {
        for f in fields {
            number(&run, &[key, f]);
        }
    }
    assert_eq!(run["scenario"], "exp1");
    assert_eq!(run["controller"], "active");
    assert_eq!(run["hand"], "allegro");
    assert_eq!(run["object"], "spheres");
    assert_eq!(run["seed"], 0);
    assert_eq!(run["steps"], 300);
    assert!((number(&run, &["sim_time_s"]) - 0.3).abs() < 1e-9);
    let wall = number(&run, &["wall_time_s"]);
    let rtf = number(&run, &["real_time_factor"]);
    assert!(wall > 0.0 && (rtf - 0.3 / wall).abs() < 1e-6 * rtf, "{run}");
    assert_eq!(run["truncated"], false);

    let (summary, err) = summary_json(dir.path(), "run.mcap");
    assert!(
        err.trim().is_empty(),
        "no warning for a complete log: {err}"
    );
    assert_same_figures(&run, &summary);
}

/// The figures `palpate summary` recomputes from the log must be the run's, exactly.
fn assert_same_figures(run: &Value, summary: &Value) {
    for key in [
        "scenario",
        "controller",
        "hand",
        "object",
        "seed",
        "steps",
        "sim_time_s",
        "contacts",
        "desired_contacts",
        "max_force_n",
        "avg_force_n",
        "steps_in_contact",
        "truncated",
    ] {
        assert_eq!(run[key], summary[key], "`{key}` differs");
    }
}

#[test]
fn summary_agrees_with_run_on_a_run_with_contacts() {
    let dir = tempfile::tempdir().unwrap();
    // Exp 1 touches the shape within its first half second.
    let run = run_json(dir.path(), "0.5", "run.mcap");
    assert_eq!(run["steps"], 500);
    assert!(
        number(&run, &["contacts", "max"]) >= 1.0,
        "no contact: {run}"
    );
    assert!(number(&run, &["max_force_n", "max"]) > 0.0, "{run}");
    let (summary, _) = summary_json(dir.path(), "run.mcap");
    assert_same_figures(&run, &summary);
}

/// Needs `palpate run` to write the log footer (src/scenario/run.rs, `LogWriter::write_footer`).
#[test]
fn summary_reports_the_wall_time_recorded_by_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_json(dir.path(), "0.3", "run.mcap");
    let (summary, _) = summary_json(dir.path(), "run.mcap");
    let wall = number(&run, &["wall_time_s"]);
    let logged = summary["wall_time_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("the log records no wall time: {summary}"));
    assert!((logged - wall).abs() < 1e-3, "run {wall} s, log {logged} s");
    assert!(number(&summary, &["real_time_factor"]) > 0.0);
}

#[test]
fn summary_of_a_truncated_log_warns_and_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    run_json(dir.path(), "0.3", "run.mcap");
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    std::fs::write(dir.path().join("cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();

    let (summary, err) = summary_json(dir.path(), "cut.mcap");
    assert_eq!(summary["truncated"], true, "{summary}");
    assert_eq!(summary["scenario"], "exp1", "the header survives the cut");
    assert!(summary["steps"].as_u64().unwrap() < 300, "{summary}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("warning: ") && lines[0].contains("truncated"),
        "{err}"
    );
    assert!(lines[0].contains("cut.mcap"), "{err}");

    // The text form says so too.
    let out = palpate(dir.path(), &["summary", "cut.mcap"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("truncated"));
    assert!(stdout(&out).contains("truncated"), "{}", stdout(&out));
}

#[test]
fn help_works_for_every_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &[&str]); 4] = [
        (&["--help"], &["run", "summary", "bench"]),
        (
            &["run", "--help"],
            &["--duration", "--hand", "--config", "--out", "--json"],
        ),
        (&["summary", "--help"], &["--json"]),
        (&["bench", "--help"], &["--steps", "--sim-seconds"]),
    ];
    for (args, names) in cases {
        let out = palpate(dir.path(), args);
        let text = stdout(&out);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        assert!(text.contains("Usage"), "{args:?}: {text}");
        for n in names {
            assert!(text.contains(n), "{args:?} does not mention {n}: {text}");
        }
    }
}
