//! `palpate bench`: prints the GWS time of a 12-contact grasp (alone and per grasp in a
//! batch of 1000), the controller step time, Exp 1's real-time factor and the open-loop
//! replay speed.
use palpate::model::HandKind;
use palpate::scenario::{run, RunConfig, RunRequest, Scenario};

use super::CliError;

/// Peak resident memory of this process (kB), from `/proc/self/status` (Linux).
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Replays `log` open-loop and prints the speed (and, when `memory`, the process's peak
/// memory, meaningful when the replay is all the process did).
fn replay_speed(log: &std::path::Path, memory: bool, bound: Option<f64>) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let report = palpate::replay::replay_file(log, None, &[], &Default::default())
        .map_err(|e| CliError::from_err(&e))?;
    let wall = started.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(log).map(|m| m.len()).unwrap_or(0);
    let mut line = format!(
        "open-loop replay of {} ({:.1} MB, {} steps, {}): {:.2} s = {:.0} steps/s on one core",
        log.display(),
        bytes as f64 / 1e6,
        report.steps,
        if report.identical {
            "bit-identical"
        } else {
            "torques differ"
        },
        wall,
        report.steps as f64 / wall
    );
    if let Some(bound) = bound {
        let speed = report.steps as f64 / wall;
        line.push_str(&format!(
            "; {:.0} % of the bound ({bound:.0} steps/s)",
            100.0 * speed / bound
        ));
    }
    if memory {
        if let Some(kb) = peak_rss_kb() {
            line.push_str(&format!("; peak memory {:.1} MB", kb as f64 / 1e3));
        }
    }
    super::print_line(&line)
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

pub fn bench(
    steps: usize,
    sim_seconds: f64,
    replay: Option<&std::path::Path>,
    gws_only: bool,
    gws_grasps: Option<&std::path::Path>,
) -> Result<(), CliError> {
    if let Some(log) = replay {
        return replay_speed(log, true, None);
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
        let model_us = palpate::bench::model_evaluation(steps.min(5000))
            .map_err(CliError)?
            .median_us;
        let bound = 1e6 / (t.median_us + model_us);
        super::print_line(&format!(
            "replay bound: controller step {:.2} µs + model evaluation {model_us:.2} µs (median) per step = {bound:.0} steps/s",
            t.median_us
        ))?;
        replay_speed(&out, false, Some(bound))?;
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}
