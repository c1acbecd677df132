//! `palpate dataset`: catalog a folder of run logs (`index`), select runs with SQL
//! (`query`) and export their per-step tables as a hive-partitioned Parquet folder
//! (`export`); see [`palpate::dataset`].
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use palpate::dataset;

use super::{print_line, CliError};

/// `palpate dataset …`.
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Catalog every run log (*.mcap) under a folder, recursively, into a Parquet file;
    /// re-reads only new or changed files when the catalog exists.
    Index(IndexArgs),
    /// Print (or write) the catalog rows selected by an SQL expression, and duplicates.
    Query(QueryArgs),
    /// Write the selected runs' per-step tables under scenario=/controller=/object=.
    Export(ExportArgs),
}

/// `palpate dataset index`.
#[derive(Debug, Args)]
pub struct IndexArgs {
    /// Folder holding the run logs.
    pub dir: PathBuf,
    /// Catalog file (Parquet).
    #[arg(long)]
    pub out: PathBuf,
}

/// `palpate dataset query`.
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// Catalog file written by `dataset index`.
    pub catalog: PathBuf,
    /// SQL expression over the catalog's columns, e.g. `scenario = 'exp1' AND valid`.
    #[arg(long = "where", value_name = "EXPR")]
    pub where_: Option<String>,
    /// Write the selected rows to this Parquet file instead of printing them.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `palpate dataset export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Catalog file written by `dataset index`.
    pub catalog: PathBuf,
    /// SQL expression selecting the runs (default: all).
    #[arg(long = "where", value_name = "EXPR")]
    pub where_: Option<String>,
    /// Folder the catalog's paths are relative to (default: the catalog's folder).
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
}

fn err(e: dataset::DatasetError) -> CliError {
    CliError::from_err(&e)
}

fn catalog_dir(catalog: &Path) -> PathBuf {
    catalog
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Runs a `palpate dataset` command.
pub fn dataset(cmd: DatasetCommand) -> Result<(), CliError> {
    match cmd {
        DatasetCommand::Index(a) => {
            let start = std::time::Instant::now();
            let r = dataset::index(&a.dir, &a.out).map_err(err)?;
            print_line(&format!(
                "{}: {} runs ({} read, {} unchanged, {} removed, {} invalid) in {:.3} s",
                a.out.display(),
                r.runs,
                r.read.len(),
                r.reused,
                r.removed,
                r.invalid,
                start.elapsed().as_secs_f64()
            ))?;
            for p in &r.read {
                print_line(&format!("read {p}"))?;
            }
            let rows = dataset::read_catalog(&a.out).map_err(err)?;
            for row in rows.iter().filter(|r| !r.valid) {
                print_line(&format!("invalid {}: {}", row.path, row.reason))?;
            }
            Ok(())
        }
        DatasetCommand::Query(a) => {
            let mut df = dataset::query(&a.catalog, a.where_.as_deref()).map_err(err)?;
            let rows = dataset::from_dataframe(&df, &a.catalog).map_err(err)?;
            match &a.out {
                Some(out) => {
                    dataset::write_parquet_file(&mut df, out).map_err(err)?;
                    print_line(&format!("{}: {} rows", out.display(), rows.len()))?;
                }
                None => {
                    print_line(&format!(
                        "{:<40} {:<9} {:<18} {:<9} {:>5} {:>8} {:>7} {:>8} {:<5} reason",
                        "path",
                        "scenario",
                        "controller",
                        "object",
                        "seed",
                        "steps",
                        "contacts",
                        "max_f",
                        "valid"
                    ))?;
                    for r in &rows {
                        print_line(&format!(
                            "{:<40} {:<9} {:<18} {:<9} {:>5} {:>8} {:>7.3} {:>8.3} {:<5} {}",
                            r.path,
                            r.scenario,
                            r.controller,
                            r.object,
                            r.seed,
                            r.steps,
                            r.contacts_mean,
                            r.max_force_mean,
                            r.valid,
                            r.reason
                        ))?;
                    }
                    print_line(&format!("{} rows", rows.len()))?;
                }
            }
            for (hash, paths) in dataset::duplicates(&rows) {
                print_line(&format!(
                    "duplicate content {}: {}",
                    &hash[..hash.len().min(16)],
                    paths.join(", ")
                ))?;
            }
            Ok(())
        }
        DatasetCommand::Export(a) => {
            let root = a.root.clone().unwrap_or_else(|| catalog_dir(&a.catalog));
            let r = dataset::export(&a.catalog, a.where_.as_deref(), &root, &a.out).map_err(err)?;
            for f in &r.files {
                print_line(&format!("wrote {}", a.out.join(f).display()))?;
            }
            for (p, why) in &r.skipped {
                eprintln!("skipped {p}: {why}");
            }
            print_line(&format!(
                "{}: {} runs exported, metadata in catalog.parquet and catalog.json",
                a.out.display(),
                r.files.len()
            ))
        }
    }
}
