//! [`TimelineChart`]: one panel of quantities over time (s), one line per series, broken
//! where a series is undefined (a force on a step without contact), with an optional
//! horizontal reference line.
//!
//! Long runs are thinned before drawing ([`decimate`]): each stretch of defined samples is
//! cut into at most [`MAX_BUCKETS`] equal time buckets, and each bucket keeps its first
//! and last samples and its minimum and maximum, in time order. Peaks survive, and an SVG
//! of a 50 s run at 1 kHz stays small.
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::boxplot::ReferenceLine;
use super::error::DrawError;
use super::style::{self, FONT};

/// Time buckets per stretch of a series, see [`decimate`].
pub const MAX_BUCKETS: usize = 1500;

/// One line of a [`TimelineChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    /// Legend name; an empty name keeps the line out of the legend.
    pub name: String,
    /// Value at each time of [`TimelineChart::t`] (`None`: undefined, the line breaks).
    pub values: Vec<Option<f64>>,
    /// Palette index of its colour ([`style::color`]); `None`: its position in
    /// [`TimelineChart::series`].
    pub colour: Option<usize>,
    /// A faint line (one run behind its group's mean, drawn in the mean's colour).
    pub faint: bool,
}

impl TimeSeries {
    /// A line named `name`, coloured by its position.
    pub fn new(name: impl Into<String>, values: Vec<Option<f64>>) -> Self {
        TimeSeries {
            name: name.into(),
            values,
            colour: None,
            faint: false,
        }
    }
}

/// Opacity of a [`TimeSeries::faint`] line.
const FAINT: f64 = 0.3;

/// A panel of series over time (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct TimelineChart {
    /// Panel title.
    pub title: String,
    /// y axis description, with the unit.
    pub y_desc: String,
    /// Times (s), ascending, shared by every series.
    pub t: Vec<f64>,
    /// Lines.
    pub series: Vec<TimeSeries>,
    /// Optional horizontal reference line.
    pub reference: Option<ReferenceLine>,
    /// Whether the values are counts (integer ticks).
    pub counts: bool,
    /// The legend's corner: upper left (for curves that rise, such as coverage), else
    /// upper right.
    pub legend_left: bool,
}

