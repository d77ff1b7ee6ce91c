//! Runs of several models under one motor pattern in SIMD lanes
//! ([`mill_model::model::MillLanes`]; RK4 in lockstep, or the adaptive
//! Rosenbrock method with steps of its own per lane): each lane recorded
//! by its own [`Recorder`], so that each outcome is the one its run alone
//! gives ([`crate::simulate::run`]), to the bit.

use crate::SimError;
use crate::simulate::{Cycles, Recorder, RunOptions, RunOutcome, output_grid};
use integrator::{AnyMethod, F64s, LaneEnd, Real, Rk4, Rosenbrock};
use mill_model::model::{
    Drives, IntegratorKind, MillLanes, MillLanesSystem, MillModel, MillState, lane_state,
};
use mill_model::run_config::RunConfig;
use std::ops::ControlFlow;

/// Whether runs under these settings can share lanes: one output grid, and
/// RK4 at one step or the adaptive Rosenbrock method with one error
/// control (tolerances, step limits and budget). The models must also fit
/// [`MillLanes::new`].
pub fn lanes_fit(cfgs: &[&RunConfig]) -> bool {
    let Some(first) = cfgs.first() else {
        return false;
    };
    let method = first.method().ok();
    matches!(
        first.solver.integrator,
        IntegratorKind::Rk4 | IntegratorKind::Rosenbrock
    ) && cfgs.iter().all(|c| {
        c.solver.integrator == first.solver.integrator
            && c.method().ok() == method
            && c.solver.output_step == first.solver.output_step
    })
}

/// The lane width the sweeps run at: 4 f64, an AVX2 register (8 measured
/// slower here; docs/performance.md).
pub const LANES: usize = 4;

/// [`run_lanes`] at [`LANES`], not generic: the lanes' model and RK4 are
/// compiled for it once, here, instead of in every crate that runs them.
pub fn run_four(
    models: &[&MillModel; LANES],
    cfgs: &[&RunConfig; LANES],
    drives: &[&Drives; LANES],
    cycle_starts: &[&[f64]; LANES],
    opts: &RunOptions,
) -> Result<Vec<Result<RunOutcome, SimError>>, SimError> {
    run_lanes(models, cfgs, drives, cycle_starts, opts)
}

