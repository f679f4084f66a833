//! Tests of the gear-train model against the hand-built dual-pinion model and closed forms.

use super::input::*;
use super::statics::{ContactState, statics};
use super::*;
use crate::drive::{DriveData, DriveModel};

fn dual_data(load: f64, kb: Option<f64>) -> DriveData {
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
        stiffness: Some(MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.7,
            phase: 0.3,
        }),
        mesh_damping_ratio: Some(0.05),
        mesh_phase: Some(0.3),
        pinion_angle_deg: None,
        worm_stiffness: 5e5,
        worm_damping_ratio: 0.02,
        preload_torque: 100.0,
        load_torque: load,
        ste: vec![crate::params::Harmonic {
            order: 1,
            amplitude: 5e-6,
            phase: 0.2,
        }],
        backlash: Some(5e-5),
        pinion_speed_rpm: Some(60.0),
        mesh_a: None,
        mesh_b: kb.map(|k| crate::drive::MeshOverride {
            mesh_stiffness: Some(k),
            ..Default::default()
        }),
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// The train built from `[drive]` assembles the same M, C, K(t) and Q(t) as the hand-built
/// drive model (the same sums in the same order: equal to rounding, 1e-15 relative).
#[test]
fn drive_as_train_has_the_drive_matrices() {
    let d: DriveModel = dual_data(1000.0, Some(8e7)).build().unwrap();
    let t = GearTrain::from_drive(&d);
    let st_d = d.statics().unwrap();
    let st_t = statics(&t, t.preload_magnitude()).unwrap();
    let rpm = 137.0;
    let eng = [true, true];
    for time in [0.0, 1.3e-3, 7.7e-3] {
        let kd = d.stiffness(eng, rpm, Some(time));
        let kt = t.stiffness(&eng, rpm, Some(time));
        let cd = d.damping(eng);
        let ct = t.damping(&eng);
        for i in 0..3 {
            for j in 0..3 {
                assert!(rel(kd[i][j], kt[i][j]) < 1e-15 || (kd[i][j] - kt[i][j]).abs() < 1e-6);
                assert!(rel(cd[i][j], ct[i][j]) < 1e-15 || (cd[i][j] - ct[i][j]).abs() < 1e-9);
            }
        }
        // Q(t): the drive's forcing against T + P p̂ + Σ g (k e + c e').
        let qd = d.forcing(&st_d, rpm, time);
        let mut qt = t.constant_torque(t.preload_magnitude());
        for (m, mesh) in t.meshes.iter().enumerate() {
            let (e, de) = t.ste(m, rpm, time);
            let k = t.mesh_stiffness_at(m, rpm, time);
            let g = mesh.vector(3);
            for i in 0..3 {
                qt[i] += g[i] * (k * e + mesh.damping * de);
            }
        }
        for i in 0..3 {
            assert!(rel(qd[i], qt[i]) < 1e-14, "{i}: {} vs {}", qd[i], qt[i]);
        }
    }
    for c in 0..2 {
        assert!(rel(st_d.force[c], st_t.force[c]) < 1e-12);
        assert_eq!(st_d.state[c], st_t.state[c]);
    }
    // The drive's release load 2 R_G F_pre·(share) is λ_B × T_L.
    let lam = st_t.release[1].factor.unwrap();
    assert!(rel(lam * 1000.0, st_d.load_at_b_release) < 1e-12);
    // Modes: the same frequencies (1e-12) and mesh deflections.
    let md = d.modes(eng);
    let mt = super::modes::modes(&t, &eng);
    assert_eq!(md.len(), mt.len());
    for (a, b) in md.iter().zip(&mt) {
        assert!(rel(a.frequency_hz, b.frequency_hz) < 1e-12);
        for c in 0..2 {
            assert!((a.mesh_deflection[c].abs() - b.mesh_deflection[c].abs()).abs() < 1e-12);
        }
    }
    // Scales: the drive's Ω ↔ rpm.
    let (sd, stt) = (d.scales(), t.scales());
    assert!(rel(sd.omega_from_rpm(321.0), stt.omega_from_rpm(321.0)) < 1e-15);
}

