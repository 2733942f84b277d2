//! The REST API under `/api/v1`: thin handlers that parse the interchange
//! formats with the shared crate, hand solves to the pool, and answer JSON.
//! The OpenAPI document is generated from the `#[utoipa::path]` attributes.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use brickplan_shared::brick::{Inventory, Library};
use brickplan_shared::env::{State as PlanState, DEFAULT_MAX_STEPS};
use brickplan_shared::format::library::{read_inventory, write_library};
use brickplan_shared::format::plan::{read_plan, write_step, Plan};
use brickplan_shared::format::policy::read_policy;
use brickplan_shared::format::shape::{read_shape, write_shape};
use brickplan_shared::grid::{Dims, Shape, MAX_SIDE};
use brickplan_shared::mask::robot::RobotModel;
use brickplan_shared::mask::{self, Mask};
use brickplan_shared::plan::deploy::PolicyPlanner;
use brickplan_shared::plan::explain::{limits_hit, why_no_plan, LimitHit};
use brickplan_shared::plan::{PlanError, PlannerKind};
use brickplan_shared::stability::Analyzer;
use futures_util::stream::{self, Stream};
use serde::Deserialize;
use serde_json::{json, Value};
use utoipa::{OpenApi, ToSchema};

use super::error::{ApiError, JsonBody};
use super::jobs::{JobView, SolveBudget};
use super::AppState;
use crate::ops::{self, PlanSettings};

/// Largest side of a grid the solver endpoints accept (`plan`, `mask`,
/// `check`, `generate`).
pub const SOLVE_SIDE: u32 = 64;
/// Longest synchronous solve, seconds.
pub const SYNC_LIMIT_S: f64 = 60.0;
/// Longest asynchronous solve (a job), seconds.
pub const ASYNC_LIMIT_S: f64 = 600.0;
/// Default solve time, seconds.
pub const DEFAULT_LIMIT_S: f64 = 10.0;
/// Most shapes one `generate` call makes.
pub const GENERATE_MAX: usize = 100;
/// Most bricks a structure (`stability`) or a replayed plan (`check`,
/// `mask`) may have: each step is a stability LP.
pub const STEPS_MAX: usize = 1024;
/// Most target voxels `mask` enumerates actions for.
pub const MASK_VOXELS_MAX: usize = 4096;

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
        plan,
        check,
        stability,
        mask_actions,
        generate,
        create_design,
        list_designs,
        get_design,
        put_design,
        delete_design,
        create_design_plan,
        list_design_plans,
        list_jobs,
        create_job,
        get_job,
        cancel_job,
        job_events,
        list_policies,
        get_policy,
    ),
    components(schemas(
        PlanRequest,
        CheckRequest,
        StabilityRequest,
        MaskRequest,
        GenerateRequest,
        DesignRequest,
        DesignUpdate,
        DesignPlanRequest,
        JobRequest,
        ErrorBody
    ))
)]
pub struct ApiDoc;

/// Every error body.
#[derive(ToSchema)]
#[allow(dead_code)]
pub struct ErrorBody {
    /// What went wrong, in one line.
    error: String,
    /// The field, reason or limit.
    #[schema(value_type = Object)]
    detail: Value,
}

fn mask_of(name: Option<&str>) -> Result<Mask, ApiError> {
    name.map_or(Ok(Mask::Full), |m| {
        m.parse().map_err(|e: String| ApiError::invalid("mask", e))
    })
}

fn shape_of(v: &Value, library: &Library, solve: bool) -> Result<Shape, ApiError> {
    let shape =
        read_shape(v, library).map_err(|e| ApiError::invalid("shape", format!("shape.{e}")))?;
    let d = shape.dims();
    if solve && (d.x > SOLVE_SIDE || d.y > SOLVE_SIDE || d.z > SOLVE_SIDE) {
        return Err(ApiError::invalid_with(
            "shape too large to solve",
            json!({ "size": [d.x, d.y, d.z], "limit": [SOLVE_SIDE, SOLVE_SIDE, SOLVE_SIDE] }),
        ));
    }
    Ok(shape)
}

fn plan_of(v: &Value, library: &Library, field: &str) -> Result<Plan, ApiError> {
    read_plan(v, library).map_err(|e| ApiError::invalid(field.to_string(), format!("{field}.{e}")))
}

fn inventory_of(
    v: Option<&Value>,
    library: &Library,
) -> Result<Option<brickplan_shared::brick::Inventory>, ApiError> {
    v.map(|v| read_inventory(v, library))
        .transpose()
        .map_err(|e| ApiError::invalid("inventory", format!("inventory.{e}")))
}

fn time_limit(seconds: Option<f64>, max: f64) -> Result<Duration, ApiError> {
    let s = seconds.unwrap_or(DEFAULT_LIMIT_S);
    if !(s.is_finite() && s > 0.0 && s <= max) {
        return Err(ApiError::invalid_with(
            "time_limit_s out of range",
            json!({ "time_limit_s": s, "min_exclusive": 0, "max": max }),
        ));
    }
    Ok(Duration::from_secs_f64(s))
}

/// Liveness and load.
#[utoipa::path(get, path = "/api/v1/health", responses((status = 200, description = "The server is up")))]
pub async fn health(State(s): State<Arc<AppState>>) -> Json<Value> {
    Json(json!({
        "status": "ok",
        "version": env!("CARGO_PKG_VERSION"),
        "workers": s.pool.workers,
        "queue_limit": s.pool.queue,
        "load": s.pool.load(),
        "interrupted_at_start": s.interrupted_at_start,
    }))
}

