//! The uncertainty beyond sampling (`cargo xtask robustness check`): the
//! solver's near the threshold, and the ranges' own.

use super::{Columns, Robustness, Sample, fields};
use crate::SweepError;
use crate::sweep::{Plan, Scale, SweepSpec};

/// The same analysis with every range scaled by `k` about its middle on its
/// own scale (a log range's log-width, a linear one's width), with
/// `samples` samples, named `<name>-ranges-x<k>`: how much the fraction
/// owes to the ranges chosen. `spec` is a resolved one ([`Plan::spec`]).
pub fn ranges_scaled(spec: &SweepSpec, k: f64, samples: usize) -> Result<SweepSpec, SweepError> {
    mill_model::config::positive("ranges", "scale", k, "")?;
    let mut out = spec.clone();
    out.name = format!("{}-ranges-x{k}", spec.name);
    out.samples = Some(samples);
    for p in &mut out.parameters {
        let Some([lo, hi]) = p.range else {
            continue;
        };
        p.range = Some(match p.scale() {
            Scale::Log => {
                let (mid, half) = ((lo * hi).sqrt(), (hi / lo).sqrt().powf(k));
                [mid / half, mid * half]
            }
            Scale::Linear => {
                let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo) * k);
                [mid - half, mid + half]
            }
        });
    }
    Ok(out)
}

/// How many decided samples near the threshold change `holds` when their
/// pair is run again at a tight solver setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverCheck {
    /// Samples with |relative effect| below this were checked.
    pub band: f64,
    /// The tight setting ([`crate::sweep::solver_label`]).
    pub solver: String,
    /// Samples checked.
    pub checked: usize,
    /// Of them, holding at the sweep's setting and at the tight one.
    pub held: [usize; 2],
    /// Of them, those whose `holds` differs between the two.
    pub changed: usize,
    /// Of them, those that failed at the tight setting (at every rung of its
    /// own retry ladder).
    pub failed: usize,
}

/// Runs every decided sample of `r` whose |relative effect| is below
/// `band` again at a twentieth of the sweep's tolerances (the third rung of
/// [`crate::sweep::retry_ladder`]) and counts how many change `holds`: the
/// solver's share of the uncertainty, where it can matter. `progress`
/// receives (done, total).
pub fn solver_check(
    plan: &Plan,
    r: &Robustness,
    band: f64,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<SolverCheck, SweepError> {
    use rayon::prelude::*;
    let ladder = crate::sweep::retry_ladder(plan.solver()?);
    let tight = ladder.get(2).copied().unwrap_or(ladder[ladder.len() - 1]);
    let mut spec = plan.spec.clone();
    spec.solver = Some(tight);
    let cols = Columns::of(&plan.spec.name, plan, &r.labels)?;
    let near: Vec<&Sample> = r
        .decided
        .iter()
        .filter(|s| s.relative.abs() < band)
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let again: Vec<Option<bool>> = near
        .par_iter()
        .map(|s| {
            let row = crate::sweep::run_point(&spec, &plan.base, s.run, &s.values);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, near.len());
            cols.sample(s.run, &s.values, &fields(&row))
                .ok()
                .map(|t| t.holds)
        })
        .collect();
    let mut out = SolverCheck {
        band,
        solver: crate::sweep::solver_label(&tight),
        checked: near.len(),
        held: [0, 0],
        changed: 0,
        failed: 0,
    };
    for (s, a) in near.iter().zip(&again) {
        out.held[0] += usize::from(s.holds);
        match a {
            Some(h) => {
                out.held[1] += usize::from(*h);
                out.changed += usize::from(*h != s.holds);
            }
            None => {
                out.failed += 1;
                out.changed += usize::from(s.holds);
            }
        }
    }
    Ok(out)
}
