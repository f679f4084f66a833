//! The report text and the findings, written from [`Results`] only (every number printed
//! here is a field of `results.json`).

use super::results::*;
use crate::doc::Doc;
use strutt_map::TongueKind;
use strutt_plot::Chart;

/// A number with 4 significant digits (scientific outside [1e-3, 1e5)).
pub fn g(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "n/a".into()
        } else {
            format!("{x}")
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = 3 - a.log10().floor() as i32;
        format!("{:.*}", digits.max(0) as usize, x)
    } else {
        format!("{x:.3e}")
    }
}

/// The case's physical scales (gear data and a length scale), if any.
fn scales(r: &Results) -> Option<strutt_model::Scales> {
    strutt_model::Scales::new(r.conversion.as_ref(), &r.params)
}

/// " (X µm)" for a displacement x in units of l_c, when the case has a length scale.
fn um_text(r: &Results, x: f64) -> String {
    scales(r).map_or_else(String::new, |sc| format!(" ({} µm)", g(sc.micrometres(x))))
}

/// An amplitude (units of l_c) with its µm when the case has a length scale.
fn amp(r: &Results, x: f64) -> String {
    format!("{}{}", g(x), um_text(r, x))
}

/// " (X ms)" for a non-dimensional time, when the case has gear data.
fn ms_text(r: &Results, tau: Option<f64>) -> String {
    match (scales(r), tau) {
        (Some(sc), Some(t)) => format!(" ({} ms)", g(1e3 * t / sc.omega_n)),
        _ => String::new(),
    }
}

/// ", i.e. X ms" for a non-dimensional time (inside a parenthesis), with gear data.
fn ms_ie(r: &Results, tau: f64) -> String {
    scales(r).map_or_else(String::new, |sc| {
        format!(", i.e. {} ms", g(1e3 * tau / sc.omega_n))
    })
}

/// ", i.e. X µm" for a displacement (inside a parenthesis), with a length scale.
fn um_ie(r: &Results, x: f64) -> String {
    scales(r).map_or_else(String::new, |sc| {
        format!(", i.e. {} µm", g(sc.micrometres(x)))
    })
}

/// Whether the stiffness study's axis is κ of the cosine (else Δk_pp in %).
fn kappa_cosine(r: &Results) -> bool {
    strutt_map::spec::kappa_is_cosine(&r.params.stiffness)
}

/// The name of the stiffness study's axis: κ (cosine) or Δk_pp (any other shape).
fn var_sym(r: &Results) -> &'static str {
    if kappa_cosine(r) { "κ" } else { "Δk_pp" }
}

/// A value on the stiffness study's axis: κ as a number, Δk_pp in %.
fn var_val(r: &Results, k: f64) -> String {
    if kappa_cosine(r) { g(k) } else { pct(k) }
}

/// "κ = 0.4000" or "Δk_pp = 40.00 %".
fn var(r: &Results, k: f64) -> String {
    format!("{} = {}", var_sym(r), var_val(r, k))
}

/// Forces in N and K_v of a physical point, for text: "mesh force 3120–7088 N, K_v = 1.406".
fn force_text(ph: &SteadyPhysical) -> String {
    format!(
        "mesh force {}–{} N (mean {} N){}",
        g(ph.point.force_min_n),
        g(ph.point.force_max_n),
        g(ph.point.force_mean_n),
        ph.point
            .dynamic_factor
            .map_or_else(String::new, |k| format!(", K_v = {}", g(k)))
    )
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "not settled".into(), g)
}

fn pct(x: f64) -> String {
    format!("{} %", g(100.0 * x))
}

fn kind_text(k: TongueKind) -> &'static str {
    match k {
        TongueKind::Flip => "flip (μ = −1, period-2T response)",
        TongueKind::Divergence => "divergence (μ = +1, period-T response)",
    }
}

/// The report's summary: verdict, resonances in the range, failed checks, what is missing.
/// Everything is computed from the results (nothing is written for a particular case).
pub fn summary(r: &Results) -> Vec<String> {
    let p = &r.params;
    let f = &r.stability.floquet;
    let mut v = vec![format!(
        "Operating point Ω = {}{}: {} (ρ = {}, margin 1 − ρ = {}).",
        g(p.omega),
        rpm_text(r, p.omega),
        match f.verdict {
            strutt_floquet::Verdict::Stable => "stable",
            _ => "NOT stable",
        },
        g(f.spectral_radius),
        g(f.margin)
    )];
    if let Some(c) = &r.campbell {
        let forced = c.excited_forced();
        if forced.is_empty() {
            v.push(
                "No excited mesh order meets the natural frequency inside the speed range.".into(),
            );
        } else {
            v.push(format!(
                "Forced resonances inside {}–{} rpm (mesh order j meets f_n = {} Hz){}: {}{}.",
                g(c.campbell.rpm[0]),
                g(c.campbell.rpm[1]),
                g(c.campbell.modes[0].hz),
                if forced.len() > MAX_FORCED_IN_TEXT {
                    format!(
                        ", the {MAX_FORCED_IN_TEXT} most excited of {}",
                        forced.len()
                    )
                } else {
                    String::new()
                },
                forced
                    .iter()
                    .take(MAX_FORCED_IN_TEXT)
                    .map(|x| format!("j = {} at {} rpm", x.order, g(x.rpm)))
                    .collect::<Vec<_>>()
                    .join(", "),
                if forced.len() > MAX_FORCED_IN_TEXT {
                    format!(
                        " (ranked by F̄ κ_j + η_j; the other {} in section 9 and results.json)",
                        forced.len() - MAX_FORCED_IN_TEXT
                    )
                } else {
                    String::new()
                }
            ));
        }
        let par = c
            .campbell
            .crossings
            .iter()
            .filter(|x| x.kind == strutt_model::campbell::CrossingKind::Parametric)
            .count();
        if par > 0 {
            v.push(format!(
                "{par} parametric-resonance centres Ω = 2/n lie inside the range (section 9)."
            ));
        }
    }
    if let Some(m) = &r.steady_state.range_max {
        v.push(format!(
            "Largest steady amplitude over the range {} (units of l_c{}) at Ω = {}{}{}.",
            g(m.amplitude),
            m.physical.as_ref().map_or(String::new(), |ph| format!(
                ", {} µm",
                g(ph.point.dte_amplitude_um)
            )),
            g(m.omega),
            rpm_text(r, m.omega),
            m.physical
                .as_ref()
                .map_or(String::new(), |ph| format!(": {}", force_text(ph)))
        ));
    }
    match r.crosscheck.pass {
        Some(true) => v.push("Cross-check: every row passes (section 8).".into()),
        Some(false) => {
            let failed: Vec<String> = r
                .crosscheck
                .rows
                .iter()
                .filter(|row| row.last().is_some_and(|c| c == "FAIL"))
                .map(|row| row[0].clone())
                .collect();
            v.push(format!(
                "CROSS-CHECK FAILED: {} of {} rows fail ({}); the numbers of this report are not confirmed by the independent solvers (section 8).",
                failed.len(),
                r.crosscheck.rows.len(),
                failed.join("; ")
            ));
        }
        None => v.push(format!(
            "Cross-check not run: {}.",
            r.crosscheck.skipped.clone().unwrap_or_default()
        )),
    }
    if let Some(m) = &r.margin {
        v.push(format!(
            "Margin check over the range: {}.",
            if m.pass { "PASS" } else { "FAIL" }
        ));
    }
    if !r.steady_state.range_failures.is_empty() {
        v.push(format!(
            "{} of {} points of the operating-range curve could not be computed (listed in section 5).",
            r.steady_state.range_failures.len(),
            r.steady_state.range_curve.len()
        ));
    }
    if !r.missing.is_empty() {
        v.push(format!(
            "{} item(s) not included (end of section 10).",
            r.missing.len()
        ));
    }
    v
}

fn verdict_text(v: strutt_floquet::Verdict) -> &'static str {
    match v {
        strutt_floquet::Verdict::Stable => "stable",
        _ => "not stable",
    }
}

/// A Floquet verdict as the rest of the tool words it: "stable", "unstable (flip, μ = −1)", …
pub fn floquet_verdict_text(
    v: strutt_floquet::Verdict,
    i: Option<strutt_floquet::Instability>,
) -> &'static str {
    use strutt_floquet::{Instability as I, Verdict as V};
    match (v, i) {
        (V::Stable, _) => "stable",
        (V::Marginal, _) => "marginal (ρ within its error estimate of 1)",
        (V::Unstable, Some(I::Flip)) => "unstable (flip, μ = −1)",
        (V::Unstable, Some(I::Divergence)) => "unstable (divergence, μ = +1)",
        (V::Unstable, Some(I::ComplexPair)) => "unstable (complex pair, |μ| > 1)",
        (V::Unstable, None) => "unstable",
    }
}

/// ", X rpm" (inside a parenthesis) when the case has gear data.
fn rpm_inner(r: &Results, omega: f64) -> String {
    match &r.conversion {
        Some(c) => format!(", {} rpm", g(c.rpm_from_omega(omega))),
        None => String::new(),
    }
}

fn rpm_text(r: &Results, omega: f64) -> String {
    match &r.conversion {
        Some(c) => format!(" ({} rpm)", g(c.rpm_from_omega(omega))),
        None => String::new(),
    }
}

