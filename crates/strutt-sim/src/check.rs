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
//!     stable part of the shooting and of the HB curve: its amplitude within
//!     [`BRANCH_MATCH_TOLERANCE`] of the peak amplitude from the curve interpolated at its Ω,
//!     on a segment whose ends are not both unstable.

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
    let guess = sw.up.points[0].end_state;
    let mut so = ShootingFrcOptions::new(lo, hi);
    so.continuation.ds_max = CHECK_DS_MAX;
    let sh = crate::shooting::shooting_frc(params, guess, &so)
        .map_err(|e| solver("shooting continuation")(e.to_string()))?;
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
            "values: complete; HB {} (H = {}), shooting {}",
            hb.outcome, hb.harmonics, sh.outcome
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
        .map(|c| c.1)
        .fold(0.0f64, f64::max)
        .max(1e-300);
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
                    curve_at(&sh_points, w)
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
    let sh_curve: Vec<(f64, f64, bool)> = sh
        .points
        .iter()
        .map(|o| (o.omega, o.amplitude, o.stable))
        .collect();
    let hb_curve: Vec<(f64, f64, bool)> = hb
        .points
        .iter()
        .map(|o| (o.omega, o.amplitude, o.stable))
        .collect();
    for (label, curve) in [("shooting", &sh_curve), ("HB", &hb_curve)] {
        let peak = curve.iter().map(|c| c.1).fold(0.0f64, f64::max).max(1e-300);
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
                let cands = curve_at(curve, s.omega);
                let best = cands
                    .iter()
                    .filter(|c| c.1)
                    .map(|c| (c.0 - s.amplitude).abs() / peak)
                    .fold(f64::INFINITY, f64::min);
                if best <= BRANCH_MATCH_TOLERANCE {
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
                BRANCH_MATCH_TOLERANCE,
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
    Ok((hb, sh, sw))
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
            allowed: format!("finite and ≥ {} (MIN_OMEGA)", strutt_model::MIN_OMEGA),
        });
    }
    if let Some(w) = omegas.iter().find(|w| **w < strutt_model::MIN_OMEGA) {
        return Err(CheckError::Invalid {
            field: "floquet_omegas",
            value: strutt_model::fmt_value(*w),
            allowed: format!("≥ {} (MIN_OMEGA)", strutt_model::MIN_OMEGA),
        });
    }
    if window.0 < strutt_model::MIN_OMEGA {
        return Err(CheckError::Invalid {
            field: "window",
            value: format!("{window:?}"),
            allowed: format!("MIN ≥ {} (MIN_OMEGA)", strutt_model::MIN_OMEGA),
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
    let (hb, sh, sw) = check_folds_and_stability(params, window, opts.sweep_points, &mut rows)?;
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
        hb: Some(hb),
        shooting: Some(sh),
        sweeps: Some(sw),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
