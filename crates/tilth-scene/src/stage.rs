//! Running the stages of a scenario on a world.

use crate::error::SceneError;
use crate::scenario::{BinAreaDef, LayerDef, Scenario, StageEnd};
use serde::{Deserialize, Serialize};
use tilth_engine::{DVec3, World};

/// Steps between two equilibrium-ratio evaluations.
pub const RATIO_EVERY: u64 = 100;

/// Where a running stage is; handed to the progress callback.
#[derive(Clone, Debug, PartialEq)]
pub struct StageProgress {
    /// Index of the stage in the scenario.
    pub stage: usize,
    pub stage_name: String,
    /// World time [s].
    pub sim_time: f64,
    /// Time since the stage began [s].
    pub stage_time: f64,
    /// Planned duration of the stage [s] (for stages in steps: steps × current Δt).
    pub stage_end: f64,
    /// Steps taken in this stage.
    pub steps: u64,
    /// Last PFC ratio-average (evaluated every `RATIO_EVERY` steps).
    pub ratio_average: Option<f64>,
}

/// What a stage did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub name: String,
    /// Steps taken in this stage.
    pub steps: u64,
    /// World time at the end of the stage [s].
    pub sim_time: f64,
    /// The stage ended because the ratio-average fell below `until_ratio_average`.
    pub stopped_by_ratio: bool,
    /// Last ratio-average evaluated in the stage.
    pub ratio_average: Option<f64>,
    pub bonds_installed: usize,
    pub spheres_deleted: usize,
    /// Spheres held by `fix_outside` at the stage's start.
    #[serde(default)]
    pub spheres_held: usize,
    /// Stopped early by the caller (Ctrl-C); a checkpoint lets it continue.
    pub interrupted: bool,
    /// Particle density set by `bulk_density` (Eq. 6.2) [kg/m³].
    pub particle_density: Option<f64>,
    /// The bin at the end of a stage that trimmed, layered, set the bulk density or bonded.
    pub bin: Option<BinReport>,
    /// What the stage's actions did that is most likely not what was meant (a layer that
    /// took no sphere, a bulk density the packing cannot carry).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// A settled bed fills 0.45–0.64 of its domain (0.448 for 30 mm spheres in a 500 mm bin,
/// docs/studies/ch6.md); Eq. 6.2 over a domain the spheres fill less than this of gives a
/// particle density for mostly empty space.
pub const PACKING_LOW: f64 = 0.35;
/// No sphere packing fills more (the densest, fcc/hcp, is π/√18 = 0.7405).
pub const PACKING_HIGH: f64 = 0.7405;

/// The warning for `bulk_density` of stage `st` when its spheres fill a fraction `phi` of
/// V_d that no settled packing has. `at_least`: `phi` is an upper bound (known before the
/// run), so only a too-low one is certain.
pub fn bulk_density_doubt(st: &crate::scenario::Stage, phi: f64, v_d: f64, at_least: bool) -> Option<String> {
    let b = st.bulk_density.as_ref()?;
    let rho_p = b.target / phi;
    let (low, high) = (phi < PACKING_LOW, phi > PACKING_HIGH && !at_least);
    (low || high).then(|| {
        format!(
            "stage '{}' (line {}): bulk_density target {:.0} kg/m³ needs a particle density of {}{rho_p:.0} \
             kg/m³: the spheres of {} fill {}φ = {phi:.3} of V_d = {v_d:.4e} m³, {}; {}",
            st.name,
            st.line,
            b.target,
            if at_least { "at least " } else { "" },
            b.materials.join(", "),
            if at_least { "at most " } else { "" },
            if low {
                "less than any settled bed (0.45–0.64)"
            } else {
                "more than any sphere packing (0.74)"
            },
            if low {
                "lower the trim height (delete_above) to the settled bed, or make more spheres"
            } else {
                "check the bin wall and trim height that bound V_d"
            }
        )
    })
}

