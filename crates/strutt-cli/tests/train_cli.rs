//! The gear-train commands from the command line: modes, floquet, response, map and preload
//! on `[train]` cases, their JSON against the library (the same numbers), exit codes and the
//! errors that name the key or flag.

mod common;
use common::{json, run, tmp};

fn case(name: &str) -> String {
    format!(
        "{}/../../reports/cases/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// `modes --json` on the robot joint equals the study, and the bull-gear mode's damping
/// lies far below both input ratios (4 % meshes, 3 % worms: the issue measured 1.08 %,
/// because the bull gear's inertia carries no damper of its own).
#[test]
fn modes_json_is_the_study() {
    let v = json(&["modes", &case("robot_joint"), "--json"]);
    let c = strutt_study::TrainCase::load(std::path::Path::new(&case("robot_joint"))).unwrap();
    let r = strutt_study::modes::modes_study(&c, 4, c.rpm_range).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), r.modes.len());
    // The JSON's decimal round trip and the binary's separate build: 1e-13 relative.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs();
    for (a, b) in modes.iter().zip(&r.modes) {
        assert!(close(
            a["frequency_hz"].as_f64().unwrap(),
            b.mode.frequency_hz
        ));
        assert!(close(a["damping_ratio"].as_f64().unwrap(), b.damping_ratio));
    }
    let z0 = r.modes[0].damping_ratio;
    assert!(z0 < 0.03, "{z0}");
    assert_eq!(v["form"], "train");
}

/// `floquet` on a train case: verdict consistent with ρ ± δρ, Liouville residual small, and
/// the JSON number equal to the library's.
#[test]
fn floquet_train_verdict_is_consistent() {
    let v = json(&["floquet", &case("robot_joint"), "--rpm", "480", "--json"]);
    let rho = v["spectral_radius"].as_f64().unwrap();
    let err = v["spectral_radius_error"].as_f64().unwrap();
    let verdict = v["verdict"].as_str().unwrap();
    let expect = if rho + err < 1.0 {
        "stable"
    } else if rho - err > 1.0 {
        "unstable"
    } else {
        "marginal"
    };
    assert_eq!(verdict, expect);
    assert!(v["liouville_residual"].as_f64().unwrap() < 1e-9);
    let c = strutt_study::TrainCase::load(std::path::Path::new(&case("robot_joint"))).unwrap();
    let r = strutt_study::floquet::floquet_study(&c, Some(480.0), &Default::default()).unwrap();
    assert!((rho - r.spectral_radius).abs() <= 1e-13 * rho);
}

/// `response` exits 0 where every mesh stays closed and names the check.
#[test]
fn response_train_exit_and_check() {
    let out = run(&["response", &case("robot_joint"), "--rpm", "480"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("every engaged mesh stays closed"), "{text}");
}

/// Bad input on a train case: a speed below the work bound, a single-mesh flag, an unknown
/// mesh — exit 2, the flag named, nothing written.
#[test]
fn train_bad_inputs() {
    let dir = tmp("train-cli", "bad");
    for (args, key) in [
        (
            vec!["floquet", &case("robot_joint") as &str, "--rpm", "1e-9"],
            "--rpm",
        ),
        (
            vec!["response", &case("robot_joint"), "--zeta", "0.1"],
            "--zeta",
        ),
        (
            vec![
                "map",
                &case("robot_joint"),
                "--rpm",
                "100:200:3",
                "--mesh-phase",
                "0:1:4",
                "--mesh",
                "Z",
            ],
            "--mesh",
        ),
    ] {
        let mut a = args.clone();
        let d = dir.display().to_string();
        if a[0] == "map" {
            a.extend(["--out", &d]);
        }
        let out = run(&a);
        assert_eq!(out.status.code(), Some(2), "{a:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{a:?}: {err}");
    }
    assert!(!dir.exists());
}

/// `map` on a train case is the same bytes with one thread and with two.
#[test]
fn map_train_deterministic() {
    let (a, b) = (tmp("train-cli", "m1"), tmp("train-cli", "m2"));
    for (d, t) in [(&a, "1"), (&b, "2")] {
        let out = run(&[
            "map",
            &case("robot_joint"),
            "--rpm",
            "600:800:12",
            "--mesh-phase",
            "0:1:6",
            "--no-plots",
            "--threads",
            t,
            "--out",
            &d.display().to_string(),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(
        std::fs::read(a.join("map.json")).unwrap(),
        std::fs::read(b.join("map.json")).unwrap()
    );
}

/// `preload` on the robot joint: the empty band near the 1× resonance of the 206 Hz mode is
/// reported as a band, never as a number, and the case's 25 N m fails its check (exit 1).
#[test]
fn preload_train_reports_the_empty_band() {
    let d = tmp("train-cli", "pre");
    let out = run(&[
        "preload",
        &case("robot_joint"),
        "--rpm",
        "650:800:31",
        "--no-charts",
        "--out",
        &d.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("EMPTY BAND"), "{text}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("preload.json")).unwrap()).unwrap();
    let bands = v["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 1);
    let (lo, hi) = (
        bands[0]["from_rpm"].as_f64().unwrap(),
        bands[0]["to_rpm"].as_f64().unwrap(),
    );
    assert!(lo > 700.0 && hi < 750.0 && lo < hi, "{lo}–{hi}");
    // No required pre-load inside the band.
    for p in v["points"].as_array().unwrap() {
        let r = p["rpm"].as_f64().unwrap();
        if r > lo && r < hi {
            assert!(p.get("required").is_none(), "{p}");
        }
    }
}

/// `strutt campbell` on gear trains: the resonances in the range are the `modes` study's
/// (the same speeds bit for bit: one computation), ranked strongest first, with the chart.
#[test]
fn campbell_on_every_train_is_the_modes_study_in_the_range() {
    for case in ["robot_joint.toml", "azimuth_4pinion.toml", "two_stage.toml"] {
        let path = format!("{}/../../reports/cases/{case}", env!("CARGO_MANIFEST_DIR"));
        let dir =
            std::env::temp_dir().join(format!("strutt-campbell-{}-{case}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_strutt"))
            .args(["campbell", &path, "--json", "--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let c: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let m = std::process::Command::new(env!("CARGO_BIN_EXE_strutt"))
            .args(["modes", &path, "--json", "--orders", "8"])
            .output()
            .unwrap();
        let m: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
        let [lo, hi] = [0, 1].map(|i| c["rpm_range"][i].as_f64().unwrap());
        for kind in ["forced", "parametric"] {
            let want: Vec<&serde_json::Value> = m[kind]
                .as_array()
                .unwrap()
                .iter()
                .filter(|r| r["in_range"] == true)
                .collect();
            let got: Vec<&serde_json::Value> = c[kind].as_array().unwrap().iter().collect();
            assert_eq!(got, want, "{case} {kind}");
            for r in &got {
                let rpm = r["rpm"].as_f64().unwrap();
                assert!((lo..=hi).contains(&rpm), "{case}: {rpm}");
            }
            let s: Vec<f64> = got
                .iter()
                .map(|r| r["strength"].as_f64().unwrap())
                .collect();
            assert!(s.windows(2).all(|w| w[0] >= w[1]), "{case} {kind}: ranked");
        }
        assert!(!c["forced"].as_array().unwrap().is_empty(), "{case}");
        for f in [
            "campbell.json",
            "campbell.csv",
            "campbell.svg",
            "campbell.png",
        ] {
            assert!(dir.join(f).exists(), "{case}: {f}");
        }
    }
}
