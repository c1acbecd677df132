//! [`ProximityTree`]: "is any point within `d` of `q`?" and "what is the earliest time of
//! a point within `d` of `q`?", answered exactly over a static set of points that may hold
//! many near-duplicates, the questions of the [coverage](mod@super::coverage) measures.
//!
//! A tactile cloud is mostly near-duplicates: thousands of steps feel the same spot, so a
//! 50 s Exp 1 log gives some 320 000 points, none bitwise equal, in about a thousand
//! 0.1 mm cells. A nearest-neighbour query on a k-d tree of such a cloud (from a
//! surface sample far from the touched spot) wanders through much of the tree, and a radius
//! query returns every duplicate inside the radius; both measures only need a yes/no or a
//! minimum. This tree is a bounding-box hierarchy over the points (median splits along the
//! widest axis; each node keeps the tight box of its points and their earliest time), and a
//! query settles a whole node at once: skipped when even its box's nearest corner fails the
//! test, taken whole when even its farthest corner passes, opened only on the boundary.
//!
//! **Why the answers are exactly those of a point-by-point test.** A point's squared
//! distance to `q` is computed as `((p₀−q₀)² + (p₁−q₁)²) + (p₂−q₂)²`, the order of `kiddo`'s
//! `SquaredEuclidean` (so the same float a [`PointIndex`](super::knn::PointIndex) query
//! compares). A box's nearest and farthest squared distances are computed with the same
//! operations on the box's own corner coordinates, each the coordinate of some point of the
//! node. IEEE rounding is monotone (`x ≤ y` implies `fl(x − c) ≤ fl(y − c)`,
//! `fl(x²) ≤ fl(y²)` for `0 ≤ x ≤ y`, and `fl(x + z) ≤ fl(y + z)`), so for every point `p`
//! of a node, `box_min(q) ≤ dist²(p, q) ≤ box_max(q)` holds *in floating point*, not only
//! in exact arithmetic. The acceptance test is any predicate on the squared distance that
//! a smaller value passes whenever a larger one does (e.g. `√s ≤ d` or `s ≤ d²`): a node whose
//! `box_min` fails holds no passing point, a node whose `box_max` passes holds only passing
//! points, and the rest are decided point by point with that same test.
use super::error::ReconError;

type V3 = [f64; 3];

/// Points per leaf (a leaf whose points all coincide may hold more).
const LEAF: usize = 16;

/// The squared distance of `a` and `b`, in the order of `kiddo`'s `SquaredEuclidean`.
#[inline]
pub fn squared_distance(a: &V3, b: &V3) -> f64 {
    let d0 = a[0] - b[0];
    let d1 = a[1] - b[1];
    let d2 = a[2] - b[2];
    d0 * d0 + d1 * d1 + d2 * d2
}

/// Squared distance from `q` to the nearest point of the box `[lo, hi]`, a lower bound (in
/// floating point) of [`squared_distance`] to any point inside.
#[inline]
fn box_min(q: &V3, lo: &V3, hi: &V3) -> f64 {
    let g = |a: usize| {
        if q[a] < lo[a] {
            lo[a] - q[a]
        } else if q[a] > hi[a] {
            q[a] - hi[a]
        } else {
            0.0
        }
    };
    let (g0, g1, g2) = (g(0), g(1), g(2));
    g0 * g0 + g1 * g1 + g2 * g2
}

/// Squared distance from `q` to the farthest corner of the box `[lo, hi]`, an upper bound
/// (in floating point) of [`squared_distance`] to any point inside.
#[inline]
fn box_max(q: &V3, lo: &V3, hi: &V3) -> f64 {
    let g = |a: usize| (q[a] - lo[a]).abs().max((hi[a] - q[a]).abs());
    let (g0, g1, g2) = (g(0), g(1), g(2));
    g0 * g0 + g1 * g1 + g2 * g2
}

#[derive(Debug, Clone)]
struct Node {
    lo: V3,
    hi: V3,
    /// Earliest time of the node's points.
    t_min: f64,
    /// First of the node's points (in the tree's order).
    start: u32,
    /// Points of a leaf; 0 for an inner node (whose left child is the next node).
    count: u32,
    /// Right child of an inner node.
    right: u32,
}

