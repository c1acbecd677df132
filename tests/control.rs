//! Controller tests on synthetic inputs: the null-space identities of Eqs. 8–9 on random
//! inertia matrices and Jacobians, singular and ill-conditioned cases, the sets of Eq. 13,
//! the contact torque of Eq. 14, the exploration velocity of Eq. 18 and Appendix A's frames.
use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};
use palpate::control::nullspace::{
    contact_projection, held_joint_projection, HeldJointWorkspace, Inertia, ProjectionWorkspace,
    Projector,
};
use palpate::control::*;
use palpate::model::{HandKind, JointSpec, LinkPart, LinkSpec, RobotSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_spd(n: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.gen_range(-1.0..1.0));
    &a * a.transpose() + DMatrix::identity(n, n) * 0.05
}

fn random_rows(m: usize, n: usize, rng: &mut ChaCha8Rng) -> Vec<DVector<f64>> {
    (0..m)
        .map(|_| DVector::from_fn(n, |_, _| rng.gen_range(-1.0..1.0)))
        .collect()
}

fn stack(rows: &[DVector<f64>], n: usize) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(rows.len(), n);
    for (r, row) in rows.iter().enumerate() {
        j.row_mut(r).copy_from(&row.transpose());
    }
    j
}

/// What the tests read of Algorithm 1: the blocking rows and N_τ0 τ_0.
struct Projection {
    blocking: Vec<usize>,
    projected: DVector<f64>,
}

fn project(
    desired: &[DVector<f64>],
    undesired: &[DVector<f64>],
    tau0: &DVector<f64>,
    inertia: &Inertia,
    iterate: bool,
) -> Projection {
    let mut ws = ProjectionWorkspace::default();
    let mut projected = DVector::zeros(tau0.len());
    contact_projection(
        desired,
        undesired,
        tau0,
        inertia,
        1e-9,
        iterate,
        &mut ws,
        &mut projected,
    );
    Projection {
        blocking: ws.blocking,
        projected,
    }
}

#[test]
fn projector_satisfies_eq8_on_random_inputs() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for trial in 0..200 {
        let n = 23;
        let m = 1 + trial % 12;
        let mass = random_spd(n, &mut rng);
        let inertia = Inertia::new(&mass).unwrap();
        let jac = stack(&random_rows(m, n, &mut rng), n);
        let p = Projector::new(jac.clone(), &inertia, 1e-9);
        let minv = mass.clone().try_inverse().unwrap();
        let lhs = &jac * &minv * p.matrix();
        let scale = (&jac * &minv).amax();
        assert!(
            lhs.amax() < 1e-9 * scale,
            "trial {trial}: |J M⁻¹ N| = {}",
            lhs.amax()
        );
        // The factored application equals the matrix.
        let tau = DVector::from_fn(n, |_, _| rng.gen_range(-5.0..5.0));
        let diff = (p.apply(&tau) - p.matrix() * &tau).amax();
        assert!(diff < 1e-9 * tau.amax());
        // A torque in the range of Jᵀ is removed entirely only when it is task force:
        // N Jᵀ λ ≈ 0 (N annihilates task forces).
        let lambda = DVector::from_fn(m, |_, _| rng.gen_range(-1.0..1.0));
        let f = jac.transpose() * lambda;
        assert!(p.apply(&f).amax() < 1e-8 * f.amax().max(1.0));
    }
}

#[test]
fn modified_projection_satisfies_eq8_and_eq9_on_random_inputs() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut blocked_some = 0;
    for trial in 0..300 {
        let n = 23;
        let mass = random_spd(n, &mut rng);
        let inertia = Inertia::new(&mass).unwrap();
        let desired = random_rows(trial % 7, n, &mut rng);
        let undesired = random_rows(1 + trial % 5, n, &mut rng);
        let tau0 = DVector::from_fn(n, |_, _| rng.gen_range(-2.0..2.0));
        let out = project(&desired, &undesired, &tau0, &inertia, true);
        let acc = mass.clone().try_inverse().unwrap() * &out.projected;
        let scale = tau0.amax() * 100.0;
        for (i, r) in desired.iter().enumerate() {
            assert!(
                r.dot(&acc).abs() < 1e-9 * scale,
                "trial {trial}: desired {i} accelerated"
            );
        }
        for (i, r) in undesired.iter().enumerate() {
            assert!(
                r.dot(&acc) <= 1e-9 * scale,
                "trial {trial}: undesired {i} pushed: {}",
                r.dot(&acc)
            );
        }
        // Undesired contacts that are not blocked keep their (non-positive) acceleration.
        blocked_some += usize::from(!out.blocking.is_empty());
    }
    assert!(
        blocked_some > 50,
        "the inequality was active in only {blocked_some} trials"
    );
}

