//! The public data model: plain, serializable descriptions of charts.
//!
//! Every struct derives `Default` and uses `#[serde(default)]`, so callers (and JSON/TOML
//! files) only need to spell out the fields they care about.

use serde::{Deserialize, Serialize};

/// Default width in pixels of a single chart.
pub const DEFAULT_WIDTH: u32 = 1200;
/// Default height in pixels of a single chart.
pub const DEFAULT_HEIGHT: u32 = 800;
/// Default width in pixels of one cell of a [`Panels`] grid.
pub const DEFAULT_PANEL_WIDTH: u32 = 900;
/// Default height in pixels of one cell of a [`Panels`] grid (the overall title adds to it).
pub const DEFAULT_PANEL_HEIGHT: u32 = 720;

/// Any chart this crate can render.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Chart {
    /// Curves over a continuous x axis (frequency-response curves, time histories).
    Line(LineChart),
    /// A colour-coded scalar field on a rectilinear grid (stability maps).
    Heat(HeatMap),
    /// Many small points in groups (bifurcation diagrams, Poincaré sections).
    Scatter(Scatter),
    /// A grid of charts under a common title (e.g. undamped and damped maps side by side).
    Panels(Panels),
}

impl Chart {
    /// The recommended canvas size in pixels: [`DEFAULT_WIDTH`] × [`DEFAULT_HEIGHT`] for a
    /// single chart; for [`Panels`], [`DEFAULT_PANEL_WIDTH`] × [`DEFAULT_PANEL_HEIGHT`] per
    /// cell plus room for the common title.
    pub fn default_size(&self) -> (u32, u32) {
        match self {
            Chart::Panels(p) => {
                let cols = p.columns.clamp(1, p.charts.len().max(1));
                let rows = p.charts.len().max(1).div_ceil(cols);
                (
                    DEFAULT_PANEL_WIDTH * cols as u32,
                    DEFAULT_PANEL_HEIGHT * rows as u32 + 60,
                )
            }
            _ => (DEFAULT_WIDTH, DEFAULT_HEIGHT),
        }
    }

    /// The chart's title.
    pub fn title(&self) -> &str {
        match self {
            Chart::Line(c) => &c.title,
            Chart::Heat(c) => &c.title,
            Chart::Scatter(c) => &c.title,
            Chart::Panels(c) => &c.title,
        }
    }
}

impl From<LineChart> for Chart {
    fn from(c: LineChart) -> Self {
        Chart::Line(c)
    }
}
impl From<HeatMap> for Chart {
    fn from(c: HeatMap) -> Self {
        Chart::Heat(c)
    }
}
impl From<Scatter> for Chart {
    fn from(c: Scatter) -> Self {
        Chart::Scatter(c)
    }
}
impl From<Panels> for Chart {
    fn from(c: Panels) -> Self {
        Chart::Panels(c)
    }
}

/// How a curve is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LineStyle {
    /// Continuous line (e.g. a stable branch).
    #[default]
    Solid,
    /// Long dashes (e.g. an unstable branch).
    Dashed,
    /// Short dots.
    Dotted,
    /// No line: a filled circle of the given radius in pixels at every point.
    Points(f64),
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LegendPosition {
    /// The inside corner of the plot area that covers the fewest data points.
    #[default]
    Auto,
    /// Inside the plot area, top left.
    UpperLeft,
    /// Inside the plot area, top right.
    UpperRight,
    /// Inside the plot area, bottom left.
    LowerLeft,
    /// Inside the plot area, bottom right.
    LowerRight,
    /// Outside the plot area, to its right (the plot area narrows to make room), so it
    /// covers no data. Line charts only; heat maps (colour bar on the right) and scatters
    /// treat it as [`LegendPosition::Auto`].
    Right,
    /// No legend.
    Hidden,
}

/// Shape of a [`Marker`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MarkerShape {
    /// Filled circle.
    #[default]
    Circle,
    /// Filled square.
    Square,
    /// Filled upward triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Diagonal cross.
    Cross,
}

/// A highlighted point (a fold, a bifurcation, the design point), with an optional label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Marker {
    /// Abscissa in data units.
    pub x: f64,
    /// Ordinate in data units.
    pub y: f64,
    /// Text drawn next to the marker (placed so as not to overlap other labels).
    pub label: Option<String>,
    /// Marker shape.
    pub shape: MarkerShape,
    /// Palette index (see [`crate::OKABE_ITO`]); `None` draws black.
    pub color: Option<usize>,
}

