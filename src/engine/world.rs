//! The DEM world: particles (structure of arrays), rigid glass fragments, bonds, contacts, laws,
//! time, and `step()`. Pure and synchronous: no I/O, no threads, no allocation per step once the
//! neighbour-list buffers are warm.
//!
//! One step (leapfrog form of velocity Verlet, as PFC; physics-spec 4):
//!   1. forces from bonds (per law, contiguous ranges) and from unbonded contacts, at x(t),
//!      using half-step velocities v(t - dt/2) for the shear increments;
//!   2. effects may add forces;
//!   3. rigid fragments gather their members' forces;
//!   4. v(t + dt/2) = v(t - dt/2) + dt F_damped / m,  x(t + dt) = x(t) + dt v(t + dt/2), where
//!      F_damped = F (1 - alpha sign(F (v - v_ref))) per degree of freedom (Cundall local
//!      damping on the velocity relative to the steady loading field v_ref of `affine_start`;
//!      v_ref = 0 for y and rotations); force arrays are cleared as they are consumed;
//!   5. members follow their fragment; the Verlet list is rebuilt when any particle has strayed
//!      more than half the skin from the monotone drift of `contact/drift.rs`.

use crate::engine::bond::{self, parallel_bond, soft_bond, spring, BondCore, BondExt, LawOut};
use crate::engine::contact::drift::DriftFit;
use crate::engine::contact::linear::{self, Contact};
use crate::engine::contact::neighbor::Grid;
use crate::engine::effects::Effect;
use std::ops::Range;

/// Material codes.
pub const GLASS: u8 = 0;
pub const PVB: u8 = 1;

/// Kinematic kinds of particles and bodies.
pub const DYNAMIC: u8 = 0;
/// Held in place (left grip).
pub const FIXED: u8 = 1;
/// Moved at the grip velocity in +x (right grip).
pub const PULLED: u8 = 2;
/// Member of a rigid body (follows it).
pub const MEMBER: u8 = 3;

pub const NO_BODY: u32 = u32::MAX;
pub const NO_SHEET: u8 = u8::MAX;

/// Bond classes (material pair), for accounting and effects.
pub const PVB_PVB: u8 = 0;
pub const GLASS_PVB: u8 = 1;
pub const GLASS_GLASS: u8 = 2;
pub const STRIP: u8 = 3;

/// Which law a bond uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Law {
    Soft,
    Parallel,
    Spring,
}

/// Particles, structure of arrays. Lengths in mm, masses in tonne, forces in N.
#[derive(Debug, Default, Clone)]
pub struct Particles {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub th: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub w: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub tq: Vec<f64>,
    pub r: Vec<f64>,
    pub m: Vec<f64>,
    pub inertia: Vec<f64>,
    /// 1 / m and 1 / inertia (0 for massless particles): the integrator multiplies.
    pub inv_m: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    pub mat: Vec<u8>,
    pub kin: Vec<u8>,
    /// Glass sheet (0 bottom, 1 top) or NO_SHEET.
    pub sheet: Vec<u8>,
    pub body: Vec<u32>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Add a particle at rest; returns its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        x: f64,
        y: f64,
        r: f64,
        m: f64,
        inertia: f64,
        mat: u8,
        kin: u8,
        sheet: u8,
    ) -> u32 {
        let k = self.x.len() as u32;
        self.x.push(x);
        self.y.push(y);
        self.th.push(0.0);
        self.vx.push(0.0);
        self.vy.push(0.0);
        self.w.push(0.0);
        self.fx.push(0.0);
        self.fy.push(0.0);
        self.tq.push(0.0);
        self.r.push(r);
        self.m.push(m);
        self.inertia.push(inertia);
        self.inv_m.push(if m > 0.0 { 1.0 / m } else { 0.0 });
        self.inv_inertia
            .push(if inertia > 0.0 { 1.0 / inertia } else { 0.0 });
        self.mat.push(mat);
        self.kin.push(kin);
        self.sheet.push(sheet);
        self.body.push(NO_BODY);
        k
    }
}

/// A rigid glass fragment.
#[derive(Debug, Clone, Default)]
pub struct Body {
    pub x: f64,
    pub y: f64,
    pub th: f64,
    pub vx: f64,
    pub vy: f64,
    pub w: f64,
    pub m: f64,
    pub inertia: f64,
    /// Reference x-velocity for local damping, mm/s (see `World::damp_ref_vx`).
    pub vx_ref: f64,
    pub fx: f64,
    pub fy: f64,
    pub tq: f64,
    pub kin: u8,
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
    pub state: Vec<u8>,
    pub class: Vec<u8>,
    pub law: Vec<Law>,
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

    pub fn push(&mut self, law: Law, class: u8, core: BondCore, ext: BondExt) {
        self.core.push(core);
        self.ext.push(ext);
        self.state.push(bond::INTACT);
        self.class.push(class);
        self.law.push(law);
    }

