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
}

impl Grid {
    /// Sort the particles `x, y` into cells of side at least `min_cell` (mm).
    pub fn build(&mut self, x: &[f64], y: &[f64], min_cell: f64) {
        let n = x.len();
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
}
