//! Sweeps: a base spec plus a parameter table (a grid over any spec fields, or rows), optionally
//! a seed ensemble, expanded into one simulation per case ([`table`]), run by an executor
//! ([`executor`]: local worker threads or a Slurm job array), and aggregated back into the
//! paper's figures as data ([`stats`]): per-case curves and metrics (Fig. 6), per ensemble group
//! the mean and spread of every metric, and initial modulus against N50 with error bars (Fig. 7).
//! Used by the sweep routes and by `fraglam sweep` (no server).

pub mod executor;
mod interrupt;
pub mod stats;
pub mod table;

use super::admission;
use super::answers::{
    CaseCurve, Curves, SlurmArray, StatusCounts, Sweep, SweepCancelled, SweepCase, SweepList,
    SweepResubmitted, SweepSubmitted, SweepSummary,
};
use super::error::ApiError;
use super::extract::{Id, JsonBody, Name, QueryParams};
use super::store::{
    cache_key, slurm_worker, CaseInfo, CaseRecord, Finish, NewSimulation, NewSweepCase, SweepRecord,
};
use super::{blocking, enum_name, AppState};
use crate::engine::RunResult;
use crate::input::{parse_spec, SpecError};
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use executor::slurm::SlurmConfig;
use executor::{Control, Event, Executor, Hooks, Task};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;
pub use table::{expand, Case, Expanded, MAX_CASES};

/// A sweep request read in full: the cases and how to run them.
#[derive(Debug, Clone)]
pub struct Request {
    pub sweep: Expanded,
    /// `local` unless the request says `"executor": "slurm"`.
    pub slurm: Option<SlurmConfig>,
}

/// Validate a whole sweep request: the cases ([`table::expand`]) and `executor`/`slurm`.
pub fn parse_request(body: &Value) -> Result<Request, SpecError> {
    let sweep = expand(body)?;
    let slurm = match body.get("executor") {
        None | Some(Value::Null) => None,
        Some(v) if v == "local" => None,
        Some(v) if v == "slurm" => Some(SlurmConfig::default()),
        Some(v) => {
            return Err(SpecError::new(
                "executor",
                format!("must be \"local\" or \"slurm\", got {v}"),
            ))
        }
    };
    let slurm = match (slurm, body.get("slurm")) {
        (s, None | Some(Value::Null)) => s,
        (Some(mut c), Some(v)) => {
            c.apply_json(v)?;
            Some(c)
        }
        (None, Some(_)) => {
            return Err(SpecError::new(
                "slurm",
                "Slurm settings need \"executor\": \"slurm\"",
            ))
        }
    };
    Ok(Request { sweep, slurm })
}

/// The case's name in a work folder (`case-007`).
fn task_name(index: usize) -> String {
    format!("case-{index:03}")
}

/// Counts in [`STATUSES`] order.
fn status_counts(c: &[i64; 5]) -> StatusCounts {
    let [queued, running, done, failed, cancelled] = *c;
    StatusCounts {
        cancelled,
        done,
        failed,
        queued,
        running,
    }
}

fn sweep_header(s: &SweepRecord) -> SweepSummary {
    SweepSummary {
        cases: s.counts.iter().sum::<i64>(),
        counts: status_counts(&s.counts),
        created_at: s.created_at.clone(),
        id: s.id,
        name: s.name.clone(),
    }
}

