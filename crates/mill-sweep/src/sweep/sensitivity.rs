//! Local sensitivities at a sweep's base point (`cargo xtask sensitivity`).

use super::*;

/// The metrics whose sensitivities are reported.
pub const SENSITIVITY_METRICS: [&str; 4] = [
    "forward_excursion",
    "gap_closed",
    "closure_phase",
    "forward_while_closed",
];

/// One parameter's sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// Config path.
    pub path: String,
    /// Base value.
    pub base: f64,
    /// `(dm/m)/(dp/p)` for each of [`SENSITIVITY_METRICS`].
    pub values: Vec<f64>,
}

/// `spec` with the model's RK4 step where it names no solver: central
/// differences need metrics smooth in the parameters, and an adaptive
/// method's step sequence moves with them (a tolerance's worth of noise in
/// each difference). A `[solver]` table is kept as the user wrote it.
fn fixed_step(spec: &SweepSpec, base: &BaseConfigs) -> Result<SweepSpec, SweepError> {
    let mut spec = spec.clone();
    if spec.solver.is_none() {
        let (_, cfg) = base_model(&spec, base)?;
        spec.solver = Some(SolverConfig {
            integrator: IntegratorKind::Rk4,
            ..cfg.solver
        });
    }
    Ok(spec)
}

/// Local sensitivities at the base point: for each parameter `p`, central
/// differences at `p (1 +- rel_step)`, normalised as `(dm / m) / (dp / p)`
/// (an elasticity: 1 means a 1 % change of the parameter changes the metric
/// by 1 %). Rows in parameter order: (path, base value, one value per
/// [`SENSITIVITY_METRICS`]). Points are run in parallel, with the sweep's
/// `[solver]` or else RK4 at the model's `dt` (fixed steps).
pub fn sensitivity(
    spec: &SweepSpec,
    base: &BaseConfigs,
    rel_step: f64,
) -> Result<Vec<Sensitivity>, SweepError> {
    use rayon::prelude::*;
    if !(rel_step.is_finite() && rel_step > 0.0 && rel_step <= 0.5) {
        return Err(invalid(
            "--step",
            "step",
            rel_step,
            "the relative step of the central differences must lie in (0, 0.5] (e.g. 0.01)",
        )
        .into());
    }
    let spec = &fixed_step(spec, base)?;
    let b = base_values(spec, base)?;
    // Every run first: the base, then each parameter up and down (in lanes
    // where they can share them: the outcomes are the runs' own).
    let points: Vec<Vec<f64>> = std::iter::once(b.clone())
        .chain((0..b.len()).flat_map(|i| {
            let mut up = b.clone();
            let mut down = b.clone();
            up[i] = b[i] * (1.0 + rel_step);
            down[i] = b[i] * (1.0 - rel_step);
            [up, down]
        }))
        .collect();
    let lanes = lanes_pay(spec, base);
    let outcomes: Vec<Result<RunOutcome, SweepError>> = points
        .par_chunks(LANES)
        .flat_map_iter(|group| {
            let group: Vec<&[f64]> = group.iter().map(Vec::as_slice).collect();
            simulate_points(spec, base, &group, lanes)
        })
        .collect();
    // The metrics of run `k`; `moved`: which parameter was moved, for the message.
    let metric = |k: usize, moved: Option<usize>| -> Result<Vec<f64>, SweepError> {
        let values = &points[k];
        let at = || match moved {
            Some(i) => format!(
                "the run with {} = {:?} (base {:?} {} {rel_step:?} of it)",
                spec.parameters[i].path,
                values[i],
                b[i],
                if values[i] > b[i] { "plus" } else { "minus" }
            ),
            None => "the run at the base values".to_owned(),
        };
        let fail = |why: String| SweepError::Sensitivity {
            path: moved.map_or("base".into(), |i| spec.parameters[i].path.clone()),
            value: moved.map_or(String::new(), |i| format!("{:?}", values[i])),
            rule: format!("{} {why}", at()),
        };
        let cols = outcomes[k].as_ref().map(metric_columns).map_err(|e| {
            fail(format!(
                "cannot be set up ({e}); a smaller --step may keep it valid"
            ))
        })?;
        // cols follow METRICS: forward_excursion 2, gap_closed 4, closure_phase 5, forward_while_closed 6
        if !cols[METRICS.len() - 1].is_empty() {
            return Err(fail(format!(
                "{}; no difference can be taken",
                cols[METRICS.len() - 1]
            )));
        }
        if cols[2].is_empty() {
            return Err(fail(
                "has no steady cycle; no difference can be taken".into(),
            ));
        }
        Ok([2usize, 4, 5, 6]
            .iter()
            .map(|&k| cols[k].parse::<f64>().unwrap_or(f64::NAN))
            .collect())
    };
    let m0 = metric(0, None)?;
    let rows: Vec<Result<Sensitivity, SweepError>> = spec
        .parameters
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let (mu, md) = (metric(1 + 2 * i, Some(i))?, metric(2 + 2 * i, Some(i))?);
            let s = (0..m0.len())
                .map(|k| {
                    let dm = (mu[k] - md[k]) / (2.0 * rel_step);
                    if m0[k].abs() > 1e-12 { dm / m0[k] } else { dm }
                })
                .collect();
            Ok(Sensitivity {
                path: p.path.clone(),
                base: b[i],
                values: s,
            })
        })
        .collect();
    rows.into_iter().collect()
}
