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
pub(crate) fn invalid(file: &str, key: &str, value: impl ToString, rule: &str) -> ModelError {
    ModelError::Invalid {
        file: file.to_owned(),
        key: key.to_owned(),
        value: value.to_string(),
        rule: rule.to_owned(),
    }
}
