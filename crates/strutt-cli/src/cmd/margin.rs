//! `strutt margin`: parametric-resonance margin check over the operating speed range.
use crate::common::{CaseArgs, CliError, Provenance, to_json};
use serde::Serialize;
use std::fmt::Write as _;
use strutt_model::view::sig4;
use strutt_report::ReportError;
use strutt_report::margin::{MarginReport, VariationAxis, margin_check};

/// Check the parametric-resonance margin over the operating speed range.
///
/// The range is `[margin] rpm_range` (pinion rpm, converted to Ω with the [gear] data),
/// `[margin] omega_range`, or the operating point alone. Reported: the minimum stability
/// margin 1 − ρ over the range (dense Floquet samples, worst one refined); the distance in
/// Ω from the range to the nearest unstable Ω on each side (edges of the tongues open at
/// the case κ, traced as zeros of the boundary functions); the κ headroom at each
/// operating speed (how much more stiffness variation before a tongue covers it); and the
/// nearest tongue's order and type. Thresholds: [margin] min_margin (default 0.05),
/// min_omega_distance (0.1, relative), min_kappa_headroom (0.1). Exit 0 when all pass,
/// 1 when any fails, 2 on bad input.
///
/// [drive] cases (whole drive): the pre-load check. The required pre-load (both meshes
/// closed all period, see `strutt preload`) at [margin] preload_points (200) speeds over
/// [margin] rpm_range (or the operating speed alone); pass when the case's pre-load exceeds
/// [margin] preload_factor (default 1.2) × required at every speed and the both-closed
/// linear orbit is stable there (drive Floquet multipliers, ρ + δρ < 1; where it is not,
/// the drive does not follow it and no required pre-load is claimed). The report states the
/// failing speed ranges: the worst shortfall (N m) in each, or the instability (type and
/// tongue, e.g. flip, n = 1 primary tongue of the 128 Hz mode).
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// Print the full result as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Out<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    #[serde(flatten)]
    margin: &'a MarginReport,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if let Some(dc) = crate::cmd::drive::load(&args.case)? {
        return run_drive(dc, &args);
    }
    let case = args.case.resolve_range()?;
    let m = margin_check(&case).map_err(|e| match e {
        ReportError::Input(s) => CliError::Input(s),
        ReportError::Numerical(s) => CliError::Numerical(s),
    })?;
    let code = if m.pass { 0 } else { 1 };
    if args.json {
        print!(
            "{}",
            to_json(&Out {
                provenance: Provenance::of(&case, &args.case),
                margin: &m,
            })?
        );
    } else {
        print!("{}", table(&case, &m));
    }
    Ok(code)
}

/// " (N rpm, mesh f_e Hz)" for a pinion speed, with the mesh frequency f_e = Z1 rpm / 60.
fn rpm(case: &strutt_model::Case, x: Option<f64>) -> String {
    match (x, case.conversion.as_ref()) {
        (Some(r), Some(c)) => format!(
            " ({} rpm, mesh {} Hz)",
            sig4(r),
            sig4(c.pinion_teeth as f64 * r / 60.0)
        ),
        (Some(r), None) => format!(" ({} rpm)", sig4(r)),
        _ => String::new(),
    }
}

/// How the variation values of a margin report read: κ of the cosine (a number), or the
/// peak-to-peak variation of any other shape in percent.
struct Var(VariationAxis);

impl Var {
    /// The symbol: "κ" or "Δk_pp".
    fn sym(&self) -> &'static str {
        match self.0 {
            VariationAxis::Kappa => "κ",
            VariationAxis::PeakToPeak => "Δk_pp",
        }
    }
    /// A value (or a difference of values) on the axis, four significant figures.
    fn val(&self, x: f64) -> String {
        match self.0 {
            VariationAxis::Kappa => sig4(x),
            VariationAxis::PeakToPeak => format!("{} %", sig4(100.0 * x)),
        }
    }
    fn opt(&self, x: Option<f64>) -> String {
        x.map_or_else(|| "–".into(), |v| self.val(v))
    }
}

fn opt4(x: Option<f64>) -> String {
    x.map_or_else(|| "–".into(), sig4)
}

