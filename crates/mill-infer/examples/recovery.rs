//! Recovery and calibration over repeated problems (issue 29's
//! validation). Recovery: the truth (the shipped values) is run once,
//! `REPEATS` targets are made from it with independent noise, each is
//! inferred by SMC, and the share of targets whose 90 % interval holds the
//! truth is counted per unknown, with its binomial standard error, against
//! the share a calibrated posterior gives with P particles, 0.9 (P - 1) /
//! (P + 1).
//! Simulation-based calibration (`--sbc`, Talts et al. 2018): each of
//! `REPEATS` problems draws its own truth from the prior (seeded), and the
//! truth's rank among the posterior's particles must be uniform (a
//! chi-square test on 10 bins per unknown) besides the 90 % coverage;
//! its runs are 4 s at rtol 1e-4, recovery's 8 s at 1e-5.
//! `cargo run --release -p mill-infer --example recovery [--sbc] [REPEATS]
//! [PARTICLES] [PATH=VALUE ...]` (overrides of the configs, for truth and
//! inference alike, e.g. `pattern.jitter.isi_cv=0`; without `--sbc`, one of
//! an unknown's path sets the truth instead of the shipped value); last
//! results in docs/inverse.md.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use mill_infer::{InferSpec, Outcome, infer, report, synthetic_target};
use mill_model::overrides::Overrides;
use rand::{Rng, SeedableRng};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::ops::ControlFlow;

const SPEC: &str = r#"name = "recovery"
pattern = "proctolin"
duration = DURATION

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
rtol = TOL
atol = TOL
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
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let sbc = args.first().is_some_and(|a| a == "--sbc");
    if sbc {
        args.remove(0);
    }
    let mut args = args.into_iter();
    let repeats: usize = args.next().map_or(40, |a| a.parse().unwrap());
    let particles: usize = args.next().map_or(60, |a| a.parse().unwrap());
    // PATH=VALUE of an unknown sets the truth; any other, the configs.
    let (truth_args, config_args): (Vec<String>, Vec<String>) = args
        .partition(|a| SPEC.contains(&format!("path = \"{}\"", a.split('=').next().unwrap_or(""))));
    assert!(
        !sbc || truth_args.is_empty(),
        "--sbc draws the truths from the prior: {truth_args:?}"
    );
    let set = Overrides::parse(&config_args).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let write = |seed: usize, target: &str| -> InferSpec {
        let text = SPEC
            .replace("PARTICLES", &particles.to_string())
            .replace("SEED", &seed.to_string())
            // SBC's 200 problems: shorter runs at the examples' tolerance.
            .replace("DURATION", if sbc { "4.0" } else { "8.0" })
            .replace("TOL", if sbc { "1e-4" } else { "1e-5" });
        std::fs::write(dir.path().join("i.toml"), text).unwrap();
        std::fs::write(dir.path().join("target.csv"), target).unwrap();
        InferSpec::load(&dir.path().join("i.toml"), &set).unwrap()
    };
    // A placeholder target to load the runs.
    let spec = write(0, "t,medial_y,lateral_x,lateral_y\n0.0,0.0,0.0,0.0\n");
    let names: Vec<String> = spec.priors.iter().map(|p| p.name.clone()).collect();
    let mut shipped = spec.base_values.clone();
    for a in &truth_args {
        let (path, v) = a.split_once('=').unwrap();
        shipped[names.iter().position(|n| n == path).unwrap()] = v.parse().unwrap();
    }
    let shipped_rows = mill_infer::trajectory_text(&spec, &shipped).unwrap();
    let mut held = vec![0usize; names.len()];
    let mut ranks = vec![[0usize; 10]; names.len()];
    let mut sims = 0u64;
    let started = std::time::Instant::now();
    let cols: Vec<String> = ["medial_y", "lateral_x", "lateral_y"]
        .map(String::from)
        .to_vec();
    for r in 0..repeats {
        let (truth, rows) = if sbc {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2018 + r as u64);
            let truth: Vec<f64> = spec.priors.iter().map(|q| q.value(rng.random())).collect();
            let rows = mill_infer::trajectory_text(&spec, &truth).unwrap();
            (truth, rows)
        } else {
            (shipped.clone(), shipped_rows.clone())
        };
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
        let samples = st.samples();
        let rep = report(&spec, &out);
        let mut line = format!("{r:3}");
        for (k, m) in rep.marginals.iter().enumerate() {
            let inside = (m.q05..=m.q95).contains(&truth[k]);
            held[k] += usize::from(inside);
            let rank = samples.iter().filter(|v| v[k] < truth[k]).count();
            ranks[k][rank * 10 / (samples.len() + 1)] += 1;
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
    // The 90 % interval of P equally weighted particles (linear between
    // order statistics) holds a draw of the same posterior with
    // probability 0.9 (P - 1) / (P + 1), not 0.9: 0.84 for 30 particles.
    let p = particles as f64;
    let nominal = 0.9 * (p - 1.0) / (p + 1.0);
    let se = (nominal * (1.0 - nominal) / repeats as f64).sqrt();
    println!(
        "\n{} {repeats} {}, {particles} particles, {sims} simulations in {:.0} s; nominal {nominal:.3} (0.9 (P - 1) / (P + 1)), binomial se {se:.3}",
        if sbc { "SBC:" } else { "recovery:" },
        if sbc {
            "problems drawn from the prior"
        } else {
            "targets of one truth"
        },
        started.elapsed().as_secs_f64()
    );
    let chi2 = ChiSquared::new(9.0).unwrap();
    for ((n, h), bins) in names.iter().zip(&held).zip(&ranks) {
        let rate = *h as f64 / repeats as f64;
        let mut line = format!(
            "{n:36} held in {h:3} of {repeats}: {rate:.3} ({:+.1} se)",
            (rate - nominal) / se
        );
        if sbc {
            let e = repeats as f64 / 10.0;
            let stat: f64 = bins.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
            line.push_str(&format!(
                "; ranks {bins:?}, chi-square {stat:.1}, p {:.3}",
                1.0 - chi2.cdf(stat)
            ));
        }
        println!("{line}");
    }
}
