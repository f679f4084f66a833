//! Figures of a time-domain simulation: x(τ), x'(τ), phase portrait, amplitude spectrum.

use super::decimate_minmax;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Marker, Series, VLine};
use strutt_sim::Simulation;

/// Points per curve after min/max decimation.
const PLOT_BINS: usize = 6000;

/// The four standard charts of a simulation, with file stems:
/// `x_time`, `x_startup`, `v_time`, `phase`, `spectrum`.
pub fn simulation_charts(sim: &Simulation, case: &str) -> Vec<(&'static str, Chart)> {
    let h = &sim.history;
    let m = &sim.metrics;
    let p = &sim.params;
    let subtitle = format!(
        "ζ = {}, Ω = {}, κ₁ = {}",
        strutt_model::view::sig4(p.zeta),
        strutt_model::view::sig4(p.omega),
        strutt_model::view::sig4(p.stiffness.kappa1())
    );
    let mut x_chart = LineChart {
        title: format!("{case}: transmission error x(τ)  ({subtitle})"),
        x_label: "τ = ω_n t (non-dimensional time)".into(),
        y_label: "x = u / l_c (non-dimensional)".into(),
        series: vec![Series {
            name: "x(τ), RK4".into(),
            points: decimate_minmax(&h.tau, &h.x, PLOT_BINS),
            style: LineStyle::Solid,
            color: Some(0),
        }],
        legend: LegendPosition::Auto,
        ..Default::default()
    };
    if let Some(ts) = m.settling_time {
        x_chart.vlines.push(VLine {
            x: ts,
            label: Some(format!(
                "settled τ = {ts:.1} ({}% band)",
                100.0 * m.settle_fraction
            )),
        });
    }
    // Start-up zoom: up to 3 settling times (or 2 periods), at full resolution.
    let zoom_end = m
        .settling_time
        .map_or(2.0 * p.period(), |ts| (3.0 * ts).max(0.5 * p.period()))
        .min(*h.tau.last().unwrap_or(&0.0));
    let nz = h.tau.partition_point(|&t| t <= zoom_end);
    let mut startup = x_chart.clone();
    startup.title = format!("{case}: start-up transient  ({subtitle})");
    startup.series[0].points = decimate_minmax(&h.tau[..nz], &h.x[..nz], PLOT_BINS);
    let v_chart = LineChart {
        title: format!("{case}: velocity x'(τ)  ({subtitle})"),
        x_label: "τ = ω_n t (non-dimensional time)".into(),
        y_label: "x' = dx/dτ (non-dimensional)".into(),
        series: vec![Series {
            name: "x'(τ), RK4".into(),
            points: decimate_minmax(&h.tau, &h.v, PLOT_BINS),
            style: LineStyle::Solid,
            color: Some(1),
        }],
        ..Default::default()
    };
    // Phase portrait: transient (thin, grey-ish colour) and the last period (bold colour).
    let mpp = h.steps_per_period;
    let n = h.x.len();
    let split = n.saturating_sub(mpp + 1);
    let stride = (split / 20_000).max(1);
    let transient: Vec<(f64, f64)> = (0..split)
        .step_by(stride)
        .map(|i| (h.x[i], h.v[i]))
        .collect();
    let stride2 = (mpp / 4000).max(1);
    let steady: Vec<(f64, f64)> = (split..n)
        .step_by(stride2)
        .map(|i| (h.x[i], h.v[i]))
        .collect();
    let phase = LineChart {
        title: format!("{case}: phase portrait  ({subtitle})"),
        x_label: "x (non-dimensional)".into(),
        y_label: "x' (non-dimensional)".into(),
        series: vec![
            Series {
                name: "transient".into(),
                points: transient,
                style: LineStyle::Solid,
                color: Some(5),
            },
            Series {
                name: "steady state (last period)".into(),
                points: steady,
                style: LineStyle::Solid,
                color: Some(1),
            },
        ],
        ..Default::default()
    };
    // Spectrum (log amplitude), with the mesh harmonics and the natural frequency marked.
    let pts: Vec<(f64, f64)> = m
        .spectrum
        .iter()
        .skip(1)
        .map(|l| (l.frequency, l.amplitude.max(1e-300)))
        .collect();
    let floor = pts.iter().map(|p| p.1).fold(0.0f64, f64::max) * 1e-12;
    // Lines below 1e-12 of the largest are rounding noise: leave gaps there.
    let pts: Vec<(f64, f64)> = pts
        .into_iter()
        .map(|(f, a)| (f, if a > floor { a } else { f64::NAN }))
        .collect();
    let markers = m
        .harmonics
        .iter()
        .skip(1)
        .take(3)
        .filter(|hh| hh.amplitude > floor)
        .map(|hh| Marker {
            x: hh.order as f64 * p.omega,
            y: hh.amplitude,
            label: Some(format!("{}Ω", hh.order)),
            ..Default::default()
        })
        .collect();
    let spectrum = LineChart {
        title: format!("{case}: amplitude spectrum of the steady state  ({subtitle})"),
        x_label: "frequency ω / ω_n".into(),
        y_label: "amplitude of x (non-dimensional)".into(),
        log_y: true,
        series: vec![Series {
            name: "steady-state spectrum".into(),
            points: pts,
            style: LineStyle::Solid,
            color: Some(4),
        }],
        markers,
        vlines: vec![VLine {
            x: 1.0,
            label: Some("ω_n".into()),
        }],
        ..Default::default()
    };
    vec![
        ("x_time", Chart::Line(x_chart)),
        ("x_startup", Chart::Line(startup)),
        ("v_time", Chart::Line(v_chart)),
        ("phase", Chart::Line(phase)),
        ("spectrum", Chart::Line(spectrum)),
    ]
}
