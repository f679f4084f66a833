//! `strutt floquet` end to end: JSON fields, the κ = 0 closed form, exit codes.
use std::process::Command;

fn strutt(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
        .arg("floquet")
        .args(args)
        .output()
        .expect("run strutt")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = strutt(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

#[test]
fn json_has_the_documented_fields() {
    let v = json(&[
        "--zeta", "0.05", "--kappa", "0.3", "--omega", "1.95", "--json",
    ]);
    for key in [
        "multipliers",
        "spectral_radius",
        "monodromy",
        "trace",
        "det",
        "liouville_residual",
        "verdict",
        "instability",
        "exponents",
        "margin",
        "period",
        "params",
        "options",
        "version",
        "nearest_tongue",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}`");
    }
    // Inside the primary tongue: unstable by flip, still exit 0 (an analysis, not a check).
    assert_eq!(v["verdict"], "unstable");
    assert_eq!(v["instability"], "flip");
    let m = v["multipliers"].as_array().unwrap();
    let modulus = |z: &serde_json::Value| z[0].as_f64().unwrap().hypot(z[1].as_f64().unwrap());
    assert!(modulus(&m[0]) >= modulus(&m[1]), "descending modulus");
    assert_eq!(v["monodromy"].as_array().unwrap().len(), 2);
    assert_eq!(v["options"]["method"], "high_order");
}

#[test]
fn kappa_zero_matches_the_closed_form() {
    // μ = exp((−ζ ± i sqrt(1 − ζ²)) T): JSON floats round-trip exactly, the solver's κ = 0
    // path is closed-form; tolerance 1e-13 relative to |μ| (rounding of the phase ωT).
    let (zeta, omega): (f64, f64) = (0.05, 0.7);
    let v = json(&["--zeta", "0.05", "--kappa", "0", "--omega", "0.7", "--json"]);
    let t = 2.0 * std::f64::consts::PI / omega;
    let w = (1.0 - zeta * zeta).sqrt();
    let r = (-zeta * t).exp();
    let m = v["multipliers"].as_array().unwrap();
    for z in m {
        let (re, im) = (z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
        let exact_im = r * (w * t).sin() * im.signum();
        assert!((re - r * (w * t).cos()).abs() < 1e-13 * r);
        assert!((im - exact_im).abs() < 1e-13 * r);
    }
    assert!((v["spectral_radius"].as_f64().unwrap() - r).abs() < 1e-13 * r);
    assert_eq!(v["verdict"], "stable");
}

#[test]
fn text_output_explains_the_verdict() {
    let out = strutt(&["--zeta", "0.01", "--kappa", "0.3", "--omega", "0.985"]);
    assert_eq!(out.status.code(), Some(0));
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("divergence") && s.contains("+1"), "{s}");
    assert!(s.contains("Liouville residual"));
    assert!(s.contains("nearest tongue n = 2"));
}

#[test]
fn rk4_method_agrees() {
    let a = json(&[
        "--zeta", "0.05", "--kappa", "0.4", "--omega", "1.3", "--json",
    ]);
    let b = json(&[
        "--zeta", "0.05", "--kappa", "0.4", "--omega", "1.3", "--json", "--method", "rk4",
    ]);
    let (ra, rb) = (
        a["spectral_radius"].as_f64().unwrap(),
        b["spectral_radius"].as_f64().unwrap(),
    );
    // Both meet the default 1e-10 tolerance.
    assert!((ra - rb).abs() < 2e-10 * ra, "{ra} {rb}");
    assert_eq!(b["options"]["method"], "rk4");
}

#[test]
fn bad_input_exits_2() {
    for args in [
        &["--zeta", "0.05", "--kappa", "0.3", "--omega", "0"][..],
        &["--zeta", "NaN", "--kappa", "0.3", "--omega", "1"][..],
        &["--zeta=-0.1", "--kappa", "0.3", "--omega", "1"][..],
        &["--zeta", "0.05", "--kappa", "1.5", "--omega", "1"][..],
        &["--zeta", "0.05", "--omega", "1", "--tolerance", "0"][..],
        &["--zeta", "0.05", "--omega", "1", "--steps", "0"][..],
        &["--zeta", "0.05", "--omega", "1", "--method", "euler"][..],
        &["--kappa", "0.3", "--omega", "1"][..],
    ] {
        let out = strutt(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            out.stdout.is_empty(),
            "nothing printed on stdout for {args:?}"
        );
        assert!(!out.stderr.is_empty());
    }
}

#[test]
fn help_teaches_the_criterion() {
    let out = Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(["floquet", "--help"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("|tr Φ| < 1 + det Φ"), "{s}");
    assert!(s.contains("multipliers"));
}
