//! Whole-drive commands end to end: `strutt modes`, `strutt floquet` on a [drive] case,
//! bad input (exit 2 naming the key), the mesh-B-open finding.
mod common;
use common::{DUAL_PINION as CASE, json, run};
use std::path::PathBuf;

fn variant(name: &str, from: &str, to: &str) -> PathBuf {
    common::variant("strutt-drive-cli", name, &[(from, to)])
}

#[test]
fn modes_of_the_shipped_drive() {
    // docs/theory.md §5: ≈128 Hz and a close pair ≈863 / 872 Hz (three significant figures: 0.5 %).
    let v = json(&["modes", CASE, "--json"]);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    for (m, f) in modes.iter().zip([128.0, 863.0, 872.0]) {
        let hz = m["frequency_hz"].as_f64().unwrap();
        assert!((hz / f - 1.0).abs() < 5e-3, "{hz} vs {f}");
    }
    // Primary n = 1 of the bull-gear mode: f_e = 2 f_0 → rpm = 60 · 2 f_0 / 24.
    let f0 = modes[0]["frequency_hz"].as_f64().unwrap();
    let res = v["resonances"].as_array().unwrap();
    let p1 = res
        .iter()
        .find(|r| r["kind"] == "primary" && r["order"] == 1 && r["modes"][0] == 0)
        .unwrap();
    assert!((p1["rpm"].as_f64().unwrap() - 60.0 * 2.0 * f0 / 24.0).abs() < 1e-9);
    assert!(v["contact_state"].as_str().unwrap().contains("in contact"));
}

