//! Inputs generated around the valid ones, for every kind of input a
//! command reads: burst patterns, spike files, `--set` and `--stimulate`
//! values, sweep files,
//! robustness configs, isometric experiments and protocols, modulator files
//! and fit manifests. Every outcome must be a success or a named error (no
//! panic), with nothing outside `out/` touched, the earlier content of
//! `out/` intact, no temporary left behind and no NaN written.
//!
//! The default test run uses a fixed seed (the same cases every time, so CI
//! is deterministic); `cargo xtask fuzz [--seed N] [--cases N]` runs the
//! ignored random-seed variant and prints its seed.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::{ROOT, scratch, snapshot, text, xtask};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One generated command: the files it finds in its folder, and its arguments.
#[derive(Debug, Clone)]
struct Case {
    kind: &'static str,
    files: Vec<(String, String)>,
    args: Vec<String>,
}

fn shipped(path: &str) -> String {
    std::fs::read_to_string(format!("{ROOT}/{path}")).unwrap()
}

/// Values that break rules, and some that do not.
fn values() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_owned()),
        Just("-1.0".to_owned()),
        Just("nan".to_owned()),
        Just("inf".to_owned()),
        Just("1e300".to_owned()),
        Just("1e-300".to_owned()),
        Just("\"\"".to_owned()),
        Just("\"..\"".to_owned()),
        Just("\"/tmp\"".to_owned()),
        Just("[1, 2]".to_owned()),
        Just("[]".to_owned()),
        Just("true".to_owned()),
        Just("\"x\"\n[extra]\ny = 1".to_owned()),
        (0.0f64..2000.0).prop_map(|v| format!("{v}")),
        (0.5f64..2.0).prop_map(|v| format!("{v}")),
        (0u64..2_000_000_000).prop_map(|v| v.to_string()),
    ]
}

/// A mutation of the TOML text `base`: a key's value replaced, a key
/// renamed, a line dropped, bytes inserted, or (one time in three) nothing,
/// so that valid inputs run too.
fn mutated(base: String) -> impl Strategy<Value = String> {
    let lines: Vec<String> = base.lines().map(str::to_owned).collect();
    let n = lines.len();
    let junk = prop_oneof![
        Just("\u{feff}".to_owned()),
        Just("\0".to_owned()),
        Just("[[".to_owned()),
        Just("é".to_owned()),
        Just("\r\n".to_owned()),
        Just("\u{7f}\u{1b}".to_owned()),
    ];
    (0..n, 0..6u8, values(), junk).prop_map(move |(k, how, value, junk)| {
        let mut l = lines.clone();
        match how {
            0 => {
                if let Some((key, _)) = l[k].split_once('=') {
                    l[k] = format!("{key}= {value}");
                }
            }
            1 => l[k] = l[k].replacen('=', "x =", 1),
            2 => {
                l.remove(k);
            }
            3 => l[k].insert_str(0, &junk),
            _ => {}
        }
        l.join("\n")
    })
}

/// A spike CSV: rows of neuron, optional cell and time, sometimes broken.
fn spike_text() -> impl Strategy<Value = String> {
    let neuron = prop_oneof![
        Just("GM"),
        Just("LG"),
        Just("DG"),
        Just("gm"),
        Just(""),
        Just("XX"),
    ];
    let time = prop_oneof![
        (0.0f64..20.0).prop_map(|t| format!("{t}")),
        Just("nan".to_owned()),
        Just("-1".to_owned()),
        Just("1e9".to_owned()),
        Just("x".to_owned()),
    ];
    let header = prop_oneof![
        Just("neuron,time_s"),
        Just("neuron,cell,time_s"),
        Just("\u{feff}neuron,time_s"),
        Just("time_s,neuron"),
        Just("neuron;time_s"),
    ];
    (header, proptest::collection::vec((neuron, time), 0..40)).prop_map(|(h, mut rows)| {
        let mut out = format!("{h}\n");
        rows.sort_by(|a, b| {
            a.1.parse::<f64>()
                .unwrap_or(0.0)
                .total_cmp(&b.1.parse::<f64>().unwrap_or(0.0))
        });
        for (n, t) in rows {
            if h.starts_with("time_s") {
                out.push_str(&format!("{t},{n}\n"));
            } else if h.contains("cell") {
                out.push_str(&format!("{n},1,{t}\n"));
            } else {
                out.push_str(&format!("{n},{t}\n"));
            }
        }
        out
    })
}

