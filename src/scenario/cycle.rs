//! One guarded control cycle on measured data: the controller on palpate's model at the
//! measured state, then the safety guard. The robot bridge runs it live and the open-loop
//! replay runs it again from the log, so both compute every command the same way.
use crate::control::{ControlError, ControlInput, ControlOutput};
use crate::safety::{Guard, GuardInput, GuardState, GuardStep, Intervention};
use crate::sim::{Sim, SimError, SkinContact};

use super::Policy;

/// A cycle's measurements (model joint order).
#[derive(Debug, Clone, Copy)]
pub struct Measured<'a> {
    /// Time (s).
    pub t: f64,
    /// Joint positions (rad).
    pub q: &'a [f64],
    /// Joint velocities (rad/s).
    pub qd: &'a [f64],
    /// Age of the oldest sensor data (s).
    pub sensor_age: f64,
    /// Whether the previous cycle missed its deadline.
    pub deadline_missed: bool,
}

/// What a cycle computed; the command is the guard's ([`Guard::command`]). One `Cycle` is
/// reused from cycle to cycle ([`guarded_cycle`] refills it), so a cycle allocates nothing
/// of its own once the storage has grown to the step's contacts.
#[derive(Debug, Clone)]
pub struct Cycle {
    /// The controller's input at the measured state.
    pub input: ControlInput,
    /// The controller's output.
    pub out: ControlOutput,
    /// The controller's phase name.
    pub phase: String,
    /// Whether the controller ran: false when the measured state was not finite (the guard
    /// holds, and `input`, `out` and `phase` are a previous cycle's).
    pub controlled: bool,
    /// What the guard did.
    pub guard: GuardStep,
    /// The controller's torque the guard was given (zero without a controller output).
    pub tau_controller: Vec<f64>,
    /// The cycle's contacts (scratch).
    skin: Vec<SkinContact>,
    /// The bias torques given to the guard (scratch).
    bias: Vec<f64>,
}

impl Default for Cycle {
    fn default() -> Self {
        Self {
            input: ControlInput::default(),
            out: ControlOutput::default(),
            phase: String::new(),
            controlled: false,
            guard: GuardStep {
                state: GuardState::Starting,
                interventions: Intervention::empty(),
            },
            tau_controller: Vec::new(),
            skin: Vec::new(),
            bias: Vec::new(),
        }
    }
}

impl Cycle {
    /// The controller's input, output and phase; `None` when it did not run.
    pub fn control(&self) -> Option<(&ControlInput, &ControlOutput, &str)> {
        self.controlled
            .then_some((&self.input, &self.out, self.phase.as_str()))
    }
}

/// Why a cycle failed.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// The model rejected the measured state.
    #[error("kinematics at t = {t:.3} s: {source}")]
    Kinematics {
        /// Time.
        t: f64,
        /// The error.
        source: SimError,
    },
    /// The controller failed.
    #[error("controller failed at t = {t:.3} s: {source}")]
    Control {
        /// Time.
        t: f64,
        /// The error.
        source: ControlError,
    },
}

/// Runs the controller on `kin` (palpate's model, set to the measured state) and the guard,
/// into `cycle`. `skin` fills the cycle's contacts (world frame, emptied before the call)
/// from the model at the measured state (a robot's taxels need the link poses); it is only
/// called when the state is finite.
pub fn guarded_cycle(
    kin: &mut Sim,
    policy: &mut Policy,
    guard: &mut Guard,
    desired: &[usize],
    m: &Measured,
    skin: impl FnOnce(&Sim, &mut Vec<SkinContact>),
    cycle: &mut Cycle,
) -> Result<(), CycleError> {
    let finite = m.q.iter().chain(m.qd).all(|x| x.is_finite());
    let n = m.q.len();
    cycle.controlled = false;
    cycle.tau_controller.clear();
    cycle.bias.clear();
    if finite {
        kin.set_state(m.t, m.q, m.qd)
            .map_err(|source| CycleError::Kinematics { t: m.t, source })?;
        cycle.skin.clear();
        skin(kin, &mut cycle.skin);
        kin.control_input_into(&cycle.skin, desired, &mut cycle.input);
        policy
            .step_into(&cycle.input, &mut cycle.out, &mut cycle.phase)
            .map_err(|source| CycleError::Control { t: m.t, source })?;
        cycle.controlled = true;
        cycle
            .tau_controller
            .extend_from_slice(cycle.out.tau.as_slice());
        cycle.bias.extend_from_slice(cycle.input.bias.as_slice());
    } else {
        cycle.tau_controller.resize(n, 0.0);
        cycle.bias.resize(n, f64::NAN);
    }
    cycle.guard = guard.step(&GuardInput {
        t: m.t,
        q: m.q,
        qd: m.qd,
        bias: &cycle.bias,
        tau: &cycle.tau_controller,
        sensor_age: m.sensor_age,
        deadline_missed: m.deadline_missed,
    });
    Ok(())
}
