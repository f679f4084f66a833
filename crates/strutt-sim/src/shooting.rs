//! Periodic orbits by shooting: Newton on the period map with the variational equations,
//! and their continuation in Ω with the same pseudo-arclength driver as harmonic balance
//! (`strutt_hb::continuation`), giving a frequency-response curve exact up to the RK4 error.
//!
//! **Augmented system.** In the mesh phase s = Ωτ (so the period is 2π whatever Ω, and Ω
//! enters only through the vector field), with F(τ, y) the mesh field of `GearMesh`:
//!
//! ```text
//! y' = G(s, y) = F(s/Ω, y) / Ω                                  (state, 2)
//! Φ' = (J(s/Ω, y) / Ω) Φ,           Φ(0) = I                    (sensitivity ∂y/∂y₀, 2×2)
//! w' = (J / Ω) w + ∂G/∂Ω,           w(0) = 0                    (sensitivity ∂y/∂Ω, 2)
//! ∂G/∂Ω = −F/Ω² + [0, 2 (F_ste(τ) − F̄) / Ω²]                     (F_ste ∝ Ω² at fixed s)
//! ```
//!
//! one `System<8>` integrated by the workspace's one RK4 ([`strutt_ode::Rk4`]) with m steps per
//! period (h = 2π/m in s, i.e. T/m in τ). The backlash kinks x = ±b are located by the RK4's
//! switching functions. No saltation matrix is needed: the saltation matrix at a crossing of
//! the surface g(y) = x ∓ b is S = I + (G⁺ − G⁻) ∇gᵀ / (∇g·G⁻), and the dead-zone field is
//! continuous (f(±b) = 0 from both sides), so G⁺ = G⁻ and S = I: only the Jacobian switches
//! (f' = 1 ↔ 0), which kink location resolves. `tests/shooting.rs` checks Φ and w against
//! central differences of the period map across crossings.
//!
//! **Newton** on R(y₀, Ω) = y(2πk) − y₀ (period-k orbits for k > 1: shoot over kT), with
//! ∂R/∂y₀ = Φ(kT) − I and a backtracking line search. **Stability** from the monodromy
//! Φ(kT), fed to `strutt_floquet::analyze_monodromy` with ∫tr A = −2ζkT (one source of truth).

use crate::simulate::{DEFAULT_STEPS_PER_NATURAL_PERIOD, MIN_STEPS_PER_EXCITATION_PERIOD};
use crate::sweep::contact_state;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_cont::continuation::{
    self, ContinuationOptions, ContinuationProblem, EventKind, Outcome, Stats,
};
use strutt_floquet::{FloquetOptions, Instability, Verdict, analyze_monodromy};
use strutt_hb::ContactState;
use strutt_model::{GearMesh, Params, System};
use strutt_ode::{Rk4, StepStats};

/// Default RK4 steps per natural period of the stiffest state for shooting (twice the
/// simulation default: the orbit is compared with harmonic balance to 1e-9).
pub const SHOOTING_STEPS_PER_NATURAL_PERIOD: f64 = 2.0 * DEFAULT_STEPS_PER_NATURAL_PERIOD;
/// Default Newton tolerance: ‖R‖∞ ≤ tol · (1 + ‖y₀‖∞).
pub const DEFAULT_NEWTON_TOLERANCE: f64 = 1e-11;
/// Default Newton iteration cap.
pub const DEFAULT_MAX_ITERATIONS: usize = 40;
/// Field evaluations per RK4 step (k1 … k4).
const RK4_STAGES: u8 = 4;
/// Smallest line-search factor.
const MIN_LINE_SEARCH: f64 = 1.0 / 1024.0;