/// Extra arguments of `simulate`, valid and not.
fn simulate_args() -> impl Strategy<Value = Vec<String>> {
    let one = prop_oneof![
        (0.0f64..30.0).prop_map(|v| vec!["--duration".to_owned(), format!("{v}")]),
        Just(vec!["--duration".to_owned(), "nan".to_owned()]),
        Just(vec!["--duration".to_owned(), "1e12".to_owned()]),
        (1e-8f64..0.1).prop_map(|v| vec!["--output-step".to_owned(), format!("{v}")]),
        (1e-7f64..0.05).prop_map(|v| vec!["--dt".to_owned(), format!("{v}")]),
        Just(vec!["--integrator".to_owned(), "rosenbrock".to_owned()]),
        Just(vec!["--integrator".to_owned(), "bogus".to_owned()]),
        Just(vec!["--compare".to_owned(), "spontaneous".to_owned()]),
        Just(vec!["--rtol".to_owned(), "0".to_owned()]),
        Just(vec!["--max-output".to_owned(), "10".to_owned()]),
    ];
    proptest::collection::vec(one, 0..3).prop_map(|v| v.concat())
}

fn simulate_case() -> impl Strategy<Value = Case> {
    let pattern = (
        mutated(shipped("configs/patterns/proctolin.toml")),
        simulate_args(),
    )
        .prop_map(|(t, extra)| Case {
            kind: "pattern",
            files: vec![("p.toml".into(), t)],
            args: [
                vec!["simulate".into(), "--pattern".into(), "p.toml".into()],
                extra,
            ]
            .concat(),
        });
    let spikes = (spike_text(), simulate_args()).prop_map(|(t, extra)| Case {
        kind: "spike file",
        files: vec![("rec.csv".into(), t)],
        args: [
            vec!["simulate".into(), "--spikes".into(), "rec.csv".into()],
            extra,
        ]
        .concat(),
    });
    prop_oneof![pattern, spikes]
}

/// `--set PATH=VALUE` with paths that exist, do not, or are malformed.
fn set_case() -> impl Strategy<Value = Case> {
    let path = prop_oneof![
        Just("muscles.gm1.v0"),
        Just("muscles.gm1.f_max"),
        Just("model.drive.f_ref_hz"),
        Just("geometry.suspension.translation"),
        Just("pattern.period"),
        Just("pattern.name"),
        Just("pattern.neurons.LG.duty"),
        Just("muscles.gm99.v0"),
        Just("muscles..v0"),
        Just("nowhere.x"),
    ];
    (path, values()).prop_map(|(p, v)| Case {
        kind: "--set",
        files: vec![],
        args: vec![
            "simulate".into(),
            "--pattern".into(),
            "proctolin".into(),
            "--duration".into(),
            "12".into(),
            "--set".into(),
            format!("{p}={v}"),
        ],
    })
}

/// `--stimulate MUSCLE=FREQ[@START-STOP]`, alone or with a pattern, with
/// muscles that exist or do not and numbers that break rules or not.
fn stimulate_case() -> impl Strategy<Value = Case> {
    let muscle = prop_oneof![
        Just("gm6b"),
        Just("gm1"),
        Just("gm4"),
        Just("gm5"),
        Just(""),
        Just("GM"),
    ];
    let span = prop_oneof![
        Just(String::new()),
        (values(), values()).prop_map(|(a, b)| format!("@{a}-{b}")),
        Just("@0-1".to_owned()),
        Just("@1".to_owned()),
    ];
    (muscle, values(), span, any::<bool>()).prop_map(|(m, f, s, with_pattern)| {
        let mut args: Vec<String> = vec!["simulate".into()];
        if with_pattern {
            args.extend(["--pattern", "proctolin", "--duration", "6"].map(str::to_owned));
        }
        args.extend(["--stimulate".to_owned(), format!("{m}={f}{s}")]);
        Case {
            kind: "--stimulate",
            files: vec![],
            args,
        }
    })
}

const SWEEP: &str = "name = \"s\"\npattern = \"proctolin\"\nduration = 6.0\ndesign = \"grid\"\n\
[[parameter]]\npath = \"muscles.gm1.v0\"\nvalues = [4.0, 6.0]\n\
[[parameter]]\npath = \"pattern.neurons.LG.duty\"\nrange = [0.3, 0.4]\nsteps = 2\n";

