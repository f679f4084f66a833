//! Floquet stability of any gear train over its common period.
//!
//! The system ([`FloquetSystem`]): with the engaged meshes in contact (default: the static
//! contact state), x = M^{1/2} q, τ = ω_ref t,
//!
//! ```text
//! x'' + Ĉ x' + K̂(τ) x = 0,   K̂(τ) = K̂_s + Σ_m k̂_m(Ω_m τ − 2πγ_m) w_m w_mᵀ
//! ```
//!
//! over the common period T in which mesh m completes c_m cycles (Ω_m = 2π c_m / T), on the
//! complement of a free rotation when the train has one.
//!
//! Monodromy ([`kernel`](self) docs): damping shift x = e^{−στ} y, σ = tr Ĉ / (2n), so that
//! det Φ_y(T) = 1; the period split at every switch of every piecewise-constant mesh;
//! exact matrix exponentials on segments where every mesh is constant (rectangular waves:
//! exact to the tolerance of the exponential, repeated segments sharing one), a
//! variable-order Taylor series (rank-one mesh convolutions, per-mesh frequencies) where a
//! mesh is a Fourier series. Liouville: det Φ_x(T) = exp(−T tr Ĉ), residual reported.
//!
//! Multipliers μ = e^{−σT} μ_y (faer), ρ = max |μ| and its error estimate δρ
//! ([`rho_error`]): the entry accuracy ε = max(tolerance, Liouville residual, rounding),
//! η = ε ‖Φ_y‖_F, and per multiplier δμ = min(κ(μ) η, (η ‖Φ_y‖^{k−1})^{1/k}) — the first-order
//! bound with the eigenvalue condition number κ(μ) = ‖x‖‖y‖/|yᴴx| (right and left
//! eigenvectors by inverse iteration), capped by the Hölder bound of a cluster of k ≥ 2
//! colliding multipliers (a double multiplier moves like the square root of the
//! perturbation). One verdict ([`verdict`]): stable iff ρ + δρ < 1, unstable iff
//! ρ − δρ > 1, marginal otherwise.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

mod damping;
mod dense;
/// The fixed-size Francis QR of the old drive kernel, shared (one copy in the workspace).
use strutt_floquet::eig_small;
mod kernel;
mod segments;
pub mod system;

pub use damping::{ModalDamping, modal_damping};
pub use strutt_floquet::{DriveInstability, FloquetOptions, Method, TongueKind, Verdict};
pub use system::{FloquetMesh, FloquetSystem, MeshProfile, ModeRef};

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::f64::consts::PI;
use strutt_floquet::{ROUNDING_FLOOR, verdict_from_bounds};
use strutt_model::train::GearTrain;
use thiserror::Error;

/// Most Taylor steps one period may take.
pub const MAX_TAYLOR_STEPS: f64 = 1e8;
/// Most constant segments one period may have (every switch of every piecewise mesh).
pub const MAX_SEGMENTS: f64 = 2e6;
/// Most floating-point operations one monodromy may cost (≈ a minute on one core).
pub const MAX_FLOPS: f64 = 5e11;
/// Multiplier range (max |μ| / min |μ|) up to which the Liouville residual is measured on the
/// period's monodromy; beyond it on the product of the segment determinants.
pub const LIOUVILLE_RANGE: f64 = 1e6;
/// Relative shift of the inverse iteration off the computed eigenvalue.
const INVERSE_SHIFT: f64 = 1e-13;
/// Average Taylor order assumed by the work estimate.
const WORK_ORDER: f64 = 30.0;

/// Why a train Floquet analysis could not be carried out.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FloquetTrainError {
    /// An input outside its range (the key and the allowed range named).
    #[error("invalid `{key}` = {value}: must be {allowed}")]
    Invalid {
        /// The key or argument.
        key: String,
        /// The value, as given.
        value: String,
        /// The allowed range in words.
        allowed: String,
    },
    /// The solve would exceed a work bound.
    #[error(
        "invalid `rpm` = {rpm:e}: one common period ({cycles} mesh cycles of mesh {mesh}) needs about {needed:.3e} {quantity}, more than the cap {cap:.1e}{hint}"
    )]
    TooMuchWork {
        /// Input speed.
        rpm: f64,
        /// What is counted (Taylor steps, segments, flops).
        quantity: &'static str,
        /// Estimate.
        needed: f64,
        /// Bound.
        cap: f64,
        /// Mesh with the most cycles in the period.
        mesh: String,
        /// Its cycles.
        cycles: u64,
        /// How to stay within the bound.
        hint: String,
    },
    /// The statics (the default engaged set) failed.
    #[error("statics of the train failed: {0}")]
    Statics(String),
    /// Non-finite numbers (overflow).
    #[error("numerical breakdown at {rpm} rpm: {what}")]
    NonFinite {
        /// Input speed.
        rpm: f64,
        /// What.
        what: String,
    },
    /// The eigen-solver failed.
    #[error("eigenvalue solver failed on the {n}×{n} monodromy: {message}")]
    Eigen {
        /// Dimension.
        n: usize,
        /// Message.
        message: String,
    },
    /// Invalid options.
    #[error(transparent)]
    Options(#[from] strutt_floquet::FloquetError),
}

