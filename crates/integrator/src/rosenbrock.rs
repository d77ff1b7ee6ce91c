//! Linearly implicit (Rosenbrock-W) methods for stiff systems.
//!
//! Explicit methods are limited by the fastest decaying mode (`|lambda| h` below
//! about 2.8 for RK4) even when that mode only relaxes onto a slow motion.
//! A Rosenbrock method solves one linear system with `W = I - gamma h J` per
//! stage instead of iterating, so its step is set by accuracy alone. Both
//! schemes here are W-methods: they keep their order for any `J`, so the
//! system's [`crate::Linearize::linearize`] may approximate.
//!
//! Form and notation: Hairer & Wanner, *Solving Ordinary Differential
//! Equations II*, section IV.7: with `k_i` the stage increments,
//!
//! ```text
//! W k_i = h f(t + alpha_i h, y + sum_{j<i} alpha_ij k_j) + h J sum_{j<i} gamma_ij k_j
//! y(t + h) = y + sum_i b_i k_i            (embedded: b_hat)
//! ```
//!
//! integrated in the transformed variables `u = Gamma k`, which need no
//! products with `J`.

use crate::{
    ErrorControl, IntegratorError, Linearization, Linearize, LinearizeLanes, Method, Real, Run,
    State, Stats, Stepper, Structure, adaptive_steps, check_positive, check_state, fixed_steps,
};
use nalgebra::SMatrix;
use std::ops::ControlFlow;

mod lanes;
pub use lanes::LaneStepObserver;

/// Most stages of a scheme here.
const MAX_STAGES: usize = 4;

/// The Rosenbrock-W schemes of this crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RosenbrockScheme {
    /// ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999, SIAM J. Sci. Comput. 20,
    /// 1456): two stages, order 2 for any `J`, L-stable with the exact one;
    /// embedded first order (linearly implicit Euler). Its error estimate is
    /// unreliable on stiff problems with a fast-moving forcing (Prothero-
    /// Robinson: 0.5 against a tolerance of 1e-3): use ROS34PW2 for error
    /// control there.
    Ros2,
    /// ROS34PW2 (Rang & Angermann 2005, BIT 45, 761): four stages, order 3 as a
    /// W-method, stiffly accurate and L-stable; embedded second order.
    Ros34pw2,
}

/// A scheme in the classical form (module docs), stages `s <= 4`.
struct Classical {
    s: usize,
    gamma: f64,
    alpha: [[f64; MAX_STAGES]; MAX_STAGES],
    /// Off-diagonal `gamma_ij`; the diagonal is `gamma`.
    gam: [[f64; MAX_STAGES]; MAX_STAGES],
    b: [f64; MAX_STAGES],
    b_hat: [f64; MAX_STAGES],
    /// Order of `b` (for the step-size controller: the error is `O(h^order)`).
    order: u32,
}

impl RosenbrockScheme {
    // The coefficients as published (17 digits).
    #[allow(clippy::excessive_precision)]
    fn classical(self) -> Classical {
        match self {
            RosenbrockScheme::Ros2 => {
                let g = 1.0 + std::f64::consts::FRAC_1_SQRT_2;
                // Verwer et al.'s W k2 = f(y + h k1) - 2 k1 is gamma_21 = -2 gamma.
                Classical {
                    s: 2,
                    gamma: g,
                    alpha: [[0.0; 4], [1.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]],
                    gam: [[0.0; 4], [-2.0 * g, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]],
                    b: [0.5, 0.5, 0.0, 0.0],
                    b_hat: [1.0, 0.0, 0.0, 0.0],
                    order: 2,
                }
            }
            RosenbrockScheme::Ros34pw2 => Classical {
                // Rang & Angermann (2005), table of ROS34PW2.
                s: 4,
                gamma: 4.358_665_215_084_590e-1,
                alpha: [
                    [0.0; 4],
                    [8.717_330_430_169_180e-1, 0.0, 0.0, 0.0],
                    [
                        8.445_706_001_536_942e-1,
                        -1.129_906_423_648_418_5e-1,
                        0.0,
                        0.0,
                    ],
                    [0.0, 0.0, 1.0, 0.0],
                ],
                gam: [
                    [0.0; 4],
                    [-8.717_330_430_169_180e-1, 0.0, 0.0, 0.0],
                    [
                        -9.033_805_701_304_408e-1,
                        5.418_067_238_809_533e-2,
                        0.0,
                        0.0,
                    ],
                    [
                        2.421_238_070_609_534_6e-1,
                        -1.223_250_583_904_514_7,
                        5.452_602_553_351_021e-1,
                        0.0,
                    ],
                ],
                b: [
                    2.421_238_070_609_534_6e-1,
                    -1.223_250_583_904_514_7,
                    1.545_260_255_335_102,
                    4.358_665_215_084_590e-1,
                ],
                b_hat: [
                    3.781_090_314_581_937e-1,
                    -9.604_229_221_242_318e-2,
                    0.5,
                    2.179_332_607_542_295e-1,
                ],
                order: 3,
            },
        }
    }
}

