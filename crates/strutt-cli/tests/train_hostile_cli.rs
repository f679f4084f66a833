//! The hostile-input corpus on [train] cases (the robot joint and the four-pinion azimuth
//! drive as bases): name escapes, zero/huge/tiny inertias, tiny speeds, out-of-range keys,
//! duplicate and unknown names, files that cannot be output directories, and single-mesh
//! commands given a train. Every attempt must exit 2 naming the key or flag the user wrote,
//! write nothing (in the sandbox or above it), not panic and not hang.
mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// No attempt may run longer (a bounded-work refusal is immediate).
const HANG: Duration = Duration::from_secs(60);

fn base(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../reports/cases/{name}.toml")),
    )
    .unwrap()
}

/// Run `args` in `cwd`; kill after [`HANG`]. Returns (exit code, stderr, timed out).
fn run_in(cwd: &Path, args: &[String]) -> (Option<i32>, String, bool) {
    let err_path = cwd.join("../stderr.txt");
    let err_file = std::fs::File::create(&err_path).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(err_file)
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err = std::fs::read_to_string(&err_path).unwrap_or_default();
    let _ = std::fs::remove_file(&err_path);
    (status.and_then(|s| s.code()), err, status.is_none())
}

/// Every path under `dir`.
fn entries(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            out.push(p.clone());
            if p.is_dir() && !p.is_symlink() {
                out.extend(entries(&p));
            }
        }
    }
    out
}

struct Attempt {
    base: &'static str,
    edits: Vec<(&'static str, &'static str)>,
    args: &'static str,
    needle: &'static str,
}

const ROBOT: &str = "robot_joint";
const AZIMUTH: &str = "azimuth_4pinion";
const ROBOT_NAME: &str = "name = \"robot_joint\"";
const AZIMUTH_NAME: &str = "name = \"azimuth_4pinion\"";
const OUTPUT_INERTIA: &str = "inertia = 6.0 ";
const BULL_INERTIA: &str = "inertia = 8000.0 ";

/// The commands that take a [train] case, each writing under OUT where it writes at all.
const TRAIN_COMMANDS: [&str; 5] = [
    "modes CASE",
    "floquet CASE",
    "response CASE",
    "preload CASE --rpm 400:500:3 --no-charts --out OUT",
    "map CASE --rpm 400:500:3 --no-plots --out OUT",
];

fn attempts() -> Vec<Attempt> {
    let mut v = Vec::new();
    let every = |v: &mut Vec<Attempt>,
                 base: &'static str,
                 edits: Vec<(&'static str, &'static str)>,
                 needle: &'static str| {
        for args in TRAIN_COMMANDS {
            v.push(Attempt {
                base,
                edits: edits.clone(),
                args,
                needle,
            });
        }
    };
    // Names that are not one safe path component.
    for bad in [
        "name = \"../../../x\"",
        "name = \"/\"",
        "name = \"/tmp/x\"",
        "name = \".\"",
        "name = \"\"",
        "name = \"a\\nb\"",
    ] {
        every(&mut v, ROBOT, vec![(ROBOT_NAME, bad)], "`name`");
    }
    every(
        &mut v,
        AZIMUTH,
        vec![(AZIMUTH_NAME, "name = \"../x\"")],
        "`name`",
    );
    // Inertias zero, tiny, huge.
    for bad in ["inertia = 0.0 ", "inertia = 1e-300 ", "inertia = 1e300 "] {
        every(
            &mut v,
            ROBOT,
            vec![(OUTPUT_INERTIA, bad)],
            "`train.body[2].inertia`",
        );
    }
    every(
        &mut v,
        AZIMUTH,
        vec![(BULL_INERTIA, "inertia = -1.0 ")],
        "`train.body[4].inertia`",
    );
    // Speeds below any analysable floor, in the case and as a flag.
    every(
        &mut v,
        ROBOT,
        vec![("speed_rpm = 480.0", "speed_rpm = 1e-9")],
        "`train.speed_rpm`",
    );
    every(
        &mut v,
        AZIMUTH,
        vec![("speed_rpm = 120.0", "speed_rpm = 1e-9")],
        "`train.speed_rpm`",
    );
    for args in [
        "floquet CASE --rpm 1e-9",
        "floquet CASE --rpm 1e-3",
        "response CASE --rpm 1e-9",
        "map CASE --rpm 1e-9:1e-8:3 --no-plots --out OUT",
        "preload CASE --rpm 1e-9:1:3 --no-charts --out OUT",
    ] {
        v.push(Attempt {
            base: ROBOT,
            edits: vec![],
            args,
            needle: "`--rpm`",
        });
    }
    // Keys out of their ranges, duplicate and unknown names.
    every(
        &mut v,
        ROBOT,
        vec![("mesh_stiffness = 4.4e8 ", "mesh_stiffness = 1e30 ")],
        "`train.mesh[0].mesh_stiffness`",
    );
    every(
        &mut v,
        ROBOT,
        vec![("pinion_teeth = 17", "pinion_teeth = 100000000")],
        "`train.mesh[0].pinion_teeth`",
    );
    every(
        &mut v,
        ROBOT,
        vec![("damping_ratio = 0.04", "damping_ratio = 20.0")],
        "`train.mesh[0].damping_ratio`",
    );
    every(
        &mut v,
        ROBOT,
        vec![("name = \"pinion_b\"", "name = \"pinion_a\"")],
        "`train.body[1].name`",
    );
    every(
        &mut v,
        ROBOT,
        vec![("pinion = \"pinion_b\"", "pinion = \"nobody\"")],
        "`train.mesh[1].pinion`",
    );
    // Inputs capped before they are read; single-mesh flags and commands refused.
    for (args, needle) in [
        ("modes /dev/zero", "case-file cap"),
        (
            "preload CASE --rpm 400:500:3 --no-charts --out /dev/null",
            "/dev/null",
        ),
        ("floquet CASE --zeta 0.1", "`--zeta`"),
        ("response CASE --harmonics 5", "`--harmonics`"),
        ("simulate CASE --no-plots --out OUT", "[train] case"),
        ("sweep CASE --no-plots --out OUT", "[train] case"),
        ("frc CASE --no-charts --out OUT", "[train] case"),
        ("bifurcation CASE --no-plots --out OUT", "[train] case"),
        ("check CASE --out OUT", "[train] case"),
        ("reverse CASE --no-charts --out OUT", "[drive]"),
    ] {
        v.push(Attempt {
            base: ROBOT,
            edits: vec![],
            args,
            needle,
        });
    }
    v
}

