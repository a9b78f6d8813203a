//! The `fraglam` command line: `serve` the job service, `run` one simulation, `sweep` a grid
//! without the server. Thin: the work is in the library (`fraglam::service`, `fraglam::engine`).

mod bench;
mod interface_probe_cmd;
mod modulus_cmd;
mod probe_cmd;

use clap::{Parser, Subcommand};
use fraglam::engine::{self, Recorder};
use indicatif::{ProgressBar, ProgressStyle};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fraglam",
    version = fraglam::engine::ENGINE_VERSION,
    about = "2D bonded-particle DEM of fractured laminated glass (Wang et al. 2022)"
)]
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
        /// Also write progress to this file (`fraction displacement_mm force_n`, rewritten
        /// about twice a second): how a Slurm array task reports to `fraglam sweep`/`serve`.
        #[arg(long)]
        progress_file: Option<PathBuf>,
    },
    /// Run the job service: REST API under /api, SQLite queue and result cache, worker
    /// threads, results page at /.
    Serve(ServeArgs),
    /// Run a sweep without the server: FILE is a sweep JSON as for POST /api/sweeps (grid or
    /// rows, seeds, executor) or a CSV parameter table (one case per row, with --base); each
    /// case's spec and result JSON and sweep.json (metrics, ensemble groups, modulus curves)
    /// go to --out. Cases already there with the same spec are not run again.
    Sweep {
        /// Sweep JSON ({"base": {..}, "grid": {"n50": [..], "pvb.kratio": [..]}, "seeds": 3})
        /// or a CSV table whose header names spec fields.
        file: PathBuf,
        /// Base spec JSON for a CSV table [default: {"test": "mtct"}].
        #[arg(long)]
        base: Option<PathBuf>,
        /// Output folder (with --executor slurm: the shared work folder the nodes write to).
        #[arg(long, default_value = "sweep-out")]
        out: PathBuf,
        /// Threads, one case each, for the local executor [default: available cores].
        #[arg(long)]
        workers: Option<usize>,
        /// `local` (threads here) or `slurm` (one job array; docs/slurm.md) [default: the
        /// file's "executor", else local].
        #[arg(long, value_parser = ["local", "slurm"])]
        executor: Option<String>,
        /// Slurm: --partition.
        #[arg(long)]
        partition: Option<String>,
        /// Slurm: --time limit per case (e.g. 00:30:00).
        #[arg(long)]
        time: Option<String>,
        /// Slurm: --cpus-per-task.
        #[arg(long)]
        cpus_per_task: Option<u32>,
        /// Slurm: at most this many cases at once (--array=0-N%M).
        #[arg(long)]
        max_parallel: Option<u32>,
        /// Slurm: a further sbatch argument (repeatable), e.g. --sbatch-arg=--account=abc.
        #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
        sbatch_args: Vec<String>,
        /// Slurm: a shell line run before each case (repeatable), e.g. "module load gcc".
        #[arg(long)]
        setup: Vec<String>,
        /// Slurm: the fraglam binary the nodes run [default: $FRAGLAM_BIN, else this one].
        #[arg(long)]
        fraglam_bin: Option<PathBuf>,
    },
    /// Benchmarks: strip race vs LAMMPS/YADE, paper runs, 20-case sweep, CI regression check.
    Bench(bench::BenchArgs),
    /// E, nu and G of the bonded PVB packing by virtual small-strain tests, over packing seeds.
    PackingConstants(probe_cmd::ProbeArgs),
    /// Initial modulus of aligned/offset result curves against the fitting window.
    ModulusWindows(modulus_cmd::WindowArgs),
    /// Effective traction-separation law of the bumpy and smooth interfaces by a virtual test.
    InterfaceProbe(interface_probe_cmd::InterfaceProbeArgs),
}

