//! `strutt frc` on a [drive] case: mesh-force envelopes of the periodic forced response
//! (both meshes in contact) against pinion speed (issue 12).
use crate::cmd::drive::{self, DriveProvenance};
use crate::common::drive_err as map_err;
use crate::common::{CaseArgs, CliError, to_json, write_atomic};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use strutt_model::DriveCase;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series, XBand};
use strutt_sim::drive_forced::{DriveResponse, PeriodicOptions, drive_response};

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    method: &'static str,
    options: &'a PeriodicOptions,
    /// Speeds where a mesh is not closed over the period in the linear solution (open at
    /// rest, or min F or min u ≤ 0).
    opening_rpm: Vec<f64>,
    /// Speeds where contact is lost on the linear orbit (a mesh of the analysed contact
    /// state opens): its values there are "linear (contact assumed)", not valid.
    contact_lost_rpm: Vec<f64>,
    /// Speeds where the linear periodic orbit is not stable (parametric resonance): not
    /// what the drive does; nothing is claimed there.
    unstable_rpm: Vec<f64>,
    /// Runs of unstable speeds with the reason (type and tongue).
    unstable: Vec<strutt_sim::drive_forced::UnstableRun>,
    points: &'a [DriveResponse],
}

/// Run on a drive case.
#[allow(clippy::too_many_arguments)]
pub fn run(
    dc: DriveCase,
    args: &CaseArgs,
    rpm_min: f64,
    rpm_max: f64,
    points: usize,
    out: Option<PathBuf>,
    json: bool,
    no_charts: bool,
) -> Result<u8, CliError> {
    drive::reject_single_mesh_flags(args)?;
    // One speed has no curve: --rpm / --omega were ignored here (the default range ran).
    if args.rpm.is_some() || args.omega.is_some() {
        return Err(CliError::Input(format!(
            "`{}` is one speed; a [drive] frc curve spans `--rpm-min` to `--rpm-max` with `--points` speeds (one speed: `strutt response CASE --rpm R`)",
            if args.rpm.is_some() {
                "--rpm"
            } else {
                "--omega"
            }
        )));
    }
    if let Some(o) = &out {
        crate::common::check_out_dir(o, "--out")?;
    }
    let mut model = dc.model.clone();
    drive::apply_overrides(&mut model, args.kappa, None)?;
    if !(rpm_min.is_finite() && rpm_min > 0.0 && rpm_max >= rpm_min && rpm_max.is_finite()) {
        return Err(CliError::Input(format!(
            "invalid `--rpm-min` = {rpm_min} / `--rpm-max` = {rpm_max}: need 0 < rpm-min ≤ rpm-max"
        )));
    }
    if !(1..=100_000).contains(&points) {
        return Err(CliError::Input(format!(
            "invalid `--points` = {points}: must be in [1, 100000]"
        )));
    }
    drive::check_speeds(&model, "--rpm-min", &[rpm_min])?;
    drive::check_speeds(&model, "--rpm-max", &[rpm_max])?;
    let rpms = crate::cmd::preload::linspace(rpm_min, rpm_max, points);
    let opts = PeriodicOptions::sweep();
    crate::cmd::preload::check_work(&model, &rpms, &opts)?;
    let tp = model.preload_torque;
    let res: Vec<DriveResponse> = rpms
        .par_iter()
        .map(|&r| drive_response(&model, r, &opts))
        .collect::<Result<_, _>>()
        .map_err(map_err)?;
    if let Some(r) = res.iter().find(|r| {
        !(r.force[0].max.is_finite() && r.force[1].min.is_finite() && r.dynamic_factor.is_finite())
    }) {
        return Err(CliError::Numerical(format!(
            "non-finite mesh force at {} rpm",
            r.rpm
        )));
    }
    if let Some(r) = res.iter().find(|r| !r.required.required.is_finite()) {
        return Err(CliError::Numerical(format!(
            "no finite pre-load keeps both meshes closed at {} rpm (the response of the both-closed drive to the pre-load changes sign over the period)",
            r.rpm
        )));
    }
    let stab: Vec<_> = res
        .iter()
        .map(|r| {
            r.stability
                .clone()
                .ok_or_else(|| CliError::Numerical(format!("no stability at {} rpm", r.rpm)))
        })
        .collect::<Result<_, _>>()?;
    let unstable = strutt_sim::drive_forced::unstable_runs(&stab);
    let valid =
        |r: &DriveResponse| r.contact_kept && r.stability.as_ref().is_some_and(|s| !s.unstable());
    let out_dir = out.unwrap_or_else(|| crate::common::default_out_named(&dc.name, "frc"));
    let doc = Output {
        provenance: DriveProvenance::of(&dc, &model, args),
        method: "exact periodic solve per speed (y0 = (I − Φ)⁻¹ y_p(T), classic RK4), both meshes in contact",
        options: &opts,
        opening_rpm: res
            .iter()
            .filter(|r| !r.both_closed)
            .map(|r| r.rpm)
            .collect(),
        contact_lost_rpm: res
            .iter()
            .filter(|r| !r.contact_kept)
            .map(|r| r.rpm)
            .collect(),
        unstable_rpm: stab
            .iter()
            .filter(|s| s.unstable())
            .map(|s| s.rpm)
            .collect(),
        unstable,
        points: &res,
    };
    let text = to_json(&doc)?;
    let charts = if no_charts {
        vec![]
    } else {
        vec![
            (
                force_chart(&dc.name, &res, &bands(&res)),
                "frc_drive_forces",
            ),
            (
                position_chart(&dc.name, &res, &bands(&res)),
                "frc_drive_position",
            ),
        ]
    };
    write_atomic(&out_dir.join("frc_drive.json"), text.as_bytes())?;
    write_atomic(&out_dir.join("frc_drive.csv"), csv(&res).as_bytes())?;
    for (c, n) in &charts {
        save(c, &out_dir.join(n))?;
    }
    if json {
        print!("{text}");
    } else {
        use strutt_model::view::sig4;
        // "every speed" only of a grid: one speed is that speed.
        let (grid, every) = if points == 1 {
            (
                format!("1 speed, {} rpm", sig4(rpm_min)),
                format!("at the one speed computed ({} rpm)", sig4(rpm_min)),
            )
        } else {
            (
                format!("{points} speeds {}–{} rpm", sig4(rpm_min), sig4(rpm_max)),
                format!("at every one of the {points} speeds computed"),
            )
        };
        println!(
            "case: {}   mesh-force envelopes, {grid}, pre-load {} N m",
            dc.name,
            sig4(tp)
        );
        println!("  contact state: {}", dc.statics.describe());
        let ok: Vec<&DriveResponse> = res.iter().filter(|r| valid(r)).collect();
        match (
            ok.iter()
                .min_by(|a, b| a.force[1].min.total_cmp(&b.force[1].min)),
            ok.iter()
                .max_by(|a, b| a.dynamic_factor.total_cmp(&b.dynamic_factor)),
        ) {
            (Some(wmin), Some(kmax)) => println!(
                "  over the {} of {points} speeds where the linear orbit is valid (stable, contact kept): smallest F_B {} N at {} rpm;  largest K_v {} at {} rpm",
                ok.len(),
                sig4(wmin.force[1].min),
                sig4(wmin.rpm),
                sig4(kmax.dynamic_factor),
                sig4(kmax.rpm)
            ),
            _ => println!("  the linear orbit is valid at none of the speeds"),
        }
        let lost: Vec<&DriveResponse> = res.iter().filter(|r| !r.contact_kept).collect();
        if !lost.is_empty() {
            let w = lost
                .iter()
                .min_by(|a, b| a.force[1].min.total_cmp(&b.force[1].min))
                .expect("non-empty");
            println!(
                "  CONTACT LOST on the linear orbit at {} of the speeds ({}–{} rpm, shaded): the values there are linear (contact assumed), not valid (linear (contact assumed) smallest F_B {} N at {} rpm); the valid orbit: `strutt response --rpm R` or `strutt sweep`",
                lost.len(),
                sig4(lost[0].rpm),
                sig4(lost[lost.len() - 1].rpm),
                sig4(w.force[1].min),
                sig4(w.rpm)
            );
        } else if doc.opening_rpm.is_empty() && doc.unstable.is_empty() {
            println!("  both meshes stay closed {every}");
        } else if doc.opening_rpm.is_empty() {
            println!(
                "  both meshes stay closed on the linear orbit {every}, but it is UNSTABLE at some (below)"
            );
        } else {
            println!(
                "  a mesh is OPEN at {} of the speeds ({}–{} rpm): see `strutt preload`",
                doc.opening_rpm.len(),
                sig4(doc.opening_rpm[0]),
                sig4(doc.opening_rpm[doc.opening_rpm.len() - 1])
            );
        }
        for u in &doc.unstable {
            println!(
                "  WARNING: linear orbit UNSTABLE at {}–{} rpm (shaded; worst ρ = {} at {} rpm: {}): not what the drive does, nothing claimed there",
                sig4(u.rpm_from),
                sig4(u.rpm_to),
                sig4(u.max_spectral_radius),
                sig4(u.worst_rpm),
                u.reason
            );
        }
        println!("wrote {}", out_dir.display());
    }
    Ok(0)
}

