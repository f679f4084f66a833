//! The exact contact dynamics of gear trains (strutt_train::contact) against independent
//! references: an event-located RK4 integration in physical coordinates (strutt-ode's RK4
//! step, its own contact law, events bisected), central differences of the period map,
//! energy conservation, the single-mesh exact piecewise flow of strutt-hb, and the linear
//! forced response of the train.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use serde::Deserialize;
use strutt_model::MeshStiffness;
use strutt_model::train::statics::ContactState;
use strutt_model::train::{GearTrain, TrainInput};
use strutt_ode::{Rk4, System};
use strutt_train::contact::{
    ContactModel, ContactOptions, ContactOrbit, DampingLaw, ShootingOptions, WalkMode,
    periodic_orbit, periodic_orbit_from,
};
use strutt_train::forced::{Engagement, ForcedOptions, forced_response};

fn robot_joint() -> GearTrain {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../reports/cases/robot_joint.toml"
    ))
    .unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    TrainInput::deserialize(v["train"].clone())
        .unwrap()
        .build()
        .unwrap()
}

/// The orbit at `rpm` continued down from 700 rpm in 20 rpm steps (the branch with contact
/// loss that the first Newton from the linear orbit finds at 700 rpm).
fn continued(train: &GearTrain, rpm: f64) -> ContactOrbit {
    let opts = ContactOptions::default();
    let mut guess: Option<Vec<f64>> = None;
    let mut s = 700.0;
    loop {
        let mut model = ContactModel::new(train, s, train.preload_magnitude(), &opts).unwrap();
        let o = periodic_orbit_from(
            train,
            &mut model,
            guess.as_deref(),
            &ShootingOptions::default(),
        )
        .unwrap();
        if s <= rpm {
            return o;
        }
        guess = Some(o.y0);
        s = (s - 20.0).max(rpm);
    }
}

/// The reference: M q'' = T + P p̂ − K_s q − C_s q' − Σ_m g_m F_m in physical coordinates,
/// F_m by the contact law written out here (working flank: u > 0 and k u + c u' > 0;
/// back flank: v = u + 2b < 0 and k v + c v' < 0; else 0), in a region (state and
/// stiffness of every mesh) that is held through each RK4 step; every change of region
/// (contact event or stiffness switch) is located by bisection on the step fraction.
struct Reference<'a> {
    train: &'a GearTrain,
    rpm: f64,
    preload: f64,
    region: Vec<(ContactState, f64)>,
}

impl Reference<'_> {
    fn mesh_u(&self, m: usize, t: f64, y: &[f64; 6]) -> (f64, f64) {
        let g = self.train.meshes[m].vector(3);
        let (e, de) = self.train.ste(m, self.rpm, t);
        let u = (0..3).map(|i| g[i] * y[i]).sum::<f64>() - e;
        let du = (0..3).map(|i| g[i] * y[3 + i]).sum::<f64>() - de;
        (u, du)
    }
    fn classify(&self, t: f64, y: &[f64; 6]) -> Vec<(ContactState, f64)> {
        (0..self.train.meshes.len())
            .map(|m| {
                let mesh = &self.train.meshes[m];
                let k = self.train.mesh_stiffness_at(m, self.rpm, t);
                let (u, du) = self.mesh_u(m, t, y);
                let v = u + mesh.clearance;
                let s = if u > 0.0 && k * u + mesh.damping * du > 0.0 {
                    ContactState::Contact
                } else if v < 0.0 && k * v + mesh.damping * du < 0.0 {
                    ContactState::BackFlank
                } else {
                    ContactState::Open
                };
                (s, k)
            })
            .collect()
    }
    fn force(&self, m: usize, t: f64, y: &[f64; 6]) -> f64 {
        let mesh = &self.train.meshes[m];
        let (s, k) = self.region[m];
        let (u, du) = self.mesh_u(m, t, y);
        match s {
            ContactState::Contact => k * u + mesh.damping * du,
            ContactState::BackFlank => k * (u + mesh.clearance) + mesh.damping * du,
            ContactState::Open => 0.0,
        }
    }
}

