//! `POST /api/studies` {name, measurements, models?}, `POST /api/studies/{id}/versions`,
//! `GET /api/studies[/{id}]`: a study's versions, the overlay of model and measured curves, the
//! residuals and the diagnoses.

use super::super::answers::{
    OverlayVersion, RankedCandidate, Study, StudyCreated, StudyDiagnosis, StudyList,
    StudyMeasurement, StudyVersion, VersionAdded,
};
use super::super::error::ApiError;
use super::super::extract::{Id, Name, QueryParams, Typed};
use super::super::job_types::{JobKind, JobStatus};
use super::super::records::{load, put, ModelDoc, StudyDoc, MEASUREMENT, MODEL, STUDY};
use super::super::store::{JobRecord, Store};
use super::super::{blocking, AppState};
use super::analyses::queue_comparison;
use super::list_of;
use super::models::{self, ModelRequest};
use super::study_record::{check_ensemble, load_study};
use crate::analysis::compare::Comparison;
use crate::analysis::diagnose::{CandidateResult, Diagnosis};
use crate::analysis::measurement::Measurement;
use crate::input::EffectSpec;
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde::Deserialize;
use serde_json::Value;

/// Body of `POST /api/studies`.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StudyRequest {
    pub name: Name,
    pub measurements: Vec<i64>,
    #[serde(default)]
    pub models: Vec<i64>,
    /// Packing seeds per prediction of this study (default 3, 1..=16).
    #[serde(default)]
    pub seeds: Option<usize>,
    /// First packing seed of the model ensemble (default 1).
    #[serde(default)]
    pub first_seed: Option<u64>,
}

/// Body of `POST /api/studies/{id}/versions`: exactly one of `{model_id}`, `{name, effects,
/// parent?}` (a new model) or `{from_diagnosis, effect?}`.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VersionRequest {
    #[serde(default)]
    pub model_id: Option<i64>,
    #[serde(default)]
    pub from_diagnosis: Option<i64>,
    #[serde(default)]
    pub effect: Option<String>,
    #[serde(default)]
    pub name: Option<Name>,
    #[serde(default)]
    pub effects: Option<Vec<EffectSpec>>,
    #[serde(default)]
    pub parent: Option<i64>,
}

/// " mm" for a unit, nothing for a dimensionless "1".
fn unit_suffix(unit: &str) -> String {
    if unit == "1" || unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Every id in `ids` must be a document of `kind`; errors name `field[k]`.
fn check_ids(store: &Store, kind: &str, ids: &[i64], field: &str) -> Result<(), ApiError> {
    for (k, &m) in ids.iter().enumerate() {
        if store.document(kind, m)?.is_none() {
            return Err(ApiError::invalid(
                format!("{field}[{k}]"),
                format!("no {kind} with id {m}"),
            ));
        }
    }
    Ok(())
}

/// `POST /api/studies`: a comparison is queued per model.
pub async fn post(
    State(state): State<AppState>,
    Typed(req): Typed<StudyRequest>,
) -> Result<(StatusCode, Json<StudyCreated>), ApiError> {
    let out = blocking(&state, move |st| {
        let ms = req.measurements;
        if ms.is_empty() {
            return Err(ApiError::invalid(
                "measurements",
                "at least one measurement is needed",
            ));
        }
        check_ids(st.store(), MEASUREMENT, &ms, "measurements")?;
        check_ids(st.store(), MODEL, &req.models, "models")?;
        check_ensemble(req.seeds, req.first_seed)?;
        let name = req.name.0;
        let rec = StudyDoc {
            name: name.clone(),
            measurements: ms.clone(),
            versions: vec![],
            diagnoses: vec![],
            seeds: req.seeds,
            first_seed: req.first_seed,
        };
        let ens = rec.ensemble();
        let sid = put(st.store(), STUDY, &name, &rec)?;
        let comps = req
            .models
            .iter()
            .map(|&m| queue_comparison(st, m, &ms, Some(sid), &ens))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(StudyCreated {
            comparisons: comps,
            first_seed: ens.first_seed,
            id: sid,
            measurements: ms,
            name,
            seeds: ens.seeds,
        })
    })
    .await?;
    Ok((StatusCode::CREATED, Json(out)))
}

/// The chosen candidate of a finished diagnosis: `effect` if named, else the top significant one.
fn pick<'a>(
    diag: &'a Diagnosis,
    did: i64,
    effect: Option<&str>,
) -> Result<&'a CandidateResult, ApiError> {
    match effect {
        Some(name) => diag
            .candidates
            .iter()
            .find(|c| c.effect == name)
            .ok_or_else(|| {
                ApiError::invalid(
                    "effect",
                    format!("`{name}` is not a candidate of diagnosis {did}"),
                )
            }),
        None => diag.candidates.iter().find(|c| c.significant).ok_or_else(|| {
            ApiError::conflict(format!(
                "diagnosis {did} found no significant effect ({}); name one with `effect` to add it anyway",
                diag.verdict
            ))
        }),
    }
}

