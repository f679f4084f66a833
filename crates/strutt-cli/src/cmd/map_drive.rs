//! `strutt map` on a `[drive]` case: stability map over pinion speed × κ, mesh phase γ or
//! worm stiffness, with boundaries refined to 1e-9 in speed and labelled by type and modes.
use crate::cmd::drive::{self, DriveProvenance};
use crate::common::{CaseArgs, CliError, progress, to_json, write_atomic_with};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;
use strutt_floquet::FloquetOptions;
use strutt_map::Axis;
use strutt_map::drive::{
    DriveMap, DriveMapSpec, DriveY, assemble, clear_phases, computed_rows, covers,
};
use strutt_map::drive_shard::{self, Checkpoint};
use strutt_map::resume;
use strutt_map::shard::{self, BlockHeader, BlockKind, CostModel, ShardError, ShardId};
use strutt_model::DriveCase;
use strutt_model::drive::Mode;

/// Default number of speed points.
const DEFAULT_NX: usize = 400;
/// Default number of γ points.
const DEFAULT_NY: usize = 100;
/// Default relative tolerance in speed of the refined boundaries.
pub const SPEED_TOLERANCE: f64 = 1e-9;

/// The drive-relevant arguments of `strutt map`.
#[derive(Debug, Clone)]
pub struct DriveMapArgs {
    /// Case arguments (for provenance).
    pub case_args: CaseArgs,
    /// Ω axis.
    pub omega: Option<Axis>,
    /// rpm axis.
    pub rpm: Option<Axis>,
    /// κ axis.
    pub kappa_axis: Option<Axis>,
    /// One κ value for all meshes.
    pub kappa_value: Option<f64>,
    /// γ axis (MAX excluded: periodic).
    pub mesh_phase: Option<Axis>,
    /// Worm-stiffness axis.
    pub worm_stiffness: Option<Axis>,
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
    /// Skip boundary refinement.
    pub no_trace: bool,
    /// Compute only shard K of N (a contiguous run of the computed rows).
    pub shard: Option<ShardId>,
    /// Keep no progress chunks.
    pub no_resume: bool,
    /// The map command's canonical arguments (identity of shards and chunks).
    pub argv: Vec<String>,
}

#[derive(Serialize)]
struct MapFile<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    options: &'a FloquetOptions,
    speed_tolerance: f64,
    rpm: Vec<f64>,
    modes: &'a [Mode],
    #[serde(skip_serializing_if = "Option::is_none")]
    rpm_range: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    clear_mesh_phases: Option<Vec<(f64, f64)>>,
    boundary_rpm: Vec<f64>,
    #[serde(flatten)]
    map: &'a DriveMap,
}

#[derive(Serialize)]
struct Summary {
    out_dir: String,
    files: Vec<String>,
    y: DriveY,
    shape: [usize; 2],
    stable_fraction: f64,
    liouville_residual_max: f64,
    boundaries: usize,
    mirrored_rows: usize,
    evaluations: usize,
}

fn axis_values(a: &Axis, field: &str, periodic: bool) -> Result<Vec<f64>, CliError> {
    a.validate(field)
        .map_err(|e| CliError::Input(e.to_string()))?;
    if a.n == 1 {
        return Ok(vec![a.min]);
    }
    Ok(if periodic {
        (0..a.n)
            .map(|i| a.min + (a.max - a.min) * i as f64 / a.n as f64)
            .collect()
    } else {
        (0..a.n)
            .map(|i| a.min + (a.max - a.min) * i as f64 / (a.n - 1) as f64)
            .collect()
    })
}

/// A resolved and validated drive map, before any computation.
pub struct DrivePrepared {
    case: DriveCase,
    model: strutt_model::DriveModel,
    modes: Vec<Mode>,
    /// The map to compute.
    pub spec: DriveMapSpec,
    y_label: &'static str,
    case_y: Option<f64>,
    tolerance: f64,
    /// What identifies this map (tool version, arguments, case, drive model, axes,
    /// options): its shards and chunks carry it and `strutt merge` checks it.
    pub identity: serde_json::Value,
}

