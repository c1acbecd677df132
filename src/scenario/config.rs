//! The run configuration: controller options plus skin, logging and scenario options, read
//! from TOML (`--config FILE`) and stored in every log.
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::control::{ContactOptions, ControllerOptions, ExplorationOptions};
use crate::sim::SkinOptions;

/// Options of the logging driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogOptions {
    /// Rate of the visualisation channels (`/tf`), Hz. The step channel is always 1 kHz.
    pub viz_rate_hz: f64,
    /// Also log M, the contact Jacobians, τ_0 and N_τ0 τ_0 at every step.
    pub log_dynamics: bool,
    /// zstd level of the log's chunks: 1 (default) is fast, 19 is about a third smaller
    /// and several times slower to write.
    pub compression_level: u32,
    /// The step channel carries the controller's derived quantities (the seven τ parts and
    /// the desired points with their references, [`crate::log::StepFrame::clear_derived`])
    /// on every `derived_every`-th step only (default 10: 100 Hz at 1 kHz; 0 or 1: every
    /// step, as does [`Self::log_dynamics`]). Everything else (the replay's inputs q, q̇,
    /// contacts and object, the commanded τ, sets, phase, guard) is on every step, and
    /// `palpate replay --out` recomputes the derived quantities of every step exactly.
    /// A 50 s Exp 1 log is 62 MB instead of 99 MB with every step.
    pub derived_every: u32,
}

impl LogOptions {
    /// Whether step `step`'s frame carries the derived quantities
    /// ([`Self::derived_every`]).
    pub fn logs_derived(&self, step: u64) -> bool {
        self.log_dynamics
            || self.derived_every <= 1
            || step.is_multiple_of(u64::from(self.derived_every))
    }
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            viz_rate_hz: 50.0,
            log_dynamics: false,
            compression_level: 1,
            derived_every: 10,
        }
    }
}

/// Options of Exp 1 (exploration of the `spheres` shape).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exp1Options {
    /// Object position in the world (m).
    pub object_pos: [f64; 3],
    /// Height of the end-effector (base of the middle finger) above the object's top at the
    /// start (m).
    pub start_height: f64,
    /// How far the end-effector starts behind the object's centre along −x (towards the
    /// robot), so that the fingers span the top (m).
    pub start_setback: f64,
    /// Number of waypoints around the shape.
    pub waypoints: usize,
    /// Distance of the waypoints from the object's centre (m).
    pub waypoint_radius: f64,
    /// Azimuths of the waypoints about the object's vertical axis, used in turn (degrees;
    /// 0 = +x, away from the robot). The default goes over the top and down both sides:
    /// the far and near sides are out of the arm's reach with the palm facing them.
    pub azimuths_deg: Vec<f64>,
    /// Elevations of the waypoints, alternating (degrees above the horizontal).
    pub elevations_deg: Vec<f64>,
    /// Seeded perturbation of the waypoints and the start position (m, uniform ±).
    pub jitter: f64,
    /// Seeded perturbation of the waypoint azimuths (degrees, uniform ±).
    pub azimuth_jitter_deg: f64,
    /// Posture of the unused thumb (j0..j3, rad): rotated under the palm and curled, so it
    /// stays behind the fingers' bases instead of sticking out sideways.
    pub thumb_posture: [f64; 4],
    /// Also put a desired contact point on the palm (at its centre), so that Eq. 18 draws
    /// the palm onto the surface the fingers touch. The paper's text only says the thumb is
    /// not used; its Exp 1 reaches 11 simultaneous contacts, more than the nine phalanxes
    /// of three fingers.
    pub desired_palm: bool,
    /// Rest and start flexion of the fingers' flexion joints j1–j3 (rad; the thumb has
    /// [`Self::thumb_posture`]); also Exp 3's. Default: the authors' 5°
    /// ([`AUTHORS_REST_FLEXION`]): 5.43 contacts per step in Exp 1 instead of 4.81 at the
    /// hand model's 0.3 (before this option), for a lower coverage (the book's chapter
    /// "Where we differ from the paper's text").
    pub rest_flexion: f64,
}

/// The authors' default finger flexion (`finger_pos_default.yaml`: 5° at every finger
/// joint), Exp 1's and Exp 3's [`Exp1Options::rest_flexion`].
pub const AUTHORS_REST_FLEXION: f64 = 5.0 * std::f64::consts::PI / 180.0;

