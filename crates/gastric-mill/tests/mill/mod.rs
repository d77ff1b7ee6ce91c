//! The full model on the shipped configs: the seed's result, invariants of
//! the flow, divergence detection and bad input.

use gastric_mill::ModelError;
use gastric_mill::activation::{Drive, spikes};
use gastric_mill::config::parse_toml;
use gastric_mill::geometry::{shipped_file, shipped_model, shipped_pattern};
use gastric_mill::integrator::OdeSystem;
use gastric_mill::model::{
    IntegratorKind, LC, MillModel, MillState, N_MUSCLES, Source, scaled_muscles,
};
use gastric_mill::muscle_hill::HillParams;
use gastric_mill::ossicle_kin::Config;
use gastric_mill::pattern::{BurstPattern, drives};
use gastric_mill::run_config::RunConfig;
use gastric_mill::scaling::ScaleEntry;
use gastric_mill::simulate::{RunOptions, RunOutcome, run};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::ops::ControlFlow;

fn preset(name: &str) -> BurstPattern {
    let src = shipped_pattern(name).unwrap();
    let p: BurstPattern = parse_toml(&src.name, &src.text).unwrap();
    p.validate(&src.name).unwrap();
    p
}

fn run_pattern(model: &MillModel, cfg: &RunConfig, p: &BurstPattern, duration: f64) -> RunOutcome {
    let d = drives(&p.generate(duration), model.drive_params(), &p.name).unwrap();
    let opts = RunOptions {
        duration,
        lag_every: None,
        trace: true,
    };
    run(
        model,
        cfg,
        &d,
        p.cycle_starts(duration),
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )
    .unwrap()
}

fn constant_drives(n: gastric_mill::model::NeuronRates) -> gastric_mill::model::Drives {
    n.map(Drive::Constant)
}

/// Loads the shipped model with one file's text edited.
fn edited_model(
    file: &str,
    edit: impl Fn(&str) -> String,
) -> Result<(MillModel, RunConfig), ModelError> {
    let patch = |name: &str| -> Result<Source, ModelError> {
        let mut s = shipped_file(name)?;
        if name == file {
            s.text = edit(&s.text);
        }
        Ok(s)
    };
    MillModel::load(&patch("default.toml")?, |_, name| patch(name))
}

#[test]
fn proctolin_rhythm_moves_the_medial_tooth_further_forward_while_the_lateral_teeth_are_closed() {
    // Seed, section 4: the proctolin rhythm gives a larger forward movement of
    // the medial tooth while the lateral teeth are closed (cut-and-grind-like).
    let (model, cfg) = crate::seed_method();
    let (sp, pr) = (preset("spontaneous"), preset("proctolin"));
    let a = run_pattern(&model, &cfg, &sp, 5.0 * sp.period);
    let b = run_pattern(&model, &cfg, &pr, 5.0 * pr.period);
    assert!(a.divergence.is_none() && b.divergence.is_none());
    assert!(a.summary.cycles >= 3 && b.summary.cycles >= 3);
    let (fa, fb) = (
        a.summary.forward_while_closed,
        b.summary.forward_while_closed,
    );
    assert!(fb > 1.05 * fa, "proctolin {fb} mm vs spontaneous {fa} mm");
    // And the proctolin cycles are cut-and-grind.
    assert_eq!(b.summary.cut_and_grind, b.summary.cycles, "{:?}", b.summary);
    // The shipped model is the seed's, unchanged: the values `cargo xtask
    // simulate` wrote at ebd88e8, before the transform grew beyond eq. 4
    // (a regression guard; 1e-12 leaves room for another libm only).
    for (got, was) in [
        (fa, 1.9537187977260893),
        (fb, 2.2020590687444335),
        (a.summary.forward_excursion, 4.241696576865142),
        (b.summary.gap_closed, 3.06721526794067),
    ] {
        assert!((got / was - 1.0).abs() < 1e-12, "{got} against {was}");
    }
}

