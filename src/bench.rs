//! Benchmarks that print their figures (`palpate bench`, `cargo bench`): the GWS of a
//! 12-contact grasp (alone and in a batch of 1000), the controller step for the 23-DOF robot
//! with 11 contacts (time and heap allocations), the bare simulation's real-time factor, the
//! real-time factor of Exp 1 with logging, and `palpate recon`'s work on a log by phase
//! ([`recon_timing`]).
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use crate::metrics::gws::random::{random_grasps, random_unit};

use crate::control::{ArmTask, Contact, ControlInput, Controller, Structure};
use crate::model::{HandKind, LinkPart};
use crate::scenario::{exp1, RunConfig};
use crate::sim::Sim;

/// The system allocator, counting allocations (and reallocations) and their bytes while
/// [`count_allocations`] is on, for the benchmarks' allocations per step. Install it with
/// `#[global_allocator]` (the `palpate` binary does); without it [`allocations`] stays at
/// zero. Off, it costs one relaxed load per allocation.
pub struct CountingAlloc;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static ALLOCATED_BYTES: AtomicU64 = AtomicU64::new(0);

/// Turns the counting of [`CountingAlloc`] on or off (all threads).
pub fn count_allocations(on: bool) {
    COUNTING.store(on, Ordering::Relaxed);
}

fn count(bytes: usize) {
    if COUNTING.load(Ordering::Relaxed) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        ALLOCATED_BYTES.fetch_add(bytes as u64, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded unchanged to `System`, which upholds `GlobalAlloc`'s
// contract; the counters have no effect on the memory handed out.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size);
        // SAFETY: `ptr` was allocated by `System` with `layout`; forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations and bytes counted so far by [`CountingAlloc`], all threads (zero when it is
/// not the global allocator).
pub fn allocations() -> (u64, u64) {
    (
        ALLOCATIONS.load(Ordering::Relaxed),
        ALLOCATED_BYTES.load(Ordering::Relaxed),
    )
}

/// Timing of the controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTiming {
    /// Robot dofs.
    pub dof: usize,
    /// Contacts in the input.
    pub contacts: usize,
    /// Desired points not in contact.
    pub free_desired: usize,
    /// Joints held by the joint-limit level (after the first step).
    pub held_joints: usize,
    /// Steps timed.
    pub iterations: usize,
    /// Mean time per step (µs).
    pub mean_us: f64,
    /// Median time per step (µs).
    pub median_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// Heap allocations per step, `None` without [`CountingAlloc`].
    pub allocations_per_step: Option<f64>,
    /// Bytes allocated per step, `None` without [`CountingAlloc`].
    pub bytes_per_step: Option<f64>,
}

/// Exp 1's set-up (the `exp1` preset, the Allegro robot) and its simulation with the robot
/// at the start pose.
fn exp1_at_start(rng: &mut ChaCha8Rng) -> Result<(crate::scenario::Setup, Sim), String> {
    let cfg = RunConfig::preset("exp1");
    let setup = exp1::setup(HandKind::Allegro, &cfg, rng).map_err(|e| e.to_string())?;
    let robot = setup.world.robot.clone();
    let model = setup.world.load().map_err(|e| e.to_string())?;
    let mut sim = Sim::new(model, robot.clone(), cfg.skin.clone()).map_err(|e| e.to_string())?;
    let q0: Vec<f64> = robot.joints.iter().map(|j| j.initial).collect();
    sim.solve_ik(&q0, &setup.start_pos, &setup.start_rot, 200)
        .map_err(|e| e.to_string())?;
    Ok((setup, sim))
}

/// A realistic controller input for the Allegro robot at Exp 1's start pose with 11
/// contacts: six desired finger links (C∩D) and five undesired ones (palm, the three
/// abduction links, the last arm link), so three desired points remain in D\C.
pub fn eleven_contact_input() -> Result<(Structure, ArmTask, ControlInput), String> {
    let (setup, _, input) = eleven_contacts()?;
    Ok((Structure::new(&setup.world.robot), setup.task, input))
}

/// [`eleven_contact_input`] with the set-up and the simulation it was computed in.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: kinematics of every link"
)]
fn eleven_contacts() -> Result<(crate::scenario::Setup, Sim, ControlInput), String> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (setup, mut sim) = exp1_at_start(&mut rng)?;
    let robot = setup.world.robot.clone();
    sim.step1();
    // Contacts on six desired links, and on five undesired ones (palm, abduction links, arm).
    let desired = setup.desired.clone();
    let mut contact_links: Vec<usize> = desired.iter().copied().take(6).collect();
    let undesired: Vec<usize> = (0..robot.links.len())
        .filter(|l| !desired.contains(l))
        .filter(|&l| {
            matches!(
                robot.links[l].part,
                LinkPart::Palm | LinkPart::Finger { segment: 0, .. } | LinkPart::Arm(6)
            )
        })
        .take(5)
        .collect();
    contact_links.extend(undesired);
    // The skin reports contacts sorted by link.
    contact_links.sort_unstable();
    let all: Vec<usize> = (0..robot.links.len()).collect();
    let kin = sim.control_input(&[], &all);
    let mut input = sim.control_input(&[], &desired);
    input.contacts = contact_links
        .iter()
        .map(|&l| {
            let p = kin.points[l].as_ref().expect("kinematics of every link");
            let n =
                Vector3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), -1.0).normalize();
            Contact {
                link: l,
                pos: p.pos,
                normal: n,
                force: 0.5,
                jac: p.jac.clone(),
            }
        })
        .collect();
    Ok((setup, sim, input))
}