/// The human-readable margin table (four significant figures; the JSON has full precision).
fn table(case: &strutt_model::Case, m: &MarginReport) -> String {
    let v = Var(m.variation_axis);
    let k = v.sym();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case: {}   ζ = {}  {k} = {}   operating range Ω ∈ [{}, {}]{}{}",
        case.name,
        sig4(m.zeta),
        v.val(m.kappa),
        sig4(m.range.omega[0]),
        sig4(m.range.omega[1]),
        m.range.rpm.map_or_else(String::new, |[a, b]| format!(
            " = {}–{} rpm",
            sig4(a),
            sig4(b)
        )),
        m.range.mesh_hz.map_or_else(String::new, |[a, b]| format!(
            " (mesh {}–{} Hz)",
            sig4(a),
            sig4(b)
        ))
    );
    if m.variation_axis == VariationAxis::PeakToPeak {
        let _ = writeln!(
            s,
            "  {k} = (k_max − k_min)/k_m, the peak-to-peak stiffness variation of the whole shape \
             scaled about the mean, k = 1 + s (k̃ − 1); searched up to {} (where the stiffness reaches 0)",
            v.val(m.variation_max)
        );
    }
    let w = &m.worst_margin;
    let _ = writeln!(
        s,
        "worst margin      1 − ρ = {} (ρ = {}) at Ω = {}{}, {} samples + refinement",
        sig4(w.margin),
        sig4(w.spectral_radius),
        sig4(w.omega),
        rpm(case, w.rpm),
        w.samples
    );
    if m.open_tongues.is_empty() {
        let _ = writeln!(
            s,
            "open tongues      none at {k} = {} (searched orders ≤ {}, Ω ∈ [{}, {}])",
            v.val(m.kappa),
            m.search.max_order,
            sig4(m.search.omega[0]),
            sig4(m.search.omega[1])
        );
    }
    for t in &m.open_tongues {
        let _ = writeln!(
            s,
            "open tongue       n = {} ({}): unstable for Ω ∈ [{}, {}]{}, opens at {k} = {}{}",
            t.order,
            crate::common::name_of(&t.kind),
            sig4(t.omega[0]),
            sig4(t.omega[1]),
            t.rpm.map_or_else(String::new, |[a, b]| format!(
                " = {}–{} rpm",
                sig4(a),
                sig4(b)
            )),
            v.val(t.critical_kappa),
            if t.overlaps_range {
                "  ← overlaps the range"
            } else {
                ""
            }
        );
    }
    for (name, side) in [("below", &m.below), ("above", &m.above)] {
        match side {
            Some(d) => {
                let _ = writeln!(
                    s,
                    "unstable {name}    Ω = {}{} (tongue n = {}, {}): distance {} in Ω{}, {} % relative",
                    sig4(d.edge_omega),
                    rpm(case, d.edge_rpm),
                    d.order,
                    crate::common::name_of(&d.kind),
                    sig4(d.absolute),
                    d.absolute_rpm
                        .map_or_else(String::new, |r| format!(" = {} rpm", sig4(r))),
                    sig4(100.0 * d.relative)
                );
            }
            None => {
                let _ = writeln!(s, "unstable {name}    none found");
            }
        }
    }
    let _ = writeln!(
        s,
        "{k} headroom (boundary {k} at each operating speed minus {k} = {}):",
        v.val(m.kappa)
    );
    let step = (m.headroom.len() / 10).max(1);
    for (i, h) in m.headroom.iter().enumerate() {
        if i % step != 0 && i + 1 != m.headroom.len() {
            continue;
        }
        let _ = writeln!(
            s,
            "  Ω = {}{}  boundary {k} {}  headroom {}{}",
            sig4(h.omega),
            rpm(case, h.rpm),
            h.boundary_kappa.map_or_else(
                || format!(
                    "> {} (no tongue up to the searched limit)",
                    v.val(m.variation_max)
                ),
                |x| format!("= {}", v.val(x))
            ),
            if h.lower_bound { "≥ " } else { "" },
            v.val(h.headroom)
        );
    }
    let n = &m.nearest;
    let _ = writeln!(
        s,
        "nearest tongue    n = {} ({}, centre Ω = 2/n = {}{}){}: {}",
        n.order,
        crate::common::name_of(&n.kind),
        sig4(n.centre_omega),
        rpm(case, n.centre_rpm),
        n.critical_kappa.map_or_else(String::new, |x| format!(
            ", opens at {k} = {}{}",
            v.val(x),
            n.tip_omega.map_or_else(String::new, |w| format!(
                " at Ω = {}{}",
                sig4(w),
                rpm(case, n.tip_rpm)
            ))
        )),
        n.reason
    );
    if !m.tongues.is_empty() {
        let _ = writeln!(
            s,
            "tongues in the range (centre 2/n or tip inside): n, type, centre Ω (rpm, Hz), tip Ω (rpm), critical {k}, headroom, ζ*, ζ/ζ*"
        );
        // Tongues that do not open up to the searched limit say nothing each: a run of them
        // is one line (all of them are in the JSON).
        let closed =
            |t: &strutt_report::margin::TongueMargin| t.critical.is_none() && t.tip_omega.is_none();
        let mut i = 0;
        while i < m.tongues.len() {
            let t = &m.tongues[i];
            let mut j = i;
            while j + 1 < m.tongues.len() && closed(&m.tongues[j + 1]) && closed(t) {
                j += 1;
            }
            if j > i + 1 {
                let (a, b) = (&m.tongues[i], &m.tongues[j]);
                let _ = writeln!(
                    s,
                    "  n = {}–{}  none opens up to {k} = {} (the searched limit); centres Ω = {}–{}{}",
                    a.order.min(b.order),
                    a.order.max(b.order),
                    v.val(m.variation_max),
                    sig4(a.centre_omega.min(b.centre_omega)),
                    sig4(a.centre_omega.max(b.centre_omega)),
                    match (a.centre_rpm, b.centre_rpm) {
                        (Some(x), Some(y)) =>
                            format!(" ({}–{} rpm)", sig4(x.min(y)), sig4(x.max(y))),
                        _ => String::new(),
                    }
                );
                i = j + 1;
                continue;
            }
            i += 1;
            let _ = writeln!(
                s,
                "  n = {:<3} {:<7} Ω = {}{}  tip {}{}  critical {}  headroom {}  ζ* {}  ζ/ζ* {}",
                t.order,
                match t.kind {
                    strutt_map::TongueKind::Flip => "μ = −1",
                    strutt_map::TongueKind::Divergence => "μ = +1",
                },
                sig4(t.centre_omega),
                rpm(case, t.centre_rpm),
                opt4(t.tip_omega),
                t.tip_rpm
                    .map_or_else(String::new, |r| format!(" ({} rpm)", sig4(r))),
                t.critical
                    .map_or_else(|| format!("> {}", v.val(m.variation_max)), |x| v.val(x)),
                v.opt(t.headroom),
                opt4(t.zeta_critical),
                opt4(t.zeta_ratio)
            );
        }
    }
    let _ = writeln!(s, "checks");
    for c in &m.checks {
        let headroom = c.name.contains("headroom");
        let fmt = |x: f64| if headroom { v.val(x) } else { sig4(x) };
        let _ = writeln!(
            s,
            "  {:<4} {:<62} {:>12}  (required ≥ {})",
            if c.pass { "ok" } else { "FAIL" },
            c.name,
            c.value.map_or_else(|| "∞ (none)".into(), fmt),
            fmt(c.threshold)
        );
    }
    let _ = writeln!(s, "{}", if m.pass { "PASS" } else { "FAIL" });
    s
}

