//! `palpate experiment`: the whole grid of an experiment in parallel, resumable, with a
//! results table in the paper's Table 3 layout (Exp 1–3) or Table 4 layout (Exp 4).
pub mod grasp;
mod grasp_table;
mod grid;
mod runner;
pub mod stress;
mod sweep;
mod table;

pub use grasp_table::{
    grasp_markdown, grasp_table, grasp_table_swept, measurements_csv, measurements_csv_swept,
    GraspRow, MeanStd,
};
pub use grid::{default_duration, default_seeds, grid, grid_with_sweep, GridRun, RunOutcome};
pub use runner::{
    collect_experiment, is_failed_run, log_status, run_experiment, ExperimentError,
    ExperimentOptions, ExperimentReport,
};
pub use sweep::{
    apply_point, check_sweep, name_safe, point_map, point_tag, points, SweepAxis, SweepError,
    SweepPoint,
};
pub use table::{csv_field, results_table, sweep_keys, to_csv, to_markdown, GroupRow, PooledStats};
