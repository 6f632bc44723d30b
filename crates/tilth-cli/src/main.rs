//! `tilth`: the command line over the tilth crates.

mod alloc;
mod bench;
mod run;
mod study;

#[global_allocator]
static ALLOCATOR: alloc::HugePages = alloc::HugePages;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "tilth", version, about = "Fast open DEM for soil–residue–tillage-tool interaction")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write a run directory (summary.json, history.csv, log.txt, …).
    Run {
        /// The scenario file (not with --resume).
        #[arg(required_unless_present = "resume")]
        scenario: Option<PathBuf>,
        /// Continue a run from its checkpoint (e.g. runs/quickstart/checkpoint.tcp); the
        /// result is bit-identical to an uninterrupted run.
        #[arg(long, conflicts_with = "scenario")]
        resume: Option<PathBuf>,
        /// Start the scenario from another scenario's stage-boundary checkpoint (written by
        /// --stop-before STAGE), running only the stages from STAGE on: a sweep over the
        /// later stages' settings from one settled or inserted bed. Refused unless both
        /// scenarios agree on everything the earlier stages depend on.
        #[arg(long, value_name = "CHECKPOINT", requires = "scenario")]
        from: Option<PathBuf>,
        /// Run directory (default: runs/<scenario name>). A folder that already holds files
        /// is refused, so results of two runs never mix (see --overwrite).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace a previous run in the run directory: the folder is cleared first (only a
        /// run's folder, one with log.txt or resolved_scenario.json, is ever cleared).
        #[arg(long)]
        overwrite: bool,
        /// Worker threads (default: all cores). Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar or log lines on the terminal.
        #[arg(long)]
        quiet: bool,
        /// Stop once this much time [s] is simulated, writing a checkpoint (to run long jobs
        /// in pieces, e.g. under a cluster's wall-time limit).
        #[arg(long, value_name = "SECONDS")]
        stop_at: Option<f64>,
        /// Stop when this stage is about to begin, writing the stage-boundary checkpoint: a
        /// state to continue from, e.g. with other settings for the remaining stages
        /// (--from).
        #[arg(long, value_name = "STAGE")]
        stop_before: Option<String>,
    },
    /// Validate a scenario (and build its world) without running it.
    Check { scenario: PathBuf },
    /// Report of a finished disc-harrow run (studies.md §4.8–§4.9): per-disc forces over a
    /// window in which every disc cuts soil, F_t, Σ F_L, I, I_b, the section measures, cover
    /// and tracers, and the RE against calibration_targets.md §3; writes harrow_report.md and
    /// harrow_report.json into the run folder and prints the Markdown.
    Report {
        /// The run folder (with summary.json, forces.csv, resolved_scenario.json).
        run: PathBuf,
        /// The force window in travel, e.g. `--window 1.35,1.65` [m] (default: from the last
        /// disc's cut wholly inside the bin to the first disc's cut one radius short of the far
        /// wall).
        #[arg(long, value_name = "LO,HI")]
        window: Option<String>,
        /// Also measure a section this far behind the rear gang's centre from the last VTK
        /// frame, e.g. `--section-behind 0.3` [m] (displacement rule only).
        #[arg(long, value_name = "METRES")]
        section_behind: Option<f64>,
    },
    /// Soil bins: `tilth bin build SCENARIO` runs the scenario's `bin = true` stages and
    /// saves the bin under bins/ for every run that needs the same bin.
    Bin {
        #[command(subcommand)]
        action: BinAction,
    },
    /// Run fixed benchmark workloads; prints one JSON object per workload.
    Bench {
        /// Workload(s) to run (default: all): granular, bonded, disc.
        #[arg(long = "workload")]
        workloads: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print compact JSON lines (default: pretty JSON).
        #[arg(long)]
        json: bool,
        /// Spheres of the bonded workload (default 100,000; e.g. 1000000 for the scale
        /// check). The block keeps its depth and grows in plan.
        #[arg(long)]
        size: Option<usize>,
        /// Timed steps (default 2,000; even).
        #[arg(long, default_value_t = bench::TIMED_STEPS)]
        steps: u64,
    },
    /// Studies: many runs of one scenario over factors and a design, then analysis
    /// (`tilth study run | run-case | emit-slurm | collect | analyse`).
    Study {
        #[command(subcommand)]
        action: study::StudyAction,
    },
}

#[derive(Subcommand)]
enum BinAction {
    /// Build (or rebuild) the scenario's soil bin and save it.
    Build {
        scenario: PathBuf,
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long)]
        quiet: bool,
    },
}

/// More worker threads than this many per core only add contention (results are the same
/// for any count), and tens of thousands of threads exhaust the machine: `--threads` above
/// it is capped, with a message.
const MAX_THREADS_PER_CORE: usize = 4;

