//! The interchange formats of `docs/formats.md`: shapes, plans (and
//! structures), brick libraries and inventories, in brickplan's own JSON and in
//! StableLego's forms; exports (LDraw, BrickLink, CSV); LDraw and MagicaVoxel import.
//!
//! Readers walk a parsed [`serde_json::Value`] so that every error names the
//! path of the field that is wrong (`steps[12].ori: expected 0 or 1`). Readers
//! ignore fields they do not know. No file I/O happens here: callers pass text.

pub mod doc;
pub mod export;
mod json;
pub mod ldraw;
pub mod library;
pub mod plan;
pub mod policy;
pub mod shape;
pub mod vox;

pub use json::parse;