    /// Sort by (law, i, j) so each law is one contiguous, cache-friendly range.
    fn finalize(&mut self) {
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

/// Stiffness and friction of unbonded contacts, by material pair.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactModel {
    /// PVB effective modulus E*, MPa: kn = E* / (R1 + R2) * 2 min(R) t.
    pub pvb_emod: f64,
    pub pvb_kratio: f64,
    pub pvb_mu: f64,
    /// Glass-PVB contact stiffness per area, N/mm^3.
    pub int_kn: f64,
    pub int_ks: f64,
    pub int_mu: f64,
    /// Glass-glass contact (None = disabled, the paper's default): kn, ks (N/mm), mu.
    pub glass: Option<(f64, f64, f64)>,
    /// Strip benchmark: one repulsive stiffness for every pair (N/mm), frictionless.
    pub strip_kn: Option<f64>,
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

/// The simulation state.
#[derive(Debug, Clone, Default)]
pub struct World {
    pub p: Particles,
    pub bodies: Vec<Body>,
    pub bonds: Bonds,
    pub contacts: Vec<Contact>,
    pub soft_law: Option<soft_bond::SoftLaw>,
    /// Moment-contribution factor of parallel bonds.
    pub pb_mcf: f64,
    pub cm: ContactModel,
    /// Out-of-plane thickness of every disk, mm.
    pub thickness: f64,
    /// Hexagonal-lattice contact stiffness of the glass, N/mm (kn, ks), for glass contact.
    pub glass_hex: (f64, f64),
    pub dt: f64,
    pub time: f64,
    pub steps: u64,
    /// Local damping coefficient alpha.
    pub damping: f64,
    /// Reference x-velocity per particle for local damping, mm/s: the sign test of Cundall
    /// damping uses the velocity relative to the steady loading field set by `affine_start`
    /// (zero from `finalize` until then: absolute velocities).
    damp_ref_vx: Vec<f64>,
    pub grips: Grips,
    /// Crack positions (sheet, x in mm) and the specimen ends (0 and `length`).
    pub cracks: Vec<(u8, f64)>,
    pub length: f64,
    /// Pending Maxwell branch (ratio, tau_s) set by `pvb_rate`; turned into the law by `prepare`.
    pub pvb_maxwell: Option<(f64, f64)>,
    pub removed_by_effects: u64,
    /// Number of bonds broken so far during loading.
    pub broken_count: u64,
    // Verlet list
    grid: Grid,
    pub skin: f64,
    x_ref: Vec<f64>,
    y_ref: Vec<f64>,
    /// Monotone x-drift per particle (mm/s) and the time of the last rebuild (s): the list is
    /// checked on displacements relative to this drift (`contact/drift.rs`).
    drift_vx: Vec<f64>,
    t_ref: f64,
    drift_fit: DriftFit,
    /// The force and torque arrays are all zero (`integrate` clears them as it consumes them,
    /// which saves `step` a separate clearing pass over memory).
    forces_zero: bool,
    rebuild: bool,
    pub rebuilds: u64,
    adj_start: Vec<u32>,
    adj: Vec<(u32, u32)>,
    old_contacts: Vec<Contact>,
    /// Pairs whose bond broke this step: they join the contact list at the end of the step
    /// (where a rebuild would have put them) instead of forcing a full rebuild.
    freed: Vec<(u32, u32)>,
}

/// Kinematics of a pair for the bond and contact kernels.
struct PairKin {
    nx: f64,
    ny: f64,
    d: f64,
    li: f64,
    lj: f64,
    dus: f64,
    theta: f64,
}

#[inline(always)]
fn pair_kin(p: &Particles, i: usize, j: usize, arm_i: f64, dt: f64) -> PairKin {
    let dx = p.x[j] - p.x[i];
    let dy = p.y[j] - p.y[i];
    let d = (dx * dx + dy * dy).sqrt().max(1e-12);
    let inv_d = 1.0 / d;
    let (nx, ny) = (dx * inv_d, dy * inv_d);
    // contact point splits the centre distance in proportion to the radii (arm_i = Ri / (Ri +
    // Rj), fixed per pair), so a rigid rotation of a stretched pair produces no shear
    let li = d * arm_i;
    let lj = d - li;
    let dvx = (p.vx[j] + p.w[j] * lj * ny) - (p.vx[i] - p.w[i] * li * ny);
    let dvy = (p.vy[j] - p.w[j] * lj * nx) - (p.vy[i] + p.w[i] * li * nx);
    let vt = -dvx * ny + dvy * nx;
    PairKin {
        nx,
        ny,
        d,
        li,
        lj,
        dus: vt * dt,
        theta: p.th[j] - p.th[i],
    }
}

/// Force and torque on particle `i` of the current run of bonds, held in registers and stored
/// once per run. Bonds are sorted by i, so consecutive bonds share i; accumulating `fx[i] +=`
/// through memory would chain every bond of the run on store-to-load latency. Same additions in
/// the same order (bit-identical); no bond of the run writes i through j, since j != i.
struct RunAcc {
    i: usize,
    fx: f64,
    fy: f64,
    tq: f64,
}

impl RunAcc {
    const EMPTY: RunAcc = RunAcc {
        i: usize::MAX,
        fx: 0.0,
        fy: 0.0,
        tq: 0.0,
    };

    /// Make `i` the current particle (storing the previous one).
    #[inline(always)]
    fn enter(&mut self, p: &mut Particles, i: usize) {
        if i != self.i {
            self.flush(p);
            *self = RunAcc {
                i,
                fx: p.fx[i],
                fy: p.fy[i],
                tq: p.tq[i],
            };
        }
    }

    #[inline(always)]
    fn flush(&self, p: &mut Particles) {
        if self.i != usize::MAX {
            p.fx[self.i] = self.fx;
            p.fy[self.i] = self.fy;
            p.tq[self.i] = self.tq;
        }
    }

    /// Apply tension `t`, shear `fs` (on j along the tangent) and moment `m` to the pair, with
    /// particle i in the accumulator.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn apply(
        &mut self,
        p: &mut Particles,
        i: usize,
        j: usize,
        k: &PairKin,
        t: f64,
        fs: f64,
        m: f64,
    ) {
        self.enter(p, i);
        let fxj = -t * k.nx - fs * k.ny;
        let fyj = -t * k.ny + fs * k.nx;
        p.fx[j] += fxj;
        p.fy[j] += fyj;
        self.fx -= fxj;
        self.fy -= fyj;
        p.tq[j] += -k.lj * fs - m;
        self.tq += -k.li * fs + m;
    }
}

impl World {
    /// An empty world with the given out-of-plane thickness (mm).
    pub fn new(thickness: f64) -> Self {
        World {
            thickness,
            pb_mcf: 1.0,
            skin: 0.05,
            ..Default::default()
        }
    }

