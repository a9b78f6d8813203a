//! The job store: SQLite (WAL) holding the queue, the simulation result cache, sweeps and
//! documents. This is the only file with SQL.
//!
//! Durability: WAL journal with `synchronous = FULL`, so a committed row survives a killed
//! process and a power cut. Every write runs in a `BEGIN IMMEDIATE` transaction (the write lock is
//! taken up front, so two writers never deadlock upgrading a read lock), with a busy timeout.
//!
//! Queue protocol: a worker claims the oldest queued job with one `UPDATE ... RETURNING` that
//! stamps its instance id and a lease (`lease_until`, unix seconds); a heartbeat extends the
//! lease of the jobs it holds. A running job whose lease has run out belonged to a process that
//! died: the next claim puts it back in the queue (or fails it after `max_attempts` claims, so a
//! job that kills its process cannot crash-loop the service). Every worker write is conditional
//! on `status = 'running' AND worker = <instance>`, so a worker that lost its job (cancelled, or
//! lease taken over) can never overwrite someone else's state.

use super::enum_name;
use super::job_types::{JobKind, JobStatus};
use crate::engine::{RunResult, ENGINE_VERSION};
use crate::input::Plan;
use rusqlite::{params, Connection, OptionalExtension, Row, Transaction, TransactionBehavior};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

/// Schema migrations, applied in order at start-up and recorded in `schema_migrations`.
/// Append new files here; never edit a released one.
const MIGRATIONS: &[(i64, &str, &str)] = &[
    (
        1,
        "0001_init",
        include_str!("../../migrations/0001_init.sql"),
    ),
    (
        2,
        "0002_start_probe",
        include_str!("../../migrations/0002_start_probe.sql"),
    ),
    // sweeps as parameter tables, executors (the section at the end of this file)
    (
        100,
        "0100_sweeps",
        include_str!("../../migrations/0100_sweeps.sql"),
    ),
    // one id sequence per document kind (measurements, models, studies)
    (
        200,
        "0200_document_ids",
        include_str!("../../migrations/0200_document_ids.sql"),
    ),
];

/// How long a writer waits for the lock before giving up (the engine never holds it).
const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// Idle connections kept for reuse.
const POOL_SIZE: usize = 8;

/// What can go wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("cannot create the database folder {path}: {source}")]
    CreateDir {
        path: String,
        source: std::io::Error,
    },
    #[error("database error: {0}")]
    Sql(#[from] rusqlite::Error),
    #[error("stored JSON is unreadable: {0}")]
    Json(#[from] serde_json::Error),
    #[error(
        "the database {path} uses journal mode `{mode}`, not WAL (is it on a network file system?)"
    )]
    NotWal { path: String, mode: String },
    #[error("the database {path} cannot be written ({reason}); check the file's and its folder's permissions and free space (SQLite needs to create {path}-wal and {path}-shm next to it)")]
    NotWritable { path: String, reason: String },
    #[error("the database {path} has schema version {found}, newer than this fraglam ({known}); run a newer fraglam")]
    NewerSchema {
        path: String,
        found: i64,
        known: i64,
    },
}

pub type Result<T> = std::result::Result<T, StoreError>;

impl StoreError {
    /// The disk (or the database's size limit) is full: SQLite rolled the write back.
    pub fn is_disk_full(&self) -> bool {
        match self {
            StoreError::Sql(rusqlite::Error::SqliteFailure(e, _)) => {
                e.code == rusqlite::ErrorCode::DiskFull
            }
            StoreError::CreateDir { source, .. } => source.raw_os_error() == Some(28),
            _ => false,
        }
    }
}

/// Cache key of a simulation: blake3 of the plan's canonical JSON and the engine version, so a
/// changed default or a new physics version never returns a stale result.
pub fn cache_key(plan: &Plan) -> String {
    let mut h = blake3::Hasher::new();
    h.update(plan.canonical_json().as_bytes());
    h.update(b"\0");
    h.update(ENGINE_VERSION.as_bytes());
    h.finalize().to_hex().to_string()
}

/// Job states as stored, in [`JobStatus::ALL`] order.
pub const STATUSES: [&str; 5] = [
    JobStatus::Queued.as_str(),
    JobStatus::Running.as_str(),
    JobStatus::Done.as_str(),
    JobStatus::Failed.as_str(),
    JobStatus::Cancelled.as_str(),
];

/// A job as stored (the handlers turn it into API JSON).
#[derive(Debug, Clone)]
pub struct JobRecord {
    pub id: i64,
    pub kind: JobKind,
    pub status: JobStatus,
    pub progress: f64,
    pub displacement_mm: Option<f64>,
    pub force_n: Option<f64>,
    /// The request as submitted (JSON text).
    pub payload: String,
    /// Result JSON text when done (simulations: from the cache; other kinds: their output).
    pub result: Option<String>,
    pub error: Option<String>,
    pub cached: bool,
    pub sweep_id: Option<i64>,
    pub test: Option<String>,
    pub attempts: i64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
}

/// Outcome of inserting a job.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Submitted {
    pub id: i64,
    /// Queued, or done when the result came from the cache.
    pub status: JobStatus,
    pub cached: bool,
}

/// A job handed to a worker.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: i64,
    /// The job's kind, or the stored word when this version does not know it (written by
    /// another version sharing the database): the worker fails such a job with a message.
    pub kind: std::result::Result<JobKind, String>,
    pub payload: String,
    pub attempts: i64,
}

/// A job whose lease ran out, as handled by [`Store::claim`].
#[derive(Debug, Clone)]
pub struct Expired {
    pub id: i64,
    /// Queued (will run again) or failed (too many attempts).
    pub status: JobStatus,
}

/// How a worker ends its job.
#[derive(Debug, Clone)]
pub enum Finish {
    /// Finished: `output` for non-simulation kinds, `cache_key` of the result for simulations.
    Done {
        output: Option<String>,
        cache_key: Option<String>,
        cached: bool,
    },
    Failed(String),
    Cancelled,
    /// Give the job back to the queue (the server is shutting down); not counted as an attempt.
    Requeue,
}

/// Result of a cancel request.
#[derive(Debug, Clone, PartialEq)]
pub enum CancelOutcome {
    Cancelled,
    NotFound,
    /// Already finished, with its status.
    AlreadyFinished(JobStatus),
}

/// Filters of `GET /api/jobs` (None = any).
#[derive(Debug, Clone, Default)]
pub struct JobFilter {
    pub status: Option<JobStatus>,
    pub kind: Option<JobKind>,
    pub test: Option<String>,
    pub sweep_id: Option<i64>,
    pub limit: i64,
    pub offset: i64,
}

