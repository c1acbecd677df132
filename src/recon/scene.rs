//! The reconstruction as a Foxglove scene (`palpate recon --mcap-out`): an MCAP file with the
//! tactile cloud (`/recon/cloud`, `foxglove.PointCloud`), the mesh (`/recon/mesh`,
//! `foxglove.SceneUpdate` with one triangle list) and, for a cloud in the object's frame, the
//! transform from `world` to `object` at the log header's object pose (`/tf`), so the scene
//! lines up with the run's own log opened beside it.
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use ::foxglove::messages::{FrameTransforms, PointCloud as FoxgloveCloud, SceneUpdate};
use mcap::records::MessageHeader;

use super::{CloudFrame, PointCloud, ReconError};
use crate::log::foxglove;
use crate::log::{topic, BodyPose};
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
    let mut channel = |topic: &str, (schema_name, data): (String, Vec<u8>)| {
        let schema_id = w
            .add_schema(&schema_name, topic::PROTOBUF, &data)
            .map_err(|e| io_err(path, e))?;
        w.add_channel(schema_id, topic, topic::PROTOBUF, &BTreeMap::new())
            .map_err(|e| io_err(path, e))
    };
    let tf = channel("/tf", foxglove::schema_of::<FrameTransforms>())?;
    let cl = channel("/recon/cloud", foxglove::schema_of::<FoxgloveCloud>())?;
    let me = channel("/recon/mesh", foxglove::schema_of::<SceneUpdate>())?;
    let frame_id = frame.name();
    let t = foxglove::stamp(0);
    let mut data = Vec::new();
    let mut put = |w: &mut mcap::Writer<BufWriter<File>>, ch: u16, msg: &dyn ErasedMessage| {
        data.clear();
        msg.encode_into(&mut data);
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
    put(&mut w, cl, &foxglove::point_cloud(t, frame_id, &points))?;
    let mut entity = foxglove::entity(t, frame_id, "recon-mesh", true);
    entity.triangles.push(foxglove::triangles(
        mesh.vertices.iter().copied(),
        mesh.faces.iter().flatten().copied().collect(),
        MESH_COLOR,
    ));
    let update = SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    };
    put(&mut w, me, &update)?;
    w.finish().map_err(|e| io_err(path, e))?;
    Ok(())
}

/// Protobuf encoding behind a trait object (the messages have different types).
trait ErasedMessage {
    fn encode_into(&self, out: &mut Vec<u8>);
}

impl<T: prost::Message> ErasedMessage for T {
    fn encode_into(&self, out: &mut Vec<u8>) {
        foxglove::encode(self, out)
    }
}