/// The brick library (the standard eight kinds).
#[utoipa::path(get, path = "/api/v1/library", responses((status = 200, description = "Brick kinds: id, name, size, mass, LDraw part, colour")))]
pub async fn library(State(s): State<Arc<AppState>>) -> Json<Value> {
    Json(write_library(&s.library))
}

/// This document.
#[utoipa::path(get, path = "/api/v1/openapi.json", responses((status = 200, description = "OpenAPI 3 document")))]
pub async fn openapi() -> Response {
    match ApiDoc::openapi().to_json() {
        Ok(text) => ([(header::CONTENT_TYPE, "application/json")], text).into_response(),
        Err(e) => ApiError::internal(e).into_response(),
    }
}

/// `POST /plan` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct PlanRequest {
    /// The target shape `{name, size, voxels}` (or a StableLego task graph).
    #[schema(value_type = Object)]
    pub shape: Value,
    /// `intuitive`, `operable`, `heuristic`, `full` (default) or `robot`.
    pub mask: Option<String>,
    /// `search` (default), `mcts`, or `policy` (a stored policy, `policy_id`).
    pub planner: Option<String>,
    /// With planner `policy`: the stored policy (`GET /api/v1/policies`).
    pub policy_id: Option<i64>,
    /// Inventory `{"<id>": count}` (`null`: unlimited); by default the
    /// paper's counts for a shape at the paper's scale, else unlimited.
    #[schema(value_type = Option<Object>)]
    pub inventory: Option<Value>,
    /// Step limit; by default 60 (the paper's) for a shape at the paper's
    /// scale, else one step per voxel.
    pub max_steps: Option<usize>,
    /// Planner seed.
    pub seed: Option<u64>,
    /// Seconds (default 10; at most 60, or 600 for a job).
    pub time_limit_s: Option<f64>,
    /// MCTS rollouts per decision.
    pub iterations: Option<u32>,
    /// Robot model for the `robot` mask.
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
}

/// `?async=true` turns a solve into a job.
#[derive(Debug, Deserialize)]
pub struct AsyncQuery {
    /// Answer 202 with a job instead of waiting.
    #[serde(rename = "async", default)]
    pub run_async: bool,
}

/// A parsed plan request.
pub struct PlanJob {
    state: PlanState,
    settings: PlanSettings,
    limit: Duration,
    /// Planner `policy`: the stored policy as a planner.
    policy: Option<PolicyPlanner>,
}

/// The stored policy `id` as a planner for `target` under `mask` (a
/// vanilla-RL policy deploys unmasked).
fn stored_policy(
    db: &super::db::Db,
    id: Option<i64>,
    target: &Shape,
    library: &Library,
    mask: Mask,
) -> Result<PolicyPlanner, ApiError> {
    let id = id.ok_or_else(|| {
        ApiError::invalid(
            "policy_id",
            "policy_id: planner \"policy\" needs a stored policy's id (GET /api/v1/policies)",
        )
    })?;
    let doc = db
        .policy(id)?
        .ok_or_else(|| ApiError::not_found("policy", id))?;
    let (net, meta) =
        read_policy(&doc).map_err(|e| ApiError::internal(format!("stored policy {id}: {e}")))?;
    ops::policy_planner(net, &meta, target, library, mask)
        .map_err(|e| ApiError::invalid("policy_id", format!("policy_id: policy {id} was {e}")))
}

fn parse_plan_request(
    r: &PlanRequest,
    library: &Library,
    db: &super::db::Db,
    max_limit: f64,
) -> Result<PlanJob, ApiError> {
    let target = shape_of(&r.shape, library, true)?;
    let mask = mask_of(r.mask.as_deref())?;
    let (planner, policy) = match r.planner.as_deref() {
        None => (PlannerKind::Search, None),
        Some("policy") => (
            PlannerKind::Search,
            Some(stored_policy(db, r.policy_id, &target, library, mask)?),
        ),
        Some(p) => (
            p.parse()
                .map_err(|e: String| ApiError::invalid("planner", e))?,
            None,
        ),
    };
    let inventory = inventory_of(r.inventory.as_ref(), library)?;
    if r.max_steps.is_some_and(|n| !(1..=10_000).contains(&n)) {
        return Err(ApiError::invalid(
            "max_steps",
            "max_steps: expected 1..=10000",
        ));
    }
    let mut state = ops::start_state(library.clone(), target, inventory, r.max_steps);
    if let Some(v) = &r.robot {
        let model: RobotModel = serde_json::from_value(v.clone())
            .map_err(|e| ApiError::invalid("robot", format!("robot: {e}")))?;
        model
            .validate()
            .map_err(|e| ApiError::invalid("robot", format!("robot.{e}")))?;
        state.robot = model;
    }
    Ok(PlanJob {
        state,
        settings: PlanSettings {
            mask,
            planner,
            seed: r.seed.unwrap_or(0),
            iterations: r
                .iterations
                .unwrap_or(brickplan_shared::plan::mcts::DEFAULT_ITERATIONS),
        },
        limit: time_limit(r.time_limit_s, max_limit)?,
        policy,
    })
}

