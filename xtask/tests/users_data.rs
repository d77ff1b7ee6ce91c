//! Users' data first (docs/guarantees.md): no command deletes, moves or
//! half-reads what it did not write, whatever folder or file it is pointed
//! at. Each test here failed on the main of 2026-12-17 (45bd0af).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{ROOT, refused_saying, replace_line, scratch, snapshot, start_long_run, text, xtask};

use std::path::Path;

/// A user's folder: recordings with a subfolder.
fn user_folder(dir: &Path) -> std::path::PathBuf {
    let rec = dir.join("recordings");
    std::fs::create_dir_all(rec.join("day2")).unwrap();
    for f in std::fs::read_dir(format!("{ROOT}/fixtures/gm1")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, rec.join(f.file_name().unwrap())).unwrap();
    }
    std::fs::write(rec.join("day2/notes.txt"), "the second day's notes").unwrap();
    rec
}

#[test]
fn fit_gm1_never_deletes_its_recordings_or_a_users_folder() {
    let dir = scratch();
    let rec = user_folder(&dir);
    let before = snapshot(&dir);
    let config = format!("{ROOT}/configs/fit/gm1.toml");
    let data = rec.display().to_string();
    // Its own data as --out: the input inside what it would replace.
    refused_saying(
        &dir,
        &[
            "fit-gm1", "--data", &data, "--config", &config, "--out", &data,
        ],
        &["is an input of this command", "nothing was changed"],
    );
    // Any folder it did not write, with subfolders.
    std::fs::create_dir_all(dir.join("mine/sub")).unwrap();
    std::fs::write(dir.join("mine/sub/a.csv"), "1\n").unwrap();
    let before_mine = snapshot(&dir);
    refused_saying(
        &dir,
        &[
            "fit-gm1", "--data", &data, "--config", &config, "--out", "mine",
        ],
        &["mine is a folder gastric-mill did not write", "sub"],
    );
    assert_eq!(snapshot(&dir), before_mine);
    assert_eq!(
        before.iter().filter(|(p, _)| p.starts_with(&rec)).count(),
        snapshot(&dir)
            .iter()
            .filter(|(p, _)| p.starts_with(&rec))
            .count()
    );
}

#[test]
fn an_isometric_protocol_replaces_only_its_own_folder() {
    let dir = scratch();
    let experiment = format!("{ROOT}/configs/isometric/morris_hooper1997.toml");
    // A user's folder, the experiment's own config folder, a simulate tree.
    std::fs::create_dir_all(dir.join("mine/sub")).unwrap();
    std::fs::write(dir.join("mine/sub/x.txt"), "mine").unwrap();
    let configs = dir.join("configs");
    std::fs::create_dir_all(&configs).unwrap();
    std::fs::copy(&experiment, configs.join("e.toml")).unwrap();
    let out = xtask(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "2",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success());
    let before = snapshot(&dir);
    refused_saying(
        &dir,
        &["isometric", &experiment, "--out", "mine"],
        &["did not write"],
    );
    refused_saying(
        &dir,
        &["isometric", "configs/e.toml", "--out", "configs"],
        &["is an input of this command"],
    );
    refused_saying(
        &dir,
        &["isometric", &experiment, "--out", "out"],
        &["out is a folder gastric-mill did not write"],
    );
    refused_saying(
        &dir,
        &["isometric", &experiment, "--out", "out/proctolin"],
        &["another command's output (run)"],
    );
    assert_eq!(snapshot(&dir), before);
    // Its own folder it replaces, and says so with a marker.
    for _ in 0..2 {
        let out = xtask(&dir, &["isometric", &experiment, "--out", "protocol"]);
        assert!(out.status.success(), "{}", common::text(&out.stderr));
    }
    assert!(dir.join("protocol/.gastric-mill-output").exists());
    assert!(dir.join("protocol/peaks.csv").exists());
}

/// A 2 s proctolin run into `dir/out`: its trajectory.csv.
fn a_short_run(dir: &Path) -> Vec<u8> {
    let out = xtask(
        dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "2",
            "--no-lag-check",
        ],
    );
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    std::fs::read(dir.join("out/proctolin/trajectory.csv")).unwrap()
}

