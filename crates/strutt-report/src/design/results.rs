//! The machine-readable content of a design report (`results.json`). Every number the
//! report text states is a field here.

use crate::margin::{MarginReport, OpenTongue, OperatingRange};
use serde::Serialize;
use strutt_floquet::{FloquetResult, Verdict};
use strutt_hb::ContactState;
use strutt_map::TongueKind;
use strutt_model::{Conversion, ForceStats, GearData, Params, PhysicalPoint, Scales};
use strutt_sim::{HarmonicAmplitude, SpectrumLine, SteadyStats};

/// Provenance and everything the report states.
#[derive(Debug, Clone, Serialize)]
pub struct Results {
    /// "strutt".
    pub tool: &'static str,
    /// Tool version.
    pub version: &'static str,
    /// Case name.
    pub case: String,
    /// Case description.
    pub description: String,
    /// Non-dimensional parameters of the operating point.
    pub params: Params,
    /// Physical conversion (with gear data).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub conversion: Option<Conversion>,
    /// Options of the report.
    pub options: ReportOptions,
    /// Section 1.
    pub drive: Drive,
    /// Section 2.
    pub stability: Stability,
    /// Section 3.
    pub maps: Maps,
    /// Section 4.
    pub time_response: TimeResponse,
    /// Section 5.
    pub steady_state: SteadyState,
    /// Section 6.
    pub studies: Studies,
    /// Section 7.
    pub backlash: Backlash,
    /// Section 8.
    pub crosscheck: CrossCheck,
    /// The margin check over the operating range (as `strutt margin`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<MarginReport>,
    /// Section 9.
    pub findings: Vec<Finding>,
    /// Campbell diagram over the operating range (cases with gear data).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub campbell: Option<CampbellSection>,
    /// Mesh advice: spur vs helical, with and without relief (cases with a `[mesh]` design).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_advice: Option<super::mesh_advice::MeshAdvice>,
    /// What could not be computed, and why.
    pub missing: Vec<String>,
}

/// Report options (resolved).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportOptions {
    /// ζ values of the damping study.
    pub zeta_values: Vec<f64>,
    /// κ values of the stiffness study.
    pub kappa_values: Vec<f64>,
    /// Backlash b̄ of the conventional pair (None: section 7 skipped).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub backlash: Option<f64>,
    /// Ω × κ map grid (n_Ω, n_κ).
    pub map_omega_kappa: (usize, usize),
    /// Ω × ζ map grid (n_Ω, n_ζ).
    pub map_omega_zeta: (usize, usize),
    /// Points of the wide Ω sweeps of the studies.
    pub sweep_points: usize,
}

/// One STE harmonic and its forcing amplitude.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForcingTerm {
    /// Order n.
    pub order: u32,
    /// η_n.
    pub eta: f64,
    /// Phase ψ_n.
    pub phase: f64,
    /// Forcing amplitude η_n n² Ω² (strutt) …
    pub forcing: f64,
    /// … and η_n Ω² as the article writes it (equal for n = 1).
    pub forcing_article: f64,
}

/// Section 1: the drive.
#[derive(Debug, Clone, Serialize)]
pub struct Drive {
    /// Excitation period T = 2π/Ω.
    pub period: f64,
    /// κ₁ (first stiffness harmonic).
    pub kappa1: f64,
    /// Stiffness description.
    pub stiffness: String,
    /// Bounds of k over a period.
    pub stiffness_bounds: (f64, f64),
    /// Forcing terms.
    pub forcing: Vec<ForcingTerm>,
    /// Whether the n² factor changes anything for this case (some STE order > 1).
    pub n_squared_matters: bool,
    /// The gear data, if given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gear: Option<GearData>,
    /// Conversion table rows (quantity, symbol, value, unit).
    pub conversion_table: Vec<(String, String, f64, String)>,
    /// Mesh frequency at the operating point (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_hz: Option<f64>,
    /// Pinion speed at the operating point (rpm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pinion_rpm: Option<f64>,
    /// Bull-gear speed at the operating point (rpm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gear_rpm: Option<f64>,
    /// Operating range.
    pub range: OperatingRange,
    /// Mesh frequencies of the range ends (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_mesh_hz: Option<[f64; 2]>,
}

