//! Desired contact points not yet in contact (j ∈ D\C): their integrated references
//! (Eq. 17), moved by the velocity v^j of [`super::DesiredMotion`] (Eq. 18 with
//! footnote 9, [`super::exploration_velocity`], or a grasp's opposition), and the impedance
//! torque τ_d (Eqs. 15–16).
use nalgebra::{DVector, Vector3};

use super::{Contact, ContactOptions, DesiredMotion, PointKinematics};

/// The integrated reference of one desired point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredReference {
    /// p_init^j: where the reference started (m).
    pub p_init: Vector3<f64>,
    /// t_init^j (s).
    pub t_init: f64,
    /// p_r^j (m).
    pub reference: Vector3<f64>,
}

/// One desired point of the current step, for logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredPoint {
    /// Link index.
    pub link: usize,
    /// p^j (m).
    pub pos: Vector3<f64>,
    /// p_r^j (m).
    pub reference: Vector3<f64>,
    /// v^j (m/s); zero when no contact guides it.
    pub velocity: Vector3<f64>,
}

/// What [`desired_torque_into`] reads of one step.
#[derive(Debug, Clone, Copy)]
pub struct DesiredStep<'a> {
    /// The set D\C.
    pub d_minus_c: &'a [usize],
    /// Whether the set D changed (every reference restarts).
    pub reset_all: bool,
    /// Desired-point kinematics by link.
    pub points: &'a [Option<PointKinematics>],
    /// The contacts the controller uses.
    pub contacts: &'a [Contact],
    /// Joint velocities.
    pub qd: &'a DVector<f64>,
    /// Time (s).
    pub t: f64,
    /// Time since the previous step (s).
    pub dt: f64,
}

/// Updates the references of the desired points in D\C, writes τ_d into `tau` (N entries)
/// and the points into `out` (cleared first).
///
/// A reference is (re)initialised at the point's current position when the point enters
/// D\C (a contact was lost, or the link became desired) and whenever the set D changed.
/// While no contact guides it, its reference follows the point and it exerts no torque.
pub fn desired_torque_into(
    refs: &mut [Option<DesiredReference>],
    step: &DesiredStep,
    opts: &ContactOptions,
    motion: &DesiredMotion,
    tau: &mut DVector<f64>,
    out: &mut Vec<DesiredPoint>,
) {
    let &DesiredStep {
        d_minus_c,
        reset_all,
        points,
        contacts,
        qd,
        t,
        dt,
    } = step;
    tau.as_mut_slice().fill(0.0);
    out.clear();
    // Links that left D\C forget their reference.
    for (l, r) in refs.iter_mut().enumerate() {
        if !d_minus_c.contains(&l) {
            *r = None;
        }
    }
    for &j in d_minus_c {
        let Some(pk) = points.get(j).and_then(|p| p.as_ref()) else {
            continue;
        };
        let fresh = DesiredReference {
            p_init: pk.pos,
            t_init: t,
            reference: pk.pos,
        };
        // Eq. 17 starts at t_init: a reference created this step has not moved yet.
        let created = refs[j].is_none() || reset_all;
        let r = refs[j].get_or_insert(fresh);
        if reset_all {
            *r = fresh;
        }
        let dt = if created { 0.0 } else { dt };
        let v = motion.velocity(j, &pk.pos, contacts, points, opts);
        let velocity = match v {
            Some(v) => {
                r.reference += v * dt;
                let gap = r.reference - pk.pos;
                let g = gap.norm();
                if g > opts.max_gap {
                    r.reference = pk.pos + gap * (opts.max_gap / g);
                }
                let x_e = r.reference - pk.pos;
                let mut point_velocity = Vector3::zeros();
                pk.jac.mul_to(qd, &mut point_velocity);
                let xd_e = v - point_velocity;
                let force = x_e * opts.desired_stiffness + xd_e * opts.desired_damping;
                // τ += Jᵀ f, entry by entry as `tr_mul` computes it (its three-term dot).
                for (x, col) in tau
                    .as_mut_slice()
                    .iter_mut()
                    .zip(pk.jac.as_slice().chunks_exact(3))
                {
                    *x += col[0] * force[0] + col[1] * force[1] + col[2] * force[2];
                }
                v
            }
            None => {
                *r = fresh;
                Vector3::zeros()
            }
        };
        out.push(DesiredPoint {
            link: j,
            pos: pk.pos,
            reference: r.reference,
            velocity,
        });
    }
}
