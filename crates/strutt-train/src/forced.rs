//! The periodic forced response of a gear train with its engaged meshes in contact:
//!
//! ```text
//! M q'' + C q' + K(t) q = Q(t),   Q(t) = T + P p̂ + Σ_m g_m (k_m(t) (e_m(t) − d_m) + c_m e_m'(t))
//! ```
//!
//! (d_m = 2b_m on a back-flank contact, else 0) over the train's common period T, with every
//! extremum located on the solution, never sampled.
//!
//! Coordinates. With mass-normalised coordinates x = M^{1/2} q, the free rotation of a train
//! with no grounded body (x̂ = M^{1/2} z, K z = C z = 0, zᵀ Q = 0) is left out: q = P r with
//! P = M^{−1/2} W, W an orthonormal basis of the complement of x̂ (W = I for a grounded
//! train). Then r'' + Ĉ r' + K̂(t) r = Pᵀ Q(t), Ĉ = Pᵀ C P, K̂ = Pᵀ K P, ĝ_m = Pᵀ g_m, and
//! time is scaled by the highest natural frequency ω_s (τ = ω_s t), so that the state
//! matrix A = [[0, I], [−K̂/ω_s², −Ĉ/ω_s]] of y = (r, dr/dτ) has norm of order 1.
//!
//! Exact flow (every engaged mesh piecewise constant: rectangular or constant shapes).
//! Between the switches of all meshes A is constant and the forcing is a constant plus
//! the STE sinusoids, so on each segment
//!
//! ```text
//! y(τ) = y_p(τ) + e^{A(τ − τ_a)} (y(τ_a) − y_p(τ_a)),
//! y_p = (K̂⁻¹ Q̂_c, 0) + Σ_h Re[(X_h, iν_h X_h) e^{iν_h τ}],  (K̂ − Ω_h² I + iΩ_h Ĉ) X_h = F̂_h
//! ```
//!
//! The segment flows compose to y(T) = Φ y(0) + w and the periodic orbit is
//! y(0) = (I − Φ)⁻¹ w. Each segment is cut into subintervals of ‖A‖ δ ≤ 1 (and ν δ ≤ 1
//! for every forcing frequency ν): the homogeneous part on a subinterval is the Taylor
//! series Σ_j σ^j A^j h_i / j!, summed to rounding, so the solution and its derivatives are
//! known in closed form everywhere (no truncation error; only rounding).
//!
//! Harmonic balance (some engaged mesh smooth: cosine or Fourier). With the common
//! frequency ω₀ = 2π/T, r(t) = Σ_{|k|≤H} R_k e^{ikω₀t} and
//!
//! ```text
//! (−k²ω₀² I + ikω₀ Ĉ) R_k + Σ_j K̂_j R_{k−j} = F̂_k,
//! ```
//!
//! where stiffness harmonic p of mesh m (cycles c_m per period) sits at j = ±p c_m: a
//! banded complex system (bandwidth J = max p c_m), solved by banded LU. H is doubled from
//! 4(J + S) (S the highest STE index) until the last J harmonics of every solution are below
//! `hb_tolerance` of its largest (the decay is geometric for a finite stiffness series).
//!
//! Extrema. On every piece (constant-coefficient segment, or the whole period for harmonic
//! balance) the values at both ends are candidates (so both sides of every stiffness switch
//! count), and on every subinterval the zeros of the derivative are located by safeguarded
//! Newton on the closed form; where f'' changes sign inside a subinterval and f' does not, f'
//! is checked at the zero of f'' so that a pair of close zeros (a shallow ringing bump) is
//! bracketed too. Subintervals are ≤ 1 rad of the highest natural frequency and of the
//! highest forcing frequency, so the free ringing after a stiffness jump is bracketed.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

mod linalg;

use linalg::{Band, Lu, expm_short, mat_mul, mat_pow, mat_vec, norm_inf, solve_complex};
use num_complex::Complex64 as C64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::MeshStiffness;
use strutt_model::train::GearTrain;
use strutt_model::train::statics::{ContactState, free_rotation};

/// Arcseconds per radian.
pub const ARCSEC_PER_RAD: f64 = 180.0 / PI * 3600.0;
/// Subinterval length as ‖A‖ δ (and ν δ for the fastest forcing frequency ν): the Taylor
/// series of the homogeneous flow converges to rounding within [`POLY_TERMS`] terms.
pub const NODE_STEP: f64 = 1.0;
/// Terms kept in the Taylor polynomial of the homogeneous part on one subinterval
/// (‖Aσ‖ ≤ 1): 1/24! ≈ 1.6e-24 relative remainder.
pub const POLY_TERMS: usize = 24;
/// Derivatives carried (value and three derivatives).
const DERIVS: usize = 4;
/// Krylov powers A^j h stored per node (Taylor terms plus the derivatives).
const POWERS: usize = POLY_TERMS + DERIVS;
/// Iterations of the safeguarded Newton root finder (bisection alone halves the bracket
/// 60 times: below 1e-18 of a subinterval).
const ROOT_ITERS: usize = 80;
/// Relative width of a root bracket at which the root is taken.
const ROOT_TOL: f64 = 1e-15;
/// Break times closer than this fraction of the period are one switch.
const BREAK_MERGE: f64 = 1e-13;
/// Gauss–Legendre nodes on [−1, 1] (8 points) for the exact quadrature of the means on
/// subintervals (the integrand is analytic there; error ≈ δ¹⁷/16! ≈ 1e-19).
const GL8_X: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL8_W: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Errors of the forced-response engine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForcedError {
    /// Invalid input.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    Invalid {
        /// Option or key.
        field: String,
        /// Value as given.
        value: String,
        /// Allowed range.
        allowed: String,
    },
    /// The train or shape is outside what this engine solves.
    #[error("forced response not available: {0}")]
    Unsupported(String),
    /// The periodic solve failed.
    #[error("periodic solve failed at {rpm} rpm: {what}")]
    Numerical {
        /// Input speed.
        rpm: f64,
        /// What failed.
        what: String,
    },
}

/// Options of the periodic solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForcedOptions {
    /// Harmonic balance: accept H when the last J harmonics are below this fraction of the
    /// largest (default 1e-14).
    pub hb_tolerance: f64,
    /// Harmonic balance: most harmonics H (default 4096).
    pub hb_max_harmonics: usize,
}

impl Default for ForcedOptions {
    fn default() -> Self {
        ForcedOptions {
            hb_tolerance: 1e-14,
            hb_max_harmonics: 4096,
        }
    }
}

/// One forcing case: a constant generalised torque (N m on each body) and whether the
/// kinematic excitation (STE, back-flank clearance offsets) is included.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCase {
    /// Constant generalised torque on each body (N m).
    pub torque: Vec<f64>,
    /// Include the STE and back-flank offsets.
    pub kinematic: bool,
}

/// A periodic signal of the train's response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "index")]
pub enum Quantity {
    /// Mesh force F_m = k_m(t) (u_m + d_m) + c_m u_m' (N); 0 for a mesh not engaged.
    MeshForce(usize),
    /// Mesh deflection u_m = g_m·q − e_m (m).
    MeshDeflection(usize),
    /// Rotation φ_i of body i about its kinematic motion (rad).
    BodyAngle(usize),
}

/// How the periodic orbit was computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Method {
    /// Closed-form flow on constant-coefficient segments.
    ExactPiecewise {
        /// Constant-coefficient segments in the period.
        segments: usize,
        /// Subintervals in the period.
        subintervals: usize,
    },
    /// Harmonic balance.
    HarmonicBalance {
        /// Harmonics H of the common frequency.
        harmonics: usize,
        /// Largest of the last J harmonics relative to the largest (the truncation measure).
        tail: f64,
    },
}

/// The located minimum and maximum of a signal over the period, and its mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extrema {
    /// Minimum.
    pub min: f64,
    /// Time of the minimum in the period (s).
    pub t_min: f64,
    /// Maximum.
    pub max: f64,
    /// Time of the maximum (s).
    pub t_max: f64,
    /// Mean over the period (exact quadrature).
    pub mean: f64,
}

