//! Paired sweeps (`compare`) and the robustness report built on them.

use super::spec;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::limits::Limits;
use gastric_mill::robustness::Robustness;
use gastric_mill::sweep::{BaseConfigs, InputConfig, Plan, run_point};

const PAIRED: &str = "name = \"p\"\ncompare = [\"spontaneous\", \"proctolin\"]\nduration = 30.0\n\
    design = \"grid\"\n[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [6.0, 10.0]\n";

/// The seed's RK4 at 1 ms as a sweep's `[solver]` table.
const RK4: &str = "[solver]\nintegrator = \"rk4\"\ndt = 0.001\nrtol = 1e-6\natol = 1e-6\nh_max = 0.05\noutput_step = 0.01\n";

fn paired_base() -> BaseConfigs {
    BaseConfigs::shipped_with(InputConfig::Paired(
        shipped_pattern("spontaneous").unwrap(),
        shipped_pattern("proctolin").unwrap(),
    ))
    .unwrap()
}

fn column<'a>(header: &str, row: &'a str, name: &str) -> &'a str {
    let k = header.split(',').position(|h| h == name).unwrap();
    row.split(',').nth(k).unwrap()
}

#[test]
fn a_paired_row_is_both_single_rows_and_their_difference() {
    let s = spec(PAIRED);
    s.validate("p.toml").unwrap();
    let header = s.header();
    let row = run_point(&s, &paired_base(), 1, &[6.0]);
    let mut fwc = Vec::new();
    for label in ["spontaneous", "proctolin"] {
        let single = spec(&PAIRED.replace(
            "compare = [\"spontaneous\", \"proctolin\"]",
            &format!("pattern = \"{label}\""),
        ));
        let base = BaseConfigs::shipped(shipped_pattern(label).unwrap()).unwrap();
        let one = run_point(&single, &base, 1, &[6.0]);
        let sh = single.header();
        // Every metric of the single-pattern run, to the bit.
        for m in gastric_mill::sweep::METRICS {
            assert_eq!(
                column(&header, &row, &format!("{label}.{m}")),
                column(&sh, &one, m),
                "{label}.{m}"
            );
        }
        fwc.push(
            column(&sh, &one, "forward_while_closed")
                .parse::<f64>()
                .unwrap(),
        );
    }
    let effect: f64 = column(&header, &row, "effect").parse().unwrap();
    let relative: f64 = column(&header, &row, "relative_effect").parse().unwrap();
    assert_eq!(effect, fwc[1] - fwc[0]);
    assert_eq!(relative, (fwc[1] - fwc[0]) / fwc[0]);
    assert_eq!(column(&header, &row, "holds"), (effect > 0.0).to_string());
    // A stricter claim fails where the effect is smaller than it asks.
    let strict = spec(&format!(
        "{PAIRED}[claim]\nmin_relative = {}\n",
        relative + 0.01
    ));
    let row = run_point(&strict, &paired_base(), 1, &[6.0]);
    assert_eq!(column(&strict.header(), &row, "holds"), "false");
}

#[test]
fn paired_sweeps_refuse_pattern_numbers_and_claims_belong_to_them() {
    let e = spec(&PAIRED.replace("muscles.gm1.v0", "pattern.period"))
        .validate("p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("p.toml") && e.contains("compared, not swept"),
        "{e}"
    );
    let e = spec(&PAIRED.replace("\"proctolin\"]", "\"spontaneous\"]"))
        .validate("p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("compare") && e.contains("different names"),
        "{e}"
    );
    let single = PAIRED.replace(
        "compare = [\"spontaneous\", \"proctolin\"]",
        "pattern = \"proctolin\"",
    );
    let e = spec(&format!("{single}[claim]\nmetric = \"gap_open\"\n"))
        .validate("p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("claim") && e.contains("compares two patterns"),
        "{e}"
    );
    let e = spec(&format!("{PAIRED}[claim]\nmetric = \"cycles\"\n"))
        .validate("p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("claim.metric") && e.contains("forward_while_closed"),
        "{e}"
    );
}

