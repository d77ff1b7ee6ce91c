//! Parameters as a reader reads them: names and units for the report and
//! the figures.

/// A parameter as a reader reads it: `gm9a origin, x` for
/// `geometry.paths.gm9a.from.at.0`.
pub fn label(path: &str) -> String {
    let parts: Vec<&str> = path.split('.').collect();
    let coord = |k: &str| match k {
        "0" => "x",
        "1" => "y",
        _ => "z",
    };
    match parts.as_slice() {
        ["muscles", m, "v0"] => format!("{m} v0"),
        ["muscles", m, "f_max"] => format!("{m} f_max"),
        ["muscles", m, "rest_fraction"] => format!("{m} resting CE length"),
        ["muscles", m, "force_velocity", "alpha"] => format!("{m} eq. 1 alpha"),
        ["muscles", m, "series", k] => format!("{m} SE {k}"),
        ["muscles", m, "parallel", k] => format!("{m} PE {k}"),
        ["model", "activation", "tau_a"] => "tau_a (eq. 4)".into(),
        ["model", "activation", "tau_e"] => "tau_e (eq. 4)".into(),
        ["model", "activation", "facilitation"] => "facilitation exponent p (eq. 4)".into(),
        ["model", "drive", "kernel_tau"] => "spike kernel tau".into(),
        ["model", "drive", "f_ref_hz"] => "reference rate f_ref".into(),
        ["model", "tissues", t, k] => format!("{t} {k}"),
        ["geometry", "suspension", k] => format!("suspension, {k}"),
        ["geometry", "mobility", k] => format!("eps of eq. 8, {k}"),
        ["geometry", "paths", m, "from", "at", k] => format!("{m} origin, {}", coord(k)),
        ["geometry", "paths", m, "to", "at", k] => format!("{m} insertion, {}", coord(k)),
        _ => path.to_owned(),
    }
}

/// The unit of a parameter (the configs' units: mm, mN, s).
pub fn unit(path: &str) -> &'static str {
    let parts: Vec<&str> = path.split('.').collect();
    match parts.as_slice() {
        ["muscles", _, "v0"] => "mm/s",
        ["muscles", _, "f_max"] | [_, _, "series" | "parallel", "k1"] => "mN",
        ["muscles", _, "rest_fraction"] => "l_c0",
        ["model", "activation", "tau_a" | "tau_e"] | ["model", "drive", "kernel_tau"] => "s",
        ["model", "drive", "f_ref_hz"] => "Hz",
        ["model", "tissues", _, "k1"] => "mN",
        ["geometry", "suspension", "translation"] => "mN/mm",
        ["geometry", "suspension", "rotation"] => "mN mm/rad",
        ["geometry", "mobility", "translation"] => "mm/(s mN)",
        ["geometry", "mobility", "rotation"] => "rad/(s mN mm)",
        ["geometry", "paths", ..] => "mm",
        ["model", "analysis", "closed_gap_change" | "min_motion"] => "mm",
        _ => "1",
    }
}
