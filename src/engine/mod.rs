//! The pure, synchronous, deterministic DEM engine: no tokio, axum, rusqlite, files or network.
//! The CLI, the service and the tests all call [`run`].

pub mod bond;
pub mod config;
pub mod contact;
pub mod effects;
pub mod metrics;
pub mod observe;
pub mod packing;
pub mod result;
pub mod rng;
mod run;
pub mod scenario;
pub mod world;

pub use observe::{Recorder, Silent};
pub use packing::cache::PackingCache;
pub use result::RunResult;
pub use run::{run, run_with, MAX_STEPS};

/// Version of the physics: part of every cache key. Bump the suffix when results change.
pub const ENGINE_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+physics.5");

/// Why a run did not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error("cancelled")]
    Cancelled,
    #[error("unstable time step: dt_s = {dt_s:.3e} s exceeds the stable step {critical_s:.3e} s (lower dt_s or omit it)")]
    UnstableTimestep { dt_s: f64, critical_s: f64 },
    #[error("the run would need {steps} steps (limit {limit}); raise mass_scale, lower displacement_mm or use resolution \"coarse\"")]
    TooManySteps { steps: u64, limit: u64 },
    #[error("the simulation diverged at step {step} ({what}); lower dt_safety or raise damping")]
    Diverged { step: u64, what: String },
    #[error("invalid specimen: {0}")]
    Invalid(String),
}
