//! `strutt study` on a `[train]` case whose mesh is given by its tooth design: the dynamics
//! columns (K_v, stability headroom) against the variable, files and charts; the load
//! variables and a design that also gives a mean stiffness refused with the key named and
//! nothing written; a `[gear]` case taking the tabulated shape of `strutt mesh`.
mod common;
use common::{run, tmp};
use std::path::PathBuf;

fn case(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../reports/cases")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn train_design_study_gives_kv_and_headroom() {
    let out = tmp("strutt-study-train", "spur");
    let o = run(&[
        "study",
        &case("spur_design_train.toml"),
        "--vary",
        "tip_relief_um=0:30:4",
        "--speeds",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    for s in ["K_v", "min 1−ρ", "smallest K_v"] {
        assert!(text.contains(s), "no {s} in\n{text}");
    }
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    let head = csv.lines().next().unwrap();
    for c in [
        "tip_relief_um",
        "mesh_kappa1",
        "k_v_loaded",
        "min_stability_margin",
    ] {
        assert!(head.contains(c), "{head}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let pts = v["study"]["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    assert_eq!(v["study"]["rpm_grid"].as_array().unwrap().len(), 5);
    for p in pts {
        let kv = p["dynamic_factor_loaded"].as_f64().unwrap();
        assert!(kv >= 1.0, "K_v = max F / static F ≥ 1: {kv}");
    }
    assert!(out.join("study_dynamics.png").is_file() && out.join("study_kappa.svg").is_file());
    let _ = std::fs::remove_dir_all(&out);
    let o = run(&[
        "study",
        &case("spur_design_train.toml"),
        "--vary",
        "load_n=100:200:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--vary"));
    assert!(!out.exists());
}

#[test]
fn designed_mesh_refuses_a_second_stiffness_source() {
    let text = std::fs::read_to_string(case("spur_design_train.toml")).unwrap();
    let bad = text.replace(
        "damping_ratio = 0.05\n",
        "damping_ratio = 0.05\nmesh_stiffness = 1e8\n",
    );
    let dir = tmp("strutt-study-train", "bad");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "study",
        path.to_str().unwrap(),
        "--vary",
        "tip_relief_um=0:30:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("train.mesh[0].mesh_stiffness") && e.contains("train.mesh[0].design"),
        "{e}"
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[gear] stiffness = { kind = "tabulated", values }` (the shape `strutt mesh` writes) loads
/// as the tabulated shape: `strutt params` prints it.
#[test]
fn gear_takes_a_tabulated_shape() {
    let dir = tmp("strutt-gear-tabulated", "x");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("g.toml");
    std::fs::write(
        &path,
        "[gear]\npinion_teeth = 24\ngear_teeth = 192\nmodule_mm = 6.0\npinion_inertia = 3.255e-2\ngear_inertia = 46.101\nmesh_stiffness = 5e8\nstiffness = { kind = \"tabulated\", values = [2.0, 1.0, 1.0, 2.0, 2.0, 1.0] }\n[model]\nzeta = 0.05\nomega = 0.5\n",
    )
    .unwrap();
    let o = run(&["params", path.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("tabulated"));
    let bad = dir.join("b.toml");
    std::fs::write(
        &bad,
        "[gear]\npinion_teeth = 24\ngear_teeth = 192\nmodule_mm = 6.0\npinion_inertia = 3.255e-2\ngear_inertia = 46.101\nmesh_stiffness = 5e8\nstiffness = { kind = \"tabulated\", values = [2.0, -1.0, 1.0, 2.0] }\n[model]\nzeta = 0.05\nomega = 0.5\n",
    )
    .unwrap();
    let o = run(&["params", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("gear.stiffness.values"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
