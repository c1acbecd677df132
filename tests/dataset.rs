//! The bag CLI (`bag info`, `bag export`), `palpate import` and the run-log datasets
//! (`dataset index`, `query`, `export`), end to end through the binary, on bags written by
//! Python `rosbags` (tests/fixtures/write_bags.py, write_import_bag.py) and copies of the
//! golden logs.
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use palpate::bag::{self, Leaf};
use palpate::dataset;
use palpate::log::read_all;
use polars::prelude::{ParquetReader, SerReader};
use serde_json::Value as Json;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn palpate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args(args)
        .output()
        .expect("the palpate binary runs")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "palpate failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn python(script: &str, out: &Path) {
    let py = Path::new(ROOT).join(".venv/bin/python");
    assert!(
        py.exists(),
        "{} is missing: run scripts/setup-python.sh",
        py.display()
    );
    let status = Command::new(&py)
        .arg(Path::new(ROOT).join("tests/fixtures").join(script))
        .arg(out)
        .status()
        .expect("run the fixture writer");
    assert!(status.success(), "{script} failed: {status}");
}

/// The bags of tests/bags.rs and rosbags' reading of them.
fn fixtures() -> &'static (PathBuf, Json) {
    static F: OnceLock<(PathBuf, Json)> = OnceLock::new();
    F.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dataset-bag-fixtures");
        python("write_bags.py", &out);
        let text = std::fs::read_to_string(out.join("expected.json")).unwrap();
        (out, serde_json::from_str(&text).unwrap())
    })
}

#[test]
fn bag_info_json_has_the_public_keys_and_rosbags_counts() {
    let (dir, expected) = fixtures();
    for name in ["ros1_lz4.bag", "ros2_mcap"] {
        let path = dir.join(name);
        let out = ok(&palpate(&["bag", "info", path.to_str().unwrap(), "--json"]));
        let j: Json = serde_json::from_str(&out).unwrap();
        let mut want: BTreeMap<String, u64> = BTreeMap::new();
        let msgs = expected["bags"][name]["messages"].as_array().unwrap();
        for m in msgs {
            *want
                .entry(m["topic"].as_str().unwrap().to_string())
                .or_default() += 1;
        }
        let topics = j["topics"].as_array().unwrap();
        let got: BTreeMap<String, u64> = topics
            .iter()
            .map(|t| {
                assert!(t["type"].is_string(), "{name}: `type` key: {t}");
                assert!(t.get("msgtype").is_none());
                (
                    t["name"].as_str().unwrap().to_string(),
                    t["count"].as_u64().unwrap(),
                )
            })
            .collect();
        assert_eq!(got, want, "{name}");
        let times: Vec<u64> = msgs
            .iter()
            .map(|m| m["time_ns"].as_u64().unwrap())
            .collect();
        assert_eq!(
            j["start_ns"].as_u64(),
            times.iter().min().copied(),
            "{name}"
        );
        assert_eq!(j["end_ns"].as_u64(), times.iter().max().copied(), "{name}");
        // The text form lists every topic.
        let text = ok(&palpate(&["bag", "info", path.to_str().unwrap()]));
        for t in want.keys() {
            assert!(text.contains(t.as_str()), "{text}");
        }
    }
}

