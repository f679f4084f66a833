//! `strutt frc`: frequency-response curve by pseudo-arclength continuation of harmonic
//! balance, with stability, folds, period doublings and grazing.
use crate::common::{CaseArgs, CliError, Provenance, default_out, to_json, write_atomic};
use serde::Serialize;
use std::path::{Path, PathBuf};
use strutt_hb::{Frc, FrcOptions, Harmonics, frequency_response};
use strutt_plot::{
    Chart, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Series, VLine,
};

/// Long help of `strutt frc` (shown by `--help`, after the options).
const LONG_HELP: &str = "\
Solver, chosen from the stiffness shape (the same choice as `strutt response`):
  rectangular or constant stiffness: shooting on the exact piecewise flow — closed-form
    matrix exponentials between the stiffness switches (known) and the contact switches
    x = ±b (located by root finding), the exact monodromy (product of the pieces'
    exponentials; the saltation at a contact switch is the identity because the force is
    continuous) for stability; no truncation, --harmonics unused;
  cosine (κ > 0) or Fourier stiffness: harmonic balance with H harmonics.
Truncation (harmonic balance only), the same rule as `strutt response`: H fixed, or grown
×1.5 until the largest estimated truncation error along the curve is below the tolerance
(1e-4 with backlash, 1e-12 without), up to H = 120; at the cap the curve is written with its
estimate, a warning names --harmonics, and the exit code is 3.

Continues the periodic orbit of x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η_n n²Ω² sin(…)
in (coefficients, Ω) from --omega-min to --omega-max, following it around folds. Every
point carries its Floquet stability (the linearisation about the orbit, teeth separated
where |x| ≤ b), its contact state and its harmonics. Folds (jump frequencies of a sweep),
period doublings (a multiplier through −1) and grazing (min x = b: contact loss begins;
min x = −b: back-side contact begins) are located and refined.

Writes into --out (default reports/out/<case>/frc):
  branch.json        points (omega, amplitude = half peak-to-peak, xmax, xmin, xdot_max,
                     xdot_min (x' = dx/dτ), rms, stable,
                     multipliers, contact, harmonics, …), folds, period_doublings,
                     grazing, outcome, complete, the zero-backlash curve, parameters,
                     options and version
  frc.svg/.png       amplitude vs Ω: stable solid, unstable dashed, folds ▲, period
                     doublings ◆, grazing ●; the zero-backlash curve dotted when b > 0
  frc_extremes.svg/.png  xmax and xmin vs Ω with the flank positions ±b
A run that ends early (step too small, Newton failure) still writes what it computed,
with \"complete\": false, and exits 3.

Whole drive ([drive] case): the periodic forced response with both meshes in contact
(exact periodic solve per speed, as `strutt response`) at --points speeds from --rpm-min to
--rpm-max (pinion rpm; default [margin] rpm_range). Writes frc_drive.json (per speed: F_A,
F_B min/mean/max (N), static forces, K_v, position error (arcsec) and its peak-to-peak,
both_closed, contact_kept, the linear orbit's stability, the required pre-load;
opening_rpm lists the speeds where a mesh is not closed, contact_lost_rpm those where contact
is lost on the linear orbit (values there are linear (contact assumed), not valid),
unstable_rpm / unstable those where the linear orbit is unstable, with type and tongue;
both kinds are shaded on the charts; the static contact state is used as in `strutt response`),
frc_drive.csv, frc_drive_forces.svg/.png (mesh-force envelopes vs rpm with the zero-force
line) and frc_drive_position.svg/.png (position error peak-to-peak vs rpm).

Examples:
  strutt frc reports/cases/dual_pinion.toml --rpm-min 5 --rpm-max 400 --points 300
  strutt frc --zeta 0.05 --kappa 0.2 --fbar 0.1 --eta 0.05 --backlash 1 --omega 1 \\
             --omega-min 0.3 --omega-max 3 --harmonics 15
  strutt frc my_case.toml            (Ω range and H from its [frc] table)";

/// Frequency-response curve over an Ω range (pseudo-arclength continuation).
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// Lower end of the Ω range (the continuation starts here); default [frc].omega_min.
    #[arg(long, value_name = "A")]
    omega_min: Option<f64>,
    /// Upper end of the Ω range; default [frc].omega_max.
    #[arg(long, value_name = "B")]
    omega_max: Option<f64>,
    /// Lower end as a pinion speed in rpm (needs gear data, or a [drive] case, whose sweep
    /// defaults to its [margin] rpm_range); instead of --omega-min.
    #[arg(long, value_name = "RPM", conflicts_with = "omega_min")]
    rpm_min: Option<f64>,
    /// Upper end as a pinion speed in rpm (needs gear data); instead of --omega-max.
    #[arg(long, value_name = "RPM", conflicts_with = "omega_max")]
    rpm_max: Option<f64>,
    /// Number of harmonics H (default [frc].harmonics, else automatic: H grown ×1.5 until
    /// the largest estimated truncation error along the curve is below 1e-4 with backlash,
    /// 1e-12 without).
    #[arg(long, value_name = "H")]
    harmonics: Option<usize>,
    /// Output directory (default reports/out/<case>/frc).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print branch.json to stdout as well as writing it.
    #[arg(long)]
    json: bool,
    /// Skip the SVG/PNG charts (write branch.json only; for scripts and timing).
    #[arg(long)]
    no_charts: bool,
    /// [drive] cases: number of speeds, endpoints included (default 200). (A single mesh is
    /// traced by continuation, which chooses its own points.)
    #[arg(long, value_name = "N")]
    points: Option<usize>,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    #[serde(flatten)]
    frc: &'a Frc,
    /// Wall time of the computation (ms).
    compute_ms: f64,
    /// Each point of `points` in physical units (case with gear data and a length scale).
    #[serde(skip_serializing_if = "Option::is_none")]
    physical: Option<Vec<strutt_model::PhysicalPoint>>,
}

