//! Statistics the validation loop needs: sample spread, the effective number of independent points
//! of a correlated residual sequence, and the chi-square and F distributions (for the
//! goodness-of-fit and the nested-model test of the diagnosis).
//!
//! Effective number of points (AR(1) variance inflation; e.g. Bayley & Hammersley 1946, von
//! Storch & Zwiers 1999 section 17.1): for residuals with lag-1 autocorrelation rho the mean of n
//! points carries the information of n_eff = n (1 - rho) / (1 + rho) independent ones. rho is
//! estimated from the (mean-removed) normalised residuals z_k of one curve,
//! rho = sum z_k z_{k+1} / sum z_k^2, clipped to [0, 0.98]. We use this rather than a block scheme
//! because the curves have different lengths and regimes; one number per curve needs no block size.
//! Tables (one simulation per row) count their rows as independent.
//!
//! Distributions: the regularised incomplete gamma P(a, x) (series / continued fraction) gives the
//! chi-square CDF, the regularised incomplete beta I_x(a, b) (Lentz continued fraction) the F CDF,
//! both as in Press et al., Numerical Recipes (3rd ed.) sections 6.2 and 6.4. The binomial CDF is
//! the same beta, P(X <= k; n, p) = I_{1-p}(n - k, k + 1) (NR 6.4.12), and the exact
//! (Clopper-Pearson 1934) interval of a proportion inverts its two tails.

/// Deserialize an f64 that JSON may hold as null (serde_json writes NaN and infinities as null):
/// null reads back as NaN, so a stored result round-trips.
pub fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Sample standard deviation (n - 1 in the denominator); 0 for fewer than 2 values.
pub fn sample_sd(v: &[f64]) -> f64 {
    let n = v.len();
    if n < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / n as f64;
    (v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
}

/// Lag-1 autocorrelation of a sequence (mean removed), clipped to [0, 0.98].
pub fn lag1_autocorrelation(z: &[f64]) -> f64 {
    if z.len() < 3 {
        return 0.0;
    }
    let m = z.iter().sum::<f64>() / z.len() as f64;
    let d: Vec<f64> = z.iter().map(|a| a - m).collect();
    let den: f64 = d.iter().map(|a| a * a).sum();
    if den <= 0.0 {
        return 0.0;
    }
    let num: f64 = d.windows(2).map(|w| w[0] * w[1]).sum();
    (num / den).clamp(0.0, 0.98)
}

/// n_eff = n (1 - rho) / (1 + rho), at least 1 (and at most n).
pub fn effective_points(z: &[f64]) -> f64 {
    let n = z.len() as f64;
    if n == 0.0 {
        return 0.0;
    }
    let rho = lag1_autocorrelation(z);
    (n * (1.0 - rho) / (1.0 + rho)).clamp(1.0, n)
}

fn ln_gamma(x: f64) -> f64 {
    // Lanczos approximation (g = 7, n = 9), |error| < 1e-13 for x > 0
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum) = (a, 1.0 / a);
        let mut del = sum;
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (sum * (-x + a * x.ln() - gln).exp()).clamp(0.0, 1.0)
    } else {
        // continued fraction for Q (modified Lentz)
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (1.0 - (-x + a * x.ln() - gln).exp() * h).clamp(0.0, 1.0)
    }
}

/// Chi-square CDF with `dof` degrees of freedom (real dof allowed, for n_eff).
pub fn chi2_cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// Lentz's continued-fraction evaluation of the incomplete beta function (the even and odd
/// terms of each iteration share one update step).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let floor = |v: f64| if v.abs() < TINY { TINY } else { v };
    // one term `aa` of the fraction: returns the factor it multiplies h by
    let step = |aa: f64, c: &mut f64, d: &mut f64| -> f64 {
        *d = 1.0 / floor(1.0 + aa * *d);
        *c = floor(1.0 + aa / *c);
        *d * *c
    };
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 / floor(1.0 - qab * x / qap);
    let mut h = d;
    for m in 1..1000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        h *= step(m * (b - m) * x / ((qam + m2) * (a + m2)), &mut c, &mut d);
        let del = step(
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
            &mut c,
            &mut d,
        );
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta I_x(a, b).
pub fn beta_i(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let bt = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        bt * beta_cf(a, b, x) / a
    } else {
        1.0 - bt * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Upper tail P(F > f) of the F distribution with (d1, d2) degrees of freedom.
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if f <= 0.0 {
        return 1.0;
    }
    beta_i(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f))
}

