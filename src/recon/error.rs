//! [`ReconError`]: everything that can go wrong in reconstruction, metrics and mesh/cloud
//! file I/O, each variant naming the problem.
use std::path::PathBuf;

/// Errors of the `recon` module.
#[derive(Debug, thiserror::Error)]
pub enum ReconError {
    /// The input has no points at all.
    #[error("the point cloud is empty")]
    NoPoints,
    /// Too few points are left for the requested operation.
    #[error("too few points {stage}: {got}, at least {needed} are needed")]
    TooFewPoints {
        /// Where the shortage was found (e.g. "after outlier removal").
        stage: &'static str,
        /// How many points there are.
        got: usize,
        /// How many are needed.
        needed: usize,
    },
    /// An option is out of range.
    #[error("invalid option `{name}`: {reason}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The input data is inconsistent (mismatched lengths, non-finite values, bad indices).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The data does not define a surface (e.g. all points coincide).
    #[error("degenerate reconstruction: {0}")]
    Degenerate(String),
    /// A mesh without faces (or without area) where a surface is needed.
    #[error("empty mesh: {0}")]
    EmptyMesh(String),
    /// A file could not be parsed: truncated, corrupt or not of the expected format.
    #[error("malformed {format} data: {reason}")]
    Parse {
        /// The format being read ("PLY", "OBJ", "STL").
        format: &'static str,
        /// What is wrong, as precisely as known.
        reason: String,
    },
    /// The format (or file extension) is not one this module reads or writes.
    #[error("unsupported format: {0}")]
    UnsupportedFormat(String),
    /// An I/O error, with the file it concerns when known.
    #[error("I/O error{}: {source}", path_suffix(.path))]
    Io {
        /// The file, if the error concerns one.
        path: Option<PathBuf>,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

fn path_suffix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!(" on {}", p.display()),
        None => String::new(),
    }
}

impl From<std::io::Error> for ReconError {
    fn from(source: std::io::Error) -> Self {
        ReconError::Io { path: None, source }
    }
}

impl ReconError {
    /// Shorthand for an [`ReconError::InvalidOption`].
    pub(crate) fn option(name: &'static str, reason: impl Into<String>) -> Self {
        ReconError::InvalidOption {
            name,
            reason: reason.into(),
        }
    }

    /// Shorthand for a [`ReconError::Parse`].
    pub(crate) fn parse(format: &'static str, reason: impl Into<String>) -> Self {
        ReconError::Parse {
            format,
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), ReconError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ReconError::option(
            name,
            format!("must be finite and > 0, got {value}"),
        ))
    }
}
