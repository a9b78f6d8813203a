//! Admission control: the cost of every simulation, sweep, comparison and diagnosis is
//! estimated at submission, and what exceeds the server's limits is refused with 422 and the
//! estimate, before anything is queued (a job accepted and then failed, or one that holds a
//! worker for hours, is what this prevents).
//!
//! **One simulation** costs `particles x steps x COST_PER_PARTICLE_STEP_S + particles x
//! SETUP_PER_PARTICLE_S` core-seconds. `particles` is the plan's own upper estimate
//! (`Plan::estimated_particles`); `steps = displacement / (speed x dt)` with
//! `dt = dt_safety x dt_crit` and the stable step estimated without building the specimen:
//!
//! `dt_crit = dt_ref(test, resolution) x sqrt(mass_scale / 160) x sqrt(8 MPa / pvb.emod_mpa)`,
//! and for bonded glass at most `dt_g,ref x (r_g / 0.375 mm) x sqrt(mass_scale / 160 x
//! (rho_g / 2500) / (E_g / 70 GPa))`: the step of a disk is `r sqrt(rho / E)` up to a
//! coordination factor (`sqrt(m / k)`, `m ~ rho r^2`, `k ~ E`), and the reference values are the
//! critical steps the engine reported (`diagnostics.dt_critical_s`) for the default plans (table
//! [`DT_REF_S`], measured with `fraglam run`). Accuracy, same measurements: exact at the defaults
//! (that is where the table comes from); for `mass_scale` 40 the estimate gives 1.3x the steps
//! the engine takes, for `pvb.emod_mpa` 40 1.6x (the interface and contact stiffnesses, which
//! do not scale, limit the step too): the estimate errs on the side of more steps. The particle
//! estimate is an upper bound of the same kind (see `Plan::estimated_particles`).
//!
//! **A study** (sweep, comparison, diagnosis) costs the sum of its simulations; it is refused
//! when it plans more than `max_sims_per_study` simulations or more than `max_study_core_s`.
//! Results already in the cache are counted too: the estimate is of the worst case.

use super::error::ApiError;
use crate::engine::scenario::crack_layout::fragment_lengths_mm;
use crate::engine::MAX_STEPS;
use crate::input::{Adhesion, GlassModel, InterfaceShape, Plan, Resolution, TestKind};
use axum::http::StatusCode;
use serde::Serialize;

/// Core-seconds per particle-step: the slowest single-thread rate measured on the paper runs
/// (TCT paper, 15.5 M particle-steps/s on 2026-12-13; docs/benchmark.md, History), rounded
/// down to 15 M.
pub const COST_PER_PARTICLE_STEP_S: f64 = 1.0 / 15.0e6;

/// Core-seconds of set-up (packing, bonding) per particle: 95 s for the largest allowed
/// specimen of about 399 000 particles.
pub const SETUP_PER_PARTICLE_S: f64 = 2.4e-4;

/// Critical time step, s, the engine reports for the default plan of each test and resolution
/// (rigid glass, mass_scale 160, PVB E = 8 MPa; `fraglam run`, engine 0.1.0+physics.2 (the rule of physics.3 does not change step counts)).
/// UT paper was not measured: the coarse value scaled by the radius ratio 0.10 / 0.15.
const DT_REF_S: [(TestKind, Resolution, f64); 6] = [
    (TestKind::Ut, Resolution::Coarse, 1.447e-5),
    (TestKind::Ut, Resolution::Paper, 1.447e-5 * 0.10 / 0.15),
    (TestKind::Tct, Resolution::Coarse, 1.180e-5),
    (TestKind::Tct, Resolution::Paper, 8.816e-6),
    (TestKind::Mtct, Resolution::Coarse, 9.163e-6),
    (TestKind::Mtct, Resolution::Paper, 8.658e-6),
];

/// Critical step of bonded glass disks of radius 0.375 mm (coarse MTCT, defaults), s.
const DT_GLASS_REF_S: f64 = 6.626e-7;

/// The server's limits (`fraglam serve --max-job-core-s`, `--max-sims-per-study`,
/// `--max-study-core-s`).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Largest estimated cost of one simulation, core-seconds.
    pub max_job_core_s: f64,
    /// Most simulations one sweep, comparison or diagnosis may plan.
    pub max_sims_per_study: usize,
    /// Largest estimated cost of one sweep, comparison or diagnosis, core-seconds.
    pub max_study_core_s: f64,
}

impl Default for Limits {
    /// A workstation: one simulation at most 30 core-minutes (a paper-resolution MTCT to 50 mm
    /// is about 10 core-s), a study at most 2 000 simulations and 8 core-hours.
    fn default() -> Self {
        Limits {
            max_job_core_s: 1800.0,
            max_sims_per_study: 2000,
            max_study_core_s: 8.0 * 3600.0,
        }
    }
}