/// A failed plan as an error body: the reason in words and its kind.
fn no_plan(e: &PlanError, start: &PlanState, mask: Mask) -> Value {
    let kind = match e {
        PlanError::TimeLimit { .. } => "time_limit",
        PlanError::Impossible(_) => "impossible",
        PlanError::Exhausted { .. } => "exhausted",
        PlanError::PolicyStuck { .. } => "policy_stuck",
    };
    let mut detail =
        json!({ "kind": kind, "reason": why_no_plan(start, e, mask, &Analyzer::new()) });
    if let PlanError::TimeLimit {
        best_covered,
        target,
        ..
    } = e
    {
        detail["best_covered"] = json!(best_covered);
        detail["target"] = json!(target);
    }
    // The limits it ran into, by the request field that raises each.
    let limits: Vec<Value> = limits_hit(start, e)
        .iter()
        .map(|hit| match hit {
            LimitHit::Steps { limit, needed } => json!({
                "field": "max_steps", "value": limit, "needed": needed, "reason": hit.to_string(),
            }),
            LimitHit::Inventory { ran_out, .. } => json!({
                "field": "inventory", "ran_out": ran_out, "reason": hit.to_string(),
            }),
        })
        .collect();
    if !limits.is_empty() {
        detail["limits"] = json!(limits);
    }
    json!({ "error": "no plan", "detail": detail })
}

fn solve_plan(job: PlanJob, ctl: Option<Arc<super::jobs::JobCtl>>) -> Result<Value, Value> {
    let mut budget = SolveBudget::new(job.limit, ctl);
    let mask = job.settings.mask;
    let out = match job.policy {
        Some(mut p) => ops::plan_with(
            job.state,
            &mut p,
            "policy",
            mask,
            job.settings.seed,
            &mut budget,
        ),
        None => ops::plan(job.state, job.settings, &mut budget),
    };
    match out {
        Ok(doc) => {
            let stats = doc["stats"].clone();
            Ok(json!({ "plan": doc, "stats": stats }))
        }
        Err(no) => Err(no_plan(&no.error, &no.start, mask)),
    }
}

/// Plans a shape: synchronously within the time budget, or as a job with
/// `?async=true` (202 with the job; follow `/jobs/{id}/events`).
#[utoipa::path(post, path = "/api/v1/plan", request_body = PlanRequest,
    params(("async" = Option<bool>, Query, description = "Run as a job")),
    responses(
        (status = 200, description = "`{plan, stats}`"),
        (status = 202, description = "The job (with `?async=true`)"),
        (status = 422, description = "Invalid request, or no plan (`detail.kind`, `detail.reason`)", body = ErrorBody),
        (status = 503, description = "Solver queue full (Retry-After)", body = ErrorBody),
    ))]
pub async fn plan(
    State(s): State<Arc<AppState>>,
    Query(q): Query<AsyncQuery>,
    JsonBody(r): JsonBody<PlanRequest>,
) -> Result<Response, ApiError> {
    let max = if q.run_async {
        ASYNC_LIMIT_S
    } else {
        SYNC_LIMIT_S
    };
    let job = parse_plan_request(&r, &s.library, &s.db, max)?;
    let ticket = s.pool.admit()?;
    if q.run_async {
        let request = serde_json::to_value(
            json!({ "shape": r.shape, "mask": r.mask, "planner": r.planner,
                "policy_id": r.policy_id }),
        )
        .unwrap_or(Value::Null);
        let id = s.db.create_job("plan", &request)?;
        let ctl = s.jobs.start(id);
        let state = s.clone();
        tokio::spawn(async move {
            let ctl2 = ctl.clone();
            let out = state
                .pool
                .run(ticket, move || {
                    ctl2.view.send_modify(|v| v.status = "running");
                    solve_plan(job, Some(ctl2))
                })
                .await;
            let (status, result, error) = match out {
                Ok(Ok(doc)) => ("done", Some(doc), None),
                Ok(Err(_)) if ctl.cancel.load(Ordering::Relaxed) => (
                    "cancelled",
                    None,
                    Some(json!({ "error": "cancelled", "detail": "cancelled by a client" })),
                ),
                Ok(Err(e)) => ("failed", None, Some(e)),
                Err(e) => (
                    "failed",
                    None,
                    Some(json!({ "error": e.error, "detail": e.detail })),
                ),
            };
            finish_job(&state, &ctl, id, status, result, error);
        });
        return accepted(&s, id);
    }
    match s.pool.run(ticket, move || solve_plan(job, None)).await? {
        Ok(doc) => Ok(Json(doc).into_response()),
        Err(body) => Ok((StatusCode::UNPROCESSABLE_ENTITY, Json(body)).into_response()),
    }
}

/// `POST /check` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct CheckRequest {
    /// The target shape.
    #[schema(value_type = Object)]
    pub shape: Value,
    /// The plan to replay.
    #[schema(value_type = Object)]
    pub plan: Value,
    /// The mask (default `full`).
    pub mask: Option<String>,
    /// Inventory `{"<id>": count}` (`null`: unlimited); by default the
    /// paper's counts for a shape at the paper's scale, else unlimited.
    #[schema(value_type = Option<Object>)]
    pub inventory: Option<Value>,
    /// Step limit; by default 60 (the paper's) for a shape at the paper's
    /// scale, else one step per voxel.
    pub max_steps: Option<usize>,
}

/// Replays a plan and checks every step against the mask.
#[utoipa::path(post, path = "/api/v1/check", request_body = CheckRequest,
    responses((status = 200, description = "`{valid, mask, steps, fault}`"), (status = 422, body = ErrorBody)))]
