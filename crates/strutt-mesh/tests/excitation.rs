//! The excitation the dynamic models take (k̄, shape, equivalent STE e = δ_W − W/k) against
//! its defining properties.
use strutt_mesh::{Mesh, MeshInput, Relief, ReliefShape};

fn pair(helix: f64) -> MeshInput {
    toml::from_str(&format!(
        r#"
        teeth = [24, 71]
        module_mm = 3.0
        helix_angle_deg = {helix}
        face_width_mm = 30.0
        load_n = 6000.0
        "#
    ))
    .unwrap()
}

/// An unmodified pair is linear (every contact closes at δ = 0), so its loaded TE is
/// exactly W/k and the equivalent STE vanishes: |e| below 1e-12 µm (rounding of δ ≈ 1–10
/// µm) at every position, spur and helical, and no STE harmonic is kept.
#[test]
fn unmodified_pair_has_no_equivalent_ste() {
    for helix in [0.0, 17.0] {
        let r = Mesh::new(&pair(helix), "mesh").unwrap().solve().unwrap();
        let ex = r.excitation();
        let worst = ex.ste_um.iter().fold(0.0f64, |a, e| a.max(e.abs()));
        assert!(worst < 1e-12, "β = {helix}: max |e| = {worst:e} µm");
        assert!(ex.ste_m.is_empty(), "{:?}", ex.ste_m);
        // The shape has mean 1 and k̄ is the mean of k.
        let mean = ex.shape_samples.iter().sum::<f64>() / ex.shape_samples.len() as f64;
        assert!((mean - 1.0).abs() < 1e-14, "{mean}");
        assert_eq!(ex.mesh_stiffness, r.summary.mean_stiffness_n_per_m);
    }
}

/// The linearisation is the tangent of the slice model: at positions where the closed set
/// does not change between W and W(1 + ε) (same k at both loads), the slice model's δ at
/// W(1 + ε) equals e + W(1 + ε)/k exactly (1e-9 µm: rounding), because δ(W) is linear in W
/// while the closed set is fixed. With tip relief and crowning the STE is not zero (the
/// test would be empty otherwise): e p-p > 0.1 µm.
#[test]
fn equivalent_ste_is_the_tangent_of_the_slice_model() {
    let mut m = pair(0.0);
    let relief = Relief {
        amount_um: 15.0,
        length_mm: 3.0,
        shape: ReliefShape::Parabolic,
    };
    m.pinion.tip_relief = Some(relief);
    m.gear.tip_relief = Some(relief);
    m.pinion.crowning_um = 5.0;
    let mesh = Mesh::new(&m, "mesh").unwrap();
    let w = 6000.0;
    let eps = 1e-6;
    let a = mesh.solve_at(w).unwrap();
    let b = mesh.positions_at(w * (1.0 + eps)).unwrap();
    let ex = a.excitation();
    let (lo, hi) = ex
        .ste_um
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    assert!(hi - lo > 0.1, "e p-p = {} µm", hi - lo);
    let mut same = 0;
    for (i, bi) in b.iter().enumerate() {
        let k = a.stiffness_n_per_m[i] * 1e-6;
        if (bi.stiffness - k).abs() > 1e-12 * k {
            continue;
        }
        same += 1;
        let predicted = ex.ste_um[i] + w * (1.0 + eps) / k;
        assert!(
            (bi.delta - predicted).abs() < 1e-9,
            "position {i}: δ = {}, e + W/k = {predicted}",
            bi.delta
        );
    }
    assert!(same > a.positions / 2, "{same} of {}", a.positions);
}
