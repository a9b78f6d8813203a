//! `fraglam bench diagnosis`: the cost of one diagnosis as a researcher would run it.
//!
//! Target (issue 13): 3 paper-resolution MTCT curves to 20 mm (N50 = 10, 20, 40), the 6 registry
//! effects as candidates, 3 packing seeds per prediction, in <= 5 minutes wall on 2 cores. The
//! synthetic measurements come from specimens on other packing seeds (5001..) with a hidden
//! `edge_debond` of 2 mm and 2 % noise, the uncertainty estimated from the scatter; the model uses
//! seeds 1-3. Progress (runs done / estimated total, elapsed time) is printed throughout; the
//! report gives the wall time, runs, probes, trials over the step budget and the verdict, and
//! the work the engine did: runs that missed the cache, their total simulated steps x particles
//! (particle-steps: the engine's cost measure, about 46 M/s on both cores of an idle 2-core
//! machine) and their set-up time, so the figure can be compared on any machine.
//! `--quick`: coarse resolution to 4 mm (a CI-sized check of the same path).

use clap::Args;
use fraglam::analysis::diagnose::{diagnose, DiagnoseOptions};
use fraglam::analysis::measurement::{normalise_conditions, Columns, MeasuredKind, Measurement};
use fraglam::engine::{PackingCache, RunResult, Silent};
use fraglam::input::{parse_spec, Plan};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

#[derive(Debug, Clone, Args)]
pub struct DiagnosisArgs {
    /// Coarse resolution to 4 mm instead of paper resolution to 20 mm.
    #[arg(long)]
    pub quick: bool,
    /// Packing seeds per prediction.
    #[arg(long, default_value_t = 3)]
    pub seeds: usize,
    /// Threads (rayon).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Also fit the uncertain inputs (5 more candidates).
    #[arg(long)]
    pub with_inputs: bool,
    /// Write the diagnosis JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Pack every run afresh instead of sharing packings between runs (the set-up before
    /// set-up reuse, for a before/after comparison in one binary; same results).
    #[arg(long)]
    pub no_reuse: bool,
}

/// What the engine did for the diagnosis (runs that missed the cache).
#[derive(Default)]
struct Work {
    runs: usize,
    /// Sum of steps x particles.
    particle_steps: f64,
    setup_s: f64,
}

impl Work {
    fn add(&mut self, r: &RunResult) {
        self.runs += 1;
        self.particle_steps += r.diagnostics.steps as f64 * r.diagnostics.particles as f64;
        self.setup_s += r.diagnostics.setup_time_s;
    }
}

/// A seeded standard normal (splitmix64 + Box-Muller).
struct Normal(u64);

