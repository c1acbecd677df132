//! The multi-contact controller: Eq. 12 inside the priority stack of Algorithm 2.
//!
//! Priority levels, lowest first: (1) τ_d + τ_r + τ_e; (2) joint-limit avoidance, on the
//! joints held near a limit, added to τ_0 inside the contacts' null space
//! ([`held_joint_projection`]); (3) the contact tasks, τ_c with the modified projector
//! N_τ0 of Algorithm 1, so that Eqs. 8–9 hold for everything but τ_c. Gravity and Coriolis
//! torques are compensated outside the projections.
//!
//! [`Controller::step_into`] writes into a caller-owned [`ControlOutput`] and works in the
//! controller's [`Workspace`]: after the first steps have sized the buffers, a step makes no
//! heap allocation. [`Controller::step`] is the same step into a fresh output.
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::desired::{desired_torque_into, DesiredPoint, DesiredReference, DesiredStep};
use super::exploration::{exploration_step, ExplorationState, ExploreTask, Phase};
use super::hold::HeldContacts;
use super::linalg::reserve_to;
use super::nullspace::{contact_projection, held_joint_projection};
use super::workspace::{resize_rows, sized, zeroed, Workspace};
use super::{
    Contact, ContactSets, ControlError, ControlInput, ControllerOptions, DesiredMotion, LimitLevel,
    Structure,
};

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
    pub held: HeldContacts,
}

/// Everything the controller computed in one step.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Torques to apply (N·m): τ_c + N_τ0 τ_0 + b + g, τ_0 with τ_limits.
    pub tau: DVector<f64>,
    /// τ_c (Eq. 14).
    pub tau_c: DVector<f64>,
    /// τ_d (Eq. 15).
    pub tau_d: DVector<f64>,
    /// τ_r, rest posture of the joints in K.
    pub tau_r: DVector<f64>,
    /// τ_e, exploration task.
    pub tau_e: DVector<f64>,
    /// N_τ0 τ_0 (of [`ControlOutput::tau0`], with τ_limits).
    pub tau_null: DVector<f64>,
    /// Joint-limit torques on the held joints, added to τ_0 before the projection (zero
    /// when no joint is held).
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
    /// The torque the contact level projects: τ_0 = τ_d + τ_r + τ_e + τ_limits.
    pub tau0: DVector<f64>,
}

impl Default for ControlOutput {
    /// An empty output for [`Controller::step_into`] to fill (every vector has length 0).
    fn default() -> Self {
        let empty = || DVector::zeros(0);
        Self {
            tau: empty(),
            tau_c: empty(),
            tau_d: empty(),
            tau_r: empty(),
            tau_e: empty(),
            tau_null: empty(),
            tau_limits: empty(),
            tau_bias: empty(),
            sets: ContactSets::default(),
            blocking: Vec::new(),
            desired_points: Vec::new(),
            ee_ref_pos: Vector3::zeros(),
            ee_ref_rot: Matrix3::identity(),
            median_normal: None,
            waypoint: 0,
            phase: Phase::Approach,
            rows_c_and_d: Vec::new(),
            rows_c_minus_d: Vec::new(),
            tau0: empty(),
        }
    }
}

/// The controller: structure, options, task and state.
#[derive(Debug, Clone)]
pub struct Controller {
    structure: Structure,
    options: ControllerOptions,
    task: ArmTask,
    motion: DesiredMotion,
    state: ControllerState,
    /// Scratch memory of the steps (no state: see [`Workspace`]).
    ws: Workspace,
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

/// True when no entry is NaN or infinite. `x · 0` is ±0 for a finite x and NaN for a NaN or
/// an infinity, so the bits of the products or-ed together have an all-ones exponent field
/// exactly when some entry is not finite. One multiplication (its operand read from memory)
/// and one or per four entries in AVX2 lanes, without a branch or a dependency chain
/// through floating-point adds (the check runs over every matrix of the input each step).
fn all_finite(xs: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { all_finite_avx2(xs) };
    }
    all_finite_portable(xs)
}

/// [`all_finite`] compiled for AVX2: four entries per integer operation instead of two.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn all_finite_avx2(xs: &[f64]) -> bool {
    all_finite_portable(xs)
}