impl FloquetTrainError {
    pub(crate) fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        FloquetTrainError::Invalid {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The one verdict of every caller: stable iff ρ + δρ < 1, unstable iff ρ − δρ > 1, else
/// marginal (NaN is never stable).
#[inline]
pub fn verdict(spectral_radius: f64, spectral_radius_error: f64) -> Verdict {
    verdict_from_bounds(
        spectral_radius - spectral_radius_error,
        spectral_radius + spectral_radius_error,
    )
}

/// Where the Liouville residual was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LiouvilleBasis {
    /// det Φ(T) of the period's monodromy.
    Period,
    /// Π det S_k of the segment propagators (multipliers spanning more than
    /// [`LIOUVILLE_RANGE`]: the smallest carry no digits).
    Steps,
}

/// The work of one monodromy, estimated before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorkEstimate {
    /// Common period T (non-dimensional).
    pub period: f64,
    /// Constant segments (switches of the piecewise meshes, plus one).
    pub segments: f64,
    /// Taylor steps over the period (0 without a series mesh).
    pub taylor_steps: f64,
    /// Squarings of the exponentials (2^q sub-steps on the longest segment).
    pub squarings: f64,
    /// Floating-point operations, estimated.
    pub flops: f64,
}

/// Estimate the work of a solve at `rpm` (no integration).
pub fn estimate_work(sys: &FloquetSystem, rpm: f64, opts: &FloquetOptions) -> WorkEstimate {
    let period = sys.period(rpm);
    let weff = kernel::omega_eff(sys, sys.lambda_max, period);
    let mut segments = 1.0;
    let mut trig = 0usize;
    let mut harms = 0usize;
    let mut longest: f64 = 0.0;
    for (k, m) in sys.meshes.iter().enumerate() {
        match &m.profile {
            MeshProfile::Pieces { lengths, .. } => {
                segments += (lengths.len() as u64 * m.cycles) as f64;
                let lmax = lengths.iter().copied().fold(0.0, f64::max);
                longest = longest.max(lmax / sys.mesh_omega(k, period));
            }
            MeshProfile::Harmonics(h) => {
                trig += 1;
                harms += h.len();
            }
            MeshProfile::Constant(_) => {}
        }
    }
    if longest == 0.0 {
        longest = period;
    }
    let s = 2.0 * kernel_dim(sys.n) as f64;
    let nn = s / 2.0;
    let taylor_steps = if trig > 0 {
        match opts.steps {
            Some(t) => (t as f64).max(segments),
            None => (weff * period / kernel::RHO_TARGET).ceil() + segments,
        }
    } else {
        0.0
    };
    let squarings = if trig > 0 {
        0.0
    } else {
        (weff * longest / kernel::RHO_TARGET).max(1.0).log2().ceil()
    };
    let per_step = WORK_ORDER * (2.0 * nn * nn * s + trig as f64 * (WORK_ORDER + 2.0 * nn) * s)
        + WORK_ORDER * harms as f64
        + 2.0 * s * s * s;
    let flops = if trig > 0 {
        taylor_steps * per_step
    } else {
        segments * (per_step + (squarings + 1.0) * 2.0 * s * s * s)
    };
    WorkEstimate {
        period,
        segments,
        taylor_steps,
        squarings,
        flops,
    }
}

/// Refuse a solve beyond the work bounds, naming the quantity, its bound and the speed at
/// which it fits.
pub fn check_work(
    sys: &FloquetSystem,
    rpm: f64,
    opts: &FloquetOptions,
) -> Result<WorkEstimate, FloquetTrainError> {
    opts.validate()?;
    if !(rpm.is_finite() && rpm > 0.0) {
        return Err(FloquetTrainError::invalid("rpm", rpm, "finite and > 0"));
    }
    let w = estimate_work(sys, rpm, opts);
    let (mesh, cycles) = sys
        .meshes
        .iter()
        .max_by_key(|m| m.cycles)
        .map_or((String::new(), 0), |m| (format!("#{}", m.index), m.cycles));
    let err = |quantity, needed: f64, cap: f64, hint: String| FloquetTrainError::TooMuchWork {
        rpm,
        quantity,
        needed,
        cap,
        mesh: mesh.clone(),
        cycles,
        hint,
    };
    if !(w.period.is_finite() && w.period > 0.0) {
        return Err(FloquetTrainError::invalid(
            "rpm",
            rpm,
            "a speed with a finite common period",
        ));
    }
    if w.segments > MAX_SEGMENTS {
        return Err(err(
            "constant segments",
            w.segments,
            MAX_SEGMENTS,
            " (the period holds too many stiffness switches; this does not depend on the speed)"
                .into(),
        ));
    }
    // Steps and flops grow like 1/rpm: the speed at which they meet their caps.
    if w.taylor_steps > MAX_TAYLOR_STEPS || !w.taylor_steps.is_finite() {
        return Err(err(
            "Taylor steps",
            w.taylor_steps,
            MAX_TAYLOR_STEPS,
            format!(
                " (use rpm ≥ {:.3e})",
                rpm * w.taylor_steps / MAX_TAYLOR_STEPS
            ),
        ));
    }
    if w.squarings > f64::from(kernel::MAX_SQUARINGS) || !w.squarings.is_finite() {
        return Err(err(
            "squarings of one exponential",
            w.squarings,
            f64::from(kernel::MAX_SQUARINGS),
            format!(
                " (use rpm ≥ {:.3e})",
                rpm * 2f64.powf(w.squarings - f64::from(kernel::MAX_SQUARINGS))
            ),
        ));
    }
    if w.flops > MAX_FLOPS || !w.flops.is_finite() {
        let hint = if w.taylor_steps > 0.0 {
            format!(" (use rpm ≥ {:.3e})", rpm * w.flops / MAX_FLOPS)
        } else {
            String::new()
        };
        return Err(err("floating-point operations", w.flops, MAX_FLOPS, hint));
    }
    Ok(w)
}

