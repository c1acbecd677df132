//! Curation of a folder of run logs: a catalog (one row per `*.mcap` run log, as a Parquet
//! file), SQL queries over it, and export of the selected runs' per-step tables as a
//! hive-partitioned folder of Parquet files.
//!
//! - [`index`] walks a folder recursively, reads every `*.mcap` log (streaming, one step at a
//!   time) and writes the catalog sorted by path: what the header says (scenario,
//!   controller, hand, object, seed, program version), how long the run is, the summary
//!   figures of `palpate summary`, a BLAKE3 hash of the file's bytes, and a `valid` flag with
//!   the `reason` when a log is damaged, was killed, stopped early, raised warnings or lacks
//!   its step channel. A log that cannot be read is a row with `valid = false`, never an
//!   error of the whole index. Every option a run was configured with that differs from
//!   its scenario's preset (`--set`, `--config`, an experiment's `--sweep`) is a column
//!   named by its dotted key (`control.contact_force`), holding each row's value as text
//!   (TOML, strings without quotes; the preset's value in rows that kept it, null in rows
//!   whose options are not palpate's), so a sweep's axes are columns of its catalog. Re-indexing into an existing catalog reads only files whose
//!   size or modification time changed (both are recorded in the catalog).
//! - [`query`] runs `SELECT * FROM catalog WHERE <expr>` in SQLite (the option columns
//!   have numeric affinity there: `"control.contact_force" > 0.5` compares numbers; quote
//!   the dotted names); [`duplicates`] groups rows by content hash.
//! - [`export`] writes `scenario=…/controller=…/object=…/<run>.parquet` (the step table of
//!   [`crate::metrics::StepTable`]) and the selected catalog rows as `catalog.parquet` and
//!   `catalog.json` beside them.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::{Path, PathBuf};

use polars::prelude::{
    AnyValue, Column, DataFrame, IdxCa, IdxSize, NamedFrom, ParquetReader, PolarsError, SerReader,
    Series,
};
use serde::Serialize;

use crate::log::{topic, LogReader};
use crate::metrics::{dataframe::write_parquet, StepTable, SummaryBuilder};

/// An error of [`crate::dataset`].
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A table operation failed (reading or writing Parquet).
    #[error("{what}: {source}")]
    Table {
        /// What was being done.
        what: String,
        /// The polars error.
        #[source]
        source: PolarsError,
    },
    /// The SQL of a query is not valid over the catalog's columns.
    #[error("query `{sql}`: {detail}")]
    Query {
        /// The statement run.
        sql: String,
        /// SQLite's message.
        detail: String,
    },
    /// A catalog file lacks a column or has it with another type.
    #[error("{}: not a palpate catalog: {detail}", path.display())]
    NotACatalog {
        /// The catalog file.
        path: PathBuf,
        /// The missing or mistyped column.
        detail: String,
    },
    /// A run selected for export could not be read.
    #[error("{}: {detail}", path.display())]
    Run {
        /// The run log.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
}

/// Shorthand for results of this module.
pub type DatasetResult<T> = Result<T, DatasetError>;

/// One row of the catalog: one run log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CatalogRow {
    /// Path relative to the indexed folder, with `/` separators.
    pub path: String,
    /// Scenario (`exp1`, …, `hardware`); empty when the header could not be read.
    pub scenario: String,
    /// Hand controller.
    pub controller: String,
    /// Hand variant.
    pub hand: String,
    /// Object.
    pub object: String,
    /// Seed.
    pub seed: u64,
    /// Exp 4a's object configuration (`nominal`, `shift-fingers`, …); empty for other
    /// scenarios.
    pub configuration: String,
    /// Tactile sensor of the run (`perfect`, `tekscan`); empty when the options are not
    /// palpate's (hardware imports).
    pub sensor: String,
    /// Time covered by the logged steps (s): steps × dt.
    pub duration: f64,
    /// Steps read.
    pub steps: u64,
    /// Mean number of contacts per step.
    pub contacts_mean: f64,
    /// Mean over steps in contact of the step's largest contact force (N).
    pub max_force_mean: f64,
    /// Mean over steps in contact of the step's average contact force (N).
    pub avg_force_mean: f64,
    /// Program version that wrote the log.
    pub version: String,
    /// BLAKE3 hash of the file's bytes, hexadecimal.
    pub blake3: String,
    /// File size (bytes).
    pub size: u64,
    /// Modification time (ns since the Unix epoch).
    pub mtime_ns: u64,
    /// Whether the log is complete and clean.
    pub valid: bool,
    /// Why it is not (several reasons joined with `; `), empty when valid.
    pub reason: String,
    /// The options that differ from the scenario's preset: dotted key → value (TOML text,
    /// strings without quotes). One column per key of any row (see the module doc).
    pub options: BTreeMap<String, String>,
}

