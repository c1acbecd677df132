//! Command-line parsing and dispatch. Each subcommand lives in its own file and returns a
//! [`CliError`]; `main` prints it on one line and exits non-zero.
mod bag;
mod bag_csv;
mod bag_export;
mod bag_parquet;
mod bag_table;
mod bench;
mod dataset;
mod experiment;
mod export;
mod figure;
mod float_text;
mod live;
mod metrics;
mod object;
mod recon;
mod replay;
mod robot;
mod run;
mod slurm;
mod stress;
mod summary;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Any failure of a subcommand, rendered as one line.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CliError(pub String);

impl CliError {
    /// From any error, with its chain of causes joined.
    pub fn from_err(e: &dyn std::error::Error) -> Self {
        CliError(palpate::error_chain::error_chain(e))
    }
}

/// The configuration of a scenario's runs: its preset, then the `--config` file's keys,
/// then each `--set key=value`.
pub fn load_config(
    scenario: palpate::scenario::Scenario,
    file: Option<&std::path::Path>,
    set: &[String],
) -> Result<palpate::scenario::RunConfig, CliError> {
    palpate::scenario::RunConfig::preset(scenario.name())
        .with_overrides(file, set)
        .map_err(|e| CliError::from_err(&e))
}

/// Writes a line to standard output. A closed pipe (`palpate summary F | head`) ends the
/// output quietly instead of panicking.
pub fn print_line(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError(format!("cannot write to standard output: {e}"))),
    }
}

