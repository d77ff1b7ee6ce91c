//! The right-hand side of the mill (eqs. 1-8 assembled): the rest state,
//! the path tensions, eq. 6's generalised force, eq. 8's gradient flow with
//! the CE rates (eq. 1) and the activation states (eq. 4), and the analytic
//! linearisation the Rosenbrock solver uses.

use super::*;
use lanes::Real;
use ossicle_kin::Kinematics;

/// What the right-hand side is made of, for one scalar: `f64` for a
/// [`MillModel`], lanes for a [`super::MillLanes`]. Eqs. 1-8 are written
/// once, here, over it.
pub(super) struct Body<'a, T: Real> {
    pub(super) kin: &'a Kinematics<T>,
    pub(super) muscles: &'a [HillMuscle<T>; N_MUSCLES],
    pub(super) tissues: &'a [ConnectiveTissue<T>; N_TISSUES],
    pub(super) activation: &'a [Activation<T>; N_MUSCLES],
    pub(super) innervation: &'a [Option<Neuron>; N_MUSCLES],
}

impl<T: Real> Body<'_, T> {
    /// The state derivative (eqs. 1-8) for neuron-type drives `n`, muscle
    /// stimuli `s` and the external load's generalised force `load`; returns
    /// the path lengths.
    #[inline(always)]
    pub(super) fn derivative_into(
        &self,
        y: &MillState<T>,
        n: &NeuronRates<T>,
        s: Option<&MuscleRates>,
        load: impl Fn(&Config<T>) -> Config<T>,
        dy: &mut MillState<T>,
    ) -> Lengths<T> {
        let q: Config<T> = y.fixed_rows::<DOF>(0).into_owned();
        let (l, jac) = self.kin.lengths_and_jacobian(&q);
        let mut muscles = [MuscleState::<T>::default(); N_MUSCLES];
        for (i, m) in muscles.iter_mut().enumerate() {
            *m = self.muscles[i].evaluate(l[i], y[LC + i], y[A + i]);
        }
        self.assemble_into(y, n, s, &q, &l, &jac, &muscles, load, dy);
        l
    }

    /// Eqs. (1)-(8) from the kinematics and the muscle states at `y`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn assemble_into(
        &self,
        y: &MillState<T>,
        n: &NeuronRates<T>,
        s: Option<&MuscleRates>,
        q: &Config<T>,
        l: &Lengths<T>,
        jac: &Jacobian<T>,
        muscles: &[MuscleState<T>; N_MUSCLES],
        load: impl Fn(&Config<T>) -> Config<T>,
        dy: &mut MillState<T>,
    ) {
        // Every component of `dy` is written below: Theta's by the flow,
        // the five per-muscle blocks in the loop.
        let mut f = Lengths::<T>::zeros();
        for (i, st) in muscles.iter().enumerate() {
            f[i] = st.tension;
            dy[LC + i] = -st.shortening_speed;
            let nerve = self.innervation[i].map_or(T::zero(), |k| n[k.index()]);
            let drive = match s {
                Some(s) => nerve + s[i],
                None => nerve,
            };
            let s = [y[E + i], y[A + i], y[F + i], y[X + i]];
            let d = self.activation[i].derivative(&s, drive);
            dy[E + i] = d[activation::E];
            dy[A + i] = d[activation::A];
            dy[F + i] = d[activation::F];
            dy[X + i] = d[activation::X];
        }
        for j in 0..N_TISSUES {
            f[N_MUSCLES + j] = self.tissues[j].tension(l[N_MUSCLES + j]);
        }
        let total = self.generalized_total(q, jac, &f, load);
        dy.fixed_rows_mut::<DOF>(0)
            .copy_from(&self.kin.flow(&total));
    }

    /// Eq. (6)'s generalised force on the ossicles at configuration `q`:
    /// `J^T F` of the path tensions `f` (eq. 7), the suspension `K (Theta -
    /// Theta_rest)` and the external load `T_e`. The only place it is
    /// written: the flow (eq. 8) and the quasi-static solver use it.
    #[inline(always)]
    pub(super) fn generalized_total(
        &self,
        q: &Config<T>,
        jac: &Jacobian<T>,
        f: &Lengths<T>,
        load: impl Fn(&Config<T>) -> Config<T>,
    ) -> Config<T> {
        self.kin.generalized_force(jac, f) + self.kin.suspension_force(q) + load(q)
    }

    /// The Jacobian of eqs. 1-8 in `Theta`, the CE lengths and the
    /// activations ([`MillModel::linearization`]) from the kinematics and
    /// the muscles' partial derivatives, with the external load's stiffness
    /// `load` (if any) added to the paths'. Writes the leading `N_STIFF x
    /// N_STIFF` block of `j`.
    #[inline(always)]
    pub(super) fn fill_linearization(
        &self,
        l: &Lengths<T>,
        jac: &Jacobian<T>,
        partials: &[MusclePartials<T>; N_MUSCLES],
        load: Option<nalgebra::SMatrix<T, DOF, DOF>>,
        j: &mut nalgebra::SMatrix<T, N_STATE, N_STATE>,
    ) {
        const N: usize = N_STATE;
        let w = j.as_mut_slice(); // column-major: w[row + N col]
        for col in w.chunks_exact_mut(N).take(N_STIFF) {
            col[..N_STIFF].fill(T::zero());
        }
        // Path stiffness dF/dl, weighted by multiplicity.
        let mut k = Lengths::<T>::zeros();
        let mobility = self.kin.flow(&Config::<T>::repeat(T::one()));
        for (i, d) in partials.iter().enumerate() {
            k[i] = self.kin.multiplicity(i) * d.tension_dl;
            for c in 0..DOF {
                w[LC + i + N * c] = -d.speed_dl * jac[(i, c)];
                // dTheta/dt = flow(J^T w F), dF_i/dl_c = -dF_i/dl.
                w[c + N * (LC + i)] = -mobility[c] * jac[(i, c)] * k[i];
            }
            w[LC + i + N * (LC + i)] = -d.speed_dlc;
            w[LC + i + N * (A + i)] = -d.speed_da;
            // -1/tau_a, with tau_a = 1/(1/tau_a) as MillModel::tau_a rounds it.
            let inv = self.activation[i].inv_tau_a();
            w[A + i + N * (A + i)] = -(T::one() / (T::one() / inv));
        }
        for t in 0..N_TISSUES {
            let i = N_MUSCLES + t;
            k[i] = self.kin.multiplicity(i) * self.tissues[t].stiffness(l[i]);
        }
        let kj = Jacobian::<T>::from_fn(|i, c| k[i] * jac[(i, c)]);
        let mut h = jac.tr_mul(&kj);
        if let Some(load) = load {
            h += load;
        }
        for c in 0..DOF {
            for r in 0..DOF {
                let diag = if r == c {
                    self.kin.stiffness(r)
                } else {
                    T::zero()
                };
                w[r + N * c] = mobility[r] * (h[(r, c)] + diag);
            }
        }
    }
}

