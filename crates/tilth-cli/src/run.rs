//! `tilth run` and `tilth check`: a scenario in, a run directory out.
//!
//! Run directory: `scenario.toml` (as given), `resolved_scenario.json` (SI, defaults
//! filled), `log.txt`, `history.csv` (time series), `forces.csv` and `plots/forces_*.png`
//! (tools), `frames.pvd` + `vtk/` (ParaView), `bond_breaks.csv`, `checkpoint.tcp`, and
//! `summary.json`; with residue also `tracers.csv`, `plots/tracers_*.png`,
//! `images/topview_*.png` (see `residue.rs`).

use crate::checkpoint;
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tilth_engine::{DVec3, Failure, World};
use tilth_measure::{FrameWriter, ToolForceRecorder, ToolSpec, ToolSummary};
use tilth_scene::{Scenario, StageProgress, StageReport, StageResume};

/// Lines to `log.txt` and, unless quiet, to stderr.
struct Log {
    file: BufWriter<File>,
    quiet: bool,
}

impl Log {
    fn open(path: &Path, quiet: bool, append: bool) -> Result<Self> {
        let f = OpenOptions::new().create(true).append(append).write(true).truncate(!append).open(path)?;
        Ok(Self { file: BufWriter::new(f), quiet })
    }

    fn line(&mut self, msg: &str) -> Result<()> {
        writeln!(self.file, "{msg}")?;
        self.file.flush()?;
        if !self.quiet {
            eprintln!("{msg}");
        }
        Ok(())
    }
}

/// `history.csv`: one row per sampling interval of simulated time.
struct History {
    out: BufWriter<File>,
    interval: f64,
    next: f64,
}

impl History {
    fn header(world: &World) -> String {
        let mut h = String::from(
            "time_s,stage,step,kinetic_energy_J,ratio_average,contacts,wall_contacts,bonds_intact,bonds_broken",
        );
        for w in &world.walls {
            h.push_str(&format!(",{0}_fx_N,{0}_fy_N,{0}_fz_N", w.name));
        }
        h
    }

    fn create(path: &Path, world: &World, interval: f64) -> Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "{}", Self::header(world))?;
        Ok(Self { out, interval, next: 0.0 })
    }

    /// Continues `path` after a restart (rows after the checkpoint time are dropped).
    fn resume(path: &Path, world: &World, interval: f64, next: f64) -> Result<Self> {
        let text = fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut keep = String::new();
        for (k, line) in text.lines().enumerate() {
            let t: f64 = line.split(',').next().and_then(|x| x.parse().ok()).unwrap_or(f64::NAN);
            if k == 0
                || (t <= world.time && line.split(',').count() == Self::header(world).split(',').count())
            {
                keep.push_str(line);
                keep.push('\n');
            }
        }
        fs::write(path, keep)?;
        let out = BufWriter::new(OpenOptions::new().append(true).open(path)?);
        Ok(Self { out, interval, next })
    }

    fn sample(&mut self, w: &World, stage: &str, ratio: Option<f64>, force: bool) -> Result<()> {
        if !force && w.time + 1e-12 < self.next {
            return Ok(());
        }
        self.next = tilth_measure::next_on_grid(w.time, self.interval);
        let (pairs, walls) = w.active_contacts();
        let intact = w.bonds.intact();
        write!(
            self.out,
            "{:.9e},{stage},{},{:.6e},{},{pairs},{walls},{intact},{}",
            w.time,
            w.steps,
            w.kinetic_energy(),
            ratio.map_or(String::new(), |r| format!("{r:.4e}")),
            w.bonds.len() - intact
        )?;
        for wall in &w.walls {
            write!(self.out, ",{:.6e},{:.6e},{:.6e}", wall.force.x, wall.force.y, wall.force.z)?;
        }
        writeln!(self.out)?;
        Ok(())
    }
}

#[derive(Serialize)]
struct WallSummary {
    name: String,
    force_n: [f64; 3],
    moment_nm: [f64; 3],
}

#[derive(Serialize)]
struct BondSummary {
    installed: usize,
    intact: usize,
    broken_tension: usize,
    broken_shear: usize,
}