/// Every option of `cfg` by dotted key, values as TOML text (strings without quotes).
fn flat_options(cfg: &crate::scenario::RunConfig) -> BTreeMap<String, String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, x) in t {
                    walk(&format!("{prefix}{k}."), x, out);
                }
            }
            toml::Value::String(s) => {
                out.insert(prefix.trim_end_matches('.').to_string(), s.clone());
            }
            other => {
                out.insert(prefix.trim_end_matches('.').to_string(), other.to_string());
            }
        }
    }
    let mut out = BTreeMap::new();
    if let Ok(v) = toml::Value::try_from(cfg) {
        walk("", &v, &mut out);
    }
    out
}

/// The options of `cfg` that differ from the preset of `scenario`
/// ([`crate::scenario::RunConfig::preset`]).
pub fn option_changes(
    scenario: &str,
    cfg: &crate::scenario::RunConfig,
) -> BTreeMap<String, String> {
    let preset = flat_options(&crate::scenario::RunConfig::preset(scenario));
    flat_options(cfg)
        .into_iter()
        .filter(|(k, v)| preset.get(k) != Some(v))
        .collect()
}

/// The presets' options by scenario, computed once per scenario of a catalog.
#[derive(Default)]
struct Presets(BTreeMap<String, BTreeMap<String, String>>);

impl Presets {
    fn value(&mut self, scenario: &str, key: &str) -> Option<String> {
        self.0
            .entry(scenario.to_string())
            .or_insert_with(|| flat_options(&crate::scenario::RunConfig::preset(scenario)))
            .get(key)
            .cloned()
    }
}

/// Whether a catalog column holds an option (a dotted key): the fixed columns have no dot.
fn is_option_column(name: &str) -> bool {
    name.contains('.')
}

/// What [`index`] did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct IndexReport {
    /// Rows in the catalog written.
    pub runs: usize,
    /// Files read (new or changed).
    pub read: Vec<String>,
    /// Rows taken over from the previous catalog unchanged.
    pub reused: usize,
    /// Rows of the previous catalog whose file is gone (dropped).
    pub removed: usize,
    /// Rows flagged invalid.
    pub invalid: usize,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn table(what: impl Into<String>) -> impl FnOnce(PolarsError) -> DatasetError {
    let what = what.into();
    move |source| DatasetError::Table { what, source }
}

/// Every `*.mcap` file under `dir`, recursively, sorted by path (symbolic links to folders
/// are not followed, so a link loop cannot recurse forever).
pub fn find_logs(dir: &Path) -> DatasetResult<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(io(&d))? {
            let entry = entry.map_err(io(&d))?;
            let p = entry.path();
            let ty = entry.file_type().map_err(io(&p))?;
            if ty.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "mcap") {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

fn relative(dir: &Path, p: &Path) -> String {
    let rel = p.strip_prefix(dir).unwrap_or(p);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

fn size_and_mtime(p: &Path) -> DatasetResult<(u64, u64)> {
    let meta = std::fs::metadata(p).map_err(io(p))?;
    let mtime = meta
        .modified()
        .ok()
        .and_then(|m| m.duration_since(std::time::UNIX_EPOCH).ok())
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0);
    Ok((meta.len(), mtime))
}

/// BLAKE3 of a file, read in 64 KiB blocks.
pub fn hash_file(p: &Path) -> DatasetResult<String> {
    let mut f = File::open(p).map_err(io(p))?;
    let mut h = blake3::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(io(p))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().to_hex().to_string())
}

