//! Model-form uncertainty: a model prediction under a measurement's conditions is an ensemble over
//! packing seeds. Each seed is its own plan (and so its own cached simulation); the prediction is
//! the member mean on the measured points and its uncertainty the members' sample standard
//! deviation, the specimen-to-specimen scatter of the model (packing, which bonds break first).
//! That is the scatter a real specimen has around the model, so it enters the combined
//! uncertainty in full, not divided by sqrt(members) as a standard error of the mean would be.
//!
//! With 3 seeds the per-point sample sd has only 2 degrees of freedom, so on a curve it is
//! smoothed by a running rms over [`SD_WINDOW`] points on either side (the scatter varies slowly
//! along a curve). The members' spread is mostly one smooth mode (a stiffer or softer packing),
//! so smoothing does not add degrees of freedom: the spread of m members is uncertain by a factor
//! chi^2_{m-1}. The prediction therefore uses the spread at its one-sided 95 % upper confidence
//! limit, s_up = s sqrt((m - 1) / chi^2_{m-1}(0.05)) (x4.4 for 3 seeds, x2.0 for 6, x1.5 for 16):
//! with few seeds the model claims less, not more. (With the plain sample sd, two coarse MTCT
//! control studies on other seeds had a baseline reduced chi^2 of 1.9 and 7.4.)
//!
//! A diagnosis has more members of the *baseline* than the ensemble: the control specimens of
//! its null (`null.rs`) are the baseline on J further packing seeds. [`pooled_sd`] estimates the
//! spread from all m + J members (m + J - 1 degrees of freedom, so the upper limit is x1.6 for
//! 3 + 8 members instead of x4.4), which the diagnosis holds fixed for every candidate.

use super::compare::{self, Simulate};
use super::measurement::{MeasuredKind, Measurement};
use super::stats;
use crate::engine::result::RunResult;
use crate::input::{EffectSpec, Plan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Packing seeds per prediction unless the study says otherwise.
pub const DEFAULT_SEEDS: usize = 3;
/// Largest ensemble a request may ask for (cost guard: every seed is a full simulation).
pub const MAX_SEEDS: usize = 16;
/// Points on either side of the running rms that smooths the ensemble spread of a curve.
pub const SD_WINDOW: usize = 3;

/// How a prediction is made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct EnsembleOptions {
    /// Packing seeds per prediction (1..=MAX_SEEDS; default 3).
    pub seeds: usize,
    /// First packing seed of the model ensemble (seeds first_seed, first_seed + 1, ...; default 1,
    /// the engine's default seed).
    pub first_seed: u64,
}

impl Default for EnsembleOptions {
    fn default() -> Self {
        EnsembleOptions {
            seeds: DEFAULT_SEEDS,
            first_seed: 1,
        }
    }
}

impl EnsembleOptions {
    /// Check the options; the error names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.seeds == 0 || self.seeds > MAX_SEEDS {
            return Err((
                "seeds".into(),
                format!(
                    "must be between 1 and {MAX_SEEDS} packing seeds per prediction, got {}",
                    self.seeds
                ),
            ));
        }
        Ok(())
    }
    pub fn seed_list(&self) -> Vec<u64> {
        (0..self.seeds as u64)
            .map(|k| self.first_seed.wrapping_add(k))
            .collect()
    }
}

/// Every plan of an ensemble prediction: (measurement, seed index, row, plan).
pub fn plans(
    effects: &[EffectSpec],
    ms: &[Measurement],
    seeds: &[u64],
) -> Result<Vec<(usize, usize, usize, Plan)>, String> {
    let base = compare::plans(effects, ms)?;
    let mut out = Vec::with_capacity(base.len() * seeds.len());
    for (si, &s) in seeds.iter().enumerate() {
        for (i, row, p) in &base {
            let mut p = p.clone();
            p.seed = s;
            out.push((*i, si, *row, p));
        }
    }
    Ok(out)
}

