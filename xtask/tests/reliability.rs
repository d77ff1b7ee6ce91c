//! What a command guarantees about its output (docs/guarantees.md), tried as
//! a hostile but ordinary user would: names that address other folders, two
//! writers, kills, corrupted results, absurd sizes, garbage data, a full
//! disk, and generated inputs around the valid ones. Real processes only.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{
    ROOT, refused, refused_saying, replace_line, scratch, snapshot, start_long_run, text, xtask,
};

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn pattern_with_name(name: &str) -> String {
    let p = std::fs::read_to_string(format!("{ROOT}/configs/patterns/proctolin.toml")).unwrap();
    replace_line(&p, "name = ", &format!("name = {}", toml_string(name)))
}

fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[test]
fn a_pattern_name_never_addresses_anything_but_one_folder_inside_out() {
    let dir = scratch();
    let victim = dir.join("victim");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("keep.txt"), "data").unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/mine.txt"), "mine").unwrap();
    let before = snapshot(&dir);
    for name in [
        "",
        ".",
        "..",
        "../victim",
        victim.to_str().unwrap(),
        "a/b",
        "a\\b",
        ".hidden",
        "bell\u{7}",
        " padded ",
    ] {
        std::fs::write(dir.join("p.toml"), pattern_with_name(name)).unwrap();
        let out = xtask(
            &dir,
            &[
                "simulate",
                "--pattern",
                "p.toml",
                "--duration",
                "3",
                "--no-lag-check",
            ],
        );
        let err = refused(&out);
        assert!(
            err.contains("p.toml") && err.contains("`name`"),
            "{name:?}: {err}"
        );
        let mut after = snapshot(&dir);
        after.remove(&dir.join("p.toml"));
        let mut expected = before.clone();
        expected.remove(&dir.join("p.toml"));
        assert_eq!(after, expected, "{name:?} touched files");
    }
    // A sweep's name likewise.
    std::fs::write(
        dir.join("s.toml"),
        "name = \"../../x\"\npattern = \"proctolin\"\nduration = 5.0\ndesign = \"lhs\"\nsamples = 2\n\
         [[parameter]]\npath = \"muscles.gm1.v0\"\nrange = [5.0, 10.0]\n",
    )
    .unwrap();
    refused_saying(
        &dir,
        &["sweep", "s.toml", "--out", "sw"],
        &["s.toml", "`name`"],
    );
    assert!(!dir.join("sw").exists() && !dir.join("../x.csv").exists());
}

/// Starts `simulate` with a long run into `out` and waits until it holds the lock.
fn temp_leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(".tmp-") || n.contains(".old-"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_second_writer_into_the_same_out_is_refused_naming_the_holder() {
    let dir = scratch();
    let mut first = start_long_run(&dir, "2000");
    let second = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "600",
            "--no-lag-check",
        ],
    );
    let err = refused(&second);
    assert!(
        err.contains("being written by another") && err.contains(&format!("pid {}", first.id())),
        "{err}"
    );
    assert!(first.wait().unwrap().success());
    // The first run's output is whole and its own: 2000 s, complete.
    let json = std::fs::read_to_string(dir.join("out/proctolin/run.json")).unwrap();
    assert!(
        json.contains("\"complete\": true") && json.contains("\"duration\": 2000.0"),
        "{json}"
    );
    let csv = std::fs::read_to_string(dir.join("out/proctolin/trajectory.csv")).unwrap();
    let last = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .to_owned();
    assert_eq!(last.parse::<f64>().unwrap(), 2000.0);
    assert!(temp_leftovers(&dir.join("out")).is_empty());
}