impl MillModel {
    /// The rest state: `Theta_rest`, no activity, each CE at its passive
    /// equilibrium at its rest length (bisection, then Newton).
    pub fn rest_state(&self) -> Result<MillState, ModelError> {
        let mut y = MillState::zeros();
        let q = *self.skeleton.rest();
        y.fixed_rows_mut::<DOF>(0).copy_from(&q);
        let l = self.skeleton.lengths(&q);
        for (i, m) in self.muscles.iter().enumerate() {
            y[LC + i] =
                m.equilibrium_ce_length(l[i], 0.0)
                    .map_err(|source| ModelError::Muscle {
                        file: format!("muscle {}", MUSCLES[i]),
                        source,
                    })?;
        }
        Ok(y)
    }

    /// Path tensions (mN) at configuration `q` with CE lengths and activations from `y`.
    #[inline]
    pub(super) fn tensions(&self, lengths: &Lengths, y: &MillState) -> Lengths {
        let mut f = Lengths::zeros();
        for i in 0..N_MUSCLES {
            f[i] = self.muscles[i].tension(lengths[i], y[LC + i]);
        }
        for j in 0..N_TISSUES {
            f[N_MUSCLES + j] = self.tissues[j].tension(lengths[N_MUSCLES + j]);
        }
        f
    }

