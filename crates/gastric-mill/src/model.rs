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

use crate::ModelError;
use crate::config::{invalid, parse_toml};
use crate::scaling;
use activation::{Activation, ActivationParams, ActivationPatch, Drive, DriveParams, Modulation};
use integrator::{
    AnyMethod, DormandPrince54, Linearization, OdeSystem, Rk4, Rosenbrock, RosenbrockScheme, State,
    Structure,
};
use muscle_hill::{
    ConnectiveTissue, HillMuscle, HillParams, MusclePartials, MuscleState, SpringParams,
};
use nalgebra::Vector3;
use ossicle_kin::{
    Config, DOF, ExternalLoad, GeometryConfig, Jacobian, Lengths, LoadConfig, PATH_NAMES, Skeleton,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
/// The skeleton's paths: muscles first, then tissues (one list, in ossicle-kin).
const P: [&str; ossicle_kin::N_PATHS] = PATH_NAMES;
/// Number of neuron types of the gastric circuit.
pub const N_NEURONS: usize = 7;
/// The neuron types of the gastric circuit (seed, Figure 1b), in the order of
/// every per-neuron array ([`NeuronRates`], [`Drives`]).
pub const NEURONS: [&str; N_NEURONS] = ["GM", "DG", "LG", "MG", "LPG", "AM", "Int1"];
/// A value per neuron type, in [`NEURONS`] order (drives `n`, rates).
pub type NeuronRates = [f64; N_NEURONS];
/// The motor input: one drive per neuron type, in [`NEURONS`] order.
pub type Drives = [Drive; N_NEURONS];

/// A neuron type: an index into [`NEURONS`], typed so that a neuron index
/// and a muscle index (both below 7) cannot be swapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Neuron(u8);

impl Neuron {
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
pub type MillState = State<N_STATE>;

/// Parameters of one connective tissue; its rest length is the path length at
/// `Theta_rest` (geometry).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TissueConfig {
    /// Force scale, mN.
    pub k1: f64,
    /// Exponential stiffness, dimensionless.
    pub k2: f64,
}

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Fixed-step RK4 (the seed).
    Rk4,
    /// Dormand-Prince 5(4), explicit and adaptive (`rtol`, `atol`, `h_max`).
    Adaptive,
    /// Rosenbrock-W ROS34PW2, linearly implicit and adaptive (`rtol`, `atol`,
    /// `h_max`): steps set by accuracy, not by the stiff CE dynamics.
    Rosenbrock,
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// `rk4`, `adaptive` or `rosenbrock`.
    pub integrator: IntegratorKind,
    /// RK4 or ROS2 step, s.
    pub dt: f64,
    /// Adaptive: relative tolerance.
    pub rtol: f64,
    /// Adaptive: absolute tolerance (mm, rad and dimensionless states alike).
    pub atol: f64,
    /// Adaptive: largest step, s.
    pub h_max: f64,
    /// Interval between output rows, s.
    pub output_step: f64,
}

impl SolverConfig {
    /// Checks every setting is finite and positive; errors name `file` and
    /// `table.key`.
    pub fn validate(&self, file: &str, table: &str) -> Result<(), ModelError> {
        for (key, v) in [
            ("dt", self.dt),
            ("rtol", self.rtol),
            ("atol", self.atol),
            ("h_max", self.h_max),
            ("output_step", self.output_step),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    file,
                    &format!("{table}.{key}"),
                    v,
                    "must be finite and > 0",
                ));
            }
        }
        Ok(())
    }
}

/// Divergence limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lower corner of the box every cusp must stay in (world, mm).
    pub cusp_box_min: [f64; 3],
    /// Upper corner.
    pub cusp_box_max: [f64; 3],
}

/// The model file (`configs/model/default.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Geometry file, relative to the model file.
    pub geometry: String,
    /// Muscle parameter file, relative to the model file.
    pub muscles: String,
    /// Spike trains to drive.
    pub drive: DriveParams,
    /// Eq. (4): the common parameters of every muscle.
    pub activation: ActivationParams,
    /// Per-muscle changes of `activation` (default none: the seed's one set).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub muscle_activation: BTreeMap<String, ActivationPatch>,
    /// The connective tissues.
    pub tissues: BTreeMap<String, TissueConfig>,
    /// Neuron type -> the muscles it drives.
    pub innervation: BTreeMap<String, Vec<String>>,
    /// External load (default none).
    #[serde(default)]
    pub load: LoadConfig,
    /// Solver settings.
    pub solver: SolverConfig,
    /// Divergence limits.
    pub limits: Limits,
    /// Chewing-analysis thresholds.
    #[serde(default)]
    pub analysis: crate::chewing::AnalysisParams,
}

