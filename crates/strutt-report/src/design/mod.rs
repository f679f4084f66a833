//! The design report of one case: every section computed by the owning solver crate
//! (`strutt-floquet`, `strutt-map`, `strutt-sim`, `strutt-hb`), gathered into [`Results`]
//! (written as `results.json`), the charts, and a [`Doc`] rendered to Markdown and HTML
//! whose every number is read from [`Results`].

mod charts;
pub mod mesh_advice;
pub mod results;
pub mod text;

use crate::doc::Doc;
use crate::error::ReportError;
use crate::margin::{self, MarginReport, OperatingRange, margin_check, stability_params};
use rayon::prelude::*;
pub use results::*;
use strutt_floquet::{FloquetOptions, analyze};
use strutt_hb::{FrcOptions, ResponseOptions, frequency_response, periodic_response};
use strutt_map::{Axis, MapSpec, StabilityMap};
use strutt_model::{Case, MeshStiffness, Params};
use strutt_plot::Chart;
use strutt_sim::metrics::compute_metrics;
use strutt_sim::{SimOptions, Simulation, simulate};

/// Default damping ratios of the parametric study (the article's table).
pub const DEFAULT_ZETA_VALUES: [f64; 4] = [0.02, 0.05, 0.10, 0.15];
/// Default stiffness variations of the parametric study (the article's table).
pub const DEFAULT_KAPPA_VALUES: [f64; 4] = [0.0, 0.05, 0.2, 0.4];
/// Ω × κ map grid (Ω points, κ points): enough to show tongues 1–6, fast on 2 cores.
pub const MAP_OMEGA_KAPPA: (usize, usize) = (241, 81);
/// Ω × ζ map grid.
pub const MAP_OMEGA_ZETA: (usize, usize) = (241, 61);
/// Largest κ of the Ω × κ maps.
pub const MAP_KAPPA_MAX: f64 = 0.6;
/// Points of the wide Ω sweeps of the studies (log-spaced).
pub const SWEEP_POINTS: usize = 241;
/// Upper end of the wide Ω sweeps (above the primary tongue Ω ≈ 2).
pub const SWEEP_OMEGA_MAX: f64 = 3.0;
/// Points of the response curve over the operating range.
pub const RANGE_POINTS: usize = 101;
/// Settling bands reported besides the case's (fractions of the steady peak-to-peak).
pub const SETTLING_BANDS: [f64; 3] = [0.01, 0.02, 0.05];
/// Default Ω window of the backlash comparison (around the primary STE resonance Ω = 1).
pub const BACKLASH_WINDOW: [f64; 2] = [0.3, 1.6];

/// Ω points of the backlash bifurcation diagram.
pub const BIFURCATION_POINTS: usize = 66;
/// Periods recorded per point of the bifurcation diagram.
pub const BIFURCATION_RECORD_PERIODS: usize = 32;

/// A computed report: the results, the figures (file stem, chart) and the document.
#[derive(Debug, Clone)]
pub struct Report {
    /// Everything the report states.
    pub results: Results,
    /// Figures by file stem.
    pub figures: Vec<(String, Chart)>,
    /// The document.
    pub doc: Doc,
    /// Data tables written beside the document's tables (`tables/<file>`), full precision.
    pub data_tables: Vec<DataTable>,
}

/// A machine-readable table of the report (CSV), numbers at full precision.
#[derive(Debug, Clone, PartialEq)]
pub struct DataTable {
    /// File name under `tables/`.
    pub file: String,
    /// Column names (with units).
    pub header: Vec<String>,
    /// Rows (as many fields as the header).
    pub rows: Vec<Vec<String>>,
}

fn options_of(case: &Case) -> ReportOptions {
    let r = case.file.report.clone().unwrap_or_default();
    ReportOptions {
        zeta_values: r
            .zeta_values
            .unwrap_or_else(|| DEFAULT_ZETA_VALUES.to_vec()),
        kappa_values: r
            .kappa_values
            .unwrap_or_else(|| DEFAULT_KAPPA_VALUES.to_vec()),
        backlash: r.backlash,
        map_omega_kappa: MAP_OMEGA_KAPPA,
        map_omega_zeta: MAP_OMEGA_ZETA,
        sweep_points: SWEEP_POINTS,
    }
}

fn num(e: impl std::fmt::Display, what: &str) -> ReportError {
    ReportError::Numerical(format!("{what}: {e}"))
}

/// The case with its stiffness variation set to `k` on the κ axis of the maps: κ of the
/// cosine; for any other shape the peak-to-peak variation (k_max − k_min)/k_m of the whole
/// shape scaled about the mean, k = 1 + s (k̃ − 1) (rectangular: r = k_s/k_d from
/// `ratio_from_variation`; Fourier: every harmonic times k / its peak-to-peak). `None`
/// where that is impossible: at or above the top of the axis (the stiffness would reach
/// 0) or for a constant non-cosine stiffness.
fn with_kappa(p: &Params, k: f64) -> Option<Params> {
    if k.is_nan() || k < 0.0 {
        return None;
    }
    let stiffness = match &p.stiffness {
        MeshStiffness::Cosine { phase, .. } => MeshStiffness::Cosine {
            kappa: k,
            phase: *phase,
        },
        s @ MeshStiffness::Rectangular {
            contact_ratio,
            phase,
            ..
        } => {
            if k >= strutt_map::spec::kappa_axis_max(s) {
                return None;
            }
            MeshStiffness::Rectangular {
                contact_ratio: *contact_ratio,
                stiffness_ratio: strutt_model::physical::ratio_from_variation(*contact_ratio, k),
                phase: *phase,
            }
        }
        s @ MeshStiffness::Tabulated(t) => {
            let pp = strutt_map::spec::peak_to_peak(s);
            if pp == 0.0 || k >= strutt_map::spec::kappa_axis_max(s) {
                return None;
            }
            let scaled: Vec<f64> = t
                .values()
                .iter()
                .map(|v| 1.0 + (v - 1.0) * k / pp)
                .collect();
            MeshStiffness::tabulated(&scaled, "stiffness").ok()?
        }
        s @ MeshStiffness::Fourier { harmonics } => {
            let pp = strutt_map::spec::peak_to_peak(s);
            if pp == 0.0 || k >= strutt_map::spec::kappa_axis_max(s) {
                return None;
            }
            MeshStiffness::Fourier {
                harmonics: harmonics
                    .iter()
                    .map(|h| strutt_model::Harmonic {
                        amplitude: h.amplitude * k / pp,
                        ..*h
                    })
                    .collect(),
            }
        }
    };
    Some(Params {
        stiffness,
        ..p.clone()
    })
}

