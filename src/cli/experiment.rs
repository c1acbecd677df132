//! `palpate experiment`: the whole grid of an experiment, one shard of it (`--shard`), its
//! plan (`--plan`), or the tables and figures of a grid run elsewhere (`--collect`).
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use palpate::experiment::grasp::grasp_measurements;
use palpate::experiment::{
    collect_experiment, default_duration, default_seeds, grasp_markdown, grasp_table_swept,
    measurements_csv_swept, point_map, run_experiment, to_csv, to_markdown, ExperimentOptions,
    ExperimentReport, GridRun, GroupRow, RunOutcome, SweepAxis,
};
use palpate::metrics::gws::{GwsConvention, GwsOptions};
use palpate::plot::{
    build, link_contact_figure, load_runs, method_name, FigureKind, LinkContactGroup,
};
use palpate::scenario::Scenario;
use palpate::shard::Shard;

use super::CliError;

/// What makes an experiment's grid: shared by `palpate experiment` and `palpate slurm
/// experiment`.
#[derive(Debug, Clone, Args)]
pub struct GridArgs {
    /// exp1 (10 seeds), exp2 (4 cups × 3 controllers × seeds), exp3 (2 objects × 2 hands ×
    /// seeds), exp4a (3 objects × 3 controllers × 5 configurations × seeds), exp4b (3
    /// objects × 3 controllers × seeds, four perturbations each).
    pub experiment: String,
    /// Folder for the logs and results (created; not needed by --plan).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Seeds per cell (default: 10 for exp1, 2 for exp4a/exp4b, 3 otherwise).
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Simulated seconds per run, an upper bound for exp2 and exp4 (default: 50 for exp1
    /// and exp3, 40 for exp2, 25 for exp4b, 10 for exp4a).
    #[arg(long)]
    pub duration: Option<f64>,
    /// TOML file with options for every run.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one option, e.g. `--set control.contact_force=0.8` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sweep an option as one more axis of the grid, e.g. `--sweep
    /// control.contact_force=0.4,0.8` (repeatable: the cartesian product; values as for
    /// --set, separated by commas outside brackets and quotes).
    #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
    pub sweep: Vec<String>,
    #[command(flatten)]
    pub object_mesh: super::object::ObjectMeshArgs,
}

/// Arguments of `palpate experiment`.
#[derive(Debug, Clone, Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub grid: GridArgs,
    /// Parallel runs (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard K of N (0 <= K < N): the runs whose log name's FNV-1a hash is K
    /// modulo N. Writes their logs, not the tables (see --collect).
    #[arg(long, value_name = "K/N", conflicts_with = "collect")]
    pub shard: Option<String>,
    /// Only list the grid's runs with their shard (see --shards, --shard), run nothing.
    #[arg(long, conflicts_with = "collect")]
    pub plan: bool,
    /// Number of shards N the plan assigns runs to (default 1; with --shard its N).
    #[arg(long, value_name = "N", requires = "plan", conflicts_with = "shard")]
    pub shards: Option<usize>,
    /// Print the plan as JSON: {"runs": [{"log", "shard", ...}]}.
    #[arg(long, requires = "plan")]
    pub json: bool,
    /// Run nothing: read every run's log from --out-dir and write the tables and figures;
    /// exits non-zero, naming them, when any run's log is missing or unusable.
    #[arg(long)]
    pub collect: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub gws: GwsTableArgs,
}

/// How Exp 4's tables measure the grasps (Table 4's GWS volume and ε). The runs do not
/// depend on them: `--collect` with other values re-measures the logged grasps.
#[derive(Debug, Clone, Args)]
pub struct GwsTableArgs {
    /// Where ε is measured from: `ferrari-canny` (the origin) or `simox` (the centroid of
    /// the hull's vertices; with `--gws-mu 1.4` it brings the volumes and ε to the paper's
    /// magnitudes, a calibration described in the book's grasp-metrics chapter).
    #[arg(long, value_enum, default_value_t = super::metrics::ConventionArg::FerrariCanny)]
    pub gws_convention: super::metrics::ConventionArg,
    /// Friction coefficient μ of the GWS.
    #[arg(long, default_value_t = palpate::metrics::gws::DEFAULT_MU)]
    pub gws_mu: f64,
    /// Edges of the GWS's linearised friction cones.
    #[arg(long, default_value_t = palpate::metrics::gws::DEFAULT_EDGES)]
    pub gws_edges: usize,
}