/// The mass-normalised reduced model of the engaged train.
#[derive(Debug, Clone)]
struct Reduced {
    /// Bodies N.
    n: usize,
    /// Reduced dimension (N, or N − 1 without the free rotation).
    nr: usize,
    /// q = P r (N × nr, row-major).
    p: Vec<f64>,
    /// ĝ_m = Pᵀ g_m.
    g: Vec<Vec<f64>>,
    /// Mesh engaged.
    engaged: Vec<bool>,
    /// Offset d_m (2b on the back flank).
    offset: Vec<f64>,
    /// Spring stiffness Pᵀ K_s P.
    k_spring: Vec<f64>,
    /// Damping Pᵀ C P (springs and engaged meshes).
    c: Vec<f64>,
    /// Mesh damping c_m (0 when not engaged).
    cm: Vec<f64>,
}

impl Reduced {
    fn new(train: &GearTrain, state: &[ContactState]) -> Result<Reduced, ForcedError> {
        let n = train.dof();
        let engaged: Vec<bool> = state.iter().map(|s| s.engaged()).collect();
        let free = free_rotation(train)
            .map_err(|e| ForcedError::Unsupported(format!("the train's statics: {e:?}")))?;
        let inv_sqrt_m: Vec<f64> = train.mass().iter().map(|m| 1.0 / m.sqrt()).collect();
        // W: the columns of the Householder reflection H (H x̂ = e_k) other than k.
        let w: Vec<Vec<f64>> = match &free {
            None => (0..n)
                .map(|j| (0..n).map(|i| if i == j { 1.0 } else { 0.0 }).collect())
                .collect(),
            Some(z) => {
                let mut xh: Vec<f64> = z
                    .iter()
                    .zip(train.mass())
                    .map(|(a, m)| a * m.sqrt())
                    .collect();
                let nrm = xh.iter().map(|v| v * v).sum::<f64>().sqrt();
                for v in &mut xh {
                    *v /= nrm;
                }
                let k = (0..n)
                    .max_by(|&a, &b| xh[a].abs().total_cmp(&xh[b].abs()))
                    .unwrap_or(0);
                // v = x̂ − sign(x̂_k) e_k, H = I − 2 v vᵀ / vᵀv maps x̂ to ±e_k.
                let mut v = xh.clone();
                v[k] += xh[k].signum();
                let vv: f64 = v.iter().map(|a| a * a).sum();
                (0..n)
                    .filter(|&j| j != k)
                    .map(|j| {
                        (0..n)
                            .map(|i| f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv)
                            .collect()
                    })
                    .collect()
            }
        };
        let nr = w.len();
        let mut p = vec![0.0; n * nr];
        for i in 0..n {
            for j in 0..nr {
                p[i * nr + j] = inv_sqrt_m[i] * w[j][i];
            }
        }
        let project = |v: &[f64]| -> Vec<f64> {
            (0..nr)
                .map(|j| (0..n).map(|i| p[i * nr + j] * v[i]).sum())
                .collect()
        };
        let congruence = |k: &[Vec<f64>]| -> Vec<f64> {
            let mut out = vec![0.0; nr * nr];
            for a in 0..nr {
                for b in 0..nr {
                    let mut s = 0.0;
                    for i in 0..n {
                        for j in 0..n {
                            s += p[i * nr + a] * k[i][j] * p[j * nr + b];
                        }
                    }
                    out[a * nr + b] = s;
                }
            }
            out
        };
        let g = train.meshes.iter().map(|m| project(&m.vector(n))).collect();
        let offset = train
            .meshes
            .iter()
            .zip(state)
            .map(|(m, s)| {
                if *s == ContactState::BackFlank {
                    m.clearance
                } else {
                    0.0
                }
            })
            .collect();
        let cm = train
            .meshes
            .iter()
            .zip(&engaged)
            .map(|(m, &e)| if e { m.damping } else { 0.0 })
            .collect();
        Ok(Reduced {
            n,
            nr,
            k_spring: congruence(&train.spring_stiffness()),
            c: congruence(&train.damping(&engaged)),
            p,
            g,
            engaged,
            offset,
            cm,
        })
    }

    /// K̂ with mesh stiffnesses `k` (engaged meshes only).
    fn stiffness(&self, k: &[f64]) -> Vec<f64> {
        let nr = self.nr;
        let mut out = self.k_spring.clone();
        for (m, g) in self.g.iter().enumerate() {
            if !self.engaged[m] {
                continue;
            }
            for a in 0..nr {
                for b in 0..nr {
                    out[a * nr + b] += k[m] * g[a] * g[b];
                }
            }
        }
        out
    }

    /// Pᵀ v.
    fn project(&self, v: &[f64]) -> Vec<f64> {
        let (n, nr) = (self.n, self.nr);
        (0..nr)
            .map(|j| (0..n).map(|i| self.p[i * nr + j] * v[i]).sum())
            .collect()
    }

    /// Largest natural frequency (rad/s) of K̂ with every mesh at stiffness `k`.
    fn omega_max(&self, k: &[f64]) -> f64 {
        let nr = self.nr;
        let kk = self.stiffness(k);
        let rows: Vec<Vec<f64>> = (0..nr).map(|i| kk[i * nr..(i + 1) * nr].to_vec()).collect();
        let (vals, _) = strutt_model::train::linalg::jacobi(&rows);
        vals.iter().fold(0.0f64, |a, v| a.max(*v)).sqrt()
    }
}

/// One STE harmonic of one mesh as a forcing frequency.
#[derive(Debug, Clone, Copy)]
struct Harm {
    mesh: usize,
    /// Ω (rad/s).
    omega: f64,
    /// e_m part: Re(E e^{iΩt}).
    e: C64,
}

/// The particular solution of one case on one segment.
#[derive(Debug, Clone)]
struct Particular {
    /// Constant part of y (ns).
    yc: Vec<f64>,
    /// Complex amplitude of y per harmonic (ns each).
    yh: Vec<Vec<C64>>,
}

impl Particular {
    fn at(&self, tau: f64, nus: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.yc);
        for (h, y) in self.yh.iter().enumerate() {
            let ph = C64::from_polar(1.0, nus[h] * tau);
            for i in 0..out.len() {
                out[i] += (y[i] * ph).re;
            }
        }
    }
}

/// A constant-coefficient segment of the exact flow.
#[derive(Debug, Clone)]
struct Segment {
    tau0: f64,
    delta: f64,
    n_sub: usize,
    /// Mesh stiffness on the segment (N/m; 0 when not engaged).
    k: Vec<f64>,
    /// Per case: the particular solution.
    part: Vec<Particular>,
    /// State matrix A (ns × ns).
    a: Vec<f64>,
    /// Per case: the homogeneous state h_i at every node, laid out [node][ns].
    kry: Vec<Vec<f64>>,
}

/// The exact piecewise flow.
#[derive(Debug, Clone)]
struct Piecewise {
    segs: Vec<Segment>,
    harms: Vec<Harm>,
    /// ν_h = Ω_h / ω_s.
    nus: Vec<f64>,
}

/// The harmonic-balance solution.
#[derive(Debug, Clone)]
struct Harmonic {
    /// ν₀ = ω₀ / ω_s.
    nu0: f64,
    h: usize,
    /// Per case: R_k, k = 0..=H (nr each).
    r: Vec<Vec<Vec<C64>>>,
    /// Per case and mesh: the kinematic part E_{m,k}, k = 0..=H (of e_m).
    e: Vec<Vec<C64>>,
    /// Per mesh: stiffness Fourier coefficients k_{m,j}, j = 0..=J (N/m).
    kf: Vec<Vec<C64>>,
    n_sub: usize,
    delta: f64,
}

#[derive(Debug, Clone)]
enum Flow {
    Piecewise(Piecewise),
    Harmonic(Harmonic),
}

/// The periodic orbit of the linear train at one speed for several forcing cases that share
/// K(t) (superposition parts, or one direct case).
#[derive(Debug, Clone)]
pub struct PeriodicOrbit {
    red: Reduced,
    flow: Flow,
    cases: Vec<LoadCase>,
    /// Input speed (rpm).
    pub rpm: f64,
    /// Common period (s).
    pub period_s: f64,
    /// ω_s (rad/s): τ = ω_s t.
    pub omega_s: f64,
    /// Closure ‖y(T) − y(0)‖ / ‖y(0)‖ of the propagated exact orbit (rounding level; 0 for
    /// harmonic balance, periodic by construction).
    pub closure: f64,
}

