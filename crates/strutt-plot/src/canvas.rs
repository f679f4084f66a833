//! Drawing primitives in pixel coordinates on one chart's drawing area: text with halos,
//! styled polylines, markers, the legend, and the common axes frame.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::PlotError;
use crate::geom::{self, Frame, Rect, TickFormat};
use crate::model::{LegendPosition, LineStyle, MarkerShape};
use crate::style::{self, GRID};

/// Converts a plotters drawing error.
pub(crate) fn de<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Drawing(e.to_string())
}

/// Stroke width of data lines in pixels.
const LINE_WIDTH: u32 = 3;
/// Dash pattern (on, off) in pixels.
const DASH: (f64, f64) = (13.0, 8.0);
/// Dot pattern (on, off) in pixels.
const DOT: (f64, f64) = (3.0, 6.0);
/// Legend box padding, sample width and sample–text gap in pixels.
const LEGEND_PAD: f64 = 10.0;
const LEGEND_SAMPLE_W: f64 = 46.0;
const LEGEND_GAP: f64 = 10.0;
/// Gap between the plot area and a legend outside it ([`LegendPosition::Right`]).
pub(crate) const LEGEND_OUTSIDE_GAP: f64 = 16.0;
/// Marker radius in pixels.
const MARKER_R: f64 = 7.0;
/// Downward shift (fraction of the font size) of top-anchored text in bitmaps.
const BITMAP_TOP_SHIFT: f64 = 0.12;
/// Padding around label text inside its halo.
const HALO_PAD: f64 = 3.0;

/// Pixel-level drawing on one chart's area (coordinates relative to the area).
pub(crate) struct Canvas<'a, DB: DrawingBackend> {
    /// The chart's drawing area.
    pub area: &'a DrawingArea<DB, Shift>,
    /// Drawing into a bitmap (PNG): thick lines are stamped with a square brush instead of
    /// plotters' outline polygon, which breaks up on dense zig-zag curves.
    pub bitmap: bool,
}

/// A legend entry's sample.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Sample {
    /// A line stroked in the given style.
    Line(LineStyle, RGBColor),
    /// A filled square (scatter groups).
    Square(RGBColor),
    /// No sample: a note in the legend's text column.
    Note,
}

