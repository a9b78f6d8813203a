//! Linear frictional contact (Cundall & Strack 1979; PFC "linear" model without dashpots), the law
//! that takes over after a bond breaks, and the optional glass-glass compressive contact:
//!
//!   overlap g = R1 + R2 - d > 0:   Fn = kn g (compression only, no tension)
//!   fs -= ks dus,   |fs| <= mu Fn  (Coulomb sliding)

/// One candidate contact pair with its stiffness and persistent shear force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub i: u32,
    pub j: u32,
    /// Normal stiffness, N/mm.
    pub kn: f64,
    /// Shear stiffness, N/mm.
    pub ks: f64,
    pub mu: f64,
    /// Shear force on j along the tangent, N.
    pub fs: f64,
    /// Share of the centre distance on i's side, Ri / (Ri + Rj).
    pub arm_i: f64,
}

/// Normal (compressive, > 0) and shear force for an overlap `g` (mm) and shear increment `dus`.
/// Returns `None` when the particles are apart (and the shear force resets).
#[inline(always)]
pub fn update(c: &mut Contact, g: f64, dus: f64) -> Option<(f64, f64)> {
    if g <= 0.0 {
        c.fs = 0.0;
        return None;
    }
    let fn_ = c.kn * g;
    let mut fs = c.fs - c.ks * dus;
    let cap = c.mu * fn_;
    if fs.abs() > cap {
        fs = cap.copysign(fs);
    }
    c.fs = fs;
    Some((fn_, fs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c() -> Contact {
        Contact {
            i: 0,
            j: 1,
            kn: 100.0,
            ks: 50.0,
            mu: 0.5,
            fs: 0.0,
            arm_i: 0.5,
        }
    }

    #[test]
    fn no_tension_and_linear_compression() {
        let mut k = c();
        assert_eq!(update(&mut k, -0.01, 0.0), None);
        let (fn_, fs) = update(&mut k, 0.01, 0.0).unwrap();
        assert!((fn_ - 1.0).abs() < 1e-12);
        assert_eq!(fs, 0.0);
    }

    #[test]
    fn slides_at_mu_fn() {
        let mut k = c();
        // Fn = 1 N, mu Fn = 0.5 N; elastic shear until ks dus = 0.5 -> dus = 0.01
        let (_, fs) = update(&mut k, 0.01, 0.004).unwrap();
        assert!((fs + 0.2).abs() < 1e-12, "elastic: -ks dus");
        let (_, fs) = update(&mut k, 0.01, 0.1).unwrap();
        assert!((fs + 0.5).abs() < 1e-12, "capped at mu Fn");
        // reversing: unloads elastically from the cap
        let (_, fs) = update(&mut k, 0.01, -0.002).unwrap();
        assert!((fs + 0.4).abs() < 1e-12);
    }
}
