//! The reconstruction as a Foxglove scene (`palpate recon --mcap-out`): an MCAP file with the
//! tactile cloud (`/recon/cloud`, `foxglove.PointCloud`), the mesh (`/recon/mesh`,
//! `foxglove.SceneUpdate` with one triangle list) and, for a cloud in the object's frame, the
//! transform from `world` to `object` at the log header's object pose (`/tf`), so the scene
//! lines up with the run's own log opened beside it.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;
use serde::Serialize;

use super::{CloudFrame, PointCloud, ReconError};
use crate::log::foxglove::{
    self, Color, Pose, SceneEntity, SceneUpdate, Time, TriangleListPrimitive,
};
use crate::log::BodyPose;
use crate::model::mesh::TriMesh;

/// Colour of the mesh in the scene (RGBA).
const MESH_COLOR: [f64; 4] = [0.35, 0.55, 0.85, 0.8];

fn io_err(path: &Path, e: impl std::fmt::Display) -> ReconError {
    ReconError::Io {
        path: Some(path.to_path_buf()),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Writes the scene MCAP at `path`: `cloud` and `mesh` in `frame` (`object` placed at
/// `object_pose` = (position, quaternion w, x, y, z) in `world`).
pub fn write_scene_mcap(
    path: &Path,
    cloud: &PointCloud,
    mesh: &TriMesh,
    frame: CloudFrame,
    object_pose: ([f64; 3], [f64; 4]),
) -> Result<(), ReconError> {
    let file = File::create(path).map_err(|source| ReconError::Io {
        path: Some(path.to_path_buf()),
        source,
    })?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .create(BufWriter::new(file))
        .map_err(|e| io_err(path, e))?;
    let mut channel = |topic: &str, schema_name: &str, schema: serde_json::Value| {
        let data = serde_json::to_vec(&schema).map_err(|e| io_err(path, e))?;
        let schema_id = w
            .add_schema(schema_name, "jsonschema", &data)
            .map_err(|e| io_err(path, e))?;
        w.add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(|e| io_err(path, e))
    };
    let tf = channel(
        "/tf",
        foxglove::FRAME_TRANSFORMS_SCHEMA,
        foxglove::frame_transforms_schema(),
    )?;
    let cl = channel(
        "/recon/cloud",
        foxglove::POINT_CLOUD_SCHEMA,
        foxglove::point_cloud_schema(),
    )?;
    let me = channel(
        "/recon/mesh",
        foxglove::SCENE_UPDATE_SCHEMA,
        foxglove::scene_update_schema(),
    )?;
    let frame_id = frame.name();
    let t = Time::from_nanos(0);
    let put = |w: &mut mcap::Writer<BufWriter<File>>, ch: u16, value: &dyn ErasedJson| {
        let data = value.json().map_err(|e| io_err(path, e))?;
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            &data,
        )
        .map_err(|e| io_err(path, e))
    };
    if frame == CloudFrame::Object {
        let poses = [BodyPose {
            name: "object".into(),
            pos: object_pose.0,
            quat: object_pose.1,
        }];
        put(&mut w, tf, &foxglove::frame_transforms(t, "world", &poses))?;
    }
    let points: Vec<[f32; 3]> = cloud
        .points
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let mut text = String::new();
    foxglove::encode_points(&points, &mut text);
    put(&mut w, cl, &foxglove::point_cloud(t, frame_id, &text))?;
    let mut entity = SceneEntity::new(t, frame_id, "recon-mesh", true);
    entity.triangles.push(TriangleListPrimitive {
        pose: Pose::new([0.0; 3], [1.0, 0.0, 0.0, 0.0]),
        points: mesh.vertices.iter().map(|&v| v.into()).collect(),
        color: Color::from(MESH_COLOR),
        colors: Vec::new(),
        indices: mesh.faces.iter().flatten().copied().collect(),
    });
    let update = SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    };
    put(&mut w, me, &update)?;
    w.finish().map_err(|e| io_err(path, e))?;
    Ok(())
}

/// JSON encoding behind a trait object (the messages have different types).
trait ErasedJson {
    fn json(&self) -> serde_json::Result<Vec<u8>>;
}

impl<T: Serialize> ErasedJson for T {
    fn json(&self) -> serde_json::Result<Vec<u8>> {
        serde_json::to_vec(self)
    }
}
