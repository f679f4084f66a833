//! Pre-load sizing on the train against independent references: the old drive's harmonic
//! balance on a cosine mesh, the exact affine decomposition, empty bands with edges, grid
//! and thread-count independence, and the robot-joint drive of the design issue.

use strutt_model::MeshStiffness;
use strutt_model::drive::{DriveData, DriveModel, MeshOverride};
use strutt_model::params::Harmonic;
use strutt_model::train::GearTrain;
use strutt_model::train::statics::ContactState;
use strutt_train::forced::{ForcedOptions, LoadCase, PeriodicOrbit, Quantity};
use strutt_train::preload::{
    Criterion, Feasibility, PhaseAxis, PreloadOptions, preload_at, preload_map, preload_sweep,
};

fn drive_data(shape: MeshStiffness) -> DriveData {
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
        mesh_phase: Some(0.3),
        pinion_angle_deg: None,
        worm_stiffness: 5e5,
        worm_damping_ratio: 0.02,
        preload_torque: 100.0,
        load_torque: 1000.0,
        ste: vec![Harmonic {
            order: 1,
            amplitude: 5e-6,
            phase: 0.2,
        }],
        backlash: Some(5e-5),
        pinion_speed_rpm: Some(60.0),
        mesh_a: None,
        mesh_b: Some(MeshOverride {
            mesh_stiffness: Some(8e7),
            ..Default::default()
        }),
    }
}

/// The robot-joint drive of the design issue: 17/136 teeth, module 3, rectangular mesh
/// ε = 1.55 with 25 % peak-to-peak variation, k_m = 4.4e8 / 2.6e8 N/m, pinions 0.012 / 0.009
/// kg m², worm stages 1.5e5 N m/rad, 25 N m pre-load, 380 N m load, pinions 75° apart.
/// The bull gear + output inertia is not in the issue; 6.0 kg m² puts the lowest mode at
/// 205.76 Hz, the 205.8 Hz mode (2.0 kg m² would put it at 330 Hz, with no empty
/// band below 1000 rpm). ASSUMED: mesh damping ratio 0.04, worm damping ratio 0.03 (the
/// issue's "4 % and 3 %"), no STE.
pub fn robot_joint() -> GearTrain {
    let eps = 1.55;
    let r = strutt_model::physical::ratio_from_variation(eps, 0.25);
    let d = DriveData {
        pinion_teeth: 17,
        gear_teeth: 136,
        module_mm: 3.0,
        pressure_angle_deg: 20.0,
        pinion_inertia: None,
        pinion_a_inertia: Some(0.012),
        pinion_b_inertia: Some(0.009),
        gear_inertia: 6.0,
        mesh_stiffness: Some(4.4e8),
        stiffness: Some(MeshStiffness::Rectangular {
            contact_ratio: eps,
            stiffness_ratio: r,
            phase: 0.0,
        }),
        mesh_damping_ratio: Some(0.04),
        mesh_phase: None,
        pinion_angle_deg: Some(75.0),
        worm_stiffness: 1.5e5,
        worm_damping_ratio: 0.03,
        preload_torque: 25.0,
        load_torque: 380.0,
        ste: vec![],
        backlash: Some(5e-5),
        pinion_speed_rpm: Some(480.0),
        mesh_a: None,
        mesh_b: Some(MeshOverride {
            mesh_stiffness: Some(2.6e8),
            ..Default::default()
        }),
    };
    GearTrain::from_drive(&d.build().unwrap())
}

fn constraint(
    p: &strutt_train::preload::SpeedPreload,
    m: usize,
    c: Criterion,
) -> (Option<f64>, Option<f64>) {
    let k = p
        .constraints
        .iter()
        .find(|k| k.mesh == m && k.criterion == c)
        .unwrap();
    (k.lo, k.hi)
}

