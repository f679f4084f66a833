//! The gear-train model of every shipped train case against the independent NumPy/SciPy
//! reference committed in tests/reference/train_reference.json (written by
//! tests/reference/train_reference.py from the case files and the model's equations alone;
//! see tests/reference/README.md): kinematics and period (exact), the assembled M, C, K̄ and
//! constant torques, statics (mesh forces, contact state, release), undamped modes (frequencies,
//! shapes, mesh deflections, energy shares).
//!
//! Tolerances: the reference solves the same small dense problems in double precision with
//! LAPACK (`eigh`, `solve`), strutt with its own Jacobi and elimination; both are backward
//! stable, so results agree to a few hundred ulps of the problem's scale: 1e-10 relative for
//! frequencies, forces and deflections; shapes and matrices entry by entry to 1e-10 of their
//! largest entry; energy shares (fractions of 1) to 1e-10 absolute. Shapes within a cluster of
//! modes closer than CLUSTER_GAP relative are not unique: there only the cluster's projector
//! Σ v vᵀ (and its summed energy shares) is compared. The Floquet multipliers and required
//! pre-loads in the same JSON are for the train engines (not compared here).

use std::path::PathBuf;
use strutt_model::case::CaseFile;
use strutt_model::train::GearTrain;
use strutt_model::train::modes::{TrainMode, modes};
use strutt_model::train::statics::{ContactState, statics};

