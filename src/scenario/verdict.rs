//! The verdict of a simulated run: whether what it measured still describes the controller
//! on its object. A run that went wrong says so: it stops, its log's footer says it did not
//! complete (`completed = false`, the reason on the log channel), and [`run`](super::run)
//! returns [`RunError::Failed`](super::RunError::Failed) with the reason and the summary
//! of the steps it ran, so that `palpate run` exits non-zero and `palpate experiment` lists
//! the run as failed, outside its tables. The rules ([`RunFailure`]):
//!
//! 1. **the safety guard latched a fault** (over-velocity, a non-finite torque, deadline
//!    misses): nobody resets it in simulation, so the rest of the run would be the hold;
//! 2. **a link's contact force exceeds `safety.max_contact_force`** (default 100 N, 200 times
//!    the controller's 0.5 N): the physics is no longer plausible, e.g. a finger wedged
//!    between two of a mesh object's convex pieces reads kilonewtons that cancel;
//! 3. **MuJoCo raised a warning** (a full contact or constraint buffer drops contacts, a bad
//!    position, velocity or acceleration was reset): the simulator says its state is not to
//!    be trusted.
//!
//! A non-finite state already stops the run ([`SimError::Diverged`](crate::sim::SimError)),
//! and so does a controller error. The verdict reads the same quantities the log records
//! (the forces of the solve the skin reads at a step, the guard's state after it), so the
//! last logged step of a failed run shows what failed. Nothing here changes a run that does
//! not fail: it reads the simulator and the guard, never writes them.
use crate::log::RunHeader;
use crate::metrics::{Summary, SummaryBuilder};
use crate::safety::{Guard, GuardOptions};
use crate::sim::{Sim, WARNING_NAMES};

/// Why a simulated run failed although nothing errored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunFailure {
    /// The safety guard latched a fault.
    #[error("the safety guard latched a fault ({fault}) at t = {t:.3} s (step {step})")]
    GuardLatched {
        /// Time of the step (s).
        t: f64,
        /// The step.
        step: u64,
        /// The fault's kinds (`over_velocity`, ...).
        fault: String,
    },
    /// A link took more force than `safety.max_contact_force`.
    #[error(
        "implausible contact force: {force:.1} N on {link} at t = {t:.3} s (step {step}), above \
         safety.max_contact_force = {bound} N"
    )]
    ContactForce {
        /// Time of the step (s).
        t: f64,
        /// The step.
        step: u64,
        /// The link's name.
        link: String,
        /// Its summed normal force (N).
        force: f64,
        /// The bound (N).
        bound: f64,
    },
    /// MuJoCo raised a warning.
    #[error("MuJoCo warning '{kind}' ({count} so far) by t = {t:.3} s (step {step})")]
    SimWarning {
        /// Time of the step (s).
        t: f64,
        /// The step.
        step: u64,
        /// The warning's kind (`contact buffer full`, ...).
        kind: String,
        /// How many of that kind so far.
        count: u64,
    },
}

impl RunFailure {
    /// The step it happened at.
    pub fn step(&self) -> u64 {
        match self {
            RunFailure::GuardLatched { step, .. }
            | RunFailure::ContactForce { step, .. }
            | RunFailure::SimWarning { step, .. } => *step,
        }
    }
}

/// A run that failed: the reason and the summary of the steps it logged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "run failed: {failure}; {} steps logged, largest contact force {:.1} N, {} steps held by the \
     guard",
    summary.steps,
    summary.max_force_n.max,
    summary.guard.held_steps
)]
pub struct FailedRun {
    /// Why.
    pub failure: RunFailure,
    /// The summary of the steps logged (what `palpate summary` gives of the log).
    pub summary: Box<Summary>,
}

/// Watches a simulated run for [`RunFailure`]s: [`Verdict::observe`] right after the skin
/// is read, [`Verdict::check`] once the step is logged.
#[derive(Debug, Clone)]
pub struct Verdict {
    bound: f64,
    link_names: Vec<String>,
    forces: Vec<f64>,
    warnings_at_start: Vec<u64>,
    warnings: Vec<u64>,
}

impl Verdict {
    /// A verdict with the bounds of `opts` for the run of `sim` (its warnings so far are
    /// the start's).
    pub fn new(opts: &GuardOptions, sim: &Sim) -> Self {
        let link_names: Vec<String> = sim.robot().links.iter().map(|l| l.name.clone()).collect();
        let warnings = sim.warning_counts();
        Verdict {
            bound: opts.max_contact_force,
            forces: vec![0.0; link_names.len()],
            link_names,
            warnings_at_start: warnings.clone(),
            warnings,
        }
    }

    /// Reads the per-link contact forces of the solve the skin has just read, and the
    /// simulator's warnings so far (allocates nothing).
    pub fn observe(&mut self, sim: &Sim) {
        sim.link_forces_into(&mut self.forces);
        for (w, n) in self.warnings.iter_mut().zip(sim.warning_counts_iter()) {
            *w = n;
        }
    }

    /// The first failure, if any, of step `step` at time `t`: what the last
    /// [`Verdict::observe`] read and the guard's state after the step.
    pub fn failure(&self, step: u64, t: f64, guard: &Guard) -> Option<RunFailure> {
        if !guard.fault().is_empty() {
            return Some(RunFailure::GuardLatched {
                t,
                step,
                fault: guard.fault().names().join(", "),
            });
        }
        let (link, force) = self
            .forces
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0), |a, (l, f)| if f > a.1 { (l, f) } else { a });
        if force > self.bound {
            return Some(RunFailure::ContactForce {
                t,
                step,
                link: self.link_names[link].clone(),
                force,
                bound: self.bound,
            });
        }
        let raised = self
            .warnings
            .iter()
            .zip(&self.warnings_at_start)
            .position(|(now, start)| now > start)?;
        Some(RunFailure::SimWarning {
            t,
            step,
            kind: WARNING_NAMES
                .get(raised)
                .copied()
                .unwrap_or("unknown")
                .to_string(),
            count: self.warnings[raised],
        })
    }

    /// [`Verdict::failure`] as the run's error, with the summary of the steps logged so far.
    pub fn check(
        &self,
        step: u64,
        t: f64,
        guard: &Guard,
        summary: &SummaryBuilder,
        header: &RunHeader,
    ) -> Result<(), FailedRun> {
        match self.failure(step, t, guard) {
            None => Ok(()),
            Some(failure) => Err(FailedRun {
                failure,
                summary: Box::new(summary.finish(header, None, false)),
            }),
        }
    }
}
