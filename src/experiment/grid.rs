//! The grid of runs of each experiment: objects × controllers × hands (× Exp 4a's
//! configurations) × seeds.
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
    /// Exp 4a's object configuration (`exp4.configuration`), `None` elsewhere.
    pub configuration: Option<usize>,
}

impl GridRun {
    /// The run's log file in `dir`: `<exp>_<object>_<controller>_<hand>[_c<k>]_s<seed>.mcap`.
    pub fn log_path(&self, dir: &Path) -> PathBuf {
        let c = self
            .configuration
            .map_or(String::new(), |k| format!("_c{k}"));
        dir.join(format!(
            "{}_{}_{}_{}{c}_s{}.mcap",
            self.scenario.name(),
            self.object,
            self.method.name(),
            self.hand.name(),
            self.seed
        ))
    }

    /// A short label for messages.
    pub fn label(&self) -> String {
        let c = self
            .configuration
            .map_or(String::new(), |k| format!(" configuration {k}"));
        format!(
            "{} {} {} {}{c} seed {}",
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
        Scenario::Exp4a | Scenario::Exp4b => 2,
    }
}

/// The default simulated duration of one run (s).
pub fn default_duration(scenario: Scenario) -> f64 {
    match scenario {
        Scenario::Exp1 | Scenario::Exp3 => 50.0,
        Scenario::Exp2 => 25.0,
        // Upper bounds: a grasp run ends with its schedule (5.2 s and 17.2 s by default).
        Scenario::Exp4a => 10.0,
        Scenario::Exp4b => 25.0,
    }
}

/// The runs of an experiment, in a fixed order.
pub fn grid(scenario: Scenario, seeds: u64) -> Vec<GridRun> {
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
