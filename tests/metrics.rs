//! Per-step statistics, aggregates and CSV export against hand-computed values on small
//! synthetic logs; `palpate summary`'s figures derived from the same aggregates on a real
//! Exp 1 log; `palpate export` as a user sees it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use palpate::log::{ContactRecord, LogWriter, RunFooter, RunHeader, StepFrame, WriterOptions};
use palpate::metrics::{
    export::csv_string, quantile, quantile_sorted, summarize_log, BoxStats, Describe, ExportError,
    ExportFormat, Histogram, HistogramError, RunAggregate, StepColumn, StepTable,
};

fn header(scenario: &str) -> RunHeader {
    RunHeader {
        program: "palpate".into(),
        version: palpate::VERSION.into(),
        scenario: scenario.into(),
        controller: "active".into(),
        hand: "allegro".into(),
        object: "spheres".into(),
        seed: 7,
        dt: 0.001,
        duration: 0.004,
        options_toml: "[control]\ncontact_force = 0.5\n".into(),
        robot_json: "{}".into(),
        model_xml: String::new(),
        task_json: String::new(),
        object_pos: [0.0; 3],
        object_quat: [1.0, 0.0, 0.0, 0.0],
    }
}

/// A step at index `i` with contacts `(force, desired)` on links 0, 1, ...
fn frame(i: u64, phase: &str, contacts: &[(f64, bool)]) -> StepFrame {
    let contacts: Vec<ContactRecord> = contacts
        .iter()
        .enumerate()
        .map(|(link, &(force, desired))| ContactRecord {
            link,
            link_name: format!("link_{link}"),
            pos: [0.1 * link as f64, 0.0, 0.0],
            normal: [0.0, 0.0, 1.0],
            force,
            desired,
        })
        .collect();
    StepFrame {
        step: i,
        t: i as f64 * 0.001,
        phase: phase.into(),
        c_and_d: contacts
            .iter()
            .filter(|c| c.desired)
            .map(|c| c.link)
            .collect(),
        c_minus_d: contacts
            .iter()
            .filter(|c| !c.desired)
            .map(|c| c.link)
            .collect(),
        contacts,
        ..StepFrame::default()
    }
}

fn write_log(path: &Path, header: &RunHeader, frames: &[StepFrame]) {
    let mut w = LogWriter::create(path, header, &[], WriterOptions::default()).unwrap();
    for f in frames {
        w.write_step(f).unwrap();
    }
    w.write_footer(&RunFooter {
        steps: frames.len() as u64,
        sim_time_s: frames.len() as f64 * header.dt,
        wall_time_s: 0.01,
        warnings: 0,
        completed: true,
    })
    .unwrap();
    w.finish().unwrap();
}

/// Four steps: none, one desired, two desired and one undesired, two undesired.
fn frames() -> Vec<StepFrame> {
    vec![
        frame(0, "approach", &[]),
        frame(1, "approach", &[(0.4, true)]),
        frame(2, "explore", &[(0.5, true), (1.5, false), (0.1, true)]),
        frame(3, "explore, fast", &[(0.2, false), (0.3, false)]),
    ]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn step_rows_match_hand_computed_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("steps.mcap");
    write_log(&path, &header("exp1"), &frames());
    let (table, header, damage) = StepTable::from_log(&path).unwrap();
    assert!(damage.is_none());
    assert_eq!(header.seed, 7);
    assert_eq!(table.len(), 4);
    assert_eq!(table.step, vec![0, 1, 2, 3]);
    assert_eq!(table.t, vec![0.0, 0.001, 0.002, 0.003]);
    assert_eq!(table.contacts, vec![0, 1, 3, 2]);
    assert_eq!(table.desired_contacts, vec![0, 1, 2, 0]);
    assert_eq!(table.undesired_contacts, vec![0, 0, 1, 2]);
    assert_eq!(table.max_force, vec![None, Some(0.4), Some(1.5), Some(0.3)]);
    assert_eq!(table.avg_force[0], None);
    assert_eq!(table.avg_force[1], Some(0.4));
    assert!(close(table.avg_force[2].unwrap(), 0.7));
    assert!(close(table.avg_force[3].unwrap(), 0.25));
    assert_eq!(
        table.undesired_force_max,
        vec![None, None, Some(1.5), Some(0.3)]
    );
    assert_eq!(table.phase[3], "explore, fast");
    assert_eq!(table.steps_in_contact(), 3);
    // The streaming reader and the in-memory builder agree.
    assert_eq!(table, StepTable::from_frames(frames()));
    assert_eq!(table, frames().iter().collect::<StepTable>());
    let row = table.row(2).unwrap();
    assert_eq!((row.contacts, row.undesired_contacts), (3, 1));
    assert!(table.row(4).is_none());
    assert_eq!(table.values(StepColumn::MaxForce), vec![0.4, 1.5, 0.3]);
    assert_eq!(table.values(StepColumn::Contacts), vec![0.0, 1.0, 3.0, 2.0]);
    assert_eq!(table.value(StepColumn::AvgForce, 0), None);
}