fn ip((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

impl<DB: DrawingBackend> Canvas<'_, DB> {
    /// Width and height of `s` in `st`.
    pub fn text_size(&self, s: &str, st: &TextStyle) -> Result<(f64, f64), PlotError> {
        if s.is_empty() {
            return Ok((0.0, 0.0));
        }
        let (w, h) = self.area.estimate_text_size(s, st).map_err(de)?;
        Ok((w as f64, h as f64))
    }

    /// Draws `s` with its top-left corner at `(x, y)`.
    pub fn text_at(&self, s: &str, (x, y): (f64, f64), st: &TextStyle) -> Result<(), PlotError> {
        // plotters' ab_glyph rasterizer puts the baseline at half the font size below a
        // top anchor, ~12 % of the size higher than the SVG backend's 0.76 em; compensate
        // so text sits centred in its halo in PNG as in SVG.
        let y = if self.bitmap && matches!(st.font.get_transform(), FontTransform::None) {
            y + BITMAP_TOP_SHIFT * st.font.get_size()
        } else {
            y
        };
        let st = st.clone().pos(Pos::new(HPos::Left, VPos::Top));
        self.area
            .draw(&Text::new(s.to_string(), ip((x, y)), st))
            .map_err(de)
    }

    /// Draws `s` anchored at `(x, y)` with the given alignment.
    pub fn text_anchored(
        &self,
        s: &str,
        (x, y): (f64, f64),
        st: &TextStyle,
        h: HPos,
        v: VPos,
    ) -> Result<(), PlotError> {
        let st = st.clone().pos(Pos::new(h, v));
        self.area
            .draw(&Text::new(s.to_string(), ip((x, y)), st))
            .map_err(de)
    }

    /// The halo box a label of size `(w, h)` needs.
    pub fn halo_size((w, h): (f64, f64)) -> (f64, f64) {
        (w + 2.0 * HALO_PAD, h + 2.0 * HALO_PAD)
    }

    /// Draws a label inside its halo box `r` (white, slightly transparent).
    pub fn halo_text(&self, s: &str, r: &Rect, st: &TextStyle) -> Result<(), PlotError> {
        self.fill(r, &WHITE.mix(0.82))?;
        self.text_at(s, (r.x0 + HALO_PAD, r.y0 + HALO_PAD), st)
    }

    /// Fills a rectangle.
    pub fn fill<C: Color>(&self, r: &Rect, c: &C) -> Result<(), PlotError> {
        self.area
            .draw(&Rectangle::new(
                [ip((r.x0, r.y0)), ip((r.x1, r.y1))],
                c.filled(),
            ))
            .map_err(de)
    }

    /// Outlines a rectangle.
    pub fn outline<C: Color>(&self, r: &Rect, c: &C, w: u32) -> Result<(), PlotError> {
        self.area
            .draw(&Rectangle::new(
                [ip((r.x0, r.y0)), ip((r.x1, r.y1))],
                c.stroke_width(w),
            ))
            .map_err(de)
    }

    /// Strokes a pixel polyline.
    pub fn path(&self, pts: &[(f64, f64)], c: &RGBColor, w: u32) -> Result<(), PlotError> {
        if pts.len() < 2 {
            return Ok(());
        }
        if self.bitmap && w > 1 {
            let v = simplify(pts, 0.0);
            // A w × w square brush: the same 1-px path, shifted.
            let lo = -((w as i32 - 1) / 2);
            for dx in lo..lo + w as i32 {
                for dy in lo..lo + w as i32 {
                    let shifted: Vec<(i32, i32)> =
                        v.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
                    self.area
                        .draw(&PathElement::new(shifted, c.stroke_width(1)))
                        .map_err(de)?;
                }
            }
            return Ok(());
        }
        let v = simplify(pts, SVG_VERTEX_GAP);
        self.area
            .draw(&PathElement::new(v, c.stroke_width(w)))
            .map_err(de)
    }

    /// Strokes a pixel polyline (already clipped) in a line style.
    pub fn styled_run(
        &self,
        run: &[(f64, f64)],
        ls: LineStyle,
        c: &RGBColor,
    ) -> Result<(), PlotError> {
        self.styled_run_w(run, ls, c, LINE_WIDTH)
    }

    /// [`Canvas::styled_run`] with stroke width `w` (dashes and dots keep their pattern).
    pub fn styled_run_w(
        &self,
        run: &[(f64, f64)],
        ls: LineStyle,
        c: &RGBColor,
        w: u32,
    ) -> Result<(), PlotError> {
        match ls {
            LineStyle::Solid => self.path(run, c, w),
            // The bitmap brush lengthens every piece by its width − 1, so shorten the "on"
            // part to keep the same look as the SVG's butt-capped strokes.
            LineStyle::Dashed if self.bitmap && w > 1 => {
                dash_each(self, run, (DASH.0 - 2.0, DASH.1 + 2.0), c, w)
            }
            LineStyle::Dotted if self.bitmap && w > 1 => {
                dash_each(self, run, (0.5, DOT.0 + DOT.1 - 0.5), c, w)
            }
            LineStyle::Dashed => dash_each(self, run, DASH, c, w),
            LineStyle::Dotted => dash_each(self, run, DOT, c, w),
            LineStyle::Points(r) => {
                for &p in run {
                    self.dot(p, r, c)?;
                }
                Ok(())
            }
        }
    }

    /// Draws data points as a styled line: mapped, broken at gaps, clipped to the plot area.
    pub fn data_line(
        &self,
        frame: &Frame,
        pts: &[(f64, f64)],
        ls: LineStyle,
        c: &RGBColor,
    ) -> Result<(), PlotError> {
        self.data_line_w(frame, pts, ls, c, LINE_WIDTH)
    }

    /// [`Canvas::data_line`] with stroke width `w`.
    pub fn data_line_w(
        &self,
        frame: &Frame,
        pts: &[(f64, f64)],
        ls: LineStyle,
        c: &RGBColor,
        w: u32,
    ) -> Result<(), PlotError> {
        if let LineStyle::Points(r) = ls {
            for p in pts.iter().filter_map(|&p| frame.px(p)) {
                if frame.rect.contains(p) {
                    self.dot(p, r, c)?;
                }
            }
            return Ok(());
        }
        for run in geom::clipped_runs(frame, pts) {
            self.styled_run_w(&run, ls, c, w)?;
        }
        Ok(())
    }

    /// A filled circle.
    pub fn dot(&self, p: (f64, f64), r: f64, c: &RGBColor) -> Result<(), PlotError> {
        let r = r.max(0.5);
        self.area
            .draw(&Circle::new(ip(p), r.round().max(1.0) as u32, c.filled()))
            .map_err(de)
    }

    /// Draws a marker with a white outline so it shows on any background.
    pub fn marker(&self, p: (f64, f64), shape: MarkerShape, c: &RGBColor) -> Result<(), PlotError> {
        let white = RGBColor(255, 255, 255);
        self.marker_shape(p, shape, MARKER_R + 2.0, &white, LINE_WIDTH + 3)?;
        self.marker_shape(p, shape, MARKER_R, c, LINE_WIDTH)
    }

    fn marker_shape(
        &self,
        (x, y): (f64, f64),
        shape: MarkerShape,
        r: f64,
        c: &RGBColor,
        w: u32,
    ) -> Result<(), PlotError> {
        let poly = |pts: Vec<(f64, f64)>| {
            let v: Vec<(i32, i32)> = pts.into_iter().map(ip).collect();
            self.area.draw(&Polygon::new(v, c.filled())).map_err(de)
        };
        match shape {
            MarkerShape::Circle => self.dot((x, y), r, c),
            MarkerShape::Square => {
                let s = r * 0.9;
                self.fill(&Rect::at(x - s, y - s, 2.0 * s, 2.0 * s), c)
            }
            MarkerShape::Triangle => poly(vec![
                (x, y - 1.2 * r),
                (x + 1.1 * r, y + 0.8 * r),
                (x - 1.1 * r, y + 0.8 * r),
            ]),
            MarkerShape::Diamond => poly(vec![
                (x, y - 1.25 * r),
                (x + r, y),
                (x, y + 1.25 * r),
                (x - r, y),
            ]),
            MarkerShape::Cross => {
                let s = r * 0.9;
                self.path(&[(x - s, y - s), (x + s, y + s)], c, w)?;
                self.path(&[(x - s, y + s), (x + s, y - s)], c, w)
            }
        }
    }

    /// Candidate label boxes around a marker at `p`, in order of preference.
    pub fn around(p: (f64, f64), (w, h): (f64, f64)) -> Vec<Rect> {
        let d = MARKER_R + 5.0;
        let (x, y) = p;
        vec![
            Rect::at(x + d, y - d - h + 4.0, w, h),
            Rect::at(x + d, y + d - 4.0, w, h),
            Rect::at(x - d - w, y - d - h + 4.0, w, h),
            Rect::at(x - d - w, y + d - 4.0, w, h),
            Rect::at(x - w / 2.0, y - d - h - 2.0, w, h),
            Rect::at(x - w / 2.0, y + d + 2.0, w, h),
            Rect::at(x + d, y - h / 2.0, w, h),
            Rect::at(x - d - w, y - h / 2.0, w, h),
        ]
    }

    /// Width and height of the legend box of `entries`.
    pub fn legend_size(&self, entries: &[(String, Sample)]) -> Result<(f64, f64), PlotError> {
        let st = style::text(style::LEGEND_SIZE);
        let mut tw = 0.0f64;
        let mut th = 0.0f64;
        for (name, _) in entries {
            let (w, h) = self.text_size(name, &st)?;
            tw = tw.max(w);
            th = th.max(h);
        }
        let row = th + 10.0;
        Ok((
            LEGEND_PAD + LEGEND_SAMPLE_W + LEGEND_GAP + tw + LEGEND_PAD,
            LEGEND_PAD + row * entries.len() as f64 + LEGEND_PAD - 10.0,
        ))
    }

    /// Places and draws the legend; returns its box.
    ///
    /// `Auto` picks the inside corner covering the fewest of `occupancy` pixels (data drawn)
    /// and overlapping none of `taken` (labels already placed); `Right` puts it outside the
    /// plot area, to its right (the caller reserved [`LEGEND_OUTSIDE_GAP`] + its width).
    pub fn legend(
        &self,
        frame: &Frame,
        entries: &[(String, Sample)],
        pos: LegendPosition,
        occupancy: &[(f64, f64)],
        taken: &mut Vec<Rect>,
    ) -> Result<(), PlotError> {
        if entries.is_empty() || pos == LegendPosition::Hidden {
            return Ok(());
        }
        let st = style::text(style::LEGEND_SIZE);
        let pad = LEGEND_PAD;
        let sample_w = LEGEND_SAMPLE_W;
        let gap = LEGEND_GAP;
        let mut th = 0.0f64;
        for (name, _) in entries {
            th = th.max(self.text_size(name, &st)?.1);
        }
        let row = th + 10.0;
        let (bw, bh) = self.legend_size(entries)?;
        let inset = 12.0;
        let r = frame.rect;
        let corner = |p: LegendPosition| match p {
            LegendPosition::UpperLeft => Rect::at(r.x0 + inset, r.y0 + inset, bw, bh),
            LegendPosition::LowerLeft => Rect::at(r.x0 + inset, r.y1 - inset - bh, bw, bh),
            LegendPosition::LowerRight => Rect::at(r.x1 - inset - bw, r.y1 - inset - bh, bw, bh),
            LegendPosition::Right => Rect::at(r.x1 + LEGEND_OUTSIDE_GAP, r.y0, bw, bh),
            _ => Rect::at(r.x1 - inset - bw, r.y0 + inset, bw, bh),
        };
        let b = if pos == LegendPosition::Auto {
            let order = [
                LegendPosition::UpperRight,
                LegendPosition::UpperLeft,
                LegendPosition::LowerRight,
                LegendPosition::LowerLeft,
            ];
            let score = |c: &Rect| {
                let hit = c.inflate(4.0);
                let pts = occupancy.iter().filter(|p| hit.contains(**p)).count();
                let clash = taken.iter().filter(|t| t.overlaps(c)).count();
                pts + 100_000 * clash
            };
            let mut best = corner(order[0]);
            let mut best_score = score(&best);
            for &o in &order[1..] {
                let c = corner(o);
                let s = score(&c);
                if s < best_score {
                    best = c;
                    best_score = s;
                }
            }
            best
        } else {
            corner(pos)
        };
        crate::layout::with_current(|l| l.legend = Some(b.into()));
        taken.push(b);
        self.fill(&b, &WHITE.mix(0.92))?;
        self.outline(&b, &RGBColor(0x88, 0x88, 0x88), 1)?;
        for (i, (name, sample)) in entries.iter().enumerate() {
            let cy = b.y0 + pad + row * i as f64 + th / 2.0;
            let sx = b.x0 + pad;
            match *sample {
                Sample::Line(LineStyle::Points(rad), c) => {
                    self.dot((sx + sample_w / 2.0, cy), rad.max(3.0), &c)?;
                }
                Sample::Line(ls, c) => {
                    self.styled_run(&[(sx, cy), (sx + sample_w, cy)], ls, &c)?;
                }
                Sample::Square(c) => {
                    self.fill(
                        &Rect::at(sx + sample_w / 2.0 - 6.0, cy - 6.0, 12.0, 12.0),
                        &c,
                    )?;
                }
                Sample::Note => {}
            }
            self.text_at(name, (sx + sample_w + gap, cy - th / 2.0), &st)?;
        }
        Ok(())
    }
}

/// Smallest distance in pixels between consecutive vertices of a vector path; closer
/// vertices only bloat the SVG.
const SVG_VERTEX_GAP: f64 = 0.75;

/// Integer vertices, dropping those closer than `gap` to the last kept one (the end point is
/// always kept).
fn simplify(pts: &[(f64, f64)], gap: f64) -> Vec<(i32, i32)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
    for (k, &p) in pts.iter().enumerate() {
        let last = k + 1 == pts.len();
        match out.last() {
            Some(&q) if !last && (p.0 - q.0).hypot(p.1 - q.1) < gap => {}
            Some(&q) if last && out.len() > 1 && (p.0 - q.0).hypot(p.1 - q.1) < gap => {
                *out.last_mut().expect("non-empty") = p;
            }
            _ => out.push(p),
        }
    }
    let mut v: Vec<(i32, i32)> = out.into_iter().map(ip).collect();
    v.dedup();
    if v.len() == 1 {
        v.push(v[0]);
    }
    v
}

