//! Plans (assembly sequences) and structures (for a stability analysis).
//!
//! Both read brickplan's `{"shape", "steps": [...]}` and StableLego's
//! task-graph dictionary `{"1": {...}, "2": {...}}` (ordered by numeric key).

use serde_json::Value;

use super::doc::{inventory_doc, ManipulationDoc, PlacementDoc, PlanDoc, PlanStats, StepDoc};
use super::json::{array, join, key_id, object, opt_str, uint_field};
use crate::assembly::{Assembly, Obstruction};
use crate::brick::{Inventory, Library};
use crate::error::{Error, Result};
use crate::grid::{Dims, MAX_SIDE};
use crate::mask::robot::Manipulation;
use crate::placement::Placement;

/// A plan read from or written to a document.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Name of the shape it builds.
    pub shape: String,
    /// Steps in build order.
    pub steps: Vec<Placement>,
    /// Each step's LEGO colour (an LDraw code of the catalogue; `None`:
    /// unpainted): empty, or one per step.
    pub colours: Vec<Option<u32>>,
}

impl Plan {
    /// An unpainted plan.
    pub fn new(shape: impl Into<String>, steps: Vec<Placement>) -> Plan {
        Plan {
            shape: shape.into(),
            steps,
            colours: Vec::new(),
        }
    }

    /// A plan of `target` whose bricks take the colours painted on their
    /// voxels ([`crate::grid::Paint::brick`]).
    pub fn painted(target: &crate::grid::Shape, steps: Vec<Placement>, library: &Library) -> Plan {
        let colours = paint_steps(&target.paint, &steps, library);
        Plan {
            shape: target.name.clone(),
            steps,
            colours,
        }
    }

    /// The steps take the colours of `paint` (a design's, painted after the
    /// plan was made) where anything is painted; an unpainted `paint`
    /// leaves the plan's own colours.
    pub fn repaint(&mut self, paint: &crate::grid::Paint, library: &Library) {
        if !paint.is_empty() {
            self.colours = paint_steps(paint, &self.steps, library);
        }
    }

    /// Step `i`'s colour, where painted.
    pub fn colour(&self, i: usize) -> Option<u32> {
        self.colours.get(i).copied().flatten()
    }
}

/// Each step's colour from the paint on its voxels (empty when nothing is
/// painted).
pub fn paint_steps(
    paint: &crate::grid::Paint,
    steps: &[Placement],
    library: &Library,
) -> Vec<Option<u32>> {
    if paint.is_empty() {
        return Vec::new();
    }
    steps
        .iter()
        .map(|p| paint.brick(p.footprint(library).cells()))
        .collect()
}

/// What brickplan writes beside a plan so that it can be checked and explained.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanReport<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// Mask preset used.
    pub mask: &'a str,
    /// Planner used.
    pub planner: &'a str,
    /// Seed of the planner.
    pub seed: u64,
    /// Inventory at the start.
    pub inventory: &'a Inventory,
    /// Score of the weakest brick after each step (`None` where not analysed).
    pub step_scores: &'a [Option<f64>],
    /// How the robot performs each step (mask `robot`; may be empty).
    pub manipulations: &'a [Option<Manipulation>],
}

/// Reads the steps of a plan or structure document, checking ids and orientations.
pub fn read_plan(v: &Value, library: &Library) -> Result<Plan> {
    let obj = object(v, "$")?;
    if let Some(steps) = obj.get("steps") {
        let list = array(steps, "steps")?;
        let shape = opt_str(obj, "shape", "")?.to_string();
        // The mask it was planned under, where it says: a preset's name, or
        // `none` (a vanilla-RL policy's plan in an evaluation's output).
        if obj.contains_key("mask") {
            crate::mask::Mask::parse_or_vanilla(opt_str(obj, "mask", "")?)
                .map_err(|e| Error::format("mask", e))?;
        }
        let read = list
            .iter()
            .enumerate()
            .map(|(i, s)| read_step(s, &format!("steps[{i}]"), library))
            .collect::<Result<Vec<_>>>()?;
        let mut colours: Vec<Option<u32>> = read.iter().map(|r| r.1).collect();
        if colours.iter().all(Option::is_none) {
            colours.clear();
        }
        let steps = read.into_iter().map(|r| r.0).collect();
        return Ok(Plan {
            shape,
            steps,
            colours,
        });
    }
    // StableLego's task graph: numeric keys.
    let mut keyed = Vec::with_capacity(obj.len());
    for (key, s) in obj {
        let n = key_id(key, key)?;
        keyed.push((n, read_step(s, key, library)?.0));
    }
    if keyed.is_empty() {
        return Err(Error::format("steps", "missing field"));
    }
    keyed.sort_by_key(|e| e.0);
    Ok(Plan::new(
        String::new(),
        keyed.into_iter().map(|e| e.1).collect(),
    ))
}

