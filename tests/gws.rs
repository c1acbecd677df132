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