/// Resolve and validate a drive map (nothing computed, nothing written).
/// The speed axis within the drive's work bound (see `drive::check_speeds`) over the whole
/// map: with a worm-stiffness y axis at its stiffest value, where the fastest mode is
/// fastest. `per_rpm` converts the axis values back for the message (1 for `--rpm`, the rpm
/// of Ω = 1 for `--omega`).
fn speed_bound(
    model: &strutt_model::DriveModel,
    y_kind: &DriveY,
    y: &[f64],
    flag: &str,
    rpms: &[f64],
    per_rpm: f64,
) -> Result<(), CliError> {
    let mut m = model.clone();
    if matches!(y_kind, DriveY::WormStiffness) {
        for &k in y {
            if !(strutt_model::drive::WORM_STIFFNESS_RANGE.0
                ..=strutt_model::drive::WORM_STIFFNESS_RANGE.1)
                .contains(&k)
            {
                return Err(strutt_model::ModelError::range(
                    "--worm-stiffness",
                    k,
                    format!(
                        "in [{}, {}] N m/rad",
                        strutt_model::fmt_value(strutt_model::drive::WORM_STIFFNESS_RANGE.0),
                        strutt_model::fmt_value(strutt_model::drive::WORM_STIFFNESS_RANGE.1)
                    ),
                )
                .into());
            }
        }
        m.worm_stiffness = y.iter().copied().fold(m.worm_stiffness, f64::max);
    }
    let lo = rpms.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rpms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for r in [lo, hi] {
        m.check_speed(flag, r / per_rpm, r)?;
    }
    Ok(())
}

pub fn prepare(case: DriveCase, a: &DriveMapArgs) -> Result<DrivePrepared, CliError> {
    drive::reject_single_mesh_flags(&a.case_args)?;
    if let Some(o) = &a.out {
        crate::common::check_out_dir(o, "--out")?;
    }
    if a.threads == Some(0) {
        return Err(CliError::Input(
            "invalid `--threads` = 0: must be ≥ 1".into(),
        ));
    }
    let mut model = case.model.clone();
    drive::apply_overrides(&mut model, a.kappa_value, None)?;
    let scales = model.scales();
    let engaged = case.engaged();
    let modes = model.modes(engaged);
    let ys = [
        a.kappa_axis.is_some(),
        a.mesh_phase.is_some(),
        a.worm_stiffness.is_some(),
    ];
    if ys.iter().filter(|&&b| b).count() > 1 {
        return Err(CliError::Input(
            "give one y axis: `--kappa MIN:MAX:N`, `--mesh-phase MIN:MAX:N` or `--worm-stiffness MIN:MAX:N`".into(),
        ));
    }
    let (y_kind, y, y_label, case_y) = if let Some(ax) = a.kappa_axis {
        let case_k = model.meshes[0].as_ref().map(|m| m.shape.kappa1());
        (
            DriveY::Kappa,
            axis_values(&ax, "--kappa", false)?,
            "κ (stiffness variation, both meshes)",
            case_k,
        )
    } else if let Some(ax) = a.worm_stiffness {
        (
            DriveY::WormStiffness,
            axis_values(&ax, "--worm-stiffness", false)?,
            "worm stiffness k_w (N m/rad)",
            Some(model.worm_stiffness),
        )
    } else {
        let ax = a.mesh_phase.unwrap_or(Axis {
            min: 0.0,
            max: 1.0,
            n: DEFAULT_NY,
        });
        (
            DriveY::MeshPhase,
            axis_values(&ax, "--mesh-phase", true)?,
            "mesh phase γ (mesh cycles)",
            Some(model.mesh_phase),
        )
    };
    let omega = match (a.rpm, a.omega) {
        (Some(_), Some(_)) => {
            return Err(CliError::Input(
                "give `--rpm` or `--omega` (one speed axis), not both".into(),
            ));
        }
        (Some(r), None) => {
            let v = axis_values(&r, "--rpm", false)?;
            if v.iter().any(|&x| x <= 0.0) {
                return Err(CliError::Input(format!(
                    "invalid `--rpm` = {}:{}:{}: speeds must be > 0",
                    r.min, r.max, r.n
                )));
            }
            speed_bound(&model, &y_kind, &y, "--rpm", &v, 1.0)?;
            v.iter().map(|&x| scales.omega_from_rpm(x)).collect()
        }
        (None, Some(w)) => {
            let v = axis_values(&w, "--omega", false)?;
            let rpms: Vec<f64> = v.iter().map(|&x| scales.rpm_from_omega(x)).collect();
            speed_bound(
                &model,
                &y_kind,
                &y,
                "--omega",
                &rpms,
                scales.rpm_from_omega(1.0),
            )?;
            v
        }
        (None, None) => {
            // Up to 1.2 × the primary tongue of the highest mode.
            let top = 2.4 * modes.last().map_or(1.0, |m| m.omega);
            (0..DEFAULT_NX)
                .map(|i| top * (0.02 + 0.98 * i as f64 / (DEFAULT_NX - 1) as f64))
                .collect()
        }
    };
    let tolerance = a
        .tolerance
        .or(case.file.floquet.as_ref().and_then(|f| f.tolerance))
        .unwrap_or(strutt_floquet::DEFAULT_TOLERANCE);
    let opts = FloquetOptions {
        tolerance,
        ..FloquetOptions::default()
    };
    let spec = DriveMapSpec {
        model: model.clone(),
        engaged,
        omega,
        y_kind,
        y,
        opts,
        refine: !a.no_trace,
        speed_tolerance: SPEED_TOLERANCE,
        symmetry: true,
    };
    spec.validate()
        .map_err(|e| CliError::Input(e.to_string().replace("`tolerance`", "`--tolerance`")))?;
    let identity = serde_json::json!({
        "tool": "strutt",
        "version": strutt_model::VERSION,
        crate::cmd::map::IDENTITY_ARGV: a.argv,
        "kind": "drive_map",
        "case": case.name,
        "drive": model,
        "engaged": engaged,
        "y_kind": y_kind,
        "omega": spec.omega,
        "y": spec.y,
        "options": opts,
        "refine": spec.refine,
        "speed_tolerance": spec.speed_tolerance,
    });
    Ok(DrivePrepared {
        case,
        model,
        modes,
        spec,
        y_label,
        case_y,
        tolerance,
        identity,
    })
}

