//! Physics of the simulated skin and the sim driver, and what a real run writes:
//! - a fingertip pressed with a known force on a box's top face, and on the floor plane, is
//!   reported at the right link, position, normal and force;
//! - a short Exp 1 run presses its desired contacts with about the commanded force;
//! - the log of a real run reads back to the run's own figures and is a valid MCAP with the
//!   Foxglove channels;
//! - the controller's null-space property holds on the logged dynamics of a real run, checked
//!   offline from M, the contact Jacobian rows and N τ0 alone (also by
//!   `scripts/check_nullspace.py`, with numpy, on an Exp 3 run with joints held at a limit).
use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};
use palpate::control::ContactOptions;
use palpate::log::{read_all, topic, DynamicsFrame, LogContents, StepFrame};
use palpate::metrics::SummaryBuilder;
use palpate::model::hand::{FINGERTIP_RADIUS, FINGER_SEGMENTS};
use palpate::model::{HandKind, ObjectSpec, RobotSpec, World};
use palpate::scenario::{exp1, run, RunConfig, RunRequest, RunResult, Scenario};
use palpate::sim::{Sim, SkinContact, SkinOptions};
use rand::SeedableRng;

type V3 = Vector3<f64>;

const IDENTITY: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

// ---------------------------------------------------------------------------------------
// (a) A fingertip pressed with a known force.

/// Centre of the index fingertip sphere in the world, from the distal link's pose.
fn index_tip_center(sim: &Sim) -> V3 {
    let pose = sim
        .body_poses()
        .into_iter()
        .find(|p| p.name == "index_link3")
        .expect("index_link3 pose");
    let [w, x, y, z] = pose.quat;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    V3::from(pose.pos) + q * V3::new(0.0, 0.0, FINGER_SEGMENTS[3])
}

/// Hand posture for pressing with the index alone: the index flexed 0.3 rad per joint (its
/// tip is then the lowest point of the robot), middle and ring straight (their tips about
/// 6 cm higher), the thumb tucked under the palm as in Exp 1.
fn pressing_posture(robot: &RobotSpec) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| {
            let v = if j.name.starts_with("index_j") && !j.name.ends_with('0') {
                0.3
            } else if j.name.starts_with("middle_j") || j.name.starts_with("ring_j") {
                0.0
            } else {
                j.initial
            };
            v.clamp(j.lower, j.upper)
        })
        .collect()
}

/// The robot's joint positions with the palm facing down and the index fingertip's lowest
/// point at `target` (two IK solves: the hand posture fixes the tip's offset from `ee`).
fn posture_touching(target: V3) -> Vec<f64> {
    let mut world = World::new(
        HandKind::Allegro,
        ObjectSpec::new("far").boxed([0.0; 3], [0.01; 3], IDENTITY),
        [-1.0, -1.0, 0.5],
        IDENTITY,
    );
    exp1::set_thumb_posture(
        &mut world.robot,
        &palpate::scenario::Exp1Options::default().thumb_posture,
    );
    let robot = world.robot.clone();
    let mut sim = Sim::new(world.load().unwrap(), robot.clone(), SkinOptions::default()).unwrap();
    let q0 = pressing_posture(&robot);
    let rot = exp1::palm_down();
    let guess = target + V3::new(-0.08, 0.0, 0.08);
    let ik = sim.solve_ik(&q0, &guess, &rot, 300).unwrap();
    let ee = sim.control_input(&[], &[]).ee.pos;
    let bottom = index_tip_center(&sim) - V3::new(0.0, 0.0, FINGERTIP_RADIUS);
    let ik = sim
        .solve_ik(&ik.q, &(ee + (target - bottom)), &rot, 300)
        .unwrap();
    assert!(
        ik.pos_error < 1e-4 && ik.rot_error < 1e-3,
        "IK did not converge: {ik:?}"
    );
    let bottom = index_tip_center(&sim) - V3::new(0.0, 0.0, FINGERTIP_RADIUS);
    assert!(
        (bottom - target).norm() < 2e-4,
        "tip at {bottom}, want {target}"
    );
    ik.q
}

