//! Integration of one step (`docs/physics.md`, Time step and integration, and Local damping): leapfrog
//! with Cundall local damping per degree of freedom,
//!
//!   v(t + dt/2) = v(t - dt/2) + dt F (1 - alpha sign(F (v - v_ref))) / m,
//!   x(t + dt)   = x(t) + dt v(t + dt/2),
//!
//! in named steps: rigid bodies gather their members' forces; particles advance (or follow the
//! grips); bodies advance and place their members; the grip forces and the Verlet-list stray
//! check are recorded. Force arrays are cleared as they are consumed.

use super::{Body, Kinematics, World};

/// Cundall local damping of one degree of freedom: F (1 - alpha sign(F v)).
#[inline(always)]
pub(super) fn damped(f: f64, v: f64, alpha: f64) -> f64 {
    // branch-free (the sign of F v is unpredictable): alpha * sign is exactly alpha, -alpha or
    // 0, so this is bit-identical to f (1 - alpha), f (1 + alpha) or f
    let s = f * v;
    let sign = (i32::from(s > 0.0) - i32::from(s < 0.0)) as f64;
    f * (1.0 - alpha * sign)
}

/// Grip reactions summed during integration, N.
#[derive(Default)]
pub(super) struct GripSums {
    pulled: f64,
    fixed: f64,
}

impl World {
    pub(super) fn integrate(&mut self) {
        let mut grips = GripSums::default();
        self.gather_body_forces(&mut grips);
        let mut moved = self.advance_particles(&mut grips);
        moved |= self.advance_bodies();
        let dt = self.dt;
        self.forces_zero = true;
        self.grips.pulled_force = grips.pulled;
        self.grips.fixed_force = grips.fixed;
        self.grips.displacement += self.grips.speed * dt;
        if moved {
            self.rebuild = true;
        }
    }

    /// Can any interaction produce a torque? Central springs and frictionless contacts (the strip
    /// benchmark) cannot, so the rotational degrees of freedom stay at rest and are skipped.
    #[inline]
    fn torques(&self) -> bool {
        !(self.bonds.soft.is_empty()
            && self.bonds.parallel.is_empty()
            && self.contact_model.strip_kn_n_mm.is_some())
    }

    /// Rigid bodies gather their members' forces and torques (about the body centre); the
    /// members' arrays are cleared.
    fn gather_body_forces(&mut self, grips: &mut GripSums) {
        let p = &mut self.particles;
        // every array cut to n once: one index check per member instead of one per access,
        // and no `Column` deref (its own check) inside the loop
        let n = p.len();
        let (px, py) = (&p.x[..n], &p.y[..n]);
        let (pfx, pfy, ptq) = (&mut p.fx[..n], &mut p.fy[..n], &mut p.torque[..n]);
        for b in self.bodies.iter_mut() {
            let (mut fx, mut fy, mut tq) = (0.0, 0.0, 0.0);
            for &k in &b.members {
                let k = k as usize;
                let (fxk, fyk) = (pfx[k], pfy[k]);
                fx += fxk;
                fy += fyk;
                tq += (px[k] - b.x) * fyk - (py[k] - b.y) * fxk + ptq[k];
                pfx[k] = 0.0;
                pfy[k] = 0.0;
                ptq[k] = 0.0;
            }
            b.fx = fx;
            b.fy = fy;
            b.torque = tq;
            match b.kind {
                Kinematics::Pulled => grips.pulled -= fx,
                Kinematics::Fixed => grips.fixed += fx,
                _ => {}
            }
        }
    }

    /// Advance the free particles, move the gripped ones; returns whether one strayed more than
    /// half the skin from the last rebuild (the Verlet list must be rebuilt). Four free
    /// particles per AVX2 vector where the CPU has it (`integrate_simd.rs`, the same bits).
    fn advance_particles(&mut self, grips: &mut GripSums) -> bool {
        let simd = self.simd;
        let mut a = Advance::new(self);
        #[cfg(target_arch = "x86_64")]
        if simd {
            // SAFETY: `simd` is only set where the CPU reports AVX2 (`World::set_simd`)
            return unsafe { a.all_avx2(grips) };
        }
        let mut moved = false;
        for k in 0..a.kind.len() {
            moved |= a.one(k, grips);
        }
        moved
    }

