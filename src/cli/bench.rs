//! `palpate bench`: prints the GWS time of a 12-contact grasp (alone and per grasp in a
//! batch of 1000), the controller step time, Exp 1's real-time factor, the time of
//! `palpate recon`'s work on its log and the open-loop replay speed.
use palpate::model::HandKind;
use palpate::scenario::{run, RunConfig, RunRequest, Scenario};

use super::CliError;

/// Peak resident memory of this process (kB), from `/proc/self/status` (Linux).
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// One open-loop replay of a log, timed.
struct ReplayRun {
    report: palpate::replay::ReplayReport,
    /// Wall time (s).
    wall: f64,
    /// Heap allocations during the replay, all threads, the set-up included (zero without
    /// the counting allocator).
    allocations: u64,
}

impl ReplayRun {
    fn of(log: &std::path::Path) -> Result<Self, CliError> {
        use palpate::bench::{allocations, count_allocations};
        let started = std::time::Instant::now();
        count_allocations(true);
        let (a0, _) = allocations();
        let report = palpate::replay::replay_file(log, None, &[], &Default::default());
        let (a1, _) = allocations();
        count_allocations(false);
        let report = report.map_err(|e| CliError::from_err(&e))?;
        Ok(ReplayRun {
            report,
            wall: started.elapsed().as_secs_f64(),
            allocations: a1 - a0,
        })
    }

    fn steps_per_s(&self) -> f64 {
        self.report.steps as f64 / self.wall
    }

    /// The report line: speed, `extra`, allocations per step, and the peak memory when
    /// `memory` (meaningful when the replay is all the process did).
    fn line(&self, log: &std::path::Path, extra: &str, memory: bool) -> String {
        let bytes = std::fs::metadata(log).map(|m| m.len()).unwrap_or(0);
        let mut line = format!(
            "open-loop replay of {} ({:.1} MB, {} steps, {}): {:.2} s = {:.0} steps/s on one core{extra}",
            log.display(),
            bytes as f64 / 1e6,
            self.report.steps,
            if self.report.identical {
                "bit-identical"
            } else {
                "torques differ"
            },
            self.wall,
            self.steps_per_s()
        );
        if self.allocations > 0 {
            line.push_str(&format!(
                "; {} heap allocations, set-up included ({:.2} per step)",
                self.allocations,
                self.allocations as f64 / self.report.steps.max(1) as f64
            ));
        }
        if memory {
            if let Some(kb) = peak_rss_kb() {
                line.push_str(&format!("; peak memory {:.1} MB", kb as f64 / 1e3));
            }
        }
        line
    }
}

/// Rounds of the replay-against-its-bound benchmark.
const REPLAY_ROUNDS: usize = 3;

/// Times the replay of `log` against its bound, [`REPLAY_ROUNDS`] times: each round times
/// the controller step and the model evaluation (`iterations` each, medians) just before
/// the replay, so that both see the same machine. On a shared machine whose speed changes
/// from second to second, the best round of each is the machine's own figure.
fn replay_against_bound(log: &std::path::Path, iterations: usize) -> Result<(), CliError> {
    let mut best: Option<(f64, f64, f64)> = None;
    let mut best_run: Option<ReplayRun> = None;
    for round in 1..=REPLAY_ROUNDS {
        let controller_us = palpate::bench::controller_step(iterations)
            .map_err(CliError)?
            .median_us;
        let model_us = palpate::bench::model_evaluation(iterations)
            .map_err(CliError)?
            .median_us;
        let bound = 1e6 / (controller_us + model_us);
        let run = ReplayRun::of(log)?;
        let speed = run.steps_per_s();
        super::print_line(&format!(
            "  round {round}: bound {bound:.0} steps/s (controller step {controller_us:.2} µs + model evaluation {model_us:.2} µs, medians), replay {speed:.0} steps/s = {:.0} %",
            100.0 * speed / bound
        ))?;
        if best.is_none_or(|(b, _, _)| bound > b) {
            best = Some((bound, controller_us, model_us));
        }
        if best_run.as_ref().is_none_or(|r| speed > r.steps_per_s()) {
            best_run = Some(run);
        }
    }
    let (Some((bound, controller_us, model_us)), Some(run)) = (best, best_run) else {
        return Ok(());
    };
    super::print_line(&format!(
        "replay bound (best of {REPLAY_ROUNDS} rounds): controller step {controller_us:.2} µs + model evaluation {model_us:.2} µs per step = {bound:.0} steps/s"
    ))?;
    let extra = format!(
        " (best of {REPLAY_ROUNDS}); {:.0} % of the bound",
        100.0 * run.steps_per_s() / bound
    );
    super::print_line(&run.line(log, &extra, false))
}

