//! `strutt mesh`: mesh stiffness, transmission error and load sharing of a spur or helical
//! pair from its tooth design (the `[mesh]` table).
use crate::common::{CliError, Csv, csv_num as n, default_out_named, to_json, write_atomic};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use strutt_mesh::{Mesh, MeshError, MeshInput, MeshResult};
use strutt_model::view::sig4;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};

const LONG_HELP: &str = "\
What it computes (thin-slice model):
  The face width is cut into slices; each is a spur contact whose point on the path of contact
  is shifted by z tan β_b (helical pairs). Each tooth pair in a slice has the stiffness per
  unit width of ISO 6336-1 (c′ in the middle of the path, 0.75 c′ at its ends over the
  double-contact lengths, so the mean is ISO's c_γα; or `stiffness_model = \"constant\"`),
  minus the flank modifications (tip/root relief, crowning, end relief). At every mesh
  position the approach δ is solved exactly so that the closed slices carry the load W:
  δ is the loaded transmission error, k = dW/dδ the mesh stiffness at that load, the
  smallest modification in contact the unloaded TE.

Case file: a `[mesh]` table (reports/cases/README.md lists every key), e.g.
  [mesh]
  teeth = [24, 192]        module_mm = 6.0        helix_angle_deg = 15.0
  face_width_mm = 40.0     pinion_torque_nm = 400.0
  [mesh.pinion]
  tip_relief = { amount_um = 12.0, length_mm = 4.0 }

Writes into --out (default reports/out/<case>/mesh):
  mesh.json           input, geometry, ISO intermediates, every table, the summary, and the
                      mesh shape { kind = \"tabulated\", values = [...] } for [model] stiffness
  mesh.csv            per position: θ, k, k/k_m, TE loaded/unloaded, load of each tooth pair
  mesh_face.csv       line load along the face: position, pair, slice, z, N/mm
  mesh_harmonics.csv  κ_j, φ_j of k/k_m and E_j, ψ_j of the loaded TE (µm, sine convention)
  mesh_stiffness / mesh_te / mesh_pair_load .svg/.png   charts

Exit codes: 0 ok; 2 bad input (the message names the key; nothing written); 3 numerical
failure or I/O.

Examples:
  strutt mesh reports/cases/helical_mesh.toml
  strutt mesh reports/cases/spur_mesh.toml --json";

/// Mesh stiffness k(θ), transmission error and load sharing of a gear pair from its tooth
/// design.
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    /// Case file with a [mesh] table.
    case: PathBuf,
    /// Output directory (default reports/out/<case>/mesh).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Print mesh.json on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

/// A mesh case file: a name, a description and the `[mesh]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshCase {
    name: Option<String>,
    #[serde(default)]
    description: String,
    mesh: MeshInput,
}

#[derive(Serialize)]
struct Output<'a> {
    tool: &'static str,
    version: &'static str,
    case: &'a str,
    case_file: String,
    #[serde(skip_serializing_if = "str::is_empty")]
    description: &'a str,
    input: &'a MeshInput,
    result: &'a MeshResult,
}

/// Load a mesh case (exit 2 on any problem, naming the key).
pub fn load(path: &Path) -> Result<(String, String, Mesh), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("cannot read {}: {e}", path.display())))?;
    let case: MeshCase = toml::from_str(&text).map_err(|e| {
        CliError::Input(format!(
            "{}: {} (a mesh case holds `name`, `description` and a [mesh] table)",
            path.display(),
            e.to_string().trim_end()
        ))
    })?;
    let name = match &case.name {
        Some(n) => {
            strutt_model::case::check_name(n)?;
            n.clone()
        }
        None => strutt_model::case::safe_name(
            &path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into()),
        ),
    };
    let mesh = Mesh::new(&case.mesh, "mesh")?;
    Ok((name, case.description, mesh))
}

fn mesh_error(e: MeshError) -> CliError {
    match e {
        MeshError::Input(m) => m.into(),
        MeshError::Numerical(s) => CliError::Numerical(s),
    }
}

