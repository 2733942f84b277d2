//! A plan request and its answer as JSON text: what the page hands to the
//! planner (in a web worker, so the UI never freezes) or to the server, and
//! what comes back. Both answers are read by [`read_answer`], so a plan
//! from the page and one from `POST /api/v1/plan` look the same to the app.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::BuildState;
use brickplan_shared::format::library::{read_inventory, write_inventory};
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, write_outcome};
use brickplan_shared::format::shape::{read_shape, write_shape};
use brickplan_shared::grid::Shape;
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::explain::why_no_plan;
use brickplan_shared::plan::search::SearchPlanner;
use brickplan_shared::plan::{Budget, Planner};
use brickplan_shared::stability::Analyzer;
use serde_json::{json, Value};

/// The request body: the same fields `POST /api/v1/plan` takes. Without an
/// inventory the planner picks what suits the shape (`limits`).
pub fn request(
    shape: &Shape,
    mask: Mask,
    inventory: Option<&Inventory>,
    library: &Library,
    time_limit_s: f64,
) -> String {
    let mut v = json!({
        "shape": write_shape(shape),
        "mask": mask.name(),
        "time_limit_s": time_limit_s,
    });
    if let Some(inv) = inventory {
        v["inventory"] = write_inventory(inv, library);
    }
    v.to_string()
}

/// A plan as the app keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The steps.
    pub steps: Vec<Placement>,
    /// The weakest brick's score after each step.
    pub step_scores: Vec<Option<f64>>,
    /// The inventory the plan started from, when the answer says.
    pub inventory: Option<Inventory>,
}

/// Plans `request` (see [`request`]) with the search planner; `now` reads a
/// clock in seconds (the page's), `progress` hears (covered, target) as the
/// best partial build grows. Returns the answer text: a plan document, or
/// `{"error", "detail"}` as the server writes it.
pub fn plan(
    request: &str,
    now: &dyn Fn() -> f64,
    progress: &mut dyn FnMut(usize, usize),
) -> String {
    match plan_inner(request, now, progress) {
        Ok(v) => v.to_string(),
        Err((error, detail)) => json!({ "error": error, "detail": detail }).to_string(),
    }
}

struct Clock<'a> {
    now: &'a dyn Fn() -> f64,
    deadline: f64,
    progress: &'a mut dyn FnMut(usize, usize),
}

impl Budget for Clock<'_> {
    fn exhausted(&mut self) -> bool {
        (self.now)() >= self.deadline
    }

    fn progress(&mut self, covered: usize, target: usize, _steps: usize) {
        (self.progress)(covered, target);
    }
}