#[test]
fn quantiles_interpolate_linearly_between_order_statistics() {
    let v = [4.0, 1.0, 3.0, 2.0];
    // h = (n - 1) p: Q(0.25) = x0 + 0.75 (x1 - x0).
    assert_eq!(quantile(&v, 0.0), Some(1.0));
    assert_eq!(quantile(&v, 0.25), Some(1.75));
    assert_eq!(quantile(&v, 0.5), Some(2.5));
    assert_eq!(quantile(&v, 0.75), Some(3.25));
    assert_eq!(quantile(&v, 1.0), Some(4.0));
    assert_eq!(quantile(&v, 2.0), Some(4.0), "p is clamped");
    assert_eq!(quantile(&[3.0, f64::NAN, 1.0, 2.0], 0.5), Some(2.0));
    assert_eq!(quantile(&[], 0.5), None);
    assert_eq!(quantile(&[f64::NAN], 0.5), None);
    assert_eq!(quantile_sorted(&[5.0], 0.3), 5.0);
}

#[test]
fn describe_uses_the_population_standard_deviation() {
    let d = Describe::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN]).unwrap();
    assert_eq!(d.count, 8);
    assert_eq!(d.skipped, 1);
    assert_eq!(d.mean, 5.0);
    assert_eq!(d.std, 2.0);
    assert_eq!((d.min, d.max), (2.0, 9.0));
    assert_eq!(d.median, 4.5);
    assert_eq!(d.q1, 4.0);
    assert_eq!(d.q3, 5.5);
    assert!(Describe::of(&[]).is_none());
}

#[test]
fn box_stats_put_whiskers_on_data_and_flag_outliers() {
    // Sorted: -20, 1..=9, 30 (n = 11): Q1 = x2.5 = 2.5, median = x5 = 5, Q3 = x7.5 = 7.5,
    // IQR = 5, fences -5 and 15.
    let mut v: Vec<f64> = (1..=9).map(f64::from).collect();
    v.extend([30.0, -20.0]);
    let b = BoxStats::of(&v).unwrap();
    assert_eq!(b.count, 11);
    assert_eq!((b.q1, b.median, b.q3), (2.5, 5.0, 7.5));
    assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 9.0));
    assert_eq!(b.outliers, vec![-20.0, 30.0]);
    assert_eq!((b.lowest(), b.highest()), (-20.0, 30.0));
    // Without outliers the whiskers are the extremes, which may lie inside the fences.
    let b = BoxStats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 4.0));
    assert!(b.outliers.is_empty());
    // A single sample.
    let b = BoxStats::of(&[2.0]).unwrap();
    assert_eq!(
        (b.q1, b.median, b.q3, b.whisker_lo, b.whisker_hi),
        (2.0, 2.0, 2.0, 2.0, 2.0)
    );
    assert!(BoxStats::of(&[f64::NAN]).is_none());
}

