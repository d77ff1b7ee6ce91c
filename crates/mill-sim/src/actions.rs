//! What each muscle does to the teeth, dynamically: the seed's
//! wire-electrode experiment run on the model. Each muscle is stimulated
//! alone from rest (no motor neuron active) and pulls against the passive
//! forces of the other muscles, the connective tissues and the suspension;
//! the cusps' displacement from an unstimulated run of the same length is
//! recorded, and its peak reported. The static counterpart is
//! [`ossicle_kin::analysis::role_checks`]: one path's unit pull at rest,
//! the first step of eq. 8, with nothing pulling back.

use crate::SimError;
use crate::simulate::{RunOptions, run_stimulated};
use crate::stimulus::{Stimulation, Stimulus};
use activation::Drive;
use mill_model::model::{Drives, MUSCLES, MillModel, Observation};
use mill_model::run_config::RunConfig;
use ossicle_kin::Role;
use std::collections::BTreeMap;
use std::ops::ControlFlow;

/// The smallest peak displacement that counts as moving in a direction, mm
/// (1 um: a thousandth of the teeth's excursions in a chewing run).
pub const MIN_DISPLACEMENT_MM: f64 = 1e-3;

/// One cusp's largest displacement from the unstimulated run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CuspPeak {
    /// The displacement (x, y, z) at the peak, mm (world frame: x to the
    /// left, y backward, z up).
    pub displacement: [f64; 3],
    /// Its size, mm.
    pub size_mm: f64,
    /// When it was reached, s from the run's start.
    pub time_s: f64,
}

impl CuspPeak {
    const NONE: Self = Self {
        displacement: [0.0; 3],
        size_mm: 0.0,
        time_s: 0.0,
    };

    fn update(&mut self, t: f64, d: [f64; 3]) {
        let size = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if size > self.size_mm {
            *self = Self {
                displacement: d,
                size_mm: size,
                time_s: t,
            };
        }
    }
}

/// What one muscle, stimulated alone, does to the teeth.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MuscleAction {
    /// The muscle.
    pub muscle: &'static str,
    /// Its intended role (the geometry's `role`).
    pub role: Role,
    /// The medial cusp's peak.
    pub medial: CuspPeak,
    /// The left lateral cusp's peak (the right one is its mirror image).
    pub lateral: CuspPeak,
    /// Whether the run reached its end (else: where it diverged).
    pub divergence: Option<String>,
}

/// The columns of a table of muscle actions (actions.csv, Python's
/// `Model.muscle_actions`): the muscle, its role, whether it moved as the
/// role says, then [`MuscleAction::numbers`].
pub const COLUMNS: [&str; 13] = [
    "muscle",
    "role",
    "as_role",
    "medial_x_mm",
    "medial_y_mm",
    "medial_z_mm",
    "medial_peak_mm",
    "medial_peak_s",
    "lateral_x_mm",
    "lateral_y_mm",
    "lateral_z_mm",
    "lateral_peak_mm",
    "lateral_peak_s",
];

impl MuscleAction {
    /// The numbers of its row of [`COLUMNS`] (from `medial_x_mm` on).
    pub fn numbers(&self) -> [f64; COLUMNS.len() - 3] {
        let (m, l) = (self.medial, self.lateral);
        [
            m.displacement[0],
            m.displacement[1],
            m.displacement[2],
            m.size_mm,
            m.time_s,
            l.displacement[0],
            l.displacement[1],
            l.displacement[2],
            l.size_mm,
            l.time_s,
        ]
    }

    /// The peak displacements as (medial y, medial z, left x, left y,
    /// left z), mm: the components [`ossicle_kin::analysis::realises`] reads.
    pub fn components(&self) -> [f64; 5] {
        let (m, l) = (self.medial.displacement, self.lateral.displacement);
        [m[1], m[2], l[0], l[1], l[2]]
    }

    /// Whether the teeth moved as the muscle's role says (each component
    /// beyond [`MIN_DISPLACEMENT_MM`]).
    pub fn agrees(&self) -> bool {
        self.divergence.is_none()
            && ossicle_kin::analysis::realises(self.role, self.components(), MIN_DISPLACEMENT_MM)
    }
}

