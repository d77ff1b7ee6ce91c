//! The stiffness a run records (run.json's `stiffness`) and RK4's stability
//! region: closed-form values of the amplification factor, and the shipped
//! proctolin run, whose 1 ms step an independent check found past the limit
//! (gm3c's CE, t = 30.1 s, |lambda| h = 3.14).

use gastric_mill::geometry::{shipped_model, shipped_pattern};
use gastric_mill::input::from_pattern;
use gastric_mill::limits::Limits;
use gastric_mill::model::{IntegratorKind, MillModel, Observation};
use gastric_mill::pattern::drives;
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOptions, RunOutcome, run};
use gastric_mill::stability::{RK4_REAL_LIMIT, rk4_amplification, stiff_eigenvalues};
use nalgebra::Complex;
use std::ops::ControlFlow;

#[test]
fn rk4_amplification_is_one_on_the_edge_of_its_region() {
    let r = |re: f64, im: f64| rk4_amplification(Complex::new(re, im));
    assert!((r(-RK4_REAL_LIMIT, 0.0) - 1.0).abs() < 1e-12);
    assert!(r(-2.7, 0.0) < 1.0 && r(-2.9, 0.0) > 1.0);
    // On the imaginary axis the edge is at 2 sqrt 2.
    let edge = 2.0 * 2f64.sqrt();
    assert!((r(0.0, edge) - 1.0).abs() < 1e-12);
    assert!(r(0.0, 2.7) < 1.0 && r(0.0, 2.9) > 1.0);
    // R(z) = exp(z) to fourth order near 0.
    assert!((r(-1e-3, 0.0) - (-1e-3f64).exp()).abs() < 1e-15);
}

fn proctolin(model: &MillModel, cfg: &RunConfig) -> RunOutcome {
    preset(model, cfg, "proctolin")
}

fn preset(model: &MillModel, cfg: &RunConfig, name: &str) -> RunOutcome {
    preset_observed(model, cfg, name, |_| {})
}

/// [`preset`], each output row given to `row`.
fn preset_observed(
    model: &MillModel,
    cfg: &RunConfig,
    name: &str,
    mut row: impl FnMut(&Observation),
) -> RunOutcome {
    let input = from_pattern(
        &shipped_pattern(name).unwrap(),
        None,
        &Limits::default(),
        "--duration",
    )
    .unwrap();
    let d = drives(&input.table, model.drive_params(), &input.source_name).unwrap();
    let opts = RunOptions {
        duration: input.duration,
        lag_every: None,
        trace: false,
    };
    run(
        model,
        cfg,
        &d,
        input.cycles,
        &opts,
        |o| {
            row(o);
            ControlFlow::Continue(())
        },
        |_| {},
    )
    .unwrap()
}

#[test]
fn the_shipped_proctolin_run_is_past_rk4s_limit_at_1_ms_and_inside_it_at_a_quarter() {
    let (model, cfg) = crate::seed_method();
    assert_eq!(cfg.solver.dt, 1e-3);
    let s = proctolin(&model, &cfg).stiffness.unwrap();
    // Where the independent check found it.
    assert_eq!(s.muscle, "gm3c");
    assert!((s.t - 30.1).abs() < 0.05, "{s:?}");
    assert!((3.0..3.3).contains(&s.lambda_h.unwrap()), "{s:?}");
    assert!(s.unstable(), "{s:?}");
    let w = s
        .warning("proctolin", "--integrator rosenbrock", "--dt")
        .unwrap();
    assert!(
        w.starts_with("proctolin: ") && w.contains("gm3c") && w.contains("--dt"),
        "{w}"
    );
    // The stiffest mode is the CE's own: the eigenvalue within 2 % of the diagonal.
    assert!(
        (s.max_eigenvalue_per_s / s.ce_rate_per_s - 1.0).abs() < 0.02,
        "{s:?}"
    );
    // At a quarter of the step the run meets its true stiffest point (gm6b,
    // t = 25.8 s, about 5 600 /s), inside the region.
    let mut quarter = cfg.solver;
    quarter.dt = 2.5e-4;
    let s = proctolin(&model, &cfg.clone().with_solver(quarter))
        .stiffness
        .unwrap();
    assert!(
        !s.unstable() && s.lambda_h.unwrap() < RK4_REAL_LIMIT,
        "{s:?}"
    );
    assert_eq!(s.muscle, "gm6b");
    assert_eq!(
        s.warning("proctolin", "--integrator rosenbrock", "--dt"),
        None
    );
    assert!((5400.0..5800.0).contains(&s.max_eigenvalue_per_s), "{s:?}");
    // A linearly implicit method has no limit to record.
    let mut ros = cfg.solver;
    ros.integrator = IntegratorKind::Rosenbrock;
    let s = proctolin(&model, &cfg.with_solver(ros)).stiffness.unwrap();
    assert!(s.step_s.is_none() && s.rk4_amplification.is_none() && !s.unstable());
    assert!(s.max_eigenvalue_per_s > 2000.0, "{s:?}");
}

