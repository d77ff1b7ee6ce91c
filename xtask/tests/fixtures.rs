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

fn committed(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(ROOT).join("fixtures/sweeps").join(name)).unwrap()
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
    assert!(
        std::fs::read(dir.join("out/grid.csv")).unwrap() == committed("grid.csv"),
        "the grid's results moved"
    );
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
    assert!(
        std::fs::read(dir.join("merged.csv")).unwrap() == committed("grid.csv"),
        "the merged shards differ from the grid's results"
    );
}

#[test]
fn a_paired_hypercube_gives_the_committed_results() {
    let dir = scratch();
    let sweep = format!("{ROOT}/fixtures/sweeps/paired.toml");
    run(&dir, &["sweep", &sweep, "--out", "out", "--threads", "2"]);
    assert!(
        std::fs::read(dir.join("out/paired.csv")).unwrap() == committed("paired.csv"),
        "the paired sweep's results moved"
    );
}
