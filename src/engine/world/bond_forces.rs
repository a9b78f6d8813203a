//! Bond force kernels, one per law, each over its contiguous range of bonds sorted by (i, j):
//!
//! - soft bond (PVB-PVB; `docs/physics.md`, Soft bond): `bond::soft_bond::update`;
//! - parallel bond (glass-PVB, glass-glass; `docs/physics.md`, Parallel bond):
//!   `bond::parallel_bond::update`;
//! - central spring (strip benchmark; `docs/benchmark.md`): T = k (d - d0), break at `brk`.
//!
//! The laws are scalar functions of (un = d - d0, dus, theta); this file does the geometry and
//! the scatter of forces. A bond that breaks frees its pair for the contact list
//! (`neighbours.rs::add_freed_pairs`). No allocation (the freed list keeps its capacity).

#[cfg(target_arch = "x86_64")]
use super::bond_simd;
use super::kinematics::{centres, pair_kin_at, Centre, RunAcc, Split, BLOCK};
use super::{Bonds, World};
use crate::engine::bond::soft_bond::SoftLaw;
use crate::engine::bond::{self, parallel_bond, soft_bond, spring, BondCore, BondExt, LawOut};

/// What a kernel writes besides the forces: the freed pairs and the count of broken bonds.
struct Broken<'a> {
    freed: &'a mut Vec<(u32, u32)>,
    count: u64,
}

impl Broken<'_> {
    #[inline(always)]
    fn push(&mut self, c: &BondCore) {
        self.count += 1;
        self.freed.push((c.i, c.j));
    }
}

/// One soft bond that carries load, from its centre line `g`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn soft_one(
    p: &mut Split,
    acc: &mut RunAcc,
    out: &mut Broken,
    c: &BondCore,
    e: &mut BondExt,
    st: &mut u8,
    g: &Centre,
    dt: f64,
    law: &SoftLaw,
) {
    let (i, j) = (c.i as usize, c.j as usize);
    let k = pair_kin_at(p, i, j, g, e.arm_i, dt);
    let o = soft_bond::update(c, e, *st, k.d - c.d0, k.dus, k.theta, law);
    *st = o.state;
    if bond::carries_load(o.state) {
        acc.apply(p, i, j, &k, o.t, o.fs, o.m);
    } else {
        out.push(c);
    }
}

/// One intact parallel bond, from its centre line `g`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn parallel_one(
    p: &mut Split,
    acc: &mut RunAcc,
    out: &mut Broken,
    c: &BondCore,
    e: &mut BondExt,
    st: &mut u8,
    g: &Centre,
    dt: f64,
    mcf: f64,
) {
    let (i, j) = (c.i as usize, c.j as usize);
    let k = pair_kin_at(p, i, j, g, e.arm_i, dt);
    let o: LawOut = parallel_bond::update(c, e, k.d - c.d0, k.dus, k.theta, mcf);
    *st = o.state;
    if o.state == bond::INTACT {
        acc.apply(p, i, j, &k, o.t, o.fs, o.m);
    } else {
        out.push(c);
    }
}

/// Groups of four bonds per block of `BLOCK` in the AVX2 kernels.
const GROUPS: usize = BLOCK / 4;

/// One law's bonds: their records and states.
type Records<'a> = (&'a [BondCore], &'a mut [BondExt], &'a mut [u8]);