/// The catalog row of one log file (`rel` is its path relative to the indexed folder).
/// Never fails for a bad log: the row says what is wrong with it.
pub fn index_file(path: &Path, rel: &str) -> DatasetResult<CatalogRow> {
    let (size, mtime_ns) = size_and_mtime(path)?;
    let blake3 = hash_file(path)?;
    let mut row = CatalogRow {
        path: rel.to_string(),
        scenario: String::new(),
        controller: String::new(),
        hand: String::new(),
        object: String::new(),
        seed: 0,
        configuration: String::new(),
        sensor: String::new(),
        duration: 0.0,
        steps: 0,
        contacts_mean: f64::NAN,
        max_force_mean: f64::NAN,
        avg_force_mean: f64::NAN,
        version: String::new(),
        blake3,
        size,
        mtime_ns,
        valid: false,
        reason: String::new(),
        options: BTreeMap::new(),
    };
    let mut reader = match LogReader::open(path) {
        Ok(r) => r,
        Err(e) => {
            row.reason = format!("unreadable: {}", crate::error_chain::error_chain(&e));
            return Ok(row);
        }
    };
    let mut builder = SummaryBuilder::new();
    let mut reasons = Vec::new();
    let mut damaged = false;
    while let Some(step) = reader.next_step_as::<crate::log::StepContacts>() {
        match step {
            Ok(f) => builder.push_contacts(&f),
            Err(e) => {
                reasons.push(format!("damaged: {e}"));
                damaged = true;
                break;
            }
        }
    }
    let header = reader.header().clone();
    let summary = builder.finish(&header, reader.footer().map(|f| f.wall_time_s), damaged);
    if summary.steps == 0 || reader.topic_counts().get(topic::STEP).copied().unwrap_or(0) == 0 {
        reasons.push(format!("missing channel {}", topic::STEP));
    }
    match reader.footer() {
        None if !damaged => reasons.push(format!("missing channel {} (run killed)", topic::FOOTER)),
        None => {}
        Some(f) => {
            if !f.completed {
                reasons.push("run stopped before its end".to_string());
            }
            if f.warnings > 0 {
                reasons.push(format!("{} simulator warnings", f.warnings));
            }
            if f.steps != summary.steps {
                reasons.push(format!(
                    "footer counts {} steps, {} read",
                    f.steps, summary.steps
                ));
            }
        }
    }
    row.scenario = header.scenario;
    row.controller = header.controller;
    row.hand = header.hand;
    row.object = header.object;
    row.seed = header.seed;
    if let Ok(cfg) = crate::scenario::RunConfig::from_toml(&header.options_toml) {
        row.sensor = match cfg.skin.sensor {
            crate::sim::SensorKind::Perfect => "perfect",
            crate::sim::SensorKind::Tekscan => "tekscan",
        }
        .to_string();
        if row.scenario == "exp4a" {
            row.configuration = crate::scenario::exp4::CONFIGURATIONS
                .get(cfg.exp4.configuration)
                .map_or(String::new(), |c| c.to_string());
        }
        row.options = option_changes(&row.scenario, &cfg);
    }
    row.version = header.version;
    row.steps = summary.steps;
    row.duration = summary.sim_time_s;
    row.contacts_mean = summary.contacts.mean;
    row.max_force_mean = summary.max_force_n.mean;
    row.avg_force_mean = summary.avg_force_n.mean;
    row.valid = reasons.is_empty();
    row.reason = reasons.join("; ");
    Ok(row)
}

/// The column names of a catalog, in order.
pub const COLUMNS: [&str; 19] = [
    "path",
    "scenario",
    "controller",
    "hand",
    "object",
    "seed",
    "configuration",
    "sensor",
    "duration",
    "steps",
    "contacts_mean",
    "max_force_mean",
    "avg_force_mean",
    "version",
    "blake3",
    "size",
    "mtime_ns",
    "valid",
    "reason",
];