/// x with `cdf(x) = p` for an increasing cdf on [0, inf) (bisection on a doubling bracket).
pub fn quantile(p: f64, cdf: impl Fn(f64) -> f64) -> f64 {
    let mut hi = 1.0;
    while cdf(hi) < p && hi < 1e12 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(X <= k) for X ~ Binomial(n, p): I_{1-p}(n - k, k + 1) (module header).
pub fn binomial_cdf(k: u64, n: u64, p: f64) -> f64 {
    if k >= n || p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return 0.0;
    }
    beta_i((n - k) as f64, (k + 1) as f64, 1.0 - p)
}

/// Exact (Clopper-Pearson) two-sided 1 - alpha interval for x successes in n trials: the lower
/// end solves P(X >= x; p) = alpha / 2 (0 for x = 0), the upper P(X <= x; p) = alpha / 2 (1 for
/// x = n); both by bisection on (0, 1), since the tails are monotone in p.
pub fn clopper_pearson(x: u64, n: u64, alpha: f64) -> (f64, f64) {
    // root in (0, 1) of an increasing f
    let solve = |f: &dyn Fn(f64) -> f64| -> f64 {
        let (mut a, mut b) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if f(m) < 0.0 {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let lo = match x {
        0 => 0.0,
        // P(X >= x; p) = 1 - P(X <= x - 1; p), increasing in p
        _ => solve(&|p| 1.0 - binomial_cdf(x - 1, n, p) - alpha / 2.0),
    };
    let hi = if x >= n {
        1.0
    } else {
        // P(X <= x; p), decreasing in p
        solve(&|p| alpha / 2.0 - binomial_cdf(x, n, p))
    };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distributions_match_tabulated_values() {
        // chi^2 95 % points: 3.841 (1 dof), 18.307 (10 dof)
        assert!((quantile(0.95, |x| chi2_cdf(x, 1.0)) - 3.8415).abs() < 1e-3);
        assert!((quantile(0.95, |x| chi2_cdf(x, 10.0)) - 18.307).abs() < 1e-3);
        // F(1, 10) 95 % point 4.965; F(2, 20) 99 % point 5.849
        assert!((f_sf(4.9646, 1.0, 10.0) - 0.05).abs() < 1e-4);
        assert!((f_sf(5.8489, 2.0, 20.0) - 0.01).abs() < 1e-4);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn effective_points_of_white_and_correlated_sequences() {
        // alternating signs: rho < 0 clipped to 0, all points count
        let white: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert_eq!(effective_points(&white), 100.0);
        // AR(1) with rho = 0.8 from a fixed recursion: n_eff near 100 * 0.2 / 1.8 = 11
        let mut x = 0.0;
        let mut s: u64 = 7;
        let ar: Vec<f64> = (0..4000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                x = 0.8 * x + u;
                x
            })
            .collect();
        let rho = lag1_autocorrelation(&ar);
        assert!((rho - 0.8).abs() < 0.03, "{rho}");
        assert!(sample_sd(&[1.0, 2.0, 3.0]) == 1.0);
    }

    #[test]
    fn binomial_cdf_is_the_summed_pmf() {
        for (n, p) in [(12u64, 0.95f64), (20, 0.05), (7, 0.5)] {
            let mut pmf_sum = 0.0;
            let mut c = 1.0; // C(n, k)
            for k in 0..=n {
                if k > 0 {
                    c *= (n - k + 1) as f64 / k as f64;
                }
                pmf_sum += c * p.powi(k as i32) * (1.0 - p).powi((n - k) as i32);
                let got = binomial_cdf(k, n, p);
                assert!(
                    (got - pmf_sum).abs() < 1e-12,
                    "n {n} p {p} k {k}: {got} vs {pmf_sum}"
                );
            }
        }
    }

    #[test]
    fn clopper_pearson_matches_the_tables() {
        // 0 of n: upper end 1 - (alpha/2)^(1/n) in closed form
        let (lo, hi) = clopper_pearson(0, 20, 0.05);
        assert_eq!(lo, 0.0);
        assert!(
            (hi - (1.0 - 0.025f64.powf(1.0 / 20.0))).abs() < 1e-9,
            "{hi}"
        );
        // n of n mirrors it
        let (lo, hi) = clopper_pearson(20, 20, 0.05);
        assert!((lo - 0.025f64.powf(1.0 / 20.0)).abs() < 1e-9 && hi == 1.0);
        // 1 of 20: the lower end 1 - 0.975^(1/20) = 0.0012651 in closed form, the upper 0.24873
        // (R binom.test(1, 20)$conf.int)
        let (lo, hi) = clopper_pearson(1, 20, 0.05);
        assert!(
            (lo - (1.0 - 0.975f64.powf(1.0 / 20.0))).abs() < 1e-9,
            "{lo}"
        );
        assert!((hi - 0.248_73).abs() < 1e-4, "{hi}");
        // 5 of 10 is symmetric about 1/2
        let (lo, hi) = clopper_pearson(5, 10, 0.05);
        assert!((lo + hi - 1.0).abs() < 1e-9);
    }
}
