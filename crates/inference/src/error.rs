//! The crate's one error type.

/// Why an inference cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum InferError {
    /// A prior's range breaks a rule.
    #[error("prior `{name}` = [{lower}, {upper}]: {rule}")]
    Prior {
        /// The unknown.
        name: String,
        /// Its lower end.
        lower: f64,
        /// Its upper end.
        upper: f64,
        /// The rule broken.
        rule: String,
    },
    /// A setting of a method breaks a rule.
    #[error("`{key}` = {value}: {rule}")]
    Settings {
        /// The setting.
        key: String,
        /// Its value.
        value: String,
        /// The rule broken.
        rule: String,
    },
    /// A state to resume from does not belong to these priors and settings.
    #[error("cannot resume: {why}")]
    Resume {
        /// What differs.
        why: String,
    },
    /// No particle of a population could be simulated, or every one has zero likelihood.
    #[error(
        "stage {stage}: every one of the {particles} particles has zero likelihood or failed to run ({failed} failed); no posterior can be formed: widen the noise or check the target"
    )]
    Degenerate {
        /// The stage.
        stage: usize,
        /// Population size.
        particles: usize,
        /// How many failed to run.
        failed: usize,
    },
    /// The simulation budget ran out before the posterior was reached.
    #[error(
        "the budget of {budget} simulations is spent ({used} used) at {reached} (stage {stage}): the particles are not there yet; raise the budget and resume"
    )]
    Budget {
        /// The budget.
        budget: u64,
        /// Simulations used.
        used: u64,
        /// How far it got: the temperature, or the tolerance, reached.
        reached: String,
        /// The stage reached.
        stage: usize,
    },
    /// The caller asked to stop (a checkpoint callback's `Break`).
    #[error("stopped at stage {stage} (resumable from its checkpoint)")]
    Stopped {
        /// The last stage completed.
        stage: usize,
    },
    /// The caller's evaluator could not evaluate a batch (not a failed
    /// simulation, which is a NaN: the evaluation itself, e.g. results
    /// from other machines that did not come).
    #[error("a batch could not be evaluated: {why}")]
    Evaluation {
        /// What went wrong.
        why: String,
    },
    /// A covariance could not be factorised even with a ridge.
    #[error("{what}: the population's covariance is not positive definite")]
    Covariance {
        /// Where.
        what: String,
    },
}

impl InferError {
    /// A setting of a method that breaks `rule`.
    pub(crate) fn settings(key: &str, value: impl ToString, rule: &str) -> Self {
        Self::Settings {
            key: key.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }
}
