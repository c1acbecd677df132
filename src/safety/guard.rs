//! [`Guard`]: the safety state machine, one call per control cycle.
use std::collections::VecDeque;

use super::{GuardOptions, JointLimits};

bitflags::bitflags! {
    /// What the guard did to a command, and why. Several may happen in one cycle.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
    pub struct Intervention: u32 {
        /// The controller's torque had a NaN or an infinity: fault.
        const NON_FINITE_TORQUE = 1;
        /// A measured joint speed exceeded `max_velocity`: fault.
        const OVER_VELOCITY = 1 << 1;
        /// More than `max_deadline_misses` within `deadline_window`: fault.
        const DEADLINE_MISSES = 1 << 2;
        /// Holding because of an earlier fault that has not been reset.
        const LATCHED = 1 << 3;
        /// The newest sensor data is older than `stale_after`: hold.
        const STALE_SENSOR = 1 << 4;
        /// The measured state has a NaN or an infinity: hold.
        const NON_FINITE_STATE = 1 << 5;
        /// Not enough cycles of fresh data yet: zero torque (hold after a stale spell).
        const START_GATING = 1 << 6;
        /// A joint's torque was clamped to its limit.
        const TORQUE_CLAMP = 1 << 7;
        /// A joint's torque change was limited.
        const TORQUE_RATE = 1 << 8;
        /// A torque that pushed a joint further past its position limit was removed.
        const JOINT_LIMIT = 1 << 9;
    }
}

impl Intervention {
    /// The interventions that latch a fault.
    pub const FAULTS: Intervention = Intervention::NON_FINITE_TORQUE
        .union(Intervention::OVER_VELOCITY)
        .union(Intervention::DEADLINE_MISSES);

    /// Names of the set flags in `snake_case`, in bit order (`torque_clamp`, ...).
    pub fn names(self) -> Vec<String> {
        self.iter_names()
            .map(|(n, _)| n.to_ascii_lowercase())
            .collect()
    }

    /// Parses names written by [`Self::names`]; unknown names are errors.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Self, String> {
        let mut v = Intervention::empty();
        for n in names {
            let upper = n.as_ref().to_ascii_uppercase();
            v |= Intervention::from_name(&upper)
                .ok_or_else(|| format!("unknown guard intervention `{}`", n.as_ref()))?;
        }
        Ok(v)
    }
}

/// The guard's state after a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum GuardState {
    /// Waiting for fresh data (zero torque, or hold after a stale spell).
    Starting,
    /// Passing the controller's torque, within the limits.
    Running,
    /// Holding: stale or non-finite sensor data.
    Holding,
    /// Holding after a fault, until [`Guard::reset`].
    Faulted,
}

impl GuardState {
    /// The name used in logs.
    pub fn name(self) -> &'static str {
        match self {
            GuardState::Starting => "starting",
            GuardState::Running => "running",
            GuardState::Holding => "holding",
            GuardState::Faulted => "faulted",
        }
    }

    /// Parses [`Self::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        [
            GuardState::Starting,
            GuardState::Running,
            GuardState::Holding,
            GuardState::Faulted,
        ]
        .into_iter()
        .find(|g| g.name() == s)
    }
}

/// One cycle's inputs. Slices are in the model's joint order.
#[derive(Debug, Clone, Copy)]
pub struct GuardInput<'a> {
    /// Time of the measurement (s).
    pub t: f64,
    /// Measured joint positions (rad).
    pub q: &'a [f64],
    /// Measured joint velocities (rad/s).
    pub qd: &'a [f64],
    /// The model's gravity and Coriolis torques at the measured state (N·m).
    pub bias: &'a [f64],
    /// The controller's torque (N·m).
    pub tau: &'a [f64],
    /// Age of the oldest sensor data this cycle used (s): 0 in simulation.
    pub sensor_age: f64,
    /// Whether the previous cycle missed its deadline.
    pub deadline_missed: bool,
}

/// What a cycle did; the command itself is [`Guard::command`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GuardStep {
    /// State after the cycle.
    pub state: GuardState,
    /// What was done to the command.
    pub interventions: Intervention,
}

