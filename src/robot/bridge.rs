//! [`Ros2Robot`]: the [`Hardware`] backend that drives a robot over ROS 2. It subscribes to
//! each device's `sensor_msgs/JointState` topic and the tactile topics of the robot file,
//! and publishes each device's torque command (`Float64MultiArray` or `JointState.effort`).
//!
//! **Real time** (default): a cycle runs when the fastest device sends a new state, or, when
//! none comes, two periods after the last cycle with the data it has (the guard sees the
//! data age and holds once it passes `safety.stale_after`). A message whose stamp does not advance (a frozen driver) does not
//! count as fresh. **Lockstep** (`--lockstep`, against `palpate simhw --lockstep`): a cycle
//! takes exactly the next message of every topic, so the run is reproducible.
use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Poll};
use ros2_client::{Publisher, Subscription};

use super::file::CommandType;
use super::hardware::{Hardware, RawMessage, SensorFrame, Skin};
use super::msgs::{
    float32_array_type, float64_array_type, joint_state_type, Float32MultiArray, Float64MultiArray,
    Header, JointState, MultiArrayLayout, Time,
};
use super::node::{publish, NodeOptionsPalpate, RosNode};
use super::{Robot, RobotError};
use crate::log::{topic, ExtraChannel};

/// Options of the bridge.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeOptions {
    /// ROS 2 domain and network.
    pub node: NodeOptionsPalpate,
    /// Take exactly one message of every topic per cycle (against a lock-stepped robot).
    pub lockstep: bool,
    /// How long to wait for the robot's first states (s).
    pub start_timeout: f64,
    /// In lockstep, how long to wait for the next states before giving up (s).
    pub lockstep_timeout: f64,
    /// Log every received message on `/robot/<topic>`.
    pub log_raw: bool,
}

impl Default for BridgeOptions {
    fn default() -> Self {
        BridgeOptions {
            node: NodeOptionsPalpate {
                domain_id: 0,
                loopback_only: false,
            },
            lockstep: false,
            start_timeout: 20.0,
            lockstep_timeout: 10.0,
            log_raw: true,
        }
    }
}

enum CommandPub {
    Array(Publisher<Float64MultiArray>),
    Effort(Publisher<JointState>),
}

/// The newest fresh state of a device, in the device's joint order.
struct Latest {
    q: Vec<f64>,
    qd: Vec<f64>,
    received: Instant,
    stamp: i64,
}

struct DeviceIo {
    sub: Subscription<JointState>,
    command: CommandPub,
    /// Messages taken from the subscription and not yet used (lockstep).
    queue: VecDeque<JointState>,
    latest: Option<Latest>,
    /// Position of each of the device's joints in the last message's `name` list.
    index: Vec<Option<usize>>,
    names: Vec<String>,
    /// Joints of the robot file the first message lacked (an error before any command).
    absent: Vec<String>,
    raw_channel: usize,
}

struct TactileIo {
    sub: Subscription<Float32MultiArray>,
    queue: VecDeque<Vec<f64>>,
    latest: Option<Vec<f64>>,
    raw_channel: usize,
}

/// The ROS 2 bridge; see the [module documentation](self).
pub struct Ros2Robot {
    node: RosNode,
    robot: Robot,
    opts: BridgeOptions,
    poll: Poll,
    events: Events,
    devices: Vec<DeviceIo>,
    tactile: Vec<TactileIo>,
    /// The device whose states pace the cycles (the fastest).
    primary: usize,
    period: Duration,
    channels: Vec<ExtraChannel>,
    t0: Option<i64>,
    /// Stamp and receipt of the primary state the last cycle used, and whether it was new.
    cycle_stamp: Option<i64>,
    cycle_fresh: bool,
    cycle_received: Option<Instant>,
    last_cycle: Option<Instant>,
    missed: bool,
    raw: Vec<RawMessage>,
    dropped: u64,
}

fn raw_channel(ros_topic: &str, schema_name: &str) -> ExtraChannel {
    ExtraChannel {
        topic: format!("{}{ros_topic}", topic::ROBOT_RAW_PREFIX),
        schema_name: schema_name.into(),
        schema: serde_json::json!({"type": "object", "title": schema_name}),
    }
}

