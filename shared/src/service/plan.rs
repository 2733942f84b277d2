//! A plan request ([`PlanRequest`], the body of `POST /api/v1/plan` and
//! what the page's planner takes) checked into what to solve: the start
//! state (shape, inventory and step limit as [`crate::limits`] decides
//! them, robot model), mask, planner, seed and time limit.

use serde_json::{json, Value};

use super::Invalid;
use crate::brick::{Inventory, Library};
use crate::env::BuildState;
use crate::format::doc::PlanRequest;
use crate::format::library::read_inventory;
use crate::format::shape::read_shape;
use crate::grid::{Dims, Shape};
use crate::limits::{DEFAULT_LIMIT_S, PLAN_STEPS_MAX, SOLVE_SIDE};
use crate::mask::Mask;
use crate::plan::mcts::DEFAULT_ITERATIONS;
use crate::plan::PlannerKind;

/// The planner name that deploys a stored policy (`policy_id`).
pub const POLICY_PLANNER: &str = "policy";

/// The planner a request names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerChoice {
    /// One of brickplan's planners.
    Kind(PlannerKind),
    /// The stored policy of this id (the server's store holds it).
    Policy(i64),
}

/// A checked plan request: what to solve, every default filled in.
#[derive(Debug, Clone)]
pub struct PlanSpec {
    /// The start: the target, the inventory and step limit (the request's,
    /// else [`crate::limits::resolve`]'s), the robot model.
    pub state: BuildState,
    /// The mask every step must pass.
    pub mask: Mask,
    /// The planner.
    pub planner: PlannerChoice,
    /// Its seed.
    pub seed: u64,
    /// MCTS rollouts per decision.
    pub iterations: u32,
    /// Seconds the planner may take.
    pub time_limit_s: f64,
}

/// `name` as a mask (default `full`).
pub fn mask_of(name: Option<&str>) -> Result<Mask, Invalid> {
    name.map_or(Ok(Mask::Full), |m| {
        m.parse().map_err(|e: String| Invalid::field("mask", e))
    })
}

/// The shape document `v`; with `solve`, only if the solvers take its
/// workspace ([`solvable_dims`]).
pub fn shape_of(v: &Value, library: &Library, solve: bool) -> Result<Shape, Invalid> {
    let shape = read_shape(v, library)
        .map_err(|e| Invalid::field("shape", e.under("shape").to_string()))?;
    if solve {
        solvable_dims(shape.dims())?;
    }
    Ok(shape)
}

/// Whether the solvers take a workspace of `d`: at most
/// [`SOLVE_SIDE`] a side.
pub fn solvable_dims(d: Dims) -> Result<(), Invalid> {
    if d.x > SOLVE_SIDE || d.y > SOLVE_SIDE || d.z > SOLVE_SIDE {
        return Err(Invalid::with(
            "shape too large to solve",
            json!({ "size": [d.x, d.y, d.z], "limit": [SOLVE_SIDE, SOLVE_SIDE, SOLVE_SIDE] }),
        ));
    }
    Ok(())
}

/// The inventory document `v`, when given.
pub fn inventory_of(v: Option<&Value>, library: &Library) -> Result<Option<Inventory>, Invalid> {
    v.map(|v| read_inventory(v, library))
        .transpose()
        .map_err(|e| Invalid::field("inventory", e.under("inventory").to_string()))
}

/// `seconds` (default [`DEFAULT_LIMIT_S`]) if in `(0, max]`.
pub fn time_limit_of(seconds: Option<f64>, max: f64) -> Result<f64, Invalid> {
    let s = seconds.unwrap_or(DEFAULT_LIMIT_S);
    if !(s.is_finite() && s > 0.0 && s <= max) {
        return Err(Invalid::with(
            "time_limit_s out of range",
            json!({ "time_limit_s": s, "min_exclusive": 0, "max": max }),
        ));
    }
    Ok(s)
}

