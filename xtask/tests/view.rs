//! `cargo xtask view` and the view.html that `simulate` writes: the same
//! page from a run folder as from the run itself, the geometry checked
//! against the run's cusps, bad requests refused before anything is written,
//! and (where a Chromium is installed) PNG and GIF pictures.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{scratch, text, xtask};

use std::path::Path;

fn ok(dir: &Path, args: &[&str]) -> std::process::Output {
    let out = xtask(dir, args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    out
}

fn fails(dir: &Path, args: &[&str], says: &[&str]) {
    let out = xtask(dir, args);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    for s in says {
        assert!(err.contains(s), "{args:?}: `{s}` not in: {err}");
    }
}

fn simulate(dir: &Path, extra: &[&str]) {
    let mut args = vec!["simulate", "--duration", "12", "--no-lag-check"];
    args.extend_from_slice(extra);
    ok(dir, &args);
}

#[test]
fn view_of_a_run_folder_is_the_page_simulate_wrote() {
    let dir = scratch();
    simulate(&dir, &[]);
    let run = dir.join("out/proctolin");
    let written = std::fs::read(run.join("view.html")).unwrap();
    std::fs::remove_file(run.join("view.html")).unwrap();
    let out = ok(&dir, &["view", "out/proctolin"]);
    assert!(text(&out.stdout).contains("view.html"));
    // Theta, tensions and activations read back from trajectory.csv (full
    // precision) give the same transforms, so the same bytes.
    assert_eq!(std::fs::read(run.join("view.html")).unwrap(), written);
    // A run written every 1 ms keeps every 10th row (100 frames per second):
    // the folder's own interval, not the model's output step, sets that.
    ok(
        &dir,
        &[
            "simulate",
            "--pattern",
            "proctolin",
            "--duration",
            "3",
            "--output-step",
            "0.001",
            "--no-lag-check",
            "--out",
            "fine",
        ],
    );
    let fine = std::fs::read(dir.join("fine/proctolin/view.html")).unwrap();
    ok(&dir, &["view", "fine/proctolin"]);
    assert_eq!(
        std::fs::read(dir.join("fine/proctolin/view.html")).unwrap(),
        fine
    );
    // Two runs: each page, and one side by side.
    ok(&dir, &["view", "out/spontaneous", "out/proctolin"]);
    let pair = std::fs::read_to_string(dir.join("out/view-spontaneous-proctolin.html")).unwrap();
    assert!(pair.contains("\"name\":\"spontaneous\"") && pair.contains("\"name\":\"proctolin\""));
    // Self-contained: nothing to fetch.
    for page in [
        pair,
        std::fs::read_to_string(dir.join("out/compare-spontaneous-proctolin.html")).unwrap(),
    ] {
        for needle in [
            "http://", "https://", "src=\"", "href=\"", "@import", "fetch(",
        ] {
            assert!(!page.contains(needle), "the page contains {needle}");
        }
    }
}

#[test]
fn view_redraws_a_run_with_its_own_geometry_and_refuses_another() {
    let dir = scratch();
    // A run on a changed geometry: its --set is in run.json, and view applies it.
    simulate(
        &dir,
        &[
            "--pattern",
            "proctolin",
            "--set",
            "geometry.bodies.P3.cusp=[0.0, 1.2, -2.6]",
        ],
    );
    let run = dir
        .join("out")
        .read_dir()
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .find(|p| {
            p.is_dir()
                && p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("proctolin+")
        })
        .expect("the run folder");
    let name = format!("out/{}", run.file_name().unwrap().to_string_lossy());
    ok(&dir, &["view", &name]);
    // Without its override, the shipped geometry does not give its cusps.
    let json = run.join("run.json");
    let record = std::fs::read_to_string(&json).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&record).unwrap();
    v["overrides"] = serde_json::json!([]);
    std::fs::write(&json, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let before = std::fs::read(run.join("view.html")).unwrap();
    fails(
        &dir,
        &["view", &name],
        &["does not reproduce this run's cusps", "--model"],
    );
    assert_eq!(
        std::fs::read(run.join("view.html")).unwrap(),
        before,
        "nothing rewritten"
    );
}

#[test]
fn bad_view_requests_are_refused_before_anything_is_written() {
    let dir = scratch();
    simulate(&dir, &["--pattern", "proctolin"]);
    let page = dir.join("out/proctolin/view.html");
    let before = std::fs::read(&page).unwrap();
    fails(&dir, &["view", "out"], &["not a run folder", "run.json"]);
    fails(&dir, &["view", "nowhere"], &["not a run folder"]);
    fails(
        &dir,
        &["view", "out/proctolin", "--png", "still.jpg"],
        &["must end in .png"],
    );
    fails(
        &dir,
        &["view", "out/proctolin", "--gif", "a.png"],
        &["must end in .gif"],
    );
    fails(
        &dir,
        &["view", "out/proctolin", "--png", "a.png", "--size", "big"],
        &["--size `big`", "WIDTHxHEIGHT"],
    );
    fails(
        &dir,
        &["view", "out/proctolin", "--png", "a.png", "--size", "5x5"],
        &["between 16 and 4096"],
    );
    fails(
        &dir,
        &["view", "out/proctolin", "--png", "a.png", "--at=-1"],
        &["--png", ">= 0"],
    );
    fails(
        &dir,
        &["view", "out/proctolin", "--gif", "a.gif", "--from", "100"],
        &["--from 100 s to --to", "is not within"],
    );
    fails(
        &dir,
        &[
            "view",
            "out/proctolin",
            "--png",
            "a.png",
            "--at",
            "1e6",
            "--browser",
            "/no/such/browser",
        ],
        &["--at 1000000 s is outside", "nothing was written"],
    );
    fails(
        &dir,
        &[
            "view",
            "out/proctolin",
            "--gif",
            "a.gif",
            "--from",
            "0",
            "--to",
            "12",
            "--fps",
            "500",
        ],
        &["--fps 500"],
    );
    fails(
        &dir,
        &[
            "view",
            "out/proctolin",
            "--png",
            "a.png",
            "--browser",
            "/no/such/browser",
        ],
        &["cannot start the browser /no/such/browser"],
    );
    assert_eq!(std::fs::read(&page).unwrap(), before);
    assert!(!dir.join("a.png").exists() && !dir.join("a.gif").exists());
    // A truncated trajectory names the file and what is wrong: against
    // its run.json (the rows it recorded), and, for a record of an older
    // version without that stamp, the line and the rule its last row breaks.
    let csv = dir.join("out/proctolin/trajectory.csv");
    let t = std::fs::read_to_string(&csv).unwrap();
    let cut: Vec<&str> = t.lines().take(50).collect();
    std::fs::write(&csv, format!("{}\n1.0,zz\n", cut.join("\n"))).unwrap();
    fails(
        &dir,
        &["view", "out/proctolin"],
        &["trajectory.csv", "was cut"],
    );
    let json = dir.join("out/proctolin/run.json");
    let record = std::fs::read_to_string(&json).unwrap();
    let old: String = record
        .split("\n  \"trajectory\"")
        .next()
        .unwrap()
        .trim_end_matches(',')
        .to_owned()
        + "\n}\n";
    std::fs::write(&json, old).unwrap();
    fails(
        &dir,
        &["view", "out/proctolin"],
        &[
            "trajectory.csv:51:",
            "expected 50 fields (the header's), found 2",
        ],
    );
    assert_eq!(std::fs::read(&page).unwrap(), before);
}

/// The browser the pictures need, if this machine has one.
fn browser() -> Option<&'static str> {
    [
        "/usr/bin/chromium",
        "/usr/bin/chromium-browser",
        "/usr/bin/google-chrome",
    ]
    .into_iter()
    .find(|p| Path::new(p).exists())
}

