//! Engine state as bytes, for checkpoints: everything that evolves (spheres, capsules, contact and
//! bond history, the neighbour list in its exact order, wall poses, time, the rebuild
//! schedule), so that a restored world continues bit-identically. What the scenario
//! defines (materials, models, wall geometry) is rebuilt by the caller and only checked.
//! Plain little-endian encoding; the file container (header, checksum, atomic write)
//! belongs to the caller.

use crate::body::mesh::FeatureKey;
use crate::body::{Capsules, MassModel, WallShape};
use crate::bonds::{BondStatus, Bonds};
use crate::contact::capsule::{CapsuleContacts, CapsuleWallHistory, MAX_CAPSULE_WALL_CONTACTS};
use crate::contact::{
    PairHistory, PairList, PairOut, WallContacts, WallHistory, WallSlot, MAX_WALL_CONTACTS,
};
use crate::error::EngineError;
use crate::law::linear::LinearState;
use crate::law::parallel_bond::{BondLoad, Failure};
use crate::world::World;
use glam::{DQuat, DVec3};

/// Version of the state encoding; bump on any change.
pub const STATE_VERSION: u32 = 4;

#[derive(Default)]
struct Enc(Vec<u8>);

impl Enc {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn v(&mut self, v: DVec3) {
        self.f(v.x);
        self.f(v.y);
        self.f(v.z);
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn hist(&mut self, h: &PairHistory) {
        self.f(h.linear.normal);
        self.v(h.linear.shear);
        self.u8(h.linear.slip as u8 | (h.active as u8) << 1);
    }
}

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

fn corrupt(what: &str) -> EngineError {
    EngineError::Invalid(format!("checkpoint state is damaged or incomplete ({what})"))
}

impl Dec<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], EngineError> {
        let s = self.b.get(self.at..self.at + n).ok_or_else(|| corrupt("truncated"))?;
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, EngineError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, EngineError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, EngineError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f(&mut self) -> Result<f64, EngineError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn v(&mut self) -> Result<DVec3, EngineError> {
        Ok(DVec3::new(self.f()?, self.f()?, self.f()?))
    }
    /// A length, bounded by what the remaining bytes could hold.
    fn len(&mut self, min_item: usize) -> Result<usize, EngineError> {
        let n = self.u64()? as usize;
        if n.saturating_mul(min_item.max(1)) > self.b.len() - self.at {
            return Err(corrupt("impossible length"));
        }
        Ok(n)
    }
    fn hist(&mut self) -> Result<PairHistory, EngineError> {
        let normal = self.f()?;
        let shear = self.v()?;
        let flags = self.u8()?;
        Ok(PairHistory {
            linear: LinearState { normal, shear, slip: flags & 1 != 0 },
            active: flags & 2 != 0,
        })
    }
}

