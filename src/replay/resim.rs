//! Closed-loop re-simulation of a logged run (`palpate resim`).
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::Serialize;

use super::{diff_logs, DiffReport, ReplayError};
use crate::log::LogReader;
use crate::metrics::Summary;
use crate::model::HandKind;
use crate::scenario::{run, Method, RunConfig, RunRequest, Scenario};

/// What a re-simulation produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResimReport {
    /// The original log.
    pub log: String,
    /// The new log.
    pub out: String,
    /// Whether the new run's steps equal the original's bit for bit.
    pub identical_steps: bool,
    /// The comparison of the original and the new log.
    pub diff: DiffReport,
    /// The new run's summary.
    pub summary: Summary,
}

/// The run request that reproduces the log with this header, with `config` (the logged
/// options when `None`).
pub fn request_of(
    header: &crate::log::RunHeader,
    config: Option<RunConfig>,
    out: PathBuf,
    progress: bool,
) -> Result<RunRequest, ReplayError> {
    let scenario = Scenario::from_str(&header.scenario).map_err(|_| {
        ReplayError::Header(format!(
            "scenario '{}' is not one palpate can simulate (exp1, exp2, exp3, exp4a, exp4b); \
             `palpate replay` replays any log open-loop",
            header.scenario
        ))
    })?;
    let hand =
        HandKind::from_str(&header.hand).map_err(|e| ReplayError::Header(format!("hand: {e}")))?;
    let method = Method::from_str(&header.controller)
        .map_err(|e| ReplayError::Header(format!("controller: {e}")))?;
    let config = match config {
        Some(c) => c,
        None => RunConfig::from_log_toml(&header.options_toml)?,
    };
    Ok(RunRequest {
        scenario,
        seed: header.seed,
        duration: header.duration,
        hand,
        object: Some(header.object.clone()),
        method,
        config,
        out,
        progress,
    })
}

/// Re-simulates the run logged at `log` from its scenario, seed and options (changed by a
/// TOML file and `key=value` settings, both optional), writes the new log to `out` and
/// compares both.
pub fn resim(
    log: &Path,
    config_file: Option<&Path>,
    set: &[String],
    out: &Path,
    progress: bool,
) -> Result<ResimReport, ReplayError> {
    if log == out {
        return Err(ReplayError::Header(
            "the re-simulation would overwrite the log it reads; choose another --out".into(),
        ));
    }
    let header = LogReader::open(log)?.header().clone();
    let config = if config_file.is_some() || !set.is_empty() {
        Some(RunConfig::from_log_toml(&header.options_toml)?.with_overrides(config_file, set)?)
    } else {
        None
    };
    let req = request_of(&header, config, out.to_path_buf(), progress)?;
    let result = run(&req)?;
    let diff = diff_logs(log, out)?;
    Ok(ResimReport {
        log: log.display().to_string(),
        out: out.display().to_string(),
        identical_steps: diff.identical_steps,
        diff,
        summary: result.summary,
    })
}
