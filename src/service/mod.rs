//! `fraglam serve`: a local HTTP job service around the engine (README, Service).
//!
//! axum routes (`jobs`, `sweep`, `events`, `openapi`, and the validation loop's `validation`)
//! over one [`AppState`]: the SQLite [`store::Store`] (queue, result cache, sweeps), the worker
//! wake-up signal, the cancel flags of running jobs and the job-change notifier that feeds the
//! progress events. [`worker`] threads claim queued jobs and run the engine. Static files
//! (the results page) are served from `static/` at `/`, read from disk on every request.

pub mod admission;
pub mod analysis_jobs;
pub mod answers;
pub mod context;
pub mod error;
pub mod events;
pub mod export;
pub mod extract;
pub mod guard;
pub mod job_types;
pub mod jobs;
pub mod negotiate;
pub mod openapi;
pub mod records;
pub mod server;
pub mod store;
pub mod sweep;
pub mod validation;
pub mod worker;

use axum::extract::DefaultBodyLimit;
use axum::routing::{any, get, post};
use axum::{Json, Router};
use error::ApiError;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use store::{Store, StoreError};
use tower_http::services::ServeDir;
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;

/// Options of the service that are not about HTTP.
#[derive(Debug, Clone)]
pub struct ServiceOptions {
    /// Lease of a claimed job, s: a job whose worker stops renewing it for this long is re-queued.
    pub lease_s: f64,
    /// A job is failed instead of re-queued after this many claims whose process died.
    pub max_attempts: i64,
    /// Folder of the results page.
    pub static_dir: PathBuf,
    /// Cross-site checks: allowed hosts, bound port, token.
    pub guard: guard::GuardConfig,
    /// Request timeout (the other HTTP limits apply in `server::run`).
    pub request_timeout: Duration,
    /// Admission control: the largest work a request may queue.
    pub limits: admission::Limits,
}

impl Default for ServiceOptions {
    fn default() -> Self {
        ServiceOptions {
            lease_s: 30.0,
            max_attempts: 3,
            static_dir: default_static_dir(),
            guard: guard::GuardConfig::default(),
            request_timeout: server::HttpLimits::default().request_timeout,
            limits: admission::Limits::default(),
        }
    }
}

/// `static/` in the working directory if there is one, else the one next to Cargo.toml.
pub fn default_static_dir() -> PathBuf {
    let local = PathBuf::from("static");
    if local.is_dir() {
        local
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("static")
    }
}

/// Everything the handlers and workers share (cheap to clone).
#[derive(Clone)]
pub struct AppState {
    inner: Arc<Inner>,
}

struct Inner {
    store: Store,
    options: ServiceOptions,
    /// Unique per process: the lease holder written into claimed jobs.
    instance: String,
    /// Bumped whenever work is queued; idle workers wait on it.
    wake: (Mutex<u64>, Condvar),
    /// Cancel flags of the jobs this process is running.
    running: Mutex<HashMap<i64, Arc<AtomicBool>>>,
    /// Ids of jobs whose state changed (progress events listen here).
    changes: tokio::sync::broadcast::Sender<i64>,
    shutdown: AtomicBool,
}

impl AppState {
    /// Open the database (created with its folder if missing, migrations applied).
    pub fn open(db: &std::path::Path, options: ServiceOptions) -> Result<AppState, StoreError> {
        let store = Store::open(db)?;
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let instance = format!("pid{}-{nanos:09}", std::process::id());
        Ok(AppState {
            inner: Arc::new(Inner {
                store,
                options,
                instance,
                wake: (Mutex::new(0), Condvar::new()),
                running: Mutex::new(HashMap::new()),
                changes: tokio::sync::broadcast::channel(1024).0,
                shutdown: AtomicBool::new(false),
            }),
        })
    }

    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    pub fn options(&self) -> &ServiceOptions {
        &self.inner.options
    }

    /// This process's lease-holder id.
    pub fn instance(&self) -> &str {
        &self.inner.instance
    }

    /// Queue a job of any kind (validation-loop jobs) and wake a worker.
    pub fn enqueue(
        &self,
        kind: job_types::JobKind,
        payload: &serde_json::Value,
    ) -> Result<i64, StoreError> {
        let id = self.store().enqueue(kind, payload)?;
        self.wake_workers();
        Ok(id)
    }

