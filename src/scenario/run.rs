//! The run loop: sets a scenario up, steps sim and controller at 1 kHz and logs every step.
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Instant;

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::exp2::{CupDriver, CupPlan};
use super::exp4::GraspPlan;
use super::policy::{CupPolicy, GraspHand, GraspPolicy, HandPolicy, Policy};
use super::{exp1, exp2, exp3, exp4, step_frame_into, Method, RunConfig};
use crate::control::{
    ArmTask, ControlError, ControlInput, ControlOutput, Controller, DesiredMotion, Enclose,
    EncloseMode, Opposition, Structure, SubChain,
};
use crate::error_chain::error_chain;
use crate::live::{LiveTap, Pacer};
use crate::log::foxglove::LogLevel;
use crate::log::{LogError, LogWriter, RunFooter, RunHeader, WriterOptions};
use crate::metrics::{Summary, SummaryBuilder};
use crate::model::{HandKind, LinkPart, ModelError, World};
use crate::safety::{Guard, GuardInput, GuardState, GuardStep, Intervention, JointLimits};
use crate::sim::{spring_wrench, Sim, SimError, WARNING_NAMES};

/// Deepest overlap of robot and object allowed when a grasp starts (m).
const START_OVERLAP_TOLERANCE: f64 = 0.001;

/// The built-in scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Scenario {
    /// Exp 1: exploration of the `spheres` shape.
    Exp1,
    /// Exp 2: the inside of a cup, arm position-controlled.
    Exp2,
    /// Exp 3: exploration of `create` and `mailbox` with `hand1` and `hand2`.
    Exp3,
    /// Exp 4a: grasping an object held by a spring, in one of five configurations.
    Exp4a,
    /// Exp 4b: grasping, then perturbing the held object four times.
    Exp4b,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 5] = [
        Scenario::Exp1,
        Scenario::Exp2,
        Scenario::Exp3,
        Scenario::Exp4a,
        Scenario::Exp4b,
    ];

    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Exp1 => "exp1",
            Scenario::Exp2 => "exp2",
            Scenario::Exp3 => "exp3",
            Scenario::Exp4a => "exp4a",
            Scenario::Exp4b => "exp4b",
        }
    }

    /// The object used when none is given.
    pub fn default_object(self) -> &'static str {
        match self {
            Scenario::Exp1 => "spheres",
            Scenario::Exp2 => "cup1",
            Scenario::Exp3 => "create",
            Scenario::Exp4a | Scenario::Exp4b => "cylinder",
        }
    }

    /// Whether a user mesh object (`object_mesh`) can replace the scenario's object: the
    /// explorations Exp 1 and Exp 3 (Exp 2's cup schedule and Exp 4's grasp plans are built
    /// for their objects).
    pub fn takes_mesh_object(self) -> bool {
        matches!(self, Scenario::Exp1 | Scenario::Exp3)
    }

    /// The hand controllers the scenario accepts.
    pub fn methods(self) -> &'static [Method] {
        match self {
            Scenario::Exp1 | Scenario::Exp3 => &[Method::Active],
            Scenario::Exp2 => &Method::EXP2,
            Scenario::Exp4a | Scenario::Exp4b => &Method::EXP4,
        }
    }
}

impl FromStr for Scenario {
    type Err = RunError;
    fn from_str(s: &str) -> Result<Self, RunError> {
        Scenario::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| RunError::UnknownScenario(s.to_string()))
    }
}

/// A scenario instance: the world, the start pose, the arm task and the desired links.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The world.
    pub world: World,
    /// End-effector start position.
    pub start_pos: Vector3<f64>,
    /// End-effector start orientation.
    pub start_rot: Matrix3<f64>,
    /// The arm task.
    pub task: ArmTask,
    /// The set D of desired links.
    pub desired: Vec<usize>,
}

/// The serialisable form of a [`Setup`]'s task, stored in the log header.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskRecord {
    /// `explore` or `none`.
    pub arm_task: String,
    /// The set D (link indices).
    pub desired_links: Vec<usize>,
    /// Approach target (m).
    pub approach_target: [f64; 3],
    /// Waypoints p_f (m).
    pub waypoints: Vec<[f64; 3]>,
    /// End-effector start position (m).
    pub start_pos: [f64; 3],
    /// End-effector start orientation, row-major.
    pub start_rot: [f64; 9],
}

impl TaskRecord {
    /// As JSON text.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: task record serialises"
    )]
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("task record serialises")
    }
}

