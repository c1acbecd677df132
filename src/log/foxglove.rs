//! The Foxglove messages palpate writes (`foxglove.FrameTransforms`, `foxglove.SceneUpdate`,
//! `foxglove.PointCloud`, `foxglove.Log`) built from palpate's records, as the official
//! Foxglove SDK's protobuf types ([`foxglove::messages`]), with the SDK's own schemas
//! (`FileDescriptorSet`s) stored in the log.
//!
//! Quaternions here are (x, y, z, w), as Foxglove has them; palpate's records store
//! (w, x, y, z).
use foxglove::messages::{
    log, packed_element_field::NumericType, ArrowPrimitive, Color, CubePrimitive,
    CylinderPrimitive, FrameTransform, FrameTransforms, PackedElementField, Point3, PointCloud,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive,
    Vector3,
};
use foxglove::Encode;

use super::frame::{BodyPose, ContactRecord, SceneBody, ScenePrimitive};

pub use foxglove::messages::Log;

/// Schema name of `foxglove.FrameTransforms`.
pub const FRAME_TRANSFORMS_SCHEMA: &str = "foxglove.FrameTransforms";
/// Schema name of `foxglove.SceneUpdate`.
pub const SCENE_UPDATE_SCHEMA: &str = "foxglove.SceneUpdate";
/// Schema name of `foxglove.PointCloud`.
pub const POINT_CLOUD_SCHEMA: &str = "foxglove.PointCloud";
/// Schema name of `foxglove.Log`.
pub const LOG_SCHEMA: &str = "foxglove.Log";

/// Severity of a [`Log`] message (`foxglove.Log.Level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// Debug.
    Debug = 1,
    /// Information (a phase change).
    Info = 2,
    /// Warning (a simulator warning, a guard intervention).
    Warning = 3,
    /// Error (the run stopped).
    Error = 4,
}

impl LogLevel {
    fn sdk(self) -> log::Level {
        match self {
            LogLevel::Debug => log::Level::Debug,
            LogLevel::Info => log::Level::Info,
            LogLevel::Warning => log::Level::Warning,
            LogLevel::Error => log::Level::Error,
        }
    }
}

/// The schema of an SDK message type: its name and its encoded `FileDescriptorSet`.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: the SDK's messages have schemas"
)]
pub fn schema_of<T: Encode>() -> (String, Vec<u8>) {
    let s = T::get_schema().expect("the SDK's messages have schemas");
    (s.name, s.data.into_owned())
}

/// Encodes an SDK message into `out` (cleared first).
pub fn encode<M: prost::Message>(msg: &M, out: &mut Vec<u8>) {
    out.clear();
    msg.encode_raw(out);
}

/// A timestamp from nanoseconds (simulation time).
pub fn stamp(ns: u64) -> Timestamp {
    Timestamp::new(
        (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
        (ns % 1_000_000_000) as u32,
    )
}

fn vector3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn point3(v: [f64; 3]) -> Point3 {
    Point3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

/// (x, y, z, w) from palpate's (w, x, y, z).
fn quaternion(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[1],
        y: q[2],
        z: q[3],
        w: q[0],
    }
}

/// A pose from a position and a quaternion (w, x, y, z).
pub fn pose(pos: [f64; 3], quat_wxyz: [f64; 4]) -> Pose {
    Pose {
        position: Some(vector3(pos)),
        orientation: Some(quaternion(quat_wxyz)),
    }
}

/// A colour from RGBA in 0..1.
pub fn color(rgba: [f64; 4]) -> Color {
    Color {
        r: rgba[0],
        g: rgba[1],
        b: rgba[2],
        a: rgba[3],
    }
}

/// An empty entity: `id` in `frame_id`, at `timestamp`, without lifetime.
pub fn entity(timestamp: Timestamp, frame_id: &str, id: &str, frame_locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp),
        frame_id: frame_id.to_string(),
        id: id.to_string(),
        frame_locked,
        ..Default::default()
    }
}

/// A triangle list (every three points one triangle, or `indices` into them).
pub fn triangles(
    points: impl IntoIterator<Item = [f64; 3]>,
    indices: Vec<u32>,
    rgba: [f64; 4],
) -> TriangleListPrimitive {
    TriangleListPrimitive {
        pose: Some(pose([0.0; 3], [1.0, 0.0, 0.0, 0.0])),
        points: points.into_iter().map(point3).collect(),
        color: Some(color(rgba)),
        colors: Vec::new(),
        indices,
    }
}

