//! `palpate stress`: Exp 1 on a seeded family of generated meshes with both exploration
//! strategies and several seeds; prints the table of the largest forces, latches,
//! blow-ups, other failures and panics per mesh and strategy
//! ([`palpate::experiment::stress`]), and exits non-zero when a run did not complete.
use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;
use palpate::experiment::stress::{run_stress, StressOptions};
use palpate::scenario::Scenario;

use super::CliError;

/// Arguments of `palpate stress`.
#[derive(Debug, Args)]
pub struct StressArgs {
    /// Folder for the meshes, their cached hulls, the logs and stress.md / stress.json
    /// (created; a second sweep in it reuses the hulls).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Seeds per mesh and strategy (default 3; 1 with --quick).
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Simulated seconds per run (default 20; 2 with --quick).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Seed of the generated meshes' lumps and dents.
    #[arg(long, default_value_t = 0)]
    pub mesh_seed: u64,
    /// The short subset: four small meshes, one seed, 2 s runs.
    #[arg(long)]
    pub quick: bool,
    /// Parallel runs (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// TOML file with options for every run (Exp 1's preset underneath).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one option of every run, e.g. `--set safety.max_contact_force=50`
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Hide the progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `palpate stress`.
pub fn stress(a: StressArgs) -> Result<(), CliError> {
    let config = super::load_config(Scenario::Exp1, a.config.as_deref(), &a.set)?;
    if config.object_mesh.is_some() {
        return Err(CliError(
            "palpate stress makes its own meshes: drop the object_mesh table".into(),
        ));
    }
    let opts = StressOptions {
        out_dir: a.out_dir,
        seeds: a.seeds.unwrap_or(if a.quick { 1 } else { 3 }),
        duration: a.duration.unwrap_or(if a.quick { 2.0 } else { 20.0 }),
        jobs: a.jobs.unwrap_or_else(palpate::par::default_jobs),
        mesh_seed: a.mesh_seed,
        quick: a.quick,
        config,
        progress: !a.quiet && std::io::stderr().is_terminal(),
    };
    let report = run_stress(&opts).map_err(|e| CliError::from_err(&e))?;
    if a.json {
        super::print_line(&serde_json::to_string_pretty(&report).expect("report serialises"))?;
    } else {
        super::print_line(&report.markdown())?;
        super::print_line(&report.totals())?;
    }
    for (mesh, why) in &report.unloadable {
        eprintln!("not loaded: {mesh}: {why}");
    }
    let bad: Vec<String> = report
        .bad_runs()
        .map(|r| format!("{} {} seed {}: {:?}", r.mesh, r.strategy, r.seed, r.outcome))
        .collect();
    for b in &bad {
        eprintln!("did not complete: {b}");
    }
    if bad.is_empty() && report.unloadable.is_empty() {
        Ok(())
    } else {
        Err(CliError(format!(
            "{} of {} runs did not complete, {} meshes not loaded (results in {})",
            bad.len(),
            report.runs.len(),
            report.unloadable.len(),
            opts.out_dir.display()
        )))
    }
}
