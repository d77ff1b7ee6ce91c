//! ODE systems and the methods that integrate them.
//!
//! *What* is solved is an [`OdeSystem`]: a dimension `N` and a right-hand side
//! `dy/dt = f(t, y)` on a fixed-size stack vector. *How* it is solved is a
//! [`Method`]: [`Rk4`] (the seed's classical Runge-Kutta at a fixed step, section 4)
//! or [`DormandPrince54`] (adaptive, embedded 5(4) pair with 4th-order dense output),
//! both explicit, and [`Rosenbrock`] (linearly implicit W-methods, for stiff systems: steps far
//! beyond the explicit stability limit, with the Jacobian of a [`Linearize`]d system:
//! the system's own, or forward differences through the explicit
//! [`FiniteDifference`] adapter). A method is generic over the system it
//! integrates (`Method<N, S>`), so a method that needs a Jacobian says so in
//! its bounds. The two meet in [`Method::integrate`] (or
//! [`Method::integrate_run`] with a [`Run`]), which reports the solution at the
//! times of an [`OutputGrid`] through an observer callback and returns [`Stats`].
//!
//! Nothing here allocates inside the step loop: states are `nalgebra::SVector`s
//! on the stack.

mod dopri;
mod rk4;
mod rosenbrock;

pub use dopri::DormandPrince54;
pub use rk4::{LaneEnd, Rk4};
pub use rosenbrock::{LaneStepObserver, Rosenbrock, RosenbrockScheme, WFactor};

pub use lanes::{F64s, Real};
use nalgebra::{SMatrix, SVector};
use std::ops::ControlFlow;

/// A state vector of dimension `N`, on the stack: `f64` for one run, or
/// lanes of several ([`lanes::F64s`]) integrated in lockstep.
pub type State<const N: usize, T = f64> = SVector<T, N>;

/// An ordinary differential equation `dy/dt = f(t, y)` of fixed dimension `N`.
///
/// The right-hand side is written in place ([`OdeSystem::rhs_into`], the
/// one method a system must have, as diffsol's `call_inplace`), so that a
/// caller that holds its buffers (a stepper's stages, a composed system's
/// halves, a heap-backed state) evaluates without a copy; [`OdeSystem::rhs`]
/// is the allocating convenience on top of it.
///
/// `T` is the scalar: a system over [`F64s<L>`] is L systems evaluated in
/// lanes, which [`Rk4::integrate_lanes`] steps in lockstep.
pub trait OdeSystem<const N: usize, T: Real = f64> {
    /// Writes the right-hand side `f(t, y)` into `dy` (every component).
    fn rhs_into(&self, t: f64, y: &State<N, T>, dy: &mut State<N, T>);

    /// The right-hand side `f(t, y)`, as a new vector.
    #[inline]
    fn rhs(&self, t: f64, y: &State<N, T>) -> State<N, T> {
        let mut dy = State::<N, T>::zeros();
        self.rhs_into(t, y, &mut dy);
        dy
    }

    /// How many leading components the error control of adaptive methods
    /// watches (default: all). A system may leave out intermediate states
    /// whose errors reach the others only through states that are controlled
    /// (a filter state behind a slower, controlled filter, say).
    fn controlled(&self) -> usize {
        N
    }
}

impl<const N: usize, F> OdeSystem<N> for F
where
    F: Fn(f64, &State<N>) -> State<N>,
{
    fn rhs_into(&self, t: f64, y: &State<N>, dy: &mut State<N>) {
        *dy = self(t, y);
    }
}

/// The Jacobian of an [`OdeSystem`], for the linearly implicit methods
/// ([`Rosenbrock`]): a capability of its own (as diffsol's and argmin's
/// traits are), so that a system without one is integrated by them only
/// through the explicit [`FiniteDifference`] adapter, never by a silent
/// default.
pub trait Linearize<const N: usize>: OdeSystem<N> {
    /// Writes an approximation of the Jacobian `df/dy` at `(t, y)` into the
    /// leading `stiff x stiff` block of `jac` and returns `stiff` (with the
    /// sparsity promised and the cost); `f` is `f(t, y)`. Only that block
    /// is read: the remaining components are integrated explicitly. The
    /// approximation decides stability, not the order of a W-method, so a
    /// system may leave out weak couplings or keep its non-stiff components
    /// explicit.
    fn linearize(
        &self,
        t: f64,
        y: &State<N>,
        f: &State<N>,
        jac: &mut SMatrix<f64, N, N>,
    ) -> Linearization;

