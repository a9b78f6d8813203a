//! `fraglam bench`: speed as a measured, tracked property (issue 5).
//!
//! - `bench strip`: the bonded-strip race against LAMMPS and YADE (`docs/benchmark.md`), writing
//!   the files `bench/peers/run_peers.sh` reads;
//! - `bench` / `bench all`: the table of strip sizes, one paper-resolution TCT and MTCT run and
//!   the paper's 20-case MTCT sweep on rayon, optionally with a convergence check;
//! - `bench check`: the CI regression check against the throughput recorded in
//!   `bench/baseline.json` (fails below half of it).
//!
//! The stepping loop is timed on its own; set-up and output are reported separately.

pub mod check;
pub mod diagnosis;
pub mod strip;
pub mod sweep;
pub mod table;

use clap::{Args, Subcommand, ValueEnum};
use fraglam::engine::scenario::strip::StripVariant;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub cmd: Option<BenchCmd>,
    #[command(flatten)]
    pub all: AllArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantArg {
    /// Central spring (LAMMPS bpm/spring).
    Spring,
    /// Normal + shear + bending (LAMMPS bpm/rotational).
    Rotational,
}

impl From<VariantArg> for StripVariant {
    fn from(v: VariantArg) -> Self {
        match v {
            VariantArg::Spring => StripVariant::Spring,
            VariantArg::Rotational => StripVariant::Rotational,
        }
    }
}

#[derive(Debug, Subcommand)]
pub enum BenchCmd {
    /// One strip run in the peers' file format (`docs/benchmark.md`).
    Strip {
        /// Target particle count (the lattice is `dims(N)` of `bench/peers/strip_common.py`).
        #[arg(long, default_value_t = 8000)]
        n: usize,
        /// Number of time steps.
        #[arg(long, default_value_t = 10000)]
        steps: u64,
        /// Output directory for {TAG}.json and {TAG}.csv.
        #[arg(long)]
        out: Option<PathBuf>,
        /// File stem of the outputs.
        #[arg(long, default_value = "fraglam_strip")]
        tag: String,
        #[arg(long, value_enum, default_value_t = VariantArg::Spring)]
        variant: VariantArg,
    },
    /// The full table (same as `fraglam bench`).
    All(AllArgs),
    /// Regression check: the 8k strip must reach half the recorded throughput.
    Check(check::CheckArgs),
    /// Convergence check only: rerun one MTCT case with half the time step and half the
    /// mass-scaling factor and report the relative change of initial modulus and plateau.
    Convergence(sweep::ConvergenceArgs),
    /// The 20-case MTCT sweep alone (`--seeds 3`: the 60-run seed ensemble of issue 10), with
    /// its balance across the threads: busy time per worker, idle tail, on-CPU and set-up time.
    Sweep(SweepArgs),
    /// Diagnosis wall time: paper-resolution MTCT curves from other specimens, every candidate
    /// effect and input, a seed ensemble per prediction (`--quick`: coarse).
    Diagnosis(diagnosis::DiagnosisArgs),
}

#[derive(Debug, Clone, Args)]
pub struct AllArgs {
    /// CI mode: short strips (1/10 of the steps), coarse TCT/MTCT, a 4-case coarse sweep.
    #[arg(long)]
    pub quick: bool,
    /// Threads for the sweep (rayon, across cases).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Skip the 20-case sweep.
    #[arg(long)]
    pub no_sweep: bool,
    /// Also run the sweep with packing seeds 1..=N per case (the seed-ensemble figure beside
    /// the one-seed sweep; issue 10's target: 3 seeds in <= 60 s on 2 cores); 0 or 1: off.
    #[arg(long, default_value_t = 0)]
    pub seeds: u64,
    /// Also run the convergence check (half dt, half mass scaling) on one MTCT case.
    #[arg(long)]
    pub convergence: bool,
    /// Also run the rotational strip variant.
    #[arg(long)]
    pub rotational: bool,
    /// Pack every sweep case afresh instead of sharing packings between cases (the set-up
    /// before set-up reuse, for a before/after comparison in one binary; same results).
    #[arg(long)]
    pub no_reuse: bool,
    /// Write the table as JSON here as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// Packing seeds 1..=N per case (1: the one-seed sweep).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Threads (rayon, across cases).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// 4 coarse cases to 10 mm instead of the paper sweep.
    #[arg(long)]
    pub quick: bool,
    /// Pack every case afresh instead of sharing packings.
    #[arg(long)]
    pub no_reuse: bool,
}

/// Entry point of the subcommand.
pub fn main(args: BenchArgs) -> ExitCode {
    let res = match args.cmd {
        Some(BenchCmd::Strip {
            n,
            steps,
            out,
            tag,
            variant,
        }) => strip_cmd(n, steps, out, &tag, variant.into()),
        Some(BenchCmd::All(a)) => table::all(&a),
        None => table::all(&args.all),
        Some(BenchCmd::Check(c)) => check::check(&c),
        Some(BenchCmd::Convergence(c)) => sweep::convergence_cmd(&c),
        Some(BenchCmd::Diagnosis(d)) => diagnosis::diagnosis_cmd(&d),
        Some(BenchCmd::Sweep(s)) => table::sweep_only(&s),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn strip_cmd(
    n: usize,
    steps: u64,
    out: Option<PathBuf>,
    tag: &str,
    variant: StripVariant,
) -> Result<(), String> {
    if n < 6 {
        return Err(format!("--n {n}: the strip needs at least 6 particles"));
    }
    if steps < strip::RECORD_EVERY {
        return Err(format!(
            "--steps {steps}: at least {} steps (one recorded row)",
            strip::RECORD_EVERY
        ));
    }
    let run = strip::run(n, steps, variant);
    println!("{}", strip::summary_line(&run));
    if let Some(dir) = out {
        strip::write(&run, &dir, tag)?;
        println!("wrote {}/{tag}.json and .csv", dir.display());
    }
    Ok(())
}

/// The machine as `lscpu` names it, and its core count.
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{model}, {cores} cores, {}", std::env::consts::OS)
}

/// Whether the engine's AVX2 kernels run on this CPU: the runtime dispatch of the world
/// (`World::set_simd`, on by default wherever the CPU reports AVX2), asked of an empty world.
pub fn kernels() -> &'static str {
    if fraglam::engine::world::World::new(1.0).set_simd(true) {
        "AVX2 kernels on"
    } else {
        "AVX2 kernels off (scalar)"
    }
}

/// Current UTC time as ISO 8601 (civil-from-days, H. Hinnant's algorithm).
pub fn now_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_follow_the_cpu() {
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            kernels() == "AVX2 kernels on",
            std::arch::is_x86_feature_detected!("avx2")
        );
        #[cfg(not(target_arch = "x86_64"))]
        assert_eq!(kernels(), "AVX2 kernels off (scalar)");
    }

    #[test]
    fn utc_date_format() {
        let s = now_utc();
        assert_eq!(s.len(), 20, "{s}");
        assert!(s.starts_with("20") && s.ends_with('Z'), "{s}");
    }
}