/// branch.csv: one row per curve point, the non-dimensional values and, with gear data,
/// rpm, Hz, µm and N.
fn branch_csv(frc: &Frc, scales: Option<&strutt_model::Scales>) -> String {
    use crate::common::{Csv, csv_num as n};
    let mut head = vec![
        "s",
        "omega",
        "amplitude",
        "xmax",
        "xmin",
        "xdot_max",
        "xdot_min",
        "mean",
        "rms",
        "stable",
        "spectral_radius",
        "contact",
        "separated_fraction",
        "force_min",
        "force_mean",
        "force_max",
        "truncation_error",
    ];
    if scales.is_some() {
        head.extend([
            "rpm",
            "mesh_hz",
            "dte_amplitude_um",
            "dte_max_um",
            "dte_min_um",
            "force_min_n",
            "force_mean_n",
            "force_max_n",
            "dynamic_factor",
        ]);
    }
    let mut csv = Csv::new(&head);
    for p in &frc.points {
        let mut row = vec![
            n(p.s),
            n(p.omega),
            n(p.amplitude),
            n(p.xmax),
            n(p.xmin),
            n(p.xdot_max),
            n(p.xdot_min),
            n(p.mean),
            n(p.rms),
            p.stable.to_string(),
            n(p.spectral_radius),
            contact_name(p.contact).into(),
            n(p.separated_fraction),
            n(p.force.min),
            n(p.force.mean),
            n(p.force.max),
            n(p.truncation_error),
        ];
        if let Some(sc) = scales {
            let ph = sc.point(p.omega, p.xmin, p.xmax, &p.force);
            row.extend([
                n(ph.rpm),
                n(ph.mesh_hz),
                n(ph.dte_amplitude_um),
                n(ph.dte_max_um),
                n(ph.dte_min_um),
                n(ph.force_min_n),
                n(ph.force_mean_n),
                n(ph.force_max_n),
                ph.dynamic_factor.map_or_else(|| "none".into(), n),
            ]);
        }
        csv.row(row);
    }
    csv.to_text()
}

