//! The whole-drive linear tools end to end: instability of the linear orbit in margin / frc /
//! response, the static contact state of an under-pre-loaded drive, the nonlinear headline
//! when contact is lost, the settled check of `simulate`, the windup of `reverse`.
mod common;
use common::{DUAL_PINION as CASE, json, run};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    common::tmp("strutt-drivelin-cli", name)
}

fn variant(name: &str, edits: &[(&str, &str)]) -> PathBuf {
    common::variant("strutt-drivelin-cli", name, edits)
}

const WEAK: (&str, &str) = ("preload_torque = 100.0", "preload_torque = 40.0");

#[test]
fn margin_fails_in_the_641_rpm_tongue_and_names_it() {
    // 600–700 rpm holds the n = 1 primary (flip) tongue of the 128 Hz bull-gear mode
    // (`strutt floquet --rpm 641`: ρ = 1.016); the pre-load itself is ample there
    // (required × 1.2 < 100 N m), so only the instability fails the check.
    let p = variant(
        "hi",
        &[(
            "rpm_range = [5.0, 160.0]",
            "rpm_range = [600.0, 700.0]\npreload_points = 101",
        )],
    );
    let out = run(&["margin", p.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("UNSTABLE"), "{text}");
    assert!(text.contains("flip, n = 1 primary tongue"), "{text}");
    let v: serde_json::Value = {
        let out = run(&["margin", p.to_str().unwrap(), "--json"]);
        assert_eq!(out.status.code(), Some(1));
        let t = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(!t.contains("null"));
        serde_json::from_str(&t).unwrap()
    };
    let u = &v["preload"]["unstable"][0];
    let (a, b) = (
        u["rpm_from"].as_f64().unwrap(),
        u["rpm_to"].as_f64().unwrap(),
    );
    assert!(a <= 641.0 && b >= 641.0, "{a}–{b}");
    assert!(u["max_spectral_radius"].as_f64().unwrap() > 1.01);
    // A stable range below the tongue passes.
    let p = variant(
        "lo",
        &[(
            "rpm_range = [5.0, 160.0]",
            "rpm_range = [600.0, 630.0]\npreload_points = 31",
        )],
    );
    let out = run(&["margin", p.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn frc_and_preload_mark_the_unstable_speeds() {
    let d = tmp("frc");
    let v = json(&[
        "frc",
        CASE,
        "--rpm-min",
        "630",
        "--rpm-max",
        "650",
        "--points",
        "21",
        "--out",
        d.to_str().unwrap(),
        "--no-charts",
        "--json",
    ]);
    let u: Vec<f64> = v["unstable_rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(u.contains(&641.0), "{u:?}");
    assert!(!u.contains(&630.0));
    let p641 = v["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["rpm"].as_f64() == Some(641.0))
        .unwrap();
    assert_eq!(p641["stability"]["instability"], "flip");
    let csv = std::fs::read_to_string(d.join("frc_drive.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with("contact_kept,orbit_stable,spectral_radius")
    );
    let d = tmp("pre");
    let out = run(&[
        "preload",
        CASE,
        "--rpm",
        "630:650:21",
        "--out",
        d.to_str().unwrap(),
        "--no-charts",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("orbit UNSTABLE: not claimed"), "{text}");
    assert!(
        text.contains("WARNING: the all-closed orbit is UNSTABLE"),
        "{text}"
    );
}

#[test]
fn response_of_an_under_preloaded_drive_uses_the_static_contact_state() {
    // 40 N m of pre-load against 1000 N m of load: mesh B is open at rest (release at
    // 2 R_G F_pre = 640 N m). The response analyses mesh A alone and says so; K_v is against
    // the true static force T_L / R_G.
    let p = variant("weak", &[WEAK]);
    let v = json(&[
        "response",
        p.to_str().unwrap(),
        "--rpm",
        "60",
        "--json",
        "--samples",
        "16",
    ]);
    let r = &v["response"];
    assert_eq!(r["engaged"], serde_json::json!([true, false]));
    let rg = v["drive"]["r_g"].as_f64().unwrap();
    let fa = 1000.0 / rg;
    assert!((r["static_force"][0].as_f64().unwrap() / fa - 1.0).abs() < 1e-12);
    assert_eq!(r["force"][1]["max"].as_f64(), Some(0.0));
    assert_eq!(v["headline"]["source"], "linear");
    assert!(v["contact_state"].as_str().unwrap().contains("OPEN"));
    assert!(
        v["method"]
            .as_str()
            .unwrap()
            .contains("static contact state")
    );
    let out = run(&["response", p.to_str().unwrap(), "--rpm", "60"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("mesh B is OPEN"), "{text}");
    assert!(
        text.contains("mesh B OPEN at rest, carries nothing"),
        "{text}"
    );
}

#[test]
fn contact_loss_headline_is_the_nonlinear_orbit_and_simulate_warns_until_settled() {
    // At 320.603 rpm the linear orbit opens both meshes; the headline is the nonlinear
    // periodic orbit (shooting). Independent reference: a long nonlinear run (1000 periods,
    // settled) whose last period is sampled at 64 points per period: F_A max agrees to 1e-3.
    // The default 50-period run is not settled and says so.
    let v = json(&[
        "response",
        CASE,
        "--rpm",
        "320.603",
        "--json",
        "--samples",
        "16",
    ]);
    assert_eq!(v["headline"]["source"], "nonlinear_orbit");
    let kv = v["headline"]["dynamic_factor"].as_f64().unwrap();
    let kv_lin = v["response"]["dynamic_factor"].as_f64().unwrap();
    assert!(kv < 1.6 && kv_lin > 2.0, "{kv} {kv_lin}");
    let fmax = v["headline"]["force"][0]["max"].as_f64().unwrap();
    let d = tmp("sim");
    let s = json(&[
        "simulate",
        CASE,
        "--rpm",
        "320.603",
        "--periods",
        "1000",
        "--out",
        d.to_str().unwrap(),
        "--no-plots",
        "--json",
    ]);
    assert_eq!(s["settled"]["settled"], true);
    let smax = s["last_period"]["force_a"][1].as_f64().unwrap();
    eprintln!("headline F_A max {fmax} vs 1000-period simulate {smax}; K_v {kv} (linear {kv_lin})");
    assert!((fmax / smax - 1.0).abs() < 1e-3);
    let out = run(&[
        "simulate",
        CASE,
        "--rpm",
        "320.6",
        "--out",
        d.to_str().unwrap(),
        "--no-plots",
    ]);
    // Not settled is a failed check of the run: exit 1 (the one exit policy).
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("NOT settled after 50 periods"), "{text}");
}

#[test]
fn reverse_windup_of_an_under_preloaded_drive() {
    // Hand formula along the static contact path: 2 (T_rel c1/2 + (T_L − T_rel) c1),
    // c1 = (1/k_m + r_p²/k_w)/R_G², T_rel = 2 R_G F_pre (1e-9 relative after the arcsec
    // conversion and JSON round trip).
    let p = variant("rweak", &[WEAK]);
    let d = tmp("rev");
    let v = json(&[
        "reverse",
        p.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--no-charts",
        "--samples",
        "100",
        "--json",
    ]);
    let m = &v["drive"];
    let (rp, rg, kw) = (
        m["r_p"].as_f64().unwrap(),
        m["r_g"].as_f64().unwrap(),
        m["worm_stiffness"].as_f64().unwrap(),
    );
    let c1 = (1.0 / 1e8 + rp * rp / kw) / (rg * rg);
    let t_rel = 2.0 * rg * 40.0 / rp;
    let hand =
        2.0 * (t_rel * c1 / 2.0 + (1000.0 - t_rel) * c1) * 180.0 / std::f64::consts::PI * 3600.0;
    let w = v["runs"][0]["elastic_windup_arcsec"].as_f64().unwrap();
    eprintln!("windup {w} arcsec vs hand {hand}");
    assert!((w / hand - 1.0).abs() < 1e-9);
}

/// A load reversed beyond the pre-load (T_L = −1601 N m, past the −1600 N m at which mesh A
/// lets go) opens mesh A at rest: mesh B carries the load, so K_v is taken on B. It was
/// max F_A / static F_A = x / 0 (exit 3, "non-finite response"). Checked against the
/// definition on the JSON's own forces (same numbers: tolerance 1e-12 relative) and against
/// the statics (F_A = 0; F_B = T_L / R_G, the whole load on one mesh, 1e-9).
#[test]
fn reversed_load_takes_the_dynamic_factor_on_mesh_b() {
    let p = variant(
        "reversed",
        &[("load_torque = 1000.0", "load_torque = -1601.0")],
    );
    let v = json(&["response", p.to_str().unwrap(), "--json"]);
    let r = &v["response"];
    assert_eq!(r["loaded_mesh"], "B");
    let st = [
        r["static_force"][0].as_f64().unwrap(),
        r["static_force"][1].as_f64().unwrap(),
    ];
    assert_eq!(st[0], 0.0);
    let r_g = 0.5 * 6e-3 * 192.0 * 20f64.to_radians().cos();
    assert!((st[1] / (1601.0 / r_g) - 1.0).abs() < 1e-9, "{st:?}");
    let kv = r["dynamic_factor"].as_f64().unwrap();
    let fmax = r["force"][1]["max"].as_f64().unwrap();
    assert!((kv / (fmax / st[1]) - 1.0).abs() < 1e-12 && kv.is_finite() && kv >= 1.0);
    let h = v["headline"]["dynamic_factor"].as_f64().unwrap();
    assert!(h.is_finite() && h >= 1.0, "{h}");
}