#[inline(always)]
fn all_finite_portable(xs: &[f64]) -> bool {
    finite_bits(or_zero_products(0, xs))
}

/// `acc` or-ed with the bits of `x · 0` for every entry x of `xs` (see [`all_finite`]). A
/// plain fold: the compiler splits the or-reduction into vector lanes itself.
#[inline(always)]
fn or_zero_products(acc: u64, xs: &[f64]) -> u64 {
    xs.iter().fold(acc, |a, x| a | (x * 0.0).to_bits())
}

/// Whether bits from [`or_zero_products`] came from finite values only.
#[inline(always)]
fn finite_bits(bits: u64) -> bool {
    bits & EXPONENT != EXPONENT
}

/// Whether every value of the input that [`Controller::first_input_error`] checks is
/// finite: [`input_bits`] in one pass, compiled for AVX2 when the processor has it.
fn input_is_finite(input: &ControlInput) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        return finite_bits(unsafe { input_bits_avx2(input) });
    }
    finite_bits(input_bits(input))
}

/// The exponent field of an f64.
const EXPONENT: u64 = 0x7ff0_0000_0000_0000;

/// [`input_bits`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn input_bits_avx2(input: &ControlInput) -> u64 {
    input_bits(input)
}

/// The bits of `x · 0` or-ed over every value of the input that must be finite (see
/// [`all_finite`]): the time, q, q̇, b + g, M, the end-effector, the contacts and the
/// points of the desired links. One accumulator through all of them, without a call or a
/// reduction per field.
#[inline(always)]
fn input_bits(input: &ControlInput) -> u64 {
    let mut acc = (input.t * 0.0).to_bits();
    let mut add = |xs: &[f64]| acc = or_zero_products(acc, xs);
    add(input.q.as_slice());
    add(input.qd.as_slice());
    add(input.bias.as_slice());
    add(input.mass.as_slice());
    add(input.ee.jac.as_slice());
    add(input.ee.pos.as_slice());
    add(input.ee.rot.as_slice());
    for c in &input.contacts {
        add(c.jac.as_slice());
        add(c.pos.as_slice());
        add(c.normal.as_slice());
        add(std::slice::from_ref(&c.force));
    }
    for &d in &input.desired {
        if let Some(Some(p)) = input.points.get(d) {
            add(p.jac.as_slice());
            add(p.pos.as_slice());
        }
    }
    acc
}

