//! Import of a ROS bag into a palpate run log (`palpate import`): joint states become
//! steps, tactile arrays become contacts, an optional TF frame gives the object pose. The
//! result is a hardware-style log (scenario `hardware`, controller `active`, no model, see
//! `book/src/replay.md`) that `palpate replay` accepts.
//!
//! The [`ImportMap`] (TOML, unknown keys rejected) says where things are:
//!
//! - `[joint_states]`: a `sensor_msgs/JointState` topic and `joints`, bag joint name →
//!   model joint name. Model joints the map leaves out stay at their initial position.
//!   Velocities come from the message when it has one per joint, else from differences of
//!   positions; torques from `effort` when present, else zero.
//! - `[[tactile]]`: a `std_msgs/Float32MultiArray` (or any message with a numeric `data`
//!   array) topic, a `threshold`, and `links`: per model link, the `offset` of its readings
//!   in `data` and its patch layout `rows` × `cols` (row-major).
//! - `[object]` (optional): a `tf2_msgs/TFMessage` topic and the `frame` (child frame id)
//!   of the object; its first transform is the header's object pose.
//!
//! **Patch model.** A link's taxels lie on a plane on the link's palmar side (its local +x,
//! the direction palpate's finger links press in): taxel (r, c) is at
//! `center + ((r − (rows−1)/2)·pitch) ẑ + ((c − (cols−1)/2)·pitch) ŷ` in the link's frame
//! (rows run along the link, +z, from its base to its tip). A link whose readings sum above
//! `threshold` reports one contact at the reading-weighted mean of its taxel positions
//! (negative readings count as zero), with normal the link's +x axis in the world and force
//! the summed signal. Link poses come from palpate's model of the hand (forward kinematics
//! in MuJoCo at each step's joint positions).
//!
//! Steps are the joint-state messages, in bag order; each takes the latest tactile reading
//! of each topic received at or before it.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use super::tactile::{LinkPatch, TactileMap, DEFAULT_CENTER, DEFAULT_PITCH};
use super::{Bag, BagError, Value};
use crate::log::{ContactRecord, LogWriter, RunFooter, RunHeader, StepFrame, WriterOptions};
use crate::model::{robot_spec, HandKind, LinkPart, RobotSpec, World};
use crate::sim::{Sim, SkinOptions};

/// Joint-state source of an [`ImportMap`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointStateMap {
    /// Topic of `sensor_msgs/JointState` messages.
    pub topic: String,
    /// Bag joint name → model joint name.
    pub joints: BTreeMap<String, String>,
}

/// Object pose source of an [`ImportMap`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectMap {
    /// `tf2_msgs/TFMessage` topic.
    pub topic: String,
    /// Child frame id of the object.
    pub frame: String,
    /// Object name for the log header.
    #[serde(default)]
    pub name: Option<String>,
}

/// Where the joint states, tactile readings and object pose are in a bag.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportMap {
    /// Hand variant of the model (`allegro`, `hand1`, `hand2`); default allegro.
    #[serde(default)]
    pub hand: Option<String>,
    /// Joint states.
    pub joint_states: JointStateMap,
    /// Tactile topics.
    #[serde(default)]
    pub tactile: Vec<TactileMap>,
    /// Object pose.
    #[serde(default)]
    pub object: Option<ObjectMap>,
}

/// Name of the built-in map for the paper's set-up.
pub const BUILTIN_ALLEGRO_KUKA: &str = "builtin:allegro-kuka";