/// Reusable work areas of the train Floquet engine (one per worker): the segment lists,
/// the kernel's fixed-size arrays, the eigen-solve and the inverse iterations. A map's
/// points allocate nothing once the first point has sized them.
#[derive(Default)]
pub struct FloquetWorkspace {
    segs: segments::Segments,
    kernel: Option<Box<dyn Any + Send>>,
    phi: Vec<f64>,
    eig: Option<dense::EigenWork>,
    mu: Vec<Complex64>,
    delta: Vec<f64>,
    lu: Option<dense::ShiftedLu>,
    x: Vec<Complex64>,
    y: Vec<Complex64>,
    dom: Vec<Complex64>,
    /// ws.mu already holds the eigenvalues of ws.phi (the fixed-size QR of the kernel).
    have_mu: bool,
    tmp: Vec<Complex64>,
    rtmp: Vec<f64>,
}

impl std::fmt::Debug for FloquetWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FloquetWorkspace").finish_non_exhaustive()
    }
}

/// The kernel size for n degrees of freedom (exact up to 8, then padded).
fn kernel_dim(n: usize) -> usize {
    match n {
        0..=8 => n.max(1),
        9..=12 => 12,
        13..=16 => 16,
        17..=24 => 24,
        _ => 32,
    }
}

fn run_sized<const N: usize, const S: usize>(
    sys: &FloquetSystem,
    period: f64,
    weff: f64,
    opts: &FloquetOptions,
    fast_eig: bool,
    ws: &mut FloquetWorkspace,
) -> kernel::MonoStats {
    let fresh = !ws
        .kernel
        .as_ref()
        .is_some_and(|k| k.is::<kernel::Work<N, S>>());
    if fresh {
        ws.kernel = Some(Box::new(kernel::Work::<N, S>::new()));
    }
    let wk = ws
        .kernel
        .as_mut()
        .and_then(|k| k.downcast_mut::<kernel::Work<N, S>>())
        .expect("kernel work of this size");
    let st = kernel::monodromy::<N, S>(
        sys,
        period,
        weff,
        opts.tolerance,
        opts.steps,
        &ws.segs,
        wk,
        &mut ws.phi,
    );
    ws.have_mu = false;
    if fast_eig && sys.n == N {
        let mut a = [[0.0; S]; S];
        for i in 0..S {
            a[i].copy_from_slice(&ws.phi[i * S..(i + 1) * S]);
        }
        if let Some(mu) = eig_small::eigenvalues::<S>(&a) {
            ws.mu.clear();
            ws.mu.extend_from_slice(&mu);
            ws.have_mu = true;
        }
    }
    st
}

fn run_kernel(
    sys: &FloquetSystem,
    period: f64,
    weff: f64,
    opts: &FloquetOptions,
    fast_eig: bool,
    ws: &mut FloquetWorkspace,
) -> kernel::MonoStats {
    match kernel_dim(sys.n) {
        1 => run_sized::<1, 2>(sys, period, weff, opts, fast_eig, ws),
        2 => run_sized::<2, 4>(sys, period, weff, opts, fast_eig, ws),
        3 => run_sized::<3, 6>(sys, period, weff, opts, fast_eig, ws),
        4 => run_sized::<4, 8>(sys, period, weff, opts, fast_eig, ws),
        5 => run_sized::<5, 10>(sys, period, weff, opts, fast_eig, ws),
        6 => run_sized::<6, 12>(sys, period, weff, opts, fast_eig, ws),
        7 => run_sized::<7, 14>(sys, period, weff, opts, fast_eig, ws),
        8 => run_sized::<8, 16>(sys, period, weff, opts, fast_eig, ws),
        12 => run_sized::<12, 24>(sys, period, weff, opts, fast_eig, ws),
        16 => run_sized::<16, 32>(sys, period, weff, opts, fast_eig, ws),
        24 => run_sized::<24, 48>(sys, period, weff, opts, fast_eig, ws),
        _ => run_sized::<32, 64>(sys, period, weff, opts, fast_eig, ws),
    }
}

