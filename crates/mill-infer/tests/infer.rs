//! The inverse problem on the mill: bad input refused before any run, and a
//! small recovery from a synthetic target.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use mill_infer::{InferSpec, Outcome, checkpoint_json, infer, read_checkpoint, synthetic_target};
use mill_model::overrides::Overrides;
use std::ops::ControlFlow;
use std::path::Path;

const SPEC: &str = r#"name = "small"
pattern = "proctolin"
duration = 6.0

[target]
file = "target.csv"
columns = ["medial_y", "lateral_x"]
noise_mm = 0.05

[method]
kind = "smc"
particles = 30
seed = 4
ess_fraction = 0.5
max_moves = 6
max_simulations = 20000

[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 1e-4
atol = 1e-4
h_max = 0.05
output_step = 0.01

[[parameter]]
path = "pattern.neurons.LG.duty"
range = [0.3, 0.7]
source = "assumed (test)"

[[parameter]]
path = "muscles.gm6b.f_max"
factor = [0.5, 2.0]
source = "assumed (test)"
"#;

fn load(dir: &Path, spec: &str, target: &str) -> Result<InferSpec, String> {
    std::fs::write(dir.join("i.toml"), spec).unwrap();
    std::fs::write(dir.join("target.csv"), target).unwrap();
    InferSpec::load(&dir.join("i.toml"), &Overrides::default()).map_err(|e| e.to_string())
}

/// The synthetic target of the shipped model (the truth: the base values).
fn truth_target(dir: &Path) -> String {
    let placeholder = "t,medial_y,lateral_x\n0.0,0.0,0.0\n";
    let spec = load(dir, SPEC, placeholder).unwrap();
    let rows = mill_infer::trajectory_text(&spec, &spec.base_values).unwrap();
    synthetic_target(
        "truth",
        &rows,
        &["medial_y".into(), "lateral_x".into()],
        0.1,
        0.05,
        3,
    )
    .unwrap()
}

#[test]
fn bad_targets_priors_and_budgets_are_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let good = "t,medial_y,lateral_x\n0.0,1.0,2.0\n0.1,1.0,2.0\n";
    load(dir.path(), SPEC, good).unwrap();
    let cases: Vec<(String, &str, &str)> = vec![
        (
            SPEC.into(),
            "t,medial_y,lateral_x\n0.0,nan,2.0\n",
            "not a finite number",
        ),
        (
            SPEC.into(),
            "t,medial_y,lateral_x\n0.2,1.0,2.0\n0.1,1.0,2.0\n",
            "increase strictly",
        ),
        (
            SPEC.into(),
            "t,medial_y,lateral_x\n0.1,1.0,2.0\n0.1,1.0,2.0\n",
            "increase strictly",
        ),
        (SPEC.into(), "t,medial_y\n0.0,1.0\n", "lateral_x"),
        (
            SPEC.into(),
            "t,medial_y,lateral_x\n0.0,1000.0,2.0\n",
            "are the positions in mm",
        ),
        (
            SPEC.into(),
            "t,medial_y,lateral_x\n60.0,1.0,2.0\n",
            "times in s",
        ),
        (SPEC.into(), "t,medial_y,lateral_x\n", "no observation rows"),
        (
            SPEC.replace("noise_mm = 0.05", "noise_mm = 0.0"),
            good,
            "noise_mm",
        ),
        (
            SPEC.replace("\"lateral_x\"]", "\"lateral_q\"]"),
            good,
            "not a cusp column",
        ),
        (
            SPEC.replace("range = [0.3, 0.7]", "range = [0.5, 0.5]"),
            good,
            "parameter[0]",
        ),
        (SPEC.replace("LG.duty", "LG.dutty"), good, "dutty"),
        (
            SPEC.replace("source = \"assumed (test)\"\n", ""),
            good,
            "parameter[0].source",
        ),
        (
            SPEC.replace("max_simulations = 20000", "max_simulations = 0"),
            good,
            "max_simulations",
        ),
        (
            SPEC.replace("max_simulations = 20000", "max_simulations = 1000000000000"),
            good,
            "at most 10^9",
        ),
        (
            SPEC.replace("particles = 30", "particles = 0"),
            good,
            "particles",
        ),
        (
            SPEC.replace("[target]", "design = \"grid\"\n[target]"),
            good,
            "`design`",
        ),
        (
            SPEC.replace("kind = \"smc\"", "kind = \"mcmc\""),
            good,
            "method",
        ),
        (
            SPEC.replace("factor = [0.5, 2.0]", "factor = [-2.0, -1.0]"),
            good,
            "parameter[1].factor",
        ),
        // A range whose end makes the model invalid (a negative strength).
        (
            SPEC.replace(
                "factor = [0.5, 2.0]",
                "factor = [-2.0, -1.0]\nscale = \"linear\"",
            ),
            good,
            "f_max",
        ),
    ];
    for (spec, target, says) in cases {
        let e = load(dir.path(), &spec, target).unwrap_err();
        assert!(e.contains(says), "expected `{says}` in: {e}");
        // Named by file: the inference file, the target or the config the path addresses.
        assert!(e.contains(".toml") || e.contains("target.csv"), "{e}");
    }
}

