//! The chart kinds, each drawn onto a plotters drawing area.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, VPos};

use crate::PlotError;
use crate::canvas::{self, AxesSpec, Canvas, Sample, de, with_axes};
use crate::geom::{self, Frame, Rect};
use crate::layout::LabelKind;
use crate::model::{
    Chart, ColorScale, HeatMap, LegendPosition, LineChart, Marker, Panels, Scatter, TextLabel,
    VLine, XBand, finite_extent,
};
use crate::style::{self, BAND_EDGE, BAND_FILL, GRID, palette, palette_or_black};

/// Above this many points a scatter is drawn as one embedded raster instead of vector squares.
pub(crate) const VECTOR_POINT_LIMIT: usize = 2000;
/// Title size of the charts inside a [`Panels`] grid.
const PANEL_TITLE_SIZE: f64 = 25.0;
/// Relative margin added above and below auto-fitted y data.
const Y_PAD: f64 = 0.05;

/// Draws any chart onto `area` (already filled white).
pub(crate) fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
    title_size: f64,
    bitmap: bool,
) -> Result<(), PlotError> {
    match chart {
        Chart::Line(c) => draw_line(area, c, title_size, bitmap),
        Chart::Heat(c) => draw_heat(area, c, title_size, bitmap),
        Chart::Scatter(c) => draw_scatter(area, c, title_size, bitmap),
        Chart::Panels(p) => draw_panels(area, p, bitmap),
    }
}

fn invalid(msg: impl Into<String>) -> PlotError {
    PlotError::InvalidInput(msg.into())
}

/// Checks an explicit range.
fn check_range(name: &str, r: (f64, f64), log: bool) -> Result<(f64, f64), PlotError> {
    if !(r.0.is_finite() && r.1.is_finite() && r.0 < r.1) {
        return Err(invalid(format!(
            "{name} must be finite with lo < hi, got ({}, {})",
            r.0, r.1
        )));
    }
    if log && r.0 <= 0.0 {
        return Err(invalid(format!(
            "{name} on a log axis must be positive, got ({}, {})",
            r.0, r.1
        )));
    }
    Ok(r)
}

/// Range fitted to data: `x` exact, `y` padded.
fn fit(ext: Option<(f64, f64)>, pad: bool, log: bool) -> (f64, f64) {
    let Some((lo, hi)) = ext else {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    };
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let (a, b) = if b - a < 1e-9 {
            (a - 0.5, b + 0.5)
        } else {
            (a, b)
        };
        let p = if pad { Y_PAD * (b - a) } else { 0.0 };
        (10f64.powf(a - p), 10f64.powf(b + p))
    } else {
        let span = hi - lo;
        if span <= 1e-12 * lo.abs().max(1e-300) || span == 0.0 {
            let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            return (lo - d, hi + d);
        }
        let p = if pad { Y_PAD * span } else { 0.0 };
        (lo - p, hi + p)
    }
}

fn axis_range(
    name: &str,
    fixed: Option<(f64, f64)>,
    data: Option<(f64, f64)>,
    pad: bool,
    log: bool,
) -> Result<(f64, f64), PlotError> {
    match fixed {
        Some(r) => check_range(name, r, log),
        None => Ok(fit(data, pad, log)),
    }
}

/// Draws shaded bands into the plot area (before the grid).
fn band_fills<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    bands: &[XBand],
) -> Result<(), PlotError> {
    for b in bands {
        if let Some(r) = band_rect(f, b) {
            cv.fill(&r, &BAND_FILL)?;
        }
    }
    Ok(())
}

fn band_rect(f: &Frame, b: &XBand) -> Option<Rect> {
    if !(b.x_min.is_finite() && b.x_max.is_finite()) {
        return None;
    }
    let (a, c) = (f.px_x(b.x_min.min(b.x_max)), f.px_x(b.x_min.max(b.x_max)));
    let (a, c) = (a.max(f.rect.x0), c.min(f.rect.x1));
    (c > a).then_some(Rect {
        x0: a,
        x1: c,
        y0: f.rect.y0,
        y1: f.rect.y1,
    })
}

/// Band edges (dashed) for backgrounds a fill would hide (heat maps).
fn band_edges<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    bands: &[XBand],
) -> Result<(), PlotError> {
    for b in bands {
        if let Some(r) = band_rect(f, b) {
            for x in [r.x0, r.x1] {
                for d in geom::dash(&[(x, r.y0), (x, r.y1)], 10.0, 6.0) {
                    cv.path(&d, &RGBColor(0, 0, 0), 2)?;
                }
            }
        }
    }
    Ok(())
}

