//! Plane-stress continuum reference of the MTCT initial modulus: the interlayer as a 2D elastic
//! layer (not a membrane) between rigid glass fragments, bonded to them by an elastic interface,
//! solved by finite elements on one periodic cell. It removes the two approximations of the
//! first-order shear lag (parent module): the uniform shear across each half of the interlayer
//! and the neglected interface compliance. Where the shear-lag decay length 1 / lambda =
//! t sqrt(E / G) / 2 is not long against t (here lambda t = 2 sqrt(G / E) ~ 1.2), the strain at a
//! crack is not a membrane stretch over 1 / lambda but a 2D field concentrated at the two crack
//! corners, and the 1D model misses it.
//!
//! Cell (per unit width b): x in [0, l) periodic, y in [0, t]; isotropic plane stress with E and
//! nu = E / (2 G) - 1 (so that the layer has the E and G the shear lag uses). Glass: rigid
//! fragments of length l in each sheet; bottom cracks at x = 0 (mod l), top cracks at 0
//! (aligned) or l / 2 (offset). Under the mean strain eps each fragment translates by
//! U_f = eps x_f (x_f its centre; by the translation symmetry of the aligned cell and the glide
//! symmetry x -> x + l/2, y -> t - y of the offset one, no fragment is loaded differently from
//! another); fragment rotation and lift are neglected. Displacement u = eps x e_x + w with w
//! periodic. Interface: springs per unit area kn (normal), ks (tangential) between each face
//! point and the fragment under it (calibrated adhesion: Table 2), none within `gap_mm / 2` of a
//! crack (an unbonded strip; the DEM specimens have gap 0: fragments touch).
//!
//! Energy of the cell at eps = 1, minimised over w:
//!   Pi(w) = 1/2 int (eps(w) + e_xx) : C : (eps(w) + e_xx) dA
//!         + 1/2 int_faces [ks (w_x + x - U_f)^2 + kn w_y^2] dx,
//! and E0 = 2 Pi_min / (t l) (the cell stores 1/2 sigma eps t l: sigma = E0 eps over the
//! interlayer section, the MTCT convention). Bilinear quadrilaterals (2 x 2 Gauss), `ny` across
//! t, square-ish in x, face springs lumped on the nodes by tributary length (split at cracks and
//! gaps), preconditioned conjugate gradients on the matrix-free operator.
//!
//! Checks (tests below, and `tests/fidelity.rs`): with a compliant interface (decay length long
//! against t) both layouts tend to the first-order shear lag with the same interface; long
//! offset fragments tend to the lap joint a^2 / (t (t / G + 2 / k_s)) (uniform shear, exact);
//! halving the elements changes E0 by < 3 % from `DEFAULT_NY`. A perfect bond (k -> inf) at a
//! crack without a gap has no finite continuum limit: the displacement step at the crack corner
//! is a surface dislocation, energy ~ ln(t / h), so the interface compliance (or a gap) is what
//! regularises the crack corner, in the DEM as here.

use super::{packing_constants_mpa, ShearLagInputs};
use crate::input::{Adhesion, Cracks, Plan, TestKind};
use serde::Serialize;

/// Elements across the interlayer thickness of the reference (E0 within about 2 % of the mesh
/// limit: 16 -> 32 changes it by 2.3 % aligned, 1.0 % offset at N50 10).
pub const DEFAULT_NY: usize = 16;

/// One periodic MTCT cell (mm, MPa, N/mm^3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Fragment length l (crack spacing in each sheet), mm.
    pub fragment_mm: f64,
    /// Interlayer thickness t, mm.
    pub interlayer_mm: f64,
    /// Interlayer Young's modulus E, MPa.
    pub young_mpa: f64,
    /// Interlayer shear modulus G, MPa (E / 3 < G <= E / 2 for 0 <= nu < 1/2).
    pub shear_mpa: f64,
    /// Interface normal and shear stiffness per unit area, N/mm^3.
    pub interface_kn_n_mm3: f64,
    pub interface_ks_n_mm3: f64,
    /// Unbonded face strip centred on each crack, mm (0: bonded up to the crack).
    pub gap_mm: f64,
    pub cracks: Cracks,
}

