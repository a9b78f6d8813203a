//! `fraglam bench` / `bench all`: one table of scenario, particles, bonds, steps, wall time,
//! particle-steps per second and threads, for the strip sizes, one paper TCT and MTCT run and the
//! 20-case MTCT sweep, printed as Markdown (and optionally written as JSON).

use super::strip::{self as bstrip, StripRun};
use super::sweep::{self, CaseRun, ConvergenceArgs};
use super::{AllArgs, SweepArgs};
use fraglam::engine::scenario::strip::StripVariant;
use serde::Serialize;
use serde_json::json;

/// One line of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Line {
    pub scenario: String,
    pub particles: String,
    pub bonds: String,
    pub steps: u64,
    /// Wall time of the whole scenario (set-up included for engine runs), s.
    pub wall_s: f64,
    /// Stepping-loop time, s (summed over cases for the sweep).
    pub loop_s: f64,
    /// Particle-steps per second of the stepping loop (sweep: over its wall time).
    pub particle_steps_per_s: f64,
    pub threads: usize,
    pub note: String,
}

/// The peers' strip sizes and step counts (`steps_for` in `bench/peers/run_peers.sh`).
pub const STRIP_SIZES: [(usize, u64); 3] = [(2000, 20_000), (8000, 10_000), (32_000, 5_000)];

fn strip_line(r: &StripRun) -> Line {
    let pk = r.peak();
    let peer = bstrip::peer_peak_force_n(r.n_target, r.steps, r.variant)
        .map(|f| format!(", peer {f:.3} N ({:+.1} %)", 100.0 * (pk.force_n / f - 1.0)))
        .unwrap_or_default();
    Line {
        scenario: format!(
            "strip {} {}k",
            bstrip::variant_name(r.variant),
            r.n_target / 1000
        ),
        particles: r.setup.particles.to_string(),
        bonds: format!("{} -> {}", r.setup.bonds, r.bonds_end),
        steps: r.steps,
        wall_s: r.setup_s + r.loop_s,
        loop_s: r.step_s(),
        particle_steps_per_s: r.particle_steps_per_s(),
        threads: 1,
        note: format!(
            "peak {:.3} N at strain {:.5}{peer}; {} list rebuilds; on-CPU {}",
            pk.force_n,
            r.peak_strain(),
            r.rebuilds,
            r.cpu_particle_steps_per_s()
                .map(|v| format!("{:.2} M/s", v / 1e6))
                .unwrap_or_else(|| "-".into())
        ),
    }
}

fn case_line(name: &str, c: &CaseRun) -> Line {
    let d = &c.result.diagnostics;
    Line {
        scenario: name.to_string(),
        particles: format!("{} ({} rigid bodies)", d.particles, d.rigid_bodies),
        bonds: c.bonds().to_string(),
        steps: d.steps,
        wall_s: c.wall_s,
        loop_s: d.wall_time_s,
        particle_steps_per_s: c.particle_steps_per_s(),
        threads: 1,
        note: format!(
            "E0 {:.2} MPa, plateau {}, {:?}, dt {:.2e} s, stop {}; on-CPU {} (set-up included)",
            c.result.metrics.initial_modulus_mpa,
            c.result
                .metrics
                .plateau_stress_mpa
                .map(|v| format!("{v:.2} MPa"))
                .unwrap_or_else(|| "none".into()),
            c.result.metrics.failure_mode,
            d.dt_s,
            d.stop_reason,
            c.cpu_particle_steps_per_s()
                .map(|v| format!("{:.2} M/s", v / 1e6))
                .unwrap_or_else(|| "-".into())
        ),
    }
}

fn print(lines: &[Line]) {
    println!("| scenario | particles | bonds | steps | wall s | loop s | M particle-steps/s | threads | notes |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---|");
    for l in lines {
        println!(
            "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {} |",
            l.scenario,
            l.particles,
            l.bonds,
            l.steps,
            l.wall_s,
            l.loop_s,
            l.particle_steps_per_s / 1e6,
            l.threads,
            l.note
        );
    }
}

/// The table line of a sweep (after printing its cases).
fn sweep_line(s: &sweep::SweepRun, quick: bool) -> Line {
    let psteps: f64 = s
        .cases
        .iter()
        .map(|c| c.particles() as f64 * c.steps() as f64)
        .sum();
    let loop_s: f64 = s
        .cases
        .iter()
        .map(|c| c.result.diagnostics.wall_time_s)
        .sum();
    let np: Vec<usize> = s.cases.iter().map(|c| c.particles()).collect();
    let nb: Vec<u64> = s.cases.iter().map(|c| c.bonds()).collect();
    let setup_s: f64 = s
        .cases
        .iter()
        .map(|c| c.result.diagnostics.setup_time_s)
        .sum();
    println!(
        "\nsweep cases ({} threads, {} seed(s) per case, {:.1} s wall; {} of {} PVB packings built, {setup_s:.1} s of set-up in all):",
        s.threads,
        s.seeds,
        s.wall_s,
        s.packings_built,
        s.cases.len()
    );
    let sub: Vec<Line> = s.cases.iter().map(|c| case_line(&c.label, c)).collect();
    print(&sub);
    println!();
    let cases = s.cases.len() as u64 / s.seeds;
    let note = if quick {
        "quick mode: not the paper sweep, no target".to_string()
    } else if s.seeds >= 3 {
        format!(
            "target (3 seeds) <= 60 s wall on 2 cores: {}",
            if s.wall_s <= 60.0 { "met" } else { "NOT met" }
        )
    } else {
        "one seed per case".to_string()
    };
    let note = format!(
        "{note}; {} PVB packings for {} runs, {setup_s:.1} s set-up",
        s.packings_built,
        s.cases.len()
    );
    Line {
        scenario: format!(
            "MTCT sweep {cases} cases x {} seed(s) ({})",
            s.seeds,
            if quick {
                "coarse, 10 mm"
            } else {
                "paper, 50 mm"
            }
        ),
        particles: format!(
            "{}..{}",
            np.iter().min().unwrap_or(&0),
            np.iter().max().unwrap_or(&0)
        ),
        bonds: format!(
            "{}..{}",
            nb.iter().min().unwrap_or(&0),
            nb.iter().max().unwrap_or(&0)
        ),
        steps: s.cases.iter().map(|c| c.steps()).sum(),
        wall_s: s.wall_s,
        loop_s,
        particle_steps_per_s: psteps / s.wall_s.max(1e-12),
        threads: s.threads,
        note,
    }
}

