//! The records palpate writes: one [`RunHeader`] per file, one [`StepFrame`] per control
//! step, optionally one [`DynamicsFrame`] per step, one [`RunFooter`] at the end of a run
//! that was not killed, and the visual description of the scene.
//! They are plain data (no nalgebra, no MuJoCo) so that logs written by the simulator and by
//! a hardware bridge look the same.
//!
//! Float fields decode JSON `null` (how non-finite values are written) as NaN, see
//! [`super::lenient`].
use serde::{Deserialize, Serialize};

use super::lenient::lenient;

/// Written once per file: what produced the run and how to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunHeader {
    /// Program name (`palpate`).
    pub program: String,
    /// Program version ([`crate::VERSION`]).
    pub version: String,
    /// Scenario name (`exp1`, ...), or `hardware` for a bridge or import.
    pub scenario: String,
    /// Hand controller name (`active` for the paper's controller).
    pub controller: String,
    /// Hand variant name.
    pub hand: String,
    /// Object name.
    pub object: String,
    /// Seed of the scenario's randomness.
    pub seed: u64,
    /// Control period (s).
    #[serde(deserialize_with = "lenient")]
    pub dt: f64,
    /// Requested duration (s).
    #[serde(deserialize_with = "lenient")]
    pub duration: f64,
    /// Controller and scenario options, as TOML text (the same format `--config` reads).
    pub options_toml: String,
    /// The robot's structure as JSON ([`crate::model::RobotSpec`]).
    pub robot_json: String,
    /// The full MJCF of the simulated world (empty for hardware logs).
    pub model_xml: String,
    /// The scenario's task as JSON: desired links, approach target, waypoints and start
    /// pose (what a replay needs besides the options). Empty when unknown.
    #[serde(default)]
    pub task_json: String,
    /// Object pose in the world: position (m) and quaternion (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub object_pos: [f64; 3],
    /// See `object_pos`.
    #[serde(deserialize_with = "lenient")]
    pub object_quat: [f64; 4],
}

/// An empty header (no program, scenario or robot; identity object orientation).
impl Default for RunHeader {
    fn default() -> Self {
        RunHeader {
            program: String::new(),
            version: String::new(),
            scenario: String::new(),
            controller: String::new(),
            hand: String::new(),
            object: String::new(),
            seed: 0,
            dt: 0.0,
            duration: 0.0,
            options_toml: String::new(),
            robot_json: String::new(),
            model_xml: String::new(),
            task_json: String::new(),
            object_pos: [0.0; 3],
            object_quat: [1.0, 0.0, 0.0, 0.0],
        }
    }
}

/// Written once at the end of a run, after its last step: how the run ended. A log without
/// a footer comes from a run that was killed (or from a writer that predates the footer).
///
/// `wall_time_s` is the only wall-clock figure in a log; it is measured by the caller (the
/// log module never reads the clock), so two otherwise identical runs differ only here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunFooter {
    /// Control steps run (and logged on the step channel).
    pub steps: u64,
    /// Simulated time covered (s).
    #[serde(deserialize_with = "lenient")]
    pub sim_time_s: f64,
    /// Wall-clock time of the run's loop (s).
    #[serde(deserialize_with = "lenient")]
    pub wall_time_s: f64,
    /// Warnings raised by the simulator (or the bridge) during the run.
    pub warnings: u64,
    /// Whether the run went to its requested end (false: it stopped on an error).
    pub completed: bool,
}

/// One tactile contact as sensed by the skin: one per link and step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ContactRecord {
    /// Index into the robot's link list.
    pub link: usize,
    /// Link (MuJoCo body) name.
    pub link_name: String,
    /// Contact position in the world frame (m).
    #[serde(deserialize_with = "lenient")]
    pub pos: [f64; 3],
    /// Unit normal pointing from the link into the environment (the direction along which
    /// the link presses).
    #[serde(deserialize_with = "lenient")]
    pub normal: [f64; 3],
    /// Normal force (N); for signal-only sensors, the sensor's signal.
    #[serde(deserialize_with = "lenient")]
    pub force: f64,
    /// Whether the link hosts a desired contact point (contact in C∩D rather than C\D).
    pub desired: bool,
}

