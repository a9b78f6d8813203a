//! Particle packings: regular hexagonal blocks for glass (`hex.rs`) and seeded expansive
//! (radius-growth) packings for PVB (`expansive.rs`), and a caller-owned memo of the latter
//! (`cache.rs`), and the map of a packing onto another interlayer thickness (`mapped.rs`).

pub mod cache;
pub mod expansive;
pub mod hex;
pub mod mapped;
