//! Loading a user mesh object from its file: the only part of user objects that does I/O.
//! Reads the mesh (.stl, .obj, .ply), hashes the file's bytes (blake3), scales it to metres,
//! checks and repairs it ([`repair_mesh`]), decomposes it into convex hulls
//! ([`decompose`]) — or reads the hulls from the cache next to the file — measures the
//! decomposition's error, and embeds the result in the [`MeshObjectOptions`] of the run
//! configuration.
//!
//! The cache is `FILE.palpate-hulls-<key>.json`, `key` the first 16 hex digits of the blake3
//! of the file's bytes, the scale, the limits and the decomposition options: a changed file
//! or option is a miss, and an unreadable or stale cache file is recomputed (and rewritten).
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::model::convex_decomposition::{decompose, decomposition_report, DecompositionError};
use crate::model::mesh_repair::repair_mesh;
use crate::model::{
    ConvexHull, DecompositionReport, EmbeddedMesh, MeshError, MeshLimits, MeshObjectOptions,
    RepairReport, TriMesh,
};
use crate::recon::error::ReconError;
use crate::recon::io::{decode_mesh, MeshFormat};

/// Version of the cache file's contents (part of the key).
const CACHE_VERSION: &str = "palpate-hulls-v2";

/// Why a mesh file cannot become an object.
#[derive(Debug, thiserror::Error)]
pub enum ObjectFileError {
    /// The file cannot be read or parsed.
    #[error("cannot read the object mesh {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: ReconError,
    },
    /// The mesh is unusable (non-finite, too large, empty, ...).
    #[error("the object mesh {} is unusable: {source}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: MeshError,
    },
    /// The convex decomposition failed.
    #[error("cannot decompose the object mesh {}: {source}", path.display())]
    Decomposition {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: DecompositionError,
    },
    /// The options are out of range.
    #[error("invalid object mesh options: {0}")]
    Invalid(String),
}

/// Where the hulls came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheOutcome {
    /// Already embedded in the options (a logged configuration): no file read.
    Embedded,
    /// Read from this cache file.
    Hit(PathBuf),
    /// Computed and written to this cache file.
    Written(PathBuf),
    /// Computed; the cache file could not be written (the message says why).
    Unwritten(PathBuf, String),
}

/// A loaded mesh object.
#[derive(Debug, Clone)]
pub struct LoadedMeshObject {
    /// The options with the object embedded.
    pub options: MeshObjectOptions,
    /// Where the hulls came from.
    pub cache: CacheOutcome,
    /// What was repaired or found, one line each (for warnings).
    pub warnings: Vec<String>,
}

impl LoadedMeshObject {
    /// The decomposition's error report.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: a loaded object is embedded"
    )]
    pub fn report(&self) -> &DecompositionReport {
        &self
            .options
            .embedded
            .as_ref()
            .expect("a loaded object is embedded")
            .report
    }
}

/// The cache file's contents.
#[derive(Debug, Serialize, Deserialize)]
struct CacheFile {
    key: String,
    hulls: Vec<ConvexHull>,
    report: DecompositionReport,
}

/// A mesh file read, hashed, scaled to metres and repaired.
#[derive(Debug, Clone)]
pub struct MeshFile {
    /// The repaired mesh (metres, the file's frame scaled).
    pub mesh: TriMesh,
    /// What the repair did.
    pub repair: RepairReport,
    /// blake3 of the file's bytes (hex).
    pub blake3: String,
    /// The file's format.
    pub format: MeshFormat,
}

impl MeshFile {
    /// What the repair did, one line each, for warnings.
    pub fn warnings(&self) -> Vec<String> {
        self.repair.warnings(self.format != MeshFormat::Stl)
    }
}