pub async fn check(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<CheckRequest>,
) -> Result<Json<Value>, ApiError> {
    let target = shape_of(&r.shape, &s.library, true)?;
    let plan = plan_of(&r.plan, &s.library, "plan")?;
    at_most_steps(&plan, "plan")?;
    let mask = mask_of(r.mask.as_deref())?;
    let inventory = inventory_of(r.inventory.as_ref(), &s.library)?;
    let state = ops::start_state(s.library.clone(), target, inventory, r.max_steps);
    let ticket = s.pool.admit()?;
    let (_, report) = s
        .pool
        .run(ticket, move || ops::check(state, &plan, mask))
        .await?;
    Ok(Json(report))
}

/// `POST /stability` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct StabilityRequest {
    /// The structure: a plan document (order does not matter).
    #[schema(value_type = Object)]
    pub structure: Value,
}

/// StableLego's force model on a structure: per-brick scores, the weakest
/// brick and why.
#[utoipa::path(post, path = "/api/v1/stability", request_body = StabilityRequest,
    responses((status = 200, description = "`{scores, stable, weakest, weakest_reason, ...}`"), (status = 422, body = ErrorBody)))]
pub async fn stability(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<StabilityRequest>,
) -> Result<Json<Value>, ApiError> {
    let plan = plan_of(&r.structure, &s.library, "structure")?;
    at_most_steps(&plan, "structure")?;
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    let out = s
        .pool
        .run(ticket, move || ops::stability(&plan, &library))
        .await?;
    out.map(Json)
        .map_err(|e| ApiError::invalid("structure", format!("structure.{e}")))
}

/// `POST /mask` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct MaskRequest {
    /// The target shape.
    #[schema(value_type = Object)]
    pub shape: Value,
    /// The steps taken so far (a plan document; may be empty).
    #[schema(value_type = Option<Object>)]
    pub plan_so_far: Option<Value>,
    /// The mask (default `full`).
    pub mask: Option<String>,
    /// Also list every rejected candidate covering an uncovered voxel, with
    /// the constraint and reason.
    #[serde(default)]
    pub reasons: bool,
}

/// The valid actions after a partial build, and on request why every other
/// candidate is rejected.
#[utoipa::path(post, path = "/api/v1/mask", request_body = MaskRequest,
    responses((status = 200, description = "`{valid: [placement], rejected?: [{placement, constraint, reason}]}`"), (status = 422, body = ErrorBody)))]
pub async fn mask_actions(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<MaskRequest>,
) -> Result<Json<Value>, ApiError> {
    let target = shape_of(&r.shape, &s.library, true)?;
    let mask = mask_of(r.mask.as_deref())?;
    if target.voxels.len() > MASK_VOXELS_MAX {
        return Err(ApiError::invalid_with(
            "shape too large for the mask",
            json!({ "voxels": target.voxels.len(), "limit": MASK_VOXELS_MAX }),
        ));
    }
    let so_far = match &r.plan_so_far {
        Some(v) => {
            let p = plan_of(v, &s.library, "plan_so_far")?;
            at_most_steps(&p, "plan_so_far")?;
            p.steps
        }
        None => Vec::new(),
    };
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    let reasons = r.reasons;
    s.pool
        .run(ticket, move || {
            let mut state = ops::start_state(library.clone(), target, None, Some(usize::MAX));
            let analyzer = Analyzer::new();
            for (i, p) in so_far.iter().enumerate() {
                if let Err(rej) = mask::check_step(&mut state, p, mask, &analyzer) {
                    return Err(ApiError::invalid(
                        "plan_so_far is not valid under the mask",
                        format!("plan_so_far.steps[{i}]: {rej}"),
                    ));
                }
                state.apply(*p);
            }
            let valid = mask::valid_actions(&mut state, mask, &analyzer);
            let mut out = json!({
                "mask": mask.name(),
                "steps_so_far": so_far.len(),
                "valid": valid.iter().map(|p| write_step(p, &library)).collect::<Vec<_>>(),
            });
            if reasons {
                let mut seen = std::collections::HashSet::new();
                let mut rejected = Vec::new();
                let cells: Vec<_> = state
                    .target
                    .voxels
                    .iter()
                    .filter(|c| !state.built.contains(*c))
                    .collect();
                for c in cells {
                    for p in mask::placements_covering(&state, c) {
                        if valid.contains(&p) || !seen.insert(p) {
                            continue;
                        }
                        if let Err(rej) = mask::check_step(&mut state, &p, mask, &analyzer) {
                            rejected.push(json!({
                                "placement": write_step(&p, &library),
                                "constraint": rej.constraint().name(),
                                "reason": rej.to_string(),
                            }));
                        }
                    }
                }
                out["rejected"] = Value::Array(rejected);
            }
            Ok(out)
        })
        .await?
        .map(Json)
}

/// `POST /generate` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct GenerateRequest {
    /// Shapes to make (1..=100).
    pub count: usize,
    /// Largest number of bricks per shape (default 30).
    pub max_steps: Option<usize>,
    /// Seed (default 0).
    pub seed: Option<u64>,
    /// Workspace `[X, Y, Z]` (default `[20, 20, 10]`).
    pub size: Option<[u32; 3]>,
}

/// Random buildable shapes grown under the full mask, each with its witness
/// plan.
#[utoipa::path(post, path = "/api/v1/generate", request_body = GenerateRequest,
    responses((status = 200, description = "`{shapes: [{shape, plan}]}`"), (status = 422, body = ErrorBody)))]
