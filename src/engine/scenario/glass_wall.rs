//! Smooth glass wall: the glass-PVB interface of a glass fragment as a flat face (y = 0 for
//! the bottom sheet, y = t_i for the top), independent of the glass disk radius
//! (`docs/physics.md`, Glass-PVB interface).
//!
//! Every PVB disk of the first layer (surface within the bond gap of the face, `BOND_GAP` x its
//! radius) is bonded to the face of the fragment under its centre, x_a <= x < x_b. The bond is
//! anchored at a member point of the rigid fragment (an "anchor" disk of the fragment, inside the
//! glass, tangent to the face below the PVB centre), so it moves with the fragment's body frame.
//! Bonded glass has no rigid body: there the anchor is a glass disk of its own (scaled glass
//! mass) tied by unbreakable lattice bonds to the two interface-row disks nearest in x
//! (`laminate::tie_anchors`).
//! Its section is the disk's tributary length along the face times the specimen width b:
//!
//!   L_k = min(x_b, (x_k + x_{k+1}) / 2) - max(x_a, (x_{k-1} + x_k) / 2)   (x sorted on the face)
//!   A_k = L_k b,  R_bond = L_k / 2,  I_k = L_k^3 b / 12,
//!
//! so sum_k A_k = (x_b - x_a) b exactly and the interface stiffness and strength per unit area
//! are the wall's values whatever the disk sizes.
//!
//! Wall values (calibrated adhesion, `HOMOGENISED`): the paper calibrated Table 2 (kn 53, ks
//! 30 N/mm^3, 8 MPa, 6 MPa) on its bumpy row of glass disks, where a bond's area is 2 r_pvb b
//! and the bonds are inclined; Table 2 per unit area of a flat face is a different, weaker
//! interface (TCT 207-228 N instead of the bumpy row's 325 N). The wall therefore carries the
//! bumpy Table 2 interface homogenised by the virtual interface test
//! (`interface_probe.rs`, `fraglam interface-probe`): per unit area, the wall's kn, ks and
//! tensile strength are those with which the smooth wall's probe response equals the bumpy
//! row's in the three quantities the laminate tests depend on: the mode I opening stiffness
//! and the mode II slip stiffness of the first-layer disk centres (the MTCT moduli), and the
//! mode II energy to separation (the TCT debond, a lap-shear debond). In the probe's mode II a
//! wall bond fails in tension (the first-layer disk rolls, and the moment of the bond,
//! kn I theta, reaches the tensile strength at a shear traction of 2.4 MPa with Table 2), so the
//! cohesion does not govern there and stays Table 2's, and one tensile strength sets both
//! modes' energies: the mode I energy is then 1.7x the bumpy row's. In the TCT most wall bonds
//! of the homogenised wall break in shear (the cohesion governs there; docs/fidelity.md,
//! section 8).
//!
//! Anchor geometry: radius L_k / 2, centre (x_k, y_face - s L_k / 2) with s = +1 on the bottom
//! sheet (PVB above the face) and -1 on the top. Then
//! - the bond's contact point (at the share r_a / (r_a + r_p) of the centre distance from the
//!   anchor) lies on the face for a disk touching it;
//! - the anchor's diameter is the tributary length, so the debonded-length account (diameters
//!   of glass disks that lost their adhesion) sums to the debonded face length;
//! - once the bond is gone, the anchor and its PVB disk overlap exactly when the disk's centre
//!   comes closer to the face than its radius (the disk penetrates the face): the glass-PVB
//!   contact of the anchors is the compressive wall contact, with bumps of the PVB disk's size
//!   (not the glass disk's).
//!
//! Shared nodes on the smooth wall (`materials::wall_pin`): the same first-layer disks, pinned
//! to their anchor by an unbreakable hinge: normal and shear stiffness per unit area
//! E* / t_i / `PIN_COMPLIANCE_RATIO` (the link adds 1 % of the interlayer's own compliance
//! across its thickness, i.e. no relative separation of glass and PVB), no bending stiffness
//! (the disk shares the point on the face, not its rotation). So the disks stay PVB disks: they
//! can roll about their foot and their soft bonds keep deforming. A glass-stiff link (the
//! lattice kn A, about 2e6 N/mm) would cut the stable time step about 37 times; a pin with
//! bending stiffness would lock the first layer's rotations and translations to the glass, the
//! old member rule in all but name (measured: docs/fidelity.md, section 6).

use super::materials::{self, BOND_GAP};
use crate::engine::config::{Adhesion, Plan};
use crate::engine::world::{BondClass, Kinematics, Law, Material, World};

