//! Grasp Wrench Space (GWS) quality of a multi-contact grasp: the volume of the
//! wrench-space hull and the Ferrari–Canny ε ("largest ball") metric.
//!
//! A grasp is a set of frictional point contacts on an object. Each contact can push
//! on the object with any force inside its Coulomb friction cone; the wrenches
//! (force and torque about the object's centre of mass) that the grasp can resist
//! with a bounded total effort form a convex set in 6-D, the grasp wrench space. This
//! module builds it and measures it:
//!
//! - `volume`: the 6-D volume of the hull (bigger = more wrenches resisted);
//! - `epsilon` (ε): the radius of the largest ball centred on the origin that fits
//!   inside the hull, i.e. the largest magnitude such that a disturbance wrench of
//!   that size, in any direction, can be balanced with a total normal force of at
//!   most 1. ε > 0 exactly when the grasp is in *force closure*.
//!
//! # Conventions
//!
//! - **Contacts.** Contact `i` has a position `p_i` and a normal `n_i` pointing
//!   **into** the object (the direction in which the finger pushes). Normals are
//!   normalised on input; a zero or non-finite normal, or a non-finite position, is
//!   an error naming the contact.
//! - **Friction cone.** The Coulomb cone of friction coefficient `μ`
//!   ([`GwsOptions::mu`], default 0.5) is replaced by the pyramid of `m`
//!   ([`GwsOptions::edges`], default 8) edges
//!   `f_k = n + μ (cos θ_k t1 + sin θ_k t2)`, `θ_k = 2πk/m`, `k = 0..m`, where
//!   `(t1, t2)` is an orthonormal tangent basis with `t1 × t2 = n`. The normal
//!   component of every edge is 1 (unit normal force); the edges are *not* rescaled
//!   to unit length (each has length `√(1 + μ²)`).
//! - **Wrenches.** Edge `f` of contact `i` gives the primitive wrench
//!   `w = [f; (p_i − c) × f / ρ]`, with `c` the object's centre of mass and `ρ` the
//!   torque scale ([`GwsOptions::torque_scale`]): the given value, or by default the
//!   largest distance from `c` to a contact, which makes torques and forces
//!   commensurate and the metric independent of the object's size and of the unit
//!   of length. (If every contact sits at `c`, the torques vanish and ρ = 1.)
//! - **GWS.** The L1 form of Ferrari and Canny, as used by GraspIt! and Dex-Net:
//!   the convex hull `P` of all `m × contacts` primitive wrenches `w_i`, i.e. the
//!   wrenches reachable when the sum of the contacts' normal forces is at most 1.
//! - **ε.** The distance from the origin to the boundary of `P` when the origin is
//!   strictly inside it: ε = min over unit `u` of the support `h(u) = max_i u·w_i`. The
//!   reported ε is always `h(u*)` for an explicit unit facet normal `u*`
//!   ([`GwsResult::epsilon_direction`]), i.e. the distance of a supporting hyperplane
//!   of the wrenches, and it is within 1e-11 × the largest wrench coordinate of the
//!   exact minimum (within about the joggle on the rare input that needs one, see
//!   [`measure`]). Otherwise (the origin on the boundary or outside, to within 1e-10 ×
//!   that coordinate) the grasp is not in force closure: ε = 0 and
//!   `force_closure = false`; the volume is still reported.
//! - **ε from the hull's centroid** ([`GwsConvention::Simox`], an option): Simox
//!   GraspStudio measures ε from the mean `c̄` of the hull's vertices instead of the
//!   origin: min over facets of `h(u) − u·c̄`, with `h` the exact support, positive for any
//!   full-dimensional hull. `force_closure` is still the origin's.
//!
//! # Method
//!
//! No Qhull: [`hull`] is a simplicial beneath–beyond hull in which every facet keeps the
//! hyperplane through its own six wrenches (Qhull merges the many coplanar facets of
//! grasp wrenches into facets whose averaged hyperplanes are not supporting hyperplanes
//! of the wrenches, which put its ε up to 9 % low). ε comes from the expanding-polytope
//! search of [`epsilon`], which builds only the part of the hull near its closest facet
//! and stops with a certificate (a lower bound from the partial hull, an upper bound from
//! the exact support); the volume, when asked ([`Quantities`]), from the complete hull.
//! [`measure`] runs the rank check and retries on jogged input if a hull update fails its
//! consistency checks.
//!
//! # Degenerate grasps
//!
//! Fewer than two contacts, or primitive wrenches that do not span 6-D (all
//! contacts on a line, a frictionless grasp with too few contacts, coplanar
//! frictionless contacts, …), give an `Ok` result with volume 0, ε 0, no force
//! closure and a [`GwsResult::note`] saying why. The rank is checked with an SVD of
//! the centred wrench matrix before any hull is built.
//!
//! # Invariance
//!
//! Translating the contacts together with the centre changes nothing. Rotating them
//! rotates the wrench set (forces and torques alike), which leaves volume and ε
//! unchanged *for the same friction pyramids*; but the tangent basis is a fixed
//! function of the normal, so after a rotation each pyramid may be turned about its
//! normal by a different angle, and the results then move within the linearisation
//! error of the cone (they converge as `edges` grows).
//!
//! # Contacts file
//!
//! [`GraspContacts`] is the JSON form of one grasp, normals pointing into the object
//! (see [`contacts_file`] for files of many grasps):
//!
//! ```json
//! {
//!   "center": [0.0, 0.0, 0.0],
//!   "torque_scale": 0.05,
//!   "contacts": [
//!     { "position": [0.05, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0] },
//!     { "position": [-0.05, 0.0, 0.0], "normal": [1.0, 0.0, 0.0] }
//!   ]
//! }
//! ```
//!
//! `torque_scale` is optional; when present it overrides
//! [`GwsOptions::torque_scale`] (see [`GraspContacts::evaluate`]).

pub mod contacts_file;
mod epsilon;
mod hull;
mod measure;
#[cfg(test)]
mod qhull_reference;
pub mod random;
mod wrenches;

use serde::{Deserialize, Serialize};

pub use contacts_file::{GraspContacts, GraspFile};
pub use measure::Quantities;
use measure::{measure, MeasureFailure};
use wrenches::wrenches_with_tangents;

/// Default friction coefficient μ of [`GwsOptions::mu`].
pub const DEFAULT_MU: f64 = 0.5;

/// Default number of friction-pyramid edges of [`GwsOptions::edges`].
pub const DEFAULT_EDGES: usize = 8;

/// Smallest accepted [`GwsOptions::edges`]: a pyramid needs three edges to have a
/// non-empty interior.
pub const MIN_EDGES: usize = 3;

/// Largest accepted [`GwsOptions::edges`] (a guard against absurd allocations; the
/// linearisation error at this count is far below any physical meaning of μ).
pub const MAX_EDGES: usize = 1024;

/// The origin is strictly inside the hull when its distance to every facet exceeds
/// this fraction of the largest absolute wrench coordinate.
const CLOSURE_RTOL: f64 = 1e-10;

/// Options of the GWS metric.
///
/// Deserialises from a (possibly partial) table; missing fields take their
/// defaults and unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GwsOptions {
    /// Coulomb friction coefficient μ, finite and ≥ 0 (0 = frictionless contacts,
    /// one wrench direction each). Default [`DEFAULT_MU`] = 0.5.
    pub mu: f64,
    /// Number of edges `m` of the pyramid that linearises each friction cone,
    /// between [`MIN_EDGES`] = 3 and [`MAX_EDGES`]. Default [`DEFAULT_EDGES`] = 8.
    pub edges: usize,
    /// Torque scale ρ dividing the torques, finite and > 0, in the unit of the
    /// contact positions. Default `None`: the largest distance from the centre to a
    /// contact. A `torque_scale` in a [`GraspContacts`] file overrides this one.
    pub torque_scale: Option<f64>,
    /// Where ε is measured from. Default [`GwsConvention::FerrariCanny`] (the origin).
    pub convention: GwsConvention,
}

impl Default for GwsOptions {
    fn default() -> Self {
        Self {
            mu: DEFAULT_MU,
            edges: DEFAULT_EDGES,
            torque_scale: None,
            convention: GwsConvention::default(),
        }
    }
}

/// Where the ε metric is measured from. The wrenches, the volume and
/// [`GwsResult::force_closure`] (always the origin's) are the same under both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GwsConvention {
    /// Ferrari and Canny's ε, as GraspIt! and Dex-Net report it: the distance from the
    /// origin (the zero wrench) to the hull's boundary, 0 without force closure.
    #[default]
    FerrariCanny,
    /// Simox GraspStudio's ε (`GraspQualityMeasureWrenchSpace`, not normalised): the
    /// distance from the centroid of the hull's vertices to its nearest facet, positive
    /// for every full-dimensional hull whether or not the grasp is in force closure. It
    /// needs the complete hull, so it costs as much as the volume. With palpate's wrenches
    /// it is the convention that brings Exp 4's ε to the paper's magnitudes (see the
    /// grasp-metrics chapter of the book, "The paper's magnitudes").
    Simox,
}

impl GwsConvention {
    /// The name used in options files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::FerrariCanny => "ferrari-canny",
            Self::Simox => "simox",
        }
    }
}

impl std::fmt::Display for GwsConvention {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for GwsConvention {
    type Err = GwsError;