/// Member runs per measurement: `[measurement][seed][row]`.
pub type Members = Vec<Vec<Vec<RunResult>>>;

/// Run every member of the ensembles of all measurements, in parallel.
pub fn run_all(
    effects: &[EffectSpec],
    ms: &[Measurement],
    seeds: &[u64],
    simulate: &Simulate,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Members, String> {
    let ps = plans(effects, ms, seeds)?;
    let total = ps.len();
    let done = AtomicUsize::new(0);
    let results: Vec<Result<RunResult, String>> = ps
        .par_iter()
        .map(|(_, _, _, p)| {
            let r = simulate(p);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            r
        })
        .collect();
    let mut out: Members = ms.iter().map(|_| vec![Vec::new(); seeds.len()]).collect();
    for ((i, si, row, _), r) in ps.iter().zip(results) {
        out[*i][*si].push(r.map_err(|e| {
            format!(
                "simulation for measurement `{}` row {} seed {} failed: {e}",
                ms[*i].name,
                row + 1,
                seeds[*si]
            )
        })?);
    }
    Ok(out)
}

/// The ensemble prediction for one measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelStats {
    /// Member mean on the measured points.
    pub mean: Vec<f64>,
    /// Members' spread on the measured points: sample sd smoothed along a curve, at its 95 % upper
    /// confidence limit (0 for one member).
    pub sd: Vec<f64>,
    /// Mean whole curve (on the first member's abscissae) for overlays.
    pub curve_x: Vec<f64>,
    pub curve_y: Vec<f64>,
    /// Largest step count of the members.
    pub steps: u64,
    /// Each member's values on the measured points (`[seed][point]`; for pooling spreads).
    #[serde(default, skip)]
    pub members: Vec<Vec<f64>>,
}

/// Mean and spread of the members (`members[seed][row]`).
pub fn model_stats(m: &Measurement, members: &[Vec<RunResult>]) -> Result<ModelStats, String> {
    if members.is_empty() {
        return Err(format!("measurement `{}`: no model runs", m.name));
    }
    let vals = members
        .iter()
        .map(|r| compare::model_values(m, r))
        .collect::<Result<Vec<_>, _>>()?;
    let k = vals.len() as f64;
    let n = m.y.len();
    let mean: Vec<f64> = (0..n)
        .map(|j| vals.iter().map(|v| v.0[j]).sum::<f64>() / k)
        .collect();
    let member_values: Vec<Vec<f64>> = vals.iter().map(|v| v.0.clone()).collect();
    let sd = spread(m, &member_values);
    let (cx, cy) = (vals[0].1.clone(), &vals[0].2);
    let curve_y = if m.kind == MeasuredKind::Curve {
        (0..cx.len())
            .map(|j| {
                let x = cx[j];
                let own = cy[j];
                let others: f64 = members[1..].iter().map(|r| curve_at(m, &r[0], x)).sum();
                (own + others) / k
            })
            .collect()
    } else {
        vec![]
    };
    let steps = members
        .iter()
        .flatten()
        .map(|r| r.diagnostics.steps)
        .max()
        .unwrap_or(0);
    Ok(ModelStats {
        mean,
        sd,
        curve_x: cx,
        curve_y,
        steps,
        members: member_values,
    })
}

/// The members' spread on the measured points (`values[member][point]`): per-point sample sd,
/// smoothed along a curve, at its one-sided 95 % upper confidence limit for the member count.
pub fn spread(m: &Measurement, values: &[Vec<f64>]) -> Vec<f64> {
    let n = m.y.len();
    let raw: Vec<f64> = (0..n)
        .map(|j| stats::sample_sd(&values.iter().map(|v| v[j]).collect::<Vec<_>>()))
        .collect();
    let up = spread_factor(values.len());
    let sd = if m.kind == MeasuredKind::Curve {
        smooth_rms(&raw, SD_WINDOW)
    } else {
        raw
    };
    sd.into_iter().map(|s| s * up).collect()
}

