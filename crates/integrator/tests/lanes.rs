//! The adaptive Rosenbrock method in lanes: every lane, each with its own
//! steps, does what its run alone does, to the bit (outputs, result and
//! counted work), also when lanes fail or are stopped while others go on.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use integrator::{
    F64s, IntegratorError, LaneEnd, Linearization, Linearize, LinearizeLanes, Method, OdeSystem,
    OutputGrid, Real, Rosenbrock, RosenbrockScheme, State, Stats, Structure,
};
use nalgebra::SMatrix;
use proptest::prelude::*;
use std::ops::ControlFlow;

/// A forced Van der Pol oscillator, `y1' = y2`, `y2' = mu (1 - y1^2) y2 -
/// y1 + sin(3 t)`: stiff for large `mu`, with a forcing that makes the
/// lanes' times matter. Written once over the scalar.
fn rhs<T: Real>(mu: T, t: T, y: &State<2, T>) -> State<2, T> {
    let forcing = T::from_fn(|l| (3.0 * t.lane(l)).sin());
    State::<2, T>::new(y[1], mu * (T::one() - y[0] * y[0]) * y[1] - y[0] + forcing)
}

fn jacobian<T: Real>(mu: T, y: &State<2, T>, jac: &mut SMatrix<T, 2, 2>) -> Linearization {
    jac[(0, 0)] = T::zero();
    jac[(0, 1)] = T::one();
    jac[(1, 0)] = -(mu * y[0] * y[1] * 2.0) - T::one();
    jac[(1, 1)] = mu * (T::one() - y[0] * y[0]);
    Linearization {
        stiff: 2,
        structure: Structure::Dense,
        rhs_evals: 0,
    }
}

struct Vdp(f64);

impl OdeSystem<2> for Vdp {
    fn rhs_into(&self, t: f64, y: &State<2>, dy: &mut State<2>) {
        *dy = rhs(self.0, t, y);
    }
}

impl Linearize<2> for Vdp {
    fn linearize(
        &self,
        _t: f64,
        y: &State<2>,
        _f: &State<2>,
        jac: &mut SMatrix<f64, 2, 2>,
    ) -> Linearization {
        jacobian(self.0, y, jac)
    }
}

struct VdpLanes(F64s<4>);

impl LinearizeLanes<2, F64s<4>> for VdpLanes {
    fn rhs_at(&self, t: F64s<4>, y: &State<2, F64s<4>>, dy: &mut State<2, F64s<4>>) {
        *dy = rhs(self.0, t, y);
    }
    fn rhs_and_linearize_at(
        &self,
        t: F64s<4>,
        y: &State<2, F64s<4>>,
        jac: &mut SMatrix<F64s<4>, 2, 2>,
    ) -> (State<2, F64s<4>>, Linearization) {
        (rhs(self.0, t, y), jacobian(self.0, y, jac))
    }
    fn controlled_components(&self) -> usize {
        2
    }
}

type Outputs = Vec<(u64, [u64; 2])>;

/// Per lane: the outputs, the steps observed, the end.
type LaneRuns = (Vec<Outputs>, Vec<Outputs>, Vec<LaneEnd>);

fn bits(t: f64, y: &State<2>) -> (u64, [u64; 2]) {
    (t.to_bits(), [y[0].to_bits(), y[1].to_bits()])
}

