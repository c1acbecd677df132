//! The multi-contact controller: Eq. 12 inside the priority stack of Algorithm 2.
//!
//! Priority levels, lowest first: (1) τ_0 = τ_d + τ_r + τ_e; (2) the contact tasks, τ_c with
//! the modified projector N_τ0 of Algorithm 1; (3) joint-limit avoidance. Gravity and
//! Coriolis torques are compensated outside the projections.
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::desired::{desired_torque, DesiredPoint, DesiredReference};
use super::exploration::{exploration_step, ExplorationState, ExploreTask, Phase};
use super::hold::{hold_contacts, HeldContact};
use super::nullspace::{contact_projection, Inertia, Projector};
use super::{ContactSets, ControlError, ControlInput, ControllerOptions, DesiredMotion, Structure};

/// What the arm does besides the contact tasks.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmTask {
    /// Appendix A's exploration task (Exp 1, Exp 3).
    Explore(ExploreTask),
    /// No arm task: τ_e = 0.
    None,
}

/// State the controller carries between steps. Its evolution is a pure function of the
/// sequence of inputs, so a replay from the first step reproduces it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ControllerState {
    /// Time of the previous step.
    pub t_prev: Option<f64>,
    /// The set D of the previous step.
    pub prev_desired: Vec<usize>,
    /// Integrated references of the desired points, indexed by link.
    pub references: Vec<Option<DesiredReference>>,
    /// Exploration state.
    pub exploration: ExplorationState,
    /// Contacts held by the status hysteresis (`control.contact_hold_steps`), by link.
    pub held: Vec<HeldContact>,
}

/// Everything the controller computed in one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Torques to apply (N·m): τ_limits + N_limits (τ_c + N_τ0 τ_0) + b + g.
    pub tau: DVector<f64>,
    /// τ_c (Eq. 14).
    pub tau_c: DVector<f64>,
    /// τ_d (Eq. 15).
    pub tau_d: DVector<f64>,
    /// τ_r, rest posture of the joints in K.
    pub tau_r: DVector<f64>,
    /// τ_e, exploration task.
    pub tau_e: DVector<f64>,
    /// N_τ0 τ_0.
    pub tau_null: DVector<f64>,
    /// Joint-limit avoidance torques.
    pub tau_limits: DVector<f64>,
    /// The compensated b + g.
    pub tau_bias: DVector<f64>,
    /// The sets of this step.
    pub sets: ContactSets,
    /// Links of the undesired contacts whose rows were added to J_τ0.
    pub blocking: Vec<usize>,
    /// Desired points in D\C.
    pub desired_points: Vec<DesiredPoint>,
    /// Exploration reference position.
    pub ee_ref_pos: Vector3<f64>,
    /// Exploration reference orientation.
    pub ee_ref_rot: Matrix3<f64>,
    /// Median normal.
    pub median_normal: Option<Vector3<f64>>,
    /// Waypoint index.
    pub waypoint: usize,
    /// Phase.
    pub phase: Phase,
    /// Contact Jacobian rows nᵀJ of C∩D (for logging the dynamics).
    pub rows_c_and_d: Vec<DVector<f64>>,
    /// Contact Jacobian rows of C\D.
    pub rows_c_minus_d: Vec<DVector<f64>>,
    /// τ_0 before projection.
    pub tau0: DVector<f64>,
}

/// The controller: structure, options, task and state.
#[derive(Debug, Clone)]
pub struct Controller {
    structure: Structure,
    options: ControllerOptions,
    task: ArmTask,
    motion: DesiredMotion,
    state: ControllerState,
}

fn check_vec(field: &'static str, v: &DVector<f64>, n: usize) -> Result<(), ControlError> {
    if v.len() != n {
        return Err(ControlError::Dimension {
            field,
            expected: n,
            got: v.len(),
        });
    }
    if !all_finite(v.as_slice()) {
        return Err(ControlError::NonFinite(field));
    }
    Ok(())
}

/// True when no entry is NaN or infinite (x·0 is 0 for finite x, NaN otherwise).
fn all_finite(xs: &[f64]) -> bool {
    xs.iter().fold(0.0, |acc, x| acc + x * 0.0) == 0.0
}

fn check_mat(
    field: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), ControlError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(ControlError::Dimension {
            field,
            expected: rows * cols,
            got: m.nrows() * m.ncols(),
        });
    }
    if !all_finite(m.as_slice()) {
        return Err(ControlError::NonFinite(field));
    }
    Ok(())
}

