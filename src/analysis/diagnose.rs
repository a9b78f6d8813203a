//! Diagnose the missing physics: for every registry effect not yet in the model, fit its
//! `fit: true` parameters to the measurements (within the registry bounds, or narrower bounds the
//! user gives) and report the misfit it would leave, ranked.
//!
//! Fit: chi^2(theta) = sum (r_i / sd_i)^2 of the model plus the candidate effect. Stage 1 is a
//! coarse grid of `grid_points` values per parameter (log-spaced when the bounds span two decades
//! or more and are positive), evaluated for all candidates at once in parallel; stage 2 refines
//! the `refine_top` most promising candidates by golden-section search in the grid bracket around
//! the best grid point (`refine_iterations` new evaluations per parameter; parameters of
//! multi-parameter effects are refined one after the other, coordinate descent). Engine results
//! are piecewise constant in some parameters (bonds are removed particle by particle), so only
//! direct search is used, no gradients.
//!
//! Significance (Gaussian errors with the measurement uncertainty): -2 ln L = chi^2 + const, so
//! with k added parameters and n points, dAIC = chi^2_1 - chi^2_0 + 2k and
//! dBIC = chi^2_1 - chi^2_0 + k ln n (Schwarz 1978). An effect is significant when dBIC < -10,
//! "very strong" evidence on the scale of Kass & Raftery (1995, JASA 90:773). Fitting pure noise
//! with one parameter lowers chi^2 by about 1 on average, far from the threshold. The share of
//! the misfit an effect explains is (chi^2_0 - chi^2_1) / (chi^2_0 - n): the part of the misfit
//! beyond the noise (a perfect model leaves chi^2 ~ n) that the effect removes, clipped to [0, 1].
//! When no candidate is significant the answer is "no effect explains this better than noise".

use super::compare::{self, Simulate};
use super::measurement::Measurement;
use crate::engine::effects::{registry, EffectInfo};
use crate::engine::result::RunResult;
use crate::spec::EffectSpec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// dBIC below which an effect counts as significant (Kass & Raftery: > 10 is very strong).
pub const SIGNIFICANT_DELTA_BIC: f64 = -10.0;

/// Options of a diagnosis (all optional in the request).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiagnoseOptions {
    /// Effects to try (default: every registry effect not in the model).
    pub candidates: Option<Vec<String>>,
    /// Narrower bounds per effect parameter: {"temperature": {"reference_c": [10, 30]}}.
    pub bounds: BTreeMap<String, BTreeMap<String, [f64; 2]>>,
    /// Grid values per fitted parameter in stage 1 (default 6, at least 3).
    pub grid_points: Option<usize>,
    /// Golden-section evaluations per parameter in stage 2 (default 8).
    pub refine_iterations: Option<usize>,
    /// How many candidates stage 2 refines (default 3).
    pub refine_top: Option<usize>,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParam {
    pub name: String,
    pub unit: String,
    pub value: f64,
    pub min: f64,
    pub max: f64,
    /// Whether the value sits on a bound (the optimum may lie beyond it).
    pub at_bound: bool,
}

/// The result for one candidate effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    pub rank: usize,
    pub effect: String,
    pub description: String,
    pub literature: String,
    /// The effect as it would be enabled (all parameters, fitted ones at their fitted values).
    pub enable: EffectSpec,
    pub fitted: Vec<FittedParam>,
    pub chi2: f64,
    pub reduced_chi2: f64,
    /// Normalised error left with the effect (same scale as the comparison's).
    pub error_left: f64,
    pub delta_chi2: f64,
    pub delta_aic: f64,
    pub delta_bic: f64,
    pub share_of_misfit: f64,
    pub significant: bool,
    /// Whether stage 2 refined it (else the value is the best grid point).
    pub refined: bool,
    /// False when every trial gave the same misfit: the measurements do not see this effect.
    pub sensitive: bool,
    pub evaluations: usize,
    /// Trials in evaluation order: parameter values and chi^2 (for a misfit-vs-parameter plot).
    pub trials: Vec<(Vec<f64>, f64)>,
    pub notes: Vec<String>,
    pub words: String,
}

