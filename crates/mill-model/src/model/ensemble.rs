//! L models side by side in SIMD lanes: L parameter sets under one motor
//! pattern, evaluated by the same equations as one model ([`Body`], in
//! `equations.rs`), lane for lane the same arithmetic.

use super::equations::{Body, MotorInput};
use super::*;
use integrator::{Linearization, LinearizeLanes, OdeSystem};
use lanes::{F64s, Real};
use muscle_hill::{MusclePartials, MuscleState};
use ossicle_kin::Kinematics;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// L validated models in lanes ([`MillLanes::new`]).
#[derive(Debug, Clone)]
pub struct MillLanes<const L: usize> {
    kin: Kinematics<F64s<L>>,
    muscles: [HillMuscle<F64s<L>>; N_MUSCLES],
    tissues: [ConnectiveTissue<F64s<L>>; N_TISSUES],
    activation: [Activation<F64s<L>>; N_MUSCLES],
    innervation: [Option<Neuron>; N_MUSCLES],
    rest: MillState<F64s<L>>,
}

impl<const L: usize> MillLanes<L> {
    /// The models side by side. They may differ in every number; they must
    /// share the innervation and the paths' bodies (the structure), and
    /// carry no external load (the lanes have none yet). `file` names them
    /// in errors.
    pub fn new(models: &[&MillModel; L], file: &str) -> Result<Self, ModelError> {
        let first = models[0];
        for (lane, m) in models.iter().enumerate() {
            if m.innervation != first.innervation {
                return Err(invalid(
                    file,
                    "innervation",
                    format!("lane {lane}"),
                    "lanes share the innervation (group runs by it)",
                ));
            }
            if !matches!(m.load.config(), LoadConfig::None) {
                return Err(invalid(
                    file,
                    "load",
                    format!("lane {lane}"),
                    "runs in lanes carry no external load (run them one at a time)",
                ));
            }
        }
        let skeletons: [&Skeleton; L] = std::array::from_fn(|i| &models[i].skeleton);
        let kin = Kinematics::lanes(&skeletons).map_err(|source| ModelError::Geometry {
            file: file.to_owned(),
            source,
        })?;
        let mut rest = MillState::<F64s<L>>::zeros();
        for (lane, m) in models.iter().enumerate() {
            let y = m.rest_state()?;
            for (r, v) in y.iter().enumerate() {
                rest[r].0[lane] = *v;
            }
        }
        Ok(Self {
            kin,
            muscles: std::array::from_fn(|i| HillMuscle::lanes(&models.map(|m| m.muscles[i]))),
            tissues: std::array::from_fn(|j| {
                ConnectiveTissue::lanes(&models.map(|m| m.tissues[j]))
            }),
            activation: std::array::from_fn(|i| {
                Activation::lanes(&models.map(|m| m.activation[i]))
            }),
            innervation: first.innervation,
            rest,
        })
    }

    /// Every lane's rest state ([`MillModel::rest_state`]).
    pub fn rest_state(&self) -> MillState<F64s<L>> {
        self.rest
    }

    /// The ODE system of the lanes under one motor input.
    pub fn system<'a>(&'a self, drives: &'a Drives) -> MillLanesSystem<'a, L> {
        self.system_each([drives; L])
    }

    /// The ODE system of the lanes, lane `i` under the motor input
    /// `drives[i]` (one input read once for all lanes when they share it).
    pub fn system_each<'a>(&'a self, drives: [&'a Drives; L]) -> MillLanesSystem<'a, L> {
        MillLanesSystem {
            lanes: self,
            shared: drives.iter().all(|d| std::ptr::eq(*d, drives[0])),
            inputs: drives.map(|d| MotorInput::new(&self.innervation, d, None)),
            cursors: std::array::from_fn(|_| std::array::from_fn(|_| AtomicUsize::new(0))),
        }
    }

    #[inline(always)]
    fn body(&self) -> Body<'_, F64s<L>> {
        Body {
            kin: &self.kin,
            muscles: &self.muscles,
            tissues: &self.tissues,
            activation: &self.activation,
            innervation: &self.innervation,
        }
    }

    /// The state derivative of every lane (eqs. 1-8) for each lane's
    /// neuron-type drives `n`; returns the path lengths.
    #[inline(always)]
    pub fn derivative_into(
        &self,
        y: &MillState<F64s<L>>,
        n: &NeuronRates<F64s<L>>,
        dy: &mut MillState<F64s<L>>,
    ) -> Lengths<F64s<L>> {
        self.body()
            .derivative_into(y, n, None, |_| Config::<F64s<L>>::zeros(), dy)
    }

