//! `palpate object export`: a built-in object's ground-truth mesh as a file, in the
//! object's own frame (the frame of `palpate recon`'s clouds and meshes), or placed at the
//! object's pose in a given log (`--world LOG`). `palpate object generate torus|mug`: a
//! mesh no built-in object resembles, to try `--object-mesh` with.
//!
//! Also the `--object-mesh FILE [--object-scale S] [--object-pose ...]` flags of `run`,
//! `experiment` and `recon` ([`ObjectMeshArgs`]) and their loading into the run
//! configuration ([`resolve_object_mesh`]).
use std::path::PathBuf;

use clap::{Args, Subcommand};
use nalgebra::Vector3;
use palpate::log::LogReader;
use palpate::model::builtin_object;
use palpate::model::test_meshes::{mug_mesh, torus_mesh};
use palpate::object_file::{load_mesh_object, CacheOutcome};
use palpate::recon::io::{write_mesh_file, MeshFormat};
use palpate::recon::log_cloud::pose_rotation;
use palpate::scenario::{RunConfig, Scenario};

use super::CliError;

/// A user mesh as the object (`run`, `experiment`, `recon`).
#[derive(Debug, Clone, Default, Args)]
pub struct ObjectMeshArgs {
    /// A mesh file (.stl, .obj, .ply) as the object instead of the scenario's built-in one
    /// (exp1, exp3); for recon, the ground truth (the mesh embedded in a mesh-object log is
    /// used without it).
    #[arg(long, value_name = "FILE")]
    pub object_mesh: Option<PathBuf>,
    /// Scale from the mesh file's units to metres (default 1; 0.001 for millimetres).
    #[arg(long, value_name = "S", requires = "object_mesh")]
    pub object_scale: Option<f64>,
    /// World pose of the mesh's frame, x,y,z,qw,qx,qy,qz (default: unrotated, its
    /// bounding-box centre where the scenario puts its object).
    #[arg(long, value_name = "x,y,z,qw,qx,qy,qz", requires = "object_mesh")]
    pub object_pose: Option<String>,
}

impl ObjectMeshArgs {
    /// The pose of `--object-pose`, if given.
    pub fn pose(&self) -> Result<Option<[f64; 7]>, CliError> {
        let Some(text) = &self.object_pose else {
            return Ok(None);
        };
        let bad = || {
            CliError(format!(
                "--object-pose expects 7 numbers x,y,z,qw,qx,qy,qz, got '{text}'"
            ))
        };
        let v: Vec<f64> = text
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        let p: [f64; 7] = v.try_into().map_err(|_| bad())?;
        Ok(Some(p))
    }
}

/// Sets `config.object_mesh` from the flags (over a `[object_mesh]` table of `--config`),
/// then loads its file when it is not embedded yet: warnings (repairs, cache) and the
/// decomposition's error go to standard error.
pub fn resolve_object_mesh(
    scenario: Scenario,
    config: &mut RunConfig,
    args: &ObjectMeshArgs,
) -> Result<(), CliError> {
    if let Some(file) = &args.object_mesh {
        let mut m = config.object_mesh.take().unwrap_or_default();
        m.file = file.display().to_string();
        if let Some(s) = args.object_scale {
            m.scale = s;
        }
        if let Some(p) = args.pose()? {
            m.pose = Some(p);
        }
        m.blake3.clear();
        m.embedded = None;
        config.object_mesh = Some(m);
    }
    let Some(m) = &config.object_mesh else {
        return Ok(());
    };
    if !scenario.takes_mesh_object() {
        return Err(CliError(format!(
            "a mesh object (--object-mesh, object_mesh) is explored by exp1 and exp3, not {}",
            scenario.name()
        )));
    }
    let loaded = load_mesh_object(m).map_err(|e| CliError::from_err(&e))?;
    for w in &loaded.warnings {
        eprintln!("warning: {}: {w}", m.file);
    }
    let cache = match &loaded.cache {
        CacheOutcome::Embedded => None,
        CacheOutcome::Hit(p) => Some(format!("hulls from the cache {}", p.display())),
        CacheOutcome::Written(p) => Some(format!("hulls cached in {}", p.display())),
        CacheOutcome::Unwritten(..) => Some("hulls not cached".to_string()),
    };
    if let Some(cache) = cache {
        eprintln!("{}: {} ({cache})", m.file, loaded.report().to_line());
    }
    config.object_mesh = Some(loaded.options);
    Ok(())
}

/// The generated test meshes.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum GeneratedMesh {
    /// A torus about z: major radius 6 cm, tube radius 2.5 cm.
    Torus,
    /// A mug: outer radius 4 cm, 10 cm high, 5 mm wall and base, a handle on +x.
    Mug,
}

/// `palpate object ...`
#[derive(Debug, Subcommand)]
pub enum ObjectCommand {
    /// Write a built-in object's ground-truth mesh (object frame unless --world).
    Export {
        /// The object: spheres, sphere, cup1..cup4, create, mailbox.
        name: String,
        /// Output mesh: .stl, .obj or .ply.
        #[arg(long)]
        out: PathBuf,
        /// Place the mesh in the world frame at the object's pose in this log's header.
        #[arg(long, value_name = "LOG.mcap")]
        world: Option<PathBuf>,
    },
    /// Write a generated mesh (metres, closed): torus or mug, for --object-mesh.
    Generate {
        /// torus or mug.
        #[arg(value_enum)]
        shape: GeneratedMesh,
        /// Output mesh: .stl, .obj or .ply.
        #[arg(long)]
        out: PathBuf,
        /// Segments around the axis.
        #[arg(long, default_value_t = 48)]
        segments: usize,
    },
}

/// Runs `palpate object ...`.
pub fn object(cmd: ObjectCommand) -> Result<(), CliError> {
    match cmd {
        ObjectCommand::Generate {
            shape,
            out,
            segments,
        } => {
            MeshFormat::from_path(&out).map_err(|e| CliError::from_err(&e))?;
            let mesh = match shape {
                GeneratedMesh::Torus => torus_mesh(0.06, 0.025, segments),
                GeneratedMesh::Mug => mug_mesh(0.04, 0.10, 0.005, segments),
            };
            write_mesh_file(&out, &mesh).map_err(|e| CliError::from_err(&e))?;
            super::print_line(&format!(
                "{shape:?}: {} vertices, {} faces written to {}",
                mesh.vertices.len(),
                mesh.faces.len(),
                out.display()
            ))
        }
        ObjectCommand::Export { name, out, world } => {
            MeshFormat::from_path(&out).map_err(|e| CliError::from_err(&e))?;
            let spec = builtin_object(&name).map_err(|e| CliError::from_err(&e))?;
            let mut mesh = spec.truth_mesh();
            let mut frame = "object".to_string();
            if let Some(log) = world {
                let reader = LogReader::open(&log).map_err(|e| CliError::from_err(&e))?;
                let h = reader.header();
                let rot = pose_rotation(h.object_quat).ok_or_else(|| {
                    CliError(format!(
                        "{} has no object pose in its header (quaternion {:?})",
                        log.display(),
                        h.object_quat
                    ))
                })?;
                let p = h.object_pos;
                mesh.transform(&rot, Vector3::new(p[0], p[1], p[2]));
                frame = format!("world frame of {}", log.display());
            }
            write_mesh_file(&out, &mesh).map_err(|e| CliError::from_err(&e))?;
            super::print_line(&format!(
                "{name}: {} vertices, {} faces ({} frame) written to {}",
                mesh.vertices.len(),
                mesh.faces.len(),
                frame,
                out.display()
            ))
        }
    }
}
