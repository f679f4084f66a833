//! The cross-checks of `strutt check`: the Floquet, harmonic-balance and shooting solvers
//! refereed by long RK4 runs, each comparison with a stated tolerance and a pass/fail.
//!
//! (a) **Floquet vs measured growth.** At each check Ω, the homogeneous mesh
//!     x'' + 2ζx' + k(τ)x = 0 is integrated by RK4 from (1, 0) over `growth_periods`
//!     periods, renormalising after every period and accumulating L_j = ln |y(jT)|; the
//!     measured rate σ is the least-squares slope of L_j against jT over the second half
//!     of the periods (the first half lets the non-dominant solution die out). It is
//!     compared with ln ρ / T from `strutt_floquet::analyze`; tolerance
//!     [`GROWTH_TOLERANCE_REL`] · max(|ln ρ|/T, 1/(PT)) (a complex pair makes |y(jT)| wobble
//!     by a bounded factor, whose effect on the slope decays like 1/(PT)). The verdicts must
//!     agree unless the point is marginal (|ln ρ|/T within the tolerance of 0).
//! (b) **Orbits.** At the orbit Ω: the HB orbit (`strutt_hb::periodic_response`, H automatic)
//!     is perturbed by [`ORBIT_PERTURBATION`] of its amplitude and integrated by RK4 until
//!     its Poincaré points repeat to [`LONG_RUN_TOLERANCE`]; the shooting orbit is found by
//!     Newton from the end of that run. Max |Δx| over one period relative to the amplitude:
//!     HB vs RK4 and HB vs shooting within max([`ORBIT_TOLERANCE`], [`HB_TRUNCATION_FACTOR`] ×
//!     the HB truncation estimate); shooting vs RK4 within [`ORBIT_TOLERANCE`].
//! (c) **Folds and jumps.** Over the window, the HB curve (`strutt_hb::frequency_response`),
//!     the shooting curve (same continuation driver) and up/down sweeps on a grid of
//!     `sweep_points`. HB and shooting must have the same folds, each pair within
//!     [`FOLD_TOLERANCE_REL`] · Ω; every sweep jump must contain a fold or a period doubling
//!     of the shooting curve in its Ω interval widened by one grid step — or, with none
//!     there, be a steep but continuous change: both of its end states on one stable
//!     shooting branch within [`BRANCH_MATCH_TOLERANCE`]. (A fold need not have a jump: a
//!     fold ending a branch that no sweep travels on rightly shows none; a sweep that misses
//!     a jump it must make leaves the stable branches and fails (d).) The window is the
//!     case's speed range (`CheckOptions::from_case`), [`DEFAULT_WINDOW`] only without one.
//! (d) **Stability vs reached states.** Every settled period-1 sweep point must lie on a
//!     stable part of the shooting and of the HB curve (the exact flow on a rectangular
//!     stiffness, named so): its amplitude within the curve's tolerance of the peak amplitude
//!     from the curve interpolated at its Ω, on a segment whose ends are not both unstable.
//!     The tolerance follows from the curve's method ([`BranchTolerance`], stated with its
//!     reason): [`BRANCH_MATCH_TOLERANCE`] for shooting and the exact flow (no truncation),
//!     plus [`HB_CURVE_TRUNCATION_FACTOR`] × the first-order truncation estimate at the H used
//!     for harmonic balance ([`hb_truncation_estimate`]; a stiffness with jumps has harmonics
//!     ∝ 1/k and converges slowly).
//!
//! The shooting curve of (c), (d) is continued in Ω bands of ratio ≤ [`SHOOTING_BAND_RATIO`],
//! each with the RK4 steps per period of its own lowest Ω.

use crate::poincare::PeriodicityOptions;
use crate::shooting::{ShootingFrc, ShootingFrcOptions, ShootingOptions, orbit_samples, shoot};
use crate::sweep::{PointOptions, PointOutcome, SweepOptions, SweepResult, steady_state, sweep};
use serde::{Deserialize, Serialize};
use strutt_floquet::{FloquetOptions, Verdict, analyze};
use strutt_hb::{Frc, FrcOptions, ResponseOptions, frequency_response, periodic_response};
use strutt_model::case::Axis;
use strutt_model::system::AsSystem;
use strutt_model::view::sig4;
use strutt_model::{GearMesh, Params};
use strutt_ode::Rk4;

/// Relative tolerance of the measured growth rate (see (a)).
pub const GROWTH_TOLERANCE_REL: f64 = 0.02;
/// Perturbation of the HB orbit's initial state before the long run, relative to its
/// amplitude.
pub const ORBIT_PERTURBATION: f64 = 0.01;
/// Periodicity tolerance ending the long RK4 run of (b).
pub const LONG_RUN_TOLERANCE: f64 = 1e-10;
/// Period cap of the long RK4 run of (b).
pub const LONG_RUN_MAX_PERIODS: usize = 5000;
/// Orbit-difference tolerance floor (relative to the amplitude): RK4 error and the
/// Floor of the orbit scale relative to the orbit's mean deflection (see `check_orbits`).
const ORBIT_RELATIVE_FLOOR: f64 = 1e-9;
/// Absolute floor of the orbit scale (l_c units): with the periodicity floor of the long run
/// (`poincare::SCALE_FLOOR` = 1e-12) the referee resolves orbits to ≈ 1e-22, far inside
/// ORBIT_TOLERANCE × this floor.
const ORBIT_ABSOLUTE_FLOOR: f64 = 1e-6;
/// remnant of the transient.
pub const ORBIT_TOLERANCE: f64 = 1e-6;
/// HB-vs-time-domain tolerance in units of the HB truncation estimate.
pub const HB_TRUNCATION_FACTOR: f64 = 10.0;
/// Fold-location tolerance relative to Ω (HB vs shooting).
pub const FOLD_TOLERANCE_REL: f64 = 1e-3;
/// Amplitude tolerance (relative to the peak amplitude of the curve) for a sweep point to
/// lie on a continuation curve.
pub const BRANCH_MATCH_TOLERANCE: f64 = 0.02;
/// Default least number of periods of the growth measurement.
pub const DEFAULT_GROWTH_PERIODS: usize = 60;
/// The growth measurement covers at least this non-dimensional time (so that the wobble
/// of a complex pair averages out of the slope at every Ω).
pub const GROWTH_MIN_TIME: f64 = 4000.0;
/// Relative slack on a curve segment's Ω range (the continuation places its last point on
/// the window boundary only to the refinement tolerance).
const SEGMENT_SLACK: f64 = 1e-9;
/// Default sweep grid points over the window.
pub const DEFAULT_SWEEP_POINTS: usize = 57;
/// Default window of (c), (d): around the primary resonance Ω ≈ 1.
pub const DEFAULT_WINDOW: (f64, f64) = (0.6, 1.4);
/// Largest continuation step for the check curves (dense enough to interpolate).
pub const CHECK_DS_MAX: f64 = 0.02;

