//! The isometric experiment on the shipped example config.

use gastric_mill::ModelError;
use gastric_mill::config::parse_toml;
use gastric_mill::isometric::{Isometric, IsometricConfig, IsometricSample};
use proptest::prelude::*;

const EXAMPLE: &str = include_str!("../../../../configs/isometric/gm1_20hz.toml");

fn example() -> IsometricConfig {
    parse_toml("gm1_20hz.toml", EXAMPLE).unwrap()
}

fn run(cfg: &IsometricConfig) -> Vec<IsometricSample> {
    let exp = Isometric::new("test", cfg).unwrap();
    let mut rows = Vec::new();
    exp.run(|s| rows.push(*s)).unwrap();
    rows
}

/// Mean tension over the last second of the stimulus.
fn plateau(rows: &[IsometricSample], cfg: &IsometricConfig) -> f64 {
    let (t0, t1) = (cfg.stimulus.stop - 1.0, cfg.stimulus.stop);
    let sel: Vec<f64> = rows
        .iter()
        .filter(|r| r.t >= t0 && r.t < t1)
        .map(|r| r.tension)
        .collect();
    sel.iter().sum::<f64>() / sel.len() as f64
}

/// Tension at rest before the stimulus (the passive baseline).
fn baseline(rows: &[IsometricSample]) -> f64 {
    rows[0].tension
}

#[test]
fn higher_stimulus_frequency_raises_the_plateau() {
    let mut previous = 0.0;
    for f in [5.0, 10.0, 15.0, 20.0, 30.0] {
        let mut cfg = example();
        cfg.stimulus.frequency_hz = f;
        let p = plateau(&run(&cfg), &cfg);
        assert!(
            p > previous * 1.05,
            "{f} Hz: plateau {p} mN not above {previous} mN"
        );
        previous = p;
    }
}

#[test]
fn lengthening_beyond_the_optimum_lowers_active_tension() {
    let active = |l_m: f64| {
        let mut cfg = example();
        cfg.muscle_length = l_m;
        let rows = run(&cfg);
        plateau(&rows, &cfg) - baseline(&rows)
    };
    let rest = example().muscle_length;
    let (at_rest, longer, longest) = (active(rest), active(rest + 1.5), active(rest + 3.0));
    assert!(
        longer < at_rest && longest < longer,
        "{at_rest} {longer} {longest}"
    );
    // Shorter than the optimum lowers it too (ascending limb of eq. 2).
    assert!(active(rest - 2.0) < at_rest);
}

#[test]
fn example_plateau_is_near_f_max_at_the_reference_frequency() {
    // At f = f_ref, n^2 averages slightly above 1 (kernel ripple), so a ~ 1 and
    // the active plateau sits near f_max at the rest length.
    let cfg = example();
    let rows = run(&cfg);
    let p = plateau(&rows, &cfg);
    assert!(
        (p - cfg.muscle.f_max).abs() < 0.05 * cfg.muscle.f_max,
        "plateau {p}"
    );
}

#[test]
fn bad_experiments_are_rejected_with_the_key() {
    let mut cfg = example();
    cfg.muscle_length = 1.0;
    let e = Isometric::new("exp.toml", &cfg).unwrap_err().to_string();
    assert!(e.contains("exp.toml") && e.contains("muscle_length"), "{e}");
    let mut cfg = example();
    cfg.muscle.series.k2 = -3.0;
    let e = Isometric::new("exp.toml", &cfg).unwrap_err().to_string();
    assert!(e.contains("exp.toml") && e.contains("series.k2"), "{e}");
    let mut cfg = example();
    cfg.duration = -1.0;
    assert!(matches!(
        Isometric::new("exp.toml", &cfg),
        Err(ModelError::Integrator { .. })
    ));
    let text = EXAMPLE.replace("duration = 10.0", "duration = 10.0\nduraton = 3.0");
    let e = parse_toml::<IsometricConfig>("exp.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("exp.toml") && e.contains("duraton") && e.contains("line"),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn tension_is_finite_nonnegative_and_relaxes_to_baseline(
        f in 2.0..60.0f64,
        stretch in -2.0..3.0f64,
        train in 0.2..3.0f64,
    ) {
        let mut cfg = example();
        cfg.stimulus = gastric_mill::isometric::Stimulus { frequency_hz: f, start: 0.5, stop: 0.5 + train };
        cfg.muscle_length += stretch;
        cfg.duration = 0.5 + train + 5.0;
        let exp = Isometric::new("test", &cfg).unwrap();
        let mut rows = Vec::new();
        exp.run(|s| rows.push(*s)).unwrap();
        let base = baseline(&rows);
        for r in &rows {
            prop_assert!(r.tension.is_finite() && r.tension >= 0.0, "{r:?}");
            // RK4 at 1 ms is inside its stability region along the run.
            let lambda = exp.muscle().ce_eigenvalue(cfg.muscle_length, r.l_c, r.a);
            prop_assert!(lambda.abs() * cfg.dt < 2.78, "lambda {} at {:?}", lambda, r);
        }
        let last = rows.last().unwrap().tension;
        prop_assert!((last - base).abs() < 1e-3 * cfg.muscle.f_max, "last {} base {}", last, base);
    }
}