    /// [`MillLanes::derivative_into`], and the
    /// Jacobian of every lane ([`MillModel::linearization`], the same
    /// equations in `Body`) into `j`.
    #[inline(always)]
    pub fn linearized_derivative(
        &self,
        y: &MillState<F64s<L>>,
        n: &NeuronRates<F64s<L>>,
        j: &mut nalgebra::SMatrix<F64s<L>, N_STATE, N_STATE>,
    ) -> MillState<F64s<L>> {
        let q: Config<F64s<L>> = y.fixed_rows::<DOF>(0).into_owned();
        let (l, jac) = self.kin.lengths_and_jacobian(&q);
        let mut states = [MuscleState::<F64s<L>>::default(); N_MUSCLES];
        let mut partials = [MusclePartials::<F64s<L>>::default(); N_MUSCLES];
        for i in 0..N_MUSCLES {
            (states[i], partials[i]) =
                self.muscles[i].evaluate_with_partials(l[i], y[LC + i], y[A + i]);
        }
        let body = self.body();
        body.fill_linearization(&l, &jac, &partials, None, j);
        let mut dy = MillState::<F64s<L>>::zeros();
        body.assemble_into(
            y,
            n,
            None,
            &q,
            &l,
            &jac,
            &states,
            |_| Config::zeros(),
            &mut dy,
        );
        dy
    }
}

/// [`MillLanes`] with their motor input: the ODE system integrated in lanes.
pub struct MillLanesSystem<'a, const L: usize> {
    lanes: &'a MillLanes<L>,
    /// Each lane's motor input.
    inputs: [MotorInput<'a>; L],
    /// Whether every lane has the same one.
    shared: bool,
    /// Each lane's cursors into the spike trains, for lanes at times of
    /// their own (one shared cursor would be moved back and forth; atomics
    /// keep the system `Sync`, as [`activation::SpikeDrive`]'s own cursor).
    cursors: [[AtomicUsize; N_NEURONS]; L],
}

impl<const L: usize> MillLanesSystem<'_, L> {
    /// The drive of every neuron type of lane `lane` at `t`.
    #[inline]
    pub fn drive_at(&self, lane: usize, t: f64) -> NeuronRates {
        self.inputs[lane].drive_at(t)
    }

    /// The drive of every neuron type of every lane at one time `t`.
    #[inline(always)]
    fn drive_at_once(&self, t: f64) -> NeuronRates<F64s<L>> {
        if self.shared {
            self.inputs[0].drive_at(t).map(F64s::splat)
        } else {
            self.drive_at_lanes(F64s::splat(t))
        }
    }

    /// The drive of every neuron type, lane `i` at time `t.lane(i)`.
    #[inline(always)]
    pub fn drive_at_lanes(&self, t: F64s<L>) -> NeuronRates<F64s<L>> {
        let mut n = [F64s::<L>::splat(0.0); N_NEURONS];
        for i in 0..L {
            let mut cursors = self.cursors[i].each_ref().map(|c| c.load(Relaxed));
            let ni = self.inputs[i].drive_from(t.lane(i), &mut cursors);
            for (c, v) in self.cursors[i].iter().zip(cursors) {
                c.store(v, Relaxed);
            }
            for (k, v) in ni.iter().enumerate() {
                n[k].0[i] = *v;
            }
        }
        n
    }
}

/// The lanes each at a time of their own, for the adaptive Rosenbrock
/// method in lanes (`integrator::Rosenbrock::integrate_lanes`).
impl<const L: usize> LinearizeLanes<N_STATE, F64s<L>> for MillLanesSystem<'_, L> {
    #[inline(always)]
    fn rhs_at(&self, t: F64s<L>, y: &MillState<F64s<L>>, dy: &mut MillState<F64s<L>>) {
        self.lanes.derivative_into(y, &self.drive_at_lanes(t), dy);
    }

    #[inline(always)]
    fn rhs_and_linearize_at(
        &self,
        t: F64s<L>,
        y: &MillState<F64s<L>>,
        jac: &mut nalgebra::SMatrix<F64s<L>, N_STATE, N_STATE>,
    ) -> (MillState<F64s<L>>, Linearization) {
        let f = self
            .lanes
            .linearized_derivative(y, &self.drive_at_lanes(t), jac);
        (f, MILL_LINEARIZATION)
    }

    fn controlled_components(&self) -> usize {
        E
    }
}

impl<const L: usize> OdeSystem<N_STATE, F64s<L>> for MillLanesSystem<'_, L> {
    #[inline(always)]
    fn rhs_into(&self, t: f64, y: &MillState<F64s<L>>, dy: &mut MillState<F64s<L>>) {
        self.lanes.derivative_into(y, &self.drive_at_once(t), dy);
    }

    fn controlled(&self) -> usize {
        E
    }
}

/// Lane `lane` of a state in lanes.
pub fn lane_state<const L: usize>(y: &MillState<F64s<L>>, lane: usize) -> MillState {
    MillState::from_fn(|r, _| y[r].lane(lane))
}