/// Live state of a job for progress events.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgressRecord {
    pub status: JobStatus,
    pub progress: f64,
    pub displacement_mm: Option<f64>,
    pub force_n: Option<f64>,
    pub error: Option<String>,
}

/// A simulation to insert: the spec as submitted and its validated plan.
pub struct NewSimulation<'a> {
    pub spec: &'a serde_json::Value,
    pub plan: &'a Plan,
}

/// A sweep header.
#[derive(Debug, Clone)]
pub struct SweepRecord {
    pub id: i64,
    pub name: Option<String>,
    pub created_at: String,
    /// Counts by status, in [`STATUSES`] order.
    pub counts: [i64; 5],
}

/// One case of a sweep with its metrics JSON when done.
#[derive(Debug, Clone)]
pub struct CaseRecord {
    pub job_id: i64,
    pub n50: f64,
    pub cracks: String,
    pub adhesion: String,
    pub status: JobStatus,
    pub progress: f64,
    pub metrics: Option<String>,
    pub error: Option<String>,
}

/// One finished case's curve JSON.
#[derive(Debug, Clone)]
pub struct CurveRecord {
    pub job_id: i64,
    pub n50: f64,
    pub cracks: String,
    pub adhesion: String,
    pub curve: String,
    /// The result's `curve_end` JSON (None in results stored before it).
    pub curve_end: Option<String>,
}

/// A stored JSON document.
#[derive(Debug, Clone)]
pub struct Document {
    pub id: i64,
    pub kind: String,
    pub name: Option<String>,
    pub body: String,
    pub created_at: String,
    pub updated_at: String,
}

/// The store: a database path and a small pool of open connections (SQLite connections are
/// not shareable between threads; WAL lets readers and one writer work side by side).
pub struct Store {
    path: PathBuf,
    pool: Mutex<Vec<Connection>>,
}

fn connect(path: &Path) -> Result<Connection> {
    let c = Connection::open(path)?;
    c.busy_timeout(BUSY_TIMEOUT)?;
    let mode: String = c.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") {
        return Err(StoreError::NotWal {
            path: path.display().to_string(),
            mode,
        });
    }
    c.execute_batch("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;")?;
    Ok(c)
}

const JOB_COLUMNS: &str =
    "j.id, j.kind, j.status, j.progress, j.displacement_mm, j.force_n, j.payload, \
     j.error, j.cached, j.sweep_id, j.test, j.attempts, j.created_at, j.started_at, j.finished_at";

fn job_from_row(r: &Row, result: Option<String>) -> rusqlite::Result<JobRecord> {
    Ok(JobRecord {
        id: r.get(0)?,
        kind: r.get(1)?,
        status: r.get(2)?,
        progress: r.get(3)?,
        displacement_mm: r.get(4)?,
        force_n: r.get(5)?,
        payload: r.get(6)?,
        error: r.get(7)?,
        cached: r.get(8)?,
        sweep_id: r.get(9)?,
        test: r.get(10)?,
        attempts: r.get(11)?,
        created_at: r.get(12)?,
        started_at: r.get(13)?,
        finished_at: r.get(14)?,
        result,
    })
}

fn document_from_row(r: &Row) -> rusqlite::Result<Document> {
    Ok(Document {
        id: r.get(0)?,
        kind: r.get(1)?,
        name: r.get(2)?,
        body: r.get(3)?,
        created_at: r.get(4)?,
        updated_at: r.get(5)?,
    })
}

/// Insert one simulation job in an open transaction: done at once if its result is cached.
fn insert_simulation(
    tx: &Transaction,
    sim: &NewSimulation,
    sweep_id: Option<i64>,
) -> Result<Submitted> {
    let key = cache_key(sim.plan);
    let hit: bool = tx.query_row(
        "SELECT EXISTS (SELECT 1 FROM results WHERE cache_key = ?1)",
        [&key],
        |r| r.get(0),
    )?;
    let p = sim.plan;
    let (status, progress) = if hit {
        (JobStatus::Done, 1.0)
    } else {
        (JobStatus::Queued, 0.0)
    };
    tx.execute(
        "INSERT INTO jobs (kind, payload, status, progress, cache_key, cached, sweep_id, test, n50, cracks, adhesion,
                           started_at, finished_at)
         VALUES (?11, ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10,
                 CASE WHEN ?5 THEN strftime('%Y-%m-%dT%H:%M:%fZ', 'now') END,
                 CASE WHEN ?5 THEN strftime('%Y-%m-%dT%H:%M:%fZ', 'now') END)",
        params![
            sim.spec.to_string(),
            status,
            progress,
            key,
            hit,
            sweep_id,
            p.test.as_str(),
            p.n50,
            enum_name(&p.cracks),
            enum_name(&p.adhesion),
            JobKind::Simulation,
        ],
    )?;
    Ok(Submitted {
        id: tx.last_insert_rowid(),
        status,
        cached: hit,
    })
}

