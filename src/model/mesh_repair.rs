//! Checking and repairing a user's mesh before it becomes an object: coordinates must be
//! finite, the mesh not too large (faces) nor absurdly sized (metres after scaling);
//! duplicate vertices are merged and zero-area faces dropped, and what was repaired is
//! reported (the caller warns with the counts). An open mesh (boundary edges) is reported,
//! not refused: its truth is still a surface, and the decomposition's error report says
//! how well its hulls fit it.
use super::mesh::TriMesh;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Limits and tolerances of [`repair_mesh`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshLimits {
    /// Most faces accepted (default 200 000: the decomposition's voxelisation and the
    /// coverage's k-d tree stay within seconds; decimate a larger scan first).
    pub max_faces: usize,
    /// Largest bounding-box side after scaling (m; default 5: a typo in the scale, such as
    /// millimetres read as metres, is caught here instead of as a hand lost in a huge box).
    pub max_size: f64,
    /// Smallest bounding-box side after scaling (m; default 1 mm).
    pub min_size: f64,
    /// Vertices closer than this fraction of the bounding-box diagonal are merged (default
    /// 1e-9: coincident vertices of STL files, written once per triangle).
    pub merge_tolerance: f64,
    /// Faces with an area below this fraction of the squared diagonal are dropped
    /// (default 1e-14).
    pub min_face_area: f64,
}

impl Default for MeshLimits {
    fn default() -> Self {
        MeshLimits {
            max_faces: 200_000,
            max_size: 5.0,
            min_size: 0.001,
            merge_tolerance: 1e-9,
            min_face_area: 1e-14,
        }
    }
}

/// Why a mesh cannot be an object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({value})")]
    NonFinite {
        /// Vertex index.
        vertex: usize,
        /// The coordinate.
        value: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, the mesh has {vertices}")]
    BadIndex {
        /// Face index.
        face: usize,
        /// The index.
        index: u32,
        /// Vertices in the mesh.
        vertices: usize,
    },
    /// More faces than [`MeshLimits::max_faces`].
    #[error("{faces} faces, more than the limit of {limit} (decimate the mesh first)")]
    TooManyFaces {
        /// Faces in the mesh.
        faces: usize,
        /// The limit.
        limit: usize,
    },
    /// Bounding box larger than [`MeshLimits::max_size`] (after scaling).
    #[error(
        "{size:.3} m across after scaling, more than the limit of {limit} m \
         (is the file in millimetres? try --object-scale 0.001)"
    )]
    TooLarge {
        /// Longest bounding-box side (m).
        size: f64,
        /// The limit (m).
        limit: f64,
    },
    /// Bounding box smaller than [`MeshLimits::min_size`] (after scaling).
    #[error("{size:.3e} m across after scaling, less than the limit of {limit} m")]
    TooSmall {
        /// Longest bounding-box side (m).
        size: f64,
        /// The limit (m).
        limit: f64,
    },
    /// No face with area is left.
    #[error("no face with area ({faces} faces read)")]
    Empty {
        /// Faces read.
        faces: usize,
    },
}

/// What [`repair_mesh`] changed and found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RepairReport {
    /// Vertices merged into another one (duplicates).
    pub merged_vertices: usize,
    /// Faces dropped: zero area, or two corners the same vertex.
    pub dropped_faces: usize,
    /// Edges used by one face only (the mesh is not closed when non-zero).
    pub boundary_edges: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
}

impl RepairReport {
    /// One line per thing repaired or found, for warnings (empty when the mesh is clean).
    /// `shared_vertices`: the format shares vertices between faces (OBJ, PLY), so merged
    /// duplicates are worth a warning; STL repeats every vertex once per face.
    pub fn warnings(&self, shared_vertices: bool) -> Vec<String> {
        let mut w = Vec::new();
        if self.merged_vertices > 0 && shared_vertices {
            w.push(format!(
                "merged {} duplicate vertices",
                self.merged_vertices
            ));
        }
        if self.dropped_faces > 0 {
            w.push(format!(
                "dropped {} degenerate (zero-area) faces",
                self.dropped_faces
            ));
        }
        if self.boundary_edges > 0 {
            w.push(format!(
                "the mesh is not closed: {} boundary edges (the convex decomposition fills \
                 what it takes for the inside; see its error report)",
                self.boundary_edges
            ));
        }
        if self.non_manifold_edges > 0 {
            w.push(format!(
                "{} non-manifold edges (shared by more than two faces)",
                self.non_manifold_edges
            ));
        }
        w
    }
}

/// Bounding box `(min, max)` of points.
pub fn points_aabb<'a>(points: impl IntoIterator<Item = &'a [f64; 3]>) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Bounding box `(min, max)` of a mesh's vertices.
pub fn mesh_aabb(mesh: &TriMesh) -> ([f64; 3], [f64; 3]) {
    points_aabb(&mesh.vertices)
}

