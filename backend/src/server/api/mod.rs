//! The REST API under `/api/v1`, a module and a router per resource:
//! [`solve`] (plan, check, stability, mask, generate), [`designs`] (and
//! their stored plans and exports), [`jobs`] (plan and training jobs, their
//! Server-Sent Events), [`policies`] and [`models`] (LDraw import and the
//! audit of an author's order). Handlers are thin: they parse the
//! interchange formats with the shared crate, hand solves to the pool, and
//! answer JSON. Here: the limits every resource shares, the request
//! helpers, health, the library and the OpenAPI document (generated from the
//! `#[utoipa::path]` attributes).

pub mod designs;
pub mod jobs;
pub mod models;
pub mod policies;
pub mod rules;
pub mod solve;

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use brickplan_shared::brick::Library;
use brickplan_shared::env::BuildState;
use brickplan_shared::format::doc::{
    CheckReport, GeneratedDoc, JobDoc, JobEvent, JobKind, JobStatus, LibraryAnswer, MaskAnswer,
    PlanAnswer, RejectedDoc, ShapeDoc, StabilityReport, TrainResult,
};
pub use brickplan_shared::format::doc::{
    Design, DesignRequest, ErrorBody, PlanRequest, TrainRequest,
};
use brickplan_shared::format::library::write_library;
use brickplan_shared::format::plan::{read_plan, write_step, Plan};
use brickplan_shared::format::shape::write_shape;
use brickplan_shared::grid::{Dims, Shape, MAX_SIDE};
use brickplan_shared::mask::{self};
use brickplan_shared::service::plan::{
    inventory_of, mask_of, shape_of, solvable_dims, time_limit_of,
};
use brickplan_shared::stability::Analyzer;
use futures_util::stream::{self, Stream};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use utoipa::{OpenApi, ToSchema};

use super::db::{PolicySummary, StoredPlan};
use super::error::{ApiError, JsonBody};
use super::jobs::{JobView, SolveBudget};
use super::AppState;
use crate::ops::{self};

pub use brickplan_shared::limits::{
    ASYNC_LIMIT_S, DEFAULT_LIMIT_S, PLAN_STEPS_MAX, SOLVE_SIDE, SYNC_LIMIT_S,
};
/// Most shapes one `generate` call makes.
pub const GENERATE_MAX: usize = 100;
/// Most bricks a structure (`stability`) or a replayed plan (`check`,
/// `mask`) may have: each step is a stability LP.
pub const STEPS_MAX: usize = 1024;
/// Most target voxels `mask` enumerates actions for.
pub const MASK_VOXELS_MAX: usize = 4096;
/// Largest number of bricks per generated shape (`generate`'s `max_steps`).
pub const GENERATE_STEPS_MAX: usize = 60;
/// Bricks per generated shape by default.
pub const GENERATE_STEPS_DEFAULT: usize = 30;
/// Longest design name, characters.
pub const NAME_MAX: usize = 200;

fn at_most_steps(plan: &Plan, field: &str) -> Result<(), ApiError> {
    if plan.steps.len() > STEPS_MAX {
        return Err(ApiError::invalid_with(
            format!("{field} too long"),
            json!({ "steps": plan.steps.len(), "limit": STEPS_MAX }),
        ));
    }
    Ok(())
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "brickplan",
        description = "Physically executable LEGO assembly sequences: plan, check, analyse; designs, plans and jobs."
    ),
    paths(
        health,
        library,
        openapi,
        solve::plan,
        solve::check,
        solve::stability,
        solve::mask_actions,
        solve::generate,
        designs::create_design,
        designs::list_designs,
        designs::get_design,
        designs::put_design,
        designs::delete_design,
        designs::create_design_plan,
        designs::list_design_plans,
        designs::export_design_plan,
        designs::design_plan_instructions,
        jobs::list_jobs,
        jobs::create_job,
        jobs::get_job,
        jobs::cancel_job,
        jobs::job_events,
        policies::list_policies,
        policies::get_policy,
        models::import,
        models::audit,
    ),
    components(schemas(
        PlanRequest,
        solve::CheckRequest,
        solve::StabilityRequest,
        solve::MaskRequest,
        solve::GenerateRequest,
        DesignRequest,
        designs::DesignUpdate,
        designs::DesignPlanRequest,
        TrainRequest,
        TrainResult,
        ErrorBody
    )),
    modifiers(&CommonErrors)
)]
pub struct ApiDoc;

/// The errors every operation of a kind may answer, before or beside its
/// handler: the `Host` check (403) everywhere; an unreadable body (400),
/// one over the limit (413) and one that is not JSON (415) wherever a body
/// is read; a path id that is not a 64-bit integer (400).
struct CommonErrors;

