//! `strutt reverse`: a reversal of a [drive] case (issue 12): lost motion, mesh forces and
//! contact states through a load and speed reversal, against half the required pre-load and
//! a single pinion with the same backlash.
use crate::cmd::drive::DriveProvenance;
use crate::common::drive_err as map_err;
use crate::common::{CliError, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use strutt_model::DriveCase;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series, VLine};
use strutt_sim::drive_contact::default_step;
use strutt_sim::drive_reverse::{ReverseOptions, ReverseStudyResult, reverse_study};

const GUIDE: &str = "\
What it computes:
  The nonlinear whole drive (one-sided contact at both meshes, backlash 2b each; classic RK4
  with every contact change located) through a reversal: the load torque goes T_L → −T_L
  linearly over [reverse] load_ramp, and the motor reverses the pinions from +speed_rpm to
  −speed_rpm over speed_ramp (trapezoidal speed through zero), both from [reverse] start.
  Mesh stiffness and STE follow the kinematic pinion angle, so their frequency passes
  through zero; the kinematic deceleration acts on every inertia (d'Alembert). The run
  starts on the periodic orbit at the initial speed.

  Lost motion: |mean φ_G after − mean φ_G before| (arcsec), the means over whole mesh periods
  of steady running before the reversal and at the end. Compared with the elastic windup
  2|T_L| ∂φ_G/∂T_L of the chains in contact (static compliance) and the backlash at the bull
  gear 2b/R_G. Three runs: the case; the case at half its required pre-load at speed_rpm;
  a single pinion (mesh B removed, no pre-load) with the same backlash.

[reverse] keys (defaults): speed_rpm ([drive] pinion_speed_rpm), start 0.5 s, speed_ramp
  0.2 s, load_ramp 0.2 s, duration 2 s. RK4 step h·ω_max = 0.1.

Writes into --out (default reports/out/<case>/reverse):
  reverse.json          options, required pre-load, per run: lost motion, windup, backlash,
                        separations and back-flank impacts per mesh, the sampled history
  reverse.csv           t and, per run, φ_G (arcsec), F_A, F_B (N), contact codes
                        (1 contact, 0 open, −1 back flank)
  reverse_position.svg/png   φ_G vs t, the three runs on one chart
  reverse_forces.svg/png     F_A, F_B vs t of the case and the half-pre-load run
  reverse_contact.svg/png    contact codes vs t (mesh A, mesh B of each run)
Exit 0; 2 bad input (nothing written); 3 numerical failure.

Examples:
  strutt reverse reports/cases/dual_pinion.toml
  strutt reverse reports/cases/dual_pinion.toml --json --no-charts";

/// Reversal of a [drive] case: lost motion, mesh forces and contact states.
#[derive(Debug, clap::Args)]
#[command(after_long_help = GUIDE)]
pub struct Args {
    /// Case file with a [drive] table (and optionally [reverse]).
    case: PathBuf,
    /// Output directory (default reports/out/<case>/reverse).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print reverse.json to stdout as well.
    #[arg(long)]
    json: bool,
    /// Skip the charts.
    #[arg(long)]
    no_charts: bool,
    /// History samples per run (2..=1000000).
    #[arg(long, default_value_t = 4000)]
    samples: usize,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    #[serde(flatten)]
    study: &'a ReverseStudyResult,
}

/// Cap on the RK4 steps of the three reversal runs (≈ 1e6 steps/s: about a minute).
const REVERSE_MAX_STEPS: f64 = 5e7;

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let dc = DriveCase::load(&args.case)?.ok_or_else(|| {
        CliError::Input(format!(
            "{} has no [drive] table: `strutt reverse` reverses a whole drive",
            args.case.display()
        ))
    })?;
    if !(2..=1_000_000).contains(&args.samples) {
        return Err(CliError::Input(format!(
            "invalid `--samples` = {}: must be in [2, 1000000]",
            args.samples
        )));
    }
    let st = dc.file.reverse.clone().unwrap_or_default();
    let speed = st.speed_rpm.or(dc.model.pinion_speed_rpm).ok_or_else(|| {
        CliError::Input(
            "missing speed: give [reverse] speed_rpm or [drive] pinion_speed_rpm".into(),
        )
    })?;
    let opts = ReverseOptions {
        speed_rpm: speed,
        start: st.start.unwrap_or(0.5),
        speed_ramp: st.speed_ramp.unwrap_or(0.2),
        load_ramp: st.load_ramp.unwrap_or(0.2),
        duration: st.duration.unwrap_or(2.0),
        wh: 0.1,
        samples: args.samples,
    };
    opts.validate()
        .map_err(|e| CliError::Input(e.to_string().replace("invalid `", "invalid `reverse.")))?;
    // Work estimate before the runs: three runs of duration/h RK4 steps, h resolving the
    // free vibrations and the mesh excitation at the initial speed.
    let w_nat = default_step(&dc.model, 1.0).recip();
    let w = strutt_sim::drive_contact::fastest_frequency(&dc.model, opts.speed_rpm);
    let steps = 3.0 * opts.duration * w / opts.wh;
    if steps > REVERSE_MAX_STEPS {
        use strutt_model::view::sig4;
        // Largest speed whose excitation fits: j ω_e ≤ cap wh / (3 duration).
        let w_cap = REVERSE_MAX_STEPS * opts.wh / (3.0 * opts.duration);
        let j = strutt_sim::drive_contact::excitation_order(&dc.model);
        let rpm_cap =
            w_cap * 60.0 / (2.0 * std::f64::consts::PI * f64::from(dc.model.pinion_teeth) * j);
        return Err(CliError::Input(
            if w_nat * 3.0 * opts.duration / opts.wh > REVERSE_MAX_STEPS {
                format!(
                    "invalid `reverse.duration` = {}: ≈ {} RK4 steps for the drive's free vibrations alone (cap {REVERSE_MAX_STEPS:.0e}); shorten it",
                    opts.duration,
                    sig4(steps)
                )
            } else {
                format!(
                    "invalid `reverse.speed_rpm` = {}: the step must resolve the mesh excitation (order {j} of {} Hz), ≈ {} RK4 steps over the three runs (cap {REVERSE_MAX_STEPS:.0e}); at most {} rpm for this duration ({} s)",
                    opts.speed_rpm,
                    sig4(f64::from(dc.model.pinion_teeth) * opts.speed_rpm / 60.0),
                    sig4(steps),
                    sig4(rpm_cap),
                    sig4(opts.duration)
                )
            },
        ));
    }
    let res = reverse_study(&dc.model, &opts).map_err(map_err)?;
    if res
        .runs
        .iter()
        .any(|r| !(r.lost_motion_arcsec.is_finite() && r.before_arcsec.is_finite()))
    {
        return Err(CliError::Numerical("non-finite lost motion".into()));
    }
    let ca = crate::common::CaseArgs::file_only(args.case.clone());
    let doc = Output {
        provenance: DriveProvenance::of(&dc, &dc.model, &ca),
        study: &res,
    };
    let json = to_json(&doc)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&dc.name, "reverse"));
    let charts = if args.no_charts {
        vec![]
    } else {
        charts(&dc.name, &res)
    };
    write_atomic(&out_dir.join("reverse.json"), json.as_bytes())?;
    write_atomic(&out_dir.join("reverse.csv"), csv(&res).as_bytes())?;
    for (c, n) in &charts {
        let (w, h) = c.default_size();
        strutt_plot::save(c, &out_dir.join(n), w, h).map_err(|e| {
            CliError::Io(format!("cannot write {}: {e}", out_dir.join(n).display()))
        })?;
    }
    if args.json {
        print!("{json}");
    } else {
        print!("{}", table(&dc.name, &res));
        println!("wrote {}", out_dir.display());
    }
    Ok(0)
}