/// A file name and its text, as handed to the loader.
#[derive(Debug, Clone)]
pub struct Source {
    /// Name used in errors.
    pub name: String,
    /// Contents.
    pub text: String,
}

/// The validated model.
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
    solver: SolverConfig,
    limits: Limits,
    /// Most accepted plus rejected steps of an adaptive run.
    step_budget: u64,
    analysis: crate::chewing::AnalysisParams,
    /// Extra closed criteria (mm) the analysis also measures the forward
    /// movement while closed at (robustness analyses; none by default).
    criteria: Vec<f64>,
    hash: u64,
}

/// Relative tolerance on `l_c0 + l_s0` against the path length at rest.
pub const REST_LENGTH_TOLERANCE: f64 = 1e-9;

impl MillModel {
    /// Loads a model from its file; `resolve(key, name)` reads the file it
    /// names under `key` (`geometry` or `muscles`; the name is relative to
    /// the model file). Every error names the file and the key.
    pub fn load(
        model: &Source,
        resolve: impl Fn(&str, &str) -> Result<Source, ModelError>,
    ) -> Result<Self, ModelError> {
        let cfg: ModelConfig = parse_toml(&model.name, &model.text)?;
        let geo_src = resolve("geometry", &cfg.geometry)?;
        let mus_src = resolve("muscles", &cfg.muscles)?;
        let geo: GeometryConfig = parse_toml(&geo_src.name, &geo_src.text)?;
        let skeleton = Skeleton::new(&geo).map_err(|source| ModelError::Geometry {
            file: geo_src.name.clone(),
            source,
        })?;
        let muscles_cfg: BTreeMap<String, HillParams> = parse_toml(&mus_src.name, &mus_src.text)?;
        Self::build(
            &cfg,
            &model.name,
            skeleton,
            &mus_src.name,
            &muscles_cfg,
            fnv1a(&[&model.text, &geo_src.text, &mus_src.text]),
        )
    }

