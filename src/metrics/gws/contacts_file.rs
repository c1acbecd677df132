//! Contacts files: one grasp ([`GraspContacts`], a JSON object, see the
//! [module docs](super)), or many, read with [`GraspFile::parse`]: a JSON array of such
//! objects, or JSON lines (one object per line; any whitespace-separated sequence of
//! objects is accepted), so that a batch of grasps is evaluated in one process.

use serde::{Deserialize, Serialize};

use super::{
    grasp_epsilon, grasp_wrench_space, GraspContact, GwsEpsilon, GwsError, GwsOptions, GwsResult,
};

/// A grasp as stored in a JSON contacts file (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspContacts {
    /// The object's centre of mass, about which torques are taken.
    pub center: [f64; 3],
    /// Torque scale ρ; when given it overrides [`GwsOptions::torque_scale`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_scale: Option<f64>,
    /// The contacts, normals pointing into the object.
    pub contacts: Vec<GraspContact>,
}

impl GraspContacts {
    /// Parses a contacts file. Malformed JSON, a missing field or an unknown one
    /// gives [`GwsError::Parse`], whose message carries serde's line and column.
    /// The values themselves are checked later, by [`GraspContacts::evaluate`].
    pub fn from_json_str(s: &str) -> Result<Self, GwsError> {
        serde_json::from_str(s).map_err(GwsError::Parse)
    }

    /// The options actually used for this grasp: `opts` with its torque scale
    /// replaced by the file's, when the file gives one.
    pub fn effective_options(&self, opts: &GwsOptions) -> GwsOptions {
        GwsOptions {
            torque_scale: self.torque_scale.or(opts.torque_scale),
            ..opts.clone()
        }
    }

    /// Computes the GWS metrics of this grasp with [`grasp_wrench_space`], the
    /// file's `torque_scale` (when present) taking precedence over
    /// `opts.torque_scale`.
    pub fn evaluate(&self, opts: &GwsOptions) -> Result<GwsResult, GwsError> {
        grasp_wrench_space(&self.contacts, self.center, &self.effective_options(opts))
    }
}

impl GraspContacts {
    /// [`GraspContacts::evaluate`] without the volume ([`super::grasp_epsilon`]).
    pub fn evaluate_epsilon(&self, opts: &GwsOptions) -> Result<GwsEpsilon, GwsError> {
        grasp_epsilon(&self.contacts, self.center, &self.effective_options(opts))
    }
}

/// The grasps of a contacts file.
#[derive(Debug, Clone, PartialEq)]
pub enum GraspFile {
    /// The file holds one JSON object: one grasp (the original format).
    Single(GraspContacts),
    /// The file holds a JSON array of grasps, or several objects (JSON lines).
    Many(Vec<GraspContacts>),
}

impl GraspFile {
    /// Parses a contacts file of one or many grasps. Malformed JSON, a missing field
    /// or an unknown one gives [`GwsError::Parse`] with serde's line and column.
    pub fn parse(text: &str) -> Result<Self, GwsError> {
        if text.trim_start().starts_with('[') {
            return serde_json::from_str(text)
                .map(GraspFile::Many)
                .map_err(GwsError::Parse);
        }
        let mut grasps = Vec::new();
        for grasp in serde_json::Deserializer::from_str(text).into_iter::<GraspContacts>() {
            grasps.push(grasp.map_err(GwsError::Parse)?);
        }
        match grasps.len() {
            // No value at all: serde's own error for an empty document.
            0 => GraspContacts::from_json_str(text).map(GraspFile::Single),
            1 => Ok(GraspFile::Single(grasps.remove(0))),
            _ => Ok(GraspFile::Many(grasps)),
        }
    }

    /// The grasps, in file order.
    pub fn grasps(&self) -> &[GraspContacts] {
        match self {
            GraspFile::Single(g) => std::slice::from_ref(g),
            GraspFile::Many(gs) => gs,
        }
    }

    /// Mutable access to the grasps (e.g. to override their torque scale).
    pub fn grasps_mut(&mut self) -> &mut [GraspContacts] {
        match self {
            GraspFile::Single(g) => std::slice::from_mut(g),
            GraspFile::Many(gs) => gs,
        }
    }
}