#[test]
fn bag_export_parquet_reads_back_as_the_decoded_values() {
    let (dir, _) = fixtures();
    let tmp = tempfile::tempdir().unwrap();
    let path = dir.join("ros2_mcap");
    // Exports /joint_states as `format` into `out`, rows grouped by `row_group`.
    let export = |format: &str, out: &Path, row_group: &str| {
        ok(&palpate(&[
            "bag",
            "export",
            path.to_str().unwrap(),
            "--topic",
            "/joint_states",
            "--format",
            format,
            "--out",
            out.to_str().unwrap(),
            "--row-group",
            row_group,
        ]))
    };
    let out = tmp.path().join("js.parquet");
    export("parquet", &out, "8192");
    let df = ParquetReader::new(File::open(&out).unwrap())
        .finish()
        .unwrap();
    let b = bag::open(&path).unwrap();
    let messages: Vec<_> = b
        .messages(Some(&["/joint_states"]))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(df.height(), messages.len());
    let time_col = df
        .column("time_ns")
        .unwrap()
        .as_materialized_series()
        .clone();
    let time_ca = time_col.u64().unwrap();
    let times: Vec<Option<u64>> = (0..time_ca.len()).map(|i| time_ca.get(i)).collect();
    let mut checked = 0;
    for (i, m) in messages.iter().enumerate() {
        assert_eq!(times[i], Some(m.time_ns));
        let v = b.decode(m).unwrap();
        for (name, leaf) in bag::flatten(&v) {
            let s = df
                .column(&name)
                .unwrap_or_else(|_| panic!("no column {name}"))
                .as_materialized_series()
                .clone();
            match leaf {
                Leaf::F64(x) => {
                    let got = s.f64().unwrap().get(i).unwrap();
                    assert_eq!(got.to_bits(), x.to_bits(), "{name} row {i}");
                    checked += 1;
                }
                Leaf::Str(x) => {
                    assert_eq!(s.str().unwrap().get(i), Some(x), "{name} row {i}");
                    checked += 1;
                }
                _ => {}
            }
        }
    }
    assert!(checked > 20, "only {checked} cells compared");
    // Array elements are columns of their own.
    assert!(df.column("position.0").is_ok());
    // CSV has the same rows, with a header line.
    let csv = tmp.path().join("js.csv");
    export("csv", &csv, "8192");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("time_ns,"));
    for m in &messages {
        assert!(
            text.contains(&format!("\n{},", m.time_ns)),
            "row of {}",
            m.time_ns
        );
    }
    // A string with a line break is one quoted field.
    assert!(text.contains("\"tab\tand\nnewline\""));
    // Streamed in row groups of 5 rows: the same CSV, and the same Parquet table.
    assert!(messages.len() > 10, "{} messages", messages.len());
    let csv7 = tmp.path().join("js7.csv");
    export("csv", &csv7, "5");
    assert_eq!(std::fs::read_to_string(&csv7).unwrap(), text);
    let pq7 = tmp.path().join("js7.parquet");
    export("parquet", &pq7, "5");
    let df7 = ParquetReader::new(File::open(&pq7).unwrap())
        .finish()
        .unwrap();
    assert!(df7.equals_missing(&df), "row groups of 5 change the table");
    // A topic not in the bag is an error naming it.
    let bad = palpate(&[
        "bag",
        "export",
        path.to_str().unwrap(),
        "--topic",
        "/nope",
        "--format",
        "csv",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nope"));
}

/// Rows of a table: time and cells as the CSV has them (`None`: no cell).
type TextRows = Vec<(u64, Vec<Option<String>>)>;

/// The table of a topic as the Value tree gives it: every message decoded and flattened,
/// the columns their union (`bag::TopicSchema`), each row aligned to them. What `bag export`
/// built before it walked the bytes, and what it must still give.
fn reference_table(path: &Path, topic: &str) -> (bag::TopicSchema, TextRows) {
    let b = bag::open(path).unwrap();
    let values: Vec<(u64, bag::Value)> = b
        .messages(Some(&[topic]))
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.time_ns, b.decode(&m).unwrap())
        })
        .collect();
    let mut schema = bag::TopicSchema::new();
    for (_, v) in &values {
        schema.observe(&bag::flatten(v));
    }
    let rows = values
        .iter()
        .map(|(t, v)| {
            let cells = schema
                .align(&bag::flatten(v))
                .into_iter()
                .map(|l| l.map(|l| reference_cell(&l)))
                .collect();
            (*t, cells)
        })
        .collect();
    (schema, rows)
}

