//! The results of Exp 4 in the layout of the paper's Table 4: per controller, mean ± std
//! over every measured grasp (objects × configurations × seeds) of the number of contacts,
//! the maximum and average contact force (or tactile signal), the GWS volume and ε; plus
//! the same per object, and every measurement as CSV. A swept grid has one column per
//! controller and point of the sweep.
use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::grasp::GraspMeasurement;
use crate::metrics::Running;

/// Mean and population standard deviation of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Samples.
    pub n: usize,
}

impl MeanStd {
    /// Of the finite values of `xs` ([`Running`]'s population statistics).
    pub fn of(xs: impl IntoIterator<Item = f64>) -> Self {
        let mut r = Running::default();
        for x in xs.into_iter().filter(|x| x.is_finite()) {
            r.push(x);
        }
        let s = r.stats();
        Self {
            mean: s.mean,
            std: s.std,
            n: r.count() as usize,
        }
    }
}

/// One column of Table 4: a controller (on one object, or on all).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspRow {
    /// Object, or `all`.
    pub object: String,
    /// Hand controller.
    pub controller: String,
    /// The sweep's settings of the column; empty (and left out of the JSON) without sweep.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sweep: BTreeMap<String, String>,
    /// Grasps measured.
    pub grasps: usize,
    /// Contacts.
    pub contacts: MeanStd,
    /// Maximum contact force (N) or signal, over the grasps with a contact.
    pub max_force: MeanStd,
    /// Average contact force (N) or signal.
    pub avg_force: MeanStd,
    /// GWS volume.
    pub gws_volume: MeanStd,
    /// GWS ε.
    pub gws_epsilon: MeanStd,
    /// Grasps in force closure.
    pub force_closure: usize,
    /// Whether the readings are signals without force units.
    pub signal: bool,
}

fn row(
    object: &str,
    controller: &str,
    sweep: &BTreeMap<String, String>,
    ms: &[&GraspMeasurement],
) -> GraspRow {
    GraspRow {
        object: object.to_string(),
        controller: controller.to_string(),
        sweep: sweep.clone(),
        grasps: ms.len(),
        contacts: MeanStd::of(ms.iter().map(|m| m.contacts as f64)),
        max_force: MeanStd::of(ms.iter().filter_map(|m| m.max_force)),
        avg_force: MeanStd::of(ms.iter().filter_map(|m| m.avg_force)),
        gws_volume: MeanStd::of(ms.iter().map(|m| m.gws_volume)),
        gws_epsilon: MeanStd::of(ms.iter().map(|m| m.gws_epsilon)),
        force_closure: ms.iter().filter(|m| m.force_closure).count(),
        signal: ms.iter().any(|m| m.signal),
    }
}

/// Rows per controller over everything (`object = "all"`, first) then per object and
/// controller, in the order the measurements come (the grid's order).
pub fn grasp_table(ms: &[GraspMeasurement]) -> Vec<GraspRow> {
    grasp_table_swept(ms, &vec![BTreeMap::new(); ms.len()])
}

/// [`grasp_table`] of a swept grid: `points[i]` is the sweep point of `ms[i]`'s run, and
/// each (controller, point) is a column of its own.
pub fn grasp_table_swept(
    ms: &[GraspMeasurement],
    points: &[BTreeMap<String, String>],
) -> Vec<GraspRow> {
    let empty = BTreeMap::new();
    let point = |i: usize| points.get(i).unwrap_or(&empty);
    let mut columns: Vec<(&str, &BTreeMap<String, String>)> = Vec::new();
    let mut objects: Vec<&str> = Vec::new();
    for (i, m) in ms.iter().enumerate() {
        let c = (m.controller.as_str(), point(i));
        if !columns.contains(&c) {
            columns.push(c);
        }
        if !objects.contains(&m.object.as_str()) {
            objects.push(&m.object);
        }
    }
    let select = |c: &(&str, &BTreeMap<String, String>), object: Option<&str>| {
        ms.iter()
            .enumerate()
            .filter(|(i, m)| {
                m.controller == c.0 && point(*i) == c.1 && object.is_none_or(|o| m.object == o)
            })
            .map(|(_, m)| m)
            .collect::<Vec<&GraspMeasurement>>()
    };
    let mut rows = Vec::new();
    for c in &columns {
        rows.push(row("all", c.0, c.1, &select(c, None)));
    }
    for o in &objects {
        for c in &columns {
            let sel = select(c, Some(o));
            if !sel.is_empty() {
                rows.push(row(o, c.0, c.1, &sel));
            }
        }
    }
    rows
}

/// The paper's name of a controller in Table 4.
fn title(controller: &str) -> &str {
    match controller {
        "active" => "Active adaptation",
        "enclose1" => "Enclose1",
        "enclose2" => "Enclose2",
        other => other,
    }
}

fn cell(s: &MeanStd, decimals: usize) -> String {
    if s.n == 0 {
        "–".to_string()
    } else {
        format!("{:.d$} ± {:.d$}", s.mean, s.std, d = decimals)
    }
}

