//! The diagnosis's answer, one of five, decided from the candidates' tests (see `diagnose.rs`):
//! - `no_effect_needed`: no candidate (effect or input) improves the fit significantly and the
//!   baseline fits within the combined uncertainty;
//! - `unexplained_misfit`: the baseline misses the data (goodness-of-fit p < [`MISFIT_P`]) but no
//!   candidate improves it significantly: the cause is outside both registries;
//! - `explains`: the best significant candidate leaves a residual at the noise (its
//!   goodness-of-fit p >= [`GOF_P`]) and no other comes within [`EQUAL_DELTA_BIC`];
//! - `partial`: the best significant candidate leaves a structured residual (p < [`GOF_P`]); the
//!   words name the regime / condition where it remains and the share of the misfit explained;
//! - `equal`: two or more significant candidates the data cannot tell apart: within
//!   [`EQUAL_DELTA_BIC`] of the best, or [`tied`] with it (their chi^2 difference within the
//!   scatter one specimen's packing puts on it); a discriminating measurement is proposed
//!   (`discriminate.rs`).
//!
//! Why the second test: the effective dBIC scales each candidate's chi^2 by its *own* n_eff (the
//! lag-1 autocorrelation of its residual), so of two fits with the same chi^2 one can lead by
//! 10-15 on a 3 % difference of n_eff; and a specimen on another packing seed moves the two
//! candidates' chi^2 by different amounts when their responses differ in shape. The null's J
//! controls measure that (`null.rs`): on the residual r_j of control j (against the baseline
//! mean) the chi^2 difference of two fixed fits a, b changes by 2 r_j^T W (g_a - g_b), g the
//! fitted responses (`CandidateResult::null_cross` holds r_j^T W g per control). Its sd is
//! estimated as the rms over the controls about zero (the specimen shares the ensemble mean's own
//! offset with every control, as in `intervals.rs`), and the pair is tied when
//! |chi^2_a - chi^2_b| <= t_0.975,J x that sd: a 95 % two-sided statement that the data do not
//! prefer one (fits held fixed: to first order; the refit of each candidate absorbs a part of
//! the deviation along its own response).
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

/// The sd of the chi^2 difference of candidates `a` and `b` that one specimen's packing causes,
/// from the controls: 2 rms_j(x_a,j - x_b,j), x = `null_cross` (see the module header); None
/// without two or more common controls.
pub fn chi2_difference_sd(a: &CandidateResult, b: &CandidateResult) -> Option<f64> {
    let (xa, xb) = (&a.null_cross, &b.null_cross);
    if xa.len() != xb.len() || xa.len() < 2 {
        return None;
    }
    let d: Vec<f64> = xa
        .iter()
        .zip(xb)
        .map(|(p, q)| p - q)
        .filter(|v| v.is_finite())
        .collect();
    if d.len() < 2 {
        return None;
    }
    Some(2.0 * (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt())
}

/// Whether the data cannot prefer `a` or `b`: |chi^2_a - chi^2_b| within t_0.975,J times
/// [`chi2_difference_sd`] (J the controls behind it; false without controls).
pub fn tied(a: &CandidateResult, b: &CandidateResult) -> bool {
    let Some(sd) = chi2_difference_sd(a, b) else {
        return false;
    };
    let j = a.null_cross.len() as f64;
    (a.chi2 - b.chi2).abs() <= super::intervals::student_t(j) * sd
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
        .filter(|c| c.delta_bic - best.delta_bic < EQUAL_DELTA_BIC || tied(best, c))
        .collect();
    if !equals.is_empty() {
        return equally_good(best, &equals);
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

/// Several significant candidates the data cannot tell apart: the best and `equals`, the ones
/// after it that tie with it (dBIC margin or [`tied`]).
fn equally_good(best: &CandidateResult, equals: &[&CandidateResult]) -> Decision {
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
            "{} explain the misfit equally well (effective dBIC within {EQUAL_DELTA_BIC}, or chi^2 within the 95 % scatter one specimen's packing puts on their difference{}){}: {list}",
            std::iter::once(best.effect.as_str())
                .chain(equals.iter().map(|c| c.effect.as_str()))
                .collect::<Vec<_>>()
                .join(" and "),
            equals
                .iter()
                .map(|c| format!(
                    "; {}: chi^2 {:+.1}, dBIC {:+.1}{}",
                    c.effect,
                    c.chi2 - best.chi2,
                    c.delta_bic - best.delta_bic,
                    chi2_difference_sd(best, c)
                        .map(|sd| format!(", scatter sd {sd:.1}"))
                        .unwrap_or_default()
                ))
                .collect::<String>(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn cand(name: &str, chi2: f64, dbic: f64, cross: &[f64]) -> CandidateResult {
        serde_json::from_value(json!({
            "rank": 0, "class": "effect", "effect": name, "description": "", "literature": "",
            "enable": {"name": name}, "fitted": [], "chi2": chi2, "reduced_chi2": 1.0,
            "error_left": 0.0, "delta_chi2": chi2 - 500.0, "delta_aic": 0.0, "delta_bic": dbic,
            "share_of_misfit": 1.0, "significant": true, "refined": true, "sensitive": true,
            "evaluations": 1, "trials": [], "notes": [], "words": "", "gof_p": 0.5,
            "null_cross": cross
        }))
        .unwrap()
    }

    #[test]
    fn chi2_difference_sd_is_twice_the_rms_of_the_cross_differences() {
        // differences 3, -3, 3, -3: rms 3, sd 6
        let a = cand("a", 100.0, -50.0, &[4.0, -1.0, 5.0, 0.0]);
        let b = cand("b", 110.0, -40.0, &[1.0, 2.0, 2.0, 3.0]);
        assert!((chi2_difference_sd(&a, &b).unwrap() - 6.0).abs() < 1e-12);
        // 10 <= t_0.975,4 (2.776) x 6: tied; 20 is not
        assert!(tied(&a, &b) && tied(&b, &a));
        let far = cand("far", 120.0, -30.0, &[1.0, 2.0, 2.0, 3.0]);
        assert!(!tied(&a, &far));
        // without controls nothing ties by scatter
        assert!(!tied(
            &cand("x", 100.0, 0.0, &[]),
            &cand("y", 100.0, 0.0, &[])
        ));
    }

    #[test]
    fn a_tie_by_scatter_is_equal_and_a_clear_lead_explains() {
        // b is 10 behind in dBIC (outside the margin 2) but its chi^2 is within the scatter
        let a = cand("a", 100.0, -50.0, &[4.0, -1.0, 5.0, 0.0]);
        let b = cand("b", 101.0, -40.0, &[1.0, 2.0, 2.0, 3.0]);
        let d = decide(1e-6, 3.0, &[], &[&a, &b]);
        assert_eq!(d.kind, VerdictKind::Equal);
        assert_eq!(
            (d.best.as_deref(), d.equals.clone()),
            (Some("a"), vec!["b".to_string()])
        );
        // the same lead with controls that agree on both (no scatter of the difference)
        let a = cand("a", 100.0, -50.0, &[1.0, 2.0, 2.0, 3.0]);
        let d = decide(1e-6, 3.0, &[], &[&a, &b]);
        assert_eq!(d.kind, VerdictKind::Explains, "{}", d.words);
    }
}
