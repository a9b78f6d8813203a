//! Which measurement would tell two equally good explanations apart.
//!
//! When two fitted alternatives (two effects, or an effect and a wrong input) explain the data
//! equally well, both are simulated under other conditions derived from a measured curve: another
//! fragment density (N50 / 2, 2 N50), the other crack layout, a test temperature of 0 or 40 degC,
//! half or twice the grip speed, a slower test (a tenth of the grip speed over
//! [`SLOW_TRAVEL`] of the travel), a quasi-static test (a tenth of the grip speed over the whole
//! travel, see below), loading to twice the displacement, the other test (TCT for an MTCT curve
//! and back), and a PVB-only uniaxial tension (UT) of the same material to [`UT_STRAIN`] (it
//! tells a change of the PVB itself from one at the cracks or the interface).
//!
//! The slower tests are there for a rate effect: a Maxwell branch (`pvb_rate`, tau 0.05 s) adds
//! about g (1 - exp(-T/tau)) tau / T of the calibrated stiffness over a loading time T, so it
//! fades as T grows past tau, while a stiffer PVB (`temperature`, `pvb.emod_mpa`) does not. At the
//! paper's 200 mm/s to 4 mm (T = 0.02 s = 0.4 tau) the branch adds 0.82 g; the slower test
//! (T = 3 x, 1.2 tau) 0.58 g; the quasi-static one (T = 10 x = 4 tau) 0.25 g.
//!
//! **Step budget.** A run's steps are travel / (speed dt), so at the same time step the slower
//! test costs SLOW_TRAVEL / SLOW_SPEED = 3 x the measured run's steps and the quasi-static one
//! 1 / QUASI_STATIC_SPEED = 10 x. The fit runs hundreds of trials and holds each to the
//! candidates' budget (`step_budget_factor`, default 4 x the baseline's steps); the
//! discrimination runs only the two fitted alternatives, 2 x seeds runs per condition, so it has
//! its own budget, `discriminate_step_budget_factor` x the baseline's steps on the measured curve
//! (default [`DEFAULT_STEP_BUDGET_FACTOR`] = 12: the quasi-static test's 10 x plus 20 % for an
//! alternative's smaller time step; at most [`MAX_STEP_BUDGET_FACTOR`]). A condition over it is
//! dropped before anything runs (closed form, [`steps_at_measured_dt`]: the measured run's steps x
//! the ratio of loading times), and a run whose probe finds a smaller time step is dropped by the
//! probe (`diagnose.rs`); both are listed with the reason and no separation. Bound on the cost:
//! 2 x seeds runs per condition, each at most the budget, so at most
//! 2 seeds sum_j min(r_j, F) measured-run equivalents, r_j a condition's loading-time ratio and F
//! the factor (the default list on an MTCT curve: r = 1 x 6, 0.5, 2, 2, 3, 10 and the other
//! tests; about 24 + the other tests per alternative and seed, 10 of it the quasi-static test).
//! The diagnosis reports the step's wall time, runs and budget (`Discrimination`).
//!
//! Under each condition j the expected uncertainty of a new measurement of
//! the difference is sigma_j = sqrt((e rms(y_a))^2 + sd_a,j^2 + sd_b,j^2), with e the relative
//! noise of the measured curve and sd_a, sd_b the ensembles' spreads, and the separation is the rms
//! over the curve of (y_a - y_b) / sigma. At another test temperature an alternative without the
//! `temperature` effect is simulated with it at the measured temperature as reference
//! (`diagnose::with_temperature_law`): both then carry the same WLF law, so the separation is
//! the two explanations' and not the missing temperature law's. The condition with the largest separation is named, with
//! its separation next to the one under the measured conditions (small, since both fit there).