/// A scheme in the transformed variables `u_i = sum_{j<=i} gamma_ij k_j`:
///
/// ```text
/// W u_i = gamma h f(t + alpha_i h, y + sum_{j<i} a_ij u_j) + sum_{j<i} c_ij u_j
/// y(t + h) = y + sum_i m_i u_i
/// ```
///
/// with `a = alpha Gamma^-1`, `c = -gamma (Gamma^-1)` below the diagonal,
/// `m = b Gamma^-1`, and the error weights `e = m - b_hat Gamma^-1` (the
/// difference to the embedded solution); derived from [`Classical`] in one place.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tableau {
    s: usize,
    gamma: f64,
    a: [[f64; MAX_STAGES]; MAX_STAGES],
    c: [[f64; MAX_STAGES]; MAX_STAGES],
    /// Stage times `alpha_i = sum_j alpha_ij`.
    t: [f64; MAX_STAGES],
    m: [f64; MAX_STAGES],
    e: [f64; MAX_STAGES],
    order: u32,
}

impl Tableau {
    // Index arithmetic on triangular tables reads best as loops.
    #[allow(clippy::needless_range_loop)]
    fn new(scheme: RosenbrockScheme) -> Self {
        let k = scheme.classical();
        let s = k.s;
        // Gamma^-1 of the lower-triangular Gamma, by forward substitution.
        let mut gi = [[0.0; MAX_STAGES]; MAX_STAGES];
        for i in 0..s {
            gi[i][i] = 1.0 / k.gamma;
            for j in 0..i {
                let mut acc = 0.0;
                for l in j..i {
                    acc += k.gam[i][l] * gi[l][j];
                }
                gi[i][j] = -acc / k.gamma;
            }
        }
        let mut tab = Tableau {
            s,
            gamma: k.gamma,
            a: [[0.0; MAX_STAGES]; MAX_STAGES],
            c: [[0.0; MAX_STAGES]; MAX_STAGES],
            t: [0.0; MAX_STAGES],
            m: [0.0; MAX_STAGES],
            e: [0.0; MAX_STAGES],
            order: k.order,
        };
        for i in 0..s {
            tab.t[i] = k.alpha[i].iter().sum();
            for j in 0..i {
                tab.a[i][j] = (j..i).map(|l| k.alpha[i][l] * gi[l][j]).sum();
                tab.c[i][j] = -k.gamma * gi[i][j];
            }
            tab.m[i] = (i..s).map(|l| k.b[l] * gi[l][i]).sum();
            let m_hat: f64 = (i..s).map(|l| k.b_hat[l] * gi[l][i]).sum();
            tab.e[i] = tab.m[i] - m_hat;
        }
        tab
    }