impl utoipa::Modify for CommonErrors {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::{ContentBuilder, Ref, ResponseBuilder};
        let error = |what: &str| {
            ResponseBuilder::new()
                .description(what)
                .content(
                    "application/json",
                    ContentBuilder::new()
                        .schema(Some(Ref::from_schema_name("ErrorBody")))
                        .build(),
                )
                .build()
        };
        for (path, item) in doc.paths.paths.iter_mut() {
            let has_id = path.contains('{');
            for op in [
                &mut item.get,
                &mut item.put,
                &mut item.post,
                &mut item.delete,
            ]
            .into_iter()
            .flatten()
            {
                let r = &mut op.responses.responses;
                let mut add = |status: &str, what: String| {
                    r.entry(status.to_string())
                        .or_insert_with(|| error(&what).into());
                };
                add(
                    "403",
                    "The Host is not an address of this server (`--allow-host`)".into(),
                );
                if op.request_body.is_some() {
                    add(
                        "400",
                        "The body is not JSON, or cannot be read (an HTTP-level fault the \
                         server's HTTP stack answers itself may come without a JSON body)"
                            .into(),
                    );
                    add(
                        "413",
                        format!("The body is over {} bytes", super::error::BODY_LIMIT),
                    );
                    add("415", "The body's Content-Type is not JSON".into());
                    add(
                        "408",
                        format!(
                            "The body did not arrive within {} s",
                            super::error::BODY_READ_TIMEOUT.as_secs()
                        ),
                    );
                } else if has_id {
                    add("400", "A path id is not a 64-bit integer".into());
                }
            }
        }
    }
}

fn plan_of(v: &Value, library: &Library, field: &str) -> Result<Plan, ApiError> {
    read_plan(v, library)
        .map_err(|e| ApiError::invalid(field.to_string(), e.under(field).to_string()))
}

/// [`time_limit_of`] as a duration.
fn time_limit(seconds: Option<f64>, max: f64) -> Result<Duration, ApiError> {
    Ok(Duration::from_secs_f64(time_limit_of(seconds, max)?))
}

/// Every resource's routes, to be nested under `/api/v1`.
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/health", get(health))
        .route("/library", get(library))
        .route("/openapi.json", get(openapi))
        .merge(solve::router())
        .merge(designs::router())
        .merge(jobs::router())
        .merge(policies::router())
        .merge(models::router())
}

/// `GET /health`'s answer.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
    /// The server's version.
    pub version: String,
    /// Concurrent solves.
    pub workers: usize,
    /// Waiting solves allowed.
    pub queue_limit: usize,
    /// Solves in flight or waiting.
    pub load: usize,
    /// Jobs marked interrupted at start-up.
    pub interrupted_at_start: usize,
    /// `sqlite` (the embedded file; this server runs jobs) or `postgres`
    /// (the shared store; `brickplan worker`s run jobs).
    pub store: String,
}

/// Liveness and load.
#[utoipa::path(get, path = "/api/v1/health", responses((status = 200, description = "The server is up", body = Health)))]
pub async fn health(State(s): State<Arc<AppState>>) -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        workers: s.pool.workers,
        queue_limit: s.pool.queue,
        load: s.pool.load(),
        interrupted_at_start: s.interrupted_at_start,
        store: if s.db.queued() { "postgres" } else { "sqlite" }.into(),
    })
}

/// The brick library (the standard eight kinds).
#[utoipa::path(get, path = "/api/v1/library", responses((status = 200, description = "Brick kinds: id, name, size, mass, LDraw part, colour", body = LibraryAnswer)))]
pub async fn library(State(s): State<Arc<AppState>>) -> Json<LibraryAnswer> {
    Json(write_library(&s.library))
}

