//! Behaviour of the `palpate` binary as a user sees it: every bad input gives one clear
//! `error:` line on stderr and a non-zero exit code, never a panic; a truncated log is still
//! summarised, with a warning; `run --json` and `summary --json` agree on the figures; user
//! mesh objects load, collide, cache, replay and reconstruct, and bad meshes are one-line
//! errors.
use std::path::Path;
use std::process::{Command, Output};

use palpate::model::MeshObjectOptions;
use palpate::object_file::{load_mesh_object, CacheOutcome};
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

/// A log needs a file: /dev/null (no file positions) is a clear error, not a panic inside
/// the MCAP writer.
#[test]
fn a_log_to_a_device_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = palpate(
        dir.path(),
        &["run", "exp1", "--duration", "0.01", "--out", "/dev/null"],
    );
    assert_one_line_error(&out, &["/dev/null", "not a regular file"]);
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
        (
            &["bench", "--help"],
            &["--steps", "--sim-seconds", "--replay", "--recon"],
        ),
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

// User mesh objects (`--object-mesh`) on meshes the project has never seen elsewhere: a
// torus and a mug generated by `palpate object generate`, written as STL, OBJ and PLY. MuJoCo
// collides with their convex hulls (the hand touches the torus, the contacts lie on the true
// mesh), the decomposition is cached by content and its error reported and bounded, a
// mesh-object log replays bit-identically and is reconstructed against its embedded truth
// without the file, and bad meshes give one clear error line or a warning with counts.

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "failed: {}", stderr(out));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn generate(dir: &Path, shape: &str, file: &str) {
    ok(&palpate(dir, &["object", "generate", shape, "--out", file]));
}

#[test]
fn mesh_objects_decompose_with_a_bounded_error_and_a_cache_by_content() {
    let dir = tempfile::tempdir().unwrap();
    for (shape, file) in [("torus", "torus.obj"), ("mug", "mug.ply")] {
        generate(dir.path(), shape, file);
        let path = dir.path().join(file);
        let opts = MeshObjectOptions::new(path.display().to_string(), 1.0);
        let first = load_mesh_object(&opts).unwrap();
        assert!(
            matches!(first.cache, CacheOutcome::Written(_)),
            "{:?}",
            first.cache
        );
        assert!(first.warnings.is_empty(), "{:?}", first.warnings);
        let r = *first.report();
        eprintln!("{shape}: {}", r.to_line());
        assert!(
            r.hulls >= 2,
            "{shape}: a non-convex shape needs several hulls"
        );
        assert!(
            (0.95..1.25).contains(&r.volume_ratio()),
            "{shape}: hull volume {} of the mesh's",
            r.volume_ratio()
        );
        assert!(r.hull_to_mesh_mean_mm < 1.5, "{shape}: {}", r.to_line());
        assert!(r.mesh_to_hull_mean_mm < 1.5, "{shape}: {}", r.to_line());
        assert!(r.hull_to_mesh_max_mm < 12.0, "{shape}: {}", r.to_line());
        // Same bytes and options: a cache hit with the same hulls.
        let second = load_mesh_object(&opts).unwrap();
        assert!(
            matches!(second.cache, CacheOutcome::Hit(_)),
            "{:?}",
            second.cache
        );
        assert_eq!(second.options, first.options);
        // Another scale is another key.
        let scaled = load_mesh_object(&MeshObjectOptions::new(opts.file.clone(), 1.1)).unwrap();
        assert!(matches!(scaled.cache, CacheOutcome::Written(_)));
    }
}

