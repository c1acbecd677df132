//! Figures computed from logs alone.
//!
//! - [`steps`]: the per-step statistics of a run, one row per step ([`StepTable`]; a row
//!   is the log's [`StepRow`], the message of its stats channel);
//! - [`aggregate`]: statistics over steps, per run and per group of runs (mean, std,
//!   quantiles, histograms, box plots);
//! - [`dataframe`]: the step table as a polars DataFrame, and Parquet files;
//! - [`gws`]: Grasp Wrench Space volume and epsilon of a set of contacts;
//! - [`grasp`]: the GWS of a logged step's contacts about the object's centre of mass
//!   (the measurements of the Exp 4 grid, which need the scenario, are
//!   [`crate::experiment::grasp`]);
//! - [`export`]: the step table as CSV or Parquet (`palpate export`);
//! - `summary`: the per-run [`Summary`] of `palpate summary`;
//! - `stats`: streaming moments ([`Running`]).
pub mod aggregate;
pub mod dataframe;
pub mod export;
pub mod grasp;
pub mod gws;
mod stats;
pub mod steps;
mod summary;

pub use aggregate::{
    group_by, pooled_values, quantile, quantile_sorted, BoxStats, Describe, Histogram,
    HistogramError, RunAggregate,
};
pub use export::{export_log, write_csv, ExportError, ExportFormat};
pub use stats::{Running, Stats};
pub use steps::{RunSteps, StepColumn, StepRow, StepTable};
pub use summary::{
    summarize_log, AvgForceStats, ContactStats, ContactWindow, GuardStats, LinkContact,
    MaxForceStats, Summary, SummaryBuilder,
};
