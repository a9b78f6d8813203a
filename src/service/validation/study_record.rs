//! A study as stored: the loop's [`StudyDoc`] plus its model ensemble (packing seeds per
//! prediction, first seed). Kept beside the document rather than inside it so the record type of
//! `service::records` stays unchanged; every route and job of the loop reads and writes studies
//! through this type, so the ensemble is never dropped on an update. Studies stored before the
//! field existed read back with the default ensemble (3 seeds from seed 1).

use super::super::error::ApiError;
use super::super::records::{load, update, StudyDoc, STUDY};
use super::super::store::Store;
use crate::analysis::ensemble::{EnsembleOptions, DEFAULT_SEEDS};
use serde::{Deserialize, Serialize};

/// A stored study with its ensemble.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyRecord {
    #[serde(flatten)]
    pub doc: StudyDoc,
    /// Packing seeds per prediction of this study's comparisons and diagnoses (1..=16).
    #[serde(default)]
    pub seeds: Option<usize>,
    /// First packing seed of the model ensemble.
    #[serde(default)]
    pub first_seed: Option<u64>,
}

impl StudyRecord {
    /// The study's ensemble (defaults for a study stored without one).
    pub fn ensemble(&self) -> EnsembleOptions {
        EnsembleOptions {
            seeds: self.seeds.unwrap_or(DEFAULT_SEEDS),
            first_seed: self.first_seed.unwrap_or(1),
        }
    }
}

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
pub fn load_study(store: &Store, sid: i64) -> Result<StudyRecord, ApiError> {
    load(store, STUDY, sid)
}

/// Replace a study's record.
pub fn update_study(store: &Store, sid: i64, s: &StudyRecord) -> Result<(), ApiError> {
    update(store, STUDY, sid, s)
}
