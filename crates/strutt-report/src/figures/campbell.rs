//! The Campbell diagrams: frequency (Hz) against pinion speed (rpm).
//!
//! Single mesh ([`campbell_chart`]): the natural frequency (bold) and, of the crossings ranked
//! by excitation ([`strutt_model::campbell::rank_crossings`], [`single_mesh_excitation`]), the
//! [`FORCED_LINES`] most excited mesh-order lines j f_e and [`PARAMETRIC_LINES`] most excited
//! parametric lines 2 f_k / n (dotted), their crossings marked: forced ● labelled "j×",
//! parametric ◆ labelled "2/n". The rest is left out (the caller's caption says how many).
//!
//! Whole drive ([`drive_campbell_chart`]): the modes, the order lines j f_e and n f_e / 2 of
//! the orders the report text lists, and every resonance the text lists marked on them. The
//! y range is chosen from the marked crossings (modes far above them are named at the top
//! edge instead of squeezing the crossings into the bottom of the chart).
//!
//! Both put the legend outside the plot area (right) and label every order line at the end
//! where it leaves the plot; labels that would overlap are dropped by the renderer.

use strutt_model::Params;
use strutt_model::campbell::{Campbell, CrossingKind, ModeExcitation, RankedCrossing};
use strutt_model::drive::{Mode as DriveMode, Resonance, ResonanceKind};
use strutt_model::view::sig4;
use strutt_plot::{
    LegendPosition, LineChart, LineStyle, Marker, MarkerShape, SecondaryAxis, Series, TextLabel,
    XBand,
};

/// Parametric lines drawn (and marked, labelled): the most strongly excited orders.
pub const PARAMETRIC_LINES: usize = 10;
/// Forced mesh-order lines drawn (and their crossings marked, labelled): the most strongly
/// excited orders. More cannot be read: 138 order lines below 150 rpm were a solid wedge.
pub const FORCED_LINES: usize = 8;
/// A stiffness harmonic at or below this is rounding of one that vanishes analytically
/// (sin(jπ(ε_α − 1)) = 0 for the rectangular wave).
pub const NEGLIGIBLE_HARMONIC: f64 = 1e-12;

/// What excites the single mesh's one mode, per order (for
/// [`strutt_model::campbell::rank_crossings`]): forced order j carries F̄ |κ_j| + η_j (the
/// stiffness harmonic acting on the mean deflection F̄, and the STE harmonic, whose forcing
/// η_j j²Ω² is η_j at the resonance jΩ = 1; both in units of l_c, phases ignored: an upper
/// bound), tongue n the stiffness harmonic |κ_n| (it sets the width of tongue n to first
/// order). The mode is the mesh deflection itself, so its weight on the mesh is 1.
pub fn single_mesh_excitation(
    p: &Params,
    mesh_orders: usize,
    parametric_orders: usize,
) -> ModeExcitation {
    let n = mesh_orders.max(parametric_orders);
    let mut kappa = vec![0.0; n];
    for h in p.stiffness.harmonics(n) {
        if let Some(v) = (h.order as usize)
            .checked_sub(1)
            .and_then(|i| kappa.get_mut(i))
            && h.amplitude.abs() > NEGLIGIBLE_HARMONIC
        {
            *v = h.amplitude.abs();
        }
    }
    let eta = |j: usize| -> f64 {
        p.ste
            .iter()
            .filter(|h| h.order as usize == j)
            .map(|h| h.amplitude)
            .sum()
    };
    ModeExcitation {
        forced: (1..=mesh_orders)
            .map(|j| p.fbar.abs() * kappa[j - 1] + eta(j))
            .collect(),
        parametric: kappa[..parametric_orders].to_vec(),
    }
}

/// The crossings a chart draws: the [`FORCED_LINES`] strongest forced and [`PARAMETRIC_LINES`]
/// strongest parametric crossings of `ranking` that carry any excitation.
pub fn drawn(ranking: &[RankedCrossing]) -> Vec<RankedCrossing> {
    ranking
        .iter()
        .filter(|r| {
            r.excitation > 0.0
                && r.rank
                    < match r.kind {
                        CrossingKind::Forced => FORCED_LINES,
                        CrossingKind::Parametric => PARAMETRIC_LINES,
                    }
        })
        .copied()
        .collect()
}