impl GwsTableArgs {
    /// The GWS options (validated).
    pub fn options(&self) -> Result<GwsOptions, CliError> {
        let opts = GwsOptions {
            mu: self.gws_mu,
            edges: self.gws_edges,
            torque_scale: None,
            convention: self.gws_convention.into(),
        };
        opts.validate()
            .map_err(|e| CliError(format!("--gws-*: {e}")))?;
        Ok(opts)
    }
}

fn write(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text)
        .map_err(|e| CliError(format!("cannot write {}: {e}", path.display())))
}

/// The experiment's options from the command line (`jobs`: parallel runs, `None` for the
/// number of cores).
pub fn options(
    g: &GridArgs,
    jobs: Option<usize>,
    shard: Option<Shard>,
    quiet: bool,
) -> Result<ExperimentOptions, CliError> {
    let scenario: Scenario = g.experiment.parse().map_err(|e| CliError::from_err(&e))?;
    let mut config = super::load_config(scenario, g.config.as_deref(), &g.set)?;
    super::object::resolve_object_mesh(scenario, &mut config, &g.object_mesh)?;
    let sweep = g
        .sweep
        .iter()
        .map(|s| s.parse::<SweepAxis>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| CliError::from_err(&e))?;
    let set_keys: Vec<String> = g
        .set
        .iter()
        .filter_map(|kv| kv.split_once('=').map(|(k, _)| k.trim().to_string()))
        .collect();
    palpate::experiment::check_sweep(scenario, &config, &sweep, &set_keys)
        .map_err(|e| CliError::from_err(&e))?;
    if jobs == Some(0) {
        return Err(CliError("--jobs must be at least 1".into()));
    }
    let opts = ExperimentOptions {
        scenario,
        out_dir: g.out_dir.clone().unwrap_or_default(),
        seeds: g.seeds.unwrap_or_else(|| default_seeds(scenario)),
        jobs: jobs.unwrap_or_else(palpate::par::default_jobs),
        duration: g.duration.unwrap_or_else(|| default_duration(scenario)),
        config,
        sweep,
        shard,
        progress: !quiet && std::io::stderr().is_terminal(),
    };
    opts.validate().map_err(|e| CliError::from_err(&e))?;
    Ok(opts)
}

/// Parses `--shard K/N`.
pub fn parse_shard(s: Option<&str>) -> Result<Option<Shard>, CliError> {
    s.map(|s| {
        s.parse::<Shard>()
            .map_err(|e| CliError(format!("--shard: {e}")))
    })
    .transpose()
}

/// The plan as JSON: every run (of `shard` only, when given) with its shard of `count`.
pub fn plan_json(opts: &ExperimentOptions, count: usize) -> serde_json::Value {
    let runs: Vec<serde_json::Value> = opts
        .runs()
        .iter()
        .map(|r| {
            serde_json::json!({
                "log": r.log_name(),
                "shard": r.shard(count),
                "experiment": r.scenario.name(),
                "object": r.object,
                "controller": r.method.name(),
                "hand": r.hand.name(),
                "configuration": r.configuration,
                "sweep": point_map(&r.sweep),
                "seed": r.seed,
            })
        })
        .collect();
    serde_json::json!({
        "experiment": opts.scenario.name(),
        "shards": count,
        "runs": runs,
    })
}

fn plan(opts: &ExperimentOptions, count: usize, json: bool) -> Result<(), CliError> {
    if json {
        let v = plan_json(opts, count);
        return super::print_line(&serde_json::to_string_pretty(&v).expect("plan serialises"));
    }
    let runs = opts.runs();
    let mut sizes = vec![0usize; count];
    super::print_line(&format!("{:>5}  log", "shard"))?;
    for r in &runs {
        let k = r.shard(count);
        sizes[k] += 1;
        super::print_line(&format!("{k:>5}  {}", r.log_name()))?;
    }
    let sizes: Vec<String> = match &opts.shard {
        Some(s) => vec![sizes[s.index].to_string()],
        None => sizes.iter().map(usize::to_string).collect(),
    };
    super::print_line(&format!(
        "{} runs of {} in {count} shards ({} runs per shard{})",
        runs.len(),
        opts.scenario.name(),
        sizes.join(", "),
        opts.shard
            .map_or(String::new(), |s| format!(", shard {s} only"))
    ))
}

