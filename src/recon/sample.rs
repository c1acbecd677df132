//! Area-uniform random sampling of a triangle mesh's surface, seeded (ChaCha8) so the same
//! mesh, count and seed always give the same points.
use super::error::ReconError;
use super::topology::validate_mesh;
use crate::model::mesh::TriMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Points on a surface with the face each lies on and that face's unit normal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceSamples {
    /// Positions.
    pub points: Vec<[f64; 3]>,
    /// Face index of each point.
    pub faces: Vec<usize>,
    /// Unit normal of each point's face (`(b − a) × (c − a)`, outward for a CCW mesh).
    pub normals: Vec<[f64; 3]>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `n` points drawn independently and uniformly by area over `mesh`'s surface.
///
/// Errors if the mesh has out-of-range indices, non-finite vertices or no area.
pub fn sample_surface(mesh: &TriMesh, n: usize, seed: u64) -> Result<SurfaceSamples, ReconError> {
    validate_mesh(mesh)?;
    let mut cumulative = Vec::with_capacity(mesh.faces.len());
    let mut total = 0.0;
    for i in 0..mesh.faces.len() {
        total += mesh.face_area(i);
        cumulative.push(total);
    }
    if !(total > 0.0 && total.is_finite()) {
        return Err(ReconError::EmptyMesh(format!(
            "cannot sample a surface of area {total} ({} faces)",
            mesh.faces.len()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = SurfaceSamples {
        points: Vec::with_capacity(n),
        faces: Vec::with_capacity(n),
        normals: Vec::with_capacity(n),
    };
    let last = mesh.faces.len() - 1;
    for _ in 0..n {
        let target = rng.gen::<f64>() * total;
        // First face whose cumulative area exceeds the target (zero-area faces are never
        // picked: their cumulative value equals the previous one).
        let f = cumulative.partition_point(|&c| c <= target).min(last);
        let [a, b, c] = mesh.triangle(f);
        let (r1, r2): (f64, f64) = (rng.gen(), rng.gen());
        let s = r1.sqrt();
        let (wa, wb, wc) = (1.0 - s, s * (1.0 - r2), s * r2);
        out.points.push([
            wa * a[0] + wb * b[0] + wc * c[0],
            wa * a[1] + wb * b[1] + wc * c[1],
            wa * a[2] + wb * b[2] + wc * c[2],
        ]);
        out.faces.push(f);
        let nrm = cross(sub(b, a), sub(c, a));
        let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        out.normals.push(if len > 0.0 {
            nrm.map(|x| x / len)
        } else {
            [0.0; 3]
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::topology::tests::cube;
    use super::*;

    #[test]
    fn uniform_by_area_and_on_surface() {
        // Stretch the cube to 1×1×3: side faces get 3× the samples of the top.
        let mut c = cube();
        for v in &mut c.vertices {
            v[2] *= 3.0;
        }
        let s = sample_surface(&c, 14000, 1).unwrap_or_default();
        assert_eq!(s.points.len(), 14000);
        let top = s
            .points
            .iter()
            .filter(|p| (p[2] - 3.0).abs() < 1e-12)
            .count();
        let side = s.points.iter().filter(|p| p[0].abs() < 1e-12).count();
        // Expected 1/14 and 3/14 of the samples.
        assert!((top as f64 - 1000.0).abs() < 120.0, "{top}");
        assert!((side as f64 - 3000.0).abs() < 200.0, "{side}");
        for (p, n) in s.points.iter().zip(&s.normals) {
            // On the face its normal says: n = ±e_a puts p[a] at 0 or at the far side.
            let a = (0..3).find(|&a| n[a].abs() == 1.0).unwrap_or(3);
            assert!(a < 3, "{n:?}");
            let hi = if a == 2 { 3.0 } else { 1.0 };
            let want = if n[a] > 0.0 { hi } else { 0.0 };
            assert!((p[a] - want).abs() < 1e-12, "{p:?} {n:?}");
            for (b, &pb) in p.iter().enumerate() {
                let hb = if b == 2 { 3.0 } else { 1.0 };
                assert!(pb >= -1e-12 && pb <= hb + 1e-12);
            }
        }
        assert_eq!(s, sample_surface(&c, 14000, 1).unwrap_or_default());
        assert_ne!(
            s.points,
            sample_surface(&c, 14000, 2).unwrap_or_default().points
        );
    }

    #[test]
    fn rejects_meshes_without_area() {
        assert!(sample_surface(&TriMesh::default(), 10, 0).is_err());
        let flat = TriMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            faces: vec![[0, 1, 2]],
        };
        assert!(sample_surface(&flat, 10, 0).is_err());
        let bad = TriMesh {
            vertices: vec![[0.0; 3]],
            faces: vec![[0, 1, 2]],
        };
        assert!(sample_surface(&bad, 10, 0).is_err());
    }
}
