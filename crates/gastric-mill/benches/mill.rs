//! Benchmarks of the full model. Run: `cargo bench -p gastric-mill --bench mill`.

#![allow(clippy::unwrap_used, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::integrator::{Linearize, OdeSystem};
use gastric_mill::model::{A, E, IntegratorKind, MillModel, MillState, N_STATE};
use gastric_mill::pattern::{BurstPattern, drives};
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOptions, run};
use std::ops::ControlFlow;

fn main() {
    divan::main();
}

fn setup(duration: f64) -> (MillModel, gastric_mill::model::Drives, Vec<f64>) {
    let (model, _) = shipped_model().unwrap();
    let src = shipped_pattern("proctolin").unwrap();
    let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
    let d = drives(&p.generate(duration), model.drive_params(), "proctolin").unwrap();
    (model, d, p.cycle_starts(duration))
}

/// A typical mid-stroke state.
fn mid_stroke(model: &MillModel) -> MillState {
    let mut y = model.rest_state().unwrap();
    y[0] = -2.0;
    y[3] = -0.15;
    for i in 0..7 {
        y[A + i] = 0.6;
        y[E + i] = 0.6;
    }
    y
}

/// One evaluation of the 31-state right-hand side (kinematics, Jacobian,
/// seven muscles, three tissues, drives, activation, flow).
#[divan::bench]
fn rhs(b: divan::Bencher) {
    let (model, d, _) = setup(20.0);
    let sys = model.system(&d);
    let y = mid_stroke(&model);
    b.bench(|| sys.rhs(divan::black_box(1.234), divan::black_box(&y)));
}

/// `duration` simulated seconds of the proctolin rhythm of the shipped
/// model under `cfg`, output every 10 ms to a sink that only reads the row
/// (no lag check, no file); `trace`: keep the figure trace, as `simulate`
/// does (a sweep does not).
fn bench_run(b: divan::Bencher, cfg: &RunConfig, duration: f64, trace: bool) {
    let (model, d, cycles) = setup(duration);
    let model = &model;
    let opts = RunOptions {
        duration,
        lag_every: None,
        trace,
    };
    b.bench(|| {
        let mut last = 0.0;
        run(
            model,
            cfg,
            &d,
            cycles.clone(),
            &opts,
            |o| {
                last = o.medial.y;
                ControlFlow::Continue(())
            },
            |_| {},
        )
        .unwrap();
        last
    });
}

/// The shipped model's run settings with the adaptive Rosenbrock solver at
/// rtol = atol = `tol`.
fn rosenbrock(tol: f64) -> RunConfig {
    let (_, cfg) = shipped_model().unwrap();
    let mut s = cfg.solver;
    s.integrator = IntegratorKind::Rosenbrock;
    s.rtol = tol;
    s.atol = tol;
    cfg.with_solver(s)
}

/// RK4 at the seed's 1 ms, 10 simulated s.
#[divan::bench(sample_count = 20)]
fn simulate_10s_rk4_1ms(b: divan::Bencher) {
    bench_run(b, &shipped_model().unwrap().1, 10.0, true);
}

/// Adaptive ROS34PW2 at 1e-4, 10 simulated s.
#[divan::bench(sample_count = 20)]
fn simulate_10s_rosenbrock_1e4(b: divan::Bencher) {
    bench_run(b, &rosenbrock(1e-4), 10.0, true);
}

/// Adaptive ROS34PW2 at 2e-4, 60 simulated s, no figure trace: one run of
/// the scale sweep (without the config edits and spike generation).
#[divan::bench(sample_count = 20)]
fn simulate_60s_rosenbrock_2e4(b: divan::Bencher) {
    bench_run(b, &rosenbrock(2e-4), 60.0, false);
}

/// Adaptive ROS34PW2 at 1e-6 (more accurate than RK4 at 1 ms), 10 simulated s.
#[divan::bench(sample_count = 20)]
fn simulate_10s_rosenbrock_1e6(b: divan::Bencher) {
    bench_run(b, &rosenbrock(1e-6), 10.0, true);
}

/// `f` and the analytic Jacobian block together (what a Rosenbrock step
/// computes once), at the same mid-stroke state as `rhs`.
#[divan::bench]
fn rhs_and_linearize(b: divan::Bencher) {
    let (model, d, _) = setup(20.0);
    let sys = model.system(&d);
    let y = mid_stroke(&model);
    b.with_inputs(nalgebra::SMatrix::<f64, N_STATE, N_STATE>::zeros)
        .bench_local_refs(|j| {
            sys.rhs_and_linearize(divan::black_box(1.234), divan::black_box(&y), j)
                .0
        });
}

/// The mill and the gastric network integrated together, loop closed, for
/// 10 simulated s on one core: monolithic or multirate.
fn bench_loop(b: divan::Bencher, multirate: bool) {
    use gastric_mill::closed_loop::{run_loop, run_loop_multirate};
    let (model, cfg) = shipped_model().unwrap();
    let net = gastric_mill::closed_loop::shipped_network(None).unwrap();
    let opts = RunOptions {
        duration: 10.0,
        lag_every: None,
        trace: true,
    };
    let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
    b.bench(|| {
        let run = if multirate {
            run_loop_multirate
        } else {
            run_loop
        };
        run(&model, &cfg, &net, true, &opts, sink, |_| {})
            .unwrap()
            .0
            .t_end
    });
}

/// One 64-state system, RK4 at 1 ms.
#[divan::bench(sample_count = 10)]
fn closed_loop_10s_rk4_1ms(b: divan::Bencher) {
    bench_loop(b, false);
}

/// Multirate: the network by one RK4 step per 10 ms output interval, the
/// mill by RK4 at 1 ms inside it.
#[divan::bench(sample_count = 10)]
fn closed_loop_multirate_10s(b: divan::Bencher) {
    bench_loop(b, true);
}
