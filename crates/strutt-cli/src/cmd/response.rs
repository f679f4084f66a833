//! `strutt response`: the periodic steady state at one operating point by harmonic balance.
use crate::common::{CaseArgs, CliError, Provenance, to_json};
use serde::Serialize;
use strutt_hb::{Harmonics, PeriodicResponse, ResponseOptions, periodic_response};

/// Long help of `strutt response` (shown by `--help`, after the options).
const LONG_HELP: &str = "\
Solves x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η_n n²Ω² sin(nΩτ + ψ_n) for the periodic orbit.
The solver is chosen from the stiffness shape, exactly as in `strutt frc`:
  rectangular or constant stiffness: shooting on the exact piecewise flow (closed-form
    matrix exponentials between the stiffness and contact switches, contact switches
    located by root finding), exact monodromy; nothing is truncated, --harmonics is unused
    (32 harmonics of the exact orbit are reported); the extremes of x, x' and the mesh force
    are located on each closed-form segment (its ends, each side of every switch, and the
    zeros of x', x'' resp. F' by root finding), so the free ringing after each stiffness
    jump is caught at any speed;
  cosine (κ > 0) or Fourier stiffness: harmonic balance,
    x(τ) = a₀ + Σ_{k≤H} (a_k cos kΩτ + b_k sin kΩτ).
Newton starts from the orbit with the teeth in contact all period (the exact flow, if that
fails, runs the period map forward until the state settles and restarts Newton there).
Truncation (harmonic balance only), the same rule as `strutt frc`: H = --harmonics or
[frc].harmonics if given; otherwise H grows ×1.5 (from 10 with backlash, 3 without) until the
estimated relative truncation error is below 1e-4 with backlash, 1e-12 without, up to
H = 120. If the cap is reached first, the result is still printed with its estimate, a
warning names --harmonics, and the exit code is 3. With backlash, the dead-zone force is integrated exactly
between the located switching times x = ±b. Prints mean, min, max, peak-to-peak, the
extremes of x' = dx/dτ, RMS about the mean, harmonic amplitudes, contact state (no impact / single-sided impact =
tooth separation / double-sided impact = back-side contact) with the separated fraction
of the period, and the Floquet multipliers and verdict of the orbit, plus two checks:
the mean-force identity ⟨k f(x)⟩ = F̄ and the Liouville residual of the monodromy.

Between the folds of a backlash curve several orbits coexist at one Ω; this command
returns the one reached from the full-contact orbit — run `strutt frc` to see them all.

Whole drive ([drive] case): the periodic forced response of the three-inertia drive in the
contact state its statics give (both meshes when the pre-load holds the load; when mesh B
is open at rest it carries no stiffness, damping or STE, and every output says so), solved exactly over one mesh period (y₀ = (I − Φ)⁻¹ y_p(T), Φ and
y_p by classic RK4 at h·ω_max = 0.05): F_A(t), F_B(t) (N) min/mean/max against their static
values, the dynamic factor K_v = max F / static F of the loaded mesh (A; B when a reversed
load opens A at rest), the bull-gear position error φ_G
(arcsec, including the static windup) and its peak-to-peak, whether both meshes stay closed,
and the pre-load this speed needs (see `strutt preload`). Speed from --rpm (pinion rpm),
--omega or [drive] pinion_speed_rpm; --kappa sets κ of cosine meshes. --json adds the orbit
sampled at --samples times [t, F_A, F_B, u_A, u_B, φ_G]. When a mesh opens in the linear
solution, the nonlinear periodic orbit (one-sided contact, backlash 2b) is found by shooting
(Newton on the period map from the linear orbit after 0.3 s of running) with its separations,
back-flank impacts and stability ρ. For cosine/fourier meshes the mesh-force extremes are
cross-checked by harmonic balance. The stability of the linear orbit (the drive's Floquet
multipliers, ρ ± δρ, type and tongue) is printed; where it is unstable a WARNING says the
drive does not follow it. The headline values (`headline` in JSON) are the valid ones: the
linear orbit while its meshes stay closed, the nonlinear orbit when contact is lost; the
linear ones are then labelled \"linear (contact assumed)\". Exit 3 if a check fails (orbit closure > 1e-6, HB
difference > 1e-6 of F_pre, shooting not converged).