fn dual_train_toml(load: f64) -> String {
    format!(
        r#"
input = "pinion_a"
speed_rpm = 60
[[body]]
name = "pinion_a"
inertia = 3.255e-2
[[body]]
name = "pinion_b"
inertia = 3.255e-2
[[body]]
name = "bull"
inertia = 46.101
[[mesh]]
name = "A"
pinion = "pinion_a"
gear = "bull"
pinion_teeth = 24
gear_teeth = 192
module_mm = 6
mesh_stiffness = 1e8
damping_ratio = 0.05
stiffness = {{ kind = "cosine", kappa = 0.1 }}
backlash = 2.5e-5
[[mesh]]
name = "B"
pinion = "pinion_b"
gear = "bull"
flank = "left"
pinion_teeth = 24
gear_teeth = 192
module_mm = 6
mesh_stiffness = 1e8
damping_ratio = 0.05
stiffness = {{ kind = "cosine", kappa = 0.1 }}
phase = 0.25
backlash = 2.5e-5
[[spring]]
name = "worm_a"
between = ["pinion_a", "ground"]
stiffness = 5e5
damping_ratio = 0.02
[[spring]]
name = "worm_b"
between = ["pinion_b", "ground"]
stiffness = 5e5
damping_ratio = 0.02
[[torque]]
name = "load"
body = "bull"
torque = {neg_load}
[preload]
torque = 100
reference = "A"
pattern = [{{ spring = "worm_a", torque = 1 }}, {{ spring = "worm_b", torque = -1 }}]
"#,
        neg_load = -load
    )
}

/// The dual-pinion drive written as `[train]`: the pre-load pattern scaled to the reference
/// mesh gives F_A = F_B = T_pre / r_p with no load (the symmetric drive's closed form), and
/// the loaded statics F_A,B = F_pre ± T_L / (2 R_G).
#[test]
fn dual_pinion_from_train_table() {
    let input: TrainInput = toml::from_str(&dual_train_toml(0.0)).unwrap();
    let t = input.build().unwrap();
    let rp = t.meshes[0].r_p;
    let rg = t.meshes[0].r_g;
    let st = statics(&t, 100.0).unwrap();
    assert!(rel(st.force[0], 100.0 / rp) < 1e-12, "{:?}", st.force);
    assert!(rel(st.force[1], 100.0 / rp) < 1e-12);
    let loaded: TrainInput = toml::from_str(&dual_train_toml(1000.0)).unwrap();
    let t = loaded.build().unwrap();
    let st = statics(&t, 100.0).unwrap();
    assert!(rel(st.force[0], 100.0 / rp + 1000.0 / (2.0 * rg)) < 1e-12);
    assert!(rel(st.force[1], 100.0 / rp - 1000.0 / (2.0 * rg)) < 1e-12);
    // Release: mesh B at T_L = 2 R_G F_pre (λ = 2 R_G F_pre / 1000), mesh A on reversal.
    let lb = st.release[1].factor.unwrap();
    assert!(rel(lb * 1000.0, 2.0 * rg * 100.0 / rp) < 1e-12);
    let la = st.release[0].factor.unwrap();
    assert!(rel(la * 1000.0, -2.0 * rg * 100.0 / rp) < 1e-12);
    assert_eq!(t.period_revs, Ratio::new(1, 24).unwrap());
    assert_eq!(t.bodies[2].speed_ratio, Ratio::new(1, 8).unwrap());
    // Beyond mesh B's release it is open at rest; mesh A carries the load.
    let over: TrainInput = toml::from_str(&dual_train_toml(2.0 * rg * 100.0 / rp * 1.5)).unwrap();
    let st = statics(&over.build().unwrap(), 100.0).unwrap();
    assert_eq!(st.state[1], ContactState::Open);
    assert_eq!(st.state[0], ContactState::Contact);
}

