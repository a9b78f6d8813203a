//! Profile-likelihood intervals of fitted parameters from the diagnosis's trials.
//!
//! With Gaussian errors -2 ln L = chi^2 + const, so the profile-likelihood interval at level
//! 1 - a of one parameter is { theta : chi^2(theta) - chi^2_min <= q } with q the chi-square(1)
//! quantile (3.84 at 95 %; Wilks 1938). Two corrections make q honest here:
//! - correlated residuals: chi^2 over n correlated points carries the information of n_eff
//!   independent ones, so a chi^2 difference is worth n_eff / n of its face value and the
//!   threshold becomes q n / n_eff;
//! - a fit that leaves more than the noise (reduced chi^2 s^2 = chi^2_min / (n - k) > 1): the
//!   errors are scaled by s (the Birge ratio, as in weighted least squares with unknown scale),
//!   so the threshold is multiplied by max(1, s^2).
//!
//! The profile is the lowest chi^2 among trials at each parameter value (for several fitted
//! parameters, the minimum over the others); the interval ends where it crosses
//! chi^2_min + threshold, interpolated between the neighbouring trials linearly in
//! sqrt(chi^2 - chi^2_min), which is linear in the parameter near a quadratic minimum (linear
//! interpolation of chi^2 itself between trials far apart cuts the parabola's chord and gives an
//! interval too narrow by up to sqrt(rise / threshold)). If it reaches a bound without crossing, that end is
//! the bound (`open_lo` / `open_hi`); "not identifiable" when both ends are open (the data cannot
//! bound it) or the profile never rises above the threshold (a flat response).

use serde::{Deserialize, Serialize};

/// Level of the reported intervals.
pub const LEVEL: f64 = 0.95;
/// chi^2(1) quantile at [`LEVEL`].
pub const Q95: f64 = 3.841_458_820_694_124;

/// One parameter's interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Interval {
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub lo: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub hi: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub level: f64,
    /// The chi^2 rise that bounds the interval (q n / n_eff max(1, s^2)).
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_chi2: f64,
    pub open_lo: bool,
    pub open_hi: bool,
    pub identifiable: bool,
}

/// The chi^2 threshold above the minimum for the interval.
pub fn threshold(n: f64, n_eff: f64, chi2_min: f64, k: usize) -> f64 {
    let s2 = chi2_min / (n - k as f64).max(1.0);
    Q95 * (n / n_eff.max(1.0)) * s2.max(1.0)
}

/// Interval of parameter `j` from trials (parameter vectors, chi^2), within [lo, hi].
pub fn profile_interval(
    trials: &[(Vec<f64>, f64)],
    j: usize,
    bounds: (f64, f64),
    delta: f64,
) -> Option<Interval> {
    // profile: min chi^2 per distinct value of parameter j
    let mut pts: Vec<(f64, f64)> = vec![];
    for (v, c) in trials.iter().filter(|t| t.1.is_finite()) {
        let x = v[j];
        match pts
            .iter_mut()
            .find(|p| (p.0 - x).abs() <= 1e-12 * x.abs().max(1.0))
        {
            Some(p) => p.1 = p.1.min(*c),
            None => pts.push((x, *c)),
        }
    }
    if pts.is_empty() {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (kmin, &(xbest, cmin)) = pts
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let lim = cmin + delta;
    // a inside (chi^2 <= lim), b outside; in sqrt(chi^2 - chi^2_min)
    let root = |c: f64| (c - cmin).max(0.0).sqrt();
    let cross = |a: (f64, f64), b: (f64, f64)| {
        a.0 + (b.0 - a.0) * (delta.sqrt() - root(a.1)) / (root(b.1) - root(a.1)).max(1e-300)
    };
    let mut lo = None;
    for k in (0..kmin).rev() {
        if pts[k].1 > lim {
            lo = Some(cross(pts[k + 1], pts[k]));
            break;
        }
    }
    let mut hi = None;
    for k in kmin + 1..pts.len() {
        if pts[k].1 > lim {
            hi = Some(cross(pts[k - 1], pts[k]));
            break;
        }
    }
    let (open_lo, open_hi) = (lo.is_none(), hi.is_none());
    let flat = pts.iter().all(|p| p.1 <= lim);
    let _ = xbest;
    Some(Interval {
        lo: lo.unwrap_or(bounds.0),
        hi: hi.unwrap_or(bounds.1),
        level: LEVEL,
        delta_chi2: delta,
        open_lo,
        open_hi,
        identifiable: !flat && (!open_lo || !open_hi),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_gives_the_textbook_interval() {
        // chi^2 = 10 + ((x - 2) / 0.5)^2: the 95 % interval is 2 +- 0.5 sqrt(3.84)
        let trials: Vec<(Vec<f64>, f64)> = (0..=400)
            .map(|k| {
                let x = k as f64 * 0.01;
                (vec![x], 10.0 + ((x - 2.0) / 0.5).powi(2))
            })
            .collect();
        let iv = profile_interval(&trials, 0, (0.0, 4.0), Q95).unwrap();
        let h = 0.5 * Q95.sqrt();
        assert!((iv.lo - (2.0 - h)).abs() < 1e-3 && (iv.hi - (2.0 + h)).abs() < 1e-3);
        // three trials far apart on the same parabola: the interval is still exact (a linear
        // interpolation of chi^2 from 2 to 4 would end at 2 + 2 x 3.84 / 16 = 2.48)
        let sparse: Vec<(Vec<f64>, f64)> = [0.0f64, 2.0, 4.0]
            .iter()
            .map(|&x| (vec![x], 10.0 + ((x - 2.0) / 0.5).powi(2)))
            .collect();
        let iv = profile_interval(&sparse, 0, (0.0, 4.0), Q95).unwrap();
        assert!(
            (iv.lo - (2.0 - h)).abs() < 1e-9 && (iv.hi - (2.0 + h)).abs() < 1e-9,
            "{iv:?}"
        );
        assert!(iv.identifiable && !iv.open_lo && !iv.open_hi);
        // a flat response is not identifiable
        let flat: Vec<(Vec<f64>, f64)> = (0..10).map(|k| (vec![k as f64], 5.0)).collect();
        let f = profile_interval(&flat, 0, (0.0, 9.0), Q95).unwrap();
        assert!(!f.identifiable && f.open_lo && f.open_hi);
        // correlated residuals widen the threshold by n / n_eff
        assert!((threshold(100.0, 10.0, 90.0, 1) - 10.0 * Q95).abs() < 1e-9);
    }
}
