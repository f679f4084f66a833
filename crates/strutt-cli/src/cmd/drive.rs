//! Shared plumbing of the whole-drive commands (`[drive]` cases): loading, speed and flag
//! resolution, provenance. Used by `strutt modes` and by `strutt floquet` on a drive case.
use crate::common::{CaseArgs, CliError};
use serde::Serialize;
use strutt_model::drive::{DriveModel, Mode, Statics, check_phase};
use strutt_model::{DriveCase, MeshStiffness};

/// The drive case named by `args`, if the file has a `[drive]` table.
pub fn load(args: &CaseArgs) -> Result<Option<DriveCase>, CliError> {
    match &args.case {
        Some(path) => Ok(DriveCase::load(path)?),
        None => Ok(None),
    }
}

/// Refuse the single-mesh flags that have no meaning for a drive.
pub fn reject_single_mesh_flags(args: &CaseArgs) -> Result<(), CliError> {
    for (flag, given) in [
        ("--zeta", args.zeta.is_some()),
        ("--fbar", args.fbar.is_some()),
        ("--eta", args.eta.is_some()),
        ("--backlash", args.backlash.is_some()),
    ] {
        if given {
            return Err(CliError::Input(format!(
                "`{flag}` applies to a single-mesh case; this is a [drive] case (edit its [drive] table: mesh_damping_ratio, load_torque, ste, backlash)"
            )));
        }
    }
    Ok(())
}

/// Apply `--kappa` (cosine meshes only) and `--mesh-phase` to the model.
pub fn apply_overrides(
    model: &mut DriveModel,
    kappa: Option<f64>,
    mesh_phase: Option<f64>,
) -> Result<(), CliError> {
    if let Some(k) = kappa {
        if !(k.is_finite() && (0.0..=1.0).contains(&k)) {
            return Err(CliError::Input(format!(
                "invalid `--kappa` = {k}: must be in [0, 1]"
            )));
        }
        for m in model.meshes.iter_mut().flatten() {
            m.shape = match &m.shape {
                MeshStiffness::Cosine { phase, .. } => MeshStiffness::Cosine {
                    kappa: k,
                    phase: *phase,
                },
                _ => {
                    return Err(CliError::Input(
                        "`--kappa` applies to cosine meshes; this drive has another stiffness shape (edit [drive] stiffness)".into(),
                    ));
                }
            };
        }
    }
    if let Some(g) = mesh_phase {
        model.mesh_phase = check_phase("--mesh-phase", g)?;
    }
    Ok(())
}

/// Operating speed (rpm, Ω) from `--rpm`, `--omega` or `[drive] pinion_speed_rpm`.
pub fn speed(case: &DriveCase, args: &CaseArgs) -> Result<(f64, f64), CliError> {
    let s = case.model.scales();
    let pos = |flag: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(CliError::Input(format!(
                "invalid `{flag}` = {v}: must be finite and > 0"
            )))
        }
    };
    // Every speed within the drive's work bound (the case's own speed was checked when it
    // loaded): refused naming the flag, exit 2.
    if let Some(r) = args.rpm {
        let r = pos("--rpm", r)?;
        case.model.check_speed("--rpm", r, r)?;
        return Ok((r, s.omega_from_rpm(r)));
    }
    if let Some(w) = args.omega {
        let w = pos("--omega", w)?;
        let r = s.rpm_from_omega(w);
        case.model.check_speed("--omega", w, r)?;
        return Ok((r, w));
    }
    match case.model.pinion_speed_rpm {
        Some(r) => Ok((r, s.omega_from_rpm(r))),
        None => Err(CliError::Input(
            "missing speed: give `--rpm`, `--omega` or [drive] pinion_speed_rpm".into(),
        )),
    }
}

/// Refuse a list of pinion speeds (rpm) of which one is below the drive's lowest
/// analysable speed or above its highest (the work bound of every drive solve), naming
/// `field` (exit 2). Only the extremes need checking.
pub fn check_speeds(model: &DriveModel, field: &str, rpms: &[f64]) -> Result<(), CliError> {
    let lo = rpms.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rpms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for r in [lo, hi] {
        if r.is_finite() || rpms.iter().any(|v| !v.is_finite()) {
            model.check_speed(field, r, r)?;
        }
    }
    Ok(())
}

/// Provenance of a drive result.
#[derive(Debug, Serialize)]
pub struct DriveProvenance<'a> {
    /// "strutt".
    pub tool: &'static str,
    /// Version.
    pub version: &'static str,
    /// Case name.
    pub case: &'a str,
    /// Case file.
    pub case_file: Option<String>,
    /// The validated drive model (after flag overrides).
    pub drive: &'a DriveModel,
    /// Statics at mean stiffness.
    pub statics: &'a Statics,
    /// The contact state analysed, in words.
    pub contact_state: String,
    /// Reference natural frequency ω_n = sqrt(k_m / m_e) of mesh A alone (rad/s): τ = ω_n t.
    pub omega_n: f64,
}

impl<'a> DriveProvenance<'a> {
    /// Provenance of `case` with `model` (the case's model after overrides).
    pub fn of(case: &'a DriveCase, model: &'a DriveModel, args: &CaseArgs) -> Self {
        DriveProvenance {
            tool: "strutt",
            version: strutt_model::VERSION,
            case: &case.name,
            case_file: args.case.as_ref().map(|p| p.display().to_string()),
            drive: model,
            statics: &case.statics,
            contact_state: case.statics.describe(),
            omega_n: model.scales().omega_n,
        }
    }
}

/// One line per mode: label, Hz, shape, mesh deflections, energy shares.
pub fn modes_text(modes: &[Mode]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  #  f (Hz)      ω/ω_n      shape (φ_A, φ_B, φ_G)                    u_A : u_B         energy A/B/worms (%)   label"
    );
    for (i, m) in modes.iter().enumerate() {
        let umax = m.mesh_deflection[0]
            .abs()
            .max(m.mesh_deflection[1].abs())
            .max(f64::MIN_POSITIVE);
        let sig = strutt_model::view::sig4;
        let _ = writeln!(
            s,
            "  {i}  {:<10}  {:<9}  ({:>10}, {:>10}, {:>10})    {:+.3} : {:+.3}   {:4.1}/{:4.1}/{:4.1}       {}",
            sig(m.frequency_hz),
            sig(m.omega),
            sig(m.shape[0]),
            sig(m.shape[1]),
            sig(m.shape[2]),
            m.mesh_deflection[0] / umax,
            m.mesh_deflection[1] / umax,
            100.0 * m.energy_share[0],
            100.0 * m.energy_share[1],
            100.0 * (m.energy_share[2] + m.energy_share[3]),
            m.label
        );
    }
    s
}