/// A point cloud of `f32` x, y, z points, packed little-endian (`point_stride` 12).
pub fn point_cloud(t: Timestamp, frame_id: &str, points: &[[f32; 3]]) -> PointCloud {
    let field = |name: &str, offset: u32| PackedElementField {
        name: name.to_string(),
        offset,
        r#type: NumericType::Float32 as i32,
    };
    let data: Vec<u8> = points
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
        .collect();
    PointCloud {
        timestamp: Some(t),
        frame_id: frame_id.to_string(),
        pose: Some(pose([0.0; 3], [1.0, 0.0, 0.0, 0.0])),
        point_stride: 12,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        data: data.into(),
    }
}

/// One line of a run's own log.
pub fn log_message(t: Timestamp, level: LogLevel, name: &str, message: String) -> Log {
    Log {
        timestamp: Some(t),
        level: level.sdk() as i32,
        message,
        name: name.to_string(),
        file: String::new(),
        line: 0,
    }
}

/// `/tf`: one transform from `parent` to each body.
pub fn frame_transforms(t: Timestamp, parent: &str, poses: &[BodyPose]) -> FrameTransforms {
    FrameTransforms {
        transforms: poses
            .iter()
            .map(|p| FrameTransform {
                timestamp: Some(t),
                parent_frame_id: parent.to_string(),
                child_frame_id: p.name.clone(),
                translation: Some(vector3(p.pos)),
                rotation: Some(quaternion(p.quat)),
            })
            .collect(),
    }
}

/// Rotates `v` by the unit quaternion `q` (w, x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // t = 2 (q_vec × v); v' = v + w t + q_vec × t
    let t = [
        2.0 * (y * v[2] - z * v[1]),
        2.0 * (z * v[0] - x * v[2]),
        2.0 * (x * v[1] - y * v[0]),
    ];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

/// Adds one primitive to `entity`. Capsules become a cylinder between the cap centres and a
/// sphere at each end; unknown kinds are skipped and reported by returning `false`.
fn add_primitive(entity: &mut SceneEntity, p: &ScenePrimitive) -> bool {
    let (pose, color) = (Some(pose(p.pos, p.quat)), Some(color(p.rgba)));
    match p.kind.as_str() {
        "box" => entity.cubes.push(CubePrimitive {
            pose,
            size: Some(vector3(p.size)),
            color,
        }),
        "sphere" => entity.spheres.push(SpherePrimitive {
            pose,
            size: Some(vector3(p.size)),
            color,
        }),
        "cylinder" => entity.cylinders.push(CylinderPrimitive {
            pose,
            size: Some(vector3(p.size)),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }),
        "capsule" => {
            let [d0, d1, length] = p.size;
            entity.cylinders.push(CylinderPrimitive {
                pose,
                size: Some(vector3([d0, d1, length])),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
            for sign in [-1.0, 1.0] {
                let off = rotate(p.quat, [0.0, 0.0, sign * 0.5 * length]);
                let centre = [p.pos[0] + off[0], p.pos[1] + off[1], p.pos[2] + off[2]];
                entity.spheres.push(SpherePrimitive {
                    pose: Some(super::foxglove::pose(centre, p.quat)),
                    size: Some(vector3([d0, d1, d0.max(d1)])),
                    color,
                });
            }
        }
        "mesh" => entity.triangles.push(TriangleListPrimitive {
            pose,
            points: p.triangles.iter().map(|&v| point3(v)).collect(),
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }),
        _ => return false,
    }
    true
}

/// `/scene`: one frame-locked entity per body, in the body's frame, with its shapes. Returns
/// the update and the number of primitives skipped for an unknown kind.
pub fn scene_update(t: Timestamp, bodies: &[SceneBody]) -> (SceneUpdate, usize) {
    let mut skipped = 0;
    let entities = bodies
        .iter()
        .map(|body| {
            let mut entity = entity(t, &body.name, &body.name, true);
            for p in &body.primitives {
                if !add_primitive(&mut entity, p) {
                    skipped += 1;
                }
            }
            entity
        })
        .collect();
    (
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        },
        skipped,
    )
}

/// Orientation (w, x, y, z) turning +x onto the unit vector `n`.
fn x_to(n: [f64; 3]) -> [f64; 4] {
    let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if norm.is_nan() || norm <= 1e-12 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let n = [n[0] / norm, n[1] / norm, n[2] / norm];
    // q = (1 + x·n, x × n), normalised; x × n = (0, -n_z, n_y).
    let w = 1.0 + n[0];
    if w < 1e-9 {
        return [0.0, 0.0, 0.0, 1.0]; // half turn about z
    }
    let (y, z) = (-n[2], n[1]);
    let s = (w * w + y * y + z * z).sqrt();
    [w / s, 0.0, y / s, z / s]
}

/// Looks of the contact arrows on `/tactile/contacts`.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrowStyle {
    /// Total arrow length (m).
    pub length: f64,
    /// Shaft diameter (m); the head is twice as wide.
    pub diameter: f64,
    /// Colour of contacts on desired links (RGBA).
    pub desired_rgba: [f64; 4],
    /// Colour of undesired contacts (RGBA).
    pub undesired_rgba: [f64; 4],
}

