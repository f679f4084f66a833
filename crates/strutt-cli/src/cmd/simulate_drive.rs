//! `strutt simulate` on a [drive] case: the nonlinear drive (one-sided contact at both
//! meshes) at constant speed, classic RK4 with every contact change located (issue 12).
use crate::cmd::drive::{self, DriveProvenance};
use crate::common::drive_err as map_err;
use crate::common::{CaseArgs, CliError, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use strutt_model::DriveCase;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};
use strutt_sim::drive_contact::{ConstantSpeed, DriveContact, DriveHistory, MeshEvents, run};
use strutt_sim::drive_forced::{PeriodicOptions, periodic_parts};

#[derive(Serialize)]
struct Summary<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    rpm: f64,
    periods: usize,
    start: &'static str,
    step_s: f64,
    steps_per_period: usize,
    rhs_evals: u64,
    contact_changes: u64,
    events: &'a [MeshEvents; 2],
    /// Over the last mesh period: [min, max] F_A, F_B (N) and φ_G (arcsec).
    last_period: LastPeriod,
    /// Settled check: whether the run has reached a period-1 steady state.
    settled: Settled,
}

/// The settled check of the run: one more mesh period is integrated from the final state;
/// the run is settled when the Poincaré drift ‖y((P+1)T) − y(PT)‖ (relative, positions and
/// velocities scaled separately) is ≤ [`DRIFT_TOLERANCE`] AND the orbit it sits on attracts:
/// a copy of the final state perturbed by [`GROWTH_PERTURBATION`] of the state's scales is
/// run [`GROWTH_PERIODS`] periods beside it, and the growth per period of their distance over
/// the second half (the dominant Floquet multiplier's modulus, once the others have decayed)
/// must be < 1. (A run started on an unstable periodic orbit stays on it for hundreds of
/// periods from rounding alone: ρ = 1.0165 at 641 rpm drifted 3.6e-8 after 1000 periods and
/// was called settled.) The differences of the extremes of F_A, F_B and φ_G between the two
/// last periods are reported with it (sampled on the recorded points, which need not fall at
/// the same phase in both periods: informative, not the test).
#[derive(Serialize)]
struct Settled {
    settled: bool,
    poincare_drift: f64,
    /// Growth per mesh period of a perturbation of the final state (< 1: the orbit attracts).
    perturbation_growth_per_period: f64,
    /// Periods the perturbed copy was run.
    perturbation_periods: usize,
    /// max over F_A, F_B (min and max) of |Δ| / max(F range, F_pre).
    force_extremes_difference_rel: f64,
    /// max over φ_G (min and max) of |Δ| / φ_G peak-to-peak.
    position_extremes_difference_rel: f64,
}

#[derive(Serialize)]
struct LastPeriod {
    force_a: [f64; 2],
    force_b: [f64; 2],
    position_error_arcsec: [f64; 2],
    position_error_ptp_arcsec: f64,
}

#[derive(Serialize)]
struct Full<'a> {
    #[serde(flatten)]
    summary: &'a Summary<'a>,
    history: &'a DriveHistory,
}

