//! Tests of the activation dynamics (eq. 4) and the neural drive.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use activation::{
    ActivationError, ActivationParams, ActivationPatch, Augmentation, Drive, DriveParams,
    Facilitation, Modulation, SampledDrive, SpikeDrive, SpikeTrain, spikes,
};
use integrator::{Method, OutputGrid, Rk4, State};
use proptest::prelude::*;
use std::ops::ControlFlow;

const DRIVE: DriveParams = DriveParams {
    f_ref_hz: 20.0,
    kernel_tau: 0.05,
    kernel_order: 2,
};

#[test]
fn one_spike_gives_the_alpha_kernel() {
    let train = SpikeTrain::new("test", vec![1.0]).unwrap();
    let d = SpikeDrive::new(&[&train], &DRIVE).unwrap();
    assert_eq!(d.n(0.5), 0.0);
    assert_eq!(d.n(1.0), 0.0);
    for s in [0.01, 0.05, 0.2] {
        let exact = s / 0.05f64.powi(2) * (-s / 0.05f64).exp() / 20.0;
        assert!((d.n(1.0 + s) - exact).abs() < 1e-12, "s = {s}");
    }
}

#[test]
fn one_spike_gives_the_gamma_kernel_of_any_order() {
    let train = SpikeTrain::new("test", vec![0.5, 0.56]).unwrap();
    for k in 1..=8usize {
        let p = DriveParams {
            kernel_order: k,
            kernel_tau: 0.02,
            ..DRIVE
        };
        let d = SpikeDrive::new(&[&train], &p).unwrap();
        let fact: f64 = (1..k).map(|i| i as f64).product();
        let kernel = |s: f64| {
            if s < 0.0 {
                0.0
            } else {
                s.powi(k as i32 - 1) * (-s / 0.02f64).exp() / (0.02f64.powi(k as i32) * fact)
            }
        };
        for t in [0.52, 0.57, 0.6, 0.9] {
            let exact = (kernel(t - 0.5) + kernel(t - 0.56)) / 20.0;
            assert!(
                (d.n(t) - exact).abs() < 1e-10 * (1.0 + exact),
                "k = {k}, t = {t}: {} vs {exact}",
                d.n(t)
            );
        }
    }
    let bad = DriveParams {
        kernel_order: 0,
        ..DRIVE
    };
    assert!(SpikeDrive::new(&[&train], &bad).is_err());
}

#[test]
fn regular_train_has_mean_drive_frequency_over_reference() {
    for (f, k) in [(5.0, 2), (10.0, 2), (20.0, 5), (40.0, 5)] {
        let train = SpikeTrain::regular(0.0, 20.0, f).unwrap();
        let d = SpikeDrive::new(
            &[&train],
            &DriveParams {
                kernel_order: k,
                ..DRIVE
            },
        )
        .unwrap();
        // Average over whole periods well inside the train.
        let (t0, periods, samples) = (10.0, 20, 4000);
        let span = periods as f64 / f;
        let mean: f64 = (0..samples)
            .map(|i| d.n(t0 + span * (i as f64 + 0.5) / samples as f64))
            .sum::<f64>()
            / samples as f64;
        assert!(
            (mean - f / 20.0).abs() < 1e-3 * f / 20.0,
            "f = {f}: mean {mean}"
        );
    }
}

#[test]
fn cells_of_one_type_are_averaged() {
    let a = SpikeTrain::regular(0.0, 10.0, 10.0).unwrap();
    let b = SpikeTrain::regular(0.05, 10.0, 10.0).unwrap();
    let one = SpikeDrive::new(&[&a], &DRIVE).unwrap();
    let two = SpikeDrive::new(&[&a, &b], &DRIVE).unwrap();
    let other = SpikeDrive::new(&[&b], &DRIVE).unwrap();
    for t in [3.0, 3.013, 5.07] {
        assert!((two.n(t) - 0.5 * (one.n(t) + other.n(t))).abs() < 1e-12);
    }
}

