//! Position control of the arm for the scenarios where the paper controls it in position
//! (Exp 2): a stiff Cartesian impedance of the end-effector to a reference pose, with a
//! posture task for the arm's redundancy in its dynamically consistent null space.
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::angle_axis;
use super::nullspace::{Inertia, Projector};
use super::{ControlError, ControlInput};

/// Gains of the arm's pose control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmPoseOptions {
    /// Translational stiffness (N/m).
    pub kp: f64,
    /// Translational damping (N·s/m).
    pub dp: f64,
    /// Rotational stiffness (N·m/rad).
    pub kr: f64,
    /// Rotational damping (N·m·s/rad).
    pub dr: f64,
    /// Posture PD gain of the arm joints in the task's null space (N·m/rad).
    pub posture_kp: f64,
    /// Posture damping (N·m·s/rad).
    pub posture_kd: f64,
}

impl Default for ArmPoseOptions {
    fn default() -> Self {
        Self {
            kp: 2000.0,
            dp: 200.0,
            kr: 100.0,
            dr: 10.0,
            posture_kp: 5.0,
            posture_kd: 2.0,
        }
    }
}

/// Arm torques (full-robot vector, zero on the hand) tracking `ref_pos`/`ref_rot` with the
/// end-effector, and the arm posture `posture` (arm joints only) in the null space.
pub fn arm_pose_torque(
    input: &ControlInput,
    n_arm: usize,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
    posture: &[f64],
    opts: &ArmPoseOptions,
) -> Result<DVector<f64>, ControlError> {
    let n = input.q.len();
    let jac: DMatrix<f64> = input.ee.jac.columns(0, n_arm).into_owned();
    let qd_arm = input.qd.rows(0, n_arm).into_owned();
    let v = &jac * &qd_arm;
    let e_p = ref_pos - input.ee.pos;
    let e_r = input.ee.rot * angle_axis(&(input.ee.rot.transpose() * ref_rot));
    let mut w = Vector6::zeros();
    for k in 0..3 {
        w[k] = opts.kp * e_p[k] - opts.dp * v[k];
        w[k + 3] = opts.kr * e_r[k] - opts.dr * v[k + 3];
    }
    let tau_task = jac.tr_mul(&DVector::from_column_slice(w.as_slice()));
    let m_arm = input.mass.view((0, 0), (n_arm, n_arm)).into_owned();
    let inertia = Inertia::new(&m_arm).ok_or(ControlError::MassNotPositiveDefinite)?;
    let posture_tau = DVector::from_fn(n_arm, |i, _| {
        opts.posture_kp * (posture.get(i).copied().unwrap_or(input.q[i]) - input.q[i])
            - opts.posture_kd * input.qd[i]
    });
    let proj = Projector::new(jac, &inertia, 1e-9);
    let arm = tau_task + proj.apply(&posture_tau);
    let mut out = DVector::zeros(n);
    out.rows_mut(0, n_arm).copy_from(&arm);
    Ok(out)
}

/// A joint-space PD to `rest` for the joints in `joints` (the compliance baselines of
/// Table 2): τ_i = kp (rest_i − q_i) − kd q̇_i, zero elsewhere.
pub fn joint_pd(
    input: &ControlInput,
    joints: std::ops::Range<usize>,
    rest: &[f64],
    kp: f64,
    kd: f64,
) -> DVector<f64> {
    let mut out = DVector::zeros(input.q.len());
    for i in joints {
        out[i] = kp * (rest[i] - input.q[i]) - kd * input.qd[i];
    }
    out
}
