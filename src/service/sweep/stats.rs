//! Aggregates of a sweep: per ensemble group (the cases that differ only in packing seed) the
//! mean, sample standard deviation, min, max and count of every numeric metric and of E0 per
//! fitting window; the paper's Fig. 7 as data: initial modulus against N50 per series, with
//! mean and sd per point, per fitting window, and the shear-lag reference
//! (`analysis::shear_lag`); and the offset/aligned E0 ratio per (adhesion, series, N50), under
//! the default criterion and per window, with the analytic ratio. Beside the shear lag, the
//! plane-stress continuum reference (`analysis::shear_lag::continuum`, calibrated adhesion only,
//! null elsewhere): the limit the DEM converges to under PVB refinement (docs/fidelity.md,
//! section 7), where the membrane shear lag is only a first-order estimate.
//!
//! Sample standard deviation: s = sqrt( sum (x_i - mean)^2 / (n - 1) ), undefined (null) for
//! n < 2. Unfinished or failed cases and non-finite values are left out of every statistic.
//! Ratios: `ratio_of_means` = mean offset E0 / mean aligned E0 over all finished seeds;
//! `ratio_mean` and `ratio_sd` = mean and sample sd of the per-seed ratios E0_offset(s) /
//! E0_aligned(s) over the seeds s finished in both layouts (the same packing seed).

use crate::analysis::shear_lag::continuum::{mtct_continuum, DEFAULT_NY};
use crate::analysis::shear_lag::Reference;
use crate::engine::metrics::MODULUS_WINDOWS_STRAIN;
use crate::input::{Cracks, Plan};
use serde::Serialize;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::sync::Mutex;

/// The plane-stress continuum reference of one MTCT specimen (`analysis::shear_lag::continuum`,
/// `DEFAULT_NY` elements across the interlayer): E0 of both layouts, MPa, and their ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Continuum {
    pub aligned_mpa: f64,
    pub offset_mpa: f64,
    /// offset / aligned.
    pub ratio: f64,
}

/// Plans solved so far (seed and cracks cleared: the reference depends on neither) and their
/// reference. A solve takes about 0.1 s and the results page polls a sweep every few seconds,
/// so each distinct specimen is solved once per process; bounded, oldest dropped first.
static CONTINUUM_CACHE: Mutex<Vec<(Plan, Option<Continuum>)>> = Mutex::new(Vec::new());
const CONTINUUM_CACHE_LEN: usize = 256;

/// The continuum reference of a plan: None for other tests than MTCT, adhesion other than
/// calibrated (shared nodes have no finite continuum limit) and packings without measured
/// constants. Memoised (`CONTINUUM_CACHE`).
pub fn continuum_reference(plan: &Plan) -> Option<Continuum> {
    if plan.test != crate::input::TestKind::Mtct
        || plan.adhesion != crate::input::Adhesion::Calibrated
    {
        return None;
    }
    let mut key = plan.clone();
    key.seed = 0;
    key.cracks = Cracks::Aligned;
    let cached = |c: &Vec<(Plan, Option<Continuum>)>| c.iter().find(|e| e.0 == key).map(|e| e.1);
    if let Some(r) = cached(&CONTINUUM_CACHE.lock().unwrap_or_else(|e| e.into_inner())) {
        return r;
    }
    let r = mtct_continuum(plan, DEFAULT_NY).map(|c| Continuum {
        aligned_mpa: c.aligned_mpa,
        offset_mpa: c.offset_mpa,
        ratio: c.ratio,
    });
    let mut cache = CONTINUUM_CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if cached(&cache).is_none() {
        if cache.len() >= CONTINUUM_CACHE_LEN {
            cache.remove(0);
        }
        cache.push((key, r));
    }
    r
}

/// Mean, spread and range of one quantity over an ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Summary {
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator); None for n < 2.
    pub sd: Option<f64>,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

/// Summary of the finite values, None if there are none.
pub fn summarize(values: &[f64]) -> Option<Summary> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = (n >= 2)
        .then(|| (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt());
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(Summary {
        mean,
        sd,
        min,
        max,
        n,
    })
}