/// `bench sweep`: the sweep alone, its cases, its line of the table and its balance.
pub fn sweep_only(a: &SweepArgs) -> Result<(), String> {
    let started = super::now_utc();
    println!(
        "# fraglam bench sweep — {} — {}, {} — {started}",
        super::machine(),
        fraglam::engine::ENGINE_VERSION,
        super::kernels()
    );
    let s = sweep::sweep(a.quick, a.threads, a.seeds, !a.no_reuse)?;
    let line = sweep_line(&s, a.quick);
    print(&[line]);
    let b = s.balance();
    println!(
        "\nbalance: {:.1} s wall; busy per worker {:.1}-{:.1} s; idle tail {:.1} s (one core idle); \
         on-CPU {} in all; set-up {:.1} s (wall, summed)",
        s.wall_s,
        b.busy_min_s,
        b.busy_max_s,
        b.tail_s,
        b.cpu_s
            .map(|c| format!("{c:.1} s"))
            .unwrap_or_else(|| "-".into()),
        b.setup_s
    );
    Ok(())
}

/// Run everything and print the table. Long (about 90 lines) on purpose: it is the table's
/// script, one block per benchmark in print order; splitting it would scatter the layout.
pub fn all(a: &AllArgs) -> Result<(), String> {
    let started = super::now_utc();
    println!(
        "# fraglam bench{} — {} — {started}",
        if a.quick { " --quick" } else { "" },
        super::machine()
    );
    println!(
        "# engine {}, {}",
        fraglam::engine::ENGINE_VERSION,
        super::kernels()
    );
    let mut lines = Vec::new();
    let mut variants = vec![StripVariant::Spring];
    if a.rotational {
        variants.push(StripVariant::Rotational);
    }
    for &v in &variants {
        for (n, steps) in STRIP_SIZES {
            let steps = if a.quick { steps / 10 } else { steps };
            // best of 3 for the spring strips, whose cost ratio 32k / 2k is a target: single runs
            // of the 0.7 s 2k strip vary by 15 % on this VM (the runs are deterministic, so only
            // the time differs)
            let reps = if a.quick || v != StripVariant::Spring {
                1
            } else {
                3
            };
            let r = (0..reps)
                .map(|_| bstrip::run(n, steps, v))
                .min_by(|x, y| x.loop_s.total_cmp(&y.loop_s))
                .expect("at least one run");
            eprintln!("{}", bstrip::summary_line(&r));
            lines.push(strip_line(&r));
        }
    }
    if variants.contains(&StripVariant::Spring) {
        let cost: Vec<f64> = lines
            .iter()
            .take(3)
            .map(|l| 1.0 / l.particle_steps_per_s)
            .collect();
        if cost.len() == 3 {
            eprintln!(
                "strip spring: cost per particle-step 32k / 2k = {:.3} (target <= 1.10)",
                cost[2] / cost[0]
            );
        }
    }
    let res = if a.quick { "coarse" } else { "paper" };
    for test in ["tct", "mtct"] {
        let mut spec = json!({"test": test, "resolution": res});
        if a.quick {
            spec["displacement_mm"] = json!(5.0);
        }
        let c = sweep::run_spec(test, spec)?;
        eprintln!("{test} {res}: {:.1} s", c.wall_s);
        lines.push(case_line(&format!("{} {res}", test.to_uppercase()), &c));
    }
    if !a.no_sweep {
        let mut counts = vec![1];
        if a.seeds > 1 {
            counts.push(a.seeds);
        }
        for seeds in counts {
            let s = sweep::sweep(a.quick, a.threads, seeds, !a.no_reuse)?;
            lines.push(sweep_line(&s, a.quick));
        }
    }
    println!(
        "\n# fraglam bench — {}, {} — {started}",
        super::machine(),
        super::kernels()
    );
    print(&lines);
    if a.convergence {
        let ca = ConvergenceArgs {
            n50: 45.0,
            cracks: "aligned".into(),
            adhesion: "calibrated".into(),
            resolution: res.into(),
            displacement_mm: if a.quick { 10.0 } else { 50.0 },
            threads: a.threads,
        };
        let rows = sweep::convergence(&ca)?;
        sweep::print_convergence(&rows);
    }
    if let Some(p) = &a.json {
        let v = json!({"machine": super::machine(), "kernels": super::kernels(), "date": started, "engine": fraglam::engine::ENGINE_VERSION, "quick": a.quick, "lines": lines});
        let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(())
}