/// The state of the soil bin (studies.md §1.4): counts and fractions over the soil domain
/// V_d = plan area × (trim height − floor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinReport {
    pub spheres: usize,
    /// V_d [m³].
    pub domain_volume: f64,
    /// Σ sphere volume / V_d.
    pub packing_fraction: f64,
    /// Σ sphere mass / V_d [kg/m³].
    pub bulk_density: f64,
    /// Mean coordination number: 2 × active sphere–sphere contacts / N.
    pub coordination: f64,
    /// 2 × intact bonds / N.
    pub bonds_per_particle: f64,
}

/// The soil-domain volume V_d [m³]: the plan area and floor of `area` (a box's inside, or
/// the spheres' x–y extent, centres ± radius, and their lowest point) up to `top` (the trim
/// height; `None`: the highest sphere top). `None` without spheres or with V_d ≤ 0.
pub fn domain_volume(world: &World, area: &BinAreaDef, top: Option<f64>) -> Option<f64> {
    let s = &world.spheres;
    if s.is_empty() {
        return None;
    }
    let (plan, floor) = match area {
        BinAreaDef::Box { min, max, .. } => ((max[0] - min[0]) * (max[1] - min[1]), min[2]),
        BinAreaDef::Cylinder { center, radius, .. } => (std::f64::consts::PI * radius * radius, center[2]),
        BinAreaDef::Spheres => {
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for k in 0..s.len() {
                lo = lo.min(s.position[k] - DVec3::splat(s.radius[k]));
                hi = hi.max(s.position[k] + DVec3::splat(s.radius[k]));
            }
            ((hi.x - lo.x) * (hi.y - lo.y), lo.z)
        }
    };
    let top = top.unwrap_or_else(|| {
        (0..s.len()).map(|k| s.position[k].z + s.radius[k]).fold(f64::NEG_INFINITY, f64::max)
    });
    let v = plan * (top - floor);
    (v > 0.0 && v.is_finite()).then_some(v)
}

/// The bin report of `world` over V_d (see `domain_volume`). Coordination counts the
/// sphere–sphere contacts active in the last step.
pub fn bin_report(world: &World, area: &BinAreaDef, top: Option<f64>) -> Option<BinReport> {
    // an untrimmed cylinder bin reaches the measured surface, as its Eq. 6.2 does
    let top = match (top, area) {
        (None, BinAreaDef::Cylinder { .. }) => bed_surface(world),
        _ => top,
    };
    let v = domain_volume(world, area, top)?;
    let s = &world.spheres;
    let n = s.len();
    let solid: f64 = s.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    let mass: f64 = s.mass.iter().sum();
    let (active, _) = world.active_contacts();
    Some(BinReport {
        spheres: n,
        domain_volume: v,
        packing_fraction: solid / v,
        bulk_density: mass / v,
        coordination: 2.0 * active as f64 / n as f64,
        bonds_per_particle: 2.0 * world.bonds.intact() as f64 / n as f64,
    })
}

/// The trim height in force at stage `index`: its own or the latest earlier `delete_above`.
fn trim_height(s: &Scenario, index: usize) -> Option<f64> {
    s.stages[..=index].iter().rev().find_map(|st| st.delete_above)
}

/// Sampling interval of the time series [s]: `[output] interval`, or 1/200 of the run's
/// planned duration.
pub fn sample_interval(s: &Scenario) -> f64 {
    s.output.interval.unwrap_or_else(|| s.planned_duration() / 200.0)
}

/// Interval between VTK frames [s]: `[output] frame_interval`, or 1/50 of the planned run.
pub fn frame_interval(s: &Scenario) -> f64 {
    s.output.frame_interval.unwrap_or_else(|| s.planned_duration() / 50.0)
}

/// The finest of the sampling intervals the probes need: the stage runner calls back at
/// every multiple of it.
fn callback_interval(s: &Scenario) -> f64 {
    let mut i = sample_interval(s).min(frame_interval(s));
    if !s.tools.is_empty() {
        i = i.min(s.output.force_interval);
    }
    i
}