pub fn experiment(a: ExperimentArgs) -> Result<(), CliError> {
    let shard = parse_shard(a.shard.as_deref())?;
    if a.shards == Some(0) {
        return Err(CliError("--shards must be at least 1".into()));
    }
    let opts = options(&a.grid, a.jobs, shard, a.quiet)?;
    let gws = a.gws.options()?;
    if !a.plan && a.grid.out_dir.is_none() {
        return Err(CliError("--out-dir DIR is required".into()));
    }
    if a.plan {
        let count = shard.map_or(a.shards.unwrap_or(1), |s| s.count);
        return plan(&opts, count, a.json);
    }
    let started = std::time::Instant::now();
    let report = if a.collect {
        collect_experiment(&opts)
    } else {
        run_experiment(&opts)
    }
    .map_err(|e| CliError::from_err(&e))?;
    let wall = started.elapsed().as_secs_f64();
    if a.collect {
        let unusable: Vec<String> = report
            .runs
            .iter()
            .filter_map(|(r, o)| match o {
                RunOutcome::Failed(why) if !palpate::experiment::is_failed_run(why) => {
                    Some(format!("{} ({why})", r.log_name()))
                }
                _ => None,
            })
            .collect();
        if !unusable.is_empty() {
            return Err(CliError(format!(
                "cannot collect {}: {} of {} runs have no usable log in {}, no tables written: {}",
                opts.scenario.name(),
                unusable.len(),
                report.runs.len(),
                opts.out_dir.display(),
                unusable.join(", ")
            )));
        }
    }
    if let Some(s) = &opts.shard {
        return shard_summary(&opts, s, &report, wall);
    }
    results(&opts, &gws, &report, wall)
}

/// Runs that ran, runs whose log was up to date, and the failed ones (`label: reason`).
fn tally(report: &ExperimentReport) -> (usize, usize, Vec<String>) {
    let (mut ran, mut skipped, mut failed) = (0, 0, Vec::new());
    for (r, o) in &report.runs {
        match o {
            RunOutcome::Ran(_) => ran += 1,
            RunOutcome::Skipped(_) => skipped += 1,
            RunOutcome::Failed(msg) => failed.push(format!("{}: {msg}", r.label())),
        }
    }
    (ran, skipped, failed)
}

/// A shard writes its logs only: the tables are the collect step's, over every shard.
fn shard_summary(
    opts: &ExperimentOptions,
    shard: &Shard,
    report: &ExperimentReport,
    wall: f64,
) -> Result<(), CliError> {
    let (ran, skipped, failed) = tally(report);
    super::print_line(&format!(
        "{} shard {shard}: {} runs: {ran} ran, {skipped} up to date, {} failed; {wall:.1} s wall with {} jobs; logs in {}",
        opts.scenario.name(),
        report.runs.len(),
        failed.len(),
        opts.jobs,
        opts.out_dir.display()
    ))?;
    for f in &failed {
        eprintln!("failed: {f}");
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError(format!(
            "{} of {} runs of {} shard {shard} failed",
            failed.len(),
            report.runs.len(),
            opts.scenario.name()
        )))
    }
}