    fn from_str(s: &str) -> Result<Self, GwsError> {
        match s {
            "ferrari-canny" => Ok(Self::FerrariCanny),
            "simox" => Ok(Self::Simox),
            other => Err(GwsError::InvalidOption {
                name: "convention",
                reason: format!("unknown convention `{other}` (ferrari-canny or simox)"),
            }),
        }
    }
}

impl GwsOptions {
    /// Checks the options: `mu` finite and ≥ 0, `edges` within
    /// [`MIN_EDGES`]..=[`MAX_EDGES`], `torque_scale` (when given) finite and > 0.
    pub fn validate(&self) -> Result<(), GwsError> {
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(GwsError::InvalidOption {
                name: "mu",
                reason: format!("must be finite and >= 0, got {}", self.mu),
            });
        }
        if !(MIN_EDGES..=MAX_EDGES).contains(&self.edges) {
            return Err(GwsError::InvalidOption {
                name: "edges",
                reason: format!(
                    "must be between {MIN_EDGES} and {MAX_EDGES}, got {}",
                    self.edges
                ),
            });
        }
        if let Some(rho) = self.torque_scale {
            check_torque_scale(rho)?;
        }
        Ok(())
    }
}

fn check_torque_scale(rho: f64) -> Result<(), GwsError> {
    if rho.is_finite() && rho > 0.0 {
        Ok(())
    } else {
        Err(GwsError::InvalidOption {
            name: "torque_scale",
            reason: format!("must be finite and > 0, got {rho}"),
        })
    }
}

/// One frictional point contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspContact {
    /// Contact position, in the object's frame (any unit of length).
    pub position: [f64; 3],
    /// Contact normal pointing into the object; need not be unit length, but must
    /// be finite and non-zero.
    pub normal: [f64; 3],
}

/// The GWS metrics of one grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GwsResult {
    /// 6-D volume of the convex hull of the primitive wrenches (0 when the hull
    /// does not span 6-D). Its unit depends on the torque scale.
    pub volume: f64,
    /// ε. Under [`GwsConvention::FerrariCanny`]: the distance from the origin to the
    /// nearest hull facet when the grasp is in force closure, else 0. Under
    /// [`GwsConvention::Simox`]: the distance from the centroid of the hull's vertices to
    /// its nearest facet (0 only for a degenerate grasp).
    pub epsilon: f64,
    /// Whether the origin is strictly inside the hull (the grasp resists every
    /// wrench direction).
    pub force_closure: bool,
    /// Number of contacts.
    pub contacts: usize,
    /// Number of primitive wrenches (contacts × edges).
    pub wrenches: usize,
    /// Torque scale ρ that was used.
    pub torque_scale: f64,
    /// Why the result is degenerate (too few contacts, hull not spanning 6-D), or
    /// `None` for a full-dimensional hull.
    pub note: Option<String>,
    /// The unit facet normal `u*` of ε: under [`GwsConvention::FerrariCanny`] its exact
    /// support is ε (`epsilon = max_i u*·w_i`) when the grasp is in force closure, else
    /// `None`; under [`GwsConvention::Simox`], `epsilon = max_i u*·w_i − u*·c̄` with `c̄`
    /// the centroid of the hull's vertices.
    #[serde(default)]
    pub epsilon_direction: Option<[f64; 6]>,
    /// The convention ε was measured under.
    #[serde(default)]
    pub convention: GwsConvention,
}

/// The ε metric of one grasp without the volume ([`Quantities::EpsilonOnly`]): the
/// fields of [`GwsResult`] less `volume`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GwsEpsilon {
    /// See [`GwsResult::epsilon`].
    pub epsilon: f64,
    /// See [`GwsResult::force_closure`].
    pub force_closure: bool,
    /// Number of contacts.
    pub contacts: usize,
    /// Number of primitive wrenches (contacts × edges).
    pub wrenches: usize,
    /// Torque scale ρ that was used.
    pub torque_scale: f64,
    /// See [`GwsResult::note`].
    pub note: Option<String>,
    /// See [`GwsResult::epsilon_direction`].
    #[serde(default)]
    pub epsilon_direction: Option<[f64; 6]>,
    /// See [`GwsResult::convention`].
    #[serde(default)]
    pub convention: GwsConvention,
}

impl GwsEpsilon {
    /// The full result with `volume` added.
    pub fn with_volume(self, volume: f64) -> GwsResult {
        GwsResult {
            volume,
            epsilon: self.epsilon,
            force_closure: self.force_closure,
            contacts: self.contacts,
            wrenches: self.wrenches,
            torque_scale: self.torque_scale,
            note: self.note,
            epsilon_direction: self.epsilon_direction,
            convention: self.convention,
        }
    }
}

/// What is wrong with a contact (see [`GwsError::InvalidContact`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ContactProblem {
    /// A position coordinate is NaN or infinite.
    #[error("position is not finite")]
    NonFinitePosition,
    /// A normal coordinate is NaN or infinite.
    #[error("normal is not finite")]
    NonFiniteNormal,
    /// The normal is the zero vector, so it has no direction.
    #[error("normal has zero length")]
    ZeroNormal,
    /// The contact is so far from the centre (relative to the torque scale) that
    /// its torques overflow.
    #[error("torque overflows (position too far from the centre for the torque scale)")]
    TorqueOverflow,
}

