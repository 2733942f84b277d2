//! The one error type of the shared crate.

use thiserror::Error;

/// Everything that can go wrong when reading input or building a model.
///
/// Format errors carry the path of the offending field (`steps[12].ori`), so a
/// user can find the mistake in a large document.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A document is not valid JSON or does not have the expected shape.
    #[error("{path}: {message}")]
    Format {
        /// Path of the field, `$` for the document itself.
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// A brick id that the library does not know.
    #[error("{path}: unknown brick id {id}")]
    UnknownBrick {
        /// Path of the field.
        path: String,
        /// The id that was read.
        id: u32,
    },
    /// A value outside the range the model supports.
    #[error("{path}: {message}")]
    OutOfRange {
        /// Path of the field.
        path: String,
        /// What the allowed range is.
        message: String,
    },
}

impl Error {
    /// A format error at `path`.
    pub fn format(path: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A range error at `path`.
    pub fn range(path: impl Into<String>, message: impl Into<String>) -> Self {
        Error::OutOfRange {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result with the shared crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