#[test]
fn single_pass_algorithm1_blocks_exactly_the_pushed_contacts() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 10;
    let mass = random_spd(n, &mut rng);
    let inertia = Inertia::new(&mass).unwrap();
    let undesired = random_rows(6, n, &mut rng);
    let tau0 = DVector::from_fn(n, |_, _| rng.gen_range(-2.0..2.0));
    let minv_tau = mass.clone().try_inverse().unwrap() * &tau0;
    let expected: Vec<usize> = (0..6)
        .filter(|&i| undesired[i].dot(&minv_tau) > 0.0)
        .collect();
    let out = project(&[], &undesired, &tau0, &inertia, false);
    assert_eq!(out.blocking, expected);
    assert!(!expected.is_empty() && expected.len() < 6);
}

/// Two desired rows that differ by δ (two contacts on adjacent phalanxes at their knuckle,
/// as in Exp 3): A = J M⁻¹ Jᵀ is ill conditioned and inverted from its eigen-decomposition.
/// Eq. 8 holds to 1e-12 of the unprojected acceleration along every direction the
/// pseudo-inverse keeps; along a dropped one (eigenvalue ≤ 1e-9 λ_max), exactly the lower
/// levels' acceleration passes, `(I − A A⁺) J M⁻¹ τ_0`.
#[test]
fn nearly_parallel_rows_keep_eq8_exact_on_the_kept_directions() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let n = 23;
    let (mut kept, mut dropped) = (0, 0);
    for trial in 0..60 {
        let mass = random_spd(n, &mut rng);
        let inertia = Inertia::new(&mass).unwrap();
        let chol = mass.clone().cholesky().unwrap();
        let mut rows = random_rows(2 + trial % 4, n, &mut rng);
        let delta = [3e-3, 3e-4, 1e-4, 1e-7][trial % 4];
        let d = DVector::from_fn(n, |_, _| rng.gen_range(-1.0..1.0));
        rows.push(&rows[0] + d * delta);
        let tau0 = DVector::from_fn(n, |_, _| rng.gen_range(-2.0..2.0));
        let out = project(&rows, &[], &tau0, &inertia, true);
        let jac = stack(&rows, n);
        let unprojected = &jac * chol.solve(&tau0);
        let task = &jac * chol.solve(&out.projected);
        let scale = unprojected.amax();
        // The directions palpate's pseudo-inverse drops, from the test's own decomposition.
        let a = &jac * chol.solve(&jac.transpose());
        let eig = SymmetricEigen::new((&a + a.transpose()) * 0.5);
        let lmax = eig.eigenvalues.max();
        let mut passed = DVector::zeros(rows.len());
        for (k, &l) in eig.eigenvalues.iter().enumerate() {
            if l <= 1e-9 * lmax {
                let v = eig.eigenvectors.column(k);
                passed += v * v.dot(&unprojected);
            }
        }
        if passed.amax() > 0.0 {
            dropped += 1;
        } else {
            kept += 1;
        }
        let left = (&task - &passed).amax() / scale;
        assert!(
            left < 1e-12,
            "trial {trial} (δ = {delta:e}): Eq. 8 to {left:e}"
        );
    }
    assert!(kept > 30 && dropped > 10, "{kept} kept, {dropped} dropped");
}

/// N x = x − Jᵀ (J M⁻¹ Jᵀ)⁻¹ J M⁻¹ x for the rows of J, from dense matrices (the test's own
/// arithmetic, independent of `nullspace.rs`).
fn dense_projector(rows: &[DVector<f64>], mass: &DMatrix<f64>) -> DMatrix<f64> {
    let n = mass.nrows();
    if rows.is_empty() {
        return DMatrix::identity(n, n);
    }
    let jac = stack(rows, n);
    let chol = mass.clone().cholesky().unwrap();
    let minv_jt = chol.solve(&jac.transpose());
    let a = &jac * &minv_jt;
    let a_inv = a.cholesky().unwrap().inverse();
    DMatrix::identity(n, n) - jac.transpose() * a_inv * minv_jt.transpose()
}

