//! `response` of any gear train: the periodic forced response with the meshes of the static
//! contact state closed, exact on piecewise-constant meshes, extrema located on the flow; and
//! the check that makes it a claim: every engaged mesh stays closed (F > 0) over the period —
//! otherwise the linear orbit is not the drive's response (a mesh separates) and the result
//! says which mesh and by how much.

use crate::StudyError;
use crate::case::TrainCase;
use crate::speed::operating_rpm;
use serde::{Deserialize, Serialize};
use strutt_train::forced::{Engagement, ForcedOptions, ForcedResponse, forced_response};

/// The result of `response`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseResult {
    /// The periodic orbit's summary.
    #[serde(flatten)]
    pub response: ForcedResponse,
    /// Every engaged mesh closed over the whole period (the linear orbit is valid).
    pub valid: bool,
    /// The meshes that open on the linear orbit (minimum force below zero), with that force.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub opening: Vec<(String, f64)>,
}

/// The periodic forced response at `rpm` (or the case's speed) with the case's pre-load.
pub fn response_study(case: &TrainCase, rpm: Option<f64>) -> Result<ResponseResult, StudyError> {
    let train = &case.train;
    let rpm = operating_rpm(train, rpm, "--rpm")?;
    let r = forced_response(
        train,
        rpm,
        train.preload_magnitude(),
        Engagement::Static,
        &ForcedOptions::default(),
    )
    .map_err(|e| match e {
        strutt_train::forced::ForcedError::Invalid {
            field,
            value,
            allowed,
        } => StudyError::Input(strutt_model::error::ModelError::OutOfRange {
            field,
            value,
            allowed,
        }),
        other => StudyError::Numerical(other.to_string()),
    })?;
    let opening: Vec<(String, f64)> = r
        .meshes
        .iter()
        .filter(|m| m.engaged && m.force.min <= 0.0)
        .map(|m| (m.name.clone(), m.force.min))
        .collect();
    Ok(ResponseResult {
        valid: opening.is_empty(),
        opening,
        response: r,
    })
}
