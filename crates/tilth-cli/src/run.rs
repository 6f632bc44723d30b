//! `tilth run` and `tilth check`: a scenario in, a run directory out.
//!
//! Run directory: `scenario.toml` (as given), `resolved_scenario.json` (SI, defaults
//! filled), `log.txt`, `history.csv` (time series), `bond_breaks.csv`, `summary.json`.

use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tilth_engine::{Failure, World};
use tilth_scene::{StageProgress, StageReport};

/// Lines to `log.txt` and, unless quiet, to stderr.
struct Log {
    file: BufWriter<File>,
    quiet: bool,
}

impl Log {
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
    fn create(path: &Path, world: &World, interval: f64) -> Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        write!(out, "time_s,stage,step,kinetic_energy_J,ratio_average,contacts,wall_contacts,bonds_intact,bonds_broken")?;
        for w in &world.walls {
            write!(out, ",{0}_fx_N,{0}_fy_N,{0}_fz_N", w.name)?;
        }
        writeln!(out)?;
        Ok(Self { out, interval, next: 0.0 })
    }

    fn sample(&mut self, w: &World, stage: &str, ratio: Option<f64>, force: bool) -> Result<()> {
        if !force && w.time + 1e-15 < self.next {
            return Ok(());
        }
        self.next = w.time + self.interval;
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
    final_walls: Vec<WallSummary>,
    neighbour_rebuilds: u64,
    /// FNV-1a hash of the final state (positions, velocities, contacts, bonds): equal
    /// for any thread count.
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
    println!(
        "{}: ok — {} spheres, {} walls, {} materials, {} stages; timestep {:.3e} s, planned {:.4} s simulated",
        path.display(),
        world.spheres.len(),
        world.walls.len(),
        world.materials.len(),
        sc.stages.len(),
        world.dt,
        sc.planned_duration()
    );
    Ok(())
}

/// `tilth run`.
pub fn run(path: &Path, out: Option<PathBuf>, threads: usize, quiet: bool) -> Result<PathBuf> {
    let sc = tilth_scene::load(path).map_err(scene_error)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&sc.simulation.name));
    fs::create_dir_all(&dir).with_context(|| format!("cannot create the run directory {}", dir.display()))?;
    fs::write(dir.join("scenario.toml"), &sc.text)?;
    fs::write(dir.join("resolved_scenario.json"), serde_json::to_string_pretty(&sc)?)?;
    let mut log = Log { file: BufWriter::new(File::create(dir.join("log.txt"))?), quiet };
    log.line(&format!(
        "tilth {} — scenario {} → {}",
        env!("CARGO_PKG_VERSION"),
        path.display(),
        dir.display()
    ))?;

    let started = Instant::now();
    let mut world = tilth_scene::build_world(&sc).map_err(scene_error)?;
    world.prepare()?;
    let crit = tilth_engine::integrate::critical_timestep(&world);
    log.line(&format!(
        "{} spheres, {} walls, {} threads, seed {}; timestep {:.4e} s ({}; critical √(m/k) estimate {:.4e} s)",
        world.spheres.len(),
        world.walls.len(),
        threads,
        sc.simulation.seed,
        world.dt,
        match sc.simulation.timestep {
            tilth_scene::TimestepDef::Auto { safety } => format!("auto, safety factor {safety}"),
            tilth_scene::TimestepDef::Fixed { .. } => "fixed".to_string(),
        },
        crit.dt
    ))?;
    let mut history = History::create(&dir.join("history.csv"), &world, tilth_scene::sample_interval(&sc))?;
    let mut reports = Vec::new();
    for (k, stage) in sc.stages.iter().enumerate() {
        let bar = progress_bar(quiet, &stage.name);
        let t0 = Instant::now();
        let steps0 = world.steps;
        let n = world.spheres.len() as f64;
        let mut last_ratio = None;
        let mut hist_err = None;
        let report = tilth_scene::run_stage(&mut world, &sc, k, &mut |p: &StageProgress, w: &World| {
            last_ratio = p.ratio_average.or(last_ratio);
            if let Err(e) = history.sample(w, &p.stage_name, last_ratio, false) {
                hist_err.get_or_insert(e);
            }
            update_bar(&bar, p, t0, w.steps - steps0, n);
        });
        bar.finish_and_clear();
        let report = match report {
            Ok(r) => r,
            Err(e) => {
                log.line(&format!("stage '{}' failed: {e}", stage.name))?;
                return Err(anyhow!("stage '{}' failed: {e}", stage.name));
            }
        };
        if let Some(e) = hist_err {
            return Err(e.context("writing history.csv"));
        }
        history.sample(&world, &stage.name, report.ratio_average, true)?;
        let secs = t0.elapsed().as_secs_f64();
        log.line(&format!(
            "stage '{}': {} steps to t = {:.5} s in {:.1} s ({:.3e} particle-steps/s){}{}{}",
            report.name,
            report.steps,
            report.sim_time,
            secs,
            world.spheres.len() as f64 * report.steps as f64 / secs.max(1e-9),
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
        reports.push(report);
    }
    history.out.flush()?;
    write_bond_breaks(&dir.join("bond_breaks.csv"), &world)?;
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
