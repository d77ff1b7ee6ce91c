//! How far a sweep's solver moves its chewing metrics: the first `N` runs of
//! a sweep file (shipped configs, preset pattern) with the file's `[solver]`
//! against RK4 at 0.25 ms, the largest relative difference per metric.
//!
//! Run: `cargo run --release -p gastric-mill --example sweep_accuracy --
//! configs/sweeps/scale.toml 20`.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::model::{IntegratorKind, SolverConfig};
use gastric_mill::sweep::{BaseConfigs, METRICS, SweepSpec, run_point};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let file = args
        .get(1)
        .map_or("configs/sweeps/scale.toml", String::as_str);
    let n: usize = args.get(2).map_or(20, |s| s.parse().unwrap());
    let spec: SweepSpec = parse_toml(file, &std::fs::read_to_string(file).unwrap()).unwrap();
    spec.validate(file).unwrap();
    let preset = spec.pattern.as_deref().expect("a pattern sweep");
    let base = BaseConfigs::shipped(shipped_pattern(preset).expect("a preset pattern")).unwrap();
    let mut reference = spec.clone();
    reference.solver = Some(SolverConfig {
        integrator: IntegratorKind::Rk4,
        dt: 2.5e-4,
        ..spec.solver.unwrap()
    });
    let runs: Vec<Vec<f64>> = spec.runs().into_iter().take(n).collect();
    let rows: Vec<(String, String)> = runs
        .par_iter()
        .enumerate()
        .map(|(i, v)| {
            (
                run_point(&reference, &base, i, v),
                run_point(&spec, &base, i, v),
            )
        })
        .collect();
    let skip = 1 + spec.parameters.len();
    let metrics = [
        "forward_excursion",
        "gap_open",
        "gap_closed",
        "forward_while_closed",
    ];
    let mut worst = [0.0f64; 4];
    let mut evals = [0.0f64; 2];
    for (r, s) in &rows {
        let (r, s): (Vec<&str>, Vec<&str>) = (r.split(',').collect(), s.split(',').collect());
        for (k, m) in metrics.iter().enumerate() {
            let c = skip + METRICS.iter().position(|x| x == m).unwrap();
            let (a, b): (f64, f64) = (r[c].parse().unwrap(), s[c].parse().unwrap());
            worst[k] = worst[k].max(((b - a) / a).abs());
        }
        let c = skip + METRICS.iter().position(|x| *x == "rhs_evals").unwrap();
        evals[0] += r[c].parse::<f64>().unwrap() / 4.0; // RK4 at 0.25 ms: 4x the steps of 1 ms
        evals[1] += s[c].parse::<f64>().unwrap();
    }
    println!("{n} runs of {file}, solver {:?}", spec.solver);
    for (k, m) in metrics.iter().enumerate() {
        println!(
            "  {m}: largest relative difference {:.3} %",
            100.0 * worst[k]
        );
    }
    println!(
        "  RHS evaluations per run: {:.0} (RK4 at 1 ms: {:.0})",
        evals[1] / n as f64,
        evals[0] / n as f64
    );
}
