//! Turning the plan's material parameters into disks and bonds (engine units: N, mm, s, MPa, t).
//!
//! - disk mass m = s rho pi R^2 t (s = mass-scaling factor, t = out-of-plane thickness), I = m R^2/2;
//! - PVB soft bond: kn = E* / (R1 + R2) (PFC deformability rule by analogy, `docs/physics.md`, Soft bond),
//!   ks = kn / kratio, section R = min(R1, R2), A = 2 R t, I = (2/3) R^3 t;
//! - glass-PVB parallel bond: Table 2 stiffness per area and strengths; on the smooth glass wall
//!   the area is the PVB disk's tributary length along the face x t and the values per area are
//!   the bumpy Table 2 interface homogenised (`glass_wall::wall_interface`);
//! - glass-glass parallel bond: hexagonal-lattice stiffness (`docs/physics.md`, Hexagonal glass lattice) spread over A.

use crate::engine::bond::{bond_section, soft_bond::SoftLaw, with_inverse, BondCore, BondExt};
use crate::engine::config::{Plan, SoftMode};
use crate::engine::packing::hex::lattice_stiffness;
use crate::engine::world::ContactModel;

/// kg/m^3 to tonne/mm^3.
pub const KG_M3: f64 = 1e-12;

/// Mass and rotational inertia of a disk.
pub fn disk_mass(r: f64, density_kg_m3: f64, mass_scale: f64, t: f64) -> (f64, f64) {
    let m = mass_scale * density_kg_m3 * KG_M3 * std::f64::consts::PI * r * r * t;
    (m, 0.5 * m * r * r)
}

fn section(r1: f64, r2: f64, t: f64) -> (f64, f64, f64) {
    bond_section(r1, r2, 1.0, t)
}

/// Stiffness and strength of one bond, the part that differs between materials.
struct Props {
    kn_a: f64,
    ks_a: f64,
    kn_i: f64,
    ten: f64,
    coh: f64,
    tan_phi: f64,
}

/// Assemble a bond at rest distance `d` with section (rbar, area, inertia).
fn assemble(
    i: u32,
    j: u32,
    d: f64,
    (rbar, area, inertia): (f64, f64, f64),
    p: Props,
) -> (BondCore, BondExt) {
    let core = BondCore {
        i,
        j,
        d0: d,
        kn_a: p.kn_a,
        brk: 0.0,
    };
    let ext = with_inverse(BondExt {
        ks_a: p.ks_a,
        kn_i: p.kn_i,
        area,
        rbar_over_i: rbar / inertia,
        rbar,
        ten: p.ten,
        coh: p.coh,
        tan_phi: p.tan_phi,
        ..Default::default()
    });
    (core, ext)
}

/// PVB-PVB soft bond at rest distance `d`.
pub fn soft_bond(
    plan: &Plan,
    i: u32,
    j: u32,
    r1: f64,
    r2: f64,
    d: f64,
    t: f64,
) -> (BondCore, BondExt) {
    let p = &plan.pvb;
    let sec @ (_, area, inertia) = section(r1, r2, t);
    let kn = p.emod_mpa / (r1 + r2);
    let props = Props {
        kn_a: kn * area,
        ks_a: kn * area / p.kratio,
        kn_i: kn * inertia,
        ten: p.tensile_strength_mpa,
        coh: p.cohesion_mpa,
        tan_phi: p.friction_angle_deg.to_radians().tan(),
    };
    assemble(i, j, d, sec, props)
}

/// Glass-PVB adhesion bond (calibrated, Table 2).
pub fn adhesion_bond(
    plan: &Plan,
    i: u32,
    j: u32,
    r1: f64,
    r2: f64,
    d: f64,
    t: f64,
) -> (BondCore, BondExt) {
    adhesion_on_section(plan, i, j, d, section(r1, r2, t))
}

/// Table 2 stiffness per unit area and strengths on a bond section (radius, area, inertia).
fn adhesion_on_section(
    plan: &Plan,
    i: u32,
    j: u32,
    d: f64,
    sec: (f64, f64, f64),
) -> (BondCore, BondExt) {
    let s = &plan.interface;
    let (_, area, inertia) = sec;
    let props = Props {
        kn_a: s.kn_n_mm3 * area,
        ks_a: s.ks_n_mm3 * area,
        kn_i: s.kn_n_mm3 * inertia,
        ten: s.tensile_strength_mpa,
        coh: s.cohesion_mpa,
        tan_phi: s.friction_angle_deg.to_radians().tan(),
    };
    assemble(i, j, d, sec, props)
}

