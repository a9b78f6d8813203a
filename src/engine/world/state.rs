//! State of the DEM world: particles (structure of arrays), rigid glass fragments, bonds grouped
//! by law, the unbonded-contact stiffness table and the grips. Units throughout: mm, tonne, s, N
//! (so stresses are MPa and energies N mm). Formulas: none here (containers only); the laws that
//! read these fields are in `docs/physics.md` ("Parallel bond", "Soft bond", "Linear contact").

use super::column::Column;
use crate::engine::bond::{self, BondCore, BondExt};
use std::ops::Range;

/// Material of a particle.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Material {
    #[default]
    Glass = 0,
    Pvb = 1,
}

/// How a particle or rigid body moves.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kinematics {
    /// Free: integrated from its forces.
    #[default]
    Dynamic = 0,
    /// Held in place (left grip).
    Fixed = 1,
    /// Moved at the grip velocity in +x (right grip).
    Pulled = 2,
    /// Member of a rigid body (follows it).
    Member = 3,
}

/// Material pair of a bond, for accounting and effects.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BondClass {
    PvbPvb = 0,
    GlassPvb = 1,
    GlassGlass = 2,
    /// Bonds of the strip benchmark (`docs/benchmark.md`).
    Strip = 3,
}

/// Which law a bond uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Law {
    Soft,
    Parallel,
    Spring,
}

/// `Particles::body` of a particle that belongs to no rigid body.
pub const NO_BODY: u32 = u32::MAX;
/// `Particles::sheet` of a particle that belongs to no glass sheet.
pub const NO_SHEET: u8 = u8::MAX;

/// Particles, structure of arrays (the hot loops stream one quantity at a time).
#[derive(Debug, Default, Clone)]
pub struct Particles {
    /// Centre position, mm.
    pub x: Column,
    pub y: Column,
    /// Rotation angle, rad (counter-clockwise).
    pub angle: Column,
    /// Velocity, mm/s (half-step values v(t - dt/2) between steps).
    pub vx: Column,
    pub vy: Column,
    /// Angular velocity, rad/s.
    pub omega: Column,
    /// Force, N (zero between steps: the integrator clears what it consumes).
    pub fx: Column,
    pub fy: Column,
    /// Torque, N mm.
    pub torque: Column,
    /// Disk radius, mm.
    pub radius: Column,
    /// Mass (scaled), tonne.
    pub mass: Column,
    /// Moment of inertia (scaled), tonne mm^2.
    pub inertia: Column,
    /// 1 / mass and 1 / inertia (0 for massless particles): the integrator multiplies.
    pub inv_mass: Column,
    pub inv_inertia: Column,
    pub material: Vec<Material>,
    pub kind: Vec<Kinematics>,
    /// Glass sheet (0 bottom, 1 top) or `NO_SHEET`.
    pub sheet: Vec<u8>,
    /// Rigid body index or `NO_BODY`.
    pub body: Vec<u32>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Give every column its own page offset (`column.rs`: large arrays would otherwise all
    /// start at the same one and share L1 sets); `first` is the slot of the first column.
    /// Returns the next free slot. Values are unchanged.
    pub(super) fn place_columns(&mut self, first: usize) -> usize {
        let cols = [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.fx,
            &mut self.fy,
            &mut self.inv_mass,
            &mut self.angle,
            &mut self.omega,
            &mut self.torque,
            &mut self.inv_inertia,
            &mut self.radius,
            &mut self.mass,
            &mut self.inertia,
        ];
        let n = cols.len();
        for (s, c) in cols.into_iter().enumerate() {
            c.place(first + s);
        }
        first + n
    }

    /// Add a particle at rest at (x, y) mm with radius mm, mass tonne and inertia tonne mm^2;
    /// returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        x: f64,
        y: f64,
        radius: f64,
        mass: f64,
        inertia: f64,
        material: Material,
        kind: Kinematics,
        sheet: u8,
    ) -> u32 {
        let k = self.x.len() as u32;
        self.x.push(x);
        self.y.push(y);
        self.angle.push(0.0);
        self.vx.push(0.0);
        self.vy.push(0.0);
        self.omega.push(0.0);
        self.fx.push(0.0);
        self.fy.push(0.0);
        self.torque.push(0.0);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.inv_mass
            .push(if mass > 0.0 { 1.0 / mass } else { 0.0 });
        self.inv_inertia
            .push(if inertia > 0.0 { 1.0 / inertia } else { 0.0 });
        self.material.push(material);
        self.kind.push(kind);
        self.sheet.push(sheet);
        self.body.push(NO_BODY);
        k
    }
}

