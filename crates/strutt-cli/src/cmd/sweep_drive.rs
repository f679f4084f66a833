//! `strutt sweep` on a [drive] case: the nonlinear drive with one-sided contact at both
//! meshes (issue 12) — its branch of periodic orbits continued over speed (shooting with the
//! piecewise-linearisation monodromy, folds, stability) and the up/down RK4 sweeps as the
//! independent cross-check (their jumps must lie within one speed step of a fold).
use crate::cmd::drive::DriveProvenance;
use crate::common::drive_err as map_err;
use crate::common::{CliError, to_json, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use strutt_model::DriveCase;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};
use strutt_sim::drive_contact::{Direction, SweepOptions, SweepPoint, sweep};
use strutt_sim::drive_shoot::{BranchOptions, DriveBranch, OrbitStability, continue_over_speed};

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: DriveProvenance<'a>,
    options: &'a SweepOptions,
    /// The continued branch (from the bottom of the window; a second piece from the top
    /// when the first does not reach the top).
    branches: &'a [DriveBranch],
    /// Folds of the branch (rpm), ascending.
    fold_rpm: Vec<f64>,
    /// Cross-check of the sweep jumps against the folds.
    jump_check: &'a [JumpCheck],
    up: &'a [SweepPoint],
    down: &'a [SweepPoint],
}

/// A jump of the RK4 sweeps (an edge of the speed range where the up and down sweeps settle
/// on different orbits) and the nearest fold of the continued branch.
#[derive(Serialize, Clone)]
pub struct JumpCheck {
    /// Speed interval of the jump (two neighbouring sweep speeds), rpm.
    pub between_rpm: [f64; 2],
    /// Nearest fold (rpm).
    pub nearest_fold_rpm: f64,
    /// Distance of that fold to the interval (rpm; 0 inside).
    pub distance_rpm: f64,
    /// Whether the edge was checked: a fold within one step, or both sweeps settled
    /// (Poincaré spread ≤ 1e-4) at both speeds of the interval (an unsettled sweep cannot
    /// locate a jump, so a fold farther away is then not a failure).
    pub checked: bool,
    /// Pass: not checked, or distance ≤ one sweep step.
    pub pass: bool,
}

/// Settled sweep point (period-1 orbit reached).
const SETTLED: f64 = 1e-4;

/// The hysteresis edges of an up/down sweep pair: where |lost_up − lost_down| > 0.01 at a
/// mesh starts or stops, as intervals of neighbouring speeds, and whether both sweeps are
/// settled at both speeds.
fn hysteresis_edges(up: &[SweepPoint], down: &[SweepPoint]) -> Vec<([f64; 2], bool)> {
    let differ: Vec<bool> = up
        .iter()
        .zip(down)
        .map(|(u, d)| (0..2).any(|c| (u.lost_fraction[c] - d.lost_fraction[c]).abs() > 0.01))
        .collect();
    let settled = |k: usize| up[k].poincare_spread <= SETTLED && down[k].poincare_spread <= SETTLED;
    let mut out = Vec::new();
    for k in 1..differ.len() {
        if differ[k] != differ[k - 1] {
            out.push(([up[k - 1].rpm, up[k].rpm], settled(k - 1) && settled(k)));
        }
    }
    out
}

