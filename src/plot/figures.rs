//! The paper's figures built from run logs: [`fig5`], [`fig9`], [`fig13`] and a
//! [`timeline`] of one run, each a [`Figure`] of panels that [`Figure::to_svg`] and
//! [`Figure::to_png`] and [`Figure::save`] render.
//!
//! | figure     | runs                                     | panels                                            |
//! |------------|------------------------------------------|---------------------------------------------------|
//! | `fig5`     | Exp 1 (`exp1`), one box per run (+ all)  | contacts, maximum force, average force            |
//! | `fig9`     | Exp 2 (`exp2`), ≥ 2 controllers          | (a) simultaneous contacts, (b) maximum force, per cup and method |
//! | `fig13`    | Exp 3 (`exp3`)                           | contacts, maximum force, average force, per object and hand |
//! | `fig18`    | Exp 4a or 4b (`exp4a`, `exp4b`)          | contacts at the end of each grasp, per configuration and method ([`super::fig18`]) |
//! | `timeline` | exactly one run, any scenario            | contacts over time, forces over time              |
//!
//! Every box pools the steps of its runs (each step weighs the same); forces are over the
//! steps in contact ([`StepTable`]). The force panels of `fig5`, `fig13` and `timeline`
//! draw the desired contact force as a dotted line: the runs' `control.contact_force`
//! (from the header's options) when they all agree, the paper's 0.5 N otherwise.
//! Methods are named as in the paper ([`method_name`]).
//!
//! Checks, each a [`PlotError`]: no run; a run that cannot be read; a run of another
//! scenario than the figure's; for `fig9` an unknown controller or a single one; a run
//! without any step in contact; for `timeline` more than one run.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::boxplot::{BoxGroup, BoxPlotChart, ReferenceLine};
use super::cloud_figures::{self, cloud_damage, load_clouds};
use super::error::{PlotError, PlotResult};
pub use super::figure::{method_name, Figure, ImageFormat, Panel};
use super::timeline::{TimeSeries, TimelineChart};
use crate::log::LogError;
use crate::metrics::{pooled_values, BoxStats, RunSteps, StepColumn, StepTable};

/// The paper's desired contact force (N), used when the runs disagree or do not say.
pub const PAPER_DESIRED_FORCE_N: f64 = 0.5;

/// Which figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// Exp 1: contacts and forces over the steps of the runs.
    Fig5,
    /// Exp 2: contacts and maximum force per cup and method.
    Fig9,
    /// Exp 3: contacts and forces per object and hand.
    Fig13,
    /// One run over time.
    Timeline,
    /// Coverage of the ground truth over time (from the tactile clouds).
    Coverage,
    /// Figure 11: one run's tactile cloud from three views.
    Fig11,
    /// Figure 4: one run's tactile cloud as it grows.
    Fig4,
    /// Exp 4: contacts per configuration and method at the measured instants.
    Fig18,
}

impl FigureKind {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FigureKind::Fig5 => "fig5",
            FigureKind::Fig9 => "fig9",
            FigureKind::Fig13 => "fig13",
            FigureKind::Timeline => "timeline",
            FigureKind::Coverage => "coverage",
            FigureKind::Fig11 => "fig11",
            FigureKind::Fig4 => "fig4",
            FigureKind::Fig18 => "fig18",
        }
    }

    /// Whether the figure is drawn from the runs' tactile clouds
    /// ([`super::cloud_figures`]) rather than from their step tables.
    pub fn from_clouds(self) -> bool {
        matches!(
            self,
            FigureKind::Coverage | FigureKind::Fig11 | FigureKind::Fig4
        )
    }
}

impl FromStr for FigureKind {
    type Err = PlotError;
    fn from_str(s: &str) -> PlotResult<Self> {
        match s {
            "fig5" => Ok(FigureKind::Fig5),
            "fig9" => Ok(FigureKind::Fig9),
            "fig13" => Ok(FigureKind::Fig13),
            "timeline" => Ok(FigureKind::Timeline),
            "coverage" => Ok(FigureKind::Coverage),
            "fig11" => Ok(FigureKind::Fig11),
            "fig4" => Ok(FigureKind::Fig4),
            "fig18" => Ok(FigureKind::Fig18),
            _ => Err(PlotError::UnknownFigure(s.to_string())),
        }
    }
}

/// Controllers compared by `fig9`, in the paper's order.
const METHODS: [&str; 3] = ["active", "low-compliance", "high-compliance"];