fn save(chart: &Chart, stem: &Path) -> Result<(), CliError> {
    let (w, h) = chart.default_size();
    strutt_plot::save(chart, stem, w, h)
        .map_err(|e| CliError::Io(format!("cannot write {}: {e}", stem.display())))
}

fn csv(res: &[DriveResponse]) -> String {
    let mut s = String::from(
        "rpm,F_A_min_N,F_A_mean_N,F_A_max_N,F_B_min_N,F_B_mean_N,F_B_max_N,K_v,position_error_ptp_arcsec,both_closed,required_preload_Nm,contact_kept,orbit_stable,spectral_radius\n",
    );
    for r in res {
        let _ = writeln!(
            s,
            "{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{},{:.10e},{},{},{:.10e}",
            r.rpm,
            r.force[0].min,
            r.force[0].mean,
            r.force[0].max,
            r.force[1].min,
            r.force[1].mean,
            r.force[1].max,
            r.dynamic_factor,
            r.position_error_ptp_arcsec,
            r.both_closed,
            r.required.required,
            r.contact_kept,
            r.stability.as_ref().is_some_and(|s| !s.unstable()),
            r.stability.as_ref().map_or(f64::NAN, |s| s.spectral_radius)
        );
    }
    s
}

/// Shaded speed bands: contact lost on the linear orbit, and linear orbit unstable.
fn bands(res: &[DriveResponse]) -> Vec<XBand> {
    let (a, b) = (res[0].rpm, res[res.len() - 1].rpm);
    let half = if res.len() > 1 {
        0.5 * (b - a) / (res.len() - 1) as f64
    } else {
        0.5
    };
    let mut out = Vec::new();
    let mut push_runs = |pred: &dyn Fn(&DriveResponse) -> bool, label: &str| {
        let mut i = 0;
        while i < res.len() {
            if pred(&res[i]) {
                let j0 = i;
                while i + 1 < res.len() && pred(&res[i + 1]) {
                    i += 1;
                }
                out.push(XBand {
                    x_min: (res[j0].rpm - half).max(a),
                    x_max: (res[i].rpm + half).min(b),
                    label: Some(label.into()),
                });
            }
            i += 1;
        }
    };
    push_runs(&|r| !r.contact_kept, "contact lost");
    push_runs(
        &|r| r.stability.as_ref().is_some_and(|s| s.unstable()),
        "orbit unstable",
    );
    out
}

