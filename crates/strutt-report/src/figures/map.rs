//! Charts of a stability map (`strutt_map::StabilityMap`) for `strutt-plot`: the heat map of
//! the leading exponent with the traced tongues, the Ince–Strutt pair, the critical-value chart
//! of a stack of maps and the drive's (speed, γ) chart. Data only; rendering is `strutt_plot`'s.
//!
//! The heat map shows the leading Floquet exponent λ = ln ρ / T (growth rate per unit of
//! non-dimensional time τ = ω_n t) on a diverging scale centred on the stability limit
//! λ = 0 (ρ = 1): blue stable, white marginal, red unstable. Unlike ρ, λ does not depend on
//! the period length, so tongues at small Ω (long T) are not exaggerated; in the stable
//! region λ ≥ −ζ (ρ ≥ √det Φ = e^{−ζT}).

use strutt_map::StabilityMap;
use strutt_map::spec::Plane;
use strutt_map::tongue::{Boundary, Edge, TongueKind};
use strutt_plot::{
    ColorScale, HeatMap, LegendPosition, LineStyle, Marker, MarkerShape, Panels, Polyline,
    TextLabel,
};

/// Axis label of Ω.
pub const OMEGA_LABEL: &str = "Ω = ωₑ/ωₙ (mesh / natural frequency)";
/// Axis label of κ.
pub const KAPPA_LABEL: &str = "κ = kₐ/kₘ (relative stiffness variation)";
/// Axis label of ζ.
pub const ZETA_LABEL: &str = "ζ (damping ratio)";
/// Colour-bar label.
pub const COLORBAR_LABEL: &str = "Floquet exponent λ = ln ρ / T   (λ > 0 unstable)";
/// Each half of the diverging scale spans at least this fraction of the other half, so an
/// undamped map (λ = 0 up to rounding in its stable region) is not coloured by noise.
const MIN_HALF_FRACTION: f64 = 0.25;
/// Smallest span of the colour scale (a map with no variation still gets a scale).
const MIN_SPAN: f64 = 1e-3;
/// Tongue labels sit this fraction of the y span inside the edge where the tongues are
/// widest (the renderer moves a label that would overlap another and drops it when no place
/// is free: see [`strutt_plot::layout`]).
const LABEL_DROP: f64 = 0.05;
/// A tongue's boundary is not stroked when the tongue is narrower than this (pixels) on
/// the chart: the colours show it, and a legend note counts them.
pub const SKIP_BELOW_PX: f64 = 2.0;
/// … and stroked 1 px wide when narrower than this (pixels).
pub const THIN_BELOW_PX: f64 = 10.0;
/// The legend note of the tongues left unstroked.
pub const OMITTED_NOTE: &str = "{n} tongues narrower than 2 px: boundary not drawn";

/// Whether the raster shows the tongue closed on some grid row strictly between two traced
/// rows `a` and `b`: a grid row where the tongue's interval, interpolated linearly between
/// the two traced rows, holds at least two cell centres and none of them is unstable. (A row
/// whose interval holds fewer cells, or whose edges are unknown, cannot tell: not closed.)
fn raster_closed_between(r: &strutt_map::Raster, a: &Row, b: &Row) -> bool {
    let (l0, l1) = match (a.1, b.1) {
        (Some(x), Some(y)) => (x, y),
        (Some(x), None) | (None, Some(x)) => (x, x),
        (None, None) => return false,
    };
    let (r0, r1) = match (a.2, b.2) {
        (Some(x), Some(y)) => (x, y),
        (Some(x), None) | (None, Some(x)) => (x, x),
        (None, None) => return false,
    };
    let (y0, y1) = (a.0.min(b.0), a.0.max(b.0));
    (0..r.y.len())
        .filter(|&j| r.y[j] > y0 && r.y[j] < y1)
        .any(|j| {
            let t = (r.y[j] - a.0) / (b.0 - a.0);
            let (lo, hi) = (l0 + t * (l1 - l0), r0 + t * (r1 - r0));
            let cols: Vec<usize> = (0..r.omega.len())
                .filter(|&i| r.omega[i] >= lo && r.omega[i] <= hi)
                .collect();
            cols.len() >= 2 && cols.iter().all(|&i| r.stable[i][j] || r.marginal[i][j])
        })
}

/// One traced row of a tongue: y, the left edge's Ω and the right edge's Ω (either may be
/// missing where that edge left the map's Ω range).
pub type Row = (f64, Option<f64>, Option<f64>);

