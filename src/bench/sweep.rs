//! Paper-resolution runs through `engine::run` (the same call as the CLI and the service): one
//! case, the paper's 20-case MTCT sweep (N50 10, 45, 80, 115, 150 x aligned/offset x
//! calibrated/shared_nodes, to 50 mm) spread over cases with rayon, and the convergence check
//! (the same case with half the time step and with half the mass-scaling factor; the relative
//! change of initial modulus and plateau stress shows whether the quasi-static answer moved).

use clap::Args;
use fraglam::engine::{self, PackingCache, RunResult, Silent};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::time::Instant;

/// N50 values of the paper's sweep.
pub const N50S: [f64; 5] = [10.0, 45.0, 80.0, 115.0, 150.0];

/// One finished engine run with its timing.
#[derive(Debug, Clone)]
pub struct CaseRun {
    pub label: String,
    pub spec: Value,
    pub result: RunResult,
    /// Wall time of `engine::run` (set-up + loop + summary), s.
    pub wall_s: f64,
    /// On-CPU time of the same call on its thread, s (Linux; the machine may be shared).
    pub cpu_s: Option<f64>,
    /// Start of the run, s after the start of its sweep (0 for a single run), and the rayon
    /// worker that ran it (0 outside a pool): the sweep's timeline, to see load imbalance.
    pub start_s: f64,
    pub worker: usize,
}

impl CaseRun {
    pub fn particles(&self) -> usize {
        self.result.diagnostics.particles
    }

    pub fn bonds(&self) -> u64 {
        let b = &self.result.broken_bonds;
        b.pvb_pvb_initial + b.glass_pvb_initial + b.glass_glass_initial
    }

    pub fn steps(&self) -> u64 {
        self.result.diagnostics.steps
    }

    /// Particle-steps per on-CPU second of the whole run (set-up included: the engine times
    /// its loop on the wall clock only).
    pub fn cpu_particle_steps_per_s(&self) -> Option<f64> {
        self.cpu_s
            .map(|c| self.particles() as f64 * self.steps() as f64 / c.max(1e-12))
    }

    /// Particle-steps per second of the stepping loop.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.particles() as f64 * self.steps() as f64
            / self.result.diagnostics.wall_time_s.max(1e-12)
    }
}

/// Run one spec JSON silently (packing afresh).
pub fn run_spec(label: &str, spec: Value) -> Result<CaseRun, String> {
    run_spec_with(label, spec, &PackingCache::disabled())
}

/// `run_spec` with the PVB packing from (or into) `packings` (the same result bit for bit).
pub fn run_spec_with(label: &str, spec: Value, packings: &PackingCache) -> Result<CaseRun, String> {
    let plan =
        fraglam::input::parse_spec(&spec).map_err(|e| format!("{label}: spec {spec}: {e}"))?;
    let (t, cpu0) = (Instant::now(), super::strip::thread_cpu_s());
    let result =
        engine::run_with(&plan, &mut Silent, packings).map_err(|e| format!("{label}: {e}"))?;
    Ok(CaseRun {
        label: label.to_string(),
        spec,
        result,
        wall_s: t.elapsed().as_secs_f64(),
        cpu_s: super::strip::thread_cpu_s().zip(cpu0).map(|(b, a)| b - a),
        start_s: 0.0,
        worker: rayon::current_thread_index().unwrap_or(0),
    })
}

/// Specs of the sweep: the paper's 20 cases, or 4 coarse ones to 10 mm in quick mode, each with
/// the packing seeds 1..=`seeds` (seed 1 is the spec default; `seeds` <= 1: one run per case,
/// the spec without a seed field).
pub fn sweep_specs(quick: bool, seeds: u64) -> Vec<(String, Value)> {
    let one = one_seed_specs(quick);
    if seeds <= 1 {
        return one;
    }
    let mut out = Vec::new();
    for (label, spec) in one {
        for seed in 1..=seeds {
            let mut s = spec.clone();
            s["seed"] = json!(seed);
            out.push((format!("{label} seed {seed}"), s));
        }
    }
    out
}