    /// One step of size `h` from `at` (its Jacobian in `w`): the new state,
    /// the difference to the embedded solution, and where `W` was regular
    /// (per lane: each lane at its own time and step; the states of a lane
    /// with a singular `W` mean nothing).
    #[inline(always)]
    fn step<const N: usize, T: Real, S: LinearizeLanes<N, T> + ?Sized>(
        &self,
        sys: &S,
        at: &Point<'_, N, T>,
        h: T,
        w: &mut WFactor<N, T>,
        stats: &mut Stats,
    ) -> (State<N, T>, State<N, T>, T::Mask) {
        let (t, y) = (at.t, at.y);
        let gh = h * self.gamma;
        let regular = w.factor(at.lin, gh);
        if !T::any(regular) {
            return (*y, State::zeros(), regular);
        }
        let mut u = [State::<N, T>::zeros(); MAX_STAGES];
        let mut y_new = *y;
        let mut err = State::<N, T>::zeros();
        let one = T::one();
        for i in 0..self.s {
            let (done, rest) = u.split_at_mut(i);
            let ui = &mut rest[0];
            if i == 0 {
                *ui = *at.f;
            } else {
                let mut yi = *y;
                for (uj, aij) in done.iter().zip(&self.a[i]) {
                    yi.axpy(T::splat(*aij), uj, one);
                }
                stats.rhs_evals += 1;
                sys.rhs_at(t + h * self.t[i], &yi, ui);
            }
            // u_i = W^-1 (gamma h f_i + sum_j c_ij u_j), in place.
            *ui *= gh;
            for (uj, cij) in done.iter().zip(&self.c[i]) {
                ui.axpy(T::splat(*cij), uj, one);
            }
            w.solve_in_place(ui);
            y_new.axpy(T::splat(self.m[i]), ui, one);
            err.axpy(T::splat(self.e[i]), ui, one);
        }
        (y_new, err, regular)
    }
}

/// Where a step starts: time, state, `f(t, y)` and the linearisation there.
struct Point<'a, const N: usize, T: Real = f64> {
    t: T,
    y: &'a State<N, T>,
    f: &'a State<N, T>,
    lin: &'a Linearization,
}

/// How a [`Rosenbrock`] method chooses its steps.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Control {
    Fixed { dt: f64 },
    Adaptive(ErrorControl),
}

/// A Rosenbrock-W method: a [`RosenbrockScheme`] at a fixed step (on the same
/// grid as [`crate::Rk4`]'s) or with error control (the embedded solution,
/// per component `|err_i| <= atol + rtol max(|y_i|, |y_new_i|)` in the RMS norm,
/// and cubic Hermite output between steps, third order like ROS34PW2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rosenbrock {
    scheme: RosenbrockScheme,
    control: Control,
}

const FAC_MAX: f64 = 5.0;

impl Rosenbrock {
    /// `scheme` at a fixed step `dt` (s).
    pub fn fixed(scheme: RosenbrockScheme, dt: f64) -> Result<Self, IntegratorError> {
        check_positive("dt", dt)?;
        Ok(Self {
            scheme,
            control: Control::Fixed { dt },
        })
    }

    /// `scheme` with error control; steps within `[1e-12, inf)` s and at most
    /// 10^8 of them until changed.
    pub fn adaptive(
        scheme: RosenbrockScheme,
        rtol: f64,
        atol: f64,
    ) -> Result<Self, IntegratorError> {
        Ok(Self {
            scheme,
            control: Control::Adaptive(ErrorControl::new(rtol, atol)?),
        })
    }

    /// Limits the adaptive step to `[h_min, h_max]` s (no effect at a fixed step).
    pub fn with_step_limits(mut self, h_min: f64, h_max: f64) -> Result<Self, IntegratorError> {
        if let Control::Adaptive(ctl) = &mut self.control {
            *ctl = ctl.with_step_limits(h_min, h_max)?;
        }
        Ok(self)
    }

    /// Caps the number of accepted plus rejected adaptive steps (no effect at a fixed step).
    pub fn with_max_steps(mut self, max_steps: u64) -> Self {
        if let Control::Adaptive(ctl) = &mut self.control {
            ctl.max_steps = max_steps.max(1);
        }
        self
    }
}

