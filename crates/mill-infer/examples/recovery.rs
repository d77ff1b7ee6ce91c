//! Recovery over repeated noise draws (issue 29's validation): the truth
//! (the shipped values) is run once, `REPEATS` targets are made from it
//! with independent noise, each is inferred by SMC, and the share of
//! targets whose 90 % interval holds the truth is counted per unknown, with
//! its binomial standard error. `cargo run --release -p mill-infer
//! --example recovery [REPEATS] [PARTICLES] [PATH=VALUE ...]` (overrides of
//! the configs, for truth and inference alike, e.g.
//! `pattern.jitter.isi_cv=0`; one of an unknown's path sets the truth
//! instead of the shipped value); last results in docs/inverse.md.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use mill_infer::{InferSpec, Outcome, infer, report, synthetic_target};
use mill_model::overrides::Overrides;
use std::ops::ControlFlow;

const SPEC: &str = r#"name = "recovery"
pattern = "proctolin"
duration = 8.0

[target]
file = "target.csv"
columns = ["medial_y", "lateral_x", "lateral_y"]
noise_mm = 0.05

[method]
kind = "smc"
particles = PARTICLES
seed = SEED
ess_fraction = 0.5
max_moves = 10
max_simulations = 200000

[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 1e-5
atol = 1e-5
h_max = 0.05
output_step = 0.01

[[parameter]]
path = "pattern.neurons.LG.duty"
range = [0.3, 0.7]
source = "assumed (recovery check)"

[[parameter]]
path = "geometry.suspension.translation"
factor = [0.5, 2.0]
source = "assumed (recovery check)"

[[parameter]]
path = "muscles.gm6b.f_max"
factor = [0.5, 2.0]
source = "assumed (recovery check)"
"#;

fn main() {
    let mut args = std::env::args().skip(1);
    let repeats: usize = args.next().map_or(40, |a| a.parse().unwrap());
    let particles: usize = args.next().map_or(60, |a| a.parse().unwrap());
    // PATH=VALUE of an unknown sets the truth; any other, the configs.
    let (truth_args, config_args): (Vec<String>, Vec<String>) = args
        .partition(|a| SPEC.contains(&format!("path = \"{}\"", a.split('=').next().unwrap_or(""))));
    let set = Overrides::parse(&config_args).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let write = |seed: usize, target: &str| -> InferSpec {
        let text = SPEC
            .replace("PARTICLES", &particles.to_string())
            .replace("SEED", &seed.to_string());
        std::fs::write(dir.path().join("i.toml"), text).unwrap();
        std::fs::write(dir.path().join("target.csv"), target).unwrap();
        InferSpec::load(&dir.path().join("i.toml"), &set).unwrap()
    };
    // The truth's trajectory, once (a placeholder target to load the runs).
    let spec = write(0, "t,medial_y,lateral_x,lateral_y\n0.0,0.0,0.0,0.0\n");
    let names: Vec<String> = spec.priors.iter().map(|p| p.name.clone()).collect();
    let mut truth = spec.base_values.clone();
    for a in &truth_args {
        let (path, v) = a.split_once('=').unwrap();
        truth[names.iter().position(|n| n == path).unwrap()] = v.parse().unwrap();
    }
    let rows = mill_infer::trajectory_text(&spec, &truth).unwrap();
    let mut held = vec![0usize; names.len()];
    let mut sims = 0u64;
    let started = std::time::Instant::now();
    let cols: Vec<String> = ["medial_y", "lateral_x", "lateral_y"]
        .map(String::from)
        .to_vec();
    for r in 0..repeats {
        let target = synthetic_target("truth", &rows, &cols, 0.1, 0.05, 1000 + r as u64).unwrap();
        let spec = write(r, &target);
        let out = infer(
            &spec,
            None,
            &mut |_| ControlFlow::Continue(()),
            &mut |_, _| {},
        )
        .unwrap();
        let Outcome::Posterior(st) = &out else {
            unreachable!()
        };
        sims += st.simulations;
        let rep = report(&spec, &out);
        let mut line = format!("{r:3}");
        for (k, m) in rep.marginals.iter().enumerate() {
            let inside = (m.q05..=m.q95).contains(&truth[k]);
            held[k] += usize::from(inside);
            line.push_str(&format!(
                "  {}{:.4} [{:.4}, {:.4}]",
                if inside { ' ' } else { '*' },
                m.median,
                m.q05,
                m.q95
            ));
        }
        println!("{line}");
    }
    let se = (0.9 * 0.1 / repeats as f64).sqrt();
    println!(
        "\n{repeats} targets, {particles} particles, {sims} simulations in {:.0} s; nominal 0.90, binomial se {se:.3}",
        started.elapsed().as_secs_f64()
    );
    for (n, h) in names.iter().zip(&held) {
        let rate = *h as f64 / repeats as f64;
        println!(
            "{n:36} held in {h:3} of {repeats}: {rate:.3} ({:+.1} se)",
            (rate - 0.9) / se
        );
    }
}