/// The closed (or map-edge-open) paths of one tongue: its left and right edge points
/// (ordered from the tip outwards, as traced), split into islands wherever
/// `closed_between(row_a, row_b)` says the tongue is closed between two traced
/// rows. Each island is one path: its left edge outer → inner, the tip (first island), its
/// right edge inner → outer, and — where the island ends inside the map (before a gap, or
/// short of `y_edge`, the map edge the tongue opens towards) — back to its first point, so
/// two islands are never joined by a line.
pub fn tongue_paths(
    left: &[[f64; 2]],
    right: &[[f64; 2]],
    tip: Option<[f64; 2]>,
    y_edge: f64,
    closed_between: &dyn Fn(&Row, &Row) -> bool,
) -> Vec<Vec<(f64, f64)>> {
    // Rows in tip → outward order: (y, left x, right x).
    let mut rows: Vec<Row> = Vec::new();
    // Whether y grows from the tip outwards (Ω × κ) or falls (Ω × ζ).
    let longer = if left.len() >= right.len() {
        left
    } else {
        right
    };
    let up = match (longer.first(), longer.last(), tip) {
        (Some(a), Some(b), _) if longer.len() >= 2 => b[1] >= a[1],
        (Some(a), _, Some(t)) => a[1] >= t[1],
        _ => y_edge >= longer.first().map_or(y_edge, |a| a[1]),
    };
    for p in left {
        rows.push((p[1], Some(p[0]), None));
    }
    for p in right {
        match rows.iter_mut().find(|r| r.0 == p[1]) {
            Some(r) => r.2 = Some(p[0]),
            None => rows.push((p[1], None, Some(p[0]))),
        }
    }
    rows.sort_by(|a, b| {
        if up {
            a.0.total_cmp(&b.0)
        } else {
            b.0.total_cmp(&a.0)
        }
    });
    let mut islands: Vec<Vec<Row>> = Vec::new();
    for row in rows {
        let split = islands
            .last()
            .and_then(|isl| isl.last())
            .is_some_and(|prev| closed_between(prev, &row));
        match islands.last_mut() {
            Some(isl) if !split => isl.push(row),
            _ => islands.push(vec![row]),
        }
    }
    let count = islands.len();
    let mut paths = Vec::new();
    for (k, isl) in islands.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = isl
            .iter()
            .rev()
            .filter_map(|r| r.1.map(|x| (x, r.0)))
            .collect();
        if k == 0
            && let Some(t) = tip
        {
            pts.push((t[0], t[1]));
        }
        pts.extend(isl.iter().filter_map(|r| r.2.map(|x| (x, r.0))));
        // An island that ends inside the map is closed across its outer row.
        let outer_y = isl[isl.len() - 1].0;
        let at_edge = (outer_y - y_edge).abs() <= 1e-9 * y_edge.abs().max(1.0);
        if (k + 1 < count || !at_edge)
            && let Some(&first) = pts.first()
        {
            pts.push(first);
        }
        if pts.len() >= 2 {
            paths.push(pts);
        }
    }
    if paths.is_empty()
        && let Some(t) = tip
    {
        paths.push(vec![(t[0], t[1]), (t[0], t[1])]);
    }
    paths
}

/// The operating point to mark, with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// Ω.
    pub omega: f64,
    /// κ or ζ.
    pub y: f64,
    /// Label, e.g. "operating point".
    pub label: String,
}

/// Axis label of the κ axis of a non-cosine shape (the scaled whole variation,
/// (k_max − k_min)/k_m, drawn in percent).
pub const PP_LABEL: &str = "peak-to-peak stiffness variation (%)";

/// Factor from the map's y coordinate to the drawn y axis: 100 for the peak-to-peak
/// variation of a non-cosine shape (drawn in %), 1 for κ of the cosine and for ζ.
pub fn y_scale_for(plane: Plane, stiffness: &strutt_model::MeshStiffness) -> f64 {
    match plane {
        Plane::OmegaKappa if !strutt_map::spec::kappa_is_cosine(stiffness) => 100.0,
        _ => 1.0,
    }
}

