//! A tabulated mesh shape (`MeshStiffness::Tabulated`, the output of `strutt mesh`) in the
//! Floquet solver: it integrates the shape's kept Fourier series (the first N/2 exact
//! harmonics of the linear interpolant), while RK4 integrates the interpolant itself
//! (`eval`). The two must agree up to the dropped high orders of the interpolant's series —
//! a check of the harmonics' phase and amplitude convention against `eval` at solver level.
#![allow(clippy::needless_range_loop)] // matrix entries read best as m[i][j]

mod common;

use common::{mult_err, mults_of};
use std::f64::consts::PI;
use strutt_floquet::{FloquetOptions, analyze};
use strutt_model::{AsSystem, GearMesh, MeshStiffness, Params};
use strutt_ode::Rk4;

/// Samples per mesh period of the table.
const N: usize = 64;

/// RK4 monodromy of the interpolated shape with the steps aligned to the table nodes (n a
/// multiple of N: the kinks of the interpolant fall on step boundaries, so RK4 keeps its
/// fourth order on every smooth piece), Richardson-extrapolated from n and 2n steps.
fn rk4_aligned(p: &Params, n: usize) -> [[f64; 2]; 2] {
    assert_eq!(n % N, 0);
    let one = |n: usize| {
        let mesh = GearMesh::new(p.clone());
        let sys = AsSystem(mesh.homogeneous());
        let rk = Rk4::new(p.period() / n as f64);
        let mut cols = [[1.0, 0.0], [0.0, 1.0]];
        for c in &mut cols {
            rk.integrate(&sys, 0.0, c, n, |_, _, _| {});
        }
        [[cols[0][0], cols[1][0]], [cols[0][1], cols[1][1]]]
    };
    let (a, b) = (one(n), one(2 * n));
    let mut r = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            r[i][j] = (16.0 * b[i][j] - a[i][j]) / 15.0;
        }
    }
    r
}

/// An asymmetric table (two harmonics with phases, sampled at N = 64 points). The dropped
/// part of the interpolant's series (orders > 32: the aliases 64 ± j, amplitude
/// κ_j sinc²(π(64 ∓ j)/64) ≈ 2.5e-4 κ_j) is of order 63 and above and averages out: measured
/// |δμ|/ρ = 4e-12 at Ω = 1.5 (complex pair) and 9e-13 inside the primary tongue at Ω = 1.95
/// (real pair). Tolerance 1e-9: far below the O(κ) = 0.1 change a wrong amplitude or relative
/// phase (2φ_1 − φ_2; multipliers do not see a time shift or a mirror θ → −θ) would make.
#[test]
fn floquet_on_a_tabulated_shape_matches_rk4_on_its_interpolant() {
    let raw: Vec<f64> = (0..N)
        .map(|i| {
            let th = 2.0 * PI * i as f64 / N as f64;
            1.0 + 0.3 * (th + 0.4).cos() + 0.1 * (2.0 * th - 1.1).cos()
        })
        .collect();
    let shape = MeshStiffness::tabulated(&raw, "stiffness").unwrap();
    for omega in [1.5, 1.95] {
        let mut p = Params::mathieu(0.03, 0.0, omega);
        p.stiffness = shape.clone();
        let r = analyze(&p, &FloquetOptions::default()).unwrap();
        let m = rk4_aligned(&p, 64 * 400);
        let err = mult_err(&r.multipliers, &mults_of(&m));
        assert!(
            err < 1e-9,
            "Ω = {omega}: ρ = {}, {err:e}",
            r.spectral_radius
        );
    }
    // The relative phase matters: the table with the second harmonic's phase flipped has other
    // multipliers (by ≫ 1e-9), so the comparison above can fail.
    let flipped: Vec<f64> = (0..N)
        .map(|i| {
            let th = 2.0 * PI * i as f64 / N as f64;
            1.0 + 0.3 * (th + 0.4).cos() + 0.1 * (2.0 * th + 1.1).cos()
        })
        .collect();
    let mut p = Params::mathieu(0.03, 0.0, 1.95);
    p.stiffness = shape;
    let a = analyze(&p, &FloquetOptions::default()).unwrap();
    p.stiffness = MeshStiffness::tabulated(&flipped, "stiffness").unwrap();
    let b = analyze(&p, &FloquetOptions::default()).unwrap();
    assert!((a.spectral_radius - b.spectral_radius).abs() > 1e-6);
}
