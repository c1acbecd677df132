//! The Ferrari–Canny ε of a point set: the distance from the origin to the boundary of
//! its convex hull, found by an expanding-polytope search (EPA) on the support function
//! `h(u) = max_i u·w_i`, without building the whole hull.
//!
//! # Method
//!
//! Keep a hull `Q` of some of the points (at first a simplex, see [`super::hull`]) and
//! repeat: take the facet of `Q` with the smallest offset `d` (signed distance from the
//! origin to its hyperplane, negative when the origin is beyond it) and its outward unit
//! normal `u`; evaluate the exact support `h(u)` over *all* the points. If `h(u) ≤ d + τ`
//! the facet supports the whole set and the search stops; otherwise the point attaining
//! `h(u)` is more than `τ` outside `Q` and is added to it.
//!
//! # Why the answer is exact
//!
//! `Q ⊆ P = conv(points)`, and ε(P) = min over unit `u` of `h(u)` (for a convex set
//! containing the origin, the distance to its boundary is the smallest support value).
//! At the stop, every facet of `Q` has offset ≥ `d`:
//!
//! - if `d > 0` the origin is inside `Q`, so `d = dist(0, ∂Q) ≤ dist(0, ∂P) = ε`, and
//!   `ε ≤ h(u) ≤ d + τ` since `u` is a unit vector: the reported `ε = h(u)` is the
//!   distance of a supporting hyperplane of the set (the one with normal `u`), and no
//!   more than `τ` above the true minimum;
//! - if `d ≤ 0` the hyperplane `u·w = h(u) ≤ τ` supports the set with the origin on or
//!   outside it (to within `τ`): the origin is not strictly inside, no force closure.
//!
//! Each step adds a new point (it is outside `Q`), so the search ends after at most as
//! many steps as there are points. It usually adds a small fraction of them: only the
//! part of the hull near its closest facet is ever built.

use std::collections::BinaryHeap;

use super::hull::{dot, ByOffset, Hull, HullError, Point};

/// The outcome of the ε search.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ClosestFacet {
    /// Smallest facet offset of the final hull `Q`: a lower bound of ε when positive
    /// (see the module docs); ≤ 0 when the origin is not inside.
    pub lower: f64,
    /// Outward unit normal `u*` of that facet.
    pub direction: Point,
    /// `h(u*)`, the exact support of the point set given to [`closest_facet`] (the
    /// original wrenches, even when the hull was built on jogged ones).
    pub support: f64,
    /// Index of a point attaining `h(u*)`.
    pub support_point: usize,
    /// Points added to the initial hull by the search.
    pub added: usize,
}

/// Index and value of `max_i u·w_i`.
pub(crate) fn support(points: &[Point], u: &Point) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, w) in points.iter().enumerate() {
        let d = dot(u, w);
        if d > best.1 {
            best = (i, d);
        }
    }
    best
}

/// Runs the search of the module docs on `hull` (grown in place; a complete hull stops
/// at once on its closest facet). `exact` are the points whose support is reported: the
/// hull's own points, or the originals of jogged ones.
pub(crate) fn closest_facet(hull: &mut Hull, exact: &[Point]) -> Result<ClosestFacet, HullError> {
    let mut heap: BinaryHeap<ByOffset> = hull
        .live_facets()
        .map(|id| {
            let f = hull.facet(id);
            ByOffset {
                offset: f.offset,
                id,
                generation: f.generation,
            }
        })
        .collect();
    let tol = hull.tolerance();
    let mut added = 0;
    while let Some(top) = heap.pop() {
        let facet = hull.facet(top.id);
        if !facet.alive || facet.generation != top.generation {
            continue;
        }
        let (u, d) = (facet.normal, facet.offset);
        let (i, h) = support(hull.points(), &u);
        if h - d <= tol {
            let (support_point, value) = support(exact, &u);
            return Ok(ClosestFacet {
                lower: d,
                direction: u,
                support: value,
                support_point,
                added,
            });
        }
        hull.add_point(i as u32, top.id)?;
        added += 1;
        for &n in hull.last_created() {
            let f = hull.facet(n);
            heap.push(ByOffset {
                offset: f.offset,
                id: n,
                generation: f.generation,
            });
        }
    }
    Err(HullError::Inconsistent("the hull has no facet left"))
}