#[test]
fn histogram_bins_are_half_open_except_the_last() {
    let h = Histogram::of(&[0.0, 0.5, 1.0, 1.5, 2.0, -1.0, 3.0, f64::NAN], 0.0, 2.0, 4).unwrap();
    assert_eq!(h.counts, vec![1, 1, 1, 2]);
    assert_eq!((h.below, h.above, h.skipped), (1, 1, 1));
    assert_eq!(h.total(), 5);
    assert_eq!(h.edges(), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
    assert_eq!(h.width(), 0.5);
    assert_eq!(
        Histogram::new(1.0, 1.0, 3),
        Err(HistogramError::BadRange { lo: 1.0, hi: 1.0 })
    );
    assert_eq!(Histogram::new(0.0, 1.0, 0), Err(HistogramError::NoBins));
    assert!(Histogram::new(0.0, f64::INFINITY, 2).is_err());
}

#[test]
fn run_aggregates_pool_steps_of_several_runs() {
    let a = StepTable::from_frames(frames());
    let agg = RunAggregate::of(&a);
    assert_eq!((agg.steps, agg.steps_in_contact), (4, 3));
    let c = agg.contacts.unwrap();
    assert_eq!(c.mean, 1.5);
    assert!(close(c.std, 1.25f64.sqrt()));
    let m = agg.max_force.unwrap();
    assert_eq!(m.count, 3);
    assert!(close(m.mean, 2.2 / 3.0));
    let u = agg.undesired_force_max.unwrap();
    assert_eq!((u.count, u.max), (2, 1.5));
    // Pooling a run with itself keeps means and doubles counts.
    let pooled = RunAggregate::pooled([&a, &a]);
    assert_eq!(pooled.steps, 8);
    assert_eq!(pooled.contacts.unwrap().mean, 1.5);
    assert_eq!(pooled.max_force.unwrap().count, 6);
    assert_eq!(
        pooled.column(StepColumn::Contacts),
        pooled.contacts.as_ref()
    );
    let groups = palpate::metrics::group_by([("b", 1), ("a", 2), ("b", 3)], |x| x.0);
    assert_eq!(groups["b"], vec![("b", 1), ("b", 3)]);
    assert_eq!(groups.keys().copied().collect::<Vec<_>>(), vec!["a", "b"]);
}

/// Splits one CSV line (RFC 4180 quoting).
fn csv_fields(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                fields.last_mut().unwrap().push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(String::new()),
            (c, _) => fields.last_mut().unwrap().push(c),
        }
    }
    fields
}

fn opt(cell: &str) -> Option<f64> {
    (!cell.is_empty()).then(|| cell.parse().unwrap())
}

/// Parses our CSV back into a table.
fn parse_csv(text: &str) -> StepTable {
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        StepTable::COLUMNS.join(","),
        "header row"
    );
    let mut t = StepTable::new();
    for line in lines {
        let f = csv_fields(line);
        assert_eq!(f.len(), StepTable::COLUMNS.len(), "{line}");
        t.step.push(f[0].parse().unwrap());
        t.t.push(f[1].parse().unwrap());
        t.phase.push(f[2].clone());
        t.contacts.push(f[3].parse().unwrap());
        t.desired_contacts.push(f[4].parse().unwrap());
        t.undesired_contacts.push(f[5].parse().unwrap());
        t.max_force.push(opt(&f[6]));
        t.avg_force.push(opt(&f[7]));
        t.undesired_force_max.push(opt(&f[8]));
    }
    t
}

#[test]
fn csv_export_round_trips_exactly() {
    let mut fr = frames();
    fr.push(frame(4, "say \"hi\"", &[(0.1 + 0.2, true), (1e-17, false)]));
    let table = StepTable::from_frames(&fr);
    let text = csv_string(&table);
    assert!(text.contains(",\"explore, fast\","), "{text}");
    assert!(text.contains(",\"say \"\"hi\"\"\","), "{text}");
    // The step without contact has empty force cells.
    assert_eq!(text.lines().nth(1).unwrap(), "0,0,approach,0,0,0,,,");
    assert_eq!(parse_csv(&text), table);
}

fn palpate(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the palpate binary runs")
}

#[test]
fn export_command_writes_csv_to_a_file_or_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    write_log(&log, &header("exp1"), &frames());
    let out = palpate(
        dir.path(),
        &[
            "export",
            "run.mcap",
            "--format",
            "csv",
            "--out",
            "steps.csv",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("steps.csv")).unwrap();
    assert_eq!(parse_csv(&text), StepTable::from_frames(frames()));
    // Default format csv, to standard output.
    let out = palpate(dir.path(), &["export", "run.mcap"]);
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), text);
}

