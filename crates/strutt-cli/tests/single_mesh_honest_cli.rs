//! Issue 22, single mesh: a diverging sweep point is reported as diverged (no amplitude, no
//! non-finite number, exit 1 for the failed settling check), and an axis whose values are not
//! distinct in f64 is refused on every path (flags and case files, exit 2, nothing written).
use std::path::PathBuf;
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn case(name: &str) -> String {
    repo()
        .join("reports/cases")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .output()
        .expect("run strutt")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-single-honest-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Every number in `v` finite and no `null` anywhere (the JSON rule for computed numbers).
fn no_null(v: &serde_json::Value, at: &str) {
    match v {
        serde_json::Value::Null => panic!("null at {at}"),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| no_null(x, &format!("{at}[{i}]"))),
        serde_json::Value::Object(m) => {
            m.iter().for_each(|(k, x)| no_null(x, &format!("{at}.{k}")))
        }
        _ => {}
    }
}

/// The Hill equation x'' + 2ζx' + (1 + cos Ωτ) x = 0 is unstable from Ω ≈ 1.51 (ρ = 1.035)
/// to beyond 1.6 (ρ = 1.49): far beyond the backlash the κ = 1 backlash pair grows by ρ per
/// period without bound. Those points must say "diverged" (no amplitude in the text, JSON or
/// CSV; the evidence with its growth per period, which must be the Floquet ρ of
/// `strutt floquet` to 1e-4 — an independent integrator), the run exits 1 naming them, and
/// the bounded points below (ρ < 1) keep their amplitudes.
#[test]
fn diverging_sweep_points_are_diverged_not_amplitudes() {
    let out = tmp("diverge");
    let o = run(&[
        "sweep",
        &case("backlash.toml"),
        "--kappa",
        "1",
        "--omega",
        "1.45:1.6:16",
        "--no-hb",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("check failed") && err.contains("diverged") && err.contains("1.550"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let row = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("1.55000"))
        .expect("row Ω = 1.55");
    assert!(row.matches("diverged").count() == 2, "{row}");
    // No huge "amplitude" anywhere in the table.
    assert!(
        !stdout.contains("e+") && stdout.lines().all(|l| l.len() < 200),
        "{stdout}"
    );

    let v = json(&out.join("sweep.json"));
    no_null(&v, "sweep.json");
    let floquet = run(&[
        "floquet", "--zeta", "0.05", "--kappa", "1", "--omega", "1.55", "--json",
    ]);
    assert_eq!(floquet.status.code(), Some(0), "{}", text(&floquet));
    let fj: serde_json::Value = serde_json::from_slice(&floquet.stdout).unwrap();
    let rho = fj["spectral_radius"]
        .as_f64()
        .or_else(|| fj["result"]["spectral_radius"].as_f64())
        .unwrap_or_else(|| panic!("no spectral_radius in {fj}"));
    let mut diverged = 0;
    for dir in ["up", "down"] {
        for p in v["sweep"][dir]["points"].as_array().unwrap() {
            let w = p["omega"].as_f64().unwrap();
            match p["outcome"].as_str().unwrap() {
                "diverged" => {
                    diverged += 1;
                    for key in [
                        "amplitude",
                        "min",
                        "max",
                        "mean",
                        "rms",
                        "force",
                        "periodicity",
                    ] {
                        assert!(
                            p.get(key).is_none(),
                            "{dir} Ω = {w}: {key} on a diverged point"
                        );
                    }
                    let d = &p["divergence"];
                    assert!(d["criterion"].is_string() && d["bound"].as_f64().unwrap() > 0.0);
                    if (w - 1.55).abs() < 1e-12 && dir == "up" {
                        let g = d["growth_per_period"].as_f64().unwrap();
                        assert!((g / rho - 1.0).abs() < 1e-4, "growth {g} vs ρ {rho}");
                    }
                }
                _ => {
                    let a = p["amplitude"].as_f64().unwrap();
                    assert!(p.get("divergence").is_none());
                    if w < 1.495 {
                        // Bounded period-2 orbits with impacts (ρ < 1 there).
                        assert!(a > 10.0 && a < 100.0, "{dir} Ω = {w}: amplitude {a}");
                    }
                }
            }
        }
    }
    assert!(diverged >= 10, "{diverged} diverged points");
    // CSV: outcome `diverged` with empty value cells, never NaN or inf.
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(!csv.contains("NaN") && !csv.contains("inf"), "{csv}");
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let div: Vec<&Vec<&str>> = rows
        .iter()
        .filter(|r| r[col("outcome")] == "diverged")
        .collect();
    assert_eq!(div.len(), diverged);
    assert!(
        div.iter()
            .all(|r| r[col("amplitude")].is_empty() && r[col("xmax")].is_empty())
    );
}

/// A sweep with no diverging point is unaffected: exit 0, no `divergence` anywhere.
#[test]
fn bounded_sweep_exits_0_without_divergence() {
    let out = tmp("bounded");
    let o = run(&[
        "sweep",
        &case("backlash.toml"),
        "--omega",
        "0.5:1.3:9",
        "--no-hb",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = json(&out.join("sweep.json"));
    no_null(&v, "sweep.json");
    for dir in ["up", "down"] {
        for p in v["sweep"][dir]["points"].as_array().unwrap() {
            assert_ne!(p["outcome"], "diverged");
            assert!(p["amplitude"].as_f64().unwrap().is_finite());
        }
    }
}

/// 10 points over 0.2 … 0.2000000000000001 (a few ulp) would repeat values: refused with
/// exit 2 by every axis flag and by a case file's axis (string and table forms), the message
/// naming the flag (or quoting the key's line) and the requirement, nothing written.
#[test]
fn axis_over_one_ulp_is_refused_everywhere() {
    let ax = "0.2:0.2000000000000001:10";
    let flags: [(&str, &str, &str); 6] = [
        ("sweep", "backlash.toml", "--omega"),
        ("sweep", "spur_19_87.toml", "--rpm"),
        ("bifurcation", "backlash.toml", "--omega"),
        ("map", "baseline.toml", "--omega"),
        ("map", "baseline.toml", "--kappa"),
        ("campbell", "spur_19_87.toml", "--rpm"),
    ];
    for (cmd, file, flag) in flags {
        let out = tmp(&format!("axis-{cmd}-{}", flag.trim_start_matches('-')));
        let dir = out.join("o");
        let o = run(&[cmd, &case(file), flag, ax, "--out", dir.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd} {flag}: {}", text(&o));
        assert!(
            err.contains(flag) && err.contains("distinct"),
            "{cmd} {flag}: {err}"
        );
        assert!(!dir.exists(), "{cmd} {flag} wrote {}", dir.display());
    }
    let src = std::fs::read_to_string(case("backlash.toml")).unwrap();
    let line = "omega = { min = 0.5, max = 1.3, n = 81 }";
    assert!(
        src.contains(line),
        "the backlash case's [sweep] omega changed"
    );
    for (tag, axis) in [
        ("string", format!("omega = \"{ax}\"")),
        (
            "table",
            "omega = { min = 0.2, max = 0.2000000000000001, n = 10 }".to_string(),
        ),
    ] {
        let out = tmp(&format!("axis-case-{tag}"));
        let file = out.join("case.toml");
        std::fs::write(&file, src.replace(line, &axis)).unwrap();
        let dir = out.join("o");
        let o = run(&[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tag}: {}", text(&o));
        assert!(
            err.contains("omega") && err.contains("distinct"),
            "{tag}: {err}"
        );
        assert!(!dir.exists(), "{tag}: wrote {}", dir.display());
    }
    // A resolvable axis over the same place is accepted (the guard is not a blanket refusal).
    let out = tmp("axis-fine");
    let o = run(&[
        "sweep",
        &case("backlash.toml"),
        "--omega",
        "0.9:0.9000001:3",
        "--no-hb",
        "--no-plots",
        "--record-periods",
        "8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}
