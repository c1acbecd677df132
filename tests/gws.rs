//! `palpate metrics gws`: from a contacts file and from a log, and its errors.
use std::path::Path;
use std::process::{Command, Output};

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

const CUBE: &str = r#"{"center": [0, 0, 0], "contacts": [
  {"position": [0.05, 0, 0], "normal": [-1, 0, 0]}, {"position": [-0.05, 0, 0], "normal": [1, 0, 0]},
  {"position": [0, 0.05, 0], "normal": [0, -1, 0]}, {"position": [0, -0.05, 0], "normal": [0, 1, 0]},
  {"position": [0, 0, 0.05], "normal": [0, 0, -1]}, {"position": [0, 0, -0.05], "normal": [0, 0, 1]}]}"#;

#[test]
fn contacts_file_gives_volume_epsilon_and_closure() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cube.json"), CUBE).unwrap();
    let out = palpate(dir.path(), &["metrics", "gws", "--contacts", "cube.json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Six face-centre contacts of a cube, μ = 0.5, 8 edges: ε = μ √(2/3) = 1/√6 (derived in
    // the gws module's tests).
    assert!(
        (v["epsilon"].as_f64().unwrap() - 1.0 / 6f64.sqrt()).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(v["force_closure"], true);
    assert!(v["volume"].as_f64().unwrap() > 0.0);
    // Frictionless: six contacts cannot resist torques about the axes: no closure.
    let out = palpate(
        dir.path(),
        &["metrics", "gws", "--contacts", "cube.json", "--mu", "0"],
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["force_closure"], false);
    assert_eq!(v["epsilon"], 0.0);
    assert_eq!(v["volume"], 0.0);
    assert!(String::from_utf8_lossy(&out.stderr).contains("note"));
}

/// `--convention simox` measures ε from the centroid of the hull's vertices: on the
/// scripts' example grasp (not in force closure at μ 0.5) it is the numpy/scipy
/// reference's 0.0710797 where the origin's ε is 0; volume and closure are unchanged.
#[test]
fn simox_convention_measures_epsilon_from_the_hull_centroid() {
    let dir = tempfile::tempdir().unwrap();
    let example =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/gws-conventions-example.json");
    let file = example.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["metrics", "gws", "--contacts", file];
        args.extend_from_slice(extra);
        let out = palpate(dir.path(), &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let origin = run(&[]);
    let simox = run(&["--convention", "simox"]);
    assert_eq!(origin["epsilon"], 0.0);
    assert_eq!(origin["convention"], "ferrari-canny");
    assert_eq!(simox["convention"], "simox");
    assert!(
        (simox["epsilon"].as_f64().unwrap() - 0.07107967193890757).abs() < 1e-9,
        "{simox}"
    );
    assert_eq!(simox["volume"], origin["volume"]);
    assert_eq!(simox["force_closure"], false);
    let only = run(&["--convention", "simox", "--only", "epsilon"]);
    assert_eq!(only["epsilon"], simox["epsilon"]);
    assert!(only.get("volume").is_none());
    let bad = palpate(
        dir.path(),
        &[
            "metrics",
            "gws",
            "--contacts",
            file,
            "--convention",
            "graspit",
        ],
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("simox"));
}

#[test]
fn a_logged_step_is_evaluated_about_the_objects_centre_of_mass() {
    let dir = tempfile::tempdir().unwrap();
    let log = palpate::replay::golden::spec("exp1")
        .unwrap()
        .path(&palpate::replay::golden::default_dir());
    let out = palpate(
        dir.path(),
        &["metrics", "gws", log.to_str().unwrap(), "--at", "1.5"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["object"], "spheres");
    assert!(v["t"].as_f64().unwrap() <= 1.5 && v["t"].as_f64().unwrap() > 1.49);
    assert!(v["contacts"].as_u64().unwrap() >= 1);
    for key in [
        "volume",
        "epsilon",
        "force_closure",
        "torque_scale",
        "center",
    ] {
        assert!(v.get(key).is_some(), "{key} missing in {v}");
    }
    // Before the first step there is nothing to evaluate.
    let out = palpate(
        dir.path(),
        &["metrics", "gws", log.to_str().unwrap(), "--at=-1"],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no step at or before"));
}

#[test]
fn malformed_contacts_and_bad_numbers_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, expected) in [
        ("short.json", r#"{"center": [0, 0]}"#, "malformed"),
        (
            "zero.json",
            r#"{"center": [0,0,0], "contacts": [{"position": [1,0,0], "normal": [0,0,0]}, {"position": [0,1,0], "normal": [0,-1,0]}]}"#,
            "contact 0",
        ),
        (
            "inf.json",
            r#"{"center": [0,0,0], "contacts": [{"position": [1e999,0,0], "normal": [1,0,0]}, {"position": [0,1,0], "normal": [0,-1,0]}]}"#,
            "out of range",
        ),
        (
            "nan.json",
            r#"{"center": [0,0,0], "contacts": [{"position": [null,0,0], "normal": [1,0,0]}]}"#,
            "malformed",
        ),
    ] {
        std::fs::write(dir.path().join(name), text).unwrap();
        let out = palpate(dir.path(), &["metrics", "gws", "--contacts", name]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}");
        assert!(
            err.contains(name) && err.contains(expected),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = palpate(
        dir.path(),
        &["metrics", "gws", "--contacts", "missing.json"],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.json"));
    std::fs::write(dir.path().join("cube.json"), CUBE).unwrap();
    let out = palpate(
        dir.path(),
        &["metrics", "gws", "--contacts", "cube.json", "--edges", "2"],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("edges"));
}

/// One grasp per line, compact (JSON lines).
fn compact(text: &str) -> String {
    serde_json::to_string(&serde_json::from_str::<serde_json::Value>(text).unwrap()).unwrap()
}

#[test]
fn a_file_of_many_grasps_prints_one_result_per_grasp() {
    let dir = tempfile::tempdir().unwrap();
    let tilted = CUBE.replace("\"normal\": [-1, 0, 0]", "\"normal\": [-1, 0.2, 0]");
    let lines = format!(
        "{}\n{}\n{}\n",
        compact(CUBE),
        compact(&tilted),
        compact(CUBE)
    );
    std::fs::write(dir.path().join("grasps.jsonl"), &lines).unwrap();
    std::fs::write(
        dir.path().join("grasps.json"),
        format!("[{CUBE}, {tilted}, {CUBE}]"),
    )
    .unwrap();
    let single = palpate(dir.path(), &["metrics", "gws", "--contacts", "cube.json"]);
    assert!(!single.status.success(), "no cube.json yet");
    std::fs::write(dir.path().join("cube.json"), CUBE).unwrap();
    let single = palpate(dir.path(), &["metrics", "gws", "--contacts", "cube.json"]);
    let single: serde_json::Value = serde_json::from_slice(&single.stdout).unwrap();
    for file in ["grasps.jsonl", "grasps.json"] {
        let out = palpate(dir.path(), &["metrics", "gws", "--contacts", file]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let results: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(results.len(), 3, "{file}: {text}");
        // The same grasp gives the same result as alone; the tilted one differs.
        assert_eq!(results[0], single, "{file}");
        assert_eq!(results[2], single, "{file}");
        assert_ne!(results[1]["epsilon"], single["epsilon"], "{file}");
        assert!(results[1]["volume"].as_f64().unwrap() > 0.0);
    }

    // --only epsilon: the same ε, no volume, and the facet normal whose support it is.
    let out = palpate(
        dir.path(),
        &[
            "metrics",
            "gws",
            "--contacts",
            "cube.json",
            "--only",
            "epsilon",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let eps: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(eps.get("volume").is_none(), "{eps}");
    assert_eq!(eps["epsilon"], single["epsilon"]);
    assert_eq!(eps["epsilon_direction"], single["epsilon_direction"]);
    assert_eq!(eps["epsilon_direction"].as_array().unwrap().len(), 6);
    let out = palpate(
        dir.path(),
        &[
            "metrics",
            "gws",
            "--contacts",
            "grasps.jsonl",
            "--only",
            "epsilon",
        ],
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 3, "{text}");
    assert!(text.lines().all(|l| !l.contains("volume")), "{text}");

    // A bad grasp in a batch is an error naming it.
    let bad = CUBE.replace("\"normal\": [0, 0, 1]", "\"normal\": [0, 0, 0]");
    std::fs::write(
        dir.path().join("bad.jsonl"),
        format!("{}\n{}\n", compact(CUBE), compact(&bad)),
    )
    .unwrap();
    let out = palpate(dir.path(), &["metrics", "gws", "--contacts", "bad.jsonl"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.jsonl") && err.contains("grasp 1: contact 5"),
        "{err}"
    );
    // A malformed second line names its line.
    std::fs::write(
        dir.path().join("broken.jsonl"),
        format!(
            "{}\n{{\"center\": [0, 0, 0], \"contacts\": [}}\n",
            compact(CUBE)
        ),
    )
    .unwrap();
    let out = palpate(
        dir.path(),
        &["metrics", "gws", "--contacts", "broken.jsonl"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("line 2"), "{err}");
    // --only needs --contacts.
    let out = palpate(dir.path(), &["metrics", "gws", "--only", "epsilon"]);
    assert!(!out.status.success());
}
