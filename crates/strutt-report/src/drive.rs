//! The whole-drive section of the design report (cases with `[drive]`, docs/theory.md §5):
//! statics and contact state, the modes at mean stiffness, the resonance speeds inside the
//! operating range, a Campbell diagram, the Floquet verdict at the operating point, the
//! (speed, mesh phase γ) stability map over the operating range with its refined
//! boundaries, and the mesh phases that keep the range clear.
//!
//! [`drive_section`] appends to a [`Doc`] (so a report with other sections can include it);
//! [`build_drive`] is the report of a drive case on its own. Numbers come from
//! `strutt_model::drive` (statics, modes), `strutt_floquet::analyze_drive` and
//! `strutt_map::drive` (the map): nothing is recomputed here.

use crate::doc::Doc;
use crate::error::ReportError;
use serde::Serialize;
use strutt_floquet::{DriveFloquetResult, FloquetOptions, analyze_drive};
use strutt_map::drive::{DriveBoundary, DriveMapSpec, DriveY, clear_phases, drive_map};
use strutt_model::DriveCase;
use strutt_model::drive::{Mode, Resonance, Statics};
use strutt_model::view::sig4;

/// A value the case gave (a speed range, a torque, a factor, a phase), as written when that
/// is short ("160", "1.2", "0.03255"), else to 4 significant figures; computed values use
/// [`sig4`].
fn given(x: f64) -> String {
    let d = format!("{x}");
    if d.len() <= 8 { d } else { sig4(x) }
}
use strutt_plot::{Chart, LineChart, LineStyle, Series, XBand};

/// Grid of the report's (speed, γ) map.
pub const MAP_SPEEDS: usize = 200;
/// γ points of the report's map (periodic, 0 … 1 − 1/N).
pub const MAP_PHASES: usize = 100;
/// Highest order of the resonance speeds listed.
pub const RESONANCE_ORDERS: u32 = 6;
/// Default operating range when the case has no `[margin] rpm_range`: the case speed ×
/// [0.5, 1.5].
const DEFAULT_RANGE: [f64; 2] = [0.5, 1.5];

/// Everything the whole-drive section states.
#[derive(Debug, Clone, Serialize)]
pub struct DriveResults {
    /// Case name.
    pub case: String,
    /// Statics at mean stiffness.
    pub statics: Statics,
    /// The contact state analysed, in words.
    pub contact_state: String,
    /// Modes at mean stiffness.
    pub modes: Vec<Mode>,
    /// Resonance speeds inside the operating range.
    pub resonances_in_range: Vec<Resonance>,
    /// Operating range (pinion rpm).
    pub rpm_range: [f64; 2],
    /// Whether the range came from `[margin] rpm_range` (else the case speed × [0.5, 1.5]).
    pub rpm_range_from_case: bool,
    /// Floquet analysis at the operating speed and the case's γ (when a speed is given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operating_point: Option<DriveFloquetResult>,
    /// Refined boundaries of the (speed, γ) map.
    pub boundaries: Vec<DriveBoundary>,
    /// (γ, worst ρ) of the mesh phases whose row is stable over the whole range.
    pub clear_mesh_phases: Vec<(f64, f64)>,
    /// The case's mesh phase γ (mesh cycles).
    pub mesh_phase: f64,
    /// Whether the case's γ keeps the range clear.
    pub case_phase_clear: bool,
    /// Largest Liouville residual of the map.
    pub liouville_residual_max: f64,
    /// The pre-load section: required pre-load and feasible interval over the operating
    /// range, the margin check, the reversal.
    pub preload: PreloadResults,
    /// The report's own checks that failed, in words (empty when all pass): the pre-load
    /// margin check. `strutt report` exits 1 when this is not empty (after writing).
    pub failed_checks: Vec<String>,
}

/// Speeds of the report's pre-load curve (default; `[margin] preload_points` overrides).
pub const PRELOAD_SPEEDS: usize = 200;

