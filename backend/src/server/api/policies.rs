//! Trained policies stored by training jobs.

use super::*;

/// The resource's routes (under `/api/v1`).
pub fn router() -> Router<Arc<AppState>> {
    Router::new()
        .route("/policies", get(list_policies))
        .route("/policies/{id}", get(get_policy))
}

/// Every stored policy, newest first (without weights).
#[utoipa::path(get, path = "/api/v1/policies", responses((status = 200, description = "Every stored policy, newest first", body = Vec<PolicySummary>)))]
pub async fn list_policies(
    State(s): State<Arc<AppState>>,
) -> Result<Json<Vec<PolicySummary>>, ApiError> {
    Ok(Json(s.db.policies().await?))
}

/// One policy file (`brickplan-policy`), for `brickplan plan --planner policy`.
#[utoipa::path(get, path = "/api/v1/policies/{id}", params(("id" = i64, Path, description = "Policy id")),
    responses((status = 200, description = "The policy document (`brickplan-policy`, docs/formats.md)", body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_policy(
    State(s): State<Arc<AppState>>,
    Path(id): Path<i64>,
) -> Result<Json<Value>, ApiError> {
    s.db.policy(id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("policy", id))
}
