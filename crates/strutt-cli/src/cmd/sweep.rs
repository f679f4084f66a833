//! `strutt sweep`: time-domain up/down frequency sweeps with the state carried over.
use crate::common::{CaseArgs, CliError, Provenance, default_out, to_json, write_atomic};
use serde::Serialize;
use std::path::PathBuf;
use strutt_model::case::Axis;
use strutt_model::{Case, Params};
use strutt_report::figures::sweep::{AmplitudeMeasure, CurveOverlay, sweep_chart};
use strutt_sim::poincare::PeriodicityOptions;
use strutt_sim::sweep::{SweepOptions, SweepResult, sweep};

/// Parameter flags shared by `sweep`, `bifurcation` and `check` (the case's Ω is replaced by
/// the grid, so there is no single `--omega` here).
#[derive(Debug, Clone, clap::Args)]
pub struct ParamFlags {
    /// Case file (TOML, or JSON by extension). Without it, flags give the parameters.
    pub case: Option<PathBuf>,
    /// Damping ratio ζ ≥ 0.
    #[arg(long)]
    pub zeta: Option<f64>,
    /// Stiffness variation κ of the cosine stiffness, in [0, 1] (k = 1 + κ cos Ωτ ≥ 0).
    #[arg(long)]
    pub kappa: Option<f64>,
    /// Mean force F̄.
    #[arg(long)]
    pub fbar: Option<f64>,
    /// Amplitude η of the first STE harmonic.
    #[arg(long)]
    pub eta: Option<f64>,
    /// Backlash half-width b̄ ≥ 0.
    #[arg(long)]
    pub backlash: Option<f64>,
}

impl ParamFlags {
    /// The equivalent `CaseArgs` (Ω from `omega` when there is no case file).
    pub fn case_args(&self, omega: Option<f64>) -> CaseArgs {
        CaseArgs {
            case: self.case.clone(),
            zeta: self.zeta,
            kappa: self.kappa,
            omega: if self.case.is_none() { omega } else { None },
            rpm: None,
            fbar: self.fbar,
            eta: self.eta,
            backlash: self.backlash,
        }
    }
}

/// Short parameter summary for chart titles.
pub fn subtitle(p: &Params) -> String {
    use strutt_model::view::sig4;
    format!(
        "ζ = {}, κ₁ = {}, mean force {}, η₁ = {}, backlash {}",
        sig4(p.zeta),
        sig4(p.stiffness.kappa1()),
        sig4(p.fbar),
        sig4(
            p.ste
                .iter()
                .find(|h| h.order == 1)
                .map_or(0.0, |h| h.amplitude)
        ),
        sig4(p.backlash)
    )
}

