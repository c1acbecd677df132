//! The robot file (`ROBOT.toml`): which ROS 2 topics carry a robot's joint states, tactile
//! readings and torque commands, in which joint order, with which limits. A file is checked
//! against palpate's model of the hand before anything is commanded ([`RobotFile::resolve`]).
//!
//! ```toml
//! name = "my-lab"
//! hand = "allegro"          # palpate's model of the hand: allegro, hand1, hand2
//! rate_hz = 1000.0          # the bridge's control rate
//!
//! [[device]]
//! name = "arm"
//! state_topic = "/lbr/joint_states"                      # sensor_msgs/JointState in
//! command_topic = "/lbr/joint_effort_controller/commands" # torque commands out
//! command_type = "float64_multi_array"                   # or "joint_state_effort"
//! joints = ["lbr_A1", "lbr_A2", ...]                      # the robot's names, command order
//! model_joints = ["arm_j1", "arm_j2", ...]                # palpate's joints, same order
//! torque_limits = [176.0, 176.0, ...]                     # N·m (default: the model's)
//! gravity_compensated = true     # the robot adds its own gravity compensation
//! rate_hz = 1000.0               # the device's state rate
//!
//! [[tactile]]                    # as in `palpate import --map`
//! topic = "/tactile_pressures"
//! threshold = 0.1
//! links = [{ link = "index_proximal", offset = 0, rows = 4, cols = 4 }, ...]
//! ```
use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::RobotError;
use crate::bag::import::ImportMap;
use crate::bag::tactile::TactileMap;
use crate::model::{robot_spec, HandKind, RobotSpec};

/// Name of the built-in robot file of the paper's set-up.
pub const BUILTIN_ALLEGRO_KUKA: &str = "builtin:allegro-kuka";

/// Most readings a tactile topic's patches may span (`offset + rows·cols` of each patch):
/// the simulated robot publishes arrays of that length, and the bridge checks readings
/// against it.
pub const MAX_TACTILE_READINGS: usize = 1 << 20;

/// How a device takes its torque commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandType {
    /// `std_msgs/Float64MultiArray`, one value per joint in the device's order
    /// (ros2_control's `forward_command_controller` with the effort interface).
    Float64MultiArray,
    /// `sensor_msgs/JointState` with names and `effort` (the Allegro driver's torque topic).
    JointStateEffort,
}

fn default_rate() -> f64 {
    1000.0
}

/// One device: a joint-state topic in and a command topic out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Device {
    /// Name used in logs and messages.
    pub name: String,
    /// `sensor_msgs/JointState` topic of the device's measured state.
    pub state_topic: String,
    /// Topic the torque commands are published on.
    pub command_topic: String,
    /// Message type of the commands.
    pub command_type: CommandType,
    /// The robot's joint names, in command order.
    pub joints: Vec<String>,
    /// palpate's model joints, one per entry of `joints`.
    pub model_joints: Vec<String>,
    /// Torque limits (N·m), one per joint; empty: the model's actuator limits.
    #[serde(default)]
    pub torque_limits: Vec<f64>,
    /// Whether the robot adds its own gravity compensation (KUKA's controller does): the
    /// bridge then leaves the model's gravity torque out of this device's commands.
    #[serde(default)]
    pub gravity_compensated: bool,
    /// Rate of the device's state messages (Hz).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
}

/// A robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Name used in logs.
    pub name: String,
    /// palpate's hand model (`allegro`, `hand1`, `hand2`); default allegro.
    #[serde(default)]
    pub hand: Option<String>,
    /// The bridge's control rate (Hz).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// The devices; together they must drive every joint of the model once.
    #[serde(rename = "device")]
    pub devices: Vec<Device>,
    /// Tactile topics and their taxel layout (the `[[tactile]]` tables of an import map).
    #[serde(default)]
    pub tactile: Vec<TactileMap>,
}

