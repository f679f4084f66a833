//! Exact periodic orbits of piecewise-linear meshes by shooting on the closed-form flow
//! (docs/theory.md §3).
//!
//! With a piecewise-constant stiffness (the rectangular spur mesh, or a constant one) and the
//! dead zone f, the equation x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η_n n²Ω² sin(nΩτ + ψ_n) is, between
//! switching instants, the constant-coefficient equation
//!
//! ```text
//! x'' + 2ζx' + K x = C + Σ_n A_n sin(w_n τ + ψ_n),   A_n = η_n n² Ω², w_n = nΩ,
//! K = k_i, C = F̄ + k_i b   (drive flank, x > b)
//! K = 0,   C = F̄           (teeth separated, |x| ≤ b)
//! K = k_i, C = F̄ − k_i b   (back flank, x < −b)
//! ```
//!
//! whose flow over a step h is closed form: y(τ₀ + h) = E(h) (y(τ₀) − y_s(τ₀)) + y_s(τ₀ + h) + c(h),
//! with E(h) = e^{Ah} = e^{−ζh}(ch·I + sh·(A + ζI)) (since (A + ζI)² = (ζ² − K) I),
//! y_s the sinusoidal particular solution (amplitude A_n / (K − w_n² + 2iζw_n)) and c(h) the
//! response to the constant C from rest ((I − E)(C/K, 0) for K > 0; the ramp for K = 0).
//!
//! The stiffness switches are known instants τ = θ_i / Ω; the contact switches x = ±b are
//! located on each closed-form piece: the piece is cut into sub-intervals of at most π/4 of
//! its fastest frequency, a sign change of x ∓ b (or a sign change of x' with the extremum
//! beyond the flank, i.e. a double crossing) brackets the first crossing, and a safeguarded
//! Newton iteration (x' is the exact derivative) locates it to rounding.
//!
//! The monodromy of the orbit is the product of the pieces' E(h). No saltation matrix is
//! needed: at a contact switch the vector field is continuous (f is continuous), so the
//! saltation I + (F⁺ − F⁻) ∇gᵀ / (∇g·F⁻) is the identity; the stiffness switches are at fixed
//! times (no state-dependent switching). Stability comes from
//! `strutt_floquet::analyze_monodromy` (one source of truth); Liouville det Φ = e^{−2ζT} is
//! its free accuracy check.
//!
//! Nothing here is truncated: the only errors are rounding and the Newton tolerance.

use crate::balance::{NewtonOptions, Piece};
use crate::continuation::{self, ContinuationProblem};
use crate::error::HbError;
use crate::frc::{
    Frc, FrcOptions, FrcPoint, LinearPoint, MONITOR_BACK, MONITOR_FLIP, MONITOR_GRAZE,
};
use crate::response::{ContactState, HarmonicAmplitude, OrbitStability, PeriodicResponse};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_floquet::{FloquetOptions, Verdict, analyze_monodromy};
use strutt_model::backlash::Contact;
use strutt_model::{MeshStiffness, Params};

/// Harmonic amplitudes of the exact orbit reported per point (by quadrature of the exact
/// orbit; they are a description of the orbit, not a truncation).
pub const REPORTED_HARMONICS: usize = 32;
/// Cap on contact switches per period (chattering guard).
pub const MAX_SWITCHES: usize = 10_000;
/// Gauss–Legendre nodes per quadrature sub-interval.
const GL_NODES: usize = 16;

/// How a periodic orbit was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolverMethod {
    /// Harmonic balance with H harmonics (smooth stiffness shapes).
    #[default]
    HarmonicBalance,
    /// Shooting on the exact piecewise flow (piecewise-constant stiffness), no truncation.
    PiecewiseExact,
}

impl SolverMethod {
    /// The automatic choice: the exact piecewise flow for piecewise-constant stiffness
    /// (rectangular, or constant), harmonic balance for smooth shapes (cosine κ > 0, Fourier).
    pub fn auto_for(params: &Params) -> Self {
        if PiecewiseMesh::supports(params) {
            SolverMethod::PiecewiseExact
        } else {
            SolverMethod::HarmonicBalance
        }
    }
}

/// Largest turn (rad) of any component of the closed form over one sub-interval of the
/// extremum search: at π/4 a derivative q' of the orbit has at most one interior extremum per
/// sub-interval, so a sign change of q' or a minimum of |q'| towards zero brackets every zero.
pub const EXTREMA_SUB_ANGLE: f64 = PI / 4.0;
/// Floor of the rate that sizes the sub-intervals (an undamped separated flight).
const EXTREMA_MIN_RATE: f64 = 1e-3;

/// The located extrema of one periodic orbit of the exact flow: [min, max] of x, of x' and of
/// the mesh force F / (k_m l_c), each at a segment end (each side of every switch) or at a
/// located zero of its derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitExtrema {
    /// [min, max] of x.
    pub x: [f64; 2],
    /// [min, max] of x' = dx/dτ.
    pub v: [f64; 2],
    /// [min, max] of the mesh force F / (k_m l_c) (0 while the teeth are separated).
    pub force: [f64; 2],
    /// Force values compared (segment ends and located interior extrema).
    pub force_evaluations: usize,
}

impl Default for OrbitExtrema {
    fn default() -> Self {
        let e = [f64::INFINITY, f64::NEG_INFINITY];
        OrbitExtrema {
            x: e,
            v: e,
            force: e,
            force_evaluations: 0,
        }
    }
}

/// One constant-coefficient segment: x'' + 2ζx' + K x = C + forcing.
#[derive(Debug, Clone, Copy)]
struct Seg {
    k: f64,
    c: f64,
}

/// A segment of the orbit as walked: [t0, t1) with its coefficients and start state.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Start τ.
    pub t0: f64,
    /// End τ.
    pub t1: f64,
    /// Mesh stiffness k on the segment.
    pub stiffness: f64,
    /// Contact region.
    pub region: Contact,
    /// State at t0.
    pub y0: [f64; 2],
    k_eff: f64,
    c: f64,
}

