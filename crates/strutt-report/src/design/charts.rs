//! The report's charts, built from result structs (maps from `figures::map`, the time
//! response from `figures::simulate`).

use super::results::{CurvePoint, Results, StudyCurve};
use crate::figures::decimate_minmax;
use crate::figures::map::{
    OMEGA_LABEL, OperatingPoint, heat_map, in_pinion_rpm, ince_strutt_pair, with_y_axis_for,
};
use crate::figures::simulate::simulation_charts;
use crate::margin::OperatingRange;
use strutt_hb::Frc;
use strutt_map::StabilityMap;
use strutt_model::Case;
use strutt_plot::{
    Chart, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Panels, Scatter,
    ScatterGroup, Series, VLine, XBand,
};
use strutt_sim::Simulation;

fn band(range: &OperatingRange) -> Option<XBand> {
    let [a, b] = range.omega;
    (b > a).then(|| XBand {
        x_min: a,
        x_max: b,
        label: Some(match range.rpm {
            Some([r0, r1]) => format!("operating range {r0:.0}–{r1:.0} rpm"),
            None => "operating range".into(),
        }),
    })
}

/// The stability charts: damped Ω × κ map, the Ince–Strutt pair, the Ω × ζ map.
pub fn maps(
    case: &Case,
    range: &OperatingRange,
    damped: &StabilityMap,
    undamped: &StabilityMap,
    zmap: &StabilityMap,
    kappa: f64,
) -> Vec<(String, Chart)> {
    use strutt_model::view::sig4;
    let p = &case.params;
    let conv = case.conversion.as_ref();
    // "1500 rpm" with gear data, else "Ω = 0.2074".
    let speed = match conv {
        Some(c) => format!("{} rpm", sig4(c.rpm_from_omega(p.omega))),
        None => format!("Ω = {}", sig4(p.omega)),
    };
    let plane = damped.raster.plane;
    let cosine = strutt_map::spec::kappa_is_cosine(&p.stiffness);
    let (ksym, kval) = if cosine {
        ("κ", sig4(kappa))
    } else {
        ("Δk_pp", format!("{} %", sig4(100.0 * kappa)))
    };
    let op_k = OperatingPoint {
        omega: p.omega,
        y: kappa,
        label: format!("operating point {speed}, {ksym} = {kval}"),
    };
    let op_z = OperatingPoint {
        omega: p.omega,
        y: p.zeta,
        label: format!("operating point {speed}, ζ = {}", sig4(p.zeta)),
    };
    // Non-cosine shapes: the κ axis is the peak-to-peak variation of the scaled shape, in
    // %; with gear data the maps are drawn over pinion rpm, Ω along the top.
    let finish = |mut h: strutt_plot::HeatMap, pl| {
        h.bands.extend(band(range));
        in_pinion_rpm(with_y_axis_for(h, pl, &p.stiffness), conv)
    };
    let hk = finish(
        heat_map(
            damped,
            &format!(
                "{}: stability over (speed, {ksym}), ζ = {}",
                case.name,
                sig4(p.zeta)
            ),
            Some(&op_k),
        ),
        plane,
    );
    let hu = finish(heat_map(undamped, "undamped, ζ = 0", Some(&op_k)), plane);
    let mut hd = hk.clone();
    hd.title = format!("damped, ζ = {}", sig4(p.zeta));
    let pair = ince_strutt_pair(
        hu,
        hd,
        &format!("{}: Ince–Strutt chart, undamped and damped", case.name),
    );
    let hz = finish(
        heat_map(
            zmap,
            &format!("{}: stability over (speed, ζ), {ksym} = {kval}", case.name),
            Some(&op_z),
        ),
        zmap.raster.plane,
    );
    vec![
        ("map_omega_kappa".into(), Chart::Heat(hk)),
        ("ince_strutt".into(), Chart::Panels(pair)),
        ("map_omega_zeta".into(), Chart::Heat(hz)),
    ]
}