impl Store {
    /// Open (creating the file and its folder if missing) and bring the schema up to date.
    pub fn open(path: &Path) -> Result<Store> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::CreateDir {
                path: dir.display().to_string(),
                source,
            })?;
        }
        let store = Store {
            path: path.to_path_buf(),
            pool: Mutex::new(Vec::new()),
        };
        store.check_writable()?;
        store.migrate()?;
        store.probe_write()?;
        Ok(store)
    }

    /// Fail fast on a database file that exists but cannot be opened for writing.
    fn check_writable(&self) -> Result<()> {
        let not = |reason: String| StoreError::NotWritable {
            path: self.path.display().to_string(),
            reason,
        };
        if self.path.exists() {
            std::fs::OpenOptions::new()
                .write(true)
                .open(&self.path)
                .map_err(|e| not(e.to_string()))?;
        }
        Ok(())
    }

    /// A real committed write at start-up: a read-only database (or WAL file) fails here.
    fn probe_write(&self) -> Result<()> {
        let path = self.path.display().to_string();
        self.write(|tx| {
            tx.execute(
                "INSERT OR REPLACE INTO start_probe (id, started_at, instance) \
                 VALUES (1, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), ?1)",
                [std::process::id().to_string()],
            )?;
            Ok(())
        })
        .map_err(|e| match e {
            StoreError::Sql(s) => StoreError::NotWritable {
                path,
                reason: s.to_string(),
            },
            e => e,
        })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Run `f` on a pooled connection.
    fn with<T>(&self, f: impl FnOnce(&mut Connection) -> Result<T>) -> Result<T> {
        let pooled = self.pool.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut conn = match pooled {
            Some(c) => c,
            None => connect(&self.path)?,
        };
        let out = f(&mut conn);
        let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
        if pool.len() < POOL_SIZE {
            pool.push(conn);
        }
        out
    }

    /// Run `f` in a `BEGIN IMMEDIATE` transaction, committed if `f` succeeds.
    fn write<T>(&self, f: impl FnOnce(&Transaction) -> Result<T>) -> Result<T> {
        self.with(|c| {
            let tx = c.transaction_with_behavior(TransactionBehavior::Immediate)?;
            let v = f(&tx)?;
            tx.commit()?;
            Ok(v)
        })
    }

    /// Run `f` in a read transaction (one consistent snapshot for several queries).
    fn read<T>(&self, f: impl FnOnce(&Transaction) -> Result<T>) -> Result<T> {
        self.with(|c| {
            let tx = c.transaction_with_behavior(TransactionBehavior::Deferred)?;
            f(&tx)
        })
    }

    fn migrate(&self) -> Result<()> {
        let known = MIGRATIONS.last().map(|m| m.0).unwrap_or(0);
        let path = self.path.display().to_string();
        self.write(|tx| {
            tx.execute_batch(
                "CREATE TABLE IF NOT EXISTS schema_migrations (
                     version    INTEGER PRIMARY KEY,
                     name       TEXT NOT NULL,
                     applied_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')))",
            )?;
            let found: i64 = tx.query_row(
                "SELECT COALESCE(MAX(version), 0) FROM schema_migrations",
                [],
                |r| r.get(0),
            )?;
            if found > known {
                return Err(StoreError::NewerSchema { path, found, known });
            }
            for &(version, name, sql) in MIGRATIONS.iter().filter(|m| m.0 > found) {
                tx.execute_batch(sql)?;
                tx.execute(
                    "INSERT INTO schema_migrations (version, name) VALUES (?1, ?2)",
                    params![version, name],
                )?;
                tracing::info!(version, name, "applied migration");
            }
            Ok(())
        })
    }

    /// Applied schema versions, ascending.
    pub fn schema_versions(&self) -> Result<Vec<i64>> {
        self.with(|c| {
            let mut st = c.prepare("SELECT version FROM schema_migrations ORDER BY version")?;
            let v = st
                .query_map([], |r| r.get(0))?
                .collect::<rusqlite::Result<Vec<i64>>>()?;
            Ok(v)
        })
    }

    // ---- submitting ----

    /// Insert one simulation job (done at once, `cached`, if its result is stored).
    pub fn submit_simulation(&self, sim: &NewSimulation) -> Result<Submitted> {
        self.write(|tx| insert_simulation(tx, sim, None))
    }

    /// Insert a sweep and one simulation job per case, all or nothing.
    pub fn submit_sweep(
        &self,
        name: Option<&str>,
        grid: &serde_json::Value,
        cases: &[NewSimulation],
    ) -> Result<(i64, Vec<Submitted>)> {
        self.write(|tx| {
            tx.execute(
                "INSERT INTO sweeps (name, grid) VALUES (?1, ?2)",
                params![name, grid.to_string()],
            )?;
            let sweep_id = tx.last_insert_rowid();
            let jobs = cases
                .iter()
                .map(|c| insert_simulation(tx, c, Some(sweep_id)))
                .collect::<Result<Vec<_>>>()?;
            Ok((sweep_id, jobs))
        })
    }

    /// Queue a job of any kind with a JSON payload (the validation loop's comparisons and
    /// diagnoses); the worker dispatches on `kind` (see `worker::execute`).
    pub fn enqueue(&self, kind: JobKind, payload: &serde_json::Value) -> Result<i64> {
        self.write(|tx| {
            tx.execute(
                "INSERT INTO jobs (kind, payload) VALUES (?1, ?2)",
                params![kind, payload.to_string()],
            )?;
            Ok(tx.last_insert_rowid())
        })
    }

    // ---- reading jobs ----

    /// One job, with its result when done and `with_result` is set.
    pub fn job(&self, id: i64, with_result: bool) -> Result<Option<JobRecord>> {
        self.with(|c| {
            let sql = format!(
                "SELECT {JOB_COLUMNS}, CASE WHEN ?2 AND j.status = 'done' THEN COALESCE(j.output, r.result) END
                 FROM jobs j LEFT JOIN results r ON r.cache_key = j.cache_key WHERE j.id = ?1"
            );
            let row = c.query_row(&sql, params![id, with_result], |r| job_from_row(r, r.get(15)?)).optional()?;
            Ok(row)
        })
    }

    /// A page of jobs (newest first, without results) and the total matching the filter.
    pub fn list_jobs(&self, f: &JobFilter) -> Result<(Vec<JobRecord>, i64)> {
        const WHERE: &str = "(?1 IS NULL OR j.status = ?1) AND (?2 IS NULL OR j.kind = ?2)
             AND (?3 IS NULL OR j.test = ?3) AND (?4 IS NULL OR j.sweep_id = ?4)";
        self.read(|tx| {
            let p = params![f.status, f.kind, f.test, f.sweep_id, f.limit, f.offset];
            let total: i64 = tx.query_row(&format!("SELECT COUNT(*) FROM jobs j WHERE {WHERE}"), &p[..4], |r| r.get(0))?;
            let sql = format!("SELECT {JOB_COLUMNS} FROM jobs j WHERE {WHERE} ORDER BY j.id DESC LIMIT ?5 OFFSET ?6");
            let mut st = tx.prepare(&sql)?;
            let jobs = st.query_map(p, |r| job_from_row(r, None))?.collect::<rusqlite::Result<Vec<_>>>()?;
            Ok((jobs, total))
        })
    }

    /// Live state of a job (progress events).
    pub fn progress(&self, id: i64) -> Result<Option<ProgressRecord>> {
        self.with(|c| {
            let row = c
                .query_row("SELECT status, progress, displacement_mm, force_n, error FROM jobs WHERE id = ?1", [id], |r| {
                    Ok(ProgressRecord {
                        status: r.get(0)?,
                        progress: r.get(1)?,
                        displacement_mm: r.get(2)?,
                        force_n: r.get(3)?,
                        error: r.get(4)?,
                    })
                })
                .optional()?;
            Ok(row)
        })
    }

    // ---- cancelling ----

    /// Cancel a queued or running job (a running one stops at its worker's next check).
    pub fn cancel(&self, id: i64) -> Result<CancelOutcome> {
        self.write(|tx| {
            let n = tx.execute(
                "UPDATE jobs SET status = 'cancelled', lease_until = NULL, finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE id = ?1 AND status IN ('queued', 'running')",
                [id],
            )?;
            if n > 0 {
                return Ok(CancelOutcome::Cancelled);
            }
            let status: Option<JobStatus> = tx.query_row("SELECT status FROM jobs WHERE id = ?1", [id], |r| r.get(0)).optional()?;
            Ok(status.map_or(CancelOutcome::NotFound, CancelOutcome::AlreadyFinished))
        })
    }

    /// Cancel every unfinished job of a sweep; returns how many were cancelled, None if no sweep.
    pub fn cancel_sweep(&self, sweep_id: i64) -> Result<Option<Vec<i64>>> {
        self.write(|tx| {
            let exists: bool = tx.query_row("SELECT EXISTS (SELECT 1 FROM sweeps WHERE id = ?1)", [sweep_id], |r| r.get(0))?;
            if !exists {
                return Ok(None);
            }
            let mut st = tx.prepare(
                "UPDATE jobs SET status = 'cancelled', lease_until = NULL, finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE sweep_id = ?1 AND status IN ('queued', 'running') RETURNING id",
            )?;
            let ids = st.query_map([sweep_id], |r| r.get(0))?.collect::<rusqlite::Result<Vec<i64>>>()?;
            Ok(Some(ids))
        })
    }

    // ---- the worker side ----

    /// Re-queue jobs whose lease ran out (failing those claimed `max_attempts` times), then claim
    /// the oldest queued job for `worker` with a lease of `lease_s` seconds.
    pub fn claim(
        &self,
        worker: &str,
        lease_s: f64,
        max_attempts: i64,
    ) -> Result<(Option<Claimed>, Vec<Expired>)> {
        self.write(|tx| {
            let mut st = tx.prepare(
                "UPDATE jobs SET
                     status = CASE WHEN attempts >= ?1 THEN 'failed' ELSE 'queued' END,
                     error = CASE WHEN attempts >= ?1
                         THEN 'abandoned: the process running it died ' || attempts || ' times' END,
                     finished_at = CASE WHEN attempts >= ?1 THEN strftime('%Y-%m-%dT%H:%M:%fZ', 'now') END,
                     progress = CASE WHEN attempts >= ?1 THEN progress ELSE 0 END,
                     worker = NULL, lease_until = NULL
                 WHERE status = 'running' AND lease_until < unixepoch('subsec')
                 RETURNING id, status",
            )?;
            let expired = st
                .query_map([max_attempts], |r| Ok(Expired { id: r.get(0)?, status: r.get(1)? }))?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            let claimed = tx
                .query_row(
                    "UPDATE jobs SET status = 'running', worker = ?1, lease_until = unixepoch('subsec') + ?2,
                         attempts = attempts + 1, progress = 0, displacement_mm = NULL, force_n = NULL, error = NULL,
                         started_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                     WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1)
                     RETURNING id, kind, payload, attempts",
                    params![worker, lease_s],
                    |r| {
                        let kind: String = r.get(1)?;
                        let kind = JobKind::parse(&kind).ok_or(kind);
                        Ok(Claimed { id: r.get(0)?, kind, payload: r.get(2)?, attempts: r.get(3)? })
                    },
                )
                .optional()?;
            Ok((claimed, expired))
        })
    }

    /// Give every job `worker` still holds back to the queue (a stopping server whose workers did
    /// not finish in time); their late writes are then refused like any lost job's. Returns ids.
    pub fn requeue_held(&self, worker: &str) -> Result<Vec<i64>> {
        self.write(|tx| {
            let mut st = tx.prepare(
                "UPDATE jobs SET status = 'queued', worker = NULL, lease_until = NULL, progress = 0,
                     displacement_mm = NULL, force_n = NULL, attempts = MAX(attempts - 1, 0)
                 WHERE status = 'running' AND worker = ?1 RETURNING id",
            )?;
            let ids = st
                .query_map([worker], |r| r.get(0))?
                .collect::<rusqlite::Result<Vec<i64>>>()?;
            Ok(ids)
        })
    }

    /// Extend the leases of every job `worker` holds; returns the ids it still holds.
    pub fn heartbeat(&self, worker: &str, lease_s: f64) -> Result<Vec<i64>> {
        self.write(|tx| {
            let mut st = tx.prepare(
                "UPDATE jobs SET lease_until = unixepoch('subsec') + ?2 WHERE status = 'running' AND worker = ?1 RETURNING id",
            )?;
            let ids = st.query_map(params![worker, lease_s], |r| r.get(0))?.collect::<rusqlite::Result<Vec<i64>>>()?;
            Ok(ids)
        })
    }

    /// Record progress; false if the job is no longer this worker's (cancelled or taken over).
    pub fn set_progress(
        &self,
        id: i64,
        worker: &str,
        fraction: f64,
        displacement_mm: f64,
        force_n: f64,
    ) -> Result<bool> {
        // NaN cannot be stored as REAL; a diverging run reports it as no value
        let finite = |v: f64| v.is_finite().then_some(v);
        self.write(|tx| {
            let n = tx.execute(
                "UPDATE jobs SET progress = ?3, displacement_mm = ?4, force_n = ?5
                 WHERE id = ?1 AND worker = ?2 AND status = 'running'",
                params![
                    id,
                    worker,
                    fraction.clamp(0.0, 1.0),
                    finite(displacement_mm),
                    finite(force_n)
                ],
            )?;
            Ok(n > 0)
        })
    }

    /// End a job held by `worker`; false (nothing written) if it is no longer this worker's.
    pub fn finish(&self, id: i64, worker: &str, how: &Finish) -> Result<bool> {
        const HELD: &str = "WHERE id = ?1 AND worker = ?2 AND status = 'running'";
        self.write(|tx| {
            let n = match how {
                Finish::Done { output, cache_key, cached } => tx.execute(
                    &format!(
                        "UPDATE jobs SET status = 'done', progress = 1, output = ?3, cache_key = COALESCE(?4, cache_key),
                             cached = ?5, lease_until = NULL, finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') {HELD}"
                    ),
                    params![id, worker, output, cache_key, cached],
                )?,
                Finish::Failed(error) => tx.execute(
                    &format!(
                        "UPDATE jobs SET status = 'failed', error = ?3, lease_until = NULL,
                             finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') {HELD}"
                    ),
                    params![id, worker, error],
                )?,
                Finish::Cancelled => tx.execute(
                    &format!(
                        "UPDATE jobs SET status = 'cancelled', lease_until = NULL,
                             finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') {HELD}"
                    ),
                    params![id, worker],
                )?,
                Finish::Requeue => tx.execute(
                    &format!(
                        "UPDATE jobs SET status = 'queued', worker = NULL, lease_until = NULL, progress = 0,
                             displacement_mm = NULL, force_n = NULL, attempts = MAX(attempts - 1, 0) {HELD}"
                    ),
                    params![id, worker],
                )?,
            };
            Ok(n > 0)
        })
    }

    // ---- the result cache ----

    /// The stored result of a simulation, by cache key.
    pub fn cached_result(&self, key: &str) -> Result<Option<RunResult>> {
        let text: Option<String> = self.with(|c| {
            Ok(c.query_row(
                "SELECT result FROM results WHERE cache_key = ?1",
                [key],
                |r| r.get(0),
            )
            .optional()?)
        })?;
        Ok(match text {
            Some(t) => Some(serde_json::from_str(&t)?),
            None => None,
        })
    }

    /// Store a simulation result under its cache key (first writer wins; results are deterministic).
    pub fn put_result(&self, key: &str, result: &RunResult) -> Result<()> {
        let text = serde_json::to_string(result)?;
        self.write(|tx| {
            tx.execute(
                "INSERT OR IGNORE INTO results (cache_key, engine_version, result) VALUES (?1, ?2, ?3)",
                params![key, result.engine_version, text],
            )?;
            Ok(())
        })
    }

    // ---- sweeps ----

    /// Sweeps, newest first, with counts by status.
    pub fn list_sweeps(&self, limit: i64, offset: i64) -> Result<Vec<SweepRecord>> {
        self.with(|c| {
            let sql = format!("{SWEEP_SELECT} GROUP BY s.id ORDER BY s.id DESC LIMIT ?1 OFFSET ?2");
            let mut st = c.prepare(&sql)?;
            let rows = st
                .query_map(params![limit, offset], sweep_from_row)?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })
    }

    /// One sweep with its cases (in submission order, metrics JSON of finished cases).
    pub fn sweep(&self, id: i64) -> Result<Option<(SweepRecord, Vec<CaseRecord>)>> {
        self.read(|tx| {
            let sql = format!("{SWEEP_SELECT} WHERE s.id = ?1 GROUP BY s.id");
            let Some(sweep) = tx.query_row(&sql, [id], sweep_from_row).optional()? else {
                return Ok(None);
            };
            let mut st = tx.prepare(
                "SELECT j.id, j.n50, j.cracks, j.adhesion, j.status, j.progress,
                        CASE WHEN j.status = 'done' THEN json_extract(r.result, '$.metrics') END, j.error
                 FROM jobs j LEFT JOIN results r ON r.cache_key = j.cache_key
                 WHERE j.sweep_id = ?1 ORDER BY j.id",
            )?;
            let cases = st
                .query_map([id], |r| {
                    Ok(CaseRecord {
                        job_id: r.get(0)?,
                        n50: r.get(1)?,
                        cracks: r.get(2)?,
                        adhesion: r.get(3)?,
                        status: r.get(4)?,
                        progress: r.get(5)?,
                        metrics: r.get(6)?,
                        error: r.get(7)?,
                    })
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(Some((sweep, cases)))
        })
    }

    /// Curves (JSON of `RunResult::curve`) of a sweep's finished cases; None if no sweep.
    pub fn sweep_curves(&self, id: i64) -> Result<Option<Vec<CurveRecord>>> {
        self.read(|tx| {
            let exists: bool = tx.query_row(
                "SELECT EXISTS (SELECT 1 FROM sweeps WHERE id = ?1)",
                [id],
                |r| r.get(0),
            )?;
            if !exists {
                return Ok(None);
            }
            let mut st = tx.prepare(
                "SELECT j.id, j.n50, j.cracks, j.adhesion, json_extract(r.result, '$.curve'),
                        json_extract(r.result, '$.curve_end')
                 FROM jobs j JOIN results r ON r.cache_key = j.cache_key
                 WHERE j.sweep_id = ?1 AND j.status = 'done' ORDER BY j.id",
            )?;
            let rows = st
                .query_map([id], |r| {
                    Ok(CurveRecord {
                        job_id: r.get(0)?,
                        n50: r.get(1)?,
                        cracks: r.get(2)?,
                        adhesion: r.get(3)?,
                        curve: r.get(4)?,
                        curve_end: r.get(5)?,
                    })
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(Some(rows))
        })
    }

    // ---- documents (measurements, models, studies: the validation loop's records) ----

    /// Store a JSON document of a kind; returns its id, the next in that kind's own sequence
    /// (migrations/0200_document_ids.sql; the write lock makes MAX + 1 safe).
    pub fn insert_document(
        &self,
        kind: &str,
        name: Option<&str>,
        body: &serde_json::Value,
    ) -> Result<i64> {
        self.write(|tx| {
            let id: i64 = tx.query_row(
                "SELECT COALESCE(MAX(kind_id), 0) + 1 FROM documents WHERE kind = ?1",
                params![kind],
                |r| r.get(0),
            )?;
            tx.execute(
                "INSERT INTO documents (kind, kind_id, name, body) VALUES (?1, ?2, ?3, ?4)",
                params![kind, id, name, body.to_string()],
            )?;
            Ok(id)
        })
    }

    /// Replace a document's body; false if there is no such document of that kind.
    pub fn update_document(&self, kind: &str, id: i64, body: &serde_json::Value) -> Result<bool> {
        self.write(|tx| {
            let n = tx.execute(
                "UPDATE documents SET body = ?3, updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE kind_id = ?1 AND kind = ?2",
                params![id, kind, body.to_string()],
            )?;
            Ok(n > 0)
        })
    }

    /// One document of a kind.
    pub fn document(&self, kind: &str, id: i64) -> Result<Option<Document>> {
        self.with(|c| {
            let d = c
                .query_row(
                    "SELECT kind_id, kind, name, body, created_at, updated_at FROM documents WHERE kind_id = ?1 AND kind = ?2",
                    params![id, kind],
                    document_from_row,
                )
                .optional()?;
            Ok(d)
        })
    }

    /// Documents of a kind, newest first.
    pub fn list_documents(&self, kind: &str, limit: i64, offset: i64) -> Result<Vec<Document>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT kind_id, kind, name, body, created_at, updated_at FROM documents WHERE kind = ?1
                 ORDER BY kind_id DESC LIMIT ?2 OFFSET ?3",
            )?;
            let rows = st
                .query_map(params![kind, limit, offset], document_from_row)?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })
    }
}