impl Limits {
    /// Reject nonsensical limits at start-up.
    pub fn check(&self) -> Result<(), String> {
        if !(self.max_job_core_s.is_finite() && self.max_job_core_s > 0.0) {
            return Err(format!(
                "--max-job-core-s must be positive, got {}",
                self.max_job_core_s
            ));
        }
        if !(self.max_study_core_s.is_finite() && self.max_study_core_s > 0.0) {
            return Err(format!(
                "--max-study-core-s must be positive, got {}",
                self.max_study_core_s
            ));
        }
        if self.max_sims_per_study == 0 {
            return Err("--max-sims-per-study must be at least 1".into());
        }
        Ok(())
    }
}

/// The estimate of one simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub particles: f64,
    pub steps: f64,
    pub dt_s: f64,
    pub core_s: f64,
}

/// Estimated stable time step of a plan, s (module header).
pub fn estimate_dt_critical_s(plan: &Plan) -> f64 {
    let reference = DT_REF_S
        .iter()
        .find(|(t, r, _)| *t == plan.test && *r == plan.resolution)
        .map_or(DT_REF_S[5].2, |e| e.2);
    let ms = (plan.mass_scale / 160.0).max(0.0);
    let pvb = reference
        * ms.sqrt()
        * (8.0 / plan.pvb.emod_mpa.max(1e-9)).sqrt().min(1.0)
        * smooth_wall_dt_factor(plan)
        * fragment_dt_factor(plan);
    match (plan.test, plan.glass_model) {
        (TestKind::Ut, _) | (_, GlassModel::Rigid) => pvb,
        (_, GlassModel::Bonded) => {
            let g = &plan.glass;
            let glass = DT_GLASS_REF_S
                * (plan.sizes.glass_r_mm / 0.375)
                * (ms * (g.density_kg_m3 / 2500.0) / (g.young_mpa / 70_000.0)).sqrt();
            pvb.min(glass)
        }
    }
}

/// The smooth glass wall (`interface.shape` smooth) bonds the first PVB layer on tributary
/// areas and pins it for shared nodes, both stiffer against a PVB disk's mass than the bumpy
/// row's bonds: measured stable steps against the bumpy interface's, `fraglam run` at 0.05 mm,
/// 2026-12-15 (engine physics.5, the homogenised wall): calibrated MTCT 0.64 / 0.79 (coarse
/// N50 10 / 150) and 0.62 / 0.64 / 0.63 (paper N50 10 / 45 / 150), TCT 0.69 (paper); shared
/// nodes 0.23 (coarse) and 0.27 (paper). The factors take the low ends, so the estimate errs
/// towards more steps.
fn smooth_wall_dt_factor(plan: &Plan) -> f64 {
    match (plan.test, plan.interface.shape, plan.adhesion) {
        (TestKind::Ut, ..) | (_, InterfaceShape::Bumpy, _) => 1.0,
        (_, InterfaceShape::Smooth, Adhesion::Calibrated) => 0.60,
        (_, InterfaceShape::Smooth, Adhesion::SharedNodes) => 0.21,
    }
}

/// Fragment length of the table's MTCT reference plans (N50 45: 50 / sqrt(45) mm).
const REF_FRAGMENT_MM: f64 = 7.453_559_924_999_299;

/// Exponent of the short-fragment factor (`fragment_dt_factor`).
const FRAGMENT_DT_EXPONENT: f64 = 0.18;

/// Short free glass fragments lower the stable step (a rigid fragment's mass falls with its
/// length, the stiffness of the bonds and contacts at its two cracks does not): the factor
/// (l_min / 7.45 mm)^0.18, at most 1, with l_min the shortest free (interior) fragment of either
/// sheet, equally spaced or explicit (`crack_positions_mm`). Measured stable steps against the
/// N50 45 plan's, `fraglam run` at 0.05 mm, 2026-12-15 (engine physics.4): paper N50 150
/// (4.08 mm) 0.898, N50 2500 (1 mm) 0.756, explicit 1 mm fragments 0.752, explicit 1 and 13.9 mm
/// alternating 0.800; coarse explicit 1.5 mm 0.777 (bumpy), 0.787 (smooth). The exponent is the
/// smallest round value below all of them (0.897 at 4.08 mm, 0.696 at 1 mm, 0.749 at 1.5 mm), so
/// the estimate errs towards more steps.
fn fragment_dt_factor(plan: &Plan) -> f64 {
    if plan.test == TestKind::Ut {
        return 1.0;
    }
    plan.crack_positions_by_sheet()
        .iter()
        .flat_map(|cracks| {
            let f = fragment_lengths_mm(cracks, plan.length_mm);
            let n = f.len();
            f.into_iter().take(n.saturating_sub(1)).skip(1)
        })
        .map(|l| (l / REF_FRAGMENT_MM).powf(FRAGMENT_DT_EXPONENT).min(1.0))
        .fold(1.0, f64::min)
}