    /// `f(t, y)` and [`Linearize::linearize`] at the same point, for systems
    /// that share work between the two (default: one after the other).
    fn rhs_and_linearize(
        &self,
        t: f64,
        y: &State<N>,
        jac: &mut SMatrix<f64, N, N>,
    ) -> (State<N>, Linearization) {
        let f = self.rhs(t, y);
        let lin = self.linearize(t, y, &f, jac);
        (f, lin)
    }
}

/// A [`Linearize`]d system over a scalar `T` whose lanes may each be at a
/// time of their own (lane `i` at `t.lane(i)`): what the adaptive
/// [`Rosenbrock`] method steps, lane by lane with steps of its own
/// ([`Rosenbrock::integrate_lanes`]). Every [`Linearize`]d system is the
/// one-lane case (`T = f64`), so one Rosenbrock step serves both.
pub trait LinearizeLanes<const N: usize, T: Real> {
    /// [`OdeSystem::rhs_into`] with lane `i` at time `t.lane(i)`.
    fn rhs_at(&self, t: T, y: &State<N, T>, dy: &mut State<N, T>);
    /// [`Linearize::rhs_and_linearize`] with lane `i` at time `t.lane(i)`.
    fn rhs_and_linearize_at(
        &self,
        t: T,
        y: &State<N, T>,
        jac: &mut SMatrix<T, N, N>,
    ) -> (State<N, T>, Linearization);
    /// [`OdeSystem::controlled`].
    fn controlled_components(&self) -> usize;
}

impl<const N: usize, S: Linearize<N> + ?Sized> LinearizeLanes<N, f64> for S {
    #[inline(always)]
    fn rhs_at(&self, t: f64, y: &State<N>, dy: &mut State<N>) {
        self.rhs_into(t, y, dy);
    }
    #[inline(always)]
    fn rhs_and_linearize_at(
        &self,
        t: f64,
        y: &State<N>,
        jac: &mut SMatrix<f64, N, N>,
    ) -> (State<N>, Linearization) {
        self.rhs_and_linearize(t, y, jac)
    }
    fn controlled_components(&self) -> usize {
        self.controlled()
    }
}

/// Forward differences of `sys` in every component at `(t, y)` (`f` is
/// `f(t, y)`), written into `jac`: `N` extra evaluations, a dense block.
pub fn forward_difference<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    t: f64,
    y: &State<N>,
    f: &State<N>,
    jac: &mut SMatrix<f64, N, N>,
) -> Linearization {
    let mut fk = State::<N>::zeros();
    for k in 0..N {
        let h = f64::EPSILON.sqrt() * (1.0 + y[k].abs());
        let mut yk = *y;
        yk[k] += h;
        sys.rhs_into(t, &yk, &mut fk);
        jac.set_column(k, &((fk - f) / h));
    }
    Linearization {
        stiff: N,
        structure: Structure::Dense,
        rhs_evals: N as u64,
    }
}

/// Any [`OdeSystem`] with the [`forward_difference`] Jacobian, for the
/// linearly implicit methods: `Rosenbrock.integrate(&FiniteDifference(&sys), ...)`.
#[derive(Debug, Clone, Copy)]
pub struct FiniteDifference<'a, S: ?Sized>(pub &'a S);

impl<const N: usize, S: OdeSystem<N> + ?Sized> OdeSystem<N> for FiniteDifference<'_, S> {
    #[inline]
    fn rhs_into(&self, t: f64, y: &State<N>, dy: &mut State<N>) {
        self.0.rhs_into(t, y, dy);
    }

    fn controlled(&self) -> usize {
        self.0.controlled()
    }
}

impl<const N: usize, S: OdeSystem<N> + ?Sized> Linearize<N> for FiniteDifference<'_, S> {
    fn linearize(
        &self,
        t: f64,
        y: &State<N>,
        f: &State<N>,
        jac: &mut SMatrix<f64, N, N>,
    ) -> Linearization {
        forward_difference(self.0, t, y, f, jac)
    }
}

