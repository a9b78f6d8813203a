//! Pure analysis of results: curve metrics (re-exported from `engine::metrics`, since every run's
//! result carries them), measurements (`measurement.rs`),
//! model ensembles over packing seeds (`ensemble.rs`), comparison with a model (`compare.rs`),
//! statistics (`stats.rs`), uncertain inputs (`inputs.rs`), default search windows
//! (`bounds.rs`), parameter intervals (`intervals.rs`), the diagnosis of missing effects or wrong
//! inputs (`diagnose.rs`), its verdict (`verdict.rs`) and the discriminating measurement
//! (`discriminate.rs`), the initial modulus against its fitting window (`modulus.rs`) and the
//! shear-lag reference (`shear_lag.rs`). No I/O, no engine state: simulations go through the caller's closure.

pub mod bounds;
pub mod compare;
pub mod diagnose;
pub mod discriminate;
pub mod ensemble;
pub mod inputs;
pub mod intervals;
pub mod measurement;
pub use crate::engine::metrics;
pub mod modulus;
pub mod null;
pub mod shear_lag;
pub mod stats;
pub mod verdict;
