//! `strutt map`: stability map over Ω × κ (or Ω × ζ) with traced tongue boundaries.
//!
//! Everything is validated (axes, parameters, memory estimate) before any work starts;
//! outputs are written only after every computation succeeded, each atomically, with bytes
//! that do not depend on `--threads`.

use crate::common::{CaseArgs, CliError, Provenance, default_out, progress, to_json};
use serde::Serialize;
use std::path::{Path, PathBuf};
use strutt_map::json::{MapFile, write_json};
use strutt_map::resume::{self, Checkpoint};
use strutt_map::shard::{self, CostModel, ShardError, ShardId};
use strutt_map::spec::{RASTER_BYTES_PER_CELL, y_of};
use strutt_map::stack::{self as map_stack, StackInput as MapStackInput};
use strutt_map::{Axis, FieldNames, MapError, MapSpec, Plane, Raster, StabilityMap};
use strutt_model::Case;
use strutt_report::figures::map::{self as chart, OperatingPoint};

/// Default Ω axis.
const DEFAULT_OMEGA: Axis = Axis {
    min: 0.2,
    max: 4.0,
    n: 400,
};
/// Default κ axis.
const DEFAULT_KAPPA: Axis = Axis {
    min: 0.0,
    max: 1.0,
    n: 200,
};
/// Largest grid of the undamped companion map of the Ince–Strutt pair (a chart needs no
/// more than about one cell per pixel).
const PAIR_MAX: (usize, usize) = (600, 300);
/// Bytes per cell held by the charts besides the raster (the f64 exponent grid).
const CHART_BYTES_PER_CELL: u64 = 8;

/// `--kappa`: an axis `MIN:MAX:N` (Ω × κ map) or one value `K` (κ of an Ω × ζ map).
#[derive(Debug, Clone, Copy)]
enum KappaArg {
    Axis(Axis),
    Value(f64),
}

fn parse_kappa(s: &str) -> Result<KappaArg, String> {
    if s.contains(':') {
        Axis::parse(s).map(KappaArg::Axis)
    } else {
        s.trim()
            .parse::<f64>()
            .map(KappaArg::Value)
            .map_err(|_| format!("`{s}`: expected MIN:MAX:N (an axis) or a number (κ)"))
    }
}

