//! The report of an inference: what was inferred from what, each
//! unknown's posterior against its prior, which the data decide, and the
//! strong correlations.

use crate::{InferSpec, Outcome};
use inference::stats::{Marginal, summarise};
use std::fmt::Write;

/// An unknown is "decided" when its 90 % interval is at most this fraction
/// of the prior's (on the prior's scale); assumed, a reading aid only.
pub const DECIDED_BELOW: f64 = 0.5;

/// Correlations at least this strong are listed; assumed.
pub const STRONG_CORRELATION: f64 = 0.5;

/// The numbers of a report.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Each unknown's posterior (SMC), in the file's order.
    pub marginals: Vec<Marginal>,
    /// Posterior correlations on the priors' scales.
    pub correlations: Vec<Vec<f64>>,
    /// The report as text (Markdown).
    pub text: String,
}

/// The report of `outcome` for `spec`.
pub fn report(spec: &InferSpec, outcome: &Outcome) -> Report {
    let mut t = String::new();
    let _ = writeln!(t, "# Inference `{}`\n", spec.runs.name);
    let _ = writeln!(
        t,
        "Target: {} ({} times from {} to {} s, columns {}; noise {} mm, SYNTHETIC unless the file says otherwise).",
        spec.target_file,
        spec.target.t.len(),
        spec.target.t.first().copied().unwrap_or(0.0),
        spec.target.t.last().copied().unwrap_or(0.0),
        spec.target
            .columns
            .iter()
            .map(|&c| mill_model::model::CUSP_COLUMNS[c])
            .collect::<Vec<_>>()
            .join(", "),
        spec.target.noise_mm,
    );
    let _ = writeln!(
        t,
        "Runs: pattern `{}`, {} s each; fingerprint {}.\n",
        spec.runs.pattern.as_deref().unwrap_or("?"),
        spec.runs.duration,
        spec.fingerprint
    );
    match outcome {
        Outcome::Posterior(st) => {
            let samples = st.samples();
            let (marginals, corr) = summarise(&spec.priors, &samples);
            let _ = writeln!(
                t,
                "Posterior by tempered SMC: {} particles, {} stages, {} simulations ({} failed to run); log evidence {:.3}.\n",
                st.unit.len(),
                st.stage,
                st.simulations,
                st.failed,
                st.log_evidence
            );
            let _ = writeln!(
                t,
                "| unknown | prior | scale | base | median | 90 % interval | interval / prior | decided |"
            );
            let _ = writeln!(t, "|---|---|---|---|---|---|---|---|");
            for ((m, p), b) in marginals.iter().zip(&spec.priors).zip(&spec.base_values) {
                let _ = writeln!(
                    t,
                    "| {} | [{}, {}] | {:?} | {} | {:.4} | [{:.4}, {:.4}] | {:.2} | {} |",
                    m.name,
                    p.lower,
                    p.upper,
                    p.scale,
                    b,
                    m.median,
                    m.q05,
                    m.q95,
                    m.shrinkage,
                    if m.shrinkage <= DECIDED_BELOW {
                        "yes"
                    } else {
                        "no"
                    }
                );
            }
            let d = spec.priors.len();
            let mut strong = Vec::new();
            for i in 0..d {
                for j in i + 1..d {
                    let c = corr[(i, j)];
                    if c.abs() >= STRONG_CORRELATION {
                        strong.push(format!(
                            "{} ~ {}: {c:+.2}",
                            spec.priors[i].name, spec.priors[j].name
                        ));
                    }
                }
            }
            let _ = writeln!(
                t,
                "\nStrong posterior correlations (|r| >= {STRONG_CORRELATION}, on the priors' scales): {}",
                if strong.is_empty() {
                    "none".to_owned()
                } else {
                    strong.join("; ")
                }
            );
            let _ = writeln!(
                t,
                "\n| stage | temperature | ESS | acceptance | moves | simulations |"
            );
            let _ = writeln!(t, "|---|---|---|---|---|---|");
            for (k, s) in st.stages.iter().enumerate() {
                let _ = writeln!(
                    t,
                    "| {} | {:.5} | {:.0} | {:.2} | {} | {} |",
                    k + 1,
                    s.beta,
                    s.ess,
                    s.acceptance,
                    s.moves,
                    s.simulations
                );
            }
            Report {
                correlations: (0..d)
                    .map(|i| (0..d).map(|j| corr[(i, j)]).collect())
                    .collect(),
                marginals,
                text: t,
            }
        }
        Outcome::Point(r) => {
            let _ = writeln!(
                t,
                "Best point by CMA-ES: {} evaluations ({} failed to run), {} searches; minus log likelihood {:.4}.\n",
                r.evaluations,
                r.failed,
                r.searches.len(),
                r.cost
            );
            let _ = writeln!(t, "| unknown | prior | base | best |");
            let _ = writeln!(t, "|---|---|---|---|");
            for ((p, v), b) in spec.priors.iter().zip(&r.best).zip(&spec.base_values) {
                let _ = writeln!(
                    t,
                    "| {} | [{}, {}] | {} | {:.6} |",
                    p.name, p.lower, p.upper, b, v
                );
            }
            Report {
                marginals: Vec::new(),
                correlations: Vec::new(),
                text: t,
            }
        }
    }
}