    /// Advance the dynamic and pulled bodies and place their members; returns whether a member
    /// strayed more than half the skin.
    fn advance_bodies(&mut self) -> bool {
        let dt = self.dt;
        let alpha = self.damping;
        let v_grip = self.grips.speed;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let tau = self.time + dt - self.t_ref;
        let mut moved = false;
        // every array cut to n once (as `gather_body_forces`): one index check per member
        let p = &mut self.particles;
        let n = p.len();
        let (px, py, pth) = (&mut p.x[..n], &mut p.y[..n], &mut p.angle[..n]);
        let (pvx, pvy, pw) = (&mut p.vx[..n], &mut p.vy[..n], &mut p.omega[..n]);
        let (x_ref, y_ref, drift) = (&self.x_ref[..n], &self.y_ref[..n], &self.drift_vx[..n]);
        for b in self.bodies.iter_mut() {
            match b.kind {
                Kinematics::Dynamic => advance_body(b, dt, alpha),
                Kinematics::Pulled => {
                    b.vx = v_grip;
                    b.vy = 0.0;
                    b.omega = 0.0;
                    b.x += v_grip * dt;
                }
                _ => continue,
            }
            let (c, s) = (b.angle.cos(), b.angle.sin());
            assert_eq!(b.members.len(), b.local.len(), "one offset per member");
            for (&k, &[lx, ly]) in b.members.iter().zip(&b.local) {
                let k = k as usize;
                let (ox, oy) = (c * lx - s * ly, s * lx + c * ly);
                // the stored values themselves, so the stray test reads no array back
                let (x, y) = (b.x + ox, b.y + oy);
                px[k] = x;
                py[k] = y;
                pvx[k] = b.vx - b.omega * oy;
                pvy[k] = b.vy + b.omega * ox;
                pth[k] = b.angle;
                pw[k] = b.omega;
                let (ux, uy) = (x - x_ref[k] - drift[k] * tau, y - y_ref[k]);
                moved |= ux * ux + uy * uy > half_skin2;
            }
        }
        moved
    }
}

/// Damped leapfrog of one free rigid body.
#[inline]
fn advance_body(b: &mut Body, dt: f64, alpha: f64) {
    b.vx += damped(b.fx, b.vx - b.vx_ref, alpha) / b.mass * dt;
    b.vy += damped(b.fy, b.vy, alpha) / b.mass * dt;
    b.omega += damped(b.torque, b.omega, alpha) / b.inertia * dt;
    b.x += b.vx * dt;
    b.y += b.vy * dt;
    b.angle += b.omega * dt;
}

/// The particle arrays and constants of one integration step, every array cut to the particle
/// count n once, so the loop indexes without per-access bounds checks.
pub(super) struct Advance<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub th: &'a mut [f64],
    pub vx: &'a mut [f64],
    pub vy: &'a mut [f64],
    pub w: &'a mut [f64],
    pub fx: &'a mut [f64],
    pub fy: &'a mut [f64],
    pub tq: &'a mut [f64],
    pub inv_m: &'a [f64],
    pub inv_i: &'a [f64],
    pub kind: &'a [Kinematics],
    pub x_ref: &'a [f64],
    pub y_ref: &'a [f64],
    pub drift: &'a [f64],
    pub vref: &'a [f64],
    pub dt: f64,
    pub alpha: f64,
    pub v_grip: f64,
    pub half_skin2: f64,
    /// Any torque in this world (else rotations are skipped).
    pub torques: bool,
    /// Time since the last rebuild at the end of this step, s.
    pub tau: f64,
}

impl<'a> Advance<'a> {
    fn new(wd: &'a mut World) -> Self {
        let torques = wd.torques();
        let p = &mut wd.particles;
        let n = p.len();
        Advance {
            x: &mut p.x[..n],
            y: &mut p.y[..n],
            th: &mut p.angle[..n],
            vx: &mut p.vx[..n],
            vy: &mut p.vy[..n],
            w: &mut p.omega[..n],
            fx: &mut p.fx[..n],
            fy: &mut p.fy[..n],
            tq: &mut p.torque[..n],
            inv_m: &p.inv_mass[..n],
            inv_i: &p.inv_inertia[..n],
            kind: &p.kind[..n],
            x_ref: &wd.x_ref[..n],
            y_ref: &wd.y_ref[..n],
            drift: &wd.drift_vx[..n],
            vref: &wd.damp_ref_vx[..n],
            dt: wd.dt,
            alpha: wd.damping,
            v_grip: wd.grips.speed,
            half_skin2: 0.25 * wd.skin * wd.skin,
            torques,
            tau: wd.time + wd.dt - wd.t_ref,
        }
    }

