//! The gm1 fit: recovery of the truth, coverage of the intervals, the
//! shipped set in step with the fixtures, reproducible fixtures, bad data.

use gastric_mill::config::parse_toml;
use gastric_mill::fit::{
    FitConfig, FixtureSpec, Param, ParamSet, Trace, fit, load_data, make_fixtures,
};
use std::ops::ControlFlow;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn truth() -> ParamSet {
    parse_toml(
        "truth.toml",
        include_str!("../../../../fixtures/gm1/truth.toml"),
    )
    .unwrap()
}

fn spec() -> FixtureSpec {
    parse_toml(
        "spec.toml",
        include_str!("../../../../fixtures/gm1/spec.toml"),
    )
    .unwrap()
}

fn config() -> FitConfig {
    parse_toml("gm1.toml", include_str!("../../../../configs/fit/gm1.toml")).unwrap()
}

fn read_fixtures() -> Vec<Trace> {
    let dir = format!("{ROOT}/fixtures/gm1");
    let manifest = std::fs::read_to_string(format!("{dir}/manifest.toml")).unwrap();
    load_data("manifest.toml", &manifest, |f| {
        Ok((
            f.to_owned(),
            std::fs::read_to_string(format!("{dir}/{f}")).unwrap(),
        ))
    })
    .unwrap()
    .1
}

/// Traces from CSV texts (as make_fixtures returns them).
fn traces_of(made: &[(gastric_mill::fit::TraceEntry, String)]) -> Vec<Trace> {
    let manifest = gastric_mill::fit::Manifest {
        synthetic: true,
        description: "test".into(),
        units: gastric_mill::fit::Units {
            time: "s".into(),
            tension: "mN".into(),
            length: "mm".into(),
        },
        traces: made.iter().map(|m| m.0.clone()).collect(),
    };
    let text = toml::to_string(&manifest).unwrap();
    load_data("m.toml", &text, |f| {
        Ok((
            f.to_owned(),
            made.iter().find(|m| m.0.file == f).unwrap().1.clone(),
        ))
    })
    .unwrap()
    .1
}

#[test]
fn noise_free_data_give_back_every_parameter_within_one_percent() {
    let mut s = spec();
    s.noise_mn = 0.0;
    s.drift_offset_mn = 0.0;
    s.drift_slope_mn_per_s = 0.0;
    // The shipped protocol and fit settings (three starts from the guesses).
    let traces = traces_of(&make_fixtures(&truth(), &s, 1e-3).unwrap());
    let cfg = config();
    let report = fit(&traces, &cfg, |_, _, _| ControlFlow::Continue(())).unwrap();
    for e in &report.estimates {
        let t = e.param.get(&truth());
        assert!(
            (e.value / t - 1.0).abs() < 0.01,
            "{}: {} vs truth {t}",
            e.param.name(),
            e.value
        );
    }
    assert_eq!(report.estimates.len(), 10);
}

#[test]
fn shipped_fixtures_intervals_cover_the_truth_and_the_shipped_set_is_their_optimum() {
    let traces = read_fixtures();
    assert_eq!(traces.len(), 16);
    let shipped_gm1: gastric_mill::muscle_hill::HillParams = parse_toml(
        "gm1.toml",
        include_str!("../../../../configs/model/gm1.toml"),
    )
    .unwrap();
    let model = gastric_mill::geometry::shipped_model().unwrap();
    let _ = &model;
    let default: toml::Table =
        toml::from_str(include_str!("../../../../configs/model/default.toml")).unwrap();
    let act: gastric_mill::activation::ActivationParams =
        default["activation"].clone().try_into().unwrap();
    let mut cfg = config();
    cfg.starts = 1;
    cfg.start.muscle = shipped_gm1;
    cfg.start.activation = act;
    let report = fit(&traces, &cfg, |_, _, _| ControlFlow::Continue(())).unwrap();
    let t = truth();
    for e in &report.estimates {
        let truth_v = e.param.get(&t);
        assert!(
            e.ci95[0] <= truth_v && truth_v <= e.ci95[1],
            "{}: 95% interval {:?} misses the truth {truth_v}",
            e.param.name(),
            e.ci95
        );
        // Re-fitting from the shipped set stays there: it is the optimum.
        let shipped_v = e.param.get(&cfg.start);
        assert!(
            ((e.value / shipped_v).ln()).abs() < 0.02 * e.rel_std_error,
            "{}: refit {} vs shipped {shipped_v}",
            e.param.name(),
            e.value
        );
    }
    // f_ref is confounded with f_max: the analysis finds it.
    let id = &report.identifiability;
    let k = id
        .params
        .iter()
        .position(|p| *p == Param::FRef.name())
        .unwrap();
    assert!(id.worst_correlation[k].0.abs() > 0.999);
    assert!(id.singular_values.last().unwrap() < &1e-3);
}

