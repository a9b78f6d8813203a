//! The JSON answer bodies of the routes, as types: each handler builds one of these and
//! serialises it, and `GET /api/openapi.json` takes their schemas from the same types
//! (`utoipa::ToSchema`, [`super::openapi`]), so the document cannot drift from what is sent.
//!
//! The keys and values are those of the `json!` objects the handlers built before; fields are
//! declared in name order, so most answers are even the same bytes (serde_json's maps are
//! sorted); a `flatten`ed struct (a job with its result, a measurement with its id) writes its
//! own fields in declaration order. Stored JSON that is passed through unchanged (a job's spec and result, a sweep
//! case's metrics) stays a `serde_json::Value`, with the schema of what is stored there.
//! Nullable numbers: serde_json writes a non-finite f64 as `null`, so the fields that can be
//! NaN (the diagnosis's statistics) say `nullable`.

use super::job_types::{JobKind, JobStatus};
use super::sweep::stats::{Group, ModulusCurve, ModulusRatio};
use crate::analysis::compare::WhereItFails;
use crate::analysis::diagnose::FittedParam;
use crate::analysis::measurement::{MeasuredKind, Measurement, UncertaintySource};
use crate::input::EffectSpec;
use serde::Serialize;
use serde_json::{Map, Value};
use utoipa::ToSchema;

/// The error body of every 4xx and 5xx answer.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[schema(as = Error)]
#[serde(deny_unknown_fields)]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

/// What went wrong.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorDetail {
    /// Stable snake_case code: bad_request, malformed_json, bad_query, bad_body, bad_path,
    /// unauthorized, forbidden_origin, not_found, method_not_allowed, request_timeout, conflict,
    /// payload_too_large, unsupported_media_type, misdirected_request, invalid_spec,
    /// invalid_measurement, invalid_csv, over_limit, internal, storage_full.
    pub code: String,
    /// JSON path of the offending field or the query parameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    pub message: String,
}

// ---- jobs ----

/// `POST /api/jobs`: the job queued (or answered from the cache: `done`, `cached`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobSubmitted {
    pub cached: bool,
    pub id: i64,
    pub status: JobStatus,
}

/// A job without its result (the listing's entries).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobSummary {
    pub attempts: i64,
    pub cached: bool,
    pub created_at: String,
    /// Grip displacement of the last progress report, mm.
    pub displacement_mm: Option<f64>,
    pub error: Option<String>,
    pub finished_at: Option<String>,
    /// Force of the last progress report, N.
    pub force_n: Option<f64>,
    pub id: i64,
    pub kind: JobKind,
    /// 0..1.
    pub progress: f64,
    /// The payload as submitted (a simulation's spec, an analysis job's request).
    #[schema(value_type = Object)]
    pub spec: Value,
    pub started_at: Option<String>,
    pub status: JobStatus,
    pub sweep_id: Option<i64>,
}

/// `GET /api/jobs/{id}`: the job and, when done, its result.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Job {
    #[serde(flatten)]
    pub job: JobSummary,
    /// When done: a simulation's RunResult, a comparison's or a diagnosis's output; else null.
    #[schema(schema_with = super::openapi::job_result_schema)]
    pub result: Value,
}

/// `GET /api/jobs`: a page of jobs, newest first.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobList {
    pub jobs: Vec<JobSummary>,
    pub limit: i64,
    pub offset: i64,
    /// Jobs matching the filter, all pages.
    pub total: i64,
}

/// `POST /api/jobs/{id}/cancel`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobCancelled {
    pub id: i64,
    /// Always `cancelled`.
    pub status: JobStatus,
}

// ---- sweeps ----

/// `POST /api/sweeps`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepSubmitted {
    /// Cases answered from the cache.
    pub cached: usize,
    pub cases: usize,
    /// `local` or `slurm`.
    pub executor: String,
    pub id: i64,
    /// The cases' job ids, in case order.
    pub jobs: Vec<i64>,
}

/// `POST /api/sweeps/{id}/resubmit`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepResubmitted {
    /// Cases answered from the cache.
    pub cached: usize,
    pub executor: String,
    pub id: i64,
    /// The jobs queued again.
    pub resubmitted: Vec<i64>,
}

/// `POST /api/sweeps/{id}/cancel`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepCancelled {
    pub cancelled: Vec<i64>,
    /// scancel failures.
    pub errors: Vec<String>,
    pub id: i64,
    /// Slurm job ids of the arrays cancelled.
    pub slurm_arrays_cancelled: Vec<String>,
}