/// The time-response charts of the operating point, and the start-up transients of the
/// damping study overlaid.
pub fn time_charts(
    case: &Case,
    sim: &Simulation,
    zeta_sims: &[Simulation],
) -> Vec<(String, Chart)> {
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), &case.params);
    let mut out: Vec<(String, Chart)> = simulation_charts(sim, &case.name)
        .into_iter()
        .filter(|(stem, _)| *stem != "v_time")
        .map(|(stem, c)| {
            let c = match c {
                Chart::Line(mut l) => {
                    l.title = time_title(case, &l.title);
                    match &scales {
                        Some(sc) => Chart::Line(physical_time_chart(sc, stem, l)),
                        None => Chart::Line(l),
                    }
                }
                c => c,
            };
            (format!("sim_{stem}"), c)
        })
        .collect();
    // Start-up of each ζ: the first 3 settling times of the slowest, or 300 time units.
    let end = zeta_sims
        .iter()
        .filter_map(|s| s.metrics.settling_time)
        .fold(0.0f64, f64::max)
        .clamp(50.0, 300.0)
        * 1.2;
    let series = zeta_sims
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let h = &s.history;
            let n = h.tau.partition_point(|&t| t <= end);
            Series {
                name: format!("ζ = {}", strutt_model::view::sig4(s.params.zeta)),
                points: decimate_minmax(&h.tau[..n], &h.x[..n], 3000),
                style: LineStyle::Solid,
                color: Some(i),
            }
        })
        .collect();
    let startup = LineChart {
        title: format!(
            "{}: start-up transient for each damping ratio (Ω = {})",
            case.name,
            strutt_model::view::sig4(case.params.omega)
        ),
        x_label: "τ = ω_n t (non-dimensional time)".into(),
        y_label: "x = u / l_c (non-dimensional)".into(),
        series,
        legend: LegendPosition::LowerRight,
        ..Default::default()
    };
    let startup = match &scales {
        Some(sc) => physical_time_chart(sc, "x_time", startup),
        None => startup,
    };
    out.push(("startup_zeta".into(), Chart::Line(startup)));
    out
}

/// "case: what  (ζ = …, Ω = …, κ₁ = …)" with the parameters in four significant figures
/// (and the pinion speed with gear data).
fn time_title(case: &Case, title: &str) -> String {
    use strutt_model::view::sig4;
    let head = title.split("  (").next().unwrap_or(title);
    let p = &case.params;
    format!(
        "{head}  (ζ = {}, Ω = {}{}, κ₁ = {})",
        sig4(p.zeta),
        sig4(p.omega),
        case.conversion
            .as_ref()
            .map_or_else(String::new, |c| format!(
                " = {} rpm",
                sig4(c.rpm_from_omega(p.omega))
            )),
        sig4(p.stiffness.kappa1())
    )
}

/// A time-response chart in the designer's units (gear data with a length scale): time in
/// ms (τ = ω_n t along the top), the dynamic transmission error x l_c in µm, its rate
/// x' l_c ω_n in mm/s, frequencies in Hz (ω_n / 2π per unit of ω/ω_n).
fn physical_time_chart(sc: &strutt_model::Scales, stem: &str, l: LineChart) -> LineChart {
    let um = sc.micrometres(1.0);
    match stem {
        "x_time" | "x_startup" => l.rescaled(
            1e3 / sc.omega_n,
            um,
            "time t (ms)",
            "dynamic transmission error (µm)",
            "τ = ω_n t",
        ),
        "phase" => l.rescaled(
            um,
            sc.length_scale * sc.omega_n * 1e3,
            "dynamic transmission error (µm)",
            "DTE rate (mm/s)",
            "x = u / l_c",
        ),
        "spectrum" => l.rescaled(
            sc.omega_n / (2.0 * std::f64::consts::PI),
            um,
            "frequency (Hz)",
            "DTE amplitude (µm)",
            "ω / ω_n",
        ),
        _ => l,
    }
}

fn curve_series(name: &str, pts: &[CurvePoint], color: usize) -> Vec<Series> {
    let stable: Vec<(f64, f64)> = pts
        .iter()
        .map(|c| (c.omega, if c.stable { c.amplitude } else { f64::NAN }))
        .collect();
    let mut v = vec![Series {
        name: name.into(),
        points: stable,
        style: LineStyle::Solid,
        color: Some(color),
    }];
    if pts.iter().any(|c| !c.stable && c.amplitude.is_finite()) {
        // Unstable orbits: dashed, joined to their stable neighbours.
        let n = pts.len();
        let unstable: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let near = !pts[i].stable
                    || (i > 0 && !pts[i - 1].stable)
                    || (i + 1 < n && !pts[i + 1].stable);
                (pts[i].omega, if near { pts[i].amplitude } else { f64::NAN })
            })
            .collect();
        v.push(Series {
            name: format!("{name} (unstable orbit)"),
            points: unstable,
            style: LineStyle::Dashed,
            color: Some(color),
        });
    }
    v
}