/// The first multiple of `interval` after `t`: the probes' grid
/// ([`tilth_measure::next_on_grid`]), so the stage reports at the times they sample.
fn next_sample_after(t: f64, interval: f64) -> f64 {
    if !(interval > 0.0) {
        return f64::INFINITY;
    }
    tilth_measure::next_on_grid(t, interval)
}

/// Runs stage `index` of `s` on `world`: first its actions (delete_above, install_bonds,
/// wall velocities, tool motion — at rest before a tool's stage, moving from it on, rising
/// and then at rest from its `lift` stage on —, damping), then steps until its duration or
/// step count is reached, or the ratio-average falls below `until_ratio_average`.
/// `progress` gets the stage's state and the world every ~0.5 % of the stage (at least
/// every 200 steps), whenever the simulated time passes a multiple of
/// `sample_interval(s)`, and once at the end.
pub fn run_stage(
    world: &mut World,
    s: &Scenario,
    index: usize,
    progress: &mut dyn FnMut(&StageProgress, &World),
) -> Result<StageReport, SceneError> {
    run_stage_with(world, s, index, None, &mut |p, w| {
        progress(p, w);
        true
    })
}

/// Where an interrupted stage had got to (from a checkpoint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageResume {
    /// World time and step count when the stage began.
    pub start_time: f64,
    pub start_steps: u64,
}

/// `run_stage` with two more controls: `resume` continues a stage that a checkpoint
/// interrupted (its start actions are not repeated and the world is not re-prepared, so
/// the continuation is bit-identical), and `control` may return `false` to stop the stage
/// early (Ctrl-C); the report then says `interrupted`.
pub fn run_stage_with(
    world: &mut World,
    s: &Scenario,
    index: usize,
    resume: Option<StageResume>,
    control: &mut dyn FnMut(&StageProgress, &World) -> bool,
) -> Result<StageReport, SceneError> {
    let Some(st) = s.stages.get(index) else {
        return Err(s.error_at(
            1,
            "stage",
            format!("there is no stage {index}: the scenario has {} stage(s)", s.stages.len()),
        ));
    };
    let context = format!("{}: stage '{}' ({} of {})", s.source_path, st.name, index + 1, s.stages.len());
    let engine = |source| SceneError::Engine { context: context.clone(), source };

    let mut warnings = Vec::new();
    let (spheres_deleted, bonds_installed, particle_density, spheres_held) = match resume {
        None => stage_actions(world, s, index, &engine, &mut warnings)?,
        Some(_) => (0, 0, None, 0),
    };

    let (t0, steps0) = match resume {
        None => (world.time, world.steps),
        Some(r) => (r.start_time, r.start_steps),
    };
    let planned_steps = match st.end {
        StageEnd::Steps(n) => n,
        StageEnd::Duration(d) => (d / world.dt).ceil().max(1.0) as u64,
    };
    let report_every = (planned_steps / 200).clamp(1, 200);
    let interval = callback_interval(s);
    let mut next_sample = next_sample_after(world.time, interval);
    let stops = stop_heights(world, s, index)?;
    let lifting = s.tools.iter().any(|t| t.lift.as_ref().is_some_and(|l| index >= l.stage_index));
    let mut ratio_average = None;
    let mut stopped_by_ratio = false;
    let mut interrupted = false;
    let snapshot = |world: &World, ratio: Option<f64>| StageProgress {
        stage: index,
        stage_name: st.name.clone(),
        sim_time: world.time,
        stage_time: world.time - t0,
        stage_end: match st.end {
            StageEnd::Duration(d) => d,
            StageEnd::Steps(n) => n as f64 * world.dt,
        },
        steps: world.steps - steps0,
        ratio_average: ratio,
    };
    // whether the stage is over after `done` steps, at time `t` with step `dt`
    let over = |done: u64, t: f64, dt: f64| match st.end {
        StageEnd::Steps(n) => done >= n,
        StageEnd::Duration(d) => t - t0 + 0.5 * dt >= d,
    };
    // whether time `t` has reached the sample time `next`
    let sample_at = |t: f64, next: f64| interval > 0.0 && t >= next - 1e-9 * interval;
    loop {
        let done = world.steps - steps0;
        if over(done, world.time, world.dt) {
            break;
        }
        let check = (done + 1) % RATIO_EVERY == 0;
        world.track_equilibrium = check;
        // the loads kept for outputs are read only where this loop hands the world to
        // `control` (below, and after the last step), so only those steps keep them: the
        // same tests as below, asked with the step's end time and Δt
        let report = check || (done + 1) % report_every == 0;
        let result = world.step_keeping_loads_if(|t_end, dt| {
            report || over(done + 1, t_end, dt) || sample_at(t_end, next_sample)
        });
        world.track_equilibrium = false;
        result.map_err(engine)?;
        end_ramps(world, s, index);
        if lifting {
            end_lifts(world, s, index);
        }
        if !stops.is_empty() {
            end_descents(world, s, &stops);
        }
        if check {
            let r = world.equilibrium_ratios().average;
            ratio_average = Some(r);
            if let Some(limit) = st.until_ratio_average {
                if r < limit {
                    stopped_by_ratio = true;
                    break;
                }
            }
        }
        let sample_due = sample_at(world.time, next_sample);
        if sample_due {
            next_sample = next_sample_after(world.time, interval);
        }
        if ((done + 1) % report_every == 0 || sample_due) && !control(&snapshot(world, ratio_average), world)
        {
            interrupted = true;
            break;
        }
    }
    control(&snapshot(world, ratio_average), world);
    let bin = if st.delete_above.is_some()
        || st.install_bonds.is_some()
        || !st.layers.is_empty()
        || st.bulk_density.is_some()
    {
        bin_report(world, &s.bin, trim_height(s, index))
    } else {
        None
    };
    Ok(StageReport {
        name: st.name.clone(),
        steps: world.steps - steps0,
        sim_time: world.time,
        stopped_by_ratio,
        ratio_average,
        bonds_installed,
        spheres_deleted,
        spheres_held,
        interrupted,
        particle_density,
        bin,
        warnings,
    })
}