/// The sweep's cases with the default packing seed.
fn one_seed_specs(quick: bool) -> Vec<(String, Value)> {
    let n50s: &[f64] = if quick { &[10.0, 80.0] } else { &N50S };
    let mut out = Vec::new();
    for &n50 in n50s {
        for cracks in ["aligned", "offset"] {
            for adhesion in ["calibrated", "shared_nodes"] {
                if quick && adhesion == "shared_nodes" && cracks == "offset" {
                    continue;
                }
                let spec = if quick {
                    json!({"test": "mtct", "n50": n50, "cracks": cracks, "adhesion": adhesion, "resolution": "coarse", "displacement_mm": 10.0})
                } else {
                    json!({"test": "mtct", "n50": n50, "cracks": cracks, "adhesion": adhesion, "resolution": "paper", "displacement_mm": 50.0})
                };
                out.push((format!("N50={n50} {cracks} {adhesion}"), spec));
            }
        }
    }
    if quick {
        out.truncate(4);
    }
    out
}

/// Outcome of a sweep.
#[derive(Debug)]
pub struct SweepRun {
    pub cases: Vec<CaseRun>,
    pub threads: usize,
    /// Packing seeds per case.
    pub seeds: u64,
    pub wall_s: f64,
    /// PVB packings built (the rest were reused: the adhesion variants of a crack layout and
    /// seed share one).
    pub packings_built: u64,
}

/// Where a sweep's wall time went, from the cases' timeline and on-CPU times.
#[derive(Debug, Clone, Copy)]
pub struct SweepBalance {
    /// Wall time each worker spent in runs, summed, s (min and max over the workers).
    pub busy_min_s: f64,
    pub busy_max_s: f64,
    /// From the first worker's last run ending to the sweep's end, s: one core idle.
    pub tail_s: f64,
    /// On-CPU time of all runs, s (None without schedstat), and of their set-up (wall,
    /// summed; the engine times its set-up on the wall clock).
    pub cpu_s: Option<f64>,
    pub setup_s: f64,
}

impl SweepRun {
    pub fn balance(&self) -> SweepBalance {
        let mut busy = vec![0.0f64; self.threads];
        let mut end = vec![0.0f64; self.threads];
        for c in &self.cases {
            let w = c.worker.min(self.threads - 1);
            busy[w] += c.wall_s;
            end[w] = end[w].max(c.start_s + c.wall_s);
        }
        let first_done = end.iter().cloned().fold(f64::MAX, f64::min);
        let cpu: Option<Vec<f64>> = self.cases.iter().map(|c| c.cpu_s).collect();
        SweepBalance {
            busy_min_s: busy.iter().cloned().fold(f64::MAX, f64::min),
            busy_max_s: busy.iter().cloned().fold(0.0, f64::max),
            tail_s: (self.wall_s - first_done).max(0.0),
            cpu_s: cpu.map(|v| v.iter().sum()),
            setup_s: self
                .cases
                .iter()
                .map(|c| c.result.diagnostics.setup_time_s)
                .sum(),
        }
    }
}

/// Run the sweep (`seeds` packing seeds per case) across cases on a rayon pool of `threads`
/// threads, sharing packings between cases (`reuse`; off: every case packs afresh, the figure
/// before set-up reuse).
pub fn sweep(quick: bool, threads: usize, seeds: u64, reuse: bool) -> Result<SweepRun, String> {
    let specs = sweep_specs(quick, seeds);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    // Greedy list scheduling, longest expected first: each free thread takes the next case
    // (`par_bridge` hands items out in order), and cases that usually run the full 50 mm
    // (calibrated adhesion delaminates, offset cracks before aligned) go before the aligned
    // shared-node cases that tear early, so no long case starts last and leaves a core idle.
    let mut order: Vec<usize> = (0..specs.len()).collect();
    let key = |s: &Value| (s["adhesion"] == "shared_nodes", s["cracks"] == "aligned");
    order.sort_by_key(|&k| key(&specs[k].1));
    // the calibrated cases run first, so their shared-node twins find the packing stored
    let packings = if reuse {
        PackingCache::new(specs.len())
    } else {
        PackingCache::disabled()
    };
    let t = Instant::now();
    let done: Result<Vec<(usize, CaseRun)>, String> = pool.install(|| {
        order
            .into_iter()
            .par_bridge()
            .map(|k| {
                let start_s = t.elapsed().as_secs_f64();
                run_spec_with(&specs[k].0, specs[k].1.clone(), &packings)
                    .map(|c| (k, CaseRun { start_s, ..c }))
            })
            .collect()
    });
    let mut done = done?;
    done.sort_by_key(|d| d.0);
    Ok(SweepRun {
        cases: done.into_iter().map(|d| d.1).collect(),
        threads: threads.max(1),
        seeds: seeds.max(1),
        wall_s: t.elapsed().as_secs_f64(),
        packings_built: packings.built(),
    })
}