/// The piecewise-linear mesh with its closed-form flow (Ω is an argument of every call).
#[derive(Debug, Clone)]
pub struct PiecewiseMesh {
    zeta: f64,
    fbar: f64,
    b: f64,
    /// Stiffness breaks in θ, 0 … 2π.
    breaks: Vec<f64>,
    values: Vec<f64>,
    /// STE (n, η_n n², ψ_n).
    ste: Vec<(f64, f64, f64)>,
    nmax: f64,
}

/// Matrix exponential e^{Ah}, A = [[0, 1], [−K, −2ζ]], closed form.
#[inline]
fn expm(k: f64, zeta: f64, h: f64) -> [[f64; 2]; 2] {
    let delta = zeta * zeta - k;
    let z = delta * h * h;
    // e^{−ζh} ch and e^{−ζh} sh, ch = cosh(√δ h), sh = sinh(√δ h)/√δ (cos/sin for δ < 0).
    let (ech, esh) = if z.abs() < 1e-4 {
        let e = (-zeta * h).exp();
        (
            e * (1.0 + z / 2.0 + z * z / 24.0 + z * z * z / 720.0),
            e * h * (1.0 + z / 6.0 + z * z / 120.0 + z * z * z / 5040.0),
        )
    } else if delta > 0.0 {
        let s = delta.sqrt();
        let (ep, em) = (((s - zeta) * h).exp(), ((-s - zeta) * h).exp());
        (0.5 * (ep + em), 0.5 * (ep - em) / s)
    } else {
        let w = (-delta).sqrt();
        let e = (-zeta * h).exp();
        let (sn, cs) = (w * h).sin_cos();
        (e * cs, e * sn / w)
    };
    [[ech + zeta * esh, esh], [-k * esh, ech - zeta * esh]]
}

