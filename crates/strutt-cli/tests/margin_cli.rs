//! `strutt margin` output in the designer's terms (spur_19_87, rectangular mesh): four
//! significant figures in the text, the variation as peak-to-peak percent, the searched
//! upper limit stated (166.7 % = 1/(ε_α − 1), not "> 1"), and in the JSON every
//! speed-valued field with its pinion rpm and mesh frequency beside Ω (checked against the
//! hand conversion rpm = 60 Ω ω_n / (2π Z1), f_e = Z1 rpm / 60), and no null.
use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn margin(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_strutt"))
        .arg("margin")
        .arg(repo().join("reports/cases/spur_19_87.toml"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// The longest run of significant digits of any number in `s` (leading zeros and the
/// digits of an exponent excluded).
fn max_digits(s: &str) -> usize {
    let mut best = 0;
    for tok in s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-')) {
        let mant = tok.split('e').next().unwrap_or("");
        let digits: String = mant.chars().filter(|c| c.is_ascii_digit()).collect();
        let sig = digits.trim_start_matches('0').len();
        best = best.max(sig);
    }
    best
}

#[test]
fn margin_text_uses_four_figures_and_percent() {
    let (code, text) = margin(&[]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Δk_pp = 25.00 %"), "{text}");
    assert!(text.contains("searched up to 166.7 %"), "{text}");
    assert!(!text.contains("> 1 (no tongue)"), "{text}");
    // Numbers of the text: at most 4 significant figures (5 for a speed ≥ 10000 rpm, which
    // sig4 prints as an integer).
    for line in text.lines() {
        assert!(max_digits(line) <= 5, "too many digits: {line}");
    }
    // The tongue list names every tongue 5 … 28 with its centre in rpm: 5 … 21 open below
    // the searched limit, each on its line; 22 … 28 do not, one line for the run.
    for n in 5..=21 {
        assert!(text.contains(&format!("n = {n:<3}")), "n = {n} missing");
    }
    assert!(
        text.contains("n = 22–28  none opens up to Δk_pp = 166.7 %"),
        "{text}"
    );
}

fn check_speeds(v: &serde_json::Value, path: &str, conv: (f64, f64), checked: &mut usize) {
    let (omega_n, z1) = conv;
    let rpm_of = |w: f64| 60.0 * w * omega_n / (2.0 * std::f64::consts::PI * z1);
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let prefix = if k == "omega" {
                    Some("")
                } else {
                    k.strip_suffix("_omega")
                };
                if let Some(p) = prefix {
                    let sep = if p.is_empty() { "" } else { "_" };
                    let rk = format!("{p}{sep}rpm");
                    let hk = format!("{p}{sep}mesh_hz");
                    let (Some(r), Some(h)) = (m.get(&rk), m.get(&hk)) else {
                        panic!("{path}.{k}: no {rk}/{hk} beside it");
                    };
                    let pairs: Vec<(f64, f64, f64)> = match (x, r, h) {
                        (
                            serde_json::Value::Array(a),
                            serde_json::Value::Array(b),
                            serde_json::Value::Array(c),
                        ) => a
                            .iter()
                            .zip(b)
                            .zip(c)
                            .map(|((a, b), c)| {
                                (
                                    a.as_f64().unwrap(),
                                    b.as_f64().unwrap(),
                                    c.as_f64().unwrap(),
                                )
                            })
                            .collect(),
                        _ => vec![(
                            x.as_f64().unwrap(),
                            r.as_f64().unwrap(),
                            h.as_f64().unwrap(),
                        )],
                    };
                    for (w, r, h) in pairs {
                        assert!(
                            (r - rpm_of(w)).abs() < 1e-9 * r.abs().max(1.0),
                            "{path}.{rk}"
                        );
                        assert!(
                            (h - z1 * r / 60.0).abs() < 1e-9 * h.abs().max(1.0),
                            "{path}.{hk}"
                        );
                        *checked += 1;
                    }
                }
                check_speeds(x, &format!("{path}.{k}"), conv, checked);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                check_speeds(x, &format!("{path}[{i}]"), conv, checked);
            }
        }
        serde_json::Value::Null => panic!("{path}: null in the margin JSON"),
        _ => {}
    }
}

#[test]
fn margin_json_has_rpm_and_hz_beside_every_omega() {
    let (code, out) = margin(&["--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let omega_n = v["conversion"]["omega_n"].as_f64().unwrap();
    let z1 = v["conversion"]["pinion_teeth"].as_f64().unwrap();
    assert_eq!(z1, 19.0);
    // The operating range is the case's 500–3000 rpm, f_e = 19 · 500 / 60 = 158.33 Hz.
    assert!((v["range"]["rpm"][0].as_f64().unwrap() - 500.0).abs() < 1e-9);
    assert!((v["range"]["mesh_hz"][0].as_f64().unwrap() - 19.0 * 500.0 / 60.0).abs() < 1e-9);
    assert!((v["variation_max"].as_f64().unwrap() - 1.0 / 0.6).abs() < 1e-12);
    let mut checked = 0;
    for key in [
        "range",
        "worst_margin",
        "tongues",
        "headroom",
        "min_headroom",
        "critical",
        "search",
        "nearest",
        "open_tongues",
        "checks",
    ] {
        check_speeds(&v[key], key, (omega_n, z1), &mut checked);
    }
    assert!(checked > 100, "{checked}");
}

/// The article's baseline (cosine κ = 0.1, 30–100 rpm) has ~170 tongue centres in its range,
/// none of which opens up to κ = 1: they are one line in the text (each stays in the JSON),
/// and the JSON count matches the orders the line names.
#[test]
fn closed_tongues_are_one_line_in_the_text() {
    let run = |json: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_strutt"));
        c.arg("margin")
            .arg(repo().join("reports/cases/baseline.toml"));
        if json {
            c.arg("--json");
        }
        let out = c.output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = run(false);
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("none opens up to κ = 1.000"))
        .collect();
    assert_eq!(lines.len(), 1, "{text}");
    assert!(text.lines().count() < 40, "{text}");
    let v: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    let tongues = v["tongues"].as_array().expect("tongues in the JSON");
    let orders: Vec<u64> = tongues
        .iter()
        .map(|t| t["order"].as_u64().unwrap())
        .collect();
    let (lo, hi) = (orders.iter().min().unwrap(), orders.iter().max().unwrap());
    assert!(lines[0].contains(&format!("n = {lo}–{hi}")), "{}", lines[0]);
    assert_eq!(orders.len() as u64, hi - lo + 1);
}