fn force_chart(name: &str, res: &[DriveResponse], bands: &[XBand]) -> Chart {
    let ser = |n: &str, f: fn(&DriveResponse) -> f64, style, color| Series {
        name: n.into(),
        points: res.iter().map(|r| (r.rpm, f(r))).collect(),
        style,
        color: Some(color),
    };
    let (a, b) = (res[0].rpm, res[res.len() - 1].rpm);
    Chart::Line(LineChart {
        title: format!(
            "{name} — mesh forces over a mesh period vs speed (linear, contact assumed; shaded: not valid)"
        ),
        x_label: "pinion speed (rpm)".into(),
        y_label: "mesh force (N)".into(),
        series: vec![
            ser("F_A max", |r| r.force[0].max, LineStyle::Solid, 0),
            ser("F_A mean", |r| r.force[0].mean, LineStyle::Dotted, 0),
            ser("F_A min", |r| r.force[0].min, LineStyle::Solid, 0),
            ser("F_B max", |r| r.force[1].max, LineStyle::Solid, 1),
            ser("F_B mean", |r| r.force[1].mean, LineStyle::Dotted, 1),
            ser("F_B min", |r| r.force[1].min, LineStyle::Solid, 1),
            Series {
                name: "zero force (mesh opens)".into(),
                points: vec![(a, 0.0), (b, 0.0)],
                style: LineStyle::Dashed,
                color: Some(5),
            },
        ],
        bands: bands.to_vec(),
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}

fn position_chart(name: &str, res: &[DriveResponse], bands: &[XBand]) -> Chart {
    Chart::Line(LineChart {
        title: format!("{name} — bull-gear position error, peak-to-peak"),
        x_label: "pinion speed (rpm)".into(),
        y_label: "position error peak-to-peak (arcsec)".into(),
        series: vec![Series {
            name: "φ_G peak-to-peak".into(),
            points: res
                .iter()
                .map(|r| (r.rpm, r.position_error_ptp_arcsec))
                .collect(),
            style: LineStyle::Solid,
            color: Some(0),
        }],
        bands: bands.to_vec(),
        legend: LegendPosition::Hidden,
        ..Default::default()
    })
}