/// Errors of shooting.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ShootingError {
    /// An option or argument out of range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    Invalid {
        /// Name.
        field: &'static str,
        /// Value as written.
        value: String,
        /// Allowed range.
        allowed: String,
    },
    /// Newton did not converge.
    #[error(
        "shooting Newton did not converge at Ω = {omega} (period {period_multiple}T) after {iterations} iterations, residual {residual:.3e}"
    )]
    NewtonFailed {
        /// Ω.
        omega: f64,
        /// k of the period kT.
        period_multiple: usize,
        /// Iterations.
        iterations: usize,
        /// Last ‖R‖∞.
        residual: f64,
    },
    /// Φ − I singular (a multiplier at +1: a fold) or a non-finite state.
    #[error("shooting breakdown at Ω = {omega}: {what}")]
    Breakdown {
        /// Ω.
        omega: f64,
        /// What happened.
        what: String,
    },
    /// The Floquet analysis of the monodromy failed.
    #[error("Floquet analysis of the shooting orbit at Ω = {omega} failed: {message}")]
    Floquet {
        /// Ω.
        omega: f64,
        /// Message.
        message: String,
    },
}

/// Options of shooting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShootingOptions {
    /// RK4 steps per excitation period (default: ≥ 400 per natural period, ≥ 64 per period;
    /// absent from the JSON then).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_period: Option<usize>,
    /// Newton tolerance ‖R‖∞ ≤ tol · (1 + ‖y₀‖∞) (default 1e-11).
    pub tolerance: f64,
    /// Newton iteration cap (default 40).
    pub max_iterations: usize,
    /// Floquet options (verdict thresholds; the monodromy itself comes from the RK4).
    pub floquet: FloquetOptions,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            steps_per_period: None,
            tolerance: DEFAULT_NEWTON_TOLERANCE,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            floquet: FloquetOptions::default(),
        }
    }
}

impl ShootingOptions {
    /// Validate.
    pub fn validate(&self) -> Result<(), ShootingError> {
        let bad = |field, value: String, allowed: &str| ShootingError::Invalid {
            field,
            value,
            allowed: allowed.into(),
        };
        if self.steps_per_period == Some(0) {
            return Err(bad("steps_per_period", "0".into(), "≥ 1"));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1e-2) {
            return Err(bad("tolerance", self.tolerance.to_string(), "in (0, 1e-2)"));
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", "0".into(), "≥ 1"));
        }
        self.floquet
            .validate()
            .map_err(|e| bad("floquet", format!("{:?}", self.floquet), &e.to_string()))
    }

    /// Steps per period at `params` (the default from the natural and excitation periods).
    pub fn steps_for(&self, params: &Params) -> usize {
        self.steps_per_period
            .unwrap_or_else(|| shooting_steps_per_period(params))
    }
}

/// Default shooting steps per period: ≥ [`SHOOTING_STEPS_PER_NATURAL_PERIOD`] per natural
/// period 2π/sqrt(max k) and ≥ 64 per excitation period.
pub fn shooting_steps_per_period(params: &Params) -> usize {
    let kmax = params.stiffness.bounds().1.max(1.0);
    let t_nat = 2.0 * PI / kmax.sqrt();
    let m = (params.period() / t_nat * SHOOTING_STEPS_PER_NATURAL_PERIOD).ceil() as usize;
    m.max(MIN_STEPS_PER_EXCITATION_PERIOD)
}

/// The mesh with its variational equations in the phase s = Ωτ (see the module docs):
/// state [x, x', Φ₀₀, Φ₀₁, Φ₁₀, Φ₁₁, w₀, w₁].
///
/// **One-sided Jacobian at the kinks.** J jumps where x crosses ±b. `Rk4` splits a step at
/// a located crossing and starts the next sub-step just past it, so the first stage (k1)
/// of every (sub-)step lies on the side that holds for the whole sub-step, but the last
/// stage (k4) of the sub-step that ends at the crossing lies on the new side: evaluating
/// f'(x) there would put the switch on the wrong side of the sub-step. So the contact
/// indicator f'(x) is frozen at its k1 value for the four stages of each step (`Rk4::step`
/// evaluates the field exactly four times per step, k1 first); a k1 exactly on x = ±b (the
/// located crossing can land there) takes the side x' points to. The state equation uses
/// f(x) itself, which is continuous, so it is unaffected. Without these two rules Φ was
/// wrong by up to 7e-3 (relative) after two crossings, whatever the step.
#[derive(Debug, Clone)]
pub struct VariationalSystem {
    mesh: GearMesh,
    omega: f64,
    stage: std::cell::Cell<u8>,
    contact: std::cell::Cell<f64>,
}