#[test]
fn a_small_posterior_holds_the_truth_and_resumes_to_the_same_particles() {
    let dir = tempfile::tempdir().unwrap();
    let target = truth_target(dir.path());
    assert!(target.starts_with("# SYNTHETIC"));
    let spec = load(dir.path(), SPEC, &target).unwrap();
    assert_eq!(spec.target.t.len(), 61);
    // Stopped after stage 2, its checkpoint through the file format, resumed.
    let mut saved = String::new();
    let e = infer(
        &spec,
        None,
        &mut |st| {
            saved = checkpoint_json(&spec, st);
            if st.stage == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("stopped at stage 2"), "{e}");
    let resume = read_checkpoint(&spec, "cp.json", &saved).unwrap();
    let Outcome::Posterior(resumed) = infer(
        &spec,
        Some(resume),
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
    )
    .unwrap() else {
        panic!("an SMC method gives a posterior");
    };
    let Outcome::Posterior(whole) = infer(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
    )
    .unwrap() else {
        panic!();
    };
    assert_eq!(resumed, whole);
    let whole = *whole;
    // The truth (the base values) inside each 90 % interval, which is
    // narrower than the prior's.
    let rep = mill_infer::report(&spec, &Outcome::Posterior(Box::new(whole.clone())));
    for (m, truth) in rep.marginals.iter().zip(&spec.base_values) {
        assert!(
            (m.q05..=m.q95).contains(truth),
            "{}: {truth} outside [{}, {}]",
            m.name,
            m.q05,
            m.q95
        );
        assert!(
            m.shrinkage < 0.5,
            "{}: the data should decide it ({})",
            m.name,
            m.shrinkage
        );
    }
    assert!(rep.text.contains("| pattern.neurons.LG.duty |") && rep.text.contains("decided"));
    // Another target's checkpoint is refused.
    let other = load(dir.path(), &SPEC.replace("seed = 4", "seed = 5"), &target).unwrap();
    let e = read_checkpoint(&other, "cp.json", &saved)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another inference"), "{e}");
}

#[test]
fn a_cmaes_file_gives_a_best_point_no_worse_than_its_start_within_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let target = truth_target(dir.path());
    let i = SPEC.find("[method]").unwrap();
    let j = SPEC.find("[solver]").unwrap();
    let spec_text = format!(
        "{}[method]\nkind = \"cmaes\"\nseed = 2\nmax_evaluations = 200\nmax_restarts = 1\nsigma0 = 0.3\ntol_fun = 1e-6\n\n{}",
        &SPEC[..i],
        &SPEC[j..]
    );
    let spec = load(dir.path(), &spec_text, &target).unwrap();
    let Outcome::Point(r) = infer(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
    )
    .unwrap() else {
        panic!("a CMA-ES file gives a point");
    };
    assert!(r.evaluations <= 200 && r.failed == 0, "{r:?}");
    for (v, p) in r.best.iter().zip(&spec.priors) {
        assert!((p.lower..=p.upper).contains(v), "{v} outside {p:?}");
    }
    // No worse than the ranges' centre, where the first search starts.
    let centre: Vec<f64> = spec.priors.iter().map(|p| p.value(0.5)).collect();
    let at_centre = -mill_infer::log_likelihood(&spec, &centre);
    assert!(r.cost <= at_centre, "{} against {at_centre}", r.cost);
    let rep = mill_infer::report(&spec, &Outcome::Point(r));
    assert!(rep.text.contains("Best point by CMA-ES"), "{}", rep.text);
}