impl System<6> for Reference<'_> {
    fn period(&self) -> f64 {
        self.train.period_s(self.rpm)
    }
    fn rhs(&self, t: f64, y: &[f64; 6], dy: &mut [f64; 6]) {
        let ks = self.train.spring_stiffness();
        let cs = self.train.damping(&[false, false]);
        let q = self.train.constant_torque(self.preload);
        let mass = self.train.mass();
        let mut f = q;
        for i in 0..3 {
            for j in 0..3 {
                f[i] -= ks[i][j] * y[j] + cs[i][j] * y[3 + j];
            }
        }
        for m in 0..self.train.meshes.len() {
            let g = self.train.meshes[m].vector(3);
            let fm = self.force(m, t, y);
            for i in 0..3 {
                f[i] -= g[i] * fm;
            }
        }
        for i in 0..3 {
            dy[i] = y[3 + i];
            dy[3 + i] = f[i] / mass[i];
        }
    }
    fn jacobian(&self, _t: f64, _y: &[f64; 6], jac: &mut [[f64; 6]; 6]) {
        *jac = [[0.0; 6]; 6];
    }
}

/// One period of the reference from (q, q') with `steps` RK4 steps; returns the state at T
/// and the number of region changes.
fn reference_period(
    train: &GearTrain,
    rpm: f64,
    preload: f64,
    y0: [f64; 6],
    steps: usize,
) -> ([f64; 6], usize) {
    let t_end = train.period_s(rpm);
    let h = t_end / steps as f64;
    let mut sys = Reference {
        train,
        rpm,
        preload,
        region: vec![],
    };
    // The region at t = 0 (the stiffness just after 0).
    sys.region = sys.classify(0.0, &y0);
    let mut y = y0;
    let mut t = 0.0;
    let mut changes = 0;
    let mut out = [0.0; 6];
    for k in 0..steps {
        let t_next = (k + 1) as f64 * h;
        while t < t_next {
            let hh = t_next - t;
            Rk4::step(&sys, t, &y, hh, &mut out);
            if sys.classify(t_next, &out) == sys.region {
                y = out;
                t = t_next;
                break;
            }
            // Bisect the fraction θ at which the region changes (far end taken).
            let (mut a, mut b) = (0.0f64, 1.0f64);
            for _ in 0..100 {
                let c = 0.5 * (a + b);
                if c <= a || c >= b {
                    break;
                }
                Rk4::step(&sys, t, &y, c * hh, &mut out);
                if sys.classify(t + c * hh, &out) == sys.region {
                    a = c;
                } else {
                    b = c;
                }
            }
            Rk4::step(&sys, t, &y, b * hh, &mut out);
            y = out;
            t += b * hh;
            sys.region = sys.classify(t, &y);
            changes += 1;
        }
    }
    (y, changes)
}