#[test]
fn rest_state_is_a_fixed_point_without_drive() {
    let (model, cfg) = shipped_model().unwrap();
    let d = constant_drives([0.0; 7]);
    let y = model.rest_state().unwrap();
    // The CE rest lengths are solved to 1e-10 of the muscle length, which
    // leaves series-elastic tensions below 1e-6 mN: the bound.
    let dy = model.system(&d).rhs(0.0, &y);
    assert!(dy.amax() < 1e-9, "|dy/dt| = {}", dy.amax());
    let opts = RunOptions {
        duration: 2.0,
        lag_every: None,
        trace: true,
    };
    let out = run(
        &model,
        &cfg,
        &d,
        vec![],
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )
    .unwrap();
    assert!(out.motion_mm < 1e-9, "moved {} mm", out.motion_mm);
}

#[test]
fn constant_drive_settles_into_equilibrium() {
    // Bound: every generalised force below 1e-3 mN (mN mm for angles),
    // against muscle forces of order 100 mN.
    let (model, cfg) = shipped_model().unwrap();
    let d = constant_drives([0.8, 0.6, 0.7, 0.5, 0.0, 0.0, 0.0]);
    let mut last: Option<MillState> = None;
    let sys = model.system(&d);
    let grid = gastric_mill::integrator::OutputGrid::new(0.0, 20.0, 1.0).unwrap();
    gastric_mill::integrator::Method::integrate(
        &cfg.method().unwrap(),
        &sys,
        &grid,
        model.rest_state().unwrap(),
        |_, y| {
            last = Some(*y);
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    let y = last.unwrap();
    let q: Config = y.fixed_rows::<10>(0).into_owned();
    let t = model.total_force(&q, &y);
    assert!(t.amax() < 1e-3, "residual generalised force {}", t.amax());
    assert!(sys.rhs(20.0, &y).amax() < 1e-3);
}

#[test]
fn divergence_stops_the_run_naming_time_and_quantity() {
    let (model, cfg) = edited_model("default.toml", |t| {
        t.replace(
            "cusp_box_min = [-15.0, -25.0, -25.0]",
            "cusp_box_min = [-15.0, 0.0, -25.0]",
        )
    })
    .unwrap();
    let p = preset("proctolin");
    let d = drives(&p.generate(10.0), model.drive_params(), "p").unwrap();
    let mut rows = 0;
    let opts = RunOptions {
        duration: 10.0,
        lag_every: None,
        trace: true,
    };
    let out = run(
        &model,
        &cfg,
        &d,
        p.cycle_starts(10.0),
        &opts,
        |_| {
            rows += 1;
            ControlFlow::Continue(())
        },
        |_| {},
    )
    .unwrap();
    let div = out
        .divergence
        .expect("the medial cusp leaves the shrunken box");
    // Typed: which check, and where.
    assert!(
        matches!(
            div,
            gastric_mill::simulate::Divergence::CuspOutOfBox {
                cusp: "medial cusp",
                ..
            }
        ),
        "{div:?}"
    );
    assert!(
        div.what().contains("medial cusp") && div.what().contains("cusp_box"),
        "{}",
        div.what()
    );
    assert!(div.t() > 0.0 && div.t() < 2.0, "t = {}", div.t());
    assert_eq!(out.t_end + cfg.solver.output_step, div.t());
    assert_eq!(
        rows as f64,
        (out.t_end / cfg.solver.output_step).round() + 1.0
    );
}

#[test]
fn adaptive_integration_matches_rk4_within_a_micrometre() {
    let (model, cfg) = crate::seed_method();
    let p = preset("proctolin");
    let rk4 = run_pattern(&model, &cfg, &p, 12.0);
    let mut solver = cfg.solver;
    solver.integrator = IntegratorKind::Adaptive;
    let ad = run_pattern(&model, &cfg.clone().with_solver(solver), &p, 12.0);
    let err = rk4
        .trace
        .medial_y
        .iter()
        .zip(&ad.trace.medial_y)
        .chain(rk4.trace.lateral_x.iter().zip(&ad.trace.lateral_x))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // RK4 at 1 ms is itself about 4 um from a tight reference (docs/performance.md).
    assert!(err < 10e-3, "RK4 and adaptive differ by {err} mm");
    assert!(
        ad.stats.rhs_evals < rk4.stats.rhs_evals,
        "{:?} vs {:?}",
        ad.stats,
        rk4.stats
    );
}

#[test]
fn shipped_muscle_sets_are_gm1_scaled_by_the_table() {
    let skel = gastric_mill::geometry::shipped_geometry().unwrap();
    let gm1: HillParams = parse_toml("gm1.toml", &shipped_file("gm1.toml").unwrap().text).unwrap();
    let table: BTreeMap<String, ScaleEntry> =
        parse_toml("scaling.toml", &shipped_file("scaling.toml").unwrap().text).unwrap();
    let expected = scaled_muscles(&skel, &gm1, &table, "scaling.toml").unwrap();
    let shipped: BTreeMap<String, HillParams> =
        parse_toml("muscles.toml", &shipped_file("muscles.toml").unwrap().text).unwrap();
    assert_eq!(
        shipped, expected,
        "regenerate with `cargo xtask scale-muscles`"
    );
    // The isometric example uses the assumed set, the fixtures' ground truth.
    let iso: gastric_mill::isometric::IsometricConfig = parse_toml(
        "gm1_20hz.toml",
        include_str!("../../../../configs/isometric/gm1_20hz.toml"),
    )
    .unwrap();
    let truth: gastric_mill::fit::ParamSet = parse_toml(
        "truth.toml",
        include_str!("../../../../fixtures/gm1/truth.toml"),
    )
    .unwrap();
    assert_eq!(iso.muscle, truth.muscle);
}

#[test]
fn bad_model_input_names_file_and_key() {
    let e = edited_model("default.toml", |t| {
        t.replace("[solver]\n", "[solver]\nstep = 1\n")
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("default.toml") && e.contains("step"), "{e}");
    let e = edited_model("default.toml", |t| {
        t.replace(r#"DG = ["gm4"]"#, r#"DG = ["gm5"]"#)
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("innervation.DG") && e.contains("gm5"), "{e}");
    let e = edited_model("default.toml", |t| {
        t.replace(r#"DG = ["gm4"]"#, r#"DG = ["gm1"]"#)
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("gm1") && e.contains("already innervated by"),
        "{e}"
    );
    let e = edited_model("default.toml", |t| {
        t.replace("[innervation]\n", "[innervation]\nXY = [\"gm4\"]\n")
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("innervation.XY") && e.contains("unknown neuron"),
        "{e}"
    );
    let e = edited_model("default.toml", |t| t.replace("dt = 0.001", "dt = -0.001"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("solver.dt"), "{e}");
    let e = edited_model("muscles.toml", |t| t.replacen("f_max = ", "f_max = -", 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("muscles.toml") && e.contains("gm1") && e.contains("f_max"),
        "{e}"
    );
    let e = edited_model("muscles.toml", |t| t.replacen("l_c0 = ", "l_c0 = 1", 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gm1.l_c0 + gm1.series.rest_length") && e.contains("scale-muscles"),
        "{e}"
    );
    let e = edited_model("geometry.toml", |t| {
        t.replace(
            r#"body = "P1", at = [0.8, -5.0, 1.0]"#,
            r#"body = "P6", at = [0.8, -5.0, 1.0]"#,
        )
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("geometry.toml") && e.contains("paths.gm1.to.body"),
        "{e}"
    );
}

#[test]
fn bad_motor_input_names_file_and_key() {
    let (model, cfg) = shipped_model().unwrap();
    let bad = |edit: &dyn Fn(&str) -> String| {
        let src = shipped_pattern("spontaneous").unwrap();
        let p: BurstPattern = parse_toml("p.toml", &edit(&src.text))?;
        p.validate("p.toml")
    };
    let e = bad(&|t| t.replace("duty = 0.19", "duty = 1.5"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("p.toml") && e.contains("neurons.LG.duty") && e.contains("(0, 1]"),
        "{e}"
    );
    let e = bad(&|t| t.replace("[neurons.DG]", "[neurons.XX]"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("neurons.XX") && e.contains("unknown neuron"),
        "{e}"
    );
    let e = bad(&|t| t.replace("period = 9.0", "period = -9.0"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("period"), "{e}");
    let e = bad(&|t| t.replace("cells = 4", "cels = 4"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cels"), "{e}");
    // Spikes of a neuron type the model does not know.
    let table = spikes::parse_csv("s.csv", "neuron,time_s\nGM,0.1\nXYZ,0.2\n").unwrap();
    let e = drives(&table, model.drive_params(), "s.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.csv") && e.contains("XYZ"), "{e}");
    // A negative duration.
    let opts = RunOptions {
        duration: -1.0,
        lag_every: None,
        trace: true,
    };
    let e = run(
        &model,
        &cfg,
        &constant_drives([0.0; 7]),
        vec![],
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("duration"), "{e}");
}

/// The rest state with Theta moved by `dq` (the translations by up to
/// 0.5 mm, the angles by up to 0.05 rad) and each CE at `ce` times its
/// optimal length.
fn displaced(model: &MillModel, dq: &[f64], ce: &[f64]) -> MillState {
    let mut y = model.rest_state().unwrap();
    for i in 0..10 {
        y[i] += dq[i] * if i < 2 { 0.5 } else { 0.05 };
    }
    for i in 0..N_MUSCLES {
        y[LC + i] = ce[i] * model.muscles()[i].l_c0();
    }
    y
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn the_flow_never_increases_the_elastic_energy_with_ce_lengths_frozen(
        dq in proptest::collection::vec(-1.0..1.0f64, 10),
        ce in proptest::collection::vec(0.97..1.02f64, N_MUSCLES),
    ) {
        // With CE lengths frozen the total generalised force is the gradient of
        // the elastic energy E, so along the flow r = -eps s T (eq. 8),
        // dE/dt = T . r = -sum eps_k s_k T_k^2 <= 0.
        let (model, _) = shipped_model().unwrap();
        let y = displaced(&model, &dq, &ce);
        let q: Config = y.fixed_rows::<10>(0).into_owned();
        let t = model.total_force(&q, &y);
        let rate = model.skeleton().flow(&t);
        let analytic = t.dot(&rate);
        prop_assert!(analytic <= 0.0);
        let h = 1e-6 / rate.amax().max(1e-12);
        let numeric = (model.elastic_energy(&(q + rate * h), &y) - model.elastic_energy(&(q - rate * h), &y)) / (2.0 * h);
        prop_assert!((numeric - analytic).abs() <= 1e-5 * (1.0 + analytic.abs()), "dE/dt {} vs T.r {}", numeric, analytic);
    }

    #[test]
    fn the_analytic_linearisation_keeps_the_structure_it_promises(
        dq in proptest::collection::vec(-1.0..1.0f64, 10),
        ce in proptest::collection::vec(0.9..1.1f64, N_MUSCLES),
        act in proptest::collection::vec(0.0..1.0f64, N_MUSCLES),
        n in proptest::collection::vec(0.0..1.5f64, 7),
    ) {
        // The Rosenbrock factorisation trusts the arrow structure
        // (re-checked only in debug builds): it is held here at any state.
        use gastric_mill::integrator::Linearize;
        let (model, _) = shipped_model().unwrap();
        let mut y = displaced(&model, &dq, &ce);
        for i in 0..N_MUSCLES {
            y[gastric_mill::model::A + i] = act[i];
        }
        let d = constant_drives(std::array::from_fn(|k| n[k]));
        let sys = model.system(&d);
        let mut jac = nalgebra::SMatrix::zeros();
        let (_, lin) = sys.rhs_and_linearize(0.5, &y, &mut jac);
        prop_assert!(lin.holds(&jac), "{lin:?}");
        // And the check can fail: a forbidden entry breaks it.
        let gastric_mill::integrator::Structure::Arrow { dense, diagonal } = lin.structure else {
            return Err(TestCaseError::fail("the mill promises an arrow structure"));
        };
        if diagonal >= 2 {
            jac[(dense, dense + 1)] = 1.0;
            prop_assert!(!lin.holds(&jac));
        }
    }

    #[test]
    fn every_output_is_finite_for_any_drive_in_range(n in proptest::collection::vec(0.0..2.0f64, 4)) {
        let (model, cfg) = shipped_model().unwrap();
        let d = constant_drives([n[0], n[1], n[2], n[3], 0.0, 0.0, 0.0]);
        let opts = RunOptions { duration: 3.0, lag_every: None, trace: true };
        let mut finite = true;
        let out = run(&model, &cfg, &d, vec![], &opts, |o| {
            finite &= o.theta.iter().chain(o.tensions.iter()).chain(o.activation.iter()).all(|v| v.is_finite());
            ControlFlow::Continue(())
        }, |_| {}).unwrap();
        prop_assert!(out.divergence.is_none(), "{:?}", out.divergence);
        prop_assert!(finite);
    }
}

/// States along a proctolin run (RK4), every `every` s: realistic points at
/// which to test the linearisation.
fn states_along_run(duration: f64, every: f64) -> Vec<(f64, MillState)> {
    use gastric_mill::integrator::{Method, OutputGrid, Rk4};
    let (model, _) = shipped_model().unwrap();
    let p = preset("proctolin");
    let d = drives(&p.generate(duration), model.drive_params(), &p.name).unwrap();
    let grid = OutputGrid::new(0.0, duration, every).unwrap();
    let mut out = vec![];
    Rk4::new(1e-3)
        .unwrap()
        .integrate(
            &model.system(&d),
            &grid,
            model.rest_state().unwrap(),
            |t, y| {
                out.push((t, *y));
                ControlFlow::Continue(())
            },
        )
        .unwrap();
    out
}

#[test]
fn linearization_is_the_jacobian_up_to_the_path_curvature() {
    // The analytic block (Theta, CE lengths, activations) plus the term it
    // leaves out, the path curvature at frozen tensions sum_i w_i F_i
    // d2 l_i / dTheta2 (computed here by differences of J(Theta)^T F), equals
    // the central-difference Jacobian of the derivative.
    use gastric_mill::model::{E, N_STATE, N_STIFF};
    use gastric_mill::ossicle_kin::Lengths;
    use nalgebra::SMatrix;
    let (model, _) = shipped_model().unwrap();
    let n = [0.0; 7]; // the block does not depend on the drives
    let skel = model.skeleton();
    // From 1.5 s: at rest every path sits exactly at its slack length, the
    // springs' kink, where a central difference averages the two sides.
    for (t, y) in states_along_run(12.0, 1.5).into_iter().skip(1) {
        let mut j = SMatrix::<f64, N_STATE, N_STATE>::zeros();
        model.linearization(&y, &mut j);
        let q: Config = y.fixed_rows::<10>(0).into_owned();
        let tensions: Lengths = model.observe(t, &y, &n).tensions;
        let frozen = |q: &Config| {
            let (_, jac) = skel.lengths_and_jacobian(q);
            skel.flow(&skel.generalized_force(&jac, &tensions))
        };
        let mut worst: f64 = 0.0;
        let mut skipped = 0;
        for c in 0..N_STIFF {
            let h = 1e-5 * (1.0 + y[c].abs());
            let at = |dx: f64| {
                let mut yc = y;
                yc[c] += dx;
                model.derivative(&yc, &n).0
            };
            let f0 = at(0.0);
            let central = |h: f64| (at(h) - at(-h)) / (2.0 * h);
            // Richardson: O(h^4), so the springs' curvature does not blur it.
            let fd = (central(h / 2.0) * 4.0 - central(h)) / 3.0;
            // fwd - bwd is h f'' where smooth, a jump (independent of h) at a
            // kink: delta(h) - 2 delta(h/2) vanishes only where smooth.
            let delta = |h: f64| (at(h) - f0 * 2.0 + at(-h)) / h;
            let kink = delta(h) - delta(h / 2.0) * 2.0;
            let mut expect = fd;
            if c < 10 {
                let (mut qp, mut qm) = (q, q);
                qp[c] += h;
                qm[c] -= h;
                let curvature = (frozen(&qp) - frozen(&qm)) / (2.0 * h);
                for r in 0..10 {
                    expect[r] -= curvature[r];
                }
            }
            let scale = fd.rows(0, N_STIFF).amax().max(1.0);
            for r in 0..N_STIFF {
                // A kink within the stencil (a muscle exactly slack, an
                // activation within h of 0, a piece boundary of the
                // regularised eq. 1) is no test of the derivative.
                if kink[r].abs() > 1e-3 * scale {
                    skipped += 1;
                    continue;
                }
                let e = (j[(r, c)] - expect[r]).abs() / scale;
                worst = worst.max(e);
            }
            // The electrical activities are explicit: no entry is read there,
            // but the derivative really does not feed back from the block.
            assert!(
                fd.rows(E, 7).amax() < 1e-6,
                "t = {t}: e depends on column {c}"
            );
        }
        assert!(worst < 1e-3, "t = {t}: relative error {worst:e}");
        assert!(
            skipped < N_STIFF * N_STIFF / 20,
            "t = {t}: {skipped} entries at kinks"
        );
    }
}

#[test]
fn rosenbrock_matches_a_fine_reference_with_a_fraction_of_the_work() {
    let (model, cfg) = shipped_model().unwrap();
    let p = preset("proctolin");
    let with = |integrator, dt: f64, tol: f64| {
        let mut s = cfg.solver;
        s.integrator = integrator;
        s.dt = dt;
        s.rtol = tol;
        s.atol = tol;
        run_pattern(&model, &cfg.clone().with_solver(s), &p, 20.0)
    };
    let reference = with(IntegratorKind::Rk4, 2.5e-4, 1e-6);
    let rk4 = with(IntegratorKind::Rk4, 1e-3, 1e-6);
    let ros = with(IntegratorKind::Rosenbrock, 1e-3, 1e-5);
    let err = |o: &RunOutcome| {
        let r = &reference.trace;
        let t = &o.trace;
        r.medial_y
            .iter()
            .zip(&t.medial_y)
            .chain(r.lateral_x.iter().zip(&t.lateral_x))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    // docs/performance.md: about 1 um against RK4's 4 um at the seed's 1 ms.
    assert!(err(&ros) < 3e-3, "Rosenbrock error {} mm", err(&ros));
    assert!(err(&ros) < err(&rk4), "{} vs RK4 {}", err(&ros), err(&rk4));
    assert!(
        3 * ros.stats.rhs_evals < rk4.stats.rhs_evals,
        "{:?} vs {:?}",
        ros.stats,
        rk4.stats
    );
    let (a, b) = (&ros.summary, &reference.summary);
    assert!((a.forward_while_closed / b.forward_while_closed - 1.0).abs() < 1e-3);
}

#[test]
fn a_run_without_the_figure_trace_has_the_same_metrics() {
    let (model, cfg) = shipped_model().unwrap();
    let p = preset("proctolin");
    let d = drives(&p.generate(12.0), model.drive_params(), &p.name).unwrap();
    let go = |trace| {
        let opts = RunOptions {
            duration: 12.0,
            lag_every: None,
            trace,
        };
        let sink = |_: &gastric_mill::model::Observation| ControlFlow::Continue(());
        run(&model, &cfg, &d, p.cycle_starts(12.0), &opts, sink, |_| {}).unwrap()
    };
    let (with, without) = (go(true), go(false));
    assert!(with.trace.t.len() > 100);
    assert!(without.trace.t.is_empty());
    assert_eq!(with.summary, without.summary);
    assert_eq!(with.stats, without.stats);
}

#[test]
fn rosenbrock_handles_food_between_the_teeth_like_rk4() {
    // The food load adds its own stiffness to the linearisation (Gauss-Newton
    // term of the squeeze); a run that squeezes it agrees with RK4.
    use gastric_mill::ossicle_kin::{ExternalLoad, LoadConfig};
    let food = ExternalLoad::new(LoadConfig::Food {
        diameter: 4.5,
        stiffness: 50.0,
    })
    .unwrap();
    let (model, cfg) = shipped_model().unwrap();
    let model = model.with_load(food);
    let p = preset("proctolin");
    let with = |integrator, dt: f64| {
        let mut s = cfg.solver;
        s.integrator = integrator;
        s.dt = dt;
        s.rtol = 1e-6;
        s.atol = 1e-6;
        run_pattern(&model, &cfg.clone().with_solver(s), &p, 12.0)
    };
    let (rk4, ros) = (
        with(IntegratorKind::Rk4, 2.5e-4),
        with(IntegratorKind::Rosenbrock, 1e-3),
    );
    // The food is squeezed: the closed gap stays above the unloaded 3.1 mm.
    assert!(rk4.summary.gap_closed > 3.3, "{:?}", rk4.summary);
    let err = rk4
        .trace
        .lateral_x
        .iter()
        .zip(&ros.trace.lateral_x)
        .chain(rk4.trace.medial_y.iter().zip(&ros.trace.medial_y))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 5e-3, "Rosenbrock vs RK4 with food: {err} mm");
}

#[test]
fn the_chewing_metrics_do_not_depend_on_the_output_step() {
    let p = preset("proctolin");
    for integrator in [IntegratorKind::Rk4, IntegratorKind::Rosenbrock] {
        let summary = |output_step: f64| {
            let (base, cfg) = shipped_model().unwrap();
            let mut s = cfg.solver;
            s.integrator = integrator;
            s.rtol = 2e-4;
            s.atol = 2e-4;
            s.output_step = output_step;
            run_pattern(&base, &cfg.with_solver(s), &p, 40.0).summary
        };
        let (coarse, fine) = (summary(0.01), summary(0.001));
        for (name, a, b) in [
            (
                "forward_while_closed",
                coarse.forward_while_closed,
                fine.forward_while_closed,
            ),
            (
                "forward_excursion",
                coarse.forward_excursion,
                fine.forward_excursion,
            ),
            ("gap_closed", coarse.gap_closed, fine.gap_closed),
            ("closure_phase", coarse.closure_phase, fine.closure_phase),
        ] {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs(),
                "{integrator:?} {name}: {a} at 10 ms output, {b} at 1 ms"
            );
        }
    }
}

#[test]
fn the_forward_movement_while_closed_is_smooth_in_the_parameters() {
    // A gap that closes and reopens, sampled every 1 ms, while the medial
    // cusp moves forward at 1 mm/s; shifting the gap by 1e-5 s moves its
    // crossings across samples. Counting whole intervals only, the metric
    // would jump by a sample's 1 um every few shifts; with the closed share
    // it moves by the shift's 0.01 um.
    use gastric_mill::chewing::{AnalysisParams, CuspSample, analyse};
    let p = AnalysisParams::default();
    let fwc = |shift: f64| {
        let samples: Vec<CuspSample> = (0..=1000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                CuspSample {
                    t,
                    medial_y: -t,
                    gap: 5.0 - 2.0 * (std::f64::consts::PI * (t - shift)).sin(),
                }
            })
            .collect();
        analyse(&samples, 0.0, 1.0, 5.0, &p)
            .unwrap()
            .forward_while_closed
    };
    let v: Vec<f64> = (0..200).map(|k| fwc(1e-5 * k as f64)).collect();
    let largest = v
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        largest < 2e-7,
        "a step of {largest} mm for a shift of 1e-5 s"
    );
    // The closed interval is where 2 sin(pi (t - s)) >= 1: from 1/6 + s to 5/6 + s.
    assert!((v[0] - 2.0 / 3.0).abs() < 1e-6, "{}", v[0]);
}

#[test]
fn the_closed_share_of_an_interval_follows_the_crossing() {
    use gastric_mill::chewing::closed_share;
    assert_eq!(closed_share(3.0, 3.5, 4.0), 1.0);
    assert_eq!(closed_share(5.0, 4.5, 4.0), 0.0);
    assert!((closed_share(5.0, 3.0, 4.0) - 0.5).abs() < 1e-15);
    assert!((closed_share(3.0, 5.0, 4.5) - 0.75).abs() < 1e-15);
    assert_eq!(closed_share(4.0, 4.0, 4.0), 1.0);
}

#[test]
fn per_muscle_activation_changes_only_its_muscle_and_unknown_muscles_are_named() {
    let (shipped, _) = shipped_model().unwrap();
    let (m, _) = edited_model("default.toml", |t| {
        format!("{t}\n[muscle_activation.gm4]\nfacilitation = 1.0\naugmentation = {{ gain = 2.0, tau = 6.0, half_drive = 0.05 }}\n")
    })
    .unwrap();
    let gm4 = gastric_mill::model::MUSCLES
        .iter()
        .position(|n| *n == "gm4")
        .unwrap();
    for (i, (a, b)) in shipped
        .activation_params()
        .iter()
        .zip(m.activation_params())
        .enumerate()
    {
        assert_eq!(a == b, i != gm4, "muscle {i}");
    }
    assert_eq!(m.activation_params()[gm4].facilitation, 1.0);
    // The augmentation state of gm4 moves under drive, the others' stay at 0.
    let y = m.rest_state().unwrap();
    let (dy, _) = m.derivative(&y, &[1.0; 7]);
    for i in 0..7 {
        let dx = dy[gastric_mill::model::X + i];
        assert_eq!(dx != 0.0, i == gm4, "muscle {i}: dx/dt = {dx}");
    }
    let e = edited_model("default.toml", |t| {
        format!("{t}\n[muscle_activation.gm5]\ngain = 2.0\n")
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("muscle_activation.gm5") && e.contains("unknown muscle"),
        "{e}"
    );
    let e = edited_model("default.toml", |t| {
        format!("{t}\n[muscle_activation.gm4]\ntau_a = -1.0\n")
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("[muscle_activation.gm4]") && e.contains("tau_a"),
        "{e}"
    );
}

#[test]
fn a_modulator_scales_the_transform_of_the_muscles_it_names() {
    use gastric_mill::modulator::Modulator;
    let (shipped, _) = shipped_model().unwrap();
    let m = Modulator::resolve("proctolin", |_| unreachable!()).unwrap();
    assert_eq!(m.config.pattern.as_deref(), Some("proctolin"));
    let modulated = m.apply(&shipped).unwrap();
    assert_ne!(modulated.hash(), shipped.hash());
    for (a, b) in shipped
        .activation_params()
        .iter()
        .zip(modulated.activation_params())
    {
        assert_eq!(b.gain, 1.5 * a.gain);
        assert_eq!(b.facilitation, 0.85 * a.facilitation);
        assert_eq!(b.tau_a, a.tau_a);
    }
    let bad = gastric_mill::model::Source {
        name: "bad.toml".into(),
        text: "name = \"x\"\nnote = \"n\"\n[muscles.all]\ntau_a = 0.0\n".into(),
    };
    let e = Modulator::load(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("muscles.all.tau_a"),
        "{e}"
    );
}
