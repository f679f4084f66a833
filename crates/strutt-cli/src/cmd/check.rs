//! `strutt check`: cross-check the Floquet, harmonic-balance and shooting solvers against
//! long RK4 runs; exit 1 if any comparison fails.
use crate::cmd::sweep::{ParamFlags, hb_overlay, subtitle};
use crate::common::{CliError, Provenance, default_out, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use strutt_report::figures::sweep::{AmplitudeMeasure, CurveOverlay, sweep_chart};
use strutt_sim::check::{CheckOptions, CheckReport, run_checks};

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let v: Vec<&str> = s.split(':').collect();
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{t}` is not a number"))
    };
    if v.len() != 2 {
        return Err(format!("`{s}`: expected MIN:MAX, e.g. 0.6:1.4"));
    }
    Ok((num(v[0])?, num(v[1])?))
}

/// A comma-separated list of numbers given as one value (a newtype, so that clap stores
/// one `OmegaList`, not a `Vec` of values: the derive would otherwise mismatch types).
#[derive(Debug, Clone, PartialEq)]
struct OmegaList(Vec<f64>);

fn parse_list(s: &str) -> Result<OmegaList, String> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{t}` is not a number"))
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(OmegaList)
}

/// Cross-check the solvers against each other and against long RK4 runs, with a stated
/// tolerance and a pass/fail per row:
///
/// (a) Floquet ρ and verdict vs the growth rate of the homogeneous equation measured by RK4
///     (slope of ln|y(jT)|, tolerance 2 % of max(|ln ρ|/T, 1/(PT))), at the case's Ω, Ω = 1
///     and Ω = 2 (or --floquet-omegas);
/// (b) the HB orbit vs the long-time RK4 orbit and vs the shooting orbit at the case's Ω
///     (or --orbit-omega): max |Δx| over a period / amplitude within max(1e-6, 10 × HB
///     truncation estimate);
/// (c) HB folds vs shooting folds (1e-3 Ω) vs the jumps of up/down sweeps (within one Ω step)
///     over --window (default: the case's speed range — [sweep] omega/rpm, [frc] range, [margin] range — else 0.6:1.4);
///     the shooting curve is continued where the HB curve loses contact, folds or grazes
///     (widened ×1.25, at least the top octave of the window), in Ω bands of ratio ≤ 2 with
///     their own RK4 steps; at the sweep speeds outside (teeth in contact: one orbit) shooting
///     solves each speed directly;
/// (d) every settled period-1 sweep state lies on a stable part of the HB (on a rectangular
///     stiffness: the exact flow, named so) and shooting curves, within a tolerance from each
///     curve's method, stated with its reason in check.json (branch_tolerances): 2 % of the
///     peak amplitude for shooting and the exact flow, plus 2 × the first-order truncation
///     estimate Σ_(k>H) (F̄|κ_k| + η_k k²Ω²)/|1 − k²Ω² + 2iζkΩ| for harmonic balance.
///
/// Writes DIR/check.json, DIR/check.md and DIR/check_frc.{svg,png}. Exit 0 if every row
/// passes, 1 if any fails, 2 on bad input, 3 if a solver could not run.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    params: ParamFlags,
    /// Ω of the case when no case file is given (and the default orbit point).
    #[arg(long)]
    omega: Option<f64>,
    /// The case's pinion speed in rpm (needs gear data); instead of --omega.
    #[arg(long, conflicts_with = "omega")]
    rpm: Option<f64>,
    /// Ω values of check (a), comma-separated.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    floquet_omegas: Option<OmegaList>,
    /// Ω of check (b).
    #[arg(long)]
    orbit_omega: Option<f64>,
    /// Ω window MIN:MAX of checks (c), (d).
    #[arg(long, value_parser = parse_window)]
    window: Option<(f64, f64)>,
    /// Sweep grid points over the window (default: the case's [sweep] omega n, else 57).
    #[arg(long)]
    points: Option<usize>,
    /// Skip the chart.
    #[arg(long)]
    no_plots: bool,
    /// Output directory (default reports/out/<case>/check).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    check: &'a CheckReport,
}