/// What the skin reported after pressing.
struct Pressed {
    contacts: Vec<SkinContact>,
    tip_center: V3,
    index_link: usize,
    max_qd: f64,
}

/// Holds the robot at `q` with gravity compensation, joint damping and τ = Jᵀ n f at the
/// index fingertip's lowest point (n = −z: pressing down), for `seconds`.
fn press(world: &World, q: &[f64], force: f64, seconds: f64) -> Pressed {
    let robot = world.robot.clone();
    let index_link = robot.link_index("index_link3").unwrap();
    let mut sim = Sim::new(world.load().unwrap(), robot.clone(), SkinOptions::default()).unwrap();
    sim.set_joint_positions(q).unwrap();
    let n = V3::new(0.0, 0.0, -1.0);
    let damping: Vec<f64> = (0..robot.dof())
        .map(|i| if i < robot.n_arm { 20.0 } else { 0.02 })
        .collect();
    let steps = (seconds / 0.001).round() as usize;
    let mut max_qd: f64 = 0.0;
    for k in 0..steps {
        sim.step1();
        let point = index_tip_center(&sim) - V3::new(0.0, 0.0, FINGERTIP_RADIUS);
        // The skin contact only carries the point whose Jacobian we want.
        let at = SkinContact {
            link: index_link,
            pos: point,
            normal: n,
            force: 0.0,
        };
        let input = sim.control_input(&[at], &[]);
        let jac = &input.contacts[0].jac;
        let push = jac.tr_mul(&DVector::from_column_slice(n.as_slice())) * force;
        let tau: Vec<f64> = (0..robot.dof())
            .map(|i| input.bias[i] + push[i] - damping[i] * input.qd[i])
            .collect();
        sim.apply(&tau).unwrap();
        sim.step2().unwrap();
        if k + 200 >= steps {
            max_qd = max_qd.max(input.qd.amax());
        }
    }
    Pressed {
        contacts: sim.read_skin(),
        tip_center: index_tip_center(&sim),
        index_link,
        max_qd,
    }
}

/// Checks one skin reading against the pressing force and the surface at height `top`.
fn check_pressed(p: &Pressed, force: f64, top: f64, what: &str) {
    assert!(p.max_qd < 1e-3, "{what}: not settled, |qd| {}", p.max_qd);
    assert_eq!(
        p.contacts.len(),
        1,
        "{what}: only the index tip touches: {:?}",
        p.contacts
    );
    let c = &p.contacts[0];
    assert_eq!(
        c.link, p.index_link,
        "{what}: the contact is on index_link3"
    );
    let rel = (c.force - force).abs() / force;
    assert!(
        rel < 0.05,
        "{what}: sensed {:.4} N for {force} N ({:.2} %)",
        c.force,
        rel * 100.0
    );
    // Our convention: the normal points from the link into the environment (downwards here).
    let angle = c.normal.angle(&V3::new(0.0, 0.0, -1.0)).to_degrees();
    assert!(
        angle < 2.0,
        "{what}: normal {} is {angle:.2}° off −z",
        c.normal
    );
    assert!((c.normal.norm() - 1.0).abs() < 1e-9);
    assert!(
        (c.pos.z - top).abs() < 1e-3,
        "{what}: contact at z {:.5}, surface at {top:.5}",
        c.pos.z
    );
    let horizontal = (c.pos.xy() - p.tip_center.xy()).norm();
    assert!(
        horizontal < 1e-3,
        "{what}: {horizontal:.5} m beside the tip"
    );
    let from_center = (c.pos - p.tip_center).norm();
    assert!(
        (from_center - FINGERTIP_RADIUS).abs() < 1e-3,
        "{what}: {from_center:.5} m from the tip centre"
    );
    println!(
        "{what}: {force} N -> {:.4} N ({:+.2} %), normal {:.3}° off -z, z {:+.3} mm from the \
         surface, {:.3} mm beside the tip centre",
        c.force,
        (c.force - force) / force * 100.0,
        angle,
        (c.pos.z - top) * 1e3,
        horizontal * 1e3
    );
}

