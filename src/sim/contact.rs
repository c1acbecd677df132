//! [`RawContact`] and [`SkinContact`]: what MuJoCo's contacts become, and a link's
//! reading, shared by both sensor modes ([`super::skin`]'s perfect skin and
//! [`super::tekscan`]'s patches) and the world that collects them.
use nalgebra::Vector3;

/// One raw contact between a robot link and the environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawContact {
    /// Robot link index.
    pub link: usize,
    /// Contact point (m).
    pub pos: Vector3<f64>,
    /// Unit normal from the link into the environment.
    pub normal: Vector3<f64>,
    /// Normal force (N), ≥ 0.
    pub force: f64,
}

/// One link's skin reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkinContact {
    /// Robot link index.
    pub link: usize,
    /// Force-weighted mean contact position (m).
    pub pos: Vector3<f64>,
    /// Force-weighted mean normal, normalised, from the link into the environment.
    pub normal: Vector3<f64>,
    /// Summed normal force (N).
    pub force: f64,
}
