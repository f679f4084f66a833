//! Tests of the train Floquet engine (`strutt_train::floquet`) against independent
//! references: the old drive kernel (`strutt_floquet::drive`), the single-mesh Floquet
//! result, closed forms, convergence between the exact piecewise and the smooth method, and
//! the workspace's classic RK4 (`strutt_ode::Rk4`) on the physical matrices.

use num_complex::Complex64;
use std::f64::consts::PI;
use std::path::Path;
use strutt_floquet::drive::analyze_drive;
use strutt_floquet::{FloquetOptions, Verdict};
use strutt_model::train::{GearTrain, TrainInput};
use strutt_model::{DriveCase, DriveModel, MeshStiffness};
use strutt_train::floquet::{
    DriveInstability, FloquetSystem, FloquetWorkspace, TongueKind, analyze_system, point,
};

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

/// The map kernel (`point`: fixed-size Francis QR) and the full analysis (faer) agree: ρ to
/// 1e-12 relative, the same verdict and instability type, on 60 points of the drive with
/// random γ, κ and speed.
#[test]
fn point_kernel_matches_analysis() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    let mut x: u64 = 7;
    let mut rnd = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..60 {
        let shape = if i % 2 == 0 {
            cosine(0.8 * rnd())
        } else {
            rect()
        };
        let t = GearTrain::from_drive(&with_shape(&case.model, shape, rnd()));
        let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
        let rpm = 100.0 + 6000.0 * rnd();
        let p = point(&sys, rpm, &opts, &mut ws).unwrap();
        let r = analyze_system(&sys, rpm, &opts).unwrap();
        assert!(
            (p.spectral_radius - r.spectral_radius).abs() <= 1e-12 * r.spectral_radius,
            "{i}: {} vs {}",
            p.spectral_radius,
            r.spectral_radius
        );
        assert_eq!(p.verdict, r.verdict, "{i}");
        assert_eq!(p.instability, r.instability, "{i}");
        assert!(p.spectral_radius_error > 0.0 && p.spectral_radius_error.is_finite());
    }
}

/// The exact piecewise monodromy of a rectangular wave against the smooth (Taylor) method on
/// its Fourier series truncated at J harmonics: the difference in ρ falls as J grows (the
/// series converges to the wave in L², so the monodromy, an integral of the stiffness,
/// converges; measured: third order in 1/J, 8× per doubling). Asserted: below 1e-8 of ρ at
/// J = 400, and at least 5× smaller at each doubling of J (second order or better).
#[test]
fn piecewise_exact_vs_truncated_series() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let wave = rect_shape(1.55, 0.6, 0.0);
    let exact_t = GearTrain::from_drive(&with_shape(&case.model, wave.clone(), 0.3));
    let exact_sys = FloquetSystem::with_engaged(&exact_t, &eng).unwrap();
    for rpm in [640.0, 1700.0] {
        let exact = analyze_system(&exact_sys, rpm, &opts)
            .unwrap()
            .spectral_radius;
        let mut errs = vec![];
        for j in [50usize, 100, 200, 400] {
            let series = MeshStiffness::Fourier {
                harmonics: wave.harmonics(j),
            };
            let t = GearTrain::from_drive(&with_shape(&case.model, series, 0.3));
            let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
            let r = analyze_system(&sys, rpm, &opts).unwrap().spectral_radius;
            errs.push((r - exact).abs() / exact);
        }
        eprintln!("{rpm} rpm: |Δρ|/ρ at J = 50, 100, 200, 400: {errs:?}");
        assert!(errs[3] < 1e-8, "{errs:?}");
        assert!(errs.windows(2).all(|w| w[1] * 5.0 <= w[0]), "{errs:?}");
    }
}

