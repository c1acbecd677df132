//! The convex hull of a finite 6-D point set, as a simplicial boundary grown by
//! beneath–beyond insertion: every facet has exactly six vertices (input points) and six
//! neighbours, one across each ridge. The hull can be grown completely, in Quickhull order
//! ([`Hull::complete`], for the volume), or only where a caller needs it: the ε search of
//! [`super::epsilon`] adds one point at a time with [`Hull::add_point`].
//!
//! # Robustness
//!
//! Grasp wrenches are massively degenerate (the wrenches of one contact lie on a plane,
//! and many facets of their hull hold far more than six points). Qhull merges such facets
//! into non-simplicial ones with averaged hyperplanes; here every facet keeps the exact
//! hyperplane through its own six vertices, and degeneracy is handled by one tolerance
//! `τ` ([`Tolerances::coplanar`] × the largest absolute coordinate):
//!
//! - a point is *outside* a facet (and worth adding) only when it is more than `τ` beyond
//!   its hyperplane; points within `τ` of the hull are never added, which changes the
//!   hull by at most `τ` in any direction;
//! - a new point removes every facet it is *on or beyond* (signed distance above `−τ`),
//!   so no new facet is built on a ridge whose span contains the point: each new facet
//!   is at least `τ` thick where it meets the old hull.
//!
//! Orientation never depends on the combinatorics: every hyperplane is oriented so that
//! an interior point (the centroid of the initial simplex, which stays inside as the
//! hull grows) is on its inner side. Each update is checked: the ridges of the horizon
//! must pair up into a closed surface, every new facet must span five dimensions, and
//! the old hull must stay on the inner side of the new facets (within
//! [`Tolerances::reflex`], looser than `τ`: on facets only 1e-7 thick, a normal that fits
//! its vertices to 1e-13 may be tilted by 1e-6). A failed
//! check is a [`HullError::Inconsistent`]; the caller retries on jogged input
//! (see [`super::epsilon`]).

use std::cmp::Ordering;

/// Dimension of the space.
pub(crate) const DIM: usize = 6;

/// A point of R^6.
pub(crate) type Point = [f64; DIM];

/// No facet (an unset neighbour).
const NONE: u32 = u32::MAX;

/// Relative tolerances of the hull, as fractions of the largest absolute coordinate of
/// the input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tolerances {
    /// Coplanarity `τ`: a point more than `τ` beyond a facet's hyperplane is outside it;
    /// a point on or beyond a hyperplane to within `τ` removes the facet when added.
    /// Default 1e-11 (rounding in the hyperplanes of these well-scaled, order-one
    /// coordinates is around 1e-15).
    pub coplanar: f64,
    /// A new facet may leave the old hull across its ridge outside by at most this
    /// (a slightly reflex ridge, from rounding on thin facets); more is an
    /// inconsistency. Default 1e-8: ε stays exact on such a surface (see
    /// [`super::epsilon`]), and the volume moves by about this relative amount at most.
    pub reflex: f64,
    /// [`Hull::complete`] drops a point that cannot be inserted consistently (twice)
    /// when it is within this of the hull. Default 1e-7: such points are nearly
    /// repeated wrenches, and the volume they would add is a sliver of that thickness.
    pub skip: f64,
    /// The initial simplex is flat when a point's distance to the affine span of the
    /// ones chosen before is below this. Default 1e-12 (the rank check before the hull,
    /// on singular values, is stricter).
    pub flat: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            coplanar: 1e-11,
            reflex: 1e-8,
            skip: 1e-7,
            flat: 1e-12,
        }
    }
}

/// Why a hull could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum HullError {
    /// The points do not span 6-D (found while choosing the initial simplex).
    #[error("the points span only {rank} of 6 dimensions")]
    Flat {
        /// Dimension of the affine span found.
        rank: usize,
    },
    /// An update failed one of its checks (see the module docs).
    #[error("inconsistent hull update: {0}")]
    Inconsistent(&'static str),
}

/// The dot product, written out (it is the inner loop of everything here).
#[inline]
pub(crate) fn dot(a: &Point, b: &Point) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