/// Whether mesh shape s is piecewise constant, with its pieces.
fn pieces_of(shape: &MeshStiffness) -> Option<strutt_model::stiffness::Pieces> {
    if let Some(p) = shape.pieces() {
        return Some(p);
    }
    let constant = match shape {
        MeshStiffness::Cosine { kappa, .. } => *kappa == 0.0,
        MeshStiffness::Fourier { harmonics } => harmonics.iter().all(|h| h.amplitude == 0.0),
        _ => false,
    };
    constant.then(|| strutt_model::stiffness::Pieces {
        breaks: vec![0.0, 2.0 * PI],
        values: vec![1.0],
    })
}

impl PeriodicOrbit {
    /// Solve the periodic orbit at input speed `rpm` with the meshes in contact `state`
    /// (Contact / BackFlank engaged, Open carrying nothing) for each forcing case.
    pub fn solve(
        train: &GearTrain,
        rpm: f64,
        state: &[ContactState],
        cases: &[LoadCase],
        opts: &ForcedOptions,
    ) -> Result<PeriodicOrbit, ForcedError> {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(ForcedError::Invalid {
                field: "rpm".into(),
                value: format!("{rpm}"),
                allowed: "finite and > 0".into(),
            });
        }
        if state.len() != train.meshes.len() {
            return Err(ForcedError::Invalid {
                field: "contact state".into(),
                value: format!("{} entries", state.len()),
                allowed: format!("one per mesh ({})", train.meshes.len()),
            });
        }
        for c in cases {
            if c.torque.len() != train.dof() {
                return Err(ForcedError::Invalid {
                    field: "load case torque".into(),
                    value: format!("{} entries", c.torque.len()),
                    allowed: format!("one per body ({})", train.dof()),
                });
            }
        }
        let red = Reduced::new(train, state)?;
        let kmax: Vec<f64> = train
            .meshes
            .iter()
            .map(|m| m.stiffness_mean * m.shape.bounds().1.max(0.0))
            .collect();
        let omega_s = red.omega_max(&kmax);
        if !(omega_s.is_finite() && omega_s > 0.0) {
            return Err(ForcedError::Numerical {
                rpm,
                what: "no positive natural frequency (no stiffness)".into(),
            });
        }
        let period_s = train.period_s(rpm);
        let mut harms = Vec::new();
        for (m, mesh) in train.meshes.iter().enumerate() {
            let w = train.mesh_omega(m, rpm);
            for h in &mesh.ste {
                if h.amplitude == 0.0 {
                    continue;
                }
                let n = h.order as f64;
                let phi0 = h.phase - 2.0 * PI * n * mesh.phase;
                harms.push(Harm {
                    mesh: m,
                    omega: n * w,
                    // A sin(Ωt + φ₀) = Re(−iA e^{iφ₀} e^{iΩt})
                    e: C64::new(0.0, -h.amplitude) * C64::from_polar(1.0, phi0),
                });
            }
        }
        let piecewise = train
            .meshes
            .iter()
            .zip(&red.engaged)
            .all(|(m, &e)| !e || pieces_of(&m.shape).is_some());
        let mut orbit = PeriodicOrbit {
            red,
            flow: Flow::Harmonic(Harmonic {
                nu0: 0.0,
                h: 0,
                r: vec![],
                e: vec![],
                kf: vec![],
                n_sub: 0,
                delta: 0.0,
            }),
            cases: cases.to_vec(),
            rpm,
            period_s,
            omega_s,
            closure: 0.0,
        };
        if piecewise {
            orbit.solve_piecewise(train, harms)?;
        } else {
            if train.meshes.iter().zip(&orbit.red.engaged).any(|(m, &e)| {
                e && (matches!(m.shape, MeshStiffness::Tabulated(_)) || m.shape.pieces().is_some())
            }) {
                return Err(ForcedError::Unsupported(
                    "a train mixing piecewise-constant (rectangular) and smooth meshes, or a tabulated shape: \
                     no exact flow and no finite Fourier series"
                        .into(),
                ));
            }
            orbit.solve_harmonic(train, harms, opts)?;
        }
        Ok(orbit)
    }

    /// The method used.
    pub fn method(&self) -> Method {
        match &self.flow {
            Flow::Piecewise(p) => Method::ExactPiecewise {
                segments: p.segs.len(),
                subintervals: p.segs.iter().map(|s| s.n_sub).sum(),
            },
            Flow::Harmonic(h) => {
                let tail = self.hb_tail(h, 1);
                Method::HarmonicBalance {
                    harmonics: h.h,
                    tail,
                }
            }
        }
    }

    /// Number of forcing cases.
    pub fn cases(&self) -> usize {
        self.cases.len()
    }

    fn fail(&self, what: &str) -> ForcedError {
        ForcedError::Numerical {
            rpm: self.rpm,
            what: what.into(),
        }
    }

    fn solve_piecewise(&mut self, train: &GearTrain, harms: Vec<Harm>) -> Result<(), ForcedError> {
        let rpm = self.rpm;
        let red = &self.red;
        let nr = red.nr;
        let ns = 2 * nr;
        let ws = self.omega_s;
        let t_per = self.period_s;
        // Switch times of every engaged piecewise mesh in [0, T).
        let mut breaks = vec![0.0, t_per];
        for (m, mesh) in train.meshes.iter().enumerate() {
            if !red.engaged[m] {
                continue;
            }
            let Some(pc) = pieces_of(&mesh.shape) else {
                continue;
            };
            if pc.values.len() <= 1 {
                continue;
            }
            let wm = train.mesh_omega(m, rpm);
            let tm = 2.0 * PI / wm;
            for &th in &pc.breaks[..pc.breaks.len() - 1] {
                // θ_m(t) = ω_m t − 2πγ_m ≡ θ_b (mod 2π)
                let t0 = ((th + 2.0 * PI * mesh.phase) / wm).rem_euclid(tm);
                for l in 0..mesh.cycles_per_period {
                    let t = t0 + l as f64 * tm;
                    if t > 0.0 && t < t_per {
                        breaks.push(t);
                    }
                }
            }
        }
        breaks.sort_by(|a, b| a.total_cmp(b));
        breaks.dedup_by(|a, b| (*a - *b).abs() <= BREAK_MERGE * t_per);
        if let Some(l) = breaks.last_mut() {
            *l = t_per;
        }
        let nus: Vec<f64> = harms.iter().map(|h| h.omega / ws).collect();
        let nu_max = nus.iter().fold(0.0f64, |a, v| a.max(*v));
        let ncase = self.cases.len();
        let mut segs = Vec::with_capacity(breaks.len());
        // Monodromy and affine part per case.
        let mut phi = identity(ns);
        let mut wv: Vec<Vec<f64>> = vec![vec![0.0; ns]; ncase];
        let mut flows: Vec<(Vec<f64>, Vec<f64>)> = Vec::new(); // (E_δ, Φ_seg)
        let mut tmp = vec![0.0; ns];
        for win in breaks.windows(2) {
            let (ta, tb) = (win[0], win[1]);
            let tm = 0.5 * (ta + tb);
            let k: Vec<f64> = (0..train.meshes.len())
                .map(|m| {
                    if red.engaged[m] {
                        train.mesh_stiffness_at(m, rpm, tm)
                    } else {
                        0.0
                    }
                })
                .collect();
            let kh = red.stiffness(&k);
            // A = [[0, I], [−K̂/ω_s², −Ĉ/ω_s]]
            let mut a = vec![0.0; ns * ns];
            for i in 0..nr {
                a[i * ns + nr + i] = 1.0;
                for j in 0..nr {
                    a[(nr + i) * ns + j] = -kh[i * nr + j] / (ws * ws);
                    a[(nr + i) * ns + nr + j] = -red.c[i * nr + j] / ws;
                }
            }
            let rate = norm_inf(&a, ns).max(nu_max).max(1.0);
            let len = (tb - ta) * ws;
            let n_sub = ((len * rate / NODE_STEP).ceil() as usize).max(1);
            let delta = len / n_sub as f64;
            let e = expm_short(&a, ns, delta);
            let phis = mat_pow(&e, ns, n_sub);
            // Particular solutions.
            let klu = Lu::new(&kh, nr).ok_or_else(|| {
                self.fail("the segment stiffness is singular (a body held by nothing)")
            })?;
            let mut part = Vec::with_capacity(ncase);
            for case in &self.cases {
                let mut qc = red.project(&case.torque);
                if case.kinematic {
                    for (m, g) in red.g.iter().enumerate() {
                        if red.engaged[m] && red.offset[m] != 0.0 {
                            for i in 0..nr {
                                qc[i] -= g[i] * k[m] * red.offset[m];
                            }
                        }
                    }
                }
                klu.solve(&mut qc);
                let mut yc = vec![0.0; ns];
                yc[..nr].copy_from_slice(&qc);
                let mut yh = Vec::with_capacity(harms.len());
                for h in &harms {
                    if !case.kinematic || !red.engaged[h.mesh] {
                        yh.push(vec![C64::new(0.0, 0.0); ns]);
                        continue;
                    }
                    let om = h.omega;
                    // F̂ = ĝ (k + i c Ω) E; (K̂ − Ω² I + iΩĈ) X = F̂
                    let f = C64::new(k[h.mesh], red.cm[h.mesh] * om) * h.e;
                    let rhs: Vec<C64> = red.g[h.mesh].iter().map(|g| f * g).collect();
                    let mut mat = vec![C64::new(0.0, 0.0); nr * nr];
                    for i in 0..nr {
                        for j in 0..nr {
                            mat[i * nr + j] = C64::new(kh[i * nr + j], om * red.c[i * nr + j]);
                        }
                        mat[i * nr + i] -= om * om;
                    }
                    let x = solve_complex(&mat, &rhs, nr).ok_or_else(|| {
                        self.fail("an STE harmonic meets an undamped natural frequency")
                    })?;
                    let nu = om / ws;
                    let mut y = vec![C64::new(0.0, 0.0); ns];
                    for i in 0..nr {
                        y[i] = x[i];
                        y[nr + i] = C64::new(0.0, nu) * x[i];
                    }
                    yh.push(y);
                }
                part.push(Particular { yc, yh });
            }
            // y_b = Φ_seg y_a + (y_p(τ_b) − Φ_seg y_p(τ_a))
            let (tau_a, tau_b) = (ta * ws, tb * ws);
            for (c, p) in part.iter().enumerate() {
                let mut ya = vec![0.0; ns];
                let mut yb = vec![0.0; ns];
                p.at(tau_a, &nus, &mut ya);
                p.at(tau_b, &nus, &mut yb);
                // w ← Φ_seg (w − y_p(τ_a)) + y_p(τ_b)
                for i in 0..ns {
                    ya[i] = wv[c][i] - ya[i];
                }
                mat_vec(&phis, &ya, &mut tmp);
                for i in 0..ns {
                    wv[c][i] = tmp[i] + yb[i];
                }
            }
            phi = mat_mul(&phis, &phi, ns);
            segs.push(Segment {
                tau0: tau_a,
                delta,
                n_sub,
                k,
                part,
                a: a.clone(),
                kry: vec![],
            });
            flows.push((a, e));
        }
        // (I − Φ) y₀ = w
        let mut ima = phi.clone();
        for v in &mut ima {
            *v = -*v;
        }
        for i in 0..ns {
            ima[i * ns + i] += 1.0;
        }
        let lu = Lu::new(&ima, ns)
            .ok_or_else(|| self.fail("I − Φ is singular (a Floquet multiplier at +1)"))?;
        let mut closure = 0.0f64;
        for c in 0..ncase {
            let mut y0 = wv[c].clone();
            lu.solve(&mut y0);
            if y0.iter().any(|v| !v.is_finite()) {
                return Err(self.fail("non-finite periodic state"));
            }
            let mut y = y0.clone();
            let mut yp = vec![0.0; ns];
            for (s, (a, e)) in segs.iter_mut().zip(&flows) {
                s.part[c].at(s.tau0, &nus, &mut yp);
                let mut h: Vec<f64> = (0..ns).map(|i| y[i] - yp[i]).collect();
                let _ = a;
                // Every node written once: no zeroing of the (large, at low speed) buffer.
                let mut kry = Vec::with_capacity((s.n_sub + 1) * ns);
                for node in 0..=s.n_sub {
                    kry.extend_from_slice(&h);
                    if node < s.n_sub {
                        mat_vec(e, &h, &mut tmp);
                        h.copy_from_slice(&tmp);
                    }
                }
                s.part[c].at(s.tau0 + s.n_sub as f64 * s.delta, &nus, &mut yp);
                for i in 0..ns {
                    y[i] = yp[i] + h[i];
                }
                s.kry.push(kry);
            }
            let num = (0..ns).fold(0.0f64, |a, i| a.max((y[i] - y0[i]).abs()));
            let den = y0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            closure = closure.max(if den > 0.0 { num / den } else { num });
        }
        self.closure = closure;
        self.flow = Flow::Piecewise(Piecewise { segs, harms, nus });
        Ok(())
    }

    fn hb_tail(&self, h: &Harmonic, j: usize) -> f64 {
        let mut worst = 0.0f64;
        for r in &h.r {
            let big = r.iter().map(|v| norm_c(v)).fold(0.0, f64::max);
            if big == 0.0 {
                continue;
            }
            let lo = h.h.saturating_sub(j.max(1)) + 1;
            let tail = r[lo..=h.h].iter().map(|v| norm_c(v)).fold(0.0, f64::max);
            worst = worst.max(tail / big);
        }
        worst
    }

    fn solve_harmonic(
        &mut self,
        train: &GearTrain,
        harms: Vec<Harm>,
        opts: &ForcedOptions,
    ) -> Result<(), ForcedError> {
        let red = self.red.clone();
        let nr = red.nr;
        let w0 = 2.0 * PI / self.period_s;
        let nmesh = train.meshes.len();
        // Stiffness Fourier coefficients per mesh: k_m(t) = Σ_j k_{m,j} e^{ijω₀t}, j ≥ 0 stored.
        let mut kf: Vec<Vec<C64>> = Vec::with_capacity(nmesh);
        let mut jmax = 0usize;
        for (m, mesh) in train.meshes.iter().enumerate() {
            let mut v = vec![C64::new(mesh.stiffness_mean, 0.0)];
            if red.engaged[m] {
                for hm in mesh.shape.harmonics(0) {
                    let j = hm.order as usize * mesh.cycles_per_period as usize;
                    if v.len() <= j {
                        v.resize(j + 1, C64::new(0.0, 0.0));
                    }
                    // k̄ κ cos(pθ + φ), θ = c_m ω₀ t − 2πγ: (k̄κ/2) e^{i(φ − 2πpγ)} at +j
                    v[j] += C64::from_polar(
                        0.5 * mesh.stiffness_mean * hm.amplitude,
                        hm.phase - 2.0 * PI * hm.order as f64 * mesh.phase,
                    );
                }
                jmax = jmax.max(v.len() - 1);
            } else {
                v[0] = C64::new(0.0, 0.0);
            }
            kf.push(v);
        }
        // STE Fourier coefficients per mesh at index n c_m (j ≥ 0 stored; e real).
        let mut smax = 0usize;
        let mut ef: Vec<Vec<(usize, C64)>> = vec![vec![]; nmesh];
        for h in &harms {
            let idx = (h.omega / w0).round() as usize;
            // Re(E e^{iΩt}) = (E/2) e^{iΩt} + c.c.
            ef[h.mesh].push((idx, 0.5 * h.e));
            smax = smax.max(idx);
        }
        let mut hh = (4 * (jmax + smax)).max(16);
        let ncase = self.cases.len();
        loop {
            let dim = (2 * hh + 1) * nr;
            let bw = (jmax + 1) * nr - 1;
            let mut band = Band::new(dim, bw, bw);
            let kbar = red.stiffness(&kf.iter().map(|v| v[0].re).collect::<Vec<_>>());
            for kk in -(hh as i64)..=hh as i64 {
                let row0 = (kk + hh as i64) as usize * nr;
                let om = kk as f64 * w0;
                for i in 0..nr {
                    for j in 0..nr {
                        let v = C64::new(kbar[i * nr + j], om * red.c[i * nr + j]);
                        band.add(row0 + i, row0 + j, v);
                    }
                    band.add(row0 + i, row0 + i, C64::new(-om * om, 0.0));
                }
                // Σ_{j≠0} K̂_j R_{k−j}
                for (m, v) in kf.iter().enumerate() {
                    if !red.engaged[m] {
                        continue;
                    }
                    let g = &red.g[m];
                    for (j, kj) in v.iter().enumerate().skip(1) {
                        if *kj == C64::new(0.0, 0.0) {
                            continue;
                        }
                        for (jj, coef) in [(j as i64, *kj), (-(j as i64), kj.conj())] {
                            let col_k = kk - jj;
                            if col_k.abs() > hh as i64 {
                                continue;
                            }
                            let col0 = (col_k + hh as i64) as usize * nr;
                            for a in 0..nr {
                                for b in 0..nr {
                                    band.add(row0 + a, col0 + b, coef * (g[a] * g[b]));
                                }
                            }
                        }
                    }
                }
            }
            // Right-hand sides.
            let mut rhs: Vec<Vec<C64>> = Vec::with_capacity(ncase);
            let mut e_coef: Vec<Vec<C64>> = vec![vec![C64::new(0.0, 0.0); hh + 1]; nmesh];
            for (m, list) in ef.iter().enumerate() {
                for &(idx, c) in list {
                    if idx <= hh {
                        e_coef[m][idx] += c;
                    }
                }
            }
            let e_at = |m: usize, k: i64| -> C64 {
                if k.unsigned_abs() as usize > hh {
                    return C64::new(0.0, 0.0);
                }
                let c = e_coef[m][k.unsigned_abs() as usize];
                if k >= 0 { c } else { c.conj() }
            };
            let k_at = |m: usize, j: i64| -> C64 {
                let v = &kf[m];
                let a = j.unsigned_abs() as usize;
                if a >= v.len() {
                    return C64::new(0.0, 0.0);
                }
                if j >= 0 { v[a] } else { v[a].conj() }
            };
            for case in &self.cases {
                let mut b = vec![C64::new(0.0, 0.0); dim];
                let qc = red.project(&case.torque);
                let row0 = hh * nr;
                for i in 0..nr {
                    b[row0 + i] += qc[i];
                }
                if case.kinematic {
                    for m in 0..nmesh {
                        if !red.engaged[m] {
                            continue;
                        }
                        let g = &red.g[m];
                        let jl = kf[m].len() as i64 - 1;
                        for kk in -(hh as i64)..=hh as i64 {
                            // F_k = ĝ [Σ_j k_j E_{k−j} + i k ω₀ c_m E_k − d k_k]
                            let mut f = C64::new(0.0, 0.0);
                            for j in -jl..=jl {
                                f += k_at(m, j) * e_at(m, kk - j);
                            }
                            f += C64::new(0.0, kk as f64 * w0 * red.cm[m]) * e_at(m, kk);
                            f -= k_at(m, kk) * red.offset[m];
                            if f == C64::new(0.0, 0.0) {
                                continue;
                            }
                            let r0 = (kk + hh as i64) as usize * nr;
                            for i in 0..nr {
                                b[r0 + i] += f * g[i];
                            }
                        }
                    }
                }
                rhs.push(b);
            }
            band.solve(&mut rhs)
                .ok_or_else(|| self.fail("the harmonic-balance matrix is singular"))?;
            let r: Vec<Vec<Vec<C64>>> = rhs
                .iter()
                .map(|b| {
                    (0..=hh)
                        .map(|k| b[(k + hh) * nr..(k + hh + 1) * nr].to_vec())
                        .collect()
                })
                .collect();
            let hb = Harmonic {
                nu0: w0 / self.omega_s,
                h: hh,
                r,
                e: e_coef,
                kf: kf.clone(),
                n_sub: 0,
                delta: 0.0,
            };
            let tail = self.hb_tail(&hb, jmax);
            if tail <= opts.hb_tolerance || hh >= opts.hb_max_harmonics {
                if tail > opts.hb_tolerance {
                    return Err(self.fail(&format!(
                        "harmonic balance did not converge: tail {tail:.2e} with {hh} harmonics (hb_max_harmonics)"
                    )));
                }
                // Highest significant harmonic sets the subinterval length.
                let mut hsig = 1usize;
                for r in &hb.r {
                    let big = r.iter().map(|v| norm_c(v)).fold(0.0, f64::max);
                    for (k, v) in r.iter().enumerate() {
                        if norm_c(v) > 1e-17 * big {
                            hsig = hsig.max(k);
                        }
                    }
                }
                let rate = (hsig.max(jmax + smax) as f64 * hb.nu0).max(1.0);
                let len = self.period_s * self.omega_s;
                let n_sub = ((len * rate / NODE_STEP).ceil() as usize).max(8);
                let mut hb = hb;
                hb.n_sub = n_sub;
                hb.delta = len / n_sub as f64;
                self.flow = Flow::Harmonic(hb);
                return Ok(());
            }
            hh = (2 * hh).min(opts.hb_max_harmonics);
        }
    }

    /// The signal `q` of the combination Σ_c w_c (case c).
    pub fn signal(&self, q: Quantity, w: &[f64]) -> Signal<'_> {
        let red = &self.red;
        let nr = red.nr;
        let ns = 2 * nr;
        let ws = self.omega_s;
        let kin: f64 = self
            .cases
            .iter()
            .zip(w)
            .filter(|(c, _)| c.kinematic)
            .map(|(_, w)| w)
            .sum();
        match &self.flow {
            Flow::Piecewise(pw) => {
                let mut pieces = Vec::with_capacity(pw.segs.len());
                for s in &pw.segs {
                    // ℓ and the kinematic part of q on this segment.
                    let mut l = vec![0.0; ns];
                    let mut kconst = 0.0;
                    let mut kh: Vec<C64> = vec![C64::new(0.0, 0.0); pw.harms.len()];
                    match q {
                        Quantity::MeshDeflection(m) => {
                            l[..nr].copy_from_slice(&red.g[m]);
                            for (h, hm) in pw.harms.iter().enumerate() {
                                if hm.mesh == m {
                                    kh[h] = -hm.e;
                                }
                            }
                        }
                        Quantity::MeshForce(m) => {
                            if red.engaged[m] {
                                let (k, c) = (s.k[m], red.cm[m]);
                                for i in 0..nr {
                                    l[i] = k * red.g[m][i];
                                    l[nr + i] = c * ws * red.g[m][i];
                                }
                                kconst = k * red.offset[m];
                                for (h, hm) in pw.harms.iter().enumerate() {
                                    if hm.mesh == m {
                                        kh[h] = -C64::new(k, c * hm.omega) * hm.e;
                                    }
                                }
                            }
                        }
                        Quantity::BodyAngle(i) => {
                            l[..nr].copy_from_slice(&red.p[i * nr..(i + 1) * nr]);
                        }
                    }
                    let mut konst = kin * kconst;
                    let mut harm: Vec<C64> = kh.iter().map(|v| v * kin).collect();
                    for (c, wc) in w.iter().enumerate() {
                        if *wc == 0.0 {
                            continue;
                        }
                        let p = &s.part[c];
                        konst += wc * dot(&l, &p.yc);
                        for (h, y) in p.yh.iter().enumerate() {
                            let mut acc = C64::new(0.0, 0.0);
                            for i in 0..ns {
                                acc += y[i] * l[i];
                            }
                            harm[h] += acc * wc;
                        }
                    }
                    // Left Krylov vectors ℓ_j = (Aᵀ)^j ℓ: ℓ·e^{Aσ} h = Σ_j σ^j/j! ℓ_j·h. The
                    // first DERIVS (the node values) now, the rest on the first evaluation off
                    // a node (most subintervals never need them).
                    let mut lk = vec![0.0; DERIVS * ns];
                    lk[..ns].copy_from_slice(&l);
                    krylov_rows(&s.a, ns, &mut lk, 1);
                    let lkt = transpose_rows(&lk, ns);
                    // The combined homogeneous states at the nodes (borrowed, with its weight,
                    // when one case carries the combination).
                    let used: Vec<usize> = (0..w.len()).filter(|&c| w[c] != 0.0).collect();
                    let (h, scale) = if used.len() == 1 {
                        (std::borrow::Cow::Borrowed(&s.kry[used[0]][..]), w[used[0]])
                    } else {
                        let mut h = vec![0.0; (s.n_sub + 1) * ns];
                        for &c in &used {
                            for (x, y) in h.iter_mut().zip(&s.kry[c]) {
                                *x += w[c] * y;
                            }
                        }
                        (std::borrow::Cow::Owned(h), 1.0)
                    };
                    pieces.push(SigPiece {
                        tau0: s.tau0,
                        delta: s.delta,
                        n_sub: s.n_sub,
                        kind: SigKind::Poly {
                            konst,
                            harm: harm
                                .into_iter()
                                .zip(&pw.nus)
                                .map(|(c, nu)| (*nu, c))
                                .collect(),
                            lk,
                            lkt,
                            lk_all: std::cell::OnceCell::new(),
                            a: &s.a,
                            h,
                            scale,
                            ns,
                        },
                    });
                }
                Signal {
                    pieces,
                    omega_s: ws,
                }
            }
            Flow::Harmonic(hb) => {
                // Fourier coefficients (k ≥ 0) of u (deflection / force) or φ.
                let mut coef = vec![C64::new(0.0, 0.0); hb.h + 1];
                let (l, mesh): (Vec<f64>, Option<usize>) = match q {
                    Quantity::MeshDeflection(m) | Quantity::MeshForce(m) => {
                        (red.g[m].clone(), Some(m))
                    }
                    Quantity::BodyAngle(i) => (red.p[i * nr..(i + 1) * nr].to_vec(), None),
                };
                for (c, wc) in w.iter().enumerate() {
                    if *wc == 0.0 {
                        continue;
                    }
                    for k in 0..=hb.h {
                        let mut acc = C64::new(0.0, 0.0);
                        for i in 0..nr {
                            acc += hb.r[c][k][i] * l[i];
                        }
                        coef[k] += acc * wc;
                    }
                }
                if let Some(m) = mesh {
                    for k in 0..=hb.h {
                        coef[k] -= hb.e[m][k] * kin;
                    }
                }
                let force = match q {
                    Quantity::MeshForce(m) => Some(if red.engaged[m] {
                        (hb.kf[m].clone(), red.cm[m] * ws, red.offset[m] * kin)
                    } else {
                        (vec![C64::new(0.0, 0.0)], 0.0, 0.0)
                    }),
                    _ => None,
                };
                Signal {
                    pieces: vec![SigPiece {
                        tau0: 0.0,
                        delta: hb.delta,
                        n_sub: hb.n_sub,
                        kind: SigKind::Fourier {
                            nu0: hb.nu0,
                            coef,
                            force,
                        },
                    }],
                    omega_s: ws,
                }
            }
        }
    }

    /// Located extrema and mean of `q` for the combination `w` of the cases.
    pub fn extrema(&self, q: Quantity, w: &[f64]) -> Extrema {
        self.signal(q, w).extrema()
    }

    /// The value of `q` for the combination `w` at time t ∈ [0, T] (s).
    pub fn value(&self, q: Quantity, w: &[f64], t: f64) -> f64 {
        self.signal(q, w).value(t)
    }

    /// Static mesh forces at mean stiffness with the engaged meshes closed, for the
    /// combination `w` of the cases' constant torques (N).
    pub fn static_forces(&self, train: &GearTrain, w: &[f64]) -> Result<Vec<f64>, ForcedError> {
        let red = &self.red;
        let nr = red.nr;
        let kbar: Vec<f64> = train
            .meshes
            .iter()
            .zip(&red.engaged)
            .map(|(m, &e)| if e { m.stiffness_mean } else { 0.0 })
            .collect();
        let kh = red.stiffness(&kbar);
        let lu = Lu::new(&kh, nr).ok_or_else(|| self.fail("the mean stiffness is singular"))?;
        let mut tq = vec![0.0; red.n];
        let mut kin = 0.0;
        for (c, wc) in self.cases.iter().zip(w) {
            for i in 0..red.n {
                tq[i] += wc * c.torque[i];
            }
            if c.kinematic {
                kin += wc;
            }
        }
        let mut r = red.project(&tq);
        for (m, g) in red.g.iter().enumerate() {
            for i in 0..nr {
                r[i] -= kin * g[i] * kbar[m] * red.offset[m];
            }
        }
        lu.solve(&mut r);
        Ok((0..train.meshes.len())
            .map(|m| kbar[m] * (dot(&red.g[m], &r) + kin * red.offset[m]))
            .collect())
    }
}

