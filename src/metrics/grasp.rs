//! Grasp quality of a logged run at one instant (`palpate metrics gws LOG --at T`): the
//! tactile contacts of the step at (or just before) that time, with their logged normals
//! (from the link into the object, which is what the GWS wants), about the object's centre
//! of mass placed at the step's object pose, with the object's largest centre-to-surface
//! distance as torque scale unless one is given.
use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;

use super::gws::{grasp_wrench_space, GraspContact, GwsError, GwsOptions, GwsResult};
use crate::log::{LogError, LogReader, StepContacts, StepFrame};
use crate::model::{builtin_object, ModelError};

/// Why the grasp quality of a log could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum GraspLogError {
    /// The log could not be read.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The log's object is not a built-in one (its centre of mass is unknown).
    #[error(transparent)]
    Object(#[from] ModelError),
    /// The GWS computation rejected the input.
    #[error(transparent)]
    Gws(#[from] GwsError),
    /// No step at or before the requested time.
    #[error("{}: no step at or before t = {at} s", path.display())]
    NoStep {
        /// The log.
        path: std::path::PathBuf,
        /// The requested time (s).
        at: f64,
    },
}

/// The grasp quality of one logged step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspAt {
    /// Step index.
    pub step: u64,
    /// Time of the step (s).
    pub t: f64,
    /// Object name.
    pub object: String,
    /// Centre of mass in the world (m).
    pub center: [f64; 3],
    /// The GWS figures (volume, epsilon, force closure, ...).
    #[serde(flatten)]
    pub gws: GwsResult,
    /// Damage that ended the reading before the requested time, if any.
    pub damage: Option<String>,
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> Vector3<f64> {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    q * Vector3::from(v)
}

/// The GWS of a frame's contacts about the centre of mass of `object` at the frame's pose.
pub fn frame_gws(
    frame: &StepFrame,
    object: &crate::model::ObjectSpec,
    opts: &GwsOptions,
) -> Result<(GwsResult, [f64; 3]), GwsError> {
    contacts_gws(
        &frame.contacts,
        frame.object_pos,
        frame.object_quat,
        object,
        opts,
    )
}

/// The GWS of logged contacts about the centre of mass of `object` at pose
/// `(object_pos, object_quat)`.
pub fn contacts_gws(
    contacts: &[crate::log::ContactRecord],
    object_pos: [f64; 3],
    object_quat: [f64; 4],
    object: &crate::model::ObjectSpec,
    opts: &GwsOptions,
) -> Result<(GwsResult, [f64; 3]), GwsError> {
    let c = rotate(object_quat, object.com) + Vector3::from(object_pos);
    let center = [c.x, c.y, c.z];
    let mut opts = opts.clone();
    if opts.torque_scale.is_none() {
        let rho = object.max_distance_from(object.com);
        if rho > 0.0 && rho.is_finite() {
            opts.torque_scale = Some(rho);
        }
    }
    let contacts: Vec<GraspContact> = contacts
        .iter()
        .map(|c| GraspContact {
            position: c.pos,
            normal: c.normal,
        })
        .collect();
    Ok((grasp_wrench_space(&contacts, center, &opts)?, center))
}

/// The GWS of the log's step at time `at` (the last step at or before it; the last step of
/// the log when `None`).
pub fn gws_at(path: &Path, at: Option<f64>, opts: &GwsOptions) -> Result<GraspAt, GraspLogError> {
    opts.validate()?;
    let mut reader = LogReader::open(path)?;
    let object = builtin_object(&reader.header().object)?;
    let mut chosen: Option<StepFrame> = None;
    let mut damage = None;
    while let Some(step) = reader.next_step() {
        match step {
            Ok(f) => {
                if at.is_some_and(|a| f.t > a) {
                    break;
                }
                chosen = Some(f);
            }
            Err(e) => {
                damage = Some(crate::scenario::error_chain(&e));
                break;
            }
        }
    }
    let frame = chosen.ok_or_else(|| GraspLogError::NoStep {
        path: path.to_path_buf(),
        at: at.unwrap_or(f64::INFINITY),
    })?;
    let (gws, center) = frame_gws(&frame, &object, opts)?;
    Ok(GraspAt {
        step: frame.step,
        t: frame.t,
        object: object.name.clone(),
        center,
        gws,
        damage,
    })
}

/// The configuration a measured phase of an Exp 4 log grasps in: Exp 4a's
/// `exp4.configuration` for its `grasp`, the shift of Exp 4b's `perturb<k>`. `None` for a
/// phase that is not measured (Exp 4b's first `grasp` is the start of its perturbations,
/// the same grasp as Exp 4a's nominal one).
pub fn measured_configuration(
    scenario: &str,
    configuration: usize,
    phase: &str,
) -> Option<&'static str> {
    use crate::scenario::exp4::CONFIGURATIONS;
    if phase == "grasp" {
        // Exp 4b's first grasp is only the start of its perturbations.
        return (scenario == "exp4a")
            .then(|| CONFIGURATIONS.get(configuration).copied())
            .flatten();
    }
    let k: usize = phase.strip_prefix("perturb")?.parse().ok()?;
    (k >= 1).then(|| CONFIGURATIONS.get(k).copied()).flatten()
}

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
    /// Configuration (see [`crate::scenario::exp4::CONFIGURATIONS`]).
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
    let config = crate::scenario::RunConfig::from_toml(&header.options_toml).ok();
    let configuration = config.as_ref().map_or(0, |c| c.exp4.configuration);
    let signal = config
        .as_ref()
        .is_some_and(|c| c.skin.sensor == crate::sim::SensorKind::Tekscan);
    let mut last: Vec<StepContacts> = Vec::new();
    let mut damage = None;
    while let Some(step) = reader.next_step_as::<StepContacts>() {
        match step {
            Ok(f) => match last.last_mut() {
                Some(prev) if prev.phase == f.phase => *prev = f,
                _ => last.push(f),
            },
            Err(e) => {
                damage = Some(crate::scenario::error_chain(&e));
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
        let forces = super::steps::max_and_mean_force(&f.contacts);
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
