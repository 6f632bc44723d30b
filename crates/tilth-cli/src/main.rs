//! `tilth`: the command line over the tilth crates.

mod bench;
mod run;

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
        scenario: PathBuf,
        /// Run directory (default: runs/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar or log lines on the terminal.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scenario (and build its world) without running it.
    Check { scenario: PathBuf },
    /// Run fixed benchmark workloads; prints one JSON object per workload.
    Bench {
        /// Workload(s) to run (default: all): granular, bonded.
        #[arg(long = "workload")]
        workloads: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print compact JSON lines (default: pretty JSON).
        #[arg(long)]
        json: bool,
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
        Command::Run { scenario, out, threads, quiet } => {
            let pool = thread_pool(threads)?;
            let n = pool.current_num_threads();
            pool.install(|| run::run(&scenario, out, n, quiet))?;
        }
        Command::Check { scenario } => run::check(&scenario)?,
        Command::Bench { workloads, threads, json } => {
            let pool = thread_pool(threads)?;
            let names: Vec<String> = if workloads.is_empty() {
                bench::WORKLOADS.iter().map(|s| s.to_string()).collect()
            } else {
                workloads
            };
            for name in names {
                let r = pool.install(|| bench::run(&name, pool.current_num_threads()))?;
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