pub async fn generate(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<GenerateRequest>,
) -> Result<Json<Value>, ApiError> {
    if !(1..=GENERATE_MAX).contains(&r.count) {
        return Err(ApiError::invalid(
            "count",
            format!("count: expected 1..={GENERATE_MAX}"),
        ));
    }
    let max_steps = r.max_steps.unwrap_or(30);
    if !(1..=60).contains(&max_steps) {
        return Err(ApiError::invalid("max_steps", "max_steps: expected 1..=60"));
    }
    let [x, y, z] = r.size.unwrap_or([20, 20, 10]);
    if [x, y, z]
        .iter()
        .any(|&v| v == 0 || v > SOLVE_SIDE.min(MAX_SIDE))
    {
        return Err(ApiError::invalid(
            "size",
            format!("size: each side in 1..={SOLVE_SIDE}"),
        ));
    }
    let dims =
        Dims::new(x, y, z).map_err(|e| ApiError::invalid("size", e.at("size").to_string()))?;
    let (count, seed) = (r.count, r.seed.unwrap_or(0));
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    s.pool
        .run(ticket, move || {
            let inventory = brickplan_shared::brick::Inventory::paper(&library);
            let analyzer = Analyzer::new();
            let mut shapes = Vec::new();
            for i in 0..count {
                let name = format!("gen_{i:03}");
                let (shape, plan) = ops::generate_one(
                    &name,
                    &library,
                    &inventory,
                    dims,
                    max_steps,
                    (seed, i),
                    &analyzer,
                )
                .map_err(|e| ApiError::invalid("generate", e.to_string()))?;
                shapes.push(json!({ "shape": shape, "plan": plan }));
            }
            Ok(json!({ "shapes": shapes }))
        })
        .await?
        .map(Json)
}

/// `POST /designs` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct DesignRequest {
    /// A name for people.
    pub name: String,
    /// The shape.
    #[schema(value_type = Object)]
    pub shape: Value,
    /// Free text.
    pub notes: Option<String>,
}

/// `PUT /designs/{id}` body: the fields to change.
#[derive(Debug, Deserialize, ToSchema)]
pub struct DesignUpdate {
    /// New name.
    pub name: Option<String>,
    /// New shape.
    #[schema(value_type = Option<Object>)]
    pub shape: Option<Value>,
    /// New notes.
    pub notes: Option<String>,
}

fn check_name(name: &str) -> Result<(), ApiError> {
    if name.trim().is_empty() || name.len() > 200 {
        return Err(ApiError::invalid(
            "name",
            "name: expected 1..=200 characters",
        ));
    }
    Ok(())
}

/// Stores a design; answers it with its `id`.
#[utoipa::path(post, path = "/api/v1/designs", request_body = DesignRequest,
    responses((status = 201, description = "The stored design `{id, name, shape, notes, created, updated}`"), (status = 422, body = ErrorBody)))]
pub async fn create_design(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<DesignRequest>,
) -> Result<Response, ApiError> {
    check_name(&r.name)?;
    let shape = write_shape(&shape_of(&r.shape, &s.library, false)?);
    let d =
        s.db.create_design(&r.name, &shape, r.notes.as_deref().unwrap_or(""))?;
    Ok((StatusCode::CREATED, Json(d)).into_response())
}

/// Every design (without shapes).
#[utoipa::path(get, path = "/api/v1/designs", responses((status = 200, description = "`[{id, name, notes, created, updated}]`")))]
pub async fn list_designs(State(s): State<Arc<AppState>>) -> Result<Json<Value>, ApiError> {
    Ok(Json(Value::Array(s.db.designs()?)))
}

/// One design.
#[utoipa::path(get, path = "/api/v1/designs/{id}", params(("id" = i64, Path, description = "Design id")),
    responses((status = 200, description = "The design"), (status = 404, body = ErrorBody)))]
pub async fn get_design(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Value>, ApiError> {
    s.db.design(id)?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("design", id))
}

/// Changes a design's name, shape or notes.
#[utoipa::path(put, path = "/api/v1/designs/{id}", params(("id" = i64, Path, description = "Design id")), request_body = DesignUpdate,
    responses((status = 200, description = "The updated design"), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn put_design(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
    JsonBody(r): JsonBody<DesignUpdate>,
) -> Result<Json<Value>, ApiError> {
    if let Some(n) = &r.name {
        check_name(n)?;
    }
    let shape = r
        .shape
        .as_ref()
        .map(|v| shape_of(v, &s.library, false).map(|sh| write_shape(&sh)))
        .transpose()?;
    if !s
        .db
        .update_design(id, r.name.as_deref(), shape.as_ref(), r.notes.as_deref())?
    {
        return Err(ApiError::not_found("design", id));
    }
    s.db.design(id)?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("design", id))
}

/// Deletes a design and its plans.
#[utoipa::path(delete, path = "/api/v1/designs/{id}", params(("id" = i64, Path, description = "Design id")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody)))]
pub async fn delete_design(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<StatusCode, ApiError> {
    if s.db.delete_design(id)? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::not_found("design", id))
    }
}

/// `POST /designs/{id}/plans` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct DesignPlanRequest {
    /// A plan document (as `POST /plan` answers it) to store with the design.
    #[schema(value_type = Object)]
    pub plan: Value,
}

