//! Approximate convex decomposition of a user mesh into the convex pieces MuJoCo collides
//! ([`ConvexHull`]s), with parry's VHACD (`parry3d_f64::transformation::vhacd`), and the
//! decomposition's error against the mesh ([`DecompositionReport`]).
//!
//! MuJoCo collides the convex hull of every mesh geom, so a concave mesh given as one geom
//! would be collided as its hull (a mug without its inside). VHACD voxelises the solid,
//! splits it along planes until each part is nearly convex and returns the hull of each
//! part, clipped to the original triangles (`compute_exact_convex_hulls`): the hulls hug the
//! mesh's surface rather than the voxels'.
//!
//! The error report samples the hulls' surface where it bulges out of the mesh and measures
//! how far it is from it (a contact there lies off the true surface), samples the mesh
//! and measures how far it is from the hulls' surface (outside: parts the hulls miss;
//! inside: concavities they fill), and compares the volumes.
use super::hull::ConvexHull;
use super::mesh::TriMesh;
use parry3d_f64::math::Point;
use parry3d_f64::query::PointQuery;
use parry3d_f64::transformation::vhacd::{VHACDParameters, VHACD};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Options of [`decompose`] (VHACD's parameters that matter here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecompositionOptions {
    /// Voxels along the longest side of the mesh's box (default 64, VHACD's; the
    /// decomposition's time grows with its cube).
    pub resolution: u32,
    /// Largest concavity of a part, as a fraction of the mesh's volume (default 0.0025:
    /// a mug's handle and cavity come apart, where VHACD's 0.01 leaves the cavity filled).
    pub concavity: f64,
    /// Most hulls (default 64).
    pub max_hulls: u32,
    /// Surface samples of the error report (default 4000).
    pub report_samples: usize,
    /// Neighbouring hulls are merged while the hull of a pair's union exceeds the pair's
    /// volume by at most this fraction (default 0.01; 0: no merging). VHACD measures
    /// concavity on voxels, so it cuts even a box into pieces (a 2.4 cm cube into 26, a
    /// thin plate into 66); every cut is a pair of faces inside the solid along which a
    /// link that sinks in is pushed sideways.
    pub merge: f64,
}

impl Default for DecompositionOptions {
    fn default() -> Self {
        DecompositionOptions {
            resolution: 64,
            concavity: 0.0025,
            max_hulls: 64,
            report_samples: 4000,
            merge: 0.01,
        }
    }
}

impl DecompositionOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        if !(8..=256).contains(&self.resolution) {
            return Err(format!(
                "object_mesh.decomposition.resolution must be in 8..=256, got {}",
                self.resolution
            ));
        }
        if !(self.concavity > 0.0 && self.concavity <= 1.0) {
            return Err(format!(
                "object_mesh.decomposition.concavity must be in (0, 1], got {}",
                self.concavity
            ));
        }
        if !(self.merge >= 0.0 && self.merge.is_finite()) {
            return Err(format!(
                "object_mesh.decomposition.merge must be a fraction >= 0, got {}",
                self.merge
            ));
        }
        if self.max_hulls == 0 || self.max_hulls > 1024 {
            return Err(format!(
                "object_mesh.decomposition.max_hulls must be in 1..=1024, got {}",
                self.max_hulls
            ));
        }
        Ok(())
    }
}

/// How well the hulls fit the mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DecompositionReport {
    /// Hulls.
    pub hulls: usize,
    /// Volume the mesh encloses (m³; meaningless for an open mesh).
    pub mesh_volume: f64,
    /// Sum of the hulls' volumes (m³; overlaps count twice).
    pub hull_volume: f64,
    /// Mean distance to the mesh of the hulls' surface where it lies outside the mesh (mm).
    pub hull_to_mesh_mean_mm: f64,
    /// Largest such distance (mm): how far outside the true surface a contact on the hulls
    /// can be.
    pub hull_to_mesh_max_mm: f64,
    /// Mean distance of the mesh to the hulls' union surface (mm).
    pub mesh_to_hull_mean_mm: f64,
    /// Largest such distance (mm): the deepest concavity the hulls fill.
    pub mesh_to_hull_max_mm: f64,
}

impl DecompositionReport {
    /// Volume of the hulls over the mesh's (1 for an exact decomposition).
    pub fn volume_ratio(&self) -> f64 {
        self.hull_volume / self.mesh_volume
    }

    /// One line for the user.
    pub fn to_line(&self) -> String {
        format!(
            "{} convex hulls, volume {:.1} % of the mesh's; hull surface to mesh mean {:.2} mm, \
             max {:.2} mm; mesh to hulls mean {:.2} mm, max {:.2} mm",
            self.hulls,
            100.0 * self.volume_ratio(),
            self.hull_to_mesh_mean_mm,
            self.hull_to_mesh_max_mm,
            self.mesh_to_hull_mean_mm,
            self.mesh_to_hull_max_mm
        )
    }
}

