//! The diagnosis's answer, one of five, decided from the candidates' tests (see `diagnose.rs`):
//! - `no_effect_needed`: no candidate (effect or input) improves the fit significantly and the
//!   baseline fits within the combined uncertainty;
//! - `unexplained_misfit`: the baseline misses the data (goodness-of-fit p < [`MISFIT_P`]) but no
//!   candidate improves it significantly: the cause is outside both registries;
//! - `explains`: the best significant candidate leaves a residual at the noise (its
//!   goodness-of-fit p >= [`GOF_P`]) and no other comes within [`EQUAL_DELTA_BIC`];
//! - `partial`: the best significant candidate leaves a structured residual (p < [`GOF_P`]); the
//!   words name the regime / condition where it remains and the share of the misfit explained;
//! - `equal`: two or more significant candidates within [`EQUAL_DELTA_BIC`] of the best: the data
//!   cannot tell them apart, and a discriminating measurement is proposed (`discriminate.rs`).
//!
//! An input (a specimen dimension or calibrated constant) is worded as "check the specimen",
//! never as missing physics; an input and an effect within [`EQUAL_DELTA_BIC`] are "confusable".

use super::diagnose::CandidateResult;
use serde::{Deserialize, Serialize};

/// Goodness-of-fit p above which a residual counts as "back at the noise".
pub const GOF_P: f64 = 0.05;
/// Baseline goodness-of-fit p below which an unexplained misfit is reported.
pub const MISFIT_P: f64 = 0.01;
/// Effective dBIC within which two candidates explain the data equally well ("not worth more
/// than a bare mention", Kass & Raftery 1995).
pub const EQUAL_DELTA_BIC: f64 = 2.0;

/// Which of the five answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum VerdictKind {
    NoEffectNeeded,
    UnexplainedMisfit,
    Explains,
    Partial,
    Equal,
}

/// The decision: kind, the best candidate and its equals (names), and the words.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    pub kind: VerdictKind,
    pub best: Option<String>,
    pub best_class: Option<String>,
    pub equals: Vec<String>,
    pub words: String,
}

fn what(c: &CandidateResult) -> String {
    if c.class == "input" {
        let f = &c.fitted[0];
        let iv = f
            .interval
            .as_ref()
            .filter(|i| i.identifiable)
            .map(|i| format!(" ({:.3}-{:.3} at 95 %)", i.lo, i.hi))
            .unwrap_or_default();
        format!(
            "the input {}: the data fit {} = {:.3} {}{iv} instead of the nominal {:.3}: check the specimen",
            c.effect,
            f.name,
            f.value,
            f.unit,
            f.nominal.unwrap_or(f64::NAN)
        )
    } else {
        let fv = c
            .fitted
            .iter()
            .map(|f| {
                let iv = match &f.interval {
                    Some(i) if i.identifiable => format!(" [{:.3}, {:.3}]", i.lo, i.hi),
                    Some(_) => " (not identifiable)".into(),
                    None => String::new(),
                };
                format!("{} = {:.3}{iv}", f.name, f.value)
            })
            .collect::<Vec<_>>()
            .join(", ");
        format!("effect {} ({fv})", c.effect)
    }
}

/// Decide from the baseline's goodness of fit and the candidates (effects and inputs together).
pub fn decide(
    baseline_gof_p: f64,
    baseline_reduced_chi2: f64,
    baseline_where: &[String],
    all: &[&CandidateResult],
) -> Decision {
    let mut sig: Vec<&CandidateResult> = all.iter().copied().filter(|c| c.significant).collect();
    sig.sort_by(|a, b| a.delta_bic.total_cmp(&b.delta_bic));
    let Some(best) = sig.first().copied() else {
        return no_significant(baseline_gof_p, baseline_reduced_chi2, baseline_where, all);
    };
    let equals: Vec<&CandidateResult> = sig[1..]
        .iter()
        .copied()
        .filter(|c| c.delta_bic - best.delta_bic < EQUAL_DELTA_BIC)
        .collect();
    if !equals.is_empty() {
        return equally_good(best, &sig, &equals);
    }
    explains(best)
}

