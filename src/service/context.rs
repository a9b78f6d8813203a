//! What a running job sees ([`JobContext`]: its id, throttled progress reporting, its cancel
//! flag, the store) and the simulation cache every job kind goes through ([`run_cached`]).
//! Kept apart from `worker` (which claims and finishes jobs) so that the job bodies in
//! `analysis_jobs` depend on this file only, and `worker` on them: no import circle.

use super::store::{cache_key, Store};
use super::AppState;
use crate::engine::{self, EngineError, PackingCache, Recorder, RunResult};
use crate::input::Plan;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Progress is written to the store at most this often per job.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// Get a simulation result through the cache: the stored one if this plan ran before (with the
/// same engine version), else run the engine and store it. Returns the result and whether it
/// came from the cache. Usable outside jobs too (tests, scripts) with any recorder.
pub fn run_cached(
    store: &Store,
    plan: &Plan,
    rec: &mut dyn Recorder,
) -> Result<(RunResult, bool), String> {
    run_cached_with(store, plan, rec, &PackingCache::disabled())
}

/// `run_cached`, a missed result built with the PVB packing from (or into) `packings` (the
/// same result bit for bit, `engine::packing::cache`).
pub fn run_cached_with(
    store: &Store,
    plan: &Plan,
    rec: &mut dyn Recorder,
    packings: &PackingCache,
) -> Result<(RunResult, bool), String> {
    let key = cache_key(plan);
    if let Some(r) = store.cached_result(&key).map_err(|e| e.to_string())? {
        return Ok((r, true));
    }
    let res = engine::run_with(plan, rec, packings).map_err(|e| match e {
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
    /// The worker's PVB packings (`with_packings`; none kept by default).
    packings: Arc<PackingCache>,
}

impl JobContext {
    /// The context of job `job_id`, stopped by `cancel` (set by a cancel request or the heartbeat).
    pub fn new(state: AppState, job_id: i64, cancel: Arc<AtomicBool>) -> JobContext {
        JobContext {
            state,
            job_id,
            cancel,
            last_write: None,
            result_key: None,
            reused: false,
            packings: Arc::new(PackingCache::disabled()),
        }
    }

    /// The same context, its simulations sharing the worker's `packings`.
    pub fn with_packings(mut self, packings: Arc<PackingCache>) -> JobContext {
        self.packings = packings;
        self
    }

    /// The packings this job's simulations share.
    pub fn packings(&self) -> &PackingCache {
        &self.packings
    }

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
        let (state, packings) = (self.state.clone(), self.packings.clone());
        let mut span = Span { ctx: self, lo, hi };
        let (res, reused) = run_cached_with(state.store(), plan, &mut span, &packings)?;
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