/// Stability map over a grid of Ω and κ (default) or Ω and ζ, with the instability tongues
/// traced as curves (zeros of g± = tr Φ ∓ (1 + det Φ), to 1e-10 in Ω) and each tongue's
/// critical κ. Writes map.json and, unless --no-plots, map.svg/png (heat map of the Floquet
/// exponent) and map_pair.svg/png (undamped and damped maps side by side, Ω × κ only).
/// The case's [map] section gives default axes; flags override.
///
/// With a stack (`--stack PARAM=v1,v2,...` or the case's `[map] stack`), one map per value
/// on the common grid: OUT/PARAM=VALUE/ holds what a plain `strutt map` writes for that
/// value, OUT/stack.json the critical κ (or ζ) of every tongue per value, and
/// OUT/stack_critical.svg/png the summary chart. A stack cannot be sharded (`--shard` with
/// a stack exits 2) and is not resumed.
///
/// A [drive] case (two pinions on one bull gear) gives a whole-drive map over pinion speed
/// (`--rpm MIN:MAX:N`, or `--omega`) × mesh phase (`--mesh-phase MIN:MAX:N`, periodic, the
/// default 0:1:100), κ (`--kappa MIN:MAX:N`, cosine meshes) or worm stiffness
/// (`--worm-stiffness MIN:MAX:N`): ρ of the 6×6 monodromy at every point (rows γ and 1 − γ
/// are one computation for identical meshes), boundaries ρ = 1 refined to 1e-9 in speed and
/// labelled with type (flip / divergence / neimark_sacker) and the mode or mode pair, the
/// mesh phases that keep [margin] rpm_range clear; map.json and map.svg/png (the case's γ
/// dashed, the operating range as a band); exit 3 if the Liouville check fails (max
/// residual > 1e3 × tolerance). Drive maps shard and resume by rows (`--shard K/N` cuts
/// the computed rows into N runs, `strutt merge` joins them into the same bytes; an
/// interrupted map continues from OUT/.progress). No stacks: the drive map's second axis
/// already is the swept parameter.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Case file (TOML, or JSON by extension). Without it, flags give the parameters.
    case: Option<PathBuf>,
    /// Ω axis MIN:MAX:N, endpoints included (default: the case's [map] omega, else 0.2:4:400).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, allow_hyphen_values = true)]
    omega: Option<Axis>,
    /// Pinion-speed axis MIN:MAX:N in rpm (needs gear data, or a [drive] case; default the
    /// case's [map] rpm); instead of --omega. Computed on the equivalent uniform Ω grid; map.json records the
    /// rpm axis, and the tongue table lists rpm and Hz.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, conflicts_with = "omega")]
    rpm: Option<Axis>,
    /// κ axis MIN:MAX:N (default 0:1:200): κ of a cosine stiffness, within [0, 1]; for a
    /// rectangular or Fourier stiffness the peak-to-peak variation (k_max − k_min)/k_m of the
    /// whole shape scaled about the mean, k = 1 + s (k̃ − 1), up to where k reaches 0
    /// (rectangular: 1/(ε_α − 1)). Or one value K, the κ of an Ω × ζ map.
    #[arg(long, value_name = "MIN:MAX:N|K", value_parser = parse_kappa, allow_hyphen_values = true)]
    kappa: Option<KappaArg>,
    /// ζ axis MIN:MAX:N within [0, 1]: makes an Ω × ζ map.
    #[arg(
        long = "zeta-axis",
        value_name = "MIN:MAX:N",
        value_parser = Axis::parse,
        allow_hyphen_values = true
    )]
    zeta_axis: Option<Axis>,
    /// Damping ratio ζ ≥ 0 of an Ω × κ map.
    #[arg(long)]
    zeta: Option<f64>,
    /// Mean force F̄ (recorded; does not affect stability).
    #[arg(long)]
    fbar: Option<f64>,
    /// STE amplitude η (recorded; does not affect stability).
    #[arg(long)]
    eta: Option<f64>,
    /// Backlash b̄ (recorded; the map is the zero-backlash linear mesh).
    #[arg(long)]
    backlash: Option<f64>,
    /// Relative accuracy of the multipliers (default: the case's [floquet] tolerance, else 1e-10).
    #[arg(long)]
    tolerance: Option<f64>,
    /// Worker threads (default: one per core; more are capped to the cores). The results do
    /// not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Output directory (default reports/out/<case>/map).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write map.json only.
    #[arg(long)]
    no_plots: bool,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    json: bool,
    /// Compute only shard K of N (1 ≤ K ≤ N): a contiguous, cost-balanced block of the
    /// grid (a [drive] map: a contiguous run of its computed rows, at most as many shards
    /// as rows), written to OUT/shard-000K-of-000N.shard for `strutt merge` (nothing else).
    #[arg(long, value_name = "K/N")]
    shard: Option<ShardId>,
    /// Keep no progress chunks in OUT/.progress (by default a rerun of an interrupted map
    /// continues from its completed chunks).
    #[arg(long)]
    no_resume: bool,
    /// A stack of maps over a third parameter: PARAM=v1,v2,... with PARAM one of zeta
    /// (ζ ≥ 0, Ω × κ maps), contact_ratio (in (1, 2], rectangular stiffness: use an Ω × ζ
    /// map) or phase (rad, cosine or rectangular stiffness). Overrides the case's
    /// [map] stack. Not combinable with --shard; not available for [drive] cases.
    #[arg(long, value_name = "PARAM=V1,V2,...", value_parser = MapStackInput::parse, allow_hyphen_values = true)]
    stack: Option<MapStackInput>,
    /// [drive] cases: mesh-phase axis MIN:MAX:N, periodic (MAX excluded: `0:1:100` gives
    /// γ = 0, 0.01, …, 0.99). The default y axis of a drive map (0:1:100).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, allow_hyphen_values = true)]
    mesh_phase: Option<Axis>,
    /// [drive] cases: worm-stiffness axis MIN:MAX:N (N m/rad).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, allow_hyphen_values = true)]
    worm_stiffness: Option<Axis>,
    /// [drive] cases: do not refine the boundaries ρ = 1 along the speed axis.
    #[arg(long)]
    no_trace: bool,
    /// [train] cases: stiffness-variation axis MIN:MAX:N (% peak-to-peak of the mean) of the
    /// mesh named by --mesh (default the first), its shape scaled about the mean.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, allow_hyphen_values = true)]
    variation: Option<Axis>,
    /// [train] cases: spring-stiffness axis MIN:MAX:N (N m/rad) of the spring named by
    /// --spring (default the first).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse, allow_hyphen_values = true)]
    spring_stiffness: Option<Axis>,
    /// [train] cases: the mesh of --mesh-phase (default the second mesh) or --variation.
    #[arg(long, value_name = "NAME")]
    mesh: Option<String>,
    /// [train] cases: the spring of --spring-stiffness.
    #[arg(long, value_name = "NAME")]
    spring: Option<String>,
}

/// Provenance plus, with gear data, the Ω axis in pinion rpm and mesh Hz and every traced
/// tongue's critical point in rpm and Hz (flattened into map.json).
#[derive(Serialize)]
struct MapExtra<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rpm: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mesh_hz: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    critical_physical: Option<Vec<TonguePhysical>>,
}

/// A tongue's critical point and centre in physical units.
#[derive(Serialize)]
struct TonguePhysical {
    order: u32,
    omega: f64,
    rpm: f64,
    mesh_hz: f64,
    centre_rpm: f64,
    centre_mesh_hz: f64,
}

/// Summary printed with `--json`.
#[derive(Serialize)]
struct Summary<'a> {
    out_dir: String,
    files: Vec<String>,
    plane: Plane,
    shape: [usize; 2],
    stable_fraction: f64,
    liouville_residual_max: f64,
    critical: &'a [strutt_map::Critical],
    closed_orders: &'a [u32],
}

fn input(e: MapError) -> CliError {
    CliError::Input(e.to_string())
}

/// Key of the map command's arguments (without output flags) in a map's identity.
pub const IDENTITY_ARGV: &str = "argv";

/// A resolved and validated `strutt map` invocation, before any computation.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The case, with flag overrides applied.
    pub case: Case,
    /// The case arguments used (for provenance).
    pub case_args: CaseArgs,
    /// The map to compute.
    pub spec: MapSpec,
    /// Whether a case file was given (an operating point to mark).
    pub has_case: bool,
    /// What identifies this map (tool version, arguments, case, parameters, options, plane,
    /// axes): shards of one map carry it, and `strutt merge` checks it.
    pub identity: serde_json::Value,
}

