//! strutt-hb — harmonic balance, periodic responses and pseudo-arclength continuation.
pub mod balance;
pub mod error;
pub mod fourier;
mod linalg;
pub mod shooting;
pub mod truncation;

pub use balance::{HarmonicBalance, NewtonOptions, Piece};
pub use error::HbError;
pub use truncation::{Harmonics, LinearSolution, TruncationEstimator, solve_linear};