/// (a) The exact periodic orbit is a fixed point of the independent event-located RK4
/// period map: Richardson-extrapolated RK4 (h ω_s = 0.02 and 0.01, fourth order, so the
/// extrapolated error is far below the tolerance) returns q(0), q'(0) after one period to
/// 1e-8 of the orbit's largest rotation and rate. At 480 rpm no mesh separates, at 700 rpm
/// mesh B separates for 42 % of the period, at 620 rpm (continued from 700) both meshes
/// separate and B strikes its back flank.
#[test]
fn exact_orbit_is_a_fixed_point_of_fine_rk4() {
    let train = robot_joint();
    let p = train.preload_magnitude();
    for (rpm, cont) in [(480.0, false), (700.0, false), (620.0, true)] {
        let o = if cont {
            continued(&train, rpm)
        } else {
            periodic_orbit(
                &train,
                rpm,
                p,
                &ContactOptions::default(),
                &ShootingOptions::default(),
            )
            .unwrap()
        };
        let model = ContactModel::new(&train, rpm, p, &ContactOptions::default()).unwrap();
        let y0: [f64; 6] = std::array::from_fn(|i| if i < 3 { o.q0[i] } else { o.qdot0[i - 3] });
        let n1 = (model.tau_period() / 0.02).ceil() as usize;
        let (ya, ca) = reference_period(&train, rpm, p, y0, n1);
        let (yb, cb) = reference_period(&train, rpm, p, y0, 2 * n1);
        assert_eq!(
            ca, cb,
            "{rpm}: region changes differ between the step sizes"
        );
        let qs = o.q0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let vs = o
            .qdot0
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(model.omega_s * qs * 1e-3);
        let mut worst = [0.0f64; 2];
        for i in 0..6 {
            let rich = (16.0 * yb[i] - ya[i]) / 15.0;
            let (err, scale) = if i < 3 {
                ((rich - o.q0[i]).abs(), qs)
            } else {
                ((rich - o.qdot0[i - 3]).abs(), vs)
            };
            worst[usize::from(i >= 3)] = worst[usize::from(i >= 3)].max(err / scale);
        }
        eprintln!(
            "(a) {rpm} rpm: {} events, B sep {:.3} back impacts {}, RK4 changes {ca}, |Δq|/q {:.2e}, |Δq'|/q' {:.2e}",
            o.events.len(),
            o.meshes[1].separation_fraction,
            o.meshes[1].back_impacts,
            worst[0],
            worst[1]
        );
        assert!(worst[0] <= 1e-8 && worst[1] <= 1e-8, "{rpm}: {worst:?}");
        if rpm == 700.0 {
            assert!(
                o.meshes[1].separation_fraction > 0.3,
                "B separates at 700 rpm"
            );
        }
        if rpm == 620.0 {
            assert!(o.meshes[1].back_impacts >= 1 && o.meshes[0].separation_fraction > 0.0);
        }
        if rpm == 480.0 {
            assert!(o.all_closed);
        }
    }
}

/// (b) The monodromy with the saltation matrices of the impacts equals central differences
/// of the event-located exact period map (step 1e-6 of the state's size: truncation
/// ≈ 1e-12, rounding ≈ 1e-10 of ‖Φ‖) to 1e-6 of ‖Φ‖, on orbits with impacts on both flanks.
#[test]
fn monodromy_with_saltation_equals_central_differences() {
    let train = robot_joint();
    let p = train.preload_magnitude();
    for rpm in [700.0, 620.0] {
        let o = continued(&train, rpm);
        let mut model = ContactModel::new(&train, rpm, p, &ContactOptions::default()).unwrap();
        let ns = model.state_dim();
        assert!(
            o.events.iter().any(|e| e.force_jump != 0.0),
            "an impact with a force jump"
        );
        let scale = o.y0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let eps = 1e-6 * scale;
        let mut fd = vec![0.0; ns * ns];
        for j in 0..ns {
            let mut yp = o.y0.clone();
            let mut ym = o.y0.clone();
            yp[j] += eps;
            ym[j] -= eps;
            let wp = model.walk(&yp, &WalkMode::Events, false, false).unwrap();
            let wm = model.walk(&ym, &WalkMode::Events, false, false).unwrap();
            assert_eq!(wp.events.len(), o.events.len());
            for i in 0..ns {
                fd[i * ns + j] = (wp.y[i] - wm.y[i]) / (2.0 * eps);
            }
        }
        let nrm = o.monodromy.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let err = (0..ns * ns).fold(0.0f64, |a, k| a.max((fd[k] - o.monodromy[k]).abs()));
        // Without the saltation the difference is of the order of c ‖ĝ‖²/ω_s.
        let w = model.walk(&o.y0, &WalkMode::Events, true, false).unwrap();
        assert_eq!(w.phi.as_ref().unwrap(), &o.monodromy);
        eprintln!(
            "(b) {rpm} rpm: {} events, ‖Φ‖ {nrm:.3e}, ‖Φ_fd − Φ‖/‖Φ‖ {:.2e}",
            o.events.len(),
            err / nrm
        );
        assert!(err <= 1e-6 * nrm, "{rpm}: {err:e} vs {nrm:e}");
    }
}

