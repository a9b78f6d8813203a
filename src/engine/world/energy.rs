//! Energies for the quasi-static check (`docs/physics.md`, Energies): kinetic energy
//! sum 1/2 m v^2 + 1/2 I w^2 over free degrees of freedom, and elastic energy of intact bonds
//! (1/2 kn A un^2 + 1/2 kn I theta^2 + 1/2 fs^2 / (ks A)) and contacts (1/2 kn g^2 + 1/2 fs^2 / ks).
//! N mm throughout.

use super::{Kinematics, Law, World};
use crate::engine::bond;

impl World {
    /// Kinetic energy of all free degrees of freedom (particles and dynamic bodies), N mm.
    /// Velocities are the half-step ones (an O(dt) estimate, enough for a ratio).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        let n = p.len();
        // cut to n once, as `strain_energy_split`: the same terms in the same order
        let (kind, m, inertia) = (&p.kind[..n], &p.mass[..n], &p.inertia[..n]);
        let (vx, vy, w) = (&p.vx[..n], &p.vy[..n], &p.omega[..n]);
        let mut e = 0.0;
        for k in 0..n {
            if kind[k] == Kinematics::Dynamic {
                e += 0.5 * m[k] * (vx[k] * vx[k] + vy[k] * vy[k]) + 0.5 * inertia[k] * w[k] * w[k];
            }
        }
        for b in &self.bodies {
            if b.kind == Kinematics::Dynamic {
                e += 0.5 * b.mass * (b.vx * b.vx + b.vy * b.vy)
                    + 0.5 * b.inertia * b.omega * b.omega;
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
        // every array cut to its length once and the bond records zipped: one index check per
        // particle read, no `Column` deref (its own check) per access; the curve recorder calls
        // this at every record, and it cost as much as a step's bond forces. Same terms added
        // in the same order as bond by bond, so the same bits.
        let p = &self.particles;
        let n = p.len();
        let (x, y, th, r) = (&p.x[..n], &p.y[..n], &p.angle[..n], &p.radius[..n]);
        let dist = |i: usize, j: usize| ((x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2)).sqrt();
        let bd = &self.bonds;
        let (mut e, mut es) = (0.0, 0.0);
        for (((c, ext), &st), &law) in bd.core.iter().zip(&bd.ext).zip(&bd.state).zip(&bd.law) {
            if !bond::carries_load(st) {
                continue;
            }
            let (i, j) = (c.i as usize, c.j as usize);
            let un = dist(i, j) - c.d0;
            e += 0.5 * c.kn_a * un * un;
            if law != Law::Spring {
                let t = th[j] - th[i];
                e += 0.5 * ext.kn_i * t * t;
                if ext.ks_a > 0.0 {
                    es += 0.5 * ext.fs * ext.fs / ext.ks_a;
                }
            }
        }
        for c in &self.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            let g = r[i] + r[j] - dist(i, j);
            if g > 0.0 {
                e += 0.5 * c.kn * g * g;
                if c.ks > 0.0 {
                    es += 0.5 * c.fs * c.fs / c.ks;
                }
            }
        }
        (e, es)
    }
}