#[test]
fn regular_train_counts_pulses_with_stop_exclusive() {
    let t = SpikeTrain::regular(1.0, 2.0, 10.0).unwrap();
    assert_eq!(t.len(), 10);
    assert_eq!(t.times()[0], 1.0);
    assert!(SpikeTrain::regular(1.0, 0.5, 10.0).is_err());
    assert!(SpikeTrain::regular(0.0, 1.0, 0.0).is_err());
}

fn csv_error(text: &str) -> (usize, String) {
    match spikes::parse_csv("spikes.csv", text) {
        Err(ActivationError::BadRow {
            source_name,
            line,
            rule,
        }) => {
            assert_eq!(source_name, "spikes.csv");
            (line, rule)
        }
        Err(ActivationError::Table(e)) => {
            assert_eq!(e.file(), "spikes.csv");
            (e.line().unwrap_or(0), e.to_string())
        }
        other => panic!("expected a row error, got {other:?}"),
    }
}

#[test]
fn spike_csv_parses_types_and_cells() {
    let text = "# synthetic example\nneuron,cell,time_s\nGM,1,0.1\nGM,2,0.1\nDG,1,0.3\nGM,1,0.2\n";
    let table = spikes::parse_csv("x.csv", text).unwrap();
    assert_eq!(table.cells("GM").unwrap().len(), 2);
    assert_eq!(table.cells("GM").unwrap()["1"].times(), &[0.1, 0.2]);
    assert_eq!(table.last_time(), Some(0.3));
    // Round trip through the writer.
    let again = spikes::parse_csv("y.csv", &spikes::to_csv(&table)).unwrap();
    assert_eq!(again, table);
}

#[test]
fn a_spreadsheet_export_reads_as_written_by_hand() {
    // Quoted fields, CRLF line ends and a byte-order mark, as spreadsheets write.
    let by_hand = "neuron,cell,time_s\nGM,1,0.1\nGM,1,0.2\nDG,a b,0.3\n";
    let export = "\u{feff}\"neuron\",\"cell\",\"time_s\"\r\n\"GM\",\"1\",\"0.1\"\r\n\
                  \"GM\",1,0.2\r\n\"DG\",\"a b\",\"0.3\"\r\n";
    assert_eq!(
        spikes::parse_csv("export.csv", export).unwrap(),
        spikes::parse_csv("by_hand.csv", by_hand).unwrap()
    );
    // A quoted cell id with a comma survives the writer and the reader.
    let comma = spikes::parse_csv("c.csv", "neuron,cell,time_s\nGM,\"left, 2\",0.5\n").unwrap();
    assert_eq!(comma.cells("GM").unwrap()["left, 2"].times(), &[0.5]);
    assert_eq!(
        spikes::parse_csv("again.csv", &spikes::to_csv(&comma)).unwrap(),
        comma
    );
}

#[test]
fn bad_spike_rows_are_named_by_line() {
    let (line, rule) = csv_error("neuron,time_s\nGM,0.2\nGM,0.1\n");
    assert_eq!(line, 3);
    assert!(rule.contains("sorted"), "{rule}");
    let (line, rule) = csv_error("neuron,time_s\nGM,0.2\nGM,0.2\n");
    assert_eq!(line, 3);
    assert!(rule.contains("duplicate"), "{rule}");
    let (line, rule) = csv_error("neuron,time_s\nGM,-0.2\n");
    assert_eq!(line, 2);
    assert!(rule.contains("negative"), "{rule}");
    let (line, rule) = csv_error("neuron,time_s\nGM,NaN\n");
    assert_eq!(line, 2);
    assert!(rule.contains("finite"), "{rule}");
    let (line, rule) = csv_error("neuron,time_s\nGM,abc\n");
    assert_eq!(line, 2);
    assert!(rule.contains("not a number"), "{rule}");
    let (line, rule) = csv_error("neuron,t\nGM,1\n");
    assert_eq!(line, 1);
    assert!(rule.contains("time_s"), "{rule}");
    let (line, _) = csv_error("neuron,time_s\nGM,1,2\n");
    assert_eq!(line, 2);
    // The same time in two different cells is fine.
    assert!(spikes::parse_csv("ok.csv", "neuron,cell,time_s\nGM,1,0.2\nGM,2,0.2\n").is_ok());
    let msg = spikes::parse_csv("a.csv", "neuron,time_s\nGM,1\nGM,0.5\n")
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("a.csv:3:"), "{msg}");
}

