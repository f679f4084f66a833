//! `strutt mesh` on the shipped spur and helical cases: files, JSON, the tabulated shape taken
//! by another analysis, and bad input refused with the key named and nothing written.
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
fn shipped_cases_write_tables_json_and_charts() {
    for name in ["spur_mesh.toml", "helical_mesh.toml"] {
        let out = tmp("strutt-mesh", name);
        let o = run(&["mesh", &case(name), "--out", out.to_str().unwrap()]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = String::from_utf8_lossy(&o.stdout);
        for s in ["ε_α", "% peak-to-peak", "κ_1", "loaded", "unloaded"] {
            assert!(text.contains(s), "{name}: no {s} in\n{text}");
        }
        for f in [
            "mesh.json",
            "mesh.csv",
            "mesh_face.csv",
            "mesh_harmonics.csv",
            "mesh_stiffness.svg",
            "mesh_stiffness.png",
            "mesh_te.png",
            "mesh_pair_load.png",
        ] {
            assert!(out.join(f).is_file(), "{name}: {f} missing");
        }
        let json = std::fs::read_to_string(out.join("mesh.json")).unwrap();
        assert!(!json.contains("null"));
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let r = &v["result"];
        let n = r["positions"].as_u64().unwrap() as usize;
        assert_eq!(r["shape"]["kind"], "tabulated");
        let values = r["shape"]["values"].as_array().unwrap();
        assert_eq!(values.len(), n);
        // The shape is k/k_m of the table: v_i = k_i / mean(k).
        let k: Vec<f64> = r["stiffness_n_per_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let km = r["summary"]["mean_stiffness_n_per_m"].as_f64().unwrap();
        for (v, k) in values.iter().zip(&k) {
            assert!((v.as_f64().unwrap() - k / km).abs() < 1e-12);
        }
        let csv = std::fs::read_to_string(out.join("mesh.csv")).unwrap();
        assert_eq!(csv.lines().count(), n + 1);
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// The tabulated shape from `strutt mesh` is a mesh shape like any other: a `[model]` case
/// with it runs `strutt floquet`.
#[test]
fn the_shape_feeds_floquet() {
    let out = tmp("strutt-mesh", "feed");
    let o = run(&[
        "mesh",
        &case("helical_mesh.toml"),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let values: Vec<String> = v["result"]["shape"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| format!("{}", x.as_f64().unwrap()))
        .collect();
    let case_file = out.join("tab.toml");
    std::fs::write(
        &case_file,
        format!(
            "[model]\nzeta = 0.05\nomega = 1.9\nstiffness = {{ kind = \"tabulated\", values = [{}] }}\n",
            values.join(", ")
        ),
    )
    .unwrap();
    let o = run(&["floquet", case_file.to_str().unwrap(), "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_input_names_the_key_and_writes_nothing() {
    let dir = tmp("strutt-mesh", "bad");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "[mesh]\nteeth = [24, 192]\nmodule_mm = 6.0\nface_width_mm = 0.0\nload_n = 1000.0\n",
            "mesh.face_width_mm",
        ),
        (
            "[mesh]\nteeth = [24, 192]\nmodule_mm = 6.0\nface_width_mm = 20.0\n",
            "mesh.load_n",
        ),
        (
            "[mesh]\nteeth = [24, 192]\nmodule_mm = 6.0\nface_width_mm = 20.0\nload_n = 1.0\nslices = 0\n",
            "mesh.slices",
        ),
        (
            "[mesh]\nteeth = [24, 192]\nmodule_mm = 6.0\nface_width_mm = 20.0\nload_n = 1.0\ntypo = 1\n",
            "typo",
        ),
        (
            "name = \"../x\"\n[mesh]\nteeth = [24, 192]\nmodule_mm = 6.0\nface_width_mm = 20.0\nload_n = 1.0\n",
            "name",
        ),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.join(format!("out{i}"));
        let o = run(&["mesh", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "case {i}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(key), "case {i}: {err}");
        assert!(!out.exists(), "case {i}: output written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn study_over_tip_relief_writes_one_row_per_point() {
    let out = tmp("strutt-mesh", "study");
    let o = run(&[
        "study",
        &case("spur_mesh.toml"),
        "--vary",
        "tip_relief_um=0:30:7",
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
    assert!(text.contains("smallest loaded TE peak-to-peak"), "{text}");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 8);
    assert!(csv.starts_with("tip_relief_um,"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 7);
    assert!(out.join("study_kappa.png").is_file() && out.join("study_te.svg").is_file());
    let _ = std::fs::remove_dir_all(&out);
    for (bad, key) in [
        ("tip_relief=0:30:7", "tip_relief_um"),
        ("helix_angle_deg=0:50:3", "mesh.helix_angle_deg"),
        ("face_width_mm=10:5:3", "--vary"),
    ] {
        let o = run(&[
            "study",
            &case("spur_mesh.toml"),
            "--vary",
            bad,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(key), "{bad}");
        assert!(!out.exists(), "{bad}: output written");
    }
}
