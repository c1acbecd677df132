//! `palpate bag`: what a ROS bag holds (`info`, like `rosbag info`) and one topic's messages
//! as a table (`export`, Parquet through polars or CSV written here), one row per message
//! with its `time_ns`, one column per leaf field (array elements in their own columns, see
//! [`palpate::bag::flatten`]).
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use palpate::bag::{self, Bag, ColumnType, Leaf, TopicSchema};
use polars::prelude::{Column, DataFrame, NamedFrom, Series};
use serde::Serialize;

use super::{print_line, CliError};

/// `palpate bag …`.
#[derive(Debug, Subcommand)]
pub enum BagCommand {
    /// Topics, types, message counts and time span of a bag.
    Info(InfoArgs),
    /// One topic's messages as a table: Parquet or CSV.
    Export(ExportArgs),
}

/// `palpate bag info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// ROS 1 `.bag`, ROS 2 bag directory, `.db3` or `.mcap` file.
    pub bag: PathBuf,
    /// Print JSON: `{"format", "topics": [{"name", "type", "count"}], "start_ns", "end_ns",
    /// "message_count"}`.
    #[arg(long)]
    pub json: bool,
}

/// `palpate bag export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The bag.
    pub bag: PathBuf,
    /// Topic to export.
    #[arg(long)]
    pub topic: String,
    /// parquet or csv.
    #[arg(long)]
    pub format: String,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
    /// Rows held in memory at once: one Parquet row group, one batch of CSV lines. The
    /// export reads the bag twice (its columns first, then its rows), so its memory does
    /// not grow with the bag.
    #[arg(long, default_value_t = 8192, value_name = "ROWS")]
    pub row_group: usize,
}

/// `palpate import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The bag.
    pub bag: PathBuf,
    /// Import map: a TOML file, or `builtin:allegro-kuka`.
    #[arg(long)]
    pub map: String,
    /// Output run log (MCAP).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `palpate import`.
pub fn import(a: ImportArgs) -> Result<(), CliError> {
    use palpate::bag::import::{self, ImportMap};
    let map = ImportMap::load(&a.map).map_err(|e| CliError::from_err(&e))?;
    let b = open(&a.bag)?;
    let r = import::import(&b, &map, &a.out).map_err(|e| CliError::from_err(&e))?;
    print_line(&format!(
        "{}: {} steps (dt {:.6} s), {} in contact",
        a.out.display(),
        r.steps,
        r.dt,
        r.steps_in_contact
    ))?;
    if !r.unmapped_joints.is_empty() {
        print_line(&format!(
            "joints not in the map, held at their initial position: {}",
            r.unmapped_joints.join(", ")
        ))?;
    }
    Ok(())
}

/// Runs a `palpate bag` command.
pub fn bag(cmd: BagCommand) -> Result<(), CliError> {
    match cmd {
        BagCommand::Info(a) => info(&a.bag, a.json),
        BagCommand::Export(a) => export(&a.bag, &a.topic, &a.format, &a.out, a.row_group),
    }
}

#[derive(Serialize)]
struct TopicJson<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    ty: &'a str,
    count: u64,
}

#[derive(Serialize)]
struct InfoJson<'a> {
    path: String,
    format: bag::Format,
    topics: Vec<TopicJson<'a>>,
    start_ns: Option<u64>,
    end_ns: Option<u64>,
    message_count: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    damage: Option<&'a str>,
}

fn open(path: &Path) -> Result<Bag, CliError> {
    bag::open(path).map_err(|e| CliError::from_err(&e))
}

