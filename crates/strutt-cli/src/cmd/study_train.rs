//! `strutt study` on a `[train]` case with designed meshes: the excitation, the dynamic factor
//! at the operating speed, the stability headroom over the speed range and the required
//! pre-load against one design variable.
use crate::common::{CliError, Csv, csv_num as n, default_out_named, to_json, write_atomic};
use serde::Serialize;
use std::path::{Path, PathBuf};
use strutt_mesh::Variable;
use strutt_mesh::study::STUDY_ORDERS;
use strutt_model::case::{CaseFile, check_name, safe_name};
use strutt_model::view::sig4;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};
use strutt_study::design::{DesignStudy, DesignStudyOptions, design_study};

#[derive(Serialize)]
struct Output<'a> {
    tool: &'static str,
    version: &'static str,
    case: &'a str,
    case_file: String,
    variable: &'static str,
    axis: [f64; 2],
    study: &'a DesignStudy,
}

fn points_csv(s: &DesignStudy) -> String {
    let mut head = vec![s.variable.name().to_string()];
    let names: Vec<String> = s.points[0].meshes.iter().map(|m| m.mesh.clone()).collect();
    for m in &names {
        head.extend(
            ["load_n", "k_mean_n_per_m", "variation_pp_percent"]
                .iter()
                .map(|c| format!("{m}_{c}")),
        );
        head.extend((1..=STUDY_ORDERS).map(|j| format!("{m}_kappa{j}")));
        head.extend(
            ["te_pp_loaded_um", "ste_pp_um", "eps_alpha", "eps_beta"]
                .iter()
                .map(|c| format!("{m}_{c}")),
        );
    }
    head.extend(
        [
            "k_v_loaded",
            "contact_kept",
            "min_stability_margin",
            "min_margin_rpm",
            "unstable_speeds",
            "required_preload_nm",
        ]
        .map(String::from),
    );
    let mut csv = Csv::new(&head);
    for p in &s.points {
        let mut row = vec![n(p.value)];
        for m in &p.meshes {
            row.extend([
                n(m.load_n),
                n(m.mean_stiffness_n_per_m),
                n(m.variation_pp_percent),
            ]);
            row.extend(m.kappa.iter().map(|&k| n(k)));
            row.extend([
                n(m.te_pp_loaded_um),
                n(m.ste_pp_um),
                n(m.contact_ratios[0]),
                n(m.contact_ratios[1]),
            ]);
        }
        row.extend([
            p.dynamic_factor_loaded.map_or(String::new(), n),
            p.contact_kept.to_string(),
            n(p.min_stability_margin),
            n(p.min_margin_rpm),
            p.unstable_speeds.to_string(),
            p.required_preload.map_or(String::new(), n),
        ]);
        csv.row(row);
    }
    csv.to_text()
}

fn charts(s: &DesignStudy, case: &str) -> Vec<(Chart, &'static str)> {
    let x = s.variable.name().to_string();
    let pts = &s.points;
    let mut out = vec![];
    let kappa = LineChart {
        title: format!("{case}: stiffness harmonics κ_j of each designed mesh against {x}"),
        x_label: x.clone(),
        y_label: "κ_j at the mesh's static load".into(),
        series: (0..pts[0].meshes.len())
            .flat_map(|m| {
                (0..STUDY_ORDERS).map(move |j| Series {
                    name: format!("{} κ_{}", pts[0].meshes[m].mesh, j + 1),
                    points: pts
                        .iter()
                        .map(|p| (p.value, p.meshes[m].kappa[j]))
                        .collect(),
                    style: if m == 0 {
                        LineStyle::Solid
                    } else {
                        LineStyle::Dashed
                    },
                    color: Some(j),
                })
            })
            .collect(),
        legend: LegendPosition::Right,
        ..Default::default()
    };
    out.push((kappa.into(), "study_kappa"));
    let dynamics = LineChart {
        title: format!(
            "{case}: K_v at {} rpm and stability headroom min(1 − ρ) over the range against {x}",
            sig4(s.operating_rpm)
        ),
        x_label: x.clone(),
        y_label: "K_v (loaded mesh), 1 − ρ".into(),
        series: vec![
            Series {
                name: "K_v = max F / static F".into(),
                points: pts
                    .iter()
                    .filter_map(|p| p.dynamic_factor_loaded.map(|k| (p.value, k)))
                    .collect(),
                style: LineStyle::Solid,
                color: Some(0),
            },
            Series {
                name: "min 1 − ρ over the range".into(),
                points: pts
                    .iter()
                    .map(|p| (p.value, p.min_stability_margin))
                    .collect(),
                style: LineStyle::Dashed,
                color: Some(1),
            },
        ],
        legend: LegendPosition::Right,
        ..Default::default()
    };
    out.push((dynamics.into(), "study_dynamics"));
    if pts.iter().any(|p| p.required_preload.is_some()) {
        let pre = LineChart {
            title: format!("{case}: largest required pre-load over the range against {x}"),
            x_label: x,
            y_label: "required pre-load (N m)".into(),
            series: vec![Series {
                name: "required pre-load".into(),
                points: pts
                    .iter()
                    .filter_map(|p| p.required_preload.map(|k| (p.value, k)))
                    .collect(),
                style: LineStyle::Solid,
                color: Some(0),
            }],
            legend: LegendPosition::Hidden,
            ..Default::default()
        };
        out.push((pre.into(), "study_preload"));
    }
    out
}

