//! The validation loop's routes: measurements (JSON or CSV upload), models (a named set of
//! enabled effects with parameter values, optionally with a parent = an earlier version),
//! studies (measurements plus the model versions tried on them, each with its error),
//! comparisons and diagnoses (queued jobs of kind `comparison` / `diagnosis`, run by the worker
//! pool through the simulation cache). Records are stored as documents (kinds `measurement`,
//! `model`, `study`); the analysis itself is `crate::analysis::{measurement, compare, diagnose}`.
//!
//! The loop: `POST /api/measurements` (each), `POST /api/models` (the baseline, `effects: []`),
//! `POST /api/studies` {measurements, models} (queues a comparison per model),
//! `POST /api/diagnoses` {study_id, model_id}, then `POST /api/studies/{id}/versions`
//! {from_diagnosis: id} enables the top-ranked effect with its fitted values as a new model
//! version and compares it; `GET /api/studies/{id}` shows every version's error, the overlay of
//! model and measured curves and the residuals.

use super::error::ApiError;
use super::extract::{Id, JsonBody, QueryParams};
use super::store::Store;
use super::worker::{self, JobContext};
use super::{blocking, AppState};
use crate::analysis::compare::{self, Comparison};
use crate::analysis::diagnose::{self, DiagnoseOptions, Diagnosis};
use crate::analysis::measurement::{self, Measurement, MeasurementError};
use crate::engine::{Recorder, RunResult};
use crate::spec::{parse_spec, EffectSpec, Plan};
use axum::body::Bytes;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Job kinds run by `worker::execute`.
pub const COMPARISON: &str = "comparison";
pub const DIAGNOSIS: &str = "diagnosis";

const MEASUREMENT: &str = "measurement";
const MODEL: &str = "model";
const STUDY: &str = "study";

/// Routes merged into the API router.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route(
            "/api/measurements",
            post(post_measurement).get(list_measurements),
        )
        .route("/api/measurements/{id}", get(get_measurement))
        .route("/api/models", post(post_model).get(list_models))
        .route("/api/models/{id}", get(get_model))
        .route("/api/studies", post(post_study).get(list_studies))
        .route("/api/studies/{id}", get(get_study))
        .route("/api/studies/{id}/versions", post(post_version))
        .route("/api/comparisons", post(post_comparison))
        .route("/api/comparisons/{id}", get(get_comparison))
        .route("/api/diagnoses", post(post_diagnosis))
        .route("/api/diagnoses/{id}", get(get_diagnosis))
}

// ---------------------------------------------------------------------------------------------
// stored records

/// A model: a named set of enabled effects (a version of the physics).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelDoc {
    pub name: String,
    pub effects: Vec<EffectSpec>,
    /// The model this one was derived from (its earlier version), if any.
    pub parent: Option<i64>,
    /// How it was made, e.g. "from diagnosis 12: edge_debond".
    pub origin: Option<String>,
}

/// One model version tried in a study, with the comparison job that scores it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VersionDoc {
    pub model_id: i64,
    pub comparison_id: i64,
}

/// A study: measurements and the model versions tried on them, in order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyDoc {
    pub name: String,
    pub measurements: Vec<i64>,
    pub versions: Vec<VersionDoc>,
    pub diagnoses: Vec<i64>,
}

fn load<T: for<'de> Deserialize<'de>>(store: &Store, kind: &str, id: i64) -> Result<T, ApiError> {
    let d = store
        .document(kind, id)?
        .ok_or_else(|| ApiError::not_found(kind, id))?;
    serde_json::from_str(&d.body)
        .map_err(|e| ApiError::internal(format!("{kind} {id}: stored body unreadable: {e}")))
}

fn put<T: Serialize>(store: &Store, kind: &str, name: &str, doc: &T) -> Result<i64, ApiError> {
    let v = serde_json::to_value(doc).map_err(|e| ApiError::internal(e.to_string()))?;
    Ok(store.insert_document(kind, Some(name), &v)?)
}

fn update<T: Serialize>(store: &Store, kind: &str, id: i64, doc: &T) -> Result<(), ApiError> {
    let v = serde_json::to_value(doc).map_err(|e| ApiError::internal(e.to_string()))?;
    if store.update_document(kind, id, &v)? {
        Ok(())
    } else {
        Err(ApiError::not_found(kind, id))
    }
}