/// The map command's arguments that define the map (not `--out`, `--threads`, `--json`),
/// canonically formatted (floats in shortest round-trip form, so they re-parse exactly).
pub fn canonical_argv(args: &Args) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(c) = &args.case {
        v.push(c.display().to_string());
    }
    let axis = |a: &Axis| format!("{}:{}:{}", a.min, a.max, a.n);
    let mut push = |flag: &str, val: Option<String>| {
        if let Some(val) = val {
            v.push(flag.to_string());
            v.push(val);
        }
    };
    push("--omega", args.omega.as_ref().map(axis));
    push("--rpm", args.rpm.as_ref().map(axis));
    push(
        "--kappa",
        args.kappa.map(|k| match k {
            KappaArg::Axis(a) => axis(&a),
            KappaArg::Value(x) => format!("{x}"),
        }),
    );
    push("--zeta-axis", args.zeta_axis.as_ref().map(axis));
    push("--zeta", args.zeta.map(|x| format!("{x}")));
    push("--fbar", args.fbar.map(|x| format!("{x}")));
    push("--eta", args.eta.map(|x| format!("{x}")));
    push("--backlash", args.backlash.map(|x| format!("{x}")));
    push("--tolerance", args.tolerance.map(|x| format!("{x}")));
    push("--mesh-phase", args.mesh_phase.as_ref().map(axis));
    push("--worm-stiffness", args.worm_stiffness.as_ref().map(axis));
    if args.no_trace {
        v.push("--no-trace".into());
    }
    if args.no_plots {
        v.push("--no-plots".into());
    }
    if let Some(st) = &args.stack {
        let vals: Vec<String> = st.values.iter().map(|x| format!("{x}")).collect();
        v.push("--stack".into());
        v.push(format!("{}={}", st.parameter.key(), vals.join(",")));
    }
    v
}

/// Resolve and validate an invocation (nothing computed, nothing written).
pub fn prepare(args: &Args) -> Result<Prepared, CliError> {
    let (case, case_args, spec, has_case) = resolve(args)?;
    let identity = serde_json::json!({
        "tool": "strutt",
        "version": strutt_model::VERSION,
        IDENTITY_ARGV: canonical_argv(args),
        "case": case.name,
        "params": spec.base,
        "options": spec.options,
        "plane": spec.kind,
        "omega": spec.x,
        "y": spec.y,
    });
    Ok(Prepared {
        case,
        case_args,
        spec,
        has_case,
        identity,
    })
}

/// Resolve the case, the axes and the plane; validate everything.
fn resolve(args: &Args) -> Result<(Case, CaseArgs, MapSpec, bool), CliError> {
    if args.threads == Some(0) {
        return Err(CliError::Input(
            "invalid `--threads` = 0: must be ≥ 1".into(),
        ));
    }
    let kappa_value = match args.kappa {
        Some(KappaArg::Value(k)) => Some(k),
        _ => None,
    };
    let kappa_axis = match args.kappa {
        Some(KappaArg::Axis(a)) => Some(a),
        _ => None,
    };
    if kappa_axis.is_some() && args.zeta_axis.is_some() {
        return Err(CliError::Input(
            "`--kappa MIN:MAX:N` and `--zeta-axis` both give the second axis; give one".into(),
        ));
    }
    // Without a case file the flags give the point; Ω is a placeholder (no operating point).
    let has_case = args.case.is_some();
    let omega_flag = args.omega.unwrap_or(DEFAULT_OMEGA);
    let case_args = CaseArgs {
        case: args.case.clone(),
        zeta: args.zeta.or_else(|| {
            (!has_case)
                .then_some(args.zeta_axis.map(|a| a.min))
                .flatten()
        }),
        kappa: kappa_value,
        omega: (!has_case).then_some(omega_flag.min.max(f64::MIN_POSITIVE)),
        rpm: None,
        fbar: args.fbar,
        eta: args.eta,
        backlash: args.backlash,
    };
    if let Some(t) = args.tolerance
        && !t.is_finite()
    {
        return Err(CliError::Input(format!(
            "invalid `--tolerance` = {t}: must be finite, in [1e-14, 1e-2]"
        )));
    }
    let case = case_args.resolve_range()?;
    let study = case.file.map.clone().unwrap_or_default();
    if !has_case && args.rpm.is_some() {
        return Err(CliError::Input(
            "`--rpm` needs gear data (a case file with a [gear] table); without one give `--omega`"
                .into(),
        ));
    }
    let conv = case.conversion.as_ref();
    let (x, x_name) = match (args.omega, args.rpm, study.omega, study.rpm) {
        (Some(a), _, _, _) => (a, "--omega"),
        (None, Some(r), _, _) => (crate::common::rpm_axis_to_omega(conv, r, "--rpm")?, "--rpm"),
        (None, None, Some(a), _) => (a, "map.omega"),
        (None, None, None, Some(r)) => (
            crate::common::rpm_axis_to_omega(conv, r, "map.rpm")?,
            "map.rpm",
        ),
        (None, None, None, None) => (DEFAULT_OMEGA, "--omega"),
    };
    let (plane, y, y_name) = match (kappa_axis, args.zeta_axis, study.kappa, study.zeta) {
        (Some(a), _, _, _) => (Plane::OmegaKappa, a, "--kappa"),
        (None, Some(a), _, _) => (Plane::OmegaZeta, a, "--zeta-axis"),
        (None, None, Some(a), _) => (Plane::OmegaKappa, a, "map.kappa"),
        (None, None, None, Some(a)) => (Plane::OmegaZeta, a, "map.zeta"),
        (None, None, None, None) => (Plane::OmegaKappa, DEFAULT_KAPPA, "--kappa"),
    };
    // Every flag is used or refused: a point value of the quantity the map sweeps would be
    // silently overwritten by the axis.
    if plane == Plane::OmegaKappa && kappa_value.is_some() {
        return Err(CliError::Input(format!(
            "`--kappa` with one value is not used by an Ω × κ map (its κ axis is {}): give `--kappa MIN:MAX:N` for the axis, or `--zeta-axis` to map over ζ at this κ",
            if y_name == "--kappa" {
                "the default 0:1:N".to_string()
            } else {
                format!("`{y_name}`")
            }
        )));
    }
    if plane == Plane::OmegaZeta && args.zeta.is_some() {
        return Err(CliError::Input(format!(
            "`--zeta` is not used by an Ω × ζ map (its ζ axis comes from `{y_name}`): drop it, or map over κ"
        )));
    }
    let mut spec = match plane {
        Plane::OmegaKappa => MapSpec::omega_kappa(x, y, case.params.clone()),
        Plane::OmegaZeta => MapSpec::omega_zeta(x, y, case.params.clone()),
    };
    if let Some(t) = args
        .tolerance
        .or(case.file.floquet.as_ref().and_then(|f| f.tolerance))
    {
        spec.options.floquet.tolerance = t;
    }
    spec.validate_named(FieldNames {
        x: x_name,
        y: y_name,
    })
    .map_err(|e| match e {
        MapError::Options(m) => CliError::Input(crate::common::flag_message(&m)),
        e => input(e),
    })?;
    // Charts hold one more f64 per cell (the exponent grid).
    if !args.no_plots {
        let cells = (x.n as u64) * (y.n as u64);
        let estimate = cells * (RASTER_BYTES_PER_CELL + CHART_BYTES_PER_CELL);
        let cap = spec.options.memory_cap.0;
        if estimate > cap {
            return Err(input(MapError::TooLarge {
                nx: x.n,
                ny: y.n,
                estimate,
                cap,
            }));
        }
    }
    Ok((case, case_args, spec, has_case))
}