/// The monodromy of the shifted system at one speed.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainMonodromy {
    /// Φ_y(T) / 2^`log2_scale`, 2n × 2n row-major rows, state (y, y'), x = e^{−στ} y.
    pub phi_y: Vec<Vec<f64>>,
    /// E: Φ_y(T) = 2^E `phi_y` (0 unless Φ_y(T) itself would approach overflow: long periods,
    /// where e^{σT} leaves the double range).
    pub log2_scale: i32,
    /// σ = tr Ĉ / (2n).
    pub sigma: f64,
    /// T.
    pub period: f64,
    /// Taylor steps plus squarings.
    pub steps: usize,
    /// Constant segments of the period.
    pub segments: usize,
    /// Segment exponentials reused from the cache.
    pub reused: usize,
    /// Σ ln |det S_k| over the propagators.
    pub log_det_steps: f64,
}

impl TrainMonodromy {
    /// Φ_x(T) = e^{−σT} P Φ_y P⁻¹ = e^{E ln 2 − σT} P `phi_y` P⁻¹, P = [[I, 0], [−σI, I]].
    pub fn phi_x(&self) -> Vec<Vec<f64>> {
        let m = self.phi_y.len();
        let n = m / 2;
        let s = self.sigma;
        let e = (ln_scale(self.log2_scale) - s * self.period).exp();
        // P Φ P⁻¹: rows n.. get −σ × rows ..n; columns ..n get +σ × columns n...
        let mut a = self.phi_y.clone();
        for i in 0..n {
            for j in 0..m {
                a[n + i][j] -= s * self.phi_y[i][j];
            }
        }
        let b = a.clone();
        for r in 0..m {
            for j in 0..n {
                a[r][j] += s * b[r][n + j];
            }
        }
        for r in &mut a {
            for v in r.iter_mut() {
                *v *= e;
            }
        }
        a
    }
}

fn monodromy_in(
    sys: &FloquetSystem,
    rpm: f64,
    opts: &FloquetOptions,
    fast_eig: bool,
    ws: &mut FloquetWorkspace,
) -> Result<(f64, kernel::MonoStats), FloquetTrainError> {
    if opts.method == Method::Rk4 {
        return Err(FloquetTrainError::invalid(
            "method",
            "rk4",
            "high_order (the RK4 cross-check of a train runs outside the engine)",
        ));
    }
    let w = check_work(sys, rpm, opts)?;
    let period = w.period;
    let weff = kernel::omega_eff(sys, sys.lambda_max, period);
    ws.segs.build(sys, period);
    let st = run_kernel(sys, period, weff, opts, fast_eig, ws);
    if ws.phi.iter().any(|v| !v.is_finite()) {
        return Err(FloquetTrainError::NonFinite {
            rpm,
            what: "the monodromy overflowed".into(),
        });
    }
    Ok((period, st))
}

/// The monodromy Φ_y(T) of `sys` at `rpm` (work checked first).
pub fn monodromy(
    sys: &FloquetSystem,
    rpm: f64,
    opts: &FloquetOptions,
    ws: &mut FloquetWorkspace,
) -> Result<TrainMonodromy, FloquetTrainError> {
    let (period, st) = monodromy_in(sys, rpm, opts, false, ws)?;
    let m = 2 * sys.n;
    Ok(TrainMonodromy {
        phi_y: (0..m)
            .map(|i| ws.phi[i * m..(i + 1) * m].to_vec())
            .collect(),
        sigma: sys.sigma(),
        period,
        steps: st.steps,
        segments: ws.segs.count(),
        reused: st.reused,
        log_det_steps: st.log_det_steps,
        log2_scale: st.log2_scale,
    })
}

/// E ln 2: the natural log of the running scale 2^E of the monodromy (exactly 0 for E = 0).
fn ln_scale(log2_scale: i32) -> f64 {
    f64::from(log2_scale) * std::f64::consts::LN_2
}

/// The spectrum of ws.phi and everything the verdict needs.
struct Spectrum {
    /// Liouville residual and where it was measured.
    liouville_residual: f64,
    liouville_basis: LiouvilleBasis,
    /// ln ρ_y of the shifted monodromy (the running scale included).
    ln_rho_y: f64,
    /// E ln 2 of the running scale: Φ_y = e^{ln_scale} ws.phi; ws.mu, ws.delta and the
    /// three bounds below are in the units of ws.phi.
    ln_scale: f64,
    /// ρ − ρ_lo, ρ_hi − ρ of Φ_y (unshifted units of Φ_y).
    lo_y: f64,
    hi_y: f64,
    /// δμ_y of the dominant multiplier.
    dom_delta_y: f64,
    /// κ of the dominant multiplier.
    dom_condition: f64,
}