#[test]
fn a_killed_run_leaves_the_previous_result_and_the_next_run_cleans_up() {
    let dir = scratch();
    let ok = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "20",
            "--no-lag-check",
        ],
    );
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let previous = snapshot(&dir.join("out/proctolin"));
    let mut child = start_long_run(&dir, "5000");
    // Wait for its temporary folder, then kill it.
    let t0 = Instant::now();
    while temp_leftovers(&dir.join("out")).is_empty() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !temp_leftovers(&dir.join("out")).is_empty(),
        "nothing temporary to clean"
    );
    assert_eq!(
        snapshot(&dir.join("out/proctolin")),
        previous,
        "the previous result changed"
    );
    // The next run takes the lock (the kernel released it), cleans and says so.
    let next = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "10",
            "--no-lag-check",
        ],
    );
    assert!(next.status.success(), "{}", text(&next.stderr));
    assert!(
        text(&next.stderr).contains("removed"),
        "{}",
        text(&next.stderr)
    );
    assert!(temp_leftovers(&dir.join("out")).is_empty());
}

#[test]
fn absurd_sizes_are_refused_before_any_work_with_the_estimate() {
    let dir = scratch();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["simulate", "--duration", "nan"], "finite"),
        (vec!["simulate", "--duration", "inf"], "finite"),
        (vec!["simulate", "--duration", "1e12"], "--max-duration"),
        (
            vec!["simulate", "--output-step", "1e-7"],
            "GB of trajectory",
        ),
        (
            vec!["simulate", "--integrator", "rk4", "--dt", "1e-12"],
            "--max-steps",
        ),
        // A setting the integrator would ignore.
        (vec!["simulate", "--dt", "0.0005"], "is RK4's fixed step"),
        (
            vec!["simulate", "--integrator", "rk4", "--rtol", "1e-7"],
            "is a tolerance of the adaptive integrators",
        ),
        (
            vec!["simulate", "--duration", "100", "--max-output", "1000"],
            "--max-output",
        ),
    ];
    for (args, says) in cases {
        let err = refused(&xtask(&dir, &args));
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(
            !dir.join("out/spontaneous").exists(),
            "{args:?} wrote output"
        );
    }
    // A period of 1 us is no rhythm (it once ran 5 us and claimed a steady
    // cycle); the shortest allowed one over a day: far too many spikes,
    // counted before generating any.
    let p = std::fs::read_to_string(format!("{ROOT}/configs/patterns/proctolin.toml")).unwrap();
    std::fs::write(
        dir.join("us.toml"),
        replace_line(&p, "period", "period = 1e-6"),
    )
    .unwrap();
    refused_saying(
        &dir,
        &["simulate", "--pattern", "us.toml"],
        &["period", "must be at least 0.1 s"],
    );
    let fast = replace_line(&p, "period", "period = 0.1");
    std::fs::write(dir.join("fast.toml"), fast).unwrap();
    refused_saying(
        &dir,
        &["simulate", "--pattern", "fast.toml", "--duration", "80000"],
        &["spikes", "--max-spikes"],
    );
    // A spike at t = 1e9 s makes the default duration absurd.
    std::fs::write(dir.join("late.csv"), "neuron,time_s\nGM,0.5\nGM,1e9\n").unwrap();
    refused_saying(
        &dir,
        &["simulate", "--spikes", "late.csv"],
        &["last spike", "--max-duration"],
    );
    // More spikes than the limit.
    let mut many = String::from("neuron,time_s\n");
    for k in 0..200 {
        many.push_str(&format!("GM,{}\n", 0.001 * k as f64));
    }
    std::fs::write(dir.join("many.csv"), many).unwrap();
    refused_saying(
        &dir,
        &["simulate", "--spikes", "many.csv", "--max-spikes", "100"],
        &["--max-spikes"],
    );
    // Sweeps: too many runs, too long runs.
    for (samples, duration, says) in [
        ("2000000000", "5.0", "--max-runs"),
        ("2", "1e12", "--max-duration"),
    ] {
        std::fs::write(
            dir.join("s.toml"),
            format!(
                "name = \"s\"\npattern = \"proctolin\"\nduration = {duration}\ndesign = \"lhs\"\nsamples = {samples}\n\
                 [[parameter]]\npath = \"muscles.gm1.v0\"\nrange = [5.0, 10.0]\n"
            ),
        )
        .unwrap();
        refused_saying(&dir, &["sweep", "s.toml", "--out", "sw"], &[says]);
        assert!(!dir.join("sw/s.csv").exists());
    }
}

