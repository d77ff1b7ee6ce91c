//! Tests of the Hill muscle: exact values from the seed and invariants of the maths.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod strategies;

use muscle_hill::{ForceVelocity, HillParams, MuscleError, SpringParams, force_length};
use proptest::prelude::*;
use strategies::{gm1_like, muscle_params};

#[test]
fn half_maximal_shortening_speed_gives_one_sixth_of_isometric_force() {
    let fv = ForceVelocity::seed();
    assert!((fv.seed_ratio(0.5) - 1.0 / 6.0).abs() < 1e-15);
    assert!((fv.ratio(0.5) - 1.0 / 6.0).abs() < 1e-15);
    assert!((fv.speed(1.0 / 6.0) - 0.5).abs() < 1e-14);
}

#[test]
fn eq1_end_points_and_lengthening_asymptote() {
    let fv = ForceVelocity::seed();
    assert_eq!(fv.seed_ratio(0.0), 1.0);
    assert_eq!(fv.seed_ratio(1.0), 0.0);
    assert!((fv.lengthening_asymptote() - 1.375).abs() < 1e-15);
    // Eq. (1) approaches 1.375 for very fast lengthening and never reaches it.
    let r = fv.seed_ratio(-1e9);
    assert!(r < 1.375 && r > 1.375 - 1e-8, "{r}");
}

#[test]
fn regularised_curve_is_eq1_exactly_inside_its_range() {
    let fv = ForceVelocity::seed();
    let (lo, hi) = fv.exact_speed_range();
    assert_eq!((lo, hi), (-0.5, 1.0));
    for i in 0..=1000 {
        let u = lo + (hi - lo) * i as f64 / 1000.0;
        assert_eq!(fv.ratio(u), fv.seed_ratio(u), "u = {u}");
    }
}

#[test]
fn force_length_peaks_at_one_at_rest_length() {
    assert_eq!(force_length(1.0, 1.5), 1.0);
    assert_eq!(force_length(0.0, 1.5), 0.0);
    assert_eq!(force_length(1.5, 1.5), 0.0);
    assert_eq!(force_length(-0.3, 1.5), 0.0);
    assert_eq!(force_length(2.0, 1.5), 0.0);
    // 0.5^2 * 1.0 / 0.5
    assert!((force_length(0.5, 1.5) - 0.5).abs() < 1e-15);
}

#[test]
fn series_spring_matches_eq3() {
    let s = SpringParams {
        rest_length: 2.0,
        k1: 10.0,
        k2: 4.0,
    }
    .build("series")
    .unwrap();
    assert_eq!(s.force(1.0), 0.0);
    assert_eq!(s.force(2.0), 0.0);
    assert!((s.force(2.5) - 10.0 * (1.0f64.exp() - 1.0)).abs() < 1e-12);
    assert!((s.length_at(s.force(2.7)) - 2.7).abs() < 1e-12);
}

#[test]
fn bad_parameters_are_named_in_the_error() {
    let mut p = gm1_like();
    p.series.k1 = -1.0;
    match p.build() {
        Err(MuscleError::InvalidParameter { name, value, .. }) => {
            assert_eq!(name, "series.k1");
            assert_eq!(value, -1.0);
        }
        other => panic!("expected an error, got {other:?}"),
    }
    let mut p = gm1_like();
    p.v0 = f64::NAN;
    let msg = p.build().unwrap_err().to_string();
    assert!(msg.contains("`v0`") && msg.contains("NaN"), "{msg}");
    let mut p = gm1_like();
    p.gamma = 1.0;
    assert!(p.build().is_err());
    let mut p = gm1_like();
    p.regularisation.f0_floor = 0.0;
    assert!(p.build().is_err());
}

#[test]
fn toml_with_unknown_key_is_rejected() {
    let text = r#"
        f_max = 100.0
        l_c0 = 10.0
        v0 = 20.0
        stiffness = 3.0
        series = { rest_length = 2.0, k1 = 10.0, k2 = 20.0 }
        parallel = { rest_length = 10.0, k1 = 1.0, k2 = 5.0 }
    "#;
    let e = toml::from_str::<HillParams>(text).unwrap_err().to_string();
    assert!(e.contains("stiffness"), "{e}");
}