/// The spread of the baseline pooled over several sets of its members (the model ensemble and
/// the diagnosis's control specimens, each a set of packing seeds): the sample sd of all members
/// around their common mean, at the upper confidence limit of their total count. All sets must
/// be of the same physics; their means differ only by the packing.
pub fn pooled_sd(m: &Measurement, sets: &[&ModelStats]) -> Vec<f64> {
    let all: Vec<Vec<f64>> = sets
        .iter()
        .flat_map(|s| s.members.iter().cloned())
        .collect();
    spread(m, &all)
}

fn curve_at(m: &Measurement, r: &RunResult, x: f64) -> f64 {
    let one = Measurement {
        x: vec![x],
        y: vec![0.0],
        sd: vec![1.0],
        ..m.clone()
    };
    compare::model_values(&one, std::slice::from_ref(r))
        .map(|v| v.0[0])
        .unwrap_or(f64::NAN)
}

/// Factor from the sample sd of `m` members to its one-sided 95 % upper confidence limit,
/// sqrt((m - 1) / chi^2_{m-1}(0.05)); 1 for a single member (no spread known).
pub fn spread_factor(m: usize) -> f64 {
    if m < 2 {
        return 1.0;
    }
    let dof = (m - 1) as f64;
    (dof / stats::quantile(0.05, |x| stats::chi2_cdf(x, dof))).sqrt()
}

/// Running rms over `w` points on either side.
fn smooth_rms(v: &[f64], w: usize) -> Vec<f64> {
    (0..v.len())
        .map(|j| {
            let (a, b) = (j.saturating_sub(w), (j + w + 1).min(v.len()));
            (v[a..b].iter().map(|x| x * x).sum::<f64>() / (b - a) as f64).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_checked_and_seeds_follow_the_first() {
        assert!(EnsembleOptions::default().validate().is_ok());
        let zero = EnsembleOptions {
            seeds: 0,
            first_seed: 1,
        };
        assert_eq!(zero.validate().unwrap_err().0, "seeds");
        let big = EnsembleOptions {
            seeds: MAX_SEEDS + 1,
            first_seed: 1,
        };
        assert!(big.validate().is_err());
        assert_eq!(EnsembleOptions::default().seed_list(), vec![1, 2, 3]);
        assert_eq!(smooth_rms(&[0.0, 3.0, 4.0], 1)[1], (25.0f64 / 3.0).sqrt());
        // chi^2_2(0.05) = 0.1026: sqrt(2 / 0.1026) = 4.41
        assert!(
            (spread_factor(3) - 4.415).abs() < 0.01,
            "{}",
            spread_factor(3)
        );
        assert_eq!(spread_factor(1), 1.0);
    }

    #[test]
    fn pooled_spread_uses_every_member_at_their_confidence_limit() {
        let m = crate::analysis::measurement::test_curve(
            "m",
            &serde_json::json!({"test": "mtct", "n50": 20}),
        );
        let st = |vals: &[f64]| ModelStats {
            mean: vec![0.0; 3],
            sd: vec![0.0; 3],
            curve_x: vec![],
            curve_y: vec![],
            steps: 0,
            members: vals.iter().map(|&v| vec![v; 3]).collect(),
        };
        // members 0..10 (3 in the ensemble, 8 controls): sample variance 110 / 10 = 11;
        // chi^2_10(0.05) = 3.9403: the upper limit is x sqrt(10 / 3.9403) = x1.593
        let (ens, ctl) = (
            st(&[0.0, 1.0, 2.0]),
            st(&[3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]),
        );
        let sd = pooled_sd(&m, &[&ens, &ctl]);
        let want = 11f64.sqrt() * (10.0 / 3.9403f64).sqrt();
        assert!(
            sd.iter().all(|s| (s - want).abs() < 1e-3 * want),
            "{sd:?} {want}"
        );
        assert!(
            (spread_factor(11) - 1.593).abs() < 0.002,
            "{}",
            spread_factor(11)
        );
    }
}
