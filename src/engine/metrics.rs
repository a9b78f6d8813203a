//! Scalar metrics of a stress-strain curve. Definitions (ours; the paper does not state them):
//!
//! - initial modulus E0(w): least-squares slope (with intercept) of stress on strain over the
//!   points with strain in [0, w] (at least the first three points); reported for every window
//!   of `MODULUS_WINDOWS_STRAIN` the curve reaches;
//! - default initial modulus (no `modulus_window_strain` given), TCT/MTCT: the least-squares
//!   slope over the points recorded before the first bond (of any kind) broke during loading,
//!   i.e. the range before the first delamination or tearing event, detected from the
//!   broken-bond count and not from the curve; no bond broken: the whole curve; a bond broken
//!   within the first three points: the 0.01 window. UT: the 0.01 window (a hyperelastic curve
//!   hardens from the start and its first broken bond is near the snap). Why this criterion
//!   and not the linear-range one (README, Modelling conventions; docs/fidelity.md, section 4):
//!   on coarse N50 10 runs it moved E0 by < 1 % under `mass_scale` 160 -> 80 and
//!   `curve_points` 200 / 400 / 800, while the linear-range criterion jumped between a
//!   0.0024 and a 0.032 strain range from one seed or setting to the next;
//! - linear-range criterion (`linear_range_modulus`, reported by `fraglam modulus-windows`): the
//!   longest initial range [0, w] (w on a geometric grid from 0.002, factor 1.1, at least 4
//!   points) over which every point lies within 5 % of the largest stress in the range from
//!   the range's least-squares line; E0 is that line's slope (the "proportional limit"
//!   reading of a tensile curve). For a curve linear at E1 up to a knee and softer beyond, the
//!   range ends just past the knee and E0 is within about 2 % of E1;
//! - peak: largest stress, with its strain and force;
//! - failure: the force (moving average over 1 % of the points) falls below 20 % of its peak
//!   after the peak and stays there to the end; the failure strain is the first such point;
//! - plateau: over the last half of the strain range before failure, the least-squares line of
//!   stress changes by less than 20 % of the median, the interquartile range is below 25 % of
//!   the median, and the median is at least half the smoothed peak; the plateau stress is that
//!   median. (DEM curves are noisy: single bond failures make brief dips, which the median and
//!   the interquartile range ignore.)

use crate::engine::result::{Curve, FailureMode, Metrics, WindowModulus};

/// Fitting windows (strain) at which every result reports E0: the issue-14 study's list.
pub const MODULUS_WINDOWS_STRAIN: [f64; 7] = [0.002, 0.005, 0.01, 0.02, 0.03, 0.04, 0.06];

/// Tolerance of the linear-range criterion: 5 % of the largest stress in the range.
pub const LINEAR_TOLERANCE: f64 = 0.05;

/// Smallest window the linear-range criterion tries (strain).
pub const LINEAR_MIN_WINDOW_STRAIN: f64 = 0.002;

/// Criterion names in `Metrics::initial_modulus_criterion`. Default for TCT/MTCT: the slope
/// over the points before the first bond broken during loading.
pub const CRITERION_FIRST_BROKEN_BOND: &str = "before_first_broken_bond";
/// No bond broke during the run: the slope over the whole curve.
pub const CRITERION_NO_BROKEN_BOND: &str = "no_broken_bond_whole_curve";
/// A bond broke within the first three points: the 0.01 window instead.
pub const CRITERION_EARLY_EVENT: &str = "early_broken_bond_window_0.01";
/// The spec fixes the window (`modulus_window_strain`).
pub const CRITERION_FIXED_WINDOW: &str = "fixed_window";
/// UT default: the 0.01 window.
pub const CRITERION_UT_WINDOW: &str = "ut_window_0.01";
/// The window of the UT default and of the early-event fallback (strain).
pub const UT_WINDOW_STRAIN: f64 = 0.01;

