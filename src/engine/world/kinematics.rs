//! Kinematics of a bonded or contacting pair, shared by every force kernel, and the register
//! accumulator of the current particle i (`docs/physics.md`, Linear frictional contact):
//!
//!   n = (x_j - x_i) / d,   contact point at l_i = d R_i / (R_i + R_j) from i,
//!   shear increment dus = v_t dt with v_t the tangential relative velocity at the contact point,
//!   relative rotation theta = angle_j - angle_i.

use super::Particles;
use crate::engine::bond::BondCore;

/// Centre distance of particles i and j, mm (floored so that coincident centres give a normal).
#[inline(always)]
pub(crate) fn centre_distance(p: &Particles, i: usize, j: usize) -> (f64, f64, f64) {
    let dx = p.x[j] - p.x[i];
    let dy = p.y[j] - p.y[i];
    let d = (dx * dx + dy * dy).sqrt().max(1e-12);
    (dx, dy, d)
}

/// Kinematics of a pair for the bond and contact kernels.
pub(super) struct PairKin {
    /// Unit normal from i to j.
    pub nx: f64,
    pub ny: f64,
    /// Centre distance, mm.
    pub d: f64,
    /// Lever arms from i and from j to the contact point, mm.
    pub li: f64,
    pub lj: f64,
    /// Shear displacement increment of this step, mm.
    pub dus: f64,
    /// Relative rotation, rad.
    pub theta: f64,
}

/// The one-pass form of `Centre::of` + `pair_kin_at` on the particle container: the reference
/// the blocked kernels' bits are tested against.
#[cfg(test)]
fn pair_kin(p: &Particles, i: usize, j: usize, arm_i: f64, dt: f64) -> PairKin {
    let (dx, dy, d) = centre_distance(p, i, j);
    let inv_d = 1.0 / d;
    let (nx, ny) = (dx * inv_d, dy * inv_d);
    // contact point splits the centre distance in proportion to the radii (arm_i = Ri / (Ri +
    // Rj), fixed per pair), so a rigid rotation of a stretched pair produces no shear
    let li = d * arm_i;
    let lj = d - li;
    let (w, vx, vy) = (&p.omega, &p.vx, &p.vy);
    let dvx = (vx[j] + w[j] * lj * ny) - (vx[i] - w[i] * li * ny);
    let dvy = (vy[j] - w[j] * lj * nx) - (vy[i] + w[i] * li * nx);
    let vt = -dvx * ny + dvy * nx;
    PairKin {
        nx,
        ny,
        d,
        li,
        lj,
        dus: vt * dt,
        theta: p.angle[j] - p.angle[i],
    }
}

/// Bonds per block of `centres`.
pub(super) const BLOCK: usize = 32;

/// Centre line of a pair: separation (mm), distance d (mm) and 1 / d.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Centre {
    dx: f64,
    dy: f64,
    d: f64,
    inv_d: f64,
}

/// The centre lines of a block of bonds (at most `BLOCK`), computed ahead of their laws. The
/// square root and the division are the longest-latency steps of a bond; in the one-pass loop
/// every later step of the bond waits for them and too few bonds fit in flight to hide that.
/// A short loop of independent bonds keeps the divider busy instead. Same operations as
/// `centre_distance` and `pair_kin`, so the same bits.
#[inline(always)]
pub(super) fn centres(s: &Split, core: &[BondCore], out: &mut [Centre; BLOCK]) {
    for (o, c) in out.iter_mut().zip(core) {
        *o = Centre::of(s, c.i as usize, c.j as usize);
    }
}

impl Centre {
    /// The centre line of the pair (i, j): the operations of `centre_distance`, then 1 / d.
    #[inline(always)]
    pub(super) fn of(s: &Split, i: usize, j: usize) -> Centre {
        let (dx, dy) = s.separation(i, j);
        let d = (dx * dx + dy * dy).sqrt().max(1e-12);
        Centre {
            dx,
            dy,
            d,
            inv_d: 1.0 / d,
        }
    }
}

/// `pair_kin` from a precomputed centre line.
#[inline(always)]
pub(super) fn pair_kin_at(
    s: &Split,
    i: usize,
    j: usize,
    g: &Centre,
    arm_i: f64,
    dt: f64,
) -> PairKin {
    let d = g.d;
    let (nx, ny) = (g.dx * g.inv_d, g.dy * g.inv_d);
    // contact point splits the centre distance in proportion to the radii (arm_i = Ri / (Ri +
    // Rj), fixed per pair), so a rigid rotation of a stretched pair produces no shear
    let li = d * arm_i;
    let lj = d - li;
    let (w, vx, vy) = (s.w, s.vx, s.vy);
    let dvx = (vx[j] + w[j] * lj * ny) - (vx[i] - w[i] * li * ny);
    let dvy = (vy[j] - w[j] * lj * nx) - (vy[i] + w[i] * li * nx);
    let vt = -dvx * ny + dvy * nx;
    PairKin {
        nx,
        ny,
        d,
        li,
        lj,
        dus: vt * dt,
        theta: s.th[j] - s.th[i],
    }
}

/// The particle arrays of the bond kernels, every one cut to the same length n in one place:
/// one index check against n then covers all of them, and the base pointers stay in registers
/// instead of being reloaded from the particle container after every force store.
pub(super) struct Split<'a> {
    pub(super) x: &'a [f64],
    pub(super) y: &'a [f64],
    pub(super) vx: &'a [f64],
    pub(super) vy: &'a [f64],
    pub(super) w: &'a [f64],
    pub(super) th: &'a [f64],
    r: &'a [f64],
    fx: &'a mut [f64],
    fy: &'a mut [f64],
    tq: &'a mut [f64],
}