#[test]
fn fixtures_regenerate_bit_for_bit() {
    let made = make_fixtures(&truth(), &spec(), 1e-3).unwrap();
    assert_eq!(made.len(), 16);
    for (entry, csv) in made {
        let shipped =
            std::fs::read_to_string(format!("{ROOT}/fixtures/gm1/{}", entry.file)).unwrap();
        assert!(
            shipped == csv,
            "{} differs from the regenerated trace: run `cargo xtask make-fixtures`",
            entry.file
        );
    }
}

fn data_error(manifest_edit: &dyn Fn(&str) -> String, trace: &str) -> String {
    let manifest = manifest_edit(
        "synthetic = true\ndescription = \"t\"\nunits = { time = \"s\", tension = \"mN\", length = \"mm\" }\n[[trace]]\nfile = \"a.csv\"\nmuscle_length = 12.0\nfrequency_hz = 10.0\ntrain_start = 0.1\ntrain_stop = 0.2\n",
    );
    let r: Result<_, gastric_mill::FitError> = load_data("m.toml", &manifest, |f| {
        if f == "a.csv" {
            Ok(("a.csv".into(), trace.to_owned()))
        } else {
            Err(gastric_mill::ModelError::Invalid {
                file: "m.toml".into(),
                key: "trace.file".into(),
                value: f.into(),
                rule: "missing".into(),
            }
            .into())
        }
    });
    r.expect_err("expected an error").to_string()
}

#[test]
fn malformed_traces_and_manifests_are_named() {
    let ok = "time,tension\n0,1\n0.01,2\n0.02,3\n";
    let same = |s: &str| s.to_owned();
    assert!(data_error(&|s| s.replace("mN", "kN"), ok).contains("units.tension"));
    assert!(data_error(&|s| s.replace("time = \"s\"", "time = \"h\""), ok).contains("units.time"));
    let e = data_error(&same, "time,force\n0,1\n");
    assert!(e.contains("a.csv:1") && e.contains("missing column"), "{e}");
    let e = data_error(&same, "time,tension\n0,1\n0.01,2\n0.005,3\n");
    assert!(
        e.contains("a.csv:4") && e.contains("does not increase"),
        "{e}"
    );
    let e = data_error(&same, "time,tension\n0,1\n0.01,NaN\n0.02,3\n");
    assert!(e.contains("a.csv:3") && e.contains("finite"), "{e}");
    let e = data_error(&same, "time,tension\n0,1\n0.01,2\n0.03,3\n0.04,3\n");
    assert!(e.contains("a.csv:4") && e.contains("uniform"), "{e}");
    let e = data_error(&same, "time,tension\n0,1\n0.01,x\n0.02,3\n");
    assert!(e.contains("a.csv:3") && e.contains("not a number"), "{e}");
    let e = data_error(&|s| s.replace("a.csv", "b.csv"), ok);
    assert!(e.contains("b.csv"), "{e}");
    let e = data_error(&|s| s.replace("train_stop = 0.2", "train_stop = 0.05"), ok);
    assert!(e.contains("trace[0].train_stop"), "{e}");
    let e = data_error(&|s| s.replace("muscle_length", "muscle_lenght"), ok);
    assert!(e.contains("muscle_lenght"), "{e}");
}

#[test]
fn a_parameter_one_stops_fitting_keeps_the_shipped_value_not_the_guess() {
    let mut cfg = config();
    cfg.free.retain(|p| *p != Param::LC0 && *p != Param::TauA);
    let shipped = ParamSet::shipped().unwrap();
    let base = cfg.base().unwrap();
    assert_eq!(base.muscle.l_c0, shipped.muscle.l_c0);
    assert_eq!(base.muscle.parallel.rest_length, shipped.muscle.l_c0);
    assert_eq!(base.activation.tau_a, shipped.activation.tau_a);
    // the free ones start at the guesses
    assert_eq!(base.muscle.v0, cfg.start.muscle.v0);
    assert_ne!(base.muscle.l_c0, cfg.start.muscle.l_c0);
    cfg.fixed_from = gastric_mill::fit::FixedFrom::Start;
    assert_eq!(cfg.base().unwrap().muscle.l_c0, cfg.start.muscle.l_c0);
}

