//! The bonded-strip race (docs/benchmark.md): run `engine::scenario::strip` for a fixed step
//! count, time the stepping loop only, and write what `bench/peers/run_peers.sh` / `bench/peers/analyze.py` read:
//! `{OUT}/{TAG}.json` (version, loop_s, record_s, bonds_end, threads, ...) and `{OUT}/{TAG}.csv`
//! (`step,time,disp,force,bonds` every 200 steps, SI units: s, m, N).
//!
//! Timing convention (as the YADE driver): `loop_s` is the wall time of the whole stepping loop,
//! recording included; `record_s` is the part spent recording, which `bench/peers/analyze.py` subtracts.
//! Recording reads the grip force and counts intact bonds, so it is a few microseconds per row.
//! Floats are written in shortest round-trip form, so two CSVs are equal iff the runs are
//! bit-identical.

use fraglam::engine::bond;
use fraglam::engine::scenario::strip::{self, StripSetup, StripVariant};
use fraglam::engine::ENGINE_VERSION;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Steps between two recorded rows (as the peers).
pub const RECORD_EVERY: u64 = 200;

/// Peak force (N) of the peers at the 2k / 8k / 32k strips (strip.md "Peer figures"): LAMMPS
/// bpm/spring for the central spring, LAMMPS bpm/rotational (= YADE CohFrict + moments) for the
/// rotational bond, at the peers' step counts (the pull rate depends on the step count). Used
/// only to print the physics check next to our own figure.
pub fn peer_peak_force_n(n_target: usize, steps: u64, variant: StripVariant) -> Option<f64> {
    let k = match (n_target, steps) {
        (2000, 20_000) => 0,
        (8000, 10_000) => 1,
        (32_000, 5_000) => 2,
        _ => return None,
    };
    Some(match variant {
        StripVariant::Spring => [1.745, 2.951, 5.214][k],
        StripVariant::Rotational => [2.108, 3.782, 6.812][k],
    })
}

/// One recorded row, SI units.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub step: u64,
    pub time_s: f64,
    pub disp_m: f64,
    pub force_n: f64,
    pub bonds: usize,
}

/// Outcome of one strip run.
#[derive(Debug, Clone)]
pub struct StripRun {
    pub n_target: usize,
    pub variant: StripVariant,
    pub setup: StripSetup,
    pub steps: u64,
    pub rows: Vec<Row>,
    /// Whole stepping loop, recording included, s.
    pub loop_s: f64,
    /// Recording part of `loop_s`, s.
    pub record_s: f64,
    pub setup_s: f64,
    pub bonds_end: usize,
    pub rebuilds: u64,
    /// Partial list updates (strays looked up again) in place of full rebuilds.
    pub stray_updates: u64,
    /// On-CPU time of the loop (Linux schedstat), s: unlike `loop_s` it does not count time
    /// the thread waited for a core, so it compares versions on a shared machine.
    pub cpu_s: Option<f64>,
}

impl StripRun {
    /// Stepping time only, s.
    pub fn step_s(&self) -> f64 {
        (self.loop_s - self.record_s).max(1e-12)
    }

    pub fn particle_steps_per_s(&self) -> f64 {
        self.setup.particles as f64 * self.steps as f64 / self.step_s()
    }

    /// Particle-steps per on-CPU second of the loop (None where schedstat is unavailable).
    pub fn cpu_particle_steps_per_s(&self) -> Option<f64> {
        self.cpu_s
            .filter(|&c| c > 0.0)
            .map(|c| self.setup.particles as f64 * self.steps as f64 / c)
    }

    /// Row with the largest pulled-grip force.
    pub fn peak(&self) -> Row {
        self.rows.iter().copied().fold(
            self.rows[0],
            |a, r| if r.force_n > a.force_n { r } else { a },
        )
    }

    /// Grip strain at the peak force, disp / L0.
    pub fn peak_strain(&self) -> f64 {
        self.peak().disp_m / (self.setup.l0_mm * 1e-3)
    }
}

fn intact(w: &fraglam::engine::world::World) -> usize {
    w.bonds
        .state
        .iter()
        .filter(|&&s| bond::carries_load(s))
        .count()
}

