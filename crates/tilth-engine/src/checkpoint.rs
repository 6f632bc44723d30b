//! Engine state as bytes, for checkpoints and saved soil bins: everything that evolves
//! (spheres, capsules, contact and bond history, the neighbour list in its exact order so
//! force sums keep their order, wall poses, time, the rebuild schedule), so that a restored
//! world continues bit-identically. What the scenario defines (materials, models, wall
//! geometry) is rebuilt by the caller and only checked.
//!
//! Layout: `version` (u32 LE) · `checksum` (u64 LE, FNV-1a 64 of the compressed body) ·
//! `body length` (u64 LE, uncompressed) · body. The body is the [`State`] below in postcard
//! (serde, floats as their raw 8 bytes, integers as varints), compressed with zstd. The file
//! container (header, atomic write) belongs to the caller.

use std::borrow::Cow;
use std::io::Read;

use serde::{Deserialize, Serialize};

use crate::anchors::Anchors;
use crate::body::{Capsules, Spheres, Wall, WallShape};
use crate::bonds::{BondBreak, Bonds};
use crate::contact::capsule::{CapsuleContacts, MAX_CAPSULE_WALL_CONTACTS};
use crate::contact::{PairList, PairOut, WallContacts, WallHistory, MAX_WALL_CONTACTS, NO_BOND};
use crate::error::EngineError;
use crate::hash::fnv1a64;
use crate::world::{CapsuleListClock, World};
use glam::{DQuat, DVec3};

/// Version of the state encoding; bump on any change (4: hand-written little-endian bytes;
/// 5: postcard + zstd; 6: the sphere–wall shell-crossing count in the state, then the
/// walls' load integrals; 7: then the capsule lists' own schedule; 8: then the anchors).
/// Versions 6 and 7 are still read: their capsule lists (6) were always made with the
/// sphere lists, and they had no anchors.
pub const STATE_VERSION: u32 = 8;

/// zstd level: 3 (zstd's default) packs a soil bin about as well as 9 at a fraction of the time.
const ZSTD_LEVEL: i32 = 3;

const HEADER: usize = 4 + 8 + 8;

/// Pose of one wall: its geometry is the scenario's, only where it is now is saved.
#[derive(Serialize, Deserialize)]
enum Pose {
    Plane { point: DVec3, normal: DVec3 },
    Rect { center: DVec3, u: DVec3, v: DVec3, half_u: f64, half_v: f64 },
    Mesh { triangles: u64, rotation: DQuat, translation: DVec3 },
}

#[derive(Serialize, Deserialize)]
struct WallState {
    pose: Pose,
    velocity: DVec3,
    spin: DVec3,
    center_of_rotation: DVec3,
    force: DVec3,
    moment: DVec3,
}

/// A wall's load integrals (`Wall::impulse`, `angular_impulse`, `work`), since version 6.
#[derive(Clone, Copy, Serialize, Deserialize)]
struct WallLoad {
    impulse: DVec3,
    angular_impulse: DVec3,
    work: f64,
}

/// Version 8: the state followed by the walls' load integrals, the capsule lists'
/// schedule and the anchors. (Version 5 is not read: its state lacks the shell-crossing
/// count; a saved bin of it is rebuilt, a checkpoint refused.)
#[derive(Serialize, Deserialize)]
struct Saved<'a> {
    state: State<'a>,
    wall_loads: Vec<WallLoad>,
    capsule_lists: CapsuleListClock,
    anchors: Cow<'a, Anchors>,
}

/// Version 7: as 8 without the anchors.
#[derive(Deserialize)]
struct SavedV7<'a> {
    state: State<'a>,
    wall_loads: Vec<WallLoad>,
    capsule_lists: CapsuleListClock,
}

/// Version 6: as 7 without the capsule lists' schedule.
#[derive(Deserialize)]
struct SavedV6<'a> {
    state: State<'a>,
    wall_loads: Vec<WallLoad>,
}