/// " mm" for a unit, nothing for a dimensionless "1".
fn unit_suffix(unit: &str) -> String {
    if unit == "1" || unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

fn meas_err(e: MeasurementError) -> ApiError {
    let field = e.field.clone().unwrap_or_else(|| {
        if e.line.is_some() {
            "csv".into()
        } else {
            String::new()
        }
    });
    let mut err = ApiError::new(
        StatusCode::UNPROCESSABLE_ENTITY,
        "invalid_measurement",
        e.to_string(),
    )
    .with_field(field);
    if e.line.is_some() {
        err.code = "invalid_csv";
    }
    err
}

// ---------------------------------------------------------------------------------------------
// measurements

/// Query parameters that are not conditions of a CSV upload.
const CSV_META: [&str; 2] = ["name", "uncertainty"];

/// A query value as JSON: a number if it reads as one, else a string.
fn query_value(s: &str) -> Value {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => json!(v),
        _ => match s {
            "true" => json!(true),
            "false" => json!(false),
            _ => json!(s),
        },
    }
}

/// `POST /api/measurements`: a JSON body `{name, conditions, csv | columns, uncertainty?}`, or a
/// CSV body (Content-Type text/csv) with `?name=..&test=mtct&n50=20&...` as query parameters.
async fn post_measurement(
    State(state): State<AppState>,
    headers: HeaderMap,
    q: Result<Query<BTreeMap<String, String>>, QueryRejection>,
    body: Bytes,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let ctype = headers
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_ascii_lowercase();
    let m = if ctype.contains("csv") || ctype.starts_with("text/plain") {
        let text = std::str::from_utf8(&body).map_err(|e| {
            ApiError::bad_request("bad_body", format!("CSV body is not UTF-8: {e}"))
        })?;
        let Query(q) = q.map_err(|e| ApiError::bad_request("bad_query", e.body_text()))?;
        let qs = |k: &str| q.get(k).map(String::as_str).filter(|s| !s.is_empty());
        let name = qs("name").ok_or_else(|| ApiError::invalid("name", "a CSV upload needs ?name=... (and the conditions as query parameters, e.g. &test=mtct&n50=20)"))?;
        let unc =
            match qs("uncertainty") {
                Some(u) => Some(u.parse::<f64>().map_err(|_| {
                    ApiError::invalid("uncertainty", format!("`{u}` is not a number"))
                })?),
                None => None,
            };
        let cond: Map<String, Value> = q
            .iter()
            .filter(|(k, _)| !CSV_META.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), query_value(v)))
            .collect();
        let cond = measurement::normalise_conditions(&Value::Object(cond)).map_err(meas_err)?;
        let cols = measurement::parse_csv(text).map_err(meas_err)?;
        Measurement::new(name, cond, cols, unc).map_err(meas_err)?
    } else {
        if body.iter().all(u8::is_ascii_whitespace) {
            return Err(ApiError::bad_request("malformed_json", "empty request body; expected JSON {name, conditions, csv|columns} or a CSV body with Content-Type text/csv"));
        }
        let v: Value = serde_json::from_slice(&body).map_err(super::extract::malformed_json)?;
        measurement::parse_upload_json(&v).map_err(meas_err)?
    };
    let summary = json!({"name": m.name, "kind": m.kind, "x_name": m.x_name, "y_name": m.y_name, "points": m.x.len(), "uncertainty_source": m.uncertainty_source, "conditions": m.conditions});
    let id = blocking(&state, move |st| {
        put(st.store(), MEASUREMENT, &m.name.clone(), &m)
    })
    .await?;
    let mut out = summary;
    out["id"] = json!(id);
    Ok((StatusCode::CREATED, Json(out)))
}