impl Default for Exp1Options {
    fn default() -> Self {
        Self {
            object_pos: [0.70, 0.0, 0.25],
            start_height: 0.05,
            start_setback: 0.04,
            waypoints: 6,
            waypoint_radius: 0.16,
            azimuths_deg: vec![90.0, 45.0, -45.0, -90.0, -135.0, 135.0],
            elevations_deg: vec![20.0, 51.6],
            jitter: 0.02,
            azimuth_jitter_deg: 11.5,
            thumb_posture: [1.3, -0.05, 1.5, 1.5],
            desired_palm: false,
            rest_flexion: AUTHORS_REST_FLEXION,
        }
    }
}

impl Exp1Options {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let finite = self
            .object_pos
            .iter()
            .chain(&self.thumb_posture)
            .all(|x| x.is_finite())
            && self.rest_flexion.is_finite()
            && self.start_height.is_finite()
            && self.start_setback.is_finite()
            && self
                .azimuths_deg
                .iter()
                .chain(&self.elevations_deg)
                .all(|x| x.is_finite());
        if !finite {
            return Err("exp1 options must be finite numbers".into());
        }
        if self.waypoints == 0 || self.azimuths_deg.is_empty() || self.elevations_deg.is_empty() {
            return Err(
                "exp1.waypoints, exp1.azimuths_deg and exp1.elevations_deg must not be empty"
                    .into(),
            );
        }
        if !(self.waypoint_radius > 0.0)
            || !(self.jitter >= 0.0)
            || !(self.azimuth_jitter_deg >= 0.0)
        {
            return Err("exp1.waypoint_radius must be > 0 and the jitters >= 0".into());
        }
        Ok(())
    }
}

/// Options of Exp 2 (exploring the inside of a cup with the arm position-controlled).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exp2Options {
    /// Position of the cup's base centre in the world (m).
    pub object_pos: [f64; 3],
    /// Height of the fingertips above the rim at the start (m).
    pub start_clearance: f64,
    /// Lowering speed of the hand (m/s).
    pub lower_speed: f64,
    /// The hand stops going down when the fingertips are this far above the cup's base (m).
    pub bottom_clearance: f64,
    /// The rotation starts only once the end-effector (base of the middle finger) is at most
    /// this far above the rim (m), to keep the proximal links off the rim. Default 1 m: off
    /// (at 0.01 m the hand jams deeper in the cup and every method presses harder).
    pub insertion: f64,
    /// Rotation about the cup's axis once every finger touches (degrees).
    pub rotate_deg: f64,
    /// Rotation speed (degrees/s).
    pub rotate_speed_deg: f64,
    /// Lifting speed (m/s).
    pub lift_speed: f64,
    /// Seeded perturbation of the cup's position (m, uniform ±, horizontal).
    pub jitter: f64,
    /// Rest flexion of the fingers' proximal joints j1 before contact (rad): "all joints
    /// slightly bent"; also the rest posture of the active method and the baselines' PD
    /// target. Default 0.7, measured with the hand centred in the cup (the book's chapter
    /// "Where we differ from the paper's text", Exp 2 placement); the authors' cup posture
    /// bends j1 by 55° (0.96).
    pub rest_flexion: f64,
    /// Rest flexion of the middle and distal joints (j2, j3; rad). The authors' cup posture
    /// (`finger_pos_cup.yaml`) bends j1 by 55° and j2, j3 by 15° only: the fingers reach out
    /// to the wall instead of curling in.
    pub distal_flexion: f64,
    /// Rest posture of the thumb (j0..j3, rad, clamped to the limits); empty: j0 at the
    /// middle of its range and j1–j3 at `rest_flexion`. The authors' cup posture:
    /// 90°, 0°, 25°, 15°.
    pub thumb_rest: Vec<f64>,
    /// Rest angle of the index's first joint, opposite for the ring finger (rad; negative
    /// turns both tips towards the middle finger, as the authors' −15°/+15° do). Default 0:
    /// with the hand centred in the cup, −0.3 packs the fingers into the middle and the
    /// baselines jam the hand with mean maximum forces up to 10 N on `cup4`; with the
    /// end-effector on the axis (the old placement), −0.3 kept the ring finger's proximal
    /// link off the rim.
    pub adduction: f64,
    /// Arm pose control. Default: the soft Cartesian impedance of the authors' cup settings
    /// (30 N/m, 25 N·s/m, 3 N·m/rad, 0.3 N·m·s/rad), under which unbalanced finger forces
    /// move the hand off the cup's axis towards a wall. The stiff [`ArmPoseOptions`]
    /// defaults (2000 N/m) hold it on the axis: fewer contacts for every method, and links
    /// the arm presses on the rim reach 10–20 N.
    ///
    /// [`ArmPoseOptions`]: crate::control::ArmPoseOptions
    pub arm: crate::control::ArmPoseOptions,
    /// What is lowered down the cup's axis (the paper: the hand "is introduced vertically
    /// inside the cup at its center"): `fingers` centres the palm and the four fingers'
    /// extent along the palm normal on the axis, `hand` the whole hand's (thumb included),
    /// `end_effector` puts the end-effector (the base of the middle finger) on it. At the
    /// rest posture the curled fingertips reach about 10 cm to the palm side of the
    /// end-effector and the back of the hand 2 cm to the other: with `end_effector` the
    /// fingertips land on the rim of the 7 cm-radius cups. See the book's Exp 2 section.
    pub placement: CupPlacement,
    /// Whether the thumb's links are desired contacts (in D). The authors' cup settings
    /// (`contact_level_nothumb.yaml`) leave the thumb out; the paper does not say.
    pub thumb_desired: bool,
    /// PD gains (kp, kd) of the low-compliance baseline (Table 2).
    pub low_compliance: [f64; 2],
    /// PD gains (kp, kd) of the high-compliance baseline (Table 2).
    pub high_compliance: [f64; 2],
}