/// The AVX2 driver of the soft and parallel bonds (`bond_simd.rs`), one law's bonds at a time.
/// Per block of `BLOCK` bonds, first every group of four in one vector (`four`: the mask of
/// the lanes in their elastic branch; the groups are independent, so their square roots and
/// divisions overlap), then the scatter in bond order: each lane done by the vector is added,
/// every other bond that takes part (`active`) is done by the scalar law (`one`). Bond b's law
/// reads and writes bond b only and the particles' positions and velocities, which no kernel
/// changes, so the split into two passes and the choice of lanes change no bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn blocks_avx2<A, F, O>(
    p: &mut Split,
    acc: &mut RunAcc,
    out: &mut Broken,
    (core, ext, state): Records,
    active: A,
    four: F,
    mut one: O,
) where
    A: Fn(u8) -> bool,
    F: Fn(&[BondCore], &[BondExt], &[u8], &mut bond_simd::Lanes) -> u32,
    O: FnMut(&mut Split, &mut RunAcc, &mut Broken, &BondCore, &mut BondExt, &mut u8, &Centre),
{
    let n = core.len().min(ext.len()).min(state.len());
    let (core, ext, state) = (&core[..n], &mut ext[..n], &mut state[..n]);
    let mut lanes: [bond_simd::Lanes; GROUPS] = Default::default();
    for b0 in (0..n).step_by(BLOCK) {
        let b1 = (b0 + BLOCK).min(n);
        let groups = (b1 - b0).div_ceil(4);
        // each group's records from its first bond to the block's end: `four` takes the
        // first four (none of a short group), without a slice end of its own to compute
        for (g, l) in lanes[..groups].iter_mut().enumerate() {
            let a = b0 + 4 * g;
            four(&core[a..b1], &ext[a..b1], &state[a..b1], l);
        }
        for (g, l) in lanes[..groups].iter().enumerate() {
            let a = b0 + 4 * g;
            if l.done == 0xF {
                // the common case: four lanes from the vector (so a full group), no per-lane test
                let (Some(cs), Some(es)) = (
                    core[a..].first_chunk::<4>(),
                    ext[a..].first_chunk_mut::<4>(),
                ) else {
                    continue;
                };
                for k in 0..4 {
                    let c = &cs[k];
                    es[k].fs = l.fs[k];
                    let (i, j) = (c.i as usize, c.j as usize);
                    acc.add(p, i, j, l.fxj[k], l.fyj[k], l.tqj[k], l.tqi[k]);
                }
                continue;
            }
            let z = (a + 4).min(b1);
            let (cs, es, ss) = (&core[a..z], &mut ext[a..z], &mut state[a..z]);
            partial_group(p, acc, out, (cs, es, ss), l, &active, &mut one);
        }
    }
}

/// The scatter of a group that the vector did not do in full (a bond broken, at its peak or
/// failing, or a short group at the end), lane by lane in bond order: the vector's result where
/// its bit is set, else the scalar law for the bonds that take part (`active`). Out of line:
/// kept in the loop of `blocks_avx2`, its registers (the particle arrays `one` reads, the law's
/// constants) spilled the full groups' loop state to the stack.
#[inline(never)]
fn partial_group<A, O>(
    p: &mut Split,
    acc: &mut RunAcc,
    out: &mut Broken,
    (cs, es, ss): Records,
    l: &bond_simd::Lanes,
    active: &A,
    one: &mut O,
) where
    A: Fn(u8) -> bool,
    O: FnMut(&mut Split, &mut RunAcc, &mut Broken, &BondCore, &mut BondExt, &mut u8, &Centre),
{
    for (k, ((c, e), st)) in cs.iter().zip(es.iter_mut()).zip(ss.iter_mut()).enumerate() {
        let (i, j) = (c.i as usize, c.j as usize);
        if l.done & (1 << k) != 0 {
            e.fs = l.fs[k];
            acc.add(p, i, j, l.fxj[k], l.fyj[k], l.tqj[k], l.tqi[k]);
        } else if active(*st) {
            let g = Centre::of(p, i, j);
            one(p, acc, out, c, e, st, &g);
        }
    }
}

