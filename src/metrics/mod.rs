//! Figures computed from logs alone.
mod stats;
mod summary;

pub use stats::{Running, Stats};
pub use summary::{
    summarize_log, AvgForceStats, ContactStats, MaxForceStats, Summary, SummaryBuilder,
};
