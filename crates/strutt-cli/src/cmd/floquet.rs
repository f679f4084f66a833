//! `strutt floquet`: Floquet multipliers, verdict and margin at one operating point.
use crate::common::{CaseArgs, CliError, Provenance, to_json};
use serde::Serialize;
use strutt_floquet::{
    FloquetError, FloquetOptions, FloquetResult, Instability, Method, Verdict, analyze,
    boundary_functions,
};

/// The teaching part of `strutt floquet --help`.
const GUIDE: &str = "\
What it computes:
  The free vibration of the mesh, x'' + 2ζx' + k(Ωτ)x = 0 (forcing and backlash ignored),
  is periodic-coefficient with period T = 2π/Ω. Its monodromy Φ(T) maps the state (x, x')
  at τ = 0 to the state one mesh period later. The eigenvalues μ of Φ are the Floquet
  multipliers: each period a free-vibration component is multiplied by μ. The exponents
  λ = ln μ / T are the equivalent growth rates (Re λ < 0: decay) and frequencies (Im λ).

Stability criterion:
  Stable iff every |μ| < 1, i.e. the spectral radius ρ = max|μ| < 1 (margin 1 − ρ > 0).
  For this one-degree-of-freedom mesh det Φ = e^{−2ζT} exactly (Liouville), so
      stable  ⇔  |tr Φ| < 1 + det Φ,
  and stability is lost only through μ = −1 (flip: period-2T parametric resonance, odd
  tongues near Ω = 2, 2/3, …) or μ = +1 (divergence: period-T resonance, even tongues near
  Ω = 1, 1/2, …). Tongue n sits near Ω ≈ 2/n.

Verdict with evidence:
  ρ carries an error estimate δρ built from the tolerance (the integrator's own accuracy
  target) and the Liouville residual (its measured error): for the 2×2 monodromy, tr Φ and
  det Φ are perturbed by their possible error and ρ bounded over that box (|μ|² = det Φ for
  a complex pair; near a double multiplier ρ is √error-sensitive). The verdict is
      stable    ρ + δρ < 1        unstable   ρ − δρ > 1
      marginal  |ρ − 1| ≤ δρ      (e.g. ζ = 0: |μ| = 1, neutrally stable)
  A result whose Liouville residual exceeds its tolerance is not a verdict: exit 3.
  Forced --steps coarser than ω·h = 0.5 (rk4) or 8 (high-order), ω the largest natural or
  excitation frequency, are refused naming the smallest sensible count; an Ω whose period
  needs more than 1e9 steps is refused (exit 2).

Accuracy:
  The Liouville residual |det Φ / e^{−2ζT} − 1| is an independent accuracy estimate (with
  the half-period symmetry it is measured on the integrated half period).

Output and exit codes:
  --json prints one object: the Floquet result (multipliers, exponents, spectral_radius,
  margin, monodromy, trace, det, liouville_residual, verdict, instability, period, steps,
  options) with the provenance flattened in (tool, version, case, case_file, params,
  conversion) and nearest_tongue; spectral_radius_error is δρ, det_condition the rounding
  amplification of the residual. Exit 0 for every verdict (this is an analysis, not a
  check); 2 on bad input; 3 on numerical failure (inaccurate or non-finite result).

Whole drive ([drive] case: two pinions on one bull gear):
  The monodromy of the 3-DOF drive x'' + Ĉx' + K̂(τ)x = 0 (x = M^{1/2}q, τ = ω_n t, ω_n of
  mesh A alone) over one mesh period, in the contact state the statics give (said in every
  output). Speed from --rpm (pinion rpm), --omega, or [drive] pinion_speed_rpm; --kappa sets
  κ of cosine meshes; --mesh-phase γ in [0, 1) replaces the case's. Multipliers by
  eigenvalues of the 6×6 monodromy, sorted by modulus; instability flip (μ → −1),
  divergence (μ → +1) or neimark_sacker (complex pair), and `tongue`: the primary (2ω_i/n)
  or sum ((ω_i + ω_j)/n) resonance of the matching kind nearest to Ω. Liouville residual
  |det Φ / exp(−T tr(M⁻¹C)) − 1| (liouville_basis says where it was measured). JSON adds
  `modes` (every mode: Hz, shape, mesh deflections), `rpm`, `omega`, `mesh_phase`,
  `mesh_hz`, `statics`, `contact_state`. Exit 3 if the Liouville check fails
  (residual > 1e3 × tolerance).

