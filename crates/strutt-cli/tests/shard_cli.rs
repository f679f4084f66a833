//! Sharded maps and `strutt merge`, end to end (no Slurm needed): a merge of 3 shards is
//! byte-equal to a single run; missing, duplicated, truncated and foreign shards give a
//! clear error naming the shard and exit code 2; an interrupted map (kill -9) resumes and
//! ends with the bytes of an uninterrupted run.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The test grid: Ω down to 0.2 so that the cost balance matters, small enough to be quick.
const MAP: [&str; 6] = ["--omega", "0.2:4:37", "--kappa", "0:1:23", "--zeta", "0.05"];

fn strutt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strutt"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str], extra: &[&Path]) -> Output {
    let mut c = strutt();
    c.args(args);
    for p in extra {
        c.arg(p);
    }
    c.output().unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "status {:?}\nstdout {}\nstderr {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Map `MAP` (plus `extra` flags) into `out`, whole or as `--shard K/N`.
fn map(out: &Path, shard: Option<&str>, extra: &[&str]) -> Output {
    let mut c = strutt();
    c.arg("map").args(MAP).args(extra).arg("--out").arg(out);
    if let Some(s) = shard {
        c.args(["--shard", s]);
    }
    c.output().unwrap()
}

fn merge(inputs: &[&Path], out: &Path) -> Output {
    let mut c = strutt();
    c.arg("merge");
    for i in inputs {
        c.arg(i);
    }
    c.arg("--out").arg(out).output().unwrap()
}

/// Every file of `a` equals the same file of `b`, byte for byte, and both have the same set.
fn same_dirs(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b));
    for n in names(a) {
        assert!(
            std::fs::read(a.join(&n)).unwrap() == std::fs::read(b.join(&n)).unwrap(),
            "{n} differs"
        );
    }
}

/// A single run, and the three shards of the same map in `dir/shards`.
fn setup(tag: &str, plots: bool) -> (PathBuf, PathBuf, PathBuf) {
    let d = tmpdir(tag);
    let single = d.join("single");
    let shards = d.join("shards");
    let np: &[&str] = if plots { &[] } else { &["--no-plots"] };
    ok(&map(&single, None, np));
    for k in 1..=3 {
        ok(&map(&shards, Some(&format!("{k}/3")), np));
    }
    (d, single, shards)
}

fn fails_naming(o: &Output, what: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    for w in what {
        assert!(err.contains(w), "`{w}` not in: {err}");
    }
}

