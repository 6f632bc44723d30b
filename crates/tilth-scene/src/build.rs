//! Resolved scenario → engine `World`: materials, the model of each pair, walls, and the
//! spheres of every generator (deterministic for a seed).

use crate::error::SceneError;
use crate::scenario::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use tilth_engine::body::MeshShape;
use tilth_engine::{
    box_planes, BondParams, ContactModel, DVec3, HertzMindlinParams, LinMode, LinearParams, Material,
    MaterialId, MaterialTable, PairModel, Settings, SphereInit, SurfaceProperties, Timestep, Wall, WallShape,
    World,
};

/// Consecutive failed random attempts after which a sphere is declared unplaceable.
pub const RANDOM_ATTEMPTS: u32 = 20_000;

/// Most spheres one generator makes (a guard against a unit slip such as "1 km").
pub const MAX_SPHERES_PER_GENERATOR: u64 = 50_000_000;

/// Random sequential insertion of equal spheres jams near this solid fraction; asking for
/// more fails at once instead of after a long search.
pub const RANDOM_MAX_FRACTION: f64 = 0.40;

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::new(a[0], a[1], a[2])
}

fn engine_err(context: impl Into<String>) -> impl FnOnce(tilth_engine::EngineError) -> SceneError {
    let context = context.into();
    move |source| SceneError::Engine { context, source }
}

/// The engine model of a resolved contact.
pub fn contact_model(c: &ContactDef) -> PairModel {
    if let Some(h) = c.hertz_mindlin {
        let p = HertzMindlinParams {
            shear_modulus: h.shear_modulus,
            poisson: h.poisson,
            restitution: h.restitution,
            fric: c.fric,
        };
        return p.into();
    }
    let linear = LinearParams {
        stiffness: c.stiffness,
        fric: c.fric,
        rgap: c.rgap,
        lin_mode: if c.lin_mode == 1 { LinMode::Incremental } else { LinMode::Absolute },
        dp_nratio: c.dp_nratio,
        dp_sratio: c.dp_sratio,
        dp_mode: c.dp_mode,
    };
    let bond = c.bond.map(|b| BondParams {
        stiffness: b.stiffness,
        pb_rmul: b.pb_rmul,
        pb_mcf: b.pb_mcf,
        pb_ten: b.pb_ten,
        pb_coh: b.pb_coh,
        pb_fa: b.pb_fa,
    });
    ContactModel { linear, bond }.into()
}

/// Engine settings of a scenario.
pub fn settings(s: &Scenario) -> Settings {
    let sim = &s.simulation;
    Settings {
        gravity: DVec3::new(0.0, 0.0, -sim.gravity),
        timestep: match sim.timestep {
            TimestepDef::Auto { safety } => Timestep::Auto { safety },
            TimestepDef::Fixed { dt } => Timestep::Fixed(dt),
        },
        skin: sim.skin,
        reorder_every: sim.reorder_every,
        max_speed: sim.max_speed,
    }
}