/// A cell as the CSV has it: `Display` of numbers and bools, strings quoted as RFC 4180
/// says, bytes in lowercase hex.
fn reference_cell(l: &Leaf<'_>) -> String {
    let field = |s: &str| {
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    match *l {
        Leaf::Bool(x) => x.to_string(),
        Leaf::I8(x) => x.to_string(),
        Leaf::I16(x) => x.to_string(),
        Leaf::I32(x) => x.to_string(),
        Leaf::I64(x) => x.to_string(),
        Leaf::U8(x) => x.to_string(),
        Leaf::U16(x) => x.to_string(),
        Leaf::U32(x) => x.to_string(),
        Leaf::U64(x) => x.to_string(),
        Leaf::F32(x) => x.to_string(),
        Leaf::F64(x) => x.to_string(),
        Leaf::Str(s) => field(s),
        Leaf::Bytes(b) => b.iter().map(|x| format!("{x:02x}")).collect(),
    }
}

/// A Parquet cell as text in the CSV's form (floats bit-exact through `Display`, which
/// tells -0 from 0), `None` for a null.
fn parquet_cell(v: polars::prelude::AnyValue<'_>) -> Option<String> {
    use polars::prelude::AnyValue as A;
    let field = |s: &str| reference_cell(&Leaf::Str(s));
    Some(match v {
        A::Null => return None,
        A::Boolean(x) => x.to_string(),
        A::Int64(x) => x.to_string(),
        A::UInt64(x) => x.to_string(),
        A::Float32(x) => x.to_string(),
        A::Float64(x) => x.to_string(),
        A::String(s) => field(s),
        A::StringOwned(s) => field(&s),
        A::Binary(b) => b.iter().map(|x| format!("{x:02x}")).collect(),
        A::BinaryOwned(b) => b.iter().map(|x| format!("{x:02x}")).collect(),
        other => panic!("unexpected cell {other:?}"),
    })
}

#[test]
fn bag_export_of_every_topic_is_the_value_trees_table() {
    use polars::prelude::DataType;
    let (dir, _) = fixtures();
    let tmp = tempfile::tempdir().unwrap();
    let mut compared = 0;
    for name in [
        "ros1_none.bag",
        "ros1_lz4.bag",
        "ros1_bz2.bag",
        "ros2_sqlite",
        "ros2_mcap",
    ] {
        let path = dir.join(name);
        for t in bag::open(&path).unwrap().info().topics {
            let (schema, rows) = reference_table(&path, &t.name);
            let mut csv = String::from("time_ns");
            for c in schema.columns() {
                csv.push(',');
                csv.push_str(&reference_cell(&Leaf::Str(&c.name)));
            }
            csv.push('\n');
            for (time, cells) in &rows {
                csv.push_str(&time.to_string());
                for c in cells {
                    csv.push(',');
                    csv.push_str(c.as_deref().unwrap_or(""));
                }
                csv.push('\n');
            }
            for row_group in ["8192", "3"] {
                let export = |format: &str| {
                    let out = tmp.path().join(format!("t.{format}"));
                    ok(&palpate(&[
                        "bag",
                        "export",
                        path.to_str().unwrap(),
                        "--topic",
                        &t.name,
                        "--format",
                        format,
                        "--out",
                        out.to_str().unwrap(),
                        "--row-group",
                        row_group,
                    ]));
                    out
                };
                let what = format!("{name} {} in row groups of {row_group}", t.name);
                let got = std::fs::read_to_string(export("csv")).unwrap();
                assert!(got == csv, "{what}: CSV\n{got}\n---- expected ----\n{csv}");
                // The two other ways of the second pass: the bag read twice side by side
                // (a budget of 0), and messages too many to keep read again after the
                // first pass (a budget of 1 byte).
                for keep in ["0", "1"] {
                    let out = tmp.path().join("keep.csv");
                    ok(&Command::new(env!("CARGO_BIN_EXE_palpate"))
                        .env("PALPATE_EXPORT_KEEP_BYTES", keep)
                        .args(["bag", "export", path.to_str().unwrap(), "--topic", &t.name])
                        .args(["--format", "csv", "--out", out.to_str().unwrap()])
                        .args(["--row-group", row_group])
                        .output()
                        .expect("the palpate binary runs"));
                    let kept = std::fs::read_to_string(&out).unwrap();
                    assert!(kept == csv, "{what}, keep budget {keep}: CSV differs");
                }
                let df = ParquetReader::new(File::open(export("parquet")).unwrap())
                    .finish()
                    .unwrap();
                assert_eq!(df.height(), rows.len(), "{what}");
                let names: Vec<String> = df
                    .get_column_names()
                    .iter()
                    .map(|n| n.to_string())
                    .collect();
                let mut want = vec!["time_ns".to_string()];
                want.extend(schema.columns().iter().map(|c| c.name.clone()));
                assert_eq!(names, want, "{what}");
                for (j, c) in schema.columns().iter().enumerate() {
                    let s = df.column(&c.name).unwrap().as_materialized_series();
                    let dtype = match c.ty {
                        bag::ColumnType::Bool => DataType::Boolean,
                        bag::ColumnType::I8
                        | bag::ColumnType::I16
                        | bag::ColumnType::I32
                        | bag::ColumnType::I64 => DataType::Int64,
                        bag::ColumnType::U8
                        | bag::ColumnType::U16
                        | bag::ColumnType::U32
                        | bag::ColumnType::U64 => DataType::UInt64,
                        bag::ColumnType::F32 => DataType::Float32,
                        bag::ColumnType::F64 => DataType::Float64,
                        bag::ColumnType::String => DataType::String,
                        bag::ColumnType::Bytes => DataType::Binary,
                    };
                    assert_eq!(s.dtype(), &dtype, "{what}: {}", c.name);
                    for (i, (time, cells)) in rows.iter().enumerate() {
                        assert_eq!(
                            parquet_cell(s.get(i).unwrap()),
                            cells[j],
                            "{what}: {} of row {i}",
                            c.name
                        );
                        if j == 0 {
                            let ts = df.column("time_ns").unwrap().as_materialized_series();
                            assert_eq!(ts.get(i).unwrap().try_extract::<u64>().unwrap(), *time);
                        }
                        compared += 1;
                    }
                }
            }
        }
    }
    assert!(compared > 10_000, "{compared} cells compared");
}

fn import_bag() -> &'static PathBuf {
    static B: OnceLock<PathBuf> = OnceLock::new();
    B.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dataset-import-bag");
        python("write_import_bag.py", &out);
        out.join("allegro_kuka")
    })
}

