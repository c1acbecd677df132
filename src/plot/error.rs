//! [`PlotError`]: why a figure could not be made, naming the run, the figure or the file.
use std::io;
use std::path::PathBuf;

use thiserror::Error;

use crate::log::LogError;

/// An error of the plotting module.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The figure was asked for without any run.
    #[error("figure {figure} needs at least one run log")]
    NoRuns {
        /// Figure name.
        figure: &'static str,
    },
    /// The figure takes a fixed number of runs and got another.
    #[error("figure {figure} takes exactly {expected} run log(s), got {got}")]
    RunCount {
        /// Figure name.
        figure: &'static str,
        /// Runs it takes.
        expected: usize,
        /// Runs given.
        got: usize,
    },
    /// A run log could not be read.
    #[error("cannot read run {}: {source}", path.display())]
    Read {
        /// The log.
        path: PathBuf,
        /// Why.
        source: LogError,
    },
    /// A run's scenario is not the figure's.
    #[error(
        "figure {figure} is made from {expected} runs, but {} is a {found} run",
        path.display()
    )]
    WrongScenario {
        /// Figure name.
        figure: &'static str,
        /// The log.
        path: PathBuf,
        /// Scenario the figure needs.
        expected: &'static str,
        /// Scenario of the run.
        found: String,
    },
    /// A run's controller is not one the figure compares.
    #[error(
        "figure {figure} compares the controllers {expected}, but {} ran '{found}'",
        path.display()
    )]
    UnknownController {
        /// Figure name.
        figure: &'static str,
        /// The log.
        path: PathBuf,
        /// Accepted controller names.
        expected: String,
        /// Controller of the run.
        found: String,
    },
    /// The runs do not have enough distinct values of a header field for the comparison
    /// the figure makes.
    #[error("figure {figure} compares {what}, but the runs have only {found}")]
    TooFewGroups {
        /// Figure name.
        figure: &'static str,
        /// What is compared (`several controllers`).
        what: &'static str,
        /// What the runs have.
        found: String,
    },
    /// A run has no step, or no step with a contact.
    #[error("run {} has {detail}: nothing to plot", path.display())]
    NoContacts {
        /// The log.
        path: PathBuf,
        /// `no step` or `no contact in its N steps`.
        detail: String,
    },
    /// The output file's extension is not a format we write.
    #[error("cannot tell the figure format of {}: use a .svg or .png file", path.display())]
    UnknownFormat {
        /// The output file.
        path: PathBuf,
    },
    /// An unknown figure name.
    #[error(
        "unknown figure '{0}' (expected fig5, fig9, fig13, fig18, timeline, coverage, fig11 or fig4)"
    )]
    UnknownFigure(String),
    /// A run's tactile cloud could not be had (unreadable log, no contact, ...).
    #[error("{source}")]
    Cloud {
        /// Why.
        #[source]
        source: crate::recon::LogCloudError,
    },
    /// A run's cloud could not be compared with its ground truth.
    #[error("run {}: {detail}", path.display())]
    Recon {
        /// The log.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// The output file could not be written.
    #[error("cannot write figure {}: {source}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The drawing library failed.
    #[error("cannot draw figure {}: {detail}", path.display())]
    Draw {
        /// The output file.
        path: PathBuf,
        /// The library's message.
        detail: String,
    },
}

/// `Result` with a [`PlotError`].
pub type PlotResult<T> = Result<T, PlotError>;

/// A drawing failure, before the output file is known; [`PlotError::Draw`] once it is.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct DrawError(pub String);

impl DrawError {
    /// From any error of the drawing library.
    pub fn from_err(e: impl std::fmt::Display) -> Self {
        DrawError(e.to_string())
    }
}