#[test]
fn merge_of_three_shards_is_byte_equal_to_a_single_run() {
    let (d, single, shards) = setup("merge3", true);
    let files: Vec<String> = std::fs::read_dir(&shards)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files.len(), 3, "only shard files are left: {files:?}");
    let merged = d.join("merged");
    ok(&merge(&[&shards], &merged));
    same_dirs(&single, &merged);
    assert!(merged.join("map.json").exists() && merged.join("map.png").exists());
    // Shards spread over several directories merge the same way.
    let split = d.join("split");
    std::fs::create_dir_all(&split).unwrap();
    std::fs::rename(
        shards.join("shard-0002-of-0003.shard"),
        split.join("shard-0002-of-0003.shard"),
    )
    .unwrap();
    let merged2 = d.join("merged2");
    ok(&merge(&[&shards, &split], &merged2));
    same_dirs(&single, &merged2);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn missing_duplicated_truncated_and_foreign_shards_are_refused() {
    let (d, _single, shards) = setup("faults", false);
    let s2 = shards.join("shard-0002-of-0003.shard");
    let bytes = std::fs::read(&s2).unwrap();
    let out = d.join("out");

    // Missing: shard 2 of 3.
    let missing = d.join("missing");
    std::fs::create_dir_all(&missing).unwrap();
    for k in [1, 3] {
        let n = format!("shard-000{k}-of-0003.shard");
        std::fs::copy(shards.join(&n), missing.join(&n)).unwrap();
    }
    fails_naming(
        &merge(&[&missing], &out),
        &["missing", "2/3", "shard-0002-of-0003.shard"],
    );

    // Duplicated: the same shard twice (a copy under another name).
    let dup = shards.join("copy-of-2.shard");
    std::fs::copy(&s2, &dup).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &[
            "duplicated",
            "2/3",
            "copy-of-2.shard",
            "shard-0002-of-0003.shard",
        ],
    );
    std::fs::remove_file(&dup).unwrap();

    // Truncated (a shard cut short, as by a full disk) and corrupted (one byte).
    std::fs::write(&s2, &bytes[..bytes.len() * 2 / 3]).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &["shard-0002-of-0003.shard", "truncated"],
    );
    let mut flipped = bytes.clone();
    let at = flipped.len() - 100;
    flipped[at] ^= 1;
    std::fs::write(&s2, &flipped).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &["shard-0002-of-0003.shard", "checksum"],
    );
    std::fs::write(&s2, &bytes).unwrap();

    // Foreign: a shard 2/3 of another map (other ζ) in place of ours.
    let other = d.join("other");
    let o = strutt()
        .arg("map")
        .args(["--omega", "0.2:4:37", "--kappa", "0:1:23", "--zeta", "0.06"])
        .args(["--no-plots", "--shard", "2/3", "--out"])
        .arg(&other)
        .output()
        .unwrap();
    ok(&o);
    std::fs::copy(other.join("shard-0002-of-0003.shard"), &s2).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &["shard-0002-of-0003.shard", "foreign", "zeta"],
    );
    // Foreign: a shard of a 4-way cut of the same map.
    std::fs::write(&s2, &bytes).unwrap();
    let four = d.join("four");
    ok(&map(&four, Some("2/4"), &["--no-plots"]));
    let stray = shards.join("shard-0002-of-0004.shard");
    std::fs::copy(four.join("shard-0002-of-0004.shard"), &stray).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &["shard-0002-of-0004.shard", "foreign", "shard count"],
    );
    std::fs::remove_file(&stray).unwrap();

    // Foreign version: a shard rewritten (valid checksum) as if by another strutt version.
    let (mut h, b) = strutt_map::shard::read_block(&s2).unwrap();
    h.tool_version = "0.0.1".into();
    strutt_map::shard::write_block(&s2, &h, &b, false).unwrap();
    fails_naming(
        &merge(&[&shards], &out),
        &["shard-0002-of-0003.shard", "foreign", "0.0.1"],
    );
    std::fs::write(&s2, &bytes).unwrap();

    // Nothing written by any refused merge; the intact set still merges.
    assert!(!out.exists());
    ok(&merge(&[&shards], &out));
    // No shard files at all, and bad --shard values.
    fails_naming(&merge(&[&d.join("missing-dir")], &out), &["missing-dir"]);
    for bad in ["0/3", "4/3", "3", "a/b"] {
        let o = map(&d.join("bad"), Some(bad), &["--no-plots"]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_map_resumes_to_the_bytes_of_an_uninterrupted_run() {
    let d = tmpdir("resume");
    // Big enough to take a few seconds (cost grows like 1/Ω: start low).
    let grid = [
        "--omega",
        "0.02:4:1500",
        "--kappa",
        "0:1:800",
        "--zeta",
        "0.05",
        "--no-plots",
        "--threads",
        "2",
    ];
    let clean = d.join("clean");
    let t0 = std::time::Instant::now();
    ok(&run(&[&["map"][..], &grid, &["--out"]].concat(), &[&clean]));
    let full = t0.elapsed();
    assert!(!clean.join(".progress").exists(), "progress removed");

    let out = d.join("out");
    let mut child = strutt()
        .arg("map")
        .args(grid)
        .arg("--out")
        .arg(&out)
        .spawn()
        .unwrap();
    // Kill -9 once some chunks are on disk, well before the end.
    let progress = out.join(".progress");
    let deadline = std::time::Instant::now() + full * 3;
    let mut seen = 0;
    while std::time::Instant::now() < deadline {
        seen = std::fs::read_dir(&progress).map(|r| r.count()).unwrap_or(0);
        if seen >= 8 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the map finished before it could be killed: enlarge the grid"
    );
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(seen >= 8, "no chunks seen before the kill");
    assert!(
        !out.join("map.json").exists(),
        "no output from a killed run"
    );
    let rerun = run(&[&["map"][..], &grid, &["--out"]].concat(), &[&out]);
    ok(&rerun);
    let err = String::from_utf8_lossy(&rerun.stderr);
    assert!(err.contains("resumed"), "{err}");
    same_dirs(&clean, &out);
    let _ = std::fs::remove_dir_all(&d);
}