/// E0 for each window of `MODULUS_WINDOWS_STRAIN` that the curve reaches (largest strain >= w).
pub fn modulus_by_window(strain: &[f64], stress: &[f64]) -> Vec<WindowModulus> {
    let smax = strain.iter().cloned().fold(0.0, f64::max);
    MODULUS_WINDOWS_STRAIN
        .iter()
        .filter(|&&w| smax >= w * (1.0 - 1e-9))
        .map(|&w| WindowModulus {
            window_strain: w,
            initial_modulus_mpa: initial_modulus(strain, stress, w),
        })
        .collect()
}

/// The linear-range modulus: (window, E0). Windows are tried on a geometric grid from `w_min`
/// to the largest strain (factor 1.1); at least 4 points must lie in a window. The first
/// window that departs after one that fitted ends the range (a later window that fits again
/// is a secant through a knee, not an initial range). None if not even one window fits.
pub fn linear_range_modulus(
    strain: &[f64],
    stress: &[f64],
    w_min: f64,
    tol: f64,
) -> Option<(f64, f64)> {
    let smax = strain.iter().cloned().fold(0.0, f64::max);
    let mut best = None;
    let mut w = w_min;
    while w <= smax * 1.0001 {
        let idx: Vec<usize> = (0..strain.len())
            .filter(|&k| strain[k] >= 0.0 && strain[k] <= w)
            .collect();
        if idx.len() >= 4 {
            let (slope, icpt) = line(strain, stress, &idx);
            let ymax = idx.iter().map(|&k| stress[k].abs()).fold(0.0, f64::max);
            let worst = idx
                .iter()
                .map(|&k| (stress[k] - icpt - slope * strain[k]).abs())
                .fold(0.0, f64::max);
            if worst <= tol * ymax {
                best = Some((w, slope));
            } else if best.is_some() {
                break;
            }
        }
        w *= 1.1;
    }
    best
}

/// Slope before the first event: (strain of the event, E0), E0 the least-squares slope over the
/// points before the first index where `events` (a cumulative count per curve point, e.g.
/// broken bonds) reaches `threshold`. None if no event, or fewer than 4 points precede it.
pub fn modulus_before_event(
    strain: &[f64],
    stress: &[f64],
    events: &[u64],
    threshold: u64,
) -> Option<(f64, f64)> {
    let k = events.iter().position(|&n| n >= threshold.max(1))?;
    let idx: Vec<usize> = (0..k.min(strain.len()))
        .filter(|&j| strain[j] >= 0.0)
        .collect();
    if idx.len() < 4 {
        return None;
    }
    Some((strain[k], line(strain, stress, &idx).0))
}

/// Least-squares line (slope, intercept) through the points `idx`.
fn line(x: &[f64], y: &[f64], idx: &[usize]) -> (f64, f64) {
    let n = idx.len() as f64;
    let mx = idx.iter().map(|&k| x[k]).sum::<f64>() / n;
    let my = idx.iter().map(|&k| y[k]).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &k in idx {
        sxy += (x[k] - mx) * (y[k] - my);
        sxx += (x[k] - mx) * (x[k] - mx);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (slope, my - slope * mx)
}

/// The default E0 and how it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModulusChoice {
    /// E0, MPa.
    pub modulus_mpa: f64,
    /// Upper end of the strain range fitted.
    pub window_strain: f64,
    /// One of the `CRITERION_*` names.
    pub criterion: &'static str,
    /// Strain at the first bond broken during loading, if one broke.
    pub event_strain: Option<f64>,
}