/// The contact state as written in JSON and CSV.
pub fn contact_name(c: strutt_hb::ContactState) -> &'static str {
    match c {
        strutt_hb::ContactState::NoImpact => "no_impact",
        strutt_hb::ContactState::SingleSided => "single_sided",
        strutt_hb::ContactState::DoubleSided => "double_sided",
    }
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if let Some(dc) = crate::cmd::drive::load(&args.case)? {
        if args.omega_min.is_some() || args.omega_max.is_some() || args.harmonics.is_some() {
            return Err(CliError::Input(
                "a [drive] case sweeps pinion speed: use `--rpm-min` / `--rpm-max` (no --omega-min/--omega-max/--harmonics)".into(),
            ));
        }
        let range = dc.file.margin.as_ref().and_then(|m| m.rpm_range);
        let (a, b) = match (args.rpm_min, args.rpm_max, range) {
            (Some(a), Some(b), _) => (a, b),
            (a, b, Some([ra, rb])) => (a.unwrap_or(ra), b.unwrap_or(rb)),
            _ => {
                return Err(CliError::Input(
                    "missing `--rpm-min` / `--rpm-max` (or [margin] rpm_range in the case)".into(),
                ));
            }
        };
        return crate::cmd::frc_drive::run(
            dc,
            &args.case,
            a,
            b,
            args.points.unwrap_or(200),
            args.out.clone(),
            args.json,
            args.no_charts,
        );
    }
    if args.points.is_some() {
        return Err(CliError::Input(
            "`--points` applies to [drive] cases (a single-mesh curve is traced by continuation)"
                .into(),
        ));
    }
    let case = args.case.resolve_range()?;
    let study = case.file.frc.clone().unwrap_or_default();
    let (omega_min, omega_max) = omega_range(&args, &case)?;
    let mut opts = FrcOptions::new(&case.params, omega_min, omega_max);
    if let Some(h) = args.harmonics.or(study.harmonics) {
        opts.harmonics = Harmonics::Fixed(h);
    }
    opts.validate().map_err(|e| {
        CliError::Input(
            e.to_string()
                .replace("`omega_min`", "`--omega-min`")
                .replace("`omega_max`", "`--omega-max`")
                .replace("`harmonics`", "`--harmonics`"),
        )
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "frc"));
    let t0 = std::time::Instant::now();
    let frc = frequency_response(&case.params, &opts).map_err(|e| match e {
        strutt_hb::HbError::InvalidOption { .. } | strutt_hb::HbError::Params(_) => {
            CliError::Input(e.to_string())
        }
        _ => CliError::Numerical(e.to_string()),
    })?;
    let compute_ms = t0.elapsed().as_secs_f64() * 1e3;
    let scales = strutt_model::Scales::new(case.conversion.as_ref(), &case.params);
    let doc = Output {
        provenance: Provenance::of(&case, &args.case),
        frc: &frc,
        compute_ms,
        physical: scales.map(|sc| {
            frc.points
                .iter()
                .map(|p| sc.point(p.omega, p.xmin, p.xmax, &p.force))
                .collect()
        }),
    };
    let json = to_json(&doc)?;
    write_atomic(&out.join("branch.json"), json.as_bytes())?;
    write_atomic(
        &out.join("branch.csv"),
        branch_csv(&frc, scales.as_ref()).as_bytes(),
    )?;
    if !args.no_charts {
        let title = match frc.method {
            strutt_hb::SolverMethod::PiecewiseExact => {
                format!("{} — frequency response (exact piecewise flow)", case.name)
            }
            strutt_hb::SolverMethod::HarmonicBalance => {
                format!("{} — frequency response (H = {})", case.name, frc.harmonics)
            }
        };
        let amp = amplitude_chart(&frc, &title, case.params.backlash);
        let ext = extremes_chart(
            &frc,
            &format!("{} — extremes of x", case.name),
            case.params.backlash,
        );
        save(
            &crate::common::physical_chart(amp, scales.as_ref(), "DTE amplitude (µm)"),
            &out.join("frc"),
        )?;
        save(
            &crate::common::physical_chart(ext, scales.as_ref(), "dynamic transmission error (µm)"),
            &out.join("frc_extremes"),
        )?;
    }
    if args.json {
        print!("{json}");
    } else {
        print!("{}", summary(&frc, &out, compute_ms, !args.no_charts));
    }
    if frc.complete {
        let opts = strutt_hb::ResponseOptions {
            harmonics: Some(frc.options.harmonics),
            ..Default::default()
        };
        Ok(crate::cmd::response::truncation_exit(
            &opts,
            &case.params,
            frc.max_truncation_error,
        ))
    } else {
        eprintln!(
            "warning: the curve is incomplete: {}; what was computed is in {}",
            frc.outcome,
            out.display()
        );
        Ok(3)
    }
}

