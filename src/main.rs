//! The `fraglam` command line: `run` one simulation (more subcommands join as they land).

use clap::{Parser, Subcommand};
use fraglam::engine::{self, Recorder};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "fraglam", version, about = "2D bonded-particle DEM of fractured laminated glass (Wang et al. 2022)")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one simulation from a spec JSON file and write the result JSON.
    Run {
        /// Spec JSON file (see README "Spec fields").
        spec: PathBuf,
        /// Where to write the result JSON (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Progress bar on stderr.
struct Bar(ProgressBar);

impl Recorder for Bar {
    fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        self.0.set_position((fraction * 1000.0) as u64);
        self.0.set_message(format!("u = {displacement_mm:.2} mm, F = {force_n:.1} N"));
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run { spec, out } => match run_cmd(&spec, out.as_deref()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
    }
}

fn run_cmd(spec: &std::path::Path, out: Option<&std::path::Path>) -> Result<(), String> {
    let text = std::fs::read_to_string(spec).map_err(|e| format!("cannot read {}: {e}", spec.display()))?;
    let plan = fraglam::spec::parse_spec_str(&text).map_err(|e| format!("{}: {e}", spec.display()))?;
    let pb = ProgressBar::new(1000);
    pb.set_style(ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    let mut bar = Bar(pb);
    let res = engine::run(&plan, &mut bar).map_err(|e| e.to_string())?;
    bar.0.finish_and_clear();
    let json = serde_json::to_string_pretty(&res).map_err(|e| e.to_string())?;
    match out {
        Some(p) => std::fs::write(p, json).map_err(|e| format!("cannot write {}: {e}", p.display()))?,
        None => println!("{json}"),
    }
    let m = &res.metrics;
    eprintln!(
        "{}: {} steps in {:.1} s; initial modulus {:.2} MPa, peak {:.2} MPa, plateau {}, failure {:?}",
        res.test,
        res.diagnostics.steps,
        res.diagnostics.wall_time_s,
        m.initial_modulus_mpa,
        m.peak_stress_mpa,
        m.plateau_stress_mpa.map(|v| format!("{v:.2} MPa")).unwrap_or_else(|| "none".into()),
        m.failure_mode
    );
    Ok(())
}
