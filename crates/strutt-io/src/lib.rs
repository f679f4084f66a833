//! strutt-io — the one atomic file writer of the workspace.
//!
//! Every result file, chart and shard block is written through [`write_atomic_with`]: the
//! bytes go to a uniquely named temporary file beside the target (`.NAME.XXXXXX.tmp`, created
//! by `tempfile`, so two processes or threads writing the same file never share a temporary
//! file), are flushed (and synced to disk when asked), and the temporary file is renamed over
//! the target. A reader sees either the old file or the complete new one; a process killed at
//! any point leaves at most a `.tmp` file, which nothing reads; on any error the temporary file
//! is removed and the target is untouched.
//!
//! Files get the mode an ordinary `open(…, O_CREAT, 0666)` gives them, 0666 & !umask (the
//! temporary file's default 0600 would leave every result unreadable to anyone else whatever
//! the user's umask). A directory on the way that exists as something else (a file, a
//! device such as /dev/null, a dangling symbolic link) is refused with an
//! [`io::ErrorKind::NotADirectory`] error that names it.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;

/// Mode requested for every file written (the umask then applies, as for `File::create`).
pub const FILE_MODE: u32 = 0o666;

/// Create `dir` and its missing parents. A component that exists but is not a directory
/// (or is a symbolic link to nothing) is an [`io::ErrorKind::NotADirectory`] error naming
/// it and what it is, instead of the bare "File exists" of `create_dir_all`.
pub fn create_dir_all(dir: &Path) -> io::Result<()> {
    check_dir(dir)?;
    std::fs::create_dir_all(dir)
}

/// Whether `dir` is a directory or can be created as one, without creating anything: the
/// nearest existing component of the path must be a directory (symbolic links followed),
/// else an [`io::ErrorKind::NotADirectory`] error names it and what it is.
pub fn check_dir(dir: &Path) -> io::Result<()> {
    for a in dir.ancestors().filter(|a| !a.as_os_str().is_empty()) {
        let Ok(link) = std::fs::symlink_metadata(a) else {
            continue;
        };
        let what = match std::fs::metadata(a) {
            Ok(m) if m.is_dir() => break,
            Ok(m) if m.is_file() => "a file".to_string(),
            Ok(_) => "a device or other special file".to_string(),
            Err(_) if link.file_type().is_symlink() => format!(
                "a symbolic link to {}, which does not exist",
                std::fs::read_link(a)
                    .map(|t| t.display().to_string())
                    .unwrap_or_else(|_| "?".into())
            ),
            Err(e) => return Err(e),
        };
        return Err(io::Error::new(
            io::ErrorKind::NotADirectory,
            format!(
                "{} is {what}, not a directory (give an output directory that is a directory or does not exist yet)",
                a.display()
            ),
        ));
    }
    Ok(())
}