fn identity(n: usize) -> Vec<f64> {
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        a[i * n + i] = 1.0;
    }
    a
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm_c(v: &[C64]) -> f64 {
    v.iter().map(|c| c.norm()).fold(0.0, f64::max)
}

/// One piece of a signal (a constant-coefficient segment, or the whole period).
#[derive(Debug, Clone)]
pub(crate) struct SigPiece<'a> {
    tau0: f64,
    delta: f64,
    n_sub: usize,
    kind: SigKind<'a>,
}

#[derive(Debug, Clone)]
enum SigKind<'a> {
    /// konst + Σ Re(c e^{iντ}) + Taylor polynomial from each node.
    Poly {
        konst: f64,
        harm: Vec<(f64, C64)>,
        /// ℓ_j = (Aᵀ)^j ℓ, [j][ns], j < DERIVS.
        lk: Vec<f64>,
        /// The same, transposed: [i][j] (the node values as one pass over the state).
        lkt: Vec<f64>,
        /// Every ℓ_j, j < POWERS, transposed ([i][j]; formed on first use from `lk` and `a`).
        lk_all: std::cell::OnceCell<Vec<f64>>,
        /// The segment's state matrix A (ns × ns, row-major).
        a: &'a [f64],
        /// Homogeneous state at the nodes, [node][ns], times `scale`.
        h: std::borrow::Cow<'a, [f64]>,
        scale: f64,
        ns: usize,
    },
    /// u(τ) = Re c₀ + 2 Re Σ_{k≥1} c_k e^{ikν₀τ}; with `force` = (k_j, c_m ω_s, d):
    /// F = k(τ) (u + d) + c_m ω_s u_τ.
    Fourier {
        nu0: f64,
        coef: Vec<C64>,
        force: Option<(Vec<C64>, f64, f64)>,
    },
}

