//! Runs a grid (or one shard of it) over the machine's cores with one progress bar,
//! skipping runs whose log already exists for the same configuration and isolating
//! failures; and collects a grid whose runs were made elsewhere (the shards of a cluster
//! job) from the logs in its folder.
use std::path::{Path, PathBuf};

use indicatif::ProgressBar;

use super::{apply_point, check_sweep, grid_with_sweep, results_table, GridRun, GroupRow};
use super::{RunOutcome, SweepAxis, SweepError};
use crate::log::LogReader;
use crate::metrics::Summary;
use crate::scenario::{run, RunConfig, RunRequest, Scenario};
use crate::shard::Shard;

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
    /// Configuration of every run (before the sweep's settings).
    pub config: RunConfig,
    /// Sweep axes (`--sweep`); empty: none.
    pub sweep: Vec<SweepAxis>,
    /// Only the runs of this shard (`--shard K/N`); `None`: every run.
    pub shard: Option<Shard>,
    /// Show a progress bar.
    pub progress: bool,
}

impl ExperimentOptions {
    /// Every run of the experiment's grid with its sweep (all shards), in grid order.
    /// With a mesh object (`config.object_mesh`) the grid's objects are that mesh
    /// (`mesh:<stem>`, `mesh-<stem>` in the log names), each run once.
    pub fn grid(&self) -> Vec<GridRun> {
        let mut runs = grid_with_sweep(self.scenario, self.seeds, &self.sweep);
        if let Some(m) = &self.config.object_mesh {
            let name = m.name();
            let mut seen = std::collections::HashSet::new();
            runs.retain_mut(|r| {
                r.object = name.clone();
                seen.insert(r.log_name())
            });
        }
        runs
    }

    /// The runs of [`Self::shard`] (all without one), in grid order.
    pub fn runs(&self) -> Vec<GridRun> {
        let mut runs = self.grid();
        if let Some(shard) = &self.shard {
            runs.retain(|r| r.in_shard(shard));
        }
        runs
    }

    /// The request that makes `run`'s log in [`Self::out_dir`].
    pub fn request(&self, run: &GridRun) -> Result<RunRequest, SweepError> {
        let mut config = apply_point(&self.config, &run.sweep)?;
        if let Some(k) = run.configuration {
            config.exp4.configuration = k;
        }
        Ok(RunRequest {
            scenario: run.scenario,
            seed: run.seed,
            duration: self.duration,
            hand: run.hand,
            object: Some(run.object.clone()),
            method: run.method,
            config,
            out: run.log_path(&self.out_dir),
            progress: false,
        })
    }

    /// Checks the seeds, the duration and the sweep.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.seeds == 0 {
            return Err(ExperimentError::Invalid(
                "--seeds must be at least 1".into(),
            ));
        }
        if !(self.duration > 0.0) || !self.duration.is_finite() {
            return Err(ExperimentError::Invalid(
                "--duration must be positive".into(),
            ));
        }
        check_sweep(self.scenario, &self.config, &self.sweep, &[])?;
        Ok(())
    }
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
    /// A sweep axis that cannot be run.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Writing the results failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
}

/// How [`log_status`] begins its reason for the complete log of a run that failed (its
/// footer says it stopped before its end: an error, or a
/// [`RunFailure`](crate::scenario::verdict::RunFailure)). The log is this run's and final:
/// running it again would fail again, so an experiment lists it as failed without rerunning
/// it, and `--collect` lists it as failed rather than as a missing log.
pub const FAILED_RUN: &str = "failed: ";

/// Whether a reason of [`log_status`] is that of a failed run's log ([`FAILED_RUN`]).
pub fn is_failed_run(reason: &str) -> bool {
    reason.starts_with(FAILED_RUN)
}

/// `Ok` with the log's summary when `path` holds a complete, undamaged log of exactly this
/// run and configuration written by this program version; else why not (`missing`, …).
pub fn log_status(path: &Path, req: &RunRequest) -> Result<Summary, String> {
    if !path.exists() {
        return Err("missing".into());
    }
    let reader = LogReader::open(path)
        .map_err(|e| format!("unreadable: {}", crate::error_chain::error_chain(&e)))?;
    let h = reader.header();
    let differing: Vec<&str> = [
        ("scenario", h.scenario == req.scenario.name()),
        ("controller", h.controller == req.method.name()),
        ("hand", h.hand == req.hand.name()),
        ("object", Some(h.object.as_str()) == req.object.as_deref()),
        ("seed", h.seed == req.seed),
        ("duration", h.duration == req.duration),
        ("program version", h.version == crate::VERSION),
        ("options", h.options_toml == req.config.to_toml()),
    ]
    .into_iter()
    .filter(|(_, same)| !same)
    .map(|(what, _)| what)
    .collect();
    if !differing.is_empty() {
        return Err(format!(
            "the log is of another run ({} differ)",
            differing.join(", ")
        ));
    }
    drop(reader);
    let (summary, damage, completed) = summarize_and_completed(path)
        .map_err(|e| format!("unreadable: {}", crate::error_chain::error_chain(&e)))?;
    if let Some(d) = damage {
        return Err(format!("damaged: {d}"));
    }
    if summary.wall_time_s.is_none() {
        return Err("incomplete: no footer (the run was killed or is still running)".into());
    }
    if !completed {
        let why = stop_reason(path).unwrap_or_else(|| "no reason logged".into());
        let why = why.strip_prefix("run failed: ").unwrap_or(&why);
        return Err(format!(
            "{FAILED_RUN}{why} (the log stops after {} steps)",
            summary.steps
        ));
    }
    Ok(summary)
}