/// `POST /api/sweeps`: validate every case, store the sweep and its jobs in one transaction,
/// then wake the workers (local) or submit the uncached cases as one Slurm array.
pub async fn submit(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<(StatusCode, Json<SweepSubmitted>), ApiError> {
    let req = parse_request(&body)?;
    if let Some(name) = &req.sweep.name {
        Name::check(name).map_err(|m| ApiError::invalid("name", format!("name {m}")))?;
    }
    let limits = &state.options().limits;
    let executor = if req.slurm.is_some() {
        // the cluster, not this machine, runs the cases: only each case's own size is bounded
        for c in &req.sweep.cases {
            admission::check_plan(&c.plan, limits)?;
        }
        "slurm"
    } else {
        admission::check_study(
            "this sweep",
            req.sweep.cases.iter().map(|c| &c.plan),
            1,
            limits,
        )?;
        "local"
    };
    let sweep = req.sweep.clone();
    let (id, jobs, held) = blocking(&state, move |st| {
        let params: Vec<Value> = sweep
            .cases
            .iter()
            .map(|c| Value::Object(c.params.clone()))
            .collect();
        let cases: Vec<NewSweepCase> = sweep
            .cases
            .iter()
            .zip(&params)
            .map(|(c, p)| NewSweepCase {
                sim: NewSimulation {
                    spec: &c.spec,
                    plan: &c.plan,
                },
                label: &c.label,
                group: &c.group,
                params: p,
                seed: c.plan.seed,
            })
            .collect();
        Ok(st
            .store()
            .submit_sweep_cases(sweep.name.as_deref(), &body, executor, &cases)?)
    })
    .await?;
    match req.slurm {
        Some(cfg) if !held.is_empty() => start_slurm_watch(&state, id, cfg),
        Some(_) => {}
        None => state.wake_workers(),
    }
    let cached = jobs.iter().filter(|j| j.cached).count();
    let ids: Vec<i64> = jobs.iter().map(|j| j.id).collect();
    Ok((
        StatusCode::ACCEPTED,
        Json(SweepSubmitted {
            cached,
            cases: ids.len(),
            executor: executor.into(),
            id,
            jobs: ids,
        }),
    ))
}

/// `POST /api/sweeps/{id}/resubmit`: run the failed and cancelled cases again (only those;
/// cases whose result is meanwhile cached are done at once), with the sweep's executor.
/// Answers a [`SweepResubmitted`], handed back as a JSON value (tests/slurm.rs reads the
/// handler's answer as one).
pub async fn resubmit(State(state): State<AppState>, Id(id): Id) -> Result<Json<Value>, ApiError> {
    if watchers()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .contains_key(&watcher_key(&state, id))
    {
        return Err(ApiError::conflict(format!(
            "sweep {id} still has a Slurm array running; cancel it or wait"
        )));
    }
    let (ids, cached, executor) = blocking(&state, move |st| {
        let executor = st.store().sweep_executor(id)?;
        let r = st.store().resubmit_sweep(id)?;
        Ok(r.map(|(ids, cached)| (ids, cached, executor.unwrap_or_default())))
    })
    .await?
    .ok_or_else(|| ApiError::not_found("sweep", id))?;
    if executor == "slurm" {
        // the held cases: the re-held ones, and any left held by a watcher of a process that
        // stopped (their results, if they arrived in the work folder meanwhile, are read from
        // there rather than run again)
        let body = stored_request(&state, id).await?;
        let cfg = parse_request(&body)?.slurm.unwrap_or_default();
        start_slurm_watch(&state, id, cfg);
    } else {
        state.wake_workers();
    }
    let answer = SweepResubmitted {
        cached,
        executor,
        id,
        resubmitted: ids,
    };
    serde_json::to_value(answer)
        .map(Json)
        .map_err(|e| ApiError::internal(e.to_string()))
}

/// The request a sweep was submitted with.
async fn stored_request(state: &AppState, id: i64) -> Result<Value, ApiError> {
    let text = blocking(state, move |st| Ok(st.store().sweep_request(id)?))
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", id))?;
    serde_json::from_str(&text)
        .map_err(|e| ApiError::internal(format!("sweep {id}: stored request unreadable: {e}")))
}

/// `GET /api/sweeps?limit=&offset=` (newest first).
pub async fn list(
    State(state): State<AppState>,
    q: QueryParams,
) -> Result<Json<SweepList>, ApiError> {
    q.only(&["limit", "offset"])?;
    let limit = q.int("limit", 1, 1000)?.unwrap_or(100);
    let offset = q.int("offset", 0, i64::MAX)?.unwrap_or(0);
    let rows = blocking(&state, move |st| {
        Ok(st.store().list_sweeps(limit, offset)?)
    })
    .await?;
    Ok(Json(SweepList {
        limit,
        offset,
        sweeps: rows.iter().map(sweep_header).collect(),
    }))
}

/// A case's coordinates: stored ones, or (sweeps stored before parameter tables) derived
/// from the paper's three axes.
fn case_info(
    c: &CaseRecord,
    info: Option<&CaseInfo>,
) -> (String, String, Map<String, Value>, i64, String) {
    match info {
        Some(i) => (
            i.label.clone(),
            i.group.clone(),
            serde_json::from_str(&i.params).unwrap_or_default(),
            i.seed,
            i.test.clone(),
        ),
        None => {
            let label = format!(
                "n50 {}, cracks {}, adhesion {}",
                json!(c.n50),
                c.cracks,
                c.adhesion
            );
            let params = json!({"n50": c.n50, "cracks": c.cracks, "adhesion": c.adhesion});
            (
                label.clone(),
                label,
                params.as_object().cloned().unwrap_or_default(),
                1,
                "mtct".into(),
            )
        }
    }
}

/// `GET /api/sweeps/{id}`: counts, progress, cases with metrics, ensemble groups, modulus curves.
pub async fn get(State(state): State<AppState>, Id(id): Id) -> Result<Json<Sweep>, ApiError> {
    let (sweep, cases, infos, executor, arrays, references) = blocking(&state, move |st| {
        let Some((sweep, cases)) = st.store().sweep(id)? else {
            return Ok(None);
        };
        let infos = st.store().sweep_case_info(id)?;
        let executor = st.store().sweep_executor(id)?.unwrap_or_default();
        let arrays = st.store().slurm_arrays(id)?;
        let request = st.store().sweep_request(id)?;
        let by_job: HashMap<i64, &CaseInfo> = infos.iter().map(|i| (i.job_id, i)).collect();
        let references = case_references(request.as_deref(), &cases, &by_job);
        Ok(Some((sweep, cases, infos, executor, arrays, references)))
    })
    .await?
    .ok_or_else(|| ApiError::not_found("sweep", id))?;
    let mut metrics = Vec::with_capacity(cases.len());
    for c in &cases {
        metrics.push(match &c.metrics {
            Some(t) => serde_json::from_str::<Value>(t).map_err(|e| {
                ApiError::internal(format!("job {}: stored metrics unreadable: {e}", c.job_id))
            })?,
            None => Value::Null,
        });
    }
    let by_job: HashMap<i64, &CaseInfo> = infos.iter().map(|i| (i.job_id, i)).collect();
    let coords: Vec<_> = cases
        .iter()
        .map(|c| case_info(c, by_job.get(&c.job_id).copied()))
        .collect();
    let progress = cases
        .iter()
        .map(|c| {
            if c.status.is_terminal() {
                1.0
            } else {
                c.progress
            }
        })
        .sum::<f64>()
        / cases.len().max(1) as f64;
    let views: Vec<stats::CaseView> = cases
        .iter()
        .zip(&metrics)
        .zip(&coords)
        .zip(&references)
        .map(
            |(((c, m), (_, group, params, seed, test)), r)| stats::CaseView {
                group,
                params,
                metrics: (!m.is_null()).then_some(m),
                seed: *seed as u64,
                test,
                n50: c.n50,
                cracks: &c.cracks,
                adhesion: &c.adhesion,
                shear_lag: r.0,
                continuum: r.1,
            },
        )
        .collect();
    let groups = stats::groups(&views);
    let curves = stats::modulus_curves(&views);
    let ratios = stats::modulus_ratios(&views);
    let case_list: Vec<SweepCase> = cases
        .iter()
        .zip(&metrics)
        .zip(&coords)
        .map(|((c, m), (label, group, params, seed, test))| SweepCase {
            adhesion: c.adhesion.clone(),
            cracks: c.cracks.clone(),
            error: c.error.clone(),
            group: group.clone(),
            job_id: c.job_id,
            label: label.clone(),
            metrics: m.clone(),
            n50: c.n50,
            params: params.clone(),
            progress: c.progress,
            seed: *seed,
            status: c.status,
            test: test.clone(),
        })
        .collect();
    let slurm_arrays = (executor == "slurm").then(|| {
        arrays
            .iter()
            .map(|a| SlurmArray {
                dir: a.dir.clone(),
                job_id: a.slurm_job_id.clone(),
                state: a.state.clone(),
            })
            .collect()
    });
    Ok(Json(Sweep {
        cases: case_list,
        counts: status_counts(&sweep.counts),
        created_at: sweep.created_at,
        executor,
        id: sweep.id,
        name: sweep.name,
        groups,
        modulus_curves: curves,
        modulus_ratios: ratios,
        progress,
        slurm_arrays,
    }))
}

/// The shear-lag and continuum references of each case (`analysis::shear_lag::mtct_reference`,
/// `stats::continuum_reference`), from its plan: the stored request expanded again (cheap: no
/// packing) and the case's index in it. None for sweeps stored before case indices, unreadable
/// requests and non-MTCT cases. The continuum solve (about 0.1 s per distinct specimen, then
/// memoised) is why this runs on the blocking pool.
fn case_references(
    request: Option<&str>,
    cases: &[CaseRecord],
    by_job: &HashMap<i64, &CaseInfo>,
) -> Vec<(
    Option<crate::analysis::shear_lag::Reference>,
    Option<stats::Continuum>,
)> {
    let expanded = request
        .and_then(|t| serde_json::from_str::<Value>(t).ok())
        .and_then(|b| expand(&b).ok());
    cases
        .iter()
        .map(|c| {
            let i = usize::try_from(by_job.get(&c.job_id)?.index).ok()?;
            let plan = &expanded.as_ref()?.cases.get(i)?.plan;
            Some((
                crate::analysis::shear_lag::mtct_reference(plan),
                stats::continuum_reference(plan),
            ))
        })
        .map(Option::unwrap_or_default)
        .collect()
}

/// `GET /api/sweeps/{id}/curves`: the curve of every finished case.
pub async fn curves(State(state): State<AppState>, Id(id): Id) -> Result<Json<Curves>, ApiError> {
    let (rows, infos) = blocking(&state, move |st| {
        let rows = st.store().sweep_curves(id)?;
        Ok(rows.map(|r| (r, st.store().sweep_case_info(id))))
    })
    .await?
    .ok_or_else(|| ApiError::not_found("sweep", id))?;
    let infos = infos?;
    let by_job: HashMap<i64, &CaseInfo> = infos.iter().map(|i| (i.job_id, i)).collect();
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let mut c: Value = serde_json::from_str(&r.curve).map_err(|e| {
            ApiError::internal(format!("job {}: stored curve unreadable: {e}", r.job_id))
        })?;
        let info = by_job.get(&r.job_id);
        out.push(CaseCurve {
            adhesion: r.adhesion,
            cracks: r.cracks,
            // unreadable: as if absent (the curve itself is still drawn)
            curve_end: r
                .curve_end
                .as_deref()
                .and_then(|t| serde_json::from_str(t).ok()),
            displacement_mm: c["displacement_mm"].take(),
            force_n: c["force_n"].take(),
            group: info.map(|i| i.group.clone()),
            job_id: r.job_id,
            label: info.map(|i| i.label.clone()),
            n50: r.n50,
            strain: c["strain"].take(),
            stress_mpa: c["stress_mpa"].take(),
        });
    }
    Ok(Json(Curves { curves: out }))
}