/// Eigenvalues (sorted into ws.mu, descending modulus, ties +im first), their δμ (ws.delta)
/// and the dominant right eigenvector (ws.x).
fn spectrum(
    m: usize,
    log_det_steps: f64,
    log2_scale: i32,
    tolerance: f64,
    ws: &mut FloquetWorkspace,
) -> Result<Spectrum, FloquetTrainError> {
    if !ws.have_mu {
        if ws.eig.as_ref().is_none_or(|e| e.m_size() != m) {
            ws.eig = Some(dense::EigenWork::new(m));
        }
        let eig = ws.eig.as_mut().expect("eigen work");
        eig.eigenvalues(&ws.phi, &mut ws.mu)
            .map_err(|message| FloquetTrainError::Eigen { n: m, message })?;
    }
    ws.have_mu = false;
    // |μ|² orders as |μ| (no square roots in the comparisons).
    ws.mu.sort_by(|a, b| {
        b.norm_sqr()
            .total_cmp(&a.norm_sqr())
            .then(b.im.total_cmp(&a.im))
    });
    let range = ws.mu[0].norm() / ws.mu[m - 1].norm();
    let (liouville_residual, liouville_basis) = if range.is_nan() || range >= LIOUVILLE_RANGE {
        (log_det_steps.exp_m1().abs(), LiouvilleBasis::Steps)
    } else if log2_scale == 0 {
        let det_y = dense::det(&ws.phi, m, &mut ws.rtmp);
        ((det_y - 1.0).abs(), LiouvilleBasis::Period)
    } else {
        // det Φ_y = 2^{mE} det ws.phi, in logs (det ws.phi alone may underflow).
        let ld = dense::log_abs_det(&ws.phi, m, &mut ws.rtmp) + m as f64 * ln_scale(log2_scale);
        (ld.exp_m1().abs(), LiouvilleBasis::Period)
    };
    let eps = tolerance.max(liouville_residual).max(ROUNDING_FLOOR);
    let fro = ws.phi.iter().map(|v| v * v).sum::<f64>().sqrt();
    let eta = eps * fro;
    let rho_y = ws.mu[0].norm();
    // Cluster radius: multipliers closer than this can collide under the perturbation,
    // 2 sqrt(η ‖Φ‖) = 2 ‖Φ‖ sqrt(ε) (written so that a large ‖Φ_y‖ — the damping shift
    // e^{σT} of a long period — does not overflow).
    let radius = 2.0 * fro * eps.sqrt();
    ws.delta.clear();
    ws.delta.resize(m, 0.0);
    if ws.lu.is_none() {
        ws.lu = Some(dense::ShiftedLu::new());
    }
    let lu = ws.lu.as_mut().expect("lu");
    let mut dom_condition = 1.0;
    let tiny = f64::MIN_POSITIVE.sqrt() * fro.max(1.0);
    // Hölder bound of each multiplier's cluster of k ≥ 2: (η ‖Φ‖^{k−1})^{1/k}.
    for i in 0..m {
        let mu = ws.mu[i];
        let k = ws
            .mu
            .iter()
            .filter(|z| (*z - mu).norm_sqr() <= radius * radius)
            .count()
            .max(2) as i32;
        // (η ‖Φ‖^{k−1})^{1/k} = ‖Φ‖ ε^{1/k}, without the overflow of ‖Φ‖^k.
        ws.delta[i] = if k == 2 {
            fro * eps.sqrt()
        } else {
            fro * eps.powf(1.0 / f64::from(k))
        };
    }
    // The first-order bound κ(μ) η where it can matter: the dominant multiplier (its
    // conjugate shares κ), and any other whose cluster bound could reach ρ_y + δ_0. A
    // multiplier left at its cluster bound (an upper bound of δμ) only widens [ρ_lo, ρ_hi].
    let mut hi0 = f64::INFINITY;
    for i in 0..m {
        let mu = ws.mu[i];
        // A small multiplier is skipped only when its cluster bound cannot reach ρ_y + δ_0:
        // on a long period with strongly non-proportional damping Φ_y is far from normal
        // (‖Φ_y‖ ≫ ρ_y) and the cluster bound of a tiny, isolated multiplier can exceed ρ_y;
        // its first-order bound κη is then the one that applies.
        if i > 0 && mu.norm() + ws.delta[i] <= hi0 {
            continue;
        }
        if i == 1 && mu == ws.mu[0].conj() {
            ws.delta[1] = ws.delta[0];
            continue;
        }
        // Right and left eigenvectors by two inverse iterations each.
        let shift = mu + Complex64::new(INVERSE_SHIFT, INVERSE_SHIFT) * mu.norm().max(fro * 1e-3);
        lu.factor(&ws.phi, m, shift, tiny);
        ws.x.clear();
        ws.x.extend((0..m).map(|j| Complex64::new(1.0, 0.1 * j as f64)));
        ws.y.clear();
        ws.y.extend_from_slice(&ws.x);
        for _ in 0..2 {
            lu.solve(&mut ws.x, &mut ws.tmp);
            dense::normalise(&mut ws.x);
            lu.solve_adjoint(&mut ws.y, &mut ws.tmp);
            dense::normalise(&mut ws.y);
        }
        let dot: Complex64 = ws.y.iter().zip(&ws.x).map(|(a, b)| a.conj() * b).sum();
        let kappa = 1.0 / dot.norm().max(f64::MIN_POSITIVE);
        ws.delta[i] = (kappa * eta).min(ws.delta[i]);
        if i == 0 {
            dom_condition = kappa;
            ws.dom.clear();
            ws.dom.extend_from_slice(&ws.x);
            hi0 = mu.norm() + ws.delta[0];
        }
    }
    let mut hi: f64 = 0.0;
    let mut lo: f64 = 0.0;
    for i in 0..m {
        let a = ws.mu[i].norm();
        hi = hi.max(a + ws.delta[i]);
        lo = lo.max(a - ws.delta[i]);
    }
    Ok(Spectrum {
        liouville_residual,
        liouville_basis,
        ln_rho_y: rho_y.ln() + ln_scale(log2_scale),
        ln_scale: ln_scale(log2_scale),
        lo_y: rho_y - lo.max(0.0),
        hi_y: hi - rho_y,
        dom_delta_y: ws.delta[0],
        dom_condition,
    })
}