    /// The total generalised force `J^T F_m + K (Theta - Theta_rest) + T_e` at the
    /// skeleton configuration `q`, with CE lengths taken from `y` (eqs. 6-8).
    pub fn total_force(&self, q: &Config, y: &MillState) -> Config {
        let (l, jac) = self.skeleton.lengths_and_jacobian(q);
        let f = self.tensions(&l, y);
        self.generalized_total(q, &jac, &f)
    }

    /// The model's [`Body`]: its parts in the form the equations take.
    #[inline(always)]
    fn body(&self) -> Body<'_, f64> {
        Body {
            kin: self.skeleton.kinematics(),
            muscles: &self.muscles,
            tissues: &self.tissues,
            activation: &self.activation,
            innervation: &self.innervation,
        }
    }

    /// The external load's generalised force at `q` ([`ExternalLoad`]).
    #[inline(always)]
    fn load_force(&self) -> impl Fn(&Config) -> Config + '_ {
        |q| self.load.generalized_force(&self.skeleton, q)
    }

    /// The external load's stiffness at `q`, if there is a load.
    #[inline]
    fn load_stiffness(&self, q: &Config) -> Option<nalgebra::SMatrix<f64, DOF, DOF>> {
        (!matches!(self.load.config(), LoadConfig::None))
            .then(|| self.load.stiffness(&self.skeleton, q))
    }

    /// [`Body::generalized_total`] with this model's load.
    #[inline]
    fn generalized_total(&self, q: &Config, jac: &Jacobian, f: &Lengths) -> Config {
        self.body().generalized_total(q, jac, f, self.load_force())
    }

    /// Elastic energy of the passive elements at `q` with CE lengths from `y`
    /// (SE, PE, tissues, suspension, load), mN mm. With CE lengths frozen the
    /// gradient flow (eq. 8) never increases it.
    pub fn elastic_energy(&self, q: &Config, y: &MillState) -> f64 {
        let l = self.skeleton.lengths(q);
        let mut e = 0.0;
        for (i, p) in self.skeleton.paths().iter().enumerate() {
            let u = if i < N_MUSCLES {
                let m = &self.muscles[i];
                m.series().energy(l[i] - y[LC + i])
            } else {
                self.tissues[i - N_MUSCLES].spring().energy(l[i])
            };
            e += p.multiplicity * u;
        }
        let k = self.skeleton.suspension_stiffness();
        let d = q - self.skeleton.rest();
        e + 0.5 * d.component_mul(&k).dot(&d) + self.load.energy(&self.skeleton, q)
    }

    /// The ODE system for one motor input: `drives[k]` is the drive of
    /// neuron type `NEURONS[k]`.
    pub fn system<'a>(&'a self, drives: &'a Drives) -> MillSystem<'a> {
        self.stimulated_system(drives, None)
    }

    /// [`MillModel::system`] with muscles also stimulated directly:
    /// `stimuli[i]`'s drive adds to the drive muscle `MUSCLES[i]` gets from
    /// its nerve (eq. 4's `n` is a rate; the electrode's pulses add to the
    /// nerve's).
    pub fn stimulated_system<'a>(
        &'a self,
        drives: &'a Drives,
        stimuli: Option<&'a MuscleDrives>,
    ) -> MillSystem<'a> {
        MillSystem {
            model: self,
            input: MotorInput::new(&self.innervation, drives, stimuli),
        }
    }
}

/// The motor input of a run: each neuron type's drive and, in isometric
/// protocols, each muscle's direct stimulus; evaluated only for the neuron
/// types some muscle uses.
pub(super) struct MotorInput<'a> {
    drives: &'a Drives,
    stimuli: Option<&'a MuscleDrives>,
    used: [usize; N_MUSCLES],
    n_used: usize,
}

