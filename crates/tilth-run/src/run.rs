//! A run: a scenario in, a run directory out (see docs/outputs.md for its files).
//!
//! A run starts in one of three ways ([`Mode`]): fresh, from a saved soil bin (its bin
//! stages skipped), or resumed from a checkpoint (inside a stage or at a stage boundary).
//! Then every stage steps with the probes watching; a stop request or `stop_at` ends it
//! with a checkpoint; the end writes the summary.

use crate::checkpoint::{self, Header};
use crate::error::{io, Result, RunError};
use crate::log::{Log, Observer};
use crate::probe::{self, At, Probe, Section, Setup};
use crate::summary::{BondSummary, Summary, WallSummary};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tilth_engine::World;
use tilth_scene::{Scenario, StageProgress, StageReport, StageResume};

/// What to run: a scenario file, or a checkpoint to continue.
#[derive(Clone, Debug)]
pub enum Start {
    Scenario(PathBuf),
    Resume(PathBuf),
    /// Start `scenario` from `checkpoint`, another scenario's run stopped when a stage was
    /// about to begin (`--stop-before`): the stages before it are not run again, so a sweep
    /// over settings of the later stages starts every case from the very same bed. Refused
    /// unless both scenarios agree on everything those stages depend on
    /// ([`Scenario::fork_key`]).
    Fork {
        checkpoint: PathBuf,
        scenario: PathBuf,
    },
}

/// How a run is carried out.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Run directory (default: `runs/<scenario name>`, or the checkpoint's folder).
    pub out: Option<PathBuf>,
    /// Threads of the pool the run is called in (for the log, the summary and notes).
    pub threads: usize,
    /// Stop (with a checkpoint) once this much time is simulated [s].
    pub stop_at: Option<f64>,
    /// Stop (with the stage-boundary checkpoint) when this stage is about to begin: a
    /// state to continue from with other settings for the remaining stages (a sweep
    /// forked from one settled or inserted bed).
    pub stop_before: Option<String>,
    /// Set by the caller (e.g. on Ctrl-C) to stop with a checkpoint at the next report.
    pub stop: Arc<AtomicBool>,
    /// What to do with a run directory that already holds files.
    pub existing: Existing,
}

impl RunOptions {
    pub fn new(threads: usize) -> Self {
        Self {
            out: None,
            threads,
            stop_at: None,
            stop_before: None,
            stop: Arc::new(AtomicBool::new(false)),
            existing: Existing::Refuse,
        }
    }
}

/// A fresh run (or a run resumed into a folder other than its checkpoint's) and a run
/// directory that already holds files: results of two runs must never mix in one folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Stop with an error before anything is written (the default for a folder given with
    /// `--out`; tilth's own `runs/<name>` always takes the latest run, as `Overwrite`).
    Refuse,
    /// Clear it first (`tilth run --overwrite`) — only if it is a previous run's folder
    /// (it has a `log.txt` or `resolved_scenario.json`); a folder of other files is never
    /// cleared.
    Overwrite,
    /// The caller owns the folder and its other files (a study's case folder, with the
    /// case's scenario and status): write into it as it is.
    Managed,
}

/// Files every run folder holds from its start: their presence marks a previous run.
const RUN_MARKERS: [&str; 2] = ["log.txt", "resolved_scenario.json"];

/// Makes `dir` ready to take a new run's outputs (see [`Existing`]); `true` when a previous
/// run was cleared out of it.
fn claim_dir(dir: &Path, existing: Existing) -> Result<bool> {
    let occupied = std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some());
    if occupied {
        let previous_run = RUN_MARKERS.iter().any(|m| dir.join(m).exists());
        match existing {
            Existing::Managed => {}
            Existing::Refuse => return Err(RunError::DirInUse { path: dir.to_path_buf(), previous_run }),
            Existing::Overwrite if !previous_run => {
                return Err(RunError::DirNotARun { path: dir.to_path_buf() })
            }
            Existing::Overwrite => std::fs::remove_dir_all(dir).map_err(io(dir))?,
        }
    }
    std::fs::create_dir_all(dir).map_err(|error| RunError::Io {
        path: dir.to_path_buf(),
        error: std::io::Error::new(error.kind(), format!("cannot create the run directory: {error}")),
    })?;
    Ok(occupied && existing == Existing::Overwrite)
}

