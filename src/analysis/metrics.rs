//! Scalar metrics of a stress-strain curve. Definitions (ours; the paper does not state them):
//!
//! - initial modulus: least-squares slope (with intercept) of stress on strain over the points
//!   with strain in [0, window] (at least the first three points);
//! - peak: largest stress, with its strain and force;
//! - failure: the force falls below 20 % of its peak after the peak and stays there to the end;
//!   the failure strain is the first such point;
//! - plateau: over the last 40 % of the strain range before failure, the 5-point moving average
//!   of stress varies by less than 20 % of its mean and the mean is at least half the peak; the
//!   plateau stress is that mean.

use crate::engine::result::{Curve, FailureMode, Metrics};

/// Least-squares slope of y on x over points with 0 <= x <= window.
pub fn initial_modulus(x: &[f64], y: &[f64], window: f64) -> f64 {
    let mut idx: Vec<usize> = (0..x.len()).filter(|&k| x[k] >= 0.0 && x[k] <= window).collect();
    if idx.len() < 3 {
        idx = (0..x.len().min(3)).collect();
    }
    let n = idx.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let mx = idx.iter().map(|&k| x[k]).sum::<f64>() / n;
    let my = idx.iter().map(|&k| y[k]).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &k in &idx {
        sxy += (x[k] - mx) * (y[k] - my);
        sxx += (x[k] - mx) * (x[k] - mx);
    }
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// Index of the first point after the peak from which the force stays below 20 % of the peak.
pub fn failure_index(force: &[f64]) -> Option<usize> {
    let (ipk, &pk) = force.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if pk <= 0.0 {
        return None;
    }
    let mut first = None;
    for k in (ipk + 1..force.len()).rev() {
        if force[k] < 0.2 * pk {
            first = Some(k);
        } else {
            break;
        }
    }
    first
}

/// Plateau stress over the last 40 % of the strain range ending at `end` (exclusive).
pub fn plateau(strain: &[f64], stress: &[f64], end: usize, peak: f64) -> Option<f64> {
    if end < 10 || peak <= 0.0 {
        return None;
    }
    let e_end = strain[end - 1];
    let start = strain[..end].iter().position(|&e| e >= 0.6 * e_end)?;
    let seg = &stress[start..end];
    if seg.len() < 5 {
        return None;
    }
    let smooth: Vec<f64> = (0..seg.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(2), (k + 3).min(seg.len()));
            seg[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let mean = smooth.iter().sum::<f64>() / smooth.len() as f64;
    let (lo, hi) = smooth.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    if mean >= 0.5 * peak && (hi - lo) < 0.2 * mean {
        Some(mean)
    } else {
        None
    }
}

/// All metrics of a curve. `delaminated` says whether glass-PVB bonds broke noticeably.
pub fn compute(c: &Curve, window: f64, delaminated: bool) -> Metrics {
    let n = c.stress_mpa.len();
    let (ipk, peak) = c.stress_mpa.iter().enumerate().fold((0, f64::MIN), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
    let fail = failure_index(&c.force_n);
    let end = fail.unwrap_or(n);
    let plateau_stress = plateau(&c.strain, &c.stress_mpa, end, peak.max(0.0));
    // plateau in force units: same window on the force curve
    let plateau_force = plateau_stress.and_then(|_| plateau(&c.strain, &c.force_n, end, c.force_n.iter().cloned().fold(0.0, f64::max)));
    let failure_mode = if fail.is_some() {
        FailureMode::InterlayerTearing
    } else if delaminated {
        FailureMode::Delamination
    } else {
        FailureMode::None
    };
    Metrics {
        initial_modulus_mpa: initial_modulus(&c.strain, &c.stress_mpa, window),
        initial_modulus_window_strain: window,
        peak_stress_mpa: if n > 0 { peak } else { 0.0 },
        peak_force_n: c.force_n.get(ipk).copied().unwrap_or(0.0),
        peak_strain: c.strain.get(ipk).copied().unwrap_or(0.0),
        plateau_stress_mpa: plateau_stress,
        plateau_force_n: plateau_force,
        failure_mode,
        failure_strain: fail.map(|k| c.strain[k]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modulus_of_a_line_is_its_slope() {
        let x: Vec<f64> = (0..50).map(|k| k as f64 * 0.001).collect();
        let y: Vec<f64> = x.iter().map(|&e| 3.0 + 250.0 * e).collect();
        assert!((initial_modulus(&x, &y, 0.01) - 250.0).abs() < 1e-9);
    }

    #[test]
    fn plateau_failure_and_modes() {
        // rise to 5 MPa by strain 0.05, flat to 0.4
        let strain: Vec<f64> = (0..400).map(|k| k as f64 * 0.001).collect();
        let stress: Vec<f64> = strain.iter().map(|&e| if e < 0.05 { 100.0 * e } else { 5.0 }).collect();
        let force: Vec<f64> = stress.iter().map(|s| s * 30.4).collect();
        let c = Curve { displacement_mm: strain.iter().map(|e| e * 125.0).collect(), force_n: force, strain: strain.clone(), stress_mpa: stress };
        let m = compute(&c, 0.01, true);
        assert!((m.plateau_stress_mpa.unwrap() - 5.0).abs() < 1e-9);
        assert_eq!(m.failure_mode, FailureMode::Delamination);
        // a brittle drop to zero at strain 0.2 is a tear
        let mut c2 = c.clone();
        for k in 200..400 {
            c2.force_n[k] = 0.0;
            c2.stress_mpa[k] = 0.0;
        }
        let m2 = compute(&c2, 0.01, false);
        assert_eq!(m2.failure_mode, FailureMode::InterlayerTearing);
        assert!((m2.failure_strain.unwrap() - 0.2).abs() < 1e-9);
        // a steadily rising curve has no plateau
        let rising: Vec<f64> = strain.iter().map(|&e| 10.0 * e).collect();
        assert_eq!(plateau(&strain, &rising, 400, 4.0), None);
    }
}