/// The motion phase of tool `t` in force during stage `index` (the last one begun).
fn active_phase(t: &crate::scenario::ToolDef, index: usize) -> Option<&crate::scenario::MotionPhaseDef> {
    t.motion.iter().rev().find(|p| p.stage_index <= index)
}

/// The bed surface height [m]: the mean over columns of side two largest diameters of the
/// highest sphere top in each column (a level read of a rough top, not its highest grain).
/// `None` without spheres.
pub fn bed_surface(world: &World) -> Option<f64> {
    let s = &world.spheres;
    if s.is_empty() {
        return None;
    }
    let cell = 4.0 * s.radius.iter().copied().fold(0.0, f64::max);
    let mut tops: std::collections::BTreeMap<(i64, i64), f64> = Default::default();
    for k in 0..s.len() {
        let p = s.position[k];
        let key = ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
        let top = p.z + s.radius[k];
        let e = tops.entry(key).or_insert(f64::NEG_INFINITY);
        *e = e.max(top);
    }
    Some(tops.values().sum::<f64>() / tops.len() as f64)
}

/// The highest point of wall `k` (a tool's mesh at its current pose) [m].
fn tool_top(world: &World, t: &crate::scenario::ToolDef) -> f64 {
    match &world.walls[t.wall_index].shape {
        tilth_engine::WallShape::Mesh(m) => t
            .mesh
            .vertices
            .iter()
            .map(|v| (m.rotation * *v + m.translation).z)
            .fold(f64::NEG_INFINITY, f64::max),
        _ => world.walls[t.wall_index].center_of_rotation.z,
    }
}