async fn get_measurement(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<Value>, ApiError> {
    let m: Measurement = blocking(&state, move |st| load(st.store(), MEASUREMENT, id)).await?;
    let mut v = serde_json::to_value(&m).map_err(|e| ApiError::internal(e.to_string()))?;
    v["id"] = json!(id);
    Ok(Json(v))
}

fn list_of(store: &Store, kind: &str, q: &QueryParams) -> Result<Vec<Value>, ApiError> {
    q.only(&["limit", "offset"])?;
    let limit = q.int("limit", 1, 1000)?.unwrap_or(100);
    let offset = q.int("offset", 0, i64::MAX)?.unwrap_or(0);
    Ok(store
        .list_documents(kind, limit, offset)?
        .into_iter()
        .map(|d| json!({"id": d.id, "name": d.name, "created_at": d.created_at, "updated_at": d.updated_at}))
        .collect())
}

async fn list_measurements(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<Value>, ApiError> {
    let v = blocking(&state, move |st| list_of(st.store(), MEASUREMENT, &q)).await?;
    Ok(Json(json!({ "measurements": v })))
}

// ---------------------------------------------------------------------------------------------
// models

/// Validate a model's effects against the registry (names, parameters, bounds).
fn check_effects(v: &Value, path: &str) -> Result<Vec<EffectSpec>, ApiError> {
    let effects: Vec<EffectSpec> = serde_json::from_value(v.clone()).map_err(|e| {
        ApiError::invalid(
            path,
            format!("must be a list of {{\"name\": .., <param>: number}}: {e}"),
        )
    })?;
    parse_spec(&json!({"test": "mtct", "effects": effects}))
        .map_err(|e| ApiError::invalid(e.field.replacen("effects", path, 1), e.message))?;
    Ok(effects)
}

fn create_model(store: &Store, body: &Value, path: &str) -> Result<(i64, ModelDoc), ApiError> {
    let obj = body
        .as_object()
        .ok_or_else(|| ApiError::invalid(path, "must be an object {name, effects, parent?}"))?;
    let at = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    if let Some(k) = obj
        .keys()
        .find(|k| !["name", "effects", "parent"].contains(&k.as_str()))
    {
        return Err(ApiError::invalid(
            at(k),
            "unknown field; known: name, effects, parent",
        ));
    }
    let name = obj
        .get("name")
        .and_then(Value::as_str)
        .filter(|s| !s.trim().is_empty())
        .ok_or_else(|| ApiError::invalid(at("name"), "missing or empty"))?;
    let effects = check_effects(obj.get("effects").unwrap_or(&json!([])), &at("effects"))?;
    let parent = match obj.get("parent") {
        None | Some(Value::Null) => None,
        Some(p) => {
            let pid = p
                .as_i64()
                .ok_or_else(|| ApiError::invalid(at("parent"), "must be a model id"))?;
            load::<ModelDoc>(store, MODEL, pid)
                .map_err(|_| ApiError::invalid(at("parent"), format!("no model with id {pid}")))?;
            Some(pid)
        }
    };
    let doc = ModelDoc {
        name: name.to_string(),
        effects,
        parent,
        origin: None,
    };
    let id = put(store, MODEL, name, &doc)?;
    Ok((id, doc))
}

fn model_json(id: i64, m: &ModelDoc) -> Value {
    json!({"id": id, "name": m.name, "effects": m.effects, "parent": m.parent, "origin": m.origin})
}

async fn post_model(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let (id, m) = blocking(&state, move |st| create_model(st.store(), &body, "")).await?;
    Ok((StatusCode::CREATED, Json(model_json(id, &m))))
}

async fn get_model(State(state): State<AppState>, Id(id): Id) -> Result<Json<Value>, ApiError> {
    let m: ModelDoc = blocking(&state, move |st| load(st.store(), MODEL, id)).await?;
    Ok(Json(model_json(id, &m)))
}

async fn list_models(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<Value>, ApiError> {
    let v = blocking(&state, move |st| list_of(st.store(), MODEL, &q)).await?;
    Ok(Json(json!({ "models": v })))
}

// ---------------------------------------------------------------------------------------------
// comparisons and diagnoses (jobs)

fn ids_of(v: Option<&Value>, path: &str) -> Result<Vec<i64>, ApiError> {
    let arr = v
        .and_then(Value::as_array)
        .ok_or_else(|| ApiError::invalid(path, "must be a list of ids"))?;
    arr.iter()
        .enumerate()
        .map(|(k, x)| {
            x.as_i64()
                .ok_or_else(|| ApiError::invalid(format!("{path}[{k}]"), "must be an integer id"))
        })
        .collect()
}

fn id_of(obj: &Map<String, Value>, key: &str) -> Result<i64, ApiError> {
    obj.get(key)
        .and_then(Value::as_i64)
        .ok_or_else(|| ApiError::invalid(key, "missing or not an integer id"))
}

/// Queue a comparison of `model_id` on the measurements (recorded as a study version when a
/// study is given: a later comparison of the same model replaces the earlier one).
fn queue_comparison(
    state: &AppState,
    model_id: i64,
    measurements: &[i64],
    study_id: Option<i64>,
) -> Result<i64, ApiError> {
    let store = state.store();
    load::<ModelDoc>(store, MODEL, model_id)
        .map_err(|_| ApiError::invalid("model_id", format!("no model with id {model_id}")))?;
    if measurements.is_empty() {
        return Err(ApiError::invalid(
            "measurements",
            "at least one measurement is needed",
        ));
    }
    for (k, &m) in measurements.iter().enumerate() {
        if store.document(MEASUREMENT, m)?.is_none() {
            return Err(ApiError::invalid(
                format!("measurements[{k}]"),
                format!("no measurement with id {m}"),
            ));
        }
    }
    let id = state.enqueue(
        COMPARISON,
        &json!({"model_id": model_id, "measurements": measurements, "study_id": study_id}),
    )?;
    if let Some(sid) = study_id {
        let mut s: StudyDoc = load(store, STUDY, sid)?;
        match s.versions.iter_mut().find(|v| v.model_id == model_id) {
            Some(v) => v.comparison_id = id,
            None => s.versions.push(VersionDoc {
                model_id,
                comparison_id: id,
            }),
        }
        update(store, STUDY, sid, &s)?;
    }
    Ok(id)
}

/// `POST /api/comparisons` {model_id, study_id} or {model_id, measurements: [ids]}.
async fn post_comparison(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let obj = body.as_object().cloned().ok_or_else(|| {
        ApiError::invalid(
            "",
            "body must be {model_id, study_id} or {model_id, measurements}",
        )
    })?;
    if let Some(k) = obj
        .keys()
        .find(|k| !["model_id", "study_id", "measurements"].contains(&k.as_str()))
    {
        return Err(ApiError::invalid(
            k.clone(),
            "unknown field; known: model_id, study_id, measurements",
        ));
    }
    let id = blocking(&state, move |st| {
        let model_id = id_of(&obj, "model_id")?;
        let (ms, sid) = match obj.get("study_id") {
            Some(s) => {
                let sid = s
                    .as_i64()
                    .ok_or_else(|| ApiError::invalid("study_id", "must be an integer id"))?;
                let study: StudyDoc = load(st.store(), STUDY, sid).map_err(|_| {
                    ApiError::invalid("study_id", format!("no study with id {sid}"))
                })?;
                (study.measurements, Some(sid))
            }
            None => (ids_of(obj.get("measurements"), "measurements")?, None),
        };
        queue_comparison(st, model_id, &ms, sid)
    })
    .await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "kind": COMPARISON, "status": "queued"})),
    ))
}