/// The heat map with the y axis of its plane and shape: label from [`y_label_for`], every
/// y (cell centres, overlays, labels, markers) times [`y_scale_for`] — a map of a
/// rectangular or Fourier mesh is drawn over the peak-to-peak variation in percent.
pub fn with_y_axis_for(
    mut hm: HeatMap,
    plane: Plane,
    stiffness: &strutt_model::MeshStiffness,
) -> HeatMap {
    hm.y_label = y_label_for(plane, stiffness).into();
    let k = y_scale_for(plane, stiffness);
    if k != 1.0 {
        for v in &mut hm.y {
            *v *= k;
        }
        for o in &mut hm.overlays {
            for p in &mut o.points {
                p.1 *= k;
            }
        }
        for l in &mut hm.labels {
            l.y *= k;
        }
        for m in &mut hm.markers {
            m.y *= k;
        }
    }
    hm
}

/// The heat map over pinion speed (rpm) with Ω on the secondary axis along the top, when
/// the case has gear data (`conversion`); unchanged otherwise.
pub fn in_pinion_rpm(hm: HeatMap, conversion: Option<&strutt_model::Conversion>) -> HeatMap {
    match conversion {
        Some(c) => hm.rescaled_x(c.rpm_from_omega(1.0), "pinion speed (rpm)", OMEGA_LABEL),
        None => hm,
    }
}

/// y-axis label of a plane for a base stiffness shape: κ for the cosine, the peak-to-peak
/// variation of the scaled shape otherwise.
pub fn y_label_for(plane: Plane, stiffness: &strutt_model::MeshStiffness) -> &'static str {
    match plane {
        Plane::OmegaKappa if !strutt_map::spec::kappa_is_cosine(stiffness) => PP_LABEL,
        _ => y_label(plane),
    }
}

/// y-axis label of a plane.
pub fn y_label(plane: Plane) -> &'static str {
    match plane {
        Plane::OmegaKappa => KAPPA_LABEL,
        Plane::OmegaZeta => ZETA_LABEL,
    }
}

/// "μ = −1" or "μ = +1".
fn mu_text(kind: TongueKind) -> &'static str {
    match kind {
        TongueKind::Flip => "μ = −1",
        TongueKind::Divergence => "μ = +1",
    }
}