#[test]
fn mesh_object_run_touches_the_torus_replays_and_reconstructs_without_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    generate(d, "torus", "torus.stl");
    let run = |out: &str| {
        palpate(
            d,
            &[
                "run",
                "exp1",
                "--object-mesh",
                "torus.stl",
                "--duration",
                "2",
                "--quiet",
                "--json",
                "--out",
                out,
            ],
        )
    };
    let first = run("a.mcap");
    let summary: Value = serde_json::from_str(&ok(&first)).unwrap();
    assert!(
        stderr(&first).contains("hulls cached in"),
        "{}",
        stderr(&first)
    );
    assert!(
        stderr(&first).contains("convex hulls"),
        "{}",
        stderr(&first)
    );
    assert!(
        summary["steps_in_contact"].as_u64().unwrap_or(0) > 0,
        "the hand never touched the torus: {summary}"
    );
    // The second run reads the hulls from the cache and makes the same log.
    let second = run("b.mcap");
    ok(&second);
    assert!(
        stderr(&second).contains("hulls from the cache"),
        "{}",
        stderr(&second)
    );
    ok(&palpate(d, &["diff", "a.mcap", "b.mcap"]));
    // An experiment grid of the mesh; its second call finds its log up to date.
    let grid = [
        "experiment",
        "exp1",
        "--object-mesh",
        "torus.stl",
        "--seeds",
        "1",
        "--duration",
        "0.2",
        "--out-dir",
        "grid",
        "--jobs",
        "1",
        "--quiet",
    ];
    ok(&palpate(d, &grid));
    assert!(d
        .join("grid/exp1_mesh-torus_active_allegro_s0.mcap")
        .exists());
    assert!(ok(&palpate(d, &grid)).contains("1 up to date"));

    // Without the mesh file or its cache.
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("torus.stl")
        {
            std::fs::remove_file(p).unwrap();
        }
    }
    ok(&palpate(d, &["replay", "a.mcap", "--check"]));

    // The contacts lie on the true surface (MuJoCo collides the hulls, which hug it).
    let log = palpate::recon::cloud_from_log(&d.join("a.mcap")).unwrap();
    assert!(log.cloud.len() > 50, "{} contacts", log.cloud.len());
    let truth = palpate::recon::truth_for(&log.header, log.frame, None)
        .unwrap()
        .expect("the log embeds its truth");
    let mut dist =
        palpate::recon::distance::points_to_mesh_distances(&log.cloud.points, &truth.mesh).unwrap();
    dist.sort_by(f64::total_cmp);
    let p95 = dist[dist.len() * 95 / 100];
    assert!(
        p95 < 0.004,
        "95 % of the contacts within {:.1} mm of the mesh",
        p95 * 1e3
    );

    // recon uses the embedded truth; --object-mesh with the (regenerated) file agrees.
    let rec: Value = serde_json::from_str(&ok(&palpate(
        d,
        &[
            "recon", "a.mcap", "--out", "r.ply", "--json", "--depth", "5",
        ],
    )))
    .unwrap();
    assert_eq!(rec["truth"], serde_json::json!({"embedded": "mesh:torus"}));
    assert!(rec["coverage"].as_f64().unwrap() > 0.0, "{rec}");
    generate(d, "torus", "torus.stl");
    let by_file: Value = serde_json::from_str(&ok(&palpate(
        d,
        &[
            "recon",
            "a.mcap",
            "--out",
            "r.ply",
            "--json",
            "--depth",
            "5",
            "--object-mesh",
            "torus.stl",
        ],
    )))
    .unwrap();
    assert_eq!(by_file["coverage"], rec["coverage"]);
}

#[test]
fn bad_object_meshes_are_one_line_errors_or_warnings_with_counts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tet = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\n";
    let faces = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    std::fs::write(d.join("nan.obj"), format!("{}v nan 0 0\n{faces}", tet)).unwrap();
    std::fs::write(d.join("tet.obj"), format!("{tet}{faces}")).unwrap();
    std::fs::write(
        d.join("open.obj"),
        format!("{tet}f 1 3 2\nf 1 2 4\nf 1 4 3\n"),
    )
    .unwrap();
    std::fs::write(
        d.join("degenerate.obj"),
        format!("{tet}v 0.1 0 0\n{faces}f 1 2 5\n"),
    )
    .unwrap();
    let run = |args: &[&str]| {
        let mut a = vec![
            "run",
            "exp1",
            "--duration",
            "0.01",
            "--quiet",
            "--out",
            "x.mcap",
        ];
        a.extend_from_slice(args);
        palpate(d, &a)
    };
    assert_one_line_error(&run(&["--object-mesh", "nan.obj"]), &["nan.obj"]);
    assert_one_line_error(&run(&["--object-mesh", "missing.stl"]), &["missing.stl"]);
    assert_one_line_error(
        &run(&["--object-mesh", "tet.obj", "--object-scale", "100"]),
        &["tet.obj", "10.000 m across", "limit of 5 m"],
    );
    assert_one_line_error(
        &run(&[
            "--object-mesh",
            "tet.obj",
            "--set",
            "object_mesh.limits.max_faces=3",
        ]),
        &["tet.obj", "4 faces", "limit of 3"],
    );
    assert_one_line_error(
        &run(&["--object-mesh", "tet.obj", "--object-pose", "1,2,3"]),
        &["--object-pose", "7 numbers"],
    );
    assert_one_line_error(
        &palpate(
            d,
            &[
                "run",
                "exp2",
                "--object-mesh",
                "tet.obj",
                "--quiet",
                "--out",
                "x.mcap",
            ],
        ),
        &["exp1 and exp3", "exp2"],
    );
    let open = run(&["--object-mesh", "open.obj"]);
    ok(&open);
    assert!(
        stderr(&open).contains("not closed: 3 boundary edges"),
        "{}",
        stderr(&open)
    );
    // The OBJ's fifth vertex duplicates the second; the face through both has no area.
    let degenerate = run(&["--object-mesh", "degenerate.obj"]);
    ok(&degenerate);
    let err = stderr(&degenerate);
    assert!(err.contains("merged 1 duplicate vertices"), "{err}");
    assert!(err.contains("dropped 1 degenerate"), "{err}");
}
