//! First-order shear-lag estimate of the MTCT initial modulus (fractured laminate in tension),
//! in the spirit of the shear-coupling models of Galuppi & Royer-Carfagni (glass plies as axial
//! members coupled by interlayer shear, e.g. Eng. Struct. 38 (2012) 53-67, and their
//! tension-stiffening work on fractured laminated glass); the derivation below is ours.
//!
//! Per unit width (b = 1): glass plies 1 (bottom) and 2 (top) of axial stiffness A_g = E_g h_g,
//! displacements u1, u2; interlayer of thickness t, membrane stiffness A_p = E_p t, mid-plane
//! displacement w, each half sheared uniformly and bonded to its ply by the interface (shear
//! stiffness per area k_i, Table 2's 30 N/mm^3 for calibrated adhesion, infinite for shared
//! nodes): shear flow on ply k, q_k = k_s (w - u_k) with the half-layer and the interface in
//! series, k_s = 1 / (t / (2 G) + 1 / k_i) (= 2 G / t for a perfect bond). Equilibrium:
//!   A_g u1'' + k_s (w - u1) = 0,   A_g u2'' + k_s (w - u2) = 0,   A_p w'' = k_s (2w - u1 - u2)
//! Modes: d = u2 - u1 with d'' = mu^2 d, mu^2 = k_s / A_g; s = w - (u1 + u2)/2 with
//! s'' = lambda^2 s, lambda^2 = k_s (2 / A_p + 1 / A_g); the force
//! N = A_g (u1' + u2') + A_p w' is constant. A ply is free (A_g u' = 0) at its cracks. Both sheets are cracked with
//! spacing l (fragment length, l = 50 / sqrt(N50) mm, the MTCT convention); the estimate is the
//! periodic-cell response, sigma = N / t over the interlayer section (stress over b t_i), and
//! the strain is the mean strain (the 125 mm gauge holds whole cells).
//!
//! Aligned cracks (both plies cracked at x = 0, l; u1 = u2 = u, d = 0): s = S sinh(lambda (x -
//! l/2)), s' = w' = N / A_p at the cracks, so with T = tanh(lambda l / 2)
//!   eps = N [2 T / (A_p lambda l) + 1 / (2 A_g)] / (1 + A_p / (2 A_g))
//! Rigid glass (A_g -> inf, lambda^2 = 2 k_s / (E_p t)): E0 = E_p (lambda l / 2) coth(lambda l / 2)
//! (-> E_p for lambda l -> 0: bare PVB; -> l sqrt(k_s E_p / (2 t)) for long fragments).
//!
//! Offset cracks (top ply cracked at x = 0, bottom at a = l/2, alternating): the point symmetry
//! of the segment [0, a] (rotation by pi with ply swap) gives d = D cosh(mu (x - a/2)),
//! s = S sinh(lambda (x - a/2)); the mirror symmetry about the top crack gives w(0) = u1(0);
//! the top crack gives u2'(0) = 0. Solving for S (T_l = tanh(lambda a/2), T_m = tanh(mu a/2)):
//!   S sinh(lambda a / 2) = N T_l / [A_p lambda + (2 A_g + A_p) mu T_l T_m]
//!   eps = N / (2 A_g + A_p) [1 + 4 A_g S sinh(lambda a / 2) / (N a)]
//! Rigid glass: E0 = E_p (lambda a / 2) coth(lambda a / 2) + k_s a^2 / (2 t), i.e. the membrane
//! term of cracks every a plus the lap-joint shear of each overlap (k_s / 2 = the through-thickness
//! shear stiffness per area, G / t for a perfect bond).
//! Long fragments (l -> inf) give the intact laminate, (2 A_g + A_p) / t, in both layouts.
//!
//! **Validity** (docs/fidelity.md, section 7): the membrane kinematics needs a decay length
//! 1 / lambda long against t; with PVB's constants lambda t = 2 sqrt(G / E) ~ 1.2 (perfect bond),
//! so at an aligned crack the strain is a 2D field at the crack corners, which the membrane
//! misses: the plane-stress continuum of the same layer (`continuum`, finite elements) is 1.8x
//! stiffer at an aligned crack (N50 10, Table 2 interface), and the lap shear of the offset
//! layout, a uniform field, is what the 1D model gets right. `continuum` is therefore the
//! reference the DEM converges to; the shear lag stays as the closed-form first-order estimate.
//!
//! `mtct_reference` evaluates both layouts for an MTCT plan with the packing's measured elastic
//! constants (`PACKING_CONSTANTS`: `fraglam packing-constants --resolution R --seeds 3`,
//! docs/fidelity.md section 1; E and G are exactly linear in the soft-bond modulus E*, so they
//! are scaled by E* / 8 MPa; `tests/fidelity.rs` re-measures them and fails when the table is
//! stale). The table holds only the default micro-parameters (kratio 14,
//! porosity 0.16, moment factor 1, the resolution's radii); other packings get no reference
//! rather than a wrong one (measure them with `fraglam packing-constants`).

