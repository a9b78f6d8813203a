//! Unbonded interactions: the linear frictional contact law (`linear.rs`) and the Verlet
//! neighbour list that finds candidate pairs (`neighbor.rs`).

pub mod linear;
pub mod neighbor;
