//! `palpate bench`: prints the GWS time of a 12-contact grasp, the controller step time,
//! Exp 1's real-time factor and the open-loop replay speed.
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
fn replay_speed(log: &std::path::Path, memory: bool) -> Result<(), CliError> {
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
    if memory {
        if let Some(kb) = peak_rss_kb() {
            line.push_str(&format!("; peak memory {:.1} MB", kb as f64 / 1e3));
        }
    }
    super::print_line(&line)
}

pub fn bench(
    steps: usize,
    sim_seconds: f64,
    replay: Option<&std::path::Path>,
) -> Result<(), CliError> {
    if let Some(log) = replay {
        return replay_speed(log, true);
    }
    let g = palpate::bench::gws_timing(12, 50).map_err(CliError)?;
    super::print_line(&format!(
        "GWS of a {}-contact grasp ({} wrenches, {} runs): mean {:.2} ms, median {:.2} ms (volume {:.4e}, epsilon {:.4})",
        g.contacts, g.wrenches, g.iterations, g.mean_ms, g.median_ms, g.volume, g.epsilon
    ))?;
    let t = palpate::bench::controller_step(steps).map_err(CliError)?;
    super::print_line(&format!(
        "controller step ({} dof, {} contacts, {} free desired points, {} steps): mean {:.2} µs, median {:.2} µs, p99 {:.2} µs ({:.0} Hz)",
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
        replay_speed(&out, false)?;
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}