const SWEEP_SELECT: &str = "SELECT s.id, s.name, s.created_at,
        COALESCE(SUM(j.status = 'queued'), 0), COALESCE(SUM(j.status = 'running'), 0), COALESCE(SUM(j.status = 'done'), 0),
        COALESCE(SUM(j.status = 'failed'), 0), COALESCE(SUM(j.status = 'cancelled'), 0)
     FROM sweeps s LEFT JOIN jobs j ON j.sweep_id = s.id";

fn sweep_from_row(r: &Row) -> rusqlite::Result<SweepRecord> {
    Ok(SweepRecord {
        id: r.get(0)?,
        name: r.get(1)?,
        created_at: r.get(2)?,
        counts: [r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?, r.get(7)?],
    })
}

// ==== Sweeps as parameter tables, seed ensembles and executors (migrations/0100_sweeps.sql) ====
// Kept apart from the core queue above: a sweep's cases carry their varied fields, label and
// ensemble group in `sweep_cases`; a Slurm sweep's jobs are held by the pseudo-worker
// `slurm:sweep-<id>` (status 'running', no lease, so no local worker claims them and no lease
// expiry re-queues them) and finished through the ordinary conditional `finish`.

/// One case of a sweep to insert: the simulation and its coordinates.
pub struct NewSweepCase<'a> {
    pub sim: NewSimulation<'a>,
    pub label: &'a str,
    pub group: &'a str,
    /// JSON object: varied field path -> value.
    pub params: &'a serde_json::Value,
    pub seed: u64,
}