/// The steady-state response over the operating range.
pub fn steady_charts(case: &Case, r: &Results) -> Vec<(String, Chart)> {
    let s = &r.steady_state;
    if s.range_curve.len() < 2 {
        return vec![];
    }
    let mut markers = vec![];
    if let Some(h) = &s.hb {
        markers.push(Marker {
            x: h.omega,
            y: h.amplitude,
            label: Some(format!("operating point, amplitude {:.4}", h.amplitude)),
            shape: MarkerShape::Diamond,
            color: None,
        });
    }
    let x_label = match r.drive.range.rpm {
        Some([a, b]) => format!(
            "Ω = ωₑ/ωₙ  (pinion {a:.0} rpm at Ω = {:.4}, {b:.0} rpm at Ω = {:.4})",
            r.drive.range.omega[0], r.drive.range.omega[1]
        ),
        None => OMEGA_LABEL.into(),
    };
    let chart = LineChart {
        title: format!(
            "{}: steady-state amplitude over the operating range ({})",
            case.name,
            match strutt_hb::SolverMethod::auto_for(&case.params) {
                strutt_hb::SolverMethod::PiecewiseExact => "exact piecewise flow",
                strutt_hb::SolverMethod::HarmonicBalance => "harmonic balance",
            }
        ),
        x_label,
        y_label: "amplitude (half peak-to-peak of x)".into(),
        series: curve_series(
            if case.params.backlash > 0.0 {
                "the case (with its backlash)"
            } else {
                "zero backlash"
            },
            &s.range_curve,
            0,
        ),
        markers,
        ..Default::default()
    };
    // With gear data: pinion rpm below (Ω along the top) and the DTE in µm.
    let chart = match strutt_model::Scales::new(case.conversion.as_ref(), &case.params) {
        Some(sc) => {
            let mut c = chart.rescaled(
                sc.rpm(1.0),
                sc.micrometres(1.0),
                "pinion speed (rpm)",
                "DTE amplitude (µm)",
                "Ω = ωₑ/ωₙ",
            );
            for m in &mut c.markers {
                m.label = Some(format!(
                    "operating point, {} µm",
                    strutt_model::view::sig4(m.y)
                ));
            }
            c
        }
        None => chart,
    };
    vec![("frc_range".into(), Chart::Line(chart))]
}

fn study_curves_chart(
    case: &Case,
    r: &Results,
    curves: &[StudyCurve],
    sym: &str,
    fixed: String,
    value_text: &dyn Fn(f64) -> String,
) -> Chart {
    let series = curves
        .iter()
        .enumerate()
        .flat_map(|(i, c)| curve_series(&format!("{sym} = {}", value_text(c.value)), &c.points, i))
        .collect();
    Chart::Line(LineChart {
        title: format!(
            "{}: steady-state amplitude against Ω for each {sym} ({fixed})",
            case.name
        ),
        x_label: OMEGA_LABEL.into(),
        y_label: "amplitude (half peak-to-peak of x), log scale".into(),
        log_y: true,
        series,
        vlines: vec![VLine {
            x: r.params.omega,
            label: Some(format!(
                "operating Ω = {}",
                strutt_model::view::sig4(r.params.omega)
            )),
        }],
        legend: LegendPosition::UpperRight,
        ..Default::default()
    })
}

fn bars(title: &str, x_label: &str, y_label: &str, pts: Vec<(f64, f64)>, color: usize) -> Chart {
    Chart::Line(LineChart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series: vec![Series {
            name: String::new(),
            points: pts,
            style: LineStyle::Solid,
            color: Some(color),
        }],
        markers: vec![],
        legend: LegendPosition::Hidden,
        ..Default::default()
    })
}