/// Headroom above the highest marked crossing (fraction of its frequency).
const HEADROOM: f64 = 0.3;

/// Where a line through the origin with slope `slope` (Hz per rpm) leaves the plot
/// [x0, x1] × [0, ytop], and a label position just inside that end.
fn line_end_label(slope: f64, x: (f64, f64), ytop: f64, text: String) -> TextLabel {
    let (x0, x1) = x;
    let y_right = slope * x1;
    let (lx, ly) = if y_right > ytop {
        // Leaves through the top: label just below the top edge, left of the exit.
        let xe = ytop / slope;
        (xe - 0.02 * (x1 - x0), 0.96 * ytop)
    } else {
        // Leaves through the right edge: label left of it, on the line.
        let xl = x1 - 0.035 * (x1 - x0);
        (xl, slope * xl)
    };
    TextLabel {
        x: lx.max(x0),
        y: ly,
        text,
        optional: true,
        // Near its line's end or not at all.
        max_shift: 1,
    }
}

/// The chart of `c`, titled with the case name: the order lines and crossings of
/// [`drawn`]`(ranking)` only (the strongest; a caption must say what is left out).
pub fn campbell_chart(c: &Campbell, ranking: &[RankedCrossing], case: &str) -> LineChart {
    let [lo, hi] = c.rpm;
    let fmax = c.modes.iter().map(|m| m.hz).fold(0.0, f64::max);
    let ytop = 1.15 * fmax;
    let mut series = Vec::new();
    let mut labels = Vec::new();
    let shown = drawn(ranking);
    let mut forced_orders: Vec<usize> = shown
        .iter()
        .filter(|r| r.kind == CrossingKind::Forced)
        .map(|r| c.crossings[r.index].order)
        .collect();
    forced_orders.sort_unstable();
    forced_orders.dedup();
    let mut first_order = true;
    for j in forced_orders {
        // Clip each order line at the top of the chart.
        let rpm_top = (60.0 * ytop / (j as f64 * c.pinion_teeth as f64)).min(hi);
        let x1 = rpm_top.max(lo);
        series.push(Series {
            name: if first_order {
                first_order = false;
                "mesh orders j·f_e (the most excited)".into()
            } else {
                String::new()
            },
            points: vec![
                (lo, j as f64 * c.mesh_hz(lo)),
                (x1, j as f64 * c.mesh_hz(x1)),
            ],
            style: LineStyle::Solid,
            color: Some(5),
        });
        if x1 > lo {
            let slope = j as f64 * c.pinion_teeth as f64 / 60.0;
            labels.push(line_end_label(slope, (lo, hi), ytop, format!("j={j}")));
        }
    }
    for (k, m) in c.modes.iter().enumerate() {
        series.push(Series {
            name: format!("{} f = {} Hz", m.label, sig4(m.hz)),
            points: vec![(lo, m.hz), (hi, m.hz)],
            style: LineStyle::Solid,
            color: Some(if k == 0 { 0 } else { (k + 1) % 5 }),
        });
    }
    // Parametric lines 2f/n for the low orders (the strongest tongues), drawn from the left
    // edge to their crossing with the mesh line; higher orders are marked only.
    let mut first_par = true;
    for x in shown
        .iter()
        .filter(|r| r.kind == CrossingKind::Parametric)
        .map(|r| &c.crossings[r.index])
    {
        series.push(Series {
            name: if first_par {
                "parametric 2f/n (the most excited)".into()
            } else {
                String::new()
            },
            points: vec![(lo, x.hz), (x.rpm, x.hz)],
            style: LineStyle::Dotted,
            color: Some(1),
        });
        first_par = false;
    }
    // The drawn crossings are marked and offered a label, strongest first; the renderer drops
    // the labels that find no free place.
    let markers = shown
        .iter()
        .map(|r| &c.crossings[r.index])
        .map(|x| Marker {
            x: x.rpm,
            y: x.hz,
            label: Some(match x.kind {
                CrossingKind::Forced => format!("{}×", x.order),
                CrossingKind::Parametric => format!("2/{}", x.order),
            }),
            shape: match x.kind {
                CrossingKind::Forced => MarkerShape::Circle,
                CrossingKind::Parametric => MarkerShape::Diamond,
            },
            color: Some(match x.kind {
                CrossingKind::Forced => 0,
                CrossingKind::Parametric => 1,
            }),
        })
        .collect();
    series.push(crossing_key("crossings: ● j× forced, ◆ 2/n parametric"));
    // Ω of the first mode along the top: Ω = f_e / f_1 = Z1 rpm / (60 f_1).
    let x2 = c.modes.first().map(|m| {
        SecondaryAxis::proportional(
            format!("Ω = f_e / f ({})", m.label),
            c.pinion_teeth as f64 / (60.0 * m.hz),
        )
    });
    LineChart {
        title: format!("{case} — Campbell diagram"),
        x_label: "pinion speed (rpm)".into(),
        y_label: "frequency (Hz)".into(),
        x_range: Some((lo, hi)),
        y_range: Some((0.0, ytop)),
        series,
        markers,
        labels,
        legend: LegendPosition::Right,
        x2,
        ..Default::default()
    }
}