/// What [`model_evaluation`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelTiming {
    /// Median time per evaluation (µs).
    pub median_us: f64,
    /// Heap allocations per evaluation after the first, when the counting allocator
    /// ([`CountingAlloc`]) is the global allocator; else `None`.
    pub allocations_per_step: Option<f64>,
}

/// Times what an open-loop replay does per step besides the controller: set its model
/// ([`Sim::kinematic`], as the replay builds it) to a logged state ([`Sim::set_state`]) and
/// evaluate it for the controller's input into the same, reused input
/// ([`Sim::control_input_into`]: kinematics, Jacobians, M, bias) with
/// [`eleven_contact_input`]'s 11 contacts. With the controller step it bounds the replay's
/// throughput.
pub fn model_evaluation(iterations: usize) -> Result<ModelTiming, String> {
    let (setup, _, input) = eleven_contacts()?;
    // The replay's evaluator: the same world, without collision detection.
    let model = setup.world.load().map_err(|e| e.to_string())?;
    let mut sim = Sim::kinematic(model, setup.world.robot.clone(), Default::default())
        .map_err(|e| e.to_string())?;
    let skin: Vec<crate::sim::SkinContact> = input
        .contacts
        .iter()
        .map(|c| crate::sim::SkinContact {
            link: c.link,
            pos: c.pos,
            normal: c.normal,
            force: c.force,
        })
        .collect();
    let (q, qd) = (input.q.as_slice(), input.qd.as_slice());
    let mut times = Vec::with_capacity(iterations.max(1));
    let mut evaluated = ControlInput::default();
    // A first, untimed evaluation sizes the reused input.
    sim.set_state(-1e-3, q, qd).map_err(|e| e.to_string())?;
    sim.control_input_into(&skin, &setup.desired, &mut evaluated);
    count_allocations(true);
    let (before, _) = allocations();
    std::hint::black_box(Vec::<u8>::with_capacity(1));
    let counting = allocations().0 > before;
    let (a0, _) = allocations();
    for k in 0..iterations.max(1) {
        let t0 = Instant::now();
        sim.set_state(k as f64 * 1e-3, q, qd)
            .map_err(|e| e.to_string())?;
        sim.control_input_into(&skin, &setup.desired, &mut evaluated);
        std::hint::black_box(&evaluated);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    let (a1, _) = allocations();
    count_allocations(false);
    let n = times.len() as f64;
    Ok(ModelTiming {
        median_us: mean_median(times).1,
        allocations_per_step: counting.then(|| (a1 - a0) as f64 / n),
    })
}

/// Times `iterations` controller steps on [`eleven_contact_input`].
pub fn controller_step(iterations: usize) -> Result<StepTiming, String> {
    let (structure, task, input) = eleven_contact_input()?;
    time_controller_steps(structure, task, input, iterations)
}

/// [`controller_step`] with joints held at a limit: the last joint of the first two desired
/// contacts' chains put within half of `control.limit_margin` of its upper limit, moving
/// towards it, so that the joint-limit level runs every step (`held_joint_projection`).
pub fn controller_step_held(iterations: usize) -> Result<StepTiming, String> {
    let (setup, _, mut input) = eleven_contacts()?;
    let robot = &setup.world.robot;
    let margin = RunConfig::preset("exp1").controller().control.limit_margin;
    let desired: Vec<usize> = input
        .contacts
        .iter()
        .map(|c| c.link)
        .filter(|l| input.desired.contains(l))
        .take(2)
        .collect();
    for l in desired {
        let Some(&j) = robot.links[l].chain.last() else {
            continue;
        };
        input.q[j] = robot.joints[j].upper - 0.5 * margin;
        input.qd[j] = 0.05;
    }
    let structure = Structure::new(robot);
    time_controller_steps(structure, setup.task, input, iterations)
}

/// Times `iterations` steps of a controller with the `exp1` preset on `input`.
fn time_controller_steps(
    structure: Structure,
    task: ArmTask,
    mut input: ControlInput,
    iterations: usize,
) -> Result<StepTiming, String> {
    let cfg = RunConfig::preset("exp1");
    let mut ctrl = Controller::new(structure, cfg.controller(), task).map_err(|e| e.to_string())?;
    let free = input
        .desired
        .iter()
        .filter(|d| !input.contacts.iter().any(|c| c.link == **d))
        .count();
    let mut times = Vec::with_capacity(iterations.max(1));
    // A first allocation tells whether the counting allocator is installed.
    count_allocations(true);
    let (before, _) = allocations();
    std::hint::black_box(Vec::<u8>::with_capacity(1));
    let counting = allocations().0 > before;
    // The output is reused from step to step, as the run loop does. A first, untimed step
    // at t = −1 ms sizes the controller's buffers and the output's; then only the steps
    // allocate in this loop (`times` has its capacity).
    let mut out = crate::control::ControlOutput::default();
    input.t = -1e-3;
    ctrl.step_into(&input, &mut out)
        .map_err(|e| e.to_string())?;
    let held = out.tau_limits.iter().filter(|&&x| x != 0.0).count();
    let (a0, b0) = allocations();
    for k in 0..iterations.max(1) {
        input.t = k as f64 * 1e-3;
        let t0 = Instant::now();
        ctrl.step_into(&input, &mut out)
            .map_err(|e| e.to_string())?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(&out);
    }
    let (a1, b1) = allocations();
    count_allocations(false);
    let steps = times.len() as f64;
    let per_step = |x: u64| counting.then(|| x as f64 / steps);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    Ok(StepTiming {
        dof: input.q.len(),
        contacts: input.contacts.len(),
        free_desired: free,
        held_joints: held,
        iterations: times.len(),
        mean_us: mean,
        median_us: times[times.len() / 2],
        p99_us: times[(times.len() * 99) / 100],
        allocations_per_step: per_step(a1 - a0),
        bytes_per_step: per_step(b1 - b0),
    })
}

/// Real-time factor of the bare simulation: Exp 1's world from its start pose, stepped
/// with zero torques (no skin, controller or log) for `seconds` of simulated time. The
/// ceiling of `run exp1`'s real-time factor on this machine.
pub fn sim_ceiling(seconds: f64) -> Result<f64, String> {
    let (setup, mut sim) = exp1_at_start(&mut ChaCha8Rng::seed_from_u64(0))?;
    let zeros = vec![0.0; setup.world.robot.joints.len()];
    let start = sim.time();
    let t0 = Instant::now();
    while sim.time() - start < seconds {
        sim.step1();
        sim.apply(&zeros).map_err(|e| e.to_string())?;
        sim.step2().map_err(|e| e.to_string())?;
    }
    Ok((sim.time() - start) / t0.elapsed().as_secs_f64())
}

/// Timing of the Grasp Wrench Space of one grasp, with the volume and with ε only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GwsTiming {
    /// Contacts of the grasp.
    pub contacts: usize,
    /// Primitive wrenches (contacts × edges).
    pub wrenches: usize,
    /// Evaluations timed (each way).
    pub iterations: usize,
    /// Volume and ε ([`crate::metrics::gws::grasp_wrench_space`]): mean time (ms).
    pub mean_ms: f64,
    /// Median (ms).
    pub median_ms: f64,
    /// ε only ([`crate::metrics::gws::grasp_epsilon`]): mean time (ms).
    pub epsilon_mean_ms: f64,
    /// Median (ms).
    pub epsilon_median_ms: f64,
    /// The grasp's volume and ε (to show what was computed).
    pub volume: f64,
    /// See `volume`.
    pub epsilon: f64,
}

