//! Errors of the report and margin layer.

use thiserror::Error;

/// Why a report or a margin check could not be produced.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReportError {
    /// Bad input: the case or an option is invalid (the message names the field).
    #[error("{0}")]
    Input(String),
    /// A solver failed on valid input (the message names the solver and the point).
    #[error("{0}")]
    Numerical(String),
}

impl From<strutt_model::ModelError> for ReportError {
    fn from(e: strutt_model::ModelError) -> Self {
        ReportError::Input(e.to_string())
    }
}
