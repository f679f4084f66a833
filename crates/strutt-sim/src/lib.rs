//! strutt-sim — the time-domain cross-checker (design.md §4).
//!
//! The source article's own method, classic fixed-step RK4 (`strutt_ode::Rk4`, with kink
//! location for backlash), used to produce time histories and their metrics, and to
//! referee the Floquet and harmonic-balance solvers.

pub mod metrics;
pub mod simulate;

pub use metrics::{HarmonicAmplitude, Metrics, SpectrumLine, SteadyStats};
pub use simulate::{SimError, SimOptions, Simulation, TimeHistory, simulate};
