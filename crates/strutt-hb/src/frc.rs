//! Frequency-response curves: harmonic balance continued in (coefficients, Ω) with the
//! generic pseudo-arclength driver, every point with its stability (Floquet), contact state
//! and harmonics; folds (jump frequencies), period doublings (a multiplier through −1) and
//! grazing (contact loss / back-side contact onset) refined; the zero-backlash curve alongside.

use crate::balance::{HarmonicBalance, NewtonOptions};
use crate::continuation::{
    self, ContinuationOptions, ContinuationProblem, EventKind, Outcome, Stats,
};
use crate::error::HbError;
use crate::piecewise::{PiecewiseMesh, SolverMethod};
use crate::response::{ContactState, PeriodicResponse, analyze_orbit};
use crate::truncation::Harmonics;
use serde::{Deserialize, Serialize};
use strutt_floquet::{FloquetOptions, Instability};
use strutt_model::Params;

/// Monitor index: period doubling, (1 + μ₁)(1 + μ₂).
pub const MONITOR_FLIP: usize = 0;
/// Monitor index: drive-side grazing, min x − b.
pub const MONITOR_GRAZE: usize = 1;
/// Monitor index: back-side grazing, min x + b.
pub const MONITOR_BACK: usize = 2;

/// Harmonic balance as a continuation problem in (z, Ω).
#[derive(Debug, Clone)]
pub struct HbProblem {
    /// The residual and its workspace.
    pub hb: HarmonicBalance,
    params: Params,
    floquet: FloquetOptions,
}

impl HbProblem {
    /// Problem for `params` (Ω free) with H harmonics.
    pub fn new(params: &Params, h: usize, floquet: FloquetOptions) -> Result<Self, HbError> {
        Ok(HbProblem {
            hb: HarmonicBalance::new(params, h)?,
            params: params.clone(),
            floquet,
        })
    }
}

impl ContinuationProblem for HbProblem {
    type Point = PeriodicResponse;
    type Error = HbError;
    fn dim(&self) -> usize {
        self.hb.dim()
    }
    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
        self.hb.residual(z, p, r);
    }
    fn residual_jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        jz: &mut [f64],
        jp: &mut [f64],
    ) {
        self.hb.residual_jacobian(z, p, r, jz, jp);
    }
    fn residual_scale(&self, p: f64) -> f64 {
        self.hb.forcing_scale(p)
    }
    fn evaluate(&mut self, z: &[f64], p: f64) -> Result<PeriodicResponse, HbError> {
        analyze_orbit(&mut self.hb, &self.params, z, p, &self.floquet)
    }
    fn monitor_count(&self) -> usize {
        if self.hb.backlash() > 0.0 { 3 } else { 1 }
    }
    fn monitor(&self, pt: &PeriodicResponse, i: usize) -> f64 {
        let b = self.hb.backlash();
        match i {
            MONITOR_FLIP => pt.stability.flip_indicator(),
            MONITOR_GRAZE => pt.min - b,
            MONITOR_BACK => pt.min + b,
            _ => f64::NAN,
        }
    }
}

/// Options of a frequency-response curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrcOptions {
    /// Lower end of the Ω window (the continuation starts here).
    pub omega_min: f64,
    /// Upper end of the Ω window.
    pub omega_max: f64,
    /// H fixed, or automatic: the curve is recomputed with H × 1.5 until the largest
    /// truncation estimate along it meets the tolerance.
    pub harmonics: Harmonics,
    /// Continuation options (`z_scale`, `p_scale` are set from the problem when left at 0).
    pub continuation: ContinuationOptions,
    /// Newton options of the zero-backlash curve.
    pub newton: NewtonOptions,
    /// Floquet options.
    pub floquet: FloquetOptions,
    /// Points of the zero-backlash (linear) curve overlaid when b > 0 (default 120).
    pub linear_points: usize,
    /// Solver (default: automatic, [`SolverMethod::auto_for`]; absent from the JSON when
    /// automatic — the branch's `method` gives the solver used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<SolverMethod>,
}

impl FrcOptions {
    /// Defaults for the window [omega_min, omega_max] and `params`.
    pub fn new(params: &Params, omega_min: f64, omega_max: f64) -> Self {
        FrcOptions {
            omega_min,
            omega_max,
            harmonics: Harmonics::auto_for(params),
            continuation: ContinuationOptions {
                z_scale: 0.0,
                p_scale: 0.0,
                ..ContinuationOptions::default()
            },
            newton: NewtonOptions::default(),
            floquet: FloquetOptions::default(),
            linear_points: DEFAULT_LINEAR_POINTS,
            method: None,
        }
    }