/// Errors of the checks (invalid input or a solver that could not run at all).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CheckError {
    /// Invalid option.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    Invalid {
        /// Name.
        field: &'static str,
        /// Value.
        value: String,
        /// Allowed.
        allowed: String,
    },
    /// A solver failed.
    #[error("{solver} failed: {message}")]
    Solver {
        /// Which.
        solver: &'static str,
        /// Its message.
        message: String,
    },
}

fn solver(solver: &'static str) -> impl Fn(String) -> CheckError {
    move |message| CheckError::Solver { solver, message }
}

/// Most sweep points of checks (c), (d) (each point is a long RK4 run up and down).
pub const MAX_SWEEP_POINTS: usize = 2000;
/// Most periods of the growth measurement of check (a).
pub const MAX_GROWTH_PERIODS: usize = 100_000;

/// Options of the checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckOptions {
    /// Ω values of check (a) (empty: the case's Ω, 1 and 2: the operating point and the
    /// centres of the first two instability tongues).
    pub floquet_omegas: Vec<f64>,
    /// Ω of check (b) (default: the case's Ω; absent from the JSON then — the report's
    /// `orbit_omega` gives the Ω used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orbit_omega: Option<f64>,
    /// Ω window of checks (c), (d) (default [0.6, 1.4]; the report's `window` gives the one
    /// used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<(f64, f64)>,
    /// Sweep grid points over the window (default 57).
    pub sweep_points: usize,
    /// Least number of periods of the growth measurement (default 60; at least
    /// [`GROWTH_MIN_TIME`] of non-dimensional time is covered).
    pub growth_periods: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            floquet_omegas: vec![],
            orbit_omega: None,
            window: None,
            sweep_points: DEFAULT_SWEEP_POINTS,
            growth_periods: DEFAULT_GROWTH_PERIODS,
        }
    }
}

impl CheckOptions {
    /// The options a case implies: the window of checks (c), (d) is the case's own speed
    /// range — `[sweep] omega` or `rpm`, else `[frc] omega_min/omega_max` or
    /// `rpm_min/rpm_max`, else `[margin] omega_range` or `rpm_range` (rpm needs the gear
    /// data) — and only without any of them [`DEFAULT_WINDOW`] around the primary
    /// resonance; the sweep points from `[sweep] omega`/`rpm`.
    pub fn from_case(case: &strutt_model::Case) -> CheckOptions {
        let study = case.file.sweep.clone().unwrap_or_default();
        let conv = case.conversion.as_ref();
        let rpm = |a: f64, b: f64| conv.map(|c| (c.omega_from_rpm(a), c.omega_from_rpm(b)));
        let sweep_axis = study.omega.or(study.rpm);
        let window = study
            .omega
            .map(|a| (a.min, a.max))
            .or_else(|| study.rpm.and_then(|a| rpm(a.min, a.max)))
            .or_else(|| {
                let f = case.file.frc.as_ref()?;
                match (f.omega_min, f.omega_max, f.rpm_min, f.rpm_max) {
                    (Some(a), Some(b), _, _) => Some((a, b)),
                    (_, _, Some(a), Some(b)) => rpm(a, b),
                    _ => None,
                }
            })
            .or_else(|| {
                let m = case.file.margin.as_ref()?;
                match (m.omega_range, m.rpm_range) {
                    (Some([a, b]), _) => Some((a, b)),
                    (_, Some([a, b])) => rpm(a, b),
                    _ => None,
                }
            });
        CheckOptions {
            window,
            sweep_points: sweep_axis.map_or(DEFAULT_SWEEP_POINTS, |a| a.n),
            ..CheckOptions::default()
        }
    }
}

/// A compared value of a check row: a number, a yes/no fact (a verdict, a completed
/// continuation) or a count (folds, matched points). Serialized untagged, as the bare JSON
/// number, boolean or integer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CheckValue {
    /// A yes/no fact (e.g. "stable", "complete"; the row's note says which).
    Flag(bool),
    /// A count.
    Count(u64),
    /// A measured number.
    Number(f64),
}

impl CheckValue {
    /// Whether the value is finite (flags and counts always are).
    pub fn is_finite(&self) -> bool {
        match self {
            CheckValue::Number(x) => x.is_finite(),
            CheckValue::Flag(_) | CheckValue::Count(_) => true,
        }
    }

    /// The number of a `Number` value (`None` for a flag or a count).
    pub fn number(&self) -> Option<f64> {
        match self {
            CheckValue::Number(x) => Some(*x),
            CheckValue::Flag(_) | CheckValue::Count(_) => None,
        }
    }

    /// The value as text: a number through `number`, a flag as "yes"/"no", a count as an
    /// integer.
    pub fn render(&self, number: impl Fn(f64) -> String) -> String {
        match self {
            CheckValue::Number(x) => number(*x),
            CheckValue::Flag(b) => if *b { "yes" } else { "no" }.into(),
            CheckValue::Count(n) => n.to_string(),
        }
    }
}

impl From<f64> for CheckValue {
    fn from(x: f64) -> Self {
        CheckValue::Number(x)
    }
}

impl From<bool> for CheckValue {
    fn from(b: bool) -> Self {
        CheckValue::Flag(b)
    }
}

impl From<usize> for CheckValue {
    fn from(n: usize) -> Self {
        CheckValue::Count(n as u64)
    }
}

/// One row of the check table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    /// What is compared (with the check letter).
    pub name: String,
    /// First value (the solver under test).
    pub value_a: CheckValue,
    /// Second value (the referee).
    pub value_b: CheckValue,
    /// The compared difference (as defined in `note`).
    pub difference: f64,
    /// Tolerance on `difference`.
    pub tolerance: f64,
    /// difference ≤ tolerance (and any extra condition in `note`).
    pub pass: bool,
    /// Definition of the values and the difference.
    pub note: String,
}

/// The check table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckReport {
    /// Rows.
    pub rows: Vec<CheckRow>,
    /// Rows that passed.
    pub passed: usize,
    /// Rows that failed.
    pub failed: usize,
    /// All passed.
    pub all_pass: bool,
    /// Ω of check (b).
    pub orbit_omega: f64,
    /// Window of (c), (d).
    pub window: (f64, f64),
    /// Options used.
    pub options: CheckOptions,
    /// The tolerances of (d), per curve, with the reason each follows from its method.
    pub branch_tolerances: Vec<BranchTolerance>,
    /// The HB curve of (c) (for figures).
    #[serde(skip)]
    pub hb: Option<Frc>,
    /// The shooting curve of (c).
    #[serde(skip)]
    pub shooting: Option<ShootingFrc>,
    /// The sweeps of (c), (d).
    #[serde(skip)]
    pub sweeps: Option<SweepResult>,
}

