//! [`diff_logs`]: two runs compared channel by channel, field by field and by their summary
//! figures (`palpate diff`).
use std::collections::BTreeSet;
use std::path::Path;

use serde::Serialize;

use super::open_loop::OptionChange;
use super::ReplayError;
use crate::log::{LogReader, StepFrame};
use crate::metrics::SummaryBuilder;
use crate::scenario::RunConfig;

/// Messages per channel in both logs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelCount {
    /// Topic.
    pub topic: String,
    /// Messages in the first log.
    pub a: u64,
    /// Messages in the second log.
    pub b: u64,
}

/// How one step field differs over the steps both logs have.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldDiff {
    /// Field of the step record (`q`, `tau`, `contacts`, ...).
    pub field: String,
    /// Steps where it is not bit-identical.
    pub steps_differing: u64,
    /// Largest absolute difference (for `contacts`: of the contact count; for `phase`: 1
    /// when the names differ).
    pub max_abs: f64,
    /// First step where it differs.
    pub first_step: Option<u64>,
}

/// A summary figure of both runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryDelta {
    /// Figure name (`contacts_mean`, `max_force_mean_n`, ...).
    pub figure: String,
    /// First log.
    pub a: f64,
    /// Second log.
    pub b: f64,
    /// b − a.
    pub delta: f64,
}

/// The comparison of two logs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiffReport {
    /// First log.
    pub a: String,
    /// Second log.
    pub b: String,
    /// Whether both logs have the same steps, bit for bit (the header's options and the
    /// footer's wall time aside).
    pub identical_steps: bool,
    /// Steps in each log.
    pub steps: [u64; 2],
    /// Header fields that differ (`seed`, `scenario`, `model_xml`, ...).
    pub header_fields: Vec<String>,
    /// Options that differ.
    pub options: Vec<OptionChange>,
    /// Messages per channel, sorted by topic.
    pub channels: Vec<ChannelCount>,
    /// Step fields, in record order.
    pub fields: Vec<FieldDiff>,
    /// Summary figures.
    pub summary: Vec<SummaryDelta>,
    /// Why reading stopped early, per log (damaged logs).
    pub damage: Vec<String>,
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

fn vec_diff(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() {
        return Some(f64::INFINITY);
    }
    let mut differs = false;
    let mut max: f64 = 0.0;
    for (&x, &y) in a.iter().zip(b) {
        if !same(x, y) {
            differs = true;
            let d = (x - y).abs();
            max = max.max(if d.is_finite() { d } else { f64::INFINITY });
        }
    }
    differs.then_some(max)
}

