//! Floquet results, the closed-form 2×2 multipliers, the boundary functions, and the verdict
//! logic shared by every caller (one source of truth for stability).

use crate::dense;
use crate::error::FloquetError;
use crate::options::FloquetOptions;
pub use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Stability verdict: a claim about ρ = max |μ| backed by its error estimate δρ
/// ([`FloquetResult::spectral_radius_error`], rule in [`rho_bounds_2x2`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Every multiplier inside the unit circle even at the error estimate: ρ + δρ < 1
    /// (asymptotic stability: every free-vibration component decays).
    Stable,
    /// ρ within its error estimate of 1 (|ρ − 1| ≤ δρ): the computation cannot tell decay
    /// from growth. The undamped constant-stiffness oscillator (ρ = 1 exactly) and every
    /// bounded point of an undamped (ζ = 0) map are marginal: neutrally stable.
    Marginal,
    /// A multiplier outside the unit circle even at the error estimate: ρ − δρ > 1.
    Unstable,
}

/// Relative rounding floor of a computed monodromy entry (a few hundred operations of
/// unit roundoff): the accuracy never claimed better than this.
pub const ROUNDING_FLOOR: f64 = 64.0 * f64::EPSILON;

/// Liouville residuals at or below this are rounding and never fail a result (so that a
/// tolerance near [`crate::MIN_TOLERANCE`] is not failed by the last bits of an exp).
pub const RESIDUAL_FLOOR: f64 = 1e-12;

/// Relative accuracy ε of the entries of a computed 2×2 monodromy: the largest of the
/// integrator's own target (`tolerance`, relative to ρ), the measured Liouville residual
/// divided by its rounding amplification `det_condition` (≥ 1; the entry error that
/// explains the residual) and [`ROUNDING_FLOOR`].
#[inline]
pub fn entry_accuracy(tolerance: f64, liouville_residual: f64, det_condition: f64) -> f64 {
    tolerance
        .max(liouville_residual / det_condition.max(1.0))
        .max(ROUNDING_FLOOR)
}

/// The accuracy check every result must pass before it is a verdict: the Liouville
/// residual within max(tolerance, [`RESIDUAL_FLOOR`]) × `det_condition` (NaN fails).
#[inline]
pub fn residual_ok(tolerance: f64, liouville_residual: f64, det_condition: f64) -> bool {
    liouville_residual <= tolerance.max(RESIDUAL_FLOOR) * det_condition.max(1.0)
}

/// Bounds (ρ_lo, ρ_hi) of the spectral radius of a 2×2 monodromy whose trace and
/// determinant carry relative errors ε (see [`entry_accuracy`]):
///
/// - perturbations |δtr| ≤ 2ερ̂ and |δdet| ≤ 2ερ̂², ρ̂ = max(|tr|/2, √|det|) (each a sum of
///   two products of entries of size ≤ ρ̂, each entry wrong by ε relative to ρ̂);
/// - real pair (disc = tr² − 4 det ≥ 0): ρ = (|tr| + √disc)/2, increasing in |tr| and
///   decreasing in det, so the extremes sit at the corners of the box;
/// - complex pair (disc < 0): ρ = √det exactly, so only δdet matters (|μ|² = det: the
///   Liouville residual bounds |μ| directly);
/// - a box that straddles disc = 0 (a double multiplier, e.g. the undamped κ = 0
///   oscillator at Ω = 2/n) takes the worst of both: there ρ is √ε-sensitive to the trace.
///
/// Verdict: stable iff ρ_hi < 1, unstable iff ρ_lo > 1, marginal otherwise.
pub fn rho_bounds_2x2(trace: f64, det: f64, eps: f64) -> (f64, f64) {
    let t = trace.abs();
    let scale = (0.5 * t).max(det.abs().sqrt());
    let dt = 2.0 * eps * scale;
    let dd = 2.0 * eps * scale * scale;
    let disc_hi = (t + dt) * (t + dt) - 4.0 * (det - dd);
    let t_lo = (t - dt).max(0.0);
    let disc_lo = t_lo * t_lo - 4.0 * (det + dd);
    let mut hi: f64 = 0.0;
    if disc_hi >= 0.0 {
        hi = hi.max(0.5 * (t + dt + disc_hi.sqrt()));
    }
    if disc_lo < 0.0 {
        hi = hi.max((det + dd).max(0.0).sqrt());
    }
    // Lower bound: the real corner when the whole box is real; otherwise √(det − δdet),
    // which also bounds the real part of a straddling box from below (there |tr'| ≥ 2√det').
    let lo = if disc_lo >= 0.0 {
        0.5 * (t_lo + disc_lo.sqrt())
    } else {
        (det - dd).max(0.0).sqrt()
    };
    (lo, hi)
}

