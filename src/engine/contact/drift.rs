//! Drift-corrected Verlet-list check. The grips pull the whole specimen along x, so every
//! particle's absolute displacement soon exceeds half the skin although neighbours move almost
//! together; the usual test "rebuild when any particle moved more than skin / 2" then rebuilds
//! every few dozen steps. Here the displacement since the last rebuild is measured from a drift
//!
//!   a_k(tau) = g(X_k) tau e_x,    g non-decreasing in X_x (a monotone fit of v_x against x),
//!
//! with X the positions at the rebuild and tau the time since. The map X -> X + a(X) stretches
//! x-separations and never shortens a distance: for X_jx >= X_ix, g(X_j) >= g(X_i), so the
//! x-separation only grows. Hence for a pair left out of the list (|X_j - X_i| >= R_i + R_j +
//! skin), |x_j - x_i| >= |X_j - X_i| - |d_j - d_i| > R_i + R_j while every residual
//! d_k = x_k - X_k - a_k stays below skin / 2: the list stays exact with the same test on d.
//!
//! g is the isotonic (pool-adjacent-violators) fit of the bin-mean v_x over x bins, weighted by
//! the particle count; any non-decreasing g is valid, the fit only makes rebuilds rare.

/// Scratch space of the fit (reused between rebuilds: no allocation once warm).
#[derive(Debug, Default, Clone)]
pub struct DriftFit {
    /// (sum of vx, count) per bin, then the fitted value per bin.
    bins: Vec<(f64, f64)>,
    /// Pooled blocks: (sum, weight, last bin).
    blocks: Vec<(f64, f64, usize)>,
    /// The bin map of the last fit: bin = min((x - lo) scale, nb - 1).
    lo: f64,
    scale: f64,
    nb: usize,
}

impl DriftFit {
    /// Fill `drift[k]` (mm/s, as long as `x`) with a non-decreasing function of `x[k]` fitted to
    /// `vx`, using bins of width about `bin_mm`.
    pub fn fit(&mut self, x: &[f64], vx: &[f64], bin_mm: f64, drift: &mut [f64]) {
        let DriftFit {
            bins,
            blocks,
            lo: lo_fit,
            scale: scale_fit,
            nb: nb_fit,
        } = self;
        let n = x.len();
        debug_assert_eq!(drift.len(), n, "drift array of the wrong length");
        *nb_fit = 0;
        if n == 0 {
            return;
        }
        let (lo, hi) = x
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let nb = (((hi - lo) / bin_mm.max(1e-9)).ceil() as usize).clamp(1, 4096);
        let scale = nb as f64 / (hi - lo).max(1e-12);
        (*lo_fit, *scale_fit, *nb_fit) = (lo, scale, nb);
        let bin = |v: f64| (((v - lo) * scale) as usize).min(nb - 1);
        // (sum of vx, count) per bin
        bins.clear();
        bins.resize(nb, (0.0, 0.0));
        for k in 0..n {
            let b = bin(x[k]);
            bins[b].0 += vx[k];
            bins[b].1 += 1.0;
        }
        // pool adjacent violators over the non-empty bins: blocks of (sum, weight, last bin)
        blocks.clear();
        for (b, &(s, w)) in bins.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            let (mut s, mut w) = (s, w);
            while let Some(&(ps, pw, _)) = blocks.last() {
                if ps / pw <= s / w {
                    break;
                }
                s += ps;
                w += pw;
                blocks.pop();
            }
            blocks.push((s, w, b));
        }
        // bin values: each block's mean up to its last bin (empty bins take the block to their right,
        // or the last block), which keeps the sequence non-decreasing
        let mut start = 0;
        for &(s, w, last) in blocks.iter() {
            for v in &mut bins[start..=last] {
                v.0 = s / w;
            }
            start = last + 1;
        }
        let tail = blocks.last().map_or(0.0, |b| b.0 / b.1);
        for v in &mut bins[start..] {
            v.0 = tail;
        }
        for k in 0..n {
            drift[k] = bins[bin(x[k])].0;
        }
    }
}

impl DriftFit {
    /// The bin of position `x` (mm) in the last fit (None before any fit): a particle whose
    /// reference moves keeps its drift value only while it stays in its bin, which keeps the
    /// drift a non-decreasing function of the reference positions.
    pub fn bin(&self, x: f64) -> Option<usize> {
        (self.nb > 0).then(|| (((x - self.lo) * self.scale) as usize).min(self.nb - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::rng::Rng;

    #[test]
    fn fit_is_monotone_and_exact_for_monotone_data() {
        let mut rng = Rng::new(9);
        let n = 2000;
        let x: Vec<f64> = (0..n).map(|_| rng.range(0.0, 100.0)).collect();
        // noisy and non-monotone: two fragments moving backwards against the trend
        let vx: Vec<f64> = x
            .iter()
            .map(|&x| {
                2.0 * x
                    + if (40.0..45.0).contains(&x) {
                        -50.0
                    } else {
                        0.0
                    }
            })
            .map(|v| v + rng.range(-5.0, 5.0))
            .collect();
        let (mut f, mut d) = (DriftFit::default(), vec![0.0; n]);
        f.fit(&x, &vx, 1.0, &mut d);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        assert!(order.windows(2).all(|w| d[w[0]] <= d[w[1]]), "not monotone");
        // the fit follows the trend away from the violation
        let k = order[n / 4];
        assert!(
            (d[k] - 2.0 * x[k]).abs() < 5.0,
            "{} vs {}",
            d[k],
            2.0 * x[k]
        );
        // piecewise-constant monotone data is reproduced exactly (bin means of equal values)
        let step: Vec<f64> = x
            .iter()
            .map(|&x| if x < 50.0 { 0.0 } else { 200.0 })
            .collect();
        f.fit(&x, &step, 1.0, &mut d);
        assert!((0..n).all(|k| d[k] == step[k] || (x[k] - 50.0).abs() < 1.0));
    }
}
