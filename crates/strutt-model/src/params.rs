//! The non-dimensional parameter set of one operating point.

use crate::backlash::Backlash;
use crate::error::{ModelError, check};
use crate::stiffness::MeshStiffness;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Smallest accepted Ω. Every solver's work per excitation period grows like 1/Ω (the
/// period holds 1/Ω natural periods), so Ω below this is refused rather than integrated
/// for hours; 1e-3 is a pinion at a few rpm for typical drives.
pub const MIN_OMEGA: f64 = 1e-3;
/// Largest accepted damping ratio ζ (gear meshes have ζ ≈ 0.01–0.2; beyond ten times
/// critical damping the mesh does not vibrate and the step choice degenerates).
pub const MAX_ZETA: f64 = 10.0;
/// Largest accepted harmonic order (stiffness or STE): the integrators resolve the highest
/// excitation frequency order·Ω, so the work grows with it.
pub const MAX_HARMONIC_ORDER: u32 = 1000;

/// One harmonic of a periodic quantity: `amplitude · cos|sin(order · θ + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Harmonic {
    /// Harmonic order (≥ 1) in multiples of the mesh frequency.
    pub order: u32,
    /// Amplitude (≥ 0).
    pub amplitude: f64,
    /// Phase (rad).
    #[serde(default)]
    pub phase: f64,
}

impl Harmonic {
    /// Validate (order ≥ 1, amplitude finite ≥ 0, phase finite).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        if self.order == 0 || self.order > MAX_HARMONIC_ORDER {
            return Err(ModelError::range(
                format!("{field}.order"),
                f64::from(self.order),
                format!("an integer in [1, {MAX_HARMONIC_ORDER}]"),
            ));
        }
        check::non_negative(&format!("{field}.amplitude"), self.amplitude)?;
        check::finite(&format!("{field}.phase"), self.phase)?;
        Ok(())
    }
}

/// Non-dimensional parameters of the gear mesh at one operating point:
///
/// `x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ_n η_n n² Ω² sin(nΩτ + ψ_n)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Damping ratio ζ ≥ 0.
    pub zeta: f64,
    /// Mesh stiffness k(θ) (mean 1).
    pub stiffness: MeshStiffness,
    /// Mesh frequency ratio Ω = ω_e / ω_n > 0.
    pub omega: f64,
    /// Mean force F̄ = F_m / (k_m l_c).
    pub fbar: f64,
    /// STE harmonics η_n = E_n / l_c with phases ψ_n (enter the forcing as η_n n² Ω²).
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Backlash half-width b̄ = b / l_c ≥ 0 (0: the zero-backlash drive).
    #[serde(default)]
    pub backlash: f64,
}

impl Params {
    /// The source article's baseline: ζ = 0.05, κ = 0.1, Ω = 0.043, F̄ = 512.8, η = 1538.4,
    /// zero backlash.
    pub fn article_baseline() -> Self {
        Params {
            zeta: 0.05,
            stiffness: MeshStiffness::Cosine {
                kappa: 0.1,
                phase: 0.0,
            },
            omega: 0.043,
            fbar: 512.8,
            ste: vec![Harmonic {
                order: 1,
                amplitude: 1538.4,
                phase: 0.0,
            }],
            backlash: 0.0,
        }
    }

    /// Cosine stiffness, no forcing, no backlash: the Mathieu-type problem of stability maps.
    pub fn mathieu(zeta: f64, kappa: f64, omega: f64) -> Self {
        Params {
            zeta,
            stiffness: MeshStiffness::Cosine { kappa, phase: 0.0 },
            omega,
            fbar: 0.0,
            ste: vec![],
            backlash: 0.0,
        }
    }

    /// Validate every field; `prefix` is the dotted path of the parameter block.
    pub fn validate(&self, prefix: &str) -> Result<(), ModelError> {
        check::non_negative(&format!("{prefix}zeta"), self.zeta)?;
        if self.zeta > MAX_ZETA {
            return Err(ModelError::range(
                format!("{prefix}zeta"),
                self.zeta,
                format!("in [0, {MAX_ZETA}]"),
            ));
        }
        check::positive(&format!("{prefix}omega"), self.omega)?;
        if self.omega < MIN_OMEGA {
            return Err(ModelError::range(
                format!("{prefix}omega"),
                self.omega,
                format!(
                    "≥ {MIN_OMEGA} (the lowest Ω strutt analyses: the work per period grows like 1/Ω)"
                ),
            ));
        }
        check::finite(&format!("{prefix}fbar"), self.fbar)?;
        check::non_negative(&format!("{prefix}backlash"), self.backlash)?;
        self.stiffness.validate(&format!("{prefix}stiffness"))?;
        for (i, h) in self.ste.iter().enumerate() {
            h.validate(&format!("{prefix}ste[{i}]"))?;
        }
        Ok(())
    }

    /// Excitation period T = 2π / Ω.
    #[inline]
    pub fn period(&self) -> f64 {
        2.0 * PI / self.omega
    }

    /// k(τ).
    #[inline]
    pub fn stiffness_at(&self, tau: f64) -> f64 {
        self.stiffness.eval(self.omega * tau)
    }

    /// Right-hand side F̄ + Σ η_n n² Ω² sin(nΩτ + ψ_n).
    #[inline]
    pub fn forcing_at(&self, tau: f64) -> f64 {
        let w2 = self.omega * self.omega;
        let mut f = self.fbar;
        for h in &self.ste {
            let n = h.order as f64;
            f += h.amplitude * n * n * w2 * (n * self.omega * tau + h.phase).sin();
        }
        f
    }

    /// The backlash nonlinearity f(x).
    #[inline]
    pub fn backlash_fn(&self) -> Backlash {
        Backlash::new(self.backlash)
    }

    /// Same parameters with `omega` replaced.
    pub fn with_omega(&self, omega: f64) -> Self {
        Params {
            omega,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_messages_name_field_and_range() {
        let mut p = Params::article_baseline();
        p.zeta = -0.1;
        let e = p.validate("model.").unwrap_err().to_string();
        assert!(e.contains("model.zeta") && e.contains("≥ 0"), "{e}");
        let mut p = Params::article_baseline();
        p.omega = 0.0;
        let e = p.validate("model.").unwrap_err().to_string();
        assert!(e.contains("model.omega") && e.contains("> 0"), "{e}");
        let mut p = Params::article_baseline();
        p.fbar = f64::NAN;
        assert!(p.validate("").unwrap_err().to_string().contains("fbar"));
        let mut p = Params::article_baseline();
        p.backlash = -1.0;
        assert!(p.validate("").unwrap_err().to_string().contains("backlash"));
        let mut p = Params::article_baseline();
        p.ste[0].amplitude = f64::INFINITY;
        assert!(
            p.validate("")
                .unwrap_err()
                .to_string()
                .contains("ste[0].amplitude")
        );
        let mut p = Params::article_baseline();
        p.ste[0].order = 0;
        assert!(
            p.validate("")
                .unwrap_err()
                .to_string()
                .contains("ste[0].order")
        );
        assert!(Params::article_baseline().validate("").is_ok());
    }

    #[test]
    fn forcing_has_n_squared_factor() {
        let mut p = Params::mathieu(0.0, 0.0, 0.5);
        p.ste = vec![Harmonic {
            order: 2,
            amplitude: 1.0,
            phase: 0.0,
        }];
        // At nΩτ = π/2: sin = 1, forcing = η n² Ω² = 4 · 0.25 = 1.
        let tau = std::f64::consts::FRAC_PI_2 / (2.0 * 0.5);
        assert!((p.forcing_at(tau) - 1.0).abs() < 1e-15);
    }
}