/// A device checked against the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedDevice {
    /// The device as written.
    pub spec: Device,
    /// Model joint index of each of the device's joints.
    pub model_index: Vec<usize>,
}

/// A robot file checked against the model: what the bridge and the simulated robot run on.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Where the file came from (a path or `builtin:NAME`).
    pub source: String,
    /// The file.
    pub file: RobotFile,
    /// The model, with each joint's effort limit lowered to the file's torque limit.
    pub spec: RobotSpec,
    /// The devices, in file order.
    pub devices: Vec<ResolvedDevice>,
}

impl RobotFile {
    /// Parses TOML text (unknown keys are errors).
    pub fn from_toml(text: &str, source: &str) -> Result<Self, RobotError> {
        toml::from_str(text).map_err(|e| RobotError::File {
            file: source.into(),
            message: e.message().trim().replace('\n', "; "),
        })
    }

    /// Reads a robot file, or a built-in one (`builtin:allegro-kuka`).
    pub fn load(spec: &str) -> Result<Self, RobotError> {
        if spec == BUILTIN_ALLEGRO_KUKA {
            return Ok(Self::allegro_kuka());
        }
        if let Some(name) = spec.strip_prefix("builtin:") {
            return Err(RobotError::File {
                file: spec.into(),
                message: format!("unknown built-in robot `{name}` (known: allegro-kuka)"),
            });
        }
        let text = std::fs::read_to_string(spec).map_err(|source| RobotError::Io {
            path: PathBuf::from(spec),
            source,
        })?;
        Self::from_toml(&text, spec)
    }