/// Relative agreement of frequencies, forces, deflections, matrix and shape entries.
const TOL: f64 = 1e-10;
/// Relative frequency gap below which two modes form a cluster (eigenvectors there are
/// determined only to ~ 1e-16 / gap: at 1e-4, 1e-12).
const CLUSTER_GAP: f64 = 1e-4;
/// The reference cases: the four `[train]` cases and dual_pinion.toml's `[drive]`.
const CASES: [&str; 5] = [
    "robot_joint",
    "azimuth_4pinion",
    "two_stage",
    "dual_pinion_worm",
    "dual_pinion",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn reference() -> serde_json::Value {
    let path = root().join("tests/reference/train_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn train_of(name: &str) -> GearTrain {
    let text = std::fs::read_to_string(root().join(format!("reports/cases/{name}.toml"))).unwrap();
    let file = CaseFile::from_toml(&text).unwrap();
    match (&file.train, &file.drive) {
        (Some(t), None) => t.build().unwrap(),
        (None, Some(d)) => GearTrain::from_drive(&d.build().unwrap()),
        _ => panic!("{name}: neither [train] nor [drive]"),
    }
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Entry-by-entry agreement to TOL of the largest reference entry.
fn close_vec(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = max_abs(want).max(1e-300);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= TOL * scale,
            "{what}[{i}]: {g} vs reference {w} (scale {scale})"
        );
    }
}

fn close_mat(what: &str, got: &[Vec<f64>], want: &serde_json::Value) {
    let want: Vec<Vec<f64>> = want.as_array().unwrap().iter().map(f64s).collect();
    let flat_w: Vec<f64> = want.concat();
    let flat_g: Vec<f64> = got.concat();
    close_vec(what, &flat_g, &flat_w);
}

#[test]
fn kinematics_and_matrices_match_the_reference() {
    let r = reference();
    for name in CASES {
        let t = train_of(name);
        let m = &r["cases"][name]["model"];
        let p = &m["period_revs"];
        assert_eq!(
            (t.period_revs.num, t.period_revs.den),
            (p["num"].as_u64().unwrap(), p["den"].as_u64().unwrap()),
            "{name}: period"
        );
        for (b, rb) in t.bodies.iter().zip(m["bodies"].as_array().unwrap()) {
            assert_eq!(b.name, rb["name"].as_str().unwrap());
            let s = &rb["speed_ratio"];
            assert_eq!(
                (b.speed_ratio.num, b.speed_ratio.den),
                (s["num"].as_u64().unwrap(), s["den"].as_u64().unwrap()),
                "{name}: speed ratio of {}",
                b.name
            );
        }
        for (mesh, rm) in t.meshes.iter().zip(m["meshes"].as_array().unwrap()) {
            let f = format!("{name} mesh {}", mesh.name);
            assert_eq!(
                mesh.cycles_per_period,
                rm["cycles_per_period"].as_u64().unwrap(),
                "{f}"
            );
            for (got, key) in [
                (mesh.r_p, "r_p"),
                (mesh.r_g, "r_g"),
                (mesh.damping, "damping"),
                (mesh.stiffness_mean, "stiffness_mean"),
                (mesh.flank.sign(), "flank_sign"),
            ] {
                let want = rm[key].as_f64().unwrap();
                assert!(rel(got, want) < TOL, "{f}: {key} {got} vs {want}");
            }
            let want = rm["phase"].as_f64().unwrap();
            assert!((mesh.phase - want).abs() < TOL, "{f}: phase");
            // The stiffness shape: levels of a rectangular wave at the double-contact centre
            // (θ = −φ, here φ = 0) and half a cycle away.
            if rm["shape"]["kind"] == "rectangular" {
                let kd = rm["shape"]["k_double"].as_f64().unwrap();
                let ks = rm["shape"]["k_single"].as_f64().unwrap();
                assert!(rel(mesh.shape.eval(0.0), kd) < TOL, "{f}: k_d");
                assert!(
                    rel(mesh.shape.eval(std::f64::consts::PI), ks) < TOL,
                    "{f}: k_s"
                );
            }
        }
        for (s, rs) in t.springs.iter().zip(m["springs"].as_array().unwrap()) {
            assert_eq!(s.name, rs["name"].as_str().unwrap());
            assert!(rel(s.damping, rs["damping"].as_f64().unwrap()) < TOL);
        }
        let eng = t.all_engaged();
        close_vec(&format!("{name}: mass"), &t.mass(), &f64s(&m["mass"]));
        close_mat(
            &format!("{name}: C"),
            &t.damping(&eng),
            &m["damping_matrix"],
        );
        close_mat(
            &format!("{name}: K̄"),
            &t.stiffness(&eng, 1.0, None),
            &m["mean_stiffness_matrix"],
        );
        close_vec(
            &format!("{name}: T + P p̂"),
            &t.constant_torque(t.preload_magnitude()),
            &f64s(&m["constant_torque"]),
        );
    }
}

#[test]
fn statics_match_the_reference() {
    let r = reference();
    for name in CASES {
        let t = train_of(name);
        let rs = &r["cases"][name]["statics"];
        let st = statics(&t, t.preload_magnitude()).unwrap();
        assert!(rs["all_in_contact"].as_bool().unwrap(), "{name}");
        assert!(
            st.state.iter().all(|s| *s == ContactState::Contact),
            "{name}: {:?}",
            st.state
        );
        let force = f64s(&rs["force"]);
        for (m, (g, w)) in st.force.iter().zip(&force).enumerate() {
            assert!(rel(*g, *w) < TOL, "{name}: force {m}: {g} vs {w}");
        }
        let u = f64s(&rs["deflection"]);
        for (m, (g, w)) in st.deflection.iter().zip(&u).enumerate() {
            assert!(rel(*g, *w) < TOL, "{name}: deflection {m}: {g} vs {w}");
        }
        close_vec(&format!("{name}: q"), &st.q, &f64s(&rs["q"]));
        // Release: the forces from the pre-load alone and from the loads alone (every mesh
        // closed), and λ = −F_pre / F_load where both are non-zero.
        let scale = max_abs(&force);
        for (m, (rel_g, rel_w)) in st
            .release
            .iter()
            .zip(rs["release"].as_array().unwrap())
            .enumerate()
        {
            let (pw, lw) = (
                rel_w["preload_force"].as_f64().unwrap(),
                rel_w["load_force"].as_f64().unwrap(),
            );
            assert!(
                (rel_g.preload_force - pw).abs() <= TOL * scale,
                "{name}: release {m} pre-load force {} vs {pw}",
                rel_g.preload_force
            );
            assert!(
                (rel_g.load_force - lw).abs() <= TOL * scale,
                "{name}: release {m} load force {} vs {lw}",
                rel_g.load_force
            );
            if pw != 0.0 && lw != 0.0 {
                let want = rel_w["factor"].as_f64().unwrap();
                let got = rel_g.factor.unwrap_or(f64::NAN);
                assert!(
                    rel(got, want) < TOL,
                    "{name}: release factor {m}: {got} vs {want}"
                );
            }
        }
    }
}

/// Clusters of modes closer than CLUSTER_GAP (indices into the ascending list).
fn clusters(freq: &[f64]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (i, f) in freq.iter().enumerate() {
        match out.last_mut() {
            Some(c) if rel(*f, freq[*c.last().unwrap()]) < CLUSTER_GAP => c.push(i),
            _ => out.push(vec![i]),
        }
    }
    out
}

fn projector(shapes: &[&[f64]]) -> Vec<f64> {
    let n = shapes[0].len();
    let mut p = vec![0.0; n * n];
    for v in shapes {
        for i in 0..n {
            for j in 0..n {
                p[i * n + j] += v[i] * v[j];
            }
        }
    }
    p
}

fn sum_shares(modes: &[&[f64]]) -> Vec<f64> {
    let mut s = vec![0.0; modes[0].len()];
    for v in modes {
        for (a, b) in s.iter_mut().zip(v.iter()) {
            *a += b;
        }
    }
    s
}

fn close_abs(what: &str, got: &[f64], want: &[f64]) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= TOL, "{what}[{i}]: {g} vs {w}");
    }
}