/// Catalog rows as a DataFrame with [`COLUMNS`], then one column per option key of any
/// row's [`CatalogRow::options`], sorted.
pub fn to_dataframe(rows: &[CatalogRow]) -> DatasetResult<DataFrame> {
    fn s<T>(rows: &[CatalogRow], f: impl Fn(&CatalogRow) -> T) -> Vec<T> {
        rows.iter().map(f).collect()
    }
    let c = |name: &str, series: Series| Column::from(series.with_name(name.into()));
    let cols = vec![
        c("path", Series::new("".into(), s(rows, |r| r.path.clone()))),
        c(
            "scenario",
            Series::new("".into(), s(rows, |r| r.scenario.clone())),
        ),
        c(
            "controller",
            Series::new("".into(), s(rows, |r| r.controller.clone())),
        ),
        c("hand", Series::new("".into(), s(rows, |r| r.hand.clone()))),
        c(
            "object",
            Series::new("".into(), s(rows, |r| r.object.clone())),
        ),
        c("seed", Series::new("".into(), s(rows, |r| r.seed))),
        c(
            "configuration",
            Series::new("".into(), s(rows, |r| r.configuration.clone())),
        ),
        c(
            "sensor",
            Series::new("".into(), s(rows, |r| r.sensor.clone())),
        ),
        c("duration", Series::new("".into(), s(rows, |r| r.duration))),
        c("steps", Series::new("".into(), s(rows, |r| r.steps))),
        c(
            "contacts_mean",
            Series::new("".into(), s(rows, |r| finite(r.contacts_mean))),
        ),
        c(
            "max_force_mean",
            Series::new("".into(), s(rows, |r| finite(r.max_force_mean))),
        ),
        c(
            "avg_force_mean",
            Series::new("".into(), s(rows, |r| finite(r.avg_force_mean))),
        ),
        c(
            "version",
            Series::new("".into(), s(rows, |r| r.version.clone())),
        ),
        c(
            "blake3",
            Series::new("".into(), s(rows, |r| r.blake3.clone())),
        ),
        c("size", Series::new("".into(), s(rows, |r| r.size))),
        c("mtime_ns", Series::new("".into(), s(rows, |r| r.mtime_ns))),
        c("valid", Series::new("".into(), s(rows, |r| r.valid))),
        c(
            "reason",
            Series::new("".into(), s(rows, |r| r.reason.clone())),
        ),
    ];
    let mut cols = cols;
    let keys: std::collections::BTreeSet<&String> =
        rows.iter().flat_map(|r| r.options.keys()).collect();
    let mut presets = Presets::default();
    for key in keys {
        // A row that kept the preset's value shows it; a row without palpate options
        // (its sensor is unknown) has none.
        let values: Vec<Option<String>> = rows
            .iter()
            .map(|r| match r.options.get(key) {
                Some(v) => Some(v.clone()),
                None if !r.sensor.is_empty() => presets.value(&r.scenario, key),
                None => None,
            })
            .collect();
        cols.push(c(key, Series::new("".into(), values)));
    }
    DataFrame::new(rows.len(), cols).map_err(table("building the catalog"))
}

