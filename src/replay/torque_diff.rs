//! [`TorqueDiff`]: how far replayed torques are from logged ones, per joint and per phase.
use std::collections::BTreeMap;

use serde::Serialize;

/// Maximum and RMS difference of one joint's torque over the replayed steps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointDiff {
    /// Joint name.
    pub joint: String,
    /// Largest |τ_replayed − τ_logged| (N·m).
    pub max: f64,
    /// Root mean square of the difference (N·m).
    pub rms: f64,
}

/// The differences over the steps of one phase (as logged).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseDiff {
    /// Phase name.
    pub phase: String,
    /// Steps of this phase.
    pub steps: u64,
    /// Largest difference over every joint (N·m).
    pub max: f64,
    /// RMS over every joint and step (N·m).
    pub rms: f64,
    /// Joint with the largest difference.
    pub worst_joint: String,
}

/// The first step whose torque differs by more than the tolerance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstDifference {
    /// Step index.
    pub step: u64,
    /// Time (s).
    pub t: f64,
    /// Joint name.
    pub joint: String,
    /// Logged torque (N·m).
    pub logged: f64,
    /// Replayed torque (N·m).
    pub replayed: f64,
}

/// The comparison of two torque streams, built step by step with [`TorqueDiff::push`].
///
/// Non-finite torques compare by their bits: a NaN that replays as the same NaN is no
/// difference, any other change involving a non-finite value counts as an infinite one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TorqueDiff {
    /// Steps compared.
    pub steps: u64,
    /// Steps whose torques are not bit-identical.
    pub steps_differing: u64,
    /// Largest difference over every joint and step (N·m).
    pub max: f64,
    /// RMS over every joint and step (N·m).
    pub rms: f64,
    /// Per joint, in the robot's joint order.
    pub joints: Vec<JointDiff>,
    /// Per phase, sorted by name.
    pub phases: Vec<PhaseDiff>,
    /// The first difference above the tolerance.
    pub first_difference: Option<FirstDifference>,
    /// The tolerance of [`Self::first_difference`] (N·m).
    pub tolerance: f64,
    #[serde(skip)]
    sq: Vec<f64>,
    #[serde(skip)]
    phase_acc: BTreeMap<String, (u64, f64, f64, usize)>,
}

fn difference(a: f64, b: f64) -> f64 {
    if a.to_bits() == b.to_bits() {
        0.0
    } else if a.is_finite() && b.is_finite() {
        (a - b).abs()
    } else {
        f64::INFINITY
    }
}

impl TorqueDiff {
    /// An empty comparison over joints with these names.
    pub fn new(joints: Vec<String>, tolerance: f64) -> Self {
        let n = joints.len();
        TorqueDiff {
            steps: 0,
            steps_differing: 0,
            max: 0.0,
            rms: 0.0,
            joints: joints
                .into_iter()
                .map(|joint| JointDiff {
                    joint,
                    max: 0.0,
                    rms: 0.0,
                })
                .collect(),
            phases: Vec::new(),
            first_difference: None,
            tolerance,
            sq: vec![0.0; n],
            phase_acc: BTreeMap::new(),
        }
    }

