//! Parameter studies as a stack of maps: one stability map per value of a third parameter
//! (ζ, the contact ratio of a rectangular stiffness, or the stiffness phase), all on the
//! common Ω × y grid of a base [`MapSpec`], with the critical value of every tongue per map.
//!
//! Every map is the ordinary [`crate::compute`] (raster parallel over Ω rows, then the
//! traced tongues); the maps are computed one after another, so a stack is bitwise
//! independent of the thread count, like a single map. Every spec is built and validated
//! before the first map is computed.

use crate::error::MapError;
use crate::spec::{MapSpec, Plane};
use crate::tongue::Critical;
use crate::{StabilityMap, compute};
pub use strutt_model::case::{MapStack as StackInput, StackParameter};
use strutt_model::{MeshStiffness, Params};

/// A computed stack: `maps[i]` and `critical[i]` are for `values[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MapStack {
    /// The swept parameter.
    pub parameter: StackParameter,
    /// Its values, in the given order.
    pub values: Vec<f64>,
    /// One map per value, on the common grid.
    pub maps: Vec<StabilityMap>,
    /// The critical points of the tongues of each map (a copy of `maps[i].tongues.critical`).
    pub critical: Vec<Vec<Critical>>,
}

/// Set `parameter = value` in `p` (the base point of a map in `plane`). Errors name
/// `map.stack.parameter` when the parameter does not apply (ζ on an Ω × ζ map, contact
/// ratio without a rectangular stiffness, phase of a Fourier stiffness).
pub fn apply(
    p: &mut Params,
    plane: Plane,
    parameter: StackParameter,
    value: f64,
) -> Result<(), MapError> {
    let mismatch = |what: &str| {
        MapError::Options(format!(
            "invalid `map.stack.parameter` = \"{}\": {what}",
            parameter.key()
        ))
    };
    if !value.is_finite() {
        return Err(MapError::Options(format!(
            "invalid `map.stack.values` entry {value}: must be finite"
        )));
    }
    match parameter {
        StackParameter::Zeta => {
            if plane == Plane::OmegaZeta {
                return Err(mismatch("ζ is already the y axis of an Ω × ζ map"));
            }
            p.zeta = value;
        }
        StackParameter::ContactRatio => match &mut p.stiffness {
            MeshStiffness::Rectangular { contact_ratio, .. } => *contact_ratio = value,
            _ => return Err(mismatch("needs a rectangular stiffness")),
        },
        StackParameter::Phase => match &mut p.stiffness {
            MeshStiffness::Cosine { phase, .. } | MeshStiffness::Rectangular { phase, .. } => {
                *phase = value
            }
            MeshStiffness::Fourier { .. } => {
                return Err(mismatch("needs a cosine or rectangular stiffness"));
            }
        },
    }
    Ok(())
}

/// The spec of the map at `parameter = value`: `base` with its base point modified
/// (see [`apply`]); not validated.
pub fn spec_for(
    base: &MapSpec,
    parameter: StackParameter,
    value: f64,
) -> Result<MapSpec, MapError> {
    let mut spec = base.clone();
    apply(&mut spec.base, spec.kind, parameter, value)?;
    Ok(spec)
}

/// All specs of a stack, each validated (nothing computed).
pub fn specs(base: &MapSpec, stack: &StackInput) -> Result<Vec<MapSpec>, MapError> {
    stack
        .validate("map.stack")
        .map_err(|e| MapError::Options(e.to_string()))?;
    stack
        .values
        .iter()
        .map(|&v| {
            let s = spec_for(base, stack.parameter, v)?;
            s.validate()?;
            Ok(s)
        })
        .collect()
}

/// Compute the stack (in the current rayon pool); `progress` is called once per Ω row of
/// every map.
pub fn compute_stack(
    base: &MapSpec,
    stack: &StackInput,
    progress: &(dyn Fn() + Sync),
) -> Result<MapStack, MapError> {
    let specs = specs(base, stack)?;
    let mut maps = Vec::with_capacity(specs.len());
    for s in &specs {
        maps.push(compute(s, progress)?);
    }
    let critical = maps.iter().map(|m| m.tongues.critical.clone()).collect();
    Ok(MapStack {
        parameter: stack.parameter,
        values: stack.values.clone(),
        maps,
        critical,
    })
}

/// Name of the sub-directory of the map at `value`, e.g. `zeta=0.05` (shortest round-trip
/// form of the value).
pub fn dir_name(parameter: StackParameter, value: f64) -> String {
    format!("{}={value}", parameter.key())
}

/// Axis label of the swept parameter.
pub fn parameter_label(parameter: StackParameter) -> &'static str {
    match parameter {
        StackParameter::Zeta => "damping ratio ζ",
        StackParameter::ContactRatio => "contact ratio εα",
        StackParameter::Phase => "stiffness phase φ (rad)",
    }
}

/// Summary chart: critical y (κ or ζ) of each tongue n against the swept parameter, one
/// series per order (labelled `n=1, μ=−1`, …), points where the tongue opens in the
/// searched range.
pub fn critical_chart(stack: &MapStack, title: &str) -> strutt_plot::Chart {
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
        let mu = crate::TongueKind::of_order(n).multiplier();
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
        x_label: parameter_label(stack.parameter).into(),
        y_label: match plane {
            Plane::OmegaKappa => "critical stiffness variation κ".into(),
            Plane::OmegaZeta => "critical damping ratio ζ".into(),
        },
        series,
        markers,
        ..LineChart::default()
    })
}
