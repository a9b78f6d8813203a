//! Pluggable physical effects the paper's model leaves out (physics-spec section 7).
//!
//! Contract: an effect is coarse-grained. `setup` is called once after the specimen is built and
//! before loading; it may change law parameters, remove or weaken bonds, or switch on contacts.
//! `step` is called once per time step after all bond and contact forces are summed; it may only
//! add forces. Per-pair laws stay in the hot loop as enums; effects never run per contact.
//!
//! Adding an effect: write one file in this folder implementing [`Effect`], and add one row to
//! [`registry::REGISTRY`]. The row feeds spec validation, `GET /api/effects`, the diagnosis
//! candidates and the page's form.

pub mod adhesion_loss;
pub mod edge_debond;
pub mod glass_contact;
pub mod pvb_rate;
pub mod registry;
pub mod temperature;

pub use registry::{registry, EffectInfo, ParamInfo};

use crate::engine::world::World;
use crate::spec::{EffectPlan, Plan};

/// What an effect may read while setting up.
pub struct EffectContext<'a> {
    pub plan: &'a Plan,
    /// Nominal strain rate of the test, 1/s (grip speed / gauge length).
    pub strain_rate_s: f64,
}

/// A physical effect added to the baseline model.
pub trait Effect: Send + Sync {
    /// Called once after the specimen is built, before loading.
    fn setup(&self, world: &mut World, ctx: &EffectContext);
    /// Called once per step after forces are summed; may only add forces.
    fn step(&self, _world: &mut World) {}
}

/// Build the effect objects of a plan (names were resolved at validation).
pub fn build_effects(plans: &[EffectPlan]) -> Vec<Box<dyn Effect>> {
    plans
        .iter()
        .filter_map(|p| {
            registry()
                .iter()
                .find(|r| r.name == p.name)
                .map(|r| (r.build)(p))
        })
        .collect()
}