/// Relative amplitude change over the study curves: for each Ω where both curves are
/// finite and stable, 1 − A_last / A_first.
fn reductions(first: &StudyCurve, last: &StudyCurve) -> Vec<(f64, f64)> {
    first
        .points
        .iter()
        .zip(&last.points)
        .filter(|(a, b)| a.stable && b.stable && a.amplitude.is_finite() && b.amplitude.is_finite())
        .map(|(a, b)| (a.omega, 1.0 - b.amplitude / a.amplitude))
        .collect()
}

/// The findings of the report, in order: each reads the case's own results and returns
/// `None` where it does not apply (no study, no gear data, no backlash comparison, ...).
const FINDINGS: &[fn(&Results) -> Option<Finding>] = &[
    settling_finding,
    largest_kappa_finding,
    damping_amplitude_finding,
    kappa_amplitude_finding,
    resonances_finding,
    operating_point_finding,
    ste_n_squared_finding,
    margin_finding,
    backlash_finding,
];

/// The findings for `r`.
pub fn findings(r: &Results) -> Vec<Finding> {
    FINDINGS.iter().filter_map(|f| f(r)).collect()
}

/// (i) Settling within about 100 time units (the article's claim), at the case's ζ,
/// from the case's own RK4 run.
fn settling_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    let st = &r.studies;
    let tr = &r.time_response;
    let t = tr.settling_time;
    let mut ev = vec![format!(
        "RK4 at the case's ζ = {}, Ω = {}{}: settling time τ_s = {}{} with the {} band ({}).",
        g(p.zeta),
        g(p.omega),
        rpm_text(r, p.omega),
        opt(t),
        ms_text(r, t),
        pct(tr.settle_fraction),
        tr.settle_definition
    )];
    ev.push(format!(
        "The same history with other bands: {}.",
        tr.settling_bands
            .iter()
            .map(|b| format!(
                "{} band → τ_s = {}{}",
                pct(b.fraction),
                opt(b.time),
                ms_text(r, b.time)
            ))
            .collect::<Vec<_>>()
            .join("; ")
    ));
    if let Some(e) = tr.envelope_estimate {
        ev.push(format!(
            "The free vibration decays like e^(−ζτ) (time constant 1/ζ = {}{}); starting at rest its amplitude is the deviation from the periodic orbit, so the envelope reaches the band at τ ≈ ln(A₀/band)/ζ = {}{} — the settling time is set by ζ and by how far the start is from the steady orbit (here the static deflection F̄ = {}{}), not by ζ alone.",
            g(1.0 / p.zeta.max(f64::MIN_POSITIVE)),
            ms_ie(r, 1.0 / p.zeta.max(f64::MIN_POSITIVE)),
            g(e),
            ms_text(r, Some(e)),
            g(p.fbar),
            um_ie(r, p.fbar)
        ));
    }
    if let Some(lo) = st
        .zeta
        .iter()
        .filter(|x| x.value < p.zeta)
        .min_by(|a, b| a.value.total_cmp(&b.value))
    {
        ev.push(format!(
            "For contrast, the study's smallest damping ζ = {} settles at τ_s = {}{}.",
            g(lo.value),
            opt(lo.settling_time),
            ms_text(r, lo.settling_time)
        ));
    }
    let assessment = match t {
        Some(t) if t <= 100.0 => Assessment::Holds,
        Some(t) if t <= 150.0 => Assessment::Qualified,
        _ => Assessment::DoesNotHold,
    };
    Some(Finding {
        id: "settling-100".into(),
        claim: format!(
            "The transient settles within about 100 non-dimensional time units at ζ = {}.",
            g(p.zeta)
        ),
        assessment,
        evidence: ev,
    })
}

/// (ii) The largest κ of the study is potentially unstable (the article: κ = 0.4).
fn largest_kappa_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    let st = &r.studies;
    if let Some(row) = st.kappa.iter().max_by(|a, b| a.value.total_cmp(&b.value)) {
        let kv = row.value;
        let open = &r.maps.open_at_study_kappa;
        let mut ev = vec![format!(
            "At the operating point Ω = {}{} with {}: ρ = {}, margin 1 − ρ = {}, verdict {}{}.",
            g(p.omega),
            rpm_text(r, p.omega),
            var(r, kv),
            g(row.spectral_radius),
            g(row.margin),
            verdict_text(row.verdict),
            if row.margin > 0.5 {
                format!(
                    " — far from unstable (ρ ≈ e^(−ζT) with T = 2π/Ω = {})",
                    g(r.drive.period)
                )
            } else if row.margin <= 0.0 {
                " — unstable at the operating point itself".to_string()
            } else {
                " — stable, but with a small margin".to_string()
            }
        )];
        let same: Vec<f64> = st.kappa.iter().map(|x| x.spectral_radius).collect();
        if same
            .windows(2)
            .all(|w| (w[0] - w[1]).abs() <= 1e-9 * w[0].abs())
        {
            ev.push(format!(
                "ρ is the same ({}) for every {} of the study: at this Ω the multipliers are a complex pair with |μ| = e^(−ζT) exactly, whatever {} — stiffness variation cannot destabilise the drive here.",
                g(same[0]),
                var_sym(r),
                var_sym(r)
            ));
        }
        if r.maps.study_kappa <= kv {
            if open.is_empty() {
                ev.push(format!(
                    "No tongue is open at {} and ζ = {} in the searched Ω range.",
                    var(r, kv),
                    g(p.zeta)
                ));
            }
            for t in open {
                ev.push(format!(
                    "Tongue n = {} ({}) is open at {}: unstable for Ω ∈ [{}, {}]{}; it opens at {}.",
                    t.order,
                    kind_text(t.kind),
                    var(r, kv),
                    g(t.omega[0]),
                    g(t.omega[1]),
                    match &r.conversion {
                        Some(c) => format!(
                            " (pinion {}–{} rpm)",
                            g(c.rpm_from_omega(t.omega[0])),
                            g(c.rpm_from_omega(t.omega[1]))
                        ),
                        None => String::new(),
                    },
                    var(r, t.critical_kappa)
                ));
            }
        }
        return Some(Finding {
            id: "kappa-max-unstable".into(),
            claim: format!(
                "{} (the study's largest) is \"potentially unstable\" (parametric resonance near certain Ω).",
                var(r, kv)
            ),
            assessment: if row.margin <= 0.0 {
                Assessment::Holds
            } else if open.is_empty() {
                Assessment::DoesNotHold
            } else {
                Assessment::Qualified
            },
            evidence: ev,
        });
    }
    None
}

/// (iii) Higher damping slightly reduces the steady amplitude.
fn damping_amplitude_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    let st = &r.studies;
    if st.zeta.len() >= 2 {
        let (a, b) = (&st.zeta[0], &st.zeta[st.zeta.len() - 1]);
        let red_op = 1.0 - b.steady_amplitude / a.steady_amplitude;
        let mut ev = vec![format!(
            "At Ω = {} (RK4{}): amplitude {} at ζ = {} and {} at ζ = {}: a reduction of {}{}.",
            g(p.omega),
            rpm_inner(r, p.omega),
            amp(r, a.steady_amplitude),
            g(a.value),
            amp(r, b.steady_amplitude),
            g(b.value),
            pct(red_op),
            if p.omega < 0.3 && r.campbell.is_none() {
                " — the drive runs far below resonance, where damping hardly matters"
            } else {
                ""
            }
        )];
        let mut assessment = if red_op > 0.0 && red_op < 0.1 {
            Assessment::Qualified
        } else if red_op >= 0.1 {
            Assessment::Holds
        } else {
            Assessment::DoesNotHold
        };
        if st.zeta_curves.len() >= 2 {
            let red = reductions(
                &st.zeta_curves[0],
                &st.zeta_curves[st.zeta_curves.len() - 1],
            );
            if let Some(&(wm, rm)) = red.iter().max_by(|x, y| x.1.total_cmp(&y.1)) {
                let n = red.len() as f64;
                let big = red.iter().filter(|x| x.1 > 0.1).count() as f64 / n;
                let small = red.iter().filter(|x| x.1.abs() < 0.01).count() as f64 / n;
                let up = red.iter().filter(|x| x.1 < -1e-9).count();
                ev.push(format!(
                    "Over the Ω sweep ({} to {}, harmonic balance): the reduction from ζ = {} to ζ = {} is largest, {}, at Ω = {}{}; it exceeds 10 % on {} of the sweep (near the resonances Ω ≈ 1, 1/2, … and the tongue Ω ≈ 2) and is below 1 % on {}; at {} sweep points the amplitude grows with ζ.",
                    g(red[0].0),
                    g(red[red.len() - 1].0),
                    g(st.zeta_curves[0].value),
                    g(st.zeta_curves[st.zeta_curves.len() - 1].value),
                    pct(rm),
                    g(wm),
                    rpm_text(r, wm),
                    pct(big),
                    pct(small),
                    up
                ));
                if red_op.abs() < 0.01 {
                    assessment = Assessment::Qualified;
                }
            }
        }
        return Some(Finding {
            id: "damping-amplitude".into(),
            claim: "Higher damping slightly reduces the steady-state amplitude.".into(),
            assessment,
            evidence: ev,
        });
    }
    None
}

