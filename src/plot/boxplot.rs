//! [`BoxPlotChart`]: one panel of box plots, groups along the x axis and, inside each
//! group, one box per series (a colour each, named in the legend), with an optional
//! horizontal reference line.
//!
//! The boxes are drawn from [`BoxStats`] (Tukey: box at the quartiles, line at the median,
//! whiskers to the last sample within 1.5 IQR, outliers as open circles); this file does
//! not compute statistics. Outliers closer than 1/400 of the y range to one already drawn
//! are drawn once, so a run of 50 000 steps does not put 50 000 circles in an SVG.
use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::error::DrawError;
use super::style::{self, FONT};
use crate::metrics::BoxStats;

/// A horizontal line across the panel, named in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceLine {
    /// Its y value.
    pub value: f64,
    /// Legend text (`desired force 0.5 N`).
    pub label: String,
}

/// One group on the x axis: its label and one box per series (`None` where the series has
/// no data in this group).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxGroup {
    /// Tick label.
    pub label: String,
    /// Boxes, indexed like [`BoxPlotChart::series`].
    pub boxes: Vec<Option<BoxStats>>,
}

/// A panel of box plots (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxPlotChart {
    /// Panel title.
    pub title: String,
    /// x axis description.
    pub x_desc: String,
    /// y axis description, with the unit (`maximum contact force (N)`).
    pub y_desc: String,
    /// Series names, for the legend; a single series without name gets no legend entry.
    pub series: Vec<String>,
    /// Groups, left to right.
    pub groups: Vec<BoxGroup>,
    /// Optional horizontal reference line.
    pub reference: Option<ReferenceLine>,
    /// Whether the values are counts (integer ticks, axis from 0).
    pub counts: bool,
}

/// Categorical x axis: group i is centred on x = i, the axis spans −0.5..n − 0.5 and its
/// ticks are the group centres.
#[derive(Debug, Clone, Copy)]
struct Categories(usize);

impl Ranged for Categories {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let r = self.range();
        let f = (value - r.start) / (r.end - r.start);
        limit.0 + (f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        (0..self.0).map(|i| i as f64).collect()
    }

    fn range(&self) -> Range<f64> {
        -0.5..self.0 as f64 - 0.5
    }
}

/// Share of a group's width taken by its boxes.
const GROUP_WIDTH: f64 = 0.8;
/// Share of a box's slot taken by the box.
const BOX_WIDTH: f64 = 0.7;

impl BoxPlotChart {
    fn has_legend(&self) -> bool {
        self.reference.is_some() || self.series.len() > 1
    }

    /// The y range: every whisker, outlier and the reference line, with a margin, and
    /// headroom for the legend at the top.
    fn y_range(&self) -> Range<f64> {
        let boxes = self.groups.iter().flat_map(|g| g.boxes.iter().flatten());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for b in boxes {
            lo = lo.min(b.lowest());
            hi = hi.max(b.highest());
        }
        if let Some(r) = &self.reference {
            lo = lo.min(r.value);
            hi = hi.max(r.value);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        if lo >= 0.0 {
            lo = 0.0;
        }
        if hi - lo < 1e-9 {
            hi = lo + 1.0;
        }
        let span = hi - lo;
        let top = if self.has_legend() { 0.28 } else { 0.06 };
        let bottom = if lo == 0.0 { 0.0 } else { 0.05 };
        (lo - bottom * span)..(hi + top * span)
    }

    /// Draws the panel on `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        style::ensure_font();
        let n = self.groups.len().max(1);
        let y = self.y_range();
        let y_span = y.end - y.start;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, style::TITLE_SIZE))
            .margin(12)
            .x_label_area_size(56)
            .y_label_area_size(64)
            .build_cartesian_2d(Categories(n), y.clone())
            .map_err(DrawError::from_err)?;

        let labels: Vec<String> = self.groups.iter().map(|g| g.label.clone()).collect();
        let x_fmt = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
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
        let y_ticks = if counts {
            (y_span.ceil() as usize + 1).clamp(2, 11)
        } else {
            8
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .y_labels(y_ticks)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .x_desc(&self.x_desc)
            .y_desc(&self.y_desc)
            .axis_desc_style((FONT, style::AXIS_DESC_SIZE))
            .label_style((FONT, style::LABEL_SIZE))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(DrawError::from_err)?;

        let m = self.series.len().max(1);
        let slot = GROUP_WIDTH / m as f64;
        let half = slot * BOX_WIDTH / 2.0;
        let dedupe = y_span / 400.0;
        for (j, name) in self.series.iter().enumerate() {
            let colour = style::color(j);
            let mut shapes: Vec<DynElement<'static, DB, (f64, f64)>> = Vec::new();
            for (i, g) in self.groups.iter().enumerate() {
                let Some(Some(b)) = g.boxes.get(j) else {
                    continue;
                };
                let x = i as f64 - GROUP_WIDTH / 2.0 + (j as f64 + 0.5) * slot;
                box_shapes(&mut shapes, b, x, half, colour, dedupe);
            }
            let anno = chart.draw_series(shapes).map_err(DrawError::from_err)?;
            if !name.is_empty() && (m > 1 || self.reference.is_some()) {
                anno.label(name.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 18, y + 6)], colour.mix(0.45).filled())
                });
            }
        }

        if let Some(r) = &self.reference {
            let line = ShapeStyle::from(style::REFERENCE).stroke_width(2);
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(-0.5, r.value), (n as f64 - 0.5, r.value)],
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

        if self.has_legend() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, style::LABEL_SIZE))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .draw()
                .map_err(DrawError::from_err)?;
        }
        Ok(())
    }
}

/// The shapes of one box centred on `x` with half-width `half`.
fn box_shapes<DB: DrawingBackend>(
    out: &mut Vec<DynElement<'static, DB, (f64, f64)>>,
    b: &BoxStats,
    x: f64,
    half: f64,
    colour: RGBColor,
    dedupe: f64,
) {
    let edge = ShapeStyle::from(colour).stroke_width(2);
    let cap = half * 0.5;
    out.push(
        Rectangle::new(
            [(x - half, b.q1), (x + half, b.q3)],
            colour.mix(0.3).filled(),
        )
        .into_dyn(),
    );
    out.push(Rectangle::new([(x - half, b.q1), (x + half, b.q3)], edge).into_dyn());
    out.push(
        PathElement::new(
            vec![(x - half, b.median), (x + half, b.median)],
            ShapeStyle::from(BLACK).stroke_width(3),
        )
        .into_dyn(),
    );
    for (end, from) in [(b.whisker_lo, b.q1), (b.whisker_hi, b.q3)] {
        out.push(PathElement::new(vec![(x, from), (x, end)], edge).into_dyn());
        out.push(PathElement::new(vec![(x - cap, end), (x + cap, end)], edge).into_dyn());
    }
    let mut last = f64::NEG_INFINITY;
    for &o in &b.outliers {
        if o - last >= dedupe {
            out.push(Circle::new((x, o), 3, ShapeStyle::from(colour).stroke_width(1)).into_dyn());
            last = o;
        }
    }
}