    /// Tell idle workers there may be work.
    pub fn wake_workers(&self) {
        let (gen, cv) = &self.inner.wake;
        *gen.lock().unwrap_or_else(|e| e.into_inner()) += 1;
        cv.notify_all();
    }

    fn wake_generation(&self) -> u64 {
        *self.inner.wake.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Sleep until woken after generation `seen`, or for `timeout` (work may also come from
    /// another process, or from an expiring lease, which nothing here signals).
    fn wait_for_work(&self, seen: u64, timeout: Duration) {
        let (gen, cv) = &self.inner.wake;
        let guard = gen.lock().unwrap_or_else(|e| e.into_inner());
        let _unused =
            cv.wait_timeout_while(guard, timeout, |g| *g == seen && !self.shutting_down());
    }

    /// Publish that a job changed (progress or state).
    pub fn notify(&self, job_id: i64) {
        // no subscriber is fine
        let _ = self.inner.changes.send(job_id);
    }

    pub fn subscribe(&self) -> tokio::sync::broadcast::Receiver<i64> {
        self.inner.changes.subscribe()
    }

    /// Ask this process's worker running `job_id` (if any) to stop.
    pub fn signal_cancel(&self, job_id: i64) {
        if let Some(flag) = self.running().get(&job_id) {
            flag.store(true, Ordering::Relaxed);
        }
        self.notify(job_id);
    }

    fn running(&self) -> std::sync::MutexGuard<'_, HashMap<i64, Arc<AtomicBool>>> {
        self.inner.running.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Start stopping: workers give their jobs back to the queue, event streams end.
    pub fn begin_shutdown(&self) {
        self.inner.shutdown.store(true, Ordering::Relaxed);
        self.wake_workers();
    }

    pub fn shutting_down(&self) -> bool {
        self.inner.shutdown.load(Ordering::Relaxed)
    }
}

/// The HTTP application: the API under `/api` and the results page at `/`.
pub fn app(state: AppState) -> Router {
    let static_dir = state.options().static_dir.clone();
    let api = Router::new()
        .route("/api/jobs", post(jobs::submit).get(jobs::list))
        .route("/api/jobs/{id}", get(jobs::get))
        .route("/api/jobs/{id}/cancel", post(jobs::cancel))
        .route("/api/jobs/{id}/events", get(events::job_events))
        .route("/api/sweeps", post(sweep::submit).get(sweep::list))
        .route("/api/sweeps/{id}", get(sweep::get))
        .route("/api/sweeps/{id}/curves", get(sweep::curves))
        .route("/api/sweeps/{id}/cancel", post(sweep::cancel))
        .route("/api/sweeps/{id}/resubmit", post(sweep::resubmit))
        .route("/api/effects", get(effects))
        .route("/api/openapi.json", get(openapi_json))
        // the validation loop's routes (measurements, models, studies, comparisons, diagnoses)
        .merge(validation::routes())
        // downloads: CSV/JSON tables of jobs, sweeps and studies; a sweep's zip archive
        .merge(export::routes())
        .route("/api", any(api_not_found))
        .route("/api/{*rest}", any(api_not_found))
        .fallback_service(ServeDir::new(static_dir))
        .layer(DefaultBodyLimit::max(extract::MAX_BODY_BYTES))
        .layer(TimeoutLayer::with_status_code(
            axum::http::StatusCode::REQUEST_TIMEOUT,
            state.options().request_timeout,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::guard,
        ))
        .with_state(state);
    // The error shape and the CSV negotiation wrap the whole router rather than each route
    // (`Router::layer` wraps every route's handler inside the method router, which adds the
    // Allow header of a 405 only after them, and routes before them, so a rewrite would come
    // too late).
    Router::new()
        .fallback_service(api)
        .layer(axum::middleware::from_fn(negotiate::negotiate))
        // outermost but for tracing: every error answer, the layers' own included, in one shape
        .layer(axum::middleware::from_fn(error::json_errors))
        .layer(TraceLayer::new_for_http())
}

async fn effects() -> Json<serde_json::Value> {
    Json(serde_json::json!({ "effects": crate::engine::effects::registry() }))
}

async fn openapi_json() -> Json<serde_json::Value> {
    Json(openapi::document())
}

async fn api_not_found(uri: axum::http::Uri) -> ApiError {
    ApiError::new(
        axum::http::StatusCode::NOT_FOUND,
        "not_found",
        format!("no API route {}; see GET /api/openapi.json", uri.path()),
    )
}

/// The serde name of a unit enum variant (`Cracks::Offset` -> `"offset"`).
pub fn enum_name<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Run a blocking store call off the async threads.
pub async fn blocking<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce(&AppState) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let st = state.clone();
    tokio::task::spawn_blocking(move || f(&st))
        .await
        .map_err(|e| ApiError::internal(format!("store task failed: {e}")))?
}

/// `fraglam serve` settings.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    pub addr: SocketAddr,
    pub db: PathBuf,
    /// Worker threads (each runs one simulation at a time); 0 = accept jobs, run none.
    pub workers: usize,
    pub options: ServiceOptions,
    pub http: server::HttpLimits,
}

