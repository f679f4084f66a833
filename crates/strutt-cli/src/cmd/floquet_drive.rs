//! `strutt floquet` on a `[drive]` case: the whole drive's multipliers at one speed.
use crate::cmd::drive::{self, DriveProvenance};
use crate::cmd::floquet::map_floquet_err;
use crate::common::{CaseArgs, CliError, to_json};
use serde::Serialize;
use strutt_floquet::{DriveFloquetResult, DriveInstability, FloquetOptions, analyze_drive};
use strutt_model::DriveCase;
use strutt_model::drive::Mode;

/// The Liouville check: residual ≤ LIOUVILLE_FACTOR × tolerance.
pub const LIOUVILLE_FACTOR: f64 = 1e3;

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    rpm: f64,
    omega: f64,
    mesh_phase: f64,
    mesh_hz: f64,
    #[serde(flatten)]
    result: &'a DriveFloquetResult,
    modes: &'a [Mode],
}

/// Run on a drive case.
pub fn run(
    case: DriveCase,
    args: &CaseArgs,
    json: bool,
    opts: FloquetOptions,
    mesh_phase: Option<f64>,
) -> Result<u8, CliError> {
    drive::reject_single_mesh_flags(args)?;
    let mut model = case.model.clone();
    drive::apply_overrides(&mut model, args.kappa, mesh_phase)?;
    let (rpm, omega) = drive::speed(&case, args)?;
    let engaged = case.engaged();
    let modes = model.modes(engaged);
    let omegas: Vec<f64> = modes.iter().map(|m| m.omega).collect();
    let sys = model.system(omega, engaged);
    let result = analyze_drive(&sys, &omegas, &opts).map_err(map_floquet_err)?;
    check(&result)?;
    let mesh_hz = model.pinion_teeth as f64 * rpm / 60.0;
    if json {
        let out = Output {
            provenance: DriveProvenance::of(&case, &model, args),
            rpm,
            omega,
            mesh_phase: model.mesh_phase,
            mesh_hz,
            result: &result,
            modes: &modes,
        };
        print!("{}", to_json(&out)?);
    } else {
        print!("{}", text(&case, &model, rpm, omega, &result, &modes));
    }
    Ok(0)
}

/// The run's own checks: finite output and the Liouville identity.
pub fn check(r: &DriveFloquetResult) -> Result<(), CliError> {
    let finite = r.multipliers.iter().all(|v| v.is_finite())
        && r.spectral_radius.is_finite()
        && r.liouville_residual.is_finite();
    if !finite {
        return Err(CliError::Numerical(
            "non-finite multipliers or Liouville residual".into(),
        ));
    }
    let limit = LIOUVILLE_FACTOR * r.options.tolerance;
    if r.liouville_residual > limit {
        return Err(CliError::Numerical(format!(
            "Liouville check failed: |det Φ / exp(−T tr(M⁻¹C)) − 1| = {:.3e} > {limit:.1e} (1e3 × tolerance)",
            r.liouville_residual
        )));
    }
    Ok(())
}

fn text(
    case: &DriveCase,
    model: &strutt_model::DriveModel,
    rpm: f64,
    omega: f64,
    r: &DriveFloquetResult,
    modes: &[Mode],
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    use strutt_model::view::sig4;
    let _ = writeln!(s, "case: {} (whole drive)", case.name);
    let _ = writeln!(s, "{}", case.statics.describe());
    let _ = writeln!(
        s,
        "pinion {} rpm, mesh frequency {} Hz, Ω = {}, mesh phase γ = {}, mesh period T = {} (non-dimensional)",
        sig4(rpm),
        sig4(model.pinion_teeth as f64 * rpm / 60.0),
        sig4(omega),
        model.mesh_phase,
        sig4(r.period)
    );
    s.push_str("modes at mean stiffness:\n");
    s.push_str(&drive::modes_text(modes));
    let _ = writeln!(
        s,
        "method: {}, tolerance {:e}, {} steps",
        match r.options.method {
            strutt_floquet::Method::HighOrder => "high-order (Taylor series / exact pieces)",
            strutt_floquet::Method::Rk4 => "classic RK4",
        },
        r.options.tolerance,
        r.steps
    );
    let _ = writeln!(
        s,
        "Floquet multipliers μ (per mesh period; full precision in --json):"
    );
    for m in &r.multipliers {
        let _ = writeln!(
            s,
            "  μ = {:>10} {:>11}i   |μ| = {}",
            sig4(m.re),
            format!("{}{}", if m.im < 0.0 { "-" } else { "+" }, sig4(m.im.abs())),
            sig4(m.norm())
        );
    }
    let _ = writeln!(
        s,
        "spectral radius ρ = {}   margin 1 − ρ = {}",
        sig4(r.spectral_radius),
        sig4(r.margin)
    );
    let _ = writeln!(
        s,
        "Liouville residual |det Φ / exp(−T tr(M⁻¹C)) − 1| = {} (det Φ from {})",
        sig4(r.liouville_residual),
        match r.liouville_basis {
            strutt_floquet::drive::LiouvilleBasis::Period => "the multipliers",
            strutt_floquet::drive::LiouvilleBasis::Steps => "the step propagators",
        }
    );
    let verdict = match (r.verdict, r.instability) {
        (strutt_floquet::Verdict::Marginal, _) => {
            "marginal: ρ = 1 within its error estimate (on a stability boundary)".to_string()
        }
        (_, None) => "stable: every free-vibration component decays".to_string(),
        (_, Some(DriveInstability::Flip)) => "UNSTABLE, flip: a real multiplier passed −1 (odd primary tongue, period-2T growth)".into(),
        (_, Some(DriveInstability::Divergence)) => "UNSTABLE, divergence: a real multiplier passed +1 (even primary tongue, period-T growth)".into(),
        (_, Some(DriveInstability::NeimarkSacker)) => "UNSTABLE, Neimark–Sacker: a complex pair left the unit circle (combination tongue, quasi-periodic growth)".into(),
    };
    let _ = writeln!(s, "verdict: {verdict}");
    if let Some(t) = &r.tongue {
        let names: Vec<String> = t
            .modes
            .iter()
            .map(|&i| {
                format!(
                    "{i} ({}, {} Hz)",
                    modes[i].label,
                    sig4(modes[i].frequency_hz)
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "tongue: {} n = {} of mode(s) {} (centre Ω = {}, {} rpm)",
            match t.kind {
                strutt_floquet::drive::TongueKind::Primary => "primary",
                strutt_floquet::drive::TongueKind::Sum => "sum combination",
            },
            t.order,
            names.join(" + "),
            sig4(t.centre_omega),
            sig4(model.scales().rpm_from_omega(t.centre_omega))
        );
    }
    s
}
