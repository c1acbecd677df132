//! [`SimRobot`]: the in-process MuJoCo world as a [`Hardware`] backend. The run loop drives
//! it exactly as it drives the ROS 2 bridge, so the boundary itself is tested without DDS,
//! and `palpate simhw` steps the same world behind ROS 2.
use super::hardware::{Hardware, SensorFrame, Skin};
use super::RobotError;
use crate::sim::Sim;

/// The in-process simulated robot: each [`Hardware::sense`] reads the skin and computes the
/// state at the current step, each [`Hardware::command`] applies the torque and steps.
pub struct SimRobot {
    sim: Sim,
    period: f64,
    /// Whether a command is owed for the last frame (sense and command alternate).
    sensed: bool,
}

impl SimRobot {
    /// Wraps a simulation already in its start state.
    pub fn new(sim: Sim) -> Self {
        let period = sim.model().opt().timestep;
        SimRobot {
            sim,
            period,
            sensed: false,
        }
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The simulation, to change it between cycles (object wrench, ...).
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }
}

impl Hardware for SimRobot {
    fn sense(&mut self) -> Result<SensorFrame, RobotError> {
        if self.sensed {
            return Err(RobotError::Timeout(
                "sense called twice without a command in between".into(),
            ));
        }
        let skin = self.sim.read_skin();
        self.sim.step1();
        let snap = self.sim.snapshot();
        self.sensed = true;
        Ok(SensorFrame {
            t: snap.t,
            q: snap.q,
            qd: snap.qd,
            skin: Skin::Contacts(skin),
            sensor_age: 0.0,
            deadline_missed: false,
            raw: Vec::new(),
        })
    }

    /// Applies `tau` and finishes the step; a command without a frame before it (the run
    /// loop's last, parting command) only sets the actuators.
    fn command(&mut self, tau: &[f64], _gravity: &[f64]) -> Result<(), RobotError> {
        self.sim.apply(tau)?;
        if self.sensed {
            self.sim.step2()?;
            self.sensed = false;
        }
        Ok(())
    }

    fn period(&self) -> f64 {
        self.period
    }
}
