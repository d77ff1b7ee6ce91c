/// The errors of the kinematics crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinError {
    /// A geometry value or table breaks a rule.
    #[error("geometry: `{key}`: {rule}")]
    Invalid {
        /// Dotted key, e.g. `paths.gm1.to.body`.
        key: String,
        /// The rule it broke.
        rule: String,
    },
}

pub(crate) fn invalid(key: impl Into<String>, rule: impl Into<String>) -> KinError {
    KinError::Invalid {
        key: key.into(),
        rule: rule.into(),
    }
}