#[test]
fn a_running_simulate_keeps_its_output_while_a_protocol_is_pointed_at_it() {
    let dir = scratch();
    let experiment = format!("{ROOT}/configs/isometric/morris_hooper1997.toml");
    let previous = a_short_run(&dir);
    let mut child = start_long_run(&dir, "300");
    refused_saying(
        &dir,
        &["isometric", &experiment, "--out", "out"],
        &["did not write"],
    );
    assert_eq!(
        std::fs::read(dir.join("out/proctolin/trajectory.csv")).unwrap(),
        previous
    );
    assert!(
        child.wait().unwrap().success(),
        "the running simulate failed"
    );
    assert!(dir.join("out/proctolin/run.json").exists());
}

#[test]
fn a_users_file_where_a_run_folder_goes_is_neither_moved_nor_deleted() {
    let dir = scratch();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/spontaneous"), "my notes").unwrap();
    for _ in 0..2 {
        let err = refused_saying(
            &dir,
            &["simulate", "--no-lag-check"],
            &["out/spontaneous is a file"],
        );
        assert!(!err.contains("left unfinished"), "{err}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("out/spontaneous")).unwrap(),
        "my notes"
    );
    // Nothing was run for the other input either: refused before any work.
    assert!(!dir.join("out/proctolin").exists());
    let names: Vec<String> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains(".old-") && !n.contains(".tmp-")),
        "{names:?}"
    );
}

#[test]
fn reads_are_bounded_and_only_of_regular_files() {
    let dir = scratch();
    let fifo = dir.join("fifo");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; 17_000_000]).unwrap();
    let fifo = fifo.display().to_string();
    for args in [
        vec!["simulate", "--model", "/dev/zero"],
        vec!["simulate", "--pattern", "/dev/zero"],
        vec!["simulate", "--spikes", "/dev/zero"],
        vec!["isometric", "/dev/zero"],
        vec!["sweep", "status", "/dev/zero"],
    ] {
        refused_saying(&dir, &args, &["/dev/zero: is a device"]);
    }
    for args in [
        vec!["simulate", "--pattern", &fifo],
        vec!["simulate", "--spikes", &fifo],
        vec!["isometric", &fifo],
    ] {
        refused_saying(&dir, &args, &["is a FIFO"]);
    }
    refused_saying(
        &dir,
        &["simulate", "--model", "big.toml"],
        &["larger than 16.0 MB"],
    );
    refused_saying(&dir, &["simulate", "--pattern", "."], &["is a folder"]);
}

#[test]
fn a_set_value_is_one_toml_value_and_never_a_swept_one() {
    let dir = scratch();
    refused_saying(
        &dir,
        &["simulate", "--set", "muscles.gm1.v0=5\n[gm1]\nf_max = 1e9"],
        &["one TOML value on one line"],
    );
    std::fs::write(dir.join("s.toml"), SMALL_SWEEP).unwrap();
    refused_saying(
        &dir,
        &["sweep", "s.toml", "--set", "muscles.gm1.v0=3"],
        &["muscles.gm1.v0 is swept", "would be ignored"],
    );
    assert!(!dir.join("out").exists(), "a refused command wrote");
}

/// A two-run grid of 5 s runs.
const SMALL_SWEEP: &str = "name = \"small\"\npattern = \"proctolin\"\nduration = 5.0\n\
    design = \"grid\"\n[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [4.0, 5.0]\n";