/// Up and down frequency sweeps by RK4: at each Ω the run starts from the previous end
/// state (the first from the static equilibrium), so each sweep follows one attractor until
/// it disappears and then jumps (hysteresis).
///
/// Per point: the transient is discarded until the last 2·16 Poincaré points y(jT) repeat
/// (some period ≤ 16) to --tolerance × the orbit's peak-to-peak, at most
/// --transient-periods; then --record-periods periods give max/min/mean/RMS of x, the
/// period (1, 2, …, or none within the record) and the contact state (no impact,
/// single-sided, double-sided). A jump is a step where the amplitude changes by more than
/// 20 % and 3× the neighbouring steps. Writes DIR/sweep.json and DIR/sweep.{svg,png}
/// (both sweeps on one frequency-response chart, over the harmonic-balance curve, solid
/// stable / dashed unstable, folds marked).
///
/// Divergence: a point whose response grows without bound has no steady amplitude. It is
/// labelled "diverged" (outcome `diverged`, no amplitude, min, max, mean, RMS or period in
/// JSON or CSV, `divergence` with the evidence: criterion, periods run, peak deviation from
/// the static state, the bound, growth per period) when the state becomes non-finite, when
/// its deviation from the static state exceeds 10⁶ · S / min(1, 2ζ) (S = 1 + b + |F̄| +
/// Σ η_n (1 + n²Ω²), the scale of a bounded motion), or when the record has no period and
/// its peak deviation rises in every recorded period, at least ×2 over the record, with
/// increments accelerating ×1.5 from the first to the last quarter (geometric growth). The
/// next point then starts from the static state again. Slower (or linear) growth is
/// reported as not settled (period "-"). Exit code: 1 when any point diverged (the settling
/// check failed there; the results are written, the diverged Ω listed), else 0.
///
/// [drive] cases (whole drive): up and down sweeps over --points pinion speeds from
/// --rpm-min to --rpm-max (default [margin] rpm_range) of the nonlinear drive (one-sided
/// contact at both meshes, backlash 2b; classic RK4, contact changes located). Each speed
/// starts from the previous end state shifted by the change of the linear periodic orbit,
/// runs max(4, 0.25 s) mesh periods of transient (at most --transient-periods, default 40)
/// and records max(2, 0.05 s) periods (at most --record-periods, default 10). Per speed and
/// direction: mesh-force range, fraction of time with working-flank contact lost, back-flank
/// impacts per period, position-error peak-to-peak (arcsec) and the Poincaré spread (0 for
/// a settled period-1 orbit); after the transient each speed runs period by period (up to 2 s
/// more) until the state changes by < 1e-6 per period. Beside them, the branch of periodic
/// orbits continued over speed (shooting with the monodromy of the piecewise linearisation,
/// saltation at every contact change; pseudo-arclength continuation, folds refined): per
/// point stability (stable / flip / fold / Neimark–Sacker from the multipliers), contact-loss
/// intervals per mesh, back-flank impacts; folds in rpm. Check: every jump of the sweeps (an
/// edge where up and down settle differently) must have a fold within one speed step (exit 3
/// otherwise, naming it). Writes sweep_drive.json, sweep_drive.csv, branch_drive.csv and
/// sweep_drive.svg/png (min mesh force vs rpm: continued branch solid stable / dashed
/// unstable, sweep points, zero line).
/// Example: strutt sweep reports/cases/dual_pinion.toml --rpm-min 5 --rpm-max 400 --points 200
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    params: ParamFlags,
    /// Ω grid MIN:MAX:N, endpoints included (default: the case's [sweep] omega).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse)]
    omega: Option<Axis>,
    /// Pinion-speed grid MIN:MAX:N in rpm (needs gear data; default the case's [sweep] rpm);
    /// instead of --omega.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, conflicts_with = "omega")]
    rpm: Option<Axis>,
    /// Largest number of transient periods per point (default 200, at most 1e6).
    #[arg(long)]
    transient_periods: Option<usize>,
    /// Recorded periods per point (default 64, at most 1e5). The whole sweep is refused
    /// above 2e9 estimated RK4 steps or 5e7 stored samples.
    #[arg(long)]
    record_periods: Option<usize>,
    /// Periodicity tolerance relative to the orbit's peak-to-peak (default 1e-6).
    #[arg(long)]
    tolerance: Option<f64>,
    /// RK4 steps per excitation period (default ≥ 200 per natural period).
    #[arg(long)]
    steps_per_period: Option<usize>,
    /// Plot max x instead of the half peak-to-peak.
    #[arg(long)]
    xmax: bool,
    /// Do not compute the harmonic-balance curve overlay.
    #[arg(long)]
    no_hb: bool,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Output directory (default reports/out/<case>/sweep).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the result summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// [drive] cases: lowest pinion speed (rpm); default [margin] rpm_range.
    #[arg(long, value_name = "A")]
    rpm_min: Option<f64>,
    /// [drive] cases: highest pinion speed (rpm).
    #[arg(long, value_name = "B")]
    rpm_max: Option<f64>,
    /// [drive] cases: number of speeds (default 200).
    #[arg(long, value_name = "N", default_value_t = 200)]
    points: usize,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    sweep: &'a SweepResult,
    /// The harmonic-balance curve (absent with `--no-hb`, or when it could not be traced).
    #[serde(skip_serializing_if = "Option::is_none")]
    hb_curve: Option<&'a strutt_hb::Frc>,
    /// Each sweep point in physical units (case with gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    physical: Option<PhysicalSweep>,
}