/// The step fields compared, in record order, and how to compare each.
fn field_diffs(a: &StepFrame, b: &StepFrame) -> [(&'static str, Option<f64>); 16] {
    let contacts = {
        let pos = |f: &StepFrame| -> Vec<f64> {
            f.contacts
                .iter()
                .flat_map(|c| {
                    [
                        c.link as f64,
                        c.pos[0],
                        c.pos[1],
                        c.pos[2],
                        c.normal[0],
                        c.normal[1],
                        c.normal[2],
                        c.force,
                    ]
                })
                .collect()
        };
        if a.contacts.len() != b.contacts.len() {
            Some((a.contacts.len() as f64 - b.contacts.len() as f64).abs())
        } else {
            vec_diff(&pos(a), &pos(b))
        }
    };
    // A derived quantity is compared where both logs have it (a log may carry them on
    // some steps only, `log.derived_every`).
    let derived = |x: &[f64], y: &[f64]| {
        if a.has_derived() != b.has_derived() {
            None
        } else {
            vec_diff(x, y)
        }
    };
    let sets = |x: &StepFrame| {
        (
            x.c_and_d.clone(),
            x.c_minus_d.clone(),
            x.d_minus_c.clone(),
            x.k.clone(),
        )
    };
    [
        ("t", vec_diff(&[a.t], &[b.t])),
        ("q", vec_diff(&a.q, &b.q)),
        ("qd", vec_diff(&a.qd, &b.qd)),
        ("tau", vec_diff(&a.tau, &b.tau)),
        ("tau_c", derived(&a.tau_c, &b.tau_c)),
        ("tau_d", derived(&a.tau_d, &b.tau_d)),
        ("tau_r", derived(&a.tau_r, &b.tau_r)),
        ("tau_e", derived(&a.tau_e, &b.tau_e)),
        ("tau_null", derived(&a.tau_null, &b.tau_null)),
        ("tau_limits", derived(&a.tau_limits, &b.tau_limits)),
        ("tau_bias", derived(&a.tau_bias, &b.tau_bias)),
        ("contacts", contacts),
        ("sets", (sets(a) != sets(b)).then_some(1.0)),
        ("ee_pos", vec_diff(&a.ee_pos, &b.ee_pos)),
        ("object_pos", vec_diff(&a.object_pos, &b.object_pos)),
        (
            "phase",
            (a.phase != b.phase || a.waypoint != b.waypoint).then_some(1.0),
        ),
    ]
}

/// Compares the logs at `a` and `b`, streaming both.
pub fn diff_logs(a: &Path, b: &Path) -> Result<DiffReport, ReplayError> {
    let mut ra = LogReader::open(a)?;
    let mut rb = LogReader::open(b)?;
    let (ha, hb) = (ra.header().clone(), rb.header().clone());
    let mut header_fields = Vec::new();
    {
        let mut check = |name: &str, differs: bool| {
            if differs {
                header_fields.push(name.to_string());
            }
        };
        check("program", ha.program != hb.program);
        check("version", ha.version != hb.version);
        check("scenario", ha.scenario != hb.scenario);
        check("controller", ha.controller != hb.controller);
        check("hand", ha.hand != hb.hand);
        check("object", ha.object != hb.object);
        check("seed", ha.seed != hb.seed);
        check("dt", !same(ha.dt, hb.dt));
        check("duration", !same(ha.duration, hb.duration));
        check("options_toml", ha.options_toml != hb.options_toml);
        check("robot_json", ha.robot_json != hb.robot_json);
        check("model_xml", ha.model_xml != hb.model_xml);
        check("task_json", ha.task_json != hb.task_json);
    }
    let options = match (
        RunConfig::from_log_toml(&ha.options_toml),
        RunConfig::from_log_toml(&hb.options_toml),
    ) {
        (Ok(ca), Ok(cb)) => ca
            .differences(&cb)
            .into_iter()
            .map(|(key, logged, replayed)| OptionChange {
                key,
                logged,
                replayed,
            })
            .collect(),
        _ => Vec::new(),
    };

    let names = field_diffs(&StepFrame::default(), &StepFrame::default()).map(|(n, _)| n);
    let mut fields: Vec<FieldDiff> = names
        .iter()
        .map(|n| FieldDiff {
            field: n.to_string(),
            steps_differing: 0,
            max_abs: 0.0,
            first_step: None,
        })
        .collect();
    let (mut sa, mut sb) = (SummaryBuilder::new(), SummaryBuilder::new());
    let mut damage = Vec::new();
    let mut steps = [0u64; 2];
    loop {
        let fa = next(&mut ra, &mut damage);
        let fb = next(&mut rb, &mut damage);
        if let Some(f) = &fa {
            sa.push(f);
            steps[0] += 1;
        }
        if let Some(f) = &fb {
            sb.push(f);
            steps[1] += 1;
        }
        match (&fa, &fb) {
            (Some(x), Some(y)) => {
                for (fd, (_, d)) in fields.iter_mut().zip(field_diffs(x, y)) {
                    if let Some(d) = d {
                        fd.steps_differing += 1;
                        fd.max_abs = fd.max_abs.max(d);
                        fd.first_step.get_or_insert(x.step);
                    }
                }
            }
            (None, None) => break,
            _ => {}
        }
    }
    let topics: BTreeSet<&String> = ra
        .topic_counts()
        .keys()
        .chain(rb.topic_counts().keys())
        .collect();
    let channels = topics
        .into_iter()
        .map(|t| ChannelCount {
            topic: t.clone(),
            a: ra.topic_counts().get(t).copied().unwrap_or(0),
            b: rb.topic_counts().get(t).copied().unwrap_or(0),
        })
        .collect();
    let (xa, xb) = (sa.finish(&ha, None, false), sb.finish(&hb, None, false));
    let delta = |figure: &str, a: f64, b: f64| SummaryDelta {
        figure: figure.to_string(),
        a,
        b,
        delta: b - a,
    };
    let summary = vec![
        delta("contacts_mean", xa.contacts.mean, xb.contacts.mean),
        delta("contacts_max", xa.contacts.max, xb.contacts.max),
        delta("max_force_mean_n", xa.max_force_n.mean, xb.max_force_n.mean),
        delta("max_force_max_n", xa.max_force_n.max, xb.max_force_n.max),
        delta("avg_force_mean_n", xa.avg_force_n.mean, xb.avg_force_n.mean),
        delta(
            "steps_in_contact",
            xa.steps_in_contact as f64,
            xb.steps_in_contact as f64,
        ),
    ];
    Ok(DiffReport {
        a: a.display().to_string(),
        b: b.display().to_string(),
        identical_steps: steps[0] == steps[1] && fields.iter().all(|f| f.steps_differing == 0),
        steps,
        header_fields,
        options,
        channels,
        fields,
        summary,
        damage,
    })
}

fn next<R: std::io::Read>(r: &mut LogReader<R>, damage: &mut Vec<String>) -> Option<StepFrame> {
    match r.next_step()? {
        Ok(f) => Some(f),
        Err(e) => {
            damage.push(crate::error_chain::error_chain(&e));
            None
        }
    }
}