/// The safety guard; see the [module documentation](super).
#[derive(Debug, Clone)]
pub struct Guard {
    opts: GuardOptions,
    limits: JointLimits,
    fault: Intervention,
    fresh_cycles: u32,
    has_run: bool,
    misses: VecDeque<f64>,
    last_t: Option<f64>,
    last_bias: Option<Vec<f64>>,
    command: Vec<f64>,
}

/// The hold command into `out`: damping `hold_damping · effort` on `qd` (none without a
/// trustworthy velocity) plus the model's gravity and Coriolis torque `bias`, clamped to the
/// torque limits. Torques are in the model's terms (the whole joint torque); a bridge to a
/// robot that compensates gravity itself takes the model's gravity out of every command,
/// the hold included, so such a robot holds with its own compensation.
pub fn hold_torque(
    opts: &GuardOptions,
    limits: &JointLimits,
    qd: Option<&[f64]>,
    bias: Option<&[f64]>,
    out: &mut [f64],
) {
    for (j, o) in out.iter_mut().enumerate() {
        let effort = limits.effort[j];
        let mut tau = 0.0;
        if let Some(b) = bias {
            tau += b[j];
        }
        if let Some(v) = qd {
            tau -= opts.hold_damping * effort * v[j];
        }
        let lim = opts.torque_scale * effort;
        *o = if tau.is_finite() {
            tau.clamp(-lim, lim)
        } else {
            0.0
        };
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Guard {
    /// A guard for a robot with these limits.
    pub fn new(opts: GuardOptions, limits: JointLimits) -> Self {
        let n = limits.len();
        Guard {
            misses: VecDeque::with_capacity(opts.max_deadline_misses as usize + 2),
            opts,
            limits,
            fault: Intervention::empty(),
            fresh_cycles: 0,
            has_run: false,
            last_t: None,
            last_bias: None,
            command: vec![0.0; n],
        }
    }

    /// The options.
    pub fn options(&self) -> &GuardOptions {
        &self.opts
    }

    /// The limits it enforces.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The model's bias torques of the last cycle with a finite state (what a hold
    /// compensates), `None` before the first.
    pub fn last_bias(&self) -> Option<&[f64]> {
        self.last_bias.as_deref()
    }

    /// The command of the last cycle (zero before the first).
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The latched fault, empty when none.
    pub fn fault(&self) -> Intervention {
        self.fault
    }

    /// Clears a latched fault; the guard starts again through start gating (holding).
    pub fn reset(&mut self) {
        self.fault = Intervention::empty();
        self.fresh_cycles = 0;
        self.misses.clear();
    }

    /// One control cycle: the command for `input` (read it with [`Self::command`]).
    ///
    /// # Panics
    /// When a slice of `input` is not as long as the robot has joints (the driver checks
    /// lengths when it decodes a message).
    pub fn step(&mut self, input: &GuardInput) -> GuardStep {
        let n = self.limits.len();
        assert!(
            input.q.len() == n
                && input.qd.len() == n
                && input.bias.len() == n
                && input.tau.len() == n,
            "guard input of the wrong length"
        );
        if !self.opts.enabled {
            self.command.copy_from_slice(input.tau);
            return GuardStep {
                state: GuardState::Running,
                interventions: Intervention::empty(),
            };
        }
        let mut iv = Intervention::empty();
        // Deadline misses within the window.
        if input.deadline_missed {
            self.misses.push_back(input.t);
        }
        while let Some(&front) = self.misses.front() {
            if input.t - front > self.opts.deadline_window {
                self.misses.pop_front();
            } else {
                break;
            }
        }
        let allowed = self.opts.max_deadline_misses as usize;
        if self.misses.len() > allowed {
            self.fault |= Intervention::DEADLINE_MISSES;
            iv |= Intervention::DEADLINE_MISSES;
            // Bounded: only the count past the limit matters, and the fault is latched.
            while self.misses.len() > allowed + 1 {
                self.misses.pop_front();
            }
        }
        // The measured state.
        let state_ok = finite(input.q) && finite(input.qd) && finite(input.bias);
        let fresh = state_ok && input.sensor_age <= self.opts.stale_after;
        if !state_ok {
            iv |= Intervention::NON_FINITE_STATE;
        } else if !fresh {
            iv |= Intervention::STALE_SENSOR;
        }
        if state_ok && input.qd.iter().any(|v| v.abs() > self.opts.max_velocity) {
            self.fault |= Intervention::OVER_VELOCITY;
            iv |= Intervention::OVER_VELOCITY;
        }
        if !finite(input.tau) {
            self.fault |= Intervention::NON_FINITE_TORQUE;
            iv |= Intervention::NON_FINITE_TORQUE;
        }
        if state_ok {
            match &mut self.last_bias {
                Some(b) => b.copy_from_slice(input.bias),
                None => self.last_bias = Some(input.bias.to_vec()),
            }
        }
        let dt = self.last_t.map(|t0| input.t - t0);
        self.last_t = Some(input.t);

        let state = if !self.fault.is_empty() {
            iv |= Intervention::LATCHED;
            self.fresh_cycles = 0;
            let qd = fresh.then_some(input.qd);
            hold_torque(
                &self.opts,
                &self.limits,
                qd,
                self.last_bias.as_deref(),
                &mut self.command,
            );
            GuardState::Faulted
        } else if !fresh {
            self.fresh_cycles = 0;
            hold_torque(
                &self.opts,
                &self.limits,
                None,
                self.last_bias.as_deref(),
                &mut self.command,
            );
            GuardState::Holding
        } else {
            self.fresh_cycles = self.fresh_cycles.saturating_add(1);
            if self.fresh_cycles < self.opts.start_cycles {
                iv |= Intervention::START_GATING;
                if self.has_run {
                    hold_torque(
                        &self.opts,
                        &self.limits,
                        Some(input.qd),
                        Some(input.bias),
                        &mut self.command,
                    );
                } else {
                    self.command.fill(0.0);
                }
                GuardState::Starting
            } else {
                self.has_run = true;
                iv |= self.limit(input, dt);
                GuardState::Running
            }
        };
        GuardStep {
            state,
            interventions: iv,
        }
    }

    /// The controller's torque within the clamp, the rate limit and the joint limits, into
    /// the command (which holds the previous cycle's command on entry).
    fn limit(&mut self, input: &GuardInput, dt: Option<f64>) -> Intervention {
        let mut iv = Intervention::empty();
        for j in 0..self.limits.len() {
            let effort = self.limits.effort[j];
            let lim = self.opts.torque_scale * effort;
            let mut tau = input.tau[j];
            if tau.abs() > lim {
                tau = tau.clamp(-lim, lim);
                iv |= Intervention::TORQUE_CLAMP;
            }
            if let Some(dt) = dt.filter(|&d| d > 0.0 && self.opts.torque_rate > 0.0) {
                let step = self.opts.torque_rate * effort * dt;
                let prev = self.command[j];
                if (tau - prev).abs() > step {
                    tau = prev + (tau - prev).clamp(-step, step);
                    iv |= Intervention::TORQUE_RATE;
                }
            }
            let q = input.q[j];
            let past_upper = q > self.limits.upper[j] + self.opts.limit_margin && tau > 0.0;
            let past_lower = q < self.limits.lower[j] - self.opts.limit_margin && tau < 0.0;
            if past_upper || past_lower {
                tau = 0.0;
                iv |= Intervention::JOINT_LIMIT;
            }
            self.command[j] = tau;
        }
        iv
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(n: usize) -> JointLimits {
        JointLimits {
            effort: vec![2.0; n],
            lower: vec![-1.0; n],
            upper: vec![1.0; n],
        }
    }

    struct Cycle {
        t: f64,
        q: Vec<f64>,
        qd: Vec<f64>,
        bias: Vec<f64>,
        tau: Vec<f64>,
        age: f64,
        missed: bool,
    }

    impl Cycle {
        fn new(n: usize, t: f64) -> Self {
            Cycle {
                t,
                q: vec![0.0; n],
                qd: vec![0.1; n],
                bias: vec![0.3; n],
                tau: vec![0.5; n],
                age: 0.0,
                missed: false,
            }
        }
        fn run(&self, g: &mut Guard) -> GuardStep {
            g.step(&GuardInput {
                t: self.t,
                q: &self.q,
                qd: &self.qd,
                bias: &self.bias,
                tau: &self.tau,
                sensor_age: self.age,
                deadline_missed: self.missed,
            })
        }
    }

    /// A guard past its start gating.
    fn started(opts: GuardOptions) -> (Guard, f64) {
        let mut g = Guard::new(opts, limits(2));
        let mut t = 0.0;
        for _ in 0..g.options().start_cycles {
            Cycle::new(2, t).run(&mut g);
            t += 0.001;
        }
        (g, t)
    }

    #[test]
    fn gates_the_start_with_zero_torque() {
        let opts = GuardOptions::default();
        let mut g = Guard::new(opts.clone(), limits(2));
        for k in 0..opts.start_cycles {
            let s = Cycle::new(2, k as f64 * 0.001).run(&mut g);
            if k + 1 < opts.start_cycles {
                assert_eq!(s.state, GuardState::Starting);
                assert!(s.interventions.contains(Intervention::START_GATING));
                assert_eq!(g.command(), &[0.0, 0.0]);
            } else {
                assert_eq!(s.state, GuardState::Running);
            }
        }
    }

    #[test]
    fn passes_a_nominal_torque_unchanged() {
        let opts = GuardOptions {
            torque_rate: 0.0,
            ..GuardOptions::default()
        };
        let (mut g, t) = started(opts);
        let s = Cycle::new(2, t).run(&mut g);
        assert_eq!(s.state, GuardState::Running);
        assert_eq!(s.interventions, Intervention::empty());
        assert_eq!(g.command(), &[0.5, 0.5]);
    }

    #[test]
    fn nan_torque_latches_a_fault_until_reset() {
        let (mut g, mut t) = started(GuardOptions::default());
        let mut c = Cycle::new(2, t);
        c.tau[1] = f64::NAN;
        let s = c.run(&mut g);
        assert_eq!(s.state, GuardState::Faulted);
        assert!(s.interventions.contains(Intervention::NON_FINITE_TORQUE));
        // Hold: bias minus damping, finite.
        let d = 0.05 * 2.0 * 0.1;
        assert_eq!(g.command(), &[0.3 - d, 0.3 - d]);
        // A good torque later does not clear it.
        t += 0.001;
        let s = Cycle::new(2, t).run(&mut g);
        assert_eq!(s.state, GuardState::Faulted);
        assert!(s.interventions.contains(Intervention::LATCHED));
        g.reset();
        t += 0.001;
        let s = Cycle::new(2, t).run(&mut g);
        assert_eq!(s.state, GuardState::Starting);
        // After a run, gating holds instead of dropping the robot.
        assert_eq!(g.command(), &[0.3 - d, 0.3 - d]);
    }

    #[test]
    fn stale_data_holds_then_regates() {
        let (mut g, t) = started(GuardOptions::default());
        let mut c = Cycle::new(2, t);
        c.age = 0.011;
        let s = c.run(&mut g);
        assert_eq!(s.state, GuardState::Holding);
        assert!(s.interventions.contains(Intervention::STALE_SENSOR));
        // No damping on a stale velocity: gravity only.
        assert_eq!(g.command(), &[0.3, 0.3]);
        let s = Cycle::new(2, t + 0.001).run(&mut g);
        assert_eq!(s.state, GuardState::Starting);
    }

    #[test]
    fn non_finite_state_holds_with_the_last_good_bias() {
        let (mut g, t) = started(GuardOptions::default());
        let mut c = Cycle::new(2, t);
        c.q[0] = f64::NAN;
        c.bias = vec![f64::NAN; 2];
        let s = c.run(&mut g);
        assert_eq!(s.state, GuardState::Holding);
        assert!(s.interventions.contains(Intervention::NON_FINITE_STATE));
        assert_eq!(g.command(), &[0.3, 0.3]);
    }

    #[test]
    fn clamps_and_rate_limits() {
        let (mut g, t) = started(GuardOptions {
            torque_rate: 200.0,
            ..GuardOptions::default()
        });
        // The first running cycle ramped from zero: 200 · 2 N·m/s · 1 ms = 0.4 N·m.
        assert!(g.command().iter().all(|&x| (x - 0.4).abs() < 1e-9));
        let mut c = Cycle::new(2, t);
        c.tau = vec![5.0, -5.0];
        let s = c.run(&mut g);
        assert!(s.interventions.contains(Intervention::TORQUE_CLAMP));
        assert!(s.interventions.contains(Intervention::TORQUE_RATE));
        assert!((g.command()[0] - 0.8).abs() < 1e-9);
        assert!((g.command()[1] - 0.0).abs() < 1e-9);
        for k in 1..20 {
            c.t = t + k as f64 * 0.001;
            c.run(&mut g);
        }
        assert_eq!(g.command(), &[2.0, -2.0]);
    }

    #[test]
    fn no_push_past_a_joint_limit() {
        let opts = GuardOptions {
            torque_rate: 0.0,
            ..GuardOptions::default()
        };
        let (mut g, t) = started(opts);
        let mut c = Cycle::new(2, t);
        c.q = vec![1.05, -1.05];
        c.tau = vec![0.5, 0.5];
        let s = c.run(&mut g);
        assert!(s.interventions.contains(Intervention::JOINT_LIMIT));
        // Joint 0 is past its upper limit and pushed up: removed. Joint 1 is past its lower
        // limit and pushed back up: kept.
        assert_eq!(g.command(), &[0.0, 0.5]);
    }

    #[test]
    fn over_velocity_faults() {
        let (mut g, t) = started(GuardOptions::default());
        let mut c = Cycle::new(2, t);
        c.qd[1] = -12.5;
        let s = c.run(&mut g);
        assert_eq!(s.state, GuardState::Faulted);
        assert!(s.interventions.contains(Intervention::OVER_VELOCITY));
    }

    #[test]
    fn deadline_misses_fault_past_the_limit_within_the_window() {
        let opts = GuardOptions {
            max_deadline_misses: 3,
            deadline_window: 0.01,
            ..GuardOptions::default()
        };
        // Misses spread wider than the window never fault.
        let (mut g, mut t) = started(opts.clone());
        for _ in 0..20 {
            let mut c = Cycle::new(2, t);
            c.missed = true;
            assert_ne!(c.run(&mut g).state, GuardState::Faulted);
            t += 0.004;
        }
        // Four within 10 ms do.
        let (mut g, mut t) = started(opts);
        let mut last = None;
        for _ in 0..4 {
            let mut c = Cycle::new(2, t);
            c.missed = true;
            last = Some(c.run(&mut g));
            t += 0.001;
        }
        let s = last.unwrap();
        assert_eq!(s.state, GuardState::Faulted);
        assert!(s.interventions.contains(Intervention::DEADLINE_MISSES));
    }

    #[test]
    fn disabled_guard_passes_everything() {
        let mut g = Guard::new(GuardOptions::absent(), limits(2));
        let mut c = Cycle::new(2, 0.0);
        c.tau = vec![9.0, f64::NAN];
        let s = c.run(&mut g);
        assert_eq!(s.state, GuardState::Running);
        assert_eq!(g.command()[0], 9.0);
        assert!(g.command()[1].is_nan());
    }

    #[test]
    fn intervention_names_round_trip() {
        let iv = Intervention::TORQUE_CLAMP | Intervention::STALE_SENSOR;
        let names = iv.names();
        assert_eq!(names, vec!["stale_sensor", "torque_clamp"]);
        assert_eq!(Intervention::from_names(&names).unwrap(), iv);
        assert!(Intervention::from_names(&["bogus"]).is_err());
    }
}
