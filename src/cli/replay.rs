//! `palpate replay`, `resim`, `diff` and `golden`: replay through a changed controller,
//! re-simulation, comparison of runs and the golden logs.
use std::path::PathBuf;

use clap::{Args, Subcommand};
use palpate::replay::{
    self, golden, BatchOptions, BatchReport, DiffReport, ReplayOptions, ReplayReport,
};

use super::{print_line, CliError};

/// Arguments of `palpate replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP log to replay (a palpate run, a hardware or an imported log), or a folder:
    /// every `*.mcap` under it, one summary row each.
    #[arg(required_unless_present = "catalog")]
    log: Option<PathBuf>,
    /// Replay the logs of a dataset catalog (`palpate dataset index`) instead, those the
    /// --where query selects.
    #[arg(long, conflicts_with = "log")]
    catalog: Option<PathBuf>,
    /// SQL expression over the catalog's columns selecting the logs (default: all).
    #[arg(long = "where", value_name = "EXPR", requires = "catalog")]
    where_: Option<String>,
    /// Folder the catalog's paths are relative to (default: the catalog's folder).
    #[arg(long, requires = "catalog")]
    root: Option<PathBuf>,
    /// Of a set of logs, replay only shard K of N: the logs whose relative path's FNV-1a
    /// hash is K modulo N.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Logs of a set replayed at once (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// TOML file whose options replace the logged ones (same format as `run --config`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Change one option, e.g. `--set control.contact_force=0.8` (repeatable; after --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Write a log with the replayed steps and both torque streams (/palpate/replay); for a
    /// set of logs a folder, one log per replayed log at its relative path.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit non-zero when any torque differs from the logged one by more than --tolerance.
    #[arg(long)]
    check: bool,
    /// Largest torque difference (N·m) --check accepts.
    #[arg(long, default_value_t = 0.0)]
    tolerance: f64,
    /// At a gap in the log (a damaged chunk, or missing steps) start a new controller from
    /// the first logged state after it and go on, instead of stopping at a damaged chunk.
    /// The torques after a restart are compared but need not match the log's.
    #[arg(long)]
    restart_after_gap: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    live: super::live::LiveArgs,
}