/// Glass-PVB adhesion bond on a smooth glass wall (`glass_wall.rs`): the wall's stiffness and
/// strengths per unit area (`glass_wall::wall_interface`, the bumpy Table 2 interface
/// homogenised) on the section of the disk's tributary length `l` along the face, A = l t,
/// R = l / 2, I = l^3 t / 12, at rest distance `d` between anchor and PVB centres.
pub fn wall_adhesion_bond(
    plan: &Plan,
    i: u32,
    j: u32,
    l: f64,
    d: f64,
    t: f64,
) -> (BondCore, BondExt) {
    let [kn, ks, ten, coh] = super::glass_wall::wall_interface(plan);
    let sec @ (_, area, inertia) = section(0.5 * l, 0.5 * l, t);
    let props = Props {
        kn_a: kn * area,
        ks_a: ks * area,
        kn_i: kn * inertia,
        ten,
        coh,
        tan_phi: plan.interface.friction_angle_deg.to_radians().tan(),
    };
    assemble(i, j, d, sec, props)
}

/// Shared-node pin on a smooth glass wall (`glass_wall.rs`): an unbreakable hinge, stiffness per
/// unit area `glass_wall::pin_stiffness_n_mm3` (normal and shear) on the tributary section of
/// `wall_adhesion_bond`, no bending stiffness.
pub fn wall_pin(plan: &Plan, i: u32, j: u32, l: f64, d: f64, t: f64) -> (BondCore, BondExt) {
    let k = super::glass_wall::pin_stiffness_n_mm3(plan.pvb.emod_mpa, plan.interlayer_mm);
    let sec @ (_, area, _) = section(0.5 * l, 0.5 * l, t);
    let props = Props {
        kn_a: k * area,
        ks_a: k * area,
        // a hinge: the disk shares the point on the face, not its rotation
        kn_i: 0.0,
        ten: f64::INFINITY,
        coh: f64::INFINITY,
        tan_phi: 0.0,
    };
    assemble(i, j, d, sec, props)
}

/// Glass-glass bond with the lattice stiffness; `unbreakable` for shared-node glass-PVB links.
#[allow(clippy::too_many_arguments)] // the pair, its radii and distance, thickness, and the kind
pub fn glass_bond(
    plan: &Plan,
    i: u32,
    j: u32,
    r1: f64,
    r2: f64,
    d: f64,
    t: f64,
    unbreakable: bool,
) -> (BondCore, BondExt) {
    let g = &plan.glass;
    let (kn_a, ks_a) = lattice_stiffness(g.young_mpa, g.poisson, t);
    let sec @ (_, area, inertia) = section(r1, r2, t);
    let strength = if unbreakable {
        f64::INFINITY
    } else {
        g.tensile_strength_mpa
    };
    // glass cohesion is not given by the paper: taken equal to the tensile strength
    let props = Props {
        kn_a,
        ks_a,
        kn_i: kn_a / area * inertia,
        ten: strength,
        coh: strength,
        tan_phi: 0.0,
    };
    assemble(i, j, d, sec, props)
}

/// The soft-bond law shared by all PVB bonds.
pub fn soft_law(plan: &Plan) -> SoftLaw {
    SoftLaw {
        soft: plan.pvb.soft_factor,
        cut: plan.pvb.cut_factor,
        mode_b: plan.pvb.soft_mode == SoftMode::B,
        mcf: plan.pvb.moment_factor,
        parallel_tension: false,
    }
}

/// Unbonded contact stiffness and friction by material pair.
pub fn contact_model(plan: &Plan) -> ContactModel {
    ContactModel {
        pvb_emod_mpa: plan.pvb.emod_mpa,
        pvb_kratio: plan.pvb.kratio,
        pvb_friction: plan.pvb.friction,
        interface_kn_n_mm3: plan.interface.kn_n_mm3,
        interface_ks_n_mm3: plan.interface.ks_n_mm3,
        interface_friction: plan.interface.friction,
        // the paper disables glass-glass contact; only the `glass_contact` effect enables it
        glass: None,
        strip_kn_n_mm: None,
    }
}

/// Relative gap below which two disks are bonded after packing (PFC "bond gap"), as a fraction
/// of the smaller radius. Our choice (the paper does not state it); see README.
pub const BOND_GAP: f64 = 0.1;
