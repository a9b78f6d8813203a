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

    /// Largest and mean energy ratio over the first `upto` records (finite values only).
    pub fn energy_ratio(&self, upto: usize) -> (f64, f64) {
        let pre: Vec<f64> = self.ratios[..upto.min(self.ratios.len())]
            .iter()
            .copied()
            .filter(|r| r.is_finite())
            .collect();
        let max = pre.iter().copied().fold(0.0, f64::max);
        let mean = if pre.is_empty() {
            0.0
        } else {
            pre.iter().sum::<f64>() / pre.len() as f64
        };
        (max, mean)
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
