//! Parameter strategies over physiological ranges, gathered in one place.

use muscle_hill::{ForceVelocityParams, HillParams, Regularisation, SpringParams};
use proptest::prelude::*;

/// A gm1-like parameter set (units mm, mN, s).
pub fn gm1_like() -> HillParams {
    HillParams {
        f_max: 200.0,
        l_c0: 10.0,
        v0: 20.0,
        gamma: 1.5,
        rest_fraction: 1.0,
        series: SpringParams {
            rest_length: 2.0,
            k1: 30.0,
            k2: 20.0,
        },
        parallel: SpringParams {
            rest_length: 10.0,
            k1: 2.0,
            k2: 8.0,
        },
        force_velocity: ForceVelocityParams::default(),
        regularisation: Regularisation::default(),
    }
}

/// Muscles from 1 to 30 mm, 1 to 1000 mN.
pub fn muscle_params() -> impl Strategy<Value = HillParams> {
    (
        1.0..1000.0f64,
        1.0..30.0f64,
        0.5..5.0f64,
        (0.05..0.5f64, 0.05..1.0f64, 5.0..60.0f64),
        (0.9..1.3f64, 0.001..0.1f64, 1.0..20.0f64),
    )
        .prop_map(
            |(f_max, l_c0, v_rel, (ls_rel, k1s, k2s), (lp_rel, k1p, k2p))| HillParams {
                f_max,
                l_c0,
                v0: v_rel * l_c0,
                gamma: 1.5,
                rest_fraction: 1.0,
                series: SpringParams {
                    rest_length: ls_rel * l_c0,
                    k1: k1s * f_max,
                    k2: k2s,
                },
                parallel: SpringParams {
                    rest_length: lp_rel * l_c0,
                    k1: k1p * f_max,
                    k2: k2p,
                },
                force_velocity: ForceVelocityParams::default(),
                regularisation: Regularisation::default(),
            },
        )
}