impl<'a> MotorInput<'a> {
    pub(super) fn new(
        innervation: &[Option<Neuron>; N_MUSCLES],
        drives: &'a Drives,
        stimuli: Option<&'a MuscleDrives>,
    ) -> Self {
        let mut used = [usize::MAX; N_MUSCLES];
        let mut n_used = 0;
        for ni in innervation.iter().flatten() {
            if !used[..n_used].contains(&ni.index()) {
                used[n_used] = ni.index();
                n_used += 1;
            }
        }
        Self {
            drives,
            stimuli,
            used,
            n_used,
        }
    }

    /// The drive of every neuron type at `t` (zero for types no muscle uses).
    #[inline]
    pub(super) fn drive_at(&self, t: f64) -> NeuronRates {
        let mut n = [0.0; N_NEURONS];
        for &k in &self.used[..self.n_used] {
            n[k] = self.drives[k].n(t);
        }
        n
    }

    /// [`MotorInput::drive_at`] with the caller's cursors into the spike
    /// trains ([`activation::SpikeDrive::n_from`]).
    #[inline]
    pub(super) fn drive_from(&self, t: f64, cursors: &mut [usize; N_NEURONS]) -> NeuronRates {
        let mut n = [0.0; N_NEURONS];
        for &k in &self.used[..self.n_used] {
            n[k] = self.drives[k].n_from(t, &mut cursors[k]);
        }
        n
    }

    /// The drive of each muscle's direct stimulus at `t` (`None` without
    /// stimulation).
    #[inline]
    pub(super) fn stimulus_at(&self, t: f64) -> Option<MuscleRates> {
        self.stimuli.map(|s| std::array::from_fn(|i| s[i].n(t)))
    }
}

/// The model with its motor input: the ODE system that is integrated.
pub struct MillSystem<'a> {
    model: &'a MillModel,
    input: MotorInput<'a>,
}

impl MillSystem<'_> {
    /// The drive of every neuron type at `t` (zero for types no muscle uses).
    #[inline]
    pub fn drive_at(&self, t: f64) -> NeuronRates {
        self.input.drive_at(t)
    }

    /// The drive of each muscle's direct stimulus at `t` (`None` without
    /// stimulation).
    #[inline]
    pub fn stimulus_at(&self, t: f64) -> Option<MuscleRates> {
        self.input.stimulus_at(t)
    }
}

impl OdeSystem<N_STATE> for MillSystem<'_> {
    #[inline]
    fn rhs_into(&self, t: f64, y: &MillState, dy: &mut MillState) {
        let s = self.stimulus_at(t);
        self.model
            .derivative_stimulated_into(y, &self.drive_at(t), s.as_ref(), dy);
    }

    fn controlled(&self) -> usize {
        // The electrical activities reach the mechanics only through the
        // activations (tau_a = 0.2 s), which are controlled; their own local
        // errors at every spike's kink would otherwise set the step.
        E
    }
}

/// The mill's analytic linearisation ([`MillModel::linearization`]), for the
/// linearly implicit methods: no right-hand side spent on it.
impl Linearize<N_STATE> for MillSystem<'_> {
    fn linearize(
        &self,
        _t: f64,
        y: &MillState,
        _f: &MillState,
        jac: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>,
    ) -> Linearization {
        self.model.linearization(y, jac);
        MILL_LINEARIZATION
    }

    fn rhs_and_linearize(
        &self,
        t: f64,
        y: &MillState,
        jac: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>,
    ) -> (MillState, Linearization) {
        let s = self.stimulus_at(t);
        let f = self
            .model
            .linearized_derivative(y, &self.drive_at(t), s.as_ref(), jac);
        (f, MILL_LINEARIZATION)
    }
}

impl MillModel {
    /// The state derivative (eqs. 1-8) for neuron-type drives `n` (in
    /// [`NEURONS`] order), and the path lengths it was computed at.
    #[inline]
    pub fn derivative(&self, y: &MillState, n: &NeuronRates) -> (MillState, Lengths) {
        let mut dy = MillState::zeros();
        let l = self.derivative_into(y, n, &mut dy);
        (dy, l)
    }