    /// The robot file as TOML.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: a robot file serialises"
    )]
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a robot file serialises")
    }

    /// The paper's set-up: a KUKA LWR/iiwa driven through ros2_control (effort commands as
    /// `Float64MultiArray` on `/lbr/joint_effort_controller/commands`, states on
    /// `/lbr/joint_states`, joints `lbr_A1..A7`, gravity compensated by the robot, 1 kHz)
    /// and an Allegro hand through its driver's torque topic (`JointState.effort` on
    /// `/allegroHand_0/torque_cmd`, states on `/allegroHand_0/joint_states`, joints
    /// `joint_0.0..joint_15.0`, 333 Hz), with the tactile layout of the built-in import map.
    pub fn allegro_kuka() -> Self {
        let robot = robot_spec(HandKind::Allegro);
        let arm = &robot.joints[..robot.n_arm];
        let hand = &robot.joints[robot.n_arm..];
        RobotFile {
            name: "allegro-kuka".into(),
            hand: Some("allegro".into()),
            rate_hz: 1000.0,
            devices: vec![
                Device {
                    name: "kuka".into(),
                    state_topic: "/lbr/joint_states".into(),
                    command_topic: "/lbr/joint_effort_controller/commands".into(),
                    command_type: CommandType::Float64MultiArray,
                    joints: (1..=arm.len()).map(|i| format!("lbr_A{i}")).collect(),
                    model_joints: arm.iter().map(|j| j.name.clone()).collect(),
                    torque_limits: Vec::new(),
                    gravity_compensated: true,
                    rate_hz: 1000.0,
                },
                Device {
                    name: "allegro".into(),
                    state_topic: "/allegroHand_0/joint_states".into(),
                    command_topic: "/allegroHand_0/torque_cmd".into(),
                    command_type: CommandType::JointStateEffort,
                    joints: (0..hand.len()).map(|i| format!("joint_{i}.0")).collect(),
                    model_joints: hand.iter().map(|j| j.name.clone()).collect(),
                    torque_limits: Vec::new(),
                    gravity_compensated: false,
                    rate_hz: 333.0,
                },
            ],
            tactile: ImportMap::allegro_kuka().tactile,
        }
    }

    /// Checks the file against palpate's model; the first problem is the error.
    pub fn resolve(&self, source: &str) -> Result<Robot, RobotError> {
        let bad = |message: String| RobotError::File {
            file: source.into(),
            message,
        };
        let hand: HandKind = match &self.hand {
            None => HandKind::Allegro,
            Some(h) => h
                .parse()
                .map_err(|_| bad(format!("unknown hand `{h}` (allegro, hand1, hand2)")))?,
        };
        let mut spec = robot_spec(hand);
        if !(self.rate_hz > 0.0) || !self.rate_hz.is_finite() {
            return Err(bad(format!("rate_hz must be > 0, got {}", self.rate_hz)));
        }
        if self.devices.is_empty() {
            return Err(bad("no [[device]]: nothing to command".into()));
        }
        let model_index: BTreeMap<&str, usize> = spec
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i))
            .collect();
        let mut driven: Vec<Option<&str>> = vec![None; spec.joints.len()];
        let mut topics: BTreeMap<&str, String> = BTreeMap::new();
        let mut devices = Vec::new();
        let mut limits: Vec<(usize, f64)> = Vec::new();
        for d in &self.devices {
            let what = |m: String| bad(format!("device `{}`: {m}", d.name));
            for (field, topic) in [
                ("state_topic", &d.state_topic),
                ("command_topic", &d.command_topic),
            ] {
                check_topic(topic).map_err(|m| what(format!("{field} {m}")))?;
                if let Some(other) = topics.insert(topic, format!("{}.{field}", d.name)) {
                    return Err(what(format!("{field} `{topic}` is also {other}")));
                }
            }
            if d.joints.is_empty() {
                return Err(what("no joints".into()));
            }
            if d.joints.len() != d.model_joints.len() {
                return Err(what(format!(
                    "{} joints but {} model_joints: they pair up one to one",
                    d.joints.len(),
                    d.model_joints.len()
                )));
            }
            if !d.torque_limits.is_empty() && d.torque_limits.len() != d.joints.len() {
                return Err(what(format!(
                    "{} torque_limits for {} joints",
                    d.torque_limits.len(),
                    d.joints.len()
                )));
            }
            if !(d.rate_hz > 0.0) || !d.rate_hz.is_finite() {
                return Err(what(format!("rate_hz must be > 0, got {}", d.rate_hz)));
            }
            let mut seen = std::collections::BTreeSet::new();
            if let Some(dup) = d.joints.iter().find(|j| !seen.insert(j.as_str())) {
                return Err(what(format!("joint `{dup}` is listed twice")));
            }
            let unknown: Vec<&str> = d
                .model_joints
                .iter()
                .filter(|m| !model_index.contains_key(m.as_str()))
                .map(String::as_str)
                .collect();
            if !unknown.is_empty() {
                return Err(what(format!(
                    "model_joints not in the {} model: {} (it has {})",
                    hand.name(),
                    unknown.join(", "),
                    spec.joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            let mut idx = Vec::new();
            for (k, m) in d.model_joints.iter().enumerate() {
                let i = model_index[m.as_str()];
                if let Some(other) = driven[i] {
                    return Err(what(format!(
                        "model joint `{m}` is also driven by `{other}`"
                    )));
                }
                driven[i] = Some(&d.name);
                idx.push(i);
                if let Some(&lim) = d.torque_limits.get(k) {
                    let effort = spec.joints[i].effort;
                    if !(lim > 0.0) || !lim.is_finite() {
                        return Err(what(format!(
                            "torque limit of `{}` must be > 0, got {lim}",
                            d.joints[k]
                        )));
                    }
                    if lim > effort {
                        return Err(what(format!(
                            "torque limit of `{}` is {lim} N·m, above the model's actuator \
                             limit of {effort} N·m for `{m}`",
                            d.joints[k]
                        )));
                    }
                    limits.push((i, lim));
                }
            }
            devices.push(ResolvedDevice {
                spec: d.clone(),
                model_index: idx,
            });
        }
        let undriven: Vec<&str> = driven
            .iter()
            .zip(&spec.joints)
            .filter(|(d, _)| d.is_none())
            .map(|(_, j)| j.name.as_str())
            .collect();
        if !undriven.is_empty() {
            return Err(bad(format!(
                "model joints no device drives: {} (every joint needs a torque)",
                undriven.join(", ")
            )));
        }
        for t in &self.tactile {
            let what = |m: String| bad(format!("tactile `{}`: {m}", t.topic));
            check_topic(&t.topic).map_err(|m| what(format!("topic {m}")))?;
            if let Some(other) = topics.insert(&t.topic, "another topic".into()) {
                return Err(what(format!("the topic is also {other}")));
            }
            if !t.threshold.is_finite() || t.threshold < 0.0 {
                return Err(what(format!(
                    "threshold must be finite and >= 0, got {}",
                    t.threshold
                )));
            }
            for p in &t.links {
                if spec.link_index(&p.link).is_none() {
                    return Err(what(format!(
                        "link `{}` is not in the {} model",
                        p.link,
                        hand.name()
                    )));
                }
                if p.rows == 0 || p.cols == 0 || p.taxels() > 1 << 16 {
                    return Err(what(format!(
                        "link `{}`: patch {} × {} (rows and cols from 1, at most 65536 taxels)",
                        p.link, p.rows, p.cols
                    )));
                }
                if p.offset.saturating_add(p.taxels()) > MAX_TACTILE_READINGS {
                    return Err(what(format!(
                        "link `{}`: its readings (offset {}, {} taxels) end beyond the \
                         {MAX_TACTILE_READINGS} a topic may hold",
                        p.link,
                        p.offset,
                        p.taxels()
                    )));
                }
                if !(p.pitch > 0.0)
                    || !p.pitch.is_finite()
                    || p.center.iter().any(|x| !x.is_finite())
                {
                    return Err(what(format!(
                        "link `{}`: pitch must be > 0 and centre finite",
                        p.link
                    )));
                }
            }
        }
        for (i, lim) in limits {
            spec.joints[i].effort = lim;
        }
        Ok(Robot {
            source: source.into(),
            file: self.clone(),
            spec,
            devices,
        })
    }
}

/// A ROS 2 topic name: absolute, segments of letters, digits and `_`, not starting with a
/// digit (`/a/b_c`).
fn check_topic(topic: &str) -> Result<(), String> {
    if topic.is_empty() {
        return Err("is empty".into());
    }
    let Some(rest) = topic.strip_prefix('/') else {
        return Err(format!("`{topic}` must be absolute (start with /)"));
    };
    let ok = !rest.is_empty()
        && rest.split('/').all(|seg| {
            !seg.is_empty()
                && !seg.starts_with(|c: char| c.is_ascii_digit())
                && seg.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if ok {
        Ok(())
    } else {
        Err(format!("`{topic}` is not a valid ROS 2 topic name"))
    }
}

impl Robot {
    /// Loads and checks a robot file (a path or `builtin:allegro-kuka`).
    pub fn load(spec: &str) -> Result<Self, RobotError> {
        RobotFile::load(spec)?.resolve(spec)
    }

    /// Whether model joint `j` belongs to a device that compensates gravity itself.
    pub fn gravity_compensated(&self) -> Vec<bool> {
        let mut g = vec![false; self.spec.joints.len()];
        for d in &self.devices {
            if d.spec.gravity_compensated {
                for &i in &d.model_index {
                    g[i] = true;
                }
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        match RobotFile::from_toml(text, "t.toml").and_then(|f| f.resolve("t.toml")) {
            Ok(_) => panic!("accepted: {text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn builtin_resolves_and_round_trips() {
        let r = Robot::load(BUILTIN_ALLEGRO_KUKA).unwrap();
        assert_eq!(r.devices.len(), 2);
        assert_eq!(r.devices[0].model_index, (0..7).collect::<Vec<_>>());
        assert_eq!(r.devices[1].model_index, (7..23).collect::<Vec<_>>());
        let g = r.gravity_compensated();
        assert!(g[..7].iter().all(|&x| x) && g[7..].iter().all(|&x| !x));
        let text = r.file.to_toml();
        let back = RobotFile::from_toml(&text, "x").unwrap();
        assert_eq!(back, r.file);
    }

    fn builtin_with(edit: impl FnOnce(&mut RobotFile)) -> String {
        let mut f = RobotFile::allegro_kuka();
        edit(&mut f);
        err(&f.to_toml())
    }

    #[test]
    fn bad_files_get_one_clear_error() {
        let e = builtin_with(|f| f.devices[1].model_joints[3] = "pinky".into());
        assert!(
            e.contains("model_joints not in the allegro model: pinky"),
            "{e}"
        );
        let e = builtin_with(|f| {
            f.devices[1].joints.pop();
        });
        assert!(e.contains("15 joints but 16 model_joints"), "{e}");
        let e = builtin_with(|f| f.devices[0].torque_limits = vec![10.0; 3]);
        assert!(e.contains("3 torque_limits for 7 joints"), "{e}");
        let e = builtin_with(|f| f.devices[0].torque_limits = vec![500.0; 7]);
        assert!(e.contains("above the model's actuator limit"), "{e}");
        let e = builtin_with(|f| f.devices[0].torque_limits = vec![f64::NAN; 7]);
        assert!(e.contains("must be > 0"), "{e}");
        let e = builtin_with(|f| f.devices[0].command_topic = String::new());
        assert!(e.contains("command_topic is empty"), "{e}");
        let e = builtin_with(|f| f.devices[1].state_topic = "/lbr/joint_states".into());
        assert!(e.contains("is also kuka.state_topic"), "{e}");
        let e = builtin_with(|f| {
            f.devices.pop();
        });
        assert!(e.contains("model joints no device drives"), "{e}");
        let e = builtin_with(|f| f.tactile[0].links[0].link = "tail".into());
        assert!(e.contains("link `tail` is not in the allegro model"), "{e}");
        // Issue 29 (found by the robot_file fuzz target): an offset of 2^32 was accepted,
        // and the simulated robot then allocated 2^32 readings (32 GiB) per message.
        let e = builtin_with(|f| f.tactile[0].links[5].offset = 1 << 32);
        assert!(
            e.contains("(offset 4294967296, 16 taxels) end beyond the 1048576 a topic may hold"),
            "{e}"
        );
        let e = builtin_with(|f| f.tactile[0].links[0].offset = i64::MAX as usize);
        assert!(e.contains("beyond the 1048576"), "{e}");
        let mut f = RobotFile::allegro_kuka();
        f.tactile[0].links[0].offset = MAX_TACTILE_READINGS - f.tactile[0].links[0].taxels();
        assert!(f.resolve("t").is_ok());
        let e = builtin_with(|f| f.devices[0].joints[1] = "lbr_A1".into());
        assert!(e.contains("joint `lbr_A1` is listed twice"), "{e}");
        // A missing field is named by the parser.
        let e = err("name = \"x\"\n[[device]]\nname = \"a\"\n");
        assert!(e.contains("missing field `state_topic`"), "{e}");
        let e = err("name = \"x\"\nbogus = 1\n[[device]]\n");
        assert!(e.contains("unknown field `bogus`"), "{e}");
    }

    #[test]
    fn torque_limits_lower_the_model_efforts() {
        let mut f = RobotFile::allegro_kuka();
        f.devices[0].torque_limits = vec![30.0; 7];
        let r = f.resolve("t").unwrap();
        assert!(r.spec.joints[..7].iter().all(|j| j.effort == 30.0));
        assert_eq!(r.spec.joints[7].effort, crate::model::hand::HAND_EFFORT);
    }

    #[test]
    fn topic_names() {
        assert!(check_topic("/a/b_c").is_ok());
        assert!(check_topic("a/b").is_err());
        assert!(check_topic("/a//b").is_err());
        assert!(check_topic("/a/1b").is_err());
        assert!(check_topic("/a b").is_err());
    }
}