fn row(
    name: impl Into<String>,
    a: impl Into<CheckValue>,
    b: impl Into<CheckValue>,
    diff: f64,
    tol: f64,
    note: impl Into<String>,
) -> CheckRow {
    CheckRow {
        name: name.into(),
        value_a: a.into(),
        value_b: b.into(),
        difference: diff,
        tolerance: tol,
        pass: diff <= tol,
        note: note.into(),
    }
}

/// Growth rate measured by RK4 on the homogeneous mesh (see (a)): (σ, steps per period).
pub fn measured_growth_rate(params: &Params, periods: usize) -> (f64, usize) {
    let m = crate::simulate::default_steps_per_period(params);
    let t = params.period();
    let mesh = GearMesh::new(params.clone());
    let sys = AsSystem(mesh.homogeneous());
    let rk = Rk4::new(t / m as f64);
    let mut y = [1.0, 0.0];
    let mut acc = 0.0;
    let mut logs = Vec::with_capacity(periods + 1);
    logs.push(0.0);
    for _ in 0..periods {
        rk.integrate(&sys, 0.0, &mut y, m, |_, _, _| {});
        let n = y[0].hypot(y[1]);
        acc += n.ln();
        y = [y[0] / n, y[1] / n];
        logs.push(acc);
    }
    // Least-squares slope over j ∈ [P/2, P].
    let j0 = periods / 2;
    let pts: Vec<(f64, f64)> = (j0..=periods).map(|j| (j as f64 * t, logs[j])).collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxy / sxx, m)
}

fn check_growth(
    params: &Params,
    omegas: &[f64],
    periods: usize,
    rows: &mut Vec<CheckRow>,
) -> Result<(), CheckError> {
    for &w in omegas {
        let p = params.with_omega(w);
        let fr = analyze(&p, &FloquetOptions::default())
            .map_err(|e| solver("Floquet")(e.to_string()))?;
        let t = p.period();
        let lam = fr.spectral_radius.ln() / t;
        let periods = periods.max((GROWTH_MIN_TIME / t).ceil() as usize);
        let (sigma, _) = measured_growth_rate(&p, periods);
        let tol = GROWTH_TOLERANCE_REL * lam.abs().max(1.0 / (periods as f64 * t));
        rows.push(row(
            format!("(a) growth rate at Ω = {}: ln ρ / T vs RK4", sig4(w)),
            lam,
            sigma,
            (lam - sigma).abs(),
            tol,
            format!(
                "ln ρ / T (Floquet, ρ = {:.6e}) vs least-squares slope of ln|y(jT)| over periods {}..{} of the homogeneous RK4 run",
                fr.spectral_radius,
                periods / 2,
                periods
            ),
        ));
        let floquet_stable = fr.verdict == Verdict::Stable;
        let sim_stable = sigma < 0.0;
        // A marginal Floquet verdict (|ρ − 1| within δρ) claims neither decay nor growth.
        let marginal = fr.verdict == Verdict::Marginal || lam.abs() <= tol;
        let mut r = row(
            format!("(a) verdict at Ω = {}: Floquet vs RK4", sig4(w)),
            floquet_stable,
            sim_stable,
            if floquet_stable == sim_stable {
                0.0
            } else {
                1.0
            },
            0.0,
            format!(
                "values: stable; Floquet {}, RK4 {} (σ = {sigma:.4e}){}",
                match fr.verdict {
                    strutt_floquet::Verdict::Stable => "stable",
                    strutt_floquet::Verdict::Marginal => "marginal",
                    strutt_floquet::Verdict::Unstable => "unstable",
                },
                if sim_stable { "decays" } else { "grows" },
                if marginal {
                    "; marginal point: agreement not required"
                } else {
                    ""
                }
            ),
        );
        r.pass = r.pass || marginal;
        rows.push(r);
    }
    Ok(())
}

/// max |x_a − x_b| over matching samples.
fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[1] - q[1]).abs())
        .fold(0.0, f64::max)
}

