//! Meshes of a gear train given by their tooth design: computed at each mesh's own static
//! load (fixed point with the statics), recomputed after a reversal, and the design study.
use std::path::Path;
use strutt_mesh::{Mesh, Variable};
use strutt_model::case::CaseFile;
use strutt_model::train::statics::statics;
use strutt_study::TrainCase;
use strutt_study::design::{DesignStudyOptions, design_study, designed_train};

fn case_file(name: &str) -> CaseFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../reports/cases")
        .join(name);
    CaseFile::from_toml(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A statically determinate train (one mesh between two free bodies, the pinion torque
/// balanced by the gear torque): the static force is T₁ / r_b1 whatever the stiffness, so
/// the fixed point ends on its second iterate, and the designed mesh is the stand-alone
/// slice-model solve at W = T₁ / r_b1 with r_b1 = m_n z₁ cos α / 2 (spur): k̄ equal to 1e-12
/// relative (the same solve at a load equal to rounding).
#[test]
fn determinate_train_designs_its_mesh_at_t_over_r() {
    let file = case_file("spur_design_train.toml");
    let input = file.train.clone().unwrap();
    let d = designed_train(&input, None).unwrap();
    assert_eq!(d.iterations, 2);
    let (w, designed) = d.designs[0].clone().unwrap();
    // W = T₁ / r_b1, r_b1 = 0.5 · 6 mm · 24 · cos 20°.
    let rb1 = 0.5e-3 * 6.0 * 24.0 * 20f64.to_radians().cos();
    let w_closed = 300.0 / rb1;
    assert!((w / w_closed - 1.0).abs() < 1e-12, "{w} vs {w_closed}");
    let mut mesh_input: strutt_mesh::MeshInput = toml::from_str(
        r#"
        teeth = [24, 192]
        module_mm = 6.0
        face_width_mm = 25.0
        load_n = 1.0
        [pinion]
        tip_relief = { amount_um = 12.0, length_mm = 10.0, shape = "linear" }
        [gear]
        tip_relief = { amount_um = 12.0, length_mm = 10.0, shape = "linear" }
        "#,
    )
    .unwrap();
    mesh_input.load_n = Some(w_closed);
    let r = Mesh::new(&mesh_input, "mesh").unwrap().solve().unwrap();
    let k = r.summary.mean_stiffness_n_per_m;
    assert!((designed.mesh_stiffness / k - 1.0).abs() < 1e-12);
    assert!((d.train.meshes[0].stiffness_mean / k - 1.0).abs() < 1e-12);
    // The train's base radii are the designed pair's.
    assert!((d.train.meshes[0].r_p / rb1 - 1.0).abs() < 1e-12);
    // The STE of the train mesh is the equivalent STE of the design (tip relief: not zero).
    assert!(!d.train.meshes[0].ste.is_empty());
}

/// The robot-joint drive with both meshes designed: the returned train is a fixed point —
/// its own statics give the loads the designs were computed at (1e-9 relative, the fixed
/// point's tolerance 1e-10 plus the relaxation's last step) — the loaded mesh A is stiffer
/// than the lightly loaded B (ISO's line-load factor; the issue's 4.4e8 vs 2.6e8 N/m by
/// hand), and after a reversal the roles swap: B carries the larger load and becomes the
/// stiffer mesh.
#[test]
fn designed_drive_is_a_fixed_point_and_swaps_after_a_reversal() {
    let file = case_file("robot_joint_design.toml");
    let input = file.train.clone().unwrap();
    for (reversed, loaded) in [(false, 0), (true, 1)] {
        let t = if reversed {
            input.reversed()
        } else {
            input.clone()
        };
        let d = designed_train(&t, None).unwrap();
        let st = statics(&d.train, d.train.preload_magnitude()).unwrap();
        for (i, des) in d.designs.iter().enumerate() {
            let (w, _) = des.as_ref().unwrap();
            let rel = st.force[i].abs() / w - 1.0;
            assert!(rel.abs() < 1e-9, "reversed {reversed}, mesh {i}: {rel:e}");
        }
        let k = |i: usize| d.train.meshes[i].stiffness_mean;
        let f = |i: usize| st.force[i].abs();
        let other = 1 - loaded;
        eprintln!(
            "reversed {reversed}: F = {:.1} / {:.1} N, k̄ = {:.4e} / {:.4e} N/m, {} iterations",
            f(0),
            f(1),
            k(0),
            k(1),
            d.iterations
        );
        assert!(f(loaded) > f(other));
        assert!(k(loaded) > k(other));
    }
}

/// The case loader builds designed meshes for every train command: the loaded case's train
/// is the designed train.
#[test]
fn case_loader_builds_designed_meshes() {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../reports/cases/spur_design_train.toml");
    let c = TrainCase::load(&p).unwrap();
    let d = designed_train(&case_file("spur_design_train.toml").train.unwrap(), None).unwrap();
    assert_eq!(c.train, d.train);
}

/// The design study on the two-body train: per point the excitation of the mesh at its
/// static load, K_v at the operating speed and the headroom over the range. Checks against
/// independent computations of the same quantities: the study's k̄ against the stand-alone
/// designed train at that relief; its headroom against 1 − ρ of the Floquet analysis at the
/// speed it names (same bits: the map kernel and the analysis share the monodromy, 1e-12);
/// its K_v against the response study on the case loaded with that relief.
#[test]
fn design_study_matches_its_parts() {
    let file = case_file("spur_design_train.toml");
    let opts = DesignStudyOptions {
        rpm_range: Some([200.0, 2000.0]),
        speeds: 7,
    };
    let s = design_study(&file, Variable::TipReliefUm, &[6.0, 18.0], "--vary", &opts).unwrap();
    assert_eq!(s.points.len(), 2);
    assert_eq!(s.rpm_grid.len(), 7);
    for p in &s.points {
        let mut f = file.clone();
        let t = f.train.as_mut().unwrap();
        let d = t.meshes[0].design.as_mut().unwrap();
        for g in ["pinion", "gear"] {
            d[g]["tip_relief"]["amount_um"] = serde_json::json!(p.value);
        }
        let case = TrainCase::from_file(f, "x").unwrap();
        let k = case.train.meshes[0].stiffness_mean;
        assert!((p.meshes[0].mean_stiffness_n_per_m / k - 1.0).abs() < 1e-12);
        let fl = strutt_study::floquet::floquet_study(
            &case,
            Some(p.min_margin_rpm),
            &Default::default(),
        )
        .unwrap();
        assert!((fl.margin - p.min_stability_margin).abs() < 1e-12);
        let r = strutt_study::response::response_study(&case, None).unwrap();
        let kv = r.response.meshes[0].dynamic_factor.unwrap();
        assert!((kv / p.dynamic_factor_loaded.unwrap() - 1.0).abs() < 1e-12);
        assert!(p.required_preload.is_none());
    }
    // The load variables are refused on a train (its mesh load is its static force).
    let e = design_study(&file, Variable::LoadN, &[1000.0], "--vary", &opts).unwrap_err();
    assert!(e.to_string().contains("--vary"), "{e}");
}