/// `POST /api/sweeps/{id}/cancel`: cancel every unfinished case; a Slurm sweep's arrays are
/// cancelled with `scancel`.
pub async fn cancel(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<SweepCancelled>, ApiError> {
    let (ids, arrays) = blocking(&state, move |st| {
        let Some(ids) = st.store().cancel_sweep(id)? else {
            return Ok(None);
        };
        Ok(Some((ids, st.store().close_slurm_arrays(id, "cancelled")?)))
    })
    .await?
    .ok_or_else(|| ApiError::not_found("sweep", id))?;
    for j in &ids {
        state.signal_cancel(*j);
    }
    if let Some(flag) = watchers()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(&watcher_key(&state, id))
    {
        flag.store(true, Ordering::Relaxed);
    }
    let mut errors = Vec::new();
    for a in &arrays {
        if let Err(e) = executor::slurm::scancel(a) {
            errors.push(e);
        }
    }
    Ok(Json(SweepCancelled {
        cancelled: ids,
        errors,
        id,
        slurm_arrays_cancelled: arrays,
    }))
}

// ---- the service's Slurm path ----

/// Cancel flags of the Slurm watchers running in this process, by sweep id.
/// Keyed by database and sweep id (a process may open several databases, e.g. tests).
fn watchers() -> &'static Mutex<HashMap<String, Arc<AtomicBool>>> {
    static W: OnceLock<Mutex<HashMap<String, Arc<AtomicBool>>>> = OnceLock::new();
    W.get_or_init(|| Mutex::new(HashMap::new()))
}

