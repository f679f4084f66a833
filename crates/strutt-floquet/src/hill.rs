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
    I2, M2, RHO_TARGET, TRUNCATION_SHARE, hill_const, mul, omega_eff, propagate_trig,
};
use strutt_model::{Harmonic, Params};

/// The Hill monodromy and its accuracy estimate.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HillOut {
    /// Φ_y(T), period from τ = 0.
    pub phi_y: M2,
    /// tr Φ_y(T).
    pub tr_y: f64,
    /// det Φ_y(T): exactly 1 (Liouville for the trace-free Hill system); `residual` holds
    /// the computed determinant's deviation.
    pub det_y: f64,
    /// |det of the integrated span − 1|.
    pub residual: f64,
    /// |ad| + |bc| of the integrated span's propagator (det 1): the rounding amplification
    /// of `residual`.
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
        let p = propagate_trig(omega, harms, zeta, 0.0, span, n, eps_per_length);
        let (a, b, c, d) = (p[0][0], p[0][1], p[1][0], p[1][1]);
        let dd = a * d - b * c;
        let s = a * d + b * c;
        return HillOut {
            phi_y: [[s / dd, 2.0 * b * d / dd], [2.0 * a * c / dd, s / dd]],
            tr_y: 2.0 * s / dd,
            det_y: 1.0,
            residual: (dd - 1.0).abs(),
            det_condition: det_condition(&p, 1.0),
            steps: n,
        };
    }
    let mut phi = I2;
    let mut steps = 0;
    let z2 = zeta * zeta;
    stiff.for_each_segment(period, switches, |t0, t1, seg| match (seg, trig) {
        (Seg::Trig, Some((omega, harms))) => {
            let n = steps_for(t1 - t0);
            phi = mul(
                &propagate_trig(omega, harms, zeta, t0, t1, n, eps_per_length),
                &phi,
            );
            steps += n;
        }
        (seg, _) => {
            // Constant pieces (and, unreachably, Trig without harmonics: k = 1).
            let k = if let Seg::Const(k) = seg { k } else { 1.0 };
            phi = mul(&hill_const(k - z2, t1 - t0), &phi);
            steps += 1;
        }
    });
    // det Φ_y = 1 exactly (tr of the Hill system is 0): the multipliers use the identity,
    // the computed determinant measures the accuracy (as on the symmetric path).
    let det_computed = det2(&phi);
    HillOut {
        phi_y: phi,
        tr_y: phi[0][0] + phi[1][1],
        det_y: 1.0,
        residual: (det_computed - 1.0).abs(),
        det_condition: det_condition(&phi, 1.0),
        steps,
    }
}

/// Φ_x = e^{−ζT} M Φ_y M⁻¹, M = [[1, 0], [−ζ, 1]], M⁻¹ = [[1, 0], [ζ, 1]].
#[inline]
pub(crate) fn unshift(phi_y: &M2, zeta: f64, period: f64) -> M2 {
    let e = (-zeta * period).exp();
    let p = phi_y;
    let r0 = [p[0][0] + zeta * p[0][1], p[0][1]];
    let r1 = [p[1][0] + zeta * p[1][1], p[1][1]];
    [
        [e * r0[0], e * r0[1]],
        [e * (r1[0] - zeta * r0[0]), e * (r1[1] - zeta * r0[1])],
    ]
}
