//! Every gain and threshold of the controller, with the paper's values as defaults.
//!
//! The options serialise to TOML with one table per part (`[control]`, `[exploration]`),
//! the format `palpate run --config FILE` reads and every log stores.
use serde::{Deserialize, Serialize};

use super::coverage::{CoverageStrategyOptions, Strategy};
use super::ControlError;

/// Options of the multi-contact controller (sections 3 and 4 of the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactOptions {
    /// f_n: normal force applied at every desired contact in contact (N). Paper: 0.5 N (Eq. 14).
    pub contact_force: f64,
    /// k_d: stiffness of the desired-point impedance (N/m). Paper: 5 N/m (Eq. 15).
    pub desired_stiffness: f64,
    /// d_d: damping of the desired-point impedance (N·s/m). Paper: 1 N·s/m (Eq. 15).
    pub desired_damping: f64,
    /// λ: speed of the desired points' references (m/s) in Eq. 18. The paper gives no value;
    /// ours, chosen on Exp 1 (0.05 m/s, the speed the paper uses for grasping, gave about one
    /// contact fewer on average).
    pub desired_speed: f64,
    /// Largest distance between a desired point and its reference (m); the integrated
    /// reference is clamped to it. The authors' code used 0.05 m.
    pub max_gap: f64,
    /// Rest-posture PD gain for hand joints in K (N·m/rad).
    pub rest_kp: f64,
    /// Rest-posture PD damping for hand joints in K (N·m·s/rad).
    pub rest_kd: f64,
    /// Rest-posture PD gain for arm joints in K (N·m/rad). Default 0: the arm is driven by
    /// the exploration task; K only matters for the arm before the first contact.
    pub arm_rest_kp: f64,
    /// Rest-posture PD damping for arm joints in K (N·m·s/rad).
    pub arm_rest_kd: f64,
    /// Joints closer than this to a limit get a joint-limit task (rad).
    pub limit_margin: f64,
    /// Stiffness of the joint-limit task (N·m/rad).
    pub limit_kp: f64,
    /// Damping of the joint-limit task (N·m·s/rad).
    pub limit_kd: f64,
    /// Relative eigenvalue threshold of the pseudo-inverse of J M⁻¹ Jᵀ: eigenvalues below
    /// `pinv_tolerance × λ_max` are treated as zero (singular or redundant contact rows).
    pub pinv_tolerance: f64,
    /// Repeat Algorithm 1 until no undesired contact is pushed by the projected torques, so
    /// that Eq. 9 holds for the actual N_τ0 τ_0 (the paper's single pass checks τ_0 only).
    pub iterate_undesired: bool,
    /// Use the footnote-9 validity test for the closest contact in Eq. 18. The paper uses
    /// it only to hold two objects at once; for exploring one object it rejects the
    /// contacts at the tips that should guide the proximal links, so it is off by default.
    pub validity_check: bool,
    /// Status hysteresis: a link stays in C for this many control steps after the skin last
    /// sensed it, with its last contact (point, normal, Jacobian), so a contact that
    /// flickers around the skin's threshold keeps its task instead of restarting its desired
    /// point with a fresh reference. The paper's text has none (0); the authors' code keeps
    /// a contact 20 cycles (`CONTACT_COUNTER_RESET`). Only the controller sees the held
    /// contacts: logs and tables count what the skin senses.
    pub contact_hold_steps: u32,
    /// Algorithm 1: keep N_τ0 τ_0 from pushing undesired contacts (C\D). Paper: on. The
    /// authors' cup settings switch it off (`b_protect_undesired_contacts: false`).
    pub protect_undesired: bool,
    /// Direction of Eq. 18: `false` mixes the normal with the raw vector to the closest
    /// contact, n + (p_c − p), the paper's text (the normal dominates when the contact is a
    /// few centimetres away); `true` weighs both equally, 0.5 n + 0.5 unit(p_c − p), the
    /// authors' code.
    pub balanced_direction: bool,
    /// Where joint-limit avoidance ranks (see the book's controller chapter):
    /// `inside_null_space` (default) adds the held joints' limit torques to τ_0 before
    /// Algorithm 1's projection, so Eqs. 8–9 hold for everything but τ_c, and refines λ
    /// once when J_τ0 M⁻¹ J_τ0ᵀ is inverted from its eigen-decomposition; `top_priority`
    /// is the controller before both (τ = τ_lim + N_lim (τ_c + N_τ0 τ_0), the held joints'
    /// task above the contacts, which then move the contacts). A log without the key
    /// replays with `top_priority`.
    pub limit_level: LimitLevel,
}

