//! Issue 10, "Honest, readable output": what a new-user trial found in the CLI outputs —
//! contact labels that disagree with the separation they report, error messages that name
//! the wrong method or the wrong line, unexplained columns, the static deflection hidden in
//! the DTE, `null` in an exit-0 JSON.
use std::path::{Path, PathBuf};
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
    let d = std::env::temp_dir().join(format!("strutt-honest-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output, what: &str) {
    assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(o));
}

/// Every sweep point's contact label agrees with its separation fraction and its extrema
/// (b the backlash half-width): `no_impact` ⇔ x_min > b ⇔ separation 0; `single_sided` ⇔
/// −b ≤ x_min ≤ b ⇔ separation > 0. Returns (no_impact, single_sided, double_sided) counts.
fn contact_consistent(sweep: &Path, b: f64) -> [usize; 3] {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sweep.join("sweep.json")).unwrap()).unwrap();
    let mut n = [0; 3];
    for dir in ["up", "down"] {
        for p in v["sweep"][dir]["points"].as_array().unwrap() {
            let contact = p["contact"].as_str().unwrap();
            let sep = p["force"]["separation_fraction"].as_f64().unwrap();
            let xmin = p["min"].as_f64().unwrap();
            let at = p["omega"].as_f64().unwrap();
            match contact {
                "no_impact" => {
                    n[0] += 1;
                    assert!(
                        sep == 0.0 && xmin > b,
                        "{dir} Ω = {at}: {contact} {sep} {xmin}"
                    );
                }
                "single_sided" => {
                    n[1] += 1;
                    assert!(
                        sep > 0.0 && xmin <= b && xmin >= -b,
                        "{dir} Ω = {at}: {contact} {sep} {xmin}"
                    );
                }
                "double_sided" => {
                    n[2] += 1;
                    assert!(xmin < -b, "{dir} Ω = {at}: {contact} {xmin}");
                }
                c => panic!("unknown contact {c}"),
            }
        }
    }
    // The CSV states the same (its contact column beside separation_fraction).
    let csv = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (c, s) = (col("contact"), col("separation_fraction"));
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let sep: f64 = f[s].parse().unwrap();
        assert_eq!(f[c] == "no_impact", sep == 0.0, "csv row {l}");
    }
    n
}

/// The 19/87 spur pair (rectangular mesh, 30 µm backlash half-width) stays in drive-side
/// contact over 500–3000 rpm (x_min ≥ 2.3 l_c > b = 1.73 l_c): every point is `no_impact`
/// with separation 0. Before the fix every point was labelled "single sided" because the
/// RK4 crossing counter also counted the stiffness jumps of the rectangular mesh.
#[test]
fn spur_sweep_contact_agrees_with_separation() {
    let d = tmp("spur-sweep");
    let o = run(&[
        "sweep",
        &case("spur_19_87.toml"),
        "--rpm",
        "500:3000:6",
        "--no-plots",
        "--no-hb",
        "--out",
        d.to_str().unwrap(),
    ]);
    ok(&o, "sweep");
    let b = 30e-6 / 1.738221406947951e-05; // b / l_c of the case (l_c = F_m / k_m)
    let n = contact_consistent(&d, b);
    assert_eq!(n, [12, 0, 0], "{n:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("single sided"), "{text}");
}

/// The backlash case separates near its resonance: there the label is single sided with a
/// separation fraction > 0, elsewhere no impact with 0 — never one without the other.
#[test]
fn backlash_sweep_contact_agrees_with_separation() {
    let d = tmp("bl-sweep");
    let o = run(&[
        "sweep",
        &case("backlash.toml"),
        "--omega",
        "0.5:1.3:9",
        "--no-plots",
        "--no-hb",
        "--out",
        d.to_str().unwrap(),
    ]);
    ok(&o, "sweep");
    let n = contact_consistent(&d, 1.0);
    assert!(n[0] > 0 && n[1] > 0, "both labels must occur: {n:?}");
}

/// A periodic response of a piecewise mesh that does not converge names its method (shooting
/// on the exact piecewise flow), not "H = 0" of a harmonic balance it did not use.
#[test]
fn piecewise_failure_names_the_exact_flow() {
    // Undamped spur pair at Ω = 0.5: Newton on the exact flow stalls (residual ≈ 0.3).
    let o = run(&[
        "response",
        &case("spur_19_87.toml"),
        "--omega",
        "0.5",
        "--zeta",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("shooting on the exact piecewise flow"), "{e}");
    assert!(!e.contains("H = 0"), "{e}");
}

fn write_case(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const GEAR: &str = "[gear]\npinion_teeth = 23\ngear_teeth = 71\nmodule_mm = 3.0\n\
    pinion_inertia = 1.0e-3\ngear_inertia = 0.06\nmesh_stiffness = 5e8\n";

/// The stiffness given twice — two forms of the rectangular shape in one table, or the
/// `stiffness` key and a `[gear.stiffness]` table, or a repeated key — is refused with
/// exit 2 at the line and column of the offending key (not "line 1, column 1"), naming
/// the key; nothing is written.
#[test]
fn stiffness_given_twice_is_located_and_named() {
    let d = tmp("dup");
    let out = d.join("o");
    let cases = [
        (
            "forms.toml",
            format!(
                "{GEAR}stiffness = {{ kind = \"rectangular\", contact_ratio = 1.55, variation_pp = 30.0, stiffness_ratio = 0.7 }}\ndamping_ratio = 0.04\ntorque = 250.0\npinion_speed_rpm = 3000\n"
            ),
            "line 8, column 1",
            "`gear.stiffness` = stiffness_ratio and variation_pp (both given)",
        ),
        (
            "table.toml",
            format!(
                "{GEAR}stiffness = {{ kind = \"cosine\", kappa = 0.1 }}\ndamping_ratio = 0.04\ntorque = 250.0\n\n[gear.stiffness]\nkind = \"cosine\"\nkappa = 0.2\n"
            ),
            "line 12, column 7",
            "duplicate key `gear.stiffness`: `stiffness` is given twice (first at line 8",
        ),
        (
            "key.toml",
            format!("{GEAR}damping_ratio = 0.04\nmesh_stiffness = 6e8\ntorque = 250.0\n"),
            "line 9, column 1",
            "duplicate key `gear.mesh_stiffness`",
        ),
    ];
    for (name, text, at, what) in cases {
        let p = write_case(&d, name, &text);
        let o = run(&["floquet", p.to_str().unwrap(), "--omega", "1.0", "--json"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("TOML parse error at {at}")),
            "{name}: {e}"
        );
        assert!(e.contains(what), "{name}: {e}");
        assert!(!e.contains("line 1, column 1"), "{name}: {e}");
        let o = run(&[
            "simulate",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(!out.exists(), "{name}: wrote output");
    }
}