pub mod continuum;

use crate::input::{Cracks, GlassModel, Plan, Resolution};
use serde::Serialize;

/// Inputs of the estimate (mm, MPa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearLagInputs {
    /// Fragment length (crack spacing in each sheet), mm.
    pub fragment_mm: f64,
    /// Interlayer thickness t_i, mm.
    pub interlayer_mm: f64,
    /// Thickness of one glass ply, mm.
    pub glass_mm: f64,
    /// Glass modulus, MPa; `f64::INFINITY` for rigid glass.
    pub glass_young_mpa: f64,
    /// Interlayer Young's modulus (membrane), MPa.
    pub pvb_young_mpa: f64,
    /// Interface shear stiffness per area, N/mm^3 (`f64::INFINITY`: perfect bond).
    pub interface_ks_n_mm3: f64,
}

impl ShearLagInputs {
    /// Geometry and glass modulus of an MTCT plan, with the interlayer modulus `pvb_young_mpa`
    /// (e.g. the packing's measured E); `rigid` glass as the rigid-glass model.
    pub fn from_plan(plan: &Plan, pvb_young_mpa: f64, rigid: bool) -> ShearLagInputs {
        ShearLagInputs {
            fragment_mm: plan.fragment_length_mm(),
            interlayer_mm: plan.interlayer_mm,
            glass_mm: plan.glass_mm,
            glass_young_mpa: if rigid {
                f64::INFINITY
            } else {
                plan.glass.young_mpa
            },
            pvb_young_mpa,
            interface_ks_n_mm3: match plan.adhesion {
                crate::input::Adhesion::Calibrated => plan.interface.ks_n_mm3,
                // the pin adds 1 % of the interlayer's compliance: no separation
                crate::input::Adhesion::SharedNodes => f64::INFINITY,
            },
        }
    }

    /// Shear stiffness per area of one half-layer and its interface in series,
    /// k_s = 1 / (t / (2 G) + 1 / k_i), N/mm^3.
    pub fn half_layer_shear_n_mm3(&self, g_mpa: f64) -> f64 {
        1.0 / (0.5 * self.interlayer_mm / g_mpa + 1.0 / self.interface_ks_n_mm3)
    }
}

/// Measured constants of one default packing: E and G at E* = 8 MPa (3 seeds, mean).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackingConstants {
    pub resolution: Resolution,
    /// PVB radii, mm.
    pub r_min_mm: f64,
    pub r_max_mm: f64,
    pub e_mpa: f64,
    pub g_mpa: f64,
}

