//! `strutt campbell` on a gear train (`[train]` or `[drive]`): natural frequencies against
//! input speed with the mesh-order excitation lines, every resonance in the range ranked by
//! its excitation (the application layer's `modes` study), the strongest drawn.
use crate::cmd::train::{describe, resonances_text};
use crate::common::{CliError, to_json, write_atomic};
use serde::Serialize;
use std::path::PathBuf;
use strutt_model::case::Axis;
use strutt_model::view::sig4;
use strutt_plot::{
    Chart, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Series, XBand,
};
use strutt_study::TrainCase;
use strutt_study::modes::{ModeRow, Resonance, modes_study};

/// Harmonic orders ranked by default.
pub const DEFAULT_ORDERS: u32 = 8;
/// Forced excitation lines drawn (the orders of the strongest forced resonances).
const DRAWN_LINES: usize = 6;
/// Resonances of each kind marked on the chart.
const DRAWN_MARKERS: usize = 10;
/// Resonances of each kind listed in the text.
const TEXT_TOP: usize = 10;

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: strutt_study::json::Provenance<'a>,
    /// Input-speed range (rpm).
    rpm_range: [f64; 2],
    /// Harmonic orders ranked.
    orders: u32,
    /// Modes at mean stiffness in the static contact state.
    modes: &'a [ModeRow],
    /// Forced resonances in the range, strongest first.
    forced: Vec<&'a Resonance>,
    /// Parametric resonances in the range, strongest first.
    parametric: Vec<&'a Resonance>,
}

/// Run on a gear train.
pub fn run(
    case_path: &std::path::Path,
    rpm: Option<Axis>,
    orders: Option<usize>,
    out: Option<PathBuf>,
    no_plots: bool,
    json: bool,
) -> Result<u8, CliError> {
    let case = TrainCase::load(case_path)?;
    let orders = match orders {
        Some(o) if (1..=32).contains(&o) => o as u32,
        Some(o) => {
            return Err(CliError::Input(format!(
                "invalid `--orders` = {o}: must be an integer in [1, 32]"
            )));
        }
        None => DEFAULT_ORDERS,
    };
    let range = match (rpm, case.rpm_range) {
        (Some(a), _) => {
            a.validate("--rpm")
                .map_err(|e| CliError::Input(e.to_string()))?;
            if !(a.min > 0.0 && a.max > a.min) {
                return Err(CliError::Input(format!(
                    "invalid `--rpm` = {}:{}:{}: needs 0 < MIN < MAX (rpm)",
                    a.min, a.max, a.n
                )));
            }
            [a.min, a.max]
        }
        (None, Some(r)) => r,
        (None, None) => {
            return Err(CliError::Input(
                "missing `--rpm MIN:MAX:N` (or [margin] rpm_range in the case)".into(),
            ));
        }
    };
    let r = modes_study(&case, orders, Some(range))?;
    let forced: Vec<&Resonance> = r.forced.iter().filter(|x| x.in_range).collect();
    let parametric: Vec<&Resonance> = r.parametric.iter().filter(|x| x.in_range).collect();
    let doc = Output {
        provenance: strutt_study::json::Provenance {
            statics: None,
            ..strutt_study::json::Provenance::of(&case, &case_path.display().to_string())
        },
        rpm_range: range,
        orders,
        modes: &r.modes,
        forced: forced.clone(),
        parametric: parametric.clone(),
    };
    crate::common::ensure_finite(&doc)?;
    let text = to_json(&doc)?;
    let out = out.unwrap_or_else(|| crate::common::default_out_named(&case.name, "campbell"));
    crate::common::check_out_dir(&out, "--out")?;
    let mut csv = String::from("kind,order,modes,meshes,rpm,excitation_hz,strength\n");
    for (kind, list) in [("forced", &forced), ("parametric", &parametric)] {
        for x in list.iter() {
            csv.push_str(&format!(
                "{kind},{},{},{},{:e},{:e},{:e}\n",
                x.order,
                x.modes
                    .iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join("+"),
                x.meshes.join("+"),
                x.rpm,
                x.excitation_hz,
                x.strength
            ));
        }
    }
    let chart = (!no_plots).then(|| chart(&case, &r.modes, &forced, &parametric, range));
    write_atomic(&out.join("campbell.json"), text.as_bytes())?;
    write_atomic(&out.join("campbell.csv"), csv.as_bytes())?;
    if let Some(c) = &chart {
        let (w, h) = c.default_size();
        strutt_plot::save(c, &out.join("campbell"), w, h)
            .map_err(|e| CliError::Io(format!("chart campbell: {e}")))?;
    }
    if json {
        print!("{text}");
        return Ok(0);
    }
    let mut s = format!("case: {} — {}\n", case.name, describe(&case.train));
    s.push_str(&format!(
        "{} modes; {}–{} rpm of {}: {} forced and {} parametric resonances up to order {orders} (every one in campbell.json and campbell.csv), the strongest:\n",
        r.modes.len(),
        sig4(range[0]),
        sig4(range[1]),
        case.train.bodies[case.train.input].name,
        forced.len(),
        parametric.len()
    ));
    let f: Vec<Resonance> = forced.iter().map(|x| (*x).clone()).collect();
    let p: Vec<Resonance> = parametric.iter().map(|x| (*x).clone()).collect();
    if f.is_empty() && p.is_empty() {
        s.push_str("  none in the range up to this order\n");
    } else {
        s.push_str(&resonances_text(&f, &p, TEXT_TOP));
    }
    if !no_plots {
        s.push_str(&format!(
            "chart: the modes, the {} strongest forced mesh-order lines, the {} strongest forced (●) and parametric (▲, at half the exciting frequency) resonances\n",
            DRAWN_LINES.min(forced.len()),
            DRAWN_MARKERS.min(parametric.len())
        ));
    }
    s.push_str(&format!("wrote {}\n", out.display()));
    print!("{s}");
    Ok(0)
}

