//! Steady states by long RK4 runs, and up/down frequency sweeps with the state carried over.
//!
//! **One point** ([`steady_state`]): from a given state, integrate whole excitation periods
//! on the grid h = T/m (m from `steps_per_natural_period`, as in [`crate::simulate::default_steps_per_period`], unless fixed),
//! collecting the Poincaré points P_j = y(jT).
//! - *Transient*: discarded until the periodicity criterion of [`crate::poincare`] holds on
//!   the last 2·`max_period` section points (the orbit scale from the same periods), checked
//!   after every period from 2·`max_period` periods on; at most `transient_periods` periods
//!   (then the point is flagged not settled). With `early_exit = false` exactly
//!   `transient_periods` periods are discarded.
//! - *Record*: `record_periods` further periods: max, min, mean, RMS about the mean of x over
//!   every grid sample, the section points, the period (1, 2, …, or not periodic within the
//!   recorded periods) and the contact state (no impact: x > b throughout; single-sided:
//!   the teeth separate, x ≤ b somewhere or a located crossing of x = b, never x < −b;
//!   double-sided: x < −b somewhere).
//!
//! **Sweeps** ([`sweep`]): the Ω grid is traversed upwards and downwards; each point starts
//! from the end state of the previous one (the first from `initial`), so the sweep follows
//! one attractor until it ceases to exist and then jumps (hysteresis). The two directions
//! run in parallel (rayon), each sequential, so the output does not depend on the thread
//! count.
//!
//! **Jumps**: a step Ω_i → Ω_{i+1} of a sweep is a jump when the amplitude (half
//! peak-to-peak) changes by more than `jump_fraction` of the larger of the two amplitudes
//! and by more than [`JUMP_NEIGHBOUR_FACTOR`] times the change of each neighbouring step.

use crate::poincare::{Periodicity, PeriodicityOptions, detect_period};
use crate::simulate::{
    DEFAULT_STEPS_PER_NATURAL_PERIOD, MIN_STEPS_PER_EXCITATION_PERIOD, WorkCounts,
};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use strutt_hb::ContactState;
use strutt_model::case::Axis;
use strutt_model::{GearMesh, Params, System};
use strutt_ode::{Rk4, StepStats};

/// Default cap on transient periods per point.
pub const DEFAULT_TRANSIENT_PERIODS: usize = 200;
/// Default recorded periods per point.
pub const DEFAULT_RECORD_PERIODS: usize = 64;
/// Default relative amplitude change marking a jump.
pub const DEFAULT_JUMP_FRACTION: f64 = 0.2;
/// A jump must exceed the amplitude change of each neighbouring step by this factor.
pub const JUMP_NEIGHBOUR_FACTOR: f64 = 3.0;
/// Most recorded periods per point (each is stored: Poincaré samples).
pub const MAX_RECORD_PERIODS: usize = 100_000;
/// Most transient periods per point.
pub const MAX_TRANSIENT_PERIODS: usize = 1_000_000;
/// Most RK4 steps per excitation period.
pub const MAX_STEPS_PER_PERIOD: usize = 10_000_000;
/// Cap on the RK4 steps of one sweep or bifurcation diagram (all points, both directions,
/// full transients assumed): minutes on a few cores.
pub const MAX_STUDY_STEPS: f64 = 2e9;
/// Cap on the Poincaré samples a study stores (points × recorded periods; 8 bytes each).
pub const MAX_STUDY_SAMPLES: f64 = 5e7;

/// Refuse a study of `points` grid points (`directions` passes each) at worst-case
/// parameters `worst` whose RK4 steps or stored samples exceed the caps; the error names
/// the grid flag.
pub fn check_study_work(
    worst: &Params,
    points: usize,
    directions: usize,
    opts: &PointOptions,
    axis_field: &'static str,
) -> Result<(), StudyError> {
    let per_point =
        (opts.transient_periods + opts.record_periods) as f64 * opts.steps_for(worst) as f64;
    let steps = per_point * points as f64 * directions as f64;
    if steps > MAX_STUDY_STEPS {
        return Err(StudyError::invalid(
            axis_field,
            format!("{points} points"),
            &format!(
                "a grid whose RK4 work fits the cap: {steps:.2e} steps estimated ({} per point), cap {MAX_STUDY_STEPS:.0e} (fewer points, fewer transient/record periods, or a larger Ω)",
                strutt_model::fmt_value(per_point)
            ),
        ));
    }
    let samples = points as f64 * directions as f64 * opts.record_periods as f64;
    if samples > MAX_STUDY_SAMPLES {
        return Err(StudyError::invalid(
            "record_periods",
            opts.record_periods,
            &format!(
                "such that points × recorded periods ≤ {MAX_STUDY_SAMPLES:.0e} stored samples ({samples:.2e} here)"
            ),
        ));
    }
    Ok(())
}