/// (iv) Lower κ reduces the steady amplitude.
fn kappa_amplitude_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    let st = &r.studies;
    if st.kappa.len() >= 2 {
        let (a, b) = (&st.kappa[0], &st.kappa[st.kappa.len() - 1]);
        let mut ev = vec![format!(
            "At Ω = {} (RK4{}): amplitude {} at {} and {} at {} (×{}). Far below resonance (Ω ≪ 1) the response is quasi-static, x ≈ F̄/k(τ): its half range |F̄| (1/k_min − 1/k_max)/2 = {} over the case's stiffness shape (κ₁ = {}; RK4: {}); where the two agree the stiffness modulation of the static deflection, not the STE forcing (η Ω² = {}), dominates.",
            g(p.omega),
            rpm_inner(r, p.omega),
            amp(r, a.steady_amplitude),
            var(r, a.value),
            amp(r, b.steady_amplitude),
            var(r, b.value),
            g(b.steady_amplitude / a.steady_amplitude),
            amp(r, r.time_response.quasi_static_amplitude),
            g(r.drive.kappa1),
            format!(
                "{}{}",
                g(r.time_response.steady_amplitude),
                um_ie(r, r.time_response.steady_amplitude)
            ),
            g(r.drive.forcing.first().map_or(0.0, |f| f.forcing))
        )];
        let mono_op = st
            .kappa
            .windows(2)
            .all(|w| w[1].steady_amplitude >= w[0].steady_amplitude);
        let mut assessment = if mono_op {
            Assessment::Holds
        } else {
            Assessment::DoesNotHold
        };
        if st.kappa_curves.len() >= 2 {
            let c = &st.kappa_curves;
            let mut mono = 0;
            let mut total = 0;
            let mut exceptions: Vec<f64> = vec![];
            for i in 0..c[0].points.len() {
                let pts: Vec<&CurvePoint> = c.iter().map(|k| &k.points[i]).collect();
                if pts.iter().any(|q| !q.stable || !q.amplitude.is_finite()) {
                    continue;
                }
                total += 1;
                if pts
                    .windows(2)
                    .all(|w| w[1].amplitude >= w[0].amplitude * (1.0 - 1e-9))
                {
                    mono += 1;
                } else {
                    exceptions.push(pts[0].omega);
                }
            }
            let unstable_big = c[c.len() - 1].points.iter().filter(|q| !q.stable).count();
            ev.push(format!(
                "Over the Ω sweep (harmonic balance, stable orbits of all {}): the amplitude grows monotonically with {} at {} of {} Ω points{}; at {} the orbit is unstable at {} of {} sweep points (inside the open tongues).",
                var_sym(r),
                var_sym(r),
                mono,
                total,
                if exceptions.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; exceptions between Ω = {}{} and {}{} (near resonances, where the stiffness modulation shifts the peak)",
                        g(exceptions[0]),
                        rpm_text(r, exceptions[0]),
                        g(exceptions[exceptions.len() - 1]),
                        rpm_text(r, exceptions[exceptions.len() - 1])
                    )
                },
                var(r, c[c.len() - 1].value),
                unstable_big,
                c[c.len() - 1].points.len()
            ));
            if !exceptions.is_empty() && assessment == Assessment::Holds {
                assessment = Assessment::Qualified;
            }
        }
        return Some(Finding {
            id: "kappa-amplitude".into(),
            claim: format!(
                "Lower stiffness variation {} reduces the steady-state amplitude.",
                if kappa_cosine(r) {
                    "κ"
                } else {
                    "(peak-to-peak Δk_pp)"
                }
            ),
            assessment,
            evidence: ev,
        });
    }
    None
}

/// Statements of this analysis: where the operating point and the range sit relative to
/// the resonances (computed from the case: its natural frequency, its excited orders).
fn resonances_finding(r: &Results) -> Option<Finding> {
    if let Some(c) = &r.campbell {
        let forced = c.excited_forced();
        let par: Vec<_> = c
            .campbell
            .crossings
            .iter()
            .filter(|x| x.kind == strutt_model::campbell::CrossingKind::Parametric)
            .collect();
        let mut ev = vec![];
        for x in forced.iter().take(MAX_FORCED_IN_TEXT) {
            ev.push(format!(
                "Mesh order j = {} meets f_n = {} Hz at {} rpm (f_e = {} Hz, Ω = 1/{}); its excitation: stiffness harmonic κ_{} = {}, STE harmonic η_{} = {}.",
                x.order,
                g(x.hz),
                g(x.rpm),
                g(x.mesh_hz),
                x.order,
                x.order,
                g(c.stiffness_harmonics[x.order - 1]),
                x.order,
                g(c.ste_harmonics[x.order - 1])
            ));
        }
        if forced.len() > MAX_FORCED_IN_TEXT {
            ev.push(format!(
                "{} more excited mesh orders meet f_n in the range, each more weakly excited (F̄ κ_j + η_j) than those above: section 9 and results.json (campbell.ranking).",
                forced.len() - MAX_FORCED_IN_TEXT
            ));
        }
        if !par.is_empty() {
            let (lo, hi) = par.iter().fold((usize::MAX, 0), |(a, b), x| {
                (a.min(x.order), b.max(x.order))
            });
            ev.push(format!(
                "Parametric resonance centres Ω = 2/n inside the range: {} (n = {lo}–{hi}; the tongues' widths and critical variation are in section 3).",
                if par.len() == hi - lo + 1 { "every order".to_string() } else { format!("{} orders", par.len()) }
            ));
        }
        if let Some(m) = &r.steady_state.range_max {
            ev.push(format!(
                "The operating-range curve peaks at Ω = {}{} with amplitude {}{}.",
                g(m.omega),
                rpm_text(r, m.omega),
                amp(r, m.amplitude),
                m.physical
                    .as_ref()
                    .map_or_else(String::new, |ph| format!(": {}", force_text(ph)))
            ));
        }
        return Some(Finding {
            id: "resonances-in-range".into(),
            claim: if forced.is_empty() {
                "No excited mesh order meets the natural frequency inside the speed range.".into()
            } else {
                format!(
                    "The speed range contains {} forced resonance(s) of the mesh{}: {}.",
                    forced.len(),
                    if forced.len() > MAX_FORCED_IN_TEXT {
                        format!("; the {MAX_FORCED_IN_TEXT} most excited")
                    } else {
                        String::new()
                    },
                    forced
                        .iter()
                        .take(MAX_FORCED_IN_TEXT)
                        .map(|x| format!("order {} at {} rpm", x.order, g(x.rpm)))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
            assessment: Assessment::Statement,
            evidence: ev,
        });
    }
    None
}

/// Where the operating point sits: its mesh frequency and speed against the nearest forced
/// (Ω = 1/j) and parametric (Ω = 2/n) resonance.
fn operating_point_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    if let (Some(hz), Some(rpm)) = (r.drive.mesh_hz, r.drive.pinion_rpm) {
        let fnat = r.conversion.as_ref().map_or(f64::NAN, |c| c.natural_hz());
        // Nearest forced (Ω = 1/j, excited orders) and parametric (Ω = 2/n) resonance.
        let excited = |j: usize| match &r.campbell {
            Some(c) => {
                c.stiffness_harmonics.get(j - 1).is_some_and(|&a| a > 1e-12)
                    || c.ste_harmonics.get(j - 1).is_some_and(|&a| a > 1e-12)
            }
            None => true,
        };
        let jmax = ((1.0 / p.omega).ceil() as usize + 1).clamp(1, 200);
        let nmax = ((2.0 / p.omega).ceil() as usize + 1).clamp(1, 400);
        let near_forced = (1..=jmax)
            .filter(|&j| excited(j))
            .map(|j| (j, 1.0 / j as f64))
            .min_by(|a, b| (a.1 - p.omega).abs().total_cmp(&(b.1 - p.omega).abs()));
        let near_par = (1..=nmax)
            .map(|n| (n, 2.0 / n as f64))
            .min_by(|a, b| (a.1 - p.omega).abs().total_cmp(&(b.1 - p.omega).abs()));
        let rel = |w: f64| (p.omega - w).abs() / w;
        let far = near_forced.is_none_or(|(_, w)| rel(w) > 0.1)
            && near_par.is_none_or(|(_, w)| rel(w) > 0.1);
        let mut ev = vec![format!(
            "Mesh frequency {} Hz at {} rpm against the natural frequency {} Hz (Ω = {}).",
            g(hz),
            g(rpm),
            g(fnat),
            g(p.omega)
        )];
        if let Some((j, w)) = near_forced {
            ev.push(format!(
                "Nearest forced resonance: mesh order j = {} at Ω = {}{}, {} away.",
                j,
                g(w),
                rpm_text(r, w),
                pct(rel(w))
            ));
        }
        if let Some((n, w)) = near_par {
            ev.push(format!(
                "Nearest parametric resonance centre: n = {} at Ω = {}{}, {} away.",
                n,
                g(w),
                rpm_text(r, w),
                pct(rel(w))
            ));
        }
        return Some(Finding {
            id: "operating-point-resonance".into(),
            claim: if far {
                format!(
                    "The operating point Ω = {} is more than 10 % away from every excited resonance.",
                    g(p.omega)
                )
            } else {
                format!(
                    "The operating point Ω = {} lies within 10 % of a resonance.",
                    g(p.omega)
                )
            },
            assessment: Assessment::Statement,
            evidence: ev,
        });
    }
    None
}

/// The n² factor of the STE forcing (a statement about the model, with this case's numbers).
fn ste_n_squared_finding(r: &Results) -> Option<Finding> {
    Some(Finding {
        id: "ste-n-squared".into(),
        claim: "The STE forcing carries a factor n² that the article's equation omits.".into(),
        assessment: Assessment::Statement,
        evidence: vec![format!(
            "−m_e ε''(t) with ε = Σ E_n sin(n ω_e t + ψ_n) gives Σ η_n n² Ω² sin(nΩτ + ψ_n); the article writes η Ω² Σ sin(nΩτ + φ_n). {}",
            if r.drive.n_squared_matters {
                "This case has STE harmonics of order > 1, whose forcing the article's form understates by n²."
                    .to_string()
            } else {
                format!(
                    "This case has a single harmonic (n = 1), so both forms agree: η Ω² = {}.",
                    g(r.drive.forcing.first().map_or(0.0, |f| f.forcing))
                )
            }
        )],
    })
}

/// The parametric-resonance margin over the operating range (from the margin check).
fn margin_finding(r: &Results) -> Option<Finding> {
    if let Some(m) = &r.margin {
        return Some(Finding {
            id: "margin".into(),
            claim: "Parametric-resonance margin over the operating range.".into(),
            assessment: Assessment::Statement,
            evidence: vec![format!(
                "{}: min 1 − ρ = {} at Ω = {}{}; {} headroom {}{}; nearest tongue n = {} ({}), {}.",
                if m.pass { "PASS" } else { "FAIL" },
                g(m.worst_margin.margin),
                g(m.worst_margin.omega),
                rpm_text(r, m.worst_margin.omega),
                var_sym(r),
                var_val(r, m.min_headroom.headroom),
                if m.min_headroom.lower_bound {
                    " (lower bound: no tongue reaches the range for κ ≤ 1)"
                } else {
                    ""
                },
                m.nearest.order,
                kind_text(m.nearest.kind),
                m.nearest.reason
            )],
        });
    }
    None
}

/// What the conventional pair with backlash does (from the backlash comparison).
fn backlash_finding(r: &Results) -> Option<Finding> {
    let p = &r.params;
    if let Some(c) = &r.backlash.comparison {
        let mut ev = vec![];
        if let Some(cl) = c.operating_contact_clearance {
            ev.push(format!(
                "At the operating Ω = {}{} a pair with backlash b̄ = {}{} {}: min x − b̄ = {}{} {} 0.",
                g(p.omega),
                rpm_text(r, p.omega),
                g(c.backlash),
                um_text(r, c.backlash),
                if cl > 0.0 { "keeps contact" } else { "loses contact" },
                g(cl),
                um_text(r, cl),
                if cl > 0.0 { ">" } else { "≤" }
            ));
        }
        for w in &c.contact_loss {
            ev.push(format!(
                "The teeth separate for Ω ∈ [{}, {}]{}.",
                g(w[0]),
                g(w[1]),
                r.conversion.as_ref().map_or_else(String::new, |cv| format!(
                    " ({}–{} rpm)",
                    g(cv.rpm_from_omega(w[0])),
                    g(cv.rpm_from_omega(w[1]))
                ))
            ));
        }
        for f in &c.folds {
            ev.push(format!(
                "Jump (fold) at Ω = {}{}, amplitude {}.",
                g(f.omega),
                rpm_text(r, f.omega),
                amp(r, f.amplitude)
            ));
        }
        if let (Some(a), Some(b)) = (&c.peak, &c.peak_zero_backlash) {
            ev.push(format!(
                "Peak amplitude {} at Ω = {}{} with backlash against {} at Ω = {}{} without.",
                amp(r, a.amplitude),
                g(a.omega),
                rpm_text(r, a.omega),
                amp(r, b.amplitude),
                g(b.omega),
                rpm_text(r, b.omega)
            ));
        }
        return Some(Finding {
            id: "backlash".into(),
            claim: "Backlash matters only where the response exceeds the static deflection.".into(),
            assessment: Assessment::Statement,
            evidence: ev,
        });
    }
    None
}

fn assessment_text(a: Assessment) -> &'static str {
    match a {
        Assessment::Holds => "holds",
        Assessment::Qualified => "holds only with qualification",
        Assessment::DoesNotHold => "does not hold",
        Assessment::Statement => "design statement",
    }
}

