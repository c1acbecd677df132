//! `palpate simhw`: a MuJoCo world behind ROS 2, behaving on the wire like the robot of a
//! robot file. It publishes each device's `JointState` at its rate and the tactile topics'
//! taxel arrays (the robot file's patches), applies each device's last torque command (plus
//! the model's gravity torque for devices that compensate gravity themselves), and drops a
//! device to zero torque when its commands stop for longer than its watchdog (as KUKA FRI
//! falls back to monitoring). Faults can be injected; every received command is recorded.
//!
//! In **lockstep** the world steps only once every device has sent one command for the last
//! published state, so a bridge run against it is reproducible.
use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::str::FromStr;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Poll};
use ros2_client::{Publisher, Subscription};
use serde::Serialize;

use super::file::CommandType;
use super::msgs::{
    float32_array_type, float64_array_type, joint_state_type, Float32MultiArray, Float64MultiArray,
    Header, JointState, MultiArrayLayout, Time,
};
use super::node::{publish, NodeOptionsPalpate, RosNode};
use super::tactile::taxels_from_contacts;
use super::{Robot, RobotError};
use crate::scenario::{setup, start_sim, Method, RunConfig, RunRequest, Scenario};

/// What a fault does while it lasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// No state or tactile message is published.
    Drop,
    /// States are held back and published all at once when the fault ends.
    Delay,
    /// The last state before the fault is published again and again, stamp and all.
    Freeze,
    /// States carry NaN positions and velocities.
    Nan,
}

/// A fault of the simulated robot: `KIND@T[+DURATION]` (s), e.g. `drop@2+0.3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What happens.
    pub kind: FaultKind,
    /// When it starts (simulated s).
    pub start: f64,
    /// How long it lasts (s; default 0.2).
    pub duration: f64,
}

/// How long a fault lasts when its specification gives no duration (s).
pub const DEFAULT_FAULT_DURATION: f64 = 0.2;

impl FromStr for Fault {
    type Err = RobotError;
    fn from_str(spec: &str) -> Result<Self, RobotError> {
        let bad = |message: &str| RobotError::Fault {
            spec: spec.into(),
            message: message.into(),
        };
        let (kind, when) = spec
            .split_once('@')
            .ok_or_else(|| bad("expected KIND@T[+DURATION], e.g. drop@2+0.3"))?;
        let kind = match kind {
            "drop" => FaultKind::Drop,
            "delay" => FaultKind::Delay,
            "freeze" => FaultKind::Freeze,
            "nan" => FaultKind::Nan,
            _ => return Err(bad("unknown kind (drop, delay, freeze, nan)")),
        };
        let (start, duration) = match when.split_once('+') {
            Some((a, b)) => (a, Some(b)),
            None => (when, None),
        };
        let num = |s: &str| -> Result<f64, RobotError> {
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| bad("times must be numbers of seconds >= 0"))
        };
        let fault = Fault {
            kind,
            start: num(start)?,
            duration: duration
                .map(num)
                .transpose()?
                .unwrap_or(DEFAULT_FAULT_DURATION),
        };
        if fault.duration <= 0.0 {
            return Err(bad("the duration must be > 0"));
        }
        Ok(fault)
    }
}

impl Fault {
    fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }
}

/// Options of the simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SimHwOptions {
    /// ROS 2 domain and network.
    pub node: NodeOptionsPalpate,
    /// Step only when every device has sent a command for the last state.
    pub lockstep: bool,
    /// Simulated time to run (s); `None`: until killed (or, in lockstep, until the bridge
    /// stops sending).
    pub duration: Option<f64>,
    /// A device whose last command is older than this gets zero torque (s).
    pub watchdog: f64,
    /// Faults to inject (real time only).
    pub faults: Vec<Fault>,
    /// Write every received command and watchdog event here (JSON lines).
    pub record: Option<PathBuf>,
    /// How long to wait for the bridge to appear (s).
    pub start_timeout: f64,
    /// In lockstep, how long to wait for a command before ending the run (s).
    pub lockstep_timeout: f64,
}