/// For each tool, the height its top stops at in stage `index` (a phase with
/// `until_top_at_surface`): the bed surface now. Empty when no tool needs one. A tool
/// taller than the bed is deep (surface − lowest sphere bottom) is refused: it would
/// reach the floor before its top reached the surface.
fn stop_heights(world: &World, s: &Scenario, index: usize) -> Result<Vec<Option<f64>>, SceneError> {
    let need = s.tools.iter().any(|t| active_phase(t, index).is_some_and(|p| p.until_top_at_surface));
    if !need {
        return Ok(Vec::new());
    }
    let surface = bed_surface(world);
    let sp = &world.spheres;
    let floor = (0..sp.len()).map(|k| sp.position[k].z - sp.radius[k]).fold(f64::INFINITY, f64::min);
    let mut out = Vec::with_capacity(s.tools.len());
    for (i, t) in s.tools.iter().enumerate() {
        let stop = active_phase(t, index).filter(|p| p.until_top_at_surface).and(surface);
        if let Some(z) = stop {
            let (lo, hi) = t.mesh.aabb();
            let tall = hi.z - lo.z;
            let depth = z - floor;
            if tall >= depth {
                let key = match t.shape {
                    crate::scenario::ToolShapeDef::Vane { .. } => format!("tool[{i}].blade_height"),
                    _ => format!("tool[{i}].motion"),
                };
                return Err(s.error_at(
                    t.line,
                    key,
                    format!(
                        "tool '{}' is {:.1} mm tall but the bed is only {:.1} mm deep (surface at {:.4} m, floor \
                         at {:.4} m): pushed until its top is level with the surface it would hit the floor; \
                         use a shorter vane or more spheres",
                        t.name,
                        1e3 * tall,
                        1e3 * depth,
                        z,
                        floor
                    ),
                ));
            }
        }
        out.push(stop);
    }
    Ok(out)
}

/// Stops every tool whose top has come down to its stop height (the overshoot is at most
/// the descent speed × Δt).
fn end_descents(world: &mut World, s: &Scenario, stops: &[Option<f64>]) {
    for (t, stop) in s.tools.iter().zip(stops) {
        let Some(z) = *stop else { continue };
        let k = t.wall_index;
        if world.walls[k].velocity.z < 0.0 && tool_top(world, t) <= z {
            world.set_wall_velocity(k, DVec3::ZERO);
            world.walls[k].spin = DVec3::ZERO;
        }
    }
}

/// While a ramping tool is above its working depth: its velocity, descending by the drop
/// over the ramp length of travel. `None` once it is down (or for tools that do not ramp).
fn ramp_velocity(world: &World, t: &crate::scenario::ToolDef) -> Option<[f64; 3]> {
    let (length, drop) = t.ramp?;
    let target = t.center[2] - drop;
    let z = world.walls[t.wall_index].center_of_rotation.z;
    (z > target).then(|| {
        let v = DVec3::from_array(t.velocity);
        (v - DVec3::Z * (t.speed * drop / length)).to_array()
    })
}

/// A lifted tool's velocity from its lift stage on: straight up at the lift speed while its
/// centre of rotation is below the lift's end height, at rest once there. `None` before the
/// lift stage (or without a lift).
fn lift_velocity(world: &World, t: &crate::scenario::ToolDef, index: usize) -> Option<[f64; 3]> {
    let l = t.lift.as_ref().filter(|l| index >= l.stage_index)?;
    let z = world.walls[t.wall_index].center_of_rotation.z;
    Some(if z < l.to_z { [0.0, 0.0, l.speed] } else { [0.0; 3] })
}

/// Stops every rising tool that has reached its lift's end height (the overshoot is at
/// most the lift speed × Δt).
fn end_lifts(world: &mut World, s: &Scenario, index: usize) {
    for t in &s.tools {
        if world.walls[t.wall_index].velocity.z > 0.0 && lift_velocity(world, t, index) == Some([0.0; 3]) {
            world.set_wall_velocity(t.wall_index, DVec3::ZERO);
        }
    }
}

