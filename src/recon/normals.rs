//! Normal estimation: the direction of least variance of each point's `k` nearest
//! neighbours (local PCA), oriented to agree with reference normals where given (e.g. the
//! logged contact normals), otherwise by a global rule (away from the centroid, towards it,
//! or propagated along the neighbour graph from an outward seed).
use super::error::ReconError;
use super::knn::PointIndex;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// How normals are oriented where no reference normal is available.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// Away from the centroid of the cloud (right for convex, star-shaped objects).
    #[default]
    Outward,
    /// Towards the centroid.
    Inward,
    /// Propagated from point to point along a minimum spanning tree of the neighbour graph
    /// (weights `1 − |nᵢ·nⱼ|`), each component seeded at its point farthest from the
    /// centroid, oriented outward. Better for non-convex shapes with dense sampling.
    Propagate,
}

/// Options of [`estimate_normals`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormalOptions {
    /// Neighbours (the point included) of the local PCA (default 12, at least 3).
    pub k: usize,
    /// Orientation rule where no reference normal is given (default `outward`).
    pub orientation: Orientation,
    /// Whether the reference normals point into the object, so they are negated before
    /// use (default `false`). The logged contact normals point from the link into the
    /// environment, i.e. into the object: set this for them.
    pub reference_inward: bool,
    /// Use non-zero reference normals as they are instead of estimating (default `false`:
    /// references only orient the PCA normals).
    pub keep_reference: bool,
}

impl Default for NormalOptions {
    fn default() -> Self {
        NormalOptions {
            k: 12,
            orientation: Orientation::Outward,
            reference_inward: false,
            keep_reference: false,
        }
    }
}

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The unit direction of least variance of `points` (sign arbitrary), or `None` when it
/// is undefined (fewer than three points, or all on a line or at one place).
pub fn pca_normal(points: &[[f64; 3]]) -> Option<[f64; 3]> {
    if points.len() < 3 {
        return None;
    }
    let mut cov = covariance(points, 1.0);
    if !cov.iter().all(|c| c.is_finite()) {
        // Coordinates so large that the products overflow (beyond about 10^154): the same
        // directions from the points scaled down by their largest coordinate.
        let s = points.iter().flatten().fold(0.0f64, |m, c| m.max(c.abs()));
        cov = covariance(points, 1.0 / s);
        if !cov.iter().all(|c| c.is_finite()) {
            return None;
        }
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    // Undefined when the two smallest spreads are both negligible (a line or a point).
    let scale = eig.eigenvalues[order[2]].abs();
    if !(scale > 0.0) || l1 <= 1e-12 * scale || !l0.is_finite() {
        return None;
    }
    let e = eig.eigenvectors.column(order[0]).into_owned();
    let len = e.norm();
    if !(len > 0.0) {
        return None;
    }
    let e = e / len;
    Some([e.x, e.y, e.z])
}

/// The covariance of `points` scaled by `scale`.
fn covariance(points: &[[f64; 3]], scale: f64) -> Matrix3<f64> {
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector3::zeros(), |s, p| s + v(*p) * scale)
        / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = v(*p) * scale - mean;
        cov += d * d.transpose();
    }
    cov / n
}

