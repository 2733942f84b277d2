//! Shapes: brickplan's `{"name", "size", "voxels"}` and StableLego's task graph
//! (whose voxels are the union of its bricks).

use serde_json::Value;

use super::doc::ShapeDoc;

use super::json::{array, field, object, opt_str, uint};
use super::plan::read_plan;
use crate::brick::Library;
use crate::error::{Error, Result};
use crate::grid::{Cell, Dims, Shape, MAX_SIDE};

/// Reads a shape document in either form.
pub fn read_shape(v: &Value, library: &Library) -> Result<Shape> {
    let obj = object(v, "$")?;
    if obj.contains_key("voxels") || obj.contains_key("size") {
        let name = opt_str(obj, "name", "shape")?.to_string();
        let size = array(field(obj, "size", "$")?, "size")?;
        if size.len() != 3 {
            return Err(Error::format("size", "expected [X, Y, Z]"));
        }
        let mut s = [0u32; 3];
        for (i, val) in size.iter().enumerate() {
            s[i] = uint(val, &format!("size[{i}]"))?;
        }
        let dims = Dims::new(s[0], s[1], s[2]).map_err(|e| e.at("size"))?;
        let list = array(field(obj, "voxels", "$")?, "voxels")?;
        let mut cells = Vec::with_capacity(list.len());
        for (i, c) in list.iter().enumerate() {
            cells.push(read_cell(c, &format!("voxels[{i}]"))?);
        }
        let mut shape = Shape::new(name, dims, &cells)?;
        if let Some(paint) = obj.get("paint") {
            read_paint(paint, &mut shape)?;
        }
        return Ok(shape);
    }
    // A StableLego task graph: numbered bricks. Anything else says what a
    // shape is rather than what a plan lacks.
    let numbered = !obj.is_empty() && obj.keys().all(|k| k.parse::<u64>().is_ok());
    if !numbered && !obj.contains_key("steps") {
        return Err(Error::format(
            "$",
            "expected a shape {\"size\": [X, Y, Z], \"voxels\": [[x, y, z], …]} or a StableLego \
             task graph {\"1\": {\"brick_id\", \"x\", \"y\", \"z\", \"ori\"}, …}",
        ));
    }
    let plan = read_plan(v, library)?;
    let mut cells = Vec::new();
    let mut ext = [1u32; 3];
    for (i, p) in plan.steps.iter().enumerate() {
        let f = p.footprint(library);
        if f.x1 > MAX_SIDE || f.y1 > MAX_SIDE {
            return Err(Error::range(
                format!("steps[{i}]"),
                format!("the brick leaves the largest workspace ({MAX_SIDE})"),
            ));
        }
        ext = [ext[0].max(f.x1), ext[1].max(f.y1), ext[2].max(f.z + 1)];
        cells.extend(f.cells());
    }
    cells.sort_unstable();
    cells.dedup();
    let dims = Dims::new(ext[0], ext[1], ext[2]).map_err(|e| e.at("size"))?;
    Shape::new("task_graph", dims, &cells)
}

/// Reads a cell `[x, y, z]` at `path`.
fn read_cell(c: &Value, path: &str) -> Result<Cell> {
    let a = array(c, path)?;
    if a.len() != 3 {
        return Err(Error::format(path, "expected [x, y, z]"));
    }
    let mut cell: Cell = [0; 3];
    for k in 0..3 {
        cell[k] = uint(&a[k], &format!("{path}[{k}]"))?;
    }
    Ok(cell)
}

/// Reads `paint`: `[{"colour": LDraw code, "voxels": [[x, y, z], …]}, …]`.
fn read_paint(v: &Value, shape: &mut Shape) -> Result<()> {
    for (i, entry) in array(v, "paint")?.iter().enumerate() {
        let path = format!("paint[{i}]");
        let o = object(entry, &path)?;
        let code = uint(field(o, "colour", &path)?, &format!("{path}.colour"))?;
        crate::colour::require(code, &format!("{path}.colour"))?;
        let list = array(field(o, "voxels", &path)?, &format!("{path}.voxels"))?;
        for (j, c) in list.iter().enumerate() {
            let at = format!("{path}.voxels[{j}]");
            let cell = read_cell(c, &at)?;
            shape.paint_cell(cell, code, &format!("{path}.colour"), &at)?;
        }
    }
    Ok(())
}

