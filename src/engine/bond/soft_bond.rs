//! Soft bond for PVB-PVB (Itasca PFC "softbond"; `docs/physics.md`, Soft bond). The Itasca force-displacement
//! equations were not available; this is our reconstruction, with the slope convention a
//! parameter (the default was chosen by calibration of the UT test, see README):
//!
//!   elastic:   T = kn A un,  fs -= ks A dus,  M = kn I theta          (as the parallel bond)
//!   bond elongation incl. bending (Itasca: "includes both normal displacement and bending"):
//!              u = un + h/(kn A) + beta R |theta|      (h = an effect's parallel tension, else 0)
//!   peak:      kn u >= sigma_c  -> softening (if zeta > 0, else removed); u_c = sigma_c / kn
//!   softening: sigma_t(u_max) = sigma_c - S (u_max - u_c),   S = zeta kn (mode B) or kn / zeta (A)
//!              tension and moment scaled by the secant factor D = sigma_t / (kn u_max)
//!              (unloading goes back along the secant), cohesion scaled by sigma_t / sigma_c
//!   removed:   when sigma_t <= gamma sigma_c  (gamma = sb_cut), or on shear failure
//!              tau = |fs| / A >= c_eff - (T/A) tan(phi).
//! After removal the pair interacts through the linear frictional contact ("friction acts before
//! the shear strength completely declines to zero", paper section 2.1).

use super::{BondCore, BondExt, LawOut, BROKEN_SHEAR, BROKEN_TENSION, INTACT, SOFTENING};

/// Parameters shared by all PVB soft bonds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftLaw {
    /// Softening factor zeta (sb_soft).
    pub soft: f64,
    /// Cut factor gamma (sb_cut).
    pub cut: f64,
    /// true: slope zeta * kn (mode B); false: kn / zeta (mode A).
    pub mode_b: bool,
    /// Moment-contribution factor beta.
    pub mcf: f64,
    /// Add each bond's `BondExt::parallel_tension` (set by an effect's step hook, e.g. the
    /// Maxwell branch of `pvb_rate`) to the elastic tension and to the elongation.
    pub parallel_tension: bool,
}

impl SoftLaw {
    /// Softening slope S in MPa/mm for a bond of stiffness kn (MPa/mm).
    #[inline(always)]
    pub fn slope(&self, kn: f64) -> f64 {
        if self.mode_b {
            self.soft * kn
        } else {
            kn / self.soft
        }
    }
}

/// Advance one soft bond by one step. A bond that breaks returns its new state with
/// meaningless forces (the kernel drops them).
///
/// Intact bonds below their peak (nearly all of them, nearly always) keep the secant factor
/// D = 1 and the cohesion unscaled: the peak, softening and removal branches live in the cold
/// `soften`, out of the hot loop; 1 x is x in IEEE arithmetic, so D = 1 changes no bit. The
/// output is built in one place from scalars: returning different whole structs from several
/// branches made the compiler merge them through the stack, and the wider reload of narrower
/// stores stalled store forwarding on every bond.
#[inline(always)]
pub fn update(
    core: &BondCore,
    ext: &mut BondExt,
    state: u8,
    un: f64,
    dus: f64,
    theta: f64,
    law: &SoftLaw,
) -> LawOut {
    let kn = core.kn_a * ext.inv_area;
    let mut t_el = core.kn_a * un;
    let mut u = un;
    if law.parallel_tension {
        let h = ext.parallel_tension;
        t_el += h;
        u += h / core.kn_a;
    }
    u += law.mcf * ext.rbar * theta.abs();
    let mut state = state;
    let (mut d, mut coh) = (1.0, ext.coh);
    if state != INTACT || kn * u >= ext.ten {
        (d, coh) = soften(ext, &mut state, kn, u, law);
    }
    let t = if t_el > 0.0 { d * t_el } else { t_el };
    let m = d * ext.kn_i * theta;
    if state != BROKEN_TENSION {
        ext.fs -= d * ext.ks_a * dus;
        let tau = ext.fs.abs() * ext.inv_area;
        if tau >= coh - (t * ext.inv_area).min(ext.ten) * ext.tan_phi {
            state = BROKEN_SHEAR;
        }
    }
    LawOut {
        t,
        fs: ext.fs,
        m,
        state,
    }
}

