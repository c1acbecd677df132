//! Triangle meshes: the ground-truth surfaces of the objects (for coverage and
//! reconstruction error), with the few constructions the primitives need (surfaces of
//! revolution, subdivided boxes) and the measures the tests and metrics use.
//!
//! Faces are counter-clockwise seen from outside, so the normal `(b − a) × (c − a)` points
//! out of the solid.
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A point on a surface with its outward unit normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfacePoint {
    /// Position.
    pub pos: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
}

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

    /// Adds a vertex and returns its index.
    pub fn push_vertex(&mut self, p: [f64; 3]) -> u32 {
        self.vertices.push(p);
        self.vertices.len() as u32 - 1
    }

    /// Adds the quads joining the vertex rows `a` and `b` (same length), each split in two
    /// triangles `(a_j, a_{j+1}, b_{j+1})`, `(a_j, b_{j+1}, b_j)`; `closed` also joins the
    /// last vertices to the first. The faces' normal is `(a_{j+1} − a_j) × (b_j − a_j)`:
    /// going along `a` with `b` on the left, the normal points up.
    pub fn strip(&mut self, a: &[u32], b: &[u32], closed: bool) {
        assert_eq!(a.len(), b.len(), "strip rows differ in length");
        let n = a.len();
        let quads = if closed { n } else { n.saturating_sub(1) };
        for j in 0..quads {
            let j1 = (j + 1) % n;
            self.faces.push([a[j], a[j1], b[j1]]);
            self.faces.push([a[j], b[j1], b[j]]);
        }
    }

    /// Fills the planar closed loop `ring` (vertex indices) towards `centre`, from which it
    /// must be star-shaped: `rings − 1` scaled copies of the loop, then a fan at the centre.
    /// The normal points towards the viewer who sees the loop counter-clockwise.
    pub fn fill_star(&mut self, ring: &[u32], centre: [f64; 3], rings: usize) {
        let rings = rings.max(1);
        let outer: Vec<[f64; 3]> = ring.iter().map(|&k| self.vertices[k as usize]).collect();
        let mut prev = ring.to_vec();
        for k in (1..rings).rev() {
            let f = k as f64 / rings as f64;
            let next: Vec<u32> = outer
                .iter()
                .map(|q| {
                    let p = std::array::from_fn(|i| centre[i] + f * (q[i] - centre[i]));
                    self.push_vertex(p)
                })
                .collect();
            self.strip(&prev, &next, true);
            prev = next;
        }
        let c = self.push_vertex(centre);
        let n = prev.len();
        for j in 0..n {
            self.faces.push([prev[j], prev[(j + 1) % n], c]);
        }
    }

    /// Whether the mesh is a closed, consistently oriented surface: every directed edge
    /// occurs exactly once and its reverse exactly once (each edge shared by exactly two
    /// faces that traverse it in opposite directions). Edges are identified by vertex
    /// index, so coincident but distinct vertices count as a crack.
    pub fn is_closed(&self) -> bool {
        let mut count = std::collections::HashMap::<(u32, u32), u32>::new();
        for f in &self.faces {
            for k in 0..3 {
                *count.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
        }
        count
            .iter()
            .all(|(&(a, b), &c)| c == 1 && a != b && count.get(&(b, a)) == Some(&1))
    }

    /// Centroid of the enclosed solid (uniform density), for a closed outward-facing mesh.
    pub fn solid_centroid(&self) -> [f64; 3] {
        let mut vol = 0.0;
        let mut sum = Vector3::zeros();
        for i in 0..self.faces.len() {
            let [a, b, c] = self.triangle(i);
            let dv = v(a).dot(&v(b).cross(&v(c))) / 6.0;
            vol += dv;
            sum += (v(a) + v(b) + v(c)) * (dv / 4.0);
        }
        let c = sum / vol;
        [c.x, c.y, c.z]
    }

    /// Unit normal of face `i` (zero for a degenerate face).
    pub fn face_normal(&self, i: usize) -> [f64; 3] {
        let [a, b, c] = self.triangle(i);
        let n = (v(b) - v(a)).cross(&(v(c) - v(a)));
        let l = n.norm();
        if l > 0.0 {
            [n.x / l, n.y / l, n.z / l]
        } else {
            [0.0; 3]
        }
    }

    /// `n` points drawn uniformly by area from the triangles, each with its face's
    /// normal; deterministic for a given random number generator state.
    pub fn sample<R: Rng>(&self, n: usize, rng: &mut R) -> Vec<SurfacePoint> {
        let mut cum = Vec::with_capacity(self.faces.len());
        let mut total = 0.0;
        for i in 0..self.faces.len() {
            total += self.face_area(i);
            cum.push(total);
        }
        if total <= 0.0 {
            return Vec::new();
        }
        (0..n)
            .map(|_| {
                let x = rng.gen_range(0.0..total);
                let i = cum.partition_point(|&c| c <= x).min(cum.len() - 1);
                let [a, b, c] = self.triangle(i);
                let (r1, r2): (f64, f64) = (rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0));
                let s = r1.sqrt();
                let (wa, wb, wc) = (1.0 - s, s * (1.0 - r2), s * r2);
                SurfacePoint {
                    pos: std::array::from_fn(|k| wa * a[k] + wb * b[k] + wc * c[k]),
                    normal: self.face_normal(i),
                }
            })
            .collect()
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
    fn closed_prism_from_strips_and_star_fills() {
        // A square prism: side strip bottom → top, top filled counter-clockwise, bottom
        // filled clockwise.
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut m = TriMesh::default();
        let lo: Vec<u32> = sq
            .iter()
            .map(|p| m.push_vertex([p[0], p[1], 0.0]))
            .collect();
        let hi: Vec<u32> = sq
            .iter()
            .map(|p| m.push_vertex([p[0], p[1], 2.0]))
            .collect();
        m.strip(&lo, &hi, true);
        m.fill_star(&hi, [0.5, 0.5, 2.0], 3);
        let rev: Vec<u32> = lo.iter().rev().copied().collect();
        m.fill_star(&rev, [0.5, 0.5, 0.0], 2);
        assert!(m.is_closed());
        assert!((m.signed_volume() - 2.0).abs() < 1e-12);
        assert!((m.area() - 10.0).abs() < 1e-12);
        let c = m.solid_centroid();
        assert!((c[0] - 0.5).abs() < 1e-12 && (c[2] - 1.0).abs() < 1e-12);
        // One flipped face breaks it, and so do unshared vertices.
        m.faces[0].swap(0, 1);
        assert!(!m.is_closed());
        assert!(!TriMesh::box_grid([0.5; 3], [1, 1, 1]).is_closed());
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
