//! The grid of runs of each experiment: objects × controllers × hands (× Exp 4a's
//! configurations) (× the points of a sweep) × seeds.
use std::path::{Path, PathBuf};

use super::sweep::{point_tag, points, SweepAxis, SweepPoint};
use crate::metrics::Summary;
use crate::model::HandKind;
use crate::scenario::{Method, Scenario};
use crate::shard::{shard_of, Shard};

/// One run of a grid.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct GridRun {
    /// Scenario.
    pub scenario: Scenario,
    /// Object name.
    pub object: String,
    /// Hand controller.
    pub method: Method,
    /// Hand variant.
    pub hand: HandKind,
    /// Seed.
    pub seed: u64,
    /// Exp 4a's object configuration (`exp4.configuration`), `None` elsewhere.
    pub configuration: Option<usize>,
    /// The run's point of the sweep (`--sweep`), one `(key, value)` per axis; empty
    /// without sweep.
    pub sweep: SweepPoint,
}

impl GridRun {
    /// The run's log file name:
    /// `<exp>_<object>_<controller>_<hand>[_c<k>][_<key>=<value>...]_s<seed>.mcap` (a `:` of
    /// the object name, as in `mesh:mug`, becomes `-`).
    pub fn log_name(&self) -> String {
        let c = self
            .configuration
            .map_or(String::new(), |k| format!("_c{k}"));
        let tag = point_tag(&self.sweep);
        let sweep = if tag.is_empty() {
            tag
        } else {
            format!("_{tag}")
        };
        format!(
            "{}_{}_{}_{}{c}{sweep}_s{}.mcap",
            self.scenario.name(),
            self.object.replace(':', "-"),
            self.method.name(),
            self.hand.name(),
            self.seed
        )
    }

    /// The run's log file in `dir` ([`Self::log_name`]).
    pub fn log_path(&self, dir: &Path) -> PathBuf {
        dir.join(self.log_name())
    }

    /// The run's shard among `count` ([`crate::shard`]: FNV-1a of [`Self::log_name`]).
    pub fn shard(&self, count: usize) -> usize {
        shard_of(&self.log_name(), count)
    }

    /// Whether the run belongs to `shard`.
    pub fn in_shard(&self, shard: &Shard) -> bool {
        shard.contains(&self.log_name())
    }

    /// A short label for messages.
    pub fn label(&self) -> String {
        let c = self
            .configuration
            .map_or(String::new(), |k| format!(" configuration {k}"));
        let sweep: String = self
            .sweep
            .iter()
            .map(|(k, v)| format!(" {k}={v}"))
            .collect();
        format!(
            "{} {} {} {}{c}{sweep} seed {}",
            self.scenario.name(),
            self.object.replace(':', "-"),
            self.method.name(),
            self.hand.name(),
            self.seed
        )
    }
}

/// The default number of seeds of an experiment (Exp 1 was run 10 times in the paper).
pub fn default_seeds(scenario: Scenario) -> u64 {
    match scenario {
        Scenario::Exp1 => 10,
        Scenario::Exp2 => 3,
        Scenario::Exp3 => 3,
        Scenario::Exp4a | Scenario::Exp4b => 2,
    }
}

/// The default simulated duration of one run (s).
pub fn default_duration(scenario: Scenario) -> f64 {
    match scenario {
        Scenario::Exp1 | Scenario::Exp3 => 50.0,
        // An upper bound: a cup run ends once the hand is back above the cup, after about
        // 26 s with the hand centred (it goes down to the floor).
        Scenario::Exp2 => 40.0,
        // Upper bounds: a grasp run ends with its schedule (5.2 s and 17.2 s by default).
        Scenario::Exp4a => 10.0,
        Scenario::Exp4b => 25.0,
    }
}

/// The runs of an experiment, in a fixed order.
pub fn grid(scenario: Scenario, seeds: u64) -> Vec<GridRun> {
    grid_with_sweep(scenario, seeds, &[])
}

/// The runs of an experiment at every point of a sweep, in a fixed order: per cell of the
/// grid (object, controller, hand, configuration), every point
/// ([`super::sweep::points`]), then every seed. The axes are not checked here
/// ([`super::check_sweep`] does).
pub fn grid_with_sweep(scenario: Scenario, seeds: u64, axes: &[SweepAxis]) -> Vec<GridRun> {
    let cells = base_grid(scenario, 1);
    let points = points(axes);
    let mut runs = Vec::with_capacity(cells.len() * points.len() * seeds as usize);
    for cell in cells {
        for p in &points {
            for seed in 0..seeds {
                runs.push(GridRun {
                    seed,
                    sweep: p.clone(),
                    ..cell.clone()
                });
            }
        }
    }
    runs
}

fn base_grid(scenario: Scenario, seeds: u64) -> Vec<GridRun> {
    let mut runs = Vec::new();
    let mut push_c = |object: &str, method: Method, hand: HandKind, configuration| {
        for seed in 0..seeds {
            runs.push(GridRun {
                scenario,
                object: object.to_string(),
                method,
                hand,
                seed,
                configuration,
                sweep: Vec::new(),
            });
        }
    };
    match scenario {
        Scenario::Exp1 => push_c("spheres", Method::Active, HandKind::Allegro, None),
        Scenario::Exp2 => {
            for cup in ["cup1", "cup2", "cup3", "cup4"] {
                for m in Method::EXP2 {
                    push_c(cup, m, HandKind::Allegro, None);
                }
            }
        }
        Scenario::Exp3 => {
            for object in crate::scenario::exp3::OBJECTS {
                for hand in crate::scenario::exp3::HANDS {
                    push_c(object, Method::Active, hand, None);
                }
            }
        }
        Scenario::Exp4a => {
            for object in crate::scenario::exp4::OBJECTS {
                for m in Method::EXP4 {
                    for k in 0..crate::scenario::exp4::CONFIGURATIONS.len() {
                        push_c(object, m, HandKind::Allegro, Some(k));
                    }
                }
            }
        }
        Scenario::Exp4b => {
            for object in crate::scenario::exp4::OBJECTS {
                for m in Method::EXP4 {
                    push_c(object, m, HandKind::Allegro, None);
                }
            }
        }
    }
    runs
}

/// How one run of the grid ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    /// Simulated now.
    Ran(Summary),
    /// Its log already existed for the same configuration.
    Skipped(Summary),
    /// It failed; the message says why.
    Failed(String),
}
