//! The Verlet list of unbonded candidate pairs (`docs/physics.md`, Neighbour list): every pair
//! closer than R_i + R_j + skin that may interact unbonded, found on a cell grid, sorted by
//! (i, j), with the shear forces of pairs that stay in the list carried over. When a particle
//! strays more than half the skin from the drift fitted at the last rebuild (checked in
//! `integrate.rs`), only the strays' pairs are looked up again (`update_neighbours`, proof
//! there), and the whole list is rebuilt once too many have moved; pairs freed by broken bonds
//! are inserted without a rebuild.

use super::{Material, World, NO_BODY};
use crate::engine::bond;
use crate::engine::contact::linear::Contact;

/// Particles whose reference may move between two full rebuilds (`update_neighbours`): each
/// stray's look-up tests all of them, and a full rebuild costs about as much as a few hundred
/// look-ups.
const MAX_STALE: usize = 64;

/// Particles tested together, branch-free, by the stray scan of `refresh_strays`.
const STRAY_BLOCK: usize = 16;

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

    /// Bring the list up to date after particles strayed more than half the skin (called by
    /// `step` when no effect asked for a full rebuild): the strays' reference positions are
    /// moved to where they are now (less their drift since the last rebuild) and their pairs
    /// are looked up again, instead of rebuilding the whole list. Falls back to
    /// `rebuild_neighbours` when a stray would leave its drift bin or too many have moved.
    ///
    /// Why the list stays exact (`contact/drift.rs` for the drift): the proof there needs only
    /// that every pair left out of the list is at least R_i + R_j + skin apart in the
    /// reference positions X, that every residual d_k = x_k - X_k - g_k tau stays below skin / 2,
    /// and that g is non-decreasing in X_x. A stray's new reference X_k = x_k - g_k tau gives
    /// d_k = 0; it keeps g_k only inside its bin (so g stays non-decreasing); and every pair
    /// (k, j) closer than R_k + R_j + skin in the new references is added. Pairs that are
    /// listed but apart contribute nothing (as in `add_freed_pairs`), so the forces, and the
    /// order in which they are summed, are those of a full rebuild: trajectories are the same
    /// bits.
    pub(super) fn update_neighbours(&mut self) {
        if self.refresh_strays() {
            self.rebuild = false;
            self.grid.note_update();
            if !self.freed.is_empty() {
                self.add_freed_pairs();
            }
        } else {
            self.freed.clear();
            self.rebuild_neighbours();
        }
    }

    /// Partial updates of the list (strays looked up again instead of a full rebuild, which
    /// `rebuilds` counts) so far.
    pub fn stray_updates(&self) -> u64 {
        self.grid.updates()
    }

    /// Move the strays' references and list their new pairs; false if a full rebuild is due.
    fn refresh_strays(&mut self) -> bool {
        // tau as `integrate` computed it for this step's test: (t_before + dt) - t_ref
        let tau = self.time - self.t_ref;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let skin = self.skin;
        let mut grid = std::mem::take(&mut self.grid);
        let mut ok = true;
        let n = self.particles.len();
        // strays are few: each block of STRAY_BLOCK particles is first tested branch-free, and
        // only a block with a stray is walked one by one, in particle order with the same test
        // (a block's test reads references that only its own strays change: the same strays)
        'scan: for b0 in (0..n).step_by(STRAY_BLOCK) {
            let block = b0..(b0 + STRAY_BLOCK).min(n);
            if !self.any_stray(block.clone(), tau) {
                continue;
            }
            for k in block {
                let p = &self.particles;
                let (ux, uy) = (
                    p.x[k] - self.x_ref[k] - self.drift_vx[k] * tau,
                    p.y[k] - self.y_ref[k],
                );
                if ux * ux + uy * uy <= half_skin2 {
                    continue;
                }
                let (xk, yk) = (p.x[k] - self.drift_vx[k] * tau, p.y[k]);
                if self.drift_fit.bin(xk) != self.drift_fit.bin(self.x_ref[k])
                    || (grid.mark_stale(k as u32) && grid.stale().len() > MAX_STALE)
                {
                    ok = false;
                    break 'scan;
                }
                self.x_ref[k] = xk;
                self.y_ref[k] = yk;
                // the cell side is at least R_k + R_j + skin for every pair that may touch
                debug_assert!(grid.cell_mm() >= self.contact_diameter() + skin);
                for &j in grid.near(xk, yk) {
                    let j = j as usize;
                    if j != k {
                        self.list_if_close(k.min(j), k.max(j));
                    }
                }
            }
        }
        self.grid = grid;
        ok
    }

    /// Does any particle of `r` stray more than half the skin from its drift (the test of
    /// `refresh_strays`, in the same operations, without branches so that it vectorises)?
    #[inline]
    fn any_stray(&self, r: std::ops::Range<usize>, tau: f64) -> bool {
        let p = &self.particles;
        let half_skin2 = 0.25 * self.skin * self.skin;
        let (x, y) = (&p.x[r.clone()], &p.y[r.clone()]);
        let (xr, yr, d) = (
            &self.x_ref[r.clone()],
            &self.y_ref[r.clone()],
            &self.drift_vx[r],
        );
        let mut any = false;
        for m in 0..x.len() {
            let (ux, uy) = (x[m] - xr[m] - d[m] * tau, y[m] - yr[m]);
            any |= ux * ux + uy * uy > half_skin2;
        }
        any
    }

    /// Insert the pair (i < j) into the sorted list if its reference positions are closer than
    /// R_i + R_j + skin and it may touch unbonded (the test of `rebuild_neighbours`).
    fn list_if_close(&mut self, i: usize, j: usize) {
        let p = &self.particles;
        if p.body[i] != NO_BODY && p.body[i] == p.body[j] {
            return;
        }
        let cut = p.radius[i] + p.radius[j] + self.skin;
        let (dx, dy) = (self.x_ref[j] - self.x_ref[i], self.y_ref[j] - self.y_ref[i]);
        if dx * dx + dy * dy >= cut * cut {
            return;
        }
        let Some(c) = self.unbonded_contact(i, j) else {
            return;
        };
        if let Err(at) = self
            .contacts
            .binary_search_by_key(&(c.i, c.j), |o| (o.i, o.j))
        {
            self.contacts.insert(at, c);
        }
    }

    /// Positions and drift at this rebuild, against which `integrate` measures the stray.
    /// `bin_mm`: drift bins of a few cells, fine enough to follow each fragment's velocity.
    fn reset_reference_positions(&mut self, bin_mm: f64) {
        let p = &self.particles;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(&p.x);
        self.y_ref.clear();
        self.y_ref.extend_from_slice(&p.y);
        self.drift_vx.resize(p.len(), 0.0);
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