/// Output options of the train design study.
pub struct Options {
    /// Speeds of the stability and pre-load grid.
    pub speeds: usize,
    /// Output directory.
    pub out: Option<PathBuf>,
    /// Skip the charts.
    pub no_plots: bool,
    /// Print study.json instead of the table.
    pub json: bool,
}

/// Run the train design study of `case` (already parsed `file`).
pub fn run(
    case: &Path,
    file: CaseFile,
    var: Variable,
    axis: &strutt_model::case::Axis,
    o: Options,
) -> Result<u8, CliError> {
    let name = match &file.name {
        Some(n) => {
            check_name(n)?;
            n.clone()
        }
        None => safe_name(
            &case
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "study".into()),
        ),
    };
    let opts = DesignStudyOptions {
        rpm_range: file.margin.as_ref().and_then(|m| m.rpm_range),
        speeds: o.speeds,
    };
    let values = axis.values();
    let s = design_study(&file, var, &values, "--vary", &opts)?;
    let out = o.out.unwrap_or_else(|| default_out_named(&name, "study"));
    let doc = Output {
        tool: "strutt",
        version: env!("CARGO_PKG_VERSION"),
        case: &name,
        case_file: case.display().to_string(),
        variable: var.name(),
        axis: [axis.min, axis.max],
        study: &s,
    };
    let text = to_json(&doc)?;
    write_atomic(&out.join("study.json"), text.as_bytes())?;
    write_atomic(&out.join("study.csv"), points_csv(&s).as_bytes())?;
    if !o.no_plots {
        let cs = charts(&s, &name);
        let stems: Vec<PathBuf> = cs.iter().map(|(_, st)| out.join(st)).collect();
        let list: Vec<(&Chart, &Path)> = cs
            .iter()
            .zip(&stems)
            .map(|((c, _), p)| (c, p.as_path()))
            .collect();
        strutt_plot::save_all(&list).map_err(|e| CliError::Io(format!("study charts: {e}")))?;
    }
    if o.json {
        print!("{text}");
        return Ok(0);
    }
    let range = match s.rpm_grid.as_slice() {
        [one] => format!("at {} rpm only (no [margin] rpm_range)", sig4(*one)),
        g => format!(
            "over {}–{} rpm ({} speeds)",
            sig4(g[0]),
            sig4(g[g.len() - 1]),
            g.len()
        ),
    };
    println!(
        "case: {name}   study of {} over {}…{} ({} points); K_v at {} rpm, stability headroom {range}",
        var.name(),
        sig4(axis.min),
        sig4(axis.max),
        axis.n,
        sig4(s.operating_rpm)
    );
    let w = var.name().len().max(10);
    let mut head = format!("  {:>w$}", var.name());
    for m in &s.points[0].meshes {
        head += &format!(
            "  {:>9}  {:>9}  {:>7}  {:>7}  {:>7}",
            format!("{} W N", m.mesh),
            "k_m N/µm",
            "Δk_pp %",
            "κ_1",
            "TE pp"
        );
    }
    head += &format!(
        "  {:>7}  {:>8}  {:>9}  {:>9}",
        "K_v", "min 1−ρ", "at rpm", "pre-load"
    );
    println!("{head}");
    for p in &s.points {
        let mut row = format!("  {:>w$}", sig4(p.value));
        for m in &p.meshes {
            row += &format!(
                "  {:>9}  {:>9}  {:>7}  {:>7}  {:>7}",
                sig4(m.load_n),
                sig4(m.mean_stiffness_n_per_m * 1e-6),
                sig4(m.variation_pp_percent),
                sig4(m.kappa[0]),
                sig4(m.te_pp_loaded_um)
            );
        }
        row += &format!(
            "  {:>7}  {:>8}  {:>9}  {:>9}",
            p.dynamic_factor_loaded.map_or("–".into(), sig4),
            sig4(p.min_stability_margin),
            sig4(p.min_margin_rpm),
            p.required_preload.map_or("–".into(), sig4)
        );
        if !p.contact_kept {
            row += "  (a mesh opens at the operating speed: K_v of the linear orbit)";
        }
        println!("{row}");
    }
    if let Some(best) = s.points.iter().min_by(|a, b| {
        let k = |p: &strutt_study::design::DesignPoint| {
            p.dynamic_factor_loaded.unwrap_or(f64::INFINITY)
        };
        k(a).total_cmp(&k(b))
    }) && let Some(k) = best.dynamic_factor_loaded
    {
        println!(
            "smallest K_v: {} at {} = {}",
            sig4(k),
            var.name(),
            sig4(best.value)
        );
    }
    println!("wrote {}", out.display());
    Ok(0)
}
