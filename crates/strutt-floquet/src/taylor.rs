//! Propagators of the Hill equation y'' + q(τ) y = 0 (the damping-shifted mesh equation,
//! q = k − ζ²) as 2×2 matrices acting on (y, y').
//!
//! - Constant q: the closed form exp([[0, 1], [−q, 0]] Δτ) (cos/sin, cosh/sinh, or shear).
//! - Trigonometric q(τ) = c₀ + Σ_j a_j cos(jΩτ + φ_j): a variable-order Taylor-series step
//!   (Jorba & Zou, Experiment. Math. 14, 2005, for order control by the last two terms).
//!   With τ = τ₀ + h s, Y_m the Taylor coefficients of y in s and Q_m those of h² q:
//!
//!   ```text
//!   Q_m = h² [c₀ δ_{m0} + Σ_j a_j (jΩh)^m / m! · cos(jΩτ₀ + φ_j + mπ/2)]
//!   Y_{m+2} = −(Σ_{i=0}^{m} Q_i Y_{m−i}) / ((m+1)(m+2))        (from y_ss = −h² q y)
//!   ```
//!
//!   One sin/cos pair per harmonic per step; the series is summed until the last two terms,
//!   in the scaled state (y, dy/ds), fall below the per-step error budget.

use crate::segments::Stiff;
use strutt_model::Harmonic;

/// 2×2 matrix, row-major.
pub(crate) type M2 = [[f64; 2]; 2];

/// Identity.
pub(crate) const I2: M2 = [[1.0, 0.0], [0.0, 1.0]];

/// Highest Taylor order (never reached at the chosen steps: terms decay like ρ^m/m!).
pub(crate) const P_MAX: usize = 56;
/// Lowest order at which the convergence test may stop the series (avoids stopping on
/// accidentally small early terms).
const P_MIN: usize = 8;

/// Relative size (to the step budget) below which a Taylor coefficient of q is dropped.
const Q_NEGLIGIBLE: f64 = 1e-6;

/// 2×2 product a·b.
#[inline]
pub(crate) fn mul(a: &M2, b: &M2) -> M2 {
    [
        [
            a[0][0] * b[0][0] + a[0][1] * b[1][0],
            a[0][0] * b[0][1] + a[0][1] * b[1][1],
        ],
        [
            a[1][0] * b[0][0] + a[1][1] * b[1][0],
            a[1][0] * b[0][1] + a[1][1] * b[1][1],
        ],
    ]
}

/// exp([[0, 1], [−q, 0]] t): the exact propagator of y'' + q y = 0 with constant q.
#[inline]
pub(crate) fn hill_const(q: f64, t: f64) -> M2 {
    if q > 0.0 {
        let w = q.sqrt();
        let (s, c) = (w * t).sin_cos();
        [[c, s / w], [-w * s, c]]
    } else if q < 0.0 {
        let g = (-q).sqrt();
        let (c, s) = ((g * t).cosh(), (g * t).sinh());
        [[c, s / g], [g * s, c]]
    } else {
        [[1.0, t], [0.0, 1.0]]
    }
}

/// Entries of a running product beyond this are factored out, their logarithm kept apart
/// (an overdamped mesh, ζ² > k, makes the Hill equation hyperbolic: Φ_y grows like
/// e^{√(ζ² − k) T}, past f64 at ζ = 10, Ω = 0.043, while the damped Φ_x = e^{−ζT} Φ_y is
/// small). Far below overflow, so one more 2×2 product cannot overflow.
pub(crate) const RESCALE_ABOVE: f64 = 1e100;

/// Largest |entry| of a finished propagator (its products, e.g. tr² in the multipliers,
/// must stay far inside f64): a larger one is factored out as by [`rescale`].
pub(crate) const FINAL_ABOVE: f64 = 1e50;

/// Factor the largest |entry| s out of `m` when it exceeds [`RESCALE_ABOVE`]: m ← m / s,
/// returns ln s (0 when nothing was factored out).
#[inline]
pub(crate) fn rescale(m: &mut M2) -> f64 {
    rescale_above(m, RESCALE_ABOVE)
}

/// [`rescale`] with the threshold `limit`.
#[inline]
pub(crate) fn rescale_above(m: &mut M2, limit: f64) -> f64 {
    let big = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    if big > limit && big.is_finite() {
        for v in m.iter_mut().flatten() {
            *v /= big;
        }
        big.ln()
    } else {
        0.0
    }
}

