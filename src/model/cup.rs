//! Open cups: solids of revolution about the z axis with a flat base, a wall of constant
//! (normal) thickness and a flat rim, described by the inner radius as a function of
//! height. From the description come the exact surface (a revolved profile) and the
//! collision pieces: MuJoCo collides a mesh as its convex hull, so the hollow is made of
//! convex pieces, a base cylinder and rings of thin boxes that follow the inner wall.
//!
//! Frame: origin at the centre of the bottom of the base, z up along the axis. The base
//! fills `0 ≤ z ≤ base`, the inner wall runs from the floor `z = base` to the rim
//! `z = height`.
use super::mesh::TriMesh;
use super::primitive::Primitive;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Boxes around the axis in each ring of wall boxes.
pub const CUP_SEGMENTS: usize = 32;

/// Largest distance (m) between the inner profile and the chord of one ring of wall boxes.
pub const CUP_BAND_SAG: f64 = 0.0004;

/// The inner wall's radius as a function of height (`z` from the floor to the rim).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CupProfile {
    /// A cylinder.
    Straight {
        /// Inner radius (m).
        radius: f64,
    },
    /// A cone frustum, radius linear in height.
    Tapered {
        /// Inner radius at the floor (m).
        bottom: f64,
        /// Inner radius at the rim (m).
        top: f64,
    },
    /// Half an ellipse: `r(z) = rim·√(1 − ((height − z)/b)²)`, vertical at the rim, with
    /// `b` chosen so that the flat floor has radius `floor`.
    Bowl {
        /// Inner radius at the rim (m).
        rim: f64,
        /// Radius of the flat floor (m).
        floor: f64,
    },
    /// Narrower in the middle: half-cosine blends from `bottom` (at the floor) to `waist`
    /// (at `waist_height`) and from there to `top` (at the rim), vertical at all three.
    Waisted {
        /// Inner radius at the floor (m).
        bottom: f64,
        /// Smallest inner radius (m).
        waist: f64,
        /// Inner radius at the rim (m).
        top: f64,
        /// Height of the waist above the origin (m).
        waist_height: f64,
    },
}

/// An open cup (see the module doc for the frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CupShape {
    /// The inner wall.
    pub profile: CupProfile,
    /// Height of the rim above the bottom (m).
    pub height: f64,
    /// Wall thickness, normal to the wall (m).
    pub wall: f64,
    /// Base thickness; the inner floor is at `z = base` (m).
    pub base: f64,
}

impl CupShape {
    /// Inner radius and its derivative `dr/dz` at height `z`, clamped to `[base, height]`.
    fn inner(&self, z: f64) -> (f64, f64) {
        let z = z.clamp(self.base, self.height);
        let (z0, h) = (self.base, self.height);
        match self.profile {
            CupProfile::Straight { radius } => (radius, 0.0),
            CupProfile::Tapered { bottom, top } => {
                let k = (top - bottom) / (h - z0);
                (bottom + k * (z - z0), k)
            }
            CupProfile::Bowl { rim, floor } => {
                let b = (h - z0) / (1.0 - (floor / rim).powi(2)).sqrt();
                let u = (h - z) / b;
                let s = (1.0 - u * u).max(0.0).sqrt();
                (rim * s, if s > 0.0 { rim * u / (b * s) } else { 0.0 })
            }
            CupProfile::Waisted {
                bottom,
                waist,
                top,
                waist_height: zw,
            } => {
                if z <= zw {
                    let l = zw - z0;
                    let s = (z - z0) / l;
                    (
                        waist + (bottom - waist) * (1.0 + (PI * s).cos()) / 2.0,
                        -(bottom - waist) * PI * (PI * s).sin() / (2.0 * l),
                    )
                } else {
                    let l = h - zw;
                    let s = (z - zw) / l;
                    (
                        waist + (top - waist) * (1.0 - (PI * s).cos()) / 2.0,
                        (top - waist) * PI * (PI * s).sin() / (2.0 * l),
                    )
                }
            }
        }
    }

    /// Inner radius at height `z` (m), or `None` outside the hollow (below the floor or
    /// above the rim).
    pub fn inner_radius_at(&self, z: f64) -> Option<f64> {
        (self.base..=self.height)
            .contains(&z)
            .then(|| self.inner(z).0)
    }

