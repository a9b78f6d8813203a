//! Particle packings: regular hexagonal blocks for glass (`hex.rs`) and seeded expansive
//! (radius-growth) packings for PVB (`expansive.rs`).

pub mod expansive;
pub mod hex;