/// A vertical reference line across the whole plot (e.g. a resonance Ω = 2ω₁).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct VLine {
    /// Abscissa in data units.
    pub x: f64,
    /// Text drawn near the top of the line.
    pub label: Option<String>,
}

/// A shaded x-interval across the whole plot height (e.g. the operating speed range).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct XBand {
    /// Left edge in data units.
    pub x_min: f64,
    /// Right edge in data units.
    pub x_max: f64,
    /// Text drawn at the top of the band.
    pub label: Option<String>,
}

/// One curve of a [`LineChart`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Series {
    /// Legend entry; empty names are left out of the legend.
    pub name: String,
    /// `(x, y)` points in drawing order. A non-finite coordinate (or y ≤ 0 on a log axis)
    /// breaks the line there. (Serialized with non-finite values as `null`.)
    #[serde(with = "nan_pairs")]
    pub points: Vec<(f64, f64)>,
    /// Stroke style.
    pub style: LineStyle,
    /// Palette index (see [`crate::OKABE_ITO`]); `None` uses the series' position in the chart.
    pub color: Option<usize>,
}

/// A secondary x axis drawn along the top of the plot, a linear function of the primary:
/// x₂ = `scale` · x + `offset` (e.g. Ω below, pinion rpm above). Its ticks are chosen for
/// round x₂ values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SecondaryAxis {
    /// Axis label, with units.
    pub label: String,
    /// x₂ per unit of x (non-zero, finite).
    pub scale: f64,
    /// x₂ at x = 0.
    pub offset: f64,
}

impl Default for SecondaryAxis {
    fn default() -> Self {
        SecondaryAxis {
            label: String::new(),
            scale: 1.0,
            offset: 0.0,
        }
    }
}

impl SecondaryAxis {
    /// x₂ = scale · x (a proportional unit change such as Ω → rpm).
    pub fn proportional(label: impl Into<String>, scale: f64) -> Self {
        SecondaryAxis {
            label: label.into(),
            scale,
            offset: 0.0,
        }
    }
}

/// Curves over a continuous x axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct LineChart {
    /// Title naming the case.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a small margin.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis (only positive y values are drawn).
    pub log_y: bool,
    /// The curves.
    pub series: Vec<Series>,
    /// Highlighted points.
    pub markers: Vec<Marker>,
    /// Vertical reference lines.
    pub vlines: Vec<VLine>,
    /// Shaded x-intervals (operating ranges).
    pub bands: Vec<XBand>,
    /// Legend placement.
    pub legend: LegendPosition,
    /// A secondary x axis along the top (`None`: none).
    pub x2: Option<SecondaryAxis>,
    /// Free text labels (e.g. naming lines at their ends).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub labels: Vec<TextLabel>,
}

impl LineChart {
    /// Re-express the chart in other units: every x (points, markers, reference lines,
    /// bands, fixed range) multiplied by `sx` and every y by `sy` (both finite and > 0), with
    /// new axis labels; the old x units become the secondary axis along the top (x_old =
    /// x_new / sx) labelled `old_x_label`. E.g. Ω → pinion rpm below, Ω above; x → µm.
    pub fn rescaled(
        mut self,
        sx: f64,
        sy: f64,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        old_x_label: impl Into<String>,
    ) -> LineChart {
        let scale2 = |r: &mut Option<(f64, f64)>, k: f64| {
            if let Some((a, b)) = r {
                *a *= k;
                *b *= k;
            }
        };
        for s in &mut self.series {
            for p in &mut s.points {
                p.0 *= sx;
                p.1 *= sy;
            }
        }
        for m in &mut self.markers {
            m.x *= sx;
            m.y *= sy;
        }
        for l in &mut self.labels {
            l.x *= sx;
            l.y *= sy;
        }
        for v in &mut self.vlines {
            v.x *= sx;
        }
        for b in &mut self.bands {
            b.x_min *= sx;
            b.x_max *= sx;
        }
        scale2(&mut self.x_range, sx);
        scale2(&mut self.y_range, sy);
        self.x_label = x_label.into();
        self.y_label = y_label.into();
        self.x2 = Some(SecondaryAxis::proportional(old_x_label, 1.0 / sx));
        self
    }
}

