//! Runs a grid over the machine's cores with one progress bar, skipping runs whose log
//! already exists for the same configuration and isolating failures.
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};

use super::{grid, results_table, GridRun, GroupRow};
use crate::log::LogReader;
use crate::metrics::{summarize_log, Summary};
use crate::scenario::{run, RunConfig, RunRequest, Scenario};

/// What to run.
#[derive(Debug, Clone)]
pub struct ExperimentOptions {
    /// The experiment.
    pub scenario: Scenario,
    /// Output folder (created).
    pub out_dir: PathBuf,
    /// Seeds per cell.
    pub seeds: u64,
    /// Parallel runs.
    pub jobs: usize,
    /// Simulated duration of each run (s).
    pub duration: f64,
    /// Configuration of every run.
    pub config: RunConfig,
    /// Show a progress bar.
    pub progress: bool,
}

/// How one run of the grid ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    /// Simulated now.
    Ran(Summary),
    /// Its log already existed for the same configuration.
    Skipped(Summary),
    /// It failed; the message says why.
    Failed(String),
}

/// The result of an experiment.
#[derive(Debug, Clone)]
pub struct ExperimentReport {
    /// Every run with its outcome, in grid order.
    pub runs: Vec<(GridRun, RunOutcome)>,
    /// The results table (one row per group).
    pub table: Vec<GroupRow>,
}

/// Why the experiment as a whole could not run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The output folder could not be created.
    #[error("cannot create output folder {path}: {source}")]
    OutDir {
        /// The folder.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    /// Invalid options.
    #[error("invalid experiment options: {0}")]
    Invalid(String),
    /// Writing the results failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
}

/// Whether `path` holds a complete log of exactly this run and configuration.
fn up_to_date(path: &Path, req: &RunRequest) -> Option<Summary> {
    let reader = LogReader::open(path).ok()?;
    let h = reader.header();
    let same = h.scenario == req.scenario.name()
        && h.controller == req.method.name()
        && h.hand == req.hand.name()
        && Some(h.object.as_str()) == req.object.as_deref()
        && h.seed == req.seed
        && h.duration == req.duration
        && h.version == crate::VERSION
        && h.options_toml == req.config.to_toml();
    if !same {
        return None;
    }
    let (summary, damage) = summarize_log(path).ok()?;
    (damage.is_none() && summary.wall_time_s.is_some()).then_some(summary)
}

/// Runs the experiment's grid.
pub fn run_experiment(opts: &ExperimentOptions) -> Result<ExperimentReport, ExperimentError> {
    if opts.seeds == 0 {
        return Err(ExperimentError::Invalid(
            "--seeds must be at least 1".into(),
        ));
    }
    if !(opts.duration > 0.0) || !opts.duration.is_finite() {
        return Err(ExperimentError::Invalid(
            "--duration must be positive".into(),
        ));
    }
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| ExperimentError::OutDir {
        path: opts.out_dir.display().to_string(),
        source,
    })?;
    let runs = grid(opts.scenario, opts.seeds);
    let bar = if opts.progress {
        let b = ProgressBar::new(runs.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{bar:40}] {pos}/{len} runs ({eta})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_message(opts.scenario.name().to_string());
        b
    } else {
        ProgressBar::hidden()
    };
    let outcomes = crate::par::map_ordered(&runs, opts.jobs, |r| {
        let out = r.log_path(&opts.out_dir);
        let mut config = opts.config.clone();
        if let Some(k) = r.configuration {
            config.exp4.configuration = k;
        }
        let req = RunRequest {
            scenario: r.scenario,
            seed: r.seed,
            duration: opts.duration,
            hand: r.hand,
            object: Some(r.object.clone()),
            method: r.method,
            config,
            out: out.clone(),
            progress: false,
        };
        let outcome = match up_to_date(&out, &req) {
            Some(s) => RunOutcome::Skipped(s),
            None => match run(&req) {
                Ok(res) => RunOutcome::Ran(res.summary),
                Err(e) => {
                    let msg = crate::scenario::error_chain(&e);
                    bar.println(format!("run failed: {} ({msg})", r.label()));
                    RunOutcome::Failed(msg)
                }
            },
        };
        bar.inc(1);
        outcome
    });
    bar.finish_and_clear();
    let runs: Vec<(GridRun, RunOutcome)> = runs.into_iter().zip(outcomes).collect();
    let table = results_table(&runs);
    Ok(ExperimentReport { runs, table })
}
