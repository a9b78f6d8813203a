//! Intervals of fitted parameters from the diagnosis's trials: a profile-likelihood
//! (statistical) part widened by the parameter scatter the specimen's own packing induces.
//!
//! **Statistical part.** With Gaussian errors -2 ln L = chi^2 + const, so the profile-likelihood
//! interval at level 1 - a of one parameter is { theta : chi^2(theta) - chi^2_min <= q } with q
//! the chi-square(1) quantile (3.84 at 95 %; Wilks 1938). Two corrections make q honest here:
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
//! interval too narrow by up to sqrt(rise / threshold)). If it reaches a bound without crossing,
//! that end is the bound (`open_lo` / `open_hi`); "not identifiable" when both ends are open (the
//! data cannot bound it) or the profile never rises above the threshold (a flat response).
//!
//! **Packing part.** The profile treats the model's specimen-to-specimen spread as independent
//! noise per point (in the weights). But a specimen on another packing seed differs from the
//! ensemble mean by one *correlated* deviation - a stiffer or softer packing over the whole curve -
//! and the fit shifts the parameter to absorb the part of it that looks like the candidate's
//! response. On the coarse validation specimens that shift was larger than the profile allowed
//! (`adhesion_loss` 0.3 fitted 0.242 with a profile interval 0.221-0.297). Its distribution is
//! measured with the null's control runs (`null.rs`: the baseline on J packing seeds outside the
//! model ensemble), a parametric bootstrap of the specimen-to-specimen scatter (Efron &
//! Tibshirani 1993, ch. 6, with the simulator as the generating model; the ensemble treatment of
//! packing scatter of GrainLearning's Bayesian calibration of DEM, Cheng et al. 2019):
//! 1. control j's packing deviation p_j = mu_ctl,j - mu_0 (its noiseless run minus the baseline
//!    ensemble mean, on the measured points: the noise is in the profile already) is put on the
//!    fitted prediction, y*_j = mu(theta_hat) + p_j, a pseudo-specimen with the fitted effect and
//!    control j's packing;
//! 2. y*_j is refitted over the candidate's own trials (chi^2 of y*_j against every trial's
//!    ensemble mean on the diagnosis's weights; profiled as above; the minimum located by the
//!    parabola through the lowest trial and its neighbours): the parameter moves by
//!    d_j = theta*_j - theta_hat and chi^2 falls by G_j = chi^2*(theta_hat) - chi^2*(theta*_j),
//!    the improvement control j's packing buys by moving the parameter (no new runs: every trial
//!    is cached). For a response linear in theta, G_j = d_j^2 / sigma^2 with sigma^2 the
//!    profile's 1/curvature: G_j is the packing shift in the profile's own chi^2 units;
//! 3. the packing scale is the mean gain G_p = sum G_j / J - the mean square shift *about zero*,
//!    not about the shifts' mean, because the specimen shares with every control the ensemble
//!    mean's own packing offset, which the mean of the d_j carries; on J degrees of freedom;
//! 4. small-sample correction: if the specimen's shift d and the d_j are independent
//!    N(0, sigma_p^2), d / rms(d_j) is Student t with J degrees of freedom, so the packing part
//!    of the chi^2 rise at 95 % is t_0.975,J^2 G_p (t = 2.31 for J = 8, against 1.96 for a known
//!    sigma_p);
//! 5. the two independent error sources add in variance, so the interval is the profile's at
//!    the rise Delta = Delta_stat + t_J^2 G_p: for a parabola exactly
//!    lo, hi = theta_hat -+ sqrt(h_stat^2 + (t_J rms(d_j))^2), the root-sum-square of the
//!    expanded uncertainties (GUM, JCGM 100:2008, 5.1 and G.4; the coverage factors 1.96 and t_J
//!    kept on their own parts rather than one Welch-Satterthwaite factor for the sum, which lies
//!    between them). Why a rise and not a half-width added to each side: the profile is far from
//!    a parabola where the effect is strong (an `edge_debond` of 2 mm against none: chi^2 4673
//!    at 0 against 20-270 on the controls); a symmetric half-width from the shifts carried the
//!    interval to the neutral value, while the rise keeps the profile's own shape - a packing
//!    deviation can buy at most the chi^2 it has. An end that does not cross within the trials
//!    is the bound and is reported open.
//!
//! With no controls or zero scatter (G_p = 0) the interval is the statistical one. The packing
//! part is somewhat conservative: the spread in the weights already counts the packing once as
//! white noise. Approximations: the packing deviation is taken at the baseline, not at
//! theta_hat (the controls are baseline runs), and the pseudo-specimen's noise is left out.

