//! Overdamped meshes (ζ² > k): the damping shift turns x'' + 2ζx' + k x = 0 into the
//! hyperbolic Hill equation y'' + (k − ζ²) y = 0, whose monodromy grows like
//! e^{√(ζ² − k) T} — past f64 at ζ = 10, Ω = 0.043 (e^{1453}) — while the damped monodromy
//! Φ_x = e^{−ζT} Φ_y is small. The kernel keeps the Hill product scaled (its logarithm apart);
//! these tests hold it to the closed form (constant stiffness) and to an independent RK4 of
//! the original damped equation (cosine stiffness).

mod common;

use common::rk4_reference;
use strutt_floquet::{FloquetOptions, Method, Verdict, analyze, map_point};
use strutt_model::{MeshStiffness, Params};

/// The solver's own default tolerance on ρ (relative), with room for the rounding of
/// exp(±1000s): 1e-9 relative.
const REL: f64 = 1e-9;

#[test]
fn constant_stiffness_matches_the_closed_form_past_overflow() {
    // k = 1: μ = e^{(−ζ ± √(ζ² − 1)) T} exactly. ζ = 10, Ω = 0.01: the Hill product is
    // e^{√99 · 628} ≈ e^{6251}, ρ = e^{−31.4}.
    for &(zeta, omega) in &[(10.0, 0.01), (3.0, 0.01), (1.5, 0.043), (10.0, 0.043)] {
        let p = Params::mathieu(zeta, 0.0, omega);
        let r = analyze(&p, &FloquetOptions::default()).unwrap();
        let t = p.period();
        let exact = ((-zeta + (zeta * zeta - 1.0f64).sqrt()) * t).exp();
        assert!(
            (r.spectral_radius / exact - 1.0).abs() < REL,
            "ζ={zeta} Ω={omega}: ρ {} exact {exact}",
            r.spectral_radius
        );
        // Both exponents in log space: Re λ = −ζ ± √(ζ² − 1), whatever the underflow of μ₂.
        let g = (zeta * zeta - 1.0f64).sqrt();
        let mut re: Vec<f64> = r.exponents.iter().map(|e| e.re).collect();
        re.sort_by(f64::total_cmp);
        assert!((re[0] - (-zeta - g)).abs() < 1e-9 * zeta, "{re:?}");
        assert!((re[1] - (-zeta + g)).abs() < 1e-9 * zeta, "{re:?}");
        assert_eq!(r.verdict, Verdict::Stable);
    }
}

#[test]
fn cosine_stiffness_matches_rk4_of_the_damped_equation() {
    // The issue's points: ζ = 10, κ = 0.1, Ω = 0.043 and ζ = 3, Ω = 0.01 (exit 3 "Hill
    // monodromy overflowed" before), ζ = 1.5 (ρ 1.76e-79 against RK4's 5.40e-25 before: the
    // half-period determinant, pure rounding there, was divided out). Even phase (half-period
    // symmetry) and an odd one (full period). Reference: RK4 with 4e5 steps per period,
    // Richardson-extrapolated (ωh ≤ 0.008 for the fast mode ≈ 2ζ: error ≪ 1e-10).
    for &(zeta, kappa, omega, phase) in &[
        (10.0, 0.1, 0.043, 0.0),
        (3.0, 0.3, 0.01, 0.0),
        (1.5, 0.1, 0.043, 0.0),
        (1.5, 0.1, 0.043, 0.7),
        (2.0, 0.5, 0.05, 0.3),
    ] {
        let mut p = Params::mathieu(zeta, kappa, omega);
        p.stiffness = MeshStiffness::Cosine { kappa, phase };
        let r = analyze(&p, &FloquetOptions::default()).unwrap();
        let m = rk4_reference(&p, 400_000);
        // The dominant (slow) multiplier: |tr| of the reference (the fast one is e^{−2ζT}
        // times smaller, far below rounding of the slow one).
        let rho_ref = (m[0][0] + m[1][1]).abs();
        assert!(
            (r.spectral_radius / rho_ref - 1.0).abs() < REL,
            "ζ={zeta} κ={kappa} Ω={omega} φ={phase}: ρ {:e} RK4 {rho_ref:e}",
            r.spectral_radius
        );
        assert!(
            r.spectral_radius_error < 1e-6 * r.spectral_radius,
            "δρ {:e} for ρ {:e}",
            r.spectral_radius_error,
            r.spectral_radius
        );
        assert_eq!(r.verdict, Verdict::Stable);
        // The map kernel decides the same point the same way.
        let mp = map_point(&p, &FloquetOptions::default());
        assert_eq!(mp.verdict, Verdict::Stable);
        assert!((mp.spectral_radius / rho_ref - 1.0).abs() < REL);
        assert!(mp.accurate(FloquetOptions::default().tolerance));
    }
}

#[test]
fn rk4_method_agrees_with_the_default_on_an_overdamped_point() {
    // The workspace RK4 path (no damping shift, no scaling) as a second independent check at
    // the ζ = 1.5 point, within its own default tolerance (1e-6 relative here).
    let p = Params::mathieu(1.5, 0.1, 0.043);
    let hi = analyze(&p, &FloquetOptions::default()).unwrap();
    let rk = analyze(
        &p,
        &FloquetOptions {
            method: Method::Rk4,
            ..FloquetOptions::default()
        },
    )
    .unwrap();
    assert!(
        (hi.spectral_radius / rk.spectral_radius - 1.0).abs() < 1e-6,
        "{:e} {:e}",
        hi.spectral_radius,
        rk.spectral_radius
    );
}
