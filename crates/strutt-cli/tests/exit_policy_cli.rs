//! One exit policy over every command that can fail a check: exit 1 = a check or margin
//! failed (the outputs are still written), 2 = bad input (nothing written), 3 = numerical
//! failure. Each row is a command line with the code it must give and a word stderr or stdout
//! must hold; exit-2 rows must write nothing under their --out.
mod common;

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn case(name: &str) -> String {
    repo()
        .join("reports/cases")
        .join(name)
        .display()
        .to_string()
}

/// A shipped case with `(from, to)` text edits, written under `dir`.
fn edited(dir: &Path, base: &str, name: &str, edits: &[(&str, &str)]) -> String {
    let mut t = std::fs::read_to_string(case(base)).unwrap();
    for (from, to) in edits {
        assert!(t.contains(from), "{base}: {from}");
        t = t.replacen(from, to, 1);
    }
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, t).unwrap();
    p.display().to_string()
}

struct Row {
    /// The command line; `OUT` is replaced by a fresh output directory.
    args: Vec<String>,
    exit: i32,
    /// Text stdout or stderr must contain.
    needle: &'static str,
    /// The lead engineer's area (the [drive]/[train] linear paths being rerouted): a row
    /// that fails there is reported, not fixed here.
    lead: bool,
}

fn rows(cases: &Path) -> Vec<Row> {
    let r = |args: &[&str], exit: i32, needle: &'static str| Row {
        args: args.iter().map(|s| s.to_string()).collect(),
        exit,
        needle,
        lead: false,
    };
    let lead = |args: &[&str], exit: i32, needle: &'static str| Row {
        lead: true,
        ..r(args, exit, needle)
    };
    let dual = case("dual_pinion.toml");
    let backlash = case("backlash.toml");
    let spur = case("spur_19_87.toml");
    let near = case("near_tongue.toml");
    let robot = case("robot_joint.toml");
    // The rectangular stiffness with a 1e-12 low level: the exact-flow orbit misses its own
    // mean-force balance by 7e-4 of the force scale.
    let soft = edited(
        cases,
        "spur_19_87.toml",
        "soft",
        &[("stiffness_ratio = 0.7727", "stiffness_ratio = 1e-12")],
    );
    let undamped_spur = spur.clone();
    // The shipped drive with half its pre-load: short at the upper speeds.
    let short = edited(
        cases,
        "dual_pinion.toml",
        "short",
        &[("preload_torque = 100.0", "preload_torque = 50.0")],
    );
    vec![
        // --- exit 1: a check or margin failed ---
        // sweep: points that grow without bound are "diverged", not amplitudes.
        r(
            &[
                "sweep",
                &backlash,
                "--kappa",
                "1",
                "--omega",
                "1.45:1.6:16",
                "--no-hb",
                "--no-plots",
                "--out",
                "OUT",
            ],
            1,
            "diverged",
        ),
        // response (single mesh): the orbit's own mean-force check.
        r(&["response", &soft], 1, "mean-force"),
        // simulate ([drive]): a run sitting on an unstable orbit is not settled.
        r(
            &[
                "simulate",
                &dual,
                "--rpm",
                "641",
                "--periods",
                "1000",
                "--no-plots",
                "--out",
                "OUT",
            ],
            1,
            "NOT settled",
        ),
        // margin (single mesh) on a case whose operating point is near a tongue.
        r(&["margin", &near], 1, "FAIL"),
        // [drive] margin, report and preload: the pre-load check fails at 160 rpm.
        lead(&["margin", &dual], 1, "pre-load"),
        lead(&["report", &dual, "--out", "OUT"], 1, "CHECK FAILED"),
        lead(
            &[
                "preload",
                &short,
                "--rpm",
                "5:160:41",
                "--no-charts",
                "--out",
                "OUT",
            ],
            1,
            "pre-load",
        ),
        // [train] preload: the robot joint's empty band.
        lead(
            &[
                "preload",
                &robot,
                "--rpm",
                "650:800:31",
                "--no-charts",
                "--out",
                "OUT",
            ],
            1,
            "",
        ),
        // --- exit 2: bad input, nothing written ---
        r(
            &[
                "sweep",
                &backlash,
                "--steps-per-period",
                "8",
                "--no-plots",
                "--out",
                "OUT",
            ],
            2,
            "`--steps-per-period`",
        ),
        r(
            &[
                "bifurcation",
                &backlash,
                "--steps-per-period",
                "8",
                "--no-plots",
                "--out",
                "OUT",
            ],
            2,
            "`--steps-per-period`",
        ),
        r(
            &["frc", &dual, "--rpm", "300", "--no-charts", "--out", "OUT"],
            2,
            "`--rpm`",
        ),
        r(
            &[
                "sweep",
                &dual,
                "--rpm",
                "300:320:3",
                "--rpm-min",
                "300",
                "--no-plots",
                "--out",
                "OUT",
            ],
            2,
            "`--rpm`",
        ),
        r(
            &[
                "simulate",
                &dual,
                "--rpm",
                "1e-9",
                "--no-plots",
                "--out",
                "OUT",
            ],
            2,
            "`--rpm`",
        ),
        r(
            &[
                "floquet", "--zeta", "0.05", "--kappa", "0.1", "--omega", "1e-4",
            ],
            2,
            "`--omega`",
        ),
        r(
            &[
                "check",
                &case("baseline.toml"),
                "--points",
                "1000000000",
                "--out",
                "OUT",
            ],
            2,
            "`--points`",
        ),
        lead(&["response", &dual, "--rpm", "1e-9"], 2, "`--rpm`"),
        lead(&["margin", &dual, "--rpm", "1e-9"], 2, ""),
        // --- exit 3: numerical failure ---
        // The undamped spur pair at Ω = 0.5: Newton on the exact flow stalls.
        r(
            &["response", &undamped_spur, "--omega", "0.5", "--zeta", "0"],
            3,
            "exact piecewise flow",
        ),
        // --- exit 0: overdamped Floquet points are valid (exit 3 "Hill monodromy
        // overflowed" before) ---
        r(
            &[
                "floquet", "--zeta", "10", "--kappa", "0.1", "--omega", "0.043",
            ],
            0,
            "stable",
        ),
        r(&["floquet", "--zeta", "3", "--omega", "0.01"], 0, "stable"),
    ]
}