impl Default for SimHwOptions {
    fn default() -> Self {
        SimHwOptions {
            node: NodeOptionsPalpate {
                domain_id: 0,
                loopback_only: false,
            },
            lockstep: false,
            duration: None,
            watchdog: 0.02,
            faults: Vec::new(),
            record: None,
            start_timeout: 30.0,
            lockstep_timeout: 10.0,
        }
    }
}

/// The world the simulated robot runs: a scenario's, at its start posture.
#[derive(Debug, Clone)]
pub struct SimHwRequest {
    /// Scenario whose world and start posture are used.
    pub scenario: Scenario,
    /// Seed (start posture and skin noise, as for `palpate run`).
    pub seed: u64,
    /// Object (None: the scenario's default).
    pub object: Option<String>,
    /// Configuration (skin options).
    pub config: RunConfig,
    /// The robot on the wire.
    pub robot: Robot,
    /// Options.
    pub opts: SimHwOptions,
}

/// Sensor-to-command latency (s), from each published state of the fastest device to the
/// first `JointState` command stamped with it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Latency {
    /// Commands measured.
    pub count: usize,
    /// Median (s).
    pub p50: f64,
    /// 99th percentile (s).
    pub p99: f64,
    /// Largest (s).
    pub max: f64,
}

/// What the simulated robot saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimHwReport {
    /// Steps simulated.
    pub steps: u64,
    /// Commands received, per device.
    pub commands: Vec<(String, u64)>,
    /// Received command values that were not finite.
    pub non_finite_values: u64,
    /// Times a device's watchdog dropped it to zero torque.
    pub watchdog_trips: u64,
    /// State and tactile messages dropped because the bridge did not keep up (the reliable
    /// send window stayed full).
    pub dropped_messages: u64,
    /// Why the run ended.
    pub ended: String,
    /// Latency, when a device takes stamped `JointState` commands.
    pub latency: Option<Latency>,
}

enum CmdSub {
    Array(Subscription<Float64MultiArray>),
    Effort(Subscription<JointState>),
}

struct DeviceSide {
    state: Publisher<JointState>,
    command: CmdSub,
    /// Commands received and not yet applied (lockstep), oldest first.
    queue: VecDeque<Vec<f64>>,
    last: Option<(Vec<f64>, Instant)>,
    tripped: bool,
    every: u64,
    count: u64,
}

#[derive(Serialize)]
struct RecordLine<'a> {
    t: f64,
    device: &'a str,
    event: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    stamp: Option<i64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    values: Vec<f64>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

