//! `palpate experiment`: the whole grid of an experiment in parallel, resumable, with a
//! results table in the paper's Table 3 layout.
mod grid;
mod runner;
mod table;

pub use grid::{default_duration, default_seeds, grid, GridRun};
pub use runner::{
    run_experiment, ExperimentError, ExperimentOptions, ExperimentReport, RunOutcome,
};
pub use table::{results_table, to_csv, to_markdown, GroupRow, PooledStats};
