//! The monodromy Φ_y(T) of the shifted system, on N bodies (a const size: the recurrence
//! runs on fixed arrays; [`super::dispatch`] picks N, padding with decoupled zero rows).
//!
//! Damping shift x = e^{−στ} y, σ = tr Ĉ / (2n):
//!
//! ```text
//! y'' + D y' + (K₀ + Σ_c (k̂_c(τ) − 1) w_c w_cᵀ) y = 0,   D = Ĉ − 2σI,
//! K₀ = K̂_s + Σ_{series c} w_c w_cᵀ + Σ_{constant c} k̂_c w_c w_cᵀ − σĈ + σ²I
//! ```
//!
//! (tr D = 0, so det Φ_y = 1: Liouville). On each segment the piecewise meshes are constant
//! and are folded into K₀. Where no series mesh remains the segment's propagator is the
//! exact matrix exponential (scaling and squaring of one converged Taylor step), cached
//! for repeated segments (same pieces, bitwise-same length). Otherwise a variable-order
//! Taylor series per step, with τ = τ₀ + h s and Y_m the coefficients (in s) of the
//! propagator columns:
//!
//! ```text
//! (m+1)(m+2) Y_{m+2} = −(m+1) h D Y_{m+1} − h² K₀ Y_m − Σ_c w_c Σ_{i=0}^{m} κ_{c,i} (w_c·Y_{m−i})
//! κ_{c,i} = h² Σ_j a_j (jΩ_c h)^i / i! cos(jΩ_c τ₀ + φ_j − 2πjγ_c + iπ/2)
//! ```
//!
//! (each mesh rank one: its convolution is a scalar one per column, with its own Ω_c),
//! summed until the last two terms fall below the step's share of the tolerance; the step
//! from ω_eff = sqrt(λ_max) + ‖D‖_F + max_c j_max Ω_c, ω_eff h ≈ 3.5.
//!
//! Running scale: Φ_y(T) grows like e^{σT} ρ_x (ρ_y ≥ 1 since det Φ_y = 1), which leaves the
//! double range on long periods (a 101-cycle period of a free reducer at 300 rpm: σT ≈ 777).
//! The product is kept as Φ_y = 2^E Φ̃: whenever its largest entry exceeds 2^RESCALE_EXP,
//! Φ̃ is divided by the power of two that brings it to [1, 2) (exact: no rounding, the same
//! bits as the unscaled product while that is finite) and E grows by it.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::segments::Segments;
use super::system::{FloquetSystem, MeshProfile};
use std::collections::HashMap;
use std::f64::consts::PI;
use strutt_model::Harmonic;

/// Highest Taylor order.
pub(crate) const P_MAX: usize = 60;
/// Lowest order at which the convergence test may stop the series.
const P_MIN: usize = 8;
/// Target scaled step ω_eff h.
pub(crate) const RHO_TARGET: f64 = 3.5;
/// Fraction of the tolerance given to truncation.
const TRUNCATION_SHARE: f64 = 0.1;
/// Relative size (to the step budget) below which a stiffness Taylor coefficient is dropped.
const KAPPA_NEGLIGIBLE: f64 = 1e-6;
/// 1/(i+1) for the Taylor coefficients of the stiffness (a multiplication in the serial
/// recurrence instead of a division).
const RECIP: [f64; P_MAX + 1] = {
    let mut r = [0.0; P_MAX + 1];
    let mut i = 0;
    while i <= P_MAX {
        r[i] = 1.0 / (i + 1) as f64;
        i += 1;
    }
    r
};
/// Most squarings of one exponential (2^60 sub-steps).
pub(crate) const MAX_SQUARINGS: u32 = 60;
/// Largest entry (as a binary exponent) the running product may reach before it is
/// rescaled: 2^400 ≈ 2.6e120 keeps the sums of squares of the spectrum code (‖Φ‖_F², up to
/// 64² entries) and one more segment's growth far from overflow.
const RESCALE_EXP: i32 = 400;

/// A series mesh at this speed: w, Ω_c and the harmonics with phases φ_j − 2πjγ_c.
struct Trig<const N: usize> {
    w: [f64; N],
    omega: f64,
    harms: Vec<Harmonic>,
}