/// Reads `path`, scales it by `scale` and checks and repairs it against `limits`.
pub fn read_mesh_object_file(
    path: &Path,
    scale: f64,
    limits: &MeshLimits,
) -> Result<MeshFile, ObjectFileError> {
    let read = |source| ObjectFileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let format = MeshFormat::from_path(path).map_err(read)?;
    let bytes = std::fs::read(path).map_err(|e| {
        read(ReconError::Io {
            path: Some(path.to_path_buf()),
            source: e,
        })
    })?;
    let hash = blake3::hash(&bytes).to_hex().to_string();
    let mut mesh = decode_mesh(&bytes, format).map_err(read)?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(ObjectFileError::Invalid(format!(
            "the scale must be a positive number, got {scale}"
        )));
    }
    for p in &mut mesh.vertices {
        *p = p.map(|x| x * scale);
    }
    let (mesh, repair) = repair_mesh(&mesh, limits).map_err(|source| ObjectFileError::Mesh {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(MeshFile {
        mesh,
        repair,
        blake3: hash,
        format,
    })
}

/// The cache file of `file` for `key`.
pub fn cache_path(file: &Path, key: &str) -> PathBuf {
    let mut name = file.as_os_str().to_os_string();
    name.push(format!(".palpate-hulls-{key}.json"));
    PathBuf::from(name)
}

/// The cache key of a file's hash with the options that shape its hulls.
fn cache_key(file_hash: &str, opts: &MeshObjectOptions) -> String {
    let mut h = blake3::Hasher::new();
    h.update(CACHE_VERSION.as_bytes());
    h.update(file_hash.as_bytes());
    h.update(&opts.scale.to_le_bytes());
    h.update(
        serde_json::to_string(&opts.limits)
            .unwrap_or_default()
            .as_bytes(),
    );
    h.update(
        serde_json::to_string(&opts.decomposition)
            .unwrap_or_default()
            .as_bytes(),
    );
    h.finalize().to_hex()[..16].to_string()
}

/// Loads the object of `opts` (its `file` at its `scale`): returns the options with the
/// object embedded. Options that already embed an object are returned as they are.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: hulls serialise"
)]
pub fn load_mesh_object(opts: &MeshObjectOptions) -> Result<LoadedMeshObject, ObjectFileError> {
    opts.validate().map_err(ObjectFileError::Invalid)?;
    if opts.embedded.is_some() {
        return Ok(LoadedMeshObject {
            options: opts.clone(),
            cache: CacheOutcome::Embedded,
            warnings: Vec::new(),
        });
    }
    if opts.file.is_empty() {
        return Err(ObjectFileError::Invalid(
            "object_mesh has no file (give --object-mesh FILE or object_mesh.file)".into(),
        ));
    }
    let path = Path::new(&opts.file);
    let file = read_mesh_object_file(path, opts.scale, &opts.limits)?;
    let mut warnings = file.warnings();
    let key = cache_key(&file.blake3, opts);
    let cpath = cache_path(path, &key);
    let cached = std::fs::read(&cpath)
        .ok()
        .and_then(|b| serde_json::from_slice::<CacheFile>(&b).ok())
        .filter(|c| c.key == key && !c.hulls.is_empty());
    let (hulls, report, cache) = match cached {
        Some(c) => (c.hulls, c.report, CacheOutcome::Hit(cpath)),
        None => {
            let dec = |source| ObjectFileError::Decomposition {
                path: path.to_path_buf(),
                source,
            };
            let hulls = decompose(&file.mesh, &opts.decomposition).map_err(dec)?;
            let report =
                decomposition_report(&file.mesh, &hulls, &opts.decomposition).map_err(dec)?;
            let c = CacheFile {
                key: key.clone(),
                hulls,
                report,
            };
            let text = serde_json::to_string(&c).expect("hulls serialise");
            let outcome = match std::fs::write(&cpath, text) {
                Ok(()) => CacheOutcome::Written(cpath),
                Err(e) => {
                    warnings.push(format!(
                        "cannot write the decomposition cache {}: {e}",
                        cpath.display()
                    ));
                    CacheOutcome::Unwritten(cpath, e.to_string())
                }
            };
            (c.hulls, c.report, outcome)
        }
    };
    let mut options = opts.clone();
    options.blake3 = file.blake3;
    options.embedded = Some(EmbeddedMesh {
        truth: file.mesh,
        hulls,
        report,
        repair: file.repair,
    });
    Ok(LoadedMeshObject {
        options,
        cache,
        warnings,
    })
}