fn watcher_key(state: &AppState, sweep_id: i64) -> String {
    format!("{}#{sweep_id}", state.store().path().display())
}

/// Shared work folder of the service's Slurm sweeps: `$FRAGLAM_SLURM_DIR`, else `slurm/` next
/// to the database (it must be on a filesystem the compute nodes see).
pub fn slurm_root(state: &AppState) -> PathBuf {
    match std::env::var_os("FRAGLAM_SLURM_DIR") {
        Some(d) => PathBuf::from(d),
        None => state
            .store()
            .path()
            .parent()
            .map(|p| p.join("slurm"))
            .unwrap_or_else(|| PathBuf::from("slurm")),
    }
}

/// At start-up: start a watcher for every Slurm sweep whose cases were held by a process that
/// stopped. Each re-attaches to its arrays still in the queue, reads the results that arrived
/// in the work folder meanwhile, and submits only the rest. (For `serve` to call once the
/// store is open.)
pub fn resume_slurm_sweeps(state: &AppState) -> Result<usize, String> {
    let ids = state
        .store()
        .sweeps_with_held_slurm_jobs()
        .map_err(|e| e.to_string())?;
    for &id in &ids {
        let text = state
            .store()
            .sweep_request(id)
            .map_err(|e| e.to_string())?
            .unwrap_or_default();
        let cfg = serde_json::from_str::<Value>(&text)
            .ok()
            .and_then(|b| parse_request(&b).ok())
            .and_then(|r| r.slurm)
            .unwrap_or_default();
        tracing::info!(sweep = id, "resuming a Slurm sweep");
        start_slurm_watch(state, id, cfg);
    }
    Ok(ids.len())
}