/// Jobs of a sweep by status.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StatusCounts {
    pub cancelled: i64,
    pub done: i64,
    pub failed: i64,
    pub queued: i64,
    pub running: i64,
}

/// A sweep's header (the listing's entries).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepSummary {
    pub cases: i64,
    pub counts: StatusCounts,
    pub created_at: String,
    pub id: i64,
    pub name: Option<String>,
}

/// `GET /api/sweeps`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepList {
    pub limit: i64,
    pub offset: i64,
    pub sweeps: Vec<SweepSummary>,
}

/// One case of a sweep.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepCase {
    pub adhesion: String,
    pub cracks: String,
    pub error: Option<String>,
    /// The label without the seed (the ensemble group).
    pub group: String,
    pub job_id: i64,
    /// The varied fields and values, e.g. `speed_mm_s 100, temperature_c 40`.
    pub label: String,
    /// The finished case's metrics, else null.
    #[schema(value_type = Option<crate::engine::result::Metrics>)]
    pub metrics: Value,
    pub n50: f64,
    /// The varied fields and this case's values.
    pub params: Map<String, Value>,
    pub progress: f64,
    pub seed: i64,
    pub status: JobStatus,
    pub test: String,
}

/// A Slurm array of a sweep.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SlurmArray {
    pub dir: String,
    pub job_id: String,
    pub state: String,
}

/// `GET /api/sweeps/{id}`: counts, progress, cases with metrics, ensemble groups, initial
/// modulus against N50 (the paper's Fig. 7) and the offset/aligned ratio. The header of
/// [`SweepSummary`] but with `cases` the list of cases, not their number.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Sweep {
    pub cases: Vec<SweepCase>,
    pub counts: StatusCounts,
    pub created_at: String,
    pub executor: String,
    /// Ensemble groups: cases that differ only in seed.
    pub groups: Vec<Group>,
    pub id: i64,
    /// Initial modulus against N50 per series; MTCT cases only, N50 ascending.
    pub modulus_curves: Vec<ModulusCurve>,
    /// Offset/aligned initial-modulus ratio per adhesion series and N50.
    pub modulus_ratios: Vec<ModulusRatio>,
    pub name: Option<String>,
    /// Mean progress of the cases, 0..1.
    pub progress: f64,
    /// Slurm sweeps only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slurm_arrays: Option<Vec<SlurmArray>>,
}

/// One finished case's stress-strain curve.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CaseCurve {
    pub adhesion: String,
    pub cracks: String,
    /// Where the curve ends and why (null in results stored before the field).
    pub curve_end: Option<crate::engine::result::CurveEnd>,
    #[schema(value_type = Vec<f64>)]
    pub displacement_mm: Value,
    #[schema(value_type = Vec<f64>)]
    pub force_n: Value,
    pub group: Option<String>,
    pub job_id: i64,
    pub label: Option<String>,
    pub n50: f64,
    #[schema(value_type = Vec<f64>)]
    pub strain: Value,
    #[schema(value_type = Vec<f64>)]
    pub stress_mpa: Value,
}

/// `GET /api/sweeps/{id}/curves` (the paper's Fig. 6 as data).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Curves {
    pub curves: Vec<CaseCurve>,
}

// ---- the validation loop ----

/// A stored document in a listing.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DocumentSummary {
    pub created_at: String,
    pub id: i64,
    pub name: Option<String>,
    pub updated_at: String,
}

/// `GET /api/measurements`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MeasurementList {
    pub measurements: Vec<DocumentSummary>,
}

/// `GET /api/models`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ModelList {
    pub models: Vec<DocumentSummary>,
}

/// `GET /api/studies`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StudyList {
    pub studies: Vec<DocumentSummary>,
}

/// `POST /api/measurements`: what was stored.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MeasurementSummary {
    pub conditions: Map<String, Value>,
    pub id: i64,
    pub kind: MeasuredKind,
    pub name: String,
    pub points: usize,
    pub uncertainty_source: UncertaintySource,
    pub x_name: String,
    pub y_name: String,
}

/// `GET /api/measurements/{id}`.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[schema(as = MeasurementRecord)]
pub struct MeasurementView {
    pub id: i64,
    #[serde(flatten)]
    pub measurement: Measurement,
}