/// One facet: the hyperplane `normal·x = offset` through six points, outward unit
/// normal (the hull is on the side `normal·x ≤ offset`).
#[derive(Debug, Clone)]
pub(crate) struct Facet {
    /// Indices of the six vertices.
    pub verts: [u32; DIM],
    /// `nb[k]`: the facet across the ridge opposite `verts[k]`.
    nb: [u32; DIM],
    /// Outward unit normal.
    pub normal: Point,
    /// Offset: the signed distance from the origin to the hyperplane.
    pub offset: f64,
    /// False once removed (the slot is then reused).
    pub alive: bool,
    /// Bumped each time the slot is reused, so that stale references can be told.
    pub generation: u32,
    /// Epoch of the last visibility test, its outcome and the signed distance of the
    /// point tested.
    visit: u32,
    visible: bool,
    dist: f64,
}

impl Facet {
    /// A live facet in a fresh slot, not yet tested for visibility.
    fn new(verts: [u32; DIM], nb: [u32; DIM], normal: Point, offset: f64) -> Self {
        Facet {
            verts,
            nb,
            normal,
            offset,
            alive: true,
            generation: 0,
            visit: 0,
            visible: false,
            dist: 0.0,
        }
    }
}

/// A facet of [`Hull::add_point`] checked but not stored yet.
#[derive(Debug, Clone, Copy)]
struct NewFacet {
    verts: [u32; DIM],
    normal: Point,
    offset: f64,
    /// The kept facet across the ridge opposite `verts[0]`, and its slot for that ridge.
    across: u32,
    slot: u8,
}

/// A simplicial convex hull of (a subset of) a 6-D point set.
#[derive(Debug, Clone)]
pub(crate) struct Hull {
    points: Vec<Point>,
    facets: Vec<Facet>,
    /// `outside[f]`: the points outside facet `f` and assigned to it (Quickhull mode
    /// only; kept apart from the facets, which the searches walk).
    outside: Vec<Vec<u32>>,
    free: Vec<u32>,
    interior: Point,
    /// Absolute coplanarity tolerance τ.
    tol: f64,
    /// Absolute reflex-ridge tolerance.
    reflex: f64,
    /// Absolute distance within which a point that cannot be inserted is dropped.
    skip: f64,
    /// The furthest distance of a dropped point.
    skipped: f64,
    epoch: u32,
    /// Whether points outside facets are tracked (Quickhull mode).
    track_outside: bool,
    // Scratch space of `add_point`.
    visible: Vec<u32>,
    horizon: Vec<(u32, u8, u32)>,
    created: Vec<u32>,
    subridges: Vec<(u128, u32, u8)>,
    table: Vec<(u128, u32, u8)>,
    pending: Vec<NewFacet>,
    pairs: Vec<(u32, u8, u32, u8)>,
    orphans: Vec<u32>,
    /// Facets created so far (the initial seven included).
    pub created_total: usize,
    /// Visibility tests so far.
    pub tests_total: usize,
}

/// Largest absolute coordinate of `points`.
pub(crate) fn scale_of(points: &[Point]) -> f64 {
    let mut s = 0.0_f64;
    for p in points {
        for x in p {
            s = s.max(x.abs());
        }
    }
    s
}

