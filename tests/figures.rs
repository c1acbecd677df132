//! `palpate figure` and [`palpate::plot`]: every figure renders to a well-formed SVG with
//! its labels and to a PNG of the figure's size, from small synthetic logs of Exp 1, 2 and
//! 3; bad inputs (no run, unreadable run, wrong scenario, one controller, unknown
//! controller, no contact, wrong extension) are clear errors.
//!
//! To look at the figures: `PALPATE_KEEP_FIGURES=DIR cargo test --test figures` copies
//! each rendered SVG and PNG into DIR.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use palpate::log::{ContactRecord, LogWriter, RunFooter, RunHeader, StepFrame, WriterOptions};
use palpate::plot::{self, FigureKind, ImageFormat, PlotError};

struct Run<'a> {
    scenario: &'a str,
    controller: &'a str,
    hand: &'a str,
    object: &'a str,
    seed: u64,
}

impl Default for Run<'_> {
    fn default() -> Self {
        Run {
            scenario: "exp1",
            controller: "active",
            hand: "allegro",
            object: "spheres",
            seed: 1,
        }
    }
}

fn header(r: &Run) -> RunHeader {
    RunHeader {
        program: "palpate".into(),
        version: palpate::VERSION.into(),
        scenario: r.scenario.into(),
        controller: r.controller.into(),
        hand: r.hand.into(),
        object: r.object.into(),
        seed: r.seed,
        dt: 0.001,
        duration: 0.2,
        options_toml: "[control]\ncontact_force = 0.5\n".into(),
        robot_json: "{}".into(),
        model_xml: String::new(),
        task_json: String::new(),
        object_pos: [0.0; 3],
        object_quat: [1.0, 0.0, 0.0, 0.0],
    }
}

/// Writes a 200-step log whose contacts and forces vary with the step and `scale`; with
/// `touch = false`, no step has a contact.
fn write_run(dir: &Path, name: &str, r: &Run, scale: f64, touch: bool) -> PathBuf {
    let path = dir.join(name);
    let h = header(r);
    // Chunks of 16 kB, so that even the short runs have a few.
    let opts = WriterOptions {
        chunk_size: 16 << 10,
        ..WriterOptions::default()
    };
    let mut w = LogWriter::create(&path, &h, &[], opts).unwrap();
    let steps = 200;
    for i in 0..steps {
        let n = if touch {
            (i * 7 + r.seed as usize) % 5
        } else {
            0
        };
        let contacts = (0..n)
            .map(|link| ContactRecord {
                link,
                link_name: format!("link_{link}"),
                pos: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
                force: scale * (0.3 + 0.1 * ((i + 3 * link) % 9) as f64),
                desired: link % 3 != 2,
            })
            .collect();
        w.write_step(&StepFrame {
            step: i as u64,
            t: i as f64 * h.dt,
            phase: "explore".into(),
            contacts,
            ..StepFrame::default()
        })
        .unwrap();
    }
    w.write_footer(&RunFooter {
        steps: steps as u64,
        sim_time_s: steps as f64 * h.dt,
        wall_time_s: 0.1,
        warnings: 0,
        completed: true,
    })
    .unwrap();
    w.finish().unwrap();
    path
}

fn exp1_runs(dir: &Path) -> Vec<PathBuf> {
    (1..=2)
        .map(|seed| {
            let r = Run {
                seed,
                ..Run::default()
            };
            write_run(
                dir,
                &format!("exp1_{seed}.mcap"),
                &r,
                1.0 + seed as f64,
                true,
            )
        })
        .collect()
}

fn exp2_runs(dir: &Path) -> Vec<PathBuf> {
    let mut paths = Vec::new();
    for cup in ["cup1", "cup2", "cup10"] {
        for (k, controller) in ["high-compliance", "active", "low-compliance"]
            .into_iter()
            .enumerate()
        {
            let r = Run {
                scenario: "exp2",
                controller,
                object: cup,
                ..Run::default()
            };
            let name = format!("exp2_{cup}_{controller}.mcap");
            paths.push(write_run(dir, &name, &r, 1.0 + k as f64, true));
        }
    }
    paths
}

