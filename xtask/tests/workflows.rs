//! The everyday workflows: one number changed with `--set`, any runs
//! compared, the figures that show the metric, sweeps with plots, ties and
//! per-run trajectories, and the docs' links.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{ROOT, scratch, text, xtask};

use std::path::Path;

/// Runs `cargo xtask ARGS` in `dir` and fails unless it succeeds.
fn ok(dir: &Path, args: &[&str]) -> std::process::Output {
    let out = xtask(dir, args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    out
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn set_changes_one_number_is_recorded_and_equals_an_edited_copy() {
    let dir = scratch();
    let out = ok(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "30",
            "--no-lag-check",
            "--set",
            "muscles.gm1.v0=5.06",
            "--compare",
            "default",
        ],
    );
    let changed = dir.join("out/proctolin+muscles.gm1.v0=5.06");
    let plain = dir.join("out/proctolin");
    let (a, b) = (
        json(&changed.join("run.json")),
        json(&plain.join("run.json")),
    );
    assert_eq!(a["overrides"], serde_json::json!(["muscles.gm1.v0=5.06"]));
    assert_eq!(b["overrides"], serde_json::json!([]));
    assert_ne!(a["model_hash"], b["model_hash"]);
    assert_ne!(
        a["summary"]["forward_while_closed"],
        b["summary"]["forward_while_closed"]
    );
    // Side by side, the shipped model first, with the differences.
    assert!(
        dir.join("out/compare-proctolin-proctolin+muscles.gm1.v0=5.06.svg")
            .is_file()
    );
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("forward while closed (mm)") && stdout.contains("difference"),
        "{stdout}"
    );
    // The same as editing a copy of muscles.toml by hand.
    let model = dir.join("model");
    std::fs::create_dir_all(&model).unwrap();
    for f in ["default.toml", "geometry.toml"] {
        std::fs::copy(format!("{ROOT}/configs/model/{f}"), model.join(f)).unwrap();
    }
    let muscles = std::fs::read_to_string(format!("{ROOT}/configs/model/muscles.toml")).unwrap();
    let edited = muscles.replacen("v0 = 10.122461994370857", "v0 = 5.06", 1);
    assert_ne!(edited, muscles);
    std::fs::write(model.join("muscles.toml"), edited).unwrap();
    ok(
        &dir,
        &[
            "simulate",
            "--model",
            "model/default.toml",
            "--pattern",
            "proctolin",
            "--duration",
            "30",
            "--no-lag-check",
            "--out",
            "copy",
        ],
    );
    let c = json(&dir.join("copy/proctolin/run.json"));
    assert_eq!(c["summary"], a["summary"]);
    assert_eq!(c["cycles"], a["cycles"]);
}