/// Checks `mesh` against `limits` and repairs it: duplicate vertices merged, degenerate
/// faces dropped, unreferenced vertices removed. The mesh is taken in metres (scale it
/// first).
pub fn repair_mesh(
    mesh: &TriMesh,
    limits: &MeshLimits,
) -> Result<(TriMesh, RepairReport), MeshError> {
    for (i, p) in mesh.vertices.iter().enumerate() {
        if let Some(&value) = p.iter().find(|x| !x.is_finite()) {
            return Err(MeshError::NonFinite { vertex: i, value });
        }
    }
    for (i, f) in mesh.faces.iter().enumerate() {
        if let Some(&index) = f.iter().find(|&&k| k as usize >= mesh.vertices.len()) {
            return Err(MeshError::BadIndex {
                face: i,
                index,
                vertices: mesh.vertices.len(),
            });
        }
    }
    if mesh.faces.len() > limits.max_faces {
        return Err(MeshError::TooManyFaces {
            faces: mesh.faces.len(),
            limit: limits.max_faces,
        });
    }
    if mesh.faces.is_empty() {
        return Err(MeshError::Empty { faces: 0 });
    }
    let (lo, hi) = mesh_aabb(mesh);
    let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    if size > limits.max_size {
        return Err(MeshError::TooLarge {
            size,
            limit: limits.max_size,
        });
    }
    if size < limits.min_size {
        return Err(MeshError::TooSmall {
            size,
            limit: limits.min_size,
        });
    }
    let diag = ((0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>()).sqrt();

    // Merge vertices on a grid of the tolerance: each vertex maps to the first vertex of
    // its cell or a neighbouring cell within the tolerance.
    let tol = (limits.merge_tolerance * diag).max(f64::MIN_POSITIVE);
    let cell = |p: &[f64; 3]| p.map(|x| (x / tol).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut map = Vec::with_capacity(mesh.vertices.len());
    let mut merged = 0;
    for p in &mesh.vertices {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &k in list {
                            let q = vertices[k as usize];
                            let d2: f64 = (0..3).map(|j| (p[j] - q[j]).powi(2)).sum();
                            if d2 <= tol * tol {
                                found = Some(k);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let k = match found {
            Some(k) => {
                merged += 1;
                k
            }
            None => {
                vertices.push(*p);
                let k = (vertices.len() - 1) as u32;
                grid.entry(c).or_default().push(k);
                k
            }
        };
        map.push(k);
    }
    let mut out = TriMesh {
        vertices,
        faces: mesh
            .faces
            .iter()
            .map(|f| f.map(|k| map[k as usize]))
            .collect(),
    };
    let min_area = limits.min_face_area * diag * diag;
    let before = out.faces.len();
    let keep: Vec<bool> = (0..out.faces.len())
        .map(|i| {
            let f = out.faces[i];
            f[0] != f[1] && f[1] != f[2] && f[0] != f[2] && out.face_area(i) > min_area
        })
        .collect();
    out.retain_faces(|i| keep[i]);
    let dropped = before - out.faces.len();
    if out.faces.is_empty() {
        return Err(MeshError::Empty { faces: before });
    }
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for f in &out.faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let report = RepairReport {
        merged_vertices: merged,
        dropped_faces: dropped,
        boundary_edges: edges.values().filter(|&&n| n == 1).count(),
        non_manifold_edges: edges.values().filter(|&&n| n > 2).count(),
    };
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tet() -> TriMesh {
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [0.1, 0.0, 0.0],
                [0.0, 0.1, 0.0],
                [0.0, 0.0, 0.1],
            ],
            faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    /// Every face with its own three vertices, as STL stores them.
    fn soup(m: &TriMesh) -> TriMesh {
        let mut out = TriMesh::default();
        for i in 0..m.faces.len() {
            let [a, b, c] = m.triangle(i);
            let k = out.vertices.len() as u32;
            out.vertices.extend([a, b, c]);
            out.faces.push([k, k + 1, k + 2]);
        }
        out
    }

    #[test]
    fn a_triangle_soup_is_merged_into_a_closed_mesh() {
        let (m, r) = repair_mesh(&soup(&tet()), &MeshLimits::default()).unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(r.merged_vertices, 8);
        assert!(m.is_closed());
        assert_eq!((r.boundary_edges, r.dropped_faces), (0, 0));
        assert!(r.warnings(true)[0].contains("merged 8 duplicate vertices"));
        assert!(r.warnings(false).is_empty());
    }

    #[test]
    fn degenerate_faces_are_dropped_and_open_meshes_reported() {
        let mut m = tet();
        m.faces.push([0, 1, 1]);
        m.vertices.push([0.05, 0.0, 0.0]);
        m.faces.push([0, 1, 4]); // collinear: zero area
        let (out, r) = repair_mesh(&m, &MeshLimits::default()).unwrap();
        assert_eq!((out.faces.len(), r.dropped_faces), (4, 2));
        assert_eq!(out.vertices.len(), 4);
        let mut open = tet();
        open.faces.pop();
        let (_, r) = repair_mesh(&open, &MeshLimits::default()).unwrap();
        assert_eq!(r.boundary_edges, 3);
        assert!(r.warnings(false).iter().any(|w| w.contains("not closed")));
    }

    #[test]
    fn bad_meshes_are_errors_with_the_numbers() {
        let mut m = tet();
        m.vertices[2][1] = f64::NAN;
        assert!(matches!(
            repair_mesh(&m, &MeshLimits::default()),
            Err(MeshError::NonFinite { vertex: 2, .. })
        ));
        let mut m = tet();
        m.vertices.iter_mut().for_each(|p| p[0] *= 100.0);
        let e = repair_mesh(&m, &MeshLimits::default()).unwrap_err();
        assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("--object-scale"));
        let limits = MeshLimits {
            max_faces: 3,
            ..MeshLimits::default()
        };
        assert_eq!(
            repair_mesh(&tet(), &limits).unwrap_err(),
            MeshError::TooManyFaces { faces: 4, limit: 3 }
        );
        let mut m = tet();
        m.faces[0][0] = 9;
        assert!(matches!(
            repair_mesh(&m, &MeshLimits::default()),
            Err(MeshError::BadIndex {
                face: 0,
                index: 9,
                ..
            })
        ));
    }
}