Examples:
  strutt response reports/cases/dual_pinion.toml --rpm 60 --json
  strutt response --zeta 0.05 --kappa 0.2 --omega 0.75 --fbar 0.1 --eta 0.05 --backlash 1
  strutt response reports/cases/baseline.toml --json";

/// Periodic steady-state response at one operating point (harmonic balance, Newton).
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// Number of harmonics H of harmonic balance (smooth stiffness shapes only; default:
    /// [frc].harmonics of the case, else automatic: grown until the estimated relative
    /// truncation error is below 1e-12 without backlash, 1e-4 with backlash, up to 120).
    #[arg(long, value_name = "H")]
    harmonics: Option<usize>,
    /// Samples of the orbit over one period in the JSON output.
    #[arg(long, default_value_t = 128, value_name = "N")]
    samples: usize,
    /// Print JSON (parameters, options, response and sampled orbit) instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    options: &'a ResponseOptions,
    response: &'a PeriodicResponse,
    /// Orbit samples [τ, x, x'] over one period.
    orbit: Vec<[f64; 3]>,
    /// The response in physical units (case with gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    physical: Option<strutt_model::PhysicalPoint>,
    /// The mean-force check: |⟨k f(x)⟩ − F̄| relative to max(|F̄|, |F|) against its tolerance
    /// (exit 1 when it fails).
    mean_force_check: MeanForceCheck,
}

#[derive(Serialize)]
struct MeanForceCheck {
    relative_residual: f64,
    tolerance: f64,
    passed: bool,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if args.samples == 0 || args.samples > 100_000 {
        return Err(CliError::Input(format!(
            "invalid `--samples` = {}: must be in [1, 100000]",
            args.samples
        )));
    }
    if crate::cmd::train::has_train_table(args.case.case.as_deref()) {
        if args.harmonics.is_some() {
            return Err(CliError::Input(
                "`--harmonics` applies to a single-mesh case; a [train] case chooses its method (exact flow or converged harmonic balance)".into(),
            ));
        }
        return crate::cmd::response_train::run(&args.case, args.json);
    }
    if let Some(dc) = crate::cmd::drive::load(&args.case)? {
        if args.harmonics.is_some() {
            return Err(CliError::Input(
                "`--harmonics` applies to a single-mesh case; a [drive] case is solved exactly in the time domain".into(),
            ));
        }
        return crate::cmd::response_drive::run(dc, &args.case, args.samples, args.json);
    }
    let case = args.case.resolve()?;
    let fixed = args
        .harmonics
        .or(case.file.frc.as_ref().and_then(|f| f.harmonics));
    let opts = ResponseOptions {
        harmonics: fixed.map(Harmonics::Fixed),
        ..Default::default()
    };
    if let Some(h) = opts.harmonics {
        h.validate()
            .map_err(|e| CliError::Input(e.to_string().replace("`harmonics`", "`--harmonics`")))?;
    }
    let r = periodic_response(&case.params, &opts).map_err(|e| match e {
        strutt_hb::HbError::InvalidOption { .. } | strutt_hb::HbError::Params(_) => {
            CliError::Input(e.to_string())
        }
        _ => CliError::Numerical(e.to_string()),
    })?;
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), &case.params);
    let physical = scales.map(|sc| sc.point(r.omega, r.min, r.max, &r.force));
    // The orbit: exact samples of the closed-form flow, or the HB Fourier series.
    let orbit = match (r.method, r.initial_state) {
        (strutt_hb::SolverMethod::PiecewiseExact, Some(y0)) => {
            strutt_hb::PiecewiseMesh::new(&case.params)
                .and_then(|m| m.samples(r.omega, y0, args.samples))
                .map_err(|e| CliError::Numerical(e.to_string()))?
        }
        _ => r.orbit(args.samples),
    };
    if args.json {
        let out = Output {
            provenance: Provenance::of(&case, &args.case),
            options: &opts,
            response: &r,
            orbit,
            physical,
            mean_force_check: {
                let rel = relative_mean_force(&case.params, &r);
                MeanForceCheck {
                    relative_residual: rel,
                    tolerance: MEAN_FORCE_TOLERANCE,
                    passed: rel <= MEAN_FORCE_TOLERANCE,
                }
            },
        };
        print!("{}", to_json(&out)?);
    } else {
        print!("{}", table(&case.name, &case.params, &r));
        if let (Some(ph), Some(sc)) = (&physical, &scales) {
            let dte = crate::common::DteParts::new(sc, &case.params, r.mean);
            print!("{}", crate::common::physical_table(ph, &dte));
        }
    }
    let mean_exit = mean_force_exit(&case.params, &r);
    Ok(truncation_exit(&opts, &case.params, r.truncation_error).max(mean_exit))
}