#[derive(Serialize)]
struct Summary {
    tilth_version: &'static str,
    scenario: String,
    seed: u64,
    threads: usize,
    spheres: usize,
    walls: usize,
    steps: u64,
    simulated_time_s: f64,
    timestep_s: f64,
    wall_time_s: f64,
    particle_steps_per_s: f64,
    kinetic_energy_j: f64,
    contacts: usize,
    wall_contacts: usize,
    bonds: BondSummary,
    stages: Vec<StageReport>,
    /// Steady-state tool forces over `[output] steady_window` of each tool's travel.
    tools: Vec<ToolSummary>,
    final_walls: Vec<WallSummary>,
    neighbour_rebuilds: u64,
    vtk_frames: usize,
    /// The saved soil bin this run started from (its bin stages were skipped).
    reused_bin: Option<String>,
    /// Resumed from a checkpoint (wall time and speed then cover the resumed part only).
    resumed: bool,
    /// Residue pieces, top views before and after the pass, R_I, tracer displacements.
    residue: Option<crate::residue::ResidueSummary>,
    /// FNV-1a hash of the final state (positions, velocities, contacts, bonds): equal
    /// for any thread count and across checkpoint restarts.
    state_hash: String,
}

fn scene_error(e: tilth_scene::SceneError) -> anyhow::Error {
    anyhow!("{e}")
}

/// `tilth check`: parse, validate and build the world without stepping.
pub fn check(path: &Path) -> Result<()> {
    let sc = tilth_scene::load(path).map_err(scene_error)?;
    let mut world = tilth_scene::build_world(&sc).map_err(scene_error)?;
    world.prepare()?;
    // stdout may be a closed pipe (`| head`): that is not an error worth a panic
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{}: ok — {} spheres, {} walls ({} tool(s)), {} materials, {} stages; timestep {:.3e} s, planned {:.4} s simulated",
        path.display(),
        world.spheres.len(),
        world.walls.len(),
        sc.tools.len(),
        world.materials.len(),
        sc.stages.len(),
        world.dt,
        sc.planned_duration()
    );
    if let Some(e) = expected_runtime(&sc, &mut world)? {
        let _ = writeln!(out, "{e}");
    }
    Ok(())
}

/// An estimate of the run's wall time on this machine: the packed timestep (each sphere
/// touching four bodies through the stiffest model of its material, times the safety
/// factor) over the planned duration, times the spheres, over the speed of a few steps of
/// the freshly built world. That world is a loose cloud with few contacts, which steps
/// 2–4 times faster than settled, bonded soil (measured here: 2.1× for the quickstart,
/// 2.9× for the scaled Chapter 3 run, trimmed spheres counted), so the estimate is given
/// as that range.
fn expected_runtime(sc: &Scenario, world: &mut World) -> Result<Option<String>> {
    let n = world.spheres.len();
    if n == 0 || !(sc.planned_duration() > 0.0) {
        return Ok(None);
    }
    let dt = match sc.simulation.timestep {
        tilth_scene::TimestepDef::Fixed { dt } => dt,
        tilth_scene::TimestepDef::Auto { safety } => {
            tilth_engine::motion::timestep::packed_timestep(&world.spheres, &world.materials, safety)
        }
    };
    if !dt.is_finite() {
        return Ok(None);
    }
    let steps = 20;
    let t0 = Instant::now();
    world.run_steps(steps)?;
    let rate = n as f64 * steps as f64 / t0.elapsed().as_secs_f64().max(1e-9);
    let total_steps = sc.planned_duration() / dt;
    let secs = total_steps * n as f64 / rate;
    Ok(Some(format!(
        "expected runtime {} to {} on {} thread(s) (estimate: about {:.3e} steps of Δt ≈ {:.2e} s for {} spheres; \
         {:.2e} particle-steps/s measured over {steps} steps of the unsettled world here, which packed soil \
         runs 2–4 times slower than)",
        human_duration(2.0 * secs),
        human_duration(4.0 * secs),
        rayon::current_num_threads(),
        total_steps,
        dt,
        n,
        rate
    )))
}

fn human_duration(secs: f64) -> String {
    if secs < 120.0 {
        format!("{secs:.0} s")
    } else if secs < 7200.0 {
        format!("{:.0} min", secs / 60.0)
    } else {
        format!("{:.1} h", secs / 3600.0)
    }
}

