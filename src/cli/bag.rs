//! `palpate bag`: what a ROS bag holds (`info`, like `rosbag info`) and one topic's messages
//! as a table (`export`, Parquet or CSV, [`super::bag_export`]), one row per message with
//! its `time_ns`, one column per leaf field (array elements in their own columns, see
//! [`palpate::bag::flatten`]); and `palpate import`.
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use palpate::bag::{self, Bag};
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
    /// Rows per batch: one Parquet row group; CSV is encoded in batches of at most 1024 rows
    /// (the smaller of this and 1024). A few batches are in memory at once, and the export
    /// reads the bag twice (its columns first, then its rows), so its memory does not grow
    /// with the bag.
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
        BagCommand::Export(a) => {
            super::bag_export::export(&a.bag, &a.topic, &a.format, &a.out, a.row_group)
        }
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