/// A bounding-box hierarchy over a fixed set of finite points, each with a time; see the
/// module documentation for its queries and why they are exact.
#[derive(Debug, Clone)]
pub struct ProximityTree {
    /// The points with their times, in the tree's order.
    items: Vec<(V3, f64)>,
    nodes: Vec<Node>,
}

impl ProximityTree {
    /// The tree over `points`, each felt at time `times[i]` (all at time 0 without times).
    ///
    /// Errors if a point is not finite, a time is NaN, or `times` does not have one entry
    /// per point.
    pub fn new(points: &[V3], times: Option<&[f64]>) -> Result<Self, ReconError> {
        if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(ReconError::InvalidInput(format!(
                "tactile point {i} is not finite"
            )));
        }
        let times: std::borrow::Cow<[f64]> = match times {
            Some(t) if t.len() != points.len() => {
                return Err(ReconError::InvalidInput(format!(
                    "{} times for {} points",
                    t.len(),
                    points.len()
                )))
            }
            Some(t) => {
                if let Some(i) = t.iter().position(|x| x.is_nan()) {
                    return Err(ReconError::InvalidInput(format!("time {i} is NaN")));
                }
                t.into()
            }
            None => vec![0.0; points.len()].into(),
        };
        if u32::try_from(points.len()).is_err() {
            return Err(ReconError::InvalidInput(format!(
                "{} points: at most {} can be indexed",
                points.len(),
                u32::MAX
            )));
        }
        let mut items: Vec<(V3, f64)> = points.iter().copied().zip(times.iter().copied()).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        if !items.is_empty() {
            build(&mut items, 0, &mut nodes);
        }
        Ok(ProximityTree { items, nodes })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Whether some point `p` passes `accept(squared_distance(p, q))`; `accept` must pass
    /// every value below one it passes (e.g. `|s| s.sqrt() <= d`).
    pub fn any(&self, q: &V3, accept: impl Fn(f64) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let mut stack: Vec<u32> = vec![0];
        while let Some(ni) = stack.pop() {
            let n = &self.nodes[ni as usize];
            if !accept(box_min(q, &n.lo, &n.hi)) {
                continue;
            }
            if accept(box_max(q, &n.lo, &n.hi)) {
                return true;
            }
            if n.count > 0 {
                let s = n.start as usize;
                if self.items[s..s + n.count as usize]
                    .iter()
                    .any(|(p, _)| accept(squared_distance(p, q)))
                {
                    return true;
                }
            } else {
                // The nearer child is popped first.
                let (l, r) = (ni + 1, n.right);
                let (nl, nr) = (&self.nodes[l as usize], &self.nodes[r as usize]);
                if box_min(q, &nl.lo, &nl.hi) <= box_min(q, &nr.lo, &nr.hi) {
                    stack.extend([r, l]);
                } else {
                    stack.extend([l, r]);
                }
            }
        }
        false
    }

    /// The earliest time of a point `p` that passes `accept(squared_distance(p, q))`
    /// (`+∞` if none does); `accept` as in [`ProximityTree::any`].
    pub fn earliest(&self, q: &V3, accept: impl Fn(f64) -> bool) -> f64 {
        let mut best = f64::INFINITY;
        if self.nodes.is_empty() {
            return best;
        }
        let mut stack: Vec<u32> = vec![0];
        while let Some(ni) = stack.pop() {
            let n = &self.nodes[ni as usize];
            if !(n.t_min < best) || !accept(box_min(q, &n.lo, &n.hi)) {
                continue;
            }
            if accept(box_max(q, &n.lo, &n.hi)) {
                best = n.t_min;
                continue;
            }
            if n.count > 0 {
                let s = n.start as usize;
                let e = s + n.count as usize;
                for (p, t) in &self.items[s..e] {
                    if *t < best && accept(squared_distance(p, q)) {
                        best = *t;
                    }
                }
            } else {
                // The child with the earlier points is popped first.
                let (l, r) = (ni + 1, n.right);
                if self.nodes[l as usize].t_min <= self.nodes[r as usize].t_min {
                    stack.extend([r, l]);
                } else {
                    stack.extend([l, r]);
                }
            }
        }
        best
    }
}

