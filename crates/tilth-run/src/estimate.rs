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

/// The stalk spheres a scenario lays out in later stages: per `[[stalk]]` row, the stage
/// index that lays it, its sphere count (spheres × count) and their packed timestep
/// (the rule of [`packed_timestep`] for a sphere of the row's size and material).
pub fn stalk_spheres(sc: &Scenario, world: &World) -> Vec<(usize, usize, f64)> {
    let safety = match sc.simulation.timestep {
        tilth_scene::TimestepDef::Fixed { .. } => None,
        tilth_scene::TimestepDef::Auto { safety } => Some(safety),
    };
    sc.stalks
        .iter()
        .map(|d| {
            let r = d.sphere_radius;
            let mass =
                world.materials.get(d.material_id).density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let dt = match safety {
                Some(s) => {
                    s * tilth_engine::motion::timestep::packed_sphere_timestep(
                        &world.materials,
                        d.material_id,
                        r,
                        mass,
                    )
                }
                None => packed_timestep(sc, world),
            };
            (d.stage_index, d.spheres * d.count, dt)
        })
        .collect()
}

/// An estimate of the run's wall time on this machine: per stage, its planned duration
/// over the packed timestep ([`packed_timestep`]; from the stage that lays a `[[stalk]]`
/// row on, also the row's spheres and their packed timestep, [`stalk_spheres`]), times the
/// spheres then present, over the speed of a few steps of the freshly built world. That
/// world is a loose cloud with few contacts, which steps 2–4 times faster than settled,
/// bonded soil (measured here: 2.1× for the quickstart, 2.9× for the scaled Chapter 3 run,
/// trimmed spheres counted), so the estimate is given as that range. Steps `world` a little.
pub fn expected_runtime(sc: &Scenario, world: &mut World) -> Result<Option<String>> {
    let n = world.spheres.len();
    let stalks = stalk_spheres(sc, world);
    let n_stalk: usize = stalks.iter().map(|s| s.1).sum();
    if n + n_stalk == 0 || !(sc.planned_duration() > 0.0) {
        return Ok(None);
    }
    let dt_soil = if n > 0 { packed_timestep(sc, world) } else { f64::INFINITY };
    let dt_stalk = stalks.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
    if !dt_soil.min(dt_stalk).is_finite() {
        return Ok(None);
    }
    // steps and particle-steps stage by stage: spheres and Δt change where stalks appear
    let (mut total_steps, mut particle_steps) = (0.0, 0.0);
    for (k, st) in sc.stages.iter().enumerate() {
        let duration = sc.planned_stage_duration(st);
        let laid = stalks.iter().filter(|s| s.0 <= k);
        let (extra, dt) = laid.fold((0usize, dt_soil), |(m, dt), s| (m + s.1, dt.min(s.2)));
        if dt.is_finite() && duration > 0.0 {
            total_steps += duration / dt;
            particle_steps += duration / dt * (n + extra) as f64;
        }
    }
    // the machine's speed: measured on the soil (stalks are laid later); without soil the
    // estimate has no rate to go on
    if n == 0 {
        return Ok(Some(format!(
            "expected runtime: not measured (no spheres before the stalks are laid): about {total_steps:.3e} steps \
             of Δt ≈ {dt_stalk:.2e} s for {n_stalk} stalk spheres, {particle_steps:.3e} particle-steps"
        )));
    }
    let steps = 20;
    let t0 = Instant::now();
    // as a run's steps between its outputs: no loads kept for outputs
    if let Err(e) = (0..steps).try_for_each(|_| world.step_keeping_loads_if(|_, _| false)) {
        // not the check's verdict: the run itself will stop with this diagnosis
        return Ok(Some(format!(
            "expected runtime: not measured — the world blew up within its first {steps} steps:\n{e}"
        )));
    }
    let rate = n as f64 * steps as f64 / t0.elapsed().as_secs_f64().max(1e-9);
    let secs = particle_steps / rate;
    let stalk_note = if n_stalk > 0 {
        format!(" and {n_stalk} stalk spheres (Δt ≈ {dt_stalk:.2e} s from their stage on)")
    } else {
        String::new()
    };
    Ok(Some(format!(
        "expected runtime {} to {} on {} thread(s) (estimate: about {:.3e} steps of Δt ≈ {:.2e} s for {} spheres{}; \
         {:.2e} particle-steps/s measured over {steps} steps of the unsettled world here, which packed soil \
         runs 2–4 times slower than)",
        human_duration(2.0 * secs),
        human_duration(4.0 * secs),
        rayon::current_num_threads(),
        total_steps,
        dt_soil.min(dt_stalk),
        n,
        stalk_note,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The scaled blade calibration: no sphere before the `lay` stage (stage 0) lays the
    /// 1,264-sphere stalk. Its packed step is 0.8 √(m / 4(k_n + k_s)) through the stiffest
    /// stalk model (stalk–steel, 1e6 + 1e6 N/m) with m = 450 kg/m³ · 4/3 π (1 mm)³ =
    /// 1.885e-6 kg: 3.883e-7 s (the run measures 3.3e-7 s during the cut, 6.1e-7 s at rest).
    #[test]
    fn stalk_spheres_count_in_the_estimate() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ch4/blade_calibration_scaled.toml");
        let sc = tilth_scene::load(&path).unwrap();
        let mut w = tilth_scene::build_world(&sc).unwrap();
        let stalks = stalk_spheres(&sc, &w);
        assert_eq!(stalks.len(), 1);
        let (stage, n, dt) = stalks[0];
        assert_eq!((stage, n), (0, 1264));
        let m = 450.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
        let expect = 0.8 * (m / (4.0 * 2e6)).sqrt();
        assert!((dt - expect).abs() < 1e-12 * expect, "{dt} vs {expect}");
        assert!((expect - 3.883e-7).abs() < 1e-10);
        let line = expected_runtime(&sc, &mut w).unwrap().expect("stalks are something to run");
        let steps = sc.planned_duration() / expect;
        assert!(
            line.contains("1264 stalk spheres") && line.contains(&format!("{steps:.3e} steps")),
            "{line}"
        );
    }
}