/// Verdict from the bounds of [`rho_bounds_2x2`]; NaN bounds are never stable.
#[inline]
pub fn verdict_from_bounds(lo: f64, hi: f64) -> Verdict {
    if hi < 1.0 {
        Verdict::Stable
    } else if lo > 1.0 {
        Verdict::Unstable
    } else {
        Verdict::Marginal
    }
}

/// The per-point verdict of a 2×2 monodromy (tr, det) with entry accuracy ε: the kernel
/// that [`crate::analyze`], the map raster and the map shards share.
#[inline]
pub fn verdict_2x2(trace: f64, det: f64, eps: f64) -> Verdict {
    let (lo, hi) = rho_bounds_2x2(trace, det, eps);
    verdict_from_bounds(lo, hi)
}

/// How stability is lost (the dominant multiplier of an unstable point). Results hold it as
/// `Option<Instability>`: `Some` exactly when the verdict is `Unstable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Instability {
    /// Real multiplier through −1: a period-2T parametric resonance (odd tongues n = 1, 3, …).
    Flip,
    /// Real multiplier through +1: a period-T parametric resonance (even tongues n = 2, 4, …).
    Divergence,
    /// A complex pair leaves the unit circle (N-DOF only; impossible for 1 DOF with ζ ≥ 0).
    ComplexPair,
}

/// Serde of an `Option<Instability>` field as one string: the instability's name, or
/// `"none"` for a point that is not unstable (the JSON of every result that carries it).
pub mod instability_field {
    use super::Instability;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// `Some(i)` as `i`'s name, `None` as `"none"`.
    pub fn serialize<S: Serializer>(v: &Option<Instability>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(i) => i.serialize(s),
            None => s.serialize_str("none"),
        }
    }

    /// The inverse of [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Instability>, D::Error> {
        #[derive(Deserialize)]
        #[serde(rename_all = "snake_case")]
        enum Name {
            None,
            Flip,
            Divergence,
            ComplexPair,
        }
        Ok(match Name::deserialize(d)? {
            Name::None => None,
            Name::Flip => Some(Instability::Flip),
            Name::Divergence => Some(Instability::Divergence),
            Name::ComplexPair => Some(Instability::ComplexPair),
        })
    }
}

/// The result of a Floquet analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloquetResult {
    /// Floquet multipliers μ (serialized as [re, im]), descending modulus (a complex pair:
    /// +im first).
    pub multipliers: Vec<Complex64>,
    /// Floquet exponents λ = ln μ / T (serialized as [re, im]; principal branch of the
    /// logarithm), in the order of `multipliers`.
    pub exponents: Vec<Complex64>,
    /// Spectral radius ρ = max |μ|.
    pub spectral_radius: f64,
    /// Stability margin 1 − ρ (> 0 stable).
    pub margin: f64,
    /// Monodromy Φ(T), row-major rows, period starting at τ = 0, for the state (x, x').
    pub monodromy: Vec<Vec<f64>>,
    /// tr Φ(T).
    pub trace: f64,
    /// det Φ(T).
    pub det: f64,
    /// Liouville residual, an accuracy estimate: |det Φ / e^{∫tr A} − 1|. With the
    /// half-period symmetry (det Φ(T) = e^{−2ζT} by construction) it is measured on the
    /// integrated half period: |det Φ_y(T/2) − 1| for the Hill equation.
    pub liouville_residual: f64,
    /// Rounding amplification of the residual, (|Φ₁₁Φ₂₂| + |Φ₁₂Φ₂₁|) / (Liouville's det)
    /// of the matrix it is measured on (1 for N ≠ 2): entries accurate to ε relative to their
    /// size give a residual up to ≈ 2ε × this. A result is accurate when
    /// `liouville_residual` ≤ max(tolerance, `RESIDUAL_FLOOR`) × `det_condition`.
    pub det_condition: f64,
    /// Error estimate δρ of `spectral_radius`: max(ρ_hi − ρ, ρ − ρ_lo) of
    /// [`rho_bounds_2x2`] (N = 2), ερ for N > 2, with ε from [`entry_accuracy`].
    pub spectral_radius_error: f64,
    /// Verdict: stable (ρ + δρ < 1), marginal (|ρ − 1| ≤ δρ) or unstable (ρ − δρ > 1).
    pub verdict: Verdict,
    /// How stability is lost: `Some` exactly when the verdict is `Unstable` (serialized as
    /// `"flip"`, `"divergence"`, `"complex_pair"`, or `"none"` for no instability).
    #[serde(with = "instability_field")]
    pub instability: Option<Instability>,
    /// Period T = 2π/Ω.
    pub period: f64,
    /// Integration steps used (Taylor steps, constant pieces, or RK4 steps; 0 when the
    /// monodromy was supplied by the caller).
    pub steps: usize,
    /// Options used.
    pub options: FloquetOptions,
}

