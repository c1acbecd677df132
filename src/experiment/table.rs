//! The results table of an experiment in the paper's Table 3 layout: per object, controller
//! and hand, mean ± std over all time steps of all seeds of the contacts per step and the
//! maximum and average contact force per step; written as CSV, Markdown and JSON. A swept
//! grid has one row per point of the sweep too, named by its settings.
use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{GridRun, RunOutcome};

/// Mean and standard deviation pooled over the time steps of several runs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PooledStats {
    /// Pooled mean.
    pub mean: f64,
    /// Pooled (population) standard deviation.
    pub std: f64,
    /// Number of samples (steps).
    pub n: u64,
}

impl PooledStats {
    /// Pools per-run (n, mean, std) triples exactly: the mean and variance of the union.
    pub fn pool(parts: &[(u64, f64, f64)]) -> Self {
        let n: u64 = parts.iter().map(|p| p.0).sum();
        if n == 0 {
            return Self::default();
        }
        let nf = n as f64;
        let mean = parts.iter().map(|&(k, m, _)| k as f64 * m).sum::<f64>() / nf;
        let second = parts
            .iter()
            .map(|&(k, m, s)| k as f64 * (s * s + m * m))
            .sum::<f64>()
            / nf;
        Self {
            mean,
            std: (second - mean * mean).max(0.0).sqrt(),
            n,
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupRow {
    /// Object.
    pub object: String,
    /// Hand controller.
    pub controller: String,
    /// Hand variant.
    pub hand: String,
    /// The sweep's settings of the row (`control.contact_force` → `0.8`); empty (and left
    /// out of the JSON) without sweep.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sweep: BTreeMap<String, String>,
    /// Runs that contributed.
    pub runs: usize,
    /// Runs that failed.
    pub failed: usize,
    /// Contacts per step.
    pub contacts: PooledStats,
    /// Maximum contact force per step (N), steps with a contact.
    pub max_force_n: PooledStats,
    /// Average contact force per step (N), steps with a contact.
    pub avg_force_n: PooledStats,
    /// Contacts per step from each run's first contact to its last (the runs' contact
    /// windows pooled; `n` their steps), beside [`Self::contacts`] over every step.
    #[serde(default)]
    pub contacts_window: PooledStats,
    /// The fraction of steps each link is in contact, over all steps of the runs, in the
    /// robot's link order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub link_contact: Vec<crate::metrics::LinkContact>,
    /// Coverage after 10, 25 and 50 s (mean and std over the runs; `n` is the number of
    /// runs): exploration experiments only, left out of the JSON elsewhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<[PooledStats; 3]>,
}

/// Mean and std over the runs of each coverage milestone (`None` when no run has one).
fn pooled_coverage(summaries: &[&crate::metrics::Summary]) -> Option<[PooledStats; 3]> {
    let per_run: Vec<[Option<f64>; 3]> = summaries
        .iter()
        .filter_map(|s| s.coverage.map(|c| c.values()))
        .collect();
    if per_run.is_empty() {
        return None;
    }
    Some(std::array::from_fn(|k| {
        let parts: Vec<(u64, f64, f64)> = per_run
            .iter()
            .filter_map(|v| v[k].map(|x| (1, x, 0.0)))
            .collect();
        PooledStats::pool(&parts)
    }))
}

/// The per-link contact fractions of several runs, weighted by their steps (links by
/// name, in the first run's order; a link only some runs have counts 0 in the others).
fn pooled_links(summaries: &[&crate::metrics::Summary]) -> Vec<crate::metrics::LinkContact> {
    let total: u64 = summaries.iter().map(|s| s.steps).sum();
    let mut names: Vec<&str> = Vec::new();
    for s in summaries {
        for l in &s.link_contact {
            if !names.contains(&l.link.as_str()) {
                names.push(&l.link);
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let steps: f64 = summaries
                .iter()
                .flat_map(|s| {
                    s.link_contact
                        .iter()
                        .filter(|l| l.link == name)
                        .map(|l| l.fraction * s.steps as f64)
                })
                .sum();
            crate::metrics::LinkContact {
                link: name.to_string(),
                fraction: if total > 0 { steps / total as f64 } else { 0.0 },
            }
        })
        .collect()
}

type GroupKey = (String, String, String, Vec<(String, String)>);

fn group_key(r: &GridRun) -> GroupKey {
    (
        r.object.clone(),
        r.method.name().to_string(),
        r.hand.name().to_string(),
        r.sweep.clone(),
    )
}

/// Groups the runs by (object, controller, hand, sweep point), in grid order.
pub fn results_table(runs: &[(GridRun, RunOutcome)]) -> Vec<GroupRow> {
    let mut keys: Vec<GroupKey> = Vec::new();
    for (r, _) in runs {
        let k = group_key(r);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|key| {
            let group: Vec<&RunOutcome> = runs
                .iter()
                .filter(|(r, _)| group_key(r) == key)
                .map(|(_, o)| o)
                .collect();
            let (object, controller, hand, point) = key;
            let summaries: Vec<_> = group
                .iter()
                .filter_map(|o| match o {
                    RunOutcome::Ran(s) | RunOutcome::Skipped(s) => Some(s),
                    RunOutcome::Failed(_) => None,
                })
                .collect();
            let contacts: Vec<_> = summaries
                .iter()
                .map(|s| (s.steps, s.contacts.mean, s.contacts.std))
                .collect();
            let maxf: Vec<_> = summaries
                .iter()
                .map(|s| (s.steps_in_contact, s.max_force_n.mean, s.max_force_n.std))
                .collect();
            let avgf: Vec<_> = summaries
                .iter()
                .map(|s| (s.steps_in_contact, s.avg_force_n.mean, s.avg_force_n.std))
                .collect();
            let window: Vec<_> = summaries
                .iter()
                .filter_map(|s| s.contact_window)
                .map(|w| {
                    let n = w.last_step + 1 - w.first_step;
                    (n, w.contacts.mean, w.contacts.std)
                })
                .collect();
            GroupRow {
                contacts_window: PooledStats::pool(&window),
                link_contact: pooled_links(&summaries),
                object,
                controller,
                hand,
                sweep: super::point_map(&point),
                runs: summaries.len(),
                failed: group.len() - summaries.len(),
                contacts: PooledStats::pool(&contacts),
                max_force_n: PooledStats::pool(&maxf),
                avg_force_n: PooledStats::pool(&avgf),
                coverage: pooled_coverage(&summaries),
            }
        })
        .collect()
}

/// The swept keys of a table's rows, sorted.
pub fn sweep_keys<'a>(rows: impl IntoIterator<Item = &'a BTreeMap<String, String>>) -> Vec<String> {
    let mut keys: Vec<String> = rows.into_iter().flat_map(|m| m.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    keys
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The table as CSV; a swept table has one more column per swept key, at the end.
pub fn to_csv(rows: &[GroupRow]) -> String {
    let keys = sweep_keys(rows.iter().map(|r| &r.sweep));
    let mut s = String::from(
        "object,controller,hand,runs,failed,contacts_mean,contacts_std,max_force_mean_n,max_force_std_n,avg_force_mean_n,avg_force_std_n,contacts_window_mean,contacts_window_std",
    );
    let with_coverage = rows.iter().any(|r| r.coverage.is_some());
    if with_coverage {
        for t in crate::recon::COVERAGE_MILESTONES {
            let _ = write!(s, ",coverage_{t}s_mean,coverage_{t}s_std");
        }
    }
    for k in &keys {
        let _ = write!(s, ",{}", csv_field(k));
    }
    s.push('\n');
    for r in rows {
        let _ = write!(
            s,
            "{},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            r.object,
            r.controller,
            r.hand,
            r.runs,
            r.failed,
            r.contacts.mean,
            r.contacts.std,
            r.max_force_n.mean,
            r.max_force_n.std,
            r.avg_force_n.mean,
            r.avg_force_n.std,
            r.contacts_window.mean,
            r.contacts_window.std
        );
        if with_coverage {
            for c in coverage_cells(r) {
                match c {
                    Some(c) => {
                        let _ = write!(s, ",{:.4},{:.4}", c.mean, c.std);
                    }
                    None => s.push_str(",,"),
                }
            }
        }
        for k in &keys {
            let _ = write!(s, ",{}", csv_field(r.sweep.get(k).map_or("", |v| v)));
        }
        s.push('\n');
    }
    s
}

/// A row's coverage milestones (`None` where no run reached the time).
fn coverage_cells(r: &GroupRow) -> [Option<PooledStats>; 3] {
    r.coverage
        .map_or([None; 3], |c| c.map(|p| (p.n > 0).then_some(p)))
}

/// The table as Markdown, in the layout of the paper's Table 3; a swept table has one
/// more column per swept key, after the hand.
pub fn to_markdown(rows: &[GroupRow]) -> String {
    let keys = sweep_keys(rows.iter().map(|r| &r.sweep));
    let mut s = String::from("| Object | Controller | Hand |");
    for k in &keys {
        let _ = write!(s, " {k} |");
    }
    s.push_str(
        " Runs | Contacts per step | First to last contact | Max force per step (N) | Avg force per step (N) |",
    );
    let with_coverage = rows.iter().any(|r| r.coverage.is_some());
    if with_coverage {
        s.push_str(" Coverage 10 s | Coverage 25 s | Coverage 50 s |");
    }
    s.push_str("\n|---|---|---|");
    for _ in &keys {
        s.push_str("---|");
    }
    s.push_str("---|---|---|---|---|");
    if with_coverage {
        s.push_str("---|---|---|");
    }
    s.push('\n');
    for r in rows {
        let mut swept = String::new();
        for k in &keys {
            let _ = write!(swept, " {} |", r.sweep.get(k).map_or("", |v| v));
        }
        let _ = write!(
            s,
            "| {} | {} | {} |{swept} {}{} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} |",
            r.object,
            r.controller,
            r.hand,
            r.runs,
            if r.failed > 0 {
                format!(" ({} failed)", r.failed)
            } else {
                String::new()
            },
            r.contacts.mean,
            r.contacts.std,
            r.contacts_window.mean,
            r.contacts_window.std,
            r.max_force_n.mean,
            r.max_force_n.std,
            r.avg_force_n.mean,
            r.avg_force_n.std
        );
        if with_coverage {
            for c in coverage_cells(r) {
                match c {
                    Some(c) => {
                        let _ = write!(s, " {:.1} ± {:.1} % |", 100.0 * c.mean, 100.0 * c.std);
                    }
                    None => s.push_str(" – |"),
                }
            }
        }
        s.push('\n');
    }
    s
}