#[test]
fn sampled_drive_interpolates_and_holds() {
    let d = SampledDrive::new("s", vec![0.0, 1.0, 3.0], vec![0.0, 1.0, 0.0]).unwrap();
    assert_eq!(d.n(-1.0), 0.0);
    assert_eq!(d.n(0.5), 0.5);
    assert_eq!(d.n(2.0), 0.5);
    assert_eq!(d.n(10.0), 0.0);
    assert!(SampledDrive::new("s", vec![0.0, 0.0], vec![1.0, 1.0]).is_err());
    assert!(SampledDrive::new("s", vec![0.0], vec![-1.0]).is_err());
}

#[test]
fn activation_parameters_are_validated() {
    let e = ActivationParams {
        facilitation: 2.0,
        ..ActivationParams::seed(0.0, 0.1)
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("activation.tau_a"), "{e}");
}

/// Integrates eq. (4) under a drive and returns (min n^2, max n^2, min a, max a, min e, max e).
fn run_activation(drive: &Drive, tau_a: f64, tau_e: f64, dt: f64) -> [f64; 6] {
    let act = ActivationParams::seed(tau_a, tau_e).build().unwrap();
    let sys = |t: f64, y: &State<2>| {
        let d = act.derivative(&[y[0], y[1], 0.0, 0.0], drive.n(t));
        State::<2>::new(d[0], d[1])
    };
    let n0 = drive.n(0.0);
    let y0 = State::<2>::new(n0 * n0, n0 * n0);
    let mut out = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let grid = OutputGrid::new(0.0, 5.0, dt).unwrap();
    Rk4::new(dt)
        .unwrap()
        .integrate(&sys, &grid, y0, |t, y| {
            let n2 = drive.n(t).powi(2);
            out[0] = out[0].min(n2);
            out[1] = out[1].max(n2);
            out[2] = out[2].min(y[1]);
            out[3] = out[3].max(y[1]);
            out[4] = out[4].min(y[0]);
            out[5] = out[5].max(y[0]);
            ControlFlow::Continue(())
        })
        .unwrap();
    out
}

proptest! {
    #[test]
    fn activation_stays_within_the_range_of_the_squared_drive(
        samples in proptest::collection::vec(0.0..3.0f64, 2..20),
        tau_a in 0.02..1.0f64,
        tau_e in 0.01..0.5f64,
    ) {
        let t: Vec<f64> = (0..samples.len()).map(|i| i as f64 * 5.0 / (samples.len() - 1) as f64).collect();
        let drive = Drive::Sampled(SampledDrive::new("p", t, samples).unwrap());
        let [lo, hi, amin, amax, emin, emax] = run_activation(&drive, tau_a, tau_e, 1e-3);
        let slack = 1e-12 * (1.0 + hi);
        prop_assert!(amin >= lo - slack && amax <= hi + slack, "a in [{}, {}], n^2 in [{}, {}]", amin, amax, lo, hi);
        prop_assert!(emin >= lo - slack && emax <= hi + slack);
    }

    #[test]
    fn the_cursor_gives_the_same_drive_in_any_order_of_times(times in proptest::collection::vec(0.0..20.0f64, 1..300), ts in proptest::collection::vec(-1.0..22.0f64, 1..50)) {
        let mut times = times;
        times.sort_by(f64::total_cmp);
        times.dedup();
        let train = SpikeTrain::new("p", times).unwrap();
        let d = SpikeDrive::new(&[&train], &DRIVE).unwrap();
        let fresh = |t: f64| SpikeDrive::new(&[&train], &DRIVE).unwrap().n(t);
        for &t in &ts {
            prop_assert_eq!(d.n(t), fresh(t));
        }
    }

    #[test]
    fn spike_drive_is_nonnegative_and_finite(times in proptest::collection::vec(0.0..100.0f64, 0..200), t in -1.0..120.0f64) {
        let mut times = times;
        times.sort_by(f64::total_cmp);
        times.dedup();
        let train = SpikeTrain::new("p", times).unwrap();
        let d = SpikeDrive::new(&[&train], &DRIVE).unwrap();
        let n = d.n(t);
        prop_assert!(n.is_finite() && n >= 0.0);
    }
}

