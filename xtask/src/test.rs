//! `cargo xtask test`: every test of the project, with what the tests need
//! installed first where this machine allows it (as root, from Debian's
//! packages): slurm-wlm and munge for the SLURM test. Then
//! `cargo test --workspace --locked`. Tests whose tools are missing say that
//! they were skipped.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

#[derive(clap::Args)]
pub struct Args {
    /// Do not install anything; tests whose tools are missing are skipped.
    #[arg(long)]
    no_install: bool,
    /// Arguments passed on to `cargo test` (after `--`).
    #[arg(last = true)]
    cargo_args: Vec<String>,
}

/// Debian packages the tests use, with a file each installs.
const PACKAGES: [(&str, &str); 2] = [
    ("slurm-wlm", "/usr/sbin/slurmctld"),
    ("munge", "/usr/sbin/munged"),
];

fn is_root() -> bool {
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
            "cargo xtask test: not installing {} (needs root and apt-get); the SLURM test will be skipped",
            missing.join(" ")
        );
        return;
    }
    eprintln!(
        "cargo xtask test: installing {} (Debian packages) for the SLURM test",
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
            "cargo xtask test: installing {} failed; the SLURM test will be skipped",
            missing.join(" ")
        );
    }
}

pub fn run(args: &Args) -> Result<()> {
    if !args.no_install {
        install();
    }
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut child = Command::new(cargo)
        .args(["test", "--workspace", "--locked"])
        .args(&args.cargo_args)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .context("cannot run cargo test")?;
    // Pass the output on, adding up the test binaries' result lines.
    let mut totals = [0u64; 3];
    if let Some(out) = child.stdout.take() {
        for line in std::io::BufRead::lines(std::io::BufReader::new(out)) {
            let line = line.context("cannot read cargo test's output")?;
            println!("{line}");
            if let Some(rest) = line.strip_prefix("test result: ") {
                for (k, word) in ["passed", "failed", "ignored"].iter().enumerate() {
                    totals[k] += count_before(rest, word);
                }
            }
        }
    }
    let status = child.wait().context("cannot wait for cargo test")?;
    println!(
        "all test binaries: {} passed, {} failed, {} ignored",
        totals[0], totals[1], totals[2]
    );
    if !status.success() {
        bail!("cargo test failed ({status})");
    }
    Ok(())
}

/// The number before ` word` in a `test result:` line ("ok. 12 passed; ...").
fn count_before(line: &str, word: &str) -> u64 {
    line.split(';')
        .filter_map(|part| part.trim().strip_suffix(word))
        .filter_map(|n| n.trim().rsplit(' ').next()?.parse::<u64>().ok())
        .sum()
}