/// Beyond this g·t the hyperbolic constant propagator is returned scaled (cosh(g t) overflows
/// at g·t ≈ 710; e^{40} ≈ 2e17 is far from it and far above O(1)).
const HYPERBOLIC_SCALE_ABOVE: f64 = 40.0;

/// [`hill_const`] as (E, ln s) with exp([[0, 1], [−q, 0]] t) = s E: for q < 0 and
/// g t = √(−q) t > [`HYPERBOLIC_SCALE_ABOVE`], s = e^{gt} and, with r = e^{−2gt},
/// E = [[(1 + r)/2, (1 − r)/(2g)], [g (1 − r)/2, (1 + r)/2]] (cosh = e^{gt}(1 + r)/2,
/// sinh = e^{gt}(1 − r)/2); otherwise the unscaled closed form and ln s = 0.
#[inline]
pub(crate) fn hill_const_scaled(q: f64, t: f64) -> (M2, f64) {
    if q < 0.0 {
        let g = (-q).sqrt();
        let gt = g * t;
        if gt > HYPERBOLIC_SCALE_ABOVE {
            let r = (-2.0 * gt).exp();
            let c = 0.5 * (1.0 + r);
            let sh = 0.5 * (1.0 - r);
            return ([[c, sh / g], [g * sh, c]], gt);
        }
    }
    (hill_const(q, t), 0.0)
}

/// One Taylor step of y'' + q(τ) y = 0 from τ₀ to τ₀ + h, q = c₀ + Σ a_j cos(jΩτ + φ_j):
/// returns the propagator and the order used. `eps` is the absolute error budget of the
/// step in the scaled state (y, dy/ds), s = (τ − τ₀)/h.
#[inline]
pub(crate) fn taylor_step(
    c0: f64,
    omega: f64,
    harms: &[Harmonic],
    tau0: f64,
    h: f64,
    eps: f64,
) -> (M2, usize) {
    let h2 = h * h;
    let mut q = [0.0f64; P_MAX + 1];
    q[0] = c0 * h2;
    for hm in harms {
        if hm.amplitude == 0.0 {
            continue;
        }
        let j = hm.order as f64;
        let theta = j * omega * h;
        // d^m/ds^m cos(φ₀ + θ s) at s = 0 is θ^m cos(φ₀ + mπ/2): cycle (c, −s, −c, s).
        let (s, c) = (j * omega * tau0 + hm.phase).sin_cos();
        let cyc = [c, -s, -c, s];
        let mut t = hm.amplitude * h2;
        // Terms past the peak (m ≥ θ) decrease factorially; once below `negligible` they
        // change no Y_m above the step budget and are dropped.
        let negligible = Q_NEGLIGIBLE * eps;
        for (m, qm) in q.iter_mut().enumerate() {
            *qm += t * cyc[m & 3];
            t *= theta / (m + 1) as f64;
            if t.abs() < negligible && m as f64 >= theta {
                break;
            }
        }
    }
    // Column a: y(0) = 1, y'(0) = 0; column b: y(0) = 0, y'(0) = 1 (dy/ds = h). The two
    // columns are stored as pairs so that one (SIMD) operation advances both.
    let mut y = [[0.0f64; 2]; P_MAX + 2];
    y[0] = [1.0, 0.0];
    y[1] = [0.0, h];
    let inv_h = 1.0 / h;
    let mut sum = [1.0, h]; // Σ Y_m: y(s = 1)
    let mut dsum = [0.0, h]; // Σ m Y_m: dy/ds(s = 1)
    let mut order = 1;
    for m in 0..P_MAX {
        // Two partial sums for instruction-level parallelism.
        let mut acc0 = [0.0f64; 2];
        let mut acc1 = [0.0f64; 2];
        let mut i = 0;
        while i < m {
            let (u, v) = (y[m - i], y[m - i - 1]);
            acc0[0] += q[i] * u[0];
            acc0[1] += q[i] * u[1];
            acc1[0] += q[i + 1] * v[0];
            acc1[1] += q[i + 1] * v[1];
            i += 2;
        }
        if i == m {
            acc0[0] += q[m] * y[0][0];
            acc0[1] += q[m] * y[0][1];
        }
        let k = m + 2;
        // Y_{m+2} = −(Σ Q_i Y_{m−i}) / ((m+1)(m+2))
        let f = -1.0 / ((m + 1) * (m + 2)) as f64;
        let yk = [(acc0[0] + acc1[0]) * f, (acc0[1] + acc1[1]) * f];
        y[k] = yk;
        let kf = k as f64;
        sum[0] += yk[0];
        sum[1] += yk[1];
        dsum[0] += kf * yk[0];
        dsum[1] += kf * yk[1];
        order = k;
        if k >= P_MIN {
            let yp = y[k - 1];
            let tail = kf * (yk[0].abs() + yk[1].abs() * inv_h)
                + (kf - 1.0) * (yp[0].abs() + yp[1].abs() * inv_h);
            if tail <= eps {
                break;
            }
        }
    }
    let (sa, sb, da, db) = (sum[0], sum[1], dsum[0], dsum[1]);
    ([[sa, sb], [da * inv_h, db * inv_h]], order)
}