/// The physical system M q'' + C q' + K(t) q = 0 of a train, for the classic RK4 of
/// `strutt_ode` (state size S = 2 × bodies), in physical time with the state scaled to
/// (√m_i q_i, √m_i q̇_i / ω_ref) — a diagonal similarity that leaves the multipliers
/// unchanged and keeps the monodromy's entries of one size (unscaled, entries spanning
/// ω² ≈ 1e7 cost the eigenvalues 1e-8 of rounding).
struct Physical<'a> {
    train: &'a GearTrain,
    engaged: Vec<bool>,
    rpm: f64,
    mass: Vec<f64>,
    c: Vec<Vec<f64>>,
    omega_ref: f64,
}

impl<const S: usize> strutt_ode::System<S> for Physical<'_> {
    fn period(&self) -> f64 {
        self.train.period_s(self.rpm)
    }
    fn rhs(&self, t: f64, y: &[f64; S], dy: &mut [f64; S]) {
        let n = S / 2;
        let k = self.train.stiffness(&self.engaged, self.rpm, Some(t));
        let w = self.omega_ref;
        let q: Vec<f64> = (0..n).map(|i| y[i] / self.mass[i].sqrt()).collect();
        let qd: Vec<f64> = (0..n).map(|i| y[n + i] * w / self.mass[i].sqrt()).collect();
        for i in 0..n {
            let mut f = 0.0;
            for j in 0..n {
                f -= k[i][j] * q[j] + self.c[i][j] * qd[j];
            }
            // ẋ = ω_ref v, v̇ = √m q̈ / ω_ref with M q̈ = f.
            dy[i] = w * y[n + i];
            dy[n + i] = f / self.mass[i].sqrt() / w;
        }
    }
    fn jacobian(&self, _t: f64, _y: &[f64; S], jac: &mut [[f64; S]; S]) {
        *jac = [[0.0; S]; S];
    }
}

/// ρ of the RK4 monodromy with `steps` per period (multipliers by
/// `strutt_floquet::analyze_monodromy`, Liouville from the physical trace).
fn rk4_rho<const S: usize>(train: &GearTrain, engaged: &[bool], rpm: f64, steps: usize) -> f64 {
    let sys = Physical {
        train,
        engaged: engaged.to_vec(),
        rpm,
        mass: train.mass(),
        c: train.damping(engaged),
        omega_ref: train.scales().omega_ref,
    };
    let period = train.period_s(rpm);
    let h = period / steps as f64;
    let mut phi = vec![vec![0.0; S]; S];
    for col in 0..S {
        let mut y = [0.0; S];
        y[col] = 1.0;
        let mut out = [0.0; S];
        for i in 0..steps {
            strutt_ode::Rk4::step(&sys, i as f64 * h, &y, h, &mut out);
            y = out;
        }
        for r in 0..S {
            phi[r][col] = y[r];
        }
    }
    let tr: f64 = (0..S / 2).map(|i| sys.c[i][i] / sys.mass[i]).sum();
    strutt_floquet::analyze_monodromy(&phi, period, -period * tr, &FloquetOptions::default())
        .unwrap()
        .spectral_radius
}

/// RK4 with ω_max h ≤ `wh` (ω_max: the highest natural or mesh frequency), at n and 2n
/// steps: Richardson's extrapolation of the fourth-order method and its error estimate.
fn rk4_rho_extrapolated<const S: usize>(
    train: &GearTrain,
    engaged: &[bool],
    rpm: f64,
    wh: f64,
) -> (f64, f64) {
    let modes = strutt_model::train::modes::modes(train, engaged);
    let wmax = modes
        .iter()
        .map(|m| 2.0 * PI * m.frequency_hz)
        .fold(0.0, f64::max)
        .max(
            (0..train.meshes.len())
                .map(|m| train.mesh_omega(m, rpm))
                .fold(0.0, f64::max),
        );
    let n = ((wmax * train.period_s(rpm) / wh).ceil() as usize).max(8);
    let a = rk4_rho::<S>(train, engaged, rpm, n);
    let b = rk4_rho::<S>(train, engaged, rpm, 2 * n);
    (b + (b - a) / 15.0, 2.0 * (b - a).abs() / 15.0)
}

