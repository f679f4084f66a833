//! Real trigonometric polynomials in the mesh phase θ = Ωτ, the unknowns of harmonic balance:
//!
//! ```text
//! x(θ) = a₀ + Σ_{k=1..H} (a_k cos kθ + b_k sin kθ),   z = [a₀, a₁, b₁, a₂, b₂, …, a_H, b_H]
//! ```
//!
//! Evaluation (with θ-derivatives), a sampling grid with precomputed tables, and the location
//! of level crossings x(θ) = c (the backlash switching times) and of the extrema, by sampling
//! and safeguarded Newton on the polynomial itself.

use std::f64::consts::PI;

/// Number of unknowns 2H + 1 for H harmonics.
#[inline]
pub const fn dim(h: usize) -> usize {
    2 * h + 1
}

/// Index of a_k (k ≥ 1) in z.
#[inline]
pub const fn cos_index(k: usize) -> usize {
    2 * k - 1
}

/// Index of b_k (k ≥ 1) in z.
#[inline]
pub const fn sin_index(k: usize) -> usize {
    2 * k
}

/// Number of harmonics H of a coefficient vector of length 2H + 1.
#[inline]
pub const fn harmonics_of(n: usize) -> usize {
    (n - 1) / 2
}

/// (x, dx/dθ, d²x/dθ²) at θ, with cos kθ, sin kθ from the rotation recurrence
/// (c_{k+1} = c_k c₁ − s_k s₁, s_{k+1} = s_k c₁ + c_k s₁; error growth ~ k ε).
#[inline]
pub fn eval(z: &[f64], theta: f64) -> [f64; 3] {
    let h = harmonics_of(z.len());
    let (s1, c1) = theta.sin_cos();
    let (mut c, mut s) = (c1, s1);
    let (mut x, mut dx, mut ddx) = (z[0], 0.0, 0.0);
    for k in 1..=h {
        let kf = k as f64;
        let (a, b) = (z[cos_index(k)], z[sin_index(k)]);
        x += a * c + b * s;
        dx += kf * (b * c - a * s);
        ddx -= kf * kf * (a * c + b * s);
        let cn = c * c1 - s * s1;
        s = s * c1 + c * s1;
        c = cn;
    }
    [x, dx, ddx]
}

/// Amplitude sqrt(a_k² + b_k²) and phase ψ_k of harmonic k written as
/// a_k cos kθ + b_k sin kθ = A_k sin(kθ + ψ_k): A_k sin ψ_k = a_k, A_k cos ψ_k = b_k.
#[inline]
pub fn amplitude_phase(z: &[f64], k: usize) -> (f64, f64) {
    let (a, b) = (z[cos_index(k)], z[sin_index(k)]);
    (a.hypot(b), a.atan2(b))
}

/// RMS of x about its mean: sqrt(Σ_k (a_k² + b_k²) / 2) (Parseval).
pub fn rms_about_mean(z: &[f64]) -> f64 {
    let h = harmonics_of(z.len());
    let s: f64 = (1..=h)
        .map(|k| z[cos_index(k)].powi(2) + z[sin_index(k)].powi(2))
        .sum();
    (0.5 * s).sqrt()
}

/// Minimum number of grid samples per period.
pub const MIN_SAMPLES: usize = 64;
/// Default grid samples per retained harmonic. Two samples per harmonic resolve every
/// extremum of a degree-H polynomial on average; 4 leave margin, and intervals without a
/// sign change but with an extremum of x that could reach the level (bounded by
/// max|x''| δ²/8) are checked by Newton on x' as well.
pub const SAMPLES_PER_HARMONIC: usize = 4;
/// Samples per harmonic of the velocity-extremum search: 8 keep every term's turn between
/// samples at most π/4 (as the exact flow's search).
pub const VELOCITY_SAMPLES_PER_HARMONIC: usize = 8;
/// Root tolerance in θ (rad): far below any physical time scale, above the rounding floor
/// of the Newton step near an extremum.
const ROOT_TOL: f64 = 1e-14;
/// Newton/bisection iterations for a root in a bracket.
const ROOT_ITERS: usize = 60;

/// A uniform sampling grid θ_i = 2π i / M with the tables cos kθ_i, sin kθ_i.
#[derive(Debug, Clone)]
pub struct Grid {
    m: usize,
    h: usize,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// x(θ_i), filled by [`Grid::sample`].
    pub x: Vec<f64>,
    /// dx/dθ(θ_i), filled by [`Grid::sample`].
    pub dx: Vec<f64>,
    coef: Vec<[f64; 4]>,
}

