//! Mesh checks and clean-up that the reconstruction and the metrics need beyond the
//! mesh type's own methods: index validation, edge manifoldness / closedness, and dropping
//! unreferenced vertices.
use super::error::ReconError;
use crate::model::mesh::TriMesh;

/// Counts of a mesh's undirected edges by how many faces use them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EdgeReport {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one face (holes, open borders).
    pub boundary: usize,
    /// Edges used by more than two faces.
    pub non_manifold: usize,
    /// Interior edges whose two faces traverse them in the same direction (inconsistent
    /// orientation).
    pub misoriented: usize,
    /// Faces with a repeated vertex index.
    pub degenerate_faces: usize,
}

impl EdgeReport {
    /// Whether every edge is shared by exactly two consistently oriented faces (and there
    /// is at least one face): a closed, oriented 2-manifold (edge-wise).
    pub fn is_closed(&self) -> bool {
        self.edges > 0
            && self.boundary == 0
            && self.non_manifold == 0
            && self.misoriented == 0
            && self.degenerate_faces == 0
    }
}

/// Checks that every face index refers to a vertex and every vertex is finite.
pub fn validate_mesh(mesh: &TriMesh) -> Result<(), ReconError> {
    let n = mesh.vertices.len();
    if let Some((i, f)) = mesh
        .faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&k| k as usize >= n))
    {
        return Err(ReconError::InvalidInput(format!(
            "face {i} {f:?} refers to a vertex beyond the {n} vertices"
        )));
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(ReconError::InvalidInput(format!(
            "vertex {i} is not finite: {:?}",
            mesh.vertices[i]
        )));
    }
    Ok(())
}

/// Edge statistics of `mesh` (indices only; positions are not looked at).
pub fn edge_report(mesh: &TriMesh) -> EdgeReport {
    let mut rep = EdgeReport::default();
    // (min, max, +1 if traversed min→max else −1): sorted, then grouped.
    let mut half: Vec<(u32, u32, i8)> = Vec::with_capacity(mesh.faces.len() * 3);
    for f in &mesh.faces {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            rep.degenerate_faces += 1;
            continue;
        }
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            if a < b {
                half.push((a, b, 1));
            } else {
                half.push((b, a, -1));
            }
        }
    }
    half.sort_unstable();
    let mut s = 0;
    while s < half.len() {
        let mut e = s + 1;
        while e < half.len() && half[e].0 == half[s].0 && half[e].1 == half[s].1 {
            e += 1;
        }
        rep.edges += 1;
        match e - s {
            1 => rep.boundary += 1,
            2 => {
                if half[s].2 == half[s + 1].2 {
                    rep.misoriented += 1;
                }
            }
            _ => rep.non_manifold += 1,
        }
        s = e;
    }
    rep
}

/// Whether `mesh` is closed: every edge shared by exactly two consistently oriented faces.
pub fn is_closed(mesh: &TriMesh) -> bool {
    edge_report(mesh).is_closed()
}

/// Keeps the faces for which `keep(face index)` holds and drops the vertices no kept
/// face uses; the order of faces and vertices is preserved. Faces with out-of-range
/// indices are dropped too.
pub fn retain_faces(mesh: &TriMesh, mut keep: impl FnMut(usize) -> bool) -> TriMesh {
    let n = mesh.vertices.len();
    let mut map = vec![u32::MAX; n];
    let mut used = vec![false; n];
    let kept: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .enumerate()
        .filter(|(i, f)| f.iter().all(|&k| (k as usize) < n) && keep(*i))
        .map(|(_, f)| *f)
        .collect();
    for f in &kept {
        for &k in f {
            used[k as usize] = true;
        }
    }
    let mut vertices = Vec::new();
    for (i, &u) in used.iter().enumerate() {
        if u {
            map[i] = vertices.len() as u32;
            vertices.push(mesh.vertices[i]);
        }
    }
    TriMesh {
        vertices,
        faces: kept
            .into_iter()
            .map(|f| f.map(|k| map[k as usize]))
            .collect(),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A unit cube, 12 outward faces.
    pub(crate) fn cube() -> TriMesh {
        let vertices = (0..8)
            .map(|c| [(c & 1) as f64, ((c >> 1) & 1) as f64, (c >> 2) as f64])
            .collect();
        let faces = vec![
            [0, 2, 3],
            [0, 3, 1], // z = 0
            [4, 5, 7],
            [4, 7, 6], // z = 1
            [0, 1, 5],
            [0, 5, 4], // y = 0
            [2, 6, 7],
            [2, 7, 3], // y = 1
            [0, 4, 6],
            [0, 6, 2], // x = 0
            [1, 3, 7],
            [1, 7, 5], // x = 1
        ];
        TriMesh { vertices, faces }
    }

    #[test]
    fn cube_is_closed_and_outward() {
        let c = cube();
        assert!(is_closed(&c));
        assert!((c.signed_volume() - 1.0).abs() < 1e-12);
        assert!(validate_mesh(&c).is_ok());
    }

    #[test]
    fn detects_holes_flips_and_non_manifold_edges() {
        let mut c = cube();
        c.faces.pop();
        let r = edge_report(&c);
        assert_eq!(r.boundary, 3);
        assert!(!r.is_closed());

        let mut c = cube();
        c.faces[0] = [0, 3, 2];
        let r = edge_report(&c);
        assert_eq!(r.misoriented, 3);

        let mut c = cube();
        c.faces.push([0, 2, 7]);
        assert!(edge_report(&c).non_manifold >= 1);

        let mut c = cube();
        c.faces.push([9, 0, 1]);
        assert!(validate_mesh(&c).is_err());
    }

    #[test]
    fn retain_compacts_vertices() {
        let c = cube();
        let top = retain_faces(&c, |i| i == 2 || i == 3);
        assert_eq!(top.faces.len(), 2);
        assert_eq!(top.vertices.len(), 4);
        assert!(top.vertices.iter().all(|p| p[2] == 1.0));
        assert!((top.area() - 1.0).abs() < 1e-12);
    }
}
