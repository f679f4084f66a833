//! Bifurcation diagram: Poincaré samples x(jT) against the swept parameter, up and down
//! sweeps in two colours (down drawn first, so that where both agree the up sweep shows).

use strutt_plot::{Chart, LegendPosition, Scatter, ScatterGroup};
use strutt_sim::bifurcation::{Bifurcation, SweepParameter};
use strutt_sim::sweep::PointOutcome;

/// Palette index of the up sweep.
const UP_COLOR: usize = 1;
/// Palette index of the down sweep.
const DOWN_COLOR: usize = 0;
/// Side of a point in pixels.
const POINT_SIZE: u32 = 2;

/// Axis label of the swept parameter.
pub fn parameter_label(p: SweepParameter) -> &'static str {
    match p {
        SweepParameter::Omega => "Ω = ω_e / ω_n (mesh frequency ratio)",
        SweepParameter::Kappa => "κ (stiffness variation)",
        SweepParameter::Fbar => "F̄ (mean force, non-dimensional)",
        SweepParameter::Eta => "η (STE amplitude, non-dimensional)",
        SweepParameter::Zeta => "ζ (damping ratio)",
    }
}

/// The bifurcation chart.
pub fn bifurcation_chart(b: &Bifurcation, case: &str, subtitle: &str) -> Chart {
    let group = |cols: &[strutt_sim::bifurcation::BifurcationColumn], name: &str, color| {
        let points = cols
            .iter()
            .filter(|c| c.outcome != PointOutcome::Diverged)
            .flat_map(|c| c.x.iter().map(move |&x| (c.value, x)))
            .collect();
        ScatterGroup {
            name: name.into(),
            points,
            color: Some(color),
        }
    };
    let o = &b.options;
    Chart::Scatter(Scatter {
        title: format!("{case}: bifurcation diagram  ({subtitle})"),
        x_label: format!(
            "{}   [≤ {} transient + {} recorded periods per point]",
            parameter_label(o.parameter),
            o.point.transient_periods,
            o.point.record_periods
        ),
        y_label: "x(jT), Poincaré section at τ = jT (non-dimensional)".into(),
        groups: vec![
            group(&b.down.columns, "sweep down", DOWN_COLOR),
            group(&b.up.columns, "sweep up", UP_COLOR),
        ],
        point_size: POINT_SIZE,
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}