#[test]
fn ranges_are_checked_at_their_bounds_before_the_first_run() {
    let dir = scratch();
    for (range, says) in [
        // Linear: a log-scaled factor (the default) refuses bounds <= 0 itself.
        (
            "factor = [-2.0, -1.0]\nscale = \"linear\"",
            "lowest value of this range",
        ),
        (
            "factor = [0.0, 2.0]\nscale = \"linear\"",
            "lowest value of this range",
        ),
        ("values = [5.0, -1.0]", "lowest value of this range"),
    ] {
        let text = SMALL_SWEEP.replace("values = [4.0, 5.0]", range);
        let text = text.replace(
            "design = \"grid\"",
            "design = \"lhs\"\nsamples = 4\nseed = 1",
        );
        let text = if range.starts_with("values") {
            SMALL_SWEEP.replace("values = [4.0, 5.0]", range)
        } else {
            text
        };
        std::fs::write(dir.join("s.toml"), text).unwrap();
        refused_saying(
            &dir,
            &["sweep", "s.toml"],
            &[says, "v0", "narrow the range"],
        );
        assert!(!dir.join("out").exists(), "{range}: a refused sweep wrote");
    }
    let text = SMALL_SWEEP
        .replace("values = [4.0, 5.0]", "factor = [0.0, 2.0]")
        .replace(
            "design = \"grid\"",
            "design = \"lhs\"\nsamples = 4\nseed = 1",
        );
    std::fs::write(dir.join("s.toml"), text).unwrap();
    refused_saying(
        &dir,
        &["sweep", "s.toml"],
        &[
            "parameter[0].factor",
            "log-scaled range needs both bounds > 0",
        ],
    );
    assert!(!dir.join("out").exists());
}

#[test]
fn resume_drops_a_row_whose_complete_and_metrics_disagree() {
    let dir = scratch();
    // Runs long enough to have steady cycles, so metrics.
    std::fs::write(
        dir.join("s.toml"),
        SMALL_SWEEP.replace("duration = 5.0", "duration = 20.0"),
    )
    .unwrap();
    let out = xtask(&dir, &["sweep", "s.toml"]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    let file = dir.join("out/sweeps/small.csv");
    let whole = std::fs::read_to_string(&file).unwrap();
    // Row 1 says it did not complete but keeps every metric.
    let edited: String = whole
        .lines()
        .map(|l| {
            if l.starts_with("1,") {
                l.replacen(",true,", ",false,", 1)
            } else {
                l.to_owned()
            }
        })
        .map(|l| l + "\n")
        .collect();
    assert_ne!(edited, whole);
    assert!(edited.lines().nth(2).unwrap().contains(",false,"));
    assert!(
        !edited.lines().nth(2).unwrap().contains(",,,,"),
        "no metrics to disagree: {edited}"
    );
    std::fs::write(&file, &edited).unwrap();
    let out = xtask(&dir, &["sweep", "s.toml", "--resume"]);
    let err = common::text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("complete = false but carries metrics"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), whole);
}

#[test]
fn view_and_compare_refuse_a_trajectory_that_is_not_the_one_recorded() {
    let dir = scratch();
    let out = xtask(&dir, &["simulate", "--duration", "4", "--no-lag-check"]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    let csv = dir.join("out/proctolin/trajectory.csv");
    let whole = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    // Cut at a row boundary; two rows swapped; one digit edited.
    let cut: String = lines[..lines.len() / 2]
        .iter()
        .map(|l| format!("{l}\n"))
        .collect();
    let mut swapped = lines.clone();
    swapped.swap(10, 11);
    let swapped: String = swapped.iter().map(|l| format!("{l}\n")).collect();
    let edited = whole.replacen(lines[20], &lines[20].replacen(',', ",9", 1), 1);
    for (text, says) in [
        (cut, "was cut"),
        (swapped, "out of order"),
        (edited, "was edited after the run"),
    ] {
        std::fs::write(&csv, &text).unwrap();
        refused_saying(&dir, &["view", "out/proctolin"], &["trajectory.csv", says]);
        refused_saying(
            &dir,
            &["compare", "out/spontaneous", "out/proctolin"],
            &[says],
        );
    }
    std::fs::write(&csv, &whole).unwrap();
    let out = xtask(&dir, &["compare", "out/spontaneous", "out/proctolin"]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
}

#[test]
fn an_isometric_rig_is_physical_and_its_settings_are_never_changed_silently() {
    let dir = scratch();
    let experiment = format!("{ROOT}/configs/isometric/gm1_20hz.toml");
    for (set, says) in [
        ("experiment.stimulus.frequency_hz=1e7", "--max-stimulus-hz"),
        ("experiment.muscle.f_max=1e12", "--max-force"),
        ("experiment.dt=0.5", "must not exceed output_step"),
    ] {
        refused_saying(
            &dir,
            &["isometric", &experiment, "--set", set, "--out", "a.csv"],
            &[says],
        );
    }
    let protocol = format!("{ROOT}/configs/isometric/morris_hooper1997.toml");
    refused_saying(
        &dir,
        &[
            "isometric",
            &protocol,
            "--set",
            "experiment.protocol.frequencies_hz=[20.0, 1e7]",
            "--out",
            "p",
        ],
        &["--max-stimulus-hz"],
    );
    assert!(
        std::fs::read_dir(&*dir).unwrap().next().is_none(),
        "a refused rig wrote"
    );
    // The limit is the user's to raise.
    let out = xtask(
        &dir,
        &[
            "isometric",
            &experiment,
            "--set",
            "experiment.stimulus.frequency_hz=1500",
            "--max-stimulus-hz",
            "2000",
            "--out",
            "a.csv",
        ],
    );
    assert!(out.status.success(), "{}", common::text(&out.stderr));
}

#[test]
fn ctrl_c_stops_simulate_and_leaves_no_temporary_folder() {
    let dir = scratch();
    let previous = a_short_run(&dir);
    let child = start_long_run(&dir, "5000");
    // Its temporary folder exists while it runs.
    let t0 = std::time::Instant::now();
    while !std::fs::read_dir(dir.join("out"))
        .unwrap()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().contains(".tmp-"))
    {
        assert!(t0.elapsed().as_secs() < 60, "no temporary folder appeared");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let pid = child.id().to_string();
    assert!(
        std::process::Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success(), "an interrupted run reported success");
    let names: Vec<String> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains(".tmp-") && !n.contains(".old-")),
        "{names:?}"
    );
    assert_eq!(
        std::fs::read(dir.join("out/proctolin/trajectory.csv")).unwrap(),
        previous
    );
}

