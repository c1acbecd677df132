//! The run configuration: controller options plus skin, logging and scenario options, read
//! from TOML (`--config FILE`) and stored in every log.
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::control::{ContactOptions, ControllerOptions, ExplorationOptions};
use crate::sim::SkinOptions;

/// Options of the logging driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogOptions {
    /// Rate of the visualisation channels (`/tf`), Hz. The step channel is always 1 kHz.
    pub viz_rate_hz: f64,
    /// Also log M, the contact Jacobians, τ_0 and N_τ0 τ_0 at every step.
    pub log_dynamics: bool,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            viz_rate_hz: 50.0,
            log_dynamics: false,
        }
    }
}

/// Options of Exp 1 (exploration of the `spheres` shape).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exp1Options {
    /// Object position in the world (m).
    pub object_pos: [f64; 3],
    /// Height of the palm above the object's top at the start (m).
    pub start_height: f64,
    /// Number of waypoints around the shape.
    pub waypoints: usize,
    /// Distance of the waypoints from the object's centre (m).
    pub waypoint_radius: f64,
    /// Seeded perturbation of the waypoints and the start position (m, uniform ±).
    pub jitter: f64,
}

impl Default for Exp1Options {
    fn default() -> Self {
        Self {
            object_pos: [0.70, 0.0, 0.25],
            start_height: 0.05,
            waypoints: 6,
            waypoint_radius: 0.16,
            jitter: 0.02,
        }
    }
}

/// Everything a run can be configured with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The multi-contact controller (`[control]`).
    pub control: ContactOptions,
    /// The exploration task (`[exploration]`).
    pub exploration: ExplorationOptions,
    /// The simulated skin (`[skin]`).
    pub skin: SkinOptions,
    /// Logging (`[log]`).
    pub log: LogOptions,
    /// Exp 1 (`[exp1]`).
    pub exp1: Exp1Options,
}

/// Why a configuration could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or has unknown keys or wrong types.
    #[error("malformed config file {path}: {message}")]
    Parse {
        /// The path.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A value is out of range.
    #[error("invalid config: {0}")]
    Invalid(String),
}

impl RunConfig {
    /// Reads a TOML file; missing keys keep their defaults, unknown keys are errors.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Parses TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let cfg: RunConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: "<text>".into(),
            message: e.message().to_string(),
        })?;
        cfg.controller()
            .validate()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        if !(cfg.log.viz_rate_hz > 0.0) {
            return Err(ConfigError::Invalid("log.viz_rate_hz must be > 0".into()));
        }
        Ok(cfg)
    }

    /// The TOML text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serialises to TOML")
    }

    /// The controller's part.
    pub fn controller(&self) -> ControllerOptions {
        ControllerOptions {
            control: self.control.clone(),
            exploration: self.exploration.clone(),
        }
    }
}
