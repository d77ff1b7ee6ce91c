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