use super::ensemble::ModelStats;
use super::measurement::{MeasuredKind, Measurement, UncertaintySource};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Points of a predicted curve under a new condition.
const POINTS: usize = 40;
/// Nominal strain of the proposed UT test (the PVB's small-strain and yield regime).
const UT_STRAIN: f64 = 0.4;
/// Grip speed of the slower test as a fraction of the measured one (module header).
const SLOW_SPEED: f64 = 0.1;
/// Part of the measured travel the slower test goes to: its loading time is SLOW_TRAVEL /
/// SLOW_SPEED = 3 x the measured one, its steps about as many times, within even the candidates'
/// default step budget of 4 x (module header).
pub const SLOW_TRAVEL: f64 = 0.3;
/// Grip speed of the quasi-static test as a fraction of the measured one, over the whole travel:
/// 10 x the loading time and the steps (4 tau of `pvb_rate` at the paper's 200 mm/s to 4 mm).
pub const QUASI_STATIC_SPEED: f64 = 0.1;
/// Default step budget of a discriminating run, as a multiple of the baseline's steps on the
/// measured curve: the quasi-static test's 10 x plus 20 % for an alternative's smaller time step.
pub const DEFAULT_STEP_BUDGET_FACTOR: f64 = 12.0;
/// Largest allowed discrimination step budget factor: one discriminating run costs at most 40
/// measured runs, so the step stays within about 2 x seeds x 40 x (conditions) measured runs.
pub const MAX_STEP_BUDGET_FACTOR: f64 = 40.0;

/// Separation of two alternatives under one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ConditionSeparation {
    pub condition: String,
    /// rms over the curve of the difference over its expected uncertainty.
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub rms_sigma: f64,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub max_sigma: f64,
    /// Steps of one run under this condition: the larger of the two alternatives' runs when run,
    /// else the closed-form estimate at the measured run's time step (0 when unknown).
    #[serde(default)]
    pub steps: u64,
    pub note: Option<String>,
}

/// The discriminating measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Discrimination {
    pub between: [String; 2],
    /// The condition where their predictions differ most.
    pub condition: String,
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub separation_sigma: f64,
    /// Separation under the measured conditions.
    #[serde(deserialize_with = "crate::analysis::stats::f64_or_nan")]
    #[schema(nullable)] // NaN is written as null
    pub measured_separation_sigma: f64,
    pub conditions: Vec<ConditionSeparation>,
    pub words: String,
    /// Step budget of a discriminating run (its own, module header) and its factor over the
    /// baseline's steps on the measured curve.
    #[serde(default)]
    pub step_budget: u64,
    #[serde(default)]
    pub step_budget_factor: f64,
    /// Conditions dropped before running (over the budget by the closed form).
    #[serde(default)]
    pub dropped: usize,
    /// Simulations the step ran (cache hits included) and its wall time (s): the cost the
    /// discrimination adds to the diagnosis.
    #[serde(default)]
    pub simulations: usize,
    #[serde(default)]
    pub wall_s: f64,
}

fn curve_template(
    m: &Measurement,
    conditions: serde_json::Map<String, Value>,
    x_to: f64,
) -> Measurement {
    let x: Vec<f64> = (1..=POINTS)
        .map(|k| x_to * k as f64 / POINTS as f64)
        .collect();
    Measurement {
        name: m.name.clone(),
        conditions,
        kind: MeasuredKind::Curve,
        x_name: m.x_name.clone(),
        y_name: m.y_name.clone(),
        y: vec![0.0; x.len()],
        sd: vec![1.0; x.len()],
        x,
        uncertainty_source: UncertaintySource::Given,
    }
}

/// Conditions to try, derived from a measured curve (the first is the measured one itself).
pub fn variants(m: &Measurement) -> Vec<(String, Measurement)> {
    if m.kind != MeasuredKind::Curve {
        return vec![];
    }
    let last = m.x.last().copied().unwrap_or(0.0);
    let c = &m.conditions;
    let plan = match m.plan(&[], 0) {
        Ok(p) => p,
        Err(_) => return vec![],
    };
    let mut out = vec![(
        "the measured conditions".to_string(),
        curve_template(m, c.clone(), last),
    )];
    for (label, k, v, x_to) in single_changes(m, &plan, last) {
        let mut c2 = c.clone();
        c2.insert(k.into(), v);
        let t = curve_template(m, c2, x_to);
        if t.plan(&[], 0).is_ok() {
            out.push((label, t));
        }
    }
    out.extend(slowed_test(
        m,
        &plan,
        last,
        (SLOW_SPEED, SLOW_TRAVEL),
        ("a slower test", "a tenth"),
    ));
    out.extend(slowed_test(
        m,
        &plan,
        last,
        (QUASI_STATIC_SPEED, 1.0),
        ("a quasi-static test", "a tenth, over the whole travel"),
    ));
    if m.x_name == "displacement_mm" && plan.test != crate::input::TestKind::Ut {
        out.extend(other_test(m, &plan, last));
    }
    if plan.test != crate::input::TestKind::Ut {
        out.extend(pvb_only_test(m));
    }
    out
}

