//! What drives the robot in a run: the active controller on the whole robot (Exp 1 and 3),
//! or, for Exp 2 and Exp 4, the position-controlled arm with a hand controller (active on
//! the hand alone, or a baseline). Every policy returns a full-robot
//! [`ControlOutput`] so the log looks the same whatever drove the run.
use nalgebra::{DVector, Matrix3, Vector3};

use super::exp2::{CupDriver, CupPhase};
use super::exp4::GraspPlan;

use crate::control::{
    arm_pose_torque, joint_pd, ArmPoseOptions, ContactSets, ControlError, ControlInput,
    ControlOutput, Controller, DesiredPoint, Enclose, Phase, Structure, SubChain,
};
use crate::log::DynamicsFrame;

/// How the hand is controlled under a position-controlled arm.
#[derive(Debug, Clone)]
pub enum HandPolicy {
    /// The multi-contact controller on the hand alone.
    Active(Box<Controller>, SubChain),
    /// A joint PD to the rest posture with these gains.
    Pd {
        /// P gain (N·m/rad).
        kp: f64,
        /// D gain (N·m·s/rad).
        kd: f64,
    },
}

/// The policy of a run.
#[derive(Debug, Clone)]
pub enum Policy {
    /// The multi-contact controller on the whole robot.
    Whole(Box<Controller>),
    /// Exp 2: position-controlled arm, hand policy.
    Cup(Box<CupPolicy>),
    /// Exp 4: position-controlled arm holding the hand still, grasping hand.
    Grasp(Box<GraspPolicy>),
}

/// How the hand grasps in Exp 4.
#[derive(Debug, Clone)]
pub enum GraspHand {
    /// The multi-contact controller on the hand alone, desired points moving along the
    /// opposition.
    Active(Box<Controller>, SubChain),
    /// Enclose1 or Enclose2.
    Enclose(Enclose),
}

/// The parts of the Exp 4 policy.
#[derive(Debug, Clone)]
pub struct GraspPolicy {
    /// The grasp's timeline and hand pose.
    pub plan: GraspPlan,
    /// The hand's controller.
    pub hand: GraspHand,
    /// The whole robot's structure (for the logged sets).
    pub structure: Structure,
    /// Arm posture for the null space (the start posture).
    pub posture: Vec<f64>,
}

/// The parts of the Exp 2 policy.
#[derive(Debug, Clone)]
pub struct CupPolicy {
    /// The reference generator.
    pub driver: CupDriver,
    /// The hand's controller.
    pub hand: HandPolicy,
    /// The whole robot's structure (for the logged sets).
    pub structure: Structure,
    /// Arm gains.
    pub arm: ArmPoseOptions,
    /// Arm posture for the null space (the start posture).
    pub posture: Vec<f64>,
}

impl Policy {
    /// One step; also returns the phase name for the log.
    pub fn step(&mut self, input: &ControlInput) -> Result<(ControlOutput, String), ControlError> {
        let mut out = ControlOutput::default();
        let mut phase = String::new();
        self.step_into(input, &mut out, &mut phase)?;
        Ok((out, phase))
    }

