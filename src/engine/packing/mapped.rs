//! Paired packings across the interlayer thickness: the PVB packing and its bond network are
//! built at a reference thickness t_ref (`packing_interlayer_mm`) and mapped onto the specimen's
//! interlayer t (`interlayer_mm`), so a study of the thickness keeps one specimen (one packing,
//! one bond network) and its response is continuous in t. A fresh packing of every t is another
//! specimen: its count of disks across the band and of glass-PVB bonds steps with t, which made
//! the coarse MTCT force non-monotone in t (README, Validation loop, Shortfalls (1)).
//!
//! Map (thickness y; the bottom glass surface at y = 0, the top one at t_ref -> t): piecewise
//! linear and continuous,
//!
//!   g(y) = y                 for y <= 0          (PVB nestled between the bottom glass bumps)
//!   g(y) = s y               for 0 < y < t_ref   (the band), s = t / t_ref
//!   g(y) = y - (t_ref - t)   for y >= t_ref      (the top glass row and the PVB between its bumps
//!                                                 move rigidly with the top sheet)
//!
//! x is not mapped. PVB radii are scaled by s_r = min(s, 1). No new overlap (proof): a pair's
//! y-separation shrinks by at most the factor s, so d' >= s d >= s (R_i + R_j) = R_i' + R_j'; for a
//! glass disk (radius R_g, not scaled, centre at -R_g) and a PVB disk whose centre is y_p above the
//! surface, only the part y_p <= d - R_g of the separation is compressed, so
//! d' >= d - (1 - s)(d - R_g) = s d + (1 - s) R_g >= R_g + s R_p (the top sheet likewise).
//! Every bond of the reference network is kept and is stress-free at the mapped geometry (rest
//! distance = mapped distance); the bond-gap rule is not re-applied (relative gaps only grow).
//!
//! Bond stiffness (Voigt, affine estimate of a bond network's stiffness: C_abcd = (1/V) sum_b
//! K_b l_a l_b l_c l_d / |l|^2, Love-Weber). An affine map F with area ratio J = det F turns a
//! bond of branch vector l into l' = F l and crowds the bond directions: tan theta' = (F_yy/F_xx)
//! tan theta, d theta'/d theta = J |l|^2 / |l'|^2. With the bond stiffness K' = phi K and
//!
//!   phi = (J |l|^2 / |l'|^2)^2
//!
//! the mapped network has the reference's fabric and so its Voigt stiffness tensor, for an
//! isotropic reference exactly (one factor J |l|^2/|l'|^2 restores the density of directions,
//! the other the length^2 / area weight). Checks: a similarity F = s I gives phi = 1 (a bonded-disk
//! network with stiffness independent of size is scale-invariant); F = diag(1, s) gives phi = s^2
//! for bonds along x and 1/s^2 along y. Without it a thinner band keeps every bond along x in a
//! smaller area: its E_x would grow as 1/s and the membrane stiffness E t would not change with t,
//! the very thing a thickness input must change. phi multiplies the bond section (the engine's
//! out-of-plane thickness of that bond), so the bond's stresses at a given elongation, hence its
//! strengths and softening, are those of the reference bond. The non-affine part of the
//! response is not in this estimate; `tests` compares the mapped network's E, nu, G with fresh
//! packings of the new width through the static elastic probe.

/// The thickness map of one laminate (module header), t_ref and t in mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThicknessMap {
    pub t_ref: f64,
    pub t: f64,
}

impl ThicknessMap {
    /// The map from `t_ref` to `t`, or None when they are equal (no mapping: the fresh packing,
    /// bit for bit) or not both positive and finite.
    pub fn new(t_ref: f64, t: f64) -> Option<ThicknessMap> {
        let ok = t_ref.is_finite() && t.is_finite() && t_ref > 0.0 && t > 0.0;
        (ok && t_ref != t).then_some(ThicknessMap { t_ref, t })
    }

    /// Stretch of the band, s = t / t_ref.
    pub fn stretch(&self) -> f64 {
        self.t / self.t_ref
    }

    /// Factor on the PVB radii, min(s, 1).
    pub fn radius_factor(&self) -> f64 {
        self.stretch().min(1.0)
    }

    /// Mapped height of reference height `y`, mm.
    pub fn y(&self, y: f64) -> f64 {
        if y <= 0.0 {
            y
        } else if y >= self.t_ref {
            y - (self.t_ref - self.t)
        } else {
            y * self.stretch()
        }
    }

