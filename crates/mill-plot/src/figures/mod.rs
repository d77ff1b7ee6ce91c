//! SVG figures, written as text (no plotting dependency):
//! * [`figure5`]: the motor pattern as a raster with, aligned below it, the
//!   cusp coordinates and the muscle activations (the seed's Figure 5);
//! * [`cusp_paths`]: cusp paths in the plane (medial: side view y-z; lateral:
//!   dorsal view x-y);
//! * [`compare`]: two or more runs overlaid, with their motor patterns;
//! * [`cycles`]: the chewing metrics per cycle, drawn;
//! * [`sweep_plot`]: a sweep's metric against its swept values;
//! * [`muscle_actions`]: what each muscle alone does to the teeth;
//! * [`posterior_pairs`], [`posterior_predictive`]: an inference's posterior.
//!
//! Files: `svg.rs` the toolkit (panels, axes, polylines, legends, heat
//! maps); `run.rs` one run's figures; `compare.rs` runs compared; `fit.rs`
//! the fit and the protocols; `sweep.rs` sweeps and indices; `robustness.rs`
//! the robustness report's figures.

use activation::SpikeTable;
use mill_model::model::{MUSCLES, NEURONS};
use mill_sim::simulate::Trace;
use std::fmt::Write;

mod actions;
mod compare;
mod fit;
mod inverse;
mod robustness;
mod run;
mod svg;
mod sweep;

pub use actions::muscle_actions;
pub use compare::*;
pub use fit::*;
pub use inverse::{
    Band, BurstRow, Unknown, inferred_raster, posterior_pairs, posterior_predictive,
};
pub use robustness::{class_shares, robustness_effect, robustness_uncertainty};
pub use run::*;
use svg::*;
pub use sweep::*;

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest legend label of the shipped figures ("GM: gm1, gm2, gm3a,
    /// gm3c", once clipped at the page's right edge) stays on the page.
    #[test]
    fn legend_labels_are_wrapped_inside_the_page() {
        let p = Panel {
            x: LEFT,
            y: 40.0,
            w: W - LEFT - RIGHT,
            h: 100.0,
        };
        let mut out = String::new();
        let label = "GM: gm1, gm2, gm3a, gm3c".to_owned();
        legend(
            &mut out,
            p,
            &[
                (label.clone(), "red", false),
                ("DG: gm4".into(), "blue", false),
            ],
        );
        let lines: Vec<&str> = out
            .split("<tspan")
            .skip(1)
            .map(|t| {
                t.split('>')
                    .nth(1)
                    .unwrap_or("")
                    .trim_end_matches("</tspan")
            })
            .collect();
        assert_eq!(
            lines.concat().replace(' ', ""),
            format!("{label}DG: gm4").replace(' ', "")
        );
        for l in &lines {
            let right = p.x + p.w + 10.0 + 22.0 + 6.2 * l.chars().count() as f64;
            assert!(right <= W, "`{l}` ends at {right} px, past the page's {W}");
        }
        assert!(
            lines.len() >= 3,
            "the long label was not wrapped: {lines:?}"
        );
        assert_eq!(wrap("a b c", 3), ["a b", "c"]);
    }

    #[test]
    fn cusp_path_axes_have_equal_spans_about_their_middles() {
        let (a, b) = Axis::equal(Axis { lo: 0.0, hi: 4.0 }, Axis { lo: -1.0, hi: 0.0 });
        assert_eq!((a.lo, a.hi), (0.0, 4.0));
        assert_eq!((b.lo, b.hi), (-2.5, 1.5));
    }
}