fn shard_error(e: ShardError) -> CliError {
    match e {
        ShardError::Io { .. } => CliError::Io(e.to_string()),
        e => CliError::Input(e.to_string()),
    }
}

/// Run: the whole map (in resumable chunks), or one shard of it (`--shard K/N`).
pub fn run(args: Args) -> Result<u8, CliError> {
    if crate::cmd::train::is_train_case(args.case.as_deref()) {
        for (flag, given) in [
            ("--zeta-axis", args.zeta_axis.is_some()),
            ("--zeta", args.zeta.is_some()),
            ("--fbar", args.fbar.is_some()),
            ("--eta", args.eta.is_some()),
            ("--backlash", args.backlash.is_some()),
            ("--stack", args.stack.is_some()),
        ] {
            if given {
                return Err(CliError::Input(format!(
                    "`{flag}` is not available for gear-train maps (axes: --rpm or --omega × one of --mesh-phase, --variation, --kappa, --spring-stiffness)"
                )));
            }
        }
        let (kappa_axis, kappa_value) = match args.kappa {
            Some(KappaArg::Axis(a)) => (Some(a), None),
            Some(KappaArg::Value(k)) => (None, Some(k)),
            None => (None, None),
        };
        return crate::cmd::map_train::run(crate::cmd::map_train::TrainMapArgs {
            case: args.case.clone().expect("a train case has a path"),
            rpm: args.rpm,
            omega: args.omega,
            mesh_phase: args.mesh_phase,
            variation: args.variation,
            kappa: kappa_axis,
            kappa_value,
            spring_stiffness: args.spring_stiffness.or(args.worm_stiffness),
            spring_flag: if args.worm_stiffness.is_some() {
                "--worm-stiffness"
            } else {
                "--spring-stiffness"
            },
            mesh: args.mesh.clone(),
            spring: args.spring.clone(),
            tolerance: args.tolerance,
            threads: args.threads,
            out: args.out.clone(),
            no_plots: args.no_plots,
            json: args.json,
            no_trace: args.no_trace,
            shard: args.shard,
            no_resume: args.no_resume,
        });
    }
    if args.variation.is_some()
        || args.spring_stiffness.is_some()
        || args.mesh.is_some()
        || args.spring.is_some()
    {
        return Err(CliError::Input(
            "`--variation`, `--spring-stiffness`, `--mesh` and `--spring` apply to [train] cases"
                .into(),
        ));
    }
    if args.mesh_phase.is_some() || args.worm_stiffness.is_some() || args.no_trace {
        return Err(CliError::Input(
            "`--mesh-phase`, `--worm-stiffness` and `--no-trace` apply to [drive] cases".into(),
        ));
    }
    let prepared = prepare(&args)?;
    if let Some((stack, field)) = stack_of(&args, &prepared) {
        return run_stack(&args, &prepared, &stack, field);
    }
    let spec = &prepared.spec;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&prepared.case, "map"));
    let cost = CostModel::default();
    let points = spec.x.n * spec.y.n;
    let range = match args.shard {
        Some(id) => shard::shard_range(spec, id, &cost).map_err(shard_error)?,
        None => 0..points,
    };
    let progress_dir = resume::progress_dir(&out_dir, args.shard);
    let checkpoint = (!args.no_resume).then_some(Checkpoint {
        dir: &progress_dir,
        identity: &prepared.identity,
    });
    let pb = progress(range.len() as u64, "map");
    let (chunks, stats) = strutt_map::in_pool(args.threads, || {
        resume::compute_resumable(
            spec,
            range.clone(),
            resume::DEFAULT_CHUNKS,
            &cost,
            checkpoint,
            &|n| pb.inc(n as u64),
        )
    })
    .map_err(input)?
    .map_err(shard_error)?;
    pb.finish_and_clear();
    if stats.reused > 0 {
        eprintln!(
            "resumed: {} of {} chunks from {}",
            stats.reused,
            stats.chunks,
            progress_dir.display()
        );
    }
    let code = match args.shard {
        Some(id) => write_shard(&args, &prepared, id, &cost, chunks, &out_dir)?,
        None => finish(&args, &prepared, shard::assemble(spec, chunks))?,
    };
    resume::clear(&progress_dir).map_err(shard_error)?;
    Ok(code)
}