/// The up and down sweeps in physical units, point by point.
#[derive(Serialize)]
struct PhysicalSweep {
    up: Vec<PhysicalEntry>,
    down: Vec<PhysicalEntry>,
}

/// One sweep point in physical units, or why it has none.
#[derive(Serialize)]
struct PhysicalEntry {
    omega: f64,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    values: Option<strutt_model::PhysicalPoint>,
    #[serde(skip_serializing_if = "Option::is_none")]
    unavailable: Option<&'static str>,
}

fn physical_entries(
    pts: &[strutt_sim::sweep::SteadyState],
    sc: &strutt_model::Scales,
) -> Vec<PhysicalEntry> {
    pts.iter()
        .map(|p| match &p.force {
            Some(f) => PhysicalEntry {
                omega: p.omega,
                values: Some(sc.point(p.omega, p.min, p.max, f)),
                unavailable: None,
            },
            None => PhysicalEntry {
                omega: p.omega,
                values: None,
                unavailable: Some("the run diverged: no steady state was recorded"),
            },
        })
        .collect()
}

/// sweep.csv: long format, one row per (direction, point); physical columns with gear data.
fn sweep_csv(res: &SweepResult, scales: Option<&strutt_model::Scales>) -> String {
    use crate::common::{Csv, csv_num as n};
    let mut head = vec![
        "direction",
        "omega",
        "outcome",
        "period",
        "amplitude",
        "xmax",
        "xmin",
        "mean",
        "rms",
        "contact",
        "force_min",
        "force_mean",
        "force_max",
        "separation_fraction",
    ];
    if scales.is_some() {
        head.extend([
            "rpm",
            "mesh_hz",
            "dte_amplitude_um",
            "dte_max_um",
            "dte_min_um",
            "force_min_n",
            "force_mean_n",
            "force_max_n",
            "dynamic_factor",
        ]);
    }
    let mut csv = Csv::new(&head);
    for (dir, br) in [("up", &res.up), ("down", &res.down)] {
        for p in &br.points {
            let outcome = match p.outcome {
                strutt_sim::sweep::PointOutcome::Settled => "settled",
                strutt_sim::sweep::PointOutcome::NotSettled => "not_settled",
                strutt_sim::sweep::PointOutcome::Diverged => "diverged",
            };
            let f = |g: fn(&strutt_model::ForceStats) -> f64| {
                p.force.as_ref().map_or_else(String::new, |fs| n(g(fs)))
            };
            // A diverged point has no steady values: empty cells.
            let v = |x: f64| if x.is_nan() { String::new() } else { n(x) };
            let mut row = vec![
                dir.to_string(),
                n(p.omega),
                outcome.into(),
                p.period().map_or_else(|| "none".into(), |k| k.to_string()),
                v(p.amplitude),
                v(p.max),
                v(p.min),
                v(p.mean),
                v(p.rms),
                serde_json::to_value(p.contact)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                f(|s| s.min),
                f(|s| s.mean),
                f(|s| s.max),
                f(|s| s.separation_fraction),
            ];
            if let Some(sc) = scales {
                match &p.force {
                    Some(fs) => {
                        let ph = sc.point(p.omega, p.min, p.max, fs);
                        row.extend([
                            n(ph.rpm),
                            n(ph.mesh_hz),
                            n(ph.dte_amplitude_um),
                            n(ph.dte_max_um),
                            n(ph.dte_min_um),
                            n(ph.force_min_n),
                            n(ph.force_mean_n),
                            n(ph.force_max_n),
                            ph.dynamic_factor.map_or_else(|| "none".into(), n),
                        ]);
                    }
                    None => {
                        row.extend([n(sc.rpm(p.omega)), n(sc.mesh_hz(p.omega))]);
                        row.extend(std::iter::repeat_n(String::new(), 7));
                    }
                }
            }
            csv.row(row);
        }
    }
    csv.to_text()
}