impl Hull {
    /// The hull of an initial simplex of `points` (seven points spread as widely as a
    /// greedy choice finds), with no other point added yet. `track_outside` assigns every
    /// other point outside the simplex to a facet, as [`Hull::complete`] needs.
    pub fn new(
        points: Vec<Point>,
        tol: Tolerances,
        track_outside: bool,
    ) -> Result<Self, HullError> {
        let scale = scale_of(&points);
        let simplex = initial_simplex(&points, tol.flat * scale)?;
        let mut interior = [0.0; DIM];
        for &i in &simplex {
            for (c, x) in interior.iter_mut().zip(&points[i as usize]) {
                *c += x / (DIM + 1) as f64;
            }
        }
        let mut hull = Hull {
            points,
            facets: Vec::with_capacity(1024),
            outside: Vec::new(),
            free: Vec::new(),
            interior,
            tol: tol.coplanar * scale,
            reflex: tol.reflex * scale,
            skip: tol.skip * scale,
            skipped: 0.0,
            epoch: 0,
            track_outside,
            visible: Vec::new(),
            horizon: Vec::new(),
            created: Vec::new(),
            subridges: Vec::new(),
            table: Vec::new(),
            pending: Vec::new(),
            pairs: Vec::new(),
            orphans: Vec::new(),
            created_total: DIM + 1,
            tests_total: 0,
        };
        // Facet j leaves out simplex vertex j; its ridge opposite simplex vertex v is
        // shared with facet v.
        for j in 0..=DIM {
            let mut verts = [0u32; DIM];
            let mut nb = [0u32; DIM];
            let mut k = 0;
            for (v, &s) in simplex.iter().enumerate() {
                if v != j {
                    verts[k] = s;
                    nb[k] = v as u32;
                    k += 1;
                }
            }
            let (normal, offset) = hull
                .hyperplane(&verts)
                .ok_or(HullError::Inconsistent("flat initial simplex"))?;
            hull.facets.push(Facet::new(verts, nb, normal, offset));
        }
        if track_outside {
            hull.outside.resize(DIM + 1, Vec::new());
            let in_simplex = |i: u32| simplex.contains(&i);
            for i in 0..hull.points.len() as u32 {
                if in_simplex(i) {
                    continue;
                }
                let p = hull.points[i as usize];
                for f in 0..=DIM {
                    if hull.distance(f as u32, &p) > hull.tol {
                        hull.outside[f].push(i);
                        break;
                    }
                }
            }
        }
        Ok(hull)
    }

    /// The points the hull is built on.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The absolute coplanarity tolerance τ.
    pub fn tolerance(&self) -> f64 {
        self.tol
    }

    /// The facet in slot `id` (alive or not).
    pub fn facet(&self, id: u32) -> &Facet {
        &self.facets[id as usize]
    }

