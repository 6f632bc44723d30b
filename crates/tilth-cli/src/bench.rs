//! `tilth bench`: fixed workloads, particle-steps per second. Set-up (settling, trimming,
//! bonding) is not timed; only the final fixed number of steps is. The timed steps keep
//! no loads for outputs (`World::step_keeping_loads_if`), as a run's steps between its
//! outputs keep none.

use anyhow::{bail, Result};
use serde::Serialize;
use std::time::Instant;
use tilth_engine::*;

/// One workload's figures, printed as one JSON object.
#[derive(Serialize)]
pub struct BenchResult {
    pub workload: String,
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    /// Sphere pairs in contact (overlapping), mean of the counts at timed steps 0, 1000
    /// and 2000 (how the LAMMPS reference counts them).
    pub sphere_pairs_in_contact: f64,
    /// Sphere–wall contacts, counted the same way.
    pub wall_contacts: f64,
    /// Mean coordination number (2 × sphere pairs + wall contacts) / particles.
    pub contacts_per_particle: f64,
    /// Pairs in the Verlet list per particle (touching or within the skin).
    pub listed_pairs_per_particle: f64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    /// Wall time per step per active interaction (contact, wall contact or intact bond).
    pub ns_per_contact: f64,
    pub setup_s: f64,
    pub neighbour_rebuilds: u64,
    /// Seconds of the timed steps spent in each phase.
    pub phase_s: Phases,
    pub state_hash: String,
}

/// Seconds per step phase (see `tilth_engine::step::PhaseTimings`).
#[derive(Serialize)]
pub struct Phases {
    pub neighbours: f64,
    pub pairs: f64,
    pub walls: f64,
    pub motion: f64,
}

pub const WORKLOADS: &[&str] = &["granular", "bonded", "disc"];

/// Timed steps of a workload unless `--steps` says otherwise.
pub const TIMED_STEPS: u64 = 2000;

/// Spheres of `bonded` unless `--size` says otherwise.
const BONDED_SPHERES: usize = 100_000;

/// How a workload is run: `size` (spheres, `bonded` only; None: the workload's own) and
/// the number of timed steps (even, ≥ 2).
#[derive(Clone, Copy, Debug)]
pub struct Options {
    pub size: Option<usize>,
    pub steps: u64,
}

pub fn run(name: &str, threads: usize, opt: Options) -> Result<BenchResult> {
    let t0 = Instant::now();
    if opt.size.is_some() && name != "bonded" {
        bail!("--size applies to the bonded workload only");
    }
    if opt.steps < 2 || opt.steps % 2 != 0 {
        bail!("--steps must be even and at least 2 (contacts are counted half-way)");
    }
    let mut world = match name {
        "granular" => granular()?,
        "bonded" => bonded(opt.size.unwrap_or(BONDED_SPHERES))?,
        "disc" => disc()?,
        other => bail!("unknown workload '{other}'; available: {}", WORKLOADS.join(", ")),
    };
    let setup_s = t0.elapsed().as_secs_f64();
    let rebuilds0 = world.rebuilds();
    world.timings = Default::default();
    // contacts are counted (untimed) at timed steps 0, half-way and the end, as the LAMMPS
    // reference counts them from its dumps
    let mut counts = vec![world.active_contacts()];
    let mut wall_s = 0.0;
    for _ in 0..2 {
        let t1 = Instant::now();
        for _ in 0..opt.steps / 2 {
            world.step_keeping_loads_if(|_, _| false)?;
        }
        wall_s += t1.elapsed().as_secs_f64();
        counts.push(world.active_contacts());
    }
    let n = world.spheres.len();
    let mean =
        |f: fn(&(usize, usize)) -> usize| counts.iter().map(f).sum::<usize>() as f64 / counts.len() as f64;
    let (pairs, walls) = (mean(|c| c.0), mean(|c| c.1));
    let bonds = world.bonds.intact() as f64;
    let interactions = pairs + walls + bonds;
    Ok(BenchResult {
        workload: name.to_string(),
        particles: n,
        steps: opt.steps,
        threads,
        sphere_pairs_in_contact: pairs,
        wall_contacts: walls,
        contacts_per_particle: (2.0 * pairs + walls) / n as f64,
        listed_pairs_per_particle: world.neighbour_pairs() as f64 / n as f64,
        wall_s,
        particle_steps_per_s: n as f64 * opt.steps as f64 / wall_s,
        ns_per_contact: wall_s * 1e9 / (opt.steps as f64 * interactions.max(1.0)),
        setup_s,
        neighbour_rebuilds: world.rebuilds() - rebuilds0,
        phase_s: Phases {
            neighbours: world.timings.neighbours,
            pairs: world.timings.pairs,
            walls: world.timings.walls,
            motion: world.timings.motion,
        },
        state_hash: format!("{:016x}", world.state_hash()),
    })
}

