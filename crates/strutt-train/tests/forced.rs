//! The train's periodic forced response against independent references: the old drive's
//! harmonic balance on a cosine mesh, a fine RK4 integration with Richardson extrapolation
//! on a rectangular mesh, the single-mesh exact piecewise orbit, and dense sampling.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use strutt_model::MeshStiffness;
use strutt_model::drive::{DriveData, DriveModel, MeshOverride};
use strutt_model::params::Harmonic;
use strutt_model::train::GearTrain;
use strutt_model::train::statics::ContactState;
use strutt_train::forced::{
    Engagement, ForcedOptions, LoadCase, Method, PeriodicOrbit, Quantity, forced_response,
};

pub fn drive_data(shape: MeshStiffness, phase: f64) -> DriveData {
    DriveData {
        pinion_teeth: 24,
        gear_teeth: 192,
        module_mm: 6.0,
        pressure_angle_deg: 20.0,
        pinion_inertia: None,
        pinion_a_inertia: Some(3.255e-2),
        pinion_b_inertia: Some(2.5e-2),
        gear_inertia: 46.101,
        mesh_stiffness: Some(1e8),
        stiffness: Some(shape),
        mesh_damping_ratio: Some(0.05),
        mesh_phase: Some(phase),
        pinion_angle_deg: None,
        worm_stiffness: 5e5,
        worm_damping_ratio: 0.02,
        preload_torque: 100.0,
        load_torque: 1000.0,
        ste: vec![
            Harmonic {
                order: 1,
                amplitude: 5e-6,
                phase: 0.2,
            },
            Harmonic {
                order: 2,
                amplitude: 1.5e-6,
                phase: -0.7,
            },
        ],
        backlash: Some(5e-5),
        pinion_speed_rpm: Some(60.0),
        mesh_a: None,
        mesh_b: Some(MeshOverride {
            mesh_stiffness: Some(8e7),
            ..Default::default()
        }),
    }
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

/// Cosine meshes: the train's harmonic balance reproduces the old drive's harmonic balance
/// (an independent implementation on the hand-built 3×3 drive, exact to 1e-14) — mesh-force
/// extremes, means, and the superposition parts — to 1e-8 of the force scale. The old drive
/// locates extrema by sampling plus refinement, the new one by root finding; both exact.
#[test]
fn cosine_drive_matches_old_harmonic_balance() {
    let shape = MeshStiffness::Cosine {
        kappa: 0.1,
        phase: 0.3,
    };
    let d: DriveModel = drive_data(shape, 0.3).build().unwrap();
    let train = GearTrain::from_drive(&d);
    let opts = ForcedOptions::default();
    for rpm in [20.0, 60.0, 130.0, 210.0] {
        let old = strutt_sim::drive_hb::hb_parts(&d, rpm).unwrap();
        let old_stats = old.force_stats(d.preload_torque);
        let new =
            forced_response(&train, rpm, d.preload_torque, Engagement::AllClosed, &opts).unwrap();
        assert!(matches!(new.method, Method::HarmonicBalance { .. }));
        let scale = old_stats[0].max.abs().max(old_stats[1].max.abs());
        for c in 0..2 {
            let f = &new.meshes[c].force;
            let o = &old_stats[c];
            assert!(
                rel(f.max, o.max, scale) < 1e-8,
                "{rpm} max {} {}",
                f.max,
                o.max
            );
            assert!(
                rel(f.min, o.min, scale) < 1e-8,
                "{rpm} min {} {}",
                f.min,
                o.min
            );
            assert!(
                rel(f.mean, o.mean, scale) < 1e-10,
                "{rpm} mean {} {}",
                f.mean,
                o.mean
            );
        }
    }
}

/// The exact piecewise flow agrees with the harmonic balance where both apply: a constant
/// stiffness (κ = 0) is piecewise (one piece) and its STE response is a finite Fourier
/// series; the two engines share only the model reduction (to 1e-11 of the force scale).
#[test]
fn constant_mesh_piecewise_equals_harmonic_balance() {
    let d: DriveModel = drive_data(MeshStiffness::constant(), 0.3).build().unwrap();
    let train = GearTrain::from_drive(&d);
    let opts = ForcedOptions::default();
    let rpm = 150.0;
    let exact = forced_response(&train, rpm, 100.0, Engagement::AllClosed, &opts).unwrap();
    assert!(matches!(exact.method, Method::ExactPiecewise { .. }));
    // A tiny cosine variation forces harmonic balance; its effect is O(κ) = 1e-12.
    let mut t2 = train.clone();
    for m in &mut t2.meshes {
        m.shape = MeshStiffness::Cosine {
            kappa: 1e-13,
            phase: 0.0,
        };
    }
    let hb = forced_response(&t2, rpm, 100.0, Engagement::AllClosed, &opts).unwrap();
    assert!(matches!(hb.method, Method::HarmonicBalance { .. }));
    let scale = exact.meshes[0].force.max.abs();
    for c in 0..2 {
        let (a, b) = (&exact.meshes[c].force, &hb.meshes[c].force);
        assert!(rel(a.max, b.max, scale) < 1e-11, "{} {}", a.max, b.max);
        assert!(rel(a.min, b.min, scale) < 1e-11, "{} {}", a.min, b.min);
        assert!(rel(a.mean, b.mean, scale) < 1e-11, "{} {}", a.mean, b.mean);
    }
}

/// Golden-section maximum of f on [a, b] (an independent refinement of a sample).
fn golden_max(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..100 {
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        }
    }
    f1.max(f2)
}

