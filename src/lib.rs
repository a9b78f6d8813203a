//! fraglam: a 2D bonded-particle DEM of fractured laminated glass (Wang et al. 2022, CGC8,
//! DOI 10.47982/cgc.8.451), a local job service around it, and a validation loop.
//!
//! # Layout
//! - [`spec`]: the job payload (JSON DTO) and its validation into a typed [`spec::Plan`].
//! - [`engine`]: the pure DEM - world, bond and contact laws, packing, scenarios, effects, run.
//! - [`analysis`]: pure curve metrics, comparison with measurements, diagnosis.
//! - `service` (binary side): axum routes, SQLite store, worker pool.

pub mod analysis;
pub mod engine;
pub mod spec;