#[test]
fn modes_match_the_reference() {
    let r = reference();
    for name in CASES {
        let t = train_of(name);
        let md: Vec<TrainMode> = modes(&t, &t.all_engaged());
        let rm = r["cases"][name]["modes"].as_array().unwrap();
        assert_eq!(md.len(), rm.len(), "{name}: number of modes");
        let freq: Vec<f64> = rm
            .iter()
            .map(|m| m["frequency_hz"].as_f64().unwrap())
            .collect();
        for (i, (a, b)) in md.iter().zip(rm).enumerate() {
            assert!(
                rel(a.frequency_hz, freq[i]) < TOL,
                "{name}: mode {i}: {} Hz vs {} Hz",
                a.frequency_hz,
                freq[i]
            );
            assert!(
                rel(a.omega, b["omega"].as_f64().unwrap()) < TOL,
                "{name}: Ω {i}"
            );
        }
        let shapes_w: Vec<Vec<f64>> = rm.iter().map(|m| f64s(&m["shape"])).collect();
        for c in clusters(&freq) {
            let what = format!("{name}: modes {c:?}");
            if let [i] = c[..] {
                // A simple mode: the shape up to sign (aligned on the reference), then its
                // mesh deflections with the same sign and the energy shares.
                let w = &shapes_w[i];
                let dot: f64 = md[i].shape.iter().zip(w).map(|(a, b)| a * b).sum();
                let s = dot.signum();
                let g: Vec<f64> = md[i].shape.iter().map(|x| s * x).collect();
                close_vec(&format!("{what} shape"), &g, w);
                let defl: Vec<f64> = md[i].mesh_deflection.iter().map(|x| s * x).collect();
                close_vec(
                    &format!("{what} mesh deflection"),
                    &defl,
                    &f64s(&rm[i]["mesh_deflection"]),
                );
                for key in ["mesh_energy", "spring_energy", "body_energy"] {
                    let got = match key {
                        "mesh_energy" => &md[i].mesh_energy,
                        "spring_energy" => &md[i].spring_energy,
                        _ => &md[i].body_energy,
                    };
                    close_abs(&format!("{what} {key}"), got, &f64s(&rm[i][key]));
                }
            } else {
                // A cluster: the projector onto its span and the summed energy shares.
                let g: Vec<&[f64]> = c.iter().map(|&i| md[i].shape.as_slice()).collect();
                let w: Vec<&[f64]> = c.iter().map(|&i| shapes_w[i].as_slice()).collect();
                close_vec(&format!("{what} projector"), &projector(&g), &projector(&w));
                for key in ["mesh_energy", "spring_energy", "body_energy"] {
                    let got: Vec<&[f64]> = c
                        .iter()
                        .map(|&i| match key {
                            "mesh_energy" => md[i].mesh_energy.as_slice(),
                            "spring_energy" => md[i].spring_energy.as_slice(),
                            _ => md[i].body_energy.as_slice(),
                        })
                        .collect();
                    let want: Vec<Vec<f64>> = c.iter().map(|&i| f64s(&rm[i][key])).collect();
                    let want: Vec<&[f64]> = want.iter().map(|v| v.as_slice()).collect();
                    close_abs(
                        &format!("{what} {key} (sum)"),
                        &sum_shares(&got),
                        &sum_shares(&want),
                    );
                }
            }
        }
    }
}