/// Largest mean-force residual |⟨k f(x)⟩ − F̄| accepted, relative to the force scale
/// max(|F̄|, |k f(x)| over the orbit): Newton converges the mean balance to ≈ 1e-12 of that
/// scale and ⟨k f(x)⟩ is an independent Gauss–Legendre quadrature, so 1e-6 is failed only by
/// an orbit that does not satisfy its own mean balance (a broken solve, or a force scale
/// beyond the rounding of its parts).
pub(crate) const MEAN_FORCE_TOLERANCE: f64 = 1e-6;

/// The mean-force scale of an orbit: max(|F̄|, |min F|, |max F|) (F = k f(x), dimensionless).
pub(crate) fn mean_force_scale(params: &strutt_model::Params, r: &PeriodicResponse) -> f64 {
    params
        .fbar
        .abs()
        .max(r.force.min.abs())
        .max(r.force.max.abs())
}

/// Exit code of the mean-force check: 1 (a check failed) with an error line when the
/// residual, relative to [`mean_force_scale`], is above [`MEAN_FORCE_TOLERANCE`]; else 0.
fn mean_force_exit(params: &strutt_model::Params, r: &PeriodicResponse) -> u8 {
    let rel = relative_mean_force(params, r);
    if rel > MEAN_FORCE_TOLERANCE || rel.is_nan() {
        eprintln!(
            "error: check failed: the orbit does not satisfy its mean-force balance: |⟨k f(x)⟩ − F̄| = {} is {} of the force scale {} (allowed {MEAN_FORCE_TOLERANCE:.0e})",
            strutt_model::view::sig4(r.mean_force_residual),
            strutt_model::view::sig4(rel),
            strutt_model::view::sig4(mean_force_scale(params, r)),
        );
        1
    } else {
        0
    }
}

/// |⟨k f(x)⟩ − F̄| / [`mean_force_scale`] (0 for a zero scale and residual).
pub(crate) fn relative_mean_force(params: &strutt_model::Params, r: &PeriodicResponse) -> f64 {
    let scale = mean_force_scale(params, r);
    if r.mean_force_residual == 0.0 {
        0.0
    } else {
        r.mean_force_residual / scale
    }
}

/// Exit code of the truncation check (shared with `strutt frc`): 3 with a warning when the
/// automatic H stopped at its cap above the tolerance, else 0.
pub(crate) fn truncation_exit(
    opts: &ResponseOptions,
    params: &strutt_model::Params,
    error: f64,
) -> u8 {
    let choice = opts
        .harmonics
        .unwrap_or_else(|| Harmonics::auto_for(params));
    match choice {
        Harmonics::Auto { tolerance, max, .. } if error > tolerance => {
            eprintln!(
                "warning: the estimated harmonic truncation error {error:.3e} is above the \
                 tolerance {tolerance:.1e} at the automatic cap H = {max}; give H with \
                 `--harmonics H` (case file: `[frc] harmonics = H`, up to 400)"
            );
            3
        }
        _ => 0,
    }
}

