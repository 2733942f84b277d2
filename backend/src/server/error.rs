//! Every error of the API is a JSON body `{"error": "...", "detail": ...}`
//! with a 4xx status for bad input (never a 500 for what a client sent).

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde_json::{json, Value};

/// An error answer.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// One line: what went wrong.
    pub error: String,
    /// More: the field, the reason, the limit.
    pub detail: Value,
    /// Seconds a client should wait before retrying (503 only).
    pub retry_after: Option<u64>,
}

impl ApiError {
    fn new(status: StatusCode, error: impl Into<String>, detail: Value) -> Self {
        ApiError {
            status,
            error: error.into(),
            detail,
            retry_after: None,
        }
    }

    /// 400: the body is not JSON (or not readable).
    pub fn bad_request(error: impl Into<String>, detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::BAD_REQUEST, error, Value::String(detail.into()))
    }

    /// 422: valid JSON that is not a valid request (types, ranges, limits,
    /// shapes that no brick fits, …).
    pub fn invalid(error: impl Into<String>, detail: impl Into<String>) -> Self {
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            error,
            Value::String(detail.into()),
        )
    }

    /// 422 with a structured detail.
    pub fn invalid_with(error: impl Into<String>, detail: Value) -> Self {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, error, detail)
    }

    /// 404: no such design, plan or job.
    pub fn not_found(what: &str, id: i64) -> Self {
        ApiError::new(
            StatusCode::NOT_FOUND,
            format!("no {what} with id {id}"),
            json!({ "id": id }),
        )
    }

    /// 413: the body is over the limit.
    pub fn too_large(limit: usize) -> Self {
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "request body too large",
            json!({ "limit_bytes": limit }),
        )
    }

    /// 503 + Retry-After: the solver queue is full.
    pub fn busy(queue: usize) -> Self {
        let mut e = ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "the solver queue is full; retry later",
            json!({ "queue_limit": queue }),
        );
        e.retry_after = Some(1);
        e
    }

    /// 409: the request conflicts with the resource's state.
    pub fn conflict(error: impl Into<String>, detail: Value) -> Self {
        ApiError::new(StatusCode::CONFLICT, error, detail)
    }

    /// 500: the server itself failed (storage, a solver thread).
    pub fn internal(detail: impl std::fmt::Display) -> Self {
        tracing::error!("internal error: {detail}");
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal error",
            Value::String(detail.to_string()),
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({ "error": self.error, "detail": self.detail });
        let mut r = (self.status, axum::Json(body)).into_response();
        if let Some(s) = self.retry_after {
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        r
    }
}

impl From<rusqlite::Error> for ApiError {
    fn from(e: rusqlite::Error) -> Self {
        ApiError::internal(format!("storage: {e}"))
    }
}

/// The body limit, bytes (2 MiB).
pub const BODY_LIMIT: usize = 2 * 1024 * 1024;

/// A JSON request body: 413 over the limit, 400 when it is not JSON, 422 when
/// it does not have the request's fields and types.
pub struct JsonBody<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let bytes = Bytes::from_request(req, state).await.map_err(|r| {
            if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::too_large(BODY_LIMIT)
            } else {
                ApiError::bad_request("cannot read the request body", r.body_text())
            }
        })?;
        let value: Value = serde_json::from_slice(&bytes)
            .map_err(|e| ApiError::bad_request("malformed JSON", e.to_string()))?;
        let t = serde_path_to_error::deserialize(value).map_err(|e| {
            // The field path names what to fix (`shape`, `steps[2].x`); `.`
            // is the body itself.
            let path = e.path().to_string();
            let field = if path == "." { "$".to_string() } else { path };
            ApiError::invalid("invalid request", format!("{field}: {}", e.inner()))
        })?;
        Ok(JsonBody(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::format::doc::PlanRequest;

    async fn body_error<T: DeserializeOwned>(text: &'static str) -> ApiError {
        let req = Request::builder()
            .body(axum::body::Body::from(text))
            .unwrap();
        match JsonBody::<T>::from_request(req, &()).await {
            Ok(_) => panic!("{text} was accepted"),
            Err(e) => e,
        }
    }

    #[tokio::test]
    async fn a_request_field_of_the_wrong_type_is_named_by_its_path() {
        let e = body_error::<PlanRequest>(r#"{"shape": {}, "max_steps": "ten"}"#).await;
        assert_eq!(e.status, StatusCode::UNPROCESSABLE_ENTITY);
        let detail = e.detail.as_str().unwrap_or_default().to_string();
        assert!(
            detail.starts_with("max_steps: invalid type: string \"ten\""),
            "{detail}"
        );
        let e = body_error::<PlanRequest>(r#"{"mask": "full"}"#).await;
        assert_eq!(e.detail, "$: missing field `shape`");
        let e = body_error::<PlanRequest>(r#"{"shape": {}, "seed": -1}"#).await;
        assert!(
            e.detail
                .as_str()
                .is_some_and(|d| d.starts_with("seed: invalid value: integer `-1`")),
            "{}",
            e.detail
        );
        let e =
            body_error::<PlanRequest>(r#"{"shape": {}, "robot": {"gripper": {"height": "2"}}}"#)
                .await;
        assert!(
            e.detail
                .as_str()
                .is_some_and(|d| d.starts_with("robot.gripper.height: invalid type: string")),
            "{}",
            e.detail
        );
        let e = body_error::<PlanRequest>(r#"{"shape": "#).await;
        assert_eq!(e.status, StatusCode::BAD_REQUEST, "not JSON at all");
    }
}
