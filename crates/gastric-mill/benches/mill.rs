//! Benchmarks of the full model. Run: `cargo bench -p gastric-mill --bench mill`.

#![allow(clippy::unwrap_used, missing_docs)]

use gastric_mill::activation::Drive;
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::integrator::OdeSystem;
use gastric_mill::model::{A, E, MillModel};
use gastric_mill::pattern::{BurstPattern, drives};
use gastric_mill::simulate::{RunOptions, run};
use std::ops::ControlFlow;

fn main() {
    divan::main();
}

fn setup(duration: f64) -> (MillModel, [Drive; 7], Vec<f64>) {
    let model = shipped_model().unwrap();
    let src = shipped_pattern("proctolin").unwrap();
    let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
    let d = drives(&p.generate(duration), model.drive_params(), "proctolin").unwrap();
    (model, d, p.cycle_starts(duration))
}

/// One evaluation of the 31-state right-hand side (kinematics, Jacobian,
/// seven muscles, three tissues, drives, activation, flow).
#[divan::bench]
fn rhs(b: divan::Bencher) {
    let (model, d, _) = setup(20.0);
    let sys = model.system(&d);
    let mut y = model.rest_state().unwrap();
    // A typical mid-stroke state.
    y[0] = -2.0;
    y[3] = -0.15;
    for i in 0..7 {
        y[A + i] = 0.6;
        y[E + i] = 0.6;
    }
    b.bench(|| sys.rhs(divan::black_box(1.234), divan::black_box(&y)));
}

/// 10 simulated seconds of the proctolin rhythm, RK4 at 1 ms, output every
/// 10 ms to a sink that only reads the row (no lag check, no file).
#[divan::bench(sample_count = 20)]
fn simulate_10s_rk4_1ms(b: divan::Bencher) {
    let (model, d, cycles) = setup(10.0);
    let opts = RunOptions {
        duration: 10.0,
        lag_every: None,
    };
    b.bench(|| {
        let mut last = 0.0;
        run(
            &model,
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

/// The mill and the gastric network integrated together, loop closed, for
/// 10 simulated s on one core: monolithic or multirate.
fn bench_loop(b: divan::Bencher, multirate: bool) {
    use gastric_mill::closed_loop::{run_loop, run_loop_multirate};
    let model = shipped_model().unwrap();
    let net = gastric_mill::geometry::shipped_network(None).unwrap();
    let opts = RunOptions {
        duration: 10.0,
        lag_every: None,
    };
    let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
    b.bench(|| {
        let run = if multirate {
            run_loop_multirate
        } else {
            run_loop
        };
        run(&model, &net, true, &opts, sink, |_| {})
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