fn dash_each<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    run: &[(f64, f64)],
    (on, off): (f64, f64),
    c: &RGBColor,
    w: u32,
) -> Result<(), PlotError> {
    for d in geom::dash(run, on, off) {
        cv.path(&d, c, w)?;
    }
    Ok(())
}

/// Points every few pixels along the drawn runs, for legend placement.
pub(crate) fn occupancy(frame: &Frame, pts: &[(f64, f64)], out: &mut Vec<(f64, f64)>) {
    const STEP: f64 = 6.0;
    for run in geom::clipped_runs(frame, pts) {
        for w in run.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let n = (len / STEP).ceil().max(1.0) as usize;
            out.extend((0..n).map(|k| {
                let t = k as f64 / n as f64;
                (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
            }));
        }
        if let Some(&l) = run.last() {
            out.push(l);
        }
    }
    // Isolated points (Points style or a run of one) still count.
    out.extend(
        pts.iter()
            .filter_map(|&p| frame.px(p))
            .filter(|p| frame.rect.contains(*p)),
    );
}

/// What the common axes frame needs to know.
pub(crate) struct AxesSpec<'s> {
    /// Title, drawn bold above the plot.
    pub title: &'s str,
    /// Title size (shrunk further if the title is too wide).
    pub title_size: f64,
    /// x-axis description.
    pub x_label: &'s str,
    /// y-axis description.
    pub y_label: &'s str,
    /// Data x range.
    pub x: (f64, f64),
    /// Data y range.
    pub y: (f64, f64),
    /// Logarithmic y.
    pub log_y: bool,
    /// Draw grid lines (off for rasters, which draw their own or none).
    pub grid: bool,
    /// Extra room to the right of the plot area (colour bar), in pixels.
    pub right_reserve: f64,
    /// A secondary x axis along the top.
    pub x2: Option<&'s crate::model::SecondaryAxis>,
}

