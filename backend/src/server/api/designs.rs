//! Saved designs, the plans stored with them, and their exports.

use super::*;
use brickplan_shared::format::export::ExportFormat;

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/designs", post(create_design).get(list_designs))
        .route(
            "/designs/{id}",
            get(get_design).put(put_design).delete(delete_design),
        )
        .route(
            "/designs/{id}/plans",
            post(create_design_plan).get(list_design_plans),
        )
        .route("/designs/{id}/plans/{pid}/export", get(export_design_plan))
        .route(
            "/designs/{id}/plans/{pid}/instructions",
            get(design_plan_instructions),
        )
}

/// `PUT /designs/{id}` body: the fields to change.
#[derive(Debug, Deserialize, ToSchema)]
pub struct DesignUpdate {
    /// New name.
    pub name: Option<String>,
    /// New shape.
    #[schema(value_type = Option<ShapeDoc>)]
    pub shape: Option<Value>,
    /// New notes.
    pub notes: Option<String>,
}

pub(super) fn check_name(name: &str) -> Result<(), ApiError> {
    if name.trim().is_empty() || name.chars().count() > NAME_MAX {
        return Err(ApiError::invalid(
            "name",
            format!("name: expected 1..={NAME_MAX} characters, not only spaces"),
        ));
    }
    Ok(())
}

/// Stores a design; answers it with its `id`.
#[utoipa::path(post, path = "/api/v1/designs", request_body = DesignRequest,
    responses((status = 201, description = "The stored design", body = Design), (status = 422, body = ErrorBody)))]
pub async fn create_design(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<DesignRequest>,
) -> Result<Response, ApiError> {
    check_name(&r.name)?;
    let shape = write_shape(&shape_of(&r.shape, &s.library, false)?);
    let d =
        s.db.create_design(&r.name, &shape, r.notes.as_deref().unwrap_or(""))
            .await?
            .ok_or_else(|| ApiError::internal("the stored design vanished"))?;
    Ok((StatusCode::CREATED, Json(d)).into_response())
}

/// Every design (without shapes).
#[utoipa::path(get, path = "/api/v1/designs", responses((status = 200, description = "Every design, oldest first, without shapes", body = Vec<Design>)))]
pub async fn list_designs(State(s): State<Arc<AppState>>) -> Result<Json<Vec<Design>>, ApiError> {
    Ok(Json(s.db.designs().await?))
}

/// One design.
#[utoipa::path(get, path = "/api/v1/designs/{id}", params(("id" = i64, Path, description = "Design id")),
    responses((status = 200, description = "The design", body = Design), (status = 404, body = ErrorBody)))]