Examples:
  strutt floquet --zeta 0.05 --kappa 0.3 --omega 1.95
  strutt floquet reports/cases/dual_pinion.toml --rpm 4300 --mesh-phase 0.5 --json
  strutt floquet reports/cases/baseline.toml --json
  strutt floquet --zeta 0.01 --kappa 0.2 --omega 1.0 --method rk4 --tolerance 1e-8";

/// Integration method (command-line spelling).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum CliMethod {
    /// Damping shift to the Hill equation, half-period symmetry, Taylor series (default).
    HighOrder,
    /// Classic fixed-step RK4 on the damped equation (the article's method).
    Rk4,
}

/// Floquet multipliers, verdict and stability margin of the zero-backlash mesh at one
/// operating point.
#[derive(Debug, clap::Args)]
#[command(after_long_help = GUIDE)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Integration method.
    #[arg(long, value_enum, default_value_t = CliMethod::HighOrder)]
    method: CliMethod,
    /// Accuracy target of the multipliers, relative to the spectral radius, in [1e-14, 1e-2]
    /// (default: the case's [floquet] tolerance, else 1e-10).
    #[arg(long)]
    tolerance: Option<f64>,
    /// Force the number of integration steps instead of choosing it from the tolerance.
    #[arg(long)]
    steps: Option<usize>,
    /// Mesh phase γ in [0, 1) of a [drive] case (mesh B lags mesh A by γ mesh cycles);
    /// default the case's.
    #[arg(long)]
    mesh_phase: Option<f64>,
}

/// The `--json` object: provenance and result flattened into one object.
#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    #[serde(flatten)]
    result: &'a FloquetResult,
    /// Nearest tongue order n = round(2/Ω) (tongue n sits near Ω ≈ 2/n).
    nearest_tongue: u64,
    /// The operating speed in the designer's units (with gear data).
    #[serde(skip_serializing_if = "Option::is_none")]
    speed: Option<Speed>,
}

/// Pinion speed and mesh frequency at the analysed Ω.
#[derive(Serialize)]
struct Speed {
    rpm: f64,
    mesh_hz: f64,
}

fn map_err(e: FloquetError) -> CliError {
    match e {
        FloquetError::NonFinite { .. }
        | FloquetError::Eigen { .. }
        | FloquetError::Inaccurate { .. } => CliError::Numerical(e.to_string()),
        _ => CliError::Input(crate::common::flag_message(&e.to_string())),
    }
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if crate::cmd::train::is_train_case(args.case.case.as_deref()) {
        let opts = opts_of(&args, None)?;
        return crate::cmd::floquet_train::run(&args.case, args.json, opts, args.mesh_phase);
    }
    if args.mesh_phase.is_some() {
        return Err(CliError::Input(
            "`--mesh-phase` needs a gear train with two meshes or more ([drive] or [train])".into(),
        ));
    }
    // `--rpm` is applied (and checked) by `resolve`, with every other flag.
    let case = args.case.resolve()?;
    let speed = case.conversion.as_ref().map(|c| Speed {
        rpm: c.rpm_from_omega(case.params.omega),
        mesh_hz: c.mesh_hz(case.params.omega),
    });
    let opts = opts_of(&args, case.file.floquet.as_ref().and_then(|f| f.tolerance))?;
    let result = analyze(&case.params, &opts).map_err(map_err)?;
    let nearest_tongue = nearest_tongue(case.params.omega);
    if args.json {
        let out = Output {
            provenance: Provenance::of(&case, &args.case),
            result: &result,
            nearest_tongue,
            speed,
        };
        print!("{}", to_json(&out)?);
    } else {
        print!("{}", text(&case, &result, nearest_tongue));
    }
    Ok(0)
}

/// Options from the flags (tolerance: flag, else the case's, else the default).
fn opts_of(args: &Args, case_tolerance: Option<f64>) -> Result<FloquetOptions, CliError> {
    let tolerance = args
        .tolerance
        .or(case_tolerance)
        .unwrap_or(strutt_floquet::DEFAULT_TOLERANCE);
    let opts = FloquetOptions {
        method: match args.method {
            CliMethod::HighOrder => Method::HighOrder,
            CliMethod::Rk4 => Method::Rk4,
        },
        tolerance,
        steps: args.steps,
        ..FloquetOptions::default()
    };
    opts.validate().map_err(map_err)?;
    Ok(opts)
}