/// One lane alone: its outputs, steps observed and its end.
fn alone(
    ros: &Rosenbrock,
    mu: f64,
    y0: State<2>,
    grid: &OutputGrid,
    stop_at: f64,
) -> (Outputs, Outputs, LaneEnd) {
    let mut out = Vec::new();
    let mut steps = Vec::new();
    let mut on_step = |t0: f64, t1: f64, y1: &State<2>, within: &dyn Fn(f64) -> State<2>| {
        steps.push(bits(t1, y1));
        steps.push(bits(t0, &within(0.5 * (t0 + t1))));
    };
    let mut stats = Stats::default();
    let sys = Vdp(mu);
    let run = integrator::Run::new(&sys, grid, y0).with_step_observer(&mut on_step);
    let result = ros.integrate_run(
        run,
        |t, y| {
            out.push(bits(t, y));
            if t >= stop_at {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        &mut stats,
    );
    (out, steps, LaneEnd { result, stats })
}

/// The four lanes together.
fn together(
    ros: &Rosenbrock,
    mu: [f64; 4],
    y0: [State<2>; 4],
    grid: &OutputGrid,
    stop_at: [f64; 4],
) -> Result<LaneRuns, IntegratorError> {
    let mut out = vec![Vec::new(); 4];
    let mut steps = vec![Vec::new(); 4];
    let y = State::<2, F64s<4>>::from_fn(|r, _| F64s::from_fn(|l| y0[l][r]));
    let mut on_step =
        |l: usize, t0: f64, t1: f64, y1: &State<2>, within: &dyn Fn(f64) -> State<2>| {
            steps[l].push(bits(t1, y1));
            steps[l].push(bits(t0, &within(0.5 * (t0 + t1))));
        };
    let ends = ros.integrate_lanes(
        &VdpLanes(F64s(mu)),
        grid,
        y,
        |l, t, y| {
            out[l].push(bits(t, y));
            if t >= stop_at[l] {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        Some(&mut on_step),
    )?;
    Ok((out, steps, ends))
}

fn check(ros: &Rosenbrock, mu: [f64; 4], y0: [State<2>; 4], stop_at: [f64; 4]) -> Vec<LaneEnd> {
    let grid = OutputGrid::new(0.0, 3.0, 0.1).unwrap();
    let (out, steps, ends) = together(ros, mu, y0, &grid, stop_at).unwrap();
    for l in 0..4 {
        let (o, s, e) = alone(ros, mu[l], y0[l], &grid, stop_at[l]);
        assert_eq!(out[l], o, "lane {l}: outputs");
        assert_eq!(steps[l], s, "lane {l}: steps");
        assert_eq!(ends[l], e, "lane {l}: end");
    }
    ends
}

fn adaptive(rtol: f64) -> Rosenbrock {
    Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, rtol, rtol).unwrap()
}

#[test]
fn lanes_of_different_stiffness_each_step_as_they_would_alone() {
    let y0 = [State::<2>::new(2.0, 0.0); 4];
    let ends = check(
        &adaptive(1e-6),
        [1.0, 10.0, 100.0, 1000.0],
        y0,
        [f64::INFINITY; 4],
    );
    // Different numbers of steps: the lanes did take steps of their own.
    let steps: Vec<u64> = ends.iter().map(|e| e.stats.steps).collect();
    assert!(steps.windows(2).all(|w| w[0] != w[1]), "{steps:?}");
    assert!(ends.iter().all(|e| e.result.is_ok()));
}

#[test]
fn a_lane_out_of_budget_or_stopped_ends_alone_and_the_others_go_on() {
    let y0 = [State::<2>::new(2.0, 0.0); 4];
    // A budget below what the most laborious lane needs, above the others'.
    let mu = [1000.0, 2.0, 1.0, 5.0];
    let free = check(&adaptive(1e-5), mu, y0, [f64::INFINITY; 4]);
    let work: Vec<u64> = free
        .iter()
        .map(|e| e.stats.steps + e.stats.rejected)
        .collect();
    let most = (0..4).max_by_key(|&l| work[l]).unwrap();
    let budget = work[most] - 1;
    assert!(
        work.iter().filter(|&&w| w > budget).count() == 1,
        "{work:?}"
    );
    // One lane stopped by its observer at 1 s, one out of budget.
    let stopped = (most + 1) % 4;
    let mut stop_at = [f64::INFINITY; 4];
    stop_at[stopped] = 1.0;
    let ends = check(&adaptive(1e-5).with_max_steps(budget), mu, y0, stop_at);
    for (l, end) in ends.iter().enumerate() {
        if l == most {
            assert!(
                matches!(end.result, Err(IntegratorError::TooManySteps { .. })),
                "{end:?}"
            );
        } else if l == stopped {
            assert!(
                matches!(end.result, Err(IntegratorError::Stopped { t }) if t == 1.0),
                "{end:?}"
            );
        } else {
            assert!(end.result.is_ok(), "{end:?}");
        }
    }
    // A lane that starts non-finite ends at once.
    let mut bad = y0;
    bad[3][1] = f64::NAN;
    let ends = check(
        &adaptive(1e-6),
        [1.0, 2.0, 3.0, 4.0],
        bad,
        [f64::INFINITY; 4],
    );
    assert!(matches!(
        ends[3].result,
        Err(IntegratorError::NonFinite { .. })
    ));
}

#[test]
fn a_fixed_step_is_refused_in_lanes() {
    let grid = OutputGrid::new(0.0, 1.0, 0.1).unwrap();
    let ros = Rosenbrock::fixed(RosenbrockScheme::Ros34pw2, 1e-3).unwrap();
    let e = together(
        &ros,
        [1.0; 4],
        [State::<2>::new(2.0, 0.0); 4],
        &grid,
        [1.0; 4],
    );
    assert!(matches!(e, Err(IntegratorError::InvalidSetting { .. })));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn any_lanes_equal_their_runs_alone(
        mu in prop::array::uniform4(0.5f64..300.0),
        y1 in prop::array::uniform4(-2.5f64..2.5),
        rtol_exp in 3.0f64..8.0,
    ) {
        let y0 = y1.map(|v| State::<2>::new(v, 0.0));
        check(&adaptive(10f64.powf(-rtol_exp)), mu, y0, [f64::INFINITY; 4]);
    }
}