impl TaskRecord {
    /// Parses the header's `task_json`.
    pub fn from_json(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| format!("task_json: {e}"))
    }

    /// The arm task this record describes.
    pub fn arm_task(&self) -> Result<ArmTask, String> {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        match self.arm_task.as_str() {
            "explore" => Ok(ArmTask::Explore(crate::control::ExploreTask {
                approach_target: v(&self.approach_target),
                waypoints: self.waypoints.iter().map(v).collect(),
            })),
            "none" => Ok(ArmTask::None),
            other => Err(format!(
                "unknown arm task '{other}' (expected explore or none)"
            )),
        }
    }

    /// The end-effector start orientation.
    pub fn start_rot(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.start_rot)
    }
}

impl Setup {
    /// The task in serialisable form.
    pub fn task_record(&self) -> TaskRecord {
        let v3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
        let (arm_task, approach_target, waypoints) = match &self.task {
            ArmTask::Explore(t) => (
                "explore",
                v3(&t.approach_target),
                t.waypoints.iter().map(v3).collect(),
            ),
            ArmTask::None => ("none", [0.0; 3], Vec::new()),
        };
        let r = &self.start_rot;
        TaskRecord {
            arm_task: arm_task.to_string(),
            desired_links: self.desired.clone(),
            approach_target,
            waypoints,
            start_pos: v3(&self.start_pos),
            start_rot: [
                r[(0, 0)],
                r[(0, 1)],
                r[(0, 2)],
                r[(1, 0)],
                r[(1, 1)],
                r[(1, 2)],
                r[(2, 0)],
                r[(2, 1)],
                r[(2, 2)],
            ],
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// Scenario.
    pub scenario: Scenario,
    /// Seed of the scenario's randomness.
    pub seed: u64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Hand variant.
    pub hand: HandKind,
    /// Object (None: the scenario's default).
    pub object: Option<String>,
    /// Hand controller.
    pub method: Method,
    /// Configuration.
    pub config: RunConfig,
    /// Output MCAP file.
    pub out: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Control steps run.
    pub steps: u64,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Wall-clock time of the loop (s).
    pub wall_time: f64,
    /// MuJoCo warnings raised.
    pub warnings: u64,
    /// The run's summary (the same figures `palpate summary` computes from the log).
    pub summary: Summary,
    /// Where the loop's wall time went.
    pub profile: RunProfile,
    /// Contacts per step counted as the simulator's contact entries with a positive
    /// normal force (the authors' count), over the logged steps.
    pub contact_entries: crate::metrics::Stats,
    /// Contacts per step counted as links with any positive force (no threshold).
    pub links_any_force: crate::metrics::Stats,
}

/// Wall time (s) of each part of a run's loop, summed over its steps: what bounds the
/// real-time factor. Measured around the parts, never fed to the controller or the log.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunProfile {
    /// MuJoCo's `mj_step1` and `mj_step2`: the physics, contacts included.
    pub physics: f64,
    /// Reading the tactile skin from the simulator's contacts.
    pub skin: f64,
    /// The controller's input from the model: kinematics, Jacobians, M, bias.
    pub model: f64,
    /// The controller (and the safety guard).
    pub controller: f64,
    /// Building the step's records (and the running summary) and handing them to the log
    /// writer, whose encoding and compression run on its own thread.
    pub log: f64,
}

impl RunProfile {
    /// Adds the time since `*mark` to `*part` and moves the mark on.
    fn lap(part: &mut f64, mark: &mut Instant) {
        let now = Instant::now();
        *part += (now - *mark).as_secs_f64();
        *mark = now;
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Unknown scenario name.
    #[error("unknown scenario '{0}' (expected one of: exp1, exp2, exp3, exp4a, exp4b)")]
    UnknownScenario(String),
    /// Model error.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Simulation error.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Controller error, with the time it happened.
    #[error("controller failed at t = {t:.3} s: {source}")]
    Control {
        /// Simulation time.
        t: f64,
        /// The error.
        source: ControlError,
    },
    /// Logging error.
    #[error(transparent)]
    Log(#[from] LogError),
    /// Invalid request.
    #[error("invalid run request: {0}")]
    Invalid(String),
    /// The run went wrong: the guard latched, or its physics became implausible.
    #[error(transparent)]
    Failed(Box<super::verdict::FailedRun>),
}

/// The `foxglove.Log` messages of a run: phase changes and new simulator warnings.
///
/// A phase is reported once it has lasted [`PHASE_HOLD_S`]: Exp 1 flickers between
/// `explore` and `recover` for a step or two at a time, which the step channel records and
/// a person reading the log does not need.
pub(crate) struct RunEvents {
    /// The phase last reported, and one that has not lasted long enough yet (since when).
    phase: Option<String>,
    pending: Option<(String, f64)>,
    /// Warnings per kind, and their total (checked every step without allocating).
    warnings: Vec<u64>,
    total: u64,
    /// The guard's state last reported, and the interventions reported so far.
    guard_state: GuardState,
    guard_seen: Intervention,
}

/// How long a new phase must last before it is reported on the log channel (s).
const PHASE_HOLD_S: f64 = 0.05;

impl RunEvents {
    pub(crate) fn new(sim: &Sim) -> Self {
        RunEvents {
            phase: None,
            pending: None,
            warnings: sim.warning_counts(),
            total: sim.warnings(),
            guard_state: GuardState::Starting,
            guard_seen: Intervention::empty(),
        }
    }

    /// Reports a change of the guard's state with its reasons, and each kind of
    /// intervention the first time it happens (every one is in the step's guard record).
    pub(crate) fn guard(
        &mut self,
        writer: &mut LogWriter,
        t: f64,
        step: &GuardStep,
    ) -> Result<(), LogError> {
        if step.state != self.guard_state {
            let level = match step.state {
                GuardState::Faulted => LogLevel::Error,
                GuardState::Holding => LogLevel::Warning,
                _ => LogLevel::Info,
            };
            let why = step.interventions.names().join(", ");
            let message = if why.is_empty() {
                format!(
                    "guard: {} -> {}",
                    self.guard_state.name(),
                    step.state.name()
                )
            } else {
                format!(
                    "guard: {} -> {} ({why})",
                    self.guard_state.name(),
                    step.state.name()
                )
            };
            self.guard_state = step.state;
            writer.write_log(t, level, "palpate.safety", message)?;
        }
        let new = step.interventions - self.guard_seen - Intervention::START_GATING;
        if !new.is_empty() {
            self.guard_seen |= new;
            writer.write_log(
                t,
                LogLevel::Warning,
                "palpate.safety",
                format!("guard intervened: {}", new.names().join(", ")),
            )?;
        }
        Ok(())
    }

    pub(crate) fn phase(
        &mut self,
        writer: &mut LogWriter,
        t: f64,
        phase: &str,
    ) -> Result<(), LogError> {
        let Some(old) = &self.phase else {
            self.phase = Some(phase.to_string());
            let message = if phase.is_empty() {
                "run started".to_string()
            } else {
                format!("run started in phase {phase}")
            };
            return writer.write_log(t, LogLevel::Info, "palpate.run", message);
        };
        if old == phase {
            self.pending = None;
            return Ok(());
        }
        match &self.pending {
            Some((p, since)) if p == phase => {
                if t - since + 1e-9 >= PHASE_HOLD_S {
                    let message = format!("phase {old} -> {phase} (at t = {since:.3} s)");
                    self.phase = Some(phase.to_string());
                    self.pending = None;
                    writer.write_log(t, LogLevel::Info, "palpate.run", message)?;
                }
            }
            _ => self.pending = Some((phase.to_string(), t)),
        }
        Ok(())
    }

    pub(crate) fn warnings(
        &mut self,
        writer: &mut LogWriter,
        t: f64,
        sim: &Sim,
    ) -> Result<(), LogError> {
        if sim.warnings() == self.total {
            return Ok(());
        }
        self.total = sim.warnings();
        let now = sim.warning_counts();
        for (k, (&n, &before)) in now.iter().zip(&self.warnings).enumerate() {
            if n > before {
                let kind = WARNING_NAMES.get(k).copied().unwrap_or("unknown warning");
                writer.write_log(
                    t,
                    LogLevel::Warning,
                    "palpate.sim",
                    format!("MuJoCo warning: {kind} ({n} so far)"),
                )?;
            }
        }
        self.warnings = now;
        Ok(())
    }
}

/// What a scenario needs besides its [`Setup`]: Exp 2's cup geometry or Exp 4's grasp.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// Exp 2.
    Cup(Box<CupPlan>),
    /// Exp 4a/4b.
    Grasp(Box<GraspPlan>),
}

impl Plan {
    /// The grasp plan, if any.
    pub fn grasp(&self) -> Option<&GraspPlan> {
        match self {
            Plan::Grasp(g) => Some(g),
            Plan::Cup(_) => None,
        }
    }
}

/// Builds the scenario's setup (and, for Exp 2 and 4, its plan).
pub fn setup(req: &RunRequest) -> Result<(Setup, Option<Plan>), RunError> {
    let mut rng = ChaCha8Rng::seed_from_u64(req.seed);
    let object = req
        .object
        .clone()
        .unwrap_or_else(|| req.scenario.default_object().to_string());
    if !req.scenario.methods().contains(&req.method) {
        let names: Vec<&str> = req.scenario.methods().iter().map(|m| m.name()).collect();
        return Err(RunError::Invalid(format!(
            "controller '{}' is not defined for {} (it accepts: {})",
            req.method,
            req.scenario.name(),
            names.join(", ")
        )));
    }
    if let Some(m) = &req.config.object_mesh {
        if !req.scenario.takes_mesh_object() {
            return Err(RunError::Invalid(format!(
                "a mesh object (object_mesh, --object-mesh) is explored by exp1 and exp3, not {}",
                req.scenario.name()
            )));
        }
        // A replay names the mesh object; a run may name the built-in object it replaces.
        if object.starts_with(crate::model::mesh_object::MESH_OBJECT_PREFIX) && object != m.name() {
            return Err(RunError::Invalid(format!(
                "the request names object '{object}' but its object_mesh is '{}'",
                m.name()
            )));
        }
    }
    match req.scenario {
        Scenario::Exp1 => {
            if object != "spheres" && req.config.object_mesh.is_none() {
                return Err(RunError::Invalid(format!(
                    "exp1 explores 'spheres', not '{object}'"
                )));
            }
            let mut s = exp1::setup(req.hand, &req.config, &mut rng)?;
            super::clearance::clear_mesh_start(&mut s, &req.config)?;
            Ok((s, None))
        }
        Scenario::Exp2 => {
            let (s, plan) = exp2::setup(req.hand, &object, &req.config, &mut rng)?;
            Ok((s, Some(Plan::Cup(Box::new(plan)))))
        }
        Scenario::Exp3 => {
            // A mesh object takes the place (and the placement) of `create`.
            let placed = match req.config.object_mesh {
                Some(_) => exp3::OBJECTS[0],
                None => object.as_str(),
            };
            let mut s = exp3::setup(req.hand, placed, &req.config, &mut rng)?;
            super::clearance::clear_mesh_start(&mut s, &req.config)?;
            Ok((s, None))
        }
        Scenario::Exp4a | Scenario::Exp4b => {
            let perturb = req.scenario == Scenario::Exp4b;
            let (s, plan) = exp4::setup(req.hand, &object, &req.config.exp4, perturb, &mut rng)?;
            Ok((s, Some(Plan::Grasp(Box::new(plan)))))
        }
    }
}

/// Builds the policy of a run from its setup, with the controller options and Exp 2 gains
/// of `config`. `sim` must hold the start posture `start_q` (its kinematics place the cup
/// driver); a replay calls this with the first logged state, so it builds the same policy.
/// The cup plan's options are replaced by `config.exp2` (the same in a live run).
pub fn build_policy(
    method: Method,
    config: &RunConfig,
    setup: &Setup,
    plan: Option<&Plan>,
    sim: &mut Sim,
    start_q: &[f64],
) -> Result<Policy, RunError> {
    let robot = &setup.world.robot;
    let options = config.controller();
    let control_err = |source| RunError::Control { t: 0.0, source };
    let policy = match plan {
        None => Policy::Whole(Box::new(
            Controller::new(Structure::new(robot), options, setup.task.clone())
                .map_err(control_err)?,
        )),
        Some(Plan::Grasp(plan)) => {
            let sub = SubChain::hand(robot);
            let hand = match method {
                Method::Active => {
                    let side_b = plan
                        .thumb_links
                        .iter()
                        .filter_map(|&l| sub.sub_link(l))
                        .collect();
                    let sub_of = |l: usize| {
                        sub.sub_link(l).ok_or_else(|| {
                            RunError::Invalid(format!("link {l} is not on the hand"))
                        })
                    };
                    let motion = DesiredMotion::Oppose(Opposition {
                        dominant_a: sub_of(plan.dominant.0)?,
                        dominant_b: sub_of(plan.dominant.1)?,
                        side_b,
                        speed: config.exp4.speed,
                    });
                    let ctrl = Controller::new(Structure::new(sub.spec()), options, ArmTask::None)
                        .map_err(control_err)?
                        .with_motion(motion);
                    GraspHand::Active(Box::new(ctrl), sub)
                }
                Method::Enclose1 | Method::Enclose2 => {
                    let mode = if method == Method::Enclose1 {
                        EncloseMode::Sequential
                    } else {
                        EncloseMode::Simultaneous
                    };
                    GraspHand::Enclose(Enclose::new(robot, mode, config.exp4.enclose.clone()))
                }
                other => {
                    return Err(RunError::Invalid(format!(
                        "controller '{other}' is not defined for grasping"
                    )))
                }
            };
            // The timeline and hand pose from the setup; the gains from `config`.
            let plan = GraspPlan {
                opts: config.exp4.clone(),
                ..(**plan).clone()
            };
            Policy::Grasp(Box::new(GraspPolicy {
                plan,
                hand,
                structure: Structure::new(robot),
                posture: start_q[..robot.n_arm].to_vec(),
            }))
        }
        Some(Plan::Cup(plan)) => {
            // The gains and speeds come from `config` (a replay may change them); the cup's
            // geometry from the setup.
            let plan = CupPlan {
                opts: config.exp2.clone(),
                ..(**plan).clone()
            };
            // The fingertips' drop below the end-effector at the start posture.
            let tips: Vec<usize> = (0..robot.links.len())
                .filter(|&l| matches!(robot.links[l].part, LinkPart::Finger { segment: 3, .. }))
                .collect();
            let kin = sim.control_input(&[], &tips);
            let lowest = tips
                .iter()
                .filter_map(|&l| kin.points[l].as_ref().map(|p| p.pos.z))
                .fold(f64::INFINITY, f64::min);
            let tip_drop = (kin.ee.pos.z - lowest).max(0.0) + 0.012;
            let driver = CupDriver::new(plan.clone(), robot, kin.ee.pos, setup.start_rot, tip_drop);
            let hand = match method {
                Method::Active => {
                    let sub = SubChain::hand(robot);
                    let ctrl = Controller::new(Structure::new(sub.spec()), options, ArmTask::None)
                        .map_err(control_err)?;
                    HandPolicy::Active(Box::new(ctrl), sub)
                }
                Method::LowCompliance => HandPolicy::Pd {
                    kp: plan.opts.low_compliance[0],
                    kd: plan.opts.low_compliance[1],
                },
                Method::HighCompliance => HandPolicy::Pd {
                    kp: plan.opts.high_compliance[0],
                    kd: plan.opts.high_compliance[1],
                },
                other => {
                    return Err(RunError::Invalid(format!(
                        "controller '{other}' is not defined for exp2"
                    )))
                }
            };
            Policy::Cup(Box::new(CupPolicy {
                driver,
                hand,
                structure: Structure::new(robot),
                arm: plan.opts.arm.clone(),
                posture: start_q[..robot.n_arm].to_vec(),
            }))
        }
    };
    Ok(policy)
}

/// The simulation of a scenario's world at its start: the skin seeded with `seed`, the hand
/// at its rest posture and the arm where inverse kinematics puts the end-effector at the
/// setup's start pose. Returns the start posture too.
pub fn start_sim(
    setup: &Setup,
    config: &RunConfig,
    seed: u64,
) -> Result<(Sim, Vec<f64>), RunError> {
    let robot = setup.world.robot.clone();
    let model = setup.world.load()?;
    let mut sim = Sim::new(model, robot.clone(), config.skin.clone())?;
    sim.seed_skin(seed);
    let q0: Vec<f64> = robot.joints.iter().map(|j| j.initial).collect();
    let ik = sim.solve_ik(&q0, &setup.start_pos, &setup.start_rot, 300)?;
    if !(ik.pos_error <= 0.01) {
        return Err(RunError::Invalid(format!(
            "start pose unreachable (IK error {:.1} mm)",
            ik.pos_error * 1e3
        )));
    }
    Ok((sim, ik.q))
}

/// How a run is watched while it happens: a live server its log is streamed to, and a pace.
/// Neither changes what is logged.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Watch {
    /// Stream the log to this live server as it is written.
    pub live: Option<LiveTap>,
    /// Hold simulated time to this multiple of wall-clock time (1: real time); `None`: as
    /// fast as possible.
    pub pace: Option<f64>,
    /// Before the first step, wait up to this long for a live client to subscribe to the
    /// step channel (with [`Self::live`] only).
    pub wait_for_client: Option<std::time::Duration>,
}

/// Runs a scenario to completion, writing its log.
pub fn run(req: &RunRequest) -> Result<RunResult, RunError> {
    run_watched(req, &Watch::default())
}

/// [`run`], streamed live and paced as `watch` says.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: robot spec serialises"
)]
pub fn run_watched(req: &RunRequest, watch: &Watch) -> Result<RunResult, RunError> {
    if !(req.duration > 0.0) || !req.duration.is_finite() {
        return Err(RunError::Invalid(format!(
            "duration must be a positive number of seconds, got {}",
            req.duration
        )));
    }
    let (setup, plan) = setup(req)?;
    let robot = setup.world.robot.clone();
    let (mut sim, start_q) = start_sim(&setup, &req.config, req.seed)?;
    let dt = sim.model().opt().timestep;
    // A grasp starts from an open hand around the object: an object that already overlaps
    // the preshape would be thrown out by the contact solver with kilonewtons.
    if plan.as_ref().and_then(Plan::grasp).is_some() {
        if let Some((link, depth)) = sim.deepest_penetration() {
            if depth > START_OVERLAP_TOLERANCE {
                return Err(RunError::Invalid(format!(
                    "the object '{}' overlaps the hand's preshape at the start ({} is {:.1} mm \
                     inside it); {} grasps {} (or change exp4.object_offset)",
                    setup.world.object.name,
                    robot.links[link].name,
                    depth * 1e3,
                    req.scenario.name(),
                    exp4::OBJECTS.join(", ")
                )));
            }
        }
    }

    let mut policy = build_policy(
        req.method,
        &req.config,
        &setup,
        plan.as_ref(),
        &mut sim,
        &start_q,
    )?;
    let grasp = plan.as_ref().and_then(Plan::grasp);
    let gravity = sim.gravity();

    let header = RunHeader {
        program: "palpate".into(),
        version: crate::VERSION.into(),
        scenario: req.scenario.name().into(),
        controller: req.method.name().into(),
        hand: req.hand.name().into(),
        object: setup.world.object.name.clone(),
        seed: req.seed,
        dt,
        duration: req.duration,
        options_toml: req.config.to_toml(),
        robot_json: serde_json::to_string(&robot).expect("robot spec serialises"),
        model_xml: setup.world.xml.clone(),
        task_json: setup.task_record().to_json(),
        object_pos: setup.world.object_pos,
        object_quat: setup.world.object_quat,
    };
    let mut writer = LogWriter::create(
        &req.out,
        &header,
        &sim.scene_bodies(),
        WriterOptions {
            compression_level: req.config.log.compression_level,
            live: watch.live.as_ref().map(LiveTap::tee),
            ..WriterOptions::default()
        },
    )?;
    if let (Some(tap), Some(timeout)) = (&watch.live, watch.wait_for_client) {
        tap.wait_for_subscriber(crate::log::topic::STEP, timeout);
    }
    let pacer = match watch.pace {
        None => None,
        Some(x) => Some(Pacer::new(x).ok_or_else(|| {
            RunError::Invalid(format!("pace must be a positive number, got {x}"))
        })?),
    };

    let steps = (req.duration / dt).round() as u64;
    let viz_every = ((1.0 / req.config.log.viz_rate_hz) / dt).round().max(1.0) as u64;
    let bar = crate::progress::bar(
        req.progress,
        steps,
        "steps",
        format!("{} seed {}", req.scenario.name(), req.seed),
    );
    let mut summary = SummaryBuilder::new();
    let started = Instant::now();
    let mut done = 0u64;
    let mut outcome: Result<(), RunError> = Ok(());
    let mut events = RunEvents::new(&sim);
    let mut guard = Guard::new(req.config.safety.clone(), JointLimits::of_robot(&robot));
    let mut verdict = super::verdict::Verdict::new(&req.config.safety, &sim);
    // The controller's output and phase name, reused from step to step.
    let mut out = ControlOutput::default();
    let mut phase = String::new();
    // The controller's input too: its Jacobians and M are refilled in place.
    let mut input = ControlInput::default();
    let mut profile = RunProfile::default();
    let (mut entries, mut any_force) = (
        crate::metrics::Running::default(),
        crate::metrics::Running::default(),
    );
    let mut mark;
    for step in 0..steps {
        // What follows the physics (warnings, progress, pacing) belongs to no part.
        mark = Instant::now();
        let skin = sim.read_skin();
        verdict.observe(&sim);
        RunProfile::lap(&mut profile.skin, &mut mark);
        sim.step1();
        RunProfile::lap(&mut profile.physics, &mut mark);
        sim.control_input_into(&skin, &setup.desired, &mut input);
        RunProfile::lap(&mut profile.model, &mut mark);
        if let Err(source) = policy.step_into(&input, &mut out, &mut phase) {
            outcome = Err(RunError::Control { t: input.t, source });
            break;
        }
        let guard_in = GuardInput {
            t: input.t,
            q: input.q.as_slice(),
            qd: input.qd.as_slice(),
            bias: input.bias.as_slice(),
            tau: out.tau.as_slice(),
            sensor_age: 0.0,
            deadline_missed: false,
        };
        let guarded = guard.step(&guard_in);
        let guard_rec =
            super::record::guard_record(&guarded, guard_in.tau, 0.0, false, guard.command(), false);
        if let Err(e) = sim.apply(guard.command()) {
            outcome = Err(e.into());
            break;
        }
        RunProfile::lap(&mut profile.controller, &mut mark);
        // Exp 2 is over once the hand is back above the cup: the rest would only add idle
        // steps to the statistics.
        if policy.finished(input.t) {
            break;
        }
        // Exp 4: the object's spring pulls it to the schedule's reference.
        if let (Some(g), Some(state)) = (grasp, sim.object_state()) {
            let r = g.schedule.reference(input.t);
            let (f, m) = spring_wrench(&state, &r.pos, &r.rot, &g.body, &gravity, &g.opts.spring);
            sim.set_object_wrench(&f, &m);
        }
        let (n_entries, n_links) = sim.contact_census();
        entries.push(n_entries as f64);
        any_force.push(n_links as f64);
        let snap = sim.snapshot();
        let mut frame = writer.spare_step();
        step_frame_into(&mut frame, step, &robot, &input, &out, &snap);
        frame.phase.clone_from(&phase);
        frame.tau.copy_from_slice(guard.command());
        frame.guard = guard_rec;
        summary.push(&frame);
        events.phase(&mut writer, input.t, &frame.phase)?;
        events.guard(&mut writer, input.t, &guarded)?;
        if !req.config.log.logs_derived(step) {
            frame.clear_derived();
        }
        writer.write_step_boxed(frame)?;
        if req.config.log.log_dynamics {
            writer.write_dynamics(&policy.dynamics(step, &input, &out))?;
        }
        if step % viz_every == 0 {
            writer.write_poses(input.t, &sim.body_poses())?;
        }
        done = step + 1;
        if let Err(f) = verdict.check(step, input.t, &guard, &summary, &header) {
            outcome = Err(RunError::Failed(Box::new(f)));
            break;
        }
        RunProfile::lap(&mut profile.log, &mut mark);
        if let Err(e) = sim.step2() {
            outcome = Err(e.into());
            break;
        }
        RunProfile::lap(&mut profile.physics, &mut mark);
        events.warnings(&mut writer, input.t, &sim)?;
        if step % 100 == 0 {
            bar.set_position(step);
        }
        if let Some(p) = &pacer {
            p.wait(done as f64 * dt);
        }
    }
    if let Err(e) = &outcome {
        writer.write_log(
            done as f64 * dt,
            LogLevel::Error,
            "palpate.run",
            format!("the run stopped: {}", error_chain(e)),
        )?;
    }
    bar.finish_and_clear();
    let wall_time = started.elapsed().as_secs_f64();
    // The footer and the summary are written even when the run stopped on an error, so the
    // log says how far it got.
    writer.write_footer(&RunFooter {
        steps: done,
        sim_time_s: done as f64 * dt,
        wall_time_s: wall_time,
        warnings: sim.warnings(),
        completed: outcome.is_ok(),
    })?;
    writer.finish()?;
    outcome?;
    let result = RunResult {
        steps: done,
        sim_time: done as f64 * dt,
        wall_time,
        warnings: sim.warnings(),
        summary: summary.finish(&header, Some(wall_time), false),
        profile,
        contact_entries: entries.stats(),
        links_any_force: any_force.stats(),
    };
    Ok(result)
}