/// What a section of the document reads: the results and the names of the figures drawn.
struct Context<'a> {
    r: &'a Results,
    figures: &'a [(String, Chart)],
}

impl Context<'_> {
    /// Whether the figure `stem` was drawn (a section refers only to figures that exist).
    fn has(&self, stem: &str) -> bool {
        self.figures.iter().any(|(s, _)| s == stem)
    }
}

/// A section of the document: renders its part of the results into the document.
type Section = fn(&mut Doc, &Context);

/// The document is this ordered list of sections.
const SECTIONS: &[Section] = &[
    preamble_section,
    drive_section,
    stability_section,
    maps_section,
    time_response_section,
    steady_state_section,
    studies_section,
    backlash_section,
    crosscheck_section,
    campbell_section,
    findings_section,
];

/// The report document.
pub fn document(r: &Results, figures: &[(String, Chart)]) -> Doc {
    let mut d = Doc {
        title: format!("strutt design report — {}", r.case),
        blocks: vec![],
    };
    let cx = Context { r, figures };
    for section in SECTIONS {
        section(&mut d, &cx);
    }
    d
}

/// Section: Title block and summary.
fn preamble_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    if !r.description.is_empty() {
        d.p(r.description.clone());
    }
    d.p(format!(
        "strutt {} · model x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η_n n² Ω² sin(nΩτ + ψ_n), τ = ω_n t. All numbers below are in results.json.",
        r.version
    ));
    d.h(1, "Summary");
    d.list(summary(r));
}

/// Section: 1. The drive.
fn drive_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    let p = &r.params;
    d.h(1, "1. The drive");
    let mut rows = vec![
        vec!["ζ".into(), "damping ratio".into(), g(p.zeta)],
        vec![
            "k(θ)".into(),
            "mesh stiffness".into(),
            r.drive.stiffness.clone(),
        ],
        vec![
            "κ₁".into(),
            "first stiffness harmonic".into(),
            g(r.drive.kappa1),
        ],
        vec!["Ω".into(), "mesh / natural frequency".into(), g(p.omega)],
        vec![
            "T = 2π/Ω".into(),
            "excitation period".into(),
            g(r.drive.period),
        ],
        vec!["F̄".into(), "mean force".into(), g(p.fbar)],
        vec!["b̄".into(), "backlash half-width".into(), g(p.backlash)],
    ];
    for f in &r.drive.forcing {
        rows.push(vec![
            format!("η{}", f.order),
            format!("STE harmonic {} (phase {})", f.order, g(f.phase)),
            format!("{} → forcing η n² Ω² = {}", g(f.eta), g(f.forcing)),
        ]);
    }
    d.table(&["symbol", "quantity (non-dimensional)", "value"], rows);
    if let Some(gd) = &r.drive.gear {
        let mut rows = vec![
            vec![
                "Z1 / Z2".into(),
                "teeth".into(),
                format!("{} / {}", gd.pinion_teeth, gd.gear_teeth),
                "–".into(),
            ],
            vec!["m".into(), "module".into(), g(gd.module_mm), "mm".into()],
            vec![
                "α".into(),
                "pressure angle".into(),
                g(gd.pressure_angle_deg),
                "°".into(),
            ],
            vec![
                "I1".into(),
                "pinion inertia".into(),
                g(gd.pinion_inertia),
                "kg m²".into(),
            ],
            vec![
                "I2".into(),
                "gear inertia".into(),
                g(gd.gear_inertia),
                "kg m²".into(),
            ],
        ];
        for (name, sym, v, unit) in &r.drive.conversion_table {
            rows.push(vec![sym.clone(), name.clone(), g(*v), unit.clone()]);
        }
        let sc = scales(r);
        if let Some(t) = gd.torque {
            rows.push(vec![
                "T1".into(),
                "pinion torque".into(),
                g(t),
                "N m".into(),
            ]);
        }
        if let Some(sc) = &sc {
            rows.push(vec![
                "δ_st = F_m / k_m".into(),
                "static deflection (= l_c unless the case sets length_scale)".into(),
                g(sc.micrometres(p.fbar)),
                "µm".into(),
            ]);
        }
        for e in &gd.ste {
            let used = p
                .ste
                .iter()
                .find(|h| h.order == e.order)
                .map(|h| h.amplitude);
            rows.push(vec![
                format!("E{}", e.order),
                format!(
                    "STE amplitude, order {}{}",
                    e.order,
                    match (&sc, used) {
                        (Some(sc), Some(u))
                            if (sc.micrometres(u) - 1e6 * e.amplitude).abs()
                                > 1e-9 * (1e6 * e.amplitude).abs().max(1e-300) =>
                            format!(" (as used: η{} l_c = {} µm)", e.order, g(sc.micrometres(u))),
                        _ => String::new(),
                    }
                ),
                g(1e6 * e.amplitude),
                "µm".into(),
            ]);
        }
        if let Some(b) = gd.backlash {
            let cos_a = gd.pressure_angle_deg.to_radians().cos();
            rows.push(vec![
                "b".into(),
                "backlash half-width along the line of action (case)".into(),
                g(1e6 * b),
                "µm".into(),
            ]);
            rows.push(vec![
                "j_n = 2b".into(),
                "total backlash, normal (along the line of action)".into(),
                g(2e6 * b),
                "µm".into(),
            ]);
            rows.push(vec![
                "j_t = j_n / cos α".into(),
                "total backlash, circumferential at the pitch circle".into(),
                g(2e6 * b / cos_a),
                "µm".into(),
            ]);
        }
        if let Some(sc) = &sc
            && (p.backlash > 0.0 || gd.backlash.is_some())
        {
            rows.push(vec![
                "b̄ l_c".into(),
                "backlash half-width as used on the line of action".into(),
                g(sc.micrometres(p.backlash)),
                "µm".into(),
            ]);
        }
        if let (Some(hz), Some(rpm), Some(grpm)) =
            (r.drive.mesh_hz, r.drive.pinion_rpm, r.drive.gear_rpm)
        {
            rows.push(vec![
                "f_e".into(),
                format!("mesh frequency at Ω = {}", g(p.omega)),
                g(hz),
                "Hz".into(),
            ]);
            rows.push(vec![
                "n1".into(),
                format!("pinion speed at Ω = {}", g(p.omega)),
                g(rpm),
                "rpm".into(),
            ]);
            rows.push(vec![
                "n2".into(),
                "bull-gear speed".into(),
                g(grpm),
                "rpm".into(),
            ]);
        }
        if let (Some([a, b]), Some([ha, hb])) = (r.drive.range.rpm, r.drive.range_mesh_hz)
            && b > a
        {
            rows.push(vec![
                "n1 range".into(),
                "operating pinion speeds".into(),
                format!("{}–{}", g(a), g(b)),
                "rpm".into(),
            ]);
            rows.push(vec![
                "f_e range".into(),
                "mesh frequencies of the operating range".into(),
                format!("{}–{}", g(ha), g(hb)),
                "Hz".into(),
            ]);
        }
        d.table(&["symbol", "quantity (physical)", "value", "unit"], rows);
        d.p("Conversion: r = m Z cos α / 2, m_e = I1 I2 / (I1 r2² + I2 r1²), ω_n = sqrt(k_m / m_e), mesh frequency ω_e = Z1 Ω1, Ω = ω_e / ω_n, pinion rpm = Ω ω_n 60 / (2π Z1).");
    }
    let rg = &r.drive.range;
    d.p(format!(
        "Operating range: Ω ∈ [{}, {}]{} (from {}).",
        g(rg.omega[0]),
        g(rg.omega[1]),
        match (rg.rpm, r.drive.range_mesh_hz) {
            (Some([a, b]), Some([ha, hb])) => format!(
                ", pinion {}–{} rpm, mesh frequency {}–{} Hz",
                g(a),
                g(b),
                g(ha),
                g(hb)
            ),
            _ => String::new(),
        },
        match rg.source {
            crate::margin::RangeSource::RpmRange => "margin.rpm_range",
            crate::margin::RangeSource::OmegaRange => "margin.omega_range",
            crate::margin::RangeSource::OperatingPoint =>
                "the operating point (no range in [margin])",
        }
    ));
}

