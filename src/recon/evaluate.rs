//! Comparing what was felt with the ground truth: the [`ReconReport`] of a reconstructed
//! run (coverage of the truth by the tactile points, Chamfer and Hausdorff distances
//! between the reconstructed surface and the truth), and where the truth comes from
//! ([`Truth`]: a built-in object's mesh by the log's object name, the mesh a mesh-object
//! log embeds, a user object's mesh file at its scale and pose, or a mesh file as it is).
//!
//! Built-in objects' meshes are in the object's frame, the frame of a [`LogCloud`] in
//! [`CloudFrame::Object`]. A cloud in the world frame (a log without object pose) is
//! compared with the truth placed at the header's pose when it has one, else as it is.
//!
//! [`LogCloud`]: super::log_cloud::LogCloud
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::cloud::PointCloud;
use super::coverage::{coverage_and_milestones, CoverageMilestones, CoverageOptions};
use super::distance::{mesh_distance, DistanceOptions};
use super::error::ReconError;
use super::io::read_mesh_file;
use super::log_cloud::{pose_rotation, CloudFrame};
use crate::log::RunHeader;
use crate::model::builtin_object;
use crate::model::mesh::TriMesh;
use crate::model::{EmbeddedMesh, MeshObjectOptions};

/// Where a ground-truth mesh came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TruthSource {
    /// The built-in object of this name.
    Builtin(String),
    /// A mesh file, in the cloud's frame.
    File(PathBuf),
    /// The mesh object embedded in the log (`[object_mesh]` of its options), by name.
    Embedded(String),
    /// A user object's mesh file (`--object-mesh`), scaled and placed.
    ObjectMesh(PathBuf),
}

/// A ground-truth surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// The mesh, in the frame of the cloud it is compared with.
    pub mesh: TriMesh,
    /// Where it came from.
    pub source: TruthSource,
}

/// Why no ground truth could be had.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// A `--truth` mesh file that cannot be read.
    #[error("cannot load the ground-truth mesh {}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ReconError,
    },
    /// The mesh file has no face with area.
    #[error("the ground-truth mesh {} has no surface ({faces} faces)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// Faces read.
        faces: usize,
    },
}

/// The ground truth for a cloud of the run `header` in `frame`: the mesh file `file` if
/// given (taken to be in the cloud's frame), else the built-in object named in the header
/// (`Ok(None)` when the header names no built-in object).
pub fn truth_for(
    header: &RunHeader,
    frame: CloudFrame,
    file: Option<&Path>,
) -> Result<Option<Truth>, TruthError> {
    if let Some(path) = file {
        let mesh = read_mesh_file(path).map_err(|source| TruthError::File {
            path: path.to_path_buf(),
            source,
        })?;
        if !(mesh.area() > 0.0) {
            return Err(TruthError::Empty {
                path: path.to_path_buf(),
                faces: mesh.faces.len(),
            });
        }
        return Ok(Some(Truth {
            mesh,
            source: TruthSource::File(path.to_path_buf()),
        }));
    }
    if let Some(m) = logged_object_mesh(header) {
        return Ok(Some(place_truth(
            m.truth,
            None,
            header,
            frame,
            TruthSource::Embedded(header.object.clone()),
        )));
    }
    let Ok(spec) = builtin_object(&header.object) else {
        return Ok(None);
    };
    Ok(Some(place_truth(
        spec.truth_mesh(),
        None,
        header,
        frame,
        TruthSource::Builtin(header.object.clone()),
    )))
}

/// The mesh object a log's options embed (`[object_mesh]`), if any.
pub fn logged_object_mesh(header: &RunHeader) -> Option<EmbeddedMesh> {
    let table: toml::Table = toml::from_str(&header.options_toml).ok()?;
    let m: MeshObjectOptions = table.get("object_mesh")?.clone().try_into().ok()?;
    m.embedded
}