/// A desired contact point not yet in contact (j ∈ D\C) with its impedance reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesiredPointRecord {
    /// Index into the robot's link list.
    pub link: usize,
    /// Current position p^j (m).
    #[serde(deserialize_with = "lenient")]
    pub pos: [f64; 3],
    /// Reference position p_r^j (m).
    #[serde(deserialize_with = "lenient")]
    pub reference: [f64; 3],
    /// Desired velocity v^j (m/s).
    #[serde(deserialize_with = "lenient")]
    pub velocity: [f64; 3],
}

/// Everything that happened in one control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct StepFrame {
    /// Step index from the start of the run.
    pub step: u64,
    /// Time (s).
    #[serde(deserialize_with = "lenient")]
    pub t: f64,
    /// Joint positions (rad).
    #[serde(deserialize_with = "lenient")]
    pub q: Vec<f64>,
    /// Joint velocities (rad/s).
    #[serde(deserialize_with = "lenient")]
    pub qd: Vec<f64>,
    /// Commanded joint torques (N·m), including gravity and Coriolis compensation.
    #[serde(deserialize_with = "lenient")]
    pub tau: Vec<f64>,
    /// τ_c, contact force task (Eq. 14).
    #[serde(deserialize_with = "lenient")]
    pub tau_c: Vec<f64>,
    /// τ_d, desired-contact impedance (Eq. 15).
    #[serde(deserialize_with = "lenient")]
    pub tau_d: Vec<f64>,
    /// τ_r, rest-posture PD for the joints in K.
    #[serde(deserialize_with = "lenient")]
    pub tau_r: Vec<f64>,
    /// τ_e, exploration task (Appendix A).
    #[serde(deserialize_with = "lenient")]
    pub tau_e: Vec<f64>,
    /// N_τ0 τ_0: the lower-priority torques after the null-space projection.
    #[serde(deserialize_with = "lenient")]
    pub tau_null: Vec<f64>,
    /// Joint-limit avoidance torques (top priority).
    #[serde(deserialize_with = "lenient")]
    pub tau_limits: Vec<f64>,
    /// Gravity and Coriolis compensation.
    #[serde(deserialize_with = "lenient")]
    pub tau_bias: Vec<f64>,
    /// Tactile contacts.
    pub contacts: Vec<ContactRecord>,
    /// Link indices in C∩D (desired links in contact).
    pub c_and_d: Vec<usize>,
    /// Link indices in C\D (undesired contacts).
    pub c_minus_d: Vec<usize>,
    /// Link indices in D\C (desired links not in contact).
    pub d_minus_c: Vec<usize>,
    /// Link indices of the undesired contacts that Algorithm 1 put into J_τ0.
    pub blocking: Vec<usize>,
    /// Joint indices in K (Eq. 13).
    pub k: Vec<usize>,
    /// Desired points in D\C.
    pub desired_points: Vec<DesiredPointRecord>,
    /// End-effector position (m).
    #[serde(deserialize_with = "lenient")]
    pub ee_pos: [f64; 3],
    /// End-effector orientation (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub ee_quat: [f64; 4],
    /// Exploration reference position p_r (m).
    #[serde(deserialize_with = "lenient")]
    pub ee_ref_pos: [f64; 3],
    /// Exploration reference orientation R_r (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub ee_ref_quat: [f64; 4],
    /// Median contact normal n_m (zero when unknown).
    #[serde(deserialize_with = "lenient")]
    pub median_normal: [f64; 3],
    /// Index of the exploration waypoint being tracked.
    pub waypoint: usize,
    /// Phase name of the higher-level controller (`approach`, `explore`, ...).
    pub phase: String,
    /// Object position in the world (m).
    #[serde(deserialize_with = "lenient")]
    pub object_pos: [f64; 3],
    /// Object orientation (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub object_quat: [f64; 4],
    /// What the safety guard did this step; absent when it passed the controller's torque
    /// unchanged from fresh data (always present in a robot run, whose guard inputs a replay
    /// needs). `tau` is the command that was sent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guard: Option<GuardRecord>,
}

