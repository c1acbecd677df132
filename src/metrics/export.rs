//! Writing a [`StepTable`] out for other tools (`palpate export`).
//!
//! CSV (RFC 4180): a header row with [`StepTable::COLUMNS`], then one row per step. Numbers
//! are written in Rust's shortest round-trip form (parsing a cell gives back the same
//! `f64`), undefined forces (steps without contact) are empty cells, and a phase name is
//! quoted when it holds a comma, a quote or a line break. Lines end with `\n`.
//!
//! Parquet: the table's polars DataFrame ([`StepTable::to_dataframe`]) with the same
//! columns, zstd-compressed, undefined forces as nulls. Parquet needs a file (`--out`).
//!
//! This module writes what it is given; reading logs is [`StepTable::from_log`]'s job.
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use thiserror::Error;

use super::steps::StepTable;
use crate::log::LogError;

/// Output format of [`export_log`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// Comma-separated values with a header row.
    Csv,
    /// Apache Parquet, written by polars.
    Parquet,
}

impl ExportFormat {
    /// The usual file extension.
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Csv => "csv",
            ExportFormat::Parquet => "parquet",
        }
    }
}

impl FromStr for ExportFormat {
    type Err = ExportError;
    fn from_str(s: &str) -> Result<Self, ExportError> {
        match s.to_ascii_lowercase().as_str() {
            "csv" => Ok(ExportFormat::Csv),
            "parquet" => Ok(ExportFormat::Parquet),
            _ => Err(ExportError::UnknownFormat(s.to_string())),
        }
    }
}

/// Why an export failed.
#[derive(Debug, Error)]
pub enum ExportError {
    /// A format name that is neither `csv` nor `parquet`.
    #[error("unknown export format '{0}' (expected csv or parquet)")]
    UnknownFormat(String),
    /// Parquet was asked for without an output file.
    #[error("parquet is binary: give an output file with --out")]
    ParquetNeedsFile,
    /// polars could not build or write the table.
    #[error("cannot write {}: {message}", path.display())]
    Parquet {
        /// The output file.
        path: PathBuf,
        /// polars' reason.
        message: String,
    },
    /// The log could not be read.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The output could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The output file (`-` for standard output).
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
}

/// Writes `table` as CSV into `w` (see the [module documentation](self)).
pub fn write_csv<W: Write + ?Sized>(table: &StepTable, w: &mut W) -> io::Result<()> {
    let mut line = StepTable::COLUMNS.join(",");
    line.push('\n');
    w.write_all(line.as_bytes())?;
    for i in 0..table.len() {
        line.clear();
        // Writing into a String cannot fail.
        let _ = write!(line, "{},{},", table.step[i], table.t[i]);
        push_field(&mut line, &table.phase[i]);
        let _ = write!(
            line,
            ",{},{},{},",
            table.contacts[i], table.desired_contacts[i], table.undesired_contacts[i]
        );
        push_opt(&mut line, table.max_force[i]);
        line.push(',');
        push_opt(&mut line, table.avg_force[i]);
        line.push(',');
        push_opt(&mut line, table.undesired_force_max[i]);
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    w.flush()
}

/// `table` as a CSV string.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: writing to a Vec cannot fail; the CSV is built from UTF-8 strings"
)]
pub fn csv_string(table: &StepTable) -> String {
    let mut buf = Vec::new();
    write_csv(table, &mut buf).expect("writing to a Vec cannot fail");
    String::from_utf8(buf).expect("the CSV is built from UTF-8 strings")
}

fn push_opt(line: &mut String, x: Option<f64>) {
    if let Some(x) = x {
        let _ = write!(line, "{x}");
    }
}

fn push_field(line: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        line.push('"');
        line.push_str(&s.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(s);
    }
}

/// Reads the log at `log` and writes its step table in `format` to `out` (a file), or to
/// `stdout` when `out` is `None`. Returns the damage of a damaged log, whose steps up to
/// the damage were exported. Parquet to standard output fails before the log is read.
pub fn export_log(
    log: &Path,
    format: ExportFormat,
    out: Option<&Path>,
    stdout: &mut dyn Write,
) -> Result<Option<LogError>, ExportError> {
    if format == ExportFormat::Parquet && out.is_none() {
        return Err(ExportError::ParquetNeedsFile);
    }
    let (table, _header, damage) = StepTable::from_log(log)?;
    if let (ExportFormat::Parquet, Some(path)) = (format, out) {
        let failed = |message: String| ExportError::Parquet {
            path: path.to_path_buf(),
            message,
        };
        let mut df = table.to_dataframe().map_err(|e| failed(e.to_string()))?;
        let file = std::fs::File::create(path).map_err(|source| ExportError::Write {
            path: path.to_path_buf(),
            source,
        })?;
        super::dataframe::write_parquet(&mut df, io::BufWriter::new(file))
            .map_err(|e| failed(e.to_string()))?;
        return Ok(damage);
    }
    let result = match out {
        Some(path) => std::fs::File::create(path).and_then(|f| {
            let mut w = io::BufWriter::new(f);
            write_csv(&table, &mut w)
        }),
        None => write_csv(&table, stdout),
    };
    result.map_err(|source| ExportError::Write {
        path: out.map_or_else(|| PathBuf::from("-"), Path::to_path_buf),
        source,
    })?;
    Ok(damage)
}
