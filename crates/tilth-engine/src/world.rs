//! `World`: all simulation state in one place. The step pipeline is in `step.rs`.

use crate::body::{CapsuleInit, Capsules, SphereInit, Spheres, Wall};
use crate::bonds::{BondBreak, Bonds};
use crate::contact::capsule::CapsuleContacts;
use crate::contact::grid::SizeLevels;
use crate::contact::{PairList, WallContacts};
use crate::error::EngineError;
use crate::material::{MaterialId, MaterialTable};
use crate::motion::timestep::{self, CriticalStep};
use glam::DVec3;

/// How the timestep is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timestep {
    /// PFC-style automatic estimate times a safety factor, renewed at each neighbour rebuild.
    Auto { safety: f64 },
    /// A fixed step [s].
    Fixed(f64),
}

/// Engine settings; everything has a sensible default.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub gravity: DVec3,
    pub timestep: Timestep,
    /// Verlet skin [m]; default 0.4 × the smallest radius.
    pub skin: Option<f64>,
    /// Reorder the sphere slots into slab order (`neighbours::slab_order`) every this many
    /// neighbour rebuilds (0: never).
    pub reorder_every: u32,
    /// Speed [m/s] above which the run stops as blown up; default derived from the setup.
    pub max_speed: Option<f64>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            gravity: DVec3::new(0.0, 0.0, -9.81),
            timestep: Timestep::Auto { safety: 0.8 },
            skin: None,
            reorder_every: 25,
            max_speed: None,
        }
    }
}

/// The whole simulation state.
pub struct World {
    pub spheres: Spheres,
    /// Rigid residue pieces.
    pub capsules: Capsules,
    pub walls: Vec<Wall>,
    pub materials: MaterialTable,
    pub bonds: Bonds,
    /// Springs tying capsules to soil spheres (anchored stubble).
    pub anchors: crate::anchors::Anchors,
    pub settings: Settings,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Current timestep [s] (valid after `prepare`).
    pub dt: f64,
    /// Every bond failure, in order.
    pub bond_breaks: Vec<BondBreak>,
    /// Compute Σ|F_c| per body each step (needed for the equilibrium ratios).
    pub track_equilibrium: bool,
    /// Time spent per step phase (diagnostics only).
    pub timings: crate::step::PhaseTimings,
    pub(crate) pairs: PairList,
    pub(crate) spare_pairs: PairList,
    pub(crate) wall_contacts: WallContacts,
    pub(crate) spare_walls: WallContacts,
    pub(crate) levels: SizeLevels,
    pub(crate) counts: Vec<u32>,
    pub(crate) starts: Vec<u32>,
    /// Σ|F_c| + |m g| + |F_applied| per slot (when tracking equilibrium).
    pub(crate) applied_sum: Vec<f64>,
    pub(crate) damping_of_material: Vec<f64>,
    /// Largest sphere displacement since the last full rebuild.
    pub(crate) max_displacement: f64,
    /// Largest wall travel since the last full rebuild.
    pub(crate) wall_travel: f64,
    /// Full rebuilds (sphere lists and, with them, the capsule lists).
    pub(crate) rebuilds: u64,
    /// When the capsule lists alone are renewed (fast residue).
    pub(crate) capsule_lists: CapsuleListClock,
    pub(crate) prepared: bool,
    pub(crate) skin: f64,
    pub(crate) speed_limit: f64,
    pub(crate) next_id: u32,
    /// Stiffness sums of the timestep estimate (spheres: translation, rotation; capsules).
    pub(crate) scratch: (Vec<f64>, Vec<f64>, Vec<[f64; 3]>),
    pub(crate) bond_listed: Vec<bool>,
    pub(crate) mesh_scratch: Vec<u32>,
    pub(crate) capsule_contacts: CapsuleContacts,
    /// Reused buffers of the capsule–capsule cell search (not state).
    pub(crate) capsule_grid: crate::contact::capsule::CapsuleGridScratch,
    pub(crate) next_capsule_id: u32,
}

/// What decides when the capsule (residue) lists are renewed on their own. Straws
/// thrown by a tool move much faster than the soil; renewing every list whenever one of
/// them used up the skin made the sphere lists, by far the larger, be rebuilt every few
/// steps. The capsule lists are instead renewed when capsules have moved far enough, with
/// the spheres' share bounded by their displacement since the full rebuild, now and when
/// the capsule lists were made: `|x(t) − x(t₁)| ≤ d_s(t) + d_s(t₁)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CapsuleListClock {
    /// Largest capsule displacement (centre plus half length × axis turn) since the capsule lists were made.
    pub displacement: f64,
    /// Largest wall travel since then.
    pub wall_travel: f64,
    /// The spheres' largest displacement since the full rebuild, when the capsule lists were made.
    pub sphere_drift_at_build: f64,
    /// Renewals of the capsule lists alone.
    pub rebuilds: u64,
}