/// Number of tick labels that fit along `len` pixels at `spacing` pixels each.
fn n_ticks(len: f64, spacing: f64) -> usize {
    ((len / spacing).floor() as usize).clamp(3, 12)
}

/// Builds the chart (title, axes, tick labels, optional grid) and returns its [`Frame`].
///
/// `underlay` runs after the layout is known but before the axes are drawn, so rasters go
/// beneath the axis lines.
pub(crate) fn with_axes<DB, F>(
    cv: &Canvas<DB>,
    spec: &AxesSpec,
    underlay: F,
) -> Result<Frame, PlotError>
where
    DB: DrawingBackend,
    F: FnOnce(&Frame, &[f64], &[f64]) -> Result<(), PlotError>,
{
    let (w, h) = cv.area.dim_in_pixel();
    let (w, h) = (w as f64, h as f64);
    let nx = n_ticks(w - 220.0 - spec.right_reserve, 95.0);
    let ny = n_ticks(h - 200.0, 70.0);
    let x_ticks = geom::linear_ticks(spec.x.0, spec.x.1, nx);
    let xf = TickFormat::for_ticks(&x_ticks);
    let y_ticks = if spec.log_y {
        let c: plotters::coord::combinators::LogCoord<f64> =
            (spec.y.0..spec.y.1).log_scale().into();
        use plotters::coord::ranged1d::Ranged;
        c.key_points(ny)
    } else {
        geom::linear_ticks(spec.y.0, spec.y.1, ny)
    };
    let yf = TickFormat::for_ticks(&y_ticks);
    let log_y = spec.log_y;
    let x_fmt = move |v: &f64| xf.label(*v);
    let y_fmt = move |v: &f64| {
        if log_y {
            geom::fmt_log(*v)
        } else {
            yf.label(*v)
        }
    };

    let tick = style::text(style::TICK_SIZE);
    let axis = style::text(style::AXIS_SIZE);
    let mut ytw = 0.0f64;
    for t in &y_ticks {
        ytw = ytw.max(cv.text_size(&y_fmt(t), &tick)?.0);
    }
    let (_, tick_h) = cv.text_size("0.9", &tick)?;
    let (_, desc_h) = cv.text_size("Ωg", &axis)?;
    let last_xw = x_ticks
        .last()
        .map(|t| cv.text_size(&x_fmt(t), &tick).map(|s| s.0))
        .transpose()?
        .unwrap_or(0.0);
    let y_area = ytw
        + 16.0
        + if spec.y_label.is_empty() {
            0.0
        } else {
            desc_h + 14.0
        };
    let x_area = tick_h
        + 16.0
        + if spec.x_label.is_empty() {
            0.0
        } else {
            desc_h + 14.0
        };

    let mut title_style = style::bold(spec.title_size);
    if !spec.title.is_empty() {
        let (tw, _) = cv.text_size(spec.title, &title_style)?;
        let avail = w - 40.0;
        if tw > avail {
            let size = (spec.title_size * avail / tw).max(16.0);
            title_style = style::bold(size);
        }
    }

    let mut b = ChartBuilder::on(cv.area);
    // With room reserved on the right (colour bar, outside legend) the title is centred on
    // the whole chart by hand (plotters would centre it on the narrowed area and clip it).
    let own_title = spec.right_reserve > 0.0 && !spec.title.is_empty();
    let mut top = 14.0;
    if own_title {
        let (tw, th) = cv.text_size(spec.title, &title_style)?;
        let tx = ((w - tw) / 2.0).max(4.0);
        cv.text_at(spec.title, (tx, 10.0), &title_style)?;
        top += th + 8.0;
    } else if !spec.title.is_empty() {
        b.caption(spec.title, title_style);
    }
    b.margin_top(top as u32)
        .margin_left(14)
        .margin_bottom(10)
        .margin_right((spec.right_reserve + (last_xw / 2.0 + 10.0).max(26.0)) as u32)
        .x_label_area_size(x_area as u32)
        .y_label_area_size(y_area as u32);
    let x2 = spec
        .x2
        .filter(|a| a.scale.is_finite() && a.scale != 0.0 && a.offset.is_finite());
    if x2.is_some() {
        b.top_x_label_area_size((x_area + 6.0) as u32);
    }

    let base = cv.area.get_base_pixel();
    let finish = |pr: (std::ops::Range<i32>, std::ops::Range<i32>)| {
        let (xr, yr) = pr;
        Frame {
            rect: Rect {
                x0: (xr.start - base.0) as f64,
                x1: (xr.end - base.0) as f64,
                y0: (yr.start - base.1) as f64,
                y1: (yr.end - base.1) as f64,
            },
            x: spec.x,
            y: spec.y,
            log_y: spec.log_y,
        }
    };

    macro_rules! mesh {
        ($chart:expr, $frame:expr) => {{
            let mut m = $chart.configure_mesh();
            m.x_labels(nx)
                .y_labels(ny)
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .label_style(tick.clone())
                .axis_desc_style(axis.clone())
                .x_desc(spec.x_label)
                .y_desc(spec.y_label)
                .axis_style(BLACK.stroke_width(1))
                .bold_line_style(GRID.stroke_width(1))
                .light_line_style(TRANSPARENT)
                .max_light_lines(0)
                .set_all_tick_mark_size(6);
            if !spec.grid {
                m.disable_mesh();
            }
            m.draw().map_err(de)?;
        }};
    }

    let frame = if spec.log_y {
        let mut chart = b
            .build_cartesian_2d(spec.x.0..spec.x.1, (spec.y.0..spec.y.1).log_scale())
            .map_err(de)?;
        let frame = finish(chart.plotting_area().get_pixel_range());
        underlay(&frame, &x_ticks, &y_ticks)?;
        mesh!(chart, frame);
        frame
    } else {
        let mut chart = b
            .build_cartesian_2d(spec.x.0..spec.x.1, spec.y.0..spec.y.1)
            .map_err(de)?;
        let frame = finish(chart.plotting_area().get_pixel_range());
        underlay(&frame, &x_ticks, &y_ticks)?;
        mesh!(chart, frame);
        frame
    };
    if let Some(a) = x2 {
        // plotters repeats the primary tick labels in the top label area: clear it first.
        let r = &frame.rect;
        cv.fill(
            &Rect {
                x0: r.x0 - 0.5 * last_xw - 30.0,
                x1: r.x1 + 0.5 * last_xw + 30.0,
                y0: r.y0 - x_area - 14.0,
                y1: r.y0 - 1.0,
            },
            &WHITE,
        )?;
        secondary_x(cv, &frame, a, nx, &tick, &axis, tick_h)?;
    }
    Ok(frame)
}

