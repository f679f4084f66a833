//! Issue 12 commands end to end on the shipped drive: `response`, `frc`, `preload`,
//! `margin`, `simulate`, `reverse`; exit codes, determinism, bad input.
mod common;
use common::{DUAL_PINION as CASE, json, run};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    common::tmp("strutt-preload-cli", name)
}

fn variant(name: &str, from: &str, to: &str) -> PathBuf {
    common::variant("strutt-preload-cli", name, &[(from, to)])
}

#[test]
fn response_on_a_drive() {
    let v = json(&["response", CASE, "--rpm", "60", "--json", "--samples", "32"]);
    let r = &v["response"];
    let fb = r["force"][1]["min"].as_f64().unwrap();
    assert!(fb > 0.0);
    assert!(r["dynamic_factor"].as_f64().unwrap() > 1.0);
    assert_eq!(v["orbit"].as_array().unwrap().len(), 32);
    assert!(r["closure"].as_f64().unwrap() < 1e-9);
    // Single-mesh flags are refused.
    let out = run(&["response", CASE, "--zeta", "0.1"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn preload_writes_and_is_deterministic() {
    let d1 = tmp("pl1");
    let d2 = tmp("pl2");
    for d in [&d1, &d2] {
        let out = run(&[
            "preload",
            CASE,
            "--rpm",
            "5:160:40",
            "--out",
            d.to_str().unwrap(),
            "--no-charts",
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let a = std::fs::read(d1.join("preload.json")).unwrap();
    let b = std::fs::read(d2.join("preload.json")).unwrap();
    assert_eq!(a, b, "same input, same bytes");
    let csv = std::fs::read_to_string(d1.join("preload.csv")).unwrap();
    assert_eq!(csv.lines().count(), 41);
    // Bad axis: exit 2, nothing written.
    let d3 = tmp("pl3");
    let out = run(&[
        "preload",
        CASE,
        "--rpm",
        "0:160:40",
        "--out",
        d3.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rpm"));
    assert!(!d3.exists());
}

#[test]
fn margin_preload_check_fails_at_the_resonant_end_and_passes_below() {
    // The shipped range 5–160 rpm ends at 2 f_e = 128 Hz (bull-gear mode): required × 1.2
    // exceeds 100 N m there (exit 1, names the speeds); a range that stops at 150 rpm passes.
    let out = run(&["margin", CASE]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("FAIL at"), "{text}");
    let p = variant(
        "m150",
        "rpm_range = [5.0, 160.0]",
        "rpm_range = [5.0, 150.0]\npreload_points = 50",
    );
    let out = run(&["margin", p.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let p = variant(
        "mbad",
        "rpm_range = [5.0, 160.0]",
        "rpm_range = [5.0, 160.0]\npreload_factor = 0.5",
    );
    let out = run(&["margin", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("margin.preload_factor"));
}

#[test]
fn frc_simulate_reverse_on_a_drive() {
    let d = tmp("frc");
    let out = run(&[
        "frc",
        CASE,
        "--rpm-min",
        "300",
        "--rpm-max",
        "340",
        "--points",
        "9",
        "--out",
        d.to_str().unwrap(),
        "--no-charts",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("frc_drive.json")).unwrap()).unwrap();
    assert!(!v["opening_rpm"].as_array().unwrap().is_empty());
    let d = tmp("sim");
    // Ten periods with contact lost are not a settled run: the JSON is written and the
    // settling check fails the exit (1).
    let out = run(&[
        "simulate",
        CASE,
        "--rpm",
        "320",
        "--periods",
        "10",
        "--out",
        d.to_str().unwrap(),
        "--no-plots",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["settled"]["settled"], serde_json::json!(false));
    assert!(!v["events"][1]["separations"].as_array().unwrap().is_empty());
    let d = tmp("rev");
    let out = run(&[
        "reverse",
        CASE,
        "--out",
        d.to_str().unwrap(),
        "--no-charts",
        "--samples",
        "200",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("the pre-load buys"), "{text}");
    let p = variant("rbad", "[margin]", "[reverse]\nduration = 0.1\n\n[margin]");
    let out = run(&["reverse", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("reverse.duration"));
}

#[test]
fn report_preload_section_agrees_with_margin_and_reverse() {
    // The design report's pre-load section states the same numbers as `strutt margin`
    // (same 200 speeds over [margin] rpm_range, same factor) and `strutt reverse`.
    let d = tmp("report");
    let out = run(&["report", CASE, "--out", d.to_str().unwrap()]);
    // The margin check fails at 160 rpm: the report is written and the run exits 1.
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let res: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("results.json")).unwrap()).unwrap();
    let pre = &res["preload"];
    let margin = run(&["margin", CASE, "--json"]);
    let mj: serde_json::Value = serde_json::from_slice(&margin.stdout).unwrap();
    assert_eq!(pre["check"]["max_required"], mj["preload"]["max_required"]);
    assert_eq!(pre["check"]["pass"], mj["preload"]["pass"]);
    assert_eq!(pre["check"]["shortfalls"], mj["preload"]["shortfalls"]);
    let rev = json(&[
        "reverse",
        CASE,
        "--json",
        "--out",
        tmp("rev").to_str().unwrap(),
    ]);
    for i in 0..3 {
        assert_eq!(
            pre["reversal"][i]["lost_motion_arcsec"],
            rev["runs"][i]["lost_motion_arcsec"]
        );
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("Pre-load: do both meshes stay closed?"));
    assert!(md.contains("Margin check FAILS (factor 1.2)") && md.contains("160.0 rpm"));
    assert!(d.join("figures/drive_preload.svg").exists());
}

#[test]
fn sweep_continues_the_branch_and_checks_the_jump() {
    // 300–312 rpm, 1 rpm steps: the linear orbit grazes at ≈ 305.75 rpm and folds at
    // ≈ 306.01 rpm, where the up sweep jumps; the jump check passes (fold within one step).
    let d = tmp("sweep");
    let out = run(&[
        "sweep",
        CASE,
        "--rpm-min",
        "300",
        "--rpm-max",
        "312",
        "--points",
        "13",
        "--json",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let folds: Vec<f64> = v["fold_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        folds.iter().any(|f| (f - 306.014).abs() < 0.01),
        "{folds:?}"
    );
    let checks = v["jump_check"].as_array().unwrap();
    assert!(!checks.is_empty());
    assert!(checks.iter().all(|c| c["pass"] == true));
    assert!(d.join("branch_drive.csv").exists() && d.join("sweep_drive.svg").exists());
}
