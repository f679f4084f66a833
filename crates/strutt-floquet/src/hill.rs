//! The monodromy of the gear mesh x'' + 2ζx' + k(Ωτ)x = 0 by the exact damping shift to the
//! Hill equation, half-period symmetry, Taylor steps and closed-form constant pieces.
//!
//! Damping shift (exact): x = e^{−ζτ} y turns the mesh equation into
//! y'' + (k(τ) − ζ²) y = 0, and (x, x') = e^{−ζτ} M (y, y') with M = [[1, 0], [−ζ, 1]], so
//! Φ_x(T) = e^{−ζT} M Φ_y(T) M⁻¹ (docs/theory.md §2). The Hill problem is conservative
//! (det Φ_y = 1), so its entries are O(1)-scaled even where e^{−ζT} is tiny, and relative
//! accuracy of μ_x = e^{−ζT} μ_y follows from that of μ_y.
//!
//! Half-period symmetry: for even k (phases 0 or π), y(−τ) solves the same equation, hence
//! Φ_y(−τ) = R Φ_y(τ) R with R = diag(1, −1), and with Φ_y(T/2) = [[a, b], [c, d]],
//! D = ad − bc:  Φ_y(T) = R Φ_y(T/2)⁻¹ R Φ_y(T/2) = [[ad + bc, 2bd], [2ac, ad + bc]] / D
//! (Magnus & Winkler, Hill's Equation, 1966, §1.4). Dividing by D makes det Φ_y(T) = 1 by
//! construction; the Liouville residual |D − 1| of the integrated half period is then the
//! reported accuracy estimate.

use crate::options::FloquetOptions;
use crate::segments::{Seg, Stiff};
use crate::taylor::{
    FINAL_ABOVE, I2, M2, RHO_TARGET, TRUNCATION_SHARE, hill_const_scaled, mul, omega_eff,
    propagate_trig, rescale, rescale_above,
};
use strutt_model::{Harmonic, Params};

/// The Hill monodromy and its accuracy estimate. Φ_y(T) = e^L `phi_y` with L =
/// `log_scale` (0 unless the product grew past [`crate::taylor::RESCALE_ABOVE`], as it does
/// on an overdamped mesh, where y'' + (k − ζ²) y = 0 is hyperbolic).
#[derive(Debug, Clone, Copy)]
pub(crate) struct HillOut {
    /// Φ_y(T) / e^L, period from τ = 0.
    pub phi_y: M2,
    /// tr Φ_y(T) / e^L.
    pub tr_y: f64,
    /// L: ln of the factor taken out of `phi_y` and `tr_y`.
    pub log_scale: f64,
    /// det Φ_y(T): exactly 1 (Liouville for the trace-free Hill system); `residual` holds
    /// the computed determinant's deviation.
    pub det_y: f64,
    /// |det of the integrated span − 1| (saturated, see [`liouville_scaled`]).
    pub residual: f64,
    /// |ad| + |bc| of the integrated span's propagator (det 1): the rounding amplification
    /// of `residual` (saturated, see [`liouville_scaled`]).
    pub det_condition: f64,
    /// Taylor steps plus closed-form pieces.
    pub steps: usize,
}

/// Placeholder harmonic for the single-cosine view.
pub(crate) const NO_HARMONIC: Harmonic = Harmonic {
    order: 1,
    amplitude: 0.0,
    phase: 0.0,
};

#[inline]
fn det2(m: &M2) -> f64 {
    m[0][0] * m[1][1] - m[0][1] * m[1][0]
}

/// (|ad| + |bc|) / |expected det|: how much rounding of the entries is amplified in the
/// computed determinant, relative to the value Liouville's identity gives it.
#[inline]
pub(crate) fn det_condition(m: &M2, expected_det: f64) -> f64 {
    ((m[0][0] * m[1][1]).abs() + (m[0][1] * m[1][0]).abs()) / expected_det.abs()
}

/// Above this ln of the factor e^{2L}, the Liouville residual and the rounding amplification
/// of a scaled propagator are not representable (e^{709.7} is f64's largest).
const LN_SATURATE: f64 = 700.0;

/// (residual, det_condition) of a propagator e^L P whose true determinant is 1:
/// residual = |e^{2L} det P − 1|, condition = e^{2L} (|p₀₀p₁₁| + |p₀₁p₁₀|). Every check reads
/// only their ratio (the condition is ≥ |det| = 1), so where e^{2L} overflows both are
/// saturated at f64::MAX with the ratio |det P − e^{−2L}| / (|p₀₀p₁₁| + |p₀₁p₁₀|) kept.
#[inline]
fn liouville_scaled(p: &M2, log_scale: f64) -> (f64, f64) {
    let d = det2(p);
    let c = (p[0][0] * p[1][1]).abs() + (p[0][1] * p[1][0]).abs();
    if 2.0 * log_scale + c.ln() <= LN_SATURATE {
        let f = (2.0 * log_scale).exp();
        ((f * d - 1.0).abs(), f * c)
    } else {
        let ratio = ((d - (-2.0 * log_scale).exp()).abs() / c).min(1.0);
        (ratio * f64::MAX, f64::MAX)
    }
}