/// (c) Undamped, unforced, constant stiffness: the energy ½q'ᵀMq' + ½qᵀK_s q + Σ ½ k f(u)²
/// is conserved exactly by the flow (a contact change of an undamped mesh is continuous in
/// the force); measured after each of 40 periods with many impacts on both flanks of both
/// meshes, to 1e-10 of the energy (rounding of the closed form).
#[test]
fn energy_is_conserved_across_contact_changes() {
    let mut train = robot_joint();
    for m in &mut train.meshes {
        m.damping = 0.0;
        m.damping_ratio = 0.0;
        m.ste.clear();
        m.shape = MeshStiffness::Cosine {
            kappa: 0.0,
            phase: 0.0,
        };
        m.clearance = 2e-5;
    }
    for s in &mut train.springs {
        s.damping = 0.0;
    }
    train.torques.clear();
    train.preload = None;
    let rpm = 300.0;
    let mut model = ContactModel::new(&train, rpm, 0.0, &ContactOptions::default()).unwrap();
    let q = [0.0, 0.0, 0.0];
    let qd = [5.0, -4.0, 0.03];
    let mut y = model.state_of(&q, &qd);
    let energy = |model: &ContactModel, y: &[f64]| {
        let (q, qd) = model.physical(y);
        let mass = train.mass();
        let ks = train.spring_stiffness();
        let mut e = 0.0;
        for i in 0..3 {
            e += 0.5 * mass[i] * qd[i] * qd[i];
            for j in 0..3 {
                e += 0.5 * q[i] * ks[i][j] * q[j];
            }
        }
        for m in &train.meshes {
            let g = m.vector(3);
            let u: f64 = (0..3).map(|i| g[i] * q[i]).sum();
            let f = if u > 0.0 {
                u
            } else if u < -m.clearance {
                u + m.clearance
            } else {
                0.0
            };
            e += 0.5 * m.stiffness_mean * f * f;
        }
        e
    };
    let e0 = energy(&model, &y);
    let mut events = 0;
    let mut back = 0;
    let mut worst = 0.0f64;
    for _ in 0..40 {
        let w = model.walk(&y, &WalkMode::Events, false, false).unwrap();
        events += w.events.len();
        back += w
            .events
            .iter()
            .filter(|e| e.to == ContactState::BackFlank)
            .count();
        y = w.y;
        worst = worst.max((energy(&model, &y) - e0).abs() / e0);
    }
    eprintln!(
        "(c) {events} contact changes ({back} back-flank impacts) in 40 periods, |ΔE|/E {worst:.2e}"
    );
    assert!(events >= 100 && back >= 10, "{events} {back}");
    assert!(worst <= 1e-10, "{worst:e}");
}