fn shard_error(e: ShardError) -> CliError {
    match e {
        ShardError::Io { .. } => CliError::Io(e.to_string()),
        e => CliError::Input(e.to_string()),
    }
}

/// Run: the whole map (in resumable chunks of rows), or one shard of it (`--shard K/N`).
pub fn run(case: DriveCase, a: DriveMapArgs) -> Result<u8, CliError> {
    let prep = prepare(case, &a)?;
    let spec = &prep.spec;
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&prep.case.name, "map"));
    let rows = computed_rows(spec).len();
    let range = match a.shard {
        Some(id) => drive_shard::shard_range(spec, id).map_err(shard_error)?,
        None => 0..rows,
    };
    let progress_dir = resume::progress_dir(&out_dir, a.shard);
    let checkpoint = (!a.no_resume).then_some(Checkpoint {
        dir: &progress_dir,
        identity: &prep.identity,
    });
    let pb = progress(range.len() as u64, "drive map");
    let (computed, stats) = strutt_map::in_pool(a.threads, || {
        drive_shard::compute_resumable(
            spec,
            range.clone(),
            resume::DEFAULT_CHUNKS,
            checkpoint,
            &|| pb.inc(1),
        )
    })
    .map_err(|e| CliError::Input(e.to_string()))?
    .map_err(|e| match e {
        drive_shard::DriveRunError::Map(e) => CliError::Numerical(e.to_string()),
        drive_shard::DriveRunError::Shard(e) => shard_error(e),
    })?;
    pb.finish_and_clear();
    if stats.reused > 0 {
        eprintln!(
            "resumed: {} of {} chunks from {}",
            stats.reused,
            stats.chunks,
            progress_dir.display()
        );
    }
    let code = match a.shard {
        Some(id) => {
            let header = BlockHeader::new(
                BlockKind::Shard { shard: id },
                [spec.omega.len(), spec.y.len()],
                range.clone(),
                CostModel::default(),
                prep.identity.clone(),
            );
            let path = out_dir.join(shard::shard_file_name(id.k, id.n));
            drive_shard::write_block(&path, &header, &computed, true).map_err(shard_error)?;
            if a.json {
                let s = serde_json::json!({
                    "shard": id.to_string(),
                    "file": path.display().to_string(),
                    "rows": [range.start, range.end],
                    "of_rows": rows,
                    "fingerprint": header.fingerprint,
                });
                print!("{}", to_json(&s)?);
            } else {
                println!(
                    "shard {id}: computed rows {}..{} of {rows} -> {}",
                    range.start,
                    range.end,
                    path.display()
                );
            }
            0
        }
        None => {
            let map = assemble(spec, computed).map_err(|e| CliError::Numerical(e.to_string()))?;
            finish(&prep, &a, map)?
        }
    };
    resume::clear(&progress_dir).map_err(shard_error)?;
    Ok(code)
}