/// Refuse a fixed `steps_per_period` too coarse for any of the parameter sets `sets`: the
/// step h = T/m must resolve the fastest natural or excitation frequency ω as a simulation's
/// user step must (ω·h ≤ [`crate::simulate::MAX_STEP_OMEGA`]); the error gives the smallest
/// m that does. Without a fixed m the default per point always resolves it.
pub fn check_fixed_steps<'a>(
    sets: impl IntoIterator<Item = &'a Params>,
    opts: &PointOptions,
) -> Result<(), StudyError> {
    let Some(m) = opts.steps_per_period else {
        return Ok(());
    };
    let mut need = 0usize;
    for p in sets {
        let w = crate::simulate::fastest_frequency(p);
        // ω·h = ω T / m ≤ MAX_STEP_OMEGA  ⇔  m ≥ ω T / MAX_STEP_OMEGA.
        let m_min = (w * p.period() / crate::simulate::MAX_STEP_OMEGA).ceil() as usize;
        need = need.max(m_min);
    }
    if m < need {
        return Err(StudyError::invalid(
            "steps_per_period",
            m,
            &format!(
                "at least {need}: the RK4 step T/m must resolve the fastest natural or excitation frequency ω of every point (ω·T/m ≤ {}, as for `strutt simulate --step`)",
                crate::simulate::MAX_STEP_OMEGA
            ),
        ));
    }
    Ok(())
}

/// |x| beyond this counts as divergence whatever the parameters (unbounded growth in a
/// parametric resonance; the backstop for ζ = 0, where [`divergence_bound`] has no bound).
pub const DIVERGENCE_LIMIT: f64 = 1e100;
/// A bounded steady state deviates from the static state by at most the forced-resonance
/// amplification 1/(2ζ) of the reference scale ([`reference_scale`]) times a parametric or
/// impact amplification; this factor leaves 10⁶ for the latter, so a deviation beyond
/// `DIVERGENCE_FACTOR` · S / min(1, 2ζ) is growth without bound.
pub const DIVERGENCE_FACTOR: f64 = 1e6;
/// Fewest recorded periods for the sustained-growth test.
pub const GROWTH_TEST_MIN_PERIODS: usize = 8;
/// The sustained-growth test needs the peak deviation to grow by at least this factor over
/// the record (a bounded transient still creeping towards its attractor after the transient
/// periods grows by far less, and its increments shrink).
pub const GROWTH_TEST_MIN_RATIO: f64 = 2.0;
/// ... and its increments to accelerate: the mean increment over the last quarter of the
/// record at least this factor times that over the first. Geometric growth g per period that
/// doubles over the record accelerates by ≥ 2^{3/4} ≈ 1.68; linear growth (an undamped
/// resonance) or a saturating approach does not accelerate.
pub const GROWTH_TEST_MIN_ACCELERATION: f64 = 1.5;

/// The scale S of a bounded motion: 1 + b + |F̄| + Σ η_n (1 + n²Ω²) (unit mean stiffness:
/// the static deflection, the backlash, and the quasi-static and inertial STE responses).
pub fn reference_scale(params: &Params) -> f64 {
    let w2 = params.omega * params.omega;
    1.0 + params.backlash
        + params.fbar.abs()
        + params
            .ste
            .iter()
            .map(|h| h.amplitude.abs() * (1.0 + (h.order * h.order) as f64 * w2))
            .sum::<f64>()
}

/// The deviation max(|x − x_s|, |x'|) from the static state beyond which a run has
/// diverged: `DIVERGENCE_FACTOR` · S / min(1, 2ζ), capped at [`DIVERGENCE_LIMIT`] (which is
/// all there is for ζ = 0).
pub fn divergence_bound(params: &Params) -> f64 {
    let amplification = 1.0 / (2.0 * params.zeta).min(1.0);
    (DIVERGENCE_FACTOR * reference_scale(params) * amplification).min(DIVERGENCE_LIMIT)
}

/// Why a run was declared diverged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceCriterion {
    /// The state became non-finite.
    NonFinite,
    /// The deviation from the static state exceeded [`divergence_bound`].
    ExceededBound,
    /// Not periodic, and the peak deviation rose in every recorded period, by at least
    /// [`GROWTH_TEST_MIN_RATIO`] over the record, with increments accelerating by at least
    /// [`GROWTH_TEST_MIN_ACCELERATION`] (geometric growth, not a linear or saturating one).
    SustainedGrowth,
}

/// The evidence of a diverged run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Divergence {
    /// The criterion that held.
    pub criterion: DivergenceCriterion,
    /// Excitation periods run when it held.
    pub periods: usize,
    /// The largest finite peak deviation max(|x − x_s|, |x'|) of one period.
    pub peak_deviation: f64,
    /// The bound of a bounded motion at these parameters ([`divergence_bound`]).
    pub bound: f64,
    /// Growth factor per period of the peak deviation over the last periods run (absent
    /// with fewer than two finite periods).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth_per_period: Option<f64>,
}

