//! `strutt map` on a `[train]` case: Floquet stability of any gear train over input speed ×
//! a mesh phase, a mesh's stiffness variation or a spring's stiffness, through the
//! application layer; map.json, and map.svg/png unless `--no-plots`.
use crate::cmd::train::describe;
use crate::common::{CliError, to_json, write_atomic, write_atomic_with};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;
use strutt_floquet::FloquetOptions;
use strutt_model::case::Axis;

use strutt_model::view::sig4;
use strutt_study::TrainCase;
use strutt_study::map::{MapParameter, TrainMap, map_study};

/// What the map command hands over for a `[train]` case.
pub struct TrainMapArgs {
    /// Case file.
    pub case: PathBuf,
    /// Speed axis (rpm of the input body).
    pub rpm: Option<Axis>,
    /// Mesh-phase axis (periodic, MAX excluded).
    pub mesh_phase: Option<Axis>,
    /// Variation axis (% peak-to-peak).
    pub variation: Option<Axis>,
    /// Spring-stiffness axis (N m/rad).
    pub spring_stiffness: Option<Axis>,
    /// The mesh of --mesh-phase / --variation.
    pub mesh: Option<String>,
    /// The spring of --spring-stiffness.
    pub spring: Option<String>,
    /// Tolerance.
    pub tolerance: Option<f64>,
    /// Threads.
    pub threads: Option<usize>,
    /// Output directory.
    pub out: Option<PathBuf>,
    /// map.json only.
    pub no_plots: bool,
    /// JSON summary.
    pub json: bool,
}

fn values(a: &Axis, field: &str, periodic: bool) -> Result<Vec<f64>, CliError> {
    a.validate(field)
        .map_err(|e| CliError::Input(e.to_string()))?;
    a.check_distinct()
        .map_err(|e| CliError::Input(format!("invalid `{field}`: {e}")))?;
    let n = a.n;
    Ok(if periodic {
        (0..n)
            .map(|i| a.min + (a.max - a.min) * i as f64 / n as f64)
            .collect()
    } else if n == 1 {
        vec![a.min]
    } else {
        (0..n)
            .map(|i| a.min + (a.max - a.min) * i as f64 / (n - 1) as f64)
            .collect()
    })
}

#[derive(Serialize)]
struct Summary<'a> {
    out_dir: String,
    files: Vec<String>,
    parameter: &'a MapParameter,
    shape: [usize; 2],
    stable_fraction: f64,
    boundaries: usize,
    liouville_residual_max: f64,
}