/// The default E0: a fixed window if the spec gives one (`window`); else, for a laminate
/// (`events` = bonds broken during loading, cumulative, one count per curve point), the slope
/// over the points before the first broken bond; else (UT: no event marks the end of an initial
/// range on a hardening curve) the 0.01 window.
pub fn default_modulus(
    strain: &[f64],
    stress: &[f64],
    window: Option<f64>,
    events: Option<&[u64]>,
) -> ModulusChoice {
    let fixed = |w: f64, criterion| ModulusChoice {
        modulus_mpa: initial_modulus(strain, stress, w),
        window_strain: w,
        criterion,
        event_strain: None,
    };
    if let Some(w) = window {
        return fixed(w, CRITERION_FIXED_WINDOW);
    }
    let Some(events) = events else {
        return fixed(UT_WINDOW_STRAIN, CRITERION_UT_WINDOW);
    };
    let n = strain.len().min(stress.len()).min(events.len());
    let first = events[..n].iter().position(|&c| c > 0);
    let end = first.unwrap_or(n);
    let idx: Vec<usize> = (0..end).filter(|&k| strain[k] >= 0.0).collect();
    if idx.len() < 4 {
        // the first bond broke within the first three points: no range to fit before it
        let mut c = fixed(UT_WINDOW_STRAIN, CRITERION_EARLY_EVENT);
        c.event_strain = first.map(|k| strain[k]);
        return c;
    }
    ModulusChoice {
        modulus_mpa: line(strain, stress, &idx).0,
        window_strain: strain[idx[idx.len() - 1]],
        criterion: if first.is_some() {
            CRITERION_FIRST_BROKEN_BOND
        } else {
            CRITERION_NO_BROKEN_BOND
        },
        event_strain: first.map(|k| strain[k]),
    }
}

