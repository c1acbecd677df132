//! `palpate summary`: per-run figures from a log alone.
use std::path::Path;

use palpate::metrics::summarize_log;

use super::CliError;

pub fn summary(file: &Path, json: bool) -> Result<(), CliError> {
    let (summary, truncation) = summarize_log(file).map_err(|e| CliError::from_err(&e))?;
    if let Some(t) = truncation {
        eprintln!("warning: {t}");
    }
    if json {
        super::print_line(&serde_json::to_string_pretty(&summary).expect("summary serialises"))?;
    } else {
        super::print_line(&summary.to_text())?;
    }
    Ok(())
}