/// What the pre-load section states.
#[derive(Debug, Clone, Serialize)]
pub struct PreloadResults {
    /// Safety factor (`[margin] preload_factor`, default 1.2).
    pub factor: f64,
    /// The check over the operating range (per-speed feasible intervals, failing runs).
    pub check: strutt_sim::drive_forced::PreloadCheck,
    /// Lost motion of a reversal (arcsec): the drive at its pre-load, at half the required
    /// pre-load, and a single pinion with the same backlash (absent when the case gives no
    /// speed for it).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reversal: Vec<ReversalLine>,
}

/// One reversal run of the report.
#[derive(Debug, Clone, Serialize)]
pub struct ReversalLine {
    /// Run.
    pub label: String,
    /// Pre-load torque of the run (N m).
    pub preload_torque: f64,
    /// Lost motion (arcsec).
    pub lost_motion_arcsec: f64,
    /// Elastic windup of the two chains, 2 |T_L| × compliance (arcsec).
    pub elastic_windup_arcsec: f64,
}

/// A drive report on its own.
#[derive(Debug, Clone)]
pub struct DriveReport {
    /// Numbers.
    pub results: DriveResults,
    /// Figures by file stem.
    pub figures: Vec<(String, Chart)>,
    /// The document.
    pub doc: Doc,
}

/// The report of a drive case: a title and the whole-drive section.
pub fn build_drive(case: &DriveCase) -> Result<DriveReport, ReportError> {
    let mut doc = Doc {
        title: format!("Design report: {}", case.name),
        blocks: vec![],
    };
    if !case.description.is_empty() {
        doc.p(case.description.clone());
    }
    let mut figures = Vec::new();
    let results = drive_section(case, &mut doc, &mut figures)?;
    // The summary goes first (after the description): verdict, clear phases, checks.
    let at = usize::from(!case.description.is_empty());
    doc.blocks
        .insert(at, crate::doc::Block::Para(summary(&results).join(" ")));
    Ok(DriveReport {
        results,
        figures,
        doc,
    })
}

