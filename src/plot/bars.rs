//! [`BarChart`]: one panel of grouped bars, categories along the x axis (each with a tick
//! label, and optionally a band label above a run of categories, such as the finger a link
//! belongs to) and, inside each category, one bar per series (a colour each, named in a
//! legend outside the data, above the plot).
use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::DrawError;
use super::style::{self, FONT};

/// A run of consecutive categories under one band label (`index`, `thumb`).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Label drawn above the band.
    pub label: String,
    /// First category of the band.
    pub start: usize,
    /// Number of categories.
    pub len: usize,
}

/// A panel of grouped bars (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Panel title.
    pub title: String,
    /// y axis description, with the unit.
    pub y_desc: String,
    /// Tick label of each category.
    pub categories: Vec<String>,
    /// Bands over the categories (may be empty).
    pub bands: Vec<Band>,
    /// Series names, for the legend.
    pub series: Vec<String>,
    /// `values[s][c]`: series `s` in category `c`.
    pub values: Vec<Vec<f64>>,
    /// The series' colours, indices into [`style::PALETTE`] (kept per method across
    /// figures).
    pub colours: Vec<usize>,
    /// Upper end of the y axis (the values are clipped to it).
    pub y_max: f64,
}

/// Share of a category's width taken by its bars.
const GROUP_WIDTH: f64 = 0.8;

impl BarChart {
    /// Draws the panel on `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        style::ensure_font();
        let n = self.categories.len().max(1);
        let y_max = if self.y_max > 0.0 && self.y_max.is_finite() {
            self.y_max
        } else {
            1.0
        };
        // Room above the data for the bands' labels; the legend goes into the caption row.
        let top = y_max * 1.12;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, style::TITLE_SIZE))
            .margin(12)
            .x_label_area_size(64)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..top)
            .map_err(DrawError::from_err)?;
        let labels = self.categories.clone();
        let x_fmt = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let y_fmt = |v: &f64| {
            if *v <= y_max + 1e-9 {
                style::tick_label(*v)
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .y_labels(6)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .y_desc(&self.y_desc)
            .axis_desc_style((FONT, style::AXIS_DESC_SIZE))
            .label_style((FONT, style::LABEL_SIZE))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(DrawError::from_err)?;
        let m = self.series.len().max(1);
        let slot = GROUP_WIDTH / m as f64;
        for (s, name) in self.series.iter().enumerate() {
            let colour = style::color(self.colours.get(s).copied().unwrap_or(s));
            let values = self.values.get(s).cloned().unwrap_or_default();
            let bars = values.iter().enumerate().map(move |(c, &v)| {
                let x0 = c as f64 - GROUP_WIDTH / 2.0 + s as f64 * slot;
                let v = if v.is_finite() {
                    v.clamp(0.0, y_max)
                } else {
                    0.0
                };
                Rectangle::new([(x0, 0.0), (x0 + slot * 0.9, v)], colour.filled())
            });
            chart
                .draw_series(bars)
                .map_err(DrawError::from_err)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 18, y + 6)], colour.filled())
                });
        }
        // Bands: a separator between them and the label at the band's left end (the
        // legend, upper right, covers the last band's middle).
        for (k, b) in self.bands.iter().enumerate() {
            chart
                .draw_series(std::iter::once(Text::new(
                    b.label.clone(),
                    (b.start as f64 - 0.4, y_max * 1.08),
                    (FONT, style::LABEL_SIZE),
                )))
                .map_err(DrawError::from_err)?;
            if k > 0 {
                let x = b.start as f64 - 0.5;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, 0.0), (x, top)],
                        BLACK.mix(0.35),
                    )))
                    .map_err(DrawError::from_err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(6)
            .label_font((FONT, style::LABEL_SIZE))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK.mix(0.3))
            .draw()
            .map_err(DrawError::from_err)?;
        Ok(())
    }
}
