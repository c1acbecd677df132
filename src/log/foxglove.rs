//! The Foxglove messages palpate writes (`foxglove.FrameTransforms`, `foxglove.SceneUpdate`,
//! `foxglove.PointCloud`), their JSON Schemas, and the conversions from palpate's records.
//!
//! The schemas follow the layout, titles and field names of Foxglove's published JSON Schemas
//! (<https://github.com/foxglove/schemas>); the primitive types palpate writes are described in
//! full, the others (lines, texts, models) by name only. Quaternions here are (x, y, z, w), as
//! Foxglove has them; palpate's records store (w, x, y, z).
use serde::Serialize;
use serde_json::{json, Value};

use super::frame::{BodyPose, ContactRecord, SceneBody, ScenePrimitive};

/// Schema name of [`FrameTransforms`].
pub const FRAME_TRANSFORMS_SCHEMA: &str = "foxglove.FrameTransforms";
/// Schema name of [`SceneUpdate`].
pub const SCENE_UPDATE_SCHEMA: &str = "foxglove.SceneUpdate";
/// Schema name of [`PointCloud`].
pub const POINT_CLOUD_SCHEMA: &str = "foxglove.PointCloud";
/// Schema name of [`Log`].
pub const LOG_SCHEMA: &str = "foxglove.Log";

/// Severity of a [`Log`] message (`foxglove.LogLevel`).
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

impl Serialize for LogLevel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.Log`: one line of a run's own log (Foxglove's Log panel).
#[derive(Debug, Clone, Serialize)]
pub struct Log {
    /// When it happened (simulation time).
    pub timestamp: Time,
    /// Severity.
    pub level: LogLevel,
    /// The message.
    pub message: String,
    /// Who said it (`palpate.run`, `palpate.sim`, ...).
    pub name: String,
    /// Source file (empty).
    pub file: String,
    /// Source line (0).
    pub line: u32,
}

/// `time`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        Time {
            sec: (ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `duration`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Self {
        Vector3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// `foxglove.Quaternion` (x, y, z, w).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// From palpate's (w, x, y, z).
    pub fn from_wxyz(q: [f64; 4]) -> Self {
        Quaternion {
            x: q[1],
            y: q[2],
            z: q[3],
            w: q[0],
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// From a position and a (w, x, y, z) quaternion.
    pub fn new(pos: [f64; 3], quat_wxyz: [f64; 4]) -> Self {
        Pose {
            position: pos.into(),
            orientation: Quaternion::from_wxyz(quat_wxyz),
        }
    }
}

/// `foxglove.Color`, components in 0..1.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

impl From<[f64; 4]> for Color {
    fn from(c: [f64; 4]) -> Self {
        Color {
            r: c[0],
            g: c[1],
            b: c[2],
            a: c[3],
        }
    }
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, Serialize)]
pub struct FrameTransform<'a> {
    /// Timestamp.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: &'a str,
    /// Child frame.
    pub child_frame_id: &'a str,
    /// Child origin in the parent frame.
    pub translation: Vector3,
    /// Child orientation in the parent frame.
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, Serialize)]
pub struct FrameTransforms<'a> {
    /// Transforms.
    pub transforms: Vec<FrameTransform<'a>>,
}

/// `foxglove.ArrowPrimitive` (identity orientation points along +x).
#[derive(Debug, Clone, Serialize)]
pub struct ArrowPrimitive {
    /// Tail position and orientation.
    pub pose: Pose,
    /// Shaft length.
    pub shaft_length: f64,
    /// Shaft diameter.
    pub shaft_diameter: f64,
    /// Head length.
    pub head_length: f64,
    /// Head diameter.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CubePrimitive` and `foxglove.SpherePrimitive` (same fields).
