//! Solves: plan (synchronously or as a job), check, stability, mask, generate.

use super::jobs::submit;
use super::*;
use crate::server::solves::{plan_job_of, solve_plan, NoPlanBody};

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/plan", post(plan))
        .route("/check", post(check))
        .route("/stability", post(stability))
        .route("/mask", post(mask_actions))
        .route("/generate", post(generate))
}

/// `?async=true` turns a solve into a job (another parameter is an error).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsyncQuery {
    /// Answer 202 with a job instead of waiting.
    #[serde(rename = "async", default)]
    pub run_async: bool,
}

/// Plans a shape: synchronously within the time budget, or as a job with
/// `?async=true` (202 with the job; follow `/jobs/{id}/events`).
#[utoipa::path(post, path = "/api/v1/plan", request_body = PlanRequest,
    params(("async" = Option<bool>, Query, description = "Run as a job")),
    responses(
        (status = 200, description = "The plan and what it cost", body = PlanAnswer),
        (status = 202, description = "The job (with `?async=true`)", body = JobDoc),
        (status = 404, description = "Planner `policy`: no stored policy has `policy_id`", body = ErrorBody),
        (status = 422, description = "No plan (`detail.kind`, `detail.reason`), or an invalid request (an `ErrorBody`)", body = NoPlanBody),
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
    let job = plan_job_of(&r, &s.library, &s.db, max).await?;
    if q.run_async {
        // Stored as posted: whoever runs the job reads and checks it again.
        let request = serde_json::to_value(&r).unwrap_or(Value::Null);
        return submit(&s, JobKind::Plan, request).await;
    }
    let ticket = s.pool.admit()?;
    match s.pool.run(ticket, move || solve_plan(job, None)).await? {
        Ok(answer) => Ok(Json(answer).into_response()),
        Err(body) => Ok((StatusCode::UNPROCESSABLE_ENTITY, Json(body)).into_response()),
    }
}

/// `POST /check` body.
#[derive(Debug, Deserialize, ToSchema)]
pub struct CheckRequest {
    /// The target shape.
    #[schema(value_type = ShapeDoc)]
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
    responses((status = 200, description = "Whether every step passes, each step's score, the first fault", body = CheckReport), (status = 422, body = ErrorBody)))]
pub async fn check(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<CheckRequest>,
) -> Result<Json<CheckReport>, ApiError> {
    let target = shape_of(&r.shape, &s.library, true)?;
    let plan = plan_of(&r.plan, &s.library, "plan")?;
    at_most_steps(&plan, "plan")?;
    let mask = mask_of(r.mask.as_deref())?;
    let inventory = inventory_of(r.inventory.as_ref(), &s.library)?;
    let state = BuildState::with_limits(s.library.clone(), target, inventory, r.max_steps);
    let ticket = s.pool.admit()?;
    let report = s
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
    responses((status = 200, description = "Per-brick scores, the verdict, the weakest brick and why", body = StabilityReport), (status = 422, body = ErrorBody)))]
pub async fn stability(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<StabilityRequest>,
) -> Result<Json<StabilityReport>, ApiError> {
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
    #[schema(value_type = ShapeDoc)]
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
    responses((status = 200, description = "The valid placements (and on request the rejected ones, with why)", body = MaskAnswer), (status = 422, body = ErrorBody)))]
pub async fn mask_actions(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<MaskRequest>,
) -> Result<Json<MaskAnswer>, ApiError> {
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
            let mut state =
                BuildState::with_limits(library.clone(), target, None, Some(usize::MAX));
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
            let mut out = MaskAnswer {
                mask: mask.name().to_string(),
                steps_so_far: so_far.len(),
                valid: valid.iter().map(|p| write_step(p, &library)).collect(),
                rejected: None,
            };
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
                            rejected.push(RejectedDoc {
                                placement: write_step(&p, &library),
                                constraint: rej.constraint().name().to_string(),
                                reason: rej.to_string(),
                            });
                        }
                    }
                }
                out.rejected = Some(rejected);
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

/// `POST /generate`'s answer.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct GenerateAnswer {
    /// The shapes, each with its witness plan.
    pub shapes: Vec<GeneratedDoc>,
}

/// Random buildable shapes grown under the full mask, each with its witness
/// plan.
#[utoipa::path(post, path = "/api/v1/generate", request_body = GenerateRequest,
    responses((status = 200, description = "The shapes, each with its witness plan", body = GenerateAnswer), (status = 422, body = ErrorBody)))]
pub async fn generate(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<GenerateRequest>,
) -> Result<Json<GenerateAnswer>, ApiError> {
    if !(1..=GENERATE_MAX).contains(&r.count) {
        return Err(ApiError::invalid(
            "count",
            format!("count: expected 1..={GENERATE_MAX}"),
        ));
    }
    let max_steps = r.max_steps.unwrap_or(GENERATE_STEPS_DEFAULT);
    if !(1..=GENERATE_STEPS_MAX).contains(&max_steps) {
        return Err(ApiError::invalid(
            "max_steps",
            format!("max_steps: expected 1..={GENERATE_STEPS_MAX}"),
        ));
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
                let generated = ops::generate_one(
                    &name,
                    &library,
                    &inventory,
                    dims,
                    max_steps,
                    (seed, i),
                    &analyzer,
                )
                .map_err(|e| ApiError::invalid("generate", e.to_string()))?;
                shapes.push(generated);
            }
            Ok(GenerateAnswer { shapes })
        })
        .await?
        .map(Json)
}