/// Errors of the GWS metric. Degenerate but valid grasps are not errors (see
/// [`GwsResult::note`]).
#[derive(Debug, thiserror::Error)]
pub enum GwsError {
    /// An option is out of range.
    #[error("invalid GWS option `{name}`: {reason}")]
    InvalidOption {
        /// The option's name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A contact has a bad position or normal.
    #[error("contact {index}: {problem}")]
    InvalidContact {
        /// Index of the contact in the input list (from 0).
        index: usize,
        /// What is wrong with it.
        problem: ContactProblem,
    },
    /// The centre of mass has a NaN or infinite coordinate.
    #[error("grasp centre {0:?} is not finite")]
    InvalidCenter([f64; 3]),
    /// The contacts file is not valid JSON of the expected shape; the message
    /// includes the line and column.
    #[error("malformed contacts file: {0}")]
    Parse(#[source] serde_json::Error),
    /// The hull of full-rank wrenches could not be built, even on jogged input (a
    /// failure of the hull's consistency checks; never seen on grasps so far).
    #[error("GWS hull failed: {0}")]
    Hull(String),
}

/// The primitive wrenches of a grasp: for contact `i` (in input order) and edge `k`,
/// element `i * edges + k` is `[f; (p_i − c) × f / ρ]` with
/// `f = n_i + μ (cos θ_k t1 + sin θ_k t2)`, as described in the
/// [module docs](self). `opts.torque_scale = None` takes ρ as the largest distance
/// from `center` to a contact.
///
/// Errors: invalid options, a non-finite centre, a non-finite position or normal, a
/// zero normal, or overflowing torques.
pub fn primitive_wrenches(
    contacts: &[GraspContact],
    center: [f64; 3],
    opts: &GwsOptions,
) -> Result<Vec<[f64; 6]>, GwsError> {
    wrenches_with_tangents(contacts, center, opts, |_, n| wrenches::tangent_basis(n))
        .map(|(w, _)| w)
}

/// The GWS volume, ε and force closure of a grasp (see the [module docs](self) for
/// the conventions). Degenerate grasps give `Ok` with a [`GwsResult::note`]; invalid
/// input gives the errors of [`primitive_wrenches`].
pub fn grasp_wrench_space(
    contacts: &[GraspContact],
    center: [f64; 3],
    opts: &GwsOptions,
) -> Result<GwsResult, GwsError> {
    let (wrenches, rho) =
        wrenches_with_tangents(contacts, center, opts, |_, n| wrenches::tangent_basis(n))?;
    let (eps, volume) = result_from_wrenches(
        &wrenches,
        contacts.len(),
        rho,
        opts.convention,
        Quantities::All,
    )?;
    Ok(eps.with_volume(volume.unwrap_or(0.0)))
}

/// The ε metric and force closure of a grasp, without the volume: the same ε as
/// [`grasp_wrench_space`] at a fraction of the cost (only the part of the hull near its
/// closest facet is built).
pub fn grasp_epsilon(
    contacts: &[GraspContact],
    center: [f64; 3],
    opts: &GwsOptions,
) -> Result<GwsEpsilon, GwsError> {
    let (wrenches, rho) =
        wrenches_with_tangents(contacts, center, opts, |_, n| wrenches::tangent_basis(n))?;
    result_from_wrenches(
        &wrenches,
        contacts.len(),
        rho,
        opts.convention,
        Quantities::EpsilonOnly,
    )
    .map(|r| r.0)
}

/// The figures of the primitive wrenches of `contacts` contacts: the ε result, and the
/// volume when `quantities` asks for it (`Some(0.0)` for a degenerate grasp).
fn result_from_wrenches(
    wrenches: &[[f64; 6]],
    contacts: usize,
    torque_scale: f64,
    convention: GwsConvention,
    quantities: Quantities,
) -> Result<(GwsEpsilon, Option<f64>), GwsError> {
    let mut result = GwsEpsilon {
        epsilon: 0.0,
        force_closure: false,
        contacts,
        wrenches: wrenches.len(),
        torque_scale,
        note: None,
        epsilon_direction: None,
        convention,
    };
    let no_volume = match quantities {
        Quantities::All => Some(0.0),
        Quantities::EpsilonOnly => None,
    };
    if contacts < 2 {
        result.note = Some(format!(
            "{contacts} contact(s): a grasp needs at least two contacts"
        ));
        return Ok((result, no_volume));
    }
    // The centroid of the hull's vertices needs the complete hull.
    let hull_quantities = match convention {
        GwsConvention::FerrariCanny => quantities,
        GwsConvention::Simox => Quantities::All,
    };
    match measure(wrenches, hull_quantities) {
        Ok(m) => {
            result.force_closure = m.closest.lower > CLOSURE_RTOL * m.scale;
            match (convention, m.centroid) {
                (GwsConvention::FerrariCanny, _) if result.force_closure => {
                    result.epsilon = m.closest.support;
                    result.epsilon_direction = Some(m.closest.direction);
                }
                (GwsConvention::FerrariCanny, _) => {}
                (GwsConvention::Simox, Some((eps, u))) => {
                    result.epsilon = eps;
                    result.epsilon_direction = Some(u);
                }
                (GwsConvention::Simox, None) => {
                    return Err(GwsError::Hull(
                        "the complete hull the simox convention needs was not built".into(),
                    ))
                }
            }
            let volume = match quantities {
                Quantities::All => m.volume,
                Quantities::EpsilonOnly => None,
            };
            Ok((result, volume))
        }
        Err(MeasureFailure::Degenerate(why)) => {
            result.note = Some(why);
            Ok((result, no_volume))
        }
        Err(MeasureFailure::Hull(why)) => Err(GwsError::Hull(why)),
    }
}

#[cfg(test)]
mod tests {
    use super::hull::{Hull, Tolerances};
    use super::measure::Measured;
    use super::qhull_reference::{run_qhull, HullFailure};
    use super::wrenches::{tangent_basis, unit_vector};
    use super::*;
    use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    // ---------------------------------------------------------------- helpers

    /// Volume and signed ε of the hull of a point set: ε is the exact support of the
    /// closest facet when the origin is inside, else that facet's (≤ 0) offset.
    #[derive(Debug)]
    struct HullMetrics {
        volume: f64,
        epsilon: f64,
        facets: usize,
    }

    fn hull_metrics(points: &[[f64; 6]]) -> Result<HullMetrics, MeasureFailure> {
        let m: Measured = measure(points, Quantities::All)?;
        let epsilon = if m.closest.lower > 0.0 {
            m.closest.support
        } else {
            m.closest.lower
        };
        Ok(HullMetrics {
            volume: m.volume.expect("asked for"),
            epsilon,
            facets: m.facets,
        })
    }

    fn contact(position: [f64; 3], normal: [f64; 3]) -> GraspContact {
        GraspContact { position, normal }
    }

    fn close(a: f64, b: f64, rtol: f64) -> bool {
        (a - b).abs() <= rtol * a.abs().max(b.abs()).max(1e-300)
    }

    use super::random::random_unit;

    /// A uniform random unit vector of R^6: six standard normals (Box–Muller),
    /// normalised.
    fn random_unit6(rng: &mut ChaCha8Rng) -> [f64; 6] {
        loop {
            let mut v = [0.0; 6];
            for pair in v.chunks_mut(2) {
                let radius = (-2.0 * (1.0 - rng.gen::<f64>()).ln()).sqrt();
                let angle = std::f64::consts::TAU * rng.gen::<f64>();
                pair[0] = radius * angle.cos();
                pair[1] = radius * angle.sin();
            }
            let n = dot6(&v, &v).sqrt();
            if n > 1e-6 {
                return v.map(|x| x / n);
            }
        }
    }

    /// `k` contacts on a sphere of radius 0.05 around `center`, normals roughly
    /// towards the centre (radial direction plus a random tilt).
    fn random_grasp(rng: &mut ChaCha8Rng, k: usize, center: [f64; 3]) -> Vec<GraspContact> {
        (0..k)
            .map(|_| {
                let d = random_unit(rng);
                let p = Vector3::from(center) + d * 0.05;
                let n = -d + random_unit(rng) * 0.4;
                contact(p.into(), n.into())
            })
            .collect()
    }

    // Written out (no iterator adapters) to stay fast in unoptimised test builds.
    fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
    }

    /// Support function h(u) = max_k u·w_k.
    fn support(wrenches: &[[f64; 6]], u: &[f64; 6]) -> f64 {
        let mut best = f64::NEG_INFINITY;
        for w in wrenches {
            let d = dot6(u, w);
            if d > best {
                best = d;
            }
        }
        best
    }

    /// Solves `a x = b` by Gaussian elimination with partial pivoting; `None` when
    /// a pivot is below 1e-12 (the matrices here have entries of order 1).
    fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
        for col in 0..6 {
            let pivot = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
            if a[pivot][col].abs() < 1e-12 {
                return None;
            }
            a.swap(col, pivot);
            b.swap(col, pivot);
            let (pivot_row, pivot_b) = (a[col], b[col]);
            for (row, rhs) in a.iter_mut().zip(b.iter_mut()).skip(col + 1) {
                let factor = row[col] / pivot_row[col];
                for (x, y) in row.iter_mut().zip(&pivot_row).skip(col) {
                    *x -= factor * y;
                }
                *rhs -= factor * pivot_b;
            }
        }
        let mut x = [0.0; 6];
        for row in (0..6).rev() {
            let s: f64 = (row + 1..6).map(|k| a[row][k] * x[k]).sum();
            x[row] = (b[row] - s) / a[row][row];
        }
        Some(x)
    }

    /// Advances `idx` (strictly increasing indices below `n`) to the next
    /// combination; false after the last.
    fn next_combination(idx: &mut [usize], n: usize) -> bool {
        let k = idx.len();
        let mut i = k;
        while i > 0 {
            i -= 1;
            if idx[i] < n - k + i {
                idx[i] += 1;
                for j in i + 1..k {
                    idx[j] = idx[j - 1] + 1;
                }
                return true;
            }
        }
        false
    }

    /// Brute-force facet enumeration, independent of Qhull: every 6-subset whose
    /// hyperplane `a·x = 1` leaves all points on one side. Returns the inner facets
    /// (`a·x ≤ 1` for all points, origin on the inner side) and whether some facet
    /// has the origin strictly on its outer side (`a·x ≥ 1` for all points).
    fn brute_force_facets(points: &[[f64; 6]]) -> (Vec<[f64; 6]>, bool) {
        let tol = 1e-9;
        let mut inner: Vec<[f64; 6]> = Vec::new();
        let mut origin_outside = false;
        let mut idx = [0, 1, 2, 3, 4, 5];
        loop {
            let a = idx.map(|i| points[i]);
            if let Some(normal) = solve6(a, [1.0; 6]) {
                let dots: Vec<f64> = points.iter().map(|p| dot6(&normal, p)).collect();
                if dots.iter().all(|&d| d <= 1.0 + tol) {
                    if !inner
                        .iter()
                        .any(|q| q.iter().zip(&normal).all(|(x, y)| (x - y).abs() < 1e-7))
                    {
                        inner.push(normal);
                    }
                } else if dots.iter().all(|&d| d >= 1.0 - tol) {
                    origin_outside = true;
                }
            }
            if !next_combination(&mut idx, points.len()) {
                break;
            }
        }
        (inner, origin_outside)
    }

    /// ε from the brute-force inner facets `a·x ≤ 1`: min 1/|a|.
    fn brute_force_epsilon(inner: &[[f64; 6]]) -> f64 {
        inner
            .iter()
            .map(|a| 1.0 / dot6(a, a).sqrt())
            .fold(f64::INFINITY, f64::min)
    }

    fn hypercube(lo: f64, hi: f64) -> Vec<[f64; 6]> {
        (0..64u32)
            .map(|bits| {
                let mut p = [0.0; 6];
                for (i, x) in p.iter_mut().enumerate() {
                    *x = if bits & (1 << i) != 0 { hi } else { lo };
                }
                p
            })
            .collect()
    }

    /// The contacts at the centres of the faces of the cube [-1, 1]^3, pointing in.
    fn cube_face_grasp() -> Vec<GraspContact> {
        let mut contacts = Vec::new();
        for axis in 0..3 {
            for sign in [1.0, -1.0] {
                let mut p = [0.0; 3];
                p[axis] = sign;
                let mut n = [0.0; 3];
                n[axis] = -sign;
                contacts.push(contact(p, n));
            }
        }
        contacts
    }

    // ------------------------------------------------ hull routine, known answers

    /// [-1, 1]^6: volume 2^6 = 64; the facets are x_i = ±1, at distance 1 from the
    /// origin, so ε = 1.
    #[test]
    fn hypercube_volume_and_epsilon() {
        let hull = hull_metrics(&hypercube(-1.0, 1.0)).expect("hull");
        assert!(close(hull.volume, 64.0, 1e-12), "volume {}", hull.volume);
        assert!(close(hull.epsilon, 1.0, 1e-12), "epsilon {}", hull.epsilon);
    }

    /// Qhull's sign convention: for [-0.5, 1.5]^6 the origin is inside, at distance
    /// 0.5 from the facets x_i = -0.5 and 1.5 from x_i = 1.5, so ε = 0.5 (not 1.5);
    /// for [0.25, 2]^6 the origin is outside and the signed ε is -0.25 (the facets
    /// x_i = 0.25 have outward normal -e_i and offset 0.25).
    #[test]
    fn hull_offset_sign_convention() {
        let inside = hull_metrics(&hypercube(-0.5, 1.5)).expect("hull");
        assert!(close(inside.epsilon, 0.5, 1e-12), "{}", inside.epsilon);
        assert!(close(inside.volume, 64.0, 1e-12));
        let outside = hull_metrics(&hypercube(0.25, 2.0)).expect("hull");
        assert!(close(outside.epsilon, -0.25, 1e-12), "{}", outside.epsilon);
        assert!(close(outside.volume, 1.75f64.powi(6), 1e-12));
    }