impl SigPiece<'_> {
    /// Every left Krylov vector ℓ_j, j < POWERS, of a polynomial piece, transposed
    /// ([i][j]; formed once).
    fn krylov(&self) -> &[f64] {
        let SigKind::Poly {
            lk, lk_all, a, ns, ..
        } = &self.kind
        else {
            unreachable!("Krylov vectors of a Fourier piece")
        };
        lk_all.get_or_init(|| {
            let mut all = vec![0.0; POWERS * ns];
            all[..lk.len()].copy_from_slice(lk);
            krylov_rows(a, *ns, &mut all, lk.len() / ns);
            transpose_rows(&all, *ns)
        })
    }
}

/// [j][ns] → [i][j].
fn transpose_rows(rows: &[f64], ns: usize) -> Vec<f64> {
    let nj = rows.len() / ns;
    let mut t = vec![0.0; rows.len()];
    for j in 0..nj {
        for i in 0..ns {
            t[i * nj + j] = rows[j * ns + i];
        }
    }
    t
}

/// c_j = scale · ℓ_j·h for j < K from the transposed ℓ ([i][K]): every ℓ_j·h summed over i
/// in ascending order from the empty sum of `dot` (the same bits as K separate [`dot`]s),
/// K sums at a time.
#[inline]
fn krylov_dots<const K: usize>(lkt: &[f64], h: &[f64], scale: f64) -> [f64; K] {
    let zero: f64 = std::iter::empty::<f64>().sum();
    let mut acc = [zero; K];
    for (row, &x) in lkt.chunks_exact(K).zip(h) {
        for j in 0..K {
            acc[j] += row[j] * x;
        }
    }
    for v in &mut acc {
        *v *= scale;
    }
    acc
}

