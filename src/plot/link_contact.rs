//! The per-link contact figure of an experiment: for each object a panel with the fraction
//! of steps every hand link (and every arm link that touched) is in contact, grouped by
//! finger, one bar per controller (and hand): which parts of the hand touch.
use super::bars::{Band, BarChart};
use super::figure::{Figure, Panel};
use crate::metrics::LinkContact;

/// One group of runs: the panel it goes to (the object), its series (controller and hand)
/// and its pooled per-link fractions.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkContactGroup {
    /// Panel: the object.
    pub panel: String,
    /// Series: the controller (and hand).
    pub series: String,
    /// The palette index of the series' colour (one per method across figures).
    pub colour: usize,
    /// Fraction of steps in contact per link.
    pub links: Vec<LinkContact>,
}

/// Band (finger, `palm`, `arm`) and tick label of a link name (`index_link2` → `index`,
/// `2`).
fn band_of(link: &str) -> (String, String) {
    match link.rsplit_once("_link") {
        Some((finger, seg)) => (finger.to_string(), seg.to_string()),
        None => (link.to_string(), String::new()),
    }
}

/// The figure; `None` when no group has per-link data.
pub fn link_contact_figure(groups: &[LinkContactGroup]) -> Option<Figure> {
    let mut panels: Vec<&str> = Vec::new();
    for g in groups {
        if !panels.contains(&g.panel.as_str()) {
            panels.push(&g.panel);
        }
    }
    let mut charts = Vec::new();
    for panel in &panels {
        let members: Vec<&LinkContactGroup> = groups.iter().filter(|g| g.panel == *panel).collect();
        // The links in the first group's (the robot's) order: hand links always, arm links
        // only when some group touched with them.
        let mut links: Vec<&str> = Vec::new();
        for g in &members {
            for l in &g.links {
                let arm = band_of(&l.link).0 == "arm";
                let touched = members
                    .iter()
                    .any(|m| m.links.iter().any(|x| x.link == l.link && x.fraction > 0.0));
                if (!arm || touched) && !links.contains(&l.link.as_str()) {
                    links.push(&l.link);
                }
            }
        }
        if links.is_empty() {
            continue;
        }
        let mut bands: Vec<Band> = Vec::new();
        let mut categories = Vec::new();
        for (c, l) in links.iter().enumerate() {
            let (band, tick) = band_of(l);
            categories.push(tick);
            match bands.last_mut() {
                Some(b) if b.label == band => b.len += 1,
                _ => bands.push(Band {
                    label: band,
                    start: c,
                    len: 1,
                }),
            }
        }
        let values: Vec<Vec<f64>> = members
            .iter()
            .map(|g| {
                links
                    .iter()
                    .map(|l| {
                        g.links
                            .iter()
                            .find(|x| x.link == *l)
                            .map_or(0.0, |x| x.fraction)
                    })
                    .collect()
            })
            .collect();
        charts.push(Panel::Bars(BarChart {
            title: format!("{panel}: steps in contact per link"),
            y_desc: "fraction of steps in contact".into(),
            categories,
            bands,
            series: members.iter().map(|g| g.series.clone()).collect(),
            values,
            colours: members.iter().map(|g| g.colour).collect(),
            y_max: 1.0,
        }));
    }
    if charts.is_empty() {
        return None;
    }
    let rows = charts.len();
    Some(Figure {
        size: (1400, 420 * rows as u32),
        rows,
        cols: 1,
        panels: charts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn group(panel: &str, series: &str, fractions: &[(&str, f64)]) -> LinkContactGroup {
        LinkContactGroup {
            panel: panel.into(),
            series: series.into(),
            colour: 0,
            links: fractions
                .iter()
                .map(|&(l, f)| LinkContact {
                    link: l.into(),
                    fraction: f,
                })
                .collect(),
        }
    }

    #[test]
    fn links_are_grouped_by_finger_and_untouched_arm_links_are_left_out() {
        let links = [
            ("arm_link3", 0.0),
            ("arm_link6", 0.2),
            ("palm", 0.0),
            ("index_link0", 0.1),
            ("index_link3", 0.9),
            ("thumb_link3", 0.4),
        ];
        let f = link_contact_figure(&[
            group("cup1", "active", &links),
            group("cup1", "low compliance", &links),
            group("cup2", "active", &links[2..]),
        ])
        .expect("a figure");
        assert_eq!((f.rows, f.panels.len()), (2, 2));
        let Panel::Bars(c) = &f.panels[0] else {
            panic!("bars")
        };
        assert_eq!(c.categories, ["6", "", "0", "3", "3"]);
        let bands: Vec<(&str, usize, usize)> = c
            .bands
            .iter()
            .map(|b| (b.label.as_str(), b.start, b.len))
            .collect();
        assert_eq!(
            bands,
            [
                ("arm", 0, 1),
                ("palm", 1, 1),
                ("index", 2, 2),
                ("thumb", 4, 1)
            ]
        );
        assert_eq!(c.values[1], [0.2, 0.0, 0.1, 0.9, 0.4]);
        assert!(f.to_svg().expect("svg").contains("index"));
        assert!(link_contact_figure(&[]).is_none());
    }
}