fn with_points(mut c: Chart) -> Chart {
    if let Chart::Line(l) = &mut c {
        let pts = l.series[0].points.clone();
        l.markers = pts
            .iter()
            .filter(|p| p.1.is_finite())
            .map(|&(x, y)| Marker {
                x,
                y,
                label: None,
                shape: MarkerShape::Circle,
                color: l.series[0].color,
            })
            .collect();
    }
    c
}

/// The parametric-study charts.
pub fn study_charts(case: &Case, r: &Results) -> Vec<(String, Chart)> {
    use strutt_model::view::sig4;
    let st = &r.studies;
    let mut out = Vec::new();
    // κ of the cosine; for another shape the peak-to-peak variation, drawn in %.
    let cosine = strutt_map::spec::kappa_is_cosine(&r.params.stiffness);
    let (ksym, klabel, kscale) = if cosine {
        ("κ", "κ (stiffness variation)", 1.0)
    } else {
        ("Δk_pp", "peak-to-peak stiffness variation (%)", 100.0)
    };
    for (stem, rows, sym, label, xs) in [
        ("study_zeta", &st.zeta, "ζ", "ζ (damping ratio)", 1.0),
        ("study_kappa", &st.kappa, ksym, klabel, kscale),
    ] {
        if rows.is_empty() {
            continue;
        }
        let settle: Vec<(f64, f64)> = rows
            .iter()
            .map(|x| (xs * x.value, x.settling_time.unwrap_or(f64::NAN)))
            .collect();
        let amp: Vec<(f64, f64)> = rows
            .iter()
            .map(|x| (xs * x.value, x.steady_amplitude))
            .collect();
        let marg: Vec<(f64, f64)> = rows.iter().map(|x| (xs * x.value, x.margin)).collect();
        let settle_label = format!(
            "settling time τ_s ({} % band)",
            100.0 * r.time_response.settle_fraction
        );
        // Amplitude axis from 0, so that a negligible change looks negligible.
        let top = amp.iter().map(|a| a.1).fold(0.0f64, f64::max);
        let mut amp_chart = bars(
            "steady-state amplitude",
            label,
            "half peak-to-peak of x",
            amp,
            1,
        );
        if let Chart::Line(l) = &mut amp_chart
            && top > 0.0
        {
            l.y_range = Some((0.0, 1.15 * top));
        }
        let panels = Panels {
            title: format!(
                "{}: parametric study over {sym} at Ω = {} (RK4 and Floquet)",
                case.name,
                strutt_model::view::sig4(r.params.omega)
            ),
            columns: 3,
            charts: vec![
                with_points(bars("settling time", label, &settle_label, settle, 0)),
                with_points(amp_chart),
                with_points(bars("stability margin", label, "1 − ρ", marg, 2)),
            ],
        };
        out.push((stem.to_string(), Chart::Panels(panels)));
    }
    if !st.zeta_curves.is_empty() {
        out.push((
            "frc_wide_zeta".into(),
            study_curves_chart(
                case,
                r,
                &st.zeta_curves,
                "ζ",
                format!("κ₁ = {}", sig4(r.drive.kappa1)),
                &|v| sig4(v),
            ),
        ));
    }
    if !st.kappa_curves.is_empty() {
        out.push((
            "frc_wide_kappa".into(),
            study_curves_chart(
                case,
                r,
                &st.kappa_curves,
                ksym,
                format!("ζ = {}", sig4(r.params.zeta)),
                &|v| {
                    if cosine {
                        sig4(v)
                    } else {
                        format!("{} %", sig4(100.0 * v))
                    }
                },
            ),
        ));
    }
    out
}