/// Runs the simulated robot until its duration, the bridge's silence (lockstep) or an error.
#[expect(clippy::expect_used, reason = "an invariant, not input: not empty")]
pub fn simhw(req: &SimHwRequest) -> Result<SimHwReport, RobotError> {
    let opts = &req.opts;
    if opts.lockstep && !opts.faults.is_empty() {
        return Err(RobotError::Fault {
            spec: "--lockstep".into(),
            message: "faults need real time (a lock-stepped robot waits for the bridge)".into(),
        });
    }
    if !(opts.watchdog > 0.0) || !opts.watchdog.is_finite() {
        return Err(RobotError::Fault {
            spec: "--watchdog".into(),
            message: format!(
                "must be a positive number of seconds, got {}",
                opts.watchdog
            ),
        });
    }
    let run_req = RunRequest {
        scenario: req.scenario,
        seed: req.seed,
        duration: opts.duration.unwrap_or(1.0),
        hand: req.robot.spec.hand,
        object: req.object.clone(),
        method: Method::Active,
        config: req.config.clone(),
        out: PathBuf::new(),
        progress: false,
    };
    let (setup, _) = setup(&run_req)?;
    let (mut sim, _) = start_sim(&setup, &req.config, req.seed)?;
    let robot = &req.robot;
    let dt = sim.model().opt().timestep;
    let dt_ns = (dt * 1e9).round() as i64;
    let n = robot.spec.joints.len();
    let gravity_compensated = robot.gravity_compensated();

    let mut node = RosNode::new("simhw", opts.node)?;
    let poll = Poll::new().map_err(|e| RobotError::dds("poll", e))?;
    let mut devices = Vec::new();
    for (k, d) in robot.devices.iter().enumerate() {
        let state = node.publisher::<JointState>(&d.spec.state_topic, joint_state_type())?;
        let topic = &d.spec.command_topic;
        let command = match d.spec.command_type {
            CommandType::Float64MultiArray => {
                CmdSub::Array(node.polled_subscription(topic, float64_array_type(), &poll, k)?)
            }
            CommandType::JointStateEffort => {
                CmdSub::Effort(node.polled_subscription(topic, joint_state_type(), &poll, k)?)
            }
        };
        let every = if opts.lockstep {
            1
        } else {
            ((1.0 / d.spec.rate_hz) / dt).round().max(1.0) as u64
        };
        devices.push(DeviceSide {
            state,
            command,
            queue: VecDeque::new(),
            last: None,
            tripped: false,
            every,
            count: 0,
        });
    }
    let mut tactile: Vec<Publisher<Float32MultiArray>> = Vec::new();
    for t in &robot.file.tactile {
        tactile.push(node.publisher(&t.topic, float32_array_type())?);
    }
    let tactile_every = devices.iter().map(|d| d.every).min().unwrap_or(1);
    let primary = devices
        .iter()
        .enumerate()
        .min_by_key(|(_, d)| d.every)
        .map_or(0, |(i, _)| i);

    let mut record = match &opts.record {
        Some(p) => Some(BufWriter::new(File::create(p).map_err(|source| {
            RobotError::Record {
                path: p.clone(),
                source,
            }
        })?)),
        None => None,
    };
    let record_path = opts.record.clone().unwrap_or_default();
    let mut write_record = |line: &RecordLine| -> Result<(), RobotError> {
        if let Some(w) = record.as_mut() {
            serde_json::to_writer(&mut *w, line)
                .map_err(std::io::Error::other)
                .and_then(|()| w.write_all(b"\n"))
                .map_err(|source| RobotError::Record {
                    path: record_path.clone(),
                    source,
                })?;
        }
        Ok(())
    };

    // Wait for the bridge: our states read, our command topics written.
    let start_limit = Instant::now() + Duration::from_secs_f64(opts.start_timeout);
    loop {
        let matched = devices.iter().all(|d| {
            node.subscribers(&d.state) > 0
                && match &d.command {
                    CmdSub::Array(s) => node.publishers(s) > 0,
                    CmdSub::Effort(s) => node.publishers(s) > 0,
                }
        }) && tactile.iter().all(|p| node.subscribers(p) > 0);
        if matched {
            break;
        }
        if Instant::now() >= start_limit {
            return Err(RobotError::Timeout(format!(
                "no bridge subscribed to the robot's topics within {} s (ROS domain {})",
                opts.start_timeout, opts.node.domain_id
            )));
        }
        std::thread::sleep(Duration::from_millis(20));
    }

    let mut events = Events::with_capacity(64);
    let mut poll = poll;
    let mut applied = vec![0.0; n];
    let mut frozen: Vec<Option<JointState>> = vec![None; devices.len()];
    let mut delayed: Vec<(usize, JointState)> = Vec::new();
    let mut published_at: VecDeque<(i64, Instant)> = VecDeque::new();
    let mut latencies: Vec<f64> = Vec::new();
    let mut non_finite = 0u64;
    let mut trips = 0u64;
    let mut dropped = 0u64;
    let wall0 = Instant::now();
    let max_steps = opts.duration.map(|d| (d / dt).round() as u64);
    let mut step = 0u64;
    let ended;
    loop {
        if max_steps.is_some_and(|m| step >= m) {
            ended = "duration reached".to_string();
            break;
        }
        let t = step as f64 * dt;
        let stamp_ns = step as i64 * dt_ns;
        let skin = sim.read_skin();
        sim.step1();
        let snap = sim.snapshot();
        let gravity = sim.gravity_torques();
        let fault = opts.faults.iter().find(|f| f.active(t)).map(|f| f.kind);
        // Publish.
        if fault != Some(FaultKind::Delay) && !delayed.is_empty() {
            for (k, msg) in delayed.drain(..) {
                let topic = &robot.devices[k].spec.state_topic;
                dropped += u64::from(!publish(&devices[k].state, msg, topic)?);
            }
        }
        let now = Instant::now();
        for (k, d) in robot.devices.iter().enumerate() {
            if fault != Some(FaultKind::Freeze) {
                frozen[k] = None;
            }
            if !step.is_multiple_of(devices[k].every) {
                continue;
            }
            let nan = fault == Some(FaultKind::Nan);
            let pick = |v: &[f64]| -> Vec<f64> {
                d.model_index
                    .iter()
                    .map(|&i| if nan { f64::NAN } else { v[i] })
                    .collect()
            };
            let mut msg = JointState {
                header: Header {
                    stamp: Time::from_nanos(stamp_ns),
                    frame_id: String::new(),
                },
                name: d.spec.joints.clone(),
                position: pick(&snap.q),
                velocity: pick(&snap.qd),
                effort: d.model_index.iter().map(|&i| applied[i]).collect(),
            };
            match fault {
                Some(FaultKind::Drop) => continue,
                Some(FaultKind::Delay) => {
                    delayed.push((k, msg));
                    continue;
                }
                Some(FaultKind::Freeze) => {
                    msg = frozen[k].get_or_insert(msg).clone();
                }
                _ => {}
            }
            if k == primary {
                published_at.push_back((msg.header.stamp.nanos(), now));
                while published_at.len() > 4096 {
                    published_at.pop_front();
                }
            }
            dropped += u64::from(!publish(&devices[k].state, msg, &d.spec.state_topic)?);
        }
        if step.is_multiple_of(tactile_every)
            && !matches!(fault, Some(FaultKind::Drop | FaultKind::Delay))
        {
            let readings = taxels_from_contacts(&robot.file.tactile, &skin, &robot.spec, &sim);
            for ((p, data), map) in tactile.iter().zip(readings).zip(&robot.file.tactile) {
                let msg = Float32MultiArray {
                    layout: MultiArrayLayout::vector("taxels", data.len()),
                    data: data.iter().map(|&x| x as f32).collect(),
                };
                dropped += u64::from(!publish(p, msg, &map.topic)?);
            }
        }
        // Commands.
        let deadline = if opts.lockstep {
            Instant::now() + Duration::from_secs_f64(opts.lockstep_timeout)
        } else {
            wall0 + Duration::from_secs_f64((step + 1) as f64 * dt)
        };
        let silent;
        loop {
            for (k, d) in devices.iter_mut().enumerate() {
                let name = &robot.devices[k].spec.name;
                loop {
                    let got = match &d.command {
                        CmdSub::Array(s) => s.take().map(|m| m.map(|(m, _)| (m.data, None))),
                        CmdSub::Effort(s) => s
                            .take()
                            .map(|m| m.map(|(m, _)| (m.effort, Some(m.header.stamp.nanos())))),
                    };
                    let (values, stamp) = match got {
                        Ok(Some(v)) => v,
                        Ok(None) => break,
                        Err(e) => return Err(RobotError::dds("reading a command", e)),
                    };
                    let received = Instant::now();
                    if let Some(s) = stamp {
                        if let Some(&(_, at)) = published_at.iter().find(|(st, _)| *st == s) {
                            latencies.push(received.duration_since(at).as_secs_f64());
                            published_at.retain(|(st, _)| *st > s);
                        }
                    }
                    non_finite += values.iter().filter(|v| !v.is_finite()).count() as u64;
                    write_record(&RecordLine {
                        t,
                        device: name,
                        event: "command",
                        stamp,
                        values: values.clone(),
                    })?;
                    d.count += 1;
                    d.queue.push_back(values);
                }
            }
            let ready = devices.iter().all(|d| !d.queue.is_empty());
            let now = Instant::now();
            if opts.lockstep && ready || now >= deadline {
                silent = opts.lockstep && !ready;
                break;
            }
            match poll.poll(
                &mut events,
                Some((deadline - now).min(Duration::from_millis(5))),
            ) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(RobotError::dds("poll", e)),
            }
        }
        if silent {
            ended = format!(
                "the bridge sent no command for {} s after step {step}",
                opts.lockstep_timeout
            );
            break;
        }
        // Apply.
        let now = Instant::now();
        for (k, d) in robot.devices.iter().enumerate() {
            let side = &mut devices[k];
            let newest = if opts.lockstep {
                side.queue.pop_front()
            } else {
                side.queue.drain(..).next_back()
            };
            if let Some(v) = newest {
                side.last = Some((v, now));
            }
            let alive = side.last.as_ref().filter(|(v, at)| {
                v.len() == d.model_index.len()
                    && (opts.lockstep || now.duration_since(*at).as_secs_f64() <= opts.watchdog)
            });
            match alive {
                Some((v, _)) => {
                    if side.tripped {
                        side.tripped = false;
                        write_record(&RecordLine {
                            t,
                            device: &d.spec.name,
                            event: "watchdog_cleared",
                            stamp: None,
                            values: Vec::new(),
                        })?;
                    }
                    for (j, &i) in d.model_index.iter().enumerate() {
                        let g = if gravity_compensated[i] {
                            gravity[i]
                        } else {
                            0.0
                        };
                        // A non-finite command is not applied (the robot's driver would
                        // fault); it is recorded above.
                        applied[i] = if v[j].is_finite() { v[j] + g } else { g };
                    }
                }
                None => {
                    if !side.tripped && side.last.is_some() {
                        side.tripped = true;
                        trips += 1;
                        write_record(&RecordLine {
                            t,
                            device: &d.spec.name,
                            event: "watchdog",
                            stamp: None,
                            values: Vec::new(),
                        })?;
                    }
                    for &i in &d.model_index {
                        applied[i] = if gravity_compensated[i] {
                            gravity[i]
                        } else {
                            0.0
                        };
                    }
                }
            }
        }
        sim.apply(&applied)?;
        sim.step2()?;
        step += 1;
        if !opts.lockstep {
            let due = wall0 + Duration::from_secs_f64(step as f64 * dt);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }
    if let Some(w) = record.as_mut() {
        w.flush().map_err(|source| RobotError::Record {
            path: record_path.clone(),
            source,
        })?;
    }
    latencies.sort_by(f64::total_cmp);
    let latency = (!latencies.is_empty()).then(|| Latency {
        count: latencies.len(),
        p50: percentile(&latencies, 0.5),
        p99: percentile(&latencies, 0.99),
        max: *latencies.last().expect("not empty"),
    });
    Ok(SimHwReport {
        steps: step,
        commands: robot
            .devices
            .iter()
            .zip(&devices)
            .map(|(d, s)| (d.spec.name.clone(), s.count))
            .collect(),
        non_finite_values: non_finite,
        watchdog_trips: trips,
        dropped_messages: dropped,
        ended,
        latency,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_specs() {
        let f: Fault = "drop@2+0.3".parse().unwrap();
        assert_eq!(
            f,
            Fault {
                kind: FaultKind::Drop,
                start: 2.0,
                duration: 0.3
            }
        );
        let f: Fault = "nan@1.5".parse().unwrap();
        assert_eq!(f.duration, DEFAULT_FAULT_DURATION);
        assert!(f.active(1.5) && f.active(1.69) && !f.active(1.7) && !f.active(1.4));
        for bad in [
            "drop",
            "bogus@1",
            "drop@x",
            "drop@1+0",
            "drop@-1",
            "freeze@1+nan",
        ] {
            assert!(bad.parse::<Fault>().is_err(), "{bad}");
        }
    }
}