/// `POST /api/diagnoses` {study_id, model_id, candidates?, bounds?, grid_points?, refine_iterations?, refine_top?}.
async fn post_diagnosis(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let mut obj = body
        .as_object()
        .cloned()
        .ok_or_else(|| ApiError::invalid("", "body must be {study_id, model_id, ...options}"))?;
    let id = blocking(&state, move |st| {
        let sid = id_of(&obj, "study_id")?;
        let model_id = id_of(&obj, "model_id")?;
        let mut study: StudyDoc = load(st.store(), STUDY, sid)
            .map_err(|_| ApiError::invalid("study_id", format!("no study with id {sid}")))?;
        let model: ModelDoc = load(st.store(), MODEL, model_id)
            .map_err(|_| ApiError::invalid("model_id", format!("no model with id {model_id}")))?;
        obj.remove("study_id");
        obj.remove("model_id");
        let opts: DiagnoseOptions =
            serde_json::from_value(Value::Object(obj.clone())).map_err(|e| {
                let msg = e.to_string();
                let field = msg
                    .strip_prefix("unknown field `")
                    .and_then(|r| r.split('`').next())
                    .unwrap_or("")
                    .to_string();
                ApiError::invalid(field, msg)
            })?;
        // check candidates and bounds now rather than in the job
        for (k, c) in opts.candidates.iter().flatten().enumerate() {
            if !crate::engine::effects::registry()
                .iter()
                .any(|r| r.name == c)
            {
                return Err(ApiError::invalid(
                    format!("candidates[{k}]"),
                    format!("unknown effect `{c}`"),
                ));
            }
            if model.effects.iter().any(|e| &e.name == c) {
                return Err(ApiError::invalid(
                    format!("candidates[{k}]"),
                    format!("`{c}` is already in the model"),
                ));
            }
        }
        for (eff, ps) in &opts.bounds {
            let info = crate::engine::effects::registry()
                .iter()
                .find(|r| r.name == eff)
                .ok_or_else(|| ApiError::invalid(format!("bounds.{eff}"), "unknown effect"))?;
            for (p, [lo, hi]) in ps {
                let q = info.params.iter().find(|q| q.name == p).ok_or_else(|| {
                    ApiError::invalid(format!("bounds.{eff}.{p}"), "unknown parameter")
                })?;
                if !(lo < hi && *lo >= q.min && *hi <= q.max) {
                    return Err(ApiError::invalid(
                        format!("bounds.{eff}.{p}"),
                        format!("need min < max within [{}, {}]", q.min, q.max),
                    ));
                }
            }
        }
        let id = st.enqueue(
            DIAGNOSIS,
            &json!({"study_id": sid, "model_id": model_id, "options": opts}),
        )?;
        study.diagnoses.push(id);
        update(st.store(), STUDY, sid, &study)?;
        Ok(id)
    })
    .await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "kind": DIAGNOSIS, "status": "queued"})),
    ))
}

