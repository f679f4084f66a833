//! Which tongue a point of the (Ω, y) plane belongs to, independently of how it was reached:
//! the oscillation count of the Hill equation.
//!
//! With x = e^{−ζτ} y the mesh x'' + 2ζx' + k(Ωτ) x = 0 becomes y'' + q(τ) y = 0,
//! q = k(Ωτ) − ζ², and x and y have the same zeros. By Sturm's oscillation theory (Haupt's
//! theorem for Hill's equation) the (anti)periodic Floquet solution inside instability zone n
//! has exactly n zeros per excitation period T = 2π/Ω (tongue n grows from Ω = 2/n, where the
//! free solution cos τ has n zeros in T = nπ), and the zeros of any two solutions interlace,
//! so every solution has between Mn − 1 and Mn + 1 zeros in M periods. The damped tongue n
//! (h_n < 0) lies inside the undamped zone n, so `round(zeros / M)` names its order. Between
//! the zones the count per period (the rotation number) moves continuously from n to n ± 1,
//! so the label is also n anywhere in the valley of h_n closer to zone n than to its
//! neighbours.
//!
//! On the rectangular wave (q constant on each piece) the count is exact: on a piece with
//! q > 0, y = R sin(√q t + φ) crosses zero ⌊(φ + √q d)/π⌋ − ⌊φ/π⌋ times in its duration d; with
//! q ≤ 0 (cosh/sinh or linear) at most once, where y changes sign. Other shapes are integrated
//! by the classic RK4 scheme on a grid aligned with their break points (a tabulated shape is
//! then smooth on every step) and fine enough that no step holds two zeros (zeros of y are
//! π/√q apart).

use std::f64::consts::PI;
use strutt_model::Params;
use strutt_model::stiffness::MeshStiffness;

/// Periods over which the zeros are counted: the count is M n ± 1, so round(count / M) is n
/// while the rotation number is within 1/2 − 1/M of n.
pub const LABEL_PERIODS: usize = 8;
/// Largest phase advance √q_max h per step (rad): an RK4 phase error of about
/// (√q h)⁵/120 ≈ 3e-6 rad per step, and far fewer than π per step.
const MAX_PHASE_STEP: f64 = 0.2;
/// Steps per period of the highest stiffness harmonic of a smooth (cosine, Fourier) shape.
const STEPS_PER_HARMONIC_PERIOD: f64 = 16.0;
/// Renormalisation bounds of the state (the count does not depend on the scale).
const RESCALE_HIGH: f64 = 1e100;
const RESCALE_LOW: f64 = 1e-100;

/// The order n of the instability zone that contains (or is nearest to) the parameters `p`
/// at Ω = `p.omega` (see the module docs); `None` for Ω ≤ 0 or non-finite parameters.
pub fn zone_order(p: &Params) -> Option<u32> {
    let omega = p.omega;
    if !(omega > 0.0 && omega.is_finite() && p.zeta.is_finite()) {
        return None;
    }
    let z2 = p.zeta * p.zeta;
    let period = 2.0 * PI / omega;
    let (_, k_max) = p.stiffness.bounds();
    let q_max = (k_max - z2).abs().max(z2).max(f64::MIN_POSITIVE);
    let mut h_max = MAX_PHASE_STEP / q_max.sqrt();
    // Break points of one period (times) and whether q is constant between them.
    let (breaks, piecewise): (Vec<f64>, bool) = match &p.stiffness {
        MeshStiffness::Rectangular { .. } => {
            let pieces = p.stiffness.pieces()?;
            (pieces.breaks.iter().map(|b| b / omega).collect(), true)
        }
        MeshStiffness::Tabulated(t) => {
            let n = t.values().len();
            (
                (0..=n).map(|i| period * i as f64 / n as f64).collect(),
                false,
            )
        }
        MeshStiffness::Cosine { .. } | MeshStiffness::Fourier { .. } => {
            let j_max = match &p.stiffness {
                MeshStiffness::Fourier { harmonics } => {
                    harmonics.iter().map(|h| h.order).max().unwrap_or(1)
                }
                _ => 1,
            };
            h_max = h_max.min(period / (j_max as f64 * STEPS_PER_HARMONIC_PERIOD));
            (vec![0.0, period], false)
        }
    };
    // q(τ) = k(Ωτ) − ζ² (y'' = −q y).
    let q = |t: f64| p.stiffness.eval(omega * t) - z2;
    let (mut y, mut v) = (1.0_f64, 0.0_f64);
    let mut zeros = 0usize;
    if piecewise {
        for _ in 0..LABEL_PERIODS {
            for w in breaks.windows(2) {
                let d = w[1] - w[0];
                if d <= 0.0 {
                    continue;
                }
                let qp = q(0.5 * (w[0] + w[1]));
                let (count, yn, vn) = exact_piece(qp, d, y, v);
                zeros += count;
                let scale = yn.abs().max(vn.abs());
                if !scale.is_finite() || scale == 0.0 {
                    return None;
                }
                (y, v) = (yn / scale, vn / scale);
            }
        }
        return Some((zeros as f64 / LABEL_PERIODS as f64).round() as u32);
    }
    for period_index in 0..LABEL_PERIODS {
        let t0 = period * period_index as f64;
        for w in breaks.windows(2) {
            let (a, b) = (t0 + w[0], t0 + w[1]);
            if b <= a {
                continue;
            }
            let steps = ((b - a) / h_max).ceil().max(1.0) as usize;
            let h = (b - a) / steps as f64;
            for s in 0..steps {
                let t = a + h * s as f64;
                let (qa, qm, qb) = (q(t), q(t + 0.5 * h), q(t + h));
                // Classic RK4 on (y, v)' = (v, −q y).
                let (k1y, k1v) = (v, -qa * y);
                let (k2y, k2v) = (v + 0.5 * h * k1v, -qm * (y + 0.5 * h * k1y));
                let (k3y, k3v) = (v + 0.5 * h * k2v, -qm * (y + 0.5 * h * k2y));
                let (k4y, k4v) = (v + h * k3v, -qb * (y + h * k3y));
                let yn = y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
                let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                if (yn < 0.0) != (y < 0.0) {
                    zeros += 1;
                }
                (y, v) = (yn, vn);
                let scale = y.abs().max(v.abs());
                if !scale.is_finite() || scale == 0.0 {
                    return None;
                }
                if !(RESCALE_LOW..=RESCALE_HIGH).contains(&scale) {
                    (y, v) = (y / scale, v / scale);
                }
            }
        }
    }
    Some((zeros as f64 / LABEL_PERIODS as f64).round() as u32)
}

