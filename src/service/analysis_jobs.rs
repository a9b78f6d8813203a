//! The bodies of the validation loop's job kinds, run by `worker::execute`: a comparison (a
//! model against measurements) and a diagnosis (the search for the missing effect). Each gets
//! its simulations through the result cache (`context::run_cached`), stops when its job is
//! cancelled or the server stops, and reports progress as simulations done / planned. The
//! analysis itself is `crate::analysis::{compare, diagnose}`.

use super::context::{run_cached_with, JobContext};
use super::records::{load, ModelDoc, MEASUREMENT, MODEL};
use super::store::Store;
use super::validation::study_record::load_study;
use crate::analysis::compare;
use crate::analysis::diagnose::{self, DiagnoseOptions};
use crate::analysis::ensemble::EnsembleOptions;
use crate::analysis::measurement::Measurement;
use crate::engine::{Recorder, RunResult};
use crate::input::Plan;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Payload of a `comparison` job: the model and either the measurements or the study whose
/// measurements to use.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ComparisonPayload {
    pub model_id: i64,
    #[serde(default)]
    pub measurements: Option<Vec<i64>>,
    #[serde(default)]
    pub study_id: Option<i64>,
    /// The ensemble (the study's when queued for one; default 3 seeds from seed 1).
    #[serde(default)]
    pub ensemble: Option<EnsembleOptions>,
}

/// Payload of a `diagnosis` job.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DiagnosisPayload {
    pub study_id: i64,
    pub model_id: i64,
    #[serde(default)]
    pub options: DiagnoseOptions,
}

/// Recorder of one simulation inside an analysis job: only the cancel flag matters.
struct CancelOnly<'a>(&'a JobContext);

impl Recorder for CancelOnly<'_> {
    fn progress(&mut self, _fraction: f64, _displacement_mm: f64, _force_n: f64) {}
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

/// Progress of an analysis job (simulations done / planned), throttled.
struct Progress<'a> {
    ctx: &'a JobContext,
    last: Mutex<Option<Instant>>,
}

impl Progress<'_> {
    fn new(ctx: &JobContext) -> Progress<'_> {
        Progress {
            ctx,
            last: Mutex::new(None),
        }
    }

    fn report(&self, done: usize, total: usize) {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if last.is_some_and(|t| t.elapsed() < Duration::from_millis(250)) {
            return;
        }
        *last = Some(Instant::now());
        let f = (done as f64 / total.max(1) as f64).min(0.99);
        let st = self.ctx.state();
        let _ = st
            .store()
            .set_progress(self.ctx.job_id, st.instance(), f, 0.0, 0.0);
        st.notify(self.ctx.job_id);
    }
}

/// The model and the measurements (with their ids) a comparison or diagnosis runs on.
pub fn load_inputs(
    store: &Store,
    model_id: i64,
    measurements: Option<&[i64]>,
    study_id: Option<i64>,
) -> Result<(ModelDoc, Vec<Measurement>, Vec<i64>), String> {
    let model: ModelDoc = load(store, MODEL, model_id).map_err(|e| e.message)?;
    let ids: Vec<i64> = match (measurements, study_id) {
        (Some(ids), _) => ids.to_vec(),
        (None, Some(sid)) => load_study(store, sid).map_err(|e| e.message)?.measurements,
        (None, None) => return Err("payload names neither measurements nor a study".into()),
    };
    let ms = ids
        .iter()
        .map(|&i| load::<Measurement>(store, MEASUREMENT, i).map_err(|e| e.message))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((model, ms, ids))
}

/// The simulate closure of analysis jobs: through the result cache, stopping on cancel.
fn simulator(ctx: &JobContext) -> impl Fn(&Plan) -> Result<RunResult, String> + Sync + '_ {
    move |plan: &Plan| {
        if ctx.cancelled() {
            return Err("cancelled".into());
        }
        run_cached_with(ctx.store(), plan, &mut CancelOnly(ctx), ctx.packings()).map(|r| r.0)
    }
}

fn payload<T: for<'de> Deserialize<'de>>(v: &Value) -> Result<T, String> {
    serde_path_to_error::deserialize(v)
        .map_err(|e| format!("stored payload at {}: {}", e.path(), e.inner()))
}

/// Job kind `comparison`.
pub fn run_comparison(payload_json: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    let p: ComparisonPayload = payload(payload_json)?;
    let (model, ms, ids) = load_inputs(
        ctx.store(),
        p.model_id,
        p.measurements.as_deref(),
        p.study_id,
    )?;
    let ctx = &*ctx;
    let sim = simulator(ctx);
    let prog = Progress::new(ctx);
    let ens = p.ensemble.unwrap_or_default();
    let c = compare::compare_ensemble(&model.effects, &ms, Some(&ids), &ens, &sim, &|d, t| {
        prog.report(d, t)
    })?;
    if ctx.cancelled() {
        return Err("cancelled".into());
    }
    serde_json::to_value(c).map_err(|e| e.to_string())
}

/// Job kind `diagnosis`.
pub fn run_diagnosis(payload_json: &Value, ctx: &mut JobContext) -> Result<Value, String> {
    let p: DiagnosisPayload = payload(payload_json)?;
    let (model, ms, _) = load_inputs(ctx.store(), p.model_id, None, Some(p.study_id))?;
    let ctx = &*ctx;
    let sim = simulator(ctx);
    let prog = Progress::new(ctx);
    let d = diagnose::diagnose(&model.effects, &ms, &p.options, &sim, &|d, t| {
        prog.report(d, t)
    })?;
    if ctx.cancelled() {
        return Err("cancelled".into());
    }
    serde_json::to_value(d).map_err(|e| e.to_string())
}
