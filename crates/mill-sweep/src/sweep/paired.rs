//! Paired sweeps (`compare`): both patterns run with one model per point,
//! a failed pair retried down a ladder of solver settings, and the claim's
//! columns (its effect, whether it holds, at each extra criterion).

use super::{BaseConfigs, Claim, SweepSpec, outcome_columns, point_model, run_pattern};
use crate::SweepError;
use mill_model::model::{SolverConfig, Source};
use mill_sim::simulate::RunOutcome;

/// The columns a paired sweep adds after both patterns' metrics: the claim
/// metric's difference (second minus first, in its unit), that difference
/// relative to the first (both empty when either run failed or has no
/// steady cycle), whether the claim holds (both runs chew and the
/// difference exceeds `min_relative` of the first's value), and the solver
/// setting both runs were settled at ([`retry_ladder`]). Then, per
/// [`Claim::criteria`], `effect@<c>` and `holds@<c>`.
pub const PAIR_METRICS: [&str; 4] = ["effect", "relative_effect", "holds", "solver"];

/// Most extra closed criteria of a claim.
pub const MAX_CRITERIA: usize = 32;

/// The solver settings a paired run is tried at, in order, until neither
/// pattern's run fails: the sweep's own, then an adaptive solver at a
/// quarter and a twentieth of its tolerances, then RK4 at a quarter of its
/// step and at most 0.25 ms; RK4 alone, then at a quarter of its step. A
/// failure at every setting is the model's (the parameters break the mill);
/// one that vanishes at a tighter setting was the solver's.
pub fn retry_ladder(s: SolverConfig) -> Vec<SolverConfig> {
    let tighter = |k: f64| SolverConfig {
        rtol: s.rtol / k,
        atol: s.atol / k,
        ..s
    };
    let rk4 = SolverConfig {
        integrator: mill_model::model::IntegratorKind::Rk4,
        dt: (s.dt / 4.0).min(2.5e-4),
        ..s
    };
    match s.integrator {
        mill_model::model::IntegratorKind::Rk4 => vec![s, rk4],
        _ => vec![s, tighter(4.0), tighter(20.0), rk4],
    }
}

/// A solver setting as the `solver` column names it: `rosenbrock 2e-4`
/// (the relative tolerance), `rk4 2.5e-4` (the step, s).
pub fn solver_label(s: &SolverConfig) -> String {
    match s.integrator {
        mill_model::model::IntegratorKind::Rk4 => format!("rk4 {:e}", s.dt),
        mill_model::model::IntegratorKind::Adaptive => format!("adaptive {:e}", s.rtol),
        mill_model::model::IntegratorKind::Rosenbrock => format!("rosenbrock {:e}", s.rtol),
    }
}

/// The value of a [`CLAIM_METRICS`] metric in a summary.
fn claim_value(s: &chewing::ChewingSummary, metric: &str) -> f64 {
    match metric {
        "forward_excursion" => s.forward_excursion,
        "gap_open" => s.gap_open,
        "gap_closed" => s.gap_closed,
        "closure_phase" => s.closure_phase,
        _ => s.forward_while_closed,
    }
}

/// The columns of a paired run: both patterns' [`METRICS`] with one model,
/// then [`PAIR_METRICS`].
pub(super) fn paired_columns(
    spec: &SweepSpec,
    base: &BaseConfigs,
    values: &[f64],
    patterns: [&Source; 2],
) -> Vec<String> {
    let claim = spec.claim();
    let empty_pair = |cols: &mut Vec<String>, solver: String| {
        cols.extend([String::new(), String::new(), "false".to_owned(), solver]);
        for _ in &claim.criteria {
            cols.extend([String::new(), "false".to_owned()]);
        }
    };
    let (model, cfg) = match point_model(spec, base, &spec.overrides(values)) {
        Ok((m, cfg)) => (m, cfg.with_criteria(claim.criteria.clone())),
        Err(e) => {
            let mut cols = outcome_columns(&Err(e));
            cols.extend(cols.clone());
            empty_pair(&mut cols, String::new());
            return cols;
        }
    };
    let failed =
        |o: &Result<RunOutcome, SweepError>| o.as_ref().map_or(true, |o| o.divergence.is_some());
    // The sweep's own setting, then down the ladder while a run fails.
    let mut solver = cfg.solver;
    let mut outs = patterns.map(|p| run_pattern(spec, &model, &cfg, p, None));
    if spec.retry {
        for tighter in retry_ladder(solver).into_iter().skip(1) {
            if !outs.iter().any(failed) {
                break;
            }
            let c = cfg.clone().with_solver(tighter);
            (solver, outs) = (
                tighter,
                patterns.map(|p| run_pattern(spec, &model, &c, p, None)),
            );
        }
    }
    let mut cols: Vec<String> = outs.iter().flat_map(outcome_columns).collect();
    fn chewing(o: &Result<RunOutcome, SweepError>) -> Option<&RunOutcome> {
        o.as_ref()
            .ok()
            .filter(|o| o.divergence.is_none() && o.summary.cycles > 0)
    }
    let (Some(a), Some(b)) = (chewing(&outs[0]), chewing(&outs[1])) else {
        // No chewing, or a failed run: the result is not reproduced.
        empty_pair(&mut cols, solver_label(&solver));
        return cols;
    };
    let (va, vb) = (
        claim_value(&a.summary, &claim.metric),
        claim_value(&b.summary, &claim.metric),
    );
    let effect = vb - va;
    let relative = effect / va.abs();
    cols.push(format!("{effect:?}"));
    cols.push(if relative.is_finite() {
        format!("{relative:?}")
    } else {
        String::new()
    });
    cols.push(claim.holds(va, vb).to_string());
    cols.push(solver_label(&solver));
    for (va, vb) in a.at_criteria.iter().zip(&b.at_criteria) {
        cols.push(format!("{:?}", vb - va));
        cols.push(claim.holds(*va, *vb).to_string());
    }
    cols
}

impl Claim {
    /// Whether the claim holds between the first pattern's value `a` and
    /// the second's `b`: `b - a > min_relative |a|`.
    pub fn holds(&self, a: f64, b: f64) -> bool {
        b - a > self.min_relative * a.abs()
    }
}
