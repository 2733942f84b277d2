//! Every error of the API is a JSON body `{"error": "...", "detail": ...}`
//! with a 4xx status for bad input (never a 500 for what a client sent).

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use brickplan_shared::format::doc::ErrorBody;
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

    /// 415: a JSON endpoint got a body that does not say it is JSON.
    pub fn not_json(content_type: Option<&str>) -> Self {
        ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "expected Content-Type: application/json",
            Value::String(match content_type {
                Some(t) => format!("the body is {t:?}"),
                None => "the request has no Content-Type".into(),
            }),
        )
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

impl ApiError {
    /// The answer's body.
    pub fn body(&self) -> ErrorBody {
        ErrorBody::new(self.error.clone(), self.detail.clone())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status, axum::Json(self.body())).into_response();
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

impl From<crate::server::db::StoreError> for ApiError {
    fn from(e: crate::server::db::StoreError) -> Self {
        ApiError::internal(format!("storage: {e}"))
    }
}

/// The body limit, bytes (2 MiB).
pub const BODY_LIMIT: usize = 2 * 1024 * 1024;
/// The longest a request body may take to arrive, whole.
pub const BODY_READ_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// A JSON request body: 415 unless `Content-Type` says JSON (a form or
/// `text/plain` post from another site's page never reaches a handler), 413
/// over the limit, 400 when it is not JSON, 422 when it does not have the
/// request's fields and types (naming the field's path).
pub struct JsonBody<T>(pub T);

/// Whether a `Content-Type` is JSON: `application/json` or `…+json`, with
/// any parameters.
pub fn is_json_type(content_type: &str) -> bool {
    let mime = content_type
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .map(|v| v.to_str().unwrap_or("(not text)").to_string());
        if !content_type.as_deref().is_some_and(is_json_type) {
            return Err(ApiError::not_json(content_type.as_deref()));
        }
        // A declared length over the limit is refused before any of it is
        // read, and a body that does not arrive in time is given up on.
        let declared = req
            .headers()
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.parse::<u64>().ok());
        if declared.is_some_and(|n| n > BODY_LIMIT as u64) {
            return Err(ApiError::too_large(BODY_LIMIT));
        }
        let read = tokio::time::timeout(BODY_READ_TIMEOUT, Bytes::from_request(req, state));
        let bytes = read
            .await
            .map_err(|_| {
                ApiError::new(
                    StatusCode::REQUEST_TIMEOUT,
                    "the request body did not arrive in time",
                    json!({ "limit_s": BODY_READ_TIMEOUT.as_secs() }),
                )
            })?
            .map_err(|r| {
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

/// 422 for a request the service refused.
impl From<brickplan_shared::service::Invalid> for ApiError {
    fn from(e: brickplan_shared::service::Invalid) -> Self {
        ApiError::invalid_with(e.error, e.detail)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brickplan_shared::format::doc::PlanRequest;

    async fn body_error<T: DeserializeOwned>(text: &'static str) -> ApiError {
        let req = Request::builder()
            .header(header::CONTENT_TYPE, "application/json; charset=utf-8")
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

    #[tokio::test]
    async fn a_body_that_does_not_say_json_is_refused_with_415() {
        for t in [
            None,
            Some("text/plain"),
            Some("application/x-www-form-urlencoded"),
            Some("multipart/form-data; boundary=x"),
        ] {
            let mut b = Request::builder();
            if let Some(t) = t {
                b = b.header(header::CONTENT_TYPE, t);
            }
            let req = b.body(axum::body::Body::from(r#"{"shape": {}}"#)).unwrap();
            let e = JsonBody::<PlanRequest>::from_request(req, &()).await.err();
            assert_eq!(
                e.map(|e| e.status),
                Some(StatusCode::UNSUPPORTED_MEDIA_TYPE),
                "{t:?}"
            );
        }
        assert!(is_json_type("application/json"));
        assert!(is_json_type("Application/JSON; charset=utf-8"));
        assert!(is_json_type("application/problem+json"));
        assert!(!is_json_type("text/json-ish"));
    }
}