/// What Exp 2 lowers down the cup's axis ([`Exp2Options::placement`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CupPlacement {
    /// The end-effector (the base of the middle finger), as palpate did before.
    EndEffector,
    /// The middle of the palm's and the four fingers' extent along the palm normal.
    #[default]
    Fingers,
    /// The middle of the whole hand's extent along the palm normal, thumb included.
    Hand,
}

impl Default for Exp2Options {
    fn default() -> Self {
        Self {
            object_pos: [0.60, 0.0, 0.10],
            start_clearance: 0.03,
            lower_speed: 0.02,
            bottom_clearance: 0.02,
            insertion: 1.0,
            rotate_deg: 90.0,
            rotate_speed_deg: 10.0,
            lift_speed: 0.02,
            jitter: 0.005,
            rest_flexion: 0.7,
            distal_flexion: 0.5,
            thumb_rest: Vec::new(),
            adduction: 0.0,
            placement: CupPlacement::Fingers,
            thumb_desired: false,
            arm: crate::control::ArmPoseOptions {
                kp: 30.0,
                dp: 25.0,
                kr: 3.0,
                dr: 0.3,
                ..Default::default()
            },
            low_compliance: [0.05, 0.01],
            high_compliance: [0.005, 0.01],
        }
    }
}

impl Exp2Options {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("exp2.lower_speed", self.lower_speed),
            ("exp2.rotate_speed_deg", self.rotate_speed_deg),
            ("exp2.lift_speed", self.lift_speed),
        ];
        for (k, v) in positive {
            if !(v > 0.0) || !v.is_finite() {
                return Err(format!("{k} must be finite and > 0, got {v}"));
            }
        }
        let finite = self.object_pos.iter().all(|x| x.is_finite())
            && [
                self.start_clearance,
                self.bottom_clearance,
                self.insertion,
                self.rotate_deg,
                self.rest_flexion,
                self.distal_flexion,
            ]
            .iter()
            .all(|x| x.is_finite());
        if !finite || !(self.jitter >= 0.0) {
            return Err("exp2 options must be finite and exp2.jitter >= 0".into());
        }
        if !(self.thumb_rest.is_empty() || self.thumb_rest.len() == 4)
            || !self.thumb_rest.iter().all(|x| x.is_finite())
        {
            return Err(format!(
                "exp2.thumb_rest must be empty or 4 finite angles (j0..j3), got {:?}",
                self.thumb_rest
            ));
        }
        let gains = self.low_compliance.iter().chain(&self.high_compliance);
        let arm = &self.arm;
        let arm_gains = [
            arm.kp,
            arm.dp,
            arm.kr,
            arm.dr,
            arm.posture_kp,
            arm.posture_kd,
        ];
        if !gains.chain(&arm_gains).all(|g| g.is_finite() && *g >= 0.0) {
            return Err("exp2 gains must be finite and >= 0".into());
        }
        Ok(())
    }
}