fn sim_options(case: &Case) -> SimOptions {
    let s = case.file.simulate.clone().unwrap_or_default();
    SimOptions {
        tau_end: s.tau_end,
        step: s.step,
        initial: s.initial.unwrap_or([0.0, 0.0]),
        settle_fraction: s
            .settle_fraction
            .unwrap_or(SimOptions::default().settle_fraction),
    }
}

fn run_sim(p: &Params, o: &SimOptions) -> Result<Simulation, ReportError> {
    simulate(p, o).map_err(|e| {
        num(
            e,
            &format!("RK4 simulation at ζ = {}, Ω = {}", p.zeta, p.omega),
        )
    })
}

fn hb_point(p: &Params) -> Option<HbPoint> {
    let r = periodic_response(p, &ResponseOptions::default()).ok()?;
    Some(HbPoint {
        omega: r.omega,
        harmonics: r.harmonics,
        mean: r.mean,
        min: r.min,
        max: r.max,
        amplitude: r.amplitude,
        rms: r.rms,
        harmonic_amplitudes: r
            .harmonic_amplitudes
            .iter()
            .take(6)
            .map(|h| h.amplitude)
            .collect(),
        truncation_error: r.truncation_error,
        mean_force_residual: r.mean_force_residual,
        spectral_radius: r.stability.spectral_radius,
        stable: r.stability.stable,
        force: r.force,
        contact: r.contact,
        separated_fraction: r.separated_fraction,
        method: r.method,
    })
}

/// HB amplitude curve over `omegas` (parallel over points, results in order).
fn curve(p: &Params, omegas: &[f64]) -> Vec<CurvePoint> {
    omegas
        .par_iter()
        .map(|&w| {
            let q = p.with_omega(w);
            match periodic_response(&q, &ResponseOptions::default()) {
                Ok(r) => CurvePoint {
                    omega: w,
                    amplitude: r.amplitude,
                    stable: r.stability.stable,
                    failure: None,
                },
                Err(e) => CurvePoint {
                    omega: w,
                    amplitude: f64::NAN,
                    stable: false,
                    failure: Some(format!("harmonic balance: {e}")),
                },
            }
        })
        .collect()
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| {
            if i + 1 == n {
                hi
            } else {
                (a + (b - a) * i as f64 / (n - 1) as f64).exp()
            }
        })
        .collect()
}

fn map_of(spec: &MapSpec) -> Result<StabilityMap, ReportError> {
    strutt_map::compute(spec, &|| {}).map_err(|e| num(e, "stability map"))
}

fn summary(map: &StabilityMap, spec: &MapSpec, figure: &str, fixed: f64) -> MapSummary {
    MapSummary {
        figure: figure.into(),
        plane: spec
            .kind
            .y_key()
            .replace("kappa", "omega_kappa")
            .replace("zeta", "omega_zeta"),
        omega: (spec.x.min, spec.x.max, spec.x.n),
        y: (spec.y.min, spec.y.max, spec.y.n),
        fixed,
        stable_fraction: map.raster.stable_fraction(),
        liouville_residual_max: map.raster.liouville_residual_max,
        critical: map
            .tongues
            .critical
            .iter()
            .map(|c| CriticalPoint {
                order: c.order,
                kind: c.kind,
                value: c.y,
                omega: c.omega,
            })
            .collect(),
        closed: map.tongues.closed.clone(),
    }
}

/// Build the design report of `case` (pure: computes, returns data; nothing is written).
/// `progress` is told the name of each stage as it starts.
pub fn build(case: &Case, progress: &dyn Fn(&str)) -> Result<Report, ReportError> {
    let opts = options_of(case);
    let p = &case.params;
    let fl = FloquetOptions::default();
    let mut missing = Vec::new();
    let range: OperatingRange = margin::operating_range(case)?;
    let drive = drive_section(case, &range);
    progress("Floquet stability at the operating point");
    let stability = stability_section(p, &fl)?;
    progress("margin check over the operating range");
    let margin = margin_section(case, &mut missing)?;
    progress("stability maps");
    let (maps, map_charts) = maps_section(case, &opts, &range, &mut missing)?;
    // The κ study's parameters, used by sections 4 and 6: κ of the cosine, or for any other
    // shape the peak-to-peak variation of the whole shape (the maps' κ axis).
    let (kappa_values, kappa_params): (Vec<f64>, Vec<Params>) = opts
        .kappa_values
        .iter()
        .filter_map(|&k| with_kappa(p, k).map(|q| (k, q)))
        .unzip();
    if kappa_params.len() != opts.kappa_values.len() {
        let dropped: Vec<String> = opts
            .kappa_values
            .iter()
            .filter(|k| !kappa_values.contains(k))
            .map(|k| strutt_model::view::sig4(*k))
            .collect();
        missing.push(format!(
            "κ study values {} left out: beyond the top of the variation axis ({}: the stiffness would reach 0) or a constant stiffness",
            dropped.join(", "),
            strutt_model::view::sig4(strutt_map::spec::kappa_axis_max(&p.stiffness))
        ));
    }
    progress("RK4 time responses");
    let (sim, zeta_sims, kappa_sims) = simulations(case, &opts, &kappa_params)?;
    let time_response = time_section(p, &sim);
    progress("harmonic-balance steady state");
    let (steady_state, range_frc) =
        steady_section(case, &range, &sim, &time_response, &mut missing);
    progress("parametric studies");
    let studies = studies_section(
        p,
        &opts,
        &range,
        &zeta_sims,
        &kappa_sims,
        &kappa_values,
        &kappa_params,
    )?;
    progress("conventional pair with backlash");
    let (backlash, backlash_frc) = backlash_section(case, &opts, range_frc.as_ref(), &mut missing);
    progress("cross-check");
    let crosscheck = crosscheck_section(case, &mut missing);
    let campbell = campbell_section(case, &range);
    let mesh_advice = match &case.file.mesh {
        Some(v) => {
            progress("mesh advice (slice model)");
            let input: strutt_mesh::MeshInput = serde_json::from_value(v.clone())
                .map_err(|e| ReportError::Input(format!("invalid [mesh] table: {e}")))?;
            Some(mesh_advice::mesh_advice(&input)?)
        }
        None => None,
    };
    let mut results = Results {
        tool: "strutt",
        version: strutt_model::VERSION,
        case: case.name.clone(),
        description: case.description.clone(),
        params: p.clone(),
        conversion: case.conversion.clone(),
        options: opts,
        drive,
        stability,
        maps,
        time_response,
        steady_state,
        studies,
        backlash,
        crosscheck,
        margin,
        findings: vec![],
        missing,
        campbell,
        mesh_advice,
    };
    results.findings = text::findings(&results);

    let mut figures = map_charts;
    figures.extend(charts::time_charts(case, &sim, &zeta_sims));
    figures.extend(charts::steady_charts(case, &results));
    figures.extend(charts::study_charts(case, &results));
    if let Some((f, bif)) = backlash_frc {
        figures.extend(charts::backlash_charts(case, &results, &f));
        if let Some(b) = bif {
            figures.push((
                "bifurcation".into(),
                charts::bifurcation_chart(case, &results, &b),
            ));
        }
    }
    if let Some(c) = &results.campbell {
        figures.push((
            "campbell".into(),
            crate::figures::campbell::campbell_chart(&c.campbell, &c.ranking, &case.name).into(),
        ));
    }
    let mut doc = text::document(&results, &figures);
    if let Some(a) = &results.mesh_advice {
        mesh_advice::append(&mut doc, a);
        figures.extend(mesh_advice::charts(a, &case.name));
    }
    charts::insert_operating_map(&mut doc, case, &range, &figures)?;
    let data_tables = range_table(&results).into_iter().collect();
    Ok(Report {
        results,
        figures,
        doc,
        data_tables,
    })
}