/// A truth `mesh` given in an object's own frame, placed for a cloud of the run `header` in
/// `frame`: with `pose` (the object's world pose, e.g. `--object-pose`), a cloud in the world
/// frame gets the mesh at `pose` and a cloud in the object frame the mesh at `pose` relative
/// to the header's object pose; without, the mesh is taken to be the logged object's
/// (placed at the header's pose for a world-frame cloud).
pub fn place_truth(
    mut mesh: TriMesh,
    pose: Option<([f64; 3], [f64; 4])>,
    header: &RunHeader,
    frame: CloudFrame,
    source: TruthSource,
) -> Truth {
    let v = |p: [f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let logged = pose_rotation(header.object_quat).map(|r| (r, v(header.object_pos)));
    let given = pose.and_then(|(p, q)| pose_rotation(q).map(|r| (r, v(p))));
    match (frame, given, logged) {
        (CloudFrame::World, Some((r, t)), _) | (CloudFrame::World, None, Some((r, t))) => {
            mesh.transform(&r, t)
        }
        (CloudFrame::Object, Some((r, t)), Some((lr, lt))) => {
            let inv = lr.inverse();
            mesh.transform(&(inv * r), inv * (t - lt))
        }
        _ => {}
    }
    Truth { mesh, source }
}

/// The figures of `palpate recon` (its JSON keys are a public interface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconReport {
    /// Tactile points (contacts) in the log.
    pub points: usize,
    /// Vertices of the reconstructed mesh.
    pub vertices: usize,
    /// Faces of the reconstructed mesh.
    pub faces: usize,
    /// Fraction of the truth's area within the coverage distance of a tactile point
    /// (`None` without ground truth).
    pub coverage: Option<f64>,
    /// Chamfer distance, mesh ↔ truth (mm): `½ (mean mesh→truth + mean truth→mesh)`.
    pub chamfer_mm: Option<f64>,
    /// Hausdorff distance, mesh ↔ truth (mm): the larger directed maximum.
    pub hausdorff_mm: Option<f64>,
    /// Mean distance of the mesh's surface to the truth (mm).
    pub mesh_to_truth_mm: Option<f64>,
    /// Mean distance of the truth's surface to the mesh (mm).
    pub truth_to_mesh_mm: Option<f64>,
    /// The coverage distance (mm).
    pub coverage_distance_mm: f64,
    /// `object` or `world`.
    pub frame: CloudFrame,
    /// The truth's source, if any.
    pub truth: Option<TruthSource>,
    /// Coverage after 10, 25 and 50 s (`coverage_10s`, ...; `null` without ground truth,
    /// without contact times, or after the end of the run).
    #[serde(flatten)]
    pub milestones: CoverageMilestones,
}

/// The report of `mesh`, reconstructed from `cloud` of a run that lasted `run_end`
/// seconds, against `truth`.
pub fn evaluate(
    cloud: &PointCloud,
    mesh: &TriMesh,
    frame: CloudFrame,
    truth: Option<&Truth>,
    run_end: f64,
    cov: &CoverageOptions,
    dist: &DistanceOptions,
) -> Result<ReconReport, ReconError> {
    let mut r = ReconReport {
        points: cloud.len(),
        vertices: mesh.vertices.len(),
        faces: mesh.faces.len(),
        coverage: None,
        chamfer_mm: None,
        hausdorff_mm: None,
        mesh_to_truth_mm: None,
        truth_to_mesh_mm: None,
        coverage_distance_mm: cov.distance * 1e3,
        frame,
        truth: truth.map(|t| t.source.clone()),
        milestones: CoverageMilestones::default(),
    };
    if let Some(t) = truth {
        let (full, milestones) =
            coverage_and_milestones(&t.mesh, &cloud.points, cloud.times.as_deref(), run_end, cov)?;
        r.coverage = Some(full);
        r.milestones = milestones;
        let d = mesh_distance(mesh, &t.mesh, dist)?;
        r.chamfer_mm = Some(d.chamfer * 1e3);
        r.hausdorff_mm = Some(d.hausdorff * 1e3);
        r.mesh_to_truth_mm = Some(d.mean_a_to_b * 1e3);
        r.truth_to_mesh_mm = Some(d.mean_b_to_a * 1e3);
    }
    Ok(r)
}

/// The coverage milestones of the run logged at `path` against its built-in object (see
/// [`CoverageMilestones`]), with the default coverage options; `Ok(None)` when the log's
/// object has no ground truth. The tactile points of a damaged log's intact steps count.
pub fn log_coverage_milestones(path: &Path) -> Result<Option<CoverageMilestones>, String> {
    let log = super::log_cloud::cloud_from_log(path).map_err(|e| e.to_string())?;
    let Some(truth) = truth_for(&log.header, log.frame, None).map_err(|e| e.to_string())? else {
        return Ok(None);
    };
    let times = log.cloud.times.clone().unwrap_or_default();
    CoverageMilestones::compute(
        &truth.mesh,
        &log.cloud.points,
        &times,
        log.header.duration,
        &CoverageOptions::default(),
    )
    .map(Some)
    .map_err(|e| e.to_string())
}