    fn build(
        cfg: &ModelConfig,
        file: &str,
        skeleton: Skeleton,
        muscles_file: &str,
        muscles_cfg: &BTreeMap<String, HillParams>,
        hash: u64,
    ) -> Result<Self, ModelError> {
        let rest = skeleton.lengths(skeleton.rest());
        if let Some(unknown) = muscles_cfg.keys().find(|k| !MUSCLES.contains(&k.as_str())) {
            return Err(invalid(
                muscles_file,
                unknown,
                "(table)",
                &format!("unknown muscle (expected {})", MUSCLES.join(", ")),
            ));
        }
        let mut params = Vec::with_capacity(N_MUSCLES);
        let mut muscles = Vec::with_capacity(N_MUSCLES);
        for (i, name) in MUSCLES.iter().enumerate() {
            let p = muscles_cfg.get(*name).ok_or_else(|| {
                invalid(
                    muscles_file,
                    name,
                    "(missing)",
                    "every muscle needs a parameter set",
                )
            })?;
            let total = p.rest_fraction * p.l_c0 + p.series.rest_length;
            if !((total - rest[i]).abs() <= REST_LENGTH_TOLERANCE * rest[i]) {
                return Err(invalid(
                    muscles_file,
                    &format!("{name}.rest_fraction * {name}.l_c0 + {name}.series.rest_length"),
                    total,
                    &format!(
                        "must equal the path length at rest, {:?} mm (geometry): regenerate with `cargo xtask scale-muscles`",
                        rest[i]
                    ),
                ));
            }
            muscles.push(p.build().map_err(|source| ModelError::Muscle {
                file: format!("{muscles_file} [{name}]"),
                source,
            })?);
            params.push(*p);
        }
        let count = || invalid(muscles_file, "muscles", "", "wrong count");
        let muscles: [HillMuscle; N_MUSCLES] = muscles.try_into().map_err(|_| count())?;
        let muscle_params: [HillParams; N_MUSCLES] = params.try_into().map_err(|_| count())?;

        if let Some(unknown) = cfg.tissues.keys().find(|k| !TISSUES.contains(&k.as_str())) {
            return Err(invalid(
                file,
                &format!("tissues.{unknown}"),
                "(table)",
                &format!("unknown tissue (expected {})", TISSUES.join(", ")),
            ));
        }
        let mut tissues = Vec::with_capacity(N_TISSUES);
        for (j, name) in TISSUES.iter().enumerate() {
            let t = cfg.tissues.get(*name).ok_or_else(|| {
                invalid(
                    file,
                    &format!("tissues.{name}"),
                    "(missing)",
                    "every tissue needs k1 and k2",
                )
            })?;
            let spring = SpringParams {
                rest_length: rest[N_MUSCLES + j],
                k1: t.k1,
                k2: t.k2,
            };
            tissues.push(
                spring
                    .build_tissue(&format!("tissues.{name}"))
                    .map_err(|source| ModelError::Muscle {
                        file: file.to_owned(),
                        source,
                    })?,
            );
        }
        let tissues: [ConnectiveTissue; N_TISSUES] = tissues
            .try_into()
            .map_err(|_| invalid(file, "tissues", "", "wrong count"))?;

        let mut innervation: [Option<Neuron>; N_MUSCLES] = [None; N_MUSCLES];
        for (neuron, targets) in &cfg.innervation {
            let ni = Neuron::from_name(neuron).ok_or_else(|| {
                invalid(
                    file,
                    &format!("innervation.{neuron}"),
                    neuron,
                    &format!("unknown neuron type (expected {})", NEURONS.join(", ")),
                )
            })?;
            for m in targets {
                let mi = MUSCLES.iter().position(|x| x == m).ok_or_else(|| {
                    invalid(
                        file,
                        &format!("innervation.{neuron}"),
                        m,
                        &format!("unknown muscle (expected {})", MUSCLES.join(", ")),
                    )
                })?;
                if let Some(prev) = innervation[mi] {
                    return Err(invalid(
                        file,
                        &format!("innervation.{neuron}"),
                        m,
                        &format!("muscle already innervated by {}", prev.name()),
                    ));
                }
                innervation[mi] = Some(ni);
            }
        }
        let act_err = |source| ModelError::Activation {
            file: file.to_owned(),
            source,
        };
        if let Some(unknown) = cfg
            .muscle_activation
            .keys()
            .find(|k| !MUSCLES.contains(&k.as_str()))
        {
            return Err(invalid(
                file,
                &format!("muscle_activation.{unknown}"),
                "(table)",
                &format!("unknown muscle (expected {})", MUSCLES.join(", ")),
            ));
        }
        let activation_params: [ActivationParams; N_MUSCLES] = std::array::from_fn(|i| {
            cfg.muscle_activation
                .get(MUSCLES[i])
                .map_or(cfg.activation, |p| cfg.activation.patched(p))
        });
        let activation =
            build_activations(&activation_params, |i, source| ModelError::Activation {
                file: if cfg.muscle_activation.contains_key(MUSCLES[i]) {
                    format!("{file} [muscle_activation.{}]", MUSCLES[i])
                } else {
                    file.to_owned()
                },
                source,
            })?;
        cfg.drive.validate().map_err(act_err)?;
        let load = ExternalLoad::new(cfg.load).map_err(|source| ModelError::Geometry {
            file: file.to_owned(),
            source,
        })?;
        cfg.solver.validate(file, "solver")?;
        let an = &cfg.analysis;
        for (key, v) in [
            ("analysis.closed_gap_change", an.closed_gap_change),
            ("analysis.min_motion", an.min_motion),
            ("analysis.grind_fraction", an.grind_fraction),
            ("analysis.squeeze_phase", an.squeeze_phase),
            ("analysis.sample_step", an.sample_step),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(file, key, v, "must be finite and > 0"));
            }
        }
        let l = &cfg.limits;
        for k in 0..3 {
            if !(l.cusp_box_min[k].is_finite()
                && l.cusp_box_max[k].is_finite()
                && l.cusp_box_min[k] < l.cusp_box_max[k])
            {
                return Err(invalid(
                    file,
                    "limits",
                    format!("{:?} .. {:?}", l.cusp_box_min, l.cusp_box_max),
                    "the box needs finite corners with min < max",
                ));
            }
        }
        Ok(Self {
            skeleton,
            muscles,
            muscle_params,
            tissues,
            activation,
            activation_params,
            modulators: Vec::new(),
            drive: cfg.drive,
            innervation,
            load,
            solver: cfg.solver,
            limits: cfg.limits,
            step_budget: 100_000_000,
            analysis: cfg.analysis,
            criteria: Vec::new(),
            hash,
        })
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The muscles, in [`MUSCLES`] order.
    pub fn muscles(&self) -> &[HillMuscle; N_MUSCLES] {
        &self.muscles
    }

    /// The muscle parameter sets, in [`MUSCLES`] order.
    pub fn muscle_params(&self) -> &[HillParams; N_MUSCLES] {
        &self.muscle_params
    }

    /// The neuromuscular transform of each muscle, in [`MUSCLES`] order.
    pub fn activations(&self) -> &[Activation; N_MUSCLES] {
        &self.activation
    }

    /// The parameters of each muscle's transform, in [`MUSCLES`] order.
    pub fn activation_params(&self) -> &[ActivationParams; N_MUSCLES] {
        &self.activation_params
    }

    /// This model with a modulator acting on its muscles: `action[i]` scales
    /// muscle `i`'s transform ([`Modulation`]). The hash changes with it.
    pub fn modulated(
        &self,
        name: &str,
        action: &[Modulation; N_MUSCLES],
    ) -> Result<Self, ModelError> {
        let params: [ActivationParams; N_MUSCLES] =
            std::array::from_fn(|i| self.activation_params[i].modulated(&action[i]));
        let activation = build_activations(&params, |i, source| ModelError::Activation {
            file: format!("{name} [muscles.{}]", MUSCLES[i]),
            source,
        })?;
        let text = format!("{action:?}");
        let mut modulators = self.modulators.clone();
        modulators.push(name.to_owned());
        Ok(Self {
            activation,
            activation_params: params,
            modulators,
            hash: fnv1a(&[&self.hash.to_string(), name, &text]),
            ..self.clone()
        })
    }

    /// The modulators acting on the muscles (their files), in order applied.
    pub fn modulators(&self) -> &[String] {
        &self.modulators
    }

    /// Spike-to-drive settings.
    pub fn drive_params(&self) -> &DriveParams {
        &self.drive
    }

    /// Solver settings.
    pub fn solver(&self) -> &SolverConfig {
        &self.solver
    }

    /// Replaces the solver settings (CLI overrides).
    pub fn with_solver(mut self, solver: SolverConfig) -> Self {
        self.solver = solver;
        self
    }

    /// Caps the steps (accepted plus rejected) of an adaptive run: a run
    /// that needs more stops, marked incomplete, instead of running on
    /// (default 10^8; see [`crate::limits::Limits::max_steps`]).
    pub fn with_step_budget(mut self, steps: u64) -> Self {
        self.step_budget = steps;
        self
    }

    /// Divergence limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The extra closed criteria of [`Self::with_criteria`], mm.
    pub fn criteria(&self) -> &[f64] {
        &self.criteria
    }

    /// This model, its runs also measuring the forward movement while closed
    /// at each of `criteria` (`closed_gap_change` values, mm): the claim as
    /// a function of its criterion, without rerunning.
    pub fn with_criteria(mut self, criteria: Vec<f64>) -> Self {
        self.criteria = criteria;
        self
    }

    /// Chewing-analysis thresholds.
    pub fn analysis(&self) -> &crate::chewing::AnalysisParams {
        &self.analysis
    }

    /// The lateral gap at rest, mm (twice the left cusp's distance from the midline).
    pub fn rest_gap(&self) -> f64 {
        2.0 * self.skeleton.cusps(self.skeleton.rest()).left.x
    }

    /// The lateral gap below which the teeth count as closed, mm.
    pub fn closed_gap_below(&self) -> f64 {
        self.rest_gap() - self.analysis.closed_gap_change
    }

    /// The external load.
    pub fn external_load(&self) -> &ExternalLoad {
        &self.load
    }

    /// Replaces the external load.
    pub fn with_load(mut self, load: ExternalLoad) -> Self {
        self.load = load;
        self
    }

    /// The motor neuron type driving each muscle.
    pub fn innervation(&self) -> &[Option<Neuron>; N_MUSCLES] {
        &self.innervation
    }

    /// FNV-1a hash of the model, geometry and muscle texts.
    pub fn hash(&self) -> u64 {
        self.hash
    }

    /// The integrator chosen by the solver settings.
    pub fn method(&self) -> Result<AnyMethod, ModelError> {
        let s = &self.solver;
        let err = |source| ModelError::Integrator {
            context: "solver".into(),
            source,
        };
        Ok(match s.integrator {
            IntegratorKind::Rk4 => AnyMethod::Rk4(Rk4::new(s.dt).map_err(err)?),
            IntegratorKind::Rosenbrock => AnyMethod::Rosenbrock(
                Rosenbrock::adaptive(RosenbrockScheme::Ros34pw2, s.rtol, s.atol)
                    .map_err(err)?
                    .with_step_limits(1e-9, s.h_max)
                    .map_err(err)?
                    .with_max_steps(self.step_budget),
            ),
            IntegratorKind::Adaptive => AnyMethod::DormandPrince54(
                DormandPrince54::new(s.rtol, s.atol)
                    .map_err(err)?
                    .with_step_limits(1e-9, s.h_max)
                    .map_err(err)?
                    .with_max_steps(self.step_budget),
            ),
        })
    }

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
    fn tensions(&self, lengths: &Lengths, y: &MillState) -> Lengths {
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
        self.skeleton.generalized_force(&jac, &f)
            + self.skeleton.suspension_force(q)
            + self.load.generalized_force(&self.skeleton, q)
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
        let mut used = [usize::MAX; N_MUSCLES];
        let mut n_used = 0;
        for ni in self.innervation.iter().flatten() {
            if !used[..n_used].contains(&ni.index()) {
                used[n_used] = ni.index();
                n_used += 1;
            }
        }
        MillSystem {
            model: self,
            drives,
            used,
            n_used,
        }
    }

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