/// Run.
pub fn run(a: TrainMapArgs) -> Result<u8, CliError> {
    let case = TrainCase::load(&a.case)?;
    let train = &case.train;
    let given = [
        a.mesh_phase.is_some(),
        a.variation.is_some(),
        a.spring_stiffness.is_some(),
    ];
    if given.iter().filter(|g| **g).count() > 1 {
        return Err(CliError::Input(
            "give one of `--mesh-phase`, `--variation` and `--spring-stiffness` (the map's second axis)".into(),
        ));
    }
    let default_mesh = || train.meshes.get(1).unwrap_or(&train.meshes[0]).name.clone();
    let (parameter, ys) = if let Some(ax) = &a.variation {
        (
            MapParameter::Variation {
                mesh: a
                    .mesh
                    .clone()
                    .unwrap_or_else(|| train.meshes[0].name.clone()),
            },
            values(ax, "--variation", false)?,
        )
    } else if let Some(ax) = &a.spring_stiffness {
        let spring = match (&a.spring, train.springs.first()) {
            (Some(s), _) => s.clone(),
            (None, Some(s)) => s.name.clone(),
            (None, None) => {
                return Err(CliError::Input(
                    "`--spring-stiffness` needs a [[train.spring]] (this train has none)".into(),
                ));
            }
        };
        (
            MapParameter::SpringStiffness { spring },
            values(ax, "--spring-stiffness", false)?,
        )
    } else {
        let ax = a.mesh_phase.unwrap_or(Axis {
            min: 0.0,
            max: 1.0,
            n: 100,
        });
        (
            MapParameter::MeshPhase {
                mesh: a.mesh.clone().unwrap_or_else(default_mesh),
            },
            values(&ax, "--mesh-phase", true)?,
        )
    };
    let rpm_axis = match (&a.rpm, case.rpm_range) {
        (Some(ax), _) => *ax,
        (None, Some([lo, hi])) => Axis {
            min: lo,
            max: hi,
            n: 200,
        },
        (None, None) => {
            return Err(CliError::Input(
                "missing `--rpm MIN:MAX:N` (or [margin] rpm_range in the case)".into(),
            ));
        }
    };
    let rpm = values(&rpm_axis, "--rpm", false)?;
    let tolerance = a.tolerance.unwrap_or(strutt_floquet::DEFAULT_TOLERANCE);
    let opts = FloquetOptions {
        tolerance,
        ..FloquetOptions::default()
    };
    opts.validate()
        .map_err(|e| CliError::Input(e.to_string().replace("`tolerance`", "`--tolerance`")))?;
    if a.threads == Some(0) {
        return Err(CliError::Input(
            "invalid `--threads` = 0: must be ≥ 1".into(),
        ));
    }
    let map = strutt_map::in_pool(a.threads, || map_study(&case, &rpm, parameter, &ys, &opts))
        .map_err(|e| CliError::Input(e.to_string()))??;
    let limit = crate::cmd::floquet_train::LIOUVILLE_FACTOR * tolerance;
    if map.liouville_residual_max.is_nan() || map.liouville_residual_max > limit {
        return Err(CliError::Numerical(format!(
            "Liouville check failed: max residual {:.3e} > {limit:.1e} (1e3 × tolerance); nothing written",
            map.liouville_residual_max
        )));
    }
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&case.name, "map"));
    let y_label = map.parameter.label();
    let rendered = if a.no_plots {
        None
    } else {
        let chart = strutt_report::figures::map::drive_chart(
            &as_drive_map(&map),
            &format!("{}: gear-train stability", case.name),
            &y_label,
            &|r| r,
            case.rpm_range,
            None,
        );
        let mut chart = chart;
        chart.x_label = format!(
            "speed of {} (rpm)",
            case.train.bodies[case.train.input].name
        );
        let c = strutt_plot::Chart::Heat(chart);
        let (w, h) = c.default_size();
        let svg = strutt_plot::render_svg(&c, w, h)
            .map_err(|e| CliError::Io(format!("cannot render chart: {e}")))?;
        let png = strutt_plot::render_png(&c, w, h)
            .map_err(|e| CliError::Io(format!("cannot render chart: {e}")))?;
        Some((svg, png))
    };
    let file = strutt_study::json::map(&case, &a.case.display().to_string(), &opts, &map);
    crate::common::ensure_finite(&file)?;
    let text = serde_json::to_vec(&file)
        .map_err(|e| CliError::Io(format!("cannot serialize map: {e}")))?;
    let mut files = vec!["map.json".to_string()];
    if let Some((svg, png)) = &rendered {
        write_atomic(&out_dir.join("map.svg"), svg.as_bytes())?;
        write_atomic(&out_dir.join("map.png"), png)?;
        files.push("map.svg".into());
        files.push("map.png".into());
    }
    write_atomic_with(&out_dir.join("map.json"), |f| {
        f.write_all(&text)?;
        f.write_all(b"\n")
    })?;
    if a.json {
        let s = Summary {
            out_dir: out_dir.display().to_string(),
            files,
            parameter: &map.parameter,
            shape: [map.rpm.len(), map.values.len()],
            stable_fraction: map.stable_fraction,
            boundaries: map.boundaries.len(),
            liouville_residual_max: map.liouville_residual_max,
        };
        print!("{}", to_json(&s)?);
        return Ok(0);
    }
    println!("case: {} — {}", case.name, describe(train));
    println!(
        "map: {} speeds {}–{} rpm × {} values of {}",
        map.rpm.len(),
        sig4(map.rpm[0]),
        sig4(*map.rpm.last().expect("non-empty")),
        map.values.len(),
        y_label
    );
    println!(
        "stable fraction {} %, {} boundaries ρ = 1 refined along the speed axis, largest Liouville residual {}",
        sig4(100.0 * map.stable_fraction),
        map.boundaries.len(),
        sig4(map.liouville_residual_max)
    );
    println!("wrote {} in {}", files.join(", "), out_dir.display());
    Ok(0)
}

/// The map as the drive map's chart input (x = rpm directly).
fn as_drive_map(m: &TrainMap) -> strutt_map::drive::DriveMap {
    use strutt_floquet::DriveInstability;
    let parse = |s: &str| match s {
        "flip" => Some(DriveInstability::Flip),
        "divergence" => Some(DriveInstability::Divergence),
        "neimark_sacker" => Some(DriveInstability::NeimarkSacker),
        _ => None,
    };
    strutt_map::drive::DriveMap {
        y_kind: match m.parameter {
            MapParameter::MeshPhase { .. } => strutt_map::drive::DriveY::MeshPhase,
            MapParameter::Variation { .. } => strutt_map::drive::DriveY::Kappa,
            MapParameter::SpringStiffness { .. } => strutt_map::drive::DriveY::WormStiffness,
        },
        omega: m.rpm.clone(),
        y: m.values.clone(),
        spectral_radius: m.spectral_radius.clone(),
        exponent: m.exponent.clone(),
        instability: m
            .instability
            .iter()
            .map(|r| r.iter().map(|s| parse(s)).collect())
            .collect(),
        boundaries: m
            .boundaries
            .iter()
            .filter_map(|b| {
                Some(strutt_map::drive::DriveBoundary {
                    y: b.value,
                    omega: b.rpm,
                    omega_error: b.rpm_error,
                    entering: b.entering,
                    instability: b.instability?,
                    tongue: None,
                })
            })
            .collect(),
        liouville_residual_max: m.liouville_residual_max,
        mirrored_rows: 0,
        evaluations: m.rpm.len() * m.values.len(),
        stable_fraction: m.stable_fraction,
    }
}
