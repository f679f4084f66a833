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
use strutt_study::map::{MapJob, MapParameter, TrainMap};

/// What the map command hands over for a `[train]` case.
pub struct TrainMapArgs {
    /// Case file.
    pub case: PathBuf,
    /// Speed axis (rpm of the input body).
    pub rpm: Option<Axis>,
    /// Speed axis as Ω of the first mesh (converted to rpm).
    pub omega: Option<Axis>,
    /// κ axis of the cosine meshes named by --mesh (default all).
    pub kappa: Option<Axis>,
    /// One κ for every cosine mesh.
    pub kappa_value: Option<f64>,
    /// The flag that gave the spring-stiffness axis (`--worm-stiffness` on a [drive]).
    pub spring_flag: &'static str,
    /// Grid only: no refinement of the boundaries.
    pub no_trace: bool,
    /// Compute only shard K/N (a contiguous run of rows) for `strutt merge`.
    pub shard: Option<strutt_map::shard::ShardId>,
    /// Keep no resume chunks.
    pub no_resume: bool,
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
    let case = TrainCase::load(&a.case)?.with_overrides(&strutt_study::Overrides {
        kappa: a.kappa_value,
        ..Default::default()
    })?;
    let train = &case.train;
    let given = [
        a.mesh_phase.is_some(),
        a.variation.is_some(),
        a.kappa.is_some(),
        a.spring_stiffness.is_some(),
    ];
    if given.iter().filter(|g| **g).count() > 1 {
        return Err(CliError::Input(format!(
            "give one of `--mesh-phase`, `--variation`, `--kappa MIN:MAX:N` and `{}` (the map's second axis)",
            a.spring_flag
        )));
    }
    if a.spring.is_some() && a.spring_stiffness.is_none() {
        return Err(CliError::Input(format!(
            "`--spring` names the springs of `{}`",
            a.spring_flag
        )));
    }
    // `--mesh NAME[,NAME…]` or `all`; `--spring` likewise.
    let list = |given: &Option<String>, all: Vec<String>, default: Vec<String>| match given {
        Some(s) if s == "all" => all,
        Some(s) => s.split(',').map(|n| n.trim().to_string()).collect(),
        None => default,
    };
    let mesh_names: Vec<String> = train.meshes.iter().map(|m| m.name.clone()).collect();
    let (parameter, ys) = if let Some(ax) = &a.variation {
        (
            MapParameter::Variation {
                meshes: list(&a.mesh, mesh_names.clone(), vec![mesh_names[0].clone()]),
            },
            values(ax, "--variation", false)?,
        )
    } else if let Some(ax) = &a.kappa {
        let cosine: Vec<String> = train
            .meshes
            .iter()
            .filter(|m| matches!(m.shape, strutt_model::MeshStiffness::Cosine { .. }))
            .map(|m| m.name.clone())
            .collect();
        let default = if cosine.len() == train.meshes.len() {
            cosine.clone()
        } else {
            // Not every mesh is cosine: name them (the study says which is not).
            mesh_names.clone()
        };
        (
            MapParameter::Kappa {
                meshes: list(&a.mesh, mesh_names.clone(), default),
            },
            values(ax, "--kappa", false)?,
        )
    } else if let Some(ax) = &a.spring_stiffness {
        let springs: Vec<String> = train.springs.iter().map(|s| s.name.clone()).collect();
        if springs.is_empty() {
            return Err(CliError::Input(format!(
                "`{}` needs a spring (this train has none)",
                a.spring_flag
            )));
        }
        // A [drive]'s worm stages (both chains) by default; a [train]'s first spring.
        let default = if case.form == strutt_study::CaseForm::Drive {
            springs.clone()
        } else {
            vec![springs[0].clone()]
        };
        (
            MapParameter::SpringStiffness {
                springs: list(&a.spring, springs, default),
            },
            values(ax, a.spring_flag, false)?,
        )
    } else {
        let ax = a.mesh_phase.unwrap_or(Axis {
            min: 0.0,
            max: 1.0,
            n: 100,
        });
        let m = case.phase_mesh(a.mesh.as_deref(), "--mesh")?;
        (
            MapParameter::MeshPhase {
                mesh: train.meshes[m].name.clone(),
            },
            values(&ax, "--mesh-phase", true)?,
        )
    };
    let rpm = match (&a.rpm, &a.omega, case.rpm_range) {
        (Some(ax), _, _) => values(ax, "--rpm", false)?,
        (None, Some(ax), _) => values(ax, "--omega", false)?
            .into_iter()
            .map(|w| case.rpm_of_omega(w, "--omega"))
            .collect::<Result<Vec<f64>, _>>()?,
        (None, None, Some([lo, hi])) => values(
            &Axis {
                min: lo,
                max: hi,
                n: 200,
            },
            "--rpm",
            false,
        )?,
        (None, None, None) => {
            return Err(CliError::Input(
                "missing `--rpm MIN:MAX:N` (or [margin] rpm_range in the case)".into(),
            ));
        }
    };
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
    let job = MapJob::new(
        &case,
        &a.case.display().to_string(),
        &rpm,
        parameter,
        &ys,
        &opts,
        !a.no_trace,
    )?;
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&case.name, "map"));
    crate::common::check_out_dir(&out_dir, "--out")?;
    let range = match a.shard {
        Some(id) => strutt_study::batch::shard_rows(job.values.len(), id.k, id.n)?,
        None => 0..job.values.len(),
    };
    let progress = (!a.no_resume).then(|| {
        let d = out_dir.join(".progress");
        match a.shard {
            Some(id) => d.join(format!("shard-{:04}-of-{:04}", id.k, id.n)),
            None => d.join("map"),
        }
    });
    let (rows, stats) = strutt_map::in_pool(a.threads, || {
        strutt_study::batch::rows_resumable(&job, range.clone(), progress.as_deref())
    })
    .map_err(|e| CliError::Input(e.to_string()))??;
    if stats.reused_chunks > 0 {
        eprintln!(
            "resumed: {} of {} chunks from {}",
            stats.reused_chunks,
            stats.reused_chunks + stats.computed_chunks,
            progress
                .as_deref()
                .map_or(String::new(), |p| p.display().to_string())
        );
    }
    if let Some(id) = a.shard {
        let name = strutt_study::batch::shard_file_name(id.k, id.n);
        let block = strutt_study::batch::Block::new(&job, range.clone(), rows);
        let liouville = block
            .rows
            .iter()
            .flat_map(|r| r.points.iter().map(|p| p.liouville_residual))
            .fold(0.0, f64::max);
        check_liouville(liouville, tolerance)?;
        write_atomic(&out_dir.join(&name), &block.to_bytes())?;
        clear_progress(progress.as_deref());
        if a.json {
            print!(
                "{}",
                to_json(&serde_json::json!({
                    "out_dir": out_dir.display().to_string(),
                    "shard": name,
                    "rows": [range.start, range.end],
                    "fingerprint": block.fingerprint,
                    "resumed_chunks": stats.reused_chunks,
                }))?
            );
        } else {
            println!(
                "shard {}/{}: rows {}..{} of {} ({} chunks reused), fingerprint {}; wrote {} — join the shards with `strutt merge {}`",
                id.k,
                id.n,
                range.start,
                range.end,
                job.values.len(),
                stats.reused_chunks,
                block.fingerprint,
                out_dir.join(&name).display(),
                out_dir.display()
            );
        }
        return Ok(0);
    }
    let map = strutt_study::map::assemble(&job, rows);
    let code = finish(&case, &job, &map, &out_dir, a.no_plots, a.json)?;
    clear_progress(progress.as_deref());
    Ok(code)
}