/// Colour of vertical reference lines.
const VLINE: RGBColor = RGBColor(0x55, 0x55, 0x55);

/// Vertical reference lines (dashed grey), drawn beneath the data.
fn vline_strokes<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    vlines: &[VLine],
) -> Result<(), PlotError> {
    for v in vlines {
        let x = f.px_x(v.x);
        if !v.x.is_finite() || x < f.rect.x0 || x > f.rect.x1 {
            continue;
        }
        for d in geom::dash(&[(x, f.rect.y0), (x, f.rect.y1)], 6.0, 5.0) {
            cv.path(&d, &VLINE, 2)?;
        }
    }
    Ok(())
}

/// Band labels (top of the band) and vertical-line labels, drawn above the data.
fn band_and_vline_labels<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    bands: &[XBand],
    vlines: &[VLine],
    taken: &mut Vec<Rect>,
) -> Result<(), PlotError> {
    let st = style::text(style::NOTE_SIZE).color(&BAND_EDGE);
    for b in bands {
        let (Some(r), Some(label)) = (band_rect(f, b), b.label.as_deref()) else {
            continue;
        };
        let sz = Canvas::<DB>::halo_size(cv.text_size(label, &st)?);
        let cx = (r.x0 + r.x1) / 2.0 - sz.0 / 2.0;
        let cands: Vec<Rect> = (0..4)
            .map(|k| Rect::at(cx, f.rect.y0 + 6.0 + k as f64 * (sz.1 + 2.0), sz.0, sz.1))
            .collect();
        let at = geom::place(&cands, &f.rect, taken);
        crate::layout::label(label, LabelKind::Reference, Some(at));
        cv.halo_text(label, &at, &st)?;
    }
    let st = style::text(style::NOTE_SIZE).color(&VLINE);
    for v in vlines {
        let x = f.px_x(v.x);
        if !v.x.is_finite() || x < f.rect.x0 || x > f.rect.x1 {
            continue;
        }
        if let Some(label) = v.label.as_deref() {
            let sz = Canvas::<DB>::halo_size(cv.text_size(label, &st)?);
            let mut cands = Vec::new();
            for k in 0..4 {
                let y = f.rect.y0 + 6.0 + k as f64 * (sz.1 + 2.0);
                cands.push(Rect::at(x + 4.0, y, sz.0, sz.1));
                cands.push(Rect::at(x - 4.0 - sz.0, y, sz.0, sz.1));
            }
            let at = geom::place(&cands, &f.rect, taken);
            crate::layout::label(label, LabelKind::Reference, Some(at));
            cv.halo_text(label, &at, &st)?;
        }
    }
    Ok(())
}

/// Marker symbols.
fn markers<DB: DrawingBackend>(cv: &Canvas<DB>, f: &Frame, ms: &[Marker]) -> Result<(), PlotError> {
    for m in ms {
        if let Some(p) = f.px((m.x, m.y))
            && f.rect.contains(p)
        {
            cv.marker(p, m.shape, &palette_or_black(m.color))?;
            crate::layout::with_current(|l| l.markers.push(p));
        }
    }
    Ok(())
}

/// The markers' own boxes, obstacles for every label placed after them.
fn marker_obstacles(f: &Frame, ms: &[Marker], taken: &mut Vec<Rect>) {
    taken.extend(
        ms.iter()
            .filter_map(|m| f.px((m.x, m.y)))
            .filter(|p| f.rect.contains(*p))
            .map(|(x, y)| Rect::at(x - 9.0, y - 9.0, 18.0, 18.0)),
    );
}

/// Marker labels, placed to avoid everything in `taken` (the markers themselves included:
/// see [`marker_obstacles`]).
fn marker_labels<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    ms: &[Marker],
    taken: &mut Vec<Rect>,
) -> Result<(), PlotError> {
    let st = style::text(style::NOTE_SIZE);
    for m in ms {
        let (Some(p), Some(label)) = (f.px((m.x, m.y)), m.label.as_deref()) else {
            continue;
        };
        if !f.rect.contains(p) || label.is_empty() {
            continue;
        }
        let sz = Canvas::<DB>::halo_size(cv.text_size(label, &st)?);
        // The ring around the marker (a label further away would name the wrong one); a
        // label that fits nowhere there is dropped (recorded in the layout).
        let cands = Canvas::<DB>::around(p, sz);
        match geom::place_free(&cands, &f.rect, taken) {
            Some(at) => {
                crate::layout::label(label, LabelKind::Marker, Some(at));
                cv.halo_text(label, &at, &st)?;
            }
            None => crate::layout::label(label, LabelKind::Marker, None),
        }
    }
    Ok(())
}