    /// Validate; the error names the field.
    pub fn validate(&self) -> Result<(), HbError> {
        let ok = |w: f64| w.is_finite() && w > 0.0;
        if !ok(self.omega_min) {
            return Err(HbError::InvalidOption {
                field: "omega_min",
                value: self.omega_min.to_string(),
                allowed: "finite and > 0".into(),
            });
        }
        if !(ok(self.omega_max) && self.omega_max > self.omega_min) {
            return Err(HbError::InvalidOption {
                field: "omega_max",
                value: self.omega_max.to_string(),
                allowed: format!("finite and > omega_min = {}", self.omega_min),
            });
        }
        self.harmonics.validate()?;
        self.newton.validate()?;
        let mut c = self.continuation;
        if c.z_scale == 0.0 {
            c.z_scale = 1.0;
        }
        if c.p_scale == 0.0 {
            c.p_scale = 1.0;
        }
        c.validate()?;
        self.floquet.validate().map_err(|e| HbError::InvalidOption {
            field: "floquet",
            value: format!("{:?}", self.floquet),
            allowed: e.to_string(),
        })
    }
}

/// Default number of points of the overlaid zero-backlash curve.
pub const DEFAULT_LINEAR_POINTS: usize = 120;
/// Default starting H of the automatic choice for the backlash curve.
pub const AUTO_START_BACKLASH: usize = 10;
/// Growth factor of H between automatic passes.
pub const AUTO_GROWTH: f64 = 1.5;

/// One point of the curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrcPoint {
    /// Arclength (weighted) from the start.
    pub s: f64,
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// max x.
    pub xmax: f64,
    /// min x.
    pub xmin: f64,
    /// max x' = dx/dτ.
    #[serde(default)]
    pub xdot_max: f64,
    /// min x' = dx/dτ.
    #[serde(default)]
    pub xdot_min: f64,
    /// Mean.
    pub mean: f64,
    /// RMS about the mean.
    pub rms: f64,
    /// Asymptotically stable (the verdict is stable).
    pub stable: bool,
    /// The Floquet verdict: stable, marginal (|ρ − 1| within δρ) or unstable.
    pub verdict: strutt_floquet::Verdict,
    /// Multipliers (serialized as [re, im]).
    pub multipliers: Vec<strutt_floquet::Complex64>,
    /// ρ.
    pub spectral_radius: f64,
    /// How stability is lost (`Some` exactly when unstable; JSON `"none"` otherwise).
    #[serde(with = "strutt_floquet::instability_field")]
    pub instability: Option<Instability>,
    /// Contact state.
    pub contact: ContactState,
    /// Fraction of the period with the teeth separated.
    pub separated_fraction: f64,
    /// Harmonic amplitudes sqrt(a_k² + b_k²), k = 1..H.
    pub harmonics: Vec<f64>,
    /// Mesh-force statistics F / (k_m l_c) over the period (`strutt_model::view`).
    pub force: strutt_model::ForceStats,
    /// dΩ/ds (sign change: fold).
    pub domega_ds: f64,
    /// Corrector iterations.
    pub newton_iterations: usize,
    /// Liouville residual of the orbit's monodromy.
    pub liouville_residual: f64,
    /// Mean-force identity residual |⟨k f(x)⟩ − F̄|.
    pub mean_force_residual: f64,
    /// Estimated relative truncation error.
    pub truncation_error: f64,
}

impl FrcPoint {
    pub(crate) fn from(s: f64, domega_ds: f64, iters: usize, r: &PeriodicResponse) -> Self {
        FrcPoint {
            s,
            omega: r.omega,
            amplitude: r.amplitude,
            xmax: r.max,
            xmin: r.min,
            xdot_max: r.velocity_max,
            xdot_min: r.velocity_min,
            mean: r.mean,
            rms: r.rms,
            stable: r.stability.stable,
            verdict: r.stability.verdict,
            multipliers: r.stability.multipliers.clone(),
            spectral_radius: r.stability.spectral_radius,
            instability: r.stability.instability,
            contact: r.contact,
            separated_fraction: r.separated_fraction,
            harmonics: r.harmonic_amplitudes.iter().map(|h| h.amplitude).collect(),
            force: r.force,
            domega_ds,
            newton_iterations: iters,
            liouville_residual: r.stability.liouville_residual,
            mean_force_residual: r.mean_force_residual,
            truncation_error: r.truncation_error,
        }
    }
}

/// What a grazing event is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GrazingKind {
    /// min x = b: the teeth start (or stop) separating.
    ContactLoss,
    /// min x = −b: back-side contact starts (or stops).
    BackContact,
}

