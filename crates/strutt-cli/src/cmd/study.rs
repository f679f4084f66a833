//! `strutt study`: the mesh excitation of a `[mesh]` case against one design variable.
use crate::cmd::mesh;
use crate::common::{CliError, Csv, csv_num as n, default_out_named, to_json, write_atomic};
use serde::Serialize;
use std::path::{Path, PathBuf};
use strutt_mesh::study::STUDY_ORDERS;
use strutt_mesh::{MeshError, MeshInput, StudyPoint, Variable};
use strutt_model::case::Axis;
use strutt_model::view::sig4;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};

const LONG_HELP: &str = "\
A design study of the mesh excitation: every point is a full `strutt mesh` solve (thin-slice
model, exact load sharing) of the case with one design variable changed. Per point: the
mean mesh stiffness k_m, its variation in % peak-to-peak, the harmonics κ_1…κ_4 of k/k_m
(κ_n sets the width of the n-th primary tongue, Ω ≈ 2/n), the loaded and unloaded TE
peak-to-peak and the first TE harmonic, the contact ratios and the largest line load.

Variables (NAME in --vary NAME=MIN:MAX:N):
  load_n                W along the line of action (N)
  pinion_torque_nm      pinion torque (N m)
  helix_angle_deg       β (°)
  face_width_mm         b (mm)
  tip_relief_um         amount of every tip relief of the case; a case without one gets a
                        linear long relief ((ε_α − 1) p_bt) on both gears
  tip_relief_length_mm  length of every tip relief of the case
  crowning_um           the pinion's lead crowning C_β (µm)

On a [train] case whose meshes have a [train.mesh.design] table (the [mesh] keys without
teeth, module, pressure angle and load), every point also builds the train with each
designed mesh computed at its own static load (fixed point with the statics; the shape and
the equivalent STE e = δ_W − W/k of the mesh linearised there) and gives, against the
variable: the dynamic factor K_v = max F / static F of the loaded mesh at train.speed_rpm
(periodic forced response), the stability headroom min (1 − ρ) over --speeds speeds of
[margin] rpm_range (Floquet spectral radius ρ; the operating speed alone without a range),
the number of unstable speeds, and with a [train.preload] pattern the largest required
pre-load over the same speeds. The load variables do not apply there (a train mesh's load
is its static force).

Writes into --out (default reports/out/<case>/study):
  study.json, study.csv (one row per point), study_kappa.svg/.png, study_te.svg/.png
  ([mesh] case); study_kappa, study_dynamics and (with a pre-load) study_preload charts
  ([train] case)

Examples:
  strutt study reports/cases/spur_mesh.toml --vary tip_relief_um=0:40:21
  strutt study reports/cases/helical_mesh.toml --vary helix_angle_deg=0:30:31
  strutt study reports/cases/spur_design_train.toml --vary tip_relief_um=0:40:21";

/// Mesh excitation (κ harmonics, TE peak-to-peak) against one design variable; on a [train]
/// case with designed meshes also K_v, the stability headroom and the required pre-load.
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    /// Case file with a [mesh] table.
    case: PathBuf,
    /// The design variable and its range, NAME=MIN:MAX:N (see --help for the names).
    #[arg(long, value_name = "NAME=MIN:MAX:N")]
    vary: String,
    /// Output directory (default reports/out/<case>/study).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Print study.json on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// [train] cases: speeds of the stability and pre-load grid over [margin] rpm_range.
    #[arg(long, default_value_t = strutt_study::design::DEFAULT_SPEEDS)]
    speeds: usize,
}

/// Whether the case file holds a `[train]` table (else it is a `[mesh]` case).
fn train_case(path: &Path) -> Result<Option<strutt_model::case::CaseFile>, CliError> {
    let text = strutt_model::case::read_capped(path)?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| {
        CliError::Input(format!("{}: {}", path.display(), e.to_string().trim_end()))
    })?;
    if !table.contains_key("train") {
        return Ok(None);
    }
    strutt_model::case::CaseFile::from_toml(&text)
        .map(Some)
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

