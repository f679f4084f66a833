//! # strutt-plot
//!
//! The chart layer of strutt: plain, serializable chart descriptions ([`Chart`]) rendered to
//! SVG and PNG with plotters. No numerics and no dependency on the other strutt crates.
//!
//! * Text uses DejaVu Sans embedded in the binary (Greek letters such as Ω, κ, ζ, μ and
//!   sub/superscript characters render without system fonts).
//! * Heat maps and large scatters are drawn as **one** raster; in SVG it is a single
//!   `<image>` element holding a base64 PNG, so a 2000 × 2000 map stays small.
//! * Output is deterministic: the same chart and size give the same bytes.
//! * Labels never overlap: marker labels take the first free place around their marker,
//!   optional [`TextLabel`]s the nearest free place stacked above or below theirs, and a
//!   label with no free place is dropped. [`layout()`] renders a chart and returns where
//!   everything went (plot area and data → pixel map, label boxes or `None` for dropped,
//!   marker pixels, legend box), for captions that name dropped labels and for tests.
//! * [`LegendPosition::Right`] puts a line chart's legend outside its plot area.
//!
//! ```no_run
//! use strutt_plot::{Chart, LineChart, Series, LineStyle};
//! let chart = Chart::Line(LineChart {
//!     title: "Frequency response".into(),
//!     x_label: "Ω".into(),
//!     y_label: "amplitude".into(),
//!     series: vec![Series { name: "stable".into(), points: vec![(0.0, 1.0), (1.0, 2.0)],
//!                           style: LineStyle::Solid, color: None }],
//!     ..Default::default()
//! });
//! let svg = strutt_plot::render_svg(&chart, 1200, 800)?;
//! # Ok::<(), strutt_plot::PlotError>(())
//! ```

#![warn(missing_docs)]

mod canvas;
mod charts;
mod geom;
pub mod layout;
mod model;
mod style;
mod svgimage;

use std::path::{Path, PathBuf};

use plotters::prelude::*;

pub use layout::{ChartLayout, LabelKind, PixelBox, PlacedLabel, layout};
pub use model::{
    Chart, ColorScale, DEFAULT_HEIGHT, DEFAULT_PANEL_HEIGHT, DEFAULT_PANEL_WIDTH, DEFAULT_WIDTH,
    HeatMap, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Panels, Polyline, Scatter,
    ScatterGroup, SecondaryAxis, Series, TextLabel, VLine, XBand,
};
pub use style::OKABE_ITO;

/// Smallest accepted canvas side in pixels.
pub const MIN_SIDE: u32 = 200;
/// Largest accepted canvas side in pixels.
pub const MAX_SIDE: u32 = 10_000;

/// Why a chart could not be rendered or saved.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The chart description is inconsistent (bad range, wrong `z` length, …).
    #[error("invalid chart: {0}")]
    InvalidInput(String),
    /// The canvas size is outside [`MIN_SIDE`]..=[`MAX_SIDE`].
    #[error("canvas {width}×{height} px is outside {MIN_SIDE}..={MAX_SIDE} px per side")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// plotters failed while drawing.
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    let ok = |s: u32| (MIN_SIDE..=MAX_SIDE).contains(&s);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(PlotError::BadSize { width, height })
    }
}

fn draw_root<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
    bitmap: bool,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(canvas::de)?;
    charts::draw_chart(root, chart, style::TITLE_SIZE, bitmap)?;
    root.present().map_err(canvas::de)
}

/// Renders `chart` as an SVG document of `width` × `height` pixels.
pub fn render_svg(chart: &Chart, width: u32, height: u32) -> Result<String, PlotError> {
    check_size(width, height)?;
    style::ensure_fonts();
    let mut out = String::new();
    svgimage::begin();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        draw_root(&root, chart, false)?;
    }
    let out = svgimage::finish(out)?;
    // plotters-svg writes the non-standard media type `data:png`; browsers and SVG tools
    // expect `image/png`. (User text cannot contain `href="`: plotters escapes quotes.)
    Ok(out.replace(
        r#"href="data:png;base64,"#,
        r#"href="data:image/png;base64,"#,
    ))
}

/// Renders `chart` as PNG bytes (8-bit RGB) of `width` × `height` pixels.
pub fn render_png(chart: &Chart, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    check_size(width, height)?;
    style::ensure_fonts();
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        draw_root(&root, chart, true)?;
    }
    encode_png(&rgb, width, height)
}

fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    encode_png_with(rgb, width, height, png::Compression::Fast)
}

pub(crate) fn encode_png_with(
    rgb: &[u8],
    width: u32,
    height: u32,
    level: png::Compression,
) -> Result<Vec<u8>, PlotError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(level);
        let mut w = enc
            .write_header()
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        w.write_image_data(rgb)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        w.finish().map_err(|e| PlotError::Encode(e.to_string()))?;
    }
    Ok(out)
}

/// `stem` with `ext` appended (keeps dots inside the stem, e.g. `map_zeta0.05`).
fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(ext);
    PathBuf::from(s)
}

/// Writes `bytes` to `path` atomically (strutt-io: unique temporary file, then rename).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    strutt_io::write_atomic(path, bytes, true).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Renders `chart` and writes `<stem>.svg` and `<stem>.png` (each atomically). Both are
/// rendered before anything is written, so a failed render leaves no files. Use
/// [`Chart::default_size`] for the recommended size.
pub fn save(chart: &Chart, path_stem: &Path, width: u32, height: u32) -> Result<(), PlotError> {
    let (svg, png) = render_both(chart, width, height)?;
    write_atomic(&with_suffix(path_stem, ".svg"), svg.as_bytes())?;
    write_atomic(&with_suffix(path_stem, ".png"), &png)
}

/// The SVG and the PNG of one chart, rendered concurrently.
fn render_both(chart: &Chart, width: u32, height: u32) -> Result<(String, Vec<u8>), PlotError> {
    let (svg, png) = rayon::join(
        || render_svg(chart, width, height),
        || render_png(chart, width, height),
    );
    Ok((svg?, png?))
}

/// Renders every chart (SVG and PNG, concurrently on the current rayon pool) at its
/// [`Chart::default_size`], then writes `<stem>.svg` and `<stem>.png` of each in order. Nothing
/// is written unless every chart rendered. Each render is independent and deterministic, so the
/// bytes do not depend on the number of threads.
pub fn save_all(charts: &[(&Chart, &Path)]) -> Result<(), PlotError> {
    use rayon::prelude::*;
    let rendered: Vec<Result<(String, Vec<u8>), PlotError>> = charts
        .par_iter()
        .map(|(c, _)| {
            let (w, h) = c.default_size();
            render_both(c, w, h)
        })
        .collect();
    let mut done = Vec::with_capacity(rendered.len());
    for r in rendered {
        done.push(r?);
    }
    for ((_, stem), (svg, png)) in charts.iter().zip(done) {
        write_atomic(&with_suffix(stem, ".svg"), svg.as_bytes())?;
        write_atomic(&with_suffix(stem, ".png"), &png)?;
    }
    Ok(())
}