#[test]
fn a_fingertip_pressed_on_a_box_top_is_sensed_at_the_right_place_and_force() {
    let top = 0.33;
    let target = V3::new(0.72, 0.03, top);
    let q = posture_touching(target);
    // A 4 × 3 cm box under the index tip only; its top face at `top`.
    let half = [0.02, 0.015, 0.05];
    let object = ObjectSpec::new("block").boxed([0.0; 3], half, IDENTITY);
    let mut world = World::new(
        HandKind::Allegro,
        object,
        [target.x, target.y, top - half[2]],
        IDENTITY,
    );
    exp1::set_thumb_posture(
        &mut world.robot,
        &palpate::scenario::Exp1Options::default().thumb_posture,
    );
    for force in [1.0, 0.3] {
        let p = press(&world, &q, force, 1.5);
        check_pressed(&p, force, top, &format!("box, {force} N"));
    }
}

/// MuJoCo orders a plane–sphere pair with the plane first, the opposite of a sphere–box pair,
/// so this exercises the other sign of the normal in `Sim::raw_contacts`.
#[test]
fn a_fingertip_pressed_on_the_floor_plane_is_sensed_at_the_right_place_and_force() {
    let target = V3::new(0.7, 0.03, 0.0);
    let q = posture_touching(target);
    let mut world = World::new(
        HandKind::Allegro,
        ObjectSpec::new("far").boxed([0.0; 3], [0.01; 3], IDENTITY),
        [-1.0, -1.0, 0.5],
        IDENTITY,
    );
    exp1::set_thumb_posture(
        &mut world.robot,
        &palpate::scenario::Exp1Options::default().thumb_posture,
    );
    let p = press(&world, &q, 1.0, 1.5);
    check_pressed(&p, 1.0, 0.0, "floor, 1 N");
}

// ---------------------------------------------------------------------------------------
// (b)–(d) Real Exp 1 runs.

fn run_exp1(dir: &Path, name: &str, duration: f64, config: RunConfig) -> (RunResult, LogContents) {
    let out = dir.join(name);
    let req = RunRequest {
        scenario: Scenario::Exp1,
        object: None,
        method: palpate::scenario::Method::Active,
        seed: 0,
        duration,
        hand: HandKind::Allegro,
        config,
        out: out.clone(),
        progress: false,
    };
    let result = run(&req).unwrap_or_else(|e| panic!("{name}: {e}"));
    let contents = read_all(&out).unwrap();
    assert!(contents.damage.is_none(), "{name}: {:?}", contents.damage);
    (result, contents)
}

/// Mean sensed force of the desired contacts (C∩D), over every such contact of every step,
/// and the number of such contacts.
fn desired_contact_force(steps: &[StepFrame]) -> (f64, usize) {
    let forces: Vec<f64> = steps
        .iter()
        .flat_map(|s| s.contacts.iter().filter(|c| c.desired).map(|c| c.force))
        .collect();
    (
        forces.iter().sum::<f64>() / forces.len().max(1) as f64,
        forces.len(),
    )
}

fn with_contact_force(f: f64) -> RunConfig {
    RunConfig {
        control: ContactOptions {
            contact_force: f,
            ..ContactOptions::default()
        },
        ..RunConfig::preset("exp1")
    }
}