/// One finished-or-not case as the aggregates see it.
pub struct CaseView<'a> {
    pub group: &'a str,
    pub params: &'a Map<String, Value>,
    /// Metrics JSON of a finished case.
    pub metrics: Option<&'a Value>,
    pub seed: u64,
    pub test: &'a str,
    pub n50: f64,
    pub cracks: &'a str,
    pub adhesion: &'a str,
    /// Shear-lag reference of the case's specimen (MTCT with measured packing constants).
    pub shear_lag: Option<Reference>,
    /// Continuum reference of the case's specimen (`continuum_reference`).
    pub continuum: Option<Continuum>,
}

/// E0 of one case per fitting window: (window strain, MPa), from its metrics JSON.
fn window_moduli(metrics: Option<&Value>) -> Vec<(f64, f64)> {
    let Some(Value::Array(rows)) = metrics.map(|m| &m["initial_modulus_by_window"]) else {
        return vec![];
    };
    rows.iter()
        .filter_map(|r| {
            Some((
                r["window_strain"].as_f64()?,
                r["initial_modulus_mpa"].as_f64()?,
            ))
        })
        .filter(|p| p.1.is_finite())
        .collect()
}

/// E0 at `window` (strain) in a case's per-window list.
fn at_window(rows: &[(f64, f64)], window: f64) -> Option<f64> {
    rows.iter()
        .find(|r| (r.0 - window).abs() <= 1e-9 * window)
        .map(|r| r.1)
}

/// Ensemble summary of E0 over one fitting window.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct WindowSummary {
    pub window_strain: f64,
    pub initial_modulus_mpa: Summary,
}

/// An ensemble group: its label, the varied fields other than the seed, and per-metric
/// summaries over its finished cases.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Group {
    pub label: String,
    pub params: Map<String, Value>,
    pub seeds: Vec<u64>,
    /// Cases in the group (finished or not).
    pub cases: usize,
    /// Cases finished (those the summaries are over).
    pub done: usize,
    pub metrics: BTreeMap<String, Summary>,
    /// E0 per fitting window over the finished cases (windows some case reached).
    pub initial_modulus_by_window: Vec<WindowSummary>,
    /// Shear-lag reference of the group's specimen (MTCT with measured packing constants).
    pub shear_lag: Option<Reference>,
    /// Plane-stress continuum reference of the group's specimen, MPa; null for shared nodes,
    /// other tests and packings without measured constants.
    pub continuum: Option<Continuum>,
}

/// Groups in order of first appearance.
pub fn groups(cases: &[CaseView]) -> Vec<Group> {
    /// A group, its metric values by name, and its E0 values per window of the list.
    type Acc = (Group, BTreeMap<String, Vec<f64>>, Vec<Vec<f64>>);
    let mut out: Vec<Acc> = Vec::new();
    for c in cases {
        let k = match out.iter().position(|(g, _, _)| g.label == c.group) {
            Some(k) => k,
            None => {
                let mut params = c.params.clone();
                params.remove("seed");
                out.push((
                    Group {
                        label: c.group.to_string(),
                        params,
                        seeds: vec![],
                        cases: 0,
                        done: 0,
                        metrics: BTreeMap::new(),
                        initial_modulus_by_window: vec![],
                        shear_lag: c.shear_lag,
                        continuum: c.continuum,
                    },
                    BTreeMap::new(),
                    vec![vec![]; MODULUS_WINDOWS_STRAIN.len()],
                ));
                out.len() - 1
            }
        };
        let (g, values, windows) = &mut out[k];
        g.cases += 1;
        g.seeds.push(c.seed);
        if let Some(Value::Object(m)) = c.metrics {
            g.done += 1;
            for (name, v) in m {
                if let Some(x) = v.as_f64() {
                    values.entry(name.clone()).or_default().push(x);
                }
            }
            let rows = window_moduli(c.metrics);
            for (w, acc) in MODULUS_WINDOWS_STRAIN.iter().zip(windows.iter_mut()) {
                acc.extend(at_window(&rows, *w));
            }
        }
    }
    out.into_iter()
        .map(|(mut g, values, windows)| {
            g.metrics = values
                .into_iter()
                .filter_map(|(k, v)| summarize(&v).map(|s| (k, s)))
                .collect();
            g.initial_modulus_by_window = MODULUS_WINDOWS_STRAIN
                .iter()
                .zip(&windows)
                .filter_map(|(&w, v)| {
                    summarize(v).map(|s| WindowSummary {
                        window_strain: w,
                        initial_modulus_mpa: s,
                    })
                })
                .collect();
            g
        })
        .collect()
}