fn job_view(store: &Store, id: i64, kind: &str) -> Result<Value, ApiError> {
    let j = store
        .job(id, true)?
        .filter(|j| j.kind == kind)
        .ok_or_else(|| ApiError::not_found(kind, id))?;
    let payload: Value = serde_json::from_str(&j.payload).unwrap_or(Value::Null);
    let result: Value = j
        .result
        .as_deref()
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or(Value::Null);
    Ok(json!({
        "id": j.id, "kind": j.kind, "status": j.status, "progress": j.progress, "request": payload,
        "result": result, "error": j.error, "created_at": j.created_at, "started_at": j.started_at, "finished_at": j.finished_at,
    }))
}

async fn get_comparison(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| job_view(st.store(), id, COMPARISON)).await?,
    ))
}

async fn get_diagnosis(State(state): State<AppState>, Id(id): Id) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| job_view(st.store(), id, DIAGNOSIS)).await?,
    ))
}

// ---------------------------------------------------------------------------------------------
// studies

/// `POST /api/studies` {name, measurements: [ids], models?: [ids]}: a comparison is queued per model.
async fn post_study(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let obj = body
        .as_object()
        .cloned()
        .ok_or_else(|| ApiError::invalid("", "body must be {name, measurements, models?}"))?;
    let out = blocking(&state, move |st| {
        if let Some(k) = obj
            .keys()
            .find(|k| !["name", "measurements", "models"].contains(&k.as_str()))
        {
            return Err(ApiError::invalid(
                k.clone(),
                "unknown field; known: name, measurements, models",
            ));
        }
        let name = obj
            .get("name")
            .and_then(Value::as_str)
            .filter(|s| !s.trim().is_empty())
            .ok_or_else(|| ApiError::invalid("name", "missing or empty"))?;
        let ms = ids_of(obj.get("measurements"), "measurements")?;
        if ms.is_empty() {
            return Err(ApiError::invalid(
                "measurements",
                "at least one measurement is needed",
            ));
        }
        for (k, &m) in ms.iter().enumerate() {
            if st.store().document(MEASUREMENT, m)?.is_none() {
                return Err(ApiError::invalid(
                    format!("measurements[{k}]"),
                    format!("no measurement with id {m}"),
                ));
            }
        }
        let models = match obj.get("models") {
            None => vec![],
            Some(v) => ids_of(Some(v), "models")?,
        };
        for (k, &m) in models.iter().enumerate() {
            if st.store().document(MODEL, m)?.is_none() {
                return Err(ApiError::invalid(
                    format!("models[{k}]"),
                    format!("no model with id {m}"),
                ));
            }
        }
        let sid = put(
            st.store(),
            STUDY,
            name,
            &StudyDoc {
                name: name.into(),
                measurements: ms.clone(),
                versions: vec![],
                diagnoses: vec![],
            },
        )?;
        let comps = models
            .iter()
            .map(|&m| queue_comparison(st, m, &ms, Some(sid)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(json!({"id": sid, "name": name, "measurements": ms, "comparisons": comps}))
    })
    .await?;
    Ok((StatusCode::CREATED, Json(out)))
}

/// `POST /api/studies/{id}/versions`: add a model version and compare it. Body: {model_id}, or a
/// new model {name, effects, parent?}, or {from_diagnosis: id} (the diagnosis's model plus its
/// top significant effect at the fitted values; `effect` picks another ranked candidate).
async fn post_version(
    State(state): State<AppState>,
    Id(sid): Id,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let out = blocking(&state, move |st| {
        let store = st.store();
        let study: StudyDoc = load(store, STUDY, sid)?;
        let obj = body.as_object().cloned().ok_or_else(|| ApiError::invalid("", "body must be {model_id} or {name, effects, parent?} or {from_diagnosis}"))?;
        let model_id = if let Some(d) = obj.get("from_diagnosis") {
            let did = d.as_i64().ok_or_else(|| ApiError::invalid("from_diagnosis", "must be a diagnosis id"))?;
            let j = store.job(did, true)?.filter(|j| j.kind == DIAGNOSIS).ok_or_else(|| ApiError::invalid("from_diagnosis", format!("no diagnosis with id {did}")))?;
            if j.status != "done" {
                return Err(ApiError::conflict(format!("diagnosis {did} is {}, not done", j.status)));
            }
            let diag: Diagnosis = serde_json::from_str(j.result.as_deref().unwrap_or("null")).map_err(|e| ApiError::internal(format!("diagnosis {did}: {e}")))?;
            let payload: Value = serde_json::from_str(&j.payload).unwrap_or(Value::Null);
            let parent = payload["model_id"].as_i64();
            let pick = match obj.get("effect").and_then(Value::as_str) {
                Some(name) => diag.candidates.iter().find(|c| c.effect == name).ok_or_else(|| ApiError::invalid("effect", format!("`{name}` is not a candidate of diagnosis {did}")))?,
                None => diag.candidates.iter().find(|c| c.significant).ok_or_else(|| {
                    ApiError::conflict(format!("diagnosis {did} found no significant effect ({}); name one with `effect` to add it anyway", diag.verdict))
                })?,
            };
            let mut effects = diag.model_effects.clone();
            effects.push(pick.enable.clone());
            let pname = match parent {
                Some(p) => load::<ModelDoc>(store, MODEL, p).map(|m| m.name).unwrap_or_default(),
                None => String::new(),
            };
            let fitted = pick.fitted.iter().map(|f| format!("{} = {:.4}{}", f.name, f.value, unit_suffix(&f.unit))).collect::<Vec<_>>().join(", ");
            let name = format!("{pname} + {} ({fitted})", pick.effect).trim_start_matches(" + ").to_string();
            let doc = ModelDoc { name: name.clone(), effects, parent, origin: Some(format!("diagnosis {did}: {}", pick.effect)) };
            put(store, MODEL, &name, &doc)?
        } else if let Some(m) = obj.get("model_id") {
            let mid = m.as_i64().ok_or_else(|| ApiError::invalid("model_id", "must be a model id"))?;
            load::<ModelDoc>(store, MODEL, mid).map_err(|_| ApiError::invalid("model_id", format!("no model with id {mid}")))?;
            mid
        } else {
            create_model(store, &Value::Object(obj), "")?.0
        };
        let cid = queue_comparison(st, model_id, &study.measurements, Some(sid))?;
        let version = load::<StudyDoc>(store, STUDY, sid)?.versions.iter().position(|v| v.model_id == model_id).map(|k| k + 1);
        Ok(json!({"study_id": sid, "model_id": model_id, "comparison_id": cid, "version": version}))
    })
    .await?;
    Ok((StatusCode::ACCEPTED, Json(out)))
}

/// `GET /api/studies/{id}`: measurements, every version with its error (once its comparison is
/// done), the overlay (per measurement: measured points with uncertainty, and per version the
/// model on those points, its whole curve and the residuals), and the diagnoses.
async fn get_study(State(state): State<AppState>, Id(sid): Id) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| study_json(st.store(), sid)).await?,
    ))
}

