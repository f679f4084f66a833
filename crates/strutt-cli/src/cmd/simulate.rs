//! `strutt simulate`: time history by the classic RK4 of the source article.
use crate::common::{CaseArgs, CliError, Provenance, default_out, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use strutt_sim::{SimOptions, simulate};

/// Simulate the mesh from given initial conditions with fixed-step classic RK4 (kinks of
/// the backlash force located exactly) and report the start-up transient and the steady
/// state.
///
/// Writes DIR/history.csv (τ, x, x'), DIR/simulation.json (metrics, options, parameters,
/// version and the full history) and the charts DIR/{x_time,v_time,phase,spectrum}.{svg,png}.
/// Settling time: the last time |x − x_p| exceeds a fraction (default 2 %) of the steady
/// peak-to-peak, x_p being the last simulated period extended periodically. Defaults: step
/// T/m with ≥ 200 steps per natural period and ≥ 64 per excitation period; horizon long
/// enough for the free vibration to decay by 1e-8, plus 8 periods. The work (RK4 steps and
/// the steady-window spectrum, ∝ 1/Ω²) is estimated first and refused above 1e9 operations
/// (a default run works down to Ω ≈ 6e-3); a blow-up (non-finite or |x| > 1e100) exits 3.
///
/// [drive] cases (whole drive): the nonlinear drive with one-sided contact at both meshes
/// (backlash 2b each; F = k u + c u' on the working flank, 0 inside the backlash,
/// k (u + 2b) + c u' on the back flank), at constant pinion speed (--rpm, --omega or [drive]
/// pinion_speed_rpm) for --periods mesh periods, from the linear periodic orbit (default) or
/// from rest (--from-rest). Classic RK4 at h·ω_max ≈ 0.1, each contact change located and
/// the step restarted there in the new contact state. Reports per mesh: force range,
/// separation intervals (working-flank contact lost), back-flank impacts; the last period's
/// forces and position error, and whether the run has settled (Poincaré drift over one
/// more period ≤ 1e-6; a WARNING otherwise: raise --periods). Writes history.csv (t, φ_G, F_A, F_B, contact codes),
/// simulation.json (with the separation intervals and impact times) and drive_forces /
/// drive_position charts. Example: strutt simulate reports/cases/dual_pinion.toml --rpm 320
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// End time τ_end (non-dimensional).
    #[arg(long)]
    tau_end: Option<f64>,
    /// RK4 step (rounded so that the period T is a whole number of steps); at most 0.5/ω,
    /// ω the fastest natural or excitation frequency (refused above, naming the bound).
    #[arg(long)]
    step: Option<f64>,
    /// Initial state "X0,V0" (default 0,0: at rest).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    initial: Option<[f64; 2]>,
    /// Settling threshold as a fraction of the steady peak-to-peak.
    #[arg(long)]
    settle_fraction: Option<f64>,
    /// Output directory (default reports/out/<case>/simulate).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Print the metrics as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// [drive] cases: number of mesh periods to simulate (default 50).
    #[arg(long, value_name = "N")]
    periods: Option<usize>,
    /// [drive] cases: start from rest at the statics instead of the linear periodic orbit.
    #[arg(long)]
    from_rest: bool,
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<&str> = s.split(',').collect();
    if v.len() != 2 {
        return Err(format!("`{s}`: expected X0,V0"));
    }
    let a = v[0]
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("`{}` is not a number", v[0]))?;
    let b = v[1]
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("`{}` is not a number", v[1]))?;
    Ok([a, b])
}

#[derive(Serialize)]
struct Summary<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    options: &'a SimOptions,
    metrics: &'a strutt_sim::Metrics,
    work: &'a strutt_sim::simulate::WorkCounts,
    step: f64,
    steps_per_period: usize,
    /// The steady state (last period) in physical units, with gear data.
    #[serde(skip_serializing_if = "Option::is_none")]
    physical: Option<strutt_model::PhysicalPoint>,
}

