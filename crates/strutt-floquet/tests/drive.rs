//! The whole drive's Floquet solver against independent references (docs/theory.md §5).
//!
//! References and tolerances:
//! - reduction to the single mesh (no mesh B, k_w = 0, torque-driven pinion): the drive's
//!   mesh multipliers equal the single-mesh solver's (`strutt_floquet::analyze`, the 2×2
//!   damping-shifted Hill scheme) to 1e-10 relative to ρ;
//! - κ = 0: Φ = exp(A T) with A = [[0, I], [−K̄, −Ĉ]]; multipliers e^{λT} from nalgebra's
//!   eigenvalues of A (no Taylor series, no faer): 1e-10 relative to ρ;
//! - a fine classic RK4 monodromy (`strutt_ode::Rk4`, tolerance 1e-13 → ~1e4 steps per
//!   period, error ∝ h⁴) at deterministic pseudo-random points: ‖Φ_Taylor − Φ_RK4‖_max and
//!   |ρ_Taylor − ρ_RK4| both ≤ 1e-10 relative to ρ;
//! - Liouville det Φ = exp(−T tr(M⁻¹C)) on every monodromy: residual ≤ 1e-11;
//! - mesh-phase symmetry ρ(γ) = ρ(1 − γ) for identical meshes (exact: a time shift and the
//!   mirror A ↔ B): 1e-10 relative;
//! - first-order mesh-phasing theory (Lin & Parker): odd primary tongue of a mode loading both
//!   meshes equally vanishes at γ = 1/2; the sum tongue of an opposite-symmetry pair vanishes
//!   at γ = 0; a difference combination is stable at every γ.

use nalgebra::DMatrix;
use strutt_floquet::drive::{DriveInstability, TongueKind};
use strutt_floquet::{
    FloquetOptions, Method, Verdict, analyze, analyze_drive, drive_monodromy, drive_monodromy_rk4,
};
use strutt_model::drive::{DriveData, DriveModel};
use strutt_model::{DriveSystem, MeshStiffness, Params};

fn article(stiffness: MeshStiffness, zm: f64, zw: f64) -> DriveData {
    DriveData {
        pinion_teeth: 24,
        gear_teeth: 192,
        module_mm: 6.0,
        pressure_angle_deg: 20.0,
        pinion_inertia: Some(3.255e-2),
        pinion_a_inertia: None,
        pinion_b_inertia: None,
        gear_inertia: 46.101,
        mesh_stiffness: Some(1e8),
        stiffness: Some(stiffness),
        mesh_damping_ratio: Some(zm),
        mesh_phase: Some(0.0),
        pinion_angle_deg: None,
        worm_stiffness: 5e5,
        worm_damping_ratio: zw,
        preload_torque: 50.0,
        load_torque: 0.0,
        ste: vec![],
        backlash: Some(2e-5),
        pinion_speed_rpm: None,
        mesh_a: None,
        mesh_b: None,
    }
}

fn cosine(kappa: f64) -> MeshStiffness {
    MeshStiffness::Cosine { kappa, phase: 0.0 }
}

fn modes_of(d: &DriveModel) -> Vec<f64> {
    d.modes([true, true]).iter().map(|m| m.omega).collect()
}

fn opts() -> FloquetOptions {
    FloquetOptions::default()
}

/// Deterministic pseudo-random numbers in [0, 1) (LCG, fixed seed).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn torque_driven_single(stiffness: MeshStiffness, zeta: f64) -> DriveModel {
    let mut d = article(stiffness, zeta, 0.0)
        .build()
        .unwrap()
        .without_mesh_b();
    // k_w → 0 with k_w δ_A = T_1: the pinion is torque driven (the torque only sets the
    // static state; the homogeneous system has no worm spring).
    d.worm_stiffness = 0.0;
    d.worm_damping = [0.0, 0.0];
    d
}

#[test]
fn reduction_to_single_mesh() {
    let mut worst = 0.0f64;
    for (shape, omegas) in [
        (cosine(0.2), vec![0.37, 1.0, 1.93, 2.05, 3.1]),
        (
            MeshStiffness::Rectangular {
                contact_ratio: 1.6,
                stiffness_ratio: 0.6,
                phase: 0.0,
            },
            vec![0.5, 1.9, 2.4],
        ),
        (
            MeshStiffness::Fourier {
                harmonics: vec![
                    strutt_model::Harmonic {
                        order: 1,
                        amplitude: 0.15,
                        phase: 0.3,
                    },
                    strutt_model::Harmonic {
                        order: 2,
                        amplitude: 0.05,
                        phase: -1.0,
                    },
                ],
            },
            vec![0.8, 1.95],
        ),
    ] {
        let zeta = 0.03;
        let d = torque_driven_single(shape.clone(), zeta);
        for &omega in &omegas {
            let sys = d.system(omega, [true, false]);
            let r = analyze_drive(&sys, &[], &opts()).unwrap();
            let p = Params {
                zeta,
                stiffness: shape.clone(),
                omega,
                fbar: 0.0,
                ste: vec![],
                backlash: 0.0,
            };
            let single = analyze(&p, &opts()).unwrap();
            let rho = single.spectral_radius;
            for mu in &single.multipliers {
                let best = r
                    .multipliers
                    .iter()
                    .map(|m| (m - mu).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    best <= 1e-10 * rho,
                    "{shape:?} Ω = {omega}: single μ = {mu:?}, drive {:?}, Δ = {best:e}",
                    r.multipliers
                );
                worst = worst.max(best / rho);
            }
            assert!(r.liouville_residual < 1e-11, "{}", r.liouville_residual);
            // The four rigid-body multipliers (two Jordan blocks at μ = 1).
            let ones = r
                .multipliers
                .iter()
                .filter(|m| (*m - 1.0).norm() < 1e-6)
                .count();
            assert!(ones >= 4, "{:?}", r.multipliers);
        }
    }
    eprintln!("worst |Δμ|/ρ drive vs single mesh: {worst:e}");
}