/// Write shard `id` (atomically, synced) and report it.
fn write_shard(
    args: &Args,
    prepared: &Prepared,
    id: ShardId,
    cost: &CostModel,
    chunks: Vec<shard::Block>,
    out_dir: &Path,
) -> Result<u8, CliError> {
    let spec = &prepared.spec;
    let block = shard::Block::concat(chunks);
    let header = shard::BlockHeader::new(
        shard::BlockKind::Shard { shard: id },
        [spec.x.n, spec.y.n],
        block.range.clone(),
        *cost,
        prepared.identity.clone(),
    );
    let path = out_dir.join(shard::shard_file_name(id.k, id.n));
    shard::write_block(&path, &header, &block, true).map_err(shard_error)?;
    let omega = spec.x.values();
    let share = shard::range_cost(&omega, spec.y.n, block.range.clone(), cost)
        / shard::range_cost(&omega, spec.y.n, 0..spec.x.n * spec.y.n, cost);
    if args.json {
        let s = serde_json::json!({
            "shard": id.to_string(),
            "file": path.display().to_string(),
            "points": [block.range.start, block.range.end],
            "rows": header.rows,
            "cost_share": share,
            "fingerprint": header.fingerprint,
        });
        print!("{}", to_json(&s)?);
    } else {
        println!(
            "shard {id}: points {}..{} (Ω rows {}..={}, {:.2} % of the cost) -> {}",
            block.range.start,
            block.range.end,
            header.rows[0],
            header.rows[1],
            100.0 * share,
            path.display()
        );
    }
    Ok(0)
}

/// Output stage, shared with `strutt merge`: trace the tongues, build the charts, then write
/// the charts and map.json (each atomically, only after all computation succeeded) and print
/// the summary.
pub fn finish(args: &Args, prepared: &Prepared, raster: Raster) -> Result<u8, CliError> {
    let spec = &prepared.spec;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&prepared.case, "map"));
    let map = strutt_map::assemble(spec, raster);
    let charts = map_charts(args, prepared, &map)?;
    finish_map(args, prepared, map, charts, &out_dir, true)?;
    Ok(0)
}

/// Charts of one map by file stem (`None` with `--no-plots`).
type Charts = Option<Vec<(&'static str, strutt_plot::Chart)>>;

/// Build the charts of `map` (computes the undamped companion map of the Ince–Strutt pair);
/// nothing is written.
fn map_charts(args: &Args, prepared: &Prepared, map: &StabilityMap) -> Result<Charts, CliError> {
    if args.no_plots {
        return Ok(None);
    }
    let p = prepared;
    build_charts(&p.case, &p.spec, map, p.has_case, args.threads).map(Some)
}

/// Write the charts and map.json of a traced `map` into `out_dir` (each atomically) and,
/// if `print`, the summary; returns the files written (relative to `out_dir`).
fn finish_map(
    args: &Args,
    prepared: &Prepared,
    map: StabilityMap,
    charts: Charts,
    out_dir: &Path,
    print: bool,
) -> Result<Vec<String>, CliError> {
    let Prepared {
        case,
        case_args,
        spec,
        ..
    } = prepared;
    let out_dir = out_dir.to_path_buf();

    if let Some((i, j)) = map.raster.first_inaccurate {
        return Err(CliError::Numerical(format!(
            "{} map point(s) fail their accuracy check (Liouville residual above the tolerance {:.1e}), the first at Ω = {}, {} = {}: no verdict there (use a looser --tolerance or the default method)",
            map.raster.inaccurate_points,
            spec.options.floquet.tolerance,
            map.raster.omega[i],
            spec.kind.y_key(),
            map.raster.y[j]
        )));
    }
    crate::common::ensure_finite(&map.raster.spectral_radius)?;
    crate::common::ensure_finite(&map.raster.trace)?;
    crate::common::ensure_finite(&map.raster.det)?;
    // Write: charts, then map.json.
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| CliError::Io(format!("cannot create {}: {e}", out_dir.display())))?;
    let mut files = Vec::new();
    if let Some(charts) = &charts {
        let paths: Vec<std::path::PathBuf> = charts.iter().map(|(s, _)| out_dir.join(s)).collect();
        let items: Vec<(&strutt_plot::Chart, &Path)> = charts
            .iter()
            .zip(&paths)
            .map(|((_, c), p)| (c, p.as_path()))
            .collect();
        strutt_map::in_pool(args.threads, || strutt_plot::save_all(&items))
            .map_err(input)?
            .map_err(|e| {
                CliError::Io(format!(
                    "cannot write the charts in {}: {e}",
                    out_dir.display()
                ))
            })?;
        for (stem, _) in charts {
            files.push(format!("{stem}.svg"));
            files.push(format!("{stem}.png"));
        }
    }
    let provenance = Provenance::of(case, case_args);
    let conv = case.conversion.as_ref();
    let extra = MapExtra {
        provenance,
        rpm: conv.map(|c| {
            map.raster
                .omega
                .iter()
                .map(|&w| c.rpm_from_omega(w))
                .collect()
        }),
        mesh_hz: conv.map(|c| map.raster.omega.iter().map(|&w| c.mesh_hz(w)).collect()),
        critical_physical: conv.map(|c| {
            map.tongues
                .critical
                .iter()
                .map(|t| TonguePhysical {
                    order: t.order,
                    omega: t.omega,
                    rpm: c.rpm_from_omega(t.omega),
                    mesh_hz: c.mesh_hz(t.omega),
                    centre_rpm: c.rpm_from_omega(2.0 / t.order as f64),
                    centre_mesh_hz: c.mesh_hz(2.0 / t.order as f64),
                })
                .collect()
        }),
    };
    // map.csv: long format, one row per grid point, streamed (a 1000 × 1000 map has 1e6 rows;
    // numbers in shortest round-trip form, like `common::csv_num`; no field needs quoting).
    let r = &map.raster;
    crate::common::write_atomic_with(&out_dir.join("map.csv"), |f| {
        use std::io::Write as _;
        let mut w = std::io::BufWriter::new(f);
        // The y column: kappa, zeta, or for a non-cosine shape the peak-to-peak variation
        // in percent (as drawn on the chart).
        let y_scale = chart::y_scale_for(spec.kind, &spec.base.stiffness);
        let y_col = if y_scale == 1.0 {
            map.raster.plane.y_key()
        } else {
            "variation_pp_percent"
        };
        write!(w, "omega,{y_col},spectral_radius,stable,trace,det")?;
        if conv.is_some() {
            write!(w, ",rpm,mesh_hz")?;
        }
        writeln!(w)?;
        for (i, &om) in r.omega.iter().enumerate() {
            for (j, &y) in r.y.iter().enumerate() {
                let y = if y_scale == 1.0 { y } else { y_scale * y };
                write!(
                    w,
                    "{om},{y},{},{},{},{}",
                    r.spectral_radius[i][j], r.stable[i][j], r.trace[i][j], r.det[i][j]
                )?;
                if let Some(c) = conv {
                    write!(w, ",{},{}", c.rpm_from_omega(om), c.mesh_hz(om))?;
                }
                writeln!(w)?;
            }
        }
        w.flush()
    })?;
    files.push("map.csv".into());
    let file = MapFile {
        extra: &extra,
        map: &map,
        options: &spec.options,
        params: &spec.base,
    };
    let json_path = out_dir.join("map.json");
    crate::common::write_atomic_with(&json_path, |w| write_json(w, &file))?;
    files.insert(0, "map.json".into());

    if !print {
        return Ok(files);
    }
    let r = &map.raster;
    if args.json {
        let s = Summary {
            out_dir: out_dir.display().to_string(),
            files: files.clone(),
            plane: r.plane,
            shape: [r.omega.len(), r.y.len()],
            stable_fraction: r.stable_fraction(),
            liouville_residual_max: r.liouville_residual_max,
            critical: &map.tongues.critical,
            closed_orders: &map.tongues.closed,
        };
        print!("{}", to_json(&s)?);
    } else {
        print!("{}", table(case, spec, &map, &out_dir, &files));
    }
    Ok(files)
}