pub async fn get_design(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Design>, ApiError> {
    s.db.design(id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("design", id))
}

/// Changes a design's name, shape or notes. A new shape removes the plans
/// stored with the old one: they no longer build it.
#[utoipa::path(put, path = "/api/v1/designs/{id}", params(("id" = i64, Path, description = "Design id")), request_body = DesignUpdate,
    responses((status = 200, description = "The updated design", body = Design), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn put_design(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
    JsonBody(r): JsonBody<DesignUpdate>,
) -> Result<Json<Design>, ApiError> {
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
        .update_design(id, r.name.as_deref(), shape.as_ref(), r.notes.as_deref())
        .await?
    {
        return Err(ApiError::not_found("design", id));
    }
    s.db.design(id)
        .await?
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
    if s.db.delete_design(id).await? {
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
    responses((status = 201, description = "The stored plan", body = StoredPlan), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn create_design_plan(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
    JsonBody(r): JsonBody<DesignPlanRequest>,
) -> Result<Response, ApiError> {
    let design =
        s.db.design(id)
            .await?
            .ok_or_else(|| ApiError::not_found("design", id))?;
    let shape = design
        .shape
        .ok_or_else(|| ApiError::internal("a design read without its shape"))?;
    let target = shape
        .shape()
        .map_err(|e| ApiError::internal(format!("stored design {id}: {e}")))?;
    solvable_dims(target.dims())?;
    let plan = plan_of(&r.plan, &s.library, "plan")?;
    let mask = mask_of(r.plan.get("mask").and_then(Value::as_str))?;
    let state = BuildState::with_limits(s.library.clone(), target, None, Some(usize::MAX));
    let ticket = s.pool.admit()?;
    let report = s
        .pool
        .run(ticket, move || ops::check(state, &plan, mask))
        .await?;
    if let Some(fault) = report.fault {
        return Err(ApiError::invalid_with(
            "the plan does not build the design under its mask",
            serde_json::to_value(fault).unwrap_or(Value::Null),
        ));
    }
    let stored = s.db.create_plan(id, &r.plan).await?;
    Ok((StatusCode::CREATED, Json(stored)).into_response())
}

/// The plans stored with a design.
#[utoipa::path(get, path = "/api/v1/designs/{id}/plans", params(("id" = i64, Path, description = "Design id")),
    responses((status = 200, description = "The stored plans, oldest first", body = Vec<StoredPlan>), (status = 404, body = ErrorBody)))]
pub async fn list_design_plans(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Vec<StoredPlan>>, ApiError> {
    if s.db.design(id).await?.is_none() {
        return Err(ApiError::not_found("design", id));
    }
    Ok(Json(s.db.plans(id).await?))
}

/// `?bricks_per_step=` (export and booklet): `MIN..MAX` or `N`, or none.
fn step_size(
    q: Option<&str>,
) -> Result<Option<brickplan_shared::instructions::StepSize>, ApiError> {
    q.map(brickplan_shared::instructions::StepSize::parse)
        .transpose()
        .map_err(|e| ApiError::invalid("bricks_per_step", format!("bricks_per_step: {e}")))
}

/// The shape design `id` was stored with (the target its plans build),
/// 404 when there is no such design.
async fn design_target(s: &AppState, id: i64) -> Result<Option<Shape>, ApiError> {
    let design =
        s.db.design(id)
            .await?
            .ok_or_else(|| ApiError::not_found("design", id))?;
    design
        .shape
        .map(|sh| sh.shape())
        .transpose()
        .map_err(|e| ApiError::internal(format!("stored design {id}: {e}")))
}

/// `?format=&bricks_per_step=` of an export (another parameter is an
/// error: a misspelt `format` would otherwise export LDraw without a word).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportQuery {
    /// `ldraw`, `bricklink` or `csv`.
    pub format: Option<String>,
    /// LDraw only: one `0 STEP` per instruction step of this many bricks
    /// (`MIN..MAX` or `N`) instead of one per brick.
    pub bricks_per_step: Option<String>,
}

/// A stored plan as LDraw build steps (`.ldr`), a BrickLink wanted list
/// (XML) or a CSV bill of materials.
#[utoipa::path(get, path = "/api/v1/designs/{id}/plans/{pid}/export",
    params(("id" = i64, Path, description = "Design id"), ("pid" = i64, Path, description = "Plan id"),
           ("format" = Option<String>, Query, description = "ldraw (default), bricklink or csv"),
           ("bricks_per_step" = Option<String>, Query, description = "ldraw only: one 0 STEP per instruction step of MIN..MAX or N bricks, 1 to 7 (default: one per brick)")),
    responses((status = 200, description = "The file"), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody),
              (status = 503, description = "Solver queue full (Retry-After)", body = ErrorBody)))]
pub async fn export_design_plan(
    State(s): State<Arc<AppState>>,
    Path((id, pid)): Path<(i64, i64)>,
    Query(q): Query<ExportQuery>,
) -> Result<Response, ApiError> {
    let ldraw = ExportFormat::Ldraw.name();
    let format = q.format.as_deref().unwrap_or(ldraw);
    let size = step_size(q.bricks_per_step.as_deref())?;
    if size.is_some() && format != ldraw {
        return Err(ApiError::invalid(
            "bricks_per_step",
            format!("bricks_per_step: only with format={ldraw}"),
        ));
    }
    let doc =
        s.db.plan(id, pid)
            .await?
            .ok_or_else(|| ApiError::not_found("plan", pid))?;
    let (text, kind) = match size {
        Some(size) => {
            let target = design_target(&s, id).await?;
            let library = s.library.clone();
            let ticket = s.pool.admit()?;
            let text = s
                .pool
                .run(ticket, move || {
                    ops::ldraw_instruction_steps(
                        &doc,
                        &library,
                        target,
                        size,
                        Some(grouping_limit()),
                    )
                })
                .await?
                .map_err(|e| ApiError::invalid("plan", format!("plan: {e}")))?;
            (text, ExportFormat::Ldraw)
        }
        None => {
            let mut plan = plan_of(&doc, &s.library, "plan")?;
            // The design's paint, as it is now, colours its plans.
            if let Some(target) = design_target(&s, id).await? {
                plan.repaint(&target.paint, &s.library);
            }
            let kind: ExportFormat = format
                .parse()
                .map_err(|e: String| ApiError::invalid("format", e))?;
            (kind.write(&plan, &s.library), kind)
        }
    };
    let (mime, ext) = (kind.media_type(), kind.extension());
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

/// `?format=&bricks_per_step=&page=&colours=` of a booklet (another
/// parameter is an error).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstructionsQuery {
    /// `html` (the default).
    pub format: Option<String>,
    /// `MIN..MAX` or `N`, 1 to 7 (default `1..7`).
    pub bricks_per_step: Option<String>,
    /// `a4` (default) or `letter`.
    pub page: Option<String>,
    /// `kind` (default) or `lego`.
    pub colours: Option<String>,
}

