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

/// JSON paths holding `null` in `v` (serde writes `None` and non-finite numbers as null).
fn nulls(v: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(path.to_string()),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                nulls(x, &format!("{path}[{i}]"), out);
            }
        }
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                nulls(x, &format!("{path}.{k}"), out);
            }
        }
        _ => {}
    }
}

fn json_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            json_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "json") {
            out.push(p);
        }
    }
}

/// No `null` in the JSON of an exit-0 run of the main commands — on stdout (`--json`) or in
/// the files written — on the spur pair (rectangular mesh, backlash, gear data), the
/// backlash and baseline cases, flags without a case file, and the whole drive. `None` values are omitted (with a
/// reason field where one is needed: `not_settled` beside a missing `settling_time`).
/// (`strutt report` is scanned by the report's own tests.)
#[test]
fn json_outputs_hold_no_null() {
    let d = tmp("nulls");
    let spur = case("spur_19_87.toml");
    let bl = case("backlash.toml");
    let base = case("baseline.toml");
    let drive = case("dual_pinion.toml");
    let o = |n: &str| d.join(n).to_string_lossy().into_owned();
    let runs: Vec<Vec<String>> = vec![
        vec!["floquet".into(), spur.clone()],
        // Parameters from flags alone (no case file, no gear data).
        vec![
            "response".into(),
            "--zeta".into(),
            "0.05".into(),
            "--kappa".into(),
            "0.2".into(),
            "--omega".into(),
            "1".into(),
        ],
        vec!["response".into(), spur.clone()],
        vec!["response".into(), bl.clone()],
        vec![
            "simulate".into(),
            spur.clone(),
            "--no-plots".into(),
            "--out".into(),
            o("sim"),
        ],
        // Too short to settle: settling_time is absent and not_settled says why.
        vec![
            "simulate".into(),
            bl.clone(),
            "--tau-end".into(),
            "20".into(),
            "--no-plots".into(),
            "--out".into(),
            o("sim-short"),
        ],
        vec![
            "frc".into(),
            spur.clone(),
            "--no-charts".into(),
            "--out".into(),
            o("frc"),
        ],
        vec![
            "sweep".into(),
            spur.clone(),
            "--rpm".into(),
            "500:3000:4".into(),
            "--no-plots".into(),
            "--out".into(),
            o("sweep"),
        ],
        vec!["margin".into(), spur.clone()],
        vec!["margin".into(), base.clone()],
        vec![
            "check".into(),
            bl.clone(),
            "--points".into(),
            "9".into(),
            "--no-plots".into(),
            "--out".into(),
            o("check"),
        ],
        vec![
            "campbell".into(),
            spur.clone(),
            "--no-plots".into(),
            "--out".into(),
            o("camp"),
        ],
        vec![
            "map".into(),
            base.clone(),
            "--omega".into(),
            "0.5:2.5:6".into(),
            "--kappa".into(),
            "0:0.5:4".into(),
            "--no-plots".into(),
            "--out".into(),
            o("map"),
        ],
        // κ from 0.4: the n = 1 tongue opens below the map, its tip lies outside (no `tip`).
        vec![
            "map".into(),
            base.clone(),
            "--omega".into(),
            "0.6:2.4:8".into(),
            "--kappa".into(),
            "0.4:0.8:4".into(),
            "--no-plots".into(),
            "--out".into(),
            o("map-tipless"),
        ],
        vec![
            "bifurcation".into(),
            bl.clone(),
            "--omega".into(),
            "0.8:1.0:3".into(),
            "--no-plots".into(),
            "--out".into(),
            o("bif"),
        ],
        vec!["modes".into(), drive.clone()],
        vec!["floquet".into(), drive.clone()],
        vec!["response".into(), drive.clone()],
        vec![
            "preload".into(),
            drive.clone(),
            "--rpm".into(),
            "5:160:4".into(),
            "--no-charts".into(),
            "--out".into(),
            o("preload"),
        ],
        vec![
            "reverse".into(),
            drive.clone(),
            "--no-charts".into(),
            "--out".into(),
            o("rev"),
        ],
    ];
    let mut found = Vec::new();
    for args in &runs {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.push("--json");
        let out = run(&a);
        ok(&out, &args.join(" "));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{}: stdout is not JSON: {e}", args.join(" ")));
        let mut n = Vec::new();
        nulls(&v, "", &mut n);
        if !n.is_empty() {
            found.push(format!("{} (stdout): {n:?}", args.join(" ")));
        }
        if args[..2] == ["simulate".to_string(), bl.clone()] {
            let m = &v["metrics"];
            assert!(m.get("settling_time").is_none(), "{m}");
            assert!(m["not_settled"].as_str().unwrap().contains("τ_end"), "{m}");
        }
    }
    let mut files = Vec::new();
    json_files(&d, &mut files);
    assert!(files.len() >= 8, "{files:?}");
    for f in files {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
        let mut n = Vec::new();
        nulls(&v, "", &mut n);
        if !n.is_empty() {
            found.push(format!("{}: {:?}", f.display(), &n[..n.len().min(5)]));
        }
    }
    assert!(
        found.is_empty(),
        "null in exit-0 JSON:\n{}",
        found.join("\n")
    );
}