/// Deterministic uniform numbers for jitter (set-up only).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Spheres of radius `r` in `n[2]` staggered layers of `n[0] × n[1]` (body-centred, each
/// sphere nearly resting in the hollow of the four below), so a short settle gives a dense
/// packing with about eight contacts per sphere. Returns the packing's extent.
fn fill_stacked(w: &mut World, m: MaterialId, r: f64, n: [usize; 3], seed: u64) -> Result<DVec3> {
    let a = 2.02 * r;
    let h = 1.42 * r;
    let mut rnd = Lcg(seed);
    for l in 0..n[2] {
        let off = if l % 2 == 1 { 0.5 * a } else { 0.0 };
        for j in 0..n[1] {
            for i in 0..n[0] {
                let jitter = DVec3::new(rnd.next() - 0.5, rnd.next() - 0.5, 0.0) * 0.01 * r;
                let x = DVec3::new(r + off + i as f64 * a, r + off + j as f64 * a, r * 1.01 + l as f64 * h);
                w.add_sphere(SphereInit::at(x + jitter, r, m))?;
            }
        }
    }
    Ok(DVec3::new(
        2.0 * r + (n[0] as f64 - 0.5) * a,
        2.0 * r + (n[1] as f64 - 0.5) * a,
        2.0 * r + n[2] as f64 * h,
    ))
}

fn add_box(w: &mut World, m: MaterialId, max: DVec3) -> Result<()> {
    for (name, shape) in box_planes(DVec3::ZERO, max, true) {
        w.add_wall(Wall::new(name, shape, m))?;
    }
    Ok(())
}

/// The settled state of `granular`, shared with the LAMMPS and LIGGGHTS decks
/// (`../shared/bench/granular/settled.xyz`: 32,768 centres, made by LAMMPS).
const GRANULAR_SETTLED: &str = include_str!("../../../bench/granular/settled.xyz");
/// Untimed steps from the settled state (the decks' re-settle: shear histories build up).
const GRANULAR_RESETTLE_STEPS: u64 = 5000;

/// The `granular` workload of the LAMMPS/LIGGGHTS comparison: 32,768 spheres of 10 mm,
/// 2650 kg/m³, from the common settled state in the closed 0.32 × 0.32 × 0.60 m box; Hooke
/// with kn = ks = 1e5 N/m, μ = 0.5, β_n = 0.2 (pair reduced mass; sphere mass at walls), no
/// shear or local damping, Δt = 1e-5 s, skin 1 mm; 5,000 untimed steps, then the timed ones.
fn granular() -> Result<World> {
    let mut t = MaterialTable::new();
    let soil = t.add_material(Material { name: "grain".into(), density: 2650.0, local_damping: 0.0 })?;
    let wall = t.add_material(Material { name: "wall".into(), density: 0.0, local_damping: 0.0 })?;
    let mut p = LinearParams::stiff(1e5, 1e5);
    p.fric = 0.5;
    p.dp_nratio = 0.2;
    t.set_model(soil, soil, ContactModel { linear: p, bond: None });
    t.set_model(soil, wall, ContactModel { linear: p, bond: None });
    let settings = Settings { timestep: Timestep::Fixed(1e-5), skin: Some(1e-3), ..Settings::default() };
    let mut w = World::new(t, settings);
    let r = 5e-3;
    for s in tilth_geometry::parse_points(GRANULAR_SETTLED, "bench/granular/settled.xyz")? {
        w.add_sphere(SphereInit::at(s.centre, s.radius.unwrap_or(r), soil))?;
    }
    add_box(&mut w, wall, DVec3::new(0.32, 0.32, 0.60))?;
    w.run_steps(GRANULAR_RESETTLE_STEPS)?;
    Ok(w)
}

/// A settled, trimmed and bonded block of 10 mm spheres with the Ch. 5 soil (studies.md
/// Table 5.1): `n` staggered layers, the top one trimmed off. Returns the world, the block
/// size and the wall material.
fn bonded_block(n: [usize; 3], seed: u64) -> Result<(World, DVec3, MaterialId)> {
    let mut t = MaterialTable::new();
    let soil = t.add_material(Material { name: "soil".into(), density: 2650.0, local_damping: 0.5 })?;
    let steel = t.add_material(Material { name: "wall".into(), density: 0.0, local_damping: 0.0 })?;
    let mut soil_lin = LinearParams::stiff(8.73e3, 8.73e3);
    soil_lin.fric = 0.36;
    let bond = BondParams {
        stiffness: BondStiffness::Fixed { pb_kn: 4.95e7, pb_ks: 4.95e7 },
        pb_rmul: 0.5,
        pb_mcf: 1.0,
        pb_ten: 3.82e4,
        pb_coh: 1.39e4,
        pb_fa: 0.0,
    };
    t.set_model(soil, soil, ContactModel { linear: soil_lin, bond: Some(bond) });
    // Table 5.1 gives the wall 1e8 N/m; as a contact stiffness that would force Δt ≈ 3e-6 s
    // for 10 mm balls, so the benchmarks keep the soil's stiffness for wall contacts.
    let mut wall_lin = LinearParams::stiff(8.73e3, 8.73e3);
    wall_lin.fric = 0.5;
    t.set_model(soil, steel, ContactModel { linear: wall_lin, bond: None });
    let mut w = World::new(t, Settings { timestep: Timestep::Fixed(5e-5), ..Settings::default() });
    let r = 5e-3;
    let size = fill_stacked(&mut w, soil, r, n, seed)?;
    add_box(&mut w, steel, DVec3::new(size.x, size.y, 1.0))?;
    w.run_steps(2000)?;
    // trim flat: drop the loose top layer, then bond every touching pair
    let top = r * 1.01 + (n[2] as f64 - 1.5) * 1.42 * r;
    w.retain_spheres(|x, _, _| x.z <= top);
    w.install_bonds(f64::NEG_INFINITY, 0.0, true)?;
    w.settings.timestep = Timestep::Fixed(1e-5);
    Ok((w, DVec3::new(size.x, size.y, top + r), steel))
}