const PAIRED: &str = "name = \"r\"\ncompare = [\"spontaneous\", \"proctolin\"]\nduration = 20.0\n\
design = \"lhs\"\nsamples = 4\nseed = 3\n[claim]\nmetric = \"forward_while_closed\"\n\
min_relative = 0.0\n[[parameter]]\npath = \"muscles.gm1.v0\"\nfactor = [0.8, 1.25]\n\
source = \"assumed\"\n[[parameter]]\npath = \"model.activation.tau_a\"\nrange = [0.2, 0.4]\n\
source = \"assumed\"\n";

fn sweep_case() -> impl Strategy<Value = Case> {
    let extra = prop_oneof![
        Just(vec![]),
        Just(vec!["--resume".to_owned()]),
        Just(vec!["--shard".to_owned(), "1/2".to_owned()]),
        Just(vec!["--set".to_owned(), "muscles.gm1.v0=5".to_owned()]),
        Just(vec!["--set".to_owned(), "muscles.gm1.f_max=300".to_owned()]),
        Just(vec!["--plot".to_owned(), "forward_while_closed".to_owned()]),
    ];
    let sweep = (mutated(SWEEP.to_owned()), extra).prop_map(|(t, extra)| Case {
        kind: "sweep file",
        files: vec![("s.toml".into(), t)],
        args: [
            vec![
                "sweep".into(),
                "s.toml".into(),
                "--out".into(),
                "out".into(),
            ],
            extra,
        ]
        .concat(),
    });
    let robustness = mutated(PAIRED.to_owned()).prop_map(|t| Case {
        kind: "robustness config",
        files: vec![("r.toml".into(), t)],
        args: vec![
            "robustness".into(),
            "r.toml".into(),
            "--out".into(),
            "out".into(),
        ],
    });
    prop_oneof![3 => sweep, 1 => robustness]
}

fn isometric_case() -> impl Strategy<Value = Case> {
    let single = mutated(shipped("configs/isometric/gm1_20hz.toml")).prop_map(|t| Case {
        kind: "isometric experiment",
        files: vec![("e.toml".into(), t)],
        args: vec![
            "isometric".into(),
            "e.toml".into(),
            "--out".into(),
            "out/e.csv".into(),
        ],
    });
    let protocol =
        mutated(shipped("configs/isometric/morris_hooper1997.toml")).prop_map(|t| Case {
            kind: "isometric protocol",
            files: vec![("p.toml".into(), t)],
            args: vec![
                "isometric".into(),
                "p.toml".into(),
                "--out".into(),
                "out/p".into(),
            ],
        });
    prop_oneof![single, protocol]
}

fn modulator_case() -> impl Strategy<Value = Case> {
    mutated(shipped("configs/modulators/proctolin.toml")).prop_map(|t| Case {
        kind: "modulator file",
        files: vec![("m.toml".into(), t)],
        args: vec![
            "simulate".into(),
            "--pattern".into(),
            "proctolin".into(),
            "--duration".into(),
            "12".into(),
            "--on-muscles".into(),
            "m.toml".into(),
        ],
    })
}

/// A fit manifest of two of the fixtures' traces, mutated; one start and
/// three iterations, so that a case takes seconds.
fn fit_case() -> impl Strategy<Value = Case> {
    let manifest = shipped("fixtures/gm1/manifest.toml");
    let head = manifest.split("[[trace]]").next().unwrap().to_owned();
    let traces: Vec<&str> = manifest.split("[[trace]]").skip(1).take(2).collect();
    let base = format!("{head}[[trace]]{}[[trace]]{}", traces[0], traces[1]);
    mutated(base).prop_map(|t| {
        let mut files = vec![("data/manifest.toml".to_owned(), t)];
        for f in ["L10.5_F5.csv", "L10.5_F10.csv"] {
            files.push((format!("data/{f}"), shipped(&format!("fixtures/gm1/{f}"))));
        }
        Case {
            kind: "fit manifest",
            files,
            args: [
                "fit-gm1",
                "--data",
                "data",
                "--out",
                "out/fit",
                "--set",
                "experiment.starts=1",
                "--set",
                "experiment.max_iterations=3",
                "--accept-problems",
            ]
            .map(str::to_owned)
            .to_vec(),
        }
    })
}