impl Controller {
    /// A controller for a robot structure with the given options and arm task.
    pub fn new(
        structure: Structure,
        options: ControllerOptions,
        task: ArmTask,
    ) -> Result<Self, ControlError> {
        options.validate()?;
        let state = ControllerState {
            references: vec![None; structure.links()],
            ..Default::default()
        };
        Ok(Self {
            structure,
            options,
            task,
            motion: DesiredMotion::Explore,
            state,
        })
    }

    /// The same controller with another law for the desired points' motion (default:
    /// [`DesiredMotion::Explore`], Eq. 18).
    pub fn with_motion(mut self, motion: DesiredMotion) -> Self {
        self.motion = motion;
        self
    }

    /// The desired points' motion law.
    pub fn motion(&self) -> &DesiredMotion {
        &self.motion
    }

    /// The options.
    pub fn options(&self) -> &ControllerOptions {
        &self.options
    }

    /// The state carried between steps.
    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// The structure.
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    fn validate(&self, input: &ControlInput) -> Result<(), ControlError> {
        let n = self.structure.dof;
        let links = self.structure.links();
        if !input.t.is_finite() {
            return Err(ControlError::NonFinite("t"));
        }
        check_vec("q", &input.q, n)?;
        check_vec("qd", &input.qd, n)?;
        check_vec("bias", &input.bias, n)?;
        check_mat("mass", &input.mass, n, n)?;
        check_mat("ee.jac", &input.ee.jac, 6, n)?;
        if input
            .ee
            .pos
            .iter()
            .chain(input.ee.rot.iter())
            .any(|x| !x.is_finite())
        {
            return Err(ControlError::NonFinite("ee"));
        }
        for c in &input.contacts {
            if c.link >= links {
                return Err(ControlError::UnknownLink {
                    index: c.link,
                    count: links,
                });
            }
            check_mat("contact.jac", &c.jac, 3, n)?;
            let finite = c.pos.iter().chain(c.normal.iter()).all(|x| x.is_finite());
            if !finite || !c.force.is_finite() {
                return Err(ControlError::NonFinite("contact"));
            }
        }
        for &d in &input.desired {
            if d >= links {
                return Err(ControlError::UnknownLink {
                    index: d,
                    count: links,
                });
            }
            if let Some(Some(p)) = input.points.get(d) {
                check_mat("points.jac", &p.jac, 3, n)?;
                if p.pos.iter().any(|x| !x.is_finite()) {
                    return Err(ControlError::NonFinite("points.pos"));
                }
            }
        }
        Ok(())
    }

    /// One control step.
    pub fn step(&mut self, input: &ControlInput) -> Result<ControlOutput, ControlError> {
        self.validate(input)?;
        let n = self.structure.dof;
        let opts = &self.options.control;
        let inertia = Inertia::new(&input.mass).ok_or(ControlError::MassNotPositiveDefinite)?;
        let dt = self.state.t_prev.map_or(0.0, |tp| (input.t - tp).max(0.0));

        // Sets. Contacts are sorted by link so every output is in a canonical order.
        // (The skin already reports them sorted, one per link: then no copy is made.)
        let sorted = input.contacts.windows(2).all(|w| w[0].link < w[1].link);
        let contacts: std::borrow::Cow<'_, [super::Contact]> = if sorted {
            std::borrow::Cow::Borrowed(&input.contacts)
        } else {
            let mut c = input.contacts.clone();
            c.sort_by_key(|c| c.link);
            c.dedup_by_key(|c| c.link);
            std::borrow::Cow::Owned(c)
        };
        // Status hysteresis: links sensed within the last steps stay in C (the controller's
        // view only; the sensed contacts are what is logged and counted).
        let contacts = if opts.contact_hold_steps > 0 || !self.state.held.is_empty() {
            let held = hold_contacts(&mut self.state.held, &contacts, opts.contact_hold_steps);
            std::borrow::Cow::Owned(held)
        } else {
            contacts
        };
        let contact_links: Vec<usize> = contacts.iter().map(|c| c.link).collect();
        let mut desired = input.desired.clone();
        desired.sort_unstable();
        desired.dedup();
        let sets = ContactSets::with_guidance(
            &self.structure,
            &contact_links,
            &desired,
            self.motion.guides_without_contact(),
        );