const LHS: &str = "name = \"r\"\ncompare = [\"spontaneous\", \"proctolin\"]\nduration = 20.0\n\
    design = \"lhs\"\nsamples = 6\nseed = 7\n";

#[test]
fn factor_and_shift_ranges_are_made_ranges_about_the_base_value() {
    let text = format!(
        "{LHS}[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.5, 2.0]\n\
         [[parameter]]\npath = \"geometry.paths.gm1.from.at.1\"\nshift = [-0.5, 0.5]\n"
    );
    let s = spec(&text);
    s.validate("r.toml").unwrap();
    let r = s.resolved("r.toml", &paired_base()).unwrap();
    let v0 = 10.122461994370857;
    // To 12 significant digits (the numbers a row prints).
    let got = r.parameters[0].range.unwrap();
    for (g, want) in got.iter().zip([v0 * 0.5, v0 * 2.0]) {
        assert!((g - want).abs() < 1e-11 * want, "{got:?}");
    }
    assert_eq!(r.parameters[1].range, Some([-17.5, -16.5]));
    assert!(
        r.parameters
            .iter()
            .all(|p| p.factor.is_none() && p.shift.is_none())
    );
    let e = spec(&text.replace(
        "factor = [0.5, 2.0]",
        "factor = [0.5, 2.0]\nrange = [1.0, 2.0]",
    ))
    .validate("r.toml")
    .unwrap_err()
    .to_string();
    assert!(e.contains("give one of"), "{e}");
    let e = spec(&text.replace("shift = [-0.5, 0.5]", "shift = [0.5, -0.5]"))
        .validate("r.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("parameter[1].shift") && e.contains("lower < upper"),
        "{e}"
    );
}

#[test]
fn moved_attachments_need_muscles_that_follow_their_paths() {
    let text = format!(
        "{LHS}[[parameter]]\npath = \"geometry.paths.gm1.from.at.1\"\nshift = [-0.5, 0.5]\n"
    );
    let base = paired_base();
    let s = spec(&text).resolved("r.toml", &base).unwrap();
    let h = s.header();
    // Without: the muscle no longer spans its path at rest, and the run says so.
    let row = run_point(&s, &base, 0, &[-17.3]);
    assert_eq!(column(&h, &row, "proctolin.complete"), "false");
    assert!(
        column(&h, &row, "proctolin.error").contains("path length at rest"),
        "{row}"
    );
    assert_eq!(column(&h, &row, "holds"), "false");
    // With: rescaled by the rule of scale-muscles, it runs and chews.
    let s = spec(&format!("lengths_follow_paths = true\n{text}"))
        .resolved("r.toml", &base)
        .unwrap();
    let row = run_point(&s, &base, 0, &[-17.3]);
    assert_eq!(column(&h, &row, "proctolin.complete"), "true", "{row}");
    assert!(column(&h, &row, "effect").parse::<f64>().is_ok(), "{row}");
    // At the shipped geometry the rescaling changes nothing that matters:
    // nothing beyond rounding with fixed steps (an adaptive solver's steps
    // would move with the rounding, by up to its tolerance).
    let at_rest = |follow: bool| {
        let t = if follow {
            format!("lengths_follow_paths = true\n{text}{RK4}")
        } else {
            format!("{text}{RK4}")
        };
        let s = spec(&t).resolved("r.toml", &base).unwrap();
        column(&h, &run_point(&s, &base, 0, &[-17.0]), "effect")
            .parse::<f64>()
            .unwrap()
    };
    assert!((at_rest(true) - at_rest(false)).abs() < 1e-9);
}

