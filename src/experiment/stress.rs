//! The stress sweep (`palpate stress`): Exp 1 on a seeded family of generated meshes — tori
//! of several radii, mugs, thin plates, dented, lumpy and waisted blobs, very small and very
//! large objects ([`stress_meshes`]) — with both exploration strategies and several seeds,
//! and what each run did: its largest contact force, whether the guard latched, whether it
//! failed ([`RunFailure`](crate::scenario::verdict::RunFailure): a latch, implausible
//! physics, a MuJoCo warning; or divergence) — a *blow-up* — or failed otherwise (set-up
//! errors), and whether it panicked (caught, so the sweep goes on).
//!
//! The meshes are written as STL into `out_dir/meshes` and loaded as any user mesh (checked,
//! repaired, decomposed, the hulls cached next to them, so a second sweep skips the
//! decomposition); each run's log is `out_dir/logs/<mesh>_<strategy>_s<seed>.mcap`.
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::control::Strategy;
use crate::error_chain::error_chain;
use crate::model::mesh_repair::mesh_aabb;
use crate::model::test_meshes::{blob_mesh, box_mesh, mug_mesh, peanut_mesh, torus_mesh, Lump};
use crate::model::{HandKind, MeshObjectOptions, TriMesh};
use crate::object_file::load_mesh_object;
use crate::scenario::{run, Method, RunConfig, RunError, RunRequest, Scenario};
use crate::sim::SimError;

/// Contact force above which a run counts in the table's "runs above" column (N): twenty
/// times the controller's 0.5 N, about the largest force of the built-in Exp 1 runs (5.7 N).
pub const NOTABLE_FORCE: f64 = 10.0;

/// One generated mesh of the sweep.
#[derive(Debug, Clone)]
pub struct StressMesh {
    /// Name (file stem, table row).
    pub name: String,
    /// What it is, for the table.
    pub what: String,
    /// The mesh (metres, closed).
    pub mesh: TriMesh,
}

impl StressMesh {
    fn new(name: &str, what: impl Into<String>, mesh: TriMesh) -> Self {
        StressMesh {
            name: name.to_string(),
            what: what.into(),
            mesh,
        }
    }

    /// Size of its bounding box (m).
    pub fn size(&self) -> [f64; 3] {
        let (lo, hi) = mesh_aabb(&self.mesh);
        std::array::from_fn(|k| hi[k] - lo[k])
    }
}

/// `n` seeded lumps (`sign` > 0) or dents (< 0) of relative amplitude in `amplitude` and
/// angular width in `width` (rad), at random directions.
fn lumps(
    rng: &mut ChaCha8Rng,
    n: usize,
    sign: f64,
    amplitude: (f64, f64),
    width: (f64, f64),
) -> Vec<Lump> {
    (0..n)
        .map(|_| {
            let z: f64 = rng.gen_range(-1.0..1.0);
            let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let s = (1.0 - z * z).sqrt();
            let sign = if sign == 0.0 {
                if rng.gen_bool(0.5) {
                    1.0
                } else {
                    -1.0
                }
            } else {
                sign.signum()
            };
            Lump {
                centre: [s * phi.cos(), s * phi.sin(), z],
                amplitude: sign * rng.gen_range(amplitude.0..amplitude.1),
                width: rng.gen_range(width.0..width.1),
            }
        })
        .collect()
}

