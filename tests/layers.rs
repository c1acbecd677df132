//! The library's layering: `scripts/check-layers.py` on `src/` finds no import cycle among
//! the top-level modules (a lower module importing a higher one) nor among the files of a
//! folder (but the known ones), and on a made-up crate it does find the cycles, names their
//! edges and ignores test code. Needs `python3`; without
//! it the tests say so and pass (the check itself is Python standard library only).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/check-layers.py")
}

/// `python3 scripts/check-layers.py ARGS`, or `None` (with a message) without python3.
fn check_layers(args: &[&str]) -> Option<Output> {
    match Command::new("python3").arg(script()).args(args).output() {
        Ok(out) => Some(out),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("SKIPPED: python3 is not installed, scripts/check-layers.py was not run");
            None
        }
        Err(e) => panic!("cannot run python3: {e}"),
    }
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn the_library_modules_form_a_dag() {
    let Some(out) = check_layers(&["--root", env!("CARGO_MANIFEST_DIR")]) else {
        return;
    };
    let stdout = text(&out.stdout);
    assert!(
        out.status.success(),
        "scripts/check-layers.py failed (a lower module imports a higher one):\n{stdout}{}",
        text(&out.stderr)
    );
    // The bottom and the top of the layers as the architecture chapter draws them.
    let layer = |m: &str| {
        stdout
            .lines()
            .find(|l| {
                l.split(':')
                    .nth(1)
                    .is_some_and(|ms| ms.split_whitespace().any(|x| x == m))
            })
            .and_then(|l| l.split(':').next())
            .and_then(|n| n.trim().parse::<usize>().ok())
            .unwrap_or_else(|| panic!("no layer for {m} in:\n{stdout}"))
    };
    // The drawings of the architecture chapter and of lib.rs are the script's layers.
    let listed: Vec<String> = stdout
        .lines()
        .take_while(|l| !l.is_empty())
        .filter_map(|l| l.split_once(':'))
        .filter(|(n, _)| n.trim().parse::<usize>().is_ok())
        .map(|(n, ms)| {
            format!(
                "{} {}",
                n.trim(),
                ms.split_whitespace().collect::<Vec<_>>().join(" ")
            )
        })
        .collect();
    assert!(!listed.is_empty(), "no layers in:\n{stdout}");
    for (file, prefix) in [("book/src/architecture.md", ""), ("src/lib.rs", "//!")] {
        let text =
            std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
        let mut drawn: Vec<String> = text
            .lines()
            .map(|l| l.strip_prefix(prefix).unwrap_or(l).trim())
            .skip_while(|l| !l.starts_with("```text"))
            .skip(1)
            .take_while(|l| !l.starts_with("```"))
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .collect();
        drawn.reverse();
        assert_eq!(
            drawn, listed,
            "{file}'s layer drawing is not scripts/check-layers.py's"
        );
    }
    assert_eq!(layer("model"), 0);
    assert!(layer("log") < layer("live"));
    assert!(layer("log") < layer("metrics"));
    assert!(layer("metrics") < layer("scenario"));
    assert!(layer("scenario") < layer("experiment"));
}

/// Writes `files` (path, text) under a fresh directory and returns it.
fn crate_of(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let root = std::env::temp_dir().join(format!("palpate-layers-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    for (path, body) in files {
        let p = root.join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, body).unwrap();
    }
    root
}

#[test]
fn a_cycle_is_found_and_named_and_test_code_is_left_out() {
    let root = crate_of(
        "cycle",
        &[
            ("src/lib.rs", "pub mod low;\npub mod high;\npub mod top;\n"),
            // low -> high through a nested use group: the upward import.
            (
                "src/low/mod.rs",
                "//! use crate::top::X; in a comment does not count\nmod a;\npub use a::A;\n",
            ),
            (
                "src/low/a.rs",
                "use crate::{high::{self, H as Hi}};\npub struct A;\n\
                 const S: &str = \"crate::top::T\";\n\
                 #[cfg(test)]\nmod tests {\n    use crate::top::T;\n}\n",
            ),
            ("src/high.rs", "use crate::low::A;\npub struct H;\n"),
            ("src/top.rs", "pub struct T(crate::high::H);\n"),
        ],
    );
    let Some(out) = check_layers(&["--root", root.to_str().unwrap()]) else {
        return;
    };
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}{}", text(&out.stderr));
    assert!(
        stdout.contains("import cycle among modules high, low"),
        "{stdout}"
    );
    assert!(stdout.contains("low -> high  (src/low/a.rs)"), "{stdout}");
    assert!(stdout.contains("high -> low  (src/high.rs)"), "{stdout}");
    // The comment, the string and the test module name `top`; none of them is an import.
    let edges = check_layers(&["--root", root.to_str().unwrap(), "--edges", "low", "top"]).unwrap();
    assert_eq!(text(&edges.stdout).trim(), "src/low/a.rs (test code)");

    // Without the upward import the same crate is layered low, high, top.
    std::fs::write(root.join("src/low/a.rs"), "pub struct A;\n").unwrap();
    let out = check_layers(&["--root", root.to_str().unwrap()]).unwrap();
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains(" 0: low\n"), "{stdout}");
    assert!(stdout.contains(" 1: high\n"), "{stdout}");
    assert!(stdout.contains(" 2: top\n"), "{stdout}");

    // Two files of one folder that import each other (through mod.rs's re-export) fail it.
    std::fs::write(
        root.join("src/low/mod.rs"),
        "mod a;\nmod b;\npub use a::A;\npub use b::B;\n",
    )
    .unwrap();
    std::fs::write(root.join("src/low/a.rs"), "pub struct A(super::B);\n").unwrap();
    std::fs::write(
        root.join("src/low/b.rs"),
        "pub struct B(Box<super::a::A>);\n",
    )
    .unwrap();
    let out = check_layers(&["--root", root.to_str().unwrap()]).unwrap();
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("error: import cycle among the files of src/low: a, b:"),
        "{stdout}"
    );
    assert!(stdout.contains("a -> b  (src/low/a.rs)"), "{stdout}");
    let _ = std::fs::remove_dir_all(&root);
}
