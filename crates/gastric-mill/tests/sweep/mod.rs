//! Sweep designs and config addressing.

use gastric_mill::config::parse_toml;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::model::Source;
use gastric_mill::overrides::{Override, Overrides};
use gastric_mill::sweep::{BaseConfigs, METRICS, SweepSpec, get_value, run_point};
use proptest::prelude::*;

mod paired;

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
    let src = Source {
        name: "f.toml".into(),
        text: "a = 1.0\n[b]\nc = 2\nd = \"x\"\n".into(),
    };
    let set = |path: &str, v: f64| Overrides(vec![Override::number(path, v)]).apply("model", &src);
    let edited = set("model.b.c", 7.0).unwrap();
    assert_eq!(get_value("f.toml", &edited.text, "b.c").unwrap(), 7.0);
    assert_eq!(get_value("f.toml", &edited.text, "a").unwrap(), 1.0);
    let e = set("model.b.zz", 1.0).unwrap_err().to_string();
    assert!(
        e.contains("f.toml") && e.contains("model.b.zz") && e.contains("no key `zz`"),
        "{e}"
    );
    let e = set("model.b.d", 1.0).unwrap_err().to_string();
    assert!(e.contains("has text here"), "{e}");
    let e = set("model.q.c", 1.0).unwrap_err().to_string();
    assert!(e.contains("no key `q`"), "{e}");
}

#[test]
fn grid_values_from_a_range_are_the_numbers_meant() {
    let s = spec(&GRID.replace(
        "range = [8.0, 10.0]\nsteps = 3",
        "range = [0.3, 0.6]\nsteps = 3",
    ));
    let header_free: Vec<String> = s.runs().iter().map(|r| format!("{:?}", r[1])).collect();
    assert_eq!(header_free, ["0.3", "0.45", "0.6", "0.3", "0.45", "0.6"]);
}

#[test]
fn a_tied_path_follows_its_swept_parameter_in_every_run() {
    let base = BaseConfigs::shipped(shipped_pattern("proctolin").unwrap()).unwrap();
    let tied = "name = \"t\"\npattern = \"proctolin\"\nduration = 12.0\ndesign = \"grid\"\n\
        tie = { \"pattern.neurons.MG.duty\" = \"pattern.neurons.LG.duty\" }\n\
        [[parameter]]\npath = \"pattern.neurons.LG.duty\"\nvalues = [0.3]\n";
    let both = "name = \"b\"\npattern = \"proctolin\"\nduration = 12.0\ndesign = \"grid\"\n\
        [[parameter]]\npath = \"pattern.neurons.LG.duty\"\nvalues = [0.3]\n\
        [[parameter]]\npath = \"pattern.neurons.MG.duty\"\nvalues = [0.3]\n";
    let lg_only = both.replace(
        "[[parameter]]\npath = \"pattern.neurons.MG.duty\"\nvalues = [0.3]\n",
        "",
    );
    let (t, b, l) = (spec(tied), spec(both), spec(&lg_only));
    t.validate("t.toml").unwrap();
    let metrics =
        |row: String, skip: usize| row.split(',').skip(skip).collect::<Vec<_>>().join(",");
    // Tying MG's duty to LG's is setting both; setting LG's alone differs.
    let tied_row = metrics(run_point(&t, &base, 0, &[0.3]), 2);
    assert_eq!(tied_row, metrics(run_point(&b, &base, 0, &[0.3, 0.3]), 3));
    assert_ne!(tied_row, metrics(run_point(&l, &base, 0, &[0.3]), 2));
    // Ties must follow a swept path, and a swept path is not tied.
    let e = spec(&tied.replace("= \"pattern.neurons.LG.duty\" }", "= \"pattern.period\" }"))
        .validate("t.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tie") && e.contains("swept parameters"), "{e}");
}

