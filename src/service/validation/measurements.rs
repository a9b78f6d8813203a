//! `POST /api/measurements` (a JSON body, or a CSV body with the conditions as query
//! parameters), `GET /api/measurements[/{id}]`. Parsing and checking the data is
//! `crate::analysis::measurement`; this file maps its errors to the API's.

use super::super::answers::{MeasurementList, MeasurementSummary, MeasurementView};
use super::super::error::ApiError;
use super::super::extract::{malformed_json, Id, Name, QueryParams};
use super::super::records::{load, put, MEASUREMENT};
use super::super::{blocking, AppState};
use super::list_of;
use crate::analysis::measurement::{self, Measurement, MeasurementError};
use axum::body::Bytes;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::Json;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// Query parameters that are not conditions of a CSV upload.
const CSV_META: [&str; 2] = ["name", "uncertainty"];

/// 422 for a measurement the analysis layer refused (`invalid_csv` when it names a line).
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

/// A CSV or .xlsx upload: the body is the table, the name and conditions are query parameters.
fn from_table(body: &[u8], q: &BTreeMap<String, String>) -> Result<Measurement, ApiError> {
    let qs = |k: &str| q.get(k).map(String::as_str).filter(|s| !s.is_empty());
    let name = qs("name").ok_or_else(|| ApiError::invalid("name", "a CSV upload needs ?name=... (and the conditions as query parameters, e.g. &test=mtct&n50=20)"))?;
    let name = Name::check(name).map_err(|m| ApiError::invalid("name", m))?;
    let unc = match qs("uncertainty") {
        Some(u) => Some(
            u.parse::<f64>()
                .map_err(|_| ApiError::invalid("uncertainty", format!("`{u}` is not a number")))?,
        ),
        None => None,
    };
    let cond: Map<String, Value> = q
        .iter()
        .filter(|(k, _)| !CSV_META.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), query_value(v)))
        .collect();
    let cond = measurement::normalise_conditions(&Value::Object(cond)).map_err(meas_err)?;
    // CSV text or an .xlsx workbook (told apart by the zip signature)
    let cols = measurement::parse_bytes(body).map_err(meas_err)?;
    Measurement::new(&name.0, cond, cols, unc).map_err(meas_err)
}

/// A JSON upload `{name, conditions, csv | columns, uncertainty?}`.
fn from_json(body: &[u8]) -> Result<Measurement, ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Err(ApiError::bad_request("malformed_json", "empty request body; expected JSON {name, conditions, csv|columns} or a CSV body with Content-Type text/csv"));
    }
    let v: Value = serde_json::from_slice(body).map_err(malformed_json)?;
    if !v.is_object() {
        return Err(ApiError::invalid(
            "",
            "the body must be a JSON object {name, conditions, csv | columns, uncertainty?}",
        ));
    }
    if let Some(n) = v.get("name").and_then(Value::as_str) {
        Name::check(n).map_err(|m| ApiError::invalid("name", m))?;
    }
    measurement::parse_upload_json(&v).map_err(meas_err)
}

/// `POST /api/measurements`: a JSON body, or a CSV body (Content-Type text/csv) or an .xlsx
/// workbook (its media type) with
/// `?name=..&test=mtct&n50=20&...` as query parameters. The content type was checked by `guard`.
pub async fn post(
    State(state): State<AppState>,
    headers: HeaderMap,
    q: Result<Query<BTreeMap<String, String>>, QueryRejection>,
    body: Bytes,
) -> Result<(StatusCode, Json<MeasurementSummary>), ApiError> {
    let is_table = headers
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .map(|c| c.to_ascii_lowercase())
        .is_some_and(|c| c.starts_with("text/csv") || c.starts_with(super::super::guard::XLSX));
    let m = if is_table {
        let Query(q) = q.map_err(|e| ApiError::bad_request("bad_query", e.body_text()))?;
        from_table(&body, &q)?
    } else {
        from_json(&body)?
    };
    let mut out = MeasurementSummary {
        conditions: m.conditions.clone(),
        id: 0,
        kind: m.kind.clone(),
        name: m.name.clone(),
        points: m.x.len(),
        uncertainty_source: m.uncertainty_source,
        x_name: m.x_name.clone(),
        y_name: m.y_name.clone(),
    };
    out.id = blocking(&state, move |st| {
        put(st.store(), MEASUREMENT, &m.name.clone(), &m)
    })
    .await?;
    Ok((StatusCode::CREATED, Json(out)))
}

/// `GET /api/measurements/{id}`.
pub async fn get(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<MeasurementView>, ApiError> {
    let measurement: Measurement =
        blocking(&state, move |st| load(st.store(), MEASUREMENT, id)).await?;
    Ok(Json(MeasurementView { id, measurement }))
}

/// `GET /api/measurements?limit=&offset=`.
pub async fn list(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<MeasurementList>, ApiError> {
    let measurements = blocking(&state, move |st| list_of(st.store(), MEASUREMENT, &q)).await?;
    Ok(Json(MeasurementList { measurements }))
}
