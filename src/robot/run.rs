//! The robot run loop (`palpate run SCENARIO --robot ROBOT.toml`): the scenario's controller
//! on palpate's model at each measured state, the safety guard, the command to the
//! [`Hardware`], and a `hardware` log of everything (steps with the guard's record, raw
//! sensor messages, the robot file) that `palpate replay` reproduces bit for bit.
use std::path::PathBuf;
use std::time::Instant;

use super::hardware::{Hardware, SensorFrame, Skin};
use super::tactile::contacts_from_taxels;
use super::{Robot, RobotError};
use crate::error_chain::error_chain;
use crate::live::LiveTap;
use crate::log::foxglove::LogLevel;
use crate::log::{ExtraChannel, LogWriter, RunFooter, RunHeader, StepFrame, WriterOptions};
use crate::metrics::{Summary, SummaryBuilder};
use crate::safety::{hold_torque, Guard, GuardInput, JointLimits};
use crate::scenario::{
    build_policy, guard_record, guarded_cycle, setup, step_frame, Cycle, CycleError, Measured,
    Method, RunConfig, RunEvents, RunRequest, Scenario, Watch,
};
use crate::sim::{Sim, SkinContact, Snapshot};

/// Scenario name of a robot run's log.
pub const HARDWARE_SCENARIO: &str = "hardware";

/// What to run on a robot.
#[derive(Debug, Clone)]
pub struct RobotRunRequest {
    /// Scenario (its controller must drive the whole robot: exp1 or exp3).
    pub scenario: Scenario,
    /// Seed of the scenario's randomness (waypoints).
    pub seed: u64,
    /// Duration (s).
    pub duration: f64,
    /// Object (None: the scenario's default); it places the task, the robot never sees it.
    pub object: Option<String>,
    /// Configuration (controller, guard, log).
    pub config: RunConfig,
    /// Output log.
    pub out: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
    /// The robot.
    pub robot: Robot,
}

/// What a robot run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotRunResult {
    /// Cycles run.
    pub steps: u64,
    /// Wall-clock time (s).
    pub wall_time: f64,
    /// Cycles in which the guard held the robot (stale data or a fault).
    pub held: u64,
    /// The guard's latched fault at the end, if any (names).
    pub fault: Vec<String>,
    /// Cycles that missed their deadline.
    pub deadline_misses: u64,
    /// Commands the backend could not send (the robot did not keep up).
    pub dropped_commands: u64,
    /// The log's summary.
    pub summary: Summary,
}

/// The channel of the robot file, written once at t = 0.
const ROBOT_FILE_TOPIC: &str = "/palpate/robot";

fn robot_file_channel() -> ExtraChannel {
    ExtraChannel {
        topic: ROBOT_FILE_TOPIC.into(),
        schema_name: "palpate.RobotFile".into(),
        schema: serde_json::json!({
            "type": "object",
            "properties": {
                "source": {"type": "string"},
                "toml": {"type": "string"}
            }
        }),
    }
}

/// The contacts of a frame in the world frame (`kin` at the frame's state).
fn contacts_of(frame: &SensorFrame, robot: &Robot, kin: &Sim) -> Vec<SkinContact> {
    match &frame.skin {
        Skin::Contacts(c) => c.clone(),
        Skin::Taxels(readings) => {
            contacts_from_taxels(&robot.file.tactile, readings, &robot.spec, kin)
        }
    }
}