#[test]
fn the_robustness_report_counts_what_the_rows_say() {
    let text = format!(
        "{LHS}[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.3, 3.0]\nsource = \"assumed\"\n\
         [[parameter]]\npath = \"model.activation.tau_a\"\nrange = [0.1, 0.4]\nsource = \"assumed\"\n"
    );
    let s = spec(&text);
    gastric_mill::robustness::check("r.toml", &s).unwrap();
    let plan = Plan::new("r.toml", s, paired_base(), &Limits::default()).unwrap();
    let rows: std::collections::BTreeMap<usize, String> =
        (0..plan.runs.len()).map(|i| (i, plan.row(i))).collect();
    let r = Robustness::new("r.toml", &plan, &rows, 100).unwrap();
    let h = plan.header();
    let holds = rows
        .values()
        .filter(|row| column(&h, row, "holds") == "true")
        .count();
    assert_eq!(r.samples, 6);
    assert_eq!(r.holding(), holds);
    assert_eq!(r.decided.len() + r.failed + r.not_chewing, 6);
    let (f, ci) = r.fraction();
    assert_eq!(f, holds as f64 / r.decided.len() as f64);
    assert_eq!(
        ci,
        gsa::wilson(holds, r.decided.len(), 1.959_963_984_540_054)
    );
    let q = r.quartiles();
    assert!(q.windows(2).all(|w| w[0] <= w[1]), "{q:?}");
    let counts: usize = r.histogram(5).iter().map(|b| b.2).sum();
    let (unbounded, neither) = r.unbounded_and_neither();
    assert_eq!(counts + unbounded + neither, r.decided.len());
    // The effect-threshold shares are the counts of the rows: a sample
    // whose relative effect is empty (reference 0) exceeds every threshold
    // when its effect is positive.
    let chew = |row: &str| {
        ["spontaneous.cycles", "proctolin.cycles"]
            .iter()
            .all(|c| column(&h, row, c).parse::<usize>().is_ok_and(|n| n > 0))
            && column(&h, row, "effect").parse::<f64>().is_ok()
    };
    let exceeding = r.exceeding();
    assert!(exceeding.len() >= 3, "{exceeding:?}");
    for (t, share) in &exceeding {
        let k = rows
            .values()
            .filter(|row| chew(row))
            .filter(
                |row| match column(&h, row, "relative_effect").parse::<f64>() {
                    Ok(v) => v > *t,
                    Err(_) => column(&h, row, "effect").parse::<f64>().unwrap() > 0.0,
                },
            )
            .count();
        assert_eq!((share.k, share.n), (k, r.decided.len()), "above {t}");
        assert_eq!(share.ci, gsa::wilson(k, share.n, 1.959_963_984_540_054));
    }
    // At 0 (and `min_relative = 0`) the share is the fraction that holds.
    assert_eq!(exceeding[0].1.k, holds);
    // A PRCC of the relative effect over the decided samples (at least the
    // parameters + 3 of them), or a note that says why not.
    if r.decided.len() >= 5 {
        assert_eq!(r.indices.len(), 1);
        assert_eq!(r.indices[0].metric, "relative_effect");
        assert_eq!(r.indices[0].runs_used, r.decided.len());
    } else {
        assert!(r.indices_note.as_deref().unwrap_or("").contains("PRCC"));
    }
    // The failures counted from the rows; a sweep whose every sample
    // failed is refused, not reported as `median NaN %`.
    let (failed, _) = plan.failures(rows.values().map(String::as_str));
    let incomplete = |row: &str| {
        ["spontaneous.complete", "proctolin.complete"]
            .iter()
            .any(|c| column(&h, row, c) == "false")
    };
    assert_eq!(failed, rows.values().filter(|r| incomplete(r)).count());
    let broken: std::collections::BTreeMap<usize, String> = rows
        .iter()
        .map(|(i, r)| {
            let fields: Vec<String> = r.split(',').map(str::to_owned).collect();
            let names: Vec<&str> = h.split(',').collect();
            let row: Vec<String> = fields
                .iter()
                .zip(&names)
                .map(|(v, n)| match *n {
                    "spontaneous.complete" => "false".to_owned(),
                    "spontaneous.error" => "stopped at t = 1 s: test".to_owned(),
                    _ => v.clone(),
                })
                .collect();
            (*i, row.join(","))
        })
        .collect();
    let (failed, first) = plan.failures(broken.values().map(String::as_str));
    assert_eq!(
        (failed, first.as_deref()),
        (6, Some("stopped at t = 1 s: test"))
    );
    let e = Robustness::new("r.toml", &plan, &broken, 100)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no sample decides the claim (6 failed"), "{e}");
    let md = r.markdown(&plan, 5);
    assert!(
        md.contains(&format!("holds in {holds} of {}", r.decided.len())),
        "{md}"
    );
    // The solver check reruns the samples near the threshold (here: all) at
    // a twentieth of the tolerances and counts what changes.
    let sc = gastric_mill::robustness::solver_check(&plan, &r, f64::INFINITY, |_, _| {}).unwrap();
    assert_eq!((sc.checked, sc.held[0]), (r.decided.len(), holds));
    assert!(
        // The model's Rosenbrock solver at 1e-6, tightened twentyfold.
        sc.changed <= sc.checked && sc.solver == "rosenbrock 5e-8",
        "{sc:?}"
    );
    // A range without a source is refused.
    let e = gastric_mill::robustness::check(
        "r.toml",
        &spec(&text.replacen("source = \"assumed\"\n", "", 1)),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("parameter[0].source"), "{e}");
}

#[test]
fn a_muscle_resting_below_its_optimum_spans_its_path_once_scaled() {
    use gastric_mill::geometry::shipped_file;
    use gastric_mill::model::{LC, MillModel, Source};
    use muscle_hill::HillParams;
    let muscles = shipped_file("muscles.toml").unwrap();
    let mut set: std::collections::BTreeMap<String, HillParams> =
        gastric_mill::config::parse_toml("m", &muscles.text).unwrap();
    let load = |set: &std::collections::BTreeMap<String, HillParams>| {
        let text = toml::to_string(set).unwrap();
        MillModel::load(&shipped_file("default.toml").unwrap(), |key, _| match key {
            "geometry" => shipped_file("geometry.toml"),
            _ => Ok(Source {
                name: "edited muscles".into(),
                text: text.clone(),
            }),
        })
    };
    let gm1 = set["gm1"];
    let path = gm1.l_c0 + gm1.series.rest_length;
    set.get_mut("gm1").unwrap().rest_fraction = 0.8;
    let e = load(&set).unwrap_err().to_string();
    assert!(e.contains("gm1.rest_fraction * gm1.l_c0"), "{e}");
    let scaled = gastric_mill::scaling::scale(&set["gm1"], path, 1.0);
    let spans = scaled.rest_fraction * scaled.l_c0 + scaled.series.rest_length;
    assert!((spans - path).abs() < 1e-12 * path);
    assert!((scaled.v0 / scaled.l_c0 - gm1.v0 / gm1.l_c0).abs() < 1e-14);
    set.insert("gm1".into(), scaled);
    let (model, _) = load(&set).unwrap();
    // At rest the CE sits at 0.8 of its optimum, the SE just taut.
    let y = model.rest_state().unwrap();
    assert!(
        (y[LC] - 0.8 * scaled.l_c0).abs() < 1e-9 * scaled.l_c0,
        "{}",
        y[LC]
    );
}

#[test]
fn the_shipped_robustness_files_are_valid_and_say_where_every_range_comes_from() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robustness");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.display().to_string();
        let s = spec(&std::fs::read_to_string(&path).unwrap());
        s.validate(&name).unwrap();
        gastric_mill::robustness::check(&name, &s).unwrap();
        let plan = Plan::new(&name, s, paired_base(), &Limits::default()).unwrap();
        // Every range resolved about its shipped value, which lies inside it
        // (the seed's own model is one of the plausible ones).
        let base = gastric_mill::sweep::base_values(&plan.spec, &plan.base).unwrap();
        for (p, b) in plan.spec.parameters.iter().zip(base) {
            let r = p.range.unwrap();
            assert!(
                r[0] <= b && b <= r[1],
                "{name}: {} = {b} outside {r:?}",
                p.path
            );
        }
        seen += 1;
    }
    assert!(seen >= 1);
}

