//! Replay of a set of logs (a folder, or the rows of a dataset catalog a query selects)
//! through one changed controller, optionally one shard of the set only
//! ([`crate::shard`], on each log's path relative to the set's root), with one summary
//! row of torque differences per log.
//!
//! A log that cannot be replayed is a row with its error, never an error of the batch.
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{replay_file, ReplayOptions, ReplayReport};
use crate::dataset::{self, DatasetError};
use crate::shard::Shard;

/// One log of the set: its name (path relative to the set's root, `/`-separated) and file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchLog {
    /// The path relative to the root; also what the shard is computed from.
    pub name: String,
    /// The file.
    pub path: PathBuf,
}

fn relative(root: &Path, p: &Path) -> String {
    p.strip_prefix(root)
        .unwrap_or(p)
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// Every `*.mcap` log under `dir`, recursively, in path order.
pub fn logs_in_folder(dir: &Path) -> Result<Vec<BatchLog>, DatasetError> {
    Ok(dataset::find_logs(dir)?
        .into_iter()
        .map(|path| BatchLog {
            name: relative(dir, &path),
            path,
        })
        .collect())
}

/// The logs of the catalog rows selected by `where_` (SQL over the catalog's columns, see
/// [`dataset::query`]), found relative to `root`, in path order.
pub fn logs_in_catalog(
    catalog: &Path,
    where_: Option<&str>,
    root: &Path,
) -> Result<Vec<BatchLog>, DatasetError> {
    let df = dataset::query(catalog, where_)?;
    Ok(dataset::from_dataframe(&df, catalog)?
        .into_iter()
        .map(|r| BatchLog {
            path: root.join(&r.path),
            name: r.path,
        })
        .collect())
}

/// Options of [`replay_batch`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BatchOptions {
    /// Largest torque difference (N·m) a log may show and pass; default 0.
    pub tolerance: f64,
    /// Write each replayed log as `<out_dir>/<name>` (folders created); default: none.
    pub out_dir: Option<PathBuf>,
    /// Logs replayed at once; default (0) 1.
    pub jobs: usize,
    /// Only this shard of the set; default: every log.
    pub shard: Option<Shard>,
    /// Restart the controller at gaps ([`ReplayOptions::restart_after_gap`]); default false.
    pub restart_after_gap: bool,
}

/// One row of the summary: a log's torque differences, or why it could not be replayed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchRow {
    /// The log's name (relative path).
    pub log: String,
    /// Its shard among [`BatchReport::shards`].
    pub shard: usize,
    /// Steps replayed.
    pub steps: u64,
    /// Steps whose torques differ from the logged ones.
    pub steps_differing: u64,
    /// Largest difference (N·m).
    pub max: f64,
    /// RMS difference over every joint and step (N·m).
    pub rms: f64,
    /// The joint with the largest difference (empty when none differs).
    pub worst_joint: String,
    /// Options the replay changed, `key=replayed (logged)`.
    pub changes: Vec<String>,
    /// Every torque bit-identical to the log.
    pub identical: bool,
    /// No torque differs by more than the tolerance.
    pub passed: bool,
    /// Why the replay stopped early (a damaged log).
    pub stopped: Option<String>,
    /// Why the log could not be replayed at all.
    pub error: Option<String>,
}

/// The rows of a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchReport {
    /// Shards of the set (1 without `--shard`).
    pub shards: usize,
    /// The shard replayed, `K/N`, if any.
    pub shard: Option<String>,
    /// Logs in the whole set.
    pub logs_in_set: usize,
    /// One row per replayed log, in path order.
    pub logs: Vec<BatchRow>,
}

impl BatchReport {
    /// Rows that could not be replayed.
    pub fn errors(&self) -> usize {
        self.logs.iter().filter(|r| r.error.is_some()).count()
    }

    /// Rows replayed but outside the tolerance.
    pub fn not_passed(&self) -> usize {
        self.logs
            .iter()
            .filter(|r| r.error.is_none() && !r.passed)
            .count()
    }
}

fn row(name: &str, shard: usize, report: Result<ReplayReport, String>) -> BatchRow {
    match report {
        Ok(r) => {
            let t = &r.torques;
            let worst = t.joints.iter().filter(|j| j.max > 0.0).fold(
                None::<&super::JointDiff>,
                |best, j| match best {
                    Some(b) if b.max >= j.max => Some(b),
                    _ => Some(j),
                },
            );
            BatchRow {
                log: name.to_string(),
                shard,
                steps: r.steps,
                steps_differing: t.steps_differing,
                max: t.max,
                rms: t.rms,
                worst_joint: worst.map(|j| j.joint.clone()).unwrap_or_default(),
                changes: r
                    .changes
                    .iter()
                    .map(|c| format!("{}={} ({})", c.key, c.replayed, c.logged))
                    .collect(),
                identical: r.identical,
                passed: r.passed,
                stopped: r.stopped,
                error: None,
            }
        }
        Err(e) => BatchRow {
            log: name.to_string(),
            shard,
            steps: 0,
            steps_differing: 0,
            max: 0.0,
            rms: 0.0,
            worst_joint: String::new(),
            changes: Vec::new(),
            identical: false,
            passed: false,
            stopped: None,
            error: Some(e),
        },
    }
}

/// Replays the logs of `set` (those of `opts.shard` only, when given) with the logged
/// options changed by `config_file` and `set_options` (`key=value`).
pub fn replay_batch(
    set: &[BatchLog],
    config_file: Option<&Path>,
    set_options: &[String],
    opts: &BatchOptions,
) -> BatchReport {
    let shards = opts.shard.map_or(1, |s| s.count);
    let selected: Vec<&BatchLog> = set
        .iter()
        .filter(|l| opts.shard.is_none_or(|s| s.contains(&l.name)))
        .collect();
    let rows = crate::par::map_ordered(&selected, opts.jobs.max(1), |l| {
        let out = opts.out_dir.as_ref().map(|d| d.join(&l.name));
        if let Some(parent) = out.as_ref().and_then(|o| o.parent()) {
            if let Err(e) = std::fs::create_dir_all(parent) {
                let e = format!("cannot create {}: {e}", parent.display());
                return row(&l.name, crate::shard::shard_of(&l.name, shards), Err(e));
            }
        }
        let ropts = ReplayOptions {
            tolerance: opts.tolerance,
            out,
            progress: false,
            restart_after_gap: opts.restart_after_gap,
            ..ReplayOptions::default()
        };
        let report = replay_file(&l.path, config_file, set_options, &ropts)
            .map_err(|e| crate::error_chain::error_chain(&e));
        row(&l.name, crate::shard::shard_of(&l.name, shards), report)
    });
    BatchReport {
        shards,
        shard: opts.shard.map(|s| s.to_string()),
        logs_in_set: set.len(),
        logs: rows,
    }
}