/// Step plan of the Taylor integrator: target scaled step ρ = ω_eff h, where
/// ω_eff = sqrt(max|q|) + j_max Ω bounds the growth rate of the Taylor coefficients
/// (natural frequency plus the highest excitation frequency).
pub(crate) const RHO_TARGET: f64 = 3.5;
/// Fraction of the tolerance given to truncation (the rest is left for rounding).
pub(crate) const TRUNCATION_SHARE: f64 = 0.1;

/// ω_eff of the Hill equation with coefficient q = k − ζ².
#[inline]
pub(crate) fn omega_eff(stiff: &Stiff<'_>, zeta: f64) -> f64 {
    let (kmax, wexc) = stiff.scales();
    (kmax + zeta * zeta).sqrt() + wexc
}

/// Propagate y'' + (k(τ) − ζ²) y = 0 over [t0, t1) with trigonometric k by `n` Taylor steps;
/// `eps_per_length` is the truncation budget per unit τ. Returns the propagator as (P, L)
/// with the true propagator e^L P ([`rescale`] after every step; L = 0 unless it grew past
/// [`RESCALE_ABOVE`]).
#[inline]
pub(crate) fn propagate_trig(
    omega: f64,
    harms: &[Harmonic],
    zeta: f64,
    t0: f64,
    t1: f64,
    n: usize,
    eps_per_length: f64,
) -> (M2, f64) {
    let c0 = 1.0 - zeta * zeta;
    let h = (t1 - t0) / n as f64;
    let eps = eps_per_length * h;
    let mut phi = I2;
    let mut log_scale = 0.0;
    for i in 0..n {
        let (s, _) = taylor_step(c0, omega, harms, t0 + i as f64 * h, h, eps);
        phi = mul(&s, &phi);
        log_scale += rescale(&mut phi);
    }
    (phi, log_scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taylor_step_is_exact_for_constant_coefficient() {
        // q = 0.81, h = 1.2: the series of cos/sin converges to rounding (tolerance 1e-14).
        let (s, order) = taylor_step(0.81, 1.0, &[], 0.3, 1.2, 1e-16);
        let e = hill_const(0.81, 1.2);
        for i in 0..2 {
            for j in 0..2 {
                assert!((s[i][j] - e[i][j]).abs() < 1e-14, "{s:?} {e:?}");
            }
        }
        assert!(order < P_MAX);
    }

    #[test]
    fn scaled_hyperbolic_propagator_equals_the_closed_form() {
        // g t = 30 (unscaled) and 50 (scaled): s E equals cosh/sinh to rounding (1e-14
        // relative: a handful of ulps of the exp and the products).
        for &t in &[30.0 / 1.2, 50.0 / 1.2] {
            let q = -1.44;
            let (e, l) = hill_const_scaled(q, t);
            let g: f64 = 1.2;
            let exact = [
                [(g * t).cosh(), (g * t).sinh() / g],
                [g * (g * t).sinh(), (g * t).cosh()],
            ];
            for i in 0..2 {
                for j in 0..2 {
                    let v = e[i][j] * l.exp();
                    assert!(
                        (v / exact[i][j] - 1.0).abs() < 1e-14,
                        "{t}: {v} {}",
                        exact[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn rescale_keeps_the_product_and_leaves_small_matrices_alone() {
        let mut m = [[3e150, -1e140], [2.0, 5e149]];
        let l = rescale(&mut m);
        assert!((l - 3e150f64.ln()).abs() < 1e-12);
        assert_eq!(m[0][0], 1.0);
        assert!((m[1][1] * l.exp() / 5e149 - 1.0).abs() < 1e-13);
        let mut small = [[1e99, 1.0], [0.0, 1.0]];
        assert_eq!(rescale(&mut small), 0.0);
        assert_eq!(small, [[1e99, 1.0], [0.0, 1.0]]);
    }

    #[test]
    fn hill_const_has_unit_determinant() {
        for &q in &[2.0, -0.3, 0.0] {
            let m = hill_const(q, 1.7);
            let d = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            assert!((d - 1.0).abs() < 1e-14);
        }
    }
}