/// Why a mesh could not be decomposed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecompositionError {
    /// Options out of range.
    #[error("{0}")]
    Invalid(String),
    /// VHACD returned no hull with volume.
    #[error("the convex decomposition produced no hull with volume (is the mesh flat?)")]
    NoHull,
    /// parry refused the mesh for the error measurement.
    #[error("cannot measure the decomposition: {0}")]
    Measure(String),
}

fn points(vs: &[[f64; 3]]) -> Vec<Point<f64>> {
    vs.iter().map(|p| Point::new(p[0], p[1], p[2])).collect()
}

/// The convex pieces of `mesh` (metres, closed and outward-facing for a faithful result).
/// Deterministic: the same mesh and options give the same hulls.
pub fn decompose(
    mesh: &TriMesh,
    opts: &DecompositionOptions,
) -> Result<Vec<ConvexHull>, DecompositionError> {
    opts.validate().map_err(DecompositionError::Invalid)?;
    let params = VHACDParameters {
        resolution: opts.resolution,
        concavity: opts.concavity,
        max_convex_hulls: opts.max_hulls,
        ..VHACDParameters::default()
    };
    let pts = points(&mesh.vertices);
    let vhacd = VHACD::decompose(&params, &pts, &mesh.faces, true);
    let hulls: Vec<ConvexHull> = vhacd
        .compute_exact_convex_hulls(&pts, &mesh.faces)
        .into_iter()
        .filter_map(|(vs, _)| {
            let vs: Vec<[f64; 3]> = vs.iter().map(|p| [p.x, p.y, p.z]).collect();
            ConvexHull::try_from_points(&vs).ok()
        })
        .collect();
    if hulls.is_empty() {
        return Err(DecompositionError::NoHull);
    }
    Ok(merge_hulls(hulls, opts.merge))
}

/// Whether two boxes `(min, max)` overlap or touch within `eps` on every axis.
fn boxes_touch(a: &([f64; 3], [f64; 3]), b: &([f64; 3], [f64; 3]), eps: f64) -> bool {
    (0..3).all(|k| a.0[k] <= b.1[k] + eps && b.0[k] <= a.1[k] + eps)
}

/// The hull of two hulls' vertices and its relative excess volume over theirs (negative
/// when they overlap); `None` when the pair is not neighbours (boxes apart) or the hull
/// fails.
fn union_cost(a: &ConvexHull, b: &ConvexHull, eps: f64) -> Option<(f64, ConvexHull)> {
    if !boxes_touch(&a.aabb(), &b.aabb(), eps) {
        return None;
    }
    let pts: Vec<[f64; 3]> = a.vertices.iter().chain(&b.vertices).copied().collect();
    let u = ConvexHull::try_from_points(&pts).ok()?;
    let (va, vb) = (a.volume(), b.volume());
    Some(((u.volume() - va - vb) / (va + vb), u))
}

/// Greedily merges the pair of neighbouring hulls whose union's hull adds the least volume,
/// while that excess is at most `tolerance` of the pair's volume (deterministic: ties go to
/// the first pair in index order).
pub fn merge_hulls(mut hulls: Vec<ConvexHull>, tolerance: f64) -> Vec<ConvexHull> {
    if tolerance <= 0.0 || hulls.len() < 2 {
        return hulls;
    }
    // Touching within a thousandth of the object's size.
    let (lo, hi) = hulls.iter().map(ConvexHull::aabb).fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), (a, b)| {
            (
                std::array::from_fn(|k| lo[k].min(a[k])),
                std::array::from_fn(|k| hi[k].max(b[k])),
            )
        },
    );
    let eps = 1e-3 * (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let cost = |a: &ConvexHull, b: &ConvexHull| union_cost(a, b, eps).map(|(c, _)| c);
    // costs[i][j] for i < j.
    let mut costs: Vec<Vec<Option<f64>>> = (0..hulls.len())
        .map(|i| {
            (0..hulls.len())
                .map(|j| (j > i).then(|| cost(&hulls[i], &hulls[j])).flatten())
                .collect()
        })
        .collect();
    loop {
        let mut best: Option<(usize, usize, f64)> = None;
        for (i, row) in costs.iter().enumerate() {
            for (j, c) in row.iter().enumerate().skip(i + 1) {
                if let Some(c) = *c {
                    if c <= tolerance && best.is_none_or(|b| c < b.2) {
                        best = Some((i, j, c));
                    }
                }
            }
        }
        let Some((i, j, _)) = best else {
            return hulls;
        };
        let Some((_, union)) = union_cost(&hulls[i], &hulls[j], eps) else {
            return hulls;
        };
        hulls[i] = union;
        hulls.remove(j);
        costs.remove(j);
        for row in &mut costs {
            row.remove(j);
        }
        for k in 0..hulls.len() {
            if k != i {
                let c = cost(&hulls[i.min(k)], &hulls[i.max(k)]);
                costs[i.min(k)][i.max(k)] = c;
            }
        }
    }
}