/// The backlash comparison: response curves with and without backlash.
pub fn backlash_charts(case: &Case, r: &Results, frc: &Frc) -> Vec<(String, Chart)> {
    let Some(c) = &r.backlash.comparison else {
        return vec![];
    };
    let lin: Vec<(f64, f64)> = frc.linear.iter().map(|q| (q.omega, q.amplitude)).collect();
    let pts: Vec<CurvePoint> = frc
        .points
        .iter()
        .map(|q| CurvePoint {
            omega: q.omega,
            failure: None,
            amplitude: q.amplitude,
            stable: q.stable,
        })
        .collect();
    let mut series = vec![Series {
        name: "zero backlash (pre-loaded drive)".into(),
        points: lin,
        style: LineStyle::Solid,
        color: Some(0),
    }];
    series.extend(curve_series(
        &format!("backlash b/l_c = {}", strutt_model::view::sig4(c.backlash)),
        &pts,
        1,
    ));
    let mut markers: Vec<Marker> = c
        .folds
        .iter()
        .map(|f| Marker {
            x: f.omega,
            y: f.amplitude,
            label: Some(format!("fold Ω = {:.4}", f.omega)),
            shape: MarkerShape::Triangle,
            color: Some(5),
        })
        .collect();
    markers.extend(c.grazing.iter().map(|g| Marker {
        x: g.omega,
        y: g.amplitude,
        label: None,
        shape: MarkerShape::Cross,
        color: Some(3),
    }));
    let bands = c
        .contact_loss
        .iter()
        .enumerate()
        .map(|(i, w)| XBand {
            x_min: w[0],
            x_max: w[1],
            label: (i == 0).then(|| "teeth separate".to_string()),
        })
        .collect();
    let chart = LineChart {
        title: format!(
            "{}: zero backlash vs conventional pair with backlash b/l_c = {}",
            case.name,
            strutt_model::view::sig4(c.backlash)
        ),
        x_label: OMEGA_LABEL.into(),
        y_label: "amplitude (half peak-to-peak of x)".into(),
        series,
        markers,
        bands,
        legend: LegendPosition::UpperRight,
        ..Default::default()
    };
    // With gear data: pinion rpm below (Ω along the top), the DTE amplitude in µm, the
    // backlash and the fold speeds in the same units.
    let chart = match strutt_model::Scales::new(case.conversion.as_ref(), &case.params) {
        Some(sc) => {
            let mut l = chart.rescaled(
                sc.rpm(1.0),
                sc.micrometres(1.0),
                "pinion speed (rpm)",
                "DTE amplitude (µm)",
                "Ω = ωₑ/ωₙ",
            );
            l.title = format!(
                "{}: zero backlash vs conventional pair with backlash b = {} µm",
                case.name,
                strutt_model::view::sig4(sc.micrometres(c.backlash))
            );
            if let Some(s) = l.series.get_mut(1) {
                s.name = format!(
                    "backlash b = {} µm",
                    strutt_model::view::sig4(sc.micrometres(c.backlash))
                );
            }
            for m in &mut l.markers {
                if m.label.is_some() {
                    m.label = Some(format!("fold {} rpm", strutt_model::view::sig4(m.x)));
                }
            }
            l
        }
        // Gear data without a length scale: pinion rpm below, amplitude in l_c.
        None => match case.conversion.as_ref() {
            Some(cv) => {
                let y = chart.y_label.clone();
                let mut l = chart.rescaled(
                    cv.rpm_from_omega(1.0),
                    1.0,
                    "pinion speed (rpm)",
                    y,
                    "Ω = ωₑ/ωₙ",
                );
                for m in &mut l.markers {
                    if m.label.is_some() {
                        m.label = Some(format!("fold {} rpm", strutt_model::view::sig4(m.x)));
                    }
                }
                l
            }
            None => chart,
        },
    };
    vec![("backlash_frc".into(), Chart::Line(chart))]
}