impl Exp3Options {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let finite = self
            .create_pos
            .iter()
            .chain(&self.mailbox_pos)
            .all(|x| x.is_finite())
            && self.start_height.is_finite();
        if !finite || self.waypoints == 0 || !(self.jitter >= 0.0) {
            return Err(
                "exp3 options must be finite, exp3.waypoints >= 1, exp3.jitter >= 0".into(),
            );
        }
        Ok(())
    }
}

/// Options of Exp 3 (exploring `create` and `mailbox` with `hand1` and `hand2`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exp3Options {
    /// Position of the `create` disk's bottom centre (m).
    pub create_pos: [f64; 3],
    /// Position of the `mailbox`'s bottom centre (m).
    pub mailbox_pos: [f64; 3],
    /// Number of waypoints.
    pub waypoints: usize,
    /// Seeded perturbation of the waypoints and the start position (m).
    pub jitter: f64,
    /// Height of the end-effector above the object's top at the start (m); higher than
    /// Exp 1's because the flat tops put the curled fingertips lower.
    pub start_height: f64,
}

impl Default for Exp3Options {
    fn default() -> Self {
        Self {
            create_pos: [0.62, 0.0, 0.15],
            mailbox_pos: [0.62, 0.0, 0.10],
            waypoints: 6,
            jitter: 0.02,
            start_height: 0.10,
        }
    }
}

/// Everything a run can be configured with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The multi-contact controller (`[control]`).
    pub control: ContactOptions,
    /// The exploration task (`[exploration]`).
    pub exploration: ExplorationOptions,
    /// The simulated skin (`[skin]`).
    pub skin: SkinOptions,
    /// Logging (`[log]`).
    pub log: LogOptions,
    /// Exp 1 (`[exp1]`).
    pub exp1: Exp1Options,
    /// Exp 2 (`[exp2]`).
    pub exp2: Exp2Options,
    /// Exp 3 (`[exp3]`).
    pub exp3: Exp3Options,
    /// Exp 4 (`[exp4]`).
    pub exp4: super::Exp4Options,
    /// The safety guard between the controller and the robot, simulated or real
    /// (`[safety]`).
    pub safety: crate::safety::GuardOptions,
    /// A user mesh as the scenario's object (`[object_mesh]`, `--object-mesh`); absent: the
    /// scenario's built-in object. Once loaded it embeds the object (mesh and hulls), so
    /// the log that stores this configuration carries its object.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_mesh: Option<crate::model::MeshObjectOptions>,
}