fn nalgebra_multipliers(sys: &DriveSystem) -> Vec<(f64, f64)> {
    let k = sys.stiffness_at(0.0);
    let mut a = DMatrix::<f64>::zeros(6, 6);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
        for j in 0..3 {
            a[(3 + i, j)] = -k[i][j];
            a[(3 + i, 3 + j)] = -sys.c[i][j];
        }
    }
    let t = sys.period();
    a.complex_eigenvalues()
        .iter()
        .map(|l| {
            let r = (l.re * t).exp();
            (r * (l.im * t).cos(), r * (l.im * t).sin())
        })
        .collect()
}

#[test]
fn kappa_zero_is_the_matrix_exponential() {
    let mut worst = 0.0f64;
    for &(zm, zw) in &[(0.05, 0.02), (0.0, 0.0), (0.1, 0.3)] {
        let d = article(cosine(0.0), zm, zw).build().unwrap();
        for &omega in &[0.05, 0.3, 1.0, 2.7] {
            for &gamma in &[0.0, 0.37] {
                let mut dd = d.clone();
                dd.mesh_phase = gamma;
                let sys = dd.system(omega, [true, true]);
                let r = analyze_drive(&sys, &[], &opts()).unwrap();
                let exact = nalgebra_multipliers(&sys);
                let rho = exact.iter().map(|m| m.0.hypot(m.1)).fold(0.0, f64::max);
                for m in &exact {
                    let best = r
                        .multipliers
                        .iter()
                        .map(|x| (x.re - m.0).hypot(x.im - m.1))
                        .fold(f64::INFINITY, f64::min);
                    assert!(best <= 1e-10 * rho, "ζ {zm} Ω {omega}: {best:e} (ρ {rho})");
                    worst = worst.max(best / rho);
                }
                assert!(r.liouville_residual < 1e-11, "{}", r.liouville_residual);
            }
        }
    }
    eprintln!("worst |Δμ|/ρ vs exp(AT) (nalgebra eigenvalues): {worst:e}");
}

