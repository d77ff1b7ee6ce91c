//! `cargo xtask test`: every test of the project, with what the tests need
//! installed first where this machine allows it (as root, from Debian's
//! packages): slurm-wlm and munge for the SLURM test, chromium and
//! chromium-driver for the browser tests. Then `cargo test --workspace
//! --locked --release` (the release profile: the tests reuse the build of
//! `cargo xtask` itself instead of compiling every dependency a second
//! time; docs/decisions.md, "CI"); then, on the default runs of `cargo xtask simulate` written
//! first, the Python package's tests (its wheel built by maturin into a
//! virtual environment under target/, pytest) and the browser tests of the 3-D
//! view (tests/browser: Node's test runner driving Debian's Chromium through
//! playwright-core, installed by `npm ci` from the lock file). The Python
//! environment and `npm ci` are installed beside `cargo test`, on threads of
//! their own, since they need nothing of the Rust build. Tests whose tools
//! are missing say that they were skipped.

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
    /// Skip the Python package's tests.
    #[arg(long)]
    no_python: bool,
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

/// `cargo xtask fuzz`: the generated-input tests with a seed of their own.
#[derive(clap::Args)]
pub struct FuzzArgs {
    /// The seed (default: from the clock; printed either way).
    #[arg(long)]
    seed: Option<u64>,
    /// How many cases.
    #[arg(long, default_value_t = 200)]
    cases: u32,
}

/// Runs the ignored random-seed variant of xtask/tests/generated.rs.
pub fn fuzz(args: &FuzzArgs) -> Result<()> {
    let seed = args.seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64)
    });
    println!(
        "fuzz seed {seed}, {} cases (`cargo xtask fuzz --seed {seed}` reproduces them)",
        args.cases
    );
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args([
            "test",
            "--locked",
            "-p",
            "xtask",
            "--test",
            "generated",
            "--",
        ])
        .args([
            "--ignored",
            "--nocapture",
            "generated_inputs_with_a_random_seed",
        ])
        .env("GM_FUZZ_SEED", seed.to_string())
        .env("GM_FUZZ_CASES", args.cases.to_string())
        .status()?;
    if !status.success() {
        bail!(
            "fuzz seed {seed} found a failure (above); `cargo xtask fuzz --seed {seed}` reproduces it"
        );
    }
    Ok(())
}

pub fn run(args: &Args) -> Result<()> {
    // Each phase's wall time, printed at the end (docs/performance.md, "CI").
    let mut phases: Vec<(&str, f64)> = Vec::new();
    let mut clock = std::time::Instant::now();
    let mut lap = |name: &'static str, phases: &mut Vec<(&str, f64)>| {
        phases.push((name, clock.elapsed().as_secs_f64()));
        clock = std::time::Instant::now();
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("the workspace folder")?
        .to_path_buf();
    if !args.no_install {
        install();
    }
    lap("installing Debian packages", &mut phases);
    // The Python and Node installs (downloads, unpacking) need nothing of
    // the Rust build: they run beside it instead of after it.
    let no_install = args.no_install;
    let python_root = root.clone();
    let python_env =
        (!args.no_python).then(|| std::thread::spawn(move || python_env(&python_root, no_install)));
    let browser_root = root.clone();
    let browser_env = (!args.no_browser)
        .then(|| std::thread::spawn(move || browser_env(&browser_root, no_install)));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    // In the release profile, which `cargo xtask` has just built: the test
    // profile would compile every dependency again, at opt-level 3, for
    // 2-4 minutes. What its debug assertions checked is a test of its own
    // (the linearisation's promised structure).
    cmd.args(["test", "--workspace", "--locked", "--release"])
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
    lap(
        "cargo test (build and run; the installs beside it)",
        &mut phases,
    );
    let runs = cli_runs(&root)?;
    lap("the default runs", &mut phases);
    let python = family("python", "--no-python", joined(python_env), || {
        python_tests(&root, &runs)
    });
    lap("python: wheel, pytest", &mut phases);
    let browser = family("browser", "--no-browser", joined(browser_env), || {
        browser_tests(&root, &runs)
    });
    lap("browser tests", &mut phases);
    let line: Vec<String> = phases
        .iter()
        .map(|(name, s)| format!("{name} {s:.0} s"))
        .collect();
    println!("cargo xtask test: wall time by phase: {}", line.join("; "));
    python.and(browser)
}