/// Section 2: Floquet stability at the operating point.
#[derive(Debug, Clone, Serialize)]
pub struct Stability {
    /// The Floquet result (multipliers, ρ, margin, verdict, Liouville residual, …).
    pub floquet: FloquetResult,
    /// |μ| of each multiplier.
    pub moduli: Vec<f64>,
    /// e^{−2ζT}, the exact det Φ (Liouville).
    pub det_exact: f64,
    /// e^{−ζT}: |μ| of a complex pair.
    pub decay_per_period: f64,
}

/// A critical point of a traced tongue.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriticalPoint {
    /// Order n.
    pub order: u32,
    /// Type.
    pub kind: TongueKind,
    /// Critical κ (Ω × κ) or ζ (Ω × ζ).
    pub value: f64,
    /// Ω of the tip.
    pub omega: f64,
}

/// Summary of one stability map.
#[derive(Debug, Clone, Serialize)]
pub struct MapSummary {
    /// Figure stem.
    pub figure: String,
    /// "omega_kappa" or "omega_zeta".
    pub plane: String,
    /// Ω axis [min, max, n].
    pub omega: (f64, f64, usize),
    /// y axis [min, max, n].
    pub y: (f64, f64, usize),
    /// ζ of the map (Ω × κ) or κ (Ω × ζ).
    pub fixed: f64,
    /// Fraction of stable grid points.
    pub stable_fraction: f64,
    /// Largest Liouville residual over the grid.
    pub liouville_residual_max: f64,
    /// Critical points of the traced tongues.
    pub critical: Vec<CriticalPoint>,
    /// Orders examined that do not open inside the map.
    pub closed: Vec<u32>,
}

/// Section 3.
#[derive(Debug, Clone, Serialize)]
pub struct Maps {
    /// Maps computed.
    pub maps: Vec<MapSummary>,
    /// Tongues open at κ = 0.4 (or the largest κ of the study) at the case ζ.
    pub open_at_study_kappa: Vec<OpenTongue>,
    /// That κ.
    pub study_kappa: f64,
}

/// Settling time for one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Settling {
    /// Band as a fraction of the steady peak-to-peak.
    pub fraction: f64,
    /// Settling time (None: not settled).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
}

/// Section 4: time response by RK4.
#[derive(Debug, Clone, Serialize)]
pub struct TimeResponse {
    /// End time.
    pub tau_end: f64,
    /// RK4 step.
    pub step: f64,
    /// Steps per excitation period.
    pub steps_per_period: usize,
    /// Initial state.
    pub initial: [f64; 2],
    /// Settling time with the case's band.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time: Option<f64>,
    /// The band.
    pub settle_fraction: f64,
    /// The definition.
    pub settle_definition: String,
    /// Settling times for other bands (1 %, 2 %, 5 %).
    pub settling_bands: Vec<Settling>,
    /// Envelope estimate τ = ln(|x(0) − x_p(0)| / band) / ζ of the free-vibration decay.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub envelope_estimate: Option<f64>,
    /// Last two periods agree.
    pub settled: bool,
    /// Periodicity residual.
    pub periodicity_residual: f64,
    /// Steady statistics (last period).
    pub steady: SteadyStats,
    /// Half peak-to-peak.
    pub steady_amplitude: f64,
    /// Harmonics a₀, A₁…A₆.
    pub harmonics: Vec<HarmonicAmplitude>,
    /// Largest spectral lines (local maxima), descending.
    pub spectrum_peaks: Vec<SpectrumLine>,
    /// Start-up overshoot.
    pub overshoot: f64,
    /// Overshoot / peak-to-peak.
    pub overshoot_ratio: f64,
    /// Mean-force identity residual.
    pub mean_force_residual: f64,
    /// Quasi-static estimate of the half peak-to-peak from the stiffness modulation alone,
    /// F̄ κ / (1 − κ²) (the half range of F̄ / (1 + κ cos θ)).
    pub quasi_static_amplitude: f64,
}

