//! Crack layout of the MTCT glass sheets: where each sheet is cut into fragments (README,
//! Modelling conventions; docs/physics.md, MTCT conventions).
//!
//! Positions x are in mm along the specimen from its left end (x = 0, the clamped grip) to its
//! right end (x = L, the pulled grip), the laminate's own frame. Sheet 0 is the bottom sheet,
//! sheet 1 the top. A sheet with n cracks has n + 1 fragments with lengths
//! x_1 - 0, x_2 - x_1, ..., L - x_n (summing to L).
//!
//! **Equally spaced** (from `n50`): fragment length l = 50 / sqrt(N50) mm; top cracks at
//! L/2 + k l; `aligned`: the bottom cracks at the same places; `offset`: at L/2 + (k + 1/2) l.
//! Cracks within the end margin m = 4 r_g (two glass disk diameters) of an end are dropped.
//!
//! **Explicit** (`crack_positions_mm`, the top sheet's sorted cracks x_1 < ... < x_n): `aligned`:
//! the bottom sheet has the same cracks; `offset`: the bottom cracks are the midpoints
//! (x_k + x_{k+1}) / 2 of neighbouring top cracks, plus, at each end, the crack half the end
//! spacing beyond the outermost top crack, x_1 - (x_2 - x_1) / 2 and x_n + (x_n - x_{n-1}) / 2,
//! each kept only if it lies more than m inside the specimen. For equally spaced top cracks this
//! is the offset series above point for point: the series' points between two top cracks are
//! their midpoints, and its next point beyond the outermost top crack is half a spacing further
//! out (the one after lies beyond the margin, since the next top crack already did). The
//! midpoints are computed as means, the series as L/2 + (k + 1/2) l, so the two agree to
//! rounding (1e-12 mm), not bit for bit: the default (no positions) keeps the series.
//!
//! **N50 of explicit cracks**: the mean spacing of neighbouring top cracks,
//! l_mean = (x_n - x_1) / (n - 1), and N50 = (50 / l_mean)^2, the inverse of l = 50 / sqrt(N50).
//! The two end fragments are left out of the mean because the specimen ends cut them (as in the
//! equal layout, whose end fragments are shorter than l), so equally spaced positions give back
//! their N50.

use crate::engine::config::{Cracks, Plan};

/// Smallest fragment length, and smallest distance of a crack from a specimen end, in glass
/// disk radii: two disk diameters (module header; the input layer's checks use the same value).
pub const MIN_FRAGMENT_RADII: f64 = 4.0;

/// End margin and shortest fragment, mm, for glass disks of radius `glass_r_mm`.
pub fn margin_mm(glass_r_mm: f64) -> f64 {
    MIN_FRAGMENT_RADII * glass_r_mm
}

/// Crack positions (mm) of the bottom and top sheets of a plan: explicit
/// (`plan.crack_positions_mm`) or equally spaced from `plan.n50`.
pub fn of_plan(plan: &Plan) -> [Vec<f64>; 2] {
    let margin = margin_mm(plan.sizes.glass_r_mm);
    match &plan.crack_positions_mm {
        Some(top) => from_top(top, plan.cracks, plan.length_mm, margin),
        None => equally_spaced(
            plan.fragment_length_mm(),
            plan.cracks,
            plan.length_mm,
            margin,
        ),
    }
}

