//! The grid of runs of each experiment: objects × controllers × hands × seeds.
use std::path::{Path, PathBuf};

use crate::model::HandKind;
use crate::scenario::{Method, Scenario};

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
}

impl GridRun {
    /// The run's log file in `dir`: `<exp>_<object>_<controller>_<hand>_s<seed>.mcap`.
    pub fn log_path(&self, dir: &Path) -> PathBuf {
        dir.join(format!(
            "{}_{}_{}_{}_s{}.mcap",
            self.scenario.name(),
            self.object,
            self.method.name(),
            self.hand.name(),
            self.seed
        ))
    }

    /// A short label for messages.
    pub fn label(&self) -> String {
        format!(
            "{} {} {} {} seed {}",
            self.scenario.name(),
            self.object,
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
    }
}

/// The default simulated duration of one run (s).
pub fn default_duration(scenario: Scenario) -> f64 {
    match scenario {
        Scenario::Exp1 | Scenario::Exp3 => 50.0,
        Scenario::Exp2 => 25.0,
    }
}

/// The runs of an experiment, in a fixed order.
pub fn grid(scenario: Scenario, seeds: u64) -> Vec<GridRun> {
    let mut runs = Vec::new();
    let mut push = |object: &str, method: Method, hand: HandKind| {
        for seed in 0..seeds {
            runs.push(GridRun {
                scenario,
                object: object.to_string(),
                method,
                hand,
                seed,
            });
        }
    };
    match scenario {
        Scenario::Exp1 => push("spheres", Method::Active, HandKind::Allegro),
        Scenario::Exp2 => {
            for cup in ["cup1", "cup2", "cup3", "cup4"] {
                for m in Method::ALL {
                    push(cup, m, HandKind::Allegro);
                }
            }
        }
        Scenario::Exp3 => {
            for object in crate::scenario::exp3::OBJECTS {
                for hand in crate::scenario::exp3::HANDS {
                    push(object, Method::Active, hand);
                }
            }
        }
    }
    runs
}