/// Where joint-limit avoidance ranks in the controller ([`ContactOptions::limit_level`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitLevel {
    /// Above the contact tasks (the controller of earlier versions).
    TopPriority,
    /// On τ_0, inside the contacts' null space.
    #[default]
    InsideNullSpace,
}

impl Default for ContactOptions {
    fn default() -> Self {
        Self {
            contact_force: 0.5,
            desired_stiffness: 5.0,
            desired_damping: 1.0,
            desired_speed: 0.1,
            max_gap: 0.05,
            rest_kp: 0.1,
            rest_kd: 0.005,
            arm_rest_kp: 0.0,
            arm_rest_kd: 0.0,
            limit_margin: 0.1,
            limit_kp: 2.0,
            limit_kd: 0.02,
            pinv_tolerance: 1e-9,
            iterate_undesired: true,
            validity_check: false,
            contact_hold_steps: 0,
            protect_undesired: true,
            balanced_direction: false,
            limit_level: LimitLevel::InsideNullSpace,
        }
    }
}

/// Options of the exploration task of Appendix A (the arm's Cartesian impedance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorationOptions {
    /// k_p: translational stiffness across the surface (N/m). Paper footnote 10: 300.
    pub kp: f64,
    /// d_p: translational damping (N·s/m). Paper: 300.
    pub dp: f64,
    /// k_r: rotational stiffness about the non-palmar axes (N·m/rad). Paper: 10.
    pub kr: f64,
    /// d_r: rotational damping (N·m·s/rad). Paper: 3.
    pub dr: f64,
    /// G: length of the tangential reference step (m), Eq. A.6.
    pub gain: f64,
    /// d: saturation distance of Eq. A.6 (m).
    pub saturation: f64,
    /// The next waypoint is tracked when the tangential error ‖p'_e‖ is below this (m).
    pub waypoint_tolerance: f64,
    /// Largest angular speed of the orientation reference (rad/s). The hand frame of
    /// Eq. A.3 jumps when a contact with a very different normal appears (the median normal
    /// deliberately weighs outliers); without a rate limit the rotational stiffness turns that
    /// jump into a violent wrist motion. Ours; the paper does not say.
    pub max_rot_rate: f64,
    /// A waypoint that is not reached within this time is skipped (s); the paper tracks
    /// each until reached, which stalls on a waypoint the arm cannot reach.
    pub waypoint_timeout: f64,
    /// Approach phase (no contact yet): length of the reference step towards the target (m).
    pub approach_gain: f64,
    /// Approach phase: translational stiffness along every axis (N/m).
    pub approach_kp: f64,
    /// After contact was lost: length of the reference step along the last median normal (m).
    pub recover_gain: f64,
    /// Approach pull: while the tangential error is above the saturation distance d, the
    /// position reference is also moved this far along the median normal (into the
    /// surface), which draws the palm onto it (m). Paper (Eq. A.6): 0. The authors' code
    /// adds half its tracking gain (0.03 m).
    pub normal_pull: f64,
    /// Stiffness along the dorso-palmar axis while exploring (N/m). Paper (Eq. A.10): 0,
    /// nothing holds the palm at a distance. The authors' code uses the isotropic stiffness
    /// (the zero-stiffness line is commented out), which with `normal_pull` pulls the palm
    /// onto the surface.
    pub kp_normal: f64,
    /// How the hand's targets are chosen: `waypoints` (the paper's, default) or
    /// `coverage` (seek what the skin has not felt, [`super::coverage`]).
    #[serde(skip_serializing_if = "Strategy::is_default")]
    pub strategy: Strategy,
    /// The coverage strategy's options (`[exploration.coverage]`).
    #[serde(skip_serializing_if = "CoverageStrategyOptions::is_default")]
    pub coverage: CoverageStrategyOptions,
}

