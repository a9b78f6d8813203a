//! Coverage of the fitted-parameter intervals on specimens the model did not make.
//!
//! A 95 % interval should hold the truth in about 95 of 100 specimens. The hidden-effect cases of
//! `tests/validation.rs` are single specimens; here each of three hidden effects is made on
//! several packing seeds of its own (3001 and up: neither the model's 1-3, the null's controls
//! 100001+, nor the validation specimens 1001+), with the same coarse MTCT study (N50 10 and 40 to
//! 4 mm, 2 % noise, uncertainty estimated from the scatter) and the same search settings as the
//! validation loop, and we count the specimens whose interval holds the truth (among those where
//! the effect was refined and so has an interval; the others are counted apart) - both the
//! calibrated interval (profile plus the packing part, `src/analysis/intervals.rs`) and its
//! statistical part alone (the profile-likelihood interval as it was before the packing part).
//!
//! The pass rule is a one-sided binomial test of the calibrated count against 95 %: it fails when
//! so few cover that P(X <= count | n, 0.95) < 0.05. It also fails when a calibrated interval of
//! the named effect reaches the neutral value (the widening must not hide the effect). Ignored in
//! CI (12 diagnoses); run with
//! `cargo test --release --test interval_coverage -- --ignored interval_coverage --nocapture`.
//! `intervals_on_the_validation_specimens` (ignored, 5 diagnoses) re-runs the validation loop's
//! own hidden-effect specimens and prints the interval before (statistical part) and after.

use fraglam::analysis::bounds::{self, Neutral};
use fraglam::analysis::diagnose::{diagnose, Diagnosis};
use fraglam::analysis::measurement::Measurement;
use fraglam::analysis::stats;
use serde_json::{json, Value};
use std::time::Instant;

mod common;
use common::*;

/// The hidden effects: (effect, parameter, true value).
const HIDDEN: [(&str, &str, f64); 3] = [
    ("adhesion_loss", "factor", 0.3),
    ("crack_band_softening", "factor", 0.4),
    ("edge_debond", "length_mm", 3.0),
];
/// Specimens per hidden effect: seeds FIRST_SEED + 10 k (and + 1 for the second curve).
const SPECIMENS: u64 = 4;
const FIRST_SEED: u64 = 3001;

/// The MTCT curves at N50 10 and 40 on seeds seed, seed + 1; with `with_ut` also the PVB-only
/// UT curve on seed + 2 (the effect's change reaches it).
fn study(truth: &Value, seed: u64, with_ut: bool) -> Vec<Measurement> {
    let mut ms: Vec<Measurement> = N50S
        .iter()
        .enumerate()
        .map(|(i, &n50)| measurement(&conditions(n50), truth, seed + i as u64))
        .collect();
    if with_ut {
        ms.push(measurement(&ut_conditions(), truth, seed + 2));
    }
    ms
}

/// Smallest count c of n with P(X <= c | n, p) >= 0.05: fewer covering than c rejects coverage p.
fn binomial_floor(n: u64, p: f64) -> u64 {
    (0..=n)
        .find(|&c| stats::binomial_cdf(c, n, p) >= 0.05)
        .unwrap_or(n)
}

#[test]
fn binomial_floor_matches_the_tail() {
    // n = 12 at 95 %: P(X <= 9) = 0.020, P(X <= 10) = 0.118, so at least 10 must cover
    assert_eq!(binomial_floor(12, 0.95), 10);
    assert_eq!(binomial_floor(1, 0.95), 0);
}

/// One specimen's interval of its hidden effect.
struct Row {
    /// The effect was refined, so it has an interval (a screened-out effect has none: a miss of
    /// the detection, not of the interval).
    has_interval: bool,
    /// The calibrated interval holds the truth.
    covers: bool,
    /// Its statistical part alone does.
    covers_statistical: bool,
    /// The effect is named and its calibrated interval reaches the neutral value.
    hides: bool,
}

