/// The errors of the muscle crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MuscleError {
    /// A parameter is out of its valid range.
    #[error("muscle parameter `{name}` = {value} is invalid: {rule}")]
    InvalidParameter {
        /// Dotted key of the parameter, as in the TOML (e.g. `series.k1`).
        name: String,
        /// The value given.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// No CE length balances the muscle at this total length.
    #[error(
        "no equilibrium CE length at muscle length {l_m} mm: it must exceed the series-elastic rest length {l_s0} mm"
    )]
    NoEquilibrium {
        /// Total muscle length asked for, mm.
        l_m: f64,
        /// Series-elastic rest length, mm.
        l_s0: f64,
    },
}