/// The heat map of λ with the traced boundaries, tongue labels and the operating point.
pub fn heat_map(map: &StabilityMap, title: &str, op: Option<&OperatingPoint>) -> HeatMap {
    let r = &map.raster;
    let mut z = Vec::with_capacity(r.omega.len() * r.y.len());
    for i in 0..r.omega.len() {
        for j in 0..r.y.len() {
            z.push(r.exponent(i, j));
        }
    }
    let (lo, hi) = z
        .iter()
        .filter(|v| v.is_finite())
        .fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let hi = hi.max(MIN_HALF_FRACTION * -lo).max(MIN_SPAN);
    let lo = lo.min(-MIN_HALF_FRACTION * hi).min(-MIN_SPAN);
    let y_span = r.y[r.y.len() - 1] - r.y[0];
    let mut overlays = Vec::new();
    let mut labels = Vec::new();
    let mut seen = [false; 2];
    let orders: Vec<u32> = {
        let mut o: Vec<u32> = map.tongues.boundaries.iter().map(|b| b.order).collect();
        o.dedup();
        o
    };
    let closed = |a: &Row, b: &Row| raster_closed_between(r, a, b);
    // The edge the tongues open towards (their traced rows end there unless they close).
    let y_open = match r.plane {
        Plane::OmegaKappa => r.y[r.y.len() - 1],
        Plane::OmegaZeta => r.y[0],
    };
    for n in orders {
        let edge = |e: Edge| -> Option<&Boundary> {
            map.tongues
                .boundaries
                .iter()
                .find(|b| b.order == n && b.edge == e)
        };
        let (l, rt) = (edge(Edge::Left), edge(Edge::Right));
        let kind = TongueKind::of_order(n);
        let none: &[[f64; 2]] = &[];
        let paths = tongue_paths(
            l.map_or(none, |b| &b.points),
            rt.map_or(none, |b| &b.points),
            l.or(rt).and_then(|b| b.tip),
            y_open,
            &closed,
        );
        if paths.is_empty() {
            continue;
        }
        let k = (kind == TongueKind::Divergence) as usize;
        let label = (!seen[k]).then(|| {
            seen[k] = true;
            format!(
                "{} boundary ({})",
                mu_text(kind),
                match kind {
                    TongueKind::Flip => "flip, period 2T",
                    TongueKind::Divergence => "divergence, period T",
                }
            )
        });
        // One polyline per tongue: its islands separated by a break (NaN), never joined.
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for (i, p) in paths.iter().enumerate() {
            if i > 0 {
                pts.push((f64::NAN, f64::NAN));
            }
            pts.extend(p);
        }
        overlays.push(Polyline {
            points: pts,
            style: match kind {
                TongueKind::Flip => LineStyle::Solid,
                TongueKind::Divergence => LineStyle::Dashed,
            },
            color: None,
            label,
            skip_below_px: SKIP_BELOW_PX,
            thin_below_px: THIN_BELOW_PX,
        });
        // Label at the middle of the widest traced row, just inside the edge where the
        // tongues are widest; the renderer avoids collisions and drops what cannot fit.
        let outer = |b: Option<&Boundary>| b.and_then(|b| b.points.last()).map(|p| p[0]);
        let x = match (outer(l), outer(rt)) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => match l.or(rt).and_then(|b| b.tip) {
                Some(t) => t[0],
                None => continue,
            },
        };
        let y = match r.plane {
            Plane::OmegaKappa => r.y[r.y.len() - 1] - LABEL_DROP * y_span,
            Plane::OmegaZeta => r.y[0] + LABEL_DROP * y_span,
        };
        labels.push(TextLabel {
            x,
            y,
            text: format!("n={n}"),
            optional: true,
            max_shift: 0,
        });
    }
    let markers = op
        .filter(|p| {
            p.omega >= r.omega[0]
                && p.omega <= r.omega[r.omega.len() - 1]
                && p.y >= r.y[0]
                && p.y <= r.y[r.y.len() - 1]
        })
        .map(|p| Marker {
            x: p.omega,
            y: p.y,
            label: Some(p.label.clone()),
            shape: MarkerShape::Diamond,
            color: None,
        })
        .into_iter()
        .collect();
    HeatMap {
        title: title.to_string(),
        x_label: OMEGA_LABEL.into(),
        y_label: y_label(r.plane).into(),
        x: r.omega.clone(),
        y: r.y.clone(),
        z,
        scale: ColorScale::Diverging {
            center: 0.0,
            min: lo,
            max: hi,
        },
        colorbar_label: COLORBAR_LABEL.into(),
        overlays,
        labels,
        markers,
        bands: vec![],
        legend: LegendPosition::Auto,
        x2: None,
        omitted_note: OMITTED_NOTE.into(),
    }
}

/// The Ince–Strutt pair: the undamped map (ζ = 0) and the damped map side by side.
pub fn ince_strutt_pair(undamped: HeatMap, damped: HeatMap, title: &str) -> Panels {
    Panels {
        title: title.to_string(),
        columns: 2,
        charts: vec![undamped.into(), damped.into()],
    }
}

