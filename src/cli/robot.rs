//! The robot flags of `palpate run` (`--robot`, `--domain-id`, `--lockstep`, `--loopback`)
//! and `palpate simhw`; see [`palpate::robot`].
use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;
use palpate::robot::{
    run_robot, simhw, BridgeOptions, NodeOptionsPalpate, Robot, RobotRunRequest, Ros2Robot,
};
use palpate::scenario::{RunConfig, Scenario, Watch};

use super::CliError;

/// How to reach a robot over ROS 2.
#[derive(Debug, Clone, Args)]
pub struct RobotArgs {
    /// Run on a robot over ROS 2 instead of in simulation: a robot file (ROBOT.toml, see
    /// the book's "Running on a robot") or `builtin:allegro-kuka`.
    #[arg(long, value_name = "ROBOT")]
    pub robot: Option<String>,
    /// Take exactly one message of every topic per cycle, against `palpate simhw --lockstep`
    /// (reproducible runs).
    #[arg(long)]
    pub lockstep: bool,
    #[command(flatten)]
    pub dds: DdsArgs,
}

/// Where on ROS 2: `--domain-id`, `--loopback`.
#[derive(Debug, Clone, Args)]
pub struct DdsArgs {
    /// ROS 2 domain id (default: $ROS_DOMAIN_ID, else 0).
    #[arg(long, value_name = "N")]
    pub domain_id: Option<u16>,
    /// Use the loopback interface only (a robot, real or simulated, on this machine).
    #[arg(long)]
    pub loopback: bool,
}

impl DdsArgs {
    /// The node options these flags ask for.
    pub fn node(&self) -> Result<NodeOptionsPalpate, CliError> {
        Ok(NodeOptionsPalpate {
            domain_id: domain_id(self.domain_id)?,
            loopback_only: self.loopback,
        })
    }
}

/// The domain id asked for, else `$ROS_DOMAIN_ID`, else 0.
pub fn domain_id(flag: Option<u16>) -> Result<u16, CliError> {
    if let Some(d) = flag {
        return Ok(d);
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse()
            .map_err(|_| CliError(format!("ROS_DOMAIN_ID is `{v}`, not a domain id"))),
        _ => Ok(0),
    }
}

fn robot_err(e: palpate::robot::RobotError) -> CliError {
    CliError::from_err(&e)
}

/// `palpate run SCENARIO --robot ROBOT`.
#[allow(clippy::too_many_arguments)]
pub fn run_on_robot(
    args: &RobotArgs,
    spec: &str,
    scenario: Scenario,
    object: Option<String>,
    seed: u64,
    duration: f64,
    config: RunConfig,
    out: PathBuf,
    json: bool,
    quiet: bool,
    watch: &Watch,
) -> Result<(), CliError> {
    let robot = Robot::load(spec).map_err(robot_err)?;
    let opts = BridgeOptions {
        node: args.dds.node()?,
        lockstep: args.lockstep,
        ..BridgeOptions::default()
    };
    let req = RobotRunRequest {
        scenario,
        seed,
        duration,
        object,
        config,
        out: out.clone(),
        progress: !quiet && std::io::stderr().is_terminal(),
        robot: robot.clone(),
    };
    let mut hw = Ros2Robot::new(robot, opts).map_err(robot_err)?;
    let result = run_robot(&req, &mut hw, watch).map_err(robot_err)?;
    if json {
        let v = serde_json::json!({
            "summary": result.summary,
            "robot": {
                "cycles": result.steps,
                "held_cycles": result.held,
                "fault": result.fault,
                "deadline_misses": result.deadline_misses,
                "dropped_commands": result.dropped_commands,
                "wall_time_s": result.wall_time,
            }
        });
        super::print_line(&serde_json::to_string_pretty(&v).expect("serialises"))?;
    } else {
        super::print_line(&result.summary.to_text())?;
        super::print_line(&format!(
            "robot: {} cycles, {} held, {} deadline misses, {} commands dropped, fault: {}",
            result.steps,
            result.held,
            result.deadline_misses,
            result.dropped_commands,
            if result.fault.is_empty() {
                "none".to_string()
            } else {
                result.fault.join(", ")
            }
        ))?;
        super::print_line(&format!("log written to {}", out.display()))?;
    }
    if !result.fault.is_empty() {
        // A latched guard held the robot from then on: what the log measured after it is
        // the hold, not the controller. The run failed, loudly (the log is complete).
        return Err(CliError(format!(
            "the run failed: the safety guard latched a fault ({}) and held the robot from \
             then on; {} has every step",
            result.fault.join(", "),
            out.display()
        )));
    }
    Ok(())
}