/// A new model from a done diagnosis: its model plus the picked effect at the fitted values.
fn model_from_diagnosis(store: &Store, did: i64, effect: Option<&str>) -> Result<i64, ApiError> {
    let j: JobRecord = store
        .job(did, true)?
        .filter(|j| j.kind == JobKind::Diagnosis)
        .ok_or_else(|| {
            ApiError::invalid("from_diagnosis", format!("no diagnosis with id {did}"))
        })?;
    if j.status != JobStatus::Done {
        return Err(ApiError::conflict(format!(
            "diagnosis {did} is {}, not done",
            j.status
        )));
    }
    let diag: Diagnosis = serde_json::from_str(j.result.as_deref().unwrap_or("null"))
        .map_err(|e| ApiError::internal(format!("diagnosis {did}: {e}")))?;
    let payload: Value = serde_json::from_str(&j.payload).unwrap_or(Value::Null);
    let parent = payload["model_id"].as_i64();
    let pick = pick(&diag, did, effect)?;
    let mut effects = diag.model_effects.clone();
    effects.push(pick.enable.clone());
    let pname = match parent {
        Some(p) => load::<ModelDoc>(store, MODEL, p)
            .map(|m| m.name)
            .unwrap_or_default(),
        None => String::new(),
    };
    let fitted = pick
        .fitted
        .iter()
        .map(|f| format!("{} = {:.4}{}", f.name, f.value, unit_suffix(&f.unit)))
        .collect::<Vec<_>>()
        .join(", ");
    let name = format!("{pname} + {} ({fitted})", pick.effect)
        .trim_start_matches(" + ")
        .to_string();
    let doc = ModelDoc {
        name: name.clone(),
        effects,
        parent,
        origin: Some(format!("diagnosis {did}: {}", pick.effect)),
    };
    put(store, MODEL, &name, &doc)
}

/// The model a version request names or creates.
fn version_model(store: &Store, req: VersionRequest) -> Result<i64, ApiError> {
    let new_model = req.name.is_some() || req.effects.is_some() || req.parent.is_some();
    match (req.from_diagnosis, req.model_id, new_model) {
        (Some(did), None, false) => model_from_diagnosis(store, did, req.effect.as_deref()),
        (None, Some(mid), false) if req.effect.is_none() => {
            load::<ModelDoc>(store, MODEL, mid)
                .map_err(|_| ApiError::invalid("model_id", format!("no model with id {mid}")))?;
            Ok(mid)
        }
        (None, None, true) if req.effect.is_none() => {
            let name = req
                .name
                .ok_or_else(|| ApiError::invalid("name", "missing: a new model needs a name"))?;
            let m = ModelRequest {
                name,
                effects: req.effects.unwrap_or_default(),
                parent: req.parent,
            };
            Ok(models::create(store, m)?.0)
        }
        _ => Err(ApiError::invalid(
            "",
            "body must be exactly one of {model_id}, {name, effects, parent?} or {from_diagnosis, effect?}",
        )),
    }
}

/// `POST /api/studies/{id}/versions`: add a model version and compare it. Body: {model_id}, or a
/// new model {name, effects, parent?}, or {from_diagnosis: id} (the diagnosis's model plus its
/// top significant effect at the fitted values; `effect` picks another ranked candidate).
pub async fn post_version(
    State(state): State<AppState>,
    Id(sid): Id,
    Typed(req): Typed<VersionRequest>,
) -> Result<(StatusCode, Json<VersionAdded>), ApiError> {
    let out = blocking(&state, move |st| {
        let store = st.store();
        let study = load_study(store, sid)?;
        let model_id = version_model(store, req)?;
        let cid = queue_comparison(
            st,
            model_id,
            &study.measurements,
            Some(sid),
            &study.ensemble(),
        )?;
        let version = load_study(store, sid)?
            .versions
            .iter()
            .position(|v| v.model_id == model_id)
            .map(|k| k + 1);
        Ok(VersionAdded {
            comparison_id: cid,
            model_id,
            study_id: sid,
            version,
        })
    })
    .await?;
    Ok((StatusCode::ACCEPTED, Json(out)))
}

/// `GET /api/studies/{id}`: measurements, every version with its error (once its comparison is
/// done), the overlay (per measurement: measured points with uncertainty, and per version the
/// model on those points, its whole curve and the residuals), and the diagnoses.
pub async fn get(State(state): State<AppState>, Id(sid): Id) -> Result<Json<Study>, ApiError> {
    Ok(Json(
        blocking(&state, move |st| study_json(st.store(), sid)).await?,
    ))
}