/// `fraglam packing-constants --resolution coarse|paper --seeds 3` (2026-12-15, defaults).
pub const PACKING_CONSTANTS: [PackingConstants; 2] = [
    PackingConstants {
        resolution: Resolution::Coarse,
        r_min_mm: 0.15,
        r_max_mm: 0.195,
        e_mpa: 4.93,
        g_mpa: 1.79,
    },
    PackingConstants {
        resolution: Resolution::Paper,
        r_min_mm: 0.10,
        r_max_mm: 0.13,
        e_mpa: 4.73,
        g_mpa: 1.76,
    },
];

/// Soft-bond modulus E* of the measured packings, MPa.
const MEASURED_EMOD_MPA: f64 = 8.0;

/// The interlayer's (E, G) in MPa for `plan`, if its packing is one of `PACKING_CONSTANTS`
/// (E* may differ: the constants scale with it).
pub fn packing_constants_mpa(plan: &Plan) -> Option<(f64, f64)> {
    let p = &plan.pvb;
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
    let defaults = same(p.kratio, 14.0) && same(p.porosity, 0.16) && same(p.moment_factor, 1.0);
    let c = PACKING_CONSTANTS.iter().find(|c| {
        c.resolution == plan.resolution
            && same(plan.sizes.pvb_r_min_mm, c.r_min_mm)
            && same(plan.sizes.pvb_r_max_mm, c.r_max_mm)
    })?;
    let scale = p.emod_mpa / MEASURED_EMOD_MPA;
    defaults.then_some((c.e_mpa * scale, c.g_mpa * scale))
}

/// The shear-lag reference of one MTCT specimen: both layouts with its geometry and glass model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Reference {
    pub aligned_mpa: f64,
    pub offset_mpa: f64,
    /// offset / aligned.
    pub ratio: f64,
    /// Interlayer constants used, MPa.
    pub pvb_young_mpa: f64,
    pub pvb_shear_mpa: f64,
    /// Rigid glass (the `rigid` glass model) or elastic plies.
    pub rigid_glass: bool,
}

/// The reference for an MTCT plan, None for other tests or packings without measured constants.
pub fn mtct_reference(plan: &Plan) -> Option<Reference> {
    if plan.test != crate::input::TestKind::Mtct {
        return None;
    }
    let (e, g) = packing_constants_mpa(plan)?;
    let rigid = plan.glass_model == GlassModel::Rigid;
    let inp = ShearLagInputs::from_plan(plan, e, rigid);
    let (a, o) = (
        shear_lag_modulus_mpa(&inp, g, Cracks::Aligned),
        shear_lag_modulus_mpa(&inp, g, Cracks::Offset),
    );
    Some(Reference {
        aligned_mpa: a,
        offset_mpa: o,
        ratio: o / a,
        pvb_young_mpa: e,
        pvb_shear_mpa: g,
        rigid_glass: rigid,
    })
}

/// x coth(x), finite at 0.
fn x_coth(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        x / x.tanh()
    }
}