/// Section 1: the drive's parameters, their physical values and the operating range.
fn drive_section(case: &Case, range: &OperatingRange) -> Drive {
    let p = &case.params;
    let conv = case.conversion.as_ref();
    let forcing = p
        .ste
        .iter()
        .map(|h| {
            let n = h.order as f64;
            ForcingTerm {
                order: h.order,
                eta: h.amplitude,
                phase: h.phase,
                forcing: h.amplitude * n * n * p.omega * p.omega,
                forcing_article: h.amplitude * p.omega * p.omega,
            }
        })
        .collect();
    Drive {
        period: p.period(),
        kappa1: p.stiffness.kappa1(),
        stiffness: stiffness_text(&p.stiffness),
        stiffness_bounds: p.stiffness.bounds(),
        forcing,
        n_squared_matters: p.ste.iter().any(|h| h.order > 1 && h.amplitude > 0.0),
        gear: case.file.gear.clone(),
        conversion_table: conv.map(|c| c.table()).unwrap_or_default(),
        mesh_hz: conv.map(|c| c.mesh_hz(p.omega)),
        pinion_rpm: conv.map(|c| c.rpm_from_omega(p.omega)),
        gear_rpm: conv.map(|c| c.rpm_from_omega(p.omega) / c.ratio),
        range_mesh_hz: conv.map(|c| [c.mesh_hz(range.omega[0]), c.mesh_hz(range.omega[1])]),
        range: range.clone(),
    }
}

/// Section 2: Floquet stability at the operating point.
fn stability_section(p: &Params, fl: &FloquetOptions) -> Result<Stability, ReportError> {
    let floquet = analyze(&stability_params(p), fl).map_err(|e| num(e, "Floquet analysis"))?;
    Ok(Stability {
        moduli: floquet.multipliers.iter().map(|m| m.norm()).collect(),
        det_exact: (-2.0 * p.zeta * p.period()).exp(),
        decay_per_period: (-p.zeta * p.period()).exp(),
        floquet,
    })
}

