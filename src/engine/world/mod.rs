//! The DEM world: particles, rigid glass fragments, bonds, contacts, laws, time, and `step()`.
//! Pure and synchronous: no I/O, no threads, no allocation per step once the neighbour-list
//! buffers are warm. One concept per file:
//!
//! - `state.rs`: the containers (particles, bodies, bonds, contact stiffness table, grips);
//! - `column.rs`: one per-particle array, placed at its own page offset (cache sets);
//! - `neighbours.rs`: the Verlet list of unbonded candidate pairs;
//! - `kinematics.rs`: pair kinematics shared by the kernels and the run accumulator;
//! - `bond_forces.rs`: the bond kernels, one per law (soft bond, parallel bond, spring);
//! - `bond_simd.rs`: the soft and parallel bonds four at a time in AVX2 vectors (same bits);
//! - `contact_forces.rs`: the linear frictional contact kernel;
//! - `integrate.rs`: Cundall-damped leapfrog for particles and rigid bodies;
//! - `integrate_simd.rs`: the free particles' leapfrog four at a time in AVX2 vectors (same bits);
//! - `timestep.rs`: the stable time step and the law constants fixed with it;
//! - `energy.rs`: kinetic and strain energy;
//! - `loading.rs`: the steady (affine) start of the loading;
//! - `effect_api.rs`: what an effect may read and change (wrapped by `effects::Setup`/`Step`).
//!
//! One step (leapfrog form of velocity Verlet, as PFC; `docs/physics.md`, Time step and integration):
//!   0. effects' step hooks run at x(t) (they may set per-bond parallel tensions or add forces);
//!   1. forces from bonds (per law, contiguous ranges) and from unbonded contacts, at x(t),
//!      using half-step velocities v(t - dt/2) for the shear increments;
//!   2. rigid fragments gather their members' forces;
//!   3. v(t + dt/2) = v(t - dt/2) + dt F_damped / m,  x(t + dt) = x(t) + dt v(t + dt/2), where
//!      F_damped = F (1 - alpha sign(F (v - v_ref))) per degree of freedom (Cundall local
//!      damping on the velocity relative to the steady loading field v_ref of `affine_start`;
//!      v_ref = 0 for y and rotations); force arrays are cleared as they are consumed;
//!   4. members follow their fragment; the Verlet list is rebuilt when any particle has strayed
//!      more than half the skin from the monotone drift of `contact/drift.rs`.

mod bond_forces;
#[cfg(target_arch = "x86_64")]
mod bond_simd;
mod column;
mod contact_forces;
mod effect_api;
mod energy;
mod integrate;
#[cfg(target_arch = "x86_64")]
mod integrate_simd;
mod kinematics;
mod loading;
mod neighbours;
mod state;
mod timestep;

pub use state::{
    Body, BondClass, Bonds, ContactLaw, ContactModel, Grips, Kinematics, Law, Material, Particles,
    NO_BODY, NO_SHEET,
};

use crate::engine::bond::soft_bond;
use crate::engine::contact::drift::DriftFit;
use crate::engine::contact::linear::Contact;
use crate::engine::contact::neighbor::Grid;
use crate::engine::effects::{Effect, Step};
use column::Column;

