//! The Campbell diagrams: frequency (Hz) against pinion speed (rpm).
//!
//! Single mesh ([`campbell_chart`]): mesh-order lines j f_e, the natural frequency (bold),
//! the parametric lines 2 f_k / n that meet the mesh line inside the range (dotted), and every
//! crossing marked: forced resonances ● labelled "j×", parametric ◆ labelled "2/n".
//!
//! Whole drive ([`drive_campbell_chart`]): the modes, the order lines j f_e and n f_e / 2 of
//! the orders the report text lists, and every resonance the text lists marked on them. The
//! y range is chosen from the marked crossings (modes far above them are named at the top
//! edge instead of squeezing the crossings into the bottom of the chart).
//!
//! Both put the legend outside the plot area (right) and label every order line at the end
//! where it leaves the plot; labels that would overlap are dropped by the renderer.

use strutt_model::campbell::{Campbell, CrossingKind};
use strutt_model::drive::{Mode as DriveMode, Resonance, ResonanceKind};
use strutt_model::view::sig4;
use strutt_plot::{
    LegendPosition, LineChart, LineStyle, Marker, MarkerShape, SecondaryAxis, Series, TextLabel,
    XBand,
};

/// Parametric orders n drawn as lines (and labelled); all are marked.
const PARAMETRIC_LINES: usize = 10;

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

/// The chart of `c`, titled with the case name.
pub fn campbell_chart(c: &Campbell, case: &str) -> LineChart {
    let [lo, hi] = c.rpm;
    let fmax = c.modes.iter().map(|m| m.hz).fold(0.0, f64::max);
    let ytop = 1.15 * fmax;
    let mut series = Vec::new();
    let mut labels = Vec::new();
    for j in 1..=c.mesh_orders {
        // Clip each order line at the top of the chart.
        let rpm_top = (60.0 * ytop / (j as f64 * c.pinion_teeth as f64)).min(hi);
        let x1 = rpm_top.max(lo);
        series.push(Series {
            name: if j == 1 {
                "mesh orders j·f_e".into()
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
    let n_par = c
        .crossings
        .iter()
        .filter(|x| x.kind == CrossingKind::Parametric)
        .count();
    let mut first_par = true;
    for x in c
        .crossings
        .iter()
        .filter(|x| x.kind == CrossingKind::Parametric && x.order <= PARAMETRIC_LINES)
    {
        series.push(Series {
            name: if first_par {
                if n_par > PARAMETRIC_LINES {
                    format!("parametric 2f/n (lines n ≤ {PARAMETRIC_LINES}, ◆ every n)")
                } else {
                    "parametric 2f/n".into()
                }
            } else {
                String::new()
            },
            points: vec![(lo, x.hz), (x.rpm, x.hz)],
            style: LineStyle::Dotted,
            color: Some(1),
        });
        first_par = false;
    }
    // Every crossing is marked and offered a label; the renderer drops the labels that find
    // no free place (the report's table lists every crossing). Labels are placed in order,
    // so the forced crossings and then the low parametric orders come first.
    let mut ordered: Vec<&strutt_model::campbell::Crossing> = c.crossings.iter().collect();
    ordered.sort_by_key(|x| (x.kind == CrossingKind::Parametric, x.order));
    let markers = ordered
        .into_iter()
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

    /// The single-mesh chart of spur_19_87 (500–3000 rpm): every crossing is marked at its
    /// closed-form position (forced 60 f / (j Z1) at f, parametric 120 f / (n Z1) at 2f/n) to
    /// half a pixel, inside the y range, and the labels drawn never overlap.
    #[test]
    fn single_mesh_chart_marks_every_crossing() {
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
        let l = render(campbell_chart(&c, &case.name));
        assert_eq!(l.markers.len(), c.crossings.len());
        for x in &c.crossings {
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