/// Cosine meshes: the pre-load bounds per mesh and criterion reproduce the old drive's
/// harmonic balance (independent code on the hand-built drive; it samples then refines the
/// ratio's maximum) to 1e-8 relative, at speeds below, near and above the resonances.
#[test]
fn cosine_required_preload_matches_old_drive() {
    let d: DriveModel = drive_data(MeshStiffness::Cosine {
        kappa: 0.1,
        phase: 0.0,
    })
    .build()
    .unwrap();
    let train = GearTrain::from_drive(&d);
    for rpm in [15.0, 60.0, 120.0, 200.0] {
        let old = strutt_sim::drive_hb::hb_parts(&d, rpm)
            .unwrap()
            .required_preload();
        let new = preload_at(&train, rpm, &ForcedOptions::default()).unwrap();
        for c in 0..2 {
            let (lo_f, _) = constraint(&new, c, Criterion::Force);
            let (lo_u, _) = constraint(&new, c, Criterion::Deflection);
            let (a, b) = (lo_f.unwrap(), old.force[c]);
            assert!(
                (a - b).abs() <= 1e-8 * a.abs().max(1.0),
                "{rpm} F{c}: {a} vs {b}"
            );
            let (a, b) = (lo_u.unwrap(), old.deflection[c]);
            assert!(
                (a - b).abs() <= 1e-8 * a.abs().max(1.0),
                "{rpm} u{c}: {a} vs {b}"
            );
        }
        let req = new.required.unwrap();
        assert!(
            (req - old.required.max(0.0)).abs() <= 1e-8 * req.max(1.0),
            "{rpm}: {req} vs {}",
            old.required
        );
    }
}

/// The affine decomposition is exact: the orbit solved directly at pre-load P equals
/// F⁰ + P s (and u⁰ + P v) to 1e-12 of the force scale, on a rectangular drive (the three
/// cases share one monodromy but have their own particular solutions).
#[test]
fn affine_decomposition_is_exact() {
    let d: DriveModel = drive_data(MeshStiffness::Rectangular {
        contact_ratio: 1.6,
        stiffness_ratio: 0.7,
        phase: 0.3,
    })
    .build()
    .unwrap();
    let train = GearTrain::from_drive(&d);
    let pattern = train.preload.as_ref().unwrap().pattern.clone();
    for (rpm, p) in [(40.0, 73.0), (150.0, 210.0)] {
        let cases = [
            LoadCase {
                torque: train.constant_torque(0.0),
                kinematic: true,
            },
            LoadCase {
                torque: pattern.clone(),
                kinematic: false,
            },
            LoadCase {
                torque: train.constant_torque(p),
                kinematic: true,
            },
        ];
        let orbit = PeriodicOrbit::solve(
            &train,
            rpm,
            &[ContactState::Contact; 2],
            &cases,
            &ForcedOptions::default(),
        )
        .unwrap();
        for q in [
            Quantity::MeshForce(0),
            Quantity::MeshForce(1),
            Quantity::MeshDeflection(1),
        ] {
            let direct = orbit.signal(q, &[0.0, 0.0, 1.0]);
            let sum = orbit.signal(q, &[1.0, p, 0.0]);
            let scale = direct.extrema().max.abs();
            for i in 0..97 {
                let t = orbit.period_s * i as f64 / 97.0;
                let (a, b) = (direct.value(t), sum.value(t));
                assert!((a - b).abs() <= 1e-12 * scale, "{q:?} t={t}: {a} vs {b}");
            }
        }
    }
}

/// The robot-joint drive: the empty band of the 1× resonance is reported as a band with
/// refined edges and a reason, never as a number; inside it no speed carries a required
/// pre-load; the serialized sweep holds no huge number.
#[test]
fn robot_joint_empty_band() {
    let train = robot_joint();
    let rpms: Vec<f64> = (0..=40).map(|i| 600.0 + 5.0 * i as f64).collect();
    let sweep = preload_sweep(&train, &rpms, &PreloadOptions::default()).unwrap();
    assert_eq!(sweep.bands.len(), 1, "{:?}", sweep.bands);
    let b = &sweep.bands[0];
    assert!(b.from_refined && b.to_refined);
    // The issue reports 705–743 rpm, the 1× resonance of its 205.8 Hz mode.
    let modes = strutt_model::train::modes::modes(&train, &train.all_engaged());
    assert!(
        (modes[0].frequency_hz - 205.8).abs() < 0.1,
        "{}",
        modes[0].frequency_hz
    );
    assert!(
        (b.from_rpm - 705.0).abs() < 3.0 && (b.to_rpm - 743.0).abs() < 3.0,
        "{b:?}"
    );
    println!("lowest mode {:.4} Hz", modes[0].frequency_hz);
    println!("band {:.9} – {:.9} rpm: {}", b.from_rpm, b.to_rpm, b.reason);
    let at480 = preload_at(&train, 480.0, &ForcedOptions::default()).unwrap();
    println!("required at 480 rpm: {:?}", at480.required);
    assert!(!b.reason.is_empty());
    for p in &sweep.points {
        let inside = p.rpm > b.from_rpm && p.rpm < b.to_rpm;
        assert_eq!(inside, p.is_empty(), "{}", p.rpm);
        assert_eq!(p.required.is_some(), !inside);
        if let Feasibility::Empty { reason, .. } = &p.feasibility {
            assert!(!reason.is_empty());
        }
    }
    // Just outside the refined edges the set is not empty, just inside it is.
    let tol = 1e-7;
    for (edge, sign) in [(b.from_rpm, -1.0), (b.to_rpm, 1.0)] {
        let out = preload_at(&train, edge * (1.0 + sign * tol), &ForcedOptions::default()).unwrap();
        let inn = preload_at(&train, edge * (1.0 - sign * tol), &ForcedOptions::default()).unwrap();
        assert!(!out.is_empty() && inn.is_empty(), "edge {edge}");
    }
    let json = serde_json::to_string(&sweep).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    fn biggest(v: &serde_json::Value) -> f64 {
        match v {
            serde_json::Value::Number(n) => n.as_f64().unwrap().abs(),
            serde_json::Value::Array(a) => a.iter().map(biggest).fold(0.0, f64::max),
            serde_json::Value::Object(o) => o.values().map(biggest).fold(0.0, f64::max),
            _ => 0.0,
        }
    }
    assert!(
        biggest(&v) < 1e6,
        "a huge number in the sweep: {}",
        biggest(&v)
    );
    let l = sweep.largest.unwrap();
    assert!(l.required.is_finite() && l.required > 0.0);
}

