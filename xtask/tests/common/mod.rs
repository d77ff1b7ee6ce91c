//! Helpers shared by the command-line tests: a scratch folder, the real
//! binary, and config texts edited line by line.

#![allow(dead_code, clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The repository root.
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// A fresh working directory, removed when the test is done with it.
///
/// A test that fails keeps its folder for inspection (the path is printed);
/// one that passes leaves nothing behind, so repeated test runs (and a
/// property test's hundreds of cases, some writing tens of MB) do not fill
/// the disk.
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failing test's folder {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A new [`Scratch`] folder, unique to this process and call.
pub fn scratch() -> Scratch {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "gastric-mill-cli-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// Runs `cargo xtask ARGS` (the built binary) in `dir`.
pub fn xtask(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// Bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `text` with every line that starts with `starts` replaced by `with`.
pub fn replace_line(text: &str, starts: &str, with: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        out.push_str(if line.starts_with(starts) { with } else { line });
        out.push('\n');
    }
    out
}

/// Fails unless the command failed with a named error (exit 1, not a panic).
pub fn refused(out: &Output) -> String {
    let err = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "expected a named error (exit 1):\n{err}"
    );
    assert!(
        err.starts_with("error: ") && !err.contains("panicked"),
        "{err}"
    );
    err
}

/// Fails unless the command failed with a named error saying every one of `says`.
pub fn refused_saying(dir: &Path, args: &[&str], says: &[&str]) -> String {
    let err = refused(&xtask(dir, args));
    for s in says {
        assert!(err.contains(s), "{args:?}: expected `{s}` in: {err}");
    }
    err
}

/// Every file under `dir` with its contents (a snapshot to compare).
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap_or_default());
            }
        }
    }
    out
}

/// Starts a `simulate` of the proctolin pattern into `dir/out` and waits
/// until it holds the output's lock.
pub fn start_long_run(dir: &Path, duration: &str) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            duration,
            "--no-lag-check",
        ])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lock = dir.join("out/.gastric-mill.lock");
    let t0 = Instant::now();
    loop {
        let holder = std::fs::read_to_string(&lock).unwrap_or_default();
        if holder.contains(&format!("pid {}", child.id())) || t0.elapsed() > Duration::from_secs(60)
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}