    /// Is the particle free to move (directly or through a dynamic body)?
    #[inline]
    fn mobile(&self, k: usize) -> bool {
        match self.p.kin[k] {
            DYNAMIC => true,
            MEMBER => self.bodies[self.p.body[k] as usize].kin == DYNAMIC,
            _ => false,
        }
    }

    /// Make particle `k` a member of body `b` (its offset is taken from the current positions).
    pub fn attach(&mut self, k: u32, b: usize) {
        let body = &mut self.bodies[b];
        let (c, s) = (body.th.cos(), body.th.sin());
        let (dx, dy) = (self.p.x[k as usize] - body.x, self.p.y[k as usize] - body.y);
        body.members.push(k);
        body.local.push([c * dx + s * dy, -s * dx + c * dy]);
        self.p.kin[k as usize] = MEMBER;
        self.p.body[k as usize] = b as u32;
    }

    /// Finish construction: group bonds by law, build adjacency and the first neighbour list.
    /// Call after all particles, bodies and bonds exist, before effects and `prepare`.
    pub fn finalize(&mut self) {
        self.bonds.finalize();
        for (c, e) in self.bonds.core.iter().zip(self.bonds.ext.iter_mut()) {
            let (ri, rj) = (self.p.r[c.i as usize], self.p.r[c.j as usize]);
            e.arm_i = ri / (ri + rj);
        }
        let n = self.p.len();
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
        self.damp_ref_vx = vec![0.0; n];
        let rmin = self.p.r.iter().cloned().fold(f64::MAX, f64::min);
        if rmin.is_finite() {
            self.skin = 1.0 * rmin;
        }
        self.rebuild_neighbours();
    }

    /// Bond indices of particle `k` with their partner.
    pub fn bonds_of(&self, k: usize) -> &[(u32, u32)] {
        &self.adj[self.adj_start[k] as usize..self.adj_start[k + 1] as usize]
    }

    fn intact_bond_between(&self, i: usize, j: usize) -> bool {
        self.bonds_of(i)
            .iter()
            .any(|&(o, b)| o as usize == j && bond::carries_load(self.bonds.state[b as usize]))
    }

    /// Contact parameters for a pair, or None if such pairs do not interact when unbonded.
    fn contact_params(&self, i: usize, j: usize) -> Option<(f64, f64, f64)> {
        let p = &self.p;
        if let Some(k) = self.cm.strip_kn {
            return Some((k, 0.0, 0.0));
        }
        let (ri, rj) = (p.r[i], p.r[j]);
        let a = 2.0 * ri.min(rj) * self.thickness;
        match (p.mat[i], p.mat[j]) {
            (PVB, PVB) => {
                let kn = self.cm.pvb_emod / (ri + rj) * a;
                Some((kn, kn / self.cm.pvb_kratio, self.cm.pvb_mu))
            }
            (GLASS, GLASS) => self.cm.glass,
            _ => Some((self.cm.int_kn * a, self.cm.int_ks * a, self.cm.int_mu)),
        }
    }

    /// The contact pair (i < j) would form if close, or None for pairs that never interact
    /// unbonded: both held, same rigid fragment, still bonded, or a material pair without contact.
    fn unbonded_contact(&self, i: usize, j: usize) -> Option<Contact> {
        let p = &self.p;
        if !self.mobile(i) && !self.mobile(j) {
            return None;
        }
        if p.body[i] != NO_BODY && p.body[i] == p.body[j] {
            return None;
        }
        if self.intact_bond_between(i, j) {
            return None;
        }
        let (kn, ks, mu) = self.contact_params(i, j)?;
        Some(Contact {
            i: i as u32,
            j: j as u32,
            kn,
            ks,
            mu,
            fs: 0.0,
            arm_i: p.r[i] / (p.r[i] + p.r[j]),
        })
    }