/// Dense sampling (2·10⁵ samples a period) never exceeds the located extremes; the best
/// sample, refined by golden section on its two neighbouring spacings, agrees with the
/// located extreme to 1e-9 where the signal is smooth (cosine mesh). On the rectangular
/// drive an extreme can sit at a stiffness jump (a one-sided limit, approached at first
/// order in the spacing), so there the agreement asked is 1e-4, and the samples include
/// the free ringing after every jump.
#[test]
fn no_sample_beyond_the_located_extremes() {
    let rect = MeshStiffness::Rectangular {
        contact_ratio: 1.6,
        stiffness_ratio: 0.7,
        phase: 0.3,
    };
    for (shape, rpm, agree) in [
        (rect.clone(), 40.0, 1e-4),
        (rect, 180.0, 1e-4),
        (
            MeshStiffness::Cosine {
                kappa: 0.2,
                phase: 0.0,
            },
            90.0,
            1e-9,
        ),
    ] {
        let d: DriveModel = drive_data(shape, 0.37).build().unwrap();
        let train = GearTrain::from_drive(&d);
        let case = LoadCase {
            torque: train.constant_torque(100.0),
            kinematic: true,
        };
        let orbit = PeriodicOrbit::solve(
            &train,
            rpm,
            &[ContactState::Contact; 2],
            &[case],
            &ForcedOptions::default(),
        )
        .unwrap();
        let n = 200_000;
        let dt = orbit.period_s / n as f64;
        for q in [
            Quantity::MeshForce(0),
            Quantity::MeshForce(1),
            Quantity::MeshDeflection(1),
            Quantity::BodyAngle(2),
        ] {
            let sig = orbit.signal(q, &[1.0]);
            let ex = sig.extrema();
            let (mut smin, mut smax) = ((f64::INFINITY, 0.0), (f64::NEG_INFINITY, 0.0));
            for i in 0..n {
                let t = dt * i as f64;
                let v = sig.value(t);
                if v < smin.0 {
                    smin = (v, t);
                }
                if v > smax.0 {
                    smax = (v, t);
                }
            }
            let scale = ex.max.abs().max(ex.min.abs());
            assert!(
                smax.0 <= ex.max + 1e-12 * scale,
                "{q:?} {} > {}",
                smax.0,
                ex.max
            );
            assert!(
                smin.0 >= ex.min - 1e-12 * scale,
                "{q:?} {} < {}",
                smin.0,
                ex.min
            );
            let wrap = |t: f64| t.rem_euclid(orbit.period_s);
            let rmax = golden_max(&|t| sig.value(wrap(t)), smax.1 - dt, smax.1 + dt);
            let rmin = -golden_max(&|t| -sig.value(wrap(t)), smin.1 - dt, smin.1 + dt);
            assert!(
                rmax <= ex.max + 1e-12 * scale,
                "{q:?} refined {rmax} > {}",
                ex.max
            );
            assert!(
                rmin >= ex.min - 1e-12 * scale,
                "{q:?} refined {rmin} < {}",
                ex.min
            );
            assert!((ex.max - rmax) < agree * scale, "{q:?} {} {rmax}", ex.max);
            assert!((rmin - ex.min) < agree * scale, "{q:?} {} {rmin}", ex.min);
        }
    }
}