/// Run on a drive case.
pub fn run_drive(
    dc: DriveCase,
    args: &CaseArgs,
    periods: usize,
    from_rest: bool,
    out: Option<PathBuf>,
    no_plots: bool,
    json: bool,
) -> Result<u8, CliError> {
    drive::reject_single_mesh_flags(args)?;
    if let Some(o) = &out {
        crate::common::check_out_dir(o, "--out")?;
    }
    let mut model = dc.model.clone();
    drive::apply_overrides(&mut model, args.kappa, None)?;
    let (rpm, _) = drive::speed(&dc, args)?;
    if !(1..=1_000_000).contains(&periods) {
        return Err(CliError::Input(format!(
            "invalid `--periods` = {periods}: must be in [1, 1000000]"
        )));
    }
    let pp = periodic_parts(&model, rpm, &PeriodicOptions::sweep()).map_err(map_err)?;
    let n = pp.t.len() - 1;
    let t_per = pp.lin.period();
    let uniform =
        pp.t.windows(2)
            .all(|w| ((w[1] - w[0]) * n as f64 / t_per - 1.0).abs() < 1e-6);
    let n = if uniform { n } else { n.max(64) * 2 };
    let total = n as f64 * periods as f64;
    if total > 2e9 {
        return Err(CliError::Input(format!(
            "simulation too long: {total:.3e} RK4 steps (limit 2e9); lower --periods"
        )));
    }
    let tp = model.preload_torque;
    let mut y0 = [0.0; 6];
    if from_rest {
        y0[..3].copy_from_slice(&dc.statics.q);
    } else {
        for (i, v) in y0.iter_mut().enumerate() {
            *v = pp.y[0][i] * tp + pp.y[0][6 + i];
        }
    }
    let sys = DriveContact::new(&model, ConstantSpeed::rpm(rpm, model.load_torque));
    let h = t_per / n as f64;
    let every = (n / 64).max(1);
    let hist = run(&sys, 0.0, y0, h, n * periods, every);
    if hist.final_state.iter().any(|v| !v.is_finite()) {
        return Err(CliError::Numerical("the nonlinear run diverged".into()));
    }
    let t_last = (periods - 1) as f64 * t_per;
    let mut lp = LastPeriod {
        force_a: [f64::INFINITY, f64::NEG_INFINITY],
        force_b: [f64::INFINITY, f64::NEG_INFINITY],
        position_error_arcsec: [f64::INFINITY, f64::NEG_INFINITY],
        position_error_ptp_arcsec: 0.0,
    };
    for k in 0..hist.t.len() {
        if hist.t[k] < t_last - 1e-12 * t_per {
            continue;
        }
        let f = hist.force[k];
        lp.force_a = [lp.force_a[0].min(f[0]), lp.force_a[1].max(f[0])];
        lp.force_b = [lp.force_b[0].min(f[1]), lp.force_b[1].max(f[1])];
        let p = hist.position_error_arcsec[k];
        lp.position_error_arcsec = [
            lp.position_error_arcsec[0].min(p),
            lp.position_error_arcsec[1].max(p),
        ];
    }
    lp.position_error_ptp_arcsec = lp.position_error_arcsec[1] - lp.position_error_arcsec[0];
    let settled = settled_check(&sys, &hist, &lp, periods, t_per, h, n, every, &model);
    let summary = Summary {
        provenance: DriveProvenance::of(&dc, &model, args),
        rpm,
        periods,
        start: if from_rest {
            "statics at rest"
        } else {
            "linear periodic orbit (both meshes in contact)"
        },
        step_s: h,
        steps_per_period: n,
        rhs_evals: hist.rhs_evals,
        contact_changes: hist.crossings,
        events: &hist.events,
        last_period: lp,
        settled,
    };
    let out = out.unwrap_or_else(|| crate::common::default_out_named(&dc.name, "simulate"));
    let mut csv = String::from("t_s,phi_G_arcsec,F_A_N,F_B_N,contact_A,contact_B\n");
    for k in 0..hist.t.len() {
        let _ = writeln!(
            csv,
            "{:.10e},{:.10e},{:.10e},{:.10e},{},{}",
            hist.t[k],
            hist.position_error_arcsec[k],
            hist.force[k][0],
            hist.force[k][1],
            hist.contact[k][0],
            hist.contact[k][1]
        );
    }
    let charts = if no_plots {
        vec![]
    } else {
        charts(&dc.name, &hist, rpm)
    };
    write_atomic(&out.join("history.csv"), csv.as_bytes())?;
    write_atomic(
        &out.join("simulation.json"),
        to_json(&Full {
            summary: &summary,
            history: &hist,
        })?
        .as_bytes(),
    )?;
    for (c, stem) in &charts {
        let (w, hh) = c.default_size();
        strutt_plot::save(c, &out.join(stem), w, hh)
            .map_err(|e| CliError::Io(format!("chart {stem}: {e}")))?;
    }
    // A run that has not settled on an attracting orbit fails its check: exit 1.
    let code = if summary.settled.settled { 0 } else { 1 };
    if json {
        print!("{}", to_json(&summary)?);
        return Ok(code);
    }
    use strutt_model::view::sig4;
    println!(
        "case: {}   nonlinear drive (one-sided contact, backlash 2b), {} rpm, {} mesh periods from the {}",
        dc.name,
        sig4(rpm),
        periods,
        summary.start
    );
    println!(
        "RK4: step {} s ({} per mesh period: the fastest free vibration and the mesh excitation resolved), {} contact changes located",
        sig4(h),
        n,
        hist.crossings
    );
    for (c, e) in hist.events.iter().enumerate() {
        if model.meshes[c].is_none() {
            continue;
        }
        println!(
            "mesh {}: F in [{}, {}] N; working-flank contact lost {} times ({} of the run), back-flank impacts {}",
            ["A", "B"][c],
            sig4(e.min_force),
            sig4(e.max_force),
            e.separations.len(),
            sig4(e.lost_fraction),
            e.back_flank_impacts.len()
        );
    }
    let l = &summary.last_period;
    println!(
        "last period: F_A [{}, {}] N, F_B [{}, {}] N, position error [{}, {}] arcsec (peak-to-peak {})",
        sig4(l.force_a[0]),
        sig4(l.force_a[1]),
        sig4(l.force_b[0]),
        sig4(l.force_b[1]),
        sig4(l.position_error_arcsec[0]),
        sig4(l.position_error_arcsec[1]),
        sig4(l.position_error_ptp_arcsec)
    );
    let st = &summary.settled;
    if st.settled {
        println!(
            "settled: yes (Poincaré drift over one more period {:.2e} ≤ {DRIFT_TOLERANCE:.0e}; a perturbed copy contracts ×{} per period (≈ ρ) over {} periods; last two periods' sampled extremes differ by {:.2e} (forces), {:.2e} (position))",
            st.poincare_drift,
            sig4(st.perturbation_growth_per_period),
            st.perturbation_periods,
            st.force_extremes_difference_rel,
            st.position_extremes_difference_rel
        );
    } else if st.poincare_drift <= DRIFT_TOLERANCE {
        eprintln!(
            "error: check failed: NOT settled: the run sits on an UNSTABLE periodic orbit (Poincaré drift {:.2e}, but a perturbation of {GROWTH_PERTURBATION:.0e} grows ×{} per period (≈ ρ) over {} periods: the drive leaves this orbit; see `strutt floquet` and `strutt simulate --from-rest`)",
            st.poincare_drift,
            sig4(st.perturbation_growth_per_period),
            st.perturbation_periods
        );
    } else {
        eprintln!(
            "error: check failed: NOT settled after {periods} periods: Poincaré drift over one more period {:.2e} (> {DRIFT_TOLERANCE:.0e}), last two periods' extremes differ by {:.2e} of the force range and {:.2e} of the position peak-to-peak; raise --periods (or the motion is not periodic with the mesh period: see `strutt floquet`)",
            st.poincare_drift,
            st.force_extremes_difference_rel,
            st.position_extremes_difference_rel
        );
    }
    println!("wrote {}", out.display());
    Ok(code)
}

