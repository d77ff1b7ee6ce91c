//! The cluster path on a real one-node SLURM: `tests/slurm/test.sh` (the
//! shipped `configs/slurm/sweep.sh` as a job array, merged, compared byte for
//! byte with a single-machine run; a cancelled shard resubmitted). Needs root
//! and Debian's slurm-wlm and munge, which `cargo xtask test` installs where
//! it can; skipped with a message otherwise.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{scratch, text};

use std::path::Path;
use std::process::Command;

/// Why the test cannot run here, if it cannot.
fn missing() -> Option<String> {
    let uid = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| text(&o.stdout));
    if uid.map(|u| u.trim() != "0").unwrap_or(true) {
        return Some("not root (the test starts SLURM's daemons)".into());
    }
    for tool in [
        "/usr/sbin/slurmctld",
        "/usr/sbin/slurmd",
        "/usr/sbin/munged",
        "/usr/bin/sbatch",
    ] {
        if !Path::new(tool).exists() {
            return Some(format!(
                "{tool} is not installed (apt-get install slurm-wlm munge, or run `cargo xtask test` as root)"
            ));
        }
    }
    None
}

#[test]
fn the_job_script_runs_a_sweep_on_a_real_slurm_and_merges_it_byte_identical() {
    if let Some(why) = missing() {
        eprintln!("SKIPPED the SLURM test: {why}");
        return;
    }
    let dir = scratch();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/slurm/test.sh");
    let out = Command::new("bash")
        .args([script, dir.to_str().unwrap(), env!("CARGO_BIN_EXE_xtask")])
        .output()
        .unwrap();
    let log = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "{log}");
    assert!(log.contains("byte-identical again"), "{log}");
    println!("{log}");
}
