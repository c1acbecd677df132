//! A disk with a pocket open on top near its rim (the `create` object: an iRobot-Create-like
//! body with its dust-bin cavity), its exact surface and its convex collision pieces.
//!
//! Frame: origin at the centre of the bottom face, z up; the disk fills `ρ ≤ radius`,
//! `0 ≤ z ≤ height`. The pocket is centred on the −x axis. In the plane it is the set
//! `P = {r₁ < ρ < r₂} ∩ {p·τ₊ < −w} ∩ {p·τ₋ > w}` (a kidney-like annular sector): the two
//! arcs follow the rim and the two side walls are the planes at distance `w` from the axis
//! with tangents `τ± = (−sin φ±, cos φ±)` at `φ± = π ± (k + 1)·2π/N`, where `N` is
//! `spokes`, `k` is `pocket_spokes` and `w` the spokes' half width (see
//! [`PocketedDisk::primitives`]); the pocket goes from the top down to `height − depth`.
use super::mesh::TriMesh;
use super::primitive::Primitive;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A disk with a pocket (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PocketedDisk {
    /// Disk radius (m).
    pub radius: f64,
    /// Disk height (m).
    pub height: f64,
    /// Pocket depth from the top (m).
    pub depth: f64,
    /// Inner radius `r₁` of the pocket (m).
    pub pocket_inner: f64,
    /// Outer radius `r₂` of the pocket (m).
    pub pocket_outer: f64,
    /// Number `N` of radial box spokes forming the layer cut by the pocket.
    pub spokes: usize,
    /// The spokes `i = −k..=k` around the −x axis are cut by the pocket.
    pub pocket_spokes: usize,
}

type P2 = [f64; 2];

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl PocketedDisk {
    /// Angle between neighbouring spokes.
    fn spoke_angle(&self) -> f64 {
        2.0 * PI / self.spokes as f64
    }

    /// Apothem of the spokes' outer faces: the regular polygon whose error against the
    /// rim circle is balanced in and out.
    fn apothem(&self) -> f64 {
        let c = (PI / self.spokes as f64).cos();
        self.radius * 2.0 * c / (1.0 + c)
    }

    /// The spokes' half width `w`: neighbouring outer faces meet at the polygon's corners.
    pub fn half_width(&self) -> f64 {
        self.apothem() * (PI / self.spokes as f64).tan()
    }

    /// Angles `φ+ , φ−` of the two spokes whose sides bound the pocket.
    fn side_angles(&self) -> (f64, f64) {
        let a = (self.pocket_spokes + 1) as f64 * self.spoke_angle();
        (PI + a, PI - a)
    }

    fn tangent(phi: f64) -> P2 {
        [-phi.sin(), phi.cos()]
    }

    /// Whether the plane point `p` lies in the pocket's outline.
    pub fn in_pocket(&self, p: P2) -> bool {
        let (pp, pm) = self.side_angles();
        let w = self.half_width();
        let rho = p[0].hypot(p[1]);
        rho > self.pocket_inner
            && rho < self.pocket_outer
            && dot(p, Self::tangent(pp)) < -w
            && dot(p, Self::tangent(pm)) > w
    }

    /// Distance from the plane point `p` (inside the outline) to the outline's boundary.
    pub fn pocket_clearance(&self, p: P2) -> f64 {
        let (pp, pm) = self.side_angles();
        let w = self.half_width();
        let rho = p[0].hypot(p[1]);
        (rho - self.pocket_inner)
            .min(self.pocket_outer - rho)
            .min(-w - dot(p, Self::tangent(pp)))
            .min(dot(p, Self::tangent(pm)) - w)
    }

    /// The four corners of the pocket's outline: inner and outer arcs on the `φ+` side,
    /// then on the `φ−` side.
    fn corners(&self) -> [P2; 4] {
        let (pp, pm) = self.side_angles();
        let w = self.half_width();
        let corner = |phi: f64, sign: f64, r: f64| {
            let s = (r * r - w * w).sqrt();
            let t = Self::tangent(phi);
            [
                sign * w * t[0] + s * phi.cos(),
                sign * w * t[1] + s * phi.sin(),
            ]
        };
        [
            corner(pp, -1.0, self.pocket_inner),
            corner(pp, -1.0, self.pocket_outer),
            corner(pm, 1.0, self.pocket_inner),
            corner(pm, 1.0, self.pocket_outer),
        ]
    }

    /// A point inside the pocket from which its outline is star-shaped.
    fn pocket_centre(&self) -> P2 {
        [-(0.35 * self.pocket_inner + 0.65 * self.pocket_outer), 0.0]
    }

    /// Where the ray from `c` along the unit vector `u` leaves the pocket outline.
    fn pocket_exit(&self, c: P2, u: P2) -> P2 {
        let (pp, pm) = self.side_angles();
        let w = self.half_width();
        let cu = dot(c, u);
        let cc = dot(c, c);
        let mut t = -cu + (cu * cu - cc + self.pocket_outer.powi(2)).sqrt();
        let disc = cu * cu - cc + self.pocket_inner.powi(2);
        if disc >= 0.0 {
            let ti = -cu - disc.sqrt();
            if ti > 0.0 {
                t = t.min(ti);
            }
        }
        for (phi, off) in [(pp, -w), (pm, w)] {
            let tau = Self::tangent(phi);
            let ut = dot(u, tau);
            if ut.abs() > 1e-15 {
                let ts = (off - dot(c, tau)) / ut;
                if ts > 0.0 {
                    t = t.min(ts);
                }
            }
        }
        [c[0] + t * u[0], c[1] + t * u[1]]
    }

    /// Where the ray from `c` (inside the disk) along `u` meets the rim circle.
    fn rim_exit(&self, c: P2, u: P2) -> P2 {
        let cu = dot(c, u);
        let t = -cu + (cu * cu - dot(c, c) + self.radius.powi(2)).sqrt();
        [c[0] + t * u[0], c[1] + t * u[1]]
    }

    /// The exact surface, closed and outward-facing, with edges at most about `max_edge`.
    /// Built on rays from a point inside the pocket: each ray gives a vertex on the pocket
    /// outline and one on the rim (the four outline corners are rays), so the top face,
    /// pocket walls, pocket floor, rim wall and bottom share their boundary vertices.
    pub fn mesh(&self, max_edge: f64) -> TriMesh {
        let steps = |len: f64| ((len / max_edge).ceil() as usize).max(1);
        let c = self.pocket_centre();
        let dir = |a: f64| [a.cos(), a.sin()];
        let mut corner_angles: Vec<f64> = self
            .corners()
            .iter()
            .map(|q| (q[1] - c[1]).atan2(q[0] - c[0]).rem_euclid(2.0 * PI))
            .collect();
        corner_angles.sort_by(f64::total_cmp);
        let mut angles = Vec::new();
        for k in 0..4 {
            let a0 = corner_angles[k];
            let a1 = if k == 3 {
                corner_angles[0] + 2.0 * PI
            } else {
                corner_angles[k + 1]
            };
            // Subdivide evenly in the larger of the outline's and the rim's arc length, so
            // that both get short edges.
            let fine = 2000;
            let mut cum = vec![0.0];
            for j in 0..fine {
                let (ta, tb) = (
                    a0 + (a1 - a0) * j as f64 / fine as f64,
                    a0 + (a1 - a0) * (j + 1) as f64 / fine as f64,
                );
                let (pa, pb) = (self.pocket_exit(c, dir(ta)), self.pocket_exit(c, dir(tb)));
                let (ra, rb) = (self.rim_exit(c, dir(ta)), self.rim_exit(c, dir(tb)));
                let dl = (pb[0] - pa[0])
                    .hypot(pb[1] - pa[1])
                    .max((rb[0] - ra[0]).hypot(rb[1] - ra[1]));
                cum.push(cum[j] + dl);
            }
            let n = steps(cum[fine]);
            for j in 0..n {
                let target = cum[fine] * j as f64 / n as f64;
                let i = cum.partition_point(|&x| x <= target).clamp(1, fine);
                let f = (target - cum[i - 1]) / (cum[i] - cum[i - 1]).max(1e-300);
                angles.push(a0 + (a1 - a0) * ((i - 1) as f64 + f) / fine as f64);
            }
        }
        let inner: Vec<P2> = angles
            .iter()
            .map(|&a| self.pocket_exit(c, dir(a)))
            .collect();
        let outer: Vec<P2> = angles.iter().map(|&a| self.rim_exit(c, dir(a))).collect();
        let (h, zf) = (self.height, self.height - self.depth);
        let mut m = TriMesh::default();
        let ring = |m: &mut TriMesh, pts: &[P2], z: f64| -> Vec<u32> {
            pts.iter().map(|p| m.push_vertex([p[0], p[1], z])).collect()
        };
        // Top face: rings from the rim (outside) in to the outline, normal +z.
        let longest = inner
            .iter()
            .zip(&outer)
            .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
            .fold(0.0, f64::max);
        let nt = steps(longest);
        let top_rim = ring(&mut m, &outer, h);
        let mut prev = top_rim.clone();
        for k in (1..nt).rev() {
            let f = k as f64 / nt as f64;
            let pts: Vec<P2> = inner
                .iter()
                .zip(&outer)
                .map(|(a, b)| [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])])
                .collect();
            let next = ring(&mut m, &pts, h);
            m.strip(&prev, &next, true);
            prev = next;
        }
        let top_pocket = ring(&mut m, &inner, h);
        m.strip(&prev, &top_pocket, true);
        // Pocket walls, top to bottom (normal into the pocket), then the floor.
        let nd = steps(self.depth);
        let mut prev = top_pocket;
        for k in 1..=nd {
            let next = ring(&mut m, &inner, h - self.depth * k as f64 / nd as f64);
            m.strip(&prev, &next, true);
            prev = next;
        }
        let floor_rings = steps(self.pocket_outer - self.pocket_inner);
        m.fill_star(&prev, [c[0], c[1], zf], floor_rings);
        // Rim wall, bottom to top (normal outwards), then the bottom face.
        let nh = steps(h);
        let bottom = ring(&mut m, &outer, 0.0);
        let mut prev = bottom.clone();
        for k in 1..nh {
            let next = ring(&mut m, &outer, h * k as f64 / nh as f64);
            m.strip(&prev, &next, true);
            prev = next;
        }
        m.strip(&prev, &top_rim, true);
        let reversed: Vec<u32> = bottom.iter().rev().copied().collect();
        m.fill_star(&reversed, [0.0; 3], steps(self.radius));
        m
    }

    /// The collision pieces: a cylinder for the layer below the pocket floor and, above it,
    /// `N` box spokes, each `2w` wide from just behind the axis out to the polygon
    /// apothem (their union is the regular `N`-gon around the rim, within ±0.2 mm of
    /// the circle at 64 spokes). The `2k + 1` spokes around −x are cut into an inner piece
    /// (up to `r₁`) and an outer piece (from `r₂`); the uncut spokes' sides are the pocket's
    /// side walls, and the cut ends reproduce the arcs within half a millimetre.
    pub fn primitives(&self) -> Vec<Primitive> {
        let zf = self.height - self.depth;
        let mut out = vec![Primitive::Cylinder {
            from: [0.0; 3],
            to: [0.0, 0.0, zf],
            radius: self.radius,
        }];
        let (w, ro) = (self.half_width(), self.apothem());
        let hz = self.depth / 2.0;
        let zc = zf + hz;
        let k = self.pocket_spokes as isize;
        for i in 0..self.spokes as isize {
            let j = if i > self.spokes as isize / 2 {
                i - self.spokes as isize
            } else {
                i
            };
            let phi = PI + i as f64 * self.spoke_angle();
            let pieces: &[(f64, f64)] = if j.abs() <= k {
                &[(-w, self.pocket_inner), (self.pocket_outer, ro)]
            } else {
                &[(-w, ro)]
            };
            let half = phi / 2.0;
            let quat = [half.cos(), 0.0, 0.0, half.sin()];
            for &(s0, s1) in pieces {
                let s = (s0 + s1) / 2.0;
                out.push(Primitive::Box {
                    center: [s * phi.cos(), s * phi.sin(), zc],
                    half_extents: [(s1 - s0) / 2.0, w, hz],
                    quat,
                });
            }
        }
        out
    }

    /// Area of the pocket's outline (m²).
    pub fn pocket_area(&self) -> f64 {
        // Half the angular span at radius ρ is (k + 1)·2π/N − asin(w/ρ).
        let a = (self.pocket_spokes + 1) as f64 * self.spoke_angle();
        let w = self.half_width();
        let n = 4000;
        let (r1, r2) = (self.pocket_inner, self.pocket_outer);
        (0..n)
            .map(|i| {
                let r = r1 + (r2 - r1) * (i as f64 + 0.5) / n as f64;
                2.0 * r * (a - (w / r).asin()) * (r2 - r1) / n as f64
            })
            .sum()
    }

    /// Perimeter of the pocket's outline (m).
    pub fn pocket_perimeter(&self) -> f64 {
        let a = (self.pocket_spokes + 1) as f64 * self.spoke_angle();
        let w = self.half_width();
        let (r1, r2) = (self.pocket_inner, self.pocket_outer);
        let side = (r2 * r2 - w * w).sqrt() - (r1 * r1 - w * w).sqrt();
        2.0 * side + 2.0 * r2 * (a - (w / r2).asin()) + 2.0 * r1 * (a - (w / r1).asin())
    }
}
