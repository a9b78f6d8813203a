//! Synthetic measurements on packing seeds the model does not use, shared by
//! `tests/validation.rs` and `tests/interval_coverage.rs`: the specimen (the hidden change merged
//! into the spec, its own packing seed) through an in-memory run cache, sampled at POINTS points
//! with seeded Gaussian noise of NOISE x the peak force, and no uncertainty column (the analysis
//! estimates it from the scatter). Written apart from `src/analysis/null.rs` on purpose: the tests
//! make their measurements independently of the code under test.

use fraglam::analysis::diagnose::DiagnoseOptions;
use fraglam::analysis::measurement::{normalise_conditions, Columns, MeasuredKind, Measurement};
use fraglam::engine::{RunResult, Silent};
use fraglam::input::{parse_spec, Plan};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// splitmix64 + Box-Muller: seeded standard normal numbers.
pub struct Normal(pub u64);

impl Normal {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

pub const N50S: [f64; 2] = [10.0, 40.0];
pub const DISPLACEMENT_MM: f64 = 4.0;
/// Noise of the synthetic measurements, as a fraction of the curve's peak force.
pub const NOISE: f64 = 0.02;
/// Points per synthetic curve.
pub const POINTS: usize = 60;

type Cache = Mutex<HashMap<String, RunResult>>;
static CACHE: OnceLock<Cache> = OnceLock::new();

/// The engine through an in-memory cache keyed by the canonical plan (as the service's cache).
pub fn simulate(plan: &Plan) -> Result<RunResult, String> {
    let key = plan.canonical_json();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(r) = cache.lock().unwrap().get(&key) {
        return Ok(r.clone());
    }
    let r = fraglam::engine::run(plan, &mut Silent).map_err(|e| e.to_string())?;
    cache.lock().unwrap().insert(key, r.clone());
    Ok(r)
}

pub fn conditions(n50: f64) -> Value {
    json!({"test": "mtct", "resolution": "coarse", "displacement_mm": DISPLACEMENT_MM, "n50": n50})
}

/// Grip travel of the PVB-only uniaxial tension curve (25 mm gauge: 40 % nominal strain).
pub const UT_DISPLACEMENT_MM: f64 = 10.0;

pub fn ut_conditions() -> Value {
    json!({"test": "ut", "resolution": "coarse", "displacement_mm": UT_DISPLACEMENT_MM})
}

/// One synthetic measurement: the specimen (`truth` merged into the spec, packing `seed`) with
/// noise; the conditions are the nominal ones; the uncertainty is estimated from the scatter.
pub fn measurement(cond: &Value, truth: &Value, seed: u64) -> Measurement {
    let disp = cond["displacement_mm"].as_f64().unwrap();
    let mut spec = cond.clone();
    for (k, v) in truth.as_object().unwrap() {
        spec[k] = v.clone();
    }
    if let Some(f) = truth["unequal_fragments"].as_f64() {
        // the specimen's own crack pattern: N50 follows from it
        let n50 = spec["n50"].as_f64().unwrap();
        spec["crack_positions_mm"] = json!(unequal_cracks(n50, f));
        let o = spec.as_object_mut().unwrap();
        o.remove("n50");
        o.remove("unequal_fragments");
    }
    spec["seed"] = json!(seed);
    spec["snapshots"] = json!(0);
    let r = simulate(&parse_spec(&spec).unwrap()).unwrap();
    let (xs, fs) = (&r.curve.displacement_mm, &r.curve.force_n);
    let peak = fs.iter().cloned().fold(0.0, f64::max);
    let mut rng = Normal(seed.wrapping_mul(7919));
    let x: Vec<f64> = (1..=POINTS)
        .map(|k| k as f64 * disp / POINTS as f64)
        .collect();
    let y: Vec<f64> = x
        .iter()
        .map(|&x| {
            let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
            let f = fs[j - 1] + (fs[j] - fs[j - 1]) * (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
            f + NOISE * peak * rng.sample()
        })
        .collect();
    let cols = Columns {
        kind: MeasuredKind::Curve,
        x_name: "displacement_mm".into(),
        y_name: "force_n".into(),
        x,
        y,
        sd: None,
    };
    let name = match cond["n50"].as_f64() {
        Some(n) => format!("N50 {n}"),
        None => cond["test"].as_str().unwrap().to_uppercase(),
    };
    let c = normalise_conditions(cond).unwrap();
    Measurement::new(&name, c, cols, None).unwrap()
}

/// MTCT specimen length, mm (the spec default).
pub const MTCT_LENGTH_MM: f64 = 125.0;

/// Top-sheet cracks of an unequal fragment pattern with the same fragment count and mean
/// spacing as the equal layout of `n50` (fragment length l = 50 / sqrt(N50), cracks at
/// L/2 + k l inside the specimen): neighbouring fragments alternately (1 - f) l and (1 + f) l
/// long, centred as the equal ones (with an even number of spacings the mean spacing, hence the
/// N50 the engine derives, is the stated one).
pub fn unequal_cracks(n50: f64, f: f64) -> Vec<f64> {
    let l = 50.0 / n50.sqrt();
    let kmax = (MTCT_LENGTH_MM / l).ceil() as i64;
    let n = (-kmax..=kmax)
        .map(|k| 0.5 * MTCT_LENGTH_MM + k as f64 * l)
        .filter(|&x| x > 2.0 && x < MTCT_LENGTH_MM - 2.0)
        .count();
    let gaps: Vec<f64> = (0..n - 1)
        .map(|k| {
            if k % 2 == 0 {
                (1.0 - f) * l
            } else {
                (1.0 + f) * l
            }
        })
        .collect();
    let span: f64 = gaps.iter().sum();
    let mut x = vec![0.5 * (MTCT_LENGTH_MM - span)];
    for g in gaps {
        x.push(x.last().unwrap() + g);
    }
    x
}

/// Coarse search settings of the validation loop, shared by both tests (defaults otherwise: 3 model seeds, all effects and inputs).
pub fn options() -> DiagnoseOptions {
    DiagnoseOptions {
        grid_points: Some(4),
        refine_iterations: Some(3),
        refine_top: Some(2),
        ..Default::default()
    }
}