/// Initial modulus against N50 for one series (the paper's Fig. 7): one series per
/// (cracks, adhesion, other varied fields except N50 and seed).
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ModulusCurve {
    pub cracks: String,
    pub adhesion: String,
    /// The series' varied fields other than n50 and seed (`""` when only those vary).
    pub series: String,
    /// Ascending.
    pub n50: Vec<f64>,
    /// Ensemble mean per point (the single value without an ensemble), MPa.
    pub initial_modulus_mpa: Vec<f64>,
    /// Sample standard deviation per point, MPa; null where n < 2.
    pub initial_modulus_sd_mpa: Vec<Option<f64>>,
    /// Finished cases per point.
    pub n: Vec<usize>,
    /// Shear-lag reference per point (this series' layout), MPa; null without measured
    /// packing constants.
    pub shear_lag_mpa: Vec<Option<f64>>,
    /// Plane-stress continuum reference per point (this series' layout), MPa; null for shared
    /// nodes and without measured packing constants.
    pub continuum_mpa: Vec<Option<f64>>,
    /// The same curve with E0 over each fixed fitting window.
    pub by_window: Vec<WindowCurve>,
}

/// E0 against N50 over one fixed fitting window: mean and sd per point (null where no case of
/// the point reached the window, sd null for n < 2).
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct WindowCurve {
    pub window_strain: f64,
    pub initial_modulus_mpa: Vec<Option<f64>>,
    pub initial_modulus_sd_mpa: Vec<Option<f64>>,
}

/// The offset/aligned E0 ratio against N50 for one (adhesion, other varied fields) series, at
/// the N50 values where both layouts have finished cases (statistics: module header).
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ModulusRatio {
    pub adhesion: String,
    pub series: String,
    pub n50: Vec<f64>,
    /// Default criterion: mean offset E0 / mean aligned E0.
    pub ratio_of_means: Vec<f64>,
    /// Mean and sample sd of the per-seed ratios (null without a seed finished in both).
    pub ratio_mean: Vec<Option<f64>>,
    pub ratio_sd: Vec<Option<f64>>,
    /// Seeds finished in both layouts.
    pub pairs: Vec<usize>,
    /// Shear-lag ratio (offset / aligned), null without measured packing constants.
    pub shear_lag_ratio: Vec<Option<f64>>,
    /// Continuum ratio (offset / aligned), null for shared nodes and without measured packing
    /// constants.
    pub continuum_ratio: Vec<Option<f64>>,
    /// The same per fixed fitting window.
    pub by_window: Vec<WindowRatio>,
}

/// The offset/aligned ratio over one fixed fitting window, per N50 of its `ModulusRatio`.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct WindowRatio {
    pub window_strain: f64,
    pub ratio_of_means: Vec<Option<f64>>,
    pub ratio_mean: Vec<Option<f64>>,
    pub ratio_sd: Vec<Option<f64>>,
}

/// One finished MTCT case as the curves see it.
struct Point {
    n50: f64,
    seed: u64,
    e0: f64,
    windows: Vec<(f64, f64)>,
    shear_lag: Option<Reference>,
    continuum: Option<Continuum>,
}

/// MTCT series in order of first appearance: (cracks, adhesion, series text) and the finished
/// cases of each (unfinished cases give a series without points).
fn mtct_series(cases: &[CaseView]) -> Vec<((String, String, String), Vec<Point>)> {
    let mut out: Vec<((String, String, String), Vec<Point>)> = Vec::new();
    for c in cases.iter().filter(|c| c.test == "mtct") {
        let series: Vec<String> = c
            .params
            .iter()
            .filter(|(k, _)| !["n50", "seed", "cracks", "adhesion"].contains(&k.as_str()))
            .map(|(k, v)| format!("{k} {}", super::table::value_text(v)))
            .collect();
        let key = (
            c.cracks.to_string(),
            c.adhesion.to_string(),
            series.join(", "),
        );
        let k = match out.iter().position(|(k, _)| *k == key) {
            Some(k) => k,
            None => {
                out.push((key, vec![]));
                out.len() - 1
            }
        };
        if let Some(e0) = c
            .metrics
            .and_then(|m| m["initial_modulus_mpa"].as_f64())
            .filter(|m| m.is_finite())
        {
            out[k].1.push(Point {
                n50: c.n50,
                seed: c.seed,
                e0,
                windows: window_moduli(c.metrics),
                shear_lag: c.shear_lag,
                continuum: c.continuum,
            });
        }
    }
    for (_, pts) in out.iter_mut() {
        pts.sort_by(|a, b| a.n50.total_cmp(&b.n50));
    }
    out
}