/// Non-finite figures (a run without contacts has no force means) are stored as nulls.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Catalog rows from a DataFrame with [`COLUMNS`] (extra columns are ignored).
pub fn from_dataframe(df: &DataFrame, label: &Path) -> DatasetResult<Vec<CatalogRow>> {
    let bad = |detail: String| DatasetError::NotACatalog {
        path: label.to_path_buf(),
        detail,
    };
    let series = |name: &str| -> DatasetResult<Series> {
        df.column(name)
            .map(|c| c.as_materialized_series().clone())
            .map_err(|_| bad(format!("no column `{name}`")))
    };
    let strings = |name: &str| -> DatasetResult<Vec<String>> {
        let s = series(name)?;
        let ca = s.str().map_err(|e| bad(format!("column `{name}`: {e}")))?;
        Ok((0..ca.len())
            .map(|i| ca.get(i).unwrap_or_default().to_string())
            .collect())
    };
    let u64s = |name: &str| -> DatasetResult<Vec<u64>> {
        let s = series(name)?;
        let ca = s.u64().map_err(|e| bad(format!("column `{name}`: {e}")))?;
        Ok((0..ca.len()).map(|i| ca.get(i).unwrap_or(0)).collect())
    };
    let f64s = |name: &str| -> DatasetResult<Vec<f64>> {
        let s = series(name)?;
        let ca = s.f64().map_err(|e| bad(format!("column `{name}`: {e}")))?;
        Ok((0..ca.len())
            .map(|i| ca.get(i).unwrap_or(f64::NAN))
            .collect())
    };
    let bools = |name: &str| -> DatasetResult<Vec<bool>> {
        let s = series(name)?;
        let ca = s.bool().map_err(|e| bad(format!("column `{name}`: {e}")))?;
        Ok((0..ca.len()).map(|i| ca.get(i).unwrap_or(false)).collect())
    };
    let path = strings("path")?;
    let scenario = strings("scenario")?;
    let controller = strings("controller")?;
    let hand = strings("hand")?;
    let object = strings("object")?;
    let seed = u64s("seed")?;
    // Catalogs written before these two columns existed read as empty strings.
    let optional = |name: &str| -> DatasetResult<Vec<String>> {
        if df.column(name).is_ok() {
            strings(name)
        } else {
            Ok(vec![String::new(); df.height()])
        }
    };
    let configuration = optional("configuration")?;
    let sensor = optional("sensor")?;
    let duration = f64s("duration")?;
    let steps = u64s("steps")?;
    let contacts_mean = f64s("contacts_mean")?;
    let max_force_mean = f64s("max_force_mean")?;
    let avg_force_mean = f64s("avg_force_mean")?;
    let version = strings("version")?;
    let blake3 = strings("blake3")?;
    let size = u64s("size")?;
    let mtime_ns = u64s("mtime_ns")?;
    let valid = bools("valid")?;
    let reason = strings("reason")?;
    // Option columns (catalogs written before they existed have none): a row's options
    // are the values that differ from its scenario's preset.
    let mut options = vec![BTreeMap::new(); df.height()];
    let mut presets = Presets::default();
    for col in df.columns() {
        let name = col.name().as_str();
        if !is_option_column(name) {
            continue;
        }
        let s = col.as_materialized_series();
        let ca = s.str().map_err(|e| bad(format!("column `{name}`: {e}")))?;
        for (i, opts) in options.iter_mut().enumerate() {
            if let Some(v) = ca.get(i) {
                if presets.value(&scenario[i], name).as_deref() != Some(v) {
                    opts.insert(name.to_string(), v.to_string());
                }
            }
        }
    }
    Ok((0..df.height())
        .map(|i| CatalogRow {
            path: path[i].clone(),
            scenario: scenario[i].clone(),
            controller: controller[i].clone(),
            hand: hand[i].clone(),
            object: object[i].clone(),
            seed: seed[i],
            configuration: configuration[i].clone(),
            sensor: sensor[i].clone(),
            duration: duration[i],
            steps: steps[i],
            contacts_mean: contacts_mean[i],
            max_force_mean: max_force_mean[i],
            avg_force_mean: avg_force_mean[i],
            version: version[i].clone(),
            blake3: blake3[i].clone(),
            size: size[i],
            mtime_ns: mtime_ns[i],
            valid: valid[i],
            reason: reason[i].clone(),
            options: std::mem::take(&mut options[i]),
        })
        .collect())
}

/// Reads a Parquet file into a DataFrame.
pub fn read_parquet(path: &Path) -> DatasetResult<DataFrame> {
    let f = File::open(path).map_err(io(path))?;
    ParquetReader::new(f)
        .finish()
        .map_err(table(format!("reading {}", path.display())))
}

/// Writes a DataFrame as a Parquet file.
pub fn write_parquet_file(df: &mut DataFrame, path: &Path) -> DatasetResult<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let f = File::create(path).map_err(io(path))?;
    write_parquet(df, BufWriter::new(f)).map_err(table(format!("writing {}", path.display())))?;
    Ok(())
}

/// Reads a catalog file.
pub fn read_catalog(path: &Path) -> DatasetResult<Vec<CatalogRow>> {
    from_dataframe(&read_parquet(path)?, path)
}