/// The sweep's meshes for `seed` (the blobs' lumps and dents are drawn from it): 14 meshes,
/// or with `quick` four small ones (a coarse torus, a thin plate, a dented blob and a 2.4 cm
/// cube) whose decomposition takes a few seconds.
pub fn stress_meshes(seed: u64, quick: bool) -> Vec<StressMesh> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dented = blob_mesh(0.07, &lumps(&mut rng, 6, -1.0, (0.25, 0.4), (0.3, 0.5)), 24);
    let lumpy = blob_mesh(
        0.06,
        &lumps(&mut rng, 8, 0.0, (0.15, 0.35), (0.25, 0.6)),
        24,
    );
    let tiny = blob_mesh(0.015, &lumps(&mut rng, 4, 0.0, (0.1, 0.3), (0.3, 0.6)), 12);
    let large = blob_mesh(0.16, &lumps(&mut rng, 6, 0.0, (0.1, 0.25), (0.3, 0.6)), 24);
    if quick {
        return vec![
            StressMesh::new(
                "torus-r6-coarse",
                "torus R 6 cm, tube 2.5 cm, 16 segments",
                torus_mesh(0.06, 0.025, 16),
            ),
            StressMesh::new(
                "plate",
                "thin plate 20 × 15 × 0.8 cm",
                box_mesh([0.1, 0.075, 0.004], 10),
            ),
            StressMesh::new(
                "blob-dented-coarse",
                "blob r 7 cm, six dents, coarse",
                blob_mesh(0.07, &lumps(&mut rng, 6, -1.0, (0.25, 0.4), (0.3, 0.5)), 8),
            ),
            StressMesh::new("cube-tiny", "cube 2.4 cm", box_mesh([0.012; 3], 2)),
        ];
    }
    vec![
        StressMesh::new(
            "torus-r6",
            "torus R 6 cm, tube 2.5 cm (palpate's)",
            torus_mesh(0.06, 0.025, 48),
        ),
        StressMesh::new(
            "torus-r4",
            "torus R 4 cm, tube 1.5 cm",
            torus_mesh(0.04, 0.015, 48),
        ),
        StressMesh::new(
            "torus-r9",
            "torus R 9 cm, tube 2.5 cm",
            torus_mesh(0.09, 0.025, 64),
        ),
        StressMesh::new(
            "torus-r10",
            "torus R 10 cm, tube 3 cm",
            torus_mesh(0.10, 0.03, 64),
        ),
        StressMesh::new(
            "mug",
            "mug r 4 cm, 10 cm high (palpate's)",
            mug_mesh(0.04, 0.10, 0.005, 48),
        ),
        StressMesh::new(
            "mug-wide",
            "mug r 6 cm, 8 cm high, 6 mm wall",
            mug_mesh(0.06, 0.08, 0.006, 48),
        ),
        StressMesh::new(
            "plate",
            "thin plate 20 × 15 × 0.8 cm",
            box_mesh([0.1, 0.075, 0.004], 20),
        ),
        StressMesh::new(
            "plate-thin",
            "thin plate 12 × 12 × 0.3 cm",
            box_mesh([0.06, 0.06, 0.0015], 12),
        ),
        StressMesh::new("blob-dented", "blob r 7 cm, six dents (concave)", dented),
        StressMesh::new("blob-lumpy", "blob r 6 cm, lumps and dents", lumpy),
        StressMesh::new(
            "peanut",
            "peanut 16 cm long, 4 cm waist (non-convex)",
            peanut_mesh(0.08, 0.25, 24),
        ),
        StressMesh::new("cube-tiny", "cube 2.4 cm", box_mesh([0.012; 3], 2)),
        StressMesh::new("blob-tiny", "blob r 1.5 cm", tiny),
        StressMesh::new("blob-large", "blob r 16 cm", large),
    ]
}

/// What to sweep.
#[derive(Debug, Clone)]
pub struct StressOptions {
    /// Folder of the meshes, the logs and the results (created).
    pub out_dir: PathBuf,
    /// Seeds per mesh and strategy (0, 1, ...).
    pub seeds: u64,
    /// Simulated duration of each run (s).
    pub duration: f64,
    /// Parallel runs.
    pub jobs: usize,
    /// Seed of the meshes' lumps and dents.
    pub mesh_seed: u64,
    /// The short subset ([`stress_meshes`] with `quick`).
    pub quick: bool,
    /// Configuration of every run (Exp 1's, before the mesh and the strategy).
    pub config: RunConfig,
    /// Show progress bars.
    pub progress: bool,
}

/// How one run of the sweep ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "outcome", content = "message", rename_all = "snake_case")]
pub enum StressOutcome {
    /// It ran to its end.
    Completed,
    /// The guard latched, the physics became implausible or diverged.
    BlowUp(String),
    /// Any other error (the set-up, an unreachable start).
    Failed(String),
    /// It panicked (caught).
    Panicked(String),
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StressRun {
    /// The mesh's name.
    pub mesh: String,
    /// The exploration strategy.
    pub strategy: String,
    /// The seed.
    pub seed: u64,
    /// Steps logged.
    pub steps: u64,
    /// Largest contact force of the logged steps (N; 0 without a summary).
    pub largest_force: f64,
    /// Whether the guard latched a fault.
    pub latched: bool,
    /// How it ended.
    #[serde(flatten)]
    pub outcome: StressOutcome,
}

/// One row of the sweep's table: a mesh with one strategy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StressRow {
    /// The mesh's name.
    pub mesh: String,
    /// What it is.
    pub what: String,
    /// Its bounding box (cm).
    pub size_cm: [f64; 3],
    /// Its convex hulls.
    pub hulls: usize,
    /// The strategy.
    pub strategy: String,
    /// Runs.
    pub runs: usize,
    /// Largest contact force over the runs (N).
    pub largest_force: f64,
    /// Runs whose largest force is above [`NOTABLE_FORCE`].
    pub above_notable: usize,
    /// Runs whose guard latched.
    pub latched: usize,
    /// Runs that blew up.
    pub blow_ups: usize,
    /// Runs that failed otherwise.
    pub failures: usize,
    /// Runs that panicked.
    pub panics: usize,
}