/// An independent cross-check of the whole engine: the classic RK4 of `strutt_ode` on the
/// physical matrices (no mass normalisation, no shift, no free-rotation reduction, physical
/// time), for 3 bodies (the drive, state size 6) and 4 bodies (the reducer, state size 8),
/// cosine meshes: ρ within the engine's δρ plus the extrapolated RK4's own error estimate.
#[test]
fn rk4_cross_check_three_and_four_bodies() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let drive = GearTrain::from_drive(&with_shape(&case.model, cosine(0.3), 0.3));
    let sys = FloquetSystem::with_engaged(&drive, &eng).unwrap();
    for rpm in [640.0, 2500.0] {
        let r = analyze_system(&sys, rpm, &opts).unwrap();
        let (rho, err) = rk4_rho_extrapolated::<6>(&drive, &eng, rpm, 0.01);
        let d = (rho - r.spectral_radius).abs();
        assert!(
            d <= r.spectral_radius_error + err + 1e-12,
            "drive {rpm}: {rho} vs {} ± {} (RK4 ± {err:e})",
            r.spectral_radius,
            r.spectral_radius_error
        );
    }
    let mut red = reducer();
    red.meshes[0].shape = cosine(0.25);
    red.meshes[1].shape = MeshStiffness::Cosine {
        kappa: 0.2,
        phase: 0.7,
    };
    let all = red.all_engaged();
    let sys = FloquetSystem::with_engaged(&red, &all).unwrap();
    for rpm in [4000.0, 9000.0] {
        let r = analyze_system(&sys, rpm, &opts).unwrap();
        let (rho, err) = rk4_rho_extrapolated::<8>(&red, &all, rpm, 0.02);
        let d = (rho - r.spectral_radius).abs();
        assert!(
            d <= r.spectral_radius_error + err + 1e-12,
            "reducer {rpm}: {rho} vs {} ± {} (RK4 ± {err:e})",
            r.spectral_radius,
            r.spectral_radius_error
        );
    }
}

