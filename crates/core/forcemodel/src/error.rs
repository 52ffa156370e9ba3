//! Typed errors of the force model.

use thiserror::Error;

/// A parameter set that cannot be used.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamsError {
    /// The TOML did not parse or named an unknown key.
    #[error("config: {0}")]
    Toml(#[source] Box<toml::de::Error>),
    /// The parameters did not serialise as TOML.
    #[error("config: {0}")]
    TomlWrite(#[source] toml::ser::Error),
    /// A value that must be positive and finite was not.
    #[error("config: {field} must be positive and finite, got {value}")]
    NotPositive {
        /// The dotted key.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("config: {field} must be finite")]
    NotFinite {
        /// The dotted key.
        field: &'static str,
    },
    /// Values that contradict each other.
    #[error("config: {0}")]
    Inconsistent(String),
}

/// An input to [`crate::Controller::step`] that cannot be used; the step then commands a stop.
#[derive(Debug, Error, Clone, PartialEq, serde::Serialize)]
pub enum InputError {
    /// A number that must be finite was NaN or infinite.
    #[error("input: {field} is not finite ({value})")]
    NotFinite {
        /// Which input.
        field: String,
        /// Its value, as text (NaN and inf have no JSON form).
        value: String,
    },
    /// A value outside its physical range.
    #[error("input: {field} is out of range: {reason}")]
    OutOfRange {
        /// Which input.
        field: String,
        /// Why.
        reason: String,
    },
}

/// A map that cannot be used.
#[derive(Debug, Error, Clone)]
pub enum MapError {
    /// The file did not parse.
    #[error("map: {0}")]
    Parse(#[source] Box<toml::de::Error>),
    /// The file could not be read: missing, not a regular file (a folder, a
    /// device, a pipe) or larger than a map may be.
    #[error("map")]
    File(#[from] pia_files::FileError),
    /// A geometric value is invalid.
    #[error("map: {0}")]
    Invalid(String),
}