/// Instability type of the dominant multiplier μ (δμ its error): a complex pair when its
/// imaginary part exceeds its error, else the sign of its real part.
fn classify(mu: Complex64, delta: f64) -> DriveInstability {
    if mu.im.abs() > delta {
        DriveInstability::NeimarkSacker
    } else if mu.re < 0.0 {
        DriveInstability::Flip
    } else {
        DriveInstability::Divergence
    }
}

/// One point of a map: what [`analyze`] decides there, without the multiplier list or the
/// label (the same monodromy and spectrum bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FloquetPoint {
    /// ρ = max |μ|.
    pub spectral_radius: f64,
    /// δρ.
    pub spectral_radius_error: f64,
    /// ln ρ (finite where ρ underflows).
    pub ln_rho: f64,
    /// Verdict ([`verdict`]).
    pub verdict: Verdict,
    /// How stability is lost: `Some` exactly when unstable.
    #[serde(with = "strutt_floquet::drive::drive_instability_field")]
    pub instability: Option<DriveInstability>,
    /// arg μ / T of the dominant multiplier (per unit τ).
    pub floquet_frequency: f64,
    /// Liouville residual.
    pub liouville_residual: f64,
}

fn point_from(
    sys: &FloquetSystem,
    period: f64,
    st: &kernel::MonoStats,
    opts: &FloquetOptions,
    ws: &mut FloquetWorkspace,
) -> Result<(FloquetPoint, Spectrum), FloquetTrainError> {
    let m = 2 * sys.n;
    let sp = spectrum(m, st.log_det_steps, st.log2_scale, opts.tolerance, ws)?;
    let sigma_t = sys.sigma() * period;
    let ln_rho = sp.ln_rho_y - sigma_t;
    // μ_x = e^{E ln 2 − σT} × the eigenvalues of ws.phi.
    let scale = (sp.ln_scale - sigma_t).exp();
    let rho = ln_rho.exp();
    let err = scale * sp.lo_y.max(sp.hi_y);
    let v = verdict(rho, err);
    let dom = ws.mu[0];
    let instability =
        (v == Verdict::Unstable).then(|| classify(dom * scale, sp.dom_delta_y * scale));
    Ok((
        FloquetPoint {
            spectral_radius: rho,
            spectral_radius_error: err,
            ln_rho,
            verdict: v,
            instability,
            floquet_frequency: dom.arg() / period,
            liouville_residual: sp.liouville_residual,
        },
        sp,
    ))
}

/// The map kernel: monodromy, eigen-solve, δρ and verdict at `rpm` in a reusable
/// workspace; deterministic (the same inputs give the same bits).
pub fn point(
    sys: &FloquetSystem,
    rpm: f64,
    opts: &FloquetOptions,
    ws: &mut FloquetWorkspace,
) -> Result<FloquetPoint, FloquetTrainError> {
    let (period, st) = monodromy_in(sys, rpm, opts, true, ws)?;
    Ok(point_from(sys, period, &st, opts, ws)?.0)
}