    /// Adds one step. `logged` and `replayed` have one entry per joint (extra entries of
    /// the longer one are ignored; the replay checks the sizes).
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: inserted above when missing"
    )]
    pub fn push(&mut self, step: u64, t: f64, phase: &str, logged: &[f64], replayed: &[f64]) {
        self.steps += 1;
        let mut any = false;
        // The phase's entry, its name allocated only the first time it is seen.
        if !self.phase_acc.contains_key(phase) {
            self.phase_acc.insert(phase.to_string(), (0, 0.0, 0.0, 0));
        }
        let acc = self
            .phase_acc
            .get_mut(phase)
            .expect("inserted above when missing");
        acc.0 += 1;
        for (j, (&a, &b)) in logged.iter().zip(replayed).enumerate().take(self.sq.len()) {
            let d = difference(a, b);
            if a.to_bits() != b.to_bits() {
                any = true;
            }
            let jd = &mut self.joints[j];
            jd.max = jd.max.max(d);
            self.sq[j] += d * d;
            if d > acc.1 {
                acc.1 = d;
                acc.3 = j;
            }
            acc.2 += d * d;
            if d > self.tolerance && self.first_difference.is_none() {
                self.first_difference = Some(FirstDifference {
                    step,
                    t,
                    joint: jd.joint.clone(),
                    logged: a,
                    replayed: b,
                });
            }
        }
        if any {
            self.steps_differing += 1;
        }
    }

    /// Finishes the RMS figures and the per-phase table.
    pub fn finish(mut self) -> Self {
        let n = self.steps.max(1) as f64;
        let mut total = 0.0;
        for (jd, &s) in self.joints.iter_mut().zip(&self.sq) {
            jd.rms = (s / n).sqrt();
            total += s;
        }
        let joints = self.joints.len().max(1) as f64;
        self.rms = (total / (n * joints)).sqrt();
        self.max = self.joints.iter().map(|j| j.max).fold(0.0, f64::max);
        self.phases = self
            .phase_acc
            .iter()
            .map(|(phase, &(steps, max, sq, worst))| PhaseDiff {
                phase: phase.clone(),
                steps,
                max,
                rms: (sq / (steps.max(1) as f64 * joints)).sqrt(),
                worst_joint: self
                    .joints
                    .get(worst)
                    .map(|j| j.joint.clone())
                    .unwrap_or_default(),
            })
            .collect();
        self
    }

    /// Whether every compared torque is bit-identical.
    pub fn identical(&self) -> bool {
        self.steps_differing == 0
    }

    /// Whether no torque differs by more than the tolerance.
    pub fn within_tolerance(&self) -> bool {
        self.first_difference.is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_and_rms_per_joint_and_phase() {
        let mut d = TorqueDiff::new(vec!["a".into(), "b".into()], 0.0);
        d.push(0, 0.0, "approach", &[1.0, 2.0], &[1.0, 2.0]);
        d.push(1, 0.001, "explore", &[1.0, 2.0], &[1.5, 2.0]);
        d.push(2, 0.002, "explore", &[1.0, 2.0], &[1.0, 0.5]);
        let d = d.finish();
        assert_eq!(d.steps, 3);
        assert_eq!(d.steps_differing, 2);
        assert_eq!(d.joints[0].max, 0.5);
        assert_eq!(d.joints[1].max, 1.5);
        assert!((d.joints[0].rms - (0.25f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((d.joints[1].rms - (2.25f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((d.rms - (2.5f64 / 6.0).sqrt()).abs() < 1e-15);
        assert_eq!(d.max, 1.5);
        assert_eq!(d.phases.len(), 2);
        assert_eq!(d.phases[0].phase, "approach");
        assert_eq!(d.phases[0].max, 0.0);
        assert_eq!(d.phases[1].max, 1.5);
        assert_eq!(d.phases[1].worst_joint, "b");
        assert!((d.phases[1].rms - (2.5f64 / 4.0).sqrt()).abs() < 1e-15);
        let first = d.first_difference.as_ref().unwrap();
        assert_eq!((first.step, first.joint.as_str()), (1, "a"));
        assert!(!d.identical());
    }

    #[test]
    fn tolerance_and_non_finite_values() {
        let mut d = TorqueDiff::new(vec!["a".into()], 0.1);
        d.push(0, 0.0, "p", &[f64::NAN], &[f64::NAN]);
        d.push(1, 0.0, "p", &[1.0], &[1.05]);
        let d2 = d.clone().finish();
        assert!(d2.within_tolerance());
        assert!(!d2.identical());
        d.push(2, 0.0, "p", &[1.0], &[f64::NAN]);
        let d = d.finish();
        assert_eq!(d.max, f64::INFINITY);
        assert_eq!(d.first_difference.unwrap().step, 2);
    }
}