impl World {
    /// All bond forces of this step, added onto the force arrays: the AVX2 kernels where the
    /// CPU has them (`bond_simd.rs`, the same bits), else the scalar ones.
    pub(super) fn bond_forces(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: `simd` is only set where the CPU reports AVX2 (`World::finalize`,
            // `World::set_simd`)
            unsafe { self.bond_forces_avx2() };
            return;
        }
        let mut acc = RunAcc::EMPTY;
        let broke = self.soft_bond_forces(&mut acc) + self.parallel_bond_forces(&mut acc);
        acc.flush(&mut Split::new(&mut self.particles));
        let broke = broke + self.spring_forces();
        self.broken_count += broke;
    }

    /// `bond_forces` with the soft and parallel bonds four at a time in AVX2 vectors, on the
    /// particles' kinematics packed one line per particle (`bond_simd::KinRows`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn bond_forces_avx2(&mut self) {
        if !(self.bonds.soft.is_empty() && self.bonds.parallel.is_empty()) {
            self.kin.pack(&Split::new(&mut self.particles));
        }
        let mut acc = RunAcc::EMPTY;
        let broke = self.soft_bond_forces_avx2(&mut acc) + self.parallel_bond_forces_avx2(&mut acc);
        acc.flush(&mut Split::new(&mut self.particles));
        let broke = broke + self.spring_forces();
        self.broken_count += broke;
    }

    /// Soft bonds (with the effects' parallel tension when the law has it switched on).
    #[inline(always)]
    fn soft_bond_forces(&mut self, acc: &mut RunAcc) -> u64 {
        let Some(law) = self.soft_law else {
            return 0;
        };
        let dt = self.dt;
        let Bonds {
            core,
            ext,
            state,
            soft,
            ..
        } = &mut self.bonds;
        let mut p = Split::new(&mut self.particles);
        let mut out = Broken {
            freed: &mut self.freed,
            count: 0,
        };
        let mut cen = [Centre::default(); BLOCK];
        for b0 in soft.clone().step_by(BLOCK) {
            let b1 = (b0 + BLOCK).min(soft.end);
            centres(&p, &core[b0..b1], &mut cen);
            for (b, g) in (b0..b1).zip(&cen) {
                if bond::carries_load(state[b]) {
                    let (c, e, st) = (&core[b], &mut ext[b], &mut state[b]);
                    soft_one(&mut p, acc, &mut out, c, e, st, g, dt, &law);
                }
            }
        }
        out.count
    }

    /// `soft_bond_forces` four bonds at a time (`bond_simd::soft4` through `blocks_avx2`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn soft_bond_forces_avx2(&mut self, acc: &mut RunAcc) -> u64 {
        let Some(law) = self.soft_law else {
            return 0;
        };
        let dt = self.dt;
        let Bonds {
            core,
            ext,
            state,
            soft,
            ..
        } = &mut self.bonds;
        let mut p = Split::new(&mut self.particles);
        let kin = &self.kin;
        let mut out = Broken {
            freed: &mut self.freed,
            count: 0,
        };
        let r = soft.clone();
        blocks_avx2(
            &mut p,
            acc,
            &mut out,
            (&core[r.clone()], &mut ext[r.clone()], &mut state[r]),
            bond::carries_load,
            |c, e, st, l| bond_simd::soft4(kin, c, e, st, dt, &law, l),
            |p, acc, out, c, e, st, g| soft_one(p, acc, out, c, e, st, g, dt, &law),
        );
        out.count
    }

    /// Parallel bonds (brittle: intact or broken).
    #[inline(always)]
    fn parallel_bond_forces(&mut self, acc: &mut RunAcc) -> u64 {
        let dt = self.dt;
        let mcf = self.parallel_moment_factor;
        let Bonds {
            core,
            ext,
            state,
            parallel,
            ..
        } = &mut self.bonds;
        let mut p = Split::new(&mut self.particles);
        let mut out = Broken {
            freed: &mut self.freed,
            count: 0,
        };
        let mut cen = [Centre::default(); BLOCK];
        for b0 in parallel.clone().step_by(BLOCK) {
            let b1 = (b0 + BLOCK).min(parallel.end);
            centres(&p, &core[b0..b1], &mut cen);
            for (b, g) in (b0..b1).zip(&cen) {
                if state[b] == bond::INTACT {
                    let (c, e, st) = (&core[b], &mut ext[b], &mut state[b]);
                    parallel_one(&mut p, acc, &mut out, c, e, st, g, dt, mcf);
                }
            }
        }
        out.count
    }

    /// `parallel_bond_forces` four bonds at a time (`bond_simd::parallel4` through
    /// `blocks_avx2`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn parallel_bond_forces_avx2(&mut self, acc: &mut RunAcc) -> u64 {
        let dt = self.dt;
        let mcf = self.parallel_moment_factor;
        let Bonds {
            core,
            ext,
            state,
            parallel,
            ..
        } = &mut self.bonds;
        let mut p = Split::new(&mut self.particles);
        let kin = &self.kin;
        let mut out = Broken {
            freed: &mut self.freed,
            count: 0,
        };
        let r = parallel.clone();
        blocks_avx2(
            &mut p,
            acc,
            &mut out,
            (&core[r.clone()], &mut ext[r.clone()], &mut state[r]),
            |st| st == bond::INTACT,
            |c, e, st, l| bond_simd::parallel4(kin, c, e, st, dt, mcf, l),
            |p, acc, out, c, e, st, g| parallel_one(p, acc, out, c, e, st, g, dt, mcf),
        );
        out.count
    }

    /// The central springs: no shear, no moment, no lever arms -> the lean kernel of the
    /// benchmark: the `RunAcc` scheme on pre-cut x/y/fx/fy slices, without the torque that
    /// springs lack.
    #[inline(always)]
    fn spring_forces(&mut self) -> u64 {
        let p = &mut self.particles;
        let mut broke = 0;
        let Bonds {
            core,
            state,
            spring,
            ..
        } = &mut self.bonds;
        let freed = &mut self.freed;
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
        broke
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::bond::{bond_section, with_inverse, BondCore, BondExt};
    use crate::engine::bond::{soft_bond::SoftLaw, BROKEN_SHEAR, BROKEN_TENSION, SOFTENING};
    use crate::engine::rng::Rng;
    use crate::engine::scenario::materials::disk_mass;
    use crate::engine::world::{BondClass, Kinematics, Law, Material, World, NO_SHEET};

    /// A 12 x 6 lattice, PVB below and glass above, joined to its right and upper neighbours by
    /// soft (PVB-PVB) and parallel bonds of random strength, pulled apart at a strain rate with
    /// random velocities and spins: within a few hundred steps bonds soften, fail in tension
    /// and in shear. Seed 2 is damped, with the left column held.
    fn pulled_lattice(seed: u64, parallel_tension: bool) -> World {
        let (t, r, (nx, ny)) = (1.0, 0.115, (12usize, 6usize));
        let mut w = World::new(t);
        let mut rng = Rng::new(seed);
        let (m, i) = disk_mass(r, 1070.0, 1.0, t);
        for k in 0..nx * ny {
            let (c, row) = ((k % nx) as f64, (k / nx) as f64);
            let mat = if row < 3.0 {
                Material::Pvb
            } else {
                Material::Glass
            };
            let x = c * 2.0 * r + rng.range(-1e-3, 1e-3);
            // seed 2: damped, and the left column held (mixed groups in the integration)
            let kind = match seed == 2 && c == 0.0 {
                true => Kinematics::Fixed,
                false => Kinematics::Dynamic,
            };
            let p = w
                .particles
                .push(x, row * 2.0 * r, r, m, i, mat, kind, NO_SHEET);
            let p = p as usize;
            w.particles.vx[p] = 400.0 * x + rng.range(-20.0, 20.0);
            w.particles.vy[p] = rng.range(-20.0, 20.0);
            w.particles.omega[p] = rng.range(-200.0, 200.0);
        }
        let (rbar, area, inertia) = bond_section(r, r, 1.0, t);
        for k in 0..nx * ny {
            let (c, row) = (k % nx, k / nx);
            for o in [
                (c + 1 < nx).then_some(k + 1),
                (row + 1 < ny).then_some(k + nx),
            ] {
                let Some(o) = o else { continue };
                let soft = row + 1 < 3 || (row + 1 == 3 && o == k + 1);
                let kn = if soft { 8.0 / (2.0 * r) } else { 53.0 };
                let core = BondCore {
                    i: k as u32,
                    j: o as u32,
                    d0: 2.0 * r,
                    kn_a: kn * area,
                    brk: 0.0,
                };
                let mut ext = with_inverse(BondExt {
                    ks_a: kn * area / 3.0,
                    kn_i: kn * inertia,
                    area,
                    rbar_over_i: rbar / inertia,
                    rbar,
                    ten: rng.range(0.05, 1.5),
                    coh: rng.range(0.05, 1.5),
                    tan_phi: 0.3,
                    ..Default::default()
                });
                ext.parallel_tension = rng.range(0.0, 0.02);
                let (law, class) = match soft {
                    true => (Law::Soft, BondClass::PvbPvb),
                    false => (Law::Parallel, BondClass::GlassGlass),
                };
                w.bonds.push(law, class, core, ext);
            }
        }
        w.soft_law = Some(SoftLaw {
            soft: 0.5,
            cut: 0.1,
            mode_b: false,
            mcf: 1.0,
            parallel_tension,
        });
        w.contact_model.pvb_emod_mpa = 8.0;
        w.contact_model.pvb_kratio = 3.0;
        w.contact_model.pvb_friction = 0.5;
        w.finalize();
        w.prepare(2e-6);
        w.damping = if seed == 2 { 0.7 } else { 0.0 };
        w
    }

    /// The AVX2 kernels and the scalar kernels give the same bits, step after step, through
    /// softening and both failure modes (every fallback path of `bond_simd.rs` is taken), with
    /// and without damping and held particles (`integrate_simd.rs` and its fallback).
    #[test]
    fn simd_and_scalar_kernels_give_the_same_bits() {
        for (seed, pt) in [(1, false), (2, true), (3, false)] {
            let mut a = pulled_lattice(seed, pt);
            let mut b = pulled_lattice(seed, pt);
            a.set_simd(false);
            if !b.set_simd(true) {
                eprintln!("no AVX2 on this CPU: only the scalar kernels exist");
                return;
            }
            let mut seen = [false; 3];
            for step in 0..400 {
                a.step(&mut []);
                b.step(&mut []);
                let (p, q) = (&a.particles, &b.particles);
                let fs = |w: &World| w.bonds.ext.iter().map(|e| e.fs).collect::<Vec<_>>();
                let (fa, fb) = (fs(&a), fs(&b));
                for (u, v) in [
                    (&p.x[..], &q.x[..]),
                    (&p.vy[..], &q.vy[..]),
                    (&p.omega[..], &q.omega[..]),
                    (&fa[..], &fb[..]),
                ] {
                    let first = u
                        .iter()
                        .zip(v)
                        .position(|(f, g)| f.to_bits() != g.to_bits());
                    assert_eq!(
                        first, None,
                        "seed {seed} step {step}: first differing entry"
                    );
                }
                assert_eq!(a.bonds.state, b.bonds.state, "seed {seed} step {step}");
                for (k, s) in [SOFTENING, BROKEN_TENSION, BROKEN_SHEAR]
                    .into_iter()
                    .enumerate()
                {
                    seen[k] |= a.bonds.state.contains(&s);
                }
            }
            let intact = a.bonds.state.iter().filter(|&&s| s == 0).count();
            assert!(seen.iter().all(|&s| s), "seed {seed}: states seen {seen:?}");
            assert!(intact > 0, "seed {seed}: some bonds stay intact");
        }
    }
}