/// The per-link figure's groups: a panel per object, a series per controller (with the
/// hand and the sweep point when they vary), one colour per controller.
fn link_groups(rows: &[GroupRow]) -> Vec<LinkContactGroup> {
    let hands: std::collections::BTreeSet<&str> = rows.iter().map(|r| r.hand.as_str()).collect();
    let controllers = [
        "active",
        "low-compliance",
        "high-compliance",
        "enclose1",
        "enclose2",
    ];
    rows.iter()
        .filter(|r| !r.link_contact.is_empty())
        .map(|r| {
            let mut series = method_name(&r.controller)
                .unwrap_or(&r.controller)
                .to_string();
            if hands.len() > 1 {
                series = format!("{series}, {}", r.hand);
            }
            for (k, v) in &r.sweep {
                series = format!("{series}, {k}={v}");
            }
            let method = controllers
                .iter()
                .position(|c| *c == r.controller)
                .unwrap_or(controllers.len());
            let hand = hands.iter().position(|h| *h == r.hand).unwrap_or(0);
            LinkContactGroup {
                panel: r.object.clone(),
                series,
                colour: method + hand,
                links: r.link_contact.clone(),
            }
        })
        .collect()
}

/// The tables, results files and figure of a whole grid.
fn results(
    opts: &ExperimentOptions,
    gws: &GwsOptions,
    report: &ExperimentReport,
    wall: f64,
) -> Result<(), CliError> {
    let scenario = opts.scenario;
    let (ran, skipped, mut failed) = tally(report);
    let dir = &opts.out_dir;
    let grasping = matches!(scenario, Scenario::Exp4a | Scenario::Exp4b);
    let (csv, md, groups) = if grasping {
        // Exp 4: the grasps at the end of every measured phase (Table 4).
        let ok: Vec<&GridRun> = report
            .runs
            .iter()
            .filter(|(_, o)| !matches!(o, RunOutcome::Failed(_)))
            .map(|(r, _)| r)
            .collect();
        let measured = palpate::par::map_ordered(&ok, opts.jobs, |r| {
            grasp_measurements(&r.log_path(dir), gws)
        });
        let mut measurements = Vec::new();
        let mut points = Vec::new();
        for (r, m) in ok.iter().zip(measured) {
            match m {
                Ok((ms, damage)) => {
                    if let Some(d) = damage {
                        eprintln!("warning: {}: {d}", r.log_path(dir).display());
                    }
                    points.extend(std::iter::repeat_n(point_map(&r.sweep), ms.len()));
                    measurements.extend(ms);
                }
                Err(e) => failed.push(format!("{}: {}", r.label(), CliError::from_err(&e).0)),
            }
        }
        let rows = grasp_table_swept(&measurements, &points);
        (
            measurements_csv_swept(&measurements, &points),
            format!(
                "{}GWS: L1, μ {}, {} cone edges, ε {}.\n",
                grasp_markdown(scenario.name(), &rows),
                gws.mu,
                gws.edges,
                match gws.convention {
                    GwsConvention::FerrariCanny => "from the origin (ferrari-canny)",
                    GwsConvention::Simox => "from the centroid of the hull's vertices (simox)",
                }
            ),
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
    let mut json = serde_json::json!({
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
    if grasping {
        json["gws"] = serde_json::json!({
            "convention": gws.convention.name(),
            "mu": gws.mu,
            "edges": gws.edges,
        });
    }
    // Which links touch, per group (every experiment: Exp 4's groups are per object,
    // controller and hand over all its grasps' steps).
    json["link_contact"] = serde_json::Value::Array(
        report
            .table
            .iter()
            .map(|r| {
                let mut v = serde_json::json!({
                    "object": r.object,
                    "controller": r.controller,
                    "hand": r.hand,
                    "links": r.link_contact,
                });
                if !r.sweep.is_empty() {
                    v["sweep"] = serde_json::json!(r.sweep);
                }
                v
            })
            .collect(),
    );
    if !opts.sweep.is_empty() {
        let axes: serde_json::Map<String, serde_json::Value> = opts
            .sweep
            .iter()
            .map(|a| (a.key.clone(), serde_json::json!(a.values)))
            .collect();
        json["sweep"] = serde_json::Value::Object(axes);
    }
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
    if let Some(figure) = link_contact_figure(&link_groups(&report.table)) {
        for ext in ["svg", "png"] {
            let out = dir.join(format!("link-contact.{ext}"));
            match figure.save(&out) {
                Ok(()) => figures.push(out.display().to_string()),
                Err(e) => eprintln!("warning: cannot write {}: {e}", out.display()),
            }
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
