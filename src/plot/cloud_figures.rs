//! Figures of the tactile point cloud, built from [`crate::recon`] (the cloud of a log in
//! the object's frame, and coverage of the ground truth) rather than from the step table:
//!
//! | figure     | runs                         | panels                                                     |
//! |------------|------------------------------|------------------------------------------------------------|
//! | `coverage` | any number, built-in objects | coverage (5 mm) over time: per group of runs that differ only by seed (scenario, object, controller, hand, exploration strategy), its mean in the group's colour and its runs faint behind it; the legend names the groups by what differs between them |
//! | `fig11`    | exactly one                  | the cloud from the top (x–y), the front (x–z) and the side (y–z), coloured by height z |
//! | `fig4`     | exactly one                  | the growing cloud at ¼, ½, ¾ and all of the run, front view (x–z), coloured by y |
//!
//! Coverage is sampled at [`COVERAGE_TIMES`] evenly spaced times from 0 to the last
//! contact of the longest run; a run contributes to its group's mean up to its own last
//! step (after that its coverage no longer changes and is carried).
use std::collections::BTreeMap;
use std::path::PathBuf;

use super::error::{PlotError, PlotResult};
use super::figure::{Figure, Panel};
use super::scatter::ScatterChart;
use super::timeline::{TimeSeries, TimelineChart};
use crate::log::LogError;
use crate::recon::{
    cloud_from_log, coverage_over_time, truth_for, CoverageOptions, LogCloud, PointCloud,
};

/// Sample times of the `coverage` figure.
pub const COVERAGE_TIMES: usize = 200;

/// Reads the clouds of run logs (see [`cloud_from_log`]).
pub fn load_clouds(paths: &[PathBuf]) -> PlotResult<Vec<LogCloud>> {
    paths
        .iter()
        .map(|p| cloud_from_log(p).map_err(|source| PlotError::Cloud { source }))
        .collect()
}

/// The damage of damaged logs among `clouds` (whose contacts before it were used).
pub fn cloud_damage(clouds: &mut [LogCloud]) -> Vec<LogError> {
    clouds.iter_mut().filter_map(|c| c.damage.take()).collect()
}

fn one_run<'a>(figure: &'static str, clouds: &'a [LogCloud]) -> PlotResult<&'a LogCloud> {
    match clouds {
        [one] => Ok(one),
        [] => Err(PlotError::NoRuns { figure }),
        _ => Err(PlotError::RunCount {
            figure,
            expected: 1,
            got: clouds.len(),
        }),
    }
}

fn subject(c: &LogCloud) -> String {
    let h = &c.header;
    format!("{} {} seed {}", h.scenario, h.object, h.seed)
}

/// The exploration strategy of a run (`waypoints` for logs whose options do not parse or
/// predate the choice).
fn strategy_of(c: &LogCloud) -> &'static str {
    crate::scenario::RunConfig::from_log_toml(&c.header.options_toml)
        .map_or("waypoints", |cfg| cfg.exploration.strategy.name())
}

/// Coverage over time per run, and the mean per group.
pub fn coverage_figure(clouds: &[LogCloud]) -> PlotResult<Figure> {
    const FIG: &str = "coverage";
    if clouds.is_empty() {
        return Err(PlotError::NoRuns { figure: FIG });
    }
    let t_end = clouds
        .iter()
        .filter_map(|c| c.cloud.times.as_ref()?.last().copied())
        .fold(0.0, f64::max);
    let t: Vec<f64> = (0..COVERAGE_TIMES)
        .map(|i| t_end * i as f64 / (COVERAGE_TIMES - 1) as f64)
        .collect();
    let opts = CoverageOptions::default();
    let mut runs = Vec::new();
    for c in clouds {
        let truth = truth_for(&c.header, c.frame, None)
            .map_err(|e| PlotError::Recon {
                path: c.path.clone(),
                detail: e.to_string(),
            })?
            .ok_or_else(|| PlotError::Recon {
                path: c.path.clone(),
                detail: format!("object '{}' is not a built-in object", c.header.object),
            })?;
        let times = c.cloud.times.clone().unwrap_or_default();
        let cov =
            coverage_over_time(&truth.mesh, &c.cloud.points, &times, &t, &opts).map_err(|e| {
                PlotError::Recon {
                    path: c.path.clone(),
                    detail: e.to_string(),
                }
            })?;
        runs.push(cov);
    }
    // Groups of runs that differ only by seed. A group is named by what differs between
    // groups (the experiment, object, controller, hand or strategy), and drawn as its
    // mean in its own colour with its runs faint behind it in the same colour; the
    // legend lists the groups only.
    let strategies: Vec<&str> = clouds.iter().map(strategy_of).collect();
    let keys: Vec<[String; 5]> = clouds
        .iter()
        .zip(&strategies)
        .map(|(c, s)| {
            let h = &c.header;
            [
                h.scenario.clone(),
                h.object.clone(),
                h.controller.clone(),
                h.hand.clone(),
                format!("{s} strategy"),
            ]
        })
        .collect();
    let mut groups: BTreeMap<&[String; 5], Vec<usize>> = BTreeMap::new();
    for (i, k) in keys.iter().enumerate() {
        groups.entry(k).or_default().push(i);
    }
    let varying: Vec<usize> = (0..5)
        .filter(|&f| keys.iter().any(|k| k[f] != keys[0][f]))
        .collect();
    let mut series: Vec<TimeSeries> = Vec::new();
    for (colour, (key, members)) in groups.iter().enumerate() {
        let what: Vec<&str> = varying.iter().map(|&f| key[f].as_str()).collect();
        let seeds: Vec<String> = members
            .iter()
            .map(|&i| clouds[i].header.seed.to_string())
            .collect();
        let runs_of = match members.len() {
            1 => format!("seed {}", seeds[0]),
            2..=4 => format!("mean of seeds {}", seeds.join(", ")),
            n => format!("mean of {n} seeds"),
        };
        let name = if what.is_empty() {
            runs_of
        } else {
            format!("{} ({runs_of})", what.join(", "))
        };
        if members.len() > 1 {
            for &i in members {
                series.push(TimeSeries {
                    name: String::new(),
                    values: runs[i].iter().map(|&v| Some(v)).collect(),
                    colour: Some(colour),
                    faint: true,
                });
            }
        }
        let mean = (0..t.len())
            .map(|k| Some(members.iter().map(|&i| runs[i][k]).sum::<f64>() / members.len() as f64))
            .collect();
        series.push(TimeSeries {
            name,
            values: mean,
            colour: Some(colour),
            faint: false,
        });
    }
    Ok(Figure {
        size: (1400, 800),
        rows: 1,
        cols: 1,
        panels: vec![Panel::Timeline(TimelineChart {
            title: format!(
                "Coverage of the ground truth within {} mm",
                opts.distance * 1e3
            ),
            y_desc: "coverage (fraction of area)".to_string(),
            t,
            series,
            reference: None,
            counts: false,
            legend_left: true,
        })],
    })
}