impl VariationalSystem {
    /// For `params` (at its Ω).
    pub fn new(params: &Params) -> Self {
        VariationalSystem {
            omega: params.omega,
            mesh: GearMesh::new(params.clone()),
            stage: std::cell::Cell::new(0),
            contact: std::cell::Cell::new(1.0),
        }
    }
    /// The initial augmented state for y₀: [y₀, I, 0].
    pub fn initial(y0: [f64; 2]) -> [f64; 8] {
        [y0[0], y0[1], 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    }
}

/// f'(x) on the side the motion is entering: 1 in contact (|x| > b), 0 separated, and on a
/// switching surface (the located crossing can land exactly on x = ±b) the side towards which
/// x' points.
#[inline]
fn contact_indicator(b: f64, x: f64, v: f64) -> f64 {
    if b == 0.0 {
        return 1.0;
    }
    let into = if x == b {
        v > 0.0
    } else if x == -b {
        v < 0.0
    } else {
        x.abs() > b
    };
    if into { 1.0 } else { 0.0 }
}

impl System<8> for VariationalSystem {
    fn period(&self) -> f64 {
        2.0 * PI
    }
    #[inline]
    fn rhs(&self, s: f64, y: &[f64; 8], dy: &mut [f64; 8]) {
        let w = self.omega;
        let tau = s / w;
        let st = [y[0], y[1]];
        let mut f = [0.0; 2];
        self.mesh.rhs(tau, &st, &mut f);
        // f'(x) frozen at the k1 stage of the step (see the type docs).
        let stage = self.stage.get();
        if stage == 0 {
            self.contact
                .set(contact_indicator(self.mesh.backlash().b, y[0], y[1]));
        }
        self.stage.set((stage + 1) % RK4_STAGES);
        let p = &self.mesh.params;
        let j = [
            [0.0, 1.0],
            [-p.stiffness_at(tau) * self.contact.get(), -2.0 * p.zeta],
        ];
        let iw = 1.0 / w;
        dy[0] = f[0] * iw;
        dy[1] = f[1] * iw;
        // Φ' = (J/Ω) Φ, Φ row-major in y[2..6].
        for c in 0..2 {
            let (p0, p1) = (y[2 + c], y[4 + c]);
            dy[2 + c] = (j[0][0] * p0 + j[0][1] * p1) * iw;
            dy[4 + c] = (j[1][0] * p0 + j[1][1] * p1) * iw;
        }
        // w' = (J/Ω) w + ∂G/∂Ω.
        let ste = p.forcing_at(tau) - p.fbar;
        let iw2 = iw * iw;
        dy[6] = (j[0][0] * y[6] + j[0][1] * y[7]) * iw - f[0] * iw2;
        dy[7] = (j[1][0] * y[6] + j[1][1] * y[7]) * iw - f[1] * iw2 + 2.0 * ste * iw2;
    }
    fn jacobian(&self, s: f64, y: &[f64; 8], jac: &mut [[f64; 8]; 8]) {
        // The field is piecewise linear in x, so ∂J/∂x = 0 away from the kinks: the
        // augmented Jacobian is block lower-triangular with J/Ω on the diagonal blocks.
        let w = self.omega;
        let tau = s / w;
        let mut j = [[0.0; 2]; 2];
        self.mesh.jacobian(tau, &[y[0], y[1]], &mut j);
        *jac = [[0.0; 8]; 8];
        for r in 0..2 {
            for c in 0..2 {
                let v = j[r][c] / w;
                jac[r][c] = v;
                jac[2 + 2 * r][2 + 2 * c] = v;
                jac[3 + 2 * r][3 + 2 * c] = v;
                jac[6 + r][6 + c] = v;
                jac[6 + r][c] = -v / w;
            }
        }
    }
    fn switch_count(&self) -> usize {
        self.mesh.switch_count()
    }
    #[inline]
    fn switch_value(&self, i: usize, s: f64, y: &[f64; 8]) -> f64 {
        self.mesh.switch_value(i, s / self.omega, &[y[0], y[1]])
    }
}

/// The period map over kT with its derivatives, and statistics of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodMap {
    /// y(kT).
    pub end: [f64; 2],
    /// Φ(kT) = ∂y(kT)/∂y₀.
    pub monodromy: [[f64; 2]; 2],
    /// ∂y(kT)/∂Ω at fixed y₀.
    pub d_omega: [f64; 2],
    /// min x over the grid.
    pub min: f64,
    /// max x over the grid.
    pub max: f64,
    /// Mean of x over the grid.
    pub mean: f64,
    /// RMS of x about its mean over the grid.
    pub rms: f64,
    /// RK4 work.
    pub work: StepStats,
}