impl Ros2Robot {
    /// Joins the ROS 2 graph with the robot's topics.
    pub fn new(robot: Robot, opts: BridgeOptions) -> Result<Self, RobotError> {
        let mut node = RosNode::new("bridge", opts.node)?;
        let poll = Poll::new().map_err(|e| RobotError::dds("poll", e))?;
        let mut channels = Vec::new();
        let mut devices = Vec::new();
        for (k, d) in robot.devices.iter().enumerate() {
            let sub = node.polled_subscription::<JointState>(
                &d.spec.state_topic,
                joint_state_type(),
                &poll,
                k,
            )?;
            let command = match d.spec.command_type {
                CommandType::Float64MultiArray => {
                    CommandPub::Array(node.publisher(&d.spec.command_topic, float64_array_type())?)
                }
                CommandType::JointStateEffort => {
                    CommandPub::Effort(node.publisher(&d.spec.command_topic, joint_state_type())?)
                }
            };
            channels.push(raw_channel(&d.spec.state_topic, "sensor_msgs/JointState"));
            devices.push(DeviceIo {
                sub,
                command,
                queue: VecDeque::new(),
                latest: None,
                index: Vec::new(),
                names: Vec::new(),
                absent: Vec::new(),
                raw_channel: channels.len() - 1,
            });
        }
        let mut tactile = Vec::new();
        for (k, t) in robot.file.tactile.iter().enumerate() {
            let sub = node.polled_subscription::<Float32MultiArray>(
                &t.topic,
                float32_array_type(),
                &poll,
                1000 + k,
            )?;
            channels.push(raw_channel(&t.topic, "std_msgs/Float32MultiArray"));
            tactile.push(TactileIo {
                sub,
                queue: VecDeque::new(),
                latest: None,
                raw_channel: channels.len() - 1,
            });
        }
        let primary = robot
            .devices
            .iter()
            .enumerate()
            .max_by(|a, b| {
                a.1.spec
                    .rate_hz
                    .total_cmp(&b.1.spec.rate_hz)
                    .then(b.0.cmp(&a.0))
            })
            .map_or(0, |(i, _)| i);
        let period = Duration::from_secs_f64(1.0 / robot.file.rate_hz);
        Ok(Ros2Robot {
            node,
            robot,
            opts,
            poll,
            events: Events::with_capacity(64),
            devices,
            tactile,
            primary,
            period,
            channels,
            t0: None,
            cycle_stamp: None,
            cycle_fresh: false,
            cycle_received: None,
            last_cycle: None,
            missed: false,
            raw: Vec::new(),
            dropped: 0,
        })
    }

    /// Whether every command publisher has a subscriber (the robot's drivers are up).
    pub fn commands_matched(&self) -> bool {
        self.devices.iter().all(|d| match &d.command {
            CommandPub::Array(p) => self.node.subscribers(p) > 0,
            CommandPub::Effort(p) => self.node.subscribers(p) > 0,
        })
    }

    /// Moves everything that has arrived into the queues.
    fn drain(&mut self) -> Result<(), RobotError> {
        for (k, d) in self.devices.iter_mut().enumerate() {
            loop {
                match d.sub.take() {
                    Ok(Some((msg, _))) => d.queue.push_back(msg),
                    Ok(None) => break,
                    Err(e) => {
                        return Err(RobotError::dds(
                            format!("reading {}", self.robot.devices[k].spec.state_topic),
                            e,
                        ))
                    }
                }
            }
        }
        for (k, t) in self.tactile.iter_mut().enumerate() {
            loop {
                match t.sub.take() {
                    Ok(Some((msg, _))) => t
                        .queue
                        .push_back(msg.data.iter().map(|&x| f64::from(x)).collect()),
                    Ok(None) => break,
                    Err(e) => {
                        return Err(RobotError::dds(
                            format!("reading {}", self.robot.file.tactile[k].topic),
                            e,
                        ))
                    }
                }
            }
        }
        Ok(())
    }