/// The points of `pts` (sorted by N50) grouped by N50.
fn by_n50(pts: &[Point]) -> Vec<(f64, &[Point])> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < pts.len() {
        let j = i + pts[i..].iter().take_while(|p| p.n50 == pts[i].n50).count();
        out.push((pts[i].n50, &pts[i..j]));
        i = j;
    }
    out
}

/// E0 values of `pts` under the default criterion (`None`) or at a window.
fn e0s(pts: &[Point], window: Option<f64>) -> Vec<(u64, f64)> {
    pts.iter()
        .filter_map(|p| match window {
            None => Some((p.seed, p.e0)),
            Some(w) => at_window(&p.windows, w).map(|e| (p.seed, e)),
        })
        .collect()
}

/// Group MTCT cases into one curve per series, series in order of first appearance, points
/// sorted by N50, unfinished cases left out (a series with none has no points).
pub fn modulus_curves(cases: &[CaseView]) -> Vec<ModulusCurve> {
    mtct_series(cases)
        .into_iter()
        .map(|((cracks, adhesion, series), pts)| {
            let groups = by_n50(&pts);
            let mut curve = ModulusCurve {
                shear_lag_mpa: groups
                    .iter()
                    .map(|(_, g)| {
                        let r = g[0].shear_lag?;
                        Some(if cracks == "offset" {
                            r.offset_mpa
                        } else {
                            r.aligned_mpa
                        })
                    })
                    .collect(),
                continuum_mpa: groups
                    .iter()
                    .map(|(_, g)| {
                        let r = g[0].continuum?;
                        Some(if cracks == "offset" {
                            r.offset_mpa
                        } else {
                            r.aligned_mpa
                        })
                    })
                    .collect(),
                cracks,
                adhesion,
                series,
                n50: vec![],
                initial_modulus_mpa: vec![],
                initial_modulus_sd_mpa: vec![],
                n: vec![],
                by_window: vec![],
            };
            for (n50, g) in &groups {
                let v: Vec<f64> = g.iter().map(|p| p.e0).collect();
                let s = summarize(&v).expect("finished points have finite E0");
                curve.n50.push(*n50);
                curve.initial_modulus_mpa.push(s.mean);
                curve.initial_modulus_sd_mpa.push(s.sd);
                curve.n.push(s.n);
            }
            curve.by_window = MODULUS_WINDOWS_STRAIN
                .iter()
                .map(|&w| {
                    let s: Vec<Option<Summary>> = groups
                        .iter()
                        .map(|(_, g)| {
                            let v: Vec<f64> = e0s(g, Some(w)).iter().map(|p| p.1).collect();
                            summarize(&v)
                        })
                        .collect();
                    WindowCurve {
                        window_strain: w,
                        initial_modulus_mpa: s.iter().map(|s| s.as_ref().map(|s| s.mean)).collect(),
                        initial_modulus_sd_mpa: s
                            .iter()
                            .map(|s| s.as_ref().and_then(|s| s.sd))
                            .collect(),
                    }
                })
                .collect();
            curve
        })
        .collect()
}

/// Ratio statistics of aligned and offset E0 values (seed, MPa): (ratio of means, mean and sd
/// of the per-seed ratios, number of pairs).
fn ratio_stats(
    al: &[(u64, f64)],
    of: &[(u64, f64)],
) -> Option<(f64, Option<f64>, Option<f64>, usize)> {
    let mean = |v: &[(u64, f64)]| summarize(&v.iter().map(|p| p.1).collect::<Vec<_>>());
    let (a, o) = (mean(al)?, mean(of)?);
    let per_seed: Vec<f64> = of
        .iter()
        .filter_map(|&(s, e)| al.iter().find(|p| p.0 == s).map(|p| e / p.1))
        .collect();
    let paired = summarize(&per_seed);
    Some((
        o.mean / a.mean,
        paired.as_ref().map(|p| p.mean),
        paired.as_ref().and_then(|p| p.sd),
        paired.map_or(0, |p| p.n),
    ))
}