/// A `contacts`-contact power grasp of a 3 cm-radius cylinder: rings of four contacts at
/// heights spread over ±6 cm, azimuths offset ring to ring, normals into the cylinder.
pub fn cylinder_grasp(contacts: usize) -> Vec<crate::metrics::gws::GraspContact> {
    (0..contacts)
        .map(|i| {
            let ring = i / 4;
            let rings = contacts.div_ceil(4).max(1);
            let z = -0.06 + 0.12 * (ring as f64 + 0.5) / rings as f64;
            let a = std::f64::consts::FRAC_PI_2 * (i % 4) as f64 + 0.4 * ring as f64;
            let (s, c) = a.sin_cos();
            crate::metrics::gws::GraspContact {
                position: [0.03 * c, 0.03 * s, z],
                normal: [-c, -s, 0.0],
            }
        })
        .collect()
}

/// Mean and median of `times`.
fn mean_median(mut times: Vec<f64>) -> (f64, f64) {
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    (mean, times[times.len() / 2])
}

/// Times [`crate::metrics::gws::grasp_wrench_space`] and
/// [`crate::metrics::gws::grasp_epsilon`] on [`cylinder_grasp`].
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: at least one evaluation"
)]
pub fn gws_timing(contacts: usize, iterations: usize) -> Result<GwsTiming, String> {
    use crate::metrics::gws::{grasp_epsilon, grasp_wrench_space, GwsOptions};
    let grasp = cylinder_grasp(contacts);
    let opts = GwsOptions::default();
    let (mut all, mut eps) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..iterations.max(1) {
        let t0 = Instant::now();
        let r = grasp_wrench_space(&grasp, [0.0; 3], &opts).map_err(|e| e.to_string())?;
        all.push(t0.elapsed().as_secs_f64() * 1e3);
        let t0 = Instant::now();
        let e = grasp_epsilon(&grasp, [0.0; 3], &opts).map_err(|e| e.to_string())?;
        eps.push(t0.elapsed().as_secs_f64() * 1e3);
        if e.epsilon != r.epsilon {
            return Err(format!(
                "epsilon differs with and without the volume: {} vs {}",
                r.epsilon, e.epsilon
            ));
        }
        last = Some(r);
    }
    let r = last.expect("at least one evaluation");
    let (mean_ms, median_ms) = mean_median(all);
    let (epsilon_mean_ms, epsilon_median_ms) = mean_median(eps);
    Ok(GwsTiming {
        contacts,
        wrenches: r.wrenches,
        iterations: iterations.max(1),
        mean_ms,
        median_ms,
        epsilon_mean_ms,
        epsilon_median_ms,
        volume: r.volume,
        epsilon: r.epsilon,
    })
}