/// The tongue an unstable point is in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainTongue {
    /// Primary (one mode) or sum combination (two modes).
    pub kind: TongueKind,
    /// Mode indices (ascending frequency, as [`FloquetSystem::modes`]).
    pub modes: Vec<usize>,
    /// Order n: n Ω_mesh = 2ω_i (primary) or ω_i + ω_j (sum), with the response
    /// frequencies of the Floquet solution (locked to the excitation inside the tongue).
    pub order: u64,
    /// The train mesh whose frequency the order counts (the mesh of this order that loads
    /// the mode(s) most); `None` when no mesh's cycle count divides the combination (then
    /// `order` counts the base frequency 2π/T).
    pub mesh: Option<usize>,
    /// Response frequencies (per unit τ) of the Floquet solution, one per mode.
    pub response_omega: Vec<f64>,
    /// Input speed (rpm) at the tongue centre (the natural frequencies exactly in
    /// resonance).
    pub centre_rpm: f64,
    /// Share of the Floquet mode's energy in the labelled mode(s).
    pub energy_share: f64,
}

/// Result of the train's Floquet analysis at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainFloquetResult {
    /// Input speed (rpm).
    pub rpm: f64,
    /// Multipliers (descending modulus, ties +im first), [re, im].
    pub multipliers: Vec<Complex64>,
    /// Error estimate δμ of each multiplier.
    pub multiplier_errors: Vec<f64>,
    /// Exponents ln μ / T (per unit τ; real part exact in log space).
    pub exponents: Vec<Complex64>,
    /// ρ.
    pub spectral_radius: f64,
    /// δρ.
    pub spectral_radius_error: f64,
    /// 1 − ρ.
    pub margin: f64,
    /// Verdict ([`verdict`]).
    pub verdict: Verdict,
    /// How stability is lost (`"none"` when not unstable).
    #[serde(with = "strutt_floquet::drive::drive_instability_field")]
    pub instability: Option<DriveInstability>,
    /// arg μ / T of the dominant multiplier.
    pub floquet_frequency: f64,
    /// Eigenvalue condition number of the dominant multiplier.
    pub dominant_condition: f64,
    /// The tongue the point is in (unstable points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tongue: Option<TrainTongue>,
    /// |det Φ_x / exp(−T tr Ĉ) − 1| (measured on the shifted monodromy).
    pub liouville_residual: f64,
    /// Where it was measured.
    pub liouville_basis: LiouvilleBasis,
    /// Common period T (non-dimensional) and in seconds.
    pub period: f64,
    /// T (s).
    pub period_s: f64,
    /// Φ_x(T), state (x, x') in the system's coordinates.
    pub monodromy: Vec<Vec<f64>>,
    /// Taylor steps plus squarings.
    pub steps: usize,
    /// Constant segments.
    pub segments: usize,
    /// Exponentials reused.
    pub reused: usize,
    /// Options.
    pub options: FloquetOptions,
}

/// Floquet analysis of `sys` at input speed `rpm`: multipliers with their errors, ρ ± δρ,
/// verdict, instability type and the tongue it is in, Liouville residual.
pub fn analyze_system(
    sys: &FloquetSystem,
    rpm: f64,
    opts: &FloquetOptions,
) -> Result<TrainFloquetResult, FloquetTrainError> {
    let mut ws = FloquetWorkspace::default();
    let (period, st) = monodromy_in(sys, rpm, opts, false, &mut ws)?;
    let m = 2 * sys.n;
    let mono = TrainMonodromy {
        phi_y: (0..m)
            .map(|i| ws.phi[i * m..(i + 1) * m].to_vec())
            .collect(),
        sigma: sys.sigma(),
        period,
        steps: st.steps,
        segments: ws.segs.count(),
        reused: st.reused,
        log_det_steps: st.log_det_steps,
        log2_scale: st.log2_scale,
    };
    let (p, sp) = point_from(sys, period, &st, opts, &mut ws)?;
    let sigma = sys.sigma();
    let scale = (sp.ln_scale - sigma * period).exp();
    let tongue = if p.verdict == Verdict::Unstable {
        label(sys, rpm, period, ws.mu[0], &ws.dom, p.instability)
    } else {
        None
    };
    Ok(TrainFloquetResult {
        rpm,
        multipliers: ws.mu.iter().map(|&z| z * scale).collect(),
        multiplier_errors: ws.delta.iter().map(|d| d * scale).collect(),
        exponents: ws
            .mu
            .iter()
            .map(|z| {
                Complex64::new(
                    (z.norm().ln() + sp.ln_scale) / period - sigma,
                    z.arg() / period,
                )
            })
            .collect(),
        spectral_radius: p.spectral_radius,
        spectral_radius_error: p.spectral_radius_error,
        margin: 1.0 - p.spectral_radius,
        verdict: p.verdict,
        instability: p.instability,
        floquet_frequency: p.floquet_frequency,
        dominant_condition: sp.dom_condition,
        tongue,
        liouville_residual: sp.liouville_residual,
        liouville_basis: sp.liouville_basis,
        period,
        period_s: period / sys.omega_ref,
        monodromy: mono.phi_x(),
        steps: st.steps,
        segments: mono.segments,
        reused: st.reused,
        options: *opts,
    })
}