impl StepFrame {
    /// Empties the controller's derived quantities, which a log may carry on some steps
    /// only ([`crate::scenario::LogOptions::derived_every`]): the seven τ parts and the
    /// desired points. They are recomputed exactly from the step's inputs by a replay. The
    /// vectors keep their storage.
    pub fn clear_derived(&mut self) {
        for v in [
            &mut self.tau_c,
            &mut self.tau_d,
            &mut self.tau_r,
            &mut self.tau_e,
            &mut self.tau_null,
            &mut self.tau_limits,
            &mut self.tau_bias,
        ] {
            v.clear();
        }
        self.desired_points.clear();
    }

    /// Whether the frame carries the derived quantities ([`Self::clear_derived`]): a
    /// step with joints has a τ_bias.
    pub fn has_derived(&self) -> bool {
        !self.tau_bias.is_empty() || self.q.is_empty()
    }
}

/// The safety guard's part of a step (see [`crate::safety`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct GuardRecord {
    /// State after the step: `starting`, `running`, `holding` or `faulted`.
    pub state: String,
    /// What the guard did, and why (`torque_clamp`, `stale_sensor`, ...).
    pub interventions: Vec<String>,
    /// Age of the oldest sensor data the step used (s).
    #[serde(deserialize_with = "lenient")]
    pub sensor_age: f64,
    /// Whether the previous cycle missed its deadline.
    pub deadline_missed: bool,
    /// The controller's torque before the guard (N·m); empty when equal to `tau`.
    #[serde(default, deserialize_with = "lenient")]
    pub tau_controller: Vec<f64>,
}

/// One step of a replay through a (possibly changed) controller, on
/// [`super::topic::REPLAY`]: the logged and the replayed torques side by side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ReplayFrame {
    /// Step index.
    pub step: u64,
    /// Time (s).
    #[serde(deserialize_with = "lenient")]
    pub t: f64,
    /// Torques of the original log (N·m).
    #[serde(deserialize_with = "lenient")]
    pub tau_logged: Vec<f64>,
    /// Torques the replayed controller commanded (N·m).
    #[serde(deserialize_with = "lenient")]
    pub tau_replayed: Vec<f64>,
    /// `tau_replayed − tau_logged` (N·m).
    #[serde(deserialize_with = "lenient")]
    pub tau_diff: Vec<f64>,
}

/// The fields of a step record that the grasp metrics read (time, phase, contacts and
/// the object's pose), decoded without the joint-space vectors.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
pub struct StepContacts {
    /// Step index from the start of the run.
    pub step: u64,
    /// Time (s).
    #[serde(deserialize_with = "lenient")]
    pub t: f64,
    /// Tactile contacts.
    pub contacts: Vec<ContactRecord>,
    /// Phase name.
    #[serde(default)]
    pub phase: String,
    /// Object position (m).
    #[serde(default, deserialize_with = "lenient")]
    pub object_pos: [f64; 3],
    /// Object orientation (w, x, y, z).
    #[serde(default = "identity_quat", deserialize_with = "lenient")]
    pub object_quat: [f64; 4],
    /// The safety guard's record, when the step has one.
    #[serde(default)]
    pub guard: Option<GuardRecord>,
}

/// The fields of a step record that [`crate::metrics::summarize_log`] reads: each
/// contact's force and desired flag, and the guard's record. Decoding it skips everything
/// else, the contacts' names and positions too.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
pub struct StepForces {
    /// Step index from the start of the run.
    pub step: u64,
    /// Tactile contacts.
    pub contacts: Vec<ContactForce>,
    /// The safety guard's record, when the step has one.
    #[serde(default)]
    pub guard: Option<GuardRecord>,
}

/// A contact's force and desired flag ([`StepForces`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
pub struct ContactForce {
    /// Index into the robot's link list.
    #[serde(default)]
    pub link: usize,
    /// Normal force (N).
    #[serde(deserialize_with = "lenient")]
    pub force: f64,
    /// Whether the link hosts a desired contact point.
    pub desired: bool,
}