    /// Waits up to `timeout` for any message.
    fn wait(&mut self, timeout: Duration) -> Result<(), RobotError> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
            Err(e) => Err(RobotError::dds("poll", e)),
        }
    }

    /// Takes one queued state into a device's `latest` (a stamp that does not advance is
    /// not fresh); returns whether it was fresh. Joints the message lacks read as NaN;
    /// velocities the message lacks are differences of positions.
    fn accept(&mut self, k: usize, msg: JointState, now: Instant) -> bool {
        let spec = &self.robot.devices[k].spec;
        let d = &mut self.devices[k];
        let stamp = msg.header.stamp.nanos();
        if self.opts.log_raw {
            self.raw.push(RawMessage {
                channel: d.raw_channel,
                t: 0.0,
                json: joint_state_json(&msg),
            });
        }
        if d.latest.as_ref().is_some_and(|l| stamp <= l.stamp) {
            return false;
        }
        if d.names != msg.name {
            d.names.clone_from(&msg.name);
            d.index = spec
                .joints
                .iter()
                .map(|j| msg.name.iter().position(|m| m == j))
                .collect();
            if d.latest.is_none() {
                d.absent = spec
                    .joints
                    .iter()
                    .zip(&d.index)
                    .filter(|(_, i)| i.is_none())
                    .map(|(j, _)| j.clone())
                    .collect();
            }
        }
        let pick =
            |v: &[f64], i: Option<usize>| i.and_then(|i| v.get(i).copied()).unwrap_or(f64::NAN);
        let q: Vec<f64> = d.index.iter().map(|&i| pick(&msg.position, i)).collect();
        let qd: Vec<f64> = if msg.velocity.len() == msg.name.len() {
            d.index.iter().map(|&i| pick(&msg.velocity, i)).collect()
        } else {
            match &d.latest {
                Some(l) => {
                    let dt = (stamp - l.stamp) as f64 * 1e-9;
                    q.iter().zip(&l.q).map(|(a, b)| (a - b) / dt).collect()
                }
                None => vec![0.0; q.len()],
            }
        };
        d.latest = Some(Latest {
            q,
            qd,
            received: now,
            stamp,
        });
        true
    }

    fn accept_tactile(&mut self, k: usize, data: Vec<f64>) {
        let t = &mut self.tactile[k];
        if self.opts.log_raw {
            self.raw.push(RawMessage {
                channel: t.raw_channel,
                t: 0.0,
                json: serde_json::json!({ "data": data }),
            });
        }
        t.latest = Some(data);
    }

    /// Lockstep: exactly the next message of every topic.
    #[expect(clippy::expect_used, reason = "an invariant, not input: checked")]
    fn next_lockstep(&mut self) -> Result<(), RobotError> {
        let deadline = Instant::now() + Duration::from_secs_f64(self.opts.lockstep_timeout);
        let first = self.cycle_stamp.is_none();
        let limit = if first {
            Instant::now() + Duration::from_secs_f64(self.opts.start_timeout)
        } else {
            deadline
        };
        loop {
            self.drain()?;
            let ready = self.devices.iter().all(|d| !d.queue.is_empty())
                && self.tactile.iter().all(|t| !t.queue.is_empty());
            if ready {
                break;
            }
            let now = Instant::now();
            if now >= limit {
                return Err(RobotError::Timeout(self.missing("in lockstep")));
            }
            self.wait((limit - now).min(Duration::from_millis(50)))?;
        }
        let now = Instant::now();
        for k in 0..self.devices.len() {
            let msg = self.devices[k].queue.pop_front().expect("checked");
            self.accept(k, msg, now);
        }
        for k in 0..self.tactile.len() {
            let data = self.tactile[k].queue.pop_front().expect("checked");
            self.accept_tactile(k, data);
        }
        Ok(())
    }

    /// Real time: waits for a fresh primary state, or one period past the last cycle.
    fn next_realtime(&mut self) -> Result<(), RobotError> {
        let start_limit = Instant::now() + Duration::from_secs_f64(self.opts.start_timeout);
        loop {
            self.drain()?;
            let now = Instant::now();
            let mut primary_fresh = false;
            for k in 0..self.devices.len() {
                while let Some(msg) = self.devices[k].queue.pop_front() {
                    let fresh = self.accept(k, msg, now);
                    primary_fresh |= fresh && k == self.primary;
                }
            }
            for k in 0..self.tactile.len() {
                while let Some(data) = self.tactile[k].queue.pop_front() {
                    self.accept_tactile(k, data);
                }
            }
            let all = self.devices.iter().all(|d| d.latest.is_some());
            match self.last_cycle {
                None => {
                    if all {
                        return Ok(());
                    }
                    if now >= start_limit {
                        return Err(RobotError::Timeout(self.missing("at the start")));
                    }
                    self.wait(Duration::from_millis(20))?;
                }
                Some(last) => {
                    let newer = self.devices[self.primary]
                        .latest
                        .as_ref()
                        .is_some_and(|l| Some(l.stamp) > self.cycle_stamp);
                    if primary_fresh || newer {
                        return Ok(());
                    }
                    // Two periods: a state that comes a little late is still waited for
                    // (one period would race the robot's own clock); after that the cycle
                    // runs on the data it has, and the guard sees its age.
                    let due = last + 2 * self.period;
                    if now >= due {
                        return Ok(());
                    }
                    self.wait(due - now)?;
                }
            }
        }
    }

    fn missing(&self, when: &str) -> String {
        let mut topics: Vec<&str> = Vec::new();
        for (k, d) in self.devices.iter().enumerate() {
            if d.latest.is_none() && d.queue.is_empty() || self.opts.lockstep && d.queue.is_empty()
            {
                topics.push(&self.robot.devices[k].spec.state_topic);
            }
        }
        for (k, t) in self.tactile.iter().enumerate() {
            if self.opts.lockstep && t.queue.is_empty() {
                topics.push(&self.robot.file.tactile[k].topic);
            }
        }
        let wait = if self.cycle_stamp.is_none() {
            self.opts.start_timeout
        } else {
            self.opts.lockstep_timeout
        };
        format!(
            "no message {when} on {} within {wait} s (is the robot up, on ROS domain {}?)",
            topics.join(", "),
            self.opts.node.domain_id
        )
    }

    /// The frame of the current latest messages.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: every device has a state before the first frame"
    )]
    fn frame(&mut self, now: Instant) -> Result<SensorFrame, RobotError> {
        let n = self.robot.spec.joints.len();
        let mut q = vec![f64::NAN; n];
        let mut qd = vec![f64::NAN; n];
        let mut age: f64 = 0.0;
        let first = self.cycle_stamp.is_none();
        for (k, d) in self.devices.iter().enumerate() {
            let spec = &self.robot.devices[k];
            if first && !d.absent.is_empty() {
                return Err(RobotError::Message {
                    topic: spec.spec.state_topic.clone(),
                    message: format!(
                        "joints of the robot file are not in the message: {} (it names {})",
                        d.absent.join(", "),
                        d.names.join(", ")
                    ),
                });
            }
            let Some(latest) = &d.latest else { continue };
            age = age.max(now.duration_since(latest.received).as_secs_f64());
            for (j, &i) in spec.model_index.iter().enumerate() {
                q[i] = latest.q[j];
                qd[i] = latest.qd[j];
            }
        }
        let primary = self.devices[self.primary]
            .latest
            .as_ref()
            .expect("every device has a state before the first frame");
        let stamp = primary.stamp;
        let t0 = *self.t0.get_or_insert(stamp);
        let t = (stamp - t0) as f64 * 1e-9;
        self.cycle_fresh = self.cycle_stamp != Some(stamp);
        self.cycle_stamp = Some(stamp);
        self.cycle_received = Some(primary.received);
        let skin = Skin::Taxels(self.tactile.iter().map(|x| x.latest.clone()).collect());
        let mut raw = std::mem::take(&mut self.raw);
        for r in &mut raw {
            r.t = t;
        }
        let (sensor_age, missed) = if self.opts.lockstep {
            (0.0, false)
        } else {
            (age, std::mem::take(&mut self.missed))
        };
        Ok(SensorFrame {
            t,
            q,
            qd,
            skin,
            sensor_age,
            deadline_missed: missed,
            raw,
        })
    }
}

