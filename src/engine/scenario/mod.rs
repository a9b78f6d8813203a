//! Scenarios: a validated plan becomes a world plus the rule that turns grip force and
//! displacement into stress and strain.

pub mod crack_layout;
pub mod elastic_probe;
pub mod glass_wall;
pub mod interface_probe;
pub mod laminate;
pub mod materials;
pub mod mtct;
pub mod strip;
pub mod tct;
pub mod ut;

use crate::engine::config::{Plan, TestKind};
use crate::engine::packing::cache::PackingCache;
use crate::engine::world::World;
use crate::engine::EngineError;

/// How a scenario measures stress and strain.
#[derive(Debug, Clone, Copy)]
pub enum Measure {
    /// Equivalent stress F / (b t_i), nominal strain displacement / L0.
    Laminate { l0: f64, b: f64, t_i: f64 },
    /// True stress F w0 / (w^2 t), true strain ln((L0 + u) / L0); w measured at mid-gauge.
    Ut {
        l0: f64,
        t: f64,
        w0: f64,
        x_left: f64,
        band: f64,
    },
}

impl Measure {
    pub fn strain(&self, disp: f64) -> f64 {
        match *self {
            Measure::Laminate { l0, .. } => disp / l0,
            Measure::Ut { l0, .. } => ((l0 + disp) / l0).ln(),
        }
    }

    pub fn stress(&self, w: &World, force: f64) -> f64 {
        match *self {
            Measure::Laminate { b, t_i, .. } => force / (b * t_i),
            Measure::Ut {
                l0,
                t,
                w0,
                x_left,
                band,
            } => {
                // a torn strip has no width at mid-gauge: the floor keeps the stress finite (and
                // the force is then near zero anyway)
                let wc = ut::mid_width(w, x_left, l0, band).max(band);
                force * w0 / (wc * wc * t)
            }
        }
    }
}

/// A built specimen.
pub struct Specimen {
    pub world: World,
    pub measure: Measure,
    pub pvb_porosity: f64,
    pub pvb_coordination: f64,
}

/// Build the specimen of a plan. `cancelled` is polled during the long parts of the set-up
/// (packing sweeps); a cancelled build returns `EngineError::Cancelled`.
pub fn build(plan: &Plan, cancelled: &dyn Fn() -> bool) -> Result<Specimen, EngineError> {
    build_cached(plan, &PackingCache::disabled(), cancelled)
}

/// `build`, with the laminates' PVB packing taken from (or stored in) `packings`: the same
/// specimen bit for bit (`packing/cache.rs`: the key is every input of the packing). The UT
/// strip, whose packing is a small part of its cost, packs afresh.
pub fn build_cached(
    plan: &Plan,
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<Specimen, EngineError> {
    match plan.test {
        TestKind::Ut => ut::build(plan, cancelled),
        TestKind::Tct => tct::build(plan, packings, cancelled),
        TestKind::Mtct => mtct::build(plan, packings, cancelled),
    }
}