/// Periods over which `growth_per_period` is measured.
const GROWTH_WINDOW: usize = 16;

/// Per-period peak deviations of a run, and the divergence tests on them.
struct GrowthMonitor {
    xs: f64,
    bound: f64,
    peaks: Vec<f64>,
}

impl GrowthMonitor {
    fn new(params: &Params) -> Self {
        GrowthMonitor {
            xs: static_state(params)[0],
            bound: divergence_bound(params),
            peaks: Vec::new(),
        }
    }

    /// Peak deviation of one period's extent.
    fn peak(&self, e: &Extent) -> f64 {
        (e.hi[0] - self.xs)
            .abs()
            .max((e.lo[0] - self.xs).abs())
            .max(e.hi[1].abs())
            .max(e.lo[1].abs())
    }

    fn evidence(&self, criterion: DivergenceCriterion) -> Divergence {
        let finite: Vec<f64> = self
            .peaks
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let growth_per_period = (finite.len() >= 2).then(|| {
            let k = (finite.len() - 1).min(GROWTH_WINDOW);
            let (a, b) = (finite[finite.len() - 1 - k], finite[finite.len() - 1]);
            (b / a).powf(1.0 / k as f64)
        });
        Divergence {
            criterion,
            periods: self.peaks.len(),
            peak_deviation: finite.iter().fold(0.0f64, |m, &v| m.max(v)),
            bound: self.bound,
            growth_per_period: growth_per_period.filter(|g| g.is_finite()),
        }
    }

    /// Record one period (its extent and end state); `Some` when the run has diverged.
    fn period(&mut self, e: &Extent, y: &[f64; 2]) -> Option<Divergence> {
        let p = self.peak(e);
        self.peaks.push(p);
        if !(p.is_finite() && y[0].is_finite() && y[1].is_finite()) {
            Some(self.evidence(DivergenceCriterion::NonFinite))
        } else if p > self.bound || y[0].abs() > DIVERGENCE_LIMIT {
            Some(self.evidence(DivergenceCriterion::ExceededBound))
        } else {
            None
        }
    }

    /// The sustained-growth test on the last `record` periods.
    fn sustained_growth(&self, record: usize) -> Option<Divergence> {
        if record < GROWTH_TEST_MIN_PERIODS || self.peaks.len() < record {
            return None;
        }
        let p = &self.peaks[self.peaks.len() - record..];
        let rising = p.windows(2).all(|w| w[1] > w[0]);
        let q = record / 4;
        let first_inc = (p[q] - p[0]) / q as f64;
        let last_inc = (p[record - 1] - p[record - 1 - q]) / q as f64;
        (rising
            && p[record - 1] >= GROWTH_TEST_MIN_RATIO * p[0]
            && last_inc >= GROWTH_TEST_MIN_ACCELERATION * first_inc)
            .then(|| self.evidence(DivergenceCriterion::SustainedGrowth))
    }
}

/// serde: a NaN field (no value) is left out.
pub(crate) fn is_nan_value(v: &f64) -> bool {
    v.is_nan()
}

/// serde: a left-out field reads back as NaN.
pub(crate) fn nan_value() -> f64 {
    f64::NAN
}

/// A periodicity without a finite residual (a diverged run, or too few recorded points).
fn periodicity_undefined(p: &Periodicity) -> bool {
    !p.residual().is_finite()
}

fn undefined_periodicity() -> Periodicity {
    Periodicity::NotPeriodic {
        residual: f64::INFINITY,
    }
}

/// Errors of the time-domain studies (invalid options; the message names the field).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StudyError {
    /// An option outside its range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    Invalid {
        /// Option name.
        field: &'static str,
        /// The value, as written.
        value: String,
        /// Allowed range.
        allowed: String,
    },
}

