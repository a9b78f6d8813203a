//! `fraglam bench check`: the CI regression check. Runs the 8k central-spring strip for a short
//! run (its own 2 000-step problem: same lattice, pull rate scaled so it still breaks at mid-run),
//! takes the best of a few repeats (machines are noisy), and fails if the throughput is below
//! half the figure recorded in the baseline file. `--record` writes that file instead.
//!
//! Throughput is per on-CPU second of the stepping thread (Linux schedstat) where available,
//! else per wall second: on a shared CI box the wall clock also counts the time the thread
//! waited for a core (we saw 5.3 s wall for 0.6 s on-CPU under load), which is not a
//! regression of the code.

use super::strip as bstrip;
use clap::Args;
use fraglam::engine::scenario::strip::StripVariant;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct CheckArgs {
    /// Baseline JSON with the recorded throughput.
    #[arg(long, default_value = "bench/baseline.json")]
    pub baseline: PathBuf,
    /// Write the measured figure as the new baseline instead of checking.
    #[arg(long)]
    pub record: bool,
    /// Repeats (the best one counts; 7 because on a shared VM a whole run of 3 can fall into a
    /// slow spell: best of 3 read 22.7 M once where 42-44 M is usual, 2026-12-24).
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
}

/// The recorded figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Baseline {
    pub scenario: String,
    pub n_target: usize,
    pub steps: u64,
    pub particle_steps_per_s: f64,
    pub machine: String,
    pub command: String,
    pub date: String,
    pub engine: String,
    /// What the figure is per: "on-cpu" or "wall".
    #[serde(default = "wall")]
    pub clock: String,
}

fn wall() -> String {
    "wall".into()
}

/// Throughput of a run on the chosen clock.
fn throughput(r: &bstrip::StripRun) -> (f64, &'static str) {
    match r.cpu_particle_steps_per_s() {
        Some(v) => (v, "on-cpu"),
        None => (r.particle_steps_per_s(), "wall"),
    }
}

pub const N_TARGET: usize = 8000;
pub const STEPS: u64 = 2000;

pub fn check(a: &CheckArgs) -> Result<(), String> {
    let best = (0..a.repeats.max(1))
        .map(|_| bstrip::run(N_TARGET, STEPS, StripVariant::Spring))
        .max_by(|x, y| throughput(x).0.total_cmp(&throughput(y).0))
        .ok_or("no run")?;
    let (got, clock) = throughput(&best);
    println!("{}", bstrip::summary_line(&best));
    if a.record {
        let b = Baseline {
            scenario: "strip spring".into(),
            n_target: N_TARGET,
            steps: STEPS,
            particle_steps_per_s: got,
            machine: super::machine(),
            command: format!(
                "fraglam bench check --record --baseline {} (release build)",
                a.baseline.display()
            ),
            date: super::now_utc(),
            engine: fraglam::engine::ENGINE_VERSION.into(),
            clock: clock.into(),
        };
        if let Some(dir) = a.baseline.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        let text = serde_json::to_string_pretty(&b).map_err(|e| e.to_string())? + "\n";
        std::fs::write(&a.baseline, text)
            .map_err(|e| format!("cannot write {}: {e}", a.baseline.display()))?;
        println!(
            "recorded {:.2} M particle-steps/s ({clock}) in {}",
            got / 1e6,
            a.baseline.display()
        );
        return Ok(());
    }
    let text = std::fs::read_to_string(&a.baseline).map_err(|e| {
        format!(
            "cannot read baseline {}: {e} (record one with `fraglam bench check --record`)",
            a.baseline.display()
        )
    })?;
    let b: Baseline = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a baseline file: {e}", a.baseline.display()))?;
    if b.n_target != N_TARGET || b.steps != STEPS {
        return Err(format!(
            "{}: baseline is for N={} steps={}, this check runs N={N_TARGET} steps={STEPS}; re-record it",
            a.baseline.display(),
            b.n_target,
            b.steps
        ));
    }
    if b.clock != clock {
        return Err(format!(
            "{}: baseline is per {} second, this machine measures per {clock} second; re-record it",
            a.baseline.display(),
            b.clock
        ));
    }
    println!("{}", compare(got, &b)?);
    Ok(())
}

/// The verdict: an error below half the recorded throughput, else the "ok" line.
pub fn compare(got: f64, b: &Baseline) -> Result<String, String> {
    if got.is_nan() || got < 0.5 * b.particle_steps_per_s {
        return Err(format!(
            "strip throughput regression: {:.2} M particle-steps/s is below half the baseline {:.2} M (recorded {} on {}); \
             if the machine is slower, re-record with `fraglam bench check --record`",
            got / 1e6,
            b.particle_steps_per_s / 1e6,
            b.date,
            b.machine
        ));
    }
    Ok(format!(
        "ok: {:.2} M particle-steps/s >= half the baseline {:.2} M ({:.0} % of it; recorded {} on {})",
        got / 1e6,
        b.particle_steps_per_s / 1e6,
        100.0 * got / b.particle_steps_per_s,
        b.date,
        b.machine
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Baseline {
        Baseline {
            scenario: "strip spring".into(),
            n_target: N_TARGET,
            steps: STEPS,
            particle_steps_per_s: 40e6,
            machine: "m".into(),
            command: "c".into(),
            date: "d".into(),
            engine: "e".into(),
            clock: "on-cpu".into(),
        }
    }

    #[test]
    fn fails_below_half_the_baseline_only() {
        assert!(compare(21e6, &base()).is_ok());
        let e = compare(19e6, &base()).unwrap_err();
        assert!(
            e.contains("regression") && e.contains("19.00") && e.contains("40.00"),
            "{e}"
        );
        assert!(
            compare(f64::NAN, &base()).is_err(),
            "a NaN throughput must fail"
        );
    }
}