impl ImportMap {
    /// Parses a map from TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ImportError> {
        toml::from_str(text).map_err(|e| ImportError::Map(e.to_string()))
    }

    /// Reads a map file, or the built-in map for `builtin:allegro-kuka`.
    pub fn load(spec: &str) -> Result<Self, ImportError> {
        if spec == BUILTIN_ALLEGRO_KUKA {
            return Ok(Self::allegro_kuka());
        }
        if let Some(name) = spec.strip_prefix("builtin:") {
            return Err(ImportError::Map(format!(
                "unknown built-in map `{name}` (known: allegro-kuka)"
            )));
        }
        let text = std::fs::read_to_string(spec).map_err(|source| ImportError::Io {
            path: PathBuf::from(spec),
            source,
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            ImportError::Map(m) => ImportError::Map(format!("{spec}: {m}")),
            other => other,
        })
    }

    /// The map of the paper's set-up: KUKA iiwa joints `iiwa_joint_1..7` and Allegro joints
    /// `joint_0.0..joint_15.0` (index, middle, ring, thumb) on
    /// `/allegro_kuka/joint_states`; `/tactile_pressures` with a 4 × 4 patch on the
    /// proximal, middle and distal link of each finger (finger by finger, proximal to
    /// distal, 16 readings per link, threshold 0.1); the object frame `object` on `/tf`.
    pub fn allegro_kuka() -> Self {
        let robot = robot_spec(HandKind::Allegro);
        let mut joints = BTreeMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            let bag_name = if i < robot.n_arm {
                format!("iiwa_joint_{}", i + 1)
            } else {
                format!("joint_{}.0", i - robot.n_arm)
            };
            joints.insert(bag_name, j.name.clone());
        }
        let links = robot
            .links
            .iter()
            .filter(|l| matches!(l.part, LinkPart::Finger { segment, .. } if segment >= 1))
            .enumerate()
            .map(|(k, l)| LinkPatch {
                link: l.name.clone(),
                offset: 16 * k,
                rows: 4,
                cols: 4,
                pitch: DEFAULT_PITCH,
                center: DEFAULT_CENTER,
            })
            .collect();
        ImportMap {
            hand: None,
            joint_states: JointStateMap {
                topic: "/allegro_kuka/joint_states".into(),
                joints,
            },
            tactile: vec![TactileMap {
                topic: "/tactile_pressures".into(),
                threshold: 0.1,
                links,
            }],
            object: Some(ObjectMap {
                topic: "/tf".into(),
                frame: "object".into(),
                name: None,
            }),
        }
    }
}

/// An error of [`import`].
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The map cannot be parsed or is inconsistent.
    #[error("import map: {0}")]
    Map(String),
    /// Topics the map names are not in the bag.
    #[error("the bag has no topic {}", .0.join(", "))]
    MissingTopics(Vec<String>),
    /// Joints or links the map names are not in the model or the bag.
    #[error("{0}")]
    Names(String),
    /// The bag could not be read.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// A message lacks what the map expects of it.
    #[error("{topic} at {time_ns} ns: {detail}")]
    Message {
        /// Topic.
        topic: String,
        /// Message time.
        time_ns: u64,
        /// What is missing.
        detail: String,
    },
    /// The bag has no joint-state message.
    #[error("no message on {0}: nothing to import")]
    Empty(String),
    /// The model or its kinematics failed.
    #[error("model: {0}")]
    Model(String),
    /// Writing the log failed.
    #[error(transparent)]
    Log(#[from] crate::log::LogError),
}

/// What [`import`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Steps written.
    pub steps: u64,
    /// Steps with at least one contact.
    pub steps_in_contact: u64,
    /// Control period (s): the mean joint-state interval.
    pub dt: f64,
    /// Model joints the map leaves out (held at their initial position).
    pub unmapped_joints: Vec<String>,
}

fn numbers(v: Option<&Value>) -> Option<Vec<f64>> {
    match v? {
        Value::Array(items) => items.iter().map(Value::as_f64).collect(),
        Value::Bytes(b) => Some(b.iter().map(|&x| f64::from(x)).collect()),
        _ => None,
    }
}

fn strings(v: Option<&Value>) -> Option<Vec<String>> {
    match v? {
        Value::Array(items) => items
            .iter()
            .map(|s| s.as_str().map(str::to_string))
            .collect(),
        _ => None,
    }
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    let r = q * nalgebra::Vector3::new(v[0], v[1], v[2]);
    [r.x, r.y, r.z]
}