#[derive(Debug, Clone, Args)]
pub struct ConvergenceArgs {
    /// N50 of the MTCT case.
    #[arg(long, default_value_t = 45.0)]
    pub n50: f64,
    #[arg(long, default_value = "aligned")]
    pub cracks: String,
    #[arg(long, default_value = "calibrated")]
    pub adhesion: String,
    #[arg(long, default_value = "paper")]
    pub resolution: String,
    #[arg(long, default_value_t = 50.0)]
    pub displacement_mm: f64,
    /// Threads (the three runs are independent).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

/// Relative change |b - a| / |a| of two metrics (None if either is missing).
fn rel(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if a.abs() > 0.0 => Some((b - a).abs() / a.abs()),
        _ => None,
    }
}

/// One row of the convergence check.
#[derive(Debug)]
pub struct ConvergenceRow {
    pub label: String,
    pub run: CaseRun,
    pub modulus_change: Option<f64>,
    pub plateau_change: Option<f64>,
}

/// Base case, half dt_safety, half mass_scale.
pub fn convergence(a: &ConvergenceArgs) -> Result<Vec<ConvergenceRow>, String> {
    let base = json!({"test": "mtct", "n50": a.n50, "cracks": a.cracks, "adhesion": a.adhesion,
        "resolution": a.resolution, "displacement_mm": a.displacement_mm});
    // the base case takes the spec defaults (src/input/) for dt_safety and mass_scale
    let plan = fraglam::input::parse_spec(&base).map_err(|e| format!("convergence case: {e}"))?;
    let mut half_dt = base.clone();
    half_dt["dt_safety"] = json!(plan.dt_safety / 2.0);
    let mut half_ms = base.clone();
    half_ms["mass_scale"] = json!(plan.mass_scale / 2.0);
    let specs = vec![
        ("base".to_string(), base),
        (
            format!("dt_safety {} -> {}", plan.dt_safety, plan.dt_safety / 2.0),
            half_dt,
        ),
        (
            format!(
                "mass_scale {} -> {}",
                plan.mass_scale,
                plan.mass_scale / 2.0
            ),
            half_ms,
        ),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    // the three runs differ in time step and masses only: one packing serves them
    let packings = PackingCache::new(1);
    let runs: Result<Vec<CaseRun>, String> = pool.install(|| {
        specs
            .into_par_iter()
            .map(|(l, s)| run_spec_with(&l, s, &packings))
            .collect()
    });
    let runs = runs?;
    let m0 = runs[0].result.metrics.clone();
    Ok(runs
        .into_iter()
        .map(|r| {
            let m = &r.result.metrics;
            ConvergenceRow {
                label: r.label.clone(),
                modulus_change: rel(Some(m0.initial_modulus_mpa), Some(m.initial_modulus_mpa)),
                plateau_change: rel(m0.plateau_stress_mpa, m.plateau_stress_mpa),
                run: r,
            }
        })
        .collect())
}

pub fn print_convergence(rows: &[ConvergenceRow]) {
    let pct = |v: Option<f64>| {
        v.map(|v| format!("{:.2} %", 100.0 * v))
            .unwrap_or_else(|| "-".into())
    };
    println!("\nconvergence check ({}):", rows[0].run.spec);
    println!("| run | steps | wall s | initial modulus MPa | change | plateau MPa | change | KE/SE max |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let m = &r.run.result.metrics;
        println!(
            "| {} | {} | {:.1} | {:.3} | {} | {} | {} | {:.3} |",
            r.label,
            r.run.steps(),
            r.run.wall_s,
            m.initial_modulus_mpa,
            pct(r.modulus_change),
            m.plateau_stress_mpa
                .map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "-".into()),
            pct(r.plateau_change),
            r.run.result.diagnostics.kinetic_to_strain_energy_max
        );
    }
    let worst = rows
        .iter()
        .flat_map(|r| [r.modulus_change, r.plateau_change])
        .flatten()
        .fold(0.0, f64::max);
    println!(
        "largest relative change: {:.2} % ({} the 3 % target)",
        100.0 * worst,
        if worst <= 0.03 { "within" } else { "OUTSIDE" }
    );
}

pub fn convergence_cmd(a: &ConvergenceArgs) -> Result<(), String> {
    let rows = convergence(a)?;
    print_convergence(&rows);
    Ok(())
}
