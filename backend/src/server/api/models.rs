//! LDraw models people already have: import (the shape and the author's
//! order) and the audit of that order.

use brickplan_shared::format::doc::{AuditAnswer, AuditRequest, ImportAnswer, ImportRequest};
use brickplan_shared::format::ldraw::{ImportError, Model};

use super::*;

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/import", post(import))
        .route("/audit", post(audit))
}

/// Longest proposal search of an audit, seconds.
pub const AUDIT_LIMIT_S: f64 = SYNC_LIMIT_S;

/// The model of a request, or a 422: `ldraw` names every unsupported line
/// in `detail.lines` (`{line, part, reason}`) with the whole message.
fn model_of(
    text: &str,
    library: &Library,
    skip_unsupported: bool,
    name: Option<&str>,
) -> Result<Model, ApiError> {
    if let Some(n) = name {
        super::designs::check_name(n)?;
    }
    ops::import_ldraw(text, library, skip_unsupported, name).map_err(|e| match &e {
        ImportError::Unsupported(u) => ApiError::invalid_with(
            "unsupported LDraw lines",
            json!({
                "message": format!("ldraw: {e} (skip_unsupported imports the rest)"),
                "lines": ops::unsupported_docs(u),
            }),
        ),
        ImportError::Invalid(m) => ApiError::invalid("ldraw", format!("ldraw: {m}")),
    })
}

/// An LDraw model (`.ldr`, `.mpd`) as a shape and the author's order:
/// sub-models flattened, the library's eight bricks turned about the
/// vertical axis on one stud grid, colours and `STEP`s kept.
#[utoipa::path(post, path = "/api/v1/import", request_body = ImportRequest,
    responses((status = 200, description = "The shape, the author's order as a plan, its steps, each brick's line, what was left out", body = ImportAnswer),
        (status = 422, description = "Unsupported lines (every one in `detail.lines`), or a model that cannot be read", body = ErrorBody)))]
pub async fn import(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<ImportRequest>,
) -> Result<Json<ImportAnswer>, ApiError> {
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    s.pool
        .run(ticket, move || {
            let m = model_of(&r.ldraw, &library, r.skip_unsupported, r.name.as_deref())?;
            Ok(Json(ops::import_answer(&m, &library)))
        })
        .await?
}

/// Replays an LDraw model's own order with the mask: every step that
/// fails, and where one does, an order of the same bricks that passes, as
/// close to the author's as the search keeps it.
#[utoipa::path(post, path = "/api/v1/audit", request_body = AuditRequest,
    responses((status = 200, description = "Whether the author's order passes, every failing step, the proposed order", body = AuditAnswer),
        (status = 422, description = "Unsupported lines (every one in `detail.lines`), a model that cannot be read, or a bad mask or time limit", body = ErrorBody)))]
pub async fn audit(
    State(s): State<Arc<AppState>>,
    JsonBody(r): JsonBody<AuditRequest>,
) -> Result<Json<AuditAnswer>, ApiError> {
    let mask = mask_of(r.mask.as_deref())?;
    let limit = time_limit(r.time_limit_s, AUDIT_LIMIT_S)?;
    let library = s.library.clone();
    let ticket = s.pool.admit()?;
    s.pool
        .run(ticket, move || {
            let m = model_of(&r.ldraw, &library, r.skip_unsupported, None)?;
            at_most_steps(&m.plan, "ldraw")?;
            solvable_dims(m.shape.dims())?;
            let mut budget = SolveBudget::new(limit, None);
            Ok(Json(ops::audit_model(&m, &library, mask, &mut budget).0))
        })
        .await?
}
