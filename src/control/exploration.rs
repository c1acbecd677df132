//! The exploration task of Appendix A: the arm's Cartesian impedance that keeps the palm
//! facing the surface (median normal, Eqs. A.1–A.3) and slides the hand tangentially
//! towards a sequence of waypoints (Eqs. A.4–A.6), with zero stiffness along the
//! dorso-palmar axis (Eqs. A.7–A.11). A higher-level approach phase brings the hand into
//! contact first, and a recovery phase moves back along the last normal when every contact
//! was lost.
use nalgebra::{DVector, Matrix3, Rotation3, Vector3, Vector6};

use super::coverage::{CoverageCommand, CoverageState, EscapeStage, Strategy};
use super::{Contact, EndEffector, ExplorationOptions};

/// Phase of the higher-level exploration controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No contact yet: move towards the approach target with the start orientation.
    Approach,
    /// In contact: Appendix A.
    Explore,
    /// Contact lost: move along the last median normal.
    Recover,
    /// The coverage strategy's escape from a local minimum: lift off, move clear, approach
    /// again ([`EscapeStage`]).
    Escape,
}

impl Phase {
    /// Name used in logs.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Approach => "approach",
            Phase::Explore => "explore",
            Phase::Recover => "recover",
            Phase::Escape => "escape",
        }
    }
}

/// What the exploration task is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct ExploreTask {
    /// Where the hand heads before the first contact (usually the object's estimated centre).
    pub approach_target: Vector3<f64>,
    /// The final positions p_f, tracked in turn (cyclically).
    pub waypoints: Vec<Vector3<f64>>,
}

/// State of the exploration task carried from step to step.
#[derive(Debug, Clone, PartialEq)]
pub struct ExplorationState {
    /// Current phase.
    pub phase: Phase,
    /// Index of the waypoint being tracked.
    pub waypoint: usize,
    /// Time since which the current waypoint is tracked (s).
    pub waypoint_since: Option<f64>,
    /// Last median normal.
    pub last_normal: Option<Vector3<f64>>,
    /// Last orientation reference.
    pub last_rot: Option<Matrix3<f64>>,
    /// The coverage strategy's planner (unused by the waypoint strategy).
    pub coverage: CoverageState,
}

impl Default for ExplorationState {
    fn default() -> Self {
        Self {
            phase: Phase::Approach,
            waypoint: 0,
            waypoint_since: None,
            last_normal: None,
            last_rot: None,
            coverage: CoverageState::default(),
        }
    }
}

/// Output of one exploration step (τ_e itself goes into the caller's vector).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExplorationOutput {
    /// Reference position p_r.
    pub ref_pos: Vector3<f64>,
    /// Reference orientation R_r.
    pub ref_rot: Matrix3<f64>,
    /// Median normal n_m, if any.
    pub median_normal: Option<Vector3<f64>>,
}

/// The median normal of Eq. A.1: the normalised mean of the two most different contact
/// normals (the first normal alone when they cancel or there is one contact).
pub fn median_normal(contacts: &[Contact]) -> Option<Vector3<f64>> {
    let first = contacts.first()?;
    let (mut bi, mut bj, mut best) = (0, 0, f64::INFINITY);
    for i in 0..contacts.len() {
        for j in (i + 1)..contacts.len() {
            let d = contacts[i].normal.dot(&contacts[j].normal);
            if d < best {
                (bi, bj, best) = (i, j, d);
            }
        }
    }
    if bi == bj {
        return Some(first.normal.normalize());
    }
    let s = contacts[bi].normal + contacts[bj].normal;
    if s.norm() > 1e-9 {
        Some(s.normalize())
    } else {
        Some(contacts[bi].normal.normalize())
    }
}

/// The hand frame of Eqs. A.2–A.3: x along n_m, y the proximo-distal direction r_x
/// projected on the plane normal to n_m.
pub fn hand_frame(n_m: &Vector3<f64>, current: &Matrix3<f64>) -> Matrix3<f64> {
    let r_x: Vector3<f64> = current.column(1).into();
    let mut y = r_x - n_m * r_x.dot(n_m);
    if y.norm() < 1e-6 {
        let alt: Vector3<f64> = current.column(2).into();
        y = alt - n_m * alt.dot(n_m);
    }
    let y = y.normalize();
    Matrix3::from_columns(&[*n_m, y, n_m.cross(&y)])
}

/// The tangential position reference of Eqs. A.4–A.6; returns p_r and ‖p'_e‖.
pub fn tangential_reference(
    p: &Vector3<f64>,
    p_f: &Vector3<f64>,
    n_m: &Vector3<f64>,
    gain: f64,
    saturation: f64,
) -> (Vector3<f64>, f64) {
    let p_e = p_f - p;
    let p_t = p_e - n_m * p_e.dot(n_m);
    let norm = p_t.norm();
    let p_r = if norm > saturation {
        p + p_t * (gain / norm)
    } else {
        p + p_t * (gain / saturation)
    };
    (p_r, norm)
}