fn check_orbits(params: &Params, omega: f64, rows: &mut Vec<CheckRow>) -> Result<(), CheckError> {
    let p = params.with_omega(omega);
    let hb = periodic_response(&p, &ResponseOptions::default())
        .map_err(|e| solver("harmonic balance")(e.to_string()))?;
    // Differences (and the RK4 start perturbation) are relative to the orbit's amplitude,
    // floored relative to its mean deflection and absolutely (ORBIT_ABSOLUTE_FLOOR, in units
    // of l_c), so that an unforced case — the orbit x ≡ 0, which the long RK4 run approaches
    // from its perturbed start — is compared absolutely instead of dividing rounding-level
    // residues by a zero amplitude.
    let amp = hb
        .amplitude
        .max(ORBIT_RELATIVE_FLOOR * hb.mean.abs())
        .max(ORBIT_ABSOLUTE_FLOOR);
    // The HB (or, for piecewise-constant stiffness, exact-flow) orbit at the samples' times.
    let hb_orbit = |pts: &[[f64; 3]]| -> Result<Vec<[f64; 3]>, CheckError> {
        let taus: Vec<f64> = pts.iter().map(|q| q[0]).collect();
        let st = hb
            .states_at(&p, &taus)
            .map_err(|e| solver("harmonic balance")(e.to_string()))?;
        Ok(taus.iter().zip(st).map(|(&t, y)| [t, y[0], y[1]]).collect())
    };
    let y_hb0 = hb
        .states_at(&p, &[0.0])
        .map_err(|e| solver("harmonic balance")(e.to_string()))?[0];
    // Long RK4 run from the perturbed HB state.
    let popts = PointOptions {
        transient_periods: LONG_RUN_MAX_PERIODS,
        record_periods: 2,
        periodicity: PeriodicityOptions {
            tolerance: LONG_RUN_TOLERANCE,
            max_period: 1,
        },
        ..PointOptions::default()
    };
    let start = [y_hb0[0] + ORBIT_PERTURBATION * amp, y_hb0[1]];
    let long = steady_state(&p, start, &popts);
    if long.outcome == PointOutcome::Diverged {
        return Err(solver("long RK4 run")(format!("diverged at Ω = {omega}")));
    }
    let m = popts.steps_for(&p);
    let stride = (m / 512).max(1);
    let rk_orbit = orbit_samples(&p, long.end_state, 1, m, stride);
    let sopts = ShootingOptions::default();
    // Shooting starts from the HB state (not from the long run), so the two RK4 referees
    // reach the orbit independently.
    let sh = shoot(&p, y_hb0, 1, &sopts).map_err(|e| solver("shooting")(e.to_string()))?;
    let ms = sh.steps_per_period;
    let sh_orbit = orbit_samples(&p, sh.y0, 1, ms, (ms / 512).max(1));
    let trunc = if hb.truncation_error.is_finite() {
        hb.truncation_error
    } else {
        0.0
    };
    let tol_hb = ORBIT_TOLERANCE.max(HB_TRUNCATION_FACTOR * trunc);
    let d1 = max_diff(&hb_orbit(&rk_orbit)?, &rk_orbit) / amp;
    rows.push(row(
        format!("(b) orbit at Ω = {}: HB vs long-time RK4", sig4(omega)),
        hb.amplitude,
        long.amplitude,
        d1,
        tol_hb,
        format!(
            "amplitudes (half peak-to-peak); difference = max |x_HB − x_RK4| over a period / amplitude; H = {}, truncation estimate {:.2e}; RK4 from the HB state + {ORBIT_PERTURBATION} × amplitude, settled after {} periods ({})",
            hb.harmonics,
            trunc,
            long.transient_periods,
            match long.outcome {
                crate::sweep::PointOutcome::Settled => "settled",
                crate::sweep::PointOutcome::NotSettled => "NOT settled",
                crate::sweep::PointOutcome::Diverged => "DIVERGED",
            }
        ),
    ));
    let d2 = max_diff(&hb_orbit(&sh_orbit)?, &sh_orbit) / amp;
    rows.push(row(
        format!("(b) orbit at Ω = {}: HB vs shooting", sig4(omega)),
        hb.amplitude,
        sh.amplitude,
        d2,
        tol_hb,
        format!(
            "difference = max |x_HB − x_shoot| over a period / amplitude; shooting {} steps/period, {} Newton iterations",
            ms, sh.iterations
        ),
    ));
    // Shooting vs long RK4 on the RK4 grid of the long run.
    let sh_on_rk = orbit_samples(&p, sh.y0, 1, m, stride);
    let d3 = max_diff(&sh_on_rk, &rk_orbit) / amp;
    rows.push(row(
        format!(
            "(b) orbit at Ω = {}: shooting vs long-time RK4",
            sig4(omega)
        ),
        sh.amplitude,
        long.amplitude,
        d3,
        ORBIT_TOLERANCE,
        "difference = max |x_shoot − x_RK4| over a period / amplitude (same RK4 grid)",
    ));
    let mut r = row(
        format!("(b) stability at Ω = {}: HB vs shooting", sig4(omega)),
        hb.stability.stable,
        sh.stable,
        if hb.stability.stable == sh.stable {
            0.0
        } else {
            1.0
        },
        0.0,
        format!(
            "values: stable; ρ_HB = {:.6e}, ρ_shoot = {:.6e}; the long RK4 run returned to the orbit: {}",
            hb.stability.spectral_radius,
            sh.spectral_radius,
            d3 <= ORBIT_TOLERANCE
        ),
    );
    r.pass = r.pass && (sh.stable == (d3 <= ORBIT_TOLERANCE));
    rows.push(r);
    Ok(())
}

/// The shooting curve over [lo, hi] in bands of Ω ratio ≤ [`SHOOTING_BAND_RATIO`], each with
/// the RK4 steps per period of its own lowest Ω (one band over the whole window takes the
/// steps of its lowest Ω everywhere: 20–1000 rpm of a spur pair is an Ω ratio of 50, so the
/// orbits near the top of the window — where the folds are — were integrated with 50 times
/// the steps per natural period they need). Each band continues from the previous band's
/// last orbit, at the same arclength scales (so the same resolution as one continuation over
/// the window); band ends are moved off the folds of the HB (or exact-flow) curve `hb`, where
/// the branch is single-valued, so that each band's branch leaves through its far end.
pub fn banded_shooting(
    params: &Params,
    lo: f64,
    hi: f64,
    guess: [f64; 2],
    hb: &Frc,
) -> Result<ShootingFrc, CheckError> {
    let err = |e: crate::shooting::ShootingError| solver("shooting continuation")(e.to_string());
    let hb_curve: Vec<(f64, f64, bool)> = hb
        .points
        .iter()
        .map(|o| (o.omega, o.amplitude, o.stable))
        .collect();
    let single_valued = |w: f64| {
        curve_at(&hb_curve, w).len() <= 1
            && hb
                .folds
                .iter()
                .all(|f| (f.point.omega - w).abs() > BAND_FOLD_CLEARANCE * w)
    };
    let mut ends = vec![lo];
    let mut b = lo * SHOOTING_BAND_RATIO;
    while b < hi / BAND_MIN_LAST {
        // The nearest single-valued Ω below b (bands only shrink), else no break here.
        if let Some(w) = (0..BAND_SHIFTS)
            .map(|i| b * (1.0 - BAND_SHIFT_STEP * i as f64))
            .find(|&w| w > ends[ends.len() - 1] * BAND_MIN_LAST && single_valued(w))
        {
            ends.push(w);
        }
        b *= SHOOTING_BAND_RATIO;
    }
    ends.push(hi);
    let mut so = ShootingFrcOptions::new(lo, ends[1]);
    so.continuation.ds_max = CHECK_DS_MAX;
    // One arclength scale in Ω for every band: the whole window's width.
    so.continuation.p_scale = hi - lo;
    let mut sh = crate::shooting::shooting_frc(params, guess, &so).map_err(err)?;
    for w in ends.windows(2).skip(1) {
        let last = sh.points.last().map(|o| (o.omega, o.y0));
        let Some((w_last, y_last)) = last else { break };
        // Chain only from a branch that left its band through the far end.
        if !sh.outcome.is_complete() || (w_last - w[0]).abs() > BAND_END_SLACK * w[0] {
            break;
        }
        let mut o = ShootingFrcOptions::new(w[0], w[1]);
        o.continuation = sh.options.continuation;
        let next = crate::shooting::shooting_frc(params, y_last, &o).map_err(err)?;
        // The band's first point repeats the previous band's last.
        sh.points.extend(next.points.iter().skip(1).cloned());
        sh.domega_ds.extend(next.domega_ds.iter().skip(1));
        sh.folds.extend(next.folds);
        sh.period_doublings.extend(next.period_doublings);
        sh.grazing.extend(next.grazing);
        sh.stats.accepted += next.stats.accepted;
        sh.stats.rejected += next.stats.rejected;
        sh.stats.newton_iterations += next.stats.newton_iterations;
        sh.stats.refine_iterations += next.stats.refine_iterations;
        sh.stats.evaluations += next.stats.evaluations;
        sh.outcome = next.outcome;
        sh.options.omega_end = w[1];
    }
    Ok(sh)
}