/// Indexes the run logs under `dir` into the catalog `out` (see the [module
/// documentation](self)). When `out` exists, rows of files with the same size and
/// modification time are kept without reading the file again.
pub fn index(dir: &Path, out: &Path) -> DatasetResult<IndexReport> {
    let previous: BTreeMap<String, CatalogRow> = if out.exists() {
        read_catalog(out)?
            .into_iter()
            .map(|r| (r.path.clone(), r))
            .collect()
    } else {
        BTreeMap::new()
    };
    let out_abs = std::fs::canonicalize(out).ok();
    let mut rows = Vec::new();
    let mut read = Vec::new();
    let mut reused = 0;
    for p in find_logs(dir)? {
        if out_abs.is_some() && std::fs::canonicalize(&p).ok() == out_abs {
            continue;
        }
        let rel = relative(dir, &p);
        let (size, mtime_ns) = size_and_mtime(&p)?;
        match previous.get(&rel) {
            Some(r) if r.size == size && r.mtime_ns == mtime_ns => {
                rows.push(r.clone());
                reused += 1;
            }
            _ => {
                rows.push(index_file(&p, &rel)?);
                read.push(rel);
            }
        }
    }
    rows.sort_by(|a, b| a.path.cmp(&b.path));
    let kept: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.path.as_str()).collect();
    let removed = previous
        .keys()
        .filter(|k| !kept.contains(k.as_str()))
        .count();
    let mut df = to_dataframe(&rows)?;
    write_parquet_file(&mut df, out)?;
    Ok(IndexReport {
        runs: rows.len(),
        read,
        reused,
        removed,
        invalid: rows.iter().filter(|r| !r.valid).count(),
    })
}

/// The rows of a catalog selected by an SQL expression (`None`: all), in path order:
/// `SELECT * FROM catalog WHERE <expr> ORDER BY path`, run by SQLite over an in-memory
/// copy of the catalog (every column; booleans are 0/1, so `valid` and `valid = true`
/// both work).
pub fn query(catalog: &Path, where_: Option<&str>) -> DatasetResult<DataFrame> {
    let df = read_parquet(catalog)?;
    // Checks the columns before running SQL on them.
    from_dataframe(&df, catalog)?;
    let filter = match where_ {
        Some(w) if !w.trim().is_empty() => format!(" WHERE {w}"),
        _ => String::new(),
    };
    let sql = format!("SELECT {ROW} FROM catalog{filter} ORDER BY path, {ROW}");
    let rows = sql_rows(&df, &sql).map_err(|e| DatasetError::Query {
        sql: format!("SELECT * FROM catalog{filter} ORDER BY path"),
        detail: e.to_string(),
    })?;
    let idx = IdxCa::from_vec("".into(), rows);
    df.take(&idx)
        .map_err(table(format!("selecting rows of {}", catalog.display())))
}

/// The row-number column `query` adds to SQLite's copy of the catalog.
const ROW: &str = "__palpate_row";

/// Loads `df` into an in-memory SQLite table `catalog` (plus the row number [`ROW`]) and
/// returns the row numbers `sql` selects.
fn sql_rows(df: &DataFrame, sql: &str) -> rusqlite::Result<Vec<IdxSize>> {
    use rusqlite::types::Value;
    let db = rusqlite::Connection::open_in_memory()?;
    let cols = df.columns();
    let quote = |n: &str| format!("\"{}\"", n.replace('"', "\"\""));
    let mut decl = vec![format!("{ROW} INTEGER")];
    // Option columns hold TOML text; numeric affinity stores the numbers among them as
    // numbers, so that `"control.contact_force" > 0.5` compares numerically.
    decl.extend(cols.iter().map(|c| {
        let name = c.name().as_str();
        if is_option_column(name) {
            format!("{} NUMERIC", quote(name))
        } else {
            quote(name)
        }
    }));
    db.execute_batch(&format!("CREATE TABLE catalog ({})", decl.join(", ")))?;
    let marks = vec!["?"; cols.len() + 1].join(", ");
    {
        let tx = db.unchecked_transaction()?;
        let mut ins = tx.prepare(&format!("INSERT INTO catalog VALUES ({marks})"))?;
        let mut values = Vec::with_capacity(cols.len() + 1);
        for i in 0..df.height() {
            values.clear();
            values.push(Value::Integer(i as i64));
            for c in cols {
                values.push(match c.get(i) {
                    Ok(AnyValue::Null) => Value::Null,
                    Ok(AnyValue::Boolean(b)) => Value::Integer(b as i64),
                    Ok(AnyValue::String(s)) => Value::Text(s.to_string()),
                    Ok(AnyValue::StringOwned(s)) => Value::Text(s.to_string()),
                    Ok(AnyValue::Float64(x)) => Value::Real(x),
                    Ok(AnyValue::Float32(x)) => Value::Real(x as f64),
                    Ok(AnyValue::UInt64(x)) => Value::Integer(x as i64),
                    Ok(AnyValue::UInt32(x)) => Value::Integer(x as i64),
                    Ok(AnyValue::Int64(x)) => Value::Integer(x),
                    Ok(AnyValue::Int32(x)) => Value::Integer(x as i64),
                    Ok(other) => Value::Text(other.to_string()),
                    Err(_) => Value::Null,
                });
            }
            ins.execute(rusqlite::params_from_iter(values.iter()))?;
        }
        drop(ins);
        tx.commit()?;
    }
    let mut sel = db.prepare(sql)?;
    let out = sel
        .query_map([], |r| r.get::<_, i64>(0))?
        .map(|r| r.map(|i| i as IdxSize))
        .collect();
    out
}