/// The sweep's result.
#[derive(Debug, Clone, Serialize)]
pub struct StressReport {
    /// Every run, in order (mesh, strategy, seed).
    pub runs: Vec<StressRun>,
    /// One row per mesh and strategy.
    pub rows: Vec<StressRow>,
    /// Meshes that could not be loaded, with the reason (no runs).
    pub unloadable: Vec<(String, String)>,
}

impl StressReport {
    /// Runs that blew up, failed otherwise or panicked.
    pub fn bad_runs(&self) -> impl Iterator<Item = &StressRun> {
        self.runs
            .iter()
            .filter(|r| r.outcome != StressOutcome::Completed)
    }

    /// The totals line.
    pub fn totals(&self) -> String {
        let count = |f: fn(&StressRun) -> bool| self.runs.iter().filter(|r| f(r)).count();
        let largest = self
            .runs
            .iter()
            .max_by(|a, b| a.largest_force.total_cmp(&b.largest_force));
        format!(
            "{} runs on {} meshes: {} blow-ups, {} latched, {} other failures, {} panics, {} \
             meshes not loaded; largest contact force {}; {} runs above {NOTABLE_FORCE} N",
            self.runs.len(),
            self.rows
                .iter()
                .map(|r| r.mesh.as_str())
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
            count(|r| matches!(r.outcome, StressOutcome::BlowUp(_))),
            count(|r| r.latched),
            count(|r| matches!(r.outcome, StressOutcome::Failed(_))),
            count(|r| matches!(r.outcome, StressOutcome::Panicked(_))),
            self.unloadable.len(),
            largest.map_or("–".to_string(), |r| format!(
                "{:.1} N ({} {} seed {})",
                r.largest_force, r.mesh, r.strategy, r.seed
            )),
            count(|r| r.largest_force > NOTABLE_FORCE),
        )
    }

    /// The table, as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "| Mesh | What | Size (cm) | Hulls | Strategy | Runs | Largest force (N) | Runs above \
             {NOTABLE_FORCE} N | Latched | Blow-ups | Other failures | Panics |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|\n"
        );
        for r in &self.rows {
            s.push_str(&format!(
                "| {} | {} | {:.1} × {:.1} × {:.1} | {} | {} | {} | {:.1} | {} | {} | {} | {} | {} |\n",
                r.mesh,
                r.what,
                r.size_cm[0],
                r.size_cm[1],
                r.size_cm[2],
                r.hulls,
                r.strategy,
                r.runs,
                r.largest_force,
                r.above_notable,
                r.latched,
                r.blow_ups,
                r.failures,
                r.panics
            ));
        }
        s
    }
}

/// Why the sweep as a whole could not run.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    /// Invalid options.
    #[error("invalid stress options: {0}")]
    Invalid(String),
    /// A folder or file could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file or folder.
        path: String,
        /// Why.
        message: String,
    },
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> StressError {
    StressError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// A loaded mesh: its options with the object embedded, and its hull count.
struct Loaded {
    mesh: StressMesh,
    options: MeshObjectOptions,
    hulls: usize,
}

/// One run to do.
struct Job<'a> {
    loaded: &'a Loaded,
    strategy: Strategy,
    seed: u64,
}

/// The run of `job`, caught if it panics.
fn one_run(opts: &StressOptions, logs: &Path, job: &Job) -> StressRun {
    let mut config = opts.config.clone();
    config.object_mesh = Some(job.loaded.options.clone());
    config.exploration.strategy = job.strategy;
    let name = job.loaded.mesh.name.clone();
    let req = RunRequest {
        scenario: Scenario::Exp1,
        seed: job.seed,
        duration: opts.duration,
        hand: HandKind::Allegro,
        object: None,
        method: Method::Active,
        config,
        out: logs.join(format!("{name}_{}_s{}.mcap", job.strategy.name(), job.seed)),
        progress: false,
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&req)));
    let mut r = StressRun {
        mesh: name,
        strategy: job.strategy.name().to_string(),
        seed: job.seed,
        steps: 0,
        largest_force: 0.0,
        latched: false,
        outcome: StressOutcome::Completed,
    };
    match result {
        Ok(Ok(res)) => {
            r.steps = res.steps;
            r.largest_force = res.summary.max_force_n.max;
            r.latched = res.summary.guard.interventions.contains_key("latched");
        }
        Ok(Err(RunError::Failed(f))) => {
            r.steps = f.summary.steps;
            r.largest_force = f.summary.max_force_n.max;
            r.latched = matches!(
                f.failure,
                crate::scenario::verdict::RunFailure::GuardLatched { .. }
            );
            r.outcome = StressOutcome::BlowUp(f.to_string());
        }
        Ok(Err(e @ RunError::Sim(SimError::Diverged { .. }))) => {
            r.outcome = StressOutcome::BlowUp(error_chain(&e));
        }
        Ok(Err(e)) => r.outcome = StressOutcome::Failed(error_chain(&e)),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic without a message".into());
            r.outcome = StressOutcome::Panicked(msg);
        }
    }
    r
}