/// Free text labels centred on their data position (clamped into the plot area).
fn text_labels<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    f: &Frame,
    labels: &[TextLabel],
    taken: &mut Vec<Rect>,
) -> Result<(), PlotError> {
    let st = style::text(style::NOTE_SIZE);
    for l in labels {
        let Some((x, y)) = f.px((l.x, l.y)) else {
            continue;
        };
        if l.text.is_empty() {
            continue;
        }
        let (w, h) = Canvas::<DB>::halo_size(cv.text_size(&l.text, &st)?);
        let centred = Rect::at(x - w / 2.0, y - h / 2.0, w, h);
        if l.optional {
            // Centred, else stacked below / above at the same abscissa; dropped if no box
            // is free.
            // (Each moved into the plot area as little as possible, so a label anchored near
            // an edge still fits.)
            let mut cands = vec![centred.clamped_into(&f.rect)];
            let stack = if l.max_shift == 0 {
                TEXT_STACK
            } else {
                l.max_shift as usize
            };
            for k in 1..=stack {
                for sgn in [1.0, -1.0] {
                    let d = sgn * k as f64 * (h + 2.0);
                    cands.push(Rect::at(centred.x0, centred.y0 + d, w, h).clamped_into(&f.rect));
                }
            }
            match geom::place_free(&cands, &f.rect, taken) {
                Some(r) => {
                    crate::layout::label(&l.text, LabelKind::Text, Some(r));
                    cv.halo_text(&l.text, &r, &st)?;
                }
                None => crate::layout::label(&l.text, LabelKind::Text, None),
            }
            continue;
        }
        let r = centred.clamped_into(&f.rect);
        taken.push(r);
        crate::layout::label(&l.text, LabelKind::Text, Some(r));
        cv.halo_text(&l.text, &r, &st)?;
    }
    Ok(())
}

/// How many label heights an optional text label may move below or above its position by
/// default.
const TEXT_STACK: usize = 8;

fn frame_box<DB: DrawingBackend>(cv: &Canvas<DB>, f: &Frame) -> Result<(), PlotError> {
    cv.outline(&f.rect, &BLACK, 1)
}

fn draw_line<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &LineChart,
    title_size: f64,
    bitmap: bool,
) -> Result<(), PlotError> {
    let cv = Canvas { area, bitmap };
    let log = c.log_y;
    let drawable = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite() && (!log || y > 0.0);
    let pts = || {
        c.series
            .iter()
            .flat_map(|s| s.points.iter())
            .copied()
            .chain(c.markers.iter().map(|m| (m.x, m.y)))
            .filter(drawable)
    };
    let x_ext = finite_extent(
        pts()
            .map(|p| p.0)
            .chain(c.vlines.iter().map(|v| v.x))
            .chain(c.bands.iter().flat_map(|b| [b.x_min, b.x_max])),
    );
    let x = axis_range("x_range", c.x_range, x_ext, false, false)?;
    // Fit y only to points inside the x range.
    let y_ext = finite_extent(pts().filter(|p| p.0 >= x.0 && p.0 <= x.1).map(|p| p.1));
    let y = axis_range("y_range", c.y_range, y_ext, true, log)?;

    let entries: Vec<(String, Sample)> = c
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.name.is_empty())
        .map(|(i, s)| {
            (
                s.name.clone(),
                Sample::Line(s.style, palette(s.color.unwrap_or(i))),
            )
        })
        .collect();
    let right_reserve = outside_legend_reserve(&cv, &entries, c.legend)?;
    let spec = AxesSpec {
        title: &c.title,
        title_size,
        x_label: &c.x_label,
        y_label: &c.y_label,
        x,
        y,
        log_y: log,
        grid: true,
        right_reserve,
        x2: c.x2.as_ref(),
    };
    let f = with_axes(&cv, &spec, |f, _, _| band_fills(&cv, f, &c.bands))?;
    crate::layout::begin_chart(&f);
    vline_strokes(&cv, &f, &c.vlines)?;
    let mut occ = Vec::new();
    for (i, s) in c.series.iter().enumerate() {
        let col = palette(s.color.unwrap_or(i));
        cv.data_line(&f, &s.points, s.style, &col)?;
        canvas::occupancy(&f, &s.points, &mut occ);
    }
    markers(&cv, &f, &c.markers)?;
    occ.extend(c.markers.iter().filter_map(|m| f.px((m.x, m.y))));
    let mut taken = Vec::new();
    marker_obstacles(&f, &c.markers, &mut taken);
    band_and_vline_labels(&cv, &f, &c.bands, &c.vlines, &mut taken)?;
    cv.legend(&f, &entries, c.legend, &occ, &mut taken)?;
    marker_labels(&cv, &f, &c.markers, &mut taken)?;
    text_labels(&cv, &f, &c.labels, &mut taken)?;
    frame_box(&cv, &f)
}

