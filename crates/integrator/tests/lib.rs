//! Integration tests for the ODE methods: problems with closed-form solutions.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod problems;

use integrator::{DormandPrince54, IntegratorError, Method, OutputGrid, Rk4, State};
use problems::{Decay, Forced, Oscillator, Problem, max_error};
use proptest::prelude::*;
use std::ops::ControlFlow;

fn rk4_order<const N: usize, P: Problem<N>>(p: &P) -> f64 {
    let grid = OutputGrid::new(0.0, 2.0, 0.5).unwrap();
    let e1 = max_error(p, &Rk4::new(0.02).unwrap(), &grid);
    let e2 = max_error(p, &Rk4::new(0.01).unwrap(), &grid);
    (e1 / e2).log2()
}

#[test]
fn rk4_is_fourth_order_on_every_problem() {
    for order in [
        rk4_order(&Decay { lambda: 3.0 }),
        rk4_order(&Oscillator { omega: 4.0 }),
        rk4_order(&Forced { tau: 0.3 }),
    ] {
        assert!((3.8..4.2).contains(&order), "observed order {order}");
    }
}

#[test]
fn rk4_counts_four_evaluations_per_step() {
    let grid = OutputGrid::new(0.0, 1.0, 0.1).unwrap();
    let p = Decay { lambda: 1.0 };
    let stats = Rk4::new(1e-3)
        .unwrap()
        .integrate(&p, &grid, p.exact(0.0), |_, _| ControlFlow::Continue(()))
        .unwrap();
    assert_eq!(stats.steps, 1000);
    assert_eq!(stats.rhs_evals, 4000);
}

#[test]
fn rk4_reaches_output_times_off_its_grid() {
    // Output every 0.15 s with dt = 0.1 s: outputs are reached by short steps.
    let p = Decay { lambda: 1.0 };
    let grid = OutputGrid::new(0.0, 1.0, 0.15).unwrap();
    let mut times = Vec::new();
    let err = {
        let mut worst: f64 = 0.0;
        Rk4::new(0.1)
            .unwrap()
            .integrate(&p, &grid, p.exact(0.0), |t, y| {
                times.push(t);
                worst = worst.max((y - p.exact(t)).amax());
                ControlFlow::Continue(())
            })
            .unwrap();
        worst
    };
    assert_eq!(times.len(), 8);
    assert_eq!(*times.last().unwrap(), 1.0);
    assert!((times[3] - 0.45).abs() < 1e-12);
    assert!(err < 1e-6, "error {err}");
}

#[test]
fn dopri_meets_tolerance_and_error_falls_with_it() {
    let grid = OutputGrid::new(0.0, 5.0, 0.05).unwrap();
    let mut previous = f64::INFINITY;
    for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let m = DormandPrince54::new(tol, tol).unwrap();
        let e = max_error(&Oscillator { omega: 2.0 }, &m, &grid)
            .max(max_error(&Forced { tau: 0.2 }, &m, &grid))
            .max(max_error(&Decay { lambda: 2.0 }, &m, &grid));
        // Global error of a locally controlled method: within a small multiple of tol.
        assert!(e < 20.0 * tol, "tol {tol}: error {e}");
        assert!(e < previous, "error did not fall with the tolerance");
        previous = e;
    }
}

#[test]
fn dopri_needs_far_fewer_evaluations_than_rk4_on_smooth_problems() {
    let p = Oscillator { omega: 1.0 };
    let grid = OutputGrid::new(0.0, 10.0, 0.5).unwrap();
    let m = DormandPrince54::new(1e-8, 1e-8).unwrap();
    let stats = m
        .integrate(&p, &grid, p.exact(0.0), |_, _| ControlFlow::Continue(()))
        .unwrap();
    let rk4_evals = 4 * 10_000; // RK4 at 1 ms over 10 s
    assert!(stats.rhs_evals * 10 < rk4_evals, "{stats:?}");
    assert_eq!(stats.rhs_evals, 2 + 6 * (stats.steps + stats.rejected));
}