#[inline]
fn matmul(a: &[[f64; 2]; 2], b: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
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

/// (1 − e^{−2ζh})/(2ζ) and (h − that)/(2ζ), with series for small 2ζh.
#[inline]
fn ramp(zeta: f64, h: f64) -> (f64, f64) {
    let a = 2.0 * zeta * h;
    if a.abs() < 1e-3 {
        // φ1 = h (1 − a/2 + a²/6 − a³/24), q = h² (1/2 − a/6 + a²/24 − a³/120)
        (
            h * (1.0 - a / 2.0 + a * a / 6.0 - a * a * a / 24.0),
            h * h * (0.5 - a / 6.0 + a * a / 24.0 - a * a * a / 120.0),
        )
    } else {
        let p1 = -(-a).exp_m1() / (2.0 * zeta);
        (p1, (h - p1) / (2.0 * zeta))
    }
}

impl PiecewiseMesh {
    /// Whether `params` has a piecewise-constant stiffness (rectangular, or constant).
    pub fn supports(params: &Params) -> bool {
        match &params.stiffness {
            MeshStiffness::Rectangular { .. } => true,
            MeshStiffness::Cosine { kappa, .. } => *kappa == 0.0,
            MeshStiffness::Fourier { harmonics } => harmonics.iter().all(|h| h.amplitude == 0.0),
            MeshStiffness::Tabulated(t) => t.cached_harmonics().is_empty(),
        }
    }

    /// Set up for `params` (Ω is ignored). Errors for invalid parameters or a stiffness that
    /// is not piecewise constant.
    pub fn new(params: &Params) -> Result<Self, HbError> {
        params.validate("")?;
        if !Self::supports(params) {
            return Err(HbError::InvalidOption {
                field: "stiffness",
                value: format!("{:?}", params.stiffness),
                allowed: "piecewise constant (rectangular, or constant) for the exact flow".into(),
            });
        }
        let (breaks, values) = match params.stiffness.pieces() {
            Some(p) => (p.breaks, p.values),
            None => (vec![0.0, 2.0 * PI], vec![1.0]),
        };
        let ste: Vec<(f64, f64, f64)> = params
            .ste
            .iter()
            .filter(|h| h.amplitude != 0.0)
            .map(|h| {
                let n = h.order as f64;
                (n, h.amplitude * n * n, h.phase)
            })
            .collect();
        let nmax = ste.iter().fold(0.0f64, |m, s| m.max(s.0));
        Ok(PiecewiseMesh {
            zeta: params.zeta,
            fbar: params.fbar,
            b: params.backlash,
            breaks,
            values,
            ste,
            nmax,
        })
    }

    /// The backlash half-width b.
    pub fn backlash(&self) -> f64 {
        self.b
    }

    fn seg(&self, k: f64, region: Contact) -> Seg {
        if self.b == 0.0 {
            return Seg { k, c: self.fbar };
        }
        match region {
            Contact::Drive => Seg {
                k,
                c: self.fbar + k * self.b,
            },
            Contact::Separated => Seg {
                k: 0.0,
                c: self.fbar,
            },
            Contact::Back => Seg {
                k,
                c: self.fbar - k * self.b,
            },
        }
    }

    /// Sinusoidal particular solution (x, x') at τ.
    #[inline]
    fn sinusoid(&self, k: f64, omega: f64, tau: f64) -> [f64; 2] {
        let mut y = [0.0, 0.0];
        for &(n, a, psi) in &self.ste {
            let w = n * omega;
            let amp = a * omega * omega;
            let (dr, di) = (k - w * w, 2.0 * self.zeta * w);
            let d2 = dr * dr + di * di;
            let (zr, zi) = (amp * dr / d2, -amp * di / d2);
            let (s, c) = (w * tau + psi).sin_cos();
            y[0] += zr * s + zi * c;
            y[1] += w * (zr * c - zi * s);
        }
        y
    }

    /// State at t0 + h on a segment starting from y0 at t0, with E(h).
    #[inline]
    fn flow(
        &self,
        s: Seg,
        omega: f64,
        t0: f64,
        y0: &[f64; 2],
        h: f64,
    ) -> ([f64; 2], [[f64; 2]; 2]) {
        let e = expm(s.k, self.zeta, h);
        let p0 = self.sinusoid(s.k, omega, t0);
        let p1 = self.sinusoid(s.k, omega, t0 + h);
        let d = [y0[0] - p0[0], y0[1] - p0[1]];
        let mut y = [
            e[0][0] * d[0] + e[0][1] * d[1] + p1[0],
            e[1][0] * d[0] + e[1][1] * d[1] + p1[1],
        ];
        if s.k > 0.0 {
            let xs = s.c / s.k;
            y[0] += xs * (1.0 - e[0][0]);
            y[1] -= xs * e[1][0];
        } else {
            let (p1r, q) = ramp(self.zeta, h);
            y[0] += s.c * q;
            y[1] += s.c * p1r;
        }
        (y, e)
    }

    /// Acceleration x'' at (τ, y) on a segment.
    #[inline]
    fn accel(&self, s: Seg, omega: f64, tau: f64, y: &[f64; 2]) -> f64 {
        let mut f = s.c - s.k * y[0] - 2.0 * self.zeta * y[1];
        for &(n, a, psi) in &self.ste {
            f += a * omega * omega * (n * omega * tau + psi).sin();
        }
        f
    }

    /// (x, x', x'', x''', x'''') at (τ, y) on a segment, from the equation and its time
    /// derivatives: x'' = C − K x − 2ζ x' + f, x''' = −K x' − 2ζ x'' + f',
    /// x'''' = −K x'' − 2ζ x''' + f'', f = Σ A_n sin(w_n τ + ψ_n).
    #[inline]
    fn derivatives(&self, s: Seg, omega: f64, tau: f64, y: &[f64; 2]) -> [f64; 5] {
        let (mut f0, mut f1, mut f2) = (0.0, 0.0, 0.0);
        for &(n, a, psi) in &self.ste {
            let w = n * omega;
            let amp = a * omega * omega;
            let (sn, cs) = (w * tau + psi).sin_cos();
            f0 += amp * sn;
            f1 += amp * w * cs;
            f2 -= amp * w * w * sn;
        }
        let z2 = 2.0 * self.zeta;
        let x2 = s.c - s.k * y[0] - z2 * y[1] + f0;
        let x3 = -s.k * y[1] - z2 * x2 + f1;
        let x4 = -s.k * x2 - z2 * x3 + f2;
        [y[0], y[1], x2, x3, x4]
    }

    /// The located extrema of x, x' and the mesh force over one segment, merged into `ext`.
    ///
    /// Each quantity q (x; x'; F = K x − (C − F̄) + 2ζ x' in contact, 0 separated) is smooth
    /// on the segment, so its extrema are the segment ends or zeros of q'. The segment is cut
    /// into sub-intervals over which every component of the closed form (the free ringing at
    /// √K, the decay rates up to 2ζ, the STE harmonics n Ω) turns by at most
    /// [`EXTREMA_SUB_ANGLE`]; on each, a sign change of q' brackets one zero, and equal signs
    /// with |q'| falling then rising (q'' changing sign towards zero) bracket the minimum of
    /// |q'|, located by Newton on q'' (q''' exact), which is checked for a pair of zeros.
    /// Every zero is located by the safeguarded Newton iteration on the closed form.
    fn segment_extrema(&self, s: &Segment, omega: f64, ext: &mut OrbitExtrema) {
        let len = s.t1 - s.t0;
        if len <= 0.0 {
            return;
        }
        let seg = Seg { k: s.k_eff, c: s.c };
        let separated = s.region == Contact::Separated;
        // The fastest rate of the closed form on the segment.
        let wref = (seg.k.max(0.0).sqrt() + 2.0 * self.zeta)
            .max(self.nmax * omega)
            .max(EXTREMA_MIN_RATE);
        let sub = ((len * wref / EXTREMA_SUB_ANGLE).ceil() as usize).max(1);
        let hl = len / sub as f64;
        let at = |t: f64| {
            let y = self.state_on(s, omega, t);
            self.derivatives(seg, omega, t, &y)
        };
        // Derivative j ≤ 3 of quantity i: x, x', F = K x − (C − F̄) + 2ζ x'.
        let z2 = 2.0 * self.zeta;
        let q = |i: usize, j: usize, d: &[f64; 5]| -> f64 {
            match i {
                0 => d[j],
                1 => d[j + 1],
                _ => {
                    let lin = seg.k * d[j] + z2 * d[j + 1];
                    if j == 0 {
                        lin - (seg.c - self.fbar)
                    } else {
                        lin
                    }
                }
            }
        };
        let quantities = if separated { 2 } else { 3 };
        let take = |i: usize, v: f64, ext: &mut OrbitExtrema| {
            let r = match i {
                0 => &mut ext.x,
                1 => &mut ext.v,
                _ => {
                    ext.force_evaluations += 1;
                    &mut ext.force
                }
            };
            r[0] = r[0].min(v);
            r[1] = r[1].max(v);
        };
        if separated {
            // F = 0 while the teeth are apart.
            take(2, 0.0, ext);
        }
        let mut da = at(s.t0);
        for i in 0..quantities {
            take(i, q(i, 0, &da), ext);
        }
        for j in 0..sub {
            let a = s.t0 + j as f64 * hl;
            let b = if j + 1 == sub { s.t1 } else { a + hl };
            let db = at(b);
            for i in 0..quantities {
                take(i, q(i, 0, &db), ext);
                let (ga, gb) = (q(i, 1, &da), q(i, 1, &db));
                // Zero of q' on [lo, hi] with σ q' ≤ 0 at lo and > 0 at hi.
                let zero = |sigma: f64, lo: f64, hi: f64| {
                    self.newton_root(
                        |t| {
                            let d = at(t);
                            (sigma * q(i, 1, &d), sigma * q(i, 2, &d))
                        },
                        lo,
                        hi,
                    )
                };
                if ga * gb < 0.0 {
                    let r = zero(if ga < 0.0 { 1.0 } else { -1.0 }, a, b);
                    take(i, q(i, 0, &at(r)), ext);
                } else {
                    let sg = if ga != 0.0 { ga.signum() } else { gb.signum() };
                    if sg != 0.0 && sg * q(i, 2, &da) < 0.0 && sg * q(i, 2, &db) > 0.0 {
                        // |q'| has an interior minimum: locate q'' = 0 there.
                        let tm = self.newton_root(
                            |t| {
                                let d = at(t);
                                (sg * q(i, 2, &d), sg * q(i, 3, &d))
                            },
                            a,
                            b,
                        );
                        if sg * q(i, 1, &at(tm)) < 0.0 {
                            let r1 = zero(-sg, a, tm);
                            let r2 = zero(sg, tm, b);
                            take(i, q(i, 0, &at(r1)), ext);
                            take(i, q(i, 0, &at(r2)), ext);
                        }
                    }
                }
            }
            da = db;
        }
    }

    /// The located extrema of x, x' and the mesh force over the walked segments of a period.
    pub fn extrema_of(&self, omega: f64, segs: &[Segment]) -> OrbitExtrema {
        let mut ext = OrbitExtrema::default();
        for s in segs {
            self.segment_extrema(s, omega, &mut ext);
        }
        ext
    }

    /// The located extrema of the exact orbit through y₀ at Ω.
    pub fn extrema(&self, omega: f64, y0: [f64; 2]) -> Result<OrbitExtrema, HbError> {
        let mut segs: Vec<Segment> = Vec::new();
        self.walk(omega, y0, true, |s| segs.push(*s))?;
        Ok(self.extrema_of(omega, &segs))
    }

    fn region_of(&self, y: &[f64; 2]) -> Contact {
        if self.b == 0.0 {
            return Contact::Drive;
        }
        let x = y[0];
        if x > self.b || (x == self.b && y[1] > 0.0) {
            Contact::Drive
        } else if x < -self.b || (x == -self.b && y[1] < 0.0) {
            Contact::Back
        } else {
            Contact::Separated
        }
    }

    /// Exit conditions of a region: (level, σ, region entered), g = σ (x − level) > 0 inside.
    fn exits(&self, region: Contact) -> ([(f64, f64, Contact); 2], usize) {
        let b = self.b;
        match region {
            Contact::Drive => ([(b, 1.0, Contact::Separated), (0.0, 0.0, region)], 1),
            Contact::Back => ([(-b, -1.0, Contact::Separated), (0.0, 0.0, region)], 1),
            Contact::Separated => ([(b, -1.0, Contact::Drive), (-b, 1.0, Contact::Back)], 2),
        }
    }

    /// First exit from `region` within (0, len] of the segment from (t0, y0): (h, region).
    #[allow(clippy::too_many_arguments)]
    fn find_exit(
        &self,
        s: Seg,
        region: Contact,
        omega: f64,
        t0: f64,
        y0: &[f64; 2],
        len: f64,
    ) -> Option<(f64, Contact)> {
        if self.b == 0.0 {
            return None;
        }
        let (ex, n_ex) = self.exits(region);
        let wref = (s.k.max(0.0).sqrt())
            .max(self.nmax * omega)
            .max(2.0 * self.zeta)
            .max(1e-3);
        let hs = (0.25 * PI / wref).min(len);
        let m = ((len / hs).ceil() as usize).max(1);
        let state = |h: f64| self.flow(s, omega, t0, y0, h).0;
        let mut h_prev = 0.0;
        let mut y_prev = *y0;
        for j in 1..=m {
            let h1 = if j == m {
                len
            } else {
                len * j as f64 / m as f64
            };
            let y1 = state(h1);
            let mut best: Option<(f64, Contact)> = None;
            for &(level, sigma, to) in &ex[..n_ex] {
                let g1 = sigma * (y1[0] - level);
                let gd0 = sigma * y_prev[1];
                let gd1 = sigma * y1[1];
                let mut hi = None;
                if g1 < 0.0 {
                    hi = Some(h1);
                } else if gd0 < 0.0 && gd1 > 0.0 {
                    // g has a minimum inside: locate g' = σ x' = 0, check g there.
                    let hm = self.newton_root(
                        |h| {
                            let y = state(h);
                            (sigma * y[1], sigma * self.accel(s, omega, t0 + h, &y))
                        },
                        h_prev,
                        h1,
                    );
                    let ym = state(hm);
                    if sigma * (ym[0] - level) < 0.0 {
                        hi = Some(hm);
                    }
                }
                if let Some(hi) = hi {
                    // g(h_prev) ≥ 0 (inside), g(hi) < 0.
                    let r = self.newton_root(
                        |h| {
                            let y = state(h);
                            (-(sigma * (y[0] - level)), -(sigma * y[1]))
                        },
                        h_prev,
                        hi,
                    );
                    if best.is_none_or(|(hb, _)| r < hb) {
                        best = Some((r, to));
                    }
                }
            }
            if best.is_some() {
                return best;
            }
            h_prev = h1;
            y_prev = y1;
        }
        None
    }

    /// Root of f on [a, c] with f(a) ≤ 0 < f(c) (f returns (value, derivative)):
    /// Newton steps kept inside the bracket, bisection otherwise.
    fn newton_root(&self, f: impl Fn(f64) -> (f64, f64), a: f64, c: f64) -> f64 {
        let (mut lo, mut hi) = (a, c);
        let mut h = c;
        let mut fh = f(h);
        for _ in 0..100 {
            if fh.0 == 0.0 {
                return h;
            }
            if fh.0 < 0.0 {
                lo = h;
            } else {
                hi = h;
            }
            let mut next = h - fh.0 / fh.1;
            if !(next > lo && next < hi && next.is_finite()) {
                next = 0.5 * (lo + hi);
            }
            if (next - h).abs() <= 4.0 * f64::EPSILON * (1.0 + h.abs())
                || hi - lo <= 4.0 * f64::EPSILON * (1.0 + hi.abs())
            {
                return hi.min(next.max(lo));
            }
            h = next;
            fh = f(h);
        }
        h
    }

    /// Walk one period from y0 at τ = 0: the state at T and the monodromy (product of the
    /// pieces' exponentials), calling `on_seg` for every segment. With `contact = false`
    /// the teeth are kept in drive-side contact all period (the linear full-contact orbit).
    pub fn walk(
        &self,
        omega: f64,
        y0: [f64; 2],
        contact: bool,
        mut on_seg: impl FnMut(&Segment),
    ) -> Result<([f64; 2], [[f64; 2]; 2]), HbError> {
        let mut m = [[1.0, 0.0], [0.0, 1.0]];
        let mut y = y0;
        let mut region = if contact {
            self.region_of(&y)
        } else {
            Contact::Drive
        };
        let mut switches = 0;
        let n = self.values.len();
        let period = 2.0 * PI / omega;
        let mut t = 0.0;
        for i in 0..n {
            let tb = if i + 1 == n {
                period
            } else {
                self.breaks[i + 1] / omega
            };
            let k = self.values[i];
            loop {
                let s = self.seg(k, region);
                let exit = if contact {
                    self.find_exit(s, region, omega, t, &y, tb - t)
                } else {
                    None
                };
                let (h, next) = match exit {
                    Some((h, r)) if t + h < tb => (h, Some(r)),
                    _ => (tb - t, None),
                };
                let (y1, e) = self.flow(s, omega, t, &y, h);
                on_seg(&Segment {
                    t0: t,
                    t1: t + h,
                    stiffness: k,
                    region,
                    y0: y,
                    k_eff: s.k,
                    c: s.c,
                });
                m = matmul(&e, &m);
                y = y1;
                match next {
                    Some(r) => {
                        // On the flank exactly (the crossing is located to rounding).
                        y[0] = match (region, r) {
                            (Contact::Drive, _) | (_, Contact::Drive) => self.b,
                            _ => -self.b,
                        };
                        region = r;
                        t += h;
                        switches += 1;
                        if switches > MAX_SWITCHES {
                            return Err(HbError::NonFinite {
                                omega,
                                what: format!(
                                    "more than {MAX_SWITCHES} contact switches in one period (chattering)"
                                ),
                            });
                        }
                    }
                    None => {
                        t = tb;
                        break;
                    }
                }
            }
        }
        if !(y[0].is_finite() && y[1].is_finite()) {
            return Err(HbError::NonFinite {
                omega,
                what: "the exact flow overflowed".into(),
            });
        }
        Ok((y, m))
    }

    /// State of a segment at τ ∈ [t0, t1].
    pub fn state_on(&self, seg: &Segment, omega: f64, tau: f64) -> [f64; 2] {
        let s = Seg {
            k: seg.k_eff,
            c: seg.c,
        };
        self.flow(s, omega, seg.t0, &seg.y0, tau - seg.t0).0
    }

    /// The periodic orbit of the full-contact (linear) drive: y₀ = (I − Φ)⁻¹ P(0), exact.
    pub fn linear_orbit(&self, omega: f64) -> Result<[f64; 2], HbError> {
        let (p0, m) = self.walk(omega, [0.0, 0.0], false, |_| {})?;
        let (a, b, c, d) = (1.0 - m[0][0], -m[0][1], -m[1][0], 1.0 - m[1][1]);
        let det = a * d - b * c;
        if det == 0.0 || !det.is_finite() {
            return Err(HbError::NonFinite {
                omega,
                what: "I − Φ is singular (a multiplier at +1)".into(),
            });
        }
        Ok([(d * p0[0] - b * p0[1]) / det, (a * p0[1] - c * p0[0]) / det])
    }

    /// Residual P(y₀) − y₀ and its Jacobian Φ − I.
    pub fn residual(&self, omega: f64, y0: [f64; 2]) -> Result<([f64; 2], [[f64; 2]; 2]), HbError> {
        let (y1, m) = self.walk(omega, y0, true, |_| {})?;
        Ok((
            [y1[0] - y0[0], y1[1] - y0[1]],
            [[m[0][0] - 1.0, m[0][1]], [m[1][0], m[1][1] - 1.0]],
        ))
    }

    /// Scale of the state for convergence tests: 1 + |x_static| + peak forcing response.
    pub fn scale(&self) -> f64 {
        let kmin = self.values.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        1.0 + self.fbar.abs() / kmin + self.b
    }

    /// Newton on P(y₀) = y₀ from `y0` (backtracking when ‖R‖ does not decrease).
    /// Returns the iterations used.
    pub fn newton(
        &self,
        omega: f64,
        y0: &mut [f64; 2],
        opts: &NewtonOptions,
    ) -> Result<usize, HbError> {
        let scale = self.scale();
        let norm = |r: &[f64; 2]| r[0].abs().max(r[1].abs());
        let (mut r, mut j) = self.residual(omega, *y0)?;
        for it in 0..opts.max_iterations {
            let rn = norm(&r);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !(det.is_finite() && det != 0.0) {
                break;
            }
            let dx = [
                -(j[1][1] * r[0] - j[0][1] * r[1]) / det,
                -(j[0][0] * r[1] - j[1][0] * r[0]) / det,
            ];
            let mut lam = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                let trial = [y0[0] + lam * dx[0], y0[1] + lam * dx[1]];
                if let Ok((rt, jt)) = self.residual(omega, trial)
                    && (norm(&rt) < rn || norm(&rt) <= opts.tolerance * scale)
                {
                    accepted = Some((trial, rt, jt));
                    break;
                }
                lam *= 0.5;
            }
            let Some((trial, rt, jt)) = accepted else {
                break;
            };
            *y0 = trial;
            r = rt;
            j = jt;
            let step = lam * norm(&dx);
            if norm(&r) <= opts.tolerance * scale && step <= opts.tolerance.sqrt() * scale {
                return Ok(it + 1);
            }
            if norm(&r) <= 1e-3 * opts.tolerance * scale {
                return Ok(it + 1);
            }
        }
        if norm(&r) <= opts.tolerance * scale {
            return Ok(opts.max_iterations);
        }
        Err(HbError::ShootingFailed {
            omega,
            iterations: opts.max_iterations,
            residual: norm(&r),
        })
    }

    /// Everything about the periodic orbit through y₀ at Ω: extrema, mean, RMS and harmonics
    /// (quadrature on the smooth pieces), contact pieces and fractions, the exact monodromy
    /// and its Floquet verdict, and the mean-force identity check.
    pub fn analyze(
        &self,
        params: &Params,
        omega: f64,
        y0: [f64; 2],
        floquet: &FloquetOptions,
    ) -> Result<PeriodicResponse, HbError> {
        let mut segs: Vec<Segment> = Vec::new();
        let (_, m) = self.walk(omega, y0, true, |s| segs.push(*s))?;
        let period = 2.0 * PI / omega;
        let (gx, gw) = crate::response::gauss_legendre(GL_NODES);
        let nh = REPORTED_HARMONICS;
        let mut sum_x = 0.0;
        let mut sum_x2 = 0.0;
        let mut sum_force = 0.0;
        let mut ca = vec![0.0; nh + 1];
        let mut cb = vec![0.0; nh + 1];
        // Extrema of x, x' and the mesh force F = k f(x) + 2ζ x' (0 while separated),
        // located on the closed form of each segment (ends and zeros of the derivative).
        let ext = self.extrema_of(omega, &segs);
        let mut sep = 0.0;
        let mut back = 0.0;
        let mut pieces: Vec<Piece> = Vec::new();
        let wref = 1.0f64.max(nh as f64 * omega).max(self.nmax * omega);
        for s in &segs {
            let len = s.t1 - s.t0;
            if len <= 0.0 {
                continue;
            }
            match s.region {
                Contact::Separated => sep += len,
                Contact::Back => back += len,
                Contact::Drive => {}
            }
            let (th0, th1) = (s.t0 * omega, s.t1 * omega);
            match pieces.last_mut() {
                Some(p) if p.region == s.region && (p.end - th0).abs() < 1e-12 => p.end = th1,
                _ => pieces.push(Piece {
                    start: th0,
                    end: th1,
                    region: s.region,
                }),
            }
            // Quadrature sub-intervals.
            let sub = ((len * wref / 4.0).ceil() as usize).max(1);
            let hl = len / sub as f64;
            let seg = Seg { k: s.k_eff, c: s.c };
            for j in 0..sub {
                let a = s.t0 + j as f64 * hl;
                let bnd = if j + 1 == sub { s.t1 } else { a + hl };
                // Quadrature on [a, bnd].
                let half = 0.5 * (bnd - a);
                let mid = 0.5 * (bnd + a);
                for (xi, wi) in gx.iter().zip(&gw) {
                    let t = mid + half * xi;
                    let y = self.state_on(s, omega, t);
                    let w = wi * half;
                    sum_x += w * y[0];
                    sum_x2 += w * y[0] * y[0];
                    // k f(x) = K x − (C − F̄) on the segment.
                    sum_force += w * (seg.k * y[0] - (seg.c - self.fbar));
                    let th = omega * t;
                    let (s1, c1) = th.sin_cos();
                    let (mut sk, mut ck) = (s1, c1);
                    for k in 1..=nh {
                        ca[k] += w * y[0] * ck;
                        cb[k] += w * y[0] * sk;
                        let (sn, cn) = (sk * c1 + ck * s1, ck * c1 - sk * s1);
                        sk = sn;
                        ck = cn;
                    }
                }
            }
        }
        let mean = sum_x / period;
        let rms = (sum_x2 / period - mean * mean).max(0.0).sqrt();
        let mean_force = sum_force / period;
        let mut coefficients = vec![0.0; 2 * nh + 1];
        coefficients[0] = mean;
        let mut harmonic_amplitudes = Vec::with_capacity(nh);
        for k in 1..=nh {
            let (a, b) = (2.0 * ca[k] / period, 2.0 * cb[k] / period);
            coefficients[2 * k - 1] = a;
            coefficients[2 * k] = b;
            let (amplitude, phase) = crate::fourier::amplitude_phase(&coefficients, k);
            harmonic_amplitudes.push(HarmonicAmplitude {
                order: k,
                amplitude,
                phase,
            });
        }
        let phi = vec![m[0].to_vec(), m[1].to_vec()];
        let fr =
            analyze_monodromy(&phi, period, -2.0 * self.zeta * period, floquet).map_err(|e| {
                HbError::Floquet {
                    omega,
                    message: e.to_string(),
                }
            })?;
        let stability = OrbitStability {
            stable: fr.verdict == Verdict::Stable,
            verdict: fr.verdict,
            multipliers: fr.multipliers.clone(),
            spectral_radius: fr.spectral_radius,
            instability: fr.instability,
            trace: fr.trace,
            det: fr.det,
            liouville_residual: fr.liouville_residual,
        };
        let (separated_fraction, back_contact_fraction) = (sep / period, back / period);
        let contact = if back > 0.0 {
            ContactState::DoubleSided
        } else if sep > 0.0 {
            ContactState::SingleSided
        } else {
            ContactState::NoImpact
        };
        // Mesh-force statistics of the exact orbit: extrema located above, the mean from the
        // quadrature of k f(x) (the damping force 2ζ x' averages to 0 over a period), the
        // separated fraction from the contact pieces; `samples` counts the evaluations.
        let force = strutt_model::ForceStats {
            min: ext.force[0],
            mean: mean_force,
            max: ext.force[1],
            separation_fraction: sep / period,
            samples: ext.force_evaluations,
        };
        let [xmin, xmax] = ext.x;
        Ok(PeriodicResponse {
            force,
            omega,
            harmonics: nh,
            mean,
            min: xmin,
            max: xmax,
            peak_to_peak: xmax - xmin,
            amplitude: 0.5 * (xmax - xmin),
            velocity_min: ext.v[0],
            velocity_max: ext.v[1],
            rms,
            harmonic_amplitudes,
            contact,
            separated_fraction,
            back_contact_fraction,
            pieces,
            stability,
            mean_force,
            mean_force_residual: (mean_force - params.fbar).abs(),
            truncation_error: 0.0,
            coefficients,
            method: SolverMethod::PiecewiseExact,
            initial_state: Some(y0),
        })
    }

    /// The exact orbit through y₀ at the times `taus` (any order, taken mod T): (x, x').
    pub fn states_at(
        &self,
        omega: f64,
        y0: [f64; 2],
        taus: &[f64],
    ) -> Result<Vec<[f64; 2]>, HbError> {
        let mut segs: Vec<Segment> = Vec::new();
        self.walk(omega, y0, true, |s| segs.push(*s))?;
        let period = 2.0 * PI / omega;
        Ok(taus
            .iter()
            .map(|&t| {
                let t = t.rem_euclid(period);
                let j = segs.partition_point(|s| s.t1 < t).min(segs.len() - 1);
                self.state_on(&segs[j], omega, t)
            })
            .collect())
    }

    /// The exact orbit through y₀ sampled at `n` + 1 equally spaced times: [τ, x, x'].
    pub fn samples(&self, omega: f64, y0: [f64; 2], n: usize) -> Result<Vec<[f64; 3]>, HbError> {
        let mut segs: Vec<Segment> = Vec::new();
        self.walk(omega, y0, true, |s| segs.push(*s))?;
        let period = 2.0 * PI / omega;
        let mut out = Vec::with_capacity(n + 1);
        let mut j = 0;
        for i in 0..=n {
            let t = period * i as f64 / n.max(1) as f64;
            while j + 1 < segs.len() && segs[j].t1 < t {
                j += 1;
            }
            let y = self.state_on(&segs[j], omega, t);
            out.push([t, y[0], y[1]]);
        }
        Ok(out)
    }
}

