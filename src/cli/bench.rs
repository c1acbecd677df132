//! `palpate bench`: prints the controller step time and Exp 1's real-time factor.
use palpate::model::HandKind;
use palpate::scenario::{run, RunConfig, RunRequest, Scenario};

use super::CliError;

pub fn bench(steps: usize, sim_seconds: f64) -> Result<(), CliError> {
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
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}