/// A case's coordinates as stored.
#[derive(Debug, Clone)]
pub struct CaseInfo {
    pub job_id: i64,
    pub index: i64,
    pub label: String,
    pub group: String,
    /// JSON object text.
    pub params: String,
    pub seed: i64,
    /// The test kind of the case (`ut`, `tct`, `mtct`).
    pub test: String,
}

/// A Slurm array of a sweep.
#[derive(Debug, Clone)]
pub struct SlurmArrayRecord {
    pub slurm_job_id: String,
    pub dir: String,
    pub state: String,
}

/// The pseudo-worker that holds the jobs of a Slurm sweep.
pub fn slurm_worker(sweep_id: i64) -> String {
    format!("slurm:sweep-{sweep_id}")
}

impl Store {
    /// Insert a sweep, one simulation job and one `sweep_cases` row per case, all or nothing.
    /// With `executor = "slurm"` the jobs not answered from the cache are held for the Slurm
    /// watcher at once (see the section header). Returns the sweep id, each case's job, and
    /// the ids of the held jobs.
    pub fn submit_sweep_cases(
        &self,
        name: Option<&str>,
        request: &serde_json::Value,
        executor: &str,
        cases: &[NewSweepCase],
    ) -> Result<(i64, Vec<Submitted>, Vec<i64>)> {
        self.write(|tx| {
            tx.execute(
                "INSERT INTO sweeps (name, grid, executor) VALUES (?1, ?2, ?3)",
                params![name, request.to_string(), executor],
            )?;
            let sweep_id = tx.last_insert_rowid();
            let mut jobs = Vec::with_capacity(cases.len());
            for (k, c) in cases.iter().enumerate() {
                let sub = insert_simulation(tx, &c.sim, Some(sweep_id))?;
                tx.execute(
                    "INSERT INTO sweep_cases (job_id, sweep_id, case_index, label, group_label, params, seed)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                    params![sub.id, sweep_id, k as i64, c.label, c.group, c.params.to_string(), c.seed as i64],
                )?;
                jobs.push(sub);
            }
            let held = if executor == "slurm" {
                hold_queued(tx, sweep_id)?
            } else {
                vec![]
            };
            Ok((sweep_id, jobs, held))
        })
    }

