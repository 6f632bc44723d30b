//! `tilth`: the command line over the tilth crates.

mod bench;
mod run;
mod study;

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
        /// Run directory (default: runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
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
    },
    /// Validate a scenario (and build its world) without running it.
    Check { scenario: PathBuf },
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

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n > 0, "--threads must be at least 1");
        b = b.num_threads(n);
    }
    b.build().context("could not start the thread pool")
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scenario, resume, out, threads, quiet, stop_at } => {
            let pool = thread_pool(threads)?;
            let n = pool.current_num_threads();
            let start = match (scenario, resume) {
                (_, Some(c)) => tilth_run::Start::Resume(c),
                (Some(s), None) => tilth_run::Start::Scenario(s),
                (None, None) => anyhow::bail!("give a scenario file, or --resume CHECKPOINT"),
            };
            pool.install(|| run::run(start, out, n, quiet, stop_at))?;
        }
        Command::Check { scenario } => run::check(&scenario)?,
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
