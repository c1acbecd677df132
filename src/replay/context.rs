//! [`ReplayContext`]: everything a replay rebuilds from a log's header — the logged and the
//! changed configuration, the robot, the kinematics model and the scenario's setup — and the
//! policy it drives.
use std::str::FromStr;

use mujoco_rs::prelude::MjModel;

use super::ReplayError;
use crate::log::{RunHeader, StepInputs};
use crate::model::{HandKind, ModelError, RobotSpec, World};
use crate::scenario::Plan;
use crate::scenario::{
    build_policy, setup, Method, Policy, RunConfig, RunRequest, Scenario, Setup, TaskRecord,
};
use crate::sim::Sim;

/// What a log from another program version means for a replay, in the warning it gets.
pub const LOG_VERSION_NOTE: &str =
    "bit-identical replay is only expected for logs written by the same program version";

/// The replay's view of a log: configurations, robot, kinematics model and setup.
pub struct ReplayContext {
    /// The log's header.
    pub header: RunHeader,
    /// The scenario, when the log comes from one of palpate's (None: hardware or import).
    pub scenario: Option<Scenario>,
    /// The hand controller that produced the log.
    pub method: Method,
    /// The configuration stored in the log.
    pub logged_config: RunConfig,
    /// The configuration the replay runs with (the logged one with the changes applied).
    pub config: RunConfig,
    /// The robot as stored in the log.
    pub robot: RobotSpec,
    /// The scenario's setup: task and desired links.
    pub setup: Setup,
    /// Exp 2's cup plan or Exp 4's grasp plan.
    pub plan: Option<Plan>,
    /// The kinematics and dynamics model (MuJoCo, never stepped).
    pub sim: Sim,
    /// Things the user should know (other program version, rebuilt model, ...).
    pub warnings: Vec<String>,
}

fn header_err(msg: impl Into<String>) -> ReplayError {
    ReplayError::Header(msg.into())
}

impl ReplayContext {
    /// Rebuilds the context of the log with this header; `config` is the configuration to
    /// replay with (`None`: the logged one).
    ///
    /// The robot comes from `robot_json`, the kinematics from `model_xml` (when the log has
    /// none, as a hardware log, from palpate's model of the named hand: the robot's
    /// kinematics and dynamics do not depend on the object). For palpate's scenarios the
    /// setup is rebuilt from the seed and the logged options and checked against
    /// `task_json`; for other logs (`hardware`) the task is `task_json`'s.
    pub fn new(header: &RunHeader, config: Option<RunConfig>) -> Result<Self, ReplayError> {
        let mut warnings = Vec::new();
        if header.program != "palpate" || header.version != crate::VERSION {
            warnings.push(format!(
                "log written by {} {}, this is palpate {}: {LOG_VERSION_NOTE}",
                header.program,
                header.version,
                crate::VERSION
            ));
        }
        let logged_config = RunConfig::from_log_toml(&header.options_toml)?;
        let config = config.unwrap_or_else(|| logged_config.clone());
        let robot: RobotSpec = serde_json::from_str(&header.robot_json)
            .map_err(|e| header_err(format!("robot_json: {e}")))?;
        let method = Method::from_str(&header.controller)
            .map_err(|e| header_err(format!("controller: {e}")))?;
        let hand = HandKind::from_str(&header.hand).ok();
        if hand.is_some_and(|h| h != robot.hand) {
            return Err(header_err(format!(
                "hand '{}' does not match the robot of robot_json ('{}')",
                header.hand,
                robot.hand.name()
            )));
        }
        let scenario = Scenario::from_str(&header.scenario).ok();

        let (setup, plan) = match scenario {
            Some(sc) => {
                let hand = hand.ok_or_else(|| {
                    header_err(format!(
                        "unknown hand '{}' in a {} log",
                        header.hand,
                        sc.name()
                    ))
                })?;
                let req = RunRequest {
                    scenario: sc,
                    seed: header.seed,
                    duration: header.duration,
                    hand,
                    object: Some(header.object.clone()),
                    method,
                    config: logged_config.clone(),
                    out: Default::default(),
                    progress: false,
                };
                let (mut s, plan) = setup(&req)?;
                if s.task_record().to_json() != header.task_json && !header.task_json.is_empty() {
                    warnings.push(
                        "the log's task differs from the one this version builds from its seed; \
                         replaying with the log's task"
                            .into(),
                    );
                    let task = TaskRecord::from_json(&header.task_json).map_err(header_err)?;
                    s.task = task.arm_task().map_err(header_err)?;
                    s.desired = task.desired_links;
                }
                if s.world.robot != robot {
                    warnings.push(
                        "the log's robot differs from the one this version builds; replaying \
                         with the log's robot"
                            .into(),
                    );
                }
                s.world.robot = robot.clone();
                (s, plan)
            }
            None => {
                if method != Method::Active {
                    return Err(header_err(format!(
                        "controller '{}' needs a palpate scenario, the log's is '{}'",
                        method, header.scenario
                    )));
                }
                let task = TaskRecord::from_json(&header.task_json).map_err(header_err)?;
                let mut world = World::with_object(
                    robot.hand,
                    "sphere",
                    header.object_pos,
                    header.object_quat,
                )?;
                world.robot = robot.clone();
                let s = Setup {
                    world,
                    start_pos: nalgebra::Vector3::from(task.start_pos),
                    start_rot: task.start_rot(),
                    task: task.arm_task().map_err(header_err)?,
                    desired: task.desired_links,
                };
                (s, None)
            }
        };
        if let Some(&bad) = setup.desired.iter().find(|&&l| l >= robot.links.len()) {
            return Err(header_err(format!(
                "desired link {bad} does not exist (the robot has {} links)",
                robot.links.len()
            )));
        }

        let xml = if header.model_xml.is_empty() {
            warnings.push(format!(
                "the log stores no model: kinematics from palpate's '{}' hand",
                robot.hand.name()
            ));
            setup.world.xml.clone()
        } else {
            header.model_xml.clone()
        };
        let model = MjModel::from_xml_string(&xml)
            .map_err(|e| ReplayError::Model(ModelError::Load(e.to_string())))?;
        let sim = Sim::kinematic(model, robot.clone(), config.skin.clone())
            .map_err(ReplayError::Kinematics)?;
        Ok(ReplayContext {
            header: header.clone(),
            scenario,
            method,
            logged_config,
            config,
            robot,
            setup,
            plan,
            sim,
            warnings,
        })
    }

    /// The policy the replay drives, built as the run built it, from the first logged
    /// state (the start posture) and the replay's configuration.
    pub fn policy(&mut self, first: &StepInputs) -> Result<Policy, ReplayError> {
        self.sim
            .set_state(first.t, &first.q, &first.qd)
            .map_err(|source| ReplayError::Sim {
                step: first.step,
                source,
            })?;
        Ok(build_policy(
            self.method,
            &self.config,
            &self.setup,
            self.plan.as_ref(),
            &mut self.sim,
            &first.q,
        )?)
    }

    /// The limits the run's safety guard enforced: the logged robot's.
    pub fn limits(&self) -> crate::safety::JointLimits {
        crate::safety::JointLimits::of_robot(&self.robot)
    }

    /// The keys whose values the replay changed, with the logged and the new value.
    pub fn changes(&self) -> Vec<(String, String, String)> {
        self.logged_config.differences(&self.config)
    }
}