/// Largest rounding amplification |ad| + |bc| of the half-period propagator for which its
/// computed determinant D is divided out (D − 1 is then truncation, rounding being ≤ 1e4 ε ≈
/// 2e-12); above it D is rounding only and the exact D = 1 is used instead.
const DIVIDE_DET_BELOW: f64 = 1e4;

/// Monodromy of y'' + (k(τ) − ζ²) y = 0, contact switched off (k = 0) on `switches`
/// (validated by the caller). Allocation-free.
pub(crate) fn hill_monodromy(
    params: &Params,
    opts: &FloquetOptions,
    switches: &[(f64, f64)],
) -> HillOut {
    let mut one = [NO_HARMONIC];
    let stiff = Stiff::of(params, &mut one);
    let zeta = params.zeta;
    let period = params.period();
    let w = omega_eff(&stiff, zeta);
    let trig = match stiff {
        Stiff::Trig { omega, harms } => Some((omega, harms)),
        Stiff::Pieces { .. } => None,
    };
    let symmetric =
        opts.symmetry && switches.is_empty() && trig.is_some() && params.stiffness.is_even();
    let span = if symmetric { 0.5 * period } else { period };
    let eps_per_length = opts.tolerance * TRUNCATION_SHARE / span;
    // Steps from the natural and excitation frequencies: n = ⌈ω_eff L / ρ⌉, or the forced
    // count shared in proportion to length.
    let steps_for = |len: f64| -> usize {
        let n = match opts.steps {
            Some(n) => (n as f64 * len / span).round(),
            None => (len * w / RHO_TARGET).ceil(),
        };
        (n as usize).max(1)
    };
    if let (true, Some((omega, harms))) = (symmetric, trig) {
        let n = steps_for(span);
        // Half-period propagator e^{lp} P, P = [[a, b], [c, d]].
        let (mut p, mut lp) = propagate_trig(omega, harms, zeta, 0.0, span, n, eps_per_length);
        lp += rescale_above(&mut p, FINAL_ABOVE);
        let (a, b, c, d) = (p[0][0], p[0][1], p[1][0], p[1][1]);
        let (residual, det_condition) = liouville_scaled(&p, lp);
        // Φ_y(T) = e^{2 lp} [[ad + bc, 2bd], [2ac, ad + bc]] / D, D = e^{2 lp}(ad − bc) = 1
        // exactly; the computed D is divided out only where it is not rounding alone.
        let dd = if lp == 0.0 && det_condition <= DIVIDE_DET_BELOW {
            a * d - b * c
        } else {
            1.0
        };
        let s = a * d + b * c;
        return HillOut {
            phi_y: [[s / dd, 2.0 * b * d / dd], [2.0 * a * c / dd, s / dd]],
            tr_y: 2.0 * s / dd,
            log_scale: 2.0 * lp,
            det_y: 1.0,
            residual,
            det_condition,
            steps: n,
        };
    }
    let mut phi = I2;
    let mut log_scale = 0.0;
    let mut steps = 0;
    let z2 = zeta * zeta;
    stiff.for_each_segment(period, switches, |t0, t1, seg| match (seg, trig) {
        (Seg::Trig, Some((omega, harms))) => {
            let n = steps_for(t1 - t0);
            let (p, lp) = propagate_trig(omega, harms, zeta, t0, t1, n, eps_per_length);
            phi = mul(&p, &phi);
            log_scale += lp + rescale(&mut phi);
            steps += n;
        }
        (seg, _) => {
            // Constant pieces (and, unreachably, Trig without harmonics: k = 1).
            let k = if let Seg::Const(k) = seg { k } else { 1.0 };
            let (p, lp) = hill_const_scaled(k - z2, t1 - t0);
            phi = mul(&p, &phi);
            log_scale += lp + rescale(&mut phi);
            steps += 1;
        }
    });
    log_scale += rescale_above(&mut phi, FINAL_ABOVE);
    // det Φ_y = 1 exactly (tr of the Hill system is 0): the multipliers use the identity,
    // the computed determinant measures the accuracy (as on the symmetric path).
    let (residual, det_condition) = liouville_scaled(&phi, log_scale);
    HillOut {
        phi_y: phi,
        tr_y: phi[0][0] + phi[1][1],
        log_scale,
        det_y: 1.0,
        residual,
        det_condition,
        steps,
    }
}

/// Φ_x = e^{L − ζT} M Φ̃_y M⁻¹ for Φ_y = e^L Φ̃_y, M = [[1, 0], [−ζ, 1]],
/// M⁻¹ = [[1, 0], [ζ, 1]].
#[inline]
pub(crate) fn unshift(phi_y: &M2, zeta: f64, period: f64, log_scale: f64) -> M2 {
    let e = (log_scale - zeta * period).exp();
    let p = phi_y;
    let r0 = [p[0][0] + zeta * p[0][1], p[0][1]];
    let r1 = [p[1][0] + zeta * p[1][1], p[1][1]];
    [
        [e * r0[0], e * r0[1]],
        [e * (r1[0] - zeta * r0[0]), e * (r1[1] - zeta * r0[1])],
    ]
}