#[test]
fn bad_settings_name_the_path_and_the_rule_before_any_run() {
    let dir = scratch();
    let refused = |args: &[&str], says: &[&str]| {
        let out = xtask(&dir, args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = text(&out.stderr);
        for s in says {
            assert!(err.contains(s), "{args:?}: `{s}` not in {err}");
        }
        assert!(!dir.join("out").exists(), "{args:?} wrote output");
    };
    fn sim(set: &str) -> Vec<&str> {
        vec!["simulate", "--duration", "3", "--set", set]
    }
    refused(&sim("muscles.gm1.v1=5"), &["muscles.gm1.v1", "no key `v1`"]);
    refused(
        &sim("muscles.gm1.v0=fast"),
        &["muscles.gm1.v0", "has a number here"],
    );
    refused(&sim("muscle.gm1.v0=5"), &["<file>.<key>"]);
    refused(&sim("muscles.gm1.v0"), &["PATH=VALUE"]);
    refused(
        &sim("muscles.gm1.v0=-5"),
        &["--set muscles.gm1.v0=-5", "v0"],
    );
    refused(
        &sim("network.cells.LG.tau_s=1"),
        &["reads no `network` file"],
    );
    refused(
        &[
            "simulate",
            "--set",
            "model.drive.f_ref_hz=10",
            "--set",
            "model.drive.f_ref_hz=20",
        ],
        &["set twice"],
    );
    std::fs::write(dir.join("s.csv"), "neuron,time_s\nGM,0.5\n").unwrap();
    refused(
        &["simulate", "--spikes", "s.csv", "--set", "pattern.period=5"],
        &["spike file", "pattern.period"],
    );
    refused(
        &["simulate", "--compare", "default"],
        &["already is the default"],
    );
    // Neuron names are case-sensitive, and the line is named.
    std::fs::write(dir.join("s.csv"), "neuron,time_s\nGM,0.5\ngm,0.7\n").unwrap();
    refused(
        &["simulate", "--spikes", "s.csv"],
        &["s.csv:3", "unknown neuron `gm`", "did you mean `GM`"],
    );
}

#[test]
fn compare_reads_any_run_folders_and_reports_every_difference() {
    let dir = scratch();
    ok(&dir, &["simulate", "--duration", "30", "--no-lag-check"]);
    ok(
        &dir,
        &[
            "simulate",
            "--network",
            &format!("{ROOT}/configs/network/gastric.toml"),
            "--closed-loop",
            "--duration",
            "20",
            "--no-lag-check",
        ],
    );
    let out = ok(
        &dir,
        &[
            "compare",
            "out/spontaneous",
            "out/proctolin",
            "out/gastric-closed",
            "--out",
            "cmp/three.svg",
        ],
    );
    let svg = std::fs::read_to_string(dir.join("cmp/three.svg")).unwrap();
    assert!(svg.contains("gastric-closed") && svg.contains("spontaneous"));
    let csv = std::fs::read_to_string(dir.join("cmp/three.csv")).unwrap();
    assert!(csv.starts_with("metric,unit,spontaneous,"), "{csv}");
    // The table's proctolin - spontaneous is the difference of the run records.
    let s = json(&dir.join("out/spontaneous/run.json"));
    let p = json(&dir.join("out/proctolin/run.json"));
    let want = p["summary"]["forward_while_closed"].as_f64().unwrap()
        - s["summary"]["forward_while_closed"].as_f64().unwrap();
    let row = csv
        .lines()
        .find(|l| l.starts_with("forward while closed,"))
        .unwrap();
    let got: f64 = row.split(',').nth(6).unwrap().parse().unwrap();
    assert!((got - want).abs() < 1e-12, "{row}: {got} vs {want}");
    assert!(text(&out.stdout).contains("forward while closed (mm)"));
    // Not a run folder: named.
    let out = xtask(&dir, &["compare", "out/spontaneous", "cmp"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("not a run folder"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_cycle_figure_marks_every_cycle_and_the_closed_intervals() {
    let dir = scratch();
    ok(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "40",
            "--no-lag-check",
        ],
    );
    let run = dir.join("out/proctolin");
    let svg = std::fs::read_to_string(run.join("cycles.svg")).unwrap();
    let cycles = json(&run.join("run.json"))["cycles"]
        .as_array()
        .unwrap()
        .len();
    assert!(cycles >= 3);
    assert_eq!(svg.matches("class=\"cycle-class\"").count(), cycles);
    // Proctolin closes the lateral teeth once per cycle.
    let closed = svg.matches("class=\"closed\"").count();
    assert!(
        closed >= cycles && closed <= cycles + 1,
        "{closed} closed intervals, {cycles} cycles"
    );
    // Muscles with one drive are drawn once, named by their neuron.
    let f5 = std::fs::read_to_string(run.join("figure5.svg")).unwrap();
    // (wrapped to stay on the page)
    assert!(
        f5.contains(">GM: gm1, gm2, gm3a,</tspan>") && f5.contains(">gm3c</tspan>"),
        "activation legend"
    );
}

#[test]
fn sweeps_plot_keep_trajectories_and_print_the_numbers_meant() {
    let dir = scratch();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s\"\npattern = \"proctolin\"\nduration = 12.0\ndesign = \"grid\"\n\
         tie = { \"pattern.neurons.MG.duty\" = \"pattern.neurons.LG.duty\" }\n\
         [[parameter]]\npath = \"pattern.neurons.LG.duty\"\nrange = [0.3, 0.4]\nsteps = 3\n",
    )
    .unwrap();
    ok(
        &dir,
        &[
            "sweep",
            "s.toml",
            "--plot",
            "forward_excursion",
            "--trajectories",
            "--set",
            "muscles.gm1.v0=8",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("out/sweeps/s.csv")).unwrap();
    let values: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(values, ["0.3", "0.35", "0.4"]);
    let svg = std::fs::read_to_string(dir.join("out/sweeps/s-forward_excursion.svg")).unwrap();
    assert_eq!(svg.matches("class=\"point\"").count(), 3);
    for k in 0..3 {
        let t = std::fs::read_to_string(dir.join(format!("out/sweeps/s-runs/run-00000{k}.csv")))
            .unwrap();
        assert!(t.starts_with("t,"));
        assert_eq!(t.lines().count(), 1 + 1201);
    }
    // A bad metric is refused before any run; a resume without the --set is
    // another plan, refused; with it, the finished sweep is plotted again.
    let out = xtask(&dir, &["sweep", "s.toml", "--resume", "--plot", "speed"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("must be one of"),
        "{}",
        text(&out.stderr)
    );
    let out = xtask(&dir, &["sweep", "s.toml", "--resume", "--plot", "cycles"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("another sweep plan"),
        "{}",
        text(&out.stderr)
    );
    ok(
        &dir,
        &[
            "sweep",
            "s.toml",
            "--resume",
            "--plot",
            "cycles",
            "--set",
            "muscles.gm1.v0=8",
        ],
    );
    assert!(dir.join("out/sweeps/s-cycles.svg").is_file());
}

/// Every relative link of README.md and docs/*.md names a file that exists:
/// markdown links (relative to the file), paths into the repository
/// (`crates/...`, `configs/...`, `docs/...`, `xtask/...`, `fixtures/...`,
/// from the root), and bare `NAME.md` in docs/ (a sibling doc).
#[test]
fn every_relative_link_in_the_docs_resolves() {
    let root = Path::new(ROOT);
    let mut files = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            files.push(p);
        }
    }
    let mut broken = Vec::new();
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let dir = f.parent().unwrap();
        let in_docs = dir.ends_with("docs");
        // Markdown links: ](target)
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(j) = rest.find(')') else { break };
            let target = rest[..j].split('#').next().unwrap().trim();
            rest = &rest[j..];
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            if !dir.join(target).exists() {
                broken.push(format!("{}: link {target}", f.display()));
            }
        }
        // Paths written out in the text.
        for word in text.split(|c: char| c.is_whitespace() || "`(),;\"'|".contains(c)) {
            let w = word.trim_end_matches(['.', ':', ']']);
            if w.contains(['*', '<', '>', '{', '[', '$']) || w.ends_with('/') {
                continue;
            }
            let repo = ["crates/", "configs/", "docs/", "xtask/", "fixtures/"]
                .iter()
                .any(|p| w.starts_with(p));
            let sibling = in_docs && !w.contains('/') && w.ends_with(".md") && w.len() > 3;
            if repo {
                checked += 1;
                if !root.join(w).exists() {
                    broken.push(format!("{}: path {w}", f.display()));
                }
            } else if sibling {
                checked += 1;
                if !dir.join(w).exists() {
                    broken.push(format!("{}: doc {w}", f.display()));
                }
            }
        }
    }
    assert!(
        checked > 50,
        "only {checked} references found: the scan is broken"
    );
    assert!(
        broken.is_empty(),
        "broken references:\n{}",
        broken.join("\n")
    );
}

#[test]
fn set_works_on_the_other_commands_files() {
    let dir = scratch();
    let exp = format!("{ROOT}/configs/isometric/gm1_20hz.toml");
    let peak = |extra: &[&str]| -> f64 {
        let mut args = vec!["isometric", exp.as_str(), "--out", "i.csv"];
        args.extend_from_slice(extra);
        let out = ok(&dir, &args);
        let s = text(&out.stdout);
        let k = s.find("peak tension ").unwrap() + "peak tension ".len();
        s[k..].split(' ').next().unwrap().parse().unwrap()
    };
    let (at20, at10) = (
        peak(&[]),
        peak(&["--set", "experiment.stimulus.frequency_hz=10"]),
    );
    assert!(at10 < 0.8 * at20, "10 Hz {at10} mN vs 20 Hz {at20} mN");
    ok(
        &dir,
        &[
            "geometry",
            "--out",
            "g.svg",
            "--set",
            "geometry.suspension.translation=150",
        ],
    );
    let fit_cfg = format!("{ROOT}/configs/fit/gm1.toml");
    let fit_data = format!("{ROOT}/fixtures/gm1");
    for (args, says) in [
        (
            vec!["geometry", "--set", "muscles.gm1.v0=1"],
            "reads no `muscles` file",
        ),
        (
            vec![
                "fit-gm1",
                "--data",
                fit_data.as_str(),
                "--config",
                fit_cfg.as_str(),
                "--set",
                "experiment.startz=1",
            ],
            "no key `startz`",
        ),
        (
            vec!["isometric", exp.as_str(), "--set", "experiment.dt=fast"],
            "has a number here",
        ),
    ] {
        let out = xtask(&dir, &args);
        assert!(!out.status.success(), "{args:?}");
        assert!(
            text(&out.stderr).contains(says),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
}

/// The value of `index` of `param` in an indices CSV.
fn index_value(csv: &str, param: &str, index: &str) -> f64 {
    csv.lines()
        .find(|l| l.contains(&format!(",{param},{index},")))
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn sobol_and_morris_sweeps_stream_like_sweeps_and_analyse_into_indices() {
    let dir = scratch();
    // A threshold of the classifier cannot change the forward movement
    // while closed: its total index must be exactly 0.
    let sweep = |design: &str, samples: usize| {
        format!(
            "name = \"{design}\"\npattern = \"proctolin\"\nduration = 30.0\ndesign = \"{design}\"\n\
             samples = {samples}\nseed = 3\n\
             [solver]\nintegrator = \"rosenbrock\"\ndt = 0.001\nrtol = 2e-4\natol = 2e-4\nh_max = 0.05\noutput_step = 0.01\n\
             [[parameter]]\npath = \"muscles.gm1.v0\"\nrange = [5.0, 20.0]\n\
             [[parameter]]\npath = \"pattern.neurons.LG.duty\"\nrange = [0.3, 0.5]\n\
             [[parameter]]\npath = \"model.analysis.squeeze_phase\"\nrange = [0.1, 0.2]\n"
        )
    };
    std::fs::write(dir.join("sobol.toml"), sweep("sobol", 16)).unwrap();
    std::fs::write(dir.join("morris.toml"), sweep("morris", 6)).unwrap();
    // Sharded like any sweep, then analysed from the shards.
    for i in 0..2 {
        ok(&dir, &["sweep", "sobol.toml", "--shard", &format!("{i}/2")]);
    }
    let out = ok(
        &dir,
        &[
            "sweep",
            "analyse",
            "sobol.toml",
            "--metric",
            "forward_while_closed",
        ],
    );
    let table = text(&out.stdout);
    assert!(
        table.contains("Sobol indices") && table.contains("80 runs"),
        "{table}"
    );
    let csv = std::fs::read_to_string(dir.join("out/sweeps/sobol-indices.csv")).unwrap();
    let value = |param: &str, index: &str| index_value(&csv, param, index);
    assert_eq!(value("model.analysis.squeeze_phase", "ST"), 0.0, "{csv}");
    assert!(value("pattern.neurons.LG.duty", "ST") > 0.05, "{csv}");
    assert!(
        dir.join("out/sweeps/sobol-forward_while_closed-indices.svg")
            .is_file()
    );
    // Morris: the same parameter has no effect at all.
    ok(&dir, &["sweep", "morris.toml"]);
    ok(
        &dir,
        &[
            "sweep",
            "analyse",
            "morris.toml",
            "--metric",
            "forward_while_closed",
        ],
    );
    let csv = std::fs::read_to_string(dir.join("out/sweeps/morris-indices.csv")).unwrap();
    let mu_star = |param: &str| index_value(&csv, param, "mu*");
    assert_eq!(mu_star("model.analysis.squeeze_phase"), 0.0, "{csv}");
    assert!(mu_star("muscles.gm1.v0") > 0.0);
    // An unfinished sweep is not analysed.
    std::fs::remove_file(dir.join("out/sweeps/sobol.shard-1-of-2.csv")).unwrap();
    let out = xtask(&dir, &["sweep", "analyse", "sobol.toml"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("40 of 80 runs are not done"),
        "{}",
        text(&out.stderr)
    );
}

/// A small robustness file: three assumed numbers, `design` and `samples` given.
fn small_robustness(design: &str, samples: usize) -> String {
    format!(
        "name = \"r\"\ncompare = [\"spontaneous\", \"proctolin\"]\nduration = 20.0\n\
         design = \"{design}\"\nsamples = {samples}\nseed = 3\nlengths_follow_paths = true\n\
         [claim]\nmin_relative = 0.12\n\
         [solver]\nintegrator = \"rosenbrock\"\ndt = 0.001\nrtol = 2e-4\natol = 2e-4\nh_max = 0.05\noutput_step = 0.01\n\
         [[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.8, 3.2]\nsource = \"literature\"\n\
         [[parameter]]\npath = \"muscles.gm6b.rest_fraction\"\nrange = [0.77, 1.0]\nsource = \"literature\"\n\
         [[parameter]]\npath = \"geometry.paths.gm1.to.at.1\"\nshift = [-0.5, 0.5]\nsource = \"assumed\"\n"
    )
}

#[test]
fn robustness_runs_pairs_like_a_sweep_and_reports_the_same_from_shards() {
    let dir = scratch();
    std::fs::write(dir.join("r.toml"), small_robustness("sobol", 2)).unwrap();
    let whole = ok(&dir, &["robustness", "r.toml", "--out", "whole"]);
    let said = text(&whole.stdout);
    assert!(said.contains("The claim holds in"), "{said}");
    for f in [
        "r.csv",
        "r-report.md",
        "r-effect.svg",
        "r-classes.svg",
        "r-uncertainty.svg",
        "r-holds-indices.svg",
        "r-effect-indices.svg",
        "r-indices.csv",
    ] {
        assert!(dir.join("whole").join(f).is_file(), "{f}");
    }
    // Two shards, then the report from their files: the same report.
    for s in ["0/2", "1/2"] {
        ok(
            &dir,
            &["robustness", "r.toml", "--out", "sharded", "--shard", s],
        );
    }
    assert!(!dir.join("sharded/r-report.md").exists());
    ok(
        &dir,
        &["robustness", "report", "r.toml", "--out", "sharded"],
    );
    let read = |p: &str| std::fs::read_to_string(dir.join(p)).unwrap();
    assert_eq!(read("whole/r-report.md"), read("sharded/r-report.md"));
    assert_eq!(read("whole/r-indices.csv"), read("sharded/r-indices.csv"));
    // Every row says whether the claim holds; the report counts them.
    let csv = read("whole/r.csv");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "holds").unwrap();
    let holds = csv
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(k) == Some("true"))
        .count();
    assert_eq!(csv.lines().count() - 1, 2 * (3 + 2));
    assert!(read("whole/r-report.md").contains(&format!("The claim holds in {holds} of")));
}

#[test]
fn robustness_refuses_a_range_without_its_source_and_writes_nothing() {
    let dir = scratch();
    let bad = small_robustness("lhs", 4).replace("source = \"assumed\"\n", "");
    std::fs::write(dir.join("r.toml"), bad).unwrap();
    let out = xtask(&dir, &["robustness", "r.toml", "--out", "o"]);
    assert!(!out.status.success());
    let e = text(&out.stderr);
    assert!(
        e.contains("r.toml") && e.contains("parameter[2].source"),
        "{e}"
    );
    assert!(!dir.join("o").exists());
    let single = small_robustness("lhs", 4).replace(
        "compare = [\"spontaneous\", \"proctolin\"]",
        "pattern = \"proctolin\"",
    );
    std::fs::write(dir.join("s.toml"), single).unwrap();
    let e = text(&xtask(&dir, &["robustness", "s.toml", "--out", "o"]).stderr);
    assert!(e.contains("compare"), "{e}");
    assert!(!dir.join("o").exists());
}

#[test]
fn isometric_protocols_write_traces_peaks_and_a_figure_in_one_folder() {
    let dir = scratch();
    let exp = format!("{ROOT}/configs/isometric/morris_hooper1997.toml");
    let out = ok(&dir, &["isometric", &exp, "--out", "mh"]);
    assert!(
        text(&out.stdout).contains("18 runs"),
        "{}",
        text(&out.stdout)
    );
    let peaks = std::fs::read_to_string(dir.join("mh/peaks.csv")).unwrap();
    assert!(peaks.starts_with("variant,run,frequency_hz,interval_s,spikes,train,onset_s,peak_mN"));
    assert_eq!(peaks.lines().count(), 1 + 18);
    assert!(
        // A single burst has no interval: an empty cell, never NaN.
        peaks.contains("linear,\"20 Hz, 2 spikes\",20,,2,1,"),
        "{peaks}"
    );
    let traces = std::fs::read_to_string(dir.join("mh/traces.csv")).unwrap();
    assert!(traces.starts_with("variant,run,t,n,e,a,l_c,tension\n"));
    let svg = std::fs::read_to_string(dir.join("mh/protocol.svg")).unwrap();
    assert!(svg.contains("against spike number") && svg.ends_with("</svg>\n"));
    // A bad value is refused by key, and nothing is written.
    let bad = xtask(
        &dir,
        &[
            "isometric",
            &exp,
            "--out",
            "bad",
            "--set",
            "experiment.protocol.start=-1",
        ],
    );
    assert!(!bad.status.success());
    assert!(
        text(&bad.stderr).contains("protocol.start"),
        "{}",
        text(&bad.stderr)
    );
    assert!(!dir.join("bad").exists());
}

#[test]
fn the_four_conditions_of_a_modulator_make_one_table_and_one_figure() {
    let dir = scratch();
    let out = ok(
        &dir,
        &[
            "simulate",
            "--on-muscles",
            "proctolin",
            "--duration",
            "20",
            "--no-lag-check",
        ],
    );
    let said = text(&out.stdout);
    // One compact table: a column per condition, no 250-character lines.
    let header = said.lines().find(|l| l.starts_with("metric ")).unwrap();
    assert!(
        header.split_whitespace().collect::<Vec<_>>() == ["metric", "A", "B", "C", "D"],
        "{said}"
    );
    assert_eq!(said.matches("\nmetric ").count(), 1, "{said}");
    let table: Vec<&str> = said
        .lines()
        .skip_while(|l| !l.starts_with("metric "))
        .take_while(|l| !l.starts_with("(means"))
        .collect();
    assert!(
        table.len() > 8 && table.iter().all(|l| l.len() < 120),
        "{said}"
    );
    assert!(
        said.contains("C: spontaneous+proctolin-on-muscles"),
        "{said}"
    );
    let fwc = said
        .lines()
        .find(|l| l.starts_with("forward while closed"))
        .unwrap();
    assert!(fwc.contains(" %)"), "{fwc}");
    let svg = std::fs::read_to_string(
        dir.join("out/conditions-spontaneous-proctolin+proctolin-on-muscles.svg"),
    )
    .unwrap();
    assert!(svg.contains("A spontaneous, B proctolin"), "{svg}");
}

#[test]
fn a_modulator_on_the_muscles_changes_the_run_and_names_its_folder() {
    let dir = scratch();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--pattern",
            "spontaneous",
            "--duration",
            "8",
            "--no-lag-check",
        ];
        args.extend_from_slice(extra);
        ok(&dir, &args)
    };
    run(&[]);
    run(&["--on-muscles", "proctolin"]);
    let plain = json(&dir.join("out/spontaneous/run.json"));
    let moved = json(&dir.join("out/spontaneous+proctolin-on-muscles/run.json"));
    assert_ne!(plain["model_hash"], moved["model_hash"]);
    assert!(plain.get("muscle_modulators").is_none());
    assert_eq!(
        moved["muscle_modulators"][0],
        "configs/modulators/proctolin.toml (shipped)"
    );
    let peak = |d: &str| {
        let csv = std::fs::read_to_string(dir.join(format!("out/{d}/trajectory.csv"))).unwrap();
        let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let col = head.iter().position(|h| *h == "gm1_activation").unwrap();
        csv.lines()
            .skip(1)
            .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap())
            .fold(0.0, f64::max)
    };
    let (a, b) = (
        peak("spontaneous"),
        peak("spontaneous+proctolin-on-muscles"),
    );
    assert!(b > 1.2 * a, "gm1 activation peak {a} -> {b}");
    // A modulator naming an unknown muscle is refused by key.
    std::fs::write(
        dir.join("bad.toml"),
        "name = \"x\"\nnote = \"test\"\n[muscles.gm5]\ngain = 2.0\n",
    )
    .unwrap();
    let bad = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "spontaneous",
            "--on-muscles",
            "bad.toml",
        ],
    );
    assert!(!bad.status.success());
    let e = text(&bad.stderr);
    assert!(e.contains("bad.toml") && e.contains("muscles.gm5"), "{e}");
}