impl World {
    pub fn new(materials: MaterialTable, settings: Settings) -> Self {
        Self {
            spheres: Spheres::default(),
            capsules: Capsules::default(),
            walls: Vec::new(),
            materials,
            bonds: Bonds::default(),
            anchors: Default::default(),
            settings,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            bond_breaks: Vec::new(),
            track_equilibrium: false,
            timings: Default::default(),
            pairs: PairList::default(),
            spare_pairs: PairList::default(),
            wall_contacts: WallContacts::default(),
            spare_walls: WallContacts::default(),
            levels: SizeLevels::default(),
            counts: Vec::new(),
            starts: Vec::new(),
            applied_sum: Vec::new(),
            damping_of_material: Vec::new(),
            max_displacement: 0.0,
            wall_travel: 0.0,
            rebuilds: 0,
            capsule_lists: CapsuleListClock::default(),
            prepared: false,
            skin: 0.0,
            speed_limit: f64::INFINITY,
            next_id: 0,
            scratch: (Vec::new(), Vec::new(), Vec::new()),
            bond_listed: Vec::new(),
            mesh_scratch: Vec::new(),
            capsule_contacts: CapsuleContacts::default(),
            capsule_grid: Default::default(),
            next_capsule_id: 0,
        }
    }

    /// Adds a sphere and returns its stable id. Mass and inertia follow from the
    /// material density.
    pub fn add_sphere(&mut self, init: SphereInit) -> Result<u32, EngineError> {
        if !(init.radius > 0.0 && init.radius.is_finite()) {
            return Err(EngineError::Invalid(format!(
                "sphere radius must be positive and finite, got {} m",
                init.radius
            )));
        }
        if !init.position.is_finite() || !init.velocity.is_finite() || !init.spin.is_finite() {
            return Err(EngineError::Invalid(format!(
                "sphere at {} has a non-finite position, velocity or spin",
                crate::guard::triple(init.position)
            )));
        }
        if init.material as usize >= self.materials.len() {
            return Err(EngineError::Invalid(format!("unknown material index {}", init.material)));
        }
        let density = self.materials.get(init.material).density;
        let id = self.next_id;
        self.next_id += 1;
        self.spheres.push(id, &init, density);
        self.prepared = false;
        Ok(id)
    }