/// Reads run logs. A damaged log (truncated, corrupt) keeps its steps up to the damage,
/// which is left in [`RunSteps::damage`] for the caller to report; a log that cannot be
/// opened is [`PlotError::Read`].
pub fn load_runs(paths: &[PathBuf]) -> PlotResult<Vec<RunSteps>> {
    // One log per core at a time; the order of the runs is the order of `paths`.
    crate::par::map_ordered(paths, crate::par::default_jobs(), |p| {
        RunSteps::load(p).map_err(|source| PlotError::Read {
            path: p.clone(),
            source,
        })
    })
    .into_iter()
    .collect()
}

/// Builds `kind` from runs (for the cloud figures, see [`build_from_clouds`]: their runs'
/// step tables are not what they are drawn from, so this reads their logs again).
pub fn build(kind: FigureKind, runs: &[RunSteps]) -> PlotResult<Figure> {
    match kind {
        FigureKind::Fig5 => fig5(runs),
        FigureKind::Fig9 => fig9(runs),
        FigureKind::Fig13 => fig13(runs),
        FigureKind::Timeline => timeline(runs),
        FigureKind::Fig18 => super::fig18::fig18(runs),
        FigureKind::Coverage | FigureKind::Fig11 | FigureKind::Fig4 => {
            let paths: Vec<PathBuf> = runs.iter().map(|r| r.path.clone()).collect();
            build_from_clouds(kind, &load_clouds(&paths)?)
        }
    }
}

/// Builds a cloud figure (`coverage`, `fig11`, `fig4`) from the runs' tactile clouds;
/// a step figure is [`PlotError::UnknownFigure`] here.
pub fn build_from_clouds(
    kind: FigureKind,
    clouds: &[crate::recon::LogCloud],
) -> PlotResult<Figure> {
    match kind {
        FigureKind::Coverage => cloud_figures::coverage_figure(clouds),
        FigureKind::Fig11 => cloud_figures::fig11(clouds),
        FigureKind::Fig4 => cloud_figures::fig4(clouds),
        _ => Err(PlotError::UnknownFigure(format!(
            "{} (not a cloud figure)",
            kind.name()
        ))),
    }
}

/// Reads the logs at `paths`, builds `kind` and saves it to `out` (format from the
/// extension, checked before any log is read). Returns the damage of damaged logs, whose
/// steps up to the damage were used.
pub fn make_figure(kind: FigureKind, paths: &[PathBuf], out: &Path) -> PlotResult<Vec<LogError>> {
    ImageFormat::from_path(out)?;
    if paths.is_empty() {
        return Err(PlotError::NoRuns {
            figure: kind.name(),
        });
    }
    if kind.from_clouds() {
        let mut clouds = load_clouds(paths)?;
        build_from_clouds(kind, &clouds)?.save(out)?;
        return Ok(cloud_damage(&mut clouds));
    }
    let mut runs = load_runs(paths)?;
    build(kind, &runs)?.save(out)?;
    Ok(runs.iter_mut().filter_map(|r| r.damage.take()).collect())
}

fn check_runs(
    figure: &'static str,
    runs: &[RunSteps],
    scenario: Option<&'static str>,
) -> PlotResult<()> {
    if runs.is_empty() {
        return Err(PlotError::NoRuns { figure });
    }
    for r in runs {
        if let Some(expected) = scenario {
            if r.header.scenario != expected {
                return Err(PlotError::WrongScenario {
                    figure,
                    path: r.path.clone(),
                    expected,
                    found: r.header.scenario.clone(),
                });
            }
        }
        if r.table.is_empty() {
            return Err(PlotError::NoContacts {
                path: r.path.clone(),
                detail: "no step".to_string(),
            });
        }
        if r.table.steps_in_contact() == 0 {
            return Err(PlotError::NoContacts {
                path: r.path.clone(),
                detail: format!("no contact in its {} steps", r.table.len()),
            });
        }
    }
    Ok(())
}

/// The desired contact force of the runs (see the [module documentation](self)).
pub fn desired_force(runs: &[RunSteps]) -> f64 {
    let forces: Vec<Option<f64>> = runs
        .iter()
        .map(|r| {
            let table: toml::Table = r.header.options_toml.parse().ok()?;
            let v = table.get("control")?.get("contact_force")?;
            v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
        })
        .collect();
    match forces.first() {
        Some(Some(f)) if f.is_finite() && forces.iter().all(|g| *g == Some(*f)) => *f,
        _ => PAPER_DESIRED_FORCE_N,
    }
}

fn reference(force: f64) -> Option<ReferenceLine> {
    Some(ReferenceLine {
        value: force,
        label: format!("desired force {} N", trim_float(force)),
    })
}