/// The sweep grid (ascending) and the indices [a, b] of the part of it where the shooting
/// curve is continued: the Ω extent of the HB (or exact-flow) curve's points with contact loss
/// and of its folds, period doublings and grazing points, widened by the factor
/// [`NONLINEAR_MARGIN`] each way, extended to at least the top [`SHOOTING_BAND_RATIO`]× of
/// the window (so the curve exists for the chart), and snapped outward to grid speeds.
/// Outside it every orbit of the curve keeps the teeth in contact: the mesh is linear there
/// and has one periodic orbit per speed.
fn nonlinear_window(hb: &Frc, sw: &SweepResult) -> (Vec<f64>, usize, usize) {
    let mut grid: Vec<f64> = sw.up.points.iter().map(|s| s.omega).collect();
    grid.sort_by(f64::total_cmp);
    let n = grid.len();
    let (lo, hi) = (grid[0], grid[n - 1]);
    let events = hb
        .folds
        .iter()
        .chain(&hb.period_doublings)
        .chain(&hb.grazing)
        .map(|e| e.point.omega);
    let (mut a, mut b) = hb
        .points
        .iter()
        .filter(|p| p.contact != strutt_hb::ContactState::NoImpact)
        .map(|p| p.omega)
        .chain(events)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
            (a.min(w), b.max(w))
        });
    a = (a / NONLINEAR_MARGIN).min(hi / SHOOTING_BAND_RATIO).max(lo);
    b = if b.is_finite() {
        (b * NONLINEAR_MARGIN).min(hi)
    } else {
        hi
    };
    b = b.max(a);
    let i_a = grid.iter().rposition(|&w| w <= a).unwrap_or(0);
    let i_b = grid.iter().position(|&w| w >= b).unwrap_or(n - 1);
    // At least one grid step wide (the continuation needs two distinct ends).
    let i_b = i_b.max((i_a + 1).min(n - 1));
    let i_a = i_a.min(i_b.saturating_sub(1));
    (grid, i_a, i_b)
}

/// Factor by which the nonlinear part of the window is widened each way (see
/// `nonlinear_window`).
pub const NONLINEAR_MARGIN: f64 = 1.25;

/// Largest Ω ratio of one band of the check's shooting curve (see `banded_shooting`): the
/// steps per period of a band are those of its lowest Ω, at most this factor more than the
/// band's highest Ω needs.
pub const SHOOTING_BAND_RATIO: f64 = 2.0;
/// A band end keeps this relative distance in Ω from every fold of the HB curve.
const BAND_FOLD_CLEARANCE: f64 = 0.02;
/// Tries (and relative step) when moving a band end down off a fold.
const BAND_SHIFTS: usize = 10;
const BAND_SHIFT_STEP: f64 = 0.03;
/// No band narrower than this Ω ratio (the last one is merged into its neighbour).
const BAND_MIN_LAST: f64 = 1.2;
/// How close (relative) a band's last orbit must lie to the band end to start the next band.
const BAND_END_SLACK: f64 = 1e-6;

/// Amplitude of a curve interpolated at Ω on every segment crossing Ω: (amplitude,
/// segment has a stable end).
fn curve_at(points: &[(f64, f64, bool)], omega: f64) -> Vec<(f64, bool)> {
    points
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0], w[1]);
            let (lo, hi) = (a.0.min(b.0), a.0.max(b.0));
            let slack = SEGMENT_SLACK * hi.abs();
            if omega < lo - slack || omega > hi + slack {
                return None;
            }
            let t = if hi > lo {
                (omega - a.0) / (b.0 - a.0)
            } else {
                0.0
            };
            Some((a.1 + t * (b.1 - a.1), a.2 || b.2))
        })
        .collect()
}

