//! The commands as a user runs them: exit codes, files written, messages.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{ROOT, scratch, text, xtask};

use std::path::{Path, PathBuf};
use std::process::Command;

#[test]
fn simulate_with_no_arguments_writes_both_presets_the_comparison_and_the_summary() {
    let dir = scratch();
    let out = xtask(&dir, &["simulate", "--duration", "20", "--no-lag-check"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    // Stable along both runs: no stability warning, nor any other.
    assert!(
        !text(&out.stderr).contains("warning"),
        "{}",
        text(&out.stderr)
    );
    assert!(
        stdout.contains("fwd closed mm")
            && stdout.contains("spontaneous")
            && stdout.contains("proctolin"),
        "{stdout}"
    );
    // The summary's header is one line, each unit in its column's name.
    let header = stdout.lines().find(|l| l.starts_with("input ")).unwrap();
    let next = stdout
        .lines()
        .skip_while(|l| !l.starts_with("input "))
        .nth(1)
        .unwrap();
    assert!(
        header.contains("excursion mm") && header.contains("phase (cycles)"),
        "{header}"
    );
    assert!(next.starts_with("spontaneous"), "{next}");
    assert!(dir.join("out/compare-spontaneous-proctolin.svg").is_file());
    // Runs of different periods are also compared by phase: each run's
    // steady cycles against the cycle's phase, in two panels.
    let svg = std::fs::read_to_string(dir.join("out/compare-spontaneous-proctolin.svg")).unwrap();
    assert_eq!(
        svg.matches("class=\"phase-range\"").count(),
        4,
        "two runs, two panels"
    );
    assert!(svg.contains("phase of the cycle"));
    assert!(dir.join("out/compare-spontaneous-proctolin.html").is_file());
    for run in ["spontaneous", "proctolin"] {
        for f in [
            "trajectory.csv",
            "run.json",
            "figure5.svg",
            "cusp-paths.svg",
            "spikes.csv",
            "view.html",
        ] {
            assert!(dir.join("out").join(run).join(f).is_file(), "{run}/{f}");
        }
        let json = std::fs::read_to_string(dir.join("out").join(run).join("run.json")).unwrap();
        // The shipped default: the Rosenbrock solver (docs/model.md).
        assert!(
            json.contains("\"complete\": true") && json.contains("\"integrator\": \"rosenbrock\""),
            "{json}"
        );
        let csv =
            std::fs::read_to_string(dir.join("out").join(run).join("trajectory.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 2001);
        assert!(csv.starts_with("t,y0,z0,theta1"));
    }
    // Nothing temporary left behind (the lock files stay, by design).
    let leftovers: Vec<_> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && !n.ends_with(".lock"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn spike_input_runs_and_bad_spikes_name_the_row() {
    let dir = scratch();
    let mut csv = String::from("neuron,cell,time_s\n");
    for k in 0..60 {
        csv.push_str(&format!(
            "GM,1,{}\nLG,1,{}\n",
            0.5 + k as f64 * 0.05,
            0.5 + k as f64 * 0.05
        ));
    }
    std::fs::write(dir.join("good.csv"), &csv).unwrap();
    let out = xtask(
        &dir,
        &["simulate", "--spikes", "good.csv", "--no-lag-check"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(dir.join("out/good/figure5.svg").is_file());
    std::fs::write(dir.join("bad.csv"), "neuron,time_s\nGM,0.5\nGM,0.4\n").unwrap();
    let out = xtask(&dir, &["simulate", "--spikes", "bad.csv"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("bad.csv:3") && err.contains("sorted"), "{err}");
    assert!(!dir.join("out/bad").exists());
}

/// The wire electrode: `--stimulate` alone runs from rest and records the
/// stimulation; with a pattern it adds to it and names the folder; a bad
/// stimulus is refused by name before anything is written; `actions`
/// writes its table and figure, and will not replace a folder it did not write.
#[test]
fn stimulation_runs_alone_or_with_a_pattern_and_actions_writes_its_folder() {
    let dir = scratch();
    let out = xtask(
        &dir,
        &["simulate", "--stimulate", "gm6b=20@0-1", "--no-lag-check"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let record: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("out/stimulate-gm6b/run.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(record["duration"], 3.0);
    assert_eq!(record["stimulate"]["gm6b"]["frequency_hz"], 20.0);
    // The electrode's pulses are drawn as a raster row named by the muscle.
    let figure = std::fs::read_to_string(dir.join("out/stimulate-gm6b/figure5.svg")).unwrap();
    assert!(figure.contains(">gm6b</text>"), "no electrode row");
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "spontaneous",
            "--duration",
            "4",
            "--stimulate",
            "gm4=10",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let record =
        std::fs::read_to_string(dir.join("out/spontaneous+stimulate-gm4/run.json")).unwrap();
    assert!(record.contains("\"stop\": 4.0"), "{record}");
    for (arg, needle) in [
        ("gm5=20@0-1", "gm5"),
        ("gm6b=20@2-1", "stimulate.gm6b.stop"),
        ("gm6b=20", "--duration"),
    ] {
        let out = xtask(&dir, &["simulate", "--stimulate", arg, "--out", "bad"]);
        assert!(!out.status.success(), "{arg}");
        let err = text(&out.stderr);
        assert!(
            err.contains("--stimulate") && err.contains(needle),
            "{arg}: {err}"
        );
        assert!(!dir.join("bad").exists(), "{arg}");
    }
    let out = xtask(&dir, &["actions", "--out", "acts"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report = text(&out.stdout);
    assert!(
        report.contains("gm6b") && report.contains("close"),
        "{report}"
    );
    let csv = std::fs::read_to_string(dir.join("acts/actions.csv")).unwrap();
    assert_eq!(csv.lines().count(), 8, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",true,")), "{csv}");
    assert!(dir.join("acts/actions.svg").is_file());
    // Again into the same folder: replaced, as its marker allows.
    assert!(xtask(&dir, &["actions", "--out", "acts"]).status.success());
    std::fs::create_dir_all(dir.join("mine")).unwrap();
    std::fs::write(dir.join("mine/notes.txt"), "keep").unwrap();
    let out = xtask(&dir, &["actions", "--out", "mine"]);
    assert!(!out.status.success());
    assert_eq!(
        std::fs::read_to_string(dir.join("mine/notes.txt")).unwrap(),
        "keep"
    );
}

#[test]
fn bad_pattern_names_file_and_key_and_writes_nothing() {
    let dir = scratch();
    let pattern =
        std::fs::read_to_string(format!("{ROOT}/configs/patterns/proctolin.toml")).unwrap();
    std::fs::write(
        dir.join("p.toml"),
        pattern.replace("[jitter]", "[jitter]\nwobble = 3"),
    )
    .unwrap();
    let out = xtask(&dir, &["simulate", "--pattern", "p.toml"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("p.toml") && err.contains("wobble"), "{err}");
    assert!(!dir.join("out").join("proctolin").exists());
}

#[test]
fn a_diverging_run_keeps_its_output_marked_incomplete() {
    let dir = scratch();
    for f in ["geometry.toml", "muscles.toml"] {
        std::fs::copy(format!("{ROOT}/configs/model/{f}"), dir.join(f)).unwrap();
    }
    let model = std::fs::read_to_string(format!("{ROOT}/configs/model/default.toml")).unwrap();
    std::fs::write(
        dir.join("m.toml"),
        model.replace(
            "cusp_box_min = [-15.0, -25.0, -25.0]",
            "cusp_box_min = [-15.0, 0.0, -25.0]",
        ),
    )
    .unwrap();
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--model",
            "m.toml",
            "--pattern",
            "proctolin",
            "--no-lag-check",
        ],
    );
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("medial cusp") && err.contains("incomplete"),
        "{err}"
    );
    let json = std::fs::read_to_string(dir.join("out/proctolin/run.json")).unwrap();
    assert!(
        json.contains("\"complete\": false") && json.contains("medial cusp"),
        "{json}"
    );
    // The steps actually taken, not 0.
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(v["steps"].as_u64().unwrap() > 0, "{json}");
    let csv = std::fs::read_to_string(dir.join("out/proctolin/trajectory.csv")).unwrap();
    assert!(csv.lines().count() > 2 && csv.ends_with('\n'));
}

#[test]
fn isometric_example_writes_the_tension_csv() {
    let dir = scratch();
    let out = xtask(
        &dir,
        &[
            "isometric",
            &format!("{ROOT}/configs/isometric/gm1_20hz.toml"),
            "--out",
            "iso.csv",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("iso.csv")).unwrap();
    assert!(csv.starts_with("t,n,e,a,l_c,tension\n"));
    assert_eq!(csv.lines().count(), 1002);
}

#[test]
fn fit_gm1_on_a_malformed_manifest_names_file_and_key() {
    let dir = scratch();
    std::fs::create_dir_all(dir.join("data")).unwrap();
    let manifest = std::fs::read_to_string(format!("{ROOT}/fixtures/gm1/manifest.toml")).unwrap();
    std::fs::write(
        dir.join("data/manifest.toml"),
        manifest.replace("tension = \"mN\"", "tension = \"lbf\""),
    )
    .unwrap();
    let out = xtask(
        &dir,
        &[
            "fit-gm1",
            "--data",
            "data",
            "--config",
            &format!("{ROOT}/configs/fit/gm1.toml"),
        ],
    );
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("manifest.toml") && err.contains("units.tension") && err.contains("lbf"),
        "{err}"
    );
    assert!(!dir.join("out/fit-gm1").exists());
}

fn write_sweep(dir: &Path, samples: usize) -> PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"s\"\npattern = \"proctolin\"\nduration = 6.0\ndesign = \"lhs\"\nsamples = {samples}\nseed = 3\n\
             [[parameter]]\npath = \"muscles.gm1.f_max\"\nrange = [150.0, 250.0]\n\
             [[parameter]]\npath = \"model.activation.tau_a\"\nrange = [0.1, 0.4]\n"
        ),
    )
    .unwrap();
    p
}

fn rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn a_killed_sweep_resumes_to_the_rows_of_an_uninterrupted_one() {
    let dir = scratch();
    let sweep = write_sweep(&dir, 48);
    let out = xtask(
        &dir,
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            "full",
            "--threads",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let full = rows(&dir.join("full/s.csv"));
    assert_eq!(full.len(), 49);
    // Start again, kill it part-way with SIGKILL, resume.
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            "part",
            "--threads",
            "1",
        ])
        .current_dir(&dir)
        .spawn()
        .unwrap();
    let file = dir.join("part/s.csv");
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&file)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if n >= 4 || t0.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = rows(&file).len();
    assert!(
        before < 49,
        "the sweep finished before it could be killed ({before} lines)"
    );
    // Without --resume nothing is overwritten.
    let again = xtask(&dir, &["sweep", sweep.to_str().unwrap(), "--out", "part"]);
    assert!(!again.status.success() && text(&again.stderr).contains("--resume"));
    let out = xtask(
        &dir,
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            "part",
            "--resume",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let resumed = rows(&file);
    assert_eq!(
        resumed, full,
        "resumed rows differ from an uninterrupted run's"
    );
}

#[test]
fn shards_merge_to_the_single_machine_result_whatever_the_threads() {
    let dir = scratch();
    let sweep = write_sweep(&dir, 9);
    let out = xtask(
        &dir,
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            "one",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = xtask(
            &dir,
            &[
                "sweep",
                sweep.to_str().unwrap(),
                "--out",
                "sh",
                "--shard",
                &format!("{i}/3"),
                "--threads",
                "2",
            ],
        );
        assert!(out.status.success(), "{}", text(&out.stderr));
        shards.push(format!("sh/s.shard-{i}-of-3.csv"));
    }
    let mut args = vec!["sweep", "merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", "merged.csv", "--sweep", sweep.to_str().unwrap()]);
    let out = xtask(&dir, &args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(rows(&dir.join("merged.csv")), rows(&dir.join("one/s.csv")));
}

#[test]
fn network_runs_open_and_closed_and_bad_networks_name_the_key() {
    let dir = scratch();
    let net = format!("{ROOT}/configs/network/gastric.toml");
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--network",
            &net,
            "--duration",
            "20",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Folders are named after the network file (and the modulator, below).
    assert!(
        dir.join("out/compare-gastric-open-gastric-closed.svg")
            .is_file()
    );
    for run in ["gastric-open", "gastric-closed"] {
        assert!(dir.join("out").join(run).join("figure5.svg").is_file());
        assert!(dir.join("out").join(run).join("trajectory.csv").is_file());
        // The network's rates and potentials, as CSV.
        let csv = std::fs::read_to_string(dir.join("out").join(run).join("network.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(
            header.starts_with("t,rate_") && header.contains("v_LG"),
            "{header}"
        );
        assert!(csv.lines().count() > 100);
    }
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--network",
            &net,
            "--modulator",
            "proctolin",
            "--closed-loop",
            "--duration",
            "5",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(dir.join("out/gastric-proctolin-closed/run.json").is_file());
    assert!(
        dir.join("out/gastric-closed/run.json").is_file(),
        "the earlier run is kept"
    );
    let text_net = std::fs::read_to_string(&net).unwrap();
    std::fs::write(
        dir.join("bad.toml"),
        text_net.replacen("to = \"LG\"", "to = \"XY\"", 1),
    )
    .unwrap();
    let out = xtask(&dir, &["simulate", "--network", "bad.toml"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("synapse[0].to"),
        "{err}"
    );
}
