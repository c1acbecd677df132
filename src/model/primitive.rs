//! Convex collision primitives (sphere, box, capsule, cylinder) and the exact geometry the
//! rest of the model needs from them: inside test (signed distance), surface area,
//! area-uniform surface sampling, triangulation of the surface, bounding boxes and the MJCF
//! `geom` attributes. Robot links and objects are both built from these.
//!
//! Conventions: positions in metres in the frame of the body that owns the primitive;
//! quaternions are MuJoCo's `(w, x, y, z)`; capsules and cylinders are given by the two
//! end points of their axis segment (MuJoCo's `fromto`).
/// [`SurfacePoint`] is defined with the meshes it is sampled from (and re-exported here).
pub use super::mesh::SurfacePoint;
use super::mesh::TriMesh;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

type V3 = Vector3<f64>;

/// One convex solid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Primitive {
    /// A ball.
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A rectangular box.
    Box {
        /// Centre.
        center: [f64; 3],
        /// Half side lengths along the box's own axes.
        half_extents: [f64; 3],
        /// Orientation of the box's axes, `(w, x, y, z)`.
        quat: [f64; 4],
    },
    /// A capsule: all points within `radius` of the segment `from`–`to`.
    Capsule {
        /// First end of the axis segment.
        from: [f64; 3],
        /// Second end of the axis segment.
        to: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A solid cylinder with flat caps at `from` and `to`.
    Cylinder {
        /// Centre of the first cap.
        from: [f64; 3],
        /// Centre of the second cap.
        to: [f64; 3],
        /// Radius.
        radius: f64,
    },
}

fn v(a: [f64; 3]) -> V3 {
    V3::new(a[0], a[1], a[2])
}

fn arr(a: V3) -> [f64; 3] {
    [a.x, a.y, a.z]
}

fn unit_quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// An orthonormal frame `(u, v, w)` with `w` along the segment `a`–`b`, and its length.
fn axis_frame(a: V3, b: V3) -> (V3, V3, V3, f64) {
    let d = b - a;
    let h = d.norm();
    let w = if h > 0.0 { d / h } else { V3::z() };
    let helper = if w.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let u = helper.cross(&w).normalize();
    let vv = w.cross(&u);
    (u, vv, w, h)
}

fn uniform_dir<R: Rng>(rng: &mut R) -> V3 {
    let z: f64 = rng.gen_range(-1.0..=1.0);
    let phi: f64 = rng.gen_range(0.0..2.0 * PI);
    let s = (1.0 - z * z).max(0.0).sqrt();
    V3::new(s * phi.cos(), s * phi.sin(), z)
}

impl Primitive {
    /// The primitive scaled by `s` about its frame's origin.
    pub fn scaled(&self, s: f64) -> Primitive {
        let m = |p: [f64; 3]| p.map(|x| x * s);
        match *self {
            Primitive::Sphere { center, radius } => Primitive::Sphere {
                center: m(center),
                radius: radius * s,
            },
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => Primitive::Box {
                center: m(center),
                half_extents: m(half_extents),
                quat,
            },
            Primitive::Capsule { from, to, radius } => Primitive::Capsule {
                from: m(from),
                to: m(to),
                radius: radius * s,
            },
            Primitive::Cylinder { from, to, radius } => Primitive::Cylinder {
                from: m(from),
                to: m(to),
                radius: radius * s,
            },
        }
    }

    /// The primitive expressed in a parent frame in which its own frame has position
    /// `pos` and orientation `quat` (`(w, x, y, z)`).
    pub fn transformed(&self, pos: [f64; 3], quat: [f64; 4]) -> Primitive {
        let r = unit_quat(quat);
        let t = |p: [f64; 3]| arr(r * v(p) + v(pos));
        match *self {
            Primitive::Sphere { center, radius } => Primitive::Sphere {
                center: t(center),
                radius,
            },
            Primitive::Box {
                center,
                half_extents,
                quat: q,
            } => {
                let c = (r * unit_quat(q)).into_inner();
                Primitive::Box {
                    center: t(center),
                    half_extents,
                    quat: [c.w, c.i, c.j, c.k],
                }
            }
            Primitive::Capsule { from, to, radius } => Primitive::Capsule {
                from: t(from),
                to: t(to),
                radius,
            },
            Primitive::Cylinder { from, to, radius } => Primitive::Cylinder {
                from: t(from),
                to: t(to),
                radius,
            },
        }
    }