    /// Ids of the live facets.
    pub fn live_facets(&self) -> impl Iterator<Item = u32> + '_ {
        self.facets
            .iter()
            .enumerate()
            .filter(|(_, f)| f.alive)
            .map(|(i, _)| i as u32)
    }

    /// Ids of the facets created by the last [`Hull::add_point`].
    pub fn last_created(&self) -> &[u32] {
        &self.created
    }

    /// Signed distance of `p` beyond facet `f`'s hyperplane.
    #[inline]
    fn distance(&self, f: u32, p: &Point) -> f64 {
        let f = &self.facets[f as usize];
        dot(&f.normal, p) - f.offset
    }

    /// Grows the hull until no point is outside it (Quickhull: each step adds the point
    /// furthest outside some facet). Needs `track_outside`.
    ///
    /// A point whose insertion fails its checks is deferred and tried again once the
    /// others are in; if it still fails, it is dropped when it is within
    /// [`Tolerances::skip`] of the hull (the hull then misses at most that thin a
    /// sliver; [`Hull::skipped`] says how far out the furthest dropped point was), and
    /// the error is returned otherwise.
    pub fn complete(&mut self) -> Result<(), HullError> {
        debug_assert!(self.track_outside);
        let mut pending: Vec<u32> = self.live_facets().collect();
        let mut deferred: Vec<u32> = Vec::new();
        let mut retried = false;
        loop {
            while let Some(f) = pending.pop() {
                let facet = &self.facets[f as usize];
                let outside = &self.outside[f as usize];
                if !facet.alive || outside.is_empty() {
                    continue;
                }
                let mut best = (f64::NEG_INFINITY, 0usize);
                for (k, &i) in outside.iter().enumerate() {
                    let d = dot(&facet.normal, &self.points[i as usize]) - facet.offset;
                    if d > best.0 {
                        best = (d, k);
                    }
                }
                let point = outside[best.1];
                match self.add_point(point, f) {
                    Ok(()) => {
                        for &n in &self.created {
                            if !self.outside[n as usize].is_empty() {
                                pending.push(n);
                            }
                        }
                    }
                    Err(HullError::Inconsistent(_)) if !retried => {
                        self.outside[f as usize].swap_remove(best.1);
                        deferred.push(point);
                        pending.push(f);
                    }
                    Err(e) => return Err(e),
                }
            }
            if deferred.is_empty() {
                return Ok(());
            }
            // Once more for the deferred points, from the facet each is furthest beyond.
            retried = true;
            for q in std::mem::take(&mut deferred) {
                let x = self.points[q as usize];
                let (mut far, mut at) = (f64::NEG_INFINITY, NONE);
                for id in 0..self.facets.len() as u32 {
                    if self.facets[id as usize].alive {
                        let d = self.distance(id, &x);
                        if d > far {
                            (far, at) = (d, id);
                        }
                    }
                }
                if far <= self.tol {
                    continue;
                }
                match self.add_point(q, at) {
                    Ok(()) => pending.extend_from_slice(&self.created),
                    Err(HullError::Inconsistent(_)) if far <= self.skip => {
                        self.skipped = self.skipped.max(far);
                    }
                    Err(e) => return Err(e),
                }
            }
        }
    }

    /// How far outside the hull the furthest point dropped by [`Hull::complete`] was (0
    /// when none was).
    pub fn skipped(&self) -> f64 {
        self.skipped
    }

    /// The volume of the hull: the sum over facets of the simplex cones from the
    /// interior point, `|det[v_k − c]| / 6!`.
    pub fn volume(&self) -> f64 {
        let mut total = 0.0;
        for f in self.facets.iter().filter(|f| f.alive) {
            let mut m = [[0.0; DIM]; DIM];
            for (row, &v) in m.iter_mut().zip(&f.verts) {
                let p = &self.points[v as usize];
                for j in 0..DIM {
                    row[j] = p[j] - self.interior[j];
                }
            }
            total += det6(m).abs();
        }
        total / 720.0
    }

    /// Adds point `p`, which must be more than τ beyond facet `start`: removes every
    /// facet that `p` is on or beyond (found by a search over neighbours from `start`)
    /// and cones the horizon to `p`. In Quickhull mode the removed facets' outside points
    /// are handed to the new facets (or dropped when inside).
    pub fn add_point(&mut self, p: u32, start: u32) -> Result<(), HullError> {
        self.epoch = self.epoch.wrapping_add(1);
        let epoch = self.epoch;
        let point = self.points[p as usize];
        self.visible.clear();
        self.horizon.clear();
        self.created.clear();
        self.subridges.clear();

        {
            let s = &mut self.facets[start as usize];
            s.visit = epoch;
            s.visible = true;
            s.dist = dot(&s.normal, &point) - s.offset;
        }
        self.visible.push(start);
        let mut i = 0;
        while i < self.visible.len() {
            let f = self.visible[i];
            i += 1;
            for k in 0..DIM {
                let g = self.facets[f as usize].nb[k];
                let facet_g = &mut self.facets[g as usize];
                if facet_g.visit != epoch {
                    facet_g.visit = epoch;
                    self.tests_total += 1;
                    facet_g.dist = dot(&facet_g.normal, &point) - facet_g.offset;
                    facet_g.visible = facet_g.dist > -self.tol;
                    if facet_g.visible {
                        self.visible.push(g);
                    }
                }
                if !facet_g.visible {
                    self.horizon.push((f, k as u8, g));
                }
            }
        }
        if self.horizon.is_empty() {
            return Err(HullError::Inconsistent("the point sees the whole hull"));
        }

        // One new facet per horizon ridge: [p, the ridge's five vertices, sorted]. Nothing
        // is changed until every check has passed, so a failed insertion leaves the hull
        // as it was (Quickhull then defers the point, see `complete`).
        self.pending.clear();
        for h in 0..self.horizon.len() {
            let (f, k, g) = self.horizon[h];
            let old = &self.facets[f as usize];
            let facet_g = &self.facets[g as usize];
            let mut ridge = [0u32; DIM - 1];
            let mut n = 0;
            for (j, &v) in old.verts.iter().enumerate() {
                if j != k as usize {
                    ridge[n] = v;
                    n += 1;
                }
            }
            sort5(&mut ridge);
            let mut verts = [p; DIM];
            verts[1..].copy_from_slice(&ridge);
            let (normal, offset) = self
                .pencil_hyperplane(&verts, old, facet_g)
                .or_else(|| self.hyperplane(&verts))
                .ok_or(HullError::Inconsistent("a new facet is flat"))?;
            // The old hull across the ridge must stay inside the new facet.
            let Some(slot) = facet_g.nb.iter().position(|&x| x == f) else {
                return Err(HullError::Inconsistent("neighbours disagree"));
            };
            let opposite = &self.points[facet_g.verts[slot] as usize];
            if dot(&normal, opposite) - offset > self.reflex {
                return Err(HullError::Inconsistent("a horizon ridge is concave"));
            }
            self.pending.push(NewFacet {
                verts,
                normal,
                offset,
                across: g,
                slot: slot as u8,
            });
            for s in 1..DIM {
                let mut key = 0u128;
                for (j, &v) in ridge.iter().enumerate() {
                    if j + 1 != s {
                        key = (key << 32) | v as u128;
                    }
                }
                self.subridges.push((key, h as u32, s as u8));
            }
        }

        // The new facets' other ridges (through p) pair up over the horizon's
        // four-vertex faces; each must be shared by exactly two new facets.
        self.pair_subridges()?;

        // Commit: store the new facets and link them.
        for h in 0..self.pending.len() {
            let NewFacet {
                verts,
                normal,
                offset,
                across,
                slot,
            } = self.pending[h];
            let id = self.allocate(verts, normal, offset, across);
            self.facets[across as usize].nb[slot as usize] = id;
            self.created.push(id);
            self.created_total += 1;
        }
        for q in 0..self.pairs.len() {
            let (a, sa, b, sb) = self.pairs[q];
            let (ida, idb) = (self.created[a as usize], self.created[b as usize]);
            self.facets[ida as usize].nb[sa as usize] = idb;
            self.facets[idb as usize].nb[sb as usize] = ida;
        }

        // Remove the visible facets; in Quickhull mode hand their outside points on.
        for v in 0..self.visible.len() {
            let f = self.visible[v];
            self.facets[f as usize].alive = false;
            if self.track_outside {
                self.orphans.append(&mut self.outside[f as usize]);
            }
            self.free.push(f);
        }
        if self.track_outside {
            let orphans = std::mem::take(&mut self.orphans);
            for &q in &orphans {
                if q == p {
                    continue;
                }
                let x = self.points[q as usize];
                for &n in &self.created {
                    self.tests_total += 1;
                    if self.distance(n, &x) > self.tol {
                        self.outside[n as usize].push(q);
                        break;
                    }
                }
            }
            self.orphans = orphans;
            self.orphans.clear();
        }
        Ok(())
    }

    /// Pairs the new facets across their ridges through the new point, into `pairs`
    /// (indices into `pending` and slots): the entries of `subridges` with equal keys
    /// (the four horizon vertices of such a ridge) must come in pairs, found with an
    /// open-addressing hash table.
    fn pair_subridges(&mut self) -> Result<(), HullError> {
        self.pairs.clear();
        const EMPTY: u128 = u128::MAX;
        let size = (2 * self.subridges.len()).next_power_of_two().max(16);
        let shift = 64 - size.trailing_zeros();
        self.table.clear();
        self.table.resize(size, (EMPTY, NONE, 0));
        let mask = size - 1;
        let mut unmatched = 0usize;
        for &(key, id, slot) in &self.subridges {
            let folded = (key as u64) ^ ((key >> 64) as u64).rotate_left(17);
            let mut h = (folded.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> shift) as usize;
            loop {
                let entry = &mut self.table[h];
                if entry.0 == EMPTY {
                    *entry = (key, id, slot);
                    unmatched += 1;
                    break;
                }
                if entry.0 == key {
                    if entry.1 == NONE {
                        return Err(HullError::Inconsistent(
                            "the horizon is not a closed surface",
                        ));
                    }
                    let (other, other_slot) = (entry.1, entry.2);
                    entry.1 = NONE;
                    unmatched -= 1;
                    self.pairs.push((other, other_slot, id, slot));
                    break;
                }
                h = (h + 1) & mask;
            }
        }
        if unmatched != 0 {
            return Err(HullError::Inconsistent(
                "the horizon is not a closed surface",
            ));
        }
        Ok(())
    }

    /// Stores a new facet (in a freed slot when there is one) with neighbour `across`
    /// opposite `verts[0]` and the others unset.
    fn allocate(&mut self, verts: [u32; DIM], normal: Point, offset: f64, across: u32) -> u32 {
        let mut nb = [NONE; DIM];
        nb[0] = across;
        if let Some(id) = self.free.pop() {
            let f = &mut self.facets[id as usize];
            f.verts = verts;
            f.nb = nb;
            f.normal = normal;
            f.offset = offset;
            f.alive = true;
            f.generation = f.generation.wrapping_add(1);
            f.visible = false;
            if self.track_outside {
                self.outside[id as usize].clear();
            }
            id
        } else {
            self.facets.push(Facet::new(verts, nb, normal, offset));
            if self.track_outside {
                self.outside.push(Vec::new());
            }
            (self.facets.len() - 1) as u32
        }
    }

    /// The hyperplane of the new facet `verts` = [p, ridge] built on the ridge between
    /// the removed facet `old` and the kept facet `kept`, from their hyperplanes: the
    /// normals of hyperplanes through the ridge span a plane, which holds `n_old` and
    /// `n_kept`; the one through `p` is `d_old n_kept − d_kept n_old` with `d` the
    /// signed distances of `p` (a positive combination, since `d_kept < −τ`). Checked:
    /// `None` (and the caller solves for it) unless the hyperplane passes within τ/100
    /// of all six vertices with the interior point inside.
    fn pencil_hyperplane(
        &self,
        verts: &[u32; DIM],
        old: &Facet,
        kept: &Facet,
    ) -> Option<(Point, f64)> {
        let (a, b) = (old.dist, -kept.dist);
        let mut u = [0.0; DIM];
        for ((x, k), o) in u.iter_mut().zip(&kept.normal).zip(&old.normal) {
            *x = a * k + b * o;
        }
        let norm = dot(&u, &u).sqrt();
        if !(norm > 0.0) {
            return None;
        }
        for x in &mut u {
            *x /= norm;
        }
        let mut values = [0.0; DIM];
        let mut offset = 0.0;
        for (value, &v) in values.iter_mut().zip(verts) {
            *value = dot(&u, &self.points[v as usize]);
            offset += *value;
        }
        offset /= DIM as f64;
        let bound = 0.01 * self.tol;
        if values.iter().any(|x| (x - offset).abs() > bound) || dot(&u, &self.interior) >= offset {
            return None;
        }
        Some((u, offset))
    }

    /// The hyperplane through the six points `verts`, oriented with the interior point on
    /// its inner side; `None` when they span less than five dimensions (relative to
    /// rounding).
    fn hyperplane(&self, verts: &[u32; DIM]) -> Option<(Point, f64)> {
        let pts = verts.map(|v| &self.points[v as usize]);
        let normal = normal_through(&pts)?;
        let mut offset = 0.0;
        for p in &pts {
            offset += dot(&normal, p);
        }
        offset /= DIM as f64;
        if dot(&normal, &self.interior) > offset {
            Some((normal.map(|x| -x), -offset))
        } else {
            Some((normal, offset))
        }
    }
}