    /// Ties capsule `a.capsule` to sphere slot `a.sphere` by a spring (see `anchors.rs`);
    /// the rest offset is their present one.
    pub fn add_anchor(&mut self, a: crate::anchors::AnchorInit) -> Result<(), EngineError> {
        if a.capsule >= self.capsules.len() || a.sphere >= self.spheres.len() {
            return Err(EngineError::Invalid(format!(
                "anchor of capsule {} to sphere slot {}: there are {} capsules and {} spheres",
                a.capsule,
                a.sphere,
                self.capsules.len(),
                self.spheres.len()
            )));
        }
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(a.stiffness) && a.stiffness > 0.0 && ok(a.damping) && a.strength > 0.0 && a.local.is_finite())
        {
            return Err(EngineError::Invalid(format!(
                "anchor stiffness must be positive and finite, damping finite and ≥ 0, strength positive; \
                 got {} N/m, {} N s/m, {} N",
                a.stiffness, a.damping, a.strength
            )));
        }
        self.anchors.push(&a, &self.capsules, &self.spheres);
        self.prepared = false;
        Ok(())
    }

    /// Adds a rigid capsule (a residue piece) and returns its index. Mass and inertia
    /// follow from the material density and the mass model.
    pub fn add_capsule(&mut self, init: CapsuleInit) -> Result<usize, EngineError> {
        if !(init.radius > 0.0 && init.radius.is_finite()) {
            return Err(EngineError::Invalid(format!(
                "capsule radius must be positive and finite, got {} m",
                init.radius
            )));
        }
        if !(init.length >= 2.0 * init.radius && init.length.is_finite()) {
            return Err(EngineError::Invalid(format!(
                "capsule length must be at least its diameter ({} m), got {} m",
                2.0 * init.radius,
                init.length
            )));
        }
        if !init.position.is_finite()
            || !init.velocity.is_finite()
            || !init.spin.is_finite()
            || !(init.axis.length() > 0.0 && init.axis.is_finite())
        {
            return Err(EngineError::Invalid(format!(
                "capsule at {} has a non-finite position, velocity or spin, or a zero axis",
                crate::guard::triple(init.position)
            )));
        }
        if init.material as usize >= self.materials.len() {
            return Err(EngineError::Invalid(format!("unknown material index {}", init.material)));
        }
        let density = self.materials.get(init.material).density;
        let id = self.next_capsule_id;
        self.next_capsule_id += 1;
        self.capsules.push(id, &init, density);
        self.prepared = false;
        Ok(self.capsules.len() - 1)
    }

    /// Active capsule contacts: with spheres, with other capsules, with walls.
    pub fn capsule_contact_counts(&self) -> (usize, usize, usize) {
        self.capsule_contacts.active()
    }

    /// The capsule's wall contacts now: (part: 0 end P, 1 end Q, 2 interior; normal
    /// force, compression positive), in contact order.
    pub fn capsule_wall_normal_forces(&self, capsule: usize) -> Vec<(u8, f64)> {
        let l = &self.capsule_contacts.walls;
        let mut v = Vec::new();
        for e in 0..l.capsule.len() {
            if l.capsule[e] as usize == capsule {
                let h = &l.history[e];
                for k in 0..h.count as usize {
                    v.push((h.parts[k], h.slots[k].history.linear.normal));
                }
            }
        }
        v
    }

    /// Steps in which a capsule axis crossed a tool triangle (should stay 0).
    pub fn capsule_piercings(&self) -> u64 {
        self.capsule_contacts.piercings
    }

    /// Sphere–wall contacts whose sphere centre crossed a thin two-sided shell (a mesh or
    /// rectangle wall), one per contact and step (should stay 0; see
    /// `contact::eval::sphere_walls::evaluate`).
    pub fn shell_crossings(&self) -> u64 {
        self.wall_contacts.crossings
    }

    pub fn add_wall(&mut self, wall: Wall) -> Result<usize, EngineError> {
        if wall.material as usize >= self.materials.len() {
            return Err(EngineError::Invalid(format!(
                "wall '{}' has unknown material index {}",
                wall.name, wall.material
            )));
        }
        if matches!(wall.shape, crate::body::WallShape::Plane { .. }) && wall.spin != DVec3::ZERO {
            return Err(EngineError::Invalid(format!("wall '{}': an infinite plane cannot spin", wall.name)));
        }
        self.walls.push(wall);
        self.prepared = false;
        Ok(self.walls.len() - 1)
    }

    /// Changes a material's local damping between stages.
    pub fn set_local_damping(&mut self, material: MaterialId, alpha: f64) -> Result<(), EngineError> {
        self.materials.set_local_damping(material, alpha)?;
        if let Some(d) = self.damping_of_material.get_mut(material as usize) {
            *d = alpha;
        }
        Ok(())
    }

    /// Changes a material's particle density and re-derives the mass and inertia of its
    /// spheres (e.g. Eq. 6.2: a particle density from a target bulk density).
    pub fn set_density(&mut self, material: MaterialId, density: f64) -> Result<(), EngineError> {
        if material as usize >= self.materials.len() {
            return Err(EngineError::Invalid(format!("unknown material index {material}")));
        }
        self.materials.set_density(material, density)?;
        self.spheres.set_density(material, density);
        self.capsules.set_density(material, density);
        self.prepared = false;
        Ok(())
    }

    /// Gives the sphere in `slot` another material: mass and inertia follow from that
    /// material's density; the pair models are re-chosen at the next `prepare` (bonds
    /// already installed keep their model).
    pub fn set_sphere_material(&mut self, slot: usize, material: MaterialId) -> Result<(), EngineError> {
        if material as usize >= self.materials.len() {
            return Err(EngineError::Invalid(format!("unknown material index {material}")));
        }
        if slot >= self.spheres.len() {
            return Err(EngineError::Invalid(format!(
                "no sphere slot {slot}: the world has {} spheres",
                self.spheres.len()
            )));
        }
        let density = self.materials.get(material).density;
        let s = &mut self.spheres;
        let r = s.radius[slot];
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        s.material[slot] = material;
        s.mass[slot] = m;
        s.inertia[slot] = 0.4 * m * r * r;
        self.prepared = false;
        Ok(())
    }

    /// Sets a wall's prescribed translation velocity.
    pub fn set_wall_velocity(&mut self, wall: usize, velocity: DVec3) {
        self.walls[wall].velocity = velocity;
        self.prepared = false;
    }

    pub fn wall_index(&self, name: &str) -> Option<usize> {
        self.walls.iter().position(|w| w.name == name)
    }

    /// Slot of the sphere with stable id `id` (linear search; for tests and set-up).
    pub fn slot_of(&self, id: u32) -> Option<usize> {
        self.spheres.id.iter().position(|&i| i == id)
    }

    /// The skin in use (valid after `prepare`).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Number of neighbour-list rebuilds so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Number of renewals of the capsule lists alone (between full rebuilds) so far.
    pub fn capsule_list_rebuilds(&self) -> u64 {
        self.capsule_lists.rebuilds
    }

    /// Speed above which the run is stopped as blown up.
    pub fn speed_limit(&self) -> f64 {
        self.speed_limit
    }

    /// Checks the world, builds the neighbour lists and fixes the timestep. Called by
    /// `step` when needed; call it yourself to read `dt` before the first step.
    pub fn prepare(&mut self) -> Result<(), EngineError> {
        self.validate()?;
        self.damping_of_material =
            (0..self.materials.len()).map(|m| self.materials.get(m as MaterialId).local_damping).collect();
        let r_min = self.spheres.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let r_min = if r_min.is_finite() {
            r_min
        } else {
            self.capsules.radius.iter().cloned().fold(r_min, f64::min)
        };
        self.skin = match self.settings.skin {
            Some(s) => s,
            None if r_min.is_finite() => 0.4 * r_min,
            None => 1e-3,
        };
        self.speed_limit = self.settings.max_speed.unwrap_or_else(|| self.default_speed_limit());
        crate::contact::neighbours::rebuild(self, None, 0.0);
        self.update_timestep();
        self.prepared = true;
        Ok(())
    }

    /// Renews `dt` in auto mode from the current contacts (fixed mode: the fixed value).
    pub(crate) fn update_timestep(&mut self) {
        self.dt = match self.settings.timestep {
            Timestep::Fixed(dt) => dt,
            Timestep::Auto { safety } => {
                let mut scratch = std::mem::take(&mut self.scratch);
                let c = self.critical_timestep_with(&mut scratch);
                self.scratch = scratch;
                safety * c.dt
            }
        };
    }

    /// The critical timestep of the current contacts, before the safety factor.
    pub fn critical_timestep(&self) -> CriticalStep {
        self.critical_timestep_with(&mut Default::default())
    }

    fn critical_timestep_with(&self, scratch: &mut timestep::Scratch) -> CriticalStep {
        let bodies = timestep::Bodies {
            spheres: &self.spheres,
            capsules: &self.capsules,
            walls: &self.walls,
            materials: &self.materials,
        };
        let contacts = timestep::Contacts {
            pairs: &self.pairs,
            bonds: &self.bonds,
            walls: &self.wall_contacts,
            capsules: &self.capsule_contacts,
            anchors: &self.anchors,
        };
        timestep::critical(bodies, contacts, scratch)
    }

    fn validate(&self) -> Result<(), EngineError> {
        for m in self.materials.models() {
            if let crate::material::ContactLaw::HertzMindlin(p) = &m.law {
                p.validate()?;
            }
        }
        if let Timestep::Fixed(dt) = self.settings.timestep {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(EngineError::Invalid(format!("timestep must be positive, got {dt} s")));
            }
        }
        if let Timestep::Auto { safety } = self.settings.timestep {
            if !(safety > 0.0 && safety <= 1.0) {
                return Err(EngineError::Invalid(format!(
                    "timestep safety factor must lie in (0, 1], got {safety}"
                )));
            }
        }
        let n = self.materials.len();
        let mut used = vec![false; n];
        for &m in self.spheres.material.iter().chain(&self.capsules.material) {
            used[m as usize] = true;
        }
        for a in 0..n {
            if !used[a] {
                continue;
            }
            for b in a..n {
                if used[b] {
                    self.materials.require(a as MaterialId, b as MaterialId)?;
                }
            }
            for w in &self.walls {
                self.materials.require(a as MaterialId, w.material)?;
            }
        }
        Ok(())
    }

    fn default_speed_limit(&self) -> f64 {
        let s = &self.spheres;
        let mut v: f64 = 0.0;
        for k in 0..s.len() {
            v = v.max(s.velocity[k].length() + s.spin[k].length() * s.radius[k]);
        }
        for w in &self.walls {
            v = v.max(w.velocity.length());
        }
        let c = &self.capsules;
        for k in 0..c.len() {
            v = v.max(c.velocity[k].length() + c.spin[k].length() * (c.half_length[k] + c.radius[k]));
        }
        let (lo, hi) = s
            .position
            .iter()
            .chain(&c.position)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.z), hi.max(p.z)));
        let h = if hi > lo { hi - lo } else { 0.0 };
        let fall = (2.0 * self.settings.gravity.length() * h).sqrt();
        (10.0 * (v + fall)).max(50.0)
    }

    /// Removes the spheres for which `keep` is false (with their contacts and bonds).
    /// Stable ids of the others are unchanged.
    pub fn retain_spheres(&mut self, mut keep: impl FnMut(DVec3, f64, u32) -> bool) -> usize {
        let s = &self.spheres;
        let perm: Vec<u32> =
            (0..s.len()).filter(|&k| keep(s.position[k], s.radius[k], s.id[k])).map(|k| k as u32).collect();
        let removed = s.len() - perm.len();
        if removed == 0 {
            return 0;
        }
        self.apply_permutation(&perm);
        removed
    }

    /// Reorders (or drops) sphere slots: new slot k takes old slot `perm[k]`; contacts and
    /// bonds follow by identity.
    pub(crate) fn apply_permutation(&mut self, perm: &[u32]) {
        let old_n = self.spheres.len();
        let mut new_slot = vec![u32::MAX; old_n];
        for (k, &p) in perm.iter().enumerate() {
            new_slot[p as usize] = k as u32;
        }
        self.spheres.permute(perm);
        self.bonds.remap(&new_slot, perm.len());
        self.anchors.remap(&new_slot);
        if self.prepared || !self.pairs.is_empty() {
            crate::contact::neighbours::rebuild(self, Some(perm), 0.0);
        }
    }

    /// Total kinetic energy (translation + rotation) with mid-step velocities [J],
    /// spheres and capsules.
    pub fn kinetic_energy(&self) -> f64 {
        let s = &self.spheres;
        let spheres: f64 = (0..s.len())
            .map(|k| {
                0.5 * s.mass[k] * s.velocity[k].length_squared()
                    + 0.5 * s.inertia[k] * s.spin[k].length_squared()
            })
            .sum();
        spheres + (0..self.capsules.len()).map(|k| self.capsules.kinetic_energy(k)).sum::<f64>()
    }

    /// Number of sphere–sphere and sphere–wall contacts active in the last step.
    pub fn active_contacts(&self) -> (usize, usize) {
        (self.pairs.history.iter().filter(|h| h.active).count(), self.wall_contacts.active_count())
    }

    /// Number of neighbour pairs in the Verlet list.
    pub fn neighbour_pairs(&self) -> usize {
        self.pairs.len()
    }
}

