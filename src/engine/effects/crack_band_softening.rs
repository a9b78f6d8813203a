//! `crack_band_softening`: a softer PVB band over each glass crack. When the glass breaks, the
//! interlayer right over the crack is pulled and partly debonded at once, so it starts the test
//! pre-stretched and damaged (stress whitening, micro-voids) and carries less than virgin PVB.
//! Model: every PVB-PVB soft bond whose midpoint lies within `band_mm` (along the specimen) of a
//! crack in either glass sheet has its stiffness (normal, shear, bending) and strength multiplied
//! by `factor`. Expected effect: a lower initial stiffness of the fractured laminate and an earlier
//! yield; no effect away from cracks. (This file is the worked example of docs/custom-effect.md.)

use crate::engine::effects::{Effect, EffectContext, EffectInfo, ParamInfo};
use crate::engine::world::World;

pub const INFO: EffectInfo = EffectInfo {
    name: "crack_band_softening",
    description: "Softer, damaged PVB over each glass crack: soft-bond stiffness and strength times factor within band_mm of a crack.",
    params: &[
        ParamInfo {
            name: "factor",
            unit: "1",
            description: "multiplier on PVB stiffness and strength inside the band",
            default: 0.5,
            min: 0.05,
            max: 1.0,
            fit: true,
        },
        ParamInfo {
            name: "band_mm",
            unit: "mm",
            description: "half-width of the softened band on each side of a crack",
            default: 1.0,
            min: 0.0,
            max: 10.0,
            fit: false,
        },
    ],
    literature: "Del Linz et al. (2017) Int J Solids Struct 106-107 (PVB stretched and whitened over cracks in TCT); tutorial example",
    build: |p| Box::new(CrackBandSoftening { factor: p.get("factor"), band_mm: p.get("band_mm") }),
};

pub struct CrackBandSoftening {
    pub factor: f64,
    pub band_mm: f64,
}

impl Effect for CrackBandSoftening {
    fn setup(&self, world: &mut World, _ctx: &EffectContext) {
        // crack positions only (the specimen ends are listed too, at 0 and `length`)
        let cracks: Vec<f64> = world
            .cracks
            .iter()
            .map(|c| c.1)
            .filter(|&x| x > 1e-9 && x < world.length - 1e-9)
            .collect();
        for b in world.bonds.soft.clone() {
            let c = world.bonds.core[b];
            let mid_x = 0.5 * (world.p.x[c.i as usize] + world.p.x[c.j as usize]);
            if cracks.iter().any(|&x| (mid_x - x).abs() < self.band_mm) {
                world.bonds.core[b].kn_a *= self.factor;
                let e = &mut world.bonds.ext[b];
                e.ks_a *= self.factor;
                e.kn_i *= self.factor;
                e.ten *= self.factor;
                e.coh *= self.factor;
            }
        }
    }
}