fn joint_state_json(m: &JointState) -> serde_json::Value {
    serde_json::json!({
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec},
                   "frame_id": m.header.frame_id},
        "name": m.name,
        "position": m.position,
        "velocity": m.velocity,
        "effort": m.effort,
    })
}

impl Hardware for Ros2Robot {
    fn channels(&self) -> Vec<ExtraChannel> {
        if self.opts.log_raw {
            self.channels.clone()
        } else {
            Vec::new()
        }
    }

    fn sense(&mut self) -> Result<SensorFrame, RobotError> {
        if self.opts.lockstep {
            self.next_lockstep()?;
        } else {
            self.next_realtime()?;
        }
        let now = Instant::now();
        self.last_cycle = Some(now);
        self.frame(now)
    }

    fn command(&mut self, tau: &[f64], gravity: &[f64]) -> Result<(), RobotError> {
        let stamp = Time::from_nanos(self.cycle_stamp.unwrap_or(0));
        for (k, d) in self.robot.devices.iter().enumerate() {
            let values: Vec<f64> = d
                .model_index
                .iter()
                .map(|&i| {
                    if d.spec.gravity_compensated {
                        tau[i] - gravity[i]
                    } else {
                        tau[i]
                    }
                })
                .collect();
            let topic = &d.spec.command_topic;
            let sent = match &self.devices[k].command {
                CommandPub::Array(p) => publish(
                    p,
                    Float64MultiArray {
                        layout: MultiArrayLayout::vector(&d.spec.name, values.len()),
                        data: values,
                    },
                    topic,
                )?,
                CommandPub::Effort(p) => publish(
                    p,
                    JointState {
                        header: Header {
                            stamp,
                            frame_id: String::new(),
                        },
                        name: d.spec.joints.clone(),
                        position: Vec::new(),
                        velocity: Vec::new(),
                        effort: values,
                    },
                    topic,
                )?,
            };
            self.dropped += u64::from(!sent);
        }
        // A deadline is missed when our own work (model, controller, guard, sending) took
        // longer than a period after the state arrived; a cycle without a new state has no
        // deadline of its own.
        if let Some(received) = self.cycle_received {
            self.missed = self.cycle_fresh && received.elapsed() > self.period;
        }
        Ok(())
    }

    fn period(&self) -> f64 {
        self.period.as_secs_f64()
    }

    fn dropped_commands(&self) -> u64 {
        self.dropped
    }
}
