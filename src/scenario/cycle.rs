//! One guarded control cycle on measured data: the controller on palpate's model at the
//! measured state, then the safety guard. The robot bridge runs it live and the open-loop
//! replay runs it again from the log, so both compute every command the same way.
use crate::control::{ControlError, ControlInput, ControlOutput};
use crate::safety::{Guard, GuardInput, GuardStep};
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

/// What a cycle computed; the command is the guard's ([`Guard::command`]).
#[derive(Debug, Clone)]
pub struct Cycle {
    /// The controller's input, output and phase; `None` when the measured state was not
    /// finite (the controller does not run and the guard holds).
    pub control: Option<(ControlInput, ControlOutput, String)>,
    /// What the guard did.
    pub guard: GuardStep,
    /// The controller's torque the guard was given (zero without a controller output).
    pub tau_controller: Vec<f64>,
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

/// Runs the controller on `kin` (palpate's model, set to the measured state) and the guard.
/// `skin` gives the cycle's contacts in the world frame, from the model at the measured state
/// (a robot's taxels need the link poses); it is only called when the state is finite.
pub fn guarded_cycle(
    kin: &mut Sim,
    policy: &mut Policy,
    guard: &mut Guard,
    desired: &[usize],
    m: &Measured,
    skin: impl FnOnce(&Sim) -> Vec<SkinContact>,
) -> Result<Cycle, CycleError> {
    let finite = m.q.iter().chain(m.qd).all(|x| x.is_finite());
    let n = m.q.len();
    let (control, tau, bias) = if finite {
        kin.set_state(m.t, m.q, m.qd)
            .map_err(|source| CycleError::Kinematics { t: m.t, source })?;
        let contacts = skin(kin);
        let input = kin.control_input(&contacts, desired);
        let (out, phase) = policy
            .step(&input)
            .map_err(|source| CycleError::Control { t: m.t, source })?;
        let tau = out.tau.as_slice().to_vec();
        let bias = input.bias.as_slice().to_vec();
        (Some((input, out, phase)), tau, bias)
    } else {
        (None, vec![0.0; n], vec![f64::NAN; n])
    };
    let step = guard.step(&GuardInput {
        t: m.t,
        q: m.q,
        qd: m.qd,
        bias: &bias,
        tau: &tau,
        sensor_age: m.sensor_age,
        deadline_missed: m.deadline_missed,
    });
    Ok(Cycle {
        control,
        guard: step,
        tau_controller: tau,
    })
}