/// A PVB-only uniaxial tension test of the same material at the same temperature and rate, to
/// [`UT_STRAIN`] nominal strain, if it plans.
fn pvb_only_test(m: &Measurement) -> Option<(String, Measurement)> {
    let mut c2 = serde_json::Map::new();
    for k in ["resolution", "temperature_c", "speed_mm_s", "pvb", "seed"] {
        if let Some(v) = m.conditions.get(k) {
            c2.insert(k.into(), v.clone());
        }
    }
    c2.insert("test".into(), Value::from("ut"));
    let probe = crate::input::parse_spec(&Value::Object(c2.clone())).ok()?;
    let x_to = if m.x_name == "strain" {
        UT_STRAIN
    } else {
        UT_STRAIN * probe.gauge_length_mm()
    };
    let t = curve_template(m, c2, x_to);
    t.plan(&[], 0).is_ok().then(|| {
        (
            format!(
                "a PVB-only uniaxial tension test (UT) to {:.0} % strain",
                100.0 * UT_STRAIN
            ),
            t,
        )
    })
}

/// One-condition changes of a measured curve: (label, condition, new value, x range end).
fn single_changes(
    m: &Measurement,
    plan: &crate::input::Plan,
    last: f64,
) -> Vec<(String, &'static str, Value, f64)> {
    let c = &m.conditions;
    let mut v = vec![];
    if plan.test == crate::input::TestKind::Mtct {
        for f in [0.5, 2.0] {
            let n = (plan.n50 * f).round();
            v.push((format!("N50 {n}"), "n50", Value::from(n), last));
        }
        let other = match plan.cracks {
            crate::input::Cracks::Aligned => "offset",
            crate::input::Cracks::Offset => "aligned",
        };
        v.push((
            format!("{other} cracks"),
            "cracks",
            Value::from(other),
            last,
        ));
    }
    for t in [0.0, 40.0] {
        if (t - plan.temperature_c).abs() > 1.0 {
            v.push((
                format!("a test at {t:.0} degC"),
                "temperature_c",
                Value::from(t),
                last,
            ));
        }
    }
    for f in [0.5, 2.0] {
        let s = plan.speed_mm_s * f;
        v.push((
            format!("grip speed {s} mm/s"),
            "speed_mm_s",
            Value::from(s),
            last,
        ));
    }
    if m.x_name == "displacement_mm" && !c.contains_key("displacement_mm") {
        v.push((
            format!("loading to {:.3} mm", 2.0 * last),
            "test",
            c.get("test").cloned().unwrap_or(Value::Null),
            2.0 * last,
        ));
    }
    v
}

/// A test at `speed` x the measured grip speed to `travel` x the measured travel (the slower
/// and the quasi-static test of the module header), if it plans. Over the whole travel a set
/// `displacement_mm` is kept, so the loading time is exactly travel / speed x the measured one;
/// over part of it the set displacement is dropped and the run goes 2 % past its last point, as
/// the measured one without it. `name` and `how` make the label.
fn slowed_test(
    m: &Measurement,
    plan: &crate::input::Plan,
    last: f64,
    (speed, travel): (f64, f64),
    (name, how): (&str, &str),
) -> Option<(String, Measurement)> {
    let mut c2 = m.conditions.clone();
    let s = plan.speed_mm_s * speed;
    c2.insert("speed_mm_s".into(), Value::from(s));
    if travel < 1.0 {
        c2.remove("displacement_mm");
    }
    let x_to = last * travel;
    let unit = if m.x_name == "strain" { "" } else { " mm" };
    let t = curve_template(m, c2, x_to);
    t.plan(&[], 0).is_ok().then(|| {
        (
            format!("{name} (grip speed {s} mm/s, {how}) to {x_to:.3}{unit}"),
            t,
        )
    })
}