/// Grasps of the GWS batch benchmark.
const GWS_BATCH: usize = 1000;

/// Contacts per grasp of the GWS benchmarks.
const GWS_CONTACTS: usize = 12;

/// Writes the GWS benchmark's grasps (see `--write-gws-grasps`).
fn write_gws_grasps(dir: &std::path::Path) -> Result<(), CliError> {
    use palpate::metrics::gws::{primitive_wrenches, GraspContacts, GwsOptions};
    let io = |e: std::io::Error| CliError(format!("cannot write to {}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let single = GraspContacts {
        center: [0.0; 3],
        torque_scale: None,
        contacts: palpate::bench::cylinder_grasp(GWS_CONTACTS),
    };
    let batch = palpate::bench::random_grasps(GWS_BATCH, GWS_CONTACTS, 17);
    let to_json = |g: &GraspContacts| serde_json::to_string(g).expect("grasp serialises");
    std::fs::write(dir.join("cylinder.json"), to_json(&single)).map_err(io)?;
    let lines: Vec<String> = batch.iter().map(to_json).collect();
    std::fs::write(dir.join("batch.jsonl"), lines.join("\n") + "\n").map_err(io)?;
    let opts = GwsOptions::default();
    let mut wrenches = Vec::new();
    for g in std::iter::once(&single).chain(&batch) {
        wrenches.push(
            primitive_wrenches(&g.contacts, g.center, &g.effective_options(&opts))
                .map_err(|e| CliError::from_err(&e))?,
        );
    }
    let text = serde_json::to_string(&wrenches).expect("wrenches serialise");
    std::fs::write(dir.join("wrenches.json"), text).map_err(io)
}

/// The line of `palpate recon`'s work on `log`, timed by phase; with the peak memory when
/// `memory` (meaningful when the recon is all the process did).
fn recon_line(log: &std::path::Path, memory: bool) -> Result<String, CliError> {
    let started = std::time::Instant::now();
    let t = palpate::bench::recon_timing(log).map_err(|e| CliError::from_err(&e))?;
    let wall = started.elapsed().as_secs_f64();
    let r = &t.report;
    let mm = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), |x| format!("{x:.2}"));
    let mut line = format!(
        "recon of {} ({} tactile points -> {} faces): {wall:.2} s = read {:.2} s + reconstruct {:.2} s + coverage and distances {:.2} s (coverage {}, Chamfer {} mm, Hausdorff {} mm)",
        log.display(),
        r.points,
        r.faces,
        t.read_s,
        t.reconstruct_s,
        t.evaluate_s,
        r.coverage.map_or_else(|| "n/a".to_string(), |c| format!("{c:.4}")),
        mm(r.chamfer_mm),
        mm(r.hausdorff_mm),
    );
    if memory {
        if let Some(kb) = peak_rss_kb() {
            line.push_str(&format!("; peak memory {:.1} MB", kb as f64 / 1e3));
        }
    }
    Ok(line)
}

