//! Distances between surfaces and point sets: exact point-to-triangle distance through a
//! bounding-volume hierarchy ([`MeshDistance`]), and the symmetric summaries Chamfer and
//! Hausdorff ([`DistanceSummary`]).
//!
//! Conventions: distances are Euclidean, not squared. For sets A and B, with
//! `d(x, Y) = min_{y∈Y} |x − y|`, the Chamfer distance is the mean of the two directed
//! mean distances, `½ (mean_{a∈A} d(a, B) + mean_{b∈B} d(b, A))`, and the Hausdorff
//! distance the larger of the two directed maxima. A mesh enters as its surface: exactly
//! when it is the target of a distance, through area-uniform samples
//! ([`super::sample::sample_surface`]) when it is the source.
//!
//! Why not parry's triangle mesh (`parry3d_f64::shape::TriMesh`, its BVH and
//! `project_local_point`, which `model::convex_decomposition` uses): measured on the
//! evaluation of `palpate recon` of a 50 s Exp 1 log (20 000 samples each way between a
//! 3 171-face reconstruction and the 43 965-face truth), parry gives the same distances to
//! the last bit but took 139–162 ms for the 40 000 queries against this
//! hierarchy's 95–114 ms (its build was faster, 14–22 against 26–28 ms): 1.3× for the whole
//! distance evaluation (issue 30, three alternated rounds in one process).
use super::error::ReconError;
use super::knn::PointIndex;
use super::sample::sample_surface;
use super::topology::validate_mesh;
use crate::model::mesh::TriMesh;
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add_scaled(a: V3, d: V3, t: f64) -> V3 {
    [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn dist2(a: V3, b: V3) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// Closest point to `p` on segment `ab`.
fn closest_on_segment(p: V3, a: V3, b: V3) -> V3 {
    let ab = sub(b, a);
    let l = dot(ab, ab);
    if !(l > 0.0) {
        return a;
    }
    add_scaled(a, ab, (dot(sub(p, a), ab) / l).clamp(0.0, 1.0))
}

/// Closest point to `p` on triangle `abc` (by Voronoi regions of its vertices, edges and
/// face; degenerate triangles fall back to their edges).
pub fn closest_point_on_triangle(p: V3, a: V3, b: V3, c: V3) -> V3 {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add_scaled(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add_scaled(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add_scaled(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let sum = va + vb + vc;
    if !(sum > 0.0) || !sum.is_finite() {
        let cands = [
            closest_on_segment(p, a, b),
            closest_on_segment(p, b, c),
            closest_on_segment(p, c, a),
        ];
        let mut best = cands[0];
        for q in &cands[1..] {
            if dist2(p, *q) < dist2(p, best) {
                best = *q;
            }
        }
        return best;
    }
    let v = vb / sum;
    let w = vc / sum;
    [
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    ]
}

#[derive(Debug, Clone)]
struct Node {
    lo: V3,
    hi: V3,
    /// Leaf (`count > 0`): first entry in `order`; inner node: the left child.
    start: u32,
    /// Faces of a leaf; 0 for an inner node.
    count: u32,
    /// Right child of an inner node.
    right: u32,
}

/// Closest point of a mesh to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The point on the surface.
    pub point: V3,
    /// The face it lies on.
    pub face: usize,
    /// Its distance to the query.
    pub distance: f64,
}

/// Exact point-to-surface distance queries on a triangle mesh, through an
/// axis-aligned bounding-box hierarchy (median splits, leaves of up to 4 faces).
#[derive(Debug, Clone)]
pub struct MeshDistance {
    tris: Vec<[V3; 3]>,
    order: Vec<u32>,
    nodes: Vec<Node>,
}

const LEAF: usize = 4;

fn box_dist2(p: V3, lo: V3, hi: V3) -> f64 {
    let mut s = 0.0;
    for a in 0..3 {
        let d = if p[a] < lo[a] {
            lo[a] - p[a]
        } else if p[a] > hi[a] {
            p[a] - hi[a]
        } else {
            0.0
        };
        s += d * d;
    }
    s
}

impl MeshDistance {
    /// Builds the hierarchy; errors if the mesh has no faces or bad indices.
    pub fn new(mesh: &TriMesh) -> Result<Self, ReconError> {
        validate_mesh(mesh)?;
        if mesh.faces.is_empty() {
            return Err(ReconError::EmptyMesh(
                "no faces to measure distances to".into(),
            ));
        }
        let tris: Vec<[V3; 3]> = (0..mesh.faces.len()).map(|i| mesh.triangle(i)).collect();
        let centroids: Vec<V3> = tris
            .iter()
            .map(|t| [0, 1, 2].map(|a| (t[0][a] + t[1][a] + t[2][a]) / 3.0))
            .collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF + 1);
        build(&tris, &centroids, &mut order, 0, &mut nodes);
        Ok(MeshDistance { tris, order, nodes })
    }

    /// The closest surface point to `p`.
    pub fn closest(&self, p: V3) -> ClosestPoint {
        let mut best = ClosestPoint {
            point: self.tris[0][0],
            face: 0,
            distance: f64::INFINITY,
        };
        let mut best2 = f64::INFINITY;
        let mut stack: Vec<u32> = vec![0];
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if box_dist2(p, node.lo, node.hi) >= best2 {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for &f in &self.order[s..s + node.count as usize] {
                    let [a, b, c] = self.tris[f as usize];
                    let q = closest_point_on_triangle(p, a, b, c);
                    let d2 = dist2(p, q);
                    if d2 < best2 || (d2 == best2 && (f as usize) < best.face) {
                        best2 = d2;
                        best = ClosestPoint {
                            point: q,
                            face: f as usize,
                            distance: 0.0,
                        };
                    }
                }
            } else {
                let (l, r) = (node.start, node.right);
                let dl = box_dist2(p, self.nodes[l as usize].lo, self.nodes[l as usize].hi);
                let dr = box_dist2(p, self.nodes[r as usize].lo, self.nodes[r as usize].hi);
                // Visit the nearer child first (pushed last).
                if dl <= dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best.distance = best2.sqrt();
        best
    }

    /// Distance from `p` to the surface.
    pub fn distance(&self, p: V3) -> f64 {
        self.closest(p).distance
    }
}

fn build(
    tris: &[[V3; 3]],
    centroids: &[V3],
    order: &mut [u32],
    offset: usize,
    nodes: &mut Vec<Node>,
) -> u32 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &f in order.iter() {
        for v in &tris[f as usize] {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
    }
    let id = nodes.len() as u32;
    nodes.push(Node {
        lo,
        hi,
        start: offset as u32,
        count: order.len() as u32,
        right: 0,
    });
    if order.len() <= LEAF {
        return id;
    }
    // Split at the median centroid along the widest axis of the centroids.
    let mut clo = [f64::INFINITY; 3];
    let mut chi = [f64::NEG_INFINITY; 3];
    for &f in order.iter() {
        for a in 0..3 {
            clo[a] = clo[a].min(centroids[f as usize][a]);
            chi[a] = chi[a].max(centroids[f as usize][a]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (chi[a] - clo[a]).total_cmp(&(chi[b] - clo[b])))
        .unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&x, &y| {
        centroids[x as usize][axis]
            .total_cmp(&centroids[y as usize][axis])
            .then(x.cmp(&y))
    });
    let (left, right) = order.split_at_mut(mid);
    let l = build(tris, centroids, left, offset, nodes);
    let r = build(tris, centroids, right, offset + mid, nodes);
    let n = &mut nodes[id as usize];
    n.start = l;
    n.count = 0;
    n.right = r;
    id
}

/// Options of the mesh-based distances (how a mesh is sampled when it is the source).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistanceOptions {
    /// Samples per mesh (default 20 000, at least 1).
    pub samples: usize,
    /// Seed of the sampling (default 0; the second mesh uses `seed + 1`).
    pub seed: u64,
}

impl Default for DistanceOptions {
    fn default() -> Self {
        DistanceOptions {
            samples: 20_000,
            seed: 0,
        }
    }
}

/// Directed and symmetric distances between two sets A and B (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DistanceSummary {
    /// Mean over A of the distance to B.
    pub mean_a_to_b: f64,
    /// Mean over B of the distance to A.
    pub mean_b_to_a: f64,
    /// Largest distance from a point of A to B.
    pub max_a_to_b: f64,
    /// Largest distance from a point of B to A.
    pub max_b_to_a: f64,
    /// `(mean_a_to_b + mean_b_to_a) / 2`.
    pub chamfer: f64,
    /// `max(max_a_to_b, max_b_to_a)`.
    pub hausdorff: f64,
}

impl DistanceSummary {
    fn from_directed(ab: &[f64], ba: &[f64]) -> Self {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let (mab, mba) = (mean(ab), mean(ba));
        let (xab, xba) = (max(ab), max(ba));
        DistanceSummary {
            mean_a_to_b: mab,
            mean_b_to_a: mba,
            max_a_to_b: xab,
            max_b_to_a: xba,
            chamfer: 0.5 * (mab + mba),
            hausdorff: xab.max(xba),
        }
    }
}

fn check_points(what: &str, p: &[V3]) -> Result<(), ReconError> {
    if p.is_empty() {
        return Err(ReconError::InvalidInput(format!("{what} has no points")));
    }
    if let Some(i) = p.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
        return Err(ReconError::InvalidInput(format!(
            "{what}: point {i} is not finite"
        )));
    }
    Ok(())
}

/// For each point, its distance to the nearest point of `to`.
pub fn nearest_distances(points: &[V3], to: &[V3]) -> Result<Vec<f64>, ReconError> {
    check_points("the target set", to)?;
    let index = PointIndex::new(to);
    Ok(points
        .iter()
        .map(|p| index.nearest(p).map(|x| x.1).unwrap_or(f64::INFINITY))
        .collect())
}

/// For each point, its exact distance to the surface of `mesh`.
pub fn points_to_mesh_distances(points: &[V3], mesh: &TriMesh) -> Result<Vec<f64>, ReconError> {
    let md = MeshDistance::new(mesh)?;
    Ok(points.iter().map(|p| md.distance(*p)).collect())
}

/// Chamfer and Hausdorff between two point sets (nearest-point distances).
pub fn point_set_distance(a: &[V3], b: &[V3]) -> Result<DistanceSummary, ReconError> {
    check_points("set A", a)?;
    check_points("set B", b)?;
    let ab = nearest_distances(a, b)?;
    let ba = nearest_distances(b, a)?;
    Ok(DistanceSummary::from_directed(&ab, &ba))
}

/// Chamfer and Hausdorff between two surfaces: samples of each (per `opts`) measured
/// exactly against the other.
pub fn mesh_distance(
    a: &TriMesh,
    b: &TriMesh,
    opts: &DistanceOptions,
) -> Result<DistanceSummary, ReconError> {
    if opts.samples == 0 {
        return Err(ReconError::option("distance.samples", "must be at least 1"));
    }
    let sa = sample_surface(a, opts.samples, opts.seed)?;
    let sb = sample_surface(b, opts.samples, opts.seed.wrapping_add(1))?;
    let ab = points_to_mesh_distances(&sa.points, b)?;
    let ba = points_to_mesh_distances(&sb.points, a)?;
    Ok(DistanceSummary::from_directed(&ab, &ba))
}

/// Chamfer and Hausdorff between a point set (A) and a surface (B): the points measured
/// exactly against the surface, samples of the surface against the points.
pub fn points_mesh_distance(
    points: &[V3],
    mesh: &TriMesh,
    opts: &DistanceOptions,
) -> Result<DistanceSummary, ReconError> {
    check_points("the point set", points)?;
    if opts.samples == 0 {
        return Err(ReconError::option("distance.samples", "must be at least 1"));
    }
    let sb = sample_surface(mesh, opts.samples, opts.seed)?;
    let ab = points_to_mesh_distances(points, mesh)?;
    let ba = nearest_distances(&sb.points, points)?;
    Ok(DistanceSummary::from_directed(&ab, &ba))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn square(z: f64) -> TriMesh {
        TriMesh {
            vertices: vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn parallel_squares_one_millimetre_apart() {
        let d = mesh_distance(&square(0.0), &square(0.001), &DistanceOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!((d.chamfer - 0.001).abs() < 1e-12, "{d:?}");
        assert!((d.hausdorff - 0.001).abs() < 1e-12, "{d:?}");
        // Point sets: a grid and the same grid shifted by 1 mm along z.
        let a: Vec<V3> = (0..100)
            .map(|i| [(i % 10) as f64, (i / 10) as f64, 0.0])
            .collect();
        let b: Vec<V3> = a.iter().map(|p| [p[0], p[1], 0.001]).collect();
        let d = point_set_distance(&a, &b).unwrap_or_else(|e| panic!("{e}"));
        assert!((d.chamfer - 0.001).abs() < 1e-15 && (d.hausdorff - 0.001).abs() < 1e-15);
    }

    #[test]
    fn hausdorff_sees_the_worst_point() {
        let a = vec![[0.0; 3], [1.0, 0.0, 0.0]];
        let b = vec![[0.0; 3], [1.0, 0.0, 0.0], [1.0, 3.0, 0.0]];
        let d = point_set_distance(&a, &b).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.max_a_to_b, 0.0);
        assert_eq!(d.max_b_to_a, 3.0);
        assert_eq!(d.hausdorff, 3.0);
        assert!((d.chamfer - 0.5).abs() < 1e-15); // (0 + 1) / 2
    }

    #[test]
    fn bvh_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut m = TriMesh::default();
        for i in 0..300u32 {
            for _ in 0..3 {
                m.vertices.push([rng.gen(), rng.gen(), rng.gen()]);
            }
            m.faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        // A degenerate face too.
        m.vertices.extend([[0.5; 3], [0.5; 3], [0.7, 0.5, 0.5]]);
        m.faces.push([900, 901, 902]);
        let md = MeshDistance::new(&m).unwrap_or_else(|e| panic!("{e}"));
        for _ in 0..200 {
            let p: V3 = [
                rng.gen_range(-0.5..1.5),
                rng.gen_range(-0.5..1.5),
                rng.gen(),
            ];
            let brute = (0..m.faces.len())
                .map(|f| {
                    let [a, b, c] = m.triangle(f);
                    dist2(p, closest_point_on_triangle(p, a, b, c))
                })
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            assert!((md.distance(p) - brute).abs() < 1e-12);
        }
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let close = |p: V3, q: V3| dist2(p, q) < 1e-28;
        assert!(close(
            closest_point_on_triangle([0.2, 0.2, 5.0], a, b, c),
            [0.2, 0.2, 0.0]
        ));
        assert_eq!(closest_point_on_triangle([-1.0, -1.0, 0.0], a, b, c), a);
        assert_eq!(
            closest_point_on_triangle([0.5, -2.0, 1.0], a, b, c),
            [0.5, 0.0, 0.0]
        );
        let q = closest_point_on_triangle([1.0, 1.0, 0.0], a, b, c);
        assert!((q[0] - 0.5).abs() < 1e-15 && (q[1] - 0.5).abs() < 1e-15);
        assert!(MeshDistance::new(&TriMesh::default()).is_err());
    }
}