/// Estimates one unit normal per point (see the module doc).
///
/// `reference`, if given, must have one entry per point; zero entries mean "no
/// reference". Points whose neighbourhood has no defined plane get their reference, or
/// the direction away from the centroid (then `+z` as a last resort).
pub fn estimate_normals(
    points: &[[f64; 3]],
    reference: Option<&[[f64; 3]]>,
    opts: &NormalOptions,
) -> Result<Vec<[f64; 3]>, ReconError> {
    if opts.k < 3 {
        return Err(ReconError::option("normals.k", "must be at least 3"));
    }
    super::cloud::check_finite("normal estimation", points)?;
    if let Some(r) = reference {
        if r.len() != points.len() {
            return Err(ReconError::InvalidInput(format!(
                "{} reference normals for {} points",
                r.len(),
                points.len()
            )));
        }
    }
    if points.is_empty() {
        return Ok(Vec::new());
    }
    let sign = if opts.reference_inward { -1.0 } else { 1.0 };
    let reference_at = |i: usize| -> Option<Vector3<f64>> {
        let r = v(reference?[i]) * sign;
        let l = r.norm();
        (l > 1e-12 && l.is_finite()).then(|| r / l)
    };
    let centroid = points.iter().fold(Vector3::zeros(), |s, p| s + v(*p)) / points.len() as f64;
    let outward = |i: usize| -> Vector3<f64> {
        let d = v(points[i]) - centroid;
        let l = d.norm();
        if l > 1e-12 {
            d / l
        } else {
            Vector3::z()
        }
    };

    let index = PointIndex::new(points);
    let k = opts.k.min(points.len());
    let mut neighbours: Vec<Vec<usize>> = Vec::with_capacity(points.len());
    let mut normals: Vec<Vector3<f64>> = Vec::with_capacity(points.len());
    let mut buf: Vec<[f64; 3]> = Vec::with_capacity(k);
    for (i, p) in points.iter().enumerate() {
        let nn = index.k_nearest(p, k);
        buf.clear();
        buf.extend(nn.iter().map(|&(j, _)| points[j]));
        let kept = if opts.keep_reference {
            reference_at(i)
        } else {
            None
        };
        let n = kept
            .or_else(|| pca_normal(&buf).map(v))
            .or_else(|| reference_at(i))
            .unwrap_or_else(|| outward(i));
        normals.push(n);
        if opts.orientation == Orientation::Propagate {
            neighbours.push(nn.iter().map(|&(j, _)| j).filter(|&j| j != i).collect());
        }
    }

    let has_reference: Vec<bool> = (0..points.len())
        .map(|i| reference_at(i).is_some())
        .collect();
    match opts.orientation {
        Orientation::Outward | Orientation::Inward => {
            let s = if opts.orientation == Orientation::Inward {
                -1.0
            } else {
                1.0
            };
            for (i, n) in normals.iter_mut().enumerate() {
                let target = reference_at(i).unwrap_or_else(|| outward(i) * s);
                if n.dot(&target) < 0.0 {
                    *n = -*n;
                }
            }
        }
        Orientation::Propagate => {
            propagate(points, &neighbours, &mut normals, &has_reference, &|i| {
                reference_at(i).unwrap_or_else(|| outward(i))
            });
        }
    }
    Ok(normals.iter().map(|n| [n.x, n.y, n.z]).collect())
}