/// Issue 28: the joint-limit level added to τ_0 before Algorithm 1's projection keeps Eq. 8
/// and Eq. 9 exact for the whole projected torque, and gives the held joints the
/// acceleration of their limit torques f through the contacts' null space:
/// `E M⁻¹ N_τ0 (τ_0 + τ_limits) = S f`, `S = E M⁻¹ N_τ0 Eᵀ`.
#[test]
fn held_joints_keep_eqs_8_and_9_exact_and_get_their_limit_torques() {
    let mut rng = ChaCha8Rng::seed_from_u64(28);
    let (mut grew, mut worst8, mut worst9) = (0, 0.0_f64, 0.0_f64);
    for trial in 0..300 {
        let n = 23;
        let mass = random_spd(n, &mut rng);
        let inertia = Inertia::new(&mass).unwrap();
        let chol = mass.clone().cholesky().unwrap();
        let desired = random_rows(trial % 6, n, &mut rng);
        let undesired = random_rows(1 + trial % 5, n, &mut rng);
        let tau0 = DVector::from_fn(n, |_, _| rng.gen_range(-2.0..2.0));
        let mut held: Vec<usize> = (0..1 + trial % 4).map(|_| rng.gen_range(0..n)).collect();
        held.sort_unstable();
        held.dedup();
        let f: Vec<f64> = held.iter().map(|_| rng.gen_range(-0.5..0.5)).collect();
        let mut ws = ProjectionWorkspace::default();
        let mut hw = HeldJointWorkspace::default();
        let mut projected = DVector::zeros(n);
        contact_projection(
            &desired,
            &undesired,
            &tau0,
            &inertia,
            1e-9,
            true,
            &mut ws,
            &mut projected,
        );
        let plain_blocking = ws.blocking.clone();
        let (mut tau_limits, mut tau0_held) = (vec![0.0; n], vec![0.0; n]);
        held_joint_projection(
            &desired,
            &undesired,
            tau0.as_slice(),
            &inertia,
            1e-9,
            true,
            &held,
            &f,
            &mut ws,
            &mut hw,
            &mut tau_limits,
            &mut tau0_held,
            projected.as_mut_slice(),
        );
        grew += usize::from(ws.blocking.len() > plain_blocking.len());
        assert!(plain_blocking.iter().all(|i| ws.blocking.contains(i)));
        // τ_limits acts on the held joints only, and the projected torque is τ_0 + τ_limits.
        for k in 0..n {
            if !held.contains(&k) {
                assert_eq!(tau_limits[k], 0.0, "trial {trial}: joint {k} not held");
            }
            assert_eq!(tau0_held[k], tau0[k] + tau_limits[k]);
        }
        let tau0_held = DVector::from_vec(tau0_held);
        // Eqs. 8 and 9 for all of N_τ0 (τ_0 + τ_limits), relative to its unprojected
        // acceleration.
        let acc = chol.solve(&projected);
        let unprojected = chol.solve(&tau0_held);
        let scale = desired
            .iter()
            .chain(&undesired)
            .map(|r| r.dot(&unprojected).abs())
            .fold(0.0, f64::max);
        for r in &desired {
            worst8 = worst8.max(r.dot(&acc).abs() / scale);
        }
        for r in &undesired {
            worst9 = worst9.max(r.dot(&acc) / scale);
        }
        // The projection is N_τ0 (τ_0 + τ_limits) for J_τ0 = C∩D and the blocking rows.
        let rows: Vec<DVector<f64>> = desired
            .iter()
            .cloned()
            .chain(ws.blocking.iter().map(|&i| undesired[i].clone()))
            .collect();
        let n_c = dense_projector(&rows, &mass);
        let expected = &n_c * &tau0_held;
        assert!(
            (&expected - &projected).amax() < 1e-9 * tau0_held.amax(),
            "trial {trial}: not N_τ0 (τ_0 + τ_limits)"
        );
        // The held joints: E M⁻¹ N_τ0 (τ_0 + τ_limits) = S f.
        let minv_n = chol.solve(&n_c);
        for (j, &a) in held.iter().enumerate() {
            let sf: f64 = held
                .iter()
                .zip(&f)
                .map(|(&b, fb)| minv_n[(a, b)] * fb)
                .sum();
            let size = held
                .iter()
                .map(|&b| minv_n[(a, b)].abs())
                .fold(0.0, f64::max);
            assert!(
                (acc[a] - sf).abs() < 1e-8 * size.max(1e-300) * (1.0 + tau0.amax()),
                "trial {trial}: held joint {j} ({a}) accelerates by {} instead of {sf}",
                acc[a]
            );
        }
    }
    assert!(worst8 < 1e-12, "Eq. 8 to {worst8:e}");
    assert!(worst9 < 1e-12, "Eq. 9 to {worst9:e}");
    assert!(
        grew > 10,
        "the limit torques made rows blocking in only {grew} trials"
    );
}

#[test]
fn singular_and_ill_conditioned_tasks_give_finite_torques() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let n = 23;
    let mass = random_spd(n, &mut rng);
    let inertia = Inertia::new(&mass).unwrap();
    let minv = mass.clone().try_inverse().unwrap();
    let base = random_rows(3, n, &mut rng);
    let mut nearly = base[0].clone();
    nearly[0] += 1e-13;
    let cases: Vec<(&str, Vec<DVector<f64>>)> = vec![
        (
            "duplicate rows",
            vec![base[0].clone(), base[0].clone(), base[1].clone()],
        ),
        ("zero row", vec![DVector::zeros(n), base[1].clone()]),
        ("all zero", vec![DVector::zeros(n), DVector::zeros(n)]),
        ("nearly parallel", vec![base[0].clone(), nearly]),
        (
            "dependent",
            vec![
                base[0].clone(),
                base[1].clone(),
                &base[0] * 2.0 - &base[1] * 3.0,
            ],
        ),
        ("more rows than dofs", random_rows(30, n, &mut rng)),
        ("tiny scale", base.iter().map(|r| r * 1e-150).collect()),
    ];
    for (name, rows) in cases {
        let jac = stack(&rows, n);
        let p = Projector::new(jac.clone(), &inertia, 1e-9);
        let tau = DVector::from_fn(n, |_, _| rng.gen_range(-3.0..3.0));
        let out = p.apply(&tau);
        assert!(
            out.iter().all(|x| x.is_finite()),
            "{name}: non-finite torque"
        );
        assert!(
            out.amax() < 1e3 * tau.amax(),
            "{name}: torque blew up to {}",
            out.amax()
        );
        let acc = &jac * &minv * &out;
        let scale = (&jac * &minv).amax() * tau.amax();
        assert!(
            acc.amax() <= 1e-7 * scale.max(1e-300),
            "{name}: task accelerated by {}",
            acc.amax()
        );
    }
}

