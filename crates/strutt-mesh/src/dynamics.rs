//! The mesh as the dynamic models take it: k̄, the shape k(θ)/k̄ and the equivalent STE of
//! the mesh linearised at its load.
//!
//! The slice model gives, at the transmitted force W, the loaded transmission error δ_W(θ)
//! and the tangent stiffness k(θ) = dW/dδ. The dynamic models write the mesh force as
//! F = k(θ) (δ − e(θ)) (δ the approach along the line of action, e the STE). Matching the
//! slice model to first order about W, F ≈ W + k(θ) (δ − δ_W(θ)), gives
//!
//! ```text
//! e(θ) = δ_W(θ) − W / k(θ)                                   (equivalent STE at W)
//! ```
//!
//! An unmodified pair is linear (every contact closes at δ = 0): δ_W = W/k and e = 0, the
//! excitation is the stiffness variation alone. Modifications make e ≠ 0 (the reliefs open
//! and close contacts with load), which is why the excitation is load dependent.

use crate::solve::{MeshResult, sine_harmonics};
use serde::Serialize;
use strutt_model::Harmonic;

/// Equivalent-STE harmonics below this amplitude (m) are left out (rounding of µm-sized
/// tables, 1e-9 of a micrometre).
pub const NEGLIGIBLE_STE_M: f64 = 1e-15;

/// The mesh excitation for the dynamic models at one load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshExcitation {
    /// Mean mesh stiffness k̄ (N/m).
    pub mesh_stiffness: f64,
    /// k(θ_i)/k̄, θ_i = 2π i / N.
    pub shape_samples: Vec<f64>,
    /// e(θ_i) (µm).
    pub ste_um: Vec<f64>,
    /// Harmonics of e (m, sine convention e = Σ E_j sin(jθ + ψ_j)), orders 1..=⌊N/2⌋, the
    /// negligible ones left out.
    pub ste_m: Vec<Harmonic>,
    /// Transverse base radii [r_b1, r_b2] (mm).
    pub base_radii_mm: [f64; 2],
}

impl MeshResult {
    /// The excitation of this solution for the dynamic models (module doc).
    pub fn excitation(&self) -> MeshExcitation {
        let km = self.summary.mean_stiffness_n_per_m;
        let ste_um: Vec<f64> = self
            .te_loaded_um
            .iter()
            .zip(&self.stiffness_n_per_m)
            // e = δ_W − W/k, k in N/µm.
            .map(|(&d, &k)| d - self.load_n / (k * 1e-6))
            .collect();
        let ste_m = sine_harmonics(&ste_um, self.positions / 2)
            .into_iter()
            .map(|h| Harmonic {
                amplitude: h.amplitude * 1e-6,
                ..h
            })
            .filter(|h| h.amplitude > NEGLIGIBLE_STE_M)
            .collect();
        let db = self.geometry.base_diameter_mm;
        MeshExcitation {
            mesh_stiffness: km,
            shape_samples: self.stiffness_n_per_m.iter().map(|k| k / km).collect(),
            ste_um,
            ste_m,
            base_radii_mm: [0.5 * db[0], 0.5 * db[1]],
        }
    }
}
