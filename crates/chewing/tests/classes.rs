//! The class margin is the classifier's own rules as a distance.

#![allow(clippy::unwrap_used, missing_docs)]

use chewing::{AnalysisParams, CycleClass, CycleMetrics, class_margin, classify};
use proptest::prelude::*;

fn metrics(exc: f64, open: f64, closed: f64, phase: f64, fwc: f64) -> CycleMetrics {
    CycleMetrics {
        start: 0.0,
        end: 10.0,
        forward_excursion: exc,
        gap_open: open,
        gap_closed: closed,
        closure_phase: phase,
        forward_while_closed: fwc,
        class: CycleClass::Other,
    }
}

proptest! {
    #[test]
    fn a_margin_of_at_most_one_is_the_class(
        exc in 0.0f64..3.0,
        open in 5.0f64..9.0,
        close_by in -0.5f64..4.0,
        phase in -0.5f64..0.5,
        share in 0.0f64..1.0,
    ) {
        let p = AnalysisParams::default();
        let closed_below = 6.0;
        let m = metrics(exc, open, open - close_by, phase, share * exc);
        let class = classify(&m, closed_below, &p);
        for c in [CycleClass::CutAndGrind, CycleClass::Squeeze] {
            let d = class_margin(&m, c, closed_below, &p).unwrap();
            prop_assert!(d >= 0.0);
            prop_assert_eq!(d <= 1.0, class == c, "{:?} {:?} margin {}", m, c, d);
        }
        prop_assert_eq!(class_margin(&m, CycleClass::Other, closed_below, &p), None);
    }
}

#[test]
fn the_margin_grows_with_the_distance_from_the_class() {
    let p = AnalysisParams::default();
    // A squeeze at phase 0.1 of a 0.15 limit: margin 2/3 from the phase.
    let m = metrics(2.0, 8.0, 4.0, 0.1, 0.2);
    assert_eq!(classify(&m, 6.0, &p), CycleClass::Squeeze);
    let d = class_margin(&m, CycleClass::Squeeze, 6.0, &p).unwrap();
    assert!((d - 0.1 / 0.15).abs() < 1e-12, "{d}");
    // Farther in phase, farther from squeeze.
    let far = metrics(2.0, 8.0, 4.0, 0.3, 0.2);
    assert!((class_margin(&far, CycleClass::Squeeze, 6.0, &p).unwrap() - 2.0).abs() < 1e-12);
    // Cut-and-grind needs half the excursion while closed: 0.2 of 2 is 5x short.
    assert!((class_margin(&m, CycleClass::CutAndGrind, 6.0, &p).unwrap() - 5.0).abs() < 1e-12);
    // Teeth that never close (closest gap 7 mm, closed below 6, by 1 mm): margin 2.
    let open = metrics(2.0, 8.0, 7.0, 0.0, 0.0);
    assert_eq!(classify(&open, 6.0, &p), CycleClass::Other);
    assert!((class_margin(&open, CycleClass::Squeeze, 6.0, &p).unwrap() - 2.0).abs() < 1e-12);
}