        // Contact Jacobians nᵀJ (as columns) and τ_c (Eq. 14).
        let row_of = |link: usize| {
            let c = contacts
                .iter()
                .find(|c| c.link == link)
                .expect("contact of a set link");
            c.jac.tr_mul(&c.normal)
        };
        let rows_cd: Vec<DVector<f64>> = sets.c_and_d.iter().map(|&l| row_of(l)).collect();
        let rows_cnd: Vec<DVector<f64>> = sets.c_minus_d.iter().map(|&l| row_of(l)).collect();
        let mut tau_c = DVector::zeros(n);
        for r in &rows_cd {
            tau_c += r * opts.contact_force;
        }

        // τ_d (Eqs. 15–18).
        let reset_all = desired != self.state.prev_desired;
        let (tau_d, desired_points) = desired_torque(
            &mut self.state.references,
            &sets.d_minus_c,
            reset_all,
            &input.points,
            &contacts,
            &input.qd,
            input.t,
            dt,
            opts,
            &self.motion,
        );

        // τ_r: PD to the rest posture for the joints in K.
        let mut tau_r = DVector::zeros(n);
        for &i in &sets.k {
            let (kp, kd) = if i < self.structure.n_arm {
                (opts.arm_rest_kp, opts.arm_rest_kd)
            } else {
                (opts.rest_kp, opts.rest_kd)
            };
            tau_r[i] = kp * (self.structure.rest[i] - input.q[i]) - kd * input.qd[i];
        }

        // τ_e: the arm task.
        let (tau_e, ee_ref_pos, ee_ref_rot, median_normal) = match &self.task {
            ArmTask::Explore(task) => {
                let out = exploration_step(
                    &mut self.state.exploration,
                    input.t,
                    dt,
                    task,
                    &input.ee,
                    &input.qd,
                    &contacts,
                    &self.options.exploration,
                );
                (out.tau, out.ref_pos, out.ref_rot, out.median_normal)
            }
            ArmTask::None => (DVector::zeros(n), input.ee.pos, input.ee.rot, None),
        };

        // Algorithm 1 and Eq. 12.
        let tau0 = &tau_d + &tau_r + &tau_e;
        // Algorithm 1's undesired rows, unless its protection is off.
        let protected: &[DVector<f64>] = if opts.protect_undesired {
            &rows_cnd
        } else {
            &[]
        };
        let proj = contact_projection(
            &rows_cd,
            protected,
            &tau0,
            &inertia,
            opts.pinv_tolerance,
            opts.iterate_undesired,
        );
        let tau_contact = &tau_c + &proj.projected;

        // Top priority: joint-limit avoidance on the joints near a limit that the lower
        // levels would accelerate further towards it.
        let acc = inertia.solve_vec(&tau_contact);
        let mut limit_rows = Vec::new();
        let mut tau_limits = DVector::zeros(n);
        for i in 0..n {
            if !self.structure.limited[i] {
                continue;
            }
            let to_lower = input.q[i] - self.structure.lower[i];
            let to_upper = self.structure.upper[i] - input.q[i];
            let (dist, dir) = if to_lower < to_upper {
                (to_lower, 1.0)
            } else {
                (to_upper, -1.0)
            };
            let pushed = dir * acc[i] < 0.0 || dir * input.qd[i] < 0.0;
            if dist < opts.limit_margin && pushed {
                limit_rows.push(i);
                tau_limits[i] =
                    dir * opts.limit_kp * (opts.limit_margin - dist) - opts.limit_kd * input.qd[i];
            }
        }
        let tau_task = if limit_rows.is_empty() {
            tau_contact
        } else {
            let mut jl = DMatrix::zeros(limit_rows.len(), n);
            for (r, &i) in limit_rows.iter().enumerate() {
                jl[(r, i)] = 1.0;
            }
            let p = Projector::new(jl, &inertia, opts.pinv_tolerance);
            &tau_limits + p.apply(&tau_contact)
        };
        let tau = &tau_task + &input.bias;
        if tau.iter().any(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite("output torque"));
        }

        self.state.t_prev = Some(input.t);
        self.state.prev_desired = desired;
        let blocking = proj.blocking.iter().map(|&i| sets.c_minus_d[i]).collect();
        Ok(ControlOutput {
            tau,
            tau_c,
            tau_d,
            tau_r,
            tau_e,
            tau_null: proj.projected,
            tau_limits,
            tau_bias: input.bias.clone(),
            sets,
            blocking,
            desired_points,
            ee_ref_pos,
            ee_ref_rot,
            median_normal,
            waypoint: self.state.exploration.waypoint,
            phase: self.state.exploration.phase,
            rows_c_and_d: rows_cd,
            rows_c_minus_d: rows_cnd,
            tau0,
        })
    }
}