pub fn bench(
    steps: usize,
    sim_seconds: f64,
    replay: Option<&std::path::Path>,
    recon: Option<&std::path::Path>,
    gws_only: bool,
    gws_grasps: Option<&std::path::Path>,
) -> Result<(), CliError> {
    if let Some(log) = replay {
        return super::print_line(&ReplayRun::of(log)?.line(log, "", true));
    }
    if let Some(log) = recon {
        return super::print_line(&recon_line(log, true)?);
    }
    if let Some(dir) = gws_grasps {
        write_gws_grasps(dir)?;
    }
    let g = palpate::bench::gws_timing(GWS_CONTACTS, 50).map_err(CliError)?;
    super::print_line(&format!(
        "GWS of a {}-contact grasp ({} wrenches, {} runs): volume and epsilon mean {:.2} ms, median {:.2} ms; epsilon only mean {:.3} ms, median {:.3} ms (volume {:.4e}, epsilon {:.4})",
        g.contacts, g.wrenches, g.iterations, g.mean_ms, g.median_ms, g.epsilon_mean_ms, g.epsilon_median_ms, g.volume, g.epsilon
    ))?;
    let b = palpate::bench::gws_batch_timing(GWS_BATCH, GWS_CONTACTS).map_err(CliError)?;
    super::print_line(&format!(
        "GWS of a batch of {} random {}-contact grasps (one thread, {} in force closure): volume and epsilon {:.2} ms per grasp, epsilon only {:.3} ms per grasp",
        b.grasps, b.contacts, b.closures, b.all_ms, b.epsilon_ms
    ))?;
    if gws_only {
        return Ok(());
    }
    let t = palpate::bench::controller_step(steps).map_err(CliError)?;
    let allocs = match (t.allocations_per_step, t.bytes_per_step) {
        (Some(a), Some(b)) => format!("; {a:.1} allocations ({b:.0} bytes) per step"),
        _ => String::new(),
    };
    super::print_line(&format!(
        "controller step ({} dof, {} contacts, {} free desired points, {} steps): mean {:.2} µs, median {:.2} µs, p99 {:.2} µs ({:.0} Hz){allocs}",
        t.dof, t.contacts, t.free_desired, t.iterations, t.mean_us, t.median_us, t.p99_us, 1e6 / t.mean_us
    ))?;
    let t = palpate::bench::controller_step_held(steps).map_err(CliError)?;
    super::print_line(&format!(
        "controller step with {} joints held at a limit ({} steps): mean {:.2} µs, median {:.2} µs, p99 {:.2} µs",
        t.held_joints, t.iterations, t.mean_us, t.median_us, t.p99_us
    ))?;
    if sim_seconds > 0.0 {
        let dir = std::env::temp_dir().join(format!("palpate-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| CliError(format!("cannot create {}: {e}", dir.display())))?;
        let out = dir.join("exp1.mcap");
        let req = RunRequest {
            scenario: Scenario::Exp1,
            object: None,
            method: palpate::scenario::Method::Active,
            seed: 0,
            duration: sim_seconds,
            hand: HandKind::Allegro,
            config: RunConfig::preset("exp1"),
            out: out.clone(),
            progress: false,
        };
        let ceiling = palpate::bench::sim_ceiling(sim_seconds).map_err(CliError)?;
        super::print_line(&format!(
            "bare simulation (Exp 1's world, zero torques, no skin, controller or log): {ceiling:.1}x real time"
        ))?;
        let r = run(&req).map_err(|e| CliError::from_err(&e))?;
        let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        super::print_line(&format!(
            "exp1 with logging: {:.1} s simulated in {:.2} s wall = {:.1}x real time; log {:.1} MB ({:.0} kB per simulated second)",
            r.sim_time,
            r.wall_time,
            r.sim_time / r.wall_time,
            bytes as f64 / 1e6,
            bytes as f64 / 1e3 / r.sim_time
        ))?;
        let p = &r.profile;
        let us = |s: f64| s * 1e6 / r.steps.max(1) as f64;
        super::print_line(&format!(
            "  per step: physics (mj_step1 + mj_step2, with this run's contacts) {:.1} µs = a ceiling of {:.1}x real time; skin {:.1} µs; model evaluation {:.1} µs; controller {:.1} µs; records and log {:.1} µs; loop total {:.1} µs",
            us(p.physics),
            r.sim_time / p.physics,
            us(p.skin),
            us(p.model),
            us(p.controller),
            us(p.log),
            us(r.wall_time)
        ))?;
        let started = std::time::Instant::now();
        let (summary, _) =
            palpate::metrics::summarize_log(&out).map_err(|e| CliError::from_err(&e))?;
        super::print_line(&format!(
            "summary of that log ({} steps): {:.3} s",
            summary.steps,
            started.elapsed().as_secs_f64()
        ))?;
        super::print_line(&recon_line(&out, false)?)?;
        replay_against_bound(&out, steps.min(5000))?;
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}