fn tool_specs(sc: &Scenario) -> Vec<ToolSpec> {
    sc.tools
        .iter()
        .map(|t| ToolSpec {
            name: t.name.clone(),
            wall: t.wall_index,
            travel: DVec3::from_array(t.travel_direction),
            axis: t.axis.map_or(DVec3::ZERO, DVec3::from_array),
            origin: DVec3::from_array(t.center),
        })
        .collect()
}

/// Where a run starts: fresh, or from a checkpoint.
pub enum Start {
    Scenario(PathBuf),
    Resume(PathBuf),
}

/// `tilth run`.
pub fn run(
    start: Start,
    out: Option<PathBuf>,
    threads: usize,
    quiet: bool,
    stop_at: Option<f64>,
) -> Result<PathBuf> {
    let started = Instant::now();
    let mut reused_bin = None;
    let mut unusable_bin = None;
    // the scenario, the world, and where to begin
    let (sc, mut world, dir, first_stage, resume, next_history) = match &start {
        Start::Scenario(path) => {
            let sc = tilth_scene::load(path).map_err(scene_error)?;
            let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&sc.simulation.name));
            fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create the run directory {}", dir.display()))?;
            fs::write(dir.join("scenario.toml"), &sc.text)?;
            fs::write(dir.join("resolved_scenario.json"), serde_json::to_string_pretty(&sc)?)?;
            let mut world = tilth_scene::build_world(&sc).map_err(scene_error)?;
            world.prepare()?;
            let mut first = 0;
            if let Some(bin) = bin_path(&sc) {
                if bin.exists() {
                    // a bin from another tilth version (or a damaged one) is rebuilt, not fatal;
                    // a failed restore leaves the world untouched
                    match restore_bin(&mut world, &sc, &bin) {
                        Ok(()) => {
                            first = sc.bin_stages();
                            reused_bin = Some(bin.display().to_string());
                        }
                        Err(e) => {
                            unusable_bin = Some(format!(
                                "the saved soil bin {} cannot be used ({e:#}): building the bin afresh; \
                                 it replaces the file when done",
                                bin.display()
                            ))
                        }
                    }
                }
            }
            (sc, world, dir, first, None, 0.0)
        }
        Start::Resume(ckpt) => {
            let (h, state) = checkpoint::read(ckpt)?;
            let sc = tilth_scene::parse(&h.scenario_text, &h.scenario_path).map_err(scene_error)?;
            let dir =
                out.unwrap_or_else(|| ckpt.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf));
            let mut world = tilth_scene::build_world(&sc).map_err(scene_error)?;
            world.restore_state(&state).with_context(|| format!("cannot resume from {}", ckpt.display()))?;
            let resume = h
                .stage_started
                .then_some(StageResume { start_time: h.stage_start_time, start_steps: h.stage_start_steps });
            (sc, world, dir, h.stage, resume, h.next_history_sample)
        }
    };
    let resumed = matches!(start, Start::Resume(_));
    fs::create_dir_all(&dir)?;
    let mut log = Log::open(&dir.join("log.txt"), quiet, resumed)?;
    if let Start::Resume(ckpt) = &start {
        log.line(&format!(
            "resumed from {} at t = {:.6} s (stage {} of {}{})",
            ckpt.display(),
            world.time,
            first_stage + 1,
            sc.stages.len(),
            resume
                .map_or(", from its start".to_string(), |r| format!(", begun at t = {:.6} s", r.start_time))
        ))?;
    } else {
        if let Some(bin) = &reused_bin {
            log.line(&format!(
                "reusing the saved soil bin {bin} ({} bin stage(s) skipped; delete the file to rebuild it)",
                sc.bin_stages()
            ))?;
        }
        if let Some(note) = &unusable_bin {
            log.line(note)?;
        }
        let crit = tilth_engine::integrate::critical_timestep(&world);
        log.line(&format!(
            "tilth {} — scenario {} → {}",
            env!("CARGO_PKG_VERSION"),
            sc.source_path,
            dir.display()
        ))?;
        log.line(&format!(
            "{} spheres, {} walls, {} tool(s), {} threads, seed {}; timestep {:.4e} s ({}; critical √(m/k) estimate {:.4e} s)",
            world.spheres.len(),
            world.walls.len(),
            sc.tools.len(),
            threads,
            sc.simulation.seed,
            world.dt,
            match sc.simulation.timestep {
                tilth_scene::TimestepDef::Auto { safety } => format!("auto, safety factor {safety}"),
                tilth_scene::TimestepDef::Fixed { .. } => "fixed".to_string(),
            },
            crit.dt
        ))?;
        if reused_bin.is_none() {
            // a second, throw-away world measures this machine's speed for the estimate
            let mut probe = tilth_scene::build_world(&sc).map_err(scene_error)?;
            probe.prepare()?;
            if let Some(e) = expected_runtime(&sc, &mut probe)? {
                log.line(&e)?;
            }
        }
    }

    // probes
    let hist_interval = tilth_scene::sample_interval(&sc);
    if resumed && !dir.join("scenario.toml").exists() {
        // resuming into a new directory: its outputs start there
        fs::create_dir_all(&dir)?;
        fs::write(dir.join("scenario.toml"), &sc.text)?;
        fs::write(dir.join("resolved_scenario.json"), serde_json::to_string_pretty(&sc)?)?;
    }
    let mut history = if resumed && dir.join("history.csv").exists() {
        History::resume(&dir.join("history.csv"), &world, hist_interval, next_history)?
    } else {
        History::create(&dir.join("history.csv"), &world, hist_interval)?
    };
    let specs = tool_specs(&sc);
    let mut forces = match (specs.is_empty(), resumed) {
        (true, _) => None,
        (false, false) => {
            Some(ToolForceRecorder::create(dir.join("forces.csv"), specs, sc.output.force_interval)?)
        }
        (false, true) if dir.join("forces.csv").exists() => {
            Some(ToolForceRecorder::resume(dir.join("forces.csv"), specs, sc.output.force_interval)?)
        }
        (false, true) => {
            Some(ToolForceRecorder::create(dir.join("forces.csv"), specs, sc.output.force_interval)?)
        }
    };
    let frame_interval = tilth_scene::frame_interval(&sc);
    let mut frames = if resumed {
        FrameWriter::resume(&dir, frame_interval)?
    } else {
        FrameWriter::create(&dir, frame_interval)?
    };

    let mut residue = crate::residue::ResidueProbe::new(&dir, &sc, resumed.then_some(world.time))?;

    // Ctrl-C asks the stage to stop; the run then checkpoints and exits cleanly
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let ckpt_path = dir.join("checkpoint.tcp");
    let write_checkpoint =
        |w: &World, stage: usize, start: StageResume, started: bool, next_history: f64| -> Result<()> {
            let header = checkpoint::Header {
                tilth_version: env!("CARGO_PKG_VERSION").to_string(),
                scenario_text: sc.text.clone(),
                scenario_path: sc.source_path.clone(),
                stage,
                stage_started: started,
                stage_start_time: start.start_time,
                stage_start_steps: start.start_steps,
                next_history_sample: next_history,
                threads_note: format!(
                    "written with {threads} threads; any thread count continues identically"
                ),
            };
            checkpoint::write(&ckpt_path, &header, &w.save_state())
        };

    let mut reports = Vec::new();
    let mut last_checkpoint = Instant::now();
    let n_stages = sc.stages.len();
    for k in first_stage..n_stages {
        let stage = &sc.stages[k];
        let bar = progress_bar(quiet, &stage.name);
        let t0 = Instant::now();
        let steps0 = world.steps;
        let n = world.spheres.len() as f64;
        let stage_resume = if k == first_stage { resume } else { None };
        let mut last_ratio = None;
        let mut probe_err: Option<anyhow::Error> = None;
        let mut stage_start = stage_resume;
        if stage_resume.is_none() {
            if let Some(r) = residue.as_mut() {
                if k == r.stage() && k > 0 {
                    // the residue as it lies when the tool sets off (the previous stage's end)
                    r.before_stage(&world, &sc, k)?;
                }
            }
        }
        let report = tilth_scene::run_stage_with(
            &mut world,
            &sc,
            k,
            stage_resume,
            &mut |p: &StageProgress, w: &World| {
                let start = *stage_start.get_or_insert(StageResume {
                    start_time: w.time - p.stage_time,
                    start_steps: w.steps - p.steps,
                });
                last_ratio = p.ratio_average.or(last_ratio);
                let mut go = || -> Result<()> {
                    history.sample(w, &p.stage_name, last_ratio, false)?;
                    if let Some(f) = forces.as_mut() {
                        f.sample(w)?;
                    }
                    frames.sample(w, false)?;
                    if let Some(r) = residue.as_mut() {
                        if p.steps > 0 && k == r.stage() && k == 0 {
                            r.before_stage(w, &sc, k)?;
                        }
                        r.sample(w, k, false)?;
                    }
                    if last_checkpoint.elapsed().as_secs_f64() >= sc.output.checkpoint_every {
                        history.out.flush()?;
                        if let Some(f) = forces.as_mut() {
                            f.flush()?;
                        }
                        if let Some(r) = residue.as_mut() {
                            r.flush()?;
                        }
                        write_checkpoint(w, k, start, true, history.next)?;
                        last_checkpoint = Instant::now();
                    }
                    Ok(())
                };
                if let Err(e) = go() {
                    probe_err.get_or_insert(e);
                    return false;
                }
                update_bar(&bar, p, t0, w.steps - steps0, n);
                !stop.load(Ordering::SeqCst) && stop_at.is_none_or(|t| w.time < t)
            },
        );
        bar.finish_and_clear();
        let report = match report {
            Ok(r) => r,
            Err(e) => {
                log.line(&format!("stage '{}' failed: {e}", stage.name))?;
                bail!("stage '{}' failed: {e}", stage.name);
            }
        };
        if let Some(e) = probe_err {
            return Err(e.context("writing the run's outputs"));
        }
        history.out.flush()?;
        if let Some(f) = forces.as_mut() {
            f.flush()?;
        }
        if let Some(r) = residue.as_mut() {
            r.flush()?;
        }
        if report.interrupted {
            let start = stage_start.expect("the stage reported progress");
            write_checkpoint(&world, k, start, true, history.next)?;
            log.line(&format!(
                "stopped at t = {:.6} s in stage '{}': checkpoint written; continue with\n  tilth run --resume {}",
                world.time,
                stage.name,
                ckpt_path.display()
            ))?;
            return Ok(dir);
        }
        history.sample(&world, &stage.name, report.ratio_average, true)?;
        frames.sample(&world, true)?;
        if let Some(r) = residue.as_mut() {
            r.after_stage(&world, &sc, k)?;
        }
        let secs = t0.elapsed().as_secs_f64();
        log.line(&format!(
            "stage '{}': {} steps to t = {:.5} s in {:.1} s ({:.3e} particle-steps/s, Δt {:.3e} s){}{}{}",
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
        ))?;
        if let Some(rho) = report.particle_density {
            log.line(&format!("stage '{}': particle density set to {rho:.2} kg/m³ (Eq. 6.2)", report.name))?;
        }
        if let Some(b) = &report.bin {
            log.line(&format!(
                "stage '{}': bin: {} spheres, V_d {:.5} m³, packing fraction {:.4}, bulk density {:.1} kg/m³, \
                 coordination {:.3}, bonds per particle {:.3}",
                report.name,
                b.spheres,
                b.domain_volume,
                b.packing_fraction,
                b.bulk_density,
                b.coordination,
                b.bonds_per_particle
            ))?;
        }
        reports.push(report);
        if k + 1 == sc.bin_stages() && reused_bin.is_none() {
            if let Some(bin) = bin_path(&sc) {
                save_bin(&world, &sc, &bin, threads)?;
                log.line(&format!("soil bin saved to {} for reuse", bin.display()))?;
            }
        }
        // a stage boundary is a clean restart point: the next stage begins fresh
        if k + 1 < n_stages {
            let next = StageResume { start_time: world.time, start_steps: world.steps };
            write_checkpoint(&world, k + 1, next, false, history.next)?;
            last_checkpoint = Instant::now();
        }
    }
    history.out.flush()?;
    write_bond_breaks(&dir.join("bond_breaks.csv"), &world)?;
    let mut tools = Vec::new();
    if let Some(f) = forces.as_mut() {
        f.flush()?;
        tools = f.summary(sc.output.steady_window);
        let plots = dir.join("plots");
        fs::create_dir_all(&plots)?;
        match f.plot(&plots) {
            Ok(files) => log.line(&format!(
                "force plots: {}",
                files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ))?,
            Err(e) => log.line(&format!("warning: no force plot ({e})"))?,
        }
        for t in &tools {
            let show = |s: &Option<tilth_measure::tool_forces::Steady>| {
                s.map_or("n/a".to_string(), |s| format!("{:.2} ± {:.2}", s.mean, s.std))
            };
            log.line(&format!(
                "tool '{}': steady over travel {:.3}–{:.3} m: draft {} N, lateral {} N, vertical {} N",
                t.name,
                t.window_m.0,
                t.window_m.1,
                show(&t.draft_n),
                show(&t.lateral_n),
                show(&t.vertical_n)
            ))?;
        }
    }
    let residue_summary = match residue.as_mut() {
        None => None,
        Some(r) => {
            let (summary, plots) = r.finish(&world, &sc)?;
            if let Some(rate) = summary.incorporation_rate_percent {
                log.line(&format!(
                    "residue: {} pieces ({} tracers); cover {:.3} % before, {:.3} % after the pass; \
                     incorporation R_I = {rate:.3} % (images/topview_*.png)",
                    summary.pieces,
                    summary.tracers,
                    summary.before.map_or(f64::NAN, |b| b.residue_cover * 100.0),
                    summary.after.map_or(f64::NAN, |a| a.residue_cover * 100.0),
                ))?;
            }
            for t in &summary.tracer_displacements {
                log.line(&format!(
                    "tracer {}: forward {:+.1} mm, lateral {:+.1} mm, vertical {:+.1} mm",
                    t.name,
                    t.forward_m * 1e3,
                    t.lateral_m * 1e3,
                    t.vertical_m * 1e3
                ))?;
            }
            if !plots.is_empty() {
                log.line(&format!(
                    "tracer plots: {}",
                    plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
                ))?;
            }
            if summary.axis_piercings > 0 {
                log.line(&format!(
                    "warning: a residue axis crossed a tool triangle in {} steps (deep penetration): \
                     raise the residue–tool stiffness or lower the timestep",
                    summary.axis_piercings
                ))?;
            }
            Some(summary)
        }
    };
    let wall_time = started.elapsed().as_secs_f64();
    let (contacts, wall_contacts) = world.active_contacts();
    let total_steps: u64 = reports.iter().map(|r| r.steps).sum();
    let summary = Summary {
        tilth_version: env!("CARGO_PKG_VERSION"),
        scenario: sc.simulation.name.clone(),
        seed: sc.simulation.seed,
        threads,
        spheres: world.spheres.len(),
        walls: world.walls.len(),
        steps: world.steps,
        simulated_time_s: world.time,
        timestep_s: world.dt,
        wall_time_s: wall_time,
        particle_steps_per_s: world.spheres.len() as f64 * total_steps as f64 / wall_time,
        kinetic_energy_j: world.kinetic_energy(),
        contacts,
        wall_contacts,
        bonds: BondSummary {
            installed: world.bonds.len(),
            intact: world.bonds.intact(),
            broken_tension: world.bonds.broken_tension(),
            broken_shear: world.bonds.broken_shear(),
        },
        stages: reports,
        tools,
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
        vtk_frames: frames.frames(),
        reused_bin,
        resumed,
        residue: residue_summary,
        state_hash: format!("{:016x}", world.state_hash()),
    };
    fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)?)?;
    log.line(&format!(
        "done: {:.4} s simulated in {:.1} s; {} bonds broken; state_hash {}; results in {}",
        world.time,
        wall_time,
        world.bond_breaks.len(),
        summary.state_hash,
        dir.display()
    ))?;
    Ok(dir)
}