#[test]
fn exp1_presses_its_desired_contacts_with_about_the_commanded_force() {
    let dir = tempfile::tempdir().unwrap();
    let (result, log) = run_exp1(dir.path(), "exp1.mcap", 3.0, RunConfig::preset("exp1"));
    assert_eq!(result.steps, 3000);
    assert_eq!(log.steps.len(), 3000);
    for s in &log.steps {
        assert!(
            s.tau.iter().chain(&s.q).chain(&s.qd).all(|x| x.is_finite()),
            "non-finite state or torque at step {}",
            s.step
        );
        assert_eq!(s.tau.len(), 23);
        for c in &s.contacts {
            assert!(c.force.is_finite() && c.force >= SkinOptions::default().threshold);
            assert!((V3::from(c.normal).norm() - 1.0).abs() < 1e-9);
        }
    }
    let in_contact = log.steps.iter().filter(|s| !s.c_and_d.is_empty()).count();
    assert!(
        in_contact > 1500,
        "desired contacts in only {in_contact} of 3000 steps"
    );
    let (mean, count) = desired_contact_force(&log.steps);
    println!("exp1 3 s, f_n = 0.5 N: {count} desired contacts, mean force {mean:.3} N, {in_contact} steps with one");
    assert!(
        (0.4..=1.0).contains(&mean),
        "mean desired contact force {mean:.3} N for f_n = 0.5 N"
    );

    // The contact force follows the commanded f_n: the same run commanding 0 and 1 N gives
    // a mean that moves by about the commanded change. (With the Exp 1 gains the arm's own
    // motion presses too, so f_n = 0 does not give zero; a reversed or missing contact task
    // makes the force fall, or stay flat, as f_n rises.)
    let (_, strong) = run_exp1(dir.path(), "strong.mcap", 3.0, with_contact_force(1.0));
    let (strong_mean, _) = desired_contact_force(&strong.steps);
    let (_, none) = run_exp1(dir.path(), "none.mcap", 3.0, with_contact_force(0.0));
    let (none_mean, none_count) = desired_contact_force(&none.steps);
    println!(
        "f_n = 1.0 N: mean {strong_mean:.3} N; f_n = 0: mean {none_mean:.3} N over {none_count} contacts"
    );
    let low_slope = (mean - none_mean) / 0.5;
    let high_slope = (strong_mean - mean) / 0.5;
    assert!(
        (0.3..=1.6).contains(&low_slope) && (0.3..=1.6).contains(&high_slope),
        "mean force {none_mean:.3} / {mean:.3} / {strong_mean:.3} N for f_n = 0 / 0.5 / 1.0 N"
    );
}

#[test]
fn the_log_of_a_real_run_reads_back_to_the_run_and_is_a_foxglove_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let (result, log) = run_exp1(dir.path(), "exp1.mcap", 1.0, RunConfig::preset("exp1"));

    // The steps read back give exactly the run's summary.
    let mut builder = SummaryBuilder::new();
    for s in &log.steps {
        builder.push(s);
    }
    let from_log = builder.finish(&log.header, result.summary.wall_time_s, false);
    assert_eq!(from_log, result.summary);
    assert_eq!(log.steps.len() as u64, result.steps);
    assert!(
        result.summary.steps_in_contact > 0,
        "the run touches the shape"
    );
    for (k, s) in log.steps.iter().enumerate() {
        assert_eq!(s.step, k as u64);
        assert!(
            (s.t - k as f64 * 0.001).abs() < 1e-9,
            "step {k} at t {}",
            s.t
        );
    }

    // The header describes the run and carries the robot and options.
    let h = &log.header;
    assert_eq!(
        (h.scenario.as_str(), h.hand.as_str(), h.object.as_str()),
        ("exp1", "allegro", "spheres")
    );
    assert_eq!((h.dt, h.duration, h.seed), (0.001, 1.0, 0));
    let robot: RobotSpec = serde_json::from_str(&h.robot_json).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let setup = exp1::setup(HandKind::Allegro, &RunConfig::preset("exp1"), &mut rng).unwrap();
    assert_eq!(robot, setup.world.robot);
    assert_eq!(
        RunConfig::from_toml(&h.options_toml).unwrap(),
        RunConfig::preset("exp1")
    );
    assert_eq!(h.model_xml, setup.world.xml);

    // The official reader sees every channel with its schema.
    let bytes = std::fs::read(dir.path().join("exp1.mcap")).unwrap();
    let mut counts = std::collections::BTreeMap::<String, (usize, String)>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().expect("a schema").name.clone();
        counts
            .entry(m.channel.topic.clone())
            .or_insert((0, schema))
            .0 += 1;
    }
    let schema = |t: &str| counts.get(t).map(|(_, s)| s.as_str());
    assert_eq!(schema(topic::TF), Some("foxglove.FrameTransforms"));
    assert_eq!(schema(topic::SCENE), Some("foxglove.SceneUpdate"));
    assert_eq!(schema(topic::TACTILE_CLOUD), Some("foxglove.PointCloud"));
    assert_eq!(
        schema(topic::TACTILE_CONTACTS),
        Some("foxglove.SceneUpdate")
    );
    assert_eq!(schema(topic::STEP), Some("palpate.StepFrame"));
    assert_eq!(counts[topic::STEP].0, 1000);
    assert_eq!(counts[topic::HEADER].0, 1);
    assert_eq!(counts[topic::SCENE].0, 1);
    // 50 Hz of poses over 1 s.
    assert_eq!(counts[topic::TF].0, 50);
    assert!(counts[topic::TACTILE_CLOUD].0 >= 1);
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(
        summary.stats.unwrap().message_count,
        counts.values().map(|(n, _)| *n as u64).sum::<u64>()
    );
}