/// Output stage, shared with `strutt merge`: the Liouville check, the chart, map.json
/// (each atomically, after everything else succeeded) and the summary.
pub fn finish(prep: &DrivePrepared, a: &DriveMapArgs, map: DriveMap) -> Result<u8, CliError> {
    let DrivePrepared {
        case,
        model,
        modes,
        spec,
        y_label,
        case_y,
        tolerance,
        ..
    } = prep;
    let (y_kind, y_label, case_y, tolerance) = (spec.y_kind, *y_label, *case_y, *tolerance);
    let opts = spec.opts;
    let scales = model.scales();
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&case.name, "map"));
    let limit = crate::cmd::floquet_drive::LIOUVILLE_FACTOR * tolerance;
    if map.liouville_residual_max.is_nan() || map.liouville_residual_max > limit {
        return Err(CliError::Numerical(format!(
            "Liouville check failed: max residual {:.3e} > {limit:.1e} (1e3 × tolerance); nothing written",
            map.liouville_residual_max
        )));
    }
    let rpm_of = |w: f64| scales.rpm_from_omega(w);
    let range = case.file.margin.as_ref().and_then(|m| m.rpm_range);
    let (lo, hi) = range.map_or((f64::MIN, f64::MAX), |[x, y]| {
        (scales.omega_from_rpm(x), scales.omega_from_rpm(y))
    });
    let clear =
        (y_kind == DriveY::MeshPhase && covers(&map, lo, hi)).then(|| clear_phases(&map, lo, hi));
    let chart = (!a.no_plots).then(|| {
        strutt_report::figures::map::drive_chart(
            &map,
            &if case.statics.both_in_contact() {
                format!(
                    "{}: whole-drive stability, both meshes in contact",
                    case.name
                )
            } else {
                format!(
                    "{}: whole-drive stability — {}",
                    case.name,
                    contact_words(&case.statics)
                )
            },
            y_label,
            &rpm_of,
            range,
            case_y,
        )
    });
    // Render before writing anything.
    let rendered = match &chart {
        Some(c) => {
            let c = strutt_plot::Chart::Heat(c.clone());
            let (w, h) = c.default_size();
            let svg = strutt_plot::render_svg(&c, w, h)
                .map_err(|e| CliError::Io(format!("cannot render chart: {e}")))?;
            let png = strutt_plot::render_png(&c, w, h)
                .map_err(|e| CliError::Io(format!("cannot render chart: {e}")))?;
            Some((svg, png))
        }
        None => None,
    };
    let file = MapFile {
        provenance: DriveProvenance::of(case, model, &a.case_args),
        options: &opts,
        speed_tolerance: SPEED_TOLERANCE,
        rpm: map.omega.iter().map(|&w| rpm_of(w)).collect(),
        modes,
        rpm_range: range,
        clear_mesh_phases: clear,
        boundary_rpm: map.boundaries.iter().map(|b| rpm_of(b.omega)).collect(),
        map: &map,
    };
    let text = serde_json::to_vec(&file)
        .map_err(|e| CliError::Io(format!("cannot serialize map: {e}")))?;
    let mut files = vec!["map.json".to_string()];
    if let Some((svg, png)) = &rendered {
        crate::common::write_atomic(&out_dir.join("map.svg"), svg.as_bytes())?;
        crate::common::write_atomic(&out_dir.join("map.png"), png)?;
        files.push("map.svg".into());
        files.push("map.png".into());
    }
    write_atomic_with(&out_dir.join("map.json"), |f| {
        f.write_all(&text)?;
        f.write_all(b"\n")
    })?;
    let summary = Summary {
        out_dir: out_dir.display().to_string(),
        files,
        y: y_kind,
        shape: [map.omega.len(), map.y.len()],
        stable_fraction: map.stable_fraction,
        liouville_residual_max: map.liouville_residual_max,
        boundaries: map.boundaries.len(),
        mirrored_rows: map.mirrored_rows,
        evaluations: map.evaluations,
    };
    if a.json {
        print!("{}", to_json(&summary)?);
    } else {
        println!("case: {} (whole drive)", case.name);
        println!("{}", case.statics.describe());
        println!(
            "map {} × {} over pinion speed {:.2}–{:.2} rpm × {}: {:.1} % stable, {} boundaries (refined to {:.0e} in speed), max Liouville residual {:.2e}",
            map.omega.len(),
            map.y.len(),
            rpm_of(map.omega[0]),
            rpm_of(*map.omega.last().unwrap_or(&map.omega[0])),
            y_kind.label(),
            100.0 * map.stable_fraction,
            map.boundaries.len(),
            SPEED_TOLERANCE,
            map.liouville_residual_max
        );
        if y_kind == DriveY::MeshPhase && file.clear_mesh_phases.is_none() {
            println!("the map's speeds do not cover the operating range: no mesh-phase verdict");
        }
        if let Some(c) = &file.clear_mesh_phases {
            let gammas: Vec<f64> = c.iter().map(|(g, _)| *g).collect();
            println!(
                "mesh phases keeping the range {} clear: {}",
                range.map_or("(whole grid)".to_string(), |[x, y]| format!("{x}–{y} rpm")),
                if gammas.is_empty() {
                    "none".into()
                } else {
                    format!(
                        "{} of {} grid phases, {}",
                        gammas.len(),
                        map.y.len(),
                        strutt_report::drive::phase_intervals(&gammas, &map.y)
                    )
                }
            );
        }
        println!("wrote {}", out_dir.display());
    }
    Ok(0)
}

/// Short contact-state words for a chart title.
fn contact_words(s: &strutt_model::drive::Statics) -> String {
    use strutt_model::drive::ContactState;
    let w = |c: ContactState| match c {
        ContactState::Contact => "in contact",
        ContactState::Open => "OPEN",
        ContactState::BackFlank => "on its back flank",
    };
    format!("mesh A {}, mesh B {} at rest", w(s.state[0]), w(s.state[1]))
}
