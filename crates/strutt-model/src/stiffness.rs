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
    /// A tabulated shape: `values[i]` = k(θ_i), θ_i = 2π i / N on one mesh period (mean 1),
    /// evaluated by periodic linear interpolation (see [`TabulatedShape`]).
    Tabulated(TabulatedShape),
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
    /// The shape's `kind` as the case file writes it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            MeshStiffness::Cosine { .. } => "cosine",
            MeshStiffness::Fourier { .. } => "fourier",
            MeshStiffness::Rectangular { .. } => "rectangular",
            MeshStiffness::Tabulated(_) => "tabulated",
        }
    }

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
            MeshStiffness::Tabulated(t) => t.validate(field)?,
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
            MeshStiffness::Tabulated(t) => t.eval(theta),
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
            MeshStiffness::Tabulated(t) => t.harmonics(n),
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
            MeshStiffness::Tabulated(t) => t.is_even(),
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
            MeshStiffness::Tabulated(t) => t.bounds(),
        }
    }

    /// The tabulated shape of the samples `raw` (any positive scale: k(θ_i) in N/m, say),
    /// normalised to mean 1; validated with `field` as the key path.
    pub fn tabulated(raw: &[f64], field: &str) -> Result<Self, ModelError> {
        let t = TabulatedShape::normalised(raw, field)?;
        Ok(MeshStiffness::Tabulated(t))
    }
}

/// Fewest samples of a tabulated shape.
pub const TABULATED_MIN_SAMPLES: usize = 4;
/// Most samples of a tabulated shape (its Fourier coefficients cost O(N²) once).
pub const TABULATED_MAX_SAMPLES: usize = 8192;
/// Tolerance on the mean of a tabulated shape (it is normalised to 1 by construction; a
/// table read back from a file carries its printed digits).
pub const TABULATED_MEAN_TOL: f64 = 1e-9;
/// Harmonics of a tabulated shape below this amplitude are rounding of a mean-1 table and
/// are left out (a constant table then has none).
pub const TABULATED_NEGLIGIBLE: f64 = 1e-14;

/// k(θ) tabulated at θ_i = 2π i / N, i = 0..N (one mesh period, mean 1):
///
/// ```text
/// k(θ) = (1 − f) v_i + f v_{i+1 mod N},   u = N θ / 2π mod N,  i = ⌊u⌋,  f = u − i
/// c_j  = (1/N) Σ_i v_i e^{−i j θ_i} · sinc²(π j / N)      (sinc x = sin x / x)
/// k(θ) = 1 + Σ_{j≥1} κ_j cos(jθ + φ_j),   κ_j = 2|c_j|,  φ_j = arg c_j
/// ```
///
/// The c_j are the exact Fourier coefficients of the piecewise-linear interpolant (the DFT
/// of the samples times the transform of the hat function), so [`MeshStiffness::eval`] and
/// [`MeshStiffness::harmonics`] describe the same function; the first ⌊N/2⌋ harmonics are
/// computed once and kept (`harmonics(n)` returns at least those, more if n asks).
/// Serialised as `{ kind = "tabulated", values = [...] }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "TabulatedValues", into = "TabulatedValues")]
pub struct TabulatedShape {
    values: Vec<f64>,
    harmonics: Vec<Harmonic>,
}

/// The serialised form of [`TabulatedShape`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TabulatedValues {
    /// k(θ_i), mean 1.
    values: Vec<f64>,
}

impl From<TabulatedValues> for TabulatedShape {
    fn from(v: TabulatedValues) -> Self {
        TabulatedShape::new(v.values)
    }
}

impl From<TabulatedShape> for TabulatedValues {
    fn from(t: TabulatedShape) -> Self {
        TabulatedValues { values: t.values }
    }
}

impl TabulatedShape {
    /// The shape of `values` as given (not normalised; [`TabulatedShape::validate`] checks
    /// the mean).
    pub fn new(values: Vec<f64>) -> Self {
        let n = values.len();
        let harmonics = if (TABULATED_MIN_SAMPLES..=TABULATED_MAX_SAMPLES).contains(&n)
            && values.iter().all(|v| v.is_finite())
        {
            interpolant_harmonics(&values, n / 2)
        } else {
            vec![]
        };
        TabulatedShape { values, harmonics }
    }

    /// `raw / mean(raw)`, validated (`field` names the key).
    pub fn normalised(raw: &[f64], field: &str) -> Result<Self, ModelError> {
        let f = format!("{field}.values");
        for (i, v) in raw.iter().enumerate() {
            check::non_negative(&format!("{f}[{i}]"), *v)?;
        }
        let mean = raw.iter().sum::<f64>() / raw.len().max(1) as f64;
        if mean.is_nan() || mean <= 0.0 {
            return Err(ModelError::range(f, mean, "samples with a positive mean"));
        }
        let t = TabulatedShape::new(raw.iter().map(|v| v / mean).collect());
        t.validate(field)?;
        Ok(t)
    }

