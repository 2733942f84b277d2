//! The request rules the handlers check, written into the OpenAPI document
//! from the same constants: the bounds of every number, the names a mask,
//! planner or network may take, a shape's and a plan's form, the links from
//! a created resource to the operations on it. The derives give types; this
//! gives the rules, so that a client (and a schema-driven fuzzer) sees what
//! the server enforces. What JSON Schema cannot say (a voxel inside its
//! workspace, a brick id in the library, a plan that builds the shape)
//! stays a 422 with the field's path.

use serde_json::{json, Map, Value};

use super::{
    ASYNC_LIMIT_S, GENERATE_MAX, GENERATE_STEPS_MAX, NAME_MAX, PLAN_STEPS_MAX, SOLVE_SIDE,
    SYNC_LIMIT_S,
};
use crate::train::NetworkKind;
use brickplan_shared::brick::Library;
use brickplan_shared::grid::MAX_SIDE;
use brickplan_shared::limits::TRAIN_STEPS_MAX;
use brickplan_shared::mask::Mask;
use brickplan_shared::plan::PlannerKind;
use brickplan_shared::robot::RobotModel;

pub use brickplan_shared::service::plan::POLICY_PLANNER;

/// The OpenAPI document with the rules applied (brick ids from `library`,
/// the server's).
pub fn document(library: &Library) -> Value {
    use utoipa::OpenApi;
    let mut doc = serde_json::to_value(super::ApiDoc::openapi()).unwrap_or(Value::Null);
    apply(&mut doc, library);
    doc
}

/// The library's brick ids.
fn brick_ids(library: &Library) -> Vec<u32> {
    (0..library.len()).map(|k| library.kind(k).id).collect()
}

/// The LDraw codes of the LEGO colours shapes and plans may name.
fn colour_codes() -> Vec<u32> {
    brickplan_shared::colour::CATALOGUE
        .iter()
        .map(|c| c.ldraw)
        .collect()
}

fn masks() -> Vec<Value> {
    Mask::PRESETS.iter().map(|m| json!(m.name())).collect()
}

/// The presets' names and [`Mask::VANILLA`].
fn mask_or_vanilla() -> Vec<Value> {
    let mut names = masks();
    names.push(json!(Mask::VANILLA));
    names
}

fn uint(min: u64, max: Option<u64>) -> Value {
    let mut v = json!({ "minimum": min });
    if let Some(max) = max {
        v["maximum"] = json!(max);
    }
    v
}

/// A design's name: 1 to [`NAME_MAX`] characters, not only white space.
fn name() -> Value {
    json!({ "minLength": 1, "maxLength": NAME_MAX, "pattern": "\\S" })
}

/// An inventory `{"<id>": count | null}`, ids from `ids`.
fn inventory(ids: &[u32]) -> Value {
    let names: Vec<String> = ids.iter().map(u32::to_string).collect();
    json!({
        "propertyNames": { "enum": names },
        "additionalProperties": {
            "type": ["integer", "null"], "format": "uint32", "minimum": 0, "maximum": u32::MAX,
        },
    })
}

fn reference(schema: &str, description: &str) -> Value {
    json!({ "$ref": format!("#/components/schemas/{schema}"), "description": description })
}