/// A rigid glass fragment: its members move with it.
#[derive(Debug, Clone, Default)]
pub struct Body {
    /// Centre of mass, mm.
    pub x: f64,
    pub y: f64,
    /// Rotation angle, rad.
    pub angle: f64,
    /// Velocity, mm/s, and angular velocity, rad/s.
    pub vx: f64,
    pub vy: f64,
    pub omega: f64,
    /// Mass, tonne, and moment of inertia, tonne mm^2 (of the whole glass rectangle).
    pub mass: f64,
    pub inertia: f64,
    /// Reference x-velocity for local damping, mm/s (see `World::affine_start`).
    pub vx_ref: f64,
    /// Force, N, and torque about the centre, N mm, gathered from the members.
    pub fx: f64,
    pub fy: f64,
    pub torque: f64,
    pub kind: Kinematics,
    pub sheet: u8,
    /// Half-length and half-height of the fragment rectangle, mm.
    pub half: [f64; 2],
    pub members: Vec<u32>,
    /// Member offsets from the centre in the body frame, mm.
    pub local: Vec<[f64; 2]>,
}

/// All bonds: compact hot part, extended part, state and class, grouped by law.
#[derive(Debug, Default, Clone)]
pub struct Bonds {
    pub core: Vec<BondCore>,
    pub ext: Vec<BondExt>,
    /// `bond::INTACT`, `SOFTENING`, `BROKEN_TENSION`, `BROKEN_SHEAR` or `REMOVED`.
    pub state: Vec<u8>,
    pub class: Vec<BondClass>,
    pub law: Vec<Law>,
    /// Index ranges of each law after `World::finalize` (bonds sorted by law, then i, then j).
    pub soft: Range<usize>,
    pub parallel: Range<usize>,
    pub spring: Range<usize>,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.core.len()
    }

    pub fn is_empty(&self) -> bool {
        self.core.is_empty()
    }

    pub fn push(&mut self, law: Law, class: BondClass, core: BondCore, ext: BondExt) {
        self.core.push(core);
        self.ext.push(ext);
        self.state.push(bond::INTACT);
        self.class.push(class);
        self.law.push(law);
    }

    /// Sort by (law, i, j) so each law is one contiguous, cache-friendly range.
    pub(super) fn finalize(&mut self) {
        let mut idx: Vec<usize> = (0..self.len()).collect();
        idx.sort_by_key(|&k| (self.law[k], self.core[k].i, self.core[k].j));
        let core = idx.iter().map(|&k| self.core[k]).collect();
        let ext = idx.iter().map(|&k| self.ext[k]).collect();
        let state = idx.iter().map(|&k| self.state[k]).collect();
        let class = idx.iter().map(|&k| self.class[k]).collect();
        let law: Vec<Law> = idx.iter().map(|&k| self.law[k]).collect();
        let count = |l: Law| law.iter().filter(|&&x| x == l).count();
        let (ns, np) = (count(Law::Soft), count(Law::Parallel));
        self.soft = 0..ns;
        self.parallel = ns..ns + np;
        self.spring = ns + np..law.len();
        self.core = core;
        self.ext = ext;
        self.state = state;
        self.class = class;
        self.law = law;
    }
}

/// Stiffness and friction of one unbonded material pair: normal and shear stiffness (N/mm),
/// friction coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    pub kn: f64,
    pub ks: f64,
    pub mu: f64,
}

/// Stiffness and friction of unbonded contacts, by material pair (`docs/physics.md`, Linear frictional
/// contact).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactModel {
    /// PVB effective modulus E*, MPa: kn = E* / (R1 + R2) * 2 min(R) t.
    pub pvb_emod_mpa: f64,
    /// PVB normal-to-shear stiffness ratio kn / ks.
    pub pvb_kratio: f64,
    pub pvb_friction: f64,
    /// Glass-PVB contact stiffness per area, N/mm^3.
    pub interface_kn_n_mm3: f64,
    pub interface_ks_n_mm3: f64,
    pub interface_friction: f64,
    /// Glass-glass contact (None = disabled, the paper's default; the `glass_contact` effect
    /// switches it on).
    pub glass: Option<ContactLaw>,
    /// Strip benchmark: one repulsive stiffness for every pair (N/mm), frictionless.
    pub strip_kn_n_mm: Option<f64>,
}

/// Loading state of the grips.
#[derive(Debug, Clone, Copy, Default)]
pub struct Grips {
    /// Target grip speed, mm/s.
    pub speed: f64,
    /// Grip displacement so far, mm.
    pub displacement: f64,
    /// Force on the pulled grip, N (reaction: - sum of fx on pulled particles/bodies).
    pub pulled_force: f64,
    /// Force on the fixed grip, N (sum of fx on fixed particles/bodies).
    pub fixed_force: f64,
}
