#![allow(clippy::unwrap_used, missing_docs)]
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::model::IntegratorKind;
use gastric_mill::pattern::{BurstPattern, drives};
use gastric_mill::simulate::{RunOptions, run};
use std::ops::ControlFlow;
fn main() {
    let model = shipped_model().unwrap();
    let src = shipped_pattern("proctolin").unwrap();
    let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
    let dur = 60.0;
    let d = drives(&p.generate(dur), model.drive_params(), "p").unwrap();
    let mut s = *model.solver();
    s.integrator = IntegratorKind::Rosenbrock;
    s.rtol = std::env::var("TOL")
        .map(|v| v.parse().unwrap())
        .unwrap_or(1e-3);
    s.atol = s.rtol;
    let m = model.clone().with_solver(s);
    let opts = RunOptions {
        duration: dur,
        lag_every: None,
    };
    let t0 = std::time::Instant::now();
    let mut x = 0.0;
    let mut st = None;
    for _ in 0..20 {
        let out = run(
            &m,
            &d,
            p.cycle_starts(dur),
            &opts,
            |_| ControlFlow::Continue(()),
            |_| {},
        )
        .unwrap();
        x += out.summary.forward_while_closed;
        st = Some(out.stats);
    }
    println!(
        "{x} {:.3} ms per run {:?}",
        t0.elapsed().as_secs_f64() * 1e3 / 20.0,
        st.unwrap()
    );
}
