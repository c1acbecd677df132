//! `palpate experiment`: the whole grid of an experiment in parallel, resumable, with a
//! results table in the paper's Table 3 layout (Exp 1–3) or Table 4 layout (Exp 4).
mod grasp_table;
mod grid;
mod runner;
mod table;

pub use grasp_table::{grasp_markdown, grasp_table, measurements_csv, GraspRow, MeanStd};
pub use grid::{default_duration, default_seeds, grid, GridRun};
pub use runner::{
    run_experiment, ExperimentError, ExperimentOptions, ExperimentReport, RunOutcome,
};
pub use table::{results_table, to_csv, to_markdown, GroupRow, PooledStats};