#[test]
fn a_second_fit_into_the_same_folder_is_refused_at_once() {
    let dir = scratch();
    let config = format!("{ROOT}/configs/fit/gm1.toml");
    let data = format!("{ROOT}/fixtures/gm1");
    let mut first = std::process::Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([
            "fit-gm1", "--data", &data, "--config", &config, "--out", "fit",
        ])
        .current_dir(&*dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = dir.join(".gastric-mill.lock");
    let t0 = std::time::Instant::now();
    while !std::fs::read_to_string(&lock)
        .unwrap_or_default()
        .contains(&format!("pid {}", first.id()))
    {
        assert!(
            t0.elapsed().as_secs() < 60,
            "the first fit never took the lock"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    refused_saying(
        &dir,
        &[
            "fit-gm1", "--data", &data, "--config", &config, "--out", "fit",
        ],
        &[
            "is being written by another gastric-mill command",
            "fit-gm1",
        ],
    );
    assert!(first.wait().unwrap().success());
    assert!(dir.join("fit/fit.json").exists());
}

#[test]
fn a_sweep_whose_trajectories_do_not_fit_on_the_disk_fails() {
    let dir = scratch();
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "size=1m",
            "tmpfs",
            mnt.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!(
            "SKIPPED a_sweep_whose_trajectories...: cannot mount a small tmpfs here (needs root)"
        );
        return;
    }
    // Two runs of 20 s: about 1.5 MB of trajectories, on a 1 MB disk.
    std::fs::write(
        dir.join("s.toml"),
        SMALL_SWEEP.replace("duration = 5.0", "duration = 20.0"),
    )
    .unwrap();
    let out = xtask(
        &dir,
        &[
            "sweep",
            "s.toml",
            "--trajectories",
            "--out",
            mnt.to_str().unwrap(),
        ],
    );
    std::process::Command::new("umount").arg(&mnt).status().ok();
    let err = common::text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("trajectories could not be written"), "{err}");
}

#[test]
fn a_results_file_with_a_damaged_tail_keeps_its_good_rows_on_resume() {
    let dir = scratch();
    std::fs::write(dir.join("s.toml"), SMALL_SWEEP).unwrap();
    let out = xtask(&dir, &["sweep", "s.toml"]);
    assert!(out.status.success(), "{}", common::text(&out.stderr));
    let file = dir.join("out/sweeps/small.csv");
    let whole = std::fs::read(&file).unwrap();
    // The last row's second half overwritten with bytes that are not UTF-8.
    let mut damaged = whole.clone();
    let n = damaged.len();
    for b in &mut damaged[n - 20..n - 1] {
        *b = 0xff;
    }
    std::fs::write(&file, &damaged).unwrap();
    let out = xtask(&dir, &["sweep", "s.toml", "--resume"]);
    let err = common::text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("1 valid rows kept; 1 invalid rows dropped") && err.contains("line 3"),
        "{err}"
    );
    assert_eq!(std::fs::read(&file).unwrap(), whole);
}