/// Boundary functions (g₊, g₋) = (tr − (1 + det), tr + (1 + det)) of a 2×2 monodromy:
/// g₊ = 0 ↔ μ = +1, g₋ = 0 ↔ μ = −1; stable ⇔ g₊ < 0 < g₋ (i.e. |tr| < 1 + det).
/// Smooth in the parameters, unlike ρ (docs/theory.md §2).
#[inline]
pub fn boundary_functions(trace: f64, det: f64) -> (f64, f64) {
    let s = 1.0 + det;
    (trace - s, trace + s)
}

/// The two roots of μ² − tr μ + det = 0, descending modulus, without
/// cancellation: the larger real root by the stable quadratic formula
/// μ₁ = (tr + sign(tr) sqrt(tr² − 4 det)) / 2, the smaller μ₂ = det / μ₁; a complex pair as
/// tr/2 ± i sqrt(4 det − tr²)/2 (+im first).
#[inline]
pub fn multipliers_2x2(trace: f64, det: f64) -> [Complex64; 2] {
    let disc = trace * trace - 4.0 * det;
    if disc >= 0.0 {
        let big = 0.5 * (trace + trace.signum() * disc.sqrt());
        let small = if big == 0.0 { 0.0 } else { det / big };
        if small.abs() > big.abs() {
            [Complex64::new(small, 0.0), Complex64::new(big, 0.0)]
        } else {
            [Complex64::new(big, 0.0), Complex64::new(small, 0.0)]
        }
    } else {
        let im = 0.5 * (-disc).sqrt();
        [
            Complex64::new(0.5 * trace, im),
            Complex64::new(0.5 * trace, -im),
        ]
    }
}

/// Stability of a 2×2 monodromy by the bare criterion |tr Φ| < 1 + det Φ, without error
/// estimate (the sign test of the boundary functions; verdicts use [`verdict_2x2`]).
#[inline]
pub fn is_stable_2x2(trace: f64, det: f64) -> bool {
    let (gp, gm) = boundary_functions(trace, det);
    gp < 0.0 && gm > 0.0
}

/// Instability type from the dominant multiplier (sorted first) when unstable.
fn classify(mults: &[Complex64], verdict: Verdict, tolerance: f64) -> Option<Instability> {
    if verdict != Verdict::Unstable {
        return None;
    }
    let m = mults[0];
    Some(if m.im.abs() > tolerance.sqrt() * m.norm() {
        Instability::ComplexPair
    } else if m.re < 0.0 {
        Instability::Flip
    } else {
        Instability::Divergence
    })
}

/// Exponent ln μ / T, with ln|μ| supplied (so callers can add an exact shift).
#[inline]
fn exponent(ln_abs: f64, mu: Complex64, period: f64) -> Complex64 {
    Complex64::new(ln_abs / period, mu.arg() / period)
}

