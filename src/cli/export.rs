//! `palpate export`: a log's per-step table as CSV or Parquet.
use std::path::Path;

use palpate::metrics::{export_log, ExportError, ExportFormat};

use super::CliError;

pub fn export(file: &Path, format: &str, out: Option<&Path>) -> Result<(), CliError> {
    let format: ExportFormat = format.parse().map_err(|e| CliError::from_err(&e))?;
    let mut stdout = std::io::stdout().lock();
    match export_log(file, format, out, &mut stdout) {
        Ok(damage) => {
            if let Some(d) = damage {
                eprintln!("warning: {d} (every intact step was exported)");
            }
            Ok(())
        }
        // `palpate export F | head` ends quietly, as `print_line` does.
        Err(ExportError::Write { source, .. })
            if out.is_none() && source.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            Ok(())
        }
        Err(e) => Err(CliError::from_err(&e)),
    }
}