/// The legend position of a chart kind without room outside its plot area: `Right` → `Auto`.
fn inside(p: LegendPosition) -> LegendPosition {
    if p == LegendPosition::Right {
        LegendPosition::Auto
    } else {
        p
    }
}

/// Room to reserve right of the plot area for a legend outside it (0 unless `Right`).
fn outside_legend_reserve<DB: DrawingBackend>(
    cv: &Canvas<DB>,
    entries: &[(String, Sample)],
    pos: LegendPosition,
) -> Result<f64, PlotError> {
    if pos != LegendPosition::Right || entries.is_empty() {
        return Ok(0.0);
    }
    Ok(canvas::LEGEND_OUTSIDE_GAP + cv.legend_size(entries)?.0)
}

/// Horizontal extent in pixels of the finite points of a polyline inside the plot's y range
/// (0 for fewer than two).
fn pixel_width(f: &Frame, pts: &[(f64, f64)]) -> f64 {
    let xs = pts
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .filter_map(|&p| f.px(p))
        .filter(|p| p.1 >= f.rect.y0 - 0.5 && p.1 <= f.rect.y1 + 0.5)
        .map(|p| p.0.clamp(f.rect.x0, f.rect.x1));
    match finite_extent(xs) {
        Some((a, b)) => b - a,
        None => 0.0,
    }
}

/// Cell edges from strictly increasing centres (half-way between neighbours, half a spacing
/// beyond the ends).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

fn check_axis(name: &str, c: &[f64]) -> Result<(), PlotError> {
    if c.is_empty() {
        return Err(invalid(format!("heat map {name} is empty")));
    }
    if c.iter().any(|v| !v.is_finite()) || c.windows(2).any(|w| w[1] <= w[0]) {
        return Err(invalid(format!(
            "heat map {name} must be finite and strictly increasing"
        )));
    }
    Ok(())
}

fn check_scale(s: &ColorScale) -> Result<(), PlotError> {
    let ok = match *s {
        ColorScale::Sequential { min, max } => min.is_finite() && max.is_finite() && min < max,
        ColorScale::Diverging { center, min, max } => {
            min.is_finite() && max.is_finite() && center.is_finite() && min < center && center < max
        }
    };
    if ok {
        Ok(())
    } else {
        Err(invalid(format!(
            "colour scale needs finite min < max (and min < center < max): {s:?}"
        )))
    }
}

/// Sample offsets within a pixel for supersampling when cells are smaller than pixels.
fn sub_samples(cells: usize, pixels: usize) -> usize {
    cells.div_ceil(pixels.max(1)).clamp(1, 4)
}

/// For each pixel along an axis, the cell indices of its sub-samples (`k` per pixel).
/// `forward` is false for rows (pixel 0 at the top = high values).
fn cell_lookup(e: &[f64], range: (f64, f64), pixels: usize, k: usize, forward: bool) -> Vec<usize> {
    let n = e.len() - 1;
    let mut out = Vec::with_capacity(pixels * k);
    for i in 0..pixels {
        for s in 0..k {
            let t = (i as f64 + (s as f64 + 0.5) / k as f64) / pixels as f64;
            let v = if forward {
                range.0 + t * (range.1 - range.0)
            } else {
                range.1 - t * (range.1 - range.0)
            };
            let j = e.partition_point(|&x| x <= v).saturating_sub(1).min(n - 1);
            out.push(j);
        }
    }
    out
}

