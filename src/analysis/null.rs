//! The null distribution of a candidate's improvement, calibrated from the model itself: how much
//! does a candidate improve the fit of a specimen that has *no* missing effect - the baseline
//! physics on another packing seed, with the measurement's noise?
//!
//! Why: a real specimen is never the model's packing. A specimen on another seed differs from the
//! ensemble mean mostly by a stiffer or softer packing, and stiffness-like candidates
//! (`temperature`, `pvb.emod_mpa`, `interlayer_mm`) absorb that difference; with chi^2 on the
//! combined uncertainty alone, 2 of 2 coarse control studies alarmed. The textbook nested-model
//! tests assume the only difference between data and model is white noise; here the packing
//! scatter is a second, structured difference, and how much of it each candidate can absorb
//! depends on the candidate. So we measure it (a parametric bootstrap, Efron & Tibshirani 1993,
//! ch. 6, with the simulator as the generating model):
//!
//! 1. `J` control pseudo-measurements: the baseline model run on `J` packing seeds outside the
//!    model ensemble, on the measured points, plus Gaussian noise of the measurement's
//!    uncertainty (seeded, so a diagnosis is reproducible);
//! 2. each pseudo-measurement's residual r_j against the baseline ensemble mean mu_0 is fitted
//!    along the candidate's response directions g_t = mu_t - mu_0, one per full-ensemble trial t
//!    of its search (already in the cache: no new runs). The best improvement a fit of the
//!    amplitude a >= 0 along g_t finds is (max(0, g_t^T W r_j))^2 / (g_t^T W g_t), W the inverse
//!    combined variance; Delta_j is the largest over the trials, and at least the improvement of
//!    the best trial itself (chi^2_0,j - min_t chi^2_t,j). Why directions and not the trials'
//!    chi^2 alone: the trials sit where the *data* were best fitted, and a control's optimum is
//!    elsewhere (near the value that is the baseline); a direction carries the candidate's
//!    response shape to any amplitude. Because g_t and mu_0 are means over the same seeds, the
//!    packing largely cancels in g_t. The one-sided amplitude keeps the window's side (an
//!    `edge_debond` cannot be negative); taking the best of all trials' directions is
//!    conservative (a little more freedom than a fit of one parameter has);
//! 3. under the null the improvement of a k-parameter fit is, to first order, a scaled
//!    chi-square: Delta ~ lambda chi^2_k, lambda the share of the scatter the candidate can
//!    project onto its own response (1 for white noise alone, more when it mimics the packing).
//!    lambda = mean(Delta_j) / k, estimated on k J degrees of freedom;
//! 4. the observed improvement is tested with T = Delta_obs / (k lambda) against F(k, k J) (a
//!    ratio of two scaled chi-squares with the same scale), p_null = P(F > T).
//!
//! Each candidate gets its own lambda (a stiffness-like candidate has a larger one), and the
//! Bonferroni correction over the candidates tried stays in the decision (`diagnose.rs`).
//! Costs: `J` baseline runs per measurement; nothing per candidate.
//!
//! The same control runs also give the packing part of every fitted parameter's interval
//! (`intervals.rs`): each control's noiseless packing deviation mu_ctl,j - mu_0 is put on the
//! fitted prediction and refitted over the candidate's cached trials ([`packing_shift`]); the
//! shifts are draws of the parameter error a specimen's own packing causes. That does not touch
//! the decision statistic above.

/// Control pseudo-measurements per diagnosis unless the request says otherwise.
pub const DEFAULT_NULL_SEEDS: usize = 8;
/// Largest number of control pseudo-measurements a request may ask for.
pub const MAX_NULL_SEEDS: usize = 32;
/// The control seeds are `first_seed + NULL_SEED_OFFSET + j`: disjoint from the model ensemble
/// (at most `ensemble::MAX_SEEDS` seeds from `first_seed`).
pub const NULL_SEED_OFFSET: u64 = 100_000;

/// splitmix64 + Box-Muller: seeded standard normal numbers (the noise of a pseudo-measurement).
pub struct Normal(u64);