/// Table 4 for one object (`all` for the whole experiment) as Markdown: quantities as
/// rows, controllers as columns.
fn markdown_block(rows: &[&GraspRow], heading: &str) -> String {
    let mut s = format!("| {heading} |");
    for r in rows {
        let _ = write!(s, " {} |", title(&r.controller));
        if !r.sweep.is_empty() {
            let settings: Vec<String> = r.sweep.iter().map(|(k, v)| format!("{k}={v}")).collect();
            s.pop();
            let _ = write!(s, "({}) |", settings.join(", "));
        }
    }
    s.push_str("\n|---|");
    for _ in rows {
        s.push_str("---|");
    }
    s.push('\n');
    let unit = if rows.iter().any(|r| r.signal) {
        ("Max signal", "Average signal")
    } else {
        ("Max force (N)", "Average force (N)")
    };
    // The GWS figures are small in our units (unit normal forces, torques over ρ).
    type Line<'a> = (&'a str, fn(&GraspRow) -> &MeanStd, usize);
    let lines: [Line; 5] = [
        ("Nb. contacts", |r| &r.contacts, 2),
        (unit.0, |r| &r.max_force, 2),
        (unit.1, |r| &r.avg_force, 2),
        ("GWS volume", |r| &r.gws_volume, 4),
        ("GWS ε metric", |r| &r.gws_epsilon, 4),
    ];
    for (name, get, decimals) in lines {
        let _ = write!(s, "| {name} |");
        for r in rows {
            let _ = write!(s, " {} |", cell(get(r), decimals));
        }
        s.push('\n');
    }
    let _ = write!(s, "| Grasps (force closure) |");
    for r in rows {
        let _ = write!(s, " {} ({}) |", r.grasps, r.force_closure);
    }
    s.push('\n');
    s
}

/// The table as Markdown: Table 4 over all objects, then one block per object.
pub fn grasp_markdown(experiment: &str, rows: &[GraspRow]) -> String {
    let heading = match experiment {
        "exp4a" => "Exp 4a: Enclose",
        "exp4b" => "Exp 4b: Perturb.",
        other => other,
    };
    let mut objects: Vec<&str> = Vec::new();
    for r in rows {
        if !objects.contains(&r.object.as_str()) {
            objects.push(&r.object);
        }
    }
    let mut s = String::new();
    for o in objects {
        let block: Vec<&GraspRow> = rows.iter().filter(|r| r.object == o).collect();
        let h = if o == "all" {
            heading.to_string()
        } else {
            format!("{heading} — {o}")
        };
        s.push_str(&markdown_block(&block, &h));
        s.push('\n');
    }
    s
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:.6}"))
}

/// Every measurement as CSV, one row per grasp.
pub fn measurements_csv(ms: &[GraspMeasurement]) -> String {
    measurements_csv_swept(ms, &vec![BTreeMap::new(); ms.len()])
}

/// [`measurements_csv`] of a swept grid (`points[i]` for `ms[i]`): one more column per
/// swept key, at the end.
pub fn measurements_csv_swept(
    ms: &[GraspMeasurement],
    points: &[BTreeMap<String, String>],
) -> String {
    let keys = super::table::sweep_keys(points);
    let mut s = String::from(
        "scenario,object,controller,seed,configuration,phase,t,contacts,max_force,avg_force,gws_volume,gws_epsilon,force_closure,signal,log",
    );
    for k in &keys {
        let _ = write!(s, ",{}", super::table::csv_field(k));
    }
    s.push('\n');
    for (i, m) in ms.iter().enumerate() {
        let _ = write!(
            s,
            "{},{},{},{},{},{},{:.3},{},{},{},{:.6e},{:.6e},{},{},{}",
            m.scenario,
            m.object,
            m.controller,
            m.seed,
            m.configuration,
            m.phase,
            m.t,
            m.contacts,
            opt(m.max_force),
            opt(m.avg_force),
            m.gws_volume,
            m.gws_epsilon,
            m.force_closure,
            m.signal,
            m.path
        );
        for k in &keys {
            let v = points.get(i).and_then(|p| p.get(k)).map_or("", |v| v);
            let _ = write!(s, ",{}", super::table::csv_field(v));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(controller: &str, object: &str, contacts: usize, f: Option<f64>) -> GraspMeasurement {
        GraspMeasurement {
            path: "x.mcap".into(),
            scenario: "exp4a".into(),
            object: object.into(),
            controller: controller.into(),
            seed: 0,
            configuration: "nominal".into(),
            phase: "grasp".into(),
            t: 5.0,
            contacts,
            max_force: f,
            avg_force: f.map(|x| x / 2.0),
            gws_volume: contacts as f64 * 0.01,
            gws_epsilon: 0.1,
            force_closure: contacts >= 4,
            signal: false,
        }
    }

    #[test]
    fn rows_pool_per_controller_then_per_object() {
        let ms = vec![
            m("active", "cylinder", 8, Some(0.6)),
            m("active", "drill", 6, Some(1.0)),
            m("enclose1", "cylinder", 5, Some(0.8)),
            m("enclose1", "drill", 0, None),
        ];
        let rows = grasp_table(&ms);
        assert_eq!(rows.len(), 2 + 4);
        let a = &rows[0];
        assert_eq!(
            (a.object.as_str(), a.controller.as_str()),
            ("all", "active")
        );
        assert_eq!(a.contacts.mean, 7.0);
        assert_eq!(a.contacts.std, 1.0);
        assert!((a.max_force.mean - 0.8).abs() < 1e-12);
        // A grasp without contact counts for the contacts, not for the forces.
        let e = &rows[1];
        assert_eq!(e.contacts.mean, 2.5);
        assert_eq!(e.max_force.n, 1);
        assert_eq!(e.force_closure, 1);
        let md = grasp_markdown("exp4a", &rows);
        assert!(md.contains("| Exp 4a: Enclose | Active adaptation | Enclose1 |"));
        assert!(md.contains("| Nb. contacts | 7.00 ± 1.00 | 2.50 ± 2.50 |"));
        assert!(md.contains("Exp 4a: Enclose — drill"));
        let csv = measurements_csv(&ms);
        assert_eq!(csv.lines().count(), 5);
        assert!(csv.lines().nth(4).unwrap().contains(",0,,,"));
    }
}