/// The harmonic-balance periodic response at one point.
#[derive(Debug, Clone, Serialize)]
pub struct HbPoint {
    /// Ω.
    pub omega: f64,
    /// H.
    pub harmonics: usize,
    /// Mean.
    pub mean: f64,
    /// min x.
    pub min: f64,
    /// max x.
    pub max: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// RMS about the mean.
    pub rms: f64,
    /// First harmonic amplitudes (k = 1..).
    pub harmonic_amplitudes: Vec<f64>,
    /// Truncation estimate.
    pub truncation_error: f64,
    /// Mean-force residual.
    pub mean_force_residual: f64,
    /// Floquet ρ of the orbit.
    pub spectral_radius: f64,
    /// Stable.
    pub stable: bool,
    /// Mesh-force statistics of the orbit, F / (k_m l_c) (strutt_model::view).
    pub force: ForceStats,
    /// Contact state of the orbit.
    pub contact: ContactState,
    /// Fraction of the period with the teeth separated.
    pub separated_fraction: f64,
    /// The solver (harmonic balance, or shooting on the exact piecewise flow).
    pub method: strutt_hb::SolverMethod,
}

/// The steady state at one speed in physical units (cases with gear data and a length
/// scale): [`PhysicalPoint`] (rpm, Hz, DTE min/max/amplitude in µm, mesh force min/mean/max
/// in N, K_v = max F / F_m, separation fraction) with the DTE's mean and peak-to-peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteadyPhysical {
    /// rpm, Hz, DTE extremes and amplitude (µm), forces (N), K_v, separation fraction.
    #[serde(flatten)]
    pub point: PhysicalPoint,
    /// Mean DTE x̄ l_c (µm): the static deflection plus, with backlash, the half-width b.
    pub dte_mean_um: f64,
    /// Peak-to-peak DTE (max − min) l_c (µm).
    pub dte_peak_to_peak_um: f64,
}

impl SteadyPhysical {
    /// From the scales, Ω, the orbit's mean/min/max x and its force statistics.
    pub fn of(sc: &Scales, omega: f64, mean: f64, min: f64, max: f64, f: &ForceStats) -> Self {
        SteadyPhysical {
            point: sc.point(omega, min, max, f),
            dte_mean_um: sc.micrometres(mean),
            dte_peak_to_peak_um: sc.micrometres(max - min),
        }
    }
}

/// Section 5 in physical units: the operating point by RK4 (last period) and by harmonic
/// balance (or the exact piecewise flow), and the offsets the DTE contains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteadyPhysicalSection {
    /// Static deflection F_m / k_m = F̄ l_c (µm), included in the DTE.
    pub static_deflection_um: f64,
    /// Backlash half-width b = b̄ l_c along the line of action (µm), included in the DTE
    /// (the flanks touch at x = b).
    pub backlash_um: f64,
    /// Mean mesh force F_m = F̄ k_m l_c (N), the denominator of K_v.
    pub mean_force_n: f64,
    /// RK4, last simulated period.
    pub rk4: SteadyPhysical,
    /// The periodic orbit of `hb`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hb: Option<SteadyPhysical>,
}

/// One point of the operating range's frequency-response curve (the curve `strutt frc`
/// traces over the same range).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangePoint {
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// Mean x.
    pub mean: f64,
    /// min x.
    pub min: f64,
    /// max x.
    pub max: f64,
    /// Floquet-stable orbit.
    pub stable: bool,
    /// Contact state.
    pub contact: ContactState,
    /// Mesh-force statistics, F / (k_m l_c).
    pub force: ForceStats,
    /// In physical units (gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physical: Option<SteadyPhysical>,
}

/// The largest steady amplitude over the operating range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangeMax {
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// Floquet-stable orbit.
    pub stable: bool,
    /// Mean x.
    pub mean: f64,
    /// min x.
    pub min: f64,
    /// max x.
    pub max: f64,
    /// Mesh-force statistics, F / (k_m l_c).
    pub force: ForceStats,
    /// In physical units (gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physical: Option<SteadyPhysical>,
    /// Whether it was refined between the curve's points (else: a point of the curve).
    pub refined: bool,
    /// Where it comes from, in words.
    pub how: String,
    /// The largest point of the continuation curve itself (= `strutt frc`'s largest point
    /// over the same range).
    pub curve_max: CurvePoint,
}