/// Stream into a temporary file beside `path`, then rename it over `path`. With `sync`, the
/// data reaches the disk before the rename. The parent directory is created if missing
/// ([`create_dir_all`]); the file gets mode [`FILE_MODE`] & !umask.
pub fn write_atomic_with(
    path: &Path,
    sync: bool,
    write: impl FnOnce(&mut File) -> io::Result<()>,
) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(FILE_MODE));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    write(tmp.as_file_mut())?;
    tmp.as_file_mut().flush()?;
    if sync {
        tmp.as_file().sync_all()?;
    }
    // On failure the temporary file is dropped, which deletes it.
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// [`write_atomic_with`] for bytes in memory.
pub fn write_atomic(path: &Path, bytes: &[u8], sync: bool) -> io::Result<()> {
    write_atomic_with(path, sync, |f| f.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_replaces_and_leaves_no_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/out.json");
        write_atomic(&p, b"one", true).unwrap();
        write_atomic(&p, b"two", false).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(entries(&d.path().join("sub")), vec!["out.json".to_string()]);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_removes_the_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.json");
        write_atomic(&p, b"old", false).unwrap();
        let e = write_atomic_with(&p, false, |f| {
            f.write_all(b"partial")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(d.path()), vec!["out.json".to_string()]);
    }

    /// Environment variable that makes [`umask_child`] write one file (its value, a path).
    const CHILD_TARGET: &str = "STRUTT_IO_UMASK_CHILD_TARGET";

    /// Run in a child process with a set umask by
    /// [`files_get_the_mode_the_umask_allows`] (the umask is process-wide, so the test sets
    /// it in a shell that execs this test binary); does nothing otherwise.
    #[test]
    fn umask_child() {
        if let Ok(p) = std::env::var(CHILD_TARGET) {
            write_atomic(Path::new(&p), b"x", false).unwrap();
        }
    }

    #[cfg(unix)]
    #[test]
    fn files_get_the_mode_the_umask_allows() {
        use std::os::unix::fs::PermissionsExt;
        // The expected mode is what open(O_CREAT, 0666) gives under that umask, 0666 & !umask
        // (before the fix every file was 0600 whatever the umask).
        let exe = std::env::current_exe().unwrap();
        let d = tempfile::tempdir().unwrap();
        for (umask, want) in [
            (0o022, 0o644),
            (0o002, 0o664),
            (0o077, 0o600),
            (0o027, 0o640),
        ] {
            let p = d.path().join(format!("out-{umask:o}.json"));
            let status = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!(
                    "umask {umask:03o} && exec \"$0\" tests::umask_child --exact --quiet"
                ))
                .arg(&exe)
                .env(CHILD_TARGET, &p)
                .status()
                .unwrap();
            assert!(status.success());
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, want, "umask {umask:03o}: mode {mode:o}");
            assert_eq!(want, FILE_MODE & !umask);
        }
        // In this process: the same mode as File::create (an independent writer) gives.
        let a = d.path().join("atomic");
        let b = d.path().join("create");
        write_atomic(&a, b"x", false).unwrap();
        std::fs::File::create(&b).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&a), mode(&b));
    }

    #[cfg(unix)]
    #[test]
    fn a_non_directory_on_the_way_is_named() {
        let d = tempfile::tempdir().unwrap();
        // A file where a directory should be.
        let f = d.path().join("file");
        std::fs::write(&f, b"x").unwrap();
        let e = write_atomic(&f.join("out.json"), b"x", false).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotADirectory);
        assert!(e.to_string().contains("is a file"), "{e}");
        // A device.
        let e = write_atomic(Path::new("/dev/null/out.json"), b"x", false).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotADirectory);
        assert!(e.to_string().contains("/dev/null is a device"), "{e}");
        // A dangling symbolic link, one level up.
        let link = d.path().join("link");
        std::os::unix::fs::symlink(d.path().join("missing"), &link).unwrap();
        let e = write_atomic(&link.join("sub/out.json"), b"x", false).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotADirectory);
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(!d.path().join("missing").exists());
        // A symbolic link to a directory is followed.
        let good = d.path().join("good");
        std::fs::create_dir(&good).unwrap();
        let to_good = d.path().join("to-good");
        std::os::unix::fs::symlink(&good, &to_good).unwrap();
        write_atomic(&to_good.join("out.json"), b"x", false).unwrap();
        assert_eq!(std::fs::read(good.join("out.json")).unwrap(), b"x");
    }

    #[test]
    fn concurrent_writers_of_one_file_do_not_collide() {
        // Eight threads write the same target; each temporary file is unique, so every
        // rename succeeds and the result is one writer's complete content.
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("chart.svg");
        std::thread::scope(|s| {
            for k in 0..8u8 {
                let p = p.clone();
                s.spawn(move || write_atomic(&p, &[k; 4096], false).unwrap());
            }
        });
        let got = std::fs::read(&p).unwrap();
        assert_eq!(got.len(), 4096);
        assert!(got.iter().all(|&b| b == got[0]));
        assert_eq!(entries(d.path()), vec!["chart.svg".to_string()]);
    }
}