/// Checks `r` against `library`, with time limits up to `max_limit_s`.
pub fn plan_spec(
    r: &PlanRequest,
    library: &Library,
    max_limit_s: f64,
) -> Result<PlanSpec, Invalid> {
    let target = shape_of(&r.shape, library, true)?;
    let mask = mask_of(r.mask.as_deref())?;
    let planner = match r.planner.as_deref() {
        None => PlannerChoice::Kind(PlannerKind::Search),
        Some(POLICY_PLANNER) => PlannerChoice::Policy(r.policy_id.ok_or_else(|| {
            Invalid::field(
                "policy_id",
                "policy_id: planner \"policy\" needs a stored policy's id (GET /api/v1/policies)",
            )
        })?),
        Some(p) => PlannerChoice::Kind(
            p.parse()
                .map_err(|e: String| Invalid::field("planner", e))?,
        ),
    };
    let inventory = inventory_of(r.inventory.as_ref(), library)?;
    if r.iterations == Some(0) {
        return Err(Invalid::field(
            "iterations",
            "iterations: expected at least 1",
        ));
    }
    if r.max_steps
        .is_some_and(|n| !(1..=PLAN_STEPS_MAX).contains(&n))
    {
        return Err(Invalid::field(
            "max_steps",
            format!("max_steps: expected 1..={PLAN_STEPS_MAX}"),
        ));
    }
    let mut state = BuildState::with_limits(library.clone(), target, inventory, r.max_steps);
    if let Some(model) = &r.robot {
        model
            .validate()
            .map_err(|e| Invalid::field("robot", format!("robot.{e}")))?;
        state.robot = model.clone();
    }
    Ok(PlanSpec {
        state,
        mask,
        planner,
        seed: r.seed.unwrap_or(0),
        iterations: r.iterations.unwrap_or(DEFAULT_ITERATIONS),
        time_limit_s: time_limit_of(r.time_limit_s, max_limit_s)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::{ASYNC_LIMIT_S, PAPER_MAX_STEPS, SYNC_LIMIT_S};
    use serde_json::json;

    fn request(extra: Value) -> PlanRequest {
        let mut v = json!({ "shape": { "name": "pillar", "size": [2, 1, 2],
            "voxels": [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]] } });
        for (k, x) in extra.as_object().into_iter().flatten() {
            v[k] = x.clone();
        }
        serde_json::from_value(v).unwrap()
    }

    fn refused(extra: Value) -> Invalid {
        plan_spec(&request(extra), &Library::standard(), SYNC_LIMIT_S).unwrap_err()
    }

    #[test]
    fn a_bare_request_gets_every_default() {
        let lib = Library::standard();
        let s = plan_spec(&request(json!({})), &lib, SYNC_LIMIT_S).unwrap();
        assert_eq!(s.mask, Mask::Full);
        assert_eq!(s.planner, PlannerChoice::Kind(PlannerKind::Search));
        assert_eq!((s.seed, s.iterations), (0, DEFAULT_ITERATIONS));
        assert_eq!(s.time_limit_s, DEFAULT_LIMIT_S);
        // At the paper's scale: the paper's inventory and step limit.
        assert_eq!(s.state.max_steps, PAPER_MAX_STEPS);
        assert_eq!(s.state.inventory, Inventory::paper(&lib));
        let s = plan_spec(
            &request(
                json!({ "planner": "mcts", "seed": 7, "iterations": 3, "max_steps": 9,
                "mask": "operable", "time_limit_s": 2.5 }),
            ),
            &lib,
            SYNC_LIMIT_S,
        )
        .unwrap();
        assert_eq!(s.planner, PlannerChoice::Kind(PlannerKind::Mcts));
        assert_eq!((s.seed, s.iterations, s.state.max_steps), (7, 3, 9));
        assert_eq!((s.mask, s.time_limit_s), (Mask::Operable, 2.5));
        let s = plan_spec(
            &request(json!({ "planner": "policy", "policy_id": 4 })),
            &lib,
            SYNC_LIMIT_S,
        )
        .unwrap();
        assert_eq!(s.planner, PlannerChoice::Policy(4));
    }

    #[test]
    fn each_bound_is_refused_naming_its_field() {
        for (extra, error, says) in [
            (json!({ "max_steps": 0 }), "max_steps", "expected 1..=10000"),
            (
                json!({ "max_steps": PLAN_STEPS_MAX + 1 }),
                "max_steps",
                "expected 1..=10000",
            ),
            (json!({ "iterations": 0 }), "iterations", "at least 1"),
            (
                json!({ "planner": "policy" }),
                "policy_id",
                "needs a stored policy's id",
            ),
            (json!({ "planner": "greedy" }), "planner", "greedy"),
            (json!({ "mask": "strong" }), "mask", "strong"),
            (
                json!({ "inventory": { "999": 1 } }),
                "inventory",
                "inventory",
            ),
            (
                json!({ "robot": { "press_kg": -1.0 } }),
                "robot",
                "robot.press_kg",
            ),
        ] {
            let e = refused(extra.clone());
            assert_eq!(e.error, error, "{extra}: {e}");
            assert!(e.detail.as_str().unwrap().contains(says), "{extra}: {e}");
        }
        // The time limit: in (0, max], the max the edge's.
        for t in [0.0, -1.0, SYNC_LIMIT_S + 1.0] {
            let e = refused(json!({ "time_limit_s": t }));
            assert_eq!(e.error, "time_limit_s out of range");
            assert_eq!(e.detail["max"], SYNC_LIMIT_S);
        }
        let lib = Library::standard();
        let r = request(json!({ "time_limit_s": SYNC_LIMIT_S + 1.0 }));
        assert!(plan_spec(&r, &lib, ASYNC_LIMIT_S).is_ok());
        // A workspace wider than the solvers take.
        let r: PlanRequest = serde_json::from_value(json!({ "shape": { "name": "w",
            "size": [SOLVE_SIDE + 1, 1, 1], "voxels": [[0, 0, 0]] } }))
        .unwrap();
        let e = plan_spec(&r, &lib, SYNC_LIMIT_S).unwrap_err();
        assert_eq!(e.error, "shape too large to solve");
        assert_eq!(e.detail["limit"][0], SOLVE_SIDE);
    }
}