/// Work areas of the kernel on N bodies (S = 2N state columns); allocated once per
/// workspace and size, reused by every point.
pub(crate) struct Work<const N: usize, const S: usize> {
    y: Vec<[[f64; S]; N]>,
    p: Vec<[[f64; S]; P_MAX + 2]>,
    kap: Vec<[f64; P_MAX + 1]>,
    kap_len: Vec<usize>,
    trig: Vec<Trig<N>>,
    cache: HashMap<(u64, u64), usize>,
    exps: Vec<[[f64; S]; S]>,
    /// ln |det| of each cached exponential, as measured on its unsquared step.
    exps_ld: Vec<f64>,
    pw_w: Vec<[f64; N]>,
}

impl<const N: usize, const S: usize> Work<N, S> {
    pub(crate) fn new() -> Self {
        Work {
            y: vec![[[0.0; S]; N]; P_MAX + 2],
            p: Vec::new(),
            kap: Vec::new(),
            kap_len: Vec::new(),
            trig: Vec::new(),
            cache: HashMap::new(),
            exps: Vec::new(),
            exps_ld: Vec::new(),
            pw_w: Vec::new(),
        }
    }
}

/// What one monodromy computation returns besides Φ_y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MonoStats {
    /// Taylor steps plus squarings.
    pub steps: usize,
    /// Σ ln |det S_k| over the segment propagators (0 ideally).
    pub log_det_steps: f64,
    /// Exponentials reused from the cache.
    pub reused: usize,
    /// E of the running scale: Φ_y(T) = 2^E × the matrix written out (0 while the product
    /// stays below 2^RESCALE_EXP).
    pub log2_scale: i32,
}

fn to_arr<const N: usize>(a: &[Vec<f64>], n: usize) -> [[f64; N]; N] {
    let mut m = [[0.0; N]; N];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = a[i][j];
        }
    }
    m
}

fn vec_arr<const N: usize>(v: &[f64]) -> [f64; N] {
    let mut a = [0.0; N];
    a[..v.len()].copy_from_slice(v);
    a
}

/// The step-size frequency ω_eff at `period` (see the module docs).
pub(crate) fn omega_eff(sys: &FloquetSystem, lambda_max: f64, period: f64) -> f64 {
    let s = sys.sigma();
    let mut dn = 0.0;
    for i in 0..sys.n {
        for j in 0..sys.n {
            let v = sys.c[i][j] - if i == j { 2.0 * s } else { 0.0 };
            dn += v * v;
        }
    }
    let jw = sys
        .meshes
        .iter()
        .enumerate()
        .map(|(k, m)| f64::from(m.profile.max_order()) * sys.mesh_omega(k, period))
        .fold(0.0, f64::max);
    lambda_max.max(0.0).sqrt() + dn.sqrt() + jw
}

