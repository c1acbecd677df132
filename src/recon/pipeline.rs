//! [`reconstruct`]: the whole point-cloud → mesh pipeline with its options: voxel
//! down-sampling, outlier removal, normal estimation (oriented by the cloud's own normals
//! when it has them), screened Poisson, trimming.
use super::cloud::PointCloud;
use super::error::ReconError;
use super::normals::{estimate_normals, NormalOptions};
use super::outlier::{remove_outliers, OutlierOptions};
use super::poisson::{poisson_surface, PoissonOptions, PoissonStats, MIN_SURFACE_POINTS};
use super::voxel::{voxel_downsample, VoxelOptions};
use crate::model::mesh::TriMesh;
use serde::{Deserialize, Serialize};

/// Options of [`reconstruct`], one section per stage (each with its own defaults).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReconOptions {
    /// Voxel down-sampling (default: 1 mm voxels).
    pub voxel: VoxelOptions,
    /// Statistical outlier removal (default: k = 8, 2 σ).
    pub outliers: OutlierOptions,
    /// Normal estimation (default: k = 12, outward).
    pub normals: NormalOptions,
    /// Surface solve, extraction and trimming (default: depth 7, β = 4, trimmed at 5 mm).
    pub poisson: PoissonOptions,
}

/// Point counts through the pipeline and the surface solve's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconStats {
    /// Points given.
    pub input_points: usize,
    /// Points after voxel down-sampling.
    pub after_voxel: usize,
    /// Points after outlier removal (those the surface is built from).
    pub after_outliers: usize,
    /// The Poisson stage's figures.
    pub poisson: PoissonStats,
}

/// Result of [`reconstruct`].
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstruction {
    /// The cleaned cloud the surface was built from, with the estimated normals (times
    /// kept if the input had them).
    pub cloud: PointCloud,
    /// The surface: closed if `poisson.watertight`, else trimmed to the data.
    pub mesh: TriMesh,
    /// Counts and solver figures.
    pub stats: ReconStats,
}

/// Reconstructs a surface from a tactile point cloud (see the module doc). The cloud's
/// normals, if any, only orient the estimated ones (see [`NormalOptions`]).
///
/// Errors when the cloud is empty, malformed, or has fewer than
/// [`MIN_SURFACE_POINTS`] points left after cleaning, and on invalid options.
pub fn reconstruct(cloud: &PointCloud, opts: &ReconOptions) -> Result<Reconstruction, ReconError> {
    if cloud.is_empty() {
        return Err(ReconError::NoPoints);
    }
    cloud.validate()?;
    let enough = |c: &PointCloud, stage: &'static str| {
        if c.len() < MIN_SURFACE_POINTS {
            Err(ReconError::TooFewPoints {
                stage,
                got: c.len(),
                needed: MIN_SURFACE_POINTS,
            })
        } else {
            Ok(())
        }
    };
    enough(cloud, "in the cloud")?;
    let down = voxel_downsample(cloud, &opts.voxel)?;
    enough(&down, "after voxel down-sampling")?;
    let after_voxel = down.len();
    let mut clean = remove_outliers(&down, &opts.outliers)?;
    enough(&clean, "after outlier removal")?;
    let normals = estimate_normals(&clean.points, clean.normals.as_deref(), &opts.normals)?;
    let surface = poisson_surface(&clean.points, &normals, &opts.poisson)?;
    clean.normals = Some(normals);
    Ok(Reconstruction {
        stats: ReconStats {
            input_points: cloud.len(),
            after_voxel,
            after_outliers: clean.len(),
            poisson: surface.stats,
        },
        cloud: clean,
        mesh: surface.mesh,
    })
}

#[cfg(test)]
mod tests {
    use super::super::distance::{points_mesh_distance, DistanceOptions};
    use super::super::topology::edge_report;
    use super::*;
    use rand::{Rng, SeedableRng};

    fn sphere_cloud(n: usize, r: f64, seed: u64) -> PointCloud {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let pts = (0..n)
            .map(|_| loop {
                let v: [f64; 3] = [
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ];
                let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                if l > 0.1 && l <= 1.0 {
                    break v.map(|c| c * r / l);
                }
            })
            .collect();
        PointCloud::new(pts)
    }