fn sandbox(tag: &str) -> (PathBuf, PathBuf) {
    let root = common::tmp("strutt-train-hostile", tag);
    let cwd = root.join("a/b/cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    (root, cwd)
}

fn check(attempts: &[Attempt], tag: &str) -> Vec<String> {
    let mut failures = Vec::new();
    for (i, a) in attempts.iter().enumerate() {
        let (root, cwd) = sandbox(&format!("{tag}{i}"));
        let cases = common::tmp("strutt-train-hostile-cases", &format!("{tag}{i}"));
        std::fs::create_dir_all(&cases).unwrap();
        let mut text = base(a.base);
        for (from, to) in &a.edits {
            assert!(text.contains(from), "{}: {from}", a.base);
            text = text.replacen(from, to, 1);
        }
        let case = cases.join(format!("{}.toml", a.base));
        std::fs::write(&case, text).unwrap();
        let out = root.join("a/b/out");
        let args: Vec<String> = a
            .args
            .split_whitespace()
            .map(|w| match w {
                "CASE" => case.display().to_string(),
                "OUT" => out.display().to_string(),
                w => w.to_string(),
            })
            .collect();
        let (code, err, hung) = run_in(&cwd, &args);
        let mut why = Vec::new();
        if hung {
            why.push(format!("still running after {HANG:?}"));
        } else if code != Some(2) {
            why.push(format!("exit {code:?}, expected 2"));
        }
        if !err.contains(a.needle) {
            why.push(format!("stderr does not contain {:?}", a.needle));
        }
        if err.contains("panicked") {
            why.push("panicked".into());
        }
        let written: Vec<PathBuf> = entries(&root)
            .into_iter()
            .filter(|p| ![root.join("a"), root.join("a/b"), cwd.clone()].contains(p))
            .collect();
        if !written.is_empty() {
            why.push(format!("wrote {written:?}"));
        }
        if !why.is_empty() {
            failures.push(format!(
                "attempt {i} `strutt {}` on {} {:?}: {}\n  stderr: {}",
                a.args,
                a.base,
                a.edits,
                why.join("; "),
                err.trim()
            ));
        }
        let _ = std::fs::remove_dir_all(&root);
        let _ = std::fs::remove_dir_all(&cases);
    }
    failures
}

#[test]
fn every_hostile_train_input_is_refused_by_name_and_writes_nothing() {
    let failures = check(&attempts(), "a");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Attempts that fail in the [train] linear paths (strutt-train, strutt-study, the cli's
/// train commands), reported to the lead engineer rather than fixed here.
fn lead_area_attempts() -> Vec<Attempt> {
    vec![
        // A torque of 1e300 N m is refused naming its key (|T| ≤ 1e9 N m).
        Attempt {
            base: ROBOT,
            edits: vec![("torque = -380.0 ", "torque = 1e300 ")],
            args: "preload CASE --rpm 400:500:3 --no-charts --out OUT",
            needle: "`train.torque[0].torque`",
        },
        // An output directory that cannot be one is refused before any work, naming --out
        // (it used to surface as the map's progress file under /dev/null).
        Attempt {
            base: ROBOT,
            edits: vec![],
            args: "map CASE --rpm 400:500:3 --no-plots --out /dev/null",
            needle: "invalid `--out` = /dev/null",
        },
    ]
}

#[test]
fn hostile_train_inputs_in_the_lead_area() {
    let failures = check(&lead_area_attempts(), "l");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