#[test]
fn spike_files_without_input_are_refused_and_a_byte_order_mark_is_read() {
    let dir = scratch();
    std::fs::write(dir.join("empty.csv"), "neuron,time_s\n").unwrap();
    refused_saying(
        &dir,
        &["simulate", "--spikes", "empty.csv"],
        &["empty.csv:1", "no spikes"],
    );
    std::fs::write(dir.join("cell.csv"), "neuron,cell,time_s\nGM,,0.5\n").unwrap();
    refused_saying(
        &dir,
        &["simulate", "--spikes", "cell.csv"],
        &["cell.csv:2", "empty cell"],
    );
    std::fs::write(
        dir.join("bom.csv"),
        "\u{feff}neuron,time_s\nGM,0.5\nGM,0.6\n",
    )
    .unwrap();
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--spikes",
            "bom.csv",
            "--duration",
            "3",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Its single burst makes no steady cycle: no metrics and no class.
    let stdout = text(&out.stdout);
    let row = stdout.lines().find(|l| l.starts_with("bom")).unwrap();
    assert!(
        row.contains(" - ") && row.trim_end().ends_with("none"),
        "{row}"
    );
    let json = std::fs::read_to_string(dir.join("out/bom/run.json")).unwrap();
    assert!(json.contains("\"summary\": null"), "{json}");
}

#[test]
fn a_diverged_run_says_why_with_the_steps_it_took() {
    let dir = scratch();
    // RK4 at 10 ms is unstable on this model: every run diverges.
    std::fs::write(
        dir.join("s.toml"),
        "name = \"d\"\npattern = \"proctolin\"\nduration = 10.0\ndesign = \"grid\"\n\
         [[parameter]]\npath = \"muscles.gm1.f_max\"\nvalues = [200.0]\n\
         [solver]\nintegrator = \"rk4\"\ndt = 0.01\nrtol = 1e-6\natol = 1e-6\nh_max = 0.05\noutput_step = 0.01\n",
    )
    .unwrap();
    // A sweep whose every run failed has no result: it says so and fails,
    // keeping its rows.
    let err = refused(&xtask(&dir, &["sweep", "s.toml", "--out", "sw"]));
    assert!(
        err.contains("every one of the 1 runs failed") && err.contains("stopped at t ="),
        "{err}"
    );
    let csv = std::fs::read_to_string(dir.join("sw/d.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    assert_eq!(col("complete"), "false");
    assert!(col("error").contains("stopped at t ="), "{csv}");
    assert!(col("steps").parse::<u64>().unwrap() > 0, "{csv}");
    assert_eq!(
        col("forward_while_closed"),
        "",
        "metrics of a diverged run must be absent"
    );
    assert!(!csv.contains("NaN"));
}

fn sweep_file(dir: &Path, values: &str) -> PathBuf {
    let p = dir.join("g.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"g\"\npattern = \"proctolin\"\nduration = 6.0\ndesign = \"grid\"\n\
             [[parameter]]\npath = \"muscles.gm1.f_max\"\nvalues = {values}\n"
        ),
    )
    .unwrap();
    p
}

#[test]
fn resume_proves_every_row_and_reruns_the_bad_ones() {
    let dir = scratch();
    let sweep = sweep_file(&dir, "[150.0, 180.0, 210.0, 240.0, 270.0]");
    let s = sweep.to_str().unwrap();
    let full_out = xtask(&dir, &["sweep", s, "--out", "full"]);
    assert!(full_out.status.success(), "{}", text(&full_out.stderr));
    let full = std::fs::read_to_string(dir.join("full/g.csv")).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    let file = dir.join("part/g.csv");
    std::fs::create_dir_all(dir.join("part")).unwrap();
    // Each kind of corruption, alone, then resumed to the uninterrupted result.
    let corruptions: Vec<(&str, String)> = vec![
        ("empty file", String::new()),
        ("header only", format!("{}\n", lines[0])),
        (
            "row cut short",
            format!("{}\n{}\n{}\n", lines[0], lines[1], &lines[2][..20]),
        ),
        (
            "unfinished last line",
            format!("{}\n{}\n{}", lines[0], lines[1], &lines[2][..30]),
        ),
        (
            "bogus row",
            format!("{}\n{}\nhello,world\n", lines[0], lines[1]),
        ),
        (
            "run index out of range",
            format!(
                "{}\n{}\n{}\n",
                lines[0],
                lines[1],
                lines[1].replacen('0', "77", 1)
            ),
        ),
        (
            "value not the plan's",
            format!("{}\n{}\n", lines[0], lines[1].replacen("150.0", "151.0", 1)),
        ),
        (
            "a metric not a number",
            format!(
                "{}\n{}\n",
                lines[0],
                lines[1].replacen(",true,", ",maybe,", 1)
            ),
        ),
    ];
    for (what, content) in corruptions {
        std::fs::write(&file, &content).unwrap();
        let out = xtask(&dir, &["sweep", s, "--out", "part", "--resume"]);
        assert!(out.status.success(), "{what}: {}", text(&out.stderr));
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            full,
            "{what}: resumed file differs"
        );
    }
    // An edited sweep (same header, other values) is another plan: refused,
    // the file untouched.
    let edited = sweep_file(&dir, "[150.0, 181.0, 210.0, 240.0, 270.0]");
    let before = std::fs::read(&file).unwrap();
    refused_saying(
        &dir,
        &[
            "sweep",
            edited.to_str().unwrap(),
            "--out",
            "part",
            "--resume",
        ],
        &["another sweep plan"],
    );
    assert_eq!(std::fs::read(&file).unwrap(), before);
}