/// Rows `from..` of ℓ_j = (Aᵀ)^j ℓ in `lk` ([j][ns]) from the rows before them.
fn krylov_rows(a: &[f64], ns: usize, lk: &mut [f64], from: usize) {
    // Aᵀ row-major (contiguous rows for the products below; the same sums in the same order).
    let mut at = vec![0.0; ns * ns];
    for i in 0..ns {
        for k in 0..ns {
            at[i * ns + k] = a[k * ns + i];
        }
    }
    for j in from..lk.len() / ns {
        let (prev, cur) = lk.split_at_mut(j * ns);
        let prev = &prev[(j - 1) * ns..j * ns];
        for (c, row) in cur[..ns].iter_mut().zip(at.chunks_exact(ns)) {
            let mut acc = 0.0;
            for (x, y) in row.iter().zip(prev) {
                acc += x * y;
            }
            *c = acc;
        }
    }
}

/// A periodic signal in closed form: evaluation with derivatives anywhere, located extrema,
/// exact mean.
#[derive(Debug, Clone)]
pub struct Signal<'a> {
    pieces: Vec<SigPiece<'a>>,
    omega_s: f64,
}

/// Value and τ-derivatives 0..3 of a real Fourier series Re c₀ + 2 Re Σ c_k e^{ikν₀τ}.
fn fourier_eval(coef: &[C64], nu0: f64, tau: f64) -> [f64; DERIVS] {
    let mut out = [coef.first().map_or(0.0, |c| c.re), 0.0, 0.0, 0.0];
    let step = C64::from_polar(1.0, nu0 * tau);
    let mut ph = step;
    for (k, c) in coef.iter().enumerate().skip(1) {
        let v = c * ph * 2.0;
        let w = k as f64 * nu0;
        // d/dτ e^{iwτ} = iw e^{iwτ}
        out[0] += v.re;
        out[1] += -w * v.im;
        out[2] += -w * w * v.re;
        out[3] += w * w * w * v.im;
        ph *= step;
        if k % 64 == 0 {
            ph = C64::from_polar(1.0, (k + 1) as f64 * nu0 * tau);
        }
    }
    out
}