/// Time per grasp of a batch of [`random_grasps`], with the volume and with ε only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GwsBatchTiming {
    /// Grasps in the batch.
    pub grasps: usize,
    /// Contacts per grasp.
    pub contacts: usize,
    /// Volume and ε: mean time per grasp (ms).
    pub all_ms: f64,
    /// ε only: mean time per grasp (ms).
    pub epsilon_ms: f64,
    /// Grasps in force closure.
    pub closures: usize,
}

/// Times the whole batch `random_grasps(grasps, contacts, 17)` both ways (one thread).
pub fn gws_batch_timing(grasps: usize, contacts: usize) -> Result<GwsBatchTiming, String> {
    use crate::metrics::gws::GwsOptions;
    let batch = random_grasps(grasps, contacts, 17);
    let opts = GwsOptions::default();
    let t0 = Instant::now();
    let mut closures = 0;
    for g in &batch {
        closures += usize::from(g.evaluate(&opts).map_err(|e| e.to_string())?.force_closure);
    }
    let all = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    for g in &batch {
        std::hint::black_box(g.evaluate_epsilon(&opts).map_err(|e| e.to_string())?);
    }
    let eps = t0.elapsed().as_secs_f64() * 1e3;
    Ok(GwsBatchTiming {
        grasps: batch.len(),
        contacts,
        all_ms: all / batch.len().max(1) as f64,
        epsilon_ms: eps / batch.len().max(1) as f64,
        closures,
    })
}