/// The equally spaced layout of fragment length `l_mm` (module header), [bottom, top].
pub fn equally_spaced(l_mm: f64, cracks: Cracks, length_mm: f64, margin_mm: f64) -> [Vec<f64>; 2] {
    let series = |offset: f64| -> Vec<f64> {
        let kmax = (length_mm / l_mm).ceil() as i64 + 1;
        let mut v: Vec<f64> = (-kmax..=kmax)
            .map(|k| 0.5 * length_mm + (k as f64 + offset) * l_mm)
            .filter(|&x| x > margin_mm && x < length_mm - margin_mm)
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let top = series(0.0);
    let bottom = match cracks {
        Cracks::Aligned => top.clone(),
        Cracks::Offset => series(0.5),
    };
    [bottom, top]
}

/// The layout of explicit top-sheet cracks `top` (sorted, mm), [bottom, top] (module header).
pub fn from_top(top: &[f64], cracks: Cracks, length_mm: f64, margin_mm: f64) -> [Vec<f64>; 2] {
    let bottom = match cracks {
        Cracks::Aligned => top.to_vec(),
        Cracks::Offset => offset_of(top, length_mm, margin_mm),
    };
    [bottom, top.to_vec()]
}

/// The offset bottom sheet of sorted top cracks: the midpoints of neighbours and the two
/// extrapolated end cracks that lie more than `margin_mm` inside [0, `length_mm`].
pub fn offset_of(top: &[f64], length_mm: f64, margin_mm: f64) -> Vec<f64> {
    let n = top.len();
    if n < 2 {
        return Vec::new();
    }
    let inside = |x: f64| x > margin_mm && x < length_mm - margin_mm;
    let mut out = Vec::with_capacity(n + 1);
    let first = top[0] - 0.5 * (top[1] - top[0]);
    if inside(first) {
        out.push(first);
    }
    out.extend(top.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    let last = top[n - 1] + 0.5 * (top[n - 1] - top[n - 2]);
    if inside(last) {
        out.push(last);
    }
    out
}

/// Mean spacing of neighbouring cracks, mm, (x_n - x_1) / (n - 1); None for fewer than two.
pub fn mean_spacing_mm(sorted: &[f64]) -> Option<f64> {
    match sorted {
        [first, .., last] => Some((last - first) / (sorted.len() - 1) as f64),
        _ => None,
    }
}

/// N50 of explicit top cracks: (50 / mean spacing)^2 (module header); None for fewer than two.
pub fn n50_of(sorted: &[f64]) -> Option<f64> {
    mean_spacing_mm(sorted).map(|l| (50.0 / l).powi(2))
}

/// Fragment lengths, mm, of a sheet of length `length_mm` cut at sorted `cracks`.
pub fn fragment_lengths_mm(cracks: &[f64], length_mm: f64) -> Vec<f64> {
    let mut edges = Vec::with_capacity(cracks.len() + 2);
    edges.push(0.0);
    edges.extend_from_slice(cracks);
    edges.push(length_mm);
    edges.windows(2).map(|w| w[1] - w[0]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fragments_tile_the_specimen_and_number_cracks_plus_one() {
        let cracks = [3.0, 10.5, 11.75, 40.0, 118.0];
        let f = fragment_lengths_mm(&cracks, 125.0);
        assert_eq!(f.len(), cracks.len() + 1);
        assert_eq!(f, vec![3.0, 7.5, 1.25, 28.25, 78.0, 7.0]);
        assert_eq!(f.iter().sum::<f64>(), 125.0);
        assert_eq!(fragment_lengths_mm(&[], 20.0), vec![20.0]);
    }

    #[test]
    fn offset_cracks_are_midpoints_and_half_spacings_beyond_the_ends() {
        // top cracks 10, 20, 40 in a 60 mm specimen, margin 1 mm: midpoints 15, 30; ends
        // 10 - 5 = 5 (kept) and 40 + 10 = 50 (kept)
        assert_eq!(
            offset_of(&[10.0, 20.0, 40.0], 60.0, 1.0),
            vec![5.0, 15.0, 30.0, 50.0]
        );
        // 2 - 1.5 = 0.5 and 35 + 15 = 50 fall within the 1 mm margin of a 50.5 mm specimen
        assert_eq!(offset_of(&[2.0, 5.0, 35.0], 50.5, 1.0), vec![3.5, 20.0]);
        assert_eq!(
            offset_of(&[2.0, 5.0, 35.0], 51.5, 1.0),
            vec![3.5, 20.0, 50.0]
        );
        assert!(offset_of(&[7.0], 60.0, 1.0).is_empty());
        let [b, t] = from_top(&[10.0, 20.0], Cracks::Aligned, 60.0, 1.0);
        assert_eq!((b, t), (vec![10.0, 20.0], vec![10.0, 20.0]));
    }

    #[test]
    fn equally_spaced_positions_reproduce_the_equal_layout_and_its_n50() {
        for n50 in [10.0, 45.0, 80.0, 115.0, 150.0] {
            for (length, margin) in [(125.0, 1.0), (125.0, 1.5), (60.0, 1.5)] {
                let l = 50.0 / f64::sqrt(n50);
                let [b, t] = equally_spaced(l, Cracks::Offset, length, margin);
                let [al, _] = equally_spaced(l, Cracks::Aligned, length, margin);
                assert_eq!(al, t, "aligned: the bottom sheet is the top one");
                let [b2, t2] = from_top(&t, Cracks::Offset, length, margin);
                assert_eq!(t2, t);
                assert_eq!(b2.len(), b.len(), "N50 {n50}, L {length}: {b2:?} vs {b:?}");
                for (x, y) in b.iter().zip(&b2) {
                    assert!((x - y).abs() < 1e-12, "N50 {n50}: {x} vs {y}");
                }
                let back = n50_of(&t).unwrap();
                assert!((back / n50 - 1.0).abs() < 1e-12, "{back} vs {n50}");
            }
        }
    }

    #[test]
    fn n50_is_the_inverse_of_the_mean_spacing() {
        // spacings 4, 6 and 8 mm: mean 6 mm, N50 = (50 / 6)^2
        let x = [10.0, 14.0, 20.0, 28.0];
        assert_eq!(mean_spacing_mm(&x), Some(6.0));
        assert_eq!(n50_of(&x), Some((50.0f64 / 6.0).powi(2)));
        assert_eq!(n50_of(&[3.0]), None);
        assert_eq!(n50_of(&[]), None);
    }
}
