//! Benchmarks of the muscle right-hand side and a 10 s isometric run (RK4, 1 ms).
//! Run: `cargo bench -p gastric-mill --bench isometric`.

#![allow(clippy::unwrap_used, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::isometric::{Isometric, IsometricConfig};
use integrator::{OdeSystem, State};

const EXAMPLE: &str = include_str!("../../../configs/isometric/gm1_20hz.toml");

fn main() {
    divan::main();
}

fn experiment() -> Isometric {
    let cfg: IsometricConfig = parse_toml("gm1_20hz.toml", EXAMPLE).unwrap();
    Isometric::new("gm1_20hz.toml", &cfg).unwrap()
}

/// One Hill muscle: SE, PE, force-length and the regularised inverse of eq. (1).
#[divan::bench]
fn muscle_evaluate(b: divan::Bencher) {
    let exp = experiment();
    let m = *exp.muscle();
    b.with_inputs(|| (12.0, 9.8, 0.7))
        .bench_values(|(lm, lc, a): (f64, f64, f64)| {
            m.evaluate(
                divan::black_box(lm),
                divan::black_box(lc),
                divan::black_box(a),
            )
        });
}

/// The full isometric right-hand side: drive n(t), the transform (eq. 4), muscle.
#[divan::bench]
fn isometric_rhs(b: divan::Bencher) {
    let exp = experiment();
    let y = State::<5>::new(0.9, 0.8, 0.0, 0.0, 9.8);
    b.bench(|| exp.rhs(divan::black_box(2.345), divan::black_box(&y)));
}

/// 10 simulated seconds at RK4 1 ms (10 000 steps, 40 000 RHS calls), output every 10 ms.
#[divan::bench]
fn isometric_10s_rk4_1ms(b: divan::Bencher) {
    let exp = experiment();
    b.bench(|| {
        let mut last = 0.0;
        exp.run(|s| last = s.tension).unwrap();
        last
    });
}