/// One mesh between two torque-driven bodies turns freely as a whole: the free rotation is
/// found (z = speed ratios), left out of the modes, and the one mode is the single-mesh
/// ω_n = sqrt(k_m / m_e); the static force is F_m = T_1 / r_p.
#[test]
fn single_mesh_free_train() {
    let toml_text = r#"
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
[[torque]]
name = "drive"
body = "pinion"
torque = 500
[[torque]]
name = "load"
body = "gear"
torque = -4000
"#;
    let t: GearTrain = toml::from_str::<TrainInput>(toml_text)
        .unwrap()
        .build()
        .unwrap();
    let z = super::statics::free_rotation(&t).unwrap().unwrap();
    assert_eq!(z, vec![1.0, 0.125]);
    let m = super::modes::modes(&t, &[true]);
    assert_eq!(m.len(), 1);
    let me = t.meshes[0].equivalent_mass(&t.bodies);
    let wn = (1e8 / me).sqrt();
    assert!(rel(m[0].frequency_hz, wn / (2.0 * std::f64::consts::PI)) < 1e-12);
    assert!(rel(m[0].omega, 1.0) < 1e-12);
    let st = statics(&t, 0.0).unwrap();
    assert!(
        rel(st.force[0], 500.0 / t.meshes[0].r_p) < 1e-12,
        "{:?}",
        st.force
    );
    // Unbalanced torques are refused, naming the torques.
    let bad = toml_text.replace("-4000", "-3000");
    let e = toml::from_str::<TrainInput>(&bad)
        .unwrap()
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("train.torque"), "{e}");
}

#[test]
fn errors_name_the_key() {
    let base = dual_train_toml(0.0);
    let cases = [
        (
            base.replace("gear = \"bull\"\nflank", "gear = \"bul\"\nflank"),
            "train.mesh[1].gear",
        ),
        (
            base.replace("inertia = 46.101", "inertia = 1e-300"),
            "train.body[2].inertia",
        ),
        (
            base.replace("phase = 0.25", "phase = 1.25"),
            "train.mesh[1].phase",
        ),
        (
            base.replace(
                "between = [\"pinion_b\", \"ground\"]",
                "between = [\"pinion_b\", \"pinion_b\"]",
            ),
            "train.spring[1].between",
        ),
        (
            base.replace("reference = \"A\"", "reference = \"C\""),
            "train.preload.reference",
        ),
        (
            base.replacen("damping_ratio = 0.05\n", "", 1),
            "train.mesh[0].damping_ratio",
        ),
    ];
    for (text, key) in cases {
        let e = toml::from_str::<TrainInput>(&text)
            .unwrap()
            .build()
            .unwrap_err();
        assert!(e.to_string().contains(key), "{key}: {e}");
    }
}

/// Tooth counts whose common period is a hunting-tooth period beyond the bound are refused
/// with the period named: three stages of nearly equal prime tooth counts, whose mesh
/// frequencies stand in the ratio 983·971 / (991·977), repeat after 968 207 cycles of the
/// first mesh.
#[test]
fn long_period_refused() {
    let text = r#"
[[body]]
name = "a"
inertia = 1e-3
[[body]]
name = "b"
inertia = 1e-3
[[body]]
name = "c"
inertia = 1e-3
[[mesh]]
name = "m1"
pinion = "a"
gear = "b"
pinion_teeth = 997
gear_teeth = 991
module_mm = 1
mesh_stiffness = 1e8
damping_ratio = 0.05
[[mesh]]
name = "m2"
pinion = "b"
gear = "c"
pinion_teeth = 983
gear_teeth = 977
module_mm = 1
mesh_stiffness = 1e8
damping_ratio = 0.05
[[body]]
name = "d"
inertia = 1e-3
[[mesh]]
name = "m3"
pinion = "c"
gear = "d"
pinion_teeth = 971
gear_teeth = 967
module_mm = 1
mesh_stiffness = 1e8
damping_ratio = 0.05
[[spring]]
name = "s"
between = ["a", "ground"]
stiffness = 1e3
damping_ratio = 0.01
"#;
    let e = toml::from_str::<TrainInput>(text)
        .unwrap()
        .build()
        .unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("input revolutions") && s.contains("m1 968207 cycles"),
        "{s}"
    );
}
