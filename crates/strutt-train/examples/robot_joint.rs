//! The robot-joint dual-pinion drive of issue 19 (17/136 teeth, module 3, rectangular mesh
//! ε = 1.55 with 25 % peak-to-peak variation, k_m 4.4e8 / 2.6e8 N/m, pinions 0.012 / 0.009
//! kg m², worm stages 1.5e5 N m/rad, 25 N m pre-load, 380 N m load, pinions 75° apart;
//! bull gear 6.0 kg m², which puts the lowest mode at the 205.8 Hz) : the pre-load sweep and the (speed, placement) map, timed.
//!
//! `cargo run --release -p strutt-train --example robot_joint -- [speeds] [phases]`

use std::time::Instant;
use strutt_model::MeshStiffness;
use strutt_model::drive::{DriveData, MeshOverride};
use strutt_model::train::GearTrain;
use strutt_train::preload::{PhaseAxis, PreloadOptions, preload_map, preload_sweep};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let speeds: usize = args.get(1).map_or(500, |s| s.parse().expect("speeds"));
    let phases: usize = args.get(2).map_or(50, |s| s.parse().expect("phases"));
    let train = robot_joint();
    for m in strutt_model::train::modes::modes(&train, &train.all_engaged()) {
        println!("mode {:.2} Hz", m.frequency_hz);
    }
    let rpms: Vec<f64> = (0..speeds)
        .map(|i| 50.0 + 950.0 * i as f64 / (speeds - 1) as f64)
        .collect();
    let opts = PreloadOptions::default();
    let t0 = Instant::now();
    let sweep = preload_sweep(&train, &rpms, &opts).expect("sweep");
    let t_sweep = t0.elapsed().as_secs_f64();
    println!("sweep {} speeds: {:.3} s", speeds, t_sweep);
    for b in &sweep.bands {
        println!(
            "  empty band {:.6} – {:.6} rpm: {}",
            b.from_rpm, b.to_rpm, b.reason
        );
    }
    if let Some(l) = &sweep.largest {
        println!(
            "  largest required {:.6} N m at {:.4} rpm (edge {})",
            l.required, l.rpm, l.at_band_edge
        );
    }
    let angles: Vec<f64> = (0..phases)
        .map(|i| 75.0 + (360.0 / 136.0) * i as f64 / phases as f64)
        .collect();
    let axis = PhaseAxis::Placement {
        mesh: 1,
        reference_deg: 75.0,
        angles_deg: angles,
    };
    let t1 = Instant::now();
    let map = preload_map(&train, &rpms, &axis, &opts).expect("map");
    let t_map = t1.elapsed().as_secs_f64();
    println!("map {} speeds × {} phases: {:.3} s", speeds, phases, t_map);
    for (g, s) in map.gammas.iter().zip(&map.sweeps) {
        let l = s.largest.as_ref().map_or(f64::NAN, |l| l.required);
        let bands: Vec<String> = s
            .bands
            .iter()
            .map(|b| format!("{:.2}–{:.2}", b.from_rpm, b.to_rpm))
            .collect();
        println!("  γ = {:.4}: largest {:.4} N m, bands {:?}", g, l, bands);
    }
    if let Some(b) = &map.best {
        println!(
            "best: γ = {:.4}, angle {:?}°, needs {:.4} N m (at {:.2} rpm)",
            b.gamma, b.angle_deg, b.largest.required, b.largest.rpm
        );
    }
}

/// The robot-joint drive as a gear train (bull-gear inertia 2.0 kg m² assumed).
fn robot_joint() -> GearTrain {
    let eps = 1.55;
    let r = strutt_model::physical::ratio_from_variation(eps, 0.25);
    let ia: f64 = std::env::var("IG").map_or(6.0, |s| s.parse().unwrap());
    let zm: f64 = std::env::var("ZM").map_or(0.04, |s| s.parse().unwrap());
    let zw: f64 = std::env::var("ZW").map_or(0.03, |s| s.parse().unwrap());
    let d = DriveData {
        pinion_teeth: 17,
        gear_teeth: 136,
        module_mm: 3.0,
        pressure_angle_deg: 20.0,
        pinion_inertia: None,
        pinion_a_inertia: Some(0.012),
        pinion_b_inertia: Some(0.009),
        gear_inertia: ia,
        mesh_stiffness: Some(4.4e8),
        stiffness: Some(MeshStiffness::Rectangular {
            contact_ratio: eps,
            stiffness_ratio: r,
            phase: 0.0,
        }),
        mesh_damping_ratio: Some(zm),
        mesh_phase: None,
        pinion_angle_deg: Some(75.0),
        worm_stiffness: 1.5e5,
        worm_damping_ratio: zw,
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
    GearTrain::from_drive(&d.build().expect("robot joint drive"))
}
