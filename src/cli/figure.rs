//! `palpate figure`: the paper's figures (fig5, fig9, fig13, fig18, fig4, fig11), a run's
//! timeline or its coverage over time, from logs.
use std::path::{Path, PathBuf};

use palpate::plot::{make_figure, FigureKind};

use super::CliError;

pub fn figure(name: &str, runs: &[PathBuf], out: &Path) -> Result<(), CliError> {
    let kind: FigureKind = name.parse().map_err(|e| CliError::from_err(&e))?;
    let damage = make_figure(kind, runs, out).map_err(|e| CliError::from_err(&e))?;
    for d in damage {
        eprintln!("warning: {d} (every intact step was used)");
    }
    super::print_line(&format!("figure written to {}", out.display()))
}