impl Normal {
    fn sample(&mut self) -> f64 {
        let mut u = || {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

fn synthetic(
    cond: &Value,
    seed: u64,
    disp: f64,
    packings: &PackingCache,
) -> Result<Measurement, String> {
    let mut spec = cond.clone();
    spec["seed"] = json!(seed);
    spec["snapshots"] = json!(0);
    spec["effects"] = json!([{"name": "edge_debond", "length_mm": 2.0}]);
    let plan = parse_spec(&spec).map_err(|e| e.to_string())?;
    let r = fraglam::engine::run_with(&plan, &mut Silent, packings).map_err(|e| e.to_string())?;
    let (xs, fs) = (&r.curve.displacement_mm, &r.curve.force_n);
    let peak = fs.iter().cloned().fold(0.0, f64::max);
    let mut rng = Normal(seed);
    let x: Vec<f64> = (1..=80).map(|k| k as f64 * disp / 80.0).collect();
    let y = x
        .iter()
        .map(|&x| {
            let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
            let f = fs[j - 1] + (fs[j] - fs[j - 1]) * (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
            f + 0.02 * peak * rng.sample()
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
    let c = normalise_conditions(cond).map_err(|e| e.message)?;
    Measurement::new(&format!("seed {seed}"), c, cols, None).map_err(|e| e.message)
}

/// Run the benchmark.
pub fn diagnosis_cmd(a: &DiagnosisArgs) -> Result<(), String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()
        .map_err(|e| e.to_string())?;
    let (res, disp) = if a.quick {
        ("coarse", 4.0)
    } else {
        ("paper", 20.0)
    };
    // one packing per (seed, crack layout, resolution): every candidate and probe of a
    // measurement and seed shares it (`packing/cache.rs`)
    let packings = if a.no_reuse {
        PackingCache::disabled()
    } else {
        PackingCache::default()
    };
    let t0 = Instant::now();
    let ms = pool.install(|| -> Result<Vec<Measurement>, String> {
        [10.0, 20.0, 40.0]
            .iter()
            .enumerate()
            .map(|(k, &n50)| {
                let c =
                    json!({"test": "mtct", "n50": n50, "resolution": res, "displacement_mm": disp});
                synthetic(&c, 5001 + k as u64, disp, &packings)
            })
            .collect()
    })?;
    let t_meas = t0.elapsed().as_secs_f64();
    eprintln!("measurements: 3 MTCT curves ({res}, to {disp} mm) in {t_meas:.0} s");
    let cache: Mutex<HashMap<String, RunResult>> = Mutex::new(HashMap::new());
    let work = Mutex::new(Work::default());
    let sim = |p: &Plan| -> Result<RunResult, String> {
        let key = p.canonical_json();
        if let Some(r) = cache.lock().unwrap().get(&key) {
            return Ok(r.clone());
        }
        let r = fraglam::engine::run_with(p, &mut Silent, &packings).map_err(|e| e.to_string())?;
        work.lock().unwrap().add(&r);
        cache.lock().unwrap().insert(key, r.clone());
        Ok(r)
    };
    let opts = DiagnoseOptions {
        seeds: Some(a.seeds),
        inputs: if a.with_inputs { None } else { Some(vec![]) },
        ..Default::default()
    };
    let t1 = Instant::now();
    let last = Mutex::new(Instant::now());
    let progress = |d: usize, t: usize| {
        let mut l = last.lock().unwrap();
        if l.elapsed().as_secs_f64() >= 5.0 {
            *l = Instant::now();
            eprintln!("  {d} / ~{t} runs, {:.0} s", t1.elapsed().as_secs_f64());
        }
    };
    let d = pool.install(|| diagnose(&[], &ms, &opts, &sim, &progress))?;
    let wall = t1.elapsed().as_secs_f64();
    let over: usize = d.candidates.iter().map(|c| c.over_budget).sum();
    println!(
        "diagnosis: {res} MTCT x3 to {disp} mm, {} candidates, {} seeds, {} threads: {wall:.0} s wall ({} runs, {} probes, {over} trials over the step budget of {} steps); machine: {}, {}",
        d.candidates.len() + d.inputs.len(),
        a.seeds,
        a.threads,
        d.simulations,
        d.probes,
        d.step_budget,
        super::machine(),
        super::kernels()
    );
    let w = work.into_inner().unwrap();
    println!(
        "engine work: {} runs missed the cache, {:.3} G particle-steps (steps x particles summed over them), {:.0} s of set-up ({} PVB packings built, {} reused, measurements included); at 46 M particle-steps/s (2 idle cores) {:.0} s of stepping",
        w.runs,
        w.particle_steps / 1e9,
        w.setup_s,
        packings.built(),
        packings.reused(),
        w.particle_steps / 46e6
    );
    println!("verdict ({:?}): {}", d.verdict_kind, d.verdict);
    if let Some(p) = &a.json {
        let v = json!({"wall_s": wall, "measurements_s": t_meas, "engine_runs": w.runs,
            "particle_steps": w.particle_steps, "setup_s": w.setup_s, "packings_built": packings.built(),
            "packings_reused": packings.reused(), "resolution": res, "displacement_mm": disp,
            "seeds": a.seeds, "threads": a.threads, "machine": super::machine(), "diagnosis": d});
        std::fs::write(
            p,
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?,
        )
        .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