fn plan_inner(
    request: &str,
    now: &dyn Fn() -> f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Value, (String, String)> {
    let bad = |e: brickplan_shared::Error| ("invalid request".to_string(), e.to_string());
    let library = Library::standard();
    let v = parse(request).map_err(bad)?;
    let shape = read_shape(&v["shape"], &library).map_err(bad)?;
    let mask: Mask = v["mask"]
        .as_str()
        .unwrap_or("full")
        .parse()
        .map_err(|e: String| ("invalid request".to_string(), e))?;
    let inventory = match v.get("inventory") {
        Some(i) if !i.is_null() => Some(read_inventory(i, &library).map_err(bad)?),
        _ => None,
    };
    let max_steps = v["max_steps"].as_u64().map(|n| n.clamp(1, 10_000) as usize);
    let limit = v["time_limit_s"].as_f64().unwrap_or(10.0).clamp(0.1, 600.0);
    let (inventory, max_steps) =
        brickplan_shared::limits::resolve(&shape, &library, inventory, max_steps);
    let state = BuildState::new(library.clone(), shape, inventory, max_steps);
    let started = now();
    let mut clock = Clock {
        now,
        deadline: started + limit,
        progress,
    };
    let mut planner = SearchPlanner::new(mask, 0);
    match planner.plan(state.clone(), &mut clock) {
        Ok(o) => Ok(write_outcome(
            &state,
            &o,
            mask.name(),
            "search",
            0,
            (now() - started) * 1e3,
        )),
        Err(e) => Err((
            "no plan".to_string(),
            why_no_plan(&state, &e, mask, &Analyzer::new()),
        )),
    }
}

/// Reads an answer: the plan, or the error and its detail in one line.
pub fn read_answer(text: &str, library: &Library) -> Result<Planned, String> {
    let v = parse(text).map_err(|e| format!("unreadable answer: {e}"))?;
    if let Some(err) = v.get("error").and_then(Value::as_str) {
        return Err(error_line(err, v.get("detail")));
    }
    // The server wraps the document: `{"plan": {...}, "stats": {...}}`.
    let v = match v.get("plan") {
        Some(p) if p.is_object() => p.clone(),
        _ => v,
    };
    let plan = read_plan(&v, library).map_err(|e| format!("unreadable plan: {e}"))?;
    let step_scores = v["steps"]
        .as_array()
        .map(|s| s.iter().map(|st| st["max_score"].as_f64()).collect())
        .unwrap_or_default();
    let inventory = v
        .get("inventory")
        .filter(|i| i.is_object())
        .and_then(|i| read_inventory(i, library).ok());
    Ok(Planned {
        steps: plan.steps,
        step_scores,
        inventory,
    })
}

/// `error: detail` from an error body; the detail is text, or (from the
/// server's planner) an object whose `reason` says it in words.
pub fn error_line(error: &str, detail: Option<&Value>) -> String {
    let detail = match detail {
        Some(Value::String(d)) => d.clone(),
        Some(d @ Value::Object(_)) => d
            .get("reason")
            .or_else(|| d.get("message"))
            .and_then(Value::as_str)
            .map_or_else(|| d.to_string(), str::to_string),
        _ => String::new(),
    };
    if detail.is_empty() {
        error.to_string()
    } else {
        format!("{error}: {detail}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::grid::Dims;

    fn counter() -> impl Fn() -> f64 {
        let t = std::cell::Cell::new(0.0);
        move || {
            t.set(t.get() + 1e-3);
            t.get()
        }
    }

    #[test]
    fn a_request_plans_and_reads_back() {
        let lib = Library::standard();
        let d = Dims::new(2, 1, 2).unwrap();
        let shape = Shape::new("pillar", d, &[[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]]).unwrap();
        let req = request(&shape, Mask::Full, Some(&Inventory::paper(&lib)), &lib, 5.0);
        let mut heard = Vec::new();
        let answer = plan(&req, &counter(), &mut |c, t| heard.push((c, t)));
        let planned = read_answer(&answer, &lib).unwrap();
        assert_eq!(planned.steps.len(), 2, "{answer}");
        assert_eq!(planned.step_scores.len(), 2);
        assert!(heard.iter().all(|&(c, t)| c <= t && t == 4), "{heard:?}");
        // The server's answer wraps the same document.
        let doc: Value = serde_json::from_str(&answer).unwrap();
        let wrapped = json!({ "plan": doc, "stats": doc["stats"] }).to_string();
        assert_eq!(read_answer(&wrapped, &lib).unwrap(), planned);
        // Its errors carry the reason in an object.
        let e = json!({ "error": "no plan", "detail": { "kind": "time_limit", "reason": "time limit reached" } });
        assert_eq!(
            read_answer(&e.to_string(), &lib).unwrap_err(),
            "no plan: time limit reached"
        );
    }

    #[test]
    fn bad_requests_and_impossible_shapes_answer_with_a_reason() {
        let lib = Library::standard();
        let e = read_answer(&plan("{", &counter(), &mut |_, _| {}), &lib).unwrap_err();
        assert!(e.starts_with("invalid request"), "{e}");
        let e = read_answer(
            &plan(
                r#"{"shape": {"size": [2,2,2], "voxels": [[0,0,0]]}, "mask": "nope"}"#,
                &counter(),
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(e.contains("nope"), "{e}");
        // A voxel floating above an empty layer can never be anchored.
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("float", d, &[[0, 0, 2]]).unwrap();
        let req = request(&shape, Mask::Full, Some(&Inventory::paper(&lib)), &lib, 5.0);
        let e = read_answer(&plan(&req, &counter(), &mut |_, _| {}), &lib).unwrap_err();
        assert!(e.starts_with("no plan"), "{e}");
        assert!(e.contains("[0, 0, 2]"), "names the voxel: {e}");
    }
}