impl RangeMax {
    /// From a periodic response.
    pub fn of(
        r: &strutt_hb::PeriodicResponse,
        sc: Option<&Scales>,
        curve_max: CurvePoint,
        how: &str,
        refined: bool,
    ) -> Self {
        RangeMax {
            omega: r.omega,
            amplitude: r.amplitude,
            stable: r.stability.stable,
            mean: r.mean,
            min: r.min,
            max: r.max,
            force: r.force,
            physical: sc.map(|sc| SteadyPhysical::of(sc, r.omega, r.mean, r.min, r.max, &r.force)),
            refined,
            how: how.into(),
            curve_max,
        }
    }
}

/// One point of a response curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak (NaN in memory, absent from JSON, when the point failed).
    #[serde(skip_serializing_if = "f64_is_nan")]
    pub amplitude: f64,
    /// Floquet-stable orbit.
    pub stable: bool,
    /// Why the point could not be computed (absent when it was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

fn f64_is_nan(x: &f64) -> bool {
    x.is_nan()
}

/// Campbell diagram of the operating range (cases with gear data).
#[derive(Debug, Clone, Serialize)]
pub struct CampbellSection {
    /// The diagram (modes, orders, crossings inside the range).
    pub campbell: strutt_model::campbell::Campbell,
    /// Stiffness harmonic κ_j of each mesh order j = 1..=mesh_orders.
    pub stiffness_harmonics: Vec<f64>,
    /// STE harmonic η_j of each mesh order.
    pub ste_harmonics: Vec<f64>,
    /// What excites the mesh mode per order (forced F̄ κ_j + η_j, parametric κ_n).
    pub excitation: strutt_model::campbell::ModeExcitation,
    /// Every crossing ranked by excitation, each kind separately (index into
    /// `campbell.crossings`, excitation, rank): the text and the chart show the first.
    pub ranking: Vec<strutt_model::campbell::RankedCrossing>,
}

impl CampbellSection {
    /// The forced crossings whose order carries excitation (κ_j or η_j > 1e-12), the most
    /// excited first (the ranking's order).
    pub fn excited_forced(&self) -> Vec<&strutt_model::campbell::Crossing> {
        self.ranking
            .iter()
            .map(|r| &self.campbell.crossings[r.index])
            .filter(|x| {
                x.kind == strutt_model::campbell::CrossingKind::Forced && {
                    let j = x.order - 1;
                    self.stiffness_harmonics.get(j).copied().unwrap_or(0.0) > 1e-12
                        || self.ste_harmonics.get(j).copied().unwrap_or(0.0) > 1e-12
                }
            })
            .collect()
    }
}

/// Section 5.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyState {
    /// HB at the operating point.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hb: Option<HbPoint>,
    /// |HB − RK4| / RK4 of the peak-to-peak.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hb_vs_rk4_peak_to_peak: Option<f64>,
    /// Mesh-force statistics of the RK4 run's last period, F / (k_m l_c).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rk4_force: Option<ForceStats>,
    /// The operating point in physical units (gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physical: Option<SteadyPhysicalSection>,
    /// Response over the operating range at fixed speeds (the chart's curve).
    pub range_curve: Vec<CurvePoint>,
    /// The points of `range_curve` that could not be computed, with the reason.
    pub range_failures: Vec<CurvePoint>,
    /// Largest amplitude over the range: from `range_response`, refined between its points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_max: Option<RangeMax>,
    /// The frequency-response curve over the operating range, as `strutt frc` traces it
    /// (also written as tables/steady_range.csv).
    pub range_response: Vec<RangePoint>,
    /// Its solver ("exact piecewise flow" or "harmonic balance, H = …").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_method: Option<String>,
}

/// One row of a parametric study.
#[derive(Debug, Clone, Serialize)]
pub struct StudyRow {
    /// ζ or κ.
    pub value: f64,
    /// Settling time (case band).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time: Option<f64>,
    /// Steady half peak-to-peak (RK4).
    pub steady_amplitude: f64,
    /// Steady mean (RK4).
    pub steady_mean: f64,
    /// ρ at the operating point.
    pub spectral_radius: f64,
    /// 1 − ρ.
    pub margin: f64,
    /// Verdict.
    pub verdict: Verdict,
}

