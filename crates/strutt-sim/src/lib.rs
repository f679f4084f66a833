//! strutt-sim — the time-domain cross-checker (docs/theory.md §4).
//!
//! The source article's own method, classic fixed-step RK4 (`strutt_ode::Rk4`, with kink
//! location for backlash), used to produce time histories and their metrics, and to
//! referee the Floquet and harmonic-balance solvers:
//!
//! - [`simulate`], [`metrics`]: one time history and its metrics;
//! - [`poincare`]: Poincaré sections at τ = kT and periodicity detection;
//! - [`sweep`]: steady states by long runs, up/down frequency sweeps with jumps;
//! - [`bifurcation`]: bifurcation diagrams (Poincaré samples against Ω), parallel in chunks;
//! - [`shooting`]: periodic orbits by Newton on the period map with the variational
//!   equations, continued with the harmonic-balance crate's pseudo-arclength driver;
//! - [`check`]: the cross-check table of `strutt check`.

pub mod bifurcation;
pub mod check;
pub mod drive_contact;
pub mod drive_forced;
pub mod drive_hb;
pub mod drive_reverse;
pub mod drive_shoot;
pub mod metrics;
pub mod poincare;
pub mod shooting;
pub mod simulate;
pub mod sweep;

pub use metrics::{HarmonicAmplitude, Metrics, SpectrumLine, SteadyStats};
pub use simulate::{SimError, SimOptions, Simulation, TimeHistory, simulate};