/// The part of a [`StepFrame`] that a replay reads: the controller's measured inputs and
/// the logged torques, with the poses for a replay log. Decoding this view skips the other
/// fields (τ parts, sets, references), about twice as fast as a whole [`StepFrame`]. Fields
/// other than `step`, `t`, `q`, `qd`, `tau` and `contacts` may be absent (a hardware
/// bridge need not write them).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
pub struct StepInputs {
    /// Step index from the start of the run.
    pub step: u64,
    /// Time (s).
    #[serde(deserialize_with = "lenient")]
    pub t: f64,
    /// Joint positions (rad).
    #[serde(deserialize_with = "lenient")]
    pub q: Vec<f64>,
    /// Joint velocities (rad/s).
    #[serde(deserialize_with = "lenient")]
    pub qd: Vec<f64>,
    /// Commanded joint torques (N·m).
    #[serde(deserialize_with = "lenient")]
    pub tau: Vec<f64>,
    /// Tactile contacts.
    pub contacts: Vec<ContactRecord>,
    /// Phase name.
    #[serde(default)]
    pub phase: String,
    /// Object position (m).
    #[serde(default, deserialize_with = "lenient")]
    pub object_pos: [f64; 3],
    /// Object orientation (w, x, y, z).
    #[serde(default = "identity_quat", deserialize_with = "lenient")]
    pub object_quat: [f64; 4],
    /// End-effector position (m).
    #[serde(default, deserialize_with = "lenient")]
    pub ee_pos: [f64; 3],
    /// End-effector orientation (w, x, y, z).
    #[serde(default = "identity_quat", deserialize_with = "lenient")]
    pub ee_quat: [f64; 4],
    /// The safety guard's inputs and actions, when the step records them.
    #[serde(default)]
    pub guard: Option<GuardRecord>,
}

fn identity_quat() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// Per-step dynamics for offline verification of the null-space property (`--log-dynamics`).
/// Matrices are row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DynamicsFrame {
    /// Step index.
    pub step: u64,
    /// Time (s).
    #[serde(deserialize_with = "lenient")]
    pub t: f64,
    /// Number of dofs N.
    pub n: usize,
    /// Joint-space inertia matrix M (N×N).
    #[serde(deserialize_with = "lenient")]
    pub mass: Vec<f64>,
    /// Contact Jacobians n_iᵀ J^i of the desired contacts C∩D (rows of length N).
    #[serde(deserialize_with = "lenient")]
    pub j_c_and_d: Vec<Vec<f64>>,
    /// Contact Jacobians of the undesired contacts C\D.
    #[serde(deserialize_with = "lenient")]
    pub j_c_minus_d: Vec<Vec<f64>>,
    /// τ_0 = τ_d + τ_r + τ_e before projection.
    #[serde(deserialize_with = "lenient")]
    pub tau0: Vec<f64>,
    /// N_τ0 τ_0.
    #[serde(deserialize_with = "lenient")]
    pub n_tau0: Vec<f64>,
}

/// A primitive shape for the 3D scene, in its body's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenePrimitive {
    /// `box`, `sphere`, `capsule`, `cylinder` or `mesh`.
    pub kind: String,
    /// Position in the body frame (m).
    #[serde(deserialize_with = "lenient")]
    pub pos: [f64; 3],
    /// Orientation in the body frame (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub quat: [f64; 4],
    /// Full extents for boxes (x, y, z); for spheres (d, d, d); for capsules and cylinders
    /// (d, d, length between the cap centres / total length).
    #[serde(deserialize_with = "lenient")]
    pub size: [f64; 3],
    /// RGBA colour in 0..1.
    #[serde(deserialize_with = "lenient")]
    pub rgba: [f64; 4],
    /// Triangle list (world-free, in the body frame) for `mesh`.
    #[serde(deserialize_with = "lenient")]
    pub triangles: Vec<[f64; 3]>,
}

/// A body of the scene: a frame name (the body name) and the shapes fixed to it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneBody {
    /// Body (= frame) name.
    pub name: String,
    /// Shapes fixed to the body.
    pub primitives: Vec<ScenePrimitive>,
}

/// Pose of one body in the world at one instant, for the frame-transform channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyPose {
    /// Body (= frame) name.
    pub name: String,
    /// Position (m).
    #[serde(deserialize_with = "lenient")]
    pub pos: [f64; 3],
    /// Orientation (w, x, y, z).
    #[serde(deserialize_with = "lenient")]
    pub quat: [f64; 4],
}