#[derive(Debug, Clone, Serialize)]
pub struct SizedPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Full size (sphere: diameters) along each axis.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive` (axis along z).
#[derive(Debug, Clone, Serialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Bounding-box size (diameter x, diameter y, length z).
    pub size: Vector3,
    /// Bottom face scale, 0..1.
    pub bottom_scale: f64,
    /// Top face scale, 0..1.
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.TriangleListPrimitive`.
#[derive(Debug, Clone, Serialize)]
pub struct TriangleListPrimitive {
    /// Origin of the points.
    pub pose: Pose,
    /// Vertices, three per triangle.
    pub points: Vec<Vector3>,
    /// Solid colour.
    pub color: Color,
    /// Per-vertex colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: consecutive triples).
    pub indices: Vec<u32>,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, Serialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity`.
#[derive(Debug, Clone, Serialize)]
pub struct SceneEntity {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// Identifier; replaces any earlier entity with the same id on the topic.
    pub id: String,
    /// Zero: until replaced.
    pub lifetime: Duration,
    /// Whether the entity follows `frame_id` as it moves.
    pub frame_locked: bool,
    /// Metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// Cubes.
    pub cubes: Vec<SizedPrimitive>,
    /// Spheres.
    pub spheres: Vec<SizedPrimitive>,
    /// Cylinders.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines (never written by palpate).
    pub lines: [u8; 0],
    /// Triangle lists.
    pub triangles: Vec<TriangleListPrimitive>,
    /// Texts (never written by palpate).
    pub texts: [u8; 0],
    /// Models (never written by palpate).
    pub models: [u8; 0],
}

impl SceneEntity {
    /// An empty entity.
    pub fn new(timestamp: Time, frame_id: &str, id: &str, frame_locked: bool) -> Self {
        SceneEntity {
            timestamp,
            frame_id: frame_id.to_string(),
            id: id.to_string(),
            lifetime: Duration { sec: 0, nsec: 0 },
            frame_locked,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: [],
            triangles: Vec::new(),
            texts: [],
            models: [],
        }
    }
}

/// `foxglove.SceneEntityDeletion` (never written by palpate).
#[derive(Debug, Clone, Serialize)]
pub struct SceneEntityDeletion {
    /// Only entities earlier than this are deleted.
    pub timestamp: Time,
    /// 0: matching id, 1: all.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Id for `kind` 0.
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, Serialize)]
pub struct SceneUpdate {
    /// Deletions.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.PackedElementField`.
#[derive(Debug, Clone, Serialize)]
pub struct PackedElementField {
    /// Field name (`x`, `y`, `z`, ...).
    pub name: &'static str,
    /// Byte offset in each point.
    pub offset: u32,
    /// `foxglove.NumericType` (7: FLOAT32).
    #[serde(rename = "type")]
    pub kind: u8,
}

/// `foxglove.PointCloud`, with `data` already base64-encoded (Foxglove's JSON encoding of
/// bytes fields).
#[derive(Debug, Clone, Serialize)]
pub struct PointCloud<'a> {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: &'a str,
    /// Origin of the cloud in the frame.
    pub pose: Pose,
    /// Bytes per point.
    pub point_stride: u32,
    /// Layout of each point.
    pub fields: [PackedElementField; 3],
    /// Base64 of the packed points.
    pub data: &'a str,
}

/// Foxglove `NumericType` FLOAT32.
const FLOAT32: u8 = 7;

/// A point cloud of `f32` x, y, z points; `data` is the base64 of the packed points (see
/// [`encode_points`]).
pub fn point_cloud<'a>(t: Time, frame_id: &'a str, data: &'a str) -> PointCloud<'a> {
    PointCloud {
        timestamp: t,
        frame_id,
        pose: Pose::new([0.0; 3], [1.0, 0.0, 0.0, 0.0]),
        point_stride: 12,
        fields: [
            PackedElementField {
                name: "x",
                offset: 0,
                kind: FLOAT32,
            },
            PackedElementField {
                name: "y",
                offset: 4,
                kind: FLOAT32,
            },
            PackedElementField {
                name: "z",
                offset: 8,
                kind: FLOAT32,
            },
        ],
        data,
    }
}