    /// Rebuild the Verlet list of unbonded candidate pairs, keeping shear forces of pairs that
    /// stay in the list.
    pub fn rebuild_neighbours(&mut self) {
        let n = self.p.len();
        let rmax = self.p.r.iter().cloned().fold(0.0, f64::max);
        let skin = self.skin;
        let mut grid = std::mem::take(&mut self.grid);
        grid.build(&self.p.x, &self.p.y, 2.0 * rmax + skin);
        std::mem::swap(&mut self.old_contacts, &mut self.contacts);
        let mut fresh = std::mem::take(&mut self.contacts);
        fresh.clear();
        grid.for_each_pair(|i, j| {
            let p = &self.p;
            let cut = p.r[i] + p.r[j] + skin;
            let (dx, dy) = (p.x[j] - p.x[i], p.y[j] - p.y[i]);
            if dx * dx + dy * dy >= cut * cut {
                return;
            }
            if let Some(c) = self.unbonded_contact(i, j) {
                fresh.push(c);
            }
        });
        fresh.sort_unstable_by_key(|c| (c.i, c.j));
        // carry shear forces over (both lists sorted by pair)
        let old = &self.old_contacts;
        let mut o = 0;
        for c in fresh.iter_mut() {
            while o < old.len() && (old[o].i, old[o].j) < (c.i, c.j) {
                o += 1;
            }
            if o < old.len() && (old[o].i, old[o].j) == (c.i, c.j) {
                c.fs = old[o].fs;
            }
        }
        self.contacts = fresh;
        self.grid = grid;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(&self.p.x);
        self.y_ref.clear();
        self.y_ref.extend_from_slice(&self.p.y);
        // drift bins of a few cells: fine enough to follow each fragment's velocity
        let bin_mm = 2.0 * (2.0 * rmax + skin);
        self.drift_fit
            .fit(&self.p.x, &self.p.vx, bin_mm, &mut self.drift_vx);
        self.t_ref = self.time;
        self.rebuild = false;
        self.rebuilds += 1;
        debug_assert_eq!(self.x_ref.len(), n);
    }

    /// Stable time step from mass and stiffness (physics-spec 4): min over particles and rigid
    /// bodies of sqrt(m / k_tran) and sqrt(I / k_rot), with k summed over the bonds of the
    /// particle plus an allowance of two contacts.
    pub fn critical_dt(&self) -> f64 {
        let n = self.p.len();
        let mut kt = vec![0.0; n];
        let mut kr = vec![0.0; n];
        let visco = self.pvb_maxwell.map(|(g, _)| 1.0 + g).unwrap_or(1.0);
        for b in 0..self.bonds.len() {
            if !bond::carries_load(self.bonds.state[b]) {
                continue;
            }
            let c = &self.bonds.core[b];
            let e = &self.bonds.ext[b];
            let scale = if self.bonds.law[b] == Law::Soft {
                visco
            } else {
                1.0
            };
            let k = (c.kn_a + e.ks_a) * scale;
            for (a, o) in [(c.i as usize, c.j as usize), (c.j as usize, c.i as usize)] {
                let arm = c.d0 * self.p.r[a] / (self.p.r[a] + self.p.r[o]);
                kt[a] += k;
                kr[a] += (e.kn_i + e.ks_a * arm * arm) * scale;
            }
        }
        for k in 0..n {
            let (kn, ks, _) = self.contact_params(k, k).unwrap_or((0.0, 0.0, 0.0));
            kt[k] += 2.0 * (kn + ks);
            kr[k] += 2.0 * ks * self.p.r[k] * self.p.r[k];
        }
        let mut dt = f64::MAX;
        for k in 0..n {
            if self.p.kin[k] != DYNAMIC {
                continue;
            }
            if kt[k] > 0.0 {
                dt = dt.min((self.p.m[k] / kt[k]).sqrt());
            }
            if kr[k] > 0.0 {
                dt = dt.min((self.p.inertia[k] / kr[k]).sqrt());
            }
        }
        for b in &self.bodies {
            if b.kin != DYNAMIC {
                continue;
            }
            let (mut t, mut r) = (0.0, 0.0);
            for (k, &mbr) in b.members.iter().enumerate() {
                let l = b.local[k];
                t += kt[mbr as usize];
                r += kr[mbr as usize] + kt[mbr as usize] * (l[0] * l[0] + l[1] * l[1]);
            }
            if t > 0.0 {
                dt = dt.min((b.m / t).sqrt());
            }
            if r > 0.0 {
                dt = dt.min((b.inertia / r).sqrt());
            }
        }
        dt
    }

    /// Fix the time step and derived law constants. Call after effects' set-up.
    pub fn prepare(&mut self, dt: f64) {
        self.dt = dt;
        if let (Some(law), Some((g, tau))) = (self.soft_law.as_mut(), self.pvb_maxwell) {
            let e = (-dt / tau).exp();
            law.maxwell = Some((e, g * (1.0 - e) / (dt / tau)));
            for b in self.bonds.soft.clone() {
                self.bonds.ext[b].un_prev = 0.0;
                self.bonds.ext[b].h = 0.0;
            }
        }
    }

