//! Grasp quality of a logged run at one instant (`palpate metrics gws LOG --at T`): the
//! tactile contacts of the step at (or just before) that time, with their logged normals
//! (from the link into the object, which is what the GWS wants), about the object's centre
//! of mass placed at the step's object pose, with the object's largest centre-to-surface
//! distance as torque scale unless one is given.
//!
//! The measurements of the Exp 4 grid (every measured grasp of a log) need the scenario's
//! knowledge of its phases and configurations and are in
//! [`crate::experiment::grasp`], built on [`contacts_gws`].
use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;

use super::gws::{grasp_wrench_space, GraspContact, GwsError, GwsOptions, GwsResult};
use crate::log::{LogError, LogReader, StepFrame};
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
                damage = Some(crate::error_chain::error_chain(&e));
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
