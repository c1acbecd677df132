//! Inverse kinematics of the end-effector by damped least squares on MuJoCo's Jacobians,
//! used once to place the arm at a scenario's start pose (never inside the control loop).
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::control::angle_axis;

use super::Sim;

/// Result of an inverse-kinematics solve.
#[derive(Debug, Clone, PartialEq)]
pub struct IkResult {
    /// Joint positions (all robot joints; only the arm's are changed).
    pub q: Vec<f64>,
    /// Remaining position error (m).
    pub pos_error: f64,
    /// Remaining orientation error (rad).
    pub rot_error: f64,
}

impl Sim {
    /// Moves the arm joints (the first `n_arm`) so the end-effector reaches `pos` and `rot`,
    /// starting from `q0`, within the joint limits. Leaves the sim at the solution.
    pub fn solve_ik(
        &mut self,
        q0: &[f64],
        pos: &Vector3<f64>,
        rot: &Matrix3<f64>,
        iterations: usize,
    ) -> Result<IkResult, super::SimError> {
        let n_arm = self.robot().n_arm;
        let lower: Vec<f64> = self.robot().joints.iter().map(|j| j.lower).collect();
        let upper: Vec<f64> = self.robot().joints.iter().map(|j| j.upper).collect();
        let mut q = q0.to_vec();
        let mut errs = (f64::INFINITY, f64::INFINITY);
        for _ in 0..iterations {
            self.set_joint_positions(&q)?;
            let input = self.control_input(&[], &[]);
            let e_p = pos - input.ee.pos;
            let e_r = input.ee.rot * angle_axis(&(input.ee.rot.transpose() * rot));
            errs = (e_p.norm(), e_r.norm());
            if !errs.0.is_finite() || !errs.1.is_finite() {
                break;
            }
            if errs.0 < 1e-5 && errs.1 < 1e-4 {
                break;
            }
            let jac: DMatrix<f64> = input.ee.jac.columns(0, n_arm).into_owned();
            let err = DVector::from_iterator(6, e_p.iter().chain(e_r.iter()).cloned());
            let lambda2 = 1e-4;
            let jjt = &jac * jac.transpose() + DMatrix::identity(6, 6) * lambda2;
            let Some(chol) = jjt.cholesky() else { break };
            let dq = jac.transpose() * chol.solve(&err);
            let scale = (0.2 / dq.amax().max(1e-12)).min(1.0);
            for k in 0..n_arm {
                q[k] = (q[k] + dq[k] * scale).clamp(lower[k] + 1e-3, upper[k] - 1e-3);
            }
        }
        self.set_joint_positions(&q)?;
        Ok(IkResult {
            q,
            pos_error: errs.0,
            rot_error: errs.1,
        })
    }
}