/// A random three-body train: a pinion and a gear on grounded springs, an idler meshing with
/// both (two meshes, cycle counts 4 and 3 in the common period), cosine meshes with random
/// κ, shape phase and mesh phase, random damping (0 allowed).
#[allow(clippy::too_many_arguments)]
fn random_train(
    i: [f64; 3],
    k: [f64; 2],
    zeta: [f64; 2],
    kappa: [f64; 2],
    phase: [f64; 2],
    gamma: f64,
    ks: [f64; 2],
    zs: f64,
) -> GearTrain {
    let text = format!(
        r#"
[[body]]
name = "a"
inertia = {}
[[body]]
name = "idler"
inertia = {}
[[body]]
name = "b"
inertia = {}
[[mesh]]
name = "m1"
pinion = "a"
gear = "idler"
pinion_teeth = 20
gear_teeth = 40
module_mm = 2.0
mesh_stiffness = {}
damping_ratio = {}
[[mesh]]
name = "m2"
pinion = "idler"
gear = "b"
pinion_teeth = 30
gear_teeth = 45
module_mm = 2.0
mesh_stiffness = {}
damping_ratio = {}
phase = {gamma}
[[spring]]
name = "sa"
between = ["a", "ground"]
stiffness = {}
damping_ratio = {zs}
[[spring]]
name = "sb"
between = ["b", "ground"]
stiffness = {}
damping_ratio = {zs}
"#,
        i[0], i[1], i[2], k[0], zeta[0], k[1], zeta[1], ks[0], ks[1]
    );
    let mut t: GearTrain = toml::from_str::<TrainInput>(&text)
        .unwrap()
        .build()
        .unwrap();
    for m in 0..2 {
        t.meshes[m].shape = MeshStiffness::Cosine {
            kappa: kappa[m],
            phase: phase[m],
        };
    }
    t
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

    /// The verdict of random small trains is the one of ρ ± δρ (stable iff ρ + δρ < 1,
    /// unstable iff ρ − δρ > 1), δρ is positive and finite, and an independent RK4 ρ (the
    /// physical matrices, Richardson-extrapolated) lies within δρ plus the RK4's own error.
    #[test]
    fn verdict_consistent_and_rk4_within_error(
        i0 in 0.5f64..2.0, i1 in 0.2f64..1.0, i2 in 1.0f64..5.0,
        k0 in 0.5e8f64..2e8, k1 in 0.5e8f64..2e8,
        z0 in 0.0f64..0.05, z1 in 0.0f64..0.05,
        ka0 in 0.0f64..0.6, ka1 in 0.0f64..0.6,
        p0 in 0.0f64..6.3, p1 in 0.0f64..6.3, gamma in 0.0f64..1.0,
        s0 in 1e3f64..1e5, s1 in 1e3f64..1e5, zs in 0.0f64..0.05,
        om in 0.3f64..3.0,
    ) {
        let t = random_train(
            [i0 * 1e-2, i1 * 1e-2, i2 * 1e-2], [k0, k1], [z0, z1], [ka0, ka1], [p0, p1],
            gamma, [s0, s1], zs,
        );
        let eng = t.all_engaged();
        let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
        let rpm = t.scales().rpm_from_omega(om);
        let mut ws = FloquetWorkspace::default();
        let p = point(&sys, rpm, &FloquetOptions::default(), &mut ws).unwrap();
        let (rho, err) = (p.spectral_radius, p.spectral_radius_error);
        proptest::prop_assert!(err > 0.0 && err.is_finite());
        let want = if rho + err < 1.0 {
            Verdict::Stable
        } else if rho - err > 1.0 {
            Verdict::Unstable
        } else {
            Verdict::Marginal
        };
        proptest::prop_assert_eq!(p.verdict, want);
        proptest::prop_assert_eq!(p.instability.is_some(), p.verdict == Verdict::Unstable);
        let (rk, rk_err) = rk4_rho_extrapolated::<6>(&t, &eng, rpm, 0.02);
        proptest::prop_assert!(
            (rk - rho).abs() <= err + rk_err + 1e-12,
            "RK4 {} vs {} ± {} (RK4 ± {})", rk, rho, err, rk_err
        );
    }
}