/// Levels off every ramping tool that has reached its working depth (within one step of
/// descent: the overshoot is at most the vertical speed × Δt).
fn end_ramps(world: &mut World, s: &Scenario, index: usize) {
    for t in &s.tools {
        if t.ramp.is_some() && index >= t.stage_index && world.walls[t.wall_index].velocity.z < 0.0 {
            if ramp_velocity(world, t).is_none() {
                world.set_wall_velocity(t.wall_index, DVec3::from_array(t.velocity));
            }
        }
    }
}

/// Holds the spheres of `f.material` whose centre lies farther than `f.radius` from the
/// vertical axis through `f.center` (translation and rotation fixed, velocity and spin
/// zeroed). Returns how many are held.
pub fn fix_outside(world: &mut World, f: &crate::scenario::FixOutsideDef) -> usize {
    let s = &mut world.spheres;
    let mut held = 0;
    for k in 0..s.len() {
        let p = s.position[k];
        if s.material[k] == f.material_id && (p.x - f.center[0]).hypot(p.y - f.center[1]) > f.radius {
            s.set_fixity(k, tilth_engine::Fixity { translation: true, rotation: true });
            s.velocity[k] = tilth_engine::DVec3::ZERO;
            s.spin[k] = tilth_engine::DVec3::ZERO;
            held += 1;
        }
    }
    held
}