/// `infer`: a bad file writes nothing; a spent budget keeps its checkpoint,
/// and the same command with a larger budget resumes from it; a user's
/// folder at `--out` is never replaced.
#[test]
fn an_inference_resumes_from_its_checkpoint_and_refuses_a_users_folder() {
    let dir = scratch();
    let spec = std::fs::read_to_string(format!("{ROOT}/configs/inverse/proctolin.toml")).unwrap();
    let spec = replace_line(
        &spec,
        "file = ",
        &format!("file = \"{ROOT}/fixtures/inverse/proctolin-target.csv\""),
    );
    let spec = replace_line(&spec, "duration = ", "duration = 4.0");
    let spec = replace_line(&spec, "particles = ", "particles = 10");
    let small = replace_line(&spec, "max_simulations = ", "max_simulations = 60");
    std::fs::write(dir.join("i.toml"), &small).unwrap();
    // The target runs to 20 s: refused by name, nothing written.
    refused_saying(
        &dir,
        &["infer", "i.toml", "--out", "inf"],
        &["lies outside the runs' 0 to 4 s"],
    );
    assert!(!dir.join("inf").exists() && !dir.join(".inf.checkpoint.json").exists());
    // A target of the first 4 s.
    let target =
        std::fs::read_to_string(format!("{ROOT}/fixtures/inverse/proctolin-target.csv")).unwrap();
    let short: String = target
        .lines()
        .filter(|l| {
            l.starts_with('#')
                || l.starts_with("t,")
                || l.split(',').next().unwrap().parse::<f64>().unwrap() <= 4.0
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("short.csv"), short).unwrap();
    let small = replace_line(&small, "file = ", "file = \"short.csv\"");
    std::fs::write(dir.join("i.toml"), &small).unwrap();
    refused_saying(
        &dir,
        &["infer", "i.toml", "--out", "inf"],
        &["budget of 60 simulations is spent", "resume"],
    );
    assert!(!dir.join("inf").exists());
    assert!(dir.join(".inf.checkpoint.json").is_file());
    let larger = replace_line(&small, "max_simulations = ", "max_simulations = 100000");
    std::fs::write(dir.join("i.toml"), &larger).unwrap();
    let out = xtask(&dir, &["infer", "i.toml", "--out", "inf"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("resuming from"),
        "{}",
        text(&out.stderr)
    );
    let posterior = std::fs::read_to_string(dir.join("inf/posterior.csv")).unwrap();
    assert!(posterior.starts_with("pattern.period,"), "{posterior}");
    assert_eq!(posterior.lines().count(), 11);
    assert!(
        std::fs::read_to_string(dir.join("inf/report.txt"))
            .unwrap()
            .contains("| pattern.period |")
    );
    assert!(!dir.join(".inf.checkpoint.json").exists());
    // The figures: a histogram per unknown, the base values marked; one
    // band per target column.
    let pairs = std::fs::read_to_string(dir.join("inf/posterior-pairs.svg")).unwrap();
    assert_eq!(pairs.matches("<title>pattern.period</title>").count(), 1);
    assert_eq!(
        pairs.matches("class=\"base\"").count(),
        6 * 7 / 2,
        "one per panel"
    );
    let predicted = std::fs::read_to_string(dir.join("inf/predictive.svg")).unwrap();
    assert_eq!(
        predicted.matches("class=\"band\"").count(),
        4,
        "{predicted}"
    );
    assert!(predicted.contains("of 10 draws"));
    assert!(
        dir.join("inf/raster.svg").is_file(),
        "the pattern's unknowns drawn"
    );
    // A folder of the user's where the output goes is refused.
    let mine = dir.join("mine");
    user_folder(&mine);
    let before = snapshot(&mine);
    refused_saying(&dir, &["infer", "i.toml", "--out", "mine"], &["mine"]);
    assert_eq!(snapshot(&mine), before);
}