/// Edges of the unstable interval nearest `centre` (rpm) in [lo, hi]: a scan of `n` points,
/// then bisection of each edge on the verdict to 1e-9 relative.
fn tongue_edges(
    sys: &FloquetSystem,
    centre: f64,
    lo: f64,
    hi: f64,
    n: usize,
) -> Option<(f64, f64)> {
    let opts = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    let mut unstable =
        |rpm: f64| point(sys, rpm, &opts, &mut ws).unwrap().verdict == Verdict::Unstable;
    let xs: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    let flags: Vec<bool> = xs.iter().map(|&x| unstable(x)).collect();
    let k = (0..n)
        .filter(|&i| flags[i])
        .min_by(|&a, &b| (xs[a] - centre).abs().total_cmp(&(xs[b] - centre).abs()))?;
    let (mut a, mut b) = (k, k);
    while a > 0 && flags[a - 1] {
        a -= 1;
    }
    while b + 1 < n && flags[b + 1] {
        b += 1;
    }
    let mut bisect = |mut inside: f64, mut outside: f64| {
        while (inside - outside).abs() > 1e-9 * inside {
            let mid = 0.5 * (inside + outside);
            if unstable(mid) {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    };
    let left = if a > 0 {
        bisect(xs[a], xs[a - 1])
    } else {
        xs[a]
    };
    let right = if b + 1 < n {
        bisect(xs[b], xs[b + 1])
    } else {
        xs[b]
    };
    Some((left, right))
}

/// Relative width of the primary n = 1 tongue of mode 0 in [0.9, 1.1] × its centre: the
/// measure of the unstable points of a 2001-point scan that the label assigns to it (other
/// tongues crossing the window, e.g. n = 7 of the pinion modes, are not counted).
fn bull_tongue_width(sys: &FloquetSystem) -> f64 {
    let opts = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    let centre = 2.0 * sys.modes[0].omega / sys.omega_of_rpm(1.0);
    let n = 2001;
    let step = 0.2 / (n - 1) as f64;
    let mut count = 0;
    for i in 0..n {
        let rpm = centre * (0.9 + step * i as f64);
        if point(sys, rpm, &opts, &mut ws).unwrap().verdict == Verdict::Unstable {
            let t = analyze_system(sys, rpm, &opts).unwrap().tongue.unwrap();
            if (t.kind, t.modes.as_slice(), t.order) == (TongueKind::Primary, &[0][..], 1) {
                count += 1;
            }
        }
    }
    count as f64 * step
}

/// The first-order mesh-phasing rule on the symmetric drive, undamped: the bull-gear mode
/// loads both meshes equally (by the exchange symmetry), so at γ = 1/2 the two meshes'
/// first harmonics cancel in its modal stiffness and its odd primary tongues lose their
/// first-order width. Measured: at γ = 0 the n = 1 tongue's width is first order in κ
/// (halving κ halves it: ratio in [1.7, 2.3]); at γ = 1/2 it is at most second order —
/// asserted: ≤ (γ = 0 width)² at κ = 0.2 and 0.4 (with a pure cosine the scan finds none:
/// the remaining couplings go through modes of the opposite symmetry and come in pairs, so
/// they cannot build an odd tongue either).
#[test]
fn mesh_phasing_suppresses_odd_primary_tongue() {
    let case = dual_case();
    let eng = case.engaged();
    let width = |gamma: f64, kappa: f64| {
        let mut t = GearTrain::from_drive(&with_shape(&case.model, cosine(kappa), gamma));
        for m in &mut t.meshes {
            m.damping = 0.0;
        }
        for s in &mut t.springs {
            s.damping = 0.0;
        }
        bull_tongue_width(&FloquetSystem::with_engaged(&t, &eng).unwrap())
    };
    let (w01, w02, w04) = (width(0.0, 0.1), width(0.0, 0.2), width(0.0, 0.4));
    let (h02, h04) = (width(0.5, 0.2), width(0.5, 0.4));
    eprintln!("γ = 0: κ 0.1, 0.2, 0.4 → {w01}, {w02}, {w04}; γ = ½: κ 0.2, 0.4 → {h02}, {h04}");
    assert!((1.7..=2.3).contains(&(w02 / w01)), "{w01} {w02}");
    assert!(
        w01 > 0.0 && h02 <= w02 * w02 && h04 <= w04 * w04,
        "{h02} {h04}"
    );
}

/// Issue 22: an unstable point just inside the entering edge of the bull-gear mode's primary
/// tongue (the drive with κ = 0.3, ζ_m = 0.05, γ = 0: the edge at 612.9 rpm) is labelled with
/// the tongue it is in — primary, mode 0, n = 1 — where the old nearest-centre rule said
/// "primary n = 7 of mode 1". That it is in that tongue is checked by brute force: every
/// point between it and the tongue's centre is unstable (one connected region).
#[test]
fn label_names_the_tongue_the_point_is_in() {
    let case = dual_case();
    let eng = case.engaged();
    let t = GearTrain::from_drive(&with_shape(&case.model, cosine(0.3), 0.0));
    let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
    let centre = 2.0 * sys.modes[0].omega / sys.omega_of_rpm(1.0);
    let (left, _) = tongue_edges(&sys, centre, 560.0, 720.0, 161).expect("the tongue");
    assert!((left - 612.9).abs() < 0.05, "edge {left}");
    let inside = left * (1.0 + 1e-4);
    let opts = FloquetOptions::default();
    let r = analyze_system(&sys, inside, &opts).unwrap();
    assert_eq!(r.verdict, Verdict::Unstable);
    let tongue = r.tongue.clone().expect("label");
    assert_eq!(
        (tongue.kind, tongue.modes.clone(), tongue.order),
        (TongueKind::Primary, vec![0], 1),
        "{tongue:?} at {inside} rpm"
    );
    assert_eq!(r.instability, Some(DriveInstability::Flip));
    assert!((tongue.centre_rpm - centre).abs() < 1e-9 * centre);
    let mut ws = FloquetWorkspace::default();
    for k in 0..=40 {
        let rpm = inside + (centre - inside) * k as f64 / 40.0;
        let p = point(&sys, rpm, &opts, &mut ws).unwrap();
        assert_eq!(p.verdict, Verdict::Unstable, "{rpm} rpm");
    }
    // The old nearest-centre rule: the defect this label fixes.
    let old = strutt_floquet::drive::label_tongue(
        DriveInstability::Flip,
        sys.omega_of_rpm(inside),
        &sys.modes.iter().map(|m| m.omega).collect::<Vec<_>>(),
    )
    .unwrap();
    assert_eq!((old.modes, old.order), (vec![1], 7));
}

/// Work guards: a speed whose period needs more Taylor steps than the cap is refused before
/// any integration, naming the quantity, the bound and the speed at which it fits; a speed
/// that is not finite and positive is refused naming `rpm`.
#[test]
fn work_guards() {
    let case = dual_case();
    let eng = case.engaged();
    let opts = FloquetOptions::default();
    let t = GearTrain::from_drive(&with_shape(&case.model, cosine(0.1), 0.0));
    let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
    let start = std::time::Instant::now();
    let e = analyze_system(&sys, 1e-9, &opts).unwrap_err().to_string();
    assert!(start.elapsed().as_secs_f64() < 1.0);
    assert!(
        e.contains("Taylor steps") && e.contains("cap") && e.contains("rpm ≥"),
        "{e}"
    );
    for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        let e = analyze_system(&sys, bad, &opts).unwrap_err().to_string();
        assert!(e.contains("`rpm`"), "{e}");
    }
    // Rectangular: the exponentials' squarings are bounded too.
    let r = GearTrain::from_drive(&with_shape(&case.model, rect(), 0.0));
    let sr = FloquetSystem::with_engaged(&r, &eng).unwrap();
    let e = analyze_system(&sr, 1e-30, &opts).unwrap_err().to_string();
    assert!(e.contains("squarings"), "{e}");
}

/// Modal damping: the one-mesh train's only mode has exactly the mesh's damping ratio
/// (ζ = c / (2 sqrt(k̄ m_e)), 1e-12); on the drive with stiffness-proportional damping
/// (c = α k for every mesh and spring, so C = α K̄) every mode has the closed form
/// ζ_i = α ω_i / 2 (1e-10), and each eigenvector matches one undamped mode.
#[test]
fn modal_damping_ratios() {
    let case = dual_case();
    let eng = case.engaged();
    let mut t = GearTrain::from_drive(&case.model);
    let alpha = 2e-5;
    for m in &mut t.meshes {
        m.damping = alpha * m.stiffness_mean;
    }
    for s in &mut t.springs {
        s.damping = alpha * s.stiffness;
    }
    let sys = FloquetSystem::with_engaged(&t, &eng).unwrap();
    let md = strutt_train::floquet::modal_damping(&sys).unwrap();
    assert_eq!(md.len(), 3);
    for (i, a) in md.iter().enumerate() {
        let want = alpha * 2.0 * PI * sys.modes[i].frequency_hz / 2.0;
        assert_eq!(a.mode, i);
        assert!((a.zeta - want).abs() < 1e-10, "{a:?} vs {want}");
        assert!(a.match_share > 1.0 - 1e-9, "{a:?}");
    }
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
damping_ratio = 0.07
"#;
    let one: GearTrain = toml::from_str::<TrainInput>(text).unwrap().build().unwrap();
    let s1 = FloquetSystem::with_engaged(&one, &[true]).unwrap();
    let md = strutt_train::floquet::modal_damping(&s1).unwrap();
    assert_eq!(md.len(), 1);
    assert!((md[0].zeta - 0.07).abs() < 1e-12, "{md:?}");
}