/// Everything saved. Borrowed from the world when saving, owned when restoring.
#[derive(Serialize, Deserialize)]
struct State<'a> {
    time: f64,
    steps: u64,
    dt: f64,
    rebuilds: u64,
    max_displacement: f64,
    wall_travel: f64,
    skin: f64,
    speed_limit: f64,
    next_id: u32,
    prepared: bool,
    /// (local damping, density) per material: both may be set after the scenario's values.
    materials: Vec<(f64, f64)>,
    spheres: Cow<'a, Spheres>,
    walls: Vec<WallState>,
    pairs: Cow<'a, PairList>,
    wall_contacts: Cow<'a, WallContacts>,
    bonds: Cow<'a, Bonds>,
    bond_breaks: Cow<'a, [BondBreak]>,
    next_capsule_id: u32,
    capsules: Cow<'a, Capsules>,
    capsule_contacts: Cow<'a, CapsuleContacts>,
}

fn corrupt(what: &str) -> EngineError {
    EngineError::Invalid(format!("checkpoint state is damaged or incomplete ({what})"))
}

fn mismatch(what: &str) -> EngineError {
    EngineError::Invalid(format!("checkpoint does not fit this scenario: {what} differ"))
}

/// Every column of one structure of arrays has `n` entries.
fn columns(what: &str, n: usize, lens: &[usize]) -> Result<(), EngineError> {
    if lens.iter().all(|&l| l == n) {
        Ok(())
    } else {
        Err(corrupt(what))
    }
}

/// `start` is an offset column over `len` entries (`start[k]..start[k+1]`): from 0, never
/// decreasing, ending at `len` — the step loop slices with it unchecked.
fn offsets(what: &str, start: &[u32], len: usize) -> Result<(), EngineError> {
    let ok = start.first() == Some(&0)
        && start.windows(2).all(|w| w[0] <= w[1])
        && start.last().map(|&l| l as usize) == Some(len);
    if ok {
        Ok(())
    } else {
        Err(corrupt(what))
    }
}

/// Triangle lists of mesh contacts name triangles of their wall's mesh (none for a plane
/// or rectangle).
fn triangles_exist(walls: &[Wall], wall: &[u16], tri_start: &[u32], tris: &[u32]) -> bool {
    (0..wall.len()).all(|e| {
        let count = match &walls[wall[e] as usize].shape {
            WallShape::Mesh(m) => m.data.triangles.len(),
            _ => 0,
        };
        tris[tri_start[e] as usize..tri_start[e + 1] as usize].iter().all(|&t| (t as usize) < count)
    })
}

fn pose_of(w: &Wall) -> WallState {
    let pose = match &w.shape {
        WallShape::Plane { point, normal } => Pose::Plane { point: *point, normal: *normal },
        WallShape::Rect { center, u, v, half_u, half_v } => {
            Pose::Rect { center: *center, u: *u, v: *v, half_u: *half_u, half_v: *half_v }
        }
        WallShape::Mesh(m) => Pose::Mesh {
            triangles: m.data.triangles.len() as u64,
            rotation: m.rotation,
            translation: m.translation,
        },
    };
    WallState {
        pose,
        velocity: w.velocity,
        spin: w.spin,
        center_of_rotation: w.center_of_rotation,
        force: w.force,
        moment: w.moment,
    }
}