impl Signal<'_> {
    /// Number of pieces.
    pub fn pieces(&self) -> usize {
        self.pieces.len()
    }

    /// τ-derivatives 0..3 at offset σ from node `node` of piece `p`.
    #[inline]
    pub(crate) fn eval(&self, p: usize, node: usize, sigma: f64) -> [f64; DERIVS] {
        let pc = &self.pieces[p];
        let tau = pc.tau0 + node as f64 * pc.delta + sigma;
        match &pc.kind {
            SigKind::Poly {
                konst,
                harm,
                lkt,
                h,
                scale,
                ns,
                ..
            } => {
                let ns = *ns;
                let hn = &h[node * ns..(node + 1) * ns];
                let mut out = [0.0; DERIVS];
                if sigma == 0.0 {
                    out = krylov_dots::<DERIVS>(lkt, hn, *scale);
                } else {
                    let a = krylov_dots::<POWERS>(pc.krylov(), hn, *scale);
                    for d in 0..DERIVS {
                        // Σ_j a_{j+d} σ^j / j!  (Horner)
                        let mut s = 0.0;
                        for j in (0..POLY_TERMS).rev() {
                            s = a[j + d] + s * sigma / (j + 1) as f64;
                        }
                        out[d] = s;
                    }
                }
                out[0] += konst;
                for &(nu, c) in harm {
                    let v = c * C64::from_polar(1.0, nu * tau);
                    out[0] += v.re;
                    out[1] += -nu * v.im;
                    out[2] += -nu * nu * v.re;
                    out[3] += nu * nu * nu * v.im;
                }
                out
            }
            SigKind::Fourier { nu0, coef, force } => {
                let u = fourier_eval(coef, *nu0, tau);
                match force {
                    None => u,
                    Some((kf, cw, d)) => {
                        let k = fourier_eval(kf, *nu0, tau);
                        // u'''' for the damping term: the next derivative of the series.
                        let mut u4 = 0.0;
                        let step = C64::from_polar(1.0, nu0 * tau);
                        let mut ph = step;
                        for (kk, c) in coef.iter().enumerate().skip(1) {
                            let w = kk as f64 * nu0;
                            u4 += w.powi(4) * (c * ph * 2.0).re;
                            ph *= step;
                            if kk % 64 == 0 {
                                ph = C64::from_polar(1.0, (kk + 1) as f64 * nu0 * tau);
                            }
                        }
                        let ud = [u[0] + d, u[1], u[2], u[3]];
                        // F = k (u + d) + c ω_s u_τ, Leibniz for the derivatives.
                        [
                            k[0] * ud[0] + cw * u[1],
                            k[1] * ud[0] + k[0] * ud[1] + cw * u[2],
                            k[2] * ud[0] + 2.0 * k[1] * ud[1] + k[0] * ud[2] + cw * u[3],
                            k[3] * ud[0]
                                + 3.0 * k[2] * ud[1]
                                + 3.0 * k[1] * ud[2]
                                + k[0] * ud[3]
                                + cw * u4,
                        ]
                    }
                }
            }
        }
    }

    /// A lazy evaluator on one subinterval: the Taylor coefficients of the homogeneous part
    /// are formed once, on the first evaluation off the node.
    pub(crate) fn local(&self, p: usize, node: usize) -> Local<'_> {
        Local {
            sig: self,
            p,
            node,
            coef: std::cell::OnceCell::new(),
        }
    }

    /// (piece, node, σ) of time t (s), on the piece that holds t (the later one at a switch).
    fn locate(&self, t: f64) -> (usize, usize, f64) {
        let tau = t * self.omega_s;
        let p = self
            .pieces
            .partition_point(|pc| pc.tau0 <= tau)
            .saturating_sub(1);
        let pc = &self.pieces[p];
        let x = ((tau - pc.tau0) / pc.delta).max(0.0);
        let node = (x.floor() as usize).min(pc.n_sub - 1);
        (p, node, tau - pc.tau0 - node as f64 * pc.delta)
    }

    /// Value at time t (s).
    pub fn value(&self, t: f64) -> f64 {
        let (p, n, s) = self.locate(t);
        self.eval(p, n, s)[0]
    }

    /// Iterate over every subinterval: (piece, node, δ).
    fn subintervals(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.pieces
            .iter()
            .enumerate()
            .flat_map(|(p, pc)| (0..pc.n_sub).map(move |n| (p, n, pc.delta)))
    }

    /// Every subinterval: (piece, node, δ).
    pub(crate) fn subintervals_pub(&self) -> Vec<(usize, usize, f64)> {
        self.subintervals().collect()
    }

    /// Time (s) of (piece, node, σ).
    pub(crate) fn time(&self, p: usize, node: usize, sigma: f64) -> f64 {
        let pc = &self.pieces[p];
        (pc.tau0 + node as f64 * pc.delta + sigma) / self.omega_s
    }

    /// The located minimum and maximum over the period and the exact mean.
    pub fn extrema(&self) -> Extrema {
        let mut ex = Extrema {
            min: f64::INFINITY,
            t_min: 0.0,
            max: f64::NEG_INFINITY,
            t_max: 0.0,
            mean: 0.0,
        };
        let mut integral = 0.0;
        let mut total = 0.0;
        for (p, node, delta) in self.subintervals() {
            let loc = self.local(p, node);
            let f = |s: f64| loc.eval(s);
            let fa = f(0.0);
            let fb = self.eval(p, node + 1, 0.0);
            let mut consider = |s: f64, v: f64| {
                if v < ex.min {
                    ex.min = v;
                    ex.t_min = self.time(p, node, s);
                }
                if v > ex.max {
                    ex.max = v;
                    ex.t_max = self.time(p, node, s);
                }
            };
            consider(0.0, fa[0]);
            consider(delta, fb[0]);
            for s in critical_points(&f, 1, delta, &fa, &fb, 0.0) {
                consider(s, f(s)[0]);
            }
            // Gauss–Legendre 8 on the subinterval.
            let h = 0.5 * delta;
            for (x, wgt) in GL8_X.iter().zip(GL8_W) {
                integral += wgt * h * (f(h - h * x)[0] + f(h + h * x)[0]);
            }
            total += delta;
        }
        ex.mean = integral / total;
        ex
    }
}

/// A signal on one subinterval (see [`Signal::local`]).
pub(crate) struct Local<'a> {
    sig: &'a Signal<'a>,
    p: usize,
    node: usize,
    coef: std::cell::OnceCell<[f64; POWERS]>,
}