fn study_json(store: &Store, sid: i64) -> Result<Value, ApiError> {
    let s: StudyDoc = load(store, STUDY, sid)?;
    let mut measurements = vec![];
    for &mid in &s.measurements {
        let m: Measurement = load(store, MEASUREMENT, mid)?;
        measurements.push(json!({"id": mid, "name": m.name, "conditions": m.conditions, "x_name": m.x_name, "y_name": m.y_name,
            "x": m.x, "measured": m.y, "sd": m.sd, "uncertainty_source": m.uncertainty_source, "versions": []}));
    }
    let mut versions = vec![];
    for (k, v) in s.versions.iter().enumerate() {
        let model: Option<ModelDoc> = load(store, MODEL, v.model_id).ok();
        let job = store.job(v.comparison_id, true)?;
        let cmp: Option<Comparison> = job
            .as_ref()
            .and_then(|j| j.result.as_deref())
            .and_then(|t| serde_json::from_str(t).ok());
        versions.push(json!({
            "version": k + 1,
            "model_id": v.model_id,
            "model_name": model.as_ref().map(|m| m.name.clone()),
            "effects": model.as_ref().map(|m| m.effects.clone()),
            "parent": model.as_ref().and_then(|m| m.parent),
            "comparison_id": v.comparison_id,
            "status": job.as_ref().map(|j| j.status.clone()),
            "progress": job.as_ref().map(|j| j.progress),
            "job_error": job.as_ref().and_then(|j| j.error.clone()),
            "error": cmp.as_ref().map(|c| c.normalised_error),
            "noise_level": cmp.as_ref().map(|c| c.noise_level),
            "chi2": cmp.as_ref().map(|c| c.chi2),
            "reduced_chi2": cmp.as_ref().map(|c| c.reduced_chi2),
            "verdict": cmp.as_ref().map(|c| c.verdict.clone()),
            "where_it_fails": cmp.as_ref().map(|c| &c.where_it_fails),
        }));
        if let Some(c) = &cmp {
            for mc in &c.measurements {
                if let Some(slot) = measurements.get_mut(mc.index) {
                    if let Some(a) = slot["versions"].as_array_mut() {
                        a.push(json!({"version": k + 1, "model": mc.model, "residual": mc.residual, "model_curve_x": mc.model_curve_x,
                            "model_curve_y": mc.model_curve_y, "normalised_error": mc.normalised_error, "reduced_chi2": mc.reduced_chi2,
                            "regimes": mc.regimes, "summary": mc.summary}));
                    }
                }
            }
        }
    }
    let mut diagnoses = vec![];
    for &d in &s.diagnoses {
        if let Some(j) = store.job(d, true)? {
            let r: Option<Diagnosis> = j
                .result
                .as_deref()
                .and_then(|t| serde_json::from_str(t).ok());
            diagnoses.push(json!({"id": d, "status": j.status, "progress": j.progress, "error": j.error,
                "verdict": r.as_ref().map(|x| x.verdict.clone()), "best": r.as_ref().and_then(|x| x.best.clone()),
                "ranking": r.as_ref().map(|x| x.candidates.iter().map(|c| json!({"rank": c.rank, "effect": c.effect, "fitted": c.fitted,
                    "error_left": c.error_left, "delta_bic": c.delta_bic, "share_of_misfit": c.share_of_misfit, "significant": c.significant})).collect::<Vec<_>>())}));
        }
    }
    Ok(
        json!({"id": sid, "name": s.name, "measurements": measurements, "versions": versions, "diagnoses": diagnoses}),
    )
}