fn check_folds_and_stability(
    params: &Params,
    window: (f64, f64),
    n: usize,
    rows: &mut Vec<CheckRow>,
    tolerances: &mut Vec<BranchTolerance>,
) -> Result<(Frc, ShootingFrc, SweepResult), CheckError> {
    let (lo, hi) = window;
    let mut fo = FrcOptions::new(params, lo, hi);
    fo.continuation.ds_max = CHECK_DS_MAX;
    let hb =
        frequency_response(params, &fo).map_err(|e| solver("HB continuation")(e.to_string()))?;
    let sw = sweep(
        params,
        &SweepOptions::new(
            params,
            Axis {
                min: lo,
                max: hi,
                n,
            },
        ),
    )
    .map_err(|e| solver("sweep")(e.to_string()))?;
    // The shooting curve is continued where the response is nonlinear (see
    // `nonlinear_window`); at the sweep speeds outside, where the teeth stay in contact and the
    // periodic orbit is the one of a linear system, shooting solves each speed directly from
    // the sweep's state.
    let (grid, i_a, i_b) = nonlinear_window(&hb, &sw);
    let (w_a, w_b) = (grid[i_a], grid[i_b]);
    let start = sw
        .up
        .points
        .iter()
        .find(|s| s.omega == w_a)
        .map_or(sw.up.points[0].end_state, |s| s.end_state);
    let sh = banded_shooting(params, w_a, w_b, start, &hb)?;
    let sopts = ShootingOptions::default();
    let mut direct: Vec<(f64, f64, bool)> = Vec::new();
    for s in sw
        .up
        .points
        .iter()
        .filter(|s| s.omega < w_a || s.omega > w_b)
    {
        let o = shoot(&params.with_omega(s.omega), s.end_state, 1, &sopts)
            .map_err(|e| solver("shooting")(e.to_string()))?;
        direct.push((s.omega, o.amplitude, o.stable));
    }
    let step = (hi - lo) / (n.max(2) - 1) as f64;
    // Completeness.
    rows.push(row(
        "(c) continuation reached the window end: HB, shooting",
        hb.complete,
        sh.outcome.is_complete(),
        if hb.complete && sh.outcome.is_complete() {
            0.0
        } else {
            1.0
        },
        0.0,
        format!(
            "values: complete; HB {} (H = {}), shooting {} over Ω ∈ [{}, {}] (the HB curve's contact loss, folds, period doublings and grazing, widened by a factor {} and to at least the top {}× of the window), direct shooting at the {} sweep speeds outside (teeth in contact there: one periodic orbit)",
            hb.outcome,
            hb.harmonics,
            sh.outcome,
            sig4(w_a),
            sig4(w_b),
            sig4(NONLINEAR_MARGIN),
            sig4(SHOOTING_BAND_RATIO),
            direct.len()
        ),
    ));
    // Folds: HB vs shooting.
    rows.push(row(
        "(c) number of folds: HB vs shooting",
        hb.folds.len(),
        sh.folds.len(),
        (hb.folds.len() as f64 - sh.folds.len() as f64).abs(),
        0.0,
        "counts of refined turning points in Ω over the window",
    ));
    for (i, f) in hb.folds.iter().enumerate() {
        let w = f.point.omega;
        let nearest = sh
            .folds
            .iter()
            .map(|s| s.omega)
            .min_by(|a, b| (a - w).abs().total_cmp(&(b - w).abs()));
        // Without any shooting fold the row fails with the fold's own Ω as the difference
        // (and value_b 0, the count of shooting folds): every output number stays finite.
        let (value_b, d) = match nearest {
            Some(x) => (CheckValue::Number(x), (x - w).abs()),
            None => (CheckValue::Count(0), w.abs()),
        };
        rows.push(row(
            format!("(c) fold {}: HB Ω vs shooting Ω", i + 1),
            w,
            value_b,
            d,
            FOLD_TOLERANCE_REL * w,
            format!(
                "HB fold at amplitude {:.5}; nearest shooting fold",
                f.point.amplitude
            ),
        ));
    }
    // Sweep jumps vs shooting folds / period doublings.
    let events: Vec<f64> = sh
        .folds
        .iter()
        .chain(sh.period_doublings.iter())
        .map(|o| o.omega)
        .collect();
    let sh_points: Vec<(f64, f64, bool)> = sh
        .points
        .iter()
        .map(|o| (o.omega, o.amplitude, o.stable))
        .collect();
    let sh_peak = sh_points
        .iter()
        .chain(&direct)
        .map(|c| c.1)
        .fold(0.0f64, f64::max)
        .max(1e-300);
    // The shooting orbits at Ω: on the continued curve inside its window, else the direct
    // solve at that sweep speed.
    let shooting_at = |w: f64| -> Vec<(f64, bool)> {
        if w >= w_a * (1.0 - SEGMENT_SLACK) && w <= w_b * (1.0 + SEGMENT_SLACK) {
            curve_at(&sh_points, w)
        } else {
            direct
                .iter()
                .filter(|d| (d.0 - w).abs() <= SEGMENT_SLACK * w)
                .map(|d| (d.1, d.2))
                .collect()
        }
    };
    for (dir, br) in [("up", &sw.up), ("down", &sw.down)] {
        for j in &br.jumps {
            let (a, b) = j.interval();
            let mid = 0.5 * (a + b);
            let nearest = events
                .iter()
                .copied()
                .min_by(|x, y| (x - mid).abs().total_cmp(&(y - mid).abs()));
            let tol = 0.5 * (b - a) + step;
            let near_event = nearest.is_some_and(|x| (x - mid).abs() <= tol);
            if !near_event {
                // No fold or period doubling near it: a steep but continuous change across a
                // narrow resonance (the sweep's jump detector sees a large step between two
                // grid points, in both directions). It is consistent only if one continuous
                // stable shooting branch runs through both sweep states: check that.
                let on_branch = |w: f64, amp: f64| {
                    shooting_at(w)
                        .iter()
                        .filter(|c| c.1)
                        .map(|c| (c.0 - amp).abs() / sh_peak)
                        .fold(f64::INFINITY, f64::min)
                };
                // The jump runs from its first grid point in the sweep's direction.
                let (w_from, w_to) = if dir == "up" { (a, b) } else { (b, a) };
                let miss = on_branch(w_from, j.amplitude_from).max(on_branch(w_to, j.amplitude_to));
                rows.push(row(
                    format!(
                        "(c) {dir}-sweep step {} → {}: both ends on one stable shooting branch (no fold)",
                        sig4(a),
                        sig4(b)
                    ),
                    j.amplitude_from,
                    j.amplitude_to,
                    if miss.is_finite() { miss } else { 1.0 },
                    BRANCH_MATCH_TOLERANCE,
                    "amplitudes before/after the step; difference = worst |A_sweep − A_branch| / peak amplitude at the two ends (no fold or period doubling within the interval widened by one step, so the change must be continuous along a stable branch)",
                ));
                continue;
            }
            let (value_b, d) = match nearest {
                Some(x) => (CheckValue::Number(x), (x - mid).abs()),
                None => (CheckValue::Count(0), mid.abs()),
            };
            rows.push(row(
                format!("(c) {dir}-sweep jump {} → {}: midpoint vs shooting fold", sig4(a), sig4(b)),
                mid,
                value_b,
                d,
                0.5 * (b - a) + step,
                format!(
                    "jump of the amplitude {:.4} → {:.4}; tolerance = half the jump interval + one Ω step ({step:.4}): the fold must lie in the interval widened by one step",
                    j.amplitude_from, j.amplitude_to
                ),
            ));
        }
    }
    // No row asks that every shooting fold have a sweep jump: a fold that ends a branch no
    // sweep travels on (e.g. the end of a stable branch only a down-sweep can land on, beyond
    // which the up-sweep is on another branch) rightly shows none. A sweep that fails to jump
    // where it must is caught by (d): its settled states would leave the stable branches.
    // (d) stability vs the states the sweeps reach.
    let hb_curve: Vec<(f64, f64, bool)> = hb
        .points
        .iter()
        .map(|o| (o.omega, o.amplitude, o.stable))
        .collect();
    let sweep_omegas: Vec<f64> = sw.up.points.iter().map(|s| s.omega).collect();
    let hb_peak = hb_curve
        .iter()
        .map(|c| c.1)
        .fold(0.0f64, f64::max)
        .max(1e-300);
    let hb_tol = curve_tolerance(params, &hb, &sweep_omegas, hb_peak);
    let hb_label = hb_tol.curve.clone();
    let sh_tol = BranchTolerance {
        curve: "shooting".into(),
        tolerance: BRANCH_MATCH_TOLERANCE,
        reason: format!(
            "shooting on RK4 periods: no truncation; {} of the peak for the sweep's settling and the curve's interpolation between its points",
            sig4(BRANCH_MATCH_TOLERANCE)
        ),
    };
    let hb_at = |w: f64| curve_at(&hb_curve, w);
    let curves: [(&str, &CurveAt<'_>, f64, f64); 2] = [
        ("shooting", &shooting_at, sh_tol.tolerance, sh_peak),
        (hb_label.as_str(), &hb_at, hb_tol.tolerance, hb_peak),
    ];
    for (label, curve, tol, peak) in curves {
        for (dir, br) in [("up", &sw.up), ("down", &sw.down)] {
            let pts: Vec<_> = br
                .points
                .iter()
                .filter(|s| s.outcome == PointOutcome::Settled && s.period() == Some(1))
                .collect();
            let mut worst = 0.0f64;
            let mut matched = 0usize;
            let mut worst_at = f64::NAN;
            for s in &pts {
                let cands = curve(s.omega);
                let best = cands
                    .iter()
                    .filter(|c| c.1)
                    .map(|c| (c.0 - s.amplitude).abs() / peak)
                    .fold(f64::INFINITY, f64::min);
                if best <= tol {
                    matched += 1;
                }
                if best > worst {
                    worst = best;
                    worst_at = s.omega;
                }
            }
            rows.push(row(
                format!("(d) {dir}-sweep period-1 states on a stable {label} branch"),
                matched,
                pts.len(),
                worst,
                tol,
                format!(
                    "value_a = sweep points matched / value_b = settled period-1 points; difference = worst |A_sweep − A_branch| / peak amplitude over stable segments ({}); {} other points (not period 1 or not settled)",
                    if worst_at.is_finite() {
                        format!("at Ω = {worst_at:.4}")
                    } else {
                        "no settled period-1 point to compare".to_string()
                    },
                    br.points.len() - pts.len()
                ),
            ));
        }
    }
    tolerances.push(sh_tol);
    tolerances.push(hb_tol);
    Ok((hb, sh, sw))
}

/// The (amplitude, stable) of a curve's orbits at Ω.
type CurveAt<'a> = dyn Fn(f64) -> Vec<(f64, bool)> + 'a;

/// The tolerance of one curve in (d) and why (stated in the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchTolerance {
    /// The curve: "shooting", "HB" (harmonic balance) or "exact flow".
    pub curve: String,
    /// Largest |A_sweep − A_curve| / peak accepted.
    pub tolerance: f64,
    /// How the tolerance follows from the method.
    pub reason: String,
}