/// Build and run the strip; single-threaded (the engine's step is serial).
pub fn run(n_target: usize, steps: u64, variant: StripVariant) -> StripRun {
    let t_setup = Instant::now();
    let (mut w, setup) = strip::build(n_target, steps, variant);
    let setup_s = t_setup.elapsed().as_secs_f64();
    let mut rows = Vec::with_capacity((steps / RECORD_EVERY) as usize + 2);
    let row = |w: &fraglam::engine::world::World, step: u64| Row {
        step,
        time_s: w.time,
        disp_m: w.grips.displacement * 1e-3,
        force_n: w.grips.pulled_force,
        bonds: intact(w),
    };
    rows.push(row(&w, 0));
    let mut record_s = 0.0;
    let cpu0 = thread_cpu_s();
    let t_loop = Instant::now();
    for s in 1..=steps {
        w.step(&mut []);
        if s % RECORD_EVERY == 0 {
            let t = Instant::now();
            rows.push(row(&w, s));
            record_s += t.elapsed().as_secs_f64();
        }
    }
    let loop_s = t_loop.elapsed().as_secs_f64();
    let cpu_s = thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
    StripRun {
        n_target,
        variant,
        setup,
        steps,
        bonds_end: intact(&w),
        rebuilds: w.rebuilds,
        stray_updates: w.stray_updates(),
        rows,
        loop_s,
        record_s,
        setup_s,
        cpu_s,
    }
}

/// On-CPU time of the calling thread, s (first field of /proc/thread-self/schedstat, in ns).
pub fn thread_cpu_s() -> Option<f64> {
    let t = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    t.split_whitespace()
        .next()?
        .parse::<f64>()
        .ok()
        .map(|ns| ns * 1e-9)
}

pub fn variant_name(v: StripVariant) -> &'static str {
    match v {
        StripVariant::Spring => "spring",
        StripVariant::Rotational => "rotational",
    }
}

/// Write `{out}/{tag}.json` and `{out}/{tag}.csv`.
pub fn write(run: &StripRun, out: &Path, tag: &str) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut csv = String::from("step,time,disp,force,bonds\n");
    for r in &run.rows {
        let _ = writeln!(
            csv,
            "{},{:e},{:e},{:e},{}",
            r.step, r.time_s, r.disp_m, r.force_n, r.bonds
        );
    }
    let pk = run.peak();
    let json = serde_json::json!({
        "code": "fraglam",
        "version": ENGINE_VERSION,
        "variant": variant_name(run.variant),
        "n": run.setup.particles,
        "nx": run.setup.nx,
        "ny": run.setup.ny,
        "bonds0": run.setup.bonds,
        "bonds_end": run.bonds_end,
        "steps": run.steps,
        "dt": strip::DT_S,
        "loop_s": run.loop_s,
        "record_s": run.record_s,
        "setup_s": run.setup_s,
        "cpu_s": run.cpu_s,
        "particle_steps_per_s": run.particle_steps_per_s(),
        "neighbour_rebuilds": run.rebuilds,
        "neighbour_stray_updates": run.stray_updates,
        "f_peak": pk.force_n,
        "step_peak": pk.step,
        "eps_peak": run.peak_strain(),
        "threads": 1,
    });
    let csv_path = out.join(format!("{tag}.csv"));
    std::fs::write(&csv_path, csv)
        .map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    let json_path = out.join(format!("{tag}.json"));
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    std::fs::write(&json_path, text)
        .map_err(|e| format!("cannot write {}: {e}", json_path.display()))?;
    Ok(())
}

/// One line for the terminal: throughput and the physics check against the peers.
pub fn summary_line(run: &StripRun) -> String {
    let pk = run.peak();
    let peer = peer_peak_force_n(run.n_target, run.steps, run.variant)
        .map(|f| {
            format!(
                " (peer {:.3} N, {:+.1} %)",
                f,
                100.0 * (pk.force_n / f - 1.0)
            )
        })
        .unwrap_or_default();
    format!(
        "strip {} N={} bonds {} -> {} steps {}: loop {:.3} s (record {:.4} s, on-CPU {}), {:.2} M particle-steps/s; peak {:.3} N at step {} (strain {:.5}){}",
        variant_name(run.variant),
        run.setup.particles,
        run.setup.bonds,
        run.bonds_end,
        run.steps,
        run.loop_s,
        run.record_s,
        run.cpu_s.map(|c| format!("{c:.3} s")).unwrap_or_else(|| "-".into()),
        run.particle_steps_per_s() / 1e6,
        pk.force_n,
        pk.step,
        run.peak_strain(),
        peer
    )
}
