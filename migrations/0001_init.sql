-- fraglam schema 1: the job queue, the simulation result cache, sweeps, and free-form documents.
-- Applied once at start-up by src/service/store.rs (tracked in schema_migrations); never edit a
-- released migration, add 0002_*.sql instead. Times are RFC 3339 UTC text; leases are unix seconds.

CREATE TABLE sweeps (
    id          INTEGER PRIMARY KEY,
    name        TEXT,
    grid        TEXT NOT NULL,                 -- the sweep request as submitted (JSON)
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

-- One row per distinct simulation: the cache. Simulation jobs point here by cache_key.
CREATE TABLE results (
    cache_key       TEXT PRIMARY KEY,          -- blake3(plan canonical JSON + engine version)
    engine_version  TEXT NOT NULL,
    result          TEXT NOT NULL,             -- RunResult JSON
    created_at      TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE jobs (
    id              INTEGER PRIMARY KEY,
    kind            TEXT NOT NULL,             -- 'simulation', 'comparison', 'diagnosis', ...
    payload         TEXT NOT NULL,             -- the request as submitted (JSON); a spec for simulations
    status          TEXT NOT NULL DEFAULT 'queued'
                    CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    progress        REAL NOT NULL DEFAULT 0,   -- 0..1
    displacement_mm REAL,                      -- last reported grip displacement
    force_n         REAL,                      -- last reported grip force
    cache_key       TEXT,                      -- simulations: key of their row in results
    cached          INTEGER NOT NULL DEFAULT 0,-- 1 if the result was reused rather than computed
    output          TEXT,                      -- other kinds: their result JSON
    error           TEXT,                      -- why a job failed
    sweep_id        INTEGER REFERENCES sweeps(id),
    test            TEXT,                      -- resolved case coordinates of simulations,
    n50             REAL,                      -- for filters and sweep aggregation
    cracks          TEXT,
    adhesion        TEXT,
    worker          TEXT,                      -- server instance holding the lease
    lease_until     REAL,                      -- unix seconds; past = the holder died
    attempts        INTEGER NOT NULL DEFAULT 0,-- claims so far (crash-loop guard)
    created_at      TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    started_at      TEXT,
    finished_at     TEXT
);
CREATE INDEX jobs_by_status ON jobs (status, id);
CREATE INDEX jobs_by_sweep ON jobs (sweep_id, id);
CREATE INDEX jobs_by_cache_key ON jobs (cache_key);

-- JSON documents by kind (measurements, models, studies of the validation loop).
CREATE TABLE documents (
    id          INTEGER PRIMARY KEY,
    kind        TEXT NOT NULL,
    name        TEXT,
    body        TEXT NOT NULL,
    created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    updated_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE INDEX documents_by_kind ON documents (kind, id);
