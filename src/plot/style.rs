//! The look shared by every figure: the embedded font, the colour palette, text sizes
//! (plotters draws a font of size s at s / 1.24² px, so 18 gives 11.7 px text).
//!
//! Text is laid out (SVG and PNG) and rasterised (PNG) by plotters' `ab_glyph` backend
//! with DejaVu Sans embedded in the binary (crate `dejavu`), registered once as the
//! `sans-serif` family, so figures look the same on every machine and no system font is
//! needed. SVG files name `sans-serif` and let the viewer pick the face.
use std::sync::Once;

use plotters::style::{FontStyle, RGBColor};

/// The font family every text of a figure uses.
pub const FONT: &str = "sans-serif";

/// Title size (px).
pub const TITLE_SIZE: u32 = 26;
/// Axis description size (px).
pub const AXIS_DESC_SIZE: u32 = 21;
/// Tick label and legend size (px).
pub const LABEL_SIZE: u32 = 18;

/// Series colours (Tableau 10), in order.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour of reference lines (the desired contact force).
pub const REFERENCE: RGBColor = RGBColor(200, 30, 30);

/// Colour of series `i`, cycling through [`PALETTE`].
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Registers the embedded font with plotters (once per process; later calls do nothing).
pub fn ensure_font() {
    static REGISTER: Once = Once::new();
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType file shipped by the `dejavu` crate; should that
        // ever fail, text is drawn with plotters' fallback (an error per text element).
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// A tick label: the value rounded to 6 decimals in its shortest form (`0`, `0.5`, `0.02`,
/// `12`). plotters puts ticks on multiples of 1, 2 or 5 × 10ᵏ, so this is exact.
pub fn tick_label(v: f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    // Avoid `-0`.
    format!("{}", if r == 0.0 { 0.0 } else { r })
}