#[test]
fn merge_never_writes_its_inputs_and_refuses_missing_runs() {
    let dir = scratch();
    let sweep = sweep_file(&dir, "[150.0, 180.0, 210.0, 240.0]");
    let s = sweep.to_str().unwrap();
    for i in 0..2 {
        let out = xtask(
            &dir,
            &["sweep", s, "--out", "sh", "--shard", &format!("{i}/2")],
        );
        assert!(out.status.success(), "{}", text(&out.stderr));
    }
    let a = dir.join("sh/g.shard-0-of-2.csv");
    let b = dir.join("sh/g.shard-1-of-2.csv");
    let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());
    // A partial last line in an input (a writer still at work): refused,
    // named, and the input left alone.
    let whole = std::fs::read_to_string(&b).unwrap();
    std::fs::write(&b, format!("{whole}3,240.0,tr")).unwrap();
    let before = snapshot(&dir.join("sh"));
    refused_saying(
        &dir,
        &["sweep", "merge", a_s, b_s, "--sweep", s, "--out", "m.csv"],
        &["unfinished"],
    );
    assert_eq!(
        snapshot(&dir.join("sh")),
        before,
        "merge changed its inputs"
    );
    std::fs::write(&b, &whole).unwrap();
    let before = snapshot(&dir.join("sh"));
    // Only one shard: refused, the missing runs named.
    refused_saying(
        &dir,
        &["sweep", "merge", a_s, "--sweep", s, "--out", "m.csv"],
        &[
            "2 of 4 runs are missing: 1, 3",
            "shards not given: 1 (of 2)",
        ],
    );
    assert!(!dir.join("m.csv").exists());
    // Without knowing the plan: refused.
    refused_saying(
        &dir,
        &["sweep", "merge", a_s, b_s, "--out", "m.csv"],
        &["--expect"],
    );
    // The same shard twice: overlapping, refused.
    refused_saying(
        &dir,
        &[
            "sweep", "merge", a_s, a_s, b_s, "--sweep", s, "--out", "m.csv",
        ],
        &["overlapping"],
    );
    // Into one of its inputs: refused.
    refused_saying(
        &dir,
        &["sweep", "merge", a_s, b_s, "--expect", "4", "--out", a_s],
        &["never writes its inputs"],
    );
    // Partial, on request: written, with the gap named.
    let out = xtask(
        &dir,
        &[
            "sweep",
            "merge",
            a_s,
            "--expect",
            "4",
            "--allow-partial",
            "--out",
            "m.csv",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("missing: 1, 3"));
    // Whole: both shards, equal to a single-machine run.
    let out = xtask(
        &dir,
        &["sweep", "merge", a_s, b_s, "--sweep", s, "--out", "m.csv"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        snapshot(&dir.join("sh")),
        before,
        "merge changed its inputs"
    );
    let one = xtask(&dir, &["sweep", s, "--out", "one"]);
    assert!(one.status.success(), "{}", text(&one.stderr));
    assert_eq!(
        std::fs::read(dir.join("m.csv")).unwrap(),
        std::fs::read(dir.join("one/g.csv")).unwrap()
    );
    // A results file of another plan cannot be merged in.
    let other = sweep_file(&dir, "[150.0, 181.0, 210.0, 240.0]");
    refused_saying(
        &dir,
        &[
            "sweep",
            "merge",
            a_s,
            b_s,
            "--sweep",
            other.to_str().unwrap(),
            "--out",
            "m2.csv",
        ],
        &["another sweep plan"],
    );
}

#[test]
fn fits_that_cannot_be_trusted_write_nothing() {
    let dir = scratch();
    let cfg = std::fs::read_to_string(format!("{ROOT}/configs/fit/gm1.toml")).unwrap();
    let no_free = replace_line(&cfg, "free", "free = []");
    std::fs::write(dir.join("c.toml"), no_free).unwrap();
    let data = format!("{ROOT}/fixtures/gm1");
    refused_saying(
        &dir,
        &[
            "fit-gm1", "--data", &data, "--config", "c.toml", "--out", "fit",
        ],
        &["c.toml", "`free`"],
    );
    // A fit that does not converge writes nothing, unless asked, and then marked.
    std::fs::write(
        dir.join("short.toml"),
        replace_line(&cfg, "max_iterations", "max_iterations = 1"),
    )
    .unwrap();
    let fit = [
        "fit-gm1",
        "--data",
        &data,
        "--config",
        "short.toml",
        "--out",
        "fit",
    ];
    refused_saying(
        &dir,
        &fit,
        &["not usable", "did not converge", "nothing was written"],
    );
    assert!(!dir.join("fit").exists());
    let mut accept = fit.to_vec();
    accept.push("--accept-problems");
    let out = xtask(&dir, &accept);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let gm1 = std::fs::read_to_string(dir.join("fit/gm1.toml")).unwrap();
    assert!(gm1.starts_with("# WARNING: NOT USABLE AS IS"), "{gm1}");
    std::fs::remove_dir_all(dir.join("fit")).unwrap();
    // Garbage data: a tension of 1e300, a train after the trace ends.
    for (what, edit) in [("tension", 0), ("train", 1)] {
        let d = dir.join(format!("data-{what}"));
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(&data).unwrap().flatten() {
            std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
        }
        if edit == 0 {
            let f = d.join("L10.5_F5.csv");
            let t = std::fs::read_to_string(&f).unwrap();
            let mut lines: Vec<String> = t.lines().map(str::to_owned).collect();
            let k = lines.iter().position(|l| l.starts_with("0.")).unwrap();
            let time = lines[k].split(',').next().unwrap().to_owned();
            lines[k] = format!("{time},1e300");
            std::fs::write(&f, lines.join("\n")).unwrap();
        } else {
            let m = d.join("manifest.toml");
            let t = std::fs::read_to_string(&m).unwrap();
            std::fs::write(
                &m,
                t.replacen(
                    "train_start = 1.0\ntrain_stop = 4.0",
                    "train_start = 100.0\ntrain_stop = 104.0",
                    1,
                ),
            )
            .unwrap();
        }
        refused_saying(
            &dir,
            &["fit-gm1", "--data", d.to_str().unwrap(), "--out", "fit"],
            &["manifest.toml", what],
        );
        assert!(!dir.join("fit").exists());
    }
}

#[test]
fn sensitivity_and_scaling_refuse_values_that_make_no_sense() {
    let dir = scratch();
    let sweep = format!("{ROOT}/configs/sweeps/sensitivity.toml");
    for step in ["0", "1", "nan", "-0.1"] {
        let step_arg = format!("--step={step}");
        let err = refused(&xtask(
            &dir,
            &["sensitivity", &sweep, &step_arg, "--out", "sens"],
        ));
        assert!(err.contains("--step") && err.contains("(0, 0.5]"), "{err}");
        assert!(!dir.join("sens/sensitivity.txt").exists());
    }
    let gm1 = std::fs::read_to_string(format!("{ROOT}/configs/model/gm1.toml")).unwrap();
    let neg = replace_line(&gm1, "f_max", "f_max = -200.0");
    std::fs::write(dir.join("gm1.toml"), neg).unwrap();
    refused_saying(
        &dir,
        &[
            "scale-muscles",
            "--gm1",
            "gm1.toml",
            "--table",
            &format!("{ROOT}/configs/model/scaling.toml"),
            "--geometry",
            &format!("{ROOT}/configs/model/geometry.toml"),
            "--out",
            "muscles.toml",
        ],
        &["gm1.toml", "f_max"],
    );
    assert!(!dir.join("muscles.toml").exists());
}

#[test]
fn messages_say_each_thing_once_and_name_what_to_fix() {
    let dir = scratch();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s\"\npattern = \"proctolin\"\nduration = -1.0\ndesign = \"lhs\"\nsamples = 2\n\
         [[parameter]]\npath = \"muscles.gm1.v0\"\nrange = [5.0, 10.0]\n",
    )
    .unwrap();
    let err = refused(&xtask(&dir, &["sweep", "s.toml"]));
    assert_eq!(err.matches("must be finite").count(), 1, "{err}");
    // An error with a source (a muscle value in a model file) was printed
    // as "file: rule: rule".
    for f in ["default.toml", "geometry.toml"] {
        std::fs::copy(format!("{ROOT}/configs/model/{f}"), dir.join(f)).unwrap();
    }
    let muscles = std::fs::read_to_string(format!("{ROOT}/configs/model/muscles.toml")).unwrap();
    std::fs::write(
        dir.join("muscles.toml"),
        muscles.replacen("f_max = 199.99586875977516", "f_max = -1.0", 1),
    )
    .unwrap();
    let err = refused_saying(
        &dir,
        &["simulate", "--model", "default.toml", "--duration", "3"],
        &["muscles.toml", "f_max"],
    );
    assert_eq!(err.matches("must be finite and > 0").count(), 1, "{err}");
    refused_saying(
        &dir,
        &["sweep", "s.toml", "--shard", "a/b"],
        &["--shard takes I/N", "`a/b`"],
    );
    refused_saying(
        &dir,
        &["geometry", "--theta", "1,2,3", "--out", "g.svg"],
        &["10 values", "3 given"],
    );
    let out = xtask(
        &dir,
        &[
            "geometry",
            "--theta",
            "0,0,0,0,0,0,0,0,0,0",
            "--out",
            "g.svg",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    // A folder that cannot be written is named (as root, permissions do not bind).
    let ro = dir.join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    std::fs::write(ro.join("file"), "x").unwrap();
    refused_saying(
        &dir,
        &["simulate", "--duration", "3", "--out", "ro/file"],
        &["ro/file"],
    );
}

/// A full disk: a 1 MB tmpfs (root only; skipped with a message otherwise).
#[test]
fn a_full_disk_keeps_the_previous_result_and_leaves_nothing_half_written() {
    let dir = scratch();
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "size=1m",
            "tmpfs",
            mnt.to_str().unwrap(),
        ])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("SKIPPED a_full_disk...: cannot mount a small tmpfs here (needs root)");
        return;
    }
    let run = |duration: &str| {
        xtask(
            &dir,
            &[
                "simulate",
                "--pattern",
                "proctolin",
                "--duration",
                duration,
                "--no-lag-check",
                "--out",
                mnt.to_str().unwrap(),
            ],
        )
    };
    let ok = run("5");
    let small = snapshot(&mnt.join("proctolin"));
    let full = run("100");
    let after = snapshot(&mnt.join("proctolin"));
    let left = temp_leftovers(&mnt);
    Command::new("umount").arg(&mnt).status().ok();
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let err = refused(&full);
    assert!(
        err.contains("cannot write") || err.contains("No space"),
        "{err}"
    );
    assert_eq!(after, small, "the previous result changed");
    assert!(left.is_empty(), "{left:?}");
}