/// Needs `scenario::run` to write the log footer (`LogWriter::write_footer`).
#[test]
fn the_log_of_a_real_run_ends_with_its_footer() {
    let dir = tempfile::tempdir().unwrap();
    let (result, log) = run_exp1(dir.path(), "exp1.mcap", 0.2, RunConfig::preset("exp1"));
    let footer = log.footer.expect("a footer at the end of a complete run");
    assert_eq!(footer.steps, result.steps);
    assert!((footer.sim_time_s - result.sim_time).abs() < 1e-9);
    assert!((footer.wall_time_s - result.wall_time).abs() < 1e-3);
    assert_eq!(footer.warnings, result.warnings);
    assert!(footer.completed);
}

/// J_{C∩D} M⁻¹ N τ0 and J_{C\D} M⁻¹ N τ0 of one logged frame, and the size of the same
/// accelerations before the projection (J M⁻¹ τ0), to scale the tolerance.
struct Accelerations {
    desired: Vec<f64>,
    undesired: Vec<f64>,
    before: f64,
    scale: f64,
}

fn accelerations(d: &DynamicsFrame) -> Accelerations {
    let n = d.n;
    let m = DMatrix::from_row_slice(n, n, &d.mass);
    let chol = m.cholesky().expect("the logged M is positive definite");
    let acc = chol.solve(&DVector::from_column_slice(&d.n_tau0));
    let acc0 = chol.solve(&DVector::from_column_slice(&d.tau0));
    let dot = |row: &[f64], a: &DVector<f64>| row.iter().zip(a.iter()).map(|(r, x)| r * x).sum();
    let desired: Vec<f64> = d.j_c_and_d.iter().map(|r| dot(r, &acc)).collect();
    let undesired: Vec<f64> = d.j_c_minus_d.iter().map(|r| dot(r, &acc)).collect();
    let rows = || d.j_c_and_d.iter().chain(&d.j_c_minus_d);
    let before = rows().map(|r| f64::abs(dot(r, &acc0))).fold(0.0, f64::max);
    // |J_i||M⁻¹ N τ0| bounds every J_i M⁻¹ N τ0.
    let scale = rows()
        .map(|r| r.iter().map(|x| x * x).sum::<f64>().sqrt() * acc.norm())
        .fold(0.0, f64::max);
    Accelerations {
        desired,
        undesired,
        before,
        scale,
    }
}

