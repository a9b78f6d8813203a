//! Pure analysis of results: curve metrics (`metrics.rs`). No I/O, no engine state.

pub mod metrics;