/// Largest relative Poincaré drift over one period of a settled run.
const DRIFT_TOLERANCE: f64 = 1e-6;
/// Periods a perturbed copy of the final state is run (the growth is measured over the
/// second half, when the faster-decaying components are gone: 0.94⁶⁴ ≈ 0.02 for the second
/// multiplier of the 641 rpm case).
const GROWTH_PERIODS: usize = 128;
/// Size of that perturbation relative to the state's scales: far above rounding (1e-16), far
/// below any contact change the orbit could make.
const GROWTH_PERTURBATION: f64 = 1e-7;

/// See [`Settled`].
#[allow(clippy::too_many_arguments)]
fn settled_check(
    sys: &DriveContact<'_, ConstantSpeed>,
    hist: &DriveHistory,
    lp: &LastPeriod,
    periods: usize,
    t_per: f64,
    h: f64,
    n: usize,
    every: usize,
    model: &strutt_model::DriveModel,
) -> Settled {
    let extra = run(sys, periods as f64 * t_per, hist.final_state, h, n, every);
    let (y1, y2) = (hist.final_state, extra.final_state);
    let q = y1[..3].iter().map(|v| v.abs()).fold(0.0, f64::max);
    let we = 2.0 * std::f64::consts::PI / t_per;
    let v = y1[3..]
        .iter()
        .map(|v| v.abs())
        .fold(0.0, f64::max)
        .max(q * we);
    let scale = |i: usize| if i < 3 { q } else { v }.max(f64::MIN_POSITIVE);
    let drift = (0..6)
        .map(|i| (y2[i] - y1[i]).abs() / scale(i))
        .fold(0.0, f64::max);
    // The perturbed copy, renormalised to the distance δ₀ at the start of every period (so
    // that it neither reaches rounding nor leaves the linear range): growth per period
    // g_k = d_k / δ₀, its geometric mean over the second half of the periods.
    const PATTERN: [f64; 6] = [1.0, -0.7, 0.3, 0.9, -0.5, 0.2];
    let dist = |a: &[f64; 6], b: &[f64; 6]| {
        (0..6)
            .map(|i| (a[i] - b[i]).abs() / scale(i))
            .fold(0.0, f64::max)
    };
    let mut a = y1;
    let mut b = y1;
    for i in 0..6 {
        b[i] += GROWTH_PERTURBATION * PATTERN[i] * scale(i);
    }
    let d0 = dist(&a, &b);
    let t0 = periods as f64 * t_per;
    let mut ln_sum = 0.0;
    for k in 0..GROWTH_PERIODS {
        let tk = t0 + k as f64 * t_per;
        a = run(sys, tk, a, h, n, n).final_state;
        b = run(sys, tk, b, h, n, n).final_state;
        let d = dist(&a, &b);
        if k >= GROWTH_PERIODS / 2 {
            ln_sum += (d / d0).ln();
        }
        // b ← a + (b − a) δ₀ / d.
        let f = d0 / d.max(f64::MIN_POSITIVE);
        for i in 0..6 {
            b[i] = a[i] + (b[i] - a[i]) * f;
        }
    }
    let growth = (ln_sum / (GROWTH_PERIODS - GROWTH_PERIODS / 2) as f64).exp();
    let mut fa = [f64::INFINITY, f64::NEG_INFINITY];
    let mut fb = fa;
    let mut pe = fa;
    for k in 0..extra.t.len() {
        let f = extra.force[k];
        fa = [fa[0].min(f[0]), fa[1].max(f[0])];
        fb = [fb[0].min(f[1]), fb[1].max(f[1])];
        let p = extra.position_error_arcsec[k];
        pe = [pe[0].min(p), pe[1].max(p)];
    }
    let fscale = (lp.force_a[1] - lp.force_a[0])
        .max(lp.force_b[1] - lp.force_b[0])
        .max(model.preload_torque.abs() / model.r_p)
        .max(f64::MIN_POSITIVE);
    let df = [
        fa[0] - lp.force_a[0],
        fa[1] - lp.force_a[1],
        fb[0] - lp.force_b[0],
        fb[1] - lp.force_b[1],
    ]
    .iter()
    .map(|d| d.abs() / fscale)
    .fold(0.0, f64::max);
    let pscale = lp.position_error_ptp_arcsec.max(1e-12);
    let dp = (pe[0] - lp.position_error_arcsec[0])
        .abs()
        .max((pe[1] - lp.position_error_arcsec[1]).abs())
        / pscale;
    Settled {
        settled: drift <= DRIFT_TOLERANCE && growth < 1.0,
        poincare_drift: drift,
        perturbation_growth_per_period: growth,
        perturbation_periods: GROWTH_PERIODS,
        force_extremes_difference_rel: df,
        position_extremes_difference_rel: dp,
    }
}