/// No candidate is significant: an unexplained misfit if the baseline misses the data, else no
/// effect needed; either way naming the closest candidate.
fn no_significant(
    baseline_gof_p: f64,
    baseline_reduced_chi2: f64,
    baseline_where: &[String],
    all: &[&CandidateResult],
) -> Decision {
    let best_try = all
        .iter()
        .filter(|c| c.sensitive && c.p_value.is_finite())
        .min_by(|a, b| a.p_value.total_cmp(&b.p_value));
    let tail = best_try
        .map(|c| {
            format!(
                "; the closest, {}, has p = {:.3} (needs < {:.4} after {} candidates)",
                c.effect, c.p_value, c.p_threshold, c.tests
            )
        })
        .unwrap_or_default();
    if baseline_gof_p < MISFIT_P {
        Decision {
            kind: VerdictKind::UnexplainedMisfit,
            best: None,
            best_class: None,
            equals: vec![],
            words: format!(
                "unexplained misfit: the model misses the data (reduced chi^2 {baseline_reduced_chi2:.2}, goodness-of-fit p = {baseline_gof_p:.2e}{}) but no candidate effect or input explains it significantly; the cause is outside both registries{tail}",
                baseline_where.first().map(|w| format!("; {w}")).unwrap_or_default()
            ),
        }
    } else {
        Decision {
            kind: VerdictKind::NoEffectNeeded,
            best: None,
            best_class: None,
            equals: vec![],
            words: format!("no effect needed: the model fits within the combined uncertainty (reduced chi^2 {baseline_reduced_chi2:.2}, p = {baseline_gof_p:.2}) and no candidate improves it significantly{tail}"),
        }
    }
}

/// Several significant candidates within `EQUAL_DELTA_BIC` of the best (`sig` sorted by dBIC,
/// `equals` the ones after the best that tie with it).
fn equally_good(
    best: &CandidateResult,
    sig: &[&CandidateResult],
    equals: &[&CandidateResult],
) -> Decision {
    let names = |v: &[&CandidateResult]| v.iter().map(|c| c.effect.clone()).collect::<Vec<_>>();
    let mixed = equals.iter().any(|c| c.class != best.class);
    let list = std::iter::once(best)
        .chain(equals.iter().copied())
        .map(what)
        .collect::<Vec<_>>()
        .join("; or ");
    Decision {
        kind: VerdictKind::Equal,
        best: Some(best.effect.clone()),
        best_class: Some(best.class.clone()),
        equals: names(equals),
        words: format!(
            "{} explain the misfit equally well (effective dBIC within {EQUAL_DELTA_BIC}){}: {list}",
            names(&sig[..=equals.len()]).join(" and "),
            if mixed { "; an input and an effect are confusable here" } else { "" }
        ),
    }
}

/// One best candidate: it explains the misfit if its residual is back at the noise, else partly.
fn explains(best: &CandidateResult) -> Decision {
    let kind = if best.gof_p >= GOF_P {
        VerdictKind::Explains
    } else {
        VerdictKind::Partial
    };
    let words = match kind {
        VerdictKind::Explains => format!(
            "{} explains the misfit: the residual is back at the noise (reduced chi^2 {:.2}, p = {:.2}; {:.0} % of the misfit beyond noise removed)",
            what(best), best.reduced_chi2, best.gof_p, 100.0 * best.share_of_misfit
        ),
        _ => format!(
            "{} explains {:.0} % of the misfit beyond noise; a structured residual remains (reduced chi^2 {:.2}, p = {:.1e}){}",
            what(best),
            100.0 * best.share_of_misfit,
            best.reduced_chi2,
            best.gof_p,
            best.residual_where.first().map(|w| format!(": {w}")).unwrap_or_default()
        ),
    };
    Decision {
        kind,
        best: Some(best.effect.clone()),
        best_class: Some(best.class.clone()),
        equals: vec![],
        words,
    }
}