#[test]
fn the_closed_loop_applies_the_network_modulator_and_the_muscle_action_together() {
    let dir = scratch();
    let net = format!("{ROOT}/configs/network/gastric.toml");
    ok(
        &dir,
        &[
            "simulate",
            "--network",
            &net,
            "--modulator",
            "proctolin",
            "--on-muscles",
            "proctolin",
            "--closed-loop",
            "--duration",
            "10",
            "--no-lag-check",
        ],
    );
    let rec = json(&dir.join("out/gastric-proctolin-closed+proctolin-on-muscles/run.json"));
    assert_eq!(
        rec["muscle_modulators"][0],
        "configs/modulators/proctolin.toml (shipped)"
    );
}

/// `infer` on a chewing target (example 2 shrunk): ABC's particles with
/// their distances, the report's predictive chewing, a band per cusp.
#[test]
fn an_abc_inference_writes_the_compatible_set_and_its_chewing() {
    let dir = scratch();
    let text = std::fs::read_to_string(format!("{ROOT}/configs/inverse/squeeze.toml")).unwrap();
    let head = text.split("[[parameter]]").next().unwrap();
    let spec = common::replace_line(head, "particles = ", "particles = 12");
    let spec = common::replace_line(&spec, "max_moves = ", "max_moves = 3");
    let spec = format!(
        "{spec}[[parameter]]\npath = \"pattern.neurons.LG.onset\"\nrange = [0.0, 0.9]\nsource = \"assumed (test)\"\n\n\
         [[parameter]]\npath = \"pattern.neurons.LG.duty\"\nrange = [0.15, 0.7]\nsource = \"assumed (test)\"\n"
    );
    std::fs::write(dir.join("squeeze.toml"), spec).unwrap();
    ok(&dir, &["infer", "squeeze.toml", "--out", "sq"]);
    let posterior = std::fs::read_to_string(dir.join("sq/posterior.csv")).unwrap();
    assert!(
        posterior.starts_with("pattern.neurons.LG.onset,pattern.neurons.LG.duty,distance\n"),
        "{posterior}"
    );
    assert_eq!(posterior.lines().count(), 13);
    for line in posterior.lines().skip(1) {
        let d: f64 = line.rsplit(',').next().unwrap().parse().unwrap();
        assert!(d <= 1.0, "{line}");
    }
    let report = std::fs::read_to_string(dir.join("sq/report.txt")).unwrap();
    assert!(report.contains("every steady cycle squeeze"), "{report}");
    assert!(
        report.contains("Predictive chewing over 12 draws"),
        "{report}"
    );
    assert!(report.contains("squeeze: 12,"), "{report}");
    let predicted = std::fs::read_to_string(dir.join("sq/predictive.svg")).unwrap();
    assert_eq!(predicted.matches("class=\"band\"").count(), 5);
    assert!(dir.join("sq/state.json").is_file() && dir.join("sq/posterior-pairs.svg").is_file());
    // The inferred raster: a line per draw in each of the pattern's five
    // neuron rows (more where a burst wraps past the cycle's end), the
    // base pattern outlined.
    let raster = std::fs::read_to_string(dir.join("sq/raster.svg")).unwrap();
    assert!(raster.contains("(12 draws; period 10 s)"), "{raster}");
    assert!(raster.matches("class=\"burst\"").count() >= 60);
    assert!(raster.matches("class=\"base\"").count() >= 5);
}