    /// The samples v_i = k(2π i / N).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Validate: N in [4, 8192], every sample finite and ≥ 0, mean 1 (±1e-9).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        let f = format!("{field}.values");
        let n = self.values.len();
        if !(TABULATED_MIN_SAMPLES..=TABULATED_MAX_SAMPLES).contains(&n) {
            return Err(ModelError::range(
                format!("{f} (number of samples)"),
                n as f64,
                format!("an integer in [{TABULATED_MIN_SAMPLES}, {TABULATED_MAX_SAMPLES}]"),
            ));
        }
        for (i, v) in self.values.iter().enumerate() {
            check::non_negative(&format!("{f}[{i}]"), *v)?;
        }
        let mean = self.values.iter().sum::<f64>() / n as f64;
        if (mean - 1.0).abs() > TABULATED_MEAN_TOL {
            return Err(ModelError::range(
                format!("{f} (mean)"),
                mean,
                "1 within 1e-9 (the shape is k(θ)/k_m)",
            ));
        }
        Ok(())
    }

    /// k(θ) by periodic linear interpolation.
    #[inline]
    pub fn eval(&self, theta: f64) -> f64 {
        let n = self.values.len();
        let u = (theta.rem_euclid(2.0 * PI) / (2.0 * PI) * n as f64).min(n as f64);
        let i = (u.floor() as usize).min(n - 1);
        let f = u - i as f64;
        (1.0 - f) * self.values[i] + f * self.values[(i + 1) % n]
    }

    /// The harmonics of orders 1..=max(n, ⌊N/2⌋) above rounding (exact Fourier coefficients of
    /// the interpolant).
    pub fn harmonics(&self, n: usize) -> Vec<Harmonic> {
        if n <= self.values.len() / 2 {
            self.harmonics.clone()
        } else {
            interpolant_harmonics(&self.values, n)
        }
    }

    /// The first ⌊N/2⌋ harmonics, borrowed.
    pub fn cached_harmonics(&self) -> &[Harmonic] {
        &self.harmonics
    }

    /// Exact extremes of the interpolant (its sample extremes).
    pub fn bounds(&self) -> (f64, f64) {
        self.values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    }

    /// Whether k(−θ) = k(θ): v_i = v_{N−i} for every i.
    pub fn is_even(&self) -> bool {
        let n = self.values.len();
        (0..n).all(|i| self.values[i] == self.values[(n - i) % n])
    }
}