/// The unit normal (either sign) of the hyperplane through six points: the null vector
/// of the 5×6 matrix of differences `p_k − p_0`, by Gaussian elimination with full
/// pivoting; `None` when a pivot falls below 1e-13 × the first (rank below five).
pub(crate) fn normal_through(pts: &[&Point; DIM]) -> Option<Point> {
    let mut a = [[0.0; DIM]; DIM - 1];
    for (row, p) in a.iter_mut().zip(&pts[1..]) {
        for j in 0..DIM {
            row[j] = p[j] - pts[0][j];
        }
    }
    let mut cols = [0usize, 1, 2, 3, 4, 5];
    let mut first = 0.0;
    for r in 0..DIM - 1 {
        let (mut pi, mut pj, mut best) = (r, r, -1.0);
        for (i, row) in a.iter().enumerate().skip(r) {
            for (j, &c) in cols.iter().enumerate().skip(r) {
                let v = row[c].abs();
                if v > best {
                    (pi, pj, best) = (i, j, v);
                }
            }
        }
        if r == 0 {
            first = best;
            if first <= 0.0 || !first.is_finite() {
                return None;
            }
        } else if best <= 1e-13 * first {
            return None;
        }
        a.swap(r, pi);
        cols.swap(r, pj);
        let pivot_row = a[r];
        let pivot = pivot_row[cols[r]];
        for row in a.iter_mut().skip(r + 1) {
            let factor = row[cols[r]] / pivot;
            if factor != 0.0 {
                for &c in &cols[r..] {
                    row[c] -= factor * pivot_row[c];
                }
            }
        }
    }
    let mut u = [0.0; DIM];
    u[cols[DIM - 1]] = 1.0;
    for r in (0..DIM - 1).rev() {
        let mut s = 0.0;
        for &c in &cols[r + 1..] {
            s += a[r][c] * u[c];
        }
        u[cols[r]] = -s / a[r][cols[r]];
    }
    let norm = dot(&u, &u).sqrt();
    if !norm.is_finite() || norm == 0.0 {
        return None;
    }
    Some(u.map(|x| x / norm))
}

