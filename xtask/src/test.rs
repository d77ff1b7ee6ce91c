//! `cargo xtask test`: every test of the project, with what the tests need
//! installed first where this machine allows it (as root, from Debian's
//! packages): slurm-wlm and munge for the SLURM test, chromium and
//! chromium-driver for the browser tests. Then `cargo test --workspace
//! --locked`, then the browser tests of the 3-D view (tests/browser: Node's
//! test runner driving Debian's Chromium through playwright-core, installed
//! by `npm ci` from the lock file) on runs this binary writes first. Tests
//! whose tools are missing say that they were skipped.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

#[derive(clap::Args)]
pub struct Args {
    /// Do not install anything; tests whose tools are missing are skipped.
    #[arg(long)]
    no_install: bool,
    /// Skip the browser tests.
    #[arg(long)]
    no_browser: bool,
    /// Arguments passed on to `cargo test` (after `--`).
    #[arg(last = true)]
    cargo_args: Vec<String>,
}

/// Debian packages the tests use, with a file each installs.
const PACKAGES: [(&str, &str); 4] = [
    ("slurm-wlm", "/usr/sbin/slurmctld"),
    ("munge", "/usr/sbin/munged"),
    ("chromium", "/usr/bin/chromium"),
    ("chromium-driver", "/usr/bin/chromedriver"),
];

/// Whether this process runs as root.
pub fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

fn install() {
    let missing: Vec<&str> = PACKAGES
        .iter()
        .filter(|(_, file)| !Path::new(file).exists())
        .map(|(p, _)| *p)
        .collect();
    if missing.is_empty() {
        return;
    }
    if !is_root() || !Path::new("/usr/bin/apt-get").exists() {
        eprintln!(
            "cargo xtask test: not installing {} (needs root and apt-get); the tests that need them will be skipped",
            missing.join(" ")
        );
        return;
    }
    eprintln!(
        "cargo xtask test: installing {} (Debian packages) for the SLURM and browser tests",
        missing.join(" ")
    );
    let ok = Command::new("apt-get")
        .args(["update", "-qq"])
        .status()
        .is_ok_and(|s| s.success())
        && Command::new("apt-get")
            .args(["install", "-y", "-qq", "--no-install-recommends"])
            .args(&missing)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|s| s.success());
    if !ok {
        eprintln!(
            "cargo xtask test: installing {} failed; the tests that need them will be skipped",
            missing.join(" ")
        );
    }
}

pub fn run(args: &Args) -> Result<()> {
    if !args.no_install {
        install();
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["test", "--workspace", "--locked"])
        .args(&args.cargo_args);
    // Pass the output on, adding up the test binaries' result lines.
    let mut totals = [0u64; 3];
    let status = echo(&mut cmd, "cargo test", |line| {
        if let Some(rest) = line.strip_prefix("test result: ") {
            for (k, word) in ["passed", "failed", "ignored"].iter().enumerate() {
                totals[k] += count_before(rest, word);
            }
        }
    })?;
    println!(
        "all test binaries: {} passed, {} failed, {} ignored",
        totals[0], totals[1], totals[2]
    );
    if !status.success() {
        bail!("cargo test failed ({status})");
    }
    if args.no_browser {
        println!("browser tests: not run (--no-browser)");
        return Ok(());
    }
    browser_tests(args.no_install)
}

/// The browser tests of tests/browser, on the default runs written into
/// target/browser-test by this binary; skipped, with the reason, where Node,
/// npm or Chromium is missing.
fn browser_tests(no_install: bool) -> Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("the workspace folder")?
        .to_path_buf();
    let dir = root.join("tests/browser");
    let chromium = std::env::var("GM_BROWSER").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let have = |prog: &str| {
        Command::new(prog)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let missing: Vec<&str> = [("node", have("node")), ("npm", have("npm"))]
        .into_iter()
        .chain([("chromium", Path::new(&chromium).exists())])
        .filter(|(_, ok)| !ok)
        .map(|(n, _)| n)
        .collect();
    if !missing.is_empty() {
        println!(
            "browser tests: SKIPPED ({} not found; on Debian: apt-get install nodejs npm chromium)",
            missing.join(", ")
        );
        return Ok(());
    }
    if !dir.join("node_modules/playwright-core").exists() {
        if no_install {
            println!(
                "browser tests: SKIPPED (--no-install, and tests/browser has no node_modules)"
            );
            return Ok(());
        }
        eprintln!(
            "cargo xtask test: npm ci in tests/browser (playwright-core, from the lock file)"
        );
        let ok = Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
            .current_dir(&dir)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            bail!("npm ci in {} failed", dir.display());
        }
    }
    let work = root.join("target/browser-test");
    let runs = work.join("runs");
    if runs.exists() {
        std::fs::remove_dir_all(&runs)
            .with_context(|| format!("cannot clear {}", runs.display()))?;
    }
    // `cargo xtask simulate`, as a user runs it (and built if it is not).
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "run",
            "--release",
            "--quiet",
            "--locked",
            "-p",
            "xtask",
            "--",
        ])
        .args(["simulate", "--no-lag-check", "--out"])
        .arg(&runs)
        .current_dir(&root)
        .output()
        .context("cannot run simulate for the browser tests")?;
    if !out.status.success() {
        bail!(
            "simulate for the browser tests failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let artifacts = work.join("artifacts");
    let mut cmd = Command::new("node");
    cmd.args(["--test", "--test-reporter=tap"])
        .current_dir(&dir)
        .env("GM_RUNS", &runs)
        .env("GM_ARTIFACTS", &artifacts)
        .env("GM_BROWSER", &chromium);
    let mut counts = [0u64; 2];
    let status = echo(&mut cmd, "node --test", |line| {
        for (k, word) in ["# pass ", "# fail "].iter().enumerate() {
            if let Some(n) = line.strip_prefix(word).and_then(|n| n.trim().parse().ok()) {
                counts[k] = n;
            }
        }
    })?;
    println!(
        "browser tests: {} passed, {} failed (screenshots and frame times in {})",
        counts[0],
        counts[1],
        artifacts.display()
    );
    if !status.success() || counts[1] > 0 {
        bail!("browser tests failed ({status})");
    }
    Ok(())
}

/// Runs `cmd`, printing its standard output line by line and handing each
/// line to `each`; its exit status.
fn echo(
    cmd: &mut Command,
    what: &str,
    mut each: impl FnMut(&str),
) -> Result<std::process::ExitStatus> {
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot run {what}"))?;
    if let Some(out) = child.stdout.take() {
        for line in std::io::BufRead::lines(std::io::BufReader::new(out)) {
            let line = line.with_context(|| format!("cannot read the output of {what}"))?;
            println!("{line}");
            each(&line);
        }
    }
    child
        .wait()
        .with_context(|| format!("cannot wait for {what}"))
}

/// The number before ` word` in a `test result:` line ("ok. 12 passed; ...").
fn count_before(line: &str, word: &str) -> u64 {
    line.split(';')
        .filter_map(|part| part.trim().strip_suffix(word))
        .filter_map(|n| n.trim().rsplit(' ').next()?.parse::<u64>().ok())
        .sum()
}