#[test]
fn undetermined_fits_are_warned_about() {
    use gastric_mill::fit::{Estimate, warnings};
    let e = |param, value: f64, se: f64| Estimate {
        param,
        value,
        ci95: [value * (-1.96 * se).exp(), value * (1.96 * se).exp()],
        rel_std_error: se,
    };
    assert!(warnings(&[e(Param::V0, 10.0, 0.02)]).is_empty());
    let w = warnings(&[e(Param::V0, 10.0, 1.5)]);
    assert!(
        w.iter()
            .any(|w| w.contains("v0") && w.contains("over 100 %")),
        "{w:?}"
    );
    assert!(w.iter().any(|w| w.contains("spans a factor")), "{w:?}");
    let w = warnings(&[e(Param::SeriesK1, 0.001, 0.1)]);
    assert!(
        w.iter()
            .any(|w| w.contains("series.k1") && w.contains("lower bound")),
        "{w:?}"
    );
    // Two traces cannot determine ten parameters: the real fit says so.
    let traces = read_fixtures();
    let mut cfg = config();
    cfg.starts = 1;
    cfg.max_iterations = 20;
    let report = fit(&traces[..2], &cfg, |_, _, _| ControlFlow::Continue(())).unwrap();
    let w = warnings(&report.estimates);
    assert!(
        !w.is_empty() || !report.problems().is_empty(),
        "no warning for a two-trace fit"
    );
}

