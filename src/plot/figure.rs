//! [`Figure`]: panels on a grid, rendered to SVG or PNG ([`Figure::save`] picks the
//! [`ImageFormat`] from the file's extension); [`Panel`], one chart of it; and
//! [`method_name`], the paper's name of a controller that every figure's legend uses. The
//! figure builders ([`super::figures`], [`super::cloud_figures`], [`super::fig18`],
//! [`super::link_contact`]) all produce this one type.
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::bars::BarChart;
use super::boxplot::BoxPlotChart;
use super::error::{DrawError, PlotError, PlotResult};
use super::scatter::ScatterChart;
use super::timeline::TimelineChart;

/// Output image format, from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Scalable vector graphics (`.svg`).
    Svg,
    /// Portable network graphics (`.png`).
    Png,
}

impl ImageFormat {
    /// The format of `path` from its extension (case-insensitive).
    pub fn from_path(path: &Path) -> PlotResult<ImageFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("svg") => Ok(ImageFormat::Svg),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(PlotError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// A panel of a [`Figure`].
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// Box plots.
    Box(BoxPlotChart),
    /// Lines over time.
    Timeline(TimelineChart),
    /// A projected point cloud.
    Scatter(ScatterChart),
    /// Grouped bars.
    Bars(BarChart),
}

impl Panel {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        match self {
            Panel::Box(c) => c.draw(area),
            Panel::Timeline(c) => c.draw(area),
            Panel::Scatter(c) => c.draw(area),
            Panel::Bars(c) => c.draw(area),
        }
    }
}

/// Panels on a grid, ready to render.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Size in pixels (width, height).
    pub size: (u32, u32),
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
}

impl Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE).map_err(DrawError::from_err)?;
        let areas = root.split_evenly((self.rows, self.cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            panel.draw(area)?;
        }
        root.present().map_err(DrawError::from_err)
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> Result<String, DrawError> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            self.draw(root)?;
        }
        Ok(svg)
    }

    /// Renders the figure to `path`, as SVG or PNG after its extension.
    pub fn save(&self, path: &Path) -> PlotResult<()> {
        let format = ImageFormat::from_path(path)?;
        let write_err = |source| PlotError::Write {
            path: path.to_path_buf(),
            source,
        };
        let draw_err = |e: DrawError| PlotError::Draw {
            path: path.to_path_buf(),
            detail: e.0,
        };
        match format {
            ImageFormat::Svg => {
                let svg = self.to_svg().map_err(draw_err)?;
                std::fs::write(path, svg).map_err(write_err)
            }
            ImageFormat::Png => {
                let png = self.to_png().map_err(draw_err)?;
                std::fs::write(path, png).map_err(write_err)
            }
        }
    }

    /// The figure as a PNG file (8-bit RGB).
    pub fn to_png(&self) -> Result<Vec<u8>, DrawError> {
        let (w, h) = self.size;
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, self.size).into_drawing_area();
            self.draw(root)?;
        }
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(DrawError::from_err)?;
        writer.write_image_data(&rgb).map_err(DrawError::from_err)?;
        writer.finish().map_err(DrawError::from_err)?;
        Ok(out)
    }
}

/// The paper's name of a controller (`low-compliance` → `low compliance`), `None` for a
/// controller the paper does not compare.
pub fn method_name(controller: &str) -> Option<&'static str> {
    match controller {
        "active" => Some("active"),
        "low-compliance" => Some("low compliance"),
        "high-compliance" => Some("high compliance"),
        "enclose1" => Some("Enclose1"),
        "enclose2" => Some("Enclose2"),
        _ => None,
    }
}
