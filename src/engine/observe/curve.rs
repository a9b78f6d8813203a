//! The raw record of a run: every `every` steps the grip force averaged over those steps, the
//! grip displacement, the stress and strain of the scenario's `Measure`, the kinetic-to-strain
//! energy ratio (quasi-static check), the relative grip-force imbalance |F_pulled - F_fixed| and
//! the bonds broken so far (the event that ends the default initial-modulus range, `metrics`).

use crate::engine::result::Curve;
use crate::engine::scenario::Measure;
use crate::engine::world::World;

/// Accumulates the grip forces between records and the records themselves.
pub struct CurveRecorder {
    /// Steps per record.
    pub every: u64,
    pub raw: Curve,
    /// Kinetic / strain energy per record (NaN without strain energy).
    pub ratios: Vec<f64>,
    /// Bonds broken during loading up to each record (cumulative).
    pub broken_bonds: Vec<u64>,
    sum_pulled: f64,
    sum_fixed: f64,
    count: u64,
    imbalance_sum: f64,
    imbalance_n: u64,
}

impl CurveRecorder {
    pub fn new(every: u64, capacity: usize) -> Self {
        CurveRecorder {
            every,
            raw: Curve::default(),
            ratios: Vec::with_capacity(capacity),
            broken_bonds: Vec::with_capacity(capacity),
            sum_pulled: 0.0,
            sum_fixed: 0.0,
            count: 0,
            imbalance_sum: 0.0,
            imbalance_n: 0,
        }
    }

    /// Add this step's grip forces; returns the mean pulled-grip force (N) when a record is due.
    pub fn after_step(&mut self, w: &World) -> Option<f64> {
        self.sum_pulled += w.grips.pulled_force;
        self.sum_fixed += w.grips.fixed_force;
        self.count += 1;
        if !w.steps.is_multiple_of(self.every) {
            return None;
        }
        let f = self.sum_pulled / self.count as f64;
        let ff = self.sum_fixed / self.count as f64;
        (self.sum_pulled, self.sum_fixed, self.count) = (0.0, 0.0, 0);
        self.imbalance_sum += (f - ff).abs();
        self.imbalance_n += 1;
        Some(f)
    }

    /// Store a record of mean force `f` (N).
    pub fn record(&mut self, w: &World, measure: &Measure, f: f64) {
        let d = w.grips.displacement;
        self.raw.displacement_mm.push(d);
        self.raw.force_n.push(f);
        self.raw.strain.push(measure.strain(d));
        self.raw.stress_mpa.push(measure.stress(w, f));
        self.broken_bonds.push(w.broken_count);
        let se = w.strain_energy();
        self.ratios.push(if se > 0.0 {
            w.kinetic_energy() / se
        } else {
            f64::NAN
        });
    }

    /// Mean grip-force imbalance relative to `fmax` (N).
    pub fn imbalance(&self, fmax: f64) -> f64 {
        if self.imbalance_n > 0 {
            self.imbalance_sum / self.imbalance_n as f64 / fmax
        } else {
            0.0
        }
    }

    /// Statistics of the kinetic / strain energy ratio over the first `upto` records (finite
    /// values only), with the strain of each record (`strain[k]`) to place the maximum.
    pub fn energy_ratio(&self, upto: usize, strain: &[f64]) -> EnergyRatio {
        let n = upto.min(self.ratios.len());
        let pre: Vec<(f64, f64)> = (0..n)
            .filter(|&k| self.ratios[k].is_finite())
            .map(|k| (self.ratios[k], strain.get(k).copied().unwrap_or(f64::NAN)))
            .collect();
        energy_ratio_stats(&pre)
    }
}

/// Kinetic / strain energy ratio before failure (docs/physics.md, Mass scaling and quasi-static
/// checks). The maximum sits at the first records: the loading starts in steady motion, so the
/// kinetic energy of that motion is there from the first step while the strain energy grows
/// from zero (as strain squared), and the ratio falls as 1 / strain^2. The percentiles say what
/// most of the loading saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyRatio {
    pub max: f64,
    /// Strain at the maximum (NaN without records).
    pub max_strain: f64,
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 95th percentile (nearest rank, ceil(0.95 n)).
    pub p95: f64,
}