/// (d) A one-mesh train between two torque-driven bodies with backlash b, under the viscous
/// damping law, is the single-mesh model x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η n²Ω² sin(nΩτ + ψ)
/// with x = u + b (l_c = 1 m), τ = ω_n t: the period map and monodromy from states that
/// separate, strike the back flank or stay closed, and the periodic orbit, equal strutt-hb's
/// exact piecewise flow (`PiecewiseMesh::walk`, an independent 2×2 closed form with its own
/// crossing location) to 1e-9.
#[test]
fn one_mesh_train_is_the_single_mesh_exact_flow() {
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
backlash = 2e-5
stiffness = { kind = "rectangular", contact_ratio = 1.6, stiffness_ratio = 0.7, phase = 0.4 }
ste = [{ order = 1, amplitude = 3e-5, phase = 0.3 }]
[[torque]]
name = "drive"
body = "pinion"
torque = 500
[[torque]]
name = "load"
body = "gear"
torque = -4000
"#;
    let train: GearTrain = toml::from_str::<TrainInput>(text).unwrap().build().unwrap();
    let mesh = &train.meshes[0];
    let b = mesh.clearance / 2.0;
    let me = mesh.equivalent_mass(&train.bodies);
    let wn = (mesh.stiffness_mean / me).sqrt();
    let fm = 500.0 / mesh.r_p;
    let opts = ContactOptions {
        damping: DampingLaw::Viscous,
        ..Default::default()
    };
    let mut worst = 0.0f64;
    for rpm in [150.0, 600.0, 1500.0] {
        let omega = train.scales().omega_from_rpm(rpm);
        let params = strutt_model::Params {
            zeta: mesh.damping_ratio,
            stiffness: mesh.shape.clone(),
            omega,
            fbar: fm / mesh.stiffness_mean,
            ste: mesh.ste.clone(),
            backlash: b,
        };
        let pm = strutt_hb::piecewise::PiecewiseMesh::new(&params).unwrap();
        let mut model = ContactModel::new(&train, rpm, 0.0, &opts).unwrap();
        assert!(
            (model.period_s * wn - 2.0 * std::f64::consts::PI / omega).abs()
                < 1e-12 * model.period_s * wn
        );
        let xs = fm / mesh.stiffness_mean;
        for x0 in [
            [b + xs, 0.0],
            [b + 3.0 * xs, 0.0],
            [-b - 2.0 * xs, 0.5 * xs],
            [0.0, 4.0 * xs],
        ] {
            // q with g·q = u = x − b (the free rotation is dropped by the model).
            // q with g·q = u + e(0) = x − b + e(0), g·q' = u' + e'(0).
            let s = mesh.flank.sign() * mesh.r_p;
            let (e0, de0) = train.ste(0, rpm, 0.0);
            let y = model.state_of(&[(x0[0] - b + e0) / s, 0.0], &[(x0[1] * wn + de0) / s, 0.0]);
            let w = model.walk(&y, &WalkMode::Events, true, false).unwrap();
            let (x1, phi_x) = pm.walk(omega, x0, true, |_| {}).unwrap();
            let (u, du) = model.deflection(0, model.tau_period(), &w.y);
            let scale = x0[0].abs().max(x0[1].abs()).max(xs);
            let e = ((u + b - x1[0]).abs()).max((du / wn - x1[1]).abs()) / scale;
            // Φ in (x, x'): x = ĝ r + b, x' = ĝ (ω_s / ω_n) r_τ.
            let (_, g1) = model.deflection(0, 0.0, &[0.0, 1.0]);
            let (g0, _) = model.deflection(0, 0.0, &[1.0, 0.0]);
            let e_ste = model.deflection(0, 0.0, &[0.0, 0.0]);
            let (g0, g1) = (g0 - e_ste.0, (g1 - e_ste.1) / wn);
            let phi = w.phi.unwrap();
            let d = [g0, g1];
            let mut ep = 0.0f64;
            let pn = phi_x.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            for i in 0..2 {
                for j in 0..2 {
                    ep = ep.max((d[i] * phi[i * 2 + j] / d[j] - phi_x[i][j]).abs() / pn);
                }
            }
            eprintln!(
                "(d) {rpm} rpm from {x0:?}: {} events, map {e:.2e}, Φ {ep:.2e}",
                w.events.len()
            );
            worst = worst.max(e).max(ep);
        }
        // The periodic orbit of this engine's shooting is a fixed point of the single-mesh
        // exact period map (whose own Newton stops at an absolute 1e-11, too coarse here).
        let o = periodic_orbit(&train, rpm, 0.0, &opts, &ShootingOptions::default()).unwrap();
        let (u, du) = model.deflection(0, 0.0, &o.y0);
        let xp = [u + b, du / wn];
        let (x1, _) = pm.walk(omega, xp, true, |_| {}).unwrap();
        let scale = xp[0].abs().max(xp[1].abs());
        let e = ((x1[0] - xp[0]).abs()).max((x1[1] - xp[1]).abs()) / scale;
        eprintln!(
            "(d) {rpm} rpm periodic orbit: {} events, separated {:.3}, back {:.3}: {e:.2e}",
            o.events.len(),
            o.meshes[0].separation_fraction,
            o.meshes[0].back_fraction
        );
        worst = worst.max(e);
    }
    assert!(worst <= 1e-9, "{worst:e}");
}