/// Diagnose one specimen with a hidden `effect` (`param` = `truth`) and report its interval.
fn case(effect: &str, param: &str, truth: f64, seed: u64, with_ut: bool, t0: Instant) -> Row {
    let neutral = match bounds::window(effect, param).map(|w| w.neutral) {
        Some(Neutral::Value(v)) => v,
        _ => panic!("{effect}.{param}: no neutral value"),
    };
    let t = json!({"effects": [{"name": effect, param: truth}]});
    let ms = study(&t, seed, with_ut);
    let d: Diagnosis = diagnose(&[], &ms, &options(), &simulate, &|_, _| {}).unwrap();
    let f = d
        .candidates
        .iter()
        .find(|c| c.effect == effect)
        .map(|c| &c.fitted[0]);
    let iv = f.and_then(|f| f.interval.as_ref());
    let (covers, covers_statistical) = iv.map_or((false, false), |i| {
        (
            i.lo <= truth && truth <= i.hi,
            i.statistical_lo <= truth && truth <= i.statistical_hi,
        )
    });
    let named = d.best.as_deref() == Some(effect) || d.equals.iter().any(|e| e == effect);
    let hides = named && iv.is_some_and(|i| i.lo <= neutral && neutral <= i.hi);
    eprintln!(
        "== {effect} {truth}{} seed {seed}: {:?} best {:?}; fitted {:.3}; calibrated {}; statistical {}; packing sd {:.3} (chi^2 rise {:.1} + packing {:.1}, J {}){} [{:.0} s]",
        if with_ut { " (MTCT + UT)" } else { "" },
        d.verdict_kind,
        d.best,
        f.map_or(f64::NAN, |f| f.value),
        iv.map_or("none".into(), |i| format!(
            "[{:.3}, {:.3}]{}{} {}",
            i.lo,
            i.hi,
            if i.identifiable { "" } else { " n.i." },
            if i.open_lo || i.open_hi { " open" } else { "" },
            if covers { "covers" } else { "MISSES" }
        )),
        iv.map_or("none".into(), |i| format!(
            "[{:.3}, {:.3}] {}",
            i.statistical_lo,
            i.statistical_hi,
            if covers_statistical { "covers" } else { "misses" }
        )),
        iv.map_or(f64::NAN, |i| i.packing_sd),
        iv.map_or(f64::NAN, |i| i.statistical_delta_chi2),
        iv.map_or(f64::NAN, |i| i.packing_delta_chi2),
        iv.map_or(0, |i| i.packing_samples),
        if hides { " REACHES THE NEUTRAL VALUE" } else { "" },
        t0.elapsed().as_secs_f64()
    );
    Row {
        has_interval: iv.is_some(),
        covers,
        covers_statistical,
        hides,
    }
}

/// Counts and the pass rule over a set of specimens.
fn judge(rows: &[(String, Row)], t0: Instant) {
    let without = rows.iter().filter(|r| !r.1.has_interval).count();
    let n = (rows.len() - without) as u64;
    let covered = rows.iter().filter(|r| r.1.covers).count() as u64;
    let stat = rows.iter().filter(|r| r.1.covers_statistical).count() as u64;
    let floor = binomial_floor(n, 0.95);
    eprintln!(
        "coverage: calibrated {covered} of {n}, statistical part alone {stat} of {n} (at least {floor} needed for 95 %); {without} of {} specimens without an interval (effect not refined); {:.0} s",
        rows.len(),
        t0.elapsed().as_secs_f64()
    );
    let hides: Vec<&str> = rows
        .iter()
        .filter(|r| r.1.hides)
        .map(|r| r.0.as_str())
        .collect();
    assert!(
        hides.is_empty(),
        "intervals reach the neutral value: {hides:?}"
    );
    assert!(
        covered >= floor,
        "{covered} of {n} calibrated intervals cover the truth (95 % needs at least {floor})"
    );
}

#[test]
#[ignore = "12 coarse diagnoses; figures in README, Validation loop, Interval calibration"]
fn interval_coverage() {
    let t0 = Instant::now();
    let mut rows = vec![];
    for (effect, param, truth) in HIDDEN {
        for k in 0..SPECIMENS {
            let seed = FIRST_SEED + 10 * k;
            let r = case(effect, param, truth, seed, false, t0);
            rows.push((format!("{effect} seed {seed}"), r));
        }
    }
    judge(&rows, t0);
}

/// The hidden-effect specimens of `tests/validation.rs` (the same seeds, study and settings), with
/// the statistical part (the interval before the packing part) and the calibrated one side by
/// side: each calibrated interval must hold its truth.
#[test]
#[ignore = "5 coarse diagnoses; figures in README, Validation loop, Interval calibration"]
fn intervals_on_the_validation_specimens() {
    let t0 = Instant::now();
    let cases = [
        ("edge_debond", "length_mm", 3.0, 1021, false),
        ("adhesion_loss", "factor", 0.3, 1031, false),
        ("adhesion_loss", "factor", 0.65, 1041, false),
        ("crack_band_softening", "factor", 0.4, 1081, true),
        ("crack_band_softening", "factor", 0.4, 1081, false),
    ];
    let mut rows = vec![];
    for (effect, param, truth, seed, with_ut) in cases {
        let r = case(effect, param, truth, seed, with_ut, t0);
        rows.push((format!("{effect} {truth} seed {seed}"), r));
    }
    let n = rows.len();
    let covered = rows.iter().filter(|r| r.1.covers).count();
    judge(&rows, t0);
    assert_eq!(
        covered, n,
        "every validation specimen's interval must hold its truth"
    );
}