#[test]
fn pictures_are_rendered_from_the_page_by_a_headless_browser() {
    let Some(chrome) = browser() else {
        eprintln!(
            "SKIPPED: no Chromium or Chrome (cargo xtask test installs Debian's chromium as root)"
        );
        return;
    };
    let dir = scratch();
    simulate(&dir, &["--pattern", "proctolin"]);
    let page = dir.join("out/proctolin/view.html");
    let before = std::fs::metadata(&page).unwrap().modified().unwrap();
    let out = ok(
        &dir,
        &[
            "view",
            "out/proctolin",
            "--browser",
            chrome,
            "--png",
            "still.png",
            "--at",
            "5",
            "--size",
            "320x240",
            "--gif",
            "anim.gif",
            "--from",
            "4",
            "--to",
            "5",
            "--fps",
            "5",
            "--camera",
            "dorsal",
        ],
    );
    let said = text(&out.stdout);
    assert!(said.contains("6 frames"), "{said}");
    // Times as a reader writes them, and the page left as it was: pictures
    // render from a temporary page unless --pages asks for the pages too.
    assert!(
        said.contains("(t = 5 s)") && said.contains("4 to 5 s at 5 fps"),
        "{said}"
    );
    assert!(!said.contains("view.html"), "{said}");
    assert_eq!(
        std::fs::metadata(&page).unwrap().modified().unwrap(),
        before
    );
    let png = std::fs::read(dir.join("still.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian: exactly --size (the cusp traces
    // are within it, below the scene).
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!((w, h), (320, 240));
    let gif = std::fs::read(dir.join("anim.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    assert_eq!(u16::from_le_bytes([gif[6], gif[7]]), 320);
    // Two runs side by side share the picture: still exactly --size, with
    // labels and without the inset.
    ok(
        &dir,
        &[
            "view",
            "out/proctolin",
            "out/proctolin",
            "--browser",
            chrome,
            "--png",
            "pair.png",
            "--size",
            "321x240",
            "--labels",
            "teeth,ossicles",
            "--no-inset",
        ],
    );
    let png = std::fs::read(dir.join("pair.png")).unwrap();
    let size = |b: &[u8]| {
        (
            u32::from_be_bytes(b[16..20].try_into().unwrap()),
            u32::from_be_bytes(b[20..24].try_into().unwrap()),
        )
    };
    assert_eq!(size(&png), (321, 240));
}

#[test]
fn network_runs_show_their_rates_and_redraw_the_same() {
    let dir = scratch();
    let net = format!("{}/configs/network/gastric.toml", common::ROOT);
    ok(
        &dir,
        &[
            "simulate",
            "--network",
            &net,
            "--duration",
            "8",
            "--no-lag-check",
        ],
    );
    assert!(
        dir.join("out/compare-gastric-open-gastric-closed.html")
            .is_file()
    );
    let page = dir.join("out/gastric-closed/view.html");
    let written = std::fs::read(&page).unwrap();
    let html = text(&written);
    // No spike trains: the network's rates stand in for the raster.
    assert!(
        html.contains("\"spikes\":[]") && html.contains("\"rates\":{\"t\":["),
        "no rates"
    );
    ok(&dir, &["view", "out/gastric-closed"]);
    assert_eq!(std::fs::read(&page).unwrap(), written);
}