/// A small robot: a 2-joint "arm" with two 3-joint fingers and a palm.
fn toy_spec() -> RobotSpec {
    let joint = |name: &str| JointSpec {
        name: name.into(),
        lower: -1.0,
        upper: 1.0,
        limited: true,
        effort: 1.0,
        rest: 0.2,
        initial: 0.0,
    };
    let names = ["a0", "a1", "f0j0", "f0j1", "f0j2", "f1j0", "f1j1", "f1j2"];
    let joints = names.iter().map(|n| joint(n)).collect();
    let link = |name: &str, part, chain: Vec<usize>, desired| LinkSpec {
        name: name.into(),
        part,
        chain,
        center_site: format!("{name}_center"),
        desired,
    };
    let finger = |f: usize, s: usize| LinkPart::Finger {
        finger: f,
        segment: s,
        thumb: f == 1,
    };
    RobotSpec {
        hand: HandKind::Allegro,
        joints,
        links: vec![
            link("arm0", LinkPart::Arm(0), vec![0], false),
            link("arm1", LinkPart::Arm(1), vec![0, 1], false),
            link("palm", LinkPart::Palm, vec![0, 1], false),
            link("f0a", finger(0, 1), vec![0, 1, 2], true),
            link("f0b", finger(0, 2), vec![0, 1, 2, 3], true),
            link("f0c", finger(0, 3), vec![0, 1, 2, 3, 4], true),
            link("f1a", finger(1, 1), vec![0, 1, 5], false),
            link("f1b", finger(1, 2), vec![0, 1, 5, 6], false),
            link("f1c", finger(1, 3), vec![0, 1, 5, 6, 7], false),
        ],
        ee_site: "ee".into(),
        n_arm: 2,
    }
}

#[test]
fn joint_set_k_follows_eq13() {
    let s = Structure::new(&toy_spec());
    // No contact: every joint is in K.
    let none = ContactSets::new(&s, &[], &[3, 4, 5]);
    assert_eq!(none.k, (0..8).collect::<Vec<_>>());
    assert_eq!(none.d_minus_c, vec![3, 4, 5]);
    // A desired contact on finger 0's middle link: finger 1 (no contact, no desired point)
    // is in K, the arm and finger 0 (ancestors and descendants of the contact) are not.
    let sets = ContactSets::new(&s, &[4], &[3, 4, 5]);
    assert_eq!(sets.c_and_d, vec![4]);
    assert_eq!(sets.d_minus_c, vec![3, 5]);
    assert_eq!(sets.k, vec![5, 6, 7]);
    // An undesired contact on finger 1's distal link takes finger 1 out of K.
    let sets = ContactSets::new(&s, &[4, 8], &[3, 4, 5]);
    assert_eq!(sets.c_minus_d, vec![8]);
    assert!(sets.k.is_empty());
    // A contact on the proximal link of finger 1 also removes its distal joints (they lie
    // on the chain through the contact's joint).
    let sets = ContactSets::new(&s, &[6], &[]);
    assert_eq!(sets.k, vec![2, 3, 4]);
}

fn toy_input(rng: &mut ChaCha8Rng, contact_links: &[usize]) -> ControlInput {
    let n = 8;
    let jac_for = |rng: &mut ChaCha8Rng, chain: &[usize]| {
        DMatrix::from_fn(3, n, |_, c| {
            if chain.contains(&c) {
                rng.gen_range(-0.1..0.1)
            } else {
                0.0
            }
        })
    };
    let spec = toy_spec();
    let contacts = contact_links
        .iter()
        .map(|&l| Contact {
            link: l,
            pos: Vector3::new(0.5, 0.0, 0.1 * l as f64),
            normal: Vector3::new(rng.gen_range(-0.3..0.3), 0.1, -1.0).normalize(),
            force: 0.5,
            jac: jac_for(rng, &spec.links[l].chain),
        })
        .collect();
    let points = (0..spec.links.len())
        .map(|l| {
            Some(PointKinematics {
                pos: Vector3::new(0.45, 0.02 * l as f64, 0.1 * l as f64),
                jac: jac_for(rng, &spec.links[l].chain),
            })
        })
        .collect();
    let mut ee_jac = DMatrix::zeros(6, n);
    for r in 0..6 {
        for c in 0..2 {
            ee_jac[(r, c)] = rng.gen_range(-0.5..0.5);
        }
    }
    ControlInput {
        t: 0.0,
        q: DVector::from_fn(n, |_, _| rng.gen_range(-0.5..0.5)),
        qd: DVector::from_fn(n, |_, _| rng.gen_range(-0.1..0.1)),
        mass: random_spd(n, rng) * 0.1,
        bias: DVector::from_fn(n, |_, _| rng.gen_range(-1.0..1.0)),
        contacts,
        points,
        ee: EndEffector {
            pos: Vector3::new(0.4, 0.0, 0.3),
            rot: Matrix3::identity(),
            jac: ee_jac,
        },
        desired: vec![3, 4, 5],
    }
}

