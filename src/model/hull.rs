//! Convex hulls as collision pieces: the convex parts of a user mesh object
//! ([`super::convex_decomposition`]), each written to MJCF as a MuJoCo `mesh` asset and a
//! `mesh` geom (MuJoCo collides the convex hull of every mesh geom, so a convex piece is
//! collided exactly as it is).
//!
//! A [`ConvexHull`] keeps its vertices and its outward triangulation (from parry's
//! quickhull); the geometry the object needs from its pieces (inside test, a signed distance
//! exact inside and a lower bound outside, bounding box) comes from the face planes.
use super::mesh::TriMesh;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

fn v(a: [f64; 3]) -> V3 {
    V3::new(a[0], a[1], a[2])
}

/// Why a set of points has no convex hull with volume.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    /// Fewer than four points, or all of them (nearly) on a plane.
    #[error("convex hull of {points} points has no volume ({volume:.3e} m³)")]
    Flat {
        /// Points given.
        points: usize,
        /// Volume of their hull (m³).
        volume: f64,
    },
    /// parry's quickhull failed.
    #[error("convex hull of {points} points failed: {message}")]
    Failed {
        /// Points given.
        points: usize,
        /// parry's message.
        message: String,
    },
}

/// A convex polyhedron: vertices and an outward (counter-clockwise) triangulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvexHull {
    /// Vertices (m, owning body's frame).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
}

impl ConvexHull {
    /// The convex hull of `points`; an error when it has no volume (below 1e-12 m³).
    pub fn try_from_points(points: &[[f64; 3]]) -> Result<ConvexHull, HullError> {
        let pts: Vec<Point3<f64>> = points
            .iter()
            .map(|p| Point3::new(p[0], p[1], p[2]))
            .collect();
        let flat = |volume| HullError::Flat {
            points: points.len(),
            volume,
        };
        if pts.len() < 4 {
            return Err(flat(0.0));
        }
        let (vs, faces) =
            parry3d_f64::transformation::try_convex_hull(&pts).map_err(|e| HullError::Failed {
                points: points.len(),
                message: format!("{e:?}"),
            })?;
        let hull = ConvexHull {
            vertices: vs.iter().map(|p| [p.x, p.y, p.z]).collect(),
            faces,
        };
        let vol = hull.volume();
        if !(vol > 1e-12) {
            return Err(flat(vol));
        }
        Ok(hull)
    }

    /// The hull as a triangle mesh.
    pub fn mesh(&self) -> TriMesh {
        TriMesh {
            vertices: self.vertices.clone(),
            faces: self.faces.clone(),
        }
    }

    /// Enclosed volume (m³).
    pub fn volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| v(self.vertices[i as usize]));
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// The face planes `(unit outward normal, offset)`: a point `p` is inside when
    /// `n·p − d < 0` for every plane. Degenerate faces are skipped.
    fn planes(&self) -> impl Iterator<Item = (V3, f64)> + '_ {
        self.faces.iter().filter_map(|f| {
            let [a, b, c] = f.map(|i| v(self.vertices[i as usize]));
            let n = (b - a).cross(&(c - a));
            let l = n.norm();
            (l > 0.0).then(|| {
                let n = n / l;
                (n, n.dot(&a))
            })
        })
    }

    /// The largest face-plane distance of `p`: the exact signed distance inside (negative),
    /// a lower bound on the distance outside.
    pub fn signed_distance(&self, p: [f64; 3]) -> f64 {
        let p = v(p);
        self.planes()
            .map(|(n, d)| n.dot(&p) - d)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `p` is strictly inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.signed_distance(p) < 0.0
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn aabb(&self) -> ([f64; 3], [f64; 3]) {
        super::mesh_repair::points_aabb(&self.vertices)
    }

    /// Largest distance from `c` to a point of the solid (at a vertex).
    pub fn max_distance_from(&self, c: [f64; 3]) -> f64 {
        self.vertices
            .iter()
            .map(|p| (v(*p) - v(c)).norm())
            .fold(0.0, f64::max)
    }

    /// The MJCF `mesh` asset of this hull, named `name` (vertices only: MuJoCo takes the
    /// convex hull of them itself).
    pub fn mjcf_asset(&self, name: &str) -> String {
        let vs: Vec<String> = self.vertices.iter().map(|p| super::mjcf::v3(*p)).collect();
        format!(r#"<mesh name="{name}" vertex="{}"/>"#, vs.join(" "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> ConvexHull {
        let mut pts = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    pts.push([x * 0.1, y * 0.1, z * 0.1]);
                }
            }
        }
        pts.push([0.0, 0.0, 0.0]); // interior point: not a hull vertex
        ConvexHull::try_from_points(&pts).unwrap()
    }

    #[test]
    fn cube_hull_has_volume_planes_and_box() {
        let h = cube();
        assert_eq!(h.vertices.len(), 8);
        assert!((h.volume() - 0.008).abs() < 1e-12);
        assert!(h.mesh().is_closed());
        assert!((h.signed_distance([0.0, 0.0, 0.0]) + 0.1).abs() < 1e-12);
        assert!((h.signed_distance([0.3, 0.0, 0.0]) - 0.2).abs() < 1e-12);
        assert!(h.contains([0.05, -0.05, 0.09]) && !h.contains([0.05, -0.05, 0.11]));
        assert_eq!(h.aabb(), ([-0.1; 3], [0.1; 3]));
    }

    #[test]
    fn flat_points_are_an_error() {
        let e = ConvexHull::try_from_points(&[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ]);
        assert!(matches!(
            e,
            Err(HullError::Flat { .. }) | Err(HullError::Failed { .. })
        ));
    }
}