#[test]
fn passive_equilibrium_balances_series_and_parallel_springs() {
    let m = gm1_like().build().unwrap();
    for l_m in [11.0, 12.0, 12.5, 13.0, 14.0] {
        let l_c = m.equilibrium_ce_length(l_m, 0.0).unwrap();
        let st = m.evaluate(l_m, l_c, 0.0);
        assert!(st.ce_force.abs() < 1e-6 * m.f_max(), "l_m {l_m}: {st:?}");
        assert!(st.shortening_speed.abs() < 1e-6 * m.v0());
    }
    assert!(matches!(
        m.equilibrium_ce_length(1.0, 0.0),
        Err(MuscleError::NoEquilibrium { .. })
    ));
}

proptest! {
    #[test]
    fn force_velocity_is_continuous_at_zero_and_decreasing(u in -20.0..20.0f64, du in 1e-6..1.0f64) {
        let fv = ForceVelocity::seed();
        prop_assert!((fv.ratio(1e-12) - fv.ratio(-1e-12)).abs() < 1e-10);
        prop_assert!(fv.ratio(u + du) < fv.ratio(u));
        prop_assert!(fv.seed_ratio(u + du) < fv.seed_ratio(u));
    }

    #[test]
    fn inverse_round_trips(r in -5.0..5.0f64, u in -5.0..5.0f64, alpha in 0.1..1.0f64, beta in 0.1..1.0f64, lim in 0.1..2.0f64) {
        let fv = ForceVelocity::new(alpha, beta, lim).unwrap();
        prop_assert!((fv.ratio(fv.speed(r)) - r).abs() < 1e-9 * (1.0 + r.abs()));
        prop_assert!((fv.speed(fv.ratio(u)) - u).abs() < 1e-9 * (1.0 + u.abs()));
    }

    #[test]
    fn inverse_is_finite_monotone_and_continuous(r in -1e6..1e6f64, dr in 1e-9..1.0f64) {
        let fv = ForceVelocity::seed();
        let (u0, u1) = (fv.speed(r), fv.speed(r + dr));
        prop_assert!(u0.is_finite() && u1.is_finite());
        prop_assert!(u1 < u0);
        // Lipschitz with the largest slope: continuity with a bound.
        prop_assert!(u0 - u1 <= fv.max_inverse_slope() * dr * (1.0 + 1e-9) + 1e-14 * u0.abs());
    }

    #[test]
    fn force_length_is_bounded_by_its_peak(x in -1.0..3.0f64) {
        let f = force_length(x, 1.5);
        prop_assert!((0.0..=1.0).contains(&f));
        if x <= 0.0 || x >= 1.5 { prop_assert_eq!(f, 0.0); }
    }

    #[test]
    fn isometric_force_peaks_at_f_max_times_activation(p in muscle_params(), a in 0.0..3.0f64, x in 0.0..2.0f64) {
        let m = p.build().unwrap();
        let peak = m.isometric_force(m.l_c0(), a);
        prop_assert!((peak - p.f_max * a).abs() <= 1e-12 * p.f_max * (1.0 + a));
        prop_assert!(m.isometric_force(x * m.l_c0(), a) <= peak * (1.0 + 1e-12));
    }

    #[test]
    fn springs_are_nonnegative_monotone_and_zero_below_rest(p in muscle_params(), x in 0.0..3.0f64, dx in 1e-6..0.5f64) {
        for s in [p.series.build("s").unwrap(), p.parallel.build("p").unwrap()] {
            let l = x * s.rest_length();
            prop_assert!(s.force(l) >= 0.0);
            prop_assert!(s.force(l + dx) >= s.force(l));
            if l < s.rest_length() { prop_assert_eq!(s.force(l), 0.0); }
            prop_assert!(s.stiffness(l) >= 0.0);
        }
    }

    #[test]
    fn muscle_rates_are_finite_for_any_finite_state(p in muscle_params(), lc_frac in -1.0..3.0f64, strain in -1.0..1.0f64, a in -1.0..10.0f64) {
        // CE lengths from -1 to 3 rest lengths, any activation, SE strains up to
        // 100 %: the springs overflow only at strains beyond 709 / k2 (docs/model.md).
        let m = p.build().unwrap();
        let lc = lc_frac * m.l_c0();
        let lm = lc + m.series().rest_length() * (1.0 + strain);
        let st = m.evaluate(lm, lc, a);
        prop_assert!(st.tension.is_finite() && st.tension >= 0.0);
        prop_assert!(st.shortening_speed.is_finite());
    }

    #[test]
    fn shortening_speed_falls_as_the_load_rises(p in muscle_params(), lc_frac in 0.6..1.4f64, a in 0.0..2.0f64, dl in 1e-4..1.0f64) {
        // Stretching the SE (longer l_m at fixed l_c) loads the CE and slows its shortening.
        let m = p.build().unwrap();
        let lc = lc_frac * m.l_c0();
        let lm = lc + m.series().rest_length() * 1.01;
        let v1 = m.evaluate(lm, lc, a).shortening_speed;
        let v2 = m.evaluate(lm + dl, lc, a).shortening_speed;
        prop_assert!(v2 < v1);
    }

    #[test]
    fn partials_match_finite_differences(p in muscle_params(), lc_frac in 0.3..1.6f64, strain in 0.0..0.5f64, a in 0.01..2.0f64) {
        // Exact derivatives for the linearly implicit integrators, against central
        // differences wherever the model is smooth (a kink shows as one-sided
        // differences that disagree; such points are skipped).
        let m = p.build().unwrap();
        let lc = lc_frac * m.l_c0();
        let lm = lc + m.series().rest_length() * (1.0 + strain);
        let (st, d) = m.evaluate_with_partials(lm, lc, a);
        let h = 1e-6 * m.l_c0(); // also a fine step in a (dimensionless, O(1))
        let speed = |lm: f64, lc: f64| m.evaluate(lm, lc, a).shortening_speed;
        let tension = |lm: f64| m.evaluate(lm, lc, a).tension;
        let speed_a = |x: f64| m.evaluate(lm, lc, a + x).shortening_speed;
        for (exact, f) in [
            (d.speed_dl, &(|x: f64| speed(lm + x, lc)) as &dyn Fn(f64) -> f64),
            (d.speed_dlc, &|x: f64| speed(lm, lc + x)),
            (d.tension_dl, &|x: f64| tension(lm + x)),
            (d.speed_da, &speed_a),
        ] {
            let fwd = (f(h) - f(0.0)) / h;
            let bwd = (f(0.0) - f(-h)) / h;
            let scale = 1.0 + fwd.abs().max(bwd.abs());
            prop_assume!((fwd - bwd).abs() < 1e-3 * scale);
            let central = |h: f64| (f(h) - f(-h)) / (2.0 * h);
            // Smooth: fwd and bwd agree to O(h); a kink within h shows as their
            // difference, within which the one-sided exact value may lie. The
            // truncation error of the central difference is estimated by
            // halving h (stiff exponential springs curve sharply).
            // Rounding: f is known to about eps |f|, so a difference over
            // h/2 to about 4 eps |f| / h (large where the speed is far out
            // in the linear tails, |v| ~ 1e8 mm/s).
            let (c1, c2) = (central(h), central(h / 2.0));
            let rounding = 8.0 * f64::EPSILON * f(0.0).abs() / h;
            let allowed = 1e-6 * scale + 2.0 * (c1 - c2).abs() + (fwd - bwd).abs() + rounding;
            prop_assert!((exact - c2).abs() < allowed, "exact {exact} central {c2}, allowed {allowed}");
        }
        prop_assert_eq!(st, m.evaluate(lm, lc, a));
    }
}