#[test]
fn floquet_on_the_drive() {
    let v = json(&[
        "floquet",
        CASE,
        "--rpm",
        "641",
        "--mesh-phase",
        "0",
        "--json",
    ]);
    for key in [
        "multipliers",
        "spectral_radius",
        "verdict",
        "instability",
        "liouville_residual",
        "monodromy",
        "tongue",
        "rpm",
        "spectral_radius_error",
        "period_s",
        "statics",
        "train",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["multipliers"].as_array().unwrap().len(), 6);
    assert_eq!(v["monodromy"].as_array().unwrap().len(), 6);
    // At 641 rpm (primary tongue of the bull-gear mode, γ = 0) the drive is unstable by flip;
    // γ = 1/2 cancels that tongue to first order and the point is stable.
    assert_eq!(v["verdict"], "unstable");
    assert_eq!(v["instability"], "flip");
    assert_eq!(v["tongue"]["modes"][0], 0);
    assert!(v["liouville_residual"].as_f64().unwrap() < 1e-11);
    let w = json(&[
        "floquet",
        CASE,
        "--rpm",
        "641",
        "--mesh-phase",
        "0.5",
        "--json",
    ]);
    assert_eq!(w["verdict"], "stable");
    // --omega gives the same point as --rpm (Ω printed and re-read: round-trip exact; ρ to
    // 1e-12 since the rpm ↔ Ω conversion is re-done in floating point).
    // Ω of mesh A = 2π · 24 · rpm / 60 / ω_ref.
    let omega_ref = v["omega_ref"].as_f64().unwrap();
    let om = (2.0 * std::f64::consts::PI * 24.0 * 641.0 / 60.0 / omega_ref).to_string();
    let u = json(&[
        "floquet",
        CASE,
        "--omega",
        &om,
        "--mesh-phase",
        "0",
        "--json",
    ]);
    let (a, b) = (
        u["spectral_radius"].as_f64().unwrap(),
        v["spectral_radius"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-12 * b, "{a} {b}");
}

#[test]
fn bad_input_names_the_key() {
    for (name, from, to, key) in [
        (
            "zero_inertia",
            "gear_inertia = 46.101",
            "gear_inertia = 0.0",
            "drive.gear_inertia",
        ),
        (
            "neg_pinion",
            "pinion_inertia = 3.255e-2",
            "pinion_inertia = -1.0",
            "drive.pinion_inertia",
        ),
        (
            "nan",
            "worm_stiffness = 5.0e5",
            "worm_stiffness = nan",
            "drive.worm_stiffness",
        ),
        (
            "phase",
            "mesh_phase = 0.0",
            "mesh_phase = 1.0",
            "drive.mesh_phase",
        ),
        (
            "zero_km",
            "mesh_stiffness = 1.0e8",
            "mesh_stiffness = 0.0",
            "drive.mesh_stiffness",
        ),
        (
            "unknown",
            "worm_stiffness = 5.0e5",
            "worm_stiffness = 5.0e5\nworm_stifness = 1.0",
            "worm_stifness",
        ),
    ] {
        let p = variant(name, from, to);
        for cmd in [
            vec!["modes", p.to_str().unwrap()],
            vec!["floquet", p.to_str().unwrap(), "--rpm", "100"],
        ] {
            let out = run(&cmd);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{name}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains(key), "{name}: {err}");
            assert!(out.stdout.is_empty(), "{name}: wrote output");
        }
    }
    for (args, key) in [
        (
            vec!["floquet", CASE, "--rpm", "100", "--mesh-phase", "1.2"],
            "--mesh-phase",
        ),
        (
            vec!["floquet", CASE, "--rpm", "100", "--mesh-phase", "NaN"],
            "--mesh-phase",
        ),
        (vec!["floquet", CASE, "--rpm=-3"], "--rpm"),
        (
            vec!["floquet", CASE, "--rpm", "100", "--kappa", "1.5"],
            "--kappa",
        ),
        (
            vec!["floquet", CASE, "--rpm", "100", "--zeta", "0.1"],
            "--zeta",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(key),
            "{args:?}"
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn mesh_b_open_is_a_finding() {
    // Mesh B lets go at T_L = 2 R_G F_pre = 2 R_G T_pre / r_p = 1600 N m; at 2000 N m the
    // statics find it open and every output says so; the linear tools analyse mesh A alone.
    let p = variant("open", "load_torque = 1000.0", "load_torque = 2000.0");
    let v = json(&["floquet", p.to_str().unwrap(), "--rpm", "100", "--json"]);
    assert_eq!(v["statics"]["state"][1], "open");
    assert_eq!(v["statics"]["force"][1], 0.0);
    let m = json(&["modes", p.to_str().unwrap(), "--json"]);
    assert!(m["contact_state"].as_str().unwrap().contains("OPEN"));
    let text = run(&["modes", p.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("OPEN"));
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-drive-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn drive_map_bytes_do_not_depend_on_threads() {
    let (a, b) = (tmpdir("map1"), tmpdir("map2"));
    for (dir, t) in [(&a, "1"), (&b, "2")] {
        let out = run(&[
            "map",
            CASE,
            "--rpm",
            "600:680:12",
            "--mesh-phase",
            "0:1:8",
            "--no-plots",
            "--json",
            "--threads",
            t,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (x, y) = (
        std::fs::read(a.join("map.json")).unwrap(),
        std::fs::read(b.join("map.json")).unwrap(),
    );
    assert_eq!(x, y);
    let v: serde_json::Value = serde_json::from_slice(&x).unwrap();
    assert!(!String::from_utf8_lossy(&x).contains("null"));
    // Boundaries of the bull-gear primary tongue at γ = 0, labelled flip / mode 0.
    let b0 = v["boundaries"].as_array().unwrap();
    assert!(!b0.is_empty());
    assert!(b0.iter().all(|b| b["tongue"]["modes"][0] == 0));
}

#[test]
fn drive_map_bad_axis_writes_nothing() {
    for (args, key) in [
        (
            vec!["--rpm", "600:680:12", "--mesh-phase", "0:1.5:8"],
            "--mesh-phase",
        ),
        (vec!["--rpm", "600:680:0"], "--rpm"),
        (vec!["--rpm", "600:680:12", "--kappa", "0:1.2:4"], "--kappa"),
        (
            vec!["--rpm", "600:680:12", "--stack", "zeta=0.1,0.2"],
            "--stack",
        ),
        (
            vec![
                "--rpm",
                "600:680:12",
                "--mesh-phase",
                "0:1:4",
                "--shard",
                "5/4",
            ],
            "--shard",
        ),
    ] {
        let d = tmpdir("bad");
        let mut a = vec!["map", CASE, "--out", d.to_str().unwrap()];
        a.extend(args.iter());
        let out = run(&a);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(key),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!d.exists(), "{args:?}: wrote output");
    }
}

/// The shipped drive's report is written in full, and since its pre-load margin check fails
/// at 160 rpm (as `strutt margin` says) the run exits 1 after writing, says so on stderr and
/// in the summary at the top; numbers in the text have 4 significant figures and the clear
/// mesh phases are given as intervals, not as a list of the 100 grid phases.
#[test]
fn drive_report_is_written() {
    let d = tmpdir("report");
    let out = run(&["report", CASE, "--out", d.to_str().unwrap(), "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("MARGIN CHECK FAILED (factor 1.2)") && err.contains("160.0 rpm"),
        "{err}"
    );
    for f in [
        "report.md",
        "index.html",
        "results.json",
        "figures/drive_map.svg",
        "figures/drive_campbell.png",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("Modes at mean stiffness") && md.contains("| 128.3 |"));
    let summary = md.lines().find(|l| l.starts_with("**Summary.**")).unwrap();
    assert!(summary.contains("MARGIN CHECK FAILED"), "{summary}");
    // Intervals of the 0.01 grid, not the list "γ ∈ {0.00, 0.01, …, 0.99}".
    assert!(md.contains("γ ∈ [0.00, 0.99]"), "{md}");
    assert!(!md.contains("0.01, 0.02"), "{md}");
    // Readable verdict and 4 significant figures, no debug words or 7-digit mantissas.
    assert!(md.contains("the drive is stable: ρ = 0.7817 < 1"), "{md}");
    assert!(
        !md.contains("instability none") && !md.contains("e3 N"),
        "{md}"
    );
    assert!(
        md.contains("F_A = 2402 N") && md.contains("0.03255 / 0.03255 kg m²"),
        "{md}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["modes"].as_array().unwrap().len(), 3);
    assert_eq!(v["failed_checks"].as_array().unwrap().len(), 1);
    assert_eq!(v["preload"]["check"]["pass"], false);
    // With the case's pre-load raised to 110 N m the margin check passes: exit 0.
    let p = variant(
        "report110",
        "preload_torque = 100.0",
        "preload_torque = 110.0",
    );
    let d2 = tmpdir("report110");
    let out = run(&["report", p.to_str().unwrap(), "--out", d2.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(d2.join("report.md")).unwrap();
    assert!(md.contains("margin check (factor 1.2) passes"), "{md}");
}

fn map_args<'a>(dir: &'a std::path::Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "map",
        CASE,
        "--rpm",
        "600:680:12",
        "--mesh-phase",
        "0:1:8",
        "--no-plots",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    a
}

fn ok(out: &std::process::Output) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Sharded (rows cut in N runs) and merged drive maps are byte for byte the one-shot map;
/// a shard count above the rows (8 here) is refused.
#[test]
fn drive_map_shards_merge_to_the_one_shot_bytes() {
    let one = tmpdir("shard-one");
    ok(&run(&map_args(&one, &[])));
    let want = std::fs::read(one.join("map.json")).unwrap();
    for n in [2usize, 3, 5] {
        let sh = tmpdir(&format!("shards-{n}"));
        for k in 1..=n {
            let id = format!("{k}/{n}");
            ok(&run(&map_args(&sh, &["--shard", &id])));
        }
        let merged = tmpdir(&format!("merged-{n}"));
        ok(&run(&[
            "merge",
            sh.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ]));
        assert_eq!(
            std::fs::read(merged.join("map.json")).unwrap(),
            want,
            "{n} shards"
        );
        // A missing shard is named.
        if n == 3 {
            std::fs::remove_file(sh.join("shard-0002-of-0003.shard")).unwrap();
            let out = run(&[
                "merge",
                sh.to_str().unwrap(),
                "--out",
                merged.to_str().unwrap(),
            ]);
            assert_eq!(out.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
        }
    }
    let sh = tmpdir("shards-9");
    let out = run(&map_args(&sh, &["--shard", "1/9"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard"));
}

/// An interrupted drive map (here: the final write fails, so its progress chunks stay)
/// continues from OUT/.progress, with some chunks lost and one cut short, and writes the
/// one-shot map's bytes.
#[test]
fn drive_map_resumes_to_the_one_shot_bytes() {
    let one = tmpdir("resume-one");
    ok(&run(&map_args(&one, &[])));
    let want = std::fs::read(one.join("map.json")).unwrap();
    let d = tmpdir("resume");
    // map.json as a directory: the final write fails, the chunks stay.
    std::fs::create_dir_all(d.join("map.json")).unwrap();
    let out = run(&map_args(&d, &[]));
    assert_ne!(out.status.code(), Some(0));
    let progress = d.join(".progress").join("map");
    let mut chunks: Vec<_> = std::fs::read_dir(&progress)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    chunks.sort();
    // One chunk per row here (8 rows, at most 16 chunks).
    assert_eq!(chunks.len(), 8, "{chunks:?}");
    std::fs::remove_file(&chunks[1]).unwrap();
    let bytes = std::fs::read(&chunks[3]).unwrap();
    std::fs::write(&chunks[3], &bytes[..bytes.len() / 2]).unwrap();
    std::fs::remove_dir(d.join("map.json")).unwrap();
    let out = run(&map_args(&d, &[]));
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("resumed: 6 of 8 chunks"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(d.join("map.json")).unwrap(), want);
    assert!(!progress.exists());
}