/// The default runs of `cargo xtask simulate --no-lag-check`, as a user
/// runs it (built if it is not), in target/test-runs: what the Python and
/// browser tests compare with.
fn cli_runs(root: &Path) -> Result<std::path::PathBuf> {
    let runs = root.join("target/test-runs");
    if runs.exists() {
        std::fs::remove_dir_all(&runs)
            .with_context(|| format!("cannot clear {}", runs.display()))?;
    }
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
        .current_dir(root)
        .output()
        .context("cannot run simulate for the Python and browser tests")?;
    if !out.status.success() {
        bail!(
            "simulate for the Python and browser tests failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(runs)
}

/// What a test family needs installed, prepared while the Rust tests build.
enum Prepared {
    /// Ready to run.
    Ready,
    /// Not run, and why (printed with the family's result).
    Skipped(String),
}

/// The Python test environment: a virtual environment in target/ made with
/// this machine's python3, with maturin, numpy, pytest and the rest pinned
/// in requirements-test.txt (from PyPI). Its output is captured (it runs
/// beside `cargo test`) and shown only if it fails.
fn python_env(root: &Path, no_install: bool) -> Result<Prepared> {
    if !responds("python3") {
        return Ok(Prepared::Skipped("no python3".into()));
    }
    let venv = root.join("target/python-venv");
    let bin = venv.join("bin");
    if bin.join("maturin").exists() && bin.join("pytest").exists() {
        return Ok(Prepared::Ready);
    }
    if no_install {
        return Ok(Prepared::Skipped(
            "--no-install, and target/python-venv has no maturin and pytest".into(),
        ));
    }
    let requirements = root.join("crates/gastric-mill-py/requirements-test.txt");
    quietly(
        Command::new("python3").args(["-m", "venv"]).arg(&venv),
        "python3 -m venv",
    )
    .and_then(|()| {
        quietly(
            Command::new(bin.join("pip"))
                .args(["install", "-q", "--disable-pip-version-check", "-r"])
                .arg(&requirements),
            "pip install -r requirements-test.txt",
        )
    })
    .with_context(|| {
        format!(
            "cannot make the Python test environment in {}",
            venv.display()
        )
    })?;
    Ok(Prepared::Ready)
}

/// The Python package's tests, in the environment [`python_env`] made: its
/// wheel built by maturin, installed there, and pytest run on
/// crates/gastric-mill-py/tests.
fn python_tests(root: &Path, runs: &Path) -> Result<()> {
    let bin = root.join("target/python-venv/bin");
    let crate_dir = root.join("crates/gastric-mill-py");
    let wheels = root.join("target/wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    let built = Command::new(bin.join("maturin"))
        .args(["build", "--release", "--locked", "--quiet", "-m"])
        .arg(crate_dir.join("Cargo.toml"))
        .arg("--out")
        .arg(&wheels)
        .status()
        .is_ok_and(|s| s.success());
    let wheel = std::fs::read_dir(&wheels).ok().and_then(|d| {
        d.filter_map(|e| e.ok())
            .map(|e| e.path())
            .find(|p| p.extension().is_some_and(|x| x == "whl"))
    });
    let Some(wheel) = wheel.filter(|_| built) else {
        bail!("maturin could not build the wheel of crates/gastric-mill-py");
    };
    quietly(
        Command::new(bin.join("pip"))
            .args([
                "install",
                "-q",
                "--disable-pip-version-check",
                "--force-reinstall",
                "--no-deps",
            ])
            .arg(&wheel),
        &format!("pip install {}", wheel.display()),
    )?;
    let mut cmd = Command::new(bin.join("python"));
    cmd.args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(crate_dir.join("tests"))
        .env("GM_RUNS", runs)
        .env("GM_XTASK", root.join("target/release/xtask"));
    let mut counts = [0u64; 2];
    let status = echo(&mut cmd, "pytest", |line| {
        for (k, word) in ["passed", "failed"].iter().enumerate() {
            // The summary line: "19 passed, 1 failed in 4.32s".
            let Some((head, _)) = line.rsplit_once(" in ") else {
                continue;
            };
            counts[k] += head
                .split(',')
                .filter_map(|part| part.trim().strip_suffix(word))
                .filter_map(|n| n.trim().rsplit(' ').next()?.parse::<u64>().ok())
                .sum::<u64>();
        }
    })?;
    println!(
        "python tests: {} passed, {} failed ({})",
        counts[0],
        counts[1],
        wheel
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    );
    if !status.success() || counts[1] > 0 {
        bail!("python tests failed ({status})");
    }
    Ok(())
}

/// The browser tests' tools: Node, npm and Chromium found, and
/// playwright-core installed by `npm ci` from the lock file (output
/// captured, shown only if it fails).
fn browser_env(root: &Path, no_install: bool) -> Result<Prepared> {
    let dir = root.join("tests/browser");
    let missing: Vec<&str> = [("node", responds("node")), ("npm", responds("npm"))]
        .into_iter()
        .chain([("chromium", Path::new(&chromium()).exists())])
        .filter(|(_, ok)| !ok)
        .map(|(n, _)| n)
        .collect();
    if !missing.is_empty() {
        return Ok(Prepared::Skipped(format!(
            "{} not found; on Debian: apt-get install nodejs npm chromium",
            missing.join(", ")
        )));
    }
    if dir.join("node_modules/playwright-core").exists() {
        return Ok(Prepared::Ready);
    }
    if no_install {
        return Ok(Prepared::Skipped(
            "--no-install, and tests/browser has no node_modules".into(),
        ));
    }
    quietly(
        Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
            .current_dir(&dir),
        "npm ci in tests/browser",
    )?;
    Ok(Prepared::Ready)
}

/// The Chromium the browser tests drive (`GM_BROWSER`, or Debian's).
fn chromium() -> String {
    std::env::var("GM_BROWSER").unwrap_or_else(|_| "/usr/bin/chromium".into())
}

/// The browser tests of tests/browser, on the default runs in `runs`, with
/// the tools [`browser_env`] found.
fn browser_tests(root: &Path, runs: &Path) -> Result<()> {
    let dir = root.join("tests/browser");
    let chromium = chromium();
    let work = root.join("target/browser-test");
    let artifacts = work.join("artifacts");
    let mut cmd = Command::new("node");
    cmd.args(["--test", "--test-reporter=tap"])
        .current_dir(&dir)
        .env("GM_RUNS", runs)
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

/// Whether `prog --version` runs and succeeds: the tool is there.
fn responds(prog: &str) -> bool {
    Command::new(prog)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Runs `cmd` with its output captured (it runs beside `cargo test`): an
/// error with that output if it fails.
fn quietly(cmd: &mut Command, what: &str) -> Result<()> {
    let out = cmd.output().with_context(|| format!("cannot run {what}"))?;
    if !out.status.success() {
        bail!(
            "{what} failed ({}):\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}

/// Runs a family of tests whose tools were `prepared` (`None`: not
/// started, because of `flag`), or says why it did not.
fn family(
    name: &str,
    flag: &str,
    prepared: Option<Result<Prepared>>,
    tests: impl FnOnce() -> Result<()>,
) -> Result<()> {
    match prepared {
        None => {
            println!("{name} tests: not run ({flag})");
            Ok(())
        }
        Some(Ok(Prepared::Skipped(why))) => {
            println!("{name} tests: SKIPPED ({why})");
            Ok(())
        }
        Some(Ok(Prepared::Ready)) => tests(),
        Some(Err(e)) => Err(e),
    }
}

/// The result of a preparation thread (`None`: none was started).
fn joined(handle: Option<std::thread::JoinHandle<Result<Prepared>>>) -> Option<Result<Prepared>> {
    handle.map(|h| {
        h.join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the preparation thread panicked")))
    })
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