/// The periodic response at `params.omega` on the exact flow: Newton from the full-contact
/// orbit x = b + y_lin; if that fails, the period map is iterated from it (the exact flow
/// run forward, 2000 periods at most, as a long-time simulation would) and Newton restarted
/// from where it settles.
pub fn periodic_response_exact(
    params: &Params,
    newton: &NewtonOptions,
    floquet: &FloquetOptions,
) -> Result<(PeriodicResponse, usize), HbError> {
    newton.validate()?;
    let mesh = PiecewiseMesh::new(params)?;
    let omega = params.omega;
    let mut y = full_contact_guess(&mesh, omega)?;
    let start = y;
    let iters = match mesh.newton(omega, &mut y, newton) {
        Ok(i) => i,
        Err(first) => {
            y = start;
            let mut settled = false;
            for _ in 0..2000 {
                let (y1, _) = mesh.walk(omega, y, true, |_| {})?;
                let d = (y1[0] - y[0]).abs().max((y1[1] - y[1]).abs());
                y = y1;
                if d <= 1e-6 * mesh.scale() {
                    settled = true;
                    break;
                }
            }
            if !settled {
                return Err(first);
            }
            mesh.newton(omega, &mut y, newton)?
        }
    };
    Ok((mesh.analyze(params, omega, y, floquet)?, iters))
}