/// Φ_y(T) of `sys` at `period`, written row-major into `out` (2n × 2n); `segs` built for
/// this period. `steps`: a forced total step count (over the period), else from ω_eff.
#[allow(clippy::too_many_arguments)]
pub(crate) fn monodromy<const N: usize, const S: usize>(
    sys: &FloquetSystem,
    period: f64,
    weff: f64,
    tolerance: f64,
    steps: Option<usize>,
    segs: &Segments,
    wk: &mut Work<N, S>,
    out: &mut Vec<f64>,
) -> MonoStats {
    let n = sys.n;
    let sigma = sys.sigma();
    // D and the base K₀.
    let mut d = to_arr::<N>(&sys.c, n);
    let mut k0 = to_arr::<N>(&sys.k_springs, n);
    for i in 0..n {
        d[i][i] -= 2.0 * sigma;
        k0[i][i] += sigma * sigma;
        for j in 0..n {
            k0[i][j] -= sigma * sys.c[i][j];
        }
    }
    wk.trig.clear();
    wk.pw_w.clear();
    for (k, m) in sys.meshes.iter().enumerate() {
        let w = vec_arr::<N>(&m.w);
        let base = match &m.profile {
            MeshProfile::Constant(v) => *v,
            MeshProfile::Pieces { .. } => {
                wk.pw_w.push(w);
                0.0
            }
            MeshProfile::Harmonics(h) => {
                let gamma = m.phase;
                wk.trig.push(Trig {
                    w,
                    omega: sys.mesh_omega(k, period),
                    harms: h
                        .iter()
                        .map(|h| Harmonic {
                            phase: h.phase - 2.0 * PI * f64::from(h.order) * gamma,
                            ..*h
                        })
                        .collect(),
                });
                1.0
            }
        };
        for i in 0..N {
            for j in 0..N {
                k0[i][j] += base * w[i] * w[j];
            }
        }
    }
    let nt = wk.trig.len();
    if wk.p.len() < nt {
        wk.p.resize(nt, [[0.0; S]; P_MAX + 2]);
        wk.kap.resize(nt, [0.0; P_MAX + 1]);
        wk.kap_len.resize(nt, 0);
    }
    wk.cache.clear();
    let mut nexp = 0usize;
    let eps_per_length = tolerance * TRUNCATION_SHARE / period;
    let mut phi = identity::<S>();
    let mut stats = MonoStats {
        steps: 0,
        log_det_steps: 0.0,
        reused: 0,
        log2_scale: 0,
    };
    let npw = segs.pw.len();
    let mut step = [[0.0; S]; S];
    let mut tmp = [[0.0; S]; S];
    for sidx in 0..segs.count() {
        let t0 = segs.t0[sidx];
        let len = segs.len[sidx];
        let n_auto = ((weff * len / RHO_TARGET).ceil() as usize).max(1);
        let nsteps = match steps {
            Some(total) => ((total as f64 * len / period).round() as usize).max(1),
            None => n_auto,
        };
        let cacheable = nt == 0;
        if cacheable
            && let Some(key) = segs.key[sidx]
            && let Some(&e) = wk.cache.get(&(key, len.to_bits()))
        {
            mul_into(&wk.exps[e], &phi, &mut tmp);
            phi = tmp;
            rescale(&mut phi, &mut stats.log2_scale);
            stats.reused += 1;
            // The same ln |det| as the segment's first occurrence: measured on the unsquared
            // step (the squared exponential of a long segment is ill-conditioned where a
            // mode decays strongly over it, and its eliminated determinant carries that).
            stats.log_det_steps += wk.exps_ld[e];
            continue;
        }
        // K₀ on this segment: the piecewise meshes at their pieces.
        let mut k0s = k0;
        for (q, &k) in segs.pw.iter().enumerate() {
            let MeshProfile::Pieces { values, .. } = &sys.meshes[k].profile else {
                unreachable!()
            };
            let v = values[segs.pieces[sidx * npw + q] as usize];
            let w = &wk.pw_w[q];
            for i in 0..N {
                for j in 0..N {
                    k0s[i][j] += v * w[i] * w[j];
                }
            }
        }
        if nt == 0 {
            // exp(A L) = exp(A L / 2^q)^(2^q), 2^q ≥ n.
            let q = ((nsteps as f64).log2().ceil().max(0.0) as u32).min(MAX_SQUARINGS);
            let sub = 2f64.powi(q as i32);
            let h = len / sub;
            taylor_step(wk, &d, &k0s, t0, h, eps_per_length * h, &mut step);
            let ld = det(&step).abs().ln() * sub;
            for _ in 0..q {
                mul_into(&step, &step, &mut tmp);
                step = tmp;
            }
            mul_into(&step, &phi, &mut tmp);
            phi = tmp;
            rescale(&mut phi, &mut stats.log2_scale);
            stats.steps += 1 + q as usize;
            stats.log_det_steps += ld;
            if let Some(key) = segs.key[sidx] {
                if nexp == wk.exps.len() {
                    wk.exps.push(step);
                    wk.exps_ld.push(ld);
                } else {
                    wk.exps[nexp] = step;
                    wk.exps_ld[nexp] = ld;
                }
                wk.cache.insert((key, len.to_bits()), nexp);
                nexp += 1;
            }
        } else {
            let h = len / nsteps as f64;
            for i in 0..nsteps {
                taylor_step(
                    wk,
                    &d,
                    &k0s,
                    t0 + i as f64 * h,
                    h,
                    eps_per_length * h,
                    &mut step,
                );
                stats.log_det_steps += det(&step).abs().ln();
                mul_into(&step, &phi, &mut tmp);
                phi = tmp;
                rescale(&mut phi, &mut stats.log2_scale);
            }
            stats.steps += nsteps;
        }
    }
    // The real 2n × 2n block (rows/columns 0..n and N..N+n).
    let m = 2 * n;
    out.clear();
    out.resize(m * m, 0.0);
    let idx = |i: usize| if i < n { i } else { N + i - n };
    for i in 0..m {
        for j in 0..m {
            out[i * m + j] = phi[idx(i)][idx(j)];
        }
    }
    stats
}