/// Start the thread that submits a Slurm sweep's held jobs as one array and stores each result
/// (under the same cache key as a local run) as it arrives.
pub fn start_slurm_watch(state: &AppState, sweep_id: i64, mut cfg: SlurmConfig) {
    let flag = Arc::new(AtomicBool::new(false));
    let key = watcher_key(state, sweep_id);
    {
        let mut w = watchers().lock().unwrap_or_else(|e| e.into_inner());
        if w.contains_key(&key) {
            return;
        }
        w.insert(key.clone(), flag.clone());
    }
    if let Some(lines) = std::env::var_os("FRAGLAM_SLURM_SETUP") {
        cfg.setup = lines
            .to_string_lossy()
            .lines()
            .map(str::to_string)
            .collect();
    }
    let st = state.clone();
    let k = key.clone();
    let spawned = std::thread::Builder::new()
        .name(format!("fraglam-slurm-{sweep_id}"))
        .spawn(move || {
            if let Err(e) = watch_sweep(&st, sweep_id, &cfg, &flag) {
                tracing::error!(sweep = sweep_id, error = %e, "Slurm sweep watcher stopped");
            }
            watchers()
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .remove(&k);
        });
    if let Err(e) = spawned {
        tracing::error!(sweep = sweep_id, error = %e, "cannot start the Slurm watcher");
        watchers()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&key);
    }
}

/// Run a sweep's held Slurm cases as one array and record their progress and outcomes until
/// they finish, the sweep is cancelled (`flag`) or the service shuts down (detach).
fn watch_sweep(
    state: &AppState,
    sweep_id: i64,
    cfg: &SlurmConfig,
    flag: &AtomicBool,
) -> Result<(), String> {
    let store = state.store();
    let worker = slurm_worker(sweep_id);
    let (tasks, jobs) = held_tasks(store, sweep_id, &worker)?;
    let dir = slurm_root(state).join(format!("sweep-{sweep_id}"));
    let on_event = |e: Event| match e {
        Event::Submitted { job_id } => {
            if let Err(e) = store.record_slurm_array(sweep_id, job_id, &dir.to_string_lossy()) {
                tracing::error!(error = %e, "cannot record the Slurm array");
            }
        }
        Event::Progress {
            task,
            fraction,
            displacement_mm,
            force_n,
        } => {
            let _ = store.set_progress(jobs[task], &worker, fraction, displacement_mm, force_n);
            state.notify(jobs[task]);
        }
        // detached (shutting down): the cases keep running on the cluster; leave them held
        Event::Finished {
            outcome: Err(_), ..
        } if state.shutting_down() => {}
        Event::Finished { task, outcome, .. } => {
            let how = match outcome {
                Ok(r) => store_result(store, &tasks[task], r),
                Err(e) => Finish::Failed(e.clone()),
            };
            if let Err(e) = store.finish(jobs[task], &worker, &how) {
                tracing::error!(job = jobs[task], error = %e, "cannot store a Slurm case's outcome");
            }
            state.notify(jobs[task]);
        }
    };
    let control = || {
        if flag.load(Ordering::Relaxed) {
            Control::Cancel
        } else if state.shutting_down() {
            Control::Detach
        } else {
            Control::Continue
        }
    };
    let hooks = Hooks {
        on_event: &on_event,
        control: &control,
    };
    Executor::Slurm(cfg.clone()).run_plans(&tasks, &dir, &hooks);
    if !flag.load(Ordering::Relaxed) && !state.shutting_down() {
        store
            .close_slurm_arrays(sweep_id, "finished")
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The sweep's held Slurm cases as tasks, with their job ids; a case whose spec no longer
/// parses is finished as failed.
fn held_tasks(
    store: &super::store::Store,
    sweep_id: i64,
    worker: &str,
) -> Result<(Vec<Task>, Vec<i64>), String> {
    let held = store.held_slurm_jobs(sweep_id).map_err(|e| e.to_string())?;
    let mut tasks = Vec::with_capacity(held.len());
    let mut jobs = Vec::with_capacity(held.len());
    for (job_id, payload, index) in held {
        let plan = serde_json::from_str::<Value>(&payload)
            .map_err(|e| e.to_string())
            .and_then(|spec| Ok((parse_spec(&spec).map_err(|e| e.to_string())?, spec)));
        match plan {
            Ok((plan, spec)) => {
                tasks.push(Task {
                    name: task_name(index as usize),
                    spec,
                    plan,
                });
                jobs.push(job_id);
            }
            Err(e) => {
                let _ = store.finish(
                    job_id,
                    worker,
                    &Finish::Failed(format!("invalid spec: {e}")),
                );
            }
        }
    }
    Ok((tasks, jobs))
}

/// Put a Slurm task's result into the cache under its plan's key; the job's finish.
fn store_result(store: &super::store::Store, task: &Task, r: &RunResult) -> Finish {
    let key = cache_key(&task.plan);
    match store.put_result(&key, r) {
        Ok(()) => Finish::Done {
            output: None,
            cache_key: Some(key),
            cached: false,
        },
        Err(e) => Finish::Failed(format!("cannot store the result: {e}")),
    }
}

// ---- `fraglam sweep` ----

/// What `fraglam sweep` runs.
#[derive(Debug, Clone)]
pub struct CliOptions {
    /// A sweep request (.json) or a CSV parameter table (.csv, with `base` as its base spec).
    pub file: PathBuf,
    /// Base spec JSON file for a CSV table (default `{"test": "mtct"}`).
    pub base: Option<PathBuf>,
    pub out: PathBuf,
    pub workers: usize,
    /// Overrides the request's `executor`.
    pub executor: Option<String>,
    /// Settings over the request's `slurm` ones.
    pub slurm: SlurmOverrides,
}

/// Slurm settings given on the command line.
#[derive(Debug, Clone, Default)]
pub struct SlurmOverrides {
    pub partition: Option<String>,
    pub time_limit: Option<String>,
    pub cpus_per_task: Option<u32>,
    pub max_parallel: Option<u32>,
    pub sbatch_args: Vec<String>,
    pub setup: Vec<String>,
    pub fraglam_bin: Option<PathBuf>,
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}: malformed JSON at line {}, column {}: {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })
}