    /// One step into `out` and `phase` (the phase name for the log), reusing their
    /// storage: the whole-robot controller then allocates nothing
    /// ([`Controller::step_into`]); the hand policies still build their outputs afresh.
    pub fn step_into(
        &mut self,
        input: &ControlInput,
        out: &mut ControlOutput,
        phase: &mut String,
    ) -> Result<(), ControlError> {
        phase.clear();
        match self {
            Policy::Whole(c) => {
                c.step_into(input, out)?;
                phase.push_str(out.phase.name());
            }
            Policy::Cup(cup) => {
                let CupPolicy {
                    driver,
                    hand,
                    structure,
                    arm,
                    posture,
                } = &mut **cup;
                let (ref_pos, ref_rot) = driver.step(input.t, &input.contacts);
                let mut hand_out = match hand {
                    HandPolicy::Active(ctrl, sub) => {
                        active_hand(ctrl, sub, input, &ref_pos, &ref_rot)?
                    }
                    HandPolicy::Pd { kp, kd } => {
                        let n = input.q.len();
                        let tau_r = joint_pd(input, structure.n_arm..n, &structure.rest, *kp, *kd);
                        pd_hand(tau_r, input, structure, &ref_pos, &ref_rot)
                    }
                };
                add_arm(
                    &mut hand_out,
                    input,
                    structure.n_arm,
                    &ref_pos,
                    &ref_rot,
                    posture,
                    arm,
                )?;
                *out = hand_out;
                phase.push_str(driver.phase().name());
            }
            Policy::Grasp(g) => {
                let GraspPolicy {
                    plan,
                    hand,
                    structure,
                    posture,
                } = &mut **g;
                let (ref_pos, ref_rot) = (plan.hand.pos, plan.hand.rot);
                phase.push_str(&plan.schedule.phase(input.t).name);
                // Every hand holds its preshape until the closing starts (after `settle`).
                let closing = input.t >= plan.schedule.phases[0].end;
                let mut hand_out = match hand {
                    GraspHand::Active(ctrl, sub) if !closing => {
                        // No desired point yet: K is every hand joint, at the preshape.
                        let mut held = input.clone();
                        held.desired.clear();
                        active_hand(ctrl, sub, &held, &ref_pos, &ref_rot)?
                    }
                    GraspHand::Active(ctrl, sub) => {
                        active_hand(ctrl, sub, input, &ref_pos, &ref_rot)?
                    }
                    GraspHand::Enclose(e) => {
                        let links: Vec<usize> = input.contacts.iter().map(|c| c.link).collect();
                        if closing {
                            e.step(input.t, &links);
                        }
                        let n = input.q.len();
                        let tau_r = e.torque(&input.q, &input.qd, structure.n_arm..n);
                        pd_hand(tau_r, input, structure, &ref_pos, &ref_rot)
                    }
                };
                add_arm(
                    &mut hand_out,
                    input,
                    structure.n_arm,
                    &ref_pos,
                    &ref_rot,
                    posture,
                    &plan.opts.arm,
                )?;
                *out = hand_out;
            }
        }
        Ok(())
    }

    /// Whether the scenario the policy drives is over at time `t` (Exp 2: the hand is back
    /// above the cup; Exp 4: the schedule has ended). The whole-robot controller explores
    /// until the run's duration ends.
    pub fn finished(&self, t: f64) -> bool {
        match self {
            Policy::Cup(cup) => cup.driver.phase() == CupPhase::Done,
            Policy::Grasp(g) => t >= g.plan.schedule.end(),
            Policy::Whole(_) => false,
        }
    }

    /// The dynamics record of a step. For the whole robot: M and the contact rows. For Exp 2
    /// with the active hand: the hand's block of M and the hand's rows (the arm is the
    /// hand's fixed base there, so the null-space property holds for that sub-robot).
    pub fn dynamics(&self, step: u64, input: &ControlInput, out: &ControlOutput) -> DynamicsFrame {
        match self {
            Policy::Cup(cup) => match &cup.hand {
                HandPolicy::Active(_, sub) => {
                    let mut f = super::dynamics_frame(step, &sub.restrict(input), out);
                    f.n_tau0 = f.n_tau0[cup.structure.n_arm..].to_vec();
                    f
                }
                HandPolicy::Pd { .. } => super::dynamics_frame(step, input, out),
            },
            Policy::Grasp(g) => match &g.hand {
                GraspHand::Active(_, sub) => {
                    let mut f = super::dynamics_frame(step, &sub.restrict(input), out);
                    f.n_tau0 = f.n_tau0[g.structure.n_arm..].to_vec();
                    f
                }
                GraspHand::Enclose(_) => super::dynamics_frame(step, input, out),
            },
            Policy::Whole(_) => super::dynamics_frame(step, input, out),
        }
    }
}

