//! Worker threads: claim a queued job (with a lease), run it, store its outcome. One heartbeat
//! thread per process renews the leases of the jobs it runs and notices jobs cancelled or taken
//! over in the database.
//!
//! A job never takes its worker down: engine errors and panics (caught with `catch_unwind`)
//! become a failed job with the message stored. On shutdown a running job is cancelled and put
//! back in the queue, not failed. Job kinds ([`JobKind`]) dispatch by `match` in [`execute`]; the
//! bodies of the analysis kinds are in `analysis_jobs`, the job context in `context`.

pub use super::context::{run_cached, JobContext};

use super::analysis_jobs;
use super::job_types::JobKind;
use super::store::{cache_key, Claimed, Finish};
use super::AppState;
use crate::engine::PackingCache;
use crate::input::parse_spec;
use serde_json::Value;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Longest idle wait before a worker looks at the queue again (jobs may come from another
/// process sharing the database, and expired leases signal nothing).
const IDLE_POLL: Duration = Duration::from_secs(1);

/// Run one job of `kind` on its `payload`. Returns the output JSON stored with the job
/// (`Null` for simulations, whose result lives in the cache under `ctx.result_key`).
/// New job kinds add an arm here.
pub fn execute(kind: JobKind, payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    match kind {
        JobKind::Simulation => simulate(payload, ctx),
        JobKind::Comparison => analysis_jobs::run_comparison(payload, ctx),
        JobKind::Diagnosis => analysis_jobs::run_diagnosis(payload, ctx),
    }
}

fn simulate(payload: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    // validated at submission; re-parsed because the spec rules may have changed since
    let plan = parse_spec(payload).map_err(|e| format!("invalid spec: {e}"))?;
    ctx.result_key = Some(cache_key(&plan));
    ctx.run_cached(&plan, 0.0, 1.0)?;
    Ok(Value::Null)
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

/// Packings a worker keeps between its jobs (a diagnosis needs about 3 model + 8 control seeds
/// x its measurements x 2 resolutions; repeated studies and sweeps of one specimen reuse them).
const WORKER_PACKINGS: usize = 64;

fn worker_loop(state: AppState) {
    let opts = state.options().clone();
    // this worker's packings, shared by every simulation of its jobs (bit-identical results,
    // `packing/cache.rs`); bounded in count and disks, dropped with the thread
    let packings = Arc::new(PackingCache::new(WORKER_PACKINGS));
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
                    Some(job) => run_job(&state, job, &packings),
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

fn run_job(state: &AppState, job: Claimed, packings: &Arc<PackingCache>) {
    let cancel = Arc::new(AtomicBool::new(false));
    state.running().insert(job.id, cancel.clone());
    state.notify(job.id);
    tracing::info!(job = job.id, kind = ?job.kind, attempt = job.attempts, "job started");
    let t0 = Instant::now();
    let mut ctx =
        JobContext::new(state.clone(), job.id, cancel.clone()).with_packings(packings.clone());
    let outcome = match (serde_json::from_str::<Value>(&job.payload), &job.kind) {
        (Err(e), _) => Err(format!("stored payload is not JSON: {e}")),
        (Ok(_), Err(word)) => Err(format!("unknown job kind `{word}`")),
        (Ok(payload), Ok(kind)) => {
            catch_unwind(AssertUnwindSafe(|| execute(*kind, &payload, &mut ctx))).unwrap_or_else(
                |p| {
                    Err(format!(
                        "internal error (panic): {}",
                        panic_message(p.as_ref())
                    ))
                },
            )
        }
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