/// One version's summary row of a study.
fn version_json(
    k: usize,
    model_id: i64,
    cid: i64,
    model: Option<&ModelDoc>,
    job: Option<&JobRecord>,
    cmp: Option<&Comparison>,
) -> StudyVersion {
    StudyVersion {
        chi2: cmp.map(|c| c.chi2),
        comparison_id: cid,
        effects: model.map(|m| m.effects.clone()),
        error: cmp.map(|c| c.normalised_error),
        job_error: job.and_then(|j| j.error.clone()),
        model_id,
        model_name: model.map(|m| m.name.clone()),
        noise_level: cmp.map(|c| c.noise_level),
        parent: model.and_then(|m| m.parent),
        progress: job.map(|j| j.progress),
        reduced_chi2: cmp.map(|c| c.reduced_chi2),
        status: job.map(|j| j.status),
        verdict: cmp.map(|c| c.verdict.clone()),
        version: k + 1,
        where_it_fails: cmp.map(|c| c.where_it_fails.clone()),
    }
}

/// Add version `k`'s model values to each measurement's overlay entry.
fn overlay(measurements: &mut [StudyMeasurement], k: usize, c: &Comparison) {
    for mc in &c.measurements {
        if let Some(slot) = measurements.get_mut(mc.index) {
            slot.versions.push(OverlayVersion {
                model: mc.model.clone(),
                model_curve_x: mc.model_curve_x.clone(),
                model_curve_y: mc.model_curve_y.clone(),
                normalised_error: mc.normalised_error,
                reduced_chi2: mc.reduced_chi2,
                regimes: mc.regimes.clone(),
                residual: mc.residual.clone(),
                summary: mc.summary.clone(),
                version: k + 1,
            });
        }
    }
}

/// One diagnosis of a study with its ranking.
fn diagnosis_json(d: i64, j: &JobRecord) -> StudyDiagnosis {
    let r: Option<Diagnosis> = j
        .result
        .as_deref()
        .and_then(|t| serde_json::from_str(t).ok());
    let ranking = r.as_ref().map(|x| {
        x.candidates
            .iter()
            .map(|c| RankedCandidate {
                delta_bic: c.delta_bic,
                effect: c.effect.clone(),
                error_left: c.error_left,
                fitted: c.fitted.clone(),
                rank: c.rank,
                share_of_misfit: c.share_of_misfit,
                significant: c.significant,
            })
            .collect()
    });
    StudyDiagnosis {
        best: r.as_ref().and_then(|x| x.best.clone()),
        error: j.error.clone(),
        id: d,
        progress: j.progress,
        ranking,
        status: j.status,
        verdict: r.as_ref().map(|x| x.verdict.clone()),
    }
}

fn study_json(store: &Store, sid: i64) -> Result<Study, ApiError> {
    let s = load_study(store, sid)?;
    let ens = s.ensemble();
    let mut measurements = vec![];
    for &mid in &s.measurements {
        let m: Measurement = load(store, MEASUREMENT, mid)?;
        measurements.push(StudyMeasurement {
            conditions: m.conditions,
            id: mid,
            measured: m.y,
            name: m.name,
            sd: m.sd,
            uncertainty_source: m.uncertainty_source,
            versions: vec![],
            x: m.x,
            x_name: m.x_name,
            y_name: m.y_name,
        });
    }
    let mut versions = vec![];
    for (k, v) in s.versions.iter().enumerate() {
        let model: Option<ModelDoc> = load(store, MODEL, v.model_id).ok();
        let job = store.job(v.comparison_id, true)?;
        let cmp: Option<Comparison> = job
            .as_ref()
            .and_then(|j| j.result.as_deref())
            .and_then(|t| serde_json::from_str(t).ok());
        versions.push(version_json(
            k,
            v.model_id,
            v.comparison_id,
            model.as_ref(),
            job.as_ref(),
            cmp.as_ref(),
        ));
        if let Some(c) = &cmp {
            overlay(&mut measurements, k, c);
        }
    }
    let mut diagnoses = vec![];
    for &d in &s.diagnoses {
        if let Some(j) = store.job(d, true)? {
            diagnoses.push(diagnosis_json(d, &j));
        }
    }
    Ok(Study {
        diagnoses,
        first_seed: ens.first_seed,
        id: sid,
        measurements,
        name: s.name,
        seeds: ens.seeds,
        versions,
    })
}

/// `GET /api/studies?limit=&offset=`.
pub async fn list(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<StudyList>, ApiError> {
    let studies = blocking(&state, move |st| list_of(st.store(), STUDY, &q)).await?;
    Ok(Json(StudyList { studies }))
}
