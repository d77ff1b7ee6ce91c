//! The adaptive Rosenbrock method in lanes: `T::LANES` runs stepped in
//! lockstep, each with steps of its own (its own time, step size, error
//! norm, acceptance and output), so that each lane does what its run alone
//! does ([`crate::adaptive_steps`] with [`super::RosenbrockStepper`]), to
//! the bit: the step ([`super::Tableau::step`]) and the factorisation
//! ([`WFactor`]) are the same generic code for one lane and for many, and
//! the per-lane control below repeats the scalar loop's decisions in its
//! order. docs/decisions.md ("The Rosenbrock solver in lanes") says why
//! steps are per lane and not one for all.

use super::{Control, Point, Tableau, first_step, hermite};
use crate::{
    ErrorControl, IntegratorError, LaneEnd, LinearizeLanes, OutputGrid, Real, Rosenbrock, State,
    Stats, WFactor, check_finite, check_state,
};
use nalgebra::SMatrix;
use std::ops::ControlFlow;

/// Called after every accepted step of a lane: `(lane, t0, t1, y1, within)`
/// as a [`crate::StepObserver`] of that lane's run.
pub type LaneStepObserver<'a, const N: usize> =
    &'a mut dyn FnMut(usize, f64, f64, &State<N>, &dyn Fn(f64) -> State<N>);

/// One lane's part of the scalar loop's variables.
struct Lane {
    t: f64,
    h: f64,
    last_rejected: bool,
    k_out: u64,
    stats: Stats,
    end: Option<Result<(), IntegratorError>>,
}

impl Lane {
    fn active(&self) -> bool {
        self.end.is_none()
    }
}

/// Lane `l` of a state in lanes.
#[inline(always)]
fn lane_of<const N: usize, T: Real>(y: &State<N, T>, l: usize) -> State<N> {
    State::<N>::from_fn(|r, _| y[r].lane(l))
}

