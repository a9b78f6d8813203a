//! Compare a model (a set of enabled effects) with measurements: run the engine under each
//! measurement's conditions, evaluate the model on the measured points, and report the misfit.
//!
//! Per measurement: residual r_i = y_meas,i - y_model,i on the measured points (model curve
//! linearly interpolated), RMSE = sqrt(mean r^2), normalised error = RMSE / rms(y_meas),
//! chi^2 = sum (r_i / sd_i)^2 with the measurement's uncertainty, reduced chi^2 = chi^2 / n
//! (about 1 when the model fits within the noise). Overall: chi^2 and n summed, the normalised
//! error averaged over measurements (each measurement weighs the same), and the noise level on the
//! same scale (rms(sd) / rms(y), averaged) so "error at noise level" can be read off directly.
//!
//! Where it fails: each curve is split into regimes by the measured force relative to its peak
//! (our definitions, documented in the README): `initial_stiffness` until the measured value first
//! reaches 40 % of its peak; `delamination_onset` until it first reaches 90 % of its peak (the knee
//! where interface bonds start to break and the slope falls); `plateau` from there to failure or
//! the end; `failure` after the force has fallen below 20 % of the peak for good (the criterion of
//! `metrics::failure_index`). For a table the regime is the metric's (initial modulus -> initial
//! stiffness, plateau -> plateau, peak -> delamination onset, failure strain -> failure). A regime
//! or a condition (N50, cracks, adhesion, temperature) *fails* when the rms of r/sd over its points
//! exceeds [`FAIL_RMS_SIGMA`]: the residuals are systematically beyond the uncertainty (pure
//! noise gives about 1).
//!
//! Model-form uncertainty: the model under a measurement's conditions is an ensemble over packing
//! seeds (`ensemble.rs`, default 3); the model value is the ensemble mean and the per-point
//! uncertainty sd_i = sqrt(sd_meas,i^2 + sd_model,i^2) combines the measurement's with the
//! ensemble's specimen-to-specimen spread (the sample sd of the members, not the standard error of
//! the mean: a real specimen is one more draw, not the mean). chi^2 uses the combined sd.
//! Correlated residuals: neighbouring curve points are not independent, so every measurement also
//! reports n_eff = n (1 - rho) / (1 + rho) from the lag-1 autocorrelation rho of its normalised
//! residuals (`stats.rs`); the diagnosis's tests use n_eff, not n.
//!
//! Pure: simulations go through the caller's `simulate` closure (the service passes one that
//! uses its cache); independent runs are made in parallel with rayon.

use super::ensemble::{self, EnsembleOptions, ModelStats};
use super::measurement::{MeasuredKind, Measurement};
use super::stats;
use crate::analysis::metrics;
use crate::engine::result::{FailureMode, RunResult};
use crate::input::{EffectSpec, Plan};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A regime or condition fails when rms(r / sd) over its points exceeds this.
pub const FAIL_RMS_SIGMA: f64 = 2.0;

/// The simulate closure the analysis runs through.
pub type Simulate<'a> = dyn Fn(&Plan) -> Result<RunResult, String> + Sync + 'a;

/// Statistics of one group of residuals (a regime, a condition).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct GroupStats {
    pub points: usize,
    /// Mean residual (measurement - model): > 0 means the model under-predicts.
    pub mean_residual: f64,
    pub rms_residual: f64,
    /// rms of residual / uncertainty (about 1 for pure noise).
    pub rms_sigma: f64,
    /// Share of points with |residual| > uncertainty.
    pub fraction_outside: f64,
    pub fails: bool,
}

/// One regime of one measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct RegimeStats {
    pub regime: String,
    /// Range of the abscissa the regime covers.
    pub x_from: f64,
    pub x_to: f64,
    #[serde(flatten)]
    pub stats: GroupStats,
}

