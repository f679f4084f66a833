//! The hostile-input corpus of the whole-drive path (issue 22), run against the binary: each
//! attempt must end with its exit code, name the key or flag the user wrote on stderr, not
//! panic, not hang (a 60 s bound per run, far above any refusal), write nothing — neither in
//! the working directory nor anywhere above it (path escapes) — and, where a valid input is
//! now accepted, write files readable under the user's umask. Caps and work bounds are
//! asserted by the refusal (exit 2 before any work), never by timing.
mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Longest a single attempt may take: every refusal here comes before any solve (well under a
/// second); a run this long is a hang.
const HANG: Duration = Duration::from_secs(60);

/// A fresh, empty directory tree `root/a/b/c` for one attempt: the attempt runs in `c`, so a
/// name with three `..` that escaped the output root would land in `root` and be seen.
fn sandbox(tag: &str) -> (PathBuf, PathBuf) {
    let root = common::tmp("strutt-hostile", tag);
    let cwd = root.join("a/b/c");
    std::fs::create_dir_all(&cwd).unwrap();
    (root, cwd)
}

/// Every path under `dir` (recursively).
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

/// Run the binary in `cwd` under `umask` (through `sh`, the umask being process-wide), with
/// the hang bound.
fn run_in(cwd: &Path, umask: &str, args: &[String]) -> Output {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("umask {umask} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run strutt");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "`strutt {}` ran past {HANG:?} (a hang): {}",
                args.join(" "),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The shipped drive case with text edits, as a file in `dir`.
fn variant(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(common::DUAL_PINION).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// One attempt: the case edits (none: the shipped case), the command line (`CASE` is the
/// case file, `OUT` an output directory inside the sandbox, `DEVNULL` /dev/null, `DANGLING`
/// a symbolic link to nothing in the sandbox), the exit code and the text stderr must hold.
struct Attempt {
    edits: &'static [(&'static str, &'static str)],
    args: &'static str,
    exit: i32,
    needle: &'static str,
}

const NAME: &str = "name = \"dual_pinion\"";
const LOAD: &str = "load_torque = 1000.0 ";
const KM: &str = "mesh_stiffness = 1.0e8 ";
const SHAPE: &str = "stiffness = { kind = \"cosine\", kappa = 0.1, phase = 0.0 }";
const RANGE: &str = "rpm_range = [5.0, 160.0]";

fn attempts() -> Vec<Attempt> {
    let a = |edits, args, exit, needle| Attempt {
        edits,
        args,
        exit,
        needle,
    };
    let escape: &'static [(&str, &str)] = &[(NAME, "name = \"../../../x\"")];
    vec![
        // Paths: the case name is one safe path component on every command that writes.
        a(escape, "preload CASE --no-charts", 2, "`name`"),
        a(escape, "frc CASE --points 3 --no-charts", 2, "`name`"),
        a(escape, "simulate CASE --periods 2 --no-plots", 2, "`name`"),
        a(escape, "reverse CASE --no-charts", 2, "`name`"),
        a(
            escape,
            "map CASE --rpm 5:160:3 --mesh-phase 0:1:2 --no-plots",
            2,
            "`name`",
        ),
        a(
            escape,
            "map CASE --rpm 5:160:3 --mesh-phase 0:1:2 --shard 1/2",
            2,
            "`name`",
        ),
        a(escape, "report CASE", 2, "`name`"),
        a(escape, "sweep CASE", 2, "`name`"),
        a(&[(NAME, "name = \"/x\"")], "modes CASE", 2, "`name`"),
        a(
            &[(NAME, "name = \"/\"")],
            "preload CASE --no-charts",
            2,
            "`name`",
        ),
        a(
            &[(NAME, "name = \".\"")],
            "preload CASE --no-charts",
            2,
            "`name`",
        ),
        a(
            &[(NAME, "name = \"\"")],
            "preload CASE --no-charts",
            2,
            "`name`",
        ),
        a(
            &[(NAME, "name = \"$HOME\"")],
            "preload CASE --no-charts",
            2,
            "`name`",
        ),
        a(
            &[(NAME, "name = \"a\\nb\"")],
            "preload CASE --no-charts",
            2,
            "`name`",
        ),
        // Output directories that cannot be one: exit 2 naming them (was "File exists").
        a(
            &[],
            "map CASE --rpm 5:160:3 --mesh-phase 0:1:2 --no-plots --out DEVNULL",
            2,
            "/dev/null",
        ),
        a(
            &[],
            "frc CASE --points 3 --no-charts --out DEVNULL",
            2,
            "/dev/null",
        ),
        a(
            &[],
            "simulate CASE --periods 2 --no-plots --out DEVNULL",
            2,
            "/dev/null",
        ),
        a(
            &[],
            "preload CASE --rpm 5:160:3 --no-charts --out DEVNULL",
            2,
            "/dev/null",
        ),
        a(&[], "report CASE --out DEVNULL", 2, "/dev/null"),
        a(
            &[],
            "preload CASE --rpm 5:160:3 --no-charts --out DANGLING",
            2,
            "does not exist",
        ),
        a(
            &[],
            "frc CASE --points 3 --no-charts --out DANGLING",
            2,
            "does not exist",
        ),
        a(
            &[],
            "map --zeta 0.05 --omega 0.5:1:3 --kappa 0:0.5:3 --no-plots --out DEVNULL",
            2,
            "/dev/null",
        ),
        // Inputs capped before they are read.
        a(&[], "merge /dev/zero", 2, "bad magic"),
        a(&[], "modes /dev/zero", 2, "case-file cap"),
        // Each [drive] key with its own range, named (was `drive.load_torque` … both meshes
        // open for all of them).
        a(
            &[("pinion_teeth = 24", "pinion_teeth = 100000000")],
            "modes CASE",
            2,
            "`drive.pinion_teeth`",
        ),
        a(
            &[("module_mm = 6.0", "module_mm = 1e6")],
            "modes CASE",
            2,
            "`drive.module_mm`",
        ),
        a(
            &[(
                "pressure_angle_deg = 20.0",
                "pressure_angle_deg = 89.9999999",
            )],
            "modes CASE",
            2,
            "`drive.pressure_angle_deg`",
        ),
        a(
            &[(KM, "mesh_stiffness = 1e30 ")],
            "modes CASE",
            2,
            "`drive.mesh_stiffness`",
        ),
        a(
            &[("worm_stiffness = 5.0e5 ", "worm_stiffness = 1e-30 ")],
            "modes CASE",
            2,
            "`drive.worm_stiffness`",
        ),
        a(
            &[("backlash = 5.0e-5 ", "backlash = 1e300 ")],
            "response CASE",
            2,
            "`drive.backlash`",
        ),
        a(
            &[(LOAD, "load_torque = 1e300 ")],
            "modes CASE",
            2,
            "`drive.load_torque`",
        ),
        // Bounded work: a speed floor and work estimates before every drive solve, refused
        // with exit 2 naming the key or flag and the bound.
        a(&[], "floquet CASE --rpm 1e-9", 2, "`--rpm`"),
        a(&[], "floquet CASE --rpm 0.0005", 2, "work bound"),
        a(&[], "floquet CASE --omega 1e-9", 2, "`--omega`"),
        a(
            &[],
            "map CASE --rpm 1e-9:1e-8:3 --no-plots --out OUT",
            2,
            "`--rpm`",
        ),
        a(
            &[],
            "simulate CASE --rpm 1e-9 --no-plots --out OUT",
            2,
            "`--rpm`",
        ),
        a(&[], "response CASE --rpm 1e-9", 2, "`--rpm`"),
        a(
            &[],
            "frc CASE --rpm-min 1e-9 --rpm-max 10 --points 3 --no-charts --out OUT",
            2,
            "`--rpm-min`",
        ),
        a(
            &[],
            "preload CASE --rpm 1e-9:10:3 --no-charts --out OUT",
            2,
            "`--rpm`",
        ),
        a(
            &[(
                RANGE,
                "rpm_range = [5.0, 160.0]\n\n[reverse]\nspeed_rpm = 1e-3",
            )],
            "reverse CASE --no-charts --out OUT",
            2,
            "`reverse.speed_rpm`",
        ),
        a(
            &[(RANGE, "rpm_range = [1e-6, 160.0]")],
            "margin CASE",
            2,
            "`margin.rpm_range[0]`",
        ),
        a(
            &[("pinion_speed_rpm = 60.0", "pinion_speed_rpm = 1e-9")],
            "floquet CASE",
            2,
            "`drive.pinion_speed_rpm`",
        ),
        a(
            &[("gear_inertia = 46.101 ", "gear_inertia = 1e-300 ")],
            "response CASE",
            2,
            "`drive.gear_inertia`",
        ),
        a(
            &[("gear_inertia = 46.101 ", "gear_inertia = 1e-300 ")],
            "floquet CASE",
            2,
            "`drive.gear_inertia`",
        ),
        a(
            &[(
                SHAPE,
                "stiffness = { kind = \"fourier\", harmonics = [{ order = 1000, amplitude = 0.1 }] }",
            )],
            "response CASE",
            2,
            "`drive.stiffness.harmonics[0].order`",
        ),
        a(
            &[(
                SHAPE,
                "stiffness = { kind = \"fourier\", harmonics = [{ order = 1000, amplitude = 0.1 }] }",
            )],
            "preload CASE --rpm 5:160:3 --no-charts --out OUT",
            2,
            "`drive.stiffness.harmonics[0].order`",
        ),
    ]
}

/// The command line of an attempt in its sandbox.
fn argv(a: &Attempt, case: &Path, root: &Path) -> Vec<String> {
    a.args
        .split_whitespace()
        .map(|w| match w {
            "CASE" => case.display().to_string(),
            "OUT" => root.join("a/b/c/out").display().to_string(),
            "DEVNULL" => "/dev/null".to_string(),
            "DANGLING" => root.join("dangling").display().to_string(),
            w => w.to_string(),
        })
        .collect()
}

#[test]
fn every_hostile_drive_input_is_refused_by_name_and_writes_nothing() {
    let attempts = attempts();
    let mut failures = Vec::new();
    for (i, a) in attempts.iter().enumerate() {
        let (root, cwd) = sandbox(&format!("a{i}"));
        // The case lives outside the sandbox; a dangling link is part of it.
        let cases = common::tmp("strutt-hostile-cases", &format!("a{i}"));
        std::fs::create_dir_all(&cases).unwrap();
        let case = variant(&cases, "dual_pinion", a.edits);
        let dangling = root.join("dangling");
        std::os::unix::fs::symlink(root.join("nowhere"), &dangling).unwrap();
        let args = argv(a, &case, &root);
        let o = run_in(&cwd, "022", &args);
        let err = String::from_utf8_lossy(&o.stderr);
        let mut why = Vec::new();
        if o.status.code() != Some(a.exit) {
            why.push(format!("exit {:?}, expected {}", o.status.code(), a.exit));
        }
        if !err.contains(a.needle) {
            why.push(format!("stderr does not contain {:?}", a.needle));
        }
        if err.contains("panicked") {
            why.push("panicked".into());
        }
        // Nothing written anywhere in the sandbox (its three directories and the link are
        // all it holds), nor at the link's target.
        let written: Vec<PathBuf> = entries(&root)
            .into_iter()
            .filter(|p| {
                ![
                    root.join("a"),
                    root.join("a/b"),
                    cwd.clone(),
                    dangling.clone(),
                ]
                .contains(p)
            })
            .collect();
        if !written.is_empty() {
            why.push(format!("wrote {written:?}"));
        }
        if root.join("nowhere").exists() {
            why.push("created the dangling link's target".into());
        }
        if err.len() > 4096 {
            why.push(format!("stderr is {} bytes", err.len()));
        }
        if !why.is_empty() {
            failures.push(format!(
                "attempt {i} `strutt {}`: {}\n  stderr: {}",
                a.args,
                why.join("; "),
                err.trim()
            ));
        }
        let _ = std::fs::remove_dir_all(&root);
        let _ = std::fs::remove_dir_all(&cases);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Modes (rwx bits) of every file under `dir`.
fn file_modes(dir: &Path) -> Vec<(PathBuf, u32)> {
    use std::os::unix::fs::PermissionsExt;
    entries(dir)
        .into_iter()
        .filter(|p| p.is_file())
        .map(|p| {
            let m = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            (p, m)
        })
        .collect()
}

#[test]
fn valid_inputs_are_accepted_and_files_are_readable_under_the_umask() {
    // Exactly the documented release load T_L = 2 R_G F_pre = 1600 N m: mesh B carries
    // nothing and stays in contact (it was refused as "both meshes open" while mesh A
    // carried 2956 N = 2 F_pre).
    let (root, cwd) = sandbox("valid");
    let case = variant(&root, "release", &[(LOAD, "load_torque = 1600.0 ")]);
    let o = run_in(
        &cwd,
        "022",
        &["modes".into(), case.display().to_string(), "--json".into()],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["statics"]["state"],
        serde_json::json!(["contact", "contact"])
    );
    let fpre = v["statics"]["preload_force"].as_f64().unwrap();
    let fa = v["statics"]["force"][0].as_f64().unwrap();
    let fb = v["statics"]["force"][1].as_f64().unwrap();
    // Exact linear statics: F_A = 2 F_pre, F_B = 0 to rounding (1e-9 of F_pre).
    assert!(
        (fa / (2.0 * fpre) - 1.0).abs() < 1e-9 && fb.abs() < 1e-9 * fpre,
        "{fa} {fb}"
    );
    // Every file a drive command writes is readable under the umask: 0644 under 022,
    // 0640 under 027 (0666 & !umask, as for any file the user creates).
    for (umask, want) in [("022", 0o644), ("027", 0o640)] {
        let out = cwd.join(format!("out-{umask}"));
        for args in [
            vec![
                "preload",
                "CASE",
                "--rpm",
                "5:160:3",
                "--no-charts",
                "--out",
                "OUT/preload",
            ],
            vec![
                "frc",
                "CASE",
                "--points",
                "3",
                "--no-charts",
                "--out",
                "OUT/frc",
            ],
            vec![
                "map",
                "CASE",
                "--rpm",
                "5:160:3",
                "--mesh-phase",
                "0:1:2",
                "--no-plots",
                "--out",
                "OUT/map",
            ],
        ] {
            let args: Vec<String> = args
                .iter()
                .map(|a| match *a {
                    "CASE" => common::DUAL_PINION.to_string(),
                    a => a.replace("OUT", &out.display().to_string()),
                })
                .collect();
            let o = run_in(&cwd, umask, &args);
            assert!(
                matches!(o.status.code(), Some(0 | 1)),
                "{args:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        let modes = file_modes(&out);
        assert!(modes.len() >= 3, "{modes:?}");
        for (p, m) in modes {
            assert_eq!(m, want, "{} under umask {umask}: {m:o}", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