/// (e) Where no mesh separates the nonlinear orbit is the linear all-closed orbit of
/// `forced_response` (the exact piecewise flow of the linear engine, with its own particular
/// solutions): located force and deflection extrema and means to 1e-10.
#[test]
fn without_contact_loss_the_orbit_is_the_linear_forced_response() {
    let train = robot_joint();
    let p = train.preload_magnitude();
    for rpm in [20.0, 100.0, 480.0, 1000.0] {
        let o = periodic_orbit(
            &train,
            rpm,
            p,
            &ContactOptions::default(),
            &ShootingOptions::default(),
        )
        .unwrap();
        assert!(o.all_closed, "{rpm}");
        let f = forced_response(
            &train,
            rpm,
            p,
            Engagement::AllClosed,
            &ForcedOptions::default(),
        )
        .unwrap();
        let mut worst = 0.0f64;
        for (m, lin) in f.meshes.iter().enumerate() {
            let c = &o.meshes[m];
            let fs = lin.force.max.abs();
            let us = lin.deflection.max.abs();
            for (a, b, s) in [
                (c.force.max, lin.force.max, fs),
                (c.force.min, lin.force.min, fs),
                (c.force.mean, lin.force.mean, fs),
                (c.deflection.max, lin.deflection.max, us),
                (c.deflection.min, lin.deflection.min, us),
                (c.deflection.mean, lin.deflection.mean, us),
            ] {
                worst = worst.max((a - b).abs() / s);
            }
        }
        eprintln!("(e) {rpm} rpm: worst {worst:.2e}");
        assert!(worst <= 1e-10, "{rpm}: {worst:e}");
    }
}

/// The contact reports: contact forces never negative, fractions summing to 1, the
/// timeline covering the period, releases at zero force.
#[test]
fn contact_reports_are_consistent() {
    let train = robot_joint();
    let o = continued(&train, 620.0);
    for m in &o.meshes {
        assert!(m.force.min >= 0.0 && m.back_force.min >= 0.0, "{}", m.name);
        let sum = m.contact_fraction + m.separation_fraction + m.back_fraction;
        assert!((sum - 1.0).abs() < 1e-12, "{sum}");
        assert!(m.timeline[0].t0 == 0.0);
        assert!((m.timeline.last().unwrap().t1 - o.period_s).abs() < 1e-15 * o.period_s * 1e3);
        for w in m.timeline.windows(2) {
            assert!(w[0].t1 == w[1].t0 && w[0].state != w[1].state);
        }
    }
    let b = &o.meshes[1];
    assert!(b.back_force.max > 0.0 && b.separation_fraction > 0.0 && b.impacts >= 1);
    for e in &o.events {
        if e.from == ContactState::Contact {
            // A release: the force is continuous (zero) there.
            assert_eq!(e.force_jump, 0.0);
        }
        if e.from == ContactState::Open {
            assert!(e.force_jump.abs() > 0.0);
        }
    }
}
/// Continuation over speed: sweeping the all-closed branch up from 480 rpm, the first
/// contact change located by the sweep (bisection on the event count, to 1e-3 rpm) is where
/// the linear engine's required pre-load (`preload_at`, the exact superposition of the
/// all-closed orbits, an independent computation) equals the case's 25 N m: the orbit grazes
/// exactly when the pre-load stops being enough. Tolerance 0.01 N m (the required pre-load
/// changes by well under 10 N m per rpm there, over a 1e-3 rpm bracket).
#[test]
fn sweep_locates_the_loss_of_contact_where_the_preload_runs_out() {
    use strutt_train::contact::{Crossing, SweepOptions, continue_in_speed};
    let train = robot_joint();
    let p = train.preload_magnitude();
    let rpms: Vec<f64> = (0..=6).map(|i| 480.0 + 20.0 * i as f64).collect();
    let t0 = std::time::Instant::now();
    let br = continue_in_speed(
        &train,
        p,
        &rpms,
        None,
        &ContactOptions::default(),
        &ShootingOptions::default(),
        &SweepOptions::default(),
    )
    .unwrap();
    let first = br
        .crossings
        .iter()
        .find(|c| c.kind == Crossing::ContactChange)
        .expect("a contact change");
    let req = strutt_train::preload::preload_at(&train, first.rpm, &ForcedOptions::default())
        .unwrap()
        .required
        .unwrap();
    eprintln!(
        "sweep 480–600 rpm: {} points, {} crossings {:?}, stop {:?}, {:?}; first contact change at {:.4} rpm (±{:.1e}), required pre-load there {req:.6} N m (− case {:.2e})",
        br.points.len(),
        br.crossings.len(),
        br.crossings
            .iter()
            .map(|c| (c.kind, c.rpm))
            .collect::<Vec<_>>(),
        br.stop.as_ref().map(|s| (s.rpm, s.mu_nearest_one)),
        t0.elapsed(),
        first.rpm,
        first.width,
        req - p
    );
    assert!(first.width <= 1e-3);
    assert!((req - p).abs() <= 0.01, "{req} vs {p}");
}