fn explore_task() -> ArmTask {
    ArmTask::Explore(ExploreTask {
        approach_target: Vector3::new(0.6, 0.0, 0.2),
        waypoints: vec![Vector3::new(0.7, 0.1, 0.3), Vector3::new(0.6, -0.1, 0.3)],
    })
}

/// A controller of the toy robot with the default options and the exploration task.
fn toy_controller() -> Controller {
    Controller::new(
        Structure::new(&toy_spec()),
        ControllerOptions::default(),
        explore_task(),
    )
    .unwrap()
}

#[test]
fn controller_torques_respect_the_contact_tasks() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for trial in 0..50 {
        let mut ctrl = toy_controller();
        let input = toy_input(&mut rng, &[3, 7]);
        let out = ctrl.step(&input).unwrap();
        // Eq. 14: τ_c = Σ_{C∩D} Jᵀ n f_n.
        let c = &input.contacts[0];
        let expected = c.jac.tr_mul(&c.normal) * 0.5;
        assert!((&out.tau_c - expected).amax() < 1e-12);
        // Eq. 12 with Eq. 8: the projected lower-priority torques do not accelerate C∩D.
        let acc = input.mass.clone().try_inverse().unwrap() * &out.tau_null;
        let row = c.jac.tr_mul(&c.normal);
        assert!(
            row.dot(&acc).abs() < 1e-9 * out.tau0.amax().max(1.0),
            "trial {trial}"
        );
        // Eq. 9 for the undesired contact on link 7.
        let u = &input.contacts[1];
        assert!(u.jac.tr_mul(&u.normal).dot(&acc) <= 1e-9 * out.tau0.amax().max(1.0));
        // Bias is compensated on top.
        assert_eq!(out.tau_bias, input.bias);
        assert!(out.tau.iter().all(|x| x.is_finite()));
        assert_eq!(out.sets.c_and_d, vec![3]);
        assert_eq!(out.sets.c_minus_d, vec![7]);
        assert_eq!(out.sets.d_minus_c, vec![4, 5]);
    }
}

/// Issue 28: with joints in their limit band and pushed towards the limit, a desired contact
/// (C∩D) and two undesired ones (C\D), everything the motors get besides τ_c,
/// `τ − (b + g) − τ_c`, satisfies Eq. 8 and Eq. 9 to 1e-12 of the unprojected acceleration,
/// as in a step without a held joint; it is N_τ0 τ_0 of the logged τ_0 (with τ_limits).
#[test]
fn a_held_joint_keeps_eqs_8_and_9_exact_for_the_applied_torque() {
    let mut rng = ChaCha8Rng::seed_from_u64(28);
    let mut held_steps = 0;
    for trial in 0..100 {
        let mut ctrl = toy_controller();
        // Link 4 (finger 0's middle link, desired) and links 7, 8 (finger 1, undesired).
        let mut input = toy_input(&mut rng, &[4, 7, 8]);
        input.bias.fill(0.0);
        // Joint 3 (on the desired contact's chain) near its upper limit and joint 6 (on
        // the undesired ones') near its lower limit, both moving towards it.
        (input.q[3], input.qd[3]) = (0.95, 0.05);
        (input.q[6], input.qd[6]) = (-0.97, -0.02);
        let out = ctrl.step(&input).unwrap();
        assert_eq!(out.sets.c_and_d, vec![4]);
        assert_eq!(out.sets.c_minus_d, vec![7, 8]);
        let held: Vec<usize> = (0..8).filter(|&k| out.tau_limits[k] != 0.0).collect();
        assert!(
            held.iter().all(|k| [3, 6].contains(k)),
            "trial {trial}: {held:?}"
        );
        held_steps += usize::from(!held.is_empty());
        let chol = input.mass.clone().cholesky().unwrap();
        let applied = &out.tau - &out.tau_bias - &out.tau_c;
        let acc = chol.solve(&applied);
        let unprojected = chol.solve(&out.tau0);
        let row = |c: &Contact| c.jac.tr_mul(&c.normal);
        let scale = input
            .contacts
            .iter()
            .map(|c| row(c).dot(&unprojected).abs())
            .fold(0.0, f64::max);
        assert!(scale > 0.0);
        let eq8 = row(&input.contacts[0]).dot(&acc).abs() / scale;
        assert!(eq8 < 1e-12, "trial {trial}: Eq. 8 to {eq8:e}");
        for c in &input.contacts[1..] {
            let eq9 = row(c).dot(&acc) / scale;
            assert!(
                eq9 < 1e-12,
                "trial {trial}: Eq. 9 to {eq9:e} on link {}",
                c.link
            );
        }
        // What is projected is the logged τ_0 = τ_d + τ_r + τ_e + τ_limits.
        let parts = &out.tau_d + &out.tau_r + &out.tau_e + &out.tau_limits;
        assert!((&parts - &out.tau0).amax() <= 1e-15 * out.tau0.amax());
        assert!((&applied - &out.tau_null).amax() <= 1e-15 * out.tau.amax());
    }
    assert!(
        held_steps > 90,
        "a joint was held in only {held_steps} steps"
    );
}