/// The heat map's raster at the plot area's pixel size (RGB, row-major from the top).
fn heat_raster(hm: &HeatMap, ex: &[f64], ey: &[f64], f: &Frame) -> (u32, u32, Vec<u8>) {
    let w = f.rect.w().round().max(1.0) as usize;
    let h = f.rect.h().round().max(1.0) as usize;
    let (nx, ny) = (hm.x.len(), hm.y.len());
    let (kx, ky) = (sub_samples(nx, w), sub_samples(ny, h));
    let cols = cell_lookup(ex, f.x, w, kx, true);
    let rows = cell_lookup(ey, f.y, h, ky, false);
    let mut buf = vec![0u8; w * h * 3];
    let n = (kx * ky) as u32;
    // One colour per cell, looked up per sub-sample (a pixel samples up to 16 cells and a
    // cell covers many pixels: the colour map is evaluated nx·ny times, not w·h·kx·ky).
    let colors: Vec<[u8; 3]> = hm.z.iter().map(|&v| hm.scale.rgb(v)).collect();
    for (j, row) in rows.chunks(ky).enumerate() {
        for (i, col) in cols.chunks(kx).enumerate() {
            let mut acc = [0u32; 3];
            for &ix in col {
                for &iy in row {
                    let c = colors[ix * ny + iy];
                    acc[0] += c[0] as u32;
                    acc[1] += c[1] as u32;
                    acc[2] += c[2] as u32;
                }
            }
            let o = (j * w + i) * 3;
            for ch in 0..3 {
                buf[o + ch] = ((acc[ch] + n / 2) / n) as u8;
            }
        }
    }
    (w as u32, h as u32, buf)
}

/// The heat map at cell resolution (one pixel per cell, RGB, rows from the top), when that
/// shows it exactly: uniform cell edges on both axes and no more cells than pixels. `None`
/// otherwise (the supersampled pixel raster is used).
fn cell_image(hm: &HeatMap, ex: &[f64], ey: &[f64], f: &Frame) -> Option<(u32, u32, Vec<u8>)> {
    let uniform = |e: &[f64]| {
        let d = (e[e.len() - 1] - e[0]) / (e.len() - 1) as f64;
        e.windows(2)
            .all(|w| ((w[1] - w[0]) - d).abs() <= 1e-9 * d.abs())
    };
    let (nx, ny) = (hm.x.len(), hm.y.len());
    if !(uniform(ex) && uniform(ey)) || nx as f64 > f.rect.w() || ny as f64 > f.rect.h() {
        return None;
    }
    let mut buf = Vec::with_capacity(nx * ny * 3);
    for iy in (0..ny).rev() {
        for ix in 0..nx {
            buf.extend_from_slice(&hm.scale.rgb(hm.z[ix * ny + iy]));
        }
    }
    Some((nx as u32, ny as u32, buf))
}

/// Number of colour steps in the colour bar (each a vector rectangle).
const COLORBAR_STEPS: usize = 128;
/// Width of the colour bar in pixels and its gap to the plot area.
const BAR_W: f64 = 26.0;
const BAR_GAP: f64 = 24.0;

fn colorbar_ticks(s: &ColorScale, h: f64) -> (Vec<f64>, geom::TickFormat) {
    let (min, max) = s.extent();
    let n = ((h / 60.0) as usize).clamp(3, 10);
    let mut t = geom::linear_ticks(min, max, n);
    if let ColorScale::Diverging { center, .. } = *s {
        let close = 0.6 * (max - min) / n as f64;
        t.retain(|v| (v - center).abs() >= close || (v - center).abs() < 1e-12 * (max - min));
        if !t.iter().any(|v| (v - center).abs() < 1e-12 * (max - min)) {
            t.push(center);
            t.sort_by(f64::total_cmp);
        }
    }
    let d = geom::TickFormat::for_ticks(&t);
    (t, d)
}