#[derive(Serialize)]
struct Output<'a> {
    tool: &'static str,
    version: &'static str,
    case: &'a str,
    case_file: String,
    input: &'a MeshInput,
    variable: &'static str,
    axis: [f64; 2],
    points: &'a [StudyPoint],
}

fn parse_vary(s: &str) -> Result<(Variable, Axis), CliError> {
    let names: Vec<&str> = Variable::ALL.iter().map(|(_, n)| *n).collect();
    let (name, range) = s.split_once('=').ok_or_else(|| {
        CliError::Input(format!(
            "invalid `--vary` = {s:?}: must be NAME=MIN:MAX:N with NAME one of {}",
            names.join(", ")
        ))
    })?;
    let var = Variable::parse(name.trim()).ok_or_else(|| {
        CliError::Input(format!(
            "invalid `--vary` name {name:?}: must be one of {}",
            names.join(", ")
        ))
    })?;
    let axis = Axis::parse(range).map_err(|e| CliError::Input(format!("invalid `--vary`: {e}")))?;
    axis.validate("--vary")
        .map_err(|e| CliError::Input(e.to_string()))?;
    if !(2..=strutt_mesh::study::MAX_STUDY_POINTS).contains(&axis.n) {
        return Err(CliError::Input(format!(
            "invalid `--vary` N = {}: must be an integer in [2, {}]",
            axis.n,
            strutt_mesh::study::MAX_STUDY_POINTS
        )));
    }
    Ok((var, axis))
}

fn points_csv(var: Variable, pts: &[StudyPoint]) -> String {
    let mut head = vec![
        var.name().to_string(),
        "load_n".into(),
        "k_mean_n_per_m".into(),
        "variation_pp_percent".into(),
    ];
    head.extend((1..=STUDY_ORDERS).map(|j| format!("kappa{j}")));
    head.extend(
        [
            "te_pp_loaded_um",
            "te_pp_unloaded_um",
            "te_e1_um",
            "eps_alpha",
            "eps_beta",
            "eps_gamma",
            "max_line_load_n_per_mm",
        ]
        .map(String::from),
    );
    let mut csv = Csv::new(&head);
    for p in pts {
        let mut row = vec![
            n(p.value),
            n(p.load_n),
            n(p.mean_stiffness_n_per_m),
            n(p.variation_pp_percent),
        ];
        row.extend(p.kappa.iter().map(|&k| n(k)));
        row.extend([
            n(p.te_pp_loaded_um),
            n(p.te_pp_unloaded_um),
            n(p.te_first_harmonic_um),
            n(p.eps_alpha),
            n(p.eps_beta),
            n(p.eps_gamma),
            n(p.max_line_load_n_per_mm),
        ]);
        csv.row(row);
    }
    csv.to_text()
}

