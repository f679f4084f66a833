//! `strutt check` end to end on the article baseline and on the backlash case (exit 0:
//! every cross-check passes), and bad input (exit 2).
use std::path::PathBuf;
use std::process::Command;

fn strutt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-check-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn check_case(file: &str) {
    let out = tmpdir(file);
    let st = strutt()
        .arg("check")
        .arg(repo().join("reports/cases").join(file))
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap_or_default();
    let failed: Vec<String> = v["check"]["rows"]
        .as_array()
        .map(|rows| {
            rows.iter()
                .filter(|r| r["pass"] != true)
                .map(|r| r.to_string())
                .collect()
        })
        .unwrap_or_default();
    assert_eq!(
        st.status.code(),
        Some(0),
        "{file}: stderr {} failed rows {failed:#?}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert_eq!(v["check"]["all_pass"], true);
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    assert!(v["check"]["rows"].as_array().unwrap().len() >= 10);
    for f in ["check.json", "check.md", "check_frc.png", "check_frc.svg"] {
        assert!(out.join(f).exists(), "{file}: {f} missing");
    }
    table_renders(
        &std::fs::read_to_string(out.join("check.md")).unwrap(),
        file,
    );
}

/// check.md is one Markdown table: every row has the header's 7 cells when split at the
/// unescaped `|` only (GFM), and the notes' |x| bars are kept as `\|`, not turned into `/`.
fn table_renders(md: &str, file: &str) {
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
    assert!(rows.len() >= 12, "{file}: table rows {}", rows.len());
    for l in &rows {
        let mut cells = 0;
        let mut prev = ' ';
        for c in l.chars() {
            if c == '|' && prev != '\\' {
                cells += 1;
            }
            prev = c;
        }
        assert_eq!(cells, 8, "{file}: row `{l}` does not have 7 cells");
    }
    assert!(
        md.contains("ln\\|y(jT)\\|"),
        "{file}: |y(jT)| not escaped:\n{md}"
    );
    assert!(
        !md.contains("ln/y(jT)/"),
        "{file}: bars turned into slashes"
    );
    // Words, not Rust debug names, in the notes.
    for debug in ["Floquet Stable", "(Settled)", "ReachedEnd"] {
        assert!(!md.contains(debug), "{file}: `{debug}` in check.md:\n{md}");
    }
    assert!(md.contains("Floquet stable") && md.contains("HB reached the end of the window"));
}

#[test]
fn check_baseline_passes() {
    check_case("baseline.toml");
}

#[test]
fn check_backlash_passes() {
    check_case("backlash.toml");
}

#[test]
fn bad_window_exits_2_and_writes_nothing() {
    let out = tmpdir("bad");
    let st = strutt()
        .arg("check")
        .arg(repo().join("reports/cases/backlash.toml"))
        .args(["--window", "1.2:0.5", "--out"])
        .arg(out.join("o"))
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("window"));
    assert!(!out.join("o").exists());
}