/// Runs `req` on `hw`, writing the log; the robot is left with a gravity-only hold.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: robot spec serialises"
)]
pub fn run_robot(
    req: &RobotRunRequest,
    hw: &mut dyn Hardware,
    watch: &Watch,
) -> Result<RobotRunResult, RobotError> {
    if !(req.duration > 0.0) || !req.duration.is_finite() {
        return Err(RobotError::Run(crate::scenario::RunError::Invalid(
            format!(
                "duration must be a positive number of seconds, got {}",
                req.duration
            ),
        )));
    }
    let run_req = RunRequest {
        scenario: req.scenario,
        seed: req.seed,
        duration: req.duration,
        hand: req.robot.spec.hand,
        object: req.object.clone(),
        method: Method::Active,
        config: req.config.clone(),
        out: req.out.clone(),
        progress: false,
    };
    let (mut setup, plan) = setup(&run_req)?;
    if plan.is_some() {
        return Err(RobotError::Run(crate::scenario::RunError::Invalid(
            format!(
            "{} needs its simulated fixture (Exp 2's position-controlled cup approach, Exp 4's \
             spring-held object); on a robot, run exp1 or exp3",
            req.scenario.name()
        ),
        )));
    }
    // The scenario's robot (its rest postures) with the robot file's torque limits.
    let mut robot = req.robot.clone();
    if setup.world.robot.joints.len() != robot.spec.joints.len() {
        return Err(RobotError::File {
            file: robot.source.clone(),
            message: format!(
                "the robot file's hand has {} joints, the scenario's {}",
                robot.spec.joints.len(),
                setup.world.robot.joints.len()
            ),
        });
    }
    for (j, f) in setup.world.robot.joints.iter_mut().zip(&robot.spec.joints) {
        j.effort = j.effort.min(f.effort);
    }
    robot.spec = setup.world.robot.clone();
    let robot = &robot;
    let n = robot.spec.joints.len();
    let model = setup.world.load()?;
    let mut kin = Sim::kinematic(model, robot.spec.clone(), req.config.skin.clone())?;

    if !req.config.safety.enabled {
        return Err(RobotError::File {
            file: robot.source.clone(),
            message: "safety.enabled = false: a robot is never driven without the guard".into(),
        });
    }
    // The log is opened before the first state is read: the first command then follows its
    // state as closely as every other one.
    let dt = hw.period();
    let header = RunHeader {
        program: "palpate".into(),
        version: crate::VERSION.into(),
        scenario: HARDWARE_SCENARIO.into(),
        controller: Method::Active.name().into(),
        hand: robot.spec.hand.name().into(),
        object: setup.world.object.name.clone(),
        seed: req.seed,
        dt,
        duration: req.duration,
        options_toml: req.config.to_toml(),
        robot_json: serde_json::to_string(&robot.spec).expect("robot spec serialises"),
        model_xml: setup.world.xml.clone(),
        task_json: setup.task_record().to_json(),
        object_pos: setup.world.object_pos,
        object_quat: setup.world.object_quat,
    };
    let mut extra = hw.channels();
    let file_channel = extra.len();
    extra.push(robot_file_channel());
    let mut writer = LogWriter::create(
        &req.out,
        &header,
        &kin.scene_bodies(),
        WriterOptions {
            compression_level: req.config.log.compression_level,
            live: watch.live.as_ref().map(LiveTap::tee),
            extra_channels: extra,
            ..WriterOptions::default()
        },
    )?;
    writer.write_extra(
        file_channel,
        0.0,
        &serde_json::json!({"source": robot.source, "toml": robot.file.to_toml()}),
    )?;

    let first = hw.sense().and_then(|f| {
        if f.q.len() != n || f.qd.len() != n {
            return Err(RobotError::Message {
                topic: "joint states".into(),
                message: format!("{} positions for {n} joints", f.q.len()),
            });
        }
        if !f.q.iter().chain(&f.qd).all(|x| x.is_finite()) {
            return Err(RobotError::Message {
                topic: "joint states".into(),
                message: "the first state is not finite: nothing was commanded".into(),
            });
        }
        Ok(f)
    });
    let first = match first {
        Ok(f) => f,
        Err(e) => {
            // Nothing was commanded; the log says why and ends without steps.
            writer.write_log(0.0, LogLevel::Error, "palpate.robot", error_chain(&e))?;
            writer.finish()?;
            return Err(e);
        }
    };
    kin.set_state(first.t, &first.q, &first.qd)?;
    let mut policy = build_policy(
        Method::Active,
        &req.config,
        &setup,
        None,
        &mut kin,
        &first.q,
    )?;
    let mut guard = Guard::new(
        req.config.safety.clone(),
        JointLimits::of_robot(&robot.spec),
    );

    let steps = (req.duration / dt).round().max(1.0) as u64;
    let viz_every = ((1.0 / req.config.log.viz_rate_hz) / dt).round().max(1.0) as u64;
    let bar = crate::progress::bar(
        req.progress,
        steps,
        "cycles",
        format!("{} on {}", req.scenario.name(), robot.file.name),
    );
    let mut summary = SummaryBuilder::new();
    let mut events = RunEvents::new(&kin);
    let started = Instant::now();
    let mut frame = first;
    let mut gravity = kin.gravity_torques();
    let (mut held, mut misses) = (0u64, 0u64);
    let mut done = 0u64;
    let mut failure: Option<String> = None;
    let mut cycle_buf = Cycle::default();
    for step in 0..steps {
        if step > 0 {
            frame = match hw.sense() {
                Ok(f) => f,
                Err(e) => {
                    failure = Some(error_chain(&e));
                    break;
                }
            };
        }
        for raw in &frame.raw {
            writer.write_extra(raw.channel, raw.t, &raw.json)?;
        }
        let finite = frame.q.iter().chain(&frame.qd).all(|x| x.is_finite());
        let measured = Measured {
            t: frame.t,
            q: &frame.q,
            qd: &frame.qd,
            sensor_age: frame.sensor_age,
            deadline_missed: frame.deadline_missed,
        };
        let skin = |kin: &Sim, skin: &mut Vec<SkinContact>| {
            *skin = contacts_of(&frame, robot, kin);
        };
        let cycled = match guarded_cycle(
            &mut kin,
            &mut policy,
            &mut guard,
            &setup.desired,
            &measured,
            skin,
            &mut cycle_buf,
        ) {
            Ok(()) => true,
            Err(e @ CycleError::Control { .. }) => {
                // A controller that fails faults the guard: the robot is held from here on.
                writer.write_log(frame.t, LogLevel::Error, "palpate.robot", e.to_string())?;
                let nan = vec![f64::NAN; n];
                let bias = guard
                    .last_bias()
                    .map_or_else(|| vec![f64::NAN; n], <[f64]>::to_vec);
                guard.step(&GuardInput {
                    t: frame.t,
                    q: &frame.q,
                    qd: &frame.qd,
                    bias: &bias,
                    tau: &nan,
                    sensor_age: frame.sensor_age,
                    deadline_missed: frame.deadline_missed,
                });
                false
            }
            Err(e) => {
                return Err(RobotError::Message {
                    topic: "joint states".into(),
                    message: e.to_string(),
                })
            }
        };
        if finite {
            gravity = kin.gravity_torques();
        }
        hw.command(guard.command(), &gravity)?;

        let snap = Snapshot {
            t: frame.t,
            q: frame.q.clone(),
            qd: frame.qd.clone(),
            object_pos: setup.world.object_pos,
            object_quat: setup.world.object_quat,
            ee_pos: [0.0; 3],
            ee_quat: [1.0, 0.0, 0.0, 0.0],
        };
        let cycle = cycled.then_some(&cycle_buf);
        let mut record = match cycle.and_then(Cycle::control) {
            Some((input, out, phase)) => {
                let mut f = step_frame(step, &robot.spec, input, out, &snap);
                f.phase = phase.to_string();
                f
            }
            None => StepFrame {
                step,
                t: frame.t,
                q: frame.q.clone(),
                qd: frame.qd.clone(),
                tau: vec![0.0; n],
                phase: "hold".into(),
                object_pos: snap.object_pos,
                object_quat: snap.object_quat,
                ..StepFrame::default()
            },
        };
        record.tau.copy_from_slice(guard.command());
        if let Some(c) = cycle {
            record.guard = guard_record(
                &c.guard,
                &c.tau_controller,
                frame.sensor_age,
                frame.deadline_missed,
                guard.command(),
                true,
            );
            if matches!(
                c.guard.state,
                crate::safety::GuardState::Holding | crate::safety::GuardState::Faulted
            ) {
                held += 1;
            }
            events.guard(&mut writer, frame.t, &c.guard)?;
        } else {
            held += 1;
        }
        misses += u64::from(frame.deadline_missed);
        summary.push(&record);
        events.phase(&mut writer, frame.t, &record.phase)?;
        if !req.config.log.logs_derived(step) {
            record.clear_derived();
        }
        writer.write_step_owned(record)?;
        if finite && step % viz_every == 0 {
            writer.write_poses(frame.t, &kin.body_poses())?;
        }
        done = step + 1;
        if step % 100 == 0 {
            bar.set_position(step);
        }
    }
    // Leave the robot held against gravity, without damping on a velocity that will go
    // stale: drivers without a command timeout keep the last command for ever.
    let mut last = vec![0.0; n];
    hold_torque(
        guard.options(),
        guard.limits(),
        None,
        guard.last_bias(),
        &mut last,
    );
    let final_command = hw.command(&last, &gravity);
    bar.finish_and_clear();
    if let Some(f) = &failure {
        writer.write_log(
            frame.t,
            LogLevel::Error,
            "palpate.robot",
            format!("the run stopped: {f}"),
        )?;
    }
    let wall_time = started.elapsed().as_secs_f64();
    writer.write_footer(&RunFooter {
        steps: done,
        sim_time_s: frame.t,
        wall_time_s: wall_time,
        warnings: 0,
        completed: failure.is_none(),
    })?;
    writer.finish()?;
    if let Some(f) = failure {
        return Err(RobotError::Timeout(f));
    }
    final_command?;
    Ok(RobotRunResult {
        steps: done,
        wall_time,
        held,
        fault: guard.fault().names(),
        deadline_misses: misses,
        dropped_commands: hw.dropped_commands(),
        summary: summary.finish(&header, Some(wall_time), false),
    })
}