use serde::{Deserialize, Serialize};

/// Level of the reported intervals.
pub const LEVEL: f64 = 0.95;
/// chi^2(1) quantile at [`LEVEL`].
pub const Q95: f64 = 3.841_458_820_694_124;

/// One parameter's interval: the statistical (profile) part widened by the packing part.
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
    /// The chi^2 rise that bounds the interval: statistical + packing parts.
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_chi2: f64,
    pub open_lo: bool,
    pub open_hi: bool,
    pub identifiable: bool,
    /// The statistical part alone: the profile-likelihood interval's lower end.
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub statistical_lo: f64,
    /// The profile-likelihood interval's upper end.
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub statistical_hi: f64,
    /// The rms shift of the fitted value over the control runs' packings (parameter units; 0
    /// without controls): how far a specimen's packing moves it.
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub packing_sd: f64,
    /// The packing part of the chi^2 rise, t_0.975,J^2 x the controls' mean gain; the interval is
    /// the profile's at `delta_chi2` = the statistical rise + this.
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub packing_delta_chi2: f64,
    /// The statistical part of the chi^2 rise (q n / n_eff max(1, s^2)).
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub statistical_delta_chi2: f64,
    /// J: control runs behind the packing part.
    #[serde(default)]
    pub packing_samples: usize,
}

fn nan() -> f64 {
    f64::NAN
}

impl Interval {
    /// The interval in units `s` times the fitted axis's (an input's factor to its value).
    pub fn scaled(mut self, s: f64) -> Interval {
        for x in [
            &mut self.lo,
            &mut self.hi,
            &mut self.statistical_lo,
            &mut self.statistical_hi,
            &mut self.packing_sd,
        ] {
            *x *= s;
        }
        self
    }
}

/// The chi^2 threshold above the minimum for the interval.
pub fn threshold(n: f64, n_eff: f64, chi2_min: f64, k: usize) -> f64 {
    let s2 = chi2_min / (n - k as f64).max(1.0);
    Q95 * (n / n_eff.max(1.0)) * s2.max(1.0)
}

/// The profile of parameter `j`: (value, lowest chi^2 among trials at that value), sorted by
/// value; non-finite chi^2 left out.
pub fn profile(trials: &[(Vec<f64>, f64)], j: usize) -> Vec<(f64, f64)> {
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
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// Where a sorted profile is lowest and its value there: the vertex of the parabola through its
/// lowest point and the two neighbours, kept between them (exact for a parabola); at an end of
/// the profile, that end. NaN for an empty profile.
pub fn profile_vertex(pts: &[(f64, f64)]) -> (f64, f64) {
    let Some((k, _)) = pts
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
    else {
        return (f64::NAN, f64::NAN);
    };
    if k == 0 || k + 1 == pts.len() {
        return pts[k];
    }
    let ((x0, f0), (x1, f1), (x2, f2)) = (pts[k - 1], pts[k], pts[k + 1]);
    // vertex of the interpolating parabola (Press et al., Numerical Recipes 3rd ed., eq. 10.3.1)
    let num = (x1 - x0).powi(2) * (f1 - f2) - (x1 - x2).powi(2) * (f1 - f0);
    let den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0);
    if den.abs() <= 1e-300 {
        return pts[k];
    }
    let x = (x1 - 0.5 * num / den).clamp(x0, x2);
    // the parabola's value there (Lagrange form), never above the lowest trial
    let l = |xa: f64, xb: f64, xc: f64| (x - xb) * (x - xc) / ((xa - xb) * (xa - xc));
    let f = f0 * l(x0, x1, x2) + f1 * l(x1, x0, x2) + f2 * l(x2, x0, x1);
    (x, f.min(f1))
}