/// Peak, softening and removal in tension of a soft bond at elongation `u`: updates the state
/// and the largest elongation, returns the secant factor D and the effective cohesion.
#[cold]
#[inline(never)]
fn soften(ext: &mut BondExt, state: &mut u8, kn: f64, u: f64, law: &SoftLaw) -> (f64, f64) {
    if *state == INTACT && kn * u >= ext.ten {
        if law.soft <= 0.0 {
            *state = BROKEN_TENSION;
            return (0.0, 0.0);
        }
        *state = SOFTENING;
        ext.umax = u;
    }
    if *state != SOFTENING {
        return (1.0, ext.coh);
    }
    if u > ext.umax {
        ext.umax = u;
    }
    let uc = ext.ten / kn;
    let sigma_t = ext.ten - law.slope(kn) * (ext.umax - uc);
    if sigma_t <= law.cut * ext.ten {
        *state = BROKEN_TENSION;
        return (0.0, 0.0);
    }
    (sigma_t / (kn * ext.umax), ext.coh * (sigma_t / ext.ten))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::bond::bond_section;

    /// Table 1 bond between two 0.115 mm PVB disks (kn = E*/(R1+R2) = 8/0.23 MPa/mm), t = 1 mm.
    fn table1() -> (BondCore, BondExt, f64) {
        let (rbar, area, inertia) = bond_section(0.115, 0.115, 1.0, 1.0);
        let kn = 8.0 / 0.23;
        let core = BondCore {
            i: 0,
            j: 1,
            d0: 0.23,
            kn_a: kn * area,
            brk: 0.0,
        };
        let ext = crate::engine::bond::with_inverse(BondExt {
            ks_a: kn * area / 14.0,
            kn_i: kn * inertia,
            area,
            rbar_over_i: rbar / inertia,
            rbar,
            ten: 21.0,
            coh: 84.0,
            tan_phi: 0.0,
            ..Default::default()
        });
        (core, ext, kn)
    }

    fn law(mode_b: bool) -> SoftLaw {
        SoftLaw {
            soft: 10.0,
            cut: 0.1,
            mode_b,
            mcf: 1.0,
            parallel_tension: false,
        }
    }

    #[test]
    fn elastic_branch_is_linear() {
        let (core, mut ext, kn) = table1();
        let o = update(&core, &mut ext, INTACT, 0.1, 0.0, 0.0, &law(true));
        assert_eq!(o.state, INTACT);
        assert!((o.t - kn * ext.area * 0.1).abs() < 1e-12);
    }

    #[test]
    fn softening_branch_follows_the_slope_and_cuts_off() {
        for mode_b in [true, false] {
            let (core, mut ext, kn) = table1();
            let l = law(mode_b);
            let uc = 21.0 / kn; // elongation at peak stress
            let s = l.slope(kn);
            let u_cut = uc + (1.0 - 0.1) * 21.0 / s; // sigma_t = gamma sigma_c
                                                     // peak: stress 21 MPa
            let o = update(&core, &mut ext, INTACT, uc * 1.0000001, 0.0, 0.0, &l);
            assert_eq!(o.state, SOFTENING);
            assert!((o.t / ext.area - 21.0).abs() < 1e-4, "mode_b {mode_b}");
            // half-way down the softening line: sigma = sigma_c - S (u - uc)
            let u = uc + 0.5 * (u_cut - uc);
            let o = update(&core, &mut ext, SOFTENING, u, 0.0, 0.0, &l);
            let expect = 21.0 - s * (u - uc);
            assert!(
                (o.t / ext.area - expect).abs() < 1e-9,
                "mode_b {mode_b}: {} vs {expect}",
                o.t / ext.area
            );
            // unloading follows the secant: half the elongation, half the stress
            let o = update(&core, &mut ext, SOFTENING, 0.5 * u, 0.0, 0.0, &l);
            assert!((o.t / ext.area - 0.5 * expect).abs() < 1e-9);
            // cut-off
            let o = update(&core, &mut ext, SOFTENING, u_cut * 1.001, 0.0, 0.0, &l);
            assert_eq!(o.state, BROKEN_TENSION);
        }
        // mode B (zeta kn) is brittle: removal at uc (1 + 0.9/zeta); mode A at uc (1 + 0.9 zeta)
        let kn = 8.0 / 0.23;
        assert!((law(true).slope(kn) - 10.0 * kn).abs() < 1e-12);
        assert!((law(false).slope(kn) - kn / 10.0).abs() < 1e-12);
    }

    #[test]
    fn bending_counts_in_the_elongation() {
        let (core, mut ext, kn) = table1();
        let uc = 21.0 / kn;
        // pure bending: u = beta R |theta| reaches uc at theta = uc / R
        let theta = 1.01 * uc / 0.115;
        let o = update(&core, &mut ext, INTACT, 0.0, 0.0, theta, &law(true));
        assert_eq!(o.state, SOFTENING);
    }

    #[test]
    fn no_softening_factor_means_brittle() {
        let (core, mut ext, kn) = table1();
        let l = SoftLaw {
            soft: 0.0,
            ..law(true)
        };
        let o = update(&core, &mut ext, INTACT, 1.01 * 21.0 / kn, 0.0, 0.0, &l);
        assert_eq!(o.state, BROKEN_TENSION);
    }

    #[test]
    fn parallel_tension_adds_to_the_force_and_the_elongation() {
        let (core, mut ext, kn) = table1();
        let l = SoftLaw {
            parallel_tension: true,
            ..law(true)
        };
        // elastic: T = kn A un + h
        ext.parallel_tension = 0.5;
        let o = update(&core, &mut ext, INTACT, 0.01, 0.0, 0.0, &l);
        assert!((o.t - (core.kn_a * 0.01 + 0.5)).abs() < 1e-12);
        // the branch alone brings the bond to its peak: h = sigma_c A at un = 0
        ext.parallel_tension = 1.01 * 21.0 * ext.area;
        let o = update(&core, &mut ext, INTACT, 0.0, 0.0, 0.0, &l);
        assert_eq!(o.state, SOFTENING);
        // switched off, the slot is ignored
        let (core, mut ext, _) = table1();
        ext.parallel_tension = 1e9;
        let o = update(&core, &mut ext, INTACT, 0.01, 0.0, 0.0, &law(true));
        assert!((o.t - core.kn_a * 0.01).abs() < 1e-12 && kn > 0.0);
    }
}
