//! The validation loop's routes (measurements, models, studies, comparisons, diagnoses): owned
//! by the validation work, merged into the service router by `service::app`. Empty until it lands.

use super::AppState;
use axum::Router;

/// Routes merged into the API router.
pub fn routes() -> Router<AppState> {
    Router::new()
}

/// OpenAPI `paths` entries of these routes, merged into `GET /api/openapi.json`.
pub fn openapi_paths() -> serde_json::Value {
    serde_json::json!({})
}