fn charts(var: Variable, pts: &[StudyPoint], case: &str) -> Vec<(Chart, &'static str)> {
    let x_label = var.name().to_string();
    let kappa = LineChart {
        title: format!("{case}: stiffness harmonics κ_j of k/k_m against {x_label}"),
        x_label: x_label.clone(),
        y_label: "κ_j".into(),
        series: (0..STUDY_ORDERS)
            .map(|j| Series {
                name: format!("κ_{}", j + 1),
                points: pts.iter().map(|p| (p.value, p.kappa[j])).collect(),
                style: LineStyle::Solid,
                color: Some(j),
            })
            .collect(),
        legend: LegendPosition::Right,
        ..Default::default()
    };
    let te = LineChart {
        title: format!("{case}: transmission error peak-to-peak against {x_label}"),
        x_label,
        y_label: "TE peak-to-peak (µm)".into(),
        series: vec![
            Series {
                name: "loaded".into(),
                points: pts.iter().map(|p| (p.value, p.te_pp_loaded_um)).collect(),
                style: LineStyle::Solid,
                color: Some(0),
            },
            Series {
                name: "unloaded".into(),
                points: pts.iter().map(|p| (p.value, p.te_pp_unloaded_um)).collect(),
                style: LineStyle::Dashed,
                color: Some(1),
            },
        ],
        legend: LegendPosition::Right,
        ..Default::default()
    };
    vec![(kappa.into(), "study_kappa"), (te.into(), "study_te")]
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let (var, axis) = parse_vary(&args.vary)?;
    if let Some(file) = train_case(&args.case)? {
        return crate::cmd::study_train::run(
            &args.case,
            file,
            var,
            &axis,
            crate::cmd::study_train::Options {
                speeds: args.speeds,
                out: args.out,
                no_plots: args.no_plots,
                json: args.json,
            },
        );
    }
    let (name, _, base) = mesh::load(&args.case)?;
    let values = axis.values();
    let pts = strutt_mesh::study(&base.input, var, &values, "--vary").map_err(|e| match e {
        MeshError::Input(m) => CliError::from(m),
        MeshError::Numerical(s) => CliError::Numerical(s),
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_named(&name, "study"));
    let doc = Output {
        tool: "strutt",
        version: env!("CARGO_PKG_VERSION"),
        case: &name,
        case_file: args.case.display().to_string(),
        input: &base.input,
        variable: var.name(),
        axis: [axis.min, axis.max],
        points: &pts,
    };
    let json = to_json(&doc)?;
    write_atomic(&out.join("study.json"), json.as_bytes())?;
    write_atomic(&out.join("study.csv"), points_csv(var, &pts).as_bytes())?;
    if !args.no_plots {
        let cs = charts(var, &pts, &name);
        let stems: Vec<PathBuf> = cs.iter().map(|(_, s)| out.join(s)).collect();
        let list: Vec<(&Chart, &Path)> = cs
            .iter()
            .zip(&stems)
            .map(|((c, _), p)| (c, p.as_path()))
            .collect();
        strutt_plot::save_all(&list).map_err(|e| CliError::Io(format!("study charts: {e}")))?;
    }
    if args.json {
        print!("{json}");
        return Ok(0);
    }
    println!(
        "case: {name}   study of {} over {}…{} ({} points), W = {} N at the case's load",
        var.name(),
        sig4(axis.min),
        sig4(axis.max),
        axis.n,
        sig4(base.load_n)
    );
    let w = var.name().len().max(10);
    println!(
        "  {:>w$}  {:>9}  {:>7}  {:>8}  {:>8}  {:>8}  {:>8}  {:>8}  {:>8}  {:>6}  {:>6}",
        var.name(),
        "k_m N/µm",
        "Δk_pp %",
        "κ_1",
        "κ_2",
        "κ_3",
        "κ_4",
        "TE pp µm",
        "TE0 pp",
        "ε_α",
        "ε_β"
    );
    for p in &pts {
        println!(
            "  {:>w$}  {:>9}  {:>7}  {:>8}  {:>8}  {:>8}  {:>8}  {:>8}  {:>8}  {:>6}  {:>6}",
            sig4(p.value),
            sig4(p.mean_stiffness_n_per_m * 1e-6),
            sig4(p.variation_pp_percent),
            sig4(p.kappa[0]),
            sig4(p.kappa[1]),
            sig4(p.kappa[2]),
            sig4(p.kappa[3]),
            sig4(p.te_pp_loaded_um),
            sig4(p.te_pp_unloaded_um),
            sig4(p.eps_alpha),
            sig4(p.eps_beta)
        );
    }
    if let Some(best) = pts
        .iter()
        .min_by(|a, b| a.te_pp_loaded_um.total_cmp(&b.te_pp_loaded_um))
    {
        println!(
            "smallest loaded TE peak-to-peak: {} µm at {} = {}",
            sig4(best.te_pp_loaded_um),
            var.name(),
            sig4(best.value)
        );
    }
    println!("wrote {}", out.display());
    Ok(0)
}
