//! `strutt bifurcation`: Poincaré samples of x against Ω (or another parameter).
use crate::cmd::sweep::{ParamFlags, subtitle};
use crate::common::{CliError, Provenance, default_out, to_json, write_atomic};
use serde::Serialize;
use std::path::PathBuf;
use strutt_model::case::Axis;
use strutt_report::figures::bifurcation::bifurcation_chart;
use strutt_sim::bifurcation::{Bifurcation, BifurcationOptions, SweepParameter, bifurcation};

fn parse_parameter(s: &str) -> Result<SweepParameter, String> {
    match s {
        "omega" => Ok(SweepParameter::Omega),
        "kappa" => Ok(SweepParameter::Kappa),
        "fbar" => Ok(SweepParameter::Fbar),
        "eta" => Ok(SweepParameter::Eta),
        "zeta" => Ok(SweepParameter::Zeta),
        o => Err(format!("`{o}`: expected omega, kappa, fbar, eta or zeta")),
    }
}

/// Bifurcation diagram: the Poincaré samples x(jT) of the recorded steady state at every
/// value of the swept parameter (default Ω), for an upward sweep and a downward sweep (two
/// colours), each point starting from the previous end state.
///
/// The grid is split into --chunks contiguous chunks per direction (default 8), swept in
/// parallel (rayon), each with its own warm start (3 grid points before the chunk, from the
/// static equilibrium); the output is identical whatever the thread count. Per point:
/// transient up to --transient-periods (default 200; --fixed-transient: exactly that many),
/// then --record-periods samples (default 64). RK4 with 128 steps per natural period by
/// default (--steps-per-period overrides). Writes DIR/bifurcation.json and
/// DIR/bifurcation.{svg,png}.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    params: ParamFlags,
    /// Grid MIN:MAX:N of the swept parameter (default: the case's [sweep] omega, for Ω).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse)]
    omega: Option<Axis>,
    /// Pinion-speed grid MIN:MAX:N in rpm (needs gear data; Ω sweeps only); instead of --omega.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, conflicts_with = "omega")]
    rpm: Option<Axis>,
    /// Swept parameter: omega (default), kappa, fbar, eta, zeta. With another parameter,
    /// --omega gives its grid and --at-omega the fixed Ω.
    #[arg(long, value_parser = parse_parameter, default_value = "omega")]
    parameter: SweepParameter,
    /// Fixed Ω when sweeping another parameter (default: the case's Ω).
    #[arg(long)]
    at_omega: Option<f64>,
    /// Largest number of transient periods per point (default 200).
    #[arg(long)]
    transient_periods: Option<usize>,
    /// Discard exactly --transient-periods periods (no early exit).
    #[arg(long)]
    fixed_transient: bool,
    /// Recorded periods (Poincaré samples) per point (default 64, at most 1e5). The diagram
    /// is refused above 2e9 estimated RK4 steps or 5e7 stored samples.
    #[arg(long)]
    record_periods: Option<usize>,
    /// RK4 steps per excitation period.
    #[arg(long)]
    steps_per_period: Option<usize>,
    /// Contiguous chunks per direction swept in parallel (default 8).
    #[arg(long)]
    chunks: Option<usize>,
    /// Worker threads (default: all cores; more are capped to the cores); the output does
    /// not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Output directory (default reports/out/<case>/bifurcation).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print a summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// Default RK4 steps per natural period of a bifurcation diagram (RK4 phase error per