/// Assemble the result of a 2×2 monodromy whose multipliers are those of a scaled matrix:
/// μ = e^{−shift·T} μ_y, with tr Φ_y = e^L `tr_y` (L = `log_scale`, the factor taken out of
/// a hyperbolic Hill product) and det Φ_y = `det_y` (exponents are computed in log space,
/// so neither e^{−ζT} underflow nor e^{2L} overflow can hurt them).
#[allow(clippy::too_many_arguments)]
pub(crate) fn result_2x2(
    phi: [[f64; 2]; 2],
    tr_y: f64,
    det_y: f64,
    log_scale: f64,
    shift: f64,
    period: f64,
    liouville_residual: f64,
    det_condition: f64,
    steps: usize,
    options: FloquetOptions,
) -> FloquetResult {
    let damping = (-shift * period).exp();
    // μ = e^{L − shift·T} μ̃, μ̃ the multipliers of (tr_y, det_y e^{−2L}).
    let scale = (log_scale - shift * period).exp();
    let trace = scale * tr_y;
    let det = damping * damping * det_y;
    let my = multipliers_2x2(tr_y, det_y * (-2.0 * log_scale).exp());
    let multipliers: Vec<Complex64> = my.iter().map(|&m| m * scale).collect();
    let exponents = my
        .iter()
        .enumerate()
        .map(|(i, &m)| {
            // ln|μ_y|: ln|μ̃| + L, or, for the small real multiplier when det_y e^{−2L}
            // underflowed, ln|det_y| − ln|μ_y,big| (μ_small μ_big = det_y).
            let ln_abs = if m.norm() >= f64::MIN_POSITIVE {
                m.norm().ln() + log_scale
            } else {
                let big = my[1 - i];
                det_y.abs().ln() - (big.norm().ln() + log_scale)
            };
            let arg_of = if m.norm() >= f64::MIN_POSITIVE {
                m
            } else {
                my[1 - i]
            };
            let mut e = exponent(ln_abs, arg_of, period);
            e.re -= shift;
            e
        })
        .collect();
    let spectral_radius = multipliers[0].norm();
    let (lo, hi) = rho_bounds_2x2(
        trace,
        det,
        entry_accuracy(options.tolerance, liouville_residual, det_condition),
    );
    let verdict = verdict_from_bounds(lo, hi);
    let instability = classify(&multipliers, verdict, options.tolerance);
    FloquetResult {
        multipliers,
        exponents,
        spectral_radius,
        margin: 1.0 - spectral_radius,
        monodromy: phi.iter().map(|r| r.to_vec()).collect(),
        trace,
        det,
        liouville_residual,
        det_condition,
        spectral_radius_error: (hi - spectral_radius).max(spectral_radius - lo),
        verdict,
        instability,
        period,
        steps,
        options,
    }
}