/// Floquet ρ of every case at the reference's three speeds: strutt's exact exponentials /
/// Taylor kernel (tolerance 1e-10 relative to ρ) against the reference's expm product or
/// DOP853 (self-consistent to ≤ 1.4e-13 and ≤ 9e-13 ρ): 1e-9 relative covers both with room;
/// the verdict must follow from ρ ± δρ and the reference ρ must lie within strutt's δρ + 1e-12.
/// The reference's long-period points (`floquet_long_period`: two_stage at 500 and 600 rpm,
/// σT = 467 and 389; dual_pinion_worm at 5 rpm), where the shifted monodromy's e^{σT} leaves
/// the double range, are held to the same and, besides: δρ finite and below 1e-6 ρ (the
/// tolerance 1e-10 times a condition number of a few thousand at most), the Liouville residual
/// below 1e-9 (the CLI refuses at 1e-7), and the verdict of ρ ± δρ stable (ρ ≤ 0.16 there).
#[test]
fn floquet_matches_the_reference() {
    let r = reference();
    for name in CASES {
        let train = train_of(name);
        let regular = r["cases"][name]["floquet"].as_array().unwrap().iter();
        let long: Vec<serde_json::Value> = r["cases"][name]["floquet_long_period"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        if ["two_stage", "dual_pinion_worm"].contains(&name) {
            assert!(!long.is_empty(), "{name}: no long-period reference points");
        }
        for (p, is_long) in regular
            .map(|p| (p, false))
            .chain(long.iter().map(|p| (p, true)))
        {
            let rpm = p["rpm"].as_f64().unwrap();
            let want = p["spectral_radius"].as_f64().unwrap();
            // two_stage at 300 rpm: σT ≈ 777, e^{σT} beyond the double range (the running
            // scale of the monodromy product keeps it finite).
            let got = strutt_train::floquet::analyze(&train, rpm, &Default::default())
                .unwrap_or_else(|e| panic!("{name} {rpm} rpm: {e}"));
            assert!(
                rel(got.spectral_radius, want) < 1e-9,
                "{name} {rpm} rpm: ρ {} vs reference {want}",
                got.spectral_radius
            );
            assert!(
                (got.spectral_radius - want).abs() <= got.spectral_radius_error + 1e-12 * want,
                "{name} {rpm} rpm: reference outside δρ = {}",
                got.spectral_radius_error
            );
            if is_long {
                let e = got.spectral_radius_error;
                assert!(
                    e.is_finite() && e < 1e-6 * want,
                    "{name} {rpm} rpm: δρ = {e} (ρ {want})"
                );
                assert!(
                    got.liouville_residual < 1e-9,
                    "{name} {rpm} rpm: Liouville residual {}",
                    got.liouville_residual
                );
                assert_eq!(
                    got.verdict,
                    strutt_train::floquet::Verdict::Stable,
                    "{name} {rpm} rpm"
                );
            }
        }
    }
}

/// Required pre-load at the reference's speeds: strutt's exact superposition (ratio extrema
/// located on the closed form) against the reference's brute force (24 000+ samples a period
/// refined by scipy, exact flow vs DOP853 agreeing to ≤ 1.9e-10 on rectangular meshes,
/// ≤ 1.4e-9 on cosine ones): 1e-8 relative; an empty set must be empty in both.
#[test]
fn required_preload_matches_the_reference() {
    let r = reference();
    for name in CASES {
        let train = train_of(name);
        if train.preload.is_none() {
            continue;
        }
        for p in r["cases"][name]["preload"].as_array().unwrap() {
            let rpm = p["rpm"].as_f64().unwrap();
            let Some(feasible) = p["feasible"].as_bool() else {
                continue;
            };
            let got = match strutt_train::preload::preload_at(&train, rpm, &Default::default()) {
                Ok(g) => g,
                Err(strutt_train::forced::ForcedError::Unsupported(_)) => continue,
                Err(e) => panic!("{name} {rpm}: {e}"),
            };
            assert_eq!(!got.is_empty(), feasible, "{name} {rpm} rpm");
            if let (Some(want), Some(g)) = (p["required_preload_Nm"].as_f64(), got.required) {
                assert!(
                    rel(g, want) < 1e-8,
                    "{name} {rpm} rpm: required {g} vs reference {want}"
                );
            }
        }
    }
}