/// `(schema, property, rule)`: each rule is merged into the property's
/// schema (a property that may be `null` keeps `null` among its `enum`).
fn rules(library: &Library) -> Vec<(&'static str, &'static str, Value)> {
    let ids = brick_ids(library);
    // Seeds are u64: `format: int64` would cap them at 2^63 - 1.
    let seed = json!({ "format": "uint64", "minimum": 0, "maximum": u64::MAX });
    let planners: Vec<Value> = PlannerKind::ALL
        .iter()
        .map(|p| json!(p.name()))
        .chain([json!(POLICY_PLANNER)])
        .collect();
    let networks: Vec<Value> = NetworkKind::ALL.iter().map(|n| json!(n.name())).collect();
    let coordinate = json!({
        "minItems": 3, "maxItems": 3,
        "items": { "type": "integer", "minimum": 0, "maximum": MAX_SIDE - 1 },
    });
    let plan = |d: &str| reference("PlanInput", d);
    let volume = uint(0, Some(RobotModel::VOLUME_MAX.into()));
    vec![
        (
            "ShapeDoc",
            "size",
            json!({ "items": uint(1, Some(MAX_SIDE.into())) }),
        ),
        (
            "ShapeDoc",
            "voxels",
            json!({ "minItems": 1, "items": coordinate }),
        ),
        ("StepDoc", "brick_id", json!({ "enum": ids })),
        ("PlacementDoc", "brick_id", json!({ "enum": ids })),
        ("PaintDoc", "colour", json!({ "enum": colour_codes() })),
        ("PaintDoc", "voxels", json!({ "items": coordinate })),
        ("StepDoc", "colour", json!({ "enum": colour_codes() })),
        ("PlanDoc", "seed", seed.clone()),
        ("PlanRequest", "seed", seed.clone()),
        ("TrainRequest", "seed", seed.clone()),
        ("GenerateRequest", "seed", seed),
        ("StepDoc", "x", uint(0, Some((MAX_SIDE - 1).into()))),
        ("StepDoc", "y", uint(0, Some((MAX_SIDE - 1).into()))),
        ("StepDoc", "z", uint(0, Some((MAX_SIDE - 1).into()))),
        ("StepDoc", "ori", json!({ "enum": [0, 1] })),
        ("PlacementDoc", "ori", json!({ "enum": [0, 1] })),
        ("PlanRequest", "mask", json!({ "enum": masks() })),
        ("PlanRequest", "planner", json!({ "enum": planners })),
        ("PlanRequest", "inventory", inventory(&ids)),
        (
            "PlanRequest",
            "max_steps",
            uint(1, Some(PLAN_STEPS_MAX as u64)),
        ),
        (
            "PlanRequest",
            "iterations",
            json!({ "format": "uint32", "minimum": 1, "maximum": u32::MAX }),
        ),
        (
            "PlanRequest",
            "time_limit_s",
            json!({
                "exclusiveMinimum": 0, "maximum": ASYNC_LIMIT_S,
                "description": format!(
                    "Seconds (default {}; at most {SYNC_LIMIT_S}, or {ASYNC_LIMIT_S} for a job).",
                    super::DEFAULT_LIMIT_S
                ),
            }),
        ),
        ("CheckRequest", "plan", plan("The plan to replay.")),
        ("CheckRequest", "mask", json!({ "enum": masks() })),
        ("CheckRequest", "inventory", inventory(&ids)),
        (
            "MaskRequest",
            "plan_so_far",
            json!({ "anyOf": [
                reference("PlanInput", "The steps taken so far (may be empty)."),
                { "type": "null" },
            ] }),
        ),
        ("MaskRequest", "mask", json!({ "enum": masks() })),
        (
            "StabilityRequest",
            "structure",
            plan("The structure: a plan document (order does not matter)."),
        ),
        (
            "GenerateRequest",
            "count",
            uint(1, Some(GENERATE_MAX as u64)),
        ),
        (
            "GenerateRequest",
            "max_steps",
            uint(1, Some(GENERATE_STEPS_MAX as u64)),
        ),
        (
            "GenerateRequest",
            "size",
            json!({ "minItems": 3, "maxItems": 3, "items": uint(1, Some(SOLVE_SIDE.into())) }),
        ),
        ("DesignRequest", "name", name()),
        ("DesignUpdate", "name", name()),
        (
            "DesignPlanRequest",
            "plan",
            plan("A plan document (as `POST /plan` answers it) to store with the design."),
        ),
        (
            "StoredPlan",
            "plan",
            plan("The plan document as it was posted."),
        ),
        ("AuditRequest", "mask", json!({ "enum": masks() })),
        (
            "AuditRequest",
            "time_limit_s",
            json!({
                "exclusiveMinimum": 0, "maximum": super::models::AUDIT_LIMIT_S,
                "description": format!(
                    "Seconds the audit may take, the replay and the search for a proposal together (default {}; at most {}).",
                    super::DEFAULT_LIMIT_S, super::models::AUDIT_LIMIT_S
                ),
            }),
        ),
        ("ImportRequest", "name", name()),
        (
            "TrainRequest",
            "kind",
            json!({ "enum": [brickplan_shared::format::doc::JobKind::Train.name()] }),
        ),
        ("TrainRequest", "mask", json!({ "enum": mask_or_vanilla() })),
        ("TrainRequest", "network", json!({ "enum": networks })),
        ("TrainRequest", "steps", uint(1, Some(TRAIN_STEPS_MAX))),
        (
            "RobotModel",
            "press_kg",
            json!({ "minimum": 0, "maximum": RobotModel::PRESS_KG_MAX }),
        ),
        ("RobotModel", "grasps", json!({ "minItems": 1 })),
        (
            "RobotModel",
            "max_support_candidates",
            uint(0, Some(RobotModel::SUPPORT_CANDIDATES_MAX as u64)),
        ),
        ("Volume", "margin_long", volume.clone()),
        ("Volume", "margin_short", volume),
        // The tools reach at least one layer beyond the brick.
        (
            "Volume",
            "height",
            uint(1, Some(RobotModel::VOLUME_MAX.into())),
        ),
    ]
}