fn table(name: &str, r: &ReverseStudyResult) -> String {
    use strutt_model::view::sig4;
    let o = &r.options;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case: {name}   reversal at {} s: speed ±{} rpm over {} s, load ramp {} s, {} s simulated",
        sig4(o.start),
        sig4(o.speed_rpm),
        sig4(o.speed_ramp),
        sig4(o.load_ramp),
        sig4(o.duration)
    );
    let _ = writeln!(s, "before the reversal: {}", r.at_rest_before.describe());
    let _ = writeln!(
        s,
        "after the reversal (load reversed): {}",
        r.at_rest_after.describe()
    );
    let _ = writeln!(
        s,
        "required pre-load at {} rpm: {} N m",
        sig4(o.speed_rpm),
        sig4(r.required_preload)
    );
    let _ = writeln!(
        s,
        "  run                                            pre-load   lost motion   windup     2b/R_G    lost A/B (separations)   back-flank impacts A/B"
    );
    for run in &r.runs {
        let e = &run.history.events;
        let _ = writeln!(
            s,
            "  {:<46} {:>8}   {:>9}\"   {:>8}\"  {:>8}\"   {:>3} / {:<3}                 {:>3} / {:<3}",
            run.label,
            sig4(run.preload_torque),
            sig4(run.lost_motion_arcsec),
            sig4(run.elastic_windup_arcsec),
            sig4(run.backlash_arcsec),
            e[0].separations.len(),
            e[1].separations.len(),
            e[0].back_flank_impacts.len(),
            e[1].back_flank_impacts.len()
        );
    }
    if r.runs.len() == 3 {
        let _ = writeln!(
            s,
            "the pre-load buys {} arcsec of lost motion against the single pinion ({}\" vs {}\")",
            sig4(r.runs[2].lost_motion_arcsec - r.runs[0].lost_motion_arcsec),
            sig4(r.runs[0].lost_motion_arcsec),
            sig4(r.runs[2].lost_motion_arcsec)
        );
    }
    s
}

