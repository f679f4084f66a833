//! `strutt preload`: the pre-load a [drive] case needs against speed (issue 12), and the
//! pre-load check of `strutt margin` on a drive.
use crate::cmd::drive::DriveProvenance;
use crate::cmd::response_drive::map_err;
use crate::common::{CliError, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use strutt_model::view::sig4;
use strutt_model::{DriveCase, DriveModel};
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series, XBand};
use strutt_sim::drive_forced::{
    Criterion, DriveLinear, PeriodicOptions, PreloadCheck, preload_check,
};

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

/// Parse `MIN:MAX:N` (rpm) for `flag`.
pub fn parse_rpm_axis(flag: &str, s: &str) -> Result<Vec<f64>, CliError> {
    let bad = || {
        CliError::Input(format!(
            "invalid `{flag}` = `{s}`: expected MIN:MAX:N with 0 < MIN ≤ MAX (rpm) and N in [1, 100000]"
        ))
    };
    let p: Vec<&str> = s.split(':').collect();
    if p.len() != 3 {
        return Err(bad());
    }
    let a: f64 = p[0].trim().parse().map_err(|_| bad())?;
    let b: f64 = p[1].trim().parse().map_err(|_| bad())?;
    let n: usize = p[2].trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite() && a > 0.0 && b >= a && (1..=100_000).contains(&n)) {
        return Err(bad());
    }
    Ok(linspace(a, b, n))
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

/// The speeds of a pre-load study: `--rpm`, else [margin] rpm_range with preload_points.
pub fn speeds(dc: &DriveCase, flag: Option<&str>) -> Result<Vec<f64>, CliError> {
    if let Some(s) = flag {
        return parse_rpm_axis("--rpm", s);
    }
    let m = dc.file.margin.as_ref();
    match m.and_then(|m| m.rpm_range) {
        Some([a, b]) => Ok(linspace(
            a,
            b,
            m.and_then(|m| m.preload_points).unwrap_or(200),
        )),
        None => Err(CliError::Input(
            "missing speeds: give `--rpm MIN:MAX:N` or [margin] rpm_range in the case".into(),
        )),
    }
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

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    options: &'a PeriodicOptions,
    #[serde(flatten)]
    check: &'a PreloadCheck,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if crate::cmd::train::is_train_case(Some(&args.case)) {
        return crate::cmd::preload_train::run(
            &args.case,
            args.rpm.as_deref(),
            args.mesh_phase.as_deref(),
            args.mesh.as_deref(),
            args.out.clone(),
            args.json,
            args.no_charts,
        );
    }
    if args.mesh_phase.is_some() || args.mesh.is_some() {
        return Err(CliError::Input(
            "`--mesh-phase` and `--mesh` apply to [train] cases (write the drive as a [train] to map its pre-load over the mesh phase)".into(),
        ));
    }
    let dc = DriveCase::load(&args.case)?.ok_or_else(|| {
        CliError::Input(format!(
            "{} has no [drive] table: `strutt preload` sizes the pre-load of a whole drive",
            args.case.display()
        ))
    })?;
    let rpms = speeds(&dc, args.rpm.as_deref())?;
    if args.rpm.is_some() {
        crate::cmd::drive::check_speeds(&dc.model, "--rpm", &rpms)?;
    }
    let opts = PeriodicOptions::sweep();
    check_work(&dc.model, &rpms, &opts)?;
    let check = preload_check(&dc.model, &rpms, 1.0, &opts).map_err(map_err)?;
    // Exit 3 where no pre-load works: no feasible pre-load at all, or the case's pre-load
    // above the upper end of the feasible interval (more pre-load cannot help there) — at
    // the speeds where the linear orbit is stable (elsewhere nothing is claimed).
    let tp = dc.model.preload_torque;
    let stable_points = || {
        check
            .points
            .iter()
            .zip(&check.stability)
            .filter(|(_, s)| !s.unstable())
            .map(|(p, _)| p)
    };
    let none: Vec<f64> = stable_points()
        .filter(|p| !p.sufficient_exists)
        .map(|p| p.rpm)
        .collect();
    let above: Vec<f64> = stable_points()
        .filter(|p| p.sufficient_exists && p.upper.is_some_and(|u| tp > u))
        .map(|p| p.rpm)
        .collect();
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&dc.name, "preload"));
    let ca = crate::common::CaseArgs::file_only(args.case.clone());
    let doc = Output {
        provenance: DriveProvenance::of(&dc, &dc.model, &ca),
        options: &opts,
        check: &check,
    };
    let json = to_json(&doc)?;
    let chart = if args.no_charts {
        None
    } else {
        Some(chart(&dc.name, &check))
    };
    write_atomic(&out_dir.join("preload.json"), json.as_bytes())?;
    write_atomic(&out_dir.join("preload.csv"), csv(&check).as_bytes())?;
    if let Some(c) = chart {
        save(&c, &out_dir.join("preload"))?;
    }
    if args.json {
        print!("{json}");
    } else {
        print!("{}", table(&dc.name, &check));
        println!("contact state: {}", dc.statics.describe());
        println!("wrote {}", out_dir.display());
    }
    if none.is_empty() && above.is_empty() {
        return Ok(0);
    }
    if !none.is_empty() {
        eprintln!(
            "error: no pre-load keeps both meshes closed at {} speed(s): {} rpm (the feasible interval is empty)",
            none.len(),
            list_rpm(&none)
        );
    }
    if !above.is_empty() {
        eprintln!(
            "error: the case's pre-load {tp} N m is above the feasible interval at {} speed(s): {} rpm (there the pre-load itself opens a mesh)",
            above.len(),
            list_rpm(&above)
        );
    }
    Ok(3)
}

