//! The solver-accuracy table of docs/performance.md: every integrator on both
//! presets (60 simulated s) against RK4 at 0.25 ms, with its work.
//!
//! Run: `cargo run --release -p gastric-mill --example solver_accuracy`.
//! Wall times here are single runs, indicative only; `cargo bench -p
//! gastric-mill --bench mill` measures.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::model::IntegratorKind;
use gastric_mill::pattern::{BurstPattern, drives};
use gastric_mill::simulate::{RunOptions, run};
use std::ops::ControlFlow;

fn main() {
    let (model, cfg) = shipped_model().unwrap();
    let dur = 60.0;
    println!(
        "| preset | method | fwc | excursion | gap closed | max cusp error | RHS evals | Jacobians | steps (rejected) | wall |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for preset in ["proctolin", "spontaneous"] {
        let src = shipped_pattern(preset).unwrap();
        let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
        let d = drives(&p.generate(dur), model.drive_params(), preset).unwrap();
        let opts = RunOptions {
            duration: dur,
            lag_every: None,
            trace: true,
        };
        let go = |kind, dt: f64, tol: f64| {
            let mut s = cfg.solver;
            s.integrator = kind;
            s.dt = dt;
            s.rtol = tol;
            s.atol = tol;
            let c = cfg.clone().with_solver(s);
            let mut rows = vec![];
            let t0 = std::time::Instant::now();
            let out = run(
                &model,
                &c,
                &d,
                p.cycle_starts(dur),
                &opts,
                |o| {
                    rows.push((o.medial, o.lateral));
                    ControlFlow::Continue(())
                },
                |_| {},
            )
            .unwrap();
            (out, rows, t0.elapsed().as_secs_f64())
        };
        let (r, reference, _) = go(IntegratorKind::Rk4, 0.25e-3, 1e-6);
        let cases = [
            ("RK4 1 ms", IntegratorKind::Rk4, 1e-3, 1e-6),
            ("Dormand-Prince 1e-6", IntegratorKind::Adaptive, 1e-3, 1e-6),
            ("Rosenbrock 1e-3", IntegratorKind::Rosenbrock, 1e-3, 1e-3),
            ("Rosenbrock 1e-4", IntegratorKind::Rosenbrock, 1e-3, 1e-4),
            ("Rosenbrock 1e-5", IntegratorKind::Rosenbrock, 1e-3, 1e-5),
            ("Rosenbrock 1e-6", IntegratorKind::Rosenbrock, 1e-3, 1e-6),
        ];
        for (name, kind, dt, tol) in cases {
            let (o, rows, wall) = go(kind, dt, tol);
            let err = rows
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a.0 - b.0).norm().max((a.1 - b.1).norm()))
                .fold(0.0, f64::max);
            let rel = |a: f64, b: f64| 100.0 * (a - b) / b;
            let (s, rs) = (&o.summary, &r.summary);
            println!(
                "| {preset} | {name} | {:+.3} % | {:+.3} % | {:+.3} % | {:.1} um | {} | {} | {} ({}) | {:.0} ms |",
                rel(s.forward_while_closed, rs.forward_while_closed),
                rel(s.forward_excursion, rs.forward_excursion),
                rel(s.gap_closed, rs.gap_closed),
                err * 1e3,
                o.stats.rhs_evals,
                o.stats.linearizations,
                o.stats.steps,
                o.stats.rejected,
                wall * 1e3
            );
        }
    }
}