/// Groups of rows with the same content hash (two or more paths each), by hash.
pub fn duplicates(rows: &[CatalogRow]) -> Vec<(String, Vec<String>)> {
    let mut by_hash: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for r in rows {
        by_hash.entry(&r.blake3).or_default().push(r.path.clone());
    }
    by_hash
        .into_iter()
        .filter(|(_, v)| v.len() > 1)
        .map(|(h, mut v)| {
            v.sort();
            (h.to_string(), v)
        })
        .collect()
}

/// A partition value or file name made safe for a path: characters other than ASCII
/// letters, digits, `.`, `-` and `_` become `_`; empty becomes `unknown`.
pub fn path_safe(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.chars().all(|c| c == '.') {
        "unknown".to_string()
    } else {
        out
    }
}

/// What [`export`] wrote.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ExportReport {
    /// Step tables written, relative to the output folder, in path order.
    pub files: Vec<String>,
    /// Selected rows skipped because their log cannot be read (path and reason).
    pub skipped: Vec<(String, String)>,
}

/// Writes the step tables of the runs of `catalog` selected by `where_` under `out` (see the
/// [module documentation](self)). Logs are found relative to `root` (the indexed folder;
/// by default the catalog's folder). Unreadable logs are skipped and reported; a damaged
/// log contributes the steps before its damage.
pub fn export(
    catalog: &Path,
    where_: Option<&str>,
    root: &Path,
    out: &Path,
) -> DatasetResult<ExportReport> {
    let mut selected = query(catalog, where_)?;
    let rows = from_dataframe(&selected, catalog)?;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut files = Vec::new();
    let mut skipped = Vec::new();
    for r in &rows {
        let log = root.join(&r.path);
        let (table, _, _) = match StepTable::from_log(&log) {
            Ok(t) => t,
            Err(e) => {
                skipped.push((r.path.clone(), crate::error_chain::error_chain(&e)));
                continue;
            }
        };
        let stem = r.path.strip_suffix(".mcap").unwrap_or(&r.path);
        let rel = format!(
            "scenario={}/controller={}/object={}/{}.parquet",
            path_safe(&r.scenario),
            path_safe(&r.controller),
            path_safe(&r.object),
            path_safe(&stem.replace('/', "__"))
        );
        let mut df: DataFrame = table.to_dataframe().map_err(table_err(&log))?;
        write_parquet_file(&mut df, &out.join(&rel))?;
        files.push(rel);
    }
    write_parquet_file(&mut selected, &out.join("catalog.parquet"))?;
    let json = serde_json::to_string_pretty(&rows).map_err(|e| DatasetError::Run {
        path: catalog.to_path_buf(),
        detail: format!("cannot render the catalog as JSON: {e}"),
    })?;
    let meta = out.join("catalog.json");
    std::fs::write(&meta, json).map_err(io(&meta))?;
    Ok(ExportReport { files, skipped })
}

fn table_err(log: &Path) -> impl FnOnce(PolarsError) -> DatasetError + '_ {
    move |source| DatasetError::Table {
        what: format!("step table of {}", log.display()),
        source,
    }
}
