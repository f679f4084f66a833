//! Pixel geometry: data → pixel mapping, clipping, dashing, tick values and their labels,
//! and collision-free label placement. Pure functions, no drawing.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;

/// Axis-aligned rectangle in pixels (`x0 ≤ x1`, `y0 ≤ y1`, y downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    /// Rectangle from its top-left corner and size.
    pub fn at(x: f64, y: f64, w: f64, h: f64) -> Self {
        Rect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }
    /// Whether two rectangles overlap (touching edges do not count).
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    /// Whether `o` lies entirely inside `self`.
    pub fn contains_rect(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }
    /// Whether the point lies inside (edges included).
    pub fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    /// Grown by `d` on every side.
    pub fn inflate(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }
    /// Width.
    pub fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    /// Height.
    pub fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    /// Moved (as little as possible) to lie inside `outer`.
    pub fn clamped_into(&self, outer: &Rect) -> Rect {
        let dx = if self.x0 < outer.x0 {
            outer.x0 - self.x0
        } else if self.x1 > outer.x1 {
            (outer.x1 - self.x1).max(outer.x0 - self.x0)
        } else {
            0.0
        };
        let dy = if self.y0 < outer.y0 {
            outer.y0 - self.y0
        } else if self.y1 > outer.y1 {
            (outer.y1 - self.y1).max(outer.y0 - self.y0)
        } else {
            0.0
        };
        Rect::at(self.x0 + dx, self.y0 + dy, self.w(), self.h())
    }
}

/// The plot area of one chart and its data → pixel mapping (pixels relative to the chart's
/// drawing area).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    /// Plot area in pixels.
    pub rect: Rect,
    /// Data x range `(lo, hi)` spanning the plot width.
    pub x: (f64, f64),
    /// Data y range `(lo, hi)` spanning the plot height (bottom to top).
    pub y: (f64, f64),
    /// Logarithmic y.
    pub log_y: bool,
}

impl Frame {
    /// Pixel position of a data point (not clipped), `None` if it cannot be drawn
    /// (non-finite, or y ≤ 0 on a log axis).
    pub fn px(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        if !x.is_finite() || !y.is_finite() || (self.log_y && y <= 0.0) {
            return None;
        }
        let (yt, y0, y1) = if self.log_y {
            (y.log10(), self.y.0.log10(), self.y.1.log10())
        } else {
            (y, self.y.0, self.y.1)
        };
        let px = self.rect.x0 + (x - self.x.0) / (self.x.1 - self.x.0) * self.rect.w();
        let py = self.rect.y1 - (yt - y0) / (y1 - y0) * self.rect.h();
        // Keep far-away points representable without overflowing later integer casts.
        const FAR: f64 = 1e7;
        Some((px.clamp(-FAR, FAR), py.clamp(-FAR, FAR)))
    }

    /// Pixel abscissa of a data x (not clipped).
    pub fn px_x(&self, x: f64) -> f64 {
        self.rect.x0 + (x - self.x.0) / (self.x.1 - self.x.0) * self.rect.w()
    }
}

