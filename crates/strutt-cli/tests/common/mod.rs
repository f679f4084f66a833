//! Helpers shared by the CLI test binaries (each binary uses some of them).
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The shipped whole-drive case.
pub const DUAL_PINION: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../reports/cases/dual_pinion.toml"
);

/// Run the `strutt` binary of this build.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
        .args(args)
        .output()
        .expect("run strutt")
}

/// An empty (removed) directory under the system temp dir, unique to this process:
/// `{prefix}-{pid}-{name}` (test binaries run concurrently, so each names its own prefix).
pub fn tmp(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Run, require exit 0, no null in stdout, and parse stdout as JSON.
pub fn json(args: &[&str]) -> serde_json::Value {
    let out = run(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("null"), "null in output");
    serde_json::from_str(&text).expect("valid JSON")
}

/// The shipped drive case with each `(from, to)` text edit applied once (each `from` must
/// occur), written as `{name}.toml` in a directory of its own (tests run concurrently).
pub fn variant(prefix: &str, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(DUAL_PINION).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let dir = tmp(prefix, &format!("case-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}