/// The active controller on the hand sub-chain, its output expanded to the whole robot
/// (arm entries zero, to be filled by [`add_arm`]).
fn active_hand(
    ctrl: &mut Controller,
    sub: &SubChain,
    input: &ControlInput,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
) -> Result<ControlOutput, ControlError> {
    let n = input.q.len();
    let links: Vec<usize> = input.contacts.iter().map(|c| c.link).collect();
    let h = ctrl.step(&sub.restrict(input))?;
    let sets = ContactSets {
        c_and_d: sub.expand_links(&h.sets.c_and_d),
        c_minus_d: {
            // Contacts on the arm are outside the hand's sets: undesired.
            let mut v = sub.expand_links(&h.sets.c_minus_d);
            v.extend(links.iter().filter(|&&l| sub.sub_link(l).is_none()));
            v.sort_unstable();
            v
        },
        d_minus_c: sub.expand_links(&h.sets.d_minus_c),
        k: sub.expand_joints(&h.sets.k),
    };
    Ok(ControlOutput {
        tau: sub.expand(&h.tau),
        tau_c: sub.expand(&h.tau_c),
        tau_d: sub.expand(&h.tau_d),
        tau_r: sub.expand(&h.tau_r),
        tau_e: DVector::zeros(n),
        tau_null: sub.expand(&h.tau_null),
        tau_limits: sub.expand(&h.tau_limits),
        tau_bias: input.bias.clone(),
        sets,
        blocking: sub.expand_links(&h.blocking),
        desired_points: h
            .desired_points
            .iter()
            .map(|d| DesiredPoint {
                link: sub.full_link(d.link),
                ..*d
            })
            .collect(),
        ee_ref_pos: *ref_pos,
        ee_ref_rot: *ref_rot,
        median_normal: None,
        waypoint: 0,
        phase: Phase::Explore,
        rows_c_and_d: h.rows_c_and_d,
        rows_c_minus_d: h.rows_c_minus_d,
        tau0: h.tau0,
    })
}

/// A joint-space hand controller's output (torques `tau_r` on the hand joints, plus the
/// hand's bias compensation) for the whole robot.
fn pd_hand(
    tau_r: DVector<f64>,
    input: &ControlInput,
    structure: &Structure,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
) -> ControlOutput {
    let n = input.q.len();
    let n_arm = structure.n_arm;
    let links: Vec<usize> = input.contacts.iter().map(|c| c.link).collect();
    let mut hand_bias = input.bias.clone();
    hand_bias.rows_mut(0, n_arm).fill(0.0);
    let sets = ContactSets::new(structure, &links, &input.desired);
    ControlOutput {
        tau: &tau_r + hand_bias,
        tau_c: DVector::zeros(n),
        tau_d: DVector::zeros(n),
        tau_r: tau_r.clone(),
        tau_e: DVector::zeros(n),
        tau_null: tau_r,
        tau_limits: DVector::zeros(n),
        tau_bias: input.bias.clone(),
        sets: ContactSets {
            k: (n_arm..n).collect(),
            ..sets
        },
        blocking: Vec::new(),
        desired_points: Vec::new(),
        ee_ref_pos: *ref_pos,
        ee_ref_rot: *ref_rot,
        median_normal: None,
        waypoint: 0,
        phase: Phase::Explore,
        rows_c_and_d: Vec::new(),
        rows_c_minus_d: Vec::new(),
        tau0: DVector::zeros(0),
    }
}

/// Adds the position-controlled arm (pose task to the reference, its own bias
/// compensation) to a hand output.
fn add_arm(
    out: &mut ControlOutput,
    input: &ControlInput,
    n_arm: usize,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
    posture: &[f64],
    arm: &ArmPoseOptions,
) -> Result<(), ControlError> {
    let n = input.q.len();
    let tau_arm = arm_pose_torque(input, n_arm, ref_pos, ref_rot, posture, arm)?;
    let mut arm_bias = input.bias.clone();
    arm_bias.rows_mut(n_arm, n - n_arm).fill(0.0);
    out.tau += &tau_arm + &arm_bias;
    out.tau_e = tau_arm;
    if out.tau.iter().any(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite("output torque"));
    }
    Ok(())
}
