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

use super::kinematics::{centres, pair_kin_at, Centre, RunAcc, Split, BLOCK};
use super::{Bonds, World};
use crate::engine::bond::{self, parallel_bond, soft_bond, spring, LawOut};

impl World {
    /// All bond forces of this step, added onto the force arrays.
    pub(super) fn bond_forces(&mut self) {
        let mut acc = RunAcc::EMPTY;
        let broke = self.soft_bond_forces(&mut acc) + self.parallel_bond_forces(&mut acc);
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
        let mut broke = 0;
        let Bonds {
            core,
            ext,
            state,
            soft,
            ..
        } = &mut self.bonds;
        let (mut p, freed) = (Split::new(&mut self.particles), &mut self.freed);
        let mut cen = [Centre::default(); BLOCK];
        for b0 in soft.clone().step_by(BLOCK) {
            let b1 = (b0 + BLOCK).min(soft.end);
            centres(&p, &core[b0..b1], &mut cen);
            for (b, g) in (b0..b1).zip(&cen) {
                let st = state[b];
                if !bond::carries_load(st) {
                    continue;
                }
                let c = &core[b];
                let (i, j) = (c.i as usize, c.j as usize);
                let k = pair_kin_at(&p, i, j, g, ext[b].arm_i, dt);
                let o = soft_bond::update(c, &mut ext[b], st, k.d - c.d0, k.dus, k.theta, &law);
                state[b] = o.state;
                if bond::carries_load(o.state) {
                    acc.apply(&mut p, i, j, &k, o.t, o.fs, o.m);
                } else {
                    broke += 1;
                    freed.push((c.i, c.j));
                }
            }
        }
        broke
    }

    /// Parallel bonds (brittle: intact or broken).
    #[inline(always)]
    fn parallel_bond_forces(&mut self, acc: &mut RunAcc) -> u64 {
        let dt = self.dt;
        let mcf = self.parallel_moment_factor;
        let mut broke = 0;
        let Bonds {
            core,
            ext,
            state,
            parallel,
            ..
        } = &mut self.bonds;
        let (mut p, freed) = (Split::new(&mut self.particles), &mut self.freed);
        let mut cen = [Centre::default(); BLOCK];
        for b0 in parallel.clone().step_by(BLOCK) {
            let b1 = (b0 + BLOCK).min(parallel.end);
            centres(&p, &core[b0..b1], &mut cen);
            for (b, g) in (b0..b1).zip(&cen) {
                if state[b] != bond::INTACT {
                    continue;
                }
                let c = &core[b];
                let (i, j) = (c.i as usize, c.j as usize);
                let k = pair_kin_at(&p, i, j, g, ext[b].arm_i, dt);
                let o: LawOut =
                    parallel_bond::update(c, &mut ext[b], k.d - c.d0, k.dus, k.theta, mcf);
                state[b] = o.state;
                if o.state == bond::INTACT {
                    acc.apply(&mut p, i, j, &k, o.t, o.fs, o.m);
                } else {
                    broke += 1;
                    freed.push((c.i, c.j));
                }
            }
        }
        broke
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