impl<const N: usize, S: Linearize<N>> Method<N, S> for Rosenbrock {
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
        let tab = Tableau::new(self.scheme);
        let mut w = WFactor::new();
        match self.control {
            Control::Fixed { dt } => fixed_steps(
                dt,
                0,
                grid,
                y0,
                &mut observer,
                on_step,
                stats,
                |t, y, h, st| {
                    let (f, lin) = linearize(sys, t, y, &mut w, st);
                    let at = Point {
                        t,
                        y,
                        f: &f,
                        lin: &lin,
                    };
                    let (y_new, _, regular) = tab.step(sys, &at, h, &mut w, st);
                    if regular {
                        Ok(y_new)
                    } else {
                        Err(IntegratorError::SingularMatrix { t, h })
                    }
                },
                check_state,
            ),
            Control::Adaptive(ctl) => {
                let mut stepper = RosenbrockStepper {
                    tab,
                    sys,
                    w,
                    f0: State::zeros(),
                    lin: Linearization {
                        stiff: 0,
                        structure: Structure::Dense,
                        rhs_evals: 0,
                    },
                    last: None,
                };
                adaptive_steps(
                    &ctl,
                    sys.controlled(),
                    &mut stepper,
                    grid,
                    y0,
                    &mut observer,
                    on_step,
                    stats,
                )
            }
        }
    }
}

/// An adaptive Rosenbrock step in progress: `f` and the Jacobian at the start
/// of the step (a rejected attempt keeps both and refactors only), and the
/// data of the last accepted step for cubic Hermite output.
struct RosenbrockStepper<'a, const N: usize, S> {
    tab: Tableau,
    sys: &'a S,
    w: WFactor<N>,
    f0: State<N>,
    lin: Linearization,
    /// `(t0, h, y0, f0, y1, f1)` of the last accepted step.
    last: Option<(f64, f64, State<N>, State<N>, State<N>, State<N>)>,
}

impl<const N: usize, S: Linearize<N>> Stepper<N> for RosenbrockStepper<'_, N, S> {
    const FAC_MAX: f64 = FAC_MAX;

    fn error_order(&self) -> f64 {
        // The embedded solution is one order below the scheme's: the
        // difference is O(h^order) (3 for ROS34PW2, 2 for ROS2).
        f64::from(self.tab.order)
    }

    fn initial_step(&mut self, t0: f64, y0: &State<N>, span: f64, stats: &mut Stats) -> f64 {
        (self.f0, self.lin) = linearize(self.sys, t0, y0, &mut self.w, stats);
        first_step(span)
    }

    fn attempt(
        &mut self,
        t: f64,
        y: &State<N>,
        h: f64,
        stats: &mut Stats,
    ) -> Result<(State<N>, State<N>), IntegratorError> {
        let at = Point {
            t,
            y,
            f: &self.f0,
            lin: &self.lin,
        };
        match self.tab.step(self.sys, &at, h, &mut self.w, stats) {
            (y_new, err, true) => Ok((y_new, err)),
            // A singular W at this step size: a smaller step may do.
            (_, _, false) => Ok((State::repeat(f64::NAN), State::repeat(f64::NAN))),
        }
    }

    fn accept(
        &mut self,
        (t, h): (f64, f64),
        y: &State<N>,
        y_new: &State<N>,
        dense: bool,
        stats: &mut Stats,
    ) {
        // f and J at the end start the next step (and end the interpolant).
        let f_old = self.f0;
        (self.f0, self.lin) = linearize(self.sys, t + h, y_new, &mut self.w, stats);
        self.last = dense.then_some((t, h, *y, f_old, *y_new, self.f0));
    }

    fn interpolate(&self, t: f64) -> State<N> {
        match &self.last {
            Some((t0, h, y0, f0, y1, f1)) => hermite(*t0, *h, y0, f0, y1, f1, t),
            // Only called after an accept that prepared the interpolant.
            None => State::repeat(f64::NAN),
        }
    }
}

/// The first adaptive step over a span of `span` s: well inside the
/// fastest relaxation; the controller grows it by up to [`FAC_MAX`] per step.
fn first_step(span: f64) -> f64 {
    (1e-4 * span).min(1e-3)
}