    /// Points uniformly on the surface of an axis-aligned box of half-sizes `h`.
    fn box_cloud(n: usize, h: [f64; 3], seed: u64) -> PointCloud {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let areas = [h[1] * h[2], h[0] * h[2], h[0] * h[1]];
        let total: f64 = areas.iter().sum();
        let pts = (0..n)
            .map(|_| {
                let mut t = rng.gen::<f64>() * total;
                let mut axis = 0;
                while axis < 2 && t > areas[axis] {
                    t -= areas[axis];
                    axis += 1;
                }
                let side = if rng.gen::<bool>() { 1.0 } else { -1.0 };
                let mut p = [0.0; 3];
                for (a, pa) in p.iter_mut().enumerate() {
                    *pa = if a == axis {
                        side * h[a]
                    } else {
                        rng.gen_range(-h[a]..h[a])
                    };
                }
                p
            })
            .collect();
        PointCloud::new(pts)
    }

    fn box_distance(p: &[f64; 3], h: [f64; 3]) -> f64 {
        // Distance to the surface of the box (inside or outside).
        let q: Vec<f64> = (0..3).map(|a| p[a].abs() - h[a]).collect();
        let outside = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
        let inside = q.iter().copied().fold(f64::NEG_INFINITY, f64::max).min(0.0);
        outside + inside.abs()
    }

    fn watertight(depth: u32) -> ReconOptions {
        ReconOptions {
            poisson: PoissonOptions {
                depth,
                watertight: true,
                ..PoissonOptions::default()
            },
            ..ReconOptions::default()
        }
    }

