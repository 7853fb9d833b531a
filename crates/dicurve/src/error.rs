//! The crate's one error type.
//!
//! Every fallible library function returns [`Result<T>`]; the variants name the file (when there
//! is one) and the problem in words a user can act on. The CLI adds context on top (anyhow).

use std::path::PathBuf;

/// Everything that can go wrong in dicurve's library code.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading or writing a file failed at the operating-system level.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder the operation was on.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Removing a stale output file (one that an earlier run wrote and this one does not)
    /// failed.
    #[error("removing {}: {source}", path.display())]
    Remove {
        /// The file that could not be removed.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a frame dicurve can decode (empty, truncated, wrong magic, ...).
    #[error("{name}: cannot decode image: {reason}")]
    Decode {
        /// The frame's name (usually its file name), as given by the caller.
        name: String,
        /// What is wrong with the bytes.
        reason: String,
    },
    /// The file decodes but holds a pixel format dicurve does not measure on.
    #[error("{name}: unsupported image format: {reason}")]
    Unsupported {
        /// The frame's name (usually its file name), as given by the caller.
        name: String,
        /// Which part of the format is not supported.
        reason: String,
    },
    /// An option or parameter is out of its valid range. `key` names the setting when the
    /// check is about one: the field of the options struct (`subset`, `prefilter_sigma`,
    /// `strain_window`, ...), so that a caller can point at its own name for it (a manifest
    /// key, a command-line flag) without reading the message.
    #[error("invalid parameter: {reason}")]
    InvalidParameter {
        /// The options-struct field the check is about; None when it is about no single one.
        key: Option<&'static str>,
        /// What is wrong, in words.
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
    Parse {
        /// The offending line, 1-based.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The capture manifest (`capture.toml`) is malformed; `line` is 1-based (0 = not located).
    #[error("capture.toml line {line}, key `{key}`: {reason}")]
    Manifest {
        /// The offending line, 1-based; 0 when it could not be located.
        line: usize,
        /// The dotted key (`table.key`) at fault; empty when not known.
        key: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// The capture folder cannot be processed as a whole (no frames, no reference, ...).
    #[error("{0}")]
    Capture(String),
    /// A frame (or a setting that sizes an allocation) is over dicurve's size limit
    /// ([`crate::image::limits`]); the message gives the size, the limit and the flag that
    /// raises it.
    #[error("{0}")]
    TooLarge(String),
    /// The output folder may not be written: an output would replace an input, the folder is
    /// one the command reads, is not empty and not a dicurve output folder, or another run
    /// holds it.
    #[error("{0}")]
    Output(String),
    /// The caller asked the run to stop ([`crate::process::ProcessOptions::cancel`]); the
    /// frames finished before stay written.
    #[error("{0}")]
    Cancelled(String),
    /// Encoding an output failed.
    #[error("cannot encode {what}: {reason}")]
    Encode {
        /// The output being encoded (e.g. `"JSON"`, `"truth.json"`).
        what: String,
        /// The encoder's error.
        reason: String,
    },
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