/// The request `fraglam sweep` reads: the JSON file, or a CSV table on a base spec.
fn cli_request(o: &CliOptions) -> Result<Value, String> {
    let is_csv = o
        .file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let mut body = if is_csv {
        let table = std::fs::read_to_string(&o.file)
            .map_err(|e| format!("cannot read {}: {e}", o.file.display()))?;
        json!({"table": table})
    } else {
        if o.base.is_some() {
            return Err("--base is for CSV tables; a JSON sweep gives its base in \"base\"".into());
        }
        read_json(&o.file)?
    };
    if let Some(b) = &o.base {
        body["base"] = read_json(b)?;
    }
    if let Some(e) = &o.executor {
        body["executor"] = json!(e);
    }
    Ok(body)
}

/// `fraglam sweep FILE --out DIR [--executor local|slurm]`: run a sweep without the server;
/// writes each case's spec and result JSON into DIR (for Slurm, DIR is the shared work
/// folder) and `sweep.json` (cases with metrics, ensemble groups, modulus curves). Cases whose
/// result is already in DIR for the same spec are not run again.
pub fn run_cli(o: &CliOptions) -> Result<(), String> {
    let body = cli_request(o)?;
    let req = parse_request(&body).map_err(|e| format!("{}: {e}", o.file.display()))?;
    let exec = cli_executor(req.slurm, o);
    let sweep = &req.sweep;
    let tasks = sweep_tasks(sweep);
    // specs into the folder; cases with a current result are reused, not run
    let live =
        matches!(exec, Executor::Slurm(_)) && !executor::slurm::live_arrays(&o.out).is_empty();
    let pending = executor::slurm::prepare(&tasks, &o.out, !live)?;
    let n = tasks.len();
    eprintln!(
        "sweep: {n} cases ({} to run, {} already in {}) on the {} executor",
        pending.len(),
        n - pending.len(),
        o.out.display(),
        exec.name()
    );
    let run: Vec<Task> = pending.iter().map(|&k| tasks[k].clone()).collect();
    let (t0, finished) = (Instant::now(), AtomicUsize::new(n - pending.len()));
    let on_event = |e: Event| match e {
        Event::Submitted { job_id } => {
            eprintln!("sweep: Slurm array {job_id} submitted (scancel {job_id} stops it)")
        }
        Event::Progress { .. } => {}
        Event::Finished { task, outcome, .. } => {
            let done = finished.fetch_add(1, Ordering::Relaxed) + 1;
            let label = &sweep.cases[pending[task]].label;
            match outcome {
                Ok(r) => eprintln!(
                    "[{done}/{n}] {}: {label}: initial modulus {:.2} MPa",
                    run[task].name, r.metrics.initial_modulus_mpa
                ),
                Err(e) => eprintln!("[{done}/{n}] {}: {label}: FAILED: {e}", run[task].name),
            }
        }
    };
    // Ctrl-C cancels a Slurm array instead of leaving it queued (`interrupt`)
    if matches!(exec, Executor::Slurm(_)) {
        if interrupt::install() {
            eprintln!("sweep: Ctrl-C cancels the array (scancel); a second Ctrl-C exits at once");
        } else {
            eprintln!(
                "sweep: cannot catch Ctrl-C here: an interrupted sweep leaves its array queued"
            );
        }
    }
    let control = || {
        if interrupt::requested() {
            Control::Cancel
        } else {
            Control::Continue
        }
    };
    let outcomes_run = exec.run_plans(
        &run,
        &o.out,
        &Hooks {
            on_event: &on_event,
            control: &control,
        },
    );
    let outcomes = collect_outcomes(&exec, &o.out, &tasks, &pending, outcomes_run)?;
    let summary = cli_summary(
        &body,
        exec.name(),
        sweep,
        &tasks,
        &outcomes,
        t0.elapsed().as_secs_f64(),
    );
    let path = o.out.join("sweep.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?,
    )
    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let failed = outcomes.iter().filter(|r| r.is_err()).count();
    eprintln!(
        "sweep: {} of {n} cases done in {:.1} s; summary in {}",
        n - failed,
        t0.elapsed().as_secs_f64(),
        path.display()
    );
    if failed > 0 {
        return Err(format!(
            "{failed} of {n} cases failed (see {})",
            path.display()
        ));
    }
    Ok(())
}