/// `f(t, y)` and the Jacobian (into `w`), counted in `stats`.
fn linearize<const N: usize, S: Linearize<N>>(
    sys: &S,
    t: f64,
    y: &State<N>,
    w: &mut WFactor<N>,
    stats: &mut Stats,
) -> (State<N>, Linearization) {
    let (f, lin) = sys.rhs_and_linearize(t, y, &mut w.jac);
    stats.rhs_evals += 1 + lin.rhs_evals;
    stats.linearizations += 1;
    (f, lin)
}

/// Cubic Hermite interpolation on `[t0, t0 + h]` from the end values and slopes.
#[inline(always)]
fn hermite<const N: usize>(
    t0: f64,
    h: f64,
    y0: &State<N>,
    f0: &State<N>,
    y1: &State<N>,
    f1: &State<N>,
    t: f64,
) -> State<N> {
    let s = ((t - t0) / h).clamp(0.0, 1.0);
    let s2 = s * s;
    let s3 = s2 * s;
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    y0 * h00 + f0 * (h10 * h) + y1 * h01 + f1 * (h11 * h)
}

/// The iteration matrix `W = I - c J` of a linearly implicit method, factorised
/// in place on the implicit block that [`Linearize::linearize`] wrote (`W` is
/// the identity on the other components), exploiting its [`Structure`]: dense
/// LU with partial pivoting, or for [`Structure::Arrow`] the LU of the Schur
/// complement on the dense part. On the stack, allocation-free.
///
/// Generic over the scalar: in lanes, every lane is factorised as it would
/// be alone (its own pivots), and a skipped zero is skipped only where it
/// is zero in every lane (adding a zero product changes no value).
#[derive(Debug, Clone, PartialEq)]
pub struct WFactor<const N: usize, T: Real = f64> {
    /// `J`, as [`Linearize::linearize`] wrote it; kept, so that a new step
    /// size needs a new factorisation but no new Jacobian.
    jac: SMatrix<T, N, N>,
    /// `W`, with the factors of its dense part, after [`WFactor::factor`].
    lu: SMatrix<T, N, N>,
    /// The dense part's row order, per lane (row indices, exact as numbers).
    perm: [T; N],
    /// Implicit components.
    k: usize,
    /// Dense part and end of the diagonal part (both `k` for a dense block).
    d0: usize,
    d1: usize,
    /// `1 / W_ii` on the diagonal part and the tail; `1 / U_ii` of the
    /// dense part's LU.
    inv_diag: State<N, T>,
    /// For each tail column, the span of rows in `[0, d1)` where `W` is
    /// nonzero in some lane.
    tail_rows: [(usize, usize); N],
}

impl<const N: usize, T: Real> Default for WFactor<N, T> {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether `v` is nonzero in some lane.
#[inline(always)]
fn some_nonzero<T: Real>(v: T) -> bool {
    T::any(T::not(v.eq(T::zero())))
}

/// Per lane: `v` finite and nonzero.
#[inline(always)]
fn regular<T: Real>(v: T) -> T::Mask {
    T::and(v.abs().lt(T::splat(f64::INFINITY)), T::not(v.eq(T::zero())))
}

impl<const N: usize, T: Real> WFactor<N, T> {
    /// Empty scratch space.
    pub fn new() -> Self {
        Self {
            jac: SMatrix::zeros(),
            lu: SMatrix::zeros(),
            perm: [T::zero(); N],
            k: 0,
            d0: 0,
            d1: 0,
            inv_diag: State::zeros(),
            tail_rows: [(0, 0); N],
        }
    }

    /// The buffer [`Linearize::linearize`] writes the Jacobian into.
    pub fn jacobian_mut(&mut self) -> &mut SMatrix<T, N, N> {
        &mut self.jac
    }

