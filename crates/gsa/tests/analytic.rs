//! Every estimator against closed-form indices, as SALib tests its own: the
//! Ishigami function (a = 7, b = 0.1) and the Sobol G-function for Sobol
//! indices (each analytic value inside the estimator's own 95 % interval),
//! linear functions for Morris (exact elementary effects) and for PRCC
//! (partial correlations known in closed form), p-values uniform under the
//! null, and Wilson intervals against published values.

#![allow(clippy::unwrap_used, clippy::needless_range_loop, missing_docs)]

use gsa::{
    MorrisDesign, SaltelliDesign, latin_hypercube, morris_effects, prcc, prcc_bootstrap,
    sobol_indices, sobol_indices_complete, wilson,
};
use std::f64::consts::PI;

/// Ishigami on [-pi, pi]^3 from the unit cube.
fn ishigami(u: &[f64]) -> f64 {
    let x: Vec<f64> = u.iter().map(|v| -PI + 2.0 * PI * v).collect();
    let (a, b) = (7.0, 0.1);
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Closed-form first-order and total indices of Ishigami (a = 7, b = 0.1).
fn ishigami_indices() -> ([f64; 3], [f64; 3]) {
    let (a, b): (f64, f64) = (7.0, 0.1);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    // V_13 = b^2 pi^8 (1/18 - 1/50) = 8 b^2 pi^8 / 225 (Saltelli et al. 2008, sec. 4.9).
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn g_function(a: &[f64]) -> impl Fn(&[f64]) -> f64 + '_ {
    move |u: &[f64]| {
        u.iter()
            .zip(a)
            .map(|(x, ai)| ((4.0 * x - 2.0).abs() + ai) / (1.0 + ai))
            .product()
    }
}

fn g_indices(a: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let vi: Vec<f64> = a
        .iter()
        .map(|ai| 1.0 / (3.0 * (1.0 + ai).powi(2)))
        .collect();
    let v = vi.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
    let first = vi.iter().map(|x| x / v).collect();
    let total = (0..a.len())
        .map(|i| {
            vi[i]
                * (0..a.len())
                    .filter(|&j| j != i)
                    .map(|j| 1.0 + vi[j])
                    .product::<f64>()
                / v
        })
        .collect();
    (first, total)
}

fn run_saltelli(n: usize, d: usize, f: impl Fn(&[f64]) -> f64) -> gsa::SobolIndices {
    let design = SaltelliDesign::new(n, d, 11).unwrap();
    let y: Vec<f64> = (0..design.len()).map(|k| f(&design.point(k))).collect();
    sobol_indices(&design, &y, 1000, 5).unwrap()
}

fn assert_inside(what: &str, analytic: f64, est: f64, ci: [f64; 2]) {
    assert!(
        ci[0] <= analytic && analytic <= ci[1],
        "{what}: analytic {analytic:.4} outside the interval [{:.4}, {:.4}] (estimate {est:.4})",
        ci[0],
        ci[1]
    );
    assert!(
        ci[1] - ci[0] < 0.1,
        "{what}: interval {ci:?} too wide to test anything"
    );
}

#[test]
fn the_closed_form_ishigami_values_are_the_published_ones() {
    let (s, st) = ishigami_indices();
    // Saltelli et al. 2008 (Global Sensitivity Analysis: The Primer), table 4.2.
    for (got, want) in s.iter().zip([0.3139, 0.4424, 0.0]) {
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
    }
    for (got, want) in st.iter().zip([0.5576, 0.4424, 0.2437]) {
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
    }
}

#[test]
fn sobol_indices_of_ishigami_hold_the_analytic_values_in_their_intervals() {
    let (s, st) = ishigami_indices();
    let r = run_saltelli(8192, 3, ishigami);
    for j in 0..3 {
        assert_inside(&format!("S{}", j + 1), s[j], r.first[j], r.first_ci[j]);
        assert_inside(&format!("ST{}", j + 1), st[j], r.total[j], r.total_ci[j]);
    }
}

#[test]
fn sobol_indices_of_the_g_function_hold_the_analytic_values_in_their_intervals() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
    let (s, st) = g_indices(&a);
    let r = run_saltelli(8192, a.len(), g_function(&a));
    for j in 0..a.len() {
        assert_inside(&format!("S{}", j + 1), s[j], r.first[j], r.first_ci[j]);
        assert_inside(&format!("ST{}", j + 1), st[j], r.total[j], r.total_ci[j]);
    }
}

#[test]
fn a_wrong_estimator_would_be_caught() {
    // The test above can fail: the same outputs, shuffled across the design,
    // give indices whose intervals miss the analytic values.
    let (s, _) = ishigami_indices();
    let design = SaltelliDesign::new(4096, 3, 11).unwrap();
    let mut y: Vec<f64> = (0..design.len())
        .map(|k| ishigami(&design.point(k)))
        .collect();
    y.rotate_left(1);
    let r = sobol_indices(&design, &y, 300, 5).unwrap();
    let misses = (0..3)
        .filter(|&j| !(r.first_ci[j][0] <= s[j] && s[j] <= r.first_ci[j][1]))
        .count();
    assert!(misses >= 2, "{r:?}");
}