/// The simulation state.
#[derive(Debug, Clone, Default)]
pub struct World {
    pub particles: Particles,
    pub bodies: Vec<Body>,
    pub bonds: Bonds,
    /// Unbonded candidate pairs (the Verlet list), sorted by (i, j).
    pub contacts: Vec<Contact>,
    pub soft_law: Option<soft_bond::SoftLaw>,
    /// Moment-contribution factor of the parallel bonds' peripheral stress (PFC `pb_mcf`), 1.
    pub parallel_moment_factor: f64,
    pub contact_model: ContactModel,
    /// Out-of-plane thickness of every disk, mm.
    pub thickness: f64,
    /// Hexagonal-lattice contact stiffness of the glass (kn, ks), N/mm: the scale of the
    /// optional glass-glass contact.
    pub glass_lattice_stiffness: (f64, f64),
    /// Time step, s; time, s; steps taken.
    pub dt: f64,
    pub time: f64,
    pub steps: u64,
    /// Local damping coefficient alpha, 1.
    pub damping: f64,
    /// Reference x-velocity per particle for local damping, mm/s: the sign test of Cundall
    /// damping uses the velocity relative to the steady loading field set by `affine_start`
    /// (zero from `finalize` until then: absolute velocities).
    damp_ref_vx: Column,
    pub grips: Grips,
    /// Crack positions (sheet, x in mm) and the specimen ends (0 and `length`).
    pub cracks: Vec<(u8, f64)>,
    /// Specimen length, mm.
    pub length: f64,
    /// Factor on the soft-bond stiffness in the stable time-step estimate, 1: an effect that
    /// adds a parallel branch of relative stiffness g to every soft bond sets 1 + g.
    pub soft_dt_stiffness_factor: f64,
    pub removed_by_effects: u64,
    /// Number of bonds broken so far during loading.
    pub broken_count: u64,
    // Verlet list
    grid: Grid,
    /// Verlet skin, mm.
    pub skin: f64,
    x_ref: Column,
    y_ref: Column,
    /// Monotone x-drift per particle (mm/s) and the time of the last rebuild (s): the list is
    /// checked on displacements relative to this drift (`contact/drift.rs`).
    drift_vx: Column,
    t_ref: f64,
    drift_fit: DriftFit,
    /// The force and torque arrays are all zero (`integrate` clears them as it consumes them,
    /// which saves `step` a separate clearing pass over memory).
    forces_zero: bool,
    rebuild: bool,
    pub rebuilds: u64,
    /// Bond adjacency (CSR): `adj[adj_start[k]..adj_start[k + 1]]` = (partner, bond) of k.
    adj_start: Vec<u32>,
    adj: Vec<(u32, u32)>,
    old_contacts: Vec<Contact>,
    /// Pairs whose bond broke this step: they join the contact list at the end of the step
    /// (where a rebuild would have put them) instead of forcing a full rebuild.
    freed: Vec<(u32, u32)>,
    /// Run the AVX2 kernels (`bond_simd.rs`, `integrate_simd.rs`): set by `finalize` where the
    /// CPU has AVX2.
    /// They give the bits of the scalar kernels, so this changes the speed only.
    simd: bool,
    /// The particles' kinematics packed one cache line per particle for the AVX2 bond kernels
    /// (`bond_simd::KinRows`), refreshed at the start of each step's bond forces.
    #[cfg(target_arch = "x86_64")]
    kin: bond_simd::KinRows,
}

impl World {
    /// An empty world with the given out-of-plane thickness (mm).
    pub fn new(thickness: f64) -> Self {
        World {
            thickness,
            parallel_moment_factor: 1.0,
            soft_dt_stiffness_factor: 1.0,
            skin: 0.05,
            ..Default::default()
        }
    }

    /// Is the particle free to move (directly or through a dynamic body)?
    #[inline]
    fn mobile(&self, k: usize) -> bool {
        match self.particles.kind[k] {
            Kinematics::Dynamic => true,
            Kinematics::Member => {
                self.bodies[self.particles.body[k] as usize].kind == Kinematics::Dynamic
            }
            _ => false,
        }
    }

    /// Make particle `k` a member of body `b` (its offset is taken from the current positions).
    pub fn attach(&mut self, k: u32, b: usize) {
        let body = &mut self.bodies[b];
        let (c, s) = (body.angle.cos(), body.angle.sin());
        let p = &mut self.particles;
        let (dx, dy) = (p.x[k as usize] - body.x, p.y[k as usize] - body.y);
        body.members.push(k);
        body.local.push([c * dx + s * dy, -s * dx + c * dy]);
        p.kind[k as usize] = Kinematics::Member;
        p.body[k as usize] = b as u32;
    }

