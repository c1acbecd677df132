//! `palpate experiment`: the whole grid of an experiment, its results table and figures.
use std::io::IsTerminal;
use std::path::PathBuf;

use palpate::experiment::{
    default_duration, default_seeds, grasp_markdown, grasp_table, measurements_csv, run_experiment,
    to_csv, to_markdown, ExperimentOptions, RunOutcome,
};
use palpate::metrics::grasp::grasp_measurements;
use palpate::metrics::gws::GwsOptions;
use palpate::plot::{build, load_runs, FigureKind};
use palpate::scenario::Scenario;

use super::CliError;

/// Arguments of `palpate experiment`.
pub struct ExperimentArgs {
    pub experiment: String,
    pub out_dir: PathBuf,
    pub seeds: Option<u64>,
    pub jobs: Option<usize>,
    pub duration: Option<f64>,
    pub config: Option<PathBuf>,
    pub set: Vec<String>,
    pub quiet: bool,
}

fn write(path: &std::path::Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text)
        .map_err(|e| CliError(format!("cannot write {}: {e}", path.display())))
}

pub fn experiment(a: ExperimentArgs) -> Result<(), CliError> {
    let scenario: Scenario = a.experiment.parse().map_err(|e| CliError::from_err(&e))?;
    let config = super::load_config(scenario, a.config.as_deref(), &a.set)?;
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let opts = ExperimentOptions {
        scenario,
        out_dir: a.out_dir.clone(),
        seeds: a.seeds.unwrap_or_else(|| default_seeds(scenario)),
        jobs,
        duration: a.duration.unwrap_or_else(|| default_duration(scenario)),
        config,
        progress: !a.quiet && std::io::stderr().is_terminal(),
    };
    let started = std::time::Instant::now();
    let report = run_experiment(&opts).map_err(|e| CliError::from_err(&e))?;
    let wall = started.elapsed().as_secs_f64();
    let (mut ran, mut skipped, mut failed) = (0, 0, Vec::new());
    for (r, o) in &report.runs {
        match o {
            RunOutcome::Ran(_) => ran += 1,
            RunOutcome::Skipped(_) => skipped += 1,
            RunOutcome::Failed(msg) => failed.push(format!("{}: {msg}", r.label())),
        }
    }
    let dir = &a.out_dir;
    let grasping = matches!(scenario, Scenario::Exp4a | Scenario::Exp4b);
    let (csv, md, groups) = if grasping {
        // Exp 4: the grasps at the end of every measured phase (Table 4).
        let ok: Vec<_> = report
            .runs
            .iter()
            .filter(|(_, o)| !matches!(o, RunOutcome::Failed(_)))
            .map(|(r, _)| r)
            .collect();
        let measured = palpate::par::map_ordered(&ok, opts.jobs, |r| {
            grasp_measurements(&r.log_path(dir), &GwsOptions::default())
        });
        let mut measurements = Vec::new();
        for (r, m) in ok.iter().zip(measured) {
            match m {
                Ok((ms, damage)) => {
                    if let Some(d) = damage {
                        eprintln!("warning: {}: {d}", r.log_path(dir).display());
                    }
                    measurements.extend(ms);
                }
                Err(e) => failed.push(format!("{}: {}", r.label(), CliError::from_err(&e).0)),
            }
        }
        let rows = grasp_table(&measurements);
        (
            measurements_csv(&measurements),
            grasp_markdown(scenario.name(), &rows),
            serde_json::to_value(&rows).expect("rows serialise"),
        )
    } else {
        (
            to_csv(&report.table),
            to_markdown(&report.table),
            serde_json::to_value(&report.table).expect("rows serialise"),
        )
    };
    write(&dir.join("results.csv"), &csv)?;
    write(&dir.join("results.md"), &md)?;
    let json = serde_json::json!({
        "experiment": scenario.name(),
        "seeds": opts.seeds,
        "duration_s": opts.duration,
        "jobs": opts.jobs,
        "wall_time_s": wall,
        "ran": ran,
        "skipped": skipped,
        "failed": failed,
        "groups": groups,
    });
    write(
        &dir.join("results.json"),
        &serde_json::to_string_pretty(&json).expect("results serialise"),
    )?;
    // The experiment's figure, from the logs of the runs that succeeded.
    let logs: Vec<PathBuf> = report
        .runs
        .iter()
        .filter(|(_, o)| !matches!(o, RunOutcome::Failed(_)))
        .map(|(r, _)| r.log_path(dir))
        .collect();
    let kind = match scenario {
        Scenario::Exp1 => FigureKind::Fig5,
        Scenario::Exp2 => FigureKind::Fig9,
        Scenario::Exp3 => FigureKind::Fig13,
        Scenario::Exp4a | Scenario::Exp4b => FigureKind::Fig18,
    };
    let mut figures = Vec::new();
    if !logs.is_empty() {
        // Read the logs once, draw both formats.
        let drawn = load_runs(&logs).and_then(|runs| build(kind, &runs));
        match drawn {
            Ok(figure) => {
                for ext in ["svg", "png"] {
                    let out = dir.join(format!("{}.{ext}", kind.name()));
                    match figure.save(&out) {
                        Ok(()) => figures.push(out.display().to_string()),
                        Err(e) => eprintln!("warning: cannot write {}: {e}", out.display()),
                    }
                }
            }
            Err(e) => eprintln!("warning: no {} figure: {e}", kind.name()),
        }
    }
    super::print_line(&md)?;
    if !figures.is_empty() {
        super::print_line(&format!("figures: {}", figures.join(", ")))?;
    }
    super::print_line(&format!(
        "{} runs: {ran} ran, {skipped} up to date, {} failed; {wall:.1} s wall with {} jobs; results in {}",
        report.runs.len(),
        failed.len(),
        opts.jobs,
        dir.display()
    ))?;
    for f in &failed {
        eprintln!("failed: {f}");
    }
    if !failed.is_empty() && failed.len() >= report.runs.len() {
        return Err(CliError(format!("every run of {} failed", scenario.name())));
    }
    Ok(())
}