fn exp3_runs(dir: &Path) -> Vec<PathBuf> {
    let mut paths = Vec::new();
    for object in ["create", "mailbox"] {
        for (k, hand) in ["hand1", "hand2"].into_iter().enumerate() {
            let r = Run {
                scenario: "exp3",
                hand,
                object,
                ..Run::default()
            };
            let name = format!("exp3_{object}_{hand}.mcap");
            paths.push(write_run(dir, &name, &r, 1.0 + k as f64, true));
        }
    }
    paths
}

/// Checks that `text` is one well-formed XML element tree whose root is `<svg>`: every tag
/// is closed in order (a small checker, enough for what plotters writes).
fn assert_well_formed_svg(text: &str) {
    let body = text.trim_start();
    let body = if body.starts_with("<?xml") {
        &body[body.find("?>").unwrap() + 2..]
    } else {
        body
    }
    .trim_start();
    assert!(body.starts_with("<svg"), "{}", &body[..body.len().min(80)]);
    let mut stack: Vec<String> = Vec::new();
    let mut rest = body;
    let mut roots = 0;
    while let Some(open) = rest.find('<') {
        let close = rest[open..].find('>').expect("unclosed tag") + open;
        let tag = &rest[open + 1..close];
        rest = &rest[close + 1..];
        if tag.starts_with('!') || tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let top = stack.pop().expect("closing tag without opening");
            assert_eq!(top, name.trim(), "mismatched tags");
        } else {
            if stack.is_empty() {
                roots += 1;
            }
            let name: String = tag
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '/')
                .collect();
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    assert_eq!(roots, 1, "one root element");
    assert!(rest.trim().is_empty(), "text after the root");
}