#[test]
fn status_hysteresis_keeps_a_lost_contact_task_for_the_set_steps() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let spec = toy_spec();
    let mut opts = ControllerOptions::default();
    opts.control.contact_hold_steps = 2;
    let mut ctrl = Controller::new(Structure::new(&spec), opts, explore_task()).unwrap();
    let mut input = toy_input(&mut rng, &[3, 7]);
    let first = ctrl.step(&input).unwrap();
    assert_eq!(first.sets.c_and_d, vec![3]);
    // Link 3 is no longer sensed: for two steps the controller still presses there with the
    // last sensed contact (τ_c unchanged) and its desired point is not restarted.
    let sensed = input.contacts.clone();
    input.contacts = vec![sensed[1].clone()];
    for k in 1..=2 {
        input.t = 0.001 * k as f64;
        let out = ctrl.step(&input).unwrap();
        assert_eq!(out.sets.c_and_d, vec![3], "step {k}");
        assert!((&out.tau_c - &first.tau_c).amax() < 1e-12);
        assert_eq!(out.sets.d_minus_c, vec![4, 5]);
    }
    input.t = 0.003;
    let out = ctrl.step(&input).unwrap();
    assert!(out.sets.c_and_d.is_empty());
    assert_eq!(out.sets.d_minus_c, vec![3, 4, 5]);
    assert!(out.tau_c.amax() == 0.0);
}

#[test]
fn undesired_protection_can_be_switched_off() {
    let spec = toy_spec();
    let mut blocked = 0;
    for seed in 0..40 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let input = toy_input(&mut rng, &[3, 7]);
        let mut opts = ControllerOptions::default();
        let on = Controller::new(Structure::new(&spec), opts.clone(), explore_task())
            .unwrap()
            .step(&input)
            .unwrap();
        opts.control.protect_undesired = false;
        let off = Controller::new(Structure::new(&spec), opts, explore_task())
            .unwrap()
            .step(&input)
            .unwrap();
        // Off: only C∩D constrains the projection, so nothing is ever blocked, and where
        // Algorithm 1 blocked link 7 the torques differ.
        assert!(off.blocking.is_empty());
        if !on.blocking.is_empty() {
            blocked += 1;
            assert!((&on.tau_null - &off.tau_null).amax() > 1e-9);
        } else {
            assert!((&on.tau_null - &off.tau_null).amax() < 1e-12);
        }
    }
    assert!(
        blocked > 0,
        "no input made Algorithm 1 block the undesired contact"
    );
}

#[test]
fn non_finite_and_malformed_inputs_are_rejected() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut ctrl = toy_controller();
    let mut input = toy_input(&mut rng, &[3]);
    input.qd[2] = f64::NAN;
    assert_eq!(
        ctrl.step(&input).unwrap_err(),
        ControlError::NonFinite("qd")
    );
    let mut input = toy_input(&mut rng, &[3]);
    input.mass[(0, 0)] = -10.0;
    assert_eq!(
        ctrl.step(&input).unwrap_err(),
        ControlError::MassNotPositiveDefinite
    );
    let mut input = toy_input(&mut rng, &[3]);
    input.contacts[0].link = 99;
    assert!(matches!(
        ctrl.step(&input).unwrap_err(),
        ControlError::UnknownLink { index: 99, .. }
    ));
    let mut input = toy_input(&mut rng, &[3]);
    input.q = DVector::zeros(3);
    assert!(matches!(
        ctrl.step(&input).unwrap_err(),
        ControlError::Dimension { field: "q", .. }
    ));
    let mut bad = ControllerOptions::default();
    bad.control.contact_force = f64::NAN;
    assert!(Controller::new(Structure::new(&toy_spec()), bad, ArmTask::None).is_err());
}

