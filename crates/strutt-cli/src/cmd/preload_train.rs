//! `strutt preload` on a `[train]` case: the pre-load that keeps every mesh of any gear train
//! closed, per speed and over speed × a mesh phase, through the application layer.
use crate::cmd::train::describe;
use crate::common::{CliError, to_json, write_atomic_with};
use std::fmt::Write;
use std::io::Write as _;
use std::path::PathBuf;
use strutt_model::view::sig4;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series, XBand};
use strutt_study::TrainCase;
use strutt_study::preload::{PreloadResult, preload_study};
use strutt_train::preload::{Feasibility, PreloadSweep};

/// Points listed in the text per sweep.
const TEXT_POINTS: usize = 12;

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn axis(flag: &str, s: &str, periodic: bool) -> Result<Vec<f64>, CliError> {
    let a = strutt_model::case::Axis::parse(s)
        .map_err(|e| CliError::Input(format!("invalid `{flag}` = {s:?}: {e}")))?;
    a.check_distinct()
        .map_err(|e| CliError::Input(format!("invalid `{flag}`: {e}")))?;
    Ok(if periodic {
        (0..a.n)
            .map(|i| a.min + (a.max - a.min) * i as f64 / a.n as f64)
            .collect()
    } else {
        linspace(a.min, a.max, a.n)
    })
}

