//! Correlations of the estimates: always in [-1, 1], NaN where the data do
//! not determine a parameter (a two-trace fit once printed +2.69).

#![allow(clippy::unwrap_used, missing_docs)]

use lsq::{Solution, Stop, diagnose};
use nalgebra::DMatrix;
use proptest::prelude::*;

fn solution(jacobian: DMatrix<f64>) -> Solution {
    let m = jacobian.nrows();
    Solution {
        params: vec![0.0; jacobian.ncols()],
        residuals: vec![0.1; m],
        jacobian,
        cost: 0.005 * m as f64,
        iterations: 0,
        evaluations: 0,
        stop: Stop::Gradient,
    }
}

#[test]
fn a_well_posed_problem_has_the_closed_form_correlation() {
    // y = a + b x at x = 0, 1, 2, 3: corr(a, b) = -sum(x) / sqrt(n sum(x^2)).
    let j = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0]);
    let d = diagnose(&solution(j), 0);
    let expected = -6.0 / (4.0f64 * 14.0).sqrt();
    assert!(
        (d.correlation[(0, 1)] - expected).abs() < 1e-12,
        "{}",
        d.correlation
    );
    assert!((d.correlation[(0, 0)] - 1.0).abs() < 1e-12);
}

#[test]
fn nearly_equal_columns_give_nan_not_correlations_beyond_one() {
    // The third column is the first to 1e-12: that direction is undetermined.
    let j = DMatrix::from_fn(6, 3, |i, k| {
        let x = i as f64;
        match k {
            0 => 1.0 + x,
            1 => x * x,
            _ => 1.0 + x + 1e-12 * x.sin(),
        }
    });
    let d = diagnose(&solution(j), 0);
    assert!(
        d.correlation[(0, 2)].is_nan() && d.correlation[(2, 2)].is_nan(),
        "{}",
        d.correlation
    );
    // More parameters than residuals: nothing can be estimated.
    let d = diagnose(&solution(DMatrix::from_row_slice(1, 2, &[1.0, 2.0])), 0);
    assert!(d.correlation.iter().all(|c| c.is_nan()));
}

proptest! {
    #[test]
    fn every_correlation_is_within_one_or_not_estimated(
        cells in proptest::collection::vec(-1e3f64..1e3, 24),
        scale in proptest::collection::vec(-12i32..12, 4),
        tie in 0.0f64..1e-9,
    ) {
        let mut j = DMatrix::from_vec(6, 4, cells);
        // Columns of wildly different scales, and one nearly tied to another.
        for (k, e) in scale.iter().enumerate() {
            j.column_mut(k).scale_mut(10f64.powi(*e));
        }
        let c0 = j.column(0).clone_owned();
        j.set_column(3, &(c0 * 10f64.powi(scale[3]) + j.column(3) * tie));
        let d = diagnose(&solution(j), 0);
        for c in d.correlation.iter() {
            prop_assert!(c.is_nan() || c.abs() <= 1.0, "{}", d.correlation);
        }
    }
}