/// One Taylor step of y'' + D y' + (K₀ + Σ (k̂_c − 1) w wᵀ) y = 0 over [τ₀, τ₀ + h):
/// the S × S propagator in `out`, the order used returned.
fn taylor_step<const N: usize, const S: usize>(
    wk: &mut Work<N, S>,
    d: &[[f64; N]; N],
    k0: &[[f64; N]; N],
    tau0: f64,
    h: f64,
    eps: f64,
    out: &mut [[f64; S]; S],
) -> usize {
    let nt = wk.trig.len();
    let h2 = h * h;
    let mut dh = *d;
    let mut k0h = *k0;
    for i in 0..N {
        for j in 0..N {
            dh[i][j] *= h;
            k0h[i][j] *= h2;
        }
    }
    let negligible = KAPPA_NEGLIGIBLE * eps;
    // κ_{c,i}: Taylor coefficients (in s) of h²(k̂_c − 1) on the step.
    for c in 0..nt {
        let kap = &mut wk.kap[c];
        let tr = &wk.trig[c];
        let mut len = 1usize;
        kap[0] = 0.0;
        let mut filled = 1usize;
        for hm in &tr.harms {
            let j = f64::from(hm.order);
            let theta = j * tr.omega * h;
            // d^i/ds^i cos(φ₀ + θ s) at s = 0: θ^i cos(φ₀ + iπ/2), cycle (c, −s, −c, s).
            let (s, co) = (j * tr.omega * tau0 + hm.phase).sin_cos();
            let cyc = [co, -s, -co, s];
            let mut t = hm.amplitude * h2;
            let mut last = P_MAX;
            for i in 0..=P_MAX {
                if i >= filled {
                    kap[i] = 0.0;
                }
                kap[i] += t * cyc[i & 3];
                t *= theta * RECIP[i];
                if t.abs() < negligible && i as f64 >= theta {
                    last = i;
                    break;
                }
            }
            filled = filled.max(last + 1);
            len = len.max(last + 1);
        }
        wk.kap_len[c] = len;
    }
    let inv_h = 1.0 / h;
    // Column col < N: y(0) = e_col, y'(0) = 0; col ≥ N: y(0) = 0, dy/ds(0) = h e_{col−N}.
    let mut y0 = [[0.0; S]; N];
    let mut y1 = [[0.0; S]; N];
    for i in 0..N {
        y0[i][i] = 1.0;
        y1[i][N + i] = h;
    }
    wk.y[0] = y0;
    wk.y[1] = y1;
    for c in 0..nt {
        let w = wk.trig[c].w;
        wk.p[c][0] = project(&w, &y0);
        wk.p[c][1] = project(&w, &y1);
    }
    let mut sum = [[0.0f64; S]; N];
    let mut dsum = [[0.0f64; S]; N];
    for i in 0..N {
        for col in 0..S {
            sum[i][col] = y0[i][col] + y1[i][col];
            dsum[i][col] = y1[i][col];
        }
    }
    let mut order = 1;
    let mut prev_tail = f64::INFINITY;
    for m in 0..P_MAX {
        let k = m + 2;
        let f = -1.0 / ((m + 1) * (m + 2)) as f64;
        let mf = (m + 1) as f64;
        let mut r = [[0.0f64; S]; N];
        {
            let (ya, yb) = (&wk.y[m + 1], &wk.y[m]);
            for i in 0..N {
                let mut acc = [0.0f64; S];
                for l in 0..N {
                    let a = mf * dh[i][l];
                    let b = k0h[i][l];
                    for col in 0..S {
                        acc[col] += a * ya[l][col] + b * yb[l][col];
                    }
                }
                r[i] = acc;
            }
        }
        // Σ_i κ_{c,i} (w_c·Y_{m−i}) per series mesh, added as w_c times it.
        let mut c = 0;
        while c < nt {
            let mut conv = [0.0f64; S];
            if c + 1 < nt {
                // Two meshes at once (independent accumulators: twice the lanes per pass).
                let mut conv2 = [0.0f64; S];
                let top = m.min(wk.kap_len[c] - 1).min(wk.kap_len[c + 1] - 1);
                let (ka, kb) = (&wk.kap[c], &wk.kap[c + 1]);
                let (pa, pb) = (&wk.p[c], &wk.p[c + 1]);
                for (((a, b), x), y) in ka[..=top]
                    .iter()
                    .zip(&kb[..=top])
                    .zip(pa[m - top..=m].iter().rev())
                    .zip(pb[m - top..=m].iter().rev())
                {
                    for col in 0..S {
                        conv[col] += a * x[col];
                        conv2[col] += b * y[col];
                    }
                }
                // The longer series' remaining terms.
                for (cc, acc) in [(c, &mut conv), (c + 1, &mut conv2)] {
                    let t = m.min(wk.kap_len[cc] - 1);
                    for i in top + 1..=t {
                        let kv = wk.kap[cc][i];
                        let pp = &wk.p[cc][m - i];
                        for col in 0..S {
                            acc[col] += kv * pp[col];
                        }
                    }
                }
                let (wa, wb) = (&wk.trig[c].w, &wk.trig[c + 1].w);
                for i in 0..N {
                    let (x, y) = (wa[i], wb[i]);
                    for col in 0..S {
                        r[i][col] += x * conv[col] + y * conv2[col];
                    }
                }
                c += 2;
                continue;
            }
            let top = m.min(wk.kap_len[c] - 1);
            for (kv, pp) in wk.kap[c][..=top]
                .iter()
                .zip(wk.p[c][m - top..=m].iter().rev())
            {
                for col in 0..S {
                    conv[col] += kv * pp[col];
                }
            }
            let w = &wk.trig[c].w;
            for i in 0..N {
                let wi = w[i];
                for col in 0..S {
                    r[i][col] += wi * conv[col];
                }
            }
            c += 1;
        }
        let kf = k as f64;
        // Per-column accumulators (independent adds).
        let mut ayc = [0.0f64; S];
        for i in 0..N {
            for col in 0..S {
                let v = r[i][col] * f;
                r[i][col] = v;
                sum[i][col] += v;
                dsum[i][col] += kf * v;
                ayc[col] += v.abs();
            }
        }
        let ay: f64 = ayc.iter().sum();
        for c in 0..nt {
            let w = wk.trig[c].w;
            wk.p[c][k] = project(&w, &r);
        }
        wk.y[k] = r;
        order = k;
        // Error of the last two terms in Φ: |Y_k| in the position rows, k|Y_k|/h in the
        // velocity rows.
        let tail_k = ay * (1.0 + kf * inv_h);
        if k >= P_MIN && tail_k + prev_tail <= eps {
            break;
        }
        prev_tail = tail_k;
    }
    for i in 0..N {
        for col in 0..S {
            out[i][col] = sum[i][col];
            out[N + i][col] = dsum[i][col] * inv_h;
        }
    }
    order
}