/// Progress bar on stderr, and optionally a progress file (rewritten whole, via a rename, at
/// most every 0.5 s, so a reader never sees half a line).
struct Bar(ProgressBar, Option<(PathBuf, Option<std::time::Instant>)>);
/// `fraglam serve` flags.
#[derive(clap::Args)]
struct ServeArgs {
    /// Address to listen on. Loopback by default; any other address needs --token.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// SQLite database file (created with its folder if missing).
    #[arg(long, default_value = "data/fraglam.db")]
    db: PathBuf,
    /// Worker threads, each running one simulation at a time [default: available cores].
    /// 0 = queue jobs but run none (another server on the same database runs them).
    #[arg(long)]
    workers: Option<usize>,
    /// Advanced: lease of a running job, s. A job whose server stops renewing it (killed)
    /// is re-queued this long after; renewed every lease/3.
    #[arg(long, default_value_t = 30.0)]
    lease_s: f64,
    /// Folder of the results page [default: ./static, else the one in the source tree].
    #[arg(long)]
    static_dir: Option<PathBuf>,
    /// Bearer token the API requires (`Authorization: Bearer <token>`); also read from the
    /// environment variable FRAGLAM_TOKEN. Required when --addr is not a loopback address.
    #[arg(long)]
    token: Option<String>,
    /// A host name (as in the browser's address bar, without port) the server answers for,
    /// besides localhost, 127.0.0.1 and [::1]; repeat for several. Other Host headers get 421.
    #[arg(long = "allowed-host")]
    allowed_hosts: Vec<String>,
    /// Sockets served at once; more clients wait in the backlog.
    #[arg(long, default_value_t = 256)]
    max_connections: usize,
    /// Seconds a client has to send a request's head (also the keep-alive idle timeout).
    #[arg(long, default_value_t = 10.0)]
    header_timeout_s: f64,
    /// Seconds from a request's head to the response's head before 408.
    #[arg(long, default_value_t = 60.0)]
    request_timeout_s: f64,
    /// Admission: largest estimated cost of one simulation, core-seconds; larger ones get 422.
    #[arg(long, default_value_t = fraglam::service::admission::Limits::default().max_job_core_s)]
    max_job_core_s: f64,
    /// Admission: most simulations one sweep, comparison, study or diagnosis may plan.
    #[arg(long, default_value_t = fraglam::service::admission::Limits::default().max_sims_per_study)]
    max_sims_per_study: usize,
    /// Admission: largest estimated cost of one sweep, comparison or diagnosis, core-seconds.
    #[arg(long, default_value_t = fraglam::service::admission::Limits::default().max_study_core_s)]
    max_study_core_s: f64,
}

impl Recorder for Bar {
    fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        self.0.set_position((fraction * 1000.0) as u64);
        self.0
            .set_message(format!("u = {displacement_mm:.2} mm, F = {force_n:.1} N"));
        if let Some((path, last)) = &mut self.1 {
            if last.is_none_or(|t| t.elapsed().as_secs_f64() >= 0.5) || fraction >= 1.0 {
                *last = Some(std::time::Instant::now());
                let tmp = path.with_extension("progress.part");
                let line = format!("{fraction} {displacement_mm} {force_n}\n");
                // progress is advisory: a full disk must not fail the run
                if std::fs::write(&tmp, line).is_ok() {
                    let _ = std::fs::rename(&tmp, &*path);
                }
            }
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Bench(a) => bench::main(a),
        Cmd::PackingConstants(a) => exit(probe_cmd::main(a)),
        Cmd::ModulusWindows(a) => exit(modulus_cmd::main(a)),
        Cmd::InterfaceProbe(a) => exit(interface_probe_cmd::main(a)),
        Cmd::Run {
            spec,
            out,
            progress_file,
        } => exit(run_cmd(&spec, out.as_deref(), progress_file)),
        Cmd::Serve(a) => {
            init_tracing();
            exit(serve_cmd(a))
        }
        Cmd::Sweep {
            file,
            base,
            out,
            workers,
            executor,
            partition,
            time,
            cpus_per_task,
            max_parallel,
            sbatch_args,
            setup,
            fraglam_bin,
        } => {
            init_tracing();
            use fraglam::service::sweep::{run_cli, CliOptions, SlurmOverrides};
            exit(run_cli(&CliOptions {
                file,
                base,
                out,
                workers: workers.unwrap_or_else(cores),
                executor,
                slurm: SlurmOverrides {
                    partition,
                    time_limit: time,
                    cpus_per_task,
                    max_parallel,
                    sbatch_args,
                    setup,
                    fraglam_bin,
                },
            }))
        }
    }
}