/// Safety factor on the first-order truncation estimate of an HB curve (see
/// [`hb_truncation_estimate`]: it neglects the coupling of the dropped harmonics back into the
/// kept ones, a higher-order effect in the stiffness variation).
pub const HB_CURVE_TRUNCATION_FACTOR: f64 = 2.0;
/// Highest order summed by [`hb_truncation_estimate`] (beyond 40/Ω the terms fall off like
/// |κ_k| / (kΩ)², negligible).
pub const MAX_TRUNCATION_ORDER: usize = 100_000;
/// The sum runs to max(5H, 40/Ω).
const TRUNCATION_SPAN_H: usize = 5;
const TRUNCATION_SPAN_OMEGA: f64 = 40.0;

/// First-order estimate of what an H-harmonic balance drops at Ω: the response of the mesh
/// to its own harmonics k > H, each on the diagonal of the operator (exact for a constant
/// stiffness): Σ_{k>H} (F̄ |κ_k| + η_k k² Ω²) / |1 − k²Ω² + 2iζkΩ| — the stiffness harmonic κ_k
/// acting on the mean deflection F̄ and the STE harmonic η_k, both forcing order k. Every
/// harmonic of amplitude a changes the half peak-to-peak by at most a, so the sum bounds the
/// amplitude error to first order. For a stiffness with a jump κ_k ∝ 1/k (the rectangular
/// wave): the sum decays only like 1/H² and holds the free ringing near kΩ = 1 that an H below
/// 1/Ω misses altogether. `kappa` holds κ_k at index k − 1.
pub fn hb_truncation_estimate(params: &Params, kappa: &[f64], h: usize, omega: f64) -> f64 {
    let k_end = (TRUNCATION_SPAN_H * h)
        .max((TRUNCATION_SPAN_OMEGA / omega).ceil() as usize)
        .min(MAX_TRUNCATION_ORDER);
    let (z, fbar) = (params.zeta, params.fbar.abs());
    let mut sum = 0.0;
    for k in h + 1..=k_end {
        let kw = k as f64 * omega;
        let kap = kappa.get(k - 1).copied().unwrap_or(0.0);
        let eta: f64 = params
            .ste
            .iter()
            .filter(|e| e.order as usize == k)
            .map(|e| e.amplitude)
            .sum();
        // |1 − k²Ω² + 2iζkΩ|
        let d = (1.0 - kw * kw).hypot(2.0 * z * kw);
        sum += (fbar * kap + eta * kw * kw) / d;
    }
    sum
}

/// The (d) tolerance of the HB or exact-flow curve `hb` over the sweep's Ω values: the
/// exact flow has no truncation (the shooting curve's allowance); harmonic balance adds
/// [`HB_CURVE_TRUNCATION_FACTOR`] × its truncation estimate at the H used
/// ([`hb_truncation_estimate`], largest over the sweep's Ω, relative to the curve's peak).
fn curve_tolerance(params: &Params, hb: &Frc, omegas: &[f64], peak: f64) -> BranchTolerance {
    use strutt_hb::SolverMethod;
    match hb.method {
        SolverMethod::PiecewiseExact => BranchTolerance {
            curve: "exact flow".into(),
            tolerance: BRANCH_MATCH_TOLERANCE,
            reason: format!(
                "exact flow between the stiffness switches: no truncation; {} of the peak for the sweep's settling and the curve's interpolation between its points",
                sig4(BRANCH_MATCH_TOLERANCE)
            ),
        },
        SolverMethod::HarmonicBalance => {
            let h = hb.harmonics;
            let w_min = omegas.iter().copied().fold(f64::INFINITY, f64::min);
            let k_max = (TRUNCATION_SPAN_H * h)
                .max((TRUNCATION_SPAN_OMEGA / w_min).ceil() as usize)
                .min(MAX_TRUNCATION_ORDER);
            let mut kappa = vec![0.0; k_max];
            for c in params.stiffness.harmonics(k_max) {
                if let Some(v) = kappa.get_mut(c.order as usize - 1) {
                    *v = c.amplitude.abs();
                }
            }
            let (mut worst, mut at) = (0.0f64, f64::NAN);
            for &w in omegas {
                let e = hb_truncation_estimate(params, &kappa, h, w);
                if e > worst {
                    (worst, at) = (e, w);
                }
            }
            let rel = worst / peak;
            // How the stiffness harmonics fall off at the H used: κ_k ∝ k^−p, p from the
            // largest |κ| in [H/4, H/2] and in [H/2, H] (zero orders of a rectangular wave
            // skipped by taking maxima).
            let band_max = |a: usize, b: usize| {
                kappa[a.max(1) - 1..b.min(k_max)]
                    .iter()
                    .copied()
                    .fold(0.0f64, f64::max)
            };
            let (k1, k2) = (band_max(h / 4, h / 2), band_max(h / 2, h));
            let decay = if k1 > 0.0 && k2 > 0.0 && h >= 8 {
                format!(
                    "the stiffness harmonics fall off like k^−{} at H = {h} (1/k for a stiffness with jumps)",
                    sig4((k1 / k2).ln() / 2f64.ln())
                )
            } else {
                format!("H = {h}")
            };
            BranchTolerance {
                curve: "HB".into(),
                tolerance: BRANCH_MATCH_TOLERANCE + HB_CURVE_TRUNCATION_FACTOR * rel,
                reason: format!(
                    "harmonic balance truncated at H = {h}: {decay}; the harmonics it drops, Σ_(k>H) (F̄|κ_k| + η_k k²Ω²)/|1 − k²Ω² + 2iζkΩ|, are {} of the peak at Ω = {} (largest over the sweep); tolerance = {} + {} × that",
                    sig4(rel),
                    sig4(at),
                    sig4(BRANCH_MATCH_TOLERANCE),
                    sig4(HB_CURVE_TRUNCATION_FACTOR)
                ),
            }
        }
    }
}