/// A legend entry (no line) explaining the crossing markers.
fn crossing_key(text: &str) -> Series {
    Series {
        name: text.into(),
        points: vec![],
        style: LineStyle::Points(4.0),
        color: Some(0),
    }
}

/// The short name of a drive mode for the legend: the parenthesised symmetry word of a
/// pinion mode ("symmetric"), else the whole label ("bull gear").
fn short_mode_label(label: &str) -> &str {
    match (label.rfind('('), label.rfind(')')) {
        (Some(a), Some(b)) if b > a + 1 => &label[a + 1..b],
        _ => label,
    }
}

/// Frequency of a resonance on the Campbell diagram: the mode's f_i (forced: j f_e = f_i;
/// primary: n f_e / 2 = f_i) or the mean (f_i + f_k) / 2 of a sum resonance (n f_e / 2 =
/// (f_i + f_k) / 2), i.e. where the order line meets the mode line.
pub fn resonance_hz(r: &Resonance, modes: &[DriveMode]) -> f64 {
    let f = |i: usize| modes.get(i).map_or(f64::NAN, |m| m.frequency_hz);
    match r.kind {
        ResonanceKind::Forced | ResonanceKind::Primary => f(r.modes[0]),
        ResonanceKind::Sum => 0.5 * (f(r.modes[0]) + f(r.modes.get(1).copied().unwrap_or(0))),
    }
}

