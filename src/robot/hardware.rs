//! The hardware boundary: what the robot run loop needs from a robot, simulated or real.
//! A backend delivers one [`SensorFrame`] per control cycle and takes one torque command;
//! kinematics and dynamics come from palpate's model at the measured state, never from the
//! backend, so the controller sees the same kind of input from every backend (and from a
//! replay of its log).
use crate::log::ExtraChannel;
use crate::sim::SkinContact;

/// What the tactile sensors report this cycle.
#[derive(Debug, Clone, PartialEq)]
pub enum Skin {
    /// Contacts in the world frame, one per link (the in-process simulation's skin).
    Contacts(Vec<SkinContact>),
    /// The latest reading of each tactile topic of the robot file, in file order (`None`
    /// until the first message): taxel values decoded with the robot file's patches.
    Taxels(Vec<Option<Vec<f64>>>),
}

/// A raw message the backend received, for the log: the index of its channel among
/// [`Hardware::channels`], its time (s, on the run's clock) and its content.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    /// Index into [`Hardware::channels`].
    pub channel: usize,
    /// Receipt time on the run's clock (s).
    pub t: f64,
    /// The message as JSON.
    pub json: serde_json::Value,
}

/// One cycle's measurements, in the model's joint order.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFrame {
    /// Time of the joint-state measurement on the run's clock (s, 0 at the first frame's
    /// measurement for a robot; the simulation time in simulation).
    pub t: f64,
    /// Joint positions (rad); NaN where the robot sent none.
    pub q: Vec<f64>,
    /// Joint velocities (rad/s).
    pub qd: Vec<f64>,
    /// Tactile readings.
    pub skin: Skin,
    /// Age of the oldest joint-state data this cycle uses, measured by the backend on its
    /// own clock (s); 0 in simulation and in lockstep.
    pub sensor_age: f64,
    /// Whether the previous cycle's command left later than one control period after its
    /// sensor data arrived.
    pub deadline_missed: bool,
    /// Raw messages received since the last frame (empty when the backend logs none).
    pub raw: Vec<RawMessage>,
}

/// A robot the run loop can drive.
pub trait Hardware {
    /// The channels the backend's raw messages go to in the log.
    fn channels(&self) -> Vec<ExtraChannel> {
        Vec::new()
    }

    /// Waits for the next cycle's measurements.
    fn sense(&mut self) -> Result<SensorFrame, super::RobotError>;

    /// Sends the guarded torque (N·m, model order, the whole joint torque) computed from the
    /// last frame; `gravity` is the model's gravity torque at that frame's state, which the
    /// backend leaves out for devices that compensate gravity themselves.
    fn command(&mut self, tau: &[f64], gravity: &[f64]) -> Result<(), super::RobotError>;

    /// The backend's control period (s).
    fn period(&self) -> f64;

    /// Commands that could not be sent (a robot that does not keep up); 0 by default.
    fn dropped_commands(&self) -> u64 {
        0
    }
}