/// `a` and `b` name the same existing folder.
fn same_dir(a: &Path, b: &Path) -> bool {
    matches!((std::fs::canonicalize(a), std::fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
}

/// How the world of a run came to be.
#[derive(Clone, Debug)]
pub enum Mode {
    /// Built from the scenario; `unusable_bin` says why a saved bin could not be used.
    Fresh { unusable_bin: Option<String> },
    /// The saved soil bin at `bin`, its stages skipped.
    FromBin { bin: PathBuf },
    /// Continued from `checkpoint`; `stage` is where the stage in progress began (`None`
    /// at a stage boundary: the next stage runs from its start).
    Resumed { checkpoint: PathBuf, header: Box<Header>, stage: Option<StageResume> },
}

/// How a run ended.
#[derive(Debug)]
pub enum Outcome {
    /// All stages ran; `summary.json` is written.
    Finished { dir: PathBuf, summary: Box<Summary> },
    /// Stopped on request or at `stop_at`; continue from `checkpoint`.
    Stopped { dir: PathBuf, checkpoint: PathBuf },
}

impl Outcome {
    pub fn dir(&self) -> &Path {
        match self {
            Outcome::Finished { dir, .. } | Outcome::Stopped { dir, .. } => dir,
        }
    }
}

/// A run ready to step: scenario, world, directory and start mode.
pub struct Run {
    sc: Scenario,
    world: World,
    dir: PathBuf,
    mode: Mode,
    first_stage: usize,
    opts: RunOptions,
    started: Instant,
    /// A previous run's outputs were cleared out of `dir` for this one.
    replaced_previous: bool,
    /// The sanity checks' warnings (logged at the start, listed in the summary).
    warnings: Vec<String>,
    /// Started from another scenario's checkpoint ([`Start::Fork`]), not this run's own.
    forked: bool,
}

/// Runs `start` to its end (or until stopped): [`Run::open`] then [`Run::execute`].
pub fn run(start: Start, opts: RunOptions, obs: &mut dyn Observer) -> Result<Outcome> {
    Run::open(start, opts)?.execute(obs)
}

/// Runs `f` in a pool of `threads` threads (a run's results do not depend on the count).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> Result<R> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    Ok(pool.install(f))
}

/// The folder of a run that starts `sc` afresh (or from another scenario's checkpoint),
/// claimed and holding the scenario files; whether a previous run's outputs were cleared.
/// tilth's own folder runs/<name> takes the scenario's latest run: a rerun replaces the
/// previous one there (and says so); a folder given with --out is the user's.
fn claim_run_dir(opts: &RunOptions, sc: &Scenario) -> Result<(PathBuf, bool)> {
    let (dir, existing) = match &opts.out {
        Some(d) => (d.clone(), opts.existing),
        None => (PathBuf::from("runs").join(&sc.simulation.name), Existing::Overwrite),
    };
    let replaced_previous = claim_dir(&dir, existing)?;
    write_scenario_files(&dir, sc)?;
    Ok((dir, replaced_previous))
}

fn write_scenario_files(dir: &Path, sc: &Scenario) -> Result<()> {
    let p = dir.join("scenario.toml");
    std::fs::write(&p, &sc.text).map_err(io(&p))?;
    let p = dir.join("resolved_scenario.json");
    std::fs::write(&p, serde_json::to_string_pretty(sc).expect("a scenario serialises")).map_err(io(&p))
}

impl Run {
    /// Loads the scenario (or checkpoint), prepares the run directory and the world.
    pub fn open(start: Start, opts: RunOptions) -> Result<Run> {
        let started = Instant::now();
        match start {
            Start::Scenario(path) => Self::fresh(&path, opts, started),
            Start::Resume(ckpt) => Self::resume(ckpt, opts, started),
            Start::Fork { checkpoint, scenario } => Self::fork(checkpoint, &scenario, opts, started),
        }
    }

    fn fork(ckpt: PathBuf, path: &Path, opts: RunOptions, started: Instant) -> Result<Run> {
        let (mut h, state) = checkpoint::read(&ckpt)?;
        let from =
            tilth_scene::parse(&h.scenario_text, &h.scenario_path).map_err(|e| relative_hint(e, &h))?;
        let sc = tilth_scene::load(path)?;
        let n = h.stage;
        let refuse =
            |why: String| RunError::Invalid(format!("{} from {}: {why}", path.display(), ckpt.display()));
        if h.stage_started || n >= from.stages.len() {
            return Err(refuse(format!(
                "the checkpoint was taken {}; a run starts from another scenario's checkpoint only at a stage \
                 boundary (tilth run SCENARIO --stop-before STAGE writes one)",
                if n >= from.stages.len() { "at the end of its run".to_string() } else {
                    format!("inside stage '{}'", from.stages[n].name)
                }
            )));
        }
        if n >= sc.stages.len() {
            return Err(refuse(format!(
                "the scenario has {} stage(s), the checkpoint is at stage {}: nothing is left to run",
                sc.stages.len(),
                n + 1
            )));
        }
        if from.fork_key(n) != sc.fork_key(n) {
            let names: Vec<&str> = from.stages[..n].iter().map(|s| s.name.as_str()).collect();
            return Err(refuse(format!(
                "the scenarios differ in what the stages before '{}' ({}) depend on; only the later stages, the \
                 tools' motion in them, the outputs, the name and (while no bonds exist) the bond parameters may differ",
                from.stages[n].name,
                names.join(", ")
            )));
        }
        let (dir, replaced_previous) = claim_run_dir(&opts, &sc)?;
        let mut world = tilth_scene::build_world(&sc)?;
        world.restore_state(&state).map_err(|error| RunError::State {
            what: format!("cannot start from {}", ckpt.display()),
            error,
        })?;
        // from here on the run is this scenario's: its checkpoints carry its text
        h.scenario_text = sc.text.clone();
        h.scenario_path = sc.source_path.clone();
        let mode = Mode::Resumed { checkpoint: ckpt, header: Box::new(h), stage: None };
        Ok(Run {
            sc,
            world,
            dir,
            mode,
            first_stage: n,
            opts,
            started,
            replaced_previous,
            warnings: Vec::new(),
            forked: true,
        })
    }

    fn fresh(path: &Path, opts: RunOptions, started: Instant) -> Result<Run> {
        let sc = tilth_scene::load(path)?;
        let (dir, replaced_previous) = claim_run_dir(&opts, &sc)?;
        let world = tilth_scene::build_world(&sc).map_err(RunError::from).and_then(|mut w| {
            w.prepare()?;
            Ok(w)
        });
        let world = world.and_then(|w| {
            let warnings = crate::sanity::refuse_errors(&sc, &w)?;
            Ok((w, warnings))
        });
        let (mut world, warnings) =
            world.inspect_err(|e| Summary::write_failed(&dir, &sc.simulation.name, e))?;
        let mut mode = Mode::Fresh { unusable_bin: None };
        let mut first_stage = 0;
        if let Some(bin) = crate::bin::bin_path(&sc).filter(|b| b.exists()) {
            // a bin from another tilth version (or a damaged one) is rebuilt, not fatal
            match crate::bin::restore_bin(&mut world, &sc, &bin) {
                Ok(()) => {
                    first_stage = sc.bin_stages();
                    mode = Mode::FromBin { bin };
                }
                Err(e) => {
                    mode = Mode::Fresh {
                        unusable_bin: Some(format!(
                            "the saved soil bin {} cannot be used ({e}): building the bin afresh; \
                             it replaces the file when done",
                            bin.display()
                        )),
                    }
                }
            }
        }
        Ok(Run {
            sc,
            world,
            dir,
            mode,
            first_stage,
            opts,
            started,
            replaced_previous,
            warnings,
            forked: false,
        })
    }

    fn resume(ckpt: PathBuf, opts: RunOptions, started: Instant) -> Result<Run> {
        let (h, state) = checkpoint::read(&ckpt)?;
        let sc = tilth_scene::parse(&h.scenario_text, &h.scenario_path).map_err(|e| relative_hint(e, &h))?;
        let home = ckpt.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let dir = opts.out.clone().unwrap_or_else(|| home.clone());
        let replaced_previous = if same_dir(&dir, &home) {
            false
        } else {
            // continuing elsewhere starts a new folder; it must not be another run's
            claim_dir(&dir, opts.existing)?
        };
        let mut world = tilth_scene::build_world(&sc)?;
        world.restore_state(&state).map_err(|error| RunError::State {
            what: format!("cannot resume from {}", ckpt.display()),
            error,
        })?;
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        if !dir.join("scenario.toml").exists() {
            // resuming into a new directory: its outputs start there
            write_scenario_files(&dir, &sc)?;
        }
        let stage = h
            .stage_started
            .then_some(StageResume { start_time: h.stage_start_time, start_steps: h.stage_start_steps });
        let first_stage = h.stage;
        let mode = Mode::Resumed { checkpoint: ckpt, header: Box::new(h), stage };
        Ok(Run {
            sc,
            world,
            dir,
            mode,
            first_stage,
            opts,
            started,
            replaced_previous,
            warnings: Vec::new(),
            forked: false,
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.sc
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    /// The first lines of `log.txt`: where the run starts, the world, the estimate.
    fn intro(&self, log: &mut Log, obs: &mut dyn Observer) -> Result<()> {
        let (sc, world) = (&self.sc, &self.world);
        if self.replaced_previous {
            log.line(obs, &format!("replacing the previous run in {}", self.dir.display()))?;
        }
        for w in &self.warnings {
            log.line(obs, &format!("warning: {w}"))?;
        }
        match &self.mode {
            Mode::Resumed { checkpoint, stage, .. } => {
                return log.line(
                    obs,
                    &format!(
                        "{} {} at t = {:.6} s (stage {} of {}{})",
                        if self.forked {
                            "started from another scenario's checkpoint"
                        } else {
                            "resumed from"
                        },
                        checkpoint.display(),
                        world.time,
                        self.first_stage + 1,
                        sc.stages.len(),
                        stage.map_or(", from its start".to_string(), |r| format!(
                            ", begun at t = {:.6} s",
                            r.start_time
                        ))
                    ),
                );
            }
            Mode::FromBin { bin } => log.line(
                obs,
                &format!(
                    "reusing the saved soil bin {} ({} bin stage(s) skipped; delete the file to rebuild it)",
                    bin.display(),
                    sc.bin_stages()
                ),
            )?,
            Mode::Fresh { unusable_bin: Some(note) } => log.line(obs, note)?,
            Mode::Fresh { unusable_bin: None } => {}
        }
        let crit = tilth_engine::integrate::critical_timestep(world);
        log.line(
            obs,
            &format!(
                "tilth {} — scenario {} → {}",
                env!("CARGO_PKG_VERSION"),
                sc.source_path,
                self.dir.display()
            ),
        )?;
        log.line(
            obs,
            &format!(
                "{} spheres, {} walls, {} tool(s), {} threads, seed {}; timestep {:.4e} s ({}; critical √(m/k) estimate {:.4e} s)",
                world.spheres.len(),
                world.walls.len(),
                sc.tools.len(),
                self.opts.threads,
                sc.simulation.seed,
                world.dt,
                match sc.simulation.timestep {
                    tilth_scene::TimestepDef::Auto { safety } => format!("auto, safety factor {safety}"),
                    tilth_scene::TimestepDef::Fixed { .. } => "fixed".to_string(),
                },
                crit.dt
            ),
        )?;
        if let Mode::Fresh { .. } = self.mode {
            // a second, throw-away world measures this machine's speed for the estimate
            let mut probe = tilth_scene::build_world(sc)?;
            probe.prepare()?;
            if let Some(e) = crate::estimate::expected_runtime(sc, &mut probe)? {
                log.line(obs, &e)?;
            }
        }
        Ok(())
    }

    /// Steps every stage with the probes watching, then writes the summary. A run that
    /// fails leaves a `summary.json` saying so ([`Summary::write_failed`]).
    pub fn execute(mut self, obs: &mut dyn Observer) -> Result<Outcome> {
        let outcome = self.step_stages(obs);
        if let Err(e) = &outcome {
            Summary::write_failed(&self.dir, &self.sc.simulation.name, e);
        }
        outcome
    }

    fn step_stages(&mut self, obs: &mut dyn Observer) -> Result<Outcome> {
        let mut log = Log::open(&self.dir.join("log.txt"), matches!(self.mode, Mode::Resumed { .. }))?;
        self.intro(&mut log, obs)?;
        let header = match &self.mode {
            Mode::Resumed { header, .. } => Some(header.as_ref()),
            _ => None,
        };
        let setup = Setup { sc: &self.sc, dir: &self.dir, world: &self.world, resumed: header };
        let mut probes = probe::standard(&setup)?;
        let stop_before = self.stop_before_stage()?;
        let mut reports = Vec::new();
        for k in self.first_stage..self.sc.stages.len() {
            let resume = match &self.mode {
                Mode::Resumed { stage, .. } if k == self.first_stage => *stage,
                _ => None,
            };
            if stop_before == Some(k) && resume.is_none() {
                let ckpt =
                    Checkpointer { path: self.checkpoint_path(), sc: &self.sc, threads: self.opts.threads };
                let here = StageResume { start_time: self.world.time, start_steps: self.world.steps };
                ckpt.write(&self.world, &mut probes, k, here, false)?;
                log.line(
                    obs,
                    &format!(
                        "stopped before stage '{}' at t = {:.6} s: checkpoint written; continue with\n  tilth run --resume {}",
                        self.sc.stages[k].name,
                        self.world.time,
                        self.checkpoint_path().display()
                    ),
                )?;
                return Ok(Outcome::Stopped { dir: self.dir.clone(), checkpoint: self.checkpoint_path() });
            }
            match self.stage(k, resume, &mut probes, &mut log, obs)? {
                Some(report) => reports.push(report),
                None => {
                    return Ok(Outcome::Stopped { dir: self.dir.clone(), checkpoint: self.checkpoint_path() })
                }
            }
        }
        let summary = self.finish(reports, &mut probes, &mut log, obs)?;
        Ok(Outcome::Finished { dir: self.dir.clone(), summary: Box::new(summary) })
    }

    /// The index of the `stop_before` stage, checked: it must exist and not have begun.
    fn stop_before_stage(&self) -> Result<Option<usize>> {
        let Some(name) = &self.opts.stop_before else { return Ok(None) };
        let names: Vec<&str> = self.sc.stages.iter().map(|s| s.name.as_str()).collect();
        let Some(k) = names.iter().position(|n| n == name) else {
            return Err(RunError::Invalid(format!(
                "--stop-before {name}: no such stage (stages: {})",
                names.join(", ")
            )));
        };
        let begun = match &self.mode {
            Mode::Resumed { stage, .. } => k < self.first_stage || (k == self.first_stage && stage.is_some()),
            _ => k < self.first_stage,
        };
        if begun {
            return Err(RunError::Invalid(format!(
                "--stop-before {name}: that stage has already begun in this run (it is stage {} of {}; the run starts at stage {}{})",
                k + 1,
                names.len(),
                self.first_stage + 1,
                if matches!(self.mode, Mode::FromBin { .. }) { ", after the saved bin's stages" } else { "" }
            )));
        }
        Ok(Some(k))
    }

    fn checkpoint_path(&self) -> PathBuf {
        self.dir.join("checkpoint.tcp")
    }

    /// Runs stage `k` (continuing it when `resume` says where it began). `None`: stopped,
    /// with a checkpoint written.
    fn stage(
        &mut self,
        k: usize,
        resume: Option<StageResume>,
        probes: &mut [Box<dyn Probe>],
        log: &mut Log,
        obs: &mut dyn Observer,
    ) -> Result<Option<StageReport>> {
        let name = self.sc.stages[k].name.clone();
        if resume.is_none() {
            for p in probes.iter_mut() {
                p.stage_begins(&self.world, k)?;
            }
        }
        obs.stage_started(&name);
        let t0 = Instant::now();
        let steps0 = self.world.steps;
        let (timings0, rebuilds0) =
            (self.world.timings, (self.world.rebuilds(), self.world.capsule_list_rebuilds()));
        let ckpt = Checkpointer { path: self.checkpoint_path(), sc: &self.sc, threads: self.opts.threads };
        let (stop, stop_at) = (self.opts.stop.clone(), self.opts.stop_at);
        let mut last_ratio = None;
        let mut probe_err: Option<RunError> = None;
        let mut stage_start = resume;
        let report = tilth_scene::run_stage_with(
            &mut self.world,
            &self.sc,
            k,
            resume,
            &mut |p: &StageProgress, w: &World| {
                let start = *stage_start.get_or_insert(StageResume {
                    start_time: w.time - p.stage_time,
                    start_steps: w.steps - p.steps,
                });
                last_ratio = p.ratio_average.or(last_ratio);
                let at =
                    At { world: w, stage: k, stage_name: &p.stage_name, ratio: last_ratio, steps: p.steps };
                if let Err(e) = sample_all(probes, &at, &ckpt, start) {
                    probe_err.get_or_insert(e);
                    return false;
                }
                obs.progress(p, w.steps - steps0, t0.elapsed().as_secs_f64(), w.spheres.len());
                !stop.load(Ordering::SeqCst) && stop_at.is_none_or(|t| w.time < t)
            },
        );
        obs.stage_ended();
        let report = match report {
            Ok(r) => r,
            Err(error) => {
                log.line(obs, &format!("stage '{name}' failed: {error}"))?;
                return Err(RunError::Stage { stage: name, error });
            }
        };
        if let Some(e) = probe_err {
            return Err(RunError::Outputs(Box::new(e)));
        }
        for p in probes.iter_mut() {
            p.flush()?;
        }
        if report.interrupted {
            log.line(obs, &phase_line(&name, &self.world, timings0, rebuilds0))?;
            let start = stage_start.expect("the stage reported progress");
            ckpt.write(&self.world, probes, k, start, true)?;
            log.line(
                obs,
                &format!(
                    "stopped at t = {:.6} s in stage '{name}': checkpoint written; continue with\n  tilth run --resume {}",
                    self.world.time,
                    ckpt.path.display()
                ),
            )?;
            return Ok(None);
        }
        for p in probes.iter_mut() {
            p.stage_ends(&self.world, k, &report)?;
        }
        stage_log(log, obs, &report, &self.world, t0.elapsed().as_secs_f64())?;
        log.line(obs, &phase_line(&name, &self.world, timings0, rebuilds0))?;
        for w in &report.warnings {
            log.line(obs, &format!("warning: {w}"))?;
            self.warnings.push(w.clone());
        }
        if k + 1 == self.sc.bin_stages() && !matches!(self.mode, Mode::FromBin { .. }) {
            if let Some(bin) = crate::bin::bin_path(&self.sc) {
                crate::bin::save_bin(&self.world, &self.sc, &bin, self.opts.threads)?;
                log.line(obs, &format!("soil bin saved to {} for reuse", bin.display()))?;
            }
        }
        // a stage boundary is a clean restart point: the next stage begins fresh
        if k + 1 < self.sc.stages.len() {
            let next = StageResume { start_time: self.world.time, start_steps: self.world.steps };
            ckpt.write(&self.world, probes, k + 1, next, false)?;
        }
        Ok(Some(report))
    }

    /// The probes' last words and `summary.json`.
    fn finish(
        &self,
        stages: Vec<StageReport>,
        probes: &mut [Box<dyn Probe>],
        log: &mut Log,
        obs: &mut dyn Observer,
    ) -> Result<Summary> {
        let world = &self.world;
        let mut summary = self.summary_of_world(stages);
        for p in probes.iter_mut() {
            let done = p.finish(world)?;
            for line in &done.lines {
                log.line(obs, line)?;
            }
            match done.section {
                None => {}
                Some(Section::Tools(t)) => summary.tools = t,
                Some(Section::VtkFrames(n)) => summary.vtk_frames = n,
                Some(Section::Residue(r)) => summary.residue = Some(r),
                Some(Section::Other { name, value }) => {
                    summary.sections.insert(name, value);
                }
            }
        }
        if summary.shell_crossings > 0 {
            log.line(obs, &shell_warning(summary.shell_crossings))?;
        }
        let wall_time = self.started.elapsed().as_secs_f64();
        let total_steps: u64 = summary.stages.iter().map(|r| r.steps).sum();
        summary.wall_time_s = wall_time;
        summary.particle_steps_per_s = world.spheres.len() as f64 * total_steps as f64 / wall_time;
        summary.write(&self.dir)?;
        log.line(
            obs,
            &format!(
                "done: {:.4} s simulated in {:.1} s; {} bonds broken; state_hash {}; results in {}",
                world.time,
                wall_time,
                world.bond_breaks.len(),
                summary.state_hash,
                self.dir.display()
            ),
        )?;
        Ok(summary)
    }

    /// The summary's fields that come from the world and the run itself.
    fn summary_of_world(&self, stages: Vec<StageReport>) -> Summary {
        let (sc, world) = (&self.sc, &self.world);
        let (contacts, wall_contacts) = world.active_contacts();
        Summary {
            tilth_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: sc.simulation.name.clone(),
            seed: sc.simulation.seed,
            threads: self.opts.threads,
            spheres: world.spheres.len(),
            walls: world.walls.len(),
            steps: world.steps,
            simulated_time_s: world.time,
            timestep_s: world.dt,
            wall_time_s: 0.0,
            particle_steps_per_s: 0.0,
            kinetic_energy_j: world.kinetic_energy(),
            contacts,
            wall_contacts,
            bonds: BondSummary {
                installed: world.bonds.len(),
                intact: world.bonds.intact(),
                broken_tension: world.bonds.broken_tension(),
                broken_shear: world.bonds.broken_shear(),
            },
            stages,
            tools: Vec::new(),
            final_walls: world
                .walls
                .iter()
                .map(|w| WallSummary {
                    name: w.name.clone(),
                    force_n: w.force.to_array(),
                    moment_nm: w.moment.to_array(),
                })
                .collect(),
            neighbour_rebuilds: world.rebuilds(),
            vtk_frames: 0,
            reused_bin: match &self.mode {
                Mode::FromBin { bin } => Some(bin.display().to_string()),
                _ => None,
            },
            resumed: matches!(self.mode, Mode::Resumed { .. }),
            residue: None,
            warnings: self.warnings.clone(),
            shell_crossings: world.shell_crossings(),
            sections: Default::default(),
            state_hash: format!("{:016x}", world.state_hash()),
        }
    }
}

/// A checkpoint from before scenario paths were stored absolute names its scenario
/// relative to the folder its run started in: say so when the scenario's files are missing.
fn relative_hint(e: tilth_scene::SceneError, h: &Header) -> RunError {
    if Path::new(&h.scenario_path).is_relative() {
        let here = std::env::current_dir().map_or_else(|_| ".".into(), |d| d.display().to_string());
        return RunError::Checkpoint(format!(
            "{e}\n  the checkpoint names its scenario {} relative to the folder its run started in, and \
             mesh paths are taken from there; this resume runs in {here}: resume from that folder",
            h.scenario_path
        ));
    }
    e.into()
}

/// The log's warning when sphere centres crossed a thin two-sided shell.
fn shell_warning(crossings: u64) -> String {
    format!(
        "warning: a sphere centre crossed a thin two-sided tool or wall surface {crossings} time(s) and was \
         pushed out of the far side: lower the timestep or raise the tool stiffness, or make a closed CAD \
         tool one-sided (one_sided = true)"
    )
}

/// Writes the run's checkpoint: the scenario, the place in it, and what the probes carry.
struct Checkpointer<'a> {
    path: PathBuf,
    sc: &'a Scenario,
    threads: usize,
}

impl Checkpointer<'_> {
    fn write(
        &self,
        w: &World,
        probes: &mut [Box<dyn Probe>],
        stage: usize,
        start: StageResume,
        started: bool,
    ) -> Result<()> {
        let mut header = Header {
            tilth_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario_text: self.sc.text.clone(),
            // absolute, so a resume from another folder finds the scenario's meshes
            scenario_path: std::path::absolute(&self.sc.source_path)
                .map_or_else(|_| self.sc.source_path.clone(), |p| p.display().to_string()),
            stage,
            stage_started: started,
            stage_start_time: start.start_time,
            stage_start_steps: start.start_steps,
            next_history_sample: 0.0,
            threads_note: format!(
                "written with {} threads; any thread count continues identically",
                self.threads
            ),
            tool_marks: Vec::new(),
        };
        for p in probes.iter() {
            p.save(&mut header);
        }
        checkpoint::write(&self.path, &header, &w.save_state())?;
        for p in probes.iter_mut() {
            p.checkpointed();
        }
        Ok(())
    }
}

/// One progress report to every probe; a checkpoint (all probes flushed first) when due.
fn sample_all(probes: &mut [Box<dyn Probe>], at: &At, ckpt: &Checkpointer, start: StageResume) -> Result<()> {
    for p in probes.iter_mut() {
        p.sample(at)?;
    }
    if probes.iter().any(|p| p.wants_checkpoint()) {
        for p in probes.iter_mut() {
            p.flush()?;
        }
        ckpt.write(at.world, probes, at.stage, start, true)?;
    }
    Ok(())
}

/// Where a stage's (or its stopped part's) wall time went, from the engine's phase clocks:
/// neighbour lists with their rebuild count, sphere pairs (linear parts and bonds), wall
/// contacts and motion, so a mixed-size or stiff scenario shows what costs.
/// `rebuilds0`: the full rebuilds and the capsule lists' own renewals at the start.
fn phase_line(name: &str, w: &World, t0: tilth_engine::step::PhaseTimings, rebuilds0: (u64, u64)) -> String {
    let t = w.timings;
    let alone = w.capsule_list_rebuilds() - rebuilds0.1;
    let alone = if alone > 0 { format!(" + {alone} of the capsule lists alone") } else { String::new() };
    format!(
        "stage '{name}' phases: neighbour lists {:.1} s ({} rebuilds{alone}), sphere pairs {:.1} s, walls {:.1} s, motion {:.1} s",
        t.neighbours - t0.neighbours,
        w.rebuilds() - rebuilds0.0,
        t.pairs - t0.pairs,
        t.walls - t0.walls,
        t.motion - t0.motion,
    )
}

/// The log lines of a finished stage.
fn stage_log(
    log: &mut Log,
    obs: &mut dyn Observer,
    report: &StageReport,
    world: &World,
    secs: f64,
) -> Result<()> {
    log.line(
        obs,
        &format!(
            "stage '{}': {} steps to t = {:.5} s in {:.1} s ({:.3e} particle-steps/s, Δt {:.3e} s){}{}{}{}",
            report.name,
            report.steps,
            report.sim_time,
            secs,
            world.spheres.len() as f64 * report.steps as f64 / secs.max(1e-9),
            world.dt,
            report.ratio_average.map_or(String::new(), |r| format!(", ratio-average {r:.3e}")),
            if report.bonds_installed > 0 {
                format!(", {} bonds installed", report.bonds_installed)
            } else {
                String::new()
            },
            if report.spheres_deleted > 0 {
                format!(", {} spheres trimmed", report.spheres_deleted)
            } else {
                String::new()
            },
            if report.spheres_held > 0 {
                format!(", {} spheres held (fix_outside)", report.spheres_held)
            } else {
                String::new()
            },
        ),
    )?;
    if let Some(rho) = report.particle_density {
        log.line(obs, &format!("stage '{}': particle density set to {rho:.2} kg/m³ (Eq. 6.2)", report.name))?;
    }
    if let Some(b) = &report.bin {
        log.line(
            obs,
            &format!(
                "stage '{}': bin: {} spheres, V_d {:.5} m³, packing fraction {:.4}, bulk density {:.1} kg/m³, \
                 coordination {:.3}, bonds per particle {:.3}",
                report.name,
                b.spheres,
                b.domain_volume,
                b.packing_fraction,
                b.bulk_density,
                b.coordination,
                b.bonds_per_particle
            ),
        )?;
    }
    Ok(())
}