/// Stores a plan with a design (it must build the design's shape under the
/// plan's mask, or `full`).
#[utoipa::path(post, path = "/api/v1/designs/{id}/plans", params(("id" = i64, Path, description = "Design id")), request_body = DesignPlanRequest,
    responses((status = 201, description = "`{id, design_id, created, plan}`"), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn create_design_plan(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
    JsonBody(r): JsonBody<DesignPlanRequest>,
) -> Result<Response, ApiError> {
    let design =
        s.db.design(id)?
            .ok_or_else(|| ApiError::not_found("design", id))?;
    let target = shape_of(&design["shape"], &s.library, true)?;
    let plan = plan_of(&r.plan, &s.library, "plan")?;
    let mask = mask_of(r.plan.get("mask").and_then(Value::as_str))?;
    let state = ops::start_state(s.library.clone(), target, None, Some(usize::MAX));
    let ticket = s.pool.admit()?;
    let (valid, report) = s
        .pool
        .run(ticket, move || ops::check(state, &plan, mask))
        .await?;
    if !valid {
        return Err(ApiError::invalid_with(
            "the plan does not build the design under its mask",
            report["fault"].clone(),
        ));
    }
    let stored = s.db.create_plan(id, &r.plan)?;
    Ok((StatusCode::CREATED, Json(stored)).into_response())
}

/// The plans stored with a design.
#[utoipa::path(get, path = "/api/v1/designs/{id}/plans", params(("id" = i64, Path, description = "Design id")),
    responses((status = 200, description = "`[{id, design_id, created, plan}]`"), (status = 404, body = ErrorBody)))]
pub async fn list_design_plans(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Value>, ApiError> {
    if s.db.design(id)?.is_none() {
        return Err(ApiError::not_found("design", id));
    }
    Ok(Json(Value::Array(s.db.plans(id)?)))
}

/// `?format=` of an export.
#[derive(Debug, Deserialize)]
pub struct ExportQuery {
    /// `ldraw`, `bricklink` or `csv`.
    pub format: Option<String>,
}

/// A stored plan as LDraw build steps (`.ldr`), a BrickLink wanted list
/// (XML) or a CSV bill of materials.
#[utoipa::path(get, path = "/api/v1/designs/{id}/plans/{pid}/export",
    params(("id" = i64, Path, description = "Design id"), ("pid" = i64, Path, description = "Plan id"),
           ("format" = String, Query, description = "ldraw, bricklink or csv")),
    responses((status = 200, description = "The file"), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn export_design_plan(
    State(s): State<Arc<AppState>>,
    Path((id, pid)): Path<(i64, i64)>,
    Query(q): Query<ExportQuery>,
) -> Result<Response, ApiError> {
    let format = q.format.as_deref().unwrap_or("ldraw");
    let doc =
        s.db.plan(id, pid)?
            .ok_or_else(|| ApiError::not_found("plan", pid))?;
    let plan = plan_of(&doc, &s.library, "plan")?;
    let text =
        ops::export(&plan, &s.library, format).map_err(|e| ApiError::invalid("format", e))?;
    let (mime, ext) = match format {
        "ldraw" => ("text/plain; charset=utf-8", "ldr"),
        "bricklink" => ("application/xml", "xml"),
        _ => ("text/csv", "csv"),
    };
    let file = format!("attachment; filename=\"design{id}-plan{pid}.{ext}\"");
    Ok((
        [
            (header::CONTENT_TYPE, mime.to_string()),
            (header::CONTENT_DISPOSITION, file),
        ],
        text,
    )
        .into_response())
}

fn job_json(s: &AppState, id: i64) -> Result<Value, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    let mut v = row.to_json();
    if let Some(ctl) = s.jobs.get(id) {
        let view = ctl.view.borrow().clone();
        v["status"] = json!(view.status);
        v["progress"] = json!({
            "nodes": view.nodes, "elapsed_s": view.elapsed_s,
            "best_covered": view.covered.0, "target": view.covered.1,
        });
        if !view.curve.is_empty() {
            // A training job's reward curve so far (its result holds all of it).
            v["progress"]["curve"] = Value::Array(view.curve);
        }
    }
    Ok(v)
}

/// Largest workspace a training job may ask for: the paper network's
/// layers grow with it (32·X·Y inputs to its first dense layer, a logit per
/// placement of the workspace).
pub const TRAIN_CELLS: usize = 4096;
/// Most environment steps a training job may ask for.
pub const TRAIN_STEPS_MAX: u64 = 2_000_000;

/// `POST /jobs` body: a training job.
#[derive(Debug, Deserialize, ToSchema)]
pub struct JobRequest {
    /// `train` (plans run as jobs through `POST /plan?async=true`).
    pub kind: String,
    /// The shape to train on.
    #[schema(value_type = Object)]
    pub shape: Value,
    /// The mask filtering the policy (default `full`), or `none` for vanilla RL.
    pub mask: Option<String>,
    /// Environment steps at most (default 100000).
    pub steps: Option<u64>,
    /// Seed (default 0).
    pub seed: Option<u64>,
    /// `paper` (default: the paper's network for this shape's workspace) or
    /// `generalist` (scores candidates from their features; serves any shape).
    pub network: Option<String>,
}

/// Starts a training job: PPO with the action mask on one shape. Its events
/// carry each update's reward-curve point; the result names the stored
/// policy (`GET /policies/{id}`) and holds the whole curve.
#[utoipa::path(post, path = "/api/v1/jobs", request_body = JobRequest,
    responses(
        (status = 202, description = "The job; follow `/jobs/{id}/events`"),
        (status = 422, description = "Invalid request", body = ErrorBody),
        (status = 503, description = "Solver queue full (Retry-After)", body = ErrorBody),
    ))]