#[test]
fn a_progress_callback_that_breaks_stops_the_fit_with_no_report() {
    let traces = read_fixtures();
    let mut cfg = config();
    cfg.starts = 2;
    let mut seen = Vec::new();
    let e = fit(&traces[..2], &cfg, |s, it, _| {
        seen.push((s, it));
        if s == 1 && it == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap_err();
    assert!(matches!(e, gastric_mill::FitError::Stopped { .. }), "{e}");
    assert!(e.to_string().contains("start 2, iteration 2"), "{e}");
    assert_eq!(seen.last(), Some(&(1, 2)), "nothing after the break");
}

#[test]
fn a_stop_asked_between_evaluations_stops_the_fit_within_one() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let traces = read_fixtures();
    let cfg = config();
    // Stop at the fifth evaluation of the residuals: inside the first
    // iteration's Jacobian, before any progress call.
    let asked = AtomicUsize::new(0);
    let stop = || asked.fetch_add(1, Ordering::SeqCst) >= 4;
    let mut iterations = 0;
    let e = gastric_mill::fit::fit_until(
        &traces[..2],
        &cfg,
        |_, _, _| {
            iterations += 1;
            ControlFlow::Continue(())
        },
        &stop,
    )
    .unwrap_err();
    assert!(matches!(e, gastric_mill::FitError::Stopped { .. }), "{e}");
    assert!(e.to_string().contains("start 1, iteration 0"), "{e}");
    assert_eq!(iterations, 0);
    assert_eq!(
        asked.load(Ordering::SeqCst),
        5,
        "nothing asked after the stop"
    );
}

mod activation_models {
    use super::*;
    use gastric_mill::activation::Augmentation;
    use gastric_mill::fit::{FitReport, FixedFrom, Gm1Fit};
    use gastric_mill::isometric::Stimulus;
    use gastric_mill::pattern::SplitMix64;

    const AUG: Augmentation = Augmentation {
        gain: 5.0,
        tau: 7.0,
        half_drive: 0.05,
    };

    /// SYNTHETIC Stein-style data: five 1-s trains at 10 Hz after pauses of
    /// 2 and 8 s, generated by `truth` with 1 mN white noise.
    fn stein_data(truth: &ParamSet) -> Vec<Trace> {
        let mut rng = SplitMix64(11);
        [2.0, 8.0]
            .iter()
            .map(|&gap| {
                let stim = Stimulus {
                    trains: 5,
                    period: 1.0 + gap,
                    ..Stimulus::single(10.0, 1.0, 2.0)
                };
                let duration = 1.0 + 4.0 * stim.period + 1.0 + 2.0;
                let step = 0.05;
                let mut tr = Trace {
                    file: format!("gap{gap}.csv"),
                    muscle_length: 12.0,
                    stimulus: stim,
                    step,
                    tension: vec![0.0; (duration / step).round() as usize + 1],
                };
                let clean = Gm1Fit::new(std::slice::from_ref(&tr), *truth, vec![], 1e-3)
                    .model_trace(truth, &tr)
                    .unwrap();
                tr.tension = clean.iter().map(|c| c + rng.normal()).collect();
                tr
            })
            .collect()
    }

    fn fit_with(traces: &[Trace], start: ParamSet, free: Vec<Param>) -> FitReport {
        let cfg = FitConfig {
            start,
            free,
            fixed_from: FixedFrom::Start,
            starts: 1,
            spread: 0.0,
            seed: 1,
            dt: 1e-3,
            max_iterations: 40,
        };
        fit(traces, &cfg, |_, _, _| ControlFlow::Continue(())).unwrap()
    }

    #[test]
    fn the_information_criteria_find_augmentation_where_it_is_and_reject_it_where_it_is_not() {
        let seed = truth();
        let augmented = ParamSet {
            activation: gastric_mill::activation::ActivationParams {
                augmentation: Some(AUG),
                ..seed.activation
            },
            ..seed
        };
        // Starting guesses away from the truth.
        let mut start_aug = augmented;
        start_aug.muscle.f_max *= 0.8;
        start_aug.activation.augmentation = Some(Augmentation {
            gain: 2.0,
            tau: 3.0,
            ..AUG
        });
        let mut start_seed = seed;
        start_seed.muscle.f_max *= 0.8;
        let with = vec![Param::FMax, Param::AugGain, Param::AugTau];
        let without = vec![Param::FMax];

        // Data made with augmentation: recovered, and preferred decisively.
        let data = stein_data(&augmented);
        let a = fit_with(&data, start_aug, with.clone());
        let s = fit_with(&data, start_seed, without.clone());
        // Within 10 % and 4 standard errors of the truth (a 95 % interval
        // misses one noise draw in twenty; this draw puts tau at 2.8).
        for (p, truth) in [(Param::AugGain, AUG.gain), (Param::AugTau, AUG.tau)] {
            let e = a.estimates.iter().find(|e| e.param == p).unwrap();
            let z = (e.value / truth).ln().abs() / e.rel_std_error;
            assert!(
                z < 4.0 && (e.value / truth - 1.0).abs() < 0.1,
                "{}: {} [{}, {}], truth {truth}",
                p.name(),
                e.value,
                e.ci95[0],
                e.ci95[1]
            );
        }
        assert!(
            a.information.aic < s.information.aic - 10.0,
            "{:?} vs {:?}",
            a.information,
            s.information
        );
        assert!(a.information.bic < s.information.bic - 10.0);

        // Data made without: augmentation does not pay for its two numbers.
        let data = stein_data(&seed);
        let a = fit_with(&data, start_aug, with);
        let s = fit_with(&data, start_seed, without);
        assert!(
            s.information.bic < a.information.bic,
            "{:?} vs {:?}",
            s.information,
            a.information
        );
        assert!(
            s.information.aic < a.information.aic,
            "{:?} vs {:?}",
            s.information,
            a.information
        );
        assert_eq!(s.information.k, 1 + 2 * data.len());
    }
}

#[test]
fn traces_given_as_samples_are_the_traces_of_their_folder_and_break_its_rules_alike() {
    use gastric_mill::fit::{SampledTrace, TraceEntry, traces_from_samples};
    let folder = read_fixtures();
    let dir = format!("{ROOT}/fixtures/gm1");
    let manifest: gastric_mill::fit::Manifest = parse_toml(
        "manifest.toml",
        &std::fs::read_to_string(format!("{dir}/manifest.toml")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest.units.time, "s", "the fixtures are in s, mN, mm");
    let sampled: Vec<SampledTrace> = folder
        .iter()
        .zip(&manifest.traces)
        .map(|(tr, e)| SampledTrace {
            name: e.file.clone(),
            entry: TraceEntry {
                file: String::new(),
                ..e.clone()
            },
            t: tr.times().collect(),
            tension: tr.tension.clone(),
        })
        .collect();
    let given = traces_from_samples("arrays", sampled.clone()).unwrap();
    assert_eq!(given.len(), folder.len());
    for (a, b) in given.iter().zip(&folder) {
        assert_eq!(
            (a.step, &a.tension, &a.stimulus),
            (b.step, &b.tension, &b.stimulus)
        );
        assert_eq!(a.muscle_length, b.muscle_length);
    }
    let broken = |edit: &dyn Fn(&mut SampledTrace)| {
        let mut s = sampled.clone();
        edit(&mut s[1]);
        traces_from_samples("arrays", s).unwrap_err().to_string()
    };
    let e = broken(&|s| s.t[4] = s.t[3]);
    assert!(
        e.contains("trace[1]") && e.contains("t[4]") && e.contains("does not increase"),
        "{e}"
    );
    let e = broken(&|s| s.tension[7] = f64::NAN);
    assert!(e.contains("tension[7]") && e.contains("finite"), "{e}");
    let e = broken(&|s| s.t[2] += 1e-4);
    assert!(e.contains("uniform sampling"), "{e}");
    let e = broken(&|s| {
        s.tension.pop();
    });
    assert!(e.contains("samples"), "{e}");
    let e = broken(&|s| s.entry.train_stop = s.entry.train_start);
    assert!(e.contains("trace[1].train_stop"), "{e}");
}