/// The points to draw for `(t, value)` samples: stretches of defined values, each thinned
/// to at most [`MAX_BUCKETS`] buckets of (first, min, max, last) samples in time order.
pub fn decimate(t: &[f64], values: &[Option<f64>], max_buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let mut stretches = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for (&ti, v) in t.iter().zip(values) {
        match v {
            Some(v) if v.is_finite() && ti.is_finite() => current.push((ti, *v)),
            _ => {
                if !current.is_empty() {
                    stretches.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        stretches.push(current);
    }
    stretches
        .into_iter()
        .map(|s| thin(s, max_buckets.max(1)))
        .collect()
}

fn thin(s: Vec<(f64, f64)>, buckets: usize) -> Vec<(f64, f64)> {
    if s.len() <= 4 * buckets {
        return s;
    }
    let (t0, t1) = (s[0].0, s[s.len() - 1].0);
    let width = (t1 - t0) / buckets as f64;
    let mut out = Vec::with_capacity(4 * buckets);
    let mut start = 0;
    while start < s.len() {
        let b = (((s[start].0 - t0) / width).floor() as usize).min(buckets - 1);
        let end_t = t0 + (b + 1) as f64 * width;
        let mut end = start + 1;
        while end < s.len() && (s[end].0 < end_t || b == buckets - 1) {
            end += 1;
        }
        let bucket = &s[start..end];
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in bucket.iter().enumerate() {
            if p.1 < bucket[imin].1 {
                imin = i;
            }
            if p.1 > bucket[imax].1 {
                imax = i;
            }
        }
        let mut keep = vec![0, imin, imax, bucket.len() - 1];
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|i| bucket[i]));
        start = end;
    }
    out
}

impl TimelineChart {
    fn ranges(&self) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
        let finite = |x: &&f64| x.is_finite();
        let t0 = self
            .t
            .iter()
            .filter(finite)
            .copied()
            .fold(f64::INFINITY, f64::min);
        let t1 = self
            .t
            .iter()
            .filter(finite)
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let (t0, t1) = if t0.is_finite() && t1 > t0 {
            (t0, t1)
        } else if t0.is_finite() {
            (t0, t0 + 1.0)
        } else {
            (0.0, 1.0)
        };
        let mut hi = self
            .series
            .iter()
            .flat_map(|s| s.values.iter().flatten())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let mut lo = self
            .series
            .iter()
            .flat_map(|s| s.values.iter().flatten())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::min);
        if let Some(r) = &self.reference {
            hi = hi.max(r.value);
            lo = lo.min(r.value);
        }
        if hi - lo < 1e-9 {
            hi = lo + 1.0;
        }
        // Headroom for the legend.
        let span = hi - lo;
        (t0..t1, lo..hi + 0.3 * span)
    }

    /// Draws the panel on `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        style::ensure_font();
        let (x, y) = self.ranges();
        let y_span = y.end - y.start;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, style::TITLE_SIZE))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(64)
            .build_cartesian_2d(x.clone(), y)
            .map_err(DrawError::from_err)?;
        let counts = self.counts;
        let y_fmt = |v: &f64| {
            if counts {
                if (v - v.round()).abs() < 1e-6 {
                    format!("{}", v.round() as i64)
                } else {
                    String::new()
                }
            } else {
                style::tick_label(*v)
            }
        };
        let x_fmt = |v: &f64| style::tick_label(*v);
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(&self.y_desc)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .y_labels(if counts {
                (y_span.ceil() as usize + 1).clamp(2, 11)
            } else {
                8
            })
            .axis_desc_style((FONT, style::AXIS_DESC_SIZE))
            .label_style((FONT, style::LABEL_SIZE))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(DrawError::from_err)?;

        // Faint lines first, so that the means they stand behind are drawn over them.
        let mut order: Vec<usize> = (0..self.series.len()).collect();
        order.sort_by_key(|&j| !self.series[j].faint);
        for j in order {
            let s = &self.series[j];
            let full = style::color(s.colour.unwrap_or(j));
            let colour = if s.faint {
                full.mix(FAINT)
            } else {
                full.into()
            };
            // One pixel wide: plotters joins thick polylines with mitres, which spike out of
            // the panel where a chattering signal turns back sharply.
            let line = ShapeStyle::from(colour).stroke_width(1);
            let stretches = decimate(&self.t, &s.values, MAX_BUCKETS);
            // A stretch of one sample (a force defined on a single step) is a dot.
            let (dots, lines): (Vec<_>, Vec<_>) = stretches.into_iter().partition(|s| s.len() == 1);
            chart
                .draw_series(
                    dots.into_iter()
                        .map(|p| Circle::new(p[0], 1, colour.filled())),
                )
                .map_err(DrawError::from_err)?;
            let anno = chart
                .draw_series(
                    lines
                        .into_iter()
                        .map(|points| PathElement::new(points, line)),
                )
                .map_err(DrawError::from_err)?;
            if !s.name.is_empty() {
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 2), (x + 18, y + 2)], full.filled())
                });
            }
        }
        if let Some(r) = &self.reference {
            let line = ShapeStyle::from(style::REFERENCE).stroke_width(2);
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(x.start, r.value), (x.end, r.value)],
                    3,
                    5,
                    line,
                )))
                .map_err(DrawError::from_err)?
                .label(r.label.as_str())
                .legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 18, y)], 3, 3, line)
                });
        }
        chart
            .configure_series_labels()
            .position(if self.legend_left {
                SeriesLabelPosition::UpperLeft
            } else {
                SeriesLabelPosition::UpperRight
            })
            .label_font((FONT, style::LABEL_SIZE))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(DrawError::from_err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::figure::{Figure, Panel};
    use super::*;

    /// A faint line takes its group's colour at [`FAINT`] opacity and stays out of the
    /// legend; the named line is in the legend, in the full colour.
    #[test]
    fn faint_unnamed_lines_share_their_groups_colour_outside_the_legend() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let ramp = |k: f64| t.iter().map(|&x| Some(k * x)).collect::<Vec<_>>();
        let chart = TimelineChart {
            title: "t".into(),
            y_desc: "y".into(),
            t: t.clone(),
            series: vec![
                TimeSeries {
                    name: String::new(),
                    values: ramp(1.0),
                    colour: Some(2),
                    faint: true,
                },
                TimeSeries {
                    name: "the mean".into(),
                    values: ramp(2.0),
                    colour: Some(2),
                    faint: false,
                },
            ],
            reference: None,
            counts: false,
            legend_left: true,
        };
        let svg = Figure {
            size: (400, 300),
            rows: 1,
            cols: 1,
            panels: vec![Panel::Timeline(chart)],
        }
        .to_svg()
        .unwrap();
        assert_eq!(svg.matches("the mean").count(), 1, "one legend entry");
        let c = style::color(2);
        let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        assert!(svg.contains(&hex), "the group's colour {hex}");
        // The SVG backend writes a line's alpha as its `opacity`.
        let faint = format!("opacity=\"{FAINT}\" stroke=\"{hex}\"");
        let full = format!("opacity=\"1\" stroke=\"{hex}\"");
        assert_eq!(svg.matches(faint.as_str()).count(), 1, "one faint line");
        assert!(svg.contains(&full), "the mean in the full colour");
    }
}
