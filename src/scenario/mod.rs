//! The experiments and the run loop that drives the simulation, the controller and the log.
mod config;
pub mod exp1;
mod record;
mod run;

pub use config::{ConfigError, Exp1Options, LogOptions, RunConfig};
pub use record::{dynamics_frame, step_frame};
pub use run::{run, setup, RunError, RunRequest, RunResult, Scenario, Setup, TaskRecord};
