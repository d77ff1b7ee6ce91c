//! Models in SIMD lanes against one at a time: the right-hand side, and
//! 10 simulated s of RK4 at 1 ms and of the default adaptive Rosenbrock
//! method, per model; and whole runs by the path sweeps take. Run:
//! `cargo bench -p gastric-mill --bench lanes` (docs/performance.md).

#![allow(clippy::unwrap_used, clippy::panic, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{load_model, shipped_pattern};
use gastric_mill::integrator::{AnyMethod, F64s, Method, OdeSystem, OutputGrid, Real, Rk4};
use gastric_mill::model::{A, E, MillLanes, MillModel, MillState};
use gastric_mill::overrides::{Override, Overrides};
use gastric_mill::pattern::{BurstPattern, drives};
use std::ops::ControlFlow;

fn main() {
    divan::main();
}

/// `n` models that differ in gm1's strength (every lane its own numbers).
fn models(n: usize) -> Vec<MillModel> {
    (0..n)
        .map(|i| {
            let f = Override::number("muscles.gm1.f_max", 200.0 + 10.0 * i as f64);
            load_model(None, &Overrides::new(vec![f]).unwrap())
                .unwrap()
                .0
        })
        .collect()
}

fn proctolin(model: &MillModel, duration: f64) -> gastric_mill::model::Drives {
    let src = shipped_pattern("proctolin").unwrap();
    let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
    drives(&p.generate(duration), model.drive_params(), "proctolin").unwrap()
}

fn mid_stroke<T: Real>(mut y: MillState<T>) -> MillState<T> {
    y[0] = T::splat(-2.0);
    y[3] = T::splat(-0.15);
    for i in 0..7 {
        y[A + i] = T::splat(0.6);
        y[E + i] = T::splat(0.6);
    }
    y
}

/// One right-hand side of one model (the scalar figure, per model).
#[divan::bench]
fn rhs_one_model(b: divan::Bencher) {
    let m = models(1);
    let d = proctolin(&m[0], 20.0);
    let sys = m[0].system(&d);
    let y = mid_stroke(m[0].rest_state().unwrap());
    b.bench(|| sys.rhs(divan::black_box(1.234), divan::black_box(&y)));
}

/// One right-hand side of L models in lanes (divide by L for the figure per model).
#[divan::bench(consts = [2, 4, 8])]
fn rhs_lanes<const L: usize>(b: divan::Bencher) {
    let m = models(L);
    let d = proctolin(&m[0], 20.0);
    let refs: [&MillModel; L] = std::array::from_fn(|i| &m[i]);
    let lanes = MillLanes::<L>::new(&refs, "bench").unwrap();
    let sys = lanes.system(&d);
    let y = mid_stroke(lanes.rest_state());
    b.bench(|| sys.rhs(divan::black_box(1.234), divan::black_box(&y)));
}

const SPAN: f64 = 10.0;

/// 10 simulated s of one model by `method`, every 10 ms to a sink.
fn ten_seconds_alone(b: divan::Bencher, method: AnyMethod) {
    let m = models(1);
    let d = proctolin(&m[0], SPAN);
    let grid = OutputGrid::new(0.0, SPAN, 0.01).unwrap();
    b.bench(|| {
        method
            .integrate(
                &m[0].system(&d),
                &grid,
                m[0].rest_state().unwrap(),
                |_, y| {
                    divan::black_box(y);
                    ControlFlow::Continue(())
                },
            )
            .unwrap()
    });
}

/// 10 simulated s of one model, RK4 at 1 ms.
#[divan::bench(sample_count = 20)]
fn rk4_10s_one_model(b: divan::Bencher) {
    ten_seconds_alone(b, AnyMethod::Rk4(Rk4::new(1e-3).unwrap()));
}

