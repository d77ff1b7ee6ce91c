//! Paired sweeps (`compare`) and the robustness report built on them.

use super::spec;
use gastric_mill::geometry::shipped_pattern;
use gastric_mill::limits::Limits;
use gastric_mill::robustness::Robustness;
use gastric_mill::sweep::{BaseConfigs, InputConfig, Plan, run_point};

const PAIRED: &str = "name = \"p\"\ncompare = [\"spontaneous\", \"proctolin\"]\nduration = 30.0\n\
    design = \"grid\"\n[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [6.0, 10.0]\n";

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
    let r = s.resolved(&paired_base()).unwrap();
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
    let s = spec(&text).resolved(&base).unwrap();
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
        .resolved(&base)
        .unwrap();
    let row = run_point(&s, &base, 0, &[-17.3]);
    assert_eq!(column(&h, &row, "proctolin.complete"), "true", "{row}");
    assert!(column(&h, &row, "effect").parse::<f64>().is_ok(), "{row}");
    // At the shipped geometry the rescaling changes nothing that matters.
    let at_rest = |follow: bool| {
        let t = if follow {
            format!("lengths_follow_paths = true\n{text}")
        } else {
            text.clone()
        };
        let s = spec(&t).resolved(&base).unwrap();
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
    assert_eq!(counts, r.decided.len());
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
    let model = load(&set).unwrap();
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