/// Builds the world of a scenario: materials, models, walls and generated spheres.
pub fn build_world(s: &Scenario) -> Result<World, SceneError> {
    let mut table = MaterialTable::new();
    for m in &s.materials {
        table
            .add_material(Material {
                name: m.name.clone(),
                density: m.density.unwrap_or(0.0),
                local_damping: m.damp,
            })
            .map_err(engine_err(format!("{}:{}: material '{}'", s.source_path, m.line, m.name)))?;
    }
    for (id, m) in s.materials.iter().enumerate() {
        if m.kn.is_some() || m.ks.is_some() || m.fric.is_some() {
            let props = SurfaceProperties { kn: m.kn, ks: m.ks, fric: m.fric };
            table
                .set_surface(id as MaterialId, props)
                .map_err(engine_err(format!("{}:{}: material '{}'", s.source_path, m.line, m.name)))?;
        }
    }
    table.set_inheritance(s.simulation.property_inheritance);
    for c in &s.contacts {
        table.set_model(c.material_ids[0], c.material_ids[1], contact_model(c));
    }
    let mut world = World::new(table, settings(s));
    for w in &s.walls {
        let mat = w.material_id;
        let shapes: Vec<(String, WallShape)> = match &w.shape {
            WallShapeDef::Box { min, max, open_top } => box_planes(v3(*min), v3(*max), *open_top)
                .into_iter()
                .map(|(side, shape)| (format!("{}.{}", w.name, side), shape))
                .collect(),
            WallShapeDef::Plane { point, normal } => {
                vec![(
                    w.name.clone(),
                    WallShape::Plane { point: v3(*point), normal: v3(*normal).normalize() },
                )]
            }
            WallShapeDef::Cylinder { center, radius, height, segments } => {
                let mesh = tilth_geometry::cylinder_cup(v3(*center), *radius, *height, *segments as usize);
                let cell = s.spheres.iter().map(|g| 4.0 * g.radius.max()).fold(0.0, f64::max);
                let cell = if cell > 0.0 { cell } else { *radius / 4.0 };
                let shape = MeshShape::new(mesh.vertices, mesh.triangles, cell)
                    .map_err(|e| s.error_at(w.line, "wall", format!("wall '{}': {e}", w.name)))?;
                vec![(w.name.clone(), WallShape::Mesh(shape))]
            }
            WallShapeDef::Rect { center, u, v, size } => vec![(
                w.name.clone(),
                WallShape::Rect {
                    center: v3(*center),
                    u: v3(*u),
                    v: v3(*v),
                    half_u: 0.5 * size[0],
                    half_v: 0.5 * size[1],
                },
            )],
        };
        for (name, shape) in shapes {
            let mut wall = Wall::new(name, shape, mat);
            wall.velocity = v3(w.velocity);
            world
                .add_wall(wall)
                .map_err(engine_err(format!("{}:{}: wall '{}'", s.source_path, w.line, w.name)))?;
        }
    }
    for t in &s.tools {
        let index = world
            .add_wall(tool_wall(s, t)?)
            .map_err(engine_err(format!("{}:{}: tool '{}'", s.source_path, t.line, t.name)))?;
        if index != t.wall_index {
            return Err(s.error_at(
                t.line,
                "tool",
                format!(
                    "tool '{}' became wall {index}, but the scenario expects wall {}",
                    t.name, t.wall_index
                ),
            ));
        }
    }
    let mut placed: Vec<(DVec3, f64)> = Vec::new();
    for (gi, g) in s.spheres.iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(s.simulation.seed);
        rng.set_stream(gi as u64 + 1);
        let new = generate(g, &placed, &mut rng)
            .map_err(|msg| s.error_at(g.line, format!("spheres[{gi}]"), msg))?;
        let mat = g.material_id;
        for &(p, r) in &new {
            let mut init = SphereInit::at(p, r, mat);
            init.velocity = v3(g.velocity);
            world
                .add_sphere(init)
                .map_err(engine_err(format!("{}:{}: spheres[{gi}]", s.source_path, g.line)))?;
        }
        placed.extend(new);
    }
    Ok(world)
}

/// The engine wall of a tool at its start pose and at rest: a `WallShape::Mesh` named after
/// the tool, posed by `rotation`/`translation`, centre of rotation `center` (a disc's axle).
/// `run_stage` gives it `velocity` and `spin` from the tool's stage on.
pub fn tool_wall(s: &Scenario, t: &ToolDef) -> Result<Wall, SceneError> {
    let mut shape = MeshShape::new(t.mesh.vertices.clone(), t.mesh.triangles.clone(), t.mesh_cell)
        .map_err(|e| s.error_at(t.line, "tool", format!("tool '{}': {e}", t.name)))?;
    shape.rotation = t.rotation_quat();
    shape.translation = v3(t.translation);
    shape.one_sided = t.one_sided();
    let mut wall = Wall::new(t.name.clone(), WallShape::Mesh(shape), t.material_id);
    wall.set_center_of_rotation(v3(t.center));
    Ok(wall)
}

/// The axle direction of tool `name` (a disc's concave-face normal; a mesh or plate's
/// `axis`), for the axle torque `M · â`. `None` for an unknown tool or one without an axis.
pub fn tool_axis(s: &Scenario, name: &str) -> Option<DVec3> {
    s.tool(name).and_then(|t| t.axis_vec())
}

