//! Replay, re-simulation and regression: what a modified controller would have commanded
//! on a logged run, what the run would have become, and whether a change of program altered
//! any behaviour.
//!
//! - [`replay`] (open loop): every logged step's controller input is rebuilt from the log
//!   alone — joint positions and velocities, tactile contacts and time, with kinematics and
//!   dynamics from the robot model stored in the log ([`ReplayContext`]) — and fed, in
//!   order from the first step, to a controller built from the log's options (or changed
//!   ones). The commanded torques are compared with the logged ones ([`TorqueDiff`]).
//!   Unchanged options reproduce the logged torques bit for bit.
//! - [`resim`] (closed loop): the scenario is rebuilt from the seed and options in the log
//!   and simulated again, with changed options if asked.
//! - [`diff_logs`]: two runs compared channel by channel and by their summary figures.
//! - [`golden`]: the committed short logs of `data/golden/` and their checks.
//! - [`replay_batch`]: the open-loop replay of a set of logs (a folder, a catalog query),
//!   sharded like an experiment grid, one row of torque differences per log.
//!
//! The replay is a thin driver around the pure controller: MuJoCo is only used as a
//! kinematics and dynamics model ([`crate::sim::Sim::set_state`]), never stepped.
mod batch;
mod context;
mod diff;
mod error;
pub mod golden;
mod open_loop;
mod resim;
mod torque_diff;

pub use batch::{
    logs_in_catalog, logs_in_folder, replay_batch, BatchLog, BatchOptions, BatchReport, BatchRow,
};
pub use context::{ReplayContext, LOG_VERSION_NOTE};
pub use diff::{diff_logs, ChannelCount, DiffReport, FieldDiff, SummaryDelta};
pub use error::ReplayError;
pub use open_loop::{replay, replay_file, ReplayOptions, ReplayReport};
pub use resim::{resim, ResimReport};
pub use torque_diff::{JointDiff, PhaseDiff, TorqueDiff};