fn full_contact_guess(mesh: &PiecewiseMesh, omega: f64) -> Result<[f64; 2], HbError> {
    let y = mesh.linear_orbit(omega)?;
    Ok(y)
}

/// Shooting on the exact flow as a continuation problem in (y₀, Ω); ∂R/∂Ω by central
/// differences of the exact period map (step 1e-6 Ω).
#[derive(Debug, Clone)]
pub struct ExactProblem {
    /// The mesh.
    pub mesh: PiecewiseMesh,
    params: Params,
    floquet: FloquetOptions,
}

impl ExactProblem {
    /// Problem for `params` (Ω free).
    pub fn new(params: &Params, floquet: FloquetOptions) -> Result<Self, HbError> {
        Ok(ExactProblem {
            mesh: PiecewiseMesh::new(params)?,
            params: params.clone(),
            floquet,
        })
    }
}

/// Relative Ω step of the central difference ∂P/∂Ω.
const DOMEGA_REL: f64 = 1e-6;

impl ContinuationProblem for ExactProblem {
    type Point = PeriodicResponse;
    type Error = HbError;
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
        match self.mesh.residual(p, [z[0], z[1]]) {
            Ok((res, _)) => r.copy_from_slice(&res),
            Err(_) => r.fill(f64::NAN),
        }
    }
    fn residual_jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        jz: &mut [f64],
        jp: &mut [f64],
    ) {
        let y0 = [z[0], z[1]];
        match self.mesh.residual(p, y0) {
            Ok((res, j)) => {
                r.copy_from_slice(&res);
                jz.copy_from_slice(&[j[0][0], j[0][1], j[1][0], j[1][1]]);
            }
            Err(_) => {
                r.fill(f64::NAN);
                jz.fill(f64::NAN);
            }
        }
        let dp = DOMEGA_REL * p;
        match (
            self.mesh.walk(p + dp, y0, true, |_| {}),
            self.mesh.walk(p - dp, y0, true, |_| {}),
        ) {
            (Ok((a, _)), Ok((b, _))) => {
                jp[0] = (a[0] - b[0]) / (2.0 * dp);
                jp[1] = (a[1] - b[1]) / (2.0 * dp);
            }
            _ => jp.fill(f64::NAN),
        }
    }
    fn residual_scale(&self, _p: f64) -> f64 {
        self.mesh.scale()
    }
    fn evaluate(&mut self, z: &[f64], p: f64) -> Result<PeriodicResponse, HbError> {
        self.mesh
            .analyze(&self.params, p, [z[0], z[1]], &self.floquet)
    }
    fn monitor_count(&self) -> usize {
        if self.mesh.b > 0.0 { 3 } else { 1 }
    }
    fn monitor(&self, pt: &PeriodicResponse, i: usize) -> f64 {
        let b = self.mesh.b;
        match i {
            MONITOR_FLIP => pt.stability.flip_indicator(),
            MONITOR_GRAZE => pt.min - b,
            MONITOR_BACK => pt.min + b,
            _ => f64::NAN,
        }
    }
}

