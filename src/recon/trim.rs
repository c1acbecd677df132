//! Trimming a reconstructed surface to where there is data: Poisson closes every surface,
//! inventing it where nothing was touched; this drops the faces whose centroid is farther
//! than a given distance from every input point.
use super::knn::PointIndex;
use super::topology::retain_faces;
use crate::model::mesh::TriMesh;

/// The faces of `mesh` whose centroid lies within `max_distance` of a point of `index`,
/// with unused vertices dropped (order kept). An empty index keeps nothing.
pub fn trim_to_points(mesh: &TriMesh, index: &PointIndex, max_distance: f64) -> TriMesh {
    // `retain_faces` only asks about faces whose indices are in range.
    retain_faces(mesh, |i| {
        let [a, b, c] = mesh.triangle(i);
        let g = [
            (a[0] + b[0] + c[0]) / 3.0,
            (a[1] + b[1] + c[1]) / 3.0,
            (a[2] + b[2] + c[2]) / 3.0,
        ];
        matches!(index.nearest(&g), Some((_, d)) if d <= max_distance)
    })
}

#[cfg(test)]
mod tests {
    use super::super::topology::tests::cube;
    use super::*;

    #[test]
    fn keeps_only_faces_near_points() {
        let c = cube();
        // Points on the top face only.
        let pts: Vec<[f64; 3]> = (0..25)
            .map(|i| [(i % 5) as f64 * 0.25, (i / 5) as f64 * 0.25, 1.0])
            .collect();
        let t = trim_to_points(&c, &PointIndex::new(&pts), 0.2);
        assert_eq!(t.faces.len(), 2);
        assert!(t.vertices.iter().all(|p| p[2] == 1.0));
        assert!(trim_to_points(&c, &PointIndex::new(&[]), 1.0)
            .faces
            .is_empty());
        assert_eq!(trim_to_points(&c, &PointIndex::new(&pts), 10.0), c);
    }
}