/// The rotation vector (axis × angle, |angle| ≤ π) of a rotation matrix, robust to round-off
/// (through the unit quaternion, never NaN for a finite, nearly orthonormal input).
pub fn angle_axis(m: &Matrix3<f64>) -> Vector3<f64> {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
    let v = q.scaled_axis();
    if v.iter().all(|x| x.is_finite()) {
        v
    } else {
        Vector3::zeros()
    }
}

/// Moves the rotation `from` towards `to` by at most `max_angle` (rad) along the geodesic.
pub fn rotate_towards(from: &Matrix3<f64>, to: &Matrix3<f64>, max_angle: f64) -> Matrix3<f64> {
    let axis_angle = angle_axis(&(from.transpose() * to));
    let angle = axis_angle.norm();
    if angle <= max_angle || angle < 1e-12 {
        return *to;
    }
    let step = Rotation3::from_scaled_axis(axis_angle * (max_angle / angle));
    from * step.matrix()
}

/// The escape's reference step from `p` towards `to` around the sphere about `centre`
/// through `to`: along the great circle, and radially back onto the sphere, so that the
/// hand goes round the felt surface instead of through the object; at most `gain` long.
pub fn transit_step(
    centre: &Vector3<f64>,
    p: &Vector3<f64>,
    to: &Vector3<f64>,
    gain: f64,
) -> Vector3<f64> {
    let r = p - centre;
    let (rn, radius) = (r.norm(), (to - centre).norm());
    let direct = to - p;
    if rn < 1e-9 || radius < 1e-9 {
        return clamp_length(direct, gain);
    }
    let e_r = r / rn;
    let d = (to - centre) / radius;
    let tangent = d - e_r * e_r.dot(&d);
    let arc = e_r.dot(&d).clamp(-1.0, 1.0).acos() * rn;
    let along = if tangent.norm() > 1e-9 {
        tangent.normalize() * arc
    } else if e_r.dot(&d) < 0.0 {
        // Exactly opposite: go over the top (or sideways when at a pole).
        let up = Vector3::z() - e_r * e_r.z;
        let side = if up.norm() > 1e-6 { up } else { Vector3::x() };
        side.normalize() * arc
    } else {
        Vector3::zeros()
    };
    let step = along + e_r * (radius - rn);
    clamp_length(step, gain)
}

/// `v` shortened to `max_len` if it is longer (a reference step of at most that length).
fn clamp_length(v: Vector3<f64>, max_len: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max_len {
        v * (max_len / n)
    } else {
        v
    }
}

/// Cartesian impedance wrench (Eqs. A.7–A.9): stiffness given in the end-effector frame by
/// its diagonal, isotropic damping, zero reference velocity.
#[allow(clippy::too_many_arguments)]
fn impedance_wrench(
    ee: &EndEffector,
    velocity: &Vector6<f64>,
    ref_pos: &Vector3<f64>,
    ref_rot: &Matrix3<f64>,
    kp_local: Vector3<f64>,
    kr_local: Vector3<f64>,
    dp: f64,
    dr: f64,
) -> Vector6<f64> {
    let r = &ee.rot;
    let p_err_local = r.transpose() * (ref_pos - ee.pos);
    let force = r * p_err_local.component_mul(&kp_local) - velocity.fixed_rows::<3>(0) * dp;
    let psi = angle_axis(&(r.transpose() * ref_rot));
    let torque = r * psi.component_mul(&kr_local) - velocity.fixed_rows::<3>(3) * dr;
    let mut w = Vector6::zeros();
    w.fixed_rows_mut::<3>(0).copy_from(&force);
    w.fixed_rows_mut::<3>(3).copy_from(&torque);
    w
}

