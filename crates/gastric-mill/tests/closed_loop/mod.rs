//! The mill driven by the network, loop open and closed.

use gastric_mill::closed_loop::shipped_network;
use gastric_mill::closed_loop::{NetTrace, run_loop, run_loop_multirate};
use gastric_mill::geometry::shipped_model;
use gastric_mill::simulate::{RunOptions, RunOutcome};
use std::ops::ControlFlow;

/// The shipped model and network for `duration` s, loop open or closed,
/// monolithic or multirate.
fn run(duration: f64, closed: bool, multirate: bool) -> (RunOutcome, NetTrace) {
    let (model, cfg) = shipped_model().unwrap();
    let net = shipped_network(None).unwrap();
    let opts = RunOptions {
        duration,
        lag_every: None,
        trace: true,
    };
    let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
    let f = if multirate {
        run_loop_multirate
    } else {
        run_loop
    };
    f(&model, &cfg, &net, closed, &opts, sink, |_| {}).unwrap()
}

#[test]
fn the_network_drives_a_gastric_rhythm_and_closing_the_loop_changes_the_chewing() {
    let (open, trace) = run(60.0, false, false);
    let (closed, _) = run(60.0, true, false);
    assert!(open.divergence.is_none() && closed.divergence.is_none());
    assert!(!trace.t.is_empty());
    // The cycles are the network's own: LG burst onsets, 5-10 s apart.
    assert!(open.cycles.len() >= 4, "{:?}", open.cycles);
    for c in &open.cycles[1..] {
        let p = c.end - c.start;
        assert!((5.0..=10.0).contains(&p), "cycle of {p} s");
    }
    let (a, b) = (open.summary, closed.summary);
    eprintln!("open {a:?}\nclosed {b:?}");
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-9);
    let change = rel(a.forward_excursion, b.forward_excursion)
        .max(rel(a.forward_while_closed, b.forward_while_closed))
        .max(rel(a.gap_closed, b.gap_closed));
    assert!(
        change > 0.02,
        "closing the loop changed the metrics by only {change}"
    );
}

#[test]
fn the_multirate_loop_follows_the_monolithic_one() {
    for closed in [false, true] {
        let (a, _) = run(40.0, closed, false);
        let (b, tb) = run(40.0, closed, true);
        assert!(b.divergence.is_none() && !tb.t.is_empty());
        let worst = a
            .trace
            .medial_y
            .iter()
            .zip(&b.trace.medial_y)
            .chain(a.trace.lateral_x.iter().zip(&b.trace.lateral_x))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "closed {closed}: largest cusp difference {worst} mm; {:?} vs {:?}",
            a.summary, b.summary
        );
        assert_eq!(a.cycles.len(), b.cycles.len());
        let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-9);
        assert!(
            rel(
                a.summary.forward_while_closed,
                b.summary.forward_while_closed
            ) < 0.02
        );
        assert!(rel(a.summary.forward_excursion, b.summary.forward_excursion) < 0.02);
        // Open loop the only difference is the network's 10 ms step; closed,
        // the receptor input is held over each 10 ms interval, which can shift
        // a burst transition by up to one interval (about 0.2 mm of cusp at
        // that instant) while the cycle metrics agree.
        let bound = if closed { 0.3 } else { 0.02 };
        assert!(worst < bound, "multirate differs by {worst} mm");
    }
}

#[test]
fn the_network_cycles_start_where_the_drive_rises_not_at_output_rows() {
    // LG's onsets are found within the integrator's steps (the drive linear
    // across a step), so the cycles, like the metrics, do not depend on how
    // often rows are written: RK4 takes the same 1 ms steps under either grid.
    let net = shipped_network(None).unwrap();
    let starts = |output_step: f64| {
        let (base, cfg) = shipped_model().unwrap();
        let mut s = cfg.solver;
        s.output_step = output_step;
        let opts = RunOptions {
            duration: 30.0,
            lag_every: None,
            trace: false,
        };
        let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
        let cfg = cfg.with_solver(s);
        let (out, _) = run_loop(&base, &cfg, &net, true, &opts, sink, |_| {}).unwrap();
        out.cycles.iter().map(|c| c.start).collect::<Vec<f64>>()
    };
    let (coarse, fine) = (starts(0.02), starts(0.001));
    assert!(coarse.len() >= 3, "{coarse:?}");
    assert_eq!(coarse.len(), fine.len());
    for (a, b) in coarse.iter().zip(&fine) {
        assert!((a - b).abs() < 1e-9, "{coarse:?} against {fine:?}");
    }
    // Between the rows of the coarse grid, not on them.
    assert!(
        coarse
            .iter()
            .any(|t| (t / 0.02 - (t / 0.02).round()).abs() > 1e-6),
        "{coarse:?}"
    );
}

#[test]
fn the_rosenbrock_loop_uses_the_mills_linearisation_and_follows_rk4() {
    // The coupled system's Jacobian is the mill's analytic one (its stiff
    // block), not 78 forward differences: a linearisation costs no
    // right-hand side, so a step costs about its stages only.
    use gastric_mill::model::IntegratorKind;
    let net = shipped_network(None).unwrap();
    let (model, base) = shipped_model().unwrap();
    let mut s = base.solver;
    s.integrator = IntegratorKind::Rosenbrock;
    s.rtol = 1e-4;
    s.atol = 1e-4;
    let ros_cfg = base.clone().with_solver(s);
    let opts = RunOptions {
        duration: 20.0,
        lag_every: None,
        trace: true,
    };
    let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
    let (ros, _) = run_loop(&model, &ros_cfg, &net, true, &opts, sink, |_| {}).unwrap();
    let (rk4, _) = run_loop(&model, &base, &net, true, &opts, sink, |_| {}).unwrap();
    let st = ros.stats;
    let attempts = st.steps + st.rejected;
    eprintln!("rosenbrock loop: {st:?}; rk4 {:?}", rk4.stats);
    assert!(ros.divergence.is_none() && st.linearizations > 0);
    assert!(
        (st.rhs_evals as f64) < 6.0 * attempts as f64,
        "{} right-hand sides for {attempts} attempted steps: the linearisation is not the analytic one",
        st.rhs_evals
    );
    let worst = ros
        .trace
        .medial_y
        .iter()
        .zip(&rk4.trace.medial_y)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "Rosenbrock differs from RK4 by {worst} mm");
    assert_eq!(ros.cycles.len(), rk4.cycles.len());
}
