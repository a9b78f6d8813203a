//! Linear parallel bond (Potyondy & Cundall 2004, IJRMMS 41:1329; Itasca PFC "linearpbond";
//! `docs/physics.md`, Parallel bond), used for glass-glass bonds inside a fragment and for glass-PVB adhesion.
//!
//!   T = kn A un,   fs -= ks A dus,   M = kn I theta
//!   sigma = T/A + beta |M| R / I,   tau = |fs| / A
//!   tau_c = c - min(T/A, sigma_c) tan(phi)
//!   tensile failure if sigma >= sigma_c, shear failure if tau >= tau_c; on failure the bond and
//!   its force, moment and stiffness are removed (a linear frictional contact takes over).

use super::{BondCore, BondExt, LawOut, BROKEN_SHEAR, BROKEN_TENSION, INTACT};

/// Advance one parallel bond by one step. `mcf` is the moment-contribution factor beta. A bond
/// that breaks returns its new state with meaningless forces (the kernel drops them); the
/// output is built in one place from scalars (see `soft_bond::update` for why).
#[inline(always)]
pub fn update(
    core: &BondCore,
    ext: &mut BondExt,
    un: f64,
    dus: f64,
    theta: f64,
    mcf: f64,
) -> LawOut {
    let t = core.kn_a * un;
    ext.fs -= ext.ks_a * dus;
    let m = ext.kn_i * theta;
    let sigma_avg = t * ext.inv_area;
    let sigma = sigma_avg + mcf * m.abs() * ext.rbar_over_i;
    let tau = ext.fs.abs() * ext.inv_area;
    let tau_c = ext.coh - sigma_avg.min(ext.ten) * ext.tan_phi;
    let state = if sigma >= ext.ten {
        BROKEN_TENSION
    } else if tau >= tau_c {
        BROKEN_SHEAR
    } else {
        INTACT
    };
    LawOut {
        t,
        fs: ext.fs,
        m,
        state,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::bond::bond_section;

    /// Table 2 glass-PVB bond between a 0.25 mm glass disk and a 0.115 mm PVB disk, t = 40 mm.
    fn table2() -> (BondCore, BondExt) {
        let (rbar, area, inertia) = bond_section(0.25, 0.115, 1.0, 40.0);
        let core = BondCore {
            i: 0,
            j: 1,
            d0: 0.365,
            kn_a: 53.0 * area,
            brk: 0.0,
        };
        let ext = crate::engine::bond::with_inverse(BondExt {
            ks_a: 30.0 * area,
            kn_i: 53.0 * inertia,
            area,
            rbar_over_i: rbar / inertia,
            rbar,
            ten: 8.0,
            coh: 6.0,
            tan_phi: 25f64.to_radians().tan(),
            ..Default::default()
        });
        (core, ext)
    }

    #[test]
    fn elastic_force_and_moment_are_linear() {
        let (core, mut ext) = table2();
        let a = ext.area; // 2 * 0.115 * 40 = 9.2 mm^2
        assert!((a - 9.2).abs() < 1e-12);
        let o = update(&core, &mut ext, 0.01, 0.0, 0.0, 1.0);
        assert!((o.t - 53.0 * 9.2 * 0.01).abs() < 1e-9, "T = kn A un");
        let o = update(&core, &mut ext, 0.0, 0.0, 0.01, 1.0);
        let i = 2.0 / 3.0 * 0.115f64.powi(3) * 40.0;
        assert!((o.m - 53.0 * i * 0.01).abs() < 1e-12, "M = kn I theta");
        let mut ext2 = table2().1;
        let o = update(&core, &mut ext2, 0.0, 0.001, 0.0, 1.0);
        assert!((o.fs + 30.0 * 9.2 * 0.001).abs() < 1e-12, "fs = -ks A dus");
    }

    #[test]
    fn tensile_failure_at_strength() {
        let (core, mut ext) = table2();
        // sigma = kn un  ->  un_f = 8 / 53 mm
        let un_f = 8.0 / 53.0;
        assert_eq!(
            update(&core, &mut ext, 0.999 * un_f, 0.0, 0.0, 1.0).state,
            INTACT
        );
        assert_eq!(
            update(&core, &mut ext, 1.001 * un_f, 0.0, 0.0, 1.0).state,
            BROKEN_TENSION
        );
        // bending adds beta |M| R / I = kn R |theta| to the peripheral stress
        let theta = 0.5 * un_f / 0.115;
        assert_eq!(
            update(&core, &mut ext, 0.51 * un_f, 0.0, theta, 1.0).state,
            BROKEN_TENSION
        );
        assert_eq!(
            update(&core, &mut ext, 0.51 * un_f, 0.0, theta, 0.0).state,
            INTACT
        );
    }

    #[test]
    fn shear_failure_follows_mohr_coulomb() {
        let tan = 25f64.to_radians().tan();
        // under normal stress sigma (tension +), tau_c = c - sigma tan(phi)
        for &sigma in &[-4.0, 0.0, 4.0] {
            let (core, ext0) = table2();
            let un = sigma / 53.0;
            let tau_c = 6.0 - sigma * tan;
            let dus_c = tau_c / 30.0; // tau = ks dus
            let mut ext = ext0;
            assert_eq!(
                update(&core, &mut ext, un, 0.99 * dus_c, 0.0, 1.0).state,
                INTACT,
                "sigma {sigma}"
            );
            let mut ext = ext0;
            assert_eq!(
                update(&core, &mut ext, un, 1.01 * dus_c, 0.0, 1.0).state,
                BROKEN_SHEAR,
                "sigma {sigma}"
            );
        }
    }
}