    /// Signed distance from `p` to the surface: negative inside, positive outside.
    pub fn signed_distance(&self, p: [f64; 3]) -> f64 {
        let p = v(p);
        match *self {
            Primitive::Sphere { center, radius } => (p - v(center)).norm() - radius,
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => {
                let l = unit_quat(quat).inverse_transform_vector(&(p - v(center)));
                let q = l.abs() - v(half_extents);
                q.map(|x| x.max(0.0)).norm() + q.max().min(0.0)
            }
            Primitive::Capsule { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let ab = b - a;
                let t = if ab.norm_squared() > 0.0 {
                    ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (p - (a + ab * t)).norm() - radius
            }
            Primitive::Cylinder { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (_, _, w, h) = axis_frame(a, b);
                let rel = p - (a + b) * 0.5;
                let axial = rel.dot(&w);
                let radial = (rel - w * axial).norm();
                let qx = radial - radius;
                let qy = axial.abs() - h / 2.0;
                (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt() + qx.max(qy).min(0.0)
            }
        }
    }

    /// Whether `p` lies strictly inside the solid.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.signed_distance(p) < 0.0
    }

    /// Surface area.
    pub fn area(&self) -> f64 {
        match *self {
            Primitive::Sphere { radius, .. } => 4.0 * PI * radius * radius,
            Primitive::Box {
                half_extents: h, ..
            } => 8.0 * (h[0] * h[1] + h[1] * h[2] + h[0] * h[2]),
            Primitive::Capsule { from, to, radius } => {
                let h = (v(to) - v(from)).norm();
                2.0 * PI * radius * h + 4.0 * PI * radius * radius
            }
            Primitive::Cylinder { from, to, radius } => {
                let h = (v(to) - v(from)).norm();
                2.0 * PI * radius * h + 2.0 * PI * radius * radius
            }
        }
    }

    /// Geometric centre (centre of the bounding box in the primitive's own axes).
    pub fn center(&self) -> [f64; 3] {
        match *self {
            Primitive::Sphere { center, .. } | Primitive::Box { center, .. } => center,
            Primitive::Capsule { from, to, .. } | Primitive::Cylinder { from, to, .. } => {
                arr((v(from) + v(to)) * 0.5)
            }
        }
    }

    /// Axis-aligned bounding box `(min, max)` in the owning frame.
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        let (lo, hi) = match *self {
            Primitive::Sphere { center, radius } => {
                let c = v(center);
                (c.add_scalar(-radius), c.add_scalar(radius))
            }
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => {
                let r = unit_quat(quat).to_rotation_matrix();
                let ext = r.matrix().abs() * v(half_extents);
                (v(center) - ext, v(center) + ext)
            }
            Primitive::Capsule { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                (a.inf(&b).add_scalar(-radius), a.sup(&b).add_scalar(radius))
            }
            Primitive::Cylinder { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (_, _, w, _) = axis_frame(a, b);
                // Extent of a disc of normal w along axis k: r·sqrt(1 − w_k²).
                let e = w.map(|x| radius * (1.0 - x * x).max(0.0).sqrt());
                (a.inf(&b) - e, a.sup(&b) + e)
            }
        };
        (arr(lo), arr(hi))
    }

    /// Largest distance from `c` to a point of the solid.
    pub fn max_distance_from(&self, c: [f64; 3]) -> f64 {
        let c = v(c);
        match *self {
            Primitive::Sphere { center, radius } => (v(center) - c).norm() + radius,
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => {
                let l = unit_quat(quat).inverse_transform_vector(&(c - v(center)));
                // The farthest corner has the opposite sign of l on every axis.
                let h = v(half_extents);
                (l.abs() + h).norm()
            }
            Primitive::Capsule { from, to, radius } => {
                (v(from) - c).norm().max((v(to) - c).norm()) + radius
            }
            Primitive::Cylinder { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (_, _, w, _) = axis_frame(a, b);
                [a, b]
                    .iter()
                    .map(|e| {
                        let d = c - e;
                        let ax = d.dot(&w);
                        let perp = (d - w * ax).norm();
                        (ax * ax + (perp + radius).powi(2)).sqrt()
                    })
                    .fold(0.0, f64::max)
            }
        }
    }

