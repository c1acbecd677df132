//! The simulated "perfect skin": every link of the robot is sensorised on all sides. Per
//! link and step it reports one contact, the force-weighted mean of MuJoCo's contacts
//! between that link and the environment, with the summed normal force from
//! `mj_contactForce`, and nothing when that force is below a noise threshold. The other
//! sensor mode, the real robot's patches, is [`super::tekscan`].
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::contact::{RawContact, SkinContact};

/// Which tactile sensor the simulation models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SensorKind {
    /// Every link sensorised on all sides, forces in newtons (this module).
    #[default]
    Perfect,
    /// The real robot's Tekscan patches on the palmar side, signals without force units
    /// ([`super::tekscan`]).
    Tekscan,
}

/// Options of the simulated skin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SkinOptions {
    /// `perfect` (default) or `tekscan`.
    pub sensor: SensorKind,
    /// Perfect skin: contacts whose summed normal force on a link is below this are not
    /// reported (N).
    pub threshold: f64,
    /// The Tekscan patches (`[skin.tekscan]`).
    pub tekscan: super::TekscanOptions,
}

impl Default for SkinOptions {
    fn default() -> Self {
        Self {
            sensor: SensorKind::Perfect,
            threshold: 0.05,
            tekscan: super::TekscanOptions::default(),
        }
    }
}

/// Merges raw contacts into one reading per link, sorted by link, dropping links whose
/// summed force is below the threshold.
pub fn merge_contacts(raw: &[RawContact], n_links: usize, opts: &SkinOptions) -> Vec<SkinContact> {
    let mut acc = vec![(0.0, Vector3::zeros(), Vector3::zeros()); n_links];
    for c in raw {
        if c.link >= n_links || !(c.force > 0.0) {
            continue;
        }
        let a = &mut acc[c.link];
        a.0 += c.force;
        a.1 += c.pos * c.force;
        a.2 += c.normal * c.force;
    }
    acc.into_iter()
        .enumerate()
        .filter(|(_, (f, _, n))| *f >= opts.threshold && n.norm() > 0.0)
        .map(|(link, (f, p, n))| SkinContact {
            link,
            pos: p / f,
            normal: n.normalize(),
            force: f,
        })
        .collect()
}