/// Heat map of the damped map and, for Ω × κ, the Ince–Strutt pair (undamped companion map
/// on a grid of at most [`PAIR_MAX`]).
fn build_charts(
    case: &Case,
    spec: &MapSpec,
    map: &StabilityMap,
    has_case: bool,
    threads: Option<usize>,
) -> Result<Vec<(&'static str, strutt_plot::Chart)>, CliError> {
    use strutt_model::view::sig4;
    // "Ω = 0.2074" or, with gear data, "1500 rpm".
    let speed = |omega: f64| match case.conversion.as_ref() {
        Some(c) => format!("{} rpm", sig4(c.rpm_from_omega(omega))),
        None => format!("Ω = {}", sig4(omega)),
    };
    let op = if has_case && case.speed_given {
        y_of(&case.params, spec.kind).map(|y| OperatingPoint {
            omega: case.params.omega,
            y,
            label: format!(
                "operating point ({}, {} = {})",
                speed(case.params.omega),
                match spec.kind {
                    Plane::OmegaKappa
                        if !strutt_map::spec::kappa_is_cosine(&spec.base.stiffness) =>
                    {
                        "Δk_pp"
                    }
                    Plane::OmegaKappa => "κ",
                    Plane::OmegaZeta => "ζ",
                },
                match chart::y_scale_for(spec.kind, &spec.base.stiffness) {
                    1.0 => sig4(y),
                    k => format!("{} %", sig4(k * y)),
                }
            ),
        })
    } else {
        None
    };
    let damped_title = match spec.kind {
        Plane::OmegaKappa => format!("{}: stability map, ζ = {}", case.name, sig4(spec.base.zeta)),
        Plane::OmegaZeta => format!("{}: stability map over Ω × ζ", case.name),
    };
    // Say so in the title when the operating point lies outside the map.
    let outside = op.as_ref().filter(|p| {
        p.omega < spec.x.min || p.omega > spec.x.max || p.y < spec.y.min || p.y > spec.y.max
    });
    let damped_title = match outside {
        Some(p) => format!(
            "{damped_title} (operating point {} lies outside)",
            speed(p.omega)
        ),
        None => damped_title,
    };
    // With gear data the charts are drawn over pinion speed (rpm ∝ Ω), Ω along the top.
    let in_rpm = |h: strutt_plot::HeatMap| chart::in_pinion_rpm(h, case.conversion.as_ref());
    let damped = chart::heat_map(map, &damped_title, op.as_ref());
    let damped = in_rpm(chart::with_y_axis_for(
        damped,
        spec.kind,
        &spec.base.stiffness,
    ));
    let mut charts = vec![("map", strutt_plot::Chart::from(damped.clone()))];
    if spec.kind == Plane::OmegaKappa {
        let mut u = spec.clone();
        u.base.zeta = 0.0;
        u.x.n = u.x.n.min(PAIR_MAX.0);
        u.y.n = u.y.n.min(PAIR_MAX.1);
        let und = strutt_map::in_pool(threads, || strutt_map::compute(&u, &|| {}))
            .map_err(input)?
            .map_err(input)?;
        let und_chart = chart::heat_map(&und, "undamped, ζ = 0", op.as_ref());
        let mut und_chart = chart::with_y_axis_for(und_chart, spec.kind, &spec.base.stiffness);
        und_chart.legend = strutt_plot::LegendPosition::Hidden;
        let und_chart = in_rpm(und_chart);
        let mut d = damped;
        d.title = format!("damped, ζ = {}", sig4(spec.base.zeta));
        let pair = chart::ince_strutt_pair(
            und_chart,
            d,
            &format!("{}: Ince–Strutt diagram, undamped and damped", case.name),
        );
        charts.push(("map_pair", pair.into()));
    }
    Ok(charts)
}