impl Grid {
    /// Grid for H harmonics with `per_harmonic` samples per harmonic (at least
    /// [`MIN_SAMPLES`]).
    pub fn new(h: usize, per_harmonic: usize) -> Self {
        let m = (per_harmonic * h).max(MIN_SAMPLES);
        let mut cos = vec![0.0; m * h];
        let mut sin = vec![0.0; m * h];
        for i in 0..m {
            let th = 2.0 * PI * i as f64 / m as f64;
            for k in 1..=h {
                let (s, c) = (k as f64 * th).sin_cos();
                cos[i * h + k - 1] = c;
                sin[i * h + k - 1] = s;
            }
        }
        Grid {
            m,
            h,
            cos,
            sin,
            x: vec![0.0; m],
            dx: vec![0.0; m],
            coef: Vec::with_capacity(h),
        }
    }

    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.m
    }

    /// Whether the grid is empty (never: M ≥ [`MIN_SAMPLES`]).
    pub fn is_empty(&self) -> bool {
        self.m == 0
    }

    /// θ_i.
    #[inline]
    pub fn theta(&self, i: usize) -> f64 {
        2.0 * PI * i as f64 / self.m as f64
    }

    /// Fill `x` and `dx` at the grid points for coefficients `z` (2H + 1 of them).
    pub fn sample(&mut self, z: &[f64]) {
        debug_assert_eq!(z.len(), dim(self.h));
        let h = self.h;
        // De-interleave once: a_k, b_k, k a_k, k b_k (contiguous, bounds-check-free loop).
        self.coef.clear();
        for k in 1..=h {
            let (a, b) = (z[cos_index(k)], z[sin_index(k)]);
            self.coef.push([a, b, k as f64 * a, k as f64 * b]);
        }
        for i in 0..self.m {
            let cr = &self.cos[i * h..(i + 1) * h];
            let sr = &self.sin[i * h..(i + 1) * h];
            // x = a₀ + Σ a_k c_k + b_k s_k,  dx = Σ k (b_k c_k − a_k s_k)
            let (mut x0, mut x1, mut d0, mut d1) = (z[0], 0.0, 0.0, 0.0);
            for ((c, s), q) in cr.iter().zip(sr).zip(&self.coef) {
                x0 += q[0] * c;
                x1 += q[1] * s;
                d0 += q[3] * c;
                d1 -= q[2] * s;
            }
            self.x[i] = x0 + x1;
            self.dx[i] = d0 + d1;
        }
    }

    /// Append to `roots` every θ ∈ [0, 2π) with x(θ) = `level`, using the samples of the
    /// last [`Grid::sample`] call for `z`: a bracketed Newton root per sign change, and per
    /// interval with no sign change but a sign change of x' (an extremum), Newton on x' and,
    /// if the extremum crosses the level, the two roots on either side.
    pub fn level_crossings(&self, z: &[f64], level: f64, roots: &mut Vec<f64>) {
        let m = self.m;
        // Between samples δ apart, x can exceed its end values by at most
        // max|x''| δ² / 8 ≤ Σ k² |c_k| δ² / 8 (Taylor about the extremum): intervals whose
        // end values are farther than that from the level cannot hide a crossing.
        let delta = 2.0 * PI / m as f64;
        let h = harmonics_of(z.len());
        let x2: f64 = (1..=h)
            .map(|k| (k * k) as f64 * z[cos_index(k)].hypot(z[sin_index(k)]))
            .sum();
        let excursion = x2 * delta * delta / 8.0;
        for i in 0..m {
            let j = (i + 1) % m;
            let (ta, tb) = (self.theta(i), self.theta(i) + 2.0 * PI / m as f64);
            let (ga, gb) = (self.x[i] - level, self.x[j] - level);
            if (ga > 0.0) != (gb > 0.0) {
                roots.push(wrap(bracketed_root(z, level, 0, ta, tb, ga)));
            } else if (self.dx[i] > 0.0) != (self.dx[j] > 0.0)
                && ga.abs().min(gb.abs()) <= excursion
            {
                let te = bracketed_root(z, 0.0, 1, ta, tb, self.dx[i]);
                let ge = eval(z, te)[0] - level;
                if (ge > 0.0) != (ga > 0.0) {
                    roots.push(wrap(bracketed_root(z, level, 0, ta, te, ga)));
                    roots.push(wrap(bracketed_root(z, level, 0, te, tb, ge)));
                }
            }
        }
    }

    /// Global (min, θ_min, max, θ_max) of x over the period: every sign change of x' on
    /// the grid is refined by Newton on x'; the grid samples are candidates too.
    pub fn extrema(&self, z: &[f64]) -> (f64, f64, f64, f64) {
        let m = self.m;
        let (mut lo, mut tlo, mut hi, mut thi) = (f64::INFINITY, 0.0, f64::NEG_INFINITY, 0.0);
        for i in 0..m {
            let x = self.x[i];
            if x < lo {
                (lo, tlo) = (x, self.theta(i));
            }
            if x > hi {
                (hi, thi) = (x, self.theta(i));
            }
        }
        for i in 0..m {
            let j = (i + 1) % m;
            if (self.dx[i] > 0.0) != (self.dx[j] > 0.0) {
                let ta = self.theta(i);
                let te = bracketed_root(z, 0.0, 1, ta, ta + 2.0 * PI / m as f64, self.dx[i]);
                let x = eval(z, te)[0];
                if x < lo {
                    (lo, tlo) = (x, wrap(te));
                }
                if x > hi {
                    (hi, thi) = (x, wrap(te));
                }
            }
        }
        (lo, tlo, hi, thi)
    }
}