/// Puts the saved pose and motion on `w` (a wall of the same kind, from the scenario).
fn apply_pose(w: &mut Wall, saved: &WallState) -> Result<(), EngineError> {
    match (&mut w.shape, &saved.pose) {
        (WallShape::Plane { point, normal }, Pose::Plane { point: p, normal: n }) => {
            (*point, *normal) = (*p, *n);
        }
        (
            WallShape::Rect { center, u, v, half_u, half_v },
            Pose::Rect { center: c, u: su, v: sv, half_u: hu, half_v: hv },
        ) => {
            (*center, *u, *v, *half_u, *half_v) = (*c, *su, *sv, *hu, *hv);
        }
        (WallShape::Mesh(m), Pose::Mesh { triangles, rotation, translation }) => {
            if *triangles != m.data.triangles.len() as u64 {
                return Err(mismatch(&format!("the triangle counts of wall '{}'", w.name)));
            }
            m.rotation = *rotation;
            m.translation = *translation;
        }
        _ => return Err(mismatch(&format!("the kinds of wall '{}'", w.name))),
    }
    w.velocity = saved.velocity;
    w.spin = saved.spin;
    w.set_center_of_rotation(saved.center_of_rotation);
    w.force = saved.force;
    w.moment = saved.moment;
    Ok(())
}

fn same_kind(shape: &WallShape, pose: &Pose) -> bool {
    matches!(
        (shape, pose),
        (WallShape::Plane { .. }, Pose::Plane { .. })
            | (WallShape::Rect { .. }, Pose::Rect { .. })
            | (WallShape::Mesh(_), Pose::Mesh { .. })
    )
}

/// Checks the header and checksum, decompresses and decodes.
fn decode(bytes: &[u8]) -> Result<Saved<'static>, EngineError> {
    let word = |at: usize, n: usize| bytes.get(at..at + n).ok_or_else(|| corrupt("truncated"));
    let version = u32::from_le_bytes(word(0, 4)?.try_into().unwrap());
    if !(6..=STATE_VERSION).contains(&version) {
        return Err(EngineError::Invalid(format!(
            "checkpoint state version {version} is not supported (this build reads versions 6 to {STATE_VERSION})"
        )));
    }
    let checksum = u64::from_le_bytes(word(4, 8)?.try_into().unwrap());
    let length = u64::from_le_bytes(word(12, 8)?.try_into().unwrap());
    let body = &bytes[HEADER.min(bytes.len())..];
    if fnv1a64(body) != checksum {
        return Err(corrupt("checksum"));
    }
    // read at most one byte past the stated length: a damaged length cannot make it
    // allocate more than the data holds
    let mut raw = Vec::new();
    zstd::stream::read::Decoder::new(body)
        .and_then(|d| d.take(length.saturating_add(1)).read_to_end(&mut raw))
        .map_err(|_| corrupt("compressed body"))?;
    if raw.len() as u64 != length {
        return Err(corrupt("body length"));
    }
    if version == 6 {
        // the capsule lists were made with the sphere lists, and the one displacement saved
        // was the larger of spheres' and capsules'
        let old: SavedV6 = postcard::from_bytes(&raw).map_err(|e| corrupt(&format!("body: {e}")))?;
        let capsule_lists = CapsuleListClock {
            displacement: old.state.max_displacement,
            wall_travel: old.state.wall_travel,
            sphere_drift_at_build: 0.0,
            rebuilds: 0,
        };
        let anchors = Cow::Owned(Anchors::default());
        return Ok(Saved { state: old.state, wall_loads: old.wall_loads, capsule_lists, anchors });
    }
    if version == 7 {
        let old: SavedV7 = postcard::from_bytes(&raw).map_err(|e| corrupt(&format!("body: {e}")))?;
        let anchors = Cow::Owned(Anchors::default());
        return Ok(Saved {
            state: old.state,
            wall_loads: old.wall_loads,
            capsule_lists: old.capsule_lists,
            anchors,
        });
    }
    postcard::from_bytes(&raw).map_err(|e| corrupt(&format!("body: {e}")))
}