fn table(name: &str, p: &strutt_model::Params, r: &PeriodicResponse) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    use strutt_model::view::sig4;
    let method = match r.method {
        // The exact flow has no truncation: no harmonic count to state.
        strutt_hb::SolverMethod::PiecewiseExact => String::new(),
        strutt_hb::SolverMethod::HarmonicBalance => format!("   H = {}", r.harmonics),
    };
    let _ = writeln!(
        s,
        "case: {name}   Ω = {}   b = {}{method}",
        sig4(r.omega),
        sig4(p.backlash)
    );
    let _ = writeln!(
        s,
        "periodic response ({})",
        match r.method {
            strutt_hb::SolverMethod::PiecewiseExact => "exact piecewise flow, shooting",
            strutt_hb::SolverMethod::HarmonicBalance => "harmonic balance",
        }
    );
    let _ = writeln!(s, "  mean            {:>10}", sig4(r.mean));
    let _ = writeln!(s, "  min / max       {:>10} / {}", sig4(r.min), sig4(r.max));
    let _ = writeln!(
        s,
        "  peak-to-peak    {:>10}   (amplitude {})",
        sig4(r.peak_to_peak),
        sig4(r.amplitude)
    );
    let _ = writeln!(
        s,
        "  x' min / max    {:>10} / {}   (x' = dx/dτ)",
        sig4(r.velocity_min),
        sig4(r.velocity_max)
    );
    let _ = writeln!(s, "  RMS about mean  {:>10}", sig4(r.rms));
    let contact = match r.contact {
        strutt_hb::ContactState::NoImpact => "no impact (teeth always in contact)",
        strutt_hb::ContactState::SingleSided => "single-sided impact (tooth separation)",
        strutt_hb::ContactState::DoubleSided => "double-sided impact (back-side contact)",
    };
    let _ = writeln!(s, "  contact         {contact}");
    let _ = writeln!(
        s,
        "  separated       {} of the period   back contact {}",
        sig4(r.separated_fraction),
        sig4(r.back_contact_fraction)
    );
    let _ = writeln!(s, "  harmonics (amplitude, phase rad):");
    for h in r.harmonic_amplitudes.iter().take(8) {
        let _ = writeln!(
            s,
            "    {:>2}Ω  {:>12.4e}  {:>8.4}",
            h.order, h.amplitude, h.phase
        );
    }
    if r.harmonic_amplitudes.len() > 8 {
        let _ = writeln!(
            s,
            "    … {} more in --json",
            r.harmonic_amplitudes.len() - 8
        );
    }
    let st = &r.stability;
    let _ = writeln!(
        s,
        "stability (Floquet, linearised about the orbit): {}   ρ = {} (full precision in --json)",
        match st.verdict {
            strutt_floquet::Verdict::Stable => "STABLE",
            strutt_floquet::Verdict::Marginal =>
                "MARGINAL (ρ within its error estimate of 1: neutrally stable)",
            strutt_floquet::Verdict::Unstable => "UNSTABLE",
        },
        sig4(st.spectral_radius)
    );
    for m in &st.multipliers {
        let _ = writeln!(s, "  μ = {} {:+.3e}i", sig4(m.re), m.im);
    }
    if st.verdict == strutt_floquet::Verdict::Unstable {
        let _ = writeln!(
            s,
            "  instability: {}",
            st.instability
                .map_or_else(|| "none".into(), |i| crate::common::name_of(&i))
        );
    }
    let _ = writeln!(s, "checks");
    let rel = relative_mean_force(p, r);
    let _ = writeln!(
        s,
        "  |⟨k f(x)⟩ − F̄|          {:.2e}  ({:.2e} of the force scale; {} ≤ {MEAN_FORCE_TOLERANCE:.0e})",
        r.mean_force_residual,
        rel,
        if rel <= MEAN_FORCE_TOLERANCE {
            "passes"
        } else {
            "FAILS"
        }
    );
    let _ = writeln!(s, "  Liouville residual      {:.2e}", st.liouville_residual);
    match r.method {
        strutt_hb::SolverMethod::PiecewiseExact => {
            let _ = writeln!(s, "  truncation error        none (exact piecewise flow)");
        }
        strutt_hb::SolverMethod::HarmonicBalance => {
            let _ = writeln!(s, "  truncation error (rel.) {:.2e}", r.truncation_error);
        }
    }
    s
}
