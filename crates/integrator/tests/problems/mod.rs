//! Test problems with closed-form solutions, shared by every method test.

use integrator::{
    Linearization, Linearize, Method, OdeSystem, OutputGrid, State, forward_difference,
};
use nalgebra::SMatrix;
use std::ops::ControlFlow;

/// Largest error over the grid against the closed form.
pub fn max_error<const N: usize, P: Problem<N>, M: Method<N, P>>(
    p: &P,
    m: &M,
    grid: &OutputGrid,
) -> f64 {
    let mut worst: f64 = 0.0;
    m.integrate(p, grid, p.exact(grid.t0()), |t, y| {
        worst = worst.max((y - p.exact(t)).amax());
        ControlFlow::Continue(())
    })
    .expect("integration succeeds");
    worst
}

/// A problem that knows its exact solution.
pub trait Problem<const N: usize>: Linearize<N> {
    fn exact(&self, t: f64) -> State<N>;
}

/// y' = -lambda y, y(0) = 1.
pub struct Decay {
    pub lambda: f64,
}

impl OdeSystem<1> for Decay {
    fn rhs_into(&self, _t: f64, y: &State<1>, dy: &mut State<1>) {
        *dy = -y * self.lambda;
    }
}

impl Problem<1> for Decay {
    fn exact(&self, t: f64) -> State<1> {
        State::<1>::new((-self.lambda * t).exp())
    }
}

/// x'' = -omega^2 x, x(0) = 1, x'(0) = 0.
pub struct Oscillator {
    pub omega: f64,
}

impl OdeSystem<2> for Oscillator {
    fn rhs_into(&self, _t: f64, y: &State<2>, dy: &mut State<2>) {
        *dy = State::<2>::new(y[1], -self.omega * self.omega * y[0]);
    }
}

impl Problem<2> for Oscillator {
    fn exact(&self, t: f64) -> State<2> {
        let w = self.omega;
        State::<2>::new((w * t).cos(), -w * (w * t).sin())
    }
}

/// tau y' = cos t - y, y(0) = 1/(1 + tau^2): the forced first-order lag
/// (the form of the activation dynamics, eq. 4), started on its periodic orbit.
pub struct Forced {
    pub tau: f64,
}

impl OdeSystem<1> for Forced {
    fn rhs_into(&self, t: f64, y: &State<1>, dy: &mut State<1>) {
        *dy = State::<1>::new((t.cos() - y[0]) / self.tau);
    }
}

impl Problem<1> for Forced {
    fn exact(&self, t: f64) -> State<1> {
        let k = self.tau;
        State::<1>::new((t.cos() + k * t.sin()) / (1.0 + k * k))
    }
}

/// The test problems' Jacobians, by forward differences (as the linearly
/// implicit methods saw them before `Linearize` was a trait of its own).
macro_rules! by_forward_difference {
    ($($p:ty, $n:literal);*) => {$(
        impl Linearize<$n> for $p {
            fn linearize(
                &self,
                t: f64,
                y: &State<$n>,
                f: &State<$n>,
                jac: &mut SMatrix<f64, $n, $n>,
            ) -> Linearization {
                forward_difference(self, t, y, f, jac)
            }
        }
    )*};
}

by_forward_difference!(Decay, 1; Oscillator, 2; Forced, 1);
