//! The Verlet list of unbonded candidate pairs (`docs/physics.md`, Neighbour list): every pair
//! closer than R_i + R_j + skin that may interact unbonded, found on a cell grid, sorted by
//! (i, j), with the shear forces of pairs that stay in the list carried over. The list is rebuilt
//! when a particle strays more than half the skin from the drift fitted at the last rebuild
//! (checked in `integrate.rs`); pairs freed by broken bonds are inserted without a rebuild.

use super::{Material, World, NO_BODY};
use crate::engine::bond;
use crate::engine::contact::linear::Contact;

impl World {
    fn intact_bond_between(&self, i: usize, j: usize) -> bool {
        self.bonds_of(i)
            .iter()
            .any(|&(o, b)| o as usize == j && bond::carries_load(self.bonds.state[b as usize]))
    }

    /// Contact stiffness (kn, ks in N/mm) and friction for a pair, or None if such pairs do not
    /// interact when unbonded.
    pub(super) fn contact_params(&self, i: usize, j: usize) -> Option<(f64, f64, f64)> {
        let p = &self.particles;
        let cm = &self.contact_model;
        if let Some(k) = cm.strip_kn_n_mm {
            return Some((k, 0.0, 0.0));
        }
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let a = 2.0 * ri.min(rj) * self.thickness;
        match (p.material[i], p.material[j]) {
            (Material::Pvb, Material::Pvb) => {
                let kn = cm.pvb_emod_mpa / (ri + rj) * a;
                Some((kn, kn / cm.pvb_kratio, cm.pvb_friction))
            }
            (Material::Glass, Material::Glass) => cm.glass.map(|g| (g.kn, g.ks, g.mu)),
            _ => Some((
                cm.interface_kn_n_mm3 * a,
                cm.interface_ks_n_mm3 * a,
                cm.interface_friction,
            )),
        }
    }

    /// Largest R_i + R_j over the material pairs that may touch unbonded (mm): with glass-glass
    /// contact off (the default) the big glass disks only meet PVB disks, so the grid's cells
    /// (this plus the skin) are smaller than 2 R_max + skin and hold fewer candidate pairs.
    /// Pairs left out this way are exactly those `contact_params` rejects, so the list is the
    /// same.
    fn contact_diameter(&self) -> f64 {
        let p = &self.particles;
        let mut rmax = [0.0f64; 2];
        for (&r, &m) in p.radius.iter().zip(&p.material) {
            let m = &mut rmax[m as usize];
            *m = m.max(r);
        }
        let [glass, pvb] = rmax;
        let cm = &self.contact_model;
        if cm.strip_kn_n_mm.is_some() || cm.glass.is_some() {
            2.0 * glass.max(pvb)
        } else {
            (2.0 * pvb).max(glass + pvb)
        }
    }

    /// The contact pair (i < j) would form if close, or None for pairs that never interact
    /// unbonded: both held, same rigid fragment, still bonded, or a material pair without contact.
    fn unbonded_contact(&self, i: usize, j: usize) -> Option<Contact> {
        let p = &self.particles;
        if !self.mobile(i) && !self.mobile(j) {
            return None;
        }
        if p.body[i] != NO_BODY && p.body[i] == p.body[j] {
            return None;
        }
        if self.intact_bond_between(i, j) {
            return None;
        }
        let (kn, ks, mu) = self.contact_params(i, j)?;
        Some(Contact {
            i: i as u32,
            j: j as u32,
            kn,
            ks,
            mu,
            fs: 0.0,
            arm_i: p.radius[i] / (p.radius[i] + p.radius[j]),
        })
    }

    /// Rebuild the Verlet list of unbonded candidate pairs, keeping shear forces of pairs that
    /// stay in the list.
    pub fn rebuild_neighbours(&mut self) {
        let rmax = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let skin = self.skin;
        let mut grid = std::mem::take(&mut self.grid);
        let p = &self.particles;
        grid.build_with_radii(&p.x, &p.y, &p.radius, self.contact_diameter() + skin);
        std::mem::swap(&mut self.old_contacts, &mut self.contacts);
        let mut fresh = std::mem::take(&mut self.contacts);
        fresh.clear();
        // pairs closer than R_i + R_j + skin (the grid tests the distance on its cell-ordered
        // copies); the order of the filters does not change which pairs are kept
        grid.for_each_close_pair(skin, |i, j| {
            let p = &self.particles;
            // members of one rigid fragment never interact
            if p.body[i] != NO_BODY && p.body[i] == p.body[j] {
                return;
            }
            if let Some(c) = self.unbonded_contact(i, j) {
                fresh.push(c);
            }
        });
        fresh.sort_unstable_by_key(|c| (c.i, c.j));
        carry_shear_forces(&mut fresh, &self.old_contacts);
        self.contacts = fresh;
        self.grid = grid;
        self.reset_reference_positions(2.0 * (2.0 * rmax + skin));
    }

    /// Positions and drift at this rebuild, against which `integrate` measures the stray.
    /// `bin_mm`: drift bins of a few cells, fine enough to follow each fragment's velocity.
    fn reset_reference_positions(&mut self, bin_mm: f64) {
        let p = &self.particles;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(&p.x);
        self.y_ref.clear();
        self.y_ref.extend_from_slice(&p.y);
        self.drift_fit.fit(&p.x, &p.vx, bin_mm, &mut self.drift_vx);
        self.t_ref = self.time;
        self.rebuild = false;
        self.rebuilds += 1;
        debug_assert_eq!(self.x_ref.len(), p.len());
    }

    /// Insert the pairs freed by broken bonds into the (sorted) contact list, with the filters of
    /// `rebuild_neighbours` except the distance one: a listed pair that is apart contributes
    /// nothing, so forces are exactly those a full rebuild would give (same pairs in contact,
    /// same order), and the Verlet list stays valid because its reference positions are kept.
    pub(super) fn add_freed_pairs(&mut self) {
        let mut freed = std::mem::take(&mut self.freed);
        for &(a, b) in &freed {
            let (i, j) = (a.min(b) as usize, a.max(b) as usize);
            let Some(c) = self.unbonded_contact(i, j) else {
                continue;
            };
            if let Err(at) = self
                .contacts
                .binary_search_by_key(&(c.i, c.j), |o| (o.i, o.j))
            {
                self.contacts.insert(at, c);
            }
        }
        freed.clear();
        self.freed = freed;
    }
}

/// Carry the shear forces of pairs present in both lists (both sorted by pair) over to `fresh`.
fn carry_shear_forces(fresh: &mut [Contact], old: &[Contact]) {
    let mut o = 0;
    for c in fresh.iter_mut() {
        while o < old.len() && (old[o].i, old[o].j) < (c.i, c.j) {
            o += 1;
        }
        if o < old.len() && (old[o].i, old[o].j) == (c.i, c.j) {
            c.fs = old[o].fs;
        }
    }
}
