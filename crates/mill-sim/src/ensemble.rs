//! Runs of several models under one motor pattern in SIMD lanes
//! ([`mill_model::model::MillLanes`], RK4 in lockstep): each lane recorded
//! by its own [`Recorder`], so that each outcome is the one its run alone
//! gives ([`crate::simulate::run`]), to the bit.

use crate::SimError;
use crate::simulate::{Cycles, Recorder, RunOptions, RunOutcome, output_grid};
use integrator::{F64s, Real, Rk4};
use mill_model::model::{Drives, IntegratorKind, MillLanes, MillModel, MillState, lane_state};
use mill_model::run_config::RunConfig;
use std::ops::ControlFlow;

/// Whether runs under these settings can share lanes: RK4 at one step
/// with one output grid (the lanes step together). The models must also
/// fit [`MillLanes::new`].
pub fn lanes_fit(cfgs: &[&RunConfig]) -> bool {
    let Some(first) = cfgs.first() else {
        return false;
    };
    cfgs.iter().all(|c| {
        c.solver.integrator == IntegratorKind::Rk4
            && c.solver.dt == first.solver.dt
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
    drives: &Drives,
    cycle_starts: &[f64],
    opts: &RunOptions,
) -> Result<Vec<Result<RunOutcome, SimError>>, SimError> {
    run_lanes(models, cfgs, drives, cycle_starts, opts)
}

/// [`crate::simulate::run`] of `L` models (with their run settings) under
/// one motor input, in lanes: the outcomes in the models' order, each the
/// outcome its run alone gives. Refused (an error, nothing run) when the
/// settings or the models cannot share lanes ([`lanes_fit`],
/// [`MillLanes::new`]); a run that fails or diverges is that lane's error
/// or divergence only.
pub fn run_lanes<const L: usize>(
    models: &[&MillModel; L],
    cfgs: &[&RunConfig; L],
    drives: &Drives,
    cycle_starts: &[f64],
    opts: &RunOptions,
) -> Result<Vec<Result<RunOutcome, SimError>>, SimError> {
    if !lanes_fit(cfgs) {
        return Err(mill_model::config::invalid(
            "run settings",
            "solver",
            "",
            "runs share lanes only with RK4 at one step and one output grid",
        )
        .into());
    }
    let lanes = MillLanes::new(models, "runs in lanes")?;
    let mut recorders = (0..L)
        .map(|i| {
            Recorder::new(
                models[i],
                cfgs[i],
                Cycles::Starts(cycle_starts.to_vec()),
                opts,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let grid = output_grid(cfgs[0], opts)?;
    let rk4 = Rk4::new(cfgs[0].solver.dt).map_err(|source| SimError::Grid {
        context: "solver.dt".into(),
        source,
    })?;
    let system = lanes.system(drives);
    let recs = std::cell::RefCell::new(&mut recorders);
    let ends = rk4.integrate_lanes(
        &system,
        &grid,
        lanes.rest_state(),
        |t, y: &MillState<F64s<L>>, stop: &mut [bool]| {
            let n = system.drive_at(t);
            for (lane, rec) in recs.borrow_mut().iter_mut().enumerate() {
                if !stop[lane] {
                    let flow = rec.observe(
                        t,
                        &lane_state(y, lane),
                        &n,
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
    );
    Ok(recorders
        .into_iter()
        .zip(ends)
        .map(|(rec, end)| rec.finish(end.result, end.stats, &mut |_| {}))
        .collect())
}

/// Lane `lane`'s configuration `Theta` (the leading 10 components), without
/// gathering the rest of its state.
fn lane_theta<const L: usize>(y: &MillState<F64s<L>>, lane: usize) -> ossicle_kin::Config {
    ossicle_kin::Config::from_fn(|i, _| y[i].lane(lane))
}
