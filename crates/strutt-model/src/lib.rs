//! strutt-model — the gear-mesh model of strutt.
//!
//! Non-dimensional equation of the dynamic transmission error x(τ) (docs/theory.md §1):
//!
//! ```text
//! x'' + 2ζ x' + k(τ) f(x) = F̄ + Σ_n η_n n² Ω² sin(nΩτ + ψ_n)
//! k(τ) = 1 + Σ_j κ_j cos(jΩτ + φ_j)        (or the rectangular wave of a spur mesh)
//! f(x) = x                                  (zero backlash, b = 0)
//! f(x) = dead zone of half-width b          (conventional pair)
//! ```
//!
//! The n² factor comes from differentiating the static transmission error twice
//! (ε(t) = Σ E_n sin(n ω_e t + ψ_n) ⇒ −m_e ε'' = m_e Σ E_n n² ω_e² sin(…)); the source
//! article writes the sum without it, which agrees only for a single harmonic.
//!
//! This crate holds the parameters and their validation, the mesh-stiffness shapes, the
//! physical → non-dimensional front-end, the case-file schema, the gear mesh as a system
//! (the traits are `strutt_ode::system`'s, re-exported), and oracle problems with known answers used by tests across the workspace.

pub mod backlash;
pub mod campbell;
pub mod case;
pub mod drive;
pub mod error;
pub mod iso6336;
pub mod oracle;
pub mod params;
pub mod physical;
pub mod stiffness;
pub mod system;
pub mod train;
pub mod view;

pub use backlash::Backlash;
pub use case::Case;
pub use drive::{DriveCase, DriveModel, DriveSystem};
pub use error::{ModelError, fmt_value};
pub use params::{Harmonic, MAX_HARMONIC_ORDER, MAX_ZETA, MIN_OMEGA, Params};
pub use physical::{Conversion, GearData};
pub use stiffness::MeshStiffness;
pub use system::{AsSystem, GearMesh, LinearPeriodic, System};
pub use view::{ForceStats, PhysicalPoint, Scales};

/// Version of the tool, recorded in every result file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
