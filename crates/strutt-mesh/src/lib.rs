//! # strutt-mesh
//!
//! The mesh excitation from the tooth design: for an involute spur or helical pair (teeth,
//! normal module, pressure angle, helix angle, face width, profile shift, tips), its flank
//! modifications (tip and root relief, lead crowning, end relief) and a transmitted load,
//! over one mesh cycle:
//!
//! * the contact ratios ε_α, ε_β, ε_γ and the path of contact ([`geometry`]);
//! * a thin-slice model across the face width, each slice a spur contact shifted by the
//!   helix, with the single-tooth-pair stiffness of ISO 6336-1 distributed along the path of
//!   contact ([`pair`]; the model and its reason are stated there);
//! * the load sharing solved exactly at every mesh position (only closed slices carry load),
//!   the mesh stiffness k(θ) = dW/dδ at that load, the loaded and the unloaded transmission
//!   error, the load per tooth pair and along the face ([`solve`]);
//! * a design study of the excitation against one design variable ([`study`]);
//! * the excitation the dynamic models take at that load: k̄, the shape and the equivalent
//!   STE of the linearised mesh ([`dynamics`]);
//! * the result as a tabulated mesh shape (`strutt_model::MeshStiffness::Tabulated`, mean 1)
//!   with its Fourier coefficients, which every analysis takes like any other shape.
//!
//! Units: mm, µm, N, N/(mm µm) inside; k in N/m in the results. Libraries return data; the
//! CLI (`strutt mesh`) prints and writes.

pub mod dynamics;
pub mod geometry;
pub mod input;
pub mod pair;
pub mod solve;
pub mod study;

pub use dynamics::MeshExcitation;
pub use geometry::Geometry;
pub use input::{FlankModification, MeshInput, PairModel, Relief, ReliefShape};
pub use pair::PairStiffness;
pub use solve::{Mesh, MeshError, MeshResult, Position, Summary};
pub use study::{StudyPoint, Variable, study};