impl StudyError {
    pub(crate) fn invalid(field: &'static str, value: impl ToString, allowed: &str) -> Self {
        StudyError::Invalid {
            field,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Options of one steady-state run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointOptions {
    /// Largest number of transient periods discarded (default 200).
    pub transient_periods: usize,
    /// Stop the transient as soon as the periodicity criterion holds (default true).
    pub early_exit: bool,
    /// Periods recorded after the transient (default 64).
    pub record_periods: usize,
    /// RK4 steps per excitation period (default: from `steps_per_natural_period`; absent
    /// from the JSON then — each point's `steps_per_period` gives the steps used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_period: Option<usize>,
    /// Without `steps_per_period`: m = ⌈T / T_nat · this⌉ (T_nat = 2π/sqrt(max k)), at least
    /// 64 per excitation period, at each Ω (default 200).
    pub steps_per_natural_period: f64,
    /// Periodicity criterion (transient end and reported period).
    pub periodicity: PeriodicityOptions,
}

impl Default for PointOptions {
    fn default() -> Self {
        PointOptions {
            transient_periods: DEFAULT_TRANSIENT_PERIODS,
            early_exit: true,
            record_periods: DEFAULT_RECORD_PERIODS,
            steps_per_period: None,
            steps_per_natural_period: DEFAULT_STEPS_PER_NATURAL_PERIOD,
            periodicity: PeriodicityOptions::default(),
        }
    }
}

impl PointOptions {
    /// Validate the ranges.
    pub fn validate(&self) -> Result<(), StudyError> {
        if self.record_periods == 0 || self.record_periods > MAX_RECORD_PERIODS {
            return Err(StudyError::invalid(
                "record_periods",
                self.record_periods,
                &format!("in [1, {MAX_RECORD_PERIODS}]"),
            ));
        }
        if self.transient_periods > MAX_TRANSIENT_PERIODS {
            return Err(StudyError::invalid(
                "transient_periods",
                self.transient_periods,
                &format!("≤ {MAX_TRANSIENT_PERIODS}"),
            ));
        }
        if self
            .steps_per_period
            .is_some_and(|m| m > MAX_STEPS_PER_PERIOD)
        {
            return Err(StudyError::invalid(
                "steps_per_period",
                self.steps_per_period.unwrap_or(0),
                &format!("≤ {MAX_STEPS_PER_PERIOD}"),
            ));
        }
        if self.steps_per_period == Some(0) {
            return Err(StudyError::invalid("steps_per_period", 0, "≥ 1"));
        }
        if !(self.steps_per_natural_period.is_finite() && self.steps_per_natural_period >= 1.0) {
            return Err(StudyError::invalid(
                "steps_per_natural_period",
                self.steps_per_natural_period,
                "finite and ≥ 1",
            ));
        }
        self.periodicity
            .validate()
            .map_err(|(f, v, a)| StudyError::invalid(f, v, a))
    }

    /// RK4 steps per excitation period at `params`.
    pub fn steps_for(&self, params: &Params) -> usize {
        self.steps_per_period.unwrap_or_else(|| {
            let kmax = params.stiffness.bounds().1.max(1.0);
            let t_nat = 2.0 * std::f64::consts::PI / kmax.sqrt();
            ((params.period() / t_nat * self.steps_per_natural_period).ceil() as usize)
                .max(MIN_STEPS_PER_EXCITATION_PERIOD)
        })
    }

    /// The transient criterion in words (recorded in results).
    pub fn transient_definition(&self) -> String {
        if self.early_exit {
            format!(
                "transient discarded until the last {} Poincaré points repeat (period ≤ {}) to {:.1e} of the orbit's peak-to-peak, checked every period; at most {} periods",
                2 * self.periodicity.max_period,
                self.periodicity.max_period,
                self.periodicity.tolerance,
                self.transient_periods
            )
        } else {
            format!(
                "fixed transient of {} periods discarded",
                self.transient_periods
            )
        }
    }
}

/// How a steady-state run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointOutcome {
    /// The transient criterion held (or the fixed transient was run).
    Settled,
    /// The criterion did not hold within `transient_periods` (chaos, quasi-periodicity or a
    /// slow transient); the record is taken anyway.
    NotSettled,
    /// The state grew without bound (non-finite, beyond [`divergence_bound`], or sustained
    /// growth over the record with no period): no steady state, no amplitude; the point's
    /// `divergence` holds the evidence.
    Diverged,
}

/// The steady state reached at one Ω.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteadyState {
    /// Ω.
    pub omega: f64,
    /// How the run ended.
    pub outcome: PointOutcome,
    /// Transient periods discarded.
    pub transient_periods: usize,
    /// Periods recorded.
    pub record_periods: usize,
    /// max x over the record (NaN, absent from JSON, for a diverged point).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub max: f64,
    /// min x over the record (NaN, absent from JSON, for a diverged point).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub min: f64,
    /// Mean of x over the record (NaN, absent from JSON, for a diverged point).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub mean: f64,
    /// RMS of x about its mean over the record (NaN, absent from JSON, for a diverged point).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub rms: f64,
    /// Half peak-to-peak (max − min)/2 (NaN, absent from JSON, for a diverged point: a
    /// growing response has no steady amplitude).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub amplitude: f64,
    /// Peak-to-peak of x' over the record (NaN, absent from JSON, for a diverged point).
    #[serde(default = "nan_value", skip_serializing_if = "is_nan_value")]
    pub velocity_peak_to_peak: f64,
    /// Period of the recorded motion (absent from JSON when undefined: a diverged point, or
    /// too few recorded periods to test).
    #[serde(
        default = "undefined_periodicity",
        skip_serializing_if = "periodicity_undefined"
    )]
    pub periodicity: Periodicity,
    /// The evidence of divergence (diverged points only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence: Option<Divergence>,
    /// Mesh-force statistics F / (k_m l_c) over the recorded steps (`strutt_model::view`);
    /// absent when nothing was recorded (a diverged point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<strutt_model::ForceStats>,
    /// Contact state over the record.
    pub contact: ContactState,
    /// Recorded Poincaré points y(jT), j = 0..=record_periods.
    pub poincare: Vec<[f64; 2]>,
    /// State at the end of the record (the next point's start).
    pub end_state: [f64; 2],
    /// RK4 steps per excitation period.
    pub steps_per_period: usize,
    /// RK4 work.
    pub work: WorkCounts,
}