/// A stored plan's building instructions: steps of a few bricks, each safe
/// in any order a person may place them under the plan's mask, with a
/// picture of the build after each, as one HTML file. The grouping takes at
/// most `limits::INSTRUCTIONS_SECONDS` (30 s); past them every brick left
/// is a step of its own.
#[utoipa::path(get, path = "/api/v1/designs/{id}/plans/{pid}/instructions",
    params(("id" = i64, Path, description = "Design id"), ("pid" = i64, Path, description = "Plan id"),
           ("format" = Option<String>, Query, description = "html (default) or pdf"),
           ("bricks_per_step" = Option<String>, Query, description = "MIN..MAX or N, 1 to 7 (default 1..7)"),
           ("page" = Option<String>, Query, description = "a4 (default) or letter"),
           ("colours" = Option<String>, Query, description = "kind (default: each kind's display colour) or lego (the catalogue colours the parts list names)")),
    responses((status = 200, description = "The booklet: text/html, or application/pdf for format=pdf",
               content(("text/html"), ("application/pdf"))),
              (status = 404, body = ErrorBody), (status = 422, body = ErrorBody),
              (status = 503, description = "Solver queue full (Retry-After)", body = ErrorBody)))]
pub async fn design_plan_instructions(
    State(s): State<Arc<AppState>>,
    Path((id, pid)): Path<(i64, i64)>,
    Query(q): Query<InstructionsQuery>,
) -> Result<Response, ApiError> {
    use brickplan_shared::instructions::{booklet::Paper, picture::Palette, StepSize};
    let format = q
        .format
        .clone()
        .unwrap_or_else(|| ops::INSTRUCTION_FORMATS[0].to_string());
    if !ops::INSTRUCTION_FORMATS.contains(&format.as_str()) {
        return Err(ApiError::invalid(
            "format",
            format!(
                "format: expected {}, got {format:?}",
                ops::INSTRUCTION_FORMATS.join(", ")
            ),
        ));
    }
    let size = step_size(q.bricks_per_step.as_deref())?.unwrap_or(StepSize::DEFAULT);
    let paper = q
        .page
        .as_deref()
        .map_or(Ok(Paper::A4), Paper::parse)
        .map_err(|e| ApiError::invalid("page", format!("page: {e}")))?;
    let palette = q
        .colours
        .as_deref()
        .map_or(Ok(Palette::Kind), Palette::parse)
        .map_err(|e| ApiError::invalid("colours", format!("colours: {e}")))?;
    let target = design_target(&s, id).await?;
    let doc =
        s.db.plan(id, pid)
            .await?
            .ok_or_else(|| ApiError::not_found("plan", pid))?;
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    let (media, ext) = ops::instruction_media(&format);
    let booklet = s
        .pool
        .run(ticket, move || {
            let options = ops::BookletOptions {
                format,
                size,
                paper,
                palette,
                time_limit: Some(grouping_limit()),
            };
            ops::instructions(&doc, &library, target, &options)
        })
        .await?
        .map_err(|e| ApiError::invalid("plan", format!("plan: {e}")))?
        .bytes;
    Ok((
        [
            (header::CONTENT_TYPE, media.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("inline; filename=\"design{id}-plan{pid}-instructions.{ext}\""),
            ),
        ],
        booklet,
    )
        .into_response())
}

/// How long grouping a stored plan into instruction steps may take.
fn grouping_limit() -> std::time::Duration {
    std::time::Duration::from_secs_f64(brickplan_shared::limits::INSTRUCTIONS_SECONDS)
}