/// One step of the exploration task: τ_e into `tau` (N entries), and the references.
#[allow(clippy::too_many_arguments)]
pub fn exploration_step(
    state: &mut ExplorationState,
    t: f64,
    dt: f64,
    task: &ExploreTask,
    ee: &EndEffector,
    qd: &DVector<f64>,
    contacts: &[Contact],
    opts: &ExplorationOptions,
    tau: &mut DVector<f64>,
) -> ExplorationOutput {
    let mut velocity = Vector6::zeros();
    ee.jac.mul_to(qd, &mut velocity);
    let n_m = median_normal(contacts);
    if state.last_rot.is_none() {
        state.last_rot = Some(ee.rot);
    }
    let plan = match opts.strategy {
        Strategy::Waypoints => None,
        Strategy::Coverage => {
            let skin = if contacts.is_empty() {
                ee.pos
            } else {
                contacts.iter().map(|c| c.pos).sum::<Vector3<f64>>() / contacts.len() as f64
            };
            Some(state.coverage.step(
                t,
                &task.approach_target,
                &skin,
                contacts,
                n_m.as_ref(),
                opts.waypoint_timeout,
                &opts.coverage,
            ))
        }
    };
    state.phase = match (plan, n_m.is_some(), state.phase) {
        (Some(CoverageCommand::Escape(_)), _, _) => Phase::Escape,
        (_, true, _) => Phase::Explore,
        (_, false, Phase::Approach) => Phase::Approach,
        (_, false, _) => Phase::Recover,
    };
    let full = Vector3::repeat(1.0);
    let (ref_pos, ref_rot, kp_local, kr_local) = match state.phase {
        Phase::Approach => {
            let step = clamp_length(task.approach_target - ee.pos, opts.approach_gain);
            let rot = state.last_rot.unwrap_or(ee.rot);
            (ee.pos + step, rot, full * opts.approach_kp, full * opts.kr)
        }
        Phase::Explore => {
            let n = n_m.unwrap_or_else(Vector3::x);
            let target = hand_frame(&n, &ee.rot);
            let rot = match state.last_rot {
                Some(prev) => rotate_towards(&prev, &target, opts.max_rot_rate * dt),
                None => target,
            };
            let p_f = match plan {
                Some(CoverageCommand::Track(p)) => Some(p),
                _ if task.waypoints.is_empty() => None,
                _ => Some(task.waypoints[state.waypoint % task.waypoints.len()]),
            };
            let (ref_pos, tangential) = if let Some(p_f) = p_f {
                let (p_r, tangential) =
                    tangential_reference(&ee.pos, &p_f, &n, opts.gain, opts.saturation);
                let pull = if tangential > opts.saturation {
                    n * opts.normal_pull
                } else {
                    Vector3::zeros()
                };
                (p_r + pull, tangential)
            } else {
                (ee.pos, 0.0)
            };
            if plan.is_some() {
                // The planner keeps its own targets (and their timeouts).
                state.waypoint = state.coverage.target().unwrap_or(0);
            } else {
                let since = *state.waypoint_since.get_or_insert(t);
                let reached = tangential < opts.waypoint_tolerance;
                let timed_out = t - since > opts.waypoint_timeout;
                if !task.waypoints.is_empty() && (reached || timed_out) {
                    state.waypoint = (state.waypoint + 1) % task.waypoints.len();
                    state.waypoint_since = Some(t);
                }
            }
            state.last_normal = Some(n);
            state.last_rot = Some(rot);
            let kp = Vector3::new(opts.kp_normal, opts.kp, opts.kp);
            (ref_pos, rot, kp, Vector3::new(0.0, 1.0, 1.0) * opts.kr)
        }
        Phase::Escape => {
            let Some(CoverageCommand::Escape(stage)) = plan else {
                unreachable!("the escape phase comes from an escape command")
            };
            let prev = state.last_rot.unwrap_or(ee.rot);
            let o = &opts.coverage;
            let (ref_pos, facing) = match stage {
                EscapeStage::Lift { normal } => (ee.pos - normal * o.escape_gain, None),
                EscapeStage::Transit { to } => {
                    if (to - ee.pos).norm() < opts.waypoint_tolerance {
                        state.coverage.transit_arrived(t);
                    }
                    let step = transit_step(&task.approach_target, &ee.pos, &to, o.transit_gain);
                    (ee.pos + step, Some(task.approach_target - to))
                }
                EscapeStage::Approach => {
                    let d = task.approach_target - ee.pos;
                    let step = clamp_length(d, o.landing_gain);
                    (ee.pos + step, Some(d))
                }
            };
            // Turn the palm towards the object while moving clear and approaching.
            let rot = match facing {
                Some(f) if f.norm() > 1e-9 => rotate_towards(
                    &prev,
                    &hand_frame(&f.normalize(), &prev),
                    opts.max_rot_rate * dt,
                ),
                _ => prev,
            };
            state.last_rot = Some(rot);
            state.waypoint = state.coverage.target().unwrap_or(0);
            (ref_pos, rot, full * opts.approach_kp, full * opts.kr)
        }
        Phase::Recover => {
            let n = state.last_normal.unwrap_or_else(Vector3::x);
            let rot = state.last_rot.unwrap_or(ee.rot);
            (
                ee.pos + n * opts.recover_gain,
                rot,
                full * opts.approach_kp,
                Vector3::new(0.0, 1.0, 1.0) * opts.kr,
            )
        }
    };
    let wrench = impedance_wrench(
        ee, &velocity, &ref_pos, &ref_rot, kp_local, kr_local, opts.dp, opts.dr,
    );
    ee.jac.tr_mul_to(&wrench, tau);
    ExplorationOutput {
        ref_pos,
        ref_rot,
        median_normal: n_m,
    }
}