/// Where the soil bin of `sc` is saved: `bins/<hash>.tcp` (relative to the working
/// directory), or `None` when the scenario has no `bin = true` stages.
pub fn bin_path(sc: &Scenario) -> Option<PathBuf> {
    sc.bin_hash().map(|h| PathBuf::from("bins").join(format!("{h}.tcp")))
}

fn tool_walls(sc: &Scenario) -> Vec<usize> {
    sc.tools.iter().map(|t| t.wall_index).collect()
}

/// Saves the world after the bin stages (a checkpoint at the boundary to the first
/// stage after them).
pub fn save_bin(w: &World, sc: &Scenario, path: &Path, threads: usize) -> Result<()> {
    if let Some(d) = path.parent() {
        fs::create_dir_all(d)?;
    }
    let header = checkpoint::Header {
        tilth_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario_text: sc.text.clone(),
        scenario_path: sc.source_path.clone(),
        stage: sc.bin_stages(),
        stage_started: false,
        stage_start_time: w.time,
        stage_start_steps: w.steps,
        next_history_sample: 0.0,
        threads_note: format!("soil bin {} built with {threads} threads", sc.bin_hash().unwrap_or_default()),
    };
    checkpoint::write(path, &header, &w.save_state())
}

/// Loads a saved bin into a freshly built world; the tools keep the scenario's poses.
fn restore_bin(w: &mut World, sc: &Scenario, path: &Path) -> Result<()> {
    let (_, state) = checkpoint::read(path)?;
    w.restore_state_keeping_walls(&state, &tool_walls(sc))
        .with_context(|| format!("{} does not fit this scenario", path.display()))
}

