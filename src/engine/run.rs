//! One simulation from a plan, in three named steps: `set_up` (build the specimen, apply the
//! effects, choose the time step, start the grips in steady motion), `load` (step at the grip
//! speed until the displacement limit or failure, recording through `observe/`), and
//! `summarise` (metrics, bond accounting, diagnostics). Cancellation is polled during the set-up
//! (packing sweeps and between phases) and about every `observe::CANCEL_POLL` of loading.

use super::effects::{self, Effect, Setup};
use super::observe::accounting::{
    adhesion_particles, broken_counts, debonded_length, initial_counts,
};
use super::observe::curve::{downsample, until_failure, CurveRecorder};
use super::observe::failure::FailureWatch;
use super::observe::snapshots::Snapshots;
use super::observe::CancelPoll;
use super::result::{CurveEnd, Diagnostics, RunResult, Snapshot};
use super::scenario::{self, Measure};
use super::world::World;
use super::{EngineError, Recorder, ENGINE_VERSION};
use crate::engine::config::Plan;
use crate::engine::metrics;
use crate::engine::packing::cache::PackingCache;
use std::time::Instant;

/// Largest number of steps a run may take.
pub const MAX_STEPS: u64 = 50_000_000;

/// Raw points recorded per requested curve point (metrics use the raw record).
const OVERSAMPLE: usize = 4;

/// Run one simulation.
pub fn run(plan: &Plan, rec: &mut dyn Recorder) -> Result<RunResult, EngineError> {
    run_with(plan, rec, &PackingCache::disabled())
}

/// `run`, with the PVB packing taken from (or stored in) the caller's `packings`: the same
/// result bit for bit (`packing/cache.rs`), without re-packing for runs that share a packing
/// (the candidates and seeds of an ensemble, a sweep's adhesion variants).
pub fn run_with(
    plan: &Plan,
    rec: &mut dyn Recorder,
    packings: &PackingCache,
) -> Result<RunResult, EngineError> {
    let t_setup = Instant::now();
    let mut s = set_up(plan, rec, packings)?;
    let setup_time_s = t_setup.elapsed().as_secs_f64();
    let t_loop = Instant::now();
    let loaded = load(plan, &mut s, rec)?;
    let wall_time_s = t_loop.elapsed().as_secs_f64();
    Ok(summarise(plan, s, loaded, rec, [wall_time_s, setup_time_s]))
}

/// A specimen ready for loading.
struct SetUp {
    w: World,
    measure: Measure,
    effects: Vec<Box<dyn Effect>>,
    dt: f64,
    dt_crit: f64,
    /// Steps to reach the displacement limit.
    steps: u64,
    glass_with_adhesion: Vec<usize>,
    initial: [u64; 3],
    pvb_coordination: f64,
    pvb_porosity: f64,
}

fn cancelled(rec: &dyn Recorder) -> Result<(), EngineError> {
    if rec.cancelled() {
        Err(EngineError::Cancelled)
    } else {
        Ok(())
    }
}

/// Build the specimen, set the effects up, fix the time step and start the loading.
fn set_up(plan: &Plan, rec: &dyn Recorder, packings: &PackingCache) -> Result<SetUp, EngineError> {
    let sp = scenario::build_cached(plan, packings, &|| rec.cancelled())?;
    cancelled(rec)?;
    let (mut w, measure) = (sp.world, sp.measure);
    let mut fx = effects::build_effects(&plan.effects);
    let mut ctx = Setup::new(&mut w, plan, plan.speed_mm_s / plan.gauge_length_mm());
    for e in fx.iter_mut() {
        e.setup(&mut ctx);
    }
    w.settle_setup();
    cancelled(rec)?;
    let dt_crit = w.critical_dt();
    if !dt_crit.is_finite() || dt_crit <= 0.0 {
        return Err(EngineError::Invalid(
            "no free particle: nothing to simulate".into(),
        ));
    }
    let dt = match plan.dt_s {
        Some(d) if d > dt_crit => {
            return Err(EngineError::UnstableTimestep {
                dt_s: d,
                critical_s: dt_crit,
            })
        }
        Some(d) => d,
        None => plan.dt_safety * dt_crit,
    };
    w.prepare(dt);
    let steps = (plan.displacement_mm / plan.speed_mm_s / dt).ceil() as u64;
    if steps > MAX_STEPS {
        return Err(EngineError::TooManySteps {
            steps,
            limit: MAX_STEPS,
        });
    }
    w.grips.speed = plan.speed_mm_s;
    // start in steady (affine) motion: no speed ramp, no start-up shock
    w.affine_start(plan.speed_mm_s);
    cancelled(rec)?;
    Ok(SetUp {
        glass_with_adhesion: adhesion_particles(&w),
        initial: initial_counts(&w),
        w,
        measure,
        effects: fx,
        dt,
        dt_crit,
        steps,
        pvb_coordination: sp.pvb_coordination,
        pvb_porosity: sp.pvb_porosity,
    })
}

/// What the loading produced.
struct Loaded {
    curve: CurveRecorder,
    snapshots: Vec<Snapshot>,
    stop_reason: &'static str,
}

