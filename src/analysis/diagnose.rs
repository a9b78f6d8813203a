//! Diagnose the missing physics - or the wrong input. For every registry effect not yet in the
//! model, fit its `fit: true` parameters, and for every uncertain input (`inputs.rs`), fit its
//! value, to the measurements; test each against the baseline; decide an honest verdict
//! (`verdict.rs`); when two explain the data equally well, name the measurement that would tell
//! them apart (`discriminate.rs`).
//!
//! Predictions are ensembles over packing seeds (`ensemble.rs`). chi^2(theta) = sum (r_i / s_i)^2
//! with s_i^2 = sd_meas,i^2 + sd_model,i^2, the model spread taken from the *baseline* and held
//! fixed for every candidate, so all chi^2 are on the same weights (a candidate cannot win by
//! scattering more). The spread is pooled over the baseline ensemble's members and the null's
//! control runs (the baseline on J more seeds, `ensemble::pooled_sd`): 3 + J members estimate it
//! on 2 + J degrees of freedom, so its 95 % upper limit is x1.6 for J = 8 instead of x4.4 for the
//! 3 ensemble members alone, which buried an 18 % thinner interlayer. Each measurement's n_eff comes from the lag-1 autocorrelation of the
//! candidate's normalised residuals (`stats.rs`).
//!
//! Test of one candidate with k fitted parameters: two tests, both must pass (the reported p is
//! the larger).
//! (1) Null-calibrated (`null.rs`): control pseudo-measurements - the baseline on packing seeds
//! outside the model ensemble plus the measurement's noise - give the improvement this candidate
//! finds on specimens that lack nothing; its mean per parameter is the candidate's null scale
//! lambda, and the observed improvement is tested as T = (chi^2_0 - chi^2_1) / (k lambda)
//! against F(k, k J), J controls. This is the test that knows a specimen differs from the model
//! mean by the packing scatter, and by how much *this* candidate can absorb of it (a
//! stiffness-like candidate absorbs more). Without controls (none could be run) the
//! likelihood-ratio test with the combined uncertainty stands in: (chi^2_0 - chi^2_1) n_eff / n
//! against chi-square(k).
//! (2) F-type, not trusting the absolute level: F = (chi^2_0 - chi^2_1)(n_eff - k) / (k chi^2_1)
//! against F(k, n_eff - k).
//! A candidate is significant when p < alpha / m (Bonferroni over the m candidates tried: choosing
//! the best of m is a look-elsewhere effect), alpha = 0.05 by default, so a control study
//! (baseline physics on another specimen) should get a false alarm at most about 1 in 20. The
//! rate measured on coarse controls is in the README. Ranking uses the effective dBIC
//! = (chi^2_1 - chi^2_0) n_eff / n + k ln n_eff (Schwarz 1978 with n_eff independent points);
//! each tested candidate also gets its dBIC against the best other one
//! (`significant_vs_best_alternative` when it is significant and ahead by more than the tie
//! margin of `verdict.rs`).
//! Goodness of fit: chi^2 n_eff / n against chi-square(n_eff - k).
//! Share of the misfit explained: (chi^2_0 - chi^2_1) / (chi^2_0 - n), clipped to [0, 1].
//! Parameter intervals: profile likelihood (`intervals.rs`).
//!
//! Search (direct, no gradients: results are noisy in the parameters): stage 1 screens every
//! candidate on an even grid of `grid_points` values of its first parameter (log-spaced over two
//! decades) plus a point 1/8 of the way from the value where the candidate is off (`bounds.rs`:
//! no debond, full adhesion, the calibration at the test temperature; an input's nominal value)
//! towards each end of the window, so a small true shift has a grid point near it, with
//! `screen_seeds` seeds at coarse resolution (multi-fidelity): a trial's prediction is the full
//! baseline plus the change the trial makes to the screening baseline. Stage 2 refines the
//! `refine_top` best effects and the `refine_top` best inputs that beat the baseline at
//! screening: the full ensemble at the screening best and its neighbours (walking on while the
//! best is at an edge; with the neutral value, the baseline itself, these are the profile for the
//! interval), then golden-section search in the bracket around the best point
//! (`refine_iterations` evaluations per parameter; several parameters by coordinate descent).
//! Screening can miss a candidate whose change at one seed and coarse resolution does not move
//! the prediction towards the data; such a candidate is reported as "screened out", never as
//! tested.
//!
//! Bounded cost: default windows are physically plausible (`bounds.rs`). Every candidate trial is
//! first probed: the same plan of the first measurement loaded to a thousandth of the
//! displacement gives the stable time step dt, hence the steps of the full run,
//! displacement / (speed dt). A trial over the step budget (`step_budget_factor` x the
//! baseline's steps on that measurement, default 4) is not run and is reported as outside the
//! practical range.

use super::bounds;
use super::compare::{self, Comparison, Simulate};
use super::discriminate::{self, Discrimination};
use super::ensemble::{self, ModelStats, MAX_SEEDS};
use super::inputs::{self, InputInfo, INPUTS};
use super::intervals::{self, Interval};
use super::measurement::{MeasuredKind, Measurement};
use super::null;
use super::stats;
use super::verdict::{self, VerdictKind};
use crate::engine::effects::{registry, EffectInfo};
use crate::engine::result::RunResult;
use crate::input::EffectSpec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Even screening grid points per fitted parameter unless the request says otherwise (the
/// near-neutral points come on top).
pub const DEFAULT_GRID_POINTS: usize = 4;
/// Family-wise false-alarm level of the candidate tests (before Bonferroni).
pub const FALSE_ALARM: f64 = 0.05;
/// Default step budget of a candidate run, as a multiple of the baseline run's steps.
pub const STEP_BUDGET_FACTOR: f64 = 4.0;
/// Probe runs load to this fraction of the displacement (enough for the time step).
const PROBE_FRACTION: f64 = 1e-3;
const OVER_BUDGET: &str = "over the step budget";

/// Options of a diagnosis (all optional in the request).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DiagnoseOptions {
    /// Effects to try (default: every registry effect not in the model).
    pub candidates: Option<Vec<String>>,
    /// Search windows per effect parameter: {"temperature": {"reference_c": [10, 30]}} (default
    /// `bounds.rs`, at most the registry bounds).
    pub bounds: BTreeMap<String, BTreeMap<String, [f64; 2]>>,
    /// Uncertain inputs to try (default: all of `inputs.rs`; [] for none).
    pub inputs: Option<Vec<String>>,
    /// Screening grid values per fitted parameter (default 4, at least 3).
    pub grid_points: Option<usize>,
    /// Golden-section evaluations per parameter in stage 2 (default 5).
    pub refine_iterations: Option<usize>,
    /// How many effects (and how many inputs) stage 2 refines (default 3).
    pub refine_top: Option<usize>,
    /// Packing seeds per prediction (default 3, 1..=16).
    pub seeds: Option<usize>,
    /// First seed of the model ensemble (default 1).
    pub first_seed: Option<u64>,
    /// Seeds per prediction in the screening stage (default 1, at most `seeds`).
    pub screen_seeds: Option<usize>,
    /// Step budget of a candidate run as a multiple of the baseline's (default 4, >= 1).
    pub step_budget_factor: Option<f64>,
    /// Family-wise false-alarm level (default 0.05, in (0, 0.5]).
    pub false_alarm: Option<f64>,
    /// Propose a discriminating measurement when candidates tie (default true).
    pub discriminate: Option<bool>,
    /// Step budget of a discriminating run as a multiple of the baseline's steps on the measured
    /// curve (default 12, 1..=40; `discriminate.rs`): it runs only the two fitted alternatives,
    /// so it can afford the quasi-static test the candidates' budget cannot.
    pub discriminate_step_budget_factor: Option<f64>,
    /// Control pseudo-measurements (baseline on other seeds) that calibrate the null
    /// distribution of the improvement (`null.rs`; default 8, 2..=32).
    pub null_seeds: Option<usize>,
}

impl DiagnoseOptions {
    /// Check the options against the registries and limits; the error names the field.
    pub fn validate(&self, model: &[EffectSpec]) -> Result<(), (String, String)> {
        self.validate_names(model)?;
        self.validate_bounds()?;
        self.validate_numbers()
    }

    /// Candidate effects and inputs must be known, and candidates not already in the model.
    fn validate_names(&self, model: &[EffectSpec]) -> Result<(), (String, String)> {
        let bad = |f: String, m: String| Err((f, m));
        for (k, n) in self.candidates.iter().flatten().enumerate() {
            if !registry().iter().any(|r| r.name == n) {
                return bad(format!("candidates[{k}]"), format!("unknown effect `{n}`"));
            }
            if model.iter().any(|e| e.name == *n) {
                return bad(
                    format!("candidates[{k}]"),
                    format!("`{n}` is already in the model"),
                );
            }
        }
        for (k, n) in self.inputs.iter().flatten().enumerate() {
            if inputs::input(n).is_none() {
                let known: Vec<&str> = INPUTS.iter().map(|i| i.name).collect();
                return bad(
                    format!("inputs[{k}]"),
                    format!("unknown input `{n}`; known: {}", known.join(", ")),
                );
            }
        }
        Ok(())
    }

