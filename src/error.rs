//! The crate's one error type.
//!
//! Every fallible library function returns [`Result<T>`]; the variants name the file (when there
//! is one) and the problem in words a user can act on. The CLI adds context on top (anyhow).

use std::path::PathBuf;

/// Everything that can go wrong in dicurve's library code.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed at the operating-system level.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a frame dicurve can decode (empty, truncated, wrong magic, ...).
    #[error("{name}: cannot decode image: {reason}")]
    Decode { name: String, reason: String },
    /// The file decodes but holds a pixel format dicurve does not measure on.
    #[error("{name}: unsupported image format: {reason}")]
    Unsupported { name: String, reason: String },
    /// An option or parameter is out of its valid range. `key` names the setting when the
    /// check is about one: the field of the options struct (`subset`, `prefilter_sigma`,
    /// `strain_window`, ...), so that a caller can point at its own name for it (a manifest
    /// key, a command-line flag) without reading the message.
    #[error("invalid parameter: {reason}")]
    InvalidParameter {
        key: Option<&'static str>,
        reason: String,
    },
    /// Two inputs that must agree (e.g. reference and deformed frame sizes) do not.
    #[error("mismatched inputs: {0}")]
    Mismatch(String),
    /// A measurement could not be made on this input (no strip found, nothing valid, ...).
    #[error("{0}")]
    Measurement(String),
    /// A text input (e.g. field.csv) is malformed; `line` is 1-based.
    #[error("line {line}: {reason}")]
    Parse { line: usize, reason: String },
    /// The capture manifest (`capture.toml`) is malformed; `line` is 1-based (0 = not located).
    #[error("capture.toml line {line}, key `{key}`: {reason}")]
    Manifest {
        line: usize,
        key: String,
        reason: String,
    },
    /// The capture folder cannot be processed as a whole (no frames, no reference, ...).
    #[error("{0}")]
    Capture(String),
    /// Encoding an output failed.
    #[error("cannot encode {what}: {reason}")]
    Encode { what: String, reason: String },
}

/// Shorthand used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn decode(name: &str, reason: impl Into<String>) -> Self {
        Error::Decode {
            name: name.to_string(),
            reason: reason.into(),
        }
    }
    pub(crate) fn unsupported(name: &str, reason: impl Into<String>) -> Self {
        Error::Unsupported {
            name: name.to_string(),
            reason: reason.into(),
        }
    }
    pub(crate) fn param(msg: impl Into<String>) -> Self {
        Error::InvalidParameter {
            key: None,
            reason: msg.into(),
        }
    }
    /// An out-of-range value of the setting `key` (see [`Error::InvalidParameter`]).
    pub(crate) fn setting(key: &'static str, msg: impl Into<String>) -> Self {
        Error::InvalidParameter {
            key: Some(key),
            reason: msg.into(),
        }
    }
    /// The setting an [`Error::InvalidParameter`] is about, if any.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Error::InvalidParameter { key, .. } => *key,
            _ => None,
        }
    }
}