/// Checks Eq. 9–11 offline on logged frames; returns (desired rows, undesired rows) checked.
fn check_null_space(what: &str, dynamics: &[DynamicsFrame], steps: &[StepFrame]) -> (usize, usize) {
    assert_eq!(dynamics.len(), steps.len(), "{what}");
    let (mut desired, mut undesired, mut projected_away) = (0, 0, 0);
    let mut worst_desired: f64 = 0.0;
    let mut worst_undesired = f64::NEG_INFINITY;
    for (d, s) in dynamics.iter().zip(steps) {
        assert_eq!(d.step, s.step);
        assert_eq!(d.n, 23);
        assert_eq!(d.j_c_and_d.len(), s.c_and_d.len());
        assert_eq!(d.j_c_minus_d.len(), s.c_minus_d.len());
        assert_eq!(d.n_tau0, s.tau_null, "the logged N τ0 is the step's");
        if d.j_c_and_d.is_empty() && d.j_c_minus_d.is_empty() {
            continue;
        }
        let a = accelerations(d);
        let eps = 1e-8 * a.scale.max(1e-12);
        for x in &a.desired {
            assert!(
                x.abs() <= eps,
                "{what}, step {}: J_C∩D M⁻¹ N τ0 = {x:e} (scale {:e})",
                d.step,
                a.scale
            );
            worst_desired = worst_desired.max(x.abs() / a.scale.max(1e-300));
        }
        for x in &a.undesired {
            assert!(
                *x <= eps,
                "{what}, step {}: J_C\\D M⁻¹ N τ0 = {x:e} > 0 pushes an undesired contact",
                d.step
            );
            worst_undesired = worst_undesired.max(*x / a.scale.max(1e-300));
        }
        desired += a.desired.len();
        undesired += a.undesired.len();
        // Without the projection the same torques would accelerate the contacts.
        if a.before > 1e3 * eps {
            projected_away += 1;
        }
    }
    println!(
        "{what}: {desired} desired and {undesired} undesired contact rows, {projected_away} \
         frames where τ0 itself accelerated a contact; worst |J_C∩D M⁻¹ N τ0| / scale \
         {worst_desired:e}, worst J_C\\D M⁻¹ N τ0 / scale {worst_undesired:e}"
    );
    assert!(
        projected_away > 100,
        "{what}: the projection was needed in only {projected_away} frames"
    );
    (desired, undesired)
}

#[test]
fn the_null_space_property_holds_offline_on_the_logged_dynamics() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = RunConfig::preset("exp1");
    config.log.log_dynamics = true;
    let (_, log) = run_exp1(dir.path(), "dyn.mcap", 2.0, config);
    let (desired, _) = check_null_space("exp1 log", &log.dynamics, &log.steps);
    assert!(desired > 1000, "only {desired} desired contact rows");
}

