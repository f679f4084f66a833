//! Frequency-response chart of time-domain sweeps: the up and down sweeps (points), their
//! jumps, and continuation curves (harmonic balance, shooting) drawn solid where stable and
//! dashed where unstable, with their folds marked.

use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Series};
use strutt_sim::sweep::{PointOutcome, SweepResult};

/// Palette index of the up sweep.
const UP_COLOR: usize = 1;
/// Palette index of the down sweep.
const DOWN_COLOR: usize = 0;
/// Point radius (pixels) of the up-sweep points (drawn first, larger, so that both sweeps
/// stay visible where they agree).
const UP_POINT_RADIUS: f64 = 5.0;
/// Point radius (pixels) of the down-sweep points.
const DOWN_POINT_RADIUS: f64 = 2.5;

/// What the amplitude axis shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AmplitudeMeasure {
    /// Half peak-to-peak (max − min)/2 (default).
    #[default]
    HalfPeakToPeak,
    /// max x.
    Max,
}

/// A continuation curve to overlay: (Ω, value, stable) in arclength order and fold points
/// (Ω, value).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurveOverlay {
    /// Legend stem, e.g. "harmonic balance (H = 10)".
    pub name: String,
    /// Points (Ω, value, stable).
    pub points: Vec<(f64, f64, bool)>,
    /// Folds (Ω, value).
    pub folds: Vec<(f64, f64)>,
    /// Palette index.
    pub color: usize,
}

/// Split a curve into stable (solid) and unstable (dashed) series; consecutive points with
/// the same verdict share a series, and each break repeats the boundary point so the curve
/// stays connected.
fn split_stability(c: &CurveOverlay) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    let mut named = (false, false);
    let mut cur: Option<(bool, Vec<(f64, f64)>)> = None;
    let flush =
        |out: &mut Vec<Series>, named: &mut (bool, bool), st: bool, pts: Vec<(f64, f64)>| {
            let first = if st { &mut named.0 } else { &mut named.1 };
            let name = if *first {
                String::new()
            } else {
                *first = true;
                format!("{}, {}", c.name, if st { "stable" } else { "unstable" })
            };
            out.push(Series {
                name,
                points: pts,
                style: if st {
                    LineStyle::Solid
                } else {
                    LineStyle::Dashed
                },
                color: Some(c.color),
            });
        };
    for &(w, a, st) in &c.points {
        match &mut cur {
            Some((s, pts)) if *s == st => pts.push((w, a)),
            Some((s, pts)) => {
                let last = *pts.last().unwrap_or(&(w, a));
                let done = std::mem::take(pts);
                let s0 = *s;
                flush(&mut out, &mut named, s0, done);
                cur = Some((st, vec![last, (w, a)]));
            }
            None => cur = Some((st, vec![(w, a)])),
        }
    }
    if let Some((s, pts)) = cur {
        flush(&mut out, &mut named, s, pts);
    }
    out
}

/// The frequency-response chart of an up/down sweep with optional continuation overlays.
pub fn sweep_chart(
    res: &SweepResult,
    overlays: &[CurveOverlay],
    measure: AmplitudeMeasure,
    case: &str,
    subtitle: &str,
) -> Chart {
    let value = |a: f64, mx: f64| match measure {
        AmplitudeMeasure::HalfPeakToPeak => a,
        AmplitudeMeasure::Max => mx,
    };
    let mut series = Vec::new();
    for c in overlays {
        series.extend(split_stability(c));
    }
    for (br, name, color, radius) in [
        (
            &res.up,
            "RK4 sweep up (Ω increasing)",
            UP_COLOR,
            UP_POINT_RADIUS,
        ),
        (
            &res.down,
            "RK4 sweep down (Ω decreasing)",
            DOWN_COLOR,
            DOWN_POINT_RADIUS,
        ),
    ] {
        let pts: Vec<(f64, f64)> = br
            .points
            .iter()
            .filter(|p| p.outcome != PointOutcome::Diverged)
            .map(|p| (p.omega, value(p.amplitude, p.max)))
            .collect();
        series.push(Series {
            name: name.into(),
            points: pts,
            style: LineStyle::Points(radius),
            color: Some(color),
        });
    }
    let mut markers = Vec::new();
    for c in overlays {
        for &(w, a) in &c.folds {
            markers.push(Marker {
                x: w,
                y: a,
                label: Some(format!("fold Ω = {w:.4}")),
                shape: MarkerShape::Diamond,
                color: Some(c.color),
            });
        }
    }
    for (br, color, arrow) in [(&res.up, UP_COLOR, "↑"), (&res.down, DOWN_COLOR, "↓")] {
        for j in &br.jumps {
            let to = br
                .points
                .iter()
                .find(|p| p.omega == j.omega_to)
                .map_or(j.amplitude_to, |p| value(p.amplitude, p.max));
            markers.push(Marker {
                x: j.omega_to,
                y: to,
                label: Some(format!(
                    "jump {arrow} at Ω ≈ {:.3}",
                    0.5 * (j.omega_from + j.omega_to)
                )),
                shape: MarkerShape::Triangle,
                color: Some(color),
            });
        }
    }
    let y_label = match measure {
        AmplitudeMeasure::HalfPeakToPeak => "amplitude (max x − min x)/2 (non-dimensional)",
        AmplitudeMeasure::Max => "max x (non-dimensional)",
    };
    Chart::Line(LineChart {
        title: format!("{case}: frequency response, RK4 sweeps up/down  ({subtitle})"),
        x_label: "Ω = ω_e / ω_n (mesh frequency ratio)".into(),
        y_label: y_label.into(),
        series,
        markers,
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}