#[test]
fn taylor_matches_fine_rk4_at_random_points() {
    let mut rng = Lcg(20261216);
    let shapes = [
        cosine(0.3),
        MeshStiffness::Rectangular {
            contact_ratio: 1.55,
            stiffness_ratio: 0.55,
            phase: 0.4,
        },
        MeshStiffness::Fourier {
            harmonics: vec![
                strutt_model::Harmonic {
                    order: 1,
                    amplitude: 0.2,
                    phase: 0.0,
                },
                strutt_model::Harmonic {
                    order: 3,
                    amplitude: 0.04,
                    phase: 1.1,
                },
            ],
        },
    ];
    let mut worst = 0.0f64;
    for i in 0..12 {
        let shape = shapes[i % 3].clone();
        let mut d = article(shape, 0.02 + 0.06 * rng.next(), 0.05 * rng.next())
            .build()
            .unwrap();
        d.mesh_phase = rng.next();
        let modes = modes_of(&d);
        // Ω from the bull-gear primary tongue up to beyond the pinion modes' primary.
        let omega = (0.8 * modes[0] + rng.next() * (2.2 * modes[2] - 0.8 * modes[0])).max(0.05);
        let sys = d.system(omega, [true, true]);
        let m = drive_monodromy(&sys, &opts()).unwrap();
        let phi = m.phi_x();
        let fine = FloquetOptions {
            method: Method::Rk4,
            tolerance: 1e-13,
            ..FloquetOptions::default()
        };
        let (phi_rk, steps) = drive_monodromy_rk4(&sys, &fine).unwrap();
        let t = analyze_drive(&sys, &modes, &opts()).unwrap();
        let rk = analyze_drive(&sys, &modes, &fine).unwrap();
        let rho = t.spectral_radius;
        let dphi = phi
            .iter()
            .flatten()
            .zip(phi_rk.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let drho = (t.spectral_radius - rk.spectral_radius).abs() / rho;
        worst = worst.max(drho).max(dphi / rho);
        assert!(
            dphi <= 1e-10 * rho && drho <= 1e-10,
            "point {i}: Ω = {omega}, γ = {}, ρ = {rho}, ‖ΔΦ‖ = {dphi:e}, Δρ/ρ = {drho:e}, RK4 steps {steps}",
            d.mesh_phase
        );
        assert!(t.liouville_residual < 1e-11, "{}", t.liouville_residual);
        assert!(rk.liouville_residual < 1e-9, "{}", rk.liouville_residual);
    }
    eprintln!("worst relative difference Taylor vs fine RK4: {worst:e}");
}

#[test]
fn mesh_phase_symmetry() {
    let mut worst = 0.0f64;
    let mut rng = Lcg(7);
    for i in 0..8 {
        let shape = if i % 2 == 0 {
            cosine(0.25)
        } else {
            MeshStiffness::Rectangular {
                contact_ratio: 1.7,
                stiffness_ratio: 0.5,
                phase: 0.2,
            }
        };
        let d = article(shape, 0.03, 0.02).build().unwrap();
        let modes = modes_of(&d);
        let omega = 0.9 * modes[0] + rng.next() * 2.0 * modes[2];
        let g = rng.next();
        let a = analyze_drive(&d.system(omega, [true, true]).with_phase(g), &[], &opts())
            .unwrap()
            .spectral_radius;
        let b = analyze_drive(
            &d.system(omega, [true, true]).with_phase((1.0 - g).fract()),
            &[],
            &opts(),
        )
        .unwrap()
        .spectral_radius;
        assert!((a - b).abs() <= 1e-10 * a, "Ω {omega} γ {g}: {a} vs {b}");
        worst = worst.max((a - b).abs() / a);
    }
    eprintln!("worst |ρ(γ) − ρ(1 − γ)|/ρ: {worst:e}");
}

#[test]
fn mesh_phasing_first_order_theory() {
    // Small κ and light damping so the first-order tongues are thin and separated: the
    // close pair's primaries (2ω₁, 2ω₂) are 1 % apart, the tongues ~0.25 % wide at κ = 0.01.
    let d = article(cosine(0.01), 1e-4, 1e-4).build().unwrap();
    let modes = modes_of(&d);
    let rho = |omega: f64, g: f64| {
        analyze_drive(
            &d.system(omega, [true, true]).with_phase(g),
            &modes,
            &opts(),
        )
        .unwrap()
    };
    // Modes: 0 bull gear (meshes opposed), 1 pinions opposed (meshes alike, symmetric),
    // 2 pinions together (meshes opposed).
    let m = d.modes([true, true]);
    assert!(m[1].mesh_deflection[0] * m[1].mesh_deflection[1] > 0.0);
    assert!(m[0].mesh_deflection[0] * m[0].mesh_deflection[1] < 0.0);
    for i in [1usize, 2] {
        // Primary n = 1 of mode i: both meshes loaded equally (|u_A| = |u_B|): unstable at
        // γ = 0 (widths add), stable at γ = 1/2 (they cancel).
        let c = 2.0 * modes[i];
        let r0 = rho(c, 0.0);
        let r5 = rho(c, 0.5);
        assert_eq!(
            r0.verdict,
            Verdict::Unstable,
            "mode {i} γ=0: {}",
            r0.spectral_radius
        );
        assert_eq!(r0.instability, Some(DriveInstability::Flip));
        let t = r0.tongue.clone().unwrap();
        assert_eq!(
            (t.kind, t.modes.clone(), t.order),
            (TongueKind::Primary, vec![i], 1)
        );
        assert_eq!(
            r5.verdict,
            Verdict::Stable,
            "mode {i} γ=½: {}",
            r5.spectral_radius
        );
    }
    // Sum tongue (0, 1): opposite symmetry → vanishes at γ = 0, open at γ = 1/2.
    let c = modes[0] + modes[1];
    let r0 = rho(c, 0.0);
    let r5 = rho(c, 0.5);
    assert_eq!(
        r0.verdict,
        Verdict::Stable,
        "sum (0,1) γ=0: {}",
        r0.spectral_radius
    );
    assert_eq!(
        r5.verdict,
        Verdict::Unstable,
        "sum (0,1) γ=½: {}",
        r5.spectral_radius
    );
    assert_eq!(r5.instability, Some(DriveInstability::NeimarkSacker));
    let t = r5.tongue.unwrap();
    assert_eq!((t.kind, t.modes, t.order), (TongueKind::Sum, vec![0, 1], 1));
    // Sum tongue (0, 2): same symmetry → open at γ = 0, vanishes at γ = 1/2.
    let c = modes[0] + modes[2];
    assert_eq!(rho(c, 0.0).verdict, Verdict::Unstable);
    assert_eq!(rho(c, 0.5).verdict, Verdict::Stable);
    // Difference combinations ω₂ − ω₀ and ω₁ − ω₀: stable at every γ (symmetric K(t)).
    for c in [modes[2] - modes[0], modes[1] - modes[0]] {
        for g in [0.0, 0.25, 0.5, 0.75] {
            let r = rho(c, g);
            assert_eq!(
                r.verdict,
                Verdict::Stable,
                "difference Ω {c} γ {g}: {}",
                r.spectral_radius
            );
        }
    }
}