/// Mapping of heat-map values to colours. Values outside `[min, max]` are clamped; non-finite
/// values are drawn in neutral grey.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ColorScale {
    /// Viridis from `min` (dark blue) to `max` (yellow).
    Sequential {
        /// Value drawn darkest.
        min: f64,
        /// Value drawn brightest.
        max: f64,
    },
    /// Blue (`min`) – white (`center`) – red (`max`), e.g. centred on the stability limit
    /// |μ|max = 1. Each half is scaled separately, so `center` need not be the midpoint.
    Diverging {
        /// Value drawn white.
        center: f64,
        /// Value drawn darkest blue.
        min: f64,
        /// Value drawn darkest red.
        max: f64,
    },
}

impl Default for ColorScale {
    fn default() -> Self {
        ColorScale::Sequential { min: 0.0, max: 1.0 }
    }
}

impl ColorScale {
    /// A sequential scale spanning the finite values of `z` (`0..1` if there are none).
    pub fn sequential_from(z: &[f64]) -> Self {
        let (min, max) = finite_extent(z.iter().copied()).unwrap_or((0.0, 1.0));
        let max = if max > min { max } else { min + 1.0 };
        ColorScale::Sequential { min, max }
    }

    /// The `(min, max)` the scale spans.
    pub fn extent(&self) -> (f64, f64) {
        match *self {
            ColorScale::Sequential { min, max } | ColorScale::Diverging { min, max, .. } => {
                (min, max)
            }
        }
    }
}

/// Smallest and largest finite value, if any.
pub(crate) fn finite_extent(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.filter(|x| x.is_finite()).fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
    })
}

/// A curve drawn over a heat map (a traced stability boundary, a transition curve).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Polyline {
    /// `(x, y)` points in data units; non-finite points break the line.
    #[serde(with = "nan_pairs")]
    pub points: Vec<(f64, f64)>,
    /// Stroke style.
    pub style: LineStyle,
    /// Palette index (see [`crate::OKABE_ITO`]); `None` draws black.
    pub color: Option<usize>,
    /// Legend entry; `None` leaves it out of the legend.
    pub label: Option<String>,
    /// Not stroked when its drawn horizontal extent is below this many pixels (0: always
    /// stroked); such overlays are counted in the heat map's [`HeatMap::omitted_note`].
    #[serde(skip_serializing_if = "is_zero")]
    pub skip_below_px: f64,
    /// Stroked 1 px wide (instead of the data-line width) when its drawn horizontal extent
    /// is below this many pixels (0: never).
    #[serde(skip_serializing_if = "is_zero")]
    pub thin_below_px: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Text placed at a data position (centred on it), with a white halo for legibility.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct TextLabel {
    /// Abscissa in data units.
    pub x: f64,
    /// Ordinate in data units.
    pub y: f64,
    /// The text (Unicode: Greek and sub/superscripts render with the embedded font).
    pub text: String,
    /// Placed with collision avoidance: centred on its position if that box is free, else
    /// the nearest free box stacked below or above it (same abscissa, moved into the plot
    /// area where it would stick out); dropped when none is
    /// free (see [`crate::layout()`]). A non-optional label is always drawn, clamped into the
    /// plot area.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub optional: bool,
    /// How many label heights an optional label may move below or above its position
    /// (0: the default, 8).
    #[serde(skip_serializing_if = "is_zero_u8")]
    pub max_shift: u8,
}

fn is_zero_u8(v: &u8) -> bool {
    *v == 0
}

/// A scalar field on a rectilinear grid, drawn as one raster with a colour bar.
///
/// `x` and `y` are the (strictly increasing) cell centres; cell edges lie half-way between
/// neighbouring centres. `z` is stored **x-major**: the value of cell `(ix, iy)` is
/// `z[ix * y.len() + iy]`, so `z.len() == x.len() * y.len()`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct HeatMap {
    /// Title naming the case.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Cell centres along x (`n_x`), strictly increasing.
    pub x: Vec<f64>,
    /// Cell centres along y (`n_y`), strictly increasing.
    pub y: Vec<f64>,
    /// Values, `z[ix * n_y + iy]`; non-finite values are drawn grey (and serialized as
    /// `null`).
    #[serde(with = "nan_values")]
    pub z: Vec<f64>,
    /// Colour scale.
    pub scale: ColorScale,
    /// Label of the colour bar.
    pub colorbar_label: String,
    /// Curves drawn over the map.
    pub overlays: Vec<Polyline>,
    /// Free text labels (e.g. naming instability tongues).
    pub labels: Vec<TextLabel>,
    /// Highlighted points (e.g. the design point).
    pub markers: Vec<Marker>,
    /// x-intervals outlined over the map (operating ranges).
    pub bands: Vec<XBand>,
    /// Legend placement (the legend lists labelled overlays).
    pub legend: LegendPosition,
    /// A secondary x axis along the top (`None`: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x2: Option<SecondaryAxis>,
    /// Legend line added when overlays were left unstroked ([`Polyline::skip_below_px`]);
    /// `{n}` is replaced by their number. Empty: no note.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub omitted_note: String,
}

