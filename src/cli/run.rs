//! `palpate run`: simulate a scenario, log it, print its summary.
use std::io::IsTerminal;
use std::path::PathBuf;

use palpate::model::HandKind;
use palpate::scenario::{run_watched, Method, RunError, RunRequest, Scenario};

use super::CliError;

/// Arguments of `palpate run`.
pub struct RunArgs {
    pub scenario: String,
    pub seed: u64,
    pub duration: f64,
    pub hand: String,
    pub config: Option<PathBuf>,
    pub log_dynamics: bool,
    pub out: PathBuf,
    pub json: bool,
    pub quiet: bool,
    pub set: Vec<String>,
    pub object_mesh: super::object::ObjectMeshArgs,
    pub object: Option<String>,
    pub controller: String,
    pub live: super::live::LiveArgs,
    pub robot: super::robot::RobotArgs,
}

pub fn run(a: RunArgs) -> Result<(), CliError> {
    let scenario: Scenario = a.scenario.parse().map_err(|e| CliError::from_err(&e))?;
    let hand: HandKind = a.hand.parse().map_err(|e| CliError::from_err(&e))?;
    let mut config = super::load_config(scenario, a.config.as_deref(), &a.set)?;
    if a.log_dynamics {
        config.log.log_dynamics = true;
    }
    super::object::resolve_object_mesh(scenario, &mut config, &a.object_mesh)?;
    let method: Method = a.controller.parse().map_err(|e| CliError::from_err(&e))?;
    if let Some(spec) = &a.robot.robot {
        if method != Method::Active || a.hand != "allegro" {
            return Err(CliError(
                "--robot runs the active controller on the robot file's hand (drop --controller \
                 and --hand)"
                    .into(),
            ));
        }
        let (server, watch) = a.live.start()?;
        let r = super::robot::run_on_robot(
            &a.robot,
            spec,
            scenario,
            a.object.clone(),
            a.seed,
            a.duration,
            config,
            a.out.clone(),
            a.json,
            a.quiet,
            &watch,
        );
        drop(server);
        return r;
    }
    if a.robot.lockstep || a.robot.dds.loopback || a.robot.dds.domain_id.is_some() {
        return Err(CliError(
            "--lockstep, --loopback and --domain-id need --robot".into(),
        ));
    }
    let req = RunRequest {
        scenario,
        object: a.object.clone(),
        method,
        seed: a.seed,
        duration: a.duration,
        hand,
        config,
        out: a.out.clone(),
        progress: !a.quiet && std::io::stderr().is_terminal(),
    };
    let (server, watch) = a.live.start()?;
    let result = run_watched(&req, &watch).map_err(|e| run_error(&e, a.json, &a.out))?;
    drop(server);
    let summary = &result.summary;
    if a.json {
        super::print_line(&serde_json::to_string_pretty(summary).expect("summary serialises"))?;
    } else {
        super::print_line(&summary.to_text())?;
        // The same steps counted two other ways (the tables count links above the skin's
        // threshold).
        let (e, l) = (&result.contact_entries, &result.links_any_force);
        super::print_line(&format!(
            "contacts, other counts  {:.2} ± {:.2} simulator entries, {:.2} ± {:.2} links with any force",
            e.mean, e.std, l.mean, l.std
        ))?;
        super::print_line(&format!("log written to {}", a.out.display()))?;
    }
    Ok(())
}

/// A run's error as the command's; a run that failed ([`RunError::Failed`]: the guard
/// latched, implausible physics) first prints the summary of the steps it logged, as a run
/// that completed does, so the output ends with the summary and the failure.
fn run_error(e: &RunError, json: bool, out: &std::path::Path) -> CliError {
    if let RunError::Failed(f) = e {
        let text = if json {
            serde_json::to_string_pretty(&f.summary).expect("summary serialises")
        } else {
            f.summary.to_text()
        };
        // A closed pipe only loses the summary: the error is still reported.
        let _ = super::print_line(&text);
        let _ = super::print_line(&format!("log written to {}", out.display()));
    }
    CliError::from_err(e)
}