impl<'a> Split<'a> {
    /// Radius of particle `i`, mm.
    #[inline(always)]
    pub fn radius(&self, i: usize) -> f64 {
        self.r[i]
    }

    /// Centre-to-centre vector from i to j, mm.
    #[inline(always)]
    pub fn separation(&self, i: usize, j: usize) -> (f64, f64) {
        (self.x[j] - self.x[i], self.y[j] - self.y[i])
    }

    #[inline(always)]
    pub fn new(p: &'a mut Particles) -> Self {
        let n = p.x.len();
        let Particles {
            x,
            y,
            vx,
            vy,
            omega,
            angle,
            radius,
            fx,
            fy,
            torque,
            ..
        } = p;
        Split {
            x: &x[..n],
            y: &y[..n],
            vx: &vx[..n],
            vy: &vy[..n],
            w: &omega[..n],
            th: &angle[..n],
            r: &radius[..n],
            fx: &mut fx[..n],
            fy: &mut fy[..n],
            tq: &mut torque[..n],
        }
    }
}

/// Force and torque on particle `i` of the current run of bonds, held in registers and stored
/// once per run. Bonds are sorted by i, so consecutive bonds share i; accumulating `fx[i] +=`
/// through memory would chain every bond of the run on store-to-load latency. Same additions in
/// the same order (bit-identical); no bond of the run writes i through j, since j != i.
pub(super) struct RunAcc {
    i: usize,
    fx: f64,
    fy: f64,
    torque: f64,
}

impl RunAcc {
    pub const EMPTY: RunAcc = RunAcc {
        i: usize::MAX,
        fx: 0.0,
        fy: 0.0,
        torque: 0.0,
    };

    /// Store the current particle's force and torque.
    #[inline(always)]
    pub fn flush(&self, s: &mut Split) {
        if self.i != usize::MAX {
            s.fx[self.i] = self.fx;
            s.fy[self.i] = self.fy;
            s.tq[self.i] = self.torque;
        }
    }

    /// Apply tension `t`, shear `fs` (on j along the tangent) and moment `m` to the pair, with
    /// particle i in the accumulator (a new i stores the previous one first).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn apply(
        &mut self,
        s: &mut Split,
        i: usize,
        j: usize,
        k: &PairKin,
        t: f64,
        fs: f64,
        m: f64,
    ) {
        let fxj = -t * k.nx - fs * k.ny;
        let fyj = -t * k.ny + fs * k.nx;
        self.add(s, i, j, fxj, fyj, -k.lj * fs - m, -k.li * fs + m);
    }

    /// Add force (fxj, fyj) and torque `tqj` on j, the opposite force and torque `tqi` on i
    /// (the scatter of `apply` once its forces are known, e.g. from `bond_simd.rs`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        s: &mut Split,
        i: usize,
        j: usize,
        fxj: f64,
        fyj: f64,
        tqj: f64,
        tqi: f64,
    ) {
        if i != self.i {
            self.flush(s);
            *self = RunAcc {
                i,
                fx: s.fx[i],
                fy: s.fy[i],
                torque: s.tq[i],
            };
        }
        s.fx[j] += fxj;
        s.fy[j] += fyj;
        self.fx -= fxj;
        self.fy -= fyj;
        s.tq[j] += tqj;
        self.torque += tqi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::rng::Rng;
    use crate::engine::world::{Kinematics, Material, NO_SHEET};

    /// The blocked path (`centres`, then `pair_kin_at` on the split arrays) must give the very
    /// bits of the one-pass `pair_kin`: the kernels rely on it for thread- and layout-independent
    /// results.
    #[test]
    fn blocked_centre_lines_give_the_bits_of_pair_kin() {
        let mut rng = Rng::new(7);
        let mut p = Particles::default();
        for _ in 0..50 {
            let k = p.push(
                rng.range(0.0, 3.0),
                rng.range(0.0, 1.0),
                rng.range(0.1, 0.3),
                1.0,
                1.0,
                Material::Pvb,
                Kinematics::Dynamic,
                NO_SHEET,
            ) as usize;
            p.vx[k] = rng.range(-5.0, 5.0);
            p.vy[k] = rng.range(-5.0, 5.0);
            p.omega[k] = rng.range(-9.0, 9.0);
            p.angle[k] = rng.range(-0.1, 0.1);
        }
        let core: Vec<BondCore> = (0..BLOCK + 7)
            .map(|b| BondCore {
                i: (b % 50) as u32,
                j: ((b * 7 + 3) % 50) as u32,
                d0: 0.2,
                kn_a: 1.0,
                brk: 0.0,
            })
            .filter(|c| c.i != c.j)
            .collect();
        let (arm, dt) = (0.37, 1e-6);
        let expect: Vec<PairKin> = core
            .iter()
            .map(|c| pair_kin(&p, c.i as usize, c.j as usize, arm, dt))
            .collect();
        let s = Split::new(&mut p);
        let mut cen = [Centre::default(); BLOCK];
        for (b0, chunk) in core.chunks(BLOCK).enumerate() {
            centres(&s, chunk, &mut cen);
            for (k, (c, g)) in chunk.iter().zip(&cen).enumerate() {
                let got = pair_kin_at(&s, c.i as usize, c.j as usize, g, arm, dt);
                let e = &expect[b0 * BLOCK + k];
                let bits =
                    |k: &PairKin| [k.nx, k.ny, k.d, k.li, k.lj, k.dus, k.theta].map(f64::to_bits);
                assert_eq!(bits(&got), bits(e), "bond {}", b0 * BLOCK + k);
            }
        }
    }
}