/// [`EnergyRatio`] of (ratio, strain) records; zeros (and NaN strain) without records.
pub fn energy_ratio_stats(records: &[(f64, f64)]) -> EnergyRatio {
    if records.is_empty() {
        return EnergyRatio {
            max: 0.0,
            max_strain: f64::NAN,
            mean: 0.0,
            p50: 0.0,
            p95: 0.0,
        };
    }
    let (max, max_strain) =
        records.iter().copied().fold(
            (f64::NEG_INFINITY, f64::NAN),
            |a, r| if r.0 > a.0 { r } else { a },
        );
    let mean = records.iter().map(|r| r.0).sum::<f64>() / records.len() as f64;
    let mut sorted: Vec<f64> = records.iter().map(|r| r.0).collect();
    sorted.sort_by(f64::total_cmp);
    EnergyRatio {
        max,
        max_strain,
        mean,
        p50: nearest_rank(&sorted, 0.50),
        p95: nearest_rank(&sorted, 0.95),
    }
}

/// Nearest-rank percentile of sorted, non-empty `v`: the ceil(p n)-th smallest value.
fn nearest_rank(v: &[f64], p: f64) -> f64 {
    let rank = (p * v.len() as f64).ceil().max(1.0) as usize;
    v[rank.min(v.len()) - 1]
}

/// The part of a raw record to report: all of it, or, if the specimen failed at raw record
/// `failure` (the first point of the final collapse, `metrics::failure_index`), up to and
/// including that record. What the run recorded after it is the dynamic recoil of the torn
/// halves against the still-moving grip, not a load the specimen carries (docs/physics.md,
/// After failure); the run only continues to confirm the collapse.
pub fn until_failure(c: &Curve, failure: Option<usize>) -> Curve {
    let n = failure.map_or(c.force_n.len(), |k| (k + 1).min(c.force_n.len()));
    Curve {
        displacement_mm: c.displacement_mm[..n].to_vec(),
        force_n: c.force_n[..n].to_vec(),
        strain: c.strain[..n].to_vec(),
        stress_mpa: c.stress_mpa[..n].to_vec(),
    }
}

/// Block-average a curve by `k` points (forces and stresses averaged, displacement and strain
/// at the block's end).
pub fn downsample(c: &Curve, k: usize) -> Curve {
    let avg = |v: &[f64]| -> Vec<f64> {
        v.chunks(k)
            .map(|ch| ch.iter().sum::<f64>() / ch.len() as f64)
            .collect()
    };
    let last = |v: &[f64]| -> Vec<f64> { v.chunks(k).map(|ch| ch[ch.len() - 1]).collect() };
    Curve {
        displacement_mm: last(&c.displacement_mm),
        force_n: avg(&c.force_n),
        strain: last(&c.strain),
        stress_mpa: avg(&c.stress_mpa),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_ratio_percentiles_are_nearest_rank() {
        // ratios 1..=20 at strain k / 100; the maximum 20 is at strain 0.2
        let r: Vec<(f64, f64)> = (1..=20).map(|k| (k as f64, k as f64 / 100.0)).collect();
        let s = energy_ratio_stats(&r);
        assert_eq!(s.max, 20.0);
        assert_eq!(s.max_strain, 0.2);
        assert_eq!(s.mean, 10.5);
        assert_eq!(s.p50, 10.0); // ceil(0.5 * 20) = 10th
        assert_eq!(s.p95, 19.0); // ceil(0.95 * 20) = 19th
                                 // a start-up spike in 1 of 40 records moves the maximum, not the 95th percentile
        let mut r: Vec<(f64, f64)> = (0..40).map(|k| (0.01, k as f64)).collect();
        r[0].0 = 300.0;
        let s = energy_ratio_stats(&r);
        assert_eq!((s.max, s.max_strain, s.p95), (300.0, 0.0, 0.01));
        assert_eq!(energy_ratio_stats(&[]).max, 0.0);
    }

    #[test]
    fn the_reported_curve_ends_at_the_failure_record() {
        let c = Curve {
            displacement_mm: vec![0.0, 1.0, 2.0, 3.0, 4.0],
            force_n: vec![0.0, 100.0, 10.0, -40.0, 2.0],
            strain: vec![0.0, 0.1, 0.2, 0.3, 0.4],
            stress_mpa: vec![0.0, 1.0, 0.1, -0.4, 0.02],
        };
        let cut = until_failure(&c, Some(2));
        assert_eq!(cut.force_n, vec![0.0, 100.0, 10.0]);
        assert_eq!(cut.strain, vec![0.0, 0.1, 0.2]);
        assert_eq!(until_failure(&c, None), c);
        assert_eq!(until_failure(&c, Some(99)), c);
    }
}
