//! The errors of every study, with the one exit-code policy of strutt.

use strutt_model::error::ModelError;
use thiserror::Error;

/// Why a study did not give a result.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StudyError {
    /// Bad input: names the key or flag and the allowed range (exit 2, nothing written).
    #[error(transparent)]
    Input(#[from] ModelError),
    /// A numerical failure (exit 3): what broke down and where.
    #[error("numerical failure: {0}")]
    Numerical(String),
}

impl StudyError {
    /// The process exit code of this error: 2 bad input, 3 numerical failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            StudyError::Input(_) => 2,
            StudyError::Numerical(_) => 3,
        }
    }
}