/// Sorts five ids (insertion sort: the general sort is slower for five).
#[inline]
fn sort5(a: &mut [u32; DIM - 1]) {
    for i in 1..a.len() {
        let x = a[i];
        let mut j = i;
        while j > 0 && a[j - 1] > x {
            a[j] = a[j - 1];
            j -= 1;
        }
        a[j] = x;
    }
}

/// Determinant of a 6×6 matrix by Gaussian elimination with partial pivoting.
pub(crate) fn det6(mut m: [[f64; DIM]; DIM]) -> f64 {
    let mut det = 1.0;
    for c in 0..DIM {
        let mut p = c;
        for r in c + 1..DIM {
            if m[r][c].abs() > m[p][c].abs() {
                p = r;
            }
        }
        if m[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            m.swap(p, c);
            det = -det;
        }
        let pivot_row = m[c];
        det *= pivot_row[c];
        for row in m.iter_mut().skip(c + 1) {
            let factor = row[c] / pivot_row[c];
            for j in c + 1..DIM {
                row[j] -= factor * pivot_row[j];
            }
        }
    }
    det
}

/// Seven points spanning 6-D, chosen greedily: the point furthest from the centroid,
/// then each time the point furthest from the affine span of those chosen so far.
/// [`HullError::Flat`] when that distance falls to `flat` or below.
fn initial_simplex(points: &[Point], flat: f64) -> Result<[u32; DIM + 1], HullError> {
    if points.is_empty() {
        return Err(HullError::Flat { rank: 0 });
    }
    let mut centroid = [0.0; DIM];
    for p in points {
        for (c, x) in centroid.iter_mut().zip(p) {
            *c += x / points.len() as f64;
        }
    }
    let furthest = |from: &Point| -> usize {
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, p) in points.iter().enumerate() {
            let mut d = 0.0;
            for j in 0..DIM {
                d += (p[j] - from[j]) * (p[j] - from[j]);
            }
            if d > best.0 {
                best = (d, i);
            }
        }
        best.1
    };
    let i0 = furthest(&centroid);
    let origin = points[i0];
    let mut chosen = [i0 as u32; DIM + 1];
    let mut basis: Vec<Point> = Vec::with_capacity(DIM);
    for k in 0..DIM {
        let mut best = (f64::NEG_INFINITY, 0usize, [0.0; DIM]);
        for (i, p) in points.iter().enumerate() {
            let mut r = [0.0; DIM];
            for j in 0..DIM {
                r[j] = p[j] - origin[j];
            }
            for b in &basis {
                let c = dot(&r, b);
                for j in 0..DIM {
                    r[j] -= c * b[j];
                }
            }
            let d = dot(&r, &r);
            if d > best.0 {
                best = (d, i, r);
            }
        }
        let length = best.0.sqrt();
        if !(length > flat) {
            return Err(HullError::Flat { rank: k });
        }
        basis.push(best.2.map(|x| x / length));
        chosen[k + 1] = best.1 as u32;
    }
    Ok(chosen)
}

/// A min-heap entry of facets by offset (ties by id), for the ε search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ByOffset {
    /// The facet's offset when it was pushed.
    pub offset: f64,
    /// The facet's slot.
    pub id: u32,
    /// The slot's generation when pushed.
    pub generation: u32,
}

impl Eq for ByOffset {}

impl Ord for ByOffset {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap and we want the smallest offset first.
        other
            .offset
            .total_cmp(&self.offset)
            .then_with(|| other.id.cmp(&self.id))
    }
}

impl PartialOrd for ByOffset {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
