//! Errors of the Floquet solver: invalid input (naming the field and its allowed range)
//! and numerical breakdown (carrying the parameters where it happened).

use strutt_model::ModelError;
use thiserror::Error;

/// A Floquet analysis that could not be carried out.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FloquetError {
    /// An option is outside its allowed range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    InvalidOption {
        /// Option name, e.g. `tolerance`.
        field: &'static str,
        /// The offending value, as written.
        value: String,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// An invalid model parameter (the message names the field and its range).
    #[error(transparent)]
    Params(#[from] ModelError),
    /// A caller-supplied monodromy matrix is unusable (not square, empty, not finite).
    #[error("invalid monodromy: {0}")]
    Monodromy(String),
    /// A switching interval of `analyze_hill_pieces` is invalid.
    #[error("invalid `switches[{index}]` = [{a}, {b}): {reason}")]
    Switches {
        /// Index of the offending interval.
        index: usize,
        /// Its start τ.
        a: f64,
        /// Its end τ.
        b: f64,
        /// What is wrong, with the allowed range.
        reason: String,
    },
    /// The integration produced non-finite numbers (overflow).
    #[error("numerical breakdown at Ω = {omega}, ζ = {zeta}: {what}")]
    NonFinite {
        /// Ω of the point.
        omega: f64,
        /// ζ of the point.
        zeta: f64,
        /// What overflowed.
        what: String,
    },
    /// The eigenvalue solver failed (N > 2).
    #[error("eigenvalue solver failed on the {n}×{n} monodromy: {message}")]
    Eigen {
        /// Dimension.
        n: usize,
        /// Solver message.
        message: String,
    },
}