#[test]
fn morris_gives_the_exact_effects_of_a_linear_function_and_ranks_the_g_function() {
    let c = [3.0, -1.0, 0.5, 0.0];
    let design = MorrisDesign::new(20, 4, 4, 3).unwrap();
    let y: Vec<f64> = (0..design.len())
        .map(|k| design.point(k).iter().zip(&c).map(|(x, c)| x * c).sum())
        .collect();
    let m = morris_effects(&design, &y, 200, 1).unwrap();
    for j in 0..4 {
        assert!((m.mu[j] - c[j]).abs() < 1e-12, "mu {:?}", m.mu);
        assert!((m.mu_star[j] - c[j].abs()).abs() < 1e-12);
        assert!(m.sigma[j] < 1e-12);
    }
    // Every point stays on the grid inside the cube.
    for k in 0..design.len() {
        assert!(design.point(k).iter().all(|x| (0.0..=1.0).contains(x)));
    }
    // The G-function: the smaller a_i, the more important (Saltelli et al. 2008).
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0];
    let g = g_function(&a);
    let design = MorrisDesign::new(60, a.len(), 4, 9).unwrap();
    let y: Vec<f64> = (0..design.len()).map(|k| g(&design.point(k))).collect();
    let m = morris_effects(&design, &y, 200, 1).unwrap();
    for j in 0..3 {
        assert!(m.mu_star[j] > m.mu_star[j + 1], "mu* {:?}", m.mu_star);
        assert!(m.mu_star_ci[j][0] <= m.mu_star[j] && m.mu_star[j] <= m.mu_star_ci[j][1]);
    }
    // a = 99: negligible against the most important input.
    assert!(
        m.mu_star[4] < 0.05 * m.mu_star[0] && m.mu_star[5] < 0.05 * m.mu_star[0],
        "mu* {:?}",
        m.mu_star
    );
}

#[test]
fn prcc_matches_the_closed_form_partial_correlation_and_its_p_values_are_uniform_under_the_null() {
    // y = x1 + 2 x2 + 0 x3 on a Latin hypercube: every rank is a monotone
    // function, and with no noise the PRCC of x1, x2 approaches 1.
    let x = latin_hypercube(500, 3, 4);
    let y: Vec<f64> = x.iter().map(|r| r[0] + 2.0 * r[1]).collect();
    let p = prcc(&x, &y).unwrap();
    assert!(p.r[0] > 0.9 && p.r[1] > 0.95, "{p:?}");
    assert!(
        p.r[2].abs() < 0.15 && p.p[0] < 1e-10 && p.p[1] < 1e-10,
        "{p:?}"
    );
    // With noise of known size: y = x1 + e, x1 ~ U(0,1) (var 1/12), e
    // uniform with var s^2: the partial (= plain) correlation is
    // sqrt((1/12) / (1/12 + s^2)); for ranks of a bivariate near-normal
    // pair, Spearman's rho = (6/pi) asin(r/2).
    let n = 4000;
    let x = latin_hypercube(n, 2, 8);
    let noise = latin_hypercube(n, 1, 99);
    let s2: f64 = 1.0 / 12.0; // e uniform on [-0.5, 0.5): var 1/12
    let y: Vec<f64> = x
        .iter()
        .zip(&noise)
        .map(|(r, e)| r[0] + (e[0] - 0.5))
        .collect();
    let p = prcc(&x, &y).unwrap();
    let r = ((1.0 / 12.0) / (1.0 / 12.0 + s2)).sqrt();
    let rho = 6.0 / PI * (r / 2.0).asin();
    assert!((p.r[0] - rho).abs() < 0.03, "prcc {} vs {rho}", p.r[0]);
    // Under the null the p-values are uniform: about 5 % below 0.05.
    let mut below = 0;
    let trials: usize = 400;
    for t in 0..trials {
        let x = latin_hypercube(60, 3, 1000 + t as u64);
        let y: Vec<f64> = latin_hypercube(60, 1, 5000 + t as u64)
            .into_iter()
            .map(|v| v[0])
            .collect();
        let p = prcc(&x, &y).unwrap();
        below += p.p.iter().filter(|v| **v < 0.05).count();
    }
    let frac = below as f64 / (3 * trials) as f64;
    let [lo, hi] = wilson(below, 3 * trials, 3.0);
    assert!(
        lo <= 0.05 && 0.05 <= hi,
        "{frac} of null p-values below 0.05"
    );
}