    /// Local slope of the map at reference height `y` (the area ratio J there).
    pub fn slope(&self, y: f64) -> f64 {
        if y > 0.0 && y < self.t_ref {
            self.stretch()
        } else {
            1.0
        }
    }

    /// Stiffness factor phi = (J |l|^2 / |l'|^2)^2 of a bond with reference branch vector `l`
    /// from height `y_i` (mm) to the other disk, J its mean slope (dy' / dy; the slope at the
    /// midpoint for a bond along x).
    pub fn bond_factor(&self, y_i: f64, l: (f64, f64)) -> f64 {
        let y_j = y_i + l.1;
        let ly_m = self.y(y_j) - self.y(y_i);
        let l2 = l.0 * l.0 + l.1 * l.1;
        let lm2 = l.0 * l.0 + ly_m * ly_m;
        if l2 <= 0.0 || lm2 <= 0.0 {
            return 1.0;
        }
        let j = if l.1.abs() > 1e-9 * l2.sqrt() {
            ly_m / l.1
        } else {
            self.slope(0.5 * (y_i + y_j))
        };
        (j * l2 / lm2).powi(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_is_continuous_and_the_identity_is_no_map() {
        assert!(ThicknessMap::new(0.76, 0.76).is_none());
        assert!(ThicknessMap::new(0.0, 0.76).is_none());
        let m = ThicknessMap::new(0.76, 0.62).unwrap();
        let s = 0.62 / 0.76;
        for &y in &[-0.3, -1e-12, 0.0, 0.3, 0.76 - 1e-12, 0.76, 1.0] {
            let (a, b) = (m.y(y - 1e-9), m.y(y + 1e-9));
            assert!((b - a).abs() < 3e-9, "jump at {y}");
        }
        assert_eq!(m.y(-0.2), -0.2);
        assert!((m.y(0.38) - 0.38 * s).abs() < 1e-15);
        assert!((m.y(0.96) - (0.96 - 0.14)).abs() < 1e-12);
        assert!((m.radius_factor() - s).abs() < 1e-15);
        assert_eq!(ThicknessMap::new(0.76, 0.8).unwrap().radius_factor(), 1.0);
    }

    /// The closed forms of the header: phi = s^2 along x, 1/s^2 along y inside the band, 1 for a
    /// bond outside it (not deformed) and for any bond under a similarity (checked on the pure
    /// formula with J = s^2 and l' = s l).
    #[test]
    fn bond_factor_closed_forms() {
        let m = ThicknessMap::new(1.0, 0.8).unwrap();
        let s: f64 = 0.8;
        assert!((m.bond_factor(0.5, (0.2, 0.0)) - s * s).abs() < 1e-12);
        assert!((m.bond_factor(0.3, (0.0, 0.2)) - 1.0 / (s * s)).abs() < 1e-12);
        assert!((m.bond_factor(-0.5, (0.1, 0.2)) - 1.0).abs() < 1e-12);
        assert!((m.bond_factor(1.2, (0.1, 0.2)) - 1.0).abs() < 1e-12);
        // at 45 degrees: J = s, |l'|^2 / |l|^2 = (1 + s^2) / 2
        let want = (2.0 * s / (1.0 + s * s)).powi(2);
        assert!((m.bond_factor(0.3, (0.2, 0.2)) - want).abs() < 1e-12);
        // the directions' density: integrating phi-weighted mapped directions over a uniform
        // reference fan gives the same second moment of the fabric as the reference
        let n = 20_000;
        let (mut xx, mut yy) = (0.0, 0.0);
        for k in 0..n {
            let th = std::f64::consts::PI * (k as f64 + 0.5) / n as f64;
            let l = (th.cos() * 0.1, th.sin() * 0.1);
            let phi = m.bond_factor(0.5 - 0.5 * l.1, l);
            let lm = (l.0, l.1 * s);
            // the weight phi K |l'|^2 / (J V) of direction n' times n'_a n'_a (K = V = 1)
            xx += phi * lm.0 * lm.0 / s;
            yy += phi * lm.1 * lm.1 / s;
        }
        let (xx, yy) = (xx / n as f64, yy / n as f64);
        // reference: |l|^2 <cos^2> = 0.01 / 2 each
        assert!((xx / 0.005 - 1.0).abs() < 1e-3, "xx {xx}");
        assert!((yy / 0.005 - 1.0).abs() < 1e-3, "yy {yy}");
    }
}
