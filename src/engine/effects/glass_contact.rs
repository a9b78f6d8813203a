//! `glass_contact`: compression-only contact between glass fragments (physics-spec section 7.4;
//! the paper disabled it). Normal stiffness is `stiffness_factor` times the hexagonal-lattice
//! contact stiffness (lower than intact glass to represent crack-face roughness), with Coulomb
//! friction `friction` and no tension.

use super::{Effect, EffectContext, EffectInfo, ParamInfo};
use crate::engine::world::World;

pub const INFO: EffectInfo = EffectInfo {
    name: "glass_contact",
    description: "Compressive glass-glass contact across cracks (no tension), stiffness a fraction of the lattice stiffness, Coulomb friction.",
    params: &[
        ParamInfo {
            name: "stiffness_factor",
            unit: "1",
            description: "contact normal stiffness relative to the glass lattice stiffness",
            default: 0.1,
            min: 1e-4,
            max: 1.0,
            fit: true,
        },
        ParamInfo {
            name: "friction",
            unit: "1",
            description: "glass-glass friction coefficient",
            default: 0.7,
            min: 0.0,
            max: 2.0,
            fit: false,
        },
    ],
    literature: "Wang et al. (2022) CGC8 section 3.2 (disabled there); physics-spec 7.4",
    build: |p| Box::new(GlassContact { stiffness_factor: p.get("stiffness_factor"), friction: p.get("friction") }),
};

pub struct GlassContact {
    pub stiffness_factor: f64,
    pub friction: f64,
}

impl Effect for GlassContact {
    fn setup(&self, world: &mut World, _ctx: &EffectContext) {
        world.enable_glass_contact(self.stiffness_factor, self.friction);
    }
}
