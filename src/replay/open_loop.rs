//! Open-loop replay: the logged inputs through a (possibly changed) controller.
use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Serialize;

use super::{ReplayContext, ReplayError, TorqueDiff};
use crate::live::{LiveTap, Pacer};
use crate::log::{
    Discard, LogError, LogReader, LogSink, LogWriter, ReplayFrame, RunFooter, StepFrame,
    StepInputs, WriterOptions,
};
use crate::safety::Guard;
use crate::scenario::{
    guard_record, guarded_cycle, step_frame, Cycle, CycleError, Measured, RunConfig, Watch,
};
use crate::sim::{SkinContact, Snapshot};

/// Options of [`replay`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayOptions {
    /// Largest torque difference (N·m) that still passes `--check`; default 0 (bit for bit
    /// up to the sign of zero is not enough: 0 means no difference at all).
    pub tolerance: f64,
    /// Write the replayed run here: the replayed steps on the step channel and both torque
    /// streams on [`crate::log::topic::REPLAY`].
    pub out: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
    /// Stream the replayed run live (its log channels, with `/palpate/replay`), and pace it.
    /// With a live server and no [`Self::out`] the replayed log is streamed only.
    pub watch: Watch,
    /// At a gap in the logged steps (a damaged chunk skipped, or steps the log never had),
    /// start a new controller from the first logged state after it and go on, instead of
    /// stopping at a damaged chunk (default false). The controller's state cannot be
    /// carried across the gap: torques after a restart are compared with the log's, but
    /// they need not match.
    pub restart_after_gap: bool,
}

/// A restart of the controller at a gap ([`ReplayOptions::restart_after_gap`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayRestart {
    /// The last step replayed before the gap.
    pub after_step: u64,
    /// The step the new controller started at.
    pub at_step: u64,
    /// Its time (s).
    pub t: f64,
}

/// One changed option.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptionChange {
    /// Dotted key.
    pub key: String,
    /// Value in the log (TOML).
    pub logged: String,
    /// Value of the replay (TOML).
    pub replayed: String,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The replayed log.
    pub log: String,
    /// Steps replayed.
    pub steps: u64,
    /// Why the replay stopped before the end of the log (a damaged log), else `None`.
    pub stopped: Option<String>,
    /// Warnings (other program version, no model in the log, ...).
    pub warnings: Vec<String>,
    /// The options the replay changed.
    pub changes: Vec<OptionChange>,
    /// The torque comparison.
    pub torques: TorqueDiff,
    /// Whether every replayed torque equals the logged one bit for bit.
    pub identical: bool,
    /// Whether no torque differs by more than the tolerance.
    pub passed: bool,
    /// The replay log written, if any.
    pub out: Option<String>,
    /// The controller's restarts at gaps ([`ReplayOptions::restart_after_gap`]).
    pub restarts: Vec<ReplayRestart>,
}

fn check_frame(frame: &StepInputs, n_joints: usize, n_links: usize) -> Result<(), ReplayError> {
    let bad = |message: String| ReplayError::Frame {
        step: frame.step,
        message,
    };
    for (what, v) in [("q", &frame.q), ("qd", &frame.qd), ("tau", &frame.tau)] {
        if v.len() != n_joints {
            return Err(bad(format!(
                "{what} has {} entries, the robot has {n_joints} joints",
                v.len()
            )));
        }
    }
    if let Some(c) = frame.contacts.iter().find(|c| c.link >= n_links) {
        return Err(bad(format!(
            "contact on link {} but the robot has {n_links} links",
            c.link
        )));
    }
    if let Some(c) = frame
        .contacts
        .iter()
        .find(|c| c.pos.iter().chain(&c.normal).any(|x| !x.is_finite()))
    {
        return Err(bad(format!(
            "contact on link {} has a non-finite position or normal",
            c.link
        )));
    }
    Ok(())
}

/// The logged contacts as the skin's, into `skin`.
fn skin_of(frame: &StepInputs, skin: &mut Vec<SkinContact>) {
    let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
    skin.extend(frame.contacts.iter().map(|c| SkinContact {
        link: c.link,
        pos: v(c.pos),
        normal: v(c.normal),
        force: c.force,
    }));
}

