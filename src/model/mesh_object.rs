//! User objects from a mesh file: the `[object_mesh]` table of the run configuration
//! ([`MeshObjectOptions`], what `--object-mesh FILE --object-scale S --object-pose ...`
//! set) and, once the file is loaded, the object itself embedded in that table
//! ([`EmbeddedMesh`]: the repaired mesh in metres as the ground truth, its convex hulls for
//! MuJoCo, the decomposition's error and what was repaired). The configuration is stored in
//! every log, so a log of a mesh object carries its object: replay, re-simulation and
//! reconstruction need no file.
//!
//! The object's frame is the file's frame scaled by `scale` (file units × S = metres).
//! Loading the file (reading, hashing, caching the decomposition) is `palpate::object_file`'s;
//! nothing here does I/O.
use super::convex_decomposition::{DecompositionOptions, DecompositionReport};
/// [`MeshObjectError`] lives with [`super::ModelError`], which wraps it.
pub use super::error::MeshObjectError;
use super::hull::ConvexHull;
use super::mesh::TriMesh;
use super::mesh_repair::{mesh_aabb, MeshLimits, RepairReport};
use super::object::{ObjectSpec, DEFAULT_OBJECT_MASS};
use serde::{Deserialize, Serialize};

/// Prefix of a mesh object's name (`mesh:mug`), which no built-in object has.
pub const MESH_OBJECT_PREFIX: &str = "mesh:";

/// A pose `[x, y, z, qw, qx, qy, qz]` as position and unit quaternion (the quaternion
/// normalised; a zero one stays zero).
pub fn split_pose(p: [f64; 7]) -> ([f64; 3], [f64; 4]) {
    let n = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5] + p[6] * p[6]).sqrt();
    let n = if n > 0.0 { n } else { 1.0 };
    ([p[0], p[1], p[2]], [p[3] / n, p[4] / n, p[5] / n, p[6] / n])
}

/// Default of [`MeshObjectOptions::start_clearance`] (m).
pub const DEFAULT_START_CLEARANCE: f64 = 0.01;

/// The `[object_mesh]` table: a user mesh as the scenario's object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshObjectOptions {
    /// The mesh file (.stl, .obj, .ply) as given; once embedded only a record.
    pub file: String,
    /// Scale from the file's units to metres (default 1: the file is in metres).
    pub scale: f64,
    /// Pose of the object's frame in the world, `[x, y, z, qw, qx, qy, qz]`. Absent
    /// (default): unrotated, the mesh's bounding-box centre where the scenario puts the
    /// centre of its built-in object's box.
    pub pose: Option<[f64; 7]>,
    /// Mass (kg), for the metrics (default 0.3).
    pub mass: f64,
    /// Limits of the mesh check.
    pub limits: MeshLimits,
    /// Options of the convex decomposition.
    pub decomposition: DecompositionOptions,
    /// An exploration whose robot overlaps the object at its start is raised until nothing
    /// overlaps, then by this much more (m, default 0.01;
    /// [`crate::scenario::clearance`]): a link that starts inside the convex pieces is
    /// wedged between them with kilonewtons.
    pub start_clearance: f64,
    /// blake3 of the file's bytes (hex), filled when the file is loaded.
    pub blake3: String,
    /// The loaded object; filled when the file is loaded.
    pub embedded: Option<EmbeddedMesh>,
}

impl Default for MeshObjectOptions {
    fn default() -> Self {
        MeshObjectOptions {
            file: String::new(),
            scale: 1.0,
            pose: None,
            mass: DEFAULT_OBJECT_MASS,
            limits: MeshLimits::default(),
            decomposition: DecompositionOptions::default(),
            start_clearance: DEFAULT_START_CLEARANCE,
            blake3: String::new(),
            embedded: None,
        }
    }
}

/// A loaded mesh object, in its own frame (metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmbeddedMesh {
    /// The ground truth: the file's mesh, scaled and repaired.
    pub truth: TriMesh,
    /// The convex pieces MuJoCo collides.
    pub hulls: Vec<ConvexHull>,
    /// How well the hulls fit the truth.
    pub report: DecompositionReport,
    /// What the check repaired and found.
    pub repair: RepairReport,
}

impl MeshObjectOptions {
    /// The options for `file` at `scale`, everything else default.
    pub fn new(file: impl Into<String>, scale: f64) -> Self {
        MeshObjectOptions {
            file: file.into(),
            scale,
            ..Default::default()
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(format!(
                "object_mesh.scale must be a positive number, got {}",
                self.scale
            ));
        }
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(format!("object_mesh.mass must be > 0, got {}", self.mass));
        }
        if !(self.start_clearance.is_finite() && self.start_clearance >= 0.0) {
            return Err(format!(
                "object_mesh.start_clearance must be a length >= 0 (m), got {}",
                self.start_clearance
            ));
        }
        if let Some(p) = &self.pose {
            let qn = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5] + p[6] * p[6]).sqrt();
            if !p.iter().all(|x| x.is_finite()) || !(qn > 1e-9) {
                return Err(format!(
                    "object_mesh.pose must be x,y,z,qw,qx,qy,qz with finite numbers and a \
                     non-zero quaternion, got {p:?}"
                ));
            }
        }
        self.decomposition.validate()
    }

    /// The object's name: `mesh:` and the file's stem.
    pub fn name(&self) -> String {
        let stem = std::path::Path::new(&self.file)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("object");
        format!("{MESH_OBJECT_PREFIX}{stem}")
    }

    /// The given pose as position and unit quaternion `(w, x, y, z)`, if any.
    pub fn given_pose(&self) -> Option<([f64; 3], [f64; 4])> {
        self.pose.map(split_pose)
    }

    /// The loaded object, or [`MeshObjectError::NotLoaded`].
    pub fn embedded(&self) -> Result<&EmbeddedMesh, MeshObjectError> {
        self.embedded
            .as_ref()
            .ok_or_else(|| MeshObjectError::NotLoaded {
                file: self.file.clone(),
            })
    }

    /// The object: the hulls as its collision pieces, the truth mesh as its surface.
    pub fn object(&self) -> Result<ObjectSpec, MeshObjectError> {
        self.validate().map_err(MeshObjectError::Invalid)?;
        let e = self.embedded()?;
        Ok(ObjectSpec::from_mesh(
            self.name(),
            e.truth.clone(),
            e.hulls.clone(),
            self.mass,
        ))
    }

    /// The world pose of the object's frame: the given one, or unrotated with the truth's
    /// bounding-box centre at `centre`.
    pub fn placement(&self, centre: [f64; 3]) -> Result<([f64; 3], [f64; 4]), MeshObjectError> {
        if let Some(p) = self.given_pose() {
            return Ok(p);
        }
        let (lo, hi) = mesh_aabb(&self.embedded()?.truth);
        let c: [f64; 3] = std::array::from_fn(|k| centre[k] - 0.5 * (lo[k] + hi[k]));
        Ok((c, [1.0, 0.0, 0.0, 0.0]))
    }
}
