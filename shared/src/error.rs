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

    /// The same error for a document read as the field `field` of a larger
    /// one: `steps[2].x` becomes `plan.steps[2].x`, the document itself
    /// (`$`) becomes `plan`.
    pub fn under(self, field: &str) -> Self {
        let join = |path: String| match path.as_str() {
            "$" | "" => field.to_string(),
            p if p.starts_with('[') => format!("{field}{p}"),
            p => format!("{field}.{p}"),
        };
        match self {
            Error::Format { path, message } => Error::Format {
                path: join(path),
                message,
            },
            Error::UnknownBrick { path, id } => Error::UnknownBrick {
                path: join(path),
                id,
            },
            Error::OutOfRange { path, message } => Error::OutOfRange {
                path: join(path),
                message,
            },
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_under_a_field_joins_the_paths() {
        let e = |p: &str| Error::format(p, "m").under("plan").to_string();
        assert_eq!(e("$"), "plan: m");
        assert_eq!(e("steps[2].x"), "plan.steps[2].x: m");
        assert_eq!(e("[3]"), "plan[3]: m");
        let u = Error::UnknownBrick {
            path: "77".into(),
            id: 77,
        };
        assert_eq!(
            u.under("inventory").to_string(),
            "inventory.77: unknown brick id 77"
        );
    }
}
