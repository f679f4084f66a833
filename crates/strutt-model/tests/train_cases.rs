//! The shipped `[train]` cases load and build, with the exact common period of their tooth
//! counts, every mesh closed at rest, the static forces in equilibrium body by body, and
//! modes whose frequencies satisfy the trace identity of the mean-stiffness problem.
//!
//! Every check compares against something computed here independently of the solver it
//! checks: the period against the tooth counts by hand (stated in each case's comments), the
//! statics against the torque balance of single bodies (r F sums), the modes against
//! Σ ω_i² = tr(M⁻¹ K̄) and the Rayleigh quotient of each shape.

use std::f64::consts::PI;
use std::path::PathBuf;
use strutt_model::case::CaseFile;
use strutt_model::train::kinematics::Ratio;
use strutt_model::train::modes::modes;
use strutt_model::train::statics::{ContactState, free_rotation, statics};
use strutt_model::train::{Flank, GearTrain};

/// Equilibrium and identities hold to rounding of sums of a few terms of size |F| r.
const STATIC_TOL: f64 = 1e-12;
/// Eigenvalue identities (trace, Rayleigh quotient, normalisation) after a Jacobi solve.
const MODE_TOL: f64 = 1e-10;

fn case_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../reports/cases/{name}.toml"))
}

fn load(name: &str) -> (CaseFile, GearTrain) {
    let text = std::fs::read_to_string(case_path(name)).unwrap();
    let file = CaseFile::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
    let train = file
        .train
        .as_ref()
        .unwrap_or_else(|| panic!("{name}: no [train]"))
        .build()
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (file, train)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn ratio(n: u64, d: u64) -> Ratio {
    Ratio { num: n, den: d }
}

/// Torque of a mesh force on a body: −s r_p F on the pinion, +s r_g F on the gear.
fn mesh_torque_on(train: &GearTrain, body: usize, force: &[f64]) -> f64 {
    let mut t = 0.0;
    for (m, mesh) in train.meshes.iter().enumerate() {
        let s = mesh.flank.sign();
        if mesh.pinion == body {
            t -= s * mesh.r_p * force[m];
        }
        if mesh.gear == body {
            t += s * mesh.r_g * force[m];
        }
    }
    t
}

/// Every body is in equilibrium at rest: mesh torques + spring torques + external torques +
/// pre-load = 0 (the spring torque −k d·q from the static rotations).
fn check_equilibrium(name: &str, train: &GearTrain) {
    let p = train.preload_magnitude();
    let st = statics(train, p).unwrap();
    let n = train.dof();
    let q_ext = train.constant_torque(p);
    for b in 0..n {
        let mut spring = 0.0;
        let mut scale = q_ext[b].abs();
        for s in &train.springs {
            let d = s.vector(n);
            let twist: f64 = d.iter().zip(&st.q).map(|(x, y)| x * y).sum();
            spring -= s.stiffness * twist * d[b];
            scale = scale.max((s.stiffness * twist * d[b]).abs());
        }
        let mesh = mesh_torque_on(train, b, &st.force);
        for (m, mesh_m) in train.meshes.iter().enumerate() {
            scale = scale.max(mesh_m.r_g.max(mesh_m.r_p) * st.force[m].abs());
        }
        let residual = mesh + spring + q_ext[b];
        assert!(
            residual.abs() <= STATIC_TOL * scale,
            "{name}: body {} out of equilibrium by {residual} N m (scale {scale})",
            train.bodies[b].name
        );
    }
    assert!(
        st.state.iter().all(|s| *s == ContactState::Contact),
        "{name}: not every mesh closed at rest: {:?}",
        st.state
    );
    assert!(st.force.iter().all(|f| *f > 0.0), "{name}: {:?}", st.force);
}

/// With a reference mesh, the pre-load alone (external torques off) puts P on that mesh's
/// pinion: r_p F_ref = P.
fn check_preload_reference(name: &str, train: &GearTrain) {
    let Some(p) = &train.preload else { return };
    let Some(r) = p.reference else { return };
    let mut bare = train.clone();
    bare.torques.clear();
    let st = statics(&bare, p.magnitude).unwrap();
    let t = train.meshes[r].r_p * st.force[r];
    assert!(
        rel(t, p.magnitude) < STATIC_TOL,
        "{name}: pre-load gives {t} N m on the reference pinion, not {}",
        p.magnitude
    );
}

/// Σ ω_i² = tr(M⁻¹ K̄) (the zero of a free rotation adds nothing), each ω_i² is the
/// Rayleigh quotient of its mass-normalised shape, shapes are M-orthonormal, energy shares
/// sum to 1, frequencies ascend.
fn check_modes(name: &str, train: &GearTrain, expect: usize) {
    let eng = train.all_engaged();
    let md = modes(train, &eng);
    assert_eq!(md.len(), expect, "{name}: number of modes");
    let k = train.stiffness(&eng, 1.0, None);
    let m = train.mass();
    let trace: f64 = (0..train.dof()).map(|i| k[i][i] / m[i]).sum();
    let sum: f64 = md.iter().map(|x| (2.0 * PI * x.frequency_hz).powi(2)).sum();
    assert!(
        rel(sum, trace) < MODE_TOL,
        "{name}: Σω² {sum} vs tr {trace}"
    );
    for (i, a) in md.iter().enumerate() {
        assert!(a.frequency_hz > 0.0 && a.frequency_hz.is_finite());
        if i > 0 {
            assert!(a.frequency_hz >= md[i - 1].frequency_hz, "{name}: order");
        }
        let kv: Vec<f64> = (0..k.len())
            .map(|r| (0..k.len()).map(|c| k[r][c] * a.shape[c]).sum())
            .collect();
        let vkv: f64 = kv.iter().zip(&a.shape).map(|(x, y)| x * y).sum();
        let w2 = (2.0 * PI * a.frequency_hz).powi(2);
        assert!(rel(vkv, w2) < MODE_TOL, "{name}: Rayleigh {vkv} vs {w2}");
        for b in md.iter().take(i + 1) {
            let vmv: f64 = (0..m.len()).map(|j| a.shape[j] * m[j] * b.shape[j]).sum();
            let want = if std::ptr::eq(a, b) { 1.0 } else { 0.0 };
            assert!(
                (vmv - want).abs() < MODE_TOL,
                "{name}: M-orthonormality {vmv}"
            );
        }
        let e: f64 = a.mesh_energy.iter().chain(&a.spring_energy).sum();
        assert!((e - 1.0).abs() < MODE_TOL, "{name}: strain shares {e}");
        let e: f64 = a.body_energy.iter().sum();
        assert!((e - 1.0).abs() < MODE_TOL, "{name}: kinetic shares {e}");
    }
}

/// Robot joint: 17-tooth pinions on 136 teeth, every mesh runs 17 cycles per pinion
/// revolution: period 1/17 revolution, one cycle each. Output at 1/8. Mesh B's phase from
/// the 75° placement plus the flank offset: frac(136·75/360 + 0.5) = 5/6. The output
/// balances the load through the two meshes: R (F_A − F_B) = 380 N m.
#[test]
fn robot_joint() {
    let (file, t) = load("robot_joint");
    assert_eq!(file.name.as_deref(), Some("robot_joint"));
    assert_eq!(t.period_revs, ratio(1, 17));
    assert_eq!(
        t.meshes
            .iter()
            .map(|m| m.cycles_per_period)
            .collect::<Vec<_>>(),
        [1, 1]
    );
    assert_eq!(t.bodies[2].speed_ratio, ratio(1, 8));
    assert!((t.meshes[1].phase - 5.0 / 6.0).abs() < 1e-12);
    assert_eq!(t.meshes[1].flank, Flank::Left);
    assert_eq!(t.speed_rpm, Some(480.0));
    check_equilibrium("robot_joint", &t);
    check_preload_reference("robot_joint", &t);
    let st = statics(&t, t.preload_magnitude()).unwrap();
    let r = t.meshes[0].r_g;
    assert!(rel(r * (st.force[0] - st.force[1]), 380.0) < STATIC_TOL);
    // Rectangular levels from ε = 1.55, 25 %: k_d = 1.1125, k_s = 0.8625 (mean 1).
    let k = &t.meshes[0].shape;
    assert!((k.eval(0.0) - 1.1125).abs() < 1e-12, "{}", k.eval(0.0));
    assert!((k.eval(PI) - 0.8625).abs() < 1e-12);
    check_modes("robot_joint", &t, 3);
    assert!(free_rotation(&t).unwrap().is_none());
    let margin = file.margin.unwrap();
    assert_eq!(margin.rpm_range, Some([20.0, 1000.0]));
}

/// Azimuth drive: four 20-tooth pinions on 240 teeth, period 1/20 pinion revolution; the
/// placements 0°, 180° (right flank) and 90°, 270° (left flank, offset ½) give phases
/// 0, 0, ½, ½. The bull gear balances the wind torque: R Σ s_m F_m = 12 kN m; with equal
/// chains the bias splits equally and the load by ±T_w/(4R).
#[test]
fn azimuth_4pinion() {
    let (_, t) = load("azimuth_4pinion");
    assert_eq!(t.period_revs, ratio(1, 20));
    assert!(t.meshes.iter().all(|m| m.cycles_per_period == 1));
    assert_eq!(t.bodies[4].speed_ratio, ratio(1, 12));
    let phases: Vec<f64> = t.meshes.iter().map(|m| m.phase).collect();
    for (p, want) in phases.iter().zip([0.0, 0.0, 0.5, 0.5]) {
        assert!((p - want).abs() < 1e-12, "{phases:?}");
    }
    check_equilibrium("azimuth_4pinion", &t);
    check_preload_reference("azimuth_4pinion", &t);
    let st = statics(&t, t.preload_magnitude()).unwrap();
    let r = t.meshes[0].r_g;
    let net: f64 = t
        .meshes
        .iter()
        .zip(&st.force)
        .map(|(m, f)| m.flank.sign() * r * f)
        .sum();
    assert!(rel(net, 12000.0) < STATIC_TOL, "{net}");
    // Equal chains: F_± = F_pre ± T_w / (4 R), F_pre = 500 / r_p.
    assert_eq!(t.preload_magnitude(), 500.0);
    let fpre = 500.0 / t.meshes[0].r_p;
    let dl = 12000.0 / (4.0 * r);
    for (m, f) in st.force.iter().enumerate() {
        let want = if m < 2 { fpre + dl } else { fpre - dl };
        assert!(rel(*f, want) < STATIC_TOL, "mesh {m}: {f} vs {want}");
    }
    check_modes("azimuth_4pinion", &t, 5);
}

/// Two-stage reducer 19/101 then 23/89, input on the motor: period 101/19 motor revolutions
/// (one intermediate-shaft revolution) with 101 and 23 cycles. Free train: the free rotation
/// is the speed ratios (1, 1, 19/101, 19/101, 437/8989, 437/8989) and is left out of the
/// modes (5 of 6). At rest r_b4 F_2 = 800 N m (output shaft) and r_b2 F_1 = 800 · 23/89
/// (intermediate shaft).
#[test]
fn two_stage() {
    let (_, t) = load("two_stage");
    assert_eq!(t.period_revs, ratio(101, 19));
    assert_eq!(
        t.meshes
            .iter()
            .map(|m| m.cycles_per_period)
            .collect::<Vec<_>>(),
        [101, 23]
    );
    let want = [
        ratio(1, 1),
        ratio(1, 1),
        ratio(19, 101),
        ratio(19, 101),
        ratio(437, 8989),
        ratio(437, 8989),
    ];
    for (b, w) in t.bodies.iter().zip(want) {
        assert_eq!(b.speed_ratio, w, "{}", b.name);
    }
    let z = free_rotation(&t).unwrap().expect("a free train");
    for (zi, w) in z.iter().zip(want) {
        assert!(rel(*zi, w.value()) < 1e-12);
    }
    check_equilibrium("two_stage", &t);
    let st = statics(&t, 0.0).unwrap();
    assert!(rel(t.meshes[1].r_g * st.force[1], 800.0) < STATIC_TOL);
    assert!(rel(t.meshes[0].r_g * st.force[0], 800.0 * 23.0 / 89.0) < STATIC_TOL);
    check_modes("two_stage", &t, 5);
}

/// Dual-pinion drive with worm meshes: per pinion revolution 40 worm-mesh and 24 spur-mesh
/// cycles, period 1/8 revolution (5 and 3 cycles); worms at 40× the pinion. Each pinion
/// body is held only by its two meshes: r_wheel F_worm = r_p F_spur. Both chains at the
/// article's total inertia and stage stiffness, so the statics are dual_pinion's:
/// F_A,B = F_pre ± T_L / (2 R_G).
#[test]
fn dual_pinion_worm() {
    let (_, t) = load("dual_pinion_worm");
    assert_eq!(t.period_revs, ratio(1, 8));
    let cycles: Vec<u64> = t.meshes.iter().map(|m| m.cycles_per_period).collect();
    assert_eq!(cycles, [3, 3, 5, 5]);
    assert_eq!(t.bodies[0].speed_ratio, ratio(40, 1));
    assert_eq!(t.bodies[4].speed_ratio, ratio(1, 8));
    check_equilibrium("dual_pinion_worm", &t);
    check_preload_reference("dual_pinion_worm", &t);
    let st = statics(&t, t.preload_magnitude()).unwrap();
    let (rp, rg) = (t.meshes[0].r_p, t.meshes[0].r_g);
    for (spur, worm) in [(0, 2), (1, 3)] {
        let a = t.meshes[spur].r_p * st.force[spur];
        let b = t.meshes[worm].r_g * st.force[worm];
        assert!(rel(a, b) < STATIC_TOL, "{a} vs {b}");
    }
    let (fa, fb) = (
        100.0 / rp + 1000.0 / (2.0 * rg),
        100.0 / rp - 1000.0 / (2.0 * rg),
    );
    assert!(rel(st.force[0], fa) < STATIC_TOL, "{} vs {fa}", st.force[0]);
    assert!(rel(st.force[1], fb) < STATIC_TOL, "{} vs {fb}", st.force[1]);
    check_modes("dual_pinion_worm", &t, 5);
    // The worm stage (5.651e5 N m/rad in series with 4.32e6) is dual_pinion's 5e5 N m/rad
    // spring to 5e-4 and each chain keeps its inertia at the pinion, so the bull-gear mode is
    // dual_pinion's within 1 % (the worm bodies' own flexibility is the difference).
    let text = std::fs::read_to_string(case_path("dual_pinion")).unwrap();
    let drive = CaseFile::from_toml(&text)
        .unwrap()
        .drive
        .unwrap()
        .build()
        .unwrap();
    let dual = GearTrain::from_drive(&drive);
    let f_dual = modes(&dual, &dual.all_engaged())[0].frequency_hz;
    let f0 = modes(&t, &t.all_engaged())[0].frequency_hz;
    assert!((f0 / f_dual - 1.0).abs() < 0.01, "{f0} vs {f_dual}");
}