/// Speeds as a short list (at most 8, then the count).
fn list_rpm(r: &[f64]) -> String {
    let mut s: Vec<String> = r.iter().take(8).map(|v| format!("{v:.3}")).collect();
    if r.len() > 8 {
        s.push(format!("… ({} more)", r.len() - 8));
    }
    s.join(", ")
}

fn save(chart: &Chart, stem: &Path) -> Result<(), CliError> {
    let (w, h) = chart.default_size();
    strutt_plot::save(chart, stem, w, h)
        .map_err(|e| CliError::Io(format!("cannot write {}: {e}", stem.display())))
}

fn binding(p: &strutt_sim::drive_forced::RequiredPreload) -> String {
    format!(
        "{} {}",
        ["A", "B"][p.binding_mesh],
        match p.binding {
            Criterion::Force => "force",
            Criterion::Deflection => "deflection",
        }
    )
}

fn csv(c: &PreloadCheck) -> String {
    let mut s = String::from(
        "rpm,required_Nm,force_A_Nm,force_B_Nm,deflection_A_Nm,deflection_B_Nm,binding,case_over_required,upper_Nm,feasible,orbit_stable,spectral_radius\n",
    );
    let f = |v: f64| {
        if v.is_finite() {
            format!("{v:.10e}")
        } else {
            String::new()
        }
    };
    for (p, st) in c.points.iter().zip(&c.stability) {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            f(p.rpm),
            f(p.required),
            f(p.force[0]),
            f(p.force[1]),
            f(p.deflection[0]),
            f(p.deflection[1]),
            binding(p),
            f(c.case_preload / p.required),
            p.upper.map_or(String::new(), f),
            p.sufficient_exists,
            !st.unstable(),
            f(st.spectral_radius)
        );
    }
    s
}

/// What the columns of the table are (printed above it, and in `--help`).
const COLUMNS: &str = "\
columns: the pre-load torque T_pre (N m at each pinion) that each contact condition needs at that
  speed — `A: F ≥ 0` keeps the mesh-A force ≥ 0 all period, `A: u ≥ 0` keeps the mesh-A deflection
  ≥ 0 (the nonlinear model's contact condition), likewise B (a negative value: the mesh stays closed
  even with no pre-load); `required` is the largest of the four, `binding` the mesh and condition
  that gives it; `case/req` the case's pre-load over it; `feasible ≤` the upper end of the
  feasible pre-load interval (∞: none)";