/// Verdict, multipliers, exponents and Liouville residual of a monodromy supplied by the
/// caller (any dimension N ≥ 1): the one source of truth for stability verdicts across
/// crates (e.g. the variational equation of a harmonic-balance orbit with backlash).
///
/// `phi` is row-major (N rows of N), `period` is T, `trace_integral` is ∫₀ᵀ tr A dτ
/// (−2ζT for the gear mesh), so that the Liouville residual is |det Φ / e^{∫tr A} − 1|.
/// N = 2 uses the closed form and the criterion |tr Φ| < 1 + det Φ; N > 2 uses faer's
/// eigenvalues and ρ < 1. `steps` of the result is 0.
pub fn analyze_monodromy(
    phi: &[Vec<f64>],
    period: f64,
    trace_integral: f64,
    opts: &FloquetOptions,
) -> Result<FloquetResult, FloquetError> {
    opts.validate()?;
    let n = phi.len();
    if n == 0 {
        return Err(FloquetError::Monodromy("empty matrix".into()));
    }
    if let Some((i, r)) = phi.iter().enumerate().find(|(_, r)| r.len() != n) {
        return Err(FloquetError::Monodromy(format!(
            "row {i} has {} entries, expected {n} (a square matrix)",
            r.len()
        )));
    }
    if phi.iter().flatten().any(|v| !v.is_finite()) {
        return Err(FloquetError::Monodromy("non-finite entry".into()));
    }
    if !(period.is_finite() && period > 0.0) {
        return Err(FloquetError::InvalidOption {
            field: "period",
            value: format!("{period}"),
            allowed: "finite and > 0",
        });
    }
    if !trace_integral.is_finite() {
        return Err(FloquetError::InvalidOption {
            field: "trace_integral",
            value: format!("{trace_integral}"),
            allowed: "finite",
        });
    }
    let liouville = |det: f64| (det / trace_integral.exp() - 1.0).abs();
    if n == 2 {
        let m = [[phi[0][0], phi[0][1]], [phi[1][0], phi[1][1]]];
        let tr = m[0][0] + m[1][1];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let cond = ((m[0][0] * m[1][1]).abs() + (m[0][1] * m[1][0]).abs()) / trace_integral.exp();
        return Ok(result_2x2(
            m,
            tr,
            det,
            0.0,
            0.0,
            period,
            liouville(det),
            cond,
            0,
            *opts,
        ));
    }
    let mut mults = if n == 1 {
        vec![Complex64::new(phi[0][0], 0.0)]
    } else {
        dense::eigenvalues(phi).map_err(|message| FloquetError::Eigen { n, message })?
    };
    // Descending modulus; ties broken by the imaginary part (descending) for determinism.
    mults.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
    // det Φ = Π μ (the imaginary part cancels for a real matrix).
    let det: Complex64 = mults.iter().product();
    let trace: f64 = (0..n).map(|i| phi[i][i]).sum();
    let spectral_radius = mults[0].norm();
    let residual = liouville(det.re);
    let err = spectral_radius * entry_accuracy(opts.tolerance, residual, 1.0);
    let verdict = verdict_from_bounds(spectral_radius - err, spectral_radius + err);
    Ok(FloquetResult {
        exponents: mults
            .iter()
            .map(|&m| exponent(m.norm().ln(), m, period))
            .collect(),
        instability: classify(&mults, verdict, opts.tolerance),
        multipliers: mults,
        spectral_radius,
        margin: 1.0 - spectral_radius,
        monodromy: phi.to_vec(),
        trace,
        det: det.re,
        liouville_residual: residual,
        det_condition: 1.0,
        spectral_radius_error: err,
        verdict,
        period,
        steps: 0,
        options: *opts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_roots_are_cancellation_free() {
        // tr = 1e8, det = 1: roots 1e8 and 1e-8; the naive formula loses the small one
        // entirely. Relative tolerance 1e-15 (a few ulps).
        let m = multipliers_2x2(1e8, 1.0);
        assert!((m[0].re - 1e8).abs() / 1e8 < 1e-15);
        assert!((m[1].re - 1e-8).abs() / 1e-8 < 1e-15);
        let c = multipliers_2x2(0.0, 0.25);
        assert_eq!(c, [Complex64::new(0.0, 0.5), Complex64::new(0.0, -0.5)]);
        let neg = multipliers_2x2(-3.0, 2.0);
        assert_eq!(neg, [Complex64::new(-2.0, 0.0), Complex64::new(-1.0, 0.0)]);
    }

    #[test]
    fn boundary_functions_signs() {
        assert_eq!(boundary_functions(2.0, 1.0), (0.0, 4.0));
        assert!(is_stable_2x2(0.0, 0.5));
        assert!(!is_stable_2x2(-1.6, 0.5));
    }

    #[test]
    fn analyze_monodromy_rejects_bad_input_and_classifies() {
        let o = FloquetOptions::default();
        assert!(analyze_monodromy(&[], 1.0, 0.0, &o).is_err());
        assert!(analyze_monodromy(&[vec![1.0, 0.0], vec![0.0]], 1.0, 0.0, &o).is_err());
        assert!(analyze_monodromy(&[vec![f64::NAN]], 1.0, 0.0, &o).is_err());
        // Block diagonal 3×3 with a flip multiplier −1.5 dominant.
        let phi = vec![
            vec![-0.5, 0.0, 0.0],
            vec![0.0, -1.5, 0.0],
            vec![0.0, 0.0, 0.2],
        ];
        let r = analyze_monodromy(&phi, 2.0, (0.5f64 * 1.5 * 0.2).ln(), &o).unwrap();
        assert_eq!(r.instability, Some(Instability::Flip));
        // The JSON field keeps its string form, "none" included, and reads back.
        let j = serde_json::to_value(&r).unwrap();
        assert_eq!(j["instability"], "flip");
        let s = analyze_monodromy(&[vec![0.5]], 1.0, 0.5f64.ln(), &o).unwrap();
        let js = serde_json::to_string(&s).unwrap();
        assert!(js.contains("\"instability\":\"none\""), "{js}");
        let back: FloquetResult = serde_json::from_str(&js).unwrap();
        assert_eq!(back.instability, None);
        assert!((r.spectral_radius - 1.5).abs() < 1e-14);
        assert!(r.liouville_residual < 1e-14);
    }
}