/// The period map of `params` (at its Ω) from y₀ over `k` periods, m steps per period.
pub fn period_map(params: &Params, y0: [f64; 2], k: usize, m: usize) -> PeriodMap {
    let sys = VariationalSystem::new(params);
    let rk = Rk4::new(2.0 * PI / m as f64);
    debug_assert_eq!(sys.stage.get(), 0);
    let mut y = VariationalSystem::initial(y0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut sum, mut sum2) = (0.0, 0.0);
    let n = k * m;
    let x0 = y0[0];
    let work = rk.integrate(&sys, 0.0, &mut y, n, |i, _, yk| {
        if i > 0 {
            lo = lo.min(yk[0]);
            hi = hi.max(yk[0]);
            let d = yk[0] - x0;
            sum += d;
            sum2 += d * d;
        }
    });
    let nf = n as f64;
    let md = sum / nf;
    PeriodMap {
        end: [y[0], y[1]],
        monodromy: [[y[2], y[3]], [y[4], y[5]]],
        d_omega: [y[6], y[7]],
        min: lo,
        max: hi,
        mean: x0 + md,
        rms: (sum2 / nf - md * md).max(0.0).sqrt(),
        work,
    }
}

/// A periodic orbit found by shooting, with its stability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodicOrbit {
    /// Ω.
    pub omega: f64,
    /// k: the orbit has period kT.
    pub period_multiple: usize,
    /// Initial state y(0) on the orbit (τ = 0, the Poincaré section).
    pub y0: [f64; 2],
    /// max x.
    pub max: f64,
    /// min x.
    pub min: f64,
    /// Mean of x.
    pub mean: f64,
    /// RMS about the mean.
    pub rms: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// Contact state.
    pub contact: ContactState,
    /// Stable (Floquet verdict of Φ(kT)).
    pub stable: bool,
    /// Multipliers of Φ(kT) (serialized as [re, im]).
    pub multipliers: Vec<strutt_floquet::Complex64>,
    /// Spectral radius.
    pub spectral_radius: f64,
    /// How stability is lost (`Some` exactly when unstable; JSON `"none"` otherwise).
    #[serde(with = "strutt_floquet::instability_field")]
    pub instability: Option<Instability>,
    /// tr Φ(kT).
    pub trace: f64,
    /// det Φ(kT).
    pub det: f64,
    /// Liouville residual |det Φ / e^{−2ζkT} − 1| (an RK4 accuracy estimate).
    pub liouville_residual: f64,
    /// Monodromy Φ(kT).
    pub monodromy: [[f64; 2]; 2],
    /// Newton iterations (0 for continuation points).
    pub iterations: usize,
    /// Final ‖R‖∞.
    pub residual: f64,
    /// RK4 steps per excitation period.
    pub steps_per_period: usize,
}

impl PeriodicOrbit {
    /// Period-doubling indicator (1 + μ₁)(1 + μ₂) = 1 + tr Φ + det Φ.
    pub fn flip_indicator(&self) -> f64 {
        1.0 + self.trace + self.det
    }
}