#[test]
fn export_command_writes_parquet_that_reads_back_as_the_step_table() {
    use polars::prelude::{DataType, SerReader};
    let dir = tempfile::tempdir().unwrap();
    write_log(&dir.path().join("run.mcap"), &header("exp1"), &frames());
    let out = palpate(
        dir.path(),
        &[
            "export",
            "run.mcap",
            "--format",
            "parquet",
            "--out",
            "steps.parquet",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = std::fs::File::open(dir.path().join("steps.parquet")).unwrap();
    let df = polars::prelude::ParquetReader::new(file).finish().unwrap();
    let table = StepTable::from_frames(frames());
    assert_eq!(df.height(), table.len());
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(names, StepTable::COLUMNS);
    assert_eq!(df.column("contacts").unwrap().dtype(), &DataType::UInt32);
    let ca = df.column("max_force").unwrap().f64().unwrap().clone();
    let max_force: Vec<Option<f64>> = (0..df.height()).map(|i| ca.get(i)).collect();
    assert_eq!(
        max_force, table.max_force,
        "nulls where no contact, exact floats"
    );
    let ca = df.column("phase").unwrap().str().unwrap().clone();
    let phase: Vec<String> = (0..df.height())
        .map(|i| ca.get(i).unwrap().to_string())
        .collect();
    assert_eq!(phase, table.phase);
    assert!(df.equals_missing(&table.to_dataframe().unwrap()));
}

#[test]
fn export_errors_are_clear_unknown_format_and_parquet_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    write_log(&dir.path().join("run.mcap"), &header("exp1"), &frames());
    let out = palpate(
        dir.path(),
        &["export", "run.mcap", "--format", "xlsx", "--out", "x.out"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.starts_with("error: unknown export format 'xlsx'"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.path().join("x.out").exists(), "nothing written");
    let out = palpate(dir.path(), &["export", "run.mcap", "--format", "parquet"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("give an output file with --out"), "{err}");
    assert!(!err.contains("panicked"));
    assert!(matches!(
        palpate::metrics::export_log(
            &dir.path().join("run.mcap"),
            ExportFormat::Parquet,
            None,
            &mut Vec::new()
        ),
        Err(ExportError::ParquetNeedsFile)
    ));
    // A missing log.
    let out = palpate(dir.path(), &["export", "missing.mcap"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.mcap"));
}

/// A short real Exp 1 run, made once by the binary (the simulator's own interface).
fn exp1_log(dir: &Path) -> PathBuf {
    let out = palpate(
        dir,
        &[
            "run",
            "exp1",
            "--seed",
            "3",
            "--duration",
            "1.5",
            "--out",
            "exp1.mcap",
            "--quiet",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("exp1.mcap")
}

fn assert_close(what: &str, a: f64, b: f64) {
    assert!(
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs())),
        "{what}: summary {a} vs aggregate {b}"
    );
}

#[test]
fn summary_figures_derive_from_the_aggregates_on_a_real_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = exp1_log(dir.path());
    let (summary, damage) = summarize_log(&log).unwrap();
    assert!(damage.is_none());
    let (table, _, _) = StepTable::from_log(&log).unwrap();
    let agg = RunAggregate::of(&table);
    assert!(agg.steps_in_contact > 0, "the run touches the object");
    assert_eq!(summary.steps, agg.steps as u64);
    assert_eq!(summary.steps_in_contact, agg.steps_in_contact as u64);
    let c = agg.contacts.unwrap();
    assert_close("contacts mean", summary.contacts.mean, c.mean);
    assert_close("contacts std", summary.contacts.std, c.std);
    assert_close("contacts min", summary.contacts.min, c.min);
    assert_close("contacts max", summary.contacts.max, c.max);
    let d = agg.desired_contacts.unwrap();
    assert_close("desired mean", summary.desired_contacts.mean, d.mean);
    assert_close("desired std", summary.desired_contacts.std, d.std);
    let m = agg.max_force.unwrap();
    assert_close("max force mean", summary.max_force_n.mean, m.mean);
    assert_close("max force std", summary.max_force_n.std, m.std);
    assert_close("max force max", summary.max_force_n.max, m.max);
    let a = agg.avg_force.unwrap();
    assert_close("avg force mean", summary.avg_force_n.mean, a.mean);
    assert_close("avg force std", summary.avg_force_n.std, a.std);
}