/// Writes brickplan's shape form.
pub fn write_shape(shape: &Shape) -> ShapeDoc {
    let d = shape.dims();
    ShapeDoc {
        name: shape.name.clone(),
        size: [d.x, d.y, d.z],
        voxels: shape.voxels.iter().collect(),
        paint: super::doc::PaintDoc::of(&shape.paint),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::parse;

    #[test]
    fn shape_round_trip_and_task_graph() {
        let lib = Library::standard();
        let s = read_shape(
            &parse(r#"{"name": "t", "size": [4, 4, 2], "voxels": [[0,0,0],[1,0,0],[0,0,1]]}"#)
                .unwrap(),
            &lib,
        )
        .unwrap();
        assert_eq!(
            read_shape(&serde_json::to_value(write_shape(&s)).unwrap(), &lib).unwrap(),
            s
        );
        let tg = read_shape(
            &parse(r#"{"1": {"brick_id": 9, "x": 0, "y": 0, "z": 0, "ori": 1}}"#).unwrap(),
            &lib,
        )
        .unwrap();
        assert_eq!(tg.voxels.len(), 2);
        assert!(tg.voxels.contains([1, 0, 0]));
    }

    #[test]
    fn paint_round_trips_and_bad_paint_names_the_field() {
        let lib = Library::standard();
        let text = r#"{"name": "p", "size": [2, 1, 1], "voxels": [[0,0,0],[1,0,0]],
            "paint": [{"colour": 4, "voxels": [[1,0,0]]}]}"#;
        let s = read_shape(&parse(text).unwrap(), &lib).unwrap();
        assert_eq!(s.paint.get([1, 0, 0]), Some(4));
        assert_eq!(s.paint.get([0, 0, 0]), None);
        let doc = write_shape(&s);
        assert_eq!(doc.paint.len(), 1);
        let back = read_shape(&serde_json::to_value(&doc).unwrap(), &lib).unwrap();
        assert_eq!(back, s);
        // The typed reader agrees.
        assert_eq!(doc.shape().unwrap(), s);
        // Unpainted shapes write no `paint`.
        let plain = r#"{"size": [1, 1, 1], "voxels": [[0,0,0]]}"#;
        let v = serde_json::to_value(write_shape(
            &read_shape(&parse(plain).unwrap(), &lib).unwrap(),
        ));
        assert!(v.unwrap().get("paint").is_none());
        for (paint, msg) in [
            (
                r#"[{"colour": 9999, "voxels": [[0,0,0]]}]"#,
                "paint[0].colour: 9999 is not an LDraw colour code",
            ),
            (
                r#"[{"colour": 4, "voxels": [[0,0,0]]}, {"colour": 1, "voxels": [[1,0,0], [3,0,0]]}]"#,
                "paint[1].voxels[1]: cell [3, 0, 0] is not a voxel of the shape",
            ),
            (
                r#"[{"colour": 4, "voxels": [[0,0,0]]}, {"colour": 1, "voxels": [[0,0,0]]}]"#,
                "paint[1].voxels[0]: cell [0, 0, 0] is painted twice",
            ),
            (r#"[{"voxels": []}]"#, "paint[0].colour: missing field"),
            (
                r#"[{"colour": 2147483648, "voxels": []}]"#,
                "paint[0].colour: 2147483648 is not an LDraw colour code",
            ),
            (r#"{"colour": 4}"#, "paint: expected an array"),
        ] {
            let text =
                format!(r#"{{"size": [2, 1, 1], "voxels": [[0,0,0],[1,0,0]], "paint": {paint}}}"#);
            let e = read_shape(&parse(&text).unwrap(), &lib)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(msg), "{e} vs {msg}");
            // The typed document names the same field where it gets that far.
            if let Ok(doc) = super::super::doc::decode::<ShapeDoc>(parse(&text).unwrap()) {
                let e2 = doc.shape().unwrap_err().to_string();
                assert!(e2.starts_with(msg), "{e2} vs {msg}");
            }
        }
    }

    #[test]
    fn bad_shapes_name_the_field() {
        let lib = Library::standard();
        let cases = [
            (
                r#"{}"#,
                "$: expected a shape {\"size\": [X, Y, Z], \"voxels\": [[x, y, z], …]} or a StableLego task graph {\"1\": {\"brick_id\", \"x\", \"y\", \"z\", \"ori\"}, …}",
            ),
            (
                r#"{"name": "no voxels"}"#,
                "$: expected a shape {\"size\": [X, Y, Z], \"voxels\": [[x, y, z], …]} or a StableLego task graph {\"1\": {\"brick_id\", \"x\", \"y\", \"z\", \"ori\"}, …}",
            ),
            (
                r#"{"size": [4, 4], "voxels": []}"#,
                "size: expected [X, Y, Z]",
            ),
            (
                r#"{"name": 5, "size": [4, 4, 4], "voxels": [[0,0,0]]}"#,
                "name: expected a string, got a number",
            ),
            (
                r#"{"name": null, "size": [4, 4, 4], "voxels": [[0,0,0]]}"#,
                "name: expected a string, got null",
            ),
            (
                r#"{"size": [4, 4, 200], "voxels": [[0,0,0]]}"#,
                "size[2]: expected 1..=128, got 200",
            ),
            (
                r#"{"size": [4, 4, 4], "voxels": []}"#,
                "voxels: the shape has no voxels",
            ),
            (
                r#"{"size": [4, 4, 4], "voxels": [[0,0,-1]]}"#,
                "voxels[0][2]: expected a non-negative integer, got -1",
            ),
            (
                r#"{"size": [4, 4, 4], "voxels": [[0,0,4]]}"#,
                "voxels[0]: cell [0, 0, 4] lies outside the workspace [4, 4, 4]",
            ),
            (r#"[1, 2]"#, "$: expected an object, got an array"),
        ];
        for (text, msg) in cases {
            let e = read_shape(&parse(text).unwrap(), &lib).unwrap_err();
            assert_eq!(e.to_string(), msg);
        }
        assert!(parse(r#"{"size": [4, 4"#)
            .unwrap_err()
            .to_string()
            .contains("truncated"));
    }
}
