//! The Dormand-Prince 5(4) embedded pair with Hairer's 4th-order dense output.
//!
//! Coefficients: Dormand & Prince (1980), J. Comput. Appl. Math. 6:19; dense
//! output and step-size heuristics after Hairer, Norsett & Wanner, *Solving
//! Ordinary Differential Equations I*, section II.4-II.6 (code DOPRI5).

use crate::{
    ErrorControl, IntegratorError, Method, OdeSystem, Run, State, Stats, Stepper, adaptive_steps,
};
use std::ops::ControlFlow;

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error estimate: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's contd5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

const FAC_MAX: f64 = 10.0;

/// Adaptive Dormand-Prince 5(4) with error control per component,
/// `|err_i| <= atol + rtol * max(|y_i|, |y_new_i|)` in the RMS norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DormandPrince54 {
    ctl: ErrorControl,
}

impl DormandPrince54 {
    /// A solver with relative and absolute tolerances; `h_max` = infinity,
    /// `h_min` = 1e-12 s, `max_steps` = 10^8 until changed.
    pub fn new(rtol: f64, atol: f64) -> Result<Self, IntegratorError> {
        Ok(Self {
            ctl: ErrorControl::new(rtol, atol)?,
        })
    }

    /// Limits the step size to `[h_min, h_max]` seconds.
    pub fn with_step_limits(mut self, h_min: f64, h_max: f64) -> Result<Self, IntegratorError> {
        self.ctl = self.ctl.with_step_limits(h_min, h_max)?;
        Ok(self)
    }

    /// Caps the number of accepted plus rejected steps.
    pub fn with_max_steps(mut self, max_steps: u64) -> Self {
        self.ctl.max_steps = max_steps.max(1);
        self
    }

    /// Relative tolerance.
    pub fn rtol(&self) -> f64 {
        self.ctl.rtol
    }

    /// Absolute tolerance.
    pub fn atol(&self) -> f64 {
        self.ctl.atol
    }

    /// Hairer's initial step estimate (HNW I, II.4).
    fn initial_step<const N: usize, S: OdeSystem<N>>(
        &self,
        sys: &S,
        t0: f64,
        y0: &State<N>,
        f0: &State<N>,
        span: f64,
        stats: &mut Stats,
    ) -> f64 {
        let zero = State::<N>::zeros();
        // The norm of the error control (over the controlled components), so
        // that states the system leaves uncontrolled do not set the first step.
        let c = sys.controlled();
        let d0 = self.ctl.norm(c, y0, y0, y0);
        let d1 = self.ctl.norm(c, y0, y0, f0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        }
        .min(span);
        let y1 = y0 + f0 * h0;
        let f1 = sys.rhs(t0 + h0, &y1);
        stats.rhs_evals += 1;
        let d2 = self.ctl.norm(c, y0, &zero, &(f1 - f0)) / h0;
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dmax).powf(1.0 / 5.0)
        };
        (100.0 * h0).min(h1).min(self.ctl.h_max).max(self.ctl.h_min)
    }
}

/// The data of one accepted step needed for dense output.
struct Dense<const N: usize> {
    t: f64,
    h: f64,
    r1: State<N>,
    r2: State<N>,
    r3: State<N>,
    r4: State<N>,
    r5: State<N>,
}

impl<const N: usize> Dense<N> {
    fn eval(&self, t: f64) -> State<N> {
        let s = ((t - self.t) / self.h).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        self.r1 + (self.r2 + (self.r3 + (self.r4 + self.r5 * s1) * s) * s1) * s
    }
}

/// A Dormand-Prince step in progress: the system, the FSAL slope at the start
/// and the stages of the last attempt.
struct DopriStepper<'a, const N: usize, S> {
    method: &'a DormandPrince54,
    sys: &'a S,
    /// `f` at the start of the step.
    k1: State<N>,
    /// Stages 3 to 7 of the last attempt.
    k: [State<N>; 5],
    dense: Option<Dense<N>>,
}

impl<const N: usize, S: OdeSystem<N>> Stepper<N> for DopriStepper<'_, N, S> {
    const FAC_MAX: f64 = FAC_MAX;

    fn error_order(&self) -> f64 {
        // The difference to the embedded 4th-order solution: O(h^5).
        5.0
    }

    fn initial_step(&mut self, t0: f64, y0: &State<N>, span: f64, stats: &mut Stats) -> f64 {
        self.k1 = self.sys.rhs(t0, y0);
        stats.rhs_evals += 1;
        self.method
            .initial_step(self.sys, t0, y0, &self.k1, span, stats)
    }

    fn attempt(
        &mut self,
        t: f64,
        y: &State<N>,
        h: f64,
        stats: &mut Stats,
    ) -> Result<(State<N>, State<N>), IntegratorError> {
        let (sys, k1) = (self.sys, self.k1);
        let k2 = sys.rhs(t + C2 * h, &(y + k1 * (h * A21)));
        let k3 = sys.rhs(t + C3 * h, &(y + (k1 * A31 + k2 * A32) * h));
        let k4 = sys.rhs(t + C4 * h, &(y + (k1 * A41 + k2 * A42 + k3 * A43) * h));
        let k5 = sys.rhs(
            t + C5 * h,
            &(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
        );
        let k6 = sys.rhs(
            t + h,
            &(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
        );
        let y_new = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
        let k7 = sys.rhs(t + h, &y_new);
        stats.rhs_evals += 6;
        let err = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
        self.k = [k3, k4, k5, k6, k7];
        Ok((y_new, err))
    }

    fn accept(
        &mut self,
        (t, h): (f64, f64),
        y: &State<N>,
        y_new: &State<N>,
        dense: bool,
        _stats: &mut Stats,
    ) {
        let (k1, [k3, k4, k5, k6, k7]) = (self.k1, self.k);
        self.dense = dense.then(|| {
            let ydiff = y_new - y;
            let bspl = k1 * h - ydiff;
            Dense {
                t,
                h,
                r1: *y,
                r2: ydiff,
                r3: bspl,
                r4: ydiff - k7 * h - bspl,
                r5: (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
            }
        });
        self.k1 = k7;
    }

    fn interpolate(&self, t: f64) -> State<N> {
        // Only called after an accept that prepared the interpolant.
        self.dense
            .as_ref()
            .map_or(State::repeat(f64::NAN), |d| d.eval(t))
    }
}

impl<const N: usize, S: OdeSystem<N>> Method<N, S> for DormandPrince54 {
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
        let mut stepper = DopriStepper {
            method: self,
            sys,
            k1: State::zeros(),
            k: [State::zeros(); 5],
            dense: None,
        };
        adaptive_steps(
            &self.ctl,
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
