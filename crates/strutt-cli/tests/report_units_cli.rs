//! `strutt report` in the designer's units (issue 10): the physical values of the spur
//! pair's report against hand conversions from its gear data, the largest amplitude over
//! the speed range against `strutt frc` on the same range, and readable text (no Rust debug
//! output, no 17-digit numbers) in both shipped single-mesh reports.
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn strutt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn case(name: &str) -> PathBuf {
    repo().join("reports/cases").join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "strutt-test-repunits-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The report of `file` (written once per test binary and case).
fn report(file: &'static str) -> &'static Path {
    static SPUR: OnceLock<PathBuf> = OnceLock::new();
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    let cell = if file == "spur_19_87.toml" {
        &SPUR
    } else {
        &BASE
    };
    cell.get_or_init(|| {
        let d = tmp(file.trim_end_matches(".toml"));
        let o = strutt()
            .arg("report")
            .arg(case(file))
            .arg("--out")
            .arg(&d)
            .output()
            .unwrap();
        // Exit 1 only for a failed cross-check (after writing everything); both are fine here.
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        d
    })
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The spur pair's scales by hand from its gear data (19/87 teeth, module 4 mm, α = 20°,
/// I1 = 2e-3, I2 = 0.35 kg m², k_m = 2.9e8 N/m, T1 = 180 N m): r = m Z cos α / 2,
/// F_m = T1 / r1, l_c = F_m / k_m, m_e = I1 I2 / (I1 r2² + I2 r1²), ω_n = sqrt(k_m / m_e).
struct Hand {
    km: f64,
    fm: f64,
    lc: f64,
    omega_n: f64,
}

fn hand() -> Hand {
    let ca = 20f64.to_radians().cos();
    let (r1, r2) = (0.5 * 0.004 * 19.0 * ca, 0.5 * 0.004 * 87.0 * ca);
    let km = 2.9e8;
    let fm = 180.0 / r1;
    let me = 2e-3 * 0.35 / (2e-3 * r2 * r2 + 0.35 * r1 * r1);
    Hand {
        km,
        fm,
        lc: fm / km,
        omega_n: (km / me).sqrt(),
    }
}

/// Section 5 of the spur report: DTE = x l_c, F = k_m l_c F̂, K_v = F_max / F_m and
/// rpm = 60 Ω ω_n / (2π Z1) from the hand scales, for the RK4 and the periodic-orbit columns
/// (tolerance 1e-12 relative: the same products in another order); the two independent
/// solvers agree on the DTE (1e-5 relative on mean/min/max of ≈ 47 µm, 1e-4 on the
/// amplitude, whose RK4 extremes are grid samples) and on the mesh force (0.5 %: both sample the force, 1012 and 512
/// times per period, and the rectangular stiffness jumps, so the sampled extremes differ by
/// up to |ΔF| over one sample; measured 0.17 % on F_max); the mean force equals F_m (the
/// mean-force identity ⟨k f(x)⟩ = F̄ with ⟨2ζx'⟩ = 0 over a period; 1e-3 relative for the
/// sampled means of the stepwise force).
#[test]
fn steady_state_in_micrometres_and_newtons_matches_hand_conversion() {
    let d = report("spur_19_87.toml");
    let r = json(&d.join("results.json"));
    let h = hand();
    let ss = &r["steady_state"];
    let ph = &ss["physical"];
    assert!(rel(f(&ph["mean_force_n"]), h.fm) < 1e-12);
    assert!(rel(f(&ph["static_deflection_um"]), 1e6 * h.lc) < 1e-12);
    // The case's backlash, 30 µm along the line of action.
    assert!(rel(f(&ph["backlash_um"]), 30.0) < 1e-12);
    let omega = f(&r["params"]["omega"]);
    let rpm = 60.0 * omega * h.omega_n / (2.0 * PI * 19.0);
    assert!((rpm - 1500.0).abs() < 1e-9, "{rpm}");
    let um = |x: f64| x * h.lc * 1e6;
    let n = |x: f64| x * h.km * h.lc;
    let st = &r["time_response"]["steady"];
    let hb = &ss["hb"];
    for (col, mean, min, max, force) in [
        (
            &ph["rk4"],
            f(&st["mean"]),
            f(&st["min"]),
            f(&st["max"]),
            &ss["rk4_force"],
        ),
        (
            &ph["hb"],
            f(&hb["mean"]),
            f(&hb["min"]),
            f(&hb["max"]),
            &hb["force"],
        ),
    ] {
        assert!(rel(f(&col["rpm"]), rpm) < 1e-12);
        assert!(rel(f(&col["mesh_hz"]), 19.0 * rpm / 60.0) < 1e-12);
        assert!(rel(f(&col["dte_mean_um"]), um(mean)) < 1e-12);
        assert!(rel(f(&col["dte_min_um"]), um(min)) < 1e-12);
        assert!(rel(f(&col["dte_max_um"]), um(max)) < 1e-12);
        assert!(rel(f(&col["dte_peak_to_peak_um"]), um(max - min)) < 1e-12);
        assert!(rel(f(&col["dte_amplitude_um"]), um(0.5 * (max - min))) < 1e-12);
        let fmax = n(f(&force["max"]));
        assert!(rel(f(&col["force_max_n"]), fmax) < 1e-12);
        assert!(rel(f(&col["force_min_n"]), n(f(&force["min"]))) < 1e-12);
        assert!(rel(f(&col["dynamic_factor"]), fmax / h.fm) < 1e-12);
        // Mean mesh force = F_m (mean-force identity).
        assert!(
            rel(f(&col["force_mean_n"]), h.fm) < 1e-3,
            "{}",
            f(&col["force_mean_n"])
        );
        // Contact all period at the operating point (min x − b̄ = 0.64 > 0).
        assert_eq!(f(&col["separation_fraction"]), 0.0);
    }
    let (a, b) = (&ph["rk4"], &ph["hb"]);
    for k in ["dte_mean_um", "dte_min_um", "dte_max_um"] {
        assert!(rel(f(&a[k]), f(&b[k])) < 1e-5, "{k}: {} vs {}", a[k], b[k]);
    }
    // The amplitude is a difference of extremes that RK4 samples on its grid: 1e-4 (the
    // report's own HB-vs-RK4 peak-to-peak figure is 3.6e-5).
    let k = "dte_amplitude_um";
    assert!(rel(f(&a[k]), f(&b[k])) < 1e-4, "{k}: {} vs {}", a[k], b[k]);
    for k in ["force_min_n", "force_max_n", "dynamic_factor"] {
        assert!(rel(f(&a[k]), f(&b[k])) < 5e-3, "{k}: {} vs {}", a[k], b[k]);
    }
    // The report prints these values (four significant figures) and explains the mean.
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    let g = strutt_report::design::text::g;
    for (name, k) in [
        ("DTE mean", "dte_mean_um"),
        ("DTE amplitude (half peak-to-peak)", "dte_amplitude_um"),
        ("mesh force max", "force_max_n"),
        ("dynamic factor K_v = F_max / F_m", "dynamic_factor"),
    ] {
        let row = format!("| {name} | {} | {} |", g(f(&a[k])), g(f(&b[k])));
        assert!(md.contains(&row), "missing row {row}");
    }
    assert!(md.contains("it includes the static deflection F_m / k_m = 17.38 µm"));
    // Section 1 states the designer's inputs: torque, STE and backlash in µm.
    assert!(md.contains("| T1 | pinion torque | 180.0 | N m |"));
    assert!(md.contains("| E1 | STE amplitude, order 1 | 3.000 | µm |"));
    assert!(
        md.contains(
            "| j_n = 2b | total backlash, normal (along the line of action) | 60.00 | µm |"
        )
    );
    // Section 2: the verdict in words.
    assert!(md.contains("| verdict | stable |"));
}

/// tables/steady_range.csv: one row per point of the range curve (results.json
/// steady_state.range_response), with rpm, Hz, µm, N and K_v from the hand scales
/// (1e-12 relative).
#[test]
fn range_csv_has_physical_columns_by_hand() {
    let d = report("spur_19_87.toml");
    let r = json(&d.join("results.json"));
    let h = hand();
    let pts = r["steady_state"]["range_response"].as_array().unwrap();
    let csv = std::fs::read_to_string(d.join("tables/steady_range.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("no column {name}: {head:?}"))
    };
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), pts.len());
    assert!(rows.len() > 100, "{}", rows.len());
    for (row, p) in rows.iter().zip(pts) {
        let omega = row[col("omega")];
        assert!(rel(omega, f(&p["omega"])) < 1e-15);
        let rpm = 60.0 * omega * h.omega_n / (2.0 * PI * 19.0);
        assert!(rel(row[col("pinion_rpm")], rpm) < 1e-12);
        assert!(rel(row[col("mesh_hz")], omega * h.omega_n / (2.0 * PI)) < 1e-12);
        let a = row[col("amplitude")];
        assert!(rel(row[col("dte_amplitude_um")], a * h.lc * 1e6) < 1e-12);
        let fmax = row[col("force_max")] * h.km * h.lc;
        assert!(rel(row[col("force_max_n")], fmax) < 1e-12);
        assert!(rel(row[col("dynamic_factor")], fmax / h.fm) < 1e-12);
    }
    // The speed range 500–3000 rpm is covered end to end.
    assert!((rows[0][col("pinion_rpm")] - 500.0).abs() < 1e-6);
    assert!((rows[rows.len() - 1][col("pinion_rpm")] - 3000.0).abs() < 1e-6);
}

/// The report's largest amplitude over the range against `strutt frc` over the same range
/// (500–3000 rpm): the curve's own largest point is frc's (1e-12 relative: the same solver
/// and options); the refined maximum lies between frc's neighbouring points and exceeds
/// frc's largest point by at most 1e-3 relative (a continuation step); and it is the
/// maximum of an independent fine scan of the periodic response between those neighbours
/// (201 points): no scan point exceeds it (1e-10 relative), and it exceeds the best scan
/// point by less than 1e-6 relative (the scan's spacing, quadratic near a maximum).
#[test]
fn largest_amplitude_agrees_with_frc() {
    let d = report("spur_19_87.toml");
    let r = json(&d.join("results.json"));
    let fd = tmp("frc");
    let o = strutt()
        .arg("frc")
        .arg(case("spur_19_87.toml"))
        .args([
            "--rpm-min",
            "500",
            "--rpm-max",
            "3000",
            "--no-charts",
            "--out",
        ])
        .arg(&fd)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let b = json(&fd.join("branch.json"));
    let pts = b["points"].as_array().unwrap();
    let (i, best) = pts
        .iter()
        .enumerate()
        .max_by(|a, b| f(&a.1["amplitude"]).total_cmp(&f(&b.1["amplitude"])))
        .unwrap();
    let a_frc = f(&best["amplitude"]);
    let m = &r["steady_state"]["range_max"];
    assert!(rel(f(&m["curve_max"]["amplitude"]), a_frc) < 1e-12);
    assert!(rel(f(&m["curve_max"]["omega"]), f(&best["omega"])) < 1e-12);
    let a = f(&m["amplitude"]);
    let w = f(&m["omega"]);
    let excess = (a - a_frc) / a_frc;
    eprintln!("report max {a} at Ω = {w}; strutt frc max {a_frc}: relative excess {excess:e}");
    assert!((-1e-12..1e-3).contains(&excess), "{excess}");
    assert!(i > 0 && i + 1 < pts.len());
    let (w0, w2) = (f(&pts[i - 1]["omega"]), f(&pts[i + 1]["omega"]));
    let (lo, hi) = (w0.min(w2), w0.max(w2));
    assert!(lo <= w && w <= hi, "{w} outside [{lo}, {hi}]");
    // Independent scan with the library.
    let c = strutt_model::Case::load(&case("spur_19_87.toml")).unwrap();
    let scan = (0..=200)
        .map(|k| {
            let q = c.params.with_omega(lo + (hi - lo) * k as f64 / 200.0);
            strutt_hb::periodic_response(&q, &strutt_hb::ResponseOptions::default())
                .unwrap()
                .amplitude
        })
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "fine scan max {scan}: report − scan = {:e} relative",
        (a - scan) / a
    );
    assert!(scan <= a * (1.0 + 1e-10), "{scan} > {a}");
    assert!((a - scan) / a < 1e-6, "{a} vs {scan}");
    // Physical values at the maximum (µm, N, K_v) and the text states them.
    let h = hand();
    let ph = &m["physical"];
    assert!(rel(f(&ph["dte_amplitude_um"]), a * h.lc * 1e6) < 1e-12);
    assert!(
        rel(
            f(&ph["dynamic_factor"]),
            f(&m["force"]["max"]) * h.km * h.lc / h.fm
        ) < 1e-12
    );
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    let g = strutt_report::design::text::g;
    assert!(md.contains(&format!(
        "Largest steady amplitude over the range {} (units of l_c, {} µm)",
        g(a),
        g(f(&ph["dte_amplitude_um"]))
    )));
    assert!(md.contains(&format!("K_v = {}", g(f(&ph["dynamic_factor"])))));
}

/// A run of 8 or more digits (a number printed with ~17 significant figures).
fn long_number(text: &str) -> Option<String> {
    let mut run = String::new();
    for ch in text.chars().chain(std::iter::once(' ')) {
        if ch.is_ascii_digit() {
            run.push(ch);
        } else {
            if run.len() >= 8 {
                return Some(run);
            }
            run.clear();
        }
    }
    None
}

/// Both shipped single-mesh reports read as text for a designer: no Rust debug output
/// (`None`, `Some(`, `Stable (`, struct braces) and no number with more than 7 digits in
/// report.md; the undamped map's tongues that all touch the axis are named together.
#[test]
fn report_text_has_no_debug_output_or_long_numbers() {
    for file in ["spur_19_87.toml", "baseline.toml"] {
        let md = std::fs::read_to_string(report(file).join("report.md")).unwrap();
        for bad in ["None", "Some(", "Stable (", "Unstable (", " { ", "{:", "}"] {
            assert!(!md.contains(bad), "{file}: report.md contains {bad:?}");
        }
        if let Some(n) = long_number(&md) {
            panic!("{file}: report.md prints {n}");
        }
        assert!(md.contains("Traced tongues: every tongue n = 1–"), "{file}");
        // A report that exits 0 holds no null in its results.json (an absent optional
        // field is left out, as in every other command's JSON).
        let json = std::fs::read_to_string(report(file).join("results.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert!(!has_null(&v), "{file}: results.json holds a null");
    }
    assert_eq!(
        long_number("κ₁ = 0.151385326193533"),
        Some("151385326193533".into())
    );
    assert_eq!(long_number("0.1514 and 14389 rpm"), None);
    // The spur pair's rectangular mesh speaks of Δk_pp in % in its κ-study findings.
    let md = std::fs::read_to_string(report("spur_19_87.toml").join("report.md")).unwrap();
    assert!(md.contains("### Δk_pp = 40.00 % (the study's largest)"));
    assert!(md.contains("at Δk_pp = 0 % and 0.6558 (11.40 µm) at Δk_pp = 40.00 %"));
    assert!(!md.contains("κ = 0.4000"));
}

fn has_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(has_null),
        serde_json::Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}