/// Result of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// E0 = 2 Pi / (t l), MPa.
    pub modulus_mpa: f64,
    /// Elements across the thickness and along the cell.
    pub ny: usize,
    pub nx: usize,
    /// Conjugate-gradient iterations and final relative residual.
    pub iterations: usize,
    pub residual: f64,
}

/// The continuum reference of one MTCT plan (rigid glass, calibrated adhesion, default packing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContinuumReference {
    pub aligned_mpa: f64,
    pub offset_mpa: f64,
    /// offset / aligned.
    pub ratio: f64,
    pub pvb_young_mpa: f64,
    pub pvb_shear_mpa: f64,
    pub interface_kn_n_mm3: f64,
    pub interface_ks_n_mm3: f64,
    /// Elements across t.
    pub ny: usize,
}

/// The plane-stress reference of an MTCT plan with calibrated adhesion and the packing's measured
/// constants (`packing_constants_mpa`); None for other tests, shared nodes (the pin has no
/// finite-compliance counterpart here: a perfect bond at a crack corner has no mesh limit) or
/// packings without measured constants. Rigid glass whatever the plan's glass model (elastic
/// 5 mm plies move the shear lag by < 0.5 %).
pub fn mtct_continuum(plan: &Plan, ny: usize) -> Option<ContinuumReference> {
    if plan.test != TestKind::Mtct || plan.adhesion != Adhesion::Calibrated {
        return None;
    }
    let (e, g) = packing_constants_mpa(plan)?;
    Some(reference_for(plan, e, g, ny))
}

/// The plane-stress reference of an MTCT plan for given PVB constants E and G, MPa (e.g. freshly
/// probed ones, as `fraglam packing-constants` has), with the plan's Table 2 interface.
pub fn reference_for(plan: &Plan, e: f64, g: f64, ny: usize) -> ContinuumReference {
    let inp = ShearLagInputs::from_plan(plan, e, true);
    let cell = |cracks| Cell {
        fragment_mm: inp.fragment_mm,
        interlayer_mm: inp.interlayer_mm,
        young_mpa: e,
        shear_mpa: g,
        interface_kn_n_mm3: plan.interface.kn_n_mm3,
        interface_ks_n_mm3: plan.interface.ks_n_mm3,
        gap_mm: 0.0,
        cracks,
    };
    let a = solve(&cell(Cracks::Aligned), ny).modulus_mpa;
    let o = solve(&cell(Cracks::Offset), ny).modulus_mpa;
    ContinuumReference {
        aligned_mpa: a,
        offset_mpa: o,
        ratio: o / a,
        pvb_young_mpa: e,
        pvb_shear_mpa: g,
        interface_kn_n_mm3: plan.interface.kn_n_mm3,
        interface_ks_n_mm3: plan.interface.ks_n_mm3,
        ny,
    }
}

/// Stiffness (8 x 8) and affine load (8) of a dx x dy plane-stress bilinear element, node order
/// (0,0), (1,0), (1,1), (0,1), dofs (u_x, u_y) per node; load f = int B^T C e_xx dA.
fn element(dx: f64, dy: f64, e: f64, nu: f64) -> ([[f64; 8]; 8], [f64; 8]) {
    let c = e / (1.0 - nu * nu);
    let d = [
        [c, c * nu, 0.0],
        [c * nu, c, 0.0],
        [0.0, 0.0, c * (1.0 - nu) / 2.0],
    ];
    let (xi_n, eta_n) = ([-1.0, 1.0, 1.0, -1.0], [-1.0, -1.0, 1.0, 1.0]);
    let g = 1.0 / 3f64.sqrt();
    let mut k = [[0.0; 8]; 8];
    let mut f = [0.0; 8];
    let w = dx * dy / 4.0; // Gauss weight 1 x Jacobian
    for (xi, eta) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
        let mut b = [[0.0; 8]; 3];
        for n in 0..4 {
            let dndx = xi_n[n] * (1.0 + eta_n[n] * eta) / 4.0 * 2.0 / dx;
            let dndy = eta_n[n] * (1.0 + xi_n[n] * xi) / 4.0 * 2.0 / dy;
            b[0][2 * n] = dndx;
            b[1][2 * n + 1] = dndy;
            b[2][2 * n] = dndy;
            b[2][2 * n + 1] = dndx;
        }
        let mut db = [[0.0; 8]; 3];
        for r in 0..3 {
            for col in 0..8 {
                db[r][col] = (0..3).map(|s| d[r][s] * b[s][col]).sum();
            }
        }
        for (i, ki) in k.iter_mut().enumerate() {
            for (j, kij) in ki.iter_mut().enumerate() {
                *kij += w * (0..3).map(|r| b[r][i] * db[r][j]).sum::<f64>();
            }
            f[i] += w * db[0][i]; // B^T C e_xx = (C B)^T row of xx
        }
    }
    (k, f)
}