pub async fn create_job(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<JobRequest>,
) -> Result<Response, ApiError> {
    if r.kind != "train" {
        return Err(ApiError::invalid(
            "kind",
            format!(
                "kind: {:?} is not a job kind here; `train` is (plans: POST /api/v1/plan?async=true)",
                r.kind
            ),
        ));
    }
    let target = shape_of(&r.shape, &s.library, true)?;
    let d = target.dims();
    if d.volume() > TRAIN_CELLS {
        return Err(ApiError::invalid(
            "shape",
            format!(
                "shape: a {}×{}×{} workspace has {} cells; training takes at most {TRAIN_CELLS}",
                d.x,
                d.y,
                d.z,
                d.volume()
            ),
        ));
    }
    let mask = match r.mask.as_deref() {
        Some("none") => None,
        m => Some(mask_of(m)?),
    };
    let steps = r.steps.unwrap_or(100_000);
    if !(1..=TRAIN_STEPS_MAX).contains(&steps) {
        return Err(ApiError::invalid(
            "steps",
            format!("steps: expected 1..={TRAIN_STEPS_MAX}"),
        ));
    }
    let network = match r.network.as_deref() {
        None => crate::train::NetworkKind::Paper,
        Some(n) => crate::train::NetworkKind::parse(n).ok_or_else(|| {
            ApiError::invalid(
                "network",
                format!("network: {n:?} is not a network; `paper` or `generalist`"),
            )
        })?,
    };
    let ticket = s.pool.admit()?;
    let start = ops::start_state(
        s.library.clone(),
        target,
        Some(Inventory::paper(&s.library)),
        Some(DEFAULT_MAX_STEPS),
    );
    let request = json!({ "kind": "train", "shape": r.shape, "mask": mask.map_or("none", Mask::name),
        "steps": steps, "seed": r.seed.unwrap_or(0),
        "network": if network == crate::train::NetworkKind::Paper { "paper" } else { "generalist" } });
    let id = s.db.create_job("train", &request)?;
    let ctl = s.jobs.start(id);
    let state = s.clone();
    let settings = crate::train::TrainSettings {
        network,
        completion_bonus: network.default_completion_bonus(),
        warm_start_epochs: 0,
        mask,
        max_steps: steps,
        seed: r.seed.unwrap_or(0),
        ppo: brickplan_shared::learn::ppo::PpoConfig {
            entropy: network.default_entropy(),
            ..Default::default()
        },
        stop_when_built: true,
        mode: brickplan_shared::learn::rollout::MaskMode::Lazy,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    tokio::spawn(async move {
        let ctl2 = ctl.clone();
        let worker_state = state.clone();
        let out = state
            .pool
            .run(ticket, move || {
                ctl2.view.send_modify(|v| v.status = "running");
                run_training(&start, &settings, &ctl2, &worker_state.db, id)
            })
            .await;
        let cancelled = ctl.cancel.load(Ordering::Relaxed);
        let (status, result, error) = match out {
            Ok(Ok(doc)) if cancelled => (
                "cancelled",
                Some(doc),
                Some(json!({ "error": "cancelled", "detail": "cancelled by a client" })),
            ),
            Ok(Ok(doc)) => ("done", Some(doc), None),
            Ok(Err(e)) => (
                "failed",
                None,
                Some(json!({ "error": "training failed", "detail": e })),
            ),
            Err(e) => (
                "failed",
                None,
                Some(json!({ "error": e.error, "detail": e.detail })),
            ),
        };
        finish_job(&state, &ctl, id, status, result, error);
    });
    accepted(&s, id)
}

/// Records a job's end (status, result, error) in the database and tells its
/// watchers; the job leaves the live registry.
fn finish_job(
    state: &AppState,
    ctl: &super::jobs::JobCtl,
    id: i64,
    status: &'static str,
    result: Option<Value>,
    error: Option<Value>,
) {
    if let Err(e) = state
        .db
        .set_job(id, status, result.as_ref(), error.as_ref())
    {
        tracing::error!("job {id}: cannot store its end: {e}");
    }
    ctl.view.send_modify(|v| {
        v.status = status;
        v.outcome = if status == "done" { result } else { error };
    });
    state.jobs.end(id);
    tracing::info!("job {id} {status}");
}

/// `202 Accepted` with the job row and its location.
fn accepted(s: &AppState, id: i64) -> Result<Response, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::internal("job vanished"))?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/v1/jobs/{id}"))],
        Json(row.to_json()),
    )
        .into_response())
}

