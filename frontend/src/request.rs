//! A plan request and its answer as JSON text: what the page hands to the
//! planner (in a web worker, so the UI never freezes) or to the server, and
//! what comes back. Both answers are read by [`read_answer`], so a plan
//! from the page and one from `POST /api/v1/plan` look the same to the app.

use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::format::doc::{decode, ErrorBody, PlanDoc, PlanRequest};
use brickplan_shared::format::library::{read_inventory, write_inventory};
use brickplan_shared::format::parse;
use brickplan_shared::format::plan::{read_plan, write_outcome};
use brickplan_shared::format::shape::write_shape;
use brickplan_shared::grid::Shape;
use brickplan_shared::limits::ASYNC_LIMIT_S;
use brickplan_shared::mask::Mask;
use brickplan_shared::placement::Placement;
use brickplan_shared::plan::explain::why_no_plan;
use brickplan_shared::plan::Budget;
use brickplan_shared::service::plan::{plan_spec, PlannerChoice};
use brickplan_shared::service::Invalid;
use brickplan_shared::stability::{Analyzer, Interrupt};
use serde_json::Value;

/// The request body: a [`PlanRequest`], as `POST /api/v1/plan` takes it.
/// Without an inventory the planner picks what suits the shape (`limits`).
pub fn request(
    shape: &Shape,
    mask: Mask,
    inventory: Option<&Inventory>,
    library: &Library,
    time_limit_s: f64,
) -> String {
    let r = PlanRequest {
        shape: serde_json::to_value(write_shape(shape)).unwrap_or(Value::Null),
        mask: Some(mask.name().to_string()),
        time_limit_s: Some(time_limit_s),
        inventory: inventory.map(|inv| write_inventory(inv, library)),
        ..PlanRequest::default()
    };
    serde_json::to_string(&r).unwrap_or_default()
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
/// clock in seconds (the page's: a plain function, so that the stability
/// analysis can ask it inside its simplex too), `progress` hears (covered, target) as the
/// best partial build grows. Returns the answer text: a plan document, or
/// an [`ErrorBody`] as the server writes it.
pub fn plan(request: &str, now: fn() -> f64, progress: &mut dyn FnMut(usize, usize)) -> String {
    let text = match plan_inner(request, now, progress) {
        Ok(doc) => serde_json::to_string(&doc),
        Err(e) => serde_json::to_string(&e),
    };
    text.unwrap_or_default()
}

struct Clock<'a> {
    now: fn() -> f64,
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

    fn interrupt(&self) -> Interrupt {
        let (now, deadline) = (self.now, self.deadline);
        Interrupt::when(move || now() >= deadline)
    }
}

/// The analyzer a failed plan explains itself with: interrupted
/// [`brickplan_shared::limits::EXPLAIN_SECONDS`] from now.
fn explaining(now: fn() -> f64) -> Analyzer {
    let until = now() + brickplan_shared::limits::EXPLAIN_SECONDS;
    Analyzer::new().interrupted_by(Interrupt::when(move || now() >= until))
}