const COARSE_RK4: &str = "[solver]\nintegrator = \"rk4\"\ndt = 0.05\nrtol = 2e-4\natol = 2e-4\n\
    h_max = 0.05\noutput_step = 0.05\n";

#[test]
fn a_solver_failure_that_vanishes_at_a_tighter_setting_is_not_a_model_failure() {
    // RK4 at 50 ms is unstable on the stiff muscle dynamics (the seed's is
    // 1 ms): every run diverges at the sweep's own setting.
    let text = format!(
        "{}{COARSE_RK4}",
        LHS.replace("samples = 6", "samples = 1")
            + "[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.9, 1.1]\nsource = \"assumed\"\n"
    );
    let base = paired_base();
    let plain = spec(&text.replace("name = \"r\"\n", "name = \"r\"\nretry = false\n"));
    let plan = Plan::new("r.toml", plain, paired_base(), &Limits::default()).unwrap();
    let h = plan.header();
    let row = plan.row(0);
    assert_eq!(column(&h, &row, "spontaneous.complete"), "false", "{row}");
    assert_eq!(column(&h, &row, "solver"), "rk4 5e-2");
    // Retried (the default): settled by RK4 at 0.25 ms, and the row says so.
    let s = spec(&text);
    let plan = Plan::new("r.toml", s, base, &Limits::default()).unwrap();
    let row = plan.row(0);
    assert_eq!(column(&h, &row, "spontaneous.complete"), "true", "{row}");
    assert_eq!(column(&h, &row, "proctolin.complete"), "true", "{row}");
    assert_eq!(column(&h, &row, "solver"), "rk4 2.5e-4");
    let rows: std::collections::BTreeMap<usize, String> = [(0, row)].into_iter().collect();
    let r = Robustness::new("r.toml", &plan, &rows, 0).unwrap();
    assert_eq!((r.failed, r.solver_failures.0), (0, 1));
    assert_eq!(r.decided.len(), 1);
    let md = r.markdown(&plan, 5);
    assert!(
        md.contains("1 samples failed with the solver at rk4 5e-2")
            && md.contains("0 failed at every setting"),
        "{md}"
    );
}