/// The texts of an SVG's elements, trimmed.
fn text_nodes(svg: &str) -> Vec<String> {
    svg.split('>')
        .filter_map(|part| part.split('<').next())
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(str::to_string)
        .collect()
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
    let be = |b: &[u8]| u32::from_be_bytes(b.try_into().unwrap());
    assert_eq!(be(&bytes[8..12]), 13, "IHDR length");
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn load(paths: &[PathBuf]) -> Vec<palpate::metrics::RunSteps> {
    plot::load_runs(paths).unwrap()
}

/// Renders `kind` from `paths` to SVG (checking `labels`) and to PNG (checking its size).
fn check_figure(dir: &Path, kind: FigureKind, paths: &[PathBuf], labels: &[&str]) {
    let runs = load(paths);
    let figure = plot::build(kind, &runs).unwrap();
    let svg = figure.to_svg().unwrap();
    assert_well_formed_svg(&svg);
    let texts = text_nodes(&svg);
    for label in labels {
        assert!(
            texts.iter().any(|t| t == label),
            "{kind:?}: the SVG has no text `{label}`: {texts:?}"
        );
    }
    let png = dir.join(format!("{}.png", kind.name()));
    plot::make_figure(kind, paths, &png).unwrap();
    assert_eq!(png_size(&png), figure.size);
    let svg_path = dir.join(format!("{}.svg", kind.name()));
    plot::make_figure(kind, paths, &svg_path).unwrap();
    assert_well_formed_svg(&std::fs::read_to_string(&svg_path).unwrap());
    if let Some(keep) = std::env::var_os("PALPATE_KEEP_FIGURES") {
        let keep = PathBuf::from(keep);
        std::fs::create_dir_all(&keep).unwrap();
        for f in [&png, &svg_path] {
            std::fs::copy(f, keep.join(f.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn fig5_has_three_box_panels_with_the_desired_force() {
    let dir = tempfile::tempdir().unwrap();
    let paths = exp1_runs(dir.path());
    check_figure(
        dir.path(),
        FigureKind::Fig5,
        &paths,
        &[
            "Number of contacts",
            "Maximum contact force",
            "Average contact force",
            "maximum contact force (N)",
            "average contact force (N)",
            "desired force 0.5 N",
            "seed 1",
            "seed 2",
            "all runs",
        ],
    );
}

#[test]
fn fig9_compares_methods_per_cup_with_the_papers_names() {
    let dir = tempfile::tempdir().unwrap();
    let paths = exp2_runs(dir.path());
    check_figure(
        dir.path(),
        FigureKind::Fig9,
        &paths,
        &[
            "(a) Simultaneous contacts",
            "(b) Maximum contact force",
            "maximum contact force (N)",
            "active",
            "low compliance",
            "high compliance",
            "cup1",
            "cup10",
        ],
    );
    // Cups in natural order, methods in the paper's order.
    let texts = text_nodes(&plot::fig9(&load(&paths)).unwrap().to_svg().unwrap());
    let at = |s: &str| texts.iter().position(|t| t == s).unwrap();
    assert!(at("cup1") < at("cup2") && at("cup2") < at("cup10"));
    assert!(at("active") < at("low compliance"));
    assert!(at("low compliance") < at("high compliance"));
}

#[test]
fn fig13_compares_hands_per_object() {
    let dir = tempfile::tempdir().unwrap();
    let paths = exp3_runs(dir.path());
    check_figure(
        dir.path(),
        FigureKind::Fig13,
        &paths,
        &[
            "create",
            "mailbox",
            "hand1",
            "hand2",
            "desired force 0.5 N",
            "average contact force (N)",
        ],
    );
}

#[test]
fn timeline_shows_contacts_and_forces_over_time() {
    let dir = tempfile::tempdir().unwrap();
    let paths = exp1_runs(dir.path());
    check_figure(
        dir.path(),
        FigureKind::Timeline,
        &paths[..1],
        &[
            "time (s)",
            "contact force (N)",
            "maximum",
            "desired force 0.5 N",
        ],
    );
}

#[test]
fn decimation_keeps_extremes_and_breaks_at_gaps() {
    let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
    let mut v: Vec<Option<f64>> = t.iter().map(|x| Some(x.sin())).collect();
    v[5000] = None;
    v[1234] = Some(9.0);
    let stretches = plot::timeline::decimate(&t, &v, 100);
    assert_eq!(stretches.len(), 2);
    let points: usize = stretches.iter().map(Vec::len).sum();
    assert!(points <= 2 * 4 * 100, "{points} points");
    assert!(stretches[0].contains(&(t[1234], 9.0)), "the peak survives");
    assert_eq!(stretches[1].last().unwrap().0, t[9999]);
    for s in &stretches {
        assert!(s.windows(2).all(|w| w[0].0 <= w[1].0), "in time order");
    }
}

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

/// A failure with one `error:` line naming every string of `names`.
fn assert_error(out: &Output, names: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected a failure: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for n in names {
        assert!(lines[0].contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn the_figure_command_writes_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let paths = exp2_runs(dir.path());
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for out_name in ["fig9.png", "fig9.svg"] {
        let mut args = vec!["figure", "fig9"];
        args.extend(names.iter().map(String::as_str));
        args.extend(["--out", out_name]);
        let out = palpate(dir.path(), &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains(out_name));
    }
    assert_eq!(png_size(&dir.path().join("fig9.png")), (1600, 650));
    assert_well_formed_svg(&std::fs::read_to_string(dir.path().join("fig9.svg")).unwrap());
    let exp1 = exp1_runs(dir.path());
    let out = palpate(
        dir.path(),
        &[
            "figure",
            "timeline",
            exp1[0].to_str().unwrap(),
            "--out",
            "tl.png",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.path().join("tl.png")), (1500, 1000));
}

#[test]
fn bad_figure_inputs_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp1 = exp1_runs(d);
    let e1 = exp1[0].to_str().unwrap();
    let e1b = exp1[1].to_str().unwrap();
    let active = write_run(
        d,
        "a.mcap",
        &Run {
            scenario: "exp2",
            object: "cup1",
            ..Run::default()
        },
        1.0,
        true,
    );
    let active = active.to_str().unwrap();
    let odd = write_run(
        d,
        "odd.mcap",
        &Run {
            scenario: "exp2",
            controller: "pid",
            object: "cup1",
            ..Run::default()
        },
        1.0,
        true,
    );
    let odd = odd.to_str().unwrap();
    let untouched = write_run(d, "none.mcap", &Run::default(), 1.0, false);
    let untouched = untouched.to_str().unwrap();
    std::fs::write(d.join("junk.mcap"), b"not a log").unwrap();

    assert_error(
        &palpate(d, &["figure", "fig5", "--out", "x.png"]),
        &["at least one run"],
    );
    assert_error(
        &palpate(d, &["figure", "fig5", e1, "--out", "x.jpg"]),
        &["x.jpg", ".svg or .png"],
    );
    assert_error(
        &palpate(d, &["figure", "fig7", e1, "--out", "x.png"]),
        &["unknown figure 'fig7'"],
    );
    assert_error(
        &palpate(d, &["figure", "fig5", "missing.mcap", "--out", "x.png"]),
        &["missing.mcap"],
    );
    assert_error(
        &palpate(d, &["figure", "fig5", "junk.mcap", "--out", "x.png"]),
        &["junk.mcap", "not an MCAP file"],
    );
    assert_error(
        &palpate(d, &["figure", "fig9", e1, "--out", "x.png"]),
        &["exp2", "exp1"],
    );
    assert_error(
        &palpate(d, &["figure", "fig13", e1, "--out", "x.png"]),
        &["exp3", "exp1"],
    );
    assert_error(
        &palpate(d, &["figure", "fig9", active, "--out", "x.png"]),
        &["several controllers", "active"],
    );
    assert_error(
        &palpate(d, &["figure", "fig9", active, odd, "--out", "x.png"]),
        &["pid", "low-compliance"],
    );
    assert_error(
        &palpate(d, &["figure", "fig5", e1, untouched, "--out", "x.png"]),
        &["none.mcap", "no contact"],
    );
    assert_error(
        &palpate(d, &["figure", "timeline", e1, e1b, "--out", "x.png"]),
        &["exactly 1", "got 2"],
    );
    assert_error(
        &palpate(d, &["figure", "fig5", e1, "--out", "no/such/dir/x.png"]),
        &["no/such/dir/x.png"],
    );
    assert!(!d.join("x.png").exists(), "no figure for a failed command");

    // A truncated log is drawn from the steps before the cut, with a warning.
    // Cut inside the last chunk (a cut in the summary after it would lose nothing).
    let bytes = std::fs::read(&exp1[1]).unwrap();
    let chunks = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes;
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    let last = chunks.last().unwrap();
    let cut = (last.chunk_start_offset + last.chunk_length / 2) as usize;
    std::fs::write(d.join("cut.mcap"), &bytes[..cut]).unwrap();
    let out = palpate(d, &["figure", "fig5", "cut.mcap", "--out", "cut.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.starts_with("warning: ") && err.contains("truncated"),
        "{err}"
    );
    assert_eq!(png_size(&d.join("cut.png")), (1800, 600));

    // The library reports the same as typed errors.
    assert!(matches!(
        plot::build(FigureKind::Fig5, &[]),
        Err(PlotError::NoRuns { figure: "fig5" })
    ));
    assert!(matches!(
        ImageFormat::from_path(Path::new("a.PNG")),
        Ok(ImageFormat::Png)
    ));
    assert!(matches!(
        plot::load_runs(&[d.join("junk.mcap")]),
        Err(PlotError::Read { .. })
    ));
}