/// Per-position table.
fn positions_csv(r: &MeshResult) -> String {
    let pairs = r.pair_load_n.first().map_or(0, Vec::len);
    let mut head: Vec<String> = [
        "theta_rad",
        "cycle",
        "k_n_per_m",
        "k_rel",
        "te_loaded_um",
        "te_unloaded_um",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    head.extend((0..pairs).map(|k| format!("pair{k}_n")));
    let mut csv = Csv::new(&head);
    let km = r.summary.mean_stiffness_n_per_m;
    for i in 0..r.positions {
        let mut row = vec![
            n(r.theta_rad[i]),
            n(i as f64 / r.positions as f64),
            n(r.stiffness_n_per_m[i]),
            n(r.stiffness_n_per_m[i] / km),
            n(r.te_loaded_um[i]),
            n(r.te_unloaded_um[i]),
        ];
        row.extend(r.pair_load_n[i].iter().map(|&p| n(p)));
        csv.row(row);
    }
    csv.to_text()
}

/// Line load along the face, long format.
fn face_csv(r: &MeshResult) -> String {
    let mut csv = Csv::new(&["position", "theta_rad", "pair", "slice", "z_mm", "n_per_mm"]);
    for (i, per_pair) in r.face_load_n_per_mm.iter().enumerate() {
        for (k, slices) in per_pair.iter().enumerate() {
            for (j, w) in slices.iter().enumerate() {
                csv.row(vec![
                    i.to_string(),
                    n(r.theta_rad[i]),
                    k.to_string(),
                    j.to_string(),
                    n(r.slice_z_mm[j]),
                    n(*w),
                ]);
            }
        }
    }
    csv.to_text()
}

fn harmonics_csv(r: &MeshResult) -> String {
    let mut csv = Csv::new(&["order", "kappa", "kappa_phase_rad", "te_um", "te_phase_rad"]);
    for te in &r.te_harmonics_um {
        let k = r.stiffness_harmonics.iter().find(|h| h.order == te.order);
        csv.row(vec![
            te.order.to_string(),
            n(k.map_or(0.0, |h| h.amplitude)),
            n(k.map_or(0.0, |h| h.phase)),
            n(te.amplitude),
            n(te.phase),
        ]);
    }
    csv.to_text()
}

fn cycle_points(r: &MeshResult, v: &[f64], scale: f64) -> Vec<(f64, f64)> {
    // One closed cycle: the first position repeated at θ = 2π.
    (0..=r.positions)
        .map(|i| (i as f64 / r.positions as f64, v[i % r.positions] * scale))
        .collect()
}

fn charts(r: &MeshResult, case: &str) -> Vec<(Chart, &'static str)> {
    let x_label = "mesh position θ/2π (mesh cycles)";
    let km = r.summary.mean_stiffness_n_per_m;
    let stiffness = LineChart {
        title: format!(
            "{case}: mesh stiffness at W = {} N ({} % peak-to-peak)",
            sig4(r.load_n),
            sig4(r.summary.variation_pp_percent)
        ),
        x_label: x_label.into(),
        y_label: "k (N/µm)".into(),
        x_range: Some((0.0, 1.0)),
        series: vec![
            Series {
                name: "k(θ) = dW/dδ".into(),
                points: cycle_points(r, &r.stiffness_n_per_m, 1e-6),
                style: LineStyle::Solid,
                color: Some(0),
            },
            Series {
                name: format!("mean k_m = {} N/µm", sig4(km * 1e-6)),
                points: vec![(0.0, km * 1e-6), (1.0, km * 1e-6)],
                style: LineStyle::Dashed,
                color: Some(1),
            },
            Series {
                name: format!(
                    "ISO 6336-1 c_γα b = {} N/µm",
                    sig4(r.summary.iso_mesh_stiffness_n_per_m * 1e-6)
                ),
                points: vec![
                    (0.0, r.summary.iso_mesh_stiffness_n_per_m * 1e-6),
                    (1.0, r.summary.iso_mesh_stiffness_n_per_m * 1e-6),
                ],
                style: LineStyle::Dotted,
                color: Some(2),
            },
        ],
        legend: LegendPosition::Right,
        ..Default::default()
    };
    let te = LineChart {
        title: format!(
            "{case}: transmission error (p-p loaded {} µm, unloaded {} µm)",
            sig4(r.summary.te_pp_loaded_um),
            sig4(r.summary.te_pp_unloaded_um)
        ),
        x_label: x_label.into(),
        y_label: "TE along the line of action (µm)".into(),
        x_range: Some((0.0, 1.0)),
        series: vec![
            Series {
                name: format!("loaded, W = {} N", sig4(r.load_n)),
                points: cycle_points(r, &r.te_loaded_um, 1.0),
                style: LineStyle::Solid,
                color: Some(0),
            },
            Series {
                name: "unloaded (geometric)".into(),
                points: cycle_points(r, &r.te_unloaded_um, 1.0),
                style: LineStyle::Dashed,
                color: Some(1),
            },
        ],
        legend: LegendPosition::Right,
        ..Default::default()
    };
    // One tooth pair through the mesh: pair k at position i has rolled k + i/N cycles.
    let pairs = r.pair_load_n.first().map_or(0, Vec::len);
    let passage: Vec<(f64, f64)> = (0..pairs)
        .flat_map(|k| {
            (0..r.positions).map(move |i| {
                (
                    k as f64 + i as f64 / r.positions as f64,
                    r.pair_load_n[i][k],
                )
            })
        })
        .collect();
    let pair = LineChart {
        title: format!(
            "{case}: load on one tooth pair through the mesh (W = {} N)",
            sig4(r.load_n)
        ),
        x_label: "mesh cycles since the pair entered contact".into(),
        y_label: "tooth-pair load (N)".into(),
        series: vec![Series {
            name: "pair load".into(),
            points: passage,
            style: LineStyle::Solid,
            color: Some(0),
        }],
        legend: LegendPosition::Hidden,
        ..Default::default()
    };
    vec![
        (stiffness.into(), "mesh_stiffness"),
        (te.into(), "mesh_te"),
        (pair.into(), "mesh_pair_load"),
    ]
}

fn summary_text(name: &str, m: &Mesh, r: &MeshResult) -> String {
    use std::fmt::Write;
    let g = &r.geometry;
    let c = &r.pair_stiffness;
    let s = &r.summary;
    let mut t = String::new();
    let kind = if g.helix_angle_deg > 0.0 {
        format!("helical, β = {}°", sig4(g.helix_angle_deg))
    } else {
        "spur".into()
    };
    let _ = writeln!(
        t,
        "case: {name}   {}/{} {kind}, m_n = {} mm, α_n = {}°, b = {} mm, x = [{}, {}]",
        g.teeth[0],
        g.teeth[1],
        sig4(g.normal_module_mm),
        sig4(g.normal_pressure_angle_deg),
        sig4(g.face_width_mm),
        sig4(g.profile_shift[0]),
        sig4(g.profile_shift[1])
    );
    let _ = writeln!(
        t,
        "geometry: a_w = {} mm, α_wt = {}°, d_a = {} / {} mm, p_bt = {} mm, path of contact g_α = {} mm",
        sig4(g.centre_distance_mm),
        sig4(g.working_pressure_angle_deg),
        sig4(g.tip_diameter_mm[0]),
        sig4(g.tip_diameter_mm[1]),
        sig4(g.base_pitch_mm),
        sig4(g.path_of_contact_mm)
    );
    let _ = writeln!(
        t,
        "contact ratios: ε_α = {}, ε_β = {}, ε_γ = {}",
        sig4(g.eps_alpha),
        sig4(g.eps_beta),
        sig4(g.eps_gamma)
    );
    let _ = writeln!(
        t,
        "load: W = {} N along the line of action (F_t/b = {} N/mm); ISO 6336-1: c′ = {}, c_γα = {} N/(mm µm) (line-load factor {})",
        sig4(r.load_n),
        sig4(c.line_load_n_per_mm),
        sig4(c.c_prime),
        sig4(c.c_gamma_alpha),
        sig4(c.load_factor)
    );
    let _ = writeln!(
        t,
        "mesh stiffness k(θ) = dW/dδ ({} positions × {} slices, pair model {}):",
        r.positions,
        r.slices,
        match m.input.stiffness_model {
            strutt_mesh::PairModel::Iso6336 => "iso6336",
            strutt_mesh::PairModel::Constant => "constant",
        }
    );
    let _ = writeln!(
        t,
        "  mean k_m = {} N/m (k_m/b = {} N/(mm µm); ISO c_γα b = {} N/m), min {}, max {}",
        sig4(s.mean_stiffness_n_per_m),
        sig4(s.mean_stiffness_per_width),
        sig4(s.iso_mesh_stiffness_n_per_m),
        sig4(s.min_stiffness_n_per_m),
        sig4(s.max_stiffness_n_per_m)
    );
    let _ = writeln!(
        t,
        "  variation {} % peak-to-peak",
        sig4(s.variation_pp_percent)
    );
    let _ = writeln!(
        t,
        "  harmonics κ_j of k/k_m (κ_n drives the n-th primary tongue, Ω ≈ 2/n):"
    );
    for h in &r.stiffness_harmonics {
        let _ = writeln!(
            t,
            "    κ_{:<2} = {:<10} φ = {} rad",
            h.order,
            sig4(h.amplitude),
            sig4(h.phase)
        );
    }
    let _ = writeln!(
        t,
        "transmission error: loaded {} µm peak-to-peak (mean {} µm), unloaded {} µm peak-to-peak",
        sig4(s.te_pp_loaded_um),
        sig4(s.te_mean_loaded_um),
        sig4(s.te_pp_unloaded_um)
    );
    let te: Vec<String> = r
        .te_harmonics_um
        .iter()
        .take(3)
        .map(|h| format!("E_{} = {} µm", h.order, sig4(h.amplitude)))
        .collect();
    let _ = writeln!(t, "  loaded TE harmonics: {}", te.join(", "));
    let _ = writeln!(
        t,
        "loads: largest tooth-pair load {} N, largest line load {} N/mm",
        sig4(s.max_pair_load_n),
        sig4(s.max_line_load_n_per_mm)
    );
    let _ = writeln!(
        t,
        "mesh shape k/k_m ({} samples): mesh.json → result.shape, for `[model] stiffness`",
        r.positions
    );
    t
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    let (name, description, mesh) = load(&args.case)?;
    let r = mesh.solve().map_err(mesh_error)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_named(&name, "mesh"));
    let doc = Output {
        tool: "strutt",
        version: env!("CARGO_PKG_VERSION"),
        case: &name,
        case_file: args.case.display().to_string(),
        description: &description,
        input: &mesh.input,
        result: &r,
    };
    let json = to_json(&doc)?;
    write_atomic(&out.join("mesh.json"), json.as_bytes())?;
    write_atomic(&out.join("mesh.csv"), positions_csv(&r).as_bytes())?;
    write_atomic(&out.join("mesh_face.csv"), face_csv(&r).as_bytes())?;
    write_atomic(
        &out.join("mesh_harmonics.csv"),
        harmonics_csv(&r).as_bytes(),
    )?;
    if !args.no_plots {
        let cs = charts(&r, &name);
        let stems: Vec<PathBuf> = cs.iter().map(|(_, s)| out.join(s)).collect();
        let list: Vec<(&Chart, &Path)> = cs
            .iter()
            .zip(&stems)
            .map(|((c, _), p)| (c, p.as_path()))
            .collect();
        strutt_plot::save_all(&list).map_err(|e| CliError::Io(format!("mesh charts: {e}")))?;
    }
    if args.json {
        print!("{json}");
        return Ok(0);
    }
    print!("{}", summary_text(&name, &mesh, &r));
    println!("wrote {}", out.display());
    Ok(0)
}