/// This document.
#[utoipa::path(get, path = "/api/v1/openapi.json", responses((status = 200, description = "OpenAPI 3 document", body = Object)))]
pub async fn openapi(State(s): State<Arc<AppState>>) -> Response {
    Json(rules::document(&s.library)).into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refs<'a>(v: &'a Value, out: &mut Vec<&'a str>) {
        match v {
            Value::Object(m) => {
                if let Some(Value::String(r)) = m.get("$ref") {
                    out.push(r);
                }
                m.values().for_each(|x| refs(x, out));
            }
            Value::Array(a) => a.iter().for_each(|x| refs(x, out)),
            _ => {}
        }
    }

    #[test]
    fn every_json_answer_has_a_schema_and_every_reference_resolves() {
        let doc = rules::document(&Library::standard());
        let schemas = &doc["components"]["schemas"];
        let mut missing = Vec::new();
        for (path, ops) in doc["paths"].as_object().unwrap() {
            for (method, op) in ops.as_object().unwrap() {
                for (status, r) in op["responses"].as_object().unwrap() {
                    let typed = r["content"]
                        .as_object()
                        .is_some_and(|c| c.values().all(|m| !m["schema"].is_null()));
                    // 204 and file downloads (exports, booklets) have no
                    // JSON body; everything else answers a typed document.
                    let file = (path.ends_with("/export") || path.ends_with("/instructions"))
                        && status == "200";
                    if status != "204" && !file && !typed {
                        missing.push(format!("{method} {path} {status}"));
                    }
                }
            }
        }
        assert!(missing.is_empty(), "answers without a schema: {missing:?}");
        let mut all = Vec::new();
        refs(&doc, &mut all);
        assert!(all.len() > 20, "{} references", all.len());
        for r in all {
            let name = r.trim_start_matches("#/components/schemas/");
            assert!(schemas.get(name).is_some(), "{r} does not resolve");
        }
        for name in [
            "PlanAnswer",
            "CheckReport",
            "StabilityReport",
            "JobDoc",
            "ShapeDoc",
        ] {
            assert!(schemas.get(name).is_some(), "{name} is in the document");
        }
        let status = &schemas["JobStatus"]["enum"];
        assert_eq!(status.as_array().map(Vec::len), Some(6), "{status}");
    }

    /// Each typed document and the section of docs/formats.md that documents
    /// it.
    const DOCUMENTED: &[(&str, &str)] = &[
        ("PlacementDoc", "## Coordinates"),
        ("BrickKind", "## Brick library"),
        ("LibraryAnswer", "## Brick library"),
        ("ShapeDoc", "## Shape"),
        ("PaintDoc", "## Shape"),
        ("PlanDoc", "## Plan (an"),
        ("StepDoc", "## Plan (an"),
        ("PlanInput", "## Plan (an"),
        ("StepInput", "## Plan (an"),
        ("PlanStats", "## Plan (an"),
        ("StabilityReport", "## Structure"),
        ("CheckReport", "## Check report"),
        ("CheckedStep", "## Check report"),
        ("FaultDoc", "## Check report"),
        ("PlanRequest", "## Plan request"),
        ("PlanAnswer", "## Plan request"),
        ("NoPlanBody", "## Plan request"),
        ("NoPlanDetail", "## Plan request"),
        ("NoPlanKind", "## Plan request"),
        ("LimitDoc", "## Plan request"),
        ("ErrorBody", "## Plan request"),
        ("MaskAnswer", "## Mask answer"),
        ("RejectedDoc", "## Mask answer"),
        ("TrainRequest", "## Jobs"),
        ("JobDoc", "## Jobs"),
        ("JobStatus", "## Jobs"),
        ("JobKind", "## Jobs"),
        ("JobProgress", "## Jobs"),
        ("JobEvent", "## Jobs"),
        ("TrainResult", "## Jobs"),
        ("CurvePointDoc", "## Jobs"),
        ("Design", "## Stored"),
        ("StoredPlan", "## Stored"),
        ("PolicySummary", "## Stored"),
        ("Health", "## Stored"),
        ("RobotModel", "## Robot model"),
        ("Volume", "## Robot model"),
        ("Grasp", "## Robot model"),
        ("ImportAnswer", "## LDraw import"),
        ("ImportRequest", "## LDraw import"),
        ("StepRangeDoc", "## LDraw import"),
        ("UnsupportedLineDoc", "## LDraw import"),
        ("AuditRequest", "## LDraw import"),
        ("AuditAnswer", "## LDraw import"),
        ("AuditFaultDoc", "## LDraw import"),
        ("ProposalDoc", "## LDraw import"),
        ("MovedDoc", "## LDraw import"),
    ];

    /// Request and answer bodies of one endpoint each, documented by the
    /// OpenAPI document alone (their fields are documents above).
    const API_ONLY: &[&str] = &[
        "CheckRequest",
        "StabilityRequest",
        "MaskRequest",
        "GenerateRequest",
        "GenerateAnswer",
        "GeneratedDoc",
        "DesignRequest",
        "DesignUpdate",
        "DesignPlanRequest",
    ];

    #[test]
    fn docs_formats_md_names_every_field_of_every_typed_document() {
        let text = include_str!("../../../../docs/formats.md");
        let section = |heading: &str| -> &str {
            let start = text
                .find(heading)
                .unwrap_or_else(|| panic!("docs/formats.md has no section {heading:?}"));
            let rest = &text[start + heading.len()..];
            &rest[..rest.find("\n## ").unwrap_or(rest.len())]
        };
        let doc = rules::document(&Library::standard());
        let schemas = doc["components"]["schemas"].as_object().unwrap();
        let mut undocumented = Vec::new();
        for (name, schema) in schemas {
            if API_ONLY.contains(&name.as_str()) {
                continue;
            }
            let Some((_, heading)) = DOCUMENTED.iter().find(|(n, _)| n == name) else {
                undocumented.push(format!("{name}: no section"));
                continue;
            };
            let body = section(heading);
            // Field names (objects) and values (string enums).
            let mut names: Vec<String> = schema["properties"]
                .as_object()
                .map(|p| p.keys().cloned().collect())
                .unwrap_or_default();
            names.extend(
                schema["enum"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(|v| v.as_str().map(str::to_string)),
            );
            assert!(
                !names.is_empty() || schema.get("allOf").is_some(),
                "{name}: no fields in its schema: {schema}"
            );
            for f in names {
                if !(body.contains(&format!("`{f}`")) || body.contains(&format!("\"{f}\""))) {
                    undocumented.push(format!("{name}.{f} (in {heading})"));
                }
            }
        }
        assert!(
            undocumented.is_empty(),
            "docs/formats.md does not name: {undocumented:#?}"
        );
        for (name, _) in DOCUMENTED {
            assert!(
                schemas.contains_key(*name),
                "{name} is not a schema any more"
            );
        }
    }
}