/// Estimate the cost of one simulation.
pub fn estimate(plan: &Plan) -> Estimate {
    let dt_s = match plan.dt_s {
        Some(d) => d,
        None => plan.dt_safety * estimate_dt_critical_s(plan),
    };
    let steps = (plan.displacement_mm / plan.speed_mm_s / dt_s).ceil();
    let particles = plan.estimated_particles();
    let core_s = particles * steps * COST_PER_PARTICLE_STEP_S + particles * SETUP_PER_PARTICLE_S;
    Estimate {
        particles,
        steps,
        dt_s,
        core_s,
    }
}

fn too_much(field: &str, message: String) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "over_limit", message).with_field(field)
}

/// Admit one simulation, or 422 (`over_limit`) with the estimate; `field` is the request field
/// the error points at ("" for a whole spec).
pub fn check_plan(plan: &Plan, limits: &Limits) -> Result<Estimate, ApiError> {
    let e = estimate(plan);
    if e.steps > MAX_STEPS as f64 {
        return Err(too_much(
            "displacement_mm",
            format!(
                "this run needs about {:.2e} steps (displacement {} mm / speed {} mm/s / step {:.3e} s), more than the limit of {:.0e}; raise speed_mm_s or lower displacement_mm",
                e.steps, plan.displacement_mm, plan.speed_mm_s, e.dt_s, MAX_STEPS as f64
            ),
        ));
    }
    if e.core_s > limits.max_job_core_s {
        return Err(too_much(
            "",
            format!(
                "this run is estimated at {:.0} core-s (about {:.0} particles x {:.2e} steps), more than this server's limit of {:.0} core-s (--max-job-core-s); use the coarse resolution, a higher speed_mm_s, a shorter displacement_mm or a smaller specimen",
                e.core_s, e.particles, e.steps, limits.max_job_core_s
            ),
        ));
    }
    Ok(e)
}

/// The estimate of a study: simulations and their summed cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StudyEstimate {
    pub simulations: usize,
    pub core_s: f64,
}