    /// Start the loading in steady motion instead of from rest (as the strip benchmark and usual
    /// quasi-static DEM practice). Each glass fragment moves as a whole at the affine velocity of
    /// its centre, `speed * x_centre / length` (clamped fragment 0, pulled fragment `speed`);
    /// free PVB particles take the mean velocity of the fragments of both sheets at their
    /// abscissa, or `speed * x / length` without glass. This removes the start-up stress wave
    /// whose amplitude grows with speed and mass scaling.
    pub fn affine_start(&mut self, speed: f64) {
        let len = self.length.max(1e-12);
        let frag_v = |sheet: u8, x: f64| -> Option<f64> {
            let mut cuts: Vec<f64> = self
                .cracks
                .iter()
                .filter(|c| c.0 == sheet)
                .map(|c| c.1)
                .collect();
            if cuts.is_empty() {
                return None;
            }
            cuts.sort_by(f64::total_cmp);
            let k = cuts.iter().filter(|&&c| c <= x).count();
            let a = if k == 0 { 0.0 } else { cuts[k - 1] };
            let b = if k == cuts.len() { len } else { cuts[k] };
            Some(if k == 0 {
                0.0
            } else if k == cuts.len() {
                speed
            } else {
                speed * 0.5 * (a + b) / len
            })
        };
        for b in self.bodies.iter_mut() {
            b.vx = match b.kin {
                DYNAMIC => speed * b.x / len,
                PULLED => speed,
                _ => 0.0,
            };
            b.vx_ref = b.vx;
        }
        let mut vx = self.p.vx.clone();
        for (k, v) in vx.iter_mut().enumerate() {
            if self.p.kin[k] != DYNAMIC {
                continue;
            }
            let x = self.p.x[k];
            *v = if self.p.mat[k] == GLASS && self.p.sheet[k] != NO_SHEET {
                frag_v(self.p.sheet[k], x).unwrap_or(speed * x / len)
            } else {
                match (frag_v(0, x), frag_v(1, x)) {
                    (Some(a), Some(b)) => 0.5 * (a + b),
                    _ => speed * x / len,
                }
            };
        }
        self.p.vx = vx;
        // members follow their bodies
        for b in &self.bodies {
            for &m in &b.members {
                self.p.vx[m as usize] = b.vx;
            }
        }
        self.damp_ref_vx.clear();
        self.damp_ref_vx.extend_from_slice(&self.p.vx);
        // the drift of the Verlet check may only change at a rebuild
        self.rebuild_neighbours();
    }

    /// Zero and recompute all bond and contact forces at the current positions and half-step
    /// velocities (phase 1 of `step`; public so tests can check the laws through the geometry).
    pub fn compute_forces(&mut self) {
        self.forces_zero = false;
        self.accumulate_forces();
    }

    /// Add bond and contact forces onto cleared arrays (clearing them first unless `integrate`
    /// already left them zero).
    fn accumulate_forces(&mut self) {
        if !self.forces_zero {
            let n = self.p.len();
            self.p.fx[..n].fill(0.0);
            self.p.fy[..n].fill(0.0);
            self.p.tq[..n].fill(0.0);
        }
        self.forces_zero = false;
        self.bond_forces();
        self.contact_forces();
    }

    /// Can any interaction produce a torque? Central springs and frictionless contacts (the strip
    /// benchmark) cannot, so the rotational degrees of freedom stay at rest and are skipped.
    #[inline]
    fn torques(&self) -> bool {
        !(self.bonds.soft.is_empty()
            && self.bonds.parallel.is_empty()
            && self.cm.strip_kn.is_some())
    }

    /// Advance one time step.
    pub fn step(&mut self, effects: &[Box<dyn Effect>]) {
        self.accumulate_forces();
        for e in effects {
            e.step(self);
        }
        self.integrate();
        self.steps += 1;
        self.time += self.dt;
        if self.rebuild {
            self.freed.clear();
            self.rebuild_neighbours();
        } else if !self.freed.is_empty() {
            self.add_freed_pairs();
        }
    }

    /// Insert the pairs freed by broken bonds into the (sorted) contact list, with the filters of
    /// `rebuild_neighbours` except the distance one: a listed pair that is apart contributes
    /// nothing, so forces are exactly those a full rebuild would give (same pairs in contact,
    /// same order), and the Verlet list stays valid because its reference positions are kept.
    fn add_freed_pairs(&mut self) {
        let mut freed = std::mem::take(&mut self.freed);
        for &(a, b) in &freed {
            let (i, j) = (a.min(b) as usize, a.max(b) as usize);
            let Some(c) = self.unbonded_contact(i, j) else {
                continue;
            };
            if let Err(at) = self
                .contacts
                .binary_search_by_key(&(c.i, c.j), |o| (o.i, o.j))
            {
                self.contacts.insert(at, c);
            }
        }
        freed.clear();
        self.freed = freed;
    }