/// What [`Linearize::linearize`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Linearization {
    /// The leading components treated implicitly (the size of the Jacobian
    /// block written); the rest are integrated explicitly, as if their rows
    /// and columns of `df/dy` were zero.
    pub stiff: usize,
    /// The sparsity the system promises for that block, which the
    /// factorisation exploits.
    pub structure: Structure,
    /// Right-hand-side evaluations spent on it (for [`Stats`]).
    pub rhs_evals: u64,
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
    /// The iteration matrix `I - gamma h J` of a linearly implicit method is singular.
    #[error("the iteration matrix became singular at t = {t} s (step {h:e} s)")]
    SingularMatrix {
        /// Time of the step, s.
        t: f64,
        /// Step size, s.
        h: f64,
    },
    /// The observer asked to stop.
    #[error("stopped by the observer at t = {t} s")]
    Stopped {
        /// Output time at which the observer stopped the run, s.
        t: f64,
    },
}

/// The sparsity of the implicit block of a [`Linearization`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Structure {
    /// No promise: dense LU with partial pivoting.
    Dense,
    /// Three parts: `[0, dense)` any; `[dense, dense + diagonal)` coupled to
    /// the other parts at will but not to each other (their sub-block of `J`
    /// is diagonal); `[dense + diagonal, stiff)` rows with their diagonal
    /// entry only (components that depend on no other implicit one).
    /// Factorised through the Schur complement on the dense part: the cost
    /// of a `dense`-sized LU, however long the rest.
    Arrow {
        /// Size of the dense part.
        dense: usize,
        /// Size of the diagonal part.
        diagonal: usize,
    },
}

impl Linearization {
    /// Whether the Jacobian `jac` (its leading `stiff` block) has the zeros
    /// this linearisation's [`Structure`] promises: what a system that
    /// declares a structure must uphold, and what its tests check (the
    /// factorisation trusts it and only re-checks it in debug builds).
    pub fn holds<const N: usize>(&self, jac: &nalgebra::SMatrix<f64, N, N>) -> bool {
        let k = self.stiff.min(N);
        let Structure::Arrow { dense, diagonal } = self.structure else {
            return true;
        };
        let d0 = dense.min(k);
        let d1 = (d0 + diagonal).min(k);
        let zero = |i: usize, j: usize| i == j || jac[(i, j)] == 0.0;
        // The diagonal part is coupled to the rest, not within itself; the
        // tail rows have their diagonal entry only.
        (d0..d1).all(|i| (d0..k).all(|j| zero(i, j) || j >= d1))
            && (d1..k).all(|i| (0..k).all(|j| zero(i, j)))
    }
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
    /// Jacobian approximations formed and factorised (linearly implicit methods only).
    pub linearizations: u64,
}

impl std::ops::AddAssign for Stats {
    /// Adds the work of another integration (of a run done in pieces).
    fn add_assign(&mut self, o: Stats) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.rhs_evals += o.rhs_evals;
        self.linearizations += o.linearizations;
    }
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

/// Called after every accepted step with the step's span `(t0, t1)`, the
/// state at `t1`, and the solution inside the step (the method's dense
/// output; linear for the fixed-step methods): what an analysis that must
/// not depend on the output grid samples (`gastric-mill`'s chewing metrics).
pub type StepObserver<'a, const N: usize, T = f64> =
    &'a mut dyn FnMut(f64, f64, &State<N, T>, &dyn Fn(f64) -> State<N, T>);

/// One integration's arguments: the system, the output grid, the initial
/// state at `grid.t0()`, and an optional [`StepObserver`] (borrowed for
/// `'o`, which may be shorter than the system's `'a`).
pub struct Run<'a, 'o, const N: usize, S> {
    /// What is integrated.
    pub sys: &'a S,
    /// Where the solution is reported.
    pub grid: &'a OutputGrid,
    /// The state at `grid.t0()`.
    pub y0: State<N>,
    /// Called after every accepted step, before the grid times the step
    /// reached. The steps, and so the solution, are the same with or
    /// without it.
    pub on_step: Option<StepObserver<'o, N>>,
}

impl<'a, 'o, const N: usize, S> Run<'a, 'o, N, S> {
    /// A run of `sys` from `y0` over `grid`, without a step observer.
    pub fn new(sys: &'a S, grid: &'a OutputGrid, y0: State<N>) -> Self {
        Self {
            sys,
            grid,
            y0,
            on_step: None,
        }
    }

    /// The same run, with `on_step` called after every accepted step.
    pub fn with_step_observer(mut self, on_step: StepObserver<'o, N>) -> Self {
        self.on_step = Some(on_step);
        self
    }
}

