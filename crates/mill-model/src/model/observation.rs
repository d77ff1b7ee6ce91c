//! What one output row shows: the observation of a state, its CSV header
//! and row.

use super::*;

impl MillModel {
    /// Everything observable at one state, with neuron-type drives `n`.
    pub fn observe(&self, t: f64, y: &MillState, n: &NeuronRates) -> Observation {
        let q: Config = y.fixed_rows::<DOF>(0).into_owned();
        let (l, cusps) = self.skeleton.lengths_and_cusps(&q);
        let f = self.tensions(&l, y);
        Observation {
            t,
            theta: q,
            medial: cusps.medial,
            lateral: cusps.left,
            lengths: l,
            tensions: f,
            ce: std::array::from_fn(|i| y[LC + i]),
            activation: std::array::from_fn(|i| y[A + i]),
            drive: std::array::from_fn(|i| self.innervation[i].map_or(0.0, |k| n[k.index()])),
        }
    }
}

/// What one output row shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Time, s.
    pub t: f64,
    /// Configuration (eq. 5).
    pub theta: Config,
    /// Medial cusp (world, mm).
    pub medial: Vector3<f64>,
    /// Left lateral cusp (world, mm).
    pub lateral: Vector3<f64>,
    /// Path lengths, mm.
    pub lengths: Lengths,
    /// Path tensions, mN.
    pub tensions: Lengths,
    /// CE lengths, mm.
    pub ce: [f64; N_MUSCLES],
    /// Activations.
    pub activation: [f64; N_MUSCLES],
    /// Drive n(t) of each muscle.
    pub drive: [f64; N_MUSCLES],
}

/// The trajectory's cusp columns (world, mm): the medial cusp moves in the
/// y-z plane, the left lateral cusp in all three.
pub const CUSP_COLUMNS: [&str; 5] = [
    "medial_y",
    "medial_z",
    "lateral_x",
    "lateral_y",
    "lateral_z",
];

impl Observation {
    /// The cusp coordinates in [`CUSP_COLUMNS`] order, mm.
    pub fn cusps(&self) -> [f64; 5] {
        [
            self.medial.y,
            self.medial.z,
            self.lateral.x,
            self.lateral.y,
            self.lateral.z,
        ]
    }

    /// Gap between the two lateral cusps, mm (twice the left cusp's distance from the midline).
    pub fn lateral_gap(&self) -> f64 {
        2.0 * self.lateral.x
    }

    /// CSV header matching [`Observation::write_row`].
    pub fn header() -> String {
        let mut cols: Vec<String> = vec!["t".into()];
        cols.extend(ossicle_kin::math::idx::NAMES.iter().map(|s| s.to_string()));
        cols.extend(CUSP_COLUMNS.map(String::from));
        for m in MUSCLES {
            for q in ["length", "ce_length", "force", "activation"] {
                cols.push(format!("{m}_{q}"));
            }
        }
        for t in TISSUES {
            for q in ["length", "force"] {
                cols.push(format!("{t}_{q}"));
            }
        }
        cols.join(",")
    }

    /// Appends the CSV row (no newline).
    pub fn write_row(&self, out: &mut String) {
        use std::fmt::Write;
        let _ = write!(out, "{:?}", self.t);
        for v in self.theta.iter().chain(self.cusps().iter()) {
            let _ = write!(out, ",{v:?}");
        }
        for i in 0..N_MUSCLES {
            let _ = write!(
                out,
                ",{:?},{:?},{:?},{:?}",
                self.lengths[i], self.ce[i], self.tensions[i], self.activation[i]
            );
        }
        for j in 0..N_TISSUES {
            let k = N_MUSCLES + j;
            let _ = write!(out, ",{:?},{:?}", self.lengths[k], self.tensions[k]);
        }
    }
}
