//! The GWS figures of a set of primitive wrenches: a rank check, then the ε search of
//! [`super::epsilon`] (always) and the complete hull of [`super::hull`] with its volume
//! (when asked). When a hull update fails its consistency checks on nearly degenerate
//! input, the hull is rebuilt on jogged copies of the points (see [`JOGGLES`]); the ε
//! reported is still the exact support of the original points.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::epsilon::{closest_facet, support, ClosestFacet};
use super::hull::{dot, scale_of, Hull, HullError, Point, Tolerances, DIM};

/// Singular values of the centred wrench matrix below this fraction of the largest
/// one count as zero in the rank check.
pub(crate) const RANK_RTOL: f64 = 1e-9;

/// Relative sizes (fractions of the largest absolute coordinate) of the deterministic
/// perturbations tried in turn when a hull update fails its checks: none first, then
/// 1e-10, 1e-8 and 1e-6 (each coordinate moved by a uniform amount up to that). The
/// volume moves by about the same relative amount. The ε reported is the exact support
/// of the original wrenches along the facet normal found, so it stays an upper bound of
/// the true ε, within about the joggle of it. On the test grasps only contacts a few
/// nanometres apart with normals 1e-6 apart have needed more than no joggle.
pub(crate) const JOGGLES: [f64; 4] = [0.0, 1e-10, 1e-8, 1e-6];

/// Seed of the jogging perturbation (fixed: results are deterministic).
const JOGGLE_SEED: u64 = 0x6577_7331;

/// What to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quantities {
    /// Volume and ε (the complete hull).
    #[default]
    All,
    /// ε and force closure only (no complete hull: much faster).
    EpsilonOnly,
}

/// The measured figures of a full-rank wrench set.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Measured {
    /// Volume of the hull, when asked for.
    pub volume: Option<f64>,
    /// The closest supporting facet (ε and its certificate).
    pub closest: ClosestFacet,
    /// Largest absolute coordinate of the wrenches (the scale of the tolerances).
    pub scale: f64,
    /// Coplanarity tolerance τ used (absolute): ε is within τ of the exact minimum.
    pub tolerance: f64,
    /// Relative joggle the ε search ran on (0 for the points as given; the reported ε
    /// is the support of the points as given in any case).
    pub joggle: f64,
    /// Relative joggle of the complete hull the volume comes from, when asked.
    pub volume_joggle: Option<f64>,
    /// How far outside the complete hull (relative to `scale`) the furthest wrench was
    /// that it dropped because it could not be inserted consistently (0 for none; at
    /// most [`super::hull::Tolerances::skip`]).
    pub volume_skipped: f64,
    /// Facets of the final hull (complete when the volume was asked for).
    pub facets: usize,
    /// When the volume was asked for: the distance from the centroid of the complete
    /// hull's vertices to its nearest facet, and that facet's outward unit normal (see
    /// [`centroid_offset`]).
    pub centroid: Option<(f64, Point)>,
}

/// Why a wrench set has no measured hull.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum MeasureFailure {
    /// The wrenches do not span 6-D; the message says why.
    Degenerate(String),
    /// The hull could not be built (non-finite input, or every joggle failed).
    Hull(String),
}