/// Read-only views for outputs (probes never change the physics).
impl World {
    /// Whether the last step kept its loads for the outputs (`step_keeping_loads_if`): the
    /// sphere-pair forces that `contact_force_magnitudes` and `for_each_pair_force` read,
    /// and each sphere's unbalanced force and moment (`Spheres::force`, `torque`).
    pub fn loads_kept(&self) -> bool {
        self.pairs.force2_kept
    }

    /// Σ|F_c| over each sphere's contacts (pairs with their bonds, walls) in the last step
    /// (which must have kept its pair forces: `loads_kept`).
    pub fn contact_force_magnitudes(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.spheres.len()];
        for k in 0..self.pairs.len() {
            let f = self.pairs.force2(k).length();
            m[self.pairs.end1[k] as usize] += f;
            m[self.pairs.end2[k] as usize] += f;
        }
        for (k, o) in self.wall_contacts.out.iter().enumerate() {
            m[self.wall_contacts.sphere[k] as usize] += o.force2.length();
        }
        m
    }

    /// Broken bonds each sphere took part in.
    pub fn broken_bonds_per_sphere(&self) -> Vec<u32> {
        let mut n = vec![0; self.spheres.len()];
        for k in 0..self.bonds.len() {
            if self.bonds.status[k] != crate::bonds::BondStatus::Bonded {
                n[self.bonds.end1[k] as usize] += 1;
                n[self.bonds.end2[k] as usize] += 1;
            }
        }
        n
    }

    /// A wall's surface as triangles in world coordinates (infinite planes: `None`).
    pub fn wall_triangles(&self, wall: usize) -> Option<(Vec<DVec3>, Vec<[u32; 3]>)> {
        match &self.walls[wall].shape {
            crate::body::WallShape::Plane { .. } => None,
            crate::body::WallShape::Rect { center, u, v, half_u, half_v } => {
                let (a, b) = (*u * *half_u, *v * *half_v);
                let c = *center;
                Some((vec![c - a - b, c + a - b, c + a + b, c - a + b], vec![[0, 1, 2], [0, 2, 3]]))
            }
            crate::body::WallShape::Mesh(m) => Some((m.world_vertices(), m.data.triangles.clone())),
        }
    }
}