/// Where a sorted profile is lowest ([`profile_vertex`]).
pub fn profile_minimum(pts: &[(f64, f64)]) -> f64 {
    profile_vertex(pts).0
}

/// Statistical interval of parameter `j` from trials (parameter vectors, chi^2), within
/// [lo, hi], at chi^2 rise `delta` (the packing part zero).
pub fn profile_interval(
    trials: &[(Vec<f64>, f64)],
    j: usize,
    bounds: (f64, f64),
    delta: f64,
) -> Option<Interval> {
    calibrated_interval(trials, j, bounds, delta, &[])
}

/// The packing part from the controls' (shift d_j, gain G_j): (t_0.975,J^2 mean(G_j),
/// rms(d_j), J), pairs with a non-finite member left out; zeros without controls.
pub fn packing_part(controls: &[(f64, f64)]) -> (f64, f64, usize) {
    let d: Vec<(f64, f64)> = controls
        .iter()
        .copied()
        .filter(|(s, g)| s.is_finite() && g.is_finite())
        .collect();
    if d.is_empty() {
        return (0.0, 0.0, 0);
    }
    let j = d.len() as f64;
    let gain = d.iter().map(|x| x.1.max(0.0)).sum::<f64>() / j;
    let sd = (d.iter().map(|x| x.0 * x.0).sum::<f64>() / j).sqrt();
    (student_t(j).powi(2) * gain, sd, d.len())
}

/// Two-sided [`LEVEL`] quantile of Student's t with `dof` degrees of freedom: t^2 is F(1, dof).
pub fn student_t(dof: f64) -> f64 {
    let f = super::stats::quantile(LEVEL, |x| 1.0 - super::stats::f_sf(x, 1.0, dof));
    f.sqrt()
}