    /// [`MillModel::derivative`] written into `dy` (every component), in
    /// place; returns the path lengths.
    #[inline]
    pub fn derivative_into(&self, y: &MillState, n: &NeuronRates, dy: &mut MillState) -> Lengths {
        self.derivative_stimulated_into(y, n, None, dy)
    }

    /// [`MillModel::derivative_into`] with the muscles' direct stimuli `s`
    /// (drives added to their nerves').
    #[inline]
    pub fn derivative_stimulated_into(
        &self,
        y: &MillState,
        n: &NeuronRates,
        s: Option<&MuscleRates>,
        dy: &mut MillState,
    ) -> Lengths {
        self.body().derivative_into(y, n, s, self.load_force(), dy)
    }

    /// [`MillModel::derivative`] and [`MillModel::linearization`] at one state,
    /// sharing the kinematics and the muscle evaluations.
    pub fn derivative_and_linearization(
        &self,
        y: &MillState,
        n: &NeuronRates,
        j: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>,
    ) -> MillState {
        self.linearized_derivative(y, n, None, j)
    }

    /// [`MillModel::derivative_and_linearization`] with the muscles' direct
    /// stimuli `s` (which the linearisation does not see: the drives enter
    /// the explicit electrical activities only).
    fn linearized_derivative(
        &self,
        y: &MillState,
        n: &NeuronRates,
        s: Option<&MuscleRates>,
        j: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>,
    ) -> MillState {
        let q: Config = y.fixed_rows::<DOF>(0).into_owned();
        let (l, jac) = self.skeleton.lengths_and_jacobian(&q);
        let mut states = [MuscleState::default(); N_MUSCLES];
        let mut partials = [MusclePartials::default(); N_MUSCLES];
        for i in 0..N_MUSCLES {
            (states[i], partials[i]) =
                self.muscles[i].evaluate_with_partials(l[i], y[LC + i], y[A + i]);
        }
        self.body()
            .fill_linearization(&l, &jac, &partials, self.load_stiffness(&q), j);
        let mut dy = MillState::zeros();
        self.body()
            .assemble_into(y, n, s, &q, &l, &jac, &states, self.load_force(), &mut dy);
        dy
    }
}

/// The shape of [`MillModel::linearization`]: `Theta` dense; each CE length
/// coupled to `Theta` and to its own activation only; each activation to
/// itself only.
pub const MILL_LINEARIZATION: Linearization = Linearization {
    stiff: N_STIFF,
    structure: Structure::Arrow {
        dense: LC,
        diagonal: N_MUSCLES,
    },
    rhs_evals: 0,
};

/// Number of leading state components the linearly implicit integrator treats
/// implicitly: `Theta`, the CE lengths and the activations. The activations
/// are not stiff themselves, but the stiff CE rates depend strongly on them,
/// and a strong coupling from an explicit component into a stiff one costs a
/// W-method its order (tests/rosenbrock.rs in the integrator crate). The
/// electrical activities (driven by `n(t)` alone, 50 ms) stay explicit.
pub const N_STIFF: usize = E;

impl MillModel {
    /// The Jacobian of [`MillModel::derivative`] in `Theta`, the CE lengths and
    /// the activations, for linearly implicit integrators (see [`N_STIFF`]). Exact in the muscle
    /// and tissue terms; leaves out the curvature of the muscle paths
    /// (`sum_i F_i d2 l_i / dTheta2`, about `F / l` against SE stiffnesses of
    /// about `k2 F / l_s0`) and of the food load. A W-method keeps its order with
    /// any approximation; this one only has to capture the stiff modes.
    ///
    /// Writes the leading `N_STIFF x N_STIFF` block of `j`; the rest is untouched.
    pub fn linearization(&self, y: &MillState, j: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>) {
        let q: Config = y.fixed_rows::<DOF>(0).into_owned();
        let (l, jac) = self.skeleton.lengths_and_jacobian(&q);
        let partials: [MusclePartials; N_MUSCLES] = std::array::from_fn(|i| {
            self.muscles[i]
                .evaluate_with_partials(l[i], y[LC + i], y[A + i])
                .1
        });
        self.body()
            .fill_linearization(&l, &jac, &partials, self.load_stiffness(&q), j);
    }
}