    fn bond_forces(&mut self) {
        let dt = self.dt;
        let mut broke = 0u64;
        let Bonds {
            core,
            ext,
            state,
            soft,
            parallel,
            spring,
            ..
        } = &mut self.bonds;
        let freed = &mut self.freed;
        let p = &mut self.p;
        let mut acc = RunAcc::EMPTY;
        if let Some(law) = self.soft_law {
            for b in soft.clone() {
                let st = state[b];
                if !bond::carries_load(st) {
                    continue;
                }
                let c = &core[b];
                let (i, j) = (c.i as usize, c.j as usize);
                let k = pair_kin(p, i, j, ext[b].arm_i, dt);
                let o = soft_bond::update(c, &mut ext[b], st, k.d - c.d0, k.dus, k.theta, &law);
                state[b] = o.state;
                if bond::carries_load(o.state) {
                    acc.apply(p, i, j, &k, o.t, o.fs, o.m);
                } else {
                    broke += 1;
                    freed.push((c.i, c.j));
                }
            }
        }
        let mcf = self.pb_mcf;
        for b in parallel.clone() {
            if state[b] != bond::INTACT {
                continue;
            }
            let c = &core[b];
            let (i, j) = (c.i as usize, c.j as usize);
            let k = pair_kin(p, i, j, ext[b].arm_i, dt);
            let o: LawOut = parallel_bond::update(c, &mut ext[b], k.d - c.d0, k.dus, k.theta, mcf);
            state[b] = o.state;
            if o.state == bond::INTACT {
                acc.apply(p, i, j, &k, o.t, o.fs, o.m);
            } else {
                broke += 1;
                freed.push((c.i, c.j));
            }
        }
        acc.flush(p);
        // central springs: no shear, no moment, no lever arms -> the lean kernel of the benchmark:
        // the `RunAcc` scheme on pre-cut x/y/fx/fy slices, without the torque that springs lack
        let n = p.len();
        let (px, py, fx, fy) = (&p.x[..n], &p.y[..n], &mut p.fx[..n], &mut p.fy[..n]);
        let (mut cur, mut fxi, mut fyi) = (usize::MAX, 0.0, 0.0);
        for (b, c) in core[spring.clone()].iter().enumerate() {
            let b = spring.start + b;
            if state[b] != bond::INTACT {
                continue;
            }
            let (i, j) = (c.i as usize, c.j as usize);
            if i != cur {
                if cur != usize::MAX {
                    fx[cur] = fxi;
                    fy[cur] = fyi;
                }
                (cur, fxi, fyi) = (i, fx[i], fy[i]);
            }
            let dx = px[j] - px[i];
            let dy = py[j] - py[i];
            let d = (dx * dx + dy * dy).sqrt();
            match spring::tension(c, d - c.d0) {
                Some(t) => {
                    let f = t / d;
                    fxi += f * dx;
                    fyi += f * dy;
                    fx[j] -= f * dx;
                    fy[j] -= f * dy;
                }
                None => {
                    state[b] = bond::BROKEN_TENSION;
                    broke += 1;
                    freed.push((c.i, c.j));
                }
            }
        }
        if cur != usize::MAX {
            fx[cur] = fxi;
            fy[cur] = fyi;
        }
        // the freed pairs enter the contact list at the end of the step (`add_freed_pairs`)
        self.broken_count += broke;
    }

    fn contact_forces(&mut self) {
        let dt = self.dt;
        let p = &mut self.p;
        // contacts are sorted by (i, j) like the bonds
        let mut acc = RunAcc::EMPTY;
        for c in self.contacts.iter_mut() {
            let (i, j) = (c.i as usize, c.j as usize);
            let dx = p.x[j] - p.x[i];
            let dy = p.y[j] - p.y[i];
            let d2 = dx * dx + dy * dy;
            let rs = p.r[i] + p.r[j];
            if d2 >= rs * rs {
                c.fs = 0.0;
                continue;
            }
            let k = pair_kin(p, i, j, c.arm_i, dt);
            if let Some((fn_, fs)) = linear::update(c, rs - k.d, k.dus) {
                acc.apply(p, i, j, &k, -fn_, fs, 0.0);
            }
        }
        acc.flush(p);
    }