/// The exact flow of y'' + q y = 0 over a duration d from (y, v): (zeros crossed, y, v).
fn exact_piece(q: f64, d: f64, y: f64, v: f64) -> (usize, f64, f64) {
    if q > 0.0 {
        let w = q.sqrt();
        // y = R sin(w t + φ), v / w = R cos(w t + φ).
        let phi = y.atan2(v / w);
        let th = w * d;
        let count = ((phi + th) / PI).floor() - (phi / PI).floor();
        let (s, c) = th.sin_cos();
        (count as usize, y * c + v / w * s, -y * w * s + v * c)
    } else {
        let (yn, vn) = if q < 0.0 {
            let w = (-q).sqrt();
            let (sh, ch) = ((w * d).sinh(), (w * d).cosh());
            (y * ch + v / w * sh, y * w * sh + v * ch)
        } else {
            (y + v * d, v)
        };
        // A cosh/sinh or linear combination has at most one zero.
        (usize::from((yn < 0.0) != (y < 0.0)), yn, vn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cosine(kappa: f64, zeta: f64, omega: f64) -> Params {
        Params {
            zeta,
            stiffness: MeshStiffness::Cosine { kappa, phase: 0.0 },
            omega,
            fbar: 0.0,
            ste: Vec::new(),
            backlash: 0.0,
        }
    }

    /// κ = 0, ζ = 0: y = cos τ has a zero every π, 2/Ω per period, so the label is round(2/Ω)
    /// (exact count, independent of any tracer); at each centre 2/n it is n.
    #[test]
    fn constant_stiffness_counts_half_oscillations() {
        for n in [1_u32, 2, 3, 7, 26, 28, 101] {
            let p = cosine(0.0, 0.0, 2.0 / n as f64);
            assert_eq!(zone_order(&p), Some(n), "n = {n}");
        }
        // Between centres the rotation number is 2/Ω: 2/0.3 = 6.67 → 7.
        assert_eq!(zone_order(&cosine(0.0, 0.0, 0.3)), Some(7));
    }

    /// The exact piecewise count on a rectangular wave with r = 1 (k ≡ 1) is the closed form
    /// round(2 sqrt(1 − ζ²)/Ω) of the constant stiffness, and at a real variation (ε = 1.6,
    /// 25 %) it agrees with the RK4 count of the same wave given as a fine tabulated shape.
    #[test]
    fn rectangular_count_is_exact() {
        for (zeta, omega) in [(0.0, 2.0 / 26.0), (0.05, 0.3), (0.6, 0.4), (0.05, 0.0123)] {
            let mut p = cosine(0.0, zeta, omega);
            let closed = (2.0 * (1.0_f64 - zeta * zeta).sqrt() / omega).round() as u32;
            p.stiffness = MeshStiffness::Rectangular {
                contact_ratio: 1.6,
                stiffness_ratio: 1.0,
                phase: 0.0,
            };
            assert_eq!(zone_order(&p), Some(closed), "ζ = {zeta}, Ω = {omega}");
        }
        let rect = MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.7727,
            phase: 0.0,
        };
        // 4000 samples: each break of the wave falls between two samples, so the tabulated
        // shape differs from it only on two intervals of 2π/4000 per period.
        let table: Vec<f64> = (0..4000)
            .map(|i| rect.eval(2.0 * PI * (i as f64 + 0.5) / 4000.0))
            .collect();
        let tab = MeshStiffness::tabulated(&table, "t").unwrap();
        for omega in [0.05, 0.0769, 0.11, 0.2] {
            let mut a = cosine(0.0, 0.05, omega);
            a.stiffness = rect.clone();
            let mut b = a.clone();
            b.stiffness = tab.clone();
            assert_eq!(zone_order(&a), zone_order(&b), "Ω = {omega}");
        }
    }

    /// The damping shift: with ζ the free frequency is sqrt(1 − ζ²), so the count at Ω is
    /// round(2 sqrt(1 − ζ²)/Ω); at ζ = 0.6 (ω_d = 0.8) and Ω = 0.4 it is 4, not 5.
    #[test]
    fn damping_lowers_the_count() {
        assert_eq!(zone_order(&cosine(0.0, 0.6, 0.4)), Some(4));
        assert_eq!(zone_order(&cosine(0.0, 0.0, 0.4)), Some(5));
    }
}