    /// Turns the Jacobian `J` written for `lin` into the factors of `I - c J`;
    /// per lane, false where that matrix is singular or not finite (for
    /// `f64`, one `bool`). The structure is trusted (re-checked by
    /// [`Linearization::holds`] in debug builds of one lane).
    #[inline(always)]
    pub fn factor(&mut self, lin: &Linearization, c: T) -> T::Mask {
        let k = lin.stiff.min(N);
        let (d0, d1) = match lin.structure {
            Structure::Dense => (k, k),
            Structure::Arrow { dense, diagonal } => {
                let d0 = dense.min(k);
                (d0, (d0 + diagonal).min(k))
            }
        };
        self.k = k;
        self.d0 = d0;
        self.d1 = d1;
        let jac = self.jac.as_slice(); // column-major: jac[i + N j]
        debug_assert!(
            T::LANES > 1
                || lin.holds(&SMatrix::<f64, N, N>::from_fn(
                    |i, j| self.jac[(i, j)].lane(0)
                )),
            "the Jacobian does not have the structure its system promised"
        );
        // W = I - c J on the entries the structure allows: a dense column
        // has rows [0, d1), a diagonal-part column rows [0, d0) and its
        // diagonal, a tail column rows [0, d1) and its diagonal. A tail
        // column's nonzero rows are narrowed to their span for the solves.
        let a = self.lu.as_mut_slice();
        for j in 0..k {
            let rows = if j < d0 || j >= d1 { d1 } else { d0 };
            let col = &mut a[N * j..N * j + rows];
            for (v, x) in col.iter_mut().zip(&jac[N * j..N * j + rows]) {
                *v = -c * *x;
            }
            if j >= d0 {
                a[j + N * j] = -c * jac[j + N * j];
            }
            a[j + N * j] += T::one();
            if j >= d1 {
                let col = &a[N * j..N * j + d1];
                let lo = col.iter().position(|&v| some_nonzero(v)).unwrap_or(d1);
                let hi = col
                    .iter()
                    .rposition(|&v| some_nonzero(v))
                    .map_or(lo, |i| i + 1);
                self.tail_rows[j] = (lo, hi);
            }
        }
        let mut ok = T::mask_from_fn(|_| true);
        for i in d0..k {
            let w = a[i + N * i];
            ok = T::and(ok, regular(w));
            self.inv_diag[i] = T::one() / w;
        }
        if !T::any(ok) {
            return ok;
        }
        // Schur complement on the dense part: S = W00 - W01 D^-1 W10 (the
        // tail rows are diagonal, so the tail does not enter it).
        for j in 0..d0 {
            for l in d0..d1 {
                let t = a[l + N * j] * self.inv_diag[l];
                if some_nonzero(t) {
                    let (head, rest) = a.split_at_mut(N * l);
                    let wl = &rest[..d0];
                    for (s, w) in head[N * j..N * j + d0].iter_mut().zip(wl) {
                        *s -= *w * t;
                    }
                }
            }
        }
        ok = T::and(ok, lu_in_place::<N, T>(a, &mut self.perm, d0));
        if !T::any(ok) {
            return ok;
        }
        for i in 0..d0 {
            self.inv_diag[i] = T::one() / a[i + N * i];
        }
        ok
    }

    /// Solves `W x = b` with the factors of [`WFactor::factor`].
    pub fn solve(&self, b: &State<N, T>) -> State<N, T> {
        let mut x = *b;
        self.solve_in_place(&mut x);
        x
    }

    /// [`WFactor::solve`], overwriting `b` with `x`.
    #[inline(always)]
    pub fn solve_in_place(&self, b: &mut State<N, T>) {
        let (k, d0, d1) = (self.k, self.d0, self.d1);
        let a = self.lu.as_slice();
        let xs = b.as_mut_slice();
        // Tail: its rows are diagonal; then move it to the right-hand side.
        for j in d1..k {
            xs[j] *= self.inv_diag[j];
            let xj = xs[j];
            let (lo, hi) = self.tail_rows[j];
            if some_nonzero(xj) {
                axpy(&mut xs[lo..hi], &a[N * j + lo..N * j + hi], -xj);
            }
        }
        // Diagonal part: b0 - W01 D^-1 b1 for the Schur system.
        for l in d0..d1 {
            let yl = xs[l] * self.inv_diag[l];
            if some_nonzero(yl) {
                axpy(&mut xs[..d0], &a[N * l..N * l + d0], -yl);
            }
        }
        lu_solve_in_place::<N, T>(a, &self.perm, &self.inv_diag, d0, xs);
        // Back to the diagonal part: x1 = D^-1 (b1 - W10 x0).
        let (x0, rest) = xs.split_at_mut(d0);
        let x1 = &mut rest[..d1 - d0];
        for (j, xj) in x0.iter().enumerate() {
            axpy(x1, &a[N * j + d0..N * j + d1], -*xj);
        }
        for (v, inv) in x1.iter_mut().zip(&self.inv_diag.as_slice()[d0..d1]) {
            *v *= *inv;
        }
    }
}

/// `y += alpha x`.
#[inline(always)]
fn axpy<T: Real>(y: &mut [T], x: &[T], alpha: T) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * *xi;
    }
}

