//! The gear-train commands' shared plumbing and text: loading any case as a train through
//! the application layer (`strutt-study`), provenance, and the tables of statics, modes and
//! ranked resonances.
use crate::common::CliError;
use std::fmt::Write;
use strutt_model::train::GearTrain;
use strutt_model::train::statics::{ContactState, TrainStatics};
use strutt_model::view::sig4;
use strutt_study::StudyError;
use strutt_study::modes::{ModeRow, Resonance, ResonanceKind};

impl From<StudyError> for CliError {
    fn from(e: StudyError) -> Self {
        match e {
            StudyError::Input(m) => CliError::Input(m.to_string()),
            StudyError::Numerical(s) => CliError::Numerical(s),
        }
    }
}

/// One line describing the train: bodies, meshes, springs, and its common period.
pub fn describe(train: &GearTrain) -> String {
    let p = train.period_revs;
    let cycles: Vec<String> = train
        .meshes
        .iter()
        .map(|m| format!("{} {}", m.name, m.cycles_per_period))
        .collect();
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    format!(
        "{}, {}, {}; input body {}; common period {} input revolution{} (mesh cycles: {})",
        count(train.bodies.len(), "body").replace("bodys", "bodies"),
        count(train.meshes.len(), "mesh").replace("meshs", "meshes"),
        count(train.springs.len(), "spring"),
        train.bodies[train.input].name,
        if p.den == 1 {
            format!("{}", p.num)
        } else {
            format!("{}/{}", p.num, p.den)
        },
        if p.num == 1 && p.den == 1 { "" } else { "s" },
        cycles.join(", ")
    )
}

/// The statics and release loads in words.
pub fn statics_text(train: &GearTrain, st: &TrainStatics) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "statics at mean stiffness (pre-load {} N m):",
        sig4(train.preload_magnitude())
    );
    for (m, mesh) in train.meshes.iter().enumerate() {
        let state = match st.state[m] {
            ContactState::Contact => "in contact",
            ContactState::Open => "OPEN (teeth separated)",
            ContactState::BackFlank => "on its BACK flank",
        };
        let _ = writeln!(
            s,
            "  mesh {:<8} {state:<24} F = {} N, deflection {} µm",
            mesh.name,
            sig4(st.force[m]),
            sig4(st.deflection[m] * 1e6)
        );
    }
    // The external torques at λ × their case values, in N m.
    let at = |f: f64| -> String {
        let t: Vec<String> = train
            .torques
            .iter()
            .map(|t| format!("{} {} N m", t.name, sig4(f * t.torque)))
            .collect();
        t.join(", ")
    };
    let lets_go: Vec<String> = train
        .meshes
        .iter()
        .zip(&st.release)
        .filter_map(|(mesh, r)| {
            let f = r.factor?;
            Some(if r.preload_force == 0.0 {
                format!(
                    "mesh {} carries the load alone: it lets go as soon as the load reverses",
                    mesh.name
                )
            } else if f > 0.0 {
                format!(
                    "mesh {} lets go when the external torques grow to {} × ({})",
                    mesh.name,
                    sig4(f),
                    at(f)
                )
            } else {
                format!(
                    "mesh {} lets go when the external torques are reversed to {} × ({})",
                    mesh.name,
                    sig4(f),
                    at(f)
                )
            })
        })
        .collect();
    if !lets_go.is_empty() {
        let _ = writeln!(s, "release, every mesh closed and the pre-load fixed:");
        for l in lets_go {
            let _ = writeln!(s, "  {l}");
        }
    }
    s
}

/// The modes table.
pub fn modes_text(train: &GearTrain, modes: &[ModeRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  #   f (Hz)      ζ (%)   strain energy in meshes / springs      mode"
    );
    for (i, m) in modes.iter().enumerate() {
        let mut shares: Vec<String> = train
            .meshes
            .iter()
            .zip(&m.mode.mesh_energy)
            .filter(|(_, e)| **e >= 0.005)
            .map(|(x, e)| format!("{} {:.0}%", x.name, 100.0 * e))
            .collect();
        shares.extend(
            train
                .springs
                .iter()
                .zip(&m.mode.spring_energy)
                .filter(|(_, e)| **e >= 0.005)
                .map(|(x, e)| format!("{} {:.0}%", x.name, 100.0 * e)),
        );
        let _ = writeln!(
            s,
            "  {:<3} {:<11} {:<7} {:<38} {}",
            i,
            sig4(m.mode.frequency_hz),
            sig4(100.0 * m.damping_ratio),
            shares.join(", "),
            m.mode.label
        );
    }
    s
}