fn info(path: &Path, json: bool) -> Result<(), CliError> {
    let b = open(path)?;
    let info = b.info();
    if json {
        let j = InfoJson {
            path: path.display().to_string(),
            format: info.format,
            topics: info
                .topics
                .iter()
                .map(|t| TopicJson {
                    name: &t.name,
                    ty: &t.msgtype,
                    count: t.count,
                })
                .collect(),
            start_ns: info.start_ns,
            end_ns: info.end_ns,
            message_count: info.message_count,
            damage: info.damage.as_deref(),
        };
        let text = serde_json::to_string_pretty(&j)
            .map_err(|e| CliError(format!("cannot render JSON: {e}")))?;
        return print_line(&text);
    }
    let format = serde_json::to_value(info.format)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    print_line(&format!("path:       {}", path.display()))?;
    print_line(&format!("format:     {format}"))?;
    match (info.start_ns, info.end_ns) {
        (Some(s), Some(e)) => {
            print_line(&format!(
                "duration:   {:.3} s",
                e.saturating_sub(s) as f64 * 1e-9
            ))?;
            print_line(&format!("start:      {:.9} s ({s} ns)", s as f64 * 1e-9))?;
            print_line(&format!("end:        {:.9} s ({e} ns)", e as f64 * 1e-9))?;
        }
        _ => print_line("duration:   (no messages)")?,
    }
    print_line(&format!("messages:   {}", info.message_count))?;
    let wn = info.topics.iter().map(|t| t.name.len()).max().unwrap_or(0);
    let wc = info
        .topics
        .iter()
        .map(|t| t.count.to_string().len())
        .max()
        .unwrap_or(1);
    for (i, t) in info.topics.iter().enumerate() {
        let label = if i == 0 { "topics:" } else { "" };
        print_line(&format!(
            "{label:<11} {:<wn$}  {:>wc$} msgs  : {}",
            t.name, t.count, t.msgtype
        ))?;
    }
    if let Some(d) = &info.damage {
        print_line(&format!("damage:     {d}"))?;
    }
    Ok(())
}

/// Output format of `bag export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TableFormat {
    Parquet,
    Csv,
}

/// An owned cell of the exported table.
#[derive(Debug, Clone, PartialEq)]
enum Cell {
    Bool(bool),
    Int(i64),
    UInt(u64),
    F32(f32),
    F64(f64),
    Str(String),
    Bytes(Vec<u8>),
}

fn cell(l: &Leaf<'_>) -> Cell {
    match *l {
        Leaf::Bool(b) => Cell::Bool(b),
        Leaf::I8(x) => Cell::Int(x.into()),
        Leaf::I16(x) => Cell::Int(x.into()),
        Leaf::I32(x) => Cell::Int(x.into()),
        Leaf::I64(x) => Cell::Int(x),
        Leaf::U8(x) => Cell::UInt(x.into()),
        Leaf::U16(x) => Cell::UInt(x.into()),
        Leaf::U32(x) => Cell::UInt(x.into()),
        Leaf::U64(x) => Cell::UInt(x),
        Leaf::F32(x) => Cell::F32(x),
        Leaf::F64(x) => Cell::F64(x),
        Leaf::Str(s) => Cell::Str(s.to_string()),
        Leaf::Bytes(b) => Cell::Bytes(b.to_vec()),
    }
}

/// The topic's columns, from a first pass over its messages (decoded, nothing kept: a
/// column may first appear in any message). Only messages of a shape not seen before
/// ([`bag::leaves`]) are flattened with their names.
fn topic_schema(b: &Bag, topic: &str) -> Result<(TopicSchema, u64), CliError> {
    let mut schema = TopicSchema::new();
    // Shapes seen, per message type (a topic may carry more than one).
    let mut seen: BTreeMap<String, BTreeSet<Vec<usize>>> = BTreeMap::new();
    let mut count = 0;
    let mut shape = Vec::new();
    for_values(b, topic, |_, v| {
        shape.clear();
        bag::shape(v, &mut shape);
        let ty = type_name(v);
        if !seen.get(ty).is_some_and(|s| s.contains(&shape)) {
            schema.observe(&bag::flatten(v));
            seen.entry(ty.to_string())
                .or_default()
                .insert(shape.clone());
        }
        count += 1;
        Ok(())
    })?;
    Ok((schema, count))
}