/// The `--threads` value to use: at least 1, at most [`MAX_THREADS_PER_CORE`] × the cores.
pub(crate) fn checked_threads(threads: Option<usize>) -> Result<Option<usize>> {
    let Some(n) = threads else { return Ok(None) };
    anyhow::ensure!(n > 0, "--threads must be at least 1");
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let cap = MAX_THREADS_PER_CORE * cores;
    if n > cap {
        eprintln!(
            "note: --threads {n} is more than {MAX_THREADS_PER_CORE} per core on this {cores}-core \
             machine; using {cap} (results are identical for any thread count)"
        );
        return Ok(Some(cap));
    }
    Ok(Some(n))
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = checked_threads(threads)? {
        b = b.num_threads(n);
    }
    b.build().context("could not start the thread pool")
}

/// Ordinary errors are printed as one message chain (no backtrace, whatever
/// `RUST_BACKTRACE` says) with exit status 1.
fn main() -> std::process::ExitCode {
    if let Some(missing) = missing_cpu_features() {
        eprintln!(
            "error: this tilth was built for x86-64-v3 processors (.cargo/config.toml) and this \
             processor lacks {missing}; rebuild for it with \
             CARGO_TARGET_X86_64_UNKNOWN_LINUX_GNU_RUSTFLAGS=\"\" cargo build --release \
             (results are the same, the pair kernel is slower)"
        );
        return std::process::ExitCode::FAILURE;
    }
    match run_command(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message_chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The instruction-set extensions this build was compiled to use that the processor
/// lacks (checked first thing, before any of them can run), or `None`.
fn missing_cpu_features() -> Option<&'static str> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return Some("AVX2");
        }
        #[cfg(target_feature = "fma")]
        if !std::arch::is_x86_feature_detected!("fma") {
            return Some("FMA");
        }
    }
    None
}

/// The error and those causes its own message does not already spell out (tilth's typed
/// errors include their source's text; a context added here does not).
fn message_chain(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}

fn run_command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { scenario, resume, from, out, overwrite, threads, quiet, stop_at, stop_before } => {
            let pool = thread_pool(threads)?;
            let n = pool.current_num_threads();
            let start = match (scenario, resume, from) {
                (_, Some(c), _) => tilth_run::Start::Resume(c),
                (Some(s), None, Some(c)) => tilth_run::Start::Fork { checkpoint: c, scenario: s },
                (Some(s), None, None) => tilth_run::Start::Scenario(s),
                (None, None, _) => anyhow::bail!("give a scenario file, or --resume CHECKPOINT"),
            };
            if let Some(t) = stop_at {
                anyhow::ensure!(
                    t.is_finite() && t > 0.0,
                    "--stop-at {t}: give the simulated time to stop at, in seconds (a number above 0)"
                );
            }
            let existing =
                if overwrite { tilth_run::Existing::Overwrite } else { tilth_run::Existing::Refuse };
            let stops = run::Stops { at: stop_at, before: stop_before };
            pool.install(|| run::run(start, out, existing, n, quiet, stops))?;
        }
        Command::Check { scenario } => run::check(&scenario)?,
        Command::Report { run, window, section_behind } => {
            if let Some(d) = section_behind {
                anyhow::ensure!(
                    d.is_finite() && d >= 0.0,
                    "--section-behind {d}: give a distance behind the rear gang's centre in metres, 0 or more"
                );
            }
            let window = match window {
                None => None,
                Some(w) => {
                    let v: Vec<f64> = w.split(',').filter_map(|x| x.trim().parse().ok()).collect();
                    anyhow::ensure!(
                        v.len() == 2 && v[0] < v[1],
                        "--window {w}: give the travel from and to in metres, e.g. --window 1.35,1.65"
                    );
                    Some((v[0], v[1]))
                }
            };
            let (_, md) = tilth_run::report::harrow_report(
                &run,
                tilth_run::report::ReportOptions { window, section_behind },
            )?;
            print!("{md}");
        }
        Command::Study { action } => study::main(action)?,
        Command::Bin { action: BinAction::Build { scenario, threads, quiet } } => {
            let pool = thread_pool(threads)?;
            let n = pool.current_num_threads();
            let path = pool.install(|| run::build_bin(&scenario, n, quiet))?;
            println!("{}", path.display());
        }
        Command::Bench { workloads, threads, json, size, steps } => {
            let pool = thread_pool(threads)?;
            let names: Vec<String> = if workloads.is_empty() {
                bench::WORKLOADS.iter().map(|s| s.to_string()).collect()
            } else {
                workloads
            };
            for name in names {
                let opt = bench::Options { size, steps };
                let r = pool.install(|| bench::run(&name, pool.current_num_threads(), opt))?;
                if json {
                    println!("{}", serde_json::to_string(&r)?);
                } else {
                    println!("{}", serde_json::to_string_pretty(&r)?);
                }
            }
        }
    }
    Ok(())
}