/// Equal-scale square ranges around the cloud's bounds on axes `a`, `b` (mm).
fn square_ranges(
    cloud: &PointCloud,
    a: usize,
    b: usize,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (lo, hi) = cloud.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
    let half = ((hi[a] - lo[a]).max(hi[b] - lo[b]) * 0.55 * 1e3).max(1.0);
    let mid = |k: usize| 0.5 * (lo[k] + hi[k]) * 1e3;
    (mid(a) - half..mid(a) + half, mid(b) - half..mid(b) + half)
}

const AXES: [&str; 3] = ["x (mm)", "y (mm)", "z (mm)"];

/// A view of `cloud` on axes `a` (right), `b` (up), coloured by axis `colour`, seen from
/// the positive side of the third axis (points drawn far to near). `full` sets the ranges
/// and the colour scale, so that snapshots of a growing cloud share them.
fn view(
    title: String,
    cloud: &PointCloud,
    full: &PointCloud,
    a: usize,
    b: usize,
    colour: usize,
) -> ScatterChart {
    let depth = 3 - a - b;
    let mut order: Vec<usize> = (0..cloud.len()).collect();
    order.sort_by(|&i, &j| cloud.points[i][depth].total_cmp(&cloud.points[j][depth]));
    let (lo, hi) = full.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
    let (x_range, y_range) = square_ranges(full, a, b);
    ScatterChart {
        title,
        x_desc: AXES[a].to_string(),
        y_desc: AXES[b].to_string(),
        points: order
            .iter()
            .map(|&i| (cloud.points[i][a] * 1e3, cloud.points[i][b] * 1e3))
            .collect(),
        values: order.iter().map(|&i| cloud.points[i][colour]).collect(),
        value_range: (lo[colour], hi[colour]),
        x_range,
        y_range,
    }
}

fn frame_name(c: &LogCloud) -> &'static str {
    c.frame.name()
}

/// Figure 11: one run's cloud from three views, coloured by height.
pub fn fig11(clouds: &[LogCloud]) -> PlotResult<Figure> {
    let c = one_run("fig11", clouds)?;
    let s = subject(c);
    let f = frame_name(c);
    let cl = &c.cloud;
    Ok(Figure {
        size: (1800, 640),
        rows: 1,
        cols: 3,
        panels: vec![
            Panel::Scatter(view(format!("Top (x-y): {s}"), cl, cl, 0, 1, 2)),
            Panel::Scatter(view(
                format!("Front (x-z): {} points, {f} frame", cl.len()),
                cl,
                cl,
                0,
                2,
                2,
            )),
            Panel::Scatter(view("Side (y-z), colour: z".to_string(), cl, cl, 1, 2, 2)),
        ],
    })
}

/// Figure 4: one run's cloud as it grows, at ¼, ½, ¾ and all of its duration.
pub fn fig4(clouds: &[LogCloud]) -> PlotResult<Figure> {
    let c = one_run("fig4", clouds)?;
    let cl = &c.cloud;
    let t_end = cl
        .times
        .as_ref()
        .and_then(|t| t.last().copied())
        .unwrap_or(0.0);
    let panels = (1..=4)
        .map(|k| {
            let t = t_end * k as f64 / 4.0;
            let part = cl.up_to(t);
            Panel::Scatter(view(
                format!("t = {t:.1} s: {} points (front x-z, colour: y)", part.len()),
                &part,
                cl,
                0,
                2,
                1,
            ))
        })
        .collect();
    Ok(Figure {
        size: (1600, 1400),
        rows: 2,
        cols: 2,
        panels,
    })
}