#[test]
fn import_with_the_builtin_map_gives_a_log_that_replays() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run.mcap");
    ok(&palpate(&[
        "import",
        import_bag().to_str().unwrap(),
        "--map",
        "builtin:allegro-kuka",
        "--out",
        run.to_str().unwrap(),
    ]));
    let log = read_all(&run).unwrap();
    assert_eq!(log.header.scenario, "hardware");
    assert_eq!(log.header.controller, "active");
    assert_eq!(log.header.object_pos, [0.5, 0.1, 0.2]);
    assert!((log.header.dt - 0.01).abs() < 1e-12, "dt {}", log.header.dt);
    assert_eq!(log.steps.len(), 50);
    let s = &log.steps[5];
    assert_eq!(s.q.len(), 23);
    assert!((s.q[0] - 0.01 * 5.0 / 23.0).abs() < 1e-15);
    assert!((s.tau[3] - 0.3).abs() < 1e-15);
    // Velocities by differences of positions.
    assert!((s.qd[0] - 0.01 / 23.0 / 0.01).abs() < 1e-9, "{}", s.qd[0]);
    for (i, s) in log.steps.iter().enumerate() {
        if (10..30).contains(&i) {
            assert_eq!(s.contacts.len(), 1, "step {i}");
            let c = &s.contacts[0];
            assert!((c.force - 0.2).abs() < 1e-6, "{}", c.force);
            let n = c.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((n - 1.0).abs() < 1e-9);
        } else {
            assert!(s.contacts.is_empty(), "step {i}");
        }
    }
    let robot = palpate::model::robot_spec(palpate::model::HandKind::Allegro);
    let first = robot
        .links
        .iter()
        .find(|l| {
            matches!(
                l.part,
                palpate::model::LinkPart::Finger { segment: 1.., .. }
            )
        })
        .unwrap();
    assert_eq!(log.steps[10].contacts[0].link_name, first.name);
    // `palpate replay` accepts it.
    let out = ok(&palpate(&["replay", run.to_str().unwrap()]));
    assert!(!out.is_empty());
    let report =
        palpate::replay::replay_file(&run, None, &[], &palpate::replay::ReplayOptions::default())
            .unwrap();
    assert_eq!(report.steps, 50);
}