/// Campbell diagram of a whole drive (`[drive]` case `name`, `pinion_teeth` Z_p): its modes
/// (horizontal), the forced lines j f_e and the parametric lines n f_e / 2 for orders
/// 1..=`orders`, and every resonance of `resonances` (the list the report text prints:
/// orders ≤ `orders`, inside `range`) marked where its order line meets its mode line. The
/// x axis spans 0 … 1.2 × the top of the operating range (shaded); the y axis spans 0 …
/// 1.3 × the highest marked crossing (when there is one), so the crossings fill the chart,
/// and the modes above it are named at its top edge.
pub fn drive_campbell_chart(
    name: &str,
    pinion_teeth: u32,
    modes: &[DriveMode],
    resonances: &[Resonance],
    range: [f64; 2],
    orders: u32,
) -> LineChart {
    let zp = pinion_teeth as f64;
    let top_rpm = (range[1] * 1.2).max(1.0);
    let x = (0.0, top_rpm);
    // f_e = Z_p rpm / 60.
    let fe = |rpm: f64| zp * rpm / 60.0;
    let marked: Vec<(f64, f64)> = resonances
        .iter()
        .map(|r| (r.rpm, resonance_hz(r, modes)))
        .collect();
    let fmax = modes.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
    let ytop = match marked
        .iter()
        .map(|p| p.1)
        .filter(|v| v.is_finite())
        .reduce(f64::max)
    {
        Some(y) => ((1.0 + HEADROOM) * y).min(1.2 * fmax),
        // No crossing: up to the highest order line at the right edge, or above the
        // lowest mode, whichever is higher (but no higher than the modes need).
        None => {
            let fmin = modes
                .iter()
                .map(|m| m.frequency_hz)
                .fold(f64::INFINITY, f64::min);
            (orders as f64 * fe(top_rpm))
                .max(1.2 * fmin)
                .min(1.2 * fmax)
                .max(1.0)
        }
    };
    let mut series: Vec<Series> = Vec::new();
    let mut above = Vec::new();
    for (i, m) in modes.iter().enumerate() {
        let off = m.frequency_hz > ytop;
        if off {
            above.push(i.to_string());
        }
        series.push(Series {
            name: format!(
                "mode {i}: {} Hz{} ({})",
                sig4(m.frequency_hz),
                if off { " ↑" } else { "" },
                short_mode_label(&m.label),
            ),
            points: if off {
                vec![]
            } else {
                vec![(0.0, m.frequency_hz), (top_rpm, m.frequency_hz)]
            },
            style: LineStyle::Solid,
            color: Some(i),
        });
    }
    let mut labels = Vec::new();
    for j in 1..=orders {
        series.push(Series {
            name: if j == 1 {
                format!("j f_e, forced (j = 1…{orders})")
            } else {
                String::new()
            },
            points: vec![(0.0, 0.0), (top_rpm, j as f64 * fe(top_rpm))],
            style: LineStyle::Dashed,
            color: Some(4),
        });
        // j f_e = (2j) f_e / 2: the parametric line of order 2j is the same line.
        let text = if 2 * j <= orders {
            format!("j={j}, n={}", 2 * j)
        } else {
            format!("j={j}")
        };
        labels.push(line_end_label(j as f64 * zp / 60.0, x, ytop, text));
    }
    for n in 1..=orders {
        // Primary parametric resonance f_e = 2 f_i / n ⇔ f_i = n f_e / 2.
        series.push(Series {
            name: if n == 1 {
                format!("n f_e / 2, parametric (n = 1…{orders})")
            } else {
                String::new()
            },
            points: vec![(0.0, 0.0), (top_rpm, n as f64 * fe(top_rpm) / 2.0)],
            style: LineStyle::Dotted,
            color: Some(5),
        });
        if n % 2 == 1 {
            labels.push(line_end_label(
                n as f64 * zp / 120.0,
                x,
                ytop,
                format!("n={n}"),
            ));
        }
    }
    series.push(crossing_key(
        if resonances.iter().any(|r| r.kind == ResonanceKind::Sum) {
            "crossings: ● j× forced, ◆ 2/n parametric, ■ sum"
        } else {
            "crossings: ● j× forced, ◆ 2/n parametric"
        },
    ));
    if !above.is_empty() {
        // First, so the line labels avoid it.
        labels.insert(
            0,
            TextLabel {
                // Along the bottom, where it leaves the line labels at the top free.
                x: 0.6 * top_rpm,
                y: 0.04 * ytop,
                text: format!(
                    "↑ above the chart: mode{} {} (no listed crossing)",
                    if above.len() > 1 { "s" } else { "" },
                    above.join(", ")
                ),
                optional: true,
                max_shift: 3,
            },
        );
    }
    let multi = resonances
        .iter()
        .flat_map(|r| r.modes.iter())
        .any(|&m| m != resonances[0].modes[0]);
    let markers = resonances
        .iter()
        .zip(&marked)
        .map(|(r, &(rpm, hz))| {
            let of = if multi || r.kind == ResonanceKind::Sum {
                let m: Vec<String> = r.modes.iter().map(|m| m.to_string()).collect();
                format!(", mode {}", m.join("+"))
            } else {
                String::new()
            };
            let (label, shape, color) = match r.kind {
                // As the single-mesh chart: "j×" forced, "2/n" parametric (f_e = 2 f / n).
                ResonanceKind::Forced => (format!("{}×{of}", r.order), MarkerShape::Circle, 0),
                ResonanceKind::Primary => (format!("2/{}{of}", r.order), MarkerShape::Diamond, 1),
                ResonanceKind::Sum => (format!("sum n={}{of}", r.order), MarkerShape::Square, 2),
            };
            Marker {
                x: rpm,
                y: hz,
                label: Some(label),
                shape,
                color: Some(color),
            }
        })
        .collect();
    LineChart {
        title: format!("{name}: Campbell diagram of the whole drive"),
        x_label: "pinion speed (rpm)".into(),
        y_label: "frequency (Hz)".into(),
        x_range: Some(x),
        y_range: Some((0.0, ytop)),
        series,
        markers,
        labels,
        legend: LegendPosition::Right,
        bands: vec![XBand {
            x_min: range[0],
            x_max: range[1],
            label: Some("operating range".into()),
        }],
        // Ω = f_e / f_0 of the lowest mode along the top.
        x2: modes.first().map(|m| {
            SecondaryAxis::proportional(
                format!("Ω = f_e / f₀ (mode 0, {} Hz)", sig4(m.frequency_hz)),
                zp / (60.0 * m.frequency_hz),
            )
        }),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strutt_plot::{Chart, ChartLayout, LabelKind};

    fn case_path(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../reports/cases")
            .join(name)
    }

    fn render(c: LineChart) -> ChartLayout {
        let chart = Chart::Line(c);
        let (w, h) = chart.default_size();
        strutt_plot::layout(&chart, w, h).unwrap().remove(0)
    }

    fn no_label_overlaps(l: &ChartLayout) {
        let boxes: Vec<_> = l.labels.iter().filter_map(|p| p.rect).collect();
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                assert!(!a.overlaps(b), "labels overlap: {a:?} and {b:?}");
            }
        }
    }

    /// The drive's chart marks every resonance the report text lists (orders ≤ 6 in the
    /// operating range) at the crossing of its order line with its mode line, computed here
    /// from the closed forms (forced j Z_p n / 60 = f_i, primary n Z_p n / 120 = f_i, sum
    /// n Z_p n / 60 = f_i + f_k): the model's rpm agrees to 1e-12 relative and the drawn
    /// marker to half a pixel (the renderer rounds to whole pixels). The y range contains every
    /// crossing and stops below the 863/872 Hz pinion modes, so the crossings at 128 Hz fill
    /// more than half of the plot height; every crossing label is drawn, none overlap.
    #[test]
    fn drive_chart_marks_the_listed_crossings() {
        let case = strutt_model::DriveCase::load(&case_path("dual_pinion.toml"))
            .unwrap()
            .unwrap();
        let model = &case.model;
        let modes = model.modes(case.engaged());
        let range = [5.0, 160.0];
        let mut res = model.resonances(&modes, 6);
        res.retain(|r| r.rpm >= range[0] && r.rpm <= range[1]);
        assert!(!res.is_empty());
        let zp = model.pinion_teeth as f64;
        let c = drive_campbell_chart(&case.name, model.pinion_teeth, &modes, &res, range, 6);
        let l = render(c.clone());
        assert_eq!(
            l.markers.len(),
            res.len(),
            "every listed crossing is marked"
        );
        let f = |i: usize| modes[i].frequency_hz;
        for (r, px) in res.iter().zip(&l.markers) {
            let (rpm, hz) = match r.kind {
                ResonanceKind::Forced => {
                    (60.0 * f(r.modes[0]) / (r.order as f64 * zp), f(r.modes[0]))
                }
                ResonanceKind::Primary => {
                    (120.0 * f(r.modes[0]) / (r.order as f64 * zp), f(r.modes[0]))
                }
                ResonanceKind::Sum => {
                    let s = f(r.modes[0]) + f(r.modes[1]);
                    (60.0 * s / (r.order as f64 * zp), 0.5 * s)
                }
            };
            assert!((r.rpm - rpm).abs() <= 1e-12 * rpm, "{} vs {rpm}", r.rpm);
            let want = l.px((rpm, hz));
            assert!(
                (px.0 - want.0).abs() <= 0.5 && (px.1 - want.1).abs() <= 0.5,
                "marker {px:?} vs {want:?} for {r:?}"
            );
            assert!(hz >= l.y_range.0 && hz <= l.y_range.1);
            assert!(rpm >= l.x_range.0 && rpm <= l.x_range.1);
        }
        let top = res
            .iter()
            .map(|r| resonance_hz(r, &modes))
            .fold(0.0, f64::max);
        assert!(l.y_range.1 < f(1), "the far pinion modes are off the chart");
        assert!(top / l.y_range.1 > 0.5, "crossings use the chart's height");
        let dropped: Vec<_> = l
            .labels
            .iter()
            .filter(|p| p.kind == LabelKind::Marker && p.rect.is_none())
            .collect();
        assert!(dropped.is_empty(), "crossing labels dropped: {dropped:?}");
        no_label_overlaps(&l);
        // The legend is outside the plot area: it covers no crossing.
        let lg = l.legend.unwrap();
        assert!(lg.x0 >= l.plot_area.x1);
        // Lines: j = 1…6 forced and n = 1…6 parametric, as the text's order limit.
        assert!(c.series.iter().any(|s| s.name.contains("j = 1…6")));
        assert!(c.series.iter().any(|s| s.name.contains("n = 1…6")));
    }

    /// The single-mesh chart of spur_19_87 (500–3000 rpm): the most excited crossings (ranked
    /// by the hand-checked excitation) are marked at their closed-form positions (forced
    /// 60 f / (j Z1) at f, parametric 120 f / (n Z1) at 2f/n) to half a pixel, inside the y
    /// range, no weaker crossing displaces a stronger one, and the labels never overlap.
    #[test]
    fn single_mesh_chart_marks_the_most_excited_crossings() {
        use strutt_model::campbell::{CampbellOptions, Mode, campbell};
        let case = strutt_model::Case::load(&case_path("spur_19_87.toml")).unwrap();
        let conv = case.conversion.as_ref().unwrap();
        let fnat = conv.natural_hz();
        let z1 = conv.pinion_teeth as f64;
        let c = campbell(
            &[Mode {
                label: "mesh mode".into(),
                hz: fnat,
            }],
            conv.pinion_teeth,
            &CampbellOptions {
                rpm: [500.0, 3000.0],
                mesh_orders: None,
                parametric_orders: None,
            },
        )
        .unwrap();
        let exc = single_mesh_excitation(&case.params, c.mesh_orders, c.parametric_orders);
        let ranking = strutt_model::campbell::rank_crossings(&c, std::slice::from_ref(&exc));
        let shown = drawn(&ranking);
        let l = render(campbell_chart(&c, &ranking, &case.name));
        // The drawn crossings: the FORCED_LINES most excited forced orders (excitation
        // F̄ κ_j + η_j) and the PARAMETRIC_LINES most excited tongues (κ_n), each marked once.
        let n_forced = shown
            .iter()
            .filter(|r| r.kind == CrossingKind::Forced)
            .count();
        assert_eq!(n_forced, FORCED_LINES);
        assert_eq!(shown.len() - n_forced, PARAMETRIC_LINES);
        assert_eq!(l.markers.len(), shown.len());
        // No order left out carries more excitation than a drawn one of its kind.
        for r in &ranking {
            if !shown.contains(r) {
                let weakest = shown
                    .iter()
                    .filter(|d| d.kind == r.kind)
                    .map(|d| d.excitation)
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    r.excitation <= weakest,
                    "{r:?} left out, weakest drawn {weakest}"
                );
            }
        }
        // spur_19_87's forced excitation by hand for j = 3: F̄ κ_3 (F̄ = 1, no STE at j = 3),
        // κ_3 = 2 (k_d − k_s) |sin(3π(ε − 1))| / (3π) of the rectangular wave.
        let (kd, ks) = strutt_model::stiffness::rect_levels(1.6, 0.7727);
        let k3 = 2.0 * (kd - ks) * (3.0 * std::f64::consts::PI * 0.6).sin().abs()
            / (3.0 * std::f64::consts::PI);
        assert!(
            (exc.forced[2] - case.params.fbar * k3).abs() < 1e-12,
            "{} vs {k3}",
            exc.forced[2]
        );
        for x in shown.iter().map(|r| &c.crossings[r.index]) {
            let (rpm, hz) = match x.kind {
                CrossingKind::Forced => (60.0 * fnat / (x.order as f64 * z1), fnat),
                CrossingKind::Parametric => (
                    120.0 * fnat / (x.order as f64 * z1),
                    2.0 * fnat / x.order as f64,
                ),
            };
            assert!((x.rpm - rpm).abs() <= 1e-12 * rpm);
            assert!(hz >= l.y_range.0 && hz <= l.y_range.1);
            let want = l.px((rpm, hz));
            assert!(
                l.markers
                    .iter()
                    .any(|p| (p.0 - want.0).abs() <= 0.5 && (p.1 - want.1).abs() <= 0.5),
                "no marker at {want:?} for {x:?}"
            );
        }
        no_label_overlaps(&l);
    }
}