fn clear_progress(dir: Option<&std::path::Path>) {
    if let Some(d) = dir {
        let _ = std::fs::remove_dir_all(d);
        if let Some(parent) = d.parent() {
            // `.progress` itself, once empty.
            let _ = std::fs::remove_dir(parent);
        }
    }
}

fn check_liouville(max: f64, tolerance: f64) -> Result<(), CliError> {
    let limit = crate::cmd::floquet_train::LIOUVILLE_FACTOR * tolerance;
    if max.is_nan() || max > limit {
        return Err(CliError::Numerical(format!(
            "Liouville check failed: max residual {max:.3e} > {limit:.1e} (1e3 × tolerance); nothing written"
        )));
    }
    Ok(())
}

/// Write map.json (and the charts) of a computed map and print its summary: one stage for
/// a one-shot map, a resumed one and a merge of shards (the same bytes).
pub fn finish(
    case: &TrainCase,
    job: &MapJob,
    map: &TrainMap,
    out_dir: &std::path::Path,
    no_plots: bool,
    json: bool,
) -> Result<u8, CliError> {
    let train = &case.train;
    let opts = &job.options;
    check_liouville(map.liouville_residual_max, opts.tolerance)?;
    let y_label = map.parameter.label();
    let rendered = if no_plots {
        None
    } else {
        let chart = strutt_report::figures::map::drive_chart(
            &as_drive_map(map),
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
    let file = strutt_study::json::map(case, &job.case_file, opts, map);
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
    if json {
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
    print!("{}", crate::cmd::train::statics_text(train, &case.statics));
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
    print!("{}", boundaries_text(case, map));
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
            MapParameter::Variation { .. } | MapParameter::Kappa { .. } => {
                strutt_map::drive::DriveY::Kappa
            }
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

/// Boundaries shown in the text (the JSON has all).
const TEXT_BOUNDARIES: usize = 12;

/// The boundaries with the tongue each enters, and the operating range's verdict of a
/// mesh-phase map.
fn boundaries_text(case: &TrainCase, map: &TrainMap) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let modes = strutt_model::train::modes::modes(&case.train, &case.statics.engaged());
    for b in map.boundaries.iter().take(TEXT_BOUNDARIES) {
        let tongue = b.tongue.as_ref().map_or(String::new(), |t| {
            let modes: Vec<String> = t
                .modes
                .iter()
                .map(|&m| match modes.get(m) {
                    Some(r) => format!("mode {m} ({} Hz)", sig4(r.frequency_hz)),
                    None => format!("mode {m}"),
                })
                .collect();
            let mesh = t.mesh.map_or(String::new(), |m| {
                format!(" of mesh {}", case.train.meshes[m].name)
            });
            format!(
                ": {} tongue of {} (order {}{mesh}, centre {} rpm)",
                match t.kind {
                    strutt_train::floquet::TongueKind::Primary => "primary",
                    strutt_train::floquet::TongueKind::Sum => "sum-combination",
                },
                modes.join(" + "),
                t.order,
                sig4(t.centre_rpm)
            )
        });
        let _ = writeln!(
            s,
            "  {} {} rpm at {} = {}{}{tongue}",
            if b.entering { "enters" } else { "leaves" },
            sig4(b.rpm),
            match map.parameter {
                MapParameter::MeshPhase { .. } => "γ",
                MapParameter::Kappa { .. } => "κ",
                MapParameter::Variation { .. } => "variation",
                MapParameter::SpringStiffness { .. } => "k",
            },
            sig4(b.value),
            b.instability.map_or(String::new(), |i| format!(
                " ({})",
                match i {
                    strutt_train::floquet::DriveInstability::Flip => "flip",
                    strutt_train::floquet::DriveInstability::Divergence => "divergence",
                    strutt_train::floquet::DriveInstability::NeimarkSacker => "Neimark–Sacker",
                }
            ))
        );
    }
    if map.boundaries.len() > TEXT_BOUNDARIES {
        let _ = writeln!(
            s,
            "  … {} more boundaries in map.json",
            map.boundaries.len() - TEXT_BOUNDARIES
        );
    }
    if let Some(range) = map.rpm_range {
        match &map.clear_phases {
            None => {
                let _ = writeln!(
                    s,
                    "the map's speeds do not cover the operating range {}–{} rpm: no mesh-phase verdict",
                    sig4(range[0]),
                    sig4(range[1])
                );
            }
            Some(c) if c.is_empty() => {
                let _ = writeln!(
                    s,
                    "no mesh phase of the map is stable over the whole operating range {}–{} rpm",
                    sig4(range[0]),
                    sig4(range[1])
                );
            }
            Some(c) => {
                let best = c
                    .iter()
                    .min_by(|a, b| a.worst_spectral_radius.total_cmp(&b.worst_spectral_radius))
                    .expect("non-empty");
                let _ = writeln!(
                    s,
                    "{} of {} mesh phases are stable over the operating range {}–{} rpm; the most damped is γ = {} (largest ρ {})",
                    c.len(),
                    map.values.len(),
                    sig4(range[0]),
                    sig4(range[1]),
                    sig4(best.value),
                    sig4(best.worst_spectral_radius)
                );
            }
        }
    }
    s
}
