//! The classical fourth-order Runge-Kutta method at a fixed step (the seed, section 4).

use crate::{
    IntegratorError, Method, OdeSystem, OutputGrid, Run, State, Stats, check_positive, check_state,
    fixed_steps,
};
use lanes::Real;
use std::ops::ControlFlow;

/// Classical RK4 with a fixed step `dt` (s); the seed used 1 ms.
///
/// Steps lie on the grid `t0 + i dt`; an output time between two grid points
/// is reached by a shortened step, after which the grid is resumed, so output
/// times never shift the steps that follow (shared with [`crate::Rosenbrock`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    dt: f64,
}

impl Rk4 {
    /// RK4 with step `dt` seconds.
    pub fn new(dt: f64) -> Result<Self, IntegratorError> {
        check_positive("dt", dt)?;
        Ok(Self { dt })
    }

    /// The step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One RK4 step of size `h` from `(t, y)`: for one run, or for lanes
    /// of runs at once (the same operations lane by lane).
    #[inline]
    pub fn step<const N: usize, T: Real, S: OdeSystem<N, T>>(
        sys: &S,
        t: f64,
        y: &State<N, T>,
        h: f64,
    ) -> State<N, T> {
        let k1 = sys.rhs(t, y);
        let k2 = sys.rhs(t + 0.5 * h, &(y + k1 * T::splat(0.5 * h)));
        let k3 = sys.rhs(t + 0.5 * h, &(y + k2 * T::splat(0.5 * h)));
        let k4 = sys.rhs(t + h, &(y + k3 * T::splat(h)));
        y + (k1 + (k2 + k3) * T::splat(2.0) + k4) * T::splat(h / 6.0)
    }

    /// Integrates `T::LANES` runs of `sys` in lockstep on the steps of one
    /// run (the grid and step rule of [`Method::integrate_run`]).
    ///
    /// Lanes are independent: each ends on its own, and what it did up to
    /// then is what a run of it alone would report ([`LaneEnd`]). A lane
    /// ends when its state turns non-finite ([`IntegratorError::NonFinite`]
    /// at that step, which counts) or when the observer sets its `stop`
    /// flag ([`IntegratorError::Stopped`], as a run's observer breaking).
    /// The observer `observer(t, y, stop)` sees every lane at every grid
    /// time, with `stop` set for the lanes already ended; `on_step(t0, t1,
    /// y, within, ended)` likewise after every step. The ensemble stops when
    /// every lane has ended.
    pub fn integrate_lanes<const N: usize, T: Real, S: OdeSystem<N, T>>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N, T>,
        mut observer: impl FnMut(f64, &State<N, T>, &mut [bool]),
        mut on_step: impl FnMut(f64, f64, &State<N, T>, &dyn Fn(f64) -> State<N, T>, &[bool]),
    ) -> Vec<LaneEnd> {
        const EVALS: u64 = 4;
        // Each lane's end once it has one; `ended` says which have, for
        // the observers (both change only together, in `end`).
        let ends = std::cell::RefCell::new(vec![None::<LaneEnd>; T::LANES]);
        let ended = std::cell::RefCell::new(vec![false; T::LANES]);
        let steps = std::cell::Cell::new(0u64);
        let end = |lane: usize, result: Result<(), IntegratorError>| {
            ends.borrow_mut()[lane] = Some(LaneEnd {
                result,
                stats: Stats {
                    steps: steps.get(),
                    rhs_evals: EVALS * steps.get(),
                    ..Stats::default()
                },
            });
            ended.borrow_mut()[lane] = true;
            ended.borrow().iter().all(|e| *e)
        };
        let mut stop = vec![false; T::LANES];
        let mut step_observer =
            |t0: f64, t1: f64, y: &State<N, T>, within: &dyn Fn(f64) -> State<N, T>| {
                on_step(t0, t1, y, within, &ended.borrow());
            };
        let mut whole = Stats::default();
        let result = fixed_steps(
            self.dt,
            EVALS,
            grid,
            y0,
            &mut |t, y: &State<N, T>| {
                stop.copy_from_slice(&ended.borrow());
                observer(t, y, &mut stop);
                let mut all = false;
                for (lane, &halt) in stop.iter().enumerate() {
                    if halt && !ended.borrow()[lane] {
                        all = end(lane, Err(IntegratorError::Stopped { t }));
                    }
                }
                if all {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
            Some(&mut step_observer),
            &mut whole,
            |t, y, h, _| Ok(Rk4::step(sys, t, y, h)),
            |t, y| {
                steps.set(steps.get() + 1);
                let mut all = false;
                for lane in 0..T::LANES {
                    if ended.borrow()[lane] {
                        continue;
                    }
                    if let Some(index) = y.iter().position(|v| !v.lane(lane).is_finite()) {
                        all = end(lane, Err(IntegratorError::NonFinite { t, index }));
                    }
                }
                if all {
                    // Every lane has ended: nothing is left to integrate.
                    Err(IntegratorError::Stopped { t })
                } else {
                    Ok(())
                }
            },
        );
        // The ensemble ends only by the grid's end or every lane's.
        debug_assert!(matches!(
            result,
            Ok(()) | Err(IntegratorError::Stopped { .. })
        ));
        ends.into_inner()
            .into_iter()
            .map(|e| {
                e.unwrap_or(LaneEnd {
                    result: Ok(()),
                    stats: whole,
                })
            })
            .collect()
    }
}

/// How one lane of [`Rk4::integrate_lanes`] ended, and the work it took to
/// get there: what [`Method::integrate_run`] would have returned and
/// counted for that lane alone.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneEnd {
    /// `Ok` at the grid's end, or why the lane ended before it.
    pub result: Result<(), IntegratorError>,
    /// Steps and right-hand sides up to the lane's end.
    pub stats: Stats,
}

impl<const N: usize, S: OdeSystem<N>> Method<N, S> for Rk4 {
    fn integrate_run<O>(
        &self,
        run: Run<'_, '_, N, S>,
        mut observer: O,
        stats: &mut Stats,
    ) -> Result<(), IntegratorError>
    where
        O: FnMut(f64, &State<N>) -> ControlFlow<()>,
    {
        let Run {
            sys,
            grid,
            y0,
            on_step,
        } = run;
        fixed_steps(
            self.dt,
            4,
            grid,
            y0,
            &mut observer,
            on_step,
            stats,
            |t, y, h, _| Ok(Rk4::step(sys, t, y, h)),
            check_state,
        )
    }
}
