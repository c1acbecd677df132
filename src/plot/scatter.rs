//! [`ScatterChart`]: one panel of a point cloud projected on two axes, each point coloured
//! by a value (a coordinate, a time) through a blue → green → yellow ramp, with the
//! value's range written in the caption. Points are drawn in the order given, so the
//! caller sorts them (e.g. far to near) for the view it wants.
use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::DrawError;
use super::style::{self, FONT};

/// A panel of coloured points (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterChart {
    /// Panel title.
    pub title: String,
    /// x axis description, with the unit.
    pub x_desc: String,
    /// y axis description, with the unit.
    pub y_desc: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Colour value of each point.
    pub values: Vec<f64>,
    /// Value mapped to the first colour and to the last.
    pub value_range: (f64, f64),
    /// Axis ranges (x, y); equal scales are the caller's choice.
    pub x_range: Range<f64>,
    /// See `x_range`.
    pub y_range: Range<f64>,
}

/// The ramp's colour at `s` in [0, 1] (clamped): viridis-like, dark blue to yellow.
pub fn ramp(s: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = s * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl ScatterChart {
    /// Draws the panel on `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        style::ensure_font();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, style::TITLE_SIZE))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(64)
            .build_cartesian_2d(self.x_range.clone(), self.y_range.clone())
            .map_err(DrawError::from_err)?;
        let fmt = |v: &f64| style::tick_label(*v);
        chart
            .configure_mesh()
            .x_desc(&self.x_desc)
            .y_desc(&self.y_desc)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .axis_desc_style((FONT, style::AXIS_DESC_SIZE))
            .label_style((FONT, style::LABEL_SIZE))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(DrawError::from_err)?;
        let (lo, hi) = self.value_range;
        let span = if hi > lo { hi - lo } else { 1.0 };
        chart
            .draw_series(
                self.points
                    .iter()
                    .zip(&self.values)
                    .map(|(&p, &v)| Circle::new(p, 2, ramp((v - lo) / span).filled())),
            )
            .map_err(DrawError::from_err)?;
        Ok(())
    }
}
