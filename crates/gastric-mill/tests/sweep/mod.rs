//! Sweep designs and config addressing.

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::sweep::{BaseConfigs, METRICS, SweepSpec, get_value, run_point, set_value};
use proptest::prelude::*;

fn spec(text: &str) -> SweepSpec {
    parse_toml("s.toml", text).unwrap()
}

const GRID: &str = "name = \"g\"\npattern = \"proctolin\"\nduration = 5.0\ndesign = \"grid\"\n[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [1.0, 2.0]\n[[parameter]]\npath = \"pattern.period\"\nrange = [8.0, 10.0]\nsteps = 3\n";

#[test]
fn grid_runs_every_combination_last_parameter_fastest() {
    let s = spec(GRID);
    s.validate("s.toml").unwrap();
    assert_eq!(
        s.runs(),
        vec![
            vec![1.0, 8.0],
            vec![1.0, 9.0],
            vec![1.0, 10.0],
            vec![2.0, 8.0],
            vec![2.0, 9.0],
            vec![2.0, 10.0]
        ]
    );
    assert_eq!(
        s.header().split(',').take(3).collect::<Vec<_>>(),
        ["run", "muscles.gm1.v0", "pattern.period"]
    );
}

#[test]
fn config_paths_set_and_get_numbers_and_name_bad_keys() {
    let text = "a = 1.0\n[b]\nc = 2\nd = \"x\"\n";
    let edited = set_value("f.toml", text, "b.c", 7.5).unwrap();
    assert_eq!(get_value("f.toml", &edited, "b.c").unwrap(), 7.5);
    assert_eq!(get_value("f.toml", &edited, "a").unwrap(), 1.0);
    let e = set_value("f.toml", text, "b.zz", 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("f.toml") && e.contains("b.zz") && e.contains("no such key"),
        "{e}"
    );
    let e = set_value("f.toml", text, "b.d", 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a number"), "{e}");
    let e = set_value("f.toml", text, "q.c", 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no table `q`"), "{e}");
}

#[test]
fn bad_sweeps_are_named() {
    let e = spec(&GRID.replace("muscles.gm1.v0", "lungs.v0"))
        .validate("s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("parameter[0].path"), "{e}");
    let e = spec(&GRID.replace("duration = 5.0", "duration = -5.0"))
        .validate("s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("duration"), "{e}");
    let e = spec(&GRID.replace("design = \"grid\"", "design = \"lhs\""))
        .validate("s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("range") || e.contains("samples"), "{e}");
    assert!(
        parse_toml::<SweepSpec>("s.toml", &GRID.replace("steps = 3", "stepz = 3"))
            .unwrap_err()
            .to_string()
            .contains("stepz")
    );
}

const SOLVER: &str = "[solver]\nintegrator = \"rosenbrock\"\ndt = 0.001\nrtol = 1e-4\natol = 1e-4\nh_max = 0.05\noutput_step = 0.01\n";

#[test]
fn a_sweeps_solver_table_replaces_the_models_and_keeps_the_metrics() {
    let base = BaseConfigs::shipped(shipped_pattern("proctolin").unwrap()).unwrap();
    let text = GRID.replace("duration = 5.0", "duration = 30.0");
    let rk4 = spec(&text);
    let ros = spec(&format!("{text}{SOLVER}"));
    ros.validate("s.toml").unwrap();
    let col = |row: &str, name: &str| -> f64 {
        let k = 3 + METRICS.iter().position(|m| *m == name).unwrap();
        row.split(',').nth(k).unwrap().parse().unwrap()
    };
    let (a, b) = (
        run_point(&rk4, &base, 0, &[10.0, 10.0]),
        run_point(&ros, &base, 0, &[10.0, 10.0]),
    );
    // RK4 at 1 ms: 4 evaluations a step, 30 000 steps.
    assert_eq!(col(&a, "rhs_evals"), 120_000.0, "{a}");
    assert!(col(&b, "rhs_evals") < 30_000.0, "{b}");
    for m in [
        "forward_excursion",
        "gap_open",
        "gap_closed",
        "forward_while_closed",
    ] {
        let (x, y) = (col(&a, m), col(&b, m));
        assert!((x / y - 1.0).abs() < 5e-3, "{m}: rk4 {x} rosenbrock {y}");
    }
    let e = spec(&format!(
        "{text}{}",
        SOLVER.replace("rtol = 1e-4", "rtol = -1.0")
    ))
    .validate("s.toml")
    .unwrap_err()
    .to_string();
    assert!(e.contains("s.toml") && e.contains("solver.rtol"), "{e}");
}

proptest! {
    #[test]
    fn latin_hypercube_puts_one_point_in_every_stratum(n in 1usize..60, seed in 0u64..1000) {
        let s = spec(&format!("name = \"l\"\npattern = \"proctolin\"\nduration = 5.0\ndesign = \"lhs\"\nsamples = {n}\nseed = {seed}\n[[parameter]]\npath = \"pattern.period\"\nrange = [2.0, 4.0]\n[[parameter]]\npath = \"muscles.gm1.v0\"\nrange = [0.0, 1.0]\n"));
        s.validate("s.toml").unwrap();
        let runs = s.runs();
        prop_assert_eq!(runs.len(), n);
        prop_assert_eq!(&runs, &s.runs());
        for (k, (lo, hi)) in [(2.0, 4.0), (0.0, 1.0)].into_iter().enumerate() {
            let mut strata: Vec<usize> = runs.iter().map(|r| (((r[k] - lo) / (hi - lo)) * n as f64).floor() as usize).collect();
            strata.sort();
            prop_assert_eq!(strata, (0..n).collect::<Vec<_>>());
        }
    }
}