/// The Ω range from the flags (Ω or rpm) or the case's [frc] table (Ω or rpm); flags win.
fn omega_range(args: &Args, case: &strutt_model::Case) -> Result<(f64, f64), CliError> {
    let study = case.file.frc.clone().unwrap_or_default();
    let conv = case.conversion.as_ref();
    let end = |w: Option<f64>,
               r: Option<f64>,
               sw: Option<f64>,
               sr: Option<f64>,
               name: &str|
     -> Result<f64, CliError> {
        if let Some(w) = w {
            return Ok(w);
        }
        if let Some(r) = r {
            return crate::common::rpm_to_omega(conv, r, &format!("--rpm-{name}"));
        }
        if let Some(w) = sw {
            return Ok(w);
        }
        if let Some(r) = sr {
            return crate::common::rpm_to_omega(conv, r, &format!("frc.rpm_{name}"));
        }
        Err(CliError::Input(format!(
            "missing `--omega-{name}` or `--rpm-{name}` (or `omega_{name}` / `rpm_{name}` in the case's [frc] table)"
        )))
    };
    Ok((
        end(
            args.omega_min,
            args.rpm_min,
            study.omega_min,
            study.rpm_min,
            "min",
        )?,
        end(
            args.omega_max,
            args.rpm_max,
            study.omega_max,
            study.rpm_max,
            "max",
        )?,
    ))
}

fn save(chart: &Chart, stem: &Path) -> Result<(), CliError> {
    let (w, h) = chart.default_size();
    strutt_plot::save(chart, stem, w, h)
        .map_err(|e| CliError::Io(format!("cannot write {}: {e}", stem.display())))
}