/// Issue 28: `scripts/check_nullspace.py` (numpy, with the project's `.venv` from
/// scripts/setup-python.sh) checks Eqs. 8 and 9 on every frame of an Exp 3 log (mailbox,
/// hand2, seed 1, 2 s: joints held at their limits, and nearly parallel contact rows) to
/// 1e-12 of the unprojected acceleration, on the logged N_τ0 τ0 and on the applied torque.
#[test]
fn the_independent_check_of_eqs_8_and_9_passes_with_held_joints() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = root.join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-python.sh first (`make test` does)",
        python.display()
    );
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("exp3.mcap");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_palpate"))
        .args([
            "run", "exp3", "--object", "mailbox", "--hand", "hand2", "--seed", "1",
        ])
        .args(["--duration", "2", "--log-dynamics", "--quiet", "--out"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json = dir.path().join("check.json");
    let check = std::process::Command::new(&python)
        .arg(root.join("scripts/check_nullspace.py"))
        .arg(&log)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success(),
        "{report}{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["frames"], 2000, "{report}");
    assert!(
        result["frames_with_limits"].as_u64().unwrap() > 100,
        "{report}"
    );
    assert!(
        result["frames_with_dropped_directions"].as_u64().unwrap() > 0,
        "{report}"
    );
    for key in [
        "eq8_kept_applied_limit",
        "eq9_kept_applied_limit",
        "eq8_kept_logged_free",
    ] {
        let v = result["max"][key]["value"].as_f64().unwrap();
        assert!(v < 1e-12, "{key} = {v:e}\n{report}");
    }
}

/// Exp 1 has hardly any undesired contact in its first seconds; with the desired points on
/// the distal links only, the proximal and middle phalanxes' contacts are undesired (C\D).
/// Same loop as `scenario::run`, its records logged through the MCAP writer and read back.
#[test]
fn the_null_space_property_holds_offline_for_undesired_contacts() {
    use palpate::control::{Controller, Structure};
    use palpate::log::{LogWriter, WriterOptions};
    use palpate::scenario::{dynamics_frame, step_frame};

    let cfg = RunConfig::preset("exp1");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let setup = exp1::setup(HandKind::Allegro, &cfg, &mut rng).unwrap();
    let robot = setup.world.robot.clone();
    let desired: Vec<usize> = ["index_link3", "middle_link3", "ring_link3"]
        .iter()
        .map(|n| robot.link_index(n).unwrap())
        .collect();
    let mut sim = Sim::new(setup.world.load().unwrap(), robot.clone(), cfg.skin.clone()).unwrap();
    let q0: Vec<f64> = robot.joints.iter().map(|j| j.initial).collect();
    let ik = sim
        .solve_ik(&q0, &setup.start_pos, &setup.start_rot, 300)
        .unwrap();
    assert!(ik.pos_error < 0.01, "{ik:?}");
    let mut controller =
        Controller::new(Structure::new(&robot), cfg.controller(), setup.task.clone()).unwrap();

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("undesired.mcap");
    let header = palpate::log::RunHeader {
        program: "palpate-test".into(),
        version: palpate::VERSION.into(),
        scenario: "exp1-distal-only".into(),
        controller: "active".into(),
        hand: "allegro".into(),
        object: setup.world.object.name.clone(),
        seed: 0,
        dt: 0.001,
        duration: 3.0,
        options_toml: cfg.to_toml(),
        robot_json: serde_json::to_string(&robot).unwrap(),
        model_xml: String::new(),
        task_json: String::new(),
        object_pos: setup.world.object_pos,
        object_quat: setup.world.object_quat,
    };
    let mut writer = LogWriter::create(
        &path,
        &header,
        &sim.scene_bodies(),
        WriterOptions::default(),
    )
    .unwrap();
    for step in 0..3000 {
        let skin = sim.read_skin();
        sim.step1();
        let input = sim.control_input(&skin, &desired);
        let out = controller.step(&input).unwrap();
        sim.apply(out.tau.as_slice()).unwrap();
        let snap = sim.snapshot();
        writer
            .write_step(&step_frame(step, &robot, &input, &out, &snap))
            .unwrap();
        writer
            .write_dynamics(&dynamics_frame(step, &input, &out))
            .unwrap();
        sim.step2().unwrap();
    }
    writer.finish().unwrap();

    let log = read_all(&path).unwrap();
    assert!(log.damage.is_none());
    let (desired_rows, undesired_rows) = check_null_space("distal-only", &log.dynamics, &log.steps);
    assert!(
        desired_rows > 500,
        "only {desired_rows} desired contact rows"
    );
    assert!(
        undesired_rows > 200,
        "only {undesired_rows} undesired contact rows"
    );
}

/// The Allegro robot with a sphere out of its reach.
fn robot_beside_a_far_sphere() -> World {
    World::with_object(
        HandKind::Allegro,
        "sphere",
        [2.0, 0.0, 0.3],
        [1.0, 0.0, 0.0, 0.0],
    )
    .unwrap()
}

/// Joint positions drawn uniformly within each joint's limits.
fn random_posture(robot: &RobotSpec, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| j.lower + (j.upper - j.lower) * rand::Rng::gen::<f64>(rng))
        .collect()
}