/// Trains on the calling (blocking) thread, publishing each curve point;
/// stores the policy and returns `{policy_id, builds, env_steps, updates, curve}`.
fn run_training(
    start: &PlanState,
    settings: &crate::train::TrainSettings,
    ctl: &super::jobs::JobCtl,
    db: &super::db::Db,
    job: i64,
) -> Result<Value, String> {
    let began = std::time::Instant::now();
    let trained = crate::train::train(std::slice::from_ref(start), settings, &mut |p| {
        ctl.view.send_modify(|v| {
            v.elapsed_s = began.elapsed().as_secs_f64();
            v.nodes = p.env_steps;
            v.point = Some(p.json());
            v.curve.push(p.json());
        });
        !ctl.cancel.load(Ordering::Relaxed)
    })
    .map_err(|e| e.to_string())?;
    let mut net = trained.net;
    let mask = settings.mask.map_or("none", Mask::name);
    let meta = brickplan_shared::format::policy::PolicyMeta {
        shape: start.target.name.clone(),
        library: start.library.bricks.iter().map(|b| b.id).collect(),
        mask: mask.to_string(),
        trained_steps: trained.env_steps,
    };
    let doc = brickplan_shared::format::policy::write_policy(&mut net, &meta);
    let policy_id = db
        .create_policy(
            Some(job),
            &start.target.name,
            mask,
            trained.env_steps,
            trained.builds,
            &doc,
        )
        .map_err(|e| format!("cannot store the policy: {e}"))?;
    Ok(json!({
        "policy_id": policy_id,
        "builds": trained.builds,
        "env_steps": trained.env_steps,
        "updates": trained.curve.len(),
        "curve": trained.curve.iter().map(|p| p.json()).collect::<Vec<_>>(),
    }))
}

/// Every stored policy, newest first (without weights).
#[utoipa::path(get, path = "/api/v1/policies", responses((status = 200, description = "`[{id, job_id, shape, mask, trained_steps, builds, created}]`")))]
pub async fn list_policies(State(s): State<Arc<AppState>>) -> Result<Json<Value>, ApiError> {
    Ok(Json(Value::Array(s.db.policies()?)))
}

/// One policy file (`brickplan-policy`), for `brickplan plan --planner policy`.
#[utoipa::path(get, path = "/api/v1/policies/{id}", params(("id" = i64, Path, description = "Policy id")),
    responses((status = 200, description = "The policy document"), (status = 404, body = ErrorBody)))]
pub async fn get_policy(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Value>, ApiError> {
    s.db.policy(id)?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("policy", id))
}

/// Every job, newest first (without results).
#[utoipa::path(get, path = "/api/v1/jobs", responses((status = 200, description = "`[{id, kind, status, error, created, updated}]`")))]
pub async fn list_jobs(State(s): State<Arc<AppState>>) -> Result<Json<Value>, ApiError> {
    Ok(Json(Value::Array(
        s.db.jobs()?.iter().map(|j| j.to_json()).collect(),
    )))
}

/// One job, with its result when done and its progress while running.
#[utoipa::path(get, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 200, description = "The job"), (status = 404, body = ErrorBody)))]
pub async fn get_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Value>, ApiError> {
    job_json(&s, id).map(Json)
}

/// Cancels a queued or running job.
#[utoipa::path(delete, path = "/api/v1/jobs/{id}", params(("id" = i64, Path, description = "Job id")),
    responses((status = 202, description = "Cancellation requested"), (status = 404, body = ErrorBody), (status = 409, description = "The job has ended", body = ErrorBody)))]
pub async fn cancel_job(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Response, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    match s.jobs.get(id) {
        Some(ctl) => {
            ctl.cancel.store(true, Ordering::Relaxed);
            Ok((StatusCode::ACCEPTED, Json(job_json(&s, id)?)).into_response())
        }
        None => Err(ApiError::conflict(
            "the job has ended",
            json!({ "id": id, "status": row.status }),
        )),
    }
}

/// Server-Sent Events of a job: `progress` (nodes, seconds, and the partial
/// result: voxels the best partial build covers) while it runs,
/// then one of `done` (with the result), `failed` or `cancelled`; the stream
/// ends there.
#[utoipa::path(get, path = "/api/v1/jobs/{id}/events", params(("id" = i64, Path, description = "Job id")),
    responses((status = 200, description = "text/event-stream"), (status = 404, body = ErrorBody)))]
pub async fn job_events(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Sse<impl Stream<Item = Result<Event, std::convert::Infallible>>>, ApiError> {
    let row =
        s.db.job(id)?
            .ok_or_else(|| ApiError::not_found("job", id))?;
    let rx = s.jobs.get(id).map(|c| c.view.subscribe());
    // A job that has ended answers its last state once.
    let last = JobView {
        status: match row.status.as_str() {
            "done" => "done",
            "cancelled" => "cancelled",
            _ => "failed",
        },
        nodes: 0,
        elapsed_s: 0.0,
        covered: (0, 0),
        steps: 0,
        outcome: row.result.clone().or(row.error.clone()),
        point: None,
        curve: Vec::new(),
    };
    let shutdown = s.shutdown.subscribe();
    // State: the live job's receiver (or its stored end), whether an event
    // was sent already, whether the stream is over.
    let stream = stream::unfold(
        (rx, last, false, false, shutdown),
        |(rx, last, sent, ended, mut shutdown)| async move {
            if ended {
                return None;
            }
            let Some(mut rx) = rx else {
                return Some((Ok(sse_event(&last)), (None, last, true, true, shutdown)));
            };
            if sent {
                tokio::select! {
                    changed = rx.changed() => {
                        if changed.is_err() {
                            // The sender is gone; its last state stays readable.
                            let view = rx.borrow().clone();
                            return Some((Ok(sse_event(&view)), (None, last, true, true, shutdown)));
                        }
                    }
                    _ = shutdown.changed() => return None,
                }
            }
            let view = rx.borrow_and_update().clone();
            let ended = view.finished();
            Some((
                Ok(sse_event(&view)),
                (Some(rx), last, true, ended, shutdown),
            ))
        },
    );
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}

fn sse_event(view: &JobView) -> Event {
    let (name, data) = view.event();
    Event::default().event(name).data(data.to_string())
}