/// A refined special point of the curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrcEvent {
    /// The point.
    pub point: FrcPoint,
    /// For grazing, which flank.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grazing: Option<GrazingKind>,
    /// |indicator| reached by the refinement (|dΩ/ds| for folds, |1 + tr + det| for
    /// period doubling, |min x ∓ b| for grazing).
    pub indicator: f64,
    /// Refinement iterations.
    pub iterations: usize,
    /// Index of the curve point before the event.
    pub after_index: usize,
}

/// A point of the zero-backlash curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearPoint {
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// max x.
    pub xmax: f64,
    /// min x.
    pub xmin: f64,
}

/// A frequency-response curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frc {
    /// How the orbits were computed.
    #[serde(default)]
    pub method: SolverMethod,
    /// H used (harmonic balance); for the exact flow the number of reported harmonics.
    pub harmonics: usize,
    /// Curve points in arclength order.
    pub points: Vec<FrcPoint>,
    /// Folds (jump frequencies).
    pub folds: Vec<FrcEvent>,
    /// Period doublings (a multiplier through −1).
    pub period_doublings: Vec<FrcEvent>,
    /// Grazing points.
    pub grazing: Vec<FrcEvent>,
    /// How the continuation ended.
    pub outcome: Outcome,
    /// Whether the whole window was traced.
    pub complete: bool,
    /// Largest truncation estimate along the curve.
    pub max_truncation_error: f64,
    /// Largest mean-force residual along the curve.
    pub max_mean_force_residual: f64,
    /// Largest Liouville residual along the curve.
    pub max_liouville_residual: f64,
    /// Work counters (of the final pass).
    pub stats: Stats,
    /// H of every pass (automatic H).
    pub passes: Vec<usize>,
    /// Zero-backlash curve (b > 0 only).
    pub linear: Vec<LinearPoint>,
    /// Options used (with the scales actually used).
    pub options: FrcOptions,
}

/// Trace the frequency-response curve of `params` over the window in `opts`.
///
/// Errors only for invalid input; numerical endings (Newton failure, step too small) are
/// the `outcome` of a returned, possibly partial, curve (`complete: false`).
///
/// The solver is `opts.method`, automatic by default: the exact piecewise flow
/// ([`crate::piecewise::frequency_response_exact`]) for rectangular or constant stiffness,
/// harmonic balance ([`frequency_response_hb`]) for smooth shapes.
pub fn frequency_response(params: &Params, opts: &FrcOptions) -> Result<Frc, HbError> {
    params.validate("")?;
    match opts
        .method
        .unwrap_or_else(|| SolverMethod::auto_for(params))
    {
        SolverMethod::PiecewiseExact if PiecewiseMesh::supports(params) => {
            crate::piecewise::frequency_response_exact(params, opts)
        }
        SolverMethod::PiecewiseExact => Err(HbError::InvalidOption {
            field: "method",
            value: "piecewise_exact".into(),
            allowed: "harmonic_balance for a smooth (cosine κ > 0 or Fourier) stiffness".into(),
        }),
        SolverMethod::HarmonicBalance => frequency_response_hb(params, opts),
    }
}

/// First H of the automatic choice (shared by the curve and the single point):
/// `min`, raised to [`AUTO_START_BACKLASH`] with backlash and to the highest STE order.
pub(crate) fn auto_start(params: &Params, min: usize, max: usize) -> usize {
    let max_order = params
        .ste
        .iter()
        .map(|s| s.order as usize)
        .max()
        .unwrap_or(1);
    let start = if params.backlash > 0.0 {
        AUTO_START_BACKLASH.max(min)
    } else {
        min
    };
    start.max(max_order).min(max)
}

/// Next H of the automatic choice: × [`AUTO_GROWTH`], capped.
pub(crate) fn auto_next(h: usize, hmax: usize) -> usize {
    (((h as f64) * AUTO_GROWTH).ceil() as usize)
        .max(h + 1)
        .min(hmax)
}

