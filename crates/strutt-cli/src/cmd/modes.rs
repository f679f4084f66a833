//! `strutt modes`: natural modes of the whole drive at mean stiffness and the resonance
//! speeds they imply.
use crate::cmd::drive;
use crate::common::{CliError, to_json};
use serde::Serialize;
use strutt_model::drive::{Mode, Resonance, ResonanceKind};

const GUIDE: &str = "\
What it computes:
  The undamped natural modes of the whole drive (two pinions φ_A, φ_B on one bull gear φ_G,
  each pinion held by its worm stage) at mean mesh stiffness, in the contact state the
  statics give: eigenvalues of M⁻¹K̄, K̄ = diag(k_w, k_w, 0) + Σ k_m g_c g_cᵀ over the meshes
  in contact. For each mode: frequency (Hz), mass-normalised shape, the deflection of mesh A
  and mesh B (u_A = r_p φ_A − R_G φ_G, u_B = R_G φ_G − r_p φ_B) and the split of its strain
  energy between the meshes and the worm stages. A mode with u_A = u_B loads both meshes
  alike (symmetric): a mesh phase γ = 1/2 cancels its odd primary tongues to first order.

Resonance speeds (pinion rpm; mesh frequency f_e = Z_p · rpm / 60):
  forced (STE harmonic j):       j f_e = f_i
  primary parametric (order n):  f_e = 2 f_i / n
  sum combination (order n):     f_e = (f_i + f_j) / n
  Difference combinations do not destabilise (K(t) is symmetric at every instant).
  Speeds inside [margin] rpm_range are marked.

Any gear train ([train] cases, and the single mesh of a [gear] case):
  statics at mean stiffness with each mesh's contact state and the factor on the external
  torques at which each mesh lets go (λ < 0: a reversed load); the modes with their modal
  damping ratio (from the damped eigenvalues) and the share of each mesh and spring in the
  strain energy; every resonance up to --orders ranked by its first-order excitation:
    parametric (primary i = j, sum i ≠ j) at n f_m = f_i + f_j, by
      r = |Σ_m κ_{m,n} k̄_m (ψ_i·g_m)(ψ_j·g_m) e^{−2πinγ_m}| / (2 ω_i ω_j) / (2 sqrt(ζ_i ζ_j))
      (r > 1: the tongue opens, to first order; one mesh: r = κ_n / (4ζ));
    forced at n f_m = f_i, by the dynamic mesh deflection at resonance (µm) from the STE and
      the stiffness variation under the static force.
  Meshes at one frequency add coherently with their phases γ_m. The text lists the strongest
  12 of each kind; the JSON has all.

Output and exit codes:
  --json ([drive]): tool, version, case, drive, statics, contact_state, modes, resonances,
  rpm_range. --json ([train], [gear]): tool, version, case, case_file, form, train, omega_ref,
  statics, modes, forced, parametric, rpm_range.
  Exit 0; 2 on bad input (the message names the key).

Examples:
  strutt modes reports/cases/dual_pinion.toml
  strutt modes reports/cases/dual_pinion.toml --orders 6 --json
  strutt modes reports/cases/robot_joint.toml
  strutt modes reports/cases/two_stage.toml --orders 8";

/// Natural modes of the whole drive and the resonance speeds they imply.
#[derive(Debug, clap::Args)]
#[command(after_long_help = GUIDE)]
pub struct Args {
    /// Case file: [train], [drive] or [gear].
    case: std::path::PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Highest order j / n of the listed resonances (1..=32).
    #[arg(long, default_value_t = 4)]
    orders: u32,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: drive::DriveProvenance<'a>,
    modes: &'a [Mode],
    resonances: &'a [Resonance],
    #[serde(skip_serializing_if = "Option::is_none")]
    rpm_range: Option<[f64; 2]>,
}

/// Resonances of each kind listed in the text (the JSON has all).
const TEXT_TOP: usize = 12;

/// `strutt modes` on a `[train]` or single-mesh case, through the application layer.
fn run_train(args: &Args) -> Result<u8, CliError> {
    use crate::cmd::train;
    let case = strutt_study::TrainCase::load(&args.case)?;
    let r = strutt_study::modes::modes_study(&case, args.orders, case.rpm_range)?;
    if args.json {
        let out = strutt_study::json::modes(&case, &args.case.display().to_string(), &r);
        print!("{}", to_json(&out)?);
        return Ok(0);
    }
    let mut s = String::new();
    s.push_str(&format!(
        "case: {} — {}\n",
        case.name,
        train::describe(&case.train)
    ));
    s.push_str(&train::statics_text(&case.train, &r.statics));
    s.push_str(
        "natural modes at mean stiffness in the static contact state, with modal damping:\n",
    );
    s.push_str(&train::modes_text(&case.train, &r.modes));
    s.push_str(&format!(
        "resonance speeds of the input body ({}), orders ≤ {}:\n",
        case.train.bodies[case.train.input].name, args.orders
    ));
    s.push_str(&train::resonances_text(&r.forced, &r.parametric, TEXT_TOP));
    print!("{s}");
    Ok(0)
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if !(1..=32).contains(&args.orders) {
        return Err(CliError::Input(format!(
            "invalid `--orders` = {}: must be an integer in [1, 32]",
            args.orders
        )));
    }
    let case_args = crate::common::CaseArgs::file_only(args.case.clone());
    let Some(case) = drive::load(&case_args)? else {
        return run_train(&args);
    };
    let modes = case.model.modes(case.engaged());
    let mut res = case.model.resonances(&modes, args.orders);
    res.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
    let range = case.file.margin.as_ref().and_then(|m| m.rpm_range);
    if args.json {
        let out = Output {
            provenance: drive::DriveProvenance::of(&case, &case.model, &case_args),
            modes: &modes,
            resonances: &res,
            rpm_range: range,
        };
        print!("{}", to_json(&out)?);
        return Ok(0);
    }
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "case: {}", case.name);
    let _ = writeln!(s, "{}", case.statics.describe());
    let _ = writeln!(
        s,
        "natural modes at mean stiffness (mass-normalised shapes, rad·sqrt(kg m²)⁻¹):"
    );
    s.push_str(&drive::modes_text(&modes));
    let _ = writeln!(
        s,
        "resonance speeds (pinion rpm), orders ≤ {}:",
        args.orders
    );
    for r in &res {
        let what = match r.kind {
            ResonanceKind::Forced => format!("forced  j = {}  mode {}", r.order, r.modes[0]),
            ResonanceKind::Primary => format!("primary n = {}  mode {}", r.order, r.modes[0]),
            ResonanceKind::Sum => format!(
                "sum     n = {}  modes {} + {}",
                r.order, r.modes[0], r.modes[1]
            ),
        };
        let inside = range.is_some_and(|[a, b]| r.rpm >= a && r.rpm <= b);
        let _ = writeln!(
            s,
            "  {:>10.2} rpm  f_e = {:>9.3} Hz  {what}{}",
            r.rpm,
            r.mesh_hz,
            if inside {
                "   ← inside rpm_range"
            } else {
                ""
            }
        );
    }
    print!("{s}");
    Ok(0)
}