/// Stimulates each muscle of `model` alone with `stimulus` from rest, for
/// `duration` seconds each (and once without, as the reference), under
/// `cfg`; `progress(done, total)` after each run. Results in [`MUSCLES`]
/// order.
pub fn muscle_actions(
    model: &MillModel,
    cfg: &RunConfig,
    stimulus: &Stimulus,
    duration: f64,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<MuscleAction>, SimError> {
    let silent: Drives = std::array::from_fn(|_| Drive::Constant(0.0));
    let opts = RunOptions {
        duration,
        lag_every: None,
        trace: false,
    };
    let total = MUSCLES.len() + 1;
    // The reference: the same run with nothing stimulated (at rest on the
    // shipped model; a model whose rest is not an equilibrium of every
    // force, e.g. under a load, drifts, and the drift is not the muscle's).
    let mut rest: Vec<(f64, [f64; 3], [f64; 3])> = Vec::new();
    run_stimulated(
        model,
        cfg,
        &silent,
        None,
        Vec::new(),
        &opts,
        |o: &Observation| {
            rest.push((o.t, o.medial.into(), o.lateral.into()));
            ControlFlow::Continue(())
        },
        |_| {},
    )?;
    progress(1, total);
    let roles = model.skeleton().paths();
    let mut out = Vec::with_capacity(MUSCLES.len());
    for (i, muscle) in MUSCLES.iter().enumerate() {
        let stimulation = Stimulation(BTreeMap::from([((*muscle).to_owned(), *stimulus)]));
        let stimuli = stimulation.drives("the muscle actions", model.drive_params())?;
        let (mut medial, mut lateral) = (CuspPeak::NONE, CuspPeak::NONE);
        let mut k = 0;
        let outcome = run_stimulated(
            model,
            cfg,
            &silent,
            stimuli.as_ref(),
            Vec::new(),
            &opts,
            |o: &Observation| {
                if let Some((t, m0, l0)) = rest.get(k) {
                    let m: [f64; 3] = o.medial.into();
                    let l: [f64; 3] = o.lateral.into();
                    medial.update(*t, std::array::from_fn(|j| m[j] - m0[j]));
                    lateral.update(*t, std::array::from_fn(|j| l[j] - l0[j]));
                }
                k += 1;
                ControlFlow::Continue(())
            },
            |_| {},
        )?;
        out.push(MuscleAction {
            muscle,
            role: roles[i].role,
            medial,
            lateral,
            divergence: outcome
                .divergence
                .map(|d| format!("t = {} s: {}", d.t(), d.what())),
        });
        progress(i + 2, total);
    }
    Ok(out)
}

/// The five cusp components, named (medial y, medial z, left x, left y, left z).
pub const COMPONENTS: [&str; 5] = [
    "medial y",
    "medial z",
    "lateral x",
    "lateral y",
    "lateral z",
];

/// How a muscle's dynamic action (`dynamic`, mm: [`MuscleAction::components`])
/// compares with its static unit pull at rest (`unit`, mm/s per mN:
/// [`ossicle_kin::analysis::RoleCheck`]): the cosine of the angle between
/// the two five-vectors, and each component that moved against the static
/// pull's sign, or moved although the static pull leaves it alone (each
/// beyond [`MIN_DISPLACEMENT_MM`] and [`ossicle_kin::analysis::MIN_SPEED`]).
pub fn against_static(dynamic: [f64; 5], unit: [f64; 5]) -> (f64, Vec<String>) {
    let dot: f64 = dynamic.iter().zip(&unit).map(|(a, b)| a * b).sum();
    let norm = |v: &[f64; 5]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let cosine = dot / (norm(&dynamic) * norm(&unit)).max(f64::MIN_POSITIVE);
    let e = ossicle_kin::analysis::MIN_SPEED;
    let mut differ = Vec::new();
    for (k, (d, u)) in dynamic.iter().zip(&unit).enumerate() {
        if d.abs() <= MIN_DISPLACEMENT_MM {
            continue;
        }
        if u.abs() <= e {
            differ.push(format!(
                "{} moved {d:+.3} mm, which the static pull leaves alone",
                COMPONENTS[k]
            ));
        } else if d.signum() != u.signum() {
            differ.push(format!(
                "{} moved {d:+.3} mm, against the static pull ({u:+.4} mm/s per mN)",
                COMPONENTS[k]
            ));
        }
    }
    (cosine, differ)
}
