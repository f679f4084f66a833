//! `strutt response` on a `[train]` case: the periodic forced response through the
//! application layer, in the designer's units.
use crate::cmd::train::{describe, load_case};
use crate::common::{CaseArgs, CliError, to_json};
use std::fmt::Write;
use strutt_model::view::sig4;
use strutt_study::response::response_study;
use strutt_train::forced::Method;

/// Run on a `[train]` case. Exit 1 when the linear orbit is not valid (a mesh opens).
pub fn run(args: &CaseArgs, json: bool) -> Result<u8, CliError> {
    let (case, rpm) = load_case(args, None, None)?;
    let path = args.case.as_ref().expect("a train case has a path");
    let r = response_study(&case, rpm)?;
    let code = if r.valid { 0 } else { 1 };
    if json {
        let out = strutt_study::json::response(&case, &path.display().to_string(), &r);
        print!("{}", to_json(&out)?);
        return Ok(code);
    }
    let f = &r.response;
    let mut s = String::new();
    let _ = writeln!(s, "case: {} — {}", case.name, describe(&case.train));
    let method = match f.method {
        Method::ExactPiecewise { segments, .. } => {
            format!("exact piecewise flow ({segments} constant-coefficient segments)")
        }
        Method::HarmonicBalance { harmonics, tail } => {
            format!("harmonic balance (H = {harmonics}, tail {})", sig4(tail))
        }
    };
    let _ = writeln!(
        s,
        "periodic forced response at {} rpm of {} (period {} ms), pre-load {} N m, {method}:",
        sig4(f.rpm),
        case.train.bodies[case.train.input].name,
        sig4(f.period_s * 1e3),
        sig4(f.preload)
    );
    let _ = writeln!(
        s,
        "  mesh      state       F min … max (N)            static F (N)  K_v      deflection min … max (µm)"
    );
    for (m, mesh) in f.meshes.iter().enumerate() {
        let state = if !mesh.engaged {
            "open".to_string()
        } else if mesh.closed {
            "closed".to_string()
        } else {
            "OPENS".to_string()
        };
        let _ = writeln!(
            s,
            "  {:<9} {:<11} {:>10} … {:<14} {:>12}  {:<8} {} … {}",
            mesh.name,
            state,
            sig4(mesh.force.min),
            sig4(mesh.force.max),
            sig4(mesh.static_force),
            mesh.dynamic_factor.map_or("–".into(), sig4),
            sig4(mesh.deflection.min * 1e6),
            sig4(mesh.deflection.max * 1e6)
        );
        let _ = m;
    }
    let _ = writeln!(s, "  position error about the kinematic motion (arcsec):");
    for b in &f.bodies {
        let _ = writeln!(
            s,
            "    {:<12} {} … {} (peak-to-peak {})",
            b.name,
            sig4(b.angle_arcsec.min),
            sig4(b.angle_arcsec.max),
            sig4(b.angle_arcsec.max - b.angle_arcsec.min)
        );
    }
    if r.valid {
        let _ = writeln!(
            s,
            "check: every engaged mesh stays closed over the period — the linear orbit is the response"
        );
    } else {
        let list: Vec<String> = r
            .opening
            .iter()
            .map(|(n, f)| format!("mesh {n} (F min {} N)", sig4(*f)))
            .collect();
        let _ = writeln!(
            s,
            "CHECK FAILED: {} would pull on its teeth — the teeth separate, so this linear orbit is not the drive's response (more pre-load closes it: see `strutt preload`)",
            list.join(", ")
        );
    }
    print!("{s}");
    Ok(code)
}