/// Summary chart: critical y (κ or ζ) of each tongue n against the swept parameter, one
/// series per order (labelled `n=1, μ=−1`, …), points where the tongue opens in the
/// searched range.
pub fn critical_chart(stack: &strutt_map::stack::MapStack, title: &str) -> strutt_plot::Chart {
    use strutt_plot::{LineChart, LineStyle, Marker, MarkerShape, Series};
    let plane = stack
        .maps
        .first()
        .map_or(Plane::OmegaKappa, |m| m.raster.plane);
    let mut orders: Vec<u32> = stack.critical.iter().flatten().map(|c| c.order).collect();
    orders.sort_unstable();
    orders.dedup();
    let shapes = [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::Triangle,
        MarkerShape::Diamond,
        MarkerShape::Cross,
    ];
    let mut series = Vec::new();
    let mut markers = Vec::new();
    for (k, &n) in orders.iter().enumerate() {
        let mut points = Vec::new();
        for (v, cs) in stack.values.iter().zip(&stack.critical) {
            if let Some(c) = cs.iter().find(|c| c.order == n) {
                points.push((*v, c.y));
                markers.push(Marker {
                    x: *v,
                    y: c.y,
                    label: None,
                    shape: shapes[k % shapes.len()],
                    color: Some(k),
                });
            }
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mu = strutt_map::TongueKind::of_order(n).multiplier();
        series.push(Series {
            name: format!("n={n}, μ={}", if mu < 0.0 { "−1" } else { "+1" }),
            points,
            style: LineStyle::Solid,
            color: Some(k),
        });
    }
    // Pad the x range so that the end markers are not clipped; y from 0 (the critical value
    // is non-negative) to a little above the largest point.
    let (mut lo, mut hi) = stack
        .values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo >= hi {
        let d = if lo.is_finite() && lo != 0.0 {
            0.1 * lo.abs()
        } else {
            0.1
        };
        lo -= d;
        hi += d;
    }
    let pad = 0.04 * (hi - lo);
    let y_max = markers.iter().map(|m| m.y).fold(0.0, f64::max);
    let y_range = (y_max > 0.0).then_some((0.0, 1.08 * y_max));
    strutt_plot::Chart::Line(LineChart {
        title: title.into(),
        x_range: Some((lo - pad, hi + pad)),
        y_range,
        x_label: strutt_map::stack::parameter_label(stack.parameter).into(),
        y_label: match plane {
            Plane::OmegaKappa => "critical stiffness variation κ".into(),
            Plane::OmegaZeta => "critical damping ratio ζ".into(),
        },
        series,
        markers,
        ..LineChart::default()
    })
}

/// The symbol of an axis label: the last word before its parenthesised description
/// ("mesh phase γ (mesh cycles)" → "γ", "worm stiffness k_w (N m/rad)" → "k_w").
fn axis_symbol(label: &str) -> &str {
    let head = label.split(" (").next().unwrap_or(label).trim();
    head.rsplit(' ').next().unwrap_or(head)
}

/// Heat-map chart of a drive map: the leading exponent ln ρ / T over (pinion rpm, y), the
/// refined boundaries as points by instability type, the operating range as a band and the
/// case's y as a dashed line. `rpm_of` converts Ω to rpm.
pub fn drive_chart(
    map: &strutt_map::drive::DriveMap,
    title: &str,
    y_label: &str,
    rpm_of: &dyn Fn(f64) -> f64,
    operating: Option<[f64; 2]>,
    case_y: Option<f64>,
) -> strutt_plot::HeatMap {
    use strutt_plot::{ColorScale, HeatMap, LegendPosition, LineStyle, Polyline, XBand};
    let x: Vec<f64> = map.omega.iter().map(|&w| rpm_of(w)).collect();
    let (nx, ny) = (x.len(), map.y.len());
    let mut z = vec![0.0; nx * ny];
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for iy in 0..ny {
        for ix in 0..nx {
            let v = map.exponent[iy][ix];
            z[ix * ny + iy] = v;
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    let span = lo.abs().max(hi.abs()).max(1e-6);
    let scale = ColorScale::Diverging {
        center: 0.0,
        min: lo.min(-0.25 * span),
        max: hi.max(0.25 * span),
    };
    let mut overlays = Vec::new();
    for (kind, name, color) in [
        (
            strutt_floquet::drive::DriveInstability::Flip,
            "boundary, flip (μ = −1)",
            0usize,
        ),
        (
            strutt_floquet::drive::DriveInstability::Divergence,
            "boundary, divergence (μ = +1)",
            1,
        ),
        (
            strutt_floquet::drive::DriveInstability::NeimarkSacker,
            "boundary, Neimark–Sacker (complex pair)",
            2,
        ),
    ] {
        let pts: Vec<(f64, f64)> = map
            .boundaries
            .iter()
            .filter(|b| b.instability == kind)
            .map(|b| (rpm_of(b.omega), b.y))
            .collect();
        if !pts.is_empty() {
            overlays.push(Polyline {
                points: pts,
                style: LineStyle::Points(2.0),
                color: Some(color),
                label: Some(name.into()),
                ..Default::default()
            });
        }
    }
    if let (Some(g), Some(first), Some(last)) = (case_y, x.first(), x.last()) {
        overlays.push(Polyline {
            points: vec![(*first, g), (*last, g)],
            style: LineStyle::Dashed,
            color: None,
            label: Some(format!(
                "case {} = {}",
                axis_symbol(y_label),
                strutt_model::view::sig4(g)
            )),
            ..Default::default()
        });
    }
    HeatMap {
        title: title.into(),
        x_label: "pinion speed (rpm)".into(),
        y_label: y_label.into(),
        x,
        y: map.y.clone(),
        z,
        scale,
        colorbar_label: "Floquet exponent λ = ln ρ / T   (λ > 0 unstable)".into(),
        overlays,
        labels: vec![],
        markers: vec![],
        bands: operating
            .map(|[a, b]| {
                vec![XBand {
                    x_min: a,
                    x_max: b,
                    label: Some("operating range".into()),
                }]
            })
            .unwrap_or_default(),
        legend: LegendPosition::default(),
        x2: None,
        omitted_note: String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 × 20 Ω × κ raster whose cells are unstable in `islands` (column range, row
    /// range), stable elsewhere.
    fn raster(islands: &[(std::ops::Range<usize>, std::ops::Range<usize>)]) -> strutt_map::Raster {
        let n = 20;
        let unstable = |i: usize, j: usize| {
            islands
                .iter()
                .any(|(a, b)| a.contains(&i) && b.contains(&j))
        };
        strutt_map::Raster {
            plane: Plane::OmegaKappa,
            omega: (0..n).map(|i| i as f64).collect(),
            y: (0..n).map(|j| j as f64).collect(),
            spectral_radius: (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| if unstable(i, j) { 1.5 } else { 0.9 })
                        .collect()
                })
                .collect(),
            stable: (0..n)
                .map(|i| (0..n).map(|j| !unstable(i, j)).collect())
                .collect(),
            marginal: vec![vec![false; n]; n],
            inaccurate_points: 0,
            first_inaccurate: None,
            trace: vec![vec![0.0; n]; n],
            det: vec![vec![0.81; n]; n],
            liouville_residual_max: 0.0,
        }
    }

    /// Edges of one tongue traced on rows 2–5 and 7–10 (the tracer skips row 6, where the
    /// tongue is closed), around cells 8–11.
    fn edges() -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let rows = [2.0, 3.0, 4.0, 5.0, 7.0, 8.0, 9.0, 10.0];
        (
            rows.iter().map(|&y| [7.6, y]).collect(),
            rows.iter().map(|&y| [11.4, y]).collect(),
        )
    }

    /// Two islands one raster row apart (row 6 stable) stay two closed paths, neither
    /// crossing row 6; with row 6 unstable (one island) the same traced points give one
    /// closed path.
    #[test]
    fn two_islands_one_cell_apart_stay_two_closed_paths() {
        let (l, r) = edges();
        let two = raster(&[(8..12, 2..6), (8..12, 7..11)]);
        let closed = |a: &Row, b: &Row| raster_closed_between(&two, a, b);
        let paths = tongue_paths(&l, &r, None, 19.0, &closed);
        assert_eq!(paths.len(), 2, "{paths:?}");
        for p in &paths {
            assert_eq!(p.first(), p.last(), "closed: {p:?}");
            let (lo, hi) = p
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), q| (a.min(q.1), b.max(q.1)));
            assert!(hi < 6.0 || lo > 6.0, "path crosses the stable row 6: {p:?}");
        }
        let one = raster(&[(8..12, 2..11)]);
        let closed = |a: &Row, b: &Row| raster_closed_between(&one, a, b);
        let paths = tongue_paths(&l, &r, None, 19.0, &closed);
        assert_eq!(paths.len(), 1);
        // Ends at row 10, short of the map edge (19): closed there too.
        assert_eq!(paths[0].first(), paths[0].last());
    }

    /// A tongue open to the map edge with its tip inside: one path from the outer left point
    /// through the tip to the outer right point, not closed across the edge.
    #[test]
    fn open_tongue_is_one_path_through_its_tip() {
        let l: Vec<[f64; 2]> = (1..=19)
            .map(|j| [10.0 - 0.2 * j as f64, j as f64])
            .collect();
        let r: Vec<[f64; 2]> = (1..=19)
            .map(|j| [10.0 + 0.2 * j as f64, j as f64])
            .collect();
        let never = |_: &Row, _: &Row| false;
        let paths = tongue_paths(&l, &r, Some([10.0, 0.0]), 19.0, &never);
        assert_eq!(paths.len(), 1);
        let p = &paths[0];
        assert_eq!(p.len(), 39);
        assert_eq!(p[19], (10.0, 0.0));
        assert_eq!(p[0], l[18].into());
        assert_eq!(p[38], r[18].into());
    }

    #[test]
    fn axis_symbols() {
        assert_eq!(axis_symbol("mesh phase γ (mesh cycles)"), "γ");
        assert_eq!(axis_symbol("worm stiffness k_w (N m/rad)"), "k_w");
        assert_eq!(axis_symbol("κ (stiffness variation, both meshes)"), "κ");
    }
}