    /// One point drawn uniformly (by area) from the surface, with its outward normal.
    pub fn sample<R: Rng>(&self, rng: &mut R) -> SurfacePoint {
        let (p, n) = match *self {
            Primitive::Sphere { center, radius } => {
                let d = uniform_dir(rng);
                (v(center) + d * radius, d)
            }
            Primitive::Box {
                center,
                half_extents: h,
                quat,
            } => {
                let areas = [h[1] * h[2], h[0] * h[2], h[0] * h[1]];
                let total: f64 = areas.iter().sum();
                let mut x = rng.gen_range(0.0..total);
                let mut axis = 2;
                for (k, a) in areas.iter().enumerate() {
                    if x < *a {
                        axis = k;
                        break;
                    }
                    x -= a;
                }
                let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let mut local = V3::zeros();
                for k in 0..3 {
                    local[k] = if k == axis {
                        sign * h[k]
                    } else {
                        rng.gen_range(-h[k]..=h[k])
                    };
                }
                let mut n = V3::zeros();
                n[axis] = sign;
                let r = unit_quat(quat);
                (v(center) + r * local, r * n)
            }
            Primitive::Capsule { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (u, vv, w, h) = axis_frame(a, b);
                let side = 2.0 * PI * radius * h;
                let caps = 4.0 * PI * radius * radius;
                if rng.gen_range(0.0..side + caps) < side {
                    let t: f64 = rng.gen_range(0.0..=h);
                    let phi: f64 = rng.gen_range(0.0..2.0 * PI);
                    let n = u * phi.cos() + vv * phi.sin();
                    (a + w * t + n * radius, n)
                } else {
                    let d = uniform_dir(rng);
                    let c = if d.dot(&w) < 0.0 { a } else { b };
                    (c + d * radius, d)
                }
            }
            Primitive::Cylinder { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (u, vv, w, h) = axis_frame(a, b);
                let side = 2.0 * PI * radius * h;
                let caps = 2.0 * PI * radius * radius;
                let phi: f64 = rng.gen_range(0.0..2.0 * PI);
                let radial = u * phi.cos() + vv * phi.sin();
                if rng.gen_range(0.0..side + caps) < side {
                    let t: f64 = rng.gen_range(0.0..=h);
                    (a + w * t + radial * radius, radial)
                } else {
                    let rho = radius * rng.gen_range(0.0..=1.0f64).sqrt();
                    if rng.gen_bool(0.5) {
                        (a + radial * rho, -w)
                    } else {
                        (b + radial * rho, w)
                    }
                }
            }
        };
        SurfacePoint {
            pos: arr(p),
            normal: arr(n),
        }
    }

    /// A triangulation of the closed surface (outward-facing, counter-clockwise) with edges
    /// no longer than about `max_edge`; its vertices lie on the exact surface.
    pub fn triangulate(&self, max_edge: f64) -> TriMesh {
        let steps = |len: f64| ((len / max_edge).ceil() as usize).max(1);
        match *self {
            Primitive::Sphere { center, radius } => {
                let n = steps(PI * radius).max(2);
                let profile: Vec<[f64; 2]> = (0..=n)
                    .map(|k| {
                        let t = -PI / 2.0 + PI * k as f64 / n as f64;
                        [radius * t.cos(), radius * t.sin()]
                    })
                    .collect();
                let mut m = TriMesh::revolve(&profile, steps(2.0 * PI * radius).max(3));
                m.transform(&UnitQuaternion::identity(), v(center));
                m
            }
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => {
                let h = v(half_extents);
                let counts = [steps(2.0 * h.x), steps(2.0 * h.y), steps(2.0 * h.z)];
                let mut m = TriMesh::box_grid(arr(h), counts);
                m.transform(&unit_quat(quat), v(center));
                m
            }
            Primitive::Capsule { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (_, _, _, h) = axis_frame(a, b);
                let na = steps(PI / 2.0 * radius).max(2);
                let mut profile = Vec::new();
                for k in 0..=na {
                    let t = -PI / 2.0 + PI / 2.0 * k as f64 / na as f64;
                    profile.push([radius * t.cos(), radius * t.sin()]);
                }
                let ns = steps(h);
                for k in 1..=ns {
                    profile.push([radius, h * k as f64 / ns as f64]);
                }
                for k in 1..=na {
                    let t = PI / 2.0 * k as f64 / na as f64;
                    profile.push([radius * t.cos(), h + radius * t.sin()]);
                }
                let mut m = TriMesh::revolve(&profile, steps(2.0 * PI * radius).max(3));
                m.transform(&segment_rotation(a, b), a);
                m
            }
            Primitive::Cylinder { from, to, radius } => {
                let (a, b) = (v(from), v(to));
                let (_, _, _, h) = axis_frame(a, b);
                let nr = steps(radius);
                let ns = steps(h);
                let mut profile = Vec::new();
                for k in 0..=nr {
                    profile.push([radius * k as f64 / nr as f64, 0.0]);
                }
                for k in 1..=ns {
                    profile.push([radius, h * k as f64 / ns as f64]);
                }
                for k in (0..nr).rev() {
                    profile.push([radius * k as f64 / nr as f64, h]);
                }
                let mut m = TriMesh::revolve(&profile, steps(2.0 * PI * radius).max(3));
                m.transform(&segment_rotation(a, b), a);
                m
            }
        }
    }