fn draw_heat<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    hm: &HeatMap,
    title_size: f64,
    bitmap: bool,
) -> Result<(), PlotError> {
    check_axis("x", &hm.x)?;
    check_axis("y", &hm.y)?;
    if hm.z.len() != hm.x.len() * hm.y.len() {
        return Err(invalid(format!(
            "heat map z has {} values, expected x.len() * y.len() = {} * {}",
            hm.z.len(),
            hm.x.len(),
            hm.y.len()
        )));
    }
    check_scale(&hm.scale)?;
    let cv = Canvas { area, bitmap };
    let (ex, ey) = (edges(&hm.x), edges(&hm.y));
    let x = (ex[0], ex[ex.len() - 1]);
    let y = (ey[0], ey[ey.len() - 1]);

    // Room for the colour bar: bar, tick labels, rotated description.
    let tick = style::text(style::TICK_SIZE);
    let axis = style::text(style::AXIS_SIZE);
    let (_, area_h) = area.dim_in_pixel();
    let (t, d) = colorbar_ticks(&hm.scale, area_h as f64 - 200.0);
    let mut lw = 0.0f64;
    for v in &t {
        lw = lw.max(cv.text_size(&d.label(*v), &tick)?.0);
    }
    let (_, desc_h) = cv.text_size("Ωg", &axis)?;
    let desc_room = if hm.colorbar_label.is_empty() {
        0.0
    } else {
        desc_h + 12.0
    };
    let reserve = BAR_GAP + BAR_W + 10.0 + lw + 8.0 + desc_room;

    let spec = AxesSpec {
        title: &hm.title,
        title_size,
        x_label: &hm.x_label,
        y_label: &hm.y_label,
        x,
        y,
        log_y: false,
        grid: false,
        x2: hm.x2.as_ref(),
        right_reserve: reserve,
    };
    let f = with_axes(&cv, &spec, |f, _, _| {
        if !bitmap {
            // SVG: one <image> at cell resolution where that is exact (svgimage module).
            let (iw, ih, buf) = match cell_image(hm, &ex, &ey, f) {
                Some(img) => img,
                None => heat_raster(hm, &ex, &ey, f),
            };
            let (w, h) = (
                f.rect.w().round().max(1.0) as i32,
                f.rect.h().round().max(1.0) as i32,
            );
            let (x0, y0) = (f.rect.x0 as i32, f.rect.y0 as i32);
            let c = crate::svgimage::register((x0, y0, w, h), (iw, ih), &buf)?;
            return area
                .draw(&Rectangle::new(
                    [(x0, y0), (x0 + w, y0 + h)],
                    RGBColor(c.0, c.1, c.2).filled(),
                ))
                .map_err(de);
        }
        let (w, h, buf) = heat_raster(hm, &ex, &ey, f);
        let img =
            BitMapElement::with_owned_buffer((f.rect.x0 as i32, f.rect.y0 as i32), (w, h), buf)
                .ok_or_else(|| PlotError::Drawing("heat-map raster has the wrong size".into()))?;
        area.draw(&img).map_err(de)
    })?;

    crate::layout::begin_chart(&f);
    band_edges(&cv, &f, &hm.bands)?;
    let mut occ = Vec::new();
    let mut entries = Vec::new();
    let (mut omitted, mut thin) = (0usize, 0usize);
    for o in &hm.overlays {
        let col = palette_or_black(o.color);
        if let Some(l) = o.label.as_deref().filter(|l| !l.is_empty()) {
            entries.push((l.to_string(), Sample::Line(o.style, col)));
        }
        let wpx = pixel_width(&f, &o.points);
        if wpx < o.skip_below_px {
            omitted += 1;
            continue;
        }
        if wpx < o.thin_below_px {
            thin += 1;
            cv.data_line_w(&f, &o.points, o.style, &col, 1)?;
        } else {
            cv.data_line(&f, &o.points, o.style, &col)?;
        }
        canvas::occupancy(&f, &o.points, &mut occ);
    }
    crate::layout::with_current(|l| {
        l.omitted_overlays = omitted;
        l.thin_overlays = thin;
    });
    if omitted > 0 && !hm.omitted_note.is_empty() {
        entries.push((
            hm.omitted_note.replace("{n}", &omitted.to_string()),
            Sample::Note,
        ));
    }
    markers(&cv, &f, &hm.markers)?;
    occ.extend(hm.markers.iter().filter_map(|m| f.px((m.x, m.y))));
    let mut taken = Vec::new();
    marker_obstacles(&f, &hm.markers, &mut taken);
    band_and_vline_labels(&cv, &f, &hm.bands, &[], &mut taken)?;
    text_labels(&cv, &f, &hm.labels, &mut taken)?;
    cv.legend(&f, &entries, inside(hm.legend), &occ, &mut taken)?;
    marker_labels(&cv, &f, &hm.markers, &mut taken)?;
    frame_box(&cv, &f)?;

    // Colour bar.
    let bar = Rect {
        x0: f.rect.x1 + BAR_GAP,
        x1: f.rect.x1 + BAR_GAP + BAR_W,
        y0: f.rect.y0,
        y1: f.rect.y1,
    };
    let (min, max) = hm.scale.extent();
    // Vector steps (not a second raster), so a heat map's SVG holds exactly one image.
    let bh = bar.h().round().max(1.0) as usize;
    let steps = bh.clamp(1, COLORBAR_STEPS);
    for k in 0..steps {
        let y0 = bar.y0 + (k * bh / steps) as f64;
        let y1 = bar.y0 + ((k + 1) * bh / steps) as f64;
        let v = max - (k as f64 + 0.5) / steps as f64 * (max - min);
        let [r, g, b] = hm.scale.rgb(v);
        cv.fill(&Rect::at(bar.x0, y0, BAR_W, y1 - y0), &RGBColor(r, g, b))?;
    }
    cv.outline(&Rect::at(bar.x0, bar.y0, BAR_W, bh as f64), &BLACK, 1)?;
    for v in &t {
        let yy = bar.y1 - (v - min) / (max - min) * bar.h();
        cv.path(&[(bar.x1, yy), (bar.x1 + 6.0, yy)], &RGBColor(0, 0, 0), 1)?;
        cv.text_anchored(
            &d.label(*v),
            (bar.x1 + 10.0, yy),
            &tick,
            HPos::Left,
            VPos::Center,
        )?;
    }
    if !hm.colorbar_label.is_empty() {
        // Reads bottom to top, like the y-axis description.
        let st = axis.transform(FontTransform::Rotate270);
        let xx = bar.x1 + 10.0 + lw + 10.0;
        let (tw, _) = cv.text_size(&hm.colorbar_label, &style::text(style::AXIS_SIZE))?;
        cv.text_at(&hm.colorbar_label, (xx, (bar.y0 + bar.y1 + tw) / 2.0), &st)?;
    }
    Ok(())
}