/// MTCT initial modulus (MPa, stress over b t_i) of the first-order shear-lag model with
/// interlayer shear modulus `g_mpa`, for aligned or offset cracks.
pub fn shear_lag_modulus_mpa(inp: &ShearLagInputs, g_mpa: f64, cracks: Cracks) -> f64 {
    let t = inp.interlayer_mm;
    let ap = inp.pvb_young_mpa * t;
    let l = inp.fragment_mm;
    let rigid = !inp.glass_young_mpa.is_finite();
    let ag = inp.glass_young_mpa * inp.glass_mm;
    let ks = inp.half_layer_shear_n_mm3(g_mpa);
    let lambda = if rigid {
        (2.0 * ks / ap).sqrt()
    } else {
        (ks * (2.0 / ap + 1.0 / ag)).sqrt()
    };
    match (cracks, rigid) {
        (Cracks::Aligned, true) => inp.pvb_young_mpa * x_coth(0.5 * lambda * l),
        (Cracks::Aligned, false) => {
            // eps / N = [2 T / (A_p lambda l) + 1/(2 A_g)] / (1 + A_p/(2 A_g)); 2T/(x) = 1/x_coth
            let crack = 1.0 / (ap * x_coth(0.5 * lambda * l));
            let eps_per_n = (crack + 1.0 / (2.0 * ag)) / (1.0 + ap / (2.0 * ag));
            1.0 / (t * eps_per_n)
        }
        (Cracks::Offset, true) => {
            let a = 0.5 * l;
            inp.pvb_young_mpa * x_coth(0.5 * lambda * a) + 0.5 * ks * a * a / t
        }
        (Cracks::Offset, false) => {
            let a = 0.5 * l;
            let mu = (ks / ag).sqrt();
            let (tl, tm) = ((0.5 * lambda * a).tanh(), (0.5 * mu * a).tanh());
            // S sinh(lambda a/2) / N
            let s_per_n = tl / (ap * lambda + (2.0 * ag + ap) * mu * tl * tm);
            let eps_per_n = (1.0 + 4.0 * ag * s_per_n / a) / (2.0 * ag + ap);
            1.0 / (t * eps_per_n)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inp(l: f64, eg: f64) -> ShearLagInputs {
        ShearLagInputs {
            fragment_mm: l,
            interlayer_mm: 0.76,
            glass_mm: 3.0,
            glass_young_mpa: eg,
            pvb_young_mpa: 5.0,
            interface_ks_n_mm3: f64::INFINITY,
        }
    }

    #[test]
    fn reference_uses_the_measured_constants_scaled_with_the_bond_modulus() {
        let plan = |v: serde_json::Value| crate::input::parse_spec(&v).unwrap();
        let p = plan(serde_json::json!({"test": "mtct", "n50": 10}));
        let r = mtct_reference(&p).unwrap();
        let inp = ShearLagInputs::from_plan(&p, 4.73, true);
        assert_eq!(
            r.aligned_mpa,
            shear_lag_modulus_mpa(&inp, 1.76, Cracks::Aligned)
        );
        assert!((r.ratio - r.offset_mpa / r.aligned_mpa).abs() < 1e-12 && r.rigid_glass);
        // E and G are linear in E*: doubling it doubles both moduli, keeps the ratio
        // (the interface, in series, scales with them)
        let p2 = plan(
            serde_json::json!({"test": "mtct", "n50": 10, "pvb": {"emod_mpa": 16},
            "interface": {"ks_n_mm3": 60}}),
        );
        let r2 = mtct_reference(&p2).unwrap();
        assert!((r2.aligned_mpa / r.aligned_mpa - 2.0).abs() < 1e-9);
        assert!((r2.ratio - r.ratio).abs() < 1e-9);
        // the coarse packing has its own constants; other packings and tests have none
        let c = plan(serde_json::json!({"test": "mtct", "resolution": "coarse"}));
        assert_eq!(packing_constants_mpa(&c), Some((4.93, 1.79)));
        let k = plan(serde_json::json!({"test": "mtct", "pvb": {"kratio": 3}}));
        assert!(mtct_reference(&k).is_none());
        assert!(mtct_reference(&plan(serde_json::json!({"test": "tct"}))).is_none());
        let b = plan(serde_json::json!({"test": "mtct", "glass_model": "bonded"}));
        assert!(!mtct_reference(&b).unwrap().rigid_glass);
    }

    /// The interface in series with each half-layer: k_s = 1 / (t / (2G) + 1 / k_i); rigid glass,
    /// long offset fragments: the lap shear a^2 / (t (t / G + 2 / k_i)) dominates; an infinitely
    /// stiff interface is the perfect bond; a compliant one softens both layouts.
    #[test]
    fn interface_compliance_in_series_with_the_half_layers() {
        let (g, t, ki) = (1.76, 0.76, 30.0);
        let mut i = inp(400.0, f64::INFINITY);
        let perfect = shear_lag_modulus_mpa(&i, g, Cracks::Offset);
        i.interface_ks_n_mm3 = ki;
        assert!((i.half_layer_shear_n_mm3(g) - 1.0 / (t / (2.0 * g) + 1.0 / ki)).abs() < 1e-12);
        let off = shear_lag_modulus_mpa(&i, g, Cracks::Offset);
        let lap = 200.0f64.powi(2) / (t * (t / g + 2.0 / ki));
        assert!((off / lap - 1.0).abs() < 0.01, "{off} vs {lap}");
        assert!(off < perfect);
        i.interface_ks_n_mm3 = 1e15;
        assert!((shear_lag_modulus_mpa(&i, g, Cracks::Offset) / perfect - 1.0).abs() < 1e-9);
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            let mut a = inp(15.8, 70_000.0);
            let stiff = shear_lag_modulus_mpa(&a, g, cracks);
            a.interface_ks_n_mm3 = ki;
            assert!(shear_lag_modulus_mpa(&a, g, cracks) < stiff, "{cracks:?}");
        }
    }

    #[test]
    fn stiff_glass_tends_to_the_rigid_glass_limit() {
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            let rigid = shear_lag_modulus_mpa(&inp(15.8, f64::INFINITY), 1.67, cracks);
            let stiff = shear_lag_modulus_mpa(&inp(15.8, 1e12), 1.67, cracks);
            assert!(
                (stiff / rigid - 1.0).abs() < 1e-4,
                "{cracks:?}: {stiff} {rigid}"
            );
            // real glass is softer than rigid glass
            let glass = shear_lag_modulus_mpa(&inp(15.8, 70_000.0), 1.67, cracks);
            assert!(glass < rigid);
        }
    }

    #[test]
    fn rigid_glass_closed_forms() {
        let (e, g, t, l): (f64, f64, f64, f64) = (5.0, 1.67, 0.76, 15.8);
        let lam = (4.0 * g / (e * t * t)).sqrt();
        let al = shear_lag_modulus_mpa(&inp(l, f64::INFINITY), g, Cracks::Aligned);
        assert!((al - e * 0.5 * lam * l / (0.5 * lam * l).tanh()).abs() < 1e-9);
        // long fragments: l sqrt(G E) / t
        assert!((al / (l * (g * e).sqrt() / t) - 1.0).abs() < 1e-6);
        let off = shear_lag_modulus_mpa(&inp(l, f64::INFINITY), g, Cracks::Offset);
        let a = 0.5 * l;
        let lap = g * a * a / (t * t);
        assert!(off > lap && off < lap + e * 0.5 * lam * a / (0.5 * lam * a).tanh() + 1e-9);
    }

    #[test]
    fn limits_long_fragments_no_shear_and_ratio() {
        let intact = (2.0 * 70_000.0 * 3.0 + 5.0 * 0.76) / 0.76;
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            // long fragments: the intact laminate (the crack compliance fades as 1 / l)
            let long = shear_lag_modulus_mpa(&inp(1e10, 70_000.0), 1.67, cracks);
            assert!((long / intact - 1.0).abs() < 1e-3, "{cracks:?}: {long}");
            // no shear coupling: the bare interlayer
            let bare = shear_lag_modulus_mpa(&inp(15.8, 70_000.0), 1e-12, cracks);
            assert!((bare / 5.0 - 1.0).abs() < 1e-3, "{cracks:?}: {bare}");
        }
        // rigid glass, long fragments: offset / aligned -> l sqrt(G / E) / (4 t) (lap over membrane)
        let (g, e, t, l): (f64, f64, f64, f64) = (1.67, 5.0, 0.76, 400.0);
        let r = shear_lag_modulus_mpa(&inp(l, f64::INFINITY), g, Cracks::Offset)
            / shear_lag_modulus_mpa(&inp(l, f64::INFINITY), g, Cracks::Aligned);
        let expect = l * (g / e).sqrt() / (4.0 * t);
        assert!((r / expect - 1.0).abs() < 0.02, "{r} vs {expect}");
    }
}