/// The human-readable summary.
fn table(case: &Case, spec: &MapSpec, map: &StabilityMap, out: &Path, files: &[String]) -> String {
    use std::fmt::Write as _;
    let r = &map.raster;
    let y_sym = match spec.kind {
        Plane::OmegaKappa if !strutt_map::spec::kappa_is_cosine(&spec.base.stiffness) => "Δk_pp",
        Plane::OmegaKappa => "κ",
        Plane::OmegaZeta => "ζ",
    };
    use strutt_model::view::sig4;
    // y values as drawn: the peak-to-peak variation of a non-cosine shape in %.
    let y_scale = chart::y_scale_for(spec.kind, &spec.base.stiffness);
    let yv = |y: f64| {
        if y_scale == 1.0 {
            sig4(y)
        } else {
            format!("{} %", sig4(y_scale * y))
        }
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case: {}   map Ω × {y_sym}: {} × {} points, Ω ∈ [{}, {}], {y_sym} ∈ [{}, {}]{}",
        case.name,
        r.omega.len(),
        r.y.len(),
        sig4(spec.x.min),
        sig4(spec.x.max),
        yv(spec.y.min),
        yv(spec.y.max),
        match spec.kind {
            Plane::OmegaKappa => format!(", ζ = {}", sig4(spec.base.zeta)),
            Plane::OmegaZeta => String::new(),
        }
    );
    let _ = writeln!(
        s,
        "  stable fraction {:.2} %, marginal {:.2} %, max Liouville residual = {:.1e}",
        100.0 * r.stable_fraction(),
        100.0 * r.marginal_fraction(),
        r.liouville_residual_max
    );
    if y_sym == "Δk_pp" {
        let _ = writeln!(
            s,
            "  Δk_pp = (k_max − k_min)/k_m, the whole {} shape scaled about the mean \
             (k = 1 + s (k̃ − 1)); the case has Δk_pp = {}",
            match spec.base.stiffness {
                strutt_model::MeshStiffness::Rectangular { .. } => "rectangular",
                _ => "Fourier",
            },
            yv(strutt_map::spec::peak_to_peak(&spec.base.stiffness))
        );
    }
    if !map.tongues.critical.is_empty() {
        let conv = case.conversion.as_ref();
        let _ = writeln!(
            s,
            "  tongue  boundary             critical {y_sym:<6}  at Ω{}",
            if conv.is_some() {
                "      pinion rpm   mesh Hz"
            } else {
                ""
            }
        );
        for c in &map.tongues.critical {
            let _ = writeln!(
                s,
                "  n={:<5} {:<20} {:<15} {:<9}{}{}",
                c.order,
                match c.kind {
                    strutt_map::TongueKind::Flip => "μ = −1 (flip)",
                    strutt_map::TongueKind::Divergence => "μ = +1 (divergence)",
                },
                yv(c.y),
                sig4(c.omega),
                conv.map_or(String::new(), |cv| format!(
                    "   {:<12} {}",
                    strutt_model::view::sig4(cv.rpm_from_omega(c.omega)),
                    strutt_model::view::sig4(cv.mesh_hz(c.omega))
                )),
                if c.inside_map {
                    ""
                } else {
                    "  (outside the map)"
                }
            );
        }
    }
    if !map.tongues.closed.is_empty() {
        let list: Vec<String> = map.tongues.closed.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(
            s,
            "  tongues n = {} do not open inside the map",
            list.join(", ")
        );
    }
    let _ = writeln!(s, "wrote {}: {}", out.display(), files.join(", "));
    s
}

/// The stack of this invocation, if any (`--stack` overrides the case's `[map] stack`),
/// with the key that names it in messages.
fn stack_of(args: &Args, prepared: &Prepared) -> Option<(MapStackInput, &'static str)> {
    match &args.stack {
        Some(s) => Some((s.clone(), "--stack")),
        None => prepared
            .case
            .file
            .map
            .as_ref()
            .and_then(|m| m.stack.clone())
            .map(|s| (s, "map.stack")),
    }
}

