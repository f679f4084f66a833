//! `strutt map` with a stack of maps: sub-directories, stack.json, the summary chart, and
//! bad input refused (exit 2) with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn strutt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .output()
        .expect("run strutt")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt_stack_cli_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 30 × 20 grid; `extra` is appended to the [map] section.
fn case_file(dir: &Path, extra: &str) -> PathBuf {
    let p = dir.join("drive.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"drive\"\n[model]\nzeta = 0.05\nomega = 1.2\nstiffness = {{ kind = \"cosine\", kappa = 0.3 }}\n[map]\nomega = \"0.5:3:30\"\nkappa = \"0:0.9:20\"\n{extra}"
        ),
    )
    .unwrap();
    p
}

#[test]
fn case_file_stack_writes_sub_maps_stack_json_and_chart() {
    let dir = temp_dir("case");
    let case = case_file(
        &dir,
        "stack = { parameter = \"zeta\", values = [0.01, 0.05] }\n",
    );
    let out = dir.join("out");
    let o = strutt(&[
        "map",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for sub in ["zeta=0.01", "zeta=0.05"] {
        for f in [
            "map.json",
            "map.svg",
            "map.png",
            "map_pair.svg",
            "map_pair.png",
        ] {
            assert!(out.join(sub).join(f).is_file(), "missing {sub}/{f}");
        }
    }
    for f in ["stack.json", "stack_critical.svg", "stack_critical.png"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("stack.json")).unwrap()).unwrap();
    assert_eq!(v["tool"], "strutt");
    assert!(v["version"].is_string());
    assert_eq!(v["parameter"], "zeta");
    assert_eq!(v["values"], serde_json::json!([0.01, 0.05]));
    assert!(v["options"].is_object());
    let crit = v["critical"].as_array().unwrap();
    assert_eq!(crit.len(), 2);
    for (c, z) in crit.iter().zip([0.01, 0.05]) {
        let k1 = c
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["order"] == 1)
            .expect("tongue 1")["kappa"]
            .as_f64()
            .unwrap();
        assert!(
            (k1 - 4.0 * z).abs() < z * z * z + 1e-6,
            "κ_c = {k1} at ζ = {z}"
        );
    }
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        summary["maps"],
        serde_json::json!(["zeta=0.01", "zeta=0.05"])
    );
    // Nothing half-written.
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.ends_with(".tmp"), "left over {n}");
    }
}

#[test]
fn flag_stack_sub_map_equals_the_plain_map_at_that_value() {
    let dir = temp_dir("flag");
    let case = case_file(&dir, "");
    let out = dir.join("stack");
    let o = strutt(&[
        "map",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--stack",
        "zeta=0.02,0.08",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("stack.json").is_file());
    assert!(!out.join("stack_critical.png").exists(), "--no-plots");
    let plain = dir.join("plain");
    let o = strutt(&[
        "map",
        case.to_str().unwrap(),
        "--out",
        plain.to_str().unwrap(),
        "--no-plots",
        "--zeta",
        "0.08",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("zeta=0.08/map.json")).unwrap(),
        std::fs::read(plain.join("map.json")).unwrap(),
        "a stacked map differs from the plain map"
    );
}

#[test]
fn bad_stack_input_exits_2_and_writes_nothing() {
    let dir = temp_dir("bad");
    let case = case_file(&dir, "");
    let cases: &[(&[&str], &str)] = &[
        (&["--stack", "zeta=-0.1"], "--stack"),
        (&["--stack", "zeta="], "--stack"),
        (&["--stack", "damping=0.1"], "damping"),
        (&["--stack", "zeta=0.1,abc"], "abc"),
        (&["--stack", "zeta=nan"], "--stack"),
        (&["--stack", "contact_ratio=1.5"], "parameter"),
        (&["--stack", "zeta=0.01,0.05", "--shard", "1/2"], "--shard"),
    ];
    for (i, (extra, needle)) in cases.iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let mut a = vec![
            "map",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = strutt(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: `{needle}` not in {err}");
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    // In the case file: unknown keys, empty values, contact ratio with a cosine stiffness.
    for (i, (extra, needle)) in [
        (
            "stack = { parameter = \"zeta\", values = [] }\n",
            "map.stack.values",
        ),
        (
            "stack = { parameter = \"zeta\", values = [0.1], x = 1 }\n",
            "x",
        ),
        (
            "stack = { parameter = \"contact_ratio\", values = [1.5] }\n",
            "map.stack.parameter",
        ),
        (
            "stack = { parameter = \"zeta\", values = [0.1, inf] }\n",
            "map.stack",
        ),
    ]
    .iter()
    .enumerate()
    {
        let d = temp_dir(&format!("badcase{i}"));
        let case = case_file(&d, extra);
        let out = d.join("out");
        let o = strutt(&[
            "map",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra}: {err}");
        assert!(err.contains(needle), "{extra}: `{needle}` not in {err}");
        assert!(!out.exists(), "{extra} wrote {}", out.display());
    }
}
