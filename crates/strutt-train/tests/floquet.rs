//! Tests of the train Floquet engine (`strutt_train::floquet`) against independent
//! references: the old drive kernel (`strutt_floquet::drive`), the single-mesh Floquet
//! result, closed forms, convergence between the exact piecewise and the smooth method, and
//! the workspace's classic RK4 (`strutt_ode::Rk4`) on the physical matrices.

use num_complex::Complex64;
use std::path::Path;
use strutt_floquet::drive::analyze_drive;
use strutt_floquet::{FloquetOptions, Verdict};
use strutt_model::train::{GearTrain, TrainInput};
use strutt_model::{DriveCase, DriveModel, MeshStiffness};
use strutt_train::floquet::{FloquetSystem, FloquetWorkspace, analyze_system, point};

fn dual_case() -> DriveCase {
    DriveCase::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../reports/cases/dual_pinion.toml"
    )))
    .expect("case")
    .expect("[drive]")
}

fn with_shape(m: &DriveModel, shape: MeshStiffness, gamma: f64) -> DriveModel {
    let mut m = m.clone();
    m.mesh_phase = gamma;
    for mesh in m.meshes.iter_mut().flatten() {
        mesh.shape = shape.clone();
    }
    m
}

fn cosine(kappa: f64) -> MeshStiffness {
    MeshStiffness::Cosine { kappa, phase: 0.0 }
}

fn rect() -> MeshStiffness {
    MeshStiffness::Rectangular {
        contact_ratio: 1.55,
        stiffness_ratio: 0.6,
        phase: 0.4,
    }
}