/// Interval of parameter `j` from trials (parameter vectors, chi^2), within [lo, hi]: the
/// profile at the chi^2 rise `delta` (statistical) plus the packing part of the controls'
/// (shift, gain) pairs `packing` (module header).
pub fn calibrated_interval(
    trials: &[(Vec<f64>, f64)],
    j: usize,
    bounds: (f64, f64),
    delta: f64,
    packing: &[(f64, f64)],
) -> Option<Interval> {
    let pts = profile(trials, j);
    let (kmin, &(_, cmin)) = pts
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    // the ends where the profile crosses chi^2_min + rise, or None (open)
    let ends = |rise: f64| -> (Option<f64>, Option<f64>, bool) {
        let lim = cmin + rise;
        // a inside (chi^2 <= lim), b outside; in sqrt(chi^2 - chi^2_min)
        let root = |c: f64| (c - cmin).max(0.0).sqrt();
        let cross = |a: (f64, f64), b: (f64, f64)| {
            a.0 + (b.0 - a.0) * (rise.sqrt() - root(a.1)) / (root(b.1) - root(a.1)).max(1e-300)
        };
        let lo = (0..kmin)
            .rev()
            .find(|&k| pts[k].1 > lim)
            .map(|k| cross(pts[k + 1], pts[k]));
        let hi = (kmin + 1..pts.len())
            .find(|&k| pts[k].1 > lim)
            .map(|k| cross(pts[k - 1], pts[k]));
        (lo, hi, pts.iter().all(|p| p.1 <= lim))
    };
    let (slo, shi, _) = ends(delta);
    let (dp, sd, samples) = packing_part(packing);
    let (lo, hi, flat) = ends(delta + dp);
    let (open_lo, open_hi) = (lo.is_none(), hi.is_none());
    Some(Interval {
        lo: lo.unwrap_or(bounds.0),
        hi: hi.unwrap_or(bounds.1),
        level: LEVEL,
        delta_chi2: delta + dp,
        open_lo,
        open_hi,
        identifiable: !flat && (!open_lo || !open_hi),
        statistical_lo: slo.unwrap_or(bounds.0),
        statistical_hi: shi.unwrap_or(bounds.1),
        packing_sd: sd,
        packing_delta_chi2: dp,
        statistical_delta_chi2: delta,
        packing_samples: samples,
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

    /// chi^2 = 10 + ((x - 2) / 0.5)^2 on trials 0, 0.5, ..., 4: statistical half-width
    /// 0.5 sqrt(3.84) = 0.980.
    fn parabola() -> Vec<(Vec<f64>, f64)> {
        (0..=8)
            .map(|k| {
                let x = 0.5 * k as f64;
                (vec![x], 10.0 + ((x - 2.0) / 0.5).powi(2))
            })
            .collect()
    }

    /// A control that shifts the parabola's fit by `d`: it gains d^2 / 0.5^2 of chi^2.
    fn pack(d: f64) -> (f64, f64) {
        (d, (d / 0.5).powi(2))
    }

    #[test]
    fn student_t_matches_the_tables() {
        // two-sided 95 %: 2.306 (8 dof), 12.706 (1 dof), 1.962 (1000 dof)
        assert!((student_t(8.0) - 2.306_004).abs() < 1e-5);
        assert!((student_t(1.0) - 12.706_2).abs() < 1e-3);
        assert!((student_t(1000.0) - 1.962_34).abs() < 1e-4);
    }

    #[test]
    fn packing_scatter_widens_a_parabola_in_quadrature() {
        // eight controls shifting the fit by +-0.3: rms 0.3 on 8 dof, h_p = 2.306 x 0.3
        let controls: Vec<(f64, f64)> = (0..8)
            .map(|j| pack(if j % 2 == 0 { 0.3 } else { -0.3 }))
            .collect();
        let iv = calibrated_interval(&parabola(), 0, (0.0, 4.0), Q95, &controls).unwrap();
        let hs = 0.5 * Q95.sqrt();
        let hp = 2.306_004 * 0.3;
        let h = (hs * hs + hp * hp).sqrt();
        assert!(
            (iv.lo - (2.0 - h)).abs() < 1e-5 && (iv.hi - (2.0 + h)).abs() < 1e-5,
            "{iv:?}"
        );
        assert!((iv.statistical_lo - (2.0 - hs)).abs() < 1e-9);
        assert!((iv.statistical_hi - (2.0 + hs)).abs() < 1e-9);
        assert!((iv.packing_sd - 0.3).abs() < 1e-12 && iv.packing_samples == 8);
        // the packing rise: t^2 x mean gain = 2.306^2 x 0.36
        assert!((iv.packing_delta_chi2 - 2.306_004f64.powi(2) * 0.36).abs() < 1e-4);
        assert!((iv.delta_chi2 - iv.statistical_delta_chi2 - iv.packing_delta_chi2).abs() < 1e-12);
        assert!(iv.identifiable && !iv.open_lo && !iv.open_hi);
        // about zero, not about the shifts' mean: a common offset counts (the specimen shares the
        // ensemble mean's own packing offset with every control)
        let offset = calibrated_interval(&parabola(), 0, (0.0, 4.0), Q95, &[pack(0.3); 8]).unwrap();
        assert!((offset.lo - iv.lo).abs() < 1e-12 && (offset.packing_sd - 0.3).abs() < 1e-12);
        // units: an input's factor interval scaled to the value's
        let sc = iv.clone().scaled(2.0);
        assert!((sc.hi - 2.0 * iv.hi).abs() < 1e-12 && (sc.packing_sd - 0.6).abs() < 1e-12);
    }

    #[test]
    fn a_steep_side_keeps_its_shape() {
        // chi^2 = 10 + ((x - 2) / 0.5)^2 above 2, 100 x that below (a strong effect against its
        // neutral value at 0): the packing rise moves each end by its own side's curvature
        let trials: Vec<(Vec<f64>, f64)> = (0..=8)
            .map(|k| {
                let x = 0.5 * k as f64;
                let c = ((x - 2.0) / 0.5).powi(2);
                (vec![x], 10.0 + if x < 2.0 { 100.0 * c } else { c })
            })
            .collect();
        let iv = calibrated_interval(&trials, 0, (0.0, 4.0), Q95, &[pack(0.3); 8]).unwrap();
        let rise = iv.delta_chi2;
        assert!((iv.hi - (2.0 + 0.5 * rise.sqrt())).abs() < 1e-9, "{iv:?}");
        assert!((iv.lo - (2.0 - 0.05 * rise.sqrt())).abs() < 1e-9, "{iv:?}");
        assert!(iv.lo > 1.8 && !iv.open_lo);
    }

    #[test]
    fn zero_scatter_gives_the_profile_interval() {
        let today = profile_interval(&parabola(), 0, (0.0, 4.0), Q95).unwrap();
        let none: [&[(f64, f64)]; 3] = [&[], &[(0.0, 0.0); 8], &[(f64::NAN, 1.0); 2]];
        for controls in none {
            let iv = calibrated_interval(&parabola(), 0, (0.0, 4.0), Q95, controls).unwrap();
            // the same interval; only the count of controls behind the zero differs
            assert_eq!(
                Interval {
                    packing_samples: 0,
                    ..iv
                },
                today
            );
        }
        assert_eq!(today.packing_delta_chi2, 0.0);
        assert_eq!(
            (today.lo, today.hi),
            (today.statistical_lo, today.statistical_hi)
        );
    }

    #[test]
    fn scatter_past_the_trials_opens_that_end_and_a_flat_profile_stays_unidentifiable() {
        // trials 1-3.5: the statistical interval 1.02-2.98 widened to 2 +- 1.51 (h_p = 2.306 x
        // 0.5) does not cross within 3.5 above; below it crosses at 0.49, outside the trials too
        let some: Vec<(Vec<f64>, f64)> = parabola()
            .into_iter()
            .filter(|t| t.0[0] >= 1.0 && t.0[0] <= 3.5)
            .collect();
        let iv = calibrated_interval(&some, 0, (0.0, 3.5), Q95, &[pack(0.5); 8]).unwrap();
        assert!(
            iv.open_hi && iv.hi == 3.5 && iv.open_lo && !iv.identifiable,
            "{iv:?}"
        );
        assert!(!iv.statistical_lo.is_nan() && iv.statistical_hi < 3.0);
        // with the trials down to 0 the lower end is closed: identifiable, open above
        let low: Vec<(Vec<f64>, f64)> = parabola().into_iter().filter(|t| t.0[0] <= 3.5).collect();
        let iv = calibrated_interval(&low, 0, (0.0, 3.5), Q95, &[pack(0.5); 8]).unwrap();
        let h = (0.25 * Q95 + (2.306_004f64 * 0.5).powi(2)).sqrt();
        assert!(
            iv.identifiable && iv.open_hi && (iv.lo - (2.0 - h)).abs() < 1e-5,
            "{iv:?}"
        );
        // a flat profile, with or without scatter
        let flat: Vec<(Vec<f64>, f64)> = (0..10).map(|k| (vec![k as f64], 5.0)).collect();
        let cases: [&[(f64, f64)]; 2] = [&[], &[(0.5, 1.0); 8]];
        for controls in cases {
            let f = calibrated_interval(&flat, 0, (0.0, 9.0), Q95, controls).unwrap();
            assert!(!f.identifiable && f.open_lo && f.open_hi && f.lo == 0.0 && f.hi == 9.0);
        }
    }

    #[test]
    fn profile_minimum_is_the_parabola_vertex() {
        // chi^2 = (x - 1.7)^2 on uneven trials: the vertex, not the lowest trial
        let pts: Vec<(f64, f64)> = [0.0, 1.0, 1.5, 2.5, 4.0]
            .iter()
            .map(|&x: &f64| (x, (x - 1.7).powi(2)))
            .collect();
        assert!((profile_minimum(&pts) - 1.7).abs() < 1e-12);
        assert!(profile_vertex(&pts).1.abs() < 1e-12);
        // lowest at an end: that end (the optimum may lie beyond the window)
        let edge: Vec<(f64, f64)> = [0.0, 1.0, 2.0].iter().map(|&x| (x, x)).collect();
        assert_eq!(profile_minimum(&edge), 0.0);
        assert!(profile_minimum(&[]).is_nan());
    }
}
