//! ABC-SMC against targets whose compatible sets are known in closed form.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use inference::abc::{AbcSettings, AbcState, abc};
use inference::stats::mean_and_covariance;
use inference::{InferError, Prior, Scale};
use std::ops::ControlFlow;

fn settings(particles: usize, seed: u64) -> AbcSettings {
    AbcSettings {
        particles,
        seed,
        keep_fraction: 0.5,
        max_moves: 20,
        max_simulations: 1_000_000,
    }
}

fn priors() -> Vec<Prior> {
    vec![
        Prior::new("a", 0.0, 1.0, Scale::Linear).unwrap(),
        Prior::new("b", 0.0, 2.0, Scale::Linear).unwrap(),
    ]
}

/// Within 0.1 of a = 0.3 and 0.3 of b = 1.2: the compatible set is the box
/// [0.2, 0.4] x [0.9, 1.5], 6 % of the prior's; NaN (a failed run) where
/// a > 0.9, never compatible.
fn box_distance(t: &[f64]) -> f64 {
    if t[0] > 0.9 {
        f64::NAN
    } else {
        ((t[0] - 0.3) / 0.1).abs().max(((t[1] - 1.2) / 0.3).abs())
    }
}

fn run(
    st: &AbcSettings,
    resume: Option<AbcState>,
    stop_at: Option<usize>,
    distance: fn(&[f64]) -> f64,
) -> Result<AbcState, InferError> {
    let mut d = |b: &[Vec<f64>]| b.iter().map(|t| distance(t)).collect();
    let mut cp = |s: &AbcState| {
        if Some(s.stage) == stop_at {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    abc(&priors(), st, resume, &mut d, &mut cp)
}

#[test]
fn abc_ends_uniform_on_the_compatible_set_and_estimates_its_share() {
    let st = run(&settings(400, 3), None, None, box_distance).unwrap();
    assert!(st.done());
    assert!(st.distance.iter().all(|d| *d <= 1.0), "{:?}", st.distance);
    let samples = st.samples();
    let (mean, cov) = mean_and_covariance(&samples);
    // Uniform on the box: means at its centre, sds width / sqrt(12).
    let sd = [0.2 / 12f64.sqrt(), 0.6 / 12f64.sqrt()];
    for (k, (centre, sd)) in [0.3, 1.2].iter().zip(sd).enumerate() {
        assert!(
            (mean[k] - centre).abs() < 0.2 * sd,
            "mean {k}: {} against {centre}",
            mean[k]
        );
        let s = cov[(k, k)].sqrt();
        assert!((s / sd - 1.0).abs() < 0.15, "sd {k}: {s} against {sd}");
    }
    assert!(cov[(0, 1)].abs() / (cov[(0, 0)] * cov[(1, 1)]).sqrt() < 0.15);
    // The share of the prior within the tolerances: 6 %.
    let share = st.log_compatible.exp();
    assert!((share / 0.06 - 1.0).abs() < 0.3, "share {share}");
    // The failures (a > 0.9: 10 % of the prior population) were counted.
    assert!(st.failed >= 20, "{}", st.failed);
    // Tolerances decrease to 1.
    let eps: Vec<f64> = st.stages.iter().map(|s| s.epsilon).collect();
    assert!(eps.windows(2).all(|w| w[1] < w[0]), "{eps:?}");
    assert_eq!(eps.last(), Some(&1.0));
}

#[test]
fn a_stopped_abc_resumed_from_its_checkpoint_ends_where_an_unbroken_one_does() {
    let s = settings(100, 11);
    let whole = run(&s, None, None, box_distance).unwrap();
    let mut saved = None;
    let mut d = |b: &[Vec<f64>]| b.iter().map(|t| box_distance(t)).collect();
    let r = abc(&priors(), &s, None, &mut d, &mut |st| {
        if st.stage == 2 {
            saved = Some(serde_json::to_string(st).unwrap());
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert!(matches!(r, Err(InferError::Stopped { stage: 2 })), "{r:?}");
    // Through JSON, with the prior population's failed (infinite) distances.
    let back: AbcState = serde_json::from_str(&saved.unwrap()).unwrap();
    let resumed = run(&s, Some(back), None, box_distance).unwrap();
    assert_eq!(resumed, whole);
    let stage0 = {
        let mut saved = None;
        let _ = run(&s, None, Some(0), box_distance);
        let mut d = |b: &[Vec<f64>]| b.iter().map(|t| box_distance(t)).collect();
        let _ = abc(&priors(), &s, None, &mut d, &mut |st| {
            saved = Some(serde_json::to_string(st).unwrap());
            ControlFlow::Break(())
        });
        saved.unwrap()
    };
    assert!(stage0.contains("null"), "failed runs are written as null");
    let back: AbcState = serde_json::from_str(&stage0).unwrap();
    assert_eq!(run(&s, Some(back), None, box_distance).unwrap(), whole);
    // Other settings are refused; a larger budget is not.
    let mut other = s.clone();
    other.keep_fraction = 0.3;
    let back: AbcState = serde_json::from_str(&stage0).unwrap();
    assert!(matches!(
        run(&other, Some(back), None, box_distance),
        Err(InferError::Resume { .. })
    ));
}

#[test]
fn an_incompatible_target_spends_its_budget_and_says_how_far_it_got() {
    // Never nearer than 2 tolerances.
    let far = |t: &[f64]| 2.0 + t[0] + t[1];
    let mut s = settings(50, 1);
    s.max_simulations = 3_000;
    let e = run(&s, None, None, far).unwrap_err();
    match &e {
        InferError::Budget { reached, .. } => {
            assert!(reached.starts_with("tolerance "), "{reached}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("of 1"), "{e}");
    // Nothing compatible at all: every run fails.
    let e = run(&settings(20, 1), None, None, |_| f64::NAN).unwrap_err();
    assert!(
        matches!(e, InferError::Degenerate { failed: 20, .. }),
        "{e:?}"
    );
}

#[test]
fn bad_abc_settings_are_refused_by_name() {
    for (f, key) in [
        (
            Box::new(|s: &mut AbcSettings| s.keep_fraction = 1.0) as Box<dyn Fn(&mut AbcSettings)>,
            "keep_fraction",
        ),
        (Box::new(|s| s.keep_fraction = 0.0), "keep_fraction"),
        (Box::new(|s| s.particles = 5), "particles"),
        (Box::new(|s| s.max_moves = 0), "max_moves"),
        (Box::new(|s| s.max_simulations = 10), "max_simulations"),
    ] {
        let mut s = settings(100, 1);
        f(&mut s);
        let e = run(&s, None, None, box_distance).unwrap_err();
        assert!(
            matches!(&e, InferError::Settings { key: k, .. } if k == key),
            "{key}: {e:?}"
        );
    }
}