/// palpate: multi-contact tactile exploration and compliant grasping in MuJoCo, with MCAP logs.
#[derive(Debug, Parser)]
#[command(name = "palpate", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario in simulation and log it to MCAP.
    Run {
        /// Scenario: exp1 (explore the `spheres` shape, section 5.1.1), exp2 (inside of a cup,
        /// 5.1.2), exp3 (`create` or `mailbox` with hand1/hand2, 5.1.3), exp4a (grasp an
        /// object held by a spring, in the configuration `exp4.configuration`, 5.2), exp4b
        /// (grasp, then perturb the held object four times).
        scenario: String,
        /// Object (default: spheres for exp1, cup1 for exp2, create for exp3, cylinder for
        /// exp4a/exp4b; exp4 also grasps composite and drill).
        #[arg(long)]
        object: Option<String>,
        /// Hand controller: active, or for exp2 the baselines low-compliance and
        /// high-compliance (Table 2), for exp4a/exp4b enclose1 and enclose2.
        #[arg(long, default_value = "active")]
        controller: String,
        /// Seed of the scenario's randomness (waypoints, start pose).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Simulated duration in seconds (exp2 and exp4 end earlier, when their schedule does).
        #[arg(long, default_value_t = 50.0)]
        duration: f64,
        /// Hand variant: allegro, hand1 (released joint limits), hand2 (five fingers).
        #[arg(long, default_value = "allegro")]
        hand: String,
        /// TOML file with controller, skin, log and scenario options (see the book).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Also log M, the contact Jacobians, τ0 and N τ0 at every step.
        #[arg(long)]
        log_dynamics: bool,
        /// Output MCAP file.
        #[arg(long)]
        out: PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
        /// Hide the progress bar.
        #[arg(long)]
        quiet: bool,
        /// Override one option, e.g. `--set control.contact_force=0.8` (repeatable; applied
        /// after --config).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        object_mesh: object::ObjectMeshArgs,
        #[command(flatten)]
        live: live::LiveArgs,
        #[command(flatten)]
        robot: robot::RobotArgs,
    },
    /// A simulated robot on ROS 2: a MuJoCo world that publishes joint states and tactile
    /// readings and applies torque commands exactly as the robot of a robot file would, for
    /// `palpate run --robot` to drive (fault injection, lockstep, robot-side watchdog).
    Simhw(robot::SimHwArgs),
    /// Per-run figures computed from a log alone.
    Summary {
        /// The MCAP log.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Benchmarks: GWS of a 12-contact grasp, controller step time, simulation real-time
    /// factor, replay speed, recon time.
    Bench {
        /// Controller steps to time.
        #[arg(long, default_value_t = 20000)]
        steps: usize,
        /// Simulated seconds of Exp 1 for the real-time factor and the replay speed (0 to skip).
        #[arg(long, default_value_t = 5.0)]
        sim_seconds: f64,
        /// Only time the open-loop replay of this log, and report the peak memory.
        #[arg(long, value_name = "LOG", conflicts_with = "recon")]
        replay: Option<PathBuf>,
        /// Only time `palpate recon`'s work on this log (read the cloud, reconstruct,
        /// evaluate against the object's ground truth), and report the peak memory.
        #[arg(long, value_name = "LOG")]
        recon: Option<PathBuf>,
        /// Only the GWS figures (single grasp and batch).
        #[arg(long)]
        gws_only: bool,
        /// Also write the GWS benchmark's grasps to this folder (created): `cylinder.json`
        /// (the single grasp), `batch.jsonl` (the batch, one grasp per line) and
        /// `wrenches.json` (their primitive wrenches), for `palpate metrics gws --contacts`
        /// and for scripts/bench-gws-scipy.py.
        #[arg(long, value_name = "DIR")]
        write_gws_grasps: Option<PathBuf>,
    },
    /// Stress sweep: Exp 1 on a seeded family of generated meshes (tori, mugs, plates, blobs,
    /// tiny and large objects) with both exploration strategies; the largest force, latches,
    /// blow-ups and panics per mesh (non-zero exit when a run did not complete).
    Stress(stress::StressArgs),
    /// Run a whole experiment grid in parallel (resumable), then write its results table;
    /// or one shard of it (--shard), its plan (--plan), its tables from logs made elsewhere
    /// (--collect).
    Experiment(experiment::ExperimentArgs),
    /// Cluster jobs: `palpate slurm experiment E ...` writes (and with --submit submits)
    /// a SLURM job array of the grid's shards and a collect job.
    #[command(subcommand)]
    Slurm(slurm::SlurmCommand),
    /// Draw a figure from run logs: fig5 (Exp 1), fig9 (Exp 2), fig13 (Exp 3), fig18 (Exp 4a
    /// or 4b), timeline, coverage (over time), fig11 (tactile cloud, three views), fig4
    /// (growing cloud).
    Figure {
        /// fig5, fig9, fig13, fig18, timeline, coverage, fig11 or fig4.
        figure: String,
        /// The MCAP logs of the runs (exactly one for timeline).
        runs: Vec<PathBuf>,
        /// Output image: .svg or .png.
        #[arg(long)]
        out: PathBuf,
    },
    /// Replay a log open-loop through the controller (changed options optional) and compare
    /// the torques with the logged ones.
    Replay(replay::ReplayArgs),
    /// Re-simulate a logged run from its scenario, seed and options (changed optional).
    Resim(replay::ResimArgs),
    /// Compare two logs: channels, step fields and summary figures.
    Diff(replay::DiffArgs),
    /// Grasp metrics: `palpate metrics gws LOG [--at T]` or `--contacts FILE.json`.
    #[command(subcommand)]
    Metrics(metrics::MetricsCommand),
    /// Golden logs of data/golden: regenerate or check.
    #[command(subcommand)]
    Golden(replay::GoldenCommand),
    /// Reconstruct a surface mesh from a log's tactile contacts; coverage and distances.
    Recon(recon::ReconArgs),
    /// Objects: export a built-in object's ground-truth mesh, generate a test mesh.
    #[command(subcommand)]
    Object(object::ObjectCommand),
    /// Write a log's per-step table (contacts, forces, phase) for other tools.
    Export {
        /// The MCAP log.
        file: PathBuf,
        /// csv or parquet (parquet needs --out).
        #[arg(long, default_value = "csv")]
        format: String,
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// ROS bags: topics and counts (info), one topic as a Parquet or CSV table (export).
    #[command(subcommand)]
    Bag(bag::BagCommand),
    /// Import a ROS bag (joint states, tactile arrays, object TF) into a run log.
    Import(bag::ImportArgs),
    /// Run-log datasets: catalog a folder (index), select with SQL (query), export tables.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run {
            scenario,
            object,
            controller,
            seed,
            duration,
            hand,
            config,
            log_dynamics,
            out,
            json,
            quiet,
            set,
            object_mesh,
            live,
            robot,
        } => run::run(run::RunArgs {
            scenario,
            object,
            controller,
            seed,
            duration,
            hand,
            config,
            log_dynamics,
            out,
            json,
            quiet,
            set,
            object_mesh,
            live,
            robot,
        }),
        Command::Simhw(a) => robot::simhw_cmd(a),
        Command::Summary { file, json } => summary::summary(&file, json),
        Command::Bench {
            steps,
            sim_seconds,
            replay,
            recon,
            gws_only,
            write_gws_grasps,
        } => bench::bench(
            steps,
            sim_seconds,
            replay.as_deref(),
            recon.as_deref(),
            gws_only,
            write_gws_grasps.as_deref(),
        ),
        Command::Experiment(args) => experiment::experiment(args),
        Command::Stress(args) => stress::stress(args),
        Command::Slurm(cmd) => slurm::slurm(cmd),
        Command::Figure { figure, runs, out } => figure::figure(&figure, &runs, &out),
        Command::Replay(args) => replay::replay(args),
        Command::Resim(args) => replay::resim(args),
        Command::Diff(args) => replay::diff(args),
        Command::Golden(cmd) => replay::golden(cmd),
        Command::Metrics(cmd) => metrics::metrics(cmd),
        Command::Recon(args) => recon::recon(args),
        Command::Object(cmd) => object::object(cmd),
        Command::Export { file, format, out } => export::export(&file, &format, out.as_deref()),
        Command::Bag(cmd) => bag::bag(cmd),
        Command::Import(args) => bag::import(args),
        Command::Dataset(cmd) => dataset::dataset(cmd),
    }
}
