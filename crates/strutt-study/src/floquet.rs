//! `floquet` of any gear train: the multipliers over the common period at one speed, with ρ,
//! its error δρ, the one verdict, the instability type and the tongue the point is in.

use crate::StudyError;
use crate::case::TrainCase;
use crate::speed::operating_rpm;
use strutt_model::error::ModelError;
use strutt_train::floquet::{
    FloquetOptions, FloquetSystem, FloquetTrainError, TrainFloquetResult, analyze_system,
    check_work,
};

/// Map an engine error to the study's: inputs and work bounds are input errors (exit 2),
/// the rest numerical failures (exit 3).
pub fn floquet_error(e: FloquetTrainError, rpm_field: &str) -> StudyError {
    match e {
        FloquetTrainError::Invalid {
            key,
            value,
            allowed,
        } => StudyError::Input(ModelError::OutOfRange {
            field: if key == "rpm" { rpm_field.into() } else { key },
            value,
            allowed,
        }),
        e @ FloquetTrainError::TooMuchWork { .. } => StudyError::Input(ModelError::OutOfRange {
            field: rpm_field.into(),
            value: "(as given)".into(),
            allowed: e.to_string(),
        }),
        FloquetTrainError::Options(o) => StudyError::Input(ModelError::OutOfRange {
            field: "floquet options".into(),
            value: "(as given)".into(),
            allowed: o.to_string(),
        }),
        other => StudyError::Numerical(other.to_string()),
    }
}

/// Floquet analysis at `rpm` (or the case's speed), static contact state, with `opts`.
pub fn floquet_study(
    case: &TrainCase,
    rpm: Option<f64>,
    opts: &FloquetOptions,
) -> Result<TrainFloquetResult, StudyError> {
    let train = &case.train;
    let rpm = operating_rpm(train, rpm, "--rpm")?;
    let sys = FloquetSystem::new(train).map_err(|e| floquet_error(e, "--rpm"))?;
    check_work(&sys, rpm, opts).map_err(|e| floquet_error(e, "--rpm"))?;
    analyze_system(&sys, rpm, opts).map_err(|e| floquet_error(e, "--rpm"))
}