/// Append the whole-drive section to `doc` (figures to `figures`).
pub fn drive_section(
    case: &DriveCase,
    doc: &mut Doc,
    figures: &mut Vec<(String, Chart)>,
) -> Result<DriveResults, ReportError> {
    let model = &case.model;
    let s = model.scales();
    let engaged = case.engaged();
    let modes = model.modes(engaged);
    let omegas: Vec<f64> = modes.iter().map(|m| m.omega).collect();
    let (rpm_range, from_case) = match case.file.margin.as_ref().and_then(|m| m.rpm_range) {
        Some(r) => (r, true),
        None => match model.pinion_speed_rpm {
            Some(n) => ([DEFAULT_RANGE[0] * n, DEFAULT_RANGE[1] * n], false),
            None => {
                return Err(ReportError::Input(
                    "the whole-drive section needs [margin] rpm_range or [drive] pinion_speed_rpm"
                        .into(),
                ));
            }
        },
    };
    doc.h(2, "Whole drive: two pre-loaded pinions on one bull gear");
    doc.p(format!(
        "Three inertias (pinions A, B: {} / {} kg m², bull gear {} kg m²), two meshes \
         (k_m = {} N/m) with mesh phase γ = {}, two worm stages (k_w = {} N m/rad), pre-load \
         {} N m per pinion (F_pre = {} N), load {} N m. Statics at mean stiffness: {}. Mesh B \
         lets go at a load of {} N m.",
        given(model.inertia[0]),
        given(model.inertia[1]),
        given(model.inertia[2]),
        given(model.meshes[0].as_ref().map_or(0.0, |m| m.stiffness_mean)),
        given(model.mesh_phase),
        given(model.worm_stiffness),
        given(model.preload_torque),
        sig4(case.statics.preload_force),
        given(model.load_torque),
        case.statics.describe(),
        sig4(case.statics.load_at_b_release)
    ));
    doc.h(3, "Modes at mean stiffness");
    doc.table(
        &[
            "mode",
            "f (Hz)",
            "label",
            "u_A : u_B",
            "strain energy A / B / worms (%)",
        ],
        modes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let umax = m.mesh_deflection[0]
                    .abs()
                    .max(m.mesh_deflection[1].abs())
                    .max(f64::MIN_POSITIVE);
                vec![
                    i.to_string(),
                    sig4(m.frequency_hz),
                    m.label.clone(),
                    format!(
                        "{:+.3} : {:+.3}",
                        m.mesh_deflection[0] / umax,
                        m.mesh_deflection[1] / umax
                    ),
                    format!(
                        "{} / {} / {}",
                        sig4(100.0 * m.energy_share[0]),
                        sig4(100.0 * m.energy_share[1]),
                        sig4(100.0 * (m.energy_share[2] + m.energy_share[3]))
                    ),
                ]
            })
            .collect(),
    );
    let mut res = model.resonances(&modes, RESONANCE_ORDERS);
    res.retain(|r| r.rpm >= rpm_range[0] && r.rpm <= rpm_range[1]);
    res.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
    doc.p(format!(
        "Resonance speeds (orders ≤ {RESONANCE_ORDERS}) inside the operating range {}–{} rpm{}: {}.",
        given(rpm_range[0]),
        given(rpm_range[1]),
        if from_case { "" } else { " (case speed × 0.5–1.5; no [margin] rpm_range)" },
        if res.is_empty() {
            "none".to_string()
        } else {
            res.iter()
                .map(|r| {
                    let kind = match r.kind {
                        strutt_model::drive::ResonanceKind::Forced => "forced",
                        strutt_model::drive::ResonanceKind::Primary => "primary parametric",
                        strutt_model::drive::ResonanceKind::Sum => "sum parametric",
                    };
                    let modes: Vec<String> = r.modes.iter().map(|m| m.to_string()).collect();
                    let s = if r.modes.len() > 1 { "s" } else { "" };
                    format!(
                        "{kind}, order {} of mode{s} {} at {} rpm",
                        r.order,
                        modes.join(" + "),
                        sig4(r.rpm)
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        }
    ));
    figures.push((
        "drive_campbell".into(),
        crate::figures::campbell::drive_campbell_chart(
            &case.name,
            case.model.pinion_teeth,
            &modes,
            &res,
            rpm_range,
            RESONANCE_ORDERS,
        )
        .into(),
    ));
    doc.figure(
        "drive_campbell",
        "Campbell diagram of the drive: natural frequencies (horizontal) against the mesh-frequency \
         orders j f_e and the primary parametric lines f_e = 2 f_i / n; the band is the operating range.",
    );
    let opts = FloquetOptions::default();
    let operating_point = match model.pinion_speed_rpm {
        Some(n) => {
            let sys = model.system(s.omega_from_rpm(n), engaged);
            let r = analyze_drive(&sys, &omegas, &opts)
                .map_err(|e| ReportError::Numerical(format!("drive Floquet at {n} rpm: {e}")))?;
            doc.p(operating_sentence(n, model.mesh_phase, &r));
            Some(r)
        }
        None => None,
    };
    let spec = DriveMapSpec {
        model: model.clone(),
        engaged,
        omega: (0..MAP_SPEEDS)
            .map(|i| {
                s.omega_from_rpm(
                    rpm_range[0]
                        + (rpm_range[1] - rpm_range[0]) * i as f64 / (MAP_SPEEDS - 1) as f64,
                )
            })
            .collect(),
        y_kind: DriveY::MeshPhase,
        y: (0..MAP_PHASES)
            .map(|i| i as f64 / MAP_PHASES as f64)
            .collect(),
        opts,
        refine: true,
        speed_tolerance: 1e-9,
        symmetry: true,
    };
    let map = drive_map(&spec, &|| {}).map_err(|e| ReportError::Numerical(e.to_string()))?;
    let clear = clear_phases(
        &map,
        s.omega_from_rpm(rpm_range[0]),
        s.omega_from_rpm(rpm_range[1]),
    );
    let case_clear = map
        .y
        .iter()
        .position(|&g| (g - model.mesh_phase).abs() < 0.5 / MAP_PHASES as f64)
        .is_some_and(|iy| map.spectral_radius[iy].iter().all(|&r| r < 1.0));
    let rpm_of = |w: f64| s.rpm_from_omega(w);
    figures.push((
        "drive_map".into(),
        crate::figures::map::drive_chart(
            &map,
            &format!("{}: stability over speed × mesh phase", case.name),
            "mesh phase γ (mesh cycles)",
            &rpm_of,
            Some(rpm_range),
            Some(model.mesh_phase),
        )
        .into(),
    ));
    doc.figure(
        "drive_map",
        format!(
            "Leading Floquet exponent over pinion speed × mesh phase γ ({MAP_SPEEDS} × {MAP_PHASES}); \
             boundaries ρ = 1 refined to 1e-9 in speed; dashed: the case's γ = {}.",
            model.mesh_phase
        ),
    );
    let clear_gammas: Vec<f64> = clear.iter().map(|(g, _)| *g).collect();
    doc.p(format!(
        "{} of {} mesh phases (grid step {}) keep {}–{} rpm free of parametric instability{}; \
         the case's γ = {} {}. {} boundaries traced; largest Liouville residual {}.",
        clear.len(),
        map.y.len(),
        given(1.0 / MAP_PHASES as f64),
        given(rpm_range[0]),
        given(rpm_range[1]),
        if clear.is_empty() {
            String::new()
        } else {
            format!(": {}", phase_intervals(&clear_gammas, &map.y))
        },
        given(model.mesh_phase),
        if case_clear { "does" } else { "does NOT" },
        map.boundaries.len(),
        sig4(map.liouville_residual_max)
    ));
    let preload = preload_section(case, rpm_range, doc, figures)?;
    let failed_checks = if preload.check.pass {
        vec![]
    } else {
        vec![margin_failure(&preload)]
    };
    Ok(DriveResults {
        failed_checks,
        preload,
        case: case.name.clone(),
        statics: case.statics.clone(),
        contact_state: case.statics.describe(),
        modes,
        resonances_in_range: res,
        rpm_range,
        rpm_range_from_case: from_case,
        operating_point,
        boundaries: map.boundaries.clone(),
        clear_mesh_phases: clear,
        mesh_phase: model.mesh_phase,
        case_phase_clear: case_clear,
        liouville_residual_max: map.liouville_residual_max,
    })
}

/// The report's summary, one sentence each: the verdict at the operating point, the mesh
/// phases that keep the range clear, the pre-load margin check (a failure in capitals with
/// where it fails, and that `strutt report` exits 1).
pub fn summary(r: &DriveResults) -> Vec<String> {
    let mut out = vec!["**Summary.**".to_string()];
    if let Some(op) = &r.operating_point {
        let word = match op.verdict {
            strutt_floquet::Verdict::Stable => "stable",
            strutt_floquet::Verdict::Marginal => "marginal",
            strutt_floquet::Verdict::Unstable => "UNSTABLE",
        };
        out.push(format!(
            "At the operating point the drive is {word} (ρ = {}).",
            sig4(op.spectral_radius)
        ));
    }
    out.push(format!(
        "{} of {} mesh phases keep {}–{} rpm free of parametric instability; the case's mesh \
         phase γ = {} {}.",
        r.clear_mesh_phases.len(),
        MAP_PHASES,
        given(r.rpm_range[0]),
        given(r.rpm_range[1]),
        given(r.mesh_phase),
        if r.case_phase_clear {
            "does"
        } else {
            "does NOT"
        }
    ));
    if r.failed_checks.is_empty() {
        out.push(format!(
            "The pre-load margin check (factor {}) passes at every speed.",
            given(r.preload.factor)
        ));
    } else {
        for f in &r.failed_checks {
            out.push(format!("{f}; `strutt report` exits 1."));
        }
    }
    out
}

/// The failed margin check in one sentence: where it fails and by how much.
fn margin_failure(p: &PreloadResults) -> String {
    let c = &p.check;
    let mut parts: Vec<String> = c
        .shortfalls
        .iter()
        .map(|f| {
            let what = match f.kind {
                strutt_sim::drive_forced::FailKind::Short => {
                    format!("short by up to {} N m", sig4(f.worst_shortfall))
                }
                strutt_sim::drive_forced::FailKind::Excess => format!(
                    "above the feasible interval by up to {} N m",
                    sig4(f.worst_shortfall)
                ),
                strutt_sim::drive_forced::FailKind::NoFeasible => {
                    "no pre-load keeps both meshes closed".into()
                }
            };
            format!("{} ({what})", rpm_span(f.rpm_from, f.rpm_to))
        })
        .collect();
    parts.extend(c.unstable.iter().map(|u| {
        format!(
            "{} (linear orbit unstable, ρ up to {})",
            rpm_span(u.rpm_from, u.rpm_to),
            sig4(u.max_spectral_radius)
        )
    }));
    format!(
        "MARGIN CHECK FAILED (factor {}): the case's pre-load {} N m fails at {}",
        given(p.factor),
        given(c.case_preload),
        parts.join("; ")
    )
}

/// The Floquet verdict at the operating point in words: "At 60 rpm and γ = 0 the drive is
/// stable: ρ = 0.7817 < 1 (…)", the instability named when there is one.
pub fn operating_sentence(rpm: f64, gamma: f64, r: &DriveFloquetResult) -> String {
    let rho = sig4(r.spectral_radius);
    let verdict = match r.verdict {
        strutt_floquet::Verdict::Stable => {
            format!("stable: ρ = {rho} < 1, every perturbation decays")
        }
        strutt_floquet::Verdict::Marginal => {
            format!("marginal: ρ = {rho}, equal to 1 within its error estimate")
        }
        strutt_floquet::Verdict::Unstable => format!(
            "UNSTABLE: ρ = {rho} > 1, {}",
            match r.instability {
                Some(strutt_floquet::DriveInstability::Flip) => {
                    "a flip instability (a multiplier through −1: period-2T growth)"
                }
                Some(strutt_floquet::DriveInstability::Divergence) => {
                    "a divergence (a multiplier through +1: period-T growth)"
                }
                Some(strutt_floquet::DriveInstability::NeimarkSacker) => {
                    "a Neimark–Sacker instability (a complex pair leaves the unit circle: quasi-periodic growth)"
                }
                None => "parametric growth",
            }
        ),
    };
    format!(
        "At {} rpm and γ = {} the drive is {verdict} (Liouville check det Φ = exp ∫ tr A: residual {}).",
        given(rpm),
        given(gamma),
        sig4(r.liouville_residual)
    )
}

/// The mesh phases `clear` (a subset of the grid `grid`, both ascending) as intervals of
/// consecutive grid phases: "γ ∈ [0.00, 0.99]", "γ ∈ [0.00, 0.12] ∪ [0.40, 0.99]", a
/// lone phase as "γ = 0.40". Decimals as the grid needs (0.01 → 2, 0.125 → 3).
pub fn phase_intervals(clear: &[f64], grid: &[f64]) -> String {
    let step = if grid.len() > 1 {
        (grid[grid.len() - 1] - grid[0]) / (grid.len() - 1) as f64
    } else {
        1.0
    };
    // The fewest decimals that write every grid phase exactly (0.01 → 2, 0.125 → 3), else
    // one more than the step needs (a grid such as 1/3, 2/3).
    let exact = |d: usize| {
        grid.iter().all(|&g| {
            format!("{g:.d$}")
                .parse::<f64>()
                .is_ok_and(|r| (r - g).abs() <= 1e-9)
        })
    };
    let decimals = (0..=6)
        .find(|&d| exact(d))
        .unwrap_or_else(|| (-step.abs().max(1e-12).log10()).ceil().clamp(0.0, 11.0) as usize + 1);
    let f = |g: f64| format!("{g:.decimals$}");
    let index = |g: f64| grid.iter().position(|&y| y == g);
    let mut runs: Vec<(f64, f64)> = Vec::new();
    let mut last: Option<usize> = None;
    for &g in clear {
        let i = index(g);
        match (runs.last_mut(), last, i) {
            (Some(r), Some(l), Some(i)) if i == l + 1 => r.1 = g,
            _ => runs.push((g, g)),
        }
        last = i;
    }
    let parts: Vec<String> = runs
        .iter()
        .map(|&(a, b)| {
            if a == b {
                format!("{{{}}}", f(a))
            } else {
                format!("[{}, {}]", f(a), f(b))
            }
        })
        .collect();
    if runs.len() == 1 && runs[0].0 == runs[0].1 {
        format!("γ = {}", f(runs[0].0))
    } else {
        format!("γ ∈ {}", parts.join(" ∪ "))
    }
}

/// "160.0 rpm" for a single speed, "150.0–160.0 rpm" for a range (4 significant figures).
fn rpm_span(a: f64, b: f64) -> String {
    if a == b {
        format!("{} rpm", sig4(a))
    } else {
        format!("{}–{} rpm", sig4(a), sig4(b))
    }
}

/// The pre-load subsection: required pre-load (lower end of the feasible interval) and, near a
/// resonance, its upper end over the operating range against the case's pre-load, the margin
/// check with `[margin] preload_factor`, and the reversal (lost motion in arcsec).
fn preload_section(
    case: &DriveCase,
    rpm_range: [f64; 2],
    doc: &mut Doc,
    figures: &mut Vec<(String, Chart)>,
) -> Result<PreloadResults, ReportError> {
    use strutt_sim::drive_forced::{FailKind, PeriodicOptions, preload_check};
    let model = &case.model;
    let m = case.file.margin.clone().unwrap_or_default();
    let factor = m.preload_factor.unwrap_or(1.2);
    let n = m.preload_points.unwrap_or(PRELOAD_SPEEDS).max(2);
    let rpms: Vec<f64> = (0..n)
        .map(|i| rpm_range[0] + (rpm_range[1] - rpm_range[0]) * i as f64 / (n - 1) as f64)
        .collect();
    let check = preload_check(model, &rpms, factor, &PeriodicOptions::sweep())
        .map_err(|e| ReportError::Numerical(format!("pre-load check: {e}")))?;
    doc.h(3, "Pre-load: do both meshes stay closed?");
    doc.p(format!(
        "With both meshes in contact the mesh forces are linear in the pre-load, \
         F_c(t) = F_c⁰(t) + T_pre s_c(t), so the pre-loads that keep both meshes closed over a \
         mesh period form an interval: at least max over {{s_c > 0}} of −F_c⁰/s_c (the required \
         pre-load) and, where the response to the pre-load turns negative (near a resonance), at \
         most min over {{s_c < 0}} of −F_c⁰/s_c. Method: {}. Static limit without STE: {} N m; \
         largest required over {}–{} rpm: {} N m at {} rpm; case pre-load {} N m.",
        check.method,
        sig4(check.static_required),
        given(rpm_range[0]),
        given(rpm_range[1]),
        sig4(check.max_required),
        sig4(check.max_required_rpm),
        given(check.case_preload)
    ));
    // Chart: required and upper end against rpm, the case line, failing runs shaded.
    let pts = |f: &dyn Fn(&strutt_sim::drive_forced::RequiredPreload) -> Option<f64>| {
        check
            .points
            .iter()
            .map(|p| match f(p) {
                Some(v) if p.sufficient_exists => (p.rpm, v),
                _ => (f64::NAN, f64::NAN),
            })
            .collect::<Vec<_>>()
    };
    let req = pts(&|p| Some(p.required));
    let upper = pts(&|p| p.upper);
    let half = 0.5 * (rpm_range[1] - rpm_range[0]) / (n - 1) as f64;
    let mut series = vec![
        Series {
            name: "required pre-load (both meshes closed)".into(),
            points: req,
            style: LineStyle::Solid,
            color: Some(0),
        },
        Series {
            name: format!("required × {factor}"),
            points: pts(&|p| Some(factor * p.required)),
            style: LineStyle::Dotted,
            color: Some(0),
        },
        Series {
            name: format!("case pre-load {} N m", given(check.case_preload)),
            points: vec![
                (rpm_range[0], check.case_preload),
                (rpm_range[1], check.case_preload),
            ],
            style: LineStyle::Dashed,
            color: Some(1),
        },
    ];
    if upper.iter().any(|p| p.0.is_finite()) {
        series.push(Series {
            name: "upper end of the feasible interval".into(),
            points: upper,
            style: LineStyle::Solid,
            color: Some(3),
        });
    }
    figures.push((
        "drive_preload".into(),
        LineChart {
            title: format!("{}: required pre-load against speed", case.name),
            x_label: "pinion speed (rpm)".into(),
            y_label: "pre-load torque at each pinion (N m)".into(),
            series,
            bands: check
                .shortfalls
                .iter()
                .map(|f| XBand {
                    x_min: (f.rpm_from - half).max(rpm_range[0]),
                    x_max: (f.rpm_to + half).min(rpm_range[1]),
                    label: Some("fails".into()),
                })
                .collect(),
            ..Default::default()
        }
        .into(),
    ));
    doc.figure(
        "drive_preload",
        format!(
            "Required pre-load (lower end of the feasible interval) over the operating range \
             ({n} speeds), × {factor} dotted, the case's pre-load dashed; shaded: speeds where \
             the margin check fails."
        ),
    );
    if check.pass {
        doc.p(format!(
            "Margin check PASSES: the case's pre-load exceeds {factor} × the required pre-load \
             (and stays below the upper end / {factor} where there is one) at every speed; the \
             smallest case/required ratio is {}.",
            sig4(check.min_ratio)
        ));
    } else {
        doc.p(format!(
            "Margin check FAILS (factor {factor}) at {} speed range(s):",
            check.shortfalls.len() + check.unstable.len()
        ));
        doc.list(
            check
                .shortfalls
                .iter()
                .map(|f| {
                    let why = match f.kind {
                        FailKind::Short => format!(
                            "short by up to {} N m at {} rpm ({factor} × required = {} N m there)",
                            sig4(f.worst_shortfall),
                            sig4(f.worst_rpm),
                            sig4(f.worst_shortfall + check.case_preload)
                        ),
                        FailKind::Excess => format!(
                            "above the feasible interval's upper end / {factor} by up to {} N m at {} rpm",
                            sig4(f.worst_shortfall),
                            sig4(f.worst_rpm)
                        ),
                        FailKind::NoFeasible => "no pre-load keeps both meshes closed".into(),
                    };
                    format!(
                        "{}: {why}{}",
                        rpm_span(f.rpm_from, f.rpm_to),
                        if f.no_feasible > 0 {
                            format!(" ({} speeds with no feasible pre-load)", f.no_feasible)
                        } else {
                            String::new()
                        }
                    )
                })
                .chain(check.unstable.iter().map(|u| {
                    format!(
                        "{}: the both-closed linear orbit is unstable (ρ up to {} at {} rpm: {}); the required pre-load is not claimed there",
                        rpm_span(u.rpm_from, u.rpm_to),
                        sig4(u.max_spectral_radius),
                        sig4(u.worst_rpm),
                        u.reason
                    )
                }))
                .collect(),
        );
    }
    // Reversal (three 2-s runs, ≈ 0.2 s): what the pre-load buys in lost motion.
    let st = case.file.reverse.clone().unwrap_or_default();
    let mut reversal = Vec::new();
    if let Some(speed) = st.speed_rpm.or(model.pinion_speed_rpm) {
        let opts = strutt_sim::drive_reverse::ReverseOptions {
            speed_rpm: speed,
            start: st.start.unwrap_or(0.5),
            speed_ramp: st.speed_ramp.unwrap_or(0.2),
            load_ramp: st.load_ramp.unwrap_or(0.2),
            duration: st.duration.unwrap_or(2.0),
            wh: 0.1,
            // As `strutt reverse` (the lost motion is read from the sampled history).
            samples: 4000,
        };
        let r = strutt_sim::drive_reverse::reverse_study(model, &opts)
            .map_err(|e| ReportError::Numerical(format!("reversal: {e}")))?;
        reversal = r
            .runs
            .iter()
            .map(|x| ReversalLine {
                label: x.label.clone(),
                preload_torque: x.preload_torque,
                lost_motion_arcsec: x.lost_motion_arcsec,
                elastic_windup_arcsec: x.elastic_windup_arcsec,
            })
            .collect();
        if reversal
            .iter()
            .any(|l| !(l.lost_motion_arcsec.is_finite() && l.elastic_windup_arcsec.is_finite()))
        {
            return Err(ReportError::Numerical(
                "reversal: non-finite lost motion".into(),
            ));
        }
        doc.p(format!(
            "Reversal at {} rpm (load {} → −{} N m over {} s, speed through zero over {} s): \
             lost motion of the bull gear, the elastic windup of the two chains alone for comparison.",
            given(speed),
            given(model.load_torque),
            given(model.load_torque),
            given(opts.load_ramp),
            given(opts.speed_ramp)
        ));
        doc.table(
            &[
                "run",
                "pre-load (N m)",
                "lost motion (″)",
                "elastic windup (″)",
            ],
            reversal
                .iter()
                .map(|l| {
                    vec![
                        l.label.clone(),
                        given(l.preload_torque),
                        sig4(l.lost_motion_arcsec),
                        sig4(l.elastic_windup_arcsec),
                    ]
                })
                .collect(),
        );
        if let (Some(d), Some(sp)) = (reversal.first(), reversal.last()) {
            doc.p(format!(
                "The pre-load buys {}″ of lost motion against a single pinion with the same backlash.",
                sig4(sp.lost_motion_arcsec - d.lost_motion_arcsec)
            ));
        }
    }
    Ok(PreloadResults {
        factor,
        check,
        reversal,
    })
}

#[cfg(test)]
mod tests {
    use super::phase_intervals;

    #[test]
    fn clear_phases_as_intervals_of_the_grid() {
        let grid: Vec<f64> = (0..100).map(|i| i as f64 / 100.0).collect();
        assert_eq!(phase_intervals(&grid, &grid), "γ ∈ [0.00, 0.99]");
        // Two runs and a lone phase: 0–0.12, 0.40 alone, 0.60–0.99.
        let some: Vec<f64> = grid
            .iter()
            .copied()
            .enumerate()
            .filter(|(i, _)| *i <= 12 || *i == 40 || *i >= 60)
            .map(|(_, g)| g)
            .collect();
        assert_eq!(
            phase_intervals(&some, &grid),
            "γ ∈ [0.00, 0.12] ∪ {0.40} ∪ [0.60, 0.99]"
        );
        assert_eq!(phase_intervals(&[0.4], &grid), "γ = 0.40");
        // An 8-point grid (step 0.125) needs 3 decimals.
        let g8: Vec<f64> = (0..8).map(|i| i as f64 / 8.0).collect();
        assert_eq!(phase_intervals(&g8[2..5], &g8), "γ ∈ [0.250, 0.500]");
    }
}