/// Swaps lane `lane` of `a[i]` and `a[j]`.
#[inline(always)]
fn swap_lane<T: Real>(a: &mut [T], i: usize, j: usize, lane: usize) {
    let (x, y) = (a[i].lane(lane), a[j].lane(lane));
    a[i].set_lane(lane, y);
    a[j].set_lane(lane, x);
}

/// LU with partial pivoting of the leading `k x k` block of the column-major
/// `N x N` matrix `a`, in place, each lane with its own pivots; `perm`
/// receives the row order. Per lane, false if singular.
#[inline(always)]
fn lu_in_place<const N: usize, T: Real>(a: &mut [T], perm: &mut [T; N], k: usize) -> T::Mask {
    for (i, p) in perm.iter_mut().enumerate() {
        *p = T::splat(i as f64);
    }
    let mut ok = T::mask_from_fn(|_| true);
    for j in 0..k {
        // The first row of largest |a_rj|, lane by lane.
        let mut best = a[j + N * j].abs();
        let mut p = T::splat(j as f64);
        for r in j + 1..k {
            let v = a[r + N * j].abs();
            let m = v.gt(best);
            best = T::select(m, v, best);
            p = T::select(m, T::splat(r as f64), p);
        }
        let pivot = T::from_fn(|l| a[p.lane(l) as usize + N * j].lane(l));
        ok = T::and(ok, regular(pivot));
        if !T::any(ok) {
            return ok;
        }
        for l in 0..T::LANES {
            let pl = p.lane(l) as usize;
            if pl != j {
                for c in 0..k {
                    swap_lane(a, pl + N * c, j + N * c, l);
                }
                swap_lane(perm, pl, j, l);
            }
        }
        let (left, right) = a.split_at_mut(N * (j + 1));
        let lcol = &mut left[N * j + j + 1..N * j + k];
        let inv = T::one() / pivot;
        for v in lcol.iter_mut() {
            *v *= inv;
        }
        for c in 0..k - j - 1 {
            let col = &mut right[N * c..N * c + k];
            let u = col[j];
            if some_nonzero(u) {
                for (x, l) in col[j + 1..].iter_mut().zip(lcol.iter()) {
                    *x -= *l * u;
                }
            }
        }
    }
    ok
}

/// Solves with the factors of [`lu_in_place`] on the leading `k` entries of
/// `x`; `inv_u` holds the reciprocals of `U`'s diagonal (no divisions here).
#[inline(always)]
fn lu_solve_in_place<const N: usize, T: Real>(
    a: &[T],
    perm: &[T; N],
    inv_u: &State<N, T>,
    k: usize,
    x: &mut [T],
) {
    let mut b = [T::zero(); N];
    b[..k].copy_from_slice(&x[..k]);
    for i in 0..k {
        x[i] = T::from_fn(|l| b[perm[i].lane(l) as usize].lane(l));
    }
    for j in 0..k {
        let xj = x[j];
        axpy(&mut x[j + 1..k], &a[N * j + j + 1..N * j + k], -xj);
    }
    for j in (0..k).rev() {
        x[j] *= inv_u[j];
        let xj = x[j];
        axpy(&mut x[..j], &a[N * j..N * j + j], -xj);
    }
}
