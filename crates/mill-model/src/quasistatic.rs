//! The quasi-static check: how far the gradient flow of eq. (8) lags the true
//! equilibrium of eq. (6), `J^T F_m + K (Theta - Theta_rest) + T_e = 0`, with
//! the CE lengths (and so the muscle forces' dependence on them) frozen.

use crate::ModelError;
use crate::model::{MillModel, MillState};
use nalgebra::SMatrix;
use ossicle_kin::{Config, DOF};

/// Newton's method on the total generalised force at frozen CE lengths,
/// from `q0`; the Hessian by central differences of the force, the linear
/// solve by LU (nalgebra). Returns the equilibrium configuration.
pub fn equilibrium(model: &MillModel, q0: &Config, y: &MillState) -> Result<Config, ModelError> {
    let mut q = *q0;
    let tol = 1e-9;
    for _ in 0..30 {
        let f = model.total_force(&q, y);
        if f.amax() < tol {
            return Ok(q);
        }
        let mut hess = SMatrix::<f64, 10, 10>::zeros();
        for k in 0..10 {
            let h = 1e-7 * (1.0 + q[k].abs());
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            hess.set_column(
                k,
                &((model.total_force(&qp, y) - model.total_force(&qm, y)) / (2.0 * h)),
            );
        }
        let step = hess.lu().solve(&f).ok_or_else(|| ModelError::Invalid {
            file: "quasi-static check".into(),
            key: "hessian".into(),
            value: format!("{:?}", q.as_slice()),
            rule: "the stiffness matrix is singular at this configuration".into(),
        })?;
        // Damped: never move more than 0.1 mm or 0.1 rad in one step.
        let size = step.amax();
        q -= step * if size > 0.1 { 0.1 / size } else { 1.0 };
    }
    let f = model.total_force(&q, y);
    if f.amax() < 1e-6 {
        Ok(q)
    } else {
        Err(ModelError::Invalid {
            file: "quasi-static check".into(),
            key: "newton".into(),
            value: format!("{:e}", f.amax()),
            rule: "did not converge in 30 iterations".into(),
        })
    }
}

/// Distance (mm) between the cusps at `q` and at the frozen-CE equilibrium:
/// the larger of the medial and the lateral cusp's.
pub fn lag(model: &MillModel, y: &MillState) -> Result<f64, ModelError> {
    let q: Config = y.fixed_rows::<DOF>(0).into_owned();
    let qe = equilibrium(model, &q, y)?;
    let (a, b) = (model.skeleton().cusps(&q), model.skeleton().cusps(&qe));
    Ok((a.medial - b.medial).norm().max((a.left - b.left).norm()))
}
