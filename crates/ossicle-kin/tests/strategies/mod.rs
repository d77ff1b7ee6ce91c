//! The shipped geometry and the configuration range of the property tests.

use ossicle_kin::{Config, GeometryConfig, Skeleton};
use proptest::prelude::*;

pub const SHIPPED: &str = include_str!("../../../../configs/model/geometry.toml");

pub fn shipped() -> Skeleton {
    Skeleton::new(&toml::from_str::<GeometryConfig>(SHIPPED).unwrap()).unwrap()
}

/// The configuration range: joint within 3 mm of rest, every angle within
/// 0.5 rad (about 29 degrees) of rest; wider than any chewing motion.
pub fn config_in_range() -> impl Strategy<Value = Config> {
    (
        proptest::collection::vec(-3.0..3.0f64, 2),
        proptest::collection::vec(-0.5..0.5f64, 8),
    )
        .prop_map(|(t, a)| {
            let mut q = Config::zeros();
            q[0] = t[0];
            q[1] = t[1];
            for i in 0..8 {
                q[2 + i] = a[i];
            }
            q
        })
}
