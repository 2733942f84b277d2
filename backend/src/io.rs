//! Reading the documents named on the command line.

use std::path::Path;

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::format::library::{read_inventory, read_library};
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, Plan};
use brickplan_shared::format::policy::read_policy;
use brickplan_shared::format::policy::PolicyMeta;
use brickplan_shared::format::shape::read_shape;
use brickplan_shared::grid::Shape;
use brickplan_shared::learn::network::Policy;
use brickplan_shared::mask::robot::RobotModel;
use serde_json::Value;

/// Bad input: the message is shown to the user, and the tool exits with 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// The largest document the CLI reads (shapes, plans, libraries,
/// inventories, robot models, `.vox` models), bytes: a 128³ workspace
/// filled voxel by voxel is about 25 MB of JSON.
pub const DOCUMENT_MAX_BYTES: u64 = 64 << 20;
/// The largest policy file, bytes: the paper network of the largest
/// workspace a training job may ask for (4,096 cells in one layer) is about
/// 360 MB of base64.
pub const POLICY_MAX_BYTES: u64 = 512 << 20;

/// The bytes of `path`, at most `limit` of them: a larger file (or a device
/// that never ends, like `/dev/zero`) is refused without reading it all.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let cannot = |e: std::io::Error| InputError(format!("{}: cannot read: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(cannot)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return Err(InputError(format!(
            "{}: larger than {} MiB, the most this tool reads",
            path.display(),
            limit >> 20
        )));
    }
    Ok(bytes)
}

fn read_json_limited(path: &Path, limit: u64) -> Result<Value, InputError> {
    let bytes = read_bytes(path, limit)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        InputError(format!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.valid_up_to()
        ))
    })?;
    parse(text).map_err(|e| InputError(format!("{}: {e}", path.display())))
}

/// A JSON document (at most [`DOCUMENT_MAX_BYTES`]).
pub fn read_json(path: &Path) -> Result<Value, InputError> {
    read_json_limited(path, DOCUMENT_MAX_BYTES)
}

/// The text of an LDraw model (at most [`DOCUMENT_MAX_BYTES`]). LDraw files
/// written by older editors are not always UTF-8 (an author's name in
/// Latin-1): bytes that are not read as U+FFFD, which only comments hold.
pub fn ldraw_text(path: &Path) -> Result<String, InputError> {
    let bytes = read_bytes(path, DOCUMENT_MAX_BYTES)?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Whether `path` names an LDraw model (`.ldr`, `.mpd`, `.dat`).
pub fn is_ldraw(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(brickplan_shared::format::ldraw::is_model_name)
}

/// The library (standard unless a file is given) and the inventory counts the
/// library file carried, if any.
pub fn library(path: Option<&Path>) -> Result<(Library, Option<Inventory>), InputError> {
    let Some(path) = path else {
        return Ok((Library::standard(), None));
    };
    let doc = read_library(&read_json(path)?)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    let inv = doc.inventory.iter().any(Option::is_some).then(|| {
        let paper = Inventory::paper(&doc.library);
        Inventory {
            counts: doc
                .inventory
                .iter()
                .enumerate()
                .map(|(k, c)| c.unwrap_or(paper.count(k)))
                .collect(),
        }
    });
    Ok((doc.library, inv))
}

/// The inventory asked for: `--inventory paper` or `unlimited`, a file, or
/// the library file's counts; `None` when nothing names one (then
/// `limits::resolve` picks the default that suits the shape).
pub fn inventory(
    path: Option<&Path>,
    library: &Library,
    from_library: Option<Inventory>,
) -> Result<Option<Inventory>, InputError> {
    match path {
        Some(p) if p.as_os_str() == "paper" => Ok(Some(Inventory::paper(library))),
        Some(p) if p.as_os_str() == "unlimited" => Ok(Some(Inventory::unlimited(library))),
        Some(p) => read_inventory(&read_json(p)?, library)
            .map(Some)
            .map_err(|e| InputError(format!("{}: {e}", p.display()))),
        None => Ok(from_library),
    }
}

/// A shape document.
pub fn shape(path: &Path, library: &Library) -> Result<Shape, InputError> {
    read_shape(&read_json(path)?, library)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))
}

/// A plan or structure document.
pub fn plan(path: &Path, library: &Library) -> Result<Plan, InputError> {
    read_plan(&read_json(path)?, library)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))
}

/// A policy file, whatever it was trained for.
pub fn policy_file(path: &Path) -> Result<(Policy, PolicyMeta), InputError> {
    read_policy(&read_json_limited(path, POLICY_MAX_BYTES)?)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))
}

/// A robot model (`{"press_kg", "grasps", "gripper", "support", ...}`); the
/// default robot when no file is given.
pub fn robot(path: Option<&Path>) -> Result<RobotModel, InputError> {
    let Some(path) = path else {
        return Ok(RobotModel::default());
    };
    let model: RobotModel = brickplan_shared::format::doc::decode(read_json(path)?)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    model
        .validate()
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    Ok(model)
}

/// Writes `text` to `path`; a failure names the file.
pub fn write(path: &Path, text: &str) -> Result<(), InputError> {
    std::fs::write(path, text)
        .map_err(|e| InputError(format!("{}: cannot write: {e}", path.display())))
}

/// [`write`] for bytes.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), InputError> {
    std::fs::write(path, bytes)
        .map_err(|e| InputError(format!("{}: cannot write: {e}", path.display())))
}

/// Creates a folder and its parents; a failure names the folder.
pub fn create_dir(path: &Path) -> Result<(), InputError> {
    std::fs::create_dir_all(path)
        .map_err(|e| InputError(format!("{}: cannot write: {e}", path.display())))
}

/// A JSON document as text, pretty or compact, with a final newline.
pub fn json_text<T: serde::Serialize + ?Sized>(doc: &T, pretty: bool) -> String {
    // Serialising a `Value` or a typed document cannot fail: map keys are
    // strings or integers, and no type has a fallible `Serialize`.
    let text = if pretty {
        serde_json::to_string_pretty(doc)
    } else {
        serde_json::to_string(doc)
    };
    text.unwrap_or_default() + "\n"
}

/// `--time-limit`: a positive, finite number of seconds (capped at 10⁶ s).
pub fn time_limit(seconds: f64) -> Result<std::time::Duration, InputError> {
    duration(seconds, "--time-limit")
}

/// A flag of positive seconds (at most 10⁶).
pub fn duration(seconds: f64, flag: &str) -> Result<std::time::Duration, InputError> {
    if seconds.is_finite() && seconds > 0.0 {
        Ok(std::time::Duration::from_secs_f64(seconds.min(1e6)))
    } else {
        Err(InputError(format!(
            "{flag}: expected a positive number of seconds"
        )))
    }
}

/// A count flag that must be at least 1 (`--max-steps`, `--jobs`).
pub fn at_least_one(value: usize, flag: &str) -> Result<usize, InputError> {
    if value == 0 {
        Err(InputError(format!("{flag}: expected at least 1")))
    } else {
        Ok(value)
    }
}