    /// Outer radius at height `z ∈ [0, height]`: the inner wall pushed out by `wall`
    /// along its normal (`r + wall·√(1 + r'²)`), vertical below the floor.
    pub fn outer_radius_at(&self, z: f64) -> f64 {
        let (r, dr) = self.inner(z.max(self.base));
        r + self.wall * (1.0 + dr * dr).sqrt()
    }

    /// Height of the rim (m).
    pub fn rim_height(&self) -> f64 {
        self.height
    }

    /// Height of the inner floor (m).
    pub fn floor_height(&self) -> f64 {
        self.base
    }

    /// The closed profile `[(ρ, z)]` of the solid, counter-clockwise from the bottom centre:
    /// base bottom, outer wall, rim, inner wall (downwards), floor back to the axis. Edges
    /// are at most `max_edge` long; every vertex lies on the exact surface.
    pub fn profile(&self, max_edge: f64) -> Vec<[f64; 2]> {
        let steps = |len: f64| ((len / max_edge).ceil() as usize).max(1);
        let (z0, h) = (self.base, self.height);
        // Wall heights: uniform in z, fine enough for the steeper of the two walls.
        let fine = 2000;
        let (mut li, mut lo) = (0.0, 0.0);
        for k in 0..fine {
            let za = z0 + (h - z0) * k as f64 / fine as f64;
            let zb = z0 + (h - z0) * (k + 1) as f64 / fine as f64;
            li += (self.inner(zb).0 - self.inner(za).0).hypot(zb - za);
            lo += (self.outer_radius_at(zb) - self.outer_radius_at(za)).hypot(zb - za);
        }
        let nz = steps(li.max(lo));
        let zs: Vec<f64> = (0..=nz)
            .map(|k| z0 + (h - z0) * k as f64 / nz as f64)
            .collect();
        let r0 = self.outer_radius_at(0.0);
        let mut p = Vec::new();
        let n = steps(r0);
        p.extend((0..=n).map(|k| [r0 * k as f64 / n as f64, 0.0]));
        let n = steps(z0);
        p.extend((1..=n).map(|k| [r0, z0 * k as f64 / n as f64]));
        p.extend(zs[1..].iter().map(|&z| [self.outer_radius_at(z), z]));
        let (ro, ri) = (self.outer_radius_at(h), self.inner(h).0);
        let n = steps(ro - ri);
        p.extend((1..n).map(|k| [ro + (ri - ro) * k as f64 / n as f64, h]));
        p.extend(zs.iter().rev().map(|&z| [self.inner(z).0, z]));
        let rf = self.inner(z0).0;
        let n = steps(rf);
        p.extend((1..=n).map(|k| [rf * (1.0 - k as f64 / n as f64), z0]));
        p
    }

    /// The exact surface with edges at most about `max_edge`: closed, outward-facing.
    pub fn mesh(&self, max_edge: f64) -> TriMesh {
        let profile = self.profile(max_edge);
        let rmax = profile.iter().map(|q| q[0]).fold(0.0, f64::max);
        let around = ((2.0 * PI * rmax / max_edge).ceil() as usize).max(8);
        TriMesh::revolve(&profile, around)
    }

    /// Heights splitting the inner wall into bands whose chord stays within
    /// [`CUP_BAND_SAG`] of the profile (a single band for a straight or tapered wall).
    pub fn band_heights(&self) -> Vec<f64> {
        let (z0, h) = (self.base, self.height);
        if matches!(
            self.profile,
            CupProfile::Straight { .. } | CupProfile::Tapered { .. }
        ) {
            return vec![z0, h];
        }
        let step = 0.0005;
        let n = ((h - z0) / step).ceil() as usize;
        let zs: Vec<f64> = (0..=n)
            .map(|k| z0 + (h - z0) * k as f64 / n as f64)
            .collect();
        let pt = |z: f64| [self.inner(z).0, z];
        let sag = |a: usize, b: usize| {
            let (pa, pb) = (pt(zs[a]), pt(zs[b]));
            let d = [pb[0] - pa[0], pb[1] - pa[1]];
            let l = d[0].hypot(d[1]);
            (a..=b)
                .map(|k| {
                    let q = pt(zs[k]);
                    ((q[0] - pa[0]) * d[1] - (q[1] - pa[1]) * d[0]).abs() / l
                })
                .fold(0.0, f64::max)
        };
        let mut out = vec![z0];
        let mut a = 0;
        while a < n {
            let mut b = a + 1;
            while b < n && sag(a, b + 1) <= CUP_BAND_SAG {
                b += 1;
            }
            out.push(zs[b]);
            a = b;
        }
        out
    }