impl Observation {
    /// Gap between the two lateral cusps, mm (twice the left cusp's distance from the midline).
    pub fn lateral_gap(&self) -> f64 {
        2.0 * self.lateral.x
    }

    /// CSV header matching [`Observation::write_row`].
    pub fn header() -> String {
        let mut cols: Vec<String> = vec!["t".into()];
        cols.extend(ossicle_kin::math::idx::NAMES.iter().map(|s| s.to_string()));
        cols.extend(
            [
                "medial_y",
                "medial_z",
                "lateral_x",
                "lateral_y",
                "lateral_z",
            ]
            .map(String::from),
        );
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
        for v in self.theta.iter().chain(
            [
                self.medial.y,
                self.medial.z,
                self.lateral.x,
                self.lateral.y,
                self.lateral.z,
            ]
            .iter(),
        ) {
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

/// The model with its motor input: the ODE system that is integrated.
pub struct MillSystem<'a> {
    model: &'a MillModel,
    drives: &'a Drives,
    used: [usize; N_MUSCLES],
    n_used: usize,
}

impl MillSystem<'_> {
    /// The drive of every neuron type at `t` (zero for types no muscle uses).
    #[inline]
    pub fn drive_at(&self, t: f64) -> NeuronRates {
        let mut n = [0.0; N_NEURONS];
        for &k in &self.used[..self.n_used] {
            n[k] = self.drives[k].n(t);
        }
        n
    }
}

impl OdeSystem<N_STATE> for MillSystem<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &MillState) -> MillState {
        self.model.derivative(y, &self.drive_at(t)).0
    }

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
        let f = self
            .model
            .derivative_and_linearization(y, &self.drive_at(t), jac);
        (f, MILL_LINEARIZATION)
    }

    fn controlled(&self) -> usize {
        // The electrical activities reach the mechanics only through the
        // activations (tau_a = 0.2 s), which are controlled; their own local
        // errors at every spike's kink would otherwise set the step.
        E
    }
}

