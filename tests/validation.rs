//! The validation loop on data the model did not make.
//!
//! Synthetic "measurements" come from the engine on packing seeds the model never uses (the model
//! ensemble uses seeds 1-3, the specimens 1001 and up), with a hidden change: an effect the
//! baseline lacks, a wrong input (a thinner interlayer than the nominal one in the conditions), or
//! a change outside both registries (unequal fragments with the stated N50, as real fracture
//! patterns have, through `crack_positions_mm`; offset cracks where the conditions say aligned).
//! Seeded Gaussian noise of NOISE x the peak force is added and the uncertainty is *estimated*
//! from the data's scatter (no uncertainty column). Observables: MTCT force-displacement curves
//! at N50 = 10 and 40 to 4 mm, coarse resolution so CI can afford it, and for the third hidden
//! effect also a PVB-only uniaxial tension curve. The diagnosis runs through the pure analysis
//! API with an in-memory run cache.
//!
//! Cases: two controls (baseline physics, other specimens) -> "no effect needed"; three hidden
//! effects, one near the detection limit; a confusable pair; a wrong input reported as an input;
//! two outside changes not reported as explained. Which case runs in CI and which in the ignored
//! `validation_loop_harder_cases` is in the README (Validation loop). The false-alarm rate over
//! many controls is the ignored test `false_alarm_rate_on_controls` (figures in the README).

use axum::body::Body;
use axum::http::{Request, StatusCode};
use fraglam::analysis::diagnose::{diagnose, CandidateResult, Diagnosis};
use fraglam::analysis::measurement::Measurement;
use fraglam::analysis::stats::clopper_pearson;
use fraglam::analysis::verdict::VerdictKind;
use fraglam::input::parse_spec;
use fraglam::service::{app, worker, AppState, ServiceOptions};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::time::Instant;
use tower::ServiceExt;

mod common;
use common::*;

struct App {
    _dir: tempfile::TempDir,
    state: AppState,
    router: axum::Router,
}

fn start() -> (App, worker::Workers) {
    let dir = tempfile::tempdir().unwrap();
    let state = AppState::open(&dir.path().join("v.db"), ServiceOptions::default()).unwrap();
    let workers = worker::start(&state, 1);
    let router = app(state.clone());
    (
        App {
            _dir: dir,
            state,
            router,
        },
        workers,
    )
}

async fn call(
    a: &App,
    method: &str,
    uri: &str,
    body: Option<(&str, String)>,
) -> (StatusCode, Value) {
    let mut req = Request::builder().method(method).uri(uri);
    let body = match body {
        Some((ct, b)) => {
            req = req.header("content-type", ct);
            Body::from(b)
        }
        None => Body::empty(),
    };
    let resp = a
        .router
        .clone()
        .oneshot(req.body(body).unwrap())
        .await
        .unwrap();
    let status = resp.status();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| json!({"raw": String::from_utf8_lossy(&bytes)}));
    (status, v)
}

async fn post(a: &App, uri: &str, v: Value) -> (StatusCode, Value) {
    call(a, "POST", uri, Some(("application/json", v.to_string()))).await
}

/// The MTCT curves at N50 10 and 40, specimens on seeds seed0, seed0 + 1.
fn study(truth: &Value, seed0: u64) -> Vec<Measurement> {
    study_in(truth, seed0, &|c| c)
}

/// `study` with every measurement's conditions passed through `cond` (the model, its controls
/// and the specimens all see them).
fn study_in(truth: &Value, seed0: u64, cond: &dyn Fn(Value) -> Value) -> Vec<Measurement> {
    N50S.iter()
        .enumerate()
        .map(|(k, &n)| measurement(&cond(conditions(n)), truth, seed0 + k as u64))
        .collect()
}

/// The MTCT curves plus a PVB-only uniaxial tension curve of the same material (seed0 + 2), as
/// a careful experimentalist adds one: it sees the PVB without cracks or glass.
fn study_with_ut(truth: &Value, seed0: u64) -> Vec<Measurement> {
    study_with_ut_in(truth, seed0, &|c| c)
}

/// `study_with_ut` with every measurement's conditions passed through `cond`.
fn study_with_ut_in(truth: &Value, seed0: u64, cond: &dyn Fn(Value) -> Value) -> Vec<Measurement> {
    let mut ms = study_in(truth, seed0, cond);
    // only material-level changes reach a UT specimen (no cracks, no glass, no interface)
    let pvb_only: serde_json::Map<String, Value> = truth
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.as_str() == "effects" || k.starts_with("pvb"))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    ms.push(measurement(
        &cond(ut_conditions()),
        &Value::Object(pvb_only),
        seed0 + 2,
    ));
    ms
}

fn run_case(label: &str, truth: &Value, seed0: u64) -> Diagnosis {
    run_on(label, &study(truth, seed0))
}