/// Writes and loads every mesh, runs the sweep and writes `stress.md` and `stress.json`
/// into the output folder.
#[expect(
    clippy::expect_used,
    reason = "an invariant, not input: the report serialises"
)]
pub fn run_stress(opts: &StressOptions) -> Result<StressReport, StressError> {
    if opts.seeds == 0 {
        return Err(StressError::Invalid("--seeds must be at least 1".into()));
    }
    if !(opts.duration > 0.0 && opts.duration.is_finite()) {
        return Err(StressError::Invalid("--duration must be positive".into()));
    }
    let meshes_dir = opts.out_dir.join("meshes");
    let logs = opts.out_dir.join("logs");
    for d in [&meshes_dir, &logs] {
        std::fs::create_dir_all(d).map_err(|e| write_err(d, e))?;
    }
    let family = stress_meshes(opts.mesh_seed, opts.quick);
    let bar = crate::progress::bar(opts.progress, family.len() as u64, "meshes", "decompose");
    let loaded: Vec<Result<Loaded, (String, String)>> =
        crate::par::map_ordered(&family, opts.jobs, |m| {
            let path = meshes_dir.join(format!("{}.stl", m.name));
            let out = crate::recon::io::write_mesh_file(&path, &m.mesh)
                .map_err(|e| error_chain(&e))
                .and_then(|()| {
                    load_mesh_object(&MeshObjectOptions::new(path.display().to_string(), 1.0))
                        .map_err(|e| error_chain(&e))
                })
                .map(|l| Loaded {
                    hulls: l.report().hulls,
                    mesh: m.clone(),
                    options: l.options,
                })
                .map_err(|e| (m.name.clone(), e));
            bar.inc(1);
            out
        });
    bar.finish_and_clear();
    let (loaded, unloadable): (Vec<_>, Vec<_>) = loaded.into_iter().partition(Result::is_ok);
    let loaded: Vec<Loaded> = loaded.into_iter().filter_map(Result::ok).collect();
    let unloadable: Vec<(String, String)> =
        unloadable.into_iter().filter_map(Result::err).collect();
    let strategies = [Strategy::Waypoints, Strategy::Coverage];
    let jobs: Vec<Job> = loaded
        .iter()
        .flat_map(|l| {
            strategies.iter().flat_map(move |&strategy| {
                (0..opts.seeds).map(move |seed| Job {
                    loaded: l,
                    strategy,
                    seed,
                })
            })
        })
        .collect();
    let bar = crate::progress::bar(opts.progress, jobs.len() as u64, "runs", "stress");
    let runs = crate::par::map_ordered(&jobs, opts.jobs, |j| {
        let r = one_run(opts, &logs, j);
        if r.outcome != StressOutcome::Completed {
            bar.println(format!(
                "{} {} seed {}: {:?}",
                r.mesh, r.strategy, r.seed, r.outcome
            ));
        }
        bar.inc(1);
        r
    });
    bar.finish_and_clear();
    let rows = loaded
        .iter()
        .flat_map(|l| {
            strategies.iter().map(|s| {
                let mine: Vec<&StressRun> = runs
                    .iter()
                    .filter(|r| r.mesh == l.mesh.name && r.strategy == s.name())
                    .collect();
                let count = |f: &dyn Fn(&StressRun) -> bool| mine.iter().filter(|r| f(r)).count();
                StressRow {
                    mesh: l.mesh.name.clone(),
                    what: l.mesh.what.clone(),
                    size_cm: l.mesh.size().map(|x| x * 100.0),
                    hulls: l.hulls,
                    strategy: s.name().to_string(),
                    runs: mine.len(),
                    largest_force: mine.iter().map(|r| r.largest_force).fold(0.0, f64::max),
                    above_notable: count(&|r| r.largest_force > NOTABLE_FORCE),
                    latched: count(&|r| r.latched),
                    blow_ups: count(&|r| matches!(r.outcome, StressOutcome::BlowUp(_))),
                    failures: count(&|r| matches!(r.outcome, StressOutcome::Failed(_))),
                    panics: count(&|r| matches!(r.outcome, StressOutcome::Panicked(_))),
                }
            })
        })
        .collect();
    let report = StressReport {
        runs,
        rows,
        unloadable,
    };
    let md = opts.out_dir.join("stress.md");
    let text = format!("{}\n{}\n", report.markdown(), report.totals());
    std::fs::write(&md, text).map_err(|e| write_err(&md, e))?;
    let json = opts.out_dir.join("stress.json");
    let text = serde_json::to_string_pretty(&report).expect("the report serialises");
    std::fs::write(&json, text).map_err(|e| write_err(&json, e))?;
    Ok(report)
}
