//! The report of an inference: what was inferred from what, each
//! unknown's posterior against its prior, which the data decide, and the
//! strong correlations.

use crate::{InferSpec, Outcome, Predictive, Target};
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
    match &spec.target {
        Target::Trajectory(tr) => {
            let _ = writeln!(
                t,
                "Target: {} ({} times from {} to {} s, columns {}; noise {} {}; {}).",
                spec.target_file,
                tr.t.len(),
                tr.t.first().copied().unwrap_or(0.0),
                tr.t.last().copied().unwrap_or(0.0),
                tr.column_names().join(", "),
                tr.noise,
                match &tr.camera {
                    None => "mm".to_owned(),
                    Some(c) => format!(
                        "image units; a {} view, its scale and offsets inferred as the camera.* unknowns",
                        c.view
                    ),
                },
                if tr.synthetic {
                    "SYNTHETIC, its comments say"
                } else {
                    "an observation: its comments do not say SYNTHETIC"
                },
            );
        }
        Target::Chewing(c) => {
            let _ = writeln!(
                t,
                "Target: a chewing stated in {}: {} (steady cycles: all but the first).",
                spec.target_file,
                c.describe()
            );
        }
    }
    let _ = writeln!(
        t,
        "Runs: pattern `{}`, {} s each; fingerprint {}.\n",
        spec.runs.pattern.as_deref().unwrap_or("?"),
        spec.runs.duration,
        spec.fingerprint
    );
    match outcome {
        Outcome::Posterior(st) => {
            let _ = writeln!(
                t,
                "Posterior by tempered SMC: {} particles, {} stages, {} simulations ({} failed to run); log evidence {:.3}.\n",
                st.unit.len(),
                st.stage,
                st.simulations,
                st.failed,
                st.log_evidence
            );
            let rep = population(spec, &st.samples(), t);
            let mut t = rep.text;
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
            Report { text: t, ..rep }
        }
        Outcome::Compatible(st) => {
            let _ = writeln!(
                t,
                "Compatible set by ABC-SMC: {} particles, {} stages, {} simulations ({} failed to run); \
                 tolerance reached {:.4} (1: every tolerance met). Share of the prior's volume compatible with the target: about {:.3} (log {:.3}).\n",
                st.unit.len(),
                st.stage,
                st.simulations,
                st.failed,
                st.tolerance(),
                st.log_compatible.exp(),
                st.log_compatible
            );
            let rep = population(spec, &st.samples(), t);
            let mut t = rep.text;
            let _ = writeln!(
                t,
                "\n| stage | tolerance | alive | acceptance | moves | simulations |"
            );
            let _ = writeln!(t, "|---|---|---|---|---|---|");
            for (k, s) in st.stages.iter().enumerate() {
                let _ = writeln!(
                    t,
                    "| {} | {:.4} | {:.2} | {:.2} | {} | {} |",
                    k + 1,
                    s.epsilon,
                    s.alive,
                    s.acceptance,
                    s.moves,
                    s.simulations
                );
            }
            Report { text: t, ..rep }
        }
        Outcome::Point(r) => {
            let _ = writeln!(
                t,
                "Best point by CMA-ES: {} evaluations ({} failed to run), {} searches; {} {:.4}.\n",
                r.evaluations,
                r.failed,
                r.searches.len(),
                match spec.target {
                    Target::Trajectory(_) => "minus log likelihood",
                    Target::Chewing(_) => "distance from the target (1: within its tolerances)",
                },
                r.cost
            );
            let _ = writeln!(t, "| unknown | prior | base | best |");
            let _ = writeln!(t, "|---|---|---|---|");
            for ((p, v), b) in spec.priors.iter().zip(&r.best).zip(&spec.base_values) {
                let _ = writeln!(
                    t,
                    "| {} | [{}, {}] | {} | {:.6} |",
                    p.name,
                    short(p.lower),
                    short(p.upper),
                    base(*b),
                    v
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

/// The marginals table and the strong correlations of equally weighted
/// `samples`, appended to `t`.
fn population(spec: &InferSpec, samples: &[Vec<f64>], mut t: String) -> Report {
    let (marginals, corr) = summarise(&spec.priors, samples);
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
            short(p.lower),
            short(p.upper),
            p.scale,
            base(*b),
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
        "\nStrong correlations (|r| >= {STRONG_CORRELATION}, on the priors' scales): {}",
        if strong.is_empty() {
            "none".to_owned()
        } else {
            strong.join("; ")
        }
    );
    Report {
        correlations: (0..d)
            .map(|i| (0..d).map(|j| corr[(i, j)]).collect())
            .collect(),
        marginals,
        text: t,
    }
}

/// The chewing of the predictive draws, as text: each metric's median and
/// 90 % range over the draws that ran, and how many draws' steady cycles
/// are mostly of each class.
pub fn predictive_chewing(p: &Predictive) -> String {
    use inference::stats::quantile;
    let mut t = String::new();
    let n = p.summaries.len();
    let _ = writeln!(
        t,
        "\nPredictive chewing over {} draws ({} failed or stopped early):\n",
        p.draws.0, p.draws.1
    );
    let _ = writeln!(t, "| metric | median | 90 % range |");
    let _ = writeln!(t, "|---|---|---|");
    let chewed: Vec<&chewing::ChewingSummary> =
        p.summaries.iter().filter(|s| s.cycles > 0).collect();
    for (k, (name, unit)) in crate::chewing::METRICS.iter().enumerate() {
        let v: Vec<f64> = chewed.iter().map(|s| crate::chewing::means(s)[k]).collect();
        let _ = writeln!(
            t,
            "| {name} ({unit}) | {:.4} | [{:.4}, {:.4}] |",
            quantile(&v, 0.5),
            quantile(&v, 0.05),
            quantile(&v, 0.95)
        );
    }
    let count = |c: &str| chewed.iter().filter(|s| s.class() == Some(c)).count();
    let _ = writeln!(
        t,
        "\nDraws whose steady cycles are mostly cut-and-grind: {}, squeeze: {}, other: {}, without a steady cycle: {} (of {n}).",
        count("cut&grind"),
        count("squeeze"),
        count("other"),
        n - chewed.len()
    );
    t
}

/// A base value as the tables print it: `-` where there is none (a
/// track's camera).
fn base(b: f64) -> String {
    if b.is_nan() { "-".into() } else { short(b) }
}

/// `x` to 6 significant digits, as short as that allows: a factor's prior
/// ends and base values are products of a config's numbers, whose 16
/// digits say nothing.
fn short(x: f64) -> String {
    format!("{x:.5e}")
        .parse::<f64>()
        .map_or_else(|_| x.to_string(), |r| r.to_string())
}