/// The message type of a decoded message (empty for a value that is not a struct).
fn type_name(v: &bag::Value) -> &str {
    v.as_struct().map_or("", |s| s.type_name())
}

/// Calls `f` with the time and the decoded value of every message of `topic`, in order.
fn for_values(
    b: &Bag,
    topic: &str,
    mut f: impl FnMut(u64, &bag::Value) -> Result<(), CliError>,
) -> Result<(), CliError> {
    let messages = b
        .messages(Some(&[topic]))
        .map_err(|e| CliError::from_err(&e))?;
    for m in messages {
        let m = m.map_err(|e| CliError::from_err(&e))?;
        let v = b.decode(&m).map_err(|e| CliError::from_err(&e))?;
        f(m.time_ns, &v)?;
    }
    Ok(())
}

/// Second pass: the topic's rows, aligned to `schema`'s columns, handed to `sink` in groups
/// of at most `group` (times and rows). The column of each leaf is looked up by name once
/// per message shape.
fn for_row_groups(
    b: &Bag,
    topic: &str,
    schema: &TopicSchema,
    group: usize,
    mut sink: impl FnMut(&[u64], &[Vec<Option<Cell>>]) -> Result<(), CliError>,
) -> Result<(), CliError> {
    let mut times = Vec::with_capacity(group);
    let mut rows: Vec<Vec<Option<Cell>>> = Vec::with_capacity(group);
    // Columns of the leaves, per message type and shape.
    let mut columns: BTreeMap<String, BTreeMap<Vec<usize>, Vec<Option<usize>>>> = BTreeMap::new();
    let mut shape = Vec::new();
    let n = schema.columns().len();
    for_values(b, topic, |t, v| {
        let mut leaves = Vec::with_capacity(n);
        shape.clear();
        bag::leaves(v, &mut leaves, &mut shape);
        let ty = type_name(v);
        if !columns.get(ty).is_some_and(|c| c.contains_key(&shape)) {
            let at = bag::flatten(v)
                .iter()
                .map(|(name, _)| schema.position(name))
                .collect();
            columns
                .entry(ty.to_string())
                .or_default()
                .insert(shape.clone(), at);
        }
        let mut row = vec![None; n];
        for (leaf, at) in leaves.iter().zip(&columns[ty][&shape]) {
            if let Some(i) = at {
                row[*i] = Some(cell(leaf));
            }
        }
        rows.push(row);
        times.push(t);
        if rows.len() == group {
            sink(&times, &rows)?;
            times.clear();
            rows.clear();
        }
        Ok(())
    })?;
    if !rows.is_empty() {
        sink(&times, &rows)?;
    }
    Ok(())
}

fn export(
    path: &Path,
    topic: &str,
    format: &str,
    out: &Path,
    row_group: usize,
) -> Result<(), CliError> {
    if row_group == 0 {
        return Err(CliError("--row-group must be at least 1".into()));
    }
    let format = match format {
        "parquet" => TableFormat::Parquet,
        "csv" => TableFormat::Csv,
        other => {
            return Err(CliError(format!(
                "unknown format `{other}`: expected parquet or csv"
            )))
        }
    };
    let b = open(path)?;
    let (schema, count) = topic_schema(&b, topic)?;
    let file = std::fs::File::create(out)
        .map_err(|e| CliError(format!("cannot create {}: {e}", out.display())))?;
    let mut w = std::io::BufWriter::new(file);
    let write_err = |e: &dyn std::fmt::Display| CliError(format!("writing {}: {e}", out.display()));
    let table_err =
        |e: polars::prelude::PolarsError| CliError(format!("building the table of {topic}: {e}"));
    match format {
        TableFormat::Parquet => {
            // The columns' types come from the schema alone (an empty table of it).
            let empty = dataframe(&schema, &[], &[]).map_err(table_err)?;
            let mut batched = palpate::metrics::dataframe::parquet_writer(&mut w)
                .batched(empty.schema())
                .map_err(|e| write_err(&e))?;
            for_row_groups(&b, topic, &schema, row_group, |times, rows| {
                let df = dataframe(&schema, times, rows).map_err(table_err)?;
                batched.write_batch(&df).map_err(|e| write_err(&e))
            })?;
            batched.finish().map_err(|e| write_err(&e))?;
        }
        TableFormat::Csv => {
            write_csv_header(&mut w, &schema).map_err(|e| write_err(&e))?;
            for_row_groups(&b, topic, &schema, row_group, |times, rows| {
                write_csv_rows(&mut w, &schema, times, rows).map_err(|e| write_err(&e))
            })?;
        }
    }
    w.flush().map_err(|e| write_err(&e))?;
    eprintln!(
        "{}: {count} messages of {topic}, {} columns",
        out.display(),
        schema.columns().len() + 1
    );
    Ok(())
}