/// `out = jacᵀ v` for a 3×N Jacobian, entry by entry as nalgebra's `tr_mul_to` computes it
/// with a 3-vector (its three-term dot product, `(a + b) + c`), without its generic
/// dispatch.
pub(super) fn transpose_times_3(jac: &DMatrix<f64>, v: &Vector3<f64>, out: &mut [f64]) {
    debug_assert_eq!(jac.nrows(), 3);
    for (o, col) in out.iter_mut().zip(jac.as_slice().chunks_exact(3)) {
        *o = col[0] * v[0] + col[1] * v[1] + col[2] * v[2];
    }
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
        let (dof, links) = (structure.dof, structure.links());
        let mut state = ControllerState {
            references: vec![None; links],
            ..Default::default()
        };
        state.held.reserve(links, dof);
        reserve_to(&mut state.prev_desired, links);
        let ws = Workspace::new(&structure);
        Ok(Self {
            structure,
            options,
            task,
            motion: DesiredMotion::Explore,
            state,
            ws,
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

    /// The input checks: every dimension and link index, then one pass over all the
    /// values for NaN and infinity ([`input_bits`]). Only an input that fails them is
    /// checked field by field ([`Controller::first_input_error`]), which names the first
    /// failing field; both accept exactly the same inputs.
    fn validate(&self, input: &ControlInput) -> Result<(), ControlError> {
        if self.shapes_fit(input) && input_is_finite(input) {
            return Ok(());
        }
        self.first_input_error(input)
    }

    /// Whether every vector and matrix of the input has its dimensions and every link
    /// index is the robot's (the conditions of [`Controller::first_input_error`] besides
    /// finiteness).
    fn shapes_fit(&self, input: &ControlInput) -> bool {
        let n = self.structure.dof;
        let links = self.structure.links();
        let shape = |m: &DMatrix<f64>, rows: usize| m.nrows() == rows && m.ncols() == n;
        input.q.len() == n
            && input.qd.len() == n
            && input.bias.len() == n
            && input.mass.nrows() == n
            && input.mass.ncols() == n
            && shape(&input.ee.jac, 6)
            && input
                .contacts
                .iter()
                .all(|c| c.link < links && shape(&c.jac, 3))
            && input.desired.iter().all(|&d| {
                d < links
                    && match input.points.get(d) {
                        Some(Some(p)) => shape(&p.jac, 3),
                        _ => true,
                    }
            })
    }

    /// The first field of the input that is malformed or not finite, in the order of the
    /// fields; `Ok` when there is none.
    fn first_input_error(&self, input: &ControlInput) -> Result<(), ControlError> {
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
        // The small fixed-size parts with the same test as the matrices, inlined (an
        // iterator chain over them cost about 20 instructions an entry).
        if !(all_finite_portable(input.ee.pos.as_slice())
            && all_finite_portable(input.ee.rot.as_slice()))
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
            let finite =
                all_finite_portable(c.pos.as_slice()) && all_finite_portable(c.normal.as_slice());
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
                if !all_finite_portable(p.pos.as_slice()) {
                    return Err(ControlError::NonFinite("points.pos"));
                }
            }
        }
        Ok(())
    }

    /// One control step.
    pub fn step(&mut self, input: &ControlInput) -> Result<ControlOutput, ControlError> {
        let mut out = ControlOutput::default();
        self.step_into(input, &mut out)?;
        Ok(out)
    }

    /// One control step into `out`, reusing its storage (any earlier output of any
    /// controller will do, or [`ControlOutput::default`]). On error `out` holds partial
    /// results.
    #[expect(
        clippy::expect_used,
        reason = "an invariant, not input: contact of a set link"
    )]
    pub fn step_into(
        &mut self,
        input: &ControlInput,
        out: &mut ControlOutput,
    ) -> Result<(), ControlError> {
        self.validate(input)?;
        let n = self.structure.dof;
        let Self {
            structure,
            options,
            task,
            motion,
            state,
            ws,
        } = self;
        let opts = &options.control;
        if !ws.inertia.factor(&input.mass) {
            return Err(ControlError::MassNotPositiveDefinite);
        }
        let dt = state.t_prev.map_or(0.0, |tp| (input.t - tp).max(0.0));

        // Sets. Contacts are sorted by link so every output is in a canonical order.
        // (The skin already reports them sorted, one per link: then no copy is made.)
        let sorted = input.contacts.windows(2).all(|w| w[0].link < w[1].link);
        let sensed: &[Contact] = if sorted {
            &input.contacts
        } else {
            ws.sorted_contacts.clear();
            for c in &input.contacts {
                ws.sorted_contacts.push(c);
            }
            ws.sorted_contacts.sort_dedup_by_link();
            ws.sorted_contacts.as_slice()
        };
        // Status hysteresis: links sensed within the last steps stay in C (the controller's
        // view only; the sensed contacts are what is logged and counted).
        let contacts = if opts.contact_hold_steps > 0 || !state.held.is_empty() {
            let hold = opts.contact_hold_steps;
            state.held.update(sensed, hold, &mut ws.contacts)
        } else {
            sensed
        };
        ws.contact_links.clear();
        ws.contact_links.extend(contacts.iter().map(|c| c.link));
        ws.desired.clear();
        ws.desired.extend_from_slice(&input.desired);
        ws.desired.sort_unstable();
        ws.desired.dedup();
        // The output's lists get room for every link once.
        let links = structure.links();
        for v in [
            &mut out.sets.c_and_d,
            &mut out.sets.c_minus_d,
            &mut out.sets.d_minus_c,
            &mut out.blocking,
        ] {
            reserve_to(v, links);
        }
        reserve_to(&mut out.sets.k, n);
        reserve_to(&mut out.desired_points, links);
        let guided = motion.guides_without_contact();
        out.sets
            .fill(structure, &ws.contact_links, &ws.desired, guided);
        let sets = &out.sets;

        // Contact Jacobians nᵀJ (as columns) and τ_c (Eq. 14).
        let spare = &mut ws.spare_rows;
        resize_rows(&mut out.rows_c_and_d, sets.c_and_d.len(), n, spare);
        resize_rows(&mut out.rows_c_minus_d, sets.c_minus_d.len(), n, spare);
        let row_of = |link: usize, row: &mut DVector<f64>| {
            let c = contacts
                .iter()
                .find(|c| c.link == link)
                .expect("contact of a set link");
            transpose_times_3(&c.jac, &c.normal, row.as_mut_slice());
        };
        for (row, &l) in out.rows_c_and_d.iter_mut().zip(&sets.c_and_d) {
            row_of(l, row);
        }
        for (row, &l) in out.rows_c_minus_d.iter_mut().zip(&sets.c_minus_d) {
            row_of(l, row);
        }
        zeroed(&mut out.tau_c, n);
        for r in &out.rows_c_and_d {
            for (t, x) in out.tau_c.as_mut_slice().iter_mut().zip(r.as_slice()) {
                *t += x * opts.contact_force;
            }
        }

        // τ_d (Eqs. 15–18).
        let reset_all = ws.desired != state.prev_desired;
        let step = DesiredStep {
            d_minus_c: &sets.d_minus_c,
            reset_all,
            points: &input.points,
            contacts,
            qd: &input.qd,
            t: input.t,
            dt,
        };
        sized(&mut out.tau_d, n);
        desired_torque_into(
            &mut state.references,
            &step,
            opts,
            motion,
            &mut out.tau_d,
            &mut out.desired_points,
        );

        // τ_r: PD to the rest posture for the joints in K.
        zeroed(&mut out.tau_r, n);
        for &i in &sets.k {
            let (kp, kd) = if i < structure.n_arm {
                (opts.arm_rest_kp, opts.arm_rest_kd)
            } else {
                (opts.rest_kp, opts.rest_kd)
            };
            out.tau_r[i] = kp * (structure.rest[i] - input.q[i]) - kd * input.qd[i];
        }

        // τ_e: the arm task.
        sized(&mut out.tau_e, n);
        match task {
            ArmTask::Explore(task) => {
                let e = exploration_step(
                    &mut state.exploration,
                    input.t,
                    dt,
                    task,
                    &input.ee,
                    &input.qd,
                    contacts,
                    &options.exploration,
                    &mut out.tau_e,
                );
                (out.ee_ref_pos, out.ee_ref_rot, out.median_normal) =
                    (e.ref_pos, e.ref_rot, e.median_normal);
            }
            ArmTask::None => {
                out.tau_e.fill(0.0);
                (out.ee_ref_pos, out.ee_ref_rot, out.median_normal) =
                    (input.ee.pos, input.ee.rot, None);
            }
        }

        // Algorithm 1 and Eq. 12.
        sized(&mut out.tau0, n);
        let parts = out.tau_d.as_slice().iter().zip(out.tau_r.as_slice());
        for ((t, (d, r)), e) in out
            .tau0
            .as_mut_slice()
            .iter_mut()
            .zip(parts)
            .zip(out.tau_e.as_slice())
        {
            *t = d + r + e;
        }
        // Algorithm 1's undesired rows, unless its protection is off.
        let protected: &[DVector<f64>] = if opts.protect_undesired {
            &out.rows_c_minus_d
        } else {
            &[]
        };
        sized(&mut out.tau_null, n);
        let top_priority = opts.limit_level == LimitLevel::TopPriority;
        ws.projection.skip_refinement = top_priority;
        contact_projection(
            &out.rows_c_and_d,
            protected,
            &out.tau0,
            &ws.inertia,
            opts.pinv_tolerance,
            opts.iterate_undesired,
            &mut ws.projection,
            &mut out.tau_null,
        );
        set_sum(
            &mut ws.tau_contact,
            out.tau_c.as_slice(),
            out.tau_null.as_slice(),
        );

        // Joint-limit avoidance on the joints near a limit that the contact level would
        // accelerate further towards it (or that move towards it). The acceleration
        // M⁻¹ (τ_c + N_τ0 τ_0) is only solved for when some joint is near a limit.
        let mut acc_solved = false;
        ws.limit_rows.clear();
        ws.limit_torques.clear();
        let (q, qd) = (input.q.as_slice(), input.qd.as_slice());
        for i in 0..n {
            if !structure.limited[i] {
                continue;
            }
            let to_lower = q[i] - structure.lower[i];
            let to_upper = structure.upper[i] - q[i];
            let (dist, dir) = if to_lower < to_upper {
                (to_lower, 1.0)
            } else {
                (to_upper, -1.0)
            };
            if !(dist < opts.limit_margin) {
                continue;
            }
            if !acc_solved {
                ws.acc.clear();
                ws.acc.extend_from_slice(&ws.tau_contact);
                ws.inertia.solve_in_place(&mut ws.acc);
                acc_solved = true;
            }
            let pushed = dir * ws.acc[i] < 0.0 || dir * qd[i] < 0.0;
            if pushed {
                ws.limit_rows.push(i);
                ws.limit_torques
                    .push(dir * opts.limit_kp * (opts.limit_margin - dist) - opts.limit_kd * qd[i]);
            }
        }
        // With a held joint, the limit level acts on τ_0 before the contact projection
        // (`held_joint_projection`): τ_0 ← τ_0 + τ_limits, N_τ0 τ_0 again, so that Eqs. 8–9
        // hold for everything but τ_c.
        zeroed(&mut out.tau_limits, n);
        sized(&mut out.tau, n);
        if top_priority {
            // The controller of earlier versions: the held joints' task above the contacts,
            // τ_task = τ_limits + N_limits (τ_c + N_τ0 τ_0).
            if ws.limit_rows.is_empty() {
                out.tau.copy_from_slice(&ws.tau_contact);
            } else {
                for (&i, &f) in ws.limit_rows.iter().zip(&ws.limit_torques) {
                    out.tau_limits[i] = f;
                }
                let p = &mut ws.limits;
                p.start(n, ws.limit_rows.len());
                for (r, &i) in ws.limit_rows.iter().enumerate() {
                    p.set_unit_row(r, i, &ws.inertia);
                }
                p.finish(opts.pinv_tolerance);
                p.apply_into(&ws.tau_contact, out.tau.as_mut_slice());
                for (t, l) in out
                    .tau
                    .as_mut_slice()
                    .iter_mut()
                    .zip(out.tau_limits.as_slice())
                {
                    *t += l;
                }
            }
        } else if !ws.limit_rows.is_empty() {
            ws.tau0_plain.clear();
            ws.tau0_plain.extend_from_slice(out.tau0.as_slice());
            held_joint_projection(
                &out.rows_c_and_d,
                protected,
                &ws.tau0_plain,
                &ws.inertia,
                opts.pinv_tolerance,
                opts.iterate_undesired,
                &ws.limit_rows,
                &ws.limit_torques,
                &mut ws.projection,
                &mut ws.held,
                out.tau_limits.as_mut_slice(),
                out.tau0.as_mut_slice(),
                out.tau_null.as_mut_slice(),
            );
            set_sum(
                &mut ws.tau_contact,
                out.tau_c.as_slice(),
                out.tau_null.as_slice(),
            );
        }
        // τ = τ_c + N_τ0 τ_0 + b + g (with the top-priority level, τ_task + b + g).
        if !top_priority {
            out.tau.copy_from_slice(&ws.tau_contact);
        }
        for (t, b) in out.tau.as_mut_slice().iter_mut().zip(input.bias.as_slice()) {
            *t += b;
        }
        if !all_finite(out.tau.as_slice()) {
            return Err(ControlError::NonFinite("output torque"));
        }

        state.t_prev = Some(input.t);
        std::mem::swap(&mut state.prev_desired, &mut ws.desired);
        sized(&mut out.tau_bias, n);
        out.tau_bias.copy_from(&input.bias);
        out.blocking.clear();
        out.blocking.extend(
            ws.projection
                .blocking
                .iter()
                .map(|&i| out.sets.c_minus_d[i]),
        );
        out.waypoint = state.exploration.waypoint;
        out.phase = state.exploration.phase;
        Ok(())
    }
}