/// The comparison of one measurement with the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct MeasurementComparison {
    /// Index of the measurement in the request (the service adds its id).
    pub index: usize,
    pub id: Option<i64>,
    pub name: String,
    pub conditions: String,
    pub x_name: String,
    pub y_name: String,
    pub x: Vec<f64>,
    pub measured: Vec<f64>,
    pub model: Vec<f64>,
    pub residual: Vec<f64>,
    /// Combined per-point uncertainty sqrt(sd_measured^2 + model_sd^2) used in chi^2.
    pub sd: Vec<f64>,
    /// The measurement's own uncertainty.
    #[serde(default)]
    pub sd_measured: Vec<f64>,
    /// The model ensemble's specimen-to-specimen spread (sample sd over seeds; 0 for one seed).
    #[serde(default)]
    pub model_sd: Vec<f64>,
    /// Effective number of independent points (lag-1 autocorrelation of r / sd).
    #[serde(default)]
    pub n_eff: f64,
    /// The model's whole curve (x, y in the measurement's quantities) for overlays.
    pub model_curve_x: Vec<f64>,
    pub model_curve_y: Vec<f64>,
    pub rmse: f64,
    pub normalised_error: f64,
    pub noise_level: f64,
    pub chi2: f64,
    pub n: usize,
    pub reduced_chi2: f64,
    pub regimes: Vec<RegimeStats>,
    pub summary: String,
}

/// One condition group (all points measured under one N50 / cracks / adhesion / temperature).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ConditionStats {
    pub conditions: String,
    #[serde(flatten)]
    pub stats: GroupStats,
}

/// Where the model fails, over all measurements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct WhereItFails {
    pub regimes: Vec<RegimeStats>,
    pub conditions: Vec<ConditionStats>,
    /// The findings in words, worst first.
    pub words: Vec<String>,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Comparison {
    pub effects: Vec<EffectSpec>,
    pub chi2: f64,
    pub n: usize,
    /// Sum of the measurements' effective numbers of independent points.
    #[serde(default)]
    pub n_eff: f64,
    /// Packing seeds of the model ensemble.
    #[serde(default)]
    pub seeds: Vec<u64>,
    pub reduced_chi2: f64,
    /// Mean over measurements of RMSE / rms(measured).
    pub normalised_error: f64,
    /// Mean over measurements of rms(uncertainty) / rms(measured): the error a perfect model leaves.
    pub noise_level: f64,
    pub measurements: Vec<MeasurementComparison>,
    pub where_it_fails: WhereItFails,
    pub verdict: String,
}

/// Linear interpolation of (xs, ys) at x; beyond the model's end the last value holds unless the
/// specimen failed (then the force is zero); before the start the first value holds.
fn interp(xs: &[f64], ys: &[f64], x: f64, failed: bool) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[xs.len() - 1] {
        return if failed && x > xs[xs.len() - 1] * 1.000001 {
            0.0
        } else {
            ys[ys.len() - 1]
        };
    }
    let k = xs.partition_point(|&v| v <= x).max(1);
    let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
    if x1 > x0 {
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    } else {
        y0
    }
}

/// The model on the measured points, and its whole curve (x, y) for overlays.
pub(crate) type ModelValues = (Vec<f64>, Vec<f64>, Vec<f64>);

/// Residuals and uncertainties pooled per regime.
type Pool = (Vec<f64>, Vec<f64>, f64, f64);

/// The model's values for one measurement from its run results (one per row for a table).
pub(crate) fn model_values(m: &Measurement, runs: &[RunResult]) -> Result<ModelValues, String> {
    match m.kind {
        MeasuredKind::Curve => {
            let r = &runs[0];
            let xs = match m.x_name.as_str() {
                "strain" => &r.curve.strain,
                _ => &r.curve.displacement_mm,
            };
            let ys = match m.y_name.as_str() {
                "stress_mpa" => &r.curve.stress_mpa,
                _ => &r.curve.force_n,
            };
            let failed = r.metrics.failure_mode == FailureMode::InterlayerTearing;
            let model = m.x.iter().map(|&x| interp(xs, ys, x, failed)).collect();
            Ok((model, xs.clone(), ys.clone()))
        }
        MeasuredKind::Table => {
            let mut v = Vec::with_capacity(runs.len());
            for (row, r) in runs.iter().enumerate() {
                let mt = &r.metrics;
                let val = match m.y_name.as_str() {
                    "initial_modulus_mpa" => Some(mt.initial_modulus_mpa),
                    "peak_stress_mpa" => Some(mt.peak_stress_mpa),
                    "peak_force_n" => Some(mt.peak_force_n),
                    "peak_strain" => Some(mt.peak_strain),
                    "plateau_stress_mpa" => mt.plateau_stress_mpa,
                    "plateau_force_n" => mt.plateau_force_n,
                    "failure_strain" => mt.failure_strain,
                    "debonded_length_mm" => Some(r.debonded_length_mm),
                    other => return Err(format!("unknown metric `{other}`")),
                };
                // a metric the model does not produce (no plateau, no failure) counts as 0 so
                // the misfit shows up rather than silently dropping the row
                let _ = row;
                v.push(val.unwrap_or(0.0));
            }
            Ok((v, m.x.clone(), vec![]))
        }
    }
}

