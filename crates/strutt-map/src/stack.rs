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
            MeshStiffness::Fourier { .. } | MeshStiffness::Tabulated(_) => {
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
