//! `tct`: through-crack tension (paper section 2.2): 125 x 40 mm, 5 / 1.34 / 5 mm, one aligned
//! crack in each sheet at `crack_x_mm` (default mid-length); left glass ends clamped, right ends
//! pulled at 0.2 m/s.

use super::{laminate, Specimen};
use crate::engine::config::Plan;
use crate::engine::packing::cache::PackingCache;
use crate::engine::EngineError;

pub fn build(
    plan: &Plan,
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<Specimen, EngineError> {
    let c = plan.crack_x_mm;
    laminate::build(plan, [vec![c], vec![c]], packings, cancelled)
}