/// Every input field that must be finite names itself when one entry is NaN or infinite,
/// wherever the entry is (the validation's fast checks cover whole buffers).
#[test]
fn every_non_finite_entry_is_rejected_with_its_field() {
    type Spoil = fn(&mut ControlInput, f64);
    let cases: [(&str, Spoil); 14] = [
        ("t", |i, x| i.t = x),
        ("q", |i, x| i.q[7] = x),
        ("qd", |i, x| i.qd[0] = x),
        ("bias", |i, x| i.bias[5] = x),
        // Above the diagonal, which the factorisation never reads.
        ("mass", |i, x| i.mass[(1, 6)] = x),
        ("ee.jac", |i, x| i.ee.jac[(5, 7)] = x),
        ("ee", |i, x| i.ee.pos[2] = x),
        ("ee", |i, x| i.ee.rot[(2, 1)] = x),
        ("contact.jac", |i, x| i.contacts[1].jac[(2, 3)] = x),
        ("contact", |i, x| i.contacts[1].pos[0] = x),
        ("contact", |i, x| i.contacts[0].normal[2] = x),
        ("contact", |i, x| i.contacts[1].force = x),
        ("points.jac", |i, x| {
            i.points[5].as_mut().unwrap().jac[(1, 0)] = x
        }),
        ("points.pos", |i, x| {
            i.points[4].as_mut().unwrap().pos[1] = x
        }),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut ctrl = toy_controller();
    let input = toy_input(&mut rng, &[3, 6]);
    assert!(ctrl.step(&input).is_ok());
    for (field, spoil) in &cases {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut i = input.clone();
            spoil(&mut i, bad);
            assert_eq!(
                ctrl.step(&i).unwrap_err(),
                ControlError::NonFinite(field),
                "{bad} in {field}"
            );
        }
    }
    // Points of links outside D are not read.
    let mut i = input.clone();
    i.points[0].as_mut().unwrap().pos[0] = f64::NAN;
    assert!(ctrl.step(&i).is_ok());
}

#[test]
fn desired_references_integrate_and_reset() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let spec = toy_spec();
    let mut ctrl = Controller::new(
        Structure::new(&spec),
        ControllerOptions::default(),
        ArmTask::None,
    )
    .unwrap();
    let mut input = toy_input(&mut rng, &[3]);
    input.qd.fill(0.0);
    let out0 = ctrl.step(&input).unwrap();
    let p0 = out0.desired_points.iter().find(|d| d.link == 4).unwrap();
    assert_eq!(
        p0.reference, p0.pos,
        "a new desired point starts at its current position"
    );
    // 10 ms later with the robot still: the reference moved by v·dt (Eq. 17).
    input.t = 0.01;
    let out1 = ctrl.step(&input).unwrap();
    let p1 = out1.desired_points.iter().find(|d| d.link == 4).unwrap();
    let moved = p1.reference - p1.pos;
    assert!((moved - p1.velocity * 0.01).norm() < 1e-12);
    let lambda = ControllerOptions::default().control.desired_speed;
    assert!((p1.velocity.norm() - lambda).abs() < 1e-12, "|v^j| = λ");
    // Eq. 15: the desired point is pulled along its reference: τ_d = Jᵀ (k x_e + d (v − J q̇)).
    let pk = input.points[4].as_ref().unwrap();
    let pk5 = input.points[5].as_ref().unwrap();
    let p5 = out1.desired_points.iter().find(|d| d.link == 5).unwrap();
    let expect = pk.jac.tr_mul(&(moved * 5.0 + p1.velocity * 1.0))
        + pk5
            .jac
            .tr_mul(&((p5.reference - p5.pos) * 5.0 + p5.velocity * 1.0));
    assert!((&out1.tau_d - expect).amax() < 1e-12);
    // Changing the set D resets every reference.
    input.t = 0.02;
    input.desired = vec![3, 4];
    let out2 = ctrl.step(&input).unwrap();
    let p2 = out2.desired_points.iter().find(|d| d.link == 4).unwrap();
    assert_eq!(p2.reference, p2.pos);
}

#[test]
fn exploration_velocity_moves_towards_the_surface() {
    let p = Vector3::new(0.0, 0.0, 0.05);
    let surface = |pos: Vector3<f64>, n: Vector3<f64>, link| Contact {
        link,
        pos,
        normal: n,
        force: 0.5,
        jac: DMatrix::zeros(3, 1),
    };
    // Contact below the point, pressing down (normal into the environment = −z).
    let c = surface(Vector3::new(0.03, 0.0, 0.0), -Vector3::z(), 0);
    let v = exploration_velocity(&p, std::slice::from_ref(&c), 0.05, true, false).unwrap();
    assert!((v.norm() - 0.05).abs() < 1e-12);
    assert!(v.dot(&(c.pos - p)) > 0.0 && v.z < 0.0);
    let expect = (c.normal + (c.pos - p)).normalize() * 0.05;
    assert!((v - expect).norm() < 1e-12);
    // The closest valid contact wins; a contact whose surface faces away is skipped
    // (footnote 9), even if closer.
    let away = surface(Vector3::new(0.0, 0.0, 0.06), -Vector3::z(), 1);
    let v2 = exploration_velocity(&p, &[c.clone(), away.clone()], 0.05, true, false).unwrap();
    assert!((v2 - v).norm() < 1e-12);
    let v3 = exploration_velocity(&p, &[c, away], 0.05, false, false).unwrap();
    assert!(v3.z < 0.0 && (v3 - v).norm() > 1e-3);
    assert!(exploration_velocity(&p, &[], 0.05, true, false).is_none());
    // The authors' code weighs the normal and the unit direction to the contact equally.
    let c = surface(Vector3::new(0.03, 0.0, 0.0), -Vector3::z(), 0);
    let b = exploration_velocity(&p, std::slice::from_ref(&c), 0.05, true, true).unwrap();
    let expect = (c.normal + (c.pos - p).normalize()).normalize() * 0.05;
    assert!((b - expect).norm() < 1e-12 && (b - v).norm() > 1e-3);
}