/// The chart: mode lines, the mesh-order lines of the strongest forced resonances, the
/// strongest resonances marked (parametric ones at half the exciting frequency, where the
/// half-frequency line crosses the mode: n f_m / 2 = f_i for a primary tongue).
fn chart(
    case: &TrainCase,
    modes: &[ModeRow],
    forced: &[&Resonance],
    parametric: &[&Resonance],
    range: [f64; 2],
) -> Chart {
    let train = &case.train;
    let fmax = modes
        .iter()
        .map(|m| m.mode.frequency_hz)
        .fold(0.0, f64::max);
    let ytop = 1.15 * fmax;
    let mut series = Vec::new();
    for (i, m) in modes.iter().enumerate() {
        series.push(Series {
            name: format!("mode {i}: {} Hz", sig4(m.mode.frequency_hz)),
            points: vec![
                (range[0], m.mode.frequency_hz),
                (range[1], m.mode.frequency_hz),
            ],
            style: LineStyle::Dotted,
            color: Some(i % 8),
        });
    }
    // Distinct (mesh, order) lines of the strongest forced resonances.
    let mut lines: Vec<(String, f64, u32)> = Vec::new();
    for x in forced {
        for name in &x.meshes {
            let Some(m) = train.mesh_index(name) else {
                continue;
            };
            let cpr = train.meshes[m].cycles_per_rev.value();
            if lines.len() < DRAWN_LINES
                && !lines
                    .iter()
                    .any(|l| (l.1 * l.2 as f64 - cpr * x.order as f64).abs() < 1e-12 * cpr)
            {
                lines.push((name.clone(), cpr, x.order));
            }
        }
    }
    for (name, cpr, n) in &lines {
        let hz = |rpm: f64| *n as f64 * cpr * rpm / 60.0;
        series.push(Series {
            name: format!("{n}× mesh {name}"),
            points: vec![(range[0], hz(range[0])), (range[1], hz(range[1]))],
            style: LineStyle::Solid,
            color: None,
        });
    }
    let mut markers = Vec::new();
    for x in forced.iter().take(DRAWN_MARKERS) {
        markers.push(Marker {
            x: x.rpm,
            y: x.excitation_hz,
            label: Some(format!("{}× {}", x.order, x.meshes.join("+"))),
            shape: MarkerShape::Circle,
            color: None,
        });
    }
    for x in parametric.iter().take(DRAWN_MARKERS) {
        markers.push(Marker {
            x: x.rpm,
            y: 0.5 * x.excitation_hz,
            label: Some(format!(
                "P{} {}",
                x.order,
                x.modes
                    .iter()
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join("+")
            )),
            shape: MarkerShape::Triangle,
            color: None,
        });
    }
    Chart::Line(LineChart {
        title: format!("{}: Campbell diagram", case.name),
        x_label: format!("speed of {} (rpm)", train.bodies[train.input].name),
        y_label: "frequency (Hz)".into(),
        x_range: Some((range[0], range[1])),
        y_range: Some((0.0, ytop)),
        series,
        markers,
        bands: case
            .rpm_range
            .map(|r| XBand {
                x_min: r[0],
                x_max: r[1],
                label: Some("operating range".into()),
            })
            .into_iter()
            .collect(),
        legend: LegendPosition::Right,
        ..Default::default()
    })
}