/// The drive's linear system on one constant-stiffness segment for RK4: the six columns of
/// the monodromy and the particular solution, y ∈ R⁴² (6 + 36), q'' = M⁻¹(Q − C q' − K q).
struct SegmentSystem<'a> {
    train: &'a GearTrain,
    rpm: f64,
    k: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    k_mesh: Vec<f64>,
    preload: f64,
}

impl strutt_ode::System<42> for SegmentSystem<'_> {
    fn period(&self) -> f64 {
        self.train.period_s(self.rpm)
    }
    fn rhs(&self, t: f64, y: &[f64; 42], dy: &mut [f64; 42]) {
        let m = self.train.mass();
        // Q(t) = T + P p̂ + Σ g (k e + c e') with the segment's k.
        let mut q = self.train.constant_torque(self.preload);
        for (c, mesh) in self.train.meshes.iter().enumerate() {
            let (e, de) = self.train.ste(c, self.rpm, t);
            let g = mesh.vector(3);
            for i in 0..3 {
                q[i] += g[i] * (self.k_mesh[c] * e + mesh.damping * de);
            }
        }
        for b in 0..7 {
            let o = 6 * b;
            for i in 0..3 {
                dy[o + i] = y[o + 3 + i];
                let mut s = if b == 6 { q[i] } else { 0.0 };
                for j in 0..3 {
                    s -= self.k[i][j] * y[o + j] + self.c[i][j] * y[o + 3 + j];
                }
                dy[o + 3 + i] = s / m[i];
            }
        }
    }
    fn jacobian(&self, _t: f64, _y: &[f64; 42], jac: &mut [[f64; 42]; 42]) {
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
}