/// Section: 2. Stability at the operating point.
fn stability_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "2. Stability at the operating point");
    let s = &r.stability;
    let f = &s.floquet;
    d.table(
        &["quantity", "value"],
        vec![
            vec![
                "Floquet multipliers μ".into(),
                f.multipliers
                    .iter()
                    .map(|m| {
                        format!(
                            "{} {} {}i",
                            g(m.re),
                            if m.im < 0.0 { "−" } else { "+" },
                            g(m.im.abs())
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", "),
            ],
            vec![
                "|μ|".into(),
                s.moduli
                    .iter()
                    .map(|m| g(*m))
                    .collect::<Vec<_>>()
                    .join(", "),
            ],
            vec!["spectral radius ρ".into(), g(f.spectral_radius)],
            vec!["margin 1 − ρ".into(), g(f.margin)],
            vec![
                "verdict".into(),
                floquet_verdict_text(f.verdict, f.instability).to_string(),
            ],
            vec![
                "det Φ(T) / exact e^(−2ζT)".into(),
                format!("{} / {}", g(f.det), g(s.det_exact)),
            ],
            vec![
                "Liouville residual |det Φ / e^(−2ζT) − 1|".into(),
                g(f.liouville_residual),
            ],
            vec!["integration steps".into(), f.steps.to_string()],
        ],
    );
    d.p(format!(
        "For a complex pair |μ| = e^(−ζT) = {}: the drive is stable whenever the multipliers are complex; it can lose stability only through μ = −1 (odd tongues, Ω ≈ 2/n) or μ = +1 (even tongues).",
        g(s.decay_per_period)
    ));
}

/// Section: 3. Stability charts (and the margin check).
fn maps_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "3. Stability charts");
    // κ of the cosine; for another shape the peak-to-peak variation Δk_pp, in %.
    let cosine = strutt_map::spec::kappa_is_cosine(&r.params.stiffness);
    let (ksym, kv): (&str, fn(f64) -> String) = if cosine { ("κ", g) } else { ("Δk_pp", pct) };
    let hz = |w: f64| {
        r.conversion.as_ref().map_or_else(String::new, |c| {
            format!(
                " ({} rpm, mesh {} Hz)",
                g(c.rpm_from_omega(w)),
                g(c.mesh_hz(w))
            )
        })
    };
    if !cosine {
        d.p(format!(
            "For this stiffness shape the κ axis of the maps is the peak-to-peak variation Δk_pp = (k_max − k_min)/k_m of the whole shape scaled about the mean, k = 1 + s (k̃ − 1) (the case: {}), drawn in %; every tongue is traced from its undamped origin Ω = 2/n, Δk_pp = 0, however far it leans from 2/n.",
            pct(r.maps.maps.iter().find(|m| m.plane == "omega_zeta").map_or(0.0, |m| m.fixed))
        ));
    }
    for m in &r.maps.maps {
        // Tongues touching the axis (critical value 0: every tongue of the undamped map
        // starts at Ω = 2/n) are named together; the others one by one (all in results.json).
        let at_zero: Vec<&CriticalPoint> = m
            .critical
            .iter()
            .filter(|c| m.plane == "omega_kappa" && c.value.abs() <= 1e-12)
            .collect();
        let mut crit: Vec<String> = vec![];
        if at_zero.len() > 3 {
            let lo = at_zero.iter().map(|c| c.order).min().unwrap_or(0);
            let hi = at_zero.iter().map(|c| c.order).max().unwrap_or(0);
            let every = at_zero.len() as u32 == hi - lo + 1;
            let centred = at_zero
                .iter()
                .all(|c| (c.omega - 2.0 / c.order as f64).abs() <= 1e-3 * c.omega);
            let (wlo, whi) = at_zero.iter().fold((f64::INFINITY, 0.0f64), |(a, b), c| {
                (a.min(c.omega), b.max(c.omega))
            });
            crit.push(format!(
                "{} {} {} {ksym} = 0 {} (Ω = {}–{}{})",
                if every { "every tongue" } else { "the tongues" },
                if every {
                    format!("n = {lo}–{hi}")
                } else {
                    format!(
                        "n = {}",
                        at_zero
                            .iter()
                            .map(|c| c.order.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
                if every { "touches" } else { "touch" },
                if centred { "at Ω = 2/n" } else { "" },
                g(wlo),
                g(whi),
                r.conversion.as_ref().map_or_else(String::new, |c| format!(
                    ", {}–{} rpm",
                    g(c.rpm_from_omega(wlo)),
                    g(c.rpm_from_omega(whi))
                ))
            ));
        }
        let listed = |c: &&CriticalPoint| at_zero.len() <= 3 || !at_zero.contains(c);
        // The most critical tongues first (Ω × κ: the lowest κ*, the first to open; Ω × ζ:
        // the largest ζ*, the hardest to damp), cut to MAX_TONGUES_IN_TEXT; the rest are
        // counted (every tongue is in results.json).
        let mut ranked: Vec<&CriticalPoint> = m.critical.iter().filter(listed).collect();
        if m.plane == "omega_kappa" {
            ranked.sort_by(|a, b| a.value.total_cmp(&b.value).then(a.order.cmp(&b.order)));
        } else {
            ranked.sort_by(|a, b| b.value.total_cmp(&a.value).then(a.order.cmp(&b.order)));
        }
        let left_out = ranked.len().saturating_sub(MAX_TONGUES_IN_TEXT);
        ranked.truncate(MAX_TONGUES_IN_TEXT);
        let named = ranked.len();
        crit.extend(ranked.into_iter().map(|c| {
            format!(
                "n = {}: {} {} at Ω = {}{}",
                c.order,
                if m.plane == "omega_kappa" {
                    format!("{ksym}*")
                } else {
                    "ζ*".to_string()
                },
                if m.plane == "omega_kappa" {
                    kv(c.value)
                } else {
                    g(c.value)
                },
                g(c.omega),
                hz(c.omega)
            )
        }));
        let speed_range = r.conversion.as_ref().map_or_else(String::new, |c| {
            format!(
                " = {}–{} rpm",
                g(c.rpm_from_omega(m.omega.0)),
                g(c.rpm_from_omega(m.omega.1))
            )
        });
        type Fmt = fn(f64) -> String;
        let (yv, fv): (Fmt, Fmt) = if m.plane == "omega_kappa" {
            (kv, g)
        } else {
            (g, kv)
        };
        d.p(format!(
            "Map {} over Ω ∈ [{}, {}]{speed_range} ({} points) × {} ∈ [{}, {}] ({} points), {} = {}: {} of the grid stable, max Liouville residual {}. Traced tongues: {}.",
            m.figure,
            g(m.omega.0),
            g(m.omega.1),
            m.omega.2,
            if m.plane == "omega_kappa" { ksym } else { "ζ" },
            yv(m.y.0),
            yv(m.y.1),
            m.y.2,
            if m.plane == "omega_kappa" { "ζ" } else { ksym },
            fv(m.fixed),
            pct(m.stable_fraction),
            g(m.liouville_residual_max),
            if crit.is_empty() {
                "none open in the map".into()
            } else if left_out > 0 {
                format!(
                    "{} (the {} most critical, {}; {left_out} more tongues in results.json, maps[].critical)",
                    crit.join("; "),
                    named,
                    if m.plane == "omega_kappa" { "lowest critical variation first" } else { "largest ζ* first" }
                )
            } else {
                crit.join("; ")
            }
        ));
    }
    if cx.has("map_omega_kappa") {
        d.figure("map_omega_kappa", format!("Floquet exponent λ = ln ρ / T over ({}, {ksym}) at the case damping, with the traced tongue boundaries (solid: μ = −1, dashed: μ = +1), the operating point (diamond) and the operating speed range (band).", if r.conversion.is_some() { "pinion speed, Ω along the top" } else { "Ω" }));
    }
    if cx.has("ince_strutt") {
        d.figure(
            "ince_strutt",
            if cosine {
                "Ince–Strutt chart: the undamped map (tongues touch κ = 0 at Ω = 2/n) beside the damped one (the tongues lift off; the primary opens at κ ≈ 4ζ).".to_string()
            } else {
                format!(
                    "Ince–Strutt chart: the undamped map (tongues touch Δk_pp = 0 at Ω = 2/n) beside the damped one (the tongues lift off; the primary opens at Δk_pp* = {}).",
                    r.maps
                        .maps
                        .iter()
                        .find(|m| m.figure == "map_omega_kappa")
                        .and_then(|m| m.critical.iter().find(|c| c.order == 1))
                        .map_or_else(|| "above the map".into(), |c| pct(c.value))
                )
            },
        );
    }
    if cx.has("map_omega_zeta") {
        d.figure("map_omega_zeta", format!("Floquet exponent over (Ω, ζ) at the case {ksym}: each tongue closes above its critical damping ζ*."));
    }
    if let Some(m) = &r.margin {
        let mut rows: Vec<Vec<String>> = m
            .checks
            .iter()
            .map(|c| {
                let f = if c.name.contains("headroom") { kv } else { g };
                vec![
                    c.name.clone(),
                    c.value.map_or_else(|| "no tongue on either side".into(), f),
                    f(c.threshold),
                    if c.pass { "pass".into() } else { "FAIL".into() },
                ]
            })
            .collect();
        rows.push(vec![
            "nearest tongue".into(),
            format!(
                "n = {} ({}); {}",
                m.nearest.order,
                kind_text(m.nearest.kind),
                m.nearest.reason
            ),
            "–".into(),
            "–".into(),
        ]);
        d.p(format!(
            "Margin check over the operating range (as `strutt margin`): {}.",
            if m.pass { "PASS" } else { "FAIL" }
        ));
        d.table(&["check", "value", "threshold", "result"], rows);
    }
}

/// Section: 4. Time response (RK4).
fn time_response_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    let p = &r.params;
    d.h(1, "4. Time response (RK4)");
    let t = &r.time_response;
    d.p(format!(
        "Classic RK4 from x = {}, x' = {} with step {} ({} steps per period) to τ = {}. Settling time: {} — {} (band {} of the steady peak-to-peak {}). Other bands: {}.",
        g(t.initial[0]),
        g(t.initial[1]),
        g(t.step),
        t.steps_per_period,
        g(t.tau_end),
        opt(t.settling_time),
        t.settle_definition,
        pct(t.settle_fraction),
        g(t.steady.peak_to_peak),
        t.settling_bands
            .iter()
            .map(|b| format!("{} → {}", pct(b.fraction), opt(b.time)))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if let Some(sc) = strutt_model::Scales::new(r.conversion.as_ref(), p) {
        let ms = |tau: f64| format!("{} ms", g(1e3 * tau / sc.omega_n));
        d.p(format!(
            "In physical units: simulated to {}, settling time {}; steady dynamic transmission error (DTE = x l_c) {}–{} µm, {} µm peak-to-peak. The time charts are drawn in ms (τ = ω_n t along the top) with the DTE in µm.",
            ms(t.tau_end),
            t.settling_time.map_or_else(|| "not settled".into(), ms),
            g(sc.micrometres(t.steady.min)),
            g(sc.micrometres(t.steady.max)),
            g(sc.micrometres(t.steady.peak_to_peak))
        ));
    }
    d.p(format!(
        "Start-up overshoot {} above the steady maximum ({}× the peak-to-peak); periodicity residual of the last two periods {}; mean-force identity ⟨k f(x)⟩ = F̄ holds to {}.",
        g(t.overshoot),
        g(t.overshoot_ratio),
        g(t.periodicity_residual),
        g(t.mean_force_residual)
    ));
    for (stem, cap) in [
        (
            "sim_x_startup",
            "Start-up transient x(τ) from rest, with the settling time marked.",
        ),
        ("sim_x_time", "The whole simulated history x(τ)."),
        (
            "sim_phase",
            "Phase portrait: transient and the steady periodic orbit (last period).",
        ),
        (
            "sim_spectrum",
            "Amplitude spectrum of the steady state: lines at the mesh harmonics kΩ (the stiffness-modulation sidebands of the mean deflection), natural frequency marked.",
        ),
        (
            "startup_zeta",
            "Start-up transients for each damping ratio of the study.",
        ),
    ] {
        if cx.has(stem) {
            d.figure(stem, cap);
        }
    }
    if !t.spectrum_peaks.is_empty() {
        match scales(r) {
            Some(sc) => d.table(
                &[
                    "spectral line ω/ω_n",
                    "ω / Ω",
                    "amplitude",
                    "frequency (Hz)",
                    "amplitude (µm)",
                ],
                t.spectrum_peaks
                    .iter()
                    .map(|l| {
                        vec![
                            g(l.frequency),
                            g(l.frequency / p.omega),
                            g(l.amplitude),
                            g(l.frequency * sc.omega_n / (2.0 * std::f64::consts::PI)),
                            g(sc.micrometres(l.amplitude)),
                        ]
                    })
                    .collect(),
            ),
            None => d.table(
                &["spectral line ω/ω_n", "ω / Ω", "amplitude"],
                t.spectrum_peaks
                    .iter()
                    .map(|l| vec![g(l.frequency), g(l.frequency / p.omega), g(l.amplitude)])
                    .collect(),
            ),
        }
    }
}

/// Section: 5. Steady-state response.
fn steady_state_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    let t = &r.time_response;
    d.h(1, "5. Steady-state response");
    let ss = &r.steady_state;
    let mut rows = vec![
        vec![
            "mean".into(),
            g(t.steady.mean),
            ss.hb.as_ref().map_or("–".into(), |h| g(h.mean)),
        ],
        vec![
            "min".into(),
            g(t.steady.min),
            ss.hb.as_ref().map_or("–".into(), |h| g(h.min)),
        ],
        vec![
            "max".into(),
            g(t.steady.max),
            ss.hb.as_ref().map_or("–".into(), |h| g(h.max)),
        ],
        vec![
            "amplitude (half peak-to-peak)".into(),
            g(t.steady_amplitude),
            ss.hb.as_ref().map_or("–".into(), |h| g(h.amplitude)),
        ],
        vec![
            "RMS about the mean".into(),
            g(t.steady.rms),
            ss.hb.as_ref().map_or("–".into(), |h| g(h.rms)),
        ],
    ];
    for k in 1..=5usize {
        rows.push(vec![
            format!("harmonic A{k}"),
            t.harmonics.get(k).map_or("–".into(), |h| g(h.amplitude)),
            ss.hb
                .as_ref()
                .and_then(|h| h.harmonic_amplitudes.get(k - 1))
                .map_or("–".into(), |a| g(*a)),
        ]);
    }
    let exact = ss
        .hb
        .as_ref()
        .is_some_and(|h| h.method == strutt_hb::SolverMethod::PiecewiseExact);
    let orbit_head = if exact {
        "periodic orbit (exact piecewise flow)"
    } else {
        "harmonic balance"
    };
    d.table(&["statistic", "RK4 (last period)", orbit_head], rows);
    if let (Some(h), Some(dd)) = (&ss.hb, ss.hb_vs_rk4_peak_to_peak) {
        if exact {
            d.p(format!(
                "Periodic orbit by shooting on the exact piecewise flow (closed-form pieces between the stiffness and contact switches, no truncation), orbit ρ = {} ({}); its peak-to-peak differs from RK4's by {} (relative). Quasi-static estimate |F̄| (1/k_min − 1/k_max)/2 over the stiffness shape = {}.",
                g(h.spectral_radius),
                if h.stable { "stable" } else { "unstable" },
                g(dd),
                g(t.quasi_static_amplitude)
            ));
        } else {
            d.p(format!(
                "Harmonic balance with H = {} harmonics (truncation estimate {}), orbit ρ = {} ({}); its peak-to-peak differs from RK4's by {} (relative). Quasi-static estimate |F̄| (1/k_min − 1/k_max)/2 over the stiffness shape = {}.",
                h.harmonics,
                g(h.truncation_error),
                g(h.spectral_radius),
                if h.stable { "stable" } else { "unstable" },
                g(dd),
                g(t.quasi_static_amplitude)
            ));
        }
    }
    if let Some(ph) = &ss.physical {
        let col = |f: &dyn Fn(&SteadyPhysical) -> String| {
            vec![f(&ph.rk4), ph.hb.as_ref().map_or_else(|| "–".into(), f)]
        };
        let row = |name: &str, unit: &str, f: &dyn Fn(&SteadyPhysical) -> String| {
            let mut v = vec![name.to_string()];
            v.extend(col(f));
            v.push(unit.to_string());
            v
        };
        let rows = vec![
            row("pinion speed", "rpm", &|q| g(q.point.rpm)),
            row("mesh frequency", "Hz", &|q| g(q.point.mesh_hz)),
            row("DTE mean", "µm", &|q| g(q.dte_mean_um)),
            row("DTE min", "µm", &|q| g(q.point.dte_min_um)),
            row("DTE max", "µm", &|q| g(q.point.dte_max_um)),
            row("DTE peak-to-peak", "µm", &|q| g(q.dte_peak_to_peak_um)),
            row("DTE amplitude (half peak-to-peak)", "µm", &|q| {
                g(q.point.dte_amplitude_um)
            }),
            row("mesh force min", "N", &|q| g(q.point.force_min_n)),
            row("mesh force mean", "N", &|q| g(q.point.force_mean_n)),
            row("mesh force max", "N", &|q| g(q.point.force_max_n)),
            row("dynamic factor K_v = F_max / F_m", "–", &|q| {
                q.point.dynamic_factor.map_or_else(|| "–".into(), g)
            }),
            row("teeth separated (fraction of the period)", "%", &|q| {
                g(100.0 * q.point.separation_fraction)
            }),
        ];
        d.table(&["quantity", "RK4 (last period)", orbit_head, "unit"], rows);
        let shown = ph.hb.as_ref().unwrap_or(&ph.rk4);
        d.p(format!(
            "The dynamic transmission error DTE = x l_c is the whole mesh deflection along the line of action, not only its vibration: it includes the static deflection F_m / k_m = {} µm{}, so it oscillates about its mean {} µm (min {}, max {} µm) with an amplitude of {} µm ({} µm peak-to-peak). Mesh force F = k_m l_c [k(θ) f(x) + 2ζ x'] while the teeth touch, 0 while they are separated; F_m = F̄ k_m l_c = {} N is the mean (static) mesh force and K_v = F_max / F_m the dynamic factor. Contact at the operating point: {}.",
            g(ph.static_deflection_um),
            if ph.backlash_um > 0.0 {
                format!(
                    " and the backlash half-width b = {} µm (the flanks touch at x = b̄)",
                    g(ph.backlash_um)
                )
            } else {
                String::new()
            },
            g(shown.dte_mean_um),
            g(shown.point.dte_min_um),
            g(shown.point.dte_max_um),
            g(shown.point.dte_amplitude_um),
            g(shown.dte_peak_to_peak_um),
            g(ph.mean_force_n),
            ss.hb.as_ref().map_or("not computed", |h| contact_text(h.contact))
        ));
    }
    if let Some(m) = ss.range_max.as_ref().filter(|_| ss.range_curve.len() == 1) {
        d.p(format!(
            "Over the operating range the largest amplitude is {} at Ω = {}{} (the range is the operating point).",
            amp(r, m.amplitude),
            g(m.omega),
            rpm_text(r, m.omega)
        ));
    } else if let Some(m) = &ss.range_max {
        d.p(format!(
            "Over the operating range the largest amplitude is {} at Ω = {}{}{}: {}{}.",
            amp(r, m.amplitude),
            g(m.omega),
            match &r.conversion {
                Some(c) => format!(
                    " ({} rpm, mesh {} Hz)",
                    g(c.rpm_from_omega(m.omega)),
                    g(c.mesh_hz(m.omega))
                ),
                None => String::new(),
            },
            m.physical.as_ref().map_or_else(String::new, |ph| format!(
                ", DTE {}–{} µm, {}",
                g(ph.point.dte_min_um),
                g(ph.point.dte_max_um),
                force_text(ph)
            )),
            match &ss.range_method {
                Some(method) => format!(
                    "from the frequency-response curve `strutt frc` traces over the same range ({}, {} points), {}",
                    method,
                    ss.range_response.len(),
                    m.how
                ),
                None => m.how.clone(),
            },
            if m.refined {
                format!(
                    "; the curve's own largest point is {} at Ω = {} ({} lower, relative)",
                    g(m.curve_max.amplitude),
                    g(m.curve_max.omega),
                    g((m.amplitude - m.curve_max.amplitude) / m.amplitude)
                )
            } else {
                String::new()
            }
        ));
    }
    if !ss.range_response.is_empty() {
        d.p(format!(
            "The whole curve{} is in tables/steady_range.csv and results.json (steady_state.range_response).",
            if ss.physical.is_some() {
                ", with pinion rpm, mesh Hz, DTE in µm, mesh force in N and K_v at each point,"
            } else {
                ""
            }
        ));
    }
    if !ss.range_failures.is_empty() {
        d.p(format!(
            "{} of {} points of the operating-range curve could not be computed; they are left out of the chart and listed here:",
            ss.range_failures.len(),
            ss.range_curve.len()
        ));
        d.table(
            &["Ω", "pinion rpm", "reason"],
            ss.range_failures
                .iter()
                .map(|c| {
                    vec![
                        g(c.omega),
                        r.conversion
                            .as_ref()
                            .map_or("–".into(), |cv| g(cv.rpm_from_omega(c.omega))),
                        c.failure.clone().unwrap_or_default(),
                    ]
                })
                .collect(),
        );
    }
    if cx.has("frc_range") {
        d.figure(
            "frc_range",
            format!(
                "Steady-state amplitude over the operating speed range ({}; dashed: unstable orbit).",
                if exact {
                    "exact piecewise flow"
                } else {
                    "harmonic balance"
                }
            ),
        );
    }
}

/// Section: 6. Parametric studies.
fn studies_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    let p = &r.params;
    let t = &r.time_response;
    d.h(1, "6. Parametric studies");
    // With gear data: settling time in ms and the DTE in µm beside the non-dimensional values.
    let sc = strutt_model::Scales::new(r.conversion.as_ref(), p);
    let cosine = strutt_map::spec::kappa_is_cosine(&p.stiffness);
    let kappa_head = if cosine {
        "κ"
    } else {
        "Δk_pp (peak-to-peak stiffness variation)"
    };
    for (rows, sym, is_kappa) in [
        (&r.studies.zeta, "ζ", false),
        (&r.studies.kappa, kappa_head, true),
    ] {
        if rows.is_empty() {
            continue;
        }
        let mut head = vec![
            sym,
            "settling time τ_s",
            "steady amplitude",
            "steady mean",
            "ρ",
            "margin 1 − ρ",
            "verdict",
        ];
        if sc.is_some() {
            head.extend(["settling time (ms)", "DTE amplitude (µm)", "mean DTE (µm)"]);
        }
        d.table(
            &head,
            rows.iter()
                .map(|x| {
                    let mut row = vec![
                        if is_kappa && !cosine {
                            pct(x.value)
                        } else {
                            g(x.value)
                        },
                        opt(x.settling_time),
                        g(x.steady_amplitude),
                        g(x.steady_mean),
                        g(x.spectral_radius),
                        g(x.margin),
                        verdict_text(x.verdict).to_string(),
                    ];
                    if let Some(sc) = &sc {
                        row.push(
                            x.settling_time
                                .map_or_else(|| "not settled".into(), |t| g(1e3 * t / sc.omega_n)),
                        );
                        row.push(g(sc.micrometres(x.steady_amplitude)));
                        row.push(g(sc.micrometres(x.steady_mean)));
                    }
                    row
                })
                .collect(),
        );
    }
    if !cosine {
        d.p(
            "For this stiffness shape the κ study varies the peak-to-peak variation Δk_pp = (k_max − k_min)/k_m of the whole shape, scaled about the mean (k = 1 + s (k̃ − 1)), the κ axis of the stability maps; [report] kappa_values are read on that axis.",
        );
    }
    d.p(format!(
        "Settling time: {} band, RK4 from rest at Ω = {}; amplitude: half peak-to-peak of the last period; ρ from the Floquet solver.",
        pct(t.settle_fraction),
        g(p.omega)
    ));
    let against = if cosine {
        "κ"
    } else {
        "the peak-to-peak variation Δk_pp"
    };
    let study_kappa_cap = format!(
        "Stiffness-variation study at the operating point: settling time, steady amplitude and margin against {against}."
    );
    let wide_kappa_cap = format!(
        "Steady-state amplitude against Ω for each {} (dashed: unstable orbits inside open tongues).",
        if cosine { "κ" } else { "Δk_pp" }
    );
    for (stem, cap) in [
        (
            "study_zeta",
            "Damping study at the operating point: settling time, steady amplitude and margin against ζ.",
        ),
        ("study_kappa", study_kappa_cap.as_str()),
        (
            "frc_wide_zeta",
            "Steady-state amplitude against Ω for each ζ (harmonic balance, log scale): damping matters only near the resonances.",
        ),
        ("frc_wide_kappa", wide_kappa_cap.as_str()),
    ] {
        if cx.has(stem) {
            d.figure(stem, cap);
        }
    }
}

/// Section: 7. Zero backlash vs a conventional pair.
fn backlash_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "7. Zero backlash vs a conventional pair");
    match (&r.backlash.comparison, &r.backlash.skipped) {
        (Some(c), _) => {
            d.p(format!(
                "The same drive with backlash b̄ = {}{} over Ω ∈ [{}, {}]{}: {}, pseudo-arclength continuation ({}; outcome {}). {} fold(s), {} grazing point(s), {} period doubling(s).",
                g(c.backlash),
                um_text(r, c.backlash),
                g(c.window[0]),
                g(c.window[1]),
                r.conversion.as_ref().map_or_else(String::new, |cv| format!(
                    " (pinion {}–{} rpm)",
                    g(cv.rpm_from_omega(c.window[0])),
                    g(cv.rpm_from_omega(c.window[1]))
                )),
                if r.steady_state.hb.as_ref().is_some_and(|h| h.method == strutt_hb::SolverMethod::PiecewiseExact) {
                    "shooting on the exact piecewise flow".to_string()
                } else {
                    format!("harmonic balance with H = {}", c.harmonics)
                },
                if c.complete { "whole window traced" } else { "INCOMPLETE" },
                c.outcome,
                c.folds.len(),
                c.grazing.len(),
                c.period_doublings.len()
            ));
            let sc = scales(r);
            let mut events: Vec<&FrcMark> = c
                .folds
                .iter()
                .chain(&c.grazing)
                .chain(&c.period_doublings)
                .collect();
            events.sort_by(|a, b| a.omega.total_cmp(&b.omega));
            let rows: Vec<Vec<String>> = events
                .iter()
                .map(|m| {
                    let mut row = vec![m.what.clone(), g(m.omega), g(m.amplitude)];
                    if let Some(sc) = &sc {
                        row.push(g(sc.rpm(m.omega)));
                        row.push(g(sc.micrometres(m.amplitude)));
                    }
                    row
                })
                .collect();
            if !rows.is_empty() {
                if sc.is_some() {
                    d.table(
                        &[
                            "event",
                            "Ω",
                            "amplitude",
                            "pinion rpm",
                            "DTE amplitude (µm)",
                        ],
                        rows,
                    );
                } else {
                    d.table(&["event", "Ω", "amplitude"], rows);
                }
            }
            if let Some(b) = &c.bifurcation {
                d.p(format!(
                    "Bifurcation diagram (RK4, {} Ω points per sweep, up and down with the state carried over, {} periods recorded): {} of {} columns period-1, {} with a longer period (subharmonic), {} not periodic within the record.",
                    b.points, b.record_periods, b.period_one, b.columns, b.period_many, b.not_periodic
                ));
            }
            if cx.has("backlash_frc") {
                d.figure("backlash_frc", "Frequency-response curves with and without backlash: folds (triangles, jumps), grazing (crosses), contact-loss intervals (bands); dashed: unstable orbits.");
            }
            if cx.has("bifurcation") {
                d.figure("bifurcation", "Bifurcation diagram of the pair with backlash: Poincaré samples x(jT) against Ω, upward and downward sweeps (one dot per period: period-1 motion is one dot per Ω; where the sweeps agree the downward dots cover the upward ones).");
            }
        }
        (None, Some(why)) => d.p(format!("Not computed: {why}.")),
        (None, None) => {}
    }
}

