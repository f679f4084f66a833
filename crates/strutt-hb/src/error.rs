//! Errors of the harmonic-balance solvers: invalid input (naming the field and its allowed
//! range) and numerical breakdown (carrying the operating point where it happened).

use strutt_model::ModelError;
use thiserror::Error;

impl From<strutt_cont::InvalidOption> for HbError {
    fn from(e: strutt_cont::InvalidOption) -> Self {
        HbError::InvalidOption {
            field: e.field,
            value: e.value,
            allowed: e.allowed,
        }
    }
}

/// A harmonic-balance computation that could not be carried out.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum HbError {
    /// An option is outside its allowed range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    InvalidOption {
        /// Option name, e.g. `harmonics`.
        field: &'static str,
        /// The offending value, as written.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// An invalid model parameter (the message names the field and its range).
    #[error(transparent)]
    Params(#[from] ModelError),
    /// Newton's method did not converge at a point.
    #[error(
        "Newton did not converge at Ω = {omega} with H = {harmonics} after {iterations} iterations (residual {residual:.3e})"
    )]
    NewtonFailed {
        /// Ω of the point.
        omega: f64,
        /// Number of harmonics.
        harmonics: usize,
        /// Iterations spent.
        iterations: usize,
        /// Last residual norm (∞-norm).
        residual: f64,
    },
    /// Newton's method on the shooting equations of the exact piecewise flow (rectangular
    /// mesh, dead zone: closed-form pieces between switching instants) did not converge.
    #[error(
        "shooting on the exact piecewise flow did not converge at Ω = {omega}: Newton on y(T) = y(0) stopped after {iterations} iterations (residual {residual:.3e})"
    )]
    ShootingFailed {
        /// Ω of the point.
        omega: f64,
        /// Iterations spent.
        iterations: usize,
        /// Last residual norm (∞-norm).
        residual: f64,
    },
    /// The automatic choice of H did not reach the tolerance within the allowed maximum.
    #[error(
        "the harmonic truncation error {error:.3e} at Ω = {omega} is above the tolerance {tolerance:.1e} even with H = {harmonics} (the allowed maximum); give H explicitly with `--harmonics H` (case file: `[frc] harmonics = H`), up to 400"
    )]
    TruncationNotReached {
        /// Ω of the point.
        omega: f64,
        /// Largest H tried.
        harmonics: usize,
        /// Estimated relative truncation error at that H.
        error: f64,
        /// Requested tolerance.
        tolerance: f64,
    },
    /// The stability analysis of an orbit failed.
    #[error("Floquet analysis of the orbit at Ω = {omega} failed: {message}")]
    Floquet {
        /// Ω of the point.
        omega: f64,
        /// The Floquet solver's message.
        message: String,
    },
    /// Non-finite numbers appeared (overflow, singular system).
    #[error("numerical breakdown at Ω = {omega}: {what}")]
    NonFinite {
        /// Ω of the point.
        omega: f64,
        /// What became non-finite.
        what: String,
    },
}