/// Resolve the Ω grid from the flags (`--omega`, or `--rpm` converted with the gear data)
/// or the case's [sweep] omega / rpm; flags win.
pub fn resolve_axis(
    flag: Option<Axis>,
    rpm: Option<Axis>,
    case: &Case,
    what: &str,
) -> Result<Axis, CliError> {
    let conv = case.conversion.as_ref();
    let study = case.file.sweep.clone().unwrap_or_default();
    let axis = match (flag, rpm, study.omega, study.rpm) {
        (Some(a), _, _, _) => a,
        (None, Some(r), _, _) => crate::common::rpm_axis_to_omega(conv, r, "--rpm")?,
        (None, None, Some(a), _) => a,
        (None, None, None, Some(r)) => crate::common::rpm_axis_to_omega(conv, r, "sweep.rpm")?,
        (None, None, None, None) => {
            return Err(CliError::Input(format!(
                "missing `--omega MIN:MAX:N` or `--rpm MIN:MAX:N` (or a [sweep] omega / rpm in the case) for {what}"
            )));
        }
    };
    axis.validate("--omega")
        .map_err(|e| CliError::Input(e.to_string()))?;
    if axis.min <= 0.0 {
        return Err(CliError::Input(format!(
            "invalid `--omega` = {}:{}:{}: MIN must be > 0",
            axis.min, axis.max, axis.n
        )));
    }
    Ok(axis)
}