/// Least-squares slope of y on x over points with 0 <= x <= window.
pub fn initial_modulus(x: &[f64], y: &[f64], window: f64) -> f64 {
    let mut idx: Vec<usize> = (0..x.len())
        .filter(|&k| x[k] >= 0.0 && x[k] <= window)
        .collect();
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

/// Centred moving average with `half` points on each side.
pub fn moving_average(v: &[f64], half: usize) -> Vec<f64> {
    (0..v.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(v.len()));
            v[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// Index of the first point after the peak from which the smoothed force stays below 20 % of
/// its peak.
pub fn failure_index(force: &[f64]) -> Option<usize> {
    let sm = moving_average(force, (force.len() / 200).max(1));
    let (ipk, &pk) = sm.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if pk <= 0.0 {
        return None;
    }
    let mut first = None;
    for k in (ipk + 1..sm.len()).rev() {
        if sm[k] < 0.2 * pk {
            first = Some(k);
        } else {
            break;
        }
    }
    first
}

/// Plateau of `y` over the last half of the strain range ending at `end` (exclusive).
pub fn plateau(strain: &[f64], y: &[f64], end: usize) -> Option<f64> {
    if end < 10 {
        return None;
    }
    let e_end = strain[end - 1];
    let start = strain[..end].iter().position(|&e| e >= 0.5 * e_end)?;
    let (xs, seg) = (&strain[start..end], &y[start..end]);
    if seg.len() < 10 {
        return None;
    }
    let mut sorted = seg.to_vec();
    sorted.sort_by(f64::total_cmp);
    let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
    let (median, iqr) = (q(0.5), q(0.75) - q(0.25));
    if median <= 0.0 {
        return None;
    }
    let change = initial_modulus(xs, seg, f64::INFINITY) * (xs[xs.len() - 1] - xs[0]);
    let peak = moving_average(&y[..end], (end / 50).max(1))
        .into_iter()
        .fold(f64::MIN, f64::max);
    if change.abs() < 0.2 * median && iqr < 0.25 * median && median >= 0.5 * peak {
        Some(median)
    } else {
        None
    }
}

/// All metrics of a curve with the initial modulus over the fixed window [0, `window`].
/// `delaminated` says whether glass-PVB bonds broke noticeably.
pub fn compute(c: &Curve, window: f64, delaminated: bool) -> Metrics {
    compute_with_events(c, Some(window), None, delaminated)
}

/// All metrics of a curve. `window`: the spec's `modulus_window_strain` (None: the default
/// criterion); `events`: bonds broken during loading per curve point, for a laminate (None for
/// UT); see `default_modulus`. `delaminated` says whether glass-PVB bonds broke noticeably.
pub fn compute_with_events(
    c: &Curve,
    window: Option<f64>,
    events: Option<&[u64]>,
    delaminated: bool,
) -> Metrics {
    let n = c.stress_mpa.len();
    let (ipk, peak) = c
        .stress_mpa
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
    let fail = failure_index(&c.force_n);
    let end = fail.unwrap_or(n);
    let plateau_stress = plateau(&c.strain, &c.stress_mpa, end);
    // plateau in force units: same window on the force curve
    let plateau_force = plateau_stress.and_then(|_| plateau(&c.strain, &c.force_n, end));
    let failure_mode = if fail.is_some() {
        FailureMode::InterlayerTearing
    } else if delaminated {
        FailureMode::Delamination
    } else {
        FailureMode::None
    };
    let e0 = default_modulus(&c.strain, &c.stress_mpa, window, events);
    Metrics {
        initial_modulus_mpa: e0.modulus_mpa,
        initial_modulus_window_strain: e0.window_strain,
        peak_stress_mpa: if n > 0 { peak } else { 0.0 },
        peak_force_n: c.force_n.get(ipk).copied().unwrap_or(0.0),
        peak_strain: c.strain.get(ipk).copied().unwrap_or(0.0),
        plateau_stress_mpa: plateau_stress,
        plateau_force_n: plateau_force,
        failure_mode,
        failure_strain: fail.map(|k| c.strain[k]),
        initial_modulus_criterion: e0.criterion.to_string(),
        initial_modulus_event_strain: e0.event_strain,
        initial_modulus_by_window: modulus_by_window(&c.strain, &c.stress_mpa),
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

    /// A curve linear at `e1` up to strain `knee`, then at `e2` (x from 0 to 0.06 by 1e-4), and
    /// the broken-bond count of an event at the knee.
    fn knee_curve(e1: f64, e2: f64, knee: f64) -> (Vec<f64>, Vec<f64>, Vec<u64>) {
        let x: Vec<f64> = (0..=600).map(|k| k as f64 * 1e-4).collect();
        let y = x
            .iter()
            .map(|&e| {
                if e <= knee {
                    e1 * e
                } else {
                    e1 * knee + e2 * (e - knee)
                }
            })
            .collect();
        let ev = x.iter().map(|&e| u64::from(e > knee + 1e-12) * 3).collect();
        (x, y, ev)
    }

    #[test]
    fn slope_before_the_first_event_is_the_first_slope() {
        for (e1, e2, knee) in [
            (300.0, 80.0, 0.02),
            (160.0, 0.0, 0.005),
            (800.0, 500.0, 0.041),
        ] {
            let (x, y, ev) = knee_curve(e1, e2, knee);
            let c = default_modulus(&x, &y, None, Some(&ev));
            assert!(
                (c.modulus_mpa / e1 - 1.0).abs() < 0.01,
                "{e1} {knee}: {c:?}"
            );
            assert_eq!(c.criterion, CRITERION_FIRST_BROKEN_BOND);
            assert!((c.event_strain.unwrap() - knee).abs() < 1.5e-4, "{c:?}");
            assert!(c.window_strain <= knee + 1e-12 && c.window_strain > knee - 2e-4);
            // a window past the knee mixes the branches: the fixed window differs
            let w = default_modulus(&x, &y, Some(0.06), Some(&ev));
            assert_eq!(w.criterion, CRITERION_FIXED_WINDOW);
            assert!(w.modulus_mpa < 0.99 * e1, "{w:?}");
        }
        // no event: the whole curve; an event in the first points: the 0.01 window; UT: 0.01
        let (x, y, _) = knee_curve(300.0, 80.0, 0.02);
        let none = default_modulus(&x, &y, None, Some(&vec![0; x.len()]));
        assert_eq!(none.criterion, CRITERION_NO_BROKEN_BOND);
        assert!((none.window_strain - 0.06).abs() < 1e-12);
        assert!((none.modulus_mpa - initial_modulus(&x, &y, 1.0)).abs() < 1e-9);
        let mut early = vec![1; x.len()];
        early[0] = 0;
        let e = default_modulus(&x, &y, None, Some(&early));
        assert_eq!(e.criterion, CRITERION_EARLY_EVENT);
        assert!((e.modulus_mpa - 300.0).abs() < 1e-6 && e.event_strain == Some(1e-4));
        let ut = default_modulus(&x, &y, None, None);
        assert_eq!(
            (ut.criterion, ut.window_strain),
            (CRITERION_UT_WINDOW, 0.01)
        );
    }

    #[test]
    fn a_line_gives_its_slope_for_every_window_and_criterion() {
        let x: Vec<f64> = (0..=450).map(|k| k as f64 * 1e-4).collect();
        let y: Vec<f64> = x.iter().map(|&e| 0.3 + 215.0 * e).collect();
        let by = modulus_by_window(&x, &y);
        // the curve reaches 0.045: every listed window up to 0.04, not 0.06
        let ws: Vec<f64> = by.iter().map(|w| w.window_strain).collect();
        assert_eq!(ws, [0.002, 0.005, 0.01, 0.02, 0.03, 0.04]);
        for w in &by {
            assert!((w.initial_modulus_mpa - 215.0).abs() < 1e-9, "{w:?}");
        }
        for k in [10, 100, 400] {
            let ev: Vec<u64> = (0..x.len()).map(|j| u64::from(j >= k)).collect();
            let c = default_modulus(&x, &y, None, Some(&ev));
            assert!((c.modulus_mpa - 215.0).abs() < 1e-9, "{c:?}");
        }
        let (w, e) =
            linear_range_modulus(&x, &y, LINEAR_MIN_WINDOW_STRAIN, LINEAR_TOLERANCE).unwrap();
        assert!(w > 0.04 && (e - 215.0).abs() < 1e-9);
    }

    #[test]
    fn linear_range_ends_just_past_a_sharp_knee() {
        // the 5 % tolerance lets the range run a little past the knee: E0 within 2 % of E1
        for (e2, knee) in [(0.0, 0.02), (80.0, 0.02), (80.0, 0.005)] {
            let (x, y, _) = knee_curve(300.0, e2, knee);
            let (w, e) = linear_range_modulus(&x, &y, 0.002, LINEAR_TOLERANCE).unwrap();
            assert!(w > 0.95 * knee && w < 1.15 * knee, "{e2} {knee}: {w}");
            assert!((e / 300.0 - 1.0).abs() < 0.02, "{e2} {knee}: {e}");
        }
    }

    #[test]
    fn plateau_failure_and_modes() {
        // rise to 5 MPa by strain 0.05, flat to 0.4
        let strain: Vec<f64> = (0..400).map(|k| k as f64 * 0.001).collect();
        let stress: Vec<f64> = strain
            .iter()
            .map(|&e| if e < 0.05 { 100.0 * e } else { 5.0 })
            .collect();
        let force: Vec<f64> = stress.iter().map(|s| s * 30.4).collect();
        let c = Curve {
            displacement_mm: strain.iter().map(|e| e * 125.0).collect(),
            force_n: force,
            strain: strain.clone(),
            stress_mpa: stress,
        };
        let m = compute(&c, 0.01, true);
        assert!((m.plateau_stress_mpa.unwrap() - 5.0).abs() < 1e-9);
        // brief deep dips do not hide a plateau
        let mut dips = c.stress_mpa.clone();
        for k in (220..400).step_by(37) {
            dips[k] = 1.0;
        }
        assert!((plateau(&strain, &dips, 400).unwrap() - 5.0).abs() < 1e-9);
        assert_eq!(m.failure_mode, FailureMode::Delamination);
        // a brittle drop to zero at strain 0.2 is a tear
        let mut c2 = c.clone();
        for k in 200..400 {
            c2.force_n[k] = 0.0;
            c2.stress_mpa[k] = 0.0;
        }
        let m2 = compute(&c2, 0.01, false);
        assert_eq!(m2.failure_mode, FailureMode::InterlayerTearing);
        assert!(
            (m2.failure_strain.unwrap() - 0.2).abs() < 0.005,
            "within the smoothing window"
        );
        // a steadily rising curve has no plateau
        let rising: Vec<f64> = strain.iter().map(|&e| 10.0 * e).collect();
        assert_eq!(plateau(&strain, &rising, 400), None);
        // noise of +-20 % around a flat mean is still a plateau
        let noisy: Vec<f64> = (0..400)
            .map(|k| {
                if k < 50 {
                    0.1 * k as f64
                } else {
                    5.0 * (1.0 + 0.2 * ((k * 7919 % 13) as f64 / 6.0 - 1.0))
                }
            })
            .collect();
        assert!((plateau(&strain, &noisy, 400).unwrap() - 5.0).abs() < 0.3);
    }
}