/// The cell of column `i` of a row, if it has one.
fn cell_at(row: &[Option<Cell>], i: usize) -> Option<&Cell> {
    row.get(i).and_then(Option::as_ref)
}

/// The table as a DataFrame: `time_ns` (UInt64), then one column per schema column, typed
/// after it (integers widened to Int64/UInt64 keeping their sign, byte arrays Binary).
fn dataframe(
    schema: &TopicSchema,
    times: &[u64],
    rows: &[Vec<Option<Cell>>],
) -> polars::prelude::PolarsResult<DataFrame> {
    let mut cols = vec![Column::from(Series::new("time_ns".into(), times))];
    for (i, c) in schema.columns().iter().enumerate() {
        let name = c.name.as_str().into();
        let s = match c.ty {
            ColumnType::Bool => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::Bool(b)) => Some(*b),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::I8 | ColumnType::I16 | ColumnType::I32 | ColumnType::I64 => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::Int(x)) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::U8 | ColumnType::U16 | ColumnType::U32 | ColumnType::U64 => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::UInt(x)) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::F32 => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::F32(x)) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::F64 => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::F64(x)) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::String => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::Str(s)) => Some(s.as_str()),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            ColumnType::Bytes => Series::new(
                name,
                rows.iter()
                    .map(|r| match cell_at(r, i) {
                        Some(Cell::Bytes(b)) => Some(b.as_slice()),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
        };
        cols.push(Column::from(s));
    }
    DataFrame::new(times.len(), cols)
}

/// A CSV field: quoted when it holds a comma, quote or line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn write_csv_header<W: Write>(w: &mut W, schema: &TopicSchema) -> std::io::Result<()> {
    let mut line = String::from("time_ns");
    for c in schema.columns() {
        line.push(',');
        line.push_str(&csv_field(&c.name));
    }
    writeln!(w, "{line}")
}

fn write_csv_rows<W: Write>(
    w: &mut W,
    schema: &TopicSchema,
    times: &[u64],
    rows: &[Vec<Option<Cell>>],
) -> std::io::Result<()> {
    let mut line = String::new();
    for (t, row) in times.iter().zip(rows) {
        line.clear();
        line.push_str(&t.to_string());
        for i in 0..schema.columns().len() {
            line.push(',');
            match row.get(i).and_then(Option::as_ref) {
                None => {}
                Some(Cell::Bool(b)) => line.push_str(if *b { "true" } else { "false" }),
                Some(Cell::Int(x)) => line.push_str(&x.to_string()),
                Some(Cell::UInt(x)) => line.push_str(&x.to_string()),
                // Shortest text that reads back to the same float.
                Some(Cell::F32(x)) => line.push_str(&x.to_string()),
                Some(Cell::F64(x)) => line.push_str(&x.to_string()),
                Some(Cell::Str(s)) => line.push_str(&csv_field(s)),
                // Byte arrays as lowercase hex.
                Some(Cell::Bytes(b)) => {
                    for byte in b {
                        line.push_str(&format!("{byte:02x}"));
                    }
                }
            }
        }
        writeln!(w, "{line}")?;
    }
    Ok(())
}