/// The whole diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    pub model_effects: Vec<EffectSpec>,
    pub baseline_chi2: f64,
    pub baseline_reduced_chi2: f64,
    pub baseline_error: f64,
    pub noise_level: f64,
    pub n: usize,
    pub candidates: Vec<CandidateResult>,
    /// Name of the top significant effect, if any.
    pub best: Option<String>,
    /// The model's effects plus the top significant effect with its fitted values.
    pub suggested_effects: Option<Vec<EffectSpec>>,
    pub verdict: String,
    pub simulations: usize,
}

#[derive(Clone, Copy)]
struct Score {
    chi2: f64,
    error: f64,
}

/// Parameter coordinate transform: log for wide positive ranges.
#[derive(Clone, Copy)]
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    fn u_of(self, v: f64) -> f64 {
        if self.log {
            v.ln()
        } else {
            v
        }
    }
    fn value_at(self, u: f64) -> f64 {
        let v = if self.log { u.exp() } else { u };
        v.clamp(self.lo, self.hi)
    }
    fn grid(self, n: usize) -> Vec<f64> {
        let (a, b) = (self.u_of(self.lo), self.u_of(self.hi));
        (0..n)
            .map(|k| self.value_at(a + (b - a) * k as f64 / (n - 1) as f64))
            .collect()
    }
}

struct Candidate {
    info: &'static EffectInfo,
    /// indices into info.params of fitted parameters, with their axes
    fit: Vec<(usize, Axis)>,
    values: Vec<f64>,
    trials: Vec<(Vec<f64>, f64)>,
    best: (Vec<f64>, Score),
    notes: Vec<String>,
    refined: bool,
}

/// Evaluates effect sets: runs every plan in parallel, memoised by parameter values.
struct Evaluator<'a> {
    ms: &'a [Measurement],
    simulate: &'a Simulate<'a>,
    memo: Mutex<HashMap<String, Result<Score, String>>>,
    done: AtomicUsize,
    total: AtomicUsize,
    progress: &'a (dyn Fn(usize, usize) + Sync),
}

impl Evaluator<'_> {
    fn many(&self, sets: &[Vec<EffectSpec>]) -> Vec<Result<Score, String>> {
        let keys: Vec<String> = sets
            .iter()
            .map(|s| serde_json::to_string(s).unwrap_or_default())
            .collect();
        let todo: Vec<usize> = {
            let memo = self.memo.lock().unwrap();
            (0..sets.len())
                .filter(|&k| {
                    !memo.contains_key(&keys[k]) && keys[..k].iter().all(|p| p != &keys[k])
                })
                .collect()
        };
        let mut jobs = vec![];
        for &k in &todo {
            match compare::plans(&sets[k], self.ms) {
                Ok(ps) => jobs.extend(ps.into_iter().map(|(i, row, p)| (k, i, row, p))),
                Err(e) => {
                    self.memo.lock().unwrap().insert(keys[k].clone(), Err(e));
                }
            }
        }
        let runs: Vec<Result<RunResult, String>> = jobs
            .par_iter()
            .map(|(_, _, _, p)| {
                let r = (self.simulate)(p);
                (self.progress)(
                    self.done.fetch_add(1, Ordering::Relaxed) + 1,
                    self.total.load(Ordering::Relaxed),
                );
                r
            })
            .collect();
        let mut grouped: BTreeMap<usize, Result<Vec<Vec<RunResult>>, String>> = BTreeMap::new();
        for ((k, i, _, _), r) in jobs.iter().zip(runs) {
            let e = grouped
                .entry(*k)
                .or_insert_with(|| Ok(vec![vec![]; self.ms.len()]));
            match (e.as_mut(), r) {
                (Ok(v), Ok(res)) => v[*i].push(res),
                (Ok(_), Err(err)) => *e = Err(format!("simulation failed: {err}")),
                _ => {}
            }
        }
        {
            let mut memo = self.memo.lock().unwrap();
            for (k, runs) in grouped {
                let score = runs
                    .and_then(|r| compare::evaluate(&sets[k], self.ms, None, &r))
                    .map(|c| Score {
                        chi2: c.chi2,
                        error: c.normalised_error,
                    });
                memo.insert(keys[k].clone(), score);
            }
        }
        let memo = self.memo.lock().unwrap();
        keys.iter()
            .map(|k| {
                memo.get(k)
                    .cloned()
                    .unwrap_or_else(|| Err("not evaluated".into()))
            })
            .collect()
    }
}

