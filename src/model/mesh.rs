//! Triangle meshes: the ground-truth surfaces of the objects (for coverage and
//! reconstruction error), with the few constructions the primitives need (surfaces of
//! revolution, subdivided boxes) and the measures the tests and metrics use.
//!
//! Faces are counter-clockwise seen from outside, so the normal `(b − a) × (c − a)` points
//! out of the solid.
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// An indexed triangle mesh.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
}

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl TriMesh {
    /// The three corners of face `i`.
    pub fn triangle(&self, i: usize) -> [[f64; 3]; 3] {
        let f = self.faces[i];
        [
            self.vertices[f[0] as usize],
            self.vertices[f[1] as usize],
            self.vertices[f[2] as usize],
        ]
    }

    /// Area of face `i`.
    pub fn face_area(&self, i: usize) -> f64 {
        let [a, b, c] = self.triangle(i);
        0.5 * (v(b) - v(a)).cross(&(v(c) - v(a))).norm()
    }

    /// Centroid of face `i`.
    pub fn face_centroid(&self, i: usize) -> [f64; 3] {
        let [a, b, c] = self.triangle(i);
        [
            (a[0] + b[0] + c[0]) / 3.0,
            (a[1] + b[1] + c[1]) / 3.0,
            (a[2] + b[2] + c[2]) / 3.0,
        ]
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.faces.len()).map(|i| self.face_area(i)).sum()
    }

    /// Signed enclosed volume (divergence theorem); positive for a closed, outward-facing
    /// mesh, meaningless for an open one.
    pub fn signed_volume(&self) -> f64 {
        (0..self.faces.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                v(a).dot(&v(b).cross(&v(c))) / 6.0
            })
            .sum()
    }

    /// Applies `p ↦ rot·p + trans` to every vertex.
    pub fn transform(&mut self, rot: &UnitQuaternion<f64>, trans: Vector3<f64>) {
        for p in &mut self.vertices {
            let q = rot * v(*p) + trans;
            *p = [q.x, q.y, q.z];
        }
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &TriMesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.faces.extend(
            other
                .faces
                .iter()
                .map(|f| [f[0] + off, f[1] + off, f[2] + off]),
        );
    }

    /// Keeps the faces for which `keep(face index)` holds and drops unreferenced vertices.
    pub fn retain_faces(&mut self, mut keep: impl FnMut(usize) -> bool) {
        let faces: Vec<[u32; 3]> = (0..self.faces.len())
            .filter(|&i| keep(i))
            .map(|i| self.faces[i])
            .collect();
        let mut map = vec![u32::MAX; self.vertices.len()];
        let mut vertices = Vec::new();
        let faces = faces
            .into_iter()
            .map(|f| {
                f.map(|k| {
                    if map[k as usize] == u32::MAX {
                        map[k as usize] = vertices.len() as u32;
                        vertices.push(self.vertices[k as usize]);
                    }
                    map[k as usize]
                })
            })
            .collect();
        self.vertices = vertices;
        self.faces = faces;
    }

    /// The surface swept by revolving a profile `[(ρ, z)]` (ρ ≥ 0, listed from the bottom
    /// to the top of the solid, i.e. counter-clockwise in the (ρ, z) half-plane around the
    /// solid) about the z axis with `n_around` segments. Profile points with ρ = 0 become
    /// single pole vertices.
    pub fn revolve(profile: &[[f64; 2]], n_around: usize) -> TriMesh {
        let mut m = TriMesh::default();
        // Ring k: the vertex indices of profile point k (one entry for a pole).
        let rings: Vec<Vec<u32>> = profile
            .iter()
            .map(|&[rho, z]| {
                if rho <= 1e-12 {
                    m.vertices.push([0.0, 0.0, z]);
                    vec![m.vertices.len() as u32 - 1]
                } else {
                    (0..n_around)
                        .map(|j| {
                            let phi = 2.0 * PI * j as f64 / n_around as f64;
                            m.vertices.push([rho * phi.cos(), rho * phi.sin(), z]);
                            m.vertices.len() as u32 - 1
                        })
                        .collect()
                }
            })
            .collect();
        for k in 0..rings.len().saturating_sub(1) {
            let (lo, hi) = (&rings[k], &rings[k + 1]);
            for j in 0..n_around {
                let j1 = (j + 1) % n_around;
                match (lo.len(), hi.len()) {
                    (1, 1) => {}
                    (1, _) => m.faces.push([lo[0], hi[j1], hi[j]]),
                    (_, 1) => m.faces.push([lo[j], lo[j1], hi[0]]),
                    _ => {
                        m.faces.push([lo[j], lo[j1], hi[j1]]);
                        m.faces.push([lo[j], hi[j1], hi[j]]);
                    }
                }
            }
        }
        m
    }

    /// The surface of the box `[−h, h]` with `counts[k]` subdivisions along axis k.
    pub fn box_grid(h: [f64; 3], counts: [usize; 3]) -> TriMesh {
        let mut m = TriMesh::default();
        for axis in 0..3 {
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            for sign in [-1.0, 1.0] {
                let base = m.vertices.len() as u32;
                let (na, nb) = (counts[a], counts[b]);
                for i in 0..=na {
                    for j in 0..=nb {
                        let mut p = [0.0; 3];
                        p[axis] = sign * h[axis];
                        p[a] = -h[a] + 2.0 * h[a] * i as f64 / na as f64;
                        p[b] = -h[b] + 2.0 * h[b] * j as f64 / nb as f64;
                        m.vertices.push(p);
                    }
                }
                let id = |i: usize, j: usize| base + (i * (nb + 1) + j) as u32;
                for i in 0..na {
                    for j in 0..nb {
                        // (a, b, axis) is right-handed, so a×b points along +axis.
                        let (p00, p10, p11, p01) =
                            (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                        if sign > 0.0 {
                            m.faces.push([p00, p10, p11]);
                            m.faces.push([p00, p11, p01]);
                        } else {
                            m.faces.push([p00, p11, p10]);
                            m.faces.push([p00, p01, p11]);
                        }
                    }
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_has_area_six_and_volume_one() {
        let m = TriMesh::box_grid([0.5; 3], [2, 3, 4]);
        assert!((m.area() - 6.0).abs() < 1e-12);
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn retain_drops_unused_vertices() {
        let mut m = TriMesh::box_grid([0.5; 3], [1, 1, 1]);
        m.retain_faces(|i| i < 2);
        assert_eq!(m.faces.len(), 2);
        assert_eq!(m.vertices.len(), 4);
        assert!((m.area() - 1.0).abs() < 1e-12);
    }
}
