//! Models in SIMD lanes: every lane equals its one-at-a-time run to the bit
//! (the lanes do the scalar arithmetic lane by lane), a lane that diverges
//! is reported alone, and models that cannot share lanes are refused.

use gastric_mill::geometry::{load_model, shipped_pattern};
use gastric_mill::integrator::{F64s, IntegratorError, LaneEnd, Method, OutputGrid, Rk4, Stats};
use gastric_mill::model::{MillLanes, MillModel, MillState, lane_state};
use gastric_mill::overrides::{Override, Overrides};
use gastric_mill::pattern::{BurstPattern, drives};
use proptest::prelude::*;
use std::ops::ControlFlow;

fn model_with(sets: &[(&str, f64)]) -> MillModel {
    let set = Overrides::new(sets.iter().map(|(p, v)| Override::number(p, *v)).collect()).unwrap();
    load_model(None, &set).unwrap().0
}

fn proctolin(duration: f64, model: &MillModel) -> gastric_mill::model::Drives {
    let src = shipped_pattern("proctolin").unwrap();
    let p: BurstPattern = gastric_mill::config::parse_toml(&src.name, &src.text).unwrap();
    drives(&p.generate(duration), model.drive_params(), &p.name).unwrap()
}

/// States every 10 ms of one model, RK4 at 1 ms.
fn scalar_run(
    model: &MillModel,
    d: &gastric_mill::model::Drives,
    duration: f64,
) -> (Vec<MillState>, Result<Stats, IntegratorError>) {
    let grid = OutputGrid::new(0.0, duration, 0.01).unwrap();
    let mut out = vec![];
    let r = Rk4::new(1e-3).unwrap().integrate(
        &model.system(d),
        &grid,
        model.rest_state().unwrap(),
        |_, y| {
            out.push(*y);
            ControlFlow::Continue(())
        },
    );
    (out, r)
}

/// The same for four models in lanes: each lane's states, and how it ended.
fn lane_run(
    models: &[&MillModel; 4],
    d: &gastric_mill::model::Drives,
    duration: f64,
) -> (Vec<Vec<MillState>>, Vec<LaneEnd>) {
    let lanes = MillLanes::<4>::new(models, "test").unwrap();
    let grid = OutputGrid::new(0.0, duration, 0.01).unwrap();
    let mut out = vec![vec![]; 4];
    let ends = Rk4::new(1e-3).unwrap().integrate_lanes(
        &lanes.system(d),
        &grid,
        lanes.rest_state(),
        |_, y: &MillState<F64s<4>>, stop: &mut [bool]| {
            for (lane, o) in out.iter_mut().enumerate() {
                if !stop[lane] {
                    o.push(lane_state(y, lane));
                }
            }
        },
        |_, _, _, _, _| {},
    );
    (out, ends)
}

