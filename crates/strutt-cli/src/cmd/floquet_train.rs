//! `strutt floquet` on a `[train]` case: the multipliers of any gear train over its common
//! period at one speed, through the application layer.
use crate::cmd::train::{describe, load_case};
use crate::common::{CaseArgs, CliError, to_json};
use std::fmt::Write;
use strutt_floquet::FloquetOptions;
use strutt_model::view::sig4;
use strutt_study::floquet::floquet_study;
use strutt_train::floquet::{DriveInstability, TongueKind, Verdict};

/// The Liouville check: residual ≤ LIOUVILLE_FACTOR × tolerance (as the drive's).
pub const LIOUVILLE_FACTOR: f64 = 1e3;
/// Multipliers listed in the text (the JSON has all).
const TEXT_MULTIPLIERS: usize = 8;

/// Run on a `[train]` case. Exit 3 when the result fails its own Liouville check.
pub fn run(
    args: &CaseArgs,
    json: bool,
    opts: FloquetOptions,
    mesh_phase: Option<f64>,
) -> Result<u8, CliError> {
    let (case, rpm) = load_case(args, mesh_phase, None)?;
    let path = args.case.as_ref().expect("a train case has a path");
    let r = floquet_study(&case, rpm, &opts)?;
    let bound = LIOUVILLE_FACTOR * opts.tolerance;
    if r.liouville_residual.is_nan() || r.liouville_residual > bound {
        return Err(CliError::Numerical(format!(
            "the Liouville check failed: |det Φ / exp(−T tr Ĉ) − 1| = {} > {} (1e3 × tolerance); the multipliers are not trustworthy at {} rpm",
            sig4(r.liouville_residual),
            sig4(bound),
            sig4(r.rpm)
        )));
    }
    if json {
        let out = strutt_study::json::floquet(&case, &path.display().to_string(), &r);
        print!("{}", to_json(&out)?);
        return Ok(0);
    }
    let mut s = String::new();
    let _ = writeln!(s, "case: {} — {}", case.name, describe(&case.train));
    s.push_str(&crate::cmd::train::statics_text(&case.train, &case.statics));
    let mesh_hz: Vec<String> = case
        .train
        .meshes
        .iter()
        .enumerate()
        .map(|(m, mesh)| {
            format!(
                "{} {} Hz",
                mesh.name,
                sig4(case.train.mesh_omega(m, r.rpm) / (2.0 * std::f64::consts::PI))
            )
        })
        .collect();
    let _ = writeln!(s, "mesh frequencies: {}", mesh_hz.join(", "));
    let _ = writeln!(
        s,
        "Floquet multipliers over the common period at {} rpm of {} (T = {} ms, {} constant segments, {} steps):",
        sig4(r.rpm),
        case.train.bodies[case.train.input].name,
        sig4(r.period_s * 1e3),
        r.segments,
        r.steps
    );
    for (mu, d) in r
        .multipliers
        .iter()
        .zip(&r.multiplier_errors)
        .take(TEXT_MULTIPLIERS)
    {
        let _ = writeln!(
            s,
            "  μ = {:>11} {} {:<11} i   |μ| = {}  (± {})",
            sig4(mu.re),
            if mu.im < 0.0 { "−" } else { "+" },
            sig4(mu.im.abs()),
            sig4(mu.norm()),
            sig4(*d)
        );
    }
    if r.multipliers.len() > TEXT_MULTIPLIERS {
        let _ = writeln!(
            s,
            "  … {} more (smaller) in the JSON",
            r.multipliers.len() - TEXT_MULTIPLIERS
        );
    }
    let _ = writeln!(
        s,
        "spectral radius ρ = {} ± {}, margin 1 − ρ = {}",
        sig4(r.spectral_radius),
        sig4(r.spectral_radius_error),
        sig4(r.margin)
    );
    let verdict = match r.verdict {
        Verdict::Stable => "STABLE: every free-vibration component decays (ρ + δρ < 1)".to_string(),
        Verdict::Marginal => {
            "MARGINAL: ρ is within its error estimate of 1 (neither decay nor growth is proven)"
                .to_string()
        }
        Verdict::Unstable => {
            let how = match r.instability {
                Some(DriveInstability::Flip) => "a real multiplier through −1 (period-2T growth)",
                Some(DriveInstability::Divergence) => "a real multiplier through +1",
                Some(DriveInstability::NeimarkSacker) => {
                    "a complex pair leaves the unit circle (quasi-periodic growth)"
                }
                None => "unclassified",
            };
            format!("UNSTABLE (ρ − δρ > 1): {how}")
        }
    };
    let _ = writeln!(s, "verdict: {verdict}");
    if let Some(t) = &r.tongue {
        let what = match t.kind {
            TongueKind::Primary => format!("primary tongue n = {} of mode {}", t.order, t.modes[0]),
            TongueKind::Sum => format!(
                "sum-combination tongue n = {} of modes {} + {}",
                t.order, t.modes[0], t.modes[1]
            ),
        };
        let mesh = t
            .mesh
            .map(|m| format!(" of mesh {}", case.train.meshes[m].name))
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  inside the {what}{mesh} (centre {} rpm; {:.0} % of the growing solution's energy in those modes)",
            sig4(t.centre_rpm),
            100.0 * t.energy_share
        );
    }
    let _ = writeln!(
        s,
        "Liouville residual |det Φ / exp(−T tr Ĉ) − 1| = {}",
        sig4(r.liouville_residual)
    );
    print!("{s}");
    Ok(0)
}