#[test]
fn at_rest_the_stiff_block_is_stable() {
    let (model, _) = shipped_model().unwrap();
    let y = model.rest_state().unwrap();
    let eig = stiff_eigenvalues(&model, &y).unwrap();
    assert_eq!(eig.len(), gastric_mill::model::N_STIFF);
    assert!(eig.iter().all(|z| z.re <= 1e-9), "{eig:?}");
}

/// The eigenvalue solve is bounded and converges: along a Rosenbrock run of
/// the spontaneous rhythm nalgebra's Schur iteration with its defaults
/// (machine-epsilon deflation, no limit) never ended at the stiffest state.
#[test]
fn a_rosenbrock_run_of_the_spontaneous_rhythm_ends_and_records_its_stiffness() {
    let (model, cfg) = shipped_model().unwrap();
    let mut ros = cfg.solver;
    ros.integrator = IntegratorKind::Rosenbrock;
    let out = preset(&model, &cfg.with_solver(ros), "spontaneous");
    assert!(out.divergence.is_none());
    let s = out.stiffness.unwrap();
    assert!(s.max_eigenvalue_per_s >= s.ce_rate_per_s * 0.98, "{s:?}");
    // Solved, not the CE rate standing in for it.
    assert_ne!(s.max_eigenvalue_per_s, s.ce_rate_per_s);
    assert!(s.max_eigenvalue_per_s > 1000.0, "{s:?}");
}

/// The shipped default (the Rosenbrock solver) is stable along both presets
/// and closer to a fine reference (RK4 at a quarter of the seed's step,
/// inside its region) than the seed's RK4 at 1 ms: the measurement behind
/// the default (docs/model.md).
#[test]
fn the_shipped_default_is_stable_and_nearer_the_reference_than_the_seeds_step() {
    let (model, cfg) = shipped_model().unwrap();
    assert_eq!(cfg.solver.integrator, IntegratorKind::Rosenbrock);
    let (_, seed) = crate::seed_method();
    let mut fine = seed.solver;
    fine.dt = 2.5e-4;
    let fine = seed.clone().with_solver(fine);
    for name in ["spontaneous", "proctolin"] {
        let traced = |cfg: &RunConfig| {
            let mut rows = Vec::new();
            let out = preset_observed(&model, cfg, name, |o| rows.push((o.medial, o.lateral)));
            assert!(out.divergence.is_none(), "{name}");
            (out, rows)
        };
        let (default, d) = traced(&cfg);
        let (_, r) = traced(&fine);
        let (_, s) = traced(&seed);
        let s_stiff = default.stiffness.as_ref().unwrap();
        assert!(!s_stiff.unstable(), "{name}: {s_stiff:?}");
        assert_eq!(
            s_stiff.warning(name, "--integrator rosenbrock", "--dt"),
            None
        );
        let err = |rows: &[(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)]| {
            rows.iter()
                .zip(&r)
                .map(|(a, b)| (a.0 - b.0).norm().max((a.1 - b.1).norm()))
                .fold(0.0, f64::max)
        };
        assert_eq!((d.len(), s.len()), (r.len(), r.len()), "{name}");
        // docs/performance.md: 0.2-0.4 um against RK4's 4-5 um.
        assert!(err(&d) < 1e-3, "{name}: default {} mm", err(&d));
        assert!(
            3.0 * err(&d) < err(&s),
            "{name}: {} vs {}",
            err(&d),
            err(&s)
        );
    }
}
