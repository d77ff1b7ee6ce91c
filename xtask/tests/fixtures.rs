//! Results that must not move: the committed results files of the small
//! sweeps in fixtures/sweeps (a grid, the same grid run in two shards and
//! merged, a paired Latin hypercube), rerun and compared byte for byte. They
//! were written by the command line before the core redesign (issue 27):
//! any change of the model, the runs, the analysis or the results format
//! that moves a number fails here; regenerate them only for a change that
//! means to (and say so in the commit).

#![allow(clippy::unwrap_used)]

mod common;

use common::{ROOT, scratch, text, xtask};
use std::path::Path;

/// Fails unless the file `written` is, byte for byte, the committed
/// `fixtures/sweeps/NAME`.
fn assert_committed(written: &Path, name: &str) {
    let committed = std::fs::read(Path::new(ROOT).join("fixtures/sweeps").join(name)).unwrap();
    assert!(
        std::fs::read(written).unwrap() == committed,
        "{} differs from the committed fixtures/sweeps/{name}: a result moved",
        written.display()
    );
}

fn run(dir: &Path, args: &[&str]) {
    let out = xtask(dir, args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
}

#[test]
fn a_grid_and_its_shards_merged_give_the_committed_results() {
    let dir = scratch();
    let sweep = format!("{ROOT}/fixtures/sweeps/grid.toml");
    run(&dir, &["sweep", &sweep, "--out", "out", "--threads", "2"]);
    assert_committed(&dir.join("out/grid.csv"), "grid.csv");
    for shard in ["0/2", "1/2"] {
        run(
            &dir,
            &["sweep", &sweep, "--out", "shards", "--shard", shard],
        );
    }
    run(
        &dir,
        &[
            "sweep",
            "merge",
            "shards/grid.shard-0-of-2.csv",
            "shards/grid.shard-1-of-2.csv",
            "--sweep",
            &sweep,
            "--out",
            "merged.csv",
        ],
    );
    assert_committed(&dir.join("merged.csv"), "grid.csv");
}

#[test]
fn a_paired_hypercube_gives_the_committed_results() {
    let dir = scratch();
    let sweep = format!("{ROOT}/fixtures/sweeps/paired.toml");
    run(&dir, &["sweep", &sweep, "--out", "out", "--threads", "2"]);
    assert_committed(&dir.join("out/paired.csv"), "paired.csv");
}