/// [`crate::simulate::run`] of `L` models (with their run settings), lane
/// `i` under the motor input `drives[i]` with its cycles starting at
/// `cycle_starts[i]` (the same input may serve every lane), in lanes: the
/// outcomes in the models' order, each the outcome its run alone gives.
/// Refused (an error, nothing run) when the settings or the models cannot
/// share lanes ([`lanes_fit`],
/// [`MillLanes::new`]); a run that fails or diverges is that lane's error
/// or divergence only.
pub fn run_lanes<const L: usize>(
    models: &[&MillModel; L],
    cfgs: &[&RunConfig; L],
    drives: &[&Drives; L],
    cycle_starts: &[&[f64]; L],
    opts: &RunOptions,
) -> Result<Vec<Result<RunOutcome, SimError>>, SimError> {
    if !lanes_fit(cfgs) {
        return Err(mill_model::config::invalid(
            "run settings",
            "solver",
            "",
            "runs share lanes only on one output grid, with RK4 at one step or the \
             Rosenbrock method at one error control",
        )
        .into());
    }
    let lanes = MillLanes::new(models, "runs in lanes")?;
    let mut recorders = (0..L)
        .map(|i| {
            Recorder::new(
                models[i],
                cfgs[i],
                Cycles::Starts(cycle_starts[i].to_vec()),
                opts,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let grid = output_grid(cfgs[0], opts)?;
    let system = lanes.system_each(*drives);
    let ends = integrate(
        &cfgs[0].method()?,
        &system,
        &grid,
        lanes.rest_state(),
        &mut recorders,
    )
    .map_err(|source| SimError::Grid {
        context: "solver".into(),
        source,
    })?;
    Ok(recorders
        .into_iter()
        .zip(ends)
        .map(|(rec, end)| rec.finish(end.result, end.stats, &mut |_| {}))
        .collect())
}

/// The lanes integrated by `method` (RK4 or Rosenbrock, as [`lanes_fit`]
/// admits), each recorded by its recorder.
fn integrate<const L: usize>(
    method: &AnyMethod,
    system: &MillLanesSystem<'_, L>,
    grid: &integrator::OutputGrid,
    y0: MillState<F64s<L>>,
    recorders: &mut [Recorder<'_>],
) -> Result<Vec<LaneEnd>, integrator::IntegratorError> {
    match method {
        AnyMethod::Rk4(rk4) => Ok(rk4_lanes(rk4, system, grid, y0, recorders)),
        AnyMethod::Rosenbrock(ros) => rosenbrock_lanes(ros, system, grid, y0, recorders),
        // lanes_fit admits no other method.
        AnyMethod::DormandPrince54(_) => Err(integrator::IntegratorError::InvalidSetting {
            name: "lanes",
            value: L as f64,
            rule: "runs in lanes are integrated by RK4 or the Rosenbrock method",
        }),
    }
}

/// RK4 in lockstep, each lane recorded by its recorder.
fn rk4_lanes<const L: usize>(
    rk4: &Rk4,
    system: &MillLanesSystem<'_, L>,
    grid: &integrator::OutputGrid,
    y0: MillState<F64s<L>>,
    recorders: &mut [Recorder<'_>],
) -> Vec<LaneEnd> {
    let recs = std::cell::RefCell::new(recorders);
    rk4.integrate_lanes(
        system,
        grid,
        y0,
        |t, y: &MillState<F64s<L>>, stop: &mut [bool]| {
            for (lane, rec) in recs.borrow_mut().iter_mut().enumerate() {
                if !stop[lane] {
                    let flow = rec.observe(
                        t,
                        &lane_state(y, lane),
                        &system.drive_at(lane, t),
                        &mut |_| ControlFlow::Continue(()),
                        &mut |_| {},
                    );
                    stop[lane] = flow.is_break();
                }
            }
        },
        |t0, t1, y1, within, ended| {
            for (lane, rec) in recs.borrow_mut().iter_mut().enumerate() {
                if !ended[lane] {
                    rec.sample_step(
                        t0,
                        t1,
                        &lane_theta(y1, lane),
                        &|s| lane_theta(&within(s), lane),
                        None,
                    );
                }
            }
        },
    )
}

/// The adaptive Rosenbrock method in lanes, each lane with its own steps
/// and recorded by its recorder at its own grid times: compiled twice, for
/// the baseline x86-64 every build targets and with AVX2 and FMA, chosen at
/// run time by the CPU. The arithmetic is the same in both (Rust never
/// fuses a multiply and an add into an FMA of its own accord), so every
/// lane still equals its run alone to the bit, which the tests check on
/// whichever machine runs them. (RK4's lanes measured no faster so
/// compiled, and are not: docs/performance.md.)
#[allow(unsafe_code)]
fn rosenbrock_lanes<const L: usize>(
    ros: &Rosenbrock,
    system: &MillLanesSystem<'_, L>,
    grid: &integrator::OutputGrid,
    y0: MillState<F64s<L>>,
    recorders: &mut [Recorder<'_>],
) -> Result<Vec<LaneEnd>, integrator::IntegratorError> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: `rosenbrock_lanes_avx2` is compiled for AVX2 and FMA,
        // which this CPU has (checked on the line above); nothing else in
        // it is unsafe.
        return unsafe { rosenbrock_lanes_avx2(ros, system, grid, y0, recorders) };
    }
    rosenbrock_lanes_portable(ros, system, grid, y0, recorders)
}

/// [`rosenbrock_lanes`] compiled for AVX2 and FMA: the lanes' hot path is
/// `#[inline(always)]` down to the model's arithmetic, so that it is
/// generated here, four f64 to a register.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn rosenbrock_lanes_avx2<const L: usize>(
    ros: &Rosenbrock,
    system: &MillLanesSystem<'_, L>,
    grid: &integrator::OutputGrid,
    y0: MillState<F64s<L>>,
    recorders: &mut [Recorder<'_>],
) -> Result<Vec<LaneEnd>, integrator::IntegratorError> {
    rosenbrock_lanes_portable(ros, system, grid, y0, recorders)
}

/// [`rosenbrock_lanes`] for any CPU.
#[inline(always)]
fn rosenbrock_lanes_portable<const L: usize>(
    ros: &Rosenbrock,
    system: &MillLanesSystem<'_, L>,
    grid: &integrator::OutputGrid,
    y0: MillState<F64s<L>>,
    recorders: &mut [Recorder<'_>],
) -> Result<Vec<LaneEnd>, integrator::IntegratorError> {
    let recs = std::cell::RefCell::new(recorders);
    let mut on_step =
        |lane: usize, t0: f64, t1: f64, y1: &MillState, within: &dyn Fn(f64) -> MillState| {
            recs.borrow_mut()[lane].sample_step(
                t0,
                t1,
                &crate::simulate::theta_of(y1),
                &|s| crate::simulate::theta_of(&within(s)),
                None,
            );
        };
    ros.integrate_lanes(
        system,
        grid,
        y0,
        |lane, t, y: &MillState| {
            recs.borrow_mut()[lane].observe(
                t,
                y,
                &system.drive_at(lane, t),
                &mut |_| ControlFlow::Continue(()),
                &mut |_| {},
            )
        },
        Some(&mut on_step),
    )
}

/// Lane `lane`'s configuration `Theta` (the leading 10 components), without
/// gathering the rest of its state.
fn lane_theta<const L: usize>(y: &MillState<F64s<L>>, lane: usize) -> ossicle_kin::Config {
    ossicle_kin::Config::from_fn(|i, _| y[i].lane(lane))
}