fn parry_mesh(m: &TriMesh) -> Result<parry3d_f64::shape::TriMesh, DecompositionError> {
    use parry3d_f64::shape::TriMeshFlags;
    parry3d_f64::shape::TriMesh::with_flags(
        points(&m.vertices),
        m.faces.clone(),
        TriMeshFlags::ORIENTED,
    )
    .map_err(|e| DecompositionError::Measure(format!("{e:?}")))
}

fn mean_max(d: &[f64]) -> (f64, f64) {
    let n = d.len().max(1) as f64;
    (
        d.iter().sum::<f64>() / n * 1e3,
        d.iter().fold(0.0, |a: f64, &b| a.max(b)) * 1e3,
    )
}

/// The error of `hulls` against `mesh` (seeded samples: deterministic).
pub fn decomposition_report(
    mesh: &TriMesh,
    hulls: &[ConvexHull],
    opts: &DecompositionOptions,
) -> Result<DecompositionReport, DecompositionError> {
    let n = opts.report_samples.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let truth = parry_mesh(mesh)?;
    // Samples of the hulls' surface that lie outside the mesh (and outside every other
    // hull): where the hulls bulge out of the true solid, so that a contact there is off the
    // true surface by the distance. (Hull surface inside the mesh is either inside the union,
    // where parts were cut apart, or shrunk, which the mesh's samples below measure.)
    let total: f64 = hulls.iter().map(|h| h.mesh().area()).sum();
    let mut d_hull = Vec::with_capacity(n);
    for (k, h) in hulls.iter().enumerate() {
        let share = (n as f64 * h.mesh().area() / total).ceil() as usize;
        for s in h.mesh().sample(share, &mut rng) {
            let outer = hulls
                .iter()
                .enumerate()
                .all(|(j, o)| j == k || o.signed_distance(s.pos) > -1e-9);
            let p = Point::new(s.pos[0], s.pos[1], s.pos[2]);
            let proj = truth.project_local_point(&p, true);
            if outer && !proj.is_inside {
                d_hull.push(nalgebra::distance(&p, &proj.point));
            }
        }
    }
    // Distance of a mesh sample to the union's surface: outside every hull, the smallest
    // distance to a hull (exact, with parry's convex shapes); inside, the depth below the
    // surface of the hulls containing it (a lower bound for the union: a filled concavity).
    let shapes: Vec<parry3d_f64::shape::ConvexPolyhedron> = hulls
        .iter()
        .filter_map(|h| {
            parry3d_f64::shape::ConvexPolyhedron::from_convex_mesh(points(&h.vertices), &h.faces)
        })
        .collect();
    let d_mesh: Vec<f64> = mesh
        .sample(n, &mut rng)
        .iter()
        .map(|s| {
            let depth = hulls
                .iter()
                .map(|h| -h.signed_distance(s.pos))
                .fold(f64::NEG_INFINITY, f64::max);
            if depth > 0.0 {
                return depth;
            }
            let p = Point::new(s.pos[0], s.pos[1], s.pos[2]);
            shapes
                .iter()
                .map(|c| c.distance_to_local_point(&p, true))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let (hm, hx) = mean_max(&d_hull);
    let (mm, mx) = mean_max(&d_mesh);
    Ok(DecompositionReport {
        hulls: hulls.len(),
        mesh_volume: mesh.signed_volume(),
        hull_volume: hulls.iter().map(ConvexHull::volume).sum(),
        hull_to_mesh_mean_mm: hm,
        hull_to_mesh_max_mm: hx,
        mesh_to_hull_mean_mm: mm,
        mesh_to_hull_max_mm: mx,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> ConvexHull {
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|k| std::array::from_fn(|a| if k >> a & 1 == 1 { hi[a] } else { lo[a] }))
            .collect();
        ConvexHull::try_from_points(&corners).unwrap()
    }

    #[test]
    fn a_box_cut_in_pieces_merges_back_into_one_and_an_l_stays_two() {
        // Eight octants of the unit cube: one hull again, of the cube's volume.
        let octants: Vec<ConvexHull> = (0..8)
            .map(|k| {
                let lo: [f64; 3] =
                    std::array::from_fn(|a| if k >> a & 1 == 1 { 0.0 } else { -0.5 });
                cuboid(lo, lo.map(|x| x + 0.5))
            })
            .collect();
        let merged = merge_hulls(octants.clone(), 0.01);
        assert_eq!(merged.len(), 1);
        assert!((merged[0].volume() - 1.0).abs() < 1e-9);
        // Merging off: unchanged.
        assert_eq!(merge_hulls(octants, 0.0).len(), 8);
        // An L of two boxes: their hull adds a quarter of their volume, far above 1 %.
        let l = vec![
            cuboid([0.0, 0.0, 0.0], [2.0, 1.0, 1.0]),
            cuboid([0.0, 1.0, 0.0], [1.0, 2.0, 1.0]),
        ];
        assert_eq!(merge_hulls(l, 0.01).len(), 2);
        // Two boxes apart are not neighbours, even when their hull would be cheap.
        let apart = vec![
            cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
            cuboid([1.5, 0.0, 0.0], [2.5, 1.0, 1.0]),
        ];
        assert_eq!(merge_hulls(apart, 1.0).len(), 2);
    }
}
