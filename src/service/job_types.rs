//! The two enums of a stored job: its [`JobStatus`] (the queue's state machine) and its
//! [`JobKind`] (which body runs it, dispatched by `match` in `worker::execute`). Both are stored
//! as text (the `jobs.status` CHECK constraint of migrations/0001_init.sql lists the statuses;
//! a test below keeps the two in step) and serialised in the API as the same lowercase words.
//!
//! State machine: `queued -> running -> done | failed | cancelled`; `running -> queued` when a
//! lease runs out or the server stops; `queued -> cancelled`; a cached simulation is inserted
//! `done`.

use rusqlite::types::{FromSql, FromSqlError, FromSqlResult, ToSql, ToSqlOutput, ValueRef};
use serde::{Deserialize, Serialize};

/// Where a job is in the queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl JobStatus {
    /// Every status, in the order of the API's `counts` objects.
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Done,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    /// The stored and serialised word.
    pub const fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Done => "done",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    /// The status named `s`, if any.
    pub fn parse(s: &str) -> Option<JobStatus> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// Finished for good (done, failed or cancelled): nothing will change it any more.
    pub const fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Done | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

/// What a job runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum JobKind {
    /// One engine run; payload = the spec JSON, result in the cache.
    Simulation,
    /// A model against measurements (`service::analysis_jobs::run_comparison`).
    Comparison,
    /// The missing-effect search (`service::analysis_jobs::run_diagnosis`).
    Diagnosis,
}

impl JobKind {
    pub const ALL: [JobKind; 3] = [JobKind::Simulation, JobKind::Comparison, JobKind::Diagnosis];

    /// The stored and serialised word.
    pub const fn as_str(self) -> &'static str {
        match self {
            JobKind::Simulation => "simulation",
            JobKind::Comparison => "comparison",
            JobKind::Diagnosis => "diagnosis",
        }
    }

    /// The kind named `s`, if any.
    pub fn parse(s: &str) -> Option<JobKind> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

impl std::fmt::Display for JobStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for JobKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A stored word that is not one of the enum's: a database written by another version.
fn unknown(what: &str, s: &str) -> FromSqlError {
    FromSqlError::Other(format!("unknown job {what} `{s}` in the database").into())
}

impl ToSql for JobStatus {
    fn to_sql(&self) -> rusqlite::Result<ToSqlOutput<'_>> {
        Ok(ToSqlOutput::from(self.as_str()))
    }
}

impl FromSql for JobStatus {
    fn column_result(v: ValueRef<'_>) -> FromSqlResult<Self> {
        let s = v.as_str()?;
        JobStatus::parse(s).ok_or_else(|| unknown("status", s))
    }
}

impl ToSql for JobKind {
    fn to_sql(&self) -> rusqlite::Result<ToSqlOutput<'_>> {
        Ok(ToSqlOutput::from(self.as_str()))
    }
}

impl FromSql for JobKind {
    fn column_result(v: ValueRef<'_>) -> FromSqlResult<Self> {
        let s = v.as_str()?;
        JobKind::parse(s).ok_or_else(|| unknown("kind", s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_words_match_the_schema_and_serde() {
        let schema = include_str!("../../migrations/0001_init.sql");
        let check = schema
            .split("CHECK (status IN (")
            .nth(1)
            .and_then(|r| r.split("))").next())
            .expect("status CHECK in 0001_init.sql");
        let words: Vec<&str> = check
            .split(',')
            .map(|w| w.trim().trim_matches('\''))
            .collect();
        assert_eq!(words, JobStatus::ALL.map(JobStatus::as_str));
        for s in JobStatus::ALL {
            assert_eq!(serde_json::to_value(s).unwrap(), s.as_str());
            assert_eq!(JobStatus::parse(s.as_str()), Some(s));
        }
        for k in JobKind::ALL {
            assert_eq!(serde_json::to_value(k).unwrap(), k.as_str());
            assert_eq!(JobKind::parse(k.as_str()), Some(k));
        }
        assert_eq!(JobStatus::parse("finished"), None);
    }
}
