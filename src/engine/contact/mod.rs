//! Unbonded interactions: the linear frictional contact law (`linear.rs`), the Verlet neighbour
//! list that finds candidate pairs (`neighbor.rs`) and its drift-corrected rebuild test
//! (`drift.rs`).

pub mod drift;
pub mod linear;
pub mod neighbor;
