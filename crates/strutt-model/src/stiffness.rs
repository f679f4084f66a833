//! Mesh-stiffness shapes, normalised so that the mean stiffness is 1:
//! k(θ), θ = Ωτ the mesh phase.

use crate::error::{ModelError, check};
use crate::params::Harmonic;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The periodic mesh stiffness k(θ)/k_m as a function of the mesh phase θ = Ωτ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MeshStiffness {
    /// k = 1 + κ cos(θ + φ) (the source article's model).
    Cosine {
        /// Relative stiffness variation κ = k_a / k_m, in [0, 1].
        kappa: f64,
        /// Phase φ (rad).
        #[serde(default)]
        phase: f64,
    },
    /// k = 1 + Σ_j κ_j cos(jθ + φ_j).
    Fourier {
        /// Harmonics (order j ≥ 1, amplitude κ_j ≥ 0, phase φ_j).
        harmonics: Vec<Harmonic>,
    },
    /// Rectangular wave of a spur mesh with contact ratio ε_α ∈ (1, 2]: double-tooth contact
    /// (stiffness k_d) for the fraction ε_α − 1 of each mesh period, centred on θ = −φ, and
    /// single-tooth contact (k_s = r k_d) otherwise; scaled so that the mean is 1:
    /// k_d = 1 / ((ε_α − 1) + r (2 − ε_α)).
    Rectangular {
        /// Contact ratio ε_α in (1, 2].
        contact_ratio: f64,
        /// Single-/double-contact stiffness ratio r = k_s / k_d in (0, 1].
        stiffness_ratio: f64,
        /// Phase φ (rad) of the centre of the double-contact zone.
        #[serde(default)]
        phase: f64,
    },
}

/// A piecewise-constant stiffness on one mesh period θ ∈ [0, 2π): `values[i]` holds on
/// `[breaks[i], breaks[i+1])`, with `breaks[0] = 0` and the last break `2π`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pieces {
    /// Break points in θ, ascending, from 0 to 2π.
    pub breaks: Vec<f64>,
    /// Stiffness on each piece (`breaks.len() - 1` values).
    pub values: Vec<f64>,
}

impl MeshStiffness {
    /// Constant unit stiffness (κ = 0).
    pub fn constant() -> Self {
        MeshStiffness::Cosine {
            kappa: 0.0,
            phase: 0.0,
        }
    }