/// Largest distance from each multiplier of `a` to the nearest of `b`, relative to ρ.
fn mult_distance(a: &[Complex64], b: &[Complex64]) -> f64 {
    let rho = a.iter().map(|z| z.norm()).fold(0.0, f64::max);
    a.iter()
        .map(|z| {
            b.iter()
                .map(|w| (z - w).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
        / rho
}

/// The train of `[drive]` reproduces the old drive kernel's multipliers and ρ to 1e-10
/// relative to ρ (both are 1e-10 methods on the same equations; the old code is the
/// reference), cosine and rectangular meshes, γ ≠ 0, speeds over the bull-gear tongue,
/// between the modes and over the pinion modes.
#[test]
fn drive_train_matches_old_drive_kernel() {
    let case = dual_case();
    let s = case.model.scales();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let mut worst: f64 = 0.0;
    for shape in [cosine(0.1), cosine(0.6), rect()] {
        for gamma in [0.0, 0.3, 0.75] {
            let m = with_shape(&case.model, shape.clone(), gamma);
            let train = GearTrain::from_drive(&m);
            let sys = FloquetSystem::with_engaged(&train, &eng).unwrap();
            for rpm in [90.0, 612.9, 640.0, 1500.0, 4300.0] {
                let old = analyze_drive(&m.system(s.omega_from_rpm(rpm), eng), &[], &opts).unwrap();
                let new = analyze_system(&sys, rpm, &opts).unwrap();
                let d = mult_distance(&new.multipliers, &old.multipliers)
                    .max(mult_distance(&old.multipliers, &new.multipliers));
                let dr = (new.spectral_radius - old.spectral_radius).abs() / old.spectral_radius;
                worst = worst.max(d).max(dr);
                assert!(
                    d <= 1e-10 && dr <= 1e-10,
                    "{shape:?} γ = {gamma} {rpm} rpm: Δμ/ρ = {d:e}, Δρ/ρ = {dr:e}"
                );
                assert!((new.period - old.period).abs() <= 1e-12 * old.period);
            }
        }
    }
    eprintln!("train vs old drive kernel: worst {worst:e}");
}

/// A two-stage reducer: input pinion p1 (40 t) on a servo spring to ground, the
/// intermediate shaft g1p2 (gear 100 t + pinion 21 t), the output gear g2 (63 t) and a load
/// inertia on an output shaft. Common period: 2.5 input revolutions, 100 cycles of the first
/// mesh and 21 of the second.
fn reducer() -> GearTrain {
    let text = r#"
[[body]]
name = "p1"
inertia = 1.0e-3
[[body]]
name = "g1p2"
inertia = 4.0e-3
[[body]]
name = "g2"
inertia = 1.5e-2
[[body]]
name = "load"
inertia = 0.3
[[mesh]]
name = "stage1"
pinion = "p1"
gear = "g1p2"
pinion_teeth = 40
gear_teeth = 100
module_mm = 1.0
mesh_stiffness = 2.0e8
damping_ratio = 0.04
[[mesh]]
name = "stage2"
pinion = "g1p2"
gear = "g2"
pinion_teeth = 21
gear_teeth = 63
module_mm = 3.0
mesh_stiffness = 3.0e8
damping_ratio = 0.03
phase = 0.2
[[spring]]
name = "servo"
between = ["p1", "ground"]
stiffness = 400.0
damping_ratio = 0.05
[[spring]]
name = "output_shaft"
between = ["g2", "load"]
stiffness = 3.0e4
damping_ratio = 0.02
"#;
    toml::from_str::<TrainInput>(text).unwrap().build().unwrap()
}

fn rect_shape(eps: f64, ratio: f64, phase: f64) -> MeshStiffness {
    MeshStiffness::Rectangular {
        contact_ratio: eps,
        stiffness_ratio: ratio,
        phase,
    }
}

/// The reducer has the common period the brief's timing target names (100 and 21 cycles).
#[test]
fn reducer_period() {
    let t = reducer();
    assert_eq!(
        t.meshes
            .iter()
            .map(|m| m.cycles_per_period)
            .collect::<Vec<_>>(),
        vec![100, 21]
    );
}

/// Liouville: det Φ_x(T) = exp(−T_s tr(M⁻¹C)) with the trace taken from the physical
/// matrices (independent of the reduced Ĉ), on the drive (rectangular, cosine) and the
/// reducer (rectangular both, exact segments with reuse): residual ≤ 1e-10.
#[test]
fn liouville_identity() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let mut trains = vec![];
    for shape in [rect(), cosine(0.3)] {
        trains.push(GearTrain::from_drive(&with_shape(&case.model, shape, 0.37)));
    }
    let mut red = reducer();
    red.meshes[0].shape = rect_shape(1.6, 0.7, 0.3);
    red.meshes[1].shape = rect_shape(1.45, 0.6, 0.0);
    trains.push(red);
    for (k, t) in trains.iter().enumerate() {
        let e: Vec<bool> = if k < 2 { eng.to_vec() } else { t.all_engaged() };
        let sys = FloquetSystem::with_engaged(t, &e).unwrap();
        for rpm in [200.0, 700.0, 3000.0] {
            let r = analyze_system(&sys, rpm, &opts).unwrap();
            let c = t.damping(&e);
            let mass = t.mass();
            let tr: f64 = (0..t.dof()).map(|i| c[i][i] / mass[i]).sum();
            // In log space: Σ ln|μ| = −T_s tr(M⁻¹C), while the multipliers span less than
            // 1e6 (beyond, the smallest are rounding and the engine measures the residual
            // on the segment determinants).
            let range = r.multipliers[0].norm() / r.multipliers.last().unwrap().norm();
            if range < strutt_train::floquet::LIOUVILLE_RANGE {
                let ln_det: f64 = r.exponents.iter().map(|e| e.re * r.period).sum();
                let want = -t.period_s(rpm) * tr;
                let res = (ln_det - want).abs();
                assert!(res <= 1e-10, "train {k} at {rpm} rpm: {res:e}");
            } else {
                assert_eq!(
                    r.liouville_basis,
                    strutt_train::floquet::LiouvilleBasis::Steps
                );
            }
            assert!(r.liouville_residual <= 1e-10, "{}", r.liouville_residual);
            if k == 2 {
                // The reducer's repeated whole pieces share their exponentials.
                assert!(r.reused > 100, "reused {} of {}", r.reused, r.segments);
            }
        }
    }
}

/// A one-mesh train (pinion and gear turning freely: the free rotation removed) is the
/// single-mesh equation: its multipliers and ρ equal `strutt_floquet::analyze` on
/// Params { ζ = the mesh damping ratio, the shape, Ω = ω_e / ω_n } to 1e-10.
#[test]
fn one_mesh_train_is_the_single_mesh() {
    let text = r#"
[[body]]
name = "pinion"
inertia = 3.255e-2
[[body]]
name = "gear"
inertia = 46.101
[[mesh]]
name = "m"
pinion = "pinion"
gear = "gear"
pinion_teeth = 24
gear_teeth = 192
module_mm = 6
mesh_stiffness = 1e8
damping_ratio = 0.05
"#;
    let base: GearTrain = toml::from_str::<TrainInput>(text).unwrap().build().unwrap();
    let opts = FloquetOptions::default();
    for shape in [
        cosine(0.3),
        rect(),
        MeshStiffness::Fourier {
            harmonics: vec![
                strutt_model::Harmonic {
                    order: 1,
                    amplitude: 0.2,
                    phase: 0.3,
                },
                strutt_model::Harmonic {
                    order: 3,
                    amplitude: 0.05,
                    phase: -1.0,
                },
            ],
        },
    ] {
        let mut t = base.clone();
        t.meshes[0].shape = shape.clone();
        t.meshes[0].phase = 0.0;
        let sys = FloquetSystem::with_engaged(&t, &[true]).unwrap();
        assert_eq!(sys.n, 1);
        for rpm in [30.0, 400.0, 1200.0, 5000.0] {
            let omega = t.scales().omega_from_rpm(rpm);
            let p = strutt_model::Params {
                zeta: 0.05,
                stiffness: shape.clone(),
                omega,
                fbar: 1.0,
                ste: vec![],
                backlash: 0.0,
            };
            let old = strutt_floquet::analyze(&p, &opts).unwrap();
            let new = analyze_system(&sys, rpm, &opts).unwrap();
            let d = mult_distance(&new.multipliers, &old.multipliers);
            let dr = (new.spectral_radius - old.spectral_radius).abs() / old.spectral_radius;
            assert!(d <= 1e-10 && dr <= 1e-10, "{shape:?} {rpm}: {d:e} {dr:e}");
            assert_eq!(new.verdict, old.verdict, "{shape:?} {rpm}");
        }
    }
}

/// ρ(γ) = ρ(1 − γ) on the symmetric drive (equal pinions, worm stages and meshes). Why: the
/// signed exchange (φ_A, φ_B, φ_G) → (−φ_B, −φ_A, −φ_G) maps w_A ↔ w_B and leaves M, C,
/// K̂_s unchanged, so the system with k̂(θ) on A and k̂(θ − 2πγ) on B is the one with
/// k̂(θ − 2πγ) on A and k̂(θ) on B; shifting time by γ mesh cycles gives k̂(θ') on A and
/// k̂(θ' − 2π(1 − γ)) on B. A similarity and a shift of the period's start leave the
/// multipliers unchanged — for any shape; tested with the even ones the brief names and an
/// uneven rectangular wave. Tolerance 1e-10 (both sides are 1e-10 computations).
#[test]
fn mesh_phase_symmetry() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    for shape in [cosine(0.4), rect_shape(1.6, 0.6, 0.0), rect()] {
        for gamma in [0.1, 0.23, 0.41] {
            let a = GearTrain::from_drive(&with_shape(&case.model, shape.clone(), gamma));
            let b = GearTrain::from_drive(&with_shape(&case.model, shape.clone(), 1.0 - gamma));
            let sa = FloquetSystem::with_engaged(&a, &eng).unwrap();
            let sb = FloquetSystem::with_engaged(&b, &eng).unwrap();
            for rpm in [600.0, 640.0, 2100.0, 4300.0] {
                let ra = point(&sa, rpm, &opts, &mut ws).unwrap().spectral_radius;
                let rb = point(&sb, rpm, &opts, &mut ws).unwrap().spectral_radius;
                assert!(
                    (ra - rb).abs() <= 1e-10 * ra,
                    "{shape:?} γ = {gamma} {rpm}: {ra} vs {rb}"
                );
            }
        }
    }
}

/// κ = 0: Φ = exp(A T) of the constant state matrix, so the multipliers are exp(λ_i T) with
/// λ_i its eigenvalues (taken from the modal-damping eigen-solve of A, no integration):
/// 1e-10 relative to ρ; and the undamped constant-stiffness train is marginal (ρ = 1 to
/// rounding), never stable or unstable.
#[test]
fn constant_stiffness_closed_form_and_marginal() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let t = GearTrain::from_drive(&with_shape(&case.model, cosine(0.0), 0.0));
    let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
    let md = strutt_train::floquet::modal_damping(&sys).unwrap();
    assert_eq!(md.len(), 3);
    for rpm in [50.0, 640.0, 3333.0] {
        let r = analyze_system(&sys, rpm, &opts).unwrap();
        let mut want = vec![];
        for m in &md {
            want.push((m.eigenvalue * r.period).exp());
            want.push((m.eigenvalue.conj() * r.period).exp());
        }
        let d = mult_distance(&r.multipliers, &want).max(mult_distance(&want, &r.multipliers));
        assert!(d <= 1e-10, "{rpm}: {d:e}");
    }
    // Undamped: every mesh and worm damping 0.
    let mut u = t.clone();
    for m in &mut u.meshes {
        m.damping = 0.0;
    }
    for s in &mut u.springs {
        s.damping = 0.0;
    }
    let su = FloquetSystem::with_engaged(&u, &eng).unwrap();
    let mut ws = FloquetWorkspace::default();
    for i in 0..40 {
        let rpm = 20.0 + 250.0 * i as f64;
        let p = point(&su, rpm, &opts, &mut ws).unwrap();
        assert_eq!(p.verdict, Verdict::Marginal, "{rpm}: {p:?}");
        assert!((p.spectral_radius - 1.0).abs() <= 1e-9, "{rpm}: {p:?}");
        assert!(p.spectral_radius_error >= (p.spectral_radius - 1.0).abs());
    }
}
