//! Errors of the simulation driver.

/// Why the simulation could not be set up or went on.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The model lacks a joint, actuator, body or site the robot spec names.
    #[error("model has no {kind} named '{name}'")]
    Missing {
        /// Kind of MuJoCo object.
        kind: &'static str,
        /// Its name.
        name: String,
    },
    /// The joint is not a hinge (palpate robots only have hinges).
    #[error("joint '{0}' is not a hinge")]
    NotHinge(String),
    /// A vector had the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Actual size.
        got: usize,
    },
    /// A state given to [`super::Sim::set_state`] holds a NaN or an infinity.
    #[error("state at t = {t} s is not finite")]
    NonFinite {
        /// Time of the state.
        t: f64,
    },
    /// The simulation diverged (non-finite state).
    #[error("simulation diverged at t = {t:.3} s (non-finite state)")]
    Diverged {
        /// Simulation time.
        t: f64,
    },
}