/// Arguments of `palpate resim`.
#[derive(Debug, Args)]
pub struct ResimArgs {
    /// The MCAP log of a palpate scenario run.
    log: PathBuf,
    /// TOML file whose options replace the logged ones.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Change one option (repeatable; after --config).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The new log.
    #[arg(long)]
    out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Arguments of `palpate diff`.
#[derive(Debug, Args)]
pub struct DiffArgs {
    /// First log.
    a: PathBuf,
    /// Second log.
    b: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// `palpate golden update|check`.
#[derive(Debug, Subcommand)]
pub enum GoldenCommand {
    /// Regenerate golden logs (all, or those named).
    Update {
        /// Golden names (exp1, exp2-active, exp2-low-compliance); all when none.
        names: Vec<String>,
        /// Golden directory.
        #[arg(long, default_value = "data/golden")]
        dir: PathBuf,
    },
    /// Replay (zero tolerance) and re-simulate every golden; exit non-zero on any difference.
    Check {
        /// Golden directory.
        #[arg(long, default_value = "data/golden")]
        dir: PathBuf,
        /// Print the reports as JSON.
        #[arg(long)]
        json: bool,
    },
}

fn fmt_replay(r: &ReplayReport) -> String {
    let mut s = format!("replayed {} steps of {}\n", r.steps, r.log);
    for w in &r.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    if let Some(why) = &r.stopped {
        s.push_str(&format!("stopped early: {why}\n"));
    }
    if r.changes.is_empty() {
        s.push_str("options: as logged\n");
    } else {
        for c in &r.changes {
            s.push_str(&format!(
                "option {} = {} (logged {})\n",
                c.key, c.replayed, c.logged
            ));
        }
    }
    let t = &r.torques;
    if r.identical {
        s.push_str("torques: bit-identical to the log\n");
        return s;
    }
    s.push_str(&format!(
        "torques: {} of {} steps differ; max {:.3e} N·m, RMS {:.3e} N·m\n",
        t.steps_differing, t.steps, t.max, t.rms
    ));
    if let Some(f) = &t.first_difference {
        s.push_str(&format!(
            "first difference above {:.1e} N·m: step {} (t = {:.3} s), {}: logged {:.6}, replayed {:.6}\n",
            t.tolerance, f.step, f.t, f.joint, f.logged, f.replayed
        ));
    }
    s.push_str("per phase:          steps      max (N·m)      RMS (N·m)  worst joint\n");
    for p in &t.phases {
        s.push_str(&format!(
            "  {:<14} {:>9} {:>14.3e} {:>14.3e}  {}\n",
            p.phase, p.steps, p.max, p.rms, p.worst_joint
        ));
    }
    s.push_str("per joint:              max (N·m)      RMS (N·m)\n");
    for j in &t.joints {
        s.push_str(&format!(
            "  {:<14} {:>14.3e} {:>14.3e}\n",
            j.joint, j.max, j.rms
        ));
    }
    s
}

fn fmt_diff(d: &DiffReport) -> String {
    let mut s = format!(
        "{} vs {}: {} / {} steps, {}\n",
        d.a,
        d.b,
        d.steps[0],
        d.steps[1],
        if d.identical_steps {
            "steps identical"
        } else {
            "steps differ"
        }
    );
    for w in &d.damage {
        s.push_str(&format!("warning: {w}\n"));
    }
    if !d.header_fields.is_empty() {
        s.push_str(&format!(
            "header fields differing: {}\n",
            d.header_fields.join(", ")
        ));
    }
    for c in &d.options {
        s.push_str(&format!(
            "option {}: {} -> {}\n",
            c.key, c.logged, c.replayed
        ));
    }
    s.push_str("channel                          messages A    messages B\n");
    for c in &d.channels {
        s.push_str(&format!("  {:<30} {:>11} {:>13}\n", c.topic, c.a, c.b));
    }
    s.push_str("field          steps differing        max |Δ|  first step\n");
    for f in &d.fields {
        s.push_str(&format!(
            "  {:<12} {:>15} {:>14.3e}  {}\n",
            f.field,
            f.steps_differing,
            f.max_abs,
            f.first_step.map_or("-".to_string(), |x| x.to_string())
        ));
    }
    s.push_str("summary figure              A            B        B − A\n");
    for x in &d.summary {
        s.push_str(&format!(
            "  {:<18} {:>12.4} {:>12.4} {:>12.4}\n",
            x.figure, x.a, x.b, x.delta
        ));
    }
    s
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("report serialises")
}

fn fmt_batch(r: &BatchReport) -> String {
    let mut s = String::new();
    let mut changes: Vec<&str> = r
        .logs
        .iter()
        .flat_map(|l| l.changes.iter().map(String::as_str))
        .collect();
    changes.sort();
    changes.dedup();
    if changes.is_empty() {
        s.push_str("options: as logged\n");
    } else {
        s.push_str(&format!("options: {}\n", changes.join(", ")));
    }
    let width = r.logs.iter().map(|l| l.log.len()).max().unwrap_or(3).max(3);
    s.push_str(&format!(
        "{:<width$} {:>9} {:>9} {:>12} {:>12}  worst joint\n",
        "log", "steps", "differing", "max (N·m)", "RMS (N·m)"
    ));
    for l in &r.logs {
        match &l.error {
            Some(e) => s.push_str(&format!("{:<width$} error: {e}\n", l.log)),
            None => s.push_str(&format!(
                "{:<width$} {:>9} {:>9} {:>12.3e} {:>12.3e}  {}{}\n",
                l.log,
                l.steps,
                l.steps_differing,
                l.max,
                l.rms,
                if l.worst_joint.is_empty() {
                    "-"
                } else {
                    &l.worst_joint
                },
                l.stopped
                    .as_ref()
                    .map_or(String::new(), |w| format!(" (stopped early: {w})"))
            )),
        }
    }
    let identical = r.logs.iter().filter(|l| l.identical).count();
    let passed = r.logs.iter().filter(|l| l.passed).count();
    s.push_str(&format!(
        "{} logs replayed{}: {identical} bit-identical, {passed} within the tolerance, {} errors\n",
        r.logs.len(),
        r.shard.as_ref().map_or(String::new(), |k| format!(
            " (shard {k} of a set of {})",
            r.logs_in_set
        )),
        r.errors()
    ));
    s
}

/// `palpate replay` over a folder or a catalog's rows.
fn replay_set(args: &ReplayArgs) -> Result<(), CliError> {
    if args.live.live || args.live.realtime || args.live.pace.is_some() {
        return Err(CliError(
            "--live, --realtime and --pace replay one log, not a folder or a catalog".into(),
        ));
    }
    let shard = super::experiment::parse_shard(args.shard.as_deref())?;
    if args.jobs == Some(0) {
        return Err(CliError("--jobs must be at least 1".into()));
    }
    let err = |e: palpate::dataset::DatasetError| CliError::from_err(&e);
    let set = match (&args.catalog, &args.log) {
        (Some(c), _) => {
            let root = args.root.clone().unwrap_or_else(|| {
                c.parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .map(PathBuf::from)
                    .unwrap_or_else(|| PathBuf::from("."))
            });
            replay::logs_in_catalog(c, args.where_.as_deref(), &root).map_err(err)?
        }
        (None, Some(dir)) => replay::logs_in_folder(dir).map_err(err)?,
        (None, None) => return Err(CliError("give a log, a folder or --catalog".into())),
    };
    let opts = BatchOptions {
        tolerance: args.tolerance,
        out_dir: args.out.clone(),
        jobs: args.jobs.unwrap_or_else(palpate::par::default_jobs),
        shard,
        restart_after_gap: args.restart_after_gap,
    };
    let report = replay::replay_batch(&set, args.config.as_deref(), &args.set, &opts);
    if args.json {
        print_line(&json(&report))?;
    } else {
        print_line(fmt_batch(&report).trim_end())?;
    }
    let errors = report.errors();
    if errors > 0 {
        let names: Vec<&str> = report
            .logs
            .iter()
            .filter(|l| l.error.is_some())
            .map(|l| l.log.as_str())
            .collect();
        return Err(CliError(format!(
            "{errors} of {} logs could not be replayed: {}",
            report.logs.len(),
            names.join(", ")
        )));
    }
    if args.check && report.not_passed() > 0 {
        return Err(CliError(format!(
            "check failed: {} of {} logs differ from their log by more than {} N·m",
            report.not_passed(),
            report.logs.len(),
            args.tolerance
        )));
    }
    Ok(())
}

/// `palpate replay`.
pub fn replay(args: ReplayArgs) -> Result<(), CliError> {
    if args.tolerance.is_nan() || args.tolerance < 0.0 || args.tolerance.is_infinite() {
        return Err(CliError(format!(
            "--tolerance must be a finite number >= 0, got {}",
            args.tolerance
        )));
    }
    let log = match &args.log {
        Some(l) if args.catalog.is_none() && !l.is_dir() => l.clone(),
        _ => return replay_set(&args),
    };
    if args.shard.is_some() {
        return Err(CliError(
            "--shard splits a set of logs: give a folder or --catalog, not one log".into(),
        ));
    }
    let (server, watch) = args.live.start()?;
    let opts = ReplayOptions {
        tolerance: args.tolerance,
        out: args.out.clone(),
        progress: !args.quiet && !args.json,
        watch,
        restart_after_gap: args.restart_after_gap,
    };
    let report = replay::replay_file(&log, args.config.as_deref(), &args.set, &opts)
        .map_err(|e| CliError::from_err(&e))?;
    drop(server);
    if args.json {
        print_line(&json(&report))?;
    } else {
        print_line(fmt_replay(&report).trim_end())?;
    }
    if args.check && !report.passed {
        return Err(CliError(format!(
            "check failed: {} of {} steps differ from the log by more than {} N·m",
            report.torques.steps_differing, report.torques.steps, args.tolerance
        )));
    }
    Ok(())
}

/// `palpate resim`.
pub fn resim(args: ResimArgs) -> Result<(), CliError> {
    let report = replay::resim(
        &args.log,
        args.config.as_deref(),
        &args.set,
        &args.out,
        !args.quiet && !args.json,
    )
    .map_err(|e| CliError::from_err(&e))?;
    if args.json {
        print_line(&json(&report))
    } else {
        print_line(&format!(
            "re-simulated {} into {}\n{}",
            report.log,
            report.out,
            fmt_diff(&report.diff).trim_end()
        ))
    }
}

/// `palpate diff`.
pub fn diff(args: DiffArgs) -> Result<(), CliError> {
    let report = replay::diff_logs(&args.a, &args.b).map_err(|e| CliError::from_err(&e))?;
    if args.json {
        print_line(&json(&report))
    } else {
        print_line(fmt_diff(&report).trim_end())
    }
}

/// `palpate golden`.
pub fn golden(cmd: GoldenCommand) -> Result<(), CliError> {
    match cmd {
        GoldenCommand::Update { names, dir } => {
            let done = golden::update(&dir, &names).map_err(|e| CliError::from_err(&e))?;
            for (name, s) in done {
                print_line(&format!(
                    "{name}: {} steps, contacts {:.2} ± {:.2}, max force {:.2} N -> {}",
                    s.steps,
                    s.contacts.mean,
                    s.contacts.std,
                    s.max_force_n.mean,
                    dir.join(format!("{name}.mcap")).display()
                ))?;
            }
            Ok(())
        }
        GoldenCommand::Check { dir, json: as_json } => {
            let scratch =
                std::env::temp_dir().join(format!("palpate-golden-{}", std::process::id()));
            std::fs::create_dir_all(&scratch)
                .map_err(|e| CliError(format!("cannot create {}: {e}", scratch.display())))?;
            let mut failed = Vec::new();
            let mut reports = Vec::new();
            for g in golden::GOLDENS {
                let c =
                    golden::check(&dir, g.name, &scratch).map_err(|e| CliError::from_err(&e))?;
                if !c.passed() {
                    failed.push(g.name);
                }
                if !as_json {
                    print_line(&format!(
                        "{}: replay {}, re-simulation {}{}",
                        c.name,
                        if c.replay.identical {
                            "bit-identical"
                        } else {
                            "DIFFERS"
                        },
                        if c.resim.identical_steps {
                            "bit-identical"
                        } else {
                            "DIFFERS"
                        },
                        if c.request_matches {
                            ""
                        } else {
                            " (the golden's request changed: regenerate it)"
                        }
                    ))?;
                    if !c.passed() {
                        print_line(fmt_replay(&c.replay).trim_end())?;
                        print_line(fmt_diff(&c.resim).trim_end())?;
                    }
                }
                reports.push(c);
            }
            let _ = std::fs::remove_dir_all(&scratch);
            if as_json {
                print_line(&json(&reports))?;
            }
            if failed.is_empty() {
                Ok(())
            } else {
                Err(CliError(format!(
                    "golden check failed for {}; if the change is intended, run `palpate golden update` and commit the logs with this report",
                    failed.join(", ")
                )))
            }
        }
    }
}