impl World {
    /// Encodes the evolving state (see the module docs).
    pub fn save_state(&self) -> Vec<u8> {
        let mut e = Enc::default();
        e.u32(STATE_VERSION);
        e.f(self.time);
        e.u64(self.steps);
        e.f(self.dt);
        e.u64(self.rebuilds);
        e.f(self.max_displacement);
        e.f(self.wall_travel);
        e.f(self.skin);
        e.f(self.speed_limit);
        e.u32(self.next_id);
        e.u8(self.prepared as u8);
        e.len(self.materials.len());
        for m in 0..self.materials.len() {
            let mat = self.materials.get(m as u16);
            e.f(mat.local_damping);
            e.f(mat.density);
        }
        let s = &self.spheres;
        e.len(s.len());
        for k in 0..s.len() {
            e.u32(s.id[k]);
            e.v(s.position[k]);
            e.v(s.velocity[k]);
            e.v(s.spin[k]);
            e.f(s.radius[k]);
            e.f(s.mass[k]);
            e.f(s.inertia[k]);
            e.u32(s.material[k] as u32);
            e.u8(s.fixity[k]);
            e.v(s.force[k]);
            e.v(s.torque[k]);
            e.v(s.applied_force[k]);
            e.v(s.position_at_build[k]);
            e.v(s.initial_position[k]);
        }
        e.len(self.walls.len());
        for w in &self.walls {
            match &w.shape {
                WallShape::Plane { point, normal } => {
                    e.u8(0);
                    e.v(*point);
                    e.v(*normal);
                }
                WallShape::Rect { center, u, v, half_u, half_v } => {
                    e.u8(1);
                    e.v(*center);
                    e.v(*u);
                    e.v(*v);
                    e.f(*half_u);
                    e.f(*half_v);
                }
                WallShape::Mesh(m) => {
                    e.u8(2);
                    e.len(m.data.triangles.len());
                    for x in m.rotation.to_array() {
                        e.f(x);
                    }
                    e.v(m.translation);
                }
            }
            e.v(w.velocity);
            e.v(w.spin);
            e.v(w.center_of_rotation);
            e.v(w.force);
            e.v(w.moment);
        }
        let p = &self.pairs;
        e.len(p.len());
        for k in 0..p.len() {
            e.u32(p.end1[k]);
            e.u32(p.end2[k]);
            e.u32(p.model[k] as u32);
            e.u32(p.bond[k]);
            e.hist(&p.history[k]);
        }
        let c = &self.wall_contacts;
        e.len(c.len());
        for k in 0..c.len() {
            e.u32(c.sphere[k]);
            e.u32(c.wall[k] as u32);
            e.u32(c.model[k] as u32);
            let h = &c.history[k];
            e.u8(h.count);
            for i in 0..MAX_WALL_CONTACTS {
                e.u64(h.keys[i].0);
                e.hist(&h.slots[i].history);
                e.v(h.slots[i].normal_prev);
            }
            e.u32(c.tri_start[k]);
        }
        e.len(c.start.len());
        for &x in &c.start {
            e.u32(x);
        }
        e.u32(*c.tri_start.last().unwrap_or(&0));
        e.len(c.tris.len());
        for &t in &c.tris {
            e.u32(t);
        }
        let b = &self.bonds;
        e.len(b.len());
        for k in 0..b.len() {
            e.u32(b.end1[k]);
            e.u32(b.end2[k]);
            e.u32(b.model[k] as u32);
            e.u8(b.status[k].pfc_state());
            let l = &b.load[k];
            e.f(l.normal);
            e.v(l.shear);
            e.f(l.twist);
            e.v(l.bend);
        }
        e.len(self.bond_breaks.len());
        for br in &self.bond_breaks {
            e.f(br.time);
            e.v(br.position);
            e.u8(matches!(br.mode, Failure::Shear) as u8);
            e.u32(br.ids.0);
            e.u32(br.ids.1);
        }
        self.save_capsules(&mut e);
        e.0
    }

    fn save_capsules(&self, e: &mut Enc) {
        let c = &self.capsules;
        e.u32(self.next_capsule_id);
        e.len(c.len());
        for k in 0..c.len() {
            e.u32(c.id[k]);
            e.v(c.position[k]);
            e.v(c.velocity[k]);
            for x in c.orientation[k].to_array() {
                e.f(x);
            }
            e.v(c.angular_momentum[k]);
            e.v(c.spin[k]);
            e.f(c.radius[k]);
            e.f(c.half_length[k]);
            e.f(c.mass[k]);
            e.f(c.inertia_transverse[k]);
            e.f(c.inertia_axial[k]);
            e.u32(c.material[k] as u32);
            e.u8(matches!(c.mass_model[k], MassModel::Capsule) as u8);
            e.u32(c.tag[k]);
            e.v(c.force[k]);
            e.v(c.torque[k]);
            e.v(c.initial_position[k]);
            e.v(c.position_at_build[k]);
            e.v(c.axis_at_build[k]);
        }
        let cc = &self.capsule_contacts;
        let slot = |e: &mut Enc, s: &WallSlot| {
            e.hist(&s.history);
            e.v(s.normal_prev);
        };
        let l = &cc.spheres;
        e.len(l.capsule.len());
        for k in 0..l.capsule.len() {
            e.u32(l.capsule[k]);
            e.u32(l.sphere[k]);
            e.u32(l.model[k] as u32);
            slot(e, &l.history[k]);
        }
        e.len(l.start.len());
        for &x in &l.start {
            e.u32(x);
        }
        let l = &cc.pairs;
        e.len(l.a.len());
        for k in 0..l.a.len() {
            e.u32(l.a[k]);
            e.u32(l.b[k]);
            e.u32(l.model[k] as u32);
            slot(e, &l.history[k]);
        }
        let l = &cc.walls;
        e.len(l.capsule.len());
        for k in 0..l.capsule.len() {
            e.u32(l.capsule[k]);
            e.u32(l.wall[k] as u32);
            e.u32(l.model[k] as u32);
            let h = &l.history[k];
            e.u8(h.count);
            for i in 0..MAX_CAPSULE_WALL_CONTACTS {
                e.u8(h.parts[i]);
                e.u64(h.keys[i].0);
                slot(e, &h.slots[i]);
            }
        }
        e.len(l.tri_start.len());
        for &x in &l.tri_start {
            e.u32(x);
        }
        e.len(l.tris.len());
        for &t in &l.tris {
            e.u32(t);
        }
        e.u64(cc.piercings);
    }