/// natural period ≈ (2π/128)⁴ · 2π/120 ≈ 3e-7: invisible in a diagram).
pub const BIFURCATION_STEPS_PER_NATURAL_PERIOD: f64 = 128.0;

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    bifurcation: &'a Bifurcation,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let is_omega = args.parameter == SweepParameter::Omega;
    let omega0 = if is_omega {
        args.omega.map(|a| a.min)
    } else {
        args.at_omega
    };
    let mut case = args.params.case_args(omega0).resolve_range()?;
    if let Some(w) = args.at_omega {
        if !(w.is_finite() && w > 0.0) {
            return Err(CliError::Input(format!(
                "invalid `--at-omega` = {w}: must be > 0"
            )));
        }
        case.params.omega = w;
        case.speed_given = true;
    }
    if !is_omega && !case.speed_given {
        return Err(CliError::Input(
            "a sweep of another parameter runs at the case's operating speed, which this case does not state: give `--at-omega` (or model.omega / gear.pinion_speed_rpm in the case)".into(),
        ));
    }
    if !is_omega && args.rpm.is_some() {
        return Err(CliError::Input(
            "`--rpm` gives the grid of an Ω sweep only (--parameter omega)".into(),
        ));
    }
    let axis = if is_omega {
        crate::cmd::sweep::resolve_axis(args.omega, args.rpm, &case, "`strutt bifurcation`")?
    } else {
        let a = args.omega.ok_or_else(|| {
            CliError::Input("missing `--omega MIN:MAX:N` (the grid of the swept parameter)".into())
        })?;
        a.validate("--omega")
            .map_err(|e| CliError::Input(e.to_string()))?;
        a
    };
    let study = case.file.sweep.clone().unwrap_or_default();
    let mut opts = BifurcationOptions::new(&case.params, axis);
    opts.parameter = args.parameter;
    opts.point.steps_per_natural_period = BIFURCATION_STEPS_PER_NATURAL_PERIOD;
    opts.point.steps_per_period = args.steps_per_period;
    opts.point.early_exit = !args.fixed_transient;
    if let Some(p) = args.transient_periods.or(study.transient_periods) {
        opts.point.transient_periods = p;
    }
    if let Some(r) = args.record_periods.or(study.record_periods) {
        opts.point.record_periods = r;
    }
    if let Some(c) = args.chunks {
        opts.chunks = c;
    }
    opts.validate()
        .map_err(|e| CliError::Input(crate::common::flag_message(&e.to_string())))?;
    if args.threads == Some(0) {
        return Err(CliError::Input(
            "invalid `--threads` = 0: must be ≥ 1".into(),
        ));
    }
    let compute = || bifurcation(&case.params, &opts);
    let pb = crate::common::progress(1, "bifurcation diagram");
    let res = match args.threads {
        Some(t) => rayon::ThreadPoolBuilder::new()
            .num_threads(t.min(strutt_map::available_threads()))
            .build()
            .map_err(|e| CliError::Io(format!("thread pool: {e}")))?
            .install(compute),
        None => compute(),
    }
    .map_err(|e| CliError::Input(crate::common::flag_message(&e.to_string())))?;
    pb.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "bifurcation"));
    let ca = args.params.case_args(None);
    let chart = (!args.no_plots).then(|| {
        let mut sub = subtitle(&case.params);
        if !is_omega {
            sub = format!("{sub}, Ω = {}", strutt_model::view::sig4(case.params.omega));
        }
        bifurcation_chart(&res, &case.name, &sub)
    });
    write_atomic(
        &out.join("bifurcation.json"),
        to_json(&Output {
            provenance: Provenance::of(&case, &ca),
            bifurcation: &res,
        })?
        .as_bytes(),
    )?;
    if let Some(c) = &chart {
        let (w, h) = c.default_size();
        strutt_plot::save(c, &out.join("bifurcation"), w, h)
            .map_err(|e| CliError::Io(format!("chart bifurcation: {e}")))?;
    }
    let count = |cols: &[strutt_sim::bifurcation::BifurcationColumn], k: Option<usize>| {
        cols.iter().filter(|c| c.period == k).count()
    };
    if args.json {
        #[derive(Serialize)]
        struct Summary<'a> {
            #[serde(flatten)]
            provenance: Provenance<'a>,
            points: usize,
            up_period1: usize,
            up_period2: usize,
            up_not_periodic: usize,
            down_period1: usize,
            down_period2: usize,
            down_not_periodic: usize,
            work: strutt_sim::simulate::WorkCounts,
        }
        print!(
            "{}",
            to_json(&Summary {
                provenance: Provenance::of(&case, &ca),
                points: axis.n,
                up_period1: count(&res.up.columns, Some(1)),
                up_period2: count(&res.up.columns, Some(2)),
                up_not_periodic: count(&res.up.columns, None),
                down_period1: count(&res.down.columns, Some(1)),
                down_period2: count(&res.down.columns, Some(2)),
                down_not_periodic: count(&res.down.columns, None),
                work: res.work,
            })?
        );
        return Ok(0);
    }
    println!(
        "case: {}   {}   {} = {}:{}:{}",
        case.name,
        subtitle(&case.params),
        args.parameter.symbol(),
        axis.min,
        axis.max,
        axis.n
    );
    println!("transient: {}", res.transient_criterion);
    for (dir, cols) in [("up", &res.up.columns), ("down", &res.down.columns)] {
        println!(
            "{dir:>4}: period 1 at {} points, period 2 at {}, other periods at {}, not periodic within the record at {}",
            count(cols, Some(1)),
            count(cols, Some(2)),
            cols.iter()
                .filter(|c| matches!(c.period, Some(k) if k > 2))
                .count(),
            count(cols, None)
        );
    }
    println!(
        "RK4: {} steps, {} kink crossings; wrote {}",
        res.work.steps,
        res.work.crossings,
        out.display()
    );
    Ok(0)
}
