//! `mtct`: multi-fragment TCT (paper section 3). The crack layout of both sheets, equally spaced
//! from N50 or at explicit positions, is `crack_layout` (our conventions: docs/physics.md, MTCT
//! conventions; README, Modelling conventions).

use super::{crack_layout, laminate, Specimen};
use crate::engine::config::Plan;
use crate::engine::packing::cache::PackingCache;
use crate::engine::EngineError;

/// Crack positions (mm from the left end) of the bottom and top sheets.
pub fn crack_positions(plan: &Plan) -> [Vec<f64>; 2] {
    crack_layout::of_plan(plan)
}

pub fn build(
    plan: &Plan,
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<Specimen, EngineError> {
    laminate::build(plan, crack_positions(plan), packings, cancelled)
}
