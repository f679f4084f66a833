//! `strutt preload`: the pre-load any gear train needs against speed (the study in
//! strutt-study, the output in `preload_train`), and the speed helpers of the drive commands
//! that still run on the drive's own solvers.
use crate::cmd::response_drive::map_err;
use crate::common::CliError;
use std::path::PathBuf;
use strutt_model::DriveModel;
use strutt_sim::drive_forced::{DriveLinear, PeriodicOptions};

const GUIDE: &str = "\
What it computes (any gear train: a [train] or [drive] case):
  With every mesh closed the train is linear, so each mesh force is
  F_m(t) = F_m⁰(t) + P s_m(t) over the common period (F⁰: loads and STE alone; s: the response
  to a unit pre-load P of the case's pre-load pattern — the worm pre-twists of a [drive], the
  [train.preload] pattern of a [train]), and likewise each deflection u_m = u_m⁰ + P v_m. Two
  exact periodic orbits per speed give all of it, no search: the exact piecewise flow
  (matrix exponentials between stiffness switches) on rectangular meshes, converged harmonic
  balance on smooth ones; the extrema of −F⁰/s are located on the flow.

Feasible interval: the pre-loads that keep every mesh closed at a speed form an interval.
  Where s_m > 0 all period it is [required, ∞), required = max over meshes and conditions of
  max_t[−F_m⁰/s_m] (force ≥ 0) and max_t[−u_m⁰/v_m] (deflection ≥ 0, the contact condition).
  Near a resonance s_m turns negative somewhere: more pre-load opens the mesh there and the
  interval is bounded above by min over {s_m < 0} of −F_m⁰/s_m — or empty. Where it is empty
  no number is given: the EMPTY BAND with its edges (bisected between grid speeds) and the
  reason in words. The largest required over the range is refined between grid speeds by
  golden section, outside the bands; next to a band it grows without bound, and then no
  largest is claimed.

Stability: at every speed the Floquet multipliers of the all-closed linear orbit (ρ ± δρ).
  Where it is unstable (parametric resonance) the drive does not follow the orbit the
  pre-load is sized on: the row is marked `orbit UNSTABLE: not claimed`, a WARNING names the
  speed runs, and `strutt margin` fails there.

Speeds: --rpm A:B:N (input rpm, N points, endpoints included), default [margin] rpm_range
  with 200 points.

Table (about 20 of the speeds): rpm; required (N m); per mesh M and contact condition the
  pre-load it needs: `M: F ≥ 0` = max_t[−F_M⁰/s_M], `M: u ≥ 0` = max_t[−u_M⁰/v_M] (a negative
  value: that mesh stays closed with no pre-load); feasible = `≥ lo` or `lo … hi` (N m).

Mesh placement: --mesh-phase A:B:N (periodic: B excluded) [--mesh NAME, default the second
  mesh of a two-mesh train]: the sweep at every phase γ of that mesh, the phases whose
  range has an empty band, and the best placement over the range — the γ (and the pinion
  angle in degrees when the case places its pinions by `placement_deg`) that needs the least
  pre-load, with what it needs.

JSON (preload.json): provenance (train, statics), `kind` = sweep or map. A sweep:
  `points[i]`: rpm; feasibility (interval with lo {value, mesh, mesh_name, criterion, t} and
  an optional hi, or empty with its reason); required (N m); constraints[] per mesh and
  criterion (force or deflection) with lo, hi and opens_for_every_preload_at (s); `bands[]`:
  from_rpm, to_rpm, whether each edge was refined, reason; `largest`: required, rpm,
  binding, at_band_edge; case_preload_sufficient; `stability[i]`: rpm, spectral_radius ±
  spectral_radius_error, verdict, instability. A map: rpms, mesh, gammas (angles_deg), one
  sweep per phase, best {gamma, angle_deg, largest, has_empty_band}.

Writes into --out (default reports/out/<case>/preload): preload.json, and unless --no-charts
  preload.svg/png (the required pre-load and the upper end against speed, the case's pre-load
  as a line, the empty bands shaded). --json prints preload.json.
Exit 0 when the case's pre-load keeps every mesh closed at every speed; 1 when it does not
  (a failed check, the speeds named); 2 on bad input (nothing written); 3 on a numerical
  failure. The verdict with a safety factor is `strutt margin`.

Examples:
  strutt preload reports/cases/dual_pinion.toml
  strutt preload reports/cases/robot_joint.toml --rpm 20:1000:200
  strutt preload reports/cases/robot_joint.toml --rpm 20:1000:100 --mesh-phase 0:1:50";

/// Required pre-load of a [drive] case against speed.
#[derive(Debug, clap::Args)]
#[command(after_long_help = GUIDE)]
pub struct Args {
    /// Case file with a [drive] table.
    case: PathBuf,
    /// Pinion speeds MIN:MAX:N (rpm), endpoints included.
    #[arg(long, value_name = "MIN:MAX:N")]
    rpm: Option<String>,
    /// Output directory (default reports/out/<case>/preload).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print preload.json to stdout as well as writing it.
    #[arg(long)]
    json: bool,
    /// Skip the charts.
    #[arg(long)]
    no_charts: bool,
    /// [train] cases: mesh-phase axis MIN:MAX:N (periodic, MAX excluded) of the mesh named
    /// by --mesh (default the second): the (speed × γ) map of the required pre-load, its
    /// empty bands and the best placement.
    #[arg(long, value_name = "MIN:MAX:N")]
    mesh_phase: Option<String>,
    /// [train] cases: the mesh of --mesh-phase.
    #[arg(long, value_name = "NAME")]
    mesh: Option<String>,
}

/// N equally spaced speeds from a to b.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Estimate the RK4 work (steps) of a sweep and refuse absurd ones before starting.
pub fn check_work(
    model: &DriveModel,
    rpms: &[f64],
    opts: &PeriodicOptions,
) -> Result<f64, CliError> {
    let mut steps = 0.0;
    for &r in rpms {
        let lin = DriveLinear::new(model, r).map_err(map_err)?;
        steps += (lin.omega_max() * lin.period() / opts.wh).max(64.0);
    }
    // 48-dimensional RK4 steps: ≈ 2 µs each on one core.
    if steps > 5e8 {
        return Err(CliError::Input(format!(
            "pre-load sweep too large: ≈ {steps:.3e} RK4 steps (limit 5e8); raise the lowest speed or use fewer points"
        )));
    }
    Ok(steps)
}

/// Run: every case form loads as a gear train; the study refuses one without a pre-load
/// pattern, naming the key.
pub fn run(args: Args) -> Result<u8, CliError> {
    crate::cmd::preload_train::run(
        &args.case,
        args.rpm.as_deref(),
        args.mesh_phase.as_deref(),
        args.mesh.as_deref(),
        args.out.clone(),
        args.json,
        args.no_charts,
    )
}
