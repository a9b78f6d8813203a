//! Worker threads: claim a queued job (with a lease), run it, store its outcome. One heartbeat
//! thread per process renews the leases of the jobs it runs and notices jobs cancelled or taken
//! over in the database.
//!
//! A job never takes its worker down: engine errors and panics (caught with `catch_unwind`)
//! become a failed job with the message stored. On shutdown a running job is cancelled and put
//! back in the queue, not failed. Job kinds dispatch in [`execute`]; the validation loop adds its
//! kinds there and gets simulations through the cache with [`JobContext::run_cached`].

use super::store::{cache_key, Claimed, Finish, Store};
use super::AppState;
use crate::engine::{self, EngineError, Recorder, RunResult};
use crate::spec::{parse_spec, Plan};
use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The job kind of one simulation (payload = spec JSON).
pub const SIMULATION: &str = "simulation";

/// Progress is written to the store at most this often per job.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// Longest idle wait before a worker looks at the queue again (jobs may come from another
/// process sharing the database, and expired leases signal nothing).
const IDLE_POLL: Duration = Duration::from_secs(1);

/// Run one job of `kind` on its `payload`. Returns the output JSON stored with the job
/// (`Null` for simulations, whose result lives in the cache under `ctx.result_key`).
/// New job kinds add an arm here.
pub fn execute(kind: &str, payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    match kind {
        SIMULATION => simulate(payload, ctx),
        // the validation loop's kinds
        super::validation::COMPARISON => super::validation::run_comparison(payload, ctx),
        super::validation::DIAGNOSIS => super::validation::run_diagnosis(payload, ctx),
        other => Err(format!("unknown job kind `{other}`")),
    }
}

fn simulate(payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    // validated at submission; re-parsed because the spec rules may have changed since
    let plan = parse_spec(payload).map_err(|e| format!("invalid spec: {e}"))?;
    ctx.result_key = Some(cache_key(&plan));
    ctx.run_cached(&plan, 0.0, 1.0)?;
    Ok(Value::Null)
}

/// Get a simulation result through the cache: the stored one if this plan ran before (with the
/// same engine version), else run the engine and store it. Returns the result and whether it
/// came from the cache. Usable outside jobs too (tests, scripts) with any recorder.
pub fn run_cached(
    store: &Store,
    plan: &Plan,
    rec: &mut dyn Recorder,
) -> Result<(RunResult, bool), String> {
    let key = cache_key(plan);
    if let Some(r) = store.cached_result(&key).map_err(|e| e.to_string())? {
        return Ok((r, true));
    }
    let res = engine::run(plan, rec).map_err(|e| match e {
        EngineError::Cancelled => "cancelled".to_string(),
        e => e.to_string(),
    })?;
    store.put_result(&key, &res).map_err(|e| e.to_string())?;
    Ok((res, false))
}

/// What a running job sees: its id, progress reporting (throttled, to the store and the event
/// stream), its cancel flag, and the store.
pub struct JobContext {
    state: AppState,
    pub job_id: i64,
    cancel: Arc<AtomicBool>,
    last_write: Option<Instant>,
    /// Simulations: cache key of the job's result.
    pub result_key: Option<String>,
    /// Whether the (last) result came from the cache.
    pub reused: bool,
}

impl JobContext {
    pub fn state(&self) -> &AppState {
        &self.state
    }

    pub fn store(&self) -> &Store {
        self.state.store()
    }

    /// True once the job was cancelled or the server is stopping: return early (any `Err`).
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed) || self.state.shutting_down()
    }

    /// Report progress (fraction 0..1 of the whole job, current displacement and force).
    pub fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        let due = self
            .last_write
            .is_none_or(|t| t.elapsed() >= PROGRESS_EVERY)
            || fraction >= 1.0;
        if !due {
            return;
        }
        self.last_write = Some(Instant::now());
        match self.store().set_progress(
            self.job_id,
            self.state.instance(),
            fraction,
            displacement_mm,
            force_n,
        ) {
            // the row is no longer ours: cancelled, or the lease was taken over
            Ok(false) => self.cancel.store(true, Ordering::Relaxed),
            Ok(true) => {}
            Err(e) => tracing::warn!(job = self.job_id, error = %e, "cannot record progress"),
        }
        self.state.notify(self.job_id);
    }

    /// One simulation through the cache, its progress mapped onto `[lo, hi]` of the job's.
    pub fn run_cached(&mut self, plan: &Plan, lo: f64, hi: f64) -> Result<RunResult, String> {
        let state = self.state.clone();
        let mut span = Span { ctx: self, lo, hi };
        let (res, reused) = run_cached(state.store(), plan, &mut span)?;
        self.reused = reused;
        if reused {
            let c = &res.curve;
            let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
            self.progress(hi, last(&c.displacement_mm), last(&c.force_n));
        }
        Ok(res)
    }
}

impl Recorder for JobContext {
    fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        JobContext::progress(self, fraction, displacement_mm, force_n);
    }
    fn cancelled(&self) -> bool {
        JobContext::cancelled(self)
    }
}

/// A sub-run's recorder: maps its 0..1 onto `[lo, hi]` of the job.
struct Span<'a> {
    ctx: &'a mut JobContext,
    lo: f64,
    hi: f64,
}