/// The curve by harmonic balance (any stiffness shape; H fixed or automatic: H grows
/// × 1.5 until the largest truncation estimate along the curve meets the tolerance, or the
/// cap is reached — then the curve at the cap is returned with `max_truncation_error`
/// above the tolerance, the same rule as [`crate::periodic_response_hb`]).
pub fn frequency_response_hb(params: &Params, opts: &FrcOptions) -> Result<Frc, HbError> {
    params.validate("")?;
    opts.validate()?;
    let mut opts = *opts;
    let max_order = params
        .ste
        .iter()
        .map(|s| s.order as usize)
        .max()
        .unwrap_or(1);
    let (mut h, tol, hmax) = match opts.harmonics {
        Harmonics::Fixed(h) => (h, f64::INFINITY, h),
        Harmonics::Auto {
            tolerance,
            min,
            max,
        } => (auto_start(params, min, max), tolerance, max),
    };
    // Zero-backlash curve: unique periodic orbit, direct solves on a grid; its peak
    // amplitude sets the arclength scale of the response.
    let linear = linear_curve(params, &opts, h.max(max_order))?;
    let peak = linear.iter().fold(0.0f64, |m, p| m.max(p.amplitude));
    if opts.continuation.z_scale == 0.0 {
        opts.continuation.z_scale = if peak > 0.0 { peak } else { 1.0 };
    }
    if opts.continuation.p_scale == 0.0 {
        opts.continuation.p_scale = opts.omega_max - opts.omega_min;
    }
    opts.continuation.validate()?;
    let mut passes = Vec::new();
    loop {
        passes.push(h);
        let mut frc = trace(params, &opts, h)?;
        frc.passes = passes.clone();
        if frc.max_truncation_error <= tol || h >= hmax || !frc.complete {
            if params.backlash > 0.0 {
                // The overlay with the final H (the first, used only for the arclength
                // scale, may be truncated: at low Ω the resonant harmonics lie above it).
                frc.linear = if h == passes[0].max(max_order) {
                    linear
                } else {
                    linear_curve(params, &opts, h.max(max_order))?
                };
            }
            return Ok(frc);
        }
        h = auto_next(h, hmax);
    }
}

fn linear_curve(params: &Params, opts: &FrcOptions, h: usize) -> Result<Vec<LinearPoint>, HbError> {
    let n = opts.linear_points.max(2);
    let p0 = Params {
        backlash: 0.0,
        ..params.clone()
    };
    let mut hb = HarmonicBalance::new(&p0, h)?;
    let mut z = vec![0.0; hb.dim()];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let w = opts.omega_min + (opts.omega_max - opts.omega_min) * i as f64 / (n - 1) as f64;
        hb.full_contact_solution(w, &mut z)?;
        hb.update_pieces(&z);
        let (lo, _, hi, _) = hb.grid().extrema(&z);
        // Shift by b so the curve is comparable with the backlash one (x = b + y).
        out.push(LinearPoint {
            omega: w,
            amplitude: 0.5 * (hi - lo),
            xmax: hi + params.backlash,
            xmin: lo + params.backlash,
        });
    }
    Ok(out)
}

/// The accepted points and the events of a continued branch of periodic orbits, as curve
/// points and (folds, period doublings, grazing points). Shared by the harmonic-balance and
/// the exact piecewise-flow curves.
pub(crate) fn curve_of(
    br: &continuation::Branch<PeriodicResponse>,
) -> (Vec<FrcPoint>, Vec<FrcEvent>, Vec<FrcEvent>, Vec<FrcEvent>) {
    let points: Vec<FrcPoint> = br
        .points
        .iter()
        .map(|p| FrcPoint::from(p.s, p.dp_ds, p.iterations, &p.data))
        .collect();
    let (mut folds, mut pds, mut grazing) = (vec![], vec![], vec![]);
    for e in &br.events {
        let ev = FrcEvent {
            point: FrcPoint::from(e.point.s, e.point.dp_ds, e.iterations, &e.point.data),
            grazing: match e.kind {
                EventKind::Monitor(MONITOR_GRAZE) => Some(GrazingKind::ContactLoss),
                EventKind::Monitor(MONITOR_BACK) => Some(GrazingKind::BackContact),
                _ => None,
            },
            indicator: e.indicator,
            iterations: e.iterations,
            after_index: e.after_index,
        };
        match e.kind {
            EventKind::Fold => folds.push(ev),
            EventKind::Monitor(MONITOR_FLIP) => pds.push(ev),
            EventKind::Monitor(_) => grazing.push(ev),
        }
    }
    (points, folds, pds, grazing)
}

/// One continuation pass with H harmonics.
fn trace(params: &Params, opts: &FrcOptions, h: usize) -> Result<Frc, HbError> {
    let mut q = HbProblem::new(params, h, opts.floquet)?;
    let mut z0 = vec![0.0; q.dim()];
    q.hb.full_contact_solution(opts.omega_min, &mut z0)?;
    let br = continuation::continue_branch(
        &mut q,
        &z0,
        opts.omega_min,
        opts.omega_max,
        &opts.continuation,
    );
    let (points, folds, pds, grazing) = curve_of(&br);
    let fold_max = |f: fn(&FrcPoint) -> f64| points.iter().map(f).fold(0.0f64, f64::max);
    Ok(Frc {
        method: SolverMethod::HarmonicBalance,
        harmonics: h,
        max_truncation_error: fold_max(|p| p.truncation_error),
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
        linear: vec![],
        options: *opts,
    })
}