/// `strutt map` with a stack: validate every map, compute them one after another, then
/// write OUT/PARAM=VALUE/ (as a plain map), OUT/stack.json and OUT/stack_critical.svg/png.
fn run_stack(
    args: &Args,
    prepared: &Prepared,
    stack: &MapStackInput,
    field: &str,
) -> Result<u8, CliError> {
    if args.shard.is_some() {
        return Err(CliError::Input(format!(
            "`--shard` cannot be used with a stack of maps (`{field}`): run the stack in one \
             process, or shard each value as its own map"
        )));
    }
    stack.validate(field)?;
    stack.validate_for(field, &prepared.spec.base.stiffness)?;
    let specs = map_stack::specs(&prepared.spec, stack).map_err(input)?;
    // Every map of the stack (and its charts) is held until the writes: check the total.
    let spec = &prepared.spec;
    let per_map = spec
        .memory_estimate()
        .unwrap_or(u64::MAX)
        .saturating_add(if args.no_plots {
            0
        } else {
            (spec.x.n as u64) * (spec.y.n as u64) * (RASTER_BYTES_PER_CELL + CHART_BYTES_PER_CELL)
        });
    let total = per_map.saturating_mul(specs.len() as u64);
    if total > spec.options.memory_cap.0 {
        return Err(CliError::Input(format!(
            "a stack of {} maps of {} × {} points needs ≈ {total} bytes, above the memory cap \
             of {} bytes: use fewer values or a coarser grid",
            specs.len(),
            spec.x.n,
            spec.y.n,
            spec.options.memory_cap.0
        )));
    }
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&prepared.case, "map"));

    let pb = progress((prepared.spec.x.n * specs.len()) as u64, "map stack");
    let result = strutt_map::in_pool(args.threads, || {
        map_stack::compute_stack(&prepared.spec, stack, &|| pb.inc(1))
    })
    .map_err(input)?
    .map_err(input)?;
    pb.finish_and_clear();

    // Every chart (including the undamped companion maps) before anything is written.
    let mut subs = Vec::with_capacity(specs.len());
    for (spec, map) in specs.iter().zip(&result.maps) {
        let mut p = prepared.clone();
        p.case.params = spec.base.clone();
        p.spec = spec.clone();
        let charts = map_charts(args, &p, map)?;
        subs.push((p, charts));
    }
    // One sub-directory per value, written by the map command's own output stage.
    let mut dirs = Vec::with_capacity(specs.len());
    for (((p, charts), map), &v) in subs.into_iter().zip(&result.maps).zip(&result.values) {
        let name = map_stack::dir_name(stack.parameter, v);
        finish_map(args, &p, map.clone(), charts, &out_dir.join(&name), false)?;
        dirs.push(name);
    }

    let mut files = Vec::new();
    if !args.no_plots {
        let title = format!(
            "{}: critical {} of each tongue against {}",
            prepared.case.name,
            match prepared.spec.kind {
                Plane::OmegaKappa => "κ",
                Plane::OmegaZeta => "ζ",
            },
            map_stack::parameter_label(stack.parameter)
        );
        let chart = chart::critical_chart(&result, &title);
        let path = out_dir.join("stack_critical");
        let (w, h) = chart.default_size();
        strutt_plot::save(&chart, &path, w, h)
            .map_err(|e| CliError::Io(format!("cannot write {}: {e}", path.display())))?;
        files.push("stack_critical.svg".to_string());
        files.push("stack_critical.png".to_string());
    }
    let doc = serde_json::json!({
        "tool": "strutt",
        "version": strutt_model::VERSION,
        "case": prepared.case.name,
        "parameter": stack.parameter,
        "values": result.values,
        "plane": spec.kind,
        "omega": spec.x,
        "y": spec.y,
        "params": spec.base,
        "options": spec.options,
        "maps": dirs.iter().map(|d| format!("{d}/map.json")).collect::<Vec<_>>(),
        "critical": result.critical,
    });
    crate::common::write_atomic(&out_dir.join("stack.json"), to_json(&doc)?.as_bytes())?;
    files.insert(0, "stack.json".to_string());

    if args.json {
        let s = serde_json::json!({
            "out_dir": out_dir.display().to_string(),
            "files": files,
            "maps": dirs,
            "parameter": stack.parameter,
            "values": result.values,
            "critical": result.critical,
        });
        print!("{}", to_json(&s)?);
    } else {
        print!(
            "{}",
            stack_table(&result, spec.kind, &out_dir, &dirs, &files)
        );
    }
    Ok(0)
}

/// The human-readable summary of a stack: critical value per tongue per stacked value.
fn stack_table(
    st: &map_stack::MapStack,
    plane: Plane,
    out: &Path,
    dirs: &[String],
    files: &[String],
) -> String {
    use std::fmt::Write as _;
    let y_sym = match plane {
        Plane::OmegaKappa => "κ",
        Plane::OmegaZeta => "ζ",
    };
    let mut orders: Vec<u32> = st.critical.iter().flatten().map(|c| c.order).collect();
    orders.sort_unstable();
    orders.dedup();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "stack of {} maps over {}: critical {y_sym} per tongue",
        st.values.len(),
        st.parameter.key()
    );
    let _ = write!(s, "  {:<16}", st.parameter.key());
    for n in &orders {
        let _ = write!(s, " {:<14}", format!("n={n}"));
    }
    let _ = writeln!(s);
    for (v, cs) in st.values.iter().zip(&st.critical) {
        let _ = write!(s, "  {:<16}", format!("{v}"));
        for n in &orders {
            let cell = cs
                .iter()
                .find(|c| c.order == *n)
                .map_or("—".to_string(), |c| format!("{:.8}", c.y));
            let _ = write!(s, " {cell:<14}");
        }
        let _ = writeln!(s);
    }
    let mut all: Vec<String> = files.to_vec();
    all.extend(dirs.iter().map(|d| format!("{d}/")));
    let _ = writeln!(s, "wrote {}: {}", out.display(), all.join(", "));
    s
}
