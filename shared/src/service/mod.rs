//! The operations every edge (the CLI, the HTTP handlers, the job worker,
//! the page) runs through, with their rules decided once: a request is
//! decoded by the edge into its document type, checked here into typed
//! settings with every default filled in, and run. An edge adds only what
//! is its own (the server's stored policies, the page's clock).
//!
//! A refused request is an [`Invalid`]: the server answers it as a 422 body,
//! the page shows it, the CLI exits 2 with it.

pub mod plan;

use serde_json::Value;

use crate::format::doc::ErrorBody;

/// A request refused: what is wrong in one line (for a field, its name),
/// and the field's reason or the limit it broke.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{error}: {detail}")]
pub struct Invalid {
    /// One line; a field's name when one field is wrong.
    pub error: String,
    /// The reason (text), or the values and limits (an object).
    pub detail: Value,
}

impl Invalid {
    /// Field `field` is wrong: `detail` says why (and names the field's path).
    pub fn field(field: &str, detail: impl Into<String>) -> Invalid {
        Invalid {
            error: field.to_string(),
            detail: Value::String(detail.into()),
        }
    }

    /// `error`, with the values and limits in `detail`.
    pub fn with(error: impl Into<String>, detail: Value) -> Invalid {
        Invalid {
            error: error.into(),
            detail,
        }
    }
}

impl From<Invalid> for ErrorBody {
    fn from(e: Invalid) -> ErrorBody {
        ErrorBody::new(e.error, e.detail)
    }
}