    /// Does every array have the particle count n (`new` cuts them so)?
    fn uniform(&self) -> bool {
        let n = self.kind.len();
        let mutable = [&self.x, &self.y, &self.th, &self.vx, &self.vy, &self.w];
        let forces = [&self.fx, &self.fy, &self.tq];
        let fixed = [
            self.inv_m, self.inv_i, self.x_ref, self.y_ref, self.drift, self.vref,
        ];
        mutable.iter().chain(&forces).all(|a| a.len() == n) && fixed.iter().all(|a| a.len() == n)
    }

    /// Advance particle k (free, gripped or fixed; members follow their body later); clear its
    /// forces; returns whether it strayed more than half the skin.
    #[inline(always)]
    fn one(&mut self, k: usize, grips: &mut GripSums) -> bool {
        let (dt, alpha, v_grip) = (self.dt, self.alpha, self.v_grip);
        let Advance {
            x,
            y,
            th,
            vx,
            vy,
            w,
            fx,
            fy,
            tq,
            inv_m,
            inv_i,
            ..
        } = self;
        match self.kind[k] {
            Kinematics::Dynamic => {
                // undamped (the strip): F itself, without reading the reference velocity
                // (`damped` with alpha 0 is F bit for bit: `integrate_simd::four`)
                let undamped = alpha == 0.0;
                let fxd = if undamped {
                    fx[k]
                } else {
                    damped(fx[k], vx[k] - self.vref[k], alpha)
                };
                let fyd = if undamped {
                    fy[k]
                } else {
                    damped(fy[k], vy[k], alpha)
                };
                vx[k] += fxd * inv_m[k] * dt;
                vy[k] += fyd * inv_m[k] * dt;
                x[k] += vx[k] * dt;
                y[k] += vy[k] * dt;
                if self.torques {
                    let tqd = if undamped {
                        tq[k]
                    } else {
                        damped(tq[k], w[k], alpha)
                    };
                    w[k] += tqd * inv_i[k] * dt;
                    th[k] += w[k] * dt;
                }
            }
            Kinematics::Pulled => {
                grips.pulled -= fx[k];
                vx[k] = v_grip;
                vy[k] = 0.0;
                w[k] = 0.0;
                x[k] += v_grip * dt;
            }
            Kinematics::Fixed => {
                grips.fixed += fx[k];
                vx[k] = 0.0;
                vy[k] = 0.0;
                w[k] = 0.0;
            }
            Kinematics::Member => return false,
        }
        fx[k] = 0.0;
        fy[k] = 0.0;
        if self.torques {
            tq[k] = 0.0;
        }
        let (ux, uy) = (
            x[k] - self.x_ref[k] - self.drift[k] * self.tau,
            y[k] - self.y_ref[k],
        );
        ux * ux + uy * uy > self.half_skin2
    }

    /// `one` for every particle: groups of four free particles in AVX2 vectors
    /// (`integrate_simd::four`), groups of four members skipped, every other group one by one.
    /// The grip sums run in particle order as in the scalar loop (only `one` adds to them).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn all_avx2(&mut self, grips: &mut GripSums) -> bool {
        let n = self.kind.len();
        // one length check per step instead of one per array and group in `four`
        assert!(
            self.uniform(),
            "every array of the step has the particle count"
        );
        let damped = self.alpha != 0.0;
        let mut moved = false;
        for k0 in (0..n).step_by(4) {
            let k1 = (k0 + 4).min(n);
            let kinds = &self.kind[k0..k1];
            // the four kinds in one word (`Kinematics` is one byte, `Dynamic` = 0)
            let all_free = match kinds.first_chunk::<4>() {
                Some(c) => u32::from_ne_bytes(c.map(|c| c as u8)) == 0,
                None => false,
            };
            if all_free {
                // SAFETY: k0 + 4 <= n (a full group) and every array has n elements (`uniform`)
                moved |= unsafe {
                    if damped {
                        super::integrate_simd::four::<true>(self, k0)
                    } else {
                        super::integrate_simd::four::<false>(self, k0)
                    }
                };
            } else if !kinds.iter().all(|&c| c == Kinematics::Member) {
                for k in k0..k1 {
                    moved |= self.one(k, grips);
                }
            }
        }
        moved
    }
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