fn trim_float(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn box_of<'a>(
    tables: impl IntoIterator<Item = &'a StepTable>,
    col: StepColumn,
) -> Option<BoxStats> {
    BoxStats::of(&pooled_values(tables, col))
}

/// Axis description of a column.
fn y_desc(col: StepColumn) -> &'static str {
    match col {
        StepColumn::Contacts => "contacts per step",
        StepColumn::DesiredContacts => "desired contacts per step",
        StepColumn::UndesiredContacts => "undesired contacts per step",
        StepColumn::MaxForce => "maximum contact force (N)",
        StepColumn::AvgForce => "average contact force (N)",
        StepColumn::UndesiredForceMax => "maximum undesired contact force (N)",
    }
}

/// A sort key of [`natural_key`].
type NaturalKey = Vec<(String, u64)>;

/// Sort key putting `cup2` before `cup10`: text and numbers compared piecewise.
fn natural_key(s: &str) -> NaturalKey {
    let mut key = Vec::new();
    let mut text = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut n = c.to_digit(10).map_or(0, u64::from);
            while let Some(d) = chars.peek().and_then(|d| d.to_digit(10)) {
                n = n.saturating_mul(10).saturating_add(u64::from(d));
                chars.next();
            }
            key.push((std::mem::take(&mut text), n));
        } else {
            text.push(c);
        }
    }
    key.push((text, 0));
    key
}

/// Labels of runs: `seed N`, or the file name where seeds repeat.
fn run_labels(runs: &[RunSteps]) -> Vec<String> {
    let seeds: BTreeSet<u64> = runs.iter().map(|r| r.header.seed).collect();
    runs.iter()
        .map(|r| {
            if seeds.len() == runs.len() {
                format!("seed {}", r.header.seed)
            } else {
                r.path.file_stem().map_or_else(
                    || r.path.display().to_string(),
                    |s| s.to_string_lossy().into_owned(),
                )
            }
        })
        .collect()
}

/// The three-panel layout of Figures 5 and 13: contacts, maximum and average force.
fn contacts_and_forces(panel: impl Fn(StepColumn, &str) -> Panel) -> Figure {
    Figure {
        size: (1800, 600),
        rows: 1,
        cols: 3,
        panels: vec![
            panel(StepColumn::Contacts, "Number of contacts"),
            panel(StepColumn::MaxForce, "Maximum contact force"),
            panel(StepColumn::AvgForce, "Average contact force"),
        ],
    }
}

/// Figure 5: contacts, maximum and average force over the steps of Exp 1 runs, one box per
/// run and, for several runs, one for all of them.
pub fn fig5(runs: &[RunSteps]) -> PlotResult<Figure> {
    check_runs("fig5", runs, Some("exp1"))?;
    let force = desired_force(runs);
    let labels = run_labels(runs);
    let panel = |col: StepColumn, title: &str| {
        let mut groups: Vec<BoxGroup> = runs
            .iter()
            .zip(&labels)
            .map(|(r, label)| BoxGroup {
                label: label.clone(),
                boxes: vec![box_of([&r.table], col)],
            })
            .collect();
        if runs.len() > 1 {
            groups.push(BoxGroup {
                label: "all runs".to_string(),
                boxes: vec![box_of(runs.iter().map(|r| &r.table), col)],
            });
        }
        Panel::Box(BoxPlotChart {
            title: title.to_string(),
            x_desc: "Exp 1 run".to_string(),
            y_desc: y_desc(col).to_string(),
            series: vec![String::new()],
            groups,
            reference: col.is_force().then(|| reference(force)).flatten(),
            counts: !col.is_force(),
        })
    };
    Ok(contacts_and_forces(panel))
}

/// Box panels with one group per `group` value (natural order) and one series per
/// `series` value (in `series_order`).
#[allow(clippy::too_many_arguments)]
fn grouped_panel(
    runs: &[RunSteps],
    group: impl Fn(&RunSteps) -> String,
    series_order: &[String],
    series_names: &[String],
    series: impl Fn(&RunSteps) -> String,
    col: StepColumn,
    title: &str,
    x_desc: &str,
    reference: Option<ReferenceLine>,
) -> Panel {
    let mut by_group: BTreeMap<NaturalKey, (String, Vec<&RunSteps>)> = BTreeMap::new();
    for r in runs {
        let g = group(r);
        by_group
            .entry(natural_key(&g))
            .or_insert_with(|| (g, Vec::new()))
            .1
            .push(r);
    }
    let groups = by_group
        .into_values()
        .map(|(label, members)| BoxGroup {
            label,
            boxes: series_order
                .iter()
                .map(|s| {
                    box_of(
                        members.iter().filter(|r| series(r) == *s).map(|r| &r.table),
                        col,
                    )
                })
                .collect(),
        })
        .collect();
    Panel::Box(BoxPlotChart {
        title: title.to_string(),
        x_desc: x_desc.to_string(),
        y_desc: y_desc(col).to_string(),
        series: series_names.to_vec(),
        groups,
        reference,
        counts: !col.is_force(),
    })
}