/// w·Y per column.
#[inline(always)]
fn project<const N: usize, const S: usize>(w: &[f64; N], y: &[[f64; S]; N]) -> [f64; S] {
    let mut p = [0.0; S];
    for i in 0..N {
        let wi = w[i];
        for col in 0..S {
            p[col] += wi * y[i][col];
        }
    }
    p
}

#[inline]
fn mul_into<const S: usize>(a: &[[f64; S]; S], b: &[[f64; S]; S], c: &mut [[f64; S]; S]) {
    for i in 0..S {
        let mut row = [0.0; S];
        for k in 0..S {
            let aik = a[i][k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..S {
                row[j] += aik * b[k][j];
            }
        }
        c[i] = row;
    }
}

/// Φ ← Φ / 2^e, E ← E + e, when the largest entry of Φ exceeds 2^RESCALE_EXP (2^e its
/// binary order: the largest entry lands in [1, 2)). Exact: a power of two.
#[inline]
fn rescale<const S: usize>(phi: &mut [[f64; S]; S], log2_scale: &mut i32) {
    let big = phi.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    // A NaN or infinity is left for the caller's finiteness check.
    if !(big.is_finite() && big > f64::from_bits(((1023 + RESCALE_EXP) as u64) << 52)) {
        return;
    }
    // Binary exponent of big (normal: big > 2^400).
    let e = ((big.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    // 2^−e built from its bits (exact).
    let f = f64::from_bits(((1023 - e) as u64) << 52);
    for v in phi.iter_mut().flatten() {
        *v *= f;
    }
    *log2_scale += e;
}

fn identity<const S: usize>() -> [[f64; S]; S] {
    let mut m = [[0.0; S]; S];
    for (i, r) in m.iter_mut().enumerate() {
        r[i] = 1.0;
    }
    m
}

/// Determinant by Gaussian elimination with partial pivoting.
fn det<const S: usize>(a: &[[f64; S]; S]) -> f64 {
    let mut m = *a;
    let mut det = 1.0;
    for k in 0..S {
        let mut p = k;
        for i in k + 1..S {
            if m[i][k].abs() > m[p][k].abs() {
                p = i;
            }
        }
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        det *= m[k][k];
        for i in k + 1..S {
            let f = m[i][k] / m[k][k];
            for j in k..S {
                m[i][j] -= f * m[k][j];
            }
        }
    }
    det
}