/// Run on a `[train]` case. Exit 1 when the case's pre-load does not keep every mesh closed
/// over the sweep (or a speed has no feasible pre-load).
pub fn run(
    case_path: &std::path::Path,
    rpm: Option<&str>,
    mesh_phase: Option<&str>,
    mesh: Option<&str>,
    out: Option<PathBuf>,
    json: bool,
    no_charts: bool,
) -> Result<u8, CliError> {
    let case = TrainCase::load(case_path)?;
    let train = &case.train;
    let rpms = match (rpm, case.rpm_range) {
        (Some(s), _) => axis("--rpm", s, false)?,
        (None, Some([a, b])) => linspace(a, b, 200),
        (None, None) => {
            return Err(CliError::Input(
                "missing `--rpm MIN:MAX:N` (or [margin] rpm_range in the case)".into(),
            ));
        }
    };
    let phase = match mesh_phase {
        None => {
            if mesh.is_some() {
                return Err(CliError::Input("`--mesh` needs `--mesh-phase`".into()));
            }
            None
        }
        Some(s) => {
            let name = mesh
                .map(str::to_string)
                .unwrap_or_else(|| train.meshes.get(1).unwrap_or(&train.meshes[0]).name.clone());
            let m = train.mesh_index(&name).ok_or_else(|| {
                CliError::Input(format!(
                    "invalid `--mesh` = {name:?}: must be one of {}",
                    train
                        .meshes
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            Some((m, axis("--mesh-phase", s, true)?))
        }
    };
    let r = preload_study(&case, &rpms, phase)?;
    let code = match &r {
        PreloadResult::Sweep {
            case_preload_sufficient,
            ..
        } => u8::from(!case_preload_sufficient),
        PreloadResult::Map(_) => 0,
    };
    let out_dir = out.unwrap_or_else(|| crate::common::default_out_named(&case.name, "preload"));
    let o = strutt_study::json::preload(&case, &case_path.display().to_string(), &r);
    let text = to_json(&o)?;
    if let (PreloadResult::Sweep { sweep, .. }, false) = (&r, no_charts) {
        let c = chart(&case.name, sweep, train.preload_magnitude());
        let (w, h) = c.default_size();
        strutt_plot::save(&c, &out_dir.join("preload"), w, h)
            .map_err(|e| CliError::Io(format!("cannot write the chart: {e}")))?;
    }
    if let PreloadResult::Sweep {
        sweep, stability, ..
    } = &r
    {
        let csv = sweep_csv(train, sweep, stability);
        write_atomic_with(&out_dir.join("preload.csv"), |f| {
            f.write_all(csv.as_bytes())
        })?;
    }
    write_atomic_with(&out_dir.join("preload.json"), |f| {
        f.write_all(text.as_bytes())
    })?;
    if json {
        print!("{text}");
        return Ok(code);
    }
    let mut s = String::new();
    let _ = writeln!(s, "case: {} — {}", case.name, describe(train));
    match &r {
        PreloadResult::Sweep {
            sweep,
            case_preload_sufficient,
            stability,
        } => {
            s.push_str(&sweep_text(train, sweep, Some(stability)));
            s.push_str(&stability_text(stability));
            let _ = writeln!(
                s,
                "{}: the case's pre-load {} N m {}",
                if *case_preload_sufficient {
                    "check passed"
                } else {
                    "CHECK FAILED"
                },
                sig4(train.preload_magnitude()),
                if *case_preload_sufficient {
                    "keeps every mesh closed at every speed of the sweep"
                } else {
                    "does not keep every mesh closed at every speed of the sweep"
                }
            );
        }
        PreloadResult::Map(m) => {
            let _ = writeln!(
                s,
                "pre-load map: {} speeds × {} phases of mesh {}",
                m.rpms.len(),
                m.gammas.len(),
                train.meshes[m.mesh].name
            );
            match &m.best {
                Some(b) => {
                    let _ = writeln!(
                        s,
                        "best placement: γ = {}{} needs {} N m at most (at {} rpm){}",
                        sig4(b.gamma),
                        b.angle_deg
                            .map_or(String::new(), |a| format!(" ({} °)", sig4(a))),
                        sig4(b.largest.required),
                        sig4(b.largest.rpm),
                        if b.has_empty_band {
                            "; every phase has a band where no pre-load works"
                        } else {
                            ", with no empty band"
                        }
                    );
                }
                None => {
                    let _ = writeln!(s, "no phase has a feasible pre-load over the whole range");
                }
            }
            let with_bands = m.sweeps.iter().filter(|w| !w.bands.is_empty()).count();
            let _ = writeln!(
                s,
                "{with_bands} of {} phases have a band where no pre-load keeps every mesh closed",
                m.gammas.len()
            );
        }
    }
    let _ = writeln!(s, "wrote {}", out_dir.display());
    print!("{s}");
    Ok(code)
}

/// The speed runs where the all-closed orbit is unstable, with their instability types.
fn stability_text(st: &[strutt_study::preload::OrbitStability]) -> String {
    let mut s = String::new();
    let mut runs: Vec<(f64, f64, f64)> = vec![];
    let mut k = 0;
    while k < st.len() {
        if !st[k].unstable() {
            k += 1;
            continue;
        }
        let start = k;
        let mut worst = 0.0_f64;
        while k < st.len() && st[k].unstable() {
            worst = worst.max(st[k].spectral_radius);
            k += 1;
        }
        runs.push((st[start].rpm, st[k - 1].rpm, worst));
    }
    if runs.is_empty() {
        let _ = writeln!(
            s,
            "the all-closed orbit is stable at every speed (Floquet ρ < 1 within its error)"
        );
    } else {
        let _ = writeln!(
            s,
            "WARNING: the all-closed orbit is UNSTABLE (parametric resonance) at {} of {} speeds — there the drive does not follow the orbit the pre-load is sized on:",
            st.iter().filter(|p| p.unstable()).count(),
            st.len()
        );
        for (a, b, rho) in runs {
            let _ = writeln!(s, "  {}–{} rpm (ρ up to {})", sig4(a), sig4(b), sig4(rho));
        }
    }
    s
}

fn sweep_text(
    train: &strutt_model::train::GearTrain,
    w: &PreloadSweep,
    stability: Option<&[strutt_study::preload::OrbitStability]>,
) -> String {
    use strutt_train::preload::Criterion;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "required pre-load (every mesh closed over the period), {} speeds:",
        w.points.len()
    );
    let _ = writeln!(
        s,
        "columns: the pre-load magnitude P (N m) each mesh and contact condition needs — `M: F ≥ 0` = max_t[−F_M⁰/s_M] keeps mesh M's force ≥ 0, `M: u ≥ 0` = max_t[−u_M⁰/v_M] its deflection (a negative value: that mesh stays closed with no pre-load); required = the largest; feasible = the interval of pre-loads that keep every mesh closed"
    );
    let mut head = format!("  {:>10}  {:>11}", "rpm", "required");
    for m in &train.meshes {
        for c in ["F", "u"] {
            let _ = write!(head, "  {:>11}", format!("{}: {c} ≥ 0", m.name));
        }
    }
    let _ = writeln!(s, "{head}  feasible (N m)");
    let step = (w.points.len() / TEXT_POINTS).max(1);
    let last = w.points.len().saturating_sub(1);
    for (k, p) in w.points.iter().enumerate() {
        if k % step != 0 && k != last {
            continue;
        }
        let unstable = stability.is_some_and(|st| st.get(k).is_some_and(|o| o.unstable()));
        let what = match (&p.feasibility, p.required) {
            (Feasibility::Empty { reason, .. }, _) => format!("none works: {reason}"),
            (Feasibility::Interval { hi, .. }, Some(req)) => match hi {
                Some(h) => format!("{} … {}", sig4(req), sig4(h.value)),
                None => format!("≥ {}", sig4(req)),
            },
            _ => "–".into(),
        };
        let mut row = format!(
            "  {:>10}  {:>11}",
            sig4(p.rpm),
            p.required.map_or("–".to_string(), sig4)
        );
        for m in 0..train.meshes.len() {
            for c in [Criterion::Force, Criterion::Deflection] {
                let v = p
                    .constraints
                    .iter()
                    .find(|x| x.mesh == m && x.criterion == c)
                    .and_then(|x| x.lo);
                let _ = write!(row, "  {:>11}", v.map_or("–".to_string(), sig4));
            }
        }
        let _ = writeln!(
            s,
            "{row}  {what}{}",
            if unstable {
                "   orbit UNSTABLE: not claimed"
            } else {
                ""
            }
        );
    }
    for b in &w.bands {
        let _ = writeln!(
            s,
            "EMPTY BAND {}–{} rpm: {}",
            sig4(b.from_rpm),
            sig4(b.to_rpm),
            b.reason
        );
    }
    if let Some(l) = &w.largest {
        if l.at_band_edge {
            let _ = writeln!(
                s,
                "the required pre-load grows without bound toward the edges of the empty band(s): no largest required is claimed (the value where the edge refinement stopped, {} N m at {} rpm, is in the JSON)",
                sig4(l.required),
                sig4(l.rpm)
            );
        } else {
            let _ = writeln!(
                s,
                "largest required (refined between grid speeds): {} N m at {} rpm",
                sig4(l.required),
                sig4(l.rpm)
            );
        }
    }
    s
}

fn chart(name: &str, w: &PreloadSweep, case_preload: f64) -> Chart {
    let req: Vec<(f64, f64)> = w
        .points
        .iter()
        .map(|p| (p.rpm, p.required.unwrap_or(f64::NAN)))
        .collect();
    let upper: Vec<(f64, f64)> = w
        .points
        .iter()
        .map(|p| match &p.feasibility {
            Feasibility::Interval { hi: Some(h), .. } => (p.rpm, h.value),
            _ => (p.rpm, f64::NAN),
        })
        .collect();
    let (a, b) = (
        w.points.first().map_or(0.0, |p| p.rpm),
        w.points.last().map_or(1.0, |p| p.rpm),
    );
    let mut series = vec![
        Series {
            name: "required (every mesh closed)".into(),
            points: req,
            style: LineStyle::Solid,
            color: Some(0),
        },
        Series {
            name: format!("case pre-load {} N m", sig4(case_preload)),
            points: vec![(a, case_preload), (b, case_preload)],
            style: LineStyle::Dashed,
            color: Some(1),
        },
    ];
    if upper.iter().any(|p| p.1.is_finite()) {
        series.push(Series {
            name: "upper end of the feasible interval".into(),
            points: upper,
            style: LineStyle::Solid,
            color: Some(3),
        });
    }
    Chart::Line(LineChart {
        title: format!("{name} — required pre-load"),
        x_label: "input speed (rpm)".into(),
        y_label: "pre-load P (N m)".into(),
        series,
        bands: w
            .bands
            .iter()
            .map(|b| XBand {
                x_min: b.from_rpm,
                x_max: b.to_rpm,
                label: Some("no pre-load works".into()),
            })
            .collect(),
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}

/// preload.csv: one row per speed — rpm, required_Nm, then `<mesh>_force_Nm` and
/// `<mesh>_deflection_Nm` (the pre-load each condition needs; empty: that condition never
/// binds), upper_Nm (empty: unbounded), feasible (0 in an empty band), orbit_stable,
/// spectral_radius. Full precision.
fn sweep_csv(
    train: &strutt_model::train::GearTrain,
    w: &PreloadSweep,
    stability: &[strutt_study::preload::OrbitStability],
) -> String {
    use strutt_train::preload::Criterion;
    let mut s = String::from("rpm,required_Nm");
    for m in &train.meshes {
        let _ = write!(s, ",{0}_force_Nm,{0}_deflection_Nm", m.name);
    }
    s.push_str(",upper_Nm,feasible,orbit_stable,spectral_radius\n");
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
    for (k, p) in w.points.iter().enumerate() {
        let _ = write!(s, "{:e},{}", p.rpm, opt(p.required));
        for m in 0..train.meshes.len() {
            for c in [Criterion::Force, Criterion::Deflection] {
                let v = p
                    .constraints
                    .iter()
                    .find(|x| x.mesh == m && x.criterion == c)
                    .and_then(|x| x.lo);
                let _ = write!(s, ",{}", opt(v));
            }
        }
        let (upper, feasible) = match &p.feasibility {
            Feasibility::Interval { hi, .. } => (hi.as_ref().map(|h| h.value), 1),
            _ => (None, 0),
        };
        let st = stability.get(k);
        let _ = writeln!(
            s,
            ",{},{feasible},{},{}",
            opt(upper),
            st.map_or(String::new(), |o| u8::from(!o.unstable()).to_string()),
            st.map_or(String::new(), |o| format!("{:e}", o.spectral_radius))
        );
    }
    s
}