fn case() -> impl Strategy<Value = Case> {
    prop_oneof![
        4 => simulate_case(),
        2 => set_case(),
        1 => stimulate_case(),
        2 => sweep_case(),
        2 => isometric_case(),
        1 => modulator_case(),
        1 => fit_case(),
    ]
}

/// Cases that ran to success, by kind (the generator must also make valid inputs).
static SUCCESSES: AtomicUsize = AtomicUsize::new(0);

/// Runs one case in a fresh folder and checks the guarantees.
fn check(case: Case) -> Result<(), TestCaseError> {
    let dir = scratch();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/keep.txt"), "a result of before").unwrap();
    std::fs::create_dir_all(dir.join("elsewhere")).unwrap();
    std::fs::write(dir.join("elsewhere/data.txt"), "precious").unwrap();
    for (name, t) in &case.files {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, t).unwrap();
    }
    let mut args = case.args.clone();
    // Bounded work: more than 60 s simulated or 3 million steps is refused.
    if matches!(args[0].as_str(), "simulate" | "sweep" | "robustness") {
        args.extend(["--max-duration", "60", "--max-steps", "3000000"].map(str::to_owned));
    }
    if args[0] == "simulate" {
        args.push("--no-lag-check".into());
    }
    let before = snapshot(&dir);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = xtask(&dir, &refs);
    let err = text(&out.stderr);
    let code = out.status.code();
    if code == Some(0) {
        SUCCESSES.fetch_add(1, Ordering::SeqCst);
    }
    let kind = case.kind;
    prop_assert!(
        code == Some(0) || (matches!(code, Some(1 | 2)) && err.contains("error: ")),
        "{kind}: {args:?} exit {code:?}: {err}"
    );
    prop_assert!(!err.contains("panicked"), "{kind}: {args:?}: {err}");
    let after = snapshot(&dir);
    for (path, content) in &before {
        prop_assert_eq!(
            after.get(path),
            Some(content),
            "{:?} changed by {:?}",
            path,
            args
        );
    }
    for path in after.keys() {
        prop_assert!(
            before.contains_key(path) || path.starts_with(dir.join("out")),
            "{:?} written outside out/ by {:?}",
            path,
            args
        );
        if path.starts_with(dir.join("out")) {
            // A view.html's frames are base64, which can spell "NaN" by
            // chance; mill-view refuses non-finite values before encoding.
            let page = path.extension().is_some_and(|e| e == "html");
            let t = String::from_utf8_lossy(&after[path]);
            prop_assert!(
                page || !t.contains("NaN") && !t.contains("inf,"),
                "{:?} has NaN ({:?})",
                path,
                args
            );
            let name = path.file_name().unwrap().to_string_lossy();
            prop_assert!(
                !name.contains(".tmp-") && !name.contains(".old-"),
                "{name} left by {args:?}"
            );
        }
    }
    Ok(())
}

fn runner(rng: TestRng, cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            max_shrink_iters: 64,
            ..Config::default()
        },
        rng,
    )
}

/// A fixed seed, the same cases on every run.
#[test]
fn generated_inputs_of_every_kind_never_panic_or_touch_other_files() {
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[7u8; 32]);
    let before = SUCCESSES.load(Ordering::SeqCst);
    if let Err(e) = runner(rng, 120).run(&case(), check) {
        panic!("{e}");
    }
    let ran = SUCCESSES.load(Ordering::SeqCst) - before;
    eprintln!("{ran} of 120 generated cases ran to success");
    assert!(
        ran >= 15,
        "only {ran} of 120 generated cases were valid runs"
    );
}

/// A seed from `GM_FUZZ_SEED` (or the clock), printed first, and
/// `GM_FUZZ_CASES` cases (default 100): `cargo xtask fuzz`.
#[test]
#[ignore = "random seed: run by `cargo xtask fuzz`"]
fn generated_inputs_with_a_random_seed() {
    let seed: u64 = std::env::var("GM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        });
    let cases: u32 = std::env::var("GM_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    eprintln!("fuzz seed {seed} ({cases} cases): `cargo xtask fuzz --seed {seed}` reproduces it");
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    if let Err(e) = runner(rng, cases).run(&case(), check) {
        panic!("{e}\n(fuzz seed {seed}: `cargo xtask fuzz --seed {seed}` reproduces it)");
    }
}