/// A method that integrates systems `S` over an [`OutputGrid`]: generic over
/// the system (as diffsol's `OdeSolverMethod<Eqn>`), so that a method's
/// needs are bounds on `S` ([`Rk4`] and [`DormandPrince54`] take any
/// [`OdeSystem`]; [`Rosenbrock`] and [`AnyMethod`] a [`Linearize`]d one).
pub trait Method<const N: usize, S: OdeSystem<N>> {
    /// Integrates `run.sys` from `run.y0` at `run.grid.t0()` to its
    /// `t_end()`, calling `observer(t, y)` at every grid time in order
    /// (including `t0`), and adding the work done to `stats`, also when the
    /// run fails or is stopped (so a caller can say how far it got).
    ///
    /// The observer may stop the run by returning `ControlFlow::Break(())`,
    /// which gives [`IntegratorError::Stopped`].
    fn integrate_run<O>(
        &self,
        run: Run<'_, '_, N, S>,
        observer: O,
        stats: &mut Stats,
    ) -> Result<(), IntegratorError>
    where
        O: FnMut(f64, &State<N>) -> ControlFlow<()>;

    /// [`Method::integrate_run`] without a step observer.
    fn integrate_counting<O>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N>,
        observer: O,
        stats: &mut Stats,
    ) -> Result<(), IntegratorError>
    where
        O: FnMut(f64, &State<N>) -> ControlFlow<()>,
    {
        self.integrate_run(Run::new(sys, grid, y0), observer, stats)
    }

    /// [`Method::integrate_counting`] from zero statistics, returning them.
    fn integrate<O>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N>,
        observer: O,
    ) -> Result<Stats, IntegratorError>
    where
        O: FnMut(f64, &State<N>) -> ControlFlow<()>,
    {
        let mut stats = Stats::default();
        self.integrate_counting(sys, grid, y0, observer, &mut stats)?;
        Ok(stats)
    }
}

/// Run-time choice between the methods of this crate (for configs and CLIs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyMethod {
    /// Fixed-step classical RK4.
    Rk4(Rk4),
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince54(DormandPrince54),
    /// Linearly implicit Rosenbrock-W method, fixed step or adaptive.
    Rosenbrock(Rosenbrock),
}