impl SteadyState {
    /// The period, if periodic.
    pub fn period(&self) -> Option<usize> {
        self.periodicity.period()
    }
}

fn add(a: &mut StepStats, b: StepStats) {
    a.steps += b.steps;
    a.rhs_evals += b.rhs_evals;
    a.crossings += b.crossings;
}

/// Extremes of x and x' over one period.
#[derive(Clone, Copy)]
struct Extent {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Extent {
    const EMPTY: Extent = Extent {
        lo: [f64::INFINITY; 2],
        hi: [f64::NEG_INFINITY; 2],
    };
    #[inline]
    fn push(&mut self, y: &[f64; 2]) {
        for (i, &v) in y.iter().enumerate() {
            self.lo[i] = self.lo[i].min(v);
            self.hi[i] = self.hi[i].max(v);
        }
    }
    fn merge(&mut self, o: &Extent) {
        for i in 0..2 {
            self.lo[i] = self.lo[i].min(o.lo[i]);
            self.hi[i] = self.hi[i].max(o.hi[i]);
        }
    }
    fn scale(&self) -> [f64; 2] {
        [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1]]
    }
}

/// The gear mesh with k(τ) and the forcing tabulated at the half-steps τ = i h/2 of one
/// period (h = T/m): RK4 on the period-aligned grid evaluates its stages only there (the
/// k2/k3 stages share t + h/2, k4 shares the next step's t), so the transcendental
/// functions are evaluated once per period instead of four times per step. Any other τ
/// (sub-steps at located kinks) falls back to the model's own evaluation. Values come from
/// the same `Params::stiffness_at` / `forcing_at` calls at the same τ, and the field is the
/// same expression as `GearMesh::rhs`, so results are bitwise identical to integrating
/// `GearMesh` (tested).
#[derive(Debug, Clone)]
pub struct TabulatedMesh {
    mesh: GearMesh,
    inv_half_step: f64,
    /// Per half-step i: the exact stage times the integrator can form there, which differ by
    /// rounding (t = k h, (k − 1) h + h, t_prev + h' with h' = (t_prev + h) − t_prev, and the
    /// midpoints t + h/2, t + h'/2), each with (τ, k(τ), forcing(τ)).
    table: Vec<[(f64, f64, f64); 3]>,
}

impl TabulatedMesh {
    /// Tabulate `params` for m steps per period.
    pub fn new(params: &Params, m: usize) -> Self {
        let h = params.period() / m as f64;
        let at = |t: f64| (t, params.stiffness_at(t), params.forcing_at(t));
        let mut table = Vec::with_capacity(2 * m + 1);
        for k in 0..=m {
            let t = k as f64 * h;
            let prev = if k > 0 { (k - 1) as f64 * h } else { t };
            // Step from `prev` as `Rk4::advance` forms it with kink location on.
            let hp = (prev + h) - prev;
            table.push([at(t), at(prev + h), at(prev + hp)]);
            if k < m {
                let hk = (t + h) - t;
                let mid = at(t + 0.5 * h);
                table.push([mid, at(t + 0.5 * hk), mid]);
            }
        }
        TabulatedMesh {
            mesh: GearMesh::new(params.clone()),
            inv_half_step: 2.0 / h,
            table,
        }
    }

    #[inline]
    fn coefficients(&self, tau: f64) -> (f64, f64) {
        let i = (tau * self.inv_half_step).round();
        if i >= 0.0
            && let Some(e) = self.table.get(i as usize)
        {
            for &(t, k, f) in e {
                if t == tau {
                    return (k, f);
                }
            }
        }
        let p = &self.mesh.params;
        (p.stiffness_at(tau), p.forcing_at(tau))
    }
}

impl System<2> for TabulatedMesh {
    fn period(&self) -> f64 {
        self.mesh.period()
    }
    #[inline]
    fn rhs(&self, tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        let p = &self.mesh.params;
        let (k, f) = self.coefficients(tau);
        dy[0] = y[1];
        dy[1] = f - 2.0 * p.zeta * y[1] - k * self.mesh.backlash().f(y[0]);
    }
    #[inline]
    fn jacobian(&self, tau: f64, y: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        self.mesh.jacobian(tau, y, jac);
    }
    fn switch_count(&self) -> usize {
        self.mesh.switch_count()
    }
    #[inline]
    fn switch_value(&self, i: usize, tau: f64, y: &[f64; 2]) -> f64 {
        self.mesh.switch_value(i, tau, y)
    }
}