    /// Finish construction: group bonds by law, build adjacency and the first neighbour list.
    /// Call after all particles, bodies and bonds exist, before effects and `prepare`.
    pub fn finalize(&mut self) {
        self.bonds.finalize();
        let r = &self.particles.radius;
        for (c, e) in self.bonds.core.iter().zip(self.bonds.ext.iter_mut()) {
            let (ri, rj) = (r[c.i as usize], r[c.j as usize]);
            e.arm_i = ri / (ri + rj);
        }
        self.build_adjacency();
        self.set_simd(true);
        let n = self.particles.len();
        self.damp_ref_vx.clear();
        self.damp_ref_vx.resize(n, 0.0);
        // the per-particle arrays at distinct page offsets (`column.rs`), the Verlet
        // references sized first so that refilling them keeps their placement
        let next = self.particles.place_columns(0);
        for (s, c) in [
            &mut self.x_ref,
            &mut self.y_ref,
            &mut self.drift_vx,
            &mut self.damp_ref_vx,
        ]
        .into_iter()
        .enumerate()
        {
            c.resize(n, 0.0);
            c.place(next + s);
        }
        let rmin = self
            .particles
            .radius
            .iter()
            .cloned()
            .fold(f64::MAX, f64::min);
        if rmin.is_finite() {
            self.skin = 1.0 * rmin;
        }
        self.rebuild_neighbours();
    }

    /// Use the AVX2 bond kernels if `on` and the CPU has AVX2 (the default after `finalize`);
    /// `false` runs the scalar kernels, e.g. to check that both give the same bits. Returns
    /// whether the AVX2 kernels are in use.
    pub fn set_simd(&mut self, on: bool) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            self.simd = on && std::arch::is_x86_feature_detected!("avx2");
        }
        self.simd
    }

    /// Bond adjacency in CSR form (counting sort by particle).
    fn build_adjacency(&mut self) {
        let n = self.particles.len();
        let mut deg = vec![0u32; n + 1];
        for c in &self.bonds.core {
            deg[c.i as usize + 1] += 1;
            deg[c.j as usize + 1] += 1;
        }
        for k in 0..n {
            deg[k + 1] += deg[k];
        }
        let mut fill = deg.clone();
        self.adj = vec![(0, 0); self.bonds.len() * 2];
        for (b, c) in self.bonds.core.iter().enumerate() {
            self.adj[fill[c.i as usize] as usize] = (c.j, b as u32);
            fill[c.i as usize] += 1;
            self.adj[fill[c.j as usize] as usize] = (c.i, b as u32);
            fill[c.j as usize] += 1;
        }
        self.adj_start = deg;
    }

    /// Bond indices of particle `k` with their partner.
    pub fn bonds_of(&self, k: usize) -> &[(u32, u32)] {
        &self.adj[self.adj_start[k] as usize..self.adj_start[k + 1] as usize]
    }

    /// Zero and recompute all bond and contact forces at the current positions and half-step
    /// velocities (phase 1 of `step`; public so tests can check the laws through the geometry).
    pub fn compute_forces(&mut self) {
        self.clear_forces();
        self.accumulate_forces();
    }

    /// Zero the force and torque arrays unless `integrate` already left them zero.
    fn clear_forces(&mut self) {
        if !self.forces_zero {
            let p = &mut self.particles;
            let n = p.len();
            p.fx[..n].fill(0.0);
            p.fy[..n].fill(0.0);
            p.torque[..n].fill(0.0);
            self.forces_zero = true;
        }
    }

    /// Add bond and contact forces onto the force arrays.
    fn accumulate_forces(&mut self) {
        self.forces_zero = false;
        self.bond_forces();
        self.contact_forces();
    }

    /// Advance one time step.
    pub fn step(&mut self, effects: &mut [Box<dyn Effect>]) {
        self.clear_forces();
        if !effects.is_empty() {
            let mut ctx = Step::new(self);
            for e in effects.iter_mut() {
                e.step(&mut ctx);
            }
        }
        // an effect that changed what interacts asks for a full rebuild; strays found by
        // `integrate` only need their own pairs looked up again
        let full_rebuild = self.rebuild;
        self.accumulate_forces();
        self.integrate();
        self.steps += 1;
        self.time += self.dt;
        if full_rebuild {
            self.freed.clear();
            self.rebuild_neighbours();
        } else if self.rebuild {
            self.update_neighbours();
        } else if !self.freed.is_empty() {
            self.add_freed_pairs();
        }
    }
}