/// The schemas only the rules name: a plan and a step as the readers take
/// them.
fn components(library: &Library) -> Vec<(&'static str, Value)> {
    let ids = brick_ids(library);
    let coordinate = json!({ "type": "integer", "minimum": 0, "maximum": MAX_SIDE - 1 });
    vec![
        (
            "PlanInput",
            json!({
                "type": "object",
                "description": "A plan document as the readers take it: `steps` (each \
                    `{brick_id, x, y, z, ori}`), the other fields of a plan document optional. \
                    (A StableLego task graph, numeric keys to steps, is read too.)",
                "required": ["steps"],
                "properties": {
                    "shape": { "type": "string", "description": "Name of the shape it builds." },
                    "mask": {
                        "type": "string", "enum": mask_or_vanilla(),
                        "description": "The mask every step passed (`none`: a vanilla-RL policy's plan).",
                    },
                    "steps": {
                        "type": "array",
                        "items": { "$ref": "#/components/schemas/StepInput" },
                        "description": "The steps, in build order.",
                    },
                },
            }),
        ),
        (
            "StepInput",
            json!({
                "type": "object",
                "description": "A step as the readers take it: where the brick goes. Other fields \
                    (a step's score, the robot's grasp and support) are left to the check, which \
                    derives them again.",
                "required": ["brick_id", "x", "y", "z"],
                "properties": {
                    "brick_id": { "type": "integer", "enum": ids, "description": "The brick kind's id in the library." },
                    "x": coordinate, "y": coordinate, "z": coordinate,
                    "ori": { "type": "integer", "enum": [0, 1], "description": "Orientation: 0 along x, 1 along y (0 for square kinds)." },
                    "colour": {
                        "type": ["integer", "null"],
                        "enum": colour_codes().into_iter().map(Value::from).chain([Value::Null]).collect::<Vec<_>>(),
                        "description": "The brick's LEGO colour, an LDraw colour code (absent or null: unpainted).",
                    },
                },
            }),
        ),
    ]
}