    /// Cross-polytope conv(±e_i): 2^6 simplices x_i ≥ 0 (up to signs) of volume 1/6!
    /// each, total 64/720; its 64 facets are s·x = 1 for s in {±1}^6, at distance
    /// 1/|s| = 1/√6.
    #[test]
    fn cross_polytope_volume_and_epsilon() {
        let mut points = Vec::new();
        for i in 0..6 {
            for sign in [1.0, -1.0] {
                let mut p = [0.0; 6];
                p[i] = sign;
                points.push(p);
            }
        }
        let hull = hull_metrics(&points).expect("hull");
        assert!(close(hull.volume, 64.0 / 720.0, 1e-12), "{}", hull.volume);
        assert!(
            close(hull.epsilon, 1.0 / 6f64.sqrt(), 1e-12),
            "{}",
            hull.epsilon
        );
        assert_eq!(hull.facets, 64);
    }

    /// A random simplex plus points inside it: the hull is the simplex, of volume
    /// |det[v_1 - v_0, …, v_6 - v_0]| / 6!.
    #[test]
    fn random_simplex_volume() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let vertices: Vec<[f64; 6]> = (0..7)
            .map(|_| [0; 6].map(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        let mut m = Matrix6::<f64>::zeros();
        for j in 0..6 {
            for i in 0..6 {
                m[(i, j)] = vertices[j + 1][i] - vertices[0][i];
            }
        }
        let expected = m.determinant().abs() / 720.0;
        let mut points = vertices.clone();
        for _ in 0..20 {
            let weights: Vec<f64> = (0..7).map(|_| rng.gen_range(0.01..1.0)).collect();
            let total: f64 = weights.iter().sum();
            let mut p = [0.0; 6];
            for (v, w) in vertices.iter().zip(&weights) {
                for (x, y) in p.iter_mut().zip(v) {
                    *x += y * w / total;
                }
            }
            points.push(p);
        }
        let hull = hull_metrics(&points).expect("hull");
        assert!(
            close(hull.volume, expected, 1e-9),
            "{} vs {expected}",
            hull.volume
        );
        assert_eq!(hull.facets, 7);
    }

    // --------------------------------------------------- grasps, known answers

    /// Two frictionless fingers pushing on opposite sides along x: the only
    /// wrenches are ±e_x (torques vanish, the forces pass through the centre), so
    /// the hull is a segment: no force closure, ε = 0, volume 0.
    #[test]
    fn frictionless_antipodal_pair_is_not_force_closure() {
        let contacts = [
            contact([0.05, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            contact([-0.05, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ];
        let opts = GwsOptions {
            mu: 0.0,
            ..GwsOptions::default()
        };
        let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
        assert!(!r.force_closure);
        assert_eq!(r.epsilon, 0.0);
        assert_eq!(r.volume, 0.0);
        assert!(
            r.note.as_deref().unwrap_or("").contains("span only 1"),
            "{r:?}"
        );
        assert!(close(r.torque_scale, 0.05, 1e-15));
        assert_eq!(r.wrenches, 16);
    }

    /// With friction, two point contacts on the x axis still cannot resist a torque
    /// about that axis: every torque (p - c) × f with p - c ∥ e_x is orthogonal to
    /// e_x, so the wrenches span at most 5 dimensions.
    #[test]
    fn frictional_antipodal_pair_cannot_resist_axial_torque() {
        let contacts = [
            contact([0.05, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            contact([-0.05, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ];
        let r = grasp_wrench_space(&contacts, [0.0; 3], &GwsOptions::default()).expect("ok");
        assert!(!r.force_closure);
        assert_eq!((r.volume, r.epsilon), (0.0, 0.0));
        assert!(
            r.note.as_deref().unwrap_or("").contains("span only 5"),
            "{r:?}"
        );
    }

    /// The wrench of edge k of a contact, by hand: p = (0.1, 0, 0), n = -e_x, so
    /// t1 = n × e_y = -e_z, t2 = n × t1 = -e_y; with μ = 0.5 and m = 4 edge 1
    /// (θ = π/2) is f = -e_x - 0.5 e_y and the torque (p × f)/ρ with ρ = 0.1 is
    /// e_x × (-e_x - 0.5 e_y) = -0.5 e_z.
    #[test]
    fn primitive_wrench_by_hand() {
        let contacts = [contact([0.1, 0.0, 0.0], [-3.0, 0.0, 0.0])];
        let opts = GwsOptions {
            edges: 4,
            ..GwsOptions::default()
        };
        let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
        assert_eq!(w.len(), 4);
        let expected = [-1.0, -0.5, 0.0, 0.0, 0.0, -0.5];
        for (a, b) in w[1].iter().zip(&expected) {
            assert!((a - b).abs() < 1e-15, "{:?}", w[1]);
        }
        // Edge 0 (θ = 0): f = -e_x - 0.5 e_z, torque e_x × f = 0.5 e_y.
        let expected0 = [-1.0, 0.0, -0.5, 0.0, 0.5, 0.0];
        for (a, b) in w[0].iter().zip(&expected0) {
            assert!((a - b).abs() < 1e-15, "{:?}", w[0]);
        }
    }

    /// Six fingers at the face centres of [-1, 1]^3 pushing inwards, μ = 0.5, ρ = 1.
    ///
    /// By hand: ε ≤ h(u) = max_k u·w_k for every unit u. Take the pure-torque
    /// direction u = (0; (1, 1, 1)/√3). The finger at +e_x has n = -e_x and tangents
    /// t1 = -e_z, t2 = -e_y, so its torques are e_x × μ t: with m = 4 edges,
    /// t ∈ {±e_y, ±e_z} and τ ∈ {±μ e_y, ±μ e_z}; with m = 8 the diagonal edges
    /// t = ±(e_y ± e_z)/√2 add τ = ±μ (e_y ± e_z)/√2. The other fingers are the same
    /// up to the cube's symmetries. Hence h(u) = μ/√3 for m = 4 and μ·√(2/3) for
    /// m = 8 (edge θ = 315°: τ = μ (e_y + e_z)/√2), so ε ≤ 0.5/√3 and ε ≤ 1/√6.
    ///
    /// The hull attains these bounds, and the independent sampled and refined search
    /// over directions finds no h(u) below ε and comes down to it.
    #[test]
    fn cube_face_grasp_is_force_closure() {
        let contacts = cube_face_grasp();
        for (edges, bound) in [(4, 0.5 / 3f64.sqrt()), (8, 1.0 / 6f64.sqrt())] {
            let opts = GwsOptions {
                edges,
                ..GwsOptions::default()
            };
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            assert!(r.force_closure, "{r:?}");
            assert!(close(r.epsilon, bound, 1e-12), "{} vs {bound}", r.epsilon);
            assert!(r.volume > 0.0);
            assert_eq!(r.torque_scale, 1.0);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let u = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0].map(|x| x / 3f64.sqrt());
            assert!(close(support(&w, &u), bound, 1e-12));
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let found = sampled_min_support(&w, &mut rng, 4000, r.epsilon);
            assert!(close(found, r.epsilon, 1e-9), "{found} vs {}", r.epsilon);
        }
    }

    /// Independent search for the inradius ε = min over unit u of h(u): h at
    /// `samples` random unit directions; a random pattern search on the sphere from
    /// each of the best 40; then, at each refined direction, every hyperplane through
    /// six of the twelve most active wrenches that supports all the wrenches (an
    /// exact facet, found without Qhull). Asserts all along that nothing comes below
    /// `epsilon` − 1e-9 (h(u) ≥ ε for every unit u, and every facet is at least ε
    /// from the origin), and returns the smallest value found. The search is a
    /// multistart local method, so a miss would show as a value above ε, never
    /// below.
    fn sampled_min_support(
        wrenches: &[[f64; 6]],
        rng: &mut ChaCha8Rng,
        samples: usize,
        epsilon: f64,
    ) -> f64 {
        const STARTS: usize = 40;
        let tol = 1e-9;
        let h = |u: &[f64; 6]| {
            let n = dot6(u, u).sqrt();
            support(wrenches, &u.map(|x| x / n))
        };
        let mut starts: Vec<(f64, [f64; 6])> = (0..samples)
            .map(|_| {
                let u = random_unit6(rng);
                (h(&u), u)
            })
            .collect();
        for (value, _) in &starts {
            assert!(*value >= epsilon - tol, "h(u) = {value} < ε = {epsilon}");
        }
        starts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = f64::INFINITY;
        for (mut value, mut u) in starts.into_iter().take(STARTS) {
            // Random pattern search on the sphere: try random steps of the current
            // length, halve it when none improves.
            let mut step = 0.3;
            while step > 1e-8 {
                let mut improved = false;
                for _ in 0..16 {
                    let d = random_unit6(rng);
                    let mut v = u;
                    for (x, y) in v.iter_mut().zip(&d) {
                        *x += step * y;
                    }
                    let hv = h(&v);
                    if hv < value {
                        let n = dot6(&v, &v).sqrt();
                        u = v.map(|x| x / n);
                        value = hv;
                        improved = true;
                    }
                }
                if !improved {
                    step *= 0.5;
                }
            }
            assert!(
                value >= epsilon - tol,
                "refined h(u) = {value} < ε = {epsilon}"
            );
            best = best.min(value);
            // Exact facet through the six wrenches most active at u (if they are
            // independent and the hyperplane supports every wrench).
            let mut order: Vec<usize> = (0..wrenches.len()).collect();
            order.sort_by(|&i, &j| dot6(&u, &wrenches[j]).total_cmp(&dot6(&u, &wrenches[i])));
            let top: Vec<[f64; 6]> = order.iter().take(12).map(|&i| wrenches[i]).collect();
            let mut idx = [0, 1, 2, 3, 4, 5];
            loop {
                if let Some(a) = solve6(idx.map(|i| top[i]), [1.0; 6]) {
                    if wrenches.iter().all(|w| dot6(&a, w) <= 1.0 + tol) {
                        let distance = 1.0 / dot6(&a, &a).sqrt();
                        assert!(
                            distance >= epsilon - tol,
                            "facet at {distance} < ε {epsilon}"
                        );
                        best = best.min(distance);
                    }
                }
                if !next_combination(&mut idx, top.len()) {
                    break;
                }
            }
        }
        best
    }

    // ------------------------------------------------------------- invariance

    /// Random grasps: translating contacts and centre together changes nothing, and
    /// rotating them (with each friction pyramid rotated along, i.e. tangents R t1,
    /// R t2) rotates the wrench set by diag(R, R), which preserves volume and ε.
    #[test]
    fn rigid_motion_invariance() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let opts = GwsOptions::default();
        for trial in 0..4 {
            let center = [0.3, -0.2, 0.1];
            let contacts = random_grasp(&mut rng, 5, center);
            let base = grasp_wrench_space(&contacts, center, &opts).expect("ok");
            assert!(base.volume > 0.0, "trial {trial}: {base:?}");

            let axis = random_unit(&mut rng) * rng.gen_range(0.1..3.0);
            let rot = Rotation3::from_scaled_axis(axis);
            let shift = Vector3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let move_point = |p: [f64; 3]| -> [f64; 3] { (rot * Vector3::from(p) + shift).into() };
            let moved: Vec<GraspContact> = contacts
                .iter()
                .map(|c| {
                    contact(
                        move_point(c.position),
                        (rot * Vector3::from(c.normal)).into(),
                    )
                })
                .collect();
            let moved_center = move_point(center);
            let originals: Vec<Vector3<f64>> = contacts
                .iter()
                .map(|c| unit_vector(c.normal).expect("non-zero"))
                .collect();
            let (wrenches, rho) = wrenches_with_tangents(&moved, moved_center, &opts, |i, _| {
                let (t1, t2) = tangent_basis(&originals[i]);
                (rot * t1, rot * t2)
            })
            .expect("ok");
            let (rotated, volume) = result_from_wrenches(
                &wrenches,
                moved.len(),
                rho,
                GwsConvention::FerrariCanny,
                Quantities::All,
            )
            .expect("ok");
            let rotated = rotated.with_volume(volume.expect("asked for"));
            assert!(
                close(rotated.volume, base.volume, 1e-9),
                "{rotated:?} vs {base:?}"
            );
            assert!(
                close(rotated.epsilon, base.epsilon, 1e-9),
                "{rotated:?} vs {base:?}"
            );
            assert_eq!(rotated.force_closure, base.force_closure);
            assert!(close(rotated.torque_scale, base.torque_scale, 1e-12));

            // Translation only, through the public API.
            let shifted: Vec<GraspContact> = contacts
                .iter()
                .map(|c| {
                    let p = Vector3::from(c.position) + shift;
                    contact(p.into(), c.normal)
                })
                .collect();
            let shifted_center: [f64; 3] = (Vector3::from(center) + shift).into();
            let translated = grasp_wrench_space(&shifted, shifted_center, &opts).expect("ok");
            assert!(close(translated.volume, base.volume, 1e-9));
            assert!(close(translated.epsilon, base.epsilon, 1e-9));
            assert_eq!(translated.force_closure, base.force_closure);

            // The rotated wrenches are exactly diag(R, R) times the originals.
            let original = primitive_wrenches(&contacts, center, &opts).expect("ok");
            for (a, b) in original.iter().zip(&wrenches) {
                let f = rot * Vector3::new(a[0], a[1], a[2]);
                let t = rot * Vector3::new(a[3], a[4], a[5]);
                let expected = Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z);
                assert!((expected - Vector6::from(*b)).amax() < 1e-12);
            }
        }
    }

    // ------------------------------------------------------------ brute force

    /// Small random grasps (4 contacts × 4 edges = 16 wrenches, 8008 subsets of
    /// six): ε and force closure agree with the brute-force facet enumeration.
    #[test]
    fn brute_force_agreement_small_grasps() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let opts = GwsOptions {
            mu: 0.65,
            edges: 4,
            ..GwsOptions::default()
        };
        let (mut closures, mut non_closures) = (0, 0);
        for _ in 0..40 {
            if closures >= 3 && non_closures >= 1 {
                break;
            }
            let contacts = random_grasp(&mut rng, 4, [0.0; 3]);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            let (inner, outside) = brute_force_facets(&w);
            let brute_closure = !outside && !inner.is_empty();
            assert_eq!(r.force_closure, brute_closure, "{r:?}");
            if r.force_closure {
                closures += 1;
                let brute = brute_force_epsilon(&inner);
                assert!(close(r.epsilon, brute, 1e-9), "{} vs {brute}", r.epsilon);
            } else {
                assert_eq!(r.epsilon, 0.0);
                non_closures += 1;
            }
        }
        assert!(
            closures >= 3 && non_closures >= 1,
            "{closures} {non_closures}"
        );
    }

    /// Grasps of four kinds for the property tests, by `kind % 4`: [`random_grasp`];
    /// the same squashed to within 1e-7 of the plane z = 0 (normals nearly in it);
    /// contacts on the faces of a cube with axis-aligned normals (exactly coplanar
    /// wrenches); pairs of contacts `gap` apart with nearly equal normals (nearly
    /// repeated wrenches). These are where merged facets go wrong.
    fn property_grasp(rng: &mut ChaCha8Rng, kind: usize, k: usize, gap: f64) -> Vec<GraspContact> {
        match kind % 4 {
            0 => random_grasp(rng, k, [0.0; 3]),
            1 => (0..k)
                .map(|_| {
                    let mut d = random_unit(rng);
                    let mut t = random_unit(rng);
                    d.z *= 1e-7;
                    t.z *= 1e-7;
                    let d = d.normalize();
                    contact((d * 0.05).into(), (-d + t * 0.4).into())
                })
                .collect(),
            2 => (0..k)
                .map(|_| {
                    let axis = rng.gen_range(0..3);
                    let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                    let mut p = [0.0; 3].map(|_| rng.gen_range(-0.015..0.015));
                    p[axis] = 0.02 * sign;
                    let mut n = [0.0; 3];
                    n[axis] = -sign;
                    contact(p, n)
                })
                .collect(),
            _ => {
                let mut out: Vec<GraspContact> = Vec::new();
                for c in 0..k {
                    if c % 2 == 1 {
                        let prev = out[c - 1];
                        let p = Vector3::from(prev.position) + random_unit(rng) * gap;
                        let n = Vector3::from(prev.normal) + random_unit(rng) * 1e-6;
                        out.push(contact(p.into(), n.into()));
                    } else {
                        out.extend(random_grasp(rng, 1, [0.0; 3]));
                    }
                }
                out
            }
        }
    }

    /// (a) ε ≤ h(u) (to within the coplanarity tolerance τ = 1e-11 × the largest wrench
    /// coordinate, by which ε may exceed the exact minimum) for 1000 random unit u, and
    /// (b) ε = h(u*) exactly for the reported facet normal u*, on grasps of all four
    /// [`property_grasp`] kinds, 4–12 contacts, 8 and 16 edges; ε-only agrees.
    #[test]
    fn epsilon_is_the_support_of_its_facet_and_below_every_other() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut closures = [0; 4];
        for trial in 0..32 {
            let kind = trial % 4;
            let opts = GwsOptions {
                edges: if trial % 8 < 4 { 8 } else { 16 },
                ..GwsOptions::default()
            };
            let k = rng.gen_range(4..=12);
            let contacts = property_grasp(&mut rng, kind, k, 5e-9);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            let e = grasp_epsilon(&contacts, [0.0; 3], &opts).expect("ok");
            assert_eq!((e.epsilon, e.force_closure), (r.epsilon, r.force_closure));
            assert_eq!(e.epsilon_direction, r.epsilon_direction);
            let Some(u) = r.epsilon_direction else {
                assert!(!r.force_closure && r.epsilon == 0.0, "{r:?}");
                continue;
            };
            assert!(r.force_closure);
            closures[kind] += 1;
            assert!((dot6(&u, &u) - 1.0).abs() < 1e-12);
            assert_eq!(support(&w, &u), r.epsilon, "trial {trial}");
            let tau = 1e-11 * w.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
            for _ in 0..1000 {
                let v = random_unit6(&mut rng);
                let h = support(&w, &v);
                assert!(
                    h >= r.epsilon - tau,
                    "trial {trial}: h = {h} < ε = {}",
                    r.epsilon
                );
            }
        }
        assert!(closures.iter().all(|&c| c >= 2), "{closures:?}");
    }

    /// (c) ε and force closure against the brute-force minimum over all facets (every
    /// 6-subset of the wrenches whose hyperplane supports them all) on small grasps
    /// (4 or 5 contacts × 4 edges) of all four [`property_grasp`] kinds. The clustered
    /// contacts are 5 µm apart here: at 5 nm the facets that matter are spanned by
    /// wrenches 1e-7 apart, below the brute force's own tolerances (1e-12 pivots,
    /// 1e-9 support), which then misses them (it reported ε = 3.4e-4 for a grasp whose
    /// exact support along the reported normal is 7.9e-9).
    #[test]
    fn brute_force_agreement_near_degenerate_grasps() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let opts = GwsOptions {
            mu: 0.8,
            edges: 4,
            ..GwsOptions::default()
        };
        let mut closures = [0; 4];
        for trial in 0..48 {
            let kind = trial % 4;
            let contacts = property_grasp(&mut rng, kind, 4 + trial % 2, 5e-6);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            if r.note.is_some() {
                continue;
            }
            let (inner, outside) = brute_force_facets(&w);
            let brute_closure = !outside && !inner.is_empty();
            if !r.force_closure {
                // The certificate: a unit u whose exact support is ≤ 0 (to rounding),
                // i.e. a supporting hyperplane with the origin on or outside it.
                let m = measure(&w, Quantities::EpsilonOnly).expect("full rank");
                let h = support(&w, &m.closest.direction);
                assert!(h <= 1e-9, "trial {trial}: h(u*) = {h}");
                // The brute force writes facets as a·x = 1 and so cannot see one through
                // the origin (ε = 0 exactly, as on box grasps); it then claims closure.
                assert!(!brute_closure || h.abs() <= 1e-9, "trial {trial}: {r:?}");
                continue;
            }
            assert!(brute_closure, "trial {trial}: {r:?}");
            {
                closures[kind] += 1;
                let brute = brute_force_epsilon(&inner);
                assert!(
                    close(r.epsilon, brute, 1e-8),
                    "trial {trial}: {} vs {brute}",
                    r.epsilon
                );
            }
        }
        assert!(
            closures.iter().filter(|&&c| c >= 1).count() >= 3,
            "{closures:?}"
        );
    }

    /// The volume of a small force-closure grasp (4 contacts × 3 edges = 12
    /// wrenches) against a Monte-Carlo estimate built on the brute-force facets
    /// `a·x ≤ 1` alone. The hull is star-shaped about the origin with radial
    /// function r(u) = 1 / max_a a·u, so its volume is (|S^5| / 6) E[r(u)^6] over
    /// uniform unit u, |S^5| = π^3. The estimate is taken after whitening (y = L^-1 x,
    /// L L^T the second-moment matrix of the wrenches; facets become L^T a and the
    /// volume scales by |det L|), which keeps r(u) even and the variance low
    /// (relative standard error about 1% at 40 000 directions).
    #[test]
    fn volume_matches_monte_carlo() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let opts = GwsOptions {
            edges: 3,
            ..GwsOptions::default()
        };
        let (w, r) = loop {
            let contacts = random_grasp(&mut rng, 4, [0.0; 3]);
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            if r.force_closure {
                break (
                    primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok"),
                    r,
                );
            }
        };
        let (inner, outside) = brute_force_facets(&w);
        assert!(!outside && !inner.is_empty());

        let mut moments = Matrix6::<f64>::zeros();
        for p in &w {
            let v = Vector6::from(*p);
            moments += v * v.transpose();
        }
        let l = (moments / w.len() as f64)
            .cholesky()
            .expect("full rank")
            .l();
        let facets: Vec<[f64; 6]> = inner
            .iter()
            .map(|a| (l.transpose() * Vector6::from(*a)).into())
            .collect();
        let samples = 40_000;
        let mut sum = 0.0;
        for _ in 0..samples {
            let u = random_unit6(&mut rng);
            let gauge = facets
                .iter()
                .map(|a| dot6(a, &u))
                .fold(f64::NEG_INFINITY, f64::max);
            sum += gauge.powi(-6);
        }
        let sphere = std::f64::consts::PI.powi(3);
        let estimate = sphere / 6.0 * sum / samples as f64 * l.determinant().abs();
        assert!(
            close(r.volume, estimate, 0.04),
            "{} vs {estimate}",
            r.volume
        );
    }

    /// A 12-contact grasp (96 wrenches): every Qhull facet is a supporting
    /// hyperplane of the wrenches (h(a) = -offset), the signed ε is the smallest
    /// facet distance, and the support function over sampled directions never goes
    /// below ε and comes down to it.
    #[test]
    fn brute_force_support_function_large_grasp() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let contacts = random_grasp(&mut rng, 12, [0.0; 3]);
        let opts = GwsOptions::default();
        let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
        assert_eq!(w.len(), 96);
        let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
        assert!(r.force_closure, "{r:?}");
        let mut hull = Hull::new(w.clone(), Tolerances::default(), true).expect("hull");
        hull.complete().expect("complete");
        for id in hull.live_facets() {
            let f = hull.facet(id);
            assert!((dot6(&f.normal, &f.normal) - 1.0).abs() < 1e-12);
            assert!((support(&w, &f.normal) - f.offset).abs() < 1e-9, "{f:?}");
        }
        let found = sampled_min_support(&w, &mut rng, 3000, r.epsilon);
        assert!(close(found, r.epsilon, 1e-9), "{found} vs {}", r.epsilon);
    }

    // -------------------------------------------------------------- degenerate

    #[test]
    fn no_and_one_contact_give_a_note() {
        let opts = GwsOptions::default();
        let r = grasp_wrench_space(&[], [0.0; 3], &opts).expect("ok");
        assert_eq!((r.volume, r.epsilon, r.force_closure), (0.0, 0.0, false));
        assert_eq!(r.torque_scale, 1.0);
        assert!(r.note.is_some());
        let one = [contact([0.1, 0.0, 0.0], [-1.0, 0.0, 0.0])];
        let r = grasp_wrench_space(&one, [0.0; 3], &opts).expect("ok");
        assert_eq!((r.volume, r.epsilon, r.force_closure), (0.0, 0.0, false));
        assert!(r.note.as_deref().unwrap_or("").contains("at least two"));
        assert_eq!(r.wrenches, 8);
    }

    /// Frictionless contacts in the plane z = 0 with in-plane normals: f_z = 0 and
    /// τ_x = τ_y = 0 for every wrench, so the wrenches live in the 3-D space
    /// (f_x, f_y, τ_z); the normals' tilts from the radial direction differ, so
    /// τ_z varies and the affine rank is exactly 3.
    #[test]
    fn coplanar_frictionless_contacts_are_flat() {
        let contacts: Vec<GraspContact> = (0..8)
            .map(|k| {
                let a = k as f64 * 0.7;
                contact(
                    [a.cos(), a.sin(), 0.0],
                    [
                        -(a + 0.1 * k as f64).cos(),
                        -(a + 0.1 * k as f64).sin(),
                        0.0,
                    ],
                )
            })
            .collect();
        let opts = GwsOptions {
            mu: 0.0,
            ..GwsOptions::default()
        };
        let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
        assert_eq!((r.volume, r.epsilon, r.force_closure), (0.0, 0.0, false));
        assert!(
            r.note.as_deref().unwrap_or("").contains("span only 3"),
            "{r:?}"
        );
    }

    /// Points that pass the rank check but are flat to within 1e-8 in one
    /// direction, and an all-contacts-at-the-centre grasp: no panic, and either a
    /// degenerate note or a (tiny) valid hull.
    #[test]
    fn nearly_flat_input_never_panics() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut points: Vec<[f64; 6]> = (0..30)
            .map(|_| [0; 6].map(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        for p in &mut points {
            p[5] *= 1e-8;
        }
        match hull_metrics(&points) {
            Ok(h) => assert!(h.volume >= 0.0 && h.volume < 1e-6),
            Err(MeasureFailure::Degenerate(_)) => {}
            Err(e) => panic!("unexpected {e:?}"),
        }
        let at_centre = [
            contact([0.0; 3], [1.0, 0.0, 0.0]),
            contact([0.0; 3], [0.0, 1.0, 0.0]),
            contact([0.0; 3], [0.0, 0.0, 1.0]),
        ];
        let r = grasp_wrench_space(&at_centre, [0.0; 3], &GwsOptions::default()).expect("ok");
        assert!(!r.force_closure && r.note.is_some());
        assert_eq!(r.torque_scale, 1.0);
    }

    /// Against Qhull's merged facets on random 12-contact grasps: the volumes agree,
    /// and ε is never above the exact support of any merged facet's normal (each is a
    /// unit direction, so h(u) ≥ ε); Qhull's own offsets, which the GWS used to report,
    /// are not supporting distances and may fall below ε.
    #[test]
    fn qhull_merged_facets_bound_epsilon_from_above() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let opts = GwsOptions::default();
        for _ in 0..6 {
            let contacts = random_grasp(&mut rng, 12, [0.0; 3]);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let r = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
            assert!(r.force_closure, "{r:?}");
            let qhull = run_qhull(&w).expect("qhull");
            assert!(
                close(r.volume, qhull.volume, 1e-9),
                "{} vs {}",
                r.volume,
                qhull.volume
            );
            let best = qhull
                .facets
                .iter()
                .map(|f| support(&w, &f.normal))
                .fold(f64::INFINITY, f64::min);
            assert!(r.epsilon <= best + 1e-12, "{} vs {best}", r.epsilon);
        }
    }

    /// Qhull's own failures (called without the rank guard) come back as
    /// degenerate-geometry notes carrying Qhull's message, not panics or prints:
    /// flat input ("initial simplex is flat", qh_ERRsingular) and too few points
    /// (qh_ERRinput).
    #[test]
    fn qhull_failures_are_caught() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut flat: Vec<[f64; 6]> = (0..40)
            .map(|_| [0; 6].map(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        for p in &mut flat {
            p[5] = 0.0;
        }
        match run_qhull(&flat) {
            Err(HullFailure::Degenerate(why)) => assert!(why.contains("QH6154"), "{why}"),
            other => panic!("unexpected {other:?}"),
        }
        match run_qhull(&flat[..3]) {
            Err(HullFailure::Degenerate(why)) => assert!(why.contains("QH6214"), "{why}"),
            other => panic!("unexpected {other:?}"),
        }
        // With the guard, the flat set never reaches Qhull.
        match hull_metrics(&flat) {
            Err(MeasureFailure::Degenerate(why)) => assert!(why.contains("span only 5"), "{why}"),
            other => panic!("unexpected {other:?}"),
        }
        let nan = [[f64::NAN; 6]; 8];
        assert!(matches!(hull_metrics(&nan), Err(MeasureFailure::Hull(_))));
    }

    #[test]
    fn invalid_contacts_are_errors_naming_the_contact() {
        let opts = GwsOptions::default();
        let good = contact([0.1, 0.0, 0.0], [-1.0, 0.0, 0.0]);
        let cases = [
            (
                contact([0.0, 0.1, 0.0], [0.0; 3]),
                ContactProblem::ZeroNormal,
            ),
            (
                contact([0.0, 0.1, 0.0], [0.0, f64::NAN, 0.0]),
                ContactProblem::NonFiniteNormal,
            ),
            (
                contact([f64::NAN, 0.1, 0.0], [0.0, -1.0, 0.0]),
                ContactProblem::NonFinitePosition,
            ),
            (
                contact([0.0, f64::INFINITY, 0.0], [0.0, -1.0, 0.0]),
                ContactProblem::NonFinitePosition,
            ),
            (
                contact([1e300, 1e300, 0.0], [0.0, -1.0, 0.0]),
                ContactProblem::TorqueOverflow,
            ),
        ];
        for (bad, problem) in cases {
            let err = grasp_wrench_space(&[good, bad], [0.0; 3], &opts).expect_err("bad contact");
            match &err {
                GwsError::InvalidContact {
                    index: 1,
                    problem: p,
                } => assert_eq!(*p, problem),
                other => panic!("unexpected {other:?}"),
            }
            assert!(err.to_string().starts_with("contact 1: "), "{err}");
        }
        let err = grasp_wrench_space(&[good], [f64::NAN, 0.0, 0.0], &opts).expect_err("centre");
        assert!(matches!(err, GwsError::InvalidCenter(_)));
        // A huge but finite normal is fine (normalised after scaling).
        let huge = contact([0.0, 0.1, 0.0], [0.0, -1e300, 1e300]);
        let frictionless = GwsOptions {
            mu: 0.0,
            ..GwsOptions::default()
        };
        let w = primitive_wrenches(&[huge], [0.0; 3], &frictionless).expect("ok");
        assert!((w[0][1] + std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
        assert!((w[0][2] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
    }

    #[test]
    fn options_are_validated() {
        let contacts = cube_face_grasp();
        let bad = [
            GwsOptions {
                mu: -0.1,
                ..GwsOptions::default()
            },
            GwsOptions {
                mu: f64::NAN,
                ..GwsOptions::default()
            },
            GwsOptions {
                edges: 2,
                ..GwsOptions::default()
            },
            GwsOptions {
                edges: MAX_EDGES + 1,
                ..GwsOptions::default()
            },
            GwsOptions {
                torque_scale: Some(0.0),
                ..GwsOptions::default()
            },
            GwsOptions {
                torque_scale: Some(f64::INFINITY),
                ..GwsOptions::default()
            },
        ];
        for opts in bad {
            assert!(opts.validate().is_err(), "{opts:?}");
            let err = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect_err("invalid");
            assert!(matches!(err, GwsError::InvalidOption { .. }), "{err}");
        }
        assert!(GwsOptions::default().validate().is_ok());
    }

    /// Torque scale: halving ρ doubles every torque coordinate, so the volume (3
    /// torque axes) grows by 2^3 exactly; the default ρ is the largest lever arm.
    #[test]
    fn torque_scale_scales_the_torque_axes() {
        let contacts = cube_face_grasp();
        let base = grasp_wrench_space(&contacts, [0.0; 3], &GwsOptions::default()).expect("ok");
        let opts = GwsOptions {
            torque_scale: Some(0.5),
            ..GwsOptions::default()
        };
        let halved = grasp_wrench_space(&contacts, [0.0; 3], &opts).expect("ok");
        assert_eq!(halved.torque_scale, 0.5);
        assert!(close(halved.volume, 8.0 * base.volume, 1e-9));

        // The default ρ is the largest centre-to-contact distance (here 0.3, about
        // the centre (0.1, 0, 0)), and divides every torque.
        let contacts = [
            contact([0.2, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            contact([-0.2, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ];
        let frictionless = GwsOptions {
            mu: 0.0,
            edges: 3,
            ..GwsOptions::default()
        };
        let r = grasp_wrench_space(&contacts, [0.1, 0.0, 0.0], &frictionless).expect("ok");
        assert!(close(r.torque_scale, 0.3, 1e-15), "{r:?}");
        let tilted = [contact([0.2, 0.0, 0.0], [0.0, -1.0, 0.0])];
        let w = primitive_wrenches(&tilted, [0.1, 0.0, 0.0], &frictionless).expect("ok");
        // (p - c) × f / ρ = (0.1 e_x × -e_y) / 0.1 = -e_z.
        assert!((w[0][5] + 1.0).abs() < 1e-15, "{:?}", w[0]);
    }

    // -------------------------------------------------------------------- JSON

    #[test]
    fn contacts_file_round_trip_and_override() {
        let text = r#"{
            "center": [0.0, 0.0, 0.0],
            "torque_scale": 2.0,
            "contacts": [
                {"position": [1.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
                {"position": [-1.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
                {"position": [0.0, 1.0, 0.0], "normal": [0.0, -1.0, 0.0]},
                {"position": [0.0, -1.0, 0.0], "normal": [0.0, 1.0, 0.0]},
                {"position": [0.0, 0.0, 1.0], "normal": [0.0, 0.0, -1.0]},
                {"position": [0.0, 0.0, -1.0], "normal": [0.0, 0.0, 1.0]}
            ]
        }"#;
        let grasp = GraspContacts::from_json_str(text).expect("parse");
        assert_eq!(grasp.contacts, cube_face_grasp());
        assert_eq!(grasp.torque_scale, Some(2.0));
        let back = serde_json::to_string(&grasp).expect("serialise");
        assert_eq!(GraspContacts::from_json_str(&back).expect("reparse"), grasp);

        // The file's ρ = 2 wins over the options' ρ = 0.5.
        let opts = GwsOptions {
            torque_scale: Some(0.5),
            ..GwsOptions::default()
        };
        let r = grasp.evaluate(&opts).expect("ok");
        assert_eq!(r.torque_scale, 2.0);
        let direct = grasp_wrench_space(
            &grasp.contacts,
            grasp.center,
            &GwsOptions {
                torque_scale: Some(2.0),
                ..GwsOptions::default()
            },
        )
        .expect("ok");
        assert_eq!(r, direct);

        // Without one in the file, the options' ρ is used; the field is optional.
        let mut no_rho = grasp.clone();
        no_rho.torque_scale = None;
        let text = serde_json::to_string(&no_rho).expect("serialise");
        assert!(!text.contains("torque_scale"));
        assert_eq!(GraspContacts::from_json_str(&text).expect("parse"), no_rho);
        assert_eq!(no_rho.evaluate(&opts).expect("ok").torque_scale, 0.5);
    }

    #[test]
    fn malformed_contacts_file_errors() {
        let missing_bracket = "{\n  \"center\": [0, 0, 0],\n  \"contacts\": [\n";
        let err = GraspContacts::from_json_str(missing_bracket).expect_err("malformed");
        assert!(matches!(err, GwsError::Parse(_)));
        let message = err.to_string();
        assert!(message.contains("line 4"), "{message}");
        assert!(
            message.starts_with("malformed contacts file: "),
            "{message}"
        );

        let unknown = r#"{"center": [0,0,0], "contacts": [], "centre": [0,0,0]}"#;
        let err = GraspContacts::from_json_str(unknown).expect_err("unknown field");
        assert!(err.to_string().contains("unknown field `centre`"), "{err}");

        let short = r#"{"center": [0,0], "contacts": []}"#;
        assert!(GraspContacts::from_json_str(short).is_err());
        let no_normal = r#"{"center": [0,0,0], "contacts": [{"position": [0,0,0]}]}"#;
        let err = GraspContacts::from_json_str(no_normal).expect_err("missing normal");
        assert!(err.to_string().contains("missing field `normal`"), "{err}");
    }

    #[test]
    fn options_and_result_serde() {
        let opts: GwsOptions = serde_json::from_str(r#"{"mu": 0.3}"#).expect("partial");
        assert_eq!(
            opts,
            GwsOptions {
                mu: 0.3,
                ..GwsOptions::default()
            }
        );
        assert!(serde_json::from_str::<GwsOptions>(r#"{"friction": 0.3}"#).is_err());
        let defaults: GwsOptions = serde_json::from_str("{}").expect("empty");
        assert_eq!(defaults, GwsOptions::default());
        assert_eq!(
            (defaults.mu, defaults.edges, defaults.torque_scale),
            (0.5, 8, None)
        );

        let r =
            grasp_wrench_space(&cube_face_grasp(), [0.0; 3], &GwsOptions::default()).expect("ok");
        let value = serde_json::to_value(&r).expect("serialise");
        for key in [
            "volume",
            "epsilon",
            "force_closure",
            "contacts",
            "wrenches",
            "torque_scale",
            "note",
        ] {
            assert!(value.get(key).is_some(), "missing {key} in {value}");
        }
        let back: GwsResult = serde_json::from_value(value).expect("deserialise");
        assert_eq!(back, r);
    }

    // ------------------------------------------- ε from the hull's centroid (Simox)

    fn simox() -> GwsOptions {
        GwsOptions {
            convention: GwsConvention::Simox,
            ..GwsOptions::default()
        }
    }

    /// The centroid distance of a point set's hull, from [`measure`].
    fn centroid_epsilon(points: &[[f64; 6]]) -> f64 {
        measure(points, Quantities::All)
            .expect("hull")
            .centroid
            .expect("complete hull")
            .0
    }

    /// A hypercube of side 2 is at distance 1 from its centre wherever it sits, the
    /// origin inside or not; the cross-polytope (±e_i) at 1/√6.
    #[test]
    fn simox_epsilon_of_known_polytopes() {
        for (lo, hi) in [(-1.0, 1.0), (2.0, 4.0), (-7.5, -5.5)] {
            let e = centroid_epsilon(&hypercube(lo, hi));
            assert!(close(e, 1.0, 1e-12), "[{lo}, {hi}]^6: {e}");
        }
        let mut cross: Vec<[f64; 6]> = Vec::new();
        for i in 0..6 {
            for sign in [1.0, -1.0] {
                let mut p = [3.0, -1.0, 0.5, 0.0, 2.0, 1.0];
                p[i] += sign;
                cross.push(p);
            }
        }
        let e = centroid_epsilon(&cross);
        assert!(close(e, 1.0 / 6f64.sqrt(), 1e-12), "{e}");
    }

    /// Golden values from the independent numpy/scipy (Qhull) reference
    /// `scripts/gws-conventions.py` (its `TEST_GRASP`, four contacts on a 3 cm cylinder,
    /// not in force closure at μ = 0.5): ε from the hull's centroid 0.0710797 at μ 0.5
    /// and 0.2166041 at μ 1.4; the volume and force closure do not depend on the
    /// convention. The cube-face grasp is symmetric about the origin, so both
    /// conventions give 1/√6 there.
    #[test]
    fn simox_epsilon_matches_the_scipy_reference() {
        let grasp = GraspContacts::from_json_str(include_str!(
            "../../../scripts/gws-conventions-example.json"
        ))
        .expect("example parses");
        for (mu, want_eps, want_fc) in [
            (0.5, 0.07107967193890757, false),
            (1.4, 0.21660411259397028, true),
        ] {
            let fc = grasp
                .evaluate(&GwsOptions {
                    mu,
                    ..GwsOptions::default()
                })
                .expect("ok");
            let sx = grasp.evaluate(&GwsOptions { mu, ..simox() }).expect("ok");
            assert!(close(sx.epsilon, want_eps, 1e-9), "μ {mu}: {}", sx.epsilon);
            assert_eq!((sx.force_closure, fc.force_closure), (want_fc, want_fc));
            assert_eq!(sx.volume, fc.volume);
            assert_eq!(sx.convention, GwsConvention::Simox);
            assert_eq!(fc.convention, GwsConvention::FerrariCanny);
            // ε-only gives the same ε under both conventions, without the volume.
            let only = grasp
                .evaluate_epsilon(&GwsOptions { mu, ..simox() })
                .expect("ok");
            assert_eq!(only.epsilon, sx.epsilon);
            // The reported direction is a facet normal whose support, less its value
            // at the centroid, is ε; the centroid is not the origin here.
            let u = sx.epsilon_direction.expect("direction");
            assert!(close(dot6(&u, &u), 1.0, 1e-12));
        }
        let cube = cube_face_grasp();
        let a = grasp_wrench_space(&cube, [0.0; 3], &GwsOptions::default()).expect("ok");
        let b = grasp_wrench_space(&cube, [0.0; 3], &simox()).expect("ok");
        assert!(close(a.epsilon, 1.0 / 6f64.sqrt(), 1e-9), "{}", a.epsilon);
        assert!(
            close(b.epsilon, a.epsilon, 1e-9),
            "{} {}",
            b.epsilon,
            a.epsilon
        );
    }

    /// Moving every wrench by the same vector moves the centroid with it: the Simox ε
    /// does not change, while the origin's ε does. Brute force on small grasps: the
    /// centroid of the points on a supporting hyperplane through six of them, and the
    /// smallest distance from it to such a hyperplane.
    #[test]
    fn simox_epsilon_is_translation_invariant_and_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let opts = GwsOptions {
            mu: 0.65,
            edges: 4,
            ..GwsOptions::default()
        };
        for _ in 0..4 {
            let contacts = random_grasp(&mut rng, 4, [0.0; 3]);
            let w = primitive_wrenches(&contacts, [0.0; 3], &opts).expect("ok");
            let e = centroid_epsilon(&w);
            let shift = random_unit6(&mut rng).map(|x| 0.7 * x);
            let moved: Vec<[f64; 6]> = w
                .iter()
                .map(|p| std::array::from_fn(|i| p[i] + shift[i]))
                .collect();
            let e_moved = centroid_epsilon(&moved);
            assert!(close(e, e_moved, 1e-9), "{e} vs {e_moved}");

            // Brute force over every 6-subset: its hyperplane through the six points
            // (normal from a 6×6 solve of u·(p_k − p_0) = 0 with u_j = 1 for a pivot).
            let mut planes: Vec<([f64; 6], f64)> = Vec::new();
            let mut on_facet = vec![false; w.len()];
            let mut idx = [0, 1, 2, 3, 4, 5];
            loop {
                let p0 = w[idx[0]];
                let d: Vec<[f64; 6]> = idx[1..]
                    .iter()
                    .map(|&k| std::array::from_fn(|i| w[k][i] - p0[i]))
                    .collect();
                // A zero sixth row makes the SVD square: the right singular vector of
                // the zero singular value spans the null space of the five differences.
                let m = nalgebra::Matrix6::from_fn(|r, c| if r < 5 { d[r][c] } else { 0.0 });
                let svd = m.svd(false, true);
                let vt = svd.v_t.expect("v_t");
                let mut order: Vec<usize> = (0..6).collect();
                let sv = svd.singular_values;
                order.sort_by(|&a, &b| sv[a].total_cmp(&sv[b]));
                if sv[order[1]] > 1e-9 * sv[order[5]] {
                    let u: [f64; 6] = std::array::from_fn(|i| vt[(order[0], i)]);
                    let b = dot6(&u, &p0);
                    let dots: Vec<f64> = w.iter().map(|p| dot6(&u, p) - b).collect();
                    let scale = 1e-9;
                    let sign = if dots.iter().all(|&x| x <= scale) {
                        Some(1.0)
                    } else if dots.iter().all(|&x| x >= -scale) {
                        Some(-1.0)
                    } else {
                        None
                    };
                    if let Some(sg) = sign {
                        planes.push((u.map(|x| sg * x), sg * b));
                        for (k, x) in dots.iter().enumerate() {
                            if x.abs() <= scale {
                                on_facet[k] = true;
                            }
                        }
                    }
                }
                if !next_combination(&mut idx, w.len()) {
                    break;
                }
            }
            let n = on_facet.iter().filter(|&&v| v).count() as f64;
            let mut c = [0.0; 6];
            for (p, _) in w.iter().zip(&on_facet).filter(|(_, &v)| v) {
                for i in 0..6 {
                    c[i] += p[i] / n;
                }
            }
            let brute = planes
                .iter()
                .map(|(u, b)| b - dot6(u, &c))
                .fold(f64::INFINITY, f64::min);
            assert!(close(e, brute, 1e-7), "{e} vs brute force {brute}");
        }
    }

    #[test]
    fn convention_names_round_trip() {
        for c in [GwsConvention::FerrariCanny, GwsConvention::Simox] {
            assert_eq!(c.name().parse::<GwsConvention>().expect("parses"), c);
            let json = serde_json::to_string(&c).expect("serialise");
            assert_eq!(json, format!("\"{}\"", c.name()));
        }
        let err = "graspit".parse::<GwsConvention>().expect_err("unknown");
        assert!(err.to_string().contains("ferrari-canny or simox"), "{err}");
        let opts: GwsOptions = serde_json::from_str(r#"{"convention": "simox"}"#).expect("ok");
        assert_eq!(opts, simox());
    }
}