/// The executor for a CLI sweep: local with `--workers` threads, or the request's Slurm
/// settings overridden by the command line's.
fn cli_executor(slurm: Option<SlurmConfig>, o: &CliOptions) -> Executor {
    match slurm {
        None => Executor::Local {
            threads: o.workers.max(1),
        },
        Some(mut c) => {
            let s = &o.slurm;
            c.partition = s.partition.clone().or(c.partition);
            c.time_limit = s.time_limit.clone().or(c.time_limit);
            c.cpus_per_task = s.cpus_per_task.or(c.cpus_per_task);
            c.max_parallel = s.max_parallel.or(c.max_parallel);
            c.sbatch_args.extend(s.sbatch_args.iter().cloned());
            c.setup.extend(s.setup.iter().cloned());
            if let Some(b) = &s.fraglam_bin {
                c.fraglam_bin = b.clone();
            }
            Executor::Slurm(c)
        }
    }
}

/// One task per case of the sweep, named by its index.
fn sweep_tasks(sweep: &Expanded) -> Vec<Task> {
    sweep
        .cases
        .iter()
        .enumerate()
        .map(|(k, c)| Task {
            name: task_name(k),
            spec: c.spec.clone(),
            plan: c.plan.clone(),
        })
        .collect()
}

/// Every task's outcome: the fresh ones for the `pending` tasks (a local run's result is written
/// into `out`, as a Slurm task writes its own), the ones already in `out` for the rest.
fn collect_outcomes(
    exec: &Executor,
    out: &std::path::Path,
    tasks: &[Task],
    pending: &[usize],
    outcomes_run: Vec<Result<RunResult, String>>,
) -> Result<Vec<Result<RunResult, String>>, String> {
    let mut outcomes: Vec<Result<RunResult, String>> = (0..tasks.len())
        .map(|k| {
            executor::slurm::read_result(out, &tasks[k].name)
                .unwrap_or_else(|| Err("not run".into()))
        })
        .collect();
    for (&k, r) in pending.iter().zip(outcomes_run) {
        if let (Executor::Local { .. }, Ok(res)) = (exec, &r) {
            let path = executor::slurm::result_path(out, &tasks[k].name);
            let text = serde_json::to_string_pretty(res).map_err(|e| e.to_string())?;
            std::fs::write(&path, text)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        }
        outcomes[k] = r;
    }
    Ok(outcomes)
}

