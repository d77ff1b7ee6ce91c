//! The mill driven by the network, loop open and closed.

use gastric_mill::closed_loop::run_loop;
use gastric_mill::geometry::shipped_model;
use gastric_mill::simulate::RunOptions;
use gastric_mill::stg_network::{Network, NetworkConfig};
use std::ops::ControlFlow;

const NET: &str = include_str!("../../../../configs/network/gastric.toml");

fn network() -> Network {
    Network::new(&toml::from_str::<NetworkConfig>(NET).unwrap(), None).unwrap()
}

#[test]
fn the_network_drives_a_gastric_rhythm_and_closing_the_loop_changes_the_chewing() {
    let model = shipped_model().unwrap();
    let net = network();
    let opts = RunOptions {
        duration: 60.0,
        lag_every: None,
    };
    let (open, trace) = run_loop(
        &model,
        &net,
        false,
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )
    .unwrap();
    let (closed, _) = run_loop(
        &model,
        &net,
        true,
        &opts,
        |_| ControlFlow::Continue(()),
        |_| {},
    )
    .unwrap();
    assert!(open.divergence.is_none() && closed.divergence.is_none());
    assert!(!trace.t.is_empty());
    // The cycles are the network's own: LG burst onsets, 5-10 s apart.
    assert!(open.cycles.len() >= 4, "{:?}", open.cycles);
    for c in &open.cycles[1..] {
        let p = c.end - c.start;
        assert!((5.0..=10.0).contains(&p), "cycle of {p} s");
    }
    let (a, b) = (open.summary, closed.summary);
    eprintln!("open {a:?}\nclosed {b:?}");
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(1e-9);
    let change = rel(a.forward_excursion, b.forward_excursion)
        .max(rel(a.forward_while_closed, b.forward_while_closed))
        .max(rel(a.gap_closed, b.gap_closed));
    assert!(
        change > 0.02,
        "closing the loop changed the metrics by only {change}"
    );
}