#[test]
fn network_sweeps_address_the_network_and_run_it() {
    use gastric_mill::sweep::InputConfig;
    let text = "name = \"n\"\nnetwork = \"gastric\"\nduration = 20.0\ndesign = \"grid\"\n\
        [[parameter]]\npath = \"network.cells.GM.i_ext\"\nvalues = [0.5, 0.0]\n";
    let s = spec(text);
    s.validate("n.toml").unwrap();
    let base = BaseConfigs::shipped_with(InputConfig::Network(
        gastric_mill::geometry::shipped_network_file(),
    ))
    .unwrap();
    let (a, b) = (
        run_point(&s, &base, 0, &[0.5]),
        run_point(&s, &base, 1, &[0.0]),
    );
    assert!(a.contains(",true,") && b.contains(",true,"), "{a}\n{b}");
    assert_ne!(
        a.split(',').skip(2).collect::<Vec<_>>(),
        b.split(',').skip(2).collect::<Vec<_>>()
    );
    // A pattern path in a network sweep, and a network path in a pattern sweep, are refused.
    let e = spec(&text.replace("network.cells.GM.i_ext", "pattern.period"))
        .validate("n.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("driven by a network"), "{e}");
    let e = spec(&GRID.replace("pattern.period", "network.cells.GM.i_ext"))
        .validate("s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("driven by a pattern"), "{e}");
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
    let model_s = spec(&text);
    let rk4 = spec(&format!(
        "{text}{}",
        SOLVER.replace("\"rosenbrock\"", "\"rk4\"")
    ));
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
    // Without a table, the model's: the Rosenbrock solver at rtol 1e-6,
    // more evaluations than at 1e-4 and fewer than RK4's.
    let c = run_point(&model_s, &base, 0, &[10.0, 10.0]);
    assert!(
        col(&b, "rhs_evals") < col(&c, "rhs_evals") && col(&c, "rhs_evals") < 120_000.0,
        "{c}"
    );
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

#[test]
fn results_rows_become_columns_typed_by_the_column_not_the_values() {
    use gastric_mill::limits::Limits;
    use gastric_mill::sweep::{CellKind, Column, Plan};
    let base = BaseConfigs::shipped(shipped_pattern("proctolin").unwrap()).unwrap();
    let plan = Plan::new("g.toml", spec(GRID), base, &Limits::default()).unwrap();
    let kinds = plan.column_kinds();
    assert_eq!(kinds.len(), plan.header().split(',').count());
    assert_eq!(kinds[0], CellKind::Index);
    assert_eq!(*kinds.last().unwrap(), CellKind::Text);
    // A run with metrics, and one that could not be set up (every metric
    // empty, the reason in `error`).
    let full = [
        "true", "3", "1.5", "0.2", "0.1", "0.4", "0.9", "2", "1", "0", "100", "400", "",
    ];
    let failed = [
        "false",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "no model: bad",
    ];
    assert_eq!(full.len(), METRICS.len());
    let fp = "0123456789abcdef";
    let rows = [
        format!("0,1.0,8.0,{},{fp}", full.join(",")),
        format!("5,2.0,10.0,{},{fp}", failed.join(",")),
    ];
    let c = plan.columns(rows.iter().map(String::as_str));
    assert_eq!(c.names.join(","), plan.header());
    let col = |name: &str| &c.columns[c.names.iter().position(|n| n == name).unwrap()];
    assert_eq!(col("run"), &Column::Index(vec![0, 5]));
    assert_eq!(col("complete"), &Column::Bool(vec![true, false]));
    assert_eq!(col("cycles"), &Column::Count(vec![Some(3), None]));
    assert_eq!(col("squeeze"), &Column::Count(vec![Some(1), None]));
    assert_eq!(col("gap_open"), &Column::Number(vec![Some(0.2), None]));
    assert_eq!(
        col("pattern.period"),
        &Column::Number(vec![Some(8.0), Some(10.0)])
    );
    assert_eq!(
        col("error"),
        &Column::Text(vec![String::new(), "no model: bad".into()])
    );
    assert_eq!(col("plan"), &Column::Text(vec![fp.into(), fp.into()]));
}