/// Orients `normals` along a maximum-agreement spanning forest of the neighbour graph.
/// Points with a reference are oriented by it and act as seeds; each remaining component
/// is seeded at its point farthest from the centroid (oriented by `target`).
fn propagate(
    points: &[[f64; 3]],
    neighbours: &[Vec<usize>],
    normals: &mut [Vector3<f64>],
    has_reference: &[bool],
    target: &dyn Fn(usize) -> Vector3<f64>,
) {
    let n = points.len();
    // Symmetrise the k-NN graph so propagation can go both ways.
    let mut adj: Vec<Vec<usize>> = neighbours.to_vec();
    for (i, list) in neighbours.iter().enumerate() {
        for &j in list {
            adj[j].push(i);
        }
    }
    for list in &mut adj {
        list.sort_unstable();
        list.dedup();
    }
    let mut done = vec![false; n];
    // Heap of (weight bits, to, from): non-negative f64 bits order like the values.
    let mut heap: BinaryHeap<Reverse<(u64, usize, usize)>> = BinaryHeap::new();
    let push_from =
        |i: usize, heap: &mut BinaryHeap<_>, done: &[bool], normals: &[Vector3<f64>]| {
            for &j in &adj[i] {
                if !done[j] {
                    let w = (1.0 - normals[i].dot(&normals[j]).abs()).max(0.0);
                    heap.push(Reverse((w.to_bits(), j, i)));
                }
            }
        };
    // Seeds: referenced points first (in index order), then farthest remaining points.
    let centroid = points.iter().fold(Vector3::zeros(), |s, p| s + v(*p)) / n.max(1) as f64;
    let mut by_distance: Vec<usize> = (0..n).collect();
    by_distance.sort_by(|&a, &b| {
        let da = (v(points[a]) - centroid).norm_squared();
        let db = (v(points[b]) - centroid).norm_squared();
        db.total_cmp(&da).then(a.cmp(&b))
    });
    let seeds: Vec<usize> = (0..n)
        .filter(|&i| has_reference[i])
        .chain(by_distance)
        .collect();
    for &seed in &seeds {
        if done[seed] {
            continue;
        }
        if normals[seed].dot(&target(seed)) < 0.0 {
            normals[seed] = -normals[seed];
        }
        done[seed] = true;
        push_from(seed, &mut heap, &done, normals);
        while let Some(Reverse((_, j, from))) = heap.pop() {
            if done[j] {
                continue;
            }
            if has_reference[j] {
                // A referenced point keeps its own orientation.
                if normals[j].dot(&target(j)) < 0.0 {
                    normals[j] = -normals[j];
                }
            } else if normals[j].dot(&normals[from]) < 0.0 {
                normals[j] = -normals[j];
            }
            done[j] = true;
            push_from(j, &mut heap, &done, normals);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_points() -> Vec<[f64; 3]> {
        // A tilted plane through (1, 2, 3) with normal (1, 2, 2)/3.
        let n = Vector3::new(1.0, 2.0, 2.0) / 3.0;
        let a = n.cross(&Vector3::x()).normalize();
        let b = n.cross(&a);
        (0..100)
            .map(|i| {
                let (s, t) = ((i % 10) as f64 * 0.01, (i / 10) as f64 * 0.013);
                let p = Vector3::new(1.0, 2.0, 3.0) + a * s + b * t;
                [p.x, p.y, p.z]
            })
            .collect()
    }

    #[test]
    fn plane_normal_oriented_by_references() {
        let pts = plane_points();
        let want = Vector3::new(1.0, 2.0, 2.0) / 3.0;
        for sign in [1.0, -1.0] {
            let refs = vec![[sign * 0.2, sign * 1.0, sign * 0.1]; pts.len()];
            let n =
                estimate_normals(&pts, Some(&refs), &NormalOptions::default()).unwrap_or_default();
            assert_eq!(n.len(), pts.len());
            for x in &n {
                assert!((v(*x) - want * sign).norm() < 1e-9, "{x:?}");
            }
            // Inward references flip the result.
            let inward = NormalOptions {
                reference_inward: true,
                ..NormalOptions::default()
            };
            let m = estimate_normals(&pts, Some(&refs), &inward).unwrap_or_default();
            assert!((v(m[0]) + want * sign).norm() < 1e-9);
        }
    }

    #[test]
    fn sphere_normals_point_outward() {
        let pts: Vec<[f64; 3]> = fibonacci_sphere(500, 0.05);
        for orientation in [Orientation::Outward, Orientation::Propagate] {
            let o = NormalOptions {
                orientation,
                ..NormalOptions::default()
            };
            let n = estimate_normals(&pts, None, &o).unwrap_or_default();
            for (p, n) in pts.iter().zip(&n) {
                let radial = v(*p).normalize();
                assert!(radial.dot(&v(*n)) > 0.99, "{orientation:?}");
            }
        }
        let inward = NormalOptions {
            orientation: Orientation::Inward,
            ..NormalOptions::default()
        };
        let n = estimate_normals(&pts, None, &inward).unwrap_or_default();
        assert!(v(pts[7]).normalize().dot(&v(n[7])) < -0.99);
    }

    #[test]
    fn degenerate_neighbourhoods_fall_back() {
        assert!(pca_normal(&[[0.0; 3]; 5]).is_none());
        assert!(pca_normal(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).is_none());
        let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 0.0, 0.0]).collect();
        let n = estimate_normals(&line, None, &NormalOptions::default()).unwrap_or_default();
        assert!(n.iter().all(|x| (v(*x).norm() - 1.0).abs() < 1e-12));
        assert!(estimate_normals(&line, Some(&[[0.0; 3]]), &NormalOptions::default()).is_err());
    }

    /// Issue 29: a neighbourhood whose covariance overflows (coordinates of 10^200 m, which
    /// reach the normals when voxel down-sampling is off) handed infinities to the eigen
    /// solver, and the plane got no normal (its points fell back to the direction from the
    /// centroid). Such a plane has its normal.
    #[test]
    fn huge_coordinates_have_a_normal() {
        let n = Vector3::new(1.0, 2.0, 2.0) / 3.0;
        for scale in [1e200, 1e300, -1e305] {
            let pts: Vec<[f64; 3]> = plane_points()
                .iter()
                .map(|p| p.map(|c| c * scale))
                .collect();
            let got = pca_normal(&pts).map(v);
            assert!(
                got.is_some_and(|g| g.dot(&n).abs() > 1.0 - 1e-9),
                "{scale}: {got:?}"
            );
            let all = estimate_normals(&pts, None, &NormalOptions::default()).unwrap_or_default();
            assert!(all.iter().all(|x| (v(*x).norm() - 1.0).abs() < 1e-12));
        }
    }

    pub(crate) fn fibonacci_sphere(n: usize, r: f64) -> Vec<[f64; 3]> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let rho = (1.0 - z * z).sqrt();
                let phi = golden * i as f64;
                [r * rho * phi.cos(), r * rho * phi.sin(), r * z]
            })
            .collect()
    }
}