impl<const N: usize, S: Linearize<N>> Method<N, S> for AnyMethod {
    fn integrate_run<O>(
        &self,
        run: Run<'_, '_, N, S>,
        observer: O,
        stats: &mut Stats,
    ) -> Result<(), IntegratorError>
    where
        O: FnMut(f64, &State<N>) -> ControlFlow<()>,
    {
        match self {
            AnyMethod::Rk4(m) => m.integrate_run(run, observer, stats),
            AnyMethod::DormandPrince54(m) => m.integrate_run(run, observer, stats),
            AnyMethod::Rosenbrock(m) => m.integrate_run(run, observer, stats),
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

/// Walks the output grid with fixed steps of `dt` on the grid `t0 + i dt`: an
/// output time between two grid points is reached by a shortened step, after
/// which the grid is resumed, so output times never shift the steps that follow.
/// `step(t, y, h, stats)` advances one step (and adds any work beyond the
/// `evals` right-hand sides every step costs).
/// `check(t, y)` judges each new state ([`check_state`] for one run; the
/// lanes' own bookkeeping for an ensemble).
#[allow(clippy::too_many_arguments)]
pub(crate) fn fixed_steps<const N: usize, T: Real, O>(
    dt: f64,
    evals: u64,
    grid: &OutputGrid,
    y0: State<N, T>,
    observer: &mut O,
    mut on_step: Option<StepObserver<'_, N, T>>,
    stats: &mut Stats,
    mut step: impl FnMut(f64, &State<N, T>, f64, &mut Stats) -> Result<State<N, T>, IntegratorError>,
    mut check: impl FnMut(f64, &State<N, T>) -> Result<(), IntegratorError>,
) -> Result<(), IntegratorError>
where
    O: FnMut(f64, &State<N, T>) -> ControlFlow<()>,
{
    let t0 = grid.t0();
    // Two times closer than this are the same time.
    let eps = 1e-9 * dt;
    let mut y = y0;
    let mut t = t0;
    let mut i: u64 = 0; // index of the last grid point passed
    observe(observer, t, &y)?;
    for k in 1..grid.len() {
        let t_out = grid.time(k);
        while t < t_out - eps {
            let mut t_next = t0 + (i + 1) as f64 * dt;
            if t_next > t_out - eps {
                if t_next < t_out + eps {
                    i += 1;
                }
                t_next = t_out;
            } else {
                i += 1;
            }
            let y_old = y;
            y = step(t, &y, t_next - t, stats)?;
            stats.steps += 1;
            stats.rhs_evals += evals;
            let t_old = t;
            t = t_next;
            check(t, &y)?;
            if let Some(f) = on_step.as_mut() {
                let (y1, h) = (y, t - t_old);
                f(t_old, t, &y, &|s| {
                    y_old + (y1 - y_old) * T::splat((s - t_old) / h)
                });
            }
        }
        observe(observer, t_out, &y)?;
    }
    Ok(())
}

/// Step-size controller: safety factor and smallest shrink factor.
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;

/// What an adaptive method supplies to [`adaptive_steps`]: its attempt at a
/// step, what it keeps when a step is accepted, and its interpolant.
pub(crate) trait Stepper<const N: usize> {
    /// Order of the local error estimate (`err ~ h^order`).
    fn error_order(&self) -> f64;
    /// Largest growth of the step from one step to the next.
    const FAC_MAX: f64;
    /// First step from `(t0, y0)` over a span of `span` s.
    fn initial_step(&mut self, t0: f64, y0: &State<N>, span: f64, stats: &mut Stats) -> f64;
    /// Attempts a step of size `h` from `(t, y)`: the new state and its local
    /// error estimate (not finite if the attempt failed).
    fn attempt(
        &mut self,
        t: f64,
        y: &State<N>,
        h: f64,
        stats: &mut Stats,
    ) -> Result<(State<N>, State<N>), IntegratorError>;
    /// The last attempt, from `(t, y)` to `(t + h, y_new)`, is accepted;
    /// `dense`: outputs fall inside it, so prepare [`Stepper::interpolate`].
    fn accept(
        &mut self,
        step: (f64, f64),
        y: &State<N>,
        y_new: &State<N>,
        dense: bool,
        stats: &mut Stats,
    );
    /// The solution at `t` inside the accepted step.
    fn interpolate(&self, t: f64) -> State<N>;
}

/// The loop of the adaptive methods: error control (on the leading
/// `controlled` components), step-size control and output at the grid
/// times, around a [`Stepper`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn adaptive_steps<const N: usize, St: Stepper<N>, O>(
    ctl: &ErrorControl,
    controlled: usize,
    stepper: &mut St,
    grid: &OutputGrid,
    y0: State<N>,
    observer: &mut O,
    mut on_step: Option<StepObserver<'_, N>>,
    stats: &mut Stats,
) -> Result<(), IntegratorError>
where
    O: FnMut(f64, &State<N>) -> ControlFlow<()>,
{
    let t_end = grid.t_end();
    let mut t = grid.t0();
    let mut y = y0;
    check_finite("t0", t)?;
    check_state(t, &y)?;
    observe(observer, t, &y)?;
    if grid.len() == 1 {
        return Ok(());
    }
    let mut k_out: u64 = 1;
    let tiny = 1e-12 * (t_end - grid.t0()).abs().max(1.0);
    let mut h = stepper
        .initial_step(t, &y, t_end - t, stats)
        .clamp(ctl.h_min, ctl.h_max);
    let mut last_rejected = false;
    while t < t_end - tiny {
        ctl.check(t, h, stats)?;
        // Do not leave a sliver before t_end.
        if t + 1.01 * h >= t_end {
            h = t_end - t;
        }
        let (y_new, err) = stepper.attempt(t, &y, h, stats)?;
        let en = ctl.norm(controlled, &y, &y_new, &err);
        let ok = en.is_finite() && y_new.iter().all(|v| v.is_finite());
        if ok && en <= 1.0 {
            let t_new = if h == t_end - t { t_end } else { t + h };
            let inside = k_out < grid.len() && grid.time(k_out) < t_new;
            stepper.accept((t, h), &y, &y_new, inside || on_step.is_some(), stats);
            if let Some(f) = on_step.as_mut() {
                let st: &St = stepper;
                f(t, t_new, &y_new, &|s| st.interpolate(s));
            }
            while k_out < grid.len() && grid.time(k_out) <= t_new + tiny {
                let to = grid.time(k_out);
                let yo = if to >= t_new {
                    y_new
                } else {
                    stepper.interpolate(to)
                };
                observe(observer, to, &yo)?;
                k_out += 1;
            }
            stats.steps += 1;
            t = t_new;
            y = y_new;
            let fac_max = if last_rejected { 1.0 } else { St::FAC_MAX };
            h = (h * ErrorControl::grow(en, stepper.error_order(), fac_max)).min(ctl.h_max);
            last_rejected = false;
        } else {
            stats.rejected += 1;
            h *= ErrorControl::shrink(ok.then_some(en), stepper.error_order());
            last_rejected = true;
        }
    }
    check_state(t, &y)?;
    // Any grid point left (rounding at t_end) gets the final state.
    while k_out < grid.len() {
        observe(observer, grid.time(k_out), &y)?;
        k_out += 1;
    }
    Ok(())
}

/// The error control of the adaptive methods: tolerances, step limits and
/// the step budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ErrorControl {
    pub(crate) rtol: f64,
    pub(crate) atol: f64,
    pub(crate) h_min: f64,
    pub(crate) h_max: f64,
    pub(crate) max_steps: u64,
}

impl ErrorControl {
    /// Tolerances; steps within `[1e-12, inf)` s, at most 10^8 of them.
    pub(crate) fn new(rtol: f64, atol: f64) -> Result<Self, IntegratorError> {
        check_positive("rtol", rtol)?;
        check_positive("atol", atol)?;
        Ok(Self {
            rtol,
            atol,
            h_min: 1e-12,
            h_max: f64::INFINITY,
            max_steps: 100_000_000,
        })
    }

