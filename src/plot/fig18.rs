//! Figure 18 (Exp 4a/4b): the number of contacts of every measured grasp, per object
//! configuration and controller; one box per (configuration, controller) over objects and
//! seeds. The grasp of a run is its last step in a measured phase (`grasp`, and Exp 4b's
//! `perturb<k>`), read from the step table like every other step figure.
use std::collections::BTreeSet;

use super::boxplot::{BoxGroup, BoxPlotChart};
use super::error::{PlotError, PlotResult};
use super::figure::{method_name, Figure, Panel};
use crate::metrics::{BoxStats, RunSteps};
use crate::scenario::exp4::measured_configuration;
use crate::scenario::exp4::CONFIGURATIONS;
use crate::scenario::RunConfig;

/// Controllers of Exp 4, in the paper's order.
const METHODS: [&str; 3] = ["active", "enclose1", "enclose2"];

/// The (configuration, contacts) of each measured grasp of a run.
fn grasps(run: &RunSteps) -> Vec<(&'static str, u32)> {
    let configuration =
        RunConfig::from_toml(&run.header.options_toml).map_or(0, |c| c.exp4.configuration);
    let t = &run.table;
    let mut out = Vec::new();
    for i in 0..t.len() {
        let last_of_phase = i + 1 == t.len() || t.phase[i + 1] != t.phase[i];
        if !last_of_phase {
            continue;
        }
        if let Some(c) = measured_configuration(&run.header.scenario, configuration, &t.phase[i]) {
            out.push((c, t.contacts[i]));
        }
    }
    out
}

/// Figure 18 from Exp 4a or Exp 4b runs (one scenario at a time).
pub fn fig18(runs: &[RunSteps]) -> PlotResult<Figure> {
    const FIG: &str = "fig18";
    let first = runs.first().ok_or(PlotError::NoRuns { figure: FIG })?;
    let scenario: &'static str = match first.header.scenario.as_str() {
        "exp4a" => "exp4a",
        "exp4b" => "exp4b",
        _ => "exp4a",
    };
    for r in runs {
        if r.header.scenario != scenario {
            return Err(PlotError::WrongScenario {
                figure: FIG,
                path: r.path.clone(),
                expected: scenario,
                found: r.header.scenario.clone(),
            });
        }
        if !METHODS.contains(&r.header.controller.as_str()) {
            return Err(PlotError::UnknownController {
                figure: FIG,
                path: r.path.clone(),
                expected: METHODS.join(", "),
                found: r.header.controller.clone(),
            });
        }
    }
    let per_run: Vec<Vec<(&str, u32)>> = runs.iter().map(grasps).collect();
    if let Some((r, _)) = runs.iter().zip(&per_run).find(|(_, g)| g.is_empty()) {
        return Err(PlotError::NoContacts {
            path: r.path.clone(),
            detail: "no finished grasp (no measured phase ran to its end)".into(),
        });
    }
    let present: BTreeSet<&str> = runs.iter().map(|r| r.header.controller.as_str()).collect();
    let order: Vec<&str> = METHODS
        .iter()
        .copied()
        .filter(|m| present.contains(m))
        .collect();
    let used: BTreeSet<&str> = per_run.iter().flatten().map(|(c, _)| *c).collect();
    let groups: Vec<BoxGroup> = CONFIGURATIONS
        .iter()
        .filter(|c| used.contains(**c))
        .map(|conf| BoxGroup {
            label: conf.to_string(),
            boxes: order
                .iter()
                .map(|m| {
                    let values: Vec<f64> = runs
                        .iter()
                        .zip(&per_run)
                        .filter(|(r, _)| r.header.controller == *m)
                        .flat_map(|(_, g)| g.iter().filter(|(c, _)| c == conf))
                        .map(|(_, n)| f64::from(*n))
                        .collect();
                    BoxStats::of(&values)
                })
                .collect(),
        })
        .collect();
    let title = if scenario == "exp4a" {
        "(a) Exp 4a - Enclosing"
    } else {
        "(b) Exp 4b - Perturbation"
    };
    let series = order
        .iter()
        .map(|m| method_name(m).unwrap_or(m).to_string())
        .collect();
    Ok(Figure {
        size: (1200, 650),
        rows: 1,
        cols: 1,
        panels: vec![Panel::Box(BoxPlotChart {
            title: title.to_string(),
            x_desc: "object configuration".to_string(),
            y_desc: "contacts at the end of the grasp".to_string(),
            series,
            groups,
            reference: None,
            counts: true,
        })],
    })
}