/// Appends the subtree of `items` (which start at `offset` in the tree's order) in
/// pre-order, reordering them; returns its node.
fn build(items: &mut [(V3, f64)], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut t_min = f64::INFINITY;
    for (p, t) in items.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
        t_min = t_min.min(*t);
    }
    let id = nodes.len() as u32;
    nodes.push(Node {
        lo,
        hi,
        t_min,
        start: offset as u32,
        count: items.len() as u32,
        right: 0,
    });
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    // A leaf: few points, or all of them at one place (its box decides every query).
    if items.len() <= LEAF || !(hi[axis] > lo[axis]) {
        return id;
    }
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |x, y| x.0[axis].total_cmp(&y.0[axis]));
    let (left, right) = items.split_at_mut(mid);
    build(left, offset, nodes);
    let r = build(right, offset + mid, nodes);
    let n = &mut nodes[id as usize];
    n.count = 0;
    n.right = r;
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Clusters of near-duplicates (as a tactile cloud) plus scattered points, with times.
    fn cloud(seed: u64) -> (Vec<V3>, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut pts = Vec::new();
        for _ in 0..6 {
            let c: V3 = [rng.gen(), rng.gen(), rng.gen()];
            let spread = [1e-6, 1e-4, 1e-2][rng.gen_range(0..3)];
            for _ in 0..rng.gen_range(50..2000) {
                pts.push(c.map(|x| x + spread * rng.gen_range(-1.0..1.0)));
            }
            // Exact duplicates too.
            pts.extend(std::iter::repeat_n(c, 300));
        }
        pts.extend((0..200).map(|_| [rng.gen(), rng.gen(), rng.gen()]));
        let times = (0..pts.len()).map(|_| rng.gen_range(0.0..50.0)).collect();
        (pts, times)
    }

    #[test]
    fn answers_as_a_point_by_point_test() {
        for seed in 0..4 {
            let (pts, times) = cloud(seed);
            let tree = ProximityTree::new(&pts, Some(&times)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(tree.len(), pts.len());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
            let mut hits = 0;
            for k in 0..400 {
                // Queries near the points (the boundary cases) and anywhere.
                let q: V3 = if k % 2 == 0 {
                    let p = pts[rng.gen_range(0..pts.len())];
                    p.map(|x| x + rng.gen_range(-0.01..0.01))
                } else {
                    [rng.gen(), rng.gen(), rng.gen()]
                };
                let d: f64 = [0.001, 0.005, 0.03][k % 3];
                let d2 = d * d;
                let inside = |s: f64| s <= d2;
                let want_any = pts.iter().any(|p| squared_distance(p, &q).sqrt() <= d);
                assert_eq!(
                    tree.any(&q, |s| s.sqrt() <= d),
                    want_any,
                    "seed {seed} query {k}"
                );
                let want_t = pts
                    .iter()
                    .zip(&times)
                    .filter(|(p, _)| inside(squared_distance(p, &q)))
                    .map(|(_, &t)| t)
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(tree.earliest(&q, inside), want_t, "seed {seed} query {k}");
                hits += usize::from(want_any);
            }
            assert!(hits > 50 && hits < 350, "{hits}");
        }
    }

    #[test]
    fn the_boundary_is_the_test_s_own() {
        // A point exactly at the distance passes an inclusive test and fails a strict one.
        let pts = vec![[0.0, 0.0, 0.0]; 20];
        let tree = ProximityTree::new(&pts, None).unwrap_or_else(|e| panic!("{e}"));
        let q = [0.003, 0.004, 0.0];
        let s = squared_distance(&pts[0], &q);
        assert!(tree.any(&q, |x| x <= s));
        assert!(!tree.any(&q, |x| x < s));
        assert_eq!(tree.earliest(&q, |x| x <= s), 0.0);
        assert_eq!(tree.earliest(&q, |x| x < s), f64::INFINITY);
    }

    #[test]
    fn rejects_bad_input_and_copes_with_none() {
        assert!(ProximityTree::new(&[[f64::NAN, 0.0, 0.0]], None).is_err());
        assert!(ProximityTree::new(&[[0.0; 3]], Some(&[])).is_err());
        assert!(ProximityTree::new(&[[0.0; 3]], Some(&[f64::NAN])).is_err());
        let empty = ProximityTree::new(&[], None).unwrap_or_else(|e| panic!("{e}"));
        assert!(empty.is_empty());
        assert!(!empty.any(&[0.0; 3], |_| true));
        assert_eq!(empty.earliest(&[0.0; 3], |_| true), f64::INFINITY);
    }
}
