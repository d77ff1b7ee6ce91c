//! Benchmarks of the robustness analysis. Run:
//! `cargo bench -p gastric-mill --bench robustness`.

#![allow(clippy::unwrap_used, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::limits::Limits;
use gastric_mill::sweep::{BaseConfigs, InputConfig, Plan, SweepSpec};

fn main() {
    divan::main();
}

fn plan(file: &str) -> Plan {
    plan_with(file, None)
}

/// The plan of `file`, with its runs cut to `duration` seconds if given.
fn plan_with(file: &str, duration: Option<f64>) -> Plan {
    let path = format!(
        "{}/../../configs/robustness/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut spec: SweepSpec = parse_toml(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    if let Some(d) = duration {
        spec.duration = d;
    }
    let base = BaseConfigs::shipped_with(InputConfig::Paired(
        shipped_pattern("spontaneous").unwrap(),
        shipped_pattern("proctolin").unwrap(),
    ))
    .unwrap();
    Plan::new(&path, spec, base, &Limits::default()).unwrap()
}

/// One paired sample of configs/robustness/seed.toml (135 numbers set, the
/// muscles rescaled to their paths, two runs of 60 s at Rosenbrock 2e-4):
/// its first eight samples in turn, so that the median is of typical ones.
#[divan::bench(sample_count = 16)]
fn robustness_pair_60s(bencher: divan::Bencher) {
    let plan = plan("seed.toml");
    let mut k = 0usize;
    bencher.bench_local(|| {
        k = (k + 1) % 8;
        plan.row(k)
    });
}

/// The same samples with runs of 1 ms: what a sample costs besides its
/// integration (the 135 numbers written into the config texts, the texts
/// parsed, the model built and checked, the pattern generated, the
/// analysis), to set against [`robustness_pair_60s`].
#[divan::bench(sample_count = 16)]
fn robustness_pair_setup(bencher: divan::Bencher) {
    let plan = plan_with("seed.toml", Some(0.001));
    let mut k = 0usize;
    bencher.bench_local(|| {
        k = (k + 1) % 8;
        plan.row(k)
    });
}