/// Replays the log behind `reader` with `config` (`None`: the logged options), comparing
/// the torques with the logged ones step by step; see the [module documentation](super).
pub fn replay<R: Read>(
    reader: &mut LogReader<R>,
    config: Option<RunConfig>,
    opts: &ReplayOptions,
) -> Result<ReplayReport, ReplayError> {
    let mut ctx = ReplayContext::new(reader.header(), config)?;
    let n_joints = ctx.robot.joints.len();
    let n_links = ctx.robot.links.len();
    let joint_names = ctx.robot.joints.iter().map(|j| j.name.clone()).collect();
    let mut torques = TorqueDiff::new(joint_names, opts.tolerance);

    // One record for every step: its vectors and strings are reused.
    let mut frame = StepInputs::default();
    match reader.next_step_into(&mut frame) {
        Some(r) => r?,
        None => {
            return Err(ReplayError::Log(LogError::MissingChannel {
                path: reader.path().to_path_buf(),
                channel: crate::log::topic::STEP,
            }))
        }
    }
    check_frame(&frame, n_joints, n_links)?;
    let mut policy = ctx.policy(&frame)?;
    let mut guard = Guard::new(ctx.config.safety.clone(), ctx.limits());

    let mut header = ctx.header.clone();
    header.options_toml = ctx.config.to_toml();
    let writer_opts = WriterOptions {
        live: opts.watch.live.as_ref().map(LiveTap::tee),
        ..WriterOptions::default()
    };
    let scene = ctx.sim.scene_bodies();
    let mut writer: Option<LogWriter<Box<dyn LogSink>>> = match (&opts.out, &opts.watch.live) {
        (Some(path), _) => {
            let f = File::create(path).map_err(|source| LogError::Create {
                path: path.clone(),
                source,
            })?;
            let sink: Box<dyn LogSink> = Box::new(BufWriter::new(f));
            Some(LogWriter::new(sink, path, &header, &scene, writer_opts)?)
        }
        (None, Some(_)) => {
            let sink: Box<dyn LogSink> = Box::new(Discard::default());
            Some(LogWriter::new(sink, "live", &header, &scene, writer_opts)?)
        }
        (None, None) => None,
    };
    if let (Some(tap), Some(timeout)) = (&opts.watch.live, opts.watch.wait_for_client) {
        tap.wait_for_subscriber(crate::log::topic::STEP, timeout);
    }
    let pacer = opts.watch.pace.and_then(Pacer::new);
    let t0 = frame.t;

    let dt = ctx.header.dt;
    let expected = if dt > 0.0 && ctx.header.duration.is_finite() {
        (ctx.header.duration / dt).round().max(1.0) as u64
    } else {
        0
    };
    let bar = crate::progress::bar(opts.progress, expected, "steps", "replay");

    let mut stopped = None;
    let mut restarts = Vec::new();
    let mut next = Some(Ok(()));
    let mut prev_step: Option<u64> = None;
    let mut steps = 0u64;
    let mut last_t = 0.0;
    let mut cycle = Cycle::default();
    while let Some(item) = next.take() {
        match item {
            Ok(()) => {}
            // With restarts the reader skipped the damage; what it reports at the end is
            // the loss, every intact step having been replayed.
            Err(e @ LogError::DamagedChunks { .. }) if opts.restart_after_gap => {
                ctx.warnings.push(crate::error_chain::error_chain(&e));
                break;
            }
            Err(e) => {
                let why = crate::error_chain::error_chain(&e);
                stopped = Some(match e {
                    LogError::Corrupt { .. } | LogError::DamagedChunks { .. } => format!(
                        "{why}; the replay stops at this gap: the controller's state cannot be carried across lost steps"
                    ),
                    _ => why,
                });
                break;
            }
        }
        check_frame(&frame, n_joints, n_links)?;
        match prev_step {
            Some(p) if frame.step != p + 1 && opts.restart_after_gap => {
                policy = ctx.policy(&frame)?;
                guard = Guard::new(ctx.config.safety.clone(), ctx.limits());
                ctx.warnings.push(format!(
                    "steps {} to {} are missing from the log; the controller restarted at step \
                     {} from the logged state, and its torques from there need not match the log's",
                    p + 1,
                    frame.step.saturating_sub(1),
                    frame.step
                ));
                restarts.push(ReplayRestart {
                    after_step: p,
                    at_step: frame.step,
                    t: frame.t,
                });
            }
            Some(p) if frame.step != p + 1 => {
                ctx.warnings.push(format!(
                    "steps {} to {} are missing from the log; the controller's references \
                     integrate across the gap",
                    p + 1,
                    frame.step.saturating_sub(1)
                ));
            }
            _ => {}
        }
        prev_step = Some(frame.step);
        // The guard is fed the sensor facts the log recorded (fresh data when it recorded
        // none: a simulated step it did not intervene in).
        let (sensor_age, deadline_missed) = frame
            .guard
            .as_ref()
            .map_or((0.0, false), |g| (g.sensor_age, g.deadline_missed));
        let measured = Measured {
            t: frame.t,
            q: &frame.q,
            qd: &frame.qd,
            sensor_age,
            deadline_missed,
        };
        guarded_cycle(
            &mut ctx.sim,
            &mut policy,
            &mut guard,
            &ctx.setup.desired,
            &measured,
            |_, skin| skin_of(&frame, skin),
            &mut cycle,
        )
        .map_err(|e| match e {
            CycleError::Kinematics { source, .. } => ReplayError::Sim {
                step: frame.step,
                source,
            },
            CycleError::Control { t, source } => ReplayError::Control {
                step: frame.step,
                t,
                source,
            },
        })?;
        torques.push(
            frame.step,
            frame.t,
            &frame.phase,
            &frame.tau,
            guard.command(),
        );
        if let Some(w) = writer.as_mut() {
            let snap = Snapshot {
                t: frame.t,
                q: frame.q.clone(),
                qd: frame.qd.clone(),
                object_pos: frame.object_pos,
                object_quat: frame.object_quat,
                ee_pos: frame.ee_pos,
                ee_quat: frame.ee_quat,
            };
            let mut replayed = match cycle.control() {
                Some((input, out, phase)) => {
                    let mut f = step_frame(frame.step, &ctx.robot, input, out, &snap);
                    f.phase = phase.to_string();
                    f
                }
                None => StepFrame {
                    step: frame.step,
                    t: frame.t,
                    q: frame.q.clone(),
                    qd: frame.qd.clone(),
                    tau: frame.tau.clone(),
                    object_pos: frame.object_pos,
                    object_quat: frame.object_quat,
                    ee_pos: frame.ee_pos,
                    ee_quat: frame.ee_quat,
                    ..StepFrame::default()
                },
            };
            replayed.tau.copy_from_slice(guard.command());
            replayed.guard = guard_record(
                &cycle.guard,
                &cycle.tau_controller,
                sensor_age,
                deadline_missed,
                guard.command(),
                frame.guard.is_some(),
            );
            let tau_replayed: Vec<f64> = guard.command().to_vec();
            w.write_replay(&ReplayFrame {
                step: frame.step,
                t: frame.t,
                tau_diff: tau_replayed
                    .iter()
                    .zip(&frame.tau)
                    .map(|(a, b)| a - b)
                    .collect(),
                tau_logged: frame.tau.clone(),
                tau_replayed,
            })?;
            w.write_step_owned(replayed)?;
        }
        steps += 1;
        last_t = frame.t;
        if steps.is_multiple_of(1000) {
            bar.set_position(steps);
        }
        if let Some(p) = &pacer {
            p.wait(frame.t - t0);
        }
        next = reader.next_step_into(&mut frame);
    }
    bar.finish_and_clear();
    if stopped.is_none() && reader.footer().is_none() {
        stopped = Some(format!(
            "the log ends after step {} without a footer (killed run?)",
            prev_step.unwrap_or(0)
        ));
    }
    let out = match writer {
        Some(mut w) => {
            w.write_footer(&RunFooter {
                steps,
                sim_time_s: last_t + dt,
                wall_time_s: 0.0,
                warnings: 0,
                completed: stopped.is_none(),
            })?;
            let stats = w.finish()?;
            opts.out.as_ref().map(|_| stats.path.display().to_string())
        }
        None => None,
    };
    let torques = torques.finish();
    ctx.warnings.dedup();
    Ok(ReplayReport {
        log: reader.path().display().to_string(),
        steps,
        stopped,
        warnings: ctx.warnings.clone(),
        changes: ctx
            .changes()
            .into_iter()
            .map(|(key, logged, replayed)| OptionChange {
                key,
                logged,
                replayed,
            })
            .collect(),
        identical: torques.identical(),
        passed: torques.within_tolerance(),
        torques,
        out,
        restarts,
    })
}

/// [`replay`] of the log at `path`, with the logged options changed by a TOML file and
/// `key=value` settings (both optional).
pub fn replay_file(
    path: &Path,
    config_file: Option<&Path>,
    set: &[String],
    opts: &ReplayOptions,
) -> Result<ReplayReport, ReplayError> {
    // A damaged chunk stops the replay there (the controller's state cannot be carried
    // across the lost steps) instead of being skipped, unless the replay restarts at gaps.
    let reader_opts = crate::log::ReaderOptions {
        skip_damaged_chunks: opts.restart_after_gap,
        ..Default::default()
    };
    let mut reader = LogReader::open_with(path, reader_opts)?;
    let config = if config_file.is_some() || !set.is_empty() {
        let logged = RunConfig::from_log_toml(&reader.header().options_toml)?;
        Some(logged.with_overrides(config_file, set)?)
    } else {
        None
    };
    replay(&mut reader, config, opts)
}
