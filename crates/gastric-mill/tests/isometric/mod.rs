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
        Err(gastric_mill::FitError::Model(ModelError::Integrator { .. }))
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
        cfg.stimulus = gastric_mill::isometric::Stimulus::single(f, 0.5, 0.5 + train);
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

mod protocols {
    use gastric_mill::config::parse_toml;
    use gastric_mill::protocol::{ProtocolConfig, ProtocolRun, run_protocol};

    fn runs(name: &str, text: &str) -> Vec<ProtocolRun> {
        let cfg: ProtocolConfig = parse_toml(name, text).unwrap();
        run_protocol(name, &cfg, None, |_, _| {}).unwrap()
    }

    fn of<'a>(runs: &'a [ProtocolRun], variant: &str) -> Vec<&'a ProtocolRun> {
        runs.iter().filter(|r| r.variant == variant).collect()
    }

    #[test]
    fn augmentation_builds_up_at_16_s_or_less_and_not_at_32_s_and_eq_4_never() {
        let runs = runs(
            "stein2006.toml",
            include_str!("../../../../configs/isometric/stein2006.toml"),
        );
        for f in [5.0, 10.0, 20.0] {
            let aug: Vec<_> = of(&runs, "augmented")
                .into_iter()
                .filter(|r| r.frequency_hz == f)
                .collect();
            let mut previous = f64::INFINITY;
            for r in &aug {
                let ratio = r.last_over_first();
                if r.interval <= 16.0 {
                    assert!(ratio > 1.03, "{f} Hz, {} s: last/first {ratio}", r.interval);
                } else {
                    assert!(ratio < 1.01, "{f} Hz, {} s: last/first {ratio}", r.interval);
                }
                // More at shorter intervals (runs are listed by rising interval).
                assert!(ratio < previous, "{f} Hz, {} s", r.interval);
                previous = ratio;
                // Force rises from train to train.
                let a = r.active_peaks();
                assert!(a.windows(2).all(|w| w[1] >= w[0] - 1e-9), "{a:?}");
            }
            // Eq. (4): the states decay with tau_a and tau_e between trains, so
            // a train's peak differs from the first by at most the memory left
            // after the pause, exp(-interval / max tau); numerically nothing.
            for r in of(&runs, "seed")
                .into_iter()
                .filter(|r| r.frequency_hz == f)
            {
                let bound = 2.0 * (-r.interval / 0.2f64).exp();
                let a = r.active_peaks();
                for p in &a {
                    assert!(
                        (p / a[0] - 1.0).abs() <= bound.max(1e-12),
                        "{f} Hz, {} s: {a:?}",
                        r.interval
                    );
                }
            }
        }
        // Augmentation hardly depends on the train frequency (Stein et al. 2006).
        let at = |f: f64, gap: f64| {
            of(&runs, "augmented")
                .into_iter()
                .find(|r| r.frequency_hz == f && r.interval == gap)
                .unwrap()
                .last_over_first()
        };
        for gap in [2.0, 8.0] {
            let (lo, hi) = (at(5.0, gap) - 1.0, at(20.0, gap) - 1.0);
            assert!(hi / lo < 1.5, "{gap} s: +{lo} at 5 Hz, +{hi} at 20 Hz");
        }
        // Uncalibrated, the augmented transform's first 20 Hz train is 2.5
        // times the force eq. 4 was fitted to; the calibrated variant (gain
        // normalised) gives the seed's first train and augments as much.
        let first = |variant: &str, f: f64| {
            of(&runs, variant)
                .into_iter()
                .find(|r| r.frequency_hz == f)
                .unwrap()
                .active_peaks()[0]
        };
        let seed = first("seed", 20.0);
        assert!(first("augmented", 20.0) > 2.0 * seed);
        let cal = first("calibrated", 20.0);
        assert!((cal / seed - 1.0).abs() < 1e-4, "{cal} against {seed}");
        for gap in [2.0, 8.0, 32.0] {
            let cal = of(&runs, "calibrated")
                .into_iter()
                .find(|r| r.frequency_hz == 20.0 && r.interval == gap)
                .unwrap()
                .last_over_first();
            assert!((cal - at(20.0, gap)).abs() < 0.01, "{gap} s: {cal}");
        }
    }

    #[test]
    fn gm4_is_nearly_linear_in_frequency_and_proctolin_acts_more_at_10_than_at_40_hz() {
        let runs = runs(
            "gm4_modulation.toml",
            include_str!("../../../../configs/isometric/gm4_modulation.toml"),
        );
        let curve = |v: &str| -> Vec<(f64, f64)> {
            of(&runs, v)
                .into_iter()
                .map(|r| (r.frequency_hz, r.active_peaks()[0]))
                .collect()
        };
        // R^2 of the straight line through the points.
        let r2 = |pts: &[(f64, f64)]| {
            let n = pts.len() as f64;
            let (mx, my) = (
                pts.iter().map(|p| p.0).sum::<f64>() / n,
                pts.iter().map(|p| p.1).sum::<f64>() / n,
            );
            let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
            let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
            sxy * sxy / (sxx * syy)
        };
        // The variants take the shipped proctolin preset's gm4 action.
        let text = include_str!("../../../../configs/isometric/gm4_modulation.toml");
        let cfg: ProtocolConfig = parse_toml("gm4_modulation.toml", text).unwrap();
        let preset =
            gastric_mill::modulator::Modulator::resolve("proctolin", |_| unreachable!()).unwrap();
        let gm4 = gastric_mill::model::MUSCLES
            .iter()
            .position(|n| *n == "gm4")
            .unwrap();
        for (name, v) in cfg.variant_list("gm4_modulation.toml").unwrap() {
            if name.ends_with("+proctolin") {
                assert_eq!(v.modulation, preset.action[gm4], "{name}");
            }
        }
        let bad: ProtocolConfig = parse_toml(
            "p.toml",
            &text.replacen("modulator = \"proctolin\"", "modulator = \"oxytocin\"", 1),
        )
        .unwrap();
        let e = bad.variant_list("p.toml").unwrap_err().to_string();
        assert!(e.contains(".modulator") && e.contains("oxytocin"), "{e}");
        let (gm4, seed) = (curve("gm4"), curve("seed"));
        assert!(r2(&gm4) > 0.999, "gm4: R^2 {}", r2(&gm4));
        assert!(r2(&seed) < 0.97, "seed n^2: R^2 {}", r2(&seed));
        let force = |v: &str, f: f64| {
            curve(v)
                .into_iter()
                .find(|p| p.0 == f)
                .map(|p| p.1)
                .unwrap()
        };
        // Roughly proportional: four times the frequency, four times the force.
        let ratio = force("gm4", 40.0) / force("gm4", 10.0);
        assert!((3.5..4.5).contains(&ratio), "gm4 40/10 Hz: {ratio}");
        for base in ["seed", "gm4"] {
            let with = format!("{base}+proctolin");
            let (g10, g40) = (
                force(&with, 10.0) / force(base, 10.0),
                force(&with, 40.0) / force(base, 40.0),
            );
            assert!(
                g40 > 1.0 && g10 > g40 + 0.1,
                "{base}: x{g10} at 10 Hz, x{g40} at 40 Hz"
            );
        }
    }

    #[test]
    fn short_bursts_of_a_linear_muscle_follow_the_spike_number() {
        let runs = runs(
            "morris_hooper1997.toml",
            include_str!("../../../../configs/isometric/morris_hooper1997.toml"),
        );
        for (variant, most) in [("linear", 1.25), ("seed", f64::INFINITY)] {
            for k in [2, 4, 8] {
                let peaks: Vec<f64> = of(&runs, variant)
                    .into_iter()
                    .filter(|r| r.spikes == k)
                    .map(|r| r.active_peaks()[0])
                    .collect();
                let spread = peaks.iter().copied().fold(0.0, f64::max)
                    / peaks.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(spread < most, "{variant}, {k} spikes: {peaks:?}");
                if variant == "seed" && k == 8 {
                    // n^2: the same spikes closer together give more force
                    // (for 2 spikes the 50-ms kernel merges them at any of
                    // these frequencies).
                    assert!(spread > 2.0, "seed, {k} spikes: {peaks:?}");
                }
            }
        }
    }

    fn cfg_of(text: &str) -> ProtocolConfig {
        parse_toml("replay.toml", text).unwrap()
    }

    #[test]
    fn a_replayed_spike_train_gives_one_peak_per_burst() {
        let mut text = String::from(
            r#"note = "test"
muscle_length = 12.0
output_step = 0.01
rest = 1.0
protocol = { kind = "replay", file = "rec.csv", neuron = "LG" }
drive = { f_ref_hz = 20.0, kernel_tau = 0.05 }
activation = { tau_e = 0.05, tau_a = 0.2 }
"#,
        );
        text.push_str(
            &include_str!("../../../../configs/isometric/stein2006.toml")[include_str!(
                "../../../../configs/isometric/stein2006.toml"
            )
            .find("[muscle]")
            .unwrap()..],
        );
        let cfg: ProtocolConfig = parse_toml("replay.toml", &text).unwrap();
        let mut csv = String::from("neuron,time_s\n");
        for on in [1.0, 4.0, 7.5] {
            for k in 0..10 {
                csv.push_str(&format!("LG,{}\n", on + k as f64 * 0.05));
            }
        }
        let runs = run_protocol("replay.toml", &cfg, Some(&csv), |_, _| {}).unwrap();
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].onsets, vec![1.0, 4.0, 7.5]);
        assert_eq!(runs[0].peaks.len(), 3);
        assert!(runs[0].active_peaks().iter().all(|p| *p > 1.0));
        // A neuron the file does not have is named.
        let bad = text.replace("neuron = \"LG\"", "neuron = \"DG\"");
        let cfg: ProtocolConfig = parse_toml("replay.toml", &bad).unwrap();
        let e = run_protocol("replay.toml", &cfg, Some(&csv), |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("protocol.neuron") && e.contains("DG"), "{e}");
        // A bad spike time is named by the spike file's line, once.
        let late = csv.replace("LG,1.05\n", "LG,-1.05\n");
        let e = run_protocol("replay.toml", &cfg_of(&text), Some(&late), |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("rec.csv:3: "), "{e}");
        assert_eq!(e.matches("rec.csv").count(), 1, "{e}");
    }

    #[test]
    fn bad_protocols_are_named_by_key() {
        let text = include_str!("../../../../configs/isometric/stein2006.toml");
        for (from, to, key) in [
            (
                "intervals = [2.0,",
                "intervals = [-2.0,",
                "protocol.intervals[0]",
            ),
            ("trains = 6 ", "trains = 0 ", "protocol.trains"),
            (
                "frequencies_hz = [5.0,",
                "frequencies_hz = [0.0,",
                "protocol.frequencies_hz[0]",
            ),
            ("tau = 7.0", "tau = 0.0", "activation.augmentation.tau"),
        ] {
            assert!(text.contains(from), "{from}");
            let cfg: ProtocolConfig = parse_toml("p.toml", &text.replace(from, to)).unwrap();
            let e = run_protocol("p.toml", &cfg, None, |_, _| {})
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{key}: {e}");
        }
        let unknown = text.replace("kind = \"repeated_trains\"", "kind = \"ramp\"");
        let e = parse_toml::<ProtocolConfig>("p.toml", &unknown)
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.toml") && e.contains("ramp"), "{e}");
    }
}
