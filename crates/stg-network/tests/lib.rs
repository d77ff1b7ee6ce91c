//! The shipped gastric network: its rhythm and its bad-input errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use integrator::{Method, OutputGrid, Rk4};
use std::ops::ControlFlow;
use stg_network::{N_CELLS, NetState, Network, NetworkConfig, TYPES};

const SHIPPED: &str = include_str!("../../../configs/network/gastric.toml");

fn shipped(modulator: Option<&str>) -> Network {
    Network::new(
        &toml::from_str::<NetworkConfig>(SHIPPED).unwrap(),
        modulator,
    )
    .unwrap()
}

/// Burst onsets and ends (rate crossing 5 Hz) of each type after `t_skip`.
fn bursts(net: &Network, duration: f64, t_skip: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let sys = |_t: f64, y: &NetState| net.rhs(y, &[0.0; N_CELLS]);
    let grid = OutputGrid::new(0.0, duration, 0.01).unwrap();
    let mut prev = [0.0; 7];
    let mut out = vec![(Vec::new(), Vec::new()); 7];
    Rk4::new(1e-3)
        .unwrap()
        .integrate(&sys, &grid, net.initial_state(), |t, y| {
            let r = net.type_rates(y);
            if t > t_skip {
                for k in 0..7 {
                    if prev[k] < 5.0 && r[k] >= 5.0 {
                        out[k].0.push(t);
                    }
                    if prev[k] >= 5.0 && r[k] < 5.0 {
                        out[k].1.push(t);
                    }
                }
            }
            prev = r;
            ControlFlow::Continue(())
        })
        .unwrap();
    out
}

fn idx(name: &str) -> usize {
    TYPES.iter().position(|(t, _)| *t == name).unwrap()
}

/// Mean period of LG and the phase of each type's burst onset in LG's cycle.
fn rhythm(net: &Network) -> (f64, Vec<(&'static str, f64)>) {
    let b = bursts(net, 80.0, 20.0);
    let lg = &b[idx("LG")].0;
    assert!(lg.len() >= 4, "LG does not burst: {lg:?}");
    let period = (lg[lg.len() - 1] - lg[0]) / (lg.len() - 1) as f64;
    let phases = TYPES
        .iter()
        .enumerate()
        .map(|(k, (name, _))| {
            let first = b[k].0.first().copied().unwrap_or(f64::NAN);
            (*name, ((first - lg[0]) / period).rem_euclid(1.0))
        })
        .collect();
    (period, phases)
}

#[test]
fn open_loop_rhythm_has_a_gastric_period_and_the_circuit_phase_order() {
    let (period, phases) = rhythm(&shipped(None));
    assert!((5.0..=10.0).contains(&period), "period {period} s");
    let phase = |n: &str| phases.iter().find(|p| p.0 == n).unwrap().1;
    // Power stroke (LG, MG, GM) starts near phase 0; return stroke (Int1, DG,
    // AM, LPG) about half a cycle later.
    for n in ["LG", "MG", "GM"] {
        let p = phase(n);
        assert!(!(0.15..=0.9).contains(&p), "{n} at phase {p}");
    }
    for n in ["Int1", "DG", "AM", "LPG"] {
        let p = phase(n);
        assert!((0.35..0.75).contains(&p), "{n} at phase {p}");
    }
}

#[test]
fn every_modulator_preset_keeps_a_gastric_rhythm_in_the_circuit_order() {
    for m in ["proctolin", "pilocarpine", "cck"] {
        let (period, phases) = rhythm(&shipped(Some(m)));
        assert!((5.0..=10.0).contains(&period), "{m}: period {period} s");
        let phase = |n: &str| phases.iter().find(|p| p.0 == n).unwrap().1;
        for n in ["Int1", "LPG"] {
            assert!(
                (0.3..0.8).contains(&phase(n)),
                "{m}: {n} at phase {}",
                phase(n)
            );
        }
    }
}

#[test]
fn proctolin_lengthens_the_closer_bursts() {
    let duty = |net: &Network| {
        let b = bursts(net, 80.0, 20.0);
        let (on, off) = &b[idx("LG")];
        let period = (on[on.len() - 1] - on[0]) / (on.len() - 1) as f64;
        let ends: Vec<f64> = on
            .iter()
            .filter_map(|s| off.iter().find(|e| *e > s).map(|e| e - s))
            .collect();
        ends.iter().sum::<f64>() / ends.len() as f64 / period
    };
    let (d0, d1) = (duty(&shipped(None)), duty(&shipped(Some("proctolin"))));
    assert!(d1 > d0, "LG duty: spontaneous {d0}, proctolin {d1}");
}

#[test]
fn bad_network_configs_name_the_key() {
    let err = |edit: &dyn Fn(&str) -> String| {
        let text = edit(SHIPPED);
        match toml::from_str::<NetworkConfig>(&text) {
            Err(e) => e.to_string(),
            Ok(cfg) => Network::new(&cfg, None).unwrap_err().to_string(),
        }
    };
    let e = err(&|t| t.replace("[cells.AM]", "[cells.XX]"));
    assert!(e.contains("cells.XX"), "{e}");
    let e = err(&|t| t.replacen("to = \"LG\"", "to = \"Nowhere\"", 1));
    assert!(e.contains("synapse[0].to") && e.contains("nowhere"), "{e}");
    let e = err(&|t| t.replacen("g = 2.0", "g = nan", 1));
    assert!(e.contains("synapse[0].g") && e.contains("finite"), "{e}");
    let e = err(&|t| t.replacen("tau_m = 0.05", "tau_m = 0.0", 1));
    assert!(e.contains("tau_m"), "{e}");
    let e = err(&|t| t.replacen("syn_slope = 0.1", "syn_slop = 0.1", 1));
    assert!(e.contains("syn_slop"), "{e}");
    let cfg = toml::from_str::<NetworkConfig>(SHIPPED).unwrap();
    let e = Network::new(&cfg, Some("octopamine"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("modulators.octopamine"), "{e}");
}

#[test]
fn rhs_is_finite_for_extreme_potentials() {
    let net = shipped(None);
    let mut y = net.initial_state();
    for (i, v) in [-1e3, 1e3, -50.0, 50.0, 0.0, 1e-300].iter().enumerate() {
        y[i] = *v;
    }
    let dy = net.rhs(&y, &[0.0; N_CELLS]);
    assert!(dy.iter().all(|v| v.is_finite()), "{dy:?}");
}
