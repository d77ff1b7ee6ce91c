//! Lengths and the Jacobian of all ten paths. Run: `cargo bench -p ossicle-kin`.

#![allow(clippy::unwrap_used, missing_docs)]

use ossicle_kin::{Config, GeometryConfig, Skeleton};

const SHIPPED: &str = include_str!("../../../configs/model/geometry.toml");

fn main() {
    divan::main();
}

fn skeleton() -> Skeleton {
    Skeleton::new(&toml::from_str::<GeometryConfig>(SHIPPED).unwrap()).unwrap()
}

fn q() -> Config {
    Config::from_column_slice(&[0.3, -0.2, 0.05, -0.1, 0.08, 0.02, 0.1, -0.05, 0.03, 0.04])
}

/// Lengths only (f64).
#[divan::bench]
fn lengths(b: divan::Bencher) {
    let s = skeleton();
    let q = q();
    b.bench(|| s.lengths(divan::black_box(&q)));
}

/// Lengths and the exact 10 x 10 Jacobian by forward-mode dual numbers.
#[divan::bench]
fn lengths_and_jacobian(b: divan::Bencher) {
    let s = skeleton();
    let q = q();
    b.bench(|| s.lengths_and_jacobian(divan::black_box(&q)));
}

/// The dual-number reference Jacobian.
#[divan::bench]
fn lengths_and_jacobian_dual_numbers(b: divan::Bencher) {
    let s = skeleton();
    let q = q();
    b.bench(|| s.lengths_and_jacobian_ad(divan::black_box(&q)));
}