/// A response curve over the wide Ω sweep for one study value.
#[derive(Debug, Clone, Serialize)]
pub struct StudyCurve {
    /// ζ or κ.
    pub value: f64,
    /// Points.
    pub points: Vec<CurvePoint>,
}

/// Section 6.
#[derive(Debug, Clone, Serialize)]
pub struct Studies {
    /// Damping study at the operating point.
    pub zeta: Vec<StudyRow>,
    /// Stiffness-variation study.
    pub kappa: Vec<StudyRow>,
    /// Amplitude against Ω for each ζ (HB).
    pub zeta_curves: Vec<StudyCurve>,
    /// Amplitude against Ω for each κ (HB).
    pub kappa_curves: Vec<StudyCurve>,
}

/// A special point of the backlash response curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrcMark {
    /// Ω.
    pub omega: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// What it is.
    pub what: String,
}

/// The conventional pair with backlash.
#[derive(Debug, Clone, Serialize)]
pub struct BacklashComparison {
    /// b̄.
    pub backlash: f64,
    /// Ω window of the response curves.
    pub window: [f64; 2],
    /// Harmonics used.
    pub harmonics: usize,
    /// Whether continuation traced the whole window.
    pub complete: bool,
    /// How continuation ended.
    pub outcome: strutt_hb::Outcome,
    /// Folds (jumps).
    pub folds: Vec<FrcMark>,
    /// Grazing (contact loss / back contact) points.
    pub grazing: Vec<FrcMark>,
    /// Period doublings.
    pub period_doublings: Vec<FrcMark>,
    /// Ω intervals where the curve's orbits lose contact.
    pub contact_loss: Vec<[f64; 2]>,
    /// Peak amplitude with backlash and its Ω.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak: Option<CurvePoint>,
    /// Peak amplitude of the zero-backlash curve and its Ω.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_zero_backlash: Option<CurvePoint>,
    /// At the operating point with backlash: min x − b̄ (> 0: the teeth never separate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operating_contact_clearance: Option<f64>,
    /// Bifurcation diagram summary (if computed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bifurcation: Option<BifurcationSummary>,
}

/// Summary of the RK4 bifurcation diagram (up and down sweeps) of the backlash pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BifurcationSummary {
    /// Ω points per sweep.
    pub points: usize,
    /// Periods recorded per point.
    pub record_periods: usize,
    /// Columns (both sweeps).
    pub columns: usize,
    /// Columns with a period-1 response.
    pub period_one: usize,
    /// Columns with a period > 1 (subharmonic) response.
    pub period_many: usize,
    /// Columns not periodic within the record.
    pub not_periodic: usize,
}

/// Section 7.
#[derive(Debug, Clone, Serialize)]
pub struct Backlash {
    /// The comparison, if configured and computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<BacklashComparison>,
    /// Why not, otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
}

/// Section 8.
#[derive(Debug, Clone, Serialize)]
pub struct CrossCheck {
    /// The check table (rows of quantity, value A, value B, difference, tolerance, pass).
    pub rows: Vec<Vec<String>>,
    /// All pass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pass: Option<bool>,
    /// Why it is empty.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
    /// The (d) tolerance of each curve with the reason it follows from the curve's method.
    pub branch_tolerances: Vec<strutt_sim::check::BranchTolerance>,
    /// The full check report as JSON (from `strutt_sim::check`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub report: Option<serde_json::Value>,
}

/// How a claim fares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Assessment {
    /// Supported by the numbers as stated.
    Holds,
    /// Supported only with the stated qualification.
    Qualified,
    /// Contradicted by the numbers.
    DoesNotHold,
    /// A design statement of this analysis (not an article claim).
    Statement,
}

/// One finding.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// Short id.
    pub id: String,
    /// The claim or statement.
    pub claim: String,
    /// Assessment.
    pub assessment: Assessment,
    /// The evidence, with the numbers.
    pub evidence: Vec<String>,
}
