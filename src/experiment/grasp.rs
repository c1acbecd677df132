//! The grasps of an Exp 4 log (`palpate experiment exp4a|exp4b`, `palpate metrics gws
//! --phases`): the GWS and forces at the last step of each measured phase (`grasp`,
//! `perturb<k>`), in the configuration the scenario says that phase grasps in.
//!
//! It reads the run's options (the configuration, the sensor) and the scenario's phases, so
//! it sits above both [`crate::metrics`], whose [`contacts_gws`] it uses, and
//! [`crate::scenario`].
use std::path::Path;

use serde::Serialize;

use crate::error_chain::error_chain;
use crate::log::step_row::max_and_mean_force;
use crate::log::{LogReader, StepContacts};
use crate::metrics::grasp::{contacts_gws, GraspLogError};
use crate::metrics::gws::GwsOptions;
use crate::model::builtin_object;
use crate::scenario::exp4::measured_configuration;
use crate::scenario::RunConfig;
use crate::sim::SensorKind;

/// One grasp measured at the last step of a measured phase of an Exp 4 log (`grasp`,
/// `perturb<k>`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspMeasurement {
    /// The log.
    pub path: String,
    /// Scenario (`exp4a`, `exp4b`).
    pub scenario: String,
    /// Object.
    pub object: String,
    /// Hand controller.
    pub controller: String,
    /// Seed.
    pub seed: u64,
    /// Configuration (see [`CONFIGURATIONS`](crate::scenario::exp4::CONFIGURATIONS)).
    pub configuration: String,
    /// Measured phase.
    pub phase: String,
    /// Time of the step (s).
    pub t: f64,
    /// Contacts.
    pub contacts: usize,
    /// Largest contact reading (N, or signal units with `signal`); `None` without contact.
    pub max_force: Option<f64>,
    /// Mean contact reading.
    pub avg_force: Option<f64>,
    /// GWS volume.
    pub gws_volume: f64,
    /// GWS ε.
    pub gws_epsilon: f64,
    /// Force closure.
    pub force_closure: bool,
    /// Whether the readings are tactile signals without force units (`tekscan` skin).
    pub signal: bool,
}

/// The grasps of an Exp 4 log, one per measured phase, in order; with the damage that
/// ended the reading early, if any. A log of another scenario gives none.
pub fn grasp_measurements(
    path: &Path,
    opts: &GwsOptions,
) -> Result<(Vec<GraspMeasurement>, Option<String>), GraspLogError> {
    opts.validate()?;
    let mut reader = LogReader::open(path)?;
    let header = reader.header().clone();
    let object = builtin_object(&header.object)?;
    let config = RunConfig::from_toml(&header.options_toml).ok();
    let configuration = config.as_ref().map_or(0, |c| c.exp4.configuration);
    let signal = config
        .as_ref()
        .is_some_and(|c| c.skin.sensor == SensorKind::Tekscan);
    let mut last: Vec<StepContacts> = Vec::new();
    let mut damage = None;
    while let Some(step) = reader.next_step_as::<StepContacts>() {
        match step {
            Ok(f) => match last.last_mut() {
                Some(prev) if prev.phase == f.phase => *prev = f,
                _ => last.push(f),
            },
            Err(e) => {
                damage = Some(error_chain(&e));
                break;
            }
        }
    }
    // A phase cut short by damage is not a finished grasp.
    if damage.is_some() {
        last.pop();
    }
    let mut out = Vec::new();
    for f in &last {
        let Some(conf) = measured_configuration(&header.scenario, configuration, &f.phase) else {
            continue;
        };
        let (gws, _) = contacts_gws(&f.contacts, f.object_pos, f.object_quat, &object, opts)?;
        let forces = max_and_mean_force(&f.contacts);
        out.push(GraspMeasurement {
            path: path.display().to_string(),
            scenario: header.scenario.clone(),
            object: header.object.clone(),
            controller: header.controller.clone(),
            seed: header.seed,
            configuration: conf.to_string(),
            phase: f.phase.clone(),
            t: f.t,
            contacts: f.contacts.len(),
            max_force: forces.map(|f| f.0),
            avg_force: forces.map(|f| f.1),
            gws_volume: gws.volume,
            gws_epsilon: gws.epsilon,
            force_closure: gws.force_closure,
            signal,
        });
    }
    Ok((out, damage))
}
