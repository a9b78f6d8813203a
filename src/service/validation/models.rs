//! `POST /api/models` {name, effects, parent?}, `GET /api/models[/{id}]`. A model's effects are
//! checked against the registry (names, parameters, bounds) through the spec validator.

use super::super::answers::{Model, ModelList};
use super::super::error::ApiError;
use super::super::extract::{Id, Name, QueryParams, Typed};
use super::super::records::{load, put, ModelDoc, MODEL};
use super::super::store::Store;
use super::super::{blocking, AppState};
use super::list_of;
use crate::input::{parse_spec, EffectSpec};
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::Deserialize;
use serde_json::json;

/// Body of `POST /api/models` (and of a new version in `POST /api/studies/{id}/versions`).
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelRequest {
    pub name: Name,
    #[serde(default)]
    pub effects: Vec<EffectSpec>,
    #[serde(default)]
    pub parent: Option<i64>,
}

/// Validate effects against the registry; errors name `effects[k].<param>`.
pub fn check_effects(effects: &[EffectSpec]) -> Result<(), ApiError> {
    parse_spec(&json!({"test": "mtct", "effects": effects}))
        .map(|_| ())
        .map_err(|e| ApiError::invalid(e.field, e.message))
}

/// Check and store a model; returns its id and document.
pub fn create(store: &Store, req: ModelRequest) -> Result<(i64, ModelDoc), ApiError> {
    check_effects(&req.effects)?;
    if let Some(pid) = req.parent {
        load::<ModelDoc>(store, MODEL, pid)
            .map_err(|_| ApiError::invalid("parent", format!("no model with id {pid}")))?;
    }
    let doc = ModelDoc {
        name: req.name.0,
        effects: req.effects,
        parent: req.parent,
        origin: None,
    };
    let id = put(store, MODEL, &doc.name, &doc)?;
    Ok((id, doc))
}

/// The API JSON of a model.
pub fn model_json(id: i64, m: &ModelDoc) -> Model {
    Model {
        effects: m.effects.clone(),
        id,
        name: m.name.clone(),
        origin: m.origin.clone(),
        parent: m.parent,
    }
}

/// `POST /api/models`.
pub async fn post(
    State(state): State<AppState>,
    Typed(req): Typed<ModelRequest>,
) -> Result<(StatusCode, Json<Model>), ApiError> {
    let (id, m) = blocking(&state, move |st| create(st.store(), req)).await?;
    Ok((StatusCode::CREATED, Json(model_json(id, &m))))
}

/// `GET /api/models/{id}`.
pub async fn get(State(state): State<AppState>, Id(id): Id) -> Result<Json<Model>, ApiError> {
    let m: ModelDoc = blocking(&state, move |st| load(st.store(), MODEL, id)).await?;
    Ok(Json(model_json(id, &m)))
}

/// `GET /api/models?limit=&offset=`.
pub async fn list(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<ModelList>, ApiError> {
    let models = blocking(&state, move |st| list_of(st.store(), MODEL, &q)).await?;
    Ok(Json(ModelList { models }))
}