impl Recorder for Span<'_> {
    fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        self.ctx.progress(
            self.lo + (self.hi - self.lo) * fraction,
            displacement_mm,
            force_n,
        );
    }
    fn cancelled(&self) -> bool {
        self.ctx.cancelled()
    }
}

/// The running worker threads of a process.
pub struct Workers {
    threads: Vec<JoinHandle<()>>,
}

impl Workers {
    /// Wait for every thread to stop (after [`AppState::begin_shutdown`]).
    pub fn join(self) {
        for t in self.threads {
            let _ = t.join();
        }
    }
}

/// Start `n` worker threads and the heartbeat.
pub fn start(state: &AppState, n: usize) -> Workers {
    let mut threads = Vec::with_capacity(n + 1);
    let st = state.clone();
    threads.push(
        std::thread::Builder::new()
            .name("fraglam-heartbeat".into())
            .spawn(move || heartbeat(st))
            .expect("spawn heartbeat"),
    );
    for k in 0..n {
        let st = state.clone();
        let t = std::thread::Builder::new()
            .name(format!("fraglam-worker-{k}"))
            .spawn(move || worker_loop(st))
            .expect("spawn worker");
        threads.push(t);
    }
    Workers { threads }
}

fn worker_loop(state: AppState) {
    let opts = state.options().clone();
    while !state.shutting_down() {
        let seen = state.wake_generation();
        match state
            .store()
            .claim(state.instance(), opts.lease_s, opts.max_attempts)
        {
            Ok((claimed, expired)) => {
                for e in &expired {
                    tracing::warn!(job = e.id, now = %e.status, "lease expired (its process died)");
                    state.notify(e.id);
                }
                match claimed {
                    Some(job) => run_job(&state, job),
                    None if expired.is_empty() => state.wait_for_work(seen, IDLE_POLL),
                    None => {}
                }
            }
            Err(e) => {
                tracing::error!(error = %e, "cannot claim a job; retrying");
                state.wait_for_work(seen, IDLE_POLL);
            }
        }
    }
}

fn run_job(state: &AppState, job: Claimed) {
    let cancel = Arc::new(AtomicBool::new(false));
    state.running().insert(job.id, cancel.clone());
    state.notify(job.id);
    tracing::info!(job = job.id, kind = %job.kind, attempt = job.attempts, "job started");
    let t0 = Instant::now();
    let mut ctx = JobContext {
        state: state.clone(),
        job_id: job.id,
        cancel: cancel.clone(),
        last_write: None,
        result_key: None,
        reused: false,
    };
    let outcome = match serde_json::from_str::<Value>(&job.payload) {
        Err(e) => Err(format!("stored payload is not JSON: {e}")),
        Ok(payload) => catch_unwind(AssertUnwindSafe(|| execute(&job.kind, &payload, &mut ctx)))
            .unwrap_or_else(|p| {
                Err(format!(
                    "internal error (panic): {}",
                    panic_message(p.as_ref())
                ))
            }),
    };
    let how = match outcome {
        Ok(v) => Finish::Done {
            output: (!v.is_null()).then(|| v.to_string()),
            cache_key: ctx.result_key.take(),
            cached: ctx.reused,
        },
        Err(_) if state.shutting_down() => Finish::Requeue,
        Err(_) if cancel.load(Ordering::Relaxed) => Finish::Cancelled,
        Err(e) => Finish::Failed(e),
    };
    let wall_s = t0.elapsed().as_secs_f64();
    match state.store().finish(job.id, state.instance(), &how) {
        Ok(true) => match &how {
            Finish::Done { cached, .. } => tracing::info!(job = job.id, wall_s, cached, "job done"),
            Finish::Failed(e) => tracing::warn!(job = job.id, wall_s, error = %e, "job failed"),
            Finish::Cancelled => tracing::info!(job = job.id, wall_s, "job cancelled"),
            Finish::Requeue => tracing::info!(job = job.id, "job given back to the queue"),
        },
        Ok(false) => tracing::info!(
            job = job.id,
            wall_s,
            "job was cancelled or taken over meanwhile; outcome dropped"
        ),
        // the lease will run out and the job run again
        Err(e) => tracing::error!(job = job.id, error = %e, "cannot store the job's outcome"),
    }
    state.running().remove(&job.id);
    state.notify(job.id);
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Renew the leases of this process's jobs every lease/3; flag the ones no longer ours.
fn heartbeat(state: AppState) {
    let period = Duration::from_secs_f64((state.options().lease_s / 3.0).max(0.05));
    let mut next = Instant::now() + period;
    while !state.shutting_down() {
        std::thread::sleep(
            Duration::from_millis(50).min(next.saturating_duration_since(Instant::now())),
        );
        if Instant::now() < next {
            continue;
        }
        next = Instant::now() + period;
        // snapshot first: every job in it was claimed (and so marked ours) before the query below
        let running: Vec<(i64, Arc<AtomicBool>)> = state
            .running()
            .iter()
            .map(|(id, f)| (*id, f.clone()))
            .collect();
        match state
            .store()
            .heartbeat(state.instance(), state.options().lease_s)
        {
            Ok(ours) => {
                for (id, flag) in running.iter().filter(|(id, _)| !ours.contains(id)) {
                    tracing::debug!(
                        job = id,
                        "job no longer ours (cancelled or taken over): stopping it"
                    );
                    flag.store(true, Ordering::Relaxed);
                }
            }
            Err(e) => tracing::error!(error = %e, "cannot renew leases"),
        }
    }
}