/// Step at the grip speed until the displacement limit or failure.
fn load(plan: &Plan, s: &mut SetUp, rec: &mut dyn Recorder) -> Result<Loaded, EngineError> {
    let raw_points = plan.curve_points * OVERSAMPLE;
    let mut curve = CurveRecorder::new((s.steps / raw_points as u64).max(1), raw_points + 1);
    let mut snapshots = Snapshots::new(plan.snapshots, plan.displacement_mm);
    let mut watch = FailureWatch::new((raw_points / 100).max(3), plan.displacement_mm);
    let mut stop_reason = "displacement_limit";
    let progress_every = (s.steps / 200).max(1);
    let mut poll = CancelPoll::new();
    let w = &mut s.w;
    while w.grips.displacement < plan.displacement_mm {
        snapshots.before_step(w);
        w.step(&mut s.effects);
        if let Some(f) = curve.after_step(w) {
            if !f.is_finite() {
                return Err(EngineError::Diverged {
                    step: w.steps,
                    what: "grip force is not finite".into(),
                });
            }
            curve.record(w, &s.measure, f);
            if watch.failed(f, w.grips.displacement) {
                stop_reason = "failure";
                break;
            }
        }
        if w.steps.is_multiple_of(progress_every) {
            rec.progress(
                (w.grips.displacement / plan.displacement_mm).min(1.0),
                w.grips.displacement,
                w.grips.pulled_force,
            );
        }
        if poll.due() && rec.cancelled() {
            return Err(EngineError::Cancelled);
        }
    }
    Ok(Loaded {
        curve,
        snapshots: snapshots.finish(w),
        stop_reason,
    })
}

/// Metrics, bond accounting and diagnostics. `times_s`: loading and set-up wall time.
fn summarise(
    plan: &Plan,
    s: SetUp,
    loaded: Loaded,
    rec: &mut dyn Recorder,
    times_s: [f64; 2],
) -> RunResult {
    let w = &s.w;
    let raw = &loaded.curve.raw;
    let broken = broken_counts(w, s.initial);
    let debonded = debonded_length(w, &s.glass_with_adhesion);
    let delaminated = broken.glass_pvb_initial > 0
        && (broken.glass_pvb_tension + broken.glass_pvb_shear) * 50 > broken.glass_pvb_initial;
    // the default initial modulus of a laminate ends at its first broken bond (`metrics`)
    let events = match s.measure {
        Measure::Ut { .. } => None,
        Measure::Laminate { .. } => Some(&loaded.curve.broken_bonds[..]),
    };
    let metrics =
        metrics::compute_with_events(raw, plan.modulus_window_strain, events, delaminated);
    // quasi-static check over the loading history up to failure (the snap-back after a tear is
    // dynamic by nature and says nothing about the loading rate)
    let n_ratios = loaded.curve.ratios.len();
    let failure = metrics::failure_index(&raw.force_n);
    let upto = failure.unwrap_or(n_ratios);
    let ratio = loaded.curve.energy_ratio(upto, &raw.strain);
    rec.progress(1.0, w.grips.displacement, w.grips.pulled_force);
    let fmax = raw.force_n.iter().cloned().fold(0.0, f64::max).max(1e-12);
    // the reported curve stops at failure: what follows is the recoil (docs/physics.md, After
    // failure); the metrics above use the whole record, so they are unchanged
    let kept = until_failure(raw, failure);
    let n_kept = kept.force_n.len();
    let curve_end = CurveEnd {
        reason: if failure.is_some() {
            "failure"
        } else {
            "displacement_limit"
        }
        .to_string(),
        displacement_mm: kept.displacement_mm.last().copied().unwrap_or(0.0),
        strain: kept.strain.last().copied().unwrap_or(0.0),
        dropped_points: raw.force_n.len() - n_kept,
        dropped_min_force_n: raw.force_n[n_kept..].iter().copied().reduce(f64::min),
    };
    RunResult {
        engine_version: ENGINE_VERSION.to_string(),
        test: plan.test.as_str().to_string(),
        curve: downsample(&kept, OVERSAMPLE),
        metrics,
        broken_bonds: broken,
        // UT has no interface: no delamination
        debonded_length_mm: match s.measure {
            Measure::Ut { .. } => 0.0,
            Measure::Laminate { .. } => debonded,
        },
        diagnostics: Diagnostics {
            steps: w.steps,
            dt_s: s.dt,
            dt_critical_s: s.dt_crit,
            mass_scale: plan.mass_scale,
            particles: w.particles.len(),
            rigid_bodies: w.bodies.len(),
            kinetic_to_strain_energy_max: ratio.max,
            kinetic_to_strain_energy_mean: ratio.mean,
            grip_force_imbalance: loaded.curve.imbalance(fmax),
            wall_time_s: times_s[0],
            setup_time_s: times_s[1],
            pvb_coordination: s.pvb_coordination,
            pvb_porosity: s.pvb_porosity,
            stop_reason: loaded.stop_reason.to_string(),
            kinetic_to_strain_energy_p95: ratio.p95,
            kinetic_to_strain_energy_median: ratio.p50,
            kinetic_to_strain_energy_max_strain: ratio
                .max_strain
                .is_finite()
                .then_some(ratio.max_strain),
        },
        snapshots: loaded.snapshots,
        curve_end: Some(curve_end),
    }
}