/// `strutt preload` names its columns with units (the pre-load, N m, each mesh's contact
/// condition needs) instead of the unexplained "mesh A F / u", explains them above the
/// table, and `--help` documents the columns and the JSON fields.
#[test]
fn preload_columns_have_units_and_are_explained() {
    let d = tmp("preload");
    let o = run(&[
        "preload",
        &case("dual_pinion.toml"),
        "--rpm",
        "5:160:4",
        "--no-charts",
        "--out",
        d.to_str().unwrap(),
    ]);
    ok(&o, "preload");
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(!t.contains("F / u"), "{t}");
    for col in [
        "A: F ≥ 0",
        "A: u ≥ 0",
        "B: F ≥ 0",
        "B: u ≥ 0",
        "(N m)",
        "required",
    ] {
        assert!(t.contains(col), "{col}: {t}");
    }
    assert!(t.contains("columns: the pre-load magnitude P (N m)"), "{t}");
    // The values of the table are the JSON's (4 significant figures): at 160 rpm mesh B's
    // force condition needs `required`.
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("preload.json")).unwrap()).unwrap();
    let last = v["points"].as_array().unwrap().last().unwrap().clone();
    let req = last["required"].as_f64().unwrap();
    let row = t
        .lines()
        .find(|l| l.trim_start().starts_with("160.0"))
        .unwrap();
    assert!(
        row.contains(&format!("{:.2}", req)),
        "{row} vs required {req}"
    );
    let h = run(&["preload", "--help"]);
    let h = String::from_utf8_lossy(&h.stdout);
    for s in [
        "`M: F ≥ 0` = max_t[−F_M⁰/s_M]",
        "constraints[] per mesh and",
        "EMPTY BAND",
    ] {
        assert!(h.contains(s), "{s}: {h}");
    }
}

/// `simulate` and `response` say once that the DTE includes the static deflection (and,
/// with backlash, the half-width): for the spur pair F_m/k_m = l_c = 17.38 µm (F̄ = 1) and
/// b = 30 µm, so the DTE rests at 47.38 µm and its mean is stated beside the amplitude.
#[test]
fn dte_line_states_the_static_deflection() {
    let spur = case("spur_19_87.toml");
    let d = tmp("dte");
    for args in [
        vec!["response", spur.as_str()],
        vec![
            "simulate",
            spur.as_str(),
            "--no-plots",
            "--out",
            d.to_str().unwrap(),
        ],
    ] {
        let o = run(&args);
        ok(&o, args[0]);
        let t = String::from_utf8_lossy(&o.stdout);
        assert!(t.contains("µm amplitude about a mean of 47."), "{t}");
        assert!(
            t.contains("the DTE includes the static deflection F_m/k_m = 17.38 µm and the backlash half-width 30.00 µm (at rest 47.38 µm"),
            "{t}"
        );
        assert_eq!(t.matches("static deflection").count(), 1, "{t}");
    }
    // Without backlash only the static deflection is named.
    let o = run(&["response", &spur, "--backlash", "0"]);
    ok(&o, "response b = 0");
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        t.contains("the DTE includes the static deflection F_m/k_m = 17.38 µm (dynamic mean shift"),
        "{t}"
    );
}
