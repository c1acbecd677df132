//! The virtual spring and damper that holds a grasped object (section 5.2.1): a stiff 6-D
//! Cartesian impedance from the object's centre of mass to a reference pose, with gravity
//! compensated, applied as an external wrench. Moving the reference releases, shifts or
//! perturbs the object without discontinuities.
//!
//! The wrench is explicit (computed from the state at the start of the step), so the
//! damping is set from the object's mass and smallest principal inertia to a damping ratio:
//! `d = 2 ζ √(k m)`. With the defaults a 0.3 kg object has a natural period of 77 ms in
//! translation (its weight is compensated; without that it would sag by m g / k_p =
//! 1.5 mm) and, with 1.35e-4 kg·m², 23 ms in rotation. The explicit damping stays stable
//! while 2 √(k_r / I) · dt < 1, i.e. k_r < 33 N·m/rad for that inertia at 1 ms.
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Gains of the object's spring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpringOptions {
    /// Translational stiffness (N/m).
    pub kp: f64,
    /// Rotational stiffness (N·m/rad).
    pub kr: f64,
    /// Damping ratio of both (1 = critical).
    pub damping_ratio: f64,
    /// Compensate the object's weight (otherwise it sags by m g / kp).
    pub gravity_compensation: bool,
}

impl Default for SpringOptions {
    fn default() -> Self {
        Self {
            kp: 2000.0,
            kr: 10.0,
            damping_ratio: 1.0,
            gravity_compensation: true,
        }
    }
}

/// The object's mass properties the spring needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringBody {
    /// Mass (kg).
    pub mass: f64,
    /// Smallest principal moment of inertia about the centre of mass (kg·m²).
    pub min_inertia: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
}

/// The object's state: body frame pose, linear velocity of its centre of mass and angular
/// velocity, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Body frame origin (m).
    pub pos: Vector3<f64>,
    /// Body frame orientation.
    pub rot: Matrix3<f64>,
    /// Velocity of the centre of mass (m/s).
    pub com_vel: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub ang_vel: Vector3<f64>,
}

/// The spring's force and torque on the object at its centre of mass, world frame, pulling
/// the body frame to `(ref_pos, ref_rot)`.
pub fn spring_wrench(
    state: &BodyState,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
    body: &SpringBody,
    gravity: &Vector3<f64>,
    opts: &SpringOptions,
) -> (Vector3<f64>, Vector3<f64>) {
    let com = state.pos + state.rot * body.com;
    let com_ref = ref_pos + ref_rot * body.com;
    let dp = 2.0 * opts.damping_ratio * (opts.kp * body.mass).sqrt();
    let dr = 2.0 * opts.damping_ratio * (opts.kr * body.min_inertia).sqrt();
    let mut force = (com_ref - com) * opts.kp - state.com_vel * dp;
    if opts.gravity_compensation {
        force -= gravity * body.mass;
    }
    // Rotation error ref·stateᵀ as a rotation vector (world frame).
    let err = Rotation3::from_matrix_unchecked(ref_rot * state.rot.transpose()).scaled_axis();
    let torque = err * opts.kr - state.ang_vel * dr;
    (force, torque)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> SpringBody {
        SpringBody {
            mass: 0.3,
            min_inertia: 1.35e-4,
            com: Vector3::new(0.0, 0.0, 0.01),
        }
    }

    #[test]
    fn at_rest_on_the_reference_only_gravity_is_compensated() {
        let s = BodyState {
            pos: Vector3::new(0.5, 0.0, 0.3),
            rot: Matrix3::identity(),
            com_vel: Vector3::zeros(),
            ang_vel: Vector3::zeros(),
        };
        let g = Vector3::new(0.0, 0.0, -9.81);
        let (f, t) = spring_wrench(&s, &s.pos, &s.rot, &body(), &g, &SpringOptions::default());
        assert!((f - Vector3::new(0.0, 0.0, 0.3 * 9.81)).norm() < 1e-12);
        assert!(t.norm() < 1e-12);
    }

    #[test]
    fn pulls_back_along_the_offset_and_about_the_rotation_axis() {
        let opts = SpringOptions {
            gravity_compensation: false,
            ..SpringOptions::default()
        };
        let rot = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.1).into_inner();
        let s = BodyState {
            pos: Vector3::new(0.02, 0.0, 0.0),
            rot,
            com_vel: Vector3::zeros(),
            ang_vel: Vector3::zeros(),
        };
        let (f, t) = spring_wrench(
            &s,
            &Vector3::zeros(),
            &Matrix3::identity(),
            &body(),
            &Vector3::zeros(),
            &opts,
        );
        // The centre of mass is 2 cm off along x plus the rotated offset of com.
        let com = s.pos + rot * body().com;
        let com_ref = body().com;
        assert!((f - (com_ref - com) * 2000.0).norm() < 1e-9);
        assert!((t - Vector3::new(-0.1 * 10.0, 0.0, 0.0)).norm() < 1e-9);
        // Damping opposes motion, critical: d = 2 √(k m).
        let moving = BodyState {
            com_vel: Vector3::new(1.0, 0.0, 0.0),
            ..BodyState {
                pos: Vector3::zeros(),
                rot: Matrix3::identity(),
                com_vel: Vector3::zeros(),
                ang_vel: Vector3::zeros(),
            }
        };
        let (f, _) = spring_wrench(
            &moving,
            &Vector3::zeros(),
            &Matrix3::identity(),
            &body(),
            &Vector3::zeros(),
            &opts,
        );
        assert!((f.x + 2.0 * (2000.0f64 * 0.3).sqrt()).abs() < 1e-9);
    }
}