async fn list_studies(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<Value>, ApiError> {
    let v = blocking(&state, move |st| list_of(st.store(), STUDY, &q)).await?;
    Ok(Json(json!({ "studies": v })))
}

// ---------------------------------------------------------------------------------------------
// the jobs (called from worker::execute)

/// Recorder of one simulation inside an analysis job: only the cancel flag matters.
struct CancelOnly<'a>(&'a JobContext);

impl Recorder for CancelOnly<'_> {
    fn progress(&mut self, _fraction: f64, _displacement_mm: f64, _force_n: f64) {}
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

/// Progress of an analysis job (simulations done / planned), throttled.
struct Progress<'a> {
    ctx: &'a JobContext,
    last: Mutex<Option<Instant>>,
}

impl Progress<'_> {
    fn report(&self, done: usize, total: usize) {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_some_and(|t| t.elapsed() < Duration::from_millis(250)) {
            return;
        }
        *last = Some(Instant::now());
        let f = (done as f64 / total.max(1) as f64).min(0.99);
        let st = self.ctx.state();
        let _ = st
            .store()
            .set_progress(self.ctx.job_id, st.instance(), f, 0.0, 0.0);
        st.notify(self.ctx.job_id);
    }
}

fn load_inputs(
    store: &Store,
    payload: &Value,
) -> Result<(ModelDoc, Vec<Measurement>, Vec<i64>), String> {
    let mid = payload["model_id"]
        .as_i64()
        .ok_or("payload without model_id")?;
    let model: ModelDoc = load(store, MODEL, mid).map_err(|e| e.message)?;
    let ids: Vec<i64> = match payload["study_id"].as_i64() {
        Some(sid) if payload["measurements"].is_null() => {
            load::<StudyDoc>(store, STUDY, sid)
                .map_err(|e| e.message)?
                .measurements
        }
        _ => payload["measurements"]
            .as_array()
            .ok_or("payload without measurements")?
            .iter()
            .filter_map(Value::as_i64)
            .collect(),
    };
    let ms = ids
        .iter()
        .map(|&i| load::<Measurement>(store, MEASUREMENT, i).map_err(|e| e.message))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((model, ms, ids))
}

/// The simulate closure of analysis jobs: through the result cache, stopping on cancel.
fn simulator(ctx: &JobContext) -> impl Fn(&Plan) -> Result<RunResult, String> + Sync + '_ {
    move |plan: &Plan| {
        if ctx.cancelled() {
            return Err("cancelled".into());
        }
        worker::run_cached(ctx.store(), plan, &mut CancelOnly(ctx)).map(|r| r.0)
    }
}

