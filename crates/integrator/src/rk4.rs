//! The classical fourth-order Runge-Kutta method at a fixed step (the seed, section 4).

use crate::{IntegratorError, Method, OdeSystem, Run, State, Stats, check_positive, fixed_steps};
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

    /// One RK4 step of size `h` from `(t, y)`.
    #[inline]
    pub fn step<const N: usize, S: OdeSystem<N>>(
        sys: &S,
        t: f64,
        y: &State<N>,
        h: f64,
    ) -> State<N> {
        let k1 = sys.rhs(t, y);
        let k2 = sys.rhs(t + 0.5 * h, &(y + k1 * (0.5 * h)));
        let k3 = sys.rhs(t + 0.5 * h, &(y + k2 * (0.5 * h)));
        let k4 = sys.rhs(t + h, &(y + k3 * h));
        y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
    }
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
        )
    }
}