    fn integrate(&mut self) {
        let dt = self.dt;
        let alpha = self.damping;
        let v_grip = self.grips.speed;
        let (mut pulled, mut fixed) = (0.0, 0.0);
        // rigid bodies gather their members' forces
        for b in self.bodies.iter_mut() {
            let (mut fx, mut fy, mut tq) = (0.0, 0.0, 0.0);
            for &k in &b.members {
                let k = k as usize;
                fx += self.p.fx[k];
                fy += self.p.fy[k];
                tq += (self.p.x[k] - b.x) * self.p.fy[k] - (self.p.y[k] - b.y) * self.p.fx[k]
                    + self.p.tq[k];
                self.p.fx[k] = 0.0;
                self.p.fy[k] = 0.0;
                self.p.tq[k] = 0.0;
            }
            b.fx = fx;
            b.fy = fy;
            b.tq = tq;
            match b.kin {
                PULLED => pulled -= fx,
                FIXED => fixed += fx,
                _ => {}
            }
        }
        let half_skin2 = 0.25 * self.skin * self.skin;
        let torques = self.torques();
        // time since the last rebuild at the end of this step
        let tau = self.time + dt - self.t_ref;
        let mut moved = false;
        let p = &mut self.p;
        // every array cut to n once, so the loop indexes without per-access bounds checks
        let n = p.len();
        let (x, y, th) = (&mut p.x[..n], &mut p.y[..n], &mut p.th[..n]);
        let (vx, vy, w) = (&mut p.vx[..n], &mut p.vy[..n], &mut p.w[..n]);
        let (fx, fy, tq) = (&mut p.fx[..n], &mut p.fy[..n], &mut p.tq[..n]);
        let (inv_m, inv_i, kin) = (&p.inv_m[..n], &p.inv_inertia[..n], &p.kin[..n]);
        let (x_ref, y_ref) = (&self.x_ref[..n], &self.y_ref[..n]);
        let drift = &self.drift_vx[..n];
        let vref = &self.damp_ref_vx[..n];
        for k in 0..n {
            match kin[k] {
                DYNAMIC => {
                    // undamped (the strip): F itself, without reading the reference velocity
                    let fxd = if alpha == 0.0 {
                        fx[k]
                    } else {
                        damped(fx[k], vx[k] - vref[k], alpha)
                    };
                    vx[k] += fxd * inv_m[k] * dt;
                    vy[k] += damped(fy[k], vy[k], alpha) * inv_m[k] * dt;
                    x[k] += vx[k] * dt;
                    y[k] += vy[k] * dt;
                    if torques {
                        w[k] += damped(tq[k], w[k], alpha) * inv_i[k] * dt;
                        th[k] += w[k] * dt;
                    }
                }
                PULLED => {
                    pulled -= fx[k];
                    vx[k] = v_grip;
                    vy[k] = 0.0;
                    w[k] = 0.0;
                    x[k] += v_grip * dt;
                }
                FIXED => {
                    fixed += fx[k];
                    vx[k] = 0.0;
                    vy[k] = 0.0;
                    w[k] = 0.0;
                }
                _ => continue,
            }
            fx[k] = 0.0;
            fy[k] = 0.0;
            if torques {
                tq[k] = 0.0;
            }
            let (ux, uy) = (x[k] - x_ref[k] - drift[k] * tau, y[k] - y_ref[k]);
            moved |= ux * ux + uy * uy > half_skin2;
        }
        for b in self.bodies.iter_mut() {
            match b.kin {
                DYNAMIC => {
                    b.vx += damped(b.fx, b.vx - b.vx_ref, alpha) / b.m * dt;
                    b.vy += damped(b.fy, b.vy, alpha) / b.m * dt;
                    b.w += damped(b.tq, b.w, alpha) / b.inertia * dt;
                    b.x += b.vx * dt;
                    b.y += b.vy * dt;
                    b.th += b.w * dt;
                }
                PULLED => {
                    b.vx = v_grip;
                    b.vy = 0.0;
                    b.w = 0.0;
                    b.x += v_grip * dt;
                }
                _ => continue,
            }
            let (c, s) = (b.th.cos(), b.th.sin());
            for (m, &k) in b.members.iter().enumerate() {
                let k = k as usize;
                let [lx, ly] = b.local[m];
                let (ox, oy) = (c * lx - s * ly, s * lx + c * ly);
                p.x[k] = b.x + ox;
                p.y[k] = b.y + oy;
                p.vx[k] = b.vx - b.w * oy;
                p.vy[k] = b.vy + b.w * ox;
                p.th[k] = b.th;
                p.w[k] = b.w;
                let (ux, uy) = (
                    p.x[k] - self.x_ref[k] - self.drift_vx[k] * tau,
                    p.y[k] - self.y_ref[k],
                );
                moved |= ux * ux + uy * uy > half_skin2;
            }
        }
        self.forces_zero = true;
        self.grips.pulled_force = pulled;
        self.grips.fixed_force = fixed;
        self.grips.displacement += v_grip * dt;
        if moved {
            self.rebuild = true;
        }
    }

    /// Kinetic energy of all free degrees of freedom (particles and dynamic bodies), N mm.
    /// Velocities are the half-step ones (an O(dt) estimate, enough for a ratio).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.p;
        let mut e = 0.0;
        for k in 0..p.len() {
            if p.kin[k] == DYNAMIC {
                e += 0.5 * p.m[k] * (p.vx[k] * p.vx[k] + p.vy[k] * p.vy[k])
                    + 0.5 * p.inertia[k] * p.w[k] * p.w[k];
            }
        }
        for b in &self.bodies {
            if b.kin == DYNAMIC {
                e += 0.5 * b.m * (b.vx * b.vx + b.vy * b.vy) + 0.5 * b.inertia * b.w * b.w;
            }
        }
        e
    }

    /// Elastic energy stored in intact bonds and contacts, N mm.
    pub fn strain_energy(&self) -> f64 {
        let (a, b) = self.strain_energy_split();
        a + b
    }