/// A step's placement and its colour (`colour`, an LDraw code, where given).
fn read_step(v: &Value, path: &str, library: &Library) -> Result<(Placement, Option<u32>)> {
    let o = object(v, path)?;
    let id = uint_field(o, "brick_id", path)?;
    let kind = library.require(id, &join(path, "brick_id"))?;
    let x = uint_field(o, "x", path)?;
    let y = uint_field(o, "y", path)?;
    let z = uint_field(o, "z", path)?;
    let ori = match o.get("ori") {
        None => 0,
        Some(val) => match super::json::uint(val, &join(path, "ori")) {
            Ok(0) => 0,
            Ok(1) => 1,
            _ => return Err(Error::format(join(path, "ori"), "expected 0 or 1")),
        },
    };
    for (val, axis) in [(x, "x"), (y, "y"), (z, "z")] {
        if val >= MAX_SIDE {
            return Err(Error::range(
                join(path, axis),
                format!("{val} lies outside the largest workspace (0..{MAX_SIDE})"),
            ));
        }
    }
    let colour = match o.get("colour") {
        None | Some(Value::Null) => None,
        Some(val) => {
            let at = join(path, "colour");
            let code = super::json::uint(val, &at)?;
            crate::colour::require(code, &at)?;
            Some(code)
        }
    };
    Ok((Placement::new(library, kind, x, y, z, ori), colour))
}

/// Builds the assembly of a structure (all its steps), in the smallest
/// workspace that holds it; overlapping bricks are an error naming both steps.
pub fn structure_assembly(plan: &Plan, library: &Library) -> Result<Assembly> {
    let mut ext = [1u32; 3];
    for (i, p) in plan.steps.iter().enumerate() {
        let f = p.footprint(library);
        for (e, v, axis) in [(0, f.x1, "x"), (1, f.y1, "y"), (2, f.z + 1, "z")] {
            if v > MAX_SIDE {
                return Err(Error::range(
                    format!("steps[{i}].{axis}"),
                    format!("the brick reaches {v}, beyond the largest workspace ({MAX_SIDE})"),
                ));
            }
            ext[e] = ext[e].max(v);
        }
    }
    let dims = Dims::new(ext[0], ext[1], ext[2]).map_err(|e| e.at("size"))?;
    let mut asm = Assembly::new(dims);
    for (i, p) in plan.steps.iter().enumerate() {
        if let Err(Obstruction::Brick { index, cell }) = asm.place(library, *p) {
            return Err(Error::format(
                format!("steps[{i}]"),
                format!("overlaps steps[{index}] at cell {cell:?}"),
            ));
        }
    }
    Ok(asm)
}

/// Writes one placement as `{"brick_id", "x", "y", "z", "ori"}`.
pub fn write_step(p: &Placement, library: &Library) -> PlacementDoc {
    PlacementDoc::of(p, library)
}

/// Writes a plan with what makes it checkable: mask, planner, inventory and
/// the weakest brick's score after each step.
pub fn write_plan(r: &PlanReport<'_>, library: &Library) -> PlanDoc {
    let steps = r
        .plan
        .steps
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut step = StepDoc::new(
                PlacementDoc::of(p, library),
                r.step_scores.get(i).copied().flatten().map(round6),
                r.manipulations
                    .get(i)
                    .and_then(Option::as_ref)
                    .map(|m| ManipulationDoc::of(m, library)),
            );
            step.colour = r.plan.colour(i);
            step
        })
        .collect();
    PlanDoc {
        shape: r.plan.shape.clone(),
        mask: r.mask.to_string(),
        planner: r.planner.to_string(),
        seed: r.seed,
        inventory: inventory_doc(r.inventory, library),
        steps,
        stats: None,
    }
}

