//! Cell-grid pair search for the Verlet neighbour list (Allen & Tildesley, ch. 5): particles are
//! counting-sorted into square cells of side >= the largest interaction range, and each cell is
//! compared with itself and its four "forward" neighbours, so every pair is seen once. Buffers
//! are reused between rebuilds (no allocation once warm).

/// Reusable cell grid.
#[derive(Debug, Default, Clone)]
pub struct Grid {
    cell: f64,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
    /// Fill cursor per cell during `build` (kept to spare the allocation).
    fill: Vec<u32>,
    /// Position and radius of `items[k]` at `disks[k]` (cell order), filled by
    /// `build_with_radii` for `for_each_close_pair`.
    disks: Vec<Disk>,
    /// Particles whose reference position moved since `build` (their cell may be stale): a
    /// query must test them separately. `stale_mark[k]` is true for those listed.
    stale: Vec<u32>,
    stale_mark: Vec<bool>,
    /// Scratch list of `near` (kept to spare the allocation).
    near: Vec<u32>,
    /// Partial updates made since the grid was created (`note_update`; not reset by `build`).
    updates: u64,
}

/// Centre (mm) and radius (mm) of one disk, stored in cell order so the pair test streams.
#[derive(Debug, Default, Clone, Copy)]
struct Disk {
    x: f64,
    y: f64,
    r: f64,
}

