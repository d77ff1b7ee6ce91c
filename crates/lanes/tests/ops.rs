//! The lanes' contract: every operation of `F64s<L>` is, lane by lane, the
//! `f64` operation to the bit (NaN, infinities and signed zeros included),
//! and `choose` gives `select`'s values whichever sides it computes.

#![allow(missing_docs, clippy::needless_range_loop)]

use lanes::{F64s, Real};
use proptest::prelude::*;

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        -2.0..2.0f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e-300),
    ]
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

proptest! {
    #[test]
    fn every_operation_is_the_scalar_one_lane_by_lane(
        a in proptest::collection::vec(value(), 4),
        b in proptest::collection::vec(value(), 4),
        k in -3i32..4,
    ) {
        let (x, y) = (F64s([a[0], a[1], a[2], a[3]]), F64s([b[0], b[1], b[2], b[3]]));
        type Binary = (&'static str, fn(F64s<4>, F64s<4>) -> F64s<4>, fn(f64, f64) -> f64);
        let binary: [Binary; 8] = [
            ("+", |x, y| x + y, |x, y| x + y),
            ("-", |x, y| x - y, |x, y| x - y),
            ("*", |x, y| x * y, |x, y| x * y),
            ("/", |x, y| x / y, |x, y| x / y),
            ("max", Real::max, f64::max),
            ("min", Real::min, f64::min),
            ("powf", Real::powf, f64::powf),
            ("select(<)", |x, y| F64s::select(x.lt(y), x, y), |x, y| if x < y { x } else { y }),
        ];
        for (name, lanes, scalar) in binary {
            let r = lanes(x, y);
            for l in 0..4 {
                prop_assert!(same(r.0[l], scalar(a[l], b[l])), "{} lane {}: {} vs {}", name, l, r.0[l], scalar(a[l], b[l]));
            }
        }
        type Unary = (&'static str, fn(F64s<4>) -> F64s<4>, fn(f64) -> f64);
        let unary: [Unary; 8] = [
            ("neg", |x| -x, |x| -x),
            ("exp_m1", Real::exp_m1, f64::exp_m1),
            ("ln_1p", Real::ln_1p, f64::ln_1p),
            ("sqrt", Real::sqrt, f64::sqrt),
            ("abs", Real::abs, f64::abs),
            ("trunc", Real::trunc, f64::trunc),
            ("floor", Real::floor, f64::floor),
            ("* 0.5", |x| x * 0.5, |x| x * 0.5),
        ];
        for (name, lanes, scalar) in unary {
            let r = lanes(x);
            for l in 0..4 {
                prop_assert!(same(r.0[l], scalar(a[l])), "{} lane {}", name, l);
            }
        }
        let p = x.powi(k);
        for l in 0..4 {
            prop_assert!(same(p.0[l], a[l].powi(k)));
            if a[l].abs() < 1e15 {
                prop_assert!(same(x.trunc_int().0[l], a[l] as i64 as f64));
            }
        }
        // Comparisons are the scalar's (false against NaN), and `choose`
        // gives what `select` gives, computing a side only if a lane takes it.
        let m = x.le(y);
        for l in 0..4 {
            prop_assert_eq!(m[l], a[l] <= b[l]);
        }
        let mut sides = (0, 0);
        let c = F64s::choose(m, || { sides.0 += 1; x }, || { sides.1 += 1; y });
        let s = F64s::select(m, x, y);
        for l in 0..4 {
            prop_assert!(same(c.0[l], s.0[l]));
        }
        prop_assert_eq!(sides.0, usize::from(m.iter().any(|v| *v)));
        prop_assert_eq!(sides.1, usize::from(m.iter().any(|v| !*v)));
    }
}

#[test]
fn the_scalar_computes_only_the_side_it_takes() {
    let mut calls = 0;
    let v = f64::choose(
        true,
        || 1.0,
        || {
            calls += 1;
            2.0
        },
    );
    assert_eq!((v, calls), (1.0, 0));
    assert_eq!(<f64 as Real>::LANES, 1);
    assert_eq!(<F64s<4> as Real>::LANES, 4);
}