/// d^n x / dθ^n at θ: harmonic k contributes k^n (a_k cos(kθ + nπ/2) + b_k sin(kθ + nπ/2)).
pub fn derivative(z: &[f64], theta: f64, n: u32) -> f64 {
    let h = harmonics_of(z.len());
    let mut v = if n == 0 { z[0] } else { 0.0 };
    for k in 1..=h {
        let kf = k as f64;
        let (s, c) = (kf * theta + f64::from(n) * 0.5 * PI).sin_cos();
        v += kf.powi(n as i32) * (z[cos_index(k)] * c + z[sin_index(k)] * s);
    }
    v
}

/// Global (min, max) of dx/dθ over the period: the samples of dx/dθ at
/// [`VELOCITY_SAMPLES_PER_HARMONIC`] per harmonic (every term turns by at most π/4 between
/// samples) and the zeros of d²x/dθ² bracketed by a sign change between them, each located
/// by Newton on d²x/dθ² (d³x/dθ³ exact) kept inside its bracket.
pub fn derivative_extrema(z: &[f64]) -> (f64, f64) {
    let h = harmonics_of(z.len());
    let m = (VELOCITY_SAMPLES_PER_HARMONIC * h).max(MIN_SAMPLES);
    let step = 2.0 * PI / m as f64;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut g_prev = derivative(z, 0.0, 2);
    for i in 0..m {
        let a = i as f64 * step;
        let v = derivative(z, a, 1);
        lo = lo.min(v);
        hi = hi.max(v);
        let b = a + step;
        let g = derivative(z, b, 2);
        if g_prev * g < 0.0 {
            let sg = if g_prev < 0.0 { 1.0 } else { -1.0 };
            let (mut l, mut r) = (a, b);
            let mut t = 0.5 * (a + b);
            for _ in 0..ROOT_ITERS {
                let gt = sg * derivative(z, t, 2);
                if gt == 0.0 {
                    break;
                }
                if gt < 0.0 {
                    l = t;
                } else {
                    r = t;
                }
                let dg = sg * derivative(z, t, 3);
                let newton = t - gt / dg;
                let next = if dg != 0.0 && newton > l && newton < r {
                    newton
                } else {
                    0.5 * (l + r)
                };
                let done = (next - t).abs() <= ROOT_TOL || r - l <= ROOT_TOL;
                t = next;
                if done {
                    break;
                }
            }
            let v = derivative(z, t, 1);
            lo = lo.min(v);
            hi = hi.max(v);
        }
        g_prev = g;
    }
    (lo, hi)
}

/// θ reduced to [0, 2π).
#[inline]
fn wrap(theta: f64) -> f64 {
    let t = theta.rem_euclid(2.0 * PI);
    if t >= 2.0 * PI { 0.0 } else { t }
}