    #[test]
    fn sphere_reconstructs_closed_within_a_millimetre() {
        let r = 0.05;
        let cloud = sphere_cloud(20_000, r, 1);
        let rec = reconstruct(&cloud, &watertight(6)).unwrap_or_else(|e| panic!("{e}"));
        let rep = edge_report(&rec.mesh);
        assert!(rep.is_closed(), "{rep:?}");
        // Chamfer between the true sphere (its samples) and the mesh: exact distances
        // from sphere samples to the mesh, and from mesh samples to the sphere.
        let truth = sphere_cloud(20_000, r, 2).points;
        let d = points_mesh_distance(&truth, &rec.mesh, &DistanceOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let mesh_to_sphere: f64 = super::super::sample::sample_surface(&rec.mesh, 20_000, 3)
            .unwrap_or_default()
            .points
            .iter()
            .map(|p| ((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - r).abs())
            .sum::<f64>()
            / 20_000.0;
        let chamfer = 0.5 * (d.mean_a_to_b + mesh_to_sphere);
        // Required: within 1 mm. Measured ≈ 0.07 mm at this depth (1.8 mm cells).
        assert!(
            chamfer < 0.25e-3,
            "chamfer {chamfer}, {d:?}, {:?}",
            rec.stats
        );
        assert!(d.max_a_to_b < 1.5e-3, "{d:?}");
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((rec.mesh.signed_volume() - vol).abs() < 0.05 * vol);
        assert!(rec.stats.after_voxel < 20_000);
    }

    #[test]
    fn box_reconstructs_closed_within_a_millimetre() {
        let h = [0.04, 0.025, 0.015];
        let cloud = box_cloud(30_000, h, 4);
        let rec = reconstruct(&cloud, &watertight(6)).unwrap_or_else(|e| panic!("{e}"));
        assert!(edge_report(&rec.mesh).is_closed());
        // Box → mesh: exact; mesh → box: exact distance to the box surface.
        let truth = box_cloud(20_000, h, 5).points;
        let d = points_mesh_distance(&truth, &rec.mesh, &DistanceOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let samples = super::super::sample::sample_surface(&rec.mesh, 20_000, 6)
            .unwrap_or_default()
            .points;
        let back: f64 = samples.iter().map(|p| box_distance(p, h)).sum::<f64>() / 20_000.0;
        let chamfer = 0.5 * (d.mean_a_to_b + back);
        // Required: within 1 mm. Measured ≈ 0.03 mm (edges and corners get rounded).
        assert!(chamfer < 0.25e-3, "chamfer {chamfer} {d:?} {:?}", rec.stats);
        let vol = 8.0 * h[0] * h[1] * h[2];
        assert!((rec.mesh.signed_volume() - vol).abs() < 0.05 * vol);
    }

    #[test]
    fn contact_normals_orient_the_surface() {
        // Contact normals point into the object (from the link into the environment).
        let r = 0.04;
        let mut cloud = sphere_cloud(6_000, r, 10);
        cloud.normals = Some(cloud.points.iter().map(|p| p.map(|c| -c / r)).collect());
        let mut o = watertight(6);
        o.normals.reference_inward = true;
        let rec = reconstruct(&cloud, &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(!rec.stats.poisson.flipped_normals);
        let normals = rec.cloud.normals.clone().unwrap_or_default();
        assert_eq!(normals.len(), rec.cloud.len());
        for (p, n) in rec.cloud.points.iter().zip(&normals) {
            let radial = p.map(|c| c / r);
            let cos = radial[0] * n[0] + radial[1] * n[1] + radial[2] * n[2];
            assert!(cos > 0.95, "{cos}");
        }
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((rec.mesh.signed_volume() - vol).abs() < 0.05 * vol);
        // Forgetting `reference_inward`: the normals come out inward, the solver notices
        // and flips them; the surface is the same.
        o.normals.reference_inward = false;
        let wrong = reconstruct(&cloud, &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(wrong.stats.poisson.flipped_normals);
        assert_eq!(wrong.mesh, rec.mesh);
    }

    #[test]
    fn trimming_keeps_the_touched_part() {
        let r = 0.05;
        let full = sphere_cloud(8_000, r, 7);
        // Only the upper half was touched.
        let keep: Vec<bool> = full.points.iter().map(|p| p[2] > 0.0).collect();
        let half = full.filter(&keep);
        let mut o = ReconOptions::default();
        o.poisson.depth = 6;
        let rec = reconstruct(&half, &o).unwrap_or_else(|e| panic!("{e}"));
        assert!(rec.stats.poisson.faces_before_trim > rec.mesh.faces.len());
        let zmin = rec
            .mesh
            .vertices
            .iter()
            .map(|p| p[2])
            .fold(f64::INFINITY, f64::min);
        assert!(zmin > -0.0075, "{zmin}");
        // The upper hemisphere's area is 2πr² ≈ 0.0157 m².
        let a = rec.mesh.area();
        assert!(
            (a - 2.0 * std::f64::consts::PI * r * r).abs() < 0.2 * a,
            "{a}"
        );
    }

    #[test]
    fn deterministic() {
        let cloud = sphere_cloud(3_000, 0.03, 8);
        let mut o = ReconOptions::default();
        o.poisson.depth = 5;
        let a = reconstruct(&cloud, &o).unwrap_or_else(|e| panic!("{e}"));
        let b = reconstruct(&cloud, &o).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a, b);
        assert!(!a.mesh.faces.is_empty());
    }

    #[test]
    fn too_few_or_no_points() {
        assert!(matches!(
            reconstruct(&PointCloud::default(), &ReconOptions::default()),
            Err(ReconError::NoPoints)
        ));
        let few = sphere_cloud(9, 0.05, 9);
        let e = reconstruct(&few, &ReconOptions::default());
        assert!(matches!(
            e,
            Err(ReconError::TooFewPoints {
                got: 9,
                needed: 10,
                ..
            })
        ));
        // 50 points that collapse into one voxel.
        let tiny = sphere_cloud(50, 1e-4, 9);
        let e = reconstruct(&tiny, &ReconOptions::default());
        assert!(matches!(e, Err(ReconError::TooFewPoints { .. })), "{e:?}");
        let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("at least 10"), "{msg}");
    }

    #[test]
    fn options_parse_with_defaults_and_reject_unknown_fields() {
        let o: ReconOptions =
            serde_json::from_str(r#"{"poisson": {"depth": 6}}"#).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(o.poisson.depth, 6);
        assert_eq!(o.poisson.screening, 4.0);
        assert_eq!(o.voxel, VoxelOptions::default());
        assert!(serde_json::from_str::<ReconOptions>(r#"{"poisson": {"dpeth": 6}}"#).is_err());
        assert!(serde_json::from_str::<ReconOptions>(r#"{"voxels": {}}"#).is_err());
        let t: ReconOptions = toml::from_str("[normals]\norientation = \"propagate\"\n")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            t.normals.orientation,
            super::super::normals::Orientation::Propagate
        );
    }
}