/// The zero-backlash curve on the exact flow (shifted by b, x = b + y, so that it is
/// comparable with the backlash curve).
pub fn linear_curve_exact(params: &Params, opts: &FrcOptions) -> Result<Vec<LinearPoint>, HbError> {
    let n = opts.linear_points.max(2);
    let p0 = Params {
        backlash: 0.0,
        ..params.clone()
    };
    let mesh = PiecewiseMesh::new(&p0)?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let w = opts.omega_min + (opts.omega_max - opts.omega_min) * i as f64 / (n - 1) as f64;
        let y0 = mesh.linear_orbit(w)?;
        let mut segs: Vec<Segment> = Vec::new();
        mesh.walk(w, y0, false, |s| segs.push(*s))?;
        // Extrema by the same located search as `analyze`.
        let [lo, hi] = mesh.extrema_of(w, &segs).x;
        out.push(LinearPoint {
            omega: w,
            amplitude: 0.5 * (hi - lo),
            xmax: hi + params.backlash,
            xmin: lo + params.backlash,
        });
    }
    Ok(out)
}

/// The frequency-response curve on the exact flow (pseudo-arclength continuation of the
/// shooting problem), every point with its exact monodromy, verdict and contact state.
/// `opts.harmonics` is not used (nothing is truncated).
pub fn frequency_response_exact(params: &Params, opts: &FrcOptions) -> Result<Frc, HbError> {
    params.validate("")?;
    opts.validate()?;
    let mut opts = *opts;
    let linear = linear_curve_exact(params, &opts)?;
    let peak = linear.iter().fold(0.0f64, |m, p| m.max(p.amplitude));
    let mut q = ExactProblem::new(params, opts.floquet)?;
    if opts.continuation.z_scale == 0.0 {
        // y₀ = (x, x') at τ = 0: x' is of order ω_response · amplitude, ≈ amplitude.
        opts.continuation.z_scale = if peak > 0.0 { peak } else { 1.0 };
    }
    if opts.continuation.p_scale == 0.0 {
        opts.continuation.p_scale = opts.omega_max - opts.omega_min;
    }
    opts.continuation.validate()?;
    let mut z0 = full_contact_guess(&q.mesh, opts.omega_min)?;
    if q.mesh.b > 0.0 {
        // Newton at the start (the continuation's own start corrector takes it from here).
        let _ = q.mesh.newton(opts.omega_min, &mut z0, &opts.newton);
    }
    let br = continuation::continue_branch(
        &mut q,
        &z0,
        opts.omega_min,
        opts.omega_max,
        &opts.continuation,
    );
    let (points, folds, pds, grazing) = crate::frc::curve_of(&br);
    let fold_max = |f: fn(&FrcPoint) -> f64| points.iter().map(f).fold(0.0f64, f64::max);
    Ok(Frc {
        harmonics: REPORTED_HARMONICS,
        method: SolverMethod::PiecewiseExact,
        max_truncation_error: 0.0,
        max_mean_force_residual: fold_max(|p| p.mean_force_residual),
        max_liouville_residual: fold_max(|p| p.liouville_residual),
        complete: br.outcome.is_complete(),
        outcome: br.outcome,
        stats: br.stats,
        points,
        folds,
        period_doublings: pds,
        grazing,
        passes: vec![],
        linear: if params.backlash > 0.0 {
            linear
        } else {
            vec![]
        },
        options: opts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_matches_taylor_series() {
        // e^{Ah} by a 60-term Taylor series with scaling and squaring (independent method);
        // tolerance 1e-13 relative to the largest entry.
        for &(k, z, h) in &[
            (1.2, 0.05, 0.7),
            (0.0, 0.05, 3.0),
            (0.8, 1.5, 2.0),
            (1.0, 1.0, 1.3),
            (0.9, 0.0, 5.0),
        ] {
            let e = expm(k, z, h);
            let s = 64.0;
            let a = [[0.0, h / s], [-k * h / s, -2.0 * z * h / s]];
            let mut term = [[1.0, 0.0], [0.0, 1.0]];
            let mut sum = term;
            for n in 1..60 {
                term = matmul(&term, &a);
                for r in 0..2 {
                    for c in 0..2 {
                        term[r][c] /= n as f64;
                        sum[r][c] += term[r][c];
                    }
                }
            }
            for _ in 0..6 {
                sum = matmul(&sum, &sum);
            }
            let big = sum.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for r in 0..2 {
                for c in 0..2 {
                    assert!(
                        (e[r][c] - sum[r][c]).abs() <= 1e-13 * big,
                        "K={k} ζ={z} h={h}: {e:?} vs {sum:?}"
                    );
                }
            }
        }
    }
}