/// Clips segment `a`–`b` to `r` (Liang–Barsky); `None` if it misses.
pub(crate) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    r: &Rect,
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Maps data points to pixels and splits them into drawable runs: broken at undrawable points
/// and clipped to the plot area.
pub(crate) fn clipped_runs(frame: &Frame, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    let flush = |cur: &mut Vec<(f64, f64)>, runs: &mut Vec<Vec<(f64, f64)>>| {
        if cur.len() >= 2 {
            runs.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for &p in points {
        let q = frame.px(p);
        match (prev, q) {
            (Some(a), Some(b)) => match clip_segment(a, b, &frame.rect) {
                Some((ca, cb)) => {
                    let joined = cur
                        .last()
                        .is_some_and(|l| (l.0 - ca.0).abs() < 1e-9 && (l.1 - ca.1).abs() < 1e-9);
                    if !joined {
                        flush(&mut cur, &mut runs);
                        cur.push(ca);
                    }
                    cur.push(cb);
                }
                None => flush(&mut cur, &mut runs),
            },
            (_, None) => flush(&mut cur, &mut runs),
            (None, Some(_)) => {}
        }
        prev = q;
    }
    flush(&mut cur, &mut runs);
    runs
}

/// Splits a pixel polyline into dashes: alternating `on`/`off` lengths along its arc length.
pub(crate) fn dash(run: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut drawing = true;
    let mut left = on; // length remaining in the current on/off phase
    if let Some(&p) = run.first() {
        cur.push(p);
    }
    for w in run.windows(2) {
        let (mut a, b) = (w[0], w[1]);
        let mut seg = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        while seg > left {
            let f = left / seg;
            let m = (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f);
            if drawing {
                cur.push(m);
                out.push(std::mem::take(&mut cur));
            } else {
                cur.push(m);
            }
            seg -= left;
            a = m;
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= seg;
        if drawing {
            cur.push(b);
        } else {
            cur.clear();
            cur.push(b);
        }
    }
    if drawing && cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Tick values plotters will use for a linear axis with at most `n` labels.
pub(crate) fn linear_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    RangedCoordf64::from(lo..hi).key_points(n)
}

/// Smallest number of decimals (≤ 6) that prints every tick exactly.
pub(crate) fn decimals_for(ticks: &[f64]) -> usize {
    let scale = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs())).max(1e-300);
    (0..=6)
        .find(|&d| {
            let f = 10f64.powi(d as i32);
            ticks
                .iter()
                .all(|t| ((t * f).round() - t * f).abs() <= 1e-6 * (scale * f).max(1.0))
        })
        .unwrap_or(6)
}

/// Fixed-point label with `d` decimals (no "-0").
pub(crate) fn fmt_fixed(v: f64, d: usize) -> String {
    let s = format!("{v:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s.replace('-', "−")
    }
}

/// `10` with a Unicode superscript exponent, e.g. `10⁻³`.
fn pow10_text(e: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(SUP[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// Magnitudes outside this range get labels like `4×10⁵` instead of long digit strings.
const PLAIN_RANGE: std::ops::Range<f64> = 1e-3..1e5;

/// How the tick labels of one linear axis are written: fixed decimals, or a common power of
/// ten with fixed-decimal mantissas when the magnitudes are very large or very small.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TickFormat {
    decimals: usize,
    exponent: i32,
}

impl TickFormat {
    /// The format that prints every tick in `ticks` exactly and compactly.
    pub fn for_ticks(ticks: &[f64]) -> Self {
        let m = ticks.iter().fold(0.0f64, |a, t| a.max(t.abs()));
        let exponent = if m > 0.0 && !PLAIN_RANGE.contains(&m) {
            m.log10().floor() as i32
        } else {
            0
        };
        let scale = 10f64.powi(exponent);
        let mant: Vec<f64> = ticks.iter().map(|t| t / scale).collect();
        TickFormat {
            decimals: decimals_for(&mant),
            exponent,
        }
    }

    /// The label of `v`.
    pub fn label(&self, v: f64) -> String {
        if self.exponent == 0 {
            return fmt_fixed(v, self.decimals);
        }
        let m = v / 10f64.powi(self.exponent);
        if m.abs() < 0.5 * 10f64.powi(-(self.decimals as i32)) {
            return "0".into();
        }
        format!(
            "{}×{}",
            fmt_fixed(m, self.decimals),
            pow10_text(self.exponent)
        )
    }
}

/// Label for a log-axis tick: plain for moderate magnitudes, `10⁵` / `2×10⁻⁶` otherwise.
pub(crate) fn fmt_log(v: f64) -> String {
    let a = v.abs();
    if PLAIN_RANGE.contains(&a) || a == 0.0 {
        return fmt_fixed(v, decimals_for(&[v]));
    }
    let e = a.log10().floor() as i32;
    let m = v / 10f64.powi(e);
    if (m - 1.0).abs() < 1e-9 {
        pow10_text(e)
    } else {
        format!("{}×{}", fmt_fixed(m, decimals_for(&[m])), pow10_text(e))
    }
}

/// Greedy label placement: the first candidate rectangle inside `bounds` that overlaps nothing
/// in `taken`; failing that, the first candidate moved inside `bounds`. The result is added to
/// `taken`.
pub(crate) fn place(candidates: &[Rect], bounds: &Rect, taken: &mut Vec<Rect>) -> Rect {
    let chosen = candidates
        .iter()
        .find(|c| bounds.contains_rect(c) && !taken.iter().any(|t| t.overlaps(c)))
        .copied()
        .unwrap_or_else(|| candidates[0].clamped_into(bounds));
    taken.push(chosen);
    chosen
}

/// The first candidate inside `bounds` that overlaps nothing in `taken` (added to `taken`),
/// or `None` when every candidate is out of bounds or taken.
pub(crate) fn place_free(
    candidates: &[Rect],
    bounds: &Rect,
    taken: &mut Vec<Rect>,
) -> Option<Rect> {
    let chosen = candidates
        .iter()
        .find(|c| bounds.contains_rect(c) && !taken.iter().any(|t| t.overlaps(c)))
        .copied()?;
    taken.push(chosen);
    Some(chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_and_dash() {
        let r = Rect::at(0.0, 0.0, 10.0, 10.0);
        let c = clip_segment((-5.0, 5.0), (15.0, 5.0), &r).unwrap();
        assert_eq!(c, ((0.0, 5.0), (10.0, 5.0)));
        assert!(clip_segment((-5.0, -5.0), (-1.0, 20.0), &r).is_none());
        let d = dash(&[(0.0, 0.0), (100.0, 0.0)], 10.0, 5.0);
        assert_eq!(d.len(), 7);
        assert!((d[1][0].0 - 15.0).abs() < 1e-9);
    }

    #[test]
    fn tick_formatting() {
        assert_eq!(decimals_for(&[0.0, 0.5, 1.0]), 1);
        assert_eq!(decimals_for(&[0.0, 0.25, 0.5]), 2);
        assert_eq!(decimals_for(&[0.0, 10.0, 20.0]), 0);
        assert_eq!(fmt_fixed(-0.0001, 2), "0.00");
        assert_eq!(fmt_fixed(-1.5, 1), "−1.5");
        assert_eq!(fmt_log(1e-6), "10⁻⁶");
        assert_eq!(fmt_log(2e5), "2×10⁵");
        let f = TickFormat::for_ticks(&[0.0, 2e5, 4e5, 6e5]);
        assert_eq!(f.label(4e5), "4×10⁵");
        assert_eq!(f.label(0.0), "0");
        let f = TickFormat::for_ticks(&[0.0, 0.25, 0.5]);
        assert_eq!(f.label(0.25), "0.25");
        assert_eq!(fmt_log(0.01), "0.01");
    }
}