fn group(res: &[f64], sd: &[f64], idx: &[usize]) -> GroupStats {
    let n = idx.len();
    if n == 0 {
        return GroupStats {
            points: 0,
            mean_residual: 0.0,
            rms_residual: 0.0,
            rms_sigma: 0.0,
            fraction_outside: 0.0,
            fails: false,
        };
    }
    let nf = n as f64;
    let mean = idx.iter().map(|&k| res[k]).sum::<f64>() / nf;
    let rms = (idx.iter().map(|&k| res[k] * res[k]).sum::<f64>() / nf).sqrt();
    let rs = (idx.iter().map(|&k| (res[k] / sd[k]).powi(2)).sum::<f64>() / nf).sqrt();
    let out = idx.iter().filter(|&&k| res[k].abs() > sd[k]).count() as f64 / nf;
    GroupStats {
        points: n,
        mean_residual: mean,
        rms_residual: rms,
        rms_sigma: rs,
        fraction_outside: out,
        fails: rs > FAIL_RMS_SIGMA,
    }
}

/// Regime of each point of a measurement (see the module header).
pub fn regimes_of(m: &Measurement) -> Vec<&'static str> {
    match m.kind {
        MeasuredKind::Table => {
            let r = match m.y_name.as_str() {
                "initial_modulus_mpa" => "initial_stiffness",
                "plateau_stress_mpa" | "plateau_force_n" | "debonded_length_mm" => "plateau",
                "failure_strain" => "failure",
                _ => "delamination_onset",
            };
            vec![r; m.x.len()]
        }
        MeasuredKind::Curve => {
            let peak = m.y.iter().cloned().fold(f64::MIN, f64::max);
            let fail = metrics::failure_index(&m.y);
            let first = |frac: f64| {
                m.y.iter()
                    .position(|&v| v >= frac * peak)
                    .unwrap_or(m.y.len())
            };
            let (a, b) = (first(0.4), first(0.9));
            (0..m.y.len())
                .map(|k| {
                    if fail.is_some_and(|f| k >= f) {
                        "failure"
                    } else if k < a {
                        "initial_stiffness"
                    } else if k < b {
                        "delamination_onset"
                    } else {
                        "plateau"
                    }
                })
                .collect()
        }
    }
}

const REGIMES: [&str; 4] = [
    "initial_stiffness",
    "delamination_onset",
    "plateau",
    "failure",
];

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt()
    }
}

fn words_for(what: &str, y_name: &str, s: &GroupStats) -> String {
    let dir = if s.mean_residual > 0.0 {
        "under-predicts"
    } else {
        "over-predicts"
    };
    format!(
        "{what}: the model {dir} {y_name} by {} on average (rms {}, {:.1} x the uncertainty; {:.0} % of {} points outside it)",
        fmt_sig(s.mean_residual.abs()),
        fmt_sig(s.rms_residual),
        s.rms_sigma,
        100.0 * s.fraction_outside,
        s.points
    )
}

fn fmt_sig(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        let d = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.d$}")
    }
}

/// Every plan a comparison needs, in order: (measurement index, row, plan).
pub fn plans(
    effects: &[EffectSpec],
    ms: &[Measurement],
) -> Result<Vec<(usize, usize, Plan)>, String> {
    let mut out = vec![];
    for (i, m) in ms.iter().enumerate() {
        for row in 0..m.rows() {
            let p = m.plan(effects, row).map_err(|e| {
                format!(
                    "measurement `{}` row {}: {}: {}",
                    m.name,
                    row + 1,
                    e.field,
                    e.message
                )
            })?;
            out.push((i, row, p));
        }
    }
    Ok(out)
}