/// `tilth bin build`: run the bin stages and save the bin (replacing a saved one).
pub fn build_bin(path: &Path, threads: usize, quiet: bool) -> Result<PathBuf> {
    let sc = tilth_scene::load(path).map_err(scene_error)?;
    let Some(bin) = bin_path(&sc) else {
        bail!("{}: no stage is marked bin = true, so there is no soil bin to build", path.display());
    };
    let mut world = tilth_scene::build_world(&sc).map_err(scene_error)?;
    world.prepare()?;
    let t0 = Instant::now();
    for k in 0..sc.bin_stages() {
        let bar = progress_bar(quiet, &sc.stages[k].name);
        let steps0 = world.steps;
        let n = world.spheres.len() as f64;
        let tk = Instant::now();
        let r = tilth_scene::run_stage(&mut world, &sc, k, &mut |p, w| {
            update_bar(&bar, p, tk, w.steps - steps0, n)
        })
        .map_err(scene_error)?;
        bar.finish_and_clear();
        if !quiet {
            eprintln!("stage '{}': {} steps to t = {:.5} s", r.name, r.steps, r.sim_time);
            if let Some(b) = &r.bin {
                eprintln!("  bin: {}", serde_json::to_string(b)?);
            }
        }
    }
    save_bin(&world, &sc, &bin, threads)?;
    if !quiet {
        eprintln!(
            "soil bin saved to {} in {:.1} s; runs of scenarios with the same bin reuse it",
            bin.display(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(bin)
}

fn write_bond_breaks(path: &Path, w: &World) -> Result<()> {
    let mut out = BufWriter::new(File::create(path)?);
    writeln!(out, "time_s,x_m,y_m,z_m,mode,id1,id2")?;
    for b in &w.bond_breaks {
        let mode = match b.mode {
            Failure::Tension => "tension",
            Failure::Shear => "shear",
        };
        writeln!(
            out,
            "{:.9e},{:.6e},{:.6e},{:.6e},{mode},{},{}",
            b.time, b.position.x, b.position.y, b.position.z, b.ids.0, b.ids.1
        )?;
    }
    out.flush()?;
    Ok(())
}

fn progress_bar(quiet: bool, stage: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:30}] {percent:>3}% {msg} ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(stage.to_string());
    bar
}

fn update_bar(bar: &ProgressBar, p: &StageProgress, t0: Instant, steps: u64, n: f64) {
    let secs = t0.elapsed().as_secs_f64().max(1e-9);
    let frac = if p.stage_end > 0.0 { (p.stage_time / p.stage_end).clamp(0.0, 1.0) } else { 0.0 };
    bar.set_position((frac * 1000.0) as u64);
    bar.set_message(format!(
        "t = {:.4} s, {:.0} steps/s, {:.2e} particle-steps/s{}",
        p.sim_time,
        steps as f64 / secs,
        n * steps as f64 / secs,
        p.ratio_average.map_or(String::new(), |r| format!(", ratio {r:.1e}"))
    ));
}