fn nearest_tongue(omega: f64) -> u64 {
    ((2.0 / omega).round() as u64).max(1)
}

fn instability_words(r: &FloquetResult) -> &'static str {
    match (r.verdict, r.instability) {
        (Verdict::Stable, _) => "stable: every free-vibration component decays (ρ + δρ < 1)",
        (Verdict::Marginal, _) => {
            "MARGINAL: ρ is within its error estimate of 1 (|ρ − 1| ≤ δρ) — neutrally stable \
             (e.g. undamped: free vibration neither decays nor grows), no margin either way"
        }
        (_, Some(Instability::Flip)) => {
            "UNSTABLE, flip: a multiplier passed through −1 — period-2T parametric resonance \
             (growing response at half the mesh frequency, odd tongue)"
        }
        (_, Some(Instability::Divergence)) => {
            "UNSTABLE, divergence: a multiplier passed through +1 — period-T parametric \
             resonance (growing response at the mesh frequency, even tongue)"
        }
        (_, Some(Instability::ComplexPair)) => {
            "UNSTABLE: a complex pair of multipliers left the unit circle"
        }
        (_, None) => "UNSTABLE",
    }
}

fn text(case: &strutt_model::Case, r: &FloquetResult, n: u64) -> String {
    use std::fmt::Write;
    let p = &case.params;
    let mut s = String::new();
    let _ = writeln!(s, "case: {}", case.name);
    let _ = writeln!(
        s,
        "ζ = {}, stiffness {}, Ω = {}, T = 2π/Ω = {:.6}",
        p.zeta,
        p.stiffness,
        strutt_model::view::sig(p.omega, 7),
        r.period
    );
    if let Some(c) = case.conversion.as_ref() {
        use strutt_model::view::sig4;
        let _ = writeln!(
            s,
            "speed: {} rpm pinion, mesh frequency {} Hz (natural frequency {} Hz)",
            sig4(c.rpm_from_omega(p.omega)),
            sig4(c.mesh_hz(p.omega)),
            sig4(c.omega_n / (2.0 * std::f64::consts::PI))
        );
    }
    let _ = writeln!(
        s,
        "method {}, tolerance {:e}, {} steps",
        crate::common::name_of(&r.options.method),
        r.options.tolerance,
        r.steps
    );
    let _ = writeln!(
        s,
        "Floquet multipliers μ (per period T), exponents λ = ln μ / T:"
    );
    for (m, e) in r.multipliers.iter().zip(&r.exponents) {
        let _ = writeln!(
            s,
            "  μ = {:>+.12e} {:>+.12e}i   |μ| = {:.12e}   λ = {:+.6e} {:+.6e}i",
            m.re,
            m.im,
            m.norm(),
            e.re,
            e.im
        );
    }
    let _ = writeln!(
        s,
        "spectral radius ρ = {:.12e} ± {:.1e} (error estimate δρ)",
        r.spectral_radius, r.spectral_radius_error
    );
    let _ = writeln!(s, "margin 1 − ρ     = {:+.6e}", r.margin);
    let (gp, gm) = boundary_functions(r.trace, r.det);
    let _ = writeln!(
        s,
        "tr Φ = {:+.12e}, det Φ = {:.12e}  (stable ⇔ |tr Φ| < 1 + det Φ; g₊ = {:+.3e}, g₋ = {:+.3e})",
        r.trace, r.det, gp, gm
    );
    let _ = writeln!(
        s,
        "Liouville residual |det Φ / e^(−2ζT) − 1| = {:.2e}",
        r.liouville_residual
    );
    let _ = writeln!(
        s,
        "nearest tongue n = {n} (centre Ω ≈ 2/n = {:.4}; {})",
        2.0 / n as f64,
        if n % 2 == 1 {
            "odd: flip, μ = −1"
        } else {
            "even: divergence, μ = +1"
        }
    );
    let _ = writeln!(s, "verdict: {}", instability_words(r));
    s
}