/// κ_j, φ_j for j = 1..=n of the periodic linear interpolant of `v` (see [`TabulatedShape`]).
fn interpolant_harmonics(v: &[f64], n: usize) -> Vec<Harmonic> {
    let len = v.len();
    let nf = len as f64;
    (1..=n)
        .filter_map(|j| {
            // X_j = Σ v_i e^{−i j θ_i}; the index j θ_i is reduced mod N for accuracy.
            let (mut re, mut im) = (0.0, 0.0);
            for (i, &x) in v.iter().enumerate() {
                let a = 2.0 * PI * ((i * j) % len) as f64 / nf;
                re += x * a.cos();
                im -= x * a.sin();
            }
            let x = PI * j as f64 / nf;
            let hat = (x.sin() / x).powi(2);
            let (cr, ci) = (re / nf * hat, im / nf * hat);
            let amplitude = 2.0 * cr.hypot(ci);
            (amplitude >= TABULATED_NEGLIGIBLE).then(|| Harmonic {
                order: j as u32,
                amplitude,
                phase: ci.atan2(cr),
            })
        })
        .collect()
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

    /// Samples of 1 + a cos(θ + φ): the interpolant's first harmonic is a · sinc²(π/N) at phase
    /// φ exactly (the DFT of a sampled cosine is exact; the hat function's transform is
    /// sinc²), and its higher orders are the aliases N ± 1, 2N ± 1, … only (none below N/2).
    #[test]
    fn tabulated_cosine_has_the_hat_filtered_first_harmonic() {
        let (a, phi, n) = (0.2, 0.7, 64usize);
        let raw: Vec<f64> = (0..n)
            .map(|i| 1.0 + a * (2.0 * PI * i as f64 / n as f64 + phi).cos())
            .collect();
        let k = MeshStiffness::tabulated(&raw, "s").unwrap();
        let h = k.harmonics(0);
        let x = PI / n as f64;
        assert_eq!(h.len(), 1, "{h:?}");
        assert_eq!(h[0].order, 1);
        assert!((h[0].amplitude - a * (x.sin() / x).powi(2)).abs() < 1e-14);
        assert!((h[0].phase - phi).abs() < 1e-13);
        // Asking beyond N/2 continues the interpolant's series: order N − 1 is the alias.
        let more = k.harmonics(n);
        let alias = more.iter().find(|h| h.order as usize == n - 1).unwrap();
        let y = PI * (n - 1) as f64 / n as f64;
        assert!((alias.amplitude - a * (y.sin() / y).powi(2)).abs() < 1e-14);
    }

    /// eval and harmonics describe one function: the Fourier coefficients of eval by
    /// midpoint quadrature (M = 512 N points; a piecewise-linear integrand times cos jθ, error
    /// ≲ (2π/M)² · j² · max|k| / 24 ≈ 1.6e-8 j² · 1.3 ≤ 6e-7 for j ≤ 5) agree with the listed
    /// κ_j to 1e-6.
    /// Also: the samples are reproduced at the nodes, the mean is 1, bounds are the sample
    /// extremes, and an even table is even.
    #[test]
    fn tabulated_eval_and_harmonics_agree() {
        let n = 24usize;
        let raw: Vec<f64> = (0..n)
            .map(|i| if i < 9 { 3.0 } else { 2.0 } + 0.1 * (i as f64).sin())
            .collect();
        let k = MeshStiffness::tabulated(&raw, "s").unwrap();
        let MeshStiffness::Tabulated(t) = &k else {
            unreachable!()
        };
        let mean = raw.iter().sum::<f64>() / n as f64;
        for (i, r) in raw.iter().enumerate() {
            assert!((k.eval(2.0 * PI * i as f64 / n as f64) - r / mean).abs() < 1e-14);
        }
        assert!((t.values().iter().sum::<f64>() / n as f64 - 1.0).abs() < 1e-15);
        let m = 512 * n;
        for h in k.harmonics(5).iter().take(5) {
            let (mut c, mut s) = (0.0, 0.0);
            for i in 0..m {
                let th = 2.0 * PI * (i as f64 + 0.5) / m as f64;
                c += k.eval(th) * (h.order as f64 * th).cos();
                s += k.eval(th) * (h.order as f64 * th).sin();
            }
            let (c, s) = (2.0 * c / m as f64, 2.0 * s / m as f64);
            assert!(
                (c - h.amplitude * h.phase.cos()).abs() < 1e-6,
                "cos {h:?} {c} {s}"
            );
            assert!(
                (s + h.amplitude * h.phase.sin()).abs() < 1e-6,
                "sin {h:?} {c} {s}"
            );
        }
        let (lo, hi) = k.bounds();
        assert_eq!(lo, t.values().iter().cloned().fold(f64::INFINITY, f64::min));
        assert_eq!(hi, t.values().iter().cloned().fold(0.0, f64::max));
        assert!(!k.is_even() && k.pieces().is_none());
        let even = MeshStiffness::tabulated(&[2.0, 1.0, 0.5, 1.0], "s").unwrap();
        assert!(even.is_even());
    }

    #[test]
    fn tabulated_round_trips_and_validation_names_fields() {
        let k = MeshStiffness::tabulated(&[1.0, 2.0, 3.0, 2.0], "s").unwrap();
        let text = serde_json::to_string(&k).unwrap();
        assert!(
            text.starts_with(r#"{"kind":"tabulated","values":["#),
            "{text}"
        );
        let back: MeshStiffness = serde_json::from_str(&text).unwrap();
        assert_eq!(back, k);
        let t: MeshStiffness =
            toml::from_str("kind = \"tabulated\"\nvalues = [0.5, 1.5, 1.0, 1.0]").unwrap();
        assert!(t.validate("model.stiffness").is_ok());
        assert!((t.eval(PI / 4.0) - 1.0).abs() < 1e-15);
        assert!(toml::from_str::<MeshStiffness>("kind = \"tabulated\"\nvalue = [1.0]").is_err());
        let e = MeshStiffness::Tabulated(TabulatedShape::new(vec![1.0, 2.0, 1.0, 1.0]))
            .validate("model.stiffness")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model.stiffness.values (mean)") && e.contains("1.25"),
            "{e}"
        );
        let e = MeshStiffness::tabulated(&[1.0, -1.0, 1.0, 1.0], "gear").unwrap_err();
        assert!(e.to_string().contains("gear.values[1]"), "{e}");
        let e = MeshStiffness::tabulated(&[1.0, 1.0], "gear").unwrap_err();
        assert!(e.to_string().contains("[4, 8192]"), "{e}");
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