/// Run on a drive case.
#[allow(clippy::too_many_arguments)]
pub fn run(
    dc: DriveCase,
    case_path: PathBuf,
    rpm: (f64, f64, usize),
    transient: Option<usize>,
    record: Option<usize>,
    out: Option<PathBuf>,
    json: bool,
    no_plots: bool,
) -> Result<u8, CliError> {
    if let Some(o) = &out {
        crate::common::check_out_dir(o, "--out")?;
    }
    let (a, b, n) = rpm;
    if !(a.is_finite() && b.is_finite() && a > 0.0 && b >= a && (1..=100_000).contains(&n)) {
        return Err(CliError::Input(format!(
            "invalid `--rpm-min` = {a} / `--rpm-max` = {b} / `--points` = {n}: need 0 < rpm-min ≤ rpm-max, points in [1, 100000]"
        )));
    }
    let mut opts = SweepOptions::default();
    if let Some(t) = transient {
        opts.transient_periods = t;
    }
    if let Some(r) = record {
        opts.record_periods = r;
    }
    if !(1..=100_000).contains(&opts.record_periods) || opts.transient_periods > 1_000_000 {
        return Err(CliError::Input(
            "invalid `--record-periods` (1..=100000) or `--transient-periods` (≤ 1000000)".into(),
        ));
    }
    crate::cmd::drive::check_speeds(&dc.model, "--rpm-min", &[a])?;
    crate::cmd::drive::check_speeds(&dc.model, "--rpm-max", &[b])?;
    let rpms = crate::cmd::preload::linspace(a, b, n);
    // Work estimate before starting: RK4 steps of both sweeps.
    let lin = strutt_sim::drive_forced::DriveLinear::new(&dc.model, 1.0).map_err(map_err)?;
    let wmax = lin.omega_max();
    let steps: f64 = 2.0
        * rpms
            .iter()
            .map(|r| {
                let t = 60.0 / (dc.model.pinion_teeth as f64 * r);
                let (a, b) = opts.periods_at(t);
                (wmax * t / opts.wh).max(64.0) * (a + b) as f64
            })
            .sum::<f64>();
    if steps > 5e9 {
        return Err(CliError::Input(format!(
            "sweep too large: ≈ {steps:.3e} RK4 steps (limit 5e9); fewer points, periods, or a higher --rpm-min"
        )));
    }
    let bopts = BranchOptions::with_points(n.max(10));
    let ((up, down), first) = rayon::join(
        || {
            rayon::join(
                || sweep(&dc.model, &rpms, Direction::Up, &opts),
                || sweep(&dc.model, &rpms, Direction::Down, &opts),
            )
        },
        || (a < b).then(|| continue_over_speed(&dc.model, a, b, false, &bopts)),
    );
    let (up, down) = (up.map_err(map_err)?, down.map_err(map_err)?);
    let mut branches = Vec::new();
    if let Some(f) = first {
        let f = f.map_err(map_err)?;
        let reached_top = f
            .points
            .last()
            .is_some_and(|p| (p.rpm - b).abs() <= 1e-9 * b);
        // The second piece, from the top, covers what the first left: down to a little
        // below the highest speed the first reached (5 % of the window of overlap), not the
        // whole window again (that retraced the first piece's branch point by point).
        let reached = f.points.iter().map(|p| p.rpm).fold(a, f64::max);
        branches.push(f);
        if !reached_top {
            let lo2 = (reached - 0.05 * (b - a)).max(a);
            branches.push(continue_over_speed(&dc.model, lo2, b, true, &bopts).map_err(map_err)?);
        }
    }
    let mut fold_rpm: Vec<f64> = branches
        .iter()
        .flat_map(|br| br.folds.iter().map(|f| f.rpm))
        .collect();
    fold_rpm.sort_by(|x, y| x.total_cmp(y));
    let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 0.0 };
    let jump_check: Vec<JumpCheck> = hysteresis_edges(&up, &down)
        .into_iter()
        .map(|(iv, checked)| {
            let (mut best, mut dist) = (f64::NAN, f64::INFINITY);
            for &f in &fold_rpm {
                let d = (iv[0] - f).max(f - iv[1]).max(0.0);
                if d < dist {
                    (best, dist) = (f, d);
                }
            }
            JumpCheck {
                between_rpm: iv,
                nearest_fold_rpm: if best.is_finite() { best } else { 0.0 },
                distance_rpm: if dist.is_finite() { dist } else { f64::MAX },
                // A fold within one step agrees whether or not the sweeps settled; beyond it
                // only settled sweeps can fail the check.
                checked: checked || dist <= step * (1.0 + 1e-9),
                pass: !checked || dist <= step * (1.0 + 1e-9),
            }
        })
        .collect();
    let ca = crate::common::CaseArgs::file_only(case_path);
    let doc = Output {
        provenance: DriveProvenance::of(&dc, &dc.model, &ca),
        options: &opts,
        branches: &branches,
        fold_rpm: fold_rpm.clone(),
        jump_check: &jump_check,
        up: &up,
        down: &down,
    };
    let text = to_json(&doc)?;
    let out = out.unwrap_or_else(|| crate::common::default_out_named(&dc.name, "sweep"));
    let mut csv = String::from(
        "direction,rpm,F_A_min_N,F_A_max_N,F_B_min_N,F_B_max_N,lost_A,lost_B,impacts_A_per_period,impacts_B_per_period,position_error_ptp_arcsec,poincare_spread\n",
    );
    for (d, pts) in [("up", &up), ("down", &down)] {
        for p in pts.iter() {
            let _ = writeln!(
                csv,
                "{d},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.6e},{:.6e},{:.6e},{:.6e},{:.10e},{:.3e}",
                p.rpm,
                p.force[0][0],
                p.force[0][1],
                p.force[1][0],
                p.force[1][1],
                p.lost_fraction[0],
                p.lost_fraction[1],
                p.impacts_per_period[0],
                p.impacts_per_period[1],
                p.position_error_ptp_arcsec,
                p.poincare_spread
            );
        }
    }
    let mut bcsv = String::from(
        "piece,rpm,stability,spectral_radius,F_A_min_N,F_B_min_N,F_A_max_N,F_B_max_N,lost_A,lost_B,impacts_A,impacts_B,position_error_ptp_arcsec\n",
    );
    for (i, br) in branches.iter().enumerate() {
        for p in &br.points {
            let _ = writeln!(
                bcsv,
                "{i},{:.10e},{},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.6e},{:.6e},{},{},{:.10e}",
                p.rpm,
                stability_name(p.stability),
                p.spectral_radius,
                p.force_min[0],
                p.force_min[1],
                p.force_max[0],
                p.force_max[1],
                p.lost_fraction[0],
                p.lost_fraction[1],
                p.impacts[0],
                p.impacts[1],
                p.position_error_ptp_arcsec
            );
        }
    }
    let chart = (!no_plots).then(|| {
        let ser = |name: &str, pts: &[SweepPoint], c: usize, style, color| Series {
            name: name.into(),
            points: pts.iter().map(|p| (p.rpm, p.force[c][0])).collect(),
            style,
            color: Some(color),
        };
        let mut series = Vec::new();
        for (c, name) in [(0usize, "A"), (1, "B")] {
            for (stable, style) in [(true, LineStyle::Solid), (false, LineStyle::Dashed)] {
                let mut pts = Vec::new();
                for br in &branches {
                    let ps = &br.points;
                    for (k, p) in ps.iter().enumerate() {
                        // A point is drawn on its own kind's line and joins the neighbours
                        // of the other kind, so the two lines meet where stability changes.
                        let own = p.is_stable() == stable;
                        let next_own = ps.get(k + 1).is_some_and(|q| q.is_stable() == stable);
                        let prev_own = k > 0 && ps[k - 1].is_stable() == stable;
                        if own || next_own || prev_own {
                            pts.push((p.rpm, p.force_min[c]));
                        } else {
                            pts.push((f64::NAN, f64::NAN));
                        }
                    }
                    pts.push((f64::NAN, f64::NAN));
                }
                series.push(Series {
                    name: format!(
                        "min F_{name}, continued, {}",
                        if stable { "stable" } else { "unstable" }
                    ),
                    points: pts,
                    style,
                    color: Some(c),
                });
            }
        }
        series.push(ser("min F_A, RK4 sweep up", &up, 0, LineStyle::Points(2.0), 2));
        series.push(ser("min F_A, RK4 sweep down", &down, 0, LineStyle::Points(1.2), 3));
        series.push(ser("min F_B, RK4 sweep up", &up, 1, LineStyle::Points(2.0), 4));
        series.push(ser("min F_B, RK4 sweep down", &down, 1, LineStyle::Points(1.2), 6));
        Chart::Line(LineChart {
            title: format!(
                "{} — nonlinear drive: continued orbits (solid stable, dashed unstable) and RK4 sweeps",
                dc.name
            ),
            x_label: "pinion speed (rpm)".into(),
            y_label: "min mesh force over the period (N)".into(),
            series: {
                series.push(Series {
                    name: "zero force".into(),
                    points: vec![(a, 0.0), (b, 0.0)],
                    style: LineStyle::Dotted,
                    color: Some(5),
                });
                series
            },
            legend: LegendPosition::Auto,
            ..Default::default()
        })
    });
    write_atomic(&out.join("sweep_drive.json"), text.as_bytes())?;
    write_atomic(&out.join("sweep_drive.csv"), csv.as_bytes())?;
    write_atomic(&out.join("branch_drive.csv"), bcsv.as_bytes())?;
    if let Some(c) = &chart {
        let (w, h) = c.default_size();
        strutt_plot::save(c, &out.join("sweep_drive"), w, h)
            .map_err(|e| CliError::Io(format!("chart: {e}")))?;
    }
    let check_ok = jump_check.iter().all(|j| j.pass);
    let code = if check_ok { 0 } else { 3 };
    if json {
        print!("{text}");
        return Ok(code);
    }
    let lost: Vec<f64> = up
        .iter()
        .chain(down.iter())
        .filter(|p| p.lost_fraction.iter().any(|&f| f > 0.0))
        .map(|p| p.rpm)
        .collect();
    println!(
        "case: {}   nonlinear up/down sweeps, {} speeds {:.3}–{:.3} rpm (per speed {} s transient, at most {} mesh periods, then up to {} s more until settled to {:.0e}; {} s recorded, at most {} periods)",
        dc.name,
        n,
        a,
        b,
        opts.transient_time,
        opts.transient_periods,
        opts.settle_time,
        opts.settle_tolerance,
        opts.record_time,
        opts.record_periods
    );
    if lost.is_empty() {
        println!("  both meshes keep working-flank contact at every speed, both directions");
    } else {
        let lo = lost.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = lost.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        println!(
            "  contact is lost at {} speed points (up + down) between {lo:.3} and {hi:.3} rpm",
            lost.len()
        );
    }
    let hyst = up
        .iter()
        .zip(&down)
        .map(|(u, d)| (u.force[1][0] - d.force[1][0]).abs())
        .fold(0.0, f64::max);
    println!(
        "  largest up/down difference of min F_B: {hyst:.4} N (hysteresis / coexisting orbits)"
    );
    print_branches(&branches);
    if fold_rpm.is_empty() {
        println!("  folds: none");
    } else {
        let f: Vec<String> = fold_rpm.iter().map(|r| format!("{r:.3}")).collect();
        println!("  folds (rpm): {}", f.join(", "));
    }
    for j in &jump_check {
        if !j.checked {
            println!(
                "  check: up/down sweeps part between {:.3} and {:.3} rpm, a sweep not settled there (Poincaré spread > {SETTLED:.0e}): not checked",
                j.between_rpm[0], j.between_rpm[1]
            );
            continue;
        }
        println!(
            "  check: RK4 sweeps jump between {:.3} and {:.3} rpm; nearest fold {:.3} rpm, {:.3} rpm away (allowed: one step, {step:.3} rpm): {}",
            j.between_rpm[0],
            j.between_rpm[1],
            j.nearest_fold_rpm,
            j.distance_rpm,
            if j.pass { "pass" } else { "FAIL" }
        );
    }
    println!("wrote {}", out.display());
    if !check_ok {
        eprintln!(
            "error: check failed: a jump of the RK4 sweeps has no fold of the continued branch within one speed step"
        );
    }
    Ok(code)
}

