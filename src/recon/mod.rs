//! Surface reconstruction from tactile point clouds, and the coverage and distance
//! metrics that compare what was felt with the ground truth.
//!
//! Pure algorithms on plain data ([`PointCloud`], [`TriMesh`]); no I/O except in [`io`]
//! (mesh files) and [`log_cloud`] (reads run logs, never writes them). Everything is deterministic: seeded sampling, sorted outputs, no hash-map
//! iteration order in results.
//!
//! The pipeline ([`reconstruct`]): [`voxel`] down-sampling → statistical [`outlier`]
//! removal → PCA [`normals`] (oriented by the cloud's own normals, e.g. contact normals,
//! when present) → screened [`poisson`] reconstruction on a grid solved by multigrid-preconditioned CG,
//! surface extracted by [`isosurface`] (marching tetrahedra: closed meshes) → [`trim`]med
//! to the data unless watertight.
//!
//! Metrics: [`mod@coverage`] (fraction of a ground-truth surface within a distance of the
//! tactile points, also over time), [`distance`] (point-to-mesh, Chamfer, Hausdorff),
//! built on [`sample`] (area-uniform surface samples), [`knn`] (k-d tree) and [`proximity`]
//! (exact within-distance tests over clouds of near-duplicates).
//!
//! From logs: [`log_cloud`] streams a run's contacts into a cloud in the object's frame;
//! [`evaluate`](mod@evaluate) finds the ground truth and compares.
//!
//! [`TriMesh`]: crate::model::mesh::TriMesh
pub mod cloud;
pub mod coverage;
pub mod distance;
pub mod error;
pub mod evaluate;
pub mod grid;
pub mod io;
pub mod isosurface;
pub mod knn;
pub mod log_cloud;
mod multigrid;
pub mod normals;
pub mod outlier;
pub mod pipeline;
pub mod poisson;
pub mod proximity;
pub mod sample;
pub mod scene;
pub mod topology;
pub mod trim;
pub mod voxel;

pub use cloud::PointCloud;
pub use coverage::{
    coverage, coverage_and_milestones, coverage_over_time, CoverageMilestones, CoverageOptions,
    CoverageTracker, COVERAGE_MILESTONES,
};
pub use distance::{
    mesh_distance, point_set_distance, points_mesh_distance, points_to_mesh_distances,
    DistanceOptions, DistanceSummary, MeshDistance,
};
pub use error::ReconError;
pub use evaluate::{
    evaluate, log_coverage_milestones, logged_object_mesh, place_truth, truth_for, ReconReport,
    Truth, TruthError, TruthSource,
};
pub use knn::PointIndex;
pub use log_cloud::{
    cloud_from_log, recon_options_for_contacts, CloudFrame, LogCloud, LogCloudBuilder,
    LogCloudError,
};
pub use normals::{estimate_normals, NormalOptions, Orientation};
pub use outlier::{remove_outliers, OutlierOptions};
pub use pipeline::{reconstruct, ReconOptions, ReconStats, Reconstruction};
pub use poisson::{
    poisson_surface, PoissonOptions, PoissonStats, PoissonSurface, MIN_SURFACE_POINTS,
};
pub use sample::{sample_surface, SurfaceSamples};
pub use topology::{edge_report, is_closed, EdgeReport};
pub use voxel::{voxel_downsample, VoxelOptions};
