//! Mesh and point-cloud files: PLY ([`ply`]), OBJ ([`obj`]) and STL ([`stl`]) codecs on
//! byte buffers and writers, and file helpers choosing the format by extension.
//!
//! Readers take the whole file as bytes and never trust a count in it: sizes are checked
//! against the data before allocating, and truncated or corrupt input is an error.
pub mod obj;
pub mod ply;
pub mod stl;

use super::cloud::PointCloud;
use super::error::ReconError;
use crate::model::mesh::TriMesh;
use std::path::Path;

/// Mesh file formats, chosen from a path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// `.ply` (written binary little-endian).
    Ply,
    /// `.obj`.
    Obj,
    /// `.stl` (written binary).
    Stl,
}

impl MeshFormat {
    /// The format of `path` by its (case-insensitive) extension.
    pub fn from_path(path: &Path) -> Result<MeshFormat, ReconError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        match ext.as_str() {
            "ply" => Ok(MeshFormat::Ply),
            "obj" => Ok(MeshFormat::Obj),
            "stl" => Ok(MeshFormat::Stl),
            _ => Err(ReconError::UnsupportedFormat(format!(
                "{}: expected a .ply, .obj or .stl file",
                path.display()
            ))),
        }
    }
}

fn with_path(path: &Path) -> impl FnOnce(std::io::Error) -> ReconError + '_ {
    move |source| ReconError::Io {
        path: Some(path.to_path_buf()),
        source,
    }
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, ReconError> {
    std::fs::read(path).map_err(with_path(path))
}

/// Encodes `mesh` in `format`.
pub fn encode_mesh(mesh: &TriMesh, format: MeshFormat) -> Result<Vec<u8>, ReconError> {
    let mut buf = Vec::new();
    match format {
        MeshFormat::Ply => ply::write_mesh(&mut buf, mesh, ply::PlyFormat::BinaryLittleEndian)?,
        MeshFormat::Obj => obj::write_mesh(&mut buf, mesh)?,
        MeshFormat::Stl => stl::write_binary(&mut buf, mesh)?,
    }
    Ok(buf)
}

/// Decodes a mesh in `format`.
pub fn decode_mesh(bytes: &[u8], format: MeshFormat) -> Result<TriMesh, ReconError> {
    match format {
        MeshFormat::Ply => Ok(ply::read(bytes)?.into_mesh()),
        MeshFormat::Obj => obj::read_mesh(bytes),
        MeshFormat::Stl => stl::read(bytes),
    }
}

/// Writes `mesh` to `path` in the format of its extension.
pub fn write_mesh_file(path: &Path, mesh: &TriMesh) -> Result<(), ReconError> {
    let bytes = encode_mesh(mesh, MeshFormat::from_path(path)?)?;
    std::fs::write(path, bytes).map_err(with_path(path))
}

/// Reads a mesh from `path` in the format of its extension.
pub fn read_mesh_file(path: &Path) -> Result<TriMesh, ReconError> {
    let format = MeshFormat::from_path(path)?;
    decode_mesh(&read_bytes(path)?, format)
}

/// Writes `cloud` to a `.ply` file (binary, with normals and times when present).
pub fn write_cloud_file(path: &Path, cloud: &PointCloud) -> Result<(), ReconError> {
    if MeshFormat::from_path(path)? != MeshFormat::Ply {
        return Err(ReconError::UnsupportedFormat(format!(
            "{}: point clouds are written as .ply",
            path.display()
        )));
    }
    let mut buf = Vec::new();
    ply::write_cloud(&mut buf, cloud, ply::PlyFormat::BinaryLittleEndian)?;
    std::fs::write(path, buf).map_err(with_path(path))
}

/// Reads a point cloud from a `.ply` file (vertices, with normals and times if present).
pub fn read_cloud_file(path: &Path) -> Result<PointCloud, ReconError> {
    if MeshFormat::from_path(path)? != MeshFormat::Ply {
        return Err(ReconError::UnsupportedFormat(format!(
            "{}: point clouds are read from .ply",
            path.display()
        )));
    }
    Ok(ply::read(&read_bytes(path)?)?.into_cloud())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_round_trip_by_extension() {
        let dir = std::env::temp_dir().join(format!("recon_io_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let m = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        for ext in ["ply", "obj", "stl", "PLY"] {
            let p = dir.join(format!("m.{ext}"));
            write_mesh_file(&p, &m).unwrap_or_else(|e| panic!("{e}"));
            let r = read_mesh_file(&p).unwrap_or_default();
            // STL does not keep the vertex order: compare triangles.
            assert_eq!(
                stl::tests::triangles(&r),
                stl::tests::triangles(&m),
                "{ext}"
            );
            if ext != "stl" {
                assert_eq!(r, m, "{ext}");
            }
        }
        let c = PointCloud {
            points: m.vertices.clone(),
            normals: None,
            times: Some(vec![0.0, 1.0, 2.0, 3.0]),
        };
        let p = dir.join("c.ply");
        write_cloud_file(&p, &c).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(read_cloud_file(&p).unwrap_or_default(), c);
        assert!(write_mesh_file(&dir.join("m.xyz"), &m).is_err());
        let missing = read_mesh_file(&dir.join("missing.ply"));
        let msg = missing.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("missing.ply"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