/// The table as Markdown (four significant figures; check.json keeps full precision).
pub fn markdown(r: &CheckReport) -> String {
    use strutt_model::view::sig4;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| check | value A | value B | difference | tolerance | result | note |\n|---|---:|---:|---:|---:|:---:|---|"
    );
    // A `|` inside a cell (|x|, |Δx|) is escaped as `\|`, which GitHub-flavoured Markdown
    // renders as the bar itself without ending the cell.
    let cell = |c: &str| c.replace('|', "\\|");
    for row in &r.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            cell(&row.name),
            cell(&row.value_a.render(sig4)),
            cell(&row.value_b.render(sig4)),
            sig4(row.difference),
            sig4(row.tolerance),
            if row.pass { "pass" } else { "**FAIL**" },
            cell(&row.note)
        );
    }
    let _ = writeln!(s, "\n{} passed, {} failed.", r.passed, r.failed);
    s
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let mut case_args = args.params.case_args(args.omega);
    case_args.rpm = args.rpm;
    let case = case_args.resolve()?;
    let mut opts = CheckOptions::from_case(&case);
    if let Some(w) = args.window {
        opts.window = Some(w);
    }
    opts.orbit_omega = args.orbit_omega;
    if let Some(w) = &args.floquet_omegas {
        opts.floquet_omegas = w.0.clone();
    }
    if let Some(n) = args.points {
        opts.sweep_points = n;
    }
    let pb = crate::common::progress(1, "cross-checking");
    let report = run_checks(&case.params, &opts).map_err(|e| match e {
        strutt_sim::check::CheckError::Invalid { .. } => {
            CliError::Input(crate::common::flag_message(&e.to_string()))
        }
        strutt_sim::check::CheckError::Solver { .. } => CliError::Numerical(e.to_string()),
    })?;
    pb.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "check"));
    let ca = args.params.case_args(None);
    let output = Output {
        provenance: Provenance::of(&case, &ca),
        check: &report,
    };
    write_atomic(&out.join("check.json"), to_json(&output)?.as_bytes())?;
    write_atomic(&out.join("check.md"), markdown(&report).as_bytes())?;
    if !args.no_plots
        && let (Some(sw), Some(hb), Some(sh)) = (&report.sweeps, &report.hb, &report.shooting)
    {
        let shoot = CurveOverlay {
            name: format!("shooting (RK4, ≤ {} steps/period)", sh.steps_per_period),
            points: sh
                .points
                .iter()
                .map(|o| (o.omega, o.amplitude, o.stable))
                .collect(),
            folds: vec![],
            color: 2,
        };
        let chart = sweep_chart(
            sw,
            &[hb_overlay(hb, false), shoot],
            AmplitudeMeasure::HalfPeakToPeak,
            &case.name,
            &subtitle(&case.params),
        );
        let (w, h) = chart.default_size();
        strutt_plot::save(&chart, &out.join("check_frc"), w, h)
            .map_err(|e| CliError::Io(format!("chart check_frc: {e}")))?;
    }
    let code = if report.all_pass { 0 } else { 1 };
    if args.json {
        print!("{}", to_json(&output)?);
        return Ok(code);
    }
    println!("case: {}   {}", case.name, subtitle(&case.params));
    println!(
        "{:<4} {:<62} {:>14} {:>14} {:>10} {:>10}",
        "", "check", "value A", "value B", "diff", "tol"
    );
    for r in &report.rows {
        println!(
            "{:<4} {:<62} {:>14} {:>14} {:>10.3e} {:>10.3e}",
            if r.pass { "ok" } else { "FAIL" },
            r.name,
            r.value_a.render(|x| format!("{x:.6e}")),
            r.value_b.render(|x| format!("{x:.6e}")),
            r.difference,
            r.tolerance
        );
    }
    println!(
        "{} passed, {} failed; wrote {}",
        report.passed,
        report.failed,
        out.display()
    );
    Ok(code)
}