/// Root of d^order x / dθ^order = `level` in [a, b] (order 0 or 1), where g(a) = `ga` and
/// g(b) have opposite signs (or g has an even number of roots, in which case a root or an
/// end point is returned): Newton steps kept inside the bracket, bisection otherwise.
fn bracketed_root(z: &[f64], level: f64, order: usize, a: f64, b: f64, ga: f64) -> f64 {
    let (mut lo, mut hi) = (a, b);
    let lo_positive = ga > 0.0;
    let mut t = 0.5 * (a + b);
    for _ in 0..ROOT_ITERS {
        let d = eval(z, t);
        let (g, dg) = (d[order] - level, d[order + 1]);
        if g == 0.0 {
            return t;
        }
        if (g > 0.0) == lo_positive {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - g / dg;
        let next = if dg != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - t).abs() <= ROOT_TOL || hi - lo <= ROOT_TOL {
            return next;
        }
        t = next;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_matches_direct_sum() {
        // Recurrence vs direct cos/sin: rounding only, tolerance 1e-13 for H = 12.
        let z: Vec<f64> = (0..25)
            .map(|i| ((i * 7 % 11) as f64 - 5.0) / 10.0)
            .collect();
        for &th in &[0.0, 0.3, 2.0, 5.9] {
            let d = eval(&z, th);
            let mut x = z[0];
            let mut dx = 0.0;
            for k in 1..=12 {
                let kf = k as f64;
                x += z[cos_index(k)] * (kf * th).cos() + z[sin_index(k)] * (kf * th).sin();
                dx += kf * (-z[cos_index(k)] * (kf * th).sin() + z[sin_index(k)] * (kf * th).cos());
            }
            assert!((d[0] - x).abs() < 1e-13 && (d[1] - dx).abs() < 1e-12);
        }
    }

    #[test]
    fn crossings_of_a_cosine_are_exact() {
        // x = 0.5 + cos θ crosses 1 at θ = ±π/3 (closed form); Newton to ~1e-15.
        let z = vec![0.5, 1.0, 0.0];
        let mut g = Grid::new(1, SAMPLES_PER_HARMONIC);
        g.sample(&z);
        let mut r = vec![];
        g.level_crossings(&z, 1.0, &mut r);
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 2);
        assert!((r[0] - PI / 3.0).abs() < 1e-14 && (r[1] - 5.0 * PI / 3.0).abs() < 1e-14);
        let (lo, _, hi, thi) = g.extrema(&z);
        assert!((lo + 0.5).abs() < 1e-15 && (hi - 1.5).abs() < 1e-15 && thi.abs() < 1e-12);
    }

    #[test]
    fn near_tangent_crossing_between_samples_is_found() {
        // x = cos θ with level 1 − 1e-6: two roots ±sqrt(2e-6) around θ = 0, which a grid
        // sample at θ = 0 sees, so shift the phase to put the extremum between samples.
        let shift = 0.5 * 2.0 * PI / MIN_SAMPLES as f64;
        let z = vec![0.0, shift.cos(), shift.sin()];
        let mut g = Grid::new(1, SAMPLES_PER_HARMONIC);
        g.sample(&z);
        let mut r = vec![];
        g.level_crossings(&z, 1.0 - 1e-6, &mut r);
        assert_eq!(r.len(), 2, "{r:?}");
        let half = (1.0f64 - 1e-6).acos();
        r.sort_by(f64::total_cmp);
        assert!((r[0] - (shift - half)).abs() < 1e-12 && (r[1] - (shift + half)).abs() < 1e-12);
    }

    #[test]
    fn derivative_extrema_of_two_harmonics_are_exact() {
        // x = sin u + 0.1 sin 2u, u = θ − θ₀: dx/dθ = cos u + 0.2 cos 2u, whose max is 1.2 at
        // u = 0 and min −0.8 at u = π (sin u (1 + 0.8 cos u) = 0 has no other root); θ₀ puts
        // both between grid samples. Closed form, rounding tolerance 1e-14.
        let t0 = 0.37 * 2.0 * PI / MIN_SAMPLES as f64;
        // sin(kθ − kθ₀) = cos(kθ₀) sin kθ − sin(kθ₀) cos kθ.
        let z = vec![
            0.0,
            -t0.sin(),
            t0.cos(),
            -0.1 * (2.0 * t0).sin(),
            0.1 * (2.0 * t0).cos(),
        ];
        let (lo, hi) = derivative_extrema(&z);
        assert!(
            (hi - 1.2).abs() < 1e-14 && (lo + 0.8).abs() < 1e-14,
            "{lo} {hi}"
        );
    }
}
