//! The analytic Jacobian of the harmonic-balance residual against central finite
//! differences, for random orbits with impacts (one- and two-sided), random stiffness and
//! forcing, including the column ∂R/∂Ω.

use proptest::prelude::*;
use strutt_hb::HarmonicBalance;
use strutt_model::{Harmonic, MeshStiffness, Params};

const H: usize = 6;
/// Finite-difference step. The residual is C¹ with a Jacobian that is Lipschitz away from
/// grazing, so the central difference error is O(step²·|R'''|) ≲ 1e-9 for orbits of unit
/// size, plus rounding ε‖R‖/step ≈ 1e-10.
const STEP: f64 = 1e-6;
/// Tolerance on |J_fd − J|, relative to 1 + |J|.
const TOL: f64 = 1e-6;

fn params(kappa: f64, phase: f64, b: f64, fbar: f64) -> Params {
    Params {
        zeta: 0.05,
        stiffness: MeshStiffness::Fourier {
            harmonics: vec![
                Harmonic {
                    order: 1,
                    amplitude: kappa,
                    phase,
                },
                Harmonic {
                    order: 2,
                    amplitude: 0.5 * kappa,
                    phase: -phase,
                },
            ],
        },
        omega: 1.0,
        fbar,
        ste: vec![
            Harmonic {
                order: 1,
                amplitude: 0.3,
                phase: 0.2,
            },
            Harmonic {
                order: 3,
                amplitude: 0.05,
                phase: 1.0,
            },
        ],
        backlash: b,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn jacobian_matches_finite_differences(
        kappa in 0.0f64..0.4,
        phase in -3.0f64..3.0,
        b in 0.0f64..1.0,
        fbar in 0.0f64..1.0,
        omega in 0.3f64..3.0,
        amp in 0.2f64..2.5,
        coeffs in proptest::collection::vec(-1.0f64..1.0, 2 * H),
    ) {
        let p = params(kappa, phase, b, fbar);
        let mut hb = HarmonicBalance::new(&p, H).unwrap();
        let n = hb.dim();
        let mut z = vec![b + fbar; n];
        for (i, c) in coeffs.iter().enumerate() {
            // Decaying harmonics of size `amp`: contact loss and back contact both occur.
            z[i + 1] = amp * c / (1 + i / 2) as f64;
        }
        let (mut r, mut jz, mut jw) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n]);
        hb.residual_jacobian(&z, omega, &mut r, &mut jz, &mut jw);
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        for l in 0..=n {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            let (mut wp, mut wm) = (omega, omega);
            if l < n { zp[l] += STEP; zm[l] -= STEP; } else { wp += STEP; wm -= STEP; }
            hb.residual(&zp, wp, &mut rp);
            hb.residual(&zm, wm, &mut rm);
            for m in 0..n {
                let fd = (rp[m] - rm[m]) / (2.0 * STEP);
                let an = if l < n { jz[m * n + l] } else { jw[m] };
                prop_assert!((fd - an).abs() <= TOL * (1.0 + an.abs()),
                    "∂R_{m}/∂{} : fd {fd} analytic {an}", if l < n { format!("z_{l}") } else { "Ω".into() });
            }
        }
    }
}