fn run_on(label: &str, ms: &[Measurement]) -> Diagnosis {
    let t = Instant::now();
    let d = diagnose(&[], ms, &options(), &simulate, &|_, _| {}).unwrap();
    let show = |c: &CandidateResult| {
        format!(
            "{} {:.3}{} p={:.1e} p_null={:.1e} lambda={:.1} dchi2={:.1} dBIC={:.1} vs_alt={:+.1} gof={:.2}",
            c.effect,
            c.fitted.first().map(|f| f.value).unwrap_or(f64::NAN),
            c.fitted
                .first()
                .and_then(|f| f.interval.as_ref())
                .map(|i| format!(
                    "[{:.3},{:.3}{}]",
                    i.lo,
                    i.hi,
                    if i.identifiable { "" } else { " n.i." }
                ))
                .unwrap_or_default(),
            c.p_value,
            c.p_null,
            c.null_scale,
            -c.delta_chi2,
            c.delta_bic,
            c.delta_bic_vs_best_alternative,
            c.gof_p
        )
    };
    eprintln!(
        "== {label}: {:?} best {:?} ({:?}) equals {:?}; baseline chi2 {:.1} (controls {:?}) reduced {:.2} n_eff {:.1} gof p {:.2}; spread x{:.2} of {} members; {} runs + {} probes in {:.0} s\n   effects: {}\n   inputs: {}\n   {}",
        d.verdict_kind,
        d.best,
        d.best_class,
        d.equals,
        d.baseline_chi2,
        d.null_baseline_chi2.iter().map(|c| c.round()).collect::<Vec<_>>(),
        d.baseline_reduced_chi2,
        d.baseline_n_eff,
        d.baseline_gof_p,
        d.spread_factor,
        d.spread_members,
        d.simulations,
        d.probes,
        t.elapsed().as_secs_f64(),
        d.candidates.iter().filter(|c| c.refined).map(show).collect::<Vec<_>>().join("; "),
        d.inputs.iter().filter(|c| c.refined).map(show).collect::<Vec<_>>().join("; "),
        d.verdict
    );
    d
}

/// Whether `name` is the answer or one of its equals.
fn names(d: &Diagnosis, name: &str) -> bool {
    d.best.as_deref() == Some(name) || d.equals.iter().any(|e| e == name)
}