/// Steps a run of `variant` would take at the time step of the measured run of `measured`, which
/// took `measured_steps`: steps = travel / (speed dt), so the measured steps times the ratio of
/// loading times (travel / speed). None when either does not plan, or when the variant is another
/// test (a PVB-only UT or a TCT has its own particles and time step: its probe decides).
pub fn steps_at_measured_dt(
    measured: &Measurement,
    measured_steps: u64,
    variant: &Measurement,
) -> Option<u64> {
    let (p, q) = (measured.plan(&[], 0).ok()?, variant.plan(&[], 0).ok()?);
    if p.test != q.test {
        return None;
    }
    let time = |p: &crate::input::Plan| p.displacement_mm / p.speed_mm_s;
    let r = time(&q) / time(&p);
    r.is_finite()
        .then(|| (measured_steps.max(1) as f64 * r).ceil() as u64)
}

/// A condition of the list and, when it is over the budget by the closed form, its estimated
/// steps and why it is not run.
pub type Budgeted = (String, Measurement, Option<(u64, String)>);

/// The conditions a discrimination can afford, in the list's order: each of `vars` with `None`
/// when its closed-form steps ([`steps_at_measured_dt`]) are within `budget` or unknown (the
/// probe decides), else its estimate and the reason (reported, not run).
pub fn within_budget(
    measured: &Measurement,
    measured_steps: u64,
    vars: Vec<(String, Measurement)>,
    budget: u64,
) -> Vec<Budgeted> {
    vars.into_iter()
        .map(|(label, v)| {
            let over = steps_at_measured_dt(measured, measured_steps, &v)
                .filter(|&n| n > budget)
                .map(|n| {
                    (
                        n,
                        format!(
                            "over the discrimination step budget: about {n} steps at the measured run's time step, the budget is {budget}; not run"
                        ),
                    )
                });
            (label, v, over)
        })
        .collect()
}

/// The same material in the other crack test (TCT for MTCT and back), if it plans.
fn other_test(
    m: &Measurement,
    plan: &crate::input::Plan,
    last: f64,
) -> Option<(String, Measurement)> {
    let c = &m.conditions;
    let mut c2 = serde_json::Map::new();
    for k in [
        "adhesion",
        "resolution",
        "temperature_c",
        "speed_mm_s",
        "pvb",
        "interface",
        "seed",
    ] {
        if let Some(v) = c.get(k) {
            c2.insert(k.into(), v.clone());
        }
    }
    let (test, label) = if plan.test == crate::input::TestKind::Mtct {
        ("tct", "a TCT test (one crack)")
    } else {
        ("mtct", "an MTCT test (N50 45)")
    };
    c2.insert("test".into(), Value::from(test));
    let t = curve_template(m, c2, last);
    t.plan(&[], 0).is_ok().then(|| (label.to_string(), t))
}

