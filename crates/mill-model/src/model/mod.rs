//! The gastric mill model: the seed's 17th-order system (Theta and seven CE
//! lengths) plus the activation states, as one ODE system.
//!
//! State layout (45 components): `Theta` (10, eq. 5) | CE lengths `l_c` of the
//! seven muscles (7) | activations `a` (7) | electrical activities `e` (7) |
//! facilitation states `f` (7) | augmentation states `x` (7) (the last two
//! stay 0 in the seed's eq. 4; see the `activation` crate).
//! The activation states are integrated in the same system: they do not
//! depend on the mechanics, but one system keeps a single time grid, a single
//! error control and exact, simultaneous output. The order puts the
//! components a linearly implicit integrator must treat implicitly first
//! (`Theta`, `l_c` and `a`, which the stiff CE rates depend on; see [`N_STIFF`]).

//!
//! Where each part is (docs/model.md's table points here):
//!
//! | file | what |
//! |---|---|
//! | `layout.rs` | the state layout and the topology: counts, block offsets, names, [`Neuron`] |
//! | `schema.rs` | the model file's schema ([`ModelConfig`], [`SolverConfig`]) |
//! | `build.rs` | building a [`MillModel`] from its files, with every check |
//! | `equations.rs` | the right-hand side, written once over the scalar (`Body`): eq. 4's states, eq. 6's generalised force (one copy, `generalized_total`), eq. 8's flow; and the analytic linearisation |
//! | `ensemble.rs` | L models side by side in SIMD lanes ([`MillLanes`]), by the same equations |
//! | `observation.rs` | what one output row shows ([`Observation`]) |

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::run_config::RunConfig;
use crate::scaling;
use activation::{Activation, ActivationParams, ActivationPatch, Drive, DriveParams, Modulation};
use integrator::{Linearization, Linearize, OdeSystem, State, Structure};
use muscle_hill::{
    ConnectiveTissue, HillMuscle, HillParams, MusclePartials, MuscleState, SpringParams,
};
use nalgebra::Vector3;
use ossicle_kin::{
    Config, DOF, ExternalLoad, GeometryConfig, Jacobian, Lengths, LoadConfig, PATH_NAMES, Skeleton,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod build;
mod ensemble;
mod equations;
mod layout;
mod observation;
mod schema;

pub use ensemble::{MillLanes, MillLanesSystem, lane_state};
pub use equations::MILL_LINEARIZATION;
pub use equations::{MillSystem, N_STIFF};
pub use layout::*;
pub use observation::{CUSP_COLUMNS, Observation};
pub use schema::*;

/// The validated model: the physics only; how it is run (solver, divergence
/// box, analysis) is its file's [`RunConfig`].
#[derive(Debug, Clone)]
pub struct MillModel {
    skeleton: Skeleton,
    muscles: [HillMuscle; N_MUSCLES],
    muscle_params: [HillParams; N_MUSCLES],
    tissues: [ConnectiveTissue; N_TISSUES],
    activation: [Activation; N_MUSCLES],
    activation_params: [ActivationParams; N_MUSCLES],
    /// The modulators acting on the muscles (their files), in order applied.
    modulators: Vec<String>,
    drive: DriveParams,
    /// Index into [`NEURONS`] of each muscle's motor neuron, if any.
    innervation: [Option<Neuron>; N_MUSCLES],
    load: ExternalLoad,
    hash: u64,
}

/// Relative tolerance on `l_c0 + l_s0` against the path length at rest.
pub const REST_LENGTH_TOLERANCE: f64 = 1e-9;

/// FNV-1a (64 bit) over a stream of bytes, fed as it is written (the
/// stamp of a trajectory.csv in its run.json).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1aStream(pub u64);

impl Default for Fnv1aStream {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1aStream {
    /// Feeds `bytes`.
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// The hash as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// FNV-1a over several texts (a content hash for run records; not cryptographic).
pub fn fnv1a(parts: &[&str]) -> u64 {
    let mut h = Fnv1aStream::default();
    for p in parts {
        h.update(p.as_bytes());
        h.update(&[0xff]);
    }
    h.0
}

/// Writes the per-muscle parameter file from a gm1 set and the scaling table
/// (`thickness` per muscle), using the path lengths at rest of `skeleton`.
pub fn scaled_muscles(
    skeleton: &Skeleton,
    gm1: &HillParams,
    table: &BTreeMap<String, scaling::ScaleEntry>,
    table_file: &str,
) -> Result<BTreeMap<String, HillParams>, ModelError> {
    let rest = skeleton.lengths(skeleton.rest());
    MUSCLE_NAMES.check_keys(table_file, table.keys(), str::to_owned)?;
    let mut out = BTreeMap::new();
    for (i, name) in MUSCLES.iter().enumerate() {
        let e = table.get(*name).ok_or_else(|| {
            invalid(
                table_file,
                name,
                "(missing)",
                "every muscle needs a thickness",
            )
        })?;
        crate::config::positive(table_file, &format!("{name}.thickness"), e.thickness, "")?;
        out.insert(name.to_string(), scaling::scale(gm1, rest[i], e.thickness));
    }
    Ok(out)
}