    /// Search windows must name known effects and parameters and lie within the registry bounds.
    fn validate_bounds(&self) -> Result<(), (String, String)> {
        let bad = |f: String, m: String| Err((f, m));
        for (eff, ps) in &self.bounds {
            let Some(info) = registry().iter().find(|r| r.name == eff) else {
                return bad(format!("bounds.{eff}"), "unknown effect".into());
            };
            for (p, [lo, hi]) in ps {
                let Some(q) = info.params.iter().find(|q| q.name == p) else {
                    return bad(format!("bounds.{eff}.{p}"), "unknown parameter".into());
                };
                if !(lo.is_finite() && hi.is_finite() && lo < hi && *lo >= q.min && *hi <= q.max) {
                    return bad(
                        format!("bounds.{eff}.{p}"),
                        format!(
                            "need min < max within the registry bounds [{}, {}], got [{lo}, {hi}]",
                            q.min, q.max
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    /// Seed counts, step budget factor, false-alarm level and grid size must be in range.
    fn validate_numbers(&self) -> Result<(), (String, String)> {
        let bad = |f: String, m: String| Err((f, m));
        let seeds = self.seeds.unwrap_or(ensemble::DEFAULT_SEEDS);
        if seeds == 0 || seeds > MAX_SEEDS {
            return bad(
                "seeds".into(),
                format!("must be between 1 and {MAX_SEEDS}, got {seeds}"),
            );
        }
        if let Some(s) = self.screen_seeds {
            if s == 0 || s > seeds {
                return bad(
                    "screen_seeds".into(),
                    format!("must be between 1 and seeds ({seeds}), got {s}"),
                );
            }
        }
        if let Some(f) = self.step_budget_factor {
            if !(f.is_finite() && f >= 1.0) {
                return bad(
                    "step_budget_factor".into(),
                    format!("must be a number >= 1, got {f}"),
                );
            }
        }
        if let Some(f) = self.discriminate_step_budget_factor {
            let max = discriminate::MAX_STEP_BUDGET_FACTOR;
            if !(f.is_finite() && (1.0..=max).contains(&f)) {
                return bad(
                    "discriminate_step_budget_factor".into(),
                    format!("must be a number between 1 and {max}, got {f}"),
                );
            }
        }
        if let Some(a) = self.false_alarm {
            if !(a > 0.0 && a <= 0.5) {
                return bad(
                    "false_alarm".into(),
                    format!("must be in (0, 0.5], got {a}"),
                );
            }
        }
        if let Some(j) = self.null_seeds {
            if !(2..=null::MAX_NULL_SEEDS).contains(&j) {
                return bad(
                    "null_seeds".into(),
                    format!("must be between 2 and {}, got {j}", null::MAX_NULL_SEEDS),
                );
            }
        }
        if let Some(g) = self.grid_points {
            if !(3..=50).contains(&g) {
                return bad(
                    "grid_points".into(),
                    format!("must be between 3 and 50, got {g}"),
                );
            }
        }
        Ok(())
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FittedParam {
    pub name: String,
    pub unit: String,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub value: f64,
    /// The search window.
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub min: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub max: f64,
    /// Whether the value sits on a bound (the optimum may lie beyond it).
    pub at_bound: bool,
    /// For an input: the nominal value of the measurement's conditions.
    #[serde(default)]
    pub nominal: Option<f64>,
    /// Profile-likelihood interval (refined candidates only).
    #[serde(default)]
    pub interval: Option<Interval>,
    /// Where the search window comes from.
    #[serde(default)]
    pub source: String,
}

/// The result for one candidate effect or input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CandidateResult {
    pub rank: usize,
    /// "effect" or "input".
    #[serde(default)]
    pub class: String,
    /// The effect's (or input's) name.
    pub effect: String,
    pub description: String,
    pub literature: String,
    /// The effect as it would be enabled (for an input: its name and fitted value).
    pub enable: EffectSpec,
    pub fitted: Vec<FittedParam>,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub chi2: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub reduced_chi2: f64,
    /// Normalised error left with the effect (same scale as the comparison's).
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub error_left: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_chi2: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_aic: f64,
    /// Effective dBIC (chi^2 scaled by n_eff / n, k ln n_eff).
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_bic: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub share_of_misfit: f64,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub n_eff: f64,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub f_stat: f64,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub p_value: f64,
    /// alpha / m: the p a candidate must beat.
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub p_threshold: f64,
    /// m: candidates tried (the Bonferroni count).
    #[serde(default)]
    pub tests: usize,
    /// p of the improvement against its null distribution from control pseudo-measurements
    /// (`null.rs`); NaN when the candidate was not refined.
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub p_null: f64,
    /// lambda: the mean improvement per parameter this candidate finds on control
    /// pseudo-measurements (1 for white noise alone; more when it absorbs the packing scatter).
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub null_scale: f64,
    /// Control pseudo-measurements behind `null_scale`.
    #[serde(default)]
    pub null_samples: usize,
    /// Each control's improvement Delta_j behind `null_scale` (`null.rs`), in control-seed order
    /// (this and the next two lists are empty when a value could not be computed).
    #[serde(default)]
    pub null_gains: Vec<f64>,
    /// Each control's signed projection on the best trial's response direction, in units of the
    /// combined uncertainty (g^T W r / sqrt(g^T W g)): where the controls sit along this
    /// candidate's response (positive: the candidate's own sign).
    #[serde(default)]
    pub null_projections: Vec<f64>,
    /// Each control's g^T W r_j on the same direction, unnormalised (chi^2 units): the pair
    /// test of `verdict.rs` takes the difference of two candidates' values per control.
    #[serde(default)]
    pub null_cross: Vec<f64>,
    /// The data's signed projection on the same direction (same units as `null_projections`).
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub data_projection: f64,
    /// Goodness of fit of the candidate's residual (p of chi^2 n_eff / n on n_eff - k dof).
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub gof_p: f64,
    pub significant: bool,
    /// The best other tested candidate (effect or input, lowest effective dBIC), if any.
    #[serde(default)]
    pub best_alternative: Option<String>,
    /// This candidate's effective dBIC minus the best alternative's (negative: this one is better).
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub delta_bic_vs_best_alternative: f64,
    /// Significant, and better than the best alternative by more than the tie margin
    /// (`verdict::EQUAL_DELTA_BIC`): the data prefer it to every other candidate.
    #[serde(default)]
    pub significant_vs_best_alternative: bool,
    /// Whether stage 2 refined it (else the value is the best screening point).
    pub refined: bool,
    /// False when every trial gave the same misfit: the measurements do not see this effect.
    pub sensitive: bool,
    /// Best chi^2 at screening (the trial's change at the screening seeds and coarse resolution
    /// added to the full baseline).
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub screened_chi2: f64,
    /// Trials not run because they were over the step budget.
    #[serde(default)]
    pub over_budget: usize,
    pub evaluations: usize,
    /// Full-ensemble trials: parameter values and chi^2 (the profile).
    pub trials: Vec<(Vec<f64>, f64)>,
    /// Where the best fit still fails (worst first).
    #[serde(default)]
    pub residual_where: Vec<String>,
    pub notes: Vec<String>,
    pub words: String,
}

/// The whole diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Diagnosis {
    pub model_effects: Vec<EffectSpec>,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub baseline_chi2: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub baseline_reduced_chi2: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub baseline_error: f64,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub baseline_n_eff: f64,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub baseline_gof_p: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub noise_level: f64,
    pub n: usize,
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Packing seeds of the control pseudo-measurements that calibrate the null (`null.rs`).
    #[serde(default)]
    pub null_seeds: Vec<u64>,
    /// chi^2 of each control pseudo-measurement against the baseline ensemble (where the
    /// baseline's own chi^2 sits among specimens without a missing effect).
    #[serde(default)]
    pub null_baseline_chi2: Vec<f64>,
    /// Baseline members behind the model spread (the ensemble's seeds plus the control seeds,
    /// `ensemble::pooled_sd`).
    #[serde(default)]
    pub spread_members: usize,
    /// The spread's one-sided 95 % upper-confidence factor for that many members.
    #[serde(default = "nan")]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    pub spread_factor: f64,
    /// Step budget of a candidate run of the first measurement (the one trials are probed on).
    #[serde(default)]
    pub step_budget: u64,
    /// Effects, ranked.
    pub candidates: Vec<CandidateResult>,
    /// Uncertain inputs, ranked (a separate class: "check the specimen").
    #[serde(default)]
    pub inputs: Vec<CandidateResult>,
    /// Name of the best significant effect (or input), if any.
    pub best: Option<String>,
    #[serde(default)]
    pub best_class: Option<String>,
    /// Candidates that explain the data as well as the best.
    #[serde(default)]
    pub equals: Vec<String>,
    /// The model's effects plus the best significant *effect* with its fitted values.
    pub suggested_effects: Option<Vec<EffectSpec>>,
    #[serde(default = "default_kind")]
    pub verdict_kind: VerdictKind,
    pub verdict: String,
    #[serde(default)]
    pub discrimination: Option<Discrimination>,
    #[serde(default)]
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub false_alarm: f64,
    pub simulations: usize,
    #[serde(default)]
    pub probes: usize,
}

fn nan() -> f64 {
    f64::NAN
}

fn default_kind() -> VerdictKind {
    VerdictKind::NoEffectNeeded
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
    /// The screening grid: the even grid of [`Axis::grid`] and, with a neutral value inside the
    /// window, a point [`NEAR_NEUTRAL`] of the way from it towards each end (the neutral value
    /// itself is the baseline and not in the list), so a small true shift has a point near it
    /// while the even grid keeps the large ones. Sorted.
    fn screen_grid(self, n: usize, neutral: Option<f64>) -> Vec<f64> {
        let mut out = self.grid(n);
        let tol = 1e-9 * (self.hi - self.lo);
        if let Some(z) = neutral {
            for end in [self.lo, self.hi] {
                if (end - z).abs() > tol {
                    out.push(z + (end - z) * NEAR_NEUTRAL);
                }
            }
            out.retain(|v| (v - z).abs() > tol);
        }
        out.sort_by(f64::total_cmp);
        out.dedup_by(|a, b| (*a - *b).abs() <= tol);
        out
    }
}

/// Offset of the near-neutral screening points, as a fraction of the way from the neutral value
/// to the window's end: 1/8, three octaves below the window (a 3 degC calibration shift in a
/// 0-40 degC window around a 20 degC test has a point at 2.5 degC; the even grid's nearest was
/// 6.7 degC, a 2.1 x stiffer PVB for a true 1.36 x).
const NEAR_NEUTRAL: f64 = 0.125;

/// What a candidate changes.
#[derive(Clone, Copy)]
enum Subject {
    Effect(&'static EffectInfo),
    Input(&'static InputInfo),
}

/// One evaluation: the model's effects (plus a candidate effect), or an input changed.
#[derive(Clone)]
struct Trial {
    effects: Vec<EffectSpec>,
    input: Option<(&'static InputInfo, f64)>,
}

impl Trial {
    fn key(&self) -> String {
        format!(
            "{}|{}",
            serde_json::to_string(&self.effects).unwrap_or_default(),
            self.input
                .map(|(i, f)| format!("{}={f:e}", i.name))
                .unwrap_or_default()
        )
    }
    fn apply(&self, ms: &[Measurement]) -> Result<Vec<Measurement>, String> {
        match self.input {
            None => Ok(ms.to_vec()),
            Some((info, f)) => ms.iter().map(|m| inputs::apply(info, m, f)).collect(),
        }
    }
}

#[derive(Clone)]
struct Score {
    chi2: f64,
    error: f64,
    n_eff: f64,
    cmp: Box<Comparison>,
}

/// A trial made ready to run: its index, its measurements, its ensemble plans.
type Prepared = (
    usize,
    Vec<Measurement>,
    Vec<(usize, usize, usize, crate::input::Plan)>,
);

/// Runs trials (ensembles, probes), memoised by trial, seeds and conditions.
struct Evaluator<'a> {
    simulate: &'a Simulate<'a>,
    memo: Mutex<HashMap<String, Result<Vec<ModelStats>, String>>>,
    done: AtomicUsize,
    probes: AtomicUsize,
    total: AtomicUsize,
    budget: Option<u64>,
    progress: &'a (dyn Fn(usize, usize) + Sync),
}

impl Evaluator<'_> {
    fn run(&self, p: &crate::input::Plan) -> Result<RunResult, String> {
        let r = (self.simulate)(p);
        let d = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let t = self.total.load(Ordering::Relaxed).max(d);
        (self.progress)(d, t);
        r
    }

    /// Steps the full run of `p` would take, from a probe run's time step.
    fn probe_steps(&self, p: &crate::input::Plan) -> Result<u64, String> {
        let mut q = p.clone();
        q.displacement_mm = (p.displacement_mm * PROBE_FRACTION).max(1e-9);
        q.curve_points = q.curve_points.min(10);
        self.probes.fetch_add(1, Ordering::Relaxed);
        let r = (self.simulate)(&q)?;
        let dt = r.diagnostics.dt_s;
        Ok(if dt > 0.0 {
            (p.displacement_mm / p.speed_mm_s / dt).ceil() as u64
        } else {
            u64::MAX
        })
    }

    /// Ensemble statistics of each trial on (its version of) the measurements; with a `budget`,
    /// trials are probed first and those over it not run.
    fn stats(
        &self,
        trials: &[Trial],
        ms: &[Measurement],
        seeds: &[u64],
        budget: Option<u64>,
    ) -> Vec<Result<Vec<ModelStats>, String>> {
        let keys = memo_keys(trials, ms, seeds);
        let todo: Vec<usize> = {
            let memo = self.memo.lock().unwrap();
            (0..trials.len())
                .filter(|&k| !memo.contains_key(&keys[k]) && !keys[..k].contains(&keys[k]))
                .collect()
        };
        let (mut prepared, mut failed) = prepare(trials, &todo, ms, seeds);
        if let Some(budget) = budget {
            prepared = self.drop_over_budget(prepared, budget, &mut failed);
        }
        let members = self.run_members(&prepared, seeds);
        self.memoise(&keys, &prepared, members, failed);
        let memo = self.memo.lock().unwrap();
        keys.iter()
            .map(|k| {
                memo.get(k)
                    .cloned()
                    .unwrap_or_else(|| Err("not evaluated".into()))
            })
            .collect()
    }

    /// Probe each prepared trial (one run: the first measurement's first row at the first seed;
    /// the stable time step is a property of the materials, so one measurement tells the ratio
    /// to the baseline for all) and move the ones whose full run would exceed `budget` steps (the
    /// factor times the baseline's steps on the first measurement), or whose probe fails, to
    /// `failed`.
    fn drop_over_budget(
        &self,
        prepared: Vec<Prepared>,
        budget: u64,
        failed: &mut Vec<(usize, String)>,
    ) -> Vec<Prepared> {
        let firsts: Vec<(usize, usize)> = prepared
            .iter()
            .enumerate()
            .flat_map(|(pi, (_, _, ps))| {
                ps.iter()
                    .enumerate()
                    .filter(|(_, p)| p.0 == 0 && p.1 == 0 && p.2 == 0)
                    .map(move |(j, _)| (pi, j))
            })
            .collect();
        let steps: Vec<(usize, Result<u64, String>)> = firsts
            .par_iter()
            .map(|&(pi, j)| (pi, self.probe_steps(&prepared[pi].2[j].3)))
            .collect();
        let mut over = vec![None; prepared.len()];
        for (pi, s) in steps {
            match s {
                Ok(n) if n > budget => {
                    over[pi] = Some(format!(
                        "{OVER_BUDGET}: a run would take {n} steps, the budget is {budget}"
                    ))
                }
                Err(e) => over[pi] = Some(format!("probe failed: {e}")),
                _ => {}
            }
        }
        let mut keep = vec![];
        for (pi, p) in prepared.into_iter().enumerate() {
            match over[pi].take() {
                Some(e) => failed.push((p.0, e)),
                None => keep.push(p),
            }
        }
        keep
    }

    /// Run every plan of the prepared trials in parallel and sort the results into ensemble
    /// members (per trial: per measurement, per seed); a failed run fails its trial.
    fn run_members(
        &self,
        prepared: &[Prepared],
        seeds: &[u64],
    ) -> Vec<Result<ensemble::Members, String>> {
        let jobs: Vec<(usize, usize, usize, usize)> = prepared
            .iter()
            .enumerate()
            .flat_map(|(pi, (_, _, ps))| ps.iter().enumerate().map(move |(j, p)| (pi, j, p.0, p.1)))
            .collect();
        let runs: Vec<Result<RunResult, String>> = jobs
            .par_iter()
            .map(|&(pi, j, _, _)| self.run(&prepared[pi].2[j].3))
            .collect();
        let mut members: Vec<Result<ensemble::Members, String>> = prepared
            .iter()
            .map(|(_, am, _)| Ok(am.iter().map(|_| vec![Vec::new(); seeds.len()]).collect()))
            .collect();
        for ((pi, _, mi, si), r) in jobs.iter().zip(runs) {
            match (&mut members[*pi], r) {
                (Ok(m), Ok(r)) => m[*mi][*si].push(r),
                (slot @ Ok(_), Err(e)) => *slot = Err(format!("simulation failed: {e}")),
                _ => {}
            }
        }
        members
    }

    /// Store the ensemble statistics of the run trials and the errors of the failed ones.
    fn memoise(
        &self,
        keys: &[String],
        prepared: &[Prepared],
        members: Vec<Result<ensemble::Members, String>>,
        failed: Vec<(usize, String)>,
    ) {
        let mut memo = self.memo.lock().unwrap();
        for ((k, am, _), mem) in prepared.iter().zip(members) {
            let st = mem.and_then(|mem| {
                am.iter()
                    .zip(&mem)
                    .map(|(m, r)| ensemble::model_stats(m, r))
                    .collect::<Result<Vec<_>, _>>()
            });
            memo.insert(keys[*k].clone(), st);
        }
        for (k, e) in failed {
            memo.insert(keys[k].clone(), Err(e));
        }
    }

    /// chi^2 of each trial with the baseline's model spread as fixed weights.
    fn score(
        &self,
        trials: &[Trial],
        ms: &[Measurement],
        seeds: &[u64],
        weights: &[Vec<f64>],
    ) -> Vec<Result<Score, String>> {
        let st = self.stats(trials, ms, seeds, self.budget);
        trials
            .iter()
            .zip(st)
            .map(|(t, s)| {
                let s = s?;
                let am = t.apply(ms)?;
                let c = compare::evaluate_stats(&t.effects, &am, None, &s, Some(weights))?;
                Ok(Score {
                    chi2: c.chi2,
                    error: c.normalised_error,
                    n_eff: c.n_eff,
                    cmp: Box::new(c),
                })
            })
            .collect()
    }
}

/// Memo key of each trial: the trial, the seeds and a fingerprint of the measurements'
/// conditions and ranges.
fn memo_keys(trials: &[Trial], ms: &[Measurement], seeds: &[u64]) -> Vec<String> {
    let fp: String = ms
        .iter()
        .map(|m| {
            format!(
                "{}:{}:{}",
                serde_json::Value::Object(m.conditions.clone()),
                m.x.len(),
                m.x.last().unwrap_or(&0.0)
            )
        })
        .collect::<Vec<_>>()
        .join(";");
    trials
        .iter()
        .map(|t| format!("{}|{seeds:?}|{fp}", t.key()))
        .collect()
}

/// Apply the trials `todo` to the measurements and plan their ensembles; the trials that cannot
/// be applied or planned come back as errors.
fn prepare(
    trials: &[Trial],
    todo: &[usize],
    ms: &[Measurement],
    seeds: &[u64],
) -> (Vec<Prepared>, Vec<(usize, String)>) {
    let mut prepared: Vec<Prepared> = vec![];
    let mut failed: Vec<(usize, String)> = vec![];
    for &k in todo {
        match trials[k]
            .apply(ms)
            .and_then(|am| ensemble::plans(&trials[k].effects, &am, seeds).map(|p| (am, p)))
        {
            Ok((am, p)) => prepared.push((k, am, p)),
            Err(e) => failed.push((k, e)),
        }
    }
    (prepared, failed)
}

/// One candidate during the search.
struct Cand {
    subject: Subject,
    /// Fitted axes: (name, unit, axis, window source); an input has one axis, its factor.
    axes: Vec<(String, String, Axis, String)>,
    /// For an effect: registry parameter index of each axis.
    fit_idx: Vec<usize>,
    /// For an input: nominal value (first measurement).
    nominal: Option<f64>,
    /// Per axis: the value where the candidate is off (`bounds.rs`; an input's factor 1), if it
    /// lies in the window. A trial with every axis there is the baseline.
    neutral: Vec<Option<f64>>,
    start: Vec<f64>,
    screen: Vec<(Vec<f64>, f64)>,
    screen_best: (Vec<f64>, f64),
    full: Vec<(Vec<f64>, f64)>,
    best: Option<(Vec<f64>, Score)>,
    notes: Vec<String>,
    over_budget: usize,
    refined: bool,
}

impl Cand {
    fn name(&self) -> &'static str {
        match self.subject {
            Subject::Effect(i) => i.name,
            Subject::Input(i) => i.name,
        }
    }
    fn params_with(&self, values: &[f64]) -> BTreeMap<String, f64> {
        let Subject::Effect(info) = self.subject else {
            return BTreeMap::new();
        };
        let mut p: BTreeMap<String, f64> = info
            .params
            .iter()
            .map(|q| (q.name.to_string(), q.default))
            .collect();
        for (pi, v) in self.fit_idx.iter().zip(values) {
            p.insert(info.params[*pi].name.to_string(), *v);
        }
        p
    }
    /// Whether `values` is the neutral point (every axis at its neutral value).
    fn is_neutral(&self, values: &[f64]) -> bool {
        !self.neutral.is_empty()
            && self
                .neutral
                .iter()
                .zip(values)
                .all(|(z, v)| z.is_some_and(|z| (z - v).abs() <= 1e-12 * z.abs().max(1.0)))
    }
    fn trial(&self, model: &[EffectSpec], values: &[f64]) -> Trial {
        if self.is_neutral(values) {
            // the candidate is off: the baseline itself (memoised, no new runs)
            return Trial {
                effects: model.to_vec(),
                input: None,
            };
        }
        match self.subject {
            Subject::Effect(info) => {
                let mut effects = model.to_vec();
                effects.push(EffectSpec {
                    name: info.name.into(),
                    params: self.params_with(values),
                });
                Trial {
                    effects,
                    input: None,
                }
            }
            Subject::Input(info) => Trial {
                effects: model.to_vec(),
                input: Some((info, values[0])),
            },
        }
    }
    /// Record a full-ensemble trial (the profile).
    fn record(&mut self, v: Vec<f64>, r: Result<Score, String>) {
        match r {
            Ok(s) => {
                self.full.push((v.clone(), s.chi2));
                if self.best.as_ref().is_none_or(|b| s.chi2 < b.1.chi2) {
                    self.best = Some((v, s));
                }
            }
            Err(e) => self.failed(&v, e),
        }
    }
    /// Record a screening trial (its chi^2).
    fn record_screen(&mut self, v: Vec<f64>, r: Result<f64, String>) {
        match r {
            Ok(chi2) => {
                self.screen.push((v.clone(), chi2));
                if chi2 < self.screen_best.1 {
                    self.screen_best = (v, chi2);
                }
            }
            Err(e) => self.failed(&v, e),
        }
    }
    fn failed(&mut self, v: &[f64], e: String) {
        if e.starts_with(OVER_BUDGET) {
            self.over_budget += 1;
        }
        if self.notes.len() < 3 {
            self.notes.push(format!("trial {v:?}: {e}"));
        }
    }
    /// The sorted values of axis `j` the search steps between: the screening grid (for the first
    /// axis, else the axis's grid) and the neutral value.
    fn axis_points(&self, j: usize, grid_n: usize) -> Vec<f64> {
        let ax = self.axes[j].2;
        let mut pts = ax.screen_grid(grid_n, self.neutral[j]);
        pts.extend(self.neutral[j]);
        pts.sort_by(f64::total_cmp);
        pts.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
        pts
    }
    fn current(&self) -> Vec<f64> {
        self.best
            .as_ref()
            .map(|b| b.0.clone())
            .unwrap_or_else(|| self.screen_best.0.clone())
    }
}

fn build_cands(
    model: &[EffectSpec],
    ms: &[Measurement],
    opts: &DiagnoseOptions,
) -> Result<Vec<Cand>, String> {
    let effects: Vec<&'static EffectInfo> = match &opts.candidates {
        Some(list) => list
            .iter()
            .filter_map(|n| registry().iter().find(|r| r.name == n))
            .collect(),
        None => registry()
            .iter()
            .filter(|r| !model.iter().any(|e| e.name == r.name))
            .collect(),
    };
    let ins: Vec<&'static InputInfo> = match &opts.inputs {
        Some(list) => list.iter().filter_map(|n| inputs::input(n)).collect(),
        None => INPUTS.iter().collect(),
    };
    let blank = |subject| Cand {
        subject,
        axes: vec![],
        fit_idx: vec![],
        nominal: None,
        neutral: vec![],
        start: vec![],
        screen: vec![],
        screen_best: (vec![], f64::INFINITY),
        full: vec![],
        best: None,
        notes: vec![],
        over_budget: 0,
        refined: false,
    };
    let p0 = ms[0]
        .plan(&[], 0)
        .map_err(|e| format!("measurement `{}`: {}: {}", ms[0].name, e.field, e.message))?;
    let mut out = vec![];
    for info in effects {
        let mut c = blank(Subject::Effect(info));
        for (k, q) in info.params.iter().enumerate().filter(|(_, q)| q.fit) {
            let user = opts
                .bounds
                .get(info.name)
                .and_then(|b| b.get(q.name))
                .copied();
            let win = bounds::window(info.name, q.name);
            let ([lo, hi], source) = match (user, win) {
                (Some(b), _) => (b, "the request".to_string()),
                (None, Some(w)) => ([w.min, w.max], w.source.to_string()),
                (None, None) => ([q.min, q.max], "the registry bounds".to_string()),
            };
            let ax = Axis {
                lo,
                hi,
                log: lo > 0.0 && hi / lo >= 100.0,
            };
            let z = bounds::window(info.name, q.name)
                .and_then(|w| w.neutral_value(&p0))
                .filter(|z| (lo..=hi).contains(z));
            c.axes.push((q.name.into(), q.unit.into(), ax, source));
            c.neutral.push(z);
            c.fit_idx.push(k);
            c.start.push(q.default.clamp(lo, hi));
        }
        out.push(c);
    }
    let plans: Vec<crate::input::Plan> = ms.iter().filter_map(|m| m.plan(&[], 0).ok()).collect();
    for info in ins {
        // the nominal value of the first measurement whose specimen has the input (`inputs.rs`);
        // an input no measurement has is not a candidate
        let Some(p) = plans.iter().find(|p| info.tests.contains(&p.test.as_str())) else {
            continue;
        };
        let mut c = blank(Subject::Input(info));
        let ax = Axis {
            lo: info.lo_factor,
            hi: info.hi_factor,
            log: false,
        };
        c.axes
            .push((info.name.into(), info.unit.into(), ax, info.source.into()));
        c.nominal = Some(inputs::nominal(info, p));
        c.neutral.push(Some(1.0));
        c.start.push(1.0);
        out.push(c);
    }
    Ok(out)
}

/// Search context of stage 2.
struct Refine<'a> {
    model: &'a [EffectSpec],
    ms: &'a [Measurement],
    seeds: &'a [u64],
    weights: &'a [Vec<f64>],
    grid_n: usize,
    iters: usize,
}

/// Stage 2 for one candidate, per parameter (coordinate descent): the full ensemble at the
/// screening best and its neighbours among the screening points and the neutral value, walking
/// on while the best is at an edge of what was evaluated (these are the profile for the
/// interval), then golden section in the bracket around the best point.
fn refine(c: &mut Cand, ev: &Evaluator, r: &Refine) {
    for j in 0..c.axes.len() {
        let ax = c.axes[j].2;
        let pts = c.axis_points(j, r.grid_n);
        let base = c.current();
        let k0 = nearest(&pts, base[j]);
        let mut f: Vec<Option<f64>> = vec![None; pts.len()];
        let mut todo = vec![k0.saturating_sub(1), k0, (k0 + 1).min(pts.len() - 1)];
        let mut kbest = k0;
        loop {
            todo.retain(|&k| f[k].is_none());
            todo.dedup();
            if todo.is_empty() {
                break;
            }
            let vs: Vec<Vec<f64>> = todo
                .iter()
                .map(|&k| {
                    let mut v = base.clone();
                    v[j] = pts[k];
                    v
                })
                .collect();
            let ts: Vec<Trial> = vs.iter().map(|v| c.trial(r.model, v)).collect();
            for ((v, s), &k) in vs
                .into_iter()
                .zip(ev.score(&ts, r.ms, r.seeds, r.weights))
                .zip(&todo)
            {
                f[k] = Some(s.as_ref().map(|s| s.chi2).unwrap_or(f64::INFINITY));
                c.record(v, s);
            }
            kbest = (0..pts.len())
                .filter(|&k| f[k].is_some())
                .min_by(|&a, &b| f[a].unwrap().total_cmp(&f[b].unwrap()))
                .unwrap_or(k0);
            todo = vec![kbest.saturating_sub(1), (kbest + 1).min(pts.len() - 1)];
        }
        let (mut a, mut b) = (
            ax.u_of(pts[kbest.saturating_sub(1)]),
            ax.u_of(pts[(kbest + 1).min(pts.len() - 1)]),
        );
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let eval = |c: &mut Cand, u: f64| -> f64 {
            let mut v = c.current();
            v[j] = ax.value_at(u);
            let s = ev
                .score(&[c.trial(r.model, &v)], r.ms, r.seeds, r.weights)
                .remove(0);
            let f = s.as_ref().map(|s| s.chi2).unwrap_or(f64::INFINITY);
            c.record(v, s);
            f
        };
        let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
        let (mut f1, mut f2) = (eval(c, x1), eval(c, x2));
        for _ in 2..r.iters {
            if f1 < f2 {
                b = x2;
                (x2, f2) = (x1, f1);
                x1 = b - g * (b - a);
                f1 = eval(c, x1);
            } else {
                a = x1;
                (x1, f1) = (x2, f2);
                x2 = a + g * (b - a);
                f2 = eval(c, x2);
            }
        }
    }
    c.refined = true;
}

/// Index of the value in `pts` nearest to `v`.
fn nearest(pts: &[f64], v: f64) -> usize {
    pts.iter()
        .enumerate()
        .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
        .map(|x| x.0)
        .unwrap_or(0)
}

fn sensitive(trials: &[(Vec<f64>, f64)]) -> bool {
    let f: Vec<f64> = trials
        .iter()
        .map(|t| t.1)
        .filter(|x| x.is_finite())
        .collect();
    let (lo, hi) = f
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    f.len() > 1 && hi - lo > 1e-9 * hi.abs().max(1.0)
}

/// Baseline figures the candidates are tested against.
struct Base {
    chi2: f64,
    n: f64,
    error: f64,
}

/// Tests, interval and words of one candidate (see the module header for the formulas).
fn result_of(
    c: &Cand,
    base: &Base,
    alpha: f64,
    tests: usize,
    nf: Option<NullFit>,
    shifts: &[Vec<(f64, f64)>],
) -> CandidateResult {
    let k = c.axes.len().max(1);
    let scale = c.nominal.unwrap_or(1.0);
    let values = c.current();
    let sens = sensitive(if c.refined { &c.full } else { &c.screen });
    let (chi2, err, ne, cmp) = match &c.best {
        Some((_, s)) => (s.chi2, s.error, s.n_eff, Some(&s.cmp)),
        None => (c.screen_best.1, f64::NAN, f64::NAN, None),
    };
    let d = chi2 - base.chi2;
    let p_threshold = alpha / tests.max(1) as f64;
    let sig = significance(
        chi2,
        ne,
        k,
        cmp.is_some(),
        sens,
        base,
        p_threshold,
        nf.as_ref(),
    );
    let delta = intervals::threshold(base.n, ne, chi2, k);
    // the profile: the refined trials plus the baseline, the trial at the neutral value (known,
    // no run), which bounds a strong effect's interval on its neutral side
    let mut profile = c.full.clone();
    let neutral: Option<Vec<f64>> = c.neutral.iter().copied().collect();
    if let Some(z) = neutral.filter(|z| !z.is_empty() && !c.full.iter().any(|t| c.is_neutral(&t.0)))
    {
        profile.push((z, base.chi2));
    }
    let fitted = fitted_params(c, &profile, &values, scale, ne, delta, shifts);
    let (class, description, literature, enable) = subject_entry(c, &values, scale);
    let notes = candidate_notes(c, &fitted, sens);
    let words = candidate_words(c, base, chi2, ne, &sig, sens, &fitted);
    CandidateResult {
        rank: 0,
        class: class.into(),
        effect: c.name().into(),
        description: description.into(),
        literature: literature.into(),
        enable,
        fitted,
        chi2,
        reduced_chi2: chi2 / base.n,
        error_left: err,
        delta_chi2: d,
        delta_aic: d + 2.0 * k as f64,
        delta_bic: sig.dbic,
        share_of_misfit: sig.share,
        n_eff: ne,
        f_stat: sig.f_stat,
        p_value: sig.p,
        p_threshold: sig.p_threshold,
        tests,
        p_null: sig.p_null,
        null_scale: nf.as_ref().map_or(f64::NAN, |n| n.lambda),
        null_samples: nf.as_ref().map_or(0, |n| n.samples),
        null_gains: nf.as_ref().map(|n| finite(&n.gains)).unwrap_or_default(),
        null_projections: nf
            .as_ref()
            .map(|n| finite(&n.projections))
            .unwrap_or_default(),
        null_cross: nf.as_ref().map(|n| finite(&n.cross)).unwrap_or_default(),
        data_projection: nf.as_ref().map_or(f64::NAN, |n| n.data_projection),
        gof_p: sig.gof_p,
        significant: sig.significant,
        best_alternative: None,
        delta_bic_vs_best_alternative: f64::NAN,
        significant_vs_best_alternative: false,
        refined: c.refined,
        sensitive: sens,
        screened_chi2: c.screen_best.1,
        over_budget: c.over_budget,
        evaluations: c.screen.len() + c.full.len(),
        trials: c.full.clone(),
        residual_where: cmp
            .map(|c| c.where_it_fails.words.iter().take(3).cloned().collect())
            .unwrap_or_default(),
        notes,
        words,
    }
}

/// The values if all are finite, else none: a NaN would be written as null, which a list of
/// numbers cannot read back (and the per-control order must hold).
fn finite(v: &[f64]) -> Vec<f64> {
    if v.iter().all(|x| x.is_finite()) {
        v.to_vec()
    } else {
        vec![]
    }
}

/// A candidate's test figures against the baseline.
struct Significance {
    f_stat: f64,
    p: f64,
    p_null: f64,
    p_threshold: f64,
    significant: bool,
    dbic: f64,
    gof_p: f64,
    share: f64,
}

/// Tests of a candidate with `k` parameters and best `chi2` against the Bonferroni
/// `p_threshold`: with a null fit (`nf`, the usual case), the larger p of the null-calibrated test
/// (`null.rs`) and the F test; without one, the larger of the likelihood-ratio and F tests. Also
/// the effective dBIC, goodness of fit and share of the misfit beyond noise.
#[allow(clippy::too_many_arguments)]
fn significance(
    chi2: f64,
    ne: f64,
    k: usize,
    fitted: bool,
    sens: bool,
    base: &Base,
    p_threshold: f64,
    nf: Option<&NullFit>,
) -> Significance {
    let d = chi2 - base.chi2;
    let dof2 = (ne - k as f64).max(1.0);
    let p_null = nf.map_or(f64::NAN, |n| null::p_value(-d, k, n.lambda, n.samples));
    let (f_stat, p) = if fitted && d < 0.0 && chi2 > 0.0 {
        let f = -d * dof2 / (k as f64 * chi2);
        let p_f = stats::f_sf(f, k as f64, dof2);
        let other = if p_null.is_finite() {
            p_null
        } else {
            1.0 - stats::chi2_cdf(-d * ne / base.n, k as f64)
        };
        (f, p_f.max(other))
    } else if fitted {
        (0.0, 1.0)
    } else {
        (f64::NAN, f64::NAN)
    };
    let significant = sens && p.is_finite() && p < p_threshold;
    let dbic = if ne.is_finite() {
        d * ne / base.n + k as f64 * ne.ln()
    } else {
        f64::NAN
    };
    let gof_p = if ne.is_finite() {
        1.0 - stats::chi2_cdf(chi2 * ne / base.n, dof2)
    } else {
        f64::NAN
    };
    let excess = base.chi2 - base.n;
    let share = if excess > 0.0 && chi2.is_finite() {
        ((base.chi2 - chi2) / excess).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Significance {
        f_stat,
        p,
        p_null,
        p_threshold,
        significant,
        dbic,
        gof_p,
        share,
    }
}

/// The fitted values of a candidate in physical units, with intervals from the `profile` trials
/// at chi^2 rise `delta` widened by the controls' packing (shift, gain) per parameter once it is refined.
fn fitted_params(
    c: &Cand,
    profile: &[(Vec<f64>, f64)],
    values: &[f64],
    scale: f64,
    ne: f64,
    delta: f64,
    shifts: &[Vec<(f64, f64)>],
) -> Vec<FittedParam> {
    c.axes
        .iter()
        .enumerate()
        .map(|(j, (name, unit, ax, source))| {
            let v = values.get(j).copied().unwrap_or(f64::NAN);
            let tol = 1e-6 * (ax.hi - ax.lo);
            let interval = if c.refined && ne.is_finite() {
                let sh = shifts.get(j).map_or(&[][..], |s| s);
                intervals::calibrated_interval(profile, j, (ax.lo, ax.hi), delta, sh)
                    .map(|i| i.scaled(scale))
            } else {
                None
            };
            FittedParam {
                name: name.clone(),
                unit: unit.clone(),
                value: v * scale,
                min: ax.lo * scale,
                max: ax.hi * scale,
                at_bound: v <= ax.lo + tol || v >= ax.hi - tol,
                nominal: c.nominal,
                interval,
                source: source.clone(),
            }
        })
        .collect()
}

/// Class, description, literature and the effect spec that enables a candidate at `values`.
fn subject_entry(
    c: &Cand,
    values: &[f64],
    scale: f64,
) -> (&'static str, &'static str, &'static str, EffectSpec) {
    match c.subject {
        Subject::Effect(info) => (
            "effect",
            info.description,
            info.literature,
            EffectSpec {
                name: info.name.into(),
                params: c.params_with(values),
            },
        ),
        Subject::Input(info) => (
            "input",
            info.description,
            info.source,
            EffectSpec {
                name: info.name.into(),
                params: [("value".to_string(), values[0] * scale)].into(),
            },
        ),
    }
}

/// The candidate's notes plus warnings on bound-hitting fits and trials over the step budget.
fn candidate_notes(c: &Cand, fitted: &[FittedParam], sens: bool) -> Vec<String> {
    let mut notes = c.notes.clone();
    if fitted.iter().any(|f| f.at_bound) && sens {
        notes.push("a fitted value sits on its window's bound: the optimum may lie outside the range tried".into());
    }
    if c.over_budget > 0 {
        notes.push(format!(
            "{} trial(s) were outside the practical range (over the step budget) and not run",
            c.over_budget
        ));
    }
    notes
}

/// The fitted values in words, with their 95 % intervals or why there is none.
fn fitted_values_words(fitted: &[FittedParam]) -> String {
    fitted
        .iter()
        .map(|f| {
            let iv = match &f.interval {
                Some(i) if i.identifiable => format!(" (95 %: {:.4}-{:.4})", i.lo, i.hi),
                Some(_) => {
                    " (not identifiable: the interval spans the window or the response is flat)"
                        .into()
                }
                None => String::new(),
            };
            format!(
                "{} = {:.4}{}{iv}",
                f.name,
                f.value,
                if f.unit == "1" {
                    String::new()
                } else {
                    format!(" {}", f.unit)
                }
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One sentence on a candidate: screened out, insensitive, or its fit and test figures.
fn candidate_words(
    c: &Cand,
    base: &Base,
    chi2: f64,
    ne: f64,
    sig: &Significance,
    sens: bool,
    fitted: &[FittedParam],
) -> String {
    let fv = fitted_values_words(fitted);
    if !c.refined {
        format!("{}: screened out (best screening chi^2 {:.1} against the baseline's; not among the refined candidates)", c.name(), c.screen_best.1)
    } else if !sens {
        format!(
            "{}: the measurements do not respond to it over the window tried",
            c.name()
        )
    } else {
        format!(
            "{} ({fv}): chi^2 {:.1} -> {:.1} (n = {}, n_eff = {:.1}), F = {:.2}, p = {:.2e} (the larger of the likelihood-ratio and F tests) (needs < {:.4}), effective dBIC {:+.1}, {:.0} % of the misfit beyond noise: {}",
            c.name(), base.chi2, chi2, base.n, ne, sig.f_stat, sig.p, sig.p_threshold, sig.dbic, 100.0 * sig.share,
            if sig.significant { "significant" } else { "not significant" }
        )
    }
}

fn rank(v: &mut [CandidateResult]) {
    v.sort_by(|a, b| {
        (!a.refined)
            .cmp(&!b.refined)
            .then((!a.sensitive).cmp(&!b.sensitive))
            .then(a.delta_bic.total_cmp(&b.delta_bic))
            .then(a.screened_chi2.total_cmp(&b.screened_chi2))
    });
    for (k, r) in v.iter_mut().enumerate() {
        r.rank = k + 1;
    }
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Diagnose which effect (or wrong input), added to `model`, best explains the measurements.
/// Long because it is the one place the stages are sequenced; each stage is a call.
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
    opts.validate(model).map_err(|(f, m)| format!("{f}: {m}"))?;
    let grid_n = opts.grid_points.unwrap_or(DEFAULT_GRID_POINTS);
    let iters = opts.refine_iterations.unwrap_or(5).clamp(2, 60);
    let top = opts.refine_top.unwrap_or(3);
    let nseeds = opts.seeds.unwrap_or(ensemble::DEFAULT_SEEDS);
    let first = opts.first_seed.unwrap_or(1);
    let seeds: Vec<u64> = (0..nseeds as u64).map(|k| first.wrapping_add(k)).collect();
    let screen: Vec<u64> = seeds[..opts.screen_seeds.unwrap_or(1).min(nseeds)].to_vec();
    let alpha = opts.false_alarm.unwrap_or(FALSE_ALARM);
    let mut cands = build_cands(model, ms, opts)?;
    let rows: usize = ms.iter().map(|m| m.rows()).sum();
    let mut ev = Evaluator {
        simulate,
        memo: Mutex::new(HashMap::new()),
        done: AtomicUsize::new(0),
        probes: AtomicUsize::new(0),
        total: AtomicUsize::new(0),
        budget: None,
        progress,
    };
    let null_n = opts.null_seeds.unwrap_or(null::DEFAULT_NULL_SEEDS);
    let null_seeds: Vec<u64> = (0..null_n as u64)
        .map(|j| first.wrapping_add(null::NULL_SEED_OFFSET + j))
        .collect();
    let est = rows
        * (nseeds
            + null_n
            + (cands.len() * grid_n + 1) * screen.len()
            + 2 * top * (3 + iters) * nseeds);
    ev.total.store(est, Ordering::Relaxed);
    // baseline: the full ensemble and the control specimens of the null (`null.rs`), the
    // baseline on other seeds: together they estimate the model's spread, the fixed model
    // uncertainty of every trial
    let base_trial = Trial {
        effects: model.to_vec(),
        input: None,
    };
    let base_stats = ev
        .stats(std::slice::from_ref(&base_trial), ms, &seeds, None)
        .remove(0)
        .map_err(|e| format!("baseline model: {e}"))?;
    let ctl_stats = control_runs(&ev, &base_trial, ms, &null_seeds)?;
    let weights = pooled_weights(ms, &base_stats, &ctl_stats, None);
    let spread_members = nseeds + ctl_stats.len();
    let base_cmp = compare::evaluate_stats(model, ms, None, &base_stats, Some(&weights))?;
    // the budget of a run of the first measurement, the one every trial is probed on
    let base_steps = base_stats[0].steps;
    let factor = opts.step_budget_factor.unwrap_or(STEP_BUDGET_FACTOR);
    let budget = ((base_steps.max(1) as f64) * factor).ceil() as u64;
    ev.budget = Some(budget);
    let base = Base {
        chi2: base_cmp.chi2,
        n: base_cmp.n as f64,
        error: base_cmp.normalised_error,
    };
    let ne0 = base_cmp.n_eff;
    let base_gof_p = 1.0 - stats::chi2_cdf(base.chi2 * ne0 / base.n, ne0.max(1.0));
    let ctl = controls(ms, &null_seeds, &ctl_stats, &base_stats);
    // stage 1: screening (coarse resolution, the screening seeds)
    let sc = Screen {
        model,
        ms,
        seeds: &screen,
        weights: &weights,
        base: &base_stats,
        grid_n,
        factor,
    };
    screening(&mut cands, &ev, &sc)?;
    let base_screen = base.chi2;
    // stage 2: the best effects and the best inputs that beat the baseline at screening
    let pick = |want_input: bool| -> Vec<usize> {
        let mut o: Vec<usize> = (0..cands.len())
            .filter(|&k| matches!(cands[k].subject, Subject::Input(_)) == want_input)
            .filter(|&k| sensitive(&cands[k].screen) && cands[k].screen_best.1 < base_screen)
            .collect();
        o.sort_by(|&a, &b| cands[a].screen_best.1.total_cmp(&cands[b].screen_best.1));
        o.truncate(top);
        o
    };
    let chosen: Vec<usize> = pick(false).into_iter().chain(pick(true)).collect();
    let rf = Refine {
        model,
        ms,
        seeds: &seeds,
        weights: &weights,
        grid_n,
        iters,
    };
    cands
        .par_iter_mut()
        .enumerate()
        .filter(|(k, _)| chosen.contains(k))
        .for_each(|(_, c)| refine(c, &ev, &rf));
    let tests = cands.len();
    let mut results: Vec<CandidateResult> = cands
        .iter()
        .map(|c| {
            let nf = c.refined.then(|| null_fit(c, &ev, &rf, &ctl, &base_stats));
            let shifts = if c.refined {
                packing_shifts(c, &ev, &rf, &ctl_stats, &base_stats)
            } else {
                vec![]
            };
            result_of(c, &base, alpha, tests, nf, &shifts)
        })
        .collect();
    best_alternatives(&mut results);
    let (mut effects, mut ins): (Vec<CandidateResult>, Vec<CandidateResult>) =
        results.into_iter().partition(|r| r.class == "effect");
    rank(&mut effects);
    rank(&mut ins);
    let all: Vec<&CandidateResult> = effects.iter().chain(&ins).collect();
    let dec = verdict::decide(
        base_gof_p,
        base.chi2 / base.n,
        &base_cmp.where_it_fails.words,
        &all,
    );
    let mut verdict_words = dec.words.clone();
    let discrimination = match (dec.kind, opts.discriminate.unwrap_or(true)) {
        (VerdictKind::Equal, true) => {
            let names = [dec.best.clone().unwrap_or_default(), dec.equals[0].clone()];
            let tr: Vec<Trial> = names
                .iter()
                .filter_map(|n| cands.iter().find(|c| c.name() == n))
                .map(|c| c.trial(model, &c.current()))
                .collect();
            let factor = opts
                .discriminate_step_budget_factor
                .unwrap_or(discriminate::DEFAULT_STEP_BUDGET_FACTOR);
            discriminating(&ev, &tr, names, ms, &base_stats, &seeds, factor)
        }
        _ => None,
    };
    if let Some(d) = &discrimination {
        verdict_words = format!("{verdict_words}. {}", d.words);
    }
    let suggested_effects = match dec.best_class.as_deref() {
        Some("effect") => effects
            .iter()
            .find(|c| Some(&c.effect) == dec.best.as_ref())
            .map(|r| {
                let mut v = model.to_vec();
                v.push(r.enable.clone());
                v
            }),
        _ => None,
    };
    let noise_level = ms
        .iter()
        .map(|m| rms(&m.sd) / rms(&m.y).max(1e-300))
        .sum::<f64>()
        / ms.len() as f64;
    Ok(Diagnosis {
        model_effects: model.to_vec(),
        baseline_chi2: base.chi2,
        baseline_reduced_chi2: base.chi2 / base.n,
        baseline_error: base.error,
        baseline_n_eff: ne0,
        baseline_gof_p: base_gof_p,
        noise_level,
        n: base_cmp.n,
        seeds,
        null_seeds,
        null_baseline_chi2: ctl.iter().map(|c| c.chi2_0).collect(),
        spread_members,
        spread_factor: ensemble::spread_factor(spread_members),
        step_budget: budget,
        candidates: effects,
        inputs: ins,
        best: dec.best,
        best_class: dec.best_class,
        equals: dec.equals,
        suggested_effects,
        verdict_kind: dec.kind,
        verdict: verdict_words,
        discrimination,
        false_alarm: alpha,
        simulations: ev.done.load(Ordering::Relaxed),
        probes: ev.probes.load(Ordering::Relaxed),
    })
}

/// One control pseudo-measurement: the baseline on a packing seed outside the model ensemble
/// plus noise of the measurement's uncertainty (`null.rs`), with its chi^2 against the baseline.
struct Control {
    /// Values per measurement on the measured points.
    y: Vec<Vec<f64>>,
    /// The model spread per measurement pooled without this control (leave-one-out): a control
    /// is scored as the data are, with a spread it did not help estimate.
    w: Vec<Vec<f64>>,
    chi2_0: f64,
}

/// The null scale of one candidate: lambda from `samples` control improvements, with the
/// figures behind it (per-control gains and signed projections, the data's projection).
#[derive(Clone)]
struct NullFit {
    lambda: f64,
    samples: usize,
    gains: Vec<f64>,
    projections: Vec<f64>,
    cross: Vec<f64>,
    data_projection: f64,
}

/// Run the baseline on the control seeds (one single-seed prediction per seed).
fn control_runs(
    ev: &Evaluator,
    base: &Trial,
    ms: &[Measurement],
    seeds: &[u64],
) -> Result<Vec<Vec<ModelStats>>, String> {
    seeds
        .par_iter()
        .map(|&s| {
            ev.stats(std::slice::from_ref(base), ms, &[s], None)
                .remove(0)
                .map_err(|e| format!("control seed {s}: {e}"))
        })
        .collect()
}

/// The model spread per measurement, pooled over the ensemble's members and the controls (all
/// the baseline, `ensemble::pooled_sd`): the fixed weights of the diagnosis; without control
/// `skip` for that control's own score.
fn pooled_weights(
    ms: &[Measurement],
    base: &[ModelStats],
    ctl: &[Vec<ModelStats>],
    skip: Option<usize>,
) -> Vec<Vec<f64>> {
    ms.iter()
        .enumerate()
        .map(|(i, m)| {
            let sets: Vec<&ModelStats> = std::iter::once(&base[i])
                .chain(
                    ctl.iter()
                        .enumerate()
                        .filter(|(j, _)| Some(*j) != skip)
                        .map(|(_, c)| &c[i]),
                )
                .collect();
            ensemble::pooled_sd(m, &sets)
        })
        .collect()
}

/// The control pseudo-measurements: each control run plus noise of the measurement's
/// uncertainty (`null.rs`), with its chi^2 against the baseline on the spread pooled without it.
fn controls(
    ms: &[Measurement],
    seeds: &[u64],
    ctl: &[Vec<ModelStats>],
    base_stats: &[ModelStats],
) -> Vec<Control> {
    ctl.iter()
        .zip(seeds)
        .enumerate()
        .map(|(j, (st, &seed))| {
            let mut rng = null::Normal::new(seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
            let y: Vec<Vec<f64>> = ms
                .iter()
                .zip(st)
                .map(|(m, s)| null::with_noise(&s.mean, &m.sd, &mut rng))
                .collect();
            let w = pooled_weights(ms, base_stats, ctl, Some(j));
            let chi2_0 = control_chi2(&y, ms, base_stats, &w);
            Control { y, w, chi2_0 }
        })
        .collect()
}

/// Stage 1 context.
struct Screen<'a> {
    model: &'a [EffectSpec],
    ms: &'a [Measurement],
    seeds: &'a [u64],
    weights: &'a [Vec<f64>],
    /// The full baseline ensemble on the measurements.
    base: &'a [ModelStats],
    grid_n: usize,
    /// Step budget factor.
    factor: f64,
}

/// The measurements at coarse resolution (unchanged when they are coarse already).
fn coarse(ms: &[Measurement]) -> Vec<Measurement> {
    ms.iter()
        .map(|m| {
            let mut c = m.clone();
            c.conditions
                .insert("resolution".into(), serde_json::Value::from("coarse"));
            c
        })
        .collect()
}

/// Stage 1: every candidate on its screening grid and at its neutral value (the baseline, free),
/// with the screening seeds at coarse resolution (multi-fidelity). A trial's prediction is the
/// full baseline's mean plus the change the candidate makes to the screening baseline (same
/// seeds, same resolution), mu_0 + (mu_t,s - mu_0,s): the screening seeds' packing and the
/// resolution largely cancel in the change, and the chi^2 is on the diagnosis's weights, so a
/// candidate beats the baseline at screening when its change moves the full baseline towards
/// the data. Trials over the step budget (the factor times the screening baseline's steps on
/// the first measurement) are not run.
fn screening(cands: &mut [Cand], ev: &Evaluator, sc: &Screen) -> Result<(), String> {
    let cms = coarse(sc.ms);
    let base_trial = Trial {
        effects: sc.model.to_vec(),
        input: None,
    };
    let sbase = ev
        .stats(std::slice::from_ref(&base_trial), &cms, sc.seeds, None)
        .remove(0)
        .map_err(|e| format!("baseline model (screening): {e}"))?;
    let budget = ((sbase[0].steps.max(1) as f64) * sc.factor).ceil() as u64;
    let mut trials = vec![];
    let mut owners = vec![];
    for (ci, c) in cands.iter().enumerate() {
        for g in c.axis_points(0, sc.grid_n) {
            let mut v = c.start.clone();
            v[0] = g;
            trials.push(c.trial(sc.model, &v));
            owners.push((ci, v));
        }
    }
    let st = ev.stats(&trials, &cms, sc.seeds, Some(budget));
    for ((ci, v), s) in owners.into_iter().zip(st) {
        let chi2 = s.map(|st| {
            sc.ms
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    let pred: Vec<f64> = (0..m.y.len())
                        .map(|j| sc.base[i].mean[j] + st[i].mean[j] - sbase[i].mean[j])
                        .collect();
                    null::chi2(&m.y, &pred, &m.sd, &sc.weights[i])
                })
                .sum::<f64>()
        });
        cands[ci].record_screen(v, chi2);
    }
    Ok(())
}

/// chi^2 of a control's values against model statistics, on the diagnosis's fixed weights.
fn control_chi2(
    y: &[Vec<f64>],
    ms: &[Measurement],
    st: &[ModelStats],
    weights: &[Vec<f64>],
) -> f64 {
    y.iter()
        .zip(ms)
        .zip(st.iter().zip(weights))
        .map(|((y, m), (s, w))| null::chi2(y, &s.mean, &m.sd, w))
        .sum()
}

/// The null scale of a refined candidate: its best improvement on every control, along the
/// response directions of the full-ensemble trials of its search (memoised: no new runs), see
/// `null.rs`.
fn null_fit(c: &Cand, ev: &Evaluator, r: &Refine, ctl: &[Control], base: &[ModelStats]) -> NullFit {
    let ts: Vec<Trial> = c.full.iter().map(|(v, _)| c.trial(r.model, v)).collect();
    let st: Vec<Vec<ModelStats>> = ev
        .stats(&ts, r.ms, r.seeds, None)
        .into_iter()
        .filter_map(Result::ok)
        .collect();
    // inverse combined variances on a control's own (leave-one-out) spread, flattened
    let inverse = |weights: &[Vec<f64>]| -> Vec<f64> {
        r.ms.iter()
            .zip(weights)
            .flat_map(|(m, wm)| {
                m.sd.iter()
                    .zip(wm)
                    .map(|(u, s)| 1.0 / (u * u + s * s).max(1e-300))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let mu0: Vec<Vec<f64>> = base.iter().map(|s| s.mean.clone()).collect();
    // a trial's response direction: its ensemble means less the baseline's, curve after curve
    let direction = |s: &[ModelStats]| -> Vec<f64> {
        s.iter()
            .zip(&mu0)
            .flat_map(|(s, m0)| {
                s.mean
                    .iter()
                    .zip(m0)
                    .map(|(a, b)| a - b)
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let dirs: Vec<Vec<f64>> = st.iter().map(|s| direction(s)).collect();
    // the best trial's direction (the fitted response), for the signed projections
    let best_dir: Option<Vec<f64>> = ev
        .stats(&[c.trial(r.model, &c.current())], r.ms, r.seeds, None)
        .remove(0)
        .ok()
        .map(|s| direction(&s));
    // (g^T W r, sqrt(g^T W g)) on the best trial's direction g
    let cross = |resid: &[f64], w: &[f64]| -> (f64, f64) {
        let Some(g) = &best_dir else {
            return (f64::NAN, f64::NAN);
        };
        let (mut gr, mut gg) = (0.0, 0.0);
        for ((r, g), w) in resid.iter().zip(g).zip(w) {
            gr += g * w * r;
            gg += g * w * g;
        }
        (gr, gg.sqrt())
    };
    let signed = |resid: &[f64], w: &[f64]| -> f64 {
        let (gr, norm) = cross(resid, w);
        if norm > 0.0 {
            gr / norm
        } else {
            f64::NAN
        }
    };
    let flat_resid = |y: &[Vec<f64>]| -> Vec<f64> {
        y.iter()
            .zip(&mu0)
            .flat_map(|(y, m0)| y.iter().zip(m0).map(|(a, b)| a - b).collect::<Vec<_>>())
            .collect()
    };
    let projections: Vec<f64> = ctl
        .iter()
        .map(|k| signed(&flat_resid(&k.y), &inverse(&k.w)))
        .collect();
    let crosses: Vec<f64> = ctl
        .iter()
        .map(|k| cross(&flat_resid(&k.y), &inverse(&k.w)).0)
        .collect();
    let ys: Vec<Vec<f64>> = r.ms.iter().map(|m| m.y.clone()).collect();
    let data_projection = signed(&flat_resid(&ys), &inverse(r.weights));
    let deltas: Vec<f64> = ctl
        .iter()
        .map(|k| {
            let resid: Vec<f64> =
                k.y.iter()
                    .zip(&mu0)
                    .flat_map(|(y, m0)| y.iter().zip(m0).map(|(a, b)| a - b).collect::<Vec<_>>())
                    .collect();
            let wf = inverse(&k.w);
            let along = dirs
                .iter()
                .map(|g| null::projected_gain(&resid, g, &wf))
                .fold(0.0, f64::max);
            let trial_min = st
                .iter()
                .map(|s| control_chi2(&k.y, r.ms, s, &k.w))
                .fold(f64::INFINITY, f64::min);
            along.max(k.chi2_0 - trial_min).min(k.chi2_0)
        })
        .collect();
    NullFit {
        lambda: null::scale(&deltas, c.axes.len()),
        samples: deltas.iter().filter(|d| d.is_finite()).count(),
        gains: deltas,
        projections,
        cross: crosses,
        data_projection,
    }
}

/// The packing part of a refined candidate's intervals (`intervals.rs`): per fitted parameter,
/// the shift and chi^2 gain each control run's packing causes in the fit over the candidate's
/// cached trials
/// (`null::packing_shift`, on the diagnosis's weights; no new runs).
fn packing_shifts(
    c: &Cand,
    ev: &Evaluator,
    r: &Refine,
    ctl: &[Vec<ModelStats>],
    base: &[ModelStats],
) -> Vec<Vec<(f64, f64)>> {
    let flat = |s: &[ModelStats]| -> Vec<f64> { s.iter().flat_map(|s| s.mean.clone()).collect() };
    let ts: Vec<Trial> = c.full.iter().map(|(v, _)| c.trial(r.model, v)).collect();
    let (params, means): (Vec<Vec<f64>>, Vec<Vec<f64>>) = c
        .full
        .iter()
        .zip(ev.stats(&ts, r.ms, r.seeds, None))
        .filter_map(|((v, _), s)| s.ok().map(|s| (v.clone(), flat(&s))))
        .unzip();
    let Some(best) = params.iter().position(|v| *v == c.current()) else {
        return vec![];
    };
    let w: Vec<f64> =
        r.ms.iter()
            .zip(r.weights)
            .flat_map(|(m, wm)| {
                m.sd.iter()
                    .zip(wm)
                    .map(|(u, s)| 1.0 / (u * u + s * s).max(1e-300))
                    .collect::<Vec<_>>()
            })
            .collect();
    let mu0 = flat(base);
    let devs: Vec<Vec<f64>> = ctl
        .iter()
        .map(|k| flat(k).iter().zip(&mu0).map(|(a, b)| a - b).collect())
        .collect();
    (0..c.axes.len())
        .map(|j| {
            devs.iter()
                .map(|p| null::packing_shift(&params, &means, best, p, &w, j))
                .collect()
        })
        .collect()
}

/// For every tested candidate (effects and inputs together): the best other one by effective
/// dBIC, the dBIC difference to it, and whether it is significant against it.
fn best_alternatives(v: &mut [CandidateResult]) {
    let tested: Vec<(usize, f64)> = v
        .iter()
        .enumerate()
        .filter(|(_, c)| c.refined && c.sensitive && c.delta_bic.is_finite())
        .map(|(k, c)| (k, c.delta_bic))
        .collect();
    for &(k, b) in &tested {
        let other = tested
            .iter()
            .filter(|o| o.0 != k)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let (name, diff) = match other {
            Some(&(o, ob)) => (Some(v[o].effect.clone()), b - ob),
            None => (None, f64::NAN),
        };
        // within the packing scatter of the pair's chi^2 difference: not ahead of it either
        let tied = other.is_some_and(|&(o, _)| verdict::tied(&v[k], &v[o]));
        let c = &mut v[k];
        c.best_alternative = name;
        c.delta_bic_vs_best_alternative = diff;
        c.significant_vs_best_alternative =
            c.significant && (diff.is_nan() || (diff < -verdict::EQUAL_DELTA_BIC && !tied));
    }
}

/// The alternatives as simulated under a condition at test temperature `t_var` when the
/// measurement was at `t_meas`: one without the `temperature` effect gets it at the reference
/// `t_meas` (neutral there, `bounds.rs`), so both carry the same WLF law to the other
/// temperature. Why: without it the baseline PVB does not depend on temperature at all, and a
/// test at 0 degC would "separate" a stiffer PVB batch from a calibration offset by the whole
/// WLF shift that real PVB shows under either explanation - a difference of the model, not of
/// the two explanations. Unchanged at the measured temperature.
fn with_temperature_law(tr: &[Trial], t_meas: Option<f64>, t_var: Option<f64>) -> Vec<Trial> {
    let (Some(tm), Some(tv)) = (t_meas, t_var) else {
        return tr.to_vec();
    };
    if (tm - tv).abs() < 1e-9 {
        return tr.to_vec();
    }
    tr.iter()
        .map(|t| {
            let mut t = t.clone();
            if !t.effects.iter().any(|e| e.name == "temperature") {
                t.effects.push(EffectSpec {
                    name: "temperature".into(),
                    params: BTreeMap::from([("reference_c".to_string(), tm)]),
                });
            }
            t
        })
        .collect()
}

/// Simulate two fitted alternatives under other conditions and name the most telling one. The
/// runs have their own step budget, `factor` x the baseline's steps on the measured curve
/// (`discriminate.rs`): conditions over it by the closed form are dropped unrun, runs over it by
/// their probe are not run; both are listed with the reason. The step's wall time and runs are
/// reported in the result, and its runs are added to the progress total when it starts.
fn discriminating(
    ev: &Evaluator,
    tr: &[Trial],
    names: [String; 2],
    ms: &[Measurement],
    base_stats: &[ModelStats],
    seeds: &[u64],
    factor: f64,
) -> Option<Discrimination> {
    if tr.len() != 2 {
        return None;
    }
    let t0 = std::time::Instant::now();
    let done0 = ev.done.load(Ordering::Relaxed);
    let (ti, template) = ms
        .iter()
        .enumerate()
        .find(|(_, m)| m.kind == MeasuredKind::Curve)?;
    let noise_rel = rms(&template.sd) / rms(&template.y).max(1e-300);
    let base_steps = base_stats.get(ti).map_or(0, |s| s.steps).max(1);
    let budget = ((base_steps as f64) * factor).ceil() as u64;
    let vars = discriminate::within_budget(
        template,
        base_steps,
        discriminate::variants(template),
        budget,
    );
    let dropped = vars.iter().filter(|v| v.2.is_some()).count();
    ev.total.fetch_add(
        (vars.len() - dropped) * tr.len() * seeds.len(),
        Ordering::Relaxed,
    );
    // the measured test temperature: the calibration the baseline holds there
    let t_meas = template.plan(&[], 0).map(|p| p.temperature_c).ok();
    let results: Vec<Result<(ModelStats, ModelStats), String>> = vars
        .par_iter()
        .map(|(_, m, over)| {
            if let Some((_, why)) = over {
                return Err(why.clone());
            }
            let one = std::slice::from_ref(m);
            let t_var = m.plan(&[], 0).map(|p| p.temperature_c).ok();
            let tr = with_temperature_law(tr, t_meas, t_var);
            let mut s = ev.stats(&tr, one, seeds, Some(budget)).into_iter();
            let a = s.next().unwrap_or_else(|| Err("no result".into()))?;
            let b = s.next().unwrap_or_else(|| Err("no result".into()))?;
            Ok((a[0].clone(), b[0].clone()))
        })
        .collect();
    let labels: Vec<String> = vars.iter().map(|v| v.0.clone()).collect();
    let mut d = discriminate::choose(names, &labels, results, noise_rel)?;
    // `choose` keeps one condition per label, in order: a dropped one gets its estimate
    for (c, (_, _, over)) in d.conditions.iter_mut().zip(&vars) {
        if let Some((n, _)) = over {
            c.steps = *n;
        }
    }
    d.step_budget = budget;
    d.step_budget_factor = factor;
    d.dropped = dropped;
    d.simulations = ev.done.load(Ordering::Relaxed) - done0;
    d.wall_s = t0.elapsed().as_secs_f64();
    Some(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::measurement::{normalise_conditions, Columns, MeasuredKind};
    use crate::engine::result::{Curve, RunResult};
    use crate::input::Plan;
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
            "debonded_length_mm": 0.0, "diagnostics": {"steps": (plan.displacement_mm / plan.speed_mm_s / 1e-5).ceil() as u64, "dt_s": 1e-5, "dt_critical_s": 0.0, "mass_scale": 1.0, "particles": 0,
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
            inputs: Some(vec![]),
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
        assert!(
            clean.verdict.starts_with("no effect needed"),
            "{}",
            clean.verdict
        );
        assert_eq!(d.verdict_kind, VerdictKind::Explains, "{}", d.verdict);
        // a stored result reads back (NaN fields are null in JSON)
        for x in [&d, &clean] {
            let text = serde_json::to_string(x).unwrap();
            let back: Diagnosis = serde_json::from_str(&text).unwrap();
            assert_eq!(back.verdict, x.verdict);
        }
        let iv = top.fitted[0].interval.as_ref().unwrap();
        assert!(iv.identifiable && iv.lo < 3.0 && iv.hi > 3.0, "{iv:?}");
    }

    /// The discrimination's own step budget: with the candidates' 4 x the quasi-static test
    /// (10 x the steps) is dropped, reported with its estimate and never simulated; with the
    /// default 12 x it runs. The fake's steps are travel / (speed 1e-5 s), as the engine's.
    #[test]
    fn discrimination_runs_within_its_own_step_budget() {
        let ms = data(0.0);
        // (speed, travel) of every simulation, probes included
        let runs = Mutex::new(Vec::<(f64, f64)>::new());
        let sim = |p: &Plan| {
            runs.lock().unwrap().push((p.speed_mm_s, p.displacement_mm));
            fake(p)
        };
        let ev = Evaluator {
            simulate: &sim,
            memo: Mutex::new(HashMap::new()),
            done: AtomicUsize::new(0),
            probes: AtomicUsize::new(0),
            total: AtomicUsize::new(0),
            budget: None,
            progress: &|_, _| {},
        };
        let seeds = [1u64, 2];
        let trial = |d: f64| Trial {
            effects: vec![EffectSpec {
                name: "edge_debond".into(),
                params: BTreeMap::from([("length_mm".to_string(), d)]),
            }],
            input: None,
        };
        let base = Trial {
            effects: vec![],
            input: None,
        };
        let base_stats = ev
            .stats(std::slice::from_ref(&base), &ms, &seeds, None)
            .remove(0)
            .unwrap();
        let measured = ms[0].plan(&[], 0).unwrap();
        // a full run of the quasi-static test: its speed (the slower test's too) and more than
        // the slower test's 0.3 of the travel
        let slow = discriminate::QUASI_STATIC_SPEED * measured.speed_mm_s;
        let quasi_runs = || {
            runs.lock()
                .unwrap()
                .iter()
                .filter(|(s, x)| (s - slow).abs() < 1e-9 && *x > 0.5 * measured.displacement_mm)
                .count()
        };
        let names = ["edge_debond".to_string(), "other".to_string()];
        let tr = [trial(1.0), trial(3.0)];
        runs.lock().unwrap().clear();
        let d = discriminating(&ev, &tr, names.clone(), &ms, &base_stats, &seeds, 4.0).unwrap();
        let quasi = |d: &Discrimination| {
            d.conditions
                .iter()
                .find(|c| c.condition.starts_with("a quasi-static test"))
                .cloned()
                .unwrap()
        };
        let q = quasi(&d);
        assert!(q.rms_sigma.is_nan(), "{q:?}");
        assert!(q.note.as_deref().unwrap().contains("not run"), "{q:?}");
        assert_eq!(q.steps, 10 * base_stats[0].steps);
        assert_eq!(d.dropped, 1);
        assert_eq!(d.step_budget, 4 * base_stats[0].steps);
        assert_eq!(quasi_runs(), 0, "the dropped test was simulated");
        assert!(d.simulations > 0 && d.wall_s >= 0.0);
        // the default budget runs it (the fake's response is rate-free: 0 apart, but run)
        runs.lock().unwrap().clear();
        let f = discriminate::DEFAULT_STEP_BUDGET_FACTOR;
        let d = discriminating(&ev, &tr, names, &ms, &base_stats, &seeds, f).unwrap();
        let q = quasi(&d);
        assert!(q.rms_sigma.is_finite() && q.note.is_none(), "{q:?}");
        assert_eq!(d.dropped, 0);
        // 2 alternatives x 2 seeds (the probes load to a thousandth of the travel)
        assert_eq!(quasi_runs(), 4);
    }

    #[test]
    fn the_discrimination_budget_is_checked_and_named() {
        for bad in [0.5, 41.0, f64::NAN, f64::INFINITY] {
            let o = DiagnoseOptions {
                discriminate_step_budget_factor: Some(bad),
                ..Default::default()
            };
            let e = o.validate(&[]).unwrap_err();
            assert_eq!(e.0, "discriminate_step_budget_factor", "{bad}: {e:?}");
        }
        for ok in [1.0, 12.0, 40.0] {
            let o = DiagnoseOptions {
                discriminate_step_budget_factor: Some(ok),
                ..Default::default()
            };
            assert!(o.validate(&[]).is_ok(), "{ok}");
        }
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
        // no neutral value: the even grid
        assert_eq!(lin.screen_grid(5, None), lin.grid(5));
    }

    #[test]
    fn screening_grid_has_points_near_the_neutral_value() {
        // a temperature window 0-40 degC around a test at 20 degC: the even grid and 2.5 degC
        // either side of the neutral value
        let t = Axis {
            lo: 0.0,
            hi: 40.0,
            log: false,
        };
        let g = t.screen_grid(4, Some(20.0));
        let want = [0.0, 40.0 / 3.0, 17.5, 22.5, 80.0 / 3.0, 40.0];
        assert!(
            g.len() == 6 && g.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{g:?}"
        );
        // one-sided (no debond at the lower bound): the neutral value itself is not a trial
        let d = Axis {
            lo: 0.0,
            hi: 8.0,
            log: false,
        };
        let g = d.screen_grid(4, Some(0.0));
        assert!(
            g.len() == 4 && g[0] == 1.0 && (g[1] - 8.0 / 3.0).abs() < 1e-12,
            "{g:?}"
        );
    }
}
