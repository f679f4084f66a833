//! strutt-hb — periodic steady states of the gear mesh by harmonic balance, and their
//! frequency-response curves by pseudo-arclength continuation (docs/theory.md §3).
//!
//! - [`balance`]: the residual R(z, Ω) of x'' + 2ζx' + k(τ) f(x) = F̄ + Σ η_n n²Ω² sin(nΩτ + ψ_n)
//!   projected on H harmonics, with the dead zone integrated exactly between the located
//!   switching times, and the analytic Jacobian (∂R/∂z, ∂R/∂Ω).
//! - [`truncation`]: H fixed or automatic from an estimate of the truncation error;
//!   [`solve_linear`] for the zero-backlash drive (one banded linear system).
//! - [`piecewise`]: exact periodic orbits of piecewise-constant meshes (rectangular stiffness,
//!   dead zone) by shooting on the closed-form flow, with the exact monodromy; chosen
//!   automatically by [`frequency_response`] and [`periodic_response`] for those meshes.
//! - [`shooting`]: the exact linear periodic orbit y₀ = (I − Φ)⁻¹ y_p(T) by RK4, the check.
//! - [`response`]: statistics, harmonics, contact state and Floquet stability of an orbit
//!   ([`periodic_response`] at one point).
//! - [`continuation`]: the generic pseudo-arclength driver (trait [`ContinuationProblem`]),
//!   re-exported from `strutt-cont`, which the shooting solver of strutt-sim uses too.
//! - [`frc`]: frequency-response curves with folds, period doublings and grazing.
//!
//! Stability always comes from `strutt_floquet::analyze_hill_pieces` (one source of truth).
//! Libraries return data; nothing here prints.

pub mod balance;
/// The pseudo-arclength driver, re-exported from its own crate (`strutt-cont`).
pub use strutt_cont::continuation;
pub mod error;
pub mod fourier;
pub mod frc;
use strutt_cont::linalg;
pub mod piecewise;
pub mod response;
pub mod shooting;
pub mod truncation;

pub use balance::{HarmonicBalance, NewtonOptions, Piece};
pub use continuation::{ContinuationOptions, ContinuationProblem, Outcome};
pub use error::HbError;
pub use frc::{
    Frc, FrcEvent, FrcOptions, FrcPoint, GrazingKind, frequency_response, frequency_response_hb,
};
pub use piecewise::{
    PiecewiseMesh, SolverMethod, frequency_response_exact, periodic_response_exact,
};
pub use response::{
    ContactState, PeriodicResponse, ResponseOptions, periodic_response, periodic_response_hb,
};
pub use truncation::{Harmonics, LinearSolution, solve_linear};
