//! `tilth run`, `tilth check` and `tilth bin build` over the run library (tilth-run): the
//! progress bar, Ctrl-C and what is printed. The run directory is described in
//! docs/outputs.md.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use tilth_run::{Existing, Observer, Outcome, RunOptions, Start};
use tilth_scene::StageProgress;

/// The terminal's view of a run: log lines on stderr and a progress bar per stage, unless
/// quiet.
struct Terminal {
    quiet: bool,
    bar: ProgressBar,
}

impl Terminal {
    fn new(quiet: bool) -> Self {
        Self { quiet, bar: ProgressBar::hidden() }
    }
}

impl Observer for Terminal {
    fn line(&mut self, msg: &str) {
        if !self.quiet {
            eprintln!("{msg}");
        }
    }

    fn stage_started(&mut self, name: &str) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(1000);
        bar.set_style(
            ProgressStyle::with_template("{prefix:>10} [{bar:30}] {percent:>3}% {msg} ETA {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(name.to_string());
        self.bar = bar;
    }

    fn progress(&mut self, p: &StageProgress, steps: u64, secs: f64, spheres: usize) {
        let secs = secs.max(1e-9);
        let frac = if p.stage_end > 0.0 { (p.stage_time / p.stage_end).clamp(0.0, 1.0) } else { 0.0 };
        self.bar.set_position((frac * 1000.0) as u64);
        self.bar.set_message(format!(
            "t = {:.4} s, {:.0} steps/s, {:.2e} particle-steps/s{}",
            p.sim_time,
            steps as f64 / secs,
            spheres as f64 * steps as f64 / secs,
            p.ratio_average.map_or(String::new(), |r| format!(", ratio {r:.1e}"))
        ));
    }

    fn stage_ended(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// `tilth check`: parse, validate and build the world without stepping.
pub fn check(path: &Path) -> Result<()> {
    let r = tilth_run::check(path)?;
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    // stdout may be a closed pipe (`| head`): that is not an error worth a panic
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{}: ok — {} spheres, {} walls ({} tool(s)), {} materials, {} stages; timestep {:.3e} s, planned {:.4} s simulated",
        path.display(),
        r.spheres,
        r.walls,
        r.tools,
        r.materials,
        r.stages,
        r.timestep_s,
        r.planned_s
    );
    if let Some(e) = &r.expected_runtime {
        let _ = writeln!(out, "{e}");
    }
    Ok(())
}

/// Where `tilth run` stops early, with a checkpoint: at a simulated time, before a stage.
pub struct Stops {
    pub at: Option<f64>,
    pub before: Option<String>,
}

/// `tilth run`: Ctrl-C asks the run to stop; it then checkpoints and exits cleanly.
pub fn run(
    start: Start,
    out: Option<PathBuf>,
    existing: Existing,
    threads: usize,
    quiet: bool,
    stops: Stops,
) -> Result<PathBuf> {
    let opts = RunOptions {
        out,
        stop_at: stops.at,
        stop_before: stops.before,
        existing,
        ..RunOptions::new(threads)
    };
    let stop = opts.stop.clone();
    let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    let outcome = tilth_run::run(start, opts, &mut Terminal::new(quiet))?;
    Ok(match outcome {
        Outcome::Finished { dir, .. } | Outcome::Stopped { dir, .. } => dir,
    })
}

/// `tilth bin build`: run the bin stages and save the bin (replacing a saved one).
pub fn build_bin(path: &Path, threads: usize, quiet: bool) -> Result<PathBuf> {
    Ok(tilth_run::build_bin(path, threads, &mut Terminal::new(quiet))?)
}
