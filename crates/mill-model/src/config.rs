//! Reading TOML configs with errors that name the file, the line and the key.

use crate::ModelError;
use serde::de::DeserializeOwned;

/// Parses `text` (the contents of `file`) into `T`, rejecting unknown keys
/// where `T` says so; the error carries the file name and toml's line, column
/// and key.
pub fn parse_toml<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, ModelError> {
    toml::from_str(text).map_err(|e| ModelError::Parse {
        file: file.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// An error for a value that breaks a rule.
pub fn invalid(file: &str, key: &str, value: impl ToString, rule: &str) -> ModelError {
    ModelError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        value: value.to_string(),
        rule: rule.to_owned(),
    }
}

/// `v`, the value of `key` in `file`, if it is finite and above zero; else
/// the one error for that rule, with the value's unit (`"s"`, or `""` for
/// a number without one) in its message.
pub fn positive(file: &str, key: &str, v: f64, unit: &str) -> Result<f64, ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else if unit.is_empty() {
        Err(invalid(file, key, v, "must be finite and > 0"))
    } else {
        Err(invalid(
            file,
            key,
            v,
            &format!("must be finite and > 0 ({unit})"),
        ))
    }
}

/// The names a config may use for one kind of thing (the model's muscles,
/// tissues, neuron types), with the one error for a name outside them:
/// it names the file, the key, the name and the names allowed.
#[derive(Debug, Clone, Copy)]
pub struct Names {
    kind: &'static str,
    all: &'static [&'static str],
}

impl Names {
    /// The names `all` of things of `kind` ("muscle", "neuron type").
    pub const fn new(kind: &'static str, all: &'static [&'static str]) -> Self {
        Self { kind, all }
    }

    /// The index of `name`, the value of `key` in `file`.
    pub fn index_of(&self, file: &str, key: &str, name: &str) -> Result<usize, ModelError> {
        self.all
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| self.unknown(file, key, name))
    }

    /// An error unless every key of a table in `file` is one of the names;
    /// `key(name)` is the key an unknown one is reported under (its value
    /// shown as `(table)`).
    pub fn check_keys<'k>(
        &self,
        file: &str,
        keys: impl IntoIterator<Item = &'k String>,
        key: impl Fn(&str) -> String,
    ) -> Result<(), ModelError> {
        match keys.into_iter().find(|k| !self.all.contains(&k.as_str())) {
            Some(unknown) => Err(self.unknown(file, &key(unknown), "(table)")),
            None => Ok(()),
        }
    }

    fn unknown(&self, file: &str, key: &str, value: &str) -> ModelError {
        invalid(
            file,
            key,
            value,
            &format!("unknown {} (expected {})", self.kind, self.all.join(", ")),
        )
    }
}

/// Checks that `name` (the value of `key` in `file`) can be used as one
/// file or folder name inside an output folder: not empty, not `.` or `..`,
/// no path separator, no leading dot (hidden names are the commands' own
/// temporary and lock files), no control character, at most 100 bytes.
/// A name from a config must never address anything outside `--out`.
pub fn check_name(file: &str, key: &str, name: &str) -> Result<(), ModelError> {
    let rule = if name.is_empty() {
        Some("must not be empty (it names an output folder)")
    } else if name == "." || name == ".." {
        Some("must not be `.` or `..` (it names an output folder)")
    } else if name.contains(['/', '\\']) {
        Some("must not contain a path separator (it names one output folder inside --out)")
    } else if name.starts_with('.') {
        Some("must not start with a dot (hidden names are the commands' temporary files)")
    } else if name.chars().any(char::is_control) {
        Some("must not contain control characters")
    } else if name.len() > 100 {
        Some("must be at most 100 bytes long")
    } else if name.trim() != name {
        Some("must not begin or end with white space")
    } else {
        None
    };
    match rule {
        None => Ok(()),
        Some(rule) => Err(invalid(file, key, format!("{name:?}"), rule)),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod helper_tests {
    use crate::model::{MODULATOR_TARGET_NAMES, MUSCLE_NAMES, NEURON_NAMES};

    #[test]
    fn a_name_is_found_by_its_index_and_an_unknown_one_named_with_the_choices() {
        assert_eq!(MUSCLE_NAMES.index_of("f.toml", "k", "gm1").unwrap(), 0);
        assert_eq!(NEURON_NAMES.index_of("f.toml", "k", "Int1").unwrap(), 6);
        let e = NEURON_NAMES
            .index_of("p.toml", "neurons.XX", "XX")
            .unwrap_err()
            .to_string();
        for part in [
            "p.toml",
            "neurons.XX",
            "XX",
            "unknown neuron type",
            "GM, DG, LG",
        ] {
            assert!(e.contains(part), "{part} not in {e}");
        }
    }

    #[test]
    fn a_positive_value_passes_and_anything_else_is_refused_with_its_unit() {
        assert_eq!(super::positive("f", "k", 0.5, "s").unwrap(), 0.5);
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = super::positive("f.toml", "run.duration", v, "s")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("run.duration") && e.ends_with("must be finite and > 0 (s)"),
                "{e}"
            );
            let e = super::positive("f.toml", "x", v, "")
                .unwrap_err()
                .to_string();
            assert!(e.ends_with("must be finite and > 0"), "{e}");
        }
    }

    #[test]
    fn a_table_with_an_unknown_key_is_refused_under_that_key() {
        let keys: Vec<String> = ["gm1", "gm9", "gm4"].map(String::from).into();
        let e = MUSCLE_NAMES
            .check_keys("m.toml", &keys, |k| format!("muscles.{k}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("muscles.gm9") && e.contains("(table)"), "{e}");
        assert!(e.contains("unknown muscle (expected gm1, "), "{e}");
        let all = vec!["all".to_string()];
        assert!(
            MUSCLE_NAMES
                .check_keys("m.toml", &all, str::to_owned)
                .is_err()
        );
        assert!(
            MODULATOR_TARGET_NAMES
                .check_keys("m.toml", &all, str::to_owned)
                .is_ok()
        );
    }
}
