//! fraglam: a 2D bonded-particle DEM of fractured laminated glass (Wang et al. 2022, CGC8,
//! DOI 10.47982/cgc.8.451), a local job service around it, and a validation loop.
//!
//! # Layout
//! - [`spec`]: the job payload (JSON DTO) and its validation into a typed [`spec::Plan`].
//! - [`engine`]: the pure DEM - world, bond and contact laws, packing, scenarios, effects, run.
//! - [`analysis`]: pure curve metrics, comparison with measurements, diagnosis.
//! - [`service`]: `fraglam serve` - axum routes, SQLite store (queue, result cache), worker threads.
// the OpenAPI document is one large json! literal
#![recursion_limit = "512"]

pub mod analysis;
pub mod engine;
pub mod service;
pub mod spec;