fn plan_inner(
    request: &str,
    now: fn() -> f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<PlanDoc, ErrorBody> {
    let bad = |e: brickplan_shared::Error| ErrorBody::new("invalid request", e.to_string());
    let library = Library::standard();
    let r: PlanRequest = decode(parse(request).map_err(bad)?).map_err(bad)?;
    // The server's rules (limits, defaults, planners), as its handler
    // checks them; the page runs in a worker, as the server's jobs do.
    let spec = plan_spec(&r, &library, ASYNC_LIMIT_S)?;
    let kind = match spec.planner {
        PlannerChoice::Kind(k) => k,
        PlannerChoice::Policy(_) => return Err(Invalid::field(
            "planner",
            "planner: \"policy\" deploys a policy stored on the server; plan on the server for it",
        )
        .into()),
    };
    let (state, mask) = (spec.state, spec.mask);
    let started = now();
    let mut clock = Clock {
        now,
        deadline: started + spec.time_limit_s,
        progress,
    };
    let mut planner = kind.build(mask, spec.seed, spec.iterations);
    match planner.plan(state.clone(), &mut clock) {
        Ok(o) => Ok(write_outcome(
            &state,
            &o,
            mask.name(),
            kind.name(),
            spec.seed,
            (now() - started) * 1e3,
        )),
        Err(e) => Err(ErrorBody::new(
            "no plan",
            why_no_plan(&state, &e, mask, &explaining(now)),
        )),
    }
}

/// Reads an answer: the plan (the in-page planner's [`PlanDoc`], or the
/// server's `PlanAnswer` that wraps one), or the [`ErrorBody`] in one line.
pub fn read_answer(text: &str, library: &Library) -> Result<Planned, String> {
    let v = parse(text).map_err(|e| format!("unreadable answer: {e}"))?;
    if v.get("error").is_some() {
        let e: ErrorBody = decode(v).map_err(|e| format!("unreadable error: {e}"))?;
        return Err(e.line());
    }
    // The server wraps the document: `{"plan": {...}, "stats": {...}}`.
    let v = match v.get("plan") {
        Some(p) if p.is_object() => p.clone(),
        _ => v,
    };
    // The steps through the plan reader (ids and orientations checked
    // against the library); the scores and inventory from the typed document.
    let plan = read_plan(&v, library).map_err(|e| format!("unreadable plan: {e}"))?;
    let doc: PlanDoc = decode(v).map_err(|e| format!("unreadable plan: {e}"))?;
    let inventory = serde_json::to_value(&doc.inventory)
        .ok()
        .and_then(|i| read_inventory(&i, library).ok());
    Ok(Planned {
        steps: plan.steps,
        step_scores: doc.steps.iter().map(|s| s.max_score).collect(),
        inventory,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::grid::Dims;
    use serde_json::json;

    /// A fake clock: 1 ms a reading, per test thread.
    fn counter() -> f64 {
        thread_local!(static T: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) });
        T.with(|t| {
            t.set(t.get() + 1e-3);
            t.get()
        })
    }

    #[test]
    fn a_request_plans_and_reads_back() {
        let lib = Library::standard();
        let d = Dims::new(2, 1, 2).unwrap();
        let shape = Shape::new("pillar", d, &[[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]]).unwrap();
        let req = request(&shape, Mask::Full, Some(&Inventory::paper(&lib)), &lib, 5.0);
        let mut heard = Vec::new();
        let answer = plan(&req, counter, &mut |c, t| heard.push((c, t)));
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
    fn the_request_names_the_planner_and_its_seed() {
        let pillar = r#""shape": {"size": [2,1,2], "voxels": [[0,0,0],[1,0,0],[0,0,1],[1,0,1]]}"#;
        for (planner, seed) in [("mcts", 3), ("search", 11)] {
            let req =
                format!(r#"{{{pillar}, "planner": "{planner}", "seed": {seed}, "iterations": 4}}"#);
            let answer = plan(&req, counter, &mut |_, _| {});
            let doc: Value = serde_json::from_str(&answer).unwrap();
            assert_eq!(doc["planner"], planner, "{answer}");
            assert_eq!(doc["seed"], seed, "{answer}");
            // A plan (MCTS may take more steps than the search's two).
            let steps = doc["steps"].as_array().map_or(0, Vec::len);
            assert!((2..=4).contains(&steps), "{answer}");
        }
    }

    #[test]
    fn bad_requests_and_impossible_shapes_answer_with_a_reason() {
        let lib = Library::standard();
        let e = read_answer(&plan("{", counter, &mut |_, _| {}), &lib).unwrap_err();
        assert!(e.starts_with("invalid request"), "{e}");
        // A wrong field is named by its path.
        let e = read_answer(
            &plan(
                r#"{"shape": {"size": [2,2,2], "voxels": [[0,0,0]]}, "max_steps": "ten"}"#,
                counter,
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(
            e.starts_with("invalid request: max_steps: invalid type"),
            "{e}"
        );
        let e = read_answer(
            &plan(
                r#"{"shape": {"size": [2,2,2], "voxels": [[0,0,9]]}}"#,
                counter,
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(e.starts_with("shape: shape.voxels[0]"), "{e}");
        let e = read_answer(
            &plan(
                r#"{"shape": {"size": [2,2,2], "voxels": [[0,0,0]]}, "mask": "nope"}"#,
                counter,
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(e.contains("nope"), "{e}");
        // The server's bounds, refused as the server refuses them (no
        // silent clamping): `POST /api/v1/plan` answers the same lines.
        let pillar = r#""shape": {"size": [2,1,1], "voxels": [[0,0,0],[1,0,0]]}"#;
        for (extra, line) in [
            (
                r#""max_steps": 20000"#,
                "max_steps: max_steps: expected 1..=10000",
            ),
            (
                r#""max_steps": 0"#,
                "max_steps: max_steps: expected 1..=10000",
            ),
            (
                r#""iterations": 0"#,
                "iterations: iterations: expected at least 1",
            ),
        ] {
            let req = format!("{{{pillar}, {extra}}}");
            let e = read_answer(&plan(&req, counter, &mut |_, _| {}), &lib).unwrap_err();
            assert_eq!(e, line, "{req}");
        }
        let e = read_answer(
            &plan(
                &format!(r#"{{{pillar}, "time_limit_s": 601}}"#),
                counter,
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(e.starts_with("time_limit_s out of range"), "{e}");
        let e = read_answer(
            &plan(
                &format!(r#"{{{pillar}, "planner": "policy", "policy_id": 1}}"#),
                counter,
                &mut |_, _| {},
            ),
            &lib,
        )
        .unwrap_err();
        assert!(e.contains("stored on the server"), "{e}");
        // A voxel floating above an empty layer can never be anchored.
        let d = Dims::new(1, 1, 3).unwrap();
        let shape = Shape::new("float", d, &[[0, 0, 2]]).unwrap();
        let req = request(&shape, Mask::Full, Some(&Inventory::paper(&lib)), &lib, 5.0);
        let e = read_answer(&plan(&req, counter, &mut |_, _| {}), &lib).unwrap_err();
        assert!(e.starts_with("no plan"), "{e}");
        assert!(e.contains("[0, 0, 2]"), "names the voxel: {e}");
    }
}