/// Inside the hysteresis loop between the folds (617.2 and 629.6 rpm) two periodic orbits
/// coexist at 625 rpm: the branch continued up from the all-closed orbit at 600 rpm and the
/// branch continued down from 700 rpm. Both are fixed points of the independent RK4 period
/// map (as in (a), 1e-8), and they differ (B separated for different fractions).
#[test]
fn two_orbits_coexist_between_the_folds() {
    use strutt_train::contact::{SweepOptions, continue_in_speed};
    let train = robot_joint();
    let p = train.preload_magnitude();
    let up = continue_in_speed(
        &train,
        p,
        &[600.0, 610.0, 620.0, 625.0],
        None,
        &ContactOptions::default(),
        &ShootingOptions::default(),
        &SweepOptions::default(),
    )
    .unwrap();
    assert!(up.stop.is_none(), "{:?}", up.stop);
    let lower = up.points.last().unwrap().clone();
    let upper = continued(&train, 625.0);
    let fa = lower.meshes[1].separation_fraction;
    let fb = upper.meshes[1].separation_fraction;
    eprintln!("625 rpm: B separated {fa:.4} (from below) and {fb:.4} (from above)");
    assert!((fa - fb).abs() > 0.05, "{fa} {fb}");
    let model = ContactModel::new(&train, 625.0, p, &ContactOptions::default()).unwrap();
    for o in [&lower, &upper] {
        let y0: [f64; 6] = std::array::from_fn(|i| if i < 3 { o.q0[i] } else { o.qdot0[i - 3] });
        let n1 = (model.tau_period() / 0.02).ceil() as usize;
        let (ya, _) = reference_period(&train, 625.0, p, y0, n1);
        let (yb, _) = reference_period(&train, 625.0, p, y0, 2 * n1);
        let qs = o.q0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let vs = o
            .qdot0
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(model.omega_s * qs * 1e-3);
        for i in 0..6 {
            let rich = (16.0 * yb[i] - ya[i]) / 15.0;
            let (err, scale) = if i < 3 {
                ((rich - o.q0[i]).abs(), qs)
            } else {
                ((rich - o.qdot0[i - 3]).abs(), vs)
            };
            assert!(err <= 1e-8 * scale, "component {i}: {:e}", err / scale);
        }
    }
}