#[test]
fn prcc_bootstrap_intervals_cover_the_closed_form_value_and_are_intervals() {
    // y = x1 + e with x1, e ~ U(0, 1) independent, x2 independent of both:
    // the population Spearman correlation of x1 and y is exactly 7/10
    // (12 E[x1 F_y(y)] - 3 with F_y triangular: 12 * 37/120 - 3), and
    // partialling out the independent x2 leaves it; that of x2 is 0.
    let n = 3000;
    let x = latin_hypercube(n, 2, 21);
    let e = latin_hypercube(n, 1, 22);
    let y: Vec<f64> = x.iter().zip(&e).map(|(r, e)| r[0] + e[0]).collect();
    let p = prcc_bootstrap(&x, &y, 300, 7).unwrap();
    assert_eq!(p.ci.len(), 2);
    for (j, exact) in [(0, 0.7), (1, 0.0)] {
        let [lo, hi] = p.ci[j];
        assert!(
            lo <= exact && exact <= hi,
            "PRCC of x{} = {} [{lo}, {hi}] misses {exact}",
            j + 1,
            p.r[j]
        );
        // An interval, not a copy of the value: about 2 * 1.96 / sqrt(n) wide.
        assert!(lo < p.r[j] && p.r[j] < hi, "{:?}", p.ci[j]);
        assert!(hi - lo > 0.02 && hi - lo < 0.12, "width {}", hi - lo);
    }
    // Without resamples there is no interval.
    assert!(prcc(&x, &y).unwrap().ci.is_empty());
}

#[test]
fn sobol_indices_over_complete_rows_leave_out_rows_without_a_value() {
    let d = SaltelliDesign::new(8192, 3, 11).unwrap();
    let y: Vec<f64> = (0..d.len()).map(|k| ishigami(&d.point(k))).collect();
    let all = sobol_indices(&d, &y, 0, 1).unwrap();
    // No value missing: the same estimate.
    let (same, used) = sobol_indices_complete(&d, &y, 0, 1).unwrap();
    assert_eq!(
        (same.first, same.total, used),
        (all.first.clone(), all.total.clone(), 8192)
    );
    // A missing point removes its whole base row, and only it.
    let mut holed = y.clone();
    for row in [3, 500, 900] {
        holed[row * 5 + 2] = f64::NAN;
    }
    let (part, used) = sobol_indices_complete(&d, &holed, 300, 1).unwrap();
    assert_eq!(used, 8189);
    let (a, t) = ishigami_indices();
    for j in 0..3 {
        assert_inside("S1", a[j], part.first[j], part.first_ci[j]);
        assert_inside("ST", t[j], part.total[j], part.total_ci[j]);
    }
    // The plain estimator refuses a missing value.
    assert!(sobol_indices(&d, &holed, 0, 1).is_err());
}

#[test]
fn wilson_intervals_are_the_published_ones() {
    // Newcombe 1998, table I: 81/263 -> 0.2553-0.3662; 15/148 -> 0.0624-0.1605; 0/20 -> 0-0.1611.
    for (k, n, lo, hi) in [
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
    ] {
        let [a, b] = wilson(k, n, 1.959_964);
        assert!(
            (a - lo).abs() < 5e-4 && (b - hi).abs() < 5e-4,
            "{k}/{n}: {a} {b}"
        );
    }
}

#[test]
fn designs_are_reproducible_and_refuse_bad_sizes() {
    let a = SaltelliDesign::new(64, 5, 3).unwrap();
    let b = SaltelliDesign::new(64, 5, 3).unwrap();
    assert_eq!(a.point(77), b.point(77));
    assert_eq!(a.len(), 64 * 7);
    // AB_j is A with column j from B.
    let (pa, pb, pab) = (a.point(7 * 3), a.point(7 * 3 + 1), a.point(7 * 3 + 2 + 2));
    for j in 0..5 {
        assert_eq!(pab[j], if j == 2 { pb[j] } else { pa[j] });
    }
    assert!(SaltelliDesign::new(1, 5, 0).is_err());
    assert!(SaltelliDesign::new(8, 0, 0).is_err());
    assert!(MorrisDesign::new(10, 3, 3, 0).is_err());
    let e = sobol_indices(&a, &[1.0; 3], 0, 0).unwrap_err().to_string();
    assert!(e.contains("expected 448"), "{e}");
    let mut y = vec![1.0; a.len()];
    assert!(
        sobol_indices(&a, &y, 0, 0)
            .unwrap_err()
            .to_string()
            .contains("zero variance")
    );
    y[5] = f64::NAN;
    assert!(
        sobol_indices(&a, &y, 0, 0)
            .unwrap_err()
            .to_string()
            .contains("output 5")
    );
}

#[test]
fn first_order_indices_do_not_depend_on_the_outputs_mean() {
    // Ishigami + 1000: the same indices; an uncentred estimator's intervals
    // would grow with the offset until they covered everything.
    let (s, _) = ishigami_indices();
    let r = run_saltelli(8192, 3, |u| ishigami(u) + 1000.0);
    for j in 0..3 {
        assert_inside(&format!("S{}", j + 1), s[j], r.first[j], r.first_ci[j]);
    }
}