/// Tongues named one by one in a map's paragraph (the most critical; all in results.json).
pub const MAX_TONGUES_IN_TEXT: usize = 8;
/// Forced resonances named in the summary and the findings (the most strongly excited; all
/// in results.json and section 9).
pub const MAX_FORCED_IN_TEXT: usize = 5;
/// Crossings of each kind in the section 9 table (the most strongly excited).
pub const MAX_CROSSINGS_IN_TABLE: usize = 10;

/// Section: 8. Cross-check.
fn crosscheck_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "8. Cross-check");
    if !r.crosscheck.rows.is_empty() {
        d.table(
            &[
                "quantity",
                "solver A",
                "solver B",
                "difference",
                "tolerance",
                "result",
            ],
            r.crosscheck.rows.clone(),
        );
        if !r.crosscheck.branch_tolerances.is_empty() {
            d.p(format!(
                "Tolerances of the (d) rows, from each curve's method: {}.",
                r.crosscheck
                    .branch_tolerances
                    .iter()
                    .map(|t| format!("{} {} ({})", t.curve, g(t.tolerance), t.reason))
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
        }
    } else if let Some(why) = &r.crosscheck.skipped {
        d.p(format!("Not available: {why}. Built-in checks reported above: Liouville residual {} at the operating point; RK4 vs harmonic balance peak-to-peak {}; mean-force identity {}.",
            g(r.stability.floquet.liouville_residual),
            r.steady_state.hb_vs_rk4_peak_to_peak.map_or("n/a".into(), g),
            g(r.time_response.mean_force_residual)));
    }
}

/// Section: 9. Campbell diagram.
fn campbell_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "9. Campbell diagram");
    match &r.campbell {
        Some(c) => {
            let cb = &c.campbell;
            let n_forced = cb
                .crossings
                .iter()
                .filter(|x| x.kind == strutt_model::campbell::CrossingKind::Forced)
                .count();
            d.p(format!(
                "Mesh frequency f_e = Z1 · rpm / 60 = {}–{} Hz over {}–{} rpm against the natural frequency f_n = {} Hz. Forced resonance of mesh order j where j f_e = f_n (jΩ = 1); parametric resonance where f_e = 2 f_n / n (Ω = 2/n). The crossings ranked by their excitation (forced order j: F̄ κ_j + η_j in units of l_c, the stiffness harmonic on the mean deflection and the STE harmonic; parametric n: the stiffness harmonic κ_n, which sets tongue n's width), the {} most excited of each kind (of {} forced and {} parametric in the range; all in results.json, campbell.ranking):",
                g(cb.mesh_hz(cb.rpm[0])),
                g(cb.mesh_hz(cb.rpm[1])),
                g(cb.rpm[0]),
                g(cb.rpm[1]),
                g(cb.modes[0].hz),
                MAX_CROSSINGS_IN_TABLE,
                n_forced,
                cb.crossings.len() - n_forced
            ));
            d.table(
                &["resonance", "pinion rpm", "mesh Hz", "Ω", "weight", "excitation"],
                c.ranking
                    .iter()
                    .filter(|r| r.rank < MAX_CROSSINGS_IN_TABLE)
                    .map(|r| {
                        let x = &cb.crossings[r.index];
                        let (what, exc) = match x.kind {
                            strutt_model::campbell::CrossingKind::Forced => (
                                format!("forced, order j = {}", x.order),
                                format!(
                                    "κ_{} = {}, η_{} = {}",
                                    x.order,
                                    g(c.stiffness_harmonics[x.order - 1]),
                                    x.order,
                                    g(c.ste_harmonics[x.order - 1])
                                ),
                            ),
                            strutt_model::campbell::CrossingKind::Parametric => (
                                format!("parametric, n = {}", x.order),
                                "stiffness variation".into(),
                            ),
                        };
                        vec![what, g(x.rpm), g(x.mesh_hz), g(x.omega), g(r.excitation), exc]
                    })
                    .collect(),
            );
            if cx.has("campbell") {
                let shown = crate::figures::campbell::drawn(&c.ranking);
                let nf = shown.iter().filter(|r| r.kind == strutt_model::campbell::CrossingKind::Forced).count();
                d.figure("campbell", format!("Campbell diagram: the {nf} most excited mesh orders j·f_e against f_n (● forced, jΩ = 1) and the {} most excited parametric lines 2f_n/n (◆, Ω = 2/n); Ω along the top. Left out: {} weaker crossings ({} forced, {} parametric; listed in results.json).", shown.len() - nf, cb.crossings.len() - shown.len(), n_forced - nf, cb.crossings.len() - n_forced - (shown.len() - nf)));
            }
        }
        None => d.p("Not available: the Campbell diagram needs gear data and a speed range in rpm ([margin] rpm_range)."),
    }
}

/// Section: 10. Findings (and what is not included).
fn findings_section(d: &mut Doc, cx: &Context) {
    let r = cx.r;
    d.h(1, "10. Findings");
    for f in &r.findings {
        d.h(
            2,
            format!("{} — {}", f.claim, assessment_text(f.assessment)),
        );
        d.list(f.evidence.clone());
    }
    if !r.missing.is_empty() {
        d.h(2, "Not included");
        d.list(r.missing.clone());
    }
}

/// The contact state as written in CSV and JSON (as `strutt frc`'s branch.csv).
pub fn contact_name(c: strutt_hb::ContactState) -> &'static str {
    match c {
        strutt_hb::ContactState::NoImpact => "no_impact",
        strutt_hb::ContactState::SingleSided => "single_sided",
        strutt_hb::ContactState::DoubleSided => "double_sided",
    }
}

/// The contact state in words.
fn contact_text(c: strutt_hb::ContactState) -> &'static str {
    match c {
        strutt_hb::ContactState::NoImpact => "teeth in contact all period",
        strutt_hb::ContactState::SingleSided => "the teeth separate during part of the period",
        strutt_hb::ContactState::DoubleSided => "back-side contact during part of the period",
    }
}