/// Section 3's margin check over the operating range (cosine stiffness only; otherwise
/// `None` and the reason in `missing`).
fn margin_section(
    case: &Case,
    missing: &mut Vec<String>,
) -> Result<Option<MarginReport>, ReportError> {
    match margin_check(case) {
        Ok(m) => Ok(Some(m)),
        Err(ReportError::Input(e)) => {
            missing.push(format!("margin check: {e}"));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// The lower end of the Ω axis of the maps and the study sweeps.
fn omega_axis_min(range: &OperatingRange) -> f64 {
    (0.8 * range.omega[0]).min(0.2)
}

/// Section 3: the stability maps (and their charts) and the tongues open at the largest κ of
/// the study.
fn maps_section(
    case: &Case,
    opts: &ReportOptions,
    range: &OperatingRange,
    missing: &mut Vec<String>,
) -> Result<(Maps, Vec<(String, Chart)>), ReportError> {
    let p = &case.params;
    let sp = stability_params(p);
    let x_lo = omega_axis_min(range);
    let x_hi = (1.25 * range.omega[1]).max(4.0);
    let (nx, nk) = opts.map_omega_kappa;
    let mut maps = Vec::new();
    let mut map_charts: Vec<(String, Chart)> = Vec::new();
    // κ of the cosine, or the peak-to-peak variation of any other shape (the κ axis of
    // strutt_map scales the whole shape about the mean); None for a constant non-cosine
    // stiffness (nothing to scale).
    let kappa_case = strutt_map::spec::y_of(p, strutt_map::Plane::OmegaKappa)
        .filter(|&y| y > 0.0 || strutt_map::spec::kappa_is_cosine(&p.stiffness));
    // The largest variation of the κ study (κ of the cosine, the peak-to-peak variation of
    // another shape: both on the maps' κ axis), below the top of the axis.
    let y_top = strutt_map::spec::kappa_axis_max(&p.stiffness);
    let study_kappa = opts
        .kappa_values
        .iter()
        .copied()
        .filter(|&k| k < y_top)
        .fold(kappa_case.unwrap_or(0.0), f64::max);
    let mut open_at_study_kappa = Vec::new();
    if let Some(kc) = kappa_case {
        let kmax = MAP_KAPPA_MAX
            .max((1.25 * study_kappa).min(0.95))
            .min(strutt_map::spec::kappa_axis_max(&p.stiffness));
        let ax = Axis {
            min: x_lo,
            max: x_hi,
            n: nx,
        };
        let ay = Axis {
            min: 0.0,
            max: kmax,
            n: nk,
        };
        let damped = MapSpec::omega_kappa(ax, ay, sp.clone());
        let undamped = MapSpec::omega_kappa(
            ax,
            ay,
            Params {
                zeta: 0.0,
                ..sp.clone()
            },
        );
        let (nz_x, nz) = opts.map_omega_zeta;
        let zmax = (3.0 * p.zeta).clamp(0.2, 1.0);
        let zspec = MapSpec::omega_zeta(
            Axis {
                min: x_lo,
                max: x_hi,
                n: nz_x,
            },
            Axis {
                min: 0.0,
                max: zmax,
                n: nz,
            },
            sp.clone(),
        );
        let (md, (mu, mz)) = rayon::join(
            || map_of(&damped),
            || rayon::join(|| map_of(&undamped), || map_of(&zspec)),
        );
        let (md, mu, mz) = (md?, mu?, mz?);
        maps.push(summary(&md, &damped, "map_omega_kappa", p.zeta));
        maps.push(summary(&mu, &undamped, "ince_strutt", 0.0));
        maps.push(summary(&mz, &zspec, "map_omega_zeta", kc));
        map_charts = charts::maps(case, range, &md, &mu, &mz, kc);
        // The map zoomed on the operating range (figure `map_operating`).
        map_charts.extend(charts::operating_map(case, range, ay, &sp, kc)?);
        let (sx, so, orders) = margin::search_window(range.omega);
        open_at_study_kappa = margin::open_tongues(&sp, study_kappa, sx, so, &orders, range.omega)?;
    } else {
        missing.push(
            "stability maps over (Ω, κ) need a stiffness variation; this case's stiffness is constant"
                .into(),
        );
    }
    let maps = Maps {
        maps,
        open_at_study_kappa,
        study_kappa,
    };
    Ok((maps, map_charts))
}

/// The RK4 runs of sections 4 and 6, in parallel: the operating point, each ζ of the study
/// and each κ of `kappa_params`.
#[allow(clippy::type_complexity)]
fn simulations(
    case: &Case,
    opts: &ReportOptions,
    kappa_params: &[Params],
) -> Result<(Simulation, Vec<Simulation>, Vec<Simulation>), ReportError> {
    let p = &case.params;
    let so = sim_options(case);
    let mut sim_params: Vec<Params> = vec![p.clone()];
    sim_params.extend(opts.zeta_values.iter().map(|&z| Params {
        zeta: z,
        ..p.clone()
    }));
    sim_params.extend(kappa_params.iter().cloned());
    let sims: Vec<Result<Simulation, ReportError>> =
        sim_params.par_iter().map(|q| run_sim(q, &so)).collect();
    let mut sims: Vec<Simulation> = sims.into_iter().collect::<Result<_, _>>()?;
    let kappa_sims = sims.split_off(1 + opts.zeta_values.len());
    let zeta_sims = sims.split_off(1);
    let sim = sims.pop().expect("operating-point simulation");
    Ok((sim, zeta_sims, kappa_sims))
}

/// Section 5: the steady state by harmonic balance at the operating point and over the range
/// (and, with gear data, in µm and N); also the range's frequency-response curve, returned
/// for reuse by section 7 when it is the same curve.
fn steady_section(
    case: &Case,
    range: &OperatingRange,
    sim: &Simulation,
    time_response: &TimeResponse,
    missing: &mut Vec<String>,
) -> (SteadyState, Option<(FrcOptions, strutt_hb::Frc)>) {
    let p = &case.params;
    let hb = hb_point(p);
    if hb.is_none() {
        missing.push(format!(
            "harmonic-balance response at Ω = {} did not converge",
            strutt_model::view::sig4(p.omega)
        ));
    }
    let rk4_force = last_period_force(p, sim);
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), p);
    let physical = scales.as_ref().and_then(|sc| {
        let st = &time_response.steady;
        Some(SteadyPhysicalSection {
            static_deflection_um: sc.micrometres(p.fbar),
            backlash_um: sc.micrometres(p.backlash),
            mean_force_n: sc.mean_force,
            rk4: SteadyPhysical::of(sc, p.omega, st.mean, st.min, st.max, &rk4_force?),
            hb: hb
                .as_ref()
                .map(|h| SteadyPhysical::of(sc, h.omega, h.mean, h.min, h.max, &h.force)),
        })
    });
    let range_omegas: Vec<f64> = if range.omega[1] > range.omega[0] {
        Axis {
            min: range.omega[0],
            max: range.omega[1],
            n: RANGE_POINTS,
        }
        .values()
    } else {
        vec![range.omega[0]]
    };
    let range_curve = curve(p, &range_omegas);
    let range_failures: Vec<CurvePoint> = range_curve
        .iter()
        .filter(|c| c.failure.is_some())
        .cloned()
        .collect();
    if !range_failures.is_empty() {
        missing.push(format!(
            "{} of {} points of the operating-range curve could not be computed (listed in section 5)",
            range_failures.len(),
            range_curve.len()
        ));
    }
    // The largest amplitude over the range: from the curve `strutt frc` traces over the same
    // range (same solver, options and [frc] harmonics), refined between its points.
    let frc = (range.omega[1] > range.omega[0])
        .then(|| {
            let mut fo = FrcOptions::new(p, range.omega[0], range.omega[1]);
            if let Some(h) = case.file.frc.as_ref().and_then(|f| f.harmonics) {
                fo.harmonics = strutt_hb::Harmonics::Fixed(h);
            }
            frequency_response(p, &fo).map(|f| (fo, f))
        })
        .and_then(|r| match r {
            Ok(f) => Some(f),
            Err(e) => {
                missing.push(format!(
                    "frequency-response curve over the operating range: {e}; the largest amplitude is taken from the {RANGE_POINTS}-point curve"
                ));
                None
            }
        });
    let range_response: Vec<RangePoint> = frc
        .as_ref()
        .map(|(_, f)| {
            f.points
                .iter()
                .map(|q| RangePoint {
                    omega: q.omega,
                    amplitude: q.amplitude,
                    mean: q.mean,
                    min: q.xmin,
                    max: q.xmax,
                    stable: q.stable,
                    contact: q.contact,
                    force: q.force,
                    physical: scales.as_ref().map(|sc| {
                        SteadyPhysical::of(sc, q.omega, q.mean, q.xmin, q.xmax, &q.force)
                    }),
                })
                .collect()
        })
        .unwrap_or_default();
    let range_max = match &frc {
        Some((_, f)) => range_maximum(p, f, scales.as_ref()),
        None => range_curve
            .iter()
            .filter(|c| c.amplitude.is_finite())
            .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
            .and_then(|c| {
                let q = p.with_omega(c.omega);
                let r = periodic_response(&q, &ResponseOptions::default()).ok()?;
                Some(RangeMax::of(
                    &r,
                    scales.as_ref(),
                    c.clone(),
                    if range_omegas.len() == 1 {
                        "the operating point (the range is a single speed)"
                    } else {
                        "the largest point of the fixed-speed curve (the continuation failed)"
                    },
                    false,
                ))
            }),
    };
    let steady = SteadyState {
        range_failures,
        hb_vs_rk4_peak_to_peak: hb.as_ref().map(|h| {
            let rk = time_response.steady.peak_to_peak;
            (2.0 * h.amplitude - rk).abs() / rk.abs().max(f64::MIN_POSITIVE)
        }),
        hb,
        rk4_force,
        physical,
        range_curve,
        range_max,
        range_response,
        range_method: frc.as_ref().map(|(_, f)| match f.method {
            strutt_hb::SolverMethod::PiecewiseExact => "exact piecewise flow".to_string(),
            strutt_hb::SolverMethod::HarmonicBalance => {
                format!("harmonic balance, H = {}", f.harmonics)
            }
        }),
    };
    (steady, frc)
}

/// Mesh-force statistics of the last simulated period (θ = Ωτ, each instant once).
fn last_period_force(p: &Params, sim: &Simulation) -> Option<strutt_model::ForceStats> {
    let h = &sim.history;
    let n = h.x.len().checked_sub(1)?;
    let m = h.steps_per_period;
    if m == 0 || n < m {
        return None;
    }
    strutt_model::ForceStats::from_samples(
        p,
        (n - m..n).map(|k| (p.omega * h.tau[k], h.x[k], h.v[k])),
    )
}

/// Golden-section steps of the refinement of the range maximum (bracket × 0.618^n).
pub const RANGE_MAX_REFINE_STEPS: usize = 40;

/// The largest amplitude of the continuation curve `f` and, where the curve is single-valued
/// about it (Ω monotone over the neighbouring points), refined by golden section on the
/// periodic response between the neighbours — accepted only if the response at the
/// curve's own point reproduces it (same branch) to 1e-7 relative.
fn range_maximum(
    p: &Params,
    f: &strutt_hb::Frc,
    scales: Option<&strutt_model::Scales>,
) -> Option<RangeMax> {
    let (i, best) = f
        .points
        .iter()
        .enumerate()
        .filter(|(_, q)| q.amplitude.is_finite())
        .max_by(|a, b| a.1.amplitude.total_cmp(&b.1.amplitude))?;
    let curve_max = CurvePoint {
        omega: best.omega,
        amplitude: best.amplitude,
        stable: best.stable,
        failure: None,
    };
    let ro = ResponseOptions {
        harmonics: (f.method == strutt_hb::SolverMethod::HarmonicBalance)
            .then_some(strutt_hb::Harmonics::Fixed(f.harmonics)),
        method: Some(f.method),
        ..ResponseOptions::default()
    };
    let at = |w: f64| periodic_response(&p.with_omega(w), &ro).ok();
    let from_point = |why: &str| {
        Some(RangeMax {
            omega: best.omega,
            amplitude: best.amplitude,
            stable: best.stable,
            mean: best.mean,
            min: best.xmin,
            max: best.xmax,
            force: best.force,
            physical: scales.map(|sc| {
                SteadyPhysical::of(sc, best.omega, best.mean, best.xmin, best.xmax, &best.force)
            }),
            refined: false,
            how: why.to_string(),
            curve_max: curve_max.clone(),
        })
    };
    if i == 0 || i + 1 >= f.points.len() {
        return from_point("a continuation point at the end of the range");
    }
    let (w0, w1, w2) = (f.points[i - 1].omega, best.omega, f.points[i + 1].omega);
    if (w1 - w0) * (w2 - w1) <= 0.0 {
        return from_point(
            "a continuation point next to a fold (the curve is not single-valued there)",
        );
    }
    let same = at(w1).filter(|r| {
        (r.amplitude - best.amplitude).abs() <= 1e-7 * best.amplitude.abs().max(1e-300)
    });
    if same.is_none() {
        return from_point(
            "a continuation point (the single-point solver reaches another orbit there)",
        );
    }
    let (mut a, mut b) = (w0.min(w2), w0.max(w2));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let amp = |w: f64| at(w).map_or(f64::NEG_INFINITY, |r| r.amplitude);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (amp(c), amp(d));
    for _ in 0..RANGE_MAX_REFINE_STEPS {
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = amp(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = amp(d);
        }
    }
    let w = if fc >= fd { c } else { d };
    match at(w) {
        Some(r) if r.amplitude > best.amplitude => Some(RangeMax::of(
            &r,
            scales,
            curve_max,
            &format!(
                "refined between the continuation points at Ω = {} and {} (golden section, {RANGE_MAX_REFINE_STEPS} steps)",
                strutt_model::view::sig4(w0.min(w2)),
                strutt_model::view::sig4(w0.max(w2))
            ),
            true,
        )),
        _ => from_point("a continuation point (no larger amplitude between its neighbours)"),
    }
}

/// The steady response over the operating range as a CSV table: Ω, amplitude, extremes,
/// stability, contact and force and, with gear data, rpm, Hz, µm, N and K_v (full
/// precision). `None` without a range curve.
fn range_table(r: &Results) -> Option<DataTable> {
    let pts = &r.steady_state.range_response;
    if pts.is_empty() {
        return None;
    }
    let n = |x: f64| format!("{x}");
    let phys = pts.iter().all(|q| q.physical.is_some());
    let mut header: Vec<String> = [
        "omega",
        "amplitude",
        "mean",
        "min",
        "max",
        "stable",
        "contact",
        "force_min",
        "force_mean",
        "force_max",
        "separation_fraction",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if phys {
        header.extend(
            [
                "pinion_rpm",
                "mesh_hz",
                "dte_mean_um",
                "dte_min_um",
                "dte_max_um",
                "dte_peak_to_peak_um",
                "dte_amplitude_um",
                "force_min_n",
                "force_mean_n",
                "force_max_n",
                "dynamic_factor",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
    }
    let rows = pts
        .iter()
        .map(|q| {
            let mut row = vec![
                n(q.omega),
                n(q.amplitude),
                n(q.mean),
                n(q.min),
                n(q.max),
                q.stable.to_string(),
                text::contact_name(q.contact).to_string(),
                n(q.force.min),
                n(q.force.mean),
                n(q.force.max),
                n(q.force.separation_fraction),
            ];
            if let (true, Some(ph)) = (phys, &q.physical) {
                row.extend([
                    n(ph.point.rpm),
                    n(ph.point.mesh_hz),
                    n(ph.dte_mean_um),
                    n(ph.point.dte_min_um),
                    n(ph.point.dte_max_um),
                    n(ph.dte_peak_to_peak_um),
                    n(ph.point.dte_amplitude_um),
                    n(ph.point.force_min_n),
                    n(ph.point.force_mean_n),
                    n(ph.point.force_max_n),
                    ph.point.dynamic_factor.map_or_else(|| "none".into(), n),
                ]);
            }
            row
        })
        .collect();
    Some(DataTable {
        file: "steady_range.csv".into(),
        header,
        rows,
    })
}

/// Section 6: the parametric studies over ζ and κ (rows from the RK4 runs, curves by
/// harmonic balance).
fn studies_section(
    p: &Params,
    opts: &ReportOptions,
    range: &OperatingRange,
    zeta_sims: &[Simulation],
    kappa_sims: &[Simulation],
    kappa_values: &[f64],
    kappa_params: &[Params],
) -> Result<Studies, ReportError> {
    let fl = FloquetOptions::default();
    let row = |value: f64, s: &Simulation| -> Result<StudyRow, ReportError> {
        let f =
            analyze(&stability_params(&s.params), &fl).map_err(|e| num(e, "Floquet analysis"))?;
        Ok(StudyRow {
            value,
            settling_time: s.metrics.settling_time,
            steady_amplitude: 0.5 * s.metrics.steady.peak_to_peak,
            steady_mean: s.metrics.steady.mean,
            spectral_radius: f.spectral_radius,
            margin: f.margin,
            verdict: f.verdict,
        })
    };
    let zeta_rows = opts
        .zeta_values
        .iter()
        .zip(zeta_sims)
        .map(|(&z, s)| row(z, s))
        .collect::<Result<Vec<_>, _>>()?;
    let kappa_rows = kappa_values
        .iter()
        .zip(kappa_sims)
        .map(|(&k, s)| row(k, s))
        .collect::<Result<Vec<_>, _>>()?;
    let sweep = log_grid(
        omega_axis_min(range).min(0.5 * p.omega),
        SWEEP_OMEGA_MAX.max(1.2 * range.omega[1]),
        opts.sweep_points,
    );
    let zeta_curves: Vec<StudyCurve> = opts
        .zeta_values
        .iter()
        .map(|&z| StudyCurve {
            value: z,
            points: curve(
                &Params {
                    zeta: z,
                    ..p.clone()
                },
                &sweep,
            ),
        })
        .collect();
    let kappa_curves: Vec<StudyCurve> = kappa_values
        .iter()
        .zip(kappa_params)
        .map(|(&k, q)| StudyCurve {
            value: k,
            points: curve(q, &sweep),
        })
        .collect();
    Ok(Studies {
        zeta: zeta_rows,
        kappa: kappa_rows,
        zeta_curves,
        kappa_curves,
    })
}

fn stiffness_text(s: &MeshStiffness) -> String {
    use text::g;
    match s {
        MeshStiffness::Cosine { kappa, phase } => {
            format!(
                "cosine: k = 1 + κ cos(Ωτ + φ), κ = {}, φ = {}",
                g(*kappa),
                g(*phase)
            )
        }
        MeshStiffness::Fourier { harmonics } => format!(
            "Fourier series: k = 1 + Σ κ_j cos(jΩτ + φ_j), {}",
            harmonics
                .iter()
                .map(|h| format!("κ_{} = {}", h.order, g(h.amplitude)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        MeshStiffness::Rectangular {
            contact_ratio,
            stiffness_ratio,
            phase,
        } => format!(
            "rectangular spur-mesh wave: ε_α = {}, k_s/k_d = {} (peak-to-peak variation Δk_pp = {} %), φ = {}",
            g(*contact_ratio),
            g(*stiffness_ratio),
            g(100.0 * strutt_map::spec::peak_to_peak(s)),
            g(*phase)
        ),
        MeshStiffness::Tabulated(t) => format!(
            "tabulated over one mesh period ({} samples, linear interpolation): peak-to-peak variation Δk_pp = {} %, κ_1 = {}",
            t.values().len(),
            g(100.0 * strutt_map::spec::peak_to_peak(s)),
            g(s.kappa1())
        ),
    }
}

/// Half range of the quasi-static response x ≈ F̄ / k(θ) over the whole stiffness shape:
/// |F̄| (1/k_min − 1/k_max) / 2 (= |F̄| κ / (1 − κ²) for the cosine). k_min, k_max: exact for
/// the cosine, sampled at 4096 phases otherwise (exact for the rectangular wave's levels).
pub fn quasi_static_amplitude(p: &Params, kappa1: f64) -> f64 {
    let (lo, hi) = match p.stiffness {
        MeshStiffness::Cosine { .. } => (1.0 - kappa1, 1.0 + kappa1),
        _ => (0..4096).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| {
            let k = p
                .stiffness
                .eval(2.0 * std::f64::consts::PI * i as f64 / 4096.0);
            (a.min(k), b.max(k))
        }),
    };
    0.5 * p.fbar.abs() * (1.0 / lo - 1.0 / hi)
}

/// The Campbell diagram of the case's mesh mode over the operating range (gear data only).
fn campbell_section(case: &Case, range: &OperatingRange) -> Option<results::CampbellSection> {
    use strutt_model::campbell::{CampbellOptions, Mode, campbell};
    let conv = case.conversion.as_ref()?;
    let rpm = range.rpm?;
    if rpm[1] <= rpm[0] {
        return None;
    }
    let c = campbell(
        &[Mode {
            label: "mesh mode".into(),
            hz: conv.natural_hz(),
        }],
        conv.pinion_teeth,
        &CampbellOptions {
            rpm,
            mesh_orders: None,
            parametric_orders: None,
        },
    )
    .ok()?;
    let kappa = case.params.stiffness.harmonics(c.mesh_orders);
    let stiffness_harmonics = (1..=c.mesh_orders)
        .map(|j| {
            kappa
                .iter()
                .find(|h| h.order as usize == j)
                .map_or(0.0, |h| h.amplitude)
        })
        .map(|a| if a > 1e-12 { a } else { 0.0 })
        .collect();
    let ste_harmonics = (1..=c.mesh_orders)
        .map(|j| {
            case.params
                .ste
                .iter()
                .filter(|h| h.order as usize == j)
                .map(|h| h.amplitude)
                .sum()
        })
        .collect();
    let excitation = crate::figures::campbell::single_mesh_excitation(
        &case.params,
        c.mesh_orders,
        c.parametric_orders,
    );
    let ranking = strutt_model::campbell::rank_crossings(&c, std::slice::from_ref(&excitation));
    Some(results::CampbellSection {
        campbell: c,
        stiffness_harmonics,
        ste_harmonics,
        excitation,
        ranking,
    })
}

fn time_section(p: &Params, sim: &Simulation) -> TimeResponse {
    let m = &sim.metrics;
    let h = &sim.history;
    let bands = SETTLING_BANDS
        .iter()
        .map(|&f| Settling {
            fraction: f,
            time: compute_metrics(p, h, f).settling_time,
        })
        .collect();
    // Free-vibration amplitude of the start-up: the initial deviation from the periodic
    // orbit, x(0) − x_p(0) and x'(0) − x_p'(0) (grid aligned with T).
    let n = h.x.len() - 1;
    let mpp = h.steps_per_period;
    let envelope_estimate = (n >= mpp && p.zeta > 0.0).then(|| {
        let dx = h.x[0] - h.x[n - mpp];
        let dv = h.v[0] - h.v[n - mpp];
        let wd = (1.0 - p.zeta * p.zeta).max(1e-12).sqrt();
        let a0 = dx.hypot((dv + p.zeta * dx) / wd);
        let band = m.settle_fraction * m.steady.peak_to_peak;
        (a0 / band).ln().max(0.0) / p.zeta
    });
    let mut peaks: Vec<strutt_sim::SpectrumLine> = m
        .spectrum
        .windows(3)
        .filter(|w| w[1].amplitude > w[0].amplitude && w[1].amplitude >= w[2].amplitude)
        .map(|w| w[1])
        .collect();
    peaks.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    peaks.truncate(8);
    let k = p.stiffness.kappa1();
    TimeResponse {
        tau_end: sim.options.tau_end.unwrap_or(0.0),
        step: h.step,
        steps_per_period: mpp,
        initial: sim.options.initial,
        settling_time: m.settling_time,
        settle_fraction: m.settle_fraction,
        settle_definition: m.settle_definition.clone(),
        settling_bands: bands,
        envelope_estimate,
        settled: m.settled,
        periodicity_residual: m.periodicity_residual,
        steady: m.steady,
        steady_amplitude: 0.5 * m.steady.peak_to_peak,
        harmonics: m.harmonics.iter().take(7).copied().collect(),
        spectrum_peaks: peaks,
        overshoot: m.overshoot,
        overshoot_ratio: m.overshoot_ratio,
        mean_force_residual: m.mean_force_residual,
        quasi_static_amplitude: quasi_static_amplitude(p, k),
    }
}

fn backlash_section(
    case: &Case,
    opts: &ReportOptions,
    reuse: Option<&(FrcOptions, strutt_hb::Frc)>,
    missing: &mut Vec<String>,
) -> (
    Backlash,
    Option<(strutt_hb::Frc, Option<strutt_sim::bifurcation::Bifurcation>)>,
) {
    let p = &case.params;
    let b = match (opts.backlash, p.backlash > 0.0) {
        (Some(b), _) => b,
        (None, true) => p.backlash,
        (None, false) => {
            return (
                Backlash {
                    comparison: None,
                    skipped: Some(
                        "no backlash configured: set `report.backlash` (b̄) in the case".into(),
                    ),
                },
                None,
            );
        }
    };
    let frc_study = case.file.frc.clone().unwrap_or_default();
    let window = [
        frc_study.omega_min.unwrap_or(BACKLASH_WINDOW[0]),
        frc_study.omega_max.unwrap_or(BACKLASH_WINDOW[1]),
    ];
    let pb = Params {
        backlash: b,
        ..p.clone()
    };
    let fo = FrcOptions::new(&pb, window[0], window[1]);
    // The operating range's curve (section 5) when it is this one: same parameters, window
    // and options.
    // The window ends may differ in the last bit (rpm → Ω conversions): equal within 1e-12
    // relative is the same window.
    let same = reuse.filter(|(ro, _)| {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        let o = FrcOptions {
            omega_min: fo.omega_min,
            omega_max: fo.omega_max,
            ..*ro
        };
        pb == *p
            && o == fo
            && close(ro.omega_min, fo.omega_min)
            && close(ro.omega_max, fo.omega_max)
    });
    let frc = match same.map_or_else(|| frequency_response(&pb, &fo), |(_, f)| Ok(f.clone())) {
        Ok(f) => f,
        Err(e) => {
            missing.push(format!("backlash frequency-response curve: {e}"));
            return (
                Backlash {
                    comparison: None,
                    skipped: Some(format!("the harmonic-balance continuation failed: {e}")),
                },
                None,
            );
        }
    };
    let mark = |e: &strutt_hb::FrcEvent, what: String| FrcMark {
        omega: e.point.omega,
        amplitude: e.point.amplitude,
        what,
    };
    let folds = frc
        .folds
        .iter()
        .map(|e| mark(e, "fold (jump)".into()))
        .collect();
    let grazing = frc
        .grazing
        .iter()
        .map(|e| {
            mark(
                e,
                match e.grazing {
                    Some(strutt_hb::GrazingKind::BackContact) => {
                        "back-side contact starts/stops".into()
                    }
                    _ => "contact loss starts/stops".into(),
                },
            )
        })
        .collect();
    let pds = frc
        .period_doublings
        .iter()
        .map(|e| mark(e, "period doubling (μ = −1)".into()))
        .collect();
    let contact_loss = contact_loss_intervals(&frc.points);
    let peak = frc
        .points
        .iter()
        .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
        .map(|q| CurvePoint {
            omega: q.omega,
            failure: None,
            amplitude: q.amplitude,
            stable: q.stable,
        });
    let peak_zero_backlash = frc
        .linear
        .iter()
        .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
        .map(|q| CurvePoint {
            omega: q.omega,
            failure: None,
            amplitude: q.amplitude,
            stable: true,
        });
    let operating_contact_clearance = periodic_response(&pb, &ResponseOptions::default())
        .ok()
        .map(|r| r.min - b);
    let mut comparison = BacklashComparison {
        backlash: b,
        window,
        harmonics: frc.harmonics,
        complete: frc.complete,
        outcome: frc.outcome.clone(),
        folds,
        grazing,
        period_doublings: pds,
        contact_loss,
        peak,
        peak_zero_backlash,
        operating_contact_clearance,
        bifurcation: None,
    };
    let (summary, bif) = bifurcation_of(&pb, window, missing);
    comparison.bifurcation = summary;
    (
        Backlash {
            comparison: Some(comparison),
            skipped: None,
        },
        Some((frc, bif)),
    )
}

/// The Ω intervals of a frequency-response curve where the teeth separate (contact loss),
/// in the order the continuation traced them.
fn contact_loss_intervals(points: &[strutt_hb::FrcPoint]) -> Vec<[f64; 2]> {
    let mut contact_loss = Vec::new();
    let mut start: Option<f64> = None;
    let mut last = 0.0;
    for q in points {
        let sep = q.separated_fraction > 0.0;
        match (sep, start) {
            (true, None) => start = Some(q.omega),
            (false, Some(s)) => {
                contact_loss.push([s.min(last), s.max(last)]);
                start = None;
            }
            _ => {}
        }
        last = q.omega;
    }
    if let Some(s) = start {
        contact_loss.push([s.min(last), s.max(last)]);
    }
    contact_loss
}

/// The bifurcation diagram of the pair with backlash over `window` (RK4 up/down sweeps) and
/// its summary; on failure neither, and the reason in `missing`.
fn bifurcation_of(
    pb: &Params,
    window: [f64; 2],
    missing: &mut Vec<String>,
) -> (
    Option<BifurcationSummary>,
    Option<strutt_sim::bifurcation::Bifurcation>,
) {
    let mut bo = strutt_sim::bifurcation::BifurcationOptions::new(
        pb,
        Axis {
            min: window[0],
            max: window[1],
            n: BIFURCATION_POINTS,
        },
    );
    bo.point.record_periods = BIFURCATION_RECORD_PERIODS;
    match strutt_sim::bifurcation::bifurcation(pb, &bo) {
        Ok(b) => {
            let cols = b.up.columns.iter().chain(&b.down.columns);
            let total = b.up.columns.len() + b.down.columns.len();
            let period1 = cols.clone().filter(|c| c.period == Some(1)).count();
            let multi = cols
                .clone()
                .filter(|c| c.period.is_some_and(|p| p > 1))
                .count();
            let aperiodic = cols.filter(|c| c.period.is_none()).count();
            let summary = BifurcationSummary {
                points: BIFURCATION_POINTS,
                record_periods: BIFURCATION_RECORD_PERIODS,
                columns: total,
                period_one: period1,
                period_many: multi,
                not_periodic: aperiodic,
            };
            (Some(summary), Some(b))
        }
        Err(e) => {
            missing.push(format!("bifurcation diagram of the backlash pair: {e}"));
            (None, None)
        }
    }
}

fn crosscheck_section(case: &Case, missing: &mut Vec<String>) -> CrossCheck {
    use strutt_sim::check::{CheckOptions, run_checks};
    use text::g;
    match run_checks(&case.params, &CheckOptions::from_case(case)) {
        Ok(report) => CrossCheck {
            rows: report
                .rows
                .iter()
                .map(|r| {
                    vec![
                        r.name.clone(),
                        r.value_a.render(g),
                        r.value_b.render(g),
                        g(r.difference),
                        g(r.tolerance),
                        if r.pass { "pass".into() } else { "FAIL".into() },
                    ]
                })
                .collect(),
            pass: Some(report.all_pass),
            skipped: None,
            branch_tolerances: report.branch_tolerances.clone(),
            report: serde_json::to_value(&report).ok(),
        },
        Err(e) => {
            missing.push(format!("cross-check table: {e}"));
            CrossCheck {
                rows: vec![],
                pass: None,
                skipped: Some(e.to_string()),
                branch_tolerances: vec![],
                report: None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The forced linear oscillator x'' + 2ζx' + x = F̄ + η Ω² sin Ωτ (constant stiffness, no
    /// backlash) has the closed-form amplitude A(Ω) = η Ω² / sqrt((1 − Ω²)² + (2ζΩ)²), largest
    /// at Ω* = 1 / sqrt(1 − 2ζ²) with A* = η / (2ζ sqrt(1 − ζ²)). The continuation's own
    /// points miss the peak by their spacing (measured 2.2e-4 relative, 68 points); the
    /// refined maximum must meet the closed form to 1e-12 relative in A (measured 3.9e-15:
    /// harmonic balance is exact for one harmonic) and to 1e-6 in Ω (measured 1.1e-9; the
    /// peak is flat, an error δ in A allows ~sqrt(δ) in Ω; 40 golden-section steps shrink the
    /// bracket to 4e-9 of its width).
    #[test]
    fn range_maximum_meets_the_closed_form_resonance_peak() {
        let (zeta, eta) = (0.05, 0.01);
        let p = Params {
            zeta,
            stiffness: MeshStiffness::Cosine {
                kappa: 0.0,
                phase: 0.0,
            },
            omega: 1.0,
            fbar: 1.0,
            ste: vec![strutt_model::Harmonic {
                order: 1,
                amplitude: eta,
                phase: 0.0,
            }],
            backlash: 0.0,
        };
        let f = frequency_response(&p, &FrcOptions::new(&p, 0.8, 1.2)).unwrap();
        let m = range_maximum(&p, &f, None).unwrap();
        let w_star = 1.0 / (1.0 - 2.0 * zeta * zeta).sqrt();
        let a_star = eta / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        let e_ref = (m.amplitude - a_star).abs() / a_star;
        let e_curve = (m.curve_max.amplitude - a_star).abs() / a_star;
        eprintln!(
            "refined: A = {} (rel. error {e_ref:e}), Ω = {} (Ω* = {w_star}); curve's best point: rel. error {e_curve:e}; {} points",
            m.amplitude,
            m.omega,
            f.points.len()
        );
        assert!(m.refined, "{}", m.how);
        assert!(e_ref < 1e-12, "{e_ref}");
        assert!(
            e_curve > 1e-6,
            "the test needs a curve that misses the peak: {e_curve}"
        );
        assert!((m.omega - w_star).abs() < 1e-6, "{} vs {w_star}", m.omega);
        assert!(m.amplitude >= m.curve_max.amplitude);
        assert!(m.physical.is_none());
    }

    /// The verdict in words, never Rust debug text.
    #[test]
    fn verdict_words() {
        use strutt_floquet::{Instability as I, Verdict as V};
        assert_eq!(text::floquet_verdict_text(V::Stable, None), "stable");
        assert_eq!(
            text::floquet_verdict_text(V::Unstable, Some(I::Flip)),
            "unstable (flip, μ = −1)"
        );
        assert_eq!(
            text::floquet_verdict_text(V::Unstable, Some(I::Divergence)),
            "unstable (divergence, μ = +1)"
        );
    }
}
