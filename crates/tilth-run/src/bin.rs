//! Saved soil bins: the world after a scenario's `bin = true` stages, kept under `bins/`
//! by the hash of what builds it, so every run that needs the same bin starts from it.

use crate::checkpoint::{self, Header};
use crate::error::{io, Result, RunError};
use crate::log::Observer;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tilth_engine::World;
use tilth_scene::Scenario;

/// Where the soil bin of `sc` is saved: `bins/<hash>.tcp` (relative to the working
/// directory), or `None` when the scenario has no `bin = true` stages.
pub fn bin_path(sc: &Scenario) -> Option<PathBuf> {
    sc.bin_hash().map(|h| PathBuf::from("bins").join(format!("{h}.tcp")))
}

/// Saves the world after the bin stages (a checkpoint at the boundary to the first
/// stage after them).
pub fn save_bin(w: &World, sc: &Scenario, path: &Path, threads: usize) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    let header = Header {
        tilth_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario_text: sc.text.clone(),
        scenario_path: sc.source_path.clone(),
        stage: sc.bin_stages(),
        stage_started: false,
        stage_start_time: w.time,
        stage_start_steps: w.steps,
        next_history_sample: 0.0,
        threads_note: format!("soil bin {} built with {threads} threads", sc.bin_hash().unwrap_or_default()),
        tool_marks: Vec::new(),
    };
    checkpoint::write(path, &header, &w.save_state())
}

/// Loads a saved bin into a freshly built world; the tools keep the scenario's poses. A
/// failed restore leaves the world untouched.
pub fn restore_bin(w: &mut World, sc: &Scenario, path: &Path) -> Result<()> {
    let (_, state) = checkpoint::read(path)?;
    let tools: Vec<usize> = sc.tools.iter().map(|t| t.wall_index).collect();
    w.restore_state_keeping_walls(&state, &tools).map_err(|error| RunError::State {
        what: format!("{} does not fit this scenario", path.display()),
        error,
    })
}

/// `tilth bin build`: runs the bin stages of the scenario at `path` and saves the bin
/// (replacing a saved one). Returns where it was saved.
pub fn build_bin(path: &Path, threads: usize, obs: &mut dyn Observer) -> Result<PathBuf> {
    let sc = tilth_scene::load(path)?;
    let Some(bin) = bin_path(&sc) else { return Err(RunError::NoBin(path.to_path_buf())) };
    let mut world = tilth_scene::build_world(&sc)?;
    world.prepare()?;
    let t0 = Instant::now();
    for k in 0..sc.bin_stages() {
        obs.stage_started(&sc.stages[k].name);
        let steps0 = world.steps;
        let tk = Instant::now();
        let r = tilth_scene::run_stage(&mut world, &sc, k, &mut |p, w| {
            obs.progress(p, w.steps - steps0, tk.elapsed().as_secs_f64(), w.spheres.len())
        })?;
        obs.stage_ended();
        obs.line(&format!("stage '{}': {} steps to t = {:.5} s", r.name, r.steps, r.sim_time));
        if let Some(b) = &r.bin {
            obs.line(&format!("  bin: {}", serde_json::to_string(b).expect("a bin report serialises")));
        }
    }
    save_bin(&world, &sc, &bin, threads)?;
    obs.line(&format!(
        "soil bin saved to {} in {:.1} s; runs of scenarios with the same bin reuse it",
        bin.display(),
        t0.elapsed().as_secs_f64()
    ));
    Ok(bin)
}