    /// Validate; `field` is the dotted path used in messages (e.g. `model.stiffness`).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        match self {
            MeshStiffness::Cosine { kappa, phase } => {
                check::finite(&format!("{field}.phase"), *phase)?;
                let k = check::non_negative(&format!("{field}.kappa"), *kappa)?;
                if k > 1.0 {
                    return Err(ModelError::range(
                        format!("{field}.kappa"),
                        k,
                        "in [0, 1] (the stiffness must stay non-negative)",
                    ));
                }
            }
            MeshStiffness::Fourier { harmonics } => {
                let mut sum = 0.0;
                for (i, h) in harmonics.iter().enumerate() {
                    h.validate(&format!("{field}.harmonics[{i}]"))?;
                    sum += h.amplitude;
                }
                if sum > 1.0 {
                    return Err(ModelError::range(
                        format!("{field}.harmonics"),
                        sum,
                        "Σ κ_j ≤ 1 (the stiffness must stay non-negative)",
                    ));
                }
            }
            MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                phase,
            } => {
                check::in_left_open(&format!("{field}.contact_ratio"), *contact_ratio, 1.0, 2.0)?;
                check::in_left_open(
                    &format!("{field}.stiffness_ratio"),
                    *stiffness_ratio,
                    0.0,
                    1.0,
                )?;
                check::finite(&format!("{field}.phase"), *phase)?;
            }
        }
        Ok(())
    }

    /// k(θ): the stiffness at mesh phase θ = Ωτ.
    #[inline]
    pub fn eval(&self, theta: f64) -> f64 {
        match self {
            MeshStiffness::Cosine { kappa, phase } => 1.0 + kappa * (theta + phase).cos(),
            MeshStiffness::Fourier { harmonics } => {
                let mut k = 1.0;
                for h in harmonics {
                    k += h.amplitude * (h.order as f64 * theta + h.phase).cos();
                }
                k
            }
            MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                phase,
            } => {
                let (kd, ks) = rect_levels(*contact_ratio, *stiffness_ratio);
                let half = PI * (contact_ratio - 1.0);
                let s = (theta + phase).rem_euclid(2.0 * PI);
                if s < half || s >= 2.0 * PI - half {
                    kd
                } else {
                    ks
                }
            }
        }
    }

    /// Fourier harmonics of k − 1. Exact for the cosine and Fourier shapes; for the
    /// rectangular wave the first `n` harmonics of its (infinite) series,
    /// κ_j = 2 (k_d − k_s) sin(jπ(ε_α − 1)) / (jπ), φ_j = jφ (negative amplitudes folded
    /// into the phase).
    pub fn harmonics(&self, n: usize) -> Vec<Harmonic> {
        match self {
            MeshStiffness::Cosine { kappa, phase } => {
                if *kappa == 0.0 {
                    vec![]
                } else {
                    vec![Harmonic {
                        order: 1,
                        amplitude: *kappa,
                        phase: *phase,
                    }]
                }
            }
            MeshStiffness::Fourier { harmonics } => harmonics.clone(),
            MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                phase,
            } => {
                let (kd, ks) = rect_levels(*contact_ratio, *stiffness_ratio);
                (1..=n)
                    .filter_map(|j| {
                        let jf = j as f64;
                        let a =
                            2.0 * (kd - ks) * (jf * PI * (contact_ratio - 1.0)).sin() / (jf * PI);
                        if a == 0.0 {
                            return None;
                        }
                        let (amplitude, extra) = if a < 0.0 { (-a, PI) } else { (a, 0.0) };
                        Some(Harmonic {
                            order: j as u32,
                            amplitude,
                            phase: jf * phase + extra,
                        })
                    })
                    .collect()
            }
        }
    }

    /// The exact piecewise-constant description, for the rectangular wave only.
    pub fn pieces(&self) -> Option<Pieces> {
        let MeshStiffness::Rectangular {
            contact_ratio,
            stiffness_ratio,
            phase,
        } = self
        else {
            return None;
        };
        let (kd, _) = rect_levels(*contact_ratio, *stiffness_ratio);
        let two_pi = 2.0 * PI;
        let half = PI * (contact_ratio - 1.0);
        if half >= PI {
            return Some(Pieces {
                breaks: vec![0.0, two_pi],
                values: vec![kd],
            });
        }
        // Double contact on (−φ − half, −φ + half) mod 2π.
        let a = (-phase - half).rem_euclid(two_pi);
        let b = (-phase + half).rem_euclid(two_pi);
        let mut breaks = vec![0.0];
        let mut values = Vec::new();
        let mut pts = vec![a, b];
        pts.sort_by(|x, y| x.total_cmp(y));
        for p in pts {
            if p > 0.0 && p < two_pi {
                breaks.push(p);
            }
        }
        breaks.push(two_pi);
        breaks.dedup();
        for w in breaks.windows(2) {
            values.push(self.eval(0.5 * (w[0] + w[1])));
        }
        Some(Pieces { breaks, values })
    }

    /// Whether k(θ) is even in θ (all phases 0 or π), which allows the half-period
    /// symmetry of the monodromy.
    pub fn is_even(&self) -> bool {
        let even =
            |p: f64| (p.rem_euclid(PI)).abs() < 1e-15 || (PI - p.rem_euclid(PI)).abs() < 1e-15;
        match self {
            MeshStiffness::Cosine { kappa, phase } => *kappa == 0.0 || even(*phase),
            MeshStiffness::Fourier { harmonics } => harmonics
                .iter()
                .all(|h| h.amplitude == 0.0 || even(h.phase)),
            MeshStiffness::Rectangular { phase, .. } => even(*phase),
        }
    }

    /// Amplitude of the first harmonic (κ of the cosine model): the headline number for
    /// stability charts.
    pub fn kappa1(&self) -> f64 {
        self.harmonics(1)
            .iter()
            .find(|h| h.order == 1)
            .map_or(0.0, |h| h.amplitude)
    }

    /// Lower and upper bounds of k over a period (exact for cosine and rectangular, a safe
    /// bound 1 ± Σ|κ_j| for a Fourier series).
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            MeshStiffness::Cosine { kappa, .. } => (1.0 - kappa, 1.0 + kappa),
            MeshStiffness::Fourier { harmonics } => {
                let s: f64 = harmonics.iter().map(|h| h.amplitude.abs()).sum();
                (1.0 - s, 1.0 + s)
            }
            MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                ..
            } => {
                let (kd, ks) = rect_levels(*contact_ratio, *stiffness_ratio);
                (ks.min(kd), kd.max(ks))
            }
        }
    }
}

