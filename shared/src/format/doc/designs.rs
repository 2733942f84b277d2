//! Stored designs.

use super::*;

/// `POST /designs` body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct DesignRequest {
    /// A name for people.
    pub name: String,
    /// The shape.
    #[cfg_attr(feature = "openapi", schema(value_type = ShapeDoc))]
    pub shape: Value,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
}

/// A stored design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(ToSchema))]
pub struct Design {
    /// Id.
    pub id: i64,
    /// A name for people.
    pub name: String,
    /// The shape (absent in the list of designs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeDoc>,
    /// Free text.
    pub notes: String,
    /// RFC 3339.
    pub created: String,
    /// RFC 3339.
    pub updated: String,
}