fn orbit_from_map(
    params: &Params,
    y0: [f64; 2],
    k: usize,
    m: usize,
    pm: &PeriodMap,
    floquet: &FloquetOptions,
) -> Result<PeriodicOrbit, ShootingError> {
    let period = k as f64 * params.period();
    let phi: Vec<Vec<f64>> = pm.monodromy.iter().map(|r| r.to_vec()).collect();
    let fr =
        analyze_monodromy(&phi, period, -2.0 * params.zeta * period, floquet).map_err(|e| {
            ShootingError::Floquet {
                omega: params.omega,
                message: e.to_string(),
            }
        })?;
    let res = (pm.end[0] - y0[0]).abs().max((pm.end[1] - y0[1]).abs());
    Ok(PeriodicOrbit {
        omega: params.omega,
        period_multiple: k,
        y0,
        max: pm.max,
        min: pm.min,
        mean: pm.mean,
        rms: pm.rms,
        amplitude: 0.5 * (pm.max - pm.min),
        contact: contact_state(params.backlash, pm.min),
        stable: fr.verdict == Verdict::Stable,
        multipliers: fr.multipliers.clone(),
        spectral_radius: fr.spectral_radius,
        instability: fr.instability,
        trace: fr.trace,
        det: fr.det,
        liouville_residual: fr.liouville_residual,
        monodromy: pm.monodromy,
        iterations: 0,
        residual: res,
        steps_per_period: m,
    })
}