    /// The MJCF attributes describing this primitive as a `geom` (type, size, pose).
    pub fn mjcf_attrs(&self) -> String {
        use super::mjcf::{f, v3, v4};
        match *self {
            Primitive::Sphere { center, radius } => {
                format!(r#"type="sphere" size="{}" pos="{}""#, f(radius), v3(center))
            }
            Primitive::Box {
                center,
                half_extents,
                quat,
            } => format!(
                r#"type="box" size="{}" pos="{}" quat="{}""#,
                v3(half_extents),
                v3(center),
                v4(quat)
            ),
            Primitive::Capsule { from, to, radius } => format!(
                r#"type="capsule" size="{}" fromto="{} {}""#,
                f(radius),
                v3(from),
                v3(to)
            ),
            Primitive::Cylinder { from, to, radius } => format!(
                r#"type="cylinder" size="{}" fromto="{} {}""#,
                f(radius),
                v3(from),
                v3(to)
            ),
        }
    }
}

/// The rotation taking the local z axis to the direction `a → b` (frame of
/// [`axis_frame`]: local x = u, y = v, z = w).
fn segment_rotation(a: V3, b: V3) -> UnitQuaternion<f64> {
    let (u, vv, w, _) = axis_frame(a, b);
    let m = nalgebra::Matrix3::from_columns(&[u, vv, w]);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
}

/// The bounding-box centre of a set of primitives (where a link's `_center` site goes).
pub fn bbox_center(prims: &[Primitive]) -> [f64; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in prims {
        let (a, b) = p.aabb();
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]);
            hi[k] = hi[k].max(b[k]);
        }
    }
    [
        (lo[0] + hi[0]) / 2.0,
        (lo[1] + hi[1]) / 2.0,
        (lo[2] + hi[2]) / 2.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn prims() -> Vec<Primitive> {
        vec![
            Primitive::Sphere {
                center: [0.1, -0.2, 0.3],
                radius: 0.05,
            },
            Primitive::Box {
                center: [0.0, 0.1, 0.0],
                half_extents: [0.03, 0.02, 0.05],
                quat: [0.9, 0.1, -0.3, 0.2],
            },
            Primitive::Capsule {
                from: [0.0, 0.0, 0.0],
                to: [0.05, 0.02, 0.08],
                radius: 0.02,
            },
            Primitive::Cylinder {
                from: [0.0, 0.0, 0.0],
                to: [-0.02, 0.06, 0.03],
                radius: 0.03,
            },
        ]
    }

    #[test]
    fn triangulation_matches_area_and_is_outward() {
        for p in prims() {
            let m = p.triangulate(0.002);
            let rel = (m.area() - p.area()).abs() / p.area();
            assert!(rel < 0.01, "{p:?}: mesh area {} vs {}", m.area(), p.area());
            assert!(m.signed_volume() > 0.0, "{p:?} faces inward");
        }
    }

    #[test]
    fn samples_lie_on_the_surface_with_outward_normals() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for p in prims() {
            for _ in 0..500 {
                let s = p.sample(&mut rng);
                assert!(p.signed_distance(s.pos).abs() < 1e-9, "{p:?} {s:?}");
                let out = [
                    s.pos[0] + 1e-4 * s.normal[0],
                    s.pos[1] + 1e-4 * s.normal[1],
                    s.pos[2] + 1e-4 * s.normal[2],
                ];
                assert!((p.signed_distance(out) - 1e-4).abs() < 1e-6, "{p:?} {s:?}");
            }
        }
    }

    #[test]
    fn aabb_and_max_distance_bound_the_samples() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let c = [0.01, 0.02, -0.03];
        for p in prims() {
            let (lo, hi) = p.aabb();
            let dmax = p.max_distance_from(c);
            let mut seen: f64 = 0.0;
            for _ in 0..4000 {
                let s = p.sample(&mut rng);
                for k in 0..3 {
                    assert!(s.pos[k] >= lo[k] - 1e-12 && s.pos[k] <= hi[k] + 1e-12);
                }
                let d = (v(s.pos) - v(c)).norm();
                assert!(d <= dmax + 1e-12);
                seen = seen.max(d);
            }
            assert!(seen > 0.97 * dmax, "{p:?}: max distance {dmax} vs {seen}");
        }
    }
}
