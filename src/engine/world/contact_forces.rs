//! Unbonded contact kernel over the Verlet list (`docs/physics.md`, Linear frictional contact):
//! overlap g = R_i + R_j - d > 0 gives Fn = kn g (compression only) and an incremental shear
//! force capped at mu Fn (`contact::linear::update`). Pairs apart reset their shear force.

use super::kinematics::{pair_kin_at, Centre, RunAcc, Split};
use super::World;
use crate::engine::contact::linear;

impl World {
    pub(super) fn contact_forces(&mut self) {
        let dt = self.dt;
        let mut s = Split::new(&mut self.particles);
        // contacts are sorted by (i, j) like the bonds
        let mut acc = RunAcc::EMPTY;
        for c in self.contacts.iter_mut() {
            let (i, j) = (c.i as usize, c.j as usize);
            let (dx, dy) = s.separation(i, j);
            let d2 = dx * dx + dy * dy;
            let rs = s.radius(i) + s.radius(j);
            if d2 >= rs * rs {
                c.fs = 0.0;
                continue;
            }
            let k = pair_kin_at(&s, i, j, &Centre::of(&s, i, j), c.arm_i, dt);
            if let Some((fn_, fs)) = linear::update(c, rs - k.d, k.dus) {
                acc.apply(&mut s, i, j, &k, -fn_, fs, 0.0);
            }
        }
        acc.flush(&mut s);
    }
}