/// Separation of predictions a and b (ensemble statistics on the same points).
pub fn separation(a: &ModelStats, b: &ModelStats, noise_rel: f64) -> (f64, f64) {
    let n = a.mean.len().min(b.mean.len());
    if n == 0 {
        return (0.0, 0.0);
    }
    let scale = (a.mean.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let mut z2 = 0.0;
    let mut zmax = 0.0f64;
    for j in 0..n {
        let s = ((noise_rel * scale).powi(2) + a.sd[j].powi(2) + b.sd[j].powi(2))
            .sqrt()
            .max(1e-12 * scale.max(1e-300));
        let z = (a.mean[j] - b.mean[j]) / s;
        z2 += z * z;
        zmax = zmax.max(z.abs());
    }
    ((z2 / n as f64).sqrt(), zmax)
}

/// Pick the most discriminating condition. `results[k]` are the two alternatives' predictions
/// under `labels[k]` (or the reason they could not be made); the first label is the measured one.
/// The cost fields (budget, dropped, simulations, wall time) are left for the caller to fill.
pub fn choose(
    between: [String; 2],
    labels: &[String],
    results: Vec<Result<(ModelStats, ModelStats), String>>,
    noise_rel: f64,
) -> Option<Discrimination> {
    let mut conds = vec![];
    for (label, r) in labels.iter().zip(results) {
        match r {
            Ok((a, b)) => {
                let (rms, max) = separation(&a, &b, noise_rel);
                conds.push(ConditionSeparation {
                    condition: label.clone(),
                    rms_sigma: rms,
                    max_sigma: max,
                    steps: a.steps.max(b.steps),
                    note: None,
                });
            }
            Err(e) => conds.push(ConditionSeparation {
                condition: label.clone(),
                rms_sigma: f64::NAN,
                max_sigma: f64::NAN,
                steps: 0,
                note: Some(e),
            }),
        }
    }
    let measured = conds.first()?.rms_sigma;
    let best = conds
        .iter()
        .skip(1)
        .filter(|c| c.rms_sigma.is_finite())
        .max_by(|a, b| a.rms_sigma.total_cmp(&b.rms_sigma))?
        .clone();
    let words = format!(
        "to tell {} from {}, measure {}: their predictions differ there by {:.1} x the expected uncertainty (rms over the curve, up to {:.1} x), against {:.1} x under the measured conditions",
        between[0], between[1], best.condition, best.rms_sigma, best.max_sigma, measured
    );
    Some(Discrimination {
        between,
        condition: best.condition,
        separation_sigma: best.rms_sigma,
        measured_separation_sigma: measured,
        conditions: conds,
        words,
        step_budget: 0,
        step_budget_factor: 0.0,
        dropped: 0,
        simulations: 0,
        wall_s: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(mean: Vec<f64>, sd: f64) -> ModelStats {
        ModelStats {
            sd: vec![sd; mean.len()],
            mean,
            curve_x: vec![],
            curve_y: vec![],
            steps: 0,
            members: vec![],
        }
    }

    /// The measured plan and, for each of the two test conditions (a set displacement and none),
    /// the proposed variant whose label starts with `prefix` and its plan.
    fn proposed(
        prefix: &str,
    ) -> Vec<(
        Measurement,
        crate::input::Plan,
        String,
        Measurement,
        crate::input::Plan,
    )> {
        use crate::analysis::measurement::test_curve;
        use serde_json::json;
        [
            json!({"test": "mtct", "n50": 10, "displacement_mm": 1.5}),
            json!({"test": "mtct", "n50": 10}),
        ]
        .iter()
        .map(|cond| {
            let m = test_curve("m", cond);
            let measured = m.plan(&[], 0).unwrap();
            let (label, v) = variants(&m)
                .into_iter()
                .find(|(l, _)| l.starts_with(prefix))
                .unwrap_or_else(|| panic!("{prefix} is proposed"));
            let p = v.plan(&[], 0).unwrap();
            (m, measured, label, v, p)
        })
        .collect()
    }

    /// Loading time (travel / speed), so steps at the same time step.
    fn loading_time(p: &crate::input::Plan) -> f64 {
        p.displacement_mm / p.speed_mm_s
    }

    #[test]
    fn the_slower_test_loads_three_times_longer_within_the_step_budget() {
        for (m, measured, label, slow, p) in proposed("a slower test") {
            assert!(
                (p.speed_mm_s - 0.1 * measured.speed_mm_s).abs() < 1e-9,
                "{label}"
            );
            let ratio = loading_time(&p) / loading_time(&measured);
            assert!((2.9..3.1).contains(&ratio), "{label}: {ratio}");
            assert!(ratio < 4.0, "within the default step budget");
            let last = m.x.last().copied().unwrap();
            assert!((slow.x.last().unwrap() - SLOW_TRAVEL * last).abs() < 1e-12);
            assert!(p.displacement_mm >= SLOW_TRAVEL * last);
        }
    }

    #[test]
    fn the_quasi_static_test_loads_ten_times_longer_over_the_whole_travel() {
        for (m, measured, label, q, p) in proposed("a quasi-static test") {
            assert!(
                (p.speed_mm_s - QUASI_STATIC_SPEED * measured.speed_mm_s).abs() < 1e-9,
                "{label}"
            );
            let last = m.x.last().copied().unwrap();
            assert_eq!(q.x.last().copied(), Some(last), "the whole travel");
            // the same travel (2 % past the last point, or the set displacement) at a tenth
            assert!((p.displacement_mm - measured.displacement_mm).abs() < 1e-12);
            let ratio = loading_time(&p) / loading_time(&measured);
            assert!((ratio - 10.0).abs() < 1e-9, "{label}: {ratio}");
            assert!(ratio > 4.0, "over the candidates' default budget");
            assert!(ratio < DEFAULT_STEP_BUDGET_FACTOR, "within its own");
        }
    }

    #[test]
    fn steps_scale_with_the_loading_time_and_over_budget_conditions_are_dropped() {
        use crate::analysis::measurement::test_curve;
        use serde_json::json;
        // no set displacement: every curve variant goes 2 % past its last point
        let m = test_curve("m", &json!({"test": "mtct", "n50": 10}));
        let vars = variants(&m);
        let steps = |prefix: &str| {
            let v = &vars.iter().find(|(l, _)| l.starts_with(prefix)).unwrap().1;
            steps_at_measured_dt(&m, 1000, v).unwrap()
        };
        // steps = travel / (speed dt): 1 / speed at the same travel, the travel at the same speed
        assert_eq!(steps("the measured conditions"), 1000);
        assert_eq!(steps("grip speed 100 mm/s"), 2000);
        assert_eq!(steps("grip speed 400 mm/s"), 500);
        assert_eq!(steps("loading to 3.000 mm"), 2000);
        assert_eq!(steps("a slower test"), 3000);
        assert_eq!(steps("a quasi-static test"), 10000);
        // another test has its own time step: no closed form, its probe decides
        for other in ["a PVB-only", "a TCT"] {
            let v = &vars.iter().find(|(l, _)| l.starts_with(other)).unwrap().1;
            assert_eq!(steps_at_measured_dt(&m, 1000, v), None, "{other}");
        }
        // split a `within_budget` list into the kept (label, closed-form steps, 0 when unknown)
        // and the dropped (label, estimate, reason)
        let split = |b: Vec<Budgeted>| {
            let (mut keep, mut dropped) = (vec![], vec![]);
            for (label, v, over) in b {
                match over {
                    None => {
                        let n = steps_at_measured_dt(&m, 1000, &v).unwrap_or(0);
                        keep.push((label, n));
                    }
                    Some((n, why)) => dropped.push((label, n, why)),
                }
            }
            (keep, dropped)
        };
        // the candidates' default 4 x: the quasi-static test is dropped with its estimate, unrun
        let n = vars.len();
        let budgeted = within_budget(&m, 1000, vars.clone(), 4000);
        assert!(
            budgeted.iter().map(|b| &b.0).eq(vars.iter().map(|v| &v.0)),
            "the list's order"
        );
        let (keep, dropped) = split(budgeted);
        assert_eq!(keep.len() + dropped.len(), n);
        assert_eq!(dropped.len(), 1, "{dropped:?}");
        let (label, est, why) = &dropped[0];
        assert!(label.starts_with("a quasi-static test"), "{label}");
        assert_eq!(*est, 10000);
        assert!(
            why.contains("budget is 4000") && why.contains("not run"),
            "{why}"
        );
        assert!(keep.iter().all(|k| k.1 <= 4000));
        // the discrimination's default 12 x keeps it; a budget of 1 x keeps only the conditions
        // no longer than the measured run (same speed and travel, or faster)
        let (keep, dropped) = split(within_budget(&m, 1000, vars.clone(), 12000));
        assert_eq!((keep.len(), dropped.len()), (n, 0));
        let (keep, _) = split(within_budget(&m, 1000, vars, 1000));
        assert!(keep.iter().all(|k| k.1 <= 1000));
        assert!(keep.iter().any(|k| k.0 == "grip speed 400 mm/s"));
        assert!(!keep.iter().any(|k| k.0.starts_with("a slower test")));
    }

    #[test]
    fn the_condition_with_the_largest_difference_is_named() {
        let labels = vec!["measured".to_string(), "hot".into(), "fast".into()];
        let same = (st(vec![10.0; 5], 0.0), st(vec![10.0; 5], 0.0));
        let far = (st(vec![10.0; 5], 0.3), st(vec![12.0; 5], 0.4));
        let near = (st(vec![10.0; 5], 0.0), st(vec![10.2; 5], 0.0));
        let d = choose(
            ["a".into(), "b".into()],
            &labels,
            vec![Ok(same), Ok(far), Ok(near)],
            0.01,
        )
        .unwrap();
        assert_eq!(d.condition, "hot");
        // sigma = sqrt(0.1^2 + 0.3^2 + 0.4^2), difference 2 (the near one: 0.2 / 0.1 = 2)
        assert!((d.separation_sigma - 2.0 / 0.26f64.sqrt()).abs() < 1e-9);
        assert_eq!(d.measured_separation_sigma, 0.0);
    }
}