impl World {
    /// Encodes the evolving state (see the module docs).
    pub fn save_state(&self) -> Vec<u8> {
        let state = State {
            time: self.time,
            steps: self.steps,
            dt: self.dt,
            rebuilds: self.rebuilds,
            max_displacement: self.max_displacement,
            wall_travel: self.wall_travel,
            skin: self.skin,
            speed_limit: self.speed_limit,
            next_id: self.next_id,
            prepared: self.prepared,
            materials: (0..self.materials.len())
                .map(|m| {
                    let mat = self.materials.get(m as u16);
                    (mat.local_damping, mat.density)
                })
                .collect(),
            spheres: Cow::Borrowed(&self.spheres),
            walls: self.walls.iter().map(pose_of).collect(),
            pairs: Cow::Borrowed(&self.pairs),
            wall_contacts: Cow::Borrowed(&self.wall_contacts),
            bonds: Cow::Borrowed(&self.bonds),
            bond_breaks: Cow::Borrowed(&self.bond_breaks),
            next_capsule_id: self.next_capsule_id,
            capsules: Cow::Borrowed(&self.capsules),
            capsule_contacts: Cow::Borrowed(&self.capsule_contacts),
        };
        let wall_loads = self
            .walls
            .iter()
            .map(|w| WallLoad { impulse: w.impulse, angular_impulse: w.angular_impulse, work: w.work })
            .collect();
        let saved = Saved {
            state,
            wall_loads,
            capsule_lists: self.capsule_lists,
            anchors: Cow::Borrowed(&self.anchors),
        };
        let raw = postcard::to_allocvec(&saved).expect("the state has only serialisable types");
        let body = zstd::bulk::compress(&raw, ZSTD_LEVEL).expect("compression into memory");
        let mut out = Vec::with_capacity(HEADER + body.len());
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(&fnv1a64(&body).to_le_bytes());
        out.extend_from_slice(&(raw.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }

    /// Restores the state saved by `save_state` into a world built from the same
    /// scenario (same materials, models and walls). Refuses states of another version or
    /// that do not fit this world.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<(), EngineError> {
        self.restore_state_keeping_walls(bytes, &[])
    }

    /// `restore_state`, except that the walls listed in `keep` (indices) keep their own
    /// pose and motion: a saved soil bin reused under other tools. Those walls must be
    /// of the same kind; a kept mesh may have another triangle count.
    pub fn restore_state_keeping_walls(&mut self, bytes: &[u8], keep: &[usize]) -> Result<(), EngineError> {
        let Saved { state: mut st, wall_loads, capsule_lists, anchors } = decode(bytes)?;
        if st.materials.len() != self.materials.len() {
            return Err(mismatch("the material counts"));
        }
        if st.walls.len() != self.walls.len() {
            return Err(mismatch("the wall counts"));
        }
        if !wall_loads.is_empty() && wall_loads.len() != st.walls.len() {
            return Err(corrupt("wall load integrals"));
        }
        let mut walls = self.walls.clone();
        for (wi, (w, saved)) in walls.iter_mut().zip(&st.walls).enumerate() {
            if keep.contains(&wi) {
                if !same_kind(&w.shape, &saved.pose) {
                    return Err(mismatch(&format!("the kinds of wall '{}'", w.name)));
                }
            } else {
                apply_pose(w, saved)?;
                if let Some(l) = wall_loads.get(wi) {
                    (w.impulse, w.angular_impulse, w.work) = (l.impulse, l.angular_impulse, l.work);
                }
            }
        }
        self.check_bodies(&st)?;
        self.check_contacts(&mut st)?;
        let a = &anchors;
        #[rustfmt::skip]
        columns("anchors", a.capsule.len(), &[a.sphere.len(), a.local.len(), a.rest.len(), a.stiffness.len(),
            a.damping.len(), a.strength.len(), a.intact.len(), a.force.len(), a.broke_at.len()])?;
        let (n, nc) = (st.spheres.id.len() as u32, st.capsules.id.len() as u32);
        if !(0..a.len()).all(|k| a.capsule[k] < nc && a.sphere[k] < n) {
            return Err(corrupt("anchor"));
        }
        // all checks passed: commit
        for (m, &(a, rho)) in st.materials.iter().enumerate() {
            self.materials.set_local_damping(m as u16, a)?;
            // densities may have been set from a bulk density (Eq. 6.2); wall-only
            // materials carry none
            if rho > 0.0 {
                self.materials.set_density(m as u16, rho)?;
            }
        }
        self.damping_of_material = st.materials.iter().map(|m| m.0).collect();
        self.walls = walls;
        self.commit(st, keep);
        self.capsule_lists = capsule_lists;
        self.anchors = anchors.into_owned();
        Ok(())
    }

    /// Sphere, capsule and bond columns have their lengths and valid material indices.
    fn check_bodies(&self, st: &State) -> Result<(), EngineError> {
        let s = &st.spheres;
        let n = s.id.len();
        #[rustfmt::skip]
        columns("spheres", n, &[s.position.len(), s.velocity.len(), s.spin.len(), s.radius.len(),
            s.mass.len(), s.inertia.len(), s.material.len(), s.fixity.len(), s.force.len(),
            s.torque.len(), s.applied_force.len(), s.position_at_build.len(), s.initial_position.len()])?;
        if s.material.iter().any(|&m| m as usize >= self.materials.len()) {
            return Err(corrupt("sphere material"));
        }
        let c = &st.capsules;
        #[rustfmt::skip]
        columns("capsules", c.id.len(), &[c.position.len(), c.velocity.len(), c.orientation.len(),
            c.angular_momentum.len(), c.spin.len(), c.radius.len(), c.half_length.len(), c.mass.len(),
            c.inertia_transverse.len(), c.inertia_axial.len(), c.material.len(), c.mass_model.len(),
            c.tag.len(), c.force.len(), c.torque.len(), c.initial_position.len(),
            c.position_at_build.len(), c.axis_at_build.len()])?;
        if c.material.iter().any(|&m| m as usize >= self.materials.len()) {
            return Err(corrupt("capsule material"));
        }
        let b = &st.bonds;
        let models = self.materials.models().len();
        columns("bonds", b.end1.len(), &[b.end2.len(), b.model.len(), b.status.len(), b.load.len()])?;
        let ok = |a: u32, e: u32, m: u16| (a as usize) < n && (e as usize) < n && (m as usize) < models;
        if !(0..b.end1.len()).all(|k| ok(b.end1[k], b.end2[k], b.model[k])) {
            return Err(corrupt("bond"));
        }
        Ok(())
    }

    /// Contact lists have their lengths and indices within the bodies, walls and models;
    /// history counts are clamped to the slots there are.
    fn check_contacts(&self, st: &mut State) -> Result<(), EngineError> {
        let (n, nc, nb) = (st.spheres.id.len(), st.capsules.id.len(), st.bonds.end1.len());
        let (nw, models) = (self.walls.len(), self.materials.models().len());
        let model = |m: &[u16]| m.iter().all(|&m| (m as usize) < models);
        let below = |x: &[u32], n: usize| x.iter().all(|&i| (i as usize) < n);
        let p = &st.pairs;
        columns("pair", p.end1.len(), &[p.end2.len(), p.model.len(), p.bond.len(), p.history.len()])?;
        if !(below(&p.end1, n) && below(&p.end2, n) && model(&p.model)) {
            return Err(corrupt("pair"));
        }
        if p.bond.iter().any(|&b| b != NO_BOND && b as usize >= nb) {
            return Err(corrupt("pair bond index"));
        }
        let c = st.wall_contacts.to_mut();
        columns("wall contact", c.sphere.len(), &[c.wall.len(), c.model.len(), c.history.len()])?;
        if !(below(&c.sphere, n) && c.wall.iter().all(|&w| (w as usize) < nw) && model(&c.model)) {
            return Err(corrupt("wall contact"));
        }
        if c.tri_start.is_empty() {
            c.tri_start.push(0);
        }
        if c.start.len() != n + 1 || c.tri_start.len() != c.sphere.len() + 1 {
            return Err(corrupt("wall contact index"));
        }
        offsets("wall contact index", &c.start, c.sphere.len())?;
        offsets("wall contact triangles", &c.tri_start, c.tris.len())?;
        if !triangles_exist(&self.walls, &c.wall, &c.tri_start, &c.tris) {
            return Err(corrupt("wall contact triangle"));
        }
        c.history.iter_mut().for_each(|h| h.count = h.count.min(MAX_WALL_CONTACTS as u8));
        let cc = st.capsule_contacts.to_mut();
        let l = &cc.spheres;
        columns(
            "capsule–sphere contact",
            l.capsule.len(),
            &[l.sphere.len(), l.model.len(), l.history.len()],
        )?;
        if !(below(&l.capsule, nc) && below(&l.sphere, n) && model(&l.model)) {
            return Err(corrupt("capsule–sphere contact"));
        }
        if !(l.start.is_empty() || l.start.len() == n + 1) {
            return Err(corrupt("capsule–sphere index"));
        }
        if !l.start.is_empty() {
            offsets("capsule–sphere index", &l.start, l.capsule.len())?;
        }
        let l = &cc.pairs;
        columns("capsule–capsule contact", l.a.len(), &[l.b.len(), l.model.len(), l.history.len()])?;
        if !(below(&l.a, nc) && below(&l.b, nc) && model(&l.model)) {
            return Err(corrupt("capsule–capsule contact"));
        }
        let l = &mut cc.walls;
        columns("capsule–wall contact", l.capsule.len(), &[l.wall.len(), l.model.len(), l.history.len()])?;
        if !(below(&l.capsule, nc) && l.wall.iter().all(|&w| (w as usize) < nw) && model(&l.model)) {
            return Err(corrupt("capsule–wall contact"));
        }
        if !(l.tri_start.is_empty() && l.capsule.is_empty() || l.tri_start.len() == l.capsule.len() + 1) {
            return Err(corrupt("capsule–wall index"));
        }
        if !l.tri_start.is_empty() {
            offsets("capsule–wall triangles", &l.tri_start, l.tris.len())?;
            if !triangles_exist(&self.walls, &l.wall, &l.tri_start, &l.tris) {
                return Err(corrupt("capsule–wall triangle"));
            }
        }
        l.history.iter_mut().for_each(|h| h.count = h.count.min(MAX_CAPSULE_WALL_CONTACTS as u8));
        Ok(())
    }

    /// Moves a checked state into the world and rebuilds what is derived from it (scratch
    /// outputs, pair groups, bond adjacency); contacts with kept walls are dropped.
    fn commit(&mut self, st: State, keep: &[usize]) {
        let n = st.spheres.id.len();
        let mut bonds = st.bonds.into_owned();
        bonds.fresh = vec![None; bonds.end1.len()];
        bonds.adjacency.build(n, &bonds.end1, &bonds.end2);
        let mut p = st.pairs.into_owned();
        // saved grouped by end 1: the stable grouping keeps the order, rebuilds the rest
        p.group(n);
        let mut c = st.wall_contacts.into_owned();
        c.out = vec![PairOut::default(); c.sphere.len()];
        let mut cc = st.capsule_contacts.into_owned();
        cc.spheres.out = vec![PairOut::default(); cc.spheres.capsule.len()];
        cc.pairs.out = vec![PairOut::default(); cc.pairs.a.len()];
        cc.walls.out = vec![PairOut::default(); cc.walls.capsule.len()];
        if !keep.is_empty() {
            // contacts with the kept walls belong to their old pose: drop them, and let the
            // next step rebuild the lists against the walls as they are now
            for k in 0..c.sphere.len() {
                if keep.contains(&(c.wall[k] as usize)) {
                    c.history[k] = WallHistory::default();
                }
            }
            for k in 0..cc.walls.capsule.len() {
                if keep.contains(&(cc.walls.wall[k] as usize)) {
                    cc.walls.history[k] = Default::default();
                }
            }
        }
        self.spheres = st.spheres.into_owned();
        self.bonds = bonds;
        self.pairs = p;
        self.wall_contacts = c;
        self.bond_breaks = st.bond_breaks.into_owned();
        self.capsules = st.capsules.into_owned();
        self.capsule_contacts = cc;
        self.next_capsule_id = st.next_capsule_id;
        self.time = st.time;
        self.steps = st.steps;
        self.dt = st.dt;
        self.rebuilds = st.rebuilds;
        self.max_displacement = st.max_displacement;
        self.wall_travel = st.wall_travel;
        self.skin = st.skin;
        self.speed_limit = st.speed_limit;
        self.next_id = st.next_id;
        self.prepared = st.prepared && keep.is_empty();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::SphereInit;
    use crate::material::{ContactModel, LinearParams, Material, MaterialTable};
    use crate::world::{Settings, Timestep};

    /// A sphere pressed on a plate for 100 steps: the plate has load integrals.
    fn world() -> World {
        let mut t = MaterialTable::new();
        let b = t.add_material(Material { name: "b".into(), density: 2650.0, local_damping: 0.0 }).unwrap();
        let m = ContactModel { linear: LinearParams::stiff(1e5, 1e5), bond: None };
        t.set_model(b, b, m);
        let settings = Settings { timestep: Timestep::Fixed(1e-5), ..Settings::default() };
        let mut w = World::new(t, settings);
        w.add_wall(Wall::new("floor", WallShape::Plane { point: DVec3::ZERO, normal: DVec3::Z }, b)).unwrap();
        w.add_sphere(SphereInit::at(DVec3::new(0.0, 0.0, 0.0049), 0.005, b)).unwrap();
        w
    }

    /// The load integrals round-trip; another version is refused by name.
    #[test]
    fn load_integrals_round_trip_and_other_versions_are_refused() {
        let mut a = world();
        a.run_steps(100).unwrap();
        let impulse = a.walls[0].impulse;
        assert!(impulse.z < 0.0 && a.walls[0].work == 0.0);
        let bytes = a.save_state();
        let mut b = world();
        b.restore_state(&bytes).unwrap();
        assert_eq!(b.walls[0].impulse, impulse);
        let mut v5 = bytes.clone();
        v5[..4].copy_from_slice(&5u32.to_le_bytes());
        let e = world().restore_state(&v5).unwrap_err().to_string();
        assert!(e.contains("state version 5 is not supported"), "{e}");
    }

    /// A version-6 state (no capsule-list schedule) is read: the world continues as it
    /// would from the same state in version 7 with the schedule a v6 world had (capsule
    /// lists made with the sphere lists).
    #[test]
    fn a_version_6_state_is_read() {
        let mut a = world();
        a.run_steps(37).unwrap();
        let v7 = a.save_state();
        // the v6 body is the v7 body less its last field
        let raw = zstd::bulk::decompress(&v7[HEADER..], 1 << 24).unwrap();
        let tail = postcard::to_allocvec(&a.capsule_lists).unwrap().len();
        let raw6 = &raw[..raw.len() - tail];
        let body = zstd::bulk::compress(raw6, ZSTD_LEVEL).unwrap();
        let mut v6 = Vec::new();
        v6.extend_from_slice(&6u32.to_le_bytes());
        v6.extend_from_slice(&fnv1a64(&body).to_le_bytes());
        v6.extend_from_slice(&(raw6.len() as u64).to_le_bytes());
        v6.extend_from_slice(&body);
        let mut b = world();
        b.restore_state(&v6).unwrap();
        assert_eq!(b.state_hash(), a.state_hash());
        assert_eq!(b.capsule_lists.displacement, a.max_displacement);
        assert_eq!(b.capsule_lists.wall_travel, a.wall_travel);
        a.run_steps(50).unwrap();
        b.run_steps(50).unwrap();
        assert_eq!(b.state_hash(), a.state_hash());
    }
}