impl HeatMap {
    /// Re-express the x axis in other units: every x (cell centres, overlays, labels, markers,
    /// bands) multiplied by `sx` (finite, > 0), with a new x label; the old units become the
    /// secondary axis along the top (x_old = x_new / sx) labelled `old_x_label`. E.g. a map
    /// over Ω drawn over pinion rpm, Ω above.
    pub fn rescaled_x(
        mut self,
        sx: f64,
        x_label: impl Into<String>,
        old_x_label: impl Into<String>,
    ) -> HeatMap {
        for v in &mut self.x {
            *v *= sx;
        }
        for o in &mut self.overlays {
            for p in &mut o.points {
                p.0 *= sx;
            }
        }
        for l in &mut self.labels {
            l.x *= sx;
        }
        for m in &mut self.markers {
            m.x *= sx;
        }
        for b in &mut self.bands {
            b.x_min *= sx;
            b.x_max *= sx;
        }
        self.x_label = x_label.into();
        self.x2 = Some(SecondaryAxis::proportional(old_x_label, 1.0 / sx));
        self
    }
}

/// One group of points of a [`Scatter`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct ScatterGroup {
    /// Legend entry; empty names are left out of the legend.
    pub name: String,
    /// `(x, y)` points; non-finite points are skipped.
    #[serde(with = "nan_pairs")]
    pub points: Vec<(f64, f64)>,
    /// Palette index (see [`crate::OKABE_ITO`]); `None` uses the group's position.
    pub color: Option<usize>,
}

/// Many small points (bifurcation diagrams). Large point counts are rasterized into one
/// embedded image, so the SVG stays small.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Scatter {
    /// Title naming the case.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a small margin.
    pub y_range: Option<(f64, f64)>,
    /// The point groups.
    pub groups: Vec<ScatterGroup>,
    /// Side of each point's square in pixels; 0 means the default (2).
    pub point_size: u32,
    /// Highlighted points.
    pub markers: Vec<Marker>,
    /// Shaded x-intervals (operating ranges).
    pub bands: Vec<XBand>,
    /// Legend placement.
    pub legend: LegendPosition,
}

/// A grid of charts under one title, filled row by row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Panels {
    /// Common title.
    pub title: String,
    /// Number of columns (at least 1).
    pub columns: usize,
    /// The charts, row by row.
    pub charts: Vec<Chart>,
}

/// Serde for `Vec<f64>` that writes non-finite values as `null` and reads `null` back as NaN
/// (JSON has no NaN, and a map's z routinely contains failed points).
mod nan_values {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let o: Vec<Option<f64>> = v.iter().map(|x| x.is_finite().then_some(*x)).collect();
        o.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let o: Vec<Option<f64>> = Vec::deserialize(d)?;
        Ok(o.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
    }
}

/// Serde for `Vec<(f64, f64)>` with non-finite coordinates as `null` (see [`nan_values`]).
mod nan_pairs {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    type Pair = (Option<f64>, Option<f64>);

    pub fn serialize<S: Serializer>(v: &[(f64, f64)], s: S) -> Result<S::Ok, S::Error> {
        let f = |x: f64| x.is_finite().then_some(x);
        let o: Vec<Pair> = v.iter().map(|&(x, y)| (f(x), f(y))).collect();
        o.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(f64, f64)>, D::Error> {
        let o: Vec<Pair> = Vec::deserialize(d)?;
        let f = |x: Option<f64>| x.unwrap_or(f64::NAN);
        Ok(o.into_iter().map(|(x, y)| (f(x), f(y))).collect())
    }
}