/// The bifurcation diagram of the backlash pair: Poincaré samples x(jT) against Ω for the
/// upward and the downward RK4 sweep (from `strutt_sim::bifurcation`).
pub fn bifurcation_chart(
    case: &Case,
    r: &Results,
    b: &strutt_sim::bifurcation::Bifurcation,
) -> Chart {
    let group = |name: &str, cols: &[strutt_sim::bifurcation::BifurcationColumn], color: usize| {
        ScatterGroup {
            name: name.into(),
            points: cols
                .iter()
                .flat_map(|c| c.x.iter().map(move |&x| (c.value, x)))
                .collect(),
            color: Some(color),
        }
    };
    let bl = r.backlash.comparison.as_ref().map_or(0.0, |c| c.backlash);
    let mut chart = Scatter {
        title: format!(
            "{}: bifurcation diagram with backlash b/l_c = {} (RK4 sweeps)",
            case.name,
            strutt_model::view::sig4(bl)
        ),
        x_label: OMEGA_LABEL.into(),
        y_label: "Poincaré samples x(jT) (non-dimensional)".into(),
        groups: vec![
            group("sweep up", &b.up.columns, 0),
            group("sweep down", &b.down.columns, 1),
        ],
        point_size: 4,
        legend: LegendPosition::UpperRight,
        ..Default::default()
    };
    // With gear data: pinion rpm and the DTE in µm (both proportional to Ω and x).
    if let Some(sc) = strutt_model::Scales::new(case.conversion.as_ref(), &case.params) {
        let (kx, ky) = (sc.rpm(1.0), sc.micrometres(1.0));
        for g in &mut chart.groups {
            for p in &mut g.points {
                *p = (p.0 * kx, p.1 * ky);
            }
        }
        chart.title = format!(
            "{}: bifurcation diagram with backlash b = {} µm (RK4 sweeps)",
            case.name,
            strutt_model::view::sig4(sc.micrometres(bl))
        );
        chart.x_label = "pinion speed (rpm)".into();
        chart.y_label = "Poincaré samples of the DTE (µm)".into();
    } else if let Some(cv) = case.conversion.as_ref() {
        let kx = cv.rpm_from_omega(1.0);
        for g in &mut chart.groups {
            for p in &mut g.points {
                p.0 *= kx;
            }
        }
        chart.x_label = "pinion speed (rpm)".into();
    }
    Chart::Scatter(chart)
}

/// Grid of the stability map zoomed on the operating range (Ω points, κ points).
pub const OPERATING_MAP_GRID: (usize, usize) = (321, 41);
/// Margin of the zoomed map on each side of the operating range (fraction of its ends:
/// from (1 − m)·min to (1 + m)·max).
pub const OPERATING_MAP_MARGIN: f64 = 0.08;

/// The stability map zoomed on the operating range: the damped Ω × κ map (κ axis as the
/// report's maps, `ay`) over the case's speed range with [`OPERATING_MAP_MARGIN`], every
/// tongue whose centre 2/n lies inside traced and labelled "n=…" with collision avoidance
/// (labels that find no free place are dropped and named in the caption), the operating
/// point and range. Drawn over pinion rpm when the case has gear data. Returns the figure
/// (stem `map_operating`; caption from [`operating_map_caption`]); `None` when the range is
/// a single speed.
pub fn operating_map(
    case: &Case,
    range: &OperatingRange,
    ay: strutt_map::Axis,
    base: &strutt_model::Params,
    kappa: f64,
) -> Result<Option<(String, Chart)>, crate::error::ReportError> {
    use strutt_model::view::sig4;
    let [w0, w1] = range.omega;
    if w1 <= w0 {
        return Ok(None);
    }
    let (nx, ny) = OPERATING_MAP_GRID;
    let ax = strutt_map::Axis {
        min: (1.0 - OPERATING_MAP_MARGIN) * w0,
        max: (1.0 + OPERATING_MAP_MARGIN) * w1,
        n: nx,
    };
    let ay = strutt_map::Axis { n: ny, ..ay };
    let damped = strutt_map::MapSpec::omega_kappa(ax, ay, base.clone());
    let undamped = strutt_map::MapSpec::omega_kappa(
        ax,
        ay,
        strutt_model::Params {
            zeta: 0.0,
            ..base.clone()
        },
    );
    let err = |e: strutt_map::MapError| {
        crate::error::ReportError::Numerical(format!("zoomed stability map: {e}"))
    };
    let (md, mu) = rayon::join(
        || strutt_map::compute(&damped, &|| {}),
        || strutt_map::compute(&undamped, &|| {}),
    );
    let (md, mu) = (md.map_err(err)?, mu.map_err(err)?);
    let p = &case.params;
    let conv = case.conversion.as_ref();
    let cosine = strutt_map::spec::kappa_is_cosine(&p.stiffness);
    let (ksym, kval) = if cosine {
        ("κ", sig4(kappa))
    } else {
        ("Δk_pp", format!("{} %", sig4(100.0 * kappa)))
    };
    let speed = match conv {
        Some(c) => format!("{} rpm", sig4(c.rpm_from_omega(p.omega))),
        None => format!("Ω = {}", sig4(p.omega)),
    };
    let op = OperatingPoint {
        omega: p.omega,
        y: kappa,
        label: format!("operating point {speed}, {ksym} = {kval}"),
    };
    let span = match range.rpm {
        Some([a, b]) => format!("{}–{} rpm", sig4(a), sig4(b)),
        None => format!("Ω = {}–{}", sig4(w0), sig4(w1)),
    };
    let panel = |m: &strutt_map::StabilityMap, title: String| {
        let mut h = heat_map(m, &title, Some(&op));
        h.bands.extend(band(range));
        Chart::Heat(in_pinion_rpm(
            with_y_axis_for(h, m.raster.plane, &p.stiffness),
            conv,
        ))
    };
    let chart = Chart::Panels(Panels {
        title: format!(
            "{}: stability over the operating range {span}, undamped and damped",
            case.name
        ),
        columns: 2,
        charts: vec![
            panel(&mu, "undamped, ζ = 0".into()),
            panel(&md, format!("damped, ζ = {}", sig4(p.zeta))),
        ],
    });
    Ok(Some(("map_operating".into(), chart)))
}

