//! Job routes: submit one spec, read a job (with its result when done), list with filters and
//! pagination, cancel. JSON shapes are those of notes/api-contract.md.

use super::admission;
use super::answers::{Job, JobCancelled, JobList, JobSubmitted, JobSummary};
use super::error::ApiError;
use super::export::Table;
use super::extract::{Id, JsonBody, QueryParams};
use super::job_types::{JobKind, JobStatus};
use super::negotiate::wants_csv;
use super::store::{CancelOutcome, JobFilter, JobRecord, NewSimulation, STATUSES};
use super::{blocking, AppState};
use crate::input::parse_spec;
use axum::extract::State;
use axum::http::StatusCode;
use axum::http::{header, HeaderMap};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};

/// Default and largest page size of `GET /api/jobs`.
const DEFAULT_LIMIT: i64 = 50;
const MAX_LIMIT: i64 = 1000;

/// A stored JSON text of job `id` read back (500 if unreadable).
fn parse_stored(id: i64, text: &str, what: &str) -> Result<Value, ApiError> {
    serde_json::from_str::<Value>(text)
        .map_err(|e| ApiError::internal(format!("job {id}: stored {what} is unreadable: {e}")))
}

/// API answer of a job without its result (the listing's entries).
pub fn job_summary(j: &JobRecord) -> Result<JobSummary, ApiError> {
    Ok(JobSummary {
        attempts: j.attempts,
        cached: j.cached,
        created_at: j.created_at.clone(),
        displacement_mm: j.displacement_mm,
        error: j.error.clone(),
        finished_at: j.finished_at.clone(),
        force_n: j.force_n,
        id: j.id,
        kind: j.kind,
        progress: j.progress,
        spec: parse_stored(j.id, &j.payload, "spec")?,
        started_at: j.started_at.clone(),
        status: j.status,
        sweep_id: j.sweep_id,
    })
}

/// API answer of a job with its result (null until done).
pub fn job_answer(j: &JobRecord) -> Result<Job, ApiError> {
    Ok(Job {
        job: job_summary(j)?,
        result: match &j.result {
            Some(t) => parse_stored(j.id, t, "result")?,
            None => Value::Null,
        },
    })
}

/// `POST /api/jobs`: validate one spec and queue it (or answer from the cache).
pub async fn submit(
    State(state): State<AppState>,
    JsonBody(spec): JsonBody,
) -> Result<(StatusCode, Json<JobSubmitted>), ApiError> {
    let plan = parse_spec(&spec)?;
    admission::check_plan(&plan, &state.options().limits)?;
    let sub = blocking(&state, move |st| {
        Ok(st.store().submit_simulation(&NewSimulation {
            spec: &spec,
            plan: &plan,
        })?)
    })
    .await?;
    if !sub.cached {
        state.wake_workers();
    }
    Ok((
        StatusCode::ACCEPTED,
        Json(JobSubmitted {
            cached: sub.cached,
            id: sub.id,
            status: sub.status,
        }),
    ))
}

/// `GET /api/jobs/{id}`.
pub async fn get(State(state): State<AppState>, Id(id): Id) -> Result<Json<Job>, ApiError> {
    let job = blocking(&state, move |st| Ok(st.store().job(id, true)?))
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    Ok(Json(job_answer(&job)?))
}

/// Columns of the job list as CSV: the listing's scalars, units in the names (grip displacement
/// and force of the last progress report, mm and N; progress 0..1), times in UTC (ISO 8601),
/// the submitted spec as JSON text.
pub const LIST_CSV_COLUMNS: [&str; 15] = [
    "id",
    "kind",
    "status",
    "test",
    "sweep_id",
    "progress",
    "displacement_mm",
    "force_n",
    "cached",
    "attempts",
    "error",
    "created_at",
    "started_at",
    "finished_at",
    "spec",
];

/// The job list as CSV, one row per job ([`LIST_CSV_COLUMNS`]).
fn list_csv(jobs: &[JobRecord]) -> Response {
    let rows = jobs
        .iter()
        .map(|j| {
            vec![
                json!(j.id),
                json!(j.kind),
                json!(j.status),
                json!(j.test),
                json!(j.sweep_id),
                json!(j.progress),
                json!(j.displacement_mm),
                json!(j.force_n),
                json!(j.cached),
                json!(j.attempts),
                json!(j.error),
                json!(j.created_at),
                json!(j.started_at),
                json!(j.finished_at),
                // the stored text as submitted (unparsed: a list row stays cheap)
                json!(j.payload),
            ]
        })
        .collect();
    let table = Table {
        columns: LIST_CSV_COLUMNS.iter().map(|c| c.to_string()).collect(),
        rows,
    };
    (
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8"),
            (
                header::CONTENT_DISPOSITION,
                "attachment; filename=\"jobs.csv\"",
            ),
        ],
        table.to_csv(),
    )
        .into_response()
}

/// `GET /api/jobs?status=&kind=&test=&sweep_id=&limit=&offset=&format=` (newest first): JSON, or
/// CSV with `?format=csv` or `Accept: text/csv` ([`LIST_CSV_COLUMNS`]).
pub async fn list(
    State(state): State<AppState>,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    q.only(&[
        "status", "kind", "test", "sweep_id", "limit", "offset", "format",
    ])?;
    let csv = wants_csv(&q, &headers)?;
    let filter = JobFilter {
        status: q
            .one_of("status", &STATUSES)?
            .and_then(|s| JobStatus::parse(&s)),
        kind: q
            .one_of("kind", &JobKind::ALL.map(JobKind::as_str))?
            .and_then(|s| JobKind::parse(&s)),
        test: q.one_of("test", &["ut", "tct", "mtct"])?,
        sweep_id: q.int("sweep_id", 0, i64::MAX)?,
        limit: q.int("limit", 1, MAX_LIMIT)?.unwrap_or(DEFAULT_LIMIT),
        offset: q.int("offset", 0, i64::MAX)?.unwrap_or(0),
    };
    let (limit, offset) = (filter.limit, filter.offset);
    let (jobs, total) = blocking(&state, move |st| Ok(st.store().list_jobs(&filter)?)).await?;
    if csv {
        return Ok(list_csv(&jobs));
    }
    let jobs = jobs
        .iter()
        .map(job_summary)
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Json(JobList {
        jobs,
        limit,
        offset,
        total,
    })
    .into_response())
}

/// `POST /api/jobs/{id}/cancel`: 409 if the job already finished.
pub async fn cancel(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<JobCancelled>, ApiError> {
    match blocking(&state, move |st| Ok(st.store().cancel(id)?)).await? {
        CancelOutcome::Cancelled => {
            state.signal_cancel(id);
            Ok(Json(JobCancelled {
                id,
                status: JobStatus::Cancelled,
            }))
        }
        CancelOutcome::NotFound => Err(ApiError::not_found("job", id)),
        CancelOutcome::AlreadyFinished(s) => Err(ApiError::conflict(format!(
            "job {id} is already {s}; only queued or running jobs can be cancelled"
        ))),
    }
}
