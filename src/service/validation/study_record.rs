//! A study as stored ([`StudyDoc`], with its model ensemble): loading, replacing, and checking a
//! requested ensemble before anything is stored. Every route and job of the loop reads and writes
//! studies through these, so the ensemble is never dropped on an update.

use super::super::error::ApiError;
use super::super::records::{load, update, StudyDoc, STUDY};
use super::super::store::Store;
use crate::analysis::ensemble::{EnsembleOptions, DEFAULT_SEEDS};

/// Check a requested ensemble; the error names the field (nothing is stored before this passes).
pub fn check_ensemble(seeds: Option<usize>, first_seed: Option<u64>) -> Result<(), ApiError> {
    let e = EnsembleOptions {
        seeds: seeds.unwrap_or(DEFAULT_SEEDS),
        first_seed: first_seed.unwrap_or(1),
    };
    e.validate()
        .map_err(|(field, message)| ApiError::invalid(field, message))
}

/// Load a study (404 if there is none).
pub fn load_study(store: &Store, sid: i64) -> Result<StudyDoc, ApiError> {
    load(store, STUDY, sid)
}

/// Replace a study's record.
pub fn update_study(store: &Store, sid: i64, s: &StudyDoc) -> Result<(), ApiError> {
    update(store, STUDY, sid, s)
}