#[test]
fn the_facilitation_exponent_is_the_seeds_square_by_default_and_a_power_otherwise() {
    let build = |p: f64| {
        ActivationParams {
            facilitation: p,
            ..ActivationParams::seed(0.2, 0.05)
        }
        .build()
        .unwrap()
    };
    let parsed: ActivationParams = toml::from_str("tau_a = 0.2\ntau_e = 0.05\n").unwrap();
    assert_eq!(parsed.facilitation, 2.0);
    let (seed, linear, cubic) = (build(2.0), build(1.0), build(3.0));
    for n in [0.0, 0.3, 1.0, 1.7, 2.5] {
        // Bit for bit the seed's n^2.
        assert_eq!(
            seed.derivative(&[0.1, 0.2, 0.0, 0.0], n),
            [
                (n * n - 0.1) * (1.0 / 0.05),
                (0.1 - 0.2) * (1.0 / 0.2),
                0.0,
                0.0
            ]
        );
        assert_eq!(linear.facilitated(n), n);
        assert!((cubic.facilitated(n) - n * n * n).abs() <= 1e-14 * (1.0 + n * n * n));
    }
    let e = ActivationParams {
        facilitation: 0.0,
        ..ActivationParams::seed(0.2, 0.05)
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("activation.facilitation"), "{e}");
}

/// A transform with every extension switched on.
fn extended(p: f64, kf: f64, kx: f64) -> ActivationParams {
    ActivationParams {
        facilitation: p,
        gain: 1.3,
        facilitation_state: Some(Facilitation { gain: kf, tau: 0.4 }),
        augmentation: Some(Augmentation {
            gain: kx,
            tau: 6.0,
            half_drive: 0.05,
        }),
        ..ActivationParams::seed(0.2, 0.05)
    }
}

#[test]
fn the_seed_is_the_default_and_its_extra_states_stay_at_rest() {
    let parsed: ActivationParams = toml::from_str("tau_a = 0.2\ntau_e = 0.05\n").unwrap();
    assert_eq!(parsed, ActivationParams::seed(0.2, 0.05));
    let seed = parsed.build().unwrap();
    for n in [0.0, 0.4, 1.0, 2.5] {
        let d = seed.derivative(&[0.3, 0.2, 0.7, 0.1], n);
        // Bit for bit eq. (4), whatever f and x hold; f and x do not move.
        assert_eq!(d[0], (n * n - 0.3) * (1.0 / 0.05));
        assert_eq!(d[1], (0.3 - 0.2) * (1.0 / 0.2));
        assert_eq!((d[2], d[3]), (0.0, 0.0));
    }
}