/// How long stopping waits for the workers to hand their jobs back before doing it for them.
const WORKER_STOP_WAIT: Duration = Duration::from_secs(1);

/// Run the service until Ctrl-C or SIGTERM; running jobs are then given back to the queue.
/// Refuses to start on a non-loopback address without a token, or on a database it cannot write.
pub async fn serve(mut cfg: ServeConfig) -> Result<(), String> {
    if !cfg.addr.ip().is_loopback() && cfg.options.guard.token.is_none() {
        return Err(format!(
            "refusing to listen on {} without a token: anyone who can reach it could queue jobs; \
             set --token or FRAGLAM_TOKEN (clients then send `Authorization: Bearer <token>`), \
             or listen on 127.0.0.1",
            cfg.addr
        ));
    }
    let files = server::raise_file_limit();
    let listener = tokio::net::TcpListener::bind(cfg.addr).await.map_err(|e| {
        format!(
            "cannot listen on {}: {e} (is another server running? try --addr 127.0.0.1:0)",
            cfg.addr
        )
    })?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    cfg.options.guard.port = Some(addr.port());
    let state = AppState::open(&cfg.db, cfg.options.clone())
        .map_err(|e| format!("cannot open the database {}: {e}", cfg.db.display()))?;
    if !cfg.options.static_dir.is_dir() {
        tracing::warn!(dir = %cfg.options.static_dir.display(), "static folder not found: the results page will 404");
    }
    let workers = worker::start(&state, cfg.workers);
    // Slurm sweeps whose watcher stopped with a previous server: re-attach to their arrays
    match sweep::resume_slurm_sweeps(&state) {
        Ok(0) => {}
        Ok(n) => tracing::info!(sweeps = n, "re-attached to Slurm sweeps"),
        Err(e) => tracing::error!(error = %e, "cannot re-attach to Slurm sweeps"),
    }
    tracing::info!(
        version = crate::engine::ENGINE_VERSION,
        db = %cfg.db.display(),
        workers = cfg.workers,
        lease_s = cfg.options.lease_s,
        max_connections = cfg.http.max_connections,
        open_files = files,
        token = cfg.options.guard.token.is_some(),
        "fraglam listening on http://{addr}"
    );
    let st = state.clone();
    let stop = async move {
        shutdown_signal().await;
        tracing::info!("shutting down: running jobs go back to the queue");
        st.begin_shutdown();
    };
    server::run(listener, app(state.clone()), &cfg.http, stop).await;
    state.begin_shutdown();
    let joined = tokio::time::timeout(
        WORKER_STOP_WAIT,
        tokio::task::spawn_blocking(move || workers.join()),
    )
    .await;
    if joined.is_err() {
        // a run still in its set-up or between cancel checks: hand its job back ourselves
        match state.store().requeue_held(state.instance()) {
            Ok(ids) => tracing::info!(?ids, "jobs still running at exit given back to the queue"),
            Err(e) => {
                tracing::error!(error = %e, "cannot give the running jobs back; their leases will expire")
            }
        }
    }
    tracing::info!("stopped");
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! { _ = ctrl_c => {}, _ = term => {} }
}