#[test]
fn a_map_naming_a_missing_topic_or_an_unknown_key_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let map = tmp.path().join("map.toml");
    std::fs::write(
        &map,
        "[joint_states]\ntopic = \"/allegro_kuka/joint_states\"\n\
         [joint_states.joints]\n\"iiwa_joint_1\" = \"arm_j0\"\n\
         [[tactile]]\ntopic = \"/no_such_tactile\"\nthreshold = 0.1\nlinks = []\n",
    )
    .unwrap();
    let run = tmp.path().join("run.mcap");
    let bag = import_bag().to_str().unwrap().to_string();
    let out = palpate(&[
        "import",
        &bag,
        "--map",
        map.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/no_such_tactile"), "{err}");
    assert!(!run.exists());
    std::fs::write(
        &map,
        "[joint_states]\ntopic = \"/x\"\njoints = {}\ncolour = 1\n",
    )
    .unwrap();
    let out = palpate(&[
        "import",
        &bag,
        "--map",
        map.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("colour"));
}

fn golden(name: &str) -> PathBuf {
    Path::new(ROOT)
        .join("data/golden")
        .join(format!("{name}.mcap"))
}

#[test]
fn dataset_index_query_export_and_incremental_reindex() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("runs");
    std::fs::create_dir_all(dir.join("a/b")).unwrap();
    std::fs::copy(golden("exp1"), dir.join("exp1.mcap")).unwrap();
    std::fs::copy(golden("exp2-active"), dir.join("a/exp2-active.mcap")).unwrap();
    std::fs::copy(golden("exp2-low-compliance"), dir.join("a/b/exp2-low.mcap")).unwrap();
    std::fs::copy(golden("exp1"), dir.join("dup.mcap")).unwrap();
    let bytes = std::fs::read(golden("exp2-active")).unwrap();
    std::fs::write(dir.join("truncated.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    let catalog = tmp.path().join("catalog.parquet");
    let out = ok(&palpate(&[
        "dataset",
        "index",
        dir.to_str().unwrap(),
        "--out",
        catalog.to_str().unwrap(),
    ]));
    assert!(out.contains("5 runs (5 read"), "{out}");
    let rows = dataset::read_catalog(&catalog).unwrap();
    let paths: Vec<&str> = rows.iter().map(|r| r.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "a/b/exp2-low.mcap",
            "a/exp2-active.mcap",
            "dup.mcap",
            "exp1.mcap",
            "truncated.mcap"
        ]
    );
    for r in &rows[..4] {
        assert!(r.valid, "{}: {}", r.path, r.reason);
        assert!(r.steps > 1000);
        let h = read_all(dir.join(&r.path)).unwrap().header;
        assert_eq!(
            (r.scenario.as_str(), r.controller.as_str()),
            (h.scenario.as_str(), h.controller.as_str())
        );
        assert_eq!(r.object, h.object);
    }
    let t = &rows[4];
    assert!(!t.valid && !t.reason.is_empty(), "{t:?}");
    assert_eq!(rows[2].blake3, rows[3].blake3);
    assert_ne!(rows[1].blake3, rows[3].blake3);
    let s = palpate::metrics::summarize_log(&dir.join("exp1.mcap"))
        .unwrap()
        .0;
    assert_eq!(rows[3].contacts_mean, s.contacts.mean);
    assert_eq!(rows[3].max_force_mean, s.max_force_n.mean);

    // Query: a WHERE, and the duplicates reported.
    let q = ok(&palpate(&[
        "dataset",
        "query",
        catalog.to_str().unwrap(),
        "--where",
        "scenario = 'exp1' AND valid",
    ]));
    assert!(q.contains("2 rows"), "{q}");
    assert!(
        q.contains("duplicate content") && q.contains("dup.mcap, exp1.mcap"),
        "{q}"
    );
    // The truncated copy was read up to its damage: it has steps, and it is flagged.
    let selected = dataset::query(&catalog, Some("steps > 0 AND NOT valid")).unwrap();
    assert_eq!(selected.height(), 1);
    let path = selected
        .column("path")
        .unwrap()
        .str()
        .unwrap()
        .get(0)
        .map(str::to_string);
    assert_eq!(path.as_deref(), Some("truncated.mcap"));
    let bad = palpate(&[
        "dataset",
        "query",
        catalog.to_str().unwrap(),
        "--where",
        "nope > 1",
    ]);
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("nope") && msg.contains("WHERE nope > 1"),
        "{msg}"
    );
    // Booleans compare as SQL booleans too, and the selection keeps path order.
    let t = dataset::query(&catalog, Some("valid = true")).unwrap();
    let v = dataset::query(&catalog, Some("valid")).unwrap();
    assert_eq!(t, v);
    assert_eq!(t.height(), rows.iter().filter(|r| r.valid).count());

    // Export: hive folder and metadata.
    let export = tmp.path().join("export");
    ok(&palpate(&[
        "dataset",
        "export",
        catalog.to_str().unwrap(),
        "--where",
        "valid",
        "--root",
        dir.to_str().unwrap(),
        "--out",
        export.to_str().unwrap(),
    ]));
    let r = &rows[3];
    let file = export.join(format!(
        "scenario={}/controller={}/object={}/exp1.parquet",
        r.scenario, r.controller, r.object
    ));
    let df = ParquetReader::new(File::open(&file).unwrap())
        .finish()
        .unwrap();
    assert_eq!(df.height() as u64, r.steps);
    for name in palpate::metrics::StepTable::COLUMNS {
        assert!(df.column(name).is_ok(), "no column {name}");
    }
    let meta = dataset::read_catalog(&export.join("catalog.parquet")).unwrap();
    assert_eq!(meta.len(), 4);
    let json: Json =
        serde_json::from_str(&std::fs::read_to_string(export.join("catalog.json")).unwrap())
            .unwrap();
    assert_eq!(json.as_array().unwrap().len(), 4);

    // Incremental: only the new file is read.
    std::fs::copy(golden("exp2-active"), dir.join("new.mcap")).unwrap();
    let report = dataset::index(&dir, &catalog).unwrap();
    assert_eq!(report.read, ["new.mcap"]);
    assert_eq!(report.reused, 5);
    assert_eq!(report.runs, 6);
    let again = dataset::read_catalog(&catalog).unwrap();
    assert_eq!(
        again
            .iter()
            .filter(|r| r.path != "new.mcap")
            .cloned()
            .map(|r| r.path)
            .collect::<Vec<_>>(),
        paths
    );
}

#[test]
fn the_catalog_names_exp4_configurations_and_sensors_and_reads_older_catalogs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("runs");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(golden("exp1"), dir.join("exp1.mcap")).unwrap();
    std::fs::copy(golden("exp4a-active"), dir.join("grasp.mcap")).unwrap();
    let catalog = tmp.path().join("catalog.parquet");
    dataset::index(&dir, &catalog).unwrap();
    let rows = dataset::read_catalog(&catalog).unwrap();
    let by: Vec<(&str, &str, &str)> = rows
        .iter()
        .map(|r| (r.path.as_str(), r.configuration.as_str(), r.sensor.as_str()))
        .collect();
    assert_eq!(
        by,
        [
            ("exp1.mcap", "", "perfect"),
            ("grasp.mcap", "nominal", "perfect")
        ]
    );
    let q = dataset::query(&catalog, Some("configuration = 'nominal'")).unwrap();
    assert_eq!(q.height(), 1);
    // A catalog written before the two columns existed still reads, with empty values.
    let mut df = dataset::to_dataframe(&rows).unwrap();
    df = df.drop("configuration").unwrap().drop("sensor").unwrap();
    let old = tmp.path().join("old.parquet");
    dataset::write_parquet_file(&mut df, &old).unwrap();
    let back = dataset::read_catalog(&old).unwrap();
    assert_eq!(back.len(), 2);
    assert!(back
        .iter()
        .all(|r| r.configuration.is_empty() && r.sensor.is_empty()));
    assert_eq!(back[1].steps, rows[1].steps);
}