/// Run a model under each measurement's conditions and compare, with the default ensemble
/// ([`ensemble::DEFAULT_SEEDS`] packing seeds). `ids` optionally labels the measurements (the
/// service's ids); `progress(done, total)` is called after each simulation.
pub fn compare(
    effects: &[EffectSpec],
    ms: &[Measurement],
    ids: Option<&[i64]>,
    simulate: &Simulate,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Comparison, String> {
    compare_ensemble(
        effects,
        ms,
        ids,
        &EnsembleOptions::default(),
        simulate,
        progress,
    )
}

/// [`compare`] with a chosen ensemble (seeds per prediction).
pub fn compare_ensemble(
    effects: &[EffectSpec],
    ms: &[Measurement],
    ids: Option<&[i64]>,
    ens: &EnsembleOptions,
    simulate: &Simulate,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Comparison, String> {
    if ms.is_empty() {
        return Err("no measurements to compare with".into());
    }
    ens.validate().map_err(|(f, m)| format!("{f}: {m}"))?;
    let seeds = ens.seed_list();
    let runs = ensemble::run_all(effects, ms, &seeds, simulate, progress)?;
    let st = ms
        .iter()
        .zip(&runs)
        .map(|(m, r)| ensemble::model_stats(m, r))
        .collect::<Result<Vec<_>, _>>()?;
    let mut c = evaluate_stats(effects, ms, ids, &st, None)?;
    c.seeds = seeds;
    Ok(c)
}

/// Compare given run results (one list per measurement, one result per row; a single model
/// specimen, so no model spread) with the measurements.
pub fn evaluate(
    effects: &[EffectSpec],
    ms: &[Measurement],
    ids: Option<&[i64]>,
    runs: &[Vec<RunResult>],
) -> Result<Comparison, String> {
    let st = ms
        .iter()
        .zip(runs)
        .map(|(m, r)| ensemble::model_stats(m, std::slice::from_ref(r)))
        .collect::<Result<Vec<_>, _>>()?;
    evaluate_stats(effects, ms, ids, &st, None)
}

/// Compare ensemble statistics (one per measurement) with the measurements. `model_sd`, when
/// given, replaces the ensembles' own spread in the combined uncertainty (the diagnosis keeps the
/// baseline's spread fixed so every candidate is weighed with the same uncertainty).
pub fn evaluate_stats(
    effects: &[EffectSpec],
    ms: &[Measurement],
    ids: Option<&[i64]>,
    st: &[ModelStats],
    model_sd: Option<&[Vec<f64>]>,
) -> Result<Comparison, String> {
    let mut out = vec![];
    // pooled points for the overall regime / condition tables
    let mut by_regime: BTreeMap<&'static str, Pool> = BTreeMap::new();
    let mut by_cond: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (i, m) in ms.iter().enumerate() {
        let s = &st[i];
        let msd = model_sd.map(|v| &v[i]).unwrap_or(&s.sd);
        let id = ids.and_then(|v| v.get(i).copied());
        out.push(compare_measurement(
            i,
            id,
            m,
            s,
            msd,
            &mut by_regime,
            &mut by_cond,
        ));
    }
    let regimes = pooled_regimes(&by_regime, &out);
    let conditions = pooled_conditions(by_cond);
    let words = failure_words(&out, &conditions);
    Ok(summarise(effects, out, regimes, conditions, words))
}

/// Compare one measurement with its model statistics (combined uncertainty `m.sd` and `msd`),
/// adding its residuals to the pooled regime and condition tables.
fn compare_measurement(
    index: usize,
    id: Option<i64>,
    m: &Measurement,
    s: &ModelStats,
    msd: &[f64],
    by_regime: &mut BTreeMap<&'static str, Pool>,
    by_cond: &mut BTreeMap<String, (Vec<f64>, Vec<f64>)>,
) -> MeasurementComparison {
    let (model, cx, cy) = (s.mean.clone(), s.curve_x.clone(), s.curve_y.clone());
    let sd: Vec<f64> =
        m.sd.iter()
            .zip(msd)
            .map(|(a, b)| (a * a + b * b).sqrt())
            .collect();
    let residual: Vec<f64> = m.y.iter().zip(&model).map(|(a, b)| a - b).collect();
    let n = residual.len();
    let z: Vec<f64> = residual.iter().zip(&sd).map(|(r, s)| r / s).collect();
    let chi2: f64 = z.iter().map(|v| v * v).sum();
    let n_eff = if m.kind == MeasuredKind::Curve {
        stats::effective_points(&z)
    } else {
        n as f64
    };
    let rmse = rms(&residual);
    let scale = rms(&m.y).max(1e-300);
    let regimes = measurement_regimes(m, &residual, &sd, by_regime);
    pool_by_condition(m, &residual, &sd, by_cond);
    let summary = measurement_summary(m, &regimes, chi2, n);
    MeasurementComparison {
        index,
        id,
        name: m.name.clone(),
        conditions: m.conditions_label(None),
        x_name: m.x_name.clone(),
        y_name: m.y_name.clone(),
        x: m.x.clone(),
        measured: m.y.clone(),
        model,
        residual,
        noise_level: rms(&sd) / scale,
        sd,
        sd_measured: m.sd.clone(),
        model_sd: msd.to_vec(),
        n_eff,
        model_curve_x: cx,
        model_curve_y: cy,
        rmse,
        normalised_error: rmse / scale,
        chi2,
        n,
        reduced_chi2: chi2 / n as f64,
        regimes,
        summary,
    }
}

/// The misfit statistics of one measurement per regime, adding its points to the regime pool.
fn measurement_regimes(
    m: &Measurement,
    residual: &[f64],
    sd: &[f64],
    by_regime: &mut BTreeMap<&'static str, Pool>,
) -> Vec<RegimeStats> {
    let n = residual.len();
    let reg = regimes_of(m);
    let mut regimes = vec![];
    for name in REGIMES {
        let idx: Vec<usize> = (0..n).filter(|&k| reg[k] == name).collect();
        if idx.is_empty() {
            continue;
        }
        let st = group(residual, sd, &idx);
        let (x_from, x_to) = (m.x[idx[0]], m.x[*idx.last().unwrap()]);
        let e = by_regime
            .entry(name)
            .or_insert((vec![], vec![], f64::MAX, f64::MIN));
        for &k in &idx {
            e.0.push(residual[k]);
            e.1.push(sd[k]);
        }
        regimes.push(RegimeStats {
            regime: name.to_string(),
            x_from,
            x_to,
            stats: st,
        });
    }
    regimes
}

/// Add one measurement's normalised residuals to the pool of its test conditions (per row for
/// a table).
fn pool_by_condition(
    m: &Measurement,
    residual: &[f64],
    sd: &[f64],
    by_cond: &mut BTreeMap<String, (Vec<f64>, Vec<f64>)>,
) {
    for (k, (r, sdk)) in residual.iter().zip(sd).enumerate() {
        let label = m.conditions_label(if m.kind == MeasuredKind::Table {
            Some(k)
        } else {
            None
        });
        let e = by_cond.entry(label).or_default();
        // normalised residuals pool across quantities with different units
        e.0.push(r / sdk);
        e.1.push(1.0);
    }
}

/// One sentence on how one measurement fits: within the uncertainty, or where it fails.
fn measurement_summary(m: &Measurement, regimes: &[RegimeStats], chi2: f64, n: usize) -> String {
    let failing: Vec<&RegimeStats> = regimes.iter().filter(|r| r.stats.fails).collect();
    if failing.is_empty() {
        format!(
            "{} ({}): fits within the uncertainty (reduced chi^2 {:.2})",
            m.name,
            m.conditions_label(None),
            chi2 / n as f64
        )
    } else {
        let parts: Vec<String> = failing
            .iter()
            .map(|r| words_for(&r.regime.replace('_', " "), &m.y_name, &r.stats))
            .collect();
        format!(
            "{} ({}): {}",
            m.name,
            m.conditions_label(None),
            parts.join("; ")
        )
    }
}

/// The misfit per regime over all measurements, spanning the x range each regime covers.
fn pooled_regimes(
    by_regime: &BTreeMap<&'static str, Pool>,
    out: &[MeasurementComparison],
) -> Vec<RegimeStats> {
    // pooled regimes use normalised residuals so different quantities can be combined
    let mut regimes = vec![];
    for name in REGIMES {
        if let Some((r, s, _, _)) = by_regime.get(name) {
            let norm: Vec<f64> = r.iter().zip(s).map(|(a, b)| a / b).collect();
            let ones = vec![1.0; norm.len()];
            let idx: Vec<usize> = (0..norm.len()).collect();
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for mc in out {
                for rg in mc.regimes.iter().filter(|g| g.regime == name) {
                    lo = lo.min(rg.x_from);
                    hi = hi.max(rg.x_to);
                }
            }
            regimes.push(RegimeStats {
                regime: name.to_string(),
                x_from: lo,
                x_to: hi,
                stats: group(&norm, &ones, &idx),
            });
        }
    }
    regimes
}

/// The misfit per test condition over all measurements.
fn pooled_conditions(by_cond: BTreeMap<String, (Vec<f64>, Vec<f64>)>) -> Vec<ConditionStats> {
    by_cond
        .into_iter()
        .map(|(c, (r, s))| {
            let idx: Vec<usize> = (0..r.len()).collect();
            ConditionStats {
                conditions: c,
                stats: group(&r, &s, &idx),
            }
        })
        .collect()
}

/// Where the model fails, in words: failing conditions first, then failing regimes worst first.
fn failure_words(out: &[MeasurementComparison], conditions: &[ConditionStats]) -> Vec<String> {
    let mut words: Vec<(f64, String)> = vec![];
    for mc in out {
        for rg in mc.regimes.iter().filter(|r| r.stats.fails) {
            words.push((
                rg.stats.rms_sigma,
                format!(
                    "{} [{}]",
                    words_for(&rg.regime.replace('_', " "), &mc.y_name, &rg.stats),
                    mc.conditions
                ),
            ));
        }
    }
    words.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut words: Vec<String> = words.into_iter().map(|w| w.1).collect();
    let fail_cond: Vec<&ConditionStats> = conditions.iter().filter(|c| c.stats.fails).collect();
    if !fail_cond.is_empty() {
        let ok: Vec<&str> = conditions
            .iter()
            .filter(|c| !c.stats.fails)
            .map(|c| c.conditions.as_str())
            .collect();
        words.insert(
            0,
            format!(
                "fails under {}{}",
                fail_cond
                    .iter()
                    .map(|c| format!(
                        "{} ({:.1} x the uncertainty)",
                        c.conditions, c.stats.rms_sigma
                    ))
                    .collect::<Vec<_>>()
                    .join("; "),
                if ok.is_empty() {
                    String::new()
                } else {
                    format!("; within the uncertainty under {}", ok.join("; "))
                }
            ),
        );
    }
    words
}

/// The overall comparison: totals over the measurements and the verdict sentence.
fn summarise(
    effects: &[EffectSpec],
    out: Vec<MeasurementComparison>,
    regimes: Vec<RegimeStats>,
    conditions: Vec<ConditionStats>,
    words: Vec<String>,
) -> Comparison {
    let chi2: f64 = out.iter().map(|m| m.chi2).sum();
    let n: usize = out.iter().map(|m| m.n).sum();
    let n_eff: f64 = out.iter().map(|m| m.n_eff).sum();
    let nm = out.len() as f64;
    let normalised_error = out.iter().map(|m| m.normalised_error).sum::<f64>() / nm;
    let noise_level = out.iter().map(|m| m.noise_level).sum::<f64>() / nm;
    let reduced = chi2 / n.max(1) as f64;
    let verdict = if words.is_empty() {
        format!("the model fits every measurement within its uncertainty (reduced chi^2 {reduced:.2}, error {:.1} % vs noise {:.1} %)", 100.0 * normalised_error, 100.0 * noise_level)
    } else {
        format!(
            "the model misses the measurements beyond their uncertainty (reduced chi^2 {reduced:.2}, error {:.1} % vs noise {:.1} %); worst: {}",
            100.0 * normalised_error,
            100.0 * noise_level,
            words[0]
        )
    };
    Comparison {
        effects: effects.to_vec(),
        chi2,
        n,
        n_eff,
        seeds: vec![],
        reduced_chi2: reduced,
        normalised_error,
        noise_level,
        measurements: out,
        where_it_fails: WhereItFails {
            regimes,
            conditions,
            words,
        },
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_failure() {
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 10.0, 20.0];
        assert_eq!(interp(&xs, &ys, 1.5, false), 15.0);
        assert_eq!(interp(&xs, &ys, 3.0, false), 20.0);
        assert_eq!(interp(&xs, &ys, 3.0, true), 0.0);
        assert_eq!(interp(&xs, &ys, -1.0, false), 0.0);
    }

    #[test]
    fn group_flags_systematic_residuals_only() {
        let sd = vec![1.0; 100];
        let noise: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 0.9 } else { -0.9 })
            .collect();
        let idx: Vec<usize> = (0..100).collect();
        assert!(!group(&noise, &sd, &idx).fails);
        let bias: Vec<f64> = noise.iter().map(|r| r + 3.0).collect();
        let g = group(&bias, &sd, &idx);
        assert!(g.fails && g.mean_residual > 2.9);
    }
}