/// (k_d, k_s) of the rectangular wave with mean 1.
pub fn rect_levels(contact_ratio: f64, stiffness_ratio: f64) -> (f64, f64) {
    let kd = 1.0 / ((contact_ratio - 1.0) + stiffness_ratio * (2.0 - contact_ratio));
    (kd, stiffness_ratio * kd)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean_numeric(k: &MeshStiffness) -> f64 {
        let n = 200_000;
        (0..n)
            .map(|i| k.eval(2.0 * PI * (i as f64 + 0.5) / n as f64))
            .sum::<f64>()
            / n as f64
    }

    #[test]
    fn rectangular_mean_is_one_and_levels_ratio() {
        // Tolerance: midpoint quadrature of a step function with 2e5 points; error ≤ 2 jumps × Δθ.
        let k = MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.6,
            phase: 0.3,
        };
        assert!((mean_numeric(&k) - 1.0).abs() < 1e-4);
        let (kd, ks) = rect_levels(1.6, 0.6);
        assert!((ks / kd - 0.6).abs() < 1e-15);
    }

    #[test]
    fn rectangular_fourier_series_converges_to_wave() {
        // The partial Fourier sum converges in L2 like 1/sqrt(n); compare the L2 error with
        // 400 and 1600 harmonics: it must fall by about 2 (we require > 1.7).
        let k = MeshStiffness::Rectangular {
            contact_ratio: 1.4,
            stiffness_ratio: 0.7,
            phase: 0.0,
        };
        let l2 = |n: usize| {
            let hs = k.harmonics(n);
            let m = 4000;
            let mut s = 0.0;
            for i in 0..m {
                let th = 2.0 * PI * (i as f64 + 0.5) / m as f64;
                let approx = 1.0
                    + hs.iter()
                        .map(|h| h.amplitude * (h.order as f64 * th + h.phase).cos())
                        .sum::<f64>();
                s += (approx - k.eval(th)).powi(2);
            }
            (s / m as f64).sqrt()
        };
        let (e1, e2) = (l2(100), l2(400));
        assert!(e1 / e2 > 1.7, "{e1} {e2}");
    }

    #[test]
    fn pieces_match_eval() {
        let k = MeshStiffness::Rectangular {
            contact_ratio: 1.55,
            stiffness_ratio: 0.5,
            phase: 1.0,
        };
        let p = k.pieces().unwrap();
        assert_eq!(p.breaks.len(), p.values.len() + 1);
        let total: f64 = p
            .breaks
            .windows(2)
            .zip(&p.values)
            .map(|(w, v)| (w[1] - w[0]) * v)
            .sum();
        assert!((total / (2.0 * PI) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn validation_names_field() {
        let e = MeshStiffness::Rectangular {
            contact_ratio: 2.5,
            stiffness_ratio: 0.5,
            phase: 0.0,
        }
        .validate("model.stiffness")
        .unwrap_err();
        assert!(e.to_string().contains("model.stiffness.contact_ratio"));
        assert!(e.to_string().contains("(1, 2]"));
        let e = MeshStiffness::Cosine {
            kappa: f64::NAN,
            phase: 0.0,
        }
        .validate("s")
        .unwrap_err();
        assert!(e.to_string().contains("s.kappa"));
    }

    #[test]
    fn evenness() {
        assert!(
            MeshStiffness::Cosine {
                kappa: 0.1,
                phase: 0.0
            }
            .is_even()
        );
        assert!(
            !MeshStiffness::Cosine {
                kappa: 0.1,
                phase: 0.5
            }
            .is_even()
        );
    }
}