fn exit(r: Result<(), String>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Logs on stderr; `RUST_LOG` overrides the default level (info).
fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(ansi)
        .with_writer(std::io::stderr)
        .init();
}

fn positive(name: &str, v: f64) -> Result<std::time::Duration, String> {
    if v.is_finite() && v > 0.0 {
        Ok(std::time::Duration::from_secs_f64(v))
    } else {
        Err(format!(
            "--{name} must be a positive number of seconds, got {v}"
        ))
    }
}

fn serve_cmd(a: ServeArgs) -> Result<(), String> {
    use fraglam::service::{admission::Limits, guard::GuardConfig, server::HttpLimits};
    positive("lease-s", a.lease_s)?;
    let token = a
        .token
        .or_else(|| std::env::var("FRAGLAM_TOKEN").ok())
        .filter(|t| !t.is_empty());
    let mut guard = GuardConfig {
        token,
        ..Default::default()
    };
    guard.allowed_hosts.extend(
        a.allowed_hosts
            .iter()
            .map(|h| h.trim().to_ascii_lowercase()),
    );
    let limits = Limits {
        max_job_core_s: a.max_job_core_s,
        max_sims_per_study: a.max_sims_per_study,
        max_study_core_s: a.max_study_core_s,
    };
    limits.check()?;
    let http = HttpLimits {
        max_connections: a.max_connections.max(1),
        header_timeout: positive("header-timeout-s", a.header_timeout_s)?,
        request_timeout: positive("request-timeout-s", a.request_timeout_s)?,
        ..Default::default()
    };
    let options = fraglam::service::ServiceOptions {
        lease_s: a.lease_s,
        static_dir: a
            .static_dir
            .unwrap_or_else(fraglam::service::default_static_dir),
        guard,
        request_timeout: http.request_timeout,
        limits,
        ..Default::default()
    };
    let cfg = fraglam::service::ServeConfig {
        addr: a.addr,
        db: a.db,
        workers: a.workers.unwrap_or_else(cores),
        options,
        http,
    };
    let rt = tokio::runtime::Runtime::new()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    rt.block_on(fraglam::service::serve(cfg))
}

fn run_cmd(
    spec: &std::path::Path,
    out: Option<&std::path::Path>,
    progress_file: Option<PathBuf>,
) -> Result<(), String> {
    let text = std::fs::read_to_string(spec)
        .map_err(|e| format!("cannot read {}: {e}", spec.display()))?;
    let plan =
        fraglam::input::parse_spec_str(&text).map_err(|e| format!("{}: {e}", spec.display()))?;
    let pb = ProgressBar::new(1000);
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut bar = Bar(pb, progress_file.map(|p| (p, None)));
    let res = engine::run(&plan, &mut bar).map_err(|e| e.to_string())?;
    bar.0.finish_and_clear();
    let json = serde_json::to_string_pretty(&res).map_err(|e| e.to_string())?;
    match out {
        Some(p) => {
            std::fs::write(p, json).map_err(|e| format!("cannot write {}: {e}", p.display()))?
        }
        None => println!("{json}"),
    }
    eprintln!("{}", run_summary(&res));
    Ok(())
}

/// One line for the terminal: what ran, how long, and the metrics a user reads first (the TCT's
/// steady force is its headline number, so it is named when there is one).
fn run_summary(res: &engine::RunResult) -> String {
    let m = &res.metrics;
    let plateau = match (m.plateau_stress_mpa, m.plateau_force_n) {
        (Some(s), Some(f)) => format!("{s:.2} MPa ({f:.1} N)"),
        _ => "none".into(),
    };
    let failure = fraglam::service::enum_name(&m.failure_mode);
    format!(
        "{}: {} steps in {:.1} s; initial modulus {:.2} MPa, peak {:.2} MPa ({:.1} N), plateau {plateau}, failure {failure}",
        res.test,
        res.diagnostics.steps,
        res.diagnostics.wall_time_s,
        m.initial_modulus_mpa,
        m.peak_stress_mpa,
        m.peak_force_n,
    )
}