    /// The collision pieces: a cylinder for the base and, for each band of
    /// [`Self::band_heights`], a ring of [`CUP_SEGMENTS`] boxes whose inner faces are
    /// tangent planes of the band's chord cone. The inner faces sit on a regular polygon
    /// whose error against the circle is balanced in and out (±0.2 mm at 7 cm); each box is
    /// `wall` thick along the chord's normal and wide enough for neighbours to close the
    /// outside. Where the wall turns towards the hollow (the material on the outside of the
    /// bend) both boxes are lengthened to close the wedge between them.
    pub fn primitives(&self) -> Vec<Primitive> {
        let n = CUP_SEGMENTS;
        let c = (PI / n as f64).cos();
        let f = 2.0 * c / (1.0 + c);
        let zs = self.band_heights();
        let pts: Vec<[f64; 2]> = zs.iter().map(|&z| [f * self.inner(z).0, z]).collect();
        let dirs: Vec<[f64; 2]> = pts
            .windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
                let l = d[0].hypot(d[1]);
                [d[0] / l, d[1] / l]
            })
            .collect();
        // Extension at each joint k (between bands k − 1 and k).
        let ext: Vec<f64> = (0..pts.len())
            .map(|k| {
                if k == 0 {
                    // Into the base, keeping the box's outer corner above z = 0.
                    let d = dirs[0];
                    ((self.base - self.wall * d[0].max(0.0)) / d[1]).clamp(0.0, 0.001)
                } else if k == pts.len() - 1 {
                    0.0
                } else {
                    let (a, b) = (dirs[k - 1], dirs[k]);
                    let cross = a[0] * b[1] - a[1] * b[0];
                    let turn = cross.atan2(a[0] * b[0] + a[1] * b[1]);
                    if turn > 0.0 {
                        self.wall * (turn / 2.0).tan()
                    } else {
                        0.0
                    }
                }
            })
            .collect();
        let r_base = self.outer_radius_at(0.0);
        let mut out = vec![Primitive::Cylinder {
            from: [0.0; 3],
            to: [0.0, 0.0, self.base],
            radius: r_base,
        }];
        for k in 0..dirs.len() {
            let (a, b, d) = (pts[k], pts[k + 1], dirs[k]);
            let nrm = [d[1], -d[0]];
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let (e0, e1) = (ext[k], ext[k + 1]);
            let s_mid = (len + e1 - e0) / 2.0;
            let centre = [
                a[0] + d[0] * s_mid + nrm[0] * self.wall / 2.0,
                a[1] + d[1] * s_mid + nrm[1] * self.wall / 2.0,
            ];
            let rmax = self.inner(zs[k]).0.max(self.inner(zs[k + 1]).0);
            let half_width = (rmax + self.wall + 0.001) * (PI / n as f64).tan();
            let half = [half_width, (len + e0 + e1) / 2.0, self.wall / 2.0];
            for i in 0..n {
                let phi = 2.0 * PI * i as f64 / n as f64;
                let er = Vector3::new(phi.cos(), phi.sin(), 0.0);
                let tau = Vector3::new(-phi.sin(), phi.cos(), 0.0);
                let ez = Vector3::z();
                let d3 = er * d[0] + ez * d[1];
                let n3 = er * nrm[0] + ez * nrm[1];
                let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    Matrix3::from_columns(&[tau, d3, n3]),
                ))
                .into_inner();
                let p = er * centre[0] + ez * centre[1];
                out.push(Primitive::Box {
                    center: [p.x, p.y, p.z],
                    half_extents: half,
                    quat: [q.w, q.i, q.j, q.k],
                });
            }
        }
        out
    }
}