/// `sweep.json`: the same shapes as `GET /api/sweeps/{id}` (cases, groups, modulus curves).
fn cli_summary(
    body: &Value,
    executor: &str,
    sweep: &Expanded,
    tasks: &[Task],
    outcomes: &[Result<RunResult, String>],
    wall_time_s: f64,
) -> Value {
    let metrics: Vec<Option<Value>> = outcomes
        .iter()
        .map(|r| r.as_ref().ok().map(|r| json!(r.metrics)))
        .collect();
    let names: Vec<(String, String)> = sweep
        .cases
        .iter()
        .map(|c| (enum_name(&c.plan.cracks), enum_name(&c.plan.adhesion)))
        .collect();
    let views: Vec<stats::CaseView> = sweep
        .cases
        .iter()
        .zip(&metrics)
        .zip(&names)
        .map(|((c, m), (cr, ad))| stats::CaseView {
            group: &c.group,
            params: &c.params,
            metrics: m.as_ref(),
            seed: c.plan.seed,
            test: c.plan.test.as_str(),
            n50: c.plan.n50,
            cracks: cr,
            adhesion: ad,
            shear_lag: crate::analysis::shear_lag::mtct_reference(&c.plan),
            continuum: stats::continuum_reference(&c.plan),
        })
        .collect();
    let cases: Vec<Value> = sweep
        .cases
        .iter()
        .zip(tasks)
        .zip(outcomes.iter().zip(&metrics))
        .map(|((c, t), (r, m))| {
            let p = &c.plan;
            json!({"file": format!("{}.result.json", t.name), "spec_file": format!("{}.spec.json", t.name),
                   "label": c.label, "group": c.group, "params": c.params, "test": p.test, "seed": p.seed,
                   "n50": p.n50, "cracks": p.cracks, "adhesion": p.adhesion,
                   "status": if r.is_ok() { "done" } else { "failed" }, "metrics": m, "error": r.as_ref().err()})
        })
        .collect();
    json!({"name": sweep.name, "request": body, "grid": body, "executor": executor, "wall_time_s": wall_time_s,
           "varied": sweep.varied, "cases": cases, "groups": stats::groups(&views),
           "modulus_curves": stats::modulus_curves(&views), "modulus_ratios": stats::modulus_ratios(&views)})
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(file: &Path, out: &Path) -> CliOptions {
        CliOptions {
            file: file.into(),
            base: None,
            out: out.into(),
            workers: 2,
            executor: None,
            slurm: SlurmOverrides::default(),
        }
    }

    #[test]
    fn request_reads_the_executor_and_its_settings() {
        let r = parse_request(&json!({"n50": [10], "executor": "slurm", "slurm": {"partition": "ci", "max_parallel": 2}})).unwrap();
        let c = r.slurm.unwrap();
        assert_eq!(
            (c.partition.as_deref(), c.max_parallel),
            (Some("ci"), Some(2))
        );
        assert!(parse_request(&json!({"n50": [10]}))
            .unwrap()
            .slurm
            .is_none());
        let f = |v: Value| parse_request(&v).unwrap_err().field;
        assert_eq!(f(json!({"executor": "pbs"})), "executor");
        assert_eq!(f(json!({"slurm": {"partition": "x"}})), "slurm");
        assert_eq!(
            f(json!({"executor": "slurm", "slurm": {"time": "soon"}})),
            "slurm.time"
        );
    }

    #[test]
    fn local_sweep_writes_each_result_the_summary_and_reuses_results() {
        let dir = tempfile::tempdir().unwrap();
        let grid = dir.path().join("grid.json");
        let grid_json =
            json!({"n50": [45, 10], "base": {"resolution": "coarse", "displacement_mm": 2}});
        std::fs::write(&grid, grid_json.to_string()).unwrap();
        let out = dir.path().join("out");
        run_cli(&opts(&grid, &out)).unwrap();
        let read = |p: &Path| -> Value {
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
        };
        let summary = read(&out.join("sweep.json"));
        let cases = summary["cases"].as_array().unwrap();
        assert_eq!(cases.len(), 2);
        for c in cases {
            assert_eq!(c["status"], "done", "{c}");
            let r: RunResult =
                serde_json::from_value(read(&out.join(c["file"].as_str().unwrap()))).unwrap();
            assert_eq!(json!(r.metrics), c["metrics"]);
            assert_eq!(
                read(&out.join(c["spec_file"].as_str().unwrap()))["n50"],
                c["params"]["n50"]
            );
        }
        assert_eq!(summary["modulus_curves"][0]["n50"], json!([10.0, 45.0]));
        assert_eq!(summary["groups"].as_array().unwrap().len(), 2);
        // run again: both results reused (unchanged files), same summary
        let before = std::fs::read_to_string(out.join("case-000.result.json")).unwrap();
        run_cli(&opts(&grid, &out)).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("case-000.result.json")).unwrap(),
            before
        );
        assert_eq!(read(&out.join("sweep.json"))["cases"], summary["cases"]);
        // a bad grid names the field and writes nothing
        std::fs::write(&grid, r#"{"n50": [0]}"#).unwrap();
        let e = run_cli(&opts(&grid, &dir.path().join("bad"))).unwrap_err();
        assert!(e.contains("n50[0]"), "{e}");
        assert!(!dir.path().join("bad").exists());
    }

    #[test]
    fn csv_table_with_a_seed_ensemble_reports_mean_and_spread() {
        let dir = tempfile::tempdir().unwrap();
        let table = dir.path().join("t.csv");
        std::fs::write(&table, "n50,seed\n45,1\n45,2\n45,3\n").unwrap();
        let base = dir.path().join("base.json");
        std::fs::write(
            &base,
            r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 1.5}"#,
        )
        .unwrap();
        let out = dir.path().join("out");
        let mut o = opts(&table, &out);
        o.base = Some(base);
        run_cli(&o).unwrap();
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap())
                .unwrap();
        let g = &s["groups"];
        assert_eq!(g.as_array().unwrap().len(), 1, "{g}");
        assert_eq!(g[0]["label"], "n50 45");
        assert_eq!(g[0]["seeds"], json!([1, 2, 3]));
        let moduli: Vec<f64> = s["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["metrics"]["initial_modulus_mpa"].as_f64().unwrap())
            .collect();
        let m = &g[0]["metrics"]["initial_modulus_mpa"];
        let expect = stats::summarize(&moduli).unwrap();
        assert_eq!(m["n"], 3);
        assert_eq!(m["mean"].as_f64().unwrap(), expect.mean);
        assert_eq!(m["sd"].as_f64(), expect.sd);
        assert!(
            expect.sd.unwrap() > 0.0,
            "three packings differ: {moduli:?}"
        );
        let c = &s["modulus_curves"][0];
        assert_eq!(
            (c["n"][0].as_u64(), c["initial_modulus_sd_mpa"][0].as_f64()),
            (Some(3), expect.sd)
        );
    }
}