impl Default for ArrowStyle {
    fn default() -> Self {
        ArrowStyle {
            length: 0.03,
            diameter: 0.002,
            desired_rgba: [0.1, 0.8, 0.2, 1.0],
            undesired_rgba: [0.9, 0.2, 0.1, 1.0],
        }
    }
}

/// Id of the single entity on `/tactile/contacts`; each message replaces the previous one.
pub const CONTACTS_ENTITY: &str = "contacts";

/// `/tactile/contacts`: one arrow per contact, from its position along its normal.
pub fn contact_arrows(
    t: Timestamp,
    frame_id: &str,
    contacts: &[ContactRecord],
    style: &ArrowStyle,
) -> SceneUpdate {
    let mut entity = entity(t, frame_id, CONTACTS_ENTITY, false);
    entity.arrows = contacts
        .iter()
        .map(|c| ArrowPrimitive {
            pose: Some(pose(c.pos, x_to(c.normal))),
            shaft_length: 0.7 * style.length,
            shaft_diameter: style.diameter,
            head_length: 0.3 * style.length,
            head_diameter: 2.0 * style.diameter,
            color: Some(color(if c.desired {
                style.desired_rgba
            } else {
                style.undesired_rgba
            })),
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_packed_little_endian_f32() {
        let cloud = point_cloud(stamp(0), "world", &[[1.0, 2.0, -0.5]]);
        // 1.0 = 00 00 80 3f, 2.0 = 00 00 00 40, -0.5 = 00 00 00 bf
        assert_eq!(
            &cloud.data[..],
            &[0, 0, 0x80, 0x3f, 0, 0, 0, 0x40, 0, 0, 0, 0xbf]
        );
        assert_eq!(cloud.point_stride, 12);
        assert_eq!(cloud.fields[2].offset, 8);
    }

    #[test]
    fn arrow_orientation_turns_x_onto_the_normal() {
        for n in [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.3, -0.4, 0.5],
        ] {
            let q = x_to(n);
            let v = rotate(q, [1.0, 0.0, 0.0]);
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            for i in 0..3 {
                assert!((v[i] - n[i] / norm).abs() < 1e-12, "{n:?} -> {v:?}");
            }
        }
    }

    #[test]
    fn capsule_caps_sit_at_the_ends_of_its_axis() {
        let body = SceneBody {
            name: "link".into(),
            primitives: vec![ScenePrimitive {
                kind: "capsule".into(),
                pos: [1.0, 0.0, 0.0],
                // 90 degrees about x: local z -> world -y
                quat: [0.5f64.sqrt(), 0.5f64.sqrt(), 0.0, 0.0],
                size: [0.02, 0.02, 0.1],
                rgba: [1.0; 4],
                triangles: vec![],
            }],
        };
        let (update, skipped) = scene_update(stamp(0), &[body]);
        assert_eq!(skipped, 0);
        let e = &update.entities[0];
        assert_eq!(e.cylinders.len(), 1);
        assert_eq!(e.spheres.len(), 2);
        let p0 = e.spheres[0].pose.unwrap().position.unwrap();
        let p1 = e.spheres[1].pose.unwrap().position.unwrap();
        assert!((p0.x - 1.0).abs() < 1e-12 && (p0.y - 0.05).abs() < 1e-12 && p0.z.abs() < 1e-12);
        assert!((p1.x - 1.0).abs() < 1e-12 && (p1.y + 0.05).abs() < 1e-12 && p1.z.abs() < 1e-12);
    }
}