fn effect_spec(info: &EffectInfo, params: &BTreeMap<String, f64>) -> EffectSpec {
    EffectSpec {
        name: info.name.to_string(),
        params: params.clone(),
    }
}

impl Candidate {
    fn params_with(&self, values: &[f64]) -> BTreeMap<String, f64> {
        let mut p: BTreeMap<String, f64> = self
            .info
            .params
            .iter()
            .map(|q| (q.name.to_string(), q.default))
            .collect();
        for ((pi, _), v) in self.fit.iter().zip(values) {
            p.insert(self.info.params[*pi].name.to_string(), *v);
        }
        p
    }
    fn set(&self, model: &[EffectSpec], values: &[f64]) -> Vec<EffectSpec> {
        let mut s = model.to_vec();
        s.push(effect_spec(self.info, &self.params_with(values)));
        s
    }
    fn record(&mut self, values: Vec<f64>, r: &Result<Score, String>) {
        match r {
            Ok(s) => {
                self.trials.push((values.clone(), s.chi2));
                if s.chi2 < self.best.1.chi2 {
                    self.best = (values, *s);
                }
            }
            Err(e) => {
                self.trials.push((values.clone(), f64::INFINITY));
                if self.notes.len() < 3 {
                    self.notes.push(format!("trial {values:?} failed: {e}"));
                }
            }
        }
    }
}

/// Golden-section refinement of parameter `j` of a candidate inside its grid bracket.
fn refine(
    c: &mut Candidate,
    model: &[EffectSpec],
    ev: &Evaluator,
    j: usize,
    iters: usize,
    grid: &[f64],
) {
    let axis = c.fit[j].1;
    let best_v = c.best.0[j];
    let k = grid
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - best_v).abs().total_cmp(&(b.1 - best_v).abs()))
        .map(|x| x.0)
        .unwrap_or(0);
    let mut a = axis.u_of(grid[k.saturating_sub(1)]);
    let mut b = axis.u_of(grid[(k + 1).min(grid.len() - 1)]);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let at = |c: &Candidate, u: f64| -> Vec<f64> {
        let mut v = c.best.0.clone();
        v[j] = axis.value_at(u);
        v
    };
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (v1, v2) = (at(c, x1), at(c, x2));
    let r = ev.many(&[c.set(model, &v1), c.set(model, &v2)]);
    let f = |r: &Result<Score, String>| r.as_ref().map(|s| s.chi2).unwrap_or(f64::INFINITY);
    let (mut f1, mut f2) = (f(&r[0]), f(&r[1]));
    c.record(v1, &r[0]);
    c.record(v2, &r[1]);
    for _ in 2..iters {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            let v = at(c, x1);
            let r = ev.many(&[c.set(model, &v)]);
            f1 = f(&r[0]);
            c.record(v, &r[0]);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            let v = at(c, x2);
            let r = ev.many(&[c.set(model, &v)]);
            f2 = f(&r[0]);
            c.record(v, &r[0]);
        }
    }
}