/// Face springs of one node: (tributary length, fragment displacement at eps = 1) pieces.
fn face_pieces(x: f64, dx: f64, crack0: f64, l: f64, gap: f64) -> Vec<(f64, f64)> {
    // split [x - dx/2, x + dx/2] at crack lines and gap edges
    let (lo, hi) = (x - 0.5 * dx, x + 0.5 * dx);
    let mut cuts = vec![lo, hi];
    let k0 = ((lo - crack0) / l).floor() as i64 - 1;
    for k in k0..k0 + 4 {
        let c = crack0 + k as f64 * l;
        for p in [c - 0.5 * gap, c, c + 0.5 * gap] {
            if p > lo && p < hi {
                cuts.push(p);
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut out = Vec::new();
    for s in cuts.windows(2) {
        let (a, b) = (s[0], s[1]);
        if b - a <= 1e-15 * l {
            continue;
        }
        let m = 0.5 * (a + b);
        let k = ((m - crack0) / l).floor();
        let c = crack0 + k * l;
        if m - c < 0.5 * gap || c + l - m < 0.5 * gap {
            continue; // unbonded strip
        }
        out.push((b - a, c + 0.5 * l));
    }
    out
}

/// The cell's E0 with `ny` elements across the thickness (square elements, rounded to fit l).
///
/// Over 80 lines: mesh, face springs, element loads, the matrix-free operator and the energy
/// share the same index closures; split, they would pass the mesh and six arrays around.
pub fn solve(cell: &Cell, ny: usize) -> Solution {
    let (l, t) = (cell.fragment_mm, cell.interlayer_mm);
    let nu = cell.young_mpa / (2.0 * cell.shear_mpa) - 1.0;
    let dy = t / ny as f64;
    let mut nx = ((l / dy).round() as usize).max(2);
    if cell.cracks == Cracks::Offset && nx % 2 == 1 {
        nx += 1; // the top cracks at l / 2 on a node
    }
    let dx = l / nx as f64;
    let (ke, fe) = element(dx, dy, cell.young_mpa, nu);
    let nn = nx * (ny + 1);
    let node = |i: usize, j: usize| j * nx + (i % nx);
    // face springs: diagonal stiffness and load per node dof
    let mut kd = vec![0.0; 2 * nn];
    let mut load = vec![0.0; 2 * nn];
    let mut spring_c = 0.0; // energy of the springs at w = 0
    let top0 = match cell.cracks {
        Cracks::Aligned => 0.0,
        Cracks::Offset => 0.5 * l,
    };
    for (j, crack0) in [(0usize, 0.0), (ny, top0)] {
        for i in 0..nx {
            let x = i as f64 * dx;
            let n = node(i, j);
            for (len, uf) in face_pieces(x, dx, crack0, l, cell.gap_mm) {
                let (ks, kn) = (cell.interface_ks_n_mm3 * len, cell.interface_kn_n_mm3 * len);
                kd[2 * n] += ks;
                kd[2 * n + 1] += kn;
                // 1/2 ks (w + x - U)^2 = 1/2 ks w^2 + ks (x - U) w + 1/2 ks (x - U)^2
                load[2 * n] += ks * (x - uf);
                spring_c += 0.5 * ks * (x - uf) * (x - uf);
            }
        }
    }
    let dofs = |i: usize, j: usize| {
        let ns = [
            node(i, j),
            node(i + 1, j),
            node(i + 1, j + 1),
            node(i, j + 1),
        ];
        let mut d = [0usize; 8];
        for (a, &n) in ns.iter().enumerate() {
            d[2 * a] = 2 * n;
            d[2 * a + 1] = 2 * n + 1;
        }
        d
    };
    for j in 0..ny {
        for i in 0..nx {
            for (a, &d) in dofs(i, j).iter().enumerate() {
                load[d] += fe[a];
            }
        }
    }
    let apply = |w: &[f64], out: &mut [f64]| {
        for (o, (&k, &v)) in out.iter_mut().zip(kd.iter().zip(w)) {
            *o = k * v;
        }
        for j in 0..ny {
            for i in 0..nx {
                let d = dofs(i, j);
                let we: [f64; 8] = std::array::from_fn(|a| w[d[a]]);
                for a in 0..8 {
                    out[d[a]] += (0..8).map(|b| ke[a][b] * we[b]).sum::<f64>();
                }
            }
        }
    };
    let mut diag = kd.clone();
    for j in 0..ny {
        for i in 0..nx {
            for (a, &d) in dofs(i, j).iter().enumerate() {
                diag[d] += ke[a][a];
            }
        }
    }
    // K w = -load
    let b: Vec<f64> = load.iter().map(|v| -v).collect();
    let (w, iterations, residual) = pcg(&apply, &diag, &b, 1e-11, 200_000);
    // Pi_min = c + 1/2 load . w (K w = -load)
    let bulk_c = 0.5 * cell.young_mpa / (1.0 - nu * nu) * l * t;
    let pi = bulk_c + spring_c + 0.5 * load.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>();
    Solution {
        modulus_mpa: 2.0 * pi / (t * l),
        ny,
        nx,
        iterations,
        residual,
    }
}

/// Jacobi-preconditioned conjugate gradients; returns (x, iterations, relative residual).
fn pcg(
    apply: &dyn Fn(&[f64], &mut [f64]),
    diag: &[f64],
    b: &[f64],
    tol: f64,
    max_iter: usize,
) -> (Vec<f64>, usize, f64) {
    let n = b.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let bn = dot(b, b).sqrt().max(1e-300);
    let mut z: Vec<f64> = r.iter().zip(diag).map(|(r, d)| r / d).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; n];
    for it in 0..max_iter {
        let rn = dot(&r, &r).sqrt() / bn;
        if rn < tol {
            return (x, it, rn);
        }
        apply(&p, &mut ap);
        let alpha = rz / dot(&p, &ap);
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        for k in 0..n {
            z[k] = r[k] / diag[k];
        }
        let rz2 = dot(&r, &z);
        let beta = rz2 / rz;
        rz = rz2;
        for k in 0..n {
            p[k] = z[k] + beta * p[k];
        }
    }
    let rn = dot(&r, &r).sqrt() / bn;
    (x, max_iter, rn)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(l: f64, cracks: Cracks) -> Cell {
        Cell {
            fragment_mm: l,
            interlayer_mm: 0.76,
            young_mpa: 4.73,
            shear_mpa: 1.76,
            interface_kn_n_mm3: 53.0,
            interface_ks_n_mm3: 30.0,
            gap_mm: 0.0,
            cracks,
        }
    }

    #[test]
    fn face_pieces_split_at_cracks_and_gaps() {
        // a node on a crack: half to each fragment
        let p = face_pieces(0.0, 0.2, 0.0, 4.0, 0.0);
        assert_eq!(p, vec![(0.1, -2.0), (0.1, 2.0)]);
        // the same with a 0.1 gap: 0.05 on each side unbonded
        let p = face_pieces(0.0, 0.2, 0.0, 4.0, 0.1);
        assert!((p[0].0 - 0.05).abs() < 1e-12 && (p[1].0 - 0.05).abs() < 1e-12);
        // an interior node: one piece, its fragment's centre
        let p = face_pieces(1.0, 0.2, 0.0, 4.0, 0.0);
        assert!(
            p.len() == 1 && (p[0].0 - 0.2).abs() < 1e-12 && p[0].1 == 2.0,
            "{p:?}"
        );
    }

    fn shear_lag(c: &Cell) -> f64 {
        let inp = ShearLagInputs {
            fragment_mm: c.fragment_mm,
            interlayer_mm: c.interlayer_mm,
            glass_mm: 5.0,
            glass_young_mpa: f64::INFINITY,
            pvb_young_mpa: c.young_mpa,
            interface_ks_n_mm3: c.interface_ks_n_mm3,
        };
        super::super::shear_lag_modulus_mpa(&inp, c.shear_mpa, c.cracks)
    }

    /// A compliant interface (0.1 N/mm^3: lambda t = 0.18) makes the decay length long against t,
    /// where the membrane kinematics is exact to O((lambda t)^2): the continuum meets the shear
    /// lag with the same interface within 3 %, both layouts.
    #[test]
    fn compliant_interface_gives_the_shear_lag() {
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            let mut c = cell(15.8, cracks);
            c.interface_kn_n_mm3 = 0.1;
            c.interface_ks_n_mm3 = 0.1;
            let s = solve(&c, 8);
            assert!(s.residual < 1e-10, "{s:?}");
            let sl = shear_lag(&c);
            assert!(
                (s.modulus_mpa / sl - 1.0).abs() < 0.03,
                "{cracks:?}: FE {} vs shear lag {sl}",
                s.modulus_mpa
            );
        }
    }

    /// Long offset fragments: each overlap is in uniform shear (exact), E0 -> a^2 / (t (t/G + 2/k_s))
    /// (a = l / 2); the crack regions add a term linear in l, so the relative excess over the lap
    /// joint halves when l doubles.
    #[test]
    fn long_offset_fragments_give_the_lap_joint() {
        let excess = |l: f64| {
            let s = solve(&cell(l, Cracks::Offset), 4);
            let lap = (0.5 * l).powi(2) / (0.76 * (0.76 / 1.76 + 2.0 / 30.0));
            s.modulus_mpa / lap - 1.0
        };
        let (e1, e2) = (excess(100.0), excess(200.0));
        assert!(e2 > 0.0 && e2 < 0.06, "{e2}");
        assert!((e1 / e2 - 2.0).abs() < 0.2, "{e1} {e2}");
    }

    /// Mesh convergence at the default resolution, and the aligned finding: at PVB's constants
    /// and Table 2 the continuum aligned modulus is far above the membrane estimate.
    #[test]
    fn mesh_converges_and_the_aligned_crack_is_stiffer_than_the_membrane() {
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            let c = cell(15.81, cracks);
            let (a, b) = (
                solve(&c, DEFAULT_NY / 2).modulus_mpa,
                solve(&c, DEFAULT_NY).modulus_mpa,
            );
            assert!(b < a && (a / b - 1.0) < 0.08, "{cracks:?}: {a} -> {b}");
            if cracks == Cracks::Aligned {
                assert!(b > 1.5 * shear_lag(&c), "{b} vs {}", shear_lag(&c));
            }
        }
    }

    #[test]
    fn reference_of_a_plan() {
        let plan = |v: serde_json::Value| crate::input::parse_spec(&v).unwrap();
        let r = mtct_continuum(&plan(serde_json::json!({"test": "mtct", "n50": 45})), 4).unwrap();
        assert!(
            r.offset_mpa > r.aligned_mpa && (r.ratio - r.offset_mpa / r.aligned_mpa).abs() < 1e-12
        );
        assert_eq!((r.pvb_young_mpa, r.interface_ks_n_mm3), (4.73, 30.0));
        let shared = plan(serde_json::json!({"test": "mtct", "adhesion": "shared_nodes"}));
        assert!(mtct_continuum(&shared, 4).is_none());
        assert!(mtct_continuum(&plan(serde_json::json!({"test": "tct"})), 4).is_none());
    }
}