#[test]
fn every_command_follows_one_exit_policy() {
    let root = common::tmp("strutt-exit-policy", "root");
    let cases = root.join("cases");
    let mut failures = Vec::new();
    let mut lead_failures = Vec::new();
    for (i, row) in rows(&cases).iter().enumerate() {
        let out = root.join(format!("out{i}"));
        let args: Vec<String> = row
            .args
            .iter()
            .map(|a| {
                if a == "OUT" {
                    out.display().to_string()
                } else {
                    a.clone()
                }
            })
            .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = common::run(&refs);
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        let mut why = Vec::new();
        if o.status.code() != Some(row.exit) {
            why.push(format!("exit {:?}, expected {}", o.status.code(), row.exit));
        }
        if !text.contains(row.needle) {
            why.push(format!("output lacks {:?}", row.needle));
        }
        if text.contains("panicked") {
            why.push("panicked".into());
        }
        if row.exit == 2 && out.exists() {
            why.push(format!("exit 2 wrote {}", out.display()));
        }
        if !why.is_empty() {
            let msg = format!(
                "row {i} `strutt {}`: {}\n  {}",
                row.args.join(" "),
                why.join("; "),
                text.lines().rev().take(3).collect::<Vec<_>>().join(" | ")
            );
            if row.lead {
                lead_failures.push(msg);
            } else {
                failures.push(msg);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        failures.is_empty() && lead_failures.is_empty(),
        "single-mesh and nonlinear paths:\n{}\n[drive]/[train] linear paths:\n{}",
        failures.join("\n"),
        lead_failures.join("\n")
    );
}