/// The caption of the zoomed map `chart` (from [`operating_map`]), read off the chart and
/// its rendered layout: the tongues labelled, the labels the renderer dropped for want of
/// room, the boundaries left unstroked.
pub fn operating_map_caption(
    case: &Case,
    range: &OperatingRange,
    chart: &Chart,
) -> Result<String, crate::error::ReportError> {
    use strutt_model::view::sig4;
    let Chart::Panels(panels) = chart else {
        return Err(crate::error::ReportError::Numerical(
            "zoomed stability map: not a pair of heat maps".into(),
        ));
    };
    let p = &case.params;
    let conv = case.conversion.as_ref();
    let ksym = if strutt_map::spec::kappa_is_cosine(&p.stiffness) {
        "κ"
    } else {
        "Δk_pp"
    };
    let span = match range.rpm {
        Some([a, b]) => format!("{}–{} rpm", sig4(a), sig4(b)),
        None => format!("Ω = {}–{}", sig4(range.omega[0]), sig4(range.omega[1])),
    };
    let order = |t: &str| t.trim_start_matches("n=").parse::<u32>().ok();
    let (w, hgt) = chart.default_size();
    let lay = strutt_plot::layout(chart, w, hgt)
        .map_err(|e| crate::error::ReportError::Numerical(format!("zoomed map layout: {e}")))?;
    let list = |v: &[u32]| {
        v.iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut parts = Vec::new();
    let mut grid = (0, 0);
    for (k, (c, l)) in panels.charts.iter().zip(&lay).enumerate() {
        let Chart::Heat(h) = c else { continue };
        grid = (h.x.len(), h.y.len());
        let orders: Vec<u32> = h.labels.iter().filter_map(|l| order(&l.text)).collect();
        let dropped: Vec<u32> = l.dropped().iter().filter_map(|t| order(t)).collect();
        let which = if k == 0 {
            "Undamped (left)".to_string()
        } else {
            format!("At the case damping ζ = {} (right)", sig4(p.zeta))
        };
        let mut t = match (orders.first(), orders.last()) {
            (Some(a), Some(b)) if orders.len() > 1 => format!(
                "{which}: {} tongues traced and labelled, n = {a}…{b}",
                orders.len()
            ),
            (Some(a), _) => format!("{which}: tongue n = {a} traced"),
            _ => format!("{which}: no tongue traced in this window"),
        };
        if !dropped.is_empty() {
            t.push_str(&format!(
                " (labels left out for want of room: n = {})",
                list(&dropped)
            ));
        }
        if l.omitted_overlays > 0 {
            t.push_str(&format!(
                "; {} tongues narrower than {} px shown by their colour only (boundary not stroked)",
                l.omitted_overlays,
                crate::figures::map::SKIP_BELOW_PX
            ));
        }
        parts.push(t);
    }
    let caption = format!(
        "Stability maps zoomed on the operating range ({span}, {:.0} % margin each side; {} × {} grid): Floquet exponent λ over ({}, {ksym}); solid: μ = −1, dashed: μ = +1; diamond: the operating point. {}.",
        100.0 * OPERATING_MAP_MARGIN,
        grid.0,
        grid.1,
        if conv.is_some() {
            "pinion speed, Ω along the top"
        } else {
            "Ω"
        },
        parts.join(". ")
    );
    Ok(caption)
}
/// Adds the zoomed map's figure to `doc` right after the last of the report's other map
/// figures (or at the end), when `figures` holds it.
pub fn insert_operating_map(
    doc: &mut crate::doc::Doc,
    case: &Case,
    range: &OperatingRange,
    figures: &[(String, Chart)],
) -> Result<(), crate::error::ReportError> {
    use crate::doc::Block;
    let Some((stem, chart)) = figures.iter().find(|(s, _)| s == "map_operating") else {
        return Ok(());
    };
    let caption = operating_map_caption(case, range, chart)?;
    let at = doc
        .blocks
        .iter()
        .rposition(|b| {
            matches!(b, Block::Figure { stem, .. }
                if ["map_omega_kappa", "ince_strutt", "map_omega_zeta"].contains(&stem.as_str()))
        })
        .map_or(doc.blocks.len(), |i| i + 1);
    doc.blocks.insert(
        at,
        Block::Figure {
            stem: stem.clone(),
            caption,
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The zoomed map of spur_19_87 (500–3000 rpm, ±8 %): the undamped panel traces and
    /// labels every tongue whose centre Ω = 2/n lies inside the window (counted here from
    /// 2/n directly); the drawn label boxes never overlap; the caption names exactly the
    /// labels the renderer dropped; and the figure goes into the document after the other
    /// map figures.
    #[test]
    fn zoomed_map_traces_every_tongue_and_names_dropped_labels() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../reports/cases/spur_19_87.toml");
        let case = Case::load(&path).unwrap();
        let range = crate::margin::operating_range(&case).unwrap();
        let ay = strutt_map::Axis {
            min: 0.0,
            max: 0.6,
            n: 81,
        };
        let base = crate::margin::stability_params(&case.params);
        let kappa = strutt_map::spec::y_of(&case.params, strutt_map::Plane::OmegaKappa).unwrap();
        let (stem, chart) = operating_map(&case, &range, ay, &base, kappa)
            .unwrap()
            .unwrap();
        assert_eq!(stem, "map_operating");
        let Chart::Panels(p) = &chart else {
            panic!("a pair of maps")
        };
        let Chart::Heat(undamped) = &p.charts[0] else {
            panic!("heat map")
        };
        let (w0, w1) = (
            (1.0 - OPERATING_MAP_MARGIN) * range.omega[0],
            (1.0 + OPERATING_MAP_MARGIN) * range.omega[1],
        );
        let expected: Vec<u32> = (1..1000u32)
            .filter(|&n| {
                let c = 2.0 / n as f64;
                c >= w0 && c <= w1
            })
            .collect();
        let mut labelled: Vec<u32> = undamped
            .labels
            .iter()
            .filter_map(|l| l.text.strip_prefix("n=")?.parse().ok())
            .collect();
        labelled.sort_unstable();
        assert_eq!(labelled, expected, "every tongue in the window is traced");
        let (w, h) = chart.default_size();
        let lay = strutt_plot::layout(&chart, w, h).unwrap();
        for l in &lay {
            let boxes: Vec<_> = l.labels.iter().filter_map(|b| b.rect).collect();
            for (i, a) in boxes.iter().enumerate() {
                for b in &boxes[i + 1..] {
                    assert!(!a.overlaps(b), "labels overlap: {a:?} {b:?}");
                }
            }
        }
        let caption = operating_map_caption(&case, &range, &chart).unwrap();
        let dropped: Vec<String> = lay[0]
            .dropped()
            .iter()
            .map(|t| t.trim_start_matches("n=").to_string())
            .collect();
        if dropped.is_empty() {
            assert!(!caption.contains("left out"));
        } else {
            assert!(
                caption.contains(&format!("n = {})", dropped.join(", "))),
                "{caption}"
            );
        }
        let mut doc = crate::doc::Doc {
            title: "t".into(),
            blocks: vec![],
        };
        doc.figure("map_omega_kappa", "a");
        doc.figure("ince_strutt", "b");
        doc.p("text");
        insert_operating_map(&mut doc, &case, &range, &[(stem, chart)]).unwrap();
        assert_eq!(
            doc.figure_stems(),
            vec!["map_omega_kappa", "ince_strutt", "map_operating"]
        );
    }
}