/// The plan document of a planner's outcome from `start` (the shape's name,
/// its inventory and library), with `stats` `{nodes, lp_solves, plan_ms}`.
pub fn write_outcome(
    start: &crate::env::BuildState,
    outcome: &crate::plan::PlanOutcome,
    mask: &str,
    planner: &str,
    seed: u64,
    plan_ms: f64,
) -> PlanDoc {
    let plan = Plan::painted(&start.target, outcome.steps.clone(), &start.library);
    let mut doc = write_plan(
        &PlanReport {
            plan: &plan,
            mask,
            planner,
            seed,
            inventory: &start.inventory,
            step_scores: &outcome.step_scores,
            manipulations: &outcome.manipulations,
        },
        &start.library,
    );
    doc.stats = Some(PlanStats {
        nodes: outcome.nodes,
        lp_solves: outcome.lp_solves,
        plan_ms,
    });
    doc
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::parse;

    #[test]
    fn reads_both_plan_forms() {
        let lib = Library::standard();
        let a = read_plan(
            &parse(
                r#"{"shape": "s", "steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0, "ori": 1}]}"#,
            )
            .unwrap(),
            &lib,
        )
        .unwrap();
        let b = read_plan(
            &parse(
                r#"{"10": {"brick_id": 10, "x": 1, "y": 0, "z": 0, "ori": 0},
                       "2": {"brick_id": 2, "x": 0, "y": 0, "z": 0, "ori": 1}}"#,
            )
            .unwrap(),
            &lib,
        )
        .unwrap();
        assert_eq!(a.steps[0], b.steps[0]);
        assert_eq!(b.steps.len(), 2);
        assert!(a.colours.is_empty() && b.colours.is_empty());
    }

    #[test]
    fn step_colours_come_from_the_paint_and_round_trip() {
        let lib = Library::standard();
        let k = |id| lib.index_of(id).unwrap();
        let mut shape = crate::grid::Shape::new(
            "p",
            Dims::new(4, 1, 2).unwrap(),
            &[[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [0, 0, 1]],
        )
        .unwrap();
        shape.paint_cell([1, 0, 0], 15, "c", "v").unwrap();
        shape.paint_cell([2, 0, 0], 15, "c", "v").unwrap();
        shape.paint_cell([0, 0, 1], 4, "c", "v").unwrap();
        // A 1x4 along x (ori 1: its 4 along x), then a 1x1 on top.
        let steps = vec![
            Placement::new(&lib, k(5), 0, 0, 0, 1),
            Placement::new(&lib, k(10), 0, 0, 1, 0),
        ];
        let plan = Plan::painted(&shape, steps.clone(), &lib);
        assert_eq!(plan.colours, vec![Some(15), Some(4)]);
        let inv = Inventory::unlimited(&lib);
        let doc = write_plan(
            &PlanReport {
                plan: &plan,
                mask: "full",
                planner: "search",
                seed: 0,
                inventory: &inv,
                step_scores: &[],
                manipulations: &[],
            },
            &lib,
        );
        assert_eq!(doc.steps[1].colour, Some(4));
        let back = read_plan(&serde_json::to_value(&doc).unwrap(), &lib).unwrap();
        assert_eq!(back, plan);
        // Unpainted: no colours at all.
        let bare = Plan::painted(
            &crate::grid::Shape::new("p", shape.dims(), &[[0, 0, 0]]).unwrap(),
            steps,
            &lib,
        );
        assert!(bare.colours.is_empty() && bare.colour(0).is_none());
    }

    #[test]
    fn a_plan_may_say_it_was_planned_without_a_mask() {
        let lib = Library::standard();
        for mask in ["none", "full", "robot"] {
            let text = format!(r#"{{"mask": "{mask}", "steps": []}}"#);
            assert!(read_plan(&parse(&text).unwrap(), &lib).is_ok(), "{mask}");
        }
    }

    #[test]
    fn errors_name_the_step_field() {
        let lib = Library::standard();
        let cases = [
            (
                r#"{"steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0, "ori": 2}]}"#,
                "steps[0].ori: expected 0 or 1",
            ),
            (
                r#"{"steps": [{"brick_id": 99, "x": 0, "y": 0, "z": 0}]}"#,
                "steps[0].brick_id: unknown brick id 99",
            ),
            (
                r#"{"steps": [{"brick_id": 2, "x": -1, "y": 0, "z": 0}]}"#,
                "steps[0].x: expected a non-negative integer, got -1",
            ),
            (
                r#"{"steps": [{"brick_id": 2, "x": "a", "y": 0, "z": 0}]}"#,
                "steps[0].x: expected an integer, got a string",
            ),
            (
                r#"{"steps": [{"brick_id": 2, "y": 0, "z": 0}]}"#,
                "steps[0].x: missing field",
            ),
            (
                r#"{"mask": "strong", "steps": []}"#,
                "mask: unknown mask \"strong\" (expected intuitive, operable, heuristic, full or robot), or \"none\" for vanilla RL",
            ),
            (r#"{"mask": {}, "steps": []}"#, "mask: expected a string, got an object"),
            (r#"{"shape": 7, "steps": []}"#, "shape: expected a string, got a number"),
            (
                r#"{"steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0, "colour": 9999}]}"#,
                "steps[0].colour: 9999 is not an LDraw colour code brickplan knows (the 39 solid colours of docs/formats.md, e.g. 0 Black, 4 Red, 15 White)",
            ),
            (
                r#"{"steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0, "colour": "red"}]}"#,
                "steps[0].colour: expected an integer, got a string",
            ),
        ];
        for (text, msg) in cases {
            let e = read_plan(&parse(text).unwrap(), &lib).unwrap_err();
            assert_eq!(e.to_string(), msg);
        }
    }

    #[test]
    fn structure_overlap_is_an_error() {
        let lib = Library::standard();
        let p = read_plan(
            &parse(r#"{"steps": [{"brick_id": 2, "x": 0, "y": 0, "z": 0}, {"brick_id": 10, "x": 1, "y": 1, "z": 0}]}"#)
                .unwrap(),
            &lib,
        )
        .unwrap();
        let e = structure_assembly(&p, &lib).unwrap_err();
        assert_eq!(
            e.to_string(),
            "steps[1]: overlaps steps[0] at cell [1, 1, 0]"
        );
    }
}