/// Why the recon benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReconBenchError {
    /// The log gave no cloud.
    #[error(transparent)]
    Log(#[from] crate::recon::LogCloudError),
    /// The log's object has no ground truth, or it could not be had.
    #[error("{0}")]
    Truth(String),
    /// The reconstruction or the evaluation failed.
    #[error(transparent)]
    Recon(#[from] crate::recon::ReconError),
}

/// Timing of `palpate recon`'s work on one log, by phase (s), with its report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconTiming {
    /// Reading the log into the tactile cloud (object frame).
    pub read_s: f64,
    /// Reconstructing the surface (`recon::reconstruct`).
    pub reconstruct_s: f64,
    /// Comparing with the ground truth (`recon::evaluate`: coverage, its milestones and the
    /// mesh distances).
    pub evaluate_s: f64,
    /// The figures, as `palpate recon --json` prints them.
    pub report: crate::recon::ReconReport,
}

/// Times what `palpate recon LOG` does with its defaults (depth 7, trimmed surface, 5 mm
/// coverage distance, the truth of the log's built-in or embedded object), without writing
/// the mesh: reading the cloud, reconstructing, and evaluating against the truth.
pub fn recon_timing(log: &std::path::Path) -> Result<ReconTiming, ReconBenchError> {
    use crate::recon::{
        cloud_from_log, evaluate, recon_options_for_contacts, reconstruct, truth_for,
        CoverageOptions, DistanceOptions,
    };
    let t0 = Instant::now();
    let c = cloud_from_log(log)?;
    let truth = truth_for(&c.header, c.frame, None)
        .map_err(|e| ReconBenchError::Truth(e.to_string()))?
        .ok_or_else(|| {
            ReconBenchError::Truth(format!(
                "the log's object {:?} has no ground truth",
                c.header.object
            ))
        })?;
    let read_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let rec = reconstruct(&c.cloud, &recon_options_for_contacts())?;
    let reconstruct_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let report = evaluate(
        &c.cloud,
        &rec.mesh,
        c.frame,
        Some(&truth),
        c.header.duration,
        &CoverageOptions::default(),
        &DistanceOptions::default(),
    )?;
    Ok(ReconTiming {
        read_s,
        reconstruct_s,
        evaluate_s: t0.elapsed().as_secs_f64(),
        report,
    })
}