/// Periodic state (q, q') at t = 0 by RK4 with `scale` × the base step counts on each
/// constant-stiffness segment (steps end on every stiffness switch, so RK4 keeps its order).
fn rk4_periodic_state(train: &GearTrain, rpm: f64, preload: f64, scale: usize) -> [f64; 6] {
    let t_per = train.period_s(rpm);
    // Switches of the rectangular waves: θ = ω t − 2πγ at the double-contact edges −φ ± π(ε−1).
    let mut breaks = vec![0.0, t_per];
    for (c, mesh) in train.meshes.iter().enumerate() {
        let MeshStiffness::Rectangular {
            contact_ratio,
            phase,
            ..
        } = mesh.shape
        else {
            panic!("rectangular meshes only")
        };
        let w = train.mesh_omega(c, rpm);
        let half = std::f64::consts::PI * (contact_ratio - 1.0);
        for th in [-phase - half, -phase + half] {
            breaks.push(((th + 2.0 * std::f64::consts::PI * mesh.phase) / w).rem_euclid(t_per));
        }
    }
    breaks.sort_by(f64::total_cmp);
    let mut y = [0.0; 42];
    for i in 0..6 {
        y[6 * i + i] = 1.0;
    }
    let c = train.damping(&[true, true]);
    for w in breaks.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        if tb - ta <= 1e-15 * t_per {
            continue;
        }
        let mid = 0.5 * (ta + tb);
        let sys = SegmentSystem {
            train,
            rpm,
            k: train.stiffness(&[true, true], rpm, Some(mid)),
            c: c.clone(),
            k_mesh: (0..2)
                .map(|m| train.mesh_stiffness_at(m, rpm, mid))
                .collect(),
            preload,
        };
        let n = ((64.0 * (tb - ta) / t_per).ceil() as usize).max(1) * scale;
        let h = (tb - ta) / n as f64;
        let mut out = [0.0; 42];
        for s in 0..n {
            strutt_ode::Rk4::step(&sys, ta + s as f64 * h, &y, h, &mut out);
            y = out;
        }
    }
    // y₀ = (I − Φ)⁻¹ y_p(T) by Gaussian elimination.
    let mut a = [[0.0; 7]; 6];
    for r in 0..6 {
        for col in 0..6 {
            a[r][col] = f64::from(u8::from(r == col)) - y[6 * col + r];
        }
        a[r][6] = y[36 + r];
    }
    for k in 0..6 {
        let p = (k..6)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap();
        a.swap(k, p);
        for i in k + 1..6 {
            let f = a[i][k] / a[k][k];
            for j in k..7 {
                a[i][j] -= f * a[k][j];
            }
        }
    }
    let mut x = [0.0; 6];
    for k in (0..6).rev() {
        let mut s = a[k][6];
        for j in k + 1..6 {
            s -= a[k][j] * x[j];
        }
        x[k] = s / a[k][k];
    }
    x
}

/// Rectangular meshes: the exact flow against an independent RK4 integration (the
/// workspace's `strutt_ode::Rk4` on the physical 6-state system, steps ending on every
/// stiffness switch). The RK4 error falls 16-fold per halving of the step (fourth order,
/// measured ratios in [14.5, 17] once asymptotic), and the Richardson extrapolation (16 y_{h/2} − y_h)/15 of
/// the two finest runs agrees with the exact body rotations and mesh forces at t = 0 to 1e-8.
#[test]
fn rectangular_exact_matches_richardson_rk4() {
    let d: DriveModel = drive_data(
        MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.7,
            phase: 0.3,
        },
        0.37,
    )
    .build()
    .unwrap();
    let train = GearTrain::from_drive(&d);
    let (rpm, preload) = (70.0, 100.0);
    let case = LoadCase {
        torque: train.constant_torque(preload),
        kinematic: true,
    };
    let orbit = PeriodicOrbit::solve(
        &train,
        rpm,
        &[ContactState::Contact; 2],
        &[case],
        &ForcedOptions::default(),
    )
    .unwrap();
    let exact_q: Vec<f64> = (0..3)
        .map(|i| orbit.value(Quantity::BodyAngle(i), &[1.0], 0.0))
        .collect();
    let exact_f: Vec<f64> = (0..2)
        .map(|c| orbit.value(Quantity::MeshForce(c), &[1.0], 0.0))
        .collect();
    // Mesh forces at t = 0 from an RK4 state, with the first segment's stiffness.
    let forces = |y: &[f64; 6]| -> Vec<f64> {
        (0..2)
            .map(|c| {
                let m = &train.meshes[c];
                let g = m.vector(3);
                let (e, de) = train.ste(c, rpm, 0.0);
                let u: f64 = (0..3).map(|i| g[i] * y[i]).sum::<f64>() - e;
                let du: f64 = (0..3).map(|i| g[i] * y[3 + i]).sum::<f64>() - de;
                train.mesh_stiffness_at(c, rpm, 1e-12) * u + m.damping * du
            })
            .collect()
    };
    let runs: Vec<[f64; 6]> = [8, 16, 32, 64]
        .iter()
        .map(|&s| rk4_periodic_state(&train, rpm, preload, s))
        .collect();
    let qscale = exact_q.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let errs: Vec<f64> = runs
        .iter()
        .map(|y| (0..3).fold(0.0f64, |a, i| a.max((y[i] - exact_q[i]).abs())) / qscale)
        .collect();
    // 8 × the base counts is pre-asymptotic (ratio 13.6); the finer ratios approach 16.
    for w in errs.windows(2).skip(1) {
        let ratio = w[0] / w[1];
        assert!((14.5..17.0).contains(&ratio), "order: errors {errs:?}");
    }
    let (y1, y2) = (&runs[2], &runs[3]);
    let rich: [f64; 6] = std::array::from_fn(|i| (16.0 * y2[i] - y1[i]) / 15.0);
    for i in 0..3 {
        assert!(
            (rich[i] - exact_q[i]).abs() <= 1e-8 * qscale,
            "q{i}: {} vs {}",
            rich[i],
            exact_q[i]
        );
    }
    let fr = forces(&rich);
    for c in 0..2 {
        assert!(
            (fr[c] - exact_f[c]).abs() <= 1e-8 * exact_f[c].abs(),
            "F{c}: {} vs {}",
            fr[c],
            exact_f[c]
        );
    }
}

