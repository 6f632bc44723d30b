//! `tilth study …`: many runs of one scenario (crates/tilth-study), each case run by the
//! run library (`tilth_study::Simulator`): locally (`--jobs`), as a Slurm job array, or as an MPI task farm
//! (feature `mpi`).

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use std::path::{Path, PathBuf};
use tilth_study::{cases, results, Simulator, Study};

#[derive(Subcommand)]
pub enum StudyAction {
    /// Run the study's cases that are not done (finished cases are kept), then collect.
    Run {
        study: PathBuf,
        /// Cases run side by side (default 1).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Threads in all (default: all cores), shared out as max(1, threads / jobs) per case.
        #[arg(long)]
        threads: Option<usize>,
        /// List the cases and their overrides and check every case's scenario; run nothing.
        #[arg(long)]
        dry_run: bool,
        /// MPI task farm: rank 0 hands out cases, the other ranks run them
        /// (`mpirun -np N tilth study run STUDY --mpi`; needs the `mpi` feature).
        #[arg(long)]
        mpi: bool,
    },
    /// Run one case (a Slurm array task): `--case K`, 0-based.
    RunCase {
        study: PathBuf,
        #[arg(long)]
        case: usize,
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Write a Slurm job-array script (one task per case) and the manifest.
    EmitSlurm {
        study: PathBuf,
        /// Cores per case (default 4).
        #[arg(long, default_value_t = 4)]
        cpus_per_task: usize,
        /// Wall-time limit per task, e.g. 02:00:00.
        #[arg(long)]
        time: Option<String>,
        #[arg(long)]
        partition: Option<String>,
        /// Memory per task, e.g. 8G.
        #[arg(long)]
        mem: Option<String>,
    },
    /// Gather the cases' outputs into results.csv and results.json.
    Collect { study: PathBuf },
    /// Fit and analyse as the study's [[analysis]] sections say; write study_report.md.
    Analyse {
        study: PathBuf,
        /// Also simulate each inverse solution's chosen root and report its RE (Eq. 3.1).
        #[arg(long)]
        confirm: bool,
        #[arg(long)]
        threads: Option<usize>,
    },
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Ctrl-C ends the study at once; finished cases are kept, running ones resume from their
/// checkpoints on the next run. (Set before any case: a run's own handler is per process.)
fn ctrl_c_ends_the_study() {
    let _ = ctrlc::set_handler(|| {
        eprintln!("\ninterrupted: finished cases are kept; run the study again to continue");
        std::process::exit(130);
    });
}

fn log(msg: &str) {
    eprintln!("{msg}");
}

fn load(path: &Path) -> Result<(Study, Vec<cases::CasePlan>)> {
    let study = Study::load(path)?;
    let plans = cases::plan(&study)?;
    Ok((study, plans))
}

fn collect_and_say(study: &Study, plans: &[cases::CasePlan]) -> Result<()> {
    let r = results::collect(study, plans)?;
    let done = r.rows.iter().filter(|r| r.status == tilth_study::Status::Done).count();
    for m in &r.missing {
        eprintln!("warning: {m}");
    }
    println!(
        "{}: {done} of {} cases done; results in {}",
        study.name,
        r.rows.len(),
        study.out_dir().join("results.csv").display()
    );
    Ok(())
}

pub fn main(action: StudyAction) -> Result<()> {
    match action {
        StudyAction::Run { study, jobs, threads, dry_run, mpi } => {
            let (st, plans) = load(&study)?;
            if dry_run {
                return dry(&st, &plans);
            }
            if mpi {
                return run_mpi(&st, &plans, threads);
            }
            anyhow::ensure!(jobs >= 1, "--jobs must be at least 1");
            let total = crate::checked_threads(threads)?.unwrap_or_else(cores);
            let per = (total / jobs).max(1);
            ctrl_c_ends_the_study();
            log(&format!(
                "study {}: {} cases, {jobs} at a time with {per} thread(s) each → {}",
                st.name,
                plans.len(),
                st.out_dir().display()
            ));
            let t0 = std::time::Instant::now();
            let s = cases::run_local(&st, &plans, jobs, per, &Simulator, &log)?;
            log(&format!(
                "ran {} case(s) in {:.1} s ({} kept from before)",
                s.ran,
                t0.elapsed().as_secs_f64(),
                s.skipped
            ));
            collect_and_say(&st, &plans)?;
            if !s.failed.is_empty() {
                let list: Vec<String> = s.failed.iter().map(|(k, e)| format!("case {k}: {e}")).collect();
                bail!(
                    "{} case(s) failed (see their log.txt and status.json):\n{}",
                    s.failed.len(),
                    list.join("\n")
                );
            }
        }
        StudyAction::RunCase { study, case, threads } => {
            let (st, plans) = load(&study)?;
            let Some(p) = plans.get(case) else {
                bail!(
                    "{}: --case {case}: the study has {} cases (0 to {})",
                    study.display(),
                    plans.len(),
                    plans.len().saturating_sub(1)
                );
            };
            let t = crate::checked_threads(threads)?.unwrap_or_else(cores);
            cases::check_fork(&st, &plans)?;
            let (s, ran) = cases::run_case(&st, p, t, &Simulator)?;
            match (s.status, ran) {
                (tilth_study::Status::Done, false) => println!("case {case}: already done"),
                (tilth_study::Status::Done, true) => {
                    println!("case {case}: done in {:.1} s", s.wall_time_s.unwrap_or(0.0))
                }
                (other, _) => bail!(
                    "case {case}: {}: {}",
                    format!("{other:?}").to_lowercase(),
                    s.error.unwrap_or_default()
                ),
            }
        }
        StudyAction::EmitSlurm { study, cpus_per_task, time, partition, mem } => {
            anyhow::ensure!(cpus_per_task >= 1, "--cpus-per-task must be at least 1");
            let (st, plans) = load(&study)?;
            cases::prepare(&st, &plans)?;
            if let Some(stage) = &st.fork_before {
                cases::check_fork(&st, &plans)?;
                let ready = std::fs::read_to_string(cases::fork_dir(&st).join("scenario.toml"))
                    .is_ok_and(|t| cases::fork_ready(&st, &t).is_some());
                anyhow::ensure!(
                    ready,
                    "{}: every case starts from the study's fork (the stages before '{stage}'), which is not made yet: \
                     make it first with `tilth study run-case {} --case 0` (it makes {} and runs case 0), so the \
                     array's tasks do not each make it at once",
                    study.display(),
                    study.display(),
                    cases::fork_dir(&st).display()
                );
            }
            let exe = std::env::current_exe().context("cannot find the tilth executable")?;
            let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
            let opts = tilth_study::slurm::SlurmOptions {
                exe: abs(&exe).display().to_string(),
                cpus_per_task,
                time,
                partition,
                mem,
                workdir: abs(&std::env::current_dir()?).display().to_string(),
            };
            let text = tilth_study::slurm::script(&st, &abs(&study), plans.len(), &opts);
            let out = st.out_dir();
            std::fs::create_dir_all(out.join("slurm"))?;
            let path = out.join("slurm.sh");
            tilth_study::write_atomic(&path, text.as_bytes())?;
            println!("{}", path.display());
            eprintln!(
                "submit with: sbatch {}  (then: tilth study collect {})",
                path.display(),
                study.display()
            );
        }
        StudyAction::Collect { study } => {
            let (st, plans) = load(&study)?;
            collect_and_say(&st, &plans)?;
        }
        StudyAction::Analyse { study, confirm, threads } => {
            let (st, plans) = load(&study)?;
            let res = results::collect(&st, &plans)?;
            let t = crate::checked_threads(threads)?.unwrap_or_else(cores);
            if confirm {
                ctrl_c_ends_the_study();
            }
            let sim: &tilth_study::cases::Runner = &Simulator;
            let a = tilth_study::analysis::run(&st, &res, confirm.then_some((sim, t)))?;
            for n in &a.notes {
                eprintln!("note: {n}");
            }
            let path = tilth_study::report::write(&st, &res, &a)?;
            println!("{}", path.display());
        }
    }
    Ok(())
}

/// `--dry-run`: every case with its overrides, and every case scenario checked.
fn dry(st: &Study, plans: &[cases::CasePlan]) -> Result<()> {
    println!(
        "study {} ({}): {} cases from {}",
        st.name,
        st.file.display(),
        plans.len(),
        st.scenario.display()
    );
    for p in plans {
        let state = if cases::is_done(p) { "done" } else { "to run" };
        println!("{} [{state}]: {}", p.dir.display(), cases::describe_values(st, &p.values));
        for (k, v) in &p.overrides {
            println!("    {k} = {v}");
        }
    }
    cases::validate(plans)?;
    cases::check_fork(st, plans)?;
    println!("all {} case scenarios load", plans.len());
    if let Some(stage) = &st.fork_before {
        println!(
            "every case starts from one run of the stages before '{stage}' ({})",
            cases::fork_dir(st).display()
        );
    }
    Ok(())
}

#[cfg(not(feature = "mpi"))]
fn run_mpi(_: &Study, _: &[cases::CasePlan], _: Option<usize>) -> Result<()> {
    bail!(
        "this tilth was built without MPI; rebuild with `cargo build --release -p tilth-cli --features mpi` \
         (Debian: apt-get install libopenmpi-dev libclang-dev) and start it with mpirun"
    )
}

/// The MPI task farm: rank 0 prepares the cases, then answers each worker's request with
/// the next case index (or the end); workers run cases and write only their case folders;
/// rank 0 collects at the end. With one rank, rank 0 runs every case itself.
#[cfg(feature = "mpi")]
fn run_mpi(st: &Study, plans: &[cases::CasePlan], threads: Option<usize>) -> Result<()> {
    use mpi::traits::*;
    const REQUEST: i32 = 1;
    const WORK: i32 = 2;
    let universe = mpi::initialize().context("MPI did not start (run under mpirun)")?;
    let world = universe.world();
    let rank = world.rank();
    let size = world.size();
    let per = crate::checked_threads(threads)?.unwrap_or_else(|| (cores() / size.max(1) as usize).max(1));
    if rank == 0 {
        cases::prepare(st, plans)?;
        // a forked study's shared run, once, before any worker starts a case from it
        if let (Some(_), Some(p)) = (&st.fork_before, plans.iter().find(|p| !cases::is_done(p))) {
            cases::check_fork(st, plans)?;
            cases::ensure_fork(st, p, per, &Simulator)?;
        }
    }
    world.barrier();
    let mut failed = 0u64;
    if size == 1 {
        let s = cases::run_local(st, plans, 1, per, &Simulator, &log)?;
        failed = s.failed.len() as u64;
    } else if rank == 0 {
        let todo: Vec<i64> = plans.iter().filter(|p| !cases::is_done(p)).map(|p| p.index as i64).collect();
        log(&format!("study {}: {} case(s) to run on {} worker rank(s)", st.name, todo.len(), size - 1));
        let mut next = 0usize;
        let mut stopped = 0;
        while stopped < size - 1 {
            // a request carries the worker's previous result: 0 ok/none, 1 failed
            let (prev, status) = world.any_process().receive_with_tag::<u64>(REQUEST);
            failed += prev;
            let job: i64 = if next < todo.len() {
                next += 1;
                todo[next - 1]
            } else {
                stopped += 1;
                -1
            };
            world.process_at_rank(status.source_rank()).send_with_tag(&job, WORK);
        }
        cases::write_manifest(st, plans)?;
    } else {
        let mut prev = 0u64;
        loop {
            world.process_at_rank(0).send_with_tag(&prev, REQUEST);
            let (job, _) = world.process_at_rank(0).receive_with_tag::<i64>(WORK);
            if job < 0 {
                break;
            }
            let p = &plans[job as usize];
            log(&format!("rank {rank}: case {} started: {}", p.index, cases::describe_values(st, &p.values)));
            // never leave the loop on an error: rank 0 waits for every worker's request
            match cases::run_case(st, p, per, &Simulator) {
                Ok((s, _)) => {
                    prev = u64::from(s.status != tilth_study::Status::Done);
                    log(&format!(
                        "rank {rank}: case {} {}{}",
                        p.index,
                        format!("{:?}", s.status).to_lowercase(),
                        s.error.map_or(String::new(), |e| format!(": {e}"))
                    ));
                }
                Err(e) => {
                    prev = 1;
                    log(&format!("rank {rank}: case {}: {e}", p.index));
                }
            }
        }
    }
    world.barrier();
    if rank == 0 {
        collect_and_say(st, plans)?;
        if failed > 0 {
            bail!("{failed} case(s) failed (see their status.json)");
        }
    }
    Ok(())
}