/// The face of one rigid fragment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    /// Rigid body of the fragment, or `NO_FACE_BODY` with bonded glass (the caller ties the
    /// anchors to the fragment's interface-row disks).
    pub body: usize,
    /// How the fragment moves (its anchors take it when there is no rigid body).
    pub kind: Kinematics,
    /// Glass sheet: 0 bottom (PVB above the face), 1 top (PVB below).
    pub sheet: u8,
    /// Span along the specimen, mm.
    pub xa: f64,
    pub xb: f64,
    /// Height of the face, mm (0 bottom sheet, t_i top sheet).
    pub y: f64,
}

impl Face {
    /// +1 if the PVB lies above the face (bottom sheet), -1 below (top sheet).
    pub fn side(&self) -> f64 {
        if self.sheet == 0 {
            1.0
        } else {
            -1.0
        }
    }

    /// Distance (mm) from the face to a disk's surface (negative: the disk penetrates it).
    pub fn surface_gap(&self, y: f64, r: f64) -> f64 {
        self.side() * (y - self.y) - r
    }

    /// Is the disk of centre height `y`, radius `r` in the first layer on this face (its surface
    /// within the bond gap)? The x test (centre over the face) is separate.
    pub fn touches(&self, y: f64, r: f64) -> bool {
        self.surface_gap(y, r) < BOND_GAP * r
    }

    /// Does the face lie under x (x_a <= x < x_b)?
    pub fn covers(&self, x: f64) -> bool {
        x >= self.xa && x < self.xb
    }

    /// Centre (x, y) of the anchor of a disk at abscissa `x` with tributary length `l`.
    pub fn anchor_centre(&self, x: f64, l: f64) -> (f64, f64) {
        (x, self.y - self.side() * 0.5 * l)
    }
}

/// `Face::body` of a fragment without a rigid body (bonded glass).
pub const NO_FACE_BODY: usize = usize::MAX;

/// Tributary lengths (mm) along [xa, xb] of points at sorted abscissae `xs`: each point owns
/// the face from the midpoint with its left neighbour (or xa) to the midpoint with its right
/// neighbour (or xb). They sum to xb - xa.
pub fn tributary_lengths(xs: &[f64], xa: f64, xb: f64) -> Vec<f64> {
    let n = xs.len();
    (0..n)
        .map(|k| {
            let left = if k == 0 {
                xa
            } else {
                0.5 * (xs[k - 1] + xs[k])
            };
            let right = if k + 1 == n {
                xb
            } else {
                0.5 * (xs[k] + xs[k + 1])
            };
            (right - left).max(0.0)
        })
        .collect()
}

/// Bond every first-layer disk among the PVB disks `first..first + count` to the face of the
/// fragment under its centre, through a new anchor member of that fragment, on its tributary
/// length: calibrated adhesion (`wall_interface` per unit area) or the shared-node pin, by the plan's
/// `adhesion` (module header). The anchors are appended after the last particle, massless;
/// returns (face index, anchor) for each, so that with bonded glass (no rigid body) the caller
/// can give them mass and tie them to the glass.
pub fn bond_first_layer(
    plan: &Plan,
    w: &mut World,
    faces: &[Face],
    first: usize,
    count: usize,
) -> Vec<(usize, u32)> {
    let t = plan.width_mm;
    let mut anchors = Vec::new();
    let mut on: Vec<Vec<(f64, usize)>> = vec![Vec::new(); faces.len()];
    for k in first..first + count {
        let (x, y, r) = (w.particles.x[k], w.particles.y[k], w.particles.radius[k]);
        for (f, face) in faces.iter().enumerate() {
            if face.covers(x) && face.touches(y, r) {
                on[f].push((x, k));
            }
        }
    }
    for (f, (face, disks)) in faces.iter().zip(on.iter_mut()).enumerate() {
        disks.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let xs: Vec<f64> = disks.iter().map(|d| d.0).collect();
        for (&(x, k), l) in disks.iter().zip(tributary_lengths(&xs, face.xa, face.xb)) {
            if l <= 0.0 {
                continue;
            }
            let (xa, ya) = face.anchor_centre(x, l);
            let a = w.particles.push(
                xa,
                ya,
                0.5 * l,
                0.0,
                0.0,
                Material::Glass,
                face.kind,
                face.sheet,
            );
            if face.body != NO_FACE_BODY {
                w.attach(a, face.body);
            }
            anchors.push((f, a));
            let d = (w.particles.y[k] - ya).abs();
            let (c, e) = match plan.adhesion {
                Adhesion::Calibrated => materials::wall_adhesion_bond(plan, k as u32, a, l, d, t),
                Adhesion::SharedNodes => materials::wall_pin(plan, k as u32, a, l, d, t),
            };
            w.bonds.push(Law::Parallel, BondClass::GlassPvb, c, e);
        }
    }
    anchors
}