/// Run all the checks for `params` (validated).
pub fn run_checks(params: &Params, opts: &CheckOptions) -> Result<CheckReport, CheckError> {
    params.validate("").map_err(|e| CheckError::Invalid {
        field: "params",
        value: String::new(),
        allowed: e.to_string(),
    })?;
    if opts.growth_periods < 4 {
        return Err(CheckError::Invalid {
            field: "growth_periods",
            value: opts.growth_periods.to_string(),
            allowed: "≥ 4".into(),
        });
    }
    if opts.sweep_points < 3 {
        return Err(CheckError::Invalid {
            field: "sweep_points",
            value: opts.sweep_points.to_string(),
            allowed: "≥ 3".into(),
        });
    }
    let window = opts.window.unwrap_or(DEFAULT_WINDOW);
    if !(window.0 > 0.0 && window.1 > window.0 && window.1.is_finite()) {
        return Err(CheckError::Invalid {
            field: "window",
            value: format!("{window:?}"),
            allowed: "0 < min < max".into(),
        });
    }
    let mut omegas = if opts.floquet_omegas.is_empty() {
        vec![params.omega, 1.0, 2.0]
    } else {
        opts.floquet_omegas.clone()
    };
    omegas.dedup();
    if let Some(w) = omegas.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return Err(CheckError::Invalid {
            field: "floquet_omegas",
            value: w.to_string(),
            allowed: "finite and > 0".into(),
        });
    }
    let orbit_omega = opts.orbit_omega.unwrap_or(params.omega);
    if !(orbit_omega.is_finite() && orbit_omega >= strutt_model::MIN_OMEGA) {
        return Err(CheckError::Invalid {
            field: "orbit_omega",
            value: strutt_model::fmt_value(orbit_omega),
            allowed: format!(
                "finite and ≥ {} (the lowest Ω strutt analyses)",
                strutt_model::MIN_OMEGA
            ),
        });
    }
    if let Some(w) = omegas.iter().find(|w| **w < strutt_model::MIN_OMEGA) {
        return Err(CheckError::Invalid {
            field: "floquet_omegas",
            value: strutt_model::fmt_value(*w),
            allowed: format!(
                "≥ {} (the lowest Ω strutt analyses)",
                strutt_model::MIN_OMEGA
            ),
        });
    }
    if window.0 < strutt_model::MIN_OMEGA {
        return Err(CheckError::Invalid {
            field: "window",
            value: format!("{window:?}"),
            allowed: format!(
                "MIN ≥ {} (the lowest Ω strutt analyses)",
                strutt_model::MIN_OMEGA
            ),
        });
    }
    if opts.sweep_points > MAX_SWEEP_POINTS {
        return Err(CheckError::Invalid {
            field: "sweep_points",
            value: opts.sweep_points.to_string(),
            allowed: format!("≤ {MAX_SWEEP_POINTS}"),
        });
    }
    if opts.growth_periods > MAX_GROWTH_PERIODS {
        return Err(CheckError::Invalid {
            field: "growth_periods",
            value: opts.growth_periods.to_string(),
            allowed: format!("≤ {MAX_GROWTH_PERIODS}"),
        });
    }
    let mut rows = Vec::new();
    check_growth(params, &omegas, opts.growth_periods, &mut rows)?;
    check_orbits(params, orbit_omega, &mut rows)?;
    let mut branch_tolerances = Vec::new();
    let (hb, sh, sw) = check_folds_and_stability(
        params,
        window,
        opts.sweep_points,
        &mut rows,
        &mut branch_tolerances,
    )?;
    let passed = rows.iter().filter(|r| r.pass).count();
    let failed = rows.len() - passed;
    Ok(CheckReport {
        passed,
        failed,
        all_pass: failed == 0,
        rows,
        orbit_omega,
        window,
        options: opts.clone(),
        branch_tolerances,
        hb: Some(hb),
        shooting: Some(sh),
        sweeps: Some(sw),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The truncation estimate against its closed form: with one stiffness harmonic κ_3 and
    /// one STE harmonic η_4, H = 2 drops exactly orders 3 and 4, so the estimate is
    /// F̄ κ_3 / |1 − 9Ω² + 6iζΩ| + η_4 16Ω² / |1 − 16Ω² + 8iζΩ|; with H = 4 nothing is
    /// dropped (0). Relative agreement to 1e-14 (two terms, rounding only).
    #[test]
    fn truncation_estimate_matches_the_dropped_harmonics() {
        let (zeta, omega, fbar, k3, e4) = (0.05, 0.2, 2.0, 0.1, 0.3);
        let p = Params {
            zeta,
            stiffness: strutt_model::stiffness::MeshStiffness::Fourier {
                harmonics: vec![strutt_model::params::Harmonic {
                    order: 3,
                    amplitude: k3,
                    phase: 0.0,
                }],
            },
            omega,
            fbar,
            ste: vec![strutt_model::params::Harmonic {
                order: 4,
                amplitude: e4,
                phase: 0.0,
            }],
            backlash: 0.0,
        };
        let kappa = [0.0, 0.0, k3];
        let d = |k: f64| (1.0 - k * k * omega * omega).hypot(2.0 * zeta * k * omega);
        let want = fbar * k3 / d(3.0) + e4 * 16.0 * omega * omega / d(4.0);
        let got = hb_truncation_estimate(&p, &kappa, 2, omega);
        assert!((got - want).abs() <= 1e-14 * want, "{got} vs {want}");
        assert_eq!(hb_truncation_estimate(&p, &kappa, 4, omega), 0.0);
    }

    #[test]
    fn check_values_serialize_as_bare_json_and_read_back() {
        // Untagged: a flag is a JSON boolean, a count an integer, a number a float; each
        // reads back as the same variant (a float with an integral value stays a number).
        let vals = [
            CheckValue::Flag(true),
            CheckValue::Count(57),
            CheckValue::Number(57.0),
            CheckValue::Number(-4.999874871549837e-2),
        ];
        let json = serde_json::to_string(&vals).unwrap();
        assert_eq!(json, "[true,57,57.0,-0.04999874871549837]");
        let back: Vec<CheckValue> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, vals);
        assert_eq!(CheckValue::Flag(false).render(sig4), "no");
        assert_eq!(CheckValue::Count(3).render(sig4), "3");
        assert!(!CheckValue::Number(f64::NAN).is_finite());
    }
}
