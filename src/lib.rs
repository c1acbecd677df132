//! palpate: multi-contact tactile exploration and compliant grasping.
//!
//! The crate is organised around a pure, sans-io controller ([`control`]) that maps a
//! snapshot of the robot's state and its tactile contacts to joint torques. Everything
//! else is a driver around it:
//!
//! - [`model`] writes the MJCF of the arm, the hand variants and the objects, and keeps
//!   the robot's structure (kinematic chains, limits, desired-contact links) as plain data;
//! - [`sim`] steps MuJoCo, reads the simulated tactile skin and fills the controller's input;
//! - [`safety`] is the guard between the controller and every backend;
//! - [`scenario`] holds the experiments (waypoints, seeds, durations) and the run loop;
//! - [`log`] writes and reads the MCAP logs (our own channels plus Foxglove schemas), with
//!   [`mcap_scan`], the bounded record scanner under its reader;
//! - [`live`] streams a run to Foxglove while it is written (a second sink of the log);
//! - [`metrics`] computes per-run figures from a log alone;
//! - [`plot`] draws the paper's figures from logs (SVG, PNG);
//! - [`dataset`] catalogs folders of run logs, queries them with SQL and exports their
//!   step tables as hive-partitioned Parquet;
//! - [`experiment`] runs whole grids of an experiment and writes their tables;
//! - [`replay`], [`recon`], [`bag`]: replays through the controller, tactile reconstruction,
//!   ROS bags; [`par`] the order-preserving parallel map they share, [`shard`] the stable
//!   split of grids and log sets into the parts of a cluster job;
//! - [`robot`] runs the controller on a robot over ROS 2 (and simulates one on the wire);
//! - [`slurm`] writes (and submits) the SLURM batch scripts of a sharded experiment;
//! - [`object_file`] loads a user's mesh file as an object (the decomposition's cache);
//! - [`bench`](mod@bench) holds the benchmarks of `palpate bench`; [`progress`] the one progress
//!   bar; [`error_chain`] prints an error with its causes on one line.
//!
//! The modules form layers, each importing only lower ones (`scripts/check-layers.py`
//! checks it; the architecture chapter of the book lists the graph):
//!
//! ```text
//!  6  replay  robot
//!  5  bag  bench  dataset  experiment  plot
//!  4  scenario
//!  3  metrics  object_file
//!  2  live  recon  sim
//!  1  control  log  safety
//!  0  error_chain  mcap_scan  model  par  progress  shard  slurm
//! ```
// `!(x > 0.0)` rejects NaN as well as non-positive values; clippy prefers partial_cmp.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// No panic on input-derived data: library code propagates errors instead of unwrapping.
// The few `expect`s left state an invariant of palpate's own making, each behind an
// `#[expect(clippy::expect_used, reason = ...)]` that names it (tests may unwrap:
// clippy.toml). Indexing is not linted (`clippy::indexing_slicing` would flag every
// bounds-checked slice of the numeric code); the fuzz targets replayed by `cargo test`
// cover the readers instead.
#![warn(clippy::unwrap_used, clippy::expect_used)]

pub mod bag;
pub mod bench;
pub mod control;
pub mod dataset;
pub mod error_chain;
pub mod experiment;
pub mod live;
pub mod log;
pub mod mcap_scan;
pub mod metrics;
pub mod model;
pub mod object_file;
pub mod par;
pub mod plot;
pub mod progress;
pub mod recon;
pub mod replay;
pub mod robot;
pub mod safety;
pub mod scenario;
pub mod shard;
pub mod sim;
pub mod slurm;

/// Program version written into every log.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