impl Normal {
    pub fn new(seed: u64) -> Normal {
        Normal(seed)
    }
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// One standard normal number.
    pub fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// A pseudo-measurement's values: the member's values plus noise of sd `sd` per point.
pub fn with_noise(member: &[f64], sd: &[f64], rng: &mut Normal) -> Vec<f64> {
    member
        .iter()
        .zip(sd)
        .map(|(v, s)| v + s * rng.sample())
        .collect()
}

/// chi^2 of values `y` against a model `mean` with the combined uncertainty
/// sqrt(sd_meas^2 + sd_model^2) per point (the same sum as the comparison's).
pub fn chi2(y: &[f64], mean: &[f64], sd_meas: &[f64], sd_model: &[f64]) -> f64 {
    y.iter()
        .zip(mean)
        .zip(sd_meas.iter().zip(sd_model))
        .map(|((a, b), (u, w))| (a - b).powi(2) / (u * u + w * w).max(1e-300))
        .sum()
}

/// The best improvement of chi^2 a fit of amplitude a >= 0 along direction `g` finds for the
/// residual `r` with weights `w` (inverse variances): (max(0, g^T W r))^2 / (g^T W g); 0 for a
/// direction without weight.
pub fn projected_gain(r: &[f64], g: &[f64], w: &[f64]) -> f64 {
    let (mut gr, mut gg) = (0.0, 0.0);
    for ((r, g), w) in r.iter().zip(g).zip(w) {
        gr += g * w * r;
        gg += g * w * g;
    }
    if gg > 0.0 && gr > 0.0 {
        gr * gr / gg
    } else {
        0.0
    }
}

/// The null scale of a candidate with `k` parameters from its control improvements:
/// lambda = mean(max(Delta_j, 0)) / k (a fit cannot do worse than its baseline value, which is
/// among its trials; a negative Delta is a grid that missed the baseline).
pub fn scale(deltas: &[f64], k: usize) -> f64 {
    let d: Vec<f64> = deltas.iter().copied().filter(|x| x.is_finite()).collect();
    if d.is_empty() {
        return f64::NAN;
    }
    d.iter().map(|x| x.max(0.0)).sum::<f64>() / (d.len() * k.max(1)) as f64
}

/// p of an observed improvement `delta` of a `k`-parameter candidate against its null scale
/// `lambda` estimated from `samples` control pseudo-measurements: P(F(k, k samples) > T),
/// T = delta / (k lambda).
pub fn p_value(delta: f64, k: usize, lambda: f64, samples: usize) -> f64 {
    if !(delta.is_finite() && lambda.is_finite()) || samples == 0 {
        return f64::NAN;
    }
    if delta <= 0.0 {
        return 1.0;
    }
    let k = k.max(1) as f64;
    let t = delta / (k * lambda.max(1e-12));
    super::stats::f_sf(t, k, k * samples as f64)
}

/// What a control's packing does to the fit (`intervals.rs`, packing part): the pseudo-specimen
/// y* = mu_best + p (the fitted prediction, trial `best`, plus the control's packing deviation
/// `p`) is scored against every trial's prediction `means[t]` with the weights `w` (inverse
/// combined variances; all vectors flattened over the measurements) and profiled over
/// parameter `j` of the trials' `params`. Returns (shift, gain): the profile's minimum
/// (`intervals::profile_vertex`) less the fitted value, and chi^2*(theta_hat) less the
/// minimum's chi^2 - each less the same refit without the deviation, so the interpolation
/// between trials cancels ((0, 0) when `p` is 0).
pub fn packing_shift(
    params: &[Vec<f64>],
    means: &[Vec<f64>],
    best: usize,
    p: &[f64],
    w: &[f64],
    j: usize,
) -> (f64, f64) {
    let refit = |p: &dyn Fn(usize) -> f64| -> (f64, f64) {
        let mb = &means[best];
        let scored: Vec<(Vec<f64>, f64)> = params
            .iter()
            .zip(means)
            .map(|(v, m)| {
                let c = (0..mb.len())
                    .map(|i| w[i] * (mb[i] + p(i) - m[i]).powi(2))
                    .sum::<f64>();
                (v.clone(), c)
            })
            .collect();
        let (x, f) = super::intervals::profile_vertex(&super::intervals::profile(&scored, j));
        (x, scored[best].1 - f)
    };
    let (x, g) = refit(&|i| p[i]);
    let (x0, g0) = refit(&|_| 0.0);
    (x - x0, (g - g0).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_asked_spread_and_is_seeded() {
        let n = 20_000;
        let mut rng = Normal::new(7);
        let y = with_noise(&vec![1.0; n], &vec![0.5; n], &mut rng);
        let m = y.iter().sum::<f64>() / n as f64;
        let sd = crate::analysis::stats::sample_sd(&y);
        // standard errors: 0.5 / sqrt(n) = 0.0035 for the mean, 0.0025 for the sd
        assert!(
            (m - 1.0).abs() < 0.015 && (sd - 0.5).abs() < 0.01,
            "{m} {sd}"
        );
        let again = with_noise(&vec![1.0; n], &vec![0.5; n], &mut Normal::new(7));
        assert_eq!(y, again);
    }

    #[test]
    fn chi2_is_the_weighted_sum_of_squares() {
        // (1/sqrt(3^2+4^2))^2 + (2/1)^2 = 1/25 + 4
        let c = chi2(&[1.0, 2.0], &[0.0, 0.0], &[3.0, 1.0], &[4.0, 0.0]);
        assert!((c - 4.04).abs() < 1e-12);
    }

    #[test]
    fn projected_gain_is_the_one_sided_least_squares_gain() {
        // r = 2 g exactly: the fit removes all of chi^2 = 4 g^T W g = 4 (1 + 4 / 2) = 12
        let (g, w) = ([1.0, 2.0], [1.0, 0.5]);
        assert!((projected_gain(&[2.0, 4.0], &g, &w) - 12.0).abs() < 1e-12);
        // orthogonal residual: nothing; the opposite direction: nothing (a >= 0)
        assert_eq!(projected_gain(&[1.0, -1.0], &g, &w), 0.0);
        assert_eq!(projected_gain(&[-2.0, -4.0], &g, &w), 0.0);
        assert_eq!(projected_gain(&[1.0, 1.0], &[0.0, 0.0], &w), 0.0);
    }

    /// A linear response mu(theta) = theta g on trials theta = 0, 0.5, ..., 2.
    fn linear() -> (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>) {
        let g = vec![1.0, 2.0, -1.0, 0.5];
        let params: Vec<Vec<f64>> = (0..=4).map(|k| vec![0.5 * k as f64]).collect();
        let means = params
            .iter()
            .map(|v| g.iter().map(|x| v[0] * x).collect())
            .collect();
        (params, means, g)
    }

    #[test]
    fn packing_shift_is_the_least_squares_projection() {
        let (params, means, g) = linear();
        let w = [1.0, 0.5, 2.0, 1.0];
        // a deviation 0.2 g plus a part orthogonal to g in the W metric: the fit moves by 0.2
        // (chi^2 is a parabola in theta, so the vertex between trials is exact)
        let orth = [1.0, 0.0, 0.5, 0.0]; // g^T W orth = 1 - 1 = 0
        let p: Vec<f64> = g.iter().zip(&orth).map(|(g, o)| 0.2 * g + o).collect();
        // and gains (0.2)^2 g^T W g = 0.04 x 5.25 of chi^2
        let (d, gain) = packing_shift(&params, &means, 2, &p, &w, 0);
        assert!(
            (d - 0.2).abs() < 1e-12 && (gain - 0.04 * 5.25).abs() < 1e-12,
            "{d} {gain}"
        );
        let (d, gain) = packing_shift(&params, &means, 2, &orth, &w, 0);
        assert!(d.abs() < 1e-12 && gain.abs() < 1e-12);
        assert_eq!(
            packing_shift(&params, &means, 2, &[0.0; 4], &w, 0),
            (0.0, 0.0)
        );
        // the other way; beyond the trials the refit stops at the last one (the window's end)
        let m: Vec<f64> = g.iter().map(|g| -0.35 * g).collect();
        assert!((packing_shift(&params, &means, 2, &m, &w, 0).0 + 0.35).abs() < 1e-12);
        let far: Vec<f64> = g.iter().map(|g| 3.0 * g).collect();
        assert!((packing_shift(&params, &means, 2, &far, &w, 0).0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn known_packing_scatter_gives_the_expected_interval() {
        // the same linear response; data at theta = 1 give chi^2 = (theta - 1)^2 g^T W g; eight
        // controls with deviations a_j g, a_j = +-0.25: s_p = 0.25, and the 95 % interval is
        // 1 +- sqrt(3.84 / g^T W g + (2.306 x 0.25)^2)
        let (params, means, g) = linear();
        let w = [1.0; 4];
        let gwg: f64 = g.iter().map(|x| x * x).sum();
        let trials: Vec<(Vec<f64>, f64)> = params
            .iter()
            .map(|v| (v.clone(), 3.0 + (v[0] - 1.0).powi(2) * gwg))
            .collect();
        let shifts: Vec<(f64, f64)> = (0..8)
            .map(|j| {
                let a = if j % 2 == 0 { 0.25 } else { -0.25 };
                let p: Vec<f64> = g.iter().map(|x| a * x).collect();
                packing_shift(&params, &means, 2, &p, &w, 0)
            })
            .collect::<Vec<_>>();
        let iv = crate::analysis::intervals::calibrated_interval(
            &trials,
            0,
            (0.0, 2.0),
            crate::analysis::intervals::Q95,
            &shifts,
        )
        .unwrap();
        let h = (crate::analysis::intervals::Q95 / gwg + (2.306_004 * 0.25f64).powi(2)).sqrt();
        assert!(
            (iv.lo - (1.0 - h)).abs() < 1e-5 && (iv.hi - (1.0 + h)).abs() < 1e-5,
            "{iv:?} {h}"
        );
    }

    #[test]
    fn p_value_is_the_f_tail_of_the_scaled_ratio() {
        // lambda 1, k = 1, many samples: T = delta, F(1, inf) = chi^2_1: P(chi^2_1 > 3.84) = 0.05
        let p = p_value(3.841_458_8, 1, 1.0, 100_000);
        assert!((p - 0.05).abs() < 1e-3, "{p}");
        // a candidate that absorbs the packing (lambda 10) needs 10 x the improvement
        let q = p_value(38.414_588, 1, 10.0, 100_000);
        assert!((q - 0.05).abs() < 1e-3, "{q}");
        // few samples: a heavier tail (F(1, 8) at T = 3.84 is 0.086)
        let r = p_value(3.841_458_8, 1, 1.0, 8);
        assert!((r - 0.0857).abs() < 2e-3, "{r}");
        assert_eq!(p_value(-1.0, 1, 1.0, 8), 1.0);
        assert!((scale(&[2.0, 4.0, -1.0], 1) - 2.0).abs() < 1e-12);
    }
}