/// The same for L models in lanes (divide by L for the time per model).
#[divan::bench(consts = [2, 4, 8], sample_count = 20)]
fn rk4_10s_lanes<const L: usize>(b: divan::Bencher) {
    let m = models(L);
    let d = proctolin(&m[0], SPAN);
    let refs: [&MillModel; L] = std::array::from_fn(|i| &m[i]);
    let lanes = MillLanes::<L>::new(&refs, "bench").unwrap();
    let grid = OutputGrid::new(0.0, SPAN, 0.01).unwrap();
    let rk4 = Rk4::new(1e-3).unwrap();
    b.bench(|| {
        rk4.integrate_lanes(
            &lanes.system(&d),
            &grid,
            lanes.rest_state(),
            |_, y: &MillState<F64s<L>>, _: &mut [bool]| {
                divan::black_box(y);
            },
            |_, _, _, _, _| {},
        )
    });
}

/// The default solver (the adaptive Rosenbrock method at the shipped
/// tolerances).
fn rosenbrock() -> gastric_mill::integrator::Rosenbrock {
    let (_, cfg) = load_model(None, &Overrides::new(vec![]).unwrap()).unwrap();
    match cfg.method().unwrap() {
        AnyMethod::Rosenbrock(r) => r,
        other => panic!("the default solver is {other:?}"),
    }
}

/// 10 simulated s of one model by the default adaptive Rosenbrock method.
#[divan::bench(sample_count = 20)]
fn rosenbrock_10s_one_model(b: divan::Bencher) {
    ten_seconds_alone(b, AnyMethod::Rosenbrock(rosenbrock()));
}

/// The same for L models in lanes, each lane with its own steps (divide
/// by L for the time per model).
#[divan::bench(consts = [2, 4, 8], sample_count = 20)]
fn rosenbrock_10s_lanes<const L: usize>(b: divan::Bencher) {
    let m = models(L);
    let d = proctolin(&m[0], SPAN);
    let refs: [&MillModel; L] = std::array::from_fn(|i| &m[i]);
    let lanes = MillLanes::<L>::new(&refs, "bench").unwrap();
    let grid = OutputGrid::new(0.0, SPAN, 0.01).unwrap();
    let ros = rosenbrock();
    b.bench(|| {
        ros.integrate_lanes(
            &lanes.system(&d),
            &grid,
            lanes.rest_state(),
            |_, _, y: &MillState| {
                divan::black_box(y);
                ControlFlow::Continue(())
            },
            None,
        )
        .unwrap()
    });
}

/// Four models, their drives, the default run settings and 10 s options.
fn four_runs() -> (
    Vec<MillModel>,
    gastric_mill::model::Drives,
    gastric_mill::run_config::RunConfig,
    gastric_mill::simulate::RunOptions,
) {
    let m = models(4);
    let d = proctolin(&m[0], SPAN);
    let (_, cfg) = load_model(None, &Overrides::new(vec![]).unwrap()).unwrap();
    let opts = gastric_mill::simulate::RunOptions {
        duration: SPAN,
        lag_every: None,
        trace: false,
    };
    (m, d, cfg, opts)
}

/// Whole runs (recorders, chewing analysis) of four models by the default
/// solver through `mill_sim::ensemble::run_lanes`: the path sweeps take,
/// with its run-time choice of AVX2 (divide by 4 for the time per model).
#[divan::bench(sample_count = 10)]
fn rosenbrock_10s_runs_in_lanes(b: divan::Bencher) {
    let (m, d, cfg, opts) = four_runs();
    let refs: [&MillModel; 4] = std::array::from_fn(|i| &m[i]);
    b.bench(|| {
        gastric_mill::mill_sim::ensemble::run_lanes(&refs, &[&cfg; 4], &[&d; 4], &[&[]; 4], &opts)
            .unwrap()
    });
}

/// The same four runs one at a time.
#[divan::bench(sample_count = 10)]
fn rosenbrock_10s_runs_alone(b: divan::Bencher) {
    let (m, d, cfg, opts) = four_runs();
    b.bench(|| {
        m.iter()
            .map(|model| {
                gastric_mill::simulate::run(
                    model,
                    &cfg,
                    &d,
                    Vec::new(),
                    &opts,
                    |_| ControlFlow::Continue(()),
                    |_| {},
                )
                .unwrap()
            })
            .collect::<Vec<_>>()
    });
}
