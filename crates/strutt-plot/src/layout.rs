//! Where the renderer put things: the plot area and its data → pixel mapping, every label box
//! (or that it was dropped for want of room), the marker positions and the legend box.
//!
//! [`layout`] renders a chart (into a bitmap that is thrown away) and returns what it placed,
//! so callers can name dropped labels in a caption and tests can check geometry (label boxes
//! do not intersect, a marker sits at its data position, the y range contains every marker).
//! The layout is the one of [`crate::render_png`] at the same size; the SVG's is the same up
//! to text metrics.

use std::cell::RefCell;

use crate::model::Chart;
use crate::{PlotError, check_size};

/// A rectangle in pixels of the chart's canvas (`x0 ≤ x1`, `y0 ≤ y1`, y downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelBox {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl PixelBox {
    /// Whether two boxes overlap (touching edges do not count).
    pub fn overlaps(&self, o: &PixelBox) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    /// Whether the point lies inside (edges included).
    pub fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

impl From<crate::geom::Rect> for PixelBox {
    fn from(r: crate::geom::Rect) -> Self {
        PixelBox {
            x0: r.x0,
            y0: r.y0,
            x1: r.x1,
            y1: r.y1,
        }
    }
}

/// What a placed label belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelKind {
    /// A free [`crate::TextLabel`].
    Text,
    /// A [`crate::Marker`]'s label.
    Marker,
    /// A band's or a vertical line's label.
    Reference,
}

/// One label and where it went.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedLabel {
    /// The text.
    pub text: String,
    /// What it labels.
    pub kind: LabelKind,
    /// Its box (halo included), or `None` when it was dropped for want of room.
    pub rect: Option<PixelBox>,
}

/// The layout of one chart (a [`crate::Panels`] grid gives one per cell).
#[derive(Debug, Clone, PartialEq)]
pub struct ChartLayout {
    /// The plot area.
    pub plot_area: PixelBox,
    /// Data x range spanning the plot area's width.
    pub x_range: (f64, f64),
    /// Data y range spanning its height (bottom to top).
    pub y_range: (f64, f64),
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Labels in drawing order.
    pub labels: Vec<PlacedLabel>,
    /// Pixel centres of the markers drawn (those inside the plot area), in order.
    pub markers: Vec<(f64, f64)>,
    /// The legend's box, if a legend was drawn.
    pub legend: Option<PixelBox>,
    /// Overlays left unstroked because they are narrower than their `skip_below_px`.
    pub omitted_overlays: usize,
    /// Overlays stroked thin because they are narrower than their `thin_below_px`.
    pub thin_overlays: usize,
}

impl ChartLayout {
    /// Pixel position of a data point (not clipped), as the renderer maps it.
    pub fn px(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let r = &self.plot_area;
        let (yt, y0, y1) = if self.log_y {
            (y.log10(), self.y_range.0.log10(), self.y_range.1.log10())
        } else {
            (y, self.y_range.0, self.y_range.1)
        };
        (
            r.x0 + (x - self.x_range.0) / (self.x_range.1 - self.x_range.0) * (r.x1 - r.x0),
            r.y1 - (yt - y0) / (y1 - y0) * (r.y1 - r.y0),
        )
    }

    /// The texts of the labels that were dropped.
    pub fn dropped(&self) -> Vec<&str> {
        self.labels
            .iter()
            .filter(|l| l.rect.is_none())
            .map(|l| l.text.as_str())
            .collect()
    }
}

thread_local! {
    static RECORD: RefCell<Option<Vec<ChartLayout>>> = const { RefCell::new(None) };
}

/// Starts a chart's record (when recording) with its frame.
pub(crate) fn begin_chart(f: &crate::geom::Frame) {
    RECORD.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            v.push(ChartLayout {
                plot_area: f.rect.into(),
                x_range: f.x,
                y_range: f.y,
                log_y: f.log_y,
                labels: vec![],
                markers: vec![],
                legend: None,
                omitted_overlays: 0,
                thin_overlays: 0,
            });
        }
    });
}

/// Changes the current chart's record (when recording).
pub(crate) fn with_current(f: impl FnOnce(&mut ChartLayout)) {
    RECORD.with(|r| {
        if let Some(l) = r.borrow_mut().as_mut().and_then(|v| v.last_mut()) {
            f(l);
        }
    });
}

/// Records a label.
pub(crate) fn label(text: &str, kind: LabelKind, rect: Option<crate::geom::Rect>) {
    with_current(|l| {
        l.labels.push(PlacedLabel {
            text: text.to_string(),
            kind,
            rect: rect.map(Into::into),
        })
    });
}

/// The layout of `chart` rendered at `width` × `height` pixels: one [`ChartLayout`] per chart
/// drawn (one for a single chart, one per cell of a [`crate::Panels`] grid, in order).
pub fn layout(chart: &Chart, width: u32, height: u32) -> Result<Vec<ChartLayout>, PlotError> {
    use plotters::prelude::*;
    check_size(width, height)?;
    crate::style::ensure_fonts();
    RECORD.with(|r| *r.borrow_mut() = Some(Vec::new()));
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    let res = {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        crate::draw_root(&root, chart, true)
    };
    let out = RECORD.with(|r| r.borrow_mut().take()).unwrap_or_default();
    res.map(|_| out)
}