#[test]
fn appendix_a_frames() {
    let mk = |n: Vector3<f64>, link| Contact {
        link,
        pos: Vector3::zeros(),
        normal: n.normalize(),
        force: 0.5,
        jac: DMatrix::zeros(3, 1),
    };
    // A.1: the mean of the two most different normals.
    let cs = [
        mk(Vector3::new(0.0, 0.0, -1.0), 0),
        mk(Vector3::new(1.0, 0.0, -1.0), 1),
        mk(Vector3::new(-1.0, 0.0, -1.0), 2),
    ];
    let n_m = median_normal(&cs).unwrap();
    assert!((n_m - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    // Opposite normals fall back to the first of the pair.
    let opp = [mk(Vector3::x(), 0), mk(-Vector3::x(), 1)];
    assert!((median_normal(&opp).unwrap() - Vector3::x()).norm() < 1e-12);
    // A.2–A.3: right-handed, first axis n_m, second the projected proximo-distal axis.
    let r = Matrix3::from_columns(&[
        Vector3::x(),
        Vector3::new(0.1, 1.0, 0.3).normalize(),
        Vector3::z(),
    ]);
    let f = hand_frame(&n_m, &r);
    assert!((f.transpose() * f - Matrix3::identity()).amax() < 1e-12);
    assert!((f.determinant() - 1.0).abs() < 1e-12);
    assert!((f.column(0) - n_m).norm() < 1e-12);
    assert!(f.column(1).dot(&Vector3::y()) > 0.9);
    // A.4–A.6: the reference step is tangential, of length G when saturated.
    let (p_r, dist) = tangential_reference(
        &Vector3::zeros(),
        &Vector3::new(0.3, 0.0, -0.2),
        &n_m,
        0.02,
        0.05,
    );
    assert!((dist - 0.3).abs() < 1e-12);
    assert!((p_r - Vector3::new(0.02, 0.0, 0.0)).norm() < 1e-12);
    let (p_r, _) = tangential_reference(
        &Vector3::zeros(),
        &Vector3::new(0.01, 0.0, 0.5),
        &n_m,
        0.02,
        0.05,
    );
    assert!((p_r - Vector3::new(0.01 * 0.02 / 0.05, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn angle_axis_is_robust_to_round_off_and_matches_rotations() {
    // A rotation whose trace rounds above 3 (seen from MuJoCo matrices) must give ~0, not NaN.
    let nearly = Matrix3::identity() * (1.0 + 4e-16);
    let v = angle_axis(&nearly);
    assert!(v.iter().all(|x| x.is_finite()) && v.norm() < 1e-7);
    // Rotation vectors round-trip, including close to π.
    for axis_angle in [
        Vector3::new(0.3, -0.2, 0.1),
        Vector3::new(0.0, 0.0, 3.1),
        Vector3::new(-1.2, 2.0, 0.5).normalize() * 2.9,
    ] {
        let r = nalgebra::Rotation3::from_scaled_axis(axis_angle);
        assert!((angle_axis(r.matrix()) - axis_angle).norm() < 1e-9);
    }
    // rotate_towards moves by at most the step, along the geodesic.
    let a = Matrix3::identity();
    let b = *nalgebra::Rotation3::from_scaled_axis(Vector3::new(0.0, 0.0, 1.0)).matrix();
    let mid = rotate_towards(&a, &b, 0.25);
    assert!((angle_axis(&mid) - Vector3::new(0.0, 0.0, 0.25)).norm() < 1e-12);
    assert_eq!(rotate_towards(&a, &b, 2.0), b);
}

/// `step_into` reuses the output and the controller's buffers across steps whose contact
/// sets grow, shrink, arrive unsorted and are held: every step must equal a step into a
/// fresh output (stale buffer contents must never leak into a result).
#[test]
fn step_into_a_reused_output_equals_fresh_steps() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let spec = toy_spec();
    let mut opts = ControllerOptions::default();
    opts.control.contact_hold_steps = 2;
    opts.control.limit_margin = 0.6;
    let mut fresh = Controller::new(Structure::new(&spec), opts, explore_task()).unwrap();
    let mut reused = fresh.clone();
    let mut out = ControlOutput::default();
    let sets: [&[usize]; 7] = [
        &[3, 7],
        &[3, 4, 5, 7, 8],
        &[],
        &[8, 3],
        &[2, 4, 6, 7, 8],
        &[5],
        &[],
    ];
    for (k, links) in sets.iter().cycle().take(28).enumerate() {
        let mut input = toy_input(&mut rng, links);
        input.t = k as f64 * 1e-3;
        if k % 3 == 0 {
            input.desired = vec![5, 3, 4, 3];
        }
        let expected = fresh.step(&input).unwrap();
        reused.step_into(&input, &mut out).unwrap();
        assert_eq!(out, expected, "step {k}");
        assert_eq!(reused.state(), fresh.state(), "step {k}");
    }
}