fn stability_name(s: OrbitStability) -> &'static str {
    match s {
        OrbitStability::Stable => "stable",
        OrbitStability::Flip => "unstable_flip",
        OrbitStability::Fold => "unstable_fold",
        OrbitStability::NeimarkSacker => "unstable_neimark_sacker",
        OrbitStability::Marginal => "marginal",
    }
}

/// Summary of the continued branch: runs of equal stability and contact state.
fn print_branches(branches: &[DriveBranch]) {
    for (i, br) in branches.iter().enumerate() {
        println!(
            "  continued branch{} from {} rpm: {} points, {} ({} Newton iterations, section moved {} times, {} RK4 steps per period over {} bands)",
            if branches.len() > 1 {
                format!(" piece {}", i + 1)
            } else {
                String::new()
            },
            if br.from_top {
                br.rpm_window[1]
            } else {
                br.rpm_window[0]
            },
            br.points.len(),
            br.outcome
                .describe(|r| format!("{} rpm", strutt_model::view::sig4(r))),
            br.newton_iterations,
            br.reseats,
            format_steps(&br.band_steps),
            br.band_steps.len()
        );
        // Runs of (stability, contact state).
        let key = |p: &strutt_sim::drive_shoot::DriveOrbit| {
            (
                p.stability,
                p.lost_fraction[0] > 0.0,
                p.lost_fraction[1] > 0.0,
                p.impacts[0] + p.impacts[1] > 0,
            )
        };
        let mut k = 0;
        let ps = &br.points;
        while k < ps.len() {
            let mut j = k;
            while j + 1 < ps.len() && key(&ps[j + 1]) == key(&ps[k]) {
                j += 1;
            }
            let (st, la, lb, imp) = key(&ps[k]);
            let lost = |c: usize| {
                ps[k..=j]
                    .iter()
                    .map(|p| p.lost_fraction[c])
                    .fold(0.0, f64::max)
            };
            let mut contact = Vec::new();
            if la {
                contact.push(format!(
                    "A loses contact (≤ {:.1}% of the period)",
                    100.0 * lost(0)
                ));
            }
            if lb {
                contact.push(format!(
                    "B loses contact (≤ {:.1}% of the period)",
                    100.0 * lost(1)
                ));
            }
            if imp {
                let mi = ps[k..=j]
                    .iter()
                    .map(|p| p.impacts[0] + p.impacts[1])
                    .max()
                    .unwrap_or(0);
                contact.push(format!("back-flank impacts (≤ {mi} per period)"));
            }
            if contact.is_empty() {
                contact.push("both meshes closed".into());
            }
            let rho = ps[k..=j]
                .iter()
                .map(|p| p.spectral_radius)
                .fold(0.0, f64::max);
            println!(
                "    {:9.3} → {:9.3} rpm  {:<24} max ρ {:.4}  {}",
                ps[k].rpm,
                ps[j].rpm,
                stability_name(st),
                rho,
                contact.join(", ")
            );
            k = j + 1;
        }
    }
}

fn format_steps(s: &[usize]) -> String {
    match (s.first(), s.last()) {
        (Some(a), Some(b)) if a != b => format!("{b}–{a}"),
        (Some(a), _) => format!("{a}"),
        _ => "0".into(),
    }
}
