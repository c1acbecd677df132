//! `palpate object export`: a built-in object's ground-truth mesh as a file, in the
//! object's own frame (the frame of `palpate recon`'s clouds and meshes), or placed at the
//! object's pose in a given log (`--world LOG`).
use std::path::PathBuf;

use clap::Subcommand;
use nalgebra::Vector3;
use palpate::log::LogReader;
use palpate::model::builtin_object;
use palpate::recon::io::{write_mesh_file, MeshFormat};
use palpate::recon::log_cloud::pose_rotation;

use super::CliError;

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
}

/// Runs `palpate object ...`.
pub fn object(cmd: ObjectCommand) -> Result<(), CliError> {
    match cmd {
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