    /// Re-queue the failed and cancelled cases of a sweep (local), or hold them for a new
    /// Slurm array; a case whose result is meanwhile in the cache is done at once. Returns the
    /// ids of the jobs to run (queued or held) and how many came from the cache; None if no sweep.
    pub fn resubmit_sweep(&self, sweep_id: i64) -> Result<Option<(Vec<i64>, usize)>> {
        self.write(|tx| {
            let executor: Option<String> = tx
                .query_row("SELECT executor FROM sweeps WHERE id = ?1", [sweep_id], |r| r.get(0))
                .optional()?;
            let Some(executor) = executor else { return Ok(None) };
            let cached = tx.execute(
                "UPDATE jobs SET status = 'done', progress = 1, cached = 1, error = NULL, worker = NULL, lease_until = NULL,
                     finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE sweep_id = ?1 AND status IN ('failed', 'cancelled')
                   AND cache_key IN (SELECT cache_key FROM results)",
                [sweep_id],
            )?;
            tx.execute(
                "UPDATE jobs SET status = 'queued', progress = 0, error = NULL, worker = NULL, lease_until = NULL,
                     displacement_mm = NULL, force_n = NULL, attempts = 0, started_at = NULL, finished_at = NULL
                 WHERE sweep_id = ?1 AND status IN ('failed', 'cancelled')",
                [sweep_id],
            )?;
            let ids = if executor == "slurm" {
                hold_queued(tx, sweep_id)?
            } else {
                let mut st = tx.prepare("SELECT id FROM jobs WHERE sweep_id = ?1 AND status = 'queued' ORDER BY id")?;
                let ids = st.query_map([sweep_id], |r| r.get(0))?.collect::<rusqlite::Result<Vec<i64>>>()?;
                ids
            };
            Ok(Some((ids, cached)))
        })
    }

    /// The executor of a sweep (None if no sweep).
    pub fn sweep_executor(&self, sweep_id: i64) -> Result<Option<String>> {
        self.with(|c| {
            Ok(c.query_row(
                "SELECT executor FROM sweeps WHERE id = ?1",
                [sweep_id],
                |r| r.get(0),
            )
            .optional()?)
        })
    }

    /// The request a sweep was submitted with (JSON text).
    pub fn sweep_request(&self, sweep_id: i64) -> Result<Option<String>> {
        self.with(|c| {
            Ok(
                c.query_row("SELECT grid FROM sweeps WHERE id = ?1", [sweep_id], |r| {
                    r.get(0)
                })
                .optional()?,
            )
        })
    }