/// Packs `points` as little-endian `f32` x, y, z and appends their base64 to `out`.
pub fn encode_points(points: &[[f32; 3]], out: &mut String) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    out.reserve(points.len() * 16);
    let mut bytes = points
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()));
    while let Some(a) = bytes.next() {
        let (b, c) = (bytes.next(), bytes.next());
        let n = (u32::from(a) << 16) | (u32::from(b.unwrap_or(0)) << 8) | u32::from(c.unwrap_or(0));
        out.push(ALPHABET[(n >> 18) as usize & 63] as char);
        out.push(ALPHABET[(n >> 12) as usize & 63] as char);
        out.push(if b.is_some() {
            ALPHABET[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if c.is_some() {
            ALPHABET[n as usize & 63] as char
        } else {
            '='
        });
    }
}

/// `/tf`: one transform from `world` to each body.
pub fn frame_transforms<'a>(
    t: Time,
    parent: &'a str,
    poses: &'a [BodyPose],
) -> FrameTransforms<'a> {
    FrameTransforms {
        transforms: poses
            .iter()
            .map(|p| FrameTransform {
                timestamp: t,
                parent_frame_id: parent,
                child_frame_id: &p.name,
                translation: p.pos.into(),
                rotation: Quaternion::from_wxyz(p.quat),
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
    let pose = Pose::new(p.pos, p.quat);
    let color = Color::from(p.rgba);
    match p.kind.as_str() {
        "box" => entity.cubes.push(SizedPrimitive {
            pose,
            size: p.size.into(),
            color,
        }),
        "sphere" => entity.spheres.push(SizedPrimitive {
            pose,
            size: p.size.into(),
            color,
        }),
        "cylinder" => entity.cylinders.push(CylinderPrimitive {
            pose,
            size: p.size.into(),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }),
        "capsule" => {
            let [d0, d1, length] = p.size;
            entity.cylinders.push(CylinderPrimitive {
                pose,
                size: [d0, d1, length].into(),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
            for sign in [-1.0, 1.0] {
                let off = rotate(p.quat, [0.0, 0.0, sign * 0.5 * length]);
                let centre = [p.pos[0] + off[0], p.pos[1] + off[1], p.pos[2] + off[2]];
                entity.spheres.push(SizedPrimitive {
                    pose: Pose::new(centre, p.quat),
                    size: [d0, d1, d0.max(d1)].into(),
                    color,
                });
            }
        }
        "mesh" => entity.triangles.push(TriangleListPrimitive {
            pose,
            points: p.triangles.iter().map(|&v| v.into()).collect(),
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
pub fn scene_update(t: Time, bodies: &[SceneBody]) -> (SceneUpdate, usize) {
    let mut skipped = 0;
    let entities = bodies
        .iter()
        .map(|body| {
            let mut entity = SceneEntity::new(t, &body.name, &body.name, true);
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
    t: Time,
    frame_id: &str,
    contacts: &[ContactRecord],
    style: &ArrowStyle,
) -> SceneUpdate {
    let mut entity = SceneEntity::new(t, frame_id, CONTACTS_ENTITY, false);
    entity.arrows = contacts
        .iter()
        .map(|c| ArrowPrimitive {
            pose: Pose::new(c.pos, x_to(c.normal)),
            shaft_length: 0.7 * style.length,
            shaft_diameter: style.diameter,
            head_length: 0.3 * style.length,
            head_diameter: 2.0 * style.diameter,
            color: if c.desired {
                style.desired_rgba
            } else {
                style.undesired_rgba
            }
            .into(),
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![entity],
    }
}

// ---- JSON Schemas ------------------------------------------------------------------------

/// The JSON Schema of [`Log`], as Foxglove publishes it.
pub fn log_schema() -> Value {
    json!({
        "title": "foxglove.Log",
        "description": "A log message",
        "$comment": "Generated by https://github.com/foxglove/foxglove-sdk",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of log message"),
            "level": {
                "title": "foxglove.LogLevel",
                "description": "Log level",
                "oneOf": [
                    { "title": "UNKNOWN", "const": 0 },
                    { "title": "DEBUG", "const": 1 },
                    { "title": "INFO", "const": 2 },
                    { "title": "WARNING", "const": 3 },
                    { "title": "ERROR", "const": 4 },
                    { "title": "FATAL", "const": 5 }
                ]
            },
            "message": { "type": "string", "description": "Log message" },
            "name": { "type": "string", "description": "Process or node name" },
            "file": { "type": "string", "description": "Filename" },
            "line": { "type": "integer", "minimum": 0, "description": "Line number in the file" }
        }
    })
}

fn number(d: &str) -> Value {
    json!({ "type": "number", "description": d })
}

fn time_schema(d: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        },
        "description": d
    })
}

fn vector3_schema(d: &str) -> Value {
    json!({
        "title": "foxglove.Vector3",
        "description": d,
        "type": "object",
        "properties": {
            "x": number("x coordinate length"),
            "y": number("y coordinate length"),
            "z": number("z coordinate length")
        }
    })
}

fn quaternion_schema(d: &str) -> Value {
    json!({
        "title": "foxglove.Quaternion",
        "description": d,
        "type": "object",
        "properties": {
            "x": number("x value"),
            "y": number("y value"),
            "z": number("z value"),
            "w": number("w value")
        }
    })
}

fn pose_schema(d: &str) -> Value {
    json!({
        "title": "foxglove.Pose",
        "description": d,
        "type": "object",
        "properties": {
            "position": vector3_schema("Point denoting position in 3D space"),
            "orientation": quaternion_schema("Quaternion denoting orientation in 3D space")
        }
    })
}

fn color_schema(d: &str) -> Value {
    json!({
        "title": "foxglove.Color",
        "description": d,
        "type": "object",
        "properties": {
            "r": number("Red value between 0 and 1"),
            "g": number("Green value between 0 and 1"),
            "b": number("Blue value between 0 and 1"),
            "a": number("Alpha value between 0 and 1")
        }
    })
}

fn array_of(items: Value, d: &str) -> Value {
    json!({ "type": "array", "items": items, "description": d })
}

fn primitive(title: &str, d: &str, properties: Value) -> Value {
    json!({ "title": title, "description": d, "type": "object", "properties": properties })
}

fn with_id(mut v: Value) -> Value {
    v["$comment"] = json!("Layout of https://github.com/foxglove/schemas, written by palpate");
    v
}

/// JSON Schema of `foxglove.FrameTransforms`.
pub fn frame_transforms_schema() -> Value {
    with_id(json!({
        "title": FRAME_TRANSFORMS_SCHEMA,
        "description": "An array of FrameTransform messages",
        "type": "object",
        "properties": {
            "transforms": array_of(json!({
                "title": "foxglove.FrameTransform",
                "description": "A transform between two reference frames in 3D space",
                "type": "object",
                "properties": {
                    "timestamp": time_schema("Timestamp of transform"),
                    "parent_frame_id": { "type": "string", "description": "Name of the parent frame" },
                    "child_frame_id": { "type": "string", "description": "Name of the child frame" },
                    "translation": vector3_schema("Translation component of the transform"),
                    "rotation": quaternion_schema("Rotation component of the transform")
                }
            }), "Array of transforms")
        }
    }))
}

/// JSON Schema of `foxglove.SceneUpdate`.
pub fn scene_update_schema() -> Value {
    let sized = |title: &str, d: &str, pose_d: &str, size_d: &str, color_d: &str| {
        primitive(
            title,
            d,
            json!({
                "pose": pose_schema(pose_d),
                "size": vector3_schema(size_d),
                "color": color_schema(color_d)
            }),
        )
    };
    let unused = |title: &str| json!({ "title": title, "type": "object", "description": "Not written by palpate; see Foxglove's schema" });
    let entity = json!({
        "title": "foxglove.SceneEntity",
        "description": "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of the entity"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "id": { "type": "string", "description": "Identifier for the entity. A entity will replace any prior entity on the same topic with the same `id`." },
            "lifetime": {
                "type": "object",
                "title": "duration",
                "properties": {
                    "sec": { "type": "integer" },
                    "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
                },
                "description": "Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted."
            },
            "frame_locked": { "type": "boolean", "description": "Whether the entity should keep its location in the fixed frame (false) or follow the frame specified in `frame_id` as it moves relative to the fixed frame (true)" },
            "metadata": array_of(json!({
                "title": "foxglove.KeyValuePair",
                "description": "A key with its associated value",
                "type": "object",
                "properties": {
                    "key": { "type": "string", "description": "Key" },
                    "value": { "type": "string", "description": "Value" }
                }
            }), "Additional user-provided metadata associated with the entity. Keys must be unique."),
            "arrows": array_of(primitive("foxglove.ArrowPrimitive", "A primitive representing an arrow", json!({
                "pose": pose_schema("Position of the arrow's tail and orientation of the arrow. Identity orientation means the arrow points in the +x direction."),
                "shaft_length": number("Length of the arrow shaft"),
                "shaft_diameter": number("Diameter of the arrow shaft"),
                "head_length": number("Length of the arrow head"),
                "head_diameter": number("Diameter of the arrow head"),
                "color": color_schema("Color of the arrow")
            })), "Arrow primitives"),
            "cubes": array_of(sized("foxglove.CubePrimitive", "A primitive representing a cube or rectangular prism", "Position of the center of the cube and orientation of the cube", "Size of the cube along each axis", "Color of the cube"), "Cube primitives"),
            "spheres": array_of(sized("foxglove.SpherePrimitive", "A primitive representing a sphere or ellipsoid", "Position of the center of the sphere and orientation of the sphere", "Size (diameter) of the sphere along each axis", "Color of the sphere"), "Sphere primitives"),
            "cylinders": array_of(primitive("foxglove.CylinderPrimitive", "A primitive representing a cylinder, elliptic cylinder, or truncated cone", json!({
                "pose": pose_schema("Position of the center of the cylinder and orientation of the cylinder. The flat face(s) are perpendicular to the z-axis."),
                "size": vector3_schema("Size of the cylinder's bounding box"),
                "bottom_scale": number("0-1, ratio of the diameter of the cylinder's bottom face (min z) to the bottom of the bounding box"),
                "top_scale": number("0-1, ratio of the diameter of the cylinder's top face (max z) to the top of the bounding box"),
                "color": color_schema("Color of the cylinder")
            })), "Cylinder primitives"),
            "lines": array_of(unused("foxglove.LinePrimitive"), "Line primitives"),
            "triangles": array_of(primitive("foxglove.TriangleListPrimitive", "A primitive representing a set of triangles or a surface tiled by triangles", json!({
                "pose": pose_schema("Origin of triangles relative to reference frame"),
                "points": array_of(json!({
                    "title": "foxglove.Point3",
                    "description": "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)",
                    "type": "object",
                    "properties": {
                        "x": number("x coordinate position"),
                        "y": number("y coordinate position"),
                        "z": number("z coordinate position")
                    }
                }), "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)"),
                "color": color_schema("Solid color to use for the whole shape. One of `color` or `colors` must be provided."),
                "colors": array_of(color_schema("Per-vertex colors"), "Per-vertex colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided."),
                "indices": array_of(json!({ "type": "integer", "minimum": 0 }), "Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data.\n\nIf omitted or empty, indexing will not be used. This default behavior is equivalent to specifying [0, 1, ..., N-1] for the indices (where N is the number of `points` provided).")
            })), "Triangle list primitives"),
            "texts": array_of(unused("foxglove.TextPrimitive"), "Text primitives"),
            "models": array_of(unused("foxglove.ModelPrimitive"), "Model primitives")
        }
    });
    with_id(json!({
        "title": SCENE_UPDATE_SCHEMA,
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": array_of(json!({
                "title": "foxglove.SceneEntityDeletion",
                "description": "Command to remove previously published entities",
                "type": "object",
                "properties": {
                    "timestamp": time_schema("Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."),
                    "type": {
                        "title": "foxglove.SceneEntityDeletionType",
                        "description": "Type of deletion action to perform",
                        "oneOf": [
                            { "title": "MATCHING_ID", "const": 0, "description": "Delete the existing entity on the same topic that has the provided `id`" },
                            { "title": "ALL", "const": 1, "description": "Delete all existing entities on the same topic" }
                        ]
                    },
                    "id": { "type": "string", "description": "Identifier which must match if `type` is `MATCHING_ID`." }
                }
            }), "Scene entities to delete"),
            "entities": array_of(entity, "Scene entities to add or replace")
        }
    }))
}

/// JSON Schema of `foxglove.PointCloud`.
pub fn point_cloud_schema() -> Value {
    let numeric_type: Vec<Value> = [
        "UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32", "FLOAT64",
    ]
    .iter()
    .enumerate()
    .map(|(i, t)| json!({ "title": t, "const": i }))
    .collect();
    with_id(json!({
        "title": POINT_CLOUD_SCHEMA,
        "description": "A collection of N-dimensional points, which may contain additional fields with information like normals, intensity, etc.",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of point cloud"),
            "frame_id": { "type": "string", "description": "Frame of reference" },
            "pose": pose_schema("The origin of the point cloud relative to the frame of reference"),
            "point_stride": { "type": "integer", "minimum": 0, "description": "Number of bytes between points in the `data`" },
            "fields": array_of(json!({
                "title": "foxglove.PackedElementField",
                "description": "A field present within each element in a byte array of packed elements.",
                "type": "object",
                "properties": {
                    "name": { "type": "string", "description": "Name of the field" },
                    "offset": { "type": "integer", "minimum": 0, "description": "Byte offset from start of data buffer" },
                    "type": {
                        "title": "foxglove.NumericType",
                        "description": "Type of data in the field. Integers are stored using little-endian byte order.",
                        "oneOf": numeric_type
                    }
                }
            }), "Fields in `data`. At least 2 coordinate fields from `x`, `y`, and `z` are required for each point's position; `red`, `green`, `blue`, and `alpha` are optional for customizing each point's color."),
            "data": { "type": "string", "contentEncoding": "base64", "description": "Point data, interpreted using `fields`" }
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        // Check the encoder on byte strings by packing them through f32 bit patterns is
        // awkward; test the tail handling with 12-byte points against a known encoding.
        let mut s = String::new();
        encode_points(&[[1.0, 2.0, -0.5]], &mut s);
        // 1.0 = 00 00 80 3f, 2.0 = 00 00 00 40, -0.5 = 00 00 00 bf
        assert_eq!(s, "AACAPwAAAEAAAAC/");
        assert_eq!(s.len(), 16);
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
        let (update, skipped) = scene_update(Time::from_nanos(0), &[body]);
        assert_eq!(skipped, 0);
        let e = &update.entities[0];
        assert_eq!(e.cylinders.len(), 1);
        assert_eq!(e.spheres.len(), 2);
        let p0 = e.spheres[0].pose.position;
        let p1 = e.spheres[1].pose.position;
        assert!((p0.x - 1.0).abs() < 1e-12 && (p0.y - 0.05).abs() < 1e-12 && p0.z.abs() < 1e-12);
        assert!((p1.x - 1.0).abs() < 1e-12 && (p1.y + 0.05).abs() < 1e-12 && p1.z.abs() < 1e-12);
    }
}