/// [`analyze_system`] on `train` with its static contact state.
pub fn analyze(
    train: &GearTrain,
    rpm: f64,
    opts: &FloquetOptions,
) -> Result<TrainFloquetResult, FloquetTrainError> {
    analyze_system(&FloquetSystem::new(train)?, rpm, opts)
}

/// The tongue an unstable point is in, from its dominant Floquet solution: the modes that
/// carry its energy (its state at τ = 0 projected on the undamped modes: primary → the
/// mode with the most energy, Neimark–Sacker → the two), and the order from the response
/// frequencies, which inside a tongue are locked to the excitation: f = arg μ / T fixes
/// them modulo Ω_T = 2π/T, and of f + kΩ_T the one nearest each mode's natural frequency
/// is the response; then n Ω_m = 2ω (primary) or ω_a + ω_b (sum).
fn label(
    sys: &FloquetSystem,
    rpm: f64,
    period: f64,
    mu_y: Complex64,
    v: &[Complex64],
    kind: Option<DriveInstability>,
) -> Option<TrainTongue> {
    let kind = kind?;
    let n = sys.n;
    if sys.modes.is_empty() || v.len() != 2 * n {
        return None;
    }
    let sigma = sys.sigma();
    // x = y, x' = y' − σ y at τ = 0.
    let energy: Vec<f64> = sys
        .modes
        .iter()
        .map(|md| {
            let (mut a, mut b) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
            for i in 0..n {
                a += v[i] * md.psi[i];
                b += (v[n + i] - v[i] * sigma) * md.psi[i];
            }
            b.norm_sqr() + md.omega * md.omega * a.norm_sqr()
        })
        .collect();
    let total: f64 = energy.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mut idx: Vec<usize> = (0..energy.len()).collect();
    idx.sort_by(|&a, &b| energy[b].total_cmp(&energy[a]));
    let omega_t = 2.0 * PI / period;
    let f = mu_y.arg() / period;
    // Of |±f + kΩ_T| the value nearest ω.
    let response = |f: f64, w: f64| -> f64 {
        let mut best = f.abs();
        for target in [w, -w] {
            let k = ((target - f) / omega_t).round();
            let c = (f + k * omega_t).abs();
            if (c - w).abs() < (best - w).abs() {
                best = c;
            }
        }
        best
    };
    let (tkind, modes, resp) = match kind {
        DriveInstability::Flip | DriveInstability::Divergence => {
            let i = idx[0];
            (
                TongueKind::Primary,
                vec![i],
                vec![response(f, sys.modes[i].omega)],
            )
        }
        DriveInstability::NeimarkSacker => {
            if idx.len() < 2 {
                let i = idx[0];
                (
                    TongueKind::Primary,
                    vec![i],
                    vec![response(f, sys.modes[i].omega)],
                )
            } else {
                let (i, j) = (idx[0].min(idx[1]), idx[0].max(idx[1]));
                let a = response(f, sys.modes[i].omega);
                let b = response(-f, sys.modes[j].omega);
                (TongueKind::Sum, vec![i, j], vec![a, b])
            }
        }
    };
    let share = modes.iter().map(|&i| energy[i]).sum::<f64>() / total;
    let comb: f64 = if tkind == TongueKind::Primary {
        2.0 * resp[0]
    } else {
        resp[0] + resp[1]
    };
    let big_k = (comb / omega_t).round().max(0.0) as u64;
    // The mesh of this order that loads the mode(s) most.
    let loading = |mi: usize| -> f64 {
        let w = &sys.meshes[mi].w;
        modes
            .iter()
            .map(|&md| {
                let p: f64 = (0..n).map(|i| sys.modes[md].psi[i] * w[i]).sum();
                p * p
            })
            .product()
    };
    let best = (0..sys.meshes.len())
        .filter(|&mi| big_k > 0 && big_k.is_multiple_of(sys.meshes[mi].cycles))
        .max_by(|&a, &b| loading(a).total_cmp(&loading(b)));
    let (mesh, order, cycles) = match best {
        Some(mi) => (
            Some(sys.meshes[mi].index),
            big_k / sys.meshes[mi].cycles,
            sys.meshes[mi].cycles,
        ),
        None => (None, big_k, 1),
    };
    // Centre: n Ω_m(rpm_c) = Σ ω_modes, Ω_m ∝ rpm.
    let natural: f64 = if tkind == TongueKind::Primary {
        2.0 * sys.modes[modes[0]].omega
    } else {
        modes.iter().map(|&i| sys.modes[i].omega).sum()
    };
    let omega_m = 2.0 * PI * cycles as f64 / period;
    let centre_rpm = if order > 0 {
        rpm * natural / (order as f64 * omega_m)
    } else {
        f64::NAN
    };
    Some(TrainTongue {
        kind: tkind,
        modes,
        order,
        mesh,
        response_omega: resp,
        centre_rpm,
        energy_share: share,
    })
}
