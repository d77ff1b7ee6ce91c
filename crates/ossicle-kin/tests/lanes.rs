//! The hot path in lanes: L skeletons at L configurations give, lane by
//! lane, the scalar path's numbers to the bit; the generic fast sine and
//! cosine are the integer-quadrant version they replaced, to the bit.

#![allow(clippy::unwrap_used, missing_docs)]

mod strategies;

use lanes::{F64s, Real};
use ossicle_kin::math::fast_sin_cos;
use ossicle_kin::{Config, GeometryConfig, Kinematics, Skeleton};
use proptest::prelude::*;
use strategies::{SHIPPED, config_in_range};

/// The fast sine and cosine as they were written for `f64` alone (integer
/// quadrant, early return beyond 1e5): the reference of the generic one.
fn integer_quadrant_sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < 1e5) {
        return x.sin_cos();
    }
    use ossicle_kin::math::fdlibm::{C, PIO2_1, PIO2_1T, S};
    let t = x * std::f64::consts::FRAC_2_PI;
    let k = (t + if t >= 0.0 { 0.5 } else { -0.5 }) as i64;
    let kf = k as f64;
    let r = (x - kf * PIO2_1) - kf * PIO2_1T;
    let z = r * r;
    let s = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let c = 1.0 - 0.5 * z
        + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// A geometry with every attachment point, joint and passive number moved
/// by `shift` (mm or relative): a different skeleton of the same topology.
fn shifted(shift: f64) -> Skeleton {
    let mut cfg: GeometryConfig = toml::from_str(SHIPPED).unwrap();
    for p in cfg.paths.values_mut() {
        p.from.at[0] += shift;
        p.to.at[2] -= shift;
    }
    cfg.suspension.translation *= 1.0 + shift;
    cfg.mobility.rotation *= 1.0 + shift;
    Skeleton::new(&cfg).unwrap()
}

fn bits<T: Real>(x: T, lane: usize) -> u64 {
    x.lane(lane).to_bits()
}

proptest! {
    #[test]
    fn generic_fast_sin_cos_is_the_integer_quadrant_one_to_the_bit(
        x in -2e5..2e5f64, small in -8.0..8.0f64, k in -40i32..40,
    ) {
        // Multiples of pi/4 put t exactly at or next to the rounding ties.
        let tie = f64::from(k) * std::f64::consts::FRAC_PI_4;
        for v in [x, small, tie, -tie, 0.0, -0.0, f64::NAN, 1e5, -1e5, f64::INFINITY] {
            let (a, b) = (fast_sin_cos(v), integer_quadrant_sin_cos(v));
            prop_assert_eq!((a.0.to_bits(), a.1.to_bits()), (b.0.to_bits(), b.1.to_bits()), "x = {}", v);
        }
        let lanes = F64s([x, small, tie, 3e5]);
        let (s, c) = fast_sin_cos(lanes);
        for lane in 0..4 {
            let (a, b) = fast_sin_cos(lanes.0[lane]);
            prop_assert_eq!((bits(s, lane), bits(c, lane)), (a.to_bits(), b.to_bits()));
        }
    }

    #[test]
    fn lanes_of_skeletons_are_each_skeleton_to_the_bit(
        qs in proptest::collection::vec(config_in_range(), 4),
        shifts in proptest::collection::vec(-0.3..0.3f64, 4),
    ) {
        let skels: Vec<Skeleton> = shifts.iter().map(|s| shifted(*s)).collect();
        let refs = [&skels[0], &skels[1], &skels[2], &skels[3]];
        let kin = Kinematics::<F64s<4>>::lanes(&refs).unwrap();
        let q = Config::<F64s<4>>::from_fn(|r, _| F64s(std::array::from_fn(|l| qs[l][r])));
        let (l, j) = kin.lengths_and_jacobian(&q);
        let tension = l.map(|x| x * 3.0);
        let force = kin.generalized_force(&j, &tension) + kin.suspension_force(&q);
        let flow = kin.flow(&force);
        let (gap, _) = kin.cusp_gap(&q);
        for lane in 0..4 {
            let s = &skels[lane];
            let (ls, js) = s.lengths_and_jacobian(&qs[lane]);
            let fs = s.flow(&(s.generalized_force(&js, &ls.map(|x| x * 3.0)) + s.suspension_force(&qs[lane])));
            for i in 0..ls.len() {
                prop_assert_eq!(bits(l[i], lane), ls[i].to_bits());
            }
            for (a, b) in j.iter().zip(js.iter()) {
                prop_assert_eq!(bits(*a, lane), b.to_bits());
            }
            for (a, b) in flow.iter().zip(fs.iter()) {
                prop_assert_eq!(bits(*a, lane), b.to_bits());
            }
            prop_assert_eq!(bits(gap, lane), s.cusp_gap(&qs[lane]).0.to_bits());
        }
    }
}

#[test]
fn skeletons_of_different_topology_are_refused() {
    let a = strategies::shipped();
    let mut cfg: GeometryConfig = toml::from_str(SHIPPED).unwrap();
    let gm1 = cfg.paths.get_mut("gm1").unwrap();
    gm1.to.body = "P2".into();
    let b = Skeleton::new(&cfg).unwrap();
    let e = Kinematics::<F64s<2>>::lanes(&[&a, &b]).unwrap_err();
    assert!(e.to_string().contains("paths.gm1"), "{e}");
}