/// [`crate::metrics::summarize_log`] (the same loop) and whether the footer says the run
/// completed (false without a footer).
fn summarize_and_completed(
    path: &Path,
) -> Result<(Summary, Option<crate::log::LogError>, bool), crate::log::LogError> {
    let mut reader = LogReader::open(path)?;
    let mut builder = crate::metrics::SummaryBuilder::new();
    let mut damage = None;
    while let Some(step) = reader.next_step_as::<crate::log::StepForces>() {
        match step {
            Ok(f) => builder.push_forces(&f),
            Err(e) => {
                damage = Some(e);
                break;
            }
        }
    }
    let footer = reader.footer();
    let wall = footer.map(|f| f.wall_time_s);
    let completed = footer.is_some_and(|f| f.completed);
    let summary = builder.finish(reader.header(), wall, damage.is_some());
    Ok((summary, damage, completed))
}

/// The reason a run that did not complete gives on its log channel (`the run stopped:
/// ...`, the last such message), if its log has one.
fn stop_reason(path: &Path) -> Option<String> {
    const PREFIX: &str = "the run stopped: ";
    let bytes = std::fs::read(path).ok()?;
    let stream = mcap::MessageStream::new(&bytes).ok()?;
    stream
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == crate::log::topic::LOG)
        .filter_map(|m| {
            let log = <crate::log::foxglove::Log as prost::Message>::decode(&m.data[..]).ok()?;
            log.message.strip_prefix(PREFIX).map(str::to_string)
        })
        .last()
}

/// The exploration experiments' outcomes with their coverage milestones, from the log (a
/// log whose coverage cannot be measured keeps its summary without it, and says why).
fn with_coverage(opts: &ExperimentOptions, r: &GridRun, outcome: RunOutcome) -> RunOutcome {
    if !matches!(opts.scenario, Scenario::Exp1 | Scenario::Exp3) {
        return outcome;
    }
    let with = |mut s: Summary| {
        match crate::recon::log_coverage_milestones(&r.log_path(&opts.out_dir)) {
            Ok(m) => s.coverage = m,
            Err(e) => eprintln!("warning: no coverage for {}: {e}", r.label()),
        }
        s
    };
    match outcome {
        RunOutcome::Ran(s) => RunOutcome::Ran(with(s)),
        RunOutcome::Skipped(s) => RunOutcome::Skipped(with(s)),
        failed => failed,
    }
}

fn bar(opts: &ExperimentOptions, len: usize, what: &str) -> ProgressBar {
    crate::progress::bar(opts.progress, len as u64, "runs", what)
}

/// Runs the experiment's grid, or the runs of [`ExperimentOptions::shard`]; the report has
/// the runs done, in grid order.
pub fn run_experiment(opts: &ExperimentOptions) -> Result<ExperimentReport, ExperimentError> {
    opts.validate()?;
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| ExperimentError::OutDir {
        path: opts.out_dir.display().to_string(),
        source,
    })?;
    let runs = opts.runs();
    let label = match &opts.shard {
        Some(s) => format!("{} shard {s}", opts.scenario.name()),
        None => opts.scenario.name().to_string(),
    };
    let bar = bar(opts, runs.len(), &label);
    let outcomes = crate::par::map_ordered(&runs, opts.jobs, |r| {
        let outcome = match opts.request(r) {
            Err(e) => RunOutcome::Failed(e.to_string()),
            Ok(req) => match log_status(&req.out, &req) {
                Ok(s) => RunOutcome::Skipped(s),
                Err(why) if is_failed_run(&why) => RunOutcome::Failed(why),
                Err(_) => match run(&req) {
                    Ok(res) => RunOutcome::Ran(res.summary),
                    Err(e) => {
                        let msg = crate::error_chain::error_chain(&e);
                        bar.println(format!("run failed: {} ({msg})", r.label()));
                        RunOutcome::Failed(msg)
                    }
                },
            },
        };
        bar.inc(1);
        with_coverage(opts, r, outcome)
    });
    bar.finish_and_clear();
    let runs: Vec<(GridRun, RunOutcome)> = runs.into_iter().zip(outcomes).collect();
    let table = results_table(&runs);
    Ok(ExperimentReport { runs, table })
}

/// Reads the logs of every run of the grid (all shards) from [`ExperimentOptions::out_dir`]
/// without running anything: an up-to-date log is [`RunOutcome::Skipped`], any other is
/// [`RunOutcome::Failed`] with the reason ([`log_status`]: `missing`, of another run,
/// damaged, incomplete). The table is over the usable logs.
pub fn collect_experiment(opts: &ExperimentOptions) -> Result<ExperimentReport, ExperimentError> {
    opts.validate()?;
    if !opts.out_dir.is_dir() {
        return Err(ExperimentError::OutDir {
            path: opts.out_dir.display().to_string(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder"),
        });
    }
    let runs = opts.grid();
    let bar = bar(
        opts,
        runs.len(),
        &format!("{} collect", opts.scenario.name()),
    );
    let outcomes = crate::par::map_ordered(&runs, opts.jobs, |r| {
        let outcome = match opts.request(r) {
            Err(e) => RunOutcome::Failed(e.to_string()),
            Ok(req) => match log_status(&req.out, &req) {
                Ok(s) => RunOutcome::Skipped(s),
                Err(why) => RunOutcome::Failed(why),
            },
        };
        bar.inc(1);
        with_coverage(opts, r, outcome)
    });
    bar.finish_and_clear();
    let runs: Vec<(GridRun, RunOutcome)> = runs.into_iter().zip(outcomes).collect();
    let table = results_table(&runs);
    Ok(ExperimentReport { runs, table })
}