/// The steady state at `params.omega` from the state `y0` (parameters validated by the
/// caller, options by [`PointOptions::validate`]).
pub fn steady_state(params: &Params, y0: [f64; 2], opts: &PointOptions) -> SteadyState {
    let m = opts.steps_for(params);
    let h = params.period() / m as f64;
    let rk = Rk4::new(h);
    let sys = TabulatedMesh::new(params, m);
    let b = params.backlash;
    let mut y = y0;
    let mut work = StepStats::default();
    let window = 2 * opts.periodicity.max_period;
    let mut tail: VecDeque<[f64; 2]> = VecDeque::with_capacity(window + 1);
    let mut extents: VecDeque<Extent> = VecDeque::with_capacity(window + 1);
    tail.push_back(y);
    let mut outcome = if opts.early_exit {
        PointOutcome::NotSettled
    } else {
        PointOutcome::Settled
    };
    let mut growth = GrowthMonitor::new(params);
    let mut divergence: Option<Divergence> = None;
    // The whole run's extent (finite periods only) and its last finite state.
    let mut run_ext = Extent::EMPTY;
    let mut last_finite = y0;
    let mut transient = 0;
    let mut points_buf: Vec<[f64; 2]> = Vec::with_capacity(window + 1);
    // Transient.
    while transient < opts.transient_periods {
        let mut ext = Extent::EMPTY;
        let st = rk.integrate(&sys, 0.0, &mut y, m, |_, _, yk| ext.push(yk));
        add(&mut work, st);
        transient += 1;
        if let Some(d) = growth.period(&ext, &y) {
            divergence = Some(d);
            break;
        }
        run_ext.merge(&ext);
        last_finite = y;
        if !opts.early_exit {
            continue;
        }
        tail.push_back(y);
        extents.push_back(ext);
        if tail.len() > window + 1 {
            tail.pop_front();
            extents.pop_front();
        }
        if transient >= window {
            let mut all = Extent::EMPTY;
            extents.iter().for_each(|e| all.merge(e));
            points_buf.clear();
            points_buf.extend(tail.iter());
            if let Periodicity::Periodic { .. } =
                detect_period(&points_buf, all.scale(), &opts.periodicity)
            {
                outcome = PointOutcome::Settled;
                break;
            }
        }
    }
    // Record.
    let mut poincare = Vec::with_capacity(opts.record_periods + 1);
    let mut recorded = 0;
    if divergence.is_none() {
        poincare.push(y);
        let mut ext = Extent::EMPTY;
        ext.push(&y);
        let (mut sum, mut sum2, mut count) = (0.0f64, 0.0f64, 0usize);
        let (mut fmin, mut fmax, mut fsum, mut fsep) =
            (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0usize);
        let dead = params.backlash_fn();
        let x_ref = y[0];
        for _ in 0..opts.record_periods {
            let mut pe = Extent::EMPTY;
            let st = rk.integrate(&sys, 0.0, &mut y, m, |k, t, yk| {
                if k > 0 {
                    pe.push(yk);
                    let d = yk[0] - x_ref;
                    sum += d;
                    sum2 += d * d;
                    count += 1;
                    let f = strutt_model::view::mesh_force(params, params.omega * t, yk[0], yk[1]);
                    fmin = fmin.min(f);
                    fmax = fmax.max(f);
                    fsum += f;
                    if b > 0.0 && dead.f(yk[0]) == 0.0 {
                        fsep += 1;
                    }
                }
            });
            add(&mut work, st);
            recorded += 1;
            if let Some(d) = growth.period(&pe, &y) {
                divergence = Some(d);
                break;
            }
            ext.merge(&pe);
            run_ext.merge(&pe);
            last_finite = y;
            poincare.push(y);
        }
        if divergence.is_none() {
            let periodicity = detect_period(&poincare, ext.scale(), &opts.periodicity);
            // Growth without bound that has not yet reached the bound: no period, and the
            // peak deviation rising period after period, geometrically.
            if periodicity.period().is_none() {
                divergence = growth.sustained_growth(recorded);
            }
            if divergence.is_none() {
                // Shifted sums (about the first sample) keep the variance free of
                // cancellation.
                let n = count.max(1) as f64;
                let mean_d = sum / n;
                let var = (sum2 / n - mean_d * mean_d).max(0.0);
                return SteadyState {
                    omega: params.omega,
                    outcome,
                    transient_periods: transient,
                    record_periods: recorded,
                    max: ext.hi[0],
                    min: ext.lo[0],
                    mean: x_ref + mean_d,
                    rms: var.sqrt(),
                    amplitude: 0.5 * (ext.hi[0] - ext.lo[0]),
                    velocity_peak_to_peak: ext.hi[1] - ext.lo[1],
                    periodicity,
                    divergence: None,
                    force: (count > 0).then(|| strutt_model::ForceStats {
                        min: fmin,
                        mean: fsum / count as f64,
                        max: fmax,
                        separation_fraction: fsep as f64 / count as f64,
                        samples: count,
                    }),
                    contact: contact_state(b, ext.lo[0]),
                    poincare,
                    end_state: y,
                    steps_per_period: m,
                    work: work.into(),
                };
            }
        }
    }
    // Diverged: no steady state. The contact state is that of the motion run (a growing
    // oscillation about the static state reaches the back flank once it exceeds 2b); the
    // Poincaré points and the end state are the finite ones.
    poincare.retain(|p| p[0].is_finite() && p[1].is_finite());
    SteadyState {
        omega: params.omega,
        outcome: PointOutcome::Diverged,
        transient_periods: transient,
        record_periods: recorded,
        max: f64::NAN,
        min: f64::NAN,
        mean: f64::NAN,
        rms: f64::NAN,
        amplitude: f64::NAN,
        velocity_peak_to_peak: f64::NAN,
        periodicity: undefined_periodicity(),
        divergence,
        force: None,
        contact: contact_state(b, run_ext.lo[0].min(y0[0])),
        poincare,
        end_state: last_finite,
        steps_per_period: m,
        work: work.into(),
    }
}

