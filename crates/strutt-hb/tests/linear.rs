//! Linear (b = 0) harmonic balance against shooting with the workspace RK4.

use strutt_hb::fourier;
use strutt_hb::shooting::{linear_periodic_orbit, linear_periodic_state};
use strutt_hb::{Harmonics, solve_linear};
use strutt_model::{Harmonic, MeshStiffness, Params};

/// Multi-harmonic stiffness (three harmonics, phases) and STE (two harmonics, phases).
fn multi_harmonic(omega: f64) -> Params {
    Params {
        zeta: 0.04,
        stiffness: MeshStiffness::Fourier {
            harmonics: vec![
                Harmonic {
                    order: 1,
                    amplitude: 0.25,
                    phase: 0.3,
                },
                Harmonic {
                    order: 2,
                    amplitude: 0.08,
                    phase: -1.1,
                },
                Harmonic {
                    order: 3,
                    amplitude: 0.03,
                    phase: 2.0,
                },
            ],
        },
        omega,
        fbar: 1.0,
        ste: vec![
            Harmonic {
                order: 1,
                amplitude: 0.2,
                phase: 0.0,
            },
            Harmonic {
                order: 2,
                amplitude: 0.05,
                phase: 0.7,
            },
        ],
        backlash: 0.0,
    }
}

/// HB (automatic H, tolerance 1e-12) and shooting (RK4, 40 000 steps per period: RK4
/// global error ~ (h ω_max)⁴ T ≈ 1e-13 here) must give the same orbit to 1e-9, the
/// issue's agreement target; both are exact up to their discretisation, so any bigger gap
/// is a bug in one of them.
#[test]
fn hb_agrees_with_shooting_to_1e_9() {
    let steps = 40_000;
    let samples = 400;
    for &omega in &[0.37, 0.8, 1.3, 2.4] {
        let mut worst = 0.0f64;
        let p = multi_harmonic(omega);
        let s = solve_linear(&p, omega, Harmonics::auto_for(&p)).unwrap();
        let orbit = linear_periodic_orbit(&p, steps, samples).unwrap();
        let y0 = linear_periodic_state(&p, steps).unwrap();
        let d0 = fourier::eval(&s.z, 0.0);
        assert!((d0[0] - y0[0]).abs() < 1e-9 && (d0[1] * omega - y0[1]).abs() < 1e-9);
        for &(tau, x, v) in &orbit {
            let d = fourier::eval(&s.z, omega * tau);
            worst = worst.max((d[0] - x).abs()).max((d[1] * omega - v).abs());
        }
        assert!(
            worst < 1e-9,
            "Ω = {omega}: H = {} error {worst:e}",
            s.harmonics
        );
        eprintln!(
            "Ω = {omega}: H = {}, truncation {:.1e}, max |x_HB − x_shoot| = {worst:.2e}",
            s.harmonics, s.truncation_error
        );
    }
}