/// Solve (Φ − I) d = r for the 2×2 case; None if singular.
fn solve_shift(phi: &[[f64; 2]; 2], r: [f64; 2]) -> Option<[f64; 2]> {
    let (a, b, c, d) = (phi[0][0] - 1.0, phi[0][1], phi[1][0], phi[1][1] - 1.0);
    let det = a * d - b * c;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([(d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det])
}

/// Shoot for the period-kT orbit of `params` (at its Ω) from the guess `guess`.
pub fn shoot(
    params: &Params,
    guess: [f64; 2],
    k: usize,
    opts: &ShootingOptions,
) -> Result<PeriodicOrbit, ShootingError> {
    opts.validate()?;
    if k == 0 {
        return Err(ShootingError::Invalid {
            field: "period_multiple",
            value: "0".into(),
            allowed: "≥ 1".into(),
        });
    }
    let m = opts.steps_for(params);
    let omega = params.omega;
    let norm = |v: [f64; 2]| v[0].abs().max(v[1].abs());
    let mut y = guess;
    let mut pm = period_map(params, y, k, m);
    let mut r = [pm.end[0] - y[0], pm.end[1] - y[1]];
    let mut res = norm(r);
    for it in 0..=opts.max_iterations {
        if !res.is_finite() {
            return Err(ShootingError::Breakdown {
                omega,
                what: "non-finite period map".into(),
            });
        }
        if res <= opts.tolerance * (1.0 + norm(y)) {
            let mut o = orbit_from_map(params, y, k, m, &pm, &opts.floquet)?;
            o.iterations = it;
            return Ok(o);
        }
        if it == opts.max_iterations {
            break;
        }
        let d = solve_shift(&pm.monodromy, r).ok_or_else(|| ShootingError::Breakdown {
            omega,
            what: "Φ − I singular (a multiplier at +1)".into(),
        })?;
        // Backtracking on ‖R‖∞.
        let mut lambda = 1.0;
        loop {
            let trial = [y[0] - lambda * d[0], y[1] - lambda * d[1]];
            let pt = period_map(params, trial, k, m);
            let rt = [pt.end[0] - trial[0], pt.end[1] - trial[1]];
            let rn = norm(rt);
            if rn < res || lambda <= MIN_LINE_SEARCH {
                y = trial;
                pm = pt;
                r = rt;
                res = rn;
                break;
            }
            lambda *= 0.5;
        }
    }
    Err(ShootingError::NewtonFailed {
        omega,
        period_multiple: k,
        iterations: opts.max_iterations,
        residual: res,
    })
}

/// The orbit from y₀ over k periods sampled on the RK4 grid (m steps per period, the plain
/// mesh in τ): (τ, x, x') at every `stride`-th step, ends included.
pub fn orbit_samples(
    params: &Params,
    y0: [f64; 2],
    k: usize,
    m: usize,
    stride: usize,
) -> Vec<[f64; 3]> {
    let sys = GearMesh::new(params.clone());
    let rk = Rk4::new(params.period() / m as f64);
    let mut y = y0;
    let stride = stride.max(1);
    let mut out = Vec::with_capacity(k * m / stride + 2);
    rk.integrate(&sys, 0.0, &mut y, k * m, |i, t, yk| {
        if i % stride == 0 {
            out.push([t, yk[0], yk[1]]);
        }
    });
    out
}

/// Monitor index: period doubling 1 + tr Φ + det Φ.
pub const MONITOR_FLIP: usize = 0;
/// Monitor index: drive-side grazing min x − b.
pub const MONITOR_GRAZE: usize = 1;
/// Monitor index: back-side grazing min x + b.
pub const MONITOR_BACK: usize = 2;

/// Shooting as a continuation problem in (y₀, Ω) for `strutt_hb::continuation`.
#[derive(Debug, Clone)]
pub struct ShootingProblem {
    params: Params,
    k: usize,
    m: usize,
    scale: f64,
    floquet: FloquetOptions,
}

impl ShootingProblem {
    /// Period-kT orbits of `params` (Ω free) with m steps per period (fixed along the
    /// branch, so that R is smooth in Ω) and residual scale `scale` (≈ the state size).
    pub fn new(params: &Params, k: usize, m: usize, scale: f64, floquet: FloquetOptions) -> Self {
        ShootingProblem {
            params: params.clone(),
            k,
            m,
            scale,
            floquet,
        }
    }
}

impl ContinuationProblem for ShootingProblem {
    type Point = PeriodicOrbit;
    type Error = ShootingError;
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
        let pm = period_map(&self.params.with_omega(p), [z[0], z[1]], self.k, self.m);
        r[0] = pm.end[0] - z[0];
        r[1] = pm.end[1] - z[1];
    }
    fn residual_jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        jz: &mut [f64],
        jp: &mut [f64],
    ) {
        let pm = period_map(&self.params.with_omega(p), [z[0], z[1]], self.k, self.m);
        r[0] = pm.end[0] - z[0];
        r[1] = pm.end[1] - z[1];
        jz[0] = pm.monodromy[0][0] - 1.0;
        jz[1] = pm.monodromy[0][1];
        jz[2] = pm.monodromy[1][0];
        jz[3] = pm.monodromy[1][1] - 1.0;
        jp[0] = pm.d_omega[0];
        jp[1] = pm.d_omega[1];
    }
    fn residual_scale(&self, _p: f64) -> f64 {
        self.scale
    }
    fn evaluate(&mut self, z: &[f64], p: f64) -> Result<PeriodicOrbit, ShootingError> {
        let params = self.params.with_omega(p);
        let y0 = [z[0], z[1]];
        let pm = period_map(&params, y0, self.k, self.m);
        orbit_from_map(&params, y0, self.k, self.m, &pm, &self.floquet)
    }
    fn monitor_count(&self) -> usize {
        if self.params.backlash > 0.0 { 3 } else { 1 }
    }
    fn monitor(&self, pt: &PeriodicOrbit, i: usize) -> f64 {
        let b = self.params.backlash;
        match i {
            MONITOR_FLIP => pt.flip_indicator(),
            MONITOR_GRAZE => pt.min - b,
            MONITOR_BACK => pt.min + b,
            _ => f64::NAN,
        }
    }
}

/// Options of a shooting frequency-response curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShootingFrcOptions {
    /// Start of the continuation (Ω of the starting orbit).
    pub omega_start: f64,
    /// End of the continuation window (either side of `omega_start`).
    pub omega_end: f64,
    /// k: period-kT orbits.
    pub period_multiple: usize,
    /// Shooting options (steps per period: default from the smallest Ω of the window).
    pub shooting: ShootingOptions,
    /// Continuation options (`z_scale`, `p_scale` 0: from the starting orbit's amplitude and
    /// the window width).
    pub continuation: ContinuationOptions,
}

