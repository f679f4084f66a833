//! Divergence of a time-domain steady-state run against the Floquet multiplier of the
//! large-amplitude limit.
//!
//! Far beyond the backlash the mesh is the linear Hill equation x'' + 2ζx' + k(τ) x = forcing
//! (f(x) = x ± b differs from x by the bounded b), so a run that grows without bound grows by
//! the spectral radius ρ of that equation per period, and one whose Hill equation is stable
//! stays bounded. ρ comes from `strutt_floquet` (an independent high-order integrator of the
//! monodromy); the run from classic RK4 on the nonlinear mesh. The measured growth per period
//! (the ratio of the per-period peak deviations over the last 16 periods) must equal ρ to
//! `GROWTH_TOLERANCE`: the RK4 error at 200 steps per natural period is ≈ 1e-8 per period,
//! the bounded backlash and forced parts are ≤ 1e-5 of the state by then, and the second
//! multiplier (|μ₂| = e^{−2ζT}/ρ) has died out.

use strutt_floquet::{FloquetOptions, analyze_hill_pieces};
use strutt_model::{MeshStiffness, Params};
use strutt_sim::sweep::{
    DivergenceCriterion, PointOptions, PointOutcome, divergence_bound, static_state, steady_state,
};

/// Relative agreement of the measured growth per period with ρ.
const GROWTH_TOLERANCE: f64 = 1e-4;

/// The backlash pair of the sweep study (ζ = 0.05, F̄ = 0.1, η = 0.05, b = 1) at κ = 1.
fn pair(omega: f64, backlash: f64) -> Params {
    let mut p = strutt_model::oracle::backlash_pair(1.0, omega);
    p.backlash = backlash;
    p
}

fn rho(p: &Params) -> f64 {
    analyze_hill_pieces(p, &[], &FloquetOptions::default())
        .unwrap()
        .spectral_radius
}

#[test]
fn fast_growth_exceeds_the_bound_at_the_hill_growth_rate() {
    // Ω = 1.55: ρ ≈ 1.29, inside the primary tongue of the κ = 1 Hill equation.
    let p = pair(1.55, 1.0);
    let r = rho(&p);
    assert!(r > 1.2, "ρ = {r}");
    let s = steady_state(&p, static_state(&p), &PointOptions::default());
    assert_eq!(s.outcome, PointOutcome::Diverged);
    let d = s.divergence.expect("evidence");
    assert_eq!(d.criterion, DivergenceCriterion::ExceededBound);
    assert!(d.peak_deviation > d.bound && d.bound == divergence_bound(&p));
    let g = d.growth_per_period.unwrap();
    eprintln!(
        "Ω = 1.55: growth {g:.9} per period vs ρ = {r:.9}, after {} periods",
        d.periods
    );
    assert!((g / r - 1.0).abs() < GROWTH_TOLERANCE);
    // No steady values: no amplitude, no force statistics; every stored number finite.
    assert!(s.amplitude.is_nan() && s.force.is_none() && s.period().is_none());
    assert!(
        s.poincare.iter().flatten().all(|v| v.is_finite())
            && s.end_state.iter().all(|v| v.is_finite())
    );
}

#[test]
fn slow_growth_below_the_bound_is_sustained_growth_at_the_hill_rate() {
    // Ω = 1.51: ρ ≈ 1.035, so 264 periods grow the state by ≈ 1e4, far below the bound
    // (≈ 2e7): only the growth test sees it. Without backlash the mesh is exactly the Hill
    // equation, so the growth from the static state is certain.
    let p = pair(1.51, 0.0);
    let r = rho(&p);
    assert!(r > 1.02 && r < 1.05, "ρ = {r}");
    let s = steady_state(&p, static_state(&p), &PointOptions::default());
    assert_eq!(s.outcome, PointOutcome::Diverged);
    let d = s.divergence.expect("evidence");
    assert_eq!(d.criterion, DivergenceCriterion::SustainedGrowth);
    assert!(d.peak_deviation < d.bound);
    let g = d.growth_per_period.unwrap();
    eprintln!("Ω = 1.51: growth {g:.9} per period vs ρ = {r:.9}");
    assert!((g / r - 1.0).abs() < GROWTH_TOLERANCE);
}

#[test]
fn stable_hill_equation_settles_and_linear_growth_is_not_divergence() {
    // Ω = 1.45: ρ ≈ 0.81 < 1, a bounded period-2 orbit with impacts (amplitude ≈ 19).
    let p = pair(1.45, 1.0);
    assert!(rho(&p) < 0.9);
    let s = steady_state(&p, static_state(&p), &PointOptions::default());
    assert_eq!(s.outcome, PointOutcome::Settled);
    assert!(s.divergence.is_none() && s.amplitude.is_finite());
    // The undamped constant-stiffness mesh forced at resonance (Ω = 1): x grows linearly,
    // (η/2) τ — unbounded, but not geometric, so it is reported as not settled rather than
    // given a growth factor it does not have.
    let q = Params {
        zeta: 0.0,
        stiffness: MeshStiffness::Cosine {
            kappa: 0.0,
            phase: 0.0,
        },
        backlash: 0.0,
        ..pair(1.0, 0.0)
    };
    let opts = PointOptions {
        transient_periods: 10,
        ..PointOptions::default()
    };
    let s = steady_state(&q, static_state(&q), &opts);
    assert_eq!(s.outcome, PointOutcome::NotSettled);
    assert!(s.divergence.is_none());
}