/// The HB curve as an overlay.
pub fn hb_overlay(f: &strutt_hb::Frc, use_max: bool) -> CurveOverlay {
    let v = |a: f64, m: f64| if use_max { m } else { a };
    CurveOverlay {
        name: format!("harmonic balance (H = {})", f.harmonics),
        points: f
            .points
            .iter()
            .map(|p| (p.omega, v(p.amplitude, p.xmax), p.stable))
            .collect(),
        folds: f
            .folds
            .iter()
            .map(|e| (e.point.omega, v(e.point.amplitude, e.point.xmax)))
            .collect(),
        color: 6,
    }
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let probe = CaseArgs {
        case: args.params.case.clone(),
        zeta: None,
        kappa: None,
        omega: None,
        rpm: None,
        fbar: None,
        eta: None,
        backlash: None,
    };
    if let Some(dc) = crate::cmd::drive::load(&probe)? {
        let p = &args.params;
        if p.zeta.is_some()
            || p.kappa.is_some()
            || p.fbar.is_some()
            || p.eta.is_some()
            || p.backlash.is_some()
            || args.omega.is_some()
            || args.tolerance.is_some()
            || args.steps_per_period.is_some()
        {
            return Err(CliError::Input(
                "a [drive] case sweeps pinion speed: use --rpm MIN:MAX:N (or --rpm-min/--rpm-max/--points), --transient-periods, --record-periods (edit [drive] for the model)".into(),
            ));
        }
        let range = dc.file.margin.as_ref().and_then(|m| m.rpm_range);
        // --rpm MIN:MAX:N is the speed grid as on a single mesh with gear data (it was
        // ignored here: "200 speeds 5–160 rpm" for --rpm 300:320:3).
        if let Some(ax) = args.rpm
            && (args.rpm_min.is_some() || args.rpm_max.is_some())
        {
            return Err(CliError::Input(format!(
                "`--rpm` {}:{}:{} and `--rpm-min` / `--rpm-max` both give the speed range: give one of them",
                ax.min, ax.max, ax.n
            )));
        }
        let (a, b, n) = match (args.rpm, args.rpm_min, args.rpm_max, range) {
            (Some(ax), ..) => (ax.min, ax.max, ax.n),
            (None, Some(a), Some(b), _) => (a, b, args.points),
            (None, a, b, Some([ra, rb])) => (a.unwrap_or(ra), b.unwrap_or(rb), args.points),
            _ => {
                return Err(CliError::Input(
                    "missing `--rpm MIN:MAX:N` or `--rpm-min` / `--rpm-max` (or [margin] rpm_range in the case)".into(),
                ));
            }
        };
        return crate::cmd::sweep_drive::run(
            dc,
            args.params.case.clone().unwrap_or_default(),
            (a, b, n),
            args.transient_periods,
            args.record_periods,
            args.out.clone(),
            args.json,
            args.no_plots,
        );
    }
    if args.rpm_min.is_some() || args.rpm_max.is_some() {
        return Err(CliError::Input(
            "`--rpm-min` / `--rpm-max` apply to [drive] cases; a single mesh uses --omega".into(),
        ));
    }
    let case = args
        .params
        .case_args(args.omega.map(|a| a.min))
        .resolve_range()?;
    let axis = resolve_axis(args.omega, args.rpm, &case, "`strutt sweep`")?;
    let study = case.file.sweep.clone().unwrap_or_default();
    let mut opts = SweepOptions::new(&case.params, axis);
    if let Some(p) = args.transient_periods.or(study.transient_periods) {
        opts.point.transient_periods = p;
    }
    if let Some(r) = args.record_periods.or(study.record_periods) {
        opts.point.record_periods = r;
    }
    opts.point.steps_per_period = args.steps_per_period;
    opts.point.periodicity = PeriodicityOptions {
        tolerance: args
            .tolerance
            .unwrap_or(strutt_sim::poincare::DEFAULT_TOLERANCE),
        ..PeriodicityOptions::default()
    };
    opts.validate()
        .map_err(|e| CliError::Input(crate::common::flag_message(&e.to_string())))?;
    let pb = crate::common::progress(1, "sweeping up and down");
    let res = sweep(&case.params, &opts)
        .map_err(|e| CliError::Input(crate::common::flag_message(&e.to_string())))?;
    pb.finish_and_clear();
    let hb = if args.no_hb {
        None
    } else {
        let fo = strutt_hb::FrcOptions::new(&case.params, axis.min, axis.max);
        strutt_hb::frequency_response(&case.params, &fo).ok()
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "sweep"));
    let ca = args.params.case_args(None);
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), &case.params);
    let output = Output {
        provenance: Provenance::of(&case, &ca),
        sweep: &res,
        hb_curve: hb.as_ref(),
        physical: scales.as_ref().map(|sc| PhysicalSweep {
            up: physical_entries(&res.up.points, sc),
            down: physical_entries(&res.down.points, sc),
        }),
    };
    let chart = if args.no_plots {
        None
    } else {
        let overlays: Vec<CurveOverlay> = hb.iter().map(|f| hb_overlay(f, args.xmax)).collect();
        let measure = if args.xmax {
            AmplitudeMeasure::Max
        } else {
            AmplitudeMeasure::HalfPeakToPeak
        };
        Some(crate::common::physical_chart(
            sweep_chart(
                &res,
                &overlays,
                measure,
                &case.name,
                &subtitle(&case.params),
            ),
            scales.as_ref(),
            if args.xmax {
                "max DTE (µm)"
            } else {
                "DTE amplitude (µm)"
            },
        ))
    };
    write_atomic(&out.join("sweep.json"), to_json(&output)?.as_bytes())?;
    write_atomic(
        &out.join("sweep.csv"),
        sweep_csv(&res, scales.as_ref()).as_bytes(),
    )?;
    if let Some(c) = &chart {
        let (w, h) = c.default_size();
        strutt_plot::save(c, &out.join("sweep"), w, h)
            .map_err(|e| CliError::Io(format!("chart sweep: {e}")))?;
    }
    let diverged_of = |br: &strutt_sim::sweep::SweepBranch| -> Vec<f64> {
        br.points
            .iter()
            .filter(|p| p.outcome == strutt_sim::sweep::PointOutcome::Diverged)
            .map(|p| p.omega)
            .collect()
    };
    let (diverged_up, diverged_down) = (diverged_of(&res.up), diverged_of(&res.down));
    if args.json {
        #[derive(Serialize)]
        struct Summary<'a> {
            #[serde(flatten)]
            provenance: Provenance<'a>,
            jumps_up: &'a [strutt_sim::sweep::Jump],
            jumps_down: &'a [strutt_sim::sweep::Jump],
            /// Ω of the diverged points, per direction (no steady state there).
            diverged_up: Vec<f64>,
            diverged_down: Vec<f64>,
            work: strutt_sim::simulate::WorkCounts,
        }
        print!(
            "{}",
            to_json(&Summary {
                provenance: Provenance::of(&case, &ca),
                jumps_up: &res.up.jumps,
                jumps_down: &res.down.jumps,
                diverged_up: diverged_up.clone(),
                diverged_down: diverged_down.clone(),
                work: res.work,
            })?
        );
        return Ok(diverged_exit(&diverged_up, &diverged_down));
    }
    println!(
        "case: {}   {}   Ω = {}:{}:{}",
        case.name,
        subtitle(&case.params),
        axis.min,
        axis.max,
        axis.n
    );
    println!("transient: {}", res.transient_criterion);
    println!("period:    {}", res.periodicity_criterion);
    println!(
        "{:>9} | {:>10} {:>6} {:>13} | {:>10} {:>6} {:>13}",
        "Ω", "A up", "period", "contact", "A down", "period", "contact"
    );
    let n = res.up.points.len();
    for i in 0..n {
        let u = &res.up.points[i];
        let d = &res.down.points[n - 1 - i];
        let per = |s: &strutt_sim::sweep::SteadyState| {
            s.period().map_or("-".to_string(), |k| k.to_string())
        };
        // A diverged point has no amplitude.
        let amp = |s: &strutt_sim::sweep::SteadyState| {
            if s.outcome == strutt_sim::sweep::PointOutcome::Diverged {
                "diverged".to_string()
            } else {
                format!("{:.5}", s.amplitude)
            }
        };
        println!(
            "{:>9.5} | {:>10} {:>6} {:>13} | {:>10} {:>6} {:>13}",
            u.omega,
            amp(u),
            per(u),
            crate::common::name_of(&u.contact),
            amp(d),
            per(d),
            crate::common::name_of(&d.contact)
        );
    }
    for (dir, br) in [("up", &res.up), ("down", &res.down)] {
        for j in &br.jumps {
            println!(
                "jump ({dir}): Ω {:.5} → {:.5}, amplitude {:.5} → {:.5}",
                j.omega_from, j.omega_to, j.amplitude_from, j.amplitude_to
            );
        }
    }
    if let Some(f) = &hb {
        for e in &f.folds {
            println!(
                "HB fold: Ω = {:.6}, amplitude {:.5}",
                e.point.omega, e.point.amplitude
            );
        }
    }
    println!(
        "RK4: {} steps, {} kink crossings; wrote {}",
        res.work.steps,
        res.work.crossings,
        out.display()
    );
    Ok(diverged_exit(&diverged_up, &diverged_down))
}

/// Exit 1 with a message naming the diverged Ω when any point diverged (its settling check
/// failed: no steady state exists there), else 0.
fn diverged_exit(up: &[f64], down: &[f64]) -> u8 {
    if up.is_empty() && down.is_empty() {
        return 0;
    }
    let list = |w: &[f64]| {
        if w.is_empty() {
            "none".to_string()
        } else {
            w.iter()
                .map(|&x| strutt_model::view::sig4(x))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    eprintln!(
        "check failed: {} sweep points diverged (the response grows without bound: no steady \
         amplitude) — up at Ω = {}; down at Ω = {}",
        up.len() + down.len(),
        list(up),
        list(down)
    );
    1
}