/// The offset/aligned ratio per (adhesion, series): one entry per series that has both
/// layouts, at the N50 values where both have finished cases; series in order of first
/// appearance of their aligned curve.
pub fn modulus_ratios(cases: &[CaseView]) -> Vec<ModulusRatio> {
    let series = mtct_series(cases);
    let mut out = Vec::new();
    for ((cracks, adhesion, name), al) in &series {
        if cracks != "aligned" {
            continue;
        }
        let Some((_, of)) = series
            .iter()
            .find(|((c, a, n), _)| c == "offset" && a == adhesion && n == name)
        else {
            continue;
        };
        let mut r = ModulusRatio {
            adhesion: adhesion.clone(),
            series: name.clone(),
            n50: vec![],
            ratio_of_means: vec![],
            ratio_mean: vec![],
            ratio_sd: vec![],
            pairs: vec![],
            shear_lag_ratio: vec![],
            continuum_ratio: vec![],
            by_window: MODULUS_WINDOWS_STRAIN
                .iter()
                .map(|&w| WindowRatio {
                    window_strain: w,
                    ratio_of_means: vec![],
                    ratio_mean: vec![],
                    ratio_sd: vec![],
                })
                .collect(),
        };
        let (ga, go) = (by_n50(al), by_n50(of));
        for (n50, pa) in &ga {
            let Some((_, po)) = go.iter().find(|(n, _)| n == n50) else {
                continue;
            };
            let Some((rm, mean, sd, pairs)) = ratio_stats(&e0s(pa, None), &e0s(po, None)) else {
                continue;
            };
            r.n50.push(*n50);
            r.ratio_of_means.push(rm);
            r.ratio_mean.push(mean);
            r.ratio_sd.push(sd);
            r.pairs.push(pairs);
            r.shear_lag_ratio.push(pa[0].shear_lag.map(|s| s.ratio));
            r.continuum_ratio.push(pa[0].continuum.map(|s| s.ratio));
            for w in r.by_window.iter_mut() {
                let st = ratio_stats(
                    &e0s(pa, Some(w.window_strain)),
                    &e0s(po, Some(w.window_strain)),
                );
                w.ratio_of_means.push(st.map(|s| s.0));
                w.ratio_mean.push(st.and_then(|s| s.1));
                w.ratio_sd.push(st.and_then(|s| s.2));
            }
        }
        out.push(r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn summary_is_the_sample_statistics() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sample sd sqrt(32/7)
        let s = summarize(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN]).unwrap();
        assert_eq!((s.mean, s.min, s.max, s.n), (5.0, 2.0, 9.0, 8));
        assert!((s.sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        let one = summarize(&[3.5]).unwrap();
        assert_eq!((one.mean, one.sd, one.n), (3.5, None, 1));
        assert!(summarize(&[f64::INFINITY]).is_none());
    }

    fn view<'a>(
        group: &'a str,
        params: &'a Map<String, Value>,
        metrics: Option<&'a Value>,
        n50: f64,
        cracks: &'a str,
    ) -> CaseView<'a> {
        CaseView {
            group,
            params,
            metrics,
            seed: params.get("seed").and_then(Value::as_u64).unwrap_or(1),
            test: "mtct",
            n50,
            cracks,
            adhesion: "calibrated",
            shear_lag: None,
            continuum: None,
        }
    }

    #[test]
    fn groups_and_curves_aggregate_seed_ensembles() {
        let p = |n50: f64, seed: u64| {
            json!({"n50": n50, "seed": seed})
                .as_object()
                .unwrap()
                .clone()
        };
        let (p1, p2, p3, p4) = (p(10.0, 1), p(10.0, 2), p(45.0, 1), p(45.0, 2));
        let (m1, m2, m3) = (
            json!({"initial_modulus_mpa": 100.0, "failure_mode": "none"}),
            json!({"initial_modulus_mpa": 120.0, "failure_mode": "none"}),
            json!({"initial_modulus_mpa": 50.0}),
        );
        let cases = [
            view("n50 10", &p1, Some(&m1), 10.0, "aligned"),
            view("n50 10", &p2, Some(&m2), 10.0, "aligned"),
            view("n50 45", &p3, Some(&m3), 45.0, "aligned"),
            view("n50 45", &p4, None, 45.0, "aligned"),
        ];
        let g = groups(&cases);
        assert_eq!(g.len(), 2);
        assert_eq!(
            (g[0].cases, g[0].done, g[0].seeds.clone()),
            (2, 2, vec![1, 2])
        );
        assert!(!g[0].params.contains_key("seed"));
        let m = &g[0].metrics["initial_modulus_mpa"];
        assert_eq!((m.mean, m.min, m.max, m.n), (110.0, 100.0, 120.0, 2));
        assert!((m.sd.unwrap() - 200f64.sqrt()).abs() < 1e-12);
        assert!(!g[0].metrics.contains_key("failure_mode"), "only numbers");
        assert_eq!(g[1].metrics["initial_modulus_mpa"].n, 1);

        let c = modulus_curves(&cases);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].n50, [10.0, 45.0]);
        assert_eq!(c[0].initial_modulus_mpa, [110.0, 50.0]);
        assert_eq!(c[0].n, [2, 1]);
        assert_eq!(c[0].initial_modulus_sd_mpa[1], None);
        assert_eq!(c[0].series, "");
    }

    /// Metrics JSON with a default E0 and E0 per window.
    fn with_windows(e0: f64, windows: &[(f64, f64)]) -> Value {
        let rows: Vec<Value> = windows
            .iter()
            .map(|(w, e)| json!({"window_strain": w, "initial_modulus_mpa": e}))
            .collect();
        json!({"initial_modulus_mpa": e0, "initial_modulus_by_window": rows})
    }

    #[test]
    fn ratios_per_window_are_the_seed_ensemble_statistics() {
        let p = |seed: u64| {
            json!({"n50": 10, "seed": seed})
                .as_object()
                .unwrap()
                .clone()
        };
        let (p1, p2, p3) = (p(1), p(2), p(3));
        // aligned 100 / 200 (seeds 1, 2) at 0.01, 50 / 100 at 0.06; offset 300 / 500 and
        // 200 / 300; seed 3 only offset (no pair), and it did not reach 0.06
        let a1 = with_windows(110.0, &[(0.01, 100.0), (0.06, 50.0)]);
        let a2 = with_windows(190.0, &[(0.01, 200.0), (0.06, 100.0)]);
        let o1 = with_windows(330.0, &[(0.01, 300.0), (0.06, 200.0)]);
        let o2 = with_windows(570.0, &[(0.01, 500.0), (0.06, 300.0)]);
        let o3 = with_windows(400.0, &[(0.01, 400.0)]);
        let reference = Reference {
            aligned_mpa: 60.0,
            offset_mpa: 210.0,
            ratio: 3.5,
            pvb_young_mpa: 4.7,
            pvb_shear_mpa: 1.8,
            rigid_glass: true,
        };
        let mut cases = vec![
            view("al", &p1, Some(&a1), 10.0, "aligned"),
            view("al", &p2, Some(&a2), 10.0, "aligned"),
            view("of", &p1, Some(&o1), 10.0, "offset"),
            view("of", &p2, Some(&o2), 10.0, "offset"),
            view("of", &p3, Some(&o3), 10.0, "offset"),
        ];
        let continuum = Continuum {
            aligned_mpa: 90.0,
            offset_mpa: 225.0,
            ratio: 2.5,
        };
        for c in cases.iter_mut() {
            c.shear_lag = Some(reference);
            c.continuum = Some(continuum);
        }
        let r = modulus_ratios(&cases);
        assert_eq!(r.len(), 1);
        let r = &r[0];
        assert_eq!((r.n50.clone(), r.pairs.clone()), (vec![10.0], vec![2]));
        // default criterion: means 150 and 433.3; per-seed ratios 3 and 3
        assert!((r.ratio_of_means[0] - (1300.0 / 3.0) / 150.0).abs() < 1e-12);
        assert_eq!((r.ratio_mean[0], r.ratio_sd[0]), (Some(3.0), Some(0.0)));
        assert_eq!(r.shear_lag_ratio[0], Some(3.5));
        assert_eq!(r.continuum_ratio[0], Some(2.5));
        let w = |x: f64| r.by_window.iter().find(|w| w.window_strain == x).unwrap();
        // 0.01: means 150 / 400; per-seed 3 and 2.5 -> mean 2.75, sd sqrt(0.125)
        assert!((w(0.01).ratio_of_means[0].unwrap() - 400.0 / 150.0).abs() < 1e-12);
        assert!((w(0.01).ratio_mean[0].unwrap() - 2.75).abs() < 1e-12);
        assert!((w(0.01).ratio_sd[0].unwrap() - 0.125f64.sqrt()).abs() < 1e-12);
        // 0.06: seed 3 has no value; per-seed 4 and 3
        assert!((w(0.06).ratio_of_means[0].unwrap() - 250.0 / 75.0).abs() < 1e-12);
        assert!((w(0.06).ratio_mean[0].unwrap() - 3.5).abs() < 1e-12);
        // a window no case reached has no ratio
        assert_eq!(w(0.03).ratio_of_means[0], None);

        let c = modulus_curves(&cases);
        assert_eq!(c[0].shear_lag_mpa, [Some(60.0)]);
        assert_eq!(c[1].shear_lag_mpa, [Some(210.0)]);
        assert_eq!(c[0].continuum_mpa, [Some(90.0)]);
        assert_eq!(c[1].continuum_mpa, [Some(225.0)]);
        let cw = c[1]
            .by_window
            .iter()
            .find(|w| w.window_strain == 0.06)
            .unwrap();
        assert_eq!(cw.initial_modulus_mpa, [Some(250.0)]);
        assert!((cw.initial_modulus_sd_mpa[0].unwrap() - 50f64.sqrt() * 10.0).abs() < 1e-9);
        let g = groups(&cases);
        let gw = &g[1].initial_modulus_by_window;
        assert_eq!(gw.len(), 2);
        assert_eq!(
            (gw[0].window_strain, gw[0].initial_modulus_mpa.n),
            (0.01, 3)
        );
        assert_eq!(gw[0].initial_modulus_mpa.mean, 400.0);
        assert_eq!(gw[1].initial_modulus_mpa.n, 2);
        assert_eq!(g[0].shear_lag, Some(reference));
        assert_eq!(g[0].continuum, Some(continuum));
        assert!(!g[0].metrics.contains_key("initial_modulus_by_window"));
    }

    #[test]
    fn continuum_reference_is_the_analysis_solve_for_calibrated_mtct_only() {
        let plan = |v: Value| crate::input::parse_spec(&v).unwrap();
        let spec = |adhesion: &str, seed: u64, cracks: &str| {
            json!({"test": "mtct", "n50": 10, "cracks": cracks, "adhesion": adhesion,
                   "seed": seed, "resolution": "coarse"})
        };
        let p = plan(spec("calibrated", 1, "aligned"));
        let want = mtct_continuum(&p, DEFAULT_NY).unwrap();
        let got = continuum_reference(&p).unwrap();
        assert_eq!(
            (got.aligned_mpa, got.offset_mpa, got.ratio),
            (want.aligned_mpa, want.offset_mpa, want.ratio)
        );
        // seed and layout do not enter the reference: the cached value serves both
        assert_eq!(
            continuum_reference(&plan(spec("calibrated", 7, "offset"))),
            Some(got)
        );
        assert_eq!(
            continuum_reference(&plan(spec("shared_nodes", 1, "aligned"))),
            None
        );
        let tct = plan(json!({"test": "tct", "resolution": "coarse"}));
        assert_eq!(continuum_reference(&tct), None);
    }

    #[test]
    fn curves_split_by_cracks_and_other_fields_and_skip_unfinished() {
        let a = json!({"n50": 10, "pvb.kratio": 3})
            .as_object()
            .unwrap()
            .clone();
        let b = json!({"n50": 10, "pvb.kratio": 14})
            .as_object()
            .unwrap()
            .clone();
        let m = json!({"initial_modulus_mpa": 1.0});
        let cases = [
            view("a", &a, Some(&m), 10.0, "aligned"),
            view("b", &b, Some(&m), 10.0, "aligned"),
            view("c", &a, None, 10.0, "offset"),
        ];
        let c = modulus_curves(&cases);
        assert_eq!(c.len(), 3);
        assert_eq!(c[0].series, "pvb.kratio 3");
        assert_eq!(c[1].series, "pvb.kratio 14");
        assert!(c[2].n50.is_empty());
    }
}