/// `synthetic-target --view`: a track in image units from a run, the
/// camera given with a negative offset, saying it is synthetic and how it
/// was seen; a track column without `--view` is refused by name.
#[test]
fn a_synthetic_track_is_the_run_seen_by_the_stated_camera() {
    let dir = scratch();
    ok(
        &dir,
        &[
            "simulate",
            "--duration",
            "2",
            "--no-lag-check",
            "--out",
            "r",
        ],
    );
    let run = "r/spontaneous";
    ok(
        &dir,
        &[
            "synthetic-target",
            run,
            "--view",
            "frontal",
            "--camera",
            "20,3,-4",
            "--columns",
            "medial_v,lateral_u",
            "--noise",
            "0",
            "--out",
            "track.csv",
        ],
    );
    let track = std::fs::read_to_string(dir.join("track.csv")).unwrap();
    assert!(
        track.starts_with(
            "# SYNTHETIC: model output seen in a frontal view (scale 20 per mm, offsets 3, -4)"
        ),
        "{track}"
    );
    let traj = std::fs::read_to_string(dir.join(run).join("trajectory.csv")).unwrap();
    let rows: Vec<Vec<f64>> = traj
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let head: Vec<&str> = traj
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .split(',')
        .collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (mz, lx, lz) = (col("medial_z"), col("lateral_x"), col("lateral_z"));
    // The reference: the medial and lateral cusps' midpoint at rest (row 0).
    let (x_ref, z_ref) = (0.5 * rows[0][lx], 0.5 * (rows[0][mz] + rows[0][lz]));
    let body: Vec<Vec<f64>> = track
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let last = body.last().unwrap();
    let row = rows.iter().find(|r| (r[0] - last[0]).abs() < 1e-9).unwrap();
    assert!(
        (last[1] - (20.0 * (row[mz] - z_ref) - 4.0)).abs() < 1e-9,
        "{last:?}"
    );
    assert!(
        (last[2] - (20.0 * (row[lx] - x_ref) + 3.0)).abs() < 1e-9,
        "{last:?}"
    );
    // An inference from it: the camera's unknowns in the report, the
    // predictive figure in image units.
    std::fs::write(
        dir.join("track.toml"),
        "name = \"track\"\npattern = \"spontaneous\"\nduration = 2.0\n\n\
         [target]\nfile = \"track.csv\"\nview = \"frontal\"\ncolumns = [\"medial_v\", \"lateral_u\"]\nnoise = 1.0\n\n\
         [target.camera]\nscale = [10.0, 40.0]\noffset_u = [-10.0, 10.0]\noffset_v = [-10.0, 10.0]\nsource = \"assumed (test)\"\n\n\
         [method]\nkind = \"smc\"\nparticles = 10\nseed = 1\ness_fraction = 0.5\nmax_moves = 2\nmax_simulations = 20000\n\n\
         [[parameter]]\npath = \"muscles.gm6b.f_max\"\nfactor = [0.5, 2.0]\nsource = \"assumed (test)\"\n",
    )
    .unwrap();
    ok(&dir, &["infer", "track.toml", "--out", "inf"]);
    let report = std::fs::read_to_string(dir.join("inf/report.txt")).unwrap();
    assert!(
        report.contains("| camera.offset_v |") && report.contains("SYNTHETIC, its comments say"),
        "{report}"
    );
    let figure = std::fs::read_to_string(dir.join("inf/predictive.svg")).unwrap();
    assert!(
        figure.contains("medial_v (image units)") && !figure.contains("(mm)"),
        "{figure}"
    );
    let out = common::xtask(
        &dir,
        &[
            "synthetic-target",
            run,
            "--columns",
            "medial_u",
            "--out",
            "bad.csv",
        ],
    );
    assert!(!out.status.success() && !dir.join("bad.csv").exists());
    // An existing --out is refused and left as it was.
    let again = common::xtask(&dir, &["synthetic-target", run, "--out", "track.csv"]);
    assert!(!again.status.success() && text(&again.stderr).contains("exists"));
    assert_eq!(
        std::fs::read_to_string(dir.join("track.csv")).unwrap(),
        track
    );
    assert!(
        text(&out.stderr).contains("not a cusp column"),
        "{}",
        text(&out.stderr)
    );
}
