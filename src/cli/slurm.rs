//! `palpate slurm experiment E …`: the batch scripts of a sharded experiment (a job array
//! and a collect job, see [`palpate::slurm`]), submitted with `--submit`.
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use palpate::slurm::{submit, BatchJob, SlurmOptions};

use super::experiment::{options, GridArgs};
use super::{print_line, CliError};

/// `palpate slurm …`.
#[derive(Debug, Subcommand)]
pub enum SlurmCommand {
    /// An experiment grid as a job array (one shard per task) and a collect job that
    /// depends on it (afterok); scripts in OUT_DIR/slurm, submitted with --submit.
    Experiment(SlurmExperimentArgs),
}

/// `palpate slurm experiment`.
#[derive(Debug, Args)]
pub struct SlurmExperimentArgs {
    #[command(flatten)]
    pub grid: GridArgs,
    /// Array tasks, one shard each (default: one per run of the grid).
    #[arg(long, value_name = "N")]
    pub tasks: Option<usize>,
    /// SLURM partition (default: the cluster's default).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit per task and for the collect job, in SLURM's format (default: the
    /// partition's).
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// CPUs per task; also each task's parallel runs.
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub cpus_per_task: usize,
    /// At most L tasks of the array at once (`--array=0-(N-1)%L`; default: no limit).
    #[arg(long, value_name = "L")]
    pub array_limit: Option<usize>,
    /// Job name (default: palpate-<experiment>).
    #[arg(long)]
    pub job_name: Option<String>,
    /// Submit both jobs with sbatch and print their ids (default: only write the scripts).
    #[arg(long)]
    pub submit: bool,
}

fn absolute(p: &Path) -> Result<PathBuf, CliError> {
    std::path::absolute(p).map_err(|e| CliError(format!("{}: {e}", p.display())))
}

/// Runs a `palpate slurm` command.
pub fn slurm(cmd: SlurmCommand) -> Result<(), CliError> {
    match cmd {
        SlurmCommand::Experiment(a) => experiment(a),
    }
}

fn experiment(a: SlurmExperimentArgs) -> Result<(), CliError> {
    let Some(out_dir) = &a.grid.out_dir else {
        return Err(CliError("--out-dir DIR is required".into()));
    };
    // The same checks as the tasks' own, before anything is submitted.
    let opts = options(&a.grid, Some(a.cpus_per_task.max(1)), None, true)?;
    let runs = opts.grid().len();
    let shards = a.tasks.unwrap_or(runs);
    if shards == 0 {
        return Err(CliError("--tasks must be at least 1".into()));
    }
    std::fs::create_dir_all(out_dir)
        .map_err(|e| CliError(format!("cannot create {}: {e}", out_dir.display())))?;
    let out_dir = absolute(out_dir)?;
    // The tasks run on other machines, from another folder: absolute paths only.
    let mut args = vec![
        "experiment".to_string(),
        opts.scenario.name().to_string(),
        "--out-dir".to_string(),
        out_dir.display().to_string(),
        "--seeds".to_string(),
        opts.seeds.to_string(),
        "--duration".to_string(),
        opts.duration.to_string(),
    ];
    if let Some(c) = &a.grid.config {
        args.extend(["--config".to_string(), absolute(c)?.display().to_string()]);
    }
    for s in &a.grid.set {
        args.extend(["--set".to_string(), s.clone()]);
    }
    for s in &a.grid.sweep {
        args.extend(["--sweep".to_string(), s.clone()]);
    }
    let m = &a.grid.object_mesh;
    if let Some(f) = &m.object_mesh {
        args.extend([
            "--object-mesh".to_string(),
            absolute(f)?.display().to_string(),
        ]);
    }
    if let Some(s) = m.object_scale {
        args.extend(["--object-scale".to_string(), s.to_string()]);
    }
    if let Some(p) = &m.object_pose {
        args.extend(["--object-pose".to_string(), p.clone()]);
    }
    let program = std::env::current_exe()
        .map_err(|e| CliError(format!("cannot find the palpate executable: {e}")))?;
    let job = BatchJob {
        name: a
            .job_name
            .clone()
            .unwrap_or_else(|| format!("palpate-{}", opts.scenario.name())),
        program,
        args,
        out_dir: out_dir.clone(),
        shards,
        runs,
        slurm: SlurmOptions {
            partition: a.partition.clone(),
            time: a.time.clone(),
            cpus_per_task: a.cpus_per_task,
            array_limit: a.array_limit,
        },
    };
    let err = |e: palpate::slurm::SlurmError| CliError::from_err(&e);
    let paths = job.write().map_err(err)?;
    print_line(&format!(
        "{runs} runs of {} in {shards} array tasks: {}, {}",
        opts.scenario.name(),
        paths.array.display(),
        paths.collect.display()
    ))?;
    if !a.submit {
        return print_line(&format!("submit with: sh {}", paths.submit.display()));
    }
    let ids = submit(&paths).map_err(err)?;
    print_line(&format!("array job {}", ids.array))?;
    print_line(&format!(
        "collect job {} (afterok:{}): results in {}",
        ids.collect,
        ids.array,
        out_dir.join("results.json").display()
    ))
}