/// Factors on the plan's Table 2 values that give the smooth wall's adhesion per unit area:
/// the bumpy Table 2 interface homogenised by probe `interface_probe` (module header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homogenised {
    pub kn: f64,
    pub ks: f64,
    pub tensile_strength: f64,
    pub cohesion: f64,
}

/// Homogenised from the bumpy Table 2 interface by probe `interface_probe` (`fraglam
/// interface-probe`, paper resolution, glass disk radius 0.25 mm, 8 x 0.76 mm specimen at
/// 20 mm/s, seeds 1-3, 2026-12-15): bumpy row mode I centre stiffness 53.94 +- 0.44 N/mm^3,
/// mode II centre stiffness 21.66 +- 0.88 N/mm^3, mode II energy 0.396 +- 0.015 N/mm; the smooth
/// wall meets the three with kn 53.94, ks 63.2 N/mm^3 and a tensile strength of 11.0 MPa
/// (a fixed-point iteration of the probe on the wall's three values, converged to 0.1 %).
pub const HOMOGENISED: Homogenised = Homogenised {
    kn: 53.94 / 53.0,
    ks: 63.2 / 30.0,
    tensile_strength: 11.0 / 8.0,
    cohesion: 1.0,
};

/// The smooth wall's calibrated adhesion per unit area: (kn, ks) in N/mm^3, (tensile strength,
/// cohesion) in MPa, the plan's Table 2 values times `HOMOGENISED`.
pub fn wall_interface(plan: &Plan) -> [f64; 4] {
    let (s, h) = (&plan.interface, HOMOGENISED);
    [
        s.kn_n_mm3 * h.kn,
        s.ks_n_mm3 * h.ks,
        s.tensile_strength_mpa * h.tensile_strength,
        s.cohesion_mpa * h.cohesion,
    ]
}

/// Stiffness per unit area (N/mm^3) of the shared-node pin, normal and shear: E* / t_i over
/// `PIN_COMPLIANCE_RATIO` (module header).
pub fn pin_stiffness_n_mm3(pvb_emod_mpa: f64, interlayer_mm: f64) -> f64 {
    pvb_emod_mpa / interlayer_mm / PIN_COMPLIANCE_RATIO
}

/// Compliance of the shared-node pin relative to the interlayer's, E* / t_i: 1 %.
pub const PIN_COMPLIANCE_RATIO: f64 = 0.01;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tributary_lengths_tile_the_face() {
        let xs = [0.1, 0.35, 0.6, 1.2, 1.9];
        let l = tributary_lengths(&xs, 0.0, 2.0);
        let sum: f64 = l.iter().sum();
        assert!((sum - 2.0).abs() < 1e-12, "sum {sum}");
        assert!((l[0] - 0.225).abs() < 1e-12);
        assert!((l[2] - (0.9 - 0.475)).abs() < 1e-12);
        assert!((l[4] - (2.0 - 1.55)).abs() < 1e-12);
        assert!(tributary_lengths(&[], 0.0, 1.0).is_empty());
        assert_eq!(tributary_lengths(&[0.3], 0.0, 1.0), vec![1.0]);
    }

    #[test]
    fn faces_know_their_side() {
        let bottom = Face {
            body: 0,
            kind: Kinematics::Dynamic,
            sheet: 0,
            xa: 0.0,
            xb: 1.0,
            y: 0.0,
        };
        let top = Face {
            sheet: 1,
            y: 0.76,
            ..bottom
        };
        assert!((bottom.surface_gap(0.12, 0.1) - 0.02).abs() < 1e-12);
        assert!((top.surface_gap(0.64, 0.1) - 0.02).abs() < 1e-12);
        assert!(bottom.touches(0.105, 0.1) && !bottom.touches(0.115, 0.1));
        assert!(top.touches(0.655, 0.1) && !top.touches(0.645, 0.1));
        assert_eq!(bottom.anchor_centre(0.5, 0.2), (0.5, -0.1));
        let (_, ya) = top.anchor_centre(0.5, 0.2);
        assert!((ya - 0.86).abs() < 1e-12);
        assert!(bottom.covers(0.0) && !bottom.covers(1.0));
    }

    #[test]
    fn pin_is_a_hundred_times_the_interlayer_stiffness() {
        // E* = 8 MPa over 0.76 mm: 10.5 N/mm^3 per unit area across the layer; the pin 100x
        let k = pin_stiffness_n_mm3(8.0, 0.76);
        assert!((k - 100.0 * 8.0 / 0.76).abs() < 1e-9);
    }
}