/// Pseudo-arclength continuation passes the folds: from the all-closed orbit at 600 rpm up
/// to 700 rpm the branch turns back at the fold where the natural-parameter up-sweep stops
/// (629.64 rpm) and forward again where the down-sweep stops (617.21 rpm), both within
/// 0.05 rpm (the natural sweeps stop within their last halved step, 10/2⁸ rpm, of the fold),
/// and ends on the orbit found directly at 700 rpm (1e-8).
#[test]
fn arclength_passes_the_folds() {
    use strutt_train::contact::{ArcOptions, continue_arclength};
    let train = robot_joint();
    let p = train.preload_magnitude();
    let t0 = std::time::Instant::now();
    let br = continue_arclength(
        &train,
        p,
        600.0,
        700.0,
        None,
        &ContactOptions::default(),
        &ShootingOptions::default(),
        &ArcOptions::default(),
    )
    .unwrap();
    let folds: Vec<f64> = br.folds.iter().map(|f| f.rpm).collect();
    eprintln!(
        "arclength 600→700 rpm: {} points, folds {folds:?}, stop {:?}, {:?}",
        br.points.len(),
        br.stop,
        t0.elapsed()
    );
    assert!(br.stop.is_none());
    // The up-sweep converged at 629.6362 rpm and failed 10/2⁸ rpm beyond; the down-sweep
    // converged at 617.2089 rpm: each fold lies within 0.05 rpm, on the far side.
    assert!(
        folds.iter().any(|f| (629.6312..629.6862).contains(f)),
        "{folds:?}"
    );
    assert!(
        folds.iter().any(|f| (617.1589..617.2139).contains(f)),
        "{folds:?}"
    );
    let last = br.points.last().unwrap();
    let direct = periodic_orbit(
        &train,
        last.rpm,
        p,
        &ContactOptions::default(),
        &ShootingOptions::default(),
    )
    .unwrap();
    let scale = direct.y0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let d = direct
        .y0
        .iter()
        .zip(&last.y0)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(
        last.rpm >= 700.0 && d <= 1e-8 * scale,
        "{} rpm: {:e}",
        last.rpm,
        d / scale
    );
}

/// Timing and coverage of a sweep over the robot joint's whole range (run with
/// `--ignored`): up and down in 10 rpm steps, prints the work and what was found.
#[test]
#[ignore]
fn sweep_whole_range_timing() {
    use strutt_train::contact::{SweepOptions, continue_in_speed};
    let train = robot_joint();
    let p = train.preload_magnitude();
    let up: Vec<f64> = (0..=98).map(|i| 20.0 + 10.0 * i as f64).collect();
    let down: Vec<f64> = up.iter().rev().copied().collect();
    for (name, rpms) in [("up", up), ("down", down)] {
        let t0 = std::time::Instant::now();
        let br = continue_in_speed(
            &train,
            p,
            &rpms,
            None,
            &ContactOptions::default(),
            &ShootingOptions::default(),
            &SweepOptions::default(),
        )
        .unwrap();
        let sep: Vec<(f64, f64)> = br
            .points
            .iter()
            .filter(|o| !o.all_closed)
            .map(|o| (o.rpm, o.meshes[1].separation_fraction))
            .collect();
        eprintln!(
            "{name}: {:?}, {} points, {} with contact loss (first {:?}, last {:?}), crossings {:?}, stop {:?}",
            t0.elapsed(),
            br.points.len(),
            sep.len(),
            sep.first(),
            sep.last(),
            br.crossings
                .iter()
                .map(|c| (c.kind, (c.rpm * 1000.0).round() / 1000.0))
                .collect::<Vec<_>>(),
            br.stop
        );
    }
    let t0 = std::time::Instant::now();
    let arc = strutt_train::contact::continue_arclength(
        &train,
        p,
        20.0,
        1000.0,
        None,
        &ContactOptions::default(),
        &ShootingOptions::default(),
        &strutt_train::contact::ArcOptions::default(),
    )
    .unwrap();
    let last = arc.points.last().unwrap();
    eprintln!(
        "arclength 20→1000: {:?}, {} points, last {:.2} rpm, folds {:?}, stop {:?}",
        t0.elapsed(),
        arc.points.len(),
        last.rpm,
        arc.folds.iter().map(|f| f.rpm).collect::<Vec<_>>(),
        arc.stop
    );
}