#[derive(Serialize)]
struct DriveOut<'a> {
    #[serde(flatten)]
    provenance: crate::cmd::drive::DriveProvenance<'a>,
    pass: bool,
    preload: &'a strutt_sim::drive_forced::PreloadCheck,
}

/// The pre-load check of a [drive] case.
fn run_drive(dc: strutt_model::DriveCase, args: &Args) -> Result<u8, CliError> {
    crate::cmd::drive::reject_single_mesh_flags(&args.case)?;
    if args.case.rpm.is_some() || args.case.omega.is_some() || args.case.kappa.is_some() {
        return Err(CliError::Input(
            "`strutt margin` on a [drive] case takes its speeds from [margin] rpm_range; no --rpm/--omega/--kappa".into(),
        ));
    }
    let m = dc.file.margin.clone().unwrap_or_default();
    let factor = m.preload_factor.unwrap_or(1.2);
    let rpms = match (m.rpm_range, dc.model.pinion_speed_rpm) {
        (Some([a, b]), _) => crate::cmd::preload::linspace(a, b, m.preload_points.unwrap_or(200)),
        (None, Some(r)) => vec![r],
        (None, None) => {
            return Err(CliError::Input(
                "missing speeds: give [margin] rpm_range or [drive] pinion_speed_rpm".into(),
            ));
        }
    };
    let opts = strutt_sim::drive_forced::PeriodicOptions::sweep();
    crate::cmd::preload::check_work(&dc.model, &rpms, &opts)?;
    let check = strutt_sim::drive_forced::preload_check(&dc.model, &rpms, factor, &opts)
        .map_err(crate::cmd::response_drive::map_err)?;
    // Pass/fail from the feasible interval at each speed (lower end × factor, upper end /
    // factor); exit 3 where no pre-load works at all (empty interval, or the case above it),
    // at speeds where the linear orbit is stable (elsewhere nothing is claimed: the check
    // fails there, exit 1).
    let no_pre: Vec<String> = check
        .points
        .iter()
        .zip(&check.stability)
        .filter(|(_, st)| !st.unstable())
        .map(|(p, _)| p)
        .filter(|p| !p.sufficient_exists || p.upper.is_some_and(|u| check.case_preload > u))
        .map(|p| sig4(p.rpm))
        .collect();
    let code = if !no_pre.is_empty() {
        3
    } else if check.pass {
        0
    } else {
        1
    };
    if args.json {
        print!(
            "{}",
            to_json(&DriveOut {
                provenance: crate::cmd::drive::DriveProvenance::of(&dc, &dc.model, &args.case),
                pass: check.pass,
                preload: &check,
            })?
        );
        return Ok(code);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case: {}   [drive] pre-load check over {}–{} rpm ({} speeds), factor {}",
        dc.name,
        rpms[0],
        rpms[rpms.len() - 1],
        rpms.len(),
        factor
    );
    let _ = writeln!(
        s,
        "pre-load   case {} N m; largest required {} N m at {} rpm (× {} = {} N m); static limit {} N m",
        check.case_preload,
        sig4(check.max_required),
        sig4(check.max_required_rpm),
        factor,
        sig4(factor * check.max_required),
        sig4(check.static_required)
    );
    if check.pass {
        let _ = writeln!(
            s,
            "  PASS: case pre-load > {factor} × required at every speed (smallest case/required {})",
            sig4(check.min_ratio)
        );
    } else {
        for u in &check.unstable {
            let _ = writeln!(
                s,
                "  FAIL at {}–{} rpm: the linear periodic orbit is UNSTABLE (worst at {} rpm: {}); the drive does not follow it there and no required pre-load is claimed",
                sig4(u.rpm_from),
                sig4(u.rpm_to),
                sig4(u.worst_rpm),
                u.reason
            );
        }
        for f in &check.shortfalls {
            use strutt_sim::drive_forced::FailKind;
            let why = match f.kind {
                FailKind::Short => "short (below factor × the lower end of the feasible interval)",
                FailKind::Excess => "above upper end / factor of the feasible interval",
                FailKind::NoFeasible => "no feasible pre-load",
            };
            let _ = writeln!(
                s,
                "  FAIL at {}–{} rpm: {why}, by up to {} N m (at {} rpm){}",
                sig4(f.rpm_from),
                sig4(f.rpm_to),
                sig4(f.worst_shortfall),
                sig4(f.worst_rpm),
                if f.no_feasible > 0 {
                    format!("; {} speeds with no feasible pre-load", f.no_feasible)
                } else {
                    String::new()
                }
            );
        }
    }
    let _ = writeln!(s, "contact state: {}", dc.statics.describe());
    if !no_pre.is_empty() {
        let n = no_pre.len();
        let mut l = no_pre;
        l.truncate(8);
        eprintln!(
            "error: no pre-load keeps both meshes closed (or the case's is above the feasible interval) at {n} speed(s): {} rpm",
            l.join(", ")
        );
    }
    let _ = writeln!(s, "verdict: {}", if check.pass { "PASS" } else { "FAIL" });
    print!("{s}");
    Ok(code)
}
