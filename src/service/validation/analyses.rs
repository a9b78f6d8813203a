//! `POST /api/comparisons`, `POST /api/diagnoses` and their `GET .../{id}`: the analysis jobs
//! of the loop. Requests are checked here (ids exist, candidates and bounds are known, the cost
//! is admitted) and queued; `service::analysis_jobs` runs them.

use super::super::admission;
use super::super::analysis_jobs::{ComparisonPayload, DiagnosisPayload};
use super::super::answers::{AnalysisJob, AnalysisQueued};
use super::super::error::ApiError;
use super::super::extract::{Id, Typed};
use super::super::job_types::{JobKind, JobStatus};
use super::super::records::{load, ModelDoc, VersionDoc, MEASUREMENT, MODEL};
use super::super::store::Store;
use super::super::{blocking, AppState};
use super::study_record::{check_ensemble, load_study, update_study};
use crate::analysis::compare;
use crate::analysis::diagnose::DiagnoseOptions;
use crate::analysis::ensemble::EnsembleOptions;
use crate::analysis::measurement::Measurement;
use crate::engine::effects::registry;
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// Body of `POST /api/comparisons`: {model_id, study_id} or {model_id, measurements}.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ComparisonRequest {
    pub model_id: i64,
    #[serde(default)]
    pub study_id: Option<i64>,
    #[serde(default)]
    pub measurements: Option<Vec<i64>>,
    /// Packing seeds per prediction (default: the study's, else 3; 1..=16).
    #[serde(default)]
    pub seeds: Option<usize>,
    /// First packing seed (default: the study's, else 1).
    #[serde(default)]
    pub first_seed: Option<u64>,
}

/// Body of `POST /api/diagnoses`: the study, the model, and the search options.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisRequest {
    pub study_id: i64,
    pub model_id: i64,
    #[serde(default)]
    pub candidates: Option<Vec<String>>,
    #[serde(default)]
    pub bounds: BTreeMap<String, BTreeMap<String, [f64; 2]>>,
    #[serde(default)]
    pub grid_points: Option<usize>,
    #[serde(default)]
    pub refine_iterations: Option<usize>,
    #[serde(default)]
    pub refine_top: Option<usize>,
    #[serde(default)]
    pub inputs: Option<Vec<String>>,
    #[serde(default)]
    pub seeds: Option<usize>,
    #[serde(default)]
    pub first_seed: Option<u64>,
    #[serde(default)]
    pub screen_seeds: Option<usize>,
    #[serde(default)]
    pub step_budget_factor: Option<f64>,
    #[serde(default)]
    pub false_alarm: Option<f64>,
    #[serde(default)]
    pub discriminate: Option<bool>,
    #[serde(default)]
    pub discriminate_step_budget_factor: Option<f64>,
    #[serde(default)]
    pub null_seeds: Option<usize>,
}

/// Admission: the simulations of `model` on the measurements, `repeats` times each.
fn admit(
    state: &AppState,
    model: &ModelDoc,
    measurements: &[i64],
    repeats: usize,
    what: &str,
) -> Result<(), ApiError> {
    let ms = measurements
        .iter()
        .map(|&m| load::<Measurement>(state.store(), MEASUREMENT, m))
        .collect::<Result<Vec<_>, _>>()?;
    let plans =
        compare::plans(&model.effects, &ms).map_err(|e| ApiError::invalid("measurements", e))?;
    admission::check_study(
        what,
        plans.iter().map(|p| &p.2),
        repeats,
        &state.options().limits,
    )?;
    Ok(())
}

/// Simulations per measurement row of a diagnosis: the count `analysis::diagnose` plans
/// (baseline, a grid per candidate, the refinement of the top ones, the control runs of the null).
fn diagnosis_repeats(opts: &DiagnoseOptions, model: &ModelDoc) -> usize {
    let names = match &opts.candidates {
        Some(c) => c.len(),
        None => registry()
            .iter()
            .filter(|r| !model.effects.iter().any(|e| e.name == r.name))
            .count(),
    };
    let inputs = opts
        .inputs
        .as_ref()
        .map_or(crate::analysis::inputs::INPUTS.len(), Vec::len);
    let grid_n = opts.grid_points.unwrap_or(6).clamp(3, 50);
    let iters = opts.refine_iterations.unwrap_or(8).clamp(2, 60);
    let top = opts.refine_top.unwrap_or(3);
    // every prediction is an ensemble over packing seeds (screening uses fewer; counted in full)
    let seeds = opts
        .seeds
        .unwrap_or(crate::analysis::ensemble::DEFAULT_SEEDS);
    let controls = opts
        .null_seeds
        .unwrap_or(crate::analysis::null::DEFAULT_NULL_SEEDS);
    seeds * (1 + (names + inputs) * grid_n + top.min(names) * iters + top.min(inputs) * iters)
        + controls
}

/// Queue a comparison of `model_id` on the measurements (recorded as a study version when a
/// study is given: a later comparison of the same model replaces the earlier one).
pub fn queue_comparison(
    state: &AppState,
    model_id: i64,
    measurements: &[i64],
    study_id: Option<i64>,
    ens: &EnsembleOptions,
) -> Result<i64, ApiError> {
    let store = state.store();
    let model = load::<ModelDoc>(store, MODEL, model_id)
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
    admit(state, &model, measurements, ens.seeds, "this comparison")?;
    let payload = ComparisonPayload {
        model_id,
        measurements: Some(measurements.to_vec()),
        study_id,
        ensemble: Some(ens.clone()),
    };
    let payload = serde_json::to_value(payload).map_err(|e| ApiError::internal(e.to_string()))?;
    let id = state.enqueue(JobKind::Comparison, &payload)?;
    if let Some(sid) = study_id {
        let mut s = load_study(store, sid)?;
        match s.versions.iter_mut().find(|v| v.model_id == model_id) {
            Some(v) => v.comparison_id = id,
            None => s.versions.push(VersionDoc {
                model_id,
                comparison_id: id,
            }),
        }
        update_study(store, sid, &s)?;
    }
    Ok(id)
}