/// The static equilibrium under the mean force with the mean stiffness (k = 1):
/// x = F̄ + b sign F̄, x' = 0 (the loaded drive at rest; b = 0 gives x = F̄).
pub fn static_state(params: &Params) -> [f64; 2] {
    let f = params.fbar;
    let b = if f > 0.0 {
        params.backlash
    } else if f < 0.0 {
        -params.backlash
    } else {
        0.0
    };
    [f + b, 0.0]
}

/// Contact state from the smallest x over the RK4 grid of a record: the same samples that
/// give the separation fraction (|x| ≤ b), so a point is labelled single-sided exactly when
/// its separation fraction is > 0. (The RK4 crossing counter is not used: it also counts the
/// stiffness jumps of a rectangular mesh, which made every backlash point of a spur mesh
/// "single sided" with a separation fraction of 0; a separation shorter than one RK4 step is
/// below the grid's resolution and not reported.)
pub fn contact_state(backlash: f64, min_x: f64) -> ContactState {
    if backlash == 0.0 {
        ContactState::NoImpact
    } else if min_x < -backlash {
        ContactState::DoubleSided
    } else if min_x <= backlash {
        ContactState::SingleSided
    } else {
        ContactState::NoImpact
    }
}

/// Sweep direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Increasing Ω.
    Up,
    /// Decreasing Ω.
    Down,
}

/// A jump between two consecutive sweep points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jump {
    /// Ω before the jump (in sweep order).
    pub omega_from: f64,
    /// Ω after the jump.
    pub omega_to: f64,
    /// Amplitude before.
    pub amplitude_from: f64,
    /// Amplitude after.
    pub amplitude_to: f64,
}

impl Jump {
    /// The Ω interval [lo, hi] of the jump.
    pub fn interval(&self) -> (f64, f64) {
        (
            self.omega_from.min(self.omega_to),
            self.omega_from.max(self.omega_to),
        )
    }
}

/// One sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepBranch {
    /// Direction.
    pub direction: Direction,
    /// Points in sweep order.
    pub points: Vec<SteadyState>,
    /// Jumps detected.
    pub jumps: Vec<Jump>,
}

/// Options of an up/down sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepOptions {
    /// The Ω grid (inclusive, ascending).
    pub omega: Axis,
    /// Per-point options.
    pub point: PointOptions,
    /// State at the first point of each sweep (default: the static equilibrium under the
    /// mean force, [`static_state`]).
    pub initial: [f64; 2],
    /// Relative amplitude change marking a jump (default 0.2).
    pub jump_fraction: f64,
}

impl SweepOptions {
    /// Defaults over `omega` for `params`.
    pub fn new(params: &Params, omega: Axis) -> Self {
        SweepOptions {
            omega,
            point: PointOptions::default(),
            initial: static_state(params),
            jump_fraction: DEFAULT_JUMP_FRACTION,
        }
    }

    /// Validate.
    pub fn validate(&self) -> Result<(), StudyError> {
        validate_axis(&self.omega)?;
        self.point.validate()?;
        if !(self.jump_fraction > 0.0 && self.jump_fraction < 1.0) {
            return Err(StudyError::invalid(
                "jump_fraction",
                self.jump_fraction,
                "in (0, 1)",
            ));
        }
        if !(self.initial[0].is_finite() && self.initial[1].is_finite()) {
            return Err(StudyError::invalid(
                "initial",
                format!("{:?}", self.initial),
                "finite",
            ));
        }
        Ok(())
    }
}