/// Arguments of `palpate simhw`.
#[derive(Debug, Clone, Args)]
pub struct SimHwArgs {
    /// The robot file to behave like (or `builtin:allegro-kuka`).
    #[arg(long, value_name = "ROBOT", default_value = palpate::robot::BUILTIN_ALLEGRO_KUKA)]
    pub robot: String,
    /// Scenario whose world and start posture to simulate (exp1 or exp3).
    #[arg(long, default_value = "exp1")]
    pub scenario: String,
    /// Object (default: the scenario's).
    #[arg(long)]
    pub object: Option<String>,
    /// Seed (start posture, skin noise), as for `palpate run`.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Inject a fault: KIND@T[+DURATION] with KIND drop, delay, freeze or nan, times in
    /// simulated seconds (DURATION default 0.2); repeatable.
    #[arg(long = "fault", value_name = "KIND@T")]
    pub faults: Vec<String>,
    /// Step only when every device has sent a command for the last state.
    #[arg(long)]
    pub lockstep: bool,
    /// Simulated seconds to run (default: until killed, or in lockstep until the bridge
    /// stops).
    #[arg(long)]
    pub duration: Option<f64>,
    /// A device whose last command is older than this many seconds gets zero torque.
    #[arg(long, default_value_t = 0.02)]
    pub watchdog: f64,
    /// Write every received command and watchdog event to this file (JSON lines).
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub dds: DdsArgs,
    /// TOML file with skin and scenario options.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one option (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `palpate simhw`.
pub fn simhw_cmd(a: SimHwArgs) -> Result<(), CliError> {
    let scenario: Scenario = a.scenario.parse().map_err(|e| CliError::from_err(&e))?;
    let config = super::load_config(scenario, a.config.as_deref(), &a.set)?;
    let robot = Robot::load(&a.robot).map_err(robot_err)?;
    let faults = a
        .faults
        .iter()
        .map(|f| f.parse())
        .collect::<Result<Vec<_>, _>>()
        .map_err(robot_err)?;
    if let Some(d) = a.duration {
        if !(d > 0.0 && d.is_finite()) {
            return Err(CliError(format!("--duration must be > 0, got {d}")));
        }
    }
    let req = simhw::SimHwRequest {
        scenario,
        seed: a.seed,
        object: a.object,
        config,
        robot,
        opts: simhw::SimHwOptions {
            node: a.dds.node()?,
            lockstep: a.lockstep,
            duration: a.duration,
            watchdog: a.watchdog,
            faults,
            record: a.record,
            ..simhw::SimHwOptions::default()
        },
    };
    let report = simhw::simhw(&req).map_err(robot_err)?;
    if a.json {
        super::print_line(&serde_json::to_string_pretty(&report).expect("serialises"))?;
    } else {
        let commands: Vec<String> = report
            .commands
            .iter()
            .map(|(d, n)| format!("{d} {n}"))
            .collect();
        super::print_line(&format!(
            "simhw: {} steps, commands received: {}, watchdog trips: {}, non-finite values: {}, \
             messages dropped: {} ({})",
            report.steps,
            commands.join(", "),
            report.watchdog_trips,
            report.non_finite_values,
            report.dropped_messages,
            report.ended
        ))?;
        if let Some(l) = report.latency {
            super::print_line(&format!(
                "latency state -> command: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} commands)",
                l.p50 * 1e3,
                l.p99 * 1e3,
                l.max * 1e3,
                l.count
            ))?;
        }
    }
    Ok(())
}
