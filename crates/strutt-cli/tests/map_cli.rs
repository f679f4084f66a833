//! `strutt map` end to end: outputs, JSON schema, thread-count independence, bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn strutt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .output()
        .expect("run strutt")
}

/// A fresh empty temporary directory (removed at the start of each run).
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt_map_cli_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn case_file(dir: &Path) -> PathBuf {
    let p = dir.join("drive.toml");
    std::fs::write(
        &p,
        "name = \"drive\"\n[model]\nzeta = 0.05\nomega = 1.2\nstiffness = { kind = \"cosine\", kappa = 0.3 }\n[map]\nomega = \"0.5:3:41\"\nkappa = \"0:0.9:31\"\n",
    )
    .unwrap();
    p
}

#[test]
fn writes_map_json_and_charts_with_the_schema() {
    let dir = temp_dir("outputs");
    let case = case_file(&dir);
    let out = dir.join("out");
    let o = strutt(&[
        "map",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "map.json",
        "map.svg",
        "map.png",
        "map_pair.svg",
        "map_pair.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["shape"], serde_json::json!([41, 31]));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("map.json")).unwrap()).unwrap();
    assert_eq!(v["tool"], "strutt");
    assert!(v["version"].is_string());
    assert_eq!(v["case"], "drive");
    assert_eq!(v["omega"].as_array().unwrap().len(), 41);
    assert_eq!(v["kappa"].as_array().unwrap().len(), 31);
    assert_eq!(v["spectral_radius"].as_array().unwrap().len(), 41);
    assert_eq!(v["spectral_radius"][0].as_array().unwrap().len(), 31);
    assert!(v["stable"][0][0].is_boolean());
    assert_eq!(v["params"]["zeta"], 0.05);
    assert!(v["options"]["floquet"].is_object());
    let b = &v["boundaries"][0];
    assert_eq!(b["order"], 1);
    assert_eq!(b["kind"], "flip");
    assert!(b["edge"] == "left" || b["edge"] == "right");
    assert!(b["points"].as_array().unwrap().len() > 10);
    let c = &v["critical"][0];
    assert_eq!(c["kind"], "flip");
    assert!((c["kappa"].as_f64().unwrap() - 0.2).abs() < 1e-3);
    assert!((c["omega"].as_f64().unwrap() - 2.0).abs() < 1e-2);
    // One embedded raster per heat map in the SVG, not one element per cell.
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    assert_eq!(svg.matches("<image").count(), 1);
    assert!(svg.len() < 2_000_000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn map_json_is_bitwise_identical_for_one_and_two_threads() {
    let dir = temp_dir("threads");
    let mut bytes = Vec::new();
    for t in ["1", "2"] {
        let out = dir.join(format!("t{t}"));
        let o = strutt(&[
            "map",
            "--zeta",
            "0.03",
            "--omega",
            "0.3:3.5:57",
            "--kappa",
            "0:1:33",
            "--threads",
            t,
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!out.join("map.png").exists());
        bytes.push(std::fs::read(out.join("map.json")).unwrap());
    }
    assert!(
        bytes[0] == bytes[1],
        "map.json differs between --threads 1 and 2"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn omega_zeta_map_names_its_axis_zeta() {
    let dir = temp_dir("zeta");
    let out = dir.join("out");
    let o = strutt(&[
        "map",
        "--kappa",
        "0.3",
        "--omega",
        "1:3:21",
        "--zeta-axis",
        "0:0.1:11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("map.json")).unwrap()).unwrap();
    assert_eq!(v["zeta"].as_array().unwrap().len(), 11);
    assert!(v.get("kappa").is_none());
    assert!((v["critical"][0]["zeta"].as_f64().unwrap() - 0.075).abs() < 5e-3);
    assert!(out.join("map.png").is_file() && !out.join("map_pair.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = temp_dir("bad");
    let case = case_file(&dir);
    let cases: &[(&[&str], &str)] = &[
        (&["--omega", "3:1:10"], "--omega"),
        (&["--omega", "1:1:10"], "MIN < MAX"),
        (&["--omega", "0:2:10"], "Ω > 0"),
        (&["--omega", "-1:2:10"], "Ω > 0"),
        (&["--omega", "0.2:4:0"], "N ≥ 2"),
        (&["--omega", "nan:4:10"], "finite"),
        (&["--omega", "0.2:4"], "MIN:MAX:N"),
        (&["--kappa", "0:2:10"], "[0, 1]"),
        (
            &["--kappa", "0:1:100000000", "--omega", "0.2:4:100000000"],
            "cap",
        ),
        (&["--zeta-axis", "0:0.1:5", "--kappa", "0:1:5"], "--kappa"),
        (&["--zeta", "nan"], "zeta"),
        (&["--threads", "0"], "--threads"),
        (&["--tolerance", "0"], "tolerance"),
    ];
    for (i, (extra, needle)) in cases.iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let mut args = vec![
            "map",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = strutt(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: `{needle}` not in: {err}");
        assert!(!out.exists(), "{extra:?} created the output directory");
    }
    // Without a case, an Ω × κ map needs ζ.
    let out = dir.join("noz");
    let o = strutt(&["map", "--omega", "0.5:2:5", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--zeta"));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