#[test]
fn patches_replace_and_modulations_scale() {
    let base = ActivationParams::seed(0.2, 0.05);
    let patch: ActivationPatch = toml::from_str(
        "facilitation = 1.0\naugmentation = { gain = 2.0, tau = 5.0, half_drive = 0.1 }",
    )
    .unwrap();
    let p = base.patched(&patch);
    assert_eq!(p.facilitation, 1.0);
    assert_eq!(p.tau_a, 0.2);
    assert_eq!(p.augmentation.unwrap().tau, 5.0);
    let m: Modulation = toml::from_str("gain = 1.5\ntau_a = 0.5").unwrap();
    let q = p.modulated(&m);
    assert_eq!(
        (q.gain, q.tau_a, q.tau_e, q.facilitation),
        (1.5, 0.1, 0.05, 1.0)
    );
    let both = m.and(&Modulation {
        gain: 2.0,
        ..Modulation::default()
    });
    assert_eq!((both.gain, both.tau_a, both.facilitation), (3.0, 0.5, 1.0));
    assert!(toml::from_str::<ActivationPatch>("tau = 1.0").is_err());
    let bad = Modulation {
        gain: 0.0,
        ..Modulation::default()
    };
    let e = bad.validate("muscles.gm4").unwrap_err().to_string();
    assert!(e.contains("muscles.gm4.gain"), "{e}");
    let e = ActivationParams {
        augmentation: Some(Augmentation {
            gain: 1.0,
            tau: -1.0,
            half_drive: 0.1,
        }),
        ..base
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("activation.augmentation.tau"), "{e}");
}

proptest! {
    #[test]
    fn the_partials_match_finite_differences(
        p in 0.5..3.0f64, kf in 0.0..3.0f64, kx in 0.0..6.0f64,
        e in 0.0..3.0f64, a in 0.0..3.0f64, f in 0.0..2.0f64, x in 0.0..1.0f64,
        n in 0.01..3.0f64,
    ) {
        let act = extended(p, kf, kx).build().unwrap();
        let s = [e, a, f, x];
        let j = act.partials(&s, n);
        for col in 0..4 {
            let h = 1e-6 * (1.0 + s[col].abs());
            let (mut up, mut dn) = (s, s);
            up[col] += h;
            dn[col] -= h;
            let (fu, fd) = (act.derivative(&up, n), act.derivative(&dn, n));
            for row in 0..4 {
                let fdiff = (fu[row] - fd[row]) / (2.0 * h);
                prop_assert!((fdiff - j[row][col]).abs() <= 1e-6 * (1.0 + j[row][col].abs()),
                    "d{}/d{}: {} vs {}", row, col, fdiff, j[row][col]);
            }
        }
    }

    #[test]
    fn the_extended_states_stay_in_their_ranges(
        samples in proptest::collection::vec(0.0..3.0f64, 2..20),
        kf in 0.0..3.0f64, kx in 0.0..6.0f64,
    ) {
        let t: Vec<f64> = (0..samples.len()).map(|i| i as f64 * 5.0 / (samples.len() - 1) as f64).collect();
        let (lo, hi) = samples.iter().fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
        let drive = Drive::Sampled(SampledDrive::new("p", t, samples).unwrap());
        let act = extended(2.0, kf, kx).build().unwrap();
        let sys = |t: f64, y: &State<4>| {
            let d = act.derivative(&[y[0], y[1], y[2], y[3]], drive.n(t));
            State::<4>::new(d[0], d[1], d[2], d[3])
        };
        let grid = OutputGrid::new(0.0, 5.0, 0.01).unwrap();
        let mut ok = true;
        Rk4::new(1e-3).unwrap().integrate(&sys, &grid, State::<4>::zeros(), |_, y| {
            // f follows n (a low-pass), x its saturating image in [0, 1),
            // e and a the non-negative drive.
            ok &= y[2] >= -1e-12 && y[2] <= hi + 1e-12;
            ok &= y[3] >= -1e-12 && y[3] < 1.0;
            ok &= y[0] >= -1e-12 && y[1] >= -1e-12;
            ControlFlow::Continue(())
        }).unwrap();
        prop_assert!(ok, "a state left its range (drive in [{}, {}])", lo, hi);
    }
}
