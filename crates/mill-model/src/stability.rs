//! How stiff the mill is along a run, and whether a fixed step is inside
//! its method's stability region.
//!
//! The linearisation (`MillModel::linearization`) is block triangular: the
//! electrical activities (and facilitation) are driven by `n(t)` and
//! themselves only, and feed the activations, while nothing feeds back into
//! them. So its eigenvalues are those of the stiff block (Theta, the CE
//! lengths, the activations: the first [`N_STIFF`] components) and those of
//! the transform's own states, whose rates are `1 / tau_e`-like (tens per
//! second, never near a step's limit). The stiffest modes are the CE
//! lengths' self-rates `d(dl_c/dt)/dl_c = -dv_c/dl_c` (the series-elastic
//! stiffness over the force-velocity slope), cheap to read from the
//! muscles' partials at every output row; the stiff block's eigenvalues are
//! computed where those peak.

use crate::model::{A, LC, MUSCLES, MillModel, MillState, N_MUSCLES, N_STATE, N_STIFF};
use nalgebra::{Complex, DMatrix};
use ossicle_kin::{DOF, Lengths};

/// RK4's stability limit on the negative real axis: `|R(-x)| = 1` at
/// `x = 2.785 293...`.
pub const RK4_REAL_LIMIT: f64 = 2.785_293_563_405_281;

/// RK4's amplification factor `R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24` for
/// `z = lambda h`: a mode grows from step to step where `|R(z)| > 1`.
pub fn rk4_amplification(z: Complex<f64>) -> f64 {
    let one = Complex::new(1.0, 0.0);
    (one + z * (one + z * (one / 2.0 + z * (one / 6.0 + z / 24.0)))).norm()
}

/// Each muscle's CE self-rate at `y` (path lengths `l` there):
/// `d(dl_c/dt)/dl_c`, 1/s (negative where the CE relaxes), the diagonal of
/// the linearisation's CE block.
pub fn ce_rates(model: &MillModel, y: &MillState, l: &Lengths) -> [f64; N_MUSCLES] {
    std::array::from_fn(|i| {
        let (_, p) = model.muscles()[i].evaluate_with_partials(l[i], y[LC + i], y[A + i]);
        -p.speed_dlc
    })
}

/// The most QR sweeps the eigenvalue solve may take. nalgebra's defaults
/// (deflation below machine epsilon, absolute, and no limit) looped for
/// ever on the stiffest state of a Rosenbrock run of the spontaneous rhythm,
/// whose entries are thousands per second; with [`SCHUR_EPS`] it converges.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// The Schur iteration's deflation threshold (absolute, 1/s): 1e-13 of the
/// stiff block's largest rates.
pub const SCHUR_EPS: f64 = 1e-10;

/// The eigenvalues of the linearisation's stiff block at `y`, 1/s; `None`
/// when the Schur iteration does not converge within
/// [`MAX_SCHUR_ITERATIONS`].
pub fn stiff_eigenvalues(model: &MillModel, y: &MillState) -> Option<Vec<Complex<f64>>> {
    let mut j = nalgebra::SMatrix::<f64, N_STATE, N_STATE>::zeros();
    model.linearization(y, &mut j);
    let block = DMatrix::from_fn(N_STIFF, N_STIFF, |r, c| j[(r, c)]);
    if block.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = block.try_schur(SCHUR_EPS, MAX_SCHUR_ITERATIONS)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// The stiffest point of a run, as run.json records it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stiffness {
    /// When the CE self-rates peaked, s: sampled at the output rows, so the
    /// record is a lower bound on the run's stiffest point (rows every step,
    /// `--output-step` = `--dt`, sample every state RK4 visits).
    pub t: f64,
    /// The muscle whose CE rate it was.
    pub muscle: String,
    /// Its CE self-rate's size there, 1/s.
    pub ce_rate_per_s: f64,
    /// The largest eigenvalue size of the stiff block there, 1/s (the CE
    /// rate where the eigenvalue solve did not converge).
    pub max_eigenvalue_per_s: f64,
    /// A fixed-step method's step, s (`None` for adaptive methods, whose
    /// step the error control sets, and for the linearly implicit one,
    /// which has no stability limit on these modes).
    pub step_s: Option<f64>,
    /// `max |lambda| h` there (`None` without a fixed step).
    pub lambda_h: Option<f64>,
    /// RK4's largest amplification `|R(lambda h)|` over those eigenvalues
    /// with a negative real part (`None` without a fixed RK4 step): above 1,
    /// the step is outside the stability region there and a mode that decays
    /// in the model grows in the run instead.
    pub rk4_amplification: Option<f64>,
}

impl Stiffness {
    /// The stiffest point at the state `y` of time `t`, for a fixed RK4 step
    /// `rk4_step` (`None`: another method).
    pub fn at(model: &MillModel, t: f64, y: &MillState, rk4_step: Option<f64>) -> Self {
        let q = y.fixed_rows::<DOF>(0).into_owned();
        let rates = ce_rates(model, y, &model.skeleton().lengths(&q));
        let (k, rate) = rates
            .iter()
            .enumerate()
            .map(|(k, r)| (k, r.abs()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        // Without converged eigenvalues, the CE rate (the diagonal) stands
        // in for the stiffest one: the CE mode is that within 2 % where
        // both are known (tests).
        let eig = stiff_eigenvalues(model, y).unwrap_or_else(|| vec![Complex::new(-rate, 0.0)]);
        let max = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
        Self {
            t,
            muscle: MUSCLES[k].to_owned(),
            ce_rate_per_s: rate,
            max_eigenvalue_per_s: max,
            step_s: rk4_step,
            lambda_h: rk4_step.map(|h| max * h),
            // Over the modes that decay: one that grows in the model itself
            // (Re lambda >= 0) grows under any step, and is not the step's.
            rk4_amplification: rk4_step.map(|h| {
                eig.iter()
                    .filter(|z| z.re < 0.0)
                    .map(|z| rk4_amplification(z * h))
                    .fold(0.0, f64::max)
            }),
        }
    }

    /// Whether the fixed step was outside RK4's stability region there.
    pub fn unstable(&self) -> bool {
        self.rk4_amplification.is_some_and(|r| r > 1.0)
    }

    /// The warning for run `run` when [`Stiffness::unstable`]; `switch` and
    /// `smaller_dt` say how the caller changes the method and the step
    /// (`--integrator rosenbrock`, `--dt`; `integrator="rosenbrock"`, `dt=`).
    pub fn warning(&self, run: &str, switch: &str, smaller_dt: &str) -> Option<String> {
        let (Some(h), Some(lh), Some(r)) = (self.step_s, self.lambda_h, self.rk4_amplification)
        else {
            return None;
        };
        (r > 1.0).then(|| {
            format!(
                "{run}: RK4's step of {h} s is outside its stability region at t = {} s ({}'s \
                 CE, |lambda| h = {lh:.2}; amplification {r:.2} per step > 1): the stiffest \
                 mode grows there instead of decaying; rerun with {switch} or a smaller \
                 {smaller_dt} (run.json: stiffness; docs/model.md)",
                // To the microsecond: the output grid's sums print as 5.5600000000000005.
                (self.t * 1e6).round() / 1e6,
                self.muscle
            )
        })
    }
}
