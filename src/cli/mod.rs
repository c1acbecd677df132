//! Command-line parsing and dispatch. Each subcommand lives in its own file and returns a
//! [`CliError`]; `main` prints it on one line and exits non-zero.
mod bench;
mod run;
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
        let mut msg = e.to_string();
        let mut src = e.source();
        while let Some(s) = src {
            let s_msg = s.to_string();
            if !msg.contains(&s_msg) {
                msg.push_str(": ");
                msg.push_str(&s_msg);
            }
            src = s.source();
        }
        CliError(msg)
    }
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
        /// Scenario: exp1 (explore the `spheres` shape, section 5.1.1).
        scenario: String,
        /// Seed of the scenario's randomness (waypoints, start pose).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Simulated duration in seconds.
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
    },
    /// Per-run figures computed from a log alone.
    Summary {
        /// The MCAP log.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Benchmarks: controller step time and simulation real-time factor.
    Bench {
        /// Controller steps to time.
        #[arg(long, default_value_t = 20000)]
        steps: usize,
        /// Simulated seconds of Exp 1 for the real-time factor (0 to skip).
        #[arg(long, default_value_t = 5.0)]
        sim_seconds: f64,
    },
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run {
            scenario,
            seed,
            duration,
            hand,
            config,
            log_dynamics,
            out,
            json,
            quiet,
            set,
        } => run::run(run::RunArgs {
            scenario,
            seed,
            duration,
            hand,
            config,
            log_dynamics,
            out,
            json,
            quiet,
            set,
        }),
        Command::Summary { file, json } => summary::summary(&file, json),
        Command::Bench { steps, sim_seconds } => bench::bench(steps, sim_seconds),
    }
}