/// Text table (about 20 rows) and the summary.
pub fn table(name: &str, c: &PreloadCheck) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case: {name}   required pre-load against speed (both meshes closed all period)"
    );
    let _ = writeln!(s, "{COLUMNS}");
    let _ = writeln!(
        s,
        "{:>9}  {:>9}  {:>9} {:>9}  {:>9} {:>9}  {:<16} {:>9}  {:>10}",
        "rpm",
        "required",
        "A: F ≥ 0",
        "A: u ≥ 0",
        "B: F ≥ 0",
        "B: u ≥ 0",
        "binding",
        "case/req",
        "feasible ≤"
    );
    let _ = writeln!(
        s,
        "{:>9}  {:>9}  {:>9} {:>9}  {:>9} {:>9}  {:<16} {:>9}  {:>10}",
        "", "(N m)", "(N m)", "(N m)", "(N m)", "(N m)", "", "", "(N m)"
    );
    let stride = c.points.len().div_ceil(20).max(1);
    for (i, p) in c.points.iter().enumerate() {
        if i % stride != 0 && i + 1 != c.points.len() {
            continue;
        }
        let _ = writeln!(
            s,
            "{:>9}  {:>9}  {:>9} {:>9}  {:>9} {:>9}  {:<16} {:>9}  {:>10}{}",
            sig4(p.rpm),
            if p.sufficient_exists {
                sig4(p.required)
            } else {
                "none".to_string()
            },
            sig4(p.force[0]),
            sig4(p.deflection[0]),
            sig4(p.force[1]),
            sig4(p.deflection[1]),
            binding(p),
            sig4(c.case_preload / p.required),
            if !p.sufficient_exists {
                "none (empty)".to_string()
            } else {
                p.upper.map_or("∞".to_string(), sig4)
            },
            if c.stability[i].unstable() {
                "   orbit UNSTABLE: not claimed"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(
        s,
        "static limit (no STE, 2 R_G F_pre = T_L for symmetric chains): {} N m",
        sig4(c.static_required)
    );
    let _ = writeln!(
        s,
        "largest required: {} N m at {} rpm; case pre-load {} N m; smallest case/required {}",
        sig4(c.max_required),
        sig4(c.max_required_rpm),
        c.case_preload,
        sig4(c.min_ratio)
    );
    for u in &c.unstable {
        let _ = writeln!(
            s,
            "WARNING: the linear periodic orbit is UNSTABLE at {}–{} rpm (worst at {} rpm: {}): the drive does not follow it there, the required pre-load is not claimed (shaded on the chart)",
            sig4(u.rpm_from),
            sig4(u.rpm_to),
            sig4(u.worst_rpm),
            u.reason
        );
    }
    if c.shortfalls.is_empty() && c.unstable.is_empty() {
        let _ = writeln!(
            s,
            "the case's pre-load keeps both meshes closed at every speed"
        );
    } else if c.shortfalls.is_empty() {
        let _ = writeln!(
            s,
            "the case's pre-load keeps both meshes closed at every speed where the linear orbit is stable"
        );
    } else {
        for f in &c.shortfalls {
            let what = match f.kind {
                strutt_sim::drive_forced::FailKind::Short => "SHORT",
                strutt_sim::drive_forced::FailKind::Excess => "ABOVE the feasible interval",
                strutt_sim::drive_forced::FailKind::NoFeasible => "NO feasible pre-load",
            };
            let _ = writeln!(
                s,
                "{what} at {}–{} rpm: worst by {} N m at {} rpm{}",
                sig4(f.rpm_from),
                sig4(f.rpm_to),
                sig4(f.worst_shortfall),
                sig4(f.worst_rpm),
                if f.no_feasible > 0 {
                    format!(" ({} speeds with no feasible pre-load)", f.no_feasible)
                } else {
                    String::new()
                }
            );
        }
    }
    s
}

fn chart(name: &str, c: &PreloadCheck) -> Chart {
    let upper: Vec<(f64, f64)> = c
        .points
        .iter()
        .map(|p| match p.upper {
            Some(u) if p.sufficient_exists => (p.rpm, u),
            _ => (f64::NAN, f64::NAN),
        })
        .collect();
    let has_upper = upper.iter().any(|p| p.0.is_finite());
    let (a, b) = (
        c.points.first().map_or(0.0, |p| p.rpm),
        c.points.last().map_or(1.0, |p| p.rpm),
    );
    let half = if c.points.len() > 1 {
        0.5 * (b - a) / (c.points.len() - 1) as f64
    } else {
        0.5
    };
    let bands = c
        .shortfalls
        .iter()
        .map(|f| XBand {
            x_min: (f.rpm_from - half).max(a),
            x_max: (f.rpm_to + half).min(b),
            label: Some("short".into()),
        })
        .chain(c.unstable.iter().map(|u| XBand {
            x_min: (u.rpm_from - half).max(a),
            x_max: (u.rpm_to + half).min(b),
            label: Some("orbit unstable".into()),
        }))
        .collect();
    // The required pre-load is not claimed where the orbit is unstable: leave gaps.
    let req: Vec<(f64, f64)> = c
        .points
        .iter()
        .zip(&c.stability)
        .map(|(p, s)| {
            if s.unstable() || !p.sufficient_exists {
                (p.rpm, f64::NAN)
            } else {
                (p.rpm, p.required)
            }
        })
        .collect();
    Chart::Line(LineChart {
        title: format!("{name} — required pre-load"),
        x_label: "pinion speed (rpm)".into(),
        y_label: "pre-load torque at each pinion (N m)".into(),
        series: vec![
            Series {
                name: "required (both meshes closed)".into(),
                points: req,
                style: LineStyle::Solid,
                color: Some(0),
            },
            Series {
                name: format!("case pre-load {:.4} N m", c.case_preload),
                points: vec![(a, c.case_preload), (b, c.case_preload)],
                style: LineStyle::Dashed,
                color: Some(1),
            },
            Series {
                name: "static limit (no STE)".into(),
                points: vec![(a, c.static_required), (b, c.static_required)],
                style: LineStyle::Dotted,
                color: Some(2),
            },
        ]
        .into_iter()
        .chain(has_upper.then(|| Series {
            name: "upper end of the feasible interval".into(),
            points: upper,
            style: LineStyle::Solid,
            color: Some(3),
        }))
        .collect(),
        bands,
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}