impl Rosenbrock {
    /// Integrates `T::LANES` runs of `sys` (adaptive only), each as
    /// [`crate::Method::integrate_run`] would integrate it alone: the same
    /// steps, outputs and [`LaneEnd`] (result and statistics), lane for
    /// lane. `observer(lane, t, y)` sees lane `lane` at each of its grid
    /// times, in order; a break ends that lane
    /// ([`IntegratorError::Stopped`]), as does its own failure; the others
    /// go on. `on_step` is called after every accepted step of a lane. The
    /// lanes step together until the last has ended.
    ///
    /// Refused at a fixed step (fixed-step lanes in lockstep are
    /// [`crate::Rk4::integrate_lanes`]'s).
    #[inline(always)]
    pub fn integrate_lanes<const N: usize, T: Real, S: LinearizeLanes<N, T>>(
        &self,
        sys: &S,
        grid: &OutputGrid,
        y0: State<N, T>,
        mut observer: impl FnMut(usize, f64, &State<N>) -> ControlFlow<()>,
        mut on_step: Option<LaneStepObserver<'_, N>>,
    ) -> Result<Vec<LaneEnd>, IntegratorError> {
        let Control::Adaptive(ctl) = self.control else {
            return Err(IntegratorError::InvalidSetting {
                name: "lanes",
                value: T::LANES as f64,
                rule: "the Rosenbrock method runs in lanes only with error control",
            });
        };
        let tab = Tableau::new(self.scheme);
        let order = f64::from(tab.order);
        let controlled = sys.controlled_components();
        let t_end = grid.t_end();
        let t0 = grid.t0();
        check_finite("t0", t0)?;
        let tiny = 1e-12 * (t_end - t0).abs().max(1.0);
        let mut lanes: Vec<Lane> = (0..T::LANES)
            .map(|_| Lane {
                t: t0,
                h: 0.0,
                last_rejected: false,
                k_out: 1,
                stats: Stats::default(),
                end: None,
            })
            .collect();
        let mut y = y0;
        for (l, lane) in lanes.iter_mut().enumerate() {
            let yl = lane_of(&y, l);
            if let Err(e) = check_state(t0, &yl) {
                lane.end = Some(Err(e));
            } else if observer(l, t0, &yl).is_break() {
                lane.end = Some(Err(IntegratorError::Stopped { t: t0 }));
            } else if grid.len() == 1 {
                lane.end = Some(Ok(()));
            }
        }
        let mut w = WFactor::<N, T>::new();
        // The Jacobian at the end of an attempt, for the lanes that accept it.
        let mut jac_new: Box<SMatrix<T, N, N>> = Box::new(SMatrix::zeros());
        let (mut f0, lin) = sys.rhs_and_linearize_at(T::splat(t0), &y, w.jacobian_mut());
        let h_first = first_step(t_end - t0).clamp(ctl.h_min, ctl.h_max);
        for lane in lanes.iter_mut().filter(|l| l.active()) {
            lane.stats.rhs_evals += 1 + lin.rhs_evals;
            lane.stats.linearizations += 1;
            lane.h = h_first;
        }
        let mut accepted = vec![false; T::LANES];
        let mut norms = vec![f64::NAN; T::LANES];
        let mut step_stats = Stats::default();
        while lanes.iter().any(Lane::active) {
            for (l, lane) in lanes.iter_mut().enumerate() {
                if !lane.active() {
                    continue;
                }
                if lane.t >= t_end - tiny {
                    lane.end = Some(finish(&mut observer, grid, l, lane, &lane_of(&y, l)));
                    continue;
                }
                if let Err(e) = ctl.check(lane.t, lane.h, &lane.stats) {
                    lane.end = Some(Err(e));
                    continue;
                }
                // Do not leave a sliver before t_end.
                if lane.t + 1.01 * lane.h >= t_end {
                    lane.h = t_end - lane.t;
                }
            }
            if !lanes.iter().any(Lane::active) {
                break;
            }
            let t = T::from_fn(|l| lanes[l].t);
            let h = T::from_fn(|l| lanes[l].h);
            let at = Point {
                t,
                y: &y,
                f: &f0,
                lin: &lin,
            };
            let (y_new, err, regular) = tab.step(sys, &at, h, &mut w, &mut step_stats);
            let norm = ctl.norm(controlled, &y, &y_new, &err);
            let mut finite = T::mask_from_fn(|_| true);
            for v in y_new.iter() {
                finite = T::and(finite, v.abs().lt(T::splat(f64::INFINITY)));
            }
            for (l, lane) in lanes.iter_mut().enumerate() {
                accepted[l] = false;
                if !lane.active() {
                    continue;
                }
                // A singular W at this step size: a smaller step may do.
                let ok_w = T::mask_lane(regular, l);
                if ok_w {
                    lane.stats.rhs_evals += tab.s as u64 - 1;
                }
                let en = if ok_w { norm.lane(l) } else { f64::NAN };
                let ok = en.is_finite() && ok_w && T::mask_lane(finite, l);
                if ok && en <= 1.0 {
                    accepted[l] = true;
                    norms[l] = en;
                } else {
                    lane.stats.rejected += 1;
                    lane.h *= ErrorControl::shrink(ok.then_some(en), order);
                    lane.last_rejected = true;
                }
            }
            if !accepted.iter().any(|a| *a) {
                continue;
            }
            // f and J at the end start the next step (and end the interpolant).
            let t_new = T::from_fn(|l| {
                let lane = &lanes[l];
                if lane.h == t_end - lane.t {
                    t_end
                } else {
                    lane.t + lane.h
                }
            });
            let (f_new, lin_new) = sys.rhs_and_linearize_at(t_new, &y_new, &mut jac_new);
            debug_assert_eq!(lin_new, lin, "the linearisation's structure changed");
            let take = T::mask_from_fn(|l| accepted[l]);
            let k = lin.stiff.min(N);
            let jac = w.jacobian_mut();
            for c in 0..k {
                for r in 0..k {
                    jac[(r, c)] = T::select(take, jac_new[(r, c)], jac[(r, c)]);
                }
            }
            for (l, lane) in lanes.iter_mut().enumerate() {
                if !accepted[l] {
                    continue;
                }
                lane.stats.rhs_evals += 1 + lin_new.rhs_evals;
                lane.stats.linearizations += 1;
                let (t_l, h_l, t_new_l) = (lane.t, lane.h, t_new.lane(l));
                let (yl, fl) = (lane_of(&y, l), lane_of(&f0, l));
                let (ynl, fnl) = (lane_of(&y_new, l), lane_of(&f_new, l));
                let within = |s: f64| hermite(t_l, h_l, &yl, &fl, &ynl, &fnl, s);
                if let Some(f) = on_step.as_mut() {
                    f(l, t_l, t_new_l, &ynl, &within);
                }
                while lane.k_out < grid.len() && grid.time(lane.k_out) <= t_new_l + tiny {
                    let to = grid.time(lane.k_out);
                    let yo = if to >= t_new_l { ynl } else { within(to) };
                    if observer(l, to, &yo).is_break() {
                        lane.end = Some(Err(IntegratorError::Stopped { t: to }));
                        break;
                    }
                    lane.k_out += 1;
                }
                if !lane.active() {
                    continue;
                }
                lane.stats.steps += 1;
                lane.t = t_new_l;
                let fac_max = if lane.last_rejected {
                    1.0
                } else {
                    super::FAC_MAX
                };
                lane.h = (h_l * ErrorControl::grow(norms[l], order, fac_max)).min(ctl.h_max);
                lane.last_rejected = false;
            }
            y = State::from_fn(|r, _| T::select(take, y_new[r], y[r]));
            f0 = State::from_fn(|r, _| T::select(take, f_new[r], f0[r]));
        }
        Ok(lanes
            .into_iter()
            .map(|lane| LaneEnd {
                result: lane.end.unwrap_or(Ok(())),
                stats: lane.stats,
            })
            .collect())
    }
}

/// The scalar loop's end for a lane that reached `t_end`: its state
/// checked, and any grid point left (rounding at `t_end`) given it.
#[inline(always)]
fn finish<const N: usize>(
    observer: &mut impl FnMut(usize, f64, &State<N>) -> ControlFlow<()>,
    grid: &OutputGrid,
    l: usize,
    lane: &mut Lane,
    y: &State<N>,
) -> Result<(), IntegratorError> {
    check_state(lane.t, y)?;
    while lane.k_out < grid.len() {
        let to = grid.time(lane.k_out);
        if observer(l, to, y).is_break() {
            return Err(IntegratorError::Stopped { t: to });
        }
        lane.k_out += 1;
    }
    Ok(())
}
