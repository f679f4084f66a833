//! Operating speeds of a gear train and the work bound that every solve checks first.
//!
//! The exact solvers cross every stiffness switch of every mesh in the common period and
//! resolve the free ringing of the fastest mode between them, so their work grows like the
//! number of natural periods of the fastest mode in one common period,
//! N = f_max · T = f_max · P · 60 / n (P the period in input revolutions, n the input rpm):
//! a slow speed makes N large. N is bounded by [`MAX_RINGING_PER_PERIOD`]; the speed floor
//! that follows is stated in the error.

use crate::StudyError;
use strutt_model::error::ModelError;
use strutt_model::train::GearTrain;
use strutt_model::train::modes::modes;

/// Most natural periods of the fastest mode in one common period.
pub const MAX_RINGING_PER_PERIOD: f64 = 2.0e6;
/// Accepted input speeds (rpm).
pub const RPM_RANGE: (f64, f64) = (1e-6, 1e7);

/// The highest natural frequency of the train with every mesh closed (Hz).
pub fn highest_frequency(train: &GearTrain) -> f64 {
    modes(train, &train.all_engaged())
        .last()
        .map_or(0.0, |m| m.frequency_hz)
}

/// The slowest input speed (rpm) within the work bound.
pub fn speed_floor(train: &GearTrain) -> f64 {
    highest_frequency(train) * train.period_revs.value() * 60.0 / MAX_RINGING_PER_PERIOD
}

/// Check an input speed given by `field` (a flag or key): finite, in [`RPM_RANGE`] and
/// within the work bound.
pub fn check_rpm(train: &GearTrain, field: &str, rpm: f64) -> Result<f64, StudyError> {
    let (lo, hi) = RPM_RANGE;
    if !(rpm.is_finite() && rpm >= lo && rpm <= hi) {
        return Err(ModelError::range(
            field,
            rpm,
            format!("an input speed in [{lo:e}, {hi:e}] rpm"),
        )
        .into());
    }
    let floor = speed_floor(train);
    if rpm < floor {
        return Err(ModelError::range(
            field,
            rpm,
            format!(
                "≥ {} rpm: below it one common period holds more than {:e} periods of the fastest mode ({} Hz), beyond the exact solvers' work bound",
                strutt_model::view::sig4(floor),
                MAX_RINGING_PER_PERIOD,
                strutt_model::view::sig4(highest_frequency(train))
            ),
        )
        .into());
    }
    Ok(rpm)
}

/// Check every speed of an axis as [`check_rpm`] does, the speed floor computed once: the
/// first speed that fails gets [`check_rpm`]'s error.
pub fn check_rpms(train: &GearTrain, field: &str, rpms: &[f64]) -> Result<(), StudyError> {
    let (lo, hi) = RPM_RANGE;
    let floor = speed_floor(train);
    match rpms
        .iter()
        .find(|&&r| !(r.is_finite() && r >= lo && r <= hi && r >= floor))
    {
        Some(&r) => check_rpm(train, field, r).map(|_| ()),
        None => Ok(()),
    }
}

/// The operating speed: `given` (from `--rpm`, named `field`) or the case's `speed_rpm`.
pub fn operating_rpm(
    train: &GearTrain,
    given: Option<f64>,
    field: &str,
) -> Result<f64, StudyError> {
    match (given, train.speed_rpm) {
        (Some(r), _) => check_rpm(train, field, r),
        (None, Some(r)) => check_rpm(train, "train.speed_rpm", r),
        (None, None) => Err(ModelError::Missing {
            field: "train.speed_rpm".into(),
            hint: format!("give the input speed with {field} or speed_rpm in the case"),
        }
        .into()),
    }
}