pub(crate) fn validate_axis(a: &Axis) -> Result<(), StudyError> {
    a.validate("omega").map_err(|e| {
        StudyError::invalid(
            "omega",
            format!("{}:{}:{}", a.min, a.max, a.n),
            &e.to_string(),
        )
    })?;
    if a.min <= 0.0 {
        return Err(StudyError::invalid("omega.min", a.min, "> 0"));
    }
    Ok(())
}

/// The result of an up/down sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// Options used.
    pub options: SweepOptions,
    /// The transient criterion in words.
    pub transient_criterion: String,
    /// The periodicity criterion in words.
    pub periodicity_criterion: String,
    /// Upward sweep.
    pub up: SweepBranch,
    /// Downward sweep (points in decreasing Ω).
    pub down: SweepBranch,
    /// Total RK4 work.
    pub work: WorkCounts,
}

/// Sweep the Ω values `omegas` in the given order, each point from the previous end state.
/// A diverged point restarts the next one from `initial`.
pub fn sweep_once(
    params: &Params,
    omegas: &[f64],
    initial: [f64; 2],
    opts: &PointOptions,
) -> Vec<SteadyState> {
    let sets: Vec<Params> = omegas.iter().map(|&w| params.with_omega(w)).collect();
    let refs: Vec<&Params> = sets.iter().collect();
    sweep_params(&refs, initial, opts)
}

/// Sweep through the parameter sets `sets` in order, each point from the previous end state
/// (a diverged point restarts the next one from `initial`).
pub fn sweep_params(sets: &[&Params], initial: [f64; 2], opts: &PointOptions) -> Vec<SteadyState> {
    let mut y = initial;
    let mut out = Vec::with_capacity(sets.len());
    for p in sets {
        let s = steady_state(p, y, opts);
        y = if s.outcome == PointOutcome::Diverged {
            initial
        } else {
            s.end_state
        };
        out.push(s);
    }
    out
}

/// Jumps of a sweep (see the module docs).
pub fn detect_jumps(points: &[SteadyState], jump_fraction: f64) -> Vec<Jump> {
    let a: Vec<f64> = points.iter().map(|p| p.amplitude).collect();
    let d: Vec<f64> = a.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let mut out = Vec::new();
    for i in 0..d.len() {
        let big = a[i].max(a[i + 1]);
        if !(d[i].is_finite() && d[i] > jump_fraction * big) {
            continue;
        }
        let left = if i > 0 { d[i - 1] } else { 0.0 };
        let right = d.get(i + 1).copied().unwrap_or(0.0);
        if d[i] > JUMP_NEIGHBOUR_FACTOR * left.max(right) {
            out.push(Jump {
                omega_from: points[i].omega,
                omega_to: points[i + 1].omega,
                amplitude_from: a[i],
                amplitude_to: a[i + 1],
            });
        }
    }
    out
}

fn total_work<'a>(pts: impl Iterator<Item = &'a SteadyState>) -> WorkCounts {
    let mut w = WorkCounts {
        steps: 0,
        rhs_evals: 0,
        crossings: 0,
    };
    for p in pts {
        w.steps += p.work.steps;
        w.rhs_evals += p.work.rhs_evals;
        w.crossings += p.work.crossings;
    }
    w
}

/// Up and down sweeps over `opts.omega` (the two directions in parallel).
pub fn sweep(params: &Params, opts: &SweepOptions) -> Result<SweepResult, StudyError> {
    params
        .validate("")
        .map_err(|e| StudyError::invalid("params", "", &e.to_string()))?;
    opts.validate()?;
    check_study_work(
        &params.with_omega(opts.omega.min),
        opts.omega.n,
        2,
        &opts.point,
        "omega",
    )?;
    let up_w = opts.omega.values();
    let sets: Vec<Params> = up_w.iter().map(|&w| params.with_omega(w)).collect();
    check_fixed_steps(&sets, &opts.point)?;
    let mut down_w = up_w.clone();
    down_w.reverse();
    let (up, down) = rayon::join(
        || sweep_once(params, &up_w, opts.initial, &opts.point),
        || sweep_once(params, &down_w, opts.initial, &opts.point),
    );
    let work = total_work(up.iter().chain(down.iter()));
    Ok(SweepResult {
        options: *opts,
        transient_criterion: opts.point.transient_definition(),
        periodicity_criterion: opts.point.periodicity.definition(),
        up: SweepBranch {
            direction: Direction::Up,
            jumps: detect_jumps(&up, opts.jump_fraction),
            points: up,
        },
        down: SweepBranch {
            direction: Direction::Down,
            jumps: detect_jumps(&down, opts.jump_fraction),
            points: down,
        },
        work,
    })
}