/// A model (`POST /api/models`, `GET /api/models/{id}`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Model {
    pub effects: Vec<EffectSpec>,
    pub id: i64,
    pub name: String,
    /// How it was made, e.g. `from diagnosis 7: edge_debond`.
    pub origin: Option<String>,
    /// The model this one is a version of.
    pub parent: Option<i64>,
}

/// `POST /api/studies`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StudyCreated {
    /// Ids of the comparison jobs queued, one per model.
    pub comparisons: Vec<i64>,
    pub first_seed: u64,
    pub id: i64,
    pub measurements: Vec<i64>,
    pub name: String,
    /// Packing seeds per prediction (the study's ensemble size).
    pub seeds: usize,
}

/// `POST /api/studies/{id}/versions`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct VersionAdded {
    pub comparison_id: i64,
    pub model_id: i64,
    pub study_id: i64,
    /// The version's number in the study (1-based).
    pub version: Option<usize>,
}

/// `POST /api/comparisons`, `POST /api/diagnoses`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AnalysisQueued {
    pub id: i64,
    pub kind: JobKind,
    /// Always `queued`.
    pub status: JobStatus,
}

/// `GET /api/comparisons/{id}`, `GET /api/diagnoses/{id}`: an analysis job.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AnalysisJob {
    pub created_at: String,
    pub error: Option<String>,
    pub finished_at: Option<String>,
    pub id: i64,
    pub kind: JobKind,
    pub progress: f64,
    /// The job's stored request.
    #[schema(value_type = Object)]
    pub request: Value,
    /// When done: the comparison or the diagnosis; else null.
    #[schema(schema_with = super::openapi::analysis_result_schema)]
    pub result: Value,
    pub started_at: Option<String>,
    pub status: JobStatus,
}

/// One version's model on one measurement of a study (the overlay).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct OverlayVersion {
    /// The model on the measured x.
    pub model: Vec<f64>,
    pub model_curve_x: Vec<f64>,
    pub model_curve_y: Vec<f64>,
    pub normalised_error: f64,
    pub reduced_chi2: f64,
    pub regimes: Vec<crate::analysis::compare::RegimeStats>,
    /// Model minus measured, on the measured x.
    pub residual: Vec<f64>,
    pub summary: String,
    pub version: usize,
}

/// One measurement of a study with each version's model on it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StudyMeasurement {
    pub conditions: Map<String, Value>,
    pub id: i64,
    pub measured: Vec<f64>,
    pub name: String,
    pub sd: Vec<f64>,
    pub uncertainty_source: UncertaintySource,
    pub versions: Vec<OverlayVersion>,
    pub x: Vec<f64>,
    pub x_name: String,
    pub y_name: String,
}

/// One model version of a study with its comparison's scores once done.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StudyVersion {
    pub chi2: Option<f64>,
    pub comparison_id: i64,
    pub effects: Option<Vec<EffectSpec>>,
    /// Normalised error once the comparison is done.
    pub error: Option<f64>,
    /// The comparison job's error, if it failed.
    pub job_error: Option<String>,
    pub model_id: i64,
    pub model_name: Option<String>,
    pub noise_level: Option<f64>,
    pub parent: Option<i64>,
    pub progress: Option<f64>,
    pub reduced_chi2: Option<f64>,
    pub status: Option<JobStatus>,
    pub verdict: Option<String>,
    pub version: usize,
    pub where_it_fails: Option<WhereItFails>,
}

/// One candidate of a study's diagnosis, as ranked.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct RankedCandidate {
    #[schema(nullable)]
    pub delta_bic: f64,
    pub effect: String,
    #[schema(nullable)]
    pub error_left: f64,
    pub fitted: Vec<FittedParam>,
    pub rank: usize,
    #[schema(nullable)]
    pub share_of_misfit: f64,
    pub significant: bool,
}

/// A diagnosis of a study.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StudyDiagnosis {
    pub best: Option<String>,
    pub error: Option<String>,
    pub id: i64,
    pub progress: f64,
    pub ranking: Option<Vec<RankedCandidate>>,
    pub status: JobStatus,
    pub verdict: Option<String>,
}

/// `GET /api/studies/{id}`: every model version with its error, the overlay of model and
/// measured curves with residuals, and the diagnoses.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Study {
    pub diagnoses: Vec<StudyDiagnosis>,
    pub first_seed: u64,
    pub id: i64,
    pub measurements: Vec<StudyMeasurement>,
    pub name: String,
    /// The study's ensemble size.
    pub seeds: usize,
    pub versions: Vec<StudyVersion>,
}
