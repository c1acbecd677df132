//! The experiments and the run loop that drives the simulation, the controller and the log.
pub mod clearance;
mod config;
pub mod cycle;
pub mod exp1;
pub mod exp2;
pub mod exp3;
pub mod exp4;
mod method;
mod policy;
mod record;
mod run;
pub mod verdict;

/// [`crate::error_chain::error_chain`], re-exported where it was first defined.
pub use crate::error_chain::error_chain;
pub use config::{
    ConfigError, CupPlacement, Exp1Options, Exp2Options, Exp3Options, LogOptions, RunConfig,
    AUTHORS_REST_FLEXION,
};
pub use cycle::{guarded_cycle, Cycle, CycleError, Measured};
pub use exp4::Exp4Options;
pub use method::{Method, UnknownMethod};
pub use policy::{CupPolicy, GraspHand, GraspPolicy, HandPolicy, Policy};
pub use record::{dynamics_frame, guard_record, step_frame, step_frame_into};
pub(crate) use run::RunEvents;
pub use run::{
    build_policy, run, run_watched, setup, start_sim, Plan, RunError, RunProfile, RunRequest,
    RunResult, Scenario, Setup, TaskRecord, Watch,
};
