//! The validation loop's routes: measurements (JSON or CSV upload), models (a named set of
//! enabled effects with parameter values, optionally with a parent = an earlier version),
//! studies (measurements plus the model versions tried on them, each with its error),
//! comparisons and diagnoses (queued jobs of kind `comparison` / `diagnosis`, whose bodies are
//! in `service::analysis_jobs`). Every JSON body is a typed request struct (`extract::Typed`);
//! the records are in `service::records`; the OpenAPI text of these routes is in `openapi.rs`.
//!
//! The loop: `POST /api/measurements` (each), `POST /api/models` (the baseline, `effects: []`),
//! `POST /api/studies` {measurements, models} (queues a comparison per model),
//! `POST /api/diagnoses` {study_id, model_id}, then `POST /api/studies/{id}/versions`
//! {from_diagnosis: id} enables the top-ranked effect with its fitted values as a new model
//! version and compares it; `GET /api/studies/{id}` shows every version's error, the overlay of
//! model and measured curves and the residuals.

pub(crate) mod analyses;
mod measurements;
pub(crate) mod models;
pub(crate) mod studies;
pub(crate) mod study_record;

use super::answers::DocumentSummary;
use super::error::ApiError;
use super::extract::QueryParams;
use super::store::Store;
use super::AppState;
use axum::routing::{get, post};
use axum::Router;

/// Routes merged into the API router.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route(
            "/api/measurements",
            post(measurements::post).get(measurements::list),
        )
        .route("/api/measurements/{id}", get(measurements::get))
        .route("/api/models", post(models::post).get(models::list))
        .route("/api/models/{id}", get(models::get))
        .route("/api/studies", post(studies::post).get(studies::list))
        .route("/api/studies/{id}", get(studies::get))
        .route("/api/studies/{id}/versions", post(studies::post_version))
        .route("/api/comparisons", post(analyses::post_comparison))
        .route("/api/comparisons/{id}", get(analyses::get_comparison))
        .route("/api/diagnoses", post(analyses::post_diagnosis))
        .route("/api/diagnoses/{id}", get(analyses::get_diagnosis))
}

/// A page of documents of `kind` (id, name, times), newest first.
fn list_of(store: &Store, kind: &str, q: &QueryParams) -> Result<Vec<DocumentSummary>, ApiError> {
    q.only(&["limit", "offset"])?;
    let limit = q.int("limit", 1, 1000)?.unwrap_or(100);
    let offset = q.int("offset", 0, i64::MAX)?.unwrap_or(0);
    Ok(store
        .list_documents(kind, limit, offset)?
        .into_iter()
        .map(|d| DocumentSummary {
            created_at: d.created_at,
            id: d.id,
            name: d.name,
            updated_at: d.updated_at,
        })
        .collect())
}