/// Bit patterns, so that a lane must match to the last bit (and NaN to NaN).
fn bits(states: &[MillState]) -> Vec<Vec<u64>> {
    states
        .iter()
        .map(|y| y.iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn every_lane_is_its_one_at_a_time_run_to_the_bit() {
    // Four parameter sets that differ in a muscle, the activation, the
    // suspension, the mobility and a tissue's attachment point, under the
    // proctolin rhythm for 3 s (every branch of the model is met: springs
    // slack and taut, shortening and lengthening CEs, bursts and pauses).
    let models = [
        model_with(&[]),
        model_with(&[
            ("muscles.gm1.f_max", 260.0),
            ("model.activation.tau_a", 0.15),
        ]),
        model_with(&[
            ("geometry.suspension.translation", 45.0),
            ("geometry.mobility.rotation", 0.004),
        ]),
        model_with(&[
            ("geometry.paths.ct1.from.at.0", 1.5),
            ("muscles.gm6b.v0", 6.0),
        ]),
    ];
    let duration = 3.0;
    let d = proctolin(duration, &models[0]);
    let refs = [&models[0], &models[1], &models[2], &models[3]];
    let (lanes, ends) = lane_run(&refs, &d, duration);
    for (lane, model) in models.iter().enumerate() {
        let (scalar, r) = scalar_run(model, &d, duration);
        assert_eq!(ends[lane].result, Ok(()));
        assert_eq!(ends[lane].stats, r.unwrap(), "lane {lane}'s work");
        assert_eq!(scalar.len(), lanes[lane].len());
        assert!(
            bits(&scalar) == bits(&lanes[lane]),
            "lane {lane} differs from its own run"
        );
    }
    // The lanes differ from one another (the test is not of one model four times).
    for lane in 1..4 {
        assert_ne!(bits(&lanes[0]), bits(&lanes[lane]), "lane {lane}");
    }
}

#[test]
fn a_lane_that_diverges_is_reported_alone_and_the_others_go_on() {
    // A mobility 10^4 times the shipped one (0.05 mm/(s mN)) takes RK4 at 1 ms far past its
    // stability limit: that lane blows up, the other three are untouched.
    let shipped = model_with(&[]);
    let wild = model_with(&[("geometry.mobility.translation", 500.0)]);
    let duration = 1.0;
    let d = proctolin(duration, &shipped);
    let (wild_alone, r) = scalar_run(&wild, &d, duration);
    let Err(IntegratorError::NonFinite { t, index }) = r else {
        panic!("the wild model was meant to diverge: {r:?}");
    };
    let refs = [&shipped, &wild, &shipped, &shipped];
    let (lanes, ends) = lane_run(&refs, &d, duration);
    assert_eq!(ends[1].result, Err(IntegratorError::NonFinite { t, index }));
    // The steps it took, the failing one included, as the run alone counts them.
    assert_eq!(ends[1].stats.steps, (t / 1e-3).round() as u64);
    for lane in [0, 2, 3] {
        assert_eq!(ends[lane].result, Ok(()));
    }
    let (alone, _) = scalar_run(&shipped, &d, duration);
    for lane in [0, 2, 3] {
        assert!(bits(&alone) == bits(&lanes[lane]), "lane {lane}");
    }
    // Up to its failure the wild lane is the wild model's own run, and
    // the observer saw it no further.
    assert!(bits(&wild_alone) == bits(&lanes[1]));
}

#[test]
fn models_that_cannot_share_lanes_are_refused_by_name() {
    use gastric_mill::geometry::shipped_file;
    let shipped = model_with(&[]);
    let patch = |name: &str| {
        let mut s = shipped_file(name)?;
        if name == "default.toml" {
            s.text = s.text.replacen(
                "kind = \"none\"",
                "kind = \"food\"\ndiameter = 2.0\nstiffness = 10.0",
                1,
            );
        }
        Ok(s)
    };
    let (food, _) = MillModel::load(&patch("default.toml").unwrap(), |_, n| patch(n)).unwrap();
    let e = MillLanes::<4>::new(&[&shipped, &shipped, &food, &shipped], "sweep.toml").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("sweep.toml") && text.contains("load") && text.contains("lane 2"),
        "{text}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]
    /// Any four draws of muscle, activation and suspension numbers: each lane
    /// is its own run, to the bit, over 0.5 s of the proctolin rhythm.
    #[test]
    fn lanes_equal_single_runs_for_any_numbers(
        f in proptest::collection::vec((100.0f64..400.0, 0.1f64..0.4, 10.0f64..80.0, 2.0f64..20.0), 4)
    ) {
        let models: Vec<MillModel> = f.iter().map(|&(fmax, tau, k, v0)| model_with(&[
            ("muscles.gm3c.f_max", fmax),
            ("model.activation.tau_a", tau),
            ("geometry.suspension.translation", k),
            ("muscles.gm1.v0", v0),
        ])).collect();
        let d = proctolin(0.5, &models[0]);
        let refs = [&models[0], &models[1], &models[2], &models[3]];
        let (lanes, ends) = lane_run(&refs, &d, 0.5);
        for lane in 0..4 {
            let (scalar, r) = scalar_run(&models[lane], &d, 0.5);
            prop_assert_eq!(r.is_ok(), ends[lane].result.is_ok());
            prop_assert!(bits(&scalar) == bits(&lanes[lane][..scalar.len()]), "lane {}", lane);
        }
    }
}

/// The sweep's run of `model` alone, RK4 at 1 ms, 8 s of proctolin.
fn run_alone(
    model: &MillModel,
    cfg: &gastric_mill::run_config::RunConfig,
    d: &gastric_mill::model::Drives,
    starts: &[f64],
    opts: &gastric_mill::simulate::RunOptions,
) -> String {
    let out = gastric_mill::simulate::run(
        model,
        cfg,
        d,
        starts.to_vec(),
        opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    );
    format!("{out:?}")
}

/// Four models under 8 s of proctolin (lane 1 of the spontaneous pattern:
/// lanes may differ in their motor input), in lanes and alone, with
/// `kind`: the outcomes must agree to the bit (`{:?}` prints every f64 so
/// that it reads back to the same bits). Returns the lanes' outcomes.
fn lanes_against_alone(
    kind: gastric_mill::model::IntegratorKind,
) -> Vec<Result<gastric_mill::simulate::RunOutcome, gastric_mill::SimError>> {
    use gastric_mill::simulate::RunOptions;
    let (base, cfg0) = load_model(None, &Overrides::new(vec![]).unwrap()).unwrap();
    let mut solver = cfg0.solver;
    solver.integrator = kind;
    let cfg = cfg0.clone().with_solver(solver);
    let models = [
        base.clone(),
        model_with(&[("muscles.gm1.f_max", 300.0), ("muscles.gm4.v0", 4.0)]),
        model_with(&[("geometry.mobility.translation", 500.0)]),
        model_with(&[("muscles.gm6b.f_max", 250.0)]),
    ];
    let mut narrow = cfg.clone();
    narrow.limits.cusp_box_max[1] = base.skeleton().cusps(base.skeleton().rest()).medial.y + 1.0;
    let cfgs = [&cfg, &cfg, &cfg, &narrow];
    let duration = 8.0;
    let input = |name: &str| {
        let src = shipped_pattern(name).unwrap();
        let p: BurstPattern = gastric_mill::config::parse_toml(&src.name, &src.text).unwrap();
        let d = drives(&p.generate(duration), base.drive_params(), &p.name).unwrap();
        (d, p.cycle_starts(duration))
    };
    let (proctolin, p_starts) = input("proctolin");
    let (spontaneous, s_starts) = input("spontaneous");
    let d = [&proctolin, &spontaneous, &proctolin, &proctolin];
    let starts = [&p_starts[..], &s_starts[..], &p_starts[..], &p_starts[..]];
    let opts = RunOptions {
        duration,
        lag_every: None,
        trace: false,
    };
    let refs = [&models[0], &models[1], &models[2], &models[3]];
    let out =
        gastric_mill::mill_sim::ensemble::run_lanes(&refs, &cfgs, &d, &starts, &opts).unwrap();
    for (lane, model) in models.iter().enumerate() {
        let alone = run_alone(model, cfgs[lane], d[lane], starts[lane], &opts);
        assert_eq!(format!("{:?}", out[lane]), alone, "{kind:?} lane {lane}");
    }
    // Settings that cannot share lanes are refused, nothing run: another
    // method, or other tolerances.
    let mut other = cfg.solver;
    other.integrator = gastric_mill::model::IntegratorKind::Adaptive;
    let dp = cfg.clone().with_solver(other);
    let mut other = cfg.solver;
    other.rtol *= 2.0;
    other.dt *= 2.0;
    let loose = cfg.clone().with_solver(other);
    for refused in [[&dp; 4], [&cfg, &cfg, &loose, &cfg]] {
        let e = gastric_mill::mill_sim::ensemble::run_lanes(&refs, &refused, &d, &starts, &opts)
            .unwrap_err();
        assert!(e.to_string().contains("share lanes"), "{e}");
    }
    out
}

#[test]
fn runs_in_lanes_give_each_run_its_own_outcome_to_the_bit() {
    // Whole runs with the chewing analysis, stability sampling and
    // divergence checks: lane by lane the outcome (metrics, cycles, work,
    // divergence) of the run alone. At RK4's 1 ms lane 2 diverges (its
    // state turns non-finite); in both, lane 3 leaves a cusp box narrowed
    // to 1 mm in y (its recorder stops it: the lanes may differ in their
    // run settings but for the solver).
    use gastric_mill::model::IntegratorKind;
    for kind in [IntegratorKind::Rk4, IntegratorKind::Rosenbrock] {
        let out = lanes_against_alone(kind);
        let div = |lane: usize| out[lane].as_ref().unwrap().divergence.clone();
        assert!(div(0).is_none() && div(1).is_none(), "{kind:?}");
        if kind == IntegratorKind::Rk4 {
            assert!(
                div(2).is_some_and(|d| d.what().contains("non-finite")),
                "{:?}",
                div(2)
            );
        }
        assert!(
            div(3).is_some_and(|d| d.what().contains("box")),
            "{kind:?} {:?}",
            div(3)
        );
    }
}

#[test]
fn an_rk4_sweep_in_lanes_writes_the_rows_it_writes_one_run_at_a_time() {
    // Nine runs: two groups of four in lanes and one alone; and a sweep of
    // the pattern's period, whose lanes each have a motor input of their
    // own. Rows are compared as text, every number included.
    use gastric_mill::limits::Limits;
    use gastric_mill::sweep::{BaseConfigs, Plan, SweepSpec};
    let solver = "[solver]\nintegrator = \"rk4\"\ndt = 0.001\nrtol = 1e-6\natol = 1e-6\nh_max = 0.05\noutput_step = 0.01\n";
    let muscles = format!(
        "name = \"m\"\npattern = \"proctolin\"\nduration = 6.0\ndesign = \"grid\"\n{solver}\
         [[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [6.0, 8.0, 10.0]\n\
         [[parameter]]\npath = \"geometry.suspension.translation\"\nvalues = [150.0, 200.0, 260.0]\n"
    );
    let period = format!(
        "name = \"p\"\npattern = \"proctolin\"\nduration = 6.0\ndesign = \"grid\"\n{solver}\
         [[parameter]]\npath = \"pattern.period\"\nvalues = [8.0, 9.0, 10.0, 11.0]\n"
    );
    for (text, shares) in [(muscles, true), (period, true)] {
        let spec: SweepSpec = gastric_mill::config::parse_toml("s.toml", &text).unwrap();
        let base = BaseConfigs::shipped(shipped_pattern("proctolin").unwrap()).unwrap();
        let plan = Plan::new("s.toml", spec, base, &Limits::default()).unwrap();
        assert!(plan.lanes_pay());
        // Whether the first group runs in lanes at all.
        let group: Vec<&[f64]> = plan.runs[..4].iter().map(Vec::as_slice).collect();
        let lanes = gastric_mill::sweep::in_lanes(&plan.spec, &plan.base, &group);
        assert_eq!(lanes.is_some(), shares);
        let all: Vec<usize> = (0..plan.runs.len()).collect();
        let alone: Vec<String> = all.iter().map(|&i| plan.row(i)).collect();
        assert_eq!(plan.rows(&all, true), alone);
        assert!(alone.iter().all(|r| r.contains(",true,")), "{alone:?}");
    }
}

#[test]
fn a_rosenbrock_sweep_runs_in_lanes_and_a_dormand_prince_one_alone() {
    // The model's default solver (the adaptive Rosenbrock method): its
    // groups share lanes, each lane with steps of its own, and the rows are
    // the text of the runs alone. With Dormand-Prince the sweep does not use
    // lanes, and a group asked for them anyway refuses and runs alone.
    use gastric_mill::limits::Limits;
    use gastric_mill::sweep::{BaseConfigs, Plan, SweepSpec};
    let head = "name = \"a\"\npattern = \"proctolin\"\nduration = 2.0\ndesign = \"grid\"\n";
    let params = "[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [6.0, 8.0, 9.0, 10.0, 11.0]\n";
    let dopri = "[solver]\nintegrator = \"adaptive\"\ndt = 0.001\nrtol = 1e-6\natol = 1e-6\nh_max = 0.05\noutput_step = 0.01\n";
    for (solver, shares) in [("", true), (dopri, false)] {
        let text = format!("{head}{solver}{params}");
        let spec: SweepSpec = gastric_mill::config::parse_toml("s.toml", &text).unwrap();
        let base = BaseConfigs::shipped(shipped_pattern("proctolin").unwrap()).unwrap();
        let plan = Plan::new("s.toml", spec, base, &Limits::default()).unwrap();
        assert_eq!(plan.lanes_pay(), shares);
        let group: Vec<&[f64]> = plan.runs[..4].iter().map(Vec::as_slice).collect();
        let lanes = gastric_mill::sweep::in_lanes(&plan.spec, &plan.base, &group);
        assert_eq!(lanes.is_some(), shares);
        let all: Vec<usize> = (0..5).collect();
        let alone: Vec<String> = all.iter().map(|&i| plan.row(i)).collect();
        assert_eq!(plan.rows(&all, true), alone);
        assert!(alone.iter().all(|r| r.contains(",true,")), "{alone:?}");
    }
}