/// Imports `bag` into a run log at `out` following `map`.
pub fn import(bag: &Bag, map: &ImportMap, out: &Path) -> Result<ImportReport, ImportError> {
    let hand: HandKind = match &map.hand {
        None => HandKind::Allegro,
        Some(h) => h
            .parse()
            .map_err(|_| ImportError::Map(format!("unknown hand `{h}`")))?,
    };
    let robot: RobotSpec = robot_spec(hand);
    // Topics.
    let info = bag.info();
    let mut wanted: Vec<&str> = vec![map.joint_states.topic.as_str()];
    wanted.extend(map.tactile.iter().map(|t| t.topic.as_str()));
    if let Some(o) = &map.object {
        wanted.push(o.topic.as_str());
    }
    let missing: Vec<String> = wanted
        .iter()
        .filter(|t| !info.topics.iter().any(|i| i.name == **t))
        .map(|t| t.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(ImportError::MissingTopics(missing));
    }
    wanted.sort();
    wanted.dedup();
    // Joints: model names must exist.
    let model_index: BTreeMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    let bad: Vec<&str> = map
        .joint_states
        .joints
        .values()
        .filter(|m| !model_index.contains_key(m.as_str()))
        .map(String::as_str)
        .collect();
    if !bad.is_empty() {
        return Err(ImportError::Names(format!(
            "the map names joints the {} model does not have: {}",
            hand.name(),
            bad.join(", ")
        )));
    }
    let mapped: Vec<(String, usize)> = map
        .joint_states
        .joints
        .iter()
        .map(|(b, m)| (b.clone(), model_index[m.as_str()]))
        .collect();
    let unmapped_joints: Vec<String> = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(i, _)| !mapped.iter().any(|(_, k)| k == i))
        .map(|(_, j)| j.name.clone())
        .collect();
    // Links.
    let mut bad_links = Vec::new();
    for t in &map.tactile {
        if !t.threshold.is_finite() {
            return Err(ImportError::Map(format!(
                "{}: threshold must be finite",
                t.topic
            )));
        }
        for p in &t.links {
            if robot.link_index(&p.link).is_none() {
                bad_links.push(p.link.clone());
            }
            if p.rows == 0 || p.cols == 0 || p.rows.saturating_mul(p.cols) > 1 << 16 {
                return Err(ImportError::Map(format!(
                    "link {}: patch {} × {} (rows and cols from 1, at most 65536 taxels)",
                    p.link, p.rows, p.cols
                )));
            }
        }
    }
    if !bad_links.is_empty() {
        return Err(ImportError::Names(format!(
            "the map names links the {} model does not have: {}",
            hand.name(),
            bad_links.join(", ")
        )));
    }
    // First pass: joint-state times, for dt; object pose.
    let js_topic = map.joint_states.topic.as_str();
    let (mut n, mut first, mut last) = (0u64, 0u64, 0u64);
    let mut object_pose: Option<([f64; 3], [f64; 4])> = None;
    let mut first_pass: Vec<&str> = vec![js_topic];
    if let Some(o) = &map.object {
        first_pass.push(o.topic.as_str());
    }
    first_pass.sort();
    first_pass.dedup();
    for m in bag.messages(Some(&first_pass))? {
        let m = m?;
        if &*m.topic == js_topic {
            if n == 0 {
                first = m.time_ns;
            }
            last = m.time_ns;
            n += 1;
        }
        if let Some(o) = &map.object {
            if object_pose.is_none() && *m.topic == *o.topic {
                object_pose = find_frame(&bag.decode(&m)?, &o.frame);
            }
        }
    }
    if n == 0 {
        return Err(ImportError::Empty(js_topic.to_string()));
    }
    let dt = if n > 1 {
        (last.saturating_sub(first)) as f64 * 1e-9 / (n - 1) as f64
    } else {
        0.01
    };
    if !(dt > 0.0) {
        return Err(ImportError::Message {
            topic: js_topic.into(),
            time_ns: first,
            detail: "all joint states have the same time stamp".into(),
        });
    }
    let (object_pos, object_quat) = object_pose.unwrap_or(([0.0; 3], [1.0, 0.0, 0.0, 0.0]));
    // Kinematics.
    let world = World::with_object(hand, "sphere", object_pos, object_quat)
        .map_err(|e| ImportError::Model(e.to_string()))?;
    let model = world
        .load()
        .map_err(|e| ImportError::Model(e.to_string()))?;
    let mut sim = Sim::new(model, robot.clone(), SkinOptions::default())
        .map_err(|e| ImportError::Model(e.to_string()))?;
    let q0: Vec<f64> = robot.joints.iter().map(|j| j.initial).collect();
    sim.set_state(0.0, &q0, &vec![0.0; q0.len()])
        .map_err(|e| ImportError::Model(e.to_string()))?;
    let snap = sim.snapshot();
    let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        snap.ee_quat[0],
        snap.ee_quat[1],
        snap.ee_quat[2],
        snap.ee_quat[3],
    ))
    .to_rotation_matrix();
    let m = rot.matrix();
    let task = crate::scenario::TaskRecord {
        arm_task: "none".into(),
        desired_links: robot.default_desired_links(),
        approach_target: snap.ee_pos,
        waypoints: Vec::new(),
        start_pos: snap.ee_pos,
        start_rot: [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
        ],
    };
    let header = RunHeader {
        program: "palpate".into(),
        version: crate::VERSION.into(),
        scenario: "hardware".into(),
        controller: "active".into(),
        hand: hand.name().into(),
        object: map
            .object
            .as_ref()
            .and_then(|o| o.name.clone())
            .unwrap_or_else(|| "unknown".into()),
        seed: 0,
        dt,
        duration: dt * n as f64,
        options_toml: crate::scenario::RunConfig::preset("exp1").to_toml(),
        robot_json: serde_json::to_string(&robot).map_err(|e| ImportError::Model(e.to_string()))?,
        model_xml: String::new(),
        task_json: task.to_json(),
        object_pos,
        object_quat,
    };
    let mut writer = LogWriter::create(out, &header, &[], WriterOptions::default())?;
    // Second pass: steps.
    let mut tactile: Vec<Option<Vec<f64>>> = vec![None; map.tactile.len()];
    let mut prev_q: Option<Vec<f64>> = None;
    let mut step = 0u64;
    let mut in_contact = 0u64;
    let mut link_body: BTreeMap<String, usize> = BTreeMap::new();
    for m in bag.messages(Some(&wanted))? {
        let m = m?;
        let msg_err = |detail: String| ImportError::Message {
            topic: m.topic.to_string(),
            time_ns: m.time_ns,
            detail,
        };
        for (k, t) in map.tactile.iter().enumerate() {
            if *m.topic == *t.topic {
                let v = bag.decode(&m)?;
                let data = numbers(v.get("data"))
                    .ok_or_else(|| msg_err("no numeric `data` array".into()))?;
                let needed = t
                    .links
                    .iter()
                    .map(|p| p.offset.saturating_add(p.rows * p.cols))
                    .max()
                    .unwrap_or(0);
                if data.len() < needed {
                    return Err(msg_err(format!(
                        "`data` has {} readings, the map's patches need {needed}",
                        data.len()
                    )));
                }
                tactile[k] = Some(data);
            }
        }
        if &*m.topic != js_topic {
            continue;
        }
        let v = bag.decode(&m)?;
        let names = strings(v.get("name")).ok_or_else(|| msg_err("no `name` list".into()))?;
        let pos = numbers(v.get("position")).ok_or_else(|| msg_err("no `position`".into()))?;
        let vel = numbers(v.get("velocity")).unwrap_or_default();
        let eff = numbers(v.get("effort")).unwrap_or_default();
        let absent: Vec<&str> = mapped
            .iter()
            .filter(|(b, _)| !names.iter().any(|n| n == b))
            .map(|(b, _)| b.as_str())
            .collect();
        if !absent.is_empty() {
            return Err(msg_err(format!(
                "joints named in the map are not in the message: {}",
                absent.join(", ")
            )));
        }
        let t = (m.time_ns.saturating_sub(first)) as f64 * 1e-9;
        let mut q = q0.clone();
        let mut qd = vec![0.0; q0.len()];
        let mut tau = vec![0.0; q0.len()];
        let have_vel = vel.len() == names.len();
        for (b, k) in &mapped {
            let i = names.iter().position(|n| n == b).unwrap_or(0);
            q[*k] = *pos
                .get(i)
                .ok_or_else(|| msg_err(format!("no position for joint {b}")))?;
            if have_vel {
                qd[*k] = vel[i];
            }
            if eff.len() == names.len() {
                tau[*k] = eff[i];
            }
        }
        if !have_vel {
            if let Some(p) = &prev_q {
                for (d, (a, b)) in qd.iter_mut().zip(q.iter().zip(p)) {
                    *d = (a - b) / dt;
                }
            }
        }
        sim.set_state(t, &q, &qd)
            .map_err(|e| msg_err(format!("kinematics: {e}")))?;
        let poses = sim.body_poses();
        if link_body.is_empty() {
            for (i, p) in poses.iter().enumerate() {
                link_body.insert(p.name.clone(), i);
            }
        }
        let mut contacts = Vec::new();
        for (k, tm) in map.tactile.iter().enumerate() {
            let Some(data) = &tactile[k] else { continue };
            for p in &tm.links {
                let Some((local, sum)) = p.decode(data, tm.threshold) else {
                    continue;
                };
                let Some(&bi) = link_body.get(&p.link) else {
                    return Err(ImportError::Names(format!(
                        "link {} has no body in the model",
                        p.link
                    )));
                };
                let pose = &poses[bi];
                let off = rotate(pose.quat, local);
                let link = robot.link_index(&p.link).unwrap_or(0);
                contacts.push(ContactRecord {
                    link,
                    link_name: p.link.clone(),
                    pos: [
                        pose.pos[0] + off[0],
                        pose.pos[1] + off[1],
                        pose.pos[2] + off[2],
                    ],
                    normal: rotate(pose.quat, [1.0, 0.0, 0.0]),
                    force: sum,
                    desired: false,
                });
            }
        }
        contacts.sort_by_key(|c| c.link);
        if !contacts.is_empty() {
            in_contact += 1;
        }
        writer.write_step(&StepFrame {
            step,
            t,
            q: q.clone(),
            qd,
            tau,
            contacts,
            ..StepFrame::default()
        })?;
        prev_q = Some(q);
        step += 1;
    }
    writer.write_footer(&RunFooter {
        steps: step,
        sim_time_s: step as f64 * dt,
        wall_time_s: 0.0,
        warnings: 0,
        completed: true,
    })?;
    writer.finish()?;
    Ok(ImportReport {
        steps: step,
        steps_in_contact: in_contact,
        dt,
        unmapped_joints,
    })
}

/// The pose of `frame` in a `tf2_msgs/TFMessage`: translation and rotation (w, x, y, z).
fn find_frame(v: &Value, frame: &str) -> Option<([f64; 3], [f64; 4])> {
    let Value::Array(items) = v.get("transforms")? else {
        return None;
    };
    for tf in items {
        if tf.get("child_frame_id").and_then(Value::as_str) != Some(frame) {
            continue;
        }
        let g = |p: &str| tf.at(p).and_then(Value::as_f64);
        return Some((
            [
                g("transform.translation.x")?,
                g("transform.translation.y")?,
                g("transform.translation.z")?,
            ],
            [
                g("transform.rotation.w")?,
                g("transform.rotation.x")?,
                g("transform.rotation.y")?,
                g("transform.rotation.z")?,
            ],
        ));
    }
    None
}