/// 100,000 spheres of 10 mm with the Ch. 5 soil (studies.md Table 5.1), settled, trimmed
/// flat, bonded, and a flat rigid plate pushed through the block at 1 m/s. Other sphere
/// counts keep the 26 layers and the 5 : 2 plan of the block (about `spheres` after the
/// trim).
fn bonded(spheres: usize) -> Result<World> {
    let n = if spheres == BONDED_SPHERES {
        [100, 40, 26]
    } else {
        // 25 layers remain after the trim; nx = 2.5 ny
        let ny = ((spheres as f64 / 25.0 / 2.5).sqrt().round() as usize).max(2);
        let nx = ((spheres as f64 / 25.0 / ny as f64).round() as usize).max(2);
        [nx, ny, 26]
    };
    let (mut w, size, steel) = bonded_block(n, 2)?;
    // a 0.2 m × 0.2 m blade reaching 0.1 m below the surface, starting at the front face
    let plate = WallShape::Rect {
        center: DVec3::new(1e-4, size.y / 2.0, size.z),
        u: DVec3::Y,
        v: DVec3::Z,
        half_u: 0.1,
        half_v: 0.1,
    };
    let mut p = Wall::new("plate", plate, steel);
    p.velocity = DVec3::new(1.0, 0.0, 0.0);
    w.add_wall(p)?;
    Ok(w)
}

/// About 100,000 bonded 10 mm spheres (as `bonded`) cut by the plain 508 mm disc
/// (studies.md §2.6, coarse mesh) at α = 20°, β = 17°, 80 mm deep, 8 km/h, free rolling.
/// The disc starts mid-bin at depth; spheres inside its volume are removed first.
fn disc() -> Result<World> {
    let (mut w, size, steel) = bonded_block([80, 52, 26], 3)?;
    let geom = tilth_geometry::ConcaveDisc {
        segments_around: 96,
        rings: 12,
        ..tilth_geometry::ConcaveDisc::thesis_508()
    };
    let mesh = geom.mesh()?;
    let radius = geom.diameter / 2.0;
    let (alpha, beta) = (20f64.to_radians(), 17f64.to_radians());
    let rot = tilth_geometry::pose::disc_orientation(alpha, beta);
    let centre = DVec3::new(
        0.3,
        size.y / 2.0,
        tilth_geometry::pose::disc_centre_z(size.z - 5e-3, 0.08, radius, alpha),
    );
    let shape = tilth_engine::body::MeshShape::new(mesh.vertices, mesh.triangles, 0.02)
        .map_err(|e| anyhow::anyhow!("disc mesh: {e}"))?;
    let shape = tilth_engine::body::MeshShape { rotation: rot, translation: centre, ..shape };
    // clear the disc's own volume (a tool placed in the soil)
    let near = |x: DVec3, r: f64| {
        (x - centre).length() < radius + r && {
            let (_, d) = shape.closest_point(x);
            d < r || inside_disc(&shape, x)
        }
    };
    w.retain_spheres(|x, r, _| !near(x, r));
    let axis = rot * DVec3::Z;
    let speed = 8.0 / 3.6;
    let mut disc = Wall::new("disc", WallShape::Mesh(shape), steel);
    disc.set_center_of_rotation(centre);
    disc.velocity = DVec3::new(speed, 0.0, 0.0);
    disc.spin = tilth_geometry::pose::rolling_angular_velocity(axis, speed, radius);
    w.add_wall(disc)?;
    Ok(w)
}

/// Whether `x` lies inside the closed disc shell (odd number of crossings along +x).
fn inside_disc(m: &tilth_engine::body::MeshShape, x: DVec3) -> bool {
    let p = m.to_local(x);
    let mut crossings = 0;
    for t in 0..m.data.triangles.len() as u32 {
        let [a, b, c] = m.data.triangle(t);
        // ray p + s·x̂, s > 0, against triangle abc (Möller–Trumbore)
        let (e1, e2) = (b - a, c - a);
        let h = DVec3::X.cross(e2);
        let det = e1.dot(h);
        if det.abs() < 1e-18 {
            continue;
        }
        let f = 1.0 / det;
        let sv = p - a;
        let u = f * sv.dot(h);
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = sv.cross(e1);
        let v = f * DVec3::X.dot(q);
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        if f * e2.dot(q) > 0.0 {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}
