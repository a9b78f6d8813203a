//! Per-pair bond laws. Each law is a pure scalar function of the bond kinematics (elongation,
//! shear increment, relative rotation) and its own state; the geometry (normal, lever arms,
//! scatter of forces) lives in `world/bond_forces.rs`. Laws are selected by contiguous bond ranges, never by
//! `dyn` per bond.
//!
//! Sign conventions (2D): `t` is the bond tension (N, > 0 stretched), `fs` the shear force on
//! particle j along the tangent (-ny, nx), `m` the bending moment (N mm) with torque -m on j and
//! +m on i. Elongation `un = d - d0` (mm), shear increment `dus` (mm), rotation `theta = th_j - th_i`.

pub mod parallel_bond;
pub mod soft_bond;
pub mod spring;

/// Bond states.
pub const INTACT: u8 = 0;
/// Soft bond past its peak, softening.
pub const SOFTENING: u8 = 1;
pub const BROKEN_TENSION: u8 = 2;
pub const BROKEN_SHEAR: u8 = 3;
/// Removed before loading by a set-up effect.
pub const REMOVED: u8 = 4;

/// True for states that still carry load.
#[inline(always)]
pub fn carries_load(state: u8) -> bool {
    state <= SOFTENING
}

/// Hot, compact part of a bond (32 bytes): what every law reads each step. `repr(C)`: the AVX2
/// kernels load neighbouring fields together (`world/bond_simd.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct BondCore {
    pub i: u32,
    pub j: u32,
    /// Rest distance between centres, mm.
    pub d0: f64,
    /// Normal stiffness times bond area, N/mm.
    pub kn_a: f64,
    /// Spring law: elongation at break, mm. Other laws: unused.
    pub brk: f64,
}

/// The rest of a bond's parameters and state (soft and parallel bonds only). `repr(C)`, as
/// `BondCore`; the field order matters to `world/bond_simd.rs` (checked there at compile time).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct BondExt {
    /// Shear stiffness times area, N/mm.
    pub ks_a: f64,
    /// Bending stiffness kn * I, N mm / rad.
    pub kn_i: f64,
    /// Bond cross-section A = 2 R t, mm^2.
    pub area: f64,
    /// 1 / A, 1/mm^2 (the laws multiply; divisions are slow in the hot loop).
    pub inv_area: f64,
    /// R / I for the peripheral bending stress, 1/mm^3.
    pub rbar_over_i: f64,
    /// R (bond radius), mm.
    pub rbar: f64,
    /// Tensile strength, MPa.
    pub ten: f64,
    /// Cohesion, MPa.
    pub coh: f64,
    /// tan of the friction angle.
    pub tan_phi: f64,
    /// Shear force (incremental), N.
    pub fs: f64,
    /// Soft bond: largest elongation reached in softening, mm.
    pub umax: f64,
    /// Soft bond: tension in parallel with the bond, N, set each step by an effect's step hook
    /// when `SoftLaw::parallel_tension` is on (e.g. the Maxwell branch of `pvb_rate`); it counts
    /// in the bond elongation, so softening and failure see it. 0 otherwise.
    pub parallel_tension: f64,
    /// Share of the centre distance on particle i's side, Ri / (Ri + Rj) (set by
    /// `World::finalize`).
    pub arm_i: f64,
}

/// Output of a law for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOut {
    pub t: f64,
    pub fs: f64,
    pub m: f64,
    pub state: u8,
}

impl LawOut {
    pub const BROKEN_T: LawOut = LawOut {
        t: 0.0,
        fs: 0.0,
        m: 0.0,
        state: BROKEN_TENSION,
    };
    pub const BROKEN_S: LawOut = LawOut {
        t: 0.0,
        fs: 0.0,
        m: 0.0,
        state: BROKEN_SHEAR,
    };
}

/// 2D bond geometry (`docs/physics.md`, Bond geometry): R = lambda min(R1, R2), A = 2 R t, I = (2/3) R^3 t.
/// Fill the derived field `inv_area` (call after setting `area`).
pub fn with_inverse(mut e: BondExt) -> BondExt {
    e.inv_area = if e.area > 0.0 { 1.0 / e.area } else { 0.0 };
    e
}

pub fn bond_section(r1: f64, r2: f64, rmul: f64, thickness: f64) -> (f64, f64, f64) {
    let rbar = rmul * r1.min(r2);
    let area = 2.0 * rbar * thickness;
    let inertia = 2.0 / 3.0 * rbar.powi(3) * thickness;
    (rbar, area, inertia)
}
