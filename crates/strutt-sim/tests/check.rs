//! The cross-check library: growth-rate measurement against exact and Floquet rates, and the
//! full table on the backlash case.

use strutt_floquet::{FloquetOptions, analyze};
use strutt_model::{Harmonic, MeshStiffness, Params};
use strutt_sim::check::{CheckOptions, measured_growth_rate, run_checks};

#[test]
fn growth_rate_of_constant_stiffness_is_minus_zeta() {
    // κ = 0: every solution decays exactly like e^{−ζτ} (a complex pair of modulus e^{−ζT});
    // the fitted slope must be −ζ to the RK4 error and the bounded wobble: 1e-4 relative.
    let p = Params::mathieu(0.05, 0.0, 0.7);
    let (s, _) = measured_growth_rate(&p, 400);
    assert!((s + 0.05).abs() < 1e-4 * 0.05, "{s}");
}

#[test]
fn growth_rate_inside_the_primary_tongue_matches_floquet() {
    // κ = 0.4 > 4ζ at Ω = 2: a real multiplier below −1 (flip): growth at ln ρ / T. Real
    // distinct multipliers leave no wobble; the non-dominant one dies out in the first half:
    // agreement to 1e-6 relative.
    let p = Params::mathieu(0.05, 0.4, 2.0);
    let f = analyze(&p, &FloquetOptions::default()).unwrap();
    assert!(f.spectral_radius > 1.0);
    let lam = f.spectral_radius.ln() / p.period();
    let (s, _) = measured_growth_rate(&p, 200);
    assert!((s - lam).abs() < 1e-6 * lam.abs(), "{s} vs {lam}");
}

#[test]
fn backlash_case_passes_every_check() {
    let p = Params {
        zeta: 0.05,
        stiffness: MeshStiffness::Cosine {
            kappa: 0.2,
            phase: 0.0,
        },
        omega: 0.9,
        fbar: 0.1,
        ste: vec![Harmonic {
            order: 1,
            amplitude: 0.05,
            phase: 0.0,
        }],
        backlash: 1.0,
    };
    let o = CheckOptions {
        window: Some((0.5, 1.2)),
        sweep_points: 36,
        ..Default::default()
    };
    let r = run_checks(&p, &o).unwrap();
    for row in &r.rows {
        eprintln!(
            "{} {:<64} {:.4e} {:.4e} diff {:.3e} tol {:.3e}",
            if row.pass { "ok  " } else { "FAIL" },
            row.name,
            row.value_a,
            row.value_b,
            row.difference,
            row.tolerance
        );
    }
    assert!(r.all_pass, "{} failed", r.failed);
    for tag in ["(a)", "(b)", "(c)", "(d)"] {
        assert!(r.rows.iter().any(|x| x.name.starts_with(tag)), "{tag}");
    }
    // Two folds, and a jump row for each sweep direction.
    assert!(r.rows.iter().any(|x| x.name.contains("up-sweep jump")));
    assert!(r.rows.iter().any(|x| x.name.contains("down-sweep jump")));
}

#[test]
fn invalid_window_is_rejected() {
    let e = run_checks(
        &Params::article_baseline(),
        &CheckOptions {
            window: Some((2.0, 1.0)),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("window"), "{e}");
}