/// Writes the rules, the extra schemas, the 422 of `POST /plan` (no plan,
/// or an invalid request) and the links into `doc`.
pub fn apply(doc: &mut Value, library: &Library) {
    for (schema, property, rule) in rules(library) {
        // Only onto what the types have (a test checks that each rule lands).
        if let Some(target) = doc.pointer_mut(&format!(
            "/components/schemas/{schema}/properties/{property}"
        )) {
            merge(target, rule);
        }
    }
    for (name, schema) in components(library) {
        doc["components"]["schemas"][name] = schema;
    }
    let no_plan = &mut doc["paths"]["/api/v1/plan"]["post"]["responses"]["422"]["content"]
        ["application/json"]["schema"];
    if no_plan.is_object() {
        *no_plan = json!({ "anyOf": [
            { "$ref": "#/components/schemas/NoPlanBody" },
            { "$ref": "#/components/schemas/ErrorBody" },
        ] });
    }
    // Query parameters: the export's format and step size; the booklet's
    // format, step size and paper.
    let largest = brickplan_shared::instructions::StepSize::LARGEST;
    let sizes = json!({ "pattern": format!("^[1-{largest}](\\.\\.=?[1-{largest}])?$") });
    let booklet = "/api/v1/designs/{id}/plans/{pid}/instructions";
    let export = "/api/v1/designs/{id}/plans/{pid}/export";
    for (path, name, rule) in [
        (
            export,
            "format",
            json!({ "enum": brickplan_shared::format::export::ExportFormat::NAMES }),
        ),
        (export, "bricks_per_step", sizes.clone()),
        (
            booklet,
            "format",
            json!({ "enum": crate::ops::INSTRUCTION_FORMATS }),
        ),
        (booklet, "page", json!({ "enum": ["a4", "letter"] })),
        (
            booklet,
            "colours",
            json!({ "enum": brickplan_shared::instructions::picture::Palette::NAMES }),
        ),
        (booklet, "bricks_per_step", sizes),
    ] {
        if let Some(params) = doc["paths"][path]["get"]["parameters"].as_array_mut() {
            for p in params.iter_mut().filter(|p| p["name"] == name) {
                merge(&mut p["schema"], rule.clone());
            }
        }
    }
    // An event of the stream: its name, and its data a `JobEvent` as JSON.
    let events = &mut doc["paths"]["/api/v1/jobs/{id}/events"]["get"]["responses"]["200"]
        ["content"]["text/event-stream"]["schema"];
    if events.is_object() {
        *events = json!({
            "type": "object",
            "required": ["event", "data"],
            "properties": {
                "event": { "type": "string", "enum": crate::server::jobs::EVENT_NAMES },
                "data": {
                    "type": "string",
                    "contentMediaType": "application/json",
                    "contentSchema": { "$ref": "#/components/schemas/JobEvent" },
                },
            },
        });
    }
    links(doc);
}

/// Merges `rule` into `target`: a reference is replaced; an `enum` keeps
/// `null` where the property may be `null`.
fn merge(target: &mut Value, rule: Value) {
    let Value::Object(rule) = rule else { return };
    if rule.contains_key("$ref") || rule.contains_key("anyOf") {
        *target = Value::Object(rule);
        return;
    }
    let nullable = target["type"]
        .as_array()
        .is_some_and(|t| t.iter().any(|t| t == "null"));
    let Value::Object(target) = target else {
        return;
    };
    for (key, mut value) in rule {
        if key == "enum" && nullable {
            if let Value::Array(values) = &mut value {
                values.push(Value::Null);
            }
        }
        match (target.get_mut(&key), value) {
            (Some(Value::Object(existing)), Value::Object(more)) => {
                for (k, v) in more {
                    existing.insert(k, v);
                }
            }
            (_, value) => {
                target.insert(key, value);
            }
        }
    }
}

