//! The validation loop's stored records: measurements, models (a named set of enabled effects,
//! optionally derived from a parent model) and studies (measurements plus the model versions
//! tried on them). Stored as documents of the kinds below; read and written through
//! [`load`], [`put`] and [`update`], which both the routes and the analysis jobs use.

use super::error::ApiError;
use super::store::Store;
use crate::analysis::ensemble::{EnsembleOptions, DEFAULT_SEEDS};
use crate::input::EffectSpec;
use serde::{Deserialize, Serialize};

/// Document kinds.
pub const MEASUREMENT: &str = "measurement";
pub const MODEL: &str = "model";
pub const STUDY: &str = "study";

/// A model: a named set of enabled effects (a version of the physics).
#[derive(Debug, Clone, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ModelDoc {
    pub name: String,
    pub effects: Vec<EffectSpec>,
    /// The model this one was derived from (its earlier version), if any.
    pub parent: Option<i64>,
    /// How it was made, e.g. "from diagnosis 12: edge_debond".
    pub origin: Option<String>,
}

/// One model version tried in a study, with the comparison job that scores it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VersionDoc {
    pub model_id: i64,
    pub comparison_id: i64,
}

/// A study: measurements, the model versions tried on them in order, its diagnoses, and its model
/// ensemble (packing seeds per prediction, first seed) that its comparisons and diagnoses use.
/// Studies stored before the ensemble existed read back with the default one (3 seeds from 1).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyDoc {
    pub name: String,
    pub measurements: Vec<i64>,
    pub versions: Vec<VersionDoc>,
    pub diagnoses: Vec<i64>,
    /// Packing seeds per prediction (1..=16); absent: the default.
    #[serde(default)]
    pub seeds: Option<usize>,
    /// First packing seed of the model ensemble; absent: 1.
    #[serde(default)]
    pub first_seed: Option<u64>,
}

impl StudyDoc {
    /// The study's ensemble (defaults for a study stored without one).
    pub fn ensemble(&self) -> EnsembleOptions {
        EnsembleOptions {
            seeds: self.seeds.unwrap_or(DEFAULT_SEEDS),
            first_seed: self.first_seed.unwrap_or(1),
        }
    }
}

/// A stored document of `kind` (404 if there is none).
pub fn load<T: for<'de> Deserialize<'de>>(
    store: &Store,
    kind: &str,
    id: i64,
) -> Result<T, ApiError> {
    let d = store
        .document(kind, id)?
        .ok_or_else(|| ApiError::not_found(kind, id))?;
    serde_json::from_str(&d.body)
        .map_err(|e| ApiError::internal(format!("{kind} {id}: stored body unreadable: {e}")))
}

/// Store a new document; returns its id.
pub fn put<T: Serialize>(store: &Store, kind: &str, name: &str, doc: &T) -> Result<i64, ApiError> {
    let v = serde_json::to_value(doc).map_err(|e| ApiError::internal(e.to_string()))?;
    Ok(store.insert_document(kind, Some(name), &v)?)
}

/// Replace a document's body (404 if there is none).
pub fn update<T: Serialize>(store: &Store, kind: &str, id: i64, doc: &T) -> Result<(), ApiError> {
    let v = serde_json::to_value(doc).map_err(|e| ApiError::internal(e.to_string()))?;
    if store.update_document(kind, id, &v)? {
        Ok(())
    } else {
        Err(ApiError::not_found(kind, id))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A study body stored before the ensemble fields existed reads back with the default
    /// ensemble; one with them keeps them through a write and a read.
    #[test]
    fn study_ensemble_defaults_and_round_trips() {
        let old: StudyDoc = serde_json::from_str(
            r#"{"name": "s", "measurements": [1], "versions": [], "diagnoses": []}"#,
        )
        .unwrap();
        let e = old.ensemble();
        assert_eq!((e.seeds, e.first_seed), (DEFAULT_SEEDS, 1));
        let mut s = old;
        s.seeds = Some(5);
        s.first_seed = Some(7);
        let back: StudyDoc = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        let e = back.ensemble();
        assert_eq!((e.seeds, e.first_seed), (5, 7));
    }
}
