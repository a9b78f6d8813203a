//! The start of the loading in steady motion (`docs/physics.md`, Loading): each glass fragment
//! moves as a whole at the affine velocity of its centre, `speed * x_centre / length`; free PVB
//! takes the mean fragment velocity of both sheets at its abscissa. This is also the reference
//! field v_ref of local damping.

use super::{Kinematics, Material, World, NO_SHEET};

impl World {
    /// Start the loading in steady motion instead of from rest (as the strip benchmark and usual
    /// quasi-static DEM practice). Each glass fragment moves as a whole at the affine velocity of
    /// its centre, `speed * x_centre / length` (clamped fragment 0, pulled fragment `speed`);
    /// free PVB particles take the mean velocity of the fragments of both sheets at their
    /// abscissa, or `speed * x / length` without glass. This removes the start-up stress wave
    /// whose amplitude grows with speed and mass scaling.
    pub fn affine_start(&mut self, speed: f64) {
        let len = self.length.max(1e-12);
        let cracks = &self.cracks;
        let frag_v = |sheet: u8, x: f64| fragment_velocity(cracks, sheet, x, speed, len);
        for b in self.bodies.iter_mut() {
            b.vx = match b.kind {
                Kinematics::Dynamic => speed * b.x / len,
                Kinematics::Pulled => speed,
                _ => 0.0,
            };
            b.vx_ref = b.vx;
        }
        let p = &self.particles;
        let mut vx = p.vx.clone();
        for (k, v) in vx.iter_mut().enumerate() {
            if p.kind[k] != Kinematics::Dynamic {
                continue;
            }
            let x = p.x[k];
            *v = if p.material[k] == Material::Glass && p.sheet[k] != NO_SHEET {
                frag_v(p.sheet[k], x).unwrap_or(speed * x / len)
            } else {
                match (frag_v(0, x), frag_v(1, x)) {
                    (Some(a), Some(b)) => 0.5 * (a + b),
                    _ => speed * x / len,
                }
            };
        }
        // copied in place: the column keeps its placement (`column.rs`)
        self.particles.vx.copy_from_slice(&vx);
        // members follow their bodies
        for b in &self.bodies {
            for &m in &b.members {
                self.particles.vx[m as usize] = b.vx;
            }
        }
        self.damp_ref_vx.clear();
        self.damp_ref_vx.extend_from_slice(&self.particles.vx);
        // the drift of the Verlet check may only change at a rebuild
        self.rebuild_neighbours();
    }
}

/// Affine velocity (mm/s) of the fragment of `sheet` at abscissa `x`: 0 for the clamped first
/// fragment, `speed` for the pulled last one, `speed * x_centre / len` between; None without
/// cracks in that sheet.
fn fragment_velocity(cracks: &[(u8, f64)], sheet: u8, x: f64, speed: f64, len: f64) -> Option<f64> {
    let mut cuts: Vec<f64> = cracks
        .iter()
        .filter(|c| c.0 == sheet)
        .map(|c| c.1)
        .collect();
    if cuts.is_empty() {
        return None;
    }
    cuts.sort_by(f64::total_cmp);
    let k = cuts.iter().filter(|&&c| c <= x).count();
    let a = if k == 0 { 0.0 } else { cuts[k - 1] };
    let b = if k == cuts.len() { len } else { cuts[k] };
    Some(if k == 0 {
        0.0
    } else if k == cuts.len() {
        speed
    } else {
        speed * 0.5 * (a + b) / len
    })
}