impl MillModel {
    /// The state derivative (eqs. 1-8) for neuron-type drives `n` (in
    /// [`NEURONS`] order), and the path lengths it was computed at.
    #[inline]
    pub fn derivative(&self, y: &MillState, n: &NeuronRates) -> (MillState, Lengths) {
        let q: Config = y.fixed_rows::<DOF>(0).into_owned();
        let (l, jac) = self.skeleton.lengths_and_jacobian(&q);
        let muscles: [MuscleState; N_MUSCLES] =
            std::array::from_fn(|i| self.muscles[i].evaluate(l[i], y[LC + i], y[A + i]));
        (self.assemble(y, n, &q, &l, &jac, &muscles), l)
    }

    /// [`MillModel::derivative`] and [`MillModel::linearization`] at one state,
    /// sharing the kinematics and the muscle evaluations.
    pub fn derivative_and_linearization(
        &self,
        y: &MillState,
        n: &NeuronRates,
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
        self.fill_linearization(&q, &l, &jac, &partials, j);
        self.assemble(y, n, &q, &l, &jac, &states)
    }

    /// Eqs. (1)-(8) from the kinematics and the muscle states at `y`.
    #[inline]
    fn assemble(
        &self,
        y: &MillState,
        n: &NeuronRates,
        q: &Config,
        l: &Lengths,
        jac: &Jacobian,
        muscles: &[MuscleState; N_MUSCLES],
    ) -> MillState {
        let mut dy = MillState::zeros();
        let mut f = Lengths::zeros();
        for (i, st) in muscles.iter().enumerate() {
            f[i] = st.tension;
            dy[LC + i] = -st.shortening_speed;
            let drive = self.innervation[i].map_or(0.0, |k| n[k.index()]);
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
        let total = self.skeleton.generalized_force(jac, &f)
            + self.skeleton.suspension_force(q)
            + self.load.generalized_force(&self.skeleton, q);
        dy.fixed_rows_mut::<DOF>(0)
            .copy_from(&self.skeleton.flow(&total));
        dy
    }
}

/// The shape of [`MillModel::linearization`]: `Theta` dense; each CE length
/// coupled to `Theta` and to its own activation only; each activation to
/// itself only.
pub(crate) const MILL_LINEARIZATION: Linearization = Linearization {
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
        self.fill_linearization(&q, &l, &jac, &partials, j);
    }