/// The ranked resonances: the `top` strongest of each kind (the rest in the JSON).
pub fn resonances_text(forced: &[Resonance], parametric: &[Resonance], top: usize) -> String {
    let mut s = String::new();
    let name = |r: &Resonance| match r.kind {
        ResonanceKind::Forced => format!("forced  n = {:<2} mode {}", r.order, r.modes[0]),
        ResonanceKind::Primary => format!("primary n = {:<2} mode {}", r.order, r.modes[0]),
        ResonanceKind::Sum => format!(
            "sum     n = {:<2} modes {} + {}",
            r.order, r.modes[0], r.modes[1]
        ),
    };
    let _ = writeln!(
        s,
        "parametric resonances, strongest first (r = excitation / damping to first order; r > 1: the tongue opens):"
    );
    if parametric.is_empty() {
        let _ = writeln!(s, "  none (no stiffness variation)");
    }
    for r in parametric.iter().take(top) {
        let _ = writeln!(
            s,
            "  {:>10} rpm  {:<28} meshes {:<10} r = {}{}",
            sig4(r.rpm),
            name(r),
            r.meshes.join("+"),
            sig4(r.strength),
            if r.in_range {
                "   ← inside rpm_range"
            } else {
                ""
            }
        );
    }
    if parametric.len() > top {
        let _ = writeln!(s, "  … {} more in the JSON", parametric.len() - top);
    }
    let _ = writeln!(
        s,
        "forced resonances, strongest first (dynamic mesh deflection at resonance, first order):"
    );
    if forced.is_empty() {
        let _ = writeln!(s, "  none (no STE and no stiffness variation under load)");
    }
    for r in forced.iter().take(top) {
        let _ = writeln!(
            s,
            "  {:>10} rpm  {:<28} meshes {:<10} {} µm{}",
            sig4(r.rpm),
            name(r),
            r.meshes.join("+"),
            sig4(r.strength * 1e6),
            if r.in_range {
                "   ← inside rpm_range"
            } else {
                ""
            }
        );
    }
    if forced.len() > top {
        let _ = writeln!(s, "  … {} more in the JSON", forced.len() - top);
    }
    s
}

fn case_tables(path: Option<&std::path::Path>) -> Option<strutt_model::case::CaseFile> {
    let path = path?;
    let text = strutt_model::case::read_capped(path).ok()?;
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        strutt_model::case::CaseFile::from_json(&text).ok()
    } else {
        strutt_model::case::CaseFile::from_toml(&text).ok()
    }
}

/// Whether the case file at `path` is a gear train for the linear analyses: a `[train]` or a
/// `[drive]` table (a file that does not parse is not one: the command's own loader then
/// reports the parse error).
pub fn is_train_case(path: Option<&std::path::Path>) -> bool {
    case_tables(path).is_some_and(|f| f.train.is_some() || f.drive.is_some())
}

/// Whether the case file at `path` has a `[train]` table (the commands whose `[drive]` form
/// still runs on the drive's own nonlinear solvers ask this).
pub fn has_train_table(path: Option<&std::path::Path>) -> bool {
    case_tables(path).is_some_and(|f| f.train.is_some())
}

/// Refuse the single-mesh flags that have no meaning on a gear train.
pub fn reject_flags(args: &crate::common::CaseArgs) -> Result<(), CliError> {
    for (flag, given) in [
        ("--zeta", args.zeta.is_some()),
        ("--fbar", args.fbar.is_some()),
        ("--eta", args.eta.is_some()),
        ("--backlash", args.backlash.is_some()),
    ] {
        if given {
            return Err(CliError::Input(format!(
                "`{flag}` applies to a single-mesh case; this is a gear train ([train] or [drive]): give speeds with --rpm, edit the case's meshes for the rest"
            )));
        }
    }
    Ok(())
}

/// The case of `args` as a gear train with the command-line overrides applied (`--kappa`,
/// `--mesh-phase` [of `--mesh`]) and the speed from `--rpm` or `--omega` (Ω of the first
/// mesh), `None` for the case's own speed.
pub fn load_case(
    args: &crate::common::CaseArgs,
    mesh_phase: Option<f64>,
    mesh: Option<&str>,
) -> Result<(strutt_study::TrainCase, Option<f64>), CliError> {
    reject_flags(args)?;
    let path = args
        .case
        .as_ref()
        .ok_or_else(|| CliError::Input("missing the case file".into()))?;
    let case = strutt_study::TrainCase::load(path)?.with_overrides(&strutt_study::Overrides {
        kappa: args.kappa,
        mesh_phase,
        mesh: mesh.map(str::to_string),
    })?;
    let rpm = match (args.rpm, args.omega) {
        (Some(_), Some(_)) => {
            return Err(CliError::Input(
                "give the speed once: `--rpm` (input rpm) or `--omega` (Ω of the first mesh)"
                    .into(),
            ));
        }
        (Some(r), None) => Some(r),
        (None, Some(w)) => {
            let r = case.rpm_of_omega(w, "--omega")?;
            if strutt_study::speed::check_rpm(&case.train, "--omega", r).is_err() {
                let floor = strutt_study::speed::speed_floor(&case.train)
                    .max(strutt_study::speed::RPM_RANGE.0);
                let s = case.train.scales();
                return Err(CliError::Input(format!(
                    "invalid `--omega` = {w}: must be in [{}, {}] (Ω of the first mesh; input speeds {}–{} rpm: below them one common period holds more than {:e} periods of the fastest mode, beyond the exact solvers' work bound)",
                    strutt_model::view::sig4(s.omega_from_rpm(floor)),
                    strutt_model::view::sig4(s.omega_from_rpm(strutt_study::speed::RPM_RANGE.1)),
                    strutt_model::view::sig4(floor),
                    strutt_model::view::sig4(strutt_study::speed::RPM_RANGE.1),
                    strutt_study::speed::MAX_RINGING_PER_PERIOD
                )));
            }
            Some(r)
        }
        (None, None) => None,
    };
    Ok((case, rpm))
}
