//! Fonts, palette, colour scales and the fixed type sizes.

use std::sync::Once;

use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::{FontDesc, FontFamily, FontStyle, RGBColor, TextStyle};

use crate::model::ColorScale;

/// Font family name used for all text. In SVG it is written verbatim as the `font-family`
/// attribute, so viewers use DejaVu Sans when installed and fall back to Verdana (whose
/// metrics Bitstream Vera/DejaVu were designed to match) or any sans-serif face.
pub(crate) const FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

/// Type sizes in plotters units (the SVG backend writes `size / 1.24` px, so the smallest,
/// 18, is 14.5 px in SVG and 18 px line height in PNG).
pub(crate) const TITLE_SIZE: f64 = 30.0;
/// Axis descriptions.
pub(crate) const AXIS_SIZE: f64 = 23.0;
/// Tick labels.
pub(crate) const TICK_SIZE: f64 = 19.0;
/// Legend entries.
pub(crate) const LEGEND_SIZE: f64 = 19.0;
/// Marker labels, text labels, band labels.
pub(crate) const NOTE_SIZE: f64 = 18.0;

static FONTS: Once = Once::new();

/// Registers the embedded DejaVu Sans (regular, bold, oblique) with plotters' `ab_glyph`
/// text support, exactly once per process. Called before every chart.
pub(crate) fn ensure_fonts() {
    FONTS.call_once(|| {
        for name in [FAMILY, "sans-serif"] {
            // The embedded DejaVu files are valid TrueType fonts; a failure here would be a
            // packaging bug in `dejavu`, and text would then fail with a FontError.
            let _ =
                plotters::style::register_font(name, FontStyle::Normal, dejavu::sans::regular());
            let _ = plotters::style::register_font(name, FontStyle::Bold, dejavu::sans::bold());
            let _ =
                plotters::style::register_font(name, FontStyle::Italic, dejavu::sans::oblique());
            let _ =
                plotters::style::register_font(name, FontStyle::Oblique, dejavu::sans::oblique());
        }
    });
}

/// Regular text of the given size in black.
pub(crate) fn text(size: f64) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::Name(FAMILY),
        size,
        FontStyle::Normal,
    ))
    .color(&plotters::style::BLACK)
}

/// Bold text of the given size in black.
pub(crate) fn bold(size: f64) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::Name(FAMILY),
        size,
        FontStyle::Bold,
    ))
    .color(&plotters::style::BLACK)
}

/// The Okabe–Ito colour-blind-safe palette, reordered for a white background (yellow last).
/// Indices in the data model (`color: Some(i)`) refer to this table, modulo its length.
pub const OKABE_ITO: [(u8, u8, u8); 8] = [
    (0x00, 0x72, 0xB2), // blue
    (0xD5, 0x5E, 0x00), // vermillion
    (0x00, 0x9E, 0x73), // bluish green
    (0xCC, 0x79, 0xA7), // reddish purple
    (0xE6, 0x9F, 0x00), // orange
    (0x56, 0xB4, 0xE9), // sky blue
    (0x00, 0x00, 0x00), // black
    (0xF0, 0xE4, 0x42), // yellow
];

/// Palette colour `i` (modulo the palette length).
pub(crate) fn palette(i: usize) -> RGBColor {
    let (r, g, b) = OKABE_ITO[i % OKABE_ITO.len()];
    RGBColor(r, g, b)
}

/// Explicit palette colour, or black.
pub(crate) fn palette_or_black(c: Option<usize>) -> RGBColor {
    c.map_or(RGBColor(0, 0, 0), palette)
}

/// Grey for non-finite heat-map values.
pub(crate) const MISSING: RGBColor = RGBColor(0xA0, 0xA0, 0xA0);
/// Grid lines.
pub(crate) const GRID: RGBColor = RGBColor(0xDD, 0xDD, 0xDD);
/// Background of an operating-range band (Okabe–Ito orange at ~18 % over white).
pub(crate) const BAND_FILL: RGBColor = RGBColor(0xFB, 0xEE, 0xD1);
/// Edges and label of an operating-range band.
pub(crate) const BAND_EDGE: RGBColor = RGBColor(0x80, 0x50, 0x00);

/// ColorBrewer RdBu (9 classes), from blue (low) to red (high).
const RDBU: [(u8, u8, u8); 9] = [
    (0x21, 0x66, 0xAC),
    (0x43, 0x93, 0xC3),
    (0x92, 0xC5, 0xDE),
    (0xD1, 0xE5, 0xF0),
    (0xF7, 0xF7, 0xF7),
    (0xFD, 0xDB, 0xC7),
    (0xF4, 0xA5, 0x82),
    (0xD6, 0x60, 0x4D),
    (0xB2, 0x18, 0x2B),
];

/// Piecewise-linear interpolation in a colour table at `t ∈ [0, 1]`.
fn lerp_table(table: &[(u8, u8, u8)], t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (table.len() - 1) as f64;
    let i = (t.floor() as usize).min(table.len() - 2);
    let f = t - i as f64;
    let (a, b) = (table[i], table[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    [mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2)]
}

impl ColorScale {
    /// Colour of value `v`: clamped to the scale, grey when not finite.
    pub(crate) fn rgb(&self, v: f64) -> [u8; 3] {
        if !v.is_finite() {
            return [MISSING.0, MISSING.1, MISSING.2];
        }
        match *self {
            ColorScale::Sequential { min, max } => {
                let t = ((v - min) / (max - min)).clamp(0.0, 1.0);
                let c = ViridisRGB::get_color_normalized(t, 0.0, 1.0);
                [c.0, c.1, c.2]
            }
            ColorScale::Diverging { center, min, max } => {
                // Each half maps separately onto its half of the table: [min, center] → [0, ½],
                // [center, max] → [½, 1].
                let t = if v <= center {
                    0.5 * ((v - min) / (center - min)).clamp(0.0, 1.0)
                } else {
                    0.5 + 0.5 * ((v - center) / (max - center)).clamp(0.0, 1.0)
                };
                lerp_table(&RDBU, t)
            }
        }
    }
}