/// Spheres `(centre, radius)` of one generator, avoiding the `existing` ones. With a
/// `zone` (a lattice generator): first the coarse lattice over the region, less the sites
/// whose centre lies within one coarse radius of the zone box; then a fine lattice over
/// the zone box grown by one coarse lattice spacing (clipped to the region), less the sites
/// that overlap a coarse sphere, so the fine spheres fill the box and the gap left around it.
pub fn generate(
    g: &SphereGen,
    existing: &[(DVec3, f64)],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<(DVec3, f64)>, String> {
    let Some(z) = g.zone else {
        return generate_in(g, existing, rng, None);
    };
    let coarse_r = g.radius.max();
    let ArrangementDef::Lattice { spacing, jitter, .. } = g.arrangement else {
        return Err("a zone needs arrangement = \"lattice\"".to_string());
    };
    let grow = |d: f64| {
        let (mut a, mut b) = (v3(z.min), v3(z.max));
        for k in 0..3 {
            a[k] = (a[k] - d).max(g.min[k]);
            b[k] = (b[k] + d).min(g.max[k]);
        }
        (a, b)
    };
    let plain = SphereGen { zone: None, ..g.clone() };
    let mut coarse = generate_in(&plain, existing, rng, Some(grow(coarse_r)))
        .map_err(|m| format!("the coarse spheres around the zone: {m}"))?;
    let (flo, fhi) = grow(spacing);
    let fine_gen = SphereGen {
        radius: RadiusDef::Fixed { radius: z.radius },
        arrangement: ArrangementDef::Lattice { spacing: z.spacing, jitter, count: None },
        min: flo.to_array(),
        max: fhi.to_array(),
        zone: None,
        ..g.clone()
    };
    let mut all: Vec<(DVec3, f64)> = existing.to_vec();
    all.extend_from_slice(&coarse);
    let fine =
        generate_in(&fine_gen, &all, rng, None).map_err(|m| format!("the zone's fine spheres: {m}"))?;
    coarse.extend(fine);
    Ok(coarse)
}

/// [`generate`] without a zone; lattice sites whose centre lies inside `exclude` (a box)
/// are skipped.
fn generate_in(
    g: &SphereGen,
    existing: &[(DVec3, f64)],
    rng: &mut ChaCha8Rng,
    exclude: Option<(DVec3, DVec3)>,
) -> Result<Vec<(DVec3, f64)>, String> {
    let excluded = |p: DVec3| exclude.is_some_and(|(a, b)| (0..3).all(|k| p[k] > a[k] && p[k] < b[k]));
    let (lo, hi) = (v3(g.min), v3(g.max));
    let r_max = g.radius.max();
    // a cylinder region: centres within R − r of the box's vertical axis
    let axis = 0.5 * (lo + hi);
    let big_r = 0.5 * (hi.x - lo.x).min(hi.y - lo.y);
    let inside = |p: DVec3, r: f64| {
        !g.cylinder || ((p.x - axis.x).powi(2) + (p.y - axis.y).powi(2)).sqrt() <= big_r - r
    };
    let draw_radius = |rng: &mut ChaCha8Rng| match g.radius {
        RadiusDef::Fixed { radius } => radius,
        RadiusDef::Uniform { min, max } if max > min => rng.gen_range(min..=max),
        RadiusDef::Uniform { min, .. } => min,
    };
    // earlier spheres that could touch this region
    let near: Vec<(DVec3, f64)> = existing
        .iter()
        .copied()
        .filter(|&(p, r)| {
            let reach = r + r_max;
            (0..3).all(|a| p[a] > lo[a] - reach && p[a] < hi[a] + reach)
        })
        .collect();
    let big = near.iter().map(|s| s.1).fold(r_max, f64::max);
    let mut grid = Grid::new(2.0 * big);
    for &(p, r) in &near {
        grid.insert(p, r);
    }
    match g.arrangement {
        ArrangementDef::Lattice { spacing, jitter, count } => {
            let sites = |a: usize| ((hi[a] - lo[a] - 2.0 * r_max) / spacing + 1e-9).floor() as u64 + 1;
            let n = [sites(0), sites(1), sites(2)];
            let total = n[0].saturating_mul(n[1]).saturating_mul(n[2]);
            if let Some(c) = count {
                if c > total {
                    return Err(format!(
                        "count = {c}, but the region holds only {total} lattice sites ({} × {} × {} at spacing {} m); \
                         enlarge the region or lower count",
                        n[0], n[1], n[2], spacing
                    ));
                }
            }
            let want = count.unwrap_or(total);
            if want > MAX_SPHERES_PER_GENERATOR {
                return Err(format!(
                    "{want} lattice spheres are more than the {MAX_SPHERES_PER_GENERATOR} one generator may make; \
                     give a smaller count or region"
                ));
            }
            // centred in x and y, from the bottom of the region in z
            let start = |a: usize| {
                let used = (n[a] - 1) as f64 * spacing;
                let slack = hi[a] - lo[a] - 2.0 * r_max - used;
                lo[a] + r_max + if a < 2 { 0.5 * slack } else { 0.0 }
            };
            let origin = DVec3::new(start(0), start(1), start(2));
            let amp = 0.5 * jitter * (spacing - 2.0 * r_max);
            let mut out = Vec::with_capacity(want.min(10_000_000) as usize);
            'fill: for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        if out.len() as u64 >= want {
                            break 'fill;
                        }
                        let r = draw_radius(rng);
                        let mut p = origin + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                        if amp > 0.0 {
                            for a in 0..3 {
                                let d: f64 = rng.gen_range(-amp..=amp);
                                p[a] = (p[a] + d).clamp(lo[a] + r, hi[a] - r);
                            }
                        }
                        if !inside(p, r) || excluded(p) || (!near.is_empty() && grid.overlaps(p, r)) {
                            continue;
                        }
                        out.push((p, r));
                    }
                }
            }
            if out.is_empty() {
                // a zone that selects nothing: say so rather than build a bin without it
                return Err(
                    "no lattice site is free (inside the region, clear of earlier generators' spheres): \
                            this generator would make no sphere; move or enlarge the region"
                        .to_string(),
                );
            }
            if let Some(c) = count {
                if (out.len() as u64) < c {
                    return Err(format!(
                        "only {} of count = {c} lattice sites are free (inside the region, clear of earlier generators' spheres); \
                         move the region or lower count",
                        out.len()
                    ));
                }
            }
            Ok(out)
        }
        ArrangementDef::Random { count } => {
            if count > MAX_SPHERES_PER_GENERATOR {
                return Err(format!(
                    "count = {count} is more than the {MAX_SPHERES_PER_GENERATOR} spheres one generator may make"
                ));
            }
            let mean_r3 = match g.radius {
                RadiusDef::Fixed { radius } => radius.powi(3),
                RadiusDef::Uniform { min, max } if max > min => {
                    (max.powi(4) - min.powi(4)) / (4.0 * (max - min))
                }
                RadiusDef::Uniform { min, .. } => min.powi(3),
            };
            let solid = count as f64 * 4.0 / 3.0 * std::f64::consts::PI * mean_r3;
            let size = hi - lo;
            let region =
                size.x * size.y * size.z * if g.cylinder { std::f64::consts::FRAC_PI_4 } else { 1.0 };
            let fraction = solid / region;
            if fraction > RANDOM_MAX_FRACTION {
                return Err(format!(
                    "{count} spheres would fill {:.0} % of the region, but random insertion jams at about 38 %; \
                     enlarge the region, lower count, or use arrangement = \"lattice\" and let them settle",
                    100.0 * fraction
                ));
            }
            let mut out = Vec::with_capacity(count.min(10_000_000) as usize);
            while (out.len() as u64) < count {
                let mut placed = false;
                for _ in 0..RANDOM_ATTEMPTS {
                    let r = draw_radius(rng);
                    let mut p = DVec3::ZERO;
                    for a in 0..3 {
                        let (a0, a1) = (lo[a] + r, hi[a] - r);
                        p[a] = if a1 > a0 { rng.gen_range(a0..a1) } else { 0.5 * (a0 + a1) };
                    }
                    if inside(p, r) && !grid.overlaps(p, r) {
                        grid.insert(p, r);
                        out.push((p, r));
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    return Err(format!(
                        "could place only {} of count = {count} spheres at random: sphere {} found no free \
                         spot in {RANDOM_ATTEMPTS} attempts; enlarge the region, lower count, or use \
                         arrangement = \"lattice\"",
                        out.len(),
                        out.len() + 1
                    ));
                }
            }
            Ok(out)
        }
    }
}

/// A uniform cell hash for overlap tests; `cell` ≥ the largest diameter.
struct Grid {
    cell: f64,
    cells: HashMap<(i64, i64, i64), Vec<u32>>,
    items: Vec<(DVec3, f64)>,
}

impl Grid {
    fn new(cell: f64) -> Self {
        Self { cell, cells: HashMap::new(), items: Vec::new() }
    }

    fn key(&self, p: DVec3) -> (i64, i64, i64) {
        let c = |x: f64| (x / self.cell).floor() as i64;
        (c(p.x), c(p.y), c(p.z))
    }

    fn insert(&mut self, p: DVec3, r: f64) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(self.items.len() as u32);
        self.items.push((p, r));
    }

    fn overlaps(&self, p: DVec3, r: f64) -> bool {
        let (x, y, z) = self.key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = self.cells.get(&(x + dx, y + dy, z + dz)) {
                        for &m in list {
                            let (q, rq) = self.items[m as usize];
                            let d = r + rq;
                            if (q - p).length_squared() < d * d {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}
