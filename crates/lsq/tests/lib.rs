//! The solver on problems with known minima.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use lsq::{LevenbergMarquardt, LsqError, Problem, diagnose};
use proptest::prelude::*;
use std::convert::Infallible;
use std::ops::ControlFlow;

/// Rosenbrock as least squares: r = (10 (y - x^2), 1 - x); minimum at (1, 1).
struct Rosenbrock;

impl Problem for Rosenbrock {
    type Error = Infallible;
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        2
    }
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), Infallible> {
        r[0] = 10.0 * (p[1] - p[0] * p[0]);
        r[1] = 1.0 - p[0];
        Ok(())
    }
}

/// Exponential decay y = a exp(-b t) + noise, fitted for (a, b).
struct Decay {
    t: Vec<f64>,
    y: Vec<f64>,
}

impl Problem for Decay {
    type Error = Infallible;
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        self.t.len()
    }
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), Infallible> {
        for (i, (t, y)) in self.t.iter().zip(&self.y).enumerate() {
            r[i] = p[0] * (-p[1] * t).exp() - y;
        }
        Ok(())
    }
}

#[test]
fn finds_the_rosenbrock_minimum() {
    let sol = LevenbergMarquardt::default()
        .minimize(&Rosenbrock, &[-1.2, 1.0], |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    assert!(
        (sol.params[0] - 1.0).abs() < 1e-8 && (sol.params[1] - 1.0).abs() < 1e-8,
        "{:?}",
        sol.params
    );
}

#[test]
fn linear_model_standard_errors_match_the_closed_form() {
    // y = a + b t with known noise: the covariance of ordinary least squares.
    let t: Vec<f64> = (0..50).map(|i| i as f64 / 10.0).collect();
    let y: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(i, t)| 2.0 + 0.5 * t + if i % 2 == 0 { 0.1 } else { -0.1 })
        .collect();
    struct Line<'a>(&'a [f64], &'a [f64]);
    impl Problem for Line<'_> {
        type Error = Infallible;
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.0.len()
        }
        fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), Infallible> {
            for ((ri, t), y) in r.iter_mut().zip(self.0).zip(self.1) {
                *ri = p[0] + p[1] * t - y;
            }
            Ok(())
        }
    }
    let sol = LevenbergMarquardt::default()
        .minimize(&Line(&t, &y), &[0.0, 0.0], |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    let d = diagnose(&sol, 0);
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let sxx: f64 = t.iter().map(|v| (v - tm).powi(2)).sum();
    let se_b = (d.sigma2 / sxx).sqrt();
    let se_a = (d.sigma2 * (1.0 / n + tm * tm / sxx)).sqrt();
    assert!(
        (d.std_errors[1] - se_b).abs() < 1e-6 * se_b,
        "{} vs {se_b}",
        d.std_errors[1]
    );
    assert!((d.std_errors[0] - se_a).abs() < 1e-6 * se_a);
    assert!(d.correlation[(0, 1)] < 0.0);
}

#[test]
fn a_redundant_parameter_shows_as_a_zero_singular_value() {
    // y = (a b) t: only the product is identified.
    struct Product(Vec<f64>);
    impl Problem for Product {
        type Error = Infallible;
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.0.len()
        }
        fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), Infallible> {
            for (i, t) in self.0.iter().enumerate() {
                r[i] = p[0] * p[1] * t - 6.0 * t;
            }
            Ok(())
        }
    }
    let sol = LevenbergMarquardt::default()
        .minimize(
            &Product((1..20).map(f64::from).collect()),
            &[1.0, 1.0],
            |_| std::ops::ControlFlow::Continue(()),
        )
        .unwrap();
    assert!((sol.params[0] * sol.params[1] - 6.0).abs() < 1e-8);
    let d = diagnose(&sol, 0);
    assert!(
        d.singular_values[1] < 1e-6 * d.singular_values[0],
        "{:?}",
        d.singular_values
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn recovers_noise_free_decay_parameters(a in 0.5..5.0f64, b in 0.2..3.0f64) {
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let y = t.iter().map(|t| a * (-b * t).exp()).collect();
        let sol = LevenbergMarquardt::default().minimize(&Decay { t, y }, &[1.0, 1.0], |_| std::ops::ControlFlow::Continue(())).unwrap();
        prop_assert!((sol.params[0] - a).abs() < 1e-6 * a && (sol.params[1] - b).abs() < 1e-6 * b, "{:?} vs {} {}", sol.params, a, b);
    }
}

/// A problem whose model fails where `p[0] > 1` and that can be told to stop.
struct Fragile {
    stop_after: std::cell::Cell<usize>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the model fails at p = {0}")]
struct ModelFails(f64);

impl Problem for Fragile {
    type Error = ModelFails;
    fn n_params(&self) -> usize {
        1
    }
    fn n_residuals(&self) -> usize {
        2
    }
    fn stop_requested(&self) -> bool {
        let left = self.stop_after.get();
        self.stop_after.set(left.saturating_sub(1));
        left == 0
    }
    fn residuals(&self, p: &[f64], r: &mut [f64]) -> Result<(), ModelFails> {
        if p[0] > 1.0 {
            return Err(ModelFails(p[0]));
        }
        r[0] = p[0] - 0.5;
        r[1] = 2.0 * (p[0] - 0.5);
        Ok(())
    }
}

#[test]
fn the_problems_own_error_and_a_stop_come_back_typed() {
    let lm = LevenbergMarquardt::default();
    let fragile = |n| Fragile {
        stop_after: std::cell::Cell::new(n),
    };
    // Failing at the start: the problem's error, as its own type.
    match lm.minimize(&fragile(usize::MAX), &[2.0], |_| ControlFlow::Continue(())) {
        Err(LsqError::Evaluation {
            iteration: 0,
            source,
        }) => assert_eq!(source, ModelFails(2.0)),
        other => panic!("{other:?}"),
    }
    // A stop asked by the problem after three evaluations is a typed stop.
    match lm.minimize(&fragile(3), &[0.0], |_| ControlFlow::Continue(())) {
        Err(LsqError::Stopped { .. }) => {}
        other => panic!("{other:?}"),
    }
    // Never stopped, from a point where it works: the minimum.
    let sol = lm
        .minimize(&fragile(usize::MAX), &[0.0], |_| ControlFlow::Continue(()))
        .unwrap();
    assert!((sol.params[0] - 0.5).abs() < 1e-8, "{:?}", sol.params);
}