/// Grid independence: the largest required pre-load and the band edges from a grid and from
/// a grid three times finer (different points) agree to 1e-9 relative: the maximum over
/// speed is refined by golden section between grid points, the edges by bisection.
#[test]
fn largest_required_is_grid_independent() {
    let train = robot_joint();
    let grid = |n: usize| -> Vec<f64> {
        (0..n)
            .map(|i| 300.0 + 600.0 * i as f64 / (n - 1) as f64)
            .collect()
    };
    let opts = PreloadOptions::default();
    let a = preload_sweep(&train, &grid(61), &opts).unwrap();
    let b = preload_sweep(&train, &grid(181), &opts).unwrap();
    let (la, lb) = (a.largest.unwrap(), b.largest.unwrap());
    assert!(
        (la.required - lb.required).abs() <= 1e-9 * la.required,
        "{la:?} {lb:?}"
    );
    assert_eq!(a.bands.len(), b.bands.len());
    for (x, y) in a.bands.iter().zip(&b.bands) {
        assert!((x.from_rpm - y.from_rpm).abs() <= 2e-9 * x.from_rpm);
        assert!((x.to_rpm - y.to_rpm).abs() <= 2e-9 * x.to_rpm);
    }
}

/// The output does not depend on the number of threads (results collected in order, then
/// reduced sequentially): one thread and two give identical maps.
#[test]
fn map_independent_of_thread_count() {
    let train = robot_joint();
    let rpms: Vec<f64> = (0..24).map(|i| 650.0 + 10.0 * i as f64).collect();
    let axis = PhaseAxis::Phase {
        mesh: 1,
        gammas: vec![0.0, 0.25, 0.5, 0.75],
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| preload_map(&train, &rpms, &axis, &PreloadOptions::default()).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    assert!(one.best.is_some());
}

/// The located P_lo against dense sampling: at P = P_lo every mesh force and deflection stays
/// ≥ 0 at 2·10⁵ samples a period (to 1e-9 of the force scale), and the binding one comes
/// within the sampling error of zero (the located bound is the exact touching pre-load).
#[test]
fn located_lower_bound_touches_zero() {
    let train = robot_joint();
    for rpm in [150.0, 480.0, 700.0, 760.0] {
        let orbit =
            strutt_train::preload::superposition(&train, rpm, &ForcedOptions::default()).unwrap();
        let sp = strutt_train::preload::feasibility_of(&train, &orbit);
        let Feasibility::Interval { lo: Some(lo), .. } = &sp.feasibility else {
            panic!("{rpm}: {:?}", sp.feasibility)
        };
        let p = lo.value;
        let n = 200_000;
        for m in 0..2 {
            for (q, crit) in [
                (Quantity::MeshForce(m), Criterion::Force),
                (Quantity::MeshDeflection(m), Criterion::Deflection),
            ] {
                let sig = orbit.signal(q, &[1.0, p]);
                let scale = sig.extrema().max.abs();
                let mut smin = f64::INFINITY;
                for i in 0..n {
                    smin = smin.min(sig.value(orbit.period_s * i as f64 / n as f64));
                }
                assert!(smin >= -1e-9 * scale, "{rpm} {q:?}: {smin} (scale {scale})");
                if m == lo.mesh && crit == lo.criterion {
                    assert!(smin <= 1e-5 * scale, "{rpm} {q:?} binding: min {smin}");
                }
            }
        }
    }
}