fn draw_scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    sc: &Scatter,
    title_size: f64,
    bitmap: bool,
) -> Result<(), PlotError> {
    let cv = Canvas { area, bitmap };
    let all = || {
        sc.groups
            .iter()
            .flat_map(|g| g.points.iter().copied())
            .chain(sc.markers.iter().map(|m| (m.x, m.y)))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let x_ext = finite_extent(
        all()
            .map(|p| p.0)
            .chain(sc.bands.iter().flat_map(|b| [b.x_min, b.x_max])),
    );
    let x = axis_range("x_range", sc.x_range, x_ext, false, false)?;
    let y_ext = finite_extent(all().filter(|p| p.0 >= x.0 && p.0 <= x.1).map(|p| p.1));
    let y = axis_range("y_range", sc.y_range, y_ext, true, false)?;
    let size = if sc.point_size == 0 {
        2
    } else {
        sc.point_size.min(20)
    } as f64;
    let total: usize = sc.groups.iter().map(|g| g.points.len()).sum();
    let raster = total > VECTOR_POINT_LIMIT;
    let color = |i: usize| palette(sc.groups[i].color.unwrap_or(i));

    let spec = AxesSpec {
        title: &sc.title,
        title_size,
        x_label: &sc.x_label,
        y_label: &sc.y_label,
        x,
        y,
        log_y: false,
        grid: !raster,
        x2: None,
        right_reserve: 0.0,
    };
    let f = with_axes(&cv, &spec, |f, xt, yt| {
        crate::layout::begin_chart(f);
        if !raster {
            return band_fills(&cv, f, &sc.bands);
        }
        // One raster with background, bands, grid and points, so the SVG holds one image.
        let w = f.rect.w().round().max(1.0) as usize;
        let h = f.rect.h().round().max(1.0) as usize;
        let mut buf = vec![255u8; w * h * 3];
        let mut put = |i: i64, j: i64, c: &RGBColor| {
            if i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h {
                let o = (j as usize * w + i as usize) * 3;
                buf[o..o + 3].copy_from_slice(&[c.0, c.1, c.2]);
            }
        };
        for b in &sc.bands {
            if let Some(r) = band_rect(f, b) {
                for i in (r.x0 - f.rect.x0).round() as i64..(r.x1 - f.rect.x0).round() as i64 {
                    for j in 0..h as i64 {
                        put(i, j, &BAND_FILL);
                    }
                }
            }
        }
        for &t in xt {
            let i = (f.px_x(t) - f.rect.x0).round() as i64;
            for j in 0..h as i64 {
                put(i, j, &GRID);
            }
        }
        for &t in yt {
            if let Some((_, py)) = f.px((x.0, t)) {
                let j = (py - f.rect.y0).round() as i64;
                for i in 0..w as i64 {
                    put(i, j, &GRID);
                }
            }
        }
        let s = size as i64;
        for (gi, g) in sc.groups.iter().enumerate() {
            let c = color(gi);
            for p in g.points.iter().filter_map(|&p| f.px(p)) {
                let i0 = (p.0 - f.rect.x0 - size / 2.0).round() as i64;
                let j0 = (p.1 - f.rect.y0 - size / 2.0).round() as i64;
                for di in 0..s {
                    for dj in 0..s {
                        put(i0 + di, j0 + dj, &c);
                    }
                }
            }
        }
        let img = BitMapElement::with_owned_buffer(
            (f.rect.x0 as i32, f.rect.y0 as i32),
            (w as u32, h as u32),
            buf,
        )
        .ok_or_else(|| PlotError::Drawing("scatter raster has the wrong size".into()))?;
        area.draw(&img).map_err(de)
    })?;

    let mut occ = Vec::new();
    if !raster {
        for (gi, g) in sc.groups.iter().enumerate() {
            let c = color(gi);
            for p in g.points.iter().filter_map(|&p| f.px(p)) {
                if f.rect.contains(p) {
                    cv.fill(
                        &Rect::at(p.0 - size / 2.0, p.1 - size / 2.0, size, size),
                        &c,
                    )?;
                }
            }
        }
    }
    for g in &sc.groups {
        occ.extend(
            g.points
                .iter()
                .filter_map(|&p| f.px(p))
                .filter(|p| f.rect.contains(*p)),
        );
    }
    let mut taken = Vec::new();
    marker_obstacles(&f, &sc.markers, &mut taken);
    band_and_vline_labels(&cv, &f, &sc.bands, &[], &mut taken)?;
    markers(&cv, &f, &sc.markers)?;
    occ.extend(sc.markers.iter().filter_map(|m| f.px((m.x, m.y))));
    let entries: Vec<(String, Sample)> = sc
        .groups
        .iter()
        .enumerate()
        .filter(|(_, g)| !g.name.is_empty())
        .map(|(i, g)| (g.name.clone(), Sample::Square(color(i))))
        .collect();
    cv.legend(&f, &entries, inside(sc.legend), &occ, &mut taken)?;
    marker_labels(&cv, &f, &sc.markers, &mut taken)?;
    frame_box(&cv, &f)
}

fn draw_panels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panels,
    bitmap: bool,
) -> Result<(), PlotError> {
    if p.charts.is_empty() {
        return Err(invalid("panels need at least one chart"));
    }
    let cols = p.columns.clamp(1, p.charts.len());
    let rows = p.charts.len().div_ceil(cols);
    let inner = if p.title.is_empty() {
        area.clone()
    } else {
        let cv = Canvas { area, bitmap };
        let (w, _) = area.dim_in_pixel();
        let mut st = style::bold(style::TITLE_SIZE);
        let (tw, _) = cv.text_size(&p.title, &st)?;
        if tw > w as f64 - 40.0 {
            st = style::bold((style::TITLE_SIZE * (w as f64 - 40.0) / tw).max(16.0));
        }
        area.margin(12, 0, 0, 0).titled(&p.title, st).map_err(de)?
    };
    let cells = inner.split_evenly((rows, cols));
    for (cell, chart) in cells.iter().zip(&p.charts) {
        draw_chart(cell, chart, PANEL_TITLE_SIZE, bitmap)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_edges() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(edges(&[2.0]), vec![1.5, 2.5]);
    }

    #[test]
    fn lookup_is_monotone_and_in_bounds() {
        let e = edges(&[0.0, 1.0, 2.0, 3.0]);
        let c = cell_lookup(&e, (e[0], e[4]), 8, 1, true);
        assert_eq!(c, vec![0, 0, 1, 1, 2, 2, 3, 3]);
        let r = cell_lookup(&e, (e[0], e[4]), 4, 1, false);
        assert_eq!(r, vec![3, 2, 1, 0]);
    }
}
