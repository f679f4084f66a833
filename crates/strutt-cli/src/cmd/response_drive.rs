//! `strutt response` on a [drive] case: the exact periodic forced response of the whole
//! drive with both meshes in contact (issue 12).
use crate::cmd::drive::{self, DriveProvenance};
use crate::common::{CaseArgs, CliError, to_json};
use serde::Serialize;
use strutt_model::DriveCase;
use strutt_model::view::sig4;
use strutt_sim::drive_forced::{
    DriveForcedError, DriveResponse, OrbitSample, PeriodicOptions, Stats, drive_response,
    periodic_parts_in,
};

/// Map a library error to the CLI's exit classes.
pub fn map_err(e: DriveForcedError) -> CliError {
    match e {
        DriveForcedError::Invalid { .. } => CliError::Input(e.to_string()),
        DriveForcedError::Numerical { .. } => CliError::Numerical(e.to_string()),
    }
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    method: &'static str,
    options: &'a PeriodicOptions,
    /// The valid headline values: the linear orbit while both meshes stay closed, the
    /// nonlinear periodic orbit (one-sided contact) when a mesh opens on the linear one.
    headline: &'a Headline,
    /// The linear periodic solve (contact assumed at the meshes of `engaged`).
    response: &'a DriveResponse,
    /// The nonlinear periodic orbit (one-sided contact, shooting) when the linear solution
    /// opens a mesh.
    #[serde(skip_serializing_if = "Option::is_none")]
    nonlinear: Option<&'a strutt_sim::drive_contact::ShootResult>,
    /// Second method (harmonic balance), when the meshes are finite Fourier series.
    #[serde(skip_serializing_if = "Option::is_none")]
    hb_check: Option<HbCheck>,
    /// Orbit samples [t (s), F_A (N), F_B (N), u_A (m), u_B (m), φ_G (arcsec)].
    orbit_columns: [&'static str; 6],
    orbit: Vec<OrbitSample>,
}

/// The valid headline values of the response at one speed.
#[derive(Serialize, Clone, Debug)]
pub struct Headline {
    /// "linear" (the linear periodic orbit: every mesh of the analysed state stays closed),
    /// "nonlinear_orbit" (contact is lost on the linear orbit: the shooting orbit of the
    /// one-sided-contact drive) or "none" (the linear orbit is unstable and no valid orbit is
    /// claimed).
    pub source: &'static str,
    /// Mesh forces F_A, F_B over the period (N).
    pub force: [Stats; 2],
    /// K_v = max F / static F of the loaded mesh (static force of the static contact state).
    pub dynamic_factor: f64,
    /// Bull-gear position error (arcsec).
    pub position_error_arcsec: Stats,
    /// Its peak-to-peak (arcsec).
    pub position_error_ptp_arcsec: f64,
    /// Whether that orbit is stable (ρ < 1).
    pub stable: bool,
}

/// The headline from the nonlinear periodic orbit `s`: one period integrated from its
/// initial state with the shooting step, forces and position error on every step.
pub fn nonlinear_headline(
    model: &strutt_model::DriveModel,
    s: &strutt_sim::drive_contact::ShootResult,
    static_force: [f64; 2],
) -> Headline {
    use strutt_sim::drive_contact::{ConstantSpeed, DriveContact, run as run_nl};
    let t = 60.0 / (model.pinion_teeth as f64 * s.rpm);
    let n = s.steps_per_period.max(1);
    let sys = DriveContact::new(model, ConstantSpeed::rpm(s.rpm, model.load_torque));
    let h = run_nl(&sys, 0.0, s.y0, t / n as f64, n, 1);
    let stats = |v: &mut dyn Iterator<Item = f64>| {
        let (mut mn, mut mx, mut sum, mut k) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for x in v {
            mn = mn.min(x);
            mx = mx.max(x);
            sum += x;
            k += 1;
        }
        Stats {
            min: mn,
            mean: sum / k.max(1) as f64,
            max: mx,
        }
    };
    // Recorded points include both ends of the period: drop the last for the mean.
    let m = h.t.len().saturating_sub(1).max(1);
    let fa = stats(&mut h.force[..m].iter().map(|f| f[0]));
    let fb = stats(&mut h.force[..m].iter().map(|f| f[1]));
    let mut force = [fa, fb];
    for (c, f) in force.iter_mut().enumerate() {
        // The events carry the extremes refined at the contact changes.
        f.min = f.min.min(s.events[c].min_force);
        f.max = f.max.max(s.events[c].max_force);
    }
    let pe = stats(&mut h.position_error_arcsec[..m].iter().copied());
    Headline {
        source: "nonlinear_orbit",
        dynamic_factor: {
            let lm = strutt_sim::drive_forced::loaded_index(static_force);
            force[lm].max / static_force[lm]
        },
        force,
        position_error_ptp_arcsec: pe.max - pe.min,
        position_error_arcsec: pe,
        stable: s.spectral_radius < 1.0,
    }
}

/// The harmonic-balance cross-check of the mesh-force extremes.
#[derive(Serialize, Clone, Copy)]
struct HbCheck {
    harmonics: usize,
    truncation: f64,
    /// max over meshes and (min, max) of |F_td − F_hb| / F_pre.
    max_force_difference_rel: f64,
}

/// Run on a drive case.
pub fn run(dc: DriveCase, args: &CaseArgs, samples: usize, json: bool) -> Result<u8, CliError> {
    drive::reject_single_mesh_flags(args)?;
    let mut model = dc.model.clone();
    drive::apply_overrides(&mut model, args.kappa, None)?;
    let (rpm, _) = drive::speed(&dc, args)?;
    let opts = PeriodicOptions::default();
    let r = drive_response(&model, rpm, &opts).map_err(map_err)?;
    let pp = periodic_parts_in(&model, rpm, &opts, 0.0, r.engaged).map_err(map_err)?;
    let stab = r.stability.clone().ok_or_else(|| {
        CliError::Numerical(format!("no stability of the linear orbit at {rpm} rpm"))
    })?;
    if !r.required.required.is_finite() {
        return Err(CliError::Numerical(format!(
            "no finite pre-load keeps both meshes closed at {rpm} rpm (the response of the both-closed drive to the pre-load changes sign over the period: a resonance of the both-closed drive)"
        )));
    }
    let finite = [
        r.force[0].min,
        r.force[0].max,
        r.force[1].min,
        r.force[1].max,
        r.dynamic_factor,
        r.position_error_ptp_arcsec,
        r.closure,
        r.required.required,
        r.position_error_arcsec.mean,
    ]
    .iter()
    .all(|v| v.is_finite());
    if !finite {
        return Err(CliError::Numerical(format!(
            "non-finite response at {rpm} rpm (a multiplier of the linear drive at 1?)"
        )));
    }
    if r.closure > 1e-6 {
        return Err(CliError::Numerical(format!(
            "check failed: orbit closure {:.2e} > 1e-6 at {rpm} rpm (the periodic solve is not periodic)",
            r.closure
        )));
    }
    let hb_check = if strutt_sim::drive_hb::applies(&model) {
        let hb = strutt_sim::drive_hb::hb_parts_in(&model, rpm, r.engaged).map_err(map_err)?;
        let f = hb.force_stats(model.preload_torque);
        let fpre = model.preload_torque / model.r_p;
        let mut d = 0.0f64;
        for (fc, rc) in f.iter().zip(&r.force) {
            d = d.max((fc.min - rc.min).abs()).max((fc.max - rc.max).abs());
        }
        Some(HbCheck {
            harmonics: hb.harmonics,
            truncation: hb.truncation,
            max_force_difference_rel: d / fpre,
        })
    } else {
        None
    };
    if let Some(h) = hb_check
        && (h.max_force_difference_rel.is_nan() || h.max_force_difference_rel > 1e-6)
    {
        return Err(CliError::Numerical(format!(
            "check failed: harmonic balance and the time-domain periodic solve differ by {:.2e} of F_pre in the mesh-force extremes (> 1e-6)",
            h.max_force_difference_rel
        )));
    }
    let nonlinear = if r.contact_kept {
        None
    } else {
        let s = strutt_sim::drive_contact::shoot(&model, rpm, None, 0.1).map_err(map_err)?;
        if !s.converged || !s.spectral_radius.is_finite() {
            return Err(CliError::Numerical(format!(
                "check failed: shooting for the nonlinear periodic orbit did not converge at {rpm} rpm (residual {:.2e} after {} iterations); run `strutt simulate` or `strutt sweep`",
                s.residual, s.iterations
            )));
        }
        Some(s)
    };
    let headline = match &nonlinear {
        Some(s) => nonlinear_headline(&model, s, r.static_force),
        None => Headline {
            source: if stab.unstable() {
                "linear_unstable"
            } else {
                "linear"
            },
            force: r.force,
            dynamic_factor: r.dynamic_factor,
            position_error_arcsec: r.position_error_arcsec,
            position_error_ptp_arcsec: r.position_error_ptp_arcsec,
            stable: !stab.unstable(),
        },
    };
    let hl_finite = headline
        .force
        .iter()
        .all(|f| f.min.is_finite() && f.max.is_finite())
        && headline.dynamic_factor.is_finite()
        && headline.position_error_ptp_arcsec.is_finite();
    if !hl_finite {
        return Err(CliError::Numerical(format!(
            "non-finite nonlinear orbit values at {rpm} rpm"
        )));
    }
    if json {
        let out = Output {
            nonlinear: nonlinear.as_ref(),
            hb_check,
            provenance: DriveProvenance::of(&dc, &model, args),
            method: if r.engaged == [true, true] {
                "linear periodic solve y0 = (I − Φ)⁻¹ y_p(T), classic RK4, both meshes in contact"
            } else {
                "linear periodic solve y0 = (I − Φ)⁻¹ y_p(T), classic RK4, in the static contact state (an open mesh carries nothing)"
            },
            options: &opts,
            headline: &headline,
            response: &r,
            orbit_columns: ["t_s", "F_A_N", "F_B_N", "u_A_m", "u_B_m", "phi_G_arcsec"],
            orbit: pp.orbit(model.preload_torque, samples),
        };
        print!("{}", to_json(&out)?);
        return Ok(0);
    }
    println!(
        "case: {}   pinion {} rpm   mesh {} Hz   pre-load {} N m",
        dc.name,
        sig4(r.rpm),
        sig4(r.mesh_hz),
        sig4(r.preload_torque)
    );
    println!("contact state: {}", dc.statics.describe());
    print!("{}", headline_text(&headline, &r, &stab));
    print!("{}", table(&r));
    if let Some(s) = &nonlinear {
        println!(
            "nonlinear periodic orbit (one-sided contact, backlash 2b; shooting: {} Newton iterations, residual {:.1e}):",
            s.iterations, s.residual
        );
        for (c, e) in s.events.iter().enumerate() {
            if model.meshes[c].is_none() {
                continue;
            }
            println!(
                "  mesh {}: F in [{}, {}] N, {} separations per period ({} of the period), {} back-flank impacts",
                ["A", "B"][c],
                sig4(e.min_force),
                sig4(e.max_force),
                e.separations.len(),
                sig4(e.lost_fraction),
                e.back_flank_impacts.len()
            );
        }
        println!(
            "  stability of the orbit: ρ = {} ({})",
            sig4(s.spectral_radius),
            if s.spectral_radius < 1.0 {
                "stable"
            } else {
                "UNSTABLE"
            }
        );
    }
    if let Some(h) = hb_check {
        println!(
            "  harmonic balance (H = {}) vs periodic solve, mesh-force extremes: {:.2e} of F_pre",
            h.harmonics, h.max_force_difference_rel
        );
    }
    Ok(0)
}

/// The valid values first, with where they come from.
fn headline_text(
    h: &Headline,
    r: &DriveResponse,
    st: &strutt_sim::drive_forced::OrbitStability,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let src = match h.source {
        "nonlinear_orbit" => {
            "NONLINEAR periodic orbit (contact is lost on the linear orbit: one-sided contact, shooting)"
        }
        "linear_unstable" => {
            "linear periodic orbit — UNSTABLE, not what the drive does (see the warning)"
        }
        _ => "linear periodic orbit (every mesh in contact stays closed)",
    };
    let _ = writeln!(s, "response ({src}):");
    for (c, n) in ["F_A", "F_B"].iter().enumerate() {
        let f = &h.force[c];
        let _ = writeln!(
            s,
            "  {n}  min {} N  mean {} N  max {} N",
            sig4(f.min),
            sig4(f.mean),
            sig4(f.max)
        );
    }
    let _ = writeln!(
        s,
        "  K_v = max F_{m} / static F_{m} ({} N) = {}",
        sig4(r.static_force[strutt_sim::drive_forced::loaded_index(r.static_force)]),
        sig4(h.dynamic_factor),
        m = r.loaded_mesh
    );
    let _ = writeln!(
        s,
        "  bull-gear position error peak-to-peak {} arcsec (min {}, max {})",
        sig4(h.position_error_ptp_arcsec),
        sig4(h.position_error_arcsec.min),
        sig4(h.position_error_arcsec.max)
    );
    let _ = writeln!(
        s,
        "linear orbit stability (drive Floquet multipliers, {} in contact): {}",
        match r.engaged {
            [true, true] => "both meshes",
            [true, false] => "mesh A only",
            [false, true] => "mesh B only",
            _ => "no mesh",
        },
        st.describe()
    );
    if st.unstable() {
        let _ = writeln!(
            s,
            "WARNING: the linear periodic orbit is UNSTABLE at {} rpm (parametric resonance): free vibration grows on it, the mesh forces below and the required pre-load are not claimed; run `strutt simulate` for what the drive does",
            sig4(r.rpm)
        );
    }
    s
}

fn table(r: &DriveResponse) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "linear (contact assumed at {}) periodic forced response (exact periodic solve, RK4, {} steps/period){}",
        match r.engaged {
            [true, true] => "both meshes",
            [true, false] => "mesh A; mesh B OPEN at rest, carries nothing",
            [false, true] => "mesh B; mesh A OPEN at rest, carries nothing",
            _ => "no mesh",
        },
        r.steps,
        if r.contact_kept {
            ""
        } else {
            " — NOT VALID: a mesh opens on it"
        }
    );
    let _ = writeln!(
        s,
        "               min (N)        mean (N)       max (N)     static (N)"
    );
    for (c, n) in ["F_A", "F_B"].iter().enumerate() {
        let f = &r.force[c];
        let _ = writeln!(
            s,
            "  {n}   {:>13} {:>14} {:>13} {:>14}",
            sig4(f.min),
            sig4(f.mean),
            sig4(f.max),
            sig4(r.static_force[c])
        );
    }
    let _ = writeln!(
        s,
        "  dynamic factor K_v = max F_{m} / static F_{m} = {}",
        sig4(r.dynamic_factor),
        m = r.loaded_mesh
    );
    let pe = &r.position_error_arcsec;
    let _ = writeln!(
        s,
        "  bull-gear position error (arcsec): min {}  mean {}  max {}  peak-to-peak {}",
        sig4(pe.min),
        sig4(pe.mean),
        sig4(pe.max),
        sig4(r.position_error_ptp_arcsec)
    );
    let _ = writeln!(
        s,
        "  both meshes closed over the period: {}",
        if r.both_closed {
            "yes"
        } else if r.contact_kept {
            "NO (a mesh is open at rest: the pre-load is too small for the load)"
        } else {
            "NO (a mesh opens: the linear answer is not valid there; the nonlinear orbit is the headline)"
        }
    );
    let q = &r.required;
    let _ = writeln!(
        s,
        "  required pre-load at this speed (both meshes closed): {} N m (mesh {}, {} criterion); case has {} N m ({}×){}",
        sig4(q.required),
        ["A", "B"][q.binding_mesh],
        match q.binding {
            strutt_sim::drive_forced::Criterion::Force => "force",
            strutt_sim::drive_forced::Criterion::Deflection => "deflection",
        },
        sig4(r.preload_torque),
        sig4(r.preload_torque / q.required),
        if r.stability.as_ref().is_some_and(|st| st.unstable()) {
            "  — NOT claimed: the linear orbit is unstable"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "checks");
    let _ = writeln!(s, "  orbit closure ‖y(T) − y(0)‖/‖y(0)‖  {:.2e}", r.closure);
    let _ = writeln!(
        s,
        "  spectral radius ρ of Φ (Gelfand)    {}  ({})",
        sig4(r.spectral_radius_bound),
        if r.spectral_radius_bound < 1.0 {
            "< 1: the orbit attracts"
        } else {
            "≥ 1: parametrically UNSTABLE, the periodic orbit repels (see `strutt floquet`)"
        }
    );
    s
}