/// The start-of-stage actions (trim, layers, bulk density, bonds, wall and tool
/// velocities, damping), then a fresh `prepare`. Returns (spheres deleted, bonds
/// installed, particle density set, spheres held by `fix_outside`).
fn stage_actions(
    world: &mut World,
    s: &Scenario,
    index: usize,
    engine: &dyn Fn(tilth_engine::EngineError) -> SceneError,
    warnings: &mut Vec<String>,
) -> Result<(usize, usize, Option<f64>, usize), SceneError> {
    let st = &s.stages[index];
    let spheres_deleted = match st.delete_above {
        Some(h) => world.retain_spheres(|p, _, _| p.z <= h),
        None => 0,
    };
    crate::residue::lay_out(world, s, index)?;
    crate::stalk::lay_out(world, s, index)?;
    // the surface depth layers hang from: the trim height in force, else the bed's top
    let surface = |world: &World| trim_height(s, index).or_else(|| bed_surface(world)).unwrap_or(0.0);
    if !st.layers.is_empty() {
        let z_s = surface(world);
        let mut taken = vec![0usize; st.layers.len()];
        for k in 0..world.spheres.len() {
            let z = world.spheres.position[k].z;
            if let Some(layer) = LayerDef::index_at(&st.layers, z, z_s) {
                taken[layer] += 1;
                let id = st.layers[layer].material_id;
                if world.spheres.material[k] != id {
                    world.set_sphere_material(k, id).map_err(engine)?;
                }
            }
        }
        for (k, l) in st.layers.iter().enumerate().filter(|(k, _)| taken[*k] == 0) {
            let place = match l.depth {
                Some([a, b]) => {
                    format!("depth {:.1} to {:.1} mm below the surface z = {z_s:.4} m", a * 1e3, b * 1e3)
                }
                None => format!("above = {:.1} mm", l.above * 1e3),
            };
            warnings.push(format!(
                "stage '{}' (line {}): layers[{k}] (material '{}', {place}) takes no sphere: check its heights \
                 against the bed (the spheres reach z = {:.4} m)",
                st.name,
                st.line,
                l.material,
                (0..world.spheres.len())
                    .map(|k| world.spheres.position[k].z + world.spheres.radius[k])
                    .fold(f64::NEG_INFINITY, f64::max)
            ));
        }
    }
    let particle_density = match &st.bulk_density {
        None => None,
        Some(b) => {
            let key = format!("stage[{index}].bulk_density");
            let ids = &b.material_ids;
            let top = b.height.or_else(|| bed_surface(world));
            let v_d = domain_volume(world, &b.area, top).ok_or_else(|| {
                s.error_at(st.line, key.clone(), "the soil domain is empty (no spheres, or V_d ≤ 0)")
            })?;
            let sp = &world.spheres;
            let solid: f64 = (0..sp.len())
                .filter(|&k| ids.contains(&sp.material[k]))
                .map(|k| 4.0 / 3.0 * std::f64::consts::PI * sp.radius[k].powi(3))
                .sum();
            if !(solid > 0.0) {
                return Err(s.error_at(
                    st.line,
                    key,
                    format!("no spheres of {} are left to carry the bulk density", b.materials.join(", ")),
                ));
            }
            // Eq. 6.2: ρ_p = ρ_b·V_d / (N_p·V_p)
            let rho_p = b.target * v_d / solid;
            warnings.extend(bulk_density_doubt(st, solid / v_d, v_d, false));
            for &id in ids {
                world.set_density(id, rho_p).map_err(engine)?;
            }
            Some(rho_p)
        }
    };
    // in a layered bed each bond takes the layer of its contact point (studies.md §5.6)
    let layers = s.stages[..=index].iter().rev().map(|x| &x.layers).find(|l| !l.is_empty());
    let bonds_installed = match (st.install_bonds, layers) {
        (Some(b), None) => world
            .install_bonds(b.gap_min.unwrap_or(f64::NEG_INFINITY), b.gap_max, st.reset_linear_force)
            .map_err(engine)?,
        (Some(b), Some(layers)) => {
            let z_s = surface(world);
            world
                .install_bonds_at(
                    b.gap_min.unwrap_or(f64::NEG_INFINITY),
                    b.gap_max,
                    st.reset_linear_force,
                    |p| LayerDef::material_at(layers, p.z, z_s),
                )
                .map_err(engine)?
        }
        (None, _) => 0,
    };
    let spheres_held = st.fix_outside.as_ref().map_or(0, |f| fix_outside(world, f));
    for wv in &st.wall_velocity {
        if wv.wall_indices.is_empty() || wv.wall_indices.iter().any(|&k| k >= world.walls.len()) {
            return Err(s.error_at(
                st.line,
                format!("stage[{index}].wall_velocity"),
                format!("the world has no wall '{}'", wv.wall),
            ));
        }
        for &k in &wv.wall_indices {
            world.set_wall_velocity(k, DVec3::new(wv.velocity[0], wv.velocity[1], wv.velocity[2]));
        }
    }
    // tools rest at their start pose until their stage, then move
    for t in &s.tools {
        let k = t.wall_index;
        if world.walls.get(k).map(|w| w.name.as_str()) != Some(t.name.as_str()) {
            return Err(s.error_at(
                t.line,
                "tool",
                format!("the world's wall {k} is not tool '{}'; build the world with build_world", t.name),
            ));
        }
        let moving = index >= t.stage_index;
        let (v, w) = if let Some(v) = lift_velocity(world, t, index) {
            (v, [0.0; 3])
        } else if let Some(p) = active_phase(t, index) {
            (p.velocity, p.spin)
        } else if !t.motion.is_empty() {
            ([0.0; 3], [0.0; 3])
        } else if moving {
            (ramp_velocity(world, t).unwrap_or(t.velocity), t.spin)
        } else {
            ([0.0; 3], [0.0; 3])
        };
        world.set_wall_velocity(k, DVec3::from_array(v));
        world.walls[k].spin = DVec3::from_array(w);
    }
    for (k, d) in st.damp.iter().enumerate() {
        let key = format!("stage[{index}].damp[{k}].damp");
        world
            .set_local_damping(d.material_id, d.damp)
            .map_err(|e| s.error_at(d.line, key.clone(), e.to_string()))?;
    }

    // renew the timestep, the default speed limit and the damping for the new set-up
    world.prepare().map_err(engine)?;
    if !(world.dt > 0.0 && world.dt.is_finite()) {
        return Err(s.error_at(
            st.line,
            format!("stage[{index}]"),
            format!(
                "cannot choose a timestep (Δt = {} s) for {} sphere(s); an automatic timestep needs spheres \
                 (did delete_above remove them all?)",
                world.dt,
                world.spheres.len()
            ),
        ));
    }

    Ok((spheres_deleted, bonds_installed, particle_density, spheres_held))
}