impl ShootingFrcOptions {
    /// Defaults for the window from `omega_start` to `omega_end`.
    pub fn new(omega_start: f64, omega_end: f64) -> Self {
        ShootingFrcOptions {
            omega_start,
            omega_end,
            period_multiple: 1,
            shooting: ShootingOptions::default(),
            continuation: ContinuationOptions {
                z_scale: 0.0,
                p_scale: 0.0,
                ..ContinuationOptions::default()
            },
        }
    }
}

/// A frequency-response curve by shooting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShootingFrc {
    /// k.
    pub period_multiple: usize,
    /// RK4 steps per excitation period (fixed along the branch).
    pub steps_per_period: usize,
    /// The starting orbit (Newton at `omega_start`).
    pub start: PeriodicOrbit,
    /// Points in arclength order.
    pub points: Vec<PeriodicOrbit>,
    /// dΩ/ds at each point (sign change: fold).
    pub domega_ds: Vec<f64>,
    /// Folds (refined).
    pub folds: Vec<PeriodicOrbit>,
    /// Period doublings: a multiplier through −1 (refined).
    pub period_doublings: Vec<PeriodicOrbit>,
    /// Grazing points: min x = ±b (refined).
    pub grazing: Vec<PeriodicOrbit>,
    /// How the continuation ended.
    pub outcome: Outcome,
    /// Work counters of the driver.
    pub stats: Stats,
    /// Options used (scales resolved).
    pub options: ShootingFrcOptions,
}

/// Continue the period-kT orbit found by shooting from `guess` at `omega_start` over the
/// window to `omega_end` with the pseudo-arclength driver of `strutt_hb`.
pub fn shooting_frc(
    params: &Params,
    guess: [f64; 2],
    opts: &ShootingFrcOptions,
) -> Result<ShootingFrc, ShootingError> {
    let mut o = *opts;
    let bad = |field, v: f64| ShootingError::Invalid {
        field,
        value: v.to_string(),
        allowed: "finite and > 0".into(),
    };
    if !(o.omega_start.is_finite() && o.omega_start > 0.0) {
        return Err(bad("omega_start", o.omega_start));
    }
    if !(o.omega_end.is_finite() && o.omega_end > 0.0 && o.omega_end != o.omega_start) {
        return Err(bad("omega_end", o.omega_end));
    }
    let k = o.period_multiple;
    let lo = o.omega_start.min(o.omega_end);
    let m = o
        .shooting
        .steps_per_period
        .unwrap_or_else(|| shooting_steps_per_period(&params.with_omega(lo)));
    o.shooting.steps_per_period = Some(m);
    let start = shoot(&params.with_omega(o.omega_start), guess, k, &o.shooting)?;
    if o.continuation.z_scale == 0.0 {
        o.continuation.z_scale = start.amplitude.max(params.backlash).max(1e-6);
    }
    if o.continuation.p_scale == 0.0 {
        o.continuation.p_scale = (o.omega_end - o.omega_start).abs();
    }
    o.continuation
        .validate()
        .map_err(|e| ShootingError::Invalid {
            field: "continuation",
            value: format!("{:?}", o.continuation),
            allowed: e.to_string(),
        })?;
    let scale = 1.0 + start.y0[0].abs().max(start.y0[1].abs());
    let mut q = ShootingProblem::new(params, k, m, scale, o.shooting.floquet);
    let br = continuation::continue_branch(
        &mut q,
        &start.y0,
        o.omega_start,
        o.omega_end,
        &o.continuation,
    );
    let (mut folds, mut pds, mut graz) = (vec![], vec![], vec![]);
    for e in &br.events {
        let pt = e.point.data.clone();
        match e.kind {
            EventKind::Fold => folds.push(pt),
            EventKind::Monitor(MONITOR_FLIP) => pds.push(pt),
            EventKind::Monitor(_) => graz.push(pt),
        }
    }
    Ok(ShootingFrc {
        period_multiple: k,
        steps_per_period: m,
        start,
        domega_ds: br.points.iter().map(|p| p.dp_ds).collect(),
        points: br.points.into_iter().map(|p| p.data).collect(),
        folds,
        period_doublings: pds,
        grazing: graz,
        outcome: br.outcome,
        stats: br.stats,
        options: o,
    })
}