/// `dst = a + b` element by element (τ_c + N_τ0 τ_0), in `dst`'s allocation.
fn set_sum(dst: &mut Vec<f64>, a: &[f64], b: &[f64]) {
    dst.clear();
    dst.extend(a.iter().zip(b).map(|(x, y)| x + y));
}

#[cfg(test)]
mod tests {
    use super::{
        all_finite, all_finite_portable, finite_bits, input_bits, input_is_finite,
        transpose_times_3,
    };
    use nalgebra::{DMatrix, DVector, Vector3};

    #[test]
    fn transpose_times_3_is_nalgebras_product() {
        let jac = DMatrix::from_fn(3, 23, |i, j| ((i * 31 + j * 17) % 19) as f64 / 7.0 - 1.3);
        let v = Vector3::new(0.3, -1.7, 2.1).normalize();
        let mut expected = DVector::zeros(23);
        jac.tr_mul_to(&v, &mut expected);
        let mut out = vec![0.0; 23];
        transpose_times_3(&jac, &v, &mut out);
        for (x, y) in out.iter().zip(expected.iter()) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }

    #[test]
    fn the_one_pass_check_finds_a_non_finite_value_in_every_field() {
        use crate::control::{Contact, ControlInput, PointKinematics};
        let n = 5;
        let mut input = ControlInput {
            q: DVector::from_element(n, 0.5),
            qd: DVector::from_element(n, -0.5),
            mass: DMatrix::identity(n, n),
            bias: DVector::from_element(n, 1.0),
            points: vec![None, None],
            desired: vec![1],
            ..Default::default()
        };
        input.ee.jac = DMatrix::from_element(6, n, 0.25);
        let contact = Contact {
            link: 0,
            pos: Vector3::new(0.1, 0.2, 0.3),
            normal: Vector3::z(),
            force: 0.5,
            jac: DMatrix::from_element(3, n, 0.5),
        };
        input.contacts = vec![contact.clone(), contact];
        input.points[1] = Some(PointKinematics {
            pos: Vector3::new(0.3, 0.2, 0.1),
            jac: DMatrix::from_element(3, n, -0.5),
        });
        type Spoil = fn(&mut ControlInput, f64);
        let spoils: [Spoil; 14] = [
            |i, x| i.t = x,
            |i, x| i.q[4] = x,
            |i, x| i.qd[0] = x,
            |i, x| i.bias[2] = x,
            |i, x| i.mass[(4, 0)] = x,
            |i, x| i.ee.jac[(5, 4)] = x,
            |i, x| i.ee.pos[1] = x,
            |i, x| i.ee.rot[(2, 2)] = x,
            |i, x| i.contacts[1].jac[(2, 4)] = x,
            |i, x| i.contacts[1].pos[2] = x,
            |i, x| i.contacts[0].normal[0] = x,
            |i, x| i.contacts[1].force = x,
            |i, x| i.points[1].as_mut().unwrap().jac[(0, 3)] = x,
            |i, x| i.points[1].as_mut().unwrap().pos[2] = x,
        ];
        let finite = |i: &ControlInput| {
            let portable = finite_bits(input_bits(i));
            assert_eq!(input_is_finite(i), portable);
            portable
        };
        assert!(finite(&input));
        for spoil in spoils {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut i = input.clone();
                spoil(&mut i, bad);
                assert!(!finite(&i), "{bad}");
            }
            // Finite values of any size pass.
            let mut i = input.clone();
            spoil(&mut i, -f64::MAX);
            assert!(finite(&i));
        }
        // Points of links outside D are not checked.
        input.points[0] = input.points[1].clone();
        input.points[0].as_mut().unwrap().pos[0] = f64::NAN;
        assert!(finite(&input));
    }

    #[test]
    fn all_finite_finds_every_nan_and_infinity() {
        let finite = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
        ];
        for len in [0, 1, 7, 8, 9, 23, 64] {
            let v: Vec<f64> = (0..len).map(|i| finite[i % finite.len()]).collect();
            assert!(all_finite(&v), "length {len}");
            assert!(all_finite_portable(&v), "length {len}");
            for pos in 0..len {
                for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut w = v.clone();
                    w[pos] = bad;
                    assert!(!all_finite(&w), "length {len}, {bad} at {pos}");
                    assert!(!all_finite_portable(&w), "length {len}, {bad} at {pos}");
                }
            }
        }
    }
}
