//! Initial modulus as a function of its fitting window, and a window chosen by a stated criterion
//! that looks only at the curve itself.
//!
//! - `modulus_vs_window`: E0(w) = least-squares slope (with intercept) of stress on strain over
//!   the points with 0 <= strain <= w (`metrics::initial_modulus`), for each window w;
//! - `linear_range_modulus`: the longest initial range a straight line fits within a tolerance:
//!   the largest window w (of a grid) for which every point of [0, w] lies within
//!   `tol` x (largest stress in [0, w]) of the least-squares line of [0, w]; E0 is that line's
//!   slope. This is the usual "linear-elastic limit" reading of a tensile curve (the modulus is
//!   the slope of the range where stress is proportional to strain within a stated deviation),
//!   applied without reference to any other curve; the default tolerance is 5 %. The criterion
//!   is the engine's default initial modulus, so it lives in `engine::metrics` and is
//!   re-exported here.

use super::metrics::initial_modulus;
pub use super::metrics::{
    linear_range_modulus, modulus_before_event, LINEAR_MIN_WINDOW_STRAIN, LINEAR_TOLERANCE,
    MODULUS_WINDOWS_STRAIN,
};
use serde::Serialize;

/// Mean and sample standard deviation over seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanSd {
    pub mean: f64,
    pub sd: f64,
}

impl MeanSd {
    pub fn of(v: &[f64]) -> MeanSd {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = if v.len() > 1 {
            (v.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        MeanSd { mean, sd }
    }
}

/// One window of a two-layout study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowRow {
    pub window_strain: f64,
    pub aligned_mpa: MeanSd,
    pub offset_mpa: MeanSd,
    /// Ratio of the ensemble means.
    pub ratio: f64,
}

/// E0 of aligned and offset ensembles against the window, and under the linear-range criterion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowStudy {
    pub rows: Vec<WindowRow>,
    pub linear_tolerance: f64,
    /// Per curve: (window, E0) of the linear-range criterion (None: no linear range found).
    pub aligned_linear: Vec<Option<(f64, f64)>>,
    pub offset_linear: Vec<Option<(f64, f64)>>,
    pub aligned_linear_mpa: MeanSd,
    pub offset_linear_mpa: MeanSd,
    pub linear_ratio: f64,
}

/// A curve: (strain, stress in MPa).
pub type CurvePoints = (Vec<f64>, Vec<f64>);

/// Study of the initial-modulus definition on aligned and offset curves (one per seed).
pub fn window_study(
    aligned: &[CurvePoints],
    offset: &[CurvePoints],
    windows: &[f64],
    w_min: f64,
    tol: f64,
) -> WindowStudy {
    let e0 = |set: &[CurvePoints], w: f64| -> Vec<f64> {
        set.iter().map(|(x, y)| initial_modulus(x, y, w)).collect()
    };
    let rows = windows
        .iter()
        .map(|&w| {
            let (a, o) = (MeanSd::of(&e0(aligned, w)), MeanSd::of(&e0(offset, w)));
            WindowRow {
                window_strain: w,
                aligned_mpa: a,
                offset_mpa: o,
                ratio: o.mean / a.mean,
            }
        })
        .collect();
    let lin = |set: &[CurvePoints]| -> Vec<Option<(f64, f64)>> {
        set.iter()
            .map(|(x, y)| linear_range_modulus(x, y, w_min, tol))
            .collect()
    };
    let (al, ol) = (lin(aligned), lin(offset));
    let mean_of =
        |v: &[Option<(f64, f64)>]| MeanSd::of(&v.iter().flatten().map(|p| p.1).collect::<Vec<_>>());
    let (am, om) = (mean_of(&al), mean_of(&ol));
    WindowStudy {
        rows,
        linear_tolerance: tol,
        aligned_linear: al,
        offset_linear: ol,
        aligned_linear_mpa: am,
        offset_linear_mpa: om,
        linear_ratio: om.mean / am.mean,
    }
}

/// E0 (MPa) for each window (strain).
pub fn modulus_vs_window(strain: &[f64], stress: &[f64], windows: &[f64]) -> Vec<(f64, f64)> {
    windows
        .iter()
        .map(|&w| (w, initial_modulus(strain, stress, w)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Linear at 300 MPa to strain 0.02, then a softer branch at 80 MPa (a delamination knee).
    fn knee() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..=600).map(|k| k as f64 * 1e-4).collect();
        let y = x
            .iter()
            .map(|&e| {
                if e <= 0.02 {
                    300.0 * e
                } else {
                    6.0 + 80.0 * (e - 0.02)
                }
            })
            .collect();
        (x, y)
    }

    #[test]
    fn window_dependence_of_a_knee_curve() {
        let (x, y) = knee();
        let v = modulus_vs_window(&x, &y, &[0.01, 0.02, 0.06]);
        assert!((v[0].1 - 300.0).abs() < 1e-6);
        assert!((v[1].1 - 300.0).abs() < 1e-6);
        assert!(
            v[2].1 < 200.0,
            "a window past the knee mixes the branches: {}",
            v[2].1
        );
    }

    #[test]
    fn linear_range_finds_the_knee() {
        let (x, y) = knee();
        let (w, e) = linear_range_modulus(&x, &y, 0.002, LINEAR_TOLERANCE).unwrap();
        assert!(w > 0.02 && w < 0.03, "window {w}");
        assert!(e > 250.0 && e <= 300.0, "E0 {e}");
        // a straight line is linear over its whole range
        let y2: Vec<f64> = x.iter().map(|&e| 120.0 * e).collect();
        let (w2, e2) = linear_range_modulus(&x, &y2, 0.002, LINEAR_TOLERANCE).unwrap();
        assert!(w2 > 0.05 && (e2 - 120.0).abs() < 1e-9);
    }
}