    /// The coordinates of a sweep's cases, in job order (empty for sweeps stored before 0100).
    pub fn sweep_case_info(&self, sweep_id: i64) -> Result<Vec<CaseInfo>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT sc.job_id, sc.case_index, sc.label, sc.group_label, sc.params, sc.seed, COALESCE(j.test, '')
                 FROM sweep_cases sc JOIN jobs j ON j.id = sc.job_id WHERE sc.sweep_id = ?1 ORDER BY sc.job_id",
            )?;
            let rows = st
                .query_map([sweep_id], |r| {
                    Ok(CaseInfo {
                        job_id: r.get(0)?,
                        index: r.get(1)?,
                        label: r.get(2)?,
                        group: r.get(3)?,
                        params: r.get(4)?,
                        seed: r.get(5)?,
                        test: r.get(6)?,
                    })
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })
    }

    /// The jobs (id, spec payload, case index) a Slurm sweep's watcher holds, in case order.
    pub fn held_slurm_jobs(&self, sweep_id: i64) -> Result<Vec<(i64, String, i64)>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT j.id, j.payload, COALESCE(sc.case_index, j.id) FROM jobs j
                 LEFT JOIN sweep_cases sc ON sc.job_id = j.id
                 WHERE j.sweep_id = ?1 AND j.status = 'running' AND j.worker = ?2 ORDER BY 3",
            )?;
            let rows = st
                .query_map(params![sweep_id, slurm_worker(sweep_id)], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?))
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })
    }

    /// Sweeps with cases held for a Slurm watcher (after a restart: watchers to start again).
    pub fn sweeps_with_held_slurm_jobs(&self) -> Result<Vec<i64>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT DISTINCT sweep_id FROM jobs
                 WHERE status = 'running' AND worker = 'slurm:sweep-' || sweep_id ORDER BY sweep_id",
            )?;
            let ids = st.query_map([], |r| r.get(0))?.collect::<rusqlite::Result<Vec<i64>>>()?;
            Ok(ids)
        })
    }

    /// Record a submitted Slurm array of a sweep.
    pub fn record_slurm_array(&self, sweep_id: i64, slurm_job_id: &str, dir: &str) -> Result<()> {
        self.write(|tx| {
            tx.execute(
                "INSERT INTO slurm_arrays (sweep_id, slurm_job_id, dir) VALUES (?1, ?2, ?3)",
                params![sweep_id, slurm_job_id, dir],
            )?;
            Ok(())
        })
    }

    /// Mark a sweep's active arrays `finished` or `cancelled`; returns the Slurm job ids changed.
    pub fn close_slurm_arrays(&self, sweep_id: i64, state: &str) -> Result<Vec<String>> {
        self.write(|tx| {
            let mut st = tx.prepare(
                "UPDATE slurm_arrays SET state = ?2 WHERE sweep_id = ?1 AND state = 'active' RETURNING slurm_job_id",
            )?;
            let ids = st.query_map(params![sweep_id, state], |r| r.get(0))?.collect::<rusqlite::Result<Vec<String>>>()?;
            Ok(ids)
        })
    }

    /// The Slurm arrays of a sweep, oldest first.
    pub fn slurm_arrays(&self, sweep_id: i64) -> Result<Vec<SlurmArrayRecord>> {
        self.with(|c| {
            let mut st = c.prepare(
                "SELECT slurm_job_id, dir, state FROM slurm_arrays WHERE sweep_id = ?1 ORDER BY id",
            )?;
            let rows = st
                .query_map([sweep_id], |r| {
                    Ok(SlurmArrayRecord {
                        slurm_job_id: r.get(0)?,
                        dir: r.get(1)?,
                        state: r.get(2)?,
                    })
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })
    }
}

/// Hold a sweep's queued jobs for its Slurm watcher; returns their ids.
fn hold_queued(tx: &Transaction, sweep_id: i64) -> Result<Vec<i64>> {
    let mut st = tx.prepare(
        "UPDATE jobs SET status = 'running', worker = ?2, lease_until = NULL, attempts = attempts + 1,
             progress = 0, started_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
         WHERE sweep_id = ?1 AND status = 'queued' RETURNING id",
    )?;
    let mut ids = st
        .query_map(params![sweep_id, slurm_worker(sweep_id)], |r| r.get(0))?
        .collect::<rusqlite::Result<Vec<i64>>>()?;
    ids.sort_unstable();
    Ok(ids)
}

#[cfg(test)]
mod sweep_section_tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn slurm_cases_are_held_from_local_workers_and_resubmitted_only_when_missing() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("t.db")).unwrap();
        let specs = [
            json!({"test": "mtct", "seed": 1}),
            json!({"test": "mtct", "seed": 2}),
        ];
        let plans: Vec<Plan> = specs
            .iter()
            .map(|v| crate::input::parse_spec(v).unwrap())
            .collect();
        let params = json!({"seed": 1});
        let cases: Vec<NewSweepCase> = specs
            .iter()
            .zip(&plans)
            .map(|(spec, plan)| NewSweepCase {
                sim: NewSimulation { spec, plan },
                label: "seed 1",
                group: "mtct",
                params: &params,
                seed: plan.seed,
            })
            .collect();
        let (sid, jobs, held) = s
            .submit_sweep_cases(None, &json!({}), "slurm", &cases)
            .unwrap();
        assert_eq!(held, jobs.iter().map(|j| j.id).collect::<Vec<_>>());
        // a local worker finds nothing to claim, and nothing expires
        let (claimed, expired) = s.claim("local", 0.0, 3).unwrap();
        assert!(claimed.is_none() && expired.is_empty());
        assert_eq!(s.held_slurm_jobs(sid).unwrap().len(), 2);
        assert_eq!(s.sweeps_with_held_slurm_jobs().unwrap(), [sid]);
        let w = slurm_worker(sid);
        assert!(s
            .finish(
                held[0],
                &w,
                &Finish::Failed("Slurm task 1_0 ended FAILED".into())
            )
            .unwrap());
        assert!(s
            .finish(
                held[1],
                &w,
                &Finish::Failed("Slurm task 1_1 ended FAILED".into())
            )
            .unwrap());
        // the first case's result arrives by other means: resubmission holds only the second
        let r = crate::engine::run(&plans[0], &mut crate::engine::Silent).unwrap();
        s.put_result(&cache_key(&plans[0]), &r).unwrap();
        let (ids, cached) = s.resubmit_sweep(sid).unwrap().unwrap();
        assert_eq!((ids, cached), (vec![held[1]], 1));
        assert_eq!(
            s.job(held[0], false).unwrap().unwrap().status,
            JobStatus::Done
        );
        assert_eq!(
            s.job(held[1], false).unwrap().unwrap().status,
            JobStatus::Running
        );
        let info = s.sweep_case_info(sid).unwrap();
        assert_eq!(
            (info[1].index, info[1].seed, info[1].test.as_str()),
            (1, 2, "mtct")
        );
        assert!(s.resubmit_sweep(sid + 1).unwrap().is_none());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn store() -> (tempfile::TempDir, Store) {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(&dir.path().join("sub/t.db")).unwrap();
        (dir, s)
    }

    #[test]
    fn migrations_apply_once_and_folder_is_created() {
        let (dir, s) = store();
        assert_eq!(s.schema_versions().unwrap(), vec![1, 2, 100, 200]);
        drop(s);
        let s = Store::open(&dir.path().join("sub/t.db")).unwrap();
        assert_eq!(s.schema_versions().unwrap(), vec![1, 2, 100, 200]);
    }

    /// Migration 200 on a database written before it: documents of three kinds shared one id
    /// sequence; they keep their ids, and new ones continue each kind's own sequence.
    #[test]
    fn document_ids_per_kind_keep_the_stored_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.db");
        {
            let c = Connection::open(&path).unwrap();
            c.execute_batch(
                "CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY, name TEXT NOT NULL,
                     applied_at TEXT NOT NULL DEFAULT 'x');",
            )
            .unwrap();
            for &(v, name, sql) in MIGRATIONS.iter().filter(|m| m.0 < 200) {
                c.execute_batch(sql).unwrap();
                c.execute(
                    "INSERT INTO schema_migrations (version, name) VALUES (?1, ?2)",
                    params![v, name],
                )
                .unwrap();
            }
            // the shared sequence: measurement 1, model 2, study 3, measurement 4
            for (kind, n) in [
                ("measurement", 1),
                ("model", 2),
                ("study", 3),
                ("measurement", 4),
            ] {
                c.execute(
                    "INSERT INTO documents (id, kind, name, body) VALUES (?1, ?2, ?3, ?4)",
                    params![n, kind, format!("{kind}{n}"), format!("{{\"n\":{n}}}")],
                )
                .unwrap();
            }
        }
        let s = Store::open(&path).unwrap();
        for (kind, n) in [
            ("measurement", 1),
            ("model", 2),
            ("study", 3),
            ("measurement", 4),
        ] {
            let d = s.document(kind, n).unwrap().unwrap();
            assert_eq!(
                (d.id, d.name.as_deref()),
                (n, Some(format!("{kind}{n}").as_str()))
            );
        }
        assert!(
            s.document("model", 1).unwrap().is_none(),
            "ids are per kind"
        );
        // new documents: the next id of their own kind
        assert_eq!(s.insert_document("model", None, &json!({})).unwrap(), 3);
        assert_eq!(s.insert_document("study", None, &json!({})).unwrap(), 4);
        assert_eq!(
            s.insert_document("measurement", None, &json!({})).unwrap(),
            5
        );
        assert_eq!(
            s.insert_document("comparison_set", None, &json!({}))
                .unwrap(),
            1
        );
        assert!(s.update_document("model", 3, &json!({"v": 2})).unwrap());
        assert_eq!(s.document("model", 3).unwrap().unwrap().body, r#"{"v":2}"#);
        assert_eq!(s.document("study", 3).unwrap().unwrap().body, r#"{"n":3}"#);
        let ids: Vec<i64> = s
            .list_documents("measurement", 10, 0)
            .unwrap()
            .iter()
            .map(|d| d.id)
            .collect();
        assert_eq!(ids, vec![5, 4, 1]);
        drop(s);
        // restart: applied once, sequences continue
        let s = Store::open(&path).unwrap();
        assert_eq!(s.schema_versions().unwrap(), vec![1, 2, 100, 200]);
        assert_eq!(s.insert_document("model", None, &json!({})).unwrap(), 4);
    }

    #[test]
    fn claim_lease_expiry_and_conditional_writes() {
        let (_d, s) = store();
        let spec = json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3});
        let plan = crate::input::parse_spec(&spec).unwrap();
        let sub = s
            .submit_simulation(&NewSimulation {
                spec: &spec,
                plan: &plan,
            })
            .unwrap();
        assert_eq!((sub.status, sub.cached), (JobStatus::Queued, false));
        let (c, _) = s.claim("a", 0.05, 3).unwrap();
        assert_eq!(c.unwrap().id, sub.id);
        assert!(
            s.claim("b", 30.0, 3).unwrap().0.is_none(),
            "a held job must not be claimed twice"
        );
        std::thread::sleep(Duration::from_millis(120));
        // a's lease ran out: b gets the job back and a can no longer write
        let (c, expired) = s.claim("b", 30.0, 3).unwrap();
        assert_eq!(expired.len(), 1);
        assert_eq!(expired[0].status, JobStatus::Queued);
        assert_eq!(c.unwrap().attempts, 2);
        assert!(!s.set_progress(sub.id, "a", 0.5, 1.0, 1.0).unwrap());
        assert!(s.set_progress(sub.id, "b", 0.5, 1.0, 1.0).unwrap());
        assert!(!s.finish(sub.id, "a", &Finish::Failed("x".into())).unwrap());
        assert_eq!(s.heartbeat("b", 30.0).unwrap(), vec![sub.id]);
        assert_eq!(
            s.job(sub.id, false).unwrap().unwrap().status,
            JobStatus::Running
        );
    }

    #[test]
    fn crash_looping_job_fails_after_max_attempts() {
        let (_d, s) = store();
        let id = s
            .enqueue(JobKind::Simulation, &json!({"test": "ut"}))
            .unwrap();
        for _ in 0..2 {
            assert!(s.claim("w", 0.0, 2).unwrap().0.is_some());
            std::thread::sleep(Duration::from_millis(20));
        }
        let (c, expired) = s.claim("w", 0.0, 2).unwrap();
        assert!(c.is_none());
        assert_eq!(expired[0].status, JobStatus::Failed);
        let j = s.job(id, false).unwrap().unwrap();
        assert_eq!(j.status, JobStatus::Failed);
        assert!(j.error.unwrap().contains("died 2 times"));
    }
}