/// The whole loop on other specimens (two controls, three hidden effects, one of them near the
/// detection limit, a fourth with a UT curve, two changes outside both registries, and a
/// confusable pair with its discriminating measurement); every case's outcome is printed
/// (the README table).
#[test]
fn validation_loop_on_other_specimens() {
    let t0 = Instant::now();
    let mut fails: Vec<String> = vec![];
    let mut check = |ok: bool, what: String| {
        if !ok {
            fails.push(what);
        }
    };
    for (label, seed) in [("control A", 1001), ("control B", 1011)] {
        let d = run_case(label, &json!({}), seed);
        check(
            d.verdict_kind == VerdictKind::NoEffectNeeded,
            format!("{label}: {}", d.verdict),
        );
    }
    let hidden = [
        ("edge_debond 3 mm", "edge_debond", "length_mm", 3.0, 1021),
        ("adhesion_loss 0.3", "adhesion_loss", "factor", 0.3, 1031),
        // near the detection limit: an improvement a few times the controls' largest
        (
            "adhesion_loss 0.65 (near the limit)",
            "adhesion_loss",
            "factor",
            0.65,
            1041,
        ),
    ];
    check_hidden(&mut check, &hidden);
    case_third_effect(&mut check);
    case_offset(&mut check);
    case_unequal(&mut check);
    // the confusable pair of two effects above the detection limit, with its discriminating
    // measurement simulated (about 1-3 min on 2 cores)
    case_confusable_rate(&mut check);
    eprintln!("all cases in {:.0} s", t0.elapsed().as_secs_f64());
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

/// A hidden effect (label, effect, parameter, true value, first specimen seed).
type Hidden = (&'static str, &'static str, &'static str, f64, u64);

/// Each hidden effect must be named (as the answer or one of its equals), its truth inside the
/// fitted interval (or the fit within 25 % when it is not identifiable).
fn check_hidden(check: &mut impl FnMut(bool, String), hidden: &[Hidden]) {
    for &(label, effect, param, value, seed) in hidden {
        let d = run_case(
            label,
            &json!({"effects": [{"name": effect, param: value}]}),
            seed,
        );
        check_named(check, &d, label, effect, value);
    }
}

/// `effect` must be named (the answer or one of its equals), its truth `value` inside the fitted
/// interval (or the fit within 25 % when it is not identifiable).
fn check_named(
    check: &mut impl FnMut(bool, String),
    d: &Diagnosis,
    label: &str,
    effect: &str,
    value: f64,
) {
    check(names(d, effect), format!("{label}: {}", d.verdict));
    if let Some(c) = d.candidates.iter().find(|c| c.effect == effect) {
        let f = &c.fitted[0];
        let ok = match &f.interval {
            Some(i) if i.identifiable => i.lo <= value && value <= i.hi,
            _ => (f.value - value).abs() <= 0.25 * value,
        };
        check(ok, format!("{label}: fitted {f:?}"));
    }
}

/// The third different hidden effect: `crack_band_softening` softens the PVB over the cracks,
/// `temperature` all of it, so on MTCT curves alone they are alike; the study adds a PVB-only
/// uniaxial tension curve (no cracks: the softening leaves it as it is, a temperature shift does
/// not). The same specimens without the UT curve must either name it too or call the two equal
/// and propose a discriminating measurement.
fn case_third_effect(check: &mut impl FnMut(bool, String)) {
    let (effect, value, seed) = ("crack_band_softening", 0.4, 1081);
    let truth = json!({"effects": [{"name": effect, "factor": value}]});
    let d = run_on(
        "crack_band_softening 0.4, MTCT + UT",
        &study_with_ut(&truth, seed),
    );
    check_named(check, &d, "crack_band_softening 0.4 + UT", effect, value);
    let d = run_on("crack_band_softening 0.4, MTCT only", &study(&truth, seed));
    check(
        names(&d, effect) || (d.verdict_kind == VerdictKind::Equal && d.discrimination.is_some()),
        format!("crack_band_softening, MTCT only: {}", d.verdict),
    );
}

/// The search options of the confusable-pair and false-alarm cases: the shared ones, with the
/// null's control count from `FRAGLAM_NULL_SEEDS` when set (to measure what more controls buy;
/// default 8) and the discrimination's step budget factor from `FRAGLAM_DISCRIMINATE_BUDGET`
/// (to measure what its own budget costs; default 12, 4 drops the quasi-static test).
fn null_options() -> fraglam::analysis::diagnose::DiagnoseOptions {
    let mut o = options();
    if let Some(j) = std::env::var("FRAGLAM_NULL_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        o.null_seeds = Some(j);
    }
    if let Some(f) = std::env::var("FRAGLAM_DISCRIMINATE_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        o.discriminate_step_budget_factor = Some(f);
    }
    o
}

/// Diagnose `ms` with [`null_options`], printing the verdict and, per refined candidate, the
/// figures behind its null (lambda, each control's gain and signed projection on the fitted
/// response, the data's projection).
fn run_null(label: &str, ms: &[Measurement]) -> Diagnosis {
    run_null_with(label, ms, &null_options())
}

/// [`run_null`] with its own options.
fn run_null_with(
    label: &str,
    ms: &[Measurement],
    opts: &fraglam::analysis::diagnose::DiagnoseOptions,
) -> Diagnosis {
    let t = Instant::now();
    let d = diagnose(&[], ms, opts, &simulate, &|_, _| {}).unwrap();
    eprintln!(
        "== {label}: {:?} best {:?} equals {:?}; baseline chi2 {:.1} (controls {:?}); {} controls; {} runs + {} probes in {:.0} s\n   {}",
        d.verdict_kind,
        d.best,
        d.equals,
        d.baseline_chi2,
        d.null_baseline_chi2.iter().map(|c| c.round()).collect::<Vec<_>>(),
        d.null_seeds.len(),
        d.simulations,
        d.probes,
        t.elapsed().as_secs_f64(),
        d.verdict
    );
    for c in d.candidates.iter().chain(&d.inputs).filter(|c| c.refined) {
        eprintln!(
            "   {} {:.3} dchi2 {:.1} dBIC {:.1} vs_alt {:+.1} p {:.1e} p_null {:.1e} lambda {:.1}; data z {:.2}; controls z {:?}; gains {:?}",
            c.effect,
            c.fitted.first().map_or(f64::NAN, |f| f.value),
            -c.delta_chi2,
            c.delta_bic,
            c.delta_bic_vs_best_alternative,
            c.p_value,
            c.p_null,
            c.null_scale,
            c.data_projection,
            c.null_projections.iter().map(|z| (z * 100.0).round() / 100.0).collect::<Vec<_>>(),
            c.null_gains.iter().map(|g| g.round()).collect::<Vec<_>>()
        );
    }
    if let Some(x) = &d.discrimination {
        for c in &x.conditions {
            eprintln!(
                "   separation {:.2} (max {:.2}) under {} ({} steps{})",
                c.rms_sigma,
                c.max_sigma,
                c.condition,
                c.steps,
                c.note
                    .as_deref()
                    .map(|n| format!("; {n}"))
                    .unwrap_or_default()
            );
        }
        eprintln!(
            "   discrimination: {} runs in {:.1} s, step budget {} ({} x the baseline's), {} condition(s) dropped",
            x.simulations, x.wall_s, x.step_budget, x.step_budget_factor, x.dropped
        );
    }
    d
}

/// A confusable effect and input: a calibration 3 degC off scales the PVB as a stiffer batch
/// would (WLF at 20 degC: a_T^m = 1.36); the answer must call them equal (an effect and an input:
/// confusable) and name a discriminating measurement. Near the detection limit: with the default
/// 8 controls the improvement (dchi^2 277) is 9.3 x the null scale 29.7, p 0.016 (needs 0.0045),
/// so the study asks for 32 controls (README, Shortfalls (3)).
fn case_confusable(check: &mut impl FnMut(bool, String)) {
    let mut opts = null_options();
    opts.null_seeds = Some(opts.null_seeds.unwrap_or(32));
    let d = run_null_with(
        "temperature reference 23 degC (confusable)",
        &study(
            &json!({"effects": [{"name": "temperature", "reference_c": 23.0}]}),
            1051,
        ),
        &opts,
    );
    check(
        d.verdict_kind == VerdictKind::Equal
            && d.discrimination.is_some()
            && names(&d, "temperature"),
        format!("confusable: {}", d.verdict),
    );
}

/// A confusable pair of effects above the detection limit: a hidden Maxwell branch (`pvb_rate`,
/// branch_ratio 1, tau 0.05 s) and a temperature calibration off (`temperature`) both stiffen
/// the PVB at the test's rate: at 200 mm/s the 4 mm of the test take 0.02 s, under the branch's
/// relaxation time, so the branch adds about g (1 - exp(-t / tau)) tau / t = 0.8-1 x the
/// calibrated stiffness, and a WLF shift of the reference scales the stiffness by a_T^m. They
/// differ in what a change of the loading time does (the branch relaxes at a slower grip, the
/// shifted calibration does not) and in strength (the shift scales the soft bonds' strength too,
/// the branch does not). The answer must call them equal and name a discriminating measurement
/// that is a change of the loading rate or the temperature (checked by simulating it).
fn case_confusable_rate(check: &mut impl FnMut(bool, String)) {
    let d = run_null(
        "pvb_rate 1 (confusable with temperature)",
        &study(
            &json!({"effects": [{"name": "pvb_rate", "branch_ratio": 1.0}]}),
            1111,
        ),
    );
    check(
        d.verdict_kind == VerdictKind::Equal && names(&d, "pvb_rate") && names(&d, "temperature"),
        format!("confusable rate/temperature: {}", d.verdict),
    );
    let cond = d.discrimination.as_ref().map(|x| x.condition.clone());
    check(
        cond.as_deref()
            .is_some_and(|c| c.contains("grip speed") || c.contains("degC")),
        format!("confusable rate/temperature: discriminating condition {cond:?}"),
    );
    // the named condition, simulated: a new specimen of the truth (seed 1121) under it must lie
    // nearer the fitted `pvb_rate` than the fitted `temperature` (3-seed means, N50 10)
    let Some(c) = cond else { return };
    let mut change = serde_json::Map::new();
    // the travel the curves are compared over (the slower test's is shorter)
    let mut travel = DISPLACEMENT_MM;
    // "a slower test (grip speed S mm/s, a tenth) to X mm", "a quasi-static test (grip speed S
    // mm/s, a tenth, over the whole travel) to X mm": (S, X)
    let slow = [
        "a slower test (grip speed ",
        "a quasi-static test (grip speed ",
    ]
    .iter()
    .find_map(|p| c.strip_prefix(p))
    .and_then(|r| {
        let (s, rest) = r.split_once(" mm/s")?;
        let x = rest.rsplit_once(") to ")?.1.strip_suffix(" mm")?;
        Some((s.parse::<f64>().ok()?, x.parse::<f64>().ok()?))
    });
    if let Some(v) = c
        .strip_prefix("grip speed ")
        .and_then(|r| r.strip_suffix(" mm/s"))
    {
        change.insert("speed_mm_s".into(), json!(v.parse::<f64>().unwrap()));
    } else if let Some(v) = c
        .strip_prefix("a test at ")
        .and_then(|r| r.strip_suffix(" degC"))
    {
        change.insert("temperature_c".into(), json!(v.parse::<f64>().unwrap()));
    } else if let Some((s, x)) = slow {
        change.insert("speed_mm_s".into(), json!(s));
        if x < DISPLACEMENT_MM - 1e-9 {
            // the run goes 2 % past the last point, as the diagnosis's does
            change.insert("displacement_mm".into(), json!(1.02 * x));
        }
        travel = x;
    } else {
        // a condition this check cannot simulate must not pass unchecked
        check(
            false,
            format!("confusable rate/temperature: named condition {c:?} is not simulated here"),
        );
        return;
    }
    let fitted = |name: &str| -> Value {
        let c = d.candidates.iter().find(|c| c.effect == name).unwrap();
        let mut effects = vec![serde_json::to_value(&c.enable).unwrap()];
        if name != "temperature" && change.contains_key("temperature_c") {
            // the same WLF law in both, calibrated at the measured 20 degC (`discriminate.rs`)
            effects.push(json!({"name": "temperature", "reference_c": 20.0}));
        }
        json!(effects)
    };
    let mean_curve = |effects: &Value, seeds: &[u64]| -> Vec<f64> {
        let mut acc = vec![0.0; 40];
        for &seed in seeds {
            let mut spec = conditions(10.0);
            for (k, v) in &change {
                spec[k] = v.clone();
            }
            spec["effects"] = effects.clone();
            spec["seed"] = json!(seed);
            spec["snapshots"] = json!(0);
            let r = simulate(&parse_spec(&spec).unwrap()).unwrap();
            let (xs, fs) = (&r.curve.displacement_mm, &r.curve.force_n);
            for (k, a) in acc.iter_mut().enumerate() {
                let x = travel * (k + 1) as f64 / 40.0;
                let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
                let f = fs[j - 1] + (fs[j] - fs[j - 1]) * (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
                *a += f / seeds.len() as f64;
            }
        }
        acc
    };
    let mut truth = json!([{"name": "pvb_rate", "branch_ratio": 1.0}]);
    if change.contains_key("temperature_c") {
        truth
            .as_array_mut()
            .unwrap()
            .push(json!({"name": "temperature", "reference_c": 20.0}));
    }
    let specimen = mean_curve(&truth, &[1121]);
    let rms = |a: &[f64]| -> f64 {
        (a.iter()
            .zip(&specimen)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    let (e_rate, e_temp) = (
        rms(&mean_curve(&fitted("pvb_rate"), &[1, 2, 3])),
        rms(&mean_curve(&fitted("temperature"), &[1, 2, 3])),
    );
    eprintln!("   under {c}: the truth's specimen is {e_rate:.2} N rms from the fitted pvb_rate, {e_temp:.2} N from the fitted temperature");
    check(
        e_rate < e_temp,
        format!("confusable rate/temperature: under {c} the truth is nearer temperature ({e_temp:.2} N) than pvb_rate ({e_rate:.2} N)"),
    );
}

/// A wrong input on the paper's TCT numbers: the specimens' interlayer is 12 % thinner than the
/// nominal (1.34 mm measured for 1.52 nominal; here 0.67 mm for the MTCT's 0.76), and the study
/// holds the MTCT curves plus a PVB-only uniaxial tension curve (a separate film, not laminated:
/// the laminates' interlayer does not reach it, `study_with_ut`). On MTCT curves alone a 12 %
/// thinner interlayer and a 10 % softer PVB are nearly the same change (membrane stiffness E t);
/// the UT curve holds the PVB's own modulus. The answer must be the input class, naming
/// `interlayer_mm` with its interval holding the truth, in the words "instead of the nominal ...:
/// check the specimen".
///
/// The model's trials of `interlayer_mm` are the nominal specimen mapped onto the trial
/// thickness (paired packings, `engine/packing/mapped.rs`, `analysis/inputs.rs`); the specimens
/// are fresh packings of 0.67 mm on their own seeds. Before the paired packings every trial drew
/// a new packing (measured 2026-12-15: the coarse MTCT force was not monotone in the thickness,
/// N50 40 at 2 mm: 24.7 N at 0.62 mm, 28.7 at 0.76, 35.9 at 0.90, 31.4 at 1.00), and the case
/// failed (README, Validation loop, Shortfalls (1)). With them, at the coarse radii (measured
/// 2026-12-24 05:21-05:33 UTC, load 15-18) `interlayer_mm` was refined and significant (0.608 mm
/// at the lower bound, 95 %: 0.608-0.708, p 1.8e-4) but `crack_band_softening` 0.772 fitted
/// better (dchi^2 206 against 171): with 2-3 PVB disks across, the fresh coarse packings of 0.67
/// mm are softer than any mapped thickness in the window. At half the PVB radius
/// ([`WRONG_INPUT_PVB_RADIUS_SCALE`], 2026-12-25 05:38-06:03 UTC, load 5-12, 1470 s) it passes:
/// `interlayer_mm` 0.608 (95 %: 0.608-0.684) is the answer, dchi^2 76.8, p 1.4e-3, reported as
/// equal with `crack_band_softening` 0.929 (chi^2 +11.8) and `width_mm` 38.8 (+15.5); still at
/// the lower bound; the same on the final code (06:35-06:42 UTC, load 2-4, 412 s). Minutes,
/// not CI's seconds: it stays in the ignored `validation_loop_harder_cases`.
fn case_wrong_input(check: &mut impl FnMut(bool, String)) {
    let truth = json!({"interlayer_mm": 0.67});
    let d = run_on(
        "interlayer 0.67 mm for 0.76 (wrong input), MTCT + UT, pvb.radius_scale 0.5",
        &wrong_input_study(&truth, 1061, true),
    );
    check_input(check, &d, "wrong input + UT", "interlayer_mm", 0.67);
}

/// The same specimens without the UT curve (informative: on MTCT curves alone the thinner
/// interlayer and a softer PVB are confusable): the input must be named, as the answer or as one
/// of equals with a discriminating measurement. At [`WRONG_INPUT_PVB_RADIUS_SCALE`] (2026-12-25
/// 06:09-06:23 UTC, load 2-7, 816 s) it passes: `interlayer_mm` first, equal with `width_mm` and
/// `crack_band_softening` (the same fits as with the UT curve, which none of the three reaches).
fn case_wrong_input_mtct_only(check: &mut impl FnMut(bool, String)) {
    let d = run_on(
        "interlayer 0.67 mm for 0.76 (wrong input), MTCT only, pvb.radius_scale 0.5",
        &wrong_input_study(&json!({"interlayer_mm": 0.67}), 1061, false),
    );
    check(
        (d.best_class.as_deref() == Some("input") && names(&d, "interlayer_mm"))
            || (d.verdict_kind == VerdictKind::Equal
                && names(&d, "interlayer_mm")
                && d.discrimination.is_some()),
        format!("wrong input, MTCT only: {}", d.verdict),
    );
}

/// PVB disk size of the wrong-input cases, as a factor on the coarse radii (`pvb.radius_scale`,
/// in the conditions, so the model and the specimens both have it): at the coarse radii only
/// about 2-3 PVB disks fit across the 0.76 mm interlayer, and a fresh packing's force steps with
/// that count (README, Validation loop, Shortfalls (1)); half the radius puts about 4-5 across.
const WRONG_INPUT_PVB_RADIUS_SCALE: f64 = 0.5;

/// The wrong-input study: the MTCT curves at N50 10 and 40 (specimens on seeds seed0, seed0 + 1)
/// and, `with_ut`, the PVB-only UT curve (seed0 + 2), as `study` / `study_with_ut` but with the
/// conditions at [`WRONG_INPUT_PVB_RADIUS_SCALE`]. Only the laminates get `truth` (a dimension
/// of the laminate: the UT film is cut from the sheet on its own).
fn wrong_input_study(truth: &Value, seed0: u64, with_ut: bool) -> Vec<Measurement> {
    let finer = |mut c: Value| {
        c["pvb"] = json!({"radius_scale": WRONG_INPUT_PVB_RADIUS_SCALE});
        c
    };
    if with_ut {
        study_with_ut_in(truth, seed0, &finer)
    } else {
        study_in(truth, seed0, &finer)
    }
}

/// `input` must be the answer of the input class with the words of an input, its truth `value`
/// inside the fitted interval (or the fit within 5 % when it is not identifiable).
fn check_input(
    check: &mut impl FnMut(bool, String),
    d: &Diagnosis,
    label: &str,
    input: &str,
    value: f64,
) {
    check(
        d.best_class.as_deref() == Some("input")
            && d.best.as_deref() == Some(input)
            && d.verdict.contains("check the specimen"),
        format!("{label}: {}", d.verdict),
    );
    match d.inputs.iter().find(|c| c.effect == input) {
        Some(c) => {
            let f = &c.fitted[0];
            let ok = match &f.interval {
                Some(i) if i.identifiable => i.lo <= value && value <= i.hi,
                _ => (f.value - value).abs() <= 0.05 * value,
            };
            check(ok, format!("{label}: fitted {f:?}"));
        }
        None => check(false, format!("{label}: `{input}` was not tried")),
    }
}

/// Outside both registries: unequal fragments (alternately 0.6 and 1.4 of the mean length) with
/// the stated N50's fragment count and mean spacing, as real fracture patterns have; the model's
/// fragments are equal. It must not be reported as explained.
fn case_unequal(check: &mut impl FnMut(bool, String)) {
    let d = run_case(
        "unequal fragments 0.6/1.4 (outside both registries)",
        &json!({"unequal_fragments": 0.4}),
        1091,
    );
    check(
        d.verdict_kind != VerdictKind::Explains && d.verdict_kind != VerdictKind::NoEffectNeeded,
        format!("unequal fragments: {}", d.verdict),
    );
}

#[test]
fn unequal_cracks_keep_the_count_and_mean_spacing() {
    for n50 in N50S {
        let l = 50.0 / f64::sqrt(n50);
        let x = unequal_cracks(n50, 0.4);
        let gaps: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let mean = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
        assert!(
            (mean - l).abs() < 1e-9 * l,
            "N50 {n50}: mean spacing {mean} for {l}"
        );
        assert!((gaps[0] - 0.6 * l).abs() < 1e-9 && (gaps[1] - 1.4 * l).abs() < 1e-9);
        assert!(x[0] > 2.0 && x[x.len() - 1] < MTCT_LENGTH_MM - 2.0);
    }
}

/// Outside both registries: offset cracks where the conditions say aligned.
fn case_offset(check: &mut impl FnMut(bool, String)) {
    let d = run_case(
        "offset cracks (outside both registries)",
        &json!({"cracks": "offset"}),
        1071,
    );
    check(
        d.verdict_kind != VerdictKind::Explains && d.verdict_kind != VerdictKind::NoEffectNeeded,
        format!("outside: {}", d.verdict),
    );
}

/// The cases too slow for CI or that do not pass yet (README, Validation loop: the table and the
/// shortfalls): the confusable pair at the detection limit passes (23 degC, with 32 controls;
/// ~16 min under load 10-19; the pair above the limit is in the CI test); the wrong input passes at half the PVB radius
/// (5-7 min at load 2-4, 14-25 min under load 5-13, 2026-12-25). Run with `--ignored`.
#[test]
#[ignore = "shortfalls at coarse resolution, see README Validation loop"]
fn validation_loop_harder_cases() {
    let t0 = Instant::now();
    let mut fails: Vec<String> = vec![];
    let mut check = |ok: bool, what: String| {
        if !ok {
            fails.push(what);
        }
    };
    case_confusable(&mut check);
    case_wrong_input(&mut check);
    case_wrong_input_mtct_only(&mut check);
    eprintln!("all cases in {:.0} s", t0.elapsed().as_secs_f64());
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

/// Runs `case` alone with the same checks as `validation_loop_harder_cases` (to look at one case:
/// `cargo test --release --test validation -- --ignored one_case_ --nocapture`).
fn one_case(case: fn(&mut dyn FnMut(bool, String))) {
    let mut fails: Vec<String> = vec![];
    case(&mut |ok: bool, what: String| {
        if !ok {
            fails.push(what);
        }
    });
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

#[test]
#[ignore]
fn one_case_wrong_input() {
    one_case(|c| case_wrong_input(&mut |ok, w| c(ok, w)));
}

#[test]
#[ignore]
fn one_case_confusable_rate() {
    one_case(|c| case_confusable_rate(&mut |ok, w| c(ok, w)));
}

#[test]
#[ignore]
fn one_case_wrong_input_mtct_only() {
    one_case(|c| case_wrong_input_mtct_only(&mut |ok, w| c(ok, w)));
}

#[test]
#[ignore]
fn one_case_confusable() {
    one_case(|c| case_confusable(&mut |ok, w| c(ok, w)));
}

/// False-alarm rate of the decision rule: `FRAGLAM_CONTROLS` control studies (default 20;
/// baseline physics on other specimens, seeds 2001, 2011, ..., estimated uncertainty) must get
/// "no effect needed" in all but at most 1 in 20. Prints the count with its exact 95 %
/// (Clopper-Pearson) interval and which controls alarmed. Ignored in CI (20 diagnoses, about 20-30
/// min on a 2-core box); run with `cargo test --release --test validation -- --ignored
/// false_alarm_rate_on_controls --nocapture` (`FRAGLAM_CONTROLS=32` for 32 studies).
#[test]
#[ignore]
fn false_alarm_rate_on_controls() {
    let controls: u64 = std::env::var("FRAGLAM_CONTROLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(20);
    let t0 = Instant::now();
    let mut alarms = vec![];
    let mut closest = vec![];
    for k in 0..controls {
        let d = run_null(&format!("control {k}"), &study(&json!({}), 2001 + 10 * k));
        let p = d
            .candidates
            .iter()
            .chain(&d.inputs)
            .filter(|c| c.p_value.is_finite())
            .map(|c| c.p_value)
            .fold(1.0, f64::min);
        closest.push(p);
        if d.verdict_kind != VerdictKind::NoEffectNeeded {
            alarms.push(format!(
                "control {k} (seeds {}/{}): {:?} {}",
                2001 + 10 * k,
                2002 + 10 * k,
                d.verdict_kind,
                d.verdict
            ));
        }
    }
    let (lo, hi) = clopper_pearson(alarms.len() as u64, controls, 0.05);
    eprintln!(
        "false alarms: {} of {controls} (95 % Clopper-Pearson {:.4}-{:.4}) in {:.0} s; smallest candidate p per control: {:?}\n{}",
        alarms.len(),
        lo,
        hi,
        t0.elapsed().as_secs_f64(),
        closest
            .iter()
            .map(|p| format!("{p:.1e}"))
            .collect::<Vec<_>>(),
        alarms.join("\n")
    );
    assert!(
        alarms.len() as u64 * 20 <= controls,
        "{} of {controls}:\n{}",
        alarms.len(),
        alarms.join("\n")
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_uploads_name_line_and_column() {
    let (a, workers) = start();
    let uri = "/api/measurements?name=x&test=mtct&n50=20";
    let (s, v) = call(
        &a,
        "POST",
        uri,
        Some((
            "text/csv",
            "displacement_mm,force_n\n0.5,10\n1.0,12\n1.5,1e\n".into(),
        )),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["code"], "invalid_csv");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 4, column 2:"),
        "{v}"
    );
    let (s, v) = call(
        &a,
        "POST",
        uri,
        Some(("text/csv", "time_s,force_n\n0.5,10\n".into())),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 1, column 1:"),
        "{v}"
    );
    let (s, v) = call(
        &a,
        "POST",
        "/api/measurements?name=x&test=mtct&n50=-2",
        Some((
            "text/csv",
            "displacement_mm,force_n\n0.5,10\n1,2\n2,3\n".into(),
        )),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "conditions.n50", "{v}");
    let (s, v) = call(
        &a,
        "POST",
        "/api/measurements",
        Some(("application/json", "{\"name\": \"x\",".into())),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("line 1, column"),
        "{v}"
    );
    // JSON columns and a table of the initial modulus against N50 are accepted
    let (s, v) = post(&a, "/api/measurements", json!({"name": "k", "conditions": {"test": "mtct", "displacement_mm": 3, "resolution": "coarse"}, "csv": "n50,initial_modulus_mpa,initial_modulus_sd_mpa\n10,60,3\n45,40,2\n"})).await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
    assert_eq!(v["kind"], "table");
    let (s, v) = post(&a, "/api/measurements", json!({"name": "j", "conditions": {"test": "tct", "temperature": 30}, "columns": {"strain": [0.01, 0.02, 0.03], "stress_mpa": [1, 2, "x"]}, "uncertainty": 0.1})).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "columns.stress_mpa[2]", "{v}");
    // models are checked against the registry
    let (s, v) = post(
        &a,
        "/api/models",
        json!({"name": "m", "effects": [{"name": "edge_debond", "length_mm": 99}]}),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "effects[0].length_mm", "{v}");
    let (s, _) = call(&a, "GET", "/api/studies/999", None).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
    a.state.begin_shutdown();
    tokio::task::spawn_blocking(move || workers.join())
        .await
        .unwrap();
}

/// The custom-effect tutorial: its code block is the real file, and the effect it builds runs and
/// softens the laminate as it should.
#[test]
fn tutorial_effect_is_the_shipped_file_and_softens_the_laminate() {
    let doc = include_str!("../docs/custom-effect.md");
    let file = include_str!("../src/engine/effects/crack_band_softening.rs");
    let start = doc
        .find("```rust\n//! `crack_band_softening`")
        .expect("tutorial code block")
        + "```rust\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    assert_eq!(
        block, file,
        "docs/custom-effect.md code block differs from src/engine/effects/crack_band_softening.rs"
    );
    assert!(fraglam::engine::effects::registry()
        .iter()
        .any(|r| r.name == "crack_band_softening"));
    let run = |effects: Value| {
        let plan = parse_spec(&json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "n50": 20, "snapshots": 0, "effects": effects})).unwrap();
        fraglam::engine::run(&plan, &mut fraglam::engine::Silent).unwrap()
    };
    let base = run(json!([]));
    let soft = run(json!([{"name": "crack_band_softening", "factor": 0.3, "band_mm": 2}]));
    let mean_force = |r: &fraglam::engine::RunResult| {
        r.curve.force_n.iter().sum::<f64>() / r.curve.force_n.len() as f64
    };
    eprintln!(
        "initial modulus {:.1} -> {:.1} MPa; mean force {:.1} -> {:.1} N",
        base.metrics.initial_modulus_mpa,
        soft.metrics.initial_modulus_mpa,
        mean_force(&base),
        mean_force(&soft)
    );
    assert!(soft.metrics.initial_modulus_mpa < 0.95 * base.metrics.initial_modulus_mpa);
    assert!(mean_force(&soft) < 0.95 * mean_force(&base));
    // factor 1 is the baseline exactly
    let same = run(json!([{"name": "crack_band_softening", "factor": 1.0}]));
    assert_eq!(same.curve.force_n, base.curve.force_n);
}

/// A study stores its ensemble (seeds per prediction, first seed); its comparisons and diagnoses
/// use it unless the request names its own; 0 or over the maximum is a 422 naming the field, and
/// nothing stored is lost. No workers run: the queued jobs are only read back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn study_ensemble_is_checked_stored_and_used() {
    let dir = tempfile::tempdir().unwrap();
    let state = AppState::open(&dir.path().join("e.db"), ServiceOptions::default()).unwrap();
    let a = App {
        _dir: dir,
        state: state.clone(),
        router: app(state),
    };
    let (s, m) = post(&a, "/api/measurements", json!({"name": "m", "conditions": {"test": "mtct", "n50": 20, "displacement_mm": 2, "resolution": "coarse"},
        "columns": {"displacement_mm": [0.5, 1.0, 1.5, 2.0], "force_n": [10, 20, 30, 40]}, "uncertainty": 1.0})).await;
    assert_eq!(s, StatusCode::CREATED, "{m}");
    let (s, model) = post(&a, "/api/models", json!({"name": "base", "effects": []})).await;
    assert_eq!(s, StatusCode::CREATED, "{model}");
    let (mid, model_id) = (m["id"].clone(), model["id"].clone());
    for (bad, field) in [(json!(0), "seeds"), (json!(17), "seeds")] {
        let (s, v) = post(
            &a,
            "/api/studies",
            json!({"name": "s", "measurements": [mid], "seeds": bad}),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert_eq!(v["error"]["field"], field, "{v}");
    }
    let (_, list) = call(&a, "GET", "/api/studies", None).await;
    assert_eq!(list["studies"].as_array().unwrap().len(), 0, "{list}");
    let (s, st) = post(&a, "/api/studies", json!({"name": "s", "measurements": [mid], "models": [model_id], "seeds": 5, "first_seed": 7})).await;
    assert_eq!(s, StatusCode::CREATED, "{st}");
    let sid = st["id"].as_i64().unwrap();
    let cid = st["comparisons"][0].as_i64().unwrap();
    let (_, job) = call(&a, "GET", &format!("/api/comparisons/{cid}"), None).await;
    assert_eq!(
        job["request"]["ensemble"],
        json!({"seeds": 5, "first_seed": 7}),
        "{job}"
    );
    // a diagnosis request with a bad ensemble is refused and leaves the study as it was
    for bad in [json!(0), json!(17)] {
        let (s, v) = post(
            &a,
            "/api/diagnoses",
            json!({"study_id": sid, "model_id": model_id, "seeds": bad}),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert_eq!(v["error"]["field"], "seeds", "{v}");
    }
    let (s, v) = post(
        &a,
        "/api/diagnoses",
        json!({"study_id": sid, "model_id": model_id, "null_seeds": 1}),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["field"], "null_seeds", "{v}");
    // the discrimination's own step budget: 1..=40 x the baseline's steps
    for bad in [json!(0.5), json!(41)] {
        let (s, v) = post(
            &a,
            "/api/diagnoses",
            json!({"study_id": sid, "model_id": model_id, "discriminate_step_budget_factor": bad}),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert_eq!(
            v["error"]["field"], "discriminate_step_budget_factor",
            "{v}"
        );
    }
    let (_, study) = call(&a, "GET", &format!("/api/studies/{sid}"), None).await;
    assert_eq!(study["diagnoses"].as_array().unwrap().len(), 0, "{study}");
    assert_eq!(
        (study["seeds"].as_u64(), study["first_seed"].as_u64()),
        (Some(5), Some(7))
    );
    // the diagnosis takes the study's ensemble; the study keeps it after recording the job
    let (s, v) = post(
        &a,
        "/api/diagnoses",
        json!({"study_id": sid, "model_id": model_id, "inputs": [], "candidates": ["edge_debond"]}),
    )
    .await;
    assert_eq!(s, StatusCode::ACCEPTED, "{v}");
    let (_, job) = call(&a, "GET", &format!("/api/diagnoses/{}", v["id"]), None).await;
    assert_eq!(job["request"]["options"]["seeds"], 5, "{job}");
    assert_eq!(job["request"]["options"]["first_seed"], 7, "{job}");
    let (_, study) = call(&a, "GET", &format!("/api/studies/{sid}"), None).await;
    assert_eq!(study["diagnoses"].as_array().unwrap().len(), 1, "{study}");
    assert_eq!(study["seeds"], 5, "{study}");
    // a comparison request may name its own ensemble; a bad one is a 422
    let (s, v) = post(
        &a,
        "/api/comparisons",
        json!({"model_id": model_id, "study_id": sid, "seeds": 0}),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["field"], "seeds", "{v}");
    let (s, v) = post(
        &a,
        "/api/comparisons",
        json!({"model_id": model_id, "study_id": sid, "seeds": 2}),
    )
    .await;
    assert_eq!(s, StatusCode::ACCEPTED, "{v}");
    let (_, job) = call(&a, "GET", &format!("/api/comparisons/{}", v["id"]), None).await;
    assert_eq!(
        job["request"]["ensemble"],
        json!({"seeds": 2, "first_seed": 7}),
        "{job}"
    );
}

/// Control A alone (inputs helper: a quick check that the paired interlayer trials keep the
/// control's verdict): `cargo test --release --test validation -- --ignored one_case_control_a`.
#[test]
#[ignore]
fn one_case_control_a() {
    let d = run_case("control A", &json!({}), 1001);
    assert_eq!(d.verdict_kind, VerdictKind::NoEffectNeeded, "{}", d.verdict);
}

/// Control B alone, as `one_case_control_a`.
#[test]
#[ignore]
fn one_case_control_b() {
    let d = run_case("control B", &json!({}), 1011);
    assert_eq!(d.verdict_kind, VerdictKind::NoEffectNeeded, "{}", d.verdict);
}