/// Admit a study (sweep, comparison, diagnosis) that runs each of `plans` `repeats` times (a
/// diagnosis runs its measurements' plans once per candidate parameter set): every plan must
/// pass [`check_plan`], and the whole must stay within the study limits. `what` names it in
/// the message ("this sweep", "this diagnosis").
pub fn check_study<'a>(
    what: &str,
    plans: impl IntoIterator<Item = &'a Plan>,
    repeats: usize,
    limits: &Limits,
) -> Result<StudyEstimate, ApiError> {
    let (mut n, mut core_s) = (0usize, 0.0);
    for p in plans {
        core_s += check_plan(p, limits)?.core_s;
        n += 1;
    }
    let simulations = n.saturating_mul(repeats.max(1));
    let core_s = core_s * repeats.max(1) as f64;
    if simulations > limits.max_sims_per_study {
        return Err(too_much(
            "",
            format!(
                "{what} plans {simulations} simulations, more than this server's limit of {} (--max-sims-per-study)",
                limits.max_sims_per_study
            ),
        ));
    }
    if core_s > limits.max_study_core_s {
        return Err(too_much(
            "",
            format!(
                "{what} is estimated at {core_s:.0} core-s ({simulations} simulations), more than this server's limit of {:.0} core-s (--max-study-core-s)",
                limits.max_study_core_s
            ),
        ));
    }
    Ok(StudyEstimate {
        simulations,
        core_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::parse_spec;
    use serde_json::json;

    fn plan(v: serde_json::Value) -> Plan {
        parse_spec(&v).unwrap()
    }

    #[test]
    fn default_plans_reproduce_the_measured_steps() {
        // dt_critical_s and steps that `fraglam run` reported for these plans (to 0.05 mm)
        for (spec, dt_crit, steps) in [
            (
                json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.05}),
                9.163e-6,
                35.0,
            ),
            (
                json!({"test": "mtct", "displacement_mm": 0.05}),
                8.658e-6,
                37.0,
            ),
            (
                json!({"test": "tct", "resolution": "coarse", "displacement_mm": 0.05}),
                1.180e-5,
                27.0,
            ),
            (
                json!({"test": "ut", "resolution": "coarse", "displacement_mm": 0.05}),
                1.447e-5,
                22.0,
            ),
            (
                json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.05, "glass_model": "bonded"}),
                6.626e-7,
                472.0,
            ),
        ] {
            let p = plan(spec.clone());
            let e = estimate(&p);
            assert!(
                (estimate_dt_critical_s(&p) / dt_crit - 1.0).abs() < 0.01,
                "{spec}"
            );
            assert!(
                (e.steps / steps - 1.0).abs() <= 0.05,
                "{spec}: {} vs {steps}",
                e.steps
            );
        }
        // off the defaults the estimate errs towards more steps (measured 53 and 49)
        let ms = estimate(&plan(
            json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.05, "mass_scale": 40}),
        ));
        assert!(ms.steps >= 53.0 && ms.steps < 2.0 * 53.0, "{ms:?}");
        let stiff = estimate(&plan(
            json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 0.05, "pvb": {"emod_mpa": 40}}),
        ));
        assert!(stiff.steps >= 49.0 && stiff.steps < 2.0 * 49.0, "{stiff:?}");
        // the smooth wall's stiffer interface (measured 47 and 156 steps, engine physics.5)
        for (adhesion, measured) in [("calibrated", 47.0), ("shared_nodes", 156.0)] {
            let e = estimate(&plan(json!({"test": "mtct", "resolution": "coarse",
                "displacement_mm": 0.05, "adhesion": adhesion, "interface": {"shape": "smooth"}})));
            assert!(
                e.steps >= measured && e.steps < 1.5 * measured,
                "{adhesion}: {e:?}"
            );
        }
    }

    #[test]
    fn short_fragments_shorten_the_estimated_step_as_measured() {
        // dt_critical_s that `fraglam run` reported (to 0.05 mm): the estimate at or below it
        // (more steps), within 15 % (bumpy) or 25 % (smooth, whose own factor is a low end)
        let ones: Vec<f64> = (0..124).map(|k| 1.0 + k as f64).collect();
        let mut alternating = vec![2.87152060000561];
        while let Some(&x) = alternating.last() {
            let step = if alternating.len() % 2 == 1 {
                1.0
            } else {
                13.907119849998598
            };
            if x + step > 124.0 {
                break;
            }
            alternating.push(x + step);
        }
        let coarse: Vec<f64> = (0..82).map(|k| 1.5 + 1.5 * k as f64).collect();
        for (spec, measured, slack) in [
            (json!({"test": "mtct", "n50": 150}), 7.778e-6, 0.85),
            (json!({"test": "mtct", "n50": 2500}), 6.549e-6, 0.85),
            (
                json!({"test": "mtct", "crack_positions_mm": ones}),
                6.514e-6,
                0.85,
            ),
            (
                json!({"test": "mtct", "crack_positions_mm": alternating}),
                6.929e-6,
                0.85,
            ),
            (
                json!({"test": "mtct", "resolution": "coarse", "crack_positions_mm": coarse}),
                7.118e-6,
                0.85,
            ),
            (
                json!({"test": "mtct", "resolution": "coarse", "crack_positions_mm": coarse,
                    "interface": {"shape": "smooth"}}),
                5.424e-6,
                0.75,
            ),
        ] {
            let dt = estimate_dt_critical_s(&plan(spec.clone()));
            assert!(
                dt <= measured && dt >= slack * measured,
                "{spec}: {dt:.4e} vs measured {measured:.4e}"
            );
        }
        // long fragments do not lengthen it beyond the table's
        let n10 = estimate_dt_critical_s(&plan(json!({"test": "mtct", "n50": 10})));
        assert_eq!(n10, 8.658e-6);
    }

    #[test]
    fn limits_reject_the_long_runs_and_admit_the_usual_ones() {
        let l = Limits::default();
        assert!(check_plan(&plan(json!({"test": "mtct"})), &l).is_ok());
        assert!(check_plan(
            &plan(json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 50})),
            &l
        )
        .is_ok());
        // coarse MTCT at 1 mm/s to 340 mm: about 1.2 h measured
        let slow = plan(
            json!({"test": "mtct", "resolution": "coarse", "speed_mm_s": 1, "displacement_mm": 340}),
        );
        let e = check_plan(&slow, &l).unwrap_err();
        assert_eq!((e.status.as_u16(), e.code), (422, "over_limit"));
        // more than 5e7 steps: refused at submission, naming the displacement
        let far = plan(
            json!({"test": "mtct", "resolution": "coarse", "speed_mm_s": 0.01, "displacement_mm": 340}),
        );
        let e = check_plan(&far, &l).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("displacement_mm"), "{}", e.message);
        // a study of too many simulations
        let p = plan(json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3}));
        let many = vec![p.clone(); 2001];
        assert!(check_study("this sweep", &many, 1, &l).is_err());
        assert!(check_study("this sweep", &many[..20], 1, &l).is_ok());
        assert!(check_study("this diagnosis", &many[..20], 200, &l).is_err());
    }
}