    fn fill_linearization(
        &self,
        q: &Config,
        l: &Lengths,
        jac: &Jacobian,
        partials: &[MusclePartials; N_MUSCLES],
        j: &mut nalgebra::SMatrix<f64, N_STATE, N_STATE>,
    ) {
        use ossicle_kin::math::DOF;
        const N: usize = N_STATE;
        let w = j.as_mut_slice(); // column-major: w[row + N col]
        for col in w.chunks_exact_mut(N).take(N_STIFF) {
            col[..N_STIFF].fill(0.0);
        }
        // Path stiffness dF/dl, weighted by multiplicity.
        let mut k = Lengths::zeros();
        let paths = self.skeleton.paths();
        let mobility = self.skeleton.flow(&Config::repeat(1.0));
        for (i, d) in partials.iter().enumerate() {
            k[i] = paths[i].multiplicity * d.tension_dl;
            for c in 0..DOF {
                w[LC + i + N * c] = -d.speed_dl * jac[(i, c)];
                // dTheta/dt = flow(J^T w F), dF_i/dl_c = -dF_i/dl.
                w[c + N * (LC + i)] = -mobility[c] * jac[(i, c)] * k[i];
            }
            w[LC + i + N * (LC + i)] = -d.speed_dlc;
            w[LC + i + N * (A + i)] = -d.speed_da;
            w[A + i + N * (A + i)] = -(1.0 / self.activation[i].tau_a());
        }
        for t in 0..N_TISSUES {
            let i = N_MUSCLES + t;
            k[i] = paths[i].multiplicity * self.tissues[t].spring().stiffness(l[i]);
        }
        let susp = self.skeleton.suspension_stiffness();
        let kj = Jacobian::from_fn(|i, c| k[i] * jac[(i, c)]);
        let mut h = jac.tr_mul(&kj);
        if !matches!(self.load.config(), LoadConfig::None) {
            h += self.load.stiffness(&self.skeleton, q);
        }
        for c in 0..DOF {
            for r in 0..DOF {
                let diag = if r == c { susp[r] } else { 0.0 };
                w[r + N * c] = mobility[r] * (h[(r, c)] + diag);
            }
        }
    }
}

/// Builds every muscle's transform; `err(i, e)` names the failing one.
fn build_activations(
    params: &[ActivationParams; N_MUSCLES],
    err: impl Fn(usize, activation::ActivationError) -> ModelError,
) -> Result<[Activation; N_MUSCLES], ModelError> {
    let mut out = [params[0].build().map_err(|e| err(0, e))?; N_MUSCLES];
    for (i, p) in params.iter().enumerate().skip(1) {
        out[i] = p.build().map_err(|e| err(i, e))?;
    }
    Ok(out)
}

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
    if let Some(unknown) = table.keys().find(|k| !MUSCLES.contains(&k.as_str())) {
        return Err(invalid(table_file, unknown, "(table)", "unknown muscle"));
    }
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
        if !(e.thickness.is_finite() && e.thickness > 0.0) {
            return Err(invalid(
                table_file,
                &format!("{name}.thickness"),
                e.thickness,
                "must be finite and > 0",
            ));
        }
        out.insert(name.to_string(), scaling::scale(gm1, rest[i], e.thickness));
    }
    Ok(out)
}
