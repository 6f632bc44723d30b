//! `tilth check` and the expected-runtime estimate a fresh run logs.

use crate::error::Result;
use std::path::Path;
use std::time::Instant;
use tilth_engine::World;
use tilth_scene::Scenario;

/// What `tilth check` found: the scenario loads and its world builds.
#[derive(Clone, Debug)]
pub struct CheckReport {
    pub spheres: usize,
    pub walls: usize,
    pub tools: usize,
    pub materials: usize,
    pub stages: usize,
    /// The world's timestep as built [s].
    pub timestep_s: f64,
    /// Planned simulated time of all stages [s].
    pub planned_s: f64,
    /// The expected-runtime line ([`expected_runtime`]), when there is anything to run.
    pub expected_runtime: Option<String>,
    /// Doubts of the sanity checks ([`crate::sanity`]); their errors fail the check.
    pub warnings: Vec<String>,
}

/// Parses, validates and builds the world of `path` without running it (a few steps only,
/// to measure this machine's speed for the estimate).
pub fn check(path: &Path) -> Result<CheckReport> {
    let sc = tilth_scene::load(path)?;
    let mut world = tilth_scene::build_world(&sc)?;
    world.prepare()?;
    let warnings = crate::sanity::refuse_errors(&sc, &world)?;
    let mut report = CheckReport {
        spheres: world.spheres.len(),
        walls: world.walls.len(),
        tools: sc.tools.len(),
        materials: world.materials.len(),
        stages: sc.stages.len(),
        timestep_s: world.dt,
        planned_s: sc.planned_duration(),
        expected_runtime: None,
        warnings,
    };
    report.expected_runtime = expected_runtime(&sc, &mut world)?;
    Ok(report)
}

/// The timestep of packed soil: each sphere touching four bodies through the stiffest
/// model of its material, times the safety factor (a fixed timestep as given).
pub fn packed_timestep(sc: &Scenario, world: &World) -> f64 {
    match sc.simulation.timestep {
        tilth_scene::TimestepDef::Fixed { dt } => dt,
        tilth_scene::TimestepDef::Auto { safety } => {
            tilth_engine::motion::timestep::packed_timestep(&world.spheres, &world.materials, safety)
        }
    }
}

/// An estimate of the run's wall time on this machine: the packed timestep
/// ([`packed_timestep`]) over the planned duration, times the spheres, over the speed of a
/// few steps of the freshly built world. That world is a loose cloud with few contacts,
/// which steps 2–4 times faster than settled, bonded soil (measured here: 2.1× for the
/// quickstart, 2.9× for the scaled Chapter 3 run, trimmed spheres counted), so the estimate
/// is given as that range. Steps `world` a little.
pub fn expected_runtime(sc: &Scenario, world: &mut World) -> Result<Option<String>> {
    let n = world.spheres.len();
    if n == 0 || !(sc.planned_duration() > 0.0) {
        return Ok(None);
    }
    let dt = packed_timestep(sc, world);
    if !dt.is_finite() {
        return Ok(None);
    }
    let steps = 20;
    let t0 = Instant::now();
    if let Err(e) = world.run_steps(steps) {
        // not the check's verdict: the run itself will stop with this diagnosis
        return Ok(Some(format!(
            "expected runtime: not measured — the world blew up within its first {steps} steps:\n{e}"
        )));
    }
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