#[test]
fn dense_output_is_accurate_between_steps() {
    // A fine output grid far denser than the steps: the interpolant is tested.
    let p = Oscillator { omega: 1.0 };
    let grid = OutputGrid::new(0.0, 6.0, 0.001).unwrap();
    let m = DormandPrince54::new(1e-9, 1e-9).unwrap();
    let mut n = 0;
    let mut worst: f64 = 0.0;
    let stats = m
        .integrate(&p, &grid, p.exact(0.0), |t, y| {
            n += 1;
            worst = worst.max((y - p.exact(t)).amax());
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(n, 6001);
    assert!(stats.steps < 600, "{stats:?}");
    assert!(worst < 1e-7, "dense output error {worst}");
}

#[test]
fn observer_can_stop_a_run() {
    let p = Decay { lambda: 1.0 };
    let grid = OutputGrid::new(0.0, 1.0, 0.1).unwrap();
    for m in [
        integrator::AnyMethod::Rk4(Rk4::new(0.01).unwrap()),
        integrator::AnyMethod::DormandPrince54(DormandPrince54::new(1e-6, 1e-6).unwrap()),
    ] {
        let r = m.integrate(&p, &grid, p.exact(0.0), |t, _| {
            if t > 0.45 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        assert!(matches!(r, Err(IntegratorError::Stopped { t }) if (t - 0.5).abs() < 1e-12));
    }
}

#[test]
fn blow_up_is_reported_not_returned() {
    // y' = y^2 from y(0) = 1 blows up at t = 1.
    let sys = |_t: f64, y: &State<1>| State::<1>::new(y[0] * y[0]);
    let grid = OutputGrid::new(0.0, 2.0, 0.5).unwrap();
    let r = Rk4::new(0.01)
        .unwrap()
        .integrate(&sys, &grid, State::<1>::new(1.0), |_, _| {
            ControlFlow::Continue(())
        });
    assert!(
        matches!(r, Err(IntegratorError::NonFinite { index: 0, .. })),
        "{r:?}"
    );
    let r = DormandPrince54::new(1e-6, 1e-6).unwrap().integrate(
        &sys,
        &grid,
        State::<1>::new(1.0),
        |_, _| ControlFlow::Continue(()),
    );
    assert!(
        matches!(r, Err(IntegratorError::StepSizeTooSmall { t, .. }) if (t - 1.0).abs() < 1e-2),
        "{r:?}"
    );
}

#[test]
fn bad_settings_are_rejected() {
    assert!(Rk4::new(0.0).is_err());
    assert!(Rk4::new(f64::NAN).is_err());
    assert!(DormandPrince54::new(-1.0, 1e-6).is_err());
    assert!(OutputGrid::new(1.0, 0.0, 0.1).is_err());
    assert!(OutputGrid::new(0.0, 1.0, 0.0).is_err());
    let e = DormandPrince54::new(1e-6, 1e-6)
        .unwrap()
        .with_step_limits(1e-3, 1e-4);
    assert!(matches!(
        e,
        Err(IntegratorError::InvalidSetting { name: "h_max", .. })
    ));
}

proptest! {
    #[test]
    fn grid_is_increasing_and_closed(t0 in -10.0..10.0f64, span in 0.0..50.0f64, step in 1e-3..5.0f64) {
        let g = OutputGrid::new(t0, t0 + span, step).unwrap();
        prop_assert_eq!(g.time(0), t0);
        prop_assert_eq!(g.time(g.len() - 1), t0 + span);
        for k in 1..g.len() {
            prop_assert!(g.time(k) > g.time(k - 1));
            prop_assert!(g.time(k) - g.time(k - 1) <= step * (1.0 + 1e-9));
        }
    }

    #[test]
    fn dopri_tracks_decay_for_any_rate(lambda in 0.01..50.0f64, y0 in -5.0..5.0f64) {
        let p = Decay { lambda };
        let grid = OutputGrid::new(0.0, 2.0, 0.25).unwrap();
        let m = DormandPrince54::new(1e-8, 1e-10).unwrap();
        let mut worst: f64 = 0.0;
        m.integrate(&p, &grid, State::<1>::new(y0), |t, y| {
            worst = worst.max((y[0] - y0 * (-lambda * t).exp()).abs());
            ControlFlow::Continue(())
        }).unwrap();
        prop_assert!(worst < 1e-7 * (1.0 + y0.abs()), "error {}", worst);
    }
}

/// Runs `m` on the oscillator with and without a step observer: the outputs
/// must be the same bits and the steps tile the run; returns the number of
/// steps and the largest error of the step ends and of the solution inside
/// the steps.
fn steps_seen<M: Method<2, Oscillator>>(m: &M) -> (usize, f64) {
    let p = Oscillator { omega: 1.0 };
    let grid = OutputGrid::new(0.0, 6.0, 0.1).unwrap();
    let outputs = |on_step: Option<integrator::StepObserver<'_, 2>>| {
        let mut out = Vec::new();
        let run = integrator::Run {
            on_step,
            ..integrator::Run::new(&p, &grid, p.exact(0.0))
        };
        m.integrate_run(
            run,
            |t, y| {
                out.push((t, *y));
                ControlFlow::Continue(())
            },
            &mut Default::default(),
        )
        .unwrap();
        out
    };
    let without = outputs(None);
    let mut spans: Vec<(f64, f64)> = Vec::new();
    let mut worst: f64 = 0.0;
    let mut on_step = |t0: f64, t1: f64, y1: &State<2>, within: &dyn Fn(f64) -> State<2>| {
        spans.push((t0, t1));
        let tm = 0.5 * (t0 + t1);
        worst = worst
            .max((y1 - p.exact(t1)).amax())
            .max((within(tm) - p.exact(tm)).amax());
    };
    assert_eq!(outputs(Some(&mut on_step)), without);
    assert_eq!(spans.first().map(|s| s.0), Some(0.0));
    assert!((spans.last().unwrap().1 - 6.0).abs() < 1e-12);
    for w in spans.windows(2) {
        assert_eq!(w[0].1, w[1].0, "steps must tile the run");
    }
    (spans.len(), worst)
}

#[test]
fn a_step_observer_sees_every_step_with_its_solution_and_changes_nothing() {
    // RK4 at 0.01: 600 steps; linear inside a step (error ~ h^2 / 8).
    let (n, worst) = steps_seen(&Rk4::new(0.01).unwrap());
    assert_eq!(n, 600);
    assert!(worst < 2e-5, "{worst}");
    // Dormand-Prince: its dense output inside the steps.
    let (n, worst) = steps_seen(&DormandPrince54::new(1e-9, 1e-9).unwrap());
    assert!(n > 10 && worst < 1e-7, "{n} steps, {worst}");
}