    /// Limits the step size to `[h_min, h_max]` s.
    pub(crate) fn with_step_limits(
        mut self,
        h_min: f64,
        h_max: f64,
    ) -> Result<Self, IntegratorError> {
        check_positive("h_min", h_min)?;
        if !(h_max > h_min) {
            return Err(IntegratorError::InvalidSetting {
                name: "h_max",
                value: h_max,
                rule: "must be greater than h_min",
            });
        }
        self.h_min = h_min;
        self.h_max = h_max;
        Ok(self)
    }

    /// The RMS norm of `err` scaled per component by
    /// `atol + rtol max(|y_i|, |y_new_i|)`, over the leading `controlled`
    /// components; lane by lane for states in lanes.
    #[inline(always)]
    pub(crate) fn norm<const N: usize, T: Real>(
        &self,
        controlled: usize,
        y: &State<N, T>,
        y_new: &State<N, T>,
        err: &State<N, T>,
    ) -> T {
        let n = controlled.min(N);
        let mut sum = T::zero();
        for i in 0..n {
            let sc = y[i].abs().max(y_new[i].abs()) * self.rtol + self.atol;
            let r = err[i] / sc;
            sum += r * r;
        }
        (sum / n.max(1) as f64).sqrt()
    }

    /// The factor for the next step after a rejected attempt with error norm
    /// `en` (`None`: not finite), for a local error of order `order`.
    pub(crate) fn shrink(en: Option<f64>, order: f64) -> f64 {
        en.map_or(FAC_MIN, |en| {
            (SAFETY * en.powf(-1.0 / order)).clamp(FAC_MIN, 1.0)
        })
    }

    /// The factor for the next step after an accepted one with error norm
    /// `en`, at most `fac_max` (1 right after a rejection: no growth then).
    pub(crate) fn grow(en: f64, order: f64, fac_max: f64) -> f64 {
        if en == 0.0 {
            fac_max
        } else {
            (SAFETY * en.powf(-1.0 / order)).clamp(FAC_MIN, fac_max)
        }
    }

    /// Before an attempt at `t` with step `h`: the budget and the minimum step.
    pub(crate) fn check(&self, t: f64, h: f64, stats: &Stats) -> Result<(), IntegratorError> {
        if stats.steps + stats.rejected >= self.max_steps {
            return Err(IntegratorError::TooManySteps {
                t,
                steps: stats.steps,
            });
        }
        if h < self.h_min {
            return Err(IntegratorError::StepSizeTooSmall {
                t,
                h,
                h_min: self.h_min,
            });
        }
        Ok(())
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
pub(crate) fn observe<const N: usize, T: Real, O>(
    observer: &mut O,
    t: f64,
    y: &State<N, T>,
) -> Result<(), IntegratorError>
where
    O: FnMut(f64, &State<N, T>) -> ControlFlow<()>,
{
    match observer(t, y) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(IntegratorError::Stopped { t }),
    }
}