fn csv(r: &ReverseStudyResult) -> String {
    let mut s = String::from("t_s");
    for (i, _) in r.runs.iter().enumerate() {
        let _ = write!(
            s,
            ",run{i}_phi_G_arcsec,run{i}_F_A_N,run{i}_F_B_N,run{i}_contact_A,run{i}_contact_B"
        );
    }
    s.push('\n');
    let n = r.runs.iter().map(|x| x.history.t.len()).min().unwrap_or(0);
    for k in 0..n {
        let _ = write!(s, "{:.9e}", r.runs[0].history.t[k]);
        for run in &r.runs {
            let h = &run.history;
            let _ = write!(
                s,
                ",{:.9e},{:.9e},{:.9e},{},{}",
                h.position_error_arcsec[k],
                h.force[k][0],
                h.force[k][1],
                h.contact[k][0],
                h.contact[k][1]
            );
        }
        s.push('\n');
    }
    s
}

fn charts(name: &str, r: &ReverseStudyResult) -> Vec<(Chart, &'static str)> {
    let o = &r.options;
    let vl = vec![
        VLine {
            x: o.start,
            label: Some("reversal".into()),
        },
        VLine {
            x: o.start + o.speed_ramp.max(o.load_ramp),
            label: None,
        },
    ];
    let pos = Chart::Line(LineChart {
        title: format!("{name} — bull-gear position error through a reversal"),
        x_label: "time (s)".into(),
        y_label: "position error φ_G (arcsec)".into(),
        series: r
            .runs
            .iter()
            .enumerate()
            .map(|(i, run)| Series {
                name: format!("{} (lost {:.3}\")", run.label, run.lost_motion_arcsec),
                points: run
                    .history
                    .t
                    .iter()
                    .zip(&run.history.position_error_arcsec)
                    .map(|(&t, &p)| (t, p))
                    .collect(),
                style: LineStyle::Solid,
                color: Some(i),
            })
            .collect(),
        vlines: vl.clone(),
        legend: LegendPosition::Auto,
        ..Default::default()
    });
    let mut fs = Vec::new();
    for (i, run) in r.runs.iter().take(2).enumerate() {
        for c in 0..2 {
            fs.push(Series {
                name: format!("{} F_{}", ["case", "half pre-load"][i], ["A", "B"][c]),
                points: run
                    .history
                    .t
                    .iter()
                    .zip(&run.history.force)
                    .map(|(&t, f)| (t, f[c]))
                    .collect(),
                style: if c == 0 {
                    LineStyle::Solid
                } else {
                    LineStyle::Dashed
                },
                color: Some(i),
            });
        }
    }
    let t_end = o.duration;
    fs.push(Series {
        name: "zero force".into(),
        points: vec![(0.0, 0.0), (t_end, 0.0)],
        style: LineStyle::Dotted,
        color: Some(5),
    });
    let forces = Chart::Line(LineChart {
        title: format!("{name} — mesh forces through a reversal"),
        x_label: "time (s)".into(),
        y_label: "mesh force (N)".into(),
        series: fs,
        vlines: vl.clone(),
        legend: LegendPosition::Auto,
        ..Default::default()
    });
    let mut cs = Vec::new();
    for (i, run) in r.runs.iter().enumerate() {
        for c in 0..2 {
            if i == 2 && c == 1 {
                continue;
            }
            let off = -3.0 * (2 * i + c) as f64;
            cs.push(Series {
                name: format!(
                    "{} mesh {} (offset {off})",
                    ["case", "half", "single"][i],
                    ["A", "B"][c]
                ),
                points: run
                    .history
                    .t
                    .iter()
                    .zip(&run.history.contact)
                    .map(|(&t, s)| (t, off + s[c] as f64))
                    .collect(),
                style: LineStyle::Solid,
                color: Some(i),
            });
        }
    }
    let contact = Chart::Line(LineChart {
        title: format!(
            "{name} — contact states (1 contact, 0 open, −1 back flank; offset per curve)"
        ),
        x_label: "time (s)".into(),
        y_label: "contact code + offset".into(),
        series: cs,
        vlines: vl,
        legend: LegendPosition::Auto,
        ..Default::default()
    });
    vec![
        (pos, "reverse_position"),
        (forces, "reverse_forces"),
        (contact, "reverse_contact"),
    ]
}