/// Recursively overlays `over` onto `base` (tables merge, other values replace).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Why a configuration could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or has unknown keys or wrong types.
    #[error("malformed config file {path}: {message}")]
    Parse {
        /// The path.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A `--set key=value` override that does not apply.
    #[error("invalid option --set {key}: {message}")]
    Set {
        /// The dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range.
    #[error("invalid config: {0}")]
    Invalid(String),
}

impl RunConfig {
    /// The configuration a scenario starts from.
    ///
    /// Exp 1 (and Exp 3) use the exploration gains of the authors' sphere-experiment
    /// parameter files (translational 40 N/m and 30 N·s/m, rotational 3 N·m/rad and
    /// 0.3 N·m·s/rad) with the default 1 cm tangential step; with the paper's footnote-10
    /// gains (300/300, 10/3, the struct defaults) the hand presses harder (average contact
    /// force ≈ 1 N instead of ≈ 0.7 N). They also move the desired points at λ = 0.05 m/s,
    /// keep a lost contact 50 steps (`control.contact_hold_steps`) and put the joint-limit
    /// task within 0.02 rad of a limit: on Exp 1 (10 seeds × 50 s) these take the contacts
    /// per step from 3.56 to 4.79 with the maximum force from 1.23 to 0.91 N (the book's
    /// chapter "Where we differ from the paper's text").
    ///
    /// Exp 2's arm is soft (the `[exp2.arm]` defaults, see [`Exp2Options::arm`]).
    ///
    /// Exp 2 moves the desired points at λ = 0.05 m/s (Eq. 18; the paper gives no value
    /// for exploration, 0.05 m/s is its grasping speed): the fingers reach a wall a few
    /// centimetres away, and at Exp 1's 0.1 m/s their references run ahead and they hit it
    /// harder (mean maximum force 2.06 N instead of 1.13 N on `cup3`, for the same
    /// contacts); and it keeps a contact 50 steps after the skin loses it
    /// (`control.contact_hold_steps`, as Exp 1: +0.1–0.8 contacts per step for the active
    /// method with the hand centred in the cup). Every other option keeps its default.
    pub fn preset(scenario: &str) -> Self {
        let mut cfg = RunConfig::default();
        if scenario == "exp1" || scenario == "exp3" {
            cfg.exploration.kp = 40.0;
            cfg.exploration.dp = 30.0;
            cfg.exploration.kr = 3.0;
            cfg.exploration.dr = 0.3;
            cfg.control.desired_speed = 0.05;
            cfg.control.contact_hold_steps = 50;
            cfg.control.limit_margin = 0.02;
        }
        if scenario == "exp2" {
            cfg.control.desired_speed = 0.05;
            cfg.control.contact_hold_steps = 50;
        }
        cfg
    }

    /// Reads a TOML file; missing keys keep their defaults, unknown keys are errors.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_file_over(&RunConfig::default(), path)
    }

    /// Reads a TOML file over `base`: keys in the file replace those of `base`.
    pub fn from_file_over(base: &RunConfig, path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_over(base, &text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Parses TOML text; missing keys keep their defaults.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        Self::from_toml_over(&RunConfig::default(), text)
    }

    /// Parses a log header's `options_toml`. A log written before the safety guard existed
    /// has no `[safety]` table: it ran without the guard, so it replays without it.
    pub fn from_log_toml(text: &str) -> Result<Self, ConfigError> {
        let mut cfg = Self::from_toml(text)?;
        let has_safety = toml::from_str::<toml::Table>(text)
            .map(|t| t.contains_key("safety"))
            .unwrap_or(false);
        if !has_safety {
            cfg.safety = crate::safety::GuardOptions::absent();
        }
        // Keys a log predates take the behaviour of the version that wrote it.
        let logged = toml::from_str::<toml::Table>(text).ok();
        let table = |name: &str| {
            logged
                .as_ref()
                .and_then(|t| t.get(name).and_then(|v| v.as_table()).cloned())
        };
        if let Some(control) = table("control") {
            if !control.contains_key("limit_level") {
                cfg.control.limit_level = crate::control::LimitLevel::TopPriority;
            }
        }
        if let Some(exp1) = table("exp1") {
            if !exp1.contains_key("rest_flexion") {
                cfg.exp1.rest_flexion = crate::model::hand::REST_FLEXION;
            }
        }
        if let Some(exp2) = table("exp2") {
            if !exp2.contains_key("placement") {
                cfg.exp2.placement = CupPlacement::EndEffector;
            }
            if !exp2.contains_key("thumb_desired") {
                cfg.exp2.thumb_desired = true;
            }
        }
        Ok(cfg)
    }

    /// Parses TOML text over `base`.
    pub fn from_toml_over(base: &RunConfig, text: &str) -> Result<Self, ConfigError> {
        // One-line messages: the TOML parser's may span lines.
        let parse = |message: String| ConfigError::Parse {
            path: "<text>".into(),
            message: message.trim().replace('\n', "; "),
        };
        let overlay: toml::Table = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            parse(format!("{}{at}", e.message()))
        })?;
        let mut merged = toml::Table::try_from(base).map_err(|e| parse(e.to_string()))?;
        merge(&mut merged, overlay);
        let cfg: RunConfig = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| parse(e.message().to_string()))?;
        cfg.controller()
            .validate()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        if !(1..=22).contains(&cfg.log.compression_level) {
            return Err(ConfigError::Invalid(
                "log.compression_level must be between 1 and 22".into(),
            ));
        }
        if !(cfg.log.viz_rate_hz > 0.0) || !cfg.log.viz_rate_hz.is_finite() {
            return Err(ConfigError::Invalid("log.viz_rate_hz must be > 0".into()));
        }
        if !(cfg.skin.threshold >= 0.0) || !cfg.skin.threshold.is_finite() {
            return Err(ConfigError::Invalid(
                "skin.threshold must be finite and >= 0".into(),
            ));
        }
        cfg.exp1.validate().map_err(ConfigError::Invalid)?;
        cfg.exp2.validate().map_err(ConfigError::Invalid)?;
        cfg.exp3.validate().map_err(ConfigError::Invalid)?;
        cfg.exp4.validate().map_err(ConfigError::Invalid)?;
        cfg.safety.validate().map_err(ConfigError::Invalid)?;
        if let Some(m) = &cfg.object_mesh {
            m.validate().map_err(ConfigError::Invalid)?;
        }
        Ok(cfg)
    }

    /// Sets one option from a dotted key (`control.contact_force`) and a TOML value
    /// (`0.8`, `true`, `"text"`, or a bare word such as `tekscan` for a string); unknown
    /// keys and wrong types are errors.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        let (table, field) = key.split_once('.').ok_or_else(|| {
            ConfigError::Invalid(format!(
                "option key '{key}' must be table.field, e.g. control.contact_force"
            ))
        })?;
        // A bare word that is not a TOML value (`tekscan`) is taken as a string, so that
        // `--set skin.sensor=tekscan` needs no shell-quoted TOML quotes.
        let bare = !value.is_empty()
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            && format!("v = {value}").parse::<toml::Table>().is_err();
        let value = if bare {
            format!("\"{value}\"")
        } else {
            value.to_string()
        };
        let text = format!("[{table}]\n{field} = {value}\n");
        *self = Self::from_toml_over(self, &text).map_err(|e| ConfigError::Set {
            key: key.to_string(),
            message: match e {
                ConfigError::Parse { message, .. } => message,
                other => other.to_string(),
            },
        })?;
        Ok(())
    }

    /// This configuration with a `--config` file's keys, then each `key=value` of `set`
    /// (the command line's `--set`), applied over it.
    pub fn with_overrides(&self, file: Option<&Path>, set: &[String]) -> Result<Self, ConfigError> {
        let mut cfg = match file {
            Some(p) => Self::from_file_over(self, p)?,
            None => self.clone(),
        };
        for kv in set {
            let (k, v) = kv.split_once('=').ok_or_else(|| {
                ConfigError::Invalid(format!("--set expects key=value, got '{kv}'"))
            })?;
            cfg.set(k.trim(), v.trim())?;
        }
        Ok(cfg)
    }

    /// The dotted keys (`control.contact_force`) whose values differ between `self` and
    /// `other`, sorted, each with both values as TOML text.
    pub fn differences(&self, other: &RunConfig) -> Vec<(String, String, String)> {
        fn flatten(
            prefix: &str,
            v: &toml::Value,
            out: &mut std::collections::BTreeMap<String, String>,
        ) {
            match v {
                toml::Value::Table(t) => {
                    for (k, x) in t {
                        let key = if prefix.is_empty() {
                            k.clone()
                        } else {
                            format!("{prefix}.{k}")
                        };
                        flatten(&key, x, out);
                    }
                }
                other => {
                    out.insert(prefix.to_string(), other.to_string());
                }
            }
        }
        let table = |c: &RunConfig| {
            let mut out = std::collections::BTreeMap::new();
            if let Ok(v) = toml::Value::try_from(c) {
                flatten("", &v, &mut out);
            }
            out
        };
        let (a, b) = (table(self), table(other));
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        keys.into_iter()
            .filter_map(|k| {
                let (x, y) = (a.get(k), b.get(k));
                (x != y).then(|| {
                    (
                        k.clone(),
                        x.cloned().unwrap_or_default(),
                        y.cloned().unwrap_or_default(),
                    )
                })
            })
            .collect()
    }

    /// The TOML text of this configuration.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: config serialises to TOML"
    )]
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serialises to TOML")
    }

    /// The controller's part.
    pub fn controller(&self) -> ControllerOptions {
        ControllerOptions {
            control: self.control.clone(),
            exploration: self.exploration.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log's options without the keys added since it was written replay with the
    /// behaviour of the version that wrote it, not with today's defaults; a log that has
    /// them keeps its values.
    #[test]
    fn keys_a_log_predates_take_the_old_behaviour() {
        let mut old = toml::Table::try_from(RunConfig::default()).unwrap();
        for (table, key) in [
            ("control", "limit_level"),
            ("exp1", "rest_flexion"),
            ("exp2", "placement"),
            ("exp2", "thumb_desired"),
        ] {
            old[table].as_table_mut().unwrap().remove(key);
        }
        let cfg = RunConfig::from_log_toml(&toml::to_string(&old).unwrap()).unwrap();
        assert_eq!(
            cfg.control.limit_level,
            crate::control::LimitLevel::TopPriority
        );
        assert_eq!(cfg.exp1.rest_flexion, crate::model::hand::REST_FLEXION);
        assert_eq!(cfg.exp2.placement, CupPlacement::EndEffector);
        assert!(cfg.exp2.thumb_desired);
        let mut new = RunConfig::default();
        new.exp1.rest_flexion = 0.2;
        new.exp2.placement = CupPlacement::Hand;
        new.exp2.thumb_desired = false;
        assert_eq!(RunConfig::from_log_toml(&new.to_toml()).unwrap(), new);
    }
}