#[test]
fn a_sweeps_options_are_catalog_columns_that_queries_compare_as_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    let r = runs.to_str().unwrap();
    ok(&palpate(&[
        "experiment",
        "exp1",
        "--seeds",
        "1",
        "--duration",
        "0.2",
        "--sweep",
        "control.contact_force=0.5,0.7",
        "--set",
        "skin.threshold=0.01",
        "--jobs",
        "2",
        "--quiet",
        "--out-dir",
        r,
    ]));
    let catalog = tmp.path().join("catalog.parquet");
    let c = catalog.to_str().unwrap();
    ok(&palpate(&["dataset", "index", r, "--out", c]));
    let rows = dataset::read_catalog(&catalog).unwrap();
    assert_eq!(rows.len(), 2);
    // 0.5 is the preset's contact force: only the other run's differs from it.
    let opts: Vec<&BTreeMap<String, String>> = rows.iter().map(|r| &r.options).collect();
    assert_eq!(
        opts[0],
        &BTreeMap::from([("skin.threshold".to_string(), "0.01".to_string())])
    );
    assert_eq!(
        opts[1].get("control.contact_force").map(String::as_str),
        Some("0.7")
    );
    let df = dataset::read_parquet(&catalog).unwrap();
    let col = df.column("control.contact_force").unwrap();
    let values: Vec<String> = (0..2).map(|i| col.get(i).unwrap().to_string()).collect();
    assert_eq!(values, ["\"0.5\"", "\"0.7\""]);
    // Numeric comparison over the text column, quoted because of the dot.
    let q = dataset::query(&catalog, Some("\"control.contact_force\" > 0.6")).unwrap();
    let selected = dataset::from_dataframe(&q, &catalog).unwrap();
    assert_eq!(selected.len(), 1);
    assert!(selected[0].path.contains("control.contact_force=0.7"));
    let q = dataset::query(&catalog, Some("\"skin.threshold\" = 0.01")).unwrap();
    assert_eq!(q.height(), 2);
    // Re-indexing reuses the rows with their options; a catalog without the option
    // columns (written before they existed) reads with no options.
    ok(&palpate(&["dataset", "index", r, "--out", c]));
    assert_eq!(dataset::read_catalog(&catalog).unwrap(), rows);
    let mut old = df
        .drop("control.contact_force")
        .unwrap()
        .drop("skin.threshold")
        .unwrap();
    let old_path = tmp.path().join("old.parquet");
    dataset::write_parquet_file(&mut old, &old_path).unwrap();
    let back = dataset::read_catalog(&old_path).unwrap();
    assert!(back.iter().all(|r| r.options.is_empty()));
    assert_eq!(back[1].steps, rows[1].steps);
}