#[derive(Serialize)]
struct Full<'a> {
    #[serde(flatten)]
    summary: &'a Summary<'a>,
    history: &'a strutt_sim::TimeHistory,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if let Some(dc) = crate::cmd::drive::load(&args.case)? {
        if args.tau_end.is_some() || args.step.is_some() || args.initial.is_some() {
            return Err(CliError::Input(
                "a [drive] case is simulated in physical time: use `--periods` and `--from-rest` (no --tau-end/--step/--initial)".into(),
            ));
        }
        return crate::cmd::simulate_drive::run_drive(
            dc,
            &args.case,
            args.periods.unwrap_or(50),
            args.from_rest,
            args.out.clone(),
            args.no_plots,
            args.json,
        );
    }
    if args.periods.is_some() || args.from_rest {
        return Err(CliError::Input(
            "`--periods` / `--from-rest` apply to [drive] cases".into(),
        ));
    }
    let case = args.case.resolve()?;
    let study = case.file.simulate.clone().unwrap_or_default();
    let opts = SimOptions {
        tau_end: args.tau_end.or(study.tau_end),
        step: args.step.or(study.step),
        initial: args.initial.or(study.initial).unwrap_or([0.0, 0.0]),
        settle_fraction: args
            .settle_fraction
            .or(study.settle_fraction)
            .unwrap_or(SimOptions::default().settle_fraction),
    };
    let sim = simulate(&case.params, &opts).map_err(|e| match e {
        strutt_sim::SimError::Diverged { .. } => CliError::Numerical(e.to_string()),
        strutt_sim::SimError::Invalid { field, .. } => {
            // Name the key as the user wrote it: the flag, or the case's [simulate] key.
            let by_flag = match field {
                "step" => args.step.is_some(),
                "tau_end" => args.tau_end.is_some(),
                "settle_fraction" => args.settle_fraction.is_some(),
                f if f.starts_with("initial") => args.initial.is_some(),
                _ => true,
            };
            let m = e.to_string();
            CliError::Input(if by_flag {
                crate::common::flag_message(&m)
            } else {
                m.replace(&format!("`{field}`"), &format!("`simulate.{field}`"))
            })
        }
        strutt_sim::SimError::TooMuchWork { .. } => {
            let m = e.to_string();
            CliError::Input(if args.case.omega.is_some() || args.case.case.is_none() {
                crate::common::flag_message(&m)
            } else {
                m.replace("`omega`", "`model.omega`")
            })
        }
        _ => CliError::Input(e.to_string()),
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "simulate"));
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), &case.params);
    // The last period of the history (the window of the steady statistics).
    let h = &sim.history;
    let n = h.x.len();
    let last = n.saturating_sub(h.steps_per_period.max(1))..n;
    let force = strutt_model::ForceStats::from_samples(
        &case.params,
        last.clone()
            .map(|i| (case.params.omega * h.tau[i], h.x[i], h.v[i])),
    );
    // No contact at all over the recorded period (only possible with backlash).
    let no_contact = force
        .as_ref()
        .is_some_and(|f| f.separation_fraction >= 1.0 && f.max == 0.0);
    let physical = scales.zip(force).map(|(sc, f)| {
        sc.point(
            case.params.omega,
            sim.metrics.steady.min,
            sim.metrics.steady.max,
            &f,
        )
    });
    let summary = Summary {
        physical,
        provenance: Provenance::of(&case, &args.case),
        options: &sim.options,
        metrics: &sim.metrics,
        work: &sim.work,
        step: sim.history.step,
        steps_per_period: sim.history.steps_per_period,
    };
    // Every number finite before anything is written (exit 3 naming the quantity).
    crate::common::ensure_finite(&summary)?;
    // Everything computed; now write (each file atomically).
    let mut csv = String::with_capacity(sim.history.x.len() * 60);
    match &scales {
        None => csv.push_str("tau,x,v\n"),
        Some(_) => csv.push_str("tau,x,v,t_s,dte_um,mesh_force_n\n"),
    }
    for ((t, x), v) in sim
        .history
        .tau
        .iter()
        .zip(&sim.history.x)
        .zip(&sim.history.v)
    {
        match &scales {
            None => {
                let _ = writeln!(csv, "{t},{x},{v}");
            }
            Some(sc) => {
                let f = strutt_model::view::mesh_force(&case.params, case.params.omega * t, *x, *v);
                let _ = writeln!(
                    csv,
                    "{t},{x},{v},{},{},{}",
                    t / sc.omega_n,
                    sc.micrometres(*x),
                    sc.newtons(f)
                );
            }
        }
    }
    let charts = if args.no_plots {
        vec![]
    } else {
        strutt_report::figures::simulate::simulation_charts(&sim, &case.name)
    };
    write_atomic(&out.join("history.csv"), csv.as_bytes())?;
    write_atomic(
        &out.join("simulation.json"),
        to_json(&Full {
            summary: &summary,
            history: &sim.history,
        })?
        .as_bytes(),
    )?;
    for (stem, chart) in &charts {
        let (w, h) = chart.default_size();
        strutt_plot::save(chart, &out.join(stem), w, h)
            .map_err(|e| CliError::Io(format!("chart {stem}: {e}")))?;
    }
    if no_contact {
        eprintln!(
            "warning: the teeth never touch in the recorded period (separated 100 %, mesh force 0): the mesh transmits no load and the steady statistics describe free flight across the backlash b̄ = {} — not a meshing state (the mean-force identity does not hold without contact). Check the backlash (case units) and the mean force.",
            strutt_model::view::sig4(case.params.backlash)
        );
    }
    if args.json {
        print!("{}", to_json(&summary)?);
        return Ok(0);
    }
    let m = &sim.metrics;
    println!(
        "case: {}   ζ = {}  Ω = {}  κ₁ = {}  F̄ = {}  b̄ = {}",
        case.name,
        strutt_model::view::sig4(case.params.zeta),
        strutt_model::view::sig4(case.params.omega),
        strutt_model::view::sig4(case.params.stiffness.kappa1()),
        strutt_model::view::sig4(case.params.fbar),
        strutt_model::view::sig4(case.params.backlash)
    );
    println!(
        "RK4: step {:.6} ({} per period T = {:.4}), τ_end = {:.2}, {} steps, {} kink crossings",
        sim.history.step,
        sim.history.steps_per_period,
        case.params.period(),
        sim.options.tau_end.unwrap_or(0.0),
        sim.work.steps,
        sim.work.crossings
    );
    match m.settling_time {
        Some(t) => println!("settling time  τ_s = {t:.3}   ({})", m.settle_definition),
        None => println!(
            "settling time  not settled within τ_end (last two periods differ by {:.3e} of the peak-to-peak); raise --tau-end",
            m.periodicity_residual
        ),
    }
    let s = &m.steady;
    println!(
        "steady state   mean {:.6}  min {:.6}  max {:.6}  peak-to-peak {:.6}  RMS about mean {:.6}",
        s.mean, s.min, s.max, s.peak_to_peak, s.rms
    );
    let hs: Vec<String> = m
        .harmonics
        .iter()
        .skip(1)
        .take(4)
        .map(|h| format!("A{} = {:.4e}", h.order, h.amplitude))
        .collect();
    println!("harmonics      {}", hs.join("  "));
    println!(
        "start-up       overshoot {:.6} above the steady max ({:.2} × peak-to-peak)",
        m.overshoot, m.overshoot_ratio
    );
    println!(
        "check          mean-force identity ⟨k f(x)⟩ = F̄: relative residual {:.2e}",
        m.mean_force_residual
    );
    if let (Some(ph), Some(sc)) = (&physical, &scales) {
        let dte = crate::common::DteParts::new(sc, &case.params, sim.metrics.steady.mean);
        print!("{}", crate::common::physical_table(ph, &dte));
    }
    println!("wrote {}", out.display());
    Ok(0)
}