/// Figure 9: simultaneous contacts and maximum contact force per cup and method (Exp 2).
pub fn fig9(runs: &[RunSteps]) -> PlotResult<Figure> {
    const FIG: &str = "fig9";
    check_runs(FIG, runs, Some("exp2"))?;
    for r in runs {
        if method_name(&r.header.controller).is_none() {
            return Err(PlotError::UnknownController {
                figure: FIG,
                path: r.path.clone(),
                expected: METHODS.join(", "),
                found: r.header.controller.clone(),
            });
        }
    }
    let present: BTreeSet<&str> = runs.iter().map(|r| r.header.controller.as_str()).collect();
    if present.len() < 2 {
        return Err(PlotError::TooFewGroups {
            figure: FIG,
            what: "several controllers",
            found: format!("'{}' alone", present.into_iter().next().unwrap_or_default()),
        });
    }
    let order: Vec<String> = METHODS
        .iter()
        .filter(|m| present.contains(**m))
        .map(|m| m.to_string())
        .collect();
    let names: Vec<String> = order
        .iter()
        .filter_map(|m| method_name(m))
        .map(str::to_string)
        .collect();
    let panel = |col, title: &str| {
        grouped_panel(
            runs,
            |r| r.header.object.clone(),
            &order,
            &names,
            |r| r.header.controller.clone(),
            col,
            title,
            "cup",
            None,
        )
    };
    Ok(Figure {
        size: (1600, 650),
        rows: 1,
        cols: 2,
        panels: vec![
            panel(StepColumn::Contacts, "(a) Simultaneous contacts"),
            panel(StepColumn::MaxForce, "(b) Maximum contact force"),
        ],
    })
}

/// Figure 13: contacts, maximum and average force per object and hand (Exp 3).
pub fn fig13(runs: &[RunSteps]) -> PlotResult<Figure> {
    check_runs("fig13", runs, Some("exp3"))?;
    let force = desired_force(runs);
    let mut hands: Vec<String> = runs
        .iter()
        .map(|r| r.header.hand.clone())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    hands.sort_by_key(|h| natural_key(h));
    let panel = |col: StepColumn, title: &str| {
        grouped_panel(
            runs,
            |r| r.header.object.clone(),
            &hands,
            &hands,
            |r| r.header.hand.clone(),
            col,
            title,
            "object",
            col.is_force().then(|| reference(force)).flatten(),
        )
    };
    Ok(contacts_and_forces(panel))
}

/// Contacts and forces over time for one run.
pub fn timeline(runs: &[RunSteps]) -> PlotResult<Figure> {
    const FIG: &str = "timeline";
    if runs.len() > 1 {
        return Err(PlotError::RunCount {
            figure: FIG,
            expected: 1,
            got: runs.len(),
        });
    }
    check_runs(FIG, runs, None)?;
    let r = &runs[0];
    let t = &r.table;
    let h = &r.header;
    let counts = |v: &[u32]| v.iter().map(|&c| Some(f64::from(c))).collect();
    let subject = format!(
        "{} / {} / {} / {} seed {}",
        h.scenario, h.controller, h.hand, h.object, h.seed
    );
    let contacts = TimelineChart {
        title: format!("Contacts: {subject}"),
        y_desc: "contacts".to_string(),
        t: t.t.clone(),
        series: vec![
            TimeSeries::new("all", counts(&t.contacts)),
            TimeSeries::new("desired (C∩D)", counts(&t.desired_contacts)),
            TimeSeries::new("undesired (C\\D)", counts(&t.undesired_contacts)),
        ],
        reference: None,
        counts: true,
        legend_left: false,
    };
    let forces = TimelineChart {
        title: "Contact forces".to_string(),
        y_desc: "contact force (N)".to_string(),
        t: t.t.clone(),
        series: vec![
            TimeSeries::new("maximum", t.max_force.clone()),
            TimeSeries::new("average", t.avg_force.clone()),
            TimeSeries::new("maximum undesired", t.undesired_force_max.clone()),
        ],
        reference: reference(desired_force(runs)),
        counts: false,
        legend_left: false,
    };
    Ok(Figure {
        size: (1500, 1000),
        rows: 2,
        cols: 1,
        panels: vec![Panel::Timeline(contacts), Panel::Timeline(forces)],
    })
}