/// Measures the hull of `points` (see the module docs).
#[expect(clippy::expect_used, reason = "an invariant, not input: set above")]
pub(crate) fn measure(
    points: &[Point],
    quantities: Quantities,
) -> Result<Measured, MeasureFailure> {
    if !points.iter().flatten().all(|x| x.is_finite()) {
        return Err(MeasureFailure::Hull("non-finite point coordinates".into()));
    }
    let rank = affine_rank(points);
    if rank < DIM {
        return Err(MeasureFailure::Degenerate(format!(
            "the {} wrenches span only {rank} of 6 dimensions: the hull is flat",
            points.len()
        )));
    }
    let scale = scale_of(points);
    let tol = Tolerances::default();
    let want_volume = quantities == Quantities::All;
    let mut closest: Option<(ClosestFacet, f64, f64)> = None;
    let mut last = None;
    for (attempt, &joggle) in JOGGLES.iter().enumerate() {
        let hull_points = if joggle == 0.0 {
            points.to_vec()
        } else {
            jogged(points, joggle * scale, JOGGLE_SEED + attempt as u64)
        };
        let mut hull = match Hull::new(hull_points, tol, want_volume) {
            Ok(hull) => hull,
            Err(HullError::Flat { rank }) => {
                return Err(MeasureFailure::Degenerate(format!(
                    "the {} wrenches span only {rank} of 6 dimensions robustly: the hull is flat",
                    points.len()
                )))
            }
            Err(e) => {
                last = Some(e);
                continue;
            }
        };
        // ε first (on a hull that, in Quickhull mode, keeps its outside points), then
        // the rest of the hull from there. A failure of the completion after a
        // successful ε search only sends the volume to the next joggle.
        if closest.is_none() {
            match closest_facet(&mut hull, points) {
                Ok(c) => closest = Some((c, joggle, hull.tolerance())),
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            }
        }
        let volume = if want_volume {
            match hull.complete() {
                Ok(()) => Some((
                    hull.volume(),
                    joggle,
                    hull.skipped() / scale,
                    centroid_offset(&hull, points),
                )),
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            }
        } else {
            None
        };
        let (closest, joggle, tolerance) = closest.expect("set above");
        return Ok(Measured {
            volume: volume.map(|v| v.0),
            closest,
            scale,
            tolerance,
            joggle,
            volume_joggle: volume.map(|v| v.1),
            volume_skipped: volume.map_or(0.0, |v| v.2),
            facets: hull.live_facets().count(),
            centroid: volume.map(|v| v.3),
        });
    }
    Err(MeasureFailure::Hull(format!(
        "{} (also with the input jogged by up to {:e} of its scale)",
        last.map(|e| e.to_string()).unwrap_or_default(),
        JOGGLES[JOGGLES.len() - 1]
    )))
}

/// The smallest distance from `c̄`, the mean of the complete `hull`'s vertices, to the
/// hyperplane of one of its facets, with that facet's outward unit normal `u`. Each
/// facet's distance is measured as `h(u) − u·c̄` with `h(u) = max_i u·w_i` the exact
/// support of `exact` (the points as given, when the hull was built on jogged copies):
/// every candidate is the distance from `c̄` to a supporting hyperplane of the points, so
/// the minimum is within the hull's coplanarity tolerance of the true distance from `c̄`
/// to the boundary. The mean of a full-dimensional polytope's vertices is inside it, so
/// the distance is positive. This is the ε of Simox GraspStudio
/// (`GraspQualityMeasureWrenchSpace::minOffset`), see [`super::GwsConvention::Simox`].
pub(crate) fn centroid_offset(hull: &Hull, exact: &[Point]) -> (f64, Point) {
    let mut is_vertex = vec![false; exact.len()];
    for id in hull.live_facets() {
        for &v in &hull.facet(id).verts {
            is_vertex[v as usize] = true;
        }
    }
    let count = is_vertex.iter().filter(|&&v| v).count().max(1) as f64;
    let mut centroid = [0.0; DIM];
    for (p, _) in exact.iter().zip(&is_vertex).filter(|(_, &v)| v) {
        for (c, x) in centroid.iter_mut().zip(p) {
            *c += x / count;
        }
    }
    let mut best = (f64::INFINITY, [0.0; DIM]);
    for id in hull.live_facets() {
        let u = hull.facet(id).normal;
        let d = support(exact, &u).1 - dot(&u, &centroid);
        if d < best.0 {
            best = (d, u);
        }
    }
    best
}

/// `points` with every coordinate moved by a uniform amount in `[-size, size]`.
fn jogged(points: &[Point], size: f64, seed: u64) -> Vec<Point> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    points
        .iter()
        .map(|p| p.map(|x| x + size * rng.gen_range(-1.0..=1.0)))
        .collect()
}

/// Numerical rank (singular values above [`RANK_RTOL`] × the largest) of the
/// points' coordinates after subtracting their mean: the dimension of their affine
/// hull.
pub(crate) fn affine_rank(points: &[Point]) -> usize {
    if points.len() < 2 {
        return 0;
    }
    let n = points.len() as f64;
    let mut mean = [0.0; DIM];
    for p in points {
        for (m, x) in mean.iter_mut().zip(p) {
            *m += x / n;
        }
    }
    let centred = DMatrix::from_fn(points.len(), DIM, |i, j| points[i][j] - mean[j]);
    // A failed SVD (no convergence) is reported as rank 0, i.e. degenerate.
    let Some(svd) = nalgebra::linalg::SVD::try_new(centred, false, false, f64::EPSILON, 1000)
    else {
        return 0;
    };
    let largest = svd.singular_values.max();
    if largest <= 0.0 {
        return 0;
    }
    svd.singular_values
        .iter()
        .filter(|&&s| s > RANK_RTOL * largest)
        .count()
}