/// Diagnose which effect, added to `model`, best explains the measurements.
pub fn diagnose(
    model: &[EffectSpec],
    ms: &[Measurement],
    opts: &DiagnoseOptions,
    simulate: &Simulate,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Diagnosis, String> {
    if ms.is_empty() {
        return Err("no measurements to diagnose against".into());
    }
    let grid_n = opts.grid_points.unwrap_or(6).clamp(3, 50);
    let iters = opts.refine_iterations.unwrap_or(8).clamp(2, 60);
    let top = opts.refine_top.unwrap_or(3);
    // candidates: named ones (validated) or every registry effect not in the model
    let names: Vec<&'static EffectInfo> = match &opts.candidates {
        Some(list) => {
            let mut v = vec![];
            for (k, n) in list.iter().enumerate() {
                let info = registry()
                    .iter()
                    .find(|r| r.name == n)
                    .ok_or_else(|| format!("candidates[{k}]: unknown effect `{n}`"))?;
                if model.iter().any(|e| e.name == *n) {
                    return Err(format!("candidates[{k}]: `{n}` is already in the model"));
                }
                v.push(info);
            }
            v
        }
        None => registry()
            .iter()
            .filter(|r| !model.iter().any(|e| e.name == r.name))
            .collect(),
    };
    for (eff, ps) in &opts.bounds {
        let info = registry()
            .iter()
            .find(|r| r.name == eff)
            .ok_or_else(|| format!("bounds.{eff}: unknown effect"))?;
        for (p, [lo, hi]) in ps {
            let q = info
                .params
                .iter()
                .find(|q| q.name == p)
                .ok_or_else(|| format!("bounds.{eff}.{p}: unknown parameter"))?;
            if !(lo.is_finite() && hi.is_finite() && lo < hi && *lo >= q.min && *hi <= q.max) {
                return Err(format!("bounds.{eff}.{p}: need min < max within the registry bounds [{}, {}], got [{lo}, {hi}]", q.min, q.max));
            }
        }
    }
    let n_rows: usize = ms.iter().map(|m| m.rows()).sum();
    let ev = Evaluator {
        ms,
        simulate,
        memo: Mutex::new(HashMap::new()),
        done: AtomicUsize::new(0),
        total: AtomicUsize::new(0),
        progress,
    };
    let est = n_rows * (1 + names.len() * grid_n + top.min(names.len()) * iters);
    ev.total.store(est, Ordering::Relaxed);

    let base = ev
        .many(&[model.to_vec()])
        .remove(0)
        .map_err(|e| format!("baseline model: {e}"))?;
    let base_cmp_n: usize = ms.iter().map(|m| m.y.len()).sum();
    let noise_level = {
        let v: Vec<f64> = ms
            .iter()
            .map(|m| {
                let r = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
                r(&m.sd) / r(&m.y).max(1e-300)
            })
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };

    let mut cands: Vec<Candidate> = names
        .iter()
        .map(|info| {
            let fit: Vec<(usize, Axis)> = info
                .params
                .iter()
                .enumerate()
                .filter(|(_, q)| q.fit)
                .map(|(k, q)| {
                    let [lo, hi] = opts
                        .bounds
                        .get(info.name)
                        .and_then(|b| b.get(q.name))
                        .copied()
                        .unwrap_or([q.min, q.max]);
                    (
                        k,
                        Axis {
                            lo,
                            hi,
                            log: lo > 0.0 && hi / lo >= 100.0,
                        },
                    )
                })
                .collect();
            let values: Vec<f64> = fit
                .iter()
                .map(|(k, ax)| info.params[*k].default.clamp(ax.lo, ax.hi))
                .collect();
            Candidate {
                info,
                fit,
                best: (
                    values.clone(),
                    Score {
                        chi2: f64::INFINITY,
                        error: f64::NAN,
                    },
                ),
                values,
                trials: vec![],
                notes: vec![],
                refined: false,
            }
        })
        .collect();

    // stage 1: grid over the first fitted parameter of every candidate, all in one parallel batch
    let mut sets = vec![];
    let mut owners = vec![];
    for (ci, c) in cands.iter().enumerate() {
        if c.fit.is_empty() {
            sets.push(c.set(model, &[]));
            owners.push((ci, vec![]));
            continue;
        }
        for g in c.fit[0].1.grid(grid_n) {
            let mut v = c.values.clone();
            v[0] = g;
            sets.push(c.set(model, &v));
            owners.push((ci, v));
        }
    }
    let scores = ev.many(&sets);
    for ((ci, v), s) in owners.into_iter().zip(scores) {
        cands[ci].record(v, &s);
    }
    // stage 2: refine the most promising sensitive candidates (in parallel across candidates)
    let sensitive = |c: &Candidate| {
        let f: Vec<f64> = c
            .trials
            .iter()
            .map(|t| t.1)
            .filter(|x| x.is_finite())
            .collect();
        let (lo, hi) = f
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        !f.is_empty() && hi - lo > 1e-9 * hi.abs().max(1.0)
    };
    // only candidates whose grid already beat the model are worth refining
    let mut order: Vec<usize> = (0..cands.len())
        .filter(|&k| {
            !cands[k].fit.is_empty()
                && sensitive(&cands[k])
                && cands[k].best.1.chi2 < base.chi2 - 1e-9 * base.chi2.abs().max(1.0)
        })
        .collect();
    order.sort_by(|&a, &b| cands[a].best.1.chi2.total_cmp(&cands[b].best.1.chi2));
    order.truncate(top);
    cands
        .par_iter_mut()
        .enumerate()
        .filter(|(k, _)| order.contains(k))
        .for_each(|(_, c)| {
            let grids: Vec<Vec<f64>> = c.fit.iter().map(|(_, ax)| ax.grid(grid_n)).collect();
            for j in 0..c.fit.len() {
                if j > 0 {
                    // later parameters get their own grid at the current best of the earlier ones
                    let sets: Vec<(Vec<f64>, Vec<EffectSpec>)> = grids[j]
                        .iter()
                        .map(|&g| {
                            let mut v = c.best.0.clone();
                            v[j] = g;
                            (v.clone(), c.set(model, &v))
                        })
                        .collect();
                    let r = ev.many(&sets.iter().map(|s| s.1.clone()).collect::<Vec<_>>());
                    for ((v, _), s) in sets.into_iter().zip(r) {
                        c.record(v, &s);
                    }
                }
                refine(c, model, &ev, j, iters, &grids[j]);
            }
            c.refined = true;
        });
    let n = base_cmp_n as f64;
    let mut results: Vec<CandidateResult> = cands
        .iter()
        .map(|c| {
            let k = c.fit.len() as f64;
            let (chi2, err) = (c.best.1.chi2, c.best.1.error);
            let d = chi2 - base.chi2;
            let dbic = d + k * n.ln();
            let excess = base.chi2 - n;
            let share = if excess > 0.0 && chi2.is_finite() { ((base.chi2 - chi2) / excess).clamp(0.0, 1.0) } else { 0.0 };
            let sens = sensitive(c);
            let significant = sens && dbic.is_finite() && dbic < SIGNIFICANT_DELTA_BIC;
            let params = c.params_with(&c.best.0);
            let fitted: Vec<FittedParam> = c
                .fit
                .iter()
                .zip(&c.best.0)
                .map(|((pi, ax), &v)| {
                    let q = &c.info.params[*pi];
                    let tol = 1e-6 * (ax.hi - ax.lo);
                    FittedParam { name: q.name.into(), unit: q.unit.into(), value: v, min: ax.lo, max: ax.hi, at_bound: v <= ax.lo + tol || v >= ax.hi - tol }
                })
                .collect();
            let mut notes = c.notes.clone();
            if fitted.iter().any(|f| f.at_bound) && sens {
                notes.push("a fitted value sits on its bound: the optimum may lie outside the range tried".into());
            }
            let fv = fitted.iter().map(|f| format!("{} = {:.4}{}", f.name, f.value, if f.unit == "1" { String::new() } else { format!(" {}", f.unit) })).collect::<Vec<_>>().join(", ");
            let words = if !sens {
                format!("{}: the measurements do not respond to it over the range tried (every trial gave the same misfit)", c.info.name)
            } else if significant {
                format!(
                    "{} ({fv}) explains {:.0} % of the misfit beyond noise: chi^2 {:.1} -> {:.1} (n = {}), error {:.1} % -> {:.1} %, dBIC {:.1}: significant",
                    c.info.name, 100.0 * share, base.chi2, chi2, base_cmp_n, 100.0 * base.error, 100.0 * err, dbic
                )
            } else {
                format!(
                    "{} ({fv}) changes chi^2 {:.1} -> {:.1} (dBIC {:+.1}): not significant given the noise and {} added parameter(s)",
                    c.info.name, base.chi2, chi2, dbic, c.fit.len()
                )
            };
            CandidateResult {
                rank: 0,
                effect: c.info.name.into(),
                description: c.info.description.into(),
                literature: c.info.literature.into(),
                enable: effect_spec(c.info, &params),
                fitted,
                chi2,
                reduced_chi2: chi2 / n,
                error_left: err,
                delta_chi2: d,
                delta_aic: d + 2.0 * k,
                delta_bic: dbic,
                share_of_misfit: share,
                significant,
                refined: c.refined,
                sensitive: sens,
                evaluations: c.trials.len(),
                trials: c.trials.clone(),
                notes,
                words,
            }
        })
        .collect();
    results.sort_by(|a, b| {
        (!a.sensitive)
            .cmp(&!b.sensitive)
            .then(a.delta_bic.total_cmp(&b.delta_bic))
    });
    for (k, r) in results.iter_mut().enumerate() {
        r.rank = k + 1;
    }
    let top_sig = results.iter().find(|r| r.significant);
    let verdict = match top_sig {
        Some(r) => format!("add {}: {}", r.effect, r.words),
        None => {
            let best = results.iter().find(|r| r.sensitive);
            format!(
                "no effect explains this better than noise (baseline reduced chi^2 {:.2}){}",
                base.chi2 / n,
                best.map(|r| format!(
                    "; the best candidate, {}, gives dBIC {:+.1} (needs < {SIGNIFICANT_DELTA_BIC})",
                    r.effect, r.delta_bic
                ))
                .unwrap_or_default()
            )
        }
    };
    let best = top_sig.map(|r| r.effect.clone());
    let suggested_effects = top_sig.map(|r| {
        let mut v = model.to_vec();
        v.push(r.enable.clone());
        v
    });
    Ok(Diagnosis {
        model_effects: model.to_vec(),
        baseline_chi2: base.chi2,
        baseline_reduced_chi2: base.chi2 / n,
        baseline_error: base.error,
        noise_level,
        n: base_cmp_n,
        candidates: results,
        best,
        suggested_effects,
        verdict,
        simulations: ev.done.load(Ordering::Relaxed),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::measurement::{normalise_conditions, Columns, MeasuredKind};
    use crate::engine::result::{Curve, RunResult};
    use crate::spec::Plan;
    use serde_json::json;

    /// A stand-in for the engine: force = k x with k falling linearly with the edge_debond
    /// length and with N50; every other effect is ignored (so the diagnosis must call them
    /// insensitive). Fast and exact, so it checks the fitting machinery alone.
    fn fake(plan: &Plan) -> Result<RunResult, String> {
        let d = plan
            .effects
            .iter()
            .find(|e| e.name == "edge_debond")
            .map(|e| e.get("length_mm"))
            .unwrap_or(0.0);
        let k = 50.0 * (1.0 - 0.04 * d) / plan.n50.sqrt();
        let x: Vec<f64> = (0..=100)
            .map(|i| i as f64 * plan.displacement_mm / 100.0)
            .collect();
        let f: Vec<f64> = x.iter().map(|v| k * v).collect();
        let curve = Curve {
            strain: x.iter().map(|v| v / 125.0).collect(),
            stress_mpa: f.clone(),
            displacement_mm: x,
            force_n: f,
        };
        let metrics = crate::analysis::metrics::compute(&curve, 0.01, false);
        let mut r: RunResult = serde_json::from_value(json!({"engine_version": "fake", "test": "mtct", "curve": curve, "metrics": metrics,
            "broken_bonds": {"pvb_pvb_tension": 0, "pvb_pvb_shear": 0, "glass_pvb_tension": 0, "glass_pvb_shear": 0, "glass_glass": 0,
            "removed_by_effects": 0, "pvb_pvb_initial": 0, "glass_pvb_initial": 0, "glass_glass_initial": 0},
            "debonded_length_mm": 0.0, "diagnostics": {"steps": 0, "dt_s": 0.0, "dt_critical_s": 0.0, "mass_scale": 1.0, "particles": 0,
            "rigid_bodies": 0, "kinetic_to_strain_energy_max": 0.0, "kinetic_to_strain_energy_mean": 0.0, "grip_force_imbalance": 0.0,
            "wall_time_s": 0.0, "setup_time_s": 0.0, "pvb_coordination": 0.0, "pvb_porosity": 0.0, "stop_reason": "displacement_limit"},
            "snapshots": []}))
        .map_err(|e| e.to_string())?;
        r.test = "mtct".into();
        Ok(r)
    }

    fn data(hidden_mm: f64) -> Vec<Measurement> {
        [10.0, 40.0]
            .iter()
            .map(|&n50| {
                let k = 50.0 * (1.0 - 0.04 * hidden_mm) / f64::sqrt(n50);
                let x: Vec<f64> = (1..=20).map(|i| i as f64 * 0.2).collect();
                // deterministic +-0.5 sd "noise"
                let y: Vec<f64> = x
                    .iter()
                    .enumerate()
                    .map(|(i, v)| k * v + if i % 2 == 0 { 0.05 } else { -0.05 })
                    .collect();
                let cols = Columns {
                    kind: MeasuredKind::Curve,
                    x_name: "displacement_mm".into(),
                    y_name: "force_n".into(),
                    x,
                    y,
                    sd: Some(vec![0.1; 20]),
                };
                let c = normalise_conditions(
                    &json!({"test": "mtct", "n50": n50, "displacement_mm": 4}),
                )
                .unwrap();
                Measurement::new("m", c, cols, None).unwrap()
            })
            .collect()
    }

    #[test]
    fn recovers_a_hidden_parameter_and_finds_nothing_in_clean_data() {
        let opts = DiagnoseOptions {
            grid_points: Some(5),
            refine_iterations: Some(20),
            ..Default::default()
        };
        let d = diagnose(&[], &data(3.0), &opts, &fake, &|_, _| {}).unwrap();
        let top = &d.candidates[0];
        assert_eq!(top.effect, "edge_debond");
        assert!(top.significant && d.best.as_deref() == Some("edge_debond"));
        assert!(
            (top.fitted[0].value - 3.0).abs() < 0.01,
            "{}",
            top.fitted[0].value
        );
        assert!(top.reduced_chi2 < 0.5, "{}", top.reduced_chi2);
        assert!(d
            .candidates
            .iter()
            .filter(|c| c.effect != "edge_debond")
            .all(|c| !c.sensitive && !c.significant));
        let clean = diagnose(&[], &data(0.0), &opts, &fake, &|_, _| {}).unwrap();
        assert!(clean.best.is_none(), "{}", clean.verdict);
        assert!(clean
            .verdict
            .starts_with("no effect explains this better than noise"));
    }

    #[test]
    fn log_axis_for_wide_positive_ranges() {
        let ax = Axis {
            lo: 1e-4,
            hi: 1.0,
            log: true,
        };
        let g = ax.grid(5);
        assert!((g[1] - 1e-3).abs() < 1e-12 && (g[4] - 1.0).abs() < 1e-12);
        let lin = Axis {
            lo: 0.0,
            hi: 20.0,
            log: false,
        };
        assert_eq!(lin.grid(5), vec![0.0, 5.0, 10.0, 15.0, 20.0]);
    }
}