impl Default for ExplorationOptions {
    fn default() -> Self {
        Self {
            kp: 300.0,
            dp: 300.0,
            kr: 10.0,
            dr: 3.0,
            gain: 0.01,
            saturation: 0.05,
            waypoint_tolerance: 0.02,
            waypoint_timeout: 8.0,
            max_rot_rate: 0.3,
            approach_gain: 0.03,
            approach_kp: 300.0,
            recover_gain: 0.01,
            normal_pull: 0.0,
            kp_normal: 0.0,
            strategy: Strategy::default(),
            coverage: CoverageStrategyOptions::default(),
        }
    }
}

/// Most direction cells the coverage strategy accepts (`exploration.coverage.directions`):
/// cells under 2.1° across, far finer than the hand.
pub const MAX_DIRECTIONS: usize = 10_000;

/// All controller options: the `[control]` and `[exploration]` tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerOptions {
    /// The multi-contact controller.
    pub control: ContactOptions,
    /// The exploration task.
    pub exploration: ExplorationOptions,
}

impl ControllerOptions {
    /// Checks that every gain is finite and non-negative and tolerances are positive.
    pub fn validate(&self) -> Result<(), ControlError> {
        let c = &self.control;
        let e = &self.exploration;
        let nonneg = [
            ("control.contact_force", c.contact_force),
            ("control.desired_stiffness", c.desired_stiffness),
            ("control.desired_damping", c.desired_damping),
            ("control.desired_speed", c.desired_speed),
            ("control.rest_kp", c.rest_kp),
            ("control.rest_kd", c.rest_kd),
            ("control.arm_rest_kp", c.arm_rest_kp),
            ("control.arm_rest_kd", c.arm_rest_kd),
            ("control.limit_margin", c.limit_margin),
            ("control.limit_kp", c.limit_kp),
            ("control.limit_kd", c.limit_kd),
            ("exploration.kp", e.kp),
            ("exploration.dp", e.dp),
            ("exploration.kr", e.kr),
            ("exploration.dr", e.dr),
            ("exploration.gain", e.gain),
            ("exploration.approach_gain", e.approach_gain),
            ("exploration.approach_kp", e.approach_kp),
            ("exploration.recover_gain", e.recover_gain),
            ("exploration.normal_pull", e.normal_pull),
            ("exploration.kp_normal", e.kp_normal),
        ];
        for (key, v) in nonneg.into_iter().chain(e.coverage.nonneg()) {
            if !v.is_finite() || v < 0.0 {
                return Err(ControlError::InvalidOption {
                    key: key.into(),
                    why: format!("must be finite and >= 0, got {v}"),
                });
            }
        }
        let positive = [
            ("control.max_gap", c.max_gap),
            ("control.pinv_tolerance", c.pinv_tolerance),
            ("exploration.saturation", e.saturation),
            ("exploration.waypoint_tolerance", e.waypoint_tolerance),
            ("exploration.waypoint_timeout", e.waypoint_timeout),
            ("exploration.max_rot_rate", e.max_rot_rate),
        ];
        if e.coverage.directions > MAX_DIRECTIONS {
            return Err(ControlError::InvalidOption {
                key: "exploration.coverage.directions".into(),
                why: format!(
                    "at most {MAX_DIRECTIONS} direction cells, got {}",
                    e.coverage.directions
                ),
            });
        }
        for (key, v) in positive.into_iter().chain(e.coverage.positive()) {
            if !v.is_finite() || v <= 0.0 {
                return Err(ControlError::InvalidOption {
                    key: key.into(),
                    why: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        Ok(())
    }
}
