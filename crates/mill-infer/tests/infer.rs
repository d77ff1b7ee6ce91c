//! The inverse problem on the mill: bad input refused before any run, and a
//! small recovery from a synthetic target.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use mill_infer::{
    Effort, Execution, InferSpec, Outcome, Shard, checkpoint_json, infer, infer_with,
    read_checkpoint, synthetic_target,
};
use mill_model::overrides::Overrides;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::Duration;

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

/// The inference of `spec` stopped after `stage`, its last checkpoint's
/// text, and the outcome of the inference resumed from that text (both
/// parts counted in `effort`).
fn stopped_and_resumed(spec: &InferSpec, stage: usize, effort: &Effort) -> (String, Outcome) {
    let mut saved = String::new();
    let how = Execution {
        early_rejection: true,
        effort,
        shard: None,
    };
    let e = infer_with(
        spec,
        None,
        &mut |st| {
            saved = checkpoint_json(spec, st);
            if st.stage() == stage {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        &mut |_, _| {},
        &how,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains(&format!("stopped at stage {stage}")),
        "{e}"
    );
    let resume = read_checkpoint(spec, "cp.json", &saved).unwrap();
    let out = infer_with(
        spec,
        Some(resume),
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
        &how,
    )
    .unwrap();
    (saved, out)
}

/// `spec`'s inference as `n` shards at once (threads here, processes on a
/// cluster) exchanging through `exchange`: each one's outcome and runs.
fn sharded(spec: &InferSpec, n: usize, exchange: &Path) -> Vec<(Outcome, u64)> {
    std::thread::scope(|s| {
        let runs: Vec<_> = (0..n)
            .map(|i| {
                s.spawn(move || {
                    let shard =
                        Shard::new(i, n, exchange.to_owned(), Duration::from_secs(600)).unwrap();
                    let effort = Effort::default();
                    let how = Execution {
                        early_rejection: true,
                        effort: &effort,
                        shard: Some(&shard),
                    };
                    let go = &mut |_: &_| ControlFlow::Continue(());
                    let out = infer_with(spec, None, go, &mut |_, _| {}, &how).unwrap();
                    shard.finish().unwrap();
                    (out, effort.counts().runs)
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    })
}

#[test]
fn a_small_posterior_holds_the_truth_and_resumes_to_the_same_particles() {
    let dir = tempfile::tempdir().unwrap();
    let target = truth_target(dir.path());
    assert!(target.starts_with("# SYNTHETIC"));
    let spec = load(dir.path(), SPEC, &target).unwrap();
    assert_eq!(spec.target.trajectory().unwrap().t.len(), 61);
    // Stopped after stage 2, its checkpoint through the file format,
    // resumed; runs stopped as soon as their likelihood rules them out.
    let early = Effort::default();
    let (saved, resumed) = stopped_and_resumed(&spec, 2, &early);
    let Outcome::Posterior(resumed) = resumed else {
        panic!("an SMC method gives a posterior");
    };
    // Unstopped, every run to its end: the same particles to the bit.
    let full = Effort::default();
    let how = Execution {
        early_rejection: false,
        effort: &full,
        shard: None,
    };
    let Outcome::Posterior(whole) = infer_with(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
        &how,
    )
    .unwrap() else {
        panic!();
    };
    assert_eq!(resumed, whole);
    let (e, f) = (early.counts(), full.counts());
    assert_eq!((e.runs, f.runs), (whole.simulations, whole.simulations));
    assert_eq!(f.stopped_early, 0);
    assert!((f.simulated_s - 6.0 * f.runs as f64).abs() < 1e-3 * f.runs as f64);
    // Most moves are rejected, and those runs stop; most of them late
    // (a proposal near its particle is ruled out only by its last
    // residuals), so the model time saved is smaller than their share.
    assert!(e.stopped_early > f.runs / 4, "{e:?}");
    assert!(e.simulated_s < f.simulated_s, "{e:?} against {f:?}");
    // Three processes' shards (threads here) exchanging through a folder:
    // each holds the unsharded particles; the exchange folder is removed.
    let exchange = dir.path().join("exchange");
    let three = sharded(&spec, 3, &exchange);
    for (_, runs) in &three {
        // Each ran about a third of the runs.
        assert!((*runs as f64 - f.runs as f64 / 3.0).abs() < 0.05 * f.runs as f64);
    }
    for (out, _) in &three {
        let Outcome::Posterior(st) = out else {
            panic!("an SMC method gives a posterior");
        };
        assert_eq!(**st, *whole);
    }
    assert!(!exchange.exists());
    // A shard whose partner never comes stops, naming it, after its own
    // share of the first batch is written; started again beside its
    // partner, it reads that share instead of running it again.
    let lone = Shard::new(0, 2, exchange.clone(), Duration::from_millis(300)).unwrap();
    let lone_effort = Effort::default();
    let how = Execution {
        early_rejection: true,
        effort: &lone_effort,
        shard: Some(&lone),
    };
    let e = infer_with(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
        &how,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("shard 1 of 2 wrote no results"), "{e}");
    let first_share = lone_effort.counts().runs;
    assert_eq!(first_share, 15); // half of the 30 particles
    let pair = sharded(&spec, 2, &exchange);
    for (out, _) in &pair {
        let Outcome::Posterior(st) = out else {
            panic!("an SMC method gives a posterior");
        };
        assert_eq!(**st, *whole);
    }
    assert_eq!(pair[0].1 + pair[1].1 + first_share, f.runs);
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
    let at_centre = -mill_infer::score(&spec, &centre);
    assert!(r.cost <= at_centre, "{} against {at_centre}", r.cost);
    let rep = mill_infer::report(&spec, &Outcome::Point(r));
    assert!(rep.text.contains("Best point by CMA-ES"), "{}", rep.text);
}

/// A chewing target: which lateral closer bursts (onset and duty) make
/// every steady cycle a squeeze.
const CHEWING: &str = r#"name = "squeeze"
pattern = "proctolin"
duration = 40.0

[target]
class = "squeeze"

[method]
kind = "abc"
particles = 24
seed = 2
keep_fraction = 0.5
max_moves = 4
max_simulations = 5000

[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 1e-4
atol = 1e-4
h_max = 0.05
output_step = 0.01

[[parameter]]
path = "pattern.neurons.LG.onset"
range = [0.0, 0.9]
source = "assumed (test)"

[[parameter]]
path = "pattern.neurons.LG.duty"
range = [0.15, 0.7]
source = "assumed (test)"
"#;

#[test]
fn bad_chewing_targets_are_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let good = "t,medial_y\n0.0,1.0\n";
    load(dir.path(), CHEWING, good).unwrap();
    let cases: Vec<(String, &str)> = vec![
        (
            CHEWING.replace("class = \"squeeze\"", "class = \"other\""),
            "no behaviour of its own",
        ),
        (
            CHEWING.replace("class = \"squeeze\"", "class = \"grind\""),
            "`cut-and-grind` or `squeeze`",
        ),
        (
            CHEWING.replace(
                "class = \"squeeze\"",
                "[target.metrics]\nclosure_fase = { value = 0.0, tolerance = 0.1 }",
            ),
            "not a chewing metric",
        ),
        (
            CHEWING.replace(
                "class = \"squeeze\"",
                "[target.metrics]\nclosure_phase = { value = 0.0, tolerance = 0.0 }",
            ),
            "target.metrics.closure_phase.tolerance",
        ),
        (
            CHEWING.replace(
                "class = \"squeeze\"",
                "[target.metrics]\nclosure_phase = { value = nan, tolerance = 0.1 }",
            ),
            "must be finite",
        ),
        (
            CHEWING.replace("class = \"squeeze\"", ""),
            "name a trajectory `file`",
        ),
        (
            CHEWING.replace("class = \"squeeze\"", "class = \"squeeze\"\nnoise_mm = 0.1"),
            "noise_mm",
        ),
        (
            CHEWING
                .replace("kind = \"abc\"", "kind = \"smc\"")
                .replace("keep_fraction", "ess_fraction"),
            "has no likelihood: use \"abc\"",
        ),
        (
            CHEWING.replace("keep_fraction = 0.5", "keep_fraction = 1.5"),
            "keep_fraction",
        ),
        (
            CHEWING.replace("pattern.neurons.LG.duty", "model.analysis.squeeze_phase"),
            "cannot be unknowns",
        ),
        // ABC is for chewing targets; a trajectory has a likelihood.
        (
            SPEC.replace("kind = \"smc\"", "kind = \"abc\"")
                .replace("ess_fraction", "keep_fraction"),
            "use \"smc\"",
        ),
    ];
    for (spec, says) in cases {
        let e = load(dir.path(), &spec, good).unwrap_err();
        assert!(e.contains(says), "expected `{says}` in: {e}");
        assert!(e.contains("i.toml"), "{e}");
    }
}

#[test]
fn abc_finds_patterns_whose_every_steady_cycle_is_a_squeeze_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = load(dir.path(), CHEWING, "").unwrap();
    let (saved, resumed) = stopped_and_resumed(&spec, 1, &Effort::default());
    let Outcome::Compatible(st) = resumed else {
        panic!("an ABC method gives a compatible set");
    };
    let whole = infer(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(
        whole,
        Outcome::Compatible(st.clone()),
        "resumed to the same particles"
    );
    assert!(st.done() && st.distance.iter().all(|d| *d <= 1.0));
    // The population's runs went four at a time into SIMD lanes: each
    // particle's distance is the one its run alone gives, to the bit.
    for (v, d) in st.samples().iter().zip(&st.distance) {
        assert_eq!(mill_infer::score(&spec, v).to_bits(), d.to_bits(), "{v:?}");
    }
    // Each particle's run, classed by the classifier itself (not through
    // the distance), has only squeeze steady cycles; the shipped pattern
    // (both closers at 0, cut-and-grind) is not among them.
    for v in st.samples() {
        let out = mill_sweep::sweep::simulate_point(&spec.runs, &spec.base, &v, None).unwrap();
        let steady = chewing::steady(&out.cycles);
        assert!(!steady.is_empty());
        assert!(
            steady
                .iter()
                .all(|c| c.class == chewing::CycleClass::Squeeze),
            "{v:?}: {:?}",
            steady.iter().map(|c| c.class).collect::<Vec<_>>()
        );
    }
    let base = mill_infer::score(&spec, &spec.base_values);
    assert!(base > 1.0, "the shipped pattern is cut-and-grind: {base}");
    // The closers' onsets are decided to early phases (docs/inverse.md,
    // example 2): the compatible set is a small share of the prior.
    let rep = mill_infer::report(&spec, &Outcome::Compatible(st.clone()));
    assert!(st.log_compatible.exp() < 0.5, "{}", rep.text);
    assert!(
        rep.text.contains("Compatible set by ABC-SMC"),
        "{}",
        rep.text
    );
    // A trajectory file's checkpoint is not this one's.
    let other = load(dir.path(), SPEC, "t,medial_y,lateral_x\n0.0,1.0,2.0\n").unwrap();
    assert!(read_checkpoint(&other, "cp.json", &saved).is_err());
}

/// A 2-D track seen from the front, its scale and offsets unknown.
const TRACK: &str = r#"name = "track"
pattern = "proctolin"
duration = 6.0

[target]
file = "target.csv"
view = "frontal"
columns = ["medial_v", "lateral_u", "lateral_v"]
noise = 1.0

[target.camera]
scale = [10.0, 40.0]
offset_u = [-50.0, 50.0]
offset_v = [-50.0, 50.0]
source = "assumed (test)"

[method]
kind = "smc"
particles = 30
seed = 4
ess_fraction = 0.5
max_moves = 6
max_simulations = 30000

[solver]
integrator = "rosenbrock"
dt = 0.001
rtol = 1e-4
atol = 1e-4
h_max = 0.05
output_step = 0.01

[[parameter]]
path = "muscles.gm6b.f_max"
factor = [0.5, 2.0]
source = "assumed (test)"
"#;

#[test]
fn a_track_with_unknown_scale_and_offsets_decides_the_closer_and_the_camera() {
    let dir = tempfile::tempdir().unwrap();
    // The truth: the shipped model seen at 20 units per mm, offsets 10, -5.
    // Without noise in the track (the likelihood still states 1 unit, 50 um
    // at this scale), the posterior is centred on the truth: a wrong
    // projection or reference would move it off. Calibration under noise
    // is the inference crate's SBC test.
    let placeholder = "t,medial_v,lateral_u,lateral_v\n0.0,0.0,0.0,0.0\n";
    let spec = load(dir.path(), TRACK, placeholder).unwrap();
    assert_eq!(spec.priors.len(), 4, "the closer and the camera's three");
    let rows = mill_infer::trajectory_text(&spec, &spec.base_values).unwrap();
    let cols = ["medial_v".into(), "lateral_u".into(), "lateral_v".into()];
    let track = mill_infer::synthetic_track(
        "truth",
        &rows,
        &cols,
        0.1,
        0.0,
        3,
        mill_infer::View::Frontal,
        [20.0, 10.0, -5.0],
    )
    .unwrap();
    assert!(track.starts_with("# SYNTHETIC"));
    let spec = load(dir.path(), TRACK, &track).unwrap();
    let Outcome::Posterior(st) = infer(
        &spec,
        None,
        &mut |_| ControlFlow::Continue(()),
        &mut |_, _| {},
    )
    .unwrap() else {
        panic!();
    };
    let rep = mill_infer::report(&spec, &Outcome::Posterior(st));
    for (m, truth) in rep.marginals.iter().zip([98.0, 20.0, 10.0, -5.0]) {
        assert!(
            (m.q05..=m.q95).contains(&truth) && m.shrinkage < 0.5,
            "{}: {truth} against [{}, {}], shrinkage {}\n{}",
            m.name,
            m.q05,
            m.q95,
            m.shrinkage,
            rep.text
        );
    }
    assert!(rep.text.contains("| camera.scale |") && rep.text.contains("frontal view"));
    // Bad tracks, refused by name.
    let good = "t,medial_v,lateral_u,lateral_v\n0.0,1.0,2.0,3.0\n";
    for (spec, says) in [
        (TRACK.replace("noise = 1.0", "noise = 0.0"), "target.noise"),
        (
            TRACK.replace("view = \"frontal\"", "view = \"ventral\""),
            "ventral",
        ),
        (
            TRACK.replace("\"lateral_v\"]", "\"lateral_w\"]"),
            "not a track column",
        ),
        (
            TRACK.replace("scale = [10.0, 40.0]", "scale = [10.0, 10.0]"),
            "target.camera.scale",
        ),
        (
            TRACK.replace("scale = [10.0, 40.0]", "scale = [-1.0, 10.0]"),
            "target.camera.scale",
        ),
        (
            TRACK.replace(
                "source = \"assumed (test)\"\n\n[method]",
                "source = \"\"\n\n[method]",
            ),
            "target.camera.source",
        ),
        (TRACK.replace("noise = 1.0", "noise_mm = 1.0"), "noise_mm"),
        (
            TRACK
                .replace("kind = \"smc\"", "kind = \"abc\"")
                .replace("ess_fraction", "keep_fraction"),
            "use \"smc\"",
        ),
    ] {
        let e = load(dir.path(), &spec, good).unwrap_err();
        assert!(e.contains(says), "expected `{says}` in: {e}");
    }
}

/// Every shipped inference file loads, and each synthetic target is what
/// its file's comment says it was made from: at the truth (the base
/// values, and the camera its header states) the residuals are the stated
/// noise, a chi-square within four of its standard deviations of the
/// number of observations.
#[test]
fn the_shipped_inference_files_load_and_their_targets_fit_their_truth() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files: Vec<_> = std::fs::read_dir(root.join("configs/inverse"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut fitted = 0;
    for f in &files {
        let spec = InferSpec::load(f, &Overrides::default())
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let Some(tr) = spec.target.trajectory() else {
            continue;
        };
        let camera: &[f64] = if tr.camera.is_some() {
            &[20.0, 3.0, -4.0] // proctolin-track.toml's header
        } else {
            &[]
        };
        let truth: Vec<f64> = spec.base_values[..spec.base_values.len() - camera.len()]
            .iter()
            .chain(camera)
            .copied()
            .collect();
        let ll = mill_infer::score(&spec, &truth);
        let n = (tr.t.len() * tr.columns.len()) as f64;
        let norm = -n * (tr.noise * (2.0 * std::f64::consts::PI).sqrt()).ln();
        let chi2 = 2.0 * (norm - ll);
        assert!(
            (chi2 - n).abs() < 4.0 * (2.0 * n).sqrt(),
            "{}: chi-square {chi2} of {n} observations",
            f.display()
        );
        fitted += 1;
    }
    assert!(fitted >= 2 && files.len() >= 4, "{files:?}");
}