/// Job kind `comparison`: payload {model_id, measurements: [ids], study_id?}.
pub fn run_comparison(payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    let (model, ms, ids) = load_inputs(ctx.store(), payload)?;
    let ctx = &*ctx;
    let sim = simulator(ctx);
    let prog = Progress {
        ctx,
        last: Mutex::new(None),
    };
    let c = compare::compare(&model.effects, &ms, Some(&ids), &sim, &|d, t| {
        prog.report(d, t)
    })?;
    if ctx.cancelled() {
        return Err("cancelled".into());
    }
    serde_json::to_value(c).map_err(|e| e.to_string())
}

/// Job kind `diagnosis`: payload {study_id, model_id, options}.
pub fn run_diagnosis(payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    let sid = payload["study_id"]
        .as_i64()
        .ok_or("payload without study_id")?;
    let mut p = payload.clone();
    p["measurements"] = Value::Null;
    p["study_id"] = json!(sid);
    let (model, ms, _) = load_inputs(ctx.store(), &p)?;
    let opts: DiagnoseOptions =
        serde_json::from_value(payload["options"].clone()).unwrap_or_default();
    let ctx = &*ctx;
    let sim = simulator(ctx);
    let prog = Progress {
        ctx,
        last: Mutex::new(None),
    };
    let d = diagnose::diagnose(&model.effects, &ms, &opts, &sim, &|d, t| prog.report(d, t))?;
    if ctx.cancelled() {
        return Err("cancelled".into());
    }
    serde_json::to_value(d).map_err(|e| e.to_string())
}

// ---------------------------------------------------------------------------------------------
// OpenAPI

fn op(summary: &str, description: &str, code: &str) -> Value {
    json!({"summary": summary, "description": description, "responses": {code: {"description": summary}, "404": {"description": "unknown id"}, "422": {"description": "invalid request; `field` names it"}}})
}

fn id_param() -> Value {
    json!([{"name": "id", "in": "path", "required": true, "schema": {"type": "integer"}}])
}

/// OpenAPI `paths` entries of these routes, merged into `GET /api/openapi.json`.
pub fn openapi_paths() -> Value {
    let with_id = |mut v: Value| {
        v["parameters"] = id_param();
        v
    };
    json!({
        "/api/measurements": {
            "post": op("Upload a measurement", "JSON {name, conditions: {test, n50, cracks, adhesion, geometry, speed, temperature, ...}, csv | columns, uncertainty?} or a CSV body (Content-Type text/csv) with name and conditions as query parameters. Header row with units: displacement_mm,force_n[,force_sd_n] | strain,stress_mpa[,stress_sd_mpa] | n50,initial_modulus_mpa[,initial_modulus_sd_mpa]. Errors name line and column.", "201"),
            "get": op("List measurements", "Newest first; limit, offset.", "200")
        },
        "/api/measurements/{id}": {"get": with_id(op("One measurement", "Conditions, points and uncertainty.", "200"))},
        "/api/models": {
            "post": op("Create a model", "{name, effects: [{name, <param>: number}], parent?}: a named set of enabled effects (a version of the physics).", "201"),
            "get": op("List models", "Newest first.", "200")
        },
        "/api/models/{id}": {"get": with_id(op("One model", "", "200"))},
        "/api/studies": {
            "post": op("Create a study", "{name, measurements: [ids], models?: [ids]}; a comparison job is queued per model.", "201"),
            "get": op("List studies", "Newest first.", "200")
        },
        "/api/studies/{id}": {"get": with_id(op("A study", "Every model version with its error, the overlay of model and measured curves, residuals, and the diagnoses.", "200"))},
        "/api/studies/{id}/versions": {"post": with_id(op("Add a model version", "{model_id} | {name, effects, parent?} | {from_diagnosis: id, effect?}: creates the version (from a diagnosis: its model plus the top significant effect at the fitted values) and queues its comparison.", "202"))},
        "/api/comparisons": {"post": op("Compare a model with measurements", "{model_id, study_id} or {model_id, measurements}: a queued job of kind comparison.", "202")},
        "/api/comparisons/{id}": {"get": with_id(op("A comparison job", "status, progress and, when done, result: RMSE, normalised error, chi2, residuals and where it fails, per measurement and overall.", "200"))},
        "/api/diagnoses": {"post": op("Diagnose the missing effect", "{study_id, model_id, candidates?, bounds?: {effect: {param: [min, max]}}, grid_points?, refine_iterations?, refine_top?}: a queued job of kind diagnosis.", "202")},
        "/api/diagnoses/{id}": {"get": with_id(op("A diagnosis job", "Ranked candidates with fitted values, error left, share of the misfit explained, dAIC/dBIC and significance; a verdict.", "200"))}
    })
}