/// A one-mesh train between two torque-driven bodies (free rotation left out) reduces to the
/// single-mesh model x'' + 2ζx' + k(Ωτ) x = F̄ (x = u / 1 m, τ = ω_n t, F̄ = F_m / k_m): the
/// periodic state at t = 0 equals the single-mesh exact piecewise orbit of strutt-hb
/// (`PiecewiseMesh::linear_orbit`, an independent 2×2 closed-form flow) to 1e-10.
#[test]
fn one_mesh_train_is_the_single_mesh_exact_orbit() {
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
stiffness = { kind = "rectangular", contact_ratio = 1.6, stiffness_ratio = 0.7, phase = 0.4 }
[[torque]]
name = "drive"
body = "pinion"
torque = 500
[[torque]]
name = "load"
body = "gear"
torque = -4000
"#;
    let train: GearTrain = toml::from_str::<strutt_model::train::TrainInput>(text)
        .unwrap()
        .build()
        .unwrap();
    let mesh = &train.meshes[0];
    let me = mesh.equivalent_mass(&train.bodies);
    let wn = (mesh.stiffness_mean / me).sqrt();
    let fm = 500.0 / mesh.r_p;
    for rpm in [30.0, 200.0, 900.0] {
        let omega = train.scales().omega_from_rpm(rpm);
        let params = strutt_model::Params {
            zeta: mesh.damping_ratio,
            stiffness: mesh.shape.clone(),
            omega,
            fbar: fm / mesh.stiffness_mean,
            ste: vec![],
            backlash: 0.0,
        };
        let pm = strutt_hb::piecewise::PiecewiseMesh::new(&params).unwrap();
        let x0 = pm.linear_orbit(omega).unwrap();
        let case = LoadCase {
            torque: train.constant_torque(0.0),
            kinematic: true,
        };
        let orbit = PeriodicOrbit::solve(
            &train,
            rpm,
            &[ContactState::Contact],
            &[case],
            &ForcedOptions::default(),
        )
        .unwrap();
        let u = orbit.value(Quantity::MeshDeflection(0), &[1.0], 0.0);
        let f = orbit.value(Quantity::MeshForce(0), &[1.0], 0.0);
        let k0 = train.mesh_stiffness_at(0, rpm, 0.0);
        let du = (f - k0 * u) / mesh.damping;
        assert!(
            (u - x0[0]).abs() <= 1e-10 * x0[0].abs(),
            "{rpm}: u {u} vs {}",
            x0[0]
        );
        let scale = x0[1].abs().max(1e-3 * x0[0].abs());
        assert!(
            (du / wn - x0[1]).abs() <= 1e-8 * scale,
            "{rpm}: u' {} vs {}",
            du / wn,
            x0[1]
        );
    }
}