fn charts(name: &str, h: &DriveHistory, rpm: f64) -> Vec<(Chart, &'static str)> {
    let fs = (0..2)
        .map(|c| Series {
            name: format!("F_{}", ["A", "B"][c]),
            points: h.t.iter().zip(&h.force).map(|(&t, f)| (t, f[c])).collect(),
            style: LineStyle::Solid,
            color: Some(c),
        })
        .chain(std::iter::once(Series {
            name: "zero force".into(),
            points: vec![(h.t[0], 0.0), (h.t[h.t.len() - 1], 0.0)],
            style: LineStyle::Dotted,
            color: Some(5),
        }))
        .collect();
    vec![
        (
            Chart::Line(LineChart {
                title: format!("{name} — mesh forces, nonlinear drive at {rpm:.2} rpm"),
                x_label: "time (s)".into(),
                y_label: "mesh force (N)".into(),
                series: fs,
                legend: LegendPosition::Auto,
                ..Default::default()
            }),
            "drive_forces",
        ),
        (
            Chart::Line(LineChart {
                title: format!("{name} — bull-gear position error at {rpm:.2} rpm"),
                x_label: "time (s)".into(),
                y_label: "φ_G (arcsec)".into(),
                series: vec![Series {
                    name: "φ_G".into(),
                    points: h
                        .t
                        .iter()
                        .zip(&h.position_error_arcsec)
                        .map(|(&t, &p)| (t, p))
                        .collect(),
                    style: LineStyle::Solid,
                    color: Some(0),
                }],
                legend: LegendPosition::Hidden,
                ..Default::default()
            }),
            "drive_position",
        ),
    ]
}
