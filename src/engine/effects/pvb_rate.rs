//! `pvb_rate`: rate-dependent PVB as one Maxwell branch in parallel with the calibrated
//! (quasi-static, 0.01 1/s) soft bond - a one-term Prony series at bond level
//! (physics-spec section 7.1, standard recursion, exact for piecewise-linear elongation):
//!
//!   T = T_soft(u) + h,   h_{n+1} = exp(-dt/tau) h_n + g k A (1 - exp(-dt/tau)) / (dt/tau) du
//!
//! with g = `branch_ratio` (branch stiffness over the calibrated stiffness) and tau = `tau_s`.
//! Evidence for strong rate sensitivity: Hooper et al. 2012; Del Linz et al. 2016; Zhang 2015.

use super::{Effect, EffectContext, EffectInfo, ParamInfo};
use crate::engine::world::World;

pub const INFO: EffectInfo = EffectInfo {
    name: "pvb_rate",
    description: "Rate-dependent PVB: a Maxwell branch (stiffness branch_ratio x calibrated, relaxation time tau_s) in parallel with every PVB soft bond.",
    params: &[
        ParamInfo {
            name: "branch_ratio",
            unit: "1",
            description: "stiffness of the viscous branch relative to the calibrated soft-bond stiffness",
            default: 1.0,
            min: 0.0,
            max: 50.0,
            fit: true,
        },
        ParamInfo {
            name: "tau_s",
            unit: "s",
            description: "relaxation time of the branch",
            default: 0.05,
            min: 1e-4,
            max: 100.0,
            fit: false,
        },
    ],
    literature: "Hooper, Blackman & Dear (2012) J Mater Sci 47:3564; Del Linz et al. (2016) Exp Mech 56:1501",
    build: |p| Box::new(PvbRate { branch_ratio: p.get("branch_ratio"), tau_s: p.get("tau_s") }),
};

pub struct PvbRate {
    pub branch_ratio: f64,
    pub tau_s: f64,
}

impl Effect for PvbRate {
    fn setup(&self, world: &mut World, _ctx: &EffectContext) {
        world.set_pvb_maxwell(self.branch_ratio, self.tau_s);
    }
}
