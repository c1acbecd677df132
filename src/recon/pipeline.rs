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
    /// Statistical outlier removal (default: k = 8, 3 σ).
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
    use super::super::topology::{edge_report, validate_mesh};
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

    /// What every cloud must give (issue 29, "nothing panics"): a typed error, or a valid
    /// mesh (indices in range, finite vertices inside the grid) on a grid no larger than
    /// the requested depth allows, however large the cloud's bounding box.
    fn outcome(cloud: &PointCloud, opts: &ReconOptions) -> Result<Reconstruction, ReconError> {
        let r = reconstruct(cloud, opts);
        if let Ok(rec) = &r {
            validate_mesh(&rec.mesh).unwrap_or_else(|e| panic!("{e}"));
            let s = &rec.stats.poisson;
            assert!((4..=opts.poisson.depth).contains(&s.depth), "{s:?}");
            let most = (1usize << s.depth) + 1;
            assert!(
                s.grid_nodes.iter().all(|&n| (9..=most).contains(&n)),
                "{s:?}"
            );
            let (lo, hi) = rec.cloud.bounds().unwrap_or_default();
            for v in &rec.mesh.vertices {
                for a in 0..3 {
                    let half = 0.5 * (s.grid_nodes[a] - 1) as f64 * s.cell_size;
                    let off = (v[a] - 0.5 * (lo[a] + hi[a])).abs();
                    assert!(off <= half * (1.0 + 1e-9), "{v:?} outside the grid {s:?}");
                }
            }
        }
        r
    }

    fn unit(v: [f64; 3]) -> [f64; 3] {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / l)
    }

    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    /// Options for a cloud of contacts (reference normals pointing into the object) at
    /// `depth`.
    fn contacts_at(depth: u32) -> ReconOptions {
        let mut o = ReconOptions::default();
        o.normals.reference_inward = true;
        o.poisson.depth = depth;
        o
    }

    /// Issue 29: a flat cloud made the multigrid solve index past its coarsest level (see
    /// `multigrid::tests::a_thin_axis_whose_coarsest_level_has_no_interior_solves_along_every_axis`).
    /// Points on a plane, the three axis planes and random ones, at every depth the CLI
    /// accepts, with contact normals and without: a valid surface, and with the contact
    /// normals one along the plane.
    #[test]
    fn planar_clouds_give_a_surface_along_the_plane() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(290);
        for case in 0..12 {
            let n = match case {
                0 => [0.0, 0.0, 1.0],
                1 => [1.0, 0.0, 0.0],
                2 => [0.0, -1.0, 0.0],
                _ => unit([
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ]),
            };
            let a = unit(cross(
                n,
                if n[0].abs() < 0.9 {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                },
            ));
            let b = cross(n, a);
            let c = [0.01, -0.02, 0.3];
            let pts: Vec<[f64; 3]> = (0..800)
                .map(|_| {
                    let (s, t) = (rng.gen_range(-0.03..0.03), rng.gen_range(-0.02..0.02));
                    [0, 1, 2].map(|k| c[k] + s * a[k] + t * b[k])
                })
                .collect();
            let depth = 4 + case % 6;
            let mut cloud = PointCloud::new(pts);
            let bare = outcome(&cloud, &contacts_at(depth));
            assert!(
                matches!(bare, Ok(_) | Err(ReconError::Degenerate(_))),
                "case {case}: {bare:?}"
            );
            cloud.normals = Some(vec![n.map(|x| -x); cloud.len()]);
            let rec = outcome(&cloud, &contacts_at(depth))
                .unwrap_or_else(|e| panic!("case {case}, depth {depth}: {e}"));
            assert!(!rec.mesh.faces.is_empty(), "case {case}");
            let h = rec.stats.poisson.cell_size;
            let max = rec
                .mesh
                .vertices
                .iter()
                .map(|v| dot([0, 1, 2].map(|k| v[k] - c[k]), n).abs())
                .fold(0.0, f64::max);
            // The surface passes through the points.
            let to_mesh =
                super::super::distance::points_to_mesh_distances(&rec.cloud.points, &rec.mesh)
                    .unwrap_or_else(|e| panic!("{e}"));
            let far = to_mesh.iter().copied().fold(0.0, f64::max);
            let mean = to_mesh.iter().sum::<f64>() / to_mesh.len() as f64;
            eprintln!(
                "plane case {case} depth {depth}: points to the mesh mean {:.3}, max {:.2} cells; vertices off the plane {:.2} cells at most (cells {h:.2e} m), {} faces",
                mean / h,
                far / h,
                max / h,
                rec.mesh.faces.len()
            );
            assert!(
                far < h,
                "case {case}: a point {far} m from the mesh (cells {h})"
            );
            // The rest lies within the trimming distance of the plane.
            assert!(
                max < 0.005 + 2.0 * h,
                "case {case}: {max} m off the plane (cells {h})"
            );
        }
    }

    /// Points on a line (no plane to fit a normal to) and on a line's two ends: a typed
    /// error or a valid surface, never a panic.
    #[test]
    fn collinear_clouds_do_not_panic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(291);
        for case in 0..8 {
            let d = match case {
                0 => [0.0, 0.0, 1.0],
                1 => [1.0, 0.0, 0.0],
                2 => [0.0, 1.0, 0.0],
                _ => unit([
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ]),
            };
            let pts: Vec<[f64; 3]> = (0..300)
                .map(|_| {
                    let t = rng.gen_range(-0.05..0.05);
                    d.map(|x| 0.2 + t * x)
                })
                .collect();
            let mut cloud = PointCloud::new(pts);
            let depth = 4 + case % 6;
            let perpendicular = unit(cross(d, [0.3, 0.5, 0.7]));
            for normals in [None, Some(vec![perpendicular; cloud.len()])] {
                cloud.normals = normals;
                let r = outcome(&cloud, &contacts_at(depth));
                assert!(
                    matches!(r, Ok(_) | Err(ReconError::Degenerate(_))),
                    "case {case}: {r:?}"
                );
            }
            // Two clumps at the ends of a segment.
            let ends: Vec<[f64; 3]> = (0..40)
                .map(|i| d.map(|x| if i % 2 == 0 { 0.05 * x } else { -0.05 * x }))
                .collect();
            let e = outcome(&PointCloud::new(ends), &contacts_at(depth));
            assert!(e.is_err(), "{:?}", e.map(|r| r.stats));
        }
    }

    /// One point a million times (a log where the hand never moved): down-sampled to one
    /// voxel in one sort, then too few points, whatever the normals and times.
    #[test]
    fn a_million_copies_of_one_point_are_one_voxel() {
        let mut cloud = PointCloud::new(vec![[0.01, -0.02, 0.03]; 1_000_000]);
        cloud.normals = Some(vec![[0.0, 0.0, -1.0]; cloud.len()]);
        cloud.times = Some((0..cloud.len()).map(|i| i as f64 * 1e-3).collect());
        let t = std::time::Instant::now();
        let e = reconstruct(&cloud, &contacts_at(7));
        eprintln!("a million copies: {:?}", t.elapsed());
        assert!(
            matches!(
                e,
                Err(ReconError::TooFewPoints {
                    stage: "after voxel down-sampling",
                    got: 1,
                    needed: MIN_SURFACE_POINTS
                })
            ),
            "{e:?}"
        );
    }

    /// Empty, one, two and nine points: typed errors naming the count.
    #[test]
    fn tiny_clouds_are_too_few() {
        assert!(matches!(
            reconstruct(&PointCloud::default(), &contacts_at(7)),
            Err(ReconError::NoPoints)
        ));
        for n in [1, 2, 9] {
            let pts = (0..n).map(|i| [i as f64 * 0.01, 0.0, 0.0]).collect();
            let e = reconstruct(&PointCloud::new(pts), &contacts_at(7));
            assert!(
                matches!(e, Err(ReconError::TooFewPoints { got, stage: "in the cloud", .. }) if got == n),
                "{n}: {e:?}"
            );
        }
    }

    /// A NaN or an infinity anywhere (a coordinate, a normal, a time): an invalid-input
    /// error naming what and which point, before any work.
    #[test]
    fn non_finite_values_are_named() {
        let base = {
            let mut c = sphere_cloud(500, 0.03, 12);
            c.normals = Some(c.points.iter().map(|p| unit(p.map(|x| -x))).collect());
            c.times = Some((0..c.len()).map(|i| i as f64).collect());
            c
        };
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (what, at) in [("point", 0), ("point", 499), ("normal", 17), ("time", 250)] {
                let mut c = base.clone();
                match what {
                    "point" => c.points[at][at % 3] = bad,
                    "normal" => {
                        if let Some(n) = c.normals.as_mut() {
                            n[at][1] = bad;
                        }
                    }
                    _ => {
                        if let Some(t) = c.times.as_mut() {
                            t[at] = bad;
                        }
                    }
                }
                let e = reconstruct(&c, &contacts_at(6));
                let msg = e.as_ref().err().map(|e| e.to_string()).unwrap_or_default();
                assert!(matches!(e, Err(ReconError::InvalidInput(_))), "{e:?}");
                assert!(
                    msg.contains(&format!("{what} {at} is not finite")),
                    "{what} {at} {bad}: {msg}"
                );
            }
        }
    }

    /// Every depth `palpate recon --depth` takes (a u32): 4 to 9 reconstruct (no deeper
    /// than asked, lower for sparse points), anything else is an option error naming it.
    #[test]
    fn every_depth_is_reconstructed_or_refused() {
        let mut cloud = sphere_cloud(1500, 0.03, 13);
        cloud.normals = Some(cloud.points.iter().map(|p| unit(p.map(|x| -x))).collect());
        for depth in [0, 1, 2, 3, 10, 11, 12, 31, 32, 63, 64, 65, 1000, u32::MAX] {
            let e = reconstruct(&cloud, &contacts_at(depth));
            assert!(
                matches!(
                    e,
                    Err(ReconError::InvalidOption {
                        name: "poisson.depth",
                        ..
                    })
                ),
                "{depth}: {e:?}"
            );
        }
        for depth in 4..=9 {
            let rec =
                outcome(&cloud, &contacts_at(depth)).unwrap_or_else(|e| panic!("{depth}: {e}"));
            assert!(!rec.mesh.faces.is_empty());
        }
    }

    /// Huge coordinates: a sphere 10^12 m from the origin (the millimetre voxels still
    /// have exact keys), points spread over ±10^12 m (the grid is by depth, not by extent:
    /// a few thousand nodes), and coordinates beyond what the voxel keys hold (an option
    /// error naming the voxel size). Tiny ones: a sphere of 10^-12 m (one voxel, too few
    /// points; without down-sampling a sphere again) and of 10^-300 m.
    #[test]
    fn huge_and_tiny_coordinates() {
        let far = [1e12, -1e12, 1e12];
        let r = 0.05;
        let mut sphere = sphere_cloud(3000, r, 14);
        sphere.normals = Some(sphere.points.iter().map(|p| unit(p.map(|x| -x))).collect());
        let mut moved = sphere.clone();
        for p in &mut moved.points {
            for k in 0..3 {
                p[k] += far[k];
            }
        }
        let rec = outcome(&moved, &contacts_at(6)).unwrap_or_else(|e| panic!("{e}"));
        let h = rec.stats.poisson.cell_size;
        let err = rec
            .mesh
            .vertices
            .iter()
            .map(|v| {
                let d = [0, 1, 2].map(|k| v[k] - far[k]);
                (dot(d, d).sqrt() - r).abs()
            })
            .fold(0.0, f64::max);
        assert!(err < 2.0 * h, "{err} {:?}", rec.stats.poisson);

        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
        let spread: Vec<[f64; 3]> = (0..400)
            .map(|_| [0, 1, 2].map(|_| rng.gen_range(-1e12..1e12)))
            .collect();
        let e = outcome(&PointCloud::new(spread), &contacts_at(9));
        if let Ok(rec) = &e {
            assert_eq!(rec.stats.poisson.depth, 4, "{:?}", rec.stats);
        }

        let mut beyond = sphere.clone();
        beyond.points[7][1] = 1e20;
        let e = reconstruct(&beyond, &contacts_at(7));
        assert!(
            matches!(
                e,
                Err(ReconError::InvalidOption {
                    name: "voxel.voxel_size",
                    ..
                })
            ),
            "{e:?}"
        );

        for scale in [1e-12, 1e-300] {
            let mut small = sphere.clone();
            for p in &mut small.points {
                *p = p.map(|x| x / r * scale);
            }
            // The sphere at the origin: one voxel per octant.
            let e = reconstruct(&small, &contacts_at(7));
            assert!(
                matches!(
                    e,
                    Err(ReconError::TooFewPoints {
                        got: 8,
                        stage: "after voxel down-sampling",
                        ..
                    })
                ),
                "{e:?}"
            );
            let mut o = contacts_at(6);
            o.voxel.enabled = false;
            let e = outcome(&small, &o);
            if scale == 1e-12 {
                let rec = e.unwrap_or_else(|e| panic!("{e}"));
                let h = rec.stats.poisson.cell_size;
                let err = rec
                    .mesh
                    .vertices
                    .iter()
                    .map(|v| (dot(*v, *v).sqrt() - scale).abs())
                    .fold(0.0, f64::max);
                assert!(err < 2.0 * h, "{err} {:?}", rec.stats.poisson);
            } else {
                // 10^-300 m: cells whose square underflows.
                let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
                assert!(msg.contains("too little for a grid"), "{msg}");
            }
        }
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