/// Series of one quantity along the branch, split into stable (solid) and unstable (dashed)
/// runs; the refined folds and period doublings are the run boundaries.
fn stability_runs(
    frc: &Frc,
    y: fn(&strutt_hb::FrcPoint) -> f64,
    color: usize,
    label: &str,
) -> Vec<Series> {
    let mut pts: Vec<(f64, f64, f64, bool)> = frc
        .points
        .iter()
        .map(|p| (p.s, p.omega, y(p), p.stable))
        .collect();
    for e in frc.folds.iter().chain(&frc.period_doublings) {
        pts.push((e.point.s, e.point.omega, y(&e.point), e.point.stable));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Series> = Vec::new();
    let (mut named_stable, mut named_unstable) = (false, false);
    let mut i = 0;
    while i < pts.len() {
        let stable = pts[i].3;
        let mut run = vec![(pts[i].1, pts[i].2)];
        let mut j = i + 1;
        while j < pts.len() && pts[j].3 == stable {
            run.push((pts[j].1, pts[j].2));
            j += 1;
        }
        if j < pts.len() {
            // Share the boundary point so the curve has no gap.
            run.push((pts[j].1, pts[j].2));
        }
        let name = if stable && !named_stable {
            named_stable = true;
            format!("{label} stable")
        } else if !stable && !named_unstable {
            named_unstable = true;
            format!("{label} unstable")
        } else {
            String::new()
        };
        out.push(Series {
            name,
            points: run,
            style: if stable {
                LineStyle::Solid
            } else {
                LineStyle::Dashed
            },
            color: Some(color),
        });
        i = j;
    }
    out
}

fn event_markers(frc: &Frc, y: fn(&strutt_hb::FrcPoint) -> f64) -> Vec<Marker> {
    let mut m = Vec::new();
    for e in &frc.folds {
        m.push(Marker {
            x: e.point.omega,
            y: y(&e.point),
            label: Some(format!("fold Ω={:.4}", e.point.omega)),
            shape: MarkerShape::Triangle,
            color: Some(4),
        });
    }
    for e in &frc.period_doublings {
        m.push(Marker {
            x: e.point.omega,
            y: y(&e.point),
            label: Some(format!("PD Ω={:.4}", e.point.omega)),
            shape: MarkerShape::Diamond,
            color: Some(6),
        });
    }
    for e in &frc.grazing {
        m.push(Marker {
            x: e.point.omega,
            y: y(&e.point),
            label: None,
            shape: MarkerShape::Circle,
            color: Some(2),
        });
    }
    m
}

fn amplitude_chart(frc: &Frc, title: &str, b: f64) -> Chart {
    // The zero-backlash curve first, so the backlash branch is drawn over it.
    let mut series = Vec::new();
    if !frc.linear.is_empty() {
        series.push(Series {
            name: "zero backlash".into(),
            points: frc.linear.iter().map(|p| (p.omega, p.amplitude)).collect(),
            style: LineStyle::Dotted,
            color: Some(1),
        });
    }
    let label = if b > 0.0 { "backlash" } else { "response" };
    series.extend(stability_runs(frc, |p| p.amplitude, 0, label));
    Chart::Line(LineChart {
        title: title.into(),
        x_label: "Ω = ω_e / ω_n".into(),
        y_label: "amplitude (max x − min x)/2".into(),
        x_range: Some((frc.options.omega_min, frc.options.omega_max)),
        series,
        markers: event_markers(frc, |p| p.amplitude),
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}

fn extremes_chart(frc: &Frc, title: &str, b: f64) -> Chart {
    let mut series = Vec::new();
    if !frc.linear.is_empty() {
        series.push(Series {
            name: "zero backlash".into(),
            points: frc.linear.iter().map(|p| (p.omega, p.xmax)).collect(),
            style: LineStyle::Dotted,
            color: Some(1),
        });
        series.push(Series {
            name: String::new(),
            points: frc.linear.iter().map(|p| (p.omega, p.xmin)).collect(),
            style: LineStyle::Dotted,
            color: Some(1),
        });
    }
    series.extend(stability_runs(frc, |p| p.xmax, 0, "max x"));
    series.extend(stability_runs(frc, |p| p.xmin, 3, "min x"));
    if b > 0.0 {
        let (w0, w1) = (frc.options.omega_min, frc.options.omega_max);
        for (name, y) in [("x = b (contact loss)", b), ("x = −b (back contact)", -b)] {
            series.push(Series {
                name: name.into(),
                points: vec![(w0, y), (w1, y)],
                style: LineStyle::Dashed,
                color: Some(6),
            });
        }
    }
    let mut markers = event_markers(frc, |p| p.xmax);
    for e in &frc.grazing {
        markers.push(Marker {
            x: e.point.omega,
            y: e.point.xmin,
            label: Some(format!("grazing Ω={:.4}", e.point.omega)),
            shape: MarkerShape::Circle,
            color: Some(2),
        });
    }
    markers.retain(|m| m.shape != MarkerShape::Circle || m.label.is_some());
    Chart::Line(LineChart {
        title: title.into(),
        x_label: "Ω = ω_e / ω_n".into(),
        y_label: "x (dynamic transmission error / l_c)".into(),
        x_range: Some((frc.options.omega_min, frc.options.omega_max)),
        series,
        markers,
        vlines: Vec::<VLine>::new(),
        legend: LegendPosition::Auto,
        ..Default::default()
    })
}

fn summary(frc: &Frc, out: &Path, ms: f64, charts: bool) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let n = frc.points.len();
    let unstable = frc
        .points
        .iter()
        .filter(|p| p.verdict == strutt_floquet::Verdict::Unstable)
        .count();
    let marginal = frc
        .points
        .iter()
        .filter(|p| p.verdict == strutt_floquet::Verdict::Marginal)
        .count();
    let unstable = if marginal > 0 {
        format!("{unstable} unstable, {marginal} marginal")
    } else {
        format!("{unstable} unstable")
    };
    let _ = writeln!(
        s,
        "frequency response: {n} points ({unstable}), {}, {}, {ms:.1} ms",
        match frc.method {
            strutt_hb::SolverMethod::PiecewiseExact => "exact piecewise flow".to_string(),
            strutt_hb::SolverMethod::HarmonicBalance => format!("H = {}", frc.harmonics),
        },
        crate::common::name_of(&frc.outcome)
    );
    for e in &frc.folds {
        let _ = writeln!(
            s,
            "  fold              Ω = {:.8}  amplitude {:.6}",
            e.point.omega, e.point.amplitude
        );
    }
    for e in &frc.period_doublings {
        let _ = writeln!(
            s,
            "  period doubling   Ω = {:.8}  amplitude {:.6}",
            e.point.omega, e.point.amplitude
        );
    }
    for e in &frc.grazing {
        let _ = writeln!(
            s,
            "  grazing ({})  Ω = {:.8}  min x {:.6}",
            match e.grazing {
                Some(strutt_hb::GrazingKind::BackContact) => "back   ",
                _ => "contact",
            },
            e.point.omega,
            e.point.xmin
        );
    }
    let _ = writeln!(
        s,
        "checks: max |⟨k f(x)⟩ − F̄| {:.1e}, max Liouville {:.1e}, max truncation {:.1e}",
        frc.max_mean_force_residual, frc.max_liouville_residual, frc.max_truncation_error
    );
    let _ = writeln!(
        s,
        "wrote {}/branch.json, branch.csv{}",
        out.display(),
        if charts {
            ", frc.svg/.png, frc_extremes.svg/.png"
        } else {
            ""
        }
    );
    s
}