/// Ticks, tick labels and the label of a secondary x axis along the top of `frame`.
fn secondary_x<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    frame: &Frame,
    a: &crate::model::SecondaryAxis,
    nx: usize,
    tick: &TextStyle,
    axis: &TextStyle,
    tick_h: f64,
) -> Result<(), PlotError> {
    let (u0, u1) = (
        a.scale * frame.x.0 + a.offset,
        a.scale * frame.x.1 + a.offset,
    );
    let (lo, hi) = (u0.min(u1), u0.max(u1));
    let ticks = geom::linear_ticks(lo, hi, nx);
    let tf = TickFormat::for_ticks(&ticks);
    let r = &frame.rect;
    cv.path(&[(r.x0, r.y0), (r.x1, r.y0)], &BLACK, 1)?;
    for &t in &ticks {
        let x = (t - a.offset) / a.scale;
        let px = r.x0 + (x - frame.x.0) / (frame.x.1 - frame.x.0) * r.w();
        if px < r.x0 - 0.5 || px > r.x1 + 0.5 {
            continue;
        }
        cv.path(&[(px, r.y0), (px, r.y0 - 6.0)], &BLACK, 1)?;
        cv.text_anchored(
            &tf.label(t),
            (px, r.y0 - 9.0),
            tick,
            HPos::Center,
            VPos::Bottom,
        )?;
    }
    if !a.label.is_empty() {
        cv.text_anchored(
            &a.label,
            (0.5 * (r.x0 + r.x1), r.y0 - 9.0 - tick_h - 8.0),
            axis,
            HPos::Center,
            VPos::Bottom,
        )?;
    }
    Ok(())
}
