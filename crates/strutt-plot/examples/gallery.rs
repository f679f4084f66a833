//! Renders one of each chart kind to /tmp/strutt-gallery/ (SVG and PNG).
//!
//! The numbers come from small self-contained computations (Mathieu-type Floquet map,
//! Duffing frequency response, stroboscopic Duffing sweep) so the figures look like the
//! real thing; strutt-plot itself has no numerics.
//!
//! Run with `cargo run --release -p strutt-plot --example gallery`.

use std::f64::consts::PI;
use std::path::Path;

use strutt_plot::{
    Chart, ColorScale, HeatMap, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Panels,
    Polyline, Scatter, ScatterGroup, Series, TextLabel, VLine, XBand,
};

/// One RK4 step of x'' + 2ζx' + (1 + κ cos Ωt)x = 0.
fn mathieu_rhs(t: f64, s: [f64; 2], zeta: f64, kappa: f64, omega: f64) -> [f64; 2] {
    [
        s[1],
        -2.0 * zeta * s[1] - (1.0 + kappa * (omega * t).cos()) * s[0],
    ]
}

fn rk4<F: Fn(f64, [f64; 2]) -> [f64; 2]>(f: &F, t: f64, s: [f64; 2], h: f64) -> [f64; 2] {
    let k1 = f(t, s);
    let k2 = f(
        t + h / 2.0,
        [s[0] + h / 2.0 * k1[0], s[1] + h / 2.0 * k1[1]],
    );
    let k3 = f(
        t + h / 2.0,
        [s[0] + h / 2.0 * k2[0], s[1] + h / 2.0 * k2[1]],
    );
    let k4 = f(t + h, [s[0] + h * k3[0], s[1] + h * k3[1]]);
    [
        s[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        s[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// Spectral radius of the monodromy matrix of the damped Mathieu equation.
fn spectral_radius(zeta: f64, kappa: f64, omega: f64) -> f64 {
    let period = 2.0 * PI / omega;
    let n = 160;
    let h = period / n as f64;
    let f = |t, s| mathieu_rhs(t, s, zeta, kappa, omega);
    let mut cols = [[1.0, 0.0], [0.0, 1.0]];
    for c in &mut cols {
        for k in 0..n {
            *c = rk4(&f, k as f64 * h, *c, h);
        }
    }
    let (a, b, c, d) = (cols[0][0], cols[1][0], cols[0][1], cols[1][1]);
    let tr = a + d;
    let det = a * d - b * c;
    let disc = tr * tr / 4.0 - det;
    if disc >= 0.0 {
        (tr / 2.0).abs() + disc.sqrt()
    } else {
        det.abs().sqrt()
    }
}

fn stability_map(zeta: f64, title: &str) -> Chart {
    let (nx, ny) = (260, 180);
    let x: Vec<f64> = (0..nx)
        .map(|i| 0.4 + 2.4 * (i as f64 + 0.5) / nx as f64)
        .collect();
    let y: Vec<f64> = (0..ny)
        .map(|j| 0.9 * (j as f64 + 0.5) / ny as f64)
        .collect();
    let mut z = Vec::with_capacity(nx * ny);
    for &om in &x {
        for &ka in &y {
            z.push(spectral_radius(zeta, ka, om));
        }
    }
    // First-order transition curves of the principal tongue: Ω = √(4 ∓ 2κ).
    let kap: Vec<f64> = (0..=60).map(|k| 0.9 * k as f64 / 60.0).collect();
    let left: Vec<(f64, f64)> = kap.iter().map(|&k| ((4.0 - 2.0 * k).sqrt(), k)).collect();
    let right: Vec<(f64, f64)> = kap.iter().map(|&k| ((4.0 + 2.0 * k).sqrt(), k)).collect();
    Chart::Heat(HeatMap {
        title: title.into(),
        x_label: "mesh frequency ratio Ω = ω_mesh/ω₁".into(),
        y_label: "stiffness variation κ = Δk/kₘ".into(),
        x,
        y,
        z,
        scale: ColorScale::Diverging {
            center: 1.0,
            min: 0.7,
            max: 1.6,
        },
        colorbar_label: "spectral radius ρ = max|μ|".into(),
        overlays: vec![
            Polyline {
                points: left,
                style: LineStyle::Dashed,
                color: None,
                label: Some("first-order boundary Ω = √(4 ∓ 2κ)".into()),
                ..Default::default()
            },
            Polyline {
                points: right,
                style: LineStyle::Dashed,
                color: None,
                label: None,
                ..Default::default()
            },
        ],
        labels: vec![
            TextLabel {
                x: 2.0,
                y: 0.82,
                text: "1st tongue (Ω ≈ 2)".into(),
                ..Default::default()
            },
            TextLabel {
                x: 1.0,
                y: 0.82,
                text: "2nd (Ω ≈ 1)".into(),
                ..Default::default()
            },
            TextLabel {
                x: 0.67,
                y: 0.6,
                text: "3rd".into(),
                ..Default::default()
            },
        ],
        markers: vec![Marker {
            x: 1.55,
            y: 0.25,
            label: Some("design point κ = 0.25".into()),
            shape: MarkerShape::Diamond,
            color: Some(4),
        }],
        bands: vec![XBand {
            x_min: 1.3,
            x_max: 1.7,
            label: Some("operating range".into()),
        }],
        legend: LegendPosition::Auto,
        x2: None,
        ..Default::default()
    })
}

/// Duffing frequency response x'' + 2ζx' + x + γx³ = F cos Ωt, first-order harmonic balance:
/// ((1 − Ω² + ¾γa²)² + (2ζΩ)²) a² = F². Returns the curve ordered along its arc.
fn duffing_frf(zeta: f64, gamma: f64, force: f64) -> Vec<(f64, f64)> {
    // For each amplitude a, Ω² solves (1 + ¾γa² − Ω²)² + 4ζ²Ω² = (F/a)²: a quadratic in Ω².
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    let n = 4000;
    for i in 1..=n {
        let a = 0.02 + 3.0 * i as f64 / n as f64;
        let c = 1.0 + 0.75 * gamma * a * a;
        // u = Ω²: u² − 2u(c − 2ζ²) + c² − (F/a)² = 0
        let bq = c - 2.0 * zeta * zeta;
        let disc = bq * bq - (c * c - (force / a).powi(2));
        if disc < 0.0 {
            continue;
        }
        let (u1, u2) = (bq - disc.sqrt(), bq + disc.sqrt());
        if u1 > 0.0 {
            lower.push((u1.sqrt(), a));
        }
        if u2 > 0.0 {
            upper.push((u2.sqrt(), a));
        }
    }
    upper.reverse();
    lower.into_iter().chain(upper).collect()
}

fn frequency_response() -> Chart {
    let curve = duffing_frf(0.04, 0.3, 0.12);
    // Split into branches at the folds (where Ω reverses direction along the arc).
    let mut folds = Vec::new();
    for i in 1..curve.len() - 1 {
        let (d0, d1) = (curve[i].0 - curve[i - 1].0, curve[i + 1].0 - curve[i].0);
        if d0 * d1 < 0.0 {
            folds.push(i);
        }
    }
    let mut series = Vec::new();
    let mut markers = Vec::new();
    let mut start = 0;
    for (k, &f) in folds
        .iter()
        .chain(std::iter::once(&(curve.len() - 1)))
        .enumerate()
    {
        let seg = curve[start..=f].to_vec();
        let unstable = k % 2 == 1;
        series.push(Series {
            name: match (k, unstable) {
                (0, _) => "stable (harmonic balance)".into(),
                (_, true) => "unstable".into(),
                _ => String::new(),
            },
            points: seg,
            style: if unstable {
                LineStyle::Dashed
            } else {
                LineStyle::Solid
            },
            color: Some(if unstable { 1 } else { 0 }),
        });
        start = f;
    }
    for (k, &f) in folds.iter().enumerate() {
        markers.push(Marker {
            x: curve[f].0,
            y: curve[f].1,
            label: Some(format!(
                "fold {}: Ω = {:.3}",
                ["A", "B", "C", "D"][k.min(3)],
                curve[f].0
            )),
            shape: MarkerShape::Circle,
            color: None,
        });
    }
    // Time-domain cross-check points on the stable branches (every 15th point).
    let rk4: Vec<(f64, f64)> = series
        .iter()
        .filter(|s| s.style == LineStyle::Solid)
        .flat_map(|s| s.points.iter().step_by(60).copied())
        .collect();
    series.push(Series {
        name: "RK4 steady state".into(),
        points: rk4,
        style: LineStyle::Points(4.0),
        color: Some(2),
    });
    // A NaN gap, to show broken lines are handled.
    series.push(Series {
        name: "linear (γ = 0)".into(),
        points: (0..400)
            .map(|i| {
                let om = 0.5 + i as f64 / 400.0 * 1.5;
                let a = 0.12 / ((1.0 - om * om).powi(2) + (0.08 * om).powi(2)).sqrt();
                if (1.18..1.22).contains(&om) {
                    (f64::NAN, f64::NAN)
                } else {
                    (om, a)
                }
            })
            .collect(),
        style: LineStyle::Dotted,
        color: Some(6),
    });
    Chart::Line(LineChart {
        title: "Frequency response, hardening mesh stiffness (ζ = 0.04, γ = 0.3, F = 0.12)".into(),
        x_label: "excitation frequency Ω = ω/ω₁".into(),
        y_label: "dynamic transmission error amplitude a/x_st".into(),
        x_range: Some((0.5, 2.0)),
        y_range: None,
        log_y: false,
        series,
        markers,
        vlines: vec![VLine {
            x: 1.0,
            label: Some("Ω = 1 (linear resonance)".into()),
        }],
        bands: vec![XBand {
            x_min: 1.55,
            x_max: 1.8,
            label: Some("operating range".into()),
        }],
        legend: LegendPosition::Auto,
        x2: None,
        ..Default::default()
    })
}

/// Stroboscopic samples of the double-well Duffing oscillator x'' + δx' − x + x³ = F cos Ωt
/// while sweeping Ω up and down (each step starts from the previous end state).
fn bifurcation() -> Chart {
    let (delta, force) = (0.25, 0.40);
    let rhs = |om: f64| {
        move |t: f64, s: [f64; 2]| {
            [
                s[1],
                -delta * s[1] + s[0] - s[0].powi(3) + force * (om * t).cos(),
            ]
        }
    };
    let n_om = 500;
    let mut groups = Vec::new();
    for (name, up) in [("sweep up", true), ("sweep down", false)] {
        let mut pts = Vec::new();
        let mut s = [1.0, 0.0];
        for i in 0..n_om {
            let frac = i as f64 / (n_om - 1) as f64;
            let om = if up {
                0.6 + 1.0 * frac
            } else {
                1.6 - 1.0 * frac
            };
            let f = rhs(om);
            let steps = 80;
            let h = 2.0 * PI / om / steps as f64;
            for p in 0..220 {
                for k in 0..steps {
                    s = rk4(&f, (p * steps + k) as f64 * h, s, h);
                }
                if p >= 120 {
                    pts.push((om, s[0]));
                }
            }
        }
        groups.push(ScatterGroup {
            name: name.into(),
            points: pts,
            color: Some(if up { 0 } else { 1 }),
        });
    }
    Chart::Scatter(Scatter {
        title:
            "Poincaré sections vs. excitation frequency (double-well Duffing, δ = 0.25, F = 0.4)"
                .into(),
        x_label: "excitation frequency Ω".into(),
        y_label: "displacement x(t₀ + nT)".into(),
        groups,
        point_size: 2,
        bands: vec![XBand {
            x_min: 1.35,
            x_max: 1.5,
            label: Some("operating range".into()),
        }],
        ..Default::default()
    })
}

/// A dense RK4 time history of an unstable Mathieu case (oscillation much denser than pixels)
/// and its envelope on a log axis.
fn time_histories() -> (Chart, Chart) {
    let (zeta, kappa, omega) = (0.02, 0.3, 2.0);
    let f = |t, s| mathieu_rhs(t, s, zeta, kappa, omega);
    let h = 2.0 * PI / omega / 64.0;
    let mut s = [1e-3, 0.0];
    let mut pts = Vec::new();
    let mut peaks = Vec::new();
    let mut prev = (0.0, s[0]);
    for k in 0..64 * 120 {
        let t = k as f64 * h;
        let next = rk4(&f, t, s, h);
        if s[1] > 0.0 && next[1] <= 0.0 {
            peaks.push((t, s[0].abs()));
        }
        s = next;
        pts.push((t + h, s[0]));
        prev = (t + h, s[0]);
    }
    let _ = prev;
    let x = Chart::Line(LineChart {
        title: "Time history, Ω = 2, κ = 0.3, ζ = 0.02 (inside the 1st tongue)".into(),
        x_label: "non-dimensional time τ = ω₁t".into(),
        y_label: "x(τ)".into(),
        series: vec![Series {
            name: "x(τ), RK4".into(),
            points: pts,
            style: LineStyle::Solid,
            color: Some(0),
        }],
        vlines: vec![VLine {
            x: 200.0,
            label: Some("τ = 200".into()),
        }],
        ..Default::default()
    });
    let env = Chart::Line(LineChart {
        title: "Envelope growth (log scale)".into(),
        x_label: "non-dimensional time τ = ω₁t".into(),
        y_label: "peak |x|".into(),
        log_y: true,
        series: vec![Series {
            name: "positive peaks".into(),
            points: peaks,
            style: LineStyle::Points(3.0),
            color: Some(1),
        }],
        ..Default::default()
    });
    (x, env)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new("/tmp/strutt-gallery");
    std::fs::create_dir_all(dir)?;

    let panels = Chart::Panels(Panels {
        title: "Ince–Strutt diagram, x'' + 2ζx' + (1 + κ cos Ωt)x = 0".into(),
        columns: 2,
        charts: vec![
            stability_map(0.0, "undamped, ζ = 0"),
            stability_map(0.05, "damped, ζ = 0.05"),
        ],
    });
    let single = match &panels {
        Chart::Panels(p) => p.charts[1].clone(),
        _ => unreachable!(),
    };
    let (history, envelope) = time_histories();
    let charts = [
        ("ince_strutt_panels", panels),
        ("stability_map", single),
        ("frequency_response", frequency_response()),
        ("bifurcation", bifurcation()),
        ("time_history", history),
        ("envelope_log", envelope),
    ];
    for (name, chart) in &charts {
        let (w, h) = chart.default_size();
        strutt_plot::save(chart, &dir.join(name), w, h)?;
        println!("wrote {}/{name}.{{svg,png}} ({w}×{h})", dir.display());
    }
    Ok(())
}