    /// Strain energy split into (normal + bending, shear) parts, N mm. The shear forces are
    /// incremental and are brought to the current positions only by the next force computation,
    /// so an exact energy balance pairs the first part now with the second after the next step.
    pub fn strain_energy_split(&self) -> (f64, f64) {
        let p = &self.p;
        let (mut e, mut es) = (0.0, 0.0);
        for b in 0..self.bonds.len() {
            if !bond::carries_load(self.bonds.state[b]) {
                continue;
            }
            let c = &self.bonds.core[b];
            let x = &self.bonds.ext[b];
            let (i, j) = (c.i as usize, c.j as usize);
            let d = ((p.x[j] - p.x[i]).powi(2) + (p.y[j] - p.y[i]).powi(2)).sqrt();
            let un = d - c.d0;
            e += 0.5 * c.kn_a * un * un;
            if self.bonds.law[b] != Law::Spring {
                let th = p.th[j] - p.th[i];
                e += 0.5 * x.kn_i * th * th;
                if x.ks_a > 0.0 {
                    es += 0.5 * x.fs * x.fs / x.ks_a;
                }
            }
        }
        for c in &self.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            let d = ((p.x[j] - p.x[i]).powi(2) + (p.y[j] - p.y[i]).powi(2)).sqrt();
            let g = p.r[i] + p.r[j] - d;
            if g > 0.0 {
                e += 0.5 * c.kn * g * g;
                if c.ks > 0.0 {
                    es += 0.5 * c.fs * c.fs / c.ks;
                }
            }
        }
        (e, es)
    }

    // ----- effect API (set-up time only) ---------------------------------------------------

    /// Indices of glass-PVB bonds.
    pub fn adhesion_bonds(&self) -> Vec<usize> {
        (0..self.bonds.len())
            .filter(|&b| self.bonds.class[b] == GLASS_PVB)
            .collect()
    }

    fn glass_end(&self, b: usize) -> usize {
        let c = &self.bonds.core[b];
        if self.p.mat[c.i as usize] == GLASS {
            c.i as usize
        } else {
            c.j as usize
        }
    }

    /// Distance (mm) from the glass particle of bond `b` to the nearest crack face of its sheet.
    pub fn bond_crack_distance_mm(&self, b: usize) -> f64 {
        let g = self.glass_end(b);
        let (sheet, x) = (self.p.sheet[g], self.p.x[g]);
        self.cracks
            .iter()
            .filter(|c| c.0 == sheet)
            .map(|c| (x - c.1).abs())
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance (mm) from the glass particle of bond `b` to the nearest crack face or specimen end.
    pub fn bond_edge_distance_mm(&self, b: usize) -> f64 {
        let x = self.p.x[self.glass_end(b)];
        self.bond_crack_distance_mm(b).min(x).min(self.length - x)
    }

    /// Remove a bond before loading.
    pub fn remove_bond(&mut self, b: usize) {
        if bond::carries_load(self.bonds.state[b]) {
            self.bonds.state[b] = bond::REMOVED;
            self.removed_by_effects += 1;
            self.rebuild = true;
        }
    }

    /// Multiply a bond's tensile strength and cohesion.
    pub fn scale_bond_strength(&mut self, b: usize, factor: f64) {
        self.bonds.ext[b].ten *= factor;
        self.bonds.ext[b].coh *= factor;
    }

    /// Multiply PVB stiffness (bonds and contacts) and bond strength by `factor`.
    pub fn scale_pvb_stiffness(&mut self, factor: f64) {
        for b in self.bonds.soft.clone() {
            let (c, e) = (&mut self.bonds.core[b], &mut self.bonds.ext[b]);
            c.kn_a *= factor;
            e.ks_a *= factor;
            e.kn_i *= factor;
            e.ten *= factor;
            e.coh *= factor;
        }
        self.cm.pvb_emod *= factor;
        self.rebuild = true;
    }

    /// Switch on compressive glass-glass contact with `stiffness_factor` times the lattice
    /// stiffness and friction `mu`.
    pub fn enable_glass_contact(&mut self, stiffness_factor: f64, mu: f64) {
        let (kn, ks) = self.glass_hex;
        self.cm.glass = Some((stiffness_factor * kn, stiffness_factor * ks, mu));
        self.rebuild = true;
    }

    /// Add a Maxwell branch to every PVB soft bond.
    pub fn set_pvb_maxwell(&mut self, ratio: f64, tau_s: f64) {
        self.pvb_maxwell = if ratio > 0.0 {
            Some((ratio, tau_s))
        } else {
            None
        };
    }

    /// Apply pending set-up changes (rebuild the neighbour list if effects asked for it).
    pub fn settle_setup(&mut self) {
        if self.rebuild {
            self.rebuild_neighbours();
        }
    }
}

/// Cundall local damping of one degree of freedom: F (1 - alpha sign(F v)).
#[inline(always)]
fn damped(f: f64, v: f64, alpha: f64) -> f64 {
    // branch-free (the sign of F v is unpredictable): alpha * sign is exactly alpha, -alpha or
    // 0, so this is bit-identical to f (1 - alpha), f (1 + alpha) or f
    let s = f * v;
    let sign = (i32::from(s > 0.0) - i32::from(s < 0.0)) as f64;
    f * (1.0 - alpha * sign)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_damping_opposes_motion_only() {
        // F (1 - alpha) in f64: 1 - 0.7 is 0.30000000000000004, not the literal 0.3
        assert_eq!(damped(1.0, 1.0, 0.7), 1.0 - 0.7);
        assert_eq!(damped(1.0, -1.0, 0.7), 1.7);
        assert_eq!(damped(1.0, 0.0, 0.7), 1.0);
        assert_eq!(damped(-2.0, 1.0, 0.5), -3.0);
    }
}
