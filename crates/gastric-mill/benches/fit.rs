//! The gm1 fit on the shipped fixtures with the shipped settings (what
//! `cargo xtask fit-gm1` does, without the file output).
//! Run: `cargo bench -p gastric-mill --bench fit`.

#![allow(clippy::unwrap_used, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::fit::{FitConfig, fit, load_data};
use std::ops::ControlFlow;

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn fit_gm1_shipped_fixtures(b: divan::Bencher) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/gm1");
    let manifest = std::fs::read_to_string(format!("{dir}/manifest.toml")).unwrap();
    let (_, traces) = load_data("manifest.toml", &manifest, |f| {
        Ok((
            f.to_owned(),
            std::fs::read_to_string(format!("{dir}/{f}")).unwrap(),
        ))
    })
    .unwrap();
    let cfg: FitConfig =
        parse_toml("gm1.toml", include_str!("../../../configs/fit/gm1.toml")).unwrap();
    b.bench(|| {
        fit(&traces, &cfg, |_, _, _| ControlFlow::Continue(()))
            .unwrap()
            .sigma
    });
}
