//! [`GuardOptions`]: every threshold of the safety guard, with its default (the `[safety]`
//! table of a run's configuration, `--set safety.KEY=VALUE`).
use serde::{Deserialize, Serialize};

/// Options of the safety guard. Defaults are chosen so that the nominal simulated runs change
/// only by the start gating (the book's "Running on a robot" chapter gives the counts), while
/// a fault is caught within a few control cycles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuardOptions {
    /// Whether the guard runs at all. Logs written before the guard existed replay with it
    /// off; turning it off for a robot is refused by the bridge.
    pub enabled: bool,
    /// Torque clamp, as a fraction of each joint's effort limit (1: the actuator's limit).
    pub torque_scale: f64,
    /// Largest torque change per second, as a multiple of the joint's effort limit (500: the
    /// whole range in 2 ms; 200 would already smooth 8 % of Exp 1's steps, where contacts
    /// switch the force task on and off). 0 turns the rate limit off.
    pub torque_rate: f64,
    /// A joint this far past a position limit (rad) gets no torque that pushes it further.
    pub limit_margin: f64,
    /// Measured joint speed above which the guard faults (rad/s, every joint).
    pub max_velocity: f64,
    /// Sensor data older than this (s) holds the robot (the stale-sensor watchdog).
    pub stale_after: f64,
    /// Deadline misses tolerated within [`Self::deadline_window`] before the guard faults.
    pub max_deadline_misses: u32,
    /// Window of the deadline-miss count (s).
    pub deadline_window: f64,
    /// Cycles of fresh data needed before any torque is sent, at the start and after a hold
    /// for stale data.
    pub start_cycles: u32,
    /// Damping of the hold command, as a multiple of each joint's effort limit
    /// (N·m·s/rad per N·m: 0.05 gives 8.8 N·m·s/rad on the arm's first joint, 0.035 on a
    /// finger).
    pub hold_damping: f64,
    /// Largest normal force one link may take in a simulated run (N, summed over the link's
    /// contacts, what the perfect skin reports; default 100). Above it the physics is no
    /// longer plausible (a link wedged inside the object's convex pieces reads kilonewtons)
    /// and the run fails ([`crate::scenario::verdict`]); `inf` turns the check off. Not
    /// enforced on a robot, whose skin does not measure newtons.
    #[serde(skip_serializing_if = "is_default_max_contact_force")]
    pub max_contact_force: f64,
}

/// Default of [`GuardOptions::max_contact_force`] (N).
pub const DEFAULT_MAX_CONTACT_FORCE: f64 = 100.0;

/// Whether `f` is the default bound, which the options' TOML leaves out: the options text
/// of every log written before the bound existed stays what it was.
fn is_default_max_contact_force(f: &f64) -> bool {
    *f == DEFAULT_MAX_CONTACT_FORCE
}

impl Default for GuardOptions {
    fn default() -> Self {
        GuardOptions {
            enabled: true,
            torque_scale: 1.0,
            torque_rate: 500.0,
            limit_margin: 0.02,
            max_velocity: 12.0,
            stale_after: 0.01,
            max_deadline_misses: 50,
            deadline_window: 1.0,
            start_cycles: 10,
            hold_damping: 0.05,
            max_contact_force: DEFAULT_MAX_CONTACT_FORCE,
        }
    }
}

impl GuardOptions {
    /// The options of a log written before the guard existed: off.
    pub fn absent() -> Self {
        GuardOptions {
            enabled: false,
            ..GuardOptions::default()
        }
    }

    /// Checks ranges; the message names the first bad option.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("safety.torque_scale", self.torque_scale),
            ("safety.max_velocity", self.max_velocity),
            ("safety.stale_after", self.stale_after),
            ("safety.deadline_window", self.deadline_window),
        ];
        for (name, v) in positive {
            if !(v > 0.0) || !v.is_finite() {
                return Err(format!("{name} must be a positive number, got {v}"));
            }
        }
        let non_negative = [
            ("safety.torque_rate", self.torque_rate),
            ("safety.limit_margin", self.limit_margin),
            ("safety.hold_damping", self.hold_damping),
        ];
        for (name, v) in non_negative {
            if !(v >= 0.0) || !v.is_finite() {
                return Err(format!("{name} must be a number >= 0, got {v}"));
            }
        }
        if !(self.max_contact_force > 0.0) {
            return Err(format!(
                "safety.max_contact_force must be a positive number of newtons (inf: no \
                 bound), got {}",
                self.max_contact_force
            ));
        }
        if self.torque_scale > 1.0 {
            return Err(format!(
                "safety.torque_scale is {}; more than the actuators' limits (1) is not allowed",
                self.torque_scale
            ));
        }
        Ok(())
    }
}

/// Per-joint limits the guard enforces, in the model's joint order.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    /// Effort limit (N·m).
    pub effort: Vec<f64>,
    /// Lower position limit (rad); `-inf` for an unlimited joint.
    pub lower: Vec<f64>,
    /// Upper position limit (rad); `+inf` for an unlimited joint.
    pub upper: Vec<f64>,
}

impl JointLimits {
    /// The limits of a robot model.
    pub fn of_robot(robot: &crate::model::RobotSpec) -> Self {
        let j = &robot.joints;
        JointLimits {
            effort: j.iter().map(|j| j.effort).collect(),
            lower: j
                .iter()
                .map(|j| {
                    if j.limited {
                        j.lower
                    } else {
                        f64::NEG_INFINITY
                    }
                })
                .collect(),
            upper: j
                .iter()
                .map(|j| if j.limited { j.upper } else { f64::INFINITY })
                .collect(),
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.effort.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.effort.is_empty()
    }
}