#[test]
fn factor_ranges_sample_evenly_in_the_logarithm() {
    // A factor range [0.5, 2] about v: log-uniform, so the median is v (the
    // geometric middle) and the quartiles v / 2^0.5 and v 2^0.5; linear, the
    // median would be 1.25 v.
    let text = format!(
        "{}[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.5, 2.0]\n\
         [[parameter]]\npath = \"model.activation.tau_a\"\nrange = [0.1, 0.4]\n",
        LHS.replace("samples = 6", "samples = 400")
    );
    let base = paired_base();
    let quartiles = |text: &str, k: usize| {
        let s = spec(text).resolved("r.toml", &base).unwrap();
        let mut v: Vec<f64> = s.runs().iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        [v[99], v[199], v[299]]
    };
    let v0 = 10.122461994370857;
    let q = quartiles(&text, 0);
    for (got, want) in q.iter().zip([v0 / 2f64.sqrt(), v0, v0 * 2f64.sqrt()]) {
        // One stratum of 400 in the logarithm: 2^(2/400) - 1 < 0.4 %.
        assert!((got / want - 1.0).abs() < 0.004, "{q:?} against {want}");
    }
    // A `range` stays linear unless it says otherwise; then its median is
    // the geometric middle too.
    let q = quartiles(&text, 1);
    assert!((q[1] - 0.25).abs() < 0.002, "{q:?}");
    let q = quartiles(
        &text.replace("range = [0.1, 0.4]", "range = [0.1, 0.4]\nscale = \"log\""),
        1,
    );
    assert!((q[1] - 0.2).abs() < 0.002, "{q:?}");
    let q = quartiles(
        &text.replace(
            "factor = [0.5, 2.0]",
            "factor = [0.5, 2.0]\nscale = \"linear\"",
        ),
        0,
    );
    assert!((q[1] / v0 - 1.25).abs() < 0.005, "{q:?}");
    // The plan records the scale, so that a resume knows how it was drawn.
    let s = spec(&text).resolved("r.toml", &base).unwrap();
    assert_eq!(s.parameters[0].scale, Some(gastric_mill::sweep::Scale::Log));
    // A log scale needs positive bounds.
    let e = spec(&text.replace("range = [0.1, 0.4]", "range = [-0.1, 0.4]\nscale = \"log\""))
        .validate("r.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("parameter[1].range") && e.contains("> 0"), "{e}");
}

#[test]
fn the_criterion_is_measured_apart_and_not_ranked_with_the_biology() {
    let text = format!("{}[claim]\ncriteria = [0.5, 1.0, 1.5]\n", PAIRED);
    let s = spec(&text);
    s.validate("p.toml").unwrap();
    let h = s.header();
    let row = run_point(&s, &paired_base(), 1, &[10.0]);
    // At the model's own criterion (1 mm) the same number as the claim's.
    assert_eq!(column(&h, &row, "effect@1.0"), column(&h, &row, "effect"));
    assert_eq!(column(&h, &row, "holds@1.0"), column(&h, &row, "holds"));
    // At another, the claim measured on the same runs with that criterion.
    let moved = spec(&format!(
        "{PAIRED}[[parameter]]\npath = \"model.analysis.closed_gap_change\"\nvalues = [0.5]\n"
    ));
    let mrow = run_point(&moved, &paired_base(), 1, &[10.0, 0.5]);
    let e: f64 = column(&h, &row, "effect@0.5").parse().unwrap();
    let m: f64 = column(&moved.header(), &mrow, "effect").parse().unwrap();
    assert!((e - m).abs() < 1e-12, "{e} against {m}");
    // A robustness analysis refuses to sample the criterion with the biology.
    let e = gastric_mill::robustness::check(
        "r.toml",
        &spec(&format!(
            "{LHS}[[parameter]]\npath = \"model.analysis.closed_gap_change\"\nrange = [0.5, 1.5]\nsource = \"assumed\"\n"
        )),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("parameter[0].path") && e.contains("[claim] criteria"),
        "{e}"
    );
    let e = spec(&format!("{PAIRED}[claim]\ncriteria = [1.0, 0.5]\n"))
        .validate("p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("claim.criteria") && e.contains("increasing"),
        "{e}"
    );
}

#[test]
fn the_drive_reference_rate_only_rescales_f_max() {
    // eq. 4 is a power law in n = rate / f_ref: a model with f_ref = 15 Hz is
    // the shipped one (20 Hz) with every f_max times (20 / 15)^p (and eq. 1's
    // numerical floor kept in mN), so a robustness analysis that samples
    // f_max does not sample f_ref. (Without the floor kept, 1e-4 apart.)
    let base = paired_base();
    let p = 2.0f64;
    let k = (20.0f64 / 15.0).powf(p);
    let muscles = gastric_mill::model::MUSCLES;
    // RK4 at the seed's 1 ms: the same steps in both, so that only rounding differs.
    let rk4 = "[solver]\nintegrator = \"rk4\"\ndt = 0.001\nrtol = 2e-4\natol = 2e-4\nh_max = 0.05\n\
               output_step = 0.01\n";
    let pair = format!("{PAIRED}{rk4}");
    let mut text = format!(
        "{}[[parameter]]\npath = \"model.drive.f_ref_hz\"\nvalues = [15.0]\n",
        pair.replace(
            "[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [6.0, 10.0]\n",
            ""
        )
    );
    let mut values = vec![15.0];
    for m in muscles {
        let f =
            gastric_mill::sweep::get_value("m", &base.muscles.text, &format!("{m}.f_max")).unwrap();
        text.push_str(&format!(
            "[[parameter]]\npath = \"muscles.{m}.f_max\"\nvalues = [{:?}]\n",
            f / k
        ));
        values.push(f / k);
        // The regularisation floor of eq. 1's inverse is relative to f_max
        // (numerical, docs/model.md): keep it in mN as well.
        text.push_str(&format!(
            "[[parameter]]\npath = \"muscles.{m}.regularisation.f0_floor\"\nvalues = [{:?}]\n",
            0.02 * k
        ));
        values.push(0.02 * k);
    }
    let s = spec(&text);
    s.validate("p.toml").unwrap();
    let h = s.header();
    let row = run_point(&s, &base, 0, &values);
    let shipped = spec(&pair);
    let srow = run_point(&shipped, &base, 1, &[10.122461994370857]);
    for m in [
        "spontaneous.forward_while_closed",
        "proctolin.forward_excursion",
        "effect",
    ] {
        let a: f64 = column(&h, &row, m).parse().unwrap();
        let b: f64 = column(&shipped.header(), &srow, m).parse().unwrap();
        assert!(
            (a - b).abs() < 1e-9 * b.abs().max(1.0),
            "{m}: {a} against {b}"
        );
    }
}

#[test]
fn ranges_scale_about_their_middle_on_their_own_scale() {
    let text = format!(
        "{LHS}[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.5, 2.0]\nsource = \"assumed\"\n\
         [[parameter]]\npath = \"geometry.paths.gm1.from.at.1\"\nshift = [-0.5, 0.5]\nsource = \"assumed\"\n"
    );
    let s = spec(&text).resolved("r.toml", &paired_base()).unwrap();
    let v0 = 10.122461994370857;
    let half = gastric_mill::robustness::ranges_scaled(&s, 0.5, 100).unwrap();
    assert_eq!(
        (half.name.as_str(), half.samples),
        ("r-ranges-x0.5", Some(100))
    );
    // Log: half the log-width about the geometric middle, v0 / 2^0.5 to v0 2^0.5.
    let r = half.parameters[0].range.unwrap();
    for (g, w) in r.iter().zip([v0 / 2f64.sqrt(), v0 * 2f64.sqrt()]) {
        assert!((g / w - 1.0).abs() < 1e-9, "{r:?}");
    }
    // Linear: half the width about the middle.
    let r = half.parameters[1].range.unwrap();
    assert!(
        (r[0] + 17.25).abs() < 1e-12 && (r[1] + 16.75).abs() < 1e-12,
        "{r:?}"
    );
    let wide = gastric_mill::robustness::ranges_scaled(&s, 1.5, 100).unwrap();
    let r = wide.parameters[0].range.unwrap();
    assert!((r[0] / (v0 * 0.5f64.powf(1.5)) - 1.0).abs() < 1e-9, "{r:?}");
    assert!(gastric_mill::robustness::ranges_scaled(&s, 0.0, 100).is_err());
    // Readable labels and units for the report and the figures.
    use gastric_mill::robustness::{label, unit};
    assert_eq!(label("geometry.paths.gm9a.from.at.0"), "gm9a origin, x");
    assert_eq!(label("muscles.gm6b.series.k1"), "gm6b SE k1");
    assert_eq!(unit("muscles.gm6b.series.k1"), "mN");
    assert_eq!(unit("geometry.suspension.rotation"), "mN mm/rad");
}
