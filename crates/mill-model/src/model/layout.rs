//! The state layout and the topology of the model: counts, block offsets,
//! names, and the neuron-type index.

use super::*;
use crate::config::Names;

/// Number of muscles.
pub const N_MUSCLES: usize = 7;
/// Number of connective tissues.
pub const N_TISSUES: usize = 3;
const _: () = assert!(
    N_MUSCLES + N_TISSUES == ossicle_kin::N_PATHS,
    "the skeleton's paths are the muscles, then the tissues"
);
// Muscles first: every per-muscle array indexes the skeleton's first
// N_MUSCLES paths. The path list names them so (checked here, at compile
// time), and the geometry's reader refuses a `gm*` path that is not a
// muscle or a `ct*` path that is not a tissue (`paths.NAME.kind`).
const _: () = {
    let mut i = 0;
    while i < ossicle_kin::N_PATHS {
        let b = PATH_NAMES[i].as_bytes();
        assert!(
            (b[0] == b'g' && b[1] == b'm') == (i < N_MUSCLES),
            "muscles first, then tissues"
        );
        i += 1;
    }
};
/// Offset of the muscles' CE lengths in the state: after the configuration
/// Theta (eq. 5). The blocks follow in this order, one entry per muscle;
/// every offset is derived from the counts, so that a count changed cannot
/// misalign a block.
pub const LC: usize = DOF;
/// Offset of the activations `a` (eq. 4).
pub const A: usize = LC + N_MUSCLES;
/// Offset of the electrical activities `e` (eq. 4).
pub const E: usize = A + N_MUSCLES;
/// Offset of the facilitation states.
pub const F: usize = E + N_MUSCLES;
/// Offset of the augmentation states.
pub const X: usize = F + N_MUSCLES;
/// Dimension of the state: Theta, then five blocks of one entry per muscle.
pub const N_STATE: usize = X + N_MUSCLES;
const _: () = assert!(
    N_STATE == 45,
    "10 + 5 x 7: the layout run.json and the tests describe"
);
/// Muscle names, in state order.
pub const MUSCLES: [&str; N_MUSCLES] = [P[0], P[1], P[2], P[3], P[4], P[5], P[6]];
/// Tissue names.
pub const TISSUES: [&str; N_TISSUES] = [P[7], P[8], P[9]];
/// What a modulator file may act on: every muscle at once, or one.
const MODULATOR_TARGETS: [&str; N_MUSCLES + 1] = ["all", P[0], P[1], P[2], P[3], P[4], P[5], P[6]];
/// The muscles' names as config keys and values may use them.
pub const MUSCLE_NAMES: Names = Names::new("muscle", &MUSCLES);
/// The tissues' names as config keys may use them.
pub const TISSUE_NAMES: Names = Names::new("tissue", &TISSUES);
/// The neuron types' names as config keys and values may use them.
pub const NEURON_NAMES: Names = Names::new("neuron type", &NEURONS);
/// A modulator's targets: `all`, or a muscle.
pub const MODULATOR_TARGET_NAMES: Names = Names::new("muscle", &MODULATOR_TARGETS);
/// The skeleton's paths: muscles first, then tissues (one list, in ossicle-kin).
const P: [&str; ossicle_kin::N_PATHS] = PATH_NAMES;
/// Number of neuron types of the gastric circuit.
pub const N_NEURONS: usize = 7;
/// The neuron types of the gastric circuit (seed, Figure 1b), in the order of
/// every per-neuron array ([`NeuronRates`], [`Drives`]).
pub const NEURONS: [&str; N_NEURONS] = ["GM", "DG", "LG", "MG", "LPG", "AM", "Int1"];
/// A value per neuron type, in [`NEURONS`] order (drives `n`, rates).
pub type NeuronRates<T = f64> = [T; N_NEURONS];
/// The motor input: one drive per neuron type, in [`NEURONS`] order.
pub type Drives = [Drive; N_NEURONS];
/// Direct stimulation (the seed's wire electrode): one drive per muscle, in
/// [`MUSCLES`] order, added to the drive its nerve gives it.
pub type MuscleDrives = [Drive; N_MUSCLES];
/// A value per muscle, in [`MUSCLES`] order (a stimulus's drive `n`).
pub type MuscleRates = [f64; N_MUSCLES];

/// A neuron type: an index into [`NEURONS`], typed so that a neuron index
/// and a muscle index (both below 7) cannot be swapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Neuron(u8);

impl Neuron {
    /// Every neuron type, in [`NEURONS`] order.
    pub const ALL: [Neuron; N_NEURONS] = {
        let mut all = [Neuron(0); N_NEURONS];
        let mut i = 0;
        while i < N_NEURONS {
            all[i] = Neuron(i as u8);
            i += 1;
        }
        all
    };

    /// The neuron type called `name` (one of [`NEURONS`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::from_const_name(name)
    }

    /// [`Neuron::from_name`] in a constant.
    pub const fn from_const_name(name: &str) -> Option<Self> {
        let mut i = 0;
        while i < N_NEURONS {
            let (a, b) = (NEURONS[i].as_bytes(), name.as_bytes());
            if a.len() == b.len() {
                let mut j = 0;
                while j < a.len() && a[j] == b[j] {
                    j += 1;
                }
                if j == a.len() {
                    return Some(Self(i as u8));
                }
            }
            i += 1;
        }
        None
    }

    /// Its index into per-neuron arrays.
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        NEURONS[self.index()]
    }
}

/// The model state.
pub type MillState<T = f64> = State<N_STATE, T>;