impl Local<'_> {
    /// τ-derivatives 0..3 at σ from the node.
    #[inline]
    pub(crate) fn eval(&self, sigma: f64) -> [f64; DERIVS] {
        let pc = &self.sig.pieces[self.p];
        let SigKind::Poly {
            konst,
            harm,
            h,
            scale,
            ns,
            ..
        } = &pc.kind
        else {
            return self.sig.eval(self.p, self.node, sigma);
        };
        if sigma == 0.0 {
            return self.sig.eval(self.p, self.node, 0.0);
        }
        let ns = *ns;
        let a = self.coef.get_or_init(|| {
            let hn = &h[self.node * ns..(self.node + 1) * ns];
            krylov_dots::<POWERS>(pc.krylov(), hn, *scale)
        });
        let mut out = [0.0; DERIVS];
        for d in 0..DERIVS {
            // Σ_j a_{j+d} σ^j / j!  (Horner)
            let mut s = 0.0;
            for j in (0..POLY_TERMS).rev() {
                s = a[j + d] + s * sigma / (j + 1) as f64;
            }
            out[d] = s;
        }
        out[0] += konst;
        let tau = pc.tau0 + self.node as f64 * pc.delta + sigma;
        for &(nu, c) in harm {
            let v = c * C64::from_polar(1.0, nu * tau);
            out[0] += v.re;
            out[1] += -nu * v.im;
            out[2] += -nu * nu * v.re;
            out[3] += nu * nu * nu * v.im;
        }
        out
    }
}

/// Zeros in (0, δ) of derivative `d` (1: f', for extrema) of a function with derivatives
/// given by `f`, bracketed by the sign of f^{(d)} at the ends and, where f^{(d+1)} changes
/// sign while f^{(d)} does not, split at the zero of f^{(d+1)} (two close zeros). With
/// `rising` > 0 only zeros where f^{(d)} goes from − to + are wanted, < 0 only + to −, 0 every
/// zero (a lone sign change of the unwanted direction is skipped without root finding).
pub(crate) fn critical_points(
    f: &impl Fn(f64) -> [f64; DERIVS],
    d: usize,
    delta: f64,
    fa: &[f64; DERIVS],
    fb: &[f64; DERIVS],
    rising: f64,
) -> Roots {
    let mut out = Roots::default();
    let g = |s: f64| {
        let v = f(s);
        (v[d], v[d + 1])
    };
    let (ga, gb) = (fa[d], fb[d]);
    if ga == 0.0 {
        out.push(0.0);
    }
    if ga * gb < 0.0 {
        if rising * ga <= 0.0 {
            out.push(find_root(&g, 0.0, delta, ga, gb));
        }
    } else if d + 2 < DERIVS && fa[d + 1] * fb[d + 1] < 0.0 {
        let h = |s: f64| {
            let v = f(s);
            (v[d + 1], v[d + 2])
        };
        let sm = find_root(&h, 0.0, delta, fa[d + 1], fb[d + 1]);
        let gm = g(sm).0;
        if gm * ga < 0.0 {
            out.push(find_root(&g, 0.0, sm, ga, gm));
            out.push(find_root(&g, sm, delta, gm, gb));
        } else if gm == 0.0 {
            out.push(sm);
        }
    }
    out
}

/// At most three points in (0, δ) found by [`critical_points`], in the order found (no
/// allocation).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Roots {
    v: [f64; 3],
    n: usize,
}

impl Roots {
    fn push(&mut self, x: f64) {
        self.v[self.n] = x;
        self.n += 1;
    }
}

impl IntoIterator for Roots {
    type Item = f64;
    type IntoIter = std::iter::Take<std::array::IntoIter<f64, 3>>;
    fn into_iter(self) -> Self::IntoIter {
        self.v.into_iter().take(self.n)
    }
}

/// The root of g in [a, b] (g(a) g(b) < 0) by Newton steps kept inside the bracket, with
/// bisection when a step leaves it or does not shrink it enough. `g` returns (g, g').
pub(crate) fn find_root(
    g: &impl Fn(f64) -> (f64, f64),
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    _gb: f64,
) -> f64 {
    let width = b - a;
    let mut x = 0.5 * (a + b);
    for _ in 0..ROOT_ITERS {
        let (gx, dx) = g(x);
        if gx == 0.0 {
            return x;
        }
        if gx * ga < 0.0 {
            b = x;
        } else {
            a = x;
            ga = gx;
        }
        if b - a <= ROOT_TOL * width {
            break;
        }
        let newton = x - gx / dx;
        x = if dx != 0.0 && newton > a && newton < b {
            newton
        } else {
            0.5 * (a + b)
        };
        // Converged Newton: a step below the tolerance.
        if (newton - x).abs() == 0.0 && (gx / dx).abs() <= ROOT_TOL * width {
            return x;
        }
    }
    0.5 * (a + b)
}

/// The forced response summary of one mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshForced {
    /// Mesh name.
    pub name: String,
    /// Engaged in the analysed contact state.
    pub engaged: bool,
    /// Mesh force F_m (N).
    pub force: Extrema,
    /// Mesh deflection u_m (m).
    pub deflection: Extrema,
    /// Static force at mean stiffness in the analysed state (N).
    pub static_force: f64,
    /// Dynamic factor K_v = max F / static F (absent when the static force is ≤ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_factor: Option<f64>,
    /// F_m > 0 and u_m > 0 over the whole period.
    pub closed: bool,
}

/// The forced response summary of one body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyForced {
    /// Body name.
    pub name: String,
    /// Position error φ (arcsec) about the kinematic motion.
    pub angle_arcsec: Extrema,
}

/// The periodic forced response at one speed and pre-load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForcedResponse {
    /// Input speed (rpm).
    pub rpm: f64,
    /// Common period (s).
    pub period_s: f64,
    /// Pre-load magnitude (N m).
    pub preload: f64,
    /// Method.
    pub method: Method,
    /// Contact state analysed.
    pub state: Vec<ContactState>,
    /// Per mesh.
    pub meshes: Vec<MeshForced>,
    /// Per body.
    pub bodies: Vec<BodyForced>,
    /// Closure of the exact orbit (rounding level).
    pub closure: f64,
}

/// Which contact state the forced response analyses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Engagement {
    /// Every mesh closed on its working flank.
    AllClosed,
    /// The static contact state at the pre-load (statics at mean stiffness).
    Static,
}

/// The periodic forced response of `train` at `rpm` with pre-load magnitude `preload`.
pub fn forced_response(
    train: &GearTrain,
    rpm: f64,
    preload: f64,
    engagement: Engagement,
    opts: &ForcedOptions,
) -> Result<ForcedResponse, ForcedError> {
    if !preload.is_finite() {
        return Err(ForcedError::Invalid {
            field: "preload".into(),
            value: format!("{preload}"),
            allowed: "finite".into(),
        });
    }
    let state = match engagement {
        Engagement::AllClosed => vec![ContactState::Contact; train.meshes.len()],
        Engagement::Static => {
            strutt_model::train::statics::statics(train, preload)
                .map_err(|e| ForcedError::Unsupported(format!("no static equilibrium: {e:?}")))?
                .state
        }
    };
    let case = LoadCase {
        torque: train.constant_torque(preload),
        kinematic: true,
    };
    let orbit = PeriodicOrbit::solve(train, rpm, &state, &[case], opts)?;
    let w = [1.0];
    let st = orbit.static_forces(train, &w)?;
    let meshes = train
        .meshes
        .iter()
        .enumerate()
        .map(|(m, mesh)| {
            let force = orbit.extrema(Quantity::MeshForce(m), &w);
            let deflection = orbit.extrema(Quantity::MeshDeflection(m), &w);
            let engaged = state[m].engaged();
            MeshForced {
                name: mesh.name.clone(),
                engaged,
                force,
                deflection,
                static_force: st[m],
                dynamic_factor: (st[m] > 0.0).then(|| force.max / st[m]),
                closed: engaged && force.min > 0.0 && deflection.min > 0.0,
            }
        })
        .collect();
    let bodies = train
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let e = orbit.extrema(Quantity::BodyAngle(i), &w);
            BodyForced {
                name: b.name.clone(),
                angle_arcsec: Extrema {
                    min: e.min * ARCSEC_PER_RAD,
                    t_min: e.t_min,
                    max: e.max * ARCSEC_PER_RAD,
                    t_max: e.t_max,
                    mean: e.mean * ARCSEC_PER_RAD,
                },
            }
        })
        .collect();
    Ok(ForcedResponse {
        rpm,
        period_s: orbit.period_s,
        preload,
        method: orbit.method(),
        state,
        meshes,
        bodies,
        closure: orbit.closure,
    })
}
