//! The one API error type and its mapping to HTTP: every failure of a request becomes
//! `{"error": {"code", "message", "field"?}}` with 400 (malformed JSON or query), 401 (token),
//! 403 (foreign page), 404 (unknown id or route), 405 (wrong method), 408 (request too slow),
//! 409 (state conflict), 413 (body too large), 415 (content type), 421 (foreign host), 422
//! (valid JSON, invalid request or over the admission limits; `field` names it), 500 (storage
//! failure, logged) or 507 (the disk is full: nothing was stored). Answers that axum or
//! tower-http make themselves (405, 408, 413 of a size limit) are rewritten into the same shape
//! by [`json_errors`].

use super::answers::{ErrorBody, ErrorDetail};
use super::store::StoreError;
use crate::input::SpecError;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;

/// An error answer of the API.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    /// Stable snake_case code scripts can match on.
    pub code: &'static str,
    pub message: String,
    /// JSON path (or query parameter) of the offending field, when there is one.
    pub field: Option<String>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        ApiError {
            status,
            code,
            message: message.into(),
            field: None,
        }
    }

    /// Attach the offending field (empty = none).
    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        let f = field.into();
        self.field = (!f.is_empty()).then_some(f);
        self
    }

    /// 400: the request could not be read (malformed JSON, bad query parameter).
    pub fn bad_request(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    /// 404: no such `what` (job, sweep, ...) with this id.
    pub fn not_found(what: &str, id: impl std::fmt::Display) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("no {what} with id {id}"),
        )
    }

    /// 409: the request conflicts with the resource's state.
    pub fn conflict(message: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, "conflict", message)
    }

    /// 422: well-formed JSON that is not a valid request.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_spec", message).with_field(field)
    }

    /// 500: something failed on our side (logged; the message is kept short).
    pub fn internal(message: impl Into<String>) -> Self {
        let message = message.into();
        tracing::error!(%message, "internal error");
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message)
    }
}

impl From<SpecError> for ApiError {
    fn from(e: SpecError) -> Self {
        ApiError::invalid(e.field, e.message)
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        if e.is_disk_full() {
            tracing::error!(error = %e, "the disk is full: request refused, nothing stored");
            return ApiError::new(
                StatusCode::INSUFFICIENT_STORAGE,
                "storage_full",
                "the server's disk is full: nothing was stored; free space and retry",
            );
        }
        ApiError::internal(e.to_string())
    }
}

/// The stable code of a status that a layer answered without an [`ApiError`].
fn code_of(status: StatusCode) -> &'static str {
    match status.as_u16() {
        400 => "bad_request",
        404 => "not_found",
        405 => "method_not_allowed",
        408 => "request_timeout",
        413 => "payload_too_large",
        415 => "unsupported_media_type",
        503 => "unavailable",
        s if s < 500 => "bad_request",
        _ => "internal",
    }
}

/// Middleware: an error answer that is not JSON (axum's 405 with an empty body, tower-http's 408
/// and 413, a static file's 404) gets the documented error shape, keeping its status.
pub async fn json_errors(req: axum::extract::Request, next: axum::middleware::Next) -> Response {
    let method = req.method().clone();
    let path = req.uri().path().to_string();
    let resp = next.run(req).await;
    let status = resp.status();
    let is_json = resp
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|c| c.starts_with("application/json"));
    if status.as_u16() < 400 || is_json {
        return resp;
    }
    let allow = resp.headers().get(axum::http::header::ALLOW).cloned();
    let text = axum::body::to_bytes(resp.into_body(), 4096)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let reason = status.canonical_reason().unwrap_or("error");
    let message = match (status.as_u16(), text.is_empty()) {
        (405, _) => format!(
            "{method} is not allowed on {path}; allowed: {}",
            allow
                .as_ref()
                .and_then(|v| v.to_str().ok())
                .unwrap_or("see GET /api/openapi.json")
        ),
        (413, _) => format!(
            "request body is larger than the limit of {} bytes",
            super::extract::MAX_BODY_BYTES
        ),
        (_, true) => format!("{reason}: {method} {path}"),
        (_, false) => text,
    };
    let mut out = ApiError::new(status, code_of(status), message).into_response();
    if let Some(a) = allow {
        out.headers_mut().insert(axum::http::header::ALLOW, a);
    }
    out
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: ErrorDetail {
                code: self.code.to_string(),
                field: self.field,
                message: self.message,
            },
        };
        (self.status, Json(body)).into_response()
    }
}
