//! Golden logs: a few short runs committed under `data/golden/`, regenerated on purpose with
//! `palpate golden update`, and checked by the test suite (`palpate golden check`): each is
//! replayed open-loop with a zero tolerance and re-simulated, and both must reproduce it bit
//! for bit. Any change of controller or simulation behaviour fails until the goldens are
//! regenerated, with the difference report in the commit.
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{replay_file, DiffReport, ReplayError, ReplayOptions, ReplayReport};
use crate::metrics::Summary;
use crate::model::HandKind;
use crate::scenario::{run, Method, RunConfig, RunRequest, Scenario};

/// One golden run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoldenSpec {
    /// File stem in the golden directory.
    pub name: &'static str,
    /// Scenario.
    pub scenario: Scenario,
    /// Hand controller.
    pub method: Method,
    /// Object.
    pub object: &'static str,
    /// Seed.
    pub seed: u64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Options set over the scenario's preset (`key=value`).
    pub set: &'static [&'static str],
}

/// Fewer pose messages and stronger compression than a normal run: the goldens are
/// committed.
const SMALL_LOG: &[&str] = &["log.viz_rate_hz=5.0", "log.compression_level=19"];

/// The golden runs: the start of Exp 1 (approach and first contacts), Exp 2 lowering the
/// hand into a cup with the active hand and with a compliance baseline, and the closing of
/// Exp 4a's active grasp on the composite object held by its spring.
pub const GOLDENS: [GoldenSpec; 4] = [
    GoldenSpec {
        name: "exp1",
        scenario: Scenario::Exp1,
        method: Method::Active,
        object: "spheres",
        seed: 1,
        duration: 2.0,
        set: SMALL_LOG,
    },
    GoldenSpec {
        name: "exp2-active",
        scenario: Scenario::Exp2,
        method: Method::Active,
        object: "cup1",
        seed: 1,
        duration: 8.0,
        set: SMALL_LOG,
    },
    GoldenSpec {
        name: "exp2-low-compliance",
        scenario: Scenario::Exp2,
        method: Method::LowCompliance,
        object: "cup3",
        seed: 2,
        duration: 8.0,
        set: SMALL_LOG,
    },
    GoldenSpec {
        name: "exp4a-active",
        scenario: Scenario::Exp4a,
        method: Method::Active,
        object: "composite",
        seed: 1,
        duration: 2.5,
        set: SMALL_LOG,
    },
];

/// The golden directory of the source tree.
pub fn default_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/golden")
}

/// The golden with this name.
pub fn spec(name: &str) -> Result<GoldenSpec, ReplayError> {
    GOLDENS
        .iter()
        .copied()
        .find(|g| g.name == name)
        .ok_or_else(|| {
            ReplayError::UnknownGolden(
                name.to_string(),
                GOLDENS
                    .iter()
                    .map(|g| g.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        })
}

impl GoldenSpec {
    /// Its file in `dir`.
    pub fn path(&self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.mcap", self.name))
    }

    /// The run request that (re)generates it into `out`.
    pub fn request(&self, out: PathBuf) -> Result<RunRequest, ReplayError> {
        let set: Vec<String> = self.set.iter().map(|s| s.to_string()).collect();
        let config = RunConfig::preset(self.scenario.name()).with_overrides(None, &set)?;
        Ok(RunRequest {
            scenario: self.scenario,
            seed: self.seed,
            duration: self.duration,
            hand: HandKind::Allegro,
            object: Some(self.object.to_string()),
            method: self.method,
            config,
            out,
            progress: false,
        })
    }
}

/// Regenerates the goldens named (all when empty) into `dir`; returns their summaries.
pub fn update(dir: &Path, names: &[String]) -> Result<Vec<(String, Summary)>, ReplayError> {
    std::fs::create_dir_all(dir).map_err(|source| ReplayError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let specs: Vec<GoldenSpec> = if names.is_empty() {
        GOLDENS.to_vec()
    } else {
        names.iter().map(|n| spec(n)).collect::<Result<_, _>>()?
    };
    let mut out = Vec::new();
    for g in specs {
        let result = run(&g.request(g.path(dir))?)?;
        out.push((g.name.to_string(), result.summary));
    }
    Ok(out)
}

/// The check of one golden.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoldenCheck {
    /// Golden name.
    pub name: String,
    /// The open-loop replay with zero tolerance.
    pub replay: ReplayReport,
    /// The re-simulation compared with the golden.
    pub resim: DiffReport,
    /// Whether the golden's own request still describes it (seed, duration, options).
    pub request_matches: bool,
}

impl GoldenCheck {
    /// Whether both the replay and the re-simulation reproduce the golden bit for bit.
    pub fn passed(&self) -> bool {
        self.replay.identical
            && self.replay.stopped.is_none()
            && self.resim.identical_steps
            && self.resim.damage.is_empty()
    }
}

/// Checks the golden `name` of `dir`: replay with zero tolerance, and re-simulation into
/// `scratch` (a directory for the new log) compared step by step.
pub fn check(dir: &Path, name: &str, scratch: &Path) -> Result<GoldenCheck, ReplayError> {
    let g = spec(name)?;
    let path = g.path(dir);
    let replay = replay_file(&path, None, &[], &ReplayOptions::default())?;
    let resim_out = scratch.join(format!("{}.resim.mcap", g.name));
    let report = super::resim(&path, None, &[], &resim_out, false)?;
    let header = crate::log::LogReader::open(&path)?.header().clone();
    let req = g.request(PathBuf::new())?;
    let request_matches = header.seed == req.seed
        && header.duration == req.duration
        && header.options_toml == req.config.to_toml()
        && header.scenario == req.scenario.name()
        && header.controller == req.method.name()
        && header.object == req.object.clone().unwrap_or_default();
    Ok(GoldenCheck {
        name: g.name.to_string(),
        replay,
        resim: report.diff,
        request_matches,
    })
}