impl Grid {
    /// Sort the particles `x, y` into cells of side at least `min_cell` (mm).
    pub fn build(&mut self, x: &[f64], y: &[f64], min_cell: f64) {
        let n = x.len();
        self.stale.clear();
        self.stale_mark.clear();
        self.stale_mark.resize(n, false);
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for k in 0..n {
            xmin = xmin.min(x[k]);
            xmax = xmax.max(x[k]);
            ymin = ymin.min(y[k]);
            ymax = ymax.max(y[k]);
        }
        if n == 0 {
            xmin = 0.0;
            xmax = 0.0;
            ymin = 0.0;
            ymax = 0.0;
        }
        let mut cell = min_cell.max(1e-9);
        // Keep the number of cells bounded (a particle flung far away must not blow up memory).
        let max_cells = (4 * n).max(64) as f64;
        while ((xmax - xmin) / cell + 1.0) * ((ymax - ymin) / cell + 1.0) > max_cells {
            cell *= 1.5;
        }
        self.cell = cell;
        self.x0 = xmin;
        self.y0 = ymin;
        self.nx = ((xmax - xmin) / cell) as usize + 1;
        self.ny = ((ymax - ymin) / cell) as usize + 1;
        let ncell = self.nx * self.ny;
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        self.cell_of.clear();
        for k in 0..n {
            let c = self.cell_index(x[k], y[k]);
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        // fill in particle order so each cell lists particles by increasing index
        self.fill.clear();
        self.fill.extend_from_slice(&self.start);
        for k in 0..n {
            let c = self.cell_of[k] as usize;
            self.items[self.fill[c] as usize] = k as u32;
            self.fill[c] += 1;
        }
    }

    /// `build`, and keep the disks' positions and radii `r` (mm) in cell order for
    /// `for_each_close_pair`.
    pub fn build_with_radii(&mut self, x: &[f64], y: &[f64], r: &[f64], min_cell: f64) {
        self.build(x, y, min_cell);
        self.disks.clear();
        self.disks.extend(self.items.iter().map(|&k| {
            let k = k as usize;
            Disk {
                x: x[k],
                y: y[k],
                r: r[k],
            }
        }));
    }

    /// Call `f(i, j)` once for every pair (i < j) in the same or adjacent cells whose gap is
    /// below `skin`: (x_j - x_i)^2 + (y_j - y_i)^2 < (r_i + r_j + skin)^2, evaluated in exactly
    /// these operations (so the pairs are those of the same test on the particle arrays). Needs
    /// `build_with_radii`. The test runs on the cell-ordered copies, which a cell's neighbours
    /// read as short contiguous runs instead of scattered loads from four particle arrays.
    pub fn for_each_close_pair(&self, skin: f64, mut f: impl FnMut(usize, usize)) {
        debug_assert_eq!(self.disks.len(), self.items.len());
        let (nx, ny) = (self.nx, self.ny);
        let (items, disks) = (&self.items[..], &self.disks[..]);
        // the pair (i, j) with i < j: dx = x_j - x_i is the negation of x_i - x_j (exact), so
        // dx^2 and hence the test do not depend on which of the two is visited first
        let close = |a: &Disk, b: &Disk| {
            let cut = a.r + b.r + skin;
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            dx * dx + dy * dy < cut * cut
        };
        for cy in 0..ny {
            for cx in 0..nx {
                let c = cy * nx + cx;
                let (a0, a1) = (self.start[c] as usize, self.start[c + 1] as usize);
                for k in a0..a1 {
                    for m in k + 1..a1 {
                        if close(&disks[k], &disks[m]) {
                            let (i, j) = (items[k], items[m]);
                            f(i.min(j) as usize, i.max(j) as usize);
                        }
                    }
                }
                // forward stencil: (+1,0), (-1,+1), (0,+1), (+1,+1)
                for (ox, oy) in [(1isize, 0isize), (-1, 1), (0, 1), (1, 1)] {
                    let (px, py) = (cx as isize + ox, cy as isize + oy);
                    if px < 0 || px >= nx as isize || py >= ny as isize {
                        continue;
                    }
                    let d = py as usize * nx + px as usize;
                    let (b0, b1) = (self.start[d] as usize, self.start[d + 1] as usize);
                    for k in a0..a1 {
                        let dk = disks[k];
                        for m in b0..b1 {
                            if close(&dk, &disks[m]) {
                                let (i, j) = (items[k], items[m]);
                                f(i.min(j) as usize, i.max(j) as usize);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Side of the cells, mm (at least the `min_cell` of `build`).
    pub fn cell_mm(&self) -> f64 {
        self.cell
    }

    /// Count one partial update of the list built on this grid.
    pub fn note_update(&mut self) {
        self.updates += 1;
    }

    /// Partial updates counted so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Particles marked stale since `build`.
    pub fn stale(&self) -> &[u32] {
        &self.stale
    }

    /// Mark particle `k` stale (its position is no longer the one it was filed under); returns
    /// false if it already was.
    pub fn mark_stale(&mut self, k: u32) -> bool {
        let m = &mut self.stale_mark[k as usize];
        let fresh = !*m;
        *m = true;
        if fresh {
            self.stale.push(k);
        }
        fresh
    }

    /// The particles within one cell side of (x, y) at their current positions, and possibly
    /// others: those filed in the 3 x 3 block of cells around the cell of (x, y) that are not
    /// stale, then every stale particle. (Positions outside the grid are clamped to its border
    /// cells, which still hold every filed particle within one cell side of (x, y).) The list
    /// lives in the grid until the next call.
    pub fn near(&mut self, x: f64, y: f64) -> &[u32] {
        let c = self.cell_index(x, y);
        let (cx, cy) = (c % self.nx, c / self.nx);
        self.near.clear();
        for py in cy.saturating_sub(1)..(cy + 2).min(self.ny) {
            for px in cx.saturating_sub(1)..(cx + 2).min(self.nx) {
                let d = py * self.nx + px;
                let cell = &self.items[self.start[d] as usize..self.start[d + 1] as usize];
                let fresh = cell.iter().filter(|&&j| !self.stale_mark[j as usize]);
                self.near.extend(fresh);
            }
        }
        self.near.extend_from_slice(&self.stale);
        &self.near
    }

    #[inline]
    fn cell_index(&self, x: f64, y: f64) -> usize {
        let cx = (((x - self.x0) / self.cell) as usize).min(self.nx - 1);
        let cy = (((y - self.y0) / self.cell) as usize).min(self.ny - 1);
        cy * self.nx + cx
    }

    /// Call `f(i, j)` once for every pair (i < j) in the same or adjacent cells.
    pub fn for_each_pair(&self, mut f: impl FnMut(usize, usize)) {
        let (nx, ny) = (self.nx, self.ny);
        for cy in 0..ny {
            for cx in 0..nx {
                let c = cy * nx + cx;
                let a = &self.items[self.start[c] as usize..self.start[c + 1] as usize];
                for (k, &i) in a.iter().enumerate() {
                    for &j in &a[k + 1..] {
                        f(i as usize, j as usize);
                    }
                }
                // forward stencil: (+1,0), (-1,+1), (0,+1), (+1,+1)
                let mut visit = |ox: isize, oy: isize| {
                    let (px, py) = (cx as isize + ox, cy as isize + oy);
                    if px < 0 || py < 0 || px >= nx as isize || py >= ny as isize {
                        return;
                    }
                    let d = py as usize * nx + px as usize;
                    let b = &self.items[self.start[d] as usize..self.start[d + 1] as usize];
                    for &i in a {
                        for &j in b {
                            if i < j {
                                f(i as usize, j as usize)
                            } else {
                                f(j as usize, i as usize)
                            }
                        }
                    }
                };
                visit(1, 0);
                visit(-1, 1);
                visit(0, 1);
                visit(1, 1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::rng::Rng;

    #[test]
    fn finds_every_close_pair_once() {
        let mut rng = Rng::new(3);
        let n = 400;
        let x: Vec<f64> = (0..n).map(|_| rng.range(0.0, 10.0)).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.range(0.0, 5.0)).collect();
        let cut = 0.7;
        let mut g = Grid::default();
        g.build(&x, &y, cut);
        let mut found = Vec::new();
        g.for_each_pair(|i, j| {
            let d = ((x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2)).sqrt();
            if d < cut {
                found.push((i, j));
            }
        });
        found.sort();
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if ((x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2)).sqrt() < cut {
                    brute.push((i, j));
                }
            }
        }
        assert_eq!(found, brute);
    }

    #[test]
    fn close_pairs_are_those_of_the_gap_test() {
        // disks of unequal radii: the pairs within a gap `skin` are exactly the brute-force ones
        let mut rng = Rng::new(5);
        let n = 500;
        let x: Vec<f64> = (0..n).map(|_| rng.range(0.0, 12.0)).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.range(0.0, 4.0)).collect();
        let r: Vec<f64> = (0..n)
            .map(|k| {
                if k % 7 == 0 {
                    0.25
                } else {
                    rng.range(0.1, 0.13)
                }
            })
            .collect();
        let skin = 0.1;
        let rmax = r.iter().cloned().fold(0.0, f64::max);
        let mut g = Grid::default();
        g.build_with_radii(&x, &y, &r, 2.0 * rmax + skin);
        let mut found = Vec::new();
        g.for_each_close_pair(skin, |i, j| found.push((i, j)));
        found.sort();
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let cut = r[i] + r[j] + skin;
                let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
                if dx * dx + dy * dy < cut * cut {
                    brute.push((i, j));
                }
            }
        }
        assert!(brute.len() > n, "too few pairs to test: {}", brute.len());
        assert_eq!(found, brute);
    }
}