/// OpenAPI links: from a created design, plan or job to the operations
/// that take its id.
fn links(doc: &mut Value) {
    let link = |operation: &str, parameters: Value| json!({ "operationId": operation, "parameters": parameters });
    let id = json!({ "id": "$response.body#/id" });
    let design_links = json!({
        "GetDesign": link("get_design", id.clone()),
        "UpdateDesign": link("put_design", id.clone()),
        "DeleteDesign": link("delete_design", id.clone()),
        "StorePlan": link("create_design_plan", id.clone()),
        "ListPlans": link("list_design_plans", id.clone()),
    });
    let stored = json!({ "id": "$response.body#/design_id", "pid": "$response.body#/id" });
    let plan_links = json!({
        "ExportPlan": link("export_design_plan", stored.clone()),
        "Instructions": link("design_plan_instructions", stored),
    });
    let job_links = json!({
        "GetJob": link("get_job", id.clone()),
        "CancelJob": link("cancel_job", id.clone()),
        "FollowJob": link("job_events", id),
    });
    let paths = &mut doc["paths"];
    for (path, method, status, links) in [
        ("/api/v1/designs", "post", "201", design_links),
        ("/api/v1/designs/{id}/plans", "post", "201", plan_links),
        ("/api/v1/jobs", "post", "202", job_links.clone()),
        ("/api/v1/plan", "post", "202", job_links),
    ] {
        let response = &mut paths[path][method]["responses"][status];
        if let Value::Object(r) = response {
            r.insert("links".into(), links);
        }
    }
    // Every stored policy's id, for `GET /policies/{id}`.
    let policies = &mut paths["/api/v1/policies"]["get"]["responses"]["200"];
    if let Value::Object(r) = policies {
        let mut l = Map::new();
        l.insert(
            "GetPolicy".into(),
            link("get_policy", json!({ "id": "$response.body#/0/id" })),
        );
        r.insert("links".into(), Value::Object(l));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use utoipa::OpenApi;

    #[test]
    fn every_rule_lands_on_a_property_the_types_have() {
        let library = Library::standard();
        let derived = serde_json::to_value(super::super::ApiDoc::openapi()).unwrap();
        for (schema, property, _) in rules(&library) {
            let path = format!("/components/schemas/{schema}/properties/{property}");
            assert!(derived.pointer(&path).is_some(), "no {path} for the rule");
        }
    }

    #[test]
    fn the_document_states_the_limits_the_handlers_check() {
        let doc = document(&Library::standard());
        let prop = |schema: &str, property: &str| {
            doc.pointer(&format!(
                "/components/schemas/{schema}/properties/{property}"
            ))
            .cloned()
            .unwrap_or(Value::Null)
        };
        assert_eq!(prop("PlanRequest", "max_steps")["maximum"], PLAN_STEPS_MAX);
        assert_eq!(prop("GenerateRequest", "count")["maximum"], GENERATE_MAX);
        assert_eq!(prop("DesignRequest", "name")["maxLength"], NAME_MAX);
        assert_eq!(prop("TrainRequest", "steps")["maximum"], TRAIN_STEPS_MAX);
        assert_eq!(prop("ShapeDoc", "size")["items"]["maximum"], MAX_SIDE);
        // A nullable name keeps `null` among the names.
        let masks = prop("PlanRequest", "mask")["enum"].clone();
        assert!(masks.as_array().unwrap().contains(&Value::Null), "{masks}");
        assert!(
            masks.as_array().unwrap().contains(&json!("full")),
            "{masks}"
        );
        // The brick ids are the library's.
        let ids = prop("StepDoc", "brick_id")["enum"].clone();
        assert_eq!(ids.as_array().unwrap().len(), Library::standard().len());
        // Every component a rule refers to exists.
        let text = doc.to_string();
        for name in [
            "PlanInput",
            "StepInput",
            "NoPlanBody",
            "ErrorBody",
            "JobEvent",
        ] {
            assert!(text.contains(&format!("#/components/schemas/{name}")));
            assert!(doc["components"]["schemas"][name].is_object(), "{name}");
        }
        // Links name operations that exist.
        let ids: Vec<String> = doc["paths"]
            .as_object()
            .unwrap()
            .values()
            .flat_map(|item| item.as_object().unwrap().values())
            .filter_map(|op| op["operationId"].as_str().map(str::to_string))
            .collect();
        let designs = &doc["paths"]["/api/v1/designs"]["post"]["responses"]["201"]["links"];
        for (_, link) in designs.as_object().unwrap() {
            let op = link["operationId"].as_str().unwrap();
            assert!(ids.iter().any(|i| i == op), "link to {op}");
        }
    }
}
