//! Brick libraries (brickplan's `{"bricks": [...]}` form and StableLego's
//! `{"<id>": {"height", "width", "mass", "inventory"}}` form) and inventories.

use serde_json::Value;

use super::json::{array, field, join, key_id, number, object, uint, uint_field};
use crate::brick::{BrickKind, Inventory, Library};
use crate::error::{Error, Result};

/// A library read from a document, with the inventory counts it carried (StableLego's form may have them).
#[derive(Debug, Clone)]
pub struct LibraryDoc {
    /// The kinds.
    pub library: Library,
    /// Counts given in the document, by kind index (`None` where absent).
    pub inventory: Vec<Option<u32>>,
}

/// Reads either library form.
pub fn read_library(v: &Value) -> Result<LibraryDoc> {
    let obj = object(v, "$")?;
    if let Some(bricks) = obj.get("bricks") {
        let list = array(bricks, "bricks")?;
        let mut kinds = Vec::with_capacity(list.len());
        let mut counts = Vec::with_capacity(list.len());
        for (i, b) in list.iter().enumerate() {
            let path = format!("bricks[{i}]");
            let o = object(b, &path)?;
            let id = uint_field(o, "id", &path)?;
            let size_v = array(field(o, "size", &path)?, &join(&path, "size"))?;
            if size_v.len() != 2 {
                return Err(Error::format(join(&path, "size"), "expected [a, b]"));
            }
            let size = [
                uint(&size_v[0], &format!("{path}.size[0]"))?,
                uint(&size_v[1], &format!("{path}.size[1]"))?,
            ];
            let mass_kg = number(field(o, "mass_kg", &path)?, &join(&path, "mass_kg"))?;
            let name = match o.get("name") {
                Some(Value::String(s)) => s.clone(),
                Some(other) => {
                    return Err(Error::format(
                        join(&path, "name"),
                        format!("expected a string, got {}", super::json::kind(other)),
                    ))
                }
                None => format!("{}x{}", size[0], size[1]),
            };
            let ldraw = o.get("ldraw").and_then(Value::as_str).map(str::to_string);
            let colour = match o.get("colour") {
                Some(c) => {
                    let a = array(c, &join(&path, "colour"))?;
                    if a.len() != 3 {
                        return Err(Error::format(join(&path, "colour"), "expected [r, g, b]"));
                    }
                    let mut rgb = [0u8; 3];
                    for (k, x) in a.iter().enumerate() {
                        let p = format!("{path}.colour[{k}]");
                        rgb[k] = u8::try_from(uint(x, &p)?)
                            .map_err(|_| Error::range(p, "expected 0..=255"))?;
                    }
                    rgb
                }
                None => Library::standard()
                    .bricks
                    .iter()
                    .find(|s| s.size == size || s.size == [size[1], size[0]])
                    .map_or([128, 128, 128], |s| s.colour),
            };
            counts.push(
                o.get("inventory")
                    .map(|c| uint(c, &join(&path, "inventory")))
                    .transpose()?,
            );
            kinds.push(BrickKind {
                id,
                name,
                size,
                mass_kg,
                ldraw,
                colour,
            });
        }
        return Ok(LibraryDoc {
            library: Library::new(kinds)?,
            inventory: counts,
        });
    }
    // StableLego's form.
    let mut entries = Vec::with_capacity(obj.len());
    let mut counts = Vec::new();
    for (key, e) in obj {
        let id = key_id(key, key)?;
        let o = object(e, key)?;
        let a = uint_field(o, "height", key)?;
        let b = uint_field(o, "width", key)?;
        let mass = number(field(o, "mass", key)?, &join(key, "mass"))?;
        let inv = o
            .get("inventory")
            .map(|c| uint(c, &join(key, "inventory")))
            .transpose()?;
        entries.push((id, a, b, mass));
        counts.push((id, inv));
    }
    let library = Library::from_stablelego(&entries)?;
    let inventory = library
        .bricks
        .iter()
        .map(|k| counts.iter().find(|c| c.0 == k.id).and_then(|c| c.1))
        .collect();
    Ok(LibraryDoc { library, inventory })
}

/// Writes brickplan's library form.
pub fn write_library(library: &Library) -> super::doc::LibraryAnswer {
    super::doc::LibraryAnswer {
        bricks: library.bricks.clone(),
    }
}

/// Reads an inventory `{"<id>": count}`; kinds it does not name get 0, a
/// count of `null` is unlimited.
pub fn read_inventory(v: &Value, library: &Library) -> Result<Inventory> {
    let obj = object(v, "$")?;
    let mut counts = vec![0; library.len()];
    for (key, c) in obj {
        let id = key_id(key, key)?;
        let k = library.require(id, key)?;
        // `null` is an unlimited supply (how plans write one).
        counts[k] = if c.is_null() { u32::MAX } else { uint(c, key)? };
    }
    Ok(Inventory { counts })
}

/// Writes an inventory as `{"<id>": count}` (unlimited counts as `null`):
/// the [`InventoryDoc`](super::doc::InventoryDoc) as a value.
pub fn write_inventory(inv: &Inventory, library: &Library) -> Value {
    serde_json::to_value(super::doc::inventory_doc(inv, library)).unwrap_or(Value::Null)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::parse;

    #[test]
    fn both_library_forms_read_the_same_kinds() {
        let ours =
            read_library(&serde_json::to_value(write_library(&Library::standard())).unwrap())
                .unwrap();
        assert_eq!(ours.library, Library::standard());
        let sl = parse(
            r#"{"2": {"height": 2, "width": 4, "mass": 0.00216, "inventory": 7},
                           "1": {"height": 2, "width": 2, "mass": 0.2}}"#,
        )
        .unwrap();
        let doc = read_library(&sl).unwrap();
        assert_eq!(doc.library.bricks[0].id, 1);
        assert_eq!(doc.library.bricks[1].ldraw.as_deref(), Some("3001"));
        assert_eq!(doc.inventory, vec![None, Some(7)]);
    }

    #[test]
    fn inventory_errors_name_the_key() {
        let lib = Library::standard();
        let e = read_inventory(&parse(r#"{"2": 3, "77": 1}"#).unwrap(), &lib).unwrap_err();
        assert_eq!(e.to_string(), "77: unknown brick id 77");
        let e = read_inventory(&parse(r#"{"2": -3}"#).unwrap(), &lib).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("2: expected a non-negative integer"));
        // Digits only, as the schema's key pattern says.
        for key in ["+2", " 2", "2 ", "", "0x2"] {
            let text = format!(r#"{{"{key}": 3}}"#);
            let e = read_inventory(&parse(&text).unwrap(), &lib).unwrap_err();
            assert!(
                e.to_string().contains("expected a numeric key"),
                "{key:?}: {e}"
            );
        }
        let inv = read_inventory(&parse(r#"{"2": 3}"#).unwrap(), &lib).unwrap();
        assert_eq!(inv.count(lib.index_of(2).unwrap()), 3);
        assert_eq!(inv.count(lib.index_of(10).unwrap()), 0);
    }
}