    fn restore_capsules(
        &self,
        d: &mut Dec,
        n_spheres: usize,
    ) -> Result<(u32, Capsules, CapsuleContacts), EngineError> {
        let models = self.materials.models().len() as u32;
        let next_id = d.u32()?;
        let nc = d.len(200)?;
        let mut c = Capsules::default();
        for _ in 0..nc {
            c.id.push(d.u32()?);
            c.position.push(d.v()?);
            c.velocity.push(d.v()?);
            c.orientation.push(DQuat::from_array([d.f()?, d.f()?, d.f()?, d.f()?]));
            c.angular_momentum.push(d.v()?);
            c.spin.push(d.v()?);
            c.radius.push(d.f()?);
            c.half_length.push(d.f()?);
            c.mass.push(d.f()?);
            c.inertia_transverse.push(d.f()?);
            c.inertia_axial.push(d.f()?);
            let m = d.u32()?;
            if m as usize >= self.materials.len() {
                return Err(corrupt("capsule material"));
            }
            c.material.push(m as u16);
            c.mass_model.push(if d.u8()? == 1 { MassModel::Capsule } else { MassModel::Cylinder });
            c.tag.push(d.u32()?);
            c.force.push(d.v()?);
            c.torque.push(d.v()?);
            c.initial_position.push(d.v()?);
            c.position_at_build.push(d.v()?);
            c.axis_at_build.push(d.v()?);
        }
        let slot = |d: &mut Dec| -> Result<WallSlot, EngineError> {
            Ok(WallSlot { history: d.hist()?, normal_prev: d.v()? })
        };
        let mut cc = CapsuleContacts::default();
        let l = &mut cc.spheres;
        for _ in 0..d.len(60)? {
            let (cap, sph, m) = (d.u32()?, d.u32()?, d.u32()?);
            if cap as usize >= nc || sph as usize >= n_spheres || m >= models {
                return Err(corrupt("capsule–sphere contact"));
            }
            l.capsule.push(cap);
            l.sphere.push(sph);
            l.model.push(m as u16);
            l.history.push(slot(d)?);
            l.out.push(PairOut::default());
        }
        for _ in 0..d.len(4)? {
            l.start.push(d.u32()?);
        }
        if !(l.start.is_empty() || l.start.len() == n_spheres + 1) {
            return Err(corrupt("capsule–sphere index"));
        }
        let l = &mut cc.pairs;
        for _ in 0..d.len(60)? {
            let (a, b, m) = (d.u32()?, d.u32()?, d.u32()?);
            if a as usize >= nc || b as usize >= nc || m >= models {
                return Err(corrupt("capsule–capsule contact"));
            }
            l.a.push(a);
            l.b.push(b);
            l.model.push(m as u16);
            l.history.push(slot(d)?);
            l.out.push(PairOut::default());
        }
        let l = &mut cc.walls;
        for _ in 0..d.len(13)? {
            let (cap, wall, m) = (d.u32()?, d.u32()?, d.u32()?);
            if cap as usize >= nc || wall as usize >= self.walls.len() || m >= models {
                return Err(corrupt("capsule–wall contact"));
            }
            l.capsule.push(cap);
            l.wall.push(wall as u16);
            l.model.push(m as u16);
            let count = d.u8()?;
            let mut h = CapsuleWallHistory {
                count: count.min(MAX_CAPSULE_WALL_CONTACTS as u8),
                ..Default::default()
            };
            for i in 0..MAX_CAPSULE_WALL_CONTACTS {
                h.parts[i] = d.u8()?;
                h.keys[i] = FeatureKey(d.u64()?);
                h.slots[i] = slot(d)?;
            }
            l.history.push(h);
            l.out.push(PairOut::default());
        }
        for _ in 0..d.len(4)? {
            l.tri_start.push(d.u32()?);
        }
        for _ in 0..d.len(4)? {
            l.tris.push(d.u32()?);
        }
        if !(l.tri_start.is_empty() && l.capsule.is_empty() || l.tri_start.len() == l.capsule.len() + 1) {
            return Err(corrupt("capsule–wall index"));
        }
        cc.piercings = d.u64()?;
        Ok((next_id, c, cc))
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
        let mut d = Dec { b: bytes, at: 0 };
        let version = d.u32()?;
        if version != STATE_VERSION {
            return Err(EngineError::Invalid(format!(
                "checkpoint state version {version} is not supported (this build reads version {STATE_VERSION})"
            )));
        }
        let mismatch = |what: &str| {
            EngineError::Invalid(format!("checkpoint does not fit this scenario: {what} differ"))
        };
        let time = d.f()?;
        let steps = d.u64()?;
        let dt = d.f()?;
        let rebuilds = d.u64()?;
        let max_displacement = d.f()?;
        let wall_travel = d.f()?;
        let skin = d.f()?;
        let speed_limit = d.f()?;
        let next_id = d.u32()?;
        let prepared = d.u8()? != 0;
        if d.len(8)? != self.materials.len() {
            return Err(mismatch("the material counts"));
        }
        let mut damping = Vec::new();
        let mut density = Vec::new();
        for _ in 0..self.materials.len() {
            damping.push(d.f()?);
            density.push(d.f()?);
        }
        let n = d.len(100)?;
        let mut s = crate::body::Spheres::default();
        for _ in 0..n {
            s.id.push(d.u32()?);
            s.position.push(d.v()?);
            s.velocity.push(d.v()?);
            s.spin.push(d.v()?);
            s.radius.push(d.f()?);
            s.mass.push(d.f()?);
            s.inertia.push(d.f()?);
            let m = d.u32()?;
            if m as usize >= self.materials.len() {
                return Err(corrupt("sphere material"));
            }
            s.material.push(m as u16);
            s.fixity.push(d.u8()?);
            s.force.push(d.v()?);
            s.torque.push(d.v()?);
            s.applied_force.push(d.v()?);
            s.position_at_build.push(d.v()?);
            s.initial_position.push(d.v()?);
        }
        if d.len(1)? != self.walls.len() {
            return Err(mismatch("the wall counts"));
        }
        let mut walls = self.walls.clone();
        for (wi, w) in walls.iter_mut().enumerate() {
            let tag = d.u8()?;
            if keep.contains(&wi) {
                // read past the saved pose and motion of a wall that keeps its own
                let kind_fits = matches!(
                    (&w.shape, tag),
                    (WallShape::Plane { .. }, 0) | (WallShape::Rect { .. }, 1) | (WallShape::Mesh(_), 2)
                );
                if !kind_fits {
                    return Err(mismatch(&format!("the kinds of wall '{}'", w.name)));
                }
                let skip = match tag {
                    0 => 6,
                    1 => 11,
                    _ => {
                        d.len(0)?;
                        7
                    }
                };
                for _ in 0..skip + 15 {
                    d.f()?;
                }
                continue;
            }
            match (&mut w.shape, tag) {
                (WallShape::Plane { point, normal }, 0) => {
                    *point = d.v()?;
                    *normal = d.v()?;
                }
                (WallShape::Rect { center, u, v, half_u, half_v }, 1) => {
                    *center = d.v()?;
                    *u = d.v()?;
                    *v = d.v()?;
                    *half_u = d.f()?;
                    *half_v = d.f()?;
                }
                (WallShape::Mesh(m), 2) => {
                    if d.len(0)? != m.data.triangles.len() {
                        return Err(mismatch(&format!("the triangle counts of wall '{}'", w.name)));
                    }
                    let q = [d.f()?, d.f()?, d.f()?, d.f()?];
                    m.rotation = DQuat::from_array(q);
                    m.translation = d.v()?;
                }
                _ => return Err(mismatch(&format!("the kinds of wall '{}'", w.name))),
            }
            w.velocity = d.v()?;
            w.spin = d.v()?;
            let c = d.v()?;
            w.set_center_of_rotation(c);
            w.force = d.v()?;
            w.moment = d.v()?;
        }
        let models = self.materials.models().len() as u32;
        let np = d.len(33)?;
        let mut p = PairList::default();
        for _ in 0..np {
            let (a, b, m, bond) = (d.u32()?, d.u32()?, d.u32()?, d.u32()?);
            if a as usize >= n || b as usize >= n || m >= models {
                return Err(corrupt("pair"));
            }
            p.end1.push(a);
            p.end2.push(b);
            p.model.push(m as u16);
            p.bond.push(bond);
            p.history.push(d.hist()?);
            p.out.push(PairOut::default());
        }
        let nc = d.len(20)?;
        let mut c = WallContacts::default();
        for _ in 0..nc {
            let (sph, wall, m) = (d.u32()?, d.u32()?, d.u32()?);
            if sph as usize >= n || wall as usize >= self.walls.len() || m >= models {
                return Err(corrupt("wall contact"));
            }
            c.sphere.push(sph);
            c.wall.push(wall as u16);
            c.model.push(m as u16);
            let count = d.u8()?;
            let mut h = WallHistory { count: count.min(MAX_WALL_CONTACTS as u8), ..Default::default() };
            for i in 0..MAX_WALL_CONTACTS {
                h.keys[i] = FeatureKey(d.u64()?);
                h.slots[i] = WallSlot { history: d.hist()?, normal_prev: d.v()? };
            }
            c.history.push(h);
            c.out.push(PairOut::default());
            c.tri_start.push(d.u32()?);
        }
        let ns = d.len(4)?;
        for _ in 0..ns {
            c.start.push(d.u32()?);
        }
        c.tri_start.push(d.u32()?);
        let nt = d.len(4)?;
        for _ in 0..nt {
            c.tris.push(d.u32()?);
        }
        if c.start.len() != n + 1 || c.tri_start.last().copied() != Some(nt as u32) {
            return Err(corrupt("wall contact index"));
        }
        let nb = d.len(60)?;
        let mut bonds = Bonds::default();
        for _ in 0..nb {
            let (a, b, m) = (d.u32()?, d.u32()?, d.u32()?);
            if a as usize >= n || b as usize >= n || m >= models {
                return Err(corrupt("bond"));
            }
            bonds.push(a, b, m as u16);
            let k = bonds.len() - 1;
            bonds.status[k] = match d.u8()? {
                3 => BondStatus::Bonded,
                1 => BondStatus::BrokenTension,
                2 => BondStatus::BrokenShear,
                _ => return Err(corrupt("bond state")),
            };
            bonds.load[k] = BondLoad { normal: d.f()?, shear: d.v()?, twist: d.f()?, bend: d.v()? };
        }
        let nbr = d.len(41)?;
        let mut breaks = Vec::with_capacity(nbr);
        for _ in 0..nbr {
            breaks.push(crate::bonds::BondBreak {
                time: d.f()?,
                position: d.v()?,
                mode: if d.u8()? == 1 { Failure::Shear } else { Failure::Tension },
                ids: (d.u32()?, d.u32()?),
            });
        }
        let (next_capsule_id, capsules, mut capsule_contacts) = self.restore_capsules(&mut d, n)?;
        if d.at != bytes.len() {
            return Err(corrupt("trailing bytes"));
        }
        if p.bond.iter().any(|&b| b != crate::contact::NO_BOND && b as usize >= nb) {
            return Err(corrupt("pair bond index"));
        }
        // all checks passed: commit
        for (m, (a, rho)) in damping.iter().zip(&density).enumerate() {
            self.materials.set_local_damping(m as u16, *a)?;
            // densities may have been set from a bulk density (Eq. 6.2); wall-only
            // materials carry none
            if *rho > 0.0 {
                self.materials.set_density(m as u16, *rho)?;
            }
        }
        self.damping_of_material = damping;
        self.spheres = s;
        self.walls = walls;
        bonds.adjacency.build(n, &bonds.end1, &bonds.end2);
        self.bonds = bonds;
        self.adjacency.build(n, &p.end1, &p.end2);
        self.pairs = p;
        self.wall_contacts = c;
        self.bond_breaks = breaks;
        if !keep.is_empty() {
            for k in 0..capsule_contacts.walls.capsule.len() {
                if keep.contains(&(capsule_contacts.walls.wall[k] as usize)) {
                    capsule_contacts.walls.history[k] = Default::default();
                }
            }
        }
        self.capsules = capsules;
        self.capsule_contacts = capsule_contacts;
        self.next_capsule_id = next_capsule_id;
        self.time = time;
        self.steps = steps;
        self.dt = dt;
        self.rebuilds = rebuilds;
        self.max_displacement = max_displacement;
        self.wall_travel = wall_travel;
        self.skin = skin;
        self.speed_limit = speed_limit;
        self.next_id = next_id;
        self.prepared = prepared;
        if !keep.is_empty() {
            // contacts with the kept walls belong to their old pose: drop them, and let the
            // next step rebuild the lists against the walls as they are now
            for k in 0..self.wall_contacts.len() {
                if keep.contains(&(self.wall_contacts.wall[k] as usize)) {
                    self.wall_contacts.history[k] = WallHistory::default();
                }
            }
            self.prepared = false;
        }
        Ok(())
    }
}
