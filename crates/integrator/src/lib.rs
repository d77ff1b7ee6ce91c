//! ODE systems and the methods that integrate them.
//!
//! *What* is solved is an [`OdeSystem`]: a dimension `N` and a right-hand side
//! `dy/dt = f(t, y)` on a fixed-size stack vector. *How* it is solved is a
//! [`Method`]: [`Rk4`] (the seed's classical Runge-Kutta at a fixed step, section 4)
//! or [`DormandPrince54`] (adaptive, embedded 5(4) pair with 4th-order dense output).
//! The two meet in [`Method::integrate`], which reports the solution at the
//! times of an [`OutputGrid`] through an observer callback and returns [`Stats`].
//!
//! Nothing here allocates inside the step loop: states are `nalgebra::SVector`s
//! on the stack.

mod dopri;
mod rk4;

pub use dopri::DormandPrince54;
pub use rk4::Rk4;

use nalgebra::SVector;
use std::ops::ControlFlow;

/// A state vector of dimension `N`, on the stack.
pub type State<const N: usize> = SVector<f64, N>;

/// An ordinary differential equation `dy/dt = f(t, y)` of fixed dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// The right-hand side `f(t, y)`.
    fn rhs(&self, t: f64, y: &State<N>) -> State<N>;
}

impl<const N: usize, F> OdeSystem<N> for F
where
    F: Fn(f64, &State<N>) -> State<N>,
{
    fn rhs(&self, t: f64, y: &State<N>) -> State<N> {
        self(t, y)
    }
}

/// The errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegratorError {
    /// A method or grid setting is out of its valid range.
    #[error("integrator setting `{name}` = {value} is invalid: {rule}")]
    InvalidSetting {
        /// Name of the setting, as in the config.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A component of the state became NaN or infinite.
    #[error("state component {index} became non-finite at t = {t} s")]
    NonFinite {
        /// Time of the step that produced it, s.
        t: f64,
        /// Index of the first non-finite component.
        index: usize,
    },
    /// The adaptive step size fell below its minimum.
    #[error("step size {h:e} s fell below the minimum {h_min:e} s at t = {t} s")]
    StepSizeTooSmall {
        /// Time reached, s.
        t: f64,
        /// The rejected step size, s.
        h: f64,
        /// The configured minimum, s.
        h_min: f64,
    },
    /// The step budget ran out.
    #[error("gave up at t = {t} s after {steps} steps (max_steps)")]
    TooManySteps {
        /// Time reached, s.
        t: f64,
        /// Steps taken.
        steps: u64,
    },
    /// The observer asked to stop.
    #[error("stopped by the observer at t = {t} s")]
    Stopped {
        /// Output time at which the observer stopped the run, s.
        t: f64,
    },
}

/// Work done by one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (adaptive methods only).
    pub rejected: u64,
    /// Evaluations of the right-hand side.
    pub rhs_evals: u64,
}

/// The times at which the solution is reported: `t0, t0 + step, ...`, and `t_end`.
///
/// `t_end` is always reported, also when it is not a multiple of `step` away from `t0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputGrid {
    t0: f64,
    t_end: f64,
    step: f64,
    count: u64,
}

impl OutputGrid {
    /// A grid from `t0` to `t_end` (inclusive) every `step` seconds.
    pub fn new(t0: f64, t_end: f64, step: f64) -> Result<Self, IntegratorError> {
        check_finite("t0", t0)?;
        check_finite("t_end", t_end)?;
        if t_end < t0 {
            return Err(IntegratorError::InvalidSetting {
                name: "t_end",
                value: t_end,
                rule: "must not be before t0",
            });
        }
        check_positive("output_step", step)?;
        let span = t_end - t0;
        // Number of whole steps that fit, forgiving rounding of e.g. 10.0 / 0.1.
        let whole = (span / step * (1.0 + 1e-12)).floor();
        if whole > 1e12 {
            return Err(IntegratorError::InvalidSetting {
                name: "output_step",
                value: step,
                rule: "gives more than 1e12 output times",
            });
        }
        let mut count = whole as u64 + 1;
        if t0 + whole * step < t_end - 1e-9 * step {
            count += 1;
        }
        Ok(Self {
            t0,
            t_end,
            step,
            count,
        })
    }

    /// Number of output times.
    pub fn len(&self) -> u64 {
        self.count
    }

    /// Always false: a grid holds at least `t0`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// First time.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// Last time.
    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// The `k`-th output time (computed, not accumulated, so no drift).
    pub fn time(&self, k: u64) -> f64 {
        if k + 1 >= self.count {
            self.t_end
        } else {
            self.t0 + k as f64 * self.step
        }
    }
}

/// A method that integrates an [`OdeSystem`] over an [`OutputGrid`].
pub trait Method {
    /// Integrates `sys` from `y0` at `grid.t0()` to `grid.t_end()`, calling
    /// `observer(t, y)` at every grid time in order (including `t0`).
    ///
    /// The observer may stop the run by returning `ControlFlow::Break(())`,
    /// which gives [`IntegratorError::Stopped`].
    fn integrate<const N: usize, S, O>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N>,
        observer: O,
    ) -> Result<Stats, IntegratorError>
    where
        S: OdeSystem<N>,
        O: FnMut(f64, &State<N>) -> ControlFlow<()>;
}

/// Run-time choice between the methods of this crate (for configs and CLIs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyMethod {
    /// Fixed-step classical RK4.
    Rk4(Rk4),
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince54(DormandPrince54),
}

impl Method for AnyMethod {
    fn integrate<const N: usize, S, O>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N>,
        observer: O,
    ) -> Result<Stats, IntegratorError>
    where
        S: OdeSystem<N>,
        O: FnMut(f64, &State<N>) -> ControlFlow<()>,
    {
        match self {
            AnyMethod::Rk4(m) => m.integrate(sys, grid, y0, observer),
            AnyMethod::DormandPrince54(m) => m.integrate(sys, grid, y0, observer),
        }
    }
}

pub(crate) fn check_finite(name: &'static str, value: f64) -> Result<(), IntegratorError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(IntegratorError::InvalidSetting {
            name,
            value,
            rule: "must be finite",
        })
    }
}

pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), IntegratorError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(IntegratorError::InvalidSetting {
            name,
            value,
            rule: "must be finite and > 0",
        })
    }
}

/// Returns an error naming the first non-finite component of `y`.
pub(crate) fn check_state<const N: usize>(t: f64, y: &State<N>) -> Result<(), IntegratorError> {
    match y.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(IntegratorError::NonFinite { t, index }),
    }
}

/// Calls the observer and maps a break to [`IntegratorError::Stopped`].
pub(crate) fn observe<const N: usize, O>(
    observer: &mut O,
    t: f64,
    y: &State<N>,
) -> Result<(), IntegratorError>
where
    O: FnMut(f64, &State<N>) -> ControlFlow<()>,
{
    match observer(t, y) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(IntegratorError::Stopped { t }),
    }
}