#[test]
fn gravity_torques_are_the_bias_at_rest_and_hold_the_robot() {
    // τ_g = −Σ m_b J_bᵀ g equals MuJoCo's bias torque b(q, 0) at zero velocity, at any
    // posture; and applying it keeps a robot at rest (the hold of a gravity-compensated
    // device).
    let world = robot_beside_a_far_sphere();
    let robot = world.robot.clone();
    let mut sim = Sim::new(world.load().unwrap(), robot.clone(), SkinOptions::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..5 {
        let q = random_posture(&robot, &mut rng);
        sim.set_state(0.0, &q, &vec![0.0; q.len()]).unwrap();
        let g = sim.gravity_torques();
        let bias = sim.control_input(&[], &[]).bias;
        for (k, (a, b)) in g.iter().zip(bias.iter()).enumerate() {
            assert!(
                (a - b).abs() < 1e-9 * (1.0 + b.abs()),
                "joint {k}: {a} vs {b}"
            );
        }
    }
    let q = pressing_posture(&robot);
    sim.set_state(0.0, &q, &vec![0.0; q.len()]).unwrap();
    for _ in 0..200 {
        sim.step1();
        let g = sim.gravity_torques();
        sim.apply(&g).unwrap();
        sim.step2().unwrap();
    }
    let snap = sim.snapshot();
    let drift = snap
        .q
        .iter()
        .zip(&q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-3, "held robot drifted {drift} rad");
}

#[test]
fn the_replays_model_evaluation_gives_the_runs_bits() {
    // A replay evaluates its model with `Sim::kinematic` (no collision), the partial forward
    // pass of `set_state` and `control_input_into` into one reused input; the run with
    // MuJoCo's full `mj_step1` and a fresh input. At random states, with the contacts and
    // desired links changing in number from one evaluation to the next (storage grown,
    // shrunk, regrown), both inputs are equal bit for bit.
    let world = robot_beside_a_far_sphere();
    let robot = world.robot.clone();
    let mut full = Sim::new(world.load().unwrap(), robot.clone(), SkinOptions::default()).unwrap();
    let mut kin =
        Sim::kinematic(world.load().unwrap(), robot.clone(), SkinOptions::default()).unwrap();
    let mut reused = palpate::control::ControlInput::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let links = robot.links.len();
    for (k, n_contacts) in [3usize, 11, 0, 5, 11].into_iter().enumerate() {
        let q = random_posture(&robot, &mut rng);
        let qd: Vec<f64> = (0..q.len())
            .map(|_| rand::Rng::gen_range(&mut rng, -2.0..2.0))
            .collect();
        let t = k as f64 * 1e-3;
        full.set_state(t, &q, &qd).unwrap();
        full.step1();
        kin.set_state(t, &q, &qd).unwrap();
        let skin: Vec<SkinContact> = (0..n_contacts)
            .map(|c| SkinContact {
                link: (c * 7 + k) % links,
                pos: V3::new(
                    rand::Rng::gen_range(&mut rng, -0.5..0.5),
                    rand::Rng::gen_range(&mut rng, -0.5..0.5),
                    rand::Rng::gen_range(&mut rng, 0.0..1.0),
                ),
                normal: V3::new(0.0, 0.0, -1.0),
                force: 0.5 + c as f64,
            })
            .collect();
        let desired: Vec<usize> = (0..links).filter(|l| (l + k) % 3 == 0).collect();
        let fresh = full.control_input(&skin, &desired);
        kin.control_input_into(&skin, &desired, &mut reused);
        assert_eq!(fresh.contacts.len(), n_contacts);
        assert!(fresh == reused, "evaluation {k}: the inputs differ");
        for (a, b) in fresh
            .mass
            .iter()
            .chain(fresh.bias.iter())
            .zip(reused.mass.iter().chain(reused.bias.iter()))
        {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "evaluation {k}: M or bias bits differ"
            );
        }
    }
}