/// `POST /api/comparisons`.
pub async fn post_comparison(
    State(state): State<AppState>,
    Typed(req): Typed<ComparisonRequest>,
) -> Result<(StatusCode, Json<AnalysisQueued>), ApiError> {
    let id = blocking(&state, move |st| {
        check_ensemble(req.seeds, req.first_seed)?;
        let (ms, sid, study_ens) = match (req.study_id, req.measurements) {
            (Some(_), Some(_)) => {
                return Err(ApiError::invalid(
                    "measurements",
                    "give either study_id or measurements, not both",
                ))
            }
            (Some(sid), None) => {
                let study = load_study(st.store(), sid).map_err(|_| {
                    ApiError::invalid("study_id", format!("no study with id {sid}"))
                })?;
                let e = study.ensemble();
                (study.measurements, Some(sid), e)
            }
            (None, Some(ms)) => (ms, None, EnsembleOptions::default()),
            (None, None) => {
                return Err(ApiError::invalid(
                    "measurements",
                    "missing: give study_id or measurements",
                ))
            }
        };
        let ens = EnsembleOptions {
            seeds: req.seeds.unwrap_or(study_ens.seeds),
            first_seed: req.first_seed.unwrap_or(study_ens.first_seed),
        };
        queue_comparison(st, req.model_id, &ms, sid, &ens)
    })
    .await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(AnalysisQueued {
            id,
            kind: JobKind::Comparison,
            status: JobStatus::Queued,
        }),
    ))
}

/// `POST /api/diagnoses`.
pub async fn post_diagnosis(
    State(state): State<AppState>,
    Typed(req): Typed<DiagnosisRequest>,
) -> Result<(StatusCode, Json<AnalysisQueued>), ApiError> {
    let id = blocking(&state, move |st| {
        let (sid, model_id) = (req.study_id, req.model_id);
        let mut study = load_study(st.store(), sid)
            .map_err(|_| ApiError::invalid("study_id", format!("no study with id {sid}")))?;
        // the study's ensemble unless the request names its own
        let ens = study.ensemble();
        let model: ModelDoc = load(st.store(), MODEL, model_id)
            .map_err(|_| ApiError::invalid("model_id", format!("no model with id {model_id}")))?;
        let options = DiagnoseOptions {
            candidates: req.candidates,
            bounds: req.bounds,
            grid_points: req.grid_points,
            refine_iterations: req.refine_iterations,
            refine_top: req.refine_top,
            inputs: req.inputs,
            seeds: Some(req.seeds.unwrap_or(ens.seeds)),
            first_seed: Some(req.first_seed.unwrap_or(ens.first_seed)),
            screen_seeds: req.screen_seeds,
            step_budget_factor: req.step_budget_factor,
            false_alarm: req.false_alarm,
            discriminate: req.discriminate,
            discriminate_step_budget_factor: req.discriminate_step_budget_factor,
            null_seeds: req.null_seeds,
        };
        options
            .validate(&model.effects)
            .map_err(|(field, message)| ApiError::invalid(field, message))?;
        let repeats = diagnosis_repeats(&options, &model);
        admit(st, &model, &study.measurements, repeats, "this diagnosis")?;
        let payload = DiagnosisPayload {
            study_id: sid,
            model_id,
            options,
        };
        let payload =
            serde_json::to_value(payload).map_err(|e| ApiError::internal(e.to_string()))?;
        let id = st.enqueue(JobKind::Diagnosis, &payload)?;
        study.diagnoses.push(id);
        update_study(st.store(), sid, &study)?;
        Ok(id)
    })
    .await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(AnalysisQueued {
            id,
            kind: JobKind::Diagnosis,
            status: JobStatus::Queued,
        }),
    ))
}

/// A comparison or diagnosis job as API JSON (404 if `id` is not a job of that kind).
fn job_view(store: &Store, id: i64, kind: JobKind) -> Result<AnalysisJob, ApiError> {
    let j = store
        .job(id, true)?
        .filter(|j| j.kind == kind)
        .ok_or_else(|| ApiError::not_found(kind.as_str(), id))?;
    let payload: Value = serde_json::from_str(&j.payload).unwrap_or(Value::Null);
    let result: Value = j
        .result
        .as_deref()
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or(Value::Null);
    Ok(AnalysisJob {
        created_at: j.created_at,
        error: j.error,
        finished_at: j.finished_at,
        id: j.id,
        kind: j.kind,
        progress: j.progress,
        request: payload,
        result,
        started_at: j.started_at,
        status: j.status,
    })
}

/// `GET /api/comparisons/{id}`.
pub async fn get_comparison(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<AnalysisJob>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| {
            job_view(st.store(), id, JobKind::Comparison)
        })
        .await?,
    ))
}

/// `GET /api/diagnoses/{id}`.
pub async fn get_diagnosis(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<AnalysisJob>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| {
            job_view(st.store(), id, JobKind::Diagnosis)
        })
        .await?,
    ))
}
